// Simulation skeleton: analytic answers for each sub-stage.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>

#include "core/rng.h"
#include "sim/sim.h"
#include "sim/fluid.h"

using namespace hairref;

namespace {
// A strand along +x with unit segments; first two pinned.
std::vector<Vec4f> straightStrand(int n, Vec3f dir = {1, 0, 0}, float seg = 1.0f) {
  std::vector<Vec4f> s;
  for (int i = 0; i < n; ++i) s.push_back(Vec4f(dir * (seg * float(i)), 0.0f));
  setSdkPinFlags(s);
  return s;
}
std::vector<uint32_t> offsetsFor(const std::vector<std::vector<Vec4f>>& strands, std::vector<Vec4f>* all) {
  std::vector<uint32_t> off{0};
  for (auto& s : strands) {
    all->insert(all->end(), s.begin(), s.end());
    off.push_back(uint32_t(all->size()));
  }
  return off;
}
Obstacle sphere(Vec3d c, Vec3d r) {
  Obstacle o;
  o.toHair = Mat4::scale(r.x, r.y, r.z) * Mat4::translation(c.x, c.y, c.z);
  o.toObject = o.toHair.inverse();
  return o;
}
}  // namespace

TEST(Verlet, FreeParticleMatchesClosedForm) {
  // x_{n+1} = x_n + (1-c)(x_n - x_{n-1}) + g dt^2. From rest: x1 = x0 + g dt^2 exactly.
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0, 0, 0, 1}};
  std::vector<uint32_t> off{0, 3};
  SimState<double> s = initialState<double>(rest);
  IntegrateParams p;
  p.dt = 0.1;
  p.damping = 0.25;
  p.gravity = {0, -10, 0};
  applyVerlet(p, off, s);
  EXPECT_DOUBLE_EQ(s.pos[2].y, -10 * 0.1 * 0.1);
  EXPECT_EQ(s.pos[0].y, 0.0);  // pinned untouched
  applyVerlet(p, off, s);
  EXPECT_NEAR(s.pos[2].y, -0.1 + 0.75 * -0.1 - 0.1, 1e-15);
}

TEST(Distance, RestPoseIsABitwiseFixedPoint) {
  std::vector<Vec4f> all;
  auto off = offsetsFor({straightStrand(7, normalize(Vec3f(1, 2, 3)), 0.37f), straightStrand(4)}, &all);
  auto rest = restLengths<float>(all, off);
  SimState<float> s = initialState<float>(all);
  // Rest lengths are computed exactly as the constraint computes |Q - P|, so the rest
  // pose does not move by a single bit.
  SimDiagnostics d;
  solveConstraints(DistanceParams{20}, rest, static_cast<const std::vector<Obstacle>*>(nullptr), off, s, &d);
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(s.pos[i], Vec4f(all[i])) << i;
}

