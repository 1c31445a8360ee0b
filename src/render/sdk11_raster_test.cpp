// The D3D11 rasterizer rules the sdk11 frames are drawn with: MSAA shading once per pixel,
// per-sample coverage and depth, the top-left rule, perspective-correct attributes.
#include "render/sdk11_raster.h"

#include <gtest/gtest.h>

#include <atomic>

#include "render/render.h"

namespace hairref::sdk11 {
namespace {

// A vertex at pixel (px, py) of a W x H target, depth z, w = 1.
RasterVertex at(float px, float py, int W, int H, float z = 0.5f, float w = 1.0f) {
  RasterVertex v;
  v.clip = Vec4f((px / float(W) * 2.0f - 1.0f) * w, (1.0f - py / float(H) * 2.0f) * w, z * w, w);
  return v;
}

TEST(Sdk11Raster, MsaaShadesOncePerPixelAndWritesTheCoveredSamples) {
  // A quad whose edge x = 2.5 splits pixel column 2 under 8x MSAA: the samples left of the
  // pixel centres (the pattern's negative x offsets) are covered.
  RenderTarget rt(4, 3, 8, true, false);
  rt.clear({0, 0, 0, 0}, 0, 1.0f);
  std::vector<RasterVertex> v = {at(-1, -1, 4, 3), at(2.5f, -1, 4, 3), at(2.5f, 10, 4, 3), at(-1, -1, 4, 3), at(2.5f, 10, 4, 3), at(-1, 10, 4, 3)};
  std::atomic<int> calls{0};
  DrawState st;
  const DrawStats stats = drawTriangles(rt, st, v, [&](const PixelInput& in) {
    if (in.x == 2 && in.y == 1) ++calls;
    return Vec4f(1, 1, 1, 1);
  });
  // Pixel (2, 1) is touched by both triangles of the quad: one invocation per primitive
  // that covers a sample, never one per sample.
  EXPECT_LE(calls.load(), 2);
  EXPECT_GE(calls.load(), 1);
  int covered = 0;
  for (int k = 0; k < 8; ++k) covered += rt.color[rt.sampleIndex(2, 1, k)][0] == 255 ? 1 : 0;
  int negative = 0;
  for (const auto& p : standardSamplePattern(8)) negative += p[0] < 0 ? 1 : 0;
  EXPECT_EQ(covered, negative);
  EXPECT_EQ(covered, 4);
  // The resolve averages the samples: covered / 8 of white.
  EXPECT_EQ(rt.resolved(2, 1)[0], uint8_t((2 * 255 * covered + 8) / 16));
  EXPECT_EQ(rt.resolved(0, 1)[0], 255);
  EXPECT_EQ(rt.resolved(3, 1)[0], 0);
  // The quad's shared diagonal: every sample of the covered pixels written exactly once.
  EXPECT_EQ(stats.samplesWritten, uint64_t(8 * 3 * 2 + 3 * covered));
}

TEST(Sdk11Raster, TopLeftRuleOnPixelAlignedEdges) {
  // One sample per pixel at the centre: a square with corners at pixel centres (1.5, 1.5)
  // and (3.5, 3.5) covers centres on its top and left edges, not on its right and bottom.
  RenderTarget rt(5, 5, 1, true, false);
  rt.clear({0, 0, 0, 0}, 0, 1.0f);
  std::vector<RasterVertex> v = {at(1.5f, 1.5f, 5, 5), at(3.5f, 1.5f, 5, 5), at(3.5f, 3.5f, 5, 5),
                                 at(1.5f, 1.5f, 5, 5), at(3.5f, 3.5f, 5, 5), at(1.5f, 3.5f, 5, 5)};
  drawTriangles(rt, DrawState{}, v, [](const PixelInput&) { return Vec4f(1, 1, 1, 1); });
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 5; ++x) {
      const bool want = x >= 1 && x <= 2 && y >= 1 && y <= 2;
      EXPECT_EQ(rt.color[rt.sampleIndex(x, y, 0)][0] == 255, want) << x << "," << y;
    }
}

TEST(Sdk11Raster, DepthIsPerSampleAndAttributesArePerspectiveCorrect) {
  RenderTarget rt(8, 8, 4, true, false);
  rt.clear({0, 0, 0, 0}, 0, 1.0f);
  // Far red quad, then a near green one over the left half: green wins where it covers.
  auto quad = [](float x0, float x1, float z, float w) {
    return std::vector<RasterVertex>{at(x0, -1, 8, 8, z, w), at(x1, -1, 8, 8, z, w), at(x1, 9, 8, 8, z, w),
                                     at(x0, -1, 8, 8, z, w), at(x1, 9, 8, 8, z, w), at(x0, 9, 8, 8, z, w)};
  };
  drawTriangles(rt, DrawState{}, quad(-1, 9, 0.8f, 1), [](const PixelInput&) { return Vec4f(1, 0, 0, 1); });
  drawTriangles(rt, DrawState{}, quad(-1, 4, 0.2f, 1), [](const PixelInput&) { return Vec4f(0, 1, 0, 1); });
  drawTriangles(rt, DrawState{}, quad(-1, 9, 0.5f, 1), [](const PixelInput&) { return Vec4f(0, 0, 1, 1); });
  EXPECT_EQ(rt.resolved(1, 4)[1], 255);  // green in front of both
  EXPECT_EQ(rt.resolved(6, 4)[2], 255);  // blue in front of red
  // Perspective: an attribute 0 at a vertex with w = 1 and 1 at w = 3, halfway on screen,
  // is (0.5 / 3) / (0.5 + 0.5 / 3) = 0.25, not 0.5.
  RenderTarget r2(2, 1, 1, true, false);
  r2.clear({0, 0, 0, 0}, 0, 1.0f);
  RasterVertex a = at(0, -5, 2, 1, 0.5f, 1), b = at(2, 0.5f, 2, 1, 0.5f, 3), c = at(0, 6, 2, 1, 0.5f, 1);
  a.attr[0] = 0;
  b.attr[0] = 1;
  c.attr[0] = 0;
  float got = -1;
  DrawState st;
  st.attributes = 1;
  drawTriangles(r2, st, {a, b, c}, [&](const PixelInput& in) {
    if (in.x == 0) got = in.attr[0];
    return Vec4f(1, 1, 1, 1);
  });
  // Pixel 0's centre (0.5, 0.5) is a quarter of the way from the a-c edge (x = 0) to b (x = 2).
  EXPECT_NEAR(got, (0.25f / 3) / (0.75f + 0.25f / 3), 1e-6);
}

TEST(Sdk11Raster, TrianglesCrossingTheNearPlaneAreClippedNotDropped) {
  // A quad whose depth runs from -1 (left, in front of the near plane) to 1 (right): the
  // part with z < 0 is clipped away, the rest drawn; a vertex behind the eye (w < 0) is
  // clipped too instead of losing the triangle, as the SDK's floor needs.
  RenderTarget rt(8, 1, 1, true, false);
  rt.clear({0, 0, 0, 0}, 0, 1.0f);
  RasterVertex a = at(-1, -5, 8, 1, -1), b = at(9, -5, 8, 1, 1), c = at(9, 6, 8, 1, 1), d = at(-1, 6, 8, 1, -1);
  DrawState st;
  const DrawStats s = drawTriangles(rt, st, {a, b, c, a, c, d}, [](const PixelInput& in) {
    return Vec4f(1, 1, 1, float(in.primitive) / 255.0f);
  });
  EXPECT_EQ(s.clipped, 2u);
  // z = -1 + 2 (x + 1) / 10 at pixel centres x + 0.5: z >= 0 from x = 3.5 on.
  for (int x = 0; x < 8; ++x) EXPECT_EQ(rt.color[rt.sampleIndex(x, 0, 0)][0] == 255, x >= 4) << x;
  // The pieces keep their triangle's index for the shader.
  EXPECT_LE(rt.color[rt.sampleIndex(6, 0, 0)][3], 1);
  RenderTarget r2(4, 4, 1, true, false);
  r2.clear({0, 0, 0, 0}, 0, 1.0f);
  RasterVertex far = at(2, 2, 4, 4, 0.5f, 1);
  far.clip = Vec4f(0.0f, -1.0f, -1.0f, -1.0f);  // behind the eye, below: the clipped edge reaches the bottom row
  const DrawStats s2 = drawTriangles(r2, st, {at(-1, 2, 4, 4, 0.5f), at(5, 2, 4, 4, 0.5f), far}, [](const PixelInput&) { return Vec4f(1, 1, 1, 1); });
  EXPECT_EQ(s2.clipped, 1u);
  EXPECT_EQ(r2.color[r2.sampleIndex(1, 3, 0)][0], 255);  // below the in-front edge: drawn
  EXPECT_EQ(r2.color[r2.sampleIndex(1, 0, 0)][0], 0);    // above it: nothing
}

}  // namespace
}  // namespace hairref::sdk11
