// Rendering skeleton: analytic answers for ribbons, Kajiya-Kay, sample patterns, tracing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/rng.h"
#include "render/render.h"

using namespace hairref;

namespace {
// A camera at z = -10 looking at the origin, one image size and sample count.
RenderParams frontView(int width, int height, int samples) {
  RenderParams p;
  p.width = width;
  p.height = height;
  p.samples = samples;
  p.camera.eye = {0, 0, -10};
  p.camera.target = {0, 0, 0};
  return p;
}
}  // namespace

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
  RenderParams p = frontView(64, 48, 1);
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

TEST(Shadows, PcfOnAFlatOccluderGivesTheExactCoveredFraction) {
  // A 16x16 map over the plane z = 0 seen from z = 10: columns i < 8 hold an occluder at
  // depth 5, the rest nothing. A 6x6 binary PCF at column position u covers columns
  // round(u) - 2 .. round(u) + 3: the lit fraction is the uncovered share of them.
  ShadowMap m;
  m.size = 16;
  m.origin = {0, 0, 10};
  m.du = {1, 0, 0};
  m.dv = {0, 1, 0};
  m.dir = {0, 0, -1};
  m.depth.assign(256, std::numeric_limits<float>::infinity());
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 8; ++i) m.depth[size_t(j * 16 + i)] = 5.0f;
  ShadowParams sp;
  sp.pcfTaps = 36;
  sp.weighted = false;
  for (double x : {3.0, 5.0, 8.0, 9.0, 12.0}) {
    int c0 = int(std::lround(x - 0.5)) - 2;
    int covered = 0;
    for (int c = c0; c < c0 + 6; ++c) covered += (c >= 0 && c < 8);
    EXPECT_DOUBLE_EQ(m.visibility(Vec3d(x, 8.0, 0.0), sp), 1.0 - covered / 6.0) << x;
  }
  // Weighted: 1 - exp(-sigma d) with d = 5 - bias is 1 to within e^-39.
  sp.weighted = true;
  EXPECT_NEAR(m.visibility(Vec3d(8.0, 8.0, 0.0), sp), 1.0 - 2.0 / 6.0, 1e-15);
  // One tap: plain shadow-map test.
  sp.pcfTaps = 1;
  EXPECT_EQ(m.visibility(Vec3d(3.0, 8.0, 0.0), sp), 0.0);
  EXPECT_EQ(m.visibility(Vec3d(12.0, 8.0, 0.0), sp), 1.0);
}

namespace {
// n strands along x, 5 vertices each, stacked at heights 1, 2, ..., n above the origin.
struct Stack {
  std::vector<Vec4f> pw, tan, attr;
  std::vector<uint32_t> off{0};
};
Stack stackedStrands(int n) {
  Stack s;
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < 5; ++i) {
      s.pw.push_back(Vec4f(float(i - 2), 1.0f + float(k), 0.0f, 0.5f));
      s.tan.push_back(Vec4f(1, 0, 0, 0));
      s.attr.push_back(Vec4f(float(k), 1, 0, 0));
    }
    s.off.push_back(uint32_t(s.pw.size()));
  }
  return s;
}
}  // namespace

TEST(Shadows, TransmittanceThroughNStrandsIsOneMinusAlphaToTheN) {
  // n strands along x stacked above the origin; the light straight up.
  for (int n : {0, 1, 3, 6}) {
    Stack st = stackedStrands(n);
    auto& pw = st.pw;
    auto& tan = st.tan;
    auto& attr = st.attr;
    auto& off = st.off;
    if (n == 0) {  // an empty scene still needs one strand far away
      for (int i = 0; i < 2; ++i) { pw.push_back(Vec4f(100, 100, float(i), 0.1f)); tan.push_back(Vec4f(0, 0, 1, 0)); attr.push_back(Vec4f(0, 1, 0, 0)); }
      off.push_back(2);
    }
    ShadowParams sp;
    sp.method = ShadowMethod::kTransmittance;
    sp.opacity = 0.3;
    LightView lv(sp, Vec3d(0, 1, 0), pw, tan, attr, off, {}, "sse4.2", false);
    EXPECT_NEAR(lv.transmittance(Vec3d(0.3, 0, 0.05), 9999, 0.1), std::pow(0.7, n), 1e-12) << n;
    // Exactly at a ribbon joint (x = 0 is a vertex of every strand): still one crossing each.
    EXPECT_NEAR(lv.transmittance(Vec3d(0.0, 0, 0.0), 9999, 0.1), std::pow(0.7, n), 1e-12) << n;
  }
  // A mesh between the point and the light is opaque.
  TriMesh plate;
  plate.positions = {{-5, 0.5f, -5}, {5, 0.5f, -5}, {5, 0.5f, 5}, {-5, 0.5f, 5}};
  plate.triangles = {{0, 1, 2}, {0, 2, 3}};
  std::vector<Vec4f> pw{{50, 50, 0, 0.1f}, {50, 50, 1, 0.1f}}, tan{{0, 0, 1, 0}, {0, 0, 1, 0}}, attr{{0, 1, 0, 0}, {0, 1, 0, 0}};
  ShadowParams sp;
  sp.method = ShadowMethod::kTransmittance;
  LightView lv(sp, Vec3d(0, 1, 0), pw, tan, attr, {0, 2}, {plate}, "sse4.2", false);
  EXPECT_EQ(lv.transmittance(Vec3d(0, 0, 0), 9999, 0.1), 0.0);
  EXPECT_EQ(lv.transmittance(Vec3d(0, 1, 0), 9999, 0.1), 1.0);
}