// The float even/odd batch solves four constraints of a strand at once in SSE lanes and a
// strand's last ones (and a two-vertex strand's one) by the scalar code: the same pairs,
// once in one long strand and once as two-vertex strands, end with the same bits and the
// same degenerate count, special values included (pinned ends, -0, zero and sub-epsilon
// lengths, NaN and infinite coordinates, a NaN w, denormals) and 202 random pairs, in the
// even batch and in the odd one.
TEST(Distance, FourLaneBatchIsBitIdenticalToTheScalarConstraint) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<std::array<Vec4f, 2>> pairs{
      {Vec4f(0, 0, 0, 1), Vec4f(2, 0, 0, 1)},          {Vec4f(0, 0, 0, -1), Vec4f(0.3f, 0.1f, 0, 1)},
      {Vec4f(1, 2, 3, 1), Vec4f(1.5f, 2, 3, -1)},      {Vec4f(-0.0f, 0, -0.0f, -1), Vec4f(1, 1, 1, -1)},
      {Vec4f(5, 5, 5, 1), Vec4f(5, 5, 5, 1)},          {Vec4f(0, 0, 0, 1), Vec4f(3e-8f, 0, 0, 1)},
      {Vec4f(nan, 0, 0, 1), Vec4f(1, 0, 0, 1)},        {Vec4f(0, 0, 0, 1), Vec4f(inf, 0, 0, 1)},
      {Vec4f(0, 0, 0, nan), Vec4f(0, 2, 0, 1)},        {Vec4f(1e-40f, 0, 0, 1), Vec4f(0, 1e-39f, 0, 1)},
      {Vec4f(-0.0f, -0.0f, -0.0f, 1), Vec4f(0, 0, 0, -1)}, {Vec4f(1, 1, 1, 0), Vec4f(-1, -1, -1, 0)}};
  uint32_t seed = 12345;
  auto next = [&] { seed = seed * 1664525u + 1013904223u; return float(seed >> 8) / float(1 << 24) * 4.0f - 2.0f; };
  for (int k = 0; k < 202; ++k) {  // 214 pairs: 53 lane groups and a tail of 2 in the scalar code
    pairs.push_back({Vec4f(next(), next(), next(), next() < -1.5f ? -1.0f : 1.0f), Vec4f(next(), next(), next(), next() < -1.5f ? -1.0f : 1.0f)});
  }
  std::vector<float> restOf;
  for (size_t k = 0; k < pairs.size(); ++k) restOf.push_back(k % 3 == 0 ? 1.0f : 0.25f + 0.01f * float(k % 50));
  // One strand holding every pair (even batch: (0,1), (2,3), ...), and two-vertex strands.
  SimState<float> joined, apart;
  std::vector<float> restJoined, restApart;
  std::vector<uint32_t> offJoined{0, uint32_t(2 * pairs.size())}, offApart{0};
  for (size_t k = 0; k < pairs.size(); ++k) {
    for (int e = 0; e < 2; ++e) {
      joined.pos.push_back(pairs[k][e]);
      apart.pos.push_back(pairs[k][e]);
    }
    restJoined.insert(restJoined.end(), {restOf[k], 0.5f});
    restApart.insert(restApart.end(), {restOf[k], 0.0f});
    offApart.push_back(uint32_t(2 * (k + 1)));
  }
  joined.prev = joined.pos;
  apart.prev = apart.pos;
  uint64_t degJoined = 0, degApart = 0;
  solveDistanceBatch(0, restJoined, offJoined, joined, &degJoined);
  solveDistanceBatch(0, restApart, offApart, apart, &degApart);
  EXPECT_EQ(degJoined, degApart);
  EXPECT_GE(degApart, 2u);  // the coincident and the sub-epsilon pair
  ASSERT_EQ(joined.pos.size(), apart.pos.size());
  EXPECT_EQ(std::memcmp(joined.pos.data(), apart.pos.data(), joined.pos.size() * sizeof(Vec4f)), 0);
  for (size_t i = 0; i < joined.pos.size(); ++i) {
    const Vec4f &a = joined.pos[i], &b = apart.pos[i];
    EXPECT_TRUE(std::memcmp(&a, &b, sizeof a) == 0) << "vertex " << i << " (pair " << i / 2 << "): " << a.x << " " << a.y << " "
                                                   << a.z << " against " << b.x << " " << b.y << " " << b.z;
  }
  EXPECT_EQ(joined.pos[1].x, 1.5f);  // hand-evaluated: length 2, rest 1, each end half of delta 1
  EXPECT_EQ(joined.pos[0].x, 0.5f);
  // The odd batch: the same pairs behind one pinned vertex, so (1, 2), (3, 4), ... are they.
  SimState<float> odd;
  odd.pos.push_back(Vec4f(9, 9, 9, -1));
  std::vector<float> restOdd{0.5f};
  for (size_t k = 0; k < pairs.size(); ++k) {
    odd.pos.insert(odd.pos.end(), {pairs[k][0], pairs[k][1]});
    restOdd.insert(restOdd.end(), {restOf[k], 0.5f});
  }
  odd.prev = odd.pos;
  uint64_t degOdd = 0;
  solveDistanceBatch(1, restOdd, std::vector<uint32_t>{0, uint32_t(odd.pos.size())}, odd, &degOdd);
  EXPECT_EQ(degOdd, degApart);
  EXPECT_EQ(std::memcmp(odd.pos.data() + 1, apart.pos.data(), apart.pos.size() * sizeof(Vec4f)), 0);
  EXPECT_EQ(odd.pos[0], Vec4f(9, 9, 9, -1));
}

