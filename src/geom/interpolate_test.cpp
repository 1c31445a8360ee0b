// Interpolation and the extra bases: analytic answers and statistical checks.
#include <gtest/gtest.h>

#include <cstring>

#include <cmath>

#include "geom/geom.h"
#include "geom/interpolate.h"

using namespace hairref;

namespace {
std::vector<Vec4d> helixGuide(int n, double phase = 0) {
  std::vector<Vec4d> v;
  for (int i = 0; i < n; ++i) {
    double t = 2 * 3.14159265358979323846 * i / (n - 1) + phase;
    v.push_back(Vec4d(std::cos(t), -0.5 * i, std::sin(t), 0));
  }
  return v;
}
// Straight guides hanging down (-y, 0.5 apart) from each root.
std::vector<std::vector<Vec4d>> hangingGuides(const std::vector<Vec3d>& roots, int vertices) {
  std::vector<std::vector<Vec4d>> guides;
  for (auto& r : roots) {
    std::vector<Vec4d> g;
    for (int i = 0; i < vertices; ++i) g.push_back(Vec4d(r + Vec3d(0, -0.5 * i, 0), 0));
    guides.push_back(g);
  }
  return guides;
}
TessellatedGuides<double> tess(const std::vector<std::vector<Vec4d>>& guides, TessellateParams p) {
  std::vector<Vec4d> all;
  std::vector<uint32_t> off{0};
  for (auto& g : guides) {
    all.insert(all.end(), g.begin(), g.end());
    off.push_back(uint32_t(all.size()));
  }
  return tessellate(p, all, off, nullptr);
}
}  // namespace

TEST(Bases, CentripetalAndChordalCatmullRomInterpolateAndAreC1) {
  std::vector<Vec3d> ctrl;
  for (auto& v : helixGuide(9)) ctrl.push_back(v.xyz());
  ctrl[4] = ctrl[4] + Vec3d(0.3, 0, 0);  // uneven spacing: the knot choice matters
  for (double alpha : {0.5, 1.0}) {
    TessellateParams p;
    p.alpha = alpha;
    for (int k = 0; k < 9; ++k) {
      Vec3d x;
      evaluateCurve(p, ctrl, double(k), &x, nullptr);
      EXPECT_NEAR(length(x - ctrl[size_t(k)]), 0.0, 1e-12) << alpha << " " << k;
    }
    for (int k = 1; k < 8; ++k) {
      Vec3d a, b, x;
      evaluateCurve(p, ctrl, k - 1e-9, &x, &a);
      evaluateCurve(p, ctrl, k + 1e-9, &x, &b);
      // d/du jumps at knots for non-uniform knots (the parameter scale changes), but the
      // tangent direction is continuous (geometric continuity G1).
      EXPECT_NEAR(dot(normalize(a), normalize(b)), 1.0, 1e-6) << alpha << " " << k;
    }
  }
}

TEST(Bases, BSplineReproducesLinearDataAndStartsAtFiveSixths) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 7; ++i) g.push_back(Vec4d(1.0 * i, 2.0 * i, -0.5 * i, 0));
  TessellateParams p;
  p.basis = CurveBasis::kBSpline;
  p.segments = 2;
  auto t = tess({g}, p);
  ASSERT_EQ(t.pos.size(), size_t(6 * 2 + 1));
  Vec3d dir = normalize(Vec3d(1, 2, -0.5));
  for (auto& v : t.pos) EXPECT_NEAR(length(cross(v.xyz(), dir)), 0.0, 1e-12);  // on the line
  for (auto& v : t.tangent) EXPECT_NEAR(dot(v.xyz(), dir), 1.0, 1e-12);
  // With the ends duplicated once the curve starts at (5 P0 + P1) / 6.
  Vec3d start = (Vec3d(g[0].xyz()) * 5.0 + Vec3d(g[1].xyz())) / 6.0;
  EXPECT_NEAR(length(t.pos[0].xyz() - start), 0.0, 1e-12);
}

