// The SDK 11 simulation passes, rule by rule: each test evaluates the shader's or the
// host's expression by hand (float32, the operation order written out here) on a crafted
// case and compares bits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/error.h"
#include "pipeline/pipeline.h"
#include "sim/sdk11_host.h"
#include "sim/sdk11_simulate.h"
#include "test_util.h"

using namespace hairref;
using namespace hairref::sdk11;

namespace {

bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool sameBits(const Vec3f& a, const Vec3f& b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z); }

// A straight strand of n vertices hanging down -y from `root`, spacing `seg`, SDK pin flags.
std::vector<Vec4f> hanging(int n, Vec3f root = {0, 0, 0}, float seg = 0.25f) {
  std::vector<Vec4f> v;
  for (int i = 0; i < n; ++i) v.push_back(Vec4f(root.x, root.y - seg * float(i), root.z, 0.0f));
  setSdkPinFlags(v);
  return v;
}

HairAsset assetOf(const std::vector<std::vector<Vec4f>>& strands) {
  HairAsset a;
  for (auto& s : strands) {
    a.addStrand(s);
    a.rootUv.push_back(Vec2f{0.0f, 0.0f});
  }
  return a;
}

// A 2x1 single-channel map: texel 0 = a, texel 1 = b.
Image8 map2(uint8_t a, uint8_t b) {
  Image8 m;
  m.width = 2;
  m.height = 1;
  m.channels = 1;
  m.texels = {a, b};
  return m;
}

// The buffers for one strand with given stiffness, ready for addForcesAndIntegrate.
SimulateBuffers buffersOf(const HairAsset& a) {
  SimulateBuffers b;
  b.particlePositions = b.previousParticlePositions = b.g_OriginalMasterStrand = a.positions;
  for (uint32_t s = 0; s < a.strandCount(); ++s) b.g_SimulationStrandOffsets.push_back(int32_t(a.strandOffsets[s + 1]));
  b.g_stiffness.assign(a.positions.size(), 0.0f);
  b.particleDistanceConstraintLengths.assign(a.positions.size(), 0.25f);
  b.particleAngularLengthAndStiffness.assign(a.positions.size(), {0.5f, 1.0f});
  b.g_coordinateFrames.assign(3 * a.positions.size(), Vec4f(0, 0, 0, 0));
  b.g_OriginalVectors.assign(a.positions.size(), Vec3f(0, 0, 0));
  return b;
}

// The unit sphere scaled by r and moved to c, as the host passes it (and its inverse).
void addSphere(CbOnceOnly& cb, float r, Vec3f c) {
  const size_t i = size_t(cb.g_NumSphereImplicits++);
  cb.CollisionSphereTransformations[i] = multiply(d3dxScaling(r, r, r), d3dxTranslation(c.x, c.y, c.z));
  cb.CollisionSphereInverseTransformations[i] = inverse(cb.CollisionSphereTransformations[i]);
}

}  // namespace

// ---- host: CreateForceVB

TEST(Sdk11Stiffness, PointSampledLocalStiffBlendedByVertexIndex) {
  HairAsset a = assetOf({hanging(20)});
  // u = 0.6 falls in texel 1 by truncation (0.6 * 2 = 1.2); a bilinear sample would mix in texel 0.
  a.rootUv[0] = Vec2f{0.6f, 0.5f};
  // A byte whose stiffness differs between the texel forms byte x (1/255) (D3DXCOLOR's,
  // used) and byte / 255, so the test pins the form.
  auto localOf = [](float t) { return float(double(t * 1.0f) + double(1.0f - t) * 0.1); };
  int byte = 1;
  while (byte < 256 && localOf(float(byte) * (1.0f / 255.0f)) == localOf(float(byte) / 255.0f)) ++byte;
  ASSERT_LT(byte, 256);
  const Image8 m = map2(0, uint8_t(byte));
  const std::vector<float> k = createForceVB(a, &m, false);
  const float t = float(byte) * (1.0f / 255.0f);
  const float localStiff = float(double(t * 1.0f) + double(1.0f - t) * 0.1);
  for (int i = 0; i < 20; ++i) {
    float want;
    if (i < 5) want = localStiff;
    else if (i >= 13) want = 0.0f;
    else {
      const float blend = float(i - 5) / 8.0f;
      want = blend * 0.0f + (1.0f - blend) * localStiff;
    }
    EXPECT_TRUE(sameBits(k[size_t(i)], want)) << "vertex " << i << ": " << k[size_t(i)] << " vs " << want;
  }
  EXPECT_GT(localStiff, t);  // t + 0.1 (1 - t): never below 0.1
}

