// Tessellation and interpolation skeleton: analytic answers.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/rng.h"
#include "geom/geom.h"
#include "geom/interpolate.h"

using namespace hairref;

namespace {
std::vector<Vec4d> helix(int n, double turns = 2.0) {
  std::vector<Vec4d> v;
  for (int i = 0; i < n; ++i) {
    double t = turns * 2 * 3.14159265358979323846 * i / (n - 1);
    v.push_back(Vec4d(std::cos(t), -0.3 * t, std::sin(t), 0));
  }
  return v;
}
}  // namespace

TEST(CatmullRom, PassesThroughControlPointsAndIsC1) {
  auto g = helix(12);
  std::vector<uint32_t> off{0, 12};
  TessellateParams p;
  p.segments = 5;
  auto t = tessellate(p, g, off, nullptr);
  ASSERT_EQ(t.pos.size(), size_t(11 * 5 + 1));
  for (int k = 0; k < 12; ++k) EXPECT_EQ(t.pos[size_t(k * 5)].xyz(), g[size_t(k)].xyz());
  // The tessellator pins its knots to the control points; the basis must get there on its
  // own: the curve (evaluateCurve, no override) at u = k is P_k (1e-15: the Horner sum at
  // t = 0 is 2 P_k / 2 exactly; the last knot sums a whole cubic, a few ulps of ~1), and its
  // end tangents are those of the phantom points 2 P0 - P1: P1 - P0 at the root.
  std::vector<Vec3d> ctrl;
  for (auto& v : g) ctrl.push_back(v.xyz());
  for (int k = 0; k < 12; ++k) {
    Vec3d x;
    evaluateCurve(p, ctrl, k, &x, nullptr);
    EXPECT_LT(length(x - ctrl[size_t(k)]), 1e-15 + (k == 11 ? 4e-15 : 0.0)) << k;
  }
  Vec3d root;
  evaluateCurve(p, ctrl, 0, nullptr, &root);
  EXPECT_LT(length(root - (ctrl[1] - ctrl[0])), 1e-15);
  // C1: derivative at the end of segment k equals the derivative at the start of k+1.
  auto cp = [&](int i) { return g[size_t(std::clamp(i, 0, 11))].xyz(); };
  for (int k = 1; k + 2 < 11; ++k) {
    Vec3d a, b;
    catmullRom(cp(k - 1), cp(k), cp(k + 1), cp(k + 2), 1.0, static_cast<Vec3d*>(nullptr), &a);
    catmullRom(cp(k), cp(k + 1), cp(k + 2), cp(k + 3), 0.0, static_cast<Vec3d*>(nullptr), &b);
    EXPECT_NEAR(length(a - b), 0.0, 1e-14) << k;
    // Catmull-Rom tangent at a knot is (p_{k+1} - p_{k-1}) / 2.
    Vec3d expect = (cp(k + 2) - cp(k)) * 0.5;
    EXPECT_NEAR(length(a - expect), 0.0, 1e-14);
  }
}

TEST(CatmullRom, StraightEvenlySpacedGuideGivesStraightLineAndConstantTangent) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 6; ++i) g.push_back(Vec4d(0.5 * i, -1.0 * i, 0.25 * i, 0));
  std::vector<uint32_t> off{0, 6};
  TessellateParams p;
  p.segments = 4;
  auto t = tessellate(p, g, off, nullptr);
  Vec3d dir = normalize(Vec3d(0.5, -1.0, 0.25));
  for (size_t i = 0; i < t.pos.size(); ++i) {
    // Uniform Catmull-Rom with linear phantom points reproduces linear data exactly.
    double s = double(i) / 4.0;
    EXPECT_NEAR(t.pos[i].x, 0.5 * s, 1e-14);
    EXPECT_NEAR(t.pos[i].y, -1.0 * s, 1e-14);
    EXPECT_NEAR(length(t.tangent[i].xyz() - dir), 0.0, 1e-14);
  }
  EXPECT_NEAR(t.lengthToRoot.back(), 5 * length(Vec3d(0.5, -1.0, 0.25)), 1e-13);
  EXPECT_EQ(t.pos.back().w, 1.0);
}

TEST(Frames, StayOrthonormalAlongAHelixWithoutFlips) {
  auto gd = helix(40, 3.0);
  std::vector<Vec4f> g;
  for (auto& v : gd) g.push_back(Vec4f(v));
  std::vector<uint32_t> off{0, 40};
  TessellateParams p;
  p.segments = 8;
  auto t = tessellate(p, g, off, nullptr);
  for (size_t i = 0; i < t.pos.size(); ++i) {
    Vec3f T = t.tangent[i].xyz(), Y = t.frameY[i].xyz(), Z = t.frameZ[i].xyz();
    EXPECT_NEAR(length(T), 1.0f, 1e-6f);
    EXPECT_NEAR(length(Y), 1.0f, 1e-6f);
    EXPECT_NEAR(length(Z), 1.0f, 1e-6f);
    EXPECT_NEAR(dot(T, Y), 0.0f, 1e-6f);
    EXPECT_NEAR(dot(T, Z), 0.0f, 1e-6f);
    EXPECT_NEAR(dot(Y, Z), 0.0f, 1e-6f);
    if (i > 0) { EXPECT_GT(dot(Y, t.frameY[i - 1].xyz()), 0.9f) << "frame flipped at " << i; }
  }
}

