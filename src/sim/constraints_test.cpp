// Constraint orders, shape constraints, frames and obstacles: analytic answers and the
// properties each order claims.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/parallel.h"
#include "sim/mesh_sdf.h"
#include "sim/sim.h"

using namespace hairref;

namespace {
// A bent strand: a quarter circle of n vertices in the xy plane, first two pinned.
std::vector<Vec4f> bentStrand(int n, float radius = 3.0f) {
  std::vector<Vec4f> s;
  for (int i = 0; i < n; ++i) {
    double a = 1.5707963267948966 * i / (n - 1);
    s.push_back(Vec4f(float(radius * std::sin(a)), float(-radius * (1 - std::cos(a))) - float(i) * 0.05f, 0.0f, 0.0f));
  }
  setSdkPinFlags(s);
  return s;
}
std::vector<uint32_t> one(size_t n) { return {0, uint32_t(n)}; }
template <class Real> void stretch(SimState<Real>& s, double f) {
  for (auto& p : s.pos)
    if (p.w >= 0) { p.x = Real(p.x * f); p.y = Real(p.y * f); }
}
template <class Real> double maxRelError(const std::vector<Real>& rest, const std::vector<uint32_t>& off, const SimState<Real>& s) {
  SimDiagnostics d;
  measure(rest, static_cast<const ObstacleSet*>(nullptr), off, s, &d);
  return d.maxRelLengthError;
}
}  // namespace

TEST(DistanceOrders, EvenOddDiffersFromGaussSeidelByMoreThanRounding) {
  auto rest = bentStrand(16);
  auto off = one(rest.size());
  auto rl = restLengths<float>(rest, off);
  SimState<float> a = initialState<float>(rest), b = a;
  stretch(a, 1.3);
  stretch(b, 1.3);
  solveDistanceBatch(0, rl, off, a);
  solveDistanceBatch(1, rl, off, a);
  solveDistanceGaussSeidel(rl, off, b);
  double maxDiff = 0;
  for (size_t i = 0; i < rest.size(); ++i) maxDiff = std::max(maxDiff, double(length(a.pos[i].xyz() - b.pos[i].xyz())));
  // Rounding is ~1e-7 of the strand size (3 units); the orders differ by far more.
  EXPECT_GT(maxDiff, 1e-3) << "even/odd and Gauss-Seidel gave the same result";
}

TEST(DistanceOrders, EvenOddIsBitIdenticalFor1And2Threads) {
  std::vector<Vec4f> all;
  std::vector<uint32_t> off{0};
  for (int s = 0; s < 300; ++s) {
    auto st = bentStrand(8 + s % 13, 1.0f + 0.01f * s);
    for (auto& p : st) p.z = float(s) * 0.1f;
    all.insert(all.end(), st.begin(), st.end());
    off.push_back(uint32_t(all.size()));
  }
  auto rl = restLengths<float>(all, off);
  auto run = [&](int threads) {
    ThreadLimit tl(threads);
    SimState<float> s = initialState<float>(all);
    stretch(s, 1.2);
    SimDiagnostics d;
    solveConstraints(DistanceParams{20}, rl, static_cast<const std::vector<Obstacle>*>(nullptr), off, s, &d);
    return s.pos;
  };
  auto p1 = run(1), p2 = run(2);
  ASSERT_EQ(p1.size(), p2.size());
  EXPECT_EQ(std::memcmp(p1.data(), p2.data(), p1.size() * sizeof(Vec4f)), 0);
}

TEST(DistanceOrders, EveryOrderConvergesToTheRestLengths) {
  auto rest = bentStrand(12);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  for (DistanceOrder o : {DistanceOrder::kEvenOdd, DistanceOrder::kGaussSeidel, DistanceOrder::kJacobi, DistanceOrder::kXpbd}) {
    SimState<double> s = initialState<double>(rest);
    stretch(s, 1.25);
    DistanceParams p;
    p.order = o;
    p.iterations = 3000;
    SimDiagnostics d;
    solveConstraints(p, rl, ConstraintInputs<double>{}, off, s, &d);
    EXPECT_LT(maxRelError(rl, off, s), 1e-9) << distanceOrderName(o);
  }
}