TEST(Sdk11Stiffness, ShortStiffStrandIsOneThroughoutOnlyAboveTenPercent) {
  HairAsset a = assetOf({hanging(14), hanging(14), hanging(15)});
  a.rootUv = {Vec2f{0.9f, 0.0f}, Vec2f{0.1f, 0.0f}, Vec2f{0.9f, 0.0f}};
  const Image8 m = map2(25, 26);  // 25/255 = 0.098 <= 0.1, 26/255 = 0.102 > 0.1
  const std::vector<float> k = createForceVB(a, &m, false);
  for (uint32_t i = a.strandOffsets[0]; i < a.strandOffsets[1]; ++i) EXPECT_EQ(k[i], 1.0f);   // 14 < 15 vertices, t > 0.1
  EXPECT_LT(k[a.strandOffsets[1]], 1.0f);                                                     // t <= 0.1: the index rule
  EXPECT_EQ(k[a.strandOffsets[1] + 13], 0.0f);
  EXPECT_LT(k[a.strandOffsets[2]], 1.0f);                                                     // 15 vertices: not short
}

TEST(Sdk11Stiffness, ShippedAssetMatchesAnIndependentEvaluation) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair-sdk11", dir);
  LoadedAssets la = loadSceneAssets(sc);
  ASSERT_TRUE(la.stiffnessMap.has_value());
  const std::vector<float> k = createForceVB(la.hair, &*la.stiffnessMap, false);
  // The review's own script (shared/docs/reviews/simulation.md, 1a) found: mean 0.176 and
  // 2,515 vertices at 0 on this asset, and 22 strands under 15 vertices.
  double sum = 0;
  uint64_t zeros = 0;
  for (float v : k) { sum += v; zeros += v == 0.0f; }
  // Strands under 15 vertices are stiff throughout exactly when their root texel is above 0.1.
  uint32_t shortStrands = 0;
  const Image8& m = *la.stiffnessMap;
  for (uint32_t s = 0; s < la.hair.strandCount(); ++s) {
    if (la.hair.strandSize(s) >= 15) continue;
    ++shortStrands;
    const Vec2f uv = la.hair.rootUv[s];
    const unsigned x = std::min(unsigned(uv.x * float(m.width)), unsigned(m.width - 1));
    const unsigned y = std::min(unsigned(uv.y * float(m.height)), unsigned(m.height - 1));
    const bool stiff = double(float(m.texels[(size_t(y) * size_t(m.width) + x) * size_t(m.channels)]) / 255.0f) > 0.1;
    if (stiff) {
      for (uint32_t i = la.hair.strandOffsets[s]; i < la.hair.strandOffsets[s + 1]; ++i) EXPECT_EQ(k[i], 1.0f) << "strand " << s;
    } else {
      EXPECT_LT(k[la.hair.strandOffsets[s]], 1.0f) << "strand " << s;
    }
  }
  EXPECT_EQ(shortStrands, 22u);
  EXPECT_NEAR(sum / double(k.size()), 0.176, 0.0005);
  EXPECT_EQ(zeros, 2515u);
}

// ---- host: spring lengths and thread limits

TEST(Sdk11Springs, ThreadLimitsOfTheShader) {
  EXPECT_TRUE(springPairs(8).empty());  // n <= 8: halfAng1 = max(0, 3 - 3) = 0
  auto p9 = springPairs(9);              // half2 = 4 -> 1 thread; half3 = 3 -> 0
  ASSERT_EQ(p9.size(), 1u);
  EXPECT_EQ(p9[0], std::make_pair(0, 2));
  auto p40 = springPairs(40);            // 16 + 15 threads
  EXPECT_EQ(p40.size(), 31u);
  // First batch at 0,1,4,5,8,9..., second at 2,3,6,7,...; disjoint within a batch.
  EXPECT_EQ(p40[0], std::make_pair(0, 2));
  EXPECT_EQ(p40[1], std::make_pair(1, 3));
  EXPECT_EQ(p40[2], std::make_pair(4, 6));
  EXPECT_EQ(p40[16], std::make_pair(2, 4));
  for (auto& [i, j] : p40) EXPECT_LT(j, 40);
  EXPECT_EQ(p40.back().second, 32);  // vertices 33..39 get no spring (every (i, i+2) pair would be 38)
}

TEST(Sdk11Springs, LongHairStiffnessIsOneShortHairRamps) {
  HairAsset a = assetOf({hanging(11)});
  HostParams p;
  std::vector<float> lin;
  std::vector<std::array<float, 2>> ang;
  createSpringLengths(a, p, &lin, &ang);
  for (auto& v : ang) EXPECT_EQ(v[1], 1.0f);
  EXPECT_TRUE(sameBits(lin[0], std::sqrt((0.0f * 0.0f + 0.25f * 0.25f) + 0.0f * 0.0f)));
  EXPECT_TRUE(sameBits(ang[0][0], 0.5f));
  p.g_useShortHair = true;
  createSpringLengths(a, p, &lin, &ang);
  // Ratio v / 10: 0.0 .. 0.2 full (0.025), 0.3 ramps, 0.5 .. 1 zero.
  EXPECT_EQ(ang[2][1], 0.025f);
  const float ratio = 3.0f / 10.0f;
  EXPECT_TRUE(sameBits(ang[3][1], float(double(0.025f) * (1.0 - double((ratio - 0.25f) / (0.4f - 0.25f))))));
  EXPECT_EQ(ang[5][1], 0.0f);
}