TEST(Bases, CurvesReproduceThePolynomialsTheirBasisIsExactFor) {
  // Independent of curvePoint (which the order test below shares with tessellate): control
  // points sampled from f(u) = a + b u + c u^2 at u = 0..n-1. Uniform Catmull-Rom takes
  // central differences as tangents, exact for a quadratic, so on interior segments (the
  // ends use phantom points 2 P0 - P1, a linear extrapolation) the curve is f itself. The
  // uniform cubic B-spline's basis reproduces 1, u and u^2 + 1/3, so its curve is f + c / 3.
  // Both derivatives are f'. Checked at the tessellated vertices and through evaluateCurve.
  const Vec3d a(0.3, -1.0, 2.0), b(0.5, 0.25, -0.75), c(0.125, -0.5, 0.0625);
  auto f = [&](double u) { return a + b * u + c * (u * u); };
  auto df = [&](double u) { return b + c * (2 * u); };
  const int n = 8;
  std::vector<Vec3d> ctrl;
  std::vector<Vec4d> g;
  for (int i = 0; i < n; ++i) {
    ctrl.push_back(f(i));
    g.push_back(Vec4d(f(i), 0));
  }
  for (CurveBasis basis : {CurveBasis::kCatmullRom, CurveBasis::kBSpline}) {
    TessellateParams p;
    p.basis = basis;
    p.segments = 4;
    const Vec3d offset = basis == CurveBasis::kBSpline ? c / 3.0 : Vec3d(0, 0, 0);
    auto t = tess({g}, p);
    for (int k = 1; k + 2 < n; ++k)  // interior segments: k - 1 and k + 2 are real points
      for (int j = 0; j <= p.segments; ++j) {
        const double u = k + double(j) / p.segments;
        Vec3d x, dx;
        evaluateCurve(p, ctrl, u, &x, &dx);
        // 1e-12: a few double ulps of coordinates of size ~5 through a cubic's Horner sums.
        EXPECT_LT(length(x - (f(u) + offset)), 1e-12) << "basis " << int(basis) << " u " << u;
        EXPECT_LT(length(dx - df(u)), 1e-12) << "basis " << int(basis) << " u " << u;
        if (basis == CurveBasis::kCatmullRom || (j > 0 && j < p.segments)) {  // B-spline knots are not overridden
          EXPECT_LT(length(t.pos[size_t(k * p.segments + j)].xyz() - (f(u) + offset)), 1e-12) << "tessellated, u " << u;
        }
      }
  }
  // Centripetal Catmull-Rom with equal chords (points on a circle at equal angles) has
  // uniform knots, so it is the uniform curve there: an independent check of its weights.
  std::vector<Vec3d> circle;
  for (int i = 0; i < n; ++i) circle.push_back(Vec3d(std::cos(0.3 * i), std::sin(0.3 * i), 0) * 2.0);
  TessellateParams uni, cen;
  cen.alpha = 0.5;
  for (double u = 1; u <= n - 3; u += 0.125) {
    Vec3d xu, xc;
    evaluateCurve(uni, circle, u, &xu, nullptr);
    evaluateCurve(cen, circle, u, &xc, nullptr);
    EXPECT_LT(length(xu - xc), 1e-12) << "u " << u;
  }
}