TEST(DistanceOrders, JacobiNeedsMoreIterationsThanGaussSeidel) {
  auto rest = bentStrand(20);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  auto after = [&](DistanceOrder o, int its) {
    SimState<double> s = initialState<double>(rest);
    stretch(s, 1.2);
    DistanceParams p;
    p.order = o;
    p.iterations = its;
    SimDiagnostics d;
    solveConstraints(p, rl, ConstraintInputs<double>{}, off, s, &d);
    return maxRelError(rl, off, s);
  };
  EXPECT_GT(after(DistanceOrder::kJacobi, 10), after(DistanceOrder::kGaussSeidel, 10));
  EXPECT_LT(after(DistanceOrder::kJacobi, 40), after(DistanceOrder::kJacobi, 10));  // monotone
}

TEST(DistanceOrders, ToResidualModeStopsBelowTheStatedTolerance) {
  auto rest = bentStrand(30);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(rest);
  stretch(s, 1.5);
  DistanceParams p;
  p.tolerance = 1e-8;
  SimDiagnostics d;
  solveConstraints(p, rl, ConstraintInputs<double>{}, off, s, &d);
  EXPECT_LT(maxRelError(rl, off, s), 1e-8);
  EXPECT_GT(d.iterationsUsed, 1);
  EXPECT_LT(d.iterationsUsed, p.maxIterations);
  EXPECT_EQ(d.residualStop, ResidualStop::kConverged);
  EXPECT_LT(d.residual, 1e-8);
}

TEST(DistanceOrders, ToResidualModeStopsAndSaysSoWhereCollisionsFightTheLengths) {
  // Roots pinned at x = -2 and -1.5 inside a sphere of radius 3 centred on the second; the
  // free vertex's rest length is 2, so every point at that length lies inside the sphere:
  // the distance constraint pulls it to radius 2, the collision pushes it back to 3, and
  // the relative length error stays 0.5 forever. Before the stop it ran all 100,000
  // iterations; now the second window's rate (no decrease) stops it at 128.
  std::vector<Vec4f> rest{{-2, 0, 0, -1}, {-1.5f, 0, 0, -1}, {0.5f, 0, 0, 1}};
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(rest);
  Obstacle big;
  big.kind = Obstacle::Kind::kSphere;
  big.toHair = Mat4::scale(3, 3, 3) * Mat4::translation(-1.5, 0, 0);  // scale, then move (row vectors)
  big.toObject = big.toHair.inverse();
  ObstacleSet set;
  set.implicits = {big};
  set.prepare();
  ConstraintInputs<double> in;
  in.obstacles = &set;
  DistanceParams p;
  p.tolerance = 1e-6;
  SimDiagnostics d;
  solveConstraints(p, rl, in, off, s, &d);
  EXPECT_EQ(d.residualStop, ResidualStop::kStalled);
  EXPECT_EQ(d.iterationsUsed, 128);
  EXPECT_NEAR(d.residual, 0.5, 1e-12);  // |3 - 2| / 2, collisions last
  EXPECT_NEAR(s.pos[2].x, 1.5, 1e-12);
  // A solve that converges, but not within the iterations allowed, says it ran out
  // (fewer than two windows: no rate yet).
  auto bent = bentStrand(30);
  auto off2 = one(bent.size());
  auto rl2 = restLengths<double>(bent, off2);
  SimState<double> s2 = initialState<double>(bent);
  stretch(s2, 1.5);
  p.tolerance = 1e-12;
  p.maxIterations = 5;
  SimDiagnostics d2;
  solveConstraints(p, rl2, ConstraintInputs<double>{}, off2, s2, &d2);
  EXPECT_EQ(d2.residualStop, ResidualStop::kMaxIterations);
  EXPECT_EQ(d2.iterationsUsed, 5);
  EXPECT_GT(d2.residual, 1e-12);
}