// ---- shader: addForcesAndIntegrate

namespace {
struct OneVertex {
  HairAsset a = assetOf({hanging(4)});
  SimulateBuffers b = buffersOf(a);
  CbPerFrame cb;
  CbOnceOnly once;
  Vec4f run(const Vec4f& pos, const Vec4f& old, float k) {
    return addForcesAndIntegrate(pos, old, Vec4f(0, 0, 0, k), 3, cb, once, b, nullptr, SimulateFixes{}, nullptr);
  }
};
}  // namespace

TEST(Sdk11Integrate, LowSpeedVertexRaisesStiffnessAndScalesForceW) {
  OneVertex v;
  // Rest target (0, -0.75, 0) is 0.1 away: within 1.6, so the pull applies.
  const Vec4f pos(0.1f, -0.75f, 0.0f, 1.0f), old(0.1f, -0.751f, 0.0f, 1.0f);
  const float k = 0.1f;
  const Vec4f out = v.run(pos, old, k);
  // By hand, in the shader's order.
  const float c = k * float(0.05 - 0.02) + 0.02f;           // damping from the unraised k
  const Vec3f vel = (pos.xyz() - old.xyz()) * (1.0f - c);    // |vel| < 0.01: slow
  const float kRaised = std::min(k * 5.0f, 1.0f);            // 0.5
  const float w = k * ((kRaised - k) * 6.0f);                // force.w scaled by the increase
  const float g = ((1.0f - kRaised) * float(1.2 - 0.07) + 0.07f) * 0.5f;
  Vec3f x = (pos.xyz() + vel) + (Vec3f(0.0f, -g, 0.0f) * 0.1f) * 0.1f;
  const float s = w * 0.0475f;
  const Vec3f rest(0.0f, -0.75f, 0.0f);
  x = x * (1.0f - s) + rest * s;
  EXPECT_TRUE(sameBits(out.xyz(), x)) << out.x << " " << out.y << " vs " << x.x << " " << x.y;
  EXPECT_EQ(out.w, 1.0f);
}

TEST(Sdk11Integrate, FastVertexHalvesForceWBeforeGravity) {
  OneVertex v;
  const Vec4f pos(0.0f, -0.75f, 0.0f, 0.0f), old(0.0f, -0.15f, 0.0f, 0.0f);  // |vel| ~ 0.59 > 0.5
  const float k = 0.4f;
  const Vec4f out = v.run(pos, old, k);
  const float c = k * float(0.05 - 0.02) + 0.02f;
  const Vec3f vel = (pos.xyz() - old.xyz()) * (1.0f - c);
  ASSERT_GT(std::sqrt(dot(vel, vel)), 0.5f);
  const float g = ((1.0f - k) * float(1.2 - 0.07) + 0.07f) * 0.5f;  // full gravity, not halved
  Vec3f x = (pos.xyz() + vel) + (Vec3f(0.0f, -g, 0.0f) * 0.1f) * 0.1f;
  const float s = (k * 0.5f) * 0.0475f;                              // the halved force.w
  x = x * (1.0f - s) + Vec3f(0.0f, -0.75f, 0.0f) * s;
  EXPECT_TRUE(sameBits(out.xyz(), x));
}

TEST(Sdk11Integrate, ForceTimesDtTimesDtNotDtSquared) {
  // Find a gravity where (F dt) dt and F (dt dt) round differently, and check the shader's.
  OneVertex v;
  v.cb.TimeStep = 0.1f;
  const Vec4f pos(5.0f, 0.0f, 0.0f, 0.0f);  // far from the rest target: no pull
  int differing = 0;
  for (int i = 1; i < 400; ++i) {
    v.cb.g_gravityStrength = 0.5f + float(i) * 0.0137f;
    const float g = ((1.0f - 0.0f) * float(1.2 - 0.07) + 0.07f) * v.cb.g_gravityStrength;
    const Vec4f out = v.run(pos, pos, 0.0f);
    const float want = 0.0f + (-g * 0.1f) * 0.1f, other = 0.0f + -g * (0.1f * 0.1f);
    EXPECT_TRUE(sameBits(out.y, want)) << i;
    differing += !sameBits(want, other);
  }
  EXPECT_GT(differing, 0);  // the test can tell the two forms apart
}

