// The SDK 11 interpolation passes, rule by rule, on crafted buffers (hand-evaluated
// expressions of Hair.fx's domain shaders and Hair.cpp's host code). EXPECT_EQ where the
// test repeats the pass's float operations in its order; EXPECT_NEAR(.., 1e-6) where the
// hand value is formed differently (in double, or regrouped) from O(1) quantities, whose
// float rounding stays within a few ulps of 1 (about 1e-7 each).
#include "geom/sdk11_interpolate.h"

#include <gtest/gtest.h>

#include "geom/sdk11_test_frames.h"

#include <cmath>

#include "core/error.h"

namespace hairref::sdk11 {
namespace {

// Three guides of n control vertices hanging along -y from roots spread in x.
HairAsset threeGuides(int n, float h = 0.5f) {
  HairAsset a;
  a.strandOffsets = {0};
  for (int g = 0; g < 3; ++g) {
    for (int i = 0; i < n; ++i) a.positions.push_back(Vec4f(2.0f * float(g), -h * float(i), 0.0f, i < 2 ? -1.0f : 0.0f));
    a.strandOffsets.push_back(uint32_t(a.positions.size()));
    a.rootUv.push_back({0.1f + 0.3f * float(g), 0.5f});
  }
  return a;
}

// A uniform side x side map of `channels` bytes per texel.
Image8 uniformMap(int side, int channels, uint8_t value, const char* source) {
  Image8 m;
  m.source = source;
  m.width = m.height = side;
  m.channels = channels;
  m.texels.assign(size_t(side) * size_t(side) * size_t(channels), value);
  return m;
}
Image8 rawMap(uint8_t value) { return uniformMap(256, 1, value, "crafted.raw"); }
Image8 rgbaMap(uint8_t red) { return uniformMap(4, 4, red, "crafted.dds"); }

using test::framesAlongMinusY;

// Tables with every entry chosen: circular offset (0.5, 0), no deviation, full length.
StrandVariables tables(uint32_t lengthMax, uint32_t guides) {
  StrandVariables v;
  v.lengthMax = lengthMax;
  v.g_StrandLengths.assign(1024, 1.0f);
  v.g_strandDeviations.assign(size_t(1024) * lengthMax, {0.0f, 0.0f});
  v.g_StrandSizes.assign(1024, 0.06f);
  v.g_curlDeviations.assign(size_t(guides) * lengthMax, {0.0f, 0.0f});
  v.g_StrandCoordinates.assign(1024, {0.2f, 0.3f});
  v.g_StrandCircularCoordinates.assign(1024, {0.5f, 0.0f});
  v.g_TangentJitter.assign(1024, {0.0f, 0.0f});
  return v;
}

struct Fixture {
  HairAsset asset;
  TessellationInput tin;
  TessellatedBuffers tess;
  InterpolationInput in;
  StrandVariables sv;
  InterpolateConstants k;
  explicit Fixture(int n = 7, uint8_t clumpCount = 255, uint8_t wispCount = 255) : asset(threeGuides(n)) {
    tin = createTessellationInput(asset);
    tessellateGSBSplineSB(tin, asset.positions, &tess);
    tessellateVSBSplineSBCFs(tin, framesAlongMinusY(asset), &tess);
    tessellateVSBSplineLengths(tin, &tess);
    in = createInterpolationInput(asset, tin, rawMap(clumpCount), rawMap(wispCount), {{0, 1, 2}});
    sv = tables(tin.g_TessellatedMasterStrandLengthMax, 3);
    k.g_maxLengthToRoot = tin.g_maxHairLength;
  }
};

TEST(Sdk11Interpolate, CountsComeFromTheRawMapsByTruncation) {
  // Bytes whose counts round and truncate differently: int(float(200 / 255.0) 80) =
  // int(62.75) = 62 per guide, int(float(181 / 255.0) 45) = int(31.94) = 31 per wisp.
  Fixture s(7, 200, 181);
  EXPECT_EQ(s.in.g_SStrandsPerMasterStrandCumulative, (std::vector<int32_t>{62, 124, 186}));
  EXPECT_EQ(s.in.g_MStrandsPerWispCumulative, (std::vector<int32_t>{31}));
  EXPECT_EQ(s.in.g_MaxSStrandsPerControlHair, 62);
  // The wisp's per-guide buffers: first tessellated vertices as floats, counts - 1, least.
  EXPECT_EQ(s.in.g_MasterStrandRootIndices[0], (std::array<float, 3>{0, 13, 26}));
  EXPECT_EQ(s.in.g_MasterStrandLengths[0], (std::array<float, 4>{12, 12, 12, 12}));
  // A scalp uv of 1.0 would index past the 256 x 256 map: an error naming the guide.
  HairAsset bad = threeGuides(7);
  bad.rootUv[1] = {1.0f, 0.5f};
  const TessellationInput tin = createTessellationInput(bad);
  try {
    createInterpolationInput(bad, tin, rawMap(128), rawMap(128), {{0, 1, 2}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("guide 1"), std::string::npos) << e.what();
  }
}

TEST(Sdk11Interpolate, EmptyPatchesStillDrawOneStrand) {
  // Guide counts 0, 70, 10 (cumulative 0, 70, 80): pass iFirstPatchHair = 0 draws max(0, 1)
  // = 1, 64, 10; pass 64 draws 1 (nothing left), 6, 1 (nothing left).
  Fixture s;
  s.in.g_SStrandsPerMasterStrandCumulative = {0, 70, 80};
  s.in.g_MaxSStrandsPerControlHair = 70;
  s.in.g_MStrandsPerWispCumulative = {0};
  s.in.g_MaxMStrandsPerWisp = 0;  // no M pass at all
  const std::vector<PatchDraw> d = planDraws(s.in, s.tin, 1.0f);
  ASSERT_EQ(d.size(), 6u);
  const int hairs[6] = {1, 64, 10, 1, 6, 1};
  const int32_t first[6] = {0, 0, 70, 64, 64, 134};
  const bool extra[6] = {true, false, false, true, false, true};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(d[size_t(i)].hairs, hairs[i]) << i;
    EXPECT_EQ(d[size_t(i)].firstID, first[i]) << i;
    EXPECT_EQ(d[size_t(i)].extra, extra[i]) << i;
    EXPECT_EQ(d[size_t(i)].vertices, 12u);  // S: vertices 0 .. MasterStrandLength - 2
  }
  // The LOD factor scales the isolines, rounded up, never below 1.
  EXPECT_EQ(isolineCount(10, 0.55f), 6);
  EXPECT_EQ(isolineCount(-3, 0.55f), 1);
  // Under a fractional factor the domain shader's int(v Edges[0] + 0.5) repeats an index
  // and skips the last: Edges[0] = 3.1 draws 4 isolines with hair indices 0, 1, 2, 2.
  PatchDraw frac{false, 0, 0, 4, 12, false, 3.1f};
  EXPECT_EQ(frac.hairIndex(0), 0);
  EXPECT_EQ(frac.hairIndex(1), 1);
  EXPECT_EQ(frac.hairIndex(2), 2);
  EXPECT_EQ(frac.hairIndex(3), 2);
}

TEST(Sdk11Interpolate, ClumpStrandFollowsTheSdkExpressions) {
  Fixture s;
  const uint32_t guide = 1, root = s.tin.first(guide);
  const Image8 width = rgbaMap(255);
  for (uint32_t v : {0u, 3u, 7u}) {
    const InterpolatedVertex o = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, guide, 5, v);
    const size_t vi = root + v;
    const float l = s.tess.g_TessellatedLengthsToRoots[vi];
    const float r = 1.0f * (0.7f * (1 - l) + 0.05f * l);
    // P = M + Y cc.x r + Z cc.y r with Y = +x, cc = (0.5, 0): x moves by 0.5 r; the root
    // vertex is pushed by -0.25 times the frame's x axis (the chord, -y) into the scalp.
    const Vec4f* frames = s.tess.g_tessellatedCoordinateFrames.data() + 3 * vi;
    float x = s.tess.g_TessellatedMasterStrand[vi].x + (frames[1].x * 0.5f) * r;
    float y = s.tess.g_TessellatedMasterStrand[vi].y;
    if (v == 0) y -= 0.25f * frames[0].y;
    EXPECT_NEAR(frames[0].y, -1.0f, 1e-7);
    EXPECT_EQ(o.Position.x, x) << v;
    EXPECT_EQ(o.Position.y, y) << v;
    EXPECT_EQ(o.ID, 5);
    EXPECT_EQ(o.scalpTexcoords.x, s.asset.rootUv[guide].x);
  }
  // The last generated vertex (MasterStrandLength - 2 = 11) has width EPSILON, then tapered.
  const InterpolatedVertex last = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, guide, 5, 11);
  const float l11 = s.tess.g_TessellatedLengthsToRoots[root + 11], lt = 0.7f * 1.0f;
  EXPECT_EQ(last.width, kEpsilon * ((1 + (lt * (1 - 0.05f)) / (1 - lt)) - ((1 - 0.05f) * l11) / (1 - lt)));
  // Thinning: g_StrandLengths 0.2 -> maxLength 0.6; past it the width is EPSILON.
  s.sv.g_StrandLengths[5] = 0.2f;
  const InterpolatedVertex cut = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, guide, 5, 9);
  EXPECT_GT(s.tess.g_TessellatedLengthsToRoots[root + 9], 0.6f);
  EXPECT_LT(cut.width, 1e-4f);
  // Deviations join the clump coordinates before the radius scale: a deviation d at
  // vertex v moves it by d r(l), not by d.
  s.sv.g_StrandLengths[5] = 1.0f;
  const InterpolatedVertex plain = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, guide, 5, 6);
  s.sv.g_strandDeviations[5 * s.sv.lengthMax + 6] = {0.0f, 2.0f};
  const InterpolatedVertex dev = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, guide, 5, 6);
  const float l6 = s.tess.g_TessellatedLengthsToRoots[root + 6];
  EXPECT_NEAR(dev.Position.z - plain.Position.z, -2.0f * (0.7f * (1 - l6) + 0.05f * l6), 1e-6);  // along Z = -z
}