TEST(Tessellation, ErrorFallsAtFourthOrderAgainstTheExactHelix) {
  // Sample the helix at knots h apart, tessellate, and compare midpoints of each
  // segment with the exact curve. Uniform Catmull-Rom on uniformly parameterized data
  // has O(h^3) local error per segment... on an arc-length-uniform helix the interior
  // error is O(h^4); we assert the observed order stays above 3.5 (printed).
  auto errorAt = [](int knots) {
    const double turns = 1.0, w = turns * 2 * 3.14159265358979323846;
    std::vector<Vec4d> g;
    for (int i = 0; i < knots; ++i) {
      double s = double(i) / (knots - 1);
      g.push_back(Vec4d(std::cos(w * s), 0.5 * s, std::sin(w * s), 0));
    }
    std::vector<uint32_t> off{0, uint32_t(knots)};
    TessellateParams p;
    p.segments = 2;
    auto t = tessellate(p, g, off, nullptr);
    double e = 0;
    for (int k = knots / 4; k < 3 * knots / 4; ++k) {  // interior, away from phantom ends
      double s = (double(k) + 0.5) / (knots - 1);
      Vec3d exact(std::cos(w * s), 0.5 * s, std::sin(w * s));
      e = std::max(e, length(t.pos[size_t(2 * k + 1)].xyz() - exact));
    }
    return e;
  };
  double e1 = errorAt(17), e2 = errorAt(33), e3 = errorAt(65);
  double o1 = std::log2(e1 / e2), o2 = std::log2(e2 / e3);
  std::printf("catmull-rom midpoint error: %.3e %.3e %.3e, observed order %.2f %.2f\n", e1, e2, e3, o1, o2);
  EXPECT_GT(o1, 3.5);
  EXPECT_GT(o2, 3.5);
}

TEST(Clump, StraightGuideGivesStraightStrandsWithOffsetsInTheDisc) {
  std::vector<Vec4d> g;
  for (int i = 0; i < 8; ++i) g.push_back(Vec4d(0, -double(i), 0, 0));
  std::vector<uint32_t> off{0, 8};
  TessellateParams tp;
  tp.segments = 3;
  auto t = tessellate(tp, g, off, nullptr);
  InterpolateParams ip;
  ip.strandsPerGuide = 50;
  ip.clumpWidth = 2.0;
  auto s = interpolateClump(ip, t);
  ASSERT_EQ(s.offsets.size(), 51u);
  for (uint32_t k = 0; k < 50; ++k) {
    uint32_t b = s.offsets[k], e = s.offsets[k + 1];
    Vec3d a = s.pos[b].xyz(), z = s.pos[e - 1].xyz();
    for (uint32_t i = b; i < e; ++i) {
      Vec3d p = s.pos[i].xyz();
      // Collinear with the first and last vertex.
      EXPECT_NEAR(length(cross(p - a, z - a)), 0.0, 1e-12);
    }
    // Root offset radius = 0.7 clumpWidth |c| < 0.7 clumpWidth.
    Vec3d root = s.pos[b].xyz() - t.pos[0].xyz();
    EXPECT_LT(length(root), 0.7 * 2.0);
    EXPECT_NEAR(root.y, 0.0, 1e-12);  // offsets lie in the frame's (Y, Z) plane
    EXPECT_EQ(s.attr[b].x, double(k));
    EXPECT_GT(s.pos[b].w, s.pos[e - 1].w);  // width tapers toward the tip
  }
}

TEST(Clump, OffsetsAreTruncatedGaussianAndPureFunctions) {
  double sx = 0, sxx = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    Vec2f c = clumpOffset(3, uint32_t(i));
    ASSERT_LT(c.x * c.x + c.y * c.y, 1.0f);
    sx += c.x;
    sxx += double(c.x) * c.x;
    Vec2f again = clumpOffset(3, uint32_t(i));
    ASSERT_EQ(c.x, again.x);
  }
  EXPECT_NEAR(sx / n, 0.0, 5 * 0.25 / std::sqrt(double(n)));
  EXPECT_NEAR(std::sqrt(sxx / n), 0.25, 0.01);  // truncation at 4 sigma changes sigma by < 1e-3
}

TEST(Delaunay, EmptyCircumcircleAndEulerCount) {
  std::vector<Vec2f> pts;
  for (uint32_t i = 0; i < 200; ++i)
    pts.push_back({uniform01(RngKey{9, i, 0, Purpose::kTest}, 0), uniform01(RngKey{9, i, 0, Purpose::kTest}, 1)});
  pts.push_back(pts[5]);  // a duplicate is skipped and counted
  auto r = delaunay2d(pts);
  EXPECT_EQ(r.duplicatesSkipped, 1u);
  // Euler: a triangulation of n points with h on the hull has 2n - 2 - h triangles.
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (auto& t : r.triangles)
    for (int e = 0; e < 3; ++e) edges[{std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])}] += 1;
  size_t hull = 0;
  for (auto& [e, c] : edges) { ASSERT_LE(c, 2); hull += c == 1; }
  EXPECT_EQ(r.triangles.size(), 2 * 200 - 2 - hull);
  for (auto& t : r.triangles) {
    const Vec2f &a = pts[t[0]], &b = pts[t[1]], &c = pts[t[2]];
    double orient = (double(b.x) - a.x) * (double(c.y) - a.y) - (double(b.y) - a.y) * (double(c.x) - a.x);
    EXPECT_GT(orient, 0.0);  // counter-clockwise
    for (uint32_t i = 0; i < 200; ++i) {
      if (i == t[0] || i == t[1] || i == t[2]) continue;
      const Vec2f& d = pts[i];
      double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y, cdx = c.x - d.x, cdy = c.y - d.y;
      double det = adx * (bdy * (cdx * cdx + cdy * cdy) - (bdx * bdx + bdy * bdy) * cdy) -
                   ady * (bdx * (cdx * cdx + cdy * cdy) - (bdx * bdx + bdy * bdy) * cdx) +
                   (adx * adx + ady * ady) * (bdx * cdy - bdy * cdx);
      EXPECT_LE(det, 1e-12) << "point " << i << " inside a circumcircle";
    }
  }
}