TEST(Sdk11Integrate, RestTargetIsPushedOutOfTheImplicits) {
  OneVertex v;
  // A sphere of radius 1 at (0, -0.75, 0.5) swallows the rest position (0, -0.75, 0).
  addSphere(v.once, 1.0f, Vec3f(0.0f, -0.75f, 0.5f));
  const Vec4f pos(0.0f, -0.75f, -0.6f, 0.0f);
  const Vec4f out = v.run(pos, pos, 0.5f);
  Vec4f target(0.0f, -0.75f, 0.0f, 1.0f);
  addObstacleCollisionResponse(target, v.once, SimulateFixes{}, nullptr);
  EXPECT_NEAR(target.z, -0.5f, 1e-6f);
  // The pulled result lies between the integrated point and the projected target.
  EXPECT_LT(out.z, -0.5f);
  const float kR = std::min(0.5f * 5.0f, 1.0f), w = 0.5f * ((kR - 0.5f) * 6.0f), s = w * 0.0475f;
  const float g = ((1.0f - kR) * float(1.2 - 0.07) + 0.07f) * 0.5f;
  Vec3f x = (pos.xyz() + Vec3f(0, 0, 0) * (1.0f - (0.5f * float(0.05 - 0.02) + 0.02f))) + (Vec3f(0.0f, -g, 0.0f) * 0.1f) * 0.1f;
  x = x * (1.0f - s) + target.xyz() * s;
  EXPECT_TRUE(sameBits(out.xyz(), x));
}

TEST(Sdk11Integrate, RootFollowsRootTransformation) {
  OneVertex v;
  v.cb.RootTransformation = d3dxTranslation(0.5f, 0.0f, 0.0f);
  const Vec4f root(0.0f, 0.0f, 0.0f, -1.0f);
  const Vec4f out = v.run(root, root, 0.0f);
  EXPECT_EQ(out.x, 0.5f);
  EXPECT_EQ(out.w, -1.0f);
}

TEST(Sdk11Integrate, NoMoveSphereIsAForceClampedBeforeScalingAndOnlyForSoftHair) {
  OneVertex v;
  v.once.g_NumSphereNoMoveImplicits = 1;
  v.once.SphereNoMoveImplicitInverseTransform[0] = inverse(d3dxScaling(5.0f, 5.0f, 5.0f));  // radius 5 at the origin
  const Vec4f pos(3.0f, -0.75f, 0.0f, 0.0f);  // inside, 3 units from its rest target
  const Vec4f soft = v.run(pos, pos, 0.1f), stiff = v.run(pos, pos, 0.5f);
  // Soft (raised k 0.5 < 0.9): F gains (rest - x)/|rest - x| * 0.525 = (-0.525, 0, 0).
  const float kR = 0.5f;
  const float g = ((1.0f - kR) * float(1.2 - 0.07) + 0.07f) * 0.5f;
  const Vec3f f = Vec3f(0.0f, -g, 0.0f) + Vec3f(-3.0f, 0.0f, 0.0f) / 3.0f * 0.525f;
  const Vec3f want = (pos.xyz() + Vec3f(0, 0, 0)) + (f * 0.1f) * 0.1f;  // |x - rest| = 3 > 1.6: no pull
  EXPECT_TRUE(sameBits(soft.xyz(), want));
  EXPECT_EQ(stiff.x, 3.0f);  // raised k 1 >= 0.9: no push
}

TEST(Sdk11Integrate, WindIsSampledThroughWorldToGridWithTheTextureYFlip) {
  OneVertex v;
  v.cb.g_bApplyHorizontalForce = 1;
  v.cb.g_bAddGravity = 0;
  // A 2x2x2 texture: row y = 0 blows +x, row y = 1 is still; WorldToGrid = identity.
  VelocityTexture3D tex;
  tex.width = tex.height = tex.depth = 2;
  tex.texels.assign(8, Vec4f(0, 0, 0, 0));
  for (int z = 0; z < 2; ++z)
    for (int x = 0; x < 2; ++x) tex.texels[size_t((z * 2 + 0) * 2 + x)] = Vec4f(0.25f, 0, 0, 0);
  auto run = [&](float y) {
    const Vec4f pos(3.0f, y, 0.0f, 0.0f);  // 3 units from the rest target: no rest pull
    return addForcesAndIntegrate(pos, pos, Vec4f(0, 0, 0, 0.2f), 3, v.cb, v.once, v.b, &tex, SimulateFixes{}, nullptr);
  };
  // y = +0.4: grid y 0.9, texture v = 1 - 0.9 = 0.1, texel -0.3 -> row 0 (the wind).
  const Vec4f up = run(0.4f), down = run(-0.4f);
  // The slow rule raises k 0.2 -> 1, so the wind scale is (1 - k) 5 + 5 = 5.
  const float k = 1.0f;
  const float wind = 0.25f * ((1.0f - k) * 5.0f + 5.0f);
  EXPECT_TRUE(sameBits(up.x, 3.0f + (wind * 0.1f) * 0.1f)) << up.x;
  EXPECT_EQ(down.x, 3.0f);  // row 1: still
}