TEST(DistanceOrders, XpbdStretchIsIndependentOfIterationCount) {
  // A chain hanging under gravity: with compliance, the converged stretch is a material
  // property (XPBD); plain PBD's stretch shrinks with more iterations.
  std::vector<Vec4f> rest;
  for (int i = 0; i < 10; ++i) rest.push_back(Vec4f(0, -float(i), 0, 0));
  setSdkPinFlags(rest);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  auto tipAfter = [&](DistanceOrder o, int its, double compliance) {
    SimState<double> s = initialState<double>(rest);
    IntegrateParams ip;
    ip.damping = 0.2;
    DistanceParams p;
    p.order = o;
    p.iterations = its;
    p.compliance = compliance;
    ConstraintInputs<double> in;
    in.dt = ip.dt;
    SimDiagnostics d;
    for (int step = 0; step < 400; ++step) {
      applyVerlet(ip, off, s);
      solveConstraints(p, rl, in, off, s, &d);
    }
    return -s.pos.back().y - 9.0;  // stretch of the whole chain
  };
  double x50 = tipAfter(DistanceOrder::kXpbd, 50, 1e-3), x400 = tipAfter(DistanceOrder::kXpbd, 400, 1e-3);
  // At rest each segment stretches by compliance x its tension: segment i (between
  // vertices i and i+1, i >= 1) holds the 9 - i unit masses below it, so the chain
  // stretches alpha g (8 + 7 + ... + 1) = 36 alpha g in all. Both iteration counts get there
  // (measured: 50 iterations 0.08% long, what they leave unconverged per step; 400 to six
  // digits): 0.5% and 1e-4 relative.
  const double expected = 36 * 1e-3 * length(IntegrateParams{}.gravity);
  std::printf("xpbd stretch: 50 iterations %.6f, 400 %.6f, analytic %.6f\n", x50, x400, expected);
  EXPECT_NEAR(x50, expected, 0.005 * expected);
  EXPECT_NEAR(x400, expected, 1e-4 * expected);
  double p5 = tipAfter(DistanceOrder::kGaussSeidel, 5, 0), p50 = tipAfter(DistanceOrder::kGaussSeidel, 50, 0);
  EXPECT_GT(p5, 2 * p50);
}

TEST(Shape, AngularAndSpringRestPosesAreFixedPoints) {
  auto rest = bentStrand(14);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  ShapeRest<double> sr = shapeRest<double>(rest, off);
  for (ShapeMethod m : {ShapeMethod::kAngular, ShapeMethod::kSdk11Springs}) {
    SimState<double> s = initialState<double>(rest);
    ShapeParams sp;
    sp.method = m;
    sp.stiffness = 1.0;
    if (m == ShapeMethod::kAngular) solveAngular<double>(sp, sr, Mat4::identity(), nullptr, rl, off, s);
    else { solveSdkSpringBatch<double>(0, sp, sr, nullptr, off, s); solveSdkSpringBatch<double>(1, sp, sr, nullptr, off, s); }
    for (size_t i = 0; i < rest.size(); ++i) EXPECT_NEAR(length(s.pos[i].xyz() - Vec3d(rest[i].xyz())), 0.0, 1e-12) << i;
  }
}

TEST(Shape, AngularConstraintsRestoreTheRestShapeUnderRotationOfTheHead) {
  // Rotate the whole rest strand with the head: the rotated pose is a fixed point too
  // (the root frame turns with the head; angles are relative).
  auto rest = bentStrand(10);
  auto off = one(rest.size());
  auto rl = restLengths<double>(rest, off);
  ShapeRest<double> sr = shapeRest<double>(rest, off);
  Mat4 head = Mat4::rotationY(0.7) * Mat4::rotationX(-0.3);
  SimState<double> s = initialState<double>(rest);
  for (auto& p : s.pos) p.setXyz(head.transformPoint(p.xyz()));
  SimState<double> before = s;
  ShapeParams sp;
  sp.method = ShapeMethod::kAngular;
  sp.stiffness = 1.0;
  solveAngular<double>(sp, sr, head, nullptr, rl, off, s);
  for (size_t i = 0; i < rest.size(); ++i) EXPECT_NEAR(length(s.pos[i].xyz() - before.pos[i].xyz()), 0.0, 1e-10);
  // A bent-away tip is pulled back toward the rest shape. Corrections are split equally
  // between the two free vertices (momentum preserving), so the shape returns over a few
  // passes, rotated as a whole about the pinned root.
  s.pos.back().y += 0.5;
  double bend0 = 0;
  auto bendError = [&](const SimState<double>& st) {
    double e = 0;
    for (size_t i = 1; i + 1 < rest.size(); ++i) {
      Vec3d u = normalize(st.pos[i].xyz() - st.pos[i - 1].xyz()), w = normalize(st.pos[i + 1].xyz() - st.pos[i].xyz());
      Vec3d u0 = normalize(before.pos[i].xyz() - before.pos[i - 1].xyz()), w0 = normalize(before.pos[i + 1].xyz() - before.pos[i].xyz());
      e = std::max(e, std::abs(dot(u, w) - dot(u0, w0)));
    }
    return e;
  };
  bend0 = bendError(s);
  for (int k = 0; k < 30; ++k) solveAngular<double>(sp, sr, head, nullptr, rl, off, s);
  EXPECT_LT(bendError(s), 0.01 * bend0);
}