TEST(Shading, ShiftedHighlightsMoveThePeakAndTheTangentFlipKeepsDiffuse) {
  // In PIPELINE.md's form, specular = cos(theta_L - theta_E) ^ p peaks (at 1) when E lies
  // on L's cone about the tangent; shifting the tangent moves the peak away.
  Vec3d T(1, 0, 0), N(0, 1, 0), L = normalize(Vec3d(0.3, 1, -1)), E = normalize(Vec3d(0.3, -1, -1));
  double base = kajiyaKay(T, L, E, 60).specular;
  double shifted = kajiyaKay(normalize(T + N * 0.3), L, E, 60).specular;
  EXPECT_NEAR(base, 1.0, 1e-12);
  EXPECT_LT(shifted, 0.9 * base);
  EXPECT_DOUBLE_EQ(kajiyaKay(T, L, E, 60).diffuse, kajiyaKay(-T, L, E, 60).diffuse);
}

TEST(Compositing, SameColourForAnyInputOrderAndTheAnalyticLayerSum) {
  // n layers of alpha 1/2 and colour c over background b: c (1 - 2^-n) + b 2^-n.
  std::vector<ShadedFragment> f;
  for (int k = 0; k < 6; ++k) f.push_back({float(1 + k), uint32_t(k), Vec3d(1, 0.5, 0.25), 0.5});
  double cov = 0;
  Vec3d out = compositeFragments(f, 1000, Vec3d(0, 0, 1), &cov);
  EXPECT_NEAR(out.x, 1 - std::pow(0.5, 6), 1e-15);
  EXPECT_NEAR(out.z, 0.25 * (1 - std::pow(0.5, 6)) + std::pow(0.5, 6), 1e-15);
  EXPECT_NEAR(cov, 1 - std::pow(0.5, 6), 1e-15);
  // Distinct colours, every permutation of 5 fragments gives the same bits.
  std::vector<ShadedFragment> g;
  for (int k = 0; k < 5; ++k) g.push_back({float(5 - k) * 0.5f, uint32_t(k), Vec3d(0.1 * k, 0.3, 1 - 0.2 * k), 0.2 + 0.15 * k});
  g.push_back({1.5f, 99, Vec3d(1, 1, 1), 0.4});  // a tie in depth, ordered by key
  std::vector<ShadedFragment> first = g;
  Vec3d ref = compositeFragments(first, 1000, Vec3d(0.2, 0.2, 0.2), nullptr);
  std::sort(g.begin(), g.end(), [](const ShadedFragment& a, const ShadedFragment& b) { return a.key < b.key; });
  int perms = 0;
  do {
    std::vector<ShadedFragment> permuted = g;  // compositing sorts its argument
    Vec3d c = compositeFragments(permuted, 1000, Vec3d(0.2, 0.2, 0.2), nullptr);
    ASSERT_EQ(c, ref);
    ++perms;
  } while (std::next_permutation(g.begin(), g.end(), [](const ShadedFragment& a, const ShadedFragment& b) { return a.key < b.key; }));
  EXPECT_EQ(perms, 720);
  // Peeling two layers keeps only the two nearest.
  Vec3d two = compositeFragments(f, 2, Vec3d(0, 0, 1), &cov);
  EXPECT_NEAR(cov, 0.75, 1e-15);
  EXPECT_NEAR(two.z, 0.25 * 0.75 + 0.25, 1e-15);
}