// ---- shader: collisions

TEST(Sdk11Collide, SpheresBeforeCylindersWhateverTheFileOrder) {
  HairAsset a = assetOf({hanging(3)});
  Obstacle cyl, sph;
  cyl.kind = Obstacle::Kind::kCylinder;
  cyl.hasSdkRecord = sph.hasSdkRecord = true;
  cyl.sdkScale = Vec3f(1.0f, 4.0f, 1.0f);
  sph.sdkScale = Vec3f(1.0f, 1.0f, 1.0f);
  sph.sdkTranslation = Vec3f(0.9f, 0.0f, 0.0f);
  a.obstacles = {cyl, sph};  // the cylinder first in the file
  const std::vector<Implicit> im = collisionImplicits(a);
  const CbOnceOnly cb = extractCollisionImplicitMatrices(im, Float4x4::identity());
  ASSERT_EQ(cb.g_NumSphereImplicits, 1);
  ASSERT_EQ(cb.g_NumCylinderImplicits, 1);
  Vec4f p(0.2f, 0.0f, 0.0f, 0.0f);
  addObstacleCollisionResponse(p, cb, SimulateFixes{}, nullptr);
  // Sphere first: out to x = 0.9 - 1 = -0.1 (the point is at 0.7 from its centre, on -x),
  // then the cylinder of radius 1 around y pushes radially to x = -1.
  Vec4f q(0.2f, 0.0f, 0.0f, 0.0f);
  q.setXyz(q.xyz() + sphereConstraint(q, cb, 0, SimulateFixes{}, nullptr));
  EXPECT_NEAR(q.x, -0.1f, 1e-6f);
  q.setXyz(q.xyz() + cylinderConstraint(q, cb, 0, SimulateFixes{}, nullptr));
  EXPECT_TRUE(sameBits(p.xyz(), q.xyz()));
  EXPECT_NEAR(p.x, -1.0f, 1e-6f);
  // The other order ends elsewhere: the cylinder to x = +1, which is inside the sphere
  // (0.1 from its centre), pushed on to 1.9.
  Vec4f r(0.2f, 0.0f, 0.0f, 0.0f);
  r.setXyz(r.xyz() + cylinderConstraint(r, cb, 0, SimulateFixes{}, nullptr));
  r.setXyz(r.xyz() + sphereConstraint(r, cb, 0, SimulateFixes{}, nullptr));
  EXPECT_GT(std::fabs(r.x - p.x), 1.0f);
}

TEST(Sdk11Collide, ImplicitCullNeverChangesABit) {
  // Rotated, scaled spheres and cylinders; points inside, on and around them, -0 included.
  CbOnceOnly cb;
  cb.g_NumSphereImplicits = 2;
  cb.g_NumCylinderImplicits = 1;
  cb.CollisionSphereTransformations[0] = multiply(multiply(d3dxScaling(2.4f, 2.788f, -3.002f), d3dxRotationY(0.4f)), d3dxTranslation(0.018f, 1.109f, 0.157f));
  cb.CollisionSphereTransformations[1] = multiply(d3dxScaling(1.2f, 1.0f, 1.1f), d3dxTranslation(0.0f, -0.8f, 1.3f));
  cb.CollisionCylinderTransformations[0] = multiply(multiply(d3dxScaling(0.5f, 3.0f, 0.5f), d3dxRotationZ(0.3f)), d3dxTranslation(1.0f, -2.0f, 0.0f));
  for (int i = 0; i < 2; ++i) cb.CollisionSphereInverseTransformations[size_t(i)] = inverse(cb.CollisionSphereTransformations[size_t(i)]);
  cb.CollisionCylinderInverseTransformations[0] = inverse(cb.CollisionCylinderTransformations[0]);
  const ImplicitCull cull = ImplicitCull::of(cb);
  uint64_t moved = 0, culledSome = 0;
  for (int i = 0; i < 20000; ++i) {
    const float x = -4.0f + 8.0f * float((int64_t(i) * 7919) % 20000) / 20000.0f;
    const float y = -5.0f + 9.0f * float((int64_t(i) * 104729) % 20000) / 20000.0f;
    const float z = i % 97 == 0 ? -0.0f : -4.0f + 8.0f * float((int64_t(i) * 15485863) % 20000) / 20000.0f;
    Vec4f a(x, y, z, 0.0f), b = a;
    addObstacleCollisionResponse(a, cb, SimulateFixes{}, nullptr);
    addObstacleCollisionResponse(b, cb, SimulateFixes{}, nullptr, &cull);
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << x << " " << y << " " << z;
    moved += !(a.x == x && a.y == y && a.z == z);
    culledSome += cullOutside(cull.sphere[0], Vec4f(x, y, z, 0));
  }
  EXPECT_GT(moved, 1000u);      // points inside were pushed
  EXPECT_GT(culledSome, 5000u);  // and the cull did skip work
}

