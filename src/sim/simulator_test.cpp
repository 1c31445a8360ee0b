// The Simulator: stiffness rules, static-step skip, NaN containment, effects on demand.
#include <gtest/gtest.h>

#include <map>
#include <utility>

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "io/procedural.h"
#include "io/sdk11.h"
#include "sim/simulator.h"

using namespace hairref;

namespace {
HairAsset smallAsset(uint32_t guides = 20) {
  ProceduralParams p;
  p.guides = guides;
  p.verticesMin = 8;
  p.verticesMax = 12;
  return makeProceduralAsset(p, 3);
}
template <class Real> bool sameBits(const SimState<Real>& a, const SimState<Real>& b) {
  return std::memcmp(a.pos.data(), b.pos.data(), a.pos.size() * sizeof(a.pos[0])) == 0 &&
         std::memcmp(a.prev.data(), b.prev.data(), a.prev.size() * sizeof(a.prev[0])) == 0;
}
}  // namespace

// The simulator keeps a reference to its asset: a temporary one would dangle, so it does
// not compile (issue 15: no stage keeps a reference to a caller's temporary).
static_assert(!std::is_constructible_v<Simulator<float>, const SimConfig&, HairAsset&&>);
static_assert(!std::is_constructible_v<Simulator<float>, const SimConfig&, HairAsset>);
static_assert(std::is_constructible_v<Simulator<float>, const SimConfig&, const HairAsset&>);

TEST(Simulator, StaticStepSkipUnderGravityMatchesTheUnskippedRunBitForBit) {
  // Straight strands hanging down under gravity stretch, swing a little and settle at a
  // state where each step's gravity and constraint corrections cancel to the bit: a fixed
  // point that is not the rest pose (measured: from frame 34-38 on). Collisions (a sphere
  // beside the strands), angular springs and the frames all run; the skipping run must
  // match the one that steps every frame in positions, previous positions and frames.
  HairAsset a;
  for (int k = 0; k < 6; ++k) {
    std::vector<Vec4f> s;
    for (int i = 0; i < 10; ++i) s.push_back(Vec4f(0.7f * float(k), -0.37f * float(i), 0.2f * float(k), 0));
    setSdkPinFlags(s);
    a.addStrand(s);
  }
  Obstacle ball;
  ball.name = "ball";
  ball.toHair = Mat4::translation(0, -2, 3);
  ball.toObject = ball.toHair.inverse();
  a.obstacles.push_back(ball);
  SimConfig c;
  c.integrate.gravity = {0, -9.8, 0};
  c.stiffness = 0.5;
  c.shape.method = ShapeMethod::kAngular;
  c.shape.stiffness = 0.2;
  c.updateFrames = true;
  SimConfig noskip = c;
  noskip.skipStatic = false;
  Simulator<float> s(c, a), r(noskip, a);
  for (int f = 0; f < 80; ++f) {
    s.step(Mat4::identity(), uint64_t(f));
    r.step(Mat4::identity(), uint64_t(f));
    ASSERT_TRUE(sameBits(s.state(), r.state())) << "frame " << f;
    ASSERT_EQ(std::memcmp(s.frames().data(), r.frames().data(), s.frames().size() * sizeof(s.frames()[0])), 0) << "frame " << f;
  }
  EXPECT_GT(s.skippedSteps(), 30u);  // the case is only a test if the skip happened
}

TEST(Simulator, StaticStepSkipLeavesResultUnchanged) {
  HairAsset a = smallAsset();
  SimConfig c;
  c.integrate.gravity = {0, 0, 0};
  c.collisions = false;  // the procedural roots sit just outside the head; keep it exact
  SimConfig noskip = c;
  noskip.skipStatic = false;
  Simulator<float> s(c, a), r(noskip, a);
  for (int f = 0; f < 5; ++f) {
    SimDiagnostics ds = s.step(Mat4::identity(), uint64_t(f));
    r.step(Mat4::identity(), uint64_t(f));
    EXPECT_EQ(ds.skipped, f >= 1) << f;  // the rest pose is a fixed point after one step
    EXPECT_TRUE(sameBits(s.state(), r.state())) << f;
  }
  EXPECT_EQ(s.skippedSteps(), 4u);
  // Moving the head ends the static run.
  SimDiagnostics moved = s.step(Mat4::translation(0.1, 0, 0), 5);
  EXPECT_FALSE(moved.skipped);
}

