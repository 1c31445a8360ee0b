#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/buffer.h"
#include "core/mat4.h"
#include "core/rng.h"
#include "core/sha256.h"

using namespace hairref;

TEST(Sha256, KnownVectors) {
  // FIPS 180-4 examples.
  EXPECT_EQ(sha256Hex("abc", 3), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("", 0), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  std::string two = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  EXPECT_EQ(sha256Hex(two.data(), two.size()), "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // Streaming in odd pieces gives the same digest.
  std::string million(1000000, 'a');
  Sha256 s;
  for (size_t i = 0; i < million.size(); i += 777) s.update(million.data() + i, std::min<size_t>(777, million.size() - i));
  EXPECT_EQ(s.hexDigest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Rng, CounterBasedIsPureAndDistinctPerKey) {
  RngKey a{7, 3, 2, Purpose::kClumpOffset};
  EXPECT_EQ(randomU64(a, 5), randomU64(a, 5));
  std::set<uint64_t> seen;
  for (uint32_t s = 0; s < 100; ++s)
    for (uint32_t d = 0; d < 10; ++d) seen.insert(randomU64(RngKey{7, s, 0, Purpose::kClumpOffset}, d));
  EXPECT_EQ(seen.size(), 1000u);
  EXPECT_NE(randomU64(RngKey{7, 3, 2, Purpose::kWidth}, 5), randomU64(a, 5));
}

TEST(Rng, UniformMomentsWithinStatisticalBounds) {
  // Mean of n uniforms has sd 1/sqrt(12 n); 5 sd bounds fail with probability ~6e-7.
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    double u = uniform01(RngKey{1, uint32_t(i), 0, Purpose::kTest}, 0);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5.0 / std::sqrt(12.0 * n));
  EXPECT_NEAR(var, 1.0 / 12.0, 0.002);
  double gs = 0, gs2 = 0;
  for (int i = 0; i < n; ++i) {
    Gaussian2 g = gaussianPair(RngKey{2, uint32_t(i), 0, Purpose::kTest}, 0);
    gs += g.x + g.y;
    gs2 += g.x * g.x + g.y * g.y;
  }
  EXPECT_NEAR(gs / (2 * n), 0.0, 5.0 / std::sqrt(2.0 * n));
  EXPECT_NEAR(gs2 / (2 * n), 1.0, 0.02);
}

TEST(Mat4, RowVectorConventionAndInverse) {
  // p M with translation in row 3: (1,2,3) translated by (10,20,30).
  Mat4 t = Mat4::translation(10, 20, 30);
  Vec3d p = t.transformPoint(Vec3d(1, 2, 3));
  EXPECT_EQ(p, Vec3d(11, 22, 33));
  // D3DX RotationZ(pi/2) maps +x to +y in the row-vector convention.
  Vec3d r = Mat4::rotationZ(std::acos(-1.0) / 2).transformVector(Vec3d(1, 0, 0));
  EXPECT_NEAR(r.x, 0.0, 1e-15);
  EXPECT_NEAR(r.y, 1.0, 1e-15);
  // Scale then translate: S * T applies S first.
  Vec3d q = (Mat4::scale(2, 3, 4) * t).transformPoint(Vec3d(1, 1, 1));
  EXPECT_EQ(q, Vec3d(12, 23, 34));
  bool ok = false;
  Mat4 m = Mat4::scale(2, 3, 4) * Mat4::rotationX(0.3) * Mat4::rotationY(-1.1) * t;
  Mat4 id = m * m.inverse(&ok);
  EXPECT_TRUE(ok);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(id.m[i][j], i == j ? 1.0 : 0.0, 1e-13);
  Mat4 singular = Mat4::scale(1, 0, 1);
  singular.inverse(&ok);
  EXPECT_FALSE(ok);
}

TEST(Buffer, FormatsAndLayouts) {
  Format f;
  ASSERT_TRUE(parseFormat("R32G32B32A32_FLOAT", &f));
  EXPECT_EQ(formatBytes(f), 16);
  ASSERT_TRUE(parseFormat("R16_FLOAT", &f));
  EXPECT_EQ(formatBytes(f), 2);
  EXPECT_FALSE(parseFormat("R32G32B32A32_FLOATX", &f));
  Layout l = Layout::packed({{"pos", Format::R32G32B32A32_FLOAT}, {"id", Format::R32_UINT}});
  EXPECT_EQ(l.stride, 20u);
  EXPECT_EQ(l.fields[1].offset, 16u);
  std::vector<Vec4f> v{{1, 2, 3, -1}, {4, 5, 6, 1}};
  Buffer b = makeFloat4Buffer("g_X", "test", v);
  EXPECT_EQ(b.count, 2u);
  EXPECT_EQ(b.bytes(), 32u);
  EXPECT_EQ(b.as<float>()[7], 1.0f);
}
