// The hard-case suite (label 'stability'): each case runs the simulator through a
// situation that breaks naive solvers. Every case asserts, every frame, that the step made
// no NaN or Inf (counted before containment would hide it) and restored no strand; at the
// end a bounded length residual, bounded kinetic energy, a reach bound and a penetration
// bound, each stated with its reason where the case is set up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "io/procedural.h"
#include "io/sdk11.h"
#include "pipeline/pipeline.h"
#include "sim/simulator.h"
#include "test_util.h"

using namespace hairref;

namespace {

// Bounds shared by the cases, and why:
// - stretch: the talk profile on the procedural head settles at an rms length error of
//   ~0.06 and a max of ~0.2 (20 iterations against g = 9.8, collisions applied last); a
//   hard case passes when it stays within 2.5x of that baseline.
// - reach: a vertex's distance from its root is at most the sum of the segment lengths
//   between them (triangle inequality), so reach <= 1 + max stretch always; the default
//   5% says the strands hang no longer than their rest length plus the settled stretch.
// - penetration: collisions run last in every iteration and project a vertex exactly onto
//   the surface, so after a step a vertex can be inside an obstacle only where the push out
//   of one put it into an overlapping one (the procedural head's head, neck and body
//   ellipsoids overlap). Measured 0 in every case (beyond the 1e-5 of an obstacle's size
//   that measure() calls rounding), so the bound is 0: any depth is a regression.
struct Bounds {
  double maxRelLength = 0.5;    // after the last frame
  double rmsRelLength = 0.15;   // after the last frame, over all segments
  double energyFactor = 1.0;    // kinetic energy <= energyFactor x the gravity bound (below)
  double reachFactor = 1.05;    // vertex within reachFactor x strand rest length of its root
  double maxPenetration = 0;    // deepest penetration after any frame (hair units)
  uint64_t nonFinite = 0;       // NaN/Inf vertices over the run (the NaN case injects one)
  uint64_t resets = 0;          // strands restored over the run
};

// Energy bound: with unit masses, a free vertex can gain at most g times the height it
// can fall, and no vertex falls more than twice its strand's length below where it
// started, so KE <= sum over free vertices of g 2 L (plus what other forces add, which
// each case states through energyFactor). Energy beyond this was injected by the solver.
// Rest length of strand s (the sum of its segments).
double strandLength(const HairAsset& a, uint32_t s) {
  double len = 0;
  for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i)
    len += length(Vec3d(a.positions[i + 1].xyz()) - Vec3d(a.positions[i].xyz()));
  return len;
}

double gravityEnergyBound(const HairAsset& a, double g) {
  double e = 0;
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    const double len = strandLength(a, s);
    for (uint32_t i = a.strandOffsets[s]; i < a.strandOffsets[s + 1]; ++i)
      if (isFree(a.positions[i].w)) e += g * 2 * len;
  }
  return std::max(e, 1.0);
}

// Reach bound where gravity is the only force doing work (a still head, no wind): no vertex
// gets farther from where it started than free fall from rest carries it in the run's time
// T, and it started within its strand's length L of the root, so reach <= 1 + g T^2 / (2 L)
// for the shortest strand. A solver that injects energy breaks it.
double freeFallReach(const HairAsset& a, const SimConfig& c, int frames) {
  double shortest = std::numeric_limits<double>::infinity();
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    const double len = strandLength(a, s);
    if (len > 0) shortest = std::min(shortest, len);
  }
  const double t = frames * c.integrate.dt;
  return 1 + length(c.integrate.gravity) * t * t / (2 * shortest);
}

// The shortest rest segment, for stretch bounds of the form "no segment longer than D".
double shortestSegment(const HairAsset& a) {
  double m = std::numeric_limits<double>::infinity();
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i) {
      const double l = length(Vec3d(a.positions[i + 1].xyz()) - Vec3d(a.positions[i].xyz()));
      if (l > 0) m = std::min(m, l);
    }
  return m;
}

struct Outcome {
  SimDiagnostics last;
  uint64_t degenerate = 0;  // summed over the run
  double worstReach = 0;  // max |x - root| / strand length
  double maxKinetic = 0;
  double maxPenetration = 0;  // over the frames
};

HairAsset procedural(uint32_t guides, uint32_t vmin, uint32_t vmax, double len = 9.0) {
  ProceduralParams p;
  p.guides = guides;
  p.verticesMin = vmin;
  p.verticesMax = vmax;
  p.length = len;
  return makeProceduralAsset(p, 11);
}