TEST(Distance, FreePinnedMovesFreeByFullDeltaFreeFreeSplitsHalf) {
  // Strand 0-1 pinned, 2, 3 free; stretch segment (1,2) to length 3 (rest 1).
  std::vector<Vec4f> rest = straightStrand(4);
  std::vector<uint32_t> off{0, 4};
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(rest);
  s.pos[2].x = 4;  // was 2
  s.pos[3].x = 5;  // was 3; segment (2,3) keeps length 1
  solveDistanceBatch(1, rl, off, s);  // odd batch: (1,2) only (pairs (1,2),(3,4)...)
  EXPECT_DOUBLE_EQ(s.pos[2].x, 2.0);  // free/pinned: the free one moves the whole delta
  EXPECT_DOUBLE_EQ(s.pos[3].x, 5.0);
  solveDistanceBatch(0, rl, off, s);  // even: (0,1) pinned/pinned, (2,3) free/free
  EXPECT_DOUBLE_EQ(s.pos[2].x, 3.0);  // (2,3) had length 3: each moves half of delta = 2
  EXPECT_DOUBLE_EQ(s.pos[3].x, 4.0);
}

TEST(Distance, DegenerateZeroLengthSegmentIsCountedNotNaN) {
  std::vector<Vec4f> rest = straightStrand(4);
  std::vector<uint32_t> off{0, 4};
  auto rl = restLengths<float>(rest, off);
  SimState<float> s = initialState<float>(rest);
  s.pos[3] = s.pos[2];
  uint64_t degen = 0;
  solveDistanceBatch(0, rl, off, s, &degen);
  EXPECT_EQ(degen, 1u);
  for (auto& p : s.pos) EXPECT_TRUE(isFinite(p.xyz()));
}

TEST(Verlet, PinnedStrandUnderGravitySettlesStraightDownAtRestLengths) {
  // A horizontal strand pinned at its first two vertices... the SDK rule pins two, so the
  // strand starts vertical segment (0,1) pointing down and the rest sideways.
  std::vector<Vec4f> rest;
  for (int i = 0; i < 10; ++i) rest.push_back(i < 2 ? Vec4f(0, -float(i), 0, 0) : Vec4f(float(i - 1), -1, 0, 0));
  setSdkPinFlags(rest);
  std::vector<uint32_t> off{0, 10};
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(rest);
  IntegrateParams ip;
  ip.damping = 0.05;
  SimDiagnostics d;
  for (int step = 0; step < 3000; ++step) {
    applyVerlet(ip, off, s);
    solveConstraints(DistanceParams{50}, rl, nullptr, off, s, &d);
  }
  // Straight down: the swing has died out (damping 0.05 over 3000 steps).
  for (int i = 2; i < 10; ++i) EXPECT_NEAR(s.pos[i].x, 0.0, 1e-9) << i;
  // With a finite iteration count each step leaves the stretch that gravity added and the
  // batches did not remove (a known PBD bias, measured by the convergence studies); it is
  // small and bounded...
  for (int i = 2; i < 10; ++i) EXPECT_NEAR(s.pos[i].y, -double(i), 0.05) << i;
  // ...and the rest lengths are the fixed point the constraints converge to.
  solveConstraints(DistanceParams{5000}, rl, nullptr, off, s, &d);
  for (int i = 2; i < 10; ++i) EXPECT_NEAR(s.pos[i].y, -double(i), 1e-9) << i;
}

TEST(Collide, PointInsideUnitSphereGoesExactlyToSurface) {
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0.3f, 0.1f, -0.2f, 0}, {0, 0, 0, 1}};
  std::vector<uint32_t> off{0, 4};
  SimState<double> s = initialState<double>(rest);
  std::vector<Obstacle> obs{sphere({0, 0, 0}, {1, 1, 1})};
  uint64_t res = 0, deg = 0;
  collideObstacles(obs, off, s, &res, &deg);
  EXPECT_NEAR(length(s.pos[2].xyz()), 1.0, 1e-15);
  Vec3d dir = normalize(Vec3d(0.3f, 0.1f, -0.2f));
  EXPECT_NEAR(s.pos[2].x, dir.x, 1e-15);
  EXPECT_EQ(deg, 1u);  // vertex 3 sits exactly at the centre: pushed along +y, counted
  EXPECT_NEAR(s.pos[3].y, 1.0, 1e-15);
  EXPECT_EQ(res, 2u);
  EXPECT_EQ(s.pos[0].xyz(), Vec3d(0, 0, 0));  // pinned vertices are not collided
}

TEST(Collide, EllipsoidPushOutLandsOnSurfaceInFloat) {
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {1.0f, 2.5f, 3.0f, 1}};
  std::vector<uint32_t> off{0, 3};
  SimState<float> s = initialState<float>(rest);
  std::vector<Obstacle> obs{sphere({1, 2, 3}, {2.4, 2.8, 3.0})};
  uint64_t res = 0, deg = 0;
  collideObstacles(obs, off, s, &res, &deg);
  Vec3d q = obs[0].toObject.transformPoint(Vec3d(s.pos[2].xyz()));
  EXPECT_NEAR(length(q), 1.0, 1e-6);
  EXPECT_NEAR(s.pos[2].y, 2.0 + 2.8, 1e-5);  // straight up along y
}