// The head stage does nothing per vertex while the head rests, and that changes no bit:
// against the full stage every step, through a head that rests, moves, rests again, and a
// state written from outside (which must bring the full stage back, containment included).
TEST(Simulator, HeadStageSkipsWhileTheHeadRestsAndChangesNoBit) {
  HairAsset a = smallAsset();
  SimConfig c;
  SimConfig full = c;
  full.skipUnmovedHead = false;
  Simulator<float> s(c, a), r(full, a);
  const Mat4 moved = Mat4::translation(0.3, 0, 0);
  for (int f = 0; f < 12; ++f) {
    const Mat4 head = f < 4 ? Mat4::identity() : f < 6 ? Mat4::translation(0.1 * f, 0, 0) : moved;
    if (f == 9) {  // a NaN written from outside, in both
      s.state().pos[a.strandOffsets[3] + 4].y = std::numeric_limits<float>::quiet_NaN();
      r.state().pos[a.strandOffsets[3] + 4].y = std::numeric_limits<float>::quiet_NaN();
    }
    const SimDiagnostics ds = s.step(head, uint64_t(f)), dr = r.step(head, uint64_t(f));
    ASSERT_TRUE(sameBits(std::as_const(s).state(), std::as_const(r).state())) << "frame " << f;
    EXPECT_EQ(ds.strandsReset, dr.strandsReset) << "frame " << f;
  }
  // Skipped: frames 1-3 (identity again), 7-8 (moved again) and 10-11 (after the write);
  // full: 0 (first), 4-6 (the head moves), 9 (the state was written).
  EXPECT_EQ(s.skippedHeadStages(), 7u);
  EXPECT_EQ(r.skippedHeadStages(), 0u);
}

TEST(Simulator, DiagnosticsOffSkipMeasuringAndChangeNoBit) {
  HairAsset a = smallAsset();
  SimConfig c;
  SimConfig off = c;
  off.diagnostics = false;
  Simulator<float> on(c, a), quiet(off, a);
  std::map<std::string, int> stagesOn, stagesOff;
  StageTimer tOn = [&](const char* st, double) { ++stagesOn[st]; }, tOff = [&](const char* st, double) { ++stagesOff[st]; };
  SimDiagnostics dOn, dOff;
  for (int f = 0; f < 3; ++f) {
    dOn = on.step(Mat4::identity(), uint64_t(f), nullptr, &tOn);
    dOff = quiet.step(Mat4::identity(), uint64_t(f), nullptr, &tOff);
  }
  EXPECT_TRUE(sameBits(std::as_const(on).state(), std::as_const(quiet).state()));
  EXPECT_GT(dOn.maxRelLengthError, 0.0);
  EXPECT_EQ(dOff.maxRelLengthError, 0.0);
  EXPECT_EQ(dOff.kineticEnergy, 0.0);
  EXPECT_EQ(stagesOn.count("sim.measure"), 1u);  // timed
  EXPECT_EQ(stagesOff.count("sim.measure"), 1u);  // the stage still contains and counts NaN
}