SimConfig talkConfig() {
  SimConfig c;
  c.integrate.gravity = {0, -9.8, 0};
  c.stiffness = 0.5;
  c.shape.method = ShapeMethod::kAngular;
  c.shape.stiffness = 0.2;
  return c;
}

template <class HeadFn>
Outcome run(const SimConfig& c, const HairAsset& a, int frames, HeadFn head, const Bounds& b,
            const std::function<void(int, Simulator<float>&)>& poke = {}) {
  Simulator<float> sim(c, a);
  Outcome o;
  const double keBound = b.energyFactor * gravityEnergyBound(a, std::max(1.0, length(c.integrate.gravity)));
  std::vector<double> len(a.strandCount(), 0);
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i) len[s] += double(sim.rest()[i]);
  uint64_t nonFinite = 0, resets = 0;
  for (int f = 0; f < frames; ++f) {
    if (poke) poke(f, sim);
    o.last = sim.step(head(f), uint64_t(f));
    o.maxKinetic = std::max(o.maxKinetic, o.last.kineticEnergy);
    o.maxPenetration = std::max(o.maxPenetration, o.last.maxPenetration);
    o.degenerate += o.last.degenerate;
    nonFinite += o.last.nonFinite;
    resets += o.last.strandsReset;
    EXPECT_EQ(o.last.nonFiniteFrames, 0u) << "frame " << f;
    EXPECT_LE(o.last.kineticEnergy, keBound) << "frame " << f;
  }
  EXPECT_EQ(nonFinite, b.nonFinite) << "NaN/Inf vertices the steps made (before containment)";
  EXPECT_EQ(resets, b.resets) << "strands restored to rest";
  const auto& pos = sim.state().pos;
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    Vec3d root(pos[a.strandOffsets[s]].xyz());
    for (uint32_t i = a.strandOffsets[s]; i < a.strandOffsets[s + 1]; ++i)
      if (len[s] > 0) o.worstReach = std::max(o.worstReach, length(Vec3d(pos[i].xyz()) - root) / len[s]);
  }
  EXPECT_LE(o.last.maxRelLengthError, b.maxRelLength);
  EXPECT_LE(o.last.rmsRelLengthError, b.rmsRelLength);
  EXPECT_LE(o.worstReach, b.reachFactor);
  EXPECT_LE(o.worstReach, 1 + o.last.maxRelLengthError + 1e-5);  // the triangle inequality (float positions)
  EXPECT_LE(o.maxPenetration, b.maxPenetration);
  std::printf("%-44s final length error max %.4f rms %.4f, max KE %.1f (bound %.1f), reach %.3f, penetration %.4f\n",
              ::testing::UnitTest::GetInstance()->current_test_info()->name(), o.last.maxRelLengthError, o.last.rmsRelLengthError, o.maxKinetic, keBound,
              o.worstReach, o.maxPenetration);
  return o;
}

Mat4 still(int) { return Mat4::identity(); }

}  // namespace

TEST(SimStability, TwoHundredVertexStrands) {
  // 0.1-unit segments: one step of gravity (g dt^2 = 0.098) is a whole segment, which
  // the GPU's 20-60 batched iterations cannot take back along a 200-vertex chain. The
  // remedy is substeps: 10 substeps of dt/10 keep the chain within 10% of its lengths.
  HairAsset a = procedural(20, 200, 200, 20.0);
  SimConfig c = talkConfig();
  c.distance.iterations = 60;
  c.integrate.substeps = 10;
  Bounds b;
  b.maxRelLength = 0.25;
  b.rmsRelLength = 0.05;
  run(c, a, 60, still, b);
  // Without substeps the GPU configuration stays finite, makes no NaN and resets nothing,
  // but stretches: reach is held to the free-fall bound (9.8 here; measured 4.0). The
  // stretch bounds are a regression guard, not derived: measured max 9.2 and rms 3.7,
  // allowed about 2x that.
  SimConfig gpu = talkConfig();
  gpu.distance.iterations = 60;
  Bounds loose;
  loose.maxRelLength = 20;
  loose.rmsRelLength = 8;
  loose.reachFactor = freeFallReach(a, gpu, 60);
  run(gpu, a, 60, still, loose);
}

TEST(SimStability, TwoHundredIterations) {
  SimConfig c = talkConfig();
  c.distance.iterations = 200;
  Bounds b;
  b.maxRelLength = 0.1;
  b.rmsRelLength = 0.01;
  run(c, procedural(60, 12, 20), 40, still, b);
}