TEST(Trace, ExactTransparencyShowsTheBackgroundThroughAlphaLayers) {
  // Three stacked ribbons of alpha 0.5 in front of the camera: the centre pixel is
  // background x 1/8 + hair x 7/8 (hair shading varies, so compare the coverage).
  RenderParams p = frontView(16, 16, 1);
  p.transparency = Transparency::kExact;
  p.hairAlpha = 0.5;
  std::vector<Vec4f> pw, tan, attr;
  std::vector<uint32_t> off{0};
  for (int k = 0; k < 3; ++k) {
    pw.push_back(Vec4f(0, -5, float(k), 2.0f));
    pw.push_back(Vec4f(0, 5, float(k), 2.0f));
    tan.push_back(Vec4f(0, 1, 0, 0));
    tan.push_back(Vec4f(0, 1, 0, 0));
    attr.push_back(Vec4f(float(k), 1, 0, 0));
    attr.push_back(Vec4f(float(k), 1, 1, 0));
    off.push_back(uint32_t(pw.size()));
  }
  Ribbons r = expandRibbons(pw, tan, off, p.camera.eye);
  RenderDiagnostics d;
  ImageF img = renderFrame(p, r, tan, attr, {}, &d);
  EXPECT_NEAR(img.coverage[8 * 16 + 8], 0.875, 1e-12);
  p.transparency = Transparency::kPeel;
  p.peelLayers = 1;
  img = renderFrame(p, r, tan, attr, {}, &d);
  EXPECT_NEAR(img.coverage[8 * 16 + 8], 0.5, 1e-12);
  p.transparency = Transparency::kOpaque;
  img = renderFrame(p, r, tan, attr, {}, &d);
  EXPECT_EQ(img.coverage[8 * 16 + 8], 1.0f);
}