TEST(Sdk11Collide, SphereCentreIsNanAsInTheShaderAndFixedOnRequest) {
  CbOnceOnly cb;
  addSphere(cb, 2.0f, Vec3f(1.0f, 2.0f, 3.0f));
  SimulateDiagnostics d;
  Vec4f p(1.0f, 2.0f, 3.0f, 0.0f);
  addObstacleCollisionResponse(p, cb, SimulateFixes{}, &d);
  EXPECT_TRUE(std::isnan(p.x));
  EXPECT_EQ(d.sphereCentres, 1u);
  SimulateFixes fix;
  fix.sphereCentre = true;
  Vec4f q(1.0f, 2.0f, 3.0f, 0.0f);
  addObstacleCollisionResponse(q, cb, fix, nullptr);
  EXPECT_EQ(q.xyz(), Vec3f(1.0f, 4.0f, 3.0f));  // +y by the radius
}

TEST(Sdk11Collide, CylinderExitsComparedInHairSpace) {
  // A cylinder squashed in x by 0.1: in object space the radial exit (0.5) is longer than
  // the axial (0.3), in hair space the radial is 0.05.
  CbOnceOnly cb;
  cb.g_NumCylinderImplicits = 1;
  cb.CollisionCylinderTransformations[0] = d3dxScaling(0.1f, 1.0f, 1.0f);
  cb.CollisionCylinderInverseTransformations[0] = inverse(cb.CollisionCylinderTransformations[0]);
  const Vec4f p(0.05f, 0.2f, 0.0f, 0.0f);  // object (0.5, 0.2, 0): hmy 0.3, radial 0.5
  const Vec3f f = cylinderConstraint(p, cb, 0, SimulateFixes{}, nullptr);
  EXPECT_NEAR(f.x, 0.05f, 1e-7f);
  EXPECT_EQ(f.y, 0.0f);
}

// ---- shader: coordinate frames

TEST(Sdk11Frames, InitialFramesAreLeftHandedWithZeroTips) {
  HairAsset a = assetOf({hanging(5), hanging(4, {1, 0, 0})});
  MsvcRand rand;
  const std::vector<Vec4f> cf = initialCoordinateFrames(a, &rand);
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    const uint32_t tip = a.strandOffsets[s + 1] - 1;
    for (int c = 0; c < 3; ++c) EXPECT_EQ(cf[3 * tip + uint32_t(c)], Vec4f(0, 0, 0, 0));
    for (uint32_t i = a.strandOffsets[s]; i < tip; ++i) {
      const Vec3f x = cf[3 * i].xyz(), y = cf[3 * i + 1].xyz(), z = cf[3 * i + 2].xyz();
      EXPECT_NEAR(dot(cross(x, y), z), -1.0f, 1e-5f);  // z = y x x
      EXPECT_NEAR(x.y, -1.0f, 1e-6f);
    }
  }
  // MSVC's rand from seed 1: 41, 18467, 6334 (a documented sequence).
  MsvcRand r;
  EXPECT_EQ(r.next(), 41);
  EXPECT_EQ(r.next(), 18467);
  EXPECT_EQ(r.next(), 6334);
}

TEST(Sdk11Frames, AsinRuleTurnsTheWrongWayAbove90DegreesAndTheFixDoesNot) {
  CoordinateFrame4 cf{Vec4f(1, 0, 0, 0), Vec4f(0, 1, 0, 0), Vec4f(0, 0, 1, 0)};
  // The segment turned by 120 degrees about z, fully blended.
  const float c = std::cos(2.0943951f), s = std::sin(2.0943951f);
  const Vec4f v1(0, 0, 0, 0), v2(c, s, 0, 0);
  SimulateFixes fix;
  const CoordinateFrame4 sdk = updateCoordinateFrame(cf, v1, v2, 1.0f, SimulateFixes{});
  fix.frameAngle = true;
  const CoordinateFrame4 fixed = updateCoordinateFrame(cf, v1, v2, 1.0f, fix);
  // The fix keeps the frame orthogonal (y . x = 0); asin(sin 120) = 60 degrees does not.
  EXPECT_NEAR(dot(fixed.yAxis.xyz(), fixed.xAxis.xyz()), 0.0f, 1e-6f);
  EXPECT_GT(std::fabs(dot(sdk.yAxis.xyz(), sdk.xAxis.xyz())), 0.5f);
  // A tip frame (zero) is left as it is.
  const CoordinateFrame4 zero{};
  EXPECT_EQ(updateCoordinateFrame(zero, v1, v2, 0.1f, SimulateFixes{}).xAxis, Vec4f(0, 0, 0, 0));
}