TEST(Shape, SdkSpringBatchesTouchEachVertexOnce) {
  // Springs (i, i+2) of one batch are disjoint: a batch moves each vertex in at most one
  // spring, so with stiffness 1 every spring of the batch reaches its rest length.
  std::vector<Vec4f> rest;
  for (int i = 0; i < 11; ++i) rest.push_back(Vec4f(float(i), 0, 0, 0));
  setSdkPinFlags(rest, 0);
  auto off = one(rest.size());
  ShapeRest<double> sr = shapeRest<double>(rest, off);
  for (int batch = 0; batch < 2; ++batch) {
    SimState<double> s = initialState<double>(rest);
    for (size_t i = 0; i < rest.size(); ++i) s.pos[i].x = 1.5 * double(i);  // every spring stretched
    ShapeParams sp;
    sp.method = ShapeMethod::kSdk11Springs;
    sp.stiffness = 1.0;
    solveSdkSpringBatch<double>(batch, sp, sr, nullptr, off, s);
    for (uint32_t g = uint32_t(2 * batch); g + 2 < 11; g += 4)
      for (uint32_t i = g; i < g + 2 && i + 2 < 11; ++i) EXPECT_NEAR(s.pos[i + 2].x - s.pos[i].x, 2.0, 1e-12) << batch << " " << i;
  }
}

TEST(Frames, SdkFramesAreOrthonormalAndFollowTheStrand) {
  auto rest = bentStrand(12);
  auto off = one(rest.size());
  SimState<double> s = initialState<double>(rest);
  std::vector<Vec4d> f;
  updateFrames(0.1, off, s, &f);
  for (int k = 0; k < 200; ++k) updateFrames(0.1, off, s, &f);  // x converges to the segment
  for (size_t i = 0; i < rest.size(); ++i) {
    Vec3d x = f[3 * i].xyz(), y = f[3 * i + 1].xyz(), z = f[3 * i + 2].xyz();
    EXPECT_NEAR(length(x), 1, 1e-12);
    EXPECT_NEAR(dot(x, y), 0, 1e-12);
    EXPECT_NEAR(length(cross(x, y) - z), 0, 1e-12);
    size_t a = i + 1 < rest.size() ? i : i - 1;
    Vec3d seg = normalize(Vec3d(rest[a + 1].xyz()) - Vec3d(rest[a].xyz()));
    EXPECT_NEAR(dot(x, seg), 1.0, 1e-9);
  }
}

TEST(Collide, CapsulePushesAlongTheNormalOfTheNearestAxisPoint) {
  Obstacle c;
  c.kind = Obstacle::Kind::kCapsule;
  c.capsuleHalfLength = 2.0;
  c.toHair = Mat4::scale(0.5, 0.5, 0.5) * Mat4::translation(1, 0, 0);
  c.toObject = c.toHair.inverse();
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {1.2f, 0.3f, 0.0f, 0}, {1.0f, 1.1f, 0.0f, 1}};
  auto off = one(rest.size());
  SimState<double> s = initialState<double>(rest);
  uint64_t r = 0, d = 0;
  collideObstacles(std::vector<Obstacle>{c}, off, s, &r, &d);
  EXPECT_NEAR(s.pos[2].x, 1.5, 1e-7);  // radial from the axis point (1, 0.3, 0), radius 0.5
  EXPECT_NEAR(s.pos[2].y, 0.3, 1e-7);
  EXPECT_NEAR(s.pos[3].y, 1.5, 1e-7);  // beyond the end cap: pushed along +y from (1, 1, 0)
}