TEST(Sdk11Interpolate, HeadTurnCarriesTheClumpOffsetsWithTheScalp) {
  // Turn the guides and their simulated frames 90 degrees about y: (x, y, z) -> (z, y, -x).
  Fixture s;
  const Image8 width = rgbaMap(255);
  const InterpolatedVertex before = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, 1, 5, 6);
  const Vec3f offBefore = before.Position - s.tess.g_TessellatedMasterStrand[s.tin.first(1) + 6].xyz();
  auto turn = [](const Vec4f& p) { return Vec4f(p.z, p.y, -p.x, p.w); };
  std::vector<Vec4f> pos = s.asset.positions, frames = framesAlongMinusY(s.asset);
  for (auto& p : pos) p = turn(p);
  for (auto& f : frames) f = turn(f);
  tessellateGSBSplineSB(s.tin, pos, &s.tess);
  tessellateVSBSplineSBCFs(s.tin, frames, &s.tess);
  const InterpolatedVertex after = interpolateDSSingleStrand(s.k, s.tin, s.tess, s.sv, s.in, &width, 1, 5, 6);
  const Vec3f offAfter = after.Position - s.tess.g_TessellatedMasterStrand[s.tin.first(1) + 6].xyz();
  EXPECT_NEAR(offAfter.x, offBefore.z, 1e-6);
  EXPECT_NEAR(offAfter.z, -offBefore.x, 1e-6);
  EXPECT_GT(std::fabs(offAfter.z), 0.05f);
}

