// Rendering skeleton: analytic answers for ribbons, Kajiya-Kay, sample patterns, tracing.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "render/render.h"

using namespace hairref;

TEST(KajiyaKay, DiffuseVanishesWhenLightIsParallelToTangentAndIgnoresFlips) {
  Vec3d T = normalize(Vec3d(0.3, -1, 0.2));
  EXPECT_NEAR(kajiyaKay(T, T, Vec3d(0, 0, 1), 30).diffuse, 0.0, 1e-7);
  EXPECT_NEAR(kajiyaKay(T, -T, Vec3d(0, 0, 1), 30).diffuse, 0.0, 1e-7);
  Vec3d L = normalize(Vec3d(1, 1, -1)), E = normalize(Vec3d(-0.2, 0.1, -1));
  KajiyaKay a = kajiyaKay(T, L, E, 30), b = kajiyaKay(-T, L, E, 30);
  EXPECT_DOUBLE_EQ(a.diffuse, b.diffuse);
  EXPECT_DOUBLE_EQ(a.specular, b.specular);
  // Perpendicular light: full diffuse.
  EXPECT_NEAR(kajiyaKay(Vec3d(1, 0, 0), Vec3d(0, 1, 0), E, 30).diffuse, 1.0, 1e-15);
  // Specular peak: E on the cone (T.E = T.L) and sin equal gives base 1 when T.L = T.E = 0.
  EXPECT_NEAR(kajiyaKay(Vec3d(1, 0, 0), Vec3d(0, 1, 0), Vec3d(0, 1, 0), 60).specular, 1.0, 1e-15);
}

TEST(SamplePatterns, MatchD3D11StandardPositions) {
  // PIPELINE.md's table, in 1/16 pixel.
  const std::vector<std::array<int, 2>> k4{{-2, -6}, {6, -2}, {-6, 2}, {2, 6}};
  EXPECT_EQ(standardSamplePattern(4), k4);
  EXPECT_EQ(standardSamplePattern(8)[3], (std::array<int, 2>{-3, -5}));
  EXPECT_EQ(standardSamplePattern(16)[15], (std::array<int, 2>{-7, -8}));
  EXPECT_TRUE(standardSamplePattern(3).empty());
  for (int n : {1, 2, 4, 8, 16}) {
    const auto& p = standardSamplePattern(n);
    ASSERT_EQ(int(p.size()), n);
    std::set<std::array<int, 2>> distinct(p.begin(), p.end());
    EXPECT_EQ(int(distinct.size()), n);
    for (auto& s : p) {
      EXPECT_GE(s[0], -8); EXPECT_LE(s[0], 7);
      EXPECT_GE(s[1], -8); EXPECT_LE(s[1], 7);
    }
  }
}

TEST(Ribbons, WidthAndOrientationAreExact) {
  // One strand along +y at x=0, eye on -z: the ribbon's side is along +-x, width w.
  std::vector<Vec4f> pw{{0, 0, 0, 0.5f}, {0, 1, 0, 0.25f}, {0, 2, 0, 0.125f}};
  std::vector<Vec4f> tan(3, Vec4f(0, 1, 0, 0));
  std::vector<uint32_t> off{0, 3};
  Ribbons r = expandRibbons(pw, tan, off, Vec3d(0, 1, -10));
  ASSERT_EQ(r.vertices.size(), 6u);
  ASSERT_EQ(r.triangles.size(), 4u);
  for (int i = 0; i < 3; ++i) {
    Vec3f a = r.vertices[2 * i].xyz(), b = r.vertices[2 * i + 1].xyz();
    EXPECT_FLOAT_EQ(length(b - a), pw[i].w);
    Vec3f side = normalize(b - a);
    EXPECT_NEAR(dot(side, tan[i].xyz()), 0.0f, 1e-7f);
    EXPECT_NEAR(dot(side, normalize(Vec3f(0, 1, -10) - pw[i].xyz())), 0.0f, 1e-7f);
  }
  EXPECT_EQ(r.segmentVertex, (std::vector<uint32_t>{0, 1}));
  // Degenerate: tangent along the eye vector.
  Ribbons d = expandRibbons({{0, 0, 0, 1}, {0, 0, 1, 1}}, {{0, 0, 1, 0}, {0, 0, 1, 0}}, {0, 2}, Vec3d(0, 0, -5));
  EXPECT_EQ(d.degenerate, 2u);
}

TEST(Trace, EmptySceneIsBackgroundAndARibbonCoversItsPixels) {
  RenderParams p;
  p.width = 64;
  p.height = 48;
  p.samples = 1;
  p.camera.eye = {0, 0, -10};
  p.camera.target = {0, 0, 0};
  p.camera.fovYDeg = 40;
  p.shading.background = {0.25, 0.5, 0.75};
  RenderDiagnostics d;
  ImageF empty = renderFrame(p, Ribbons{}, {}, {}, {}, &d);
  for (int i = 0; i < 64 * 48; ++i) {
    ASSERT_EQ(empty.rgb[3 * i], 0.25f);
    ASSERT_EQ(empty.coverage[i], 0.0f);
  }
  EXPECT_EQ(d.rays, 64u * 48u);
  // A vertical ribbon through the centre, width 1 at distance 10: the view is
  // 2 * 10 * tan(20 deg) = 7.28 units tall over 48 px, so the strip is 6.6 px wide.
  std::vector<Vec4f> pw{{0, -5, 0, 1.0f}, {0, 5, 0, 1.0f}};
  std::vector<Vec4f> tan(2, Vec4f(0, 1, 0, 0)), attr(2, Vec4f(0, 1, 0.5f, 0));
  Ribbons r = expandRibbons(pw, tan, {0, 2}, p.camera.eye);
  ImageF img = renderFrame(p, r, tan, attr, {}, &d);
  int covered = 0;
  for (int x = 0; x < 64; ++x) covered += img.coverage[24 * 64 + x] > 0 ? 1 : 0;
  double expectPx = 1.0 / (2 * 10 * std::tan(20.0 * 3.14159265358979323846 / 180)) * 48;
  EXPECT_NEAR(covered, expectPx, 1.0);
  // Depth is the distance along the ray through pixel (32, 24)'s centre to the plane z = 0.
  double th = std::tan(20.0 * 3.14159265358979323846 / 180), ndcx = (2 * 32.5 / 64 - 1) * th * 64 / 48,
         ndcy = (1 - 2 * 24.5 / 48) * th;
  EXPECT_NEAR(img.depth[24 * 64 + 32], 10.0 * std::sqrt(1 + ndcx * ndcx + ndcy * ndcy), 2e-6 * 10);
  // Unsupported sample count is an error, not a silent fallback.
  p.samples = 3;
  EXPECT_THROW(renderFrame(p, r, tan, attr, {}, &d), std::exception);
}