// The float implicit pass takes four vertices of a strand at a time in SSE lanes and a
// strand's last ones (or a one-vertex strand's) by the scalar code. A cloud of 600 points
// around two overlapping spheres (one scaled and turned) and a capsule, pushed as one strand
// and as 600 one-vertex strands, ends with the same bits and the same counts, centres
// (degenerate), pinned, NaN and NaN-w vertices included; and the cull's counterexample (below)
// holds in lanes: the vertex pushed out of A into B ends on B's surface.
TEST(Collide, FourLanePassIsBitIdenticalToTheScalarOne) {
  std::vector<Obstacle> obs(3);
  obs[0].toHair = Mat4::translation(0, 0, 0);
  obs[1].toHair = Mat4::scale(1.2, 0.8, 1.0) * Mat4::rotationZ(0.6) * Mat4::rotationX(-0.3) * Mat4::translation(1.3, 0.2, -0.1);
  obs[2].kind = Obstacle::Kind::kCapsule;
  obs[2].capsuleHalfLength = 1.5;
  obs[2].toHair = Mat4::scale(0.4, 0.4, 0.4) * Mat4::rotationX(1.1) * Mat4::translation(0, 1.2, 0.5);
  for (auto& o : obs) o.toObject = o.toHair.inverse();
  std::vector<Vec4f> cloud{{0, 0, 0, 1}, {1.3f, 0.2f, -0.1f, 1}, {0, 1.2f, 0.5f, 1}, {0.1f, 0.1f, 0.1f, -1},
                           {std::numeric_limits<float>::quiet_NaN(), 0, 0, 1}, {0.2f, 0.1f, 0, 0},
                           {0.3f, 0.2f, 0.1f, std::numeric_limits<float>::quiet_NaN()}};
  uint32_t seed = 777;
  auto next = [&] { seed = seed * 1664525u + 1013904223u; return float(seed >> 8) / float(1 << 24); };
  while (cloud.size() < 600) cloud.push_back(Vec4f(next() * 4.5f - 1.8f, next() * 4 - 1.5f, next() * 4 - 2, next() < 0.1f ? -1.0f : 1.0f));
  std::vector<uint32_t> apartOff{0};
  for (size_t i = 0; i < cloud.size(); ++i) apartOff.push_back(uint32_t(i + 1));
  SimState<float> joined = initialState<float>(cloud), apart = joined;
  uint64_t rj = 0, dj = 0, ra = 0, da = 0;
  collideObstacles(obs, one(cloud.size()), joined, &rj, &dj);
  collideObstacles(obs, apartOff, apart, &ra, &da);
  EXPECT_GT(rj, 50u);
  EXPECT_EQ(rj, ra);
  EXPECT_GE(dj, 1u);  // sphere A's centre
  EXPECT_EQ(dj, da);
  for (size_t i = 0; i < cloud.size(); ++i)
    EXPECT_TRUE(std::memcmp(&joined.pos[i], &apart.pos[i], sizeof(Vec4f)) == 0)
        << "vertex " << i << ": " << joined.pos[i].x << " " << joined.pos[i].y << " " << joined.pos[i].z << " against "
        << apart.pos[i].x << " " << apart.pos[i].y << " " << apart.pos[i].z;
  EXPECT_GE(joined.pos[0].y, 1.0f);  // A's centre: pushed along +y to its surface (then out of the capsule)
  // The counterexample in lanes: A at the origin, B at (1.9, 0, 0), the free vertex at 0.5.
  std::vector<Obstacle> ab(2);
  ab[1].toHair = Mat4::translation(1.9, 0, 0);
  for (auto& o : ab) o.toObject = o.toHair.inverse();
  std::vector<Vec4f> strand{{-2, 0, 0, -1}, {-1.5f, 0, 0, -1}, {0.5f, 0, 0, 1}, {-1, 0, 0, 1}};
  SimState<float> s = initialState<float>(strand);
  collideObstacles(ab, one(strand.size()), s, &rj, &dj);
  EXPECT_NEAR(s.pos[2].x, 0.9f, 1e-6f);
  EXPECT_EQ(s.pos[3].x, -1.0f);  // on A's surface: r^2 < 1 fails, not moved
}

TEST(Collide, CullKeepsAVertexPushedOutOfOneSphereIntoAnother) {
  // The review's counterexample: unit spheres A at the origin and B at (1.9, 0, 0); the
  // strand's box, x in [-2, 0.5], misses B's bounding sphere, so the strand-level cull
  // drops B. The free vertex at 0.5 is inside A, pushed to A's surface (1, 0, 0), which is
  // inside B; testing B after A (the order without any cull, and the SDK's) takes it to
  // B's surface at 1.9 - 1 = 0.9. Culled without the fix it stayed at 1, inside B.
  auto sphereAt = [](double x) {
    Obstacle o;
    o.kind = Obstacle::Kind::kSphere;
    o.toHair = Mat4::translation(x, 0, 0);
    o.toObject = o.toHair.inverse();
    return o;
  };
  std::vector<Vec4f> rest{{-2, 0, 0, -1}, {-1.5f, 0, 0, -1}, {0.5f, 0, 0, 1}};
  auto off = one(rest.size());
  SimState<double> s = initialState<double>(rest);
  ObstacleSet set;
  set.implicits = {sphereAt(0), sphereAt(1.9)};
  set.prepare();
  uint64_t r = 0, d = 0;
  collideObstacles(set, off, s, &r, &d);
  EXPECT_NEAR(s.pos[2].x, 0.9, 1e-12);  // 1 - (1 - 0.9): two exact pushes in double
  EXPECT_EQ(s.pos[2].y, 0.0);
  EXPECT_EQ(r, 2u);
}