TEST(Sdk11Interpolate, MultiStrandWeightsCollisionBlendAndWidthOrder) {
  Fixture s;
  const Image8 width = rgbaMap(255);
  // No collision (c = 1000): P = 0.2 G0 + 0.3 G1 + 0.5 G2 at the same vertex index.
  const InterpolatedVertex o = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 4, 1000.0f);
  const auto& T = s.tess.g_TessellatedMasterStrand;
  const float bx = (T[0 + 4].x * 0.2f + T[13 + 4].x * 0.3f) + T[26 + 4].x * ((1 - 0.2f) - 0.3f);
  EXPECT_EQ(o.Position.x, bx);
  // Collision at vertex 10: from vertex 10 on, w = 1 (the closest guide, 2, plus its clump
  // offset); at vertex 10 - 30 = -20.. (here vertex 4 with c = 34): w = sin(0) / 2 + 1/2.
  const InterpolatedVertex full = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 10, 10.0f);
  const float l = s.tess.g_TessellatedLengthsToRoots[26 + 10];
  EXPECT_NEAR(full.Position.x, T[26 + 10].x + 0.5f * (0.7f * (1 - l) + 0.05f * l), 1e-6);
  const InterpolatedVertex half = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 4, 34.0f);
  const float l4 = s.tess.g_TessellatedLengthsToRoots[26 + 4];
  const float clumpX = T[26 + 4].x + 0.5f * (0.7f * (1 - l4) + 0.05f * l4);
  EXPECT_NEAR(half.Position.x, 0.5f * bx + 0.5f * clumpX, 1e-6);
  // A quarter of the way in (c = 49: linear weight 1/4) the sine smoothing gives
  // 1/2 + sin(-pi/4) / 2 = 0.1464, not 1/4.
  const InterpolatedVertex quarter = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 4, 49.0f);
  const double wq = 0.5 + 0.5 * std::sin(-0.25 * 3.14159265358979);
  EXPECT_NEAR(quarter.Position.x, (1 - wq) * bx + wq * clumpX, 1e-6);
  // EPSILON at vertex lengths.w - 1 = 11 comes after the taper: exactly EPSILON.
  const InterpolatedVertex last = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 11, 1000.0f);
  EXPECT_EQ(last.width, kEpsilon);
  // The taper starts at lerp(0.7, 0.5, r) = 0.5 for a red of 1.
  const InterpolatedVertex mid = interpolateDSMultiStrand(s.k, s.tess, s.sv, s.in, s.tin, &width, 0, 7, 8, 1000.0f);
  const auto& L = s.tess.g_TessellatedLengthsToRoots;
  const float l8 = (0.2f * L[0 + 8] + 0.3f * L[13 + 8]) + ((1 - 0.2f) - 0.3f) * L[26 + 8];  // the barycentric length
  ASSERT_GT(l8, 0.5f);
  const float lt = 0.7f + 1.0f * ((0.7f - 0.2f) - 0.7f);
  EXPECT_EQ(mid.width, 1.0f * ((1 + (lt * (1 - 0.05f)) / (1 - lt)) - ((1 - 0.05f) * l8) / (1 - lt)));
  // findClosestIndex: the largest coordinate; ties go to the else branch.
  EXPECT_EQ(findClosestIndex(0.2f, 0.3f, 0.5f), 2);
  EXPECT_EQ(findClosestIndex(0.5f, 0.5f, 0.0f), 0);
  EXPECT_EQ(findClosestIndex(0.2f, 0.6f, 0.2f), 1);
}