TEST(Trace, AlphaToCoverageShowsTheNearestStrandThatCoversEachSample) {
  // Ribbons stacked at z = 0, 1, 2, ... over the centre pixel (every sample ray crosses all
  // of them). Strand s covers sample k when its dither, the renderer's counter-based draw
  // u(0xa2c, s, k), is below alpha: each sample shows the nearest covering strand, and a
  // sample that no strand covers shows the background.
  auto covers = [](uint32_t strand, uint32_t sample, double alpha) {
    return double(uniform01(RngKey{0xa2c, strand, sample, Purpose::kPixelNoise}, 0)) < alpha;
  };
  // Layer k is strand base + k; each block searches the first base for which its question
  // is not trivial (the dither is a fixed function, so the search is too).
  auto stack = [](uint32_t base, int layers, std::vector<Vec4f>* pw, std::vector<Vec4f>* tan, std::vector<Vec4f>* attr,
                  std::vector<uint32_t>* off) {
    off->assign(1, 0);
    for (int k = 0; k < layers; ++k) {
      for (float y : {-5.0f, 5.0f}) {
        pw->push_back(Vec4f(0, y, float(k), 2.0f));
        tan->push_back(Vec4f(0, 1, 0, 0));
        attr->push_back(Vec4f(float(base + uint32_t(k)), 1, 0.5f, 0));
      }
      off->push_back(uint32_t(pw->size()));
    }
  };
  const size_t centre = 8 * 16 + 8;
  auto a2c = [](int samples) {
    RenderParams p = frontView(16, 16, samples);
    p.transparency = Transparency::kAlphaToCoverage;
    p.hairAlpha = 0.3;
    return p;
  };
  {  // One sample: the depth is that of the first layer whose strand covers sample 0.
    RenderParams p = a2c(1);
    std::vector<Vec4f> pw, tan, attr;
    std::vector<uint32_t> off;
    uint32_t base = 0;
    int first = 0;
    for (;; ++base) {
      for (first = 0; first < 8 && !covers(base + uint32_t(first), 0, p.hairAlpha);) ++first;
      if (first > 0 && first < 8) break;
    }
    stack(base, 8, &pw, &tan, &attr, &off);
    ASSERT_GT(first, 0) << "the test needs a front strand that does not cover sample 0";
    ASSERT_LT(first, 8);
    Ribbons r = expandRibbons(pw, tan, off, p.camera.eye);
    ImageF img = renderFrame(p, r, tan, attr, {}, nullptr);
    EXPECT_EQ(img.coverage[centre], 1.0f);
    // Pixel (8, 8)'s ray reaches the plane z = k at (10 + k) sqrt(1 + x^2 + y^2), x and y its
    // slopes (as in EmptySceneIsBackgroundAndARibbonCoversItsPixels); float t to 2e-6.
    const double th = std::tan(p.camera.fovYDeg * 3.14159265358979323846 / 360), slope = (2 * 8.5 / 16 - 1) * th;
    const double scale = std::sqrt(1 + 2 * slope * slope);
    EXPECT_NEAR(img.depth[centre], (10.0 + first) * scale, 2e-6 * 20);
    p.transparency = Transparency::kOpaque;
    EXPECT_NEAR(renderFrame(p, r, tan, attr, {}, nullptr).depth[centre], 10.0 * scale, 2e-6 * 20);
  }
  {  // Eight samples, two layers: coverage = the fraction of samples either strand covers.
    RenderParams p = a2c(8);
    std::vector<Vec4f> pw, tan, attr;
    std::vector<uint32_t> off;
    uint32_t base = 0;
    int covered = 0, front = 0;
    for (;; ++base) {
      covered = front = 0;
      for (uint32_t k = 0; k < 8; ++k) {
        covered += covers(base, k, p.hairAlpha) || covers(base + 1, k, p.hairAlpha);
        front += covers(base, k, p.hairAlpha);
      }
      if (covered > front && covered < 8) break;
    }
    stack(base, 2, &pw, &tan, &attr, &off);
    ASSERT_GT(covered, front) << "the test needs a sample that only the back strand covers";
    ASSERT_LT(covered, 8) << "the test needs a sample that no strand covers";
    Ribbons r = expandRibbons(pw, tan, off, p.camera.eye);
    ImageF img = renderFrame(p, r, tan, attr, {}, nullptr);
    EXPECT_EQ(img.coverage[centre], float(covered / 8.0));
    // The nearest of the eight samples' depths: the layer's distance 10 + z times at most the
    // pixel's far corner's sqrt(1 + 2 s^2), s = (2 x 9 / 16 - 1) tan(fov / 2) (1.002 here).
    const double sMax = (2 * 9.0 / 16 - 1) * std::tan(p.camera.fovYDeg * 3.14159265358979323846 / 360);
    const double z = front > 0 ? 10.0 : 11.0;
    EXPECT_GE(img.depth[centre], z * (1 - 1e-6));
    EXPECT_LE(img.depth[centre], z * std::sqrt(1 + 2 * sMax * sMax) * (1 + 1e-6));
    p.hairAlpha = 1.0;  // every strand covers every sample: the opaque frame's coverage and depth
    ImageF all = renderFrame(p, r, tan, attr, {}, nullptr);
    p.transparency = Transparency::kOpaque;
    ImageF opaque = renderFrame(p, r, tan, attr, {}, nullptr);
    EXPECT_EQ(all.coverage, opaque.coverage);
    EXPECT_EQ(all.depth, opaque.depth);
  }
  {  // A tie: two strands on the same ribbon (the same t everywhere), both covering. The
     // lower primitive, the first strand's, wins as it did in the sorted list: the frame is
     // the first strand's alone, to the bit (their root shading differs, so would the colour).
    RenderParams p = a2c(1);
    p.hairAlpha = 1.0;
    std::vector<Vec4f> pw{{0, -5, 0, 2.0f}, {0, 5, 0, 2.0f}}, tan(2, Vec4f(0, 1, 0, 0));
    std::vector<Vec4f> attr{{0, 1, 0.0f, 0}, {0, 1, 0.0f, 0}};
    const Ribbons one = expandRibbons(pw, tan, {0, 2}, p.camera.eye);
    const ImageF first = renderFrame(p, one, tan, attr, {}, nullptr);
    pw.insert(pw.end(), pw.begin(), pw.end());
    tan.insert(tan.end(), tan.begin(), tan.end());
    attr.push_back({1, 1, 1.0f, 0});
    attr.push_back({1, 1, 1.0f, 0});
    const Ribbons two = expandRibbons(pw, tan, {0, 2, 4}, p.camera.eye);
    const ImageF both = renderFrame(p, two, tan, attr, {}, nullptr);
    EXPECT_GT(first.coverage[centre], 0.0f);
    EXPECT_EQ(both.rgb, first.rgb);
    attr[0].z = attr[1].z = 1.0f;  // the second strand's shading for the first: a different frame
    EXPECT_NE(renderFrame(p, one, tan, attr, {}, nullptr).rgb, first.rgb);
  }
}