TEST(SimStability, TimeStepTimesTen) {
  // dt = 1.0: a gravity step of 9.8 units, longer than the strands' segments by 20x.
  // Substeps (10 x 0.1) make it the same problem as the default.
  SimConfig c = talkConfig();
  c.integrate.dt = 1.0;
  c.integrate.substeps = 10;
  Bounds b;
  run(c, procedural(40, 12, 20), 40, still, b);
  // Without substeps: no NaN and no reset. The free-fall reach bound (870 strand lengths
  // over 40 s) would catch only an explosion, so reach and stretch are regression guards:
  // measured reach 11, max stretch 29, rms 9; allowed about 2-3x.
  SimConfig raw = talkConfig();
  raw.integrate.dt = 1.0;
  HairAsset a = procedural(40, 12, 20);
  Bounds loose;
  loose.maxRelLength = 60;
  loose.rmsRelLength = 20;
  loose.reachFactor = 30;
  run(raw, a, 40, still, loose);
}

TEST(SimStability, StiffnessOneAndZero) {
  for (double k : {0.0, 1.0}) {
    SimConfig c = talkConfig();
    c.stiffness = k;
    c.shape.scaleByVertexStiffness = true;
    c.integrate.dampingPerStiffness = 0.03;
    c.integrate.gravityBase = 0.07;
    c.integrate.gravityPerSoftness = 1.13;
    c.integrate.slowSpeed = 0.01;
    c.integrate.slowStiffnessScale = 5;
    c.integrate.restPull = 0.0475;
    c.integrate.restPullRange = 1.6;
    Bounds b;
    b.reachFactor = 1.1;  // soft hair (k = 0) hangs on its stretched root segments
    run(c, procedural(40, 12, 20), 40, still, b);
  }
}

TEST(SimStability, HeadTeleportedTenUnitsInOneFrame) {
  SimConfig c = talkConfig();
  Bounds b;
  b.energyFactor = 50;  // the teleport gives the free vertices up to 10 units per step at once
  b.reachFactor = 1.1;
  Outcome o = run(c, procedural(50, 12, 20), 80, [](int f) { return f < 20 ? Mat4::identity() : Mat4::translation(10, 0, 0); }, b);
  EXPECT_LT(o.last.kineticEnergy, o.maxKinetic * 0.05);  // and it settles again
}

TEST(SimStability, EveryVertexStartsInsideAnObstacle) {
  // A sphere around the upper head and all its hair: every free vertex starts inside
  // and is pushed out through the distance constraints' resistance.
  HairAsset a = procedural(40, 12, 20);
  Obstacle shell;
  shell.name = "shell";
  shell.toHair = Mat4::scale(11, 11, 11) * Mat4::translation(0, 1, 0);
  shell.toObject = shell.toHair.inverse();
  a.obstacles.push_back(shell);
  uint64_t inside = 0;
  for (auto& p : a.positions)
    if (isFree(p.w)) inside += length(shell.toObject.transformPoint(Vec3d(p.xyz()))) < 1.0;
  uint64_t freeCount = 0;
  for (auto& p : a.positions) freeCount += isFree(p.w);
  ASSERT_EQ(inside, freeCount);
  SimConfig c = talkConfig();
  Bounds b;
  b.energyFactor = 20;  // the push-out converts penetration into velocity once
  // Roots inside, free vertices pushed to the shell (radius 11): lengths cannot hold. A
  // segment between a root inside and a vertex on the shell is at most the shell's
  // diameter long, 22 units, so relative stretch <= 22 / shortest rest segment - 1 (46 for
  // this asset; measured 19); rms is a guard (measured 3.5, allowed about 3x).
  b.maxRelLength = 22 / shortestSegment(a) - 1;
  b.rmsRelLength = 10.0;
  // Reach: a vertex on or near the shell is within its diameter of a root inside it, plus
  // what free fall adds over the run: (22 + g T^2 / 2) / L for the shortest strand L.
  b.reachFactor = freeFallReach(a, c, 40) + 22 / 9.0;
  Outcome o = run(c, a, 40, still, b);
  EXPECT_EQ(o.last.penetratingVertices, 0u);
}

TEST(SimStability, WindAtOneHundredTimes) {
  SimConfig c = talkConfig();
  c.wind = WindParams{};
  c.wind->grid = 16;
  c.wind->impulse = 8.0;  // 100 x the SDK's 0.08
  c.wind->strength = 1.0;
  Bounds b;
  b.energyFactor = 10;  // the wind does work on the hair
  b.reachFactor = 1.1;
  run(c, procedural(40, 12, 20), 40, still, b);
}