TEST(Collide, CylinderShorterExit) {
  Obstacle c = sphere({0, 0, 0}, {1, 1, 1});
  c.kind = Obstacle::Kind::kCylinder;
  std::vector<Vec4f> rest{{0, 0, 0, -1}, {0, 0, 0, -1}, {0.9f, 0.0f, 0.0f, 0}, {0.0f, 0.45f, 0.1f, 1}};
  std::vector<uint32_t> off{0, 4};
  SimState<double> s = initialState<double>(rest);
  uint64_t r = 0, d = 0;
  collideObstacles({c}, off, s, &r, &d);
  EXPECT_NEAR(s.pos[2].x, 1.0, 1e-7);  // radial exit 0.1 < axial 0.5
  EXPECT_NEAR(s.pos[3].y, 0.5, 1e-7);  // axial exit 0.05 < radial 0.9
  EXPECT_NEAR(s.pos[3].z, 0.1, 1e-7);
}

// The bend angle's error at every inner vertex against the rest bends, the bends beside a
// non-finite vertex left out (not the angle of a zero direction, which would read 0 or pi):
// a straight strand bent 90 degrees at vertex 1 and 45 at vertices 2 and 3; then that bent
// pose as the rest, with NaN on either side of a bend.
TEST(Measure, ReportsTheLargestBendAngleErrorAndSkipsBendsBesideANonFiniteVertex) {
  const double pi = 3.14159265358979323846;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Vec4f> straight{{0, 0, 0, 1}, {1, 0, 0, 1}, {2, 0, 0, 1}, {3, 0, 0, 1}, {4, 0, 0, 1}};
  std::vector<Vec4f> bent{{0, 0, 0, 1}, {1, 0, 0, 1}, {1, 1, 0, 1}, {2, 2, 0, 1}, {2, 3, 0, 1}};
  std::vector<uint32_t> off{0, 5};
  auto rl = restLengths<double>(straight, off);
  const RestBends restStraight = restBends(straight, off), restBent = restBends(bent, off);
  for (double b : restStraight.angle) EXPECT_EQ(b, 0.0);
  EXPECT_NEAR(restBent.angle[1], pi / 2, 1e-7);  // float positions: the angle to float rounding
  EXPECT_NEAR(restBent.angle[3], pi / 4, 1e-7);
  SimState<double> s = initialState<double>(bent);
  SimDiagnostics d;
  measure(rl, nullptr, off, s, &d, &restStraight, 1.0);
  EXPECT_NEAR(d.maxAngleError, pi / 2, 1e-15);
  measure(rl, nullptr, off, s, &d, &restBent, 1.0);
  EXPECT_EQ(d.maxAngleError, 0.0);  // the rest pose itself
  s.pos[0].x = nan;  // vertex 1's bend is unknown; 2 and 3 are at rest
  measure(rl, nullptr, off, s, &d, &restBent, 1.0);
  EXPECT_EQ(d.maxAngleError, 0.0);
  s.pos[0].x = 0;
  s.pos[4].y = nan;  // vertex 3's bend is unknown
  measure(rl, nullptr, off, s, &d, &restBent, 1.0);
  EXPECT_EQ(d.maxAngleError, 0.0);
  EXPECT_EQ(d.nonFinite, 1u);
  s.pos[4] = Vec4d(3, 1, 0, 1);  // vertex 3 now bends 90 degrees: 45 from its rest
  s.pos[1].y = std::numeric_limits<double>::infinity();  // the bends at vertices 1 and 2
  measure(rl, nullptr, off, s, &d, &restBent, 1.0);
  EXPECT_NEAR(d.maxAngleError, pi / 4, 1e-7);
}

