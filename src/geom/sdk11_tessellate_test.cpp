// The SDK 11 tessellation passes, rule by rule, on crafted strands (hand-evaluated
// expressions of Hair.fx / LoadHairFile.cpp).
// Tolerances: EXPECT_NEAR compares float32 results of O(1) with values formed in double or
// in another order; 1e-7 to 2e-6 is a few ulps of such values (the bound per test says
// which).
#include "geom/sdk11_tessellate.h"

#include <gtest/gtest.h>

#include "geom/sdk11_test_frames.h"

#include <cmath>

#include "core/error.h"

namespace hairref::sdk11 {
namespace {

// Strands along -y from root (x0, 0, 0) with spacing h; w = the SDK pin flags.
HairAsset straightStrands(const std::vector<int>& counts, float h = 0.5f) {
  HairAsset a;
  a.strandOffsets = {0};
  float x0 = 0;
  for (int n : counts) {
    for (int i = 0; i < n; ++i) a.positions.push_back(Vec4f(x0, -h * float(i), 0.0f, i < 2 ? -1.0f : (i == n - 1 ? 1.0f : 0.0f)));
    a.strandOffsets.push_back(uint32_t(a.positions.size()));
    x0 += 3.0f;
  }
  return a;
}

using test::framesAlongMinusY;

TEST(Sdk11Tessellate, DrawPointsFollowTheHostLoop) {
  // CreateMasterStrandTesselatedInputVB for n = 7: first segment (0, -2) (0, -1.5), middle
  // (v, 0) (v, 0.5) for v = 0..3, last (3, 2) (3, 2.5), end vertex (3, 3).
  const TessellationInput in = createTessellationInput(straightStrands({7, 3}));
  const std::vector<std::pair<uint32_t, float>> want = {{0, -2}, {0, -1.5f}, {0, 0}, {0, 0.5f}, {1, 0}, {1, 0.5f}, {2, 0},
                                                        {2, 0.5f}, {3, 0}, {3, 0.5f}, {3, 2}, {3, 2.5f}, {3, 3}};
  ASSERT_EQ(in.count(0), 13u);
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(in.g_TessellatedMasterStrandVBInitial[k].controlVertexIndex, want[k].first) << k;
    EXPECT_EQ(in.g_TessellatedMasterStrandVBInitial[k].u, want[k].second) << k;
  }
  // n = 3 (vertices 7..9): first (7, -2) (7, -1.5), last (e - 4 = 6, 2) (6, 2.5), end (6, 3):
  // the u > 1 window reads 7, 8, 9, 9.
  EXPECT_EQ(in.count(1), 5u);
  EXPECT_EQ(in.g_tessellatedMasterStrandRootIndex[1], 18);
  EXPECT_EQ(in.g_TessellatedMasterStrandVBInitial[15].controlVertexIndex, 6u);
  EXPECT_EQ(controlWindow(in.g_TessellatedMasterStrandVBInitial[15]).u, 0.0f);
  EXPECT_EQ(controlWindow(in.g_TessellatedMasterStrandVBInitial[17]).u, 1.0f);
  EXPECT_EQ(in.g_TessellatedMasterStrandLengthMax, 13u);
  EXPECT_THROW(createTessellationInput(straightStrands({2})), Error);
}

TEST(Sdk11Tessellate, BasisIsTheRowVectorTimesTheMatrix) {
  // u = 0: (1/6, 4/6, 1/6, 0) exactly as the literals round; every u: within 2 ulps of 0.67
  // (the literals' half ulp plus three rounded additions) of the closed form (1-u)^3/6, (3u^3-6u^2+4)/6, (-3u^3+3u^2+3u+1)/6, u^3/6.
  const std::array<float, 4> b0 = bsplineBasis(0.0f);
  EXPECT_EQ(b0[0], 1 / 6.0f);
  EXPECT_EQ(b0[1], 4 / 6.0f);
  EXPECT_EQ(b0[2], 1 / 6.0f);
  EXPECT_EQ(b0[3], 0.0f);
  for (float u : {0.0f, 0.5f, 1.0f}) {
    const double U = u, exact[4] = {std::pow(1 - U, 3) / 6, (3 * U * U * U - 6 * U * U + 4) / 6,
                                    (-3 * U * U * U + 3 * U * U + 3 * U + 1) / 6, U * U * U / 6};
    const std::array<float, 4> b = bsplineBasis(u);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(b[size_t(i)], exact[i], 1.2e-7) << u << " " << i;
  }
}

TEST(Sdk11Tessellate, PositionsAndUnnormalizedTangents) {
  const float h = 0.5f;
  const HairAsset a = straightStrands({7}, h);
  const TessellationInput in = createTessellationInput(a);
  TessellatedBuffers t;
  tessellateGSBSplineSB(in, a.positions, &t);
  // The root point is (1/6) P0 + (4/6) P0 + (1/6) P1: y = -h / 6, not the root.
  EXPECT_NEAR(t.g_TessellatedMasterStrand[0].y, -h / 6.0, 1e-7);
  // The middle reproduces the uniform line: slot 2 + 2m (u = 0) at P(m + 1) = -(m + 1) h.
  for (int m = 0; m < 4; ++m) EXPECT_NEAR(t.g_TessellatedMasterStrand[size_t(2 + 2 * m)].y, -(m + 1) * h, 2e-7) << m;
  // Tangents are the derivative per control segment, not unit: h in the middle, h / 2 at
  // the root (d0 = 0 where C0 = C1: 0.5 d1), w = 0.
  EXPECT_EQ(t.g_TessellatedTangents[5].y, -h);
  EXPECT_EQ(t.g_TessellatedTangents[0].y, -h / 2);
  EXPECT_EQ(t.g_TessellatedTangents[0].w, 0.0f);
  // w is the basis blend of the pin flags started from C0.w: at the root C = P0 P0 P1 P2
  // with flags -1 -1 -1 0, so w = -1 - (1/6 + 4/6 + 1/6) = about -2; free vertices blend to 0.
  EXPECT_NEAR(t.g_TessellatedMasterStrand[0].w, -2.0f, 1e-6);
  EXPECT_EQ(t.g_TessellatedMasterStrand[6].w, 0.0f);
}

TEST(Sdk11Tessellate, FramesComeFromTheSimulatedFramesAndTurnWithThem) {
  const HairAsset a = straightStrands({7, 7});
  const TessellationInput in = createTessellationInput(a);
  const std::vector<Vec4f> f = framesAlongMinusY(a);
  TessellatedBuffers t;
  tessellateGSBSplineSB(in, a.positions, &t);
  tessellateVSBSplineSBCFs(in, f, &t);
  // y, z blend the simulated y, z (here constant): +x and -z, orthonormal to the chord.
  for (uint32_t k = 0; k + 1 < in.count(0); ++k) {
    const Vec3f x = t.g_tessellatedCoordinateFrames[3 * k].xyz(), y = t.g_tessellatedCoordinateFrames[3 * k + 1].xyz(),
                z = t.g_tessellatedCoordinateFrames[3 * k + 2].xyz();
    EXPECT_NEAR(x.y, -1.0f, 1e-6) << k;
    EXPECT_NEAR(y.x, 1.0f, 1e-6) << k;
    EXPECT_NEAR(z.z, -1.0f, 1e-6) << k;
  }
  // The chord at a strand's last vertex reaches the next strand's root (the shader's index).
  const uint32_t last = in.count(0) - 1;
  const Vec3f chord = t.g_TessellatedMasterStrand[last + 1].xyz() - t.g_TessellatedMasterStrand[last].xyz();
  const Vec3f x = t.g_tessellatedCoordinateFrames[3 * last].xyz();
  EXPECT_NEAR(x.x, chord.x / std::sqrt(dot(chord, chord)), 1e-6);
  EXPECT_GT(x.x, 0.5f);
  // A head turn of 90 degrees about y: the simulated frames turn (y: +x -> -z, z: -z ->
  // -x) and so do the tessellated ones, so clump offsets stay on the scalp.
  std::vector<Vec4f> turned = f;
  for (size_t i = 0; i < turned.size(); ++i) {
    const Vec4f v = f[i];
    turned[i] = Vec4f(v.z, v.y, -v.x, 0.0f);
  }
  tessellateVSBSplineSBCFs(in, turned, &t);
  EXPECT_NEAR(t.g_tessellatedCoordinateFrames[3 * 4 + 1].z, -1.0f, 1e-6);
  EXPECT_NEAR(t.g_tessellatedCoordinateFrames[3 * 4 + 2].x, -1.0f, 1e-6);
}

TEST(Sdk11Tessellate, GramSchmidtUsesTheNewYForZ) {
  Vec3f x(1, 0, 0), y(0.5f, 1, 0), z(0.25f, 1, 1);
  gramSchmidtOrthoNormalize(x, y, z);
  EXPECT_NEAR(dot(x, y), 0.0f, 1e-7);
  EXPECT_NEAR(dot(y, z), 0.0f, 1e-7);
  EXPECT_NEAR(dot(x, z), 0.0f, 1e-7);
  EXPECT_NEAR(dot(z, z), 1.0f, 1e-6);
  EXPECT_EQ(y.x, 0.0f);
}

TEST(Sdk11Tessellate, LengthsToRootAreRestFractionsBlended) {
  const float h = 0.5f;
  const HairAsset a = straightStrands({7}, h);
  const TessellationInput in = createTessellationInput(a);
  EXPECT_EQ(in.g_LengthsToRoots[0], 0.0f);
  EXPECT_EQ(in.g_LengthsToRoots[6], 1.0f);
  EXPECT_EQ(in.g_Lengths[0], 6 * h);
  EXPECT_EQ(in.g_maxHairLength, 6 * h);
  TessellatedBuffers t;
  tessellateVSBSplineLengths(in, &t);
  // Slot 0: L0 = L1 = 0, so (1/6) toRoot[1]: not 0 at the root.
  EXPECT_EQ(t.g_TessellatedLengthsToRoots[0], (1 / 6.0f) * in.g_LengthsToRoots[1]);
  EXPECT_GT(t.g_TessellatedLengthsToRoots[0], 0.0f);
  // The end vertex (u = 1 over toRoot 4, 5, 6, 6): (1/6) 5/6 + (4/6 + 1/6) 1, below 1.
  EXPECT_NEAR(t.g_TessellatedLengthsToRoots[12], (5.0 / 6 + 5) / 6, 1e-6);
  EXPECT_LT(t.g_TessellatedLengthsToRoots[12], 1.0f);
}

}  // namespace
}  // namespace hairref::sdk11