TEST(Sdk11Interpolate, CollisionTextureHoldsTheFirstVertexInsideTheShrunkObstacles) {
  // One sphere of radius 1.5 centred on guide 2 at y = -3.5 (vertex ~14 of 25 tessellated).
  Fixture s(13);
  CbOnceOnly cb;
  cb.g_NumSphereImplicits = 1;
  Float4x4 sphere;
  sphere.m = {{{1.5f, 0, 0, 0}, {0, 1.5f, 0, 0}, {0, 0, 1.5f, 0}, {4.0f, -3.5f, 0, 1}}};
  cb.CollisionSphereTransformations[0] = sphere;
  cb.CollisionSphereInverseTransformations[0] = inverse(sphere);
  std::vector<Implicit> implicits(1);
  implicits[0].barycentricObstacle = true;
  // The grid: 16 units a side centred at the origin (voxel 0.5).
  Float4x4 gridToWorld;
  gridToWorld.m = {{{16, 0, 0, 0}, {0, 16, 0, 0}, {0, 0, 16, 0}, {0, 0, 0, 1}}};
  const ObstacleTexture o = voxelizeObstacles(cb, implicits, gridToWorld, 10.4f);
  // A voxel centre 0.75 from the centre is inside the sphere but outside it shrunk by 1.2
  // (radius 1.25); one 0.25 away is inside both.
  auto at = [&](float x, float y, float z) {
    const int i = int((x / 16 + 0.5f) * 32), j = int((0.5f - y / 16) * 32), kk = int(std::lround((z / 16 + 0.5f) * 32));
    return o.texels[(size_t(kk) * 32 + size_t(j)) * 32 + size_t(i)];
  };
  EXPECT_EQ(at(4.25f, -3.75f, 0.0f), 20.796875f);
  EXPECT_EQ(at(4.25f, -3.75f - 1.0f, 0.0f), 0.0f);  // 1.27 away: inside radius 1.5, outside 1.25
  s.k.WorldToGrid = inverse(gridToWorld);
  s.sv.g_StrandCoordinates.assign(1024, {0.0f, 0.0f});  // every M strand on guide 2
  s.in.g_MStrandsPerWispCumulative = {12};
  s.in.g_MaxMStrandsPerWisp = 12;
  const CollisionsTexture ct = renderCollisions(s.k, s.tin, s.tess, s.sv, s.in, o);
  // Columns 0 (strands 0..9) and 1 (10, 11) see the same strand path: the first vertex
  // whose bilinear obstacle value passes 18.72; column 2 is untouched.
  const float c0 = ct.at(0, 0);
  EXPECT_LT(c0, 1000.0f);
  EXPECT_GT(c0, 4.0f);  // the roots are far outside
  EXPECT_EQ(ct.at(0, 1), c0);
  EXPECT_EQ(ct.at(0, 2), 1000.0f);
  const Vec3f p = s.tess.g_TessellatedMasterStrand[s.tin.first(2) + uint32_t(c0)].xyz();
  EXPECT_LT(std::hypot(p.x - 4.0f, p.y + 3.5f), 1.25f + 0.5f);
  // A strand rooted inside the head ellipsoid, but outside it shrunk to 1/1.2, is not
  // turned into a clump strand: its vertices never pass the threshold (guide 2 rooted at
  // (4, 0, 0), a sphere of radius 1.1 centred 1 below the root: the root is 1.0 from the
  // centre, inside radius 1.1 and outside 1.1 / 1.2 = 0.92).
  Float4x4 head;
  head.m = {{{1.1f, 0, 0, 0}, {0, 1.1f, 0, 0}, {0, 0, 1.1f, 0}, {4.0f, 1.0f, 0, 1}}};
  cb.CollisionSphereInverseTransformations[0] = inverse(head);
  const ObstacleTexture rooted = voxelizeObstacles(cb, implicits, gridToWorld, 10.4f);
  const CollisionsTexture free = renderCollisions(s.k, s.tin, s.tess, s.sv, s.in, rooted);
  EXPECT_EQ(free.at(0, 0), 1000.0f);
  EXPECT_EQ(collisionColumn(9), 0);
  EXPECT_EQ(collisionColumn(10), 1);
  EXPECT_EQ(collisionColumn(199), 19);
}