TEST(Collide, NoMoveSpheresPullTowardRestClampedToUnitLength) {
  Obstacle face;
  face.labels = {"no-move"};
  face.toHair = Mat4::scale(10, 10, 10);
  face.toObject = face.toHair.inverse();
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0, 0, 0, 0}, {0, 0, 0, 1}};
  auto off = one(rest.size());
  SimState<double> s = initialState<double>(rest);
  s.pos[2].x = 1.0;  // 1 away from rest: moves by 0.525
  s.pos[3].x = 4.0;  // 4 away: 2.1, clamped to 1
  std::vector<Vec4d> restWorld;
  for (auto& r : rest) restWorld.push_back(Vec4d(r));
  applyNoMove({face}, 0.525, restWorld, off, s);
  EXPECT_NEAR(s.pos[2].x, 1.0 - 0.525, 1e-15);
  EXPECT_NEAR(s.pos[3].x, 3.0, 1e-15);
  // A no-move sphere does not push vertices out like an ordinary obstacle.
  uint64_t res = 0, deg = 0;
  collideObstacles(std::vector<Obstacle>{face}, off, s, &res, &deg);
  EXPECT_EQ(res, 0u);
}

TEST(Collide, MeshSdfPushesAPointInsideASphereMeshToItsSurface) {
  // An octahedron-refined sphere of radius 2 (closed mesh).
  TriMesh m;
  m.name = "ball";
  const int st = 24, sl = 48;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i <= st; ++i)
    for (int j = 0; j < sl; ++j) {
      double th = pi * i / st, ph = 2 * pi * j / sl;
      m.positions.push_back(Vec3f(Vec3d(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)) * 2.0));
    }
  for (int i = 0; i < st; ++i)
    for (int j = 0; j < sl; ++j) {
      uint32_t a = uint32_t(i * sl + j), b = uint32_t(i * sl + (j + 1) % sl), c = a + sl, d = b + sl;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  MeshSdfParams mp;
  mp.voxel = 0.05;
  mp.bandVoxels = 8;
  SdfField f = buildMeshSdf(m, mp);
  ASSERT_FALSE(f.empty());
  EXPECT_NEAR(f.sample(Vec3d(0, 1.8, 0), nullptr), -0.2, 0.03);
  EXPECT_NEAR(f.sample(Vec3d(2.2, 0, 0), nullptr), 0.2, 0.03);
  ObstacleSet set;
  set.sdf = &f;
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0.2f, 1.75f, 0.1f, 1}};
  auto off = one(rest.size());
  SimState<double> s = initialState<double>(rest);
  uint64_t r = 0, d = 0;
  collideObstacles(set, off, s, &r, &d);
  // The discretized surface sits within a voxel of radius 2 (faceted mesh, trilinear SDF).
  EXPECT_NEAR(length(s.pos[2].xyz()), 2.0, 0.05);
  EXPECT_EQ(r, 1u);
  // At any depth: the band is 8 voxels (0.4 units) outside, but the whole interior holds
  // distances, so a vertex 1.6 units deep and one at the very centre (a medial point, where
  // the gradient may vanish: pushed along +y then) both end on the surface. The tolerance is
  // the same voxel-scale one as above, doubled for the centre, where the SDF's gradient is
  // the least accurate (finite differences across the medial point).
  EXPECT_NEAR(f.sample(Vec3d(0, 0, 0), nullptr), -2.0, 0.05);
  std::vector<Vec4f> deep{{0, 0, 0, -1}, {0, 0, 0, -1}, {0.3f, -0.1f, 0.2f, 1}, {0, 0, 0, 1}};
  auto off2 = one(deep.size());
  SimState<double> s2 = initialState<double>(deep);
  r = 0;
  collideObstacles(set, off2, s2, &r, &d);
  EXPECT_NEAR(length(s2.pos[2].xyz()), 2.0, 0.05);
  EXPECT_NEAR(length(s2.pos[3].xyz()), 2.0, 0.1);
  EXPECT_EQ(r, 2u);
  // The interior-box cull never changes a bit: points on a lattice through the grid and
  // past it, pushed with the cull and without (an unindexed copy of the field), agree; and
  // the cull does cull (the ball's interior box is within 2 units, the lattice reaches 3).
  ASSERT_TRUE(f.interiorIndexed);
  SdfField unindexed = f;
  unindexed.interiorIndexed = false;
  std::vector<Vec4f> lattice;
  size_t culled = 0;
  for (int i = -6; i <= 6; ++i)
    for (int j = -6; j <= 6; ++j)
      for (int k = -6; k <= 6; ++k) {
        const Vec3f q(0.5f * i + 0.013f * j, 0.5f * j + 0.007f * k, 0.5f * k);
        lattice.push_back(Vec4f(q, 1));
        culled += !f.mayBeInside(Vec3d(q));
      }
  EXPECT_GT(culled, lattice.size() / 3);
  auto offL = one(lattice.size());
  SimState<float> withCull = initialState<float>(lattice), without = withCull;
  ObstacleSet other = set;
  other.sdf = &unindexed;
  uint64_t r1 = 0, r2 = 0, d1 = 0, d2 = 0;
  collideObstacles(set, offL, withCull, &r1, &d1);
  collideObstacles(other, offL, without, &r2, &d2);
  EXPECT_GT(r1, 0u);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(std::memcmp(withCull.pos.data(), without.pos.data(), withCull.pos.size() * sizeof(Vec4f)), 0);

  // The hair-space box around the interior (the field's box mapped by a turned and moved
  // head) skips no vertex that collides: shells from 1.9 to 2.1 units around the ball's
  // centre in hair space, in 400 directions each, pushed with the cull and without, agree
  // bit for bit (a shell at 4 units is outside the box); the field's own box is the ball's
  // interior, one voxel wider.
  const Mat4 toHair = Mat4::rotationX(0.4) * Mat4::rotationY(-0.7) * Mat4::rotationZ(0.25) * Mat4::translation(3.0, -1.5, 2.0);
  set.sdfToHair = other.sdfToHair = toHair;
  set.hairToSdf = other.hairToSdf = toHair.inverse();
  // The box is in use for such a head (its LU inverse need not end in exactly (0,0,0,1)):
  // bounded, about the ball's radius (2 units and a voxel) around the moved centre.
  const SdfHairBox turned = sdfHairBox(set);
  const Vec3d centre = toHair.transformPoint(Vec3d(0, 0, 0));
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(turned.hi[a] - centre[a], 4.0) << a;  // the 8 corners of a turned cube: at most sqrt(3) x 2.1
    EXPECT_GT(turned.hi[a] - centre[a], 2.0) << a;
    EXPECT_LT(centre[a] - turned.lo[a], 4.0) << a;
    EXPECT_GT(centre[a] - turned.lo[a], 2.0) << a;
  }
  std::vector<Vec4f> shells;
  for (double radius : {1.9, 1.95, 1.99, 2.0, 2.01, 2.05, 2.1, 4.0})
    for (int k = 0; k < 400; ++k) {
      const double z = 1 - (k + 0.5) / 200.0, rho = std::sqrt(1 - z * z), ph = 2.399963 * k;
      shells.push_back(Vec4f(Vec3f(toHair.transformPoint(Vec3d(rho * std::cos(ph), z, rho * std::sin(ph)) * radius)), 1));
    }
  auto offS = one(shells.size());
  SimState<float> boxed = initialState<float>(shells), unboxed = boxed;
  r1 = r2 = 0;
  collideObstacles(set, offS, boxed, &r1, &d1);
  collideObstacles(other, offS, unboxed, &r2, &d2);
  EXPECT_GT(r1, 1000u);  // the shells inside the surface
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(std::memcmp(boxed.pos.data(), unboxed.pos.data(), boxed.pos.size() * sizeof(Vec4f)), 0);
  // Transforms that do not undo each other (a singular head's "inverse" is the identity)
  // keep every vertex tested: here the box would lie 5 units away from where the field is
  // sampled, and the pushes still equal the unindexed field's.
  set.sdfToHair = other.sdfToHair = Mat4::translation(5, 0, 0);
  set.hairToSdf = other.hairToSdf = Mat4::identity();
  std::vector<Vec4f> near;
  for (int k = 0; k < 400; ++k) {
    const double z = 1 - (k + 0.5) / 200.0, rho = std::sqrt(1 - z * z), ph = 2.399963 * k;
    near.push_back(Vec4f(Vec3f(Vec3d(rho * std::cos(ph), z, rho * std::sin(ph)) * 1.9), 1));
  }
  EXPECT_EQ(sdfHairBox(set).hi.x, SdfHairBox::kInf);  // unbounded: every vertex tested
  SimState<float> mismatched = initialState<float>(near), reference = mismatched;
  r1 = r2 = 0;
  collideObstacles(set, one(near.size()), mismatched, &r1, &d1);
  collideObstacles(other, one(near.size()), reference, &r2, &d2);
  EXPECT_EQ(r1, 400u);  // all inside the ball
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(std::memcmp(mismatched.pos.data(), reference.pos.data(), near.size() * sizeof(Vec4f)), 0);
  // A projective head (fourth column not (0,0,0,1)): an identity sdfToHair with m[3][3] = 0
  // times hairToSdf = translation(5,0,0) is the identity in its first three columns as 4x4
  // matrices, yet transformPoint, which ignores the fourth column, samples the field 5 units
  // over; the affine maps do not undo each other, so every vertex is tested (the ball sits
  // at -5 in hair space here).
  Mat4 projective = Mat4::identity();
  projective.m[3][3] = 0;
  set.sdfToHair = other.sdfToHair = projective;
  set.hairToSdf = other.hairToSdf = Mat4::translation(5, 0, 0);
  EXPECT_EQ(sdfHairBox(set).hi.x, SdfHairBox::kInf);
  for (Vec4f& v : near) v.x -= 5;
  SimState<float> proj = initialState<float>(near), projRef = proj;
  r1 = r2 = 0;
  collideObstacles(set, one(near.size()), proj, &r1, &d1);
  collideObstacles(other, one(near.size()), projRef, &r2, &d2);
  EXPECT_EQ(r1, 400u);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(std::memcmp(proj.pos.data(), projRef.pos.data(), near.size() * sizeof(Vec4f)), 0);
  Vec3d lo, hi;
  f.interiorBounds(&lo, &hi);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], -2.0 - 2 * mp.voxel, 2 * mp.voxel) << a;  // the ball's interior, one voxel wider
    EXPECT_NEAR(hi[a], 2.0 + 2 * mp.voxel, 2 * mp.voxel) << a;
  }
}

