// The SDK 11 frame's passes, rule by rule (hand-evaluated Hair.fx / HairShadows.h
// expressions on crafted inputs).
// Tolerances: EXPECT_NEAR compares float32 results with values formed in double or in
// another order: 1e-7 for O(1) shadow weights, 2e-6 for the light direction (normalized
// from 20-unit vectors through an inverted matrix), 1e-5 where points of up to 20 units go
// through two float matrices: a few ulps of each value.
#include "render/sdk11_render.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>

namespace hairref::sdk11 {
namespace {

StrandVariables jitterTable(float jx, float jy) {
  StrandVariables v;
  v.g_TangentJitter.assign(1024, {jx, jy});
  return v;
}

TEST(Sdk11Render, TangentJitterShiftsBothWays) {
  // g_TangentJitter = random() - 0.5 in [-0.5, 0.5): the primary highlight's tangent
  // TPrimary = normalize(T' + 0.3 jitter.x N + ...) leans toward N for a positive jitter and
  // away for a negative one, so the highlight moves toward the root or the tip at random.
  // Seen through the specular term: with L and V placed so the unshifted tangent sits on
  // one flank of the lobe, the two signs give different highlights on either side.
  const HairShadingParameters& p = hairShadingPreset(0);
  Sdk11Textures tx;  // white textures: spec texture 1 (so T' = T + 0.1 N), noise 1
  const Vec3f T(1, 0, 0), V(0, 0, 1), L = normalize3(Vec3f(0.3f, -0.2f, -1.0f));
  const Vec4f up = renderPS(p, tx, jitterTable(0.49f, 0.0f), T, 0.5f, 0.5f, {0, 0, 0, 0}, 0.0f, {0.5f, 0.5f}, 0, V, L);
  const Vec4f down = renderPS(p, tx, jitterTable(-0.49f, 0.0f), T, 0.5f, 0.5f, {0, 0, 0, 0}, 0.0f, {0.5f, 0.5f}, 0, V, L);
  const Vec4f none = renderPS(p, tx, jitterTable(0.0f, 0.0f), T, 0.5f, 0.5f, {0, 0, 0, 0}, 0.0f, {0.5f, 0.5f}, 0, V, L);
  EXPECT_NE(up.x, down.x);
  EXPECT_TRUE((up.x - none.x) * (down.x - none.x) < 0.0f) << up.x << " " << none.x << " " << down.x;
}

TEST(Sdk11Render, ShadowTermsAreTheSamples) {
  // lightDiffuse = 1 - shadow scales the diffuse, lightSpec = (1 - shadow)^2 the three
  // highlights: a full shadow leaves exactly ka x the (white) base colour, half a shadow
  // lies between it and the unshadowed colour.
  const HairShadingParameters& p = hairShadingPreset(1);
  Sdk11Textures tx;
  const StrandVariables sv = jitterTable(0.1f, 0.2f);
  const Vec3f T(0, -1, 0), V = normalize3(Vec3f(0.2f, 0.1f, 1)), L = normalize3(Vec3f(-0.1f, -0.7f, -0.7f));
  const Vec4f dark = renderPS(p, tx, sv, T, 0.5f, 0.5f, {0, 0, 0, 0}, 1.0f, {0.5f, 0.5f}, 3, V, L);
  EXPECT_FLOAT_EQ(dark.x, p.ka * 1.0f);  // white base colour, nothing else survives a full shadow
  EXPECT_EQ(dark.w, 1.0f);
  const Vec4f lit = renderPS(p, tx, sv, T, 0.5f, 0.5f, {0, 0, 0, 0}, 0.0f, {0.5f, 0.5f}, 3, V, L);
  const Vec4f half = renderPS(p, tx, sv, T, 0.5f, 0.5f, {0, 0, 0, 0}, 0.5f, {0.5f, 0.5f}, 3, V, L);
  EXPECT_GT(lit.x, half.x);
  EXPECT_GT(half.x, dark.x);
  // f(s) = ka b + (1 - s) D + (1 - s)^2 S with D the diffuse and S the highlights (> 0
  // here), so (f(1/2) - f(1)) / (f(0) - f(1)) = (D/2 + S/4) / (D + S) lies in (1/4, 1/2);
  // a highlight scaled by (1 - s) instead would make it exactly 1/2.
  const float ratio = (half.x - dark.x) / (lit.x - dark.x);
  EXPECT_GT(ratio, 0.25f);
  EXPECT_LT(ratio, 0.49f);
  // The root darkening is a step below tex.y 0.025: kd, ka, ksP, ksS x 0.75.
  const Vec4f root = renderPS(p, tx, sv, T, 0.5f, 0.02f, {0, 0, 0, 0}, 1.0f, {0.5f, 0.5f}, 3, V, L);
  EXPECT_FLOAT_EQ(root.x, p.ka * 0.75f);
}

TEST(Sdk11Render, ShadowPcfTapsSkipTheCentre) {
  // 36 taps at offsets -5, -3, -1, 1, 3, 5 texels: an occluder texel at the point itself or
  // two texels away is never sampled; one at (+1, +1) or (+5, -5) is, 1 - exp(-8 dz) / 36.
  const int S = 32;
  auto one = [&](int di, int dj) {
    std::vector<float> map(size_t(S) * S, FLT_MAX);
    map[size_t(16 + dj) * S + size_t(16 + di)] = 1.0f;
    return shadowPCF(map, S, (16 + 0.5f) / S, (16 + 0.5f) / S, 1.25f);
  };
  const float tap = (1.0f - std::exp(-8.0f * 0.25f)) / 36.0f;
  EXPECT_EQ(one(0, 0), 0.0f);
  EXPECT_EQ(one(2, 0), 0.0f);
  EXPECT_NEAR(one(1, 1), tap, 1e-7);
  EXPECT_NEAR(one(5, -5), tap, 1e-7);
  EXPECT_EQ(one(7, 0), 0.0f);
  // Occluders behind the point (z < z0) cast nothing.
  std::vector<float> behind(size_t(S) * S, 2.0f);
  EXPECT_EQ(shadowPCF(behind, S, 0.5f, 0.5f, 1.25f), 0.0f);
}

TEST(Sdk11Render, LightBoxOfPresetOne) {
  // UpdateMatrices for the preset-1 light and a box of half-size 10 at the origin: the
  // propagation direction is normalize(at - eye), the centre the box's.
  const LightMatrices L = updateLightMatrices(Vec3f(2.19152f, 15.6187f, -14.4954f), Vec3f(0, 0, 0), 10.0f);
  EXPECT_NEAR(L.vLightDir.x, -0.1023066f, 2e-6);
  EXPECT_NEAR(L.vLightDir.y, -0.7291272f, 2e-6);
  EXPECT_NEAR(L.vLightDir.z, 0.6766882f, 2e-6);
  EXPECT_NEAR(L.lightCenter.x, 0.0f, 1e-5);
  EXPECT_NEAR(L.lightCenter.y, 0.0f, 1e-5);
  // The box's corners map inside the unit texture square.
  for (int k = 0; k < 8; ++k) {
    const Vec3f c((k & 1) ? 10.f : -10.f, (k & 2) ? 10.f : -10.f, (k & 4) ? 10.f : -10.f);
    const Vec4f t = mulPoint4(c, L.mLightViewProjClip2Tex);
    EXPECT_GE(t.x, -1e-5f);
    EXPECT_LE(t.x, 1 + 1e-5f);
    EXPECT_GE(t.y, -1e-5f);
    EXPECT_LE(t.y, 1 + 1e-5f);
  }
}

TEST(Sdk11Render, CameraMatricesAreD3dxLeftHanded) {
  // LookAtLH from (0, 0, -10) at the origin: a point at the origin is 10 in front (view z
  // +10); PerspectiveFovLH(60 degrees) puts it at depth zf (z - zn) / ((zf - zn) z).
  const Float4x4 v = lookAtLH(Vec3f(0, 0, -10), Vec3f(0, 0, 0), Vec3f(0, 1, 0));
  EXPECT_NEAR(mulPoint(Vec3f(0, 0, 0), v).z, 10.0f, 1e-6);
  EXPECT_NEAR(mulPoint(Vec3f(1, 0, 0), v).x, 1.0f, 1e-6);  // +x stays right
  const Float4x4 pr = perspectiveFovLH(3.141592654f / 3, 1.0f, 0.1f, 5000.0f);
  const Vec4f c = mulPoint4(Vec3f(0, 0, 10), pr);
  EXPECT_NEAR(c.w, 10.0f, 1e-5);
  EXPECT_NEAR(c.z / c.w, 5000.0 * (10 - 0.1) / ((5000 - 0.1) * 10), 1e-6);
  const Vec4f top = mulPoint4(Vec3f(0, 10 * std::tan(3.141592654f / 6), 10), pr);
  EXPECT_NEAR(top.y / top.w, 1.0f, 1e-5);  // the top of the 60 degree frustum
}

}  // namespace
}  // namespace hairref::sdk11