// ---- host: one frame after another

TEST(Sdk11Host, RootsLagTheHeadByOneFrameAndPrevIsTheStartPosition) {
  HairAsset a = assetOf({hanging(10)});
  HostParams p;
  p.g_collisions = false;
  Simulation sim(p, a, nullptr);
  const Float4x4 inc = d3dxTranslation(0.25f, 0.0f, 0.0f);
  sim.frame(inc);
  const auto& b = sim.buffers();
  EXPECT_EQ(b.particlePositions[0].x, 0.0f);  // frame 1: RootTransformation = identity
  EXPECT_EQ(sim.lastPerFrame().currentHairTransformation, inc);  // the rest target already moved
  const Vec4f before = b.particlePositions[5];
  sim.frame(inc);
  EXPECT_EQ(b.particlePositions[0].x, 0.25f);  // frame 2: the first increment
  EXPECT_EQ(b.previousParticlePositions[0].x, 0.0f);  // pinned prev: the pre-step position
  EXPECT_EQ(b.previousParticlePositions[5], before);
  EXPECT_TRUE(sameBits(sim.totalTransform().m[3][0], 0.25f + 0.25f));
}

TEST(Sdk11Host, NoIntegrationInTheFirstFourDispatches) {
  HairAsset a = assetOf({hanging(10)});
  HostParams p;
  p.g_collisions = false;
  p.g_addGravity = false;
  p.g_applyHForce = false;
  Simulation sim(p, a, nullptr);
  // Give the free vertices a velocity the first four dispatches must ignore.
  auto& b = sim.buffers();
  for (size_t i = 2; i < 10; ++i) b.previousParticlePositions[i].x = -0.05f;
  for (int f = 1; f <= 4; ++f) {
    sim.frame(Float4x4::identity());
    EXPECT_EQ(sim.lastPerFrame().g_integrate, 0) << f;
    EXPECT_EQ(b.particlePositions[5].x, 0.0f) << f;  // the rest pose with zero velocity stays put
  }
  b.previousParticlePositions[5].x = -0.05f;
  sim.frame(Float4x4::identity());
  EXPECT_EQ(sim.lastPerFrame().g_integrate, 1);
  EXPECT_GT(b.particlePositions[5].x, 0.0f);
}

TEST(Sdk11Host, StrandOfEightVerticesGetsNoSprings) {
  // With springs of stiffness 1 at rest length 0 a spring would pull vertex 0 and 2
  // together; n = 8 has none, so the strand is as without springs.
  HairAsset a = assetOf({hanging(8)});
  HostParams p;
  p.g_collisions = false;
  Simulation with(p, a, nullptr), without(p, a, nullptr);
  for (auto& v : with.buffers().particleAngularLengthAndStiffness) v = {0.0f, 1.0f};
  for (auto& v : without.buffers().particleAngularLengthAndStiffness) v = {0.0f, 0.0f};
  for (int f = 0; f < 8; ++f) {
    with.frame(Float4x4::identity());
    without.frame(Float4x4::identity());
  }
  EXPECT_EQ(std::memcmp(with.buffers().particlePositions.data(), without.buffers().particlePositions.data(), 8 * sizeof(Vec4f)), 0);
  // Nine vertices do get the (0, 2) spring.
  HairAsset a9 = assetOf({hanging(9)});
  Simulation w9(p, a9, nullptr), wo9(p, a9, nullptr);
  for (auto& v : w9.buffers().particleAngularLengthAndStiffness) v = {0.0f, 1.0f};
  for (auto& v : wo9.buffers().particleAngularLengthAndStiffness) v = {0.0f, 0.0f};
  w9.frame(Float4x4::identity());
  wo9.frame(Float4x4::identity());
  EXPECT_NE(std::memcmp(w9.buffers().particlePositions.data(), wo9.buffers().particlePositions.data(), 9 * sizeof(Vec4f)), 0);
}