// measure evaluates atan2 only for the bends whose error can be a strand's largest (ordered
// by the cosine of the error); the maximum must be the bits of evaluating every bend.
// Strands of 2 to 40 vertices, random walks bent little and much against a rest pose
// nearby or far off (errors near 0, near pi and tied), with zero-length segments, a NaN
// and an infinite vertex, each against the largest |atan2(|u x w|, u . w) - rest| over all
// bends, the expression measure had before.
TEST(Measure, LargestBendErrorIsTheBitsOfEvaluatingEveryBend) {
  std::vector<Vec4f> rest, now;
  std::vector<uint32_t> off{0};
  for (int st = 0; st < 400; ++st) {
    const int n = 2 + st % 39;
    const double bendRest = st % 3 == 0 ? 0.05 : 1.5, bendNow = st % 4 == 0 ? 0.01 : 2.5;
    Vec3d p(0, 0, 0), q(0, 0, 0);
    for (int k = 0; k < n; ++k) {
      rest.push_back(Vec4f(Vec3f(p), 1));
      Vec3d moved = st % 5 == 0 ? p : q;  // a fifth of the strands at rest
      if (st % 7 == 0 && k == n / 2) moved = Vec3d(now.empty() ? Vec3d(0, 0, 0) : Vec3d(now.back().xyz()));  // zero length
      now.push_back(Vec4f(Vec3f(moved), 1));
      auto r = [&](uint32_t draw) { return double(uniform01(RngKey{20261218, uint32_t(st), uint32_t(k)}, draw)) - 0.5; };
      p = p + Vec3d(1, bendRest * r(0), bendRest * r(1));
      q = q + Vec3d(1, bendNow * r(2), bendNow * r(3));
    }
    off.push_back(uint32_t(rest.size()));
  }
  now[off[11] + 3].y = std::numeric_limits<float>::quiet_NaN();
  now[off[12] + 1].x = std::numeric_limits<float>::infinity();
  const RestBends rb = restBends(rest, off);
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(now);
  SimDiagnostics d;
  double all = 0;
  for (size_t st = 0; st + 1 < off.size(); ++st) {
    double strandMax = 0;
    for (uint32_t i = off[st] + 1; i + 1 < off[st + 1]; ++i) {
      const Vec3d a(s.pos[i - 1].xyz()), b(s.pos[i].xyz()), c(s.pos[i + 1].xyz());
      if (!isFinite(a) || !isFinite(b) || !isFinite(c)) continue;
      const Vec3d u = normalize(b - a), w = normalize(c - b);
      const double ang = std::atan2(length(cross(u, w)), dot(u, w));
      if (std::isfinite(ang)) strandMax = std::max(strandMax, std::abs(ang - rb.angle[i]));
    }
    // One strand at a time, so that a strand's maximum that the others hide is checked too.
    std::vector<uint32_t> one{0, off[st + 1] - off[st]};
    std::vector<double> rlOne(rl.begin() + off[st], rl.begin() + off[st + 1]);
    RestBends rbOne;
    rbOne.angle.assign(rb.angle.begin() + off[st], rb.angle.begin() + off[st + 1]);
    rbOne.cos.assign(rb.cos.begin() + off[st], rb.cos.begin() + off[st + 1]);
    rbOne.sin.assign(rb.sin.begin() + off[st], rb.sin.begin() + off[st + 1]);
    SimState<double> sOne;
    sOne.pos.assign(s.pos.begin() + off[st], s.pos.begin() + off[st + 1]);
    sOne.prev = sOne.pos;
    measure(rlOne, nullptr, one, sOne, &d, &rbOne, 1.0);
    EXPECT_EQ(std::memcmp(&d.maxAngleError, &strandMax, sizeof(double)), 0) << "strand " << st << ": " << d.maxAngleError << " against " << strandMax;
    all = std::max(all, strandMax);
  }
  measure(rl, nullptr, off, s, &d, &rb, 1.0);
  EXPECT_EQ(std::memcmp(&d.maxAngleError, &all, sizeof(double)), 0);
  EXPECT_GT(all, 1.0);
  // A double state can hold segments whose length squared overflows (1e160: the direction
  // reads 0, atan2(0, 0) = 0) or is subnormal (1e-160: the direction is not of length 1):
  // such bends are evaluated, not ordered by c. Here the bend at vertex 4, before the long
  // segment, would have the smallest c (0), set the record with its error against the rest
  // bend (atan 0.5 = 0.46) and hide the 45-degree bend at vertex 2 (c = 0.71, error 0.785).
  std::vector<Vec4f> line{{0, 0, 0, 1}, {1, 0, 0, 1}, {2, 0, 0, 1}, {3, 0, 0, 1}, {4, 0, 0, 1}, {5, 0.5f, 0, 1}};
  std::vector<uint32_t> offLine{0, 6};
  const RestBends rbLine = restBends(line, offLine);
  auto rlLine = restLengths<double>(line, offLine);
  for (double far : {1e160, 1e-160}) {
    SimState<double> e = initialState<double>(line);
    e.pos[3] = Vec4d(3, 1, 0, 1);  // vertex 2 bends 45 degrees, vertex 3 not at all
    e.pos[4] = Vec4d(4, 2, 0, 1);
    e.pos[5] = Vec4d(4, 2 + far, 0, 1);
    if (far < 1) e.pos[5] = Vec4d(4 + far, 2, 0, 1);  // 2 + 1e-160 would round to 2
    double expect = 0;
    for (uint32_t i = 1; i + 1 < 6; ++i) {
      const Vec3d u = normalize(Vec3d(e.pos[i].xyz()) - Vec3d(e.pos[i - 1].xyz())),
                  w = normalize(Vec3d(e.pos[i + 1].xyz()) - Vec3d(e.pos[i].xyz()));
      expect = std::max(expect, std::abs(std::atan2(length(cross(u, w)), dot(u, w)) - rbLine.angle[i]));
    }
    measure(rlLine, nullptr, offLine, e, &d, &rbLine, 1.0);
    EXPECT_EQ(std::memcmp(&d.maxAngleError, &expect, sizeof(double)), 0) << far << ": " << d.maxAngleError << " against " << expect;
    EXPECT_NEAR(expect, 0.7853981633974483, 1e-15) << far;
  }
}