TEST(Bases, PolylineErrorAgainstTheExactCurveFallsAtSecondOrder) {
  std::vector<Vec3d> ctrl;
  for (auto& v : helixGuide(12)) ctrl.push_back(v.xyz());
  for (size_t i = 0; i < ctrl.size(); i += 3) ctrl[i] = ctrl[i] + Vec3d(0.1, 0.05, 0);  // uneven spacing
  for (CurveBasis b : {CurveBasis::kCatmullRom, CurveBasis::kBSpline}) {
    for (double alpha : {0.0, 0.5}) {
      if (b == CurveBasis::kBSpline && alpha > 0) continue;
      TessellateParams p;
      p.basis = b;
      p.alpha = alpha;
      double e[3];
      for (int r = 0; r < 3; ++r) {
        p.segments = 4 << r;  // 4, 8, 16: past the pre-asymptotic range of this 12-point helix
        std::vector<Vec4d> g;
        for (auto& c : ctrl) g.push_back(Vec4d(c, 0));
        auto t = tess({g}, p);
        double err = 0;
        for (int k = 0; k + 1 < int(ctrl.size()); ++k)
          for (int j = 0; j < p.segments; ++j) {
            // Midpoint of each tessellated segment against the exact curve there.
            double u = k + (j + 0.5) / p.segments;
            Vec3d exact;
            evaluateCurve(p, ctrl, u, &exact, nullptr);
            size_t i = size_t(k * p.segments + j);
            Vec3d mid = (t.pos[i].xyz() + t.pos[i + 1].xyz()) * 0.5;
            err = std::max(err, length(mid - exact));
          }
        e[r] = err;
      }
      double o1 = std::log2(e[0] / e[1]), o2 = std::log2(e[1] / e[2]);
      std::printf("basis %d alpha %.1f: polyline error %.3e %.3e %.3e, observed order %.2f %.2f (declared 2)\n", int(b), alpha,
                  e[0], e[1], e[2], o1, o2);
      EXPECT_GT(o1, 1.8);
      EXPECT_GT(o2, 1.9);
      EXPECT_LT(o2, 2.2);
    }
  }
}

TEST(Tables, BarycentricWeightsAreNonNegativeAndSumToOne) {
  InterpolateParams p;
  AttributeTables t = buildAttributeTables(p);
  ASSERT_EQ(t.barycentric.size(), 1024u);
  for (auto& b : t.barycentric) {
    // The weight the interpolation uses, computed as it computes it (interpolate.cpp:
    // float w0 = 1.0f - u - v): it must not be negative in float, or a strand leaves its
    // triangle. The three weights then sum to 1 within one float rounding of each step.
    const float w0 = 1.0f - b.x - b.y;
    EXPECT_GE(b.x, 0.0f);
    EXPECT_GE(b.y, 0.0f);
    EXPECT_GE(w0, 0.0f) << b.x << " + " << b.y;
    EXPECT_NEAR(double(w0) + double(b.x) + double(b.y), 1.0, 2 * 0x1p-24);
  }
  // Deviation classes: 5% sigma 1.2, 15% sigma 0.8, 20% sigma 0.12 (binomial 5-sigma bounds).
  int c12 = 0, c08 = 0, c012 = 0;
  for (float s : t.deviationSigma) { c12 += s == 1.2f; c08 += s == 0.8f; c012 += s == 0.12f; }
  auto near = [](int k, double p) { return std::abs(k - 1024 * p) < 5 * std::sqrt(1024 * p * (1 - p)); };
  EXPECT_TRUE(near(c12, 0.05)) << c12;
  EXPECT_TRUE(near(c08, 0.15)) << c08;
  EXPECT_TRUE(near(c012, 0.20)) << c012;
}

TEST(Multi, StraightParallelGuidesGiveStraightStrandsInsideTheTriangle) {
  auto t = tess(hangingGuides({{0, 0, 0}, {1, 0, 0}, {0, 0, 1}}, 8), TessellateParams{});
  InterpolateParams p;
  p.method = InterpMethod::kMulti;
  p.strandsPerTriangle = 200;
  InterpolatedStrands<double> s;
  InterpolateDiagnostics d;
  interpolate(p, buildAttributeTables(p), t, {}, {{0, 1, 2}}, {}, &s, &d);
  ASSERT_EQ(d.multiStrands, 200u);
  for (uint32_t k = 0; k < 200; ++k) {
    Vec3d a = s.pos[s.offsets[k]].xyz(), z = s.pos[s.offsets[k + 1] - 1].xyz();
    for (uint32_t i = s.offsets[k]; i < s.offsets[k + 1]; ++i) EXPECT_NEAR(length(cross(s.pos[i].xyz() - a, z - a)), 0.0, 1e-12);
    // Root inside the triangle (x >= 0, z >= 0, x + z <= 1).
    EXPECT_GE(a.x, -1e-12);
    EXPECT_GE(a.z, -1e-12);
    EXPECT_LE(a.x + a.z, 1.0 + 1e-12);
    EXPECT_NEAR(s.weights[k].x + s.weights[k].y + s.weights[k].z, 1.0, 1e-6);
  }
}