TEST(Sdk11Interpolate, DrawsReadTheirGroupsCollisionTexel) {
  // 12 M strands in the wisp: strands 10 and 11 read column 1 (collided at vertex 0: all
  // clump strands), strands 0..9 column 0 (no collision: barycentric).
  Fixture s;
  s.in.g_MStrandsPerWispCumulative = {12};
  s.in.g_MaxMStrandsPerWisp = 12;
  s.in.g_SStrandsPerMasterStrandCumulative = {1, 2, 3};
  s.in.g_MaxSStrandsPerControlHair = 1;
  CollisionsTexture ct;
  ct.wisps = 1;
  ct.texels.assign(kMaxInterpolatedPerWisp, 1000.0f);
  ct.texels[1] = 0.0f;
  const Image8 width = rgbaMap(255);
  InterpolatedHair h;
  renderInterpolatedHair(s.k, s.tin, s.tess, s.sv, s.in, ct, &width, &width, &h);
  ASSERT_EQ(h.mStrands, 12u);
  ASSERT_EQ(h.sStrands, 3u);
  EXPECT_EQ(h.multi[11], 1);
  EXPECT_EQ(h.multi[12], 0);
  const auto& T = s.tess.g_TessellatedMasterStrand;
  const float bx = (T[5].x * 0.2f + T[13 + 5].x * 0.3f) + T[26 + 5].x * ((1 - 0.2f) - 0.3f);
  EXPECT_EQ(h.vertices[h.offsets[9] + 5].Position.x, bx);
  EXPECT_NE(h.vertices[h.offsets[10] + 5].Position.x, bx);
  EXPECT_NEAR(h.vertices[h.offsets[10] + 5].Position.x, T[26 + 5].x + 0.5f * (0.7f * (1 - s.tess.g_TessellatedLengthsToRoots[26 + 5]) +
                                                                            0.05f * s.tess.g_TessellatedLengthsToRoots[26 + 5]), 1e-6);
  EXPECT_EQ(h.guide[10], 2u);  // the closest guide of coordinates (0.2, 0.3, 0.5)
}

TEST(Sdk11Interpolate, TexturesSampleAsTheSamplersDo) {
  // samLinear wraps: at uv (0, 0) the four corner texels average.
  Image8 m = rgbaMap(0);
  m.texels[0] = 255;                        // texel (0, 0)
  m.texels[size_t(3 * 4 + 3) * 4] = 255;    // texel (3, 3)
  EXPECT_NEAR(sampleLinearWrap(&m, {0.0f, 0.0f}).x, 0.5f, 1e-7);
  EXPECT_EQ(sampleLinearWrap(nullptr, {0.3f, 0.3f}).x, 1.0f);
  // The obstacle array: bilinear in x, y, nearest slice (ties to even).
  ObstacleTexture o;
  o.texels.assign(32 * 32 * 32, 0.0f);
  o.texels[(size_t(2) * 32 + 0) * 32 + 0] = 8.0f;
  EXPECT_EQ(o.sample(0.0f, 0.0f, 2.4f), 8.0f);
  EXPECT_EQ(o.sample(0.0f, 0.0f, 2.5f), 8.0f);   // 2.5 -> 2
  EXPECT_EQ(o.sample(0.0f, 0.0f, 1.5f), 8.0f);   // 1.5 -> 2
  EXPECT_EQ(o.sample(0.0f, 0.0f, 3.5f), 0.0f);   // 3.5 -> 4
  EXPECT_EQ(o.sample(1.0f / 32, 0.0f, 2.0f), 4.0f);  // halfway between texels 0 and 1
}

}  // namespace
}  // namespace hairref::sdk11