TEST(Measure, ReportsLengthErrorPenetrationAndNonFinite) {
  std::vector<Vec4f> rest = straightStrand(3);
  std::vector<uint32_t> off{0, 3};
  auto rl = restLengths<double>(rest, off);
  SimState<double> s = initialState<double>(rest);
  s.pos[2].x = 2.5;  // segment (1,2): length 1.5 vs 1
  std::vector<Obstacle> obs{sphere({2.5, 0, 0}, {0.5, 0.5, 0.5})};
  SimDiagnostics d;
  measure(rl, &obs, off, s, &d);
  EXPECT_DOUBLE_EQ(d.maxRelLengthError, 0.5);
  EXPECT_DOUBLE_EQ(d.rmsRelLengthError, std::sqrt(0.25 / 2));
  EXPECT_EQ(d.penetratingVertices, 1u);
  EXPECT_DOUBLE_EQ(d.maxPenetration, 0.5);  // at the centre: 0.5 to the surface along +y
  s.pos[2].y = std::numeric_limits<double>::quiet_NaN();
  measure(rl, &obs, off, s, &d);
  EXPECT_EQ(d.nonFinite, 1u);
}

TEST(Wind, UniformWindStaysUniformUnderAdvectionAndProjection) {
  WindParams p;
  p.grid = 12;
  p.ambient = {0.3, -0.7, 1.1};  // not powers of two, so a lerp written another way shows
  p.impulse = 0.0;
  p.hairObstacles = false;
  p.implicitObstacles = false;
  WindFluid f(p, GridFrame::around(12, {-1, -1, -1}, {1, 2, 3}, 0.1));
  for (int frame = 0; frame < 5; ++frame) {
    WindDiagnostics d = f.step(uint64_t(frame), {0, 0, 0}, {}, nullptr);
    EXPECT_EQ(d.maxDivergence, 0.0);
  }
  for (const Vec3f& v : f.velocity()) {
    // Advecting a constant field interpolates equal values: each lerp a + (b - a) t of
    // a = b is a exactly, so the field stays the ambient bit for bit.
    ASSERT_EQ(v.x, 0.3f);
    ASSERT_EQ(v.y, -0.7f);
    ASSERT_EQ(v.z, 1.1f);
  }
  std::vector<Vec4f> pos{{0, 0, 0, 0}, {0.3f, 1.7f, 2.9f, 1}};
  std::vector<Vec3f> acc;
  f.sample(pos, &acc);
  EXPECT_EQ(acc[1].z, 1.1f);
}

TEST(HeadTransform, PinnedVerticesFollowFreeOnesDoNot) {
  std::vector<Vec4f> rest = straightStrand(4);
  std::vector<uint32_t> off{0, 4};
  SimState<double> s = initialState<double>(rest);
  applyHeadTransform(Mat4::translation(0, 5, 0), rest, off, s);
  EXPECT_EQ(s.pos[1].y, 5.0);
  EXPECT_EQ(s.prev[1].y, 5.0);
  EXPECT_EQ(s.pos[2].y, 0.0);
}