TEST(Multi, CollisionFixBlendsTowardTheClumpStrandAndReducesPenetration) {
  // Three guides around an obstacle: the barycentric strands pass through it.
  auto t = tess(hangingGuides({{-2, 0, -1}, {2, 0, -1}, {0, 0, 2}}, 12), TessellateParams{});
  Obstacle ball;
  ball.labels = {"barycentricObstacle"};
  ball.toHair = Mat4::scale(0.9, 0.9, 0.9) * Mat4::translation(0, -3, 0);
  ball.toObject = ball.toHair.inverse();
  InterpolateParams p;
  p.method = InterpMethod::kMulti;
  p.strandsPerTriangle = 300;
  p.clumpWidth = 0.2;
  InterpolatedStrands<double> off, on;
  InterpolateDiagnostics d0, d1;
  interpolate(p, buildAttributeTables(p), t, {}, {{0, 1, 2}}, {ball}, &off, &d0);
  p.collisionFix = true;
  for (int blend : {60, 3}) {
    p.blendVertices = blend;
    interpolate(p, buildAttributeTables(p), t, {}, {{0, 1, 2}}, {ball}, &on, &d1);
    std::printf("collision fix (blend %d): penetrating multi-strand vertices %llu -> %llu of %llu\n", blend,
                (unsigned long long)d1.penetratingBefore, (unsigned long long)d1.penetratingAfter, (unsigned long long)d1.multiVertices);
    EXPECT_GT(d1.penetratingBefore, 0u);
    EXPECT_LT(d1.penetratingAfter, d1.penetratingBefore / 4);
  }
  EXPECT_EQ(d0.penetratingBefore, d0.penetratingAfter);  // off: nothing changes
  // The fix itself is local: with blend B, each strand's vertices before firstHit - B + 1
  // (where the blend weight (v - firstHit + B) / B reaches 0) keep the unfixed bits; from
  // the first collision on (weight 1) they have left the barycentric position; tangents
  // stay unit. `on` holds the last run (blend 3).
  uint32_t blended = 0;
  for (uint32_t k = 0; k < 300; ++k) {
    const uint32_t c = off.firstCollision[k], o = off.offsets[k], M = off.offsets[k + 1] - o;
    ASSERT_EQ(on.firstCollision[k], c);
    for (uint32_t v = 0; v < M; ++v) {
      const bool before = c == 0xFFFFFFFFu || int64_t(v) <= int64_t(c) - 3;
      if (before) {
        EXPECT_EQ(std::memcmp(&on.pos[o + v], &off.pos[o + v], sizeof(on.pos[o + v])), 0) << "strand " << k << " vertex " << v;
      } else if (v >= c && length(on.pos[o + v].xyz() - off.pos[o + v].xyz()) > 0) {
        ++blended;
      }
      EXPECT_NEAR(length(on.tangent[o + v].xyz()), 1.0, 1e-12);
    }
  }
  EXPECT_GT(blended, 0u);
  // The first-collision buffer names the first vertex inside.
  for (uint32_t k = 0; k < 300; ++k) {
    uint32_t c = off.firstCollision[k];
    if (c == 0xFFFFFFFFu) continue;
    EXPECT_TRUE(ball.contains(off.pos[off.offsets[k] + c].xyz()));
    for (uint32_t v = 0; v < c; ++v) EXPECT_FALSE(ball.contains(off.pos[off.offsets[k] + v].xyz()));
  }
}

TEST(Extras, CurlsKeepTheRootAndStayWithinTheirRadius) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 10; ++i) g.push_back(Vec4d(0, -double(i), 0, 0));
  auto t = tess({g}, TessellateParams{});
  InterpolateParams p;
  p.strandsPerGuide = 30;
  p.clumpWidth = 0.0;  // isolate the curl offset
  p.curls = true;
  p.curlRadius = 0.2;
  InterpolatedStrands<double> s;
  interpolate(p, buildAttributeTables(p), t, {}, {}, {}, &s, nullptr);
  for (uint32_t k = 0; k < 30; ++k) {
    EXPECT_NEAR(length(s.pos[s.offsets[k]].xyz() - t.pos[0].xyz()), 0.0, 1e-12);
    double maxR = 0;
    for (uint32_t i = s.offsets[k]; i < s.offsets[k + 1]; ++i) {
      Vec3d d = s.pos[i].xyz() - t.pos[i - s.offsets[k]].xyz();
      maxR = std::max(maxR, length(d));
    }
    EXPECT_LE(maxR, 2 * 0.2 + 1e-12);
    EXPECT_GT(maxR, 0.2);
  }
}