TEST(Simulator, NanInOneVertexIsReportedAndContainedToItsStrand) {
  HairAsset a = smallAsset();
  SimConfig c;
  c.density = DensityParams{};
  c.density->threshold = 0.5;
  c.density->strength = 0.5;
  c.density->grid = 16;
  // dirty: a NaN in strand 7; restored: the same strand put back at its rest pose by hand,
  // which is what containment does. The density grid couples the strands, so only this
  // comparison is exact: the NaN must leave no trace but the restored strand, bit for bit.
  Simulator<float> dirty(c, a), restored(c, a);
  dirty.step(Mat4::identity(), 0);
  restored.step(Mat4::identity(), 0);
  const uint32_t bad = a.strandOffsets[7] + 5;
  dirty.state().pos[bad].x = std::numeric_limits<float>::quiet_NaN();
  for (uint32_t i = a.strandOffsets[7]; i < a.strandOffsets[8]; ++i) {
    const Vec4f& r = a.positions[i];  // the rest pose under the identity head
    restored.state().pos[i] = restored.state().prev[i] = Vec4f(Mat4::identity().transformPoint(Vec3f(r.xyz())), r.w);
  }
  SimDiagnostics d = dirty.step(Mat4::identity(), 1);
  SimDiagnostics dr = restored.step(Mat4::identity(), 1);
  EXPECT_EQ(d.strandsReset, 1u);
  EXPECT_EQ(d.nonFinite, 1u);  // counted before containment restored the strand
  EXPECT_EQ(dr.strandsReset, 0u);
  for (auto& p : dirty.state().pos) ASSERT_TRUE(isFinite(p.xyz()));
  EXPECT_TRUE(sameBits(dirty.state(), restored.state()));
}

TEST(Simulator, EffectsNotNamedAreNotConstructed) {
  HairAsset a = smallAsset();
  SimConfig c;
  Simulator<float> s(c, a);
  EXPECT_EQ(s.density(), nullptr);
  EXPECT_EQ(s.wind(), nullptr);
  EXPECT_EQ(s.heldBytes("sim.density"), 0u);
  EXPECT_EQ(s.heldBytes("sim.wind"), 0u);
  c.wind = WindParams{};
  c.density = DensityParams{};
  Simulator<float> w(c, a);
  EXPECT_NE(w.wind(), nullptr);
  EXPECT_GE(w.heldBytes("sim.wind"), 32u * 32 * 32 * 12);
  EXPECT_GE(w.heldBytes("sim.density"), 32u * 32 * 32 * 8);
}

TEST(Simulator, StiffnessBlendsRootToTipAndTheGenericSpeedRulesApply) {
  HairAsset a = smallAsset(2);
  SimConfig c;
  c.stiffness = 0.8;
  c.tipStiffnessScale = 0.25;
  Simulator<double> s(c, a);
  const auto& k = s.stiffness();
  EXPECT_DOUBLE_EQ(k[a.strandOffsets[0]], 0.8);
  EXPECT_NEAR(k[a.strandOffsets[1] - 1], 0.2, 1e-12);  // tip: 0.8 * 0.25
  // Rules on one free vertex at rest: gravity scale 0.07 + 1.13 (1 - k) with k raised
  // x5 (clamped) because it is slow.
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0, 0, 0, 1}};
  std::vector<uint32_t> off{0, 3};
  SimState<double> st = initialState<double>(rest);
  IntegrateParams ip;
  ip.gravity = {0, -10, 0};
  ip.gravityBase = 0.07;
  ip.gravityPerSoftness = 1.13;
  ip.slowSpeed = 0.01;
  ip.slowStiffnessScale = 5;
  std::vector<double> kv{0, 0, 0.1};
  VerletInputs<double> in;
  in.stiffness = &kv;
  applyVerlet(ip, off, st, in);
  double kEff = 0.5;  // 0.1 x 5
  EXPECT_NEAR(st.pos[2].y, -10 * (0.07 + 1.13 * (1 - kEff)) * 0.01, 1e-15);
  // Fast vertices get half the force, gravity included: the generic solver's rule. The SDK
  // halves only force.w, before gravity is added; the sdk11 profile does that
  // (Sdk11Integrate.FastVertexHalvesForceWBeforeGravity), and docs/simulation.md lists the
  // difference.
  SimState<double> fast = initialState<double>(rest);
  fast.prev[2].x = -1.0;  // speed 1 > 0.5
  ip.fastSpeed = 0.5;
  ip.fastForceScale = 0.5;
  ip.damping = 0;
  applyVerlet(ip, off, fast, in);
  EXPECT_NEAR(fast.pos[2].y, -10 * (0.07 + 1.13 * 0.9) * 0.01 * 0.5, 1e-15);
  EXPECT_NEAR(fast.pos[2].x, 1.0, 1e-15);
  // Rest pull: within range, moves by restPull k of the difference.
  SimState<double> pulled = initialState<double>(rest);
  pulled.pos[2].x = pulled.prev[2].x = 1.0;
  std::vector<Vec4d> restWorld{Vec4d(0, 0, 0, -1), Vec4d(0, 0, 0, -1), Vec4d(0, 0, 0, 1)};
  IntegrateParams rp;
  rp.gravity = {0, 0, 0};
  rp.restPull = 0.0475;
  rp.restPullRange = 1.6;
  std::vector<double> k1{0, 0, 1.0};
  VerletInputs<double> rin;
  rin.stiffness = &k1;
  rin.restWorld = &restWorld;
  applyVerlet(rp, off, pulled, rin);
  EXPECT_NEAR(pulled.pos[2].x, 1.0 - 0.0475, 1e-15);
}