TEST(DistanceOrders, FusedPerStrandLoopIsBitIdenticalToBatchByBatch) {
  // solveConstraints runs all iterations of a strand in one task unless an observer wants
  // the state between batches; both paths must give the same bits for every order.
  std::vector<Vec4f> all;
  std::vector<uint32_t> off{0};
  for (int s = 0; s < 40; ++s) {
    auto st = bentStrand(6 + s % 9, 1.0f + 0.05f * s);
    all.insert(all.end(), st.begin(), st.end());
    off.push_back(uint32_t(all.size()));
  }
  auto rl = restLengths<float>(all, off);
  ShapeRest<float> sr = shapeRest<float>(all, off);
  Obstacle ball;
  ball.toHair = Mat4::scale(1.5, 1.5, 1.5) * Mat4::translation(1, -2, 0);
  ball.toObject = ball.toHair.inverse();
  ObstacleSet set;
  set.implicits = {ball};
  set.prepare();
  for (DistanceOrder o : {DistanceOrder::kEvenOdd, DistanceOrder::kGaussSeidel, DistanceOrder::kJacobi, DistanceOrder::kXpbd}) {
    for (ShapeMethod m : {ShapeMethod::kNone, ShapeMethod::kAngular, ShapeMethod::kSdk11Springs}) {
      DistanceParams p;
      p.order = o;
      p.iterations = 7;
      p.compliance = 1e-4;
      ShapeParams sp;
      sp.method = m;
      ConstraintInputs<float> in;
      in.obstacles = &set;
      in.shape = &sp;
      in.shapeRest = &sr;
      SimState<float> a = initialState<float>(all), b = a;
      stretch(a, 1.3);
      stretch(b, 1.3);
      SimDiagnostics da, db;
      solveConstraints(p, rl, in, off, a, &da);
      SimObserver<float> noop = [](const std::string&, const SimState<float>&) {};
      in.observe = &noop;
      solveConstraints(p, rl, in, off, b, &db);
      EXPECT_EQ(std::memcmp(a.pos.data(), b.pos.data(), a.pos.size() * sizeof(Vec4f)), 0) << distanceOrderName(o) << " shape " << int(m);
      EXPECT_EQ(da.collisionsResolved, db.collisionsResolved);
    }
  }
}