TEST(Extras, DensityMapAndLodThinTheStrandsAndLodWidensThem) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 6; ++i) g.push_back(Vec4d(0, -double(i), 0, 0));
  auto t = tess({g}, TessellateParams{});
  Image8 half;
  half.width = half.height = 2;
  half.channels = 1;
  half.texels = {128, 128, 128, 128};
  InterpolateParams p;
  p.strandsPerGuide = 1000;
  p.tableSize = 1000;
  p.densityMap = &half;
  p.densityChannel = 0;
  InterpolatedStrands<double> s;
  InterpolateDiagnostics d;
  interpolate(p, buildAttributeTables(p), t, {{0.5f, 0.5f}}, {}, {}, &s, &d);
  double keep = 128.0 / 255.0;
  EXPECT_NEAR(double(d.clumpStrands), 1000 * keep, 5 * std::sqrt(1000 * keep * (1 - keep)));
  // LOD at twice the reference distance: factor 0.5^1.2, widths / max(0.1, factor).
  EXPECT_NEAR(lodFactor(20, 40), std::pow(0.5, 1.2), 1e-15);
  InterpolateParams q;
  q.strandsPerGuide = 1000;
  q.tableSize = 1000;
  q.lod = true;
  q.widthJitter = 0.0;  // compare the LOD width scale alone
  q.eye = Vec3d(0, 0, 40);
  InterpolatedStrands<double> far, near;
  InterpolateDiagnostics df, dn;
  interpolate(q, buildAttributeTables(q), t, {}, {}, {}, &far, &df);
  q.eye = Vec3d(0, 0, 5);
  interpolate(q, buildAttributeTables(q), t, {}, {}, {}, &near, &dn);
  EXPECT_NEAR(df.lodFactor, lodFactor(20, 40), 1e-12);
  EXPECT_EQ(dn.lodFactor, 1.0);
  EXPECT_LT(df.clumpStrands, dn.clumpStrands);
  EXPECT_NEAR(far.weights[0].w / near.weights[0].w, 1.0 / df.lodFactor, 1e-6 * far.weights[0].w);
  EXPECT_LE(far.offsets[1] - far.offsets[0], near.offsets[1] - near.offsets[0]);  // fewer segments
}

TEST(Extras, DesignerLodMapsAreLerpedByTheLodFactor) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 6; ++i) g.push_back(Vec4d(0, -double(i), 0, 0));
  auto t = tess({g}, TessellateParams{});
  Image8 full, lodMap;
  full.width = full.height = lodMap.width = lodMap.height = 1;
  full.channels = lodMap.channels = 1;
  full.texels = {255};
  lodMap.texels = {0};
  InterpolateParams p;
  p.strandsPerGuide = 2000;
  p.tableSize = 2000;
  p.densityMap = &full;
  p.lodDensityMap = &lodMap;
  p.lod = true;
  p.eye = Vec3d(0, 0, 5);  // factor 1: the full map
  InterpolatedStrands<double> s;
  InterpolateDiagnostics near, far;
  interpolate(p, buildAttributeTables(p), t, {{0.5f, 0.5f}}, {}, {}, &s, &near);
  EXPECT_EQ(near.clumpStrands, 2000u);
  p.eye = Vec3d(0, 0, 40);  // factor f: density lerp(0, 1, f) = f, times the count factor f
  interpolate(p, buildAttributeTables(p), t, {{0.5f, 0.5f}}, {}, {}, &s, &far);
  double f = lodFactor(20, 40), keep = f * f;
  EXPECT_NEAR(double(far.clumpStrands), 2000 * keep, 5 * std::sqrt(2000 * keep * (1 - keep)));
}