TEST(Simulator, SubstepsAndDoublePrecisionAgreeWithFloatToRounding) {
  HairAsset a = smallAsset();
  SimConfig c;
  c.integrate.substeps = 4;
  Simulator<float> f(c, a);
  Simulator<double> d(c, a);
  for (int fr = 0; fr < 3; ++fr) {
    f.step(Mat4::identity(), uint64_t(fr));
    d.step(Mat4::identity(), uint64_t(fr));
  }
  double maxDiff = 0;
  for (size_t i = 0; i < a.positions.size(); ++i)
    maxDiff = std::max(maxDiff, length(Vec3d(f.state().pos[i].xyz()) - d.state().pos[i].xyz()));
  EXPECT_LT(maxDiff, 1e-4);  // ~ float epsilon x strand length x steps
  EXPECT_GT(maxDiff, 0.0);   // and they are genuinely different computations
}

TEST(Simulator, PerturbSeedMovesEachFreeCoordinateByOneUlpAtRest) {
  // An ensemble member's start (studies' `ensemble`): every coordinate of every free vertex
  // one ulp up or down, pinned vertices where they were, no velocity; seed 0 is no change,
  // and two seeds draw different directions.
  const HairAsset a = smallAsset();
  SimConfig c;
  const Simulator<float> base(c, a);
  c.perturbSeed = 1;
  const Simulator<float> one(c, a);
  c.perturbSeed = 2;
  const Simulator<float> two(c, a);
  size_t free = 0, differ = 0;
  for (size_t i = 0; i < a.positions.size(); ++i) {
    const Vec4f p0 = base.state().pos[i], p1 = one.state().pos[i], p2 = two.state().pos[i];
    EXPECT_EQ(std::memcmp(&one.state().prev[i], &p1, sizeof p1), 0) << i;  // at rest
    const float c0[3] = {p0.x, p0.y, p0.z}, c1[3] = {p1.x, p1.y, p1.z}, c2[3] = {p2.x, p2.y, p2.z};
    for (int k = 0; k < 3; ++k) {
      if (!isFree(a.positions[i].w)) {
        EXPECT_EQ(c1[k], c0[k]) << i;
        continue;
      }
      ++free;
      const float up = std::nextafter(c0[k], INFINITY), down = std::nextafter(c0[k], -INFINITY);
      EXPECT_TRUE(c1[k] == up || c1[k] == down) << i << " " << k;
      differ += c1[k] != c2[k];
    }
  }
  EXPECT_GT(free, 100u);
  EXPECT_GT(differ, free / 4);  // about half the directions differ between two seeds
  EXPECT_LT(differ, free * 3 / 4);
}