TEST(Sdk11Host, CreateBuffersDrawsAreReplayedByCount) {
  // The review's independent replay of CreateBuffers' random tables for nvidia-longhair's
  // 166 strands after the loader's 498 draws (shared/docs/reviews, /tmp replay): 19,470.
  std::vector<std::vector<Vec4f>> strands(166, hanging(40));
  const HairAsset a166 = assetOf(strands);
  MsvcRand r;
  for (int i = 0; i < 166 * 3; ++i) r.next();
  const MsvcRand start = r;
  const StrandVariables v = createStrandVariables(&r, a166, false);
  EXPECT_EQ(v.draws, 19470u);
  EXPECT_EQ(v.lengthMax, 79u);
  // Fixed tables plus 9 Box-Muller pairs per strand: one more strand is 18 more draws
  // unless the rejection loop happens to need a different number of tries.
  MsvcRand a, b;
  const uint64_t na = createStrandVariables(&a, assetOf(std::vector<std::vector<Vec4f>>(10, hanging(8))), false).draws;
  const uint64_t nb = createStrandVariables(&b, assetOf(std::vector<std::vector<Vec4f>>(11, hanging(8))), false).draws;
  EXPECT_GE(nb, na + 18);
  // Hand replay of single entries: g_StrandLengths[0] is draw 4,097 (after the colours'
  // 4,096), random() * 0.8f + 0.2f; g_TangentJitter[1023] the last two draws minus 0.5.
  MsvcRand h = start;
  for (int i = 0; i < 4096; ++i) h.next();
  EXPECT_EQ(v.g_StrandLengths[0], float(double(h.next()) / 32768.0) * 0.8f + 0.2f);
  MsvcRand t = start;
  for (uint64_t i = 0; i + 2 < v.draws; ++i) t.next();
  const float j0 = float(double(t.next()) / 32768.0) - 0.5f, j1 = float(double(t.next()) / 32768.0) - 0.5f;
  EXPECT_EQ(v.g_TangentJitter[1023][0], j0);
  EXPECT_EQ(v.g_TangentJitter[1023][1], j1);
  // Entry 0 of the clump offsets is the guide itself.
  EXPECT_EQ(v.g_StrandCircularCoordinates[0][0], 0.0f);
  EXPECT_EQ(v.g_StrandCircularCoordinates[0][1], 0.0f);
  // Strand sizes: 0.06, the strays 0.06 - 0.0208, (0.75, 0.9] within 0.06 +- 0.0104.
  for (float s : v.g_StrandSizes) EXPECT_TRUE(s == 0.06f || s == 0.06f - 0.0208f || std::fabs(s - 0.06f) <= 0.0105f) << s;
  // The lesser strays (choice in (0.6, 0.8], about 20% of 1,024) get sd = 100 at their last
  // CV because (numCVs - 1) / numCVs is integer 0: their tip deviation reaches tens of
  // units, where sd 4 would stay near 1. Counting entries past 5 units sees the rule.
  int wild = 0;
  for (int e = 0; e < 1024; ++e) {
    float m = 0;
    for (uint32_t k = 0; k < v.lengthMax; ++k) {
      const auto& d = v.g_strandDeviations[size_t(e) * v.lengthMax + k];
      m = std::max(m, std::hypot(d[0], d[1]));
    }
    wild += m > 5.0f;
  }
  EXPECT_GT(wild, 150);
  EXPECT_LT(wild, 260);
}

TEST(Sdk11Host, StrandLongerThanAThreadGroupIsRejected) {
  HairAsset a = assetOf({hanging(65)});
  HostParams p;
  Simulation sim(p, a, nullptr);
  EXPECT_THROW(sim.frame(Float4x4::identity()), Error);
}

TEST(Sdk11Host, FloatInverseAndMultiplyAreD3dxAlgebra) {
  const Float4x4 m = multiply(multiply(d3dxScaling(2.4f, 2.788f, -3.002f), d3dxRotationY(0.3f)), d3dxTranslation(0.018f, 1.109f, 0.157f));
  bool ok = false;
  const Float4x4 inv = inverse(m, &ok);
  ASSERT_TRUE(ok);
  const Float4x4 id = multiply(m, inv);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(id.m[size_t(i)][size_t(j)], i == j ? 1.0f : 0.0f, 2e-7f) << i << j;
  EXPECT_TRUE(sameBits(mulPoint(Vec3f(1, 2, 3), d3dxTranslation(0.5f, 0, 0)).x, 1.5f));
}

TEST(Sdk11Host, GridDiameterIsTwiceTheLongestStrandPlusTheHeadRadius) {
  // Strands of 4 x 0.25 and 9 x 0.25 units; the head record's largest scale 3.002.
  HairAsset a = assetOf({hanging(5), hanging(10, {1, 0, 0})});
  Obstacle head;
  head.hasSdkRecord = true;
  head.labels = {"head"};
  head.sdkScale = Vec3f(2.4f, 2.788f, 3.002f);
  a.obstacles = {head};
  float len = 0.0f;
  for (int i = 0; i < 9; ++i) len += 0.25f;
  EXPECT_TRUE(sameBits(gridDiameter(a), (len + 3.002f) * 2.0f));
  a.obstacles.clear();  // no head: the strands alone
  EXPECT_TRUE(sameBits(gridDiameter(a), (len + 0.0f) * 2.0f));
}