TEST(SimStability, ZeroLengthSegmentsAndCoincidentVertices) {
  HairAsset a = procedural(30, 12, 16);
  // Strand 3: vertices 4 and 5 coincide (a zero-length segment); strand 8: every free
  // vertex at one point (all its segments after the first have zero length).
  a.positions[a.strandOffsets[3] + 5].setXyz(a.positions[a.strandOffsets[3] + 4].xyz());
  for (uint32_t i = a.strandOffsets[8] + 2; i < a.strandOffsets[9]; ++i) a.positions[i].setXyz(a.positions[a.strandOffsets[8] + 1].xyz());
  SimConfig c = talkConfig();
  Bounds b;  // zero rest lengths are skipped by the relative error; the reach default holds:
             // strand 8's coincident vertices stay within its one nonzero segment of the root
  Outcome o = run(c, a, 30, still, b);
  EXPECT_GT(o.degenerate, 0u);  // counted (rule N6), not silent
}

TEST(SimStability, AllHairInOneVoxel) {
  // The whole head of hair shrunk to 0.02 units in a grid padded to 16x its extent on
  // each side: every vertex lands in one or two cells and the gradient degenerates. The
  // fixed-magnitude (Bertails) force is scaled to the strands.
  HairAsset a = procedural(40, 12, 16);
  for (auto& p : a.positions) p.setXyz(p.xyz() * 0.002f);
  a.obstacles.clear();
  SimConfig c = talkConfig();
  c.integrate.gravity = {0, -0.002, 0};
  c.density = DensityParams{};
  c.density->pad = 16;
  c.density->threshold = 1.0;
  c.density->force = DensityForce::kBertails;
  c.density->strength = 2e-3;
  Bounds b;
  b.energyFactor = 1e3;  // the bound's g is clamped to 1; the Bertails force adds work
  Simulator<float> probe(c, a);
  probe.step(Mat4::identity(), 0);
  std::vector<int64_t> m = probe.density()->fixedMass;
  int64_t total = 0;
  for (int64_t v : m) total += v;
  EXPECT_EQ(total, int64_t(a.vertexCount()) * kSplatOne);  // mass conserved exactly
  std::sort(m.rbegin(), m.rend());
  int64_t top8 = 0;
  for (int k = 0; k < 8; ++k) top8 += m[size_t(k)];
  EXPECT_GT(double(top8), 0.99 * double(total));  // all within one cell's trilinear footprint
  run(c, a, 30, still, b);
}

TEST(SimStability, SegmentExactlyParallelToAFrameAxis) {
  // Straight strands along +x, +y, -z and -y: frames and angular constraints must not
  // divide by a vanishing cross product.
  HairAsset a;
  for (Vec3f d : {Vec3f(1, 0, 0), Vec3f(0, 1, 0), Vec3f(0, 0, -1), Vec3f(0, -1, 0)}) {
    std::vector<Vec4f> s;
    for (int i = 0; i < 10; ++i) s.push_back(Vec4f(d * float(i), 0));
    setSdkPinFlags(s);
    a.addStrand(s);
  }
  SimConfig c = talkConfig();
  c.updateFrames = true;
  Bounds b;  // run() asserts no axis of any frame is NaN or Inf on any frame
  run(c, a, 40, still, b);
  // And the frames are frames: orthonormal, right-handed, x along the segment's side. The
  // strands start along the axes, where x x segment and the y fallback's cross products
  // vanish; 1e-5 is a few float ulps of a unit vector after the per-step renormalisation.
  Simulator<float> sim(c, a);
  for (int f = 0; f < 40; ++f) sim.step(Mat4::identity(), uint64_t(f));
  const auto& F = sim.frames();
  const auto& pos = sim.state().pos;
  ASSERT_EQ(F.size(), 3 * pos.size());
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i) {
      const Vec3d x(F[3 * i].xyz()), y(F[3 * i + 1].xyz()), z(F[3 * i + 2].xyz());
      ASSERT_TRUE(isFinite(x) && isFinite(y) && isFinite(z)) << "strand " << s << " vertex " << i;
      EXPECT_NEAR(length(x), 1, 1e-5);
      EXPECT_NEAR(length(y), 1, 1e-5);
      EXPECT_NEAR(dot(x, y), 0, 1e-5);
      EXPECT_LT(length(cross(x, y) - z), 1e-5);
      const Vec3d seg = normalize(Vec3d(pos[i + 1].xyz()) - Vec3d(pos[i].xyz()));
      EXPECT_GT(dot(x, seg), 0.5) << "x lags the segment by more than 60 degrees: strand " << s << " vertex " << i;
    }
}