TEST(Shadows, OpacityMapsCountTheStrandsAboveAPoint) {
  // 4 strands stacked above the origin, light straight up; below them every opacity map
  // sees all 4 crossings: visibility (1 - a)^4. Between strands 2 and 3 (from the top),
  // OSM with fine slices and DOM with enough layers see 2.
  const int n = 4;
  Stack st = stackedStrands(n);
  const auto& pw = st.pw;
  const auto& tan = st.tan;
  const auto& attr = st.attr;
  const auto& off = st.off;
  for (ShadowMethod m : {ShadowMethod::kOsm, ShadowMethod::kDom}) {
    ShadowParams sp;
    sp.method = m;
    sp.opacity = 0.25;
    sp.mapSize = 64;
    sp.osmSlices = 64;
    sp.domLayers = 8;
    sp.domSpacing = 0.5;
    LightView lv(sp, Vec3d(0, 1, 0), pw, tan, attr, off, {}, "sse4.2", true);
    EXPECT_NEAR(lv.visibility(Vec3d(0.1, -1.0, 0.0), 9999, 0.1), std::pow(0.75, n), 1e-9) << int(m);
    EXPECT_NEAR(lv.visibility(Vec3d(0.1, 2.5, 0.0), 9999, 0.1), std::pow(0.75, 2), 0.03) << int(m);
    EXPECT_NEAR(lv.visibility(Vec3d(0.1, 10.0, 0.0), 9999, 0.1), 1.0, 1e-12) << int(m);  // above all: lit
  }
  // DOM with too few layers under-counts: the approximation it is.
  ShadowParams dom;
  dom.method = ShadowMethod::kDom;
  dom.opacity = 0.25;
  dom.mapSize = 64;
  dom.domLayers = 1;
  dom.domSpacing = 0.5;
  LightView lv(dom, Vec3d(0, 1, 0), pw, tan, attr, off, {}, "sse4.2", true);
  EXPECT_NEAR(lv.visibility(Vec3d(0.1, -1.0, 0.0), 9999, 0.1), 0.75, 1e-9);
}

TEST(Shadows, OpacityMapsExcludeTheShadedStrandsOwnCrossingOnRequest) {
  // A point on the second strand (y = 2) of the stack at y = 1..4, light straight up: the
  // transmittance truth counts the two strands above (0.75^2). The maps also count part of
  // the point's own crossing (the interpolation's fraction of its slice), unless
  // exclude_self removes it; a mesh point (width 0) keeps everything.
  Stack st = stackedStrands(4);
  for (ShadowMethod m : {ShadowMethod::kOsm, ShadowMethod::kDom}) {
    ShadowParams sp;
    sp.method = m;
    sp.opacity = 0.25;
    sp.mapSize = 64;
    sp.osmSlices = 7;
    sp.domLayers = 4;
    sp.domSpacing = 1.3;
    LightView with(sp, Vec3d(0, 1, 0), st.pw, st.tan, st.attr, st.off, {}, "sse4.2", true);
    const double biased = with.visibility(Vec3d(0.1, 2.0, 0.0), 1, 0.5);
    sp.excludeSelf = true;
    LightView without(sp, Vec3d(0, 1, 0), st.pw, st.tan, st.attr, st.off, {}, "sse4.2", true);
    const double fair = without.visibility(Vec3d(0.1, 2.0, 0.0), 1, 0.5);
    EXPECT_LT(biased, std::pow(0.75, 2) - 1e-3) << int(m);
    EXPECT_GT(fair, biased) << int(m);
    EXPECT_EQ(without.visibility(Vec3d(0.1, 2.0, 0.0), 0xFFFFFFFFu, 0.0), biased) << int(m);
  }
}

TEST(Trace, FlatCatmullRomCurvesCoverTheSameWidthAsRibbons) {
  RenderParams p = frontView(64, 48, 16);
  std::vector<Vec4f> pw{{0, -5, 0, 1.0f}, {0, -2, 0, 1.0f}, {0, 2, 0, 1.0f}, {0, 5, 0, 1.0f}};
  std::vector<Vec4f> tan(4, Vec4f(0, 1, 0, 0)), attr(4, Vec4f(0, 1, 0.5f, 0));
  std::vector<uint32_t> off{0, 4};
  Ribbons r = expandRibbons(pw, tan, off, p.camera.eye);
  RenderDiagnostics d;
  ImageF ribbons = renderFrame(p, r, tan, attr, {}, &d, &pw, &off);
  p.hairGeometry = HairGeometry::kCurves;
  ImageF curves = renderFrame(p, r, tan, attr, {}, &d, &pw, &off);
  double a = 0, b = 0;
  for (int x = 0; x < 64; ++x) { a += ribbons.coverage[24 * 64 + x]; b += curves.coverage[24 * 64 + x]; }
  double expectPx = 1.0 / (2 * 10 * std::tan(20.0 * 3.14159265358979323846 / 180)) * 48;
  EXPECT_NEAR(a, expectPx, 0.15);
  EXPECT_NEAR(b, expectPx, 0.15);  // ray-facing flat curve of radius w/2: the same width
}