TEST(SimStability, NanInjectedIntoOneVertexIsReportedAndContained) {
  HairAsset a = procedural(40, 12, 16);
  SimConfig c = talkConfig();
  c.density = DensityParams{};
  c.density->threshold = 1.0;
  uint64_t resetsSeen = 0;
  Bounds b;
  Simulator<float> sim(c, a);
  for (int f = 0; f < 20; ++f) {
    if (f == 10) sim.state().pos[a.strandOffsets[5] + 6].y = std::numeric_limits<float>::quiet_NaN();
    SimDiagnostics d = sim.step(Mat4::identity(), uint64_t(f));
    resetsSeen += d.strandsReset;
    EXPECT_EQ(d.nonFinite, f == 10 ? 1u : 0u) << "frame " << f;  // the injected vertex, counted before containment
    for (auto& v : sim.density()->density) ASSERT_TRUE(std::isfinite(v)) << "NaN reached the density grid";
  }
  EXPECT_EQ(resetsSeen, 1u);
  b.nonFinite = 1;
  b.resets = 1;
  run(c, a, 20, still, b, [&](int f, Simulator<float>& s) {
    if (f == 10) s.state().pos[a.strandOffsets[5] + 6].y = std::numeric_limits<float>::quiet_NaN();
  });
}

TEST(SimStability, TenThousandFrameSoakOnRecordedTransforms) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair-generic", dir);
  LoadedAssets la = loadSceneAssets(sc);
  Simulator<float> sim(sc.sim, la.hair, la.rootStiffness);
  const HairAsset& a = la.hair;
  std::vector<double> len(a.strandCount(), 0);
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i) len[s] += double(sim.rest()[i]);
  double maxKe = 0, maxRms = 0, maxStretch = 0, maxReach = 0, maxPen = 0;
  uint64_t resets = 0;
  for (int f = 0; f < 10000; ++f) {
    SimDiagnostics d = sim.step(la.animation->at(uint64_t(f)), uint64_t(f));
    ASSERT_EQ(d.nonFinite, 0u) << "frame " << f;  // counted before containment
    maxKe = std::max(maxKe, d.kineticEnergy);
    maxRms = std::max(maxRms, d.rmsRelLengthError);
    maxStretch = std::max(maxStretch, d.maxRelLengthError);
    maxPen = std::max(maxPen, d.maxPenetration);
    resets += d.strandsReset;
    const auto& pos = sim.state().pos;
    for (uint32_t s = 0; s < a.strandCount(); ++s) {
      const Vec3d root(pos[a.strandOffsets[s]].xyz());
      for (uint32_t i = a.strandOffsets[s]; i < a.strandOffsets[s + 1]; ++i)
        maxReach = std::max(maxReach, length(Vec3d(pos[i].xyz()) - root) / len[s]);
    }
  }
  std::printf("soak: 10000 frames, max kinetic energy %.1f, max rms length error %.4f, max stretch %.4f, reach %.4f, "
              "penetration %.4f, strands reset %llu\n", maxKe, maxRms, maxStretch, maxReach, maxPen, (unsigned long long)resets);
  EXPECT_EQ(resets, 0u);
  // The recording loops every 1,215 frames: each wrap moves the head back by ~0.5 units
  // and up to 40 degrees in one frame, which the energy bound allows for (factor 2).
  EXPECT_LT(maxKe, 2.0 * gravityEnergyBound(a, length(sc.sim.integrate.gravity)));
  EXPECT_LT(maxRms, 0.2);
  EXPECT_LE(maxReach, 1 + maxStretch + 1e-5);  // the triangle inequality (as in run())
  // Stretch: the wrap frames stretch a few root segments most (measured 0.73); a segment at
  // twice its rest length is hair that visibly breaks, the bound. Reach: at that stretch the
  // triangle inequality allows 2, but the stretch sits in a few segments, so whole strands
  // grow far less (measured 1.14); allowed 1.5. Penetration: collisions run last in every
  // iteration (as in the cases above), measured 0, so any depth is a regression.
  EXPECT_LE(maxStretch, 1.0);
  EXPECT_LE(maxReach, 1.5);
  EXPECT_LE(maxPen, 0.0);
}
