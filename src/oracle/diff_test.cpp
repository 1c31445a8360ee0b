// The diff: rounding passes, real errors fail naming the strand and vertex, bad input is
// "unusable" with a message, never a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "io/npy.h"
#include "oracle/diff.h"
#include "test_util.h"

using namespace hairref;

namespace {
Buffer positions(int strands, int verts) {
  std::vector<Vec4f> v;
  for (int s = 0; s < strands; ++s)
    for (int i = 0; i < verts; ++i) v.push_back(Vec4f(float(s) * 0.1f, 3.0f - 0.4f * i, 1.5f, i < 2 ? -1.0f : 0.0f));
  Buffer b = makeFloat4Buffer("g_HairVertexPositions", "sim", v);
  return b;
}
Buffer offsets(int strands, int verts) {
  std::vector<uint32_t> o;
  for (int s = 0; s <= strands; ++s) o.push_back(uint32_t(s * verts));
  return makeUintBuffer("g_StrandOffsets", "sim", o);
}
float nudge(float x, int ulps) {
  for (int k = 0; k < ulps; ++k) x = std::nextafter(x, std::numeric_limits<float>::infinity());
  return x;
}
}  // namespace

TEST(Diff, UlpDistanceCountsRepresentableFloats) {
  EXPECT_EQ(ulpDistance(1.0f, 1.0f), 0.0);
  EXPECT_EQ(ulpDistance(1.0f, nudge(1.0f, 3)), 3.0);
  EXPECT_EQ(ulpDistance(0.0f, -0.0f), 0.0);
  EXPECT_EQ(ulpDistance(-std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::denorm_min()), 2.0);
}

// The units of a tolerance, hand-evaluated: the same difference is judged against the
// component's own ulp, the element's vector length or the field's scale, in its format.
TEST(Diff, ToleranceUnitsCountTheFormatsUlpOfTheRightMagnitude) {
  // A vertex at (1000, 0.001, 0): y moves by 1e-4. ulp(0.001 f32) = 2^-33, so ~859,000
  // component ulps; ulp(|p| = 1000) = 2^(9-23) = 6.1e-5, so 1.64 vector ulps.
  Buffer a = makeFloat4Buffer("p", "sim", std::vector<Vec4f>{Vec4f(1000.0f, 0.001f, 0.0f, 0.0f)});
  Buffer b = makeFloat4Buffer("p", "sim", std::vector<Vec4f>{Vec4f(1000.0f, 0.0011f, 0.0f, 0.0f)});
  Tolerance t{16, 0, 4096, 0, "test"};
  BufferDiff comp = diffBuffers(a, b, t);
  EXPECT_EQ(comp.verdict, Verdict::kFail);
  EXPECT_NEAR(comp.fields[0].maxUlp, (0.0011f - 0.001f) / std::ldexp(1.0, -33), 1.0);
  t.unit = TolUnit::kVector;
  BufferDiff vec = diffBuffers(a, b, t);
  EXPECT_EQ(vec.verdict, Verdict::kPass);
  EXPECT_NEAR(vec.fields[0].maxUlp, double(0.0011f - 0.001f) / std::ldexp(1.0, -14), 1e-9);
  // Each difference lands in its power-of-two bucket: 1.64 in (1, 2].
  EXPECT_EQ(vec.fields[0].errLog2[size_t(errBucket(1.64))], 1u);
  EXPECT_EQ(errBucketUpper(errBucket(1.64)), 2.0);
  EXPECT_EQ(errBucketUpper(errBucket(1.0)), 1.0);
  EXPECT_EQ(errBucket(0.0), 0);
  // A scalar field whose largest value is 8: ulp 2^(3-23); a value 0.01 off by 10 of them.
  const double u8 = std::ldexp(1.0, -20);
  Buffer s = makeFloatBuffer("s", "sim", std::vector<float>{8.0f, 0.01f, -3.0f});
  Buffer s2 = makeFloatBuffer("s", "sim", std::vector<float>{8.0f, float(0.01 + 10 * u8), -3.0f});
  t.unit = TolUnit::kScale;
  EXPECT_NEAR(diffBuffers(s, s2, t).fields[0].maxUlp, 10.0, 0.01);
  // R16 half floats: the ulp of 8 is 2^(3-10); one half step there is 1 unit.
  const uint16_t h8 = 0x4800, h8up = 0x4801, hsmall = 0x2000;  // 8, 8 + 2^-7, 2^-7
  const Layout lh = Layout::single("v", Format::R16_FLOAT);
  Buffer ha = makeRawBuffer("h", "wind", lh, std::vector<uint16_t>{h8, hsmall});
  Buffer hb = makeRawBuffer("h", "wind", lh, std::vector<uint16_t>{h8up, hsmall});
  EXPECT_DOUBLE_EQ(diffBuffers(ha, hb, t).fields[0].maxUlp, 1.0);
  // UNORM8: one step of 1/255 is one unit at any magnitude.
  const Layout lu = Layout::single("v", Format::R8_UNORM);
  Buffer ua = makeRawBuffer("u", "render", lu, std::vector<uint8_t>{200, 3});
  Buffer ub = makeRawBuffer("u", "render", lu, std::vector<uint8_t>{200, 5});
  EXPECT_NEAR(diffBuffers(ua, ub, t).fields[0].maxUlp, 2.0, 1e-9);
  // A tolerances file names the unit; another word is an error naming it.
  const std::string dir = hairref::test::tempDir("tol_unit");
  hairref::test::writeFile(dir + "/t.json", R"({"p": {"unit": "vector", "reason": "positions"}})");
  EXPECT_EQ(loadTolerances(dir + "/t.json").at("p").unit, TolUnit::kVector);
  hairref::test::writeFile(dir + "/bad.json", R"({"p": {"unit": "meters", "reason": "x"}})");
  try {
    loadTolerances(dir + "/bad.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unit 'meters'"), std::string::npos) << e.what();
  }
}

TEST(Diff, RoundingPassesAndOneVertexOnePercentOffFailsNamingIt) {
  Buffer ref = positions(10, 8), off = offsets(10, 8);
  Buffer cand = ref;
  for (uint64_t i = 0; i < cand.count; ++i) cand.as<Vec4f>()[i].x = nudge(cand.as<Vec4f>()[i].x, 3);  // a few ulps
  auto tol = defaultTolerances();
  BufferDiff d = diffBuffers(ref, cand, toleranceFor(tol, ref.name), &off);
  EXPECT_EQ(d.verdict, Verdict::kPass);
  EXPECT_EQ(d.fields[0].maxUlp, 3.0);
  // Strand 6, vertex 5, x off by 1%.
  Vec4f& v = cand.as<Vec4f>()[6 * 8 + 5];
  v.y *= 1.01f;
  d = diffBuffers(ref, cand, toleranceFor(tol, ref.name), &off);
  EXPECT_EQ(d.verdict, Verdict::kFail);
  ASSERT_FALSE(d.fields[0].worst.empty());
  EXPECT_EQ(d.fields[0].worst[0].strand, 6);
  EXPECT_EQ(d.fields[0].worst[0].vertex, 5);
  EXPECT_EQ(d.fields[0].worst[0].component, 1);
  EXPECT_NE(d.message.find("strand 6, vertex 5"), std::string::npos) << d.message;
}

TEST(Diff, NanWrongSizeAndWrongLayoutAreReported) {
  Buffer ref = positions(4, 5);
  Buffer cand = ref;
  cand.as<Vec4f>()[7].z = std::numeric_limits<float>::quiet_NaN();
  auto tol = defaultTolerances();
  BufferDiff d = diffBuffers(ref, cand, tol.at("*"));
  EXPECT_EQ(d.verdict, Verdict::kFail);
  EXPECT_EQ(d.fields[0].nanCand, 1u);
  // NaN in the reference alone (an ill-conditioned rule of the reference, such as the
  // SDK's asin of a sine rounded past 1): not judged, a warning; a real error elsewhere in
  // the same buffer still fails.
  const Buffer big = positions(40, 50);  // 8,000 components
  Buffer nanRef = big;
  nanRef.as<Vec4f>()[7].z = std::numeric_limits<float>::quiet_NaN();
  d = diffBuffers(nanRef, big, tol.at("*"));
  EXPECT_EQ(d.verdict, Verdict::kWarn);
  EXPECT_EQ(d.fields[0].nanRefOnly, 1u);
  Buffer off = big;
  off.as<Vec4f>()[3].y *= 1.01f;
  EXPECT_EQ(diffBuffers(nanRef, off, tol.at("*")).verdict, Verdict::kFail);
  // A reference NaN at more than 0.1% of the components (here 10 of 8,000) is broken:
  // unusable, not a warning a CI would pass.
  for (int i = 0; i < 10; ++i) nanRef.as<Vec4f>()[100 + i].x = std::numeric_limits<float>::quiet_NaN();
  d = diffBuffers(nanRef, big, tol.at("*"));
  EXPECT_EQ(d.verdict, Verdict::kUnusable);
  EXPECT_NE(d.message.find("a broken reference"), std::string::npos) << d.message;
  Buffer shorter = makeFloat4Buffer("g_HairVertexPositions", "sim", std::vector<Vec4f>(3));
  d = diffBuffers(ref, shorter, tol.at("*"));
  EXPECT_EQ(d.verdict, Verdict::kUnusable);
  EXPECT_NE(d.message.find("3 elements"), std::string::npos);
  Buffer three = makeRawBuffer("x", "sim", Layout::single("value", Format::R32G32B32_FLOAT), std::vector<Vec3f>(20));
  d = diffBuffers(ref, three, tol.at("*"));
  EXPECT_EQ(d.verdict, Verdict::kUnusable);
  EXPECT_NE(d.message.find("components"), std::string::npos);
}

TEST(Diff, RawBinaryWithALayoutAndTruncation) {
  std::string dir = hairref::test::tempDir("diff_raw");
  Buffer ref = positions(3, 4);
  hairref::test::writeFile(dir + "/c.bin", std::string(reinterpret_cast<const char*>(ref.data.data()), ref.data.size()));
  hairref::test::writeFile(dir + "/c.json", R"({"name": "g_HairVertexPositions", "count": 12, "stride": 16,
      "fields": [{"name": "position", "format": "R32G32B32A32_FLOAT", "offset": 0}]})");
  Buffer c = readRawBuffer(dir + "/c.bin", dir + "/c.json");
  EXPECT_EQ(c.count, 12u);
  EXPECT_EQ(diffBuffers(ref, c, defaultTolerances().at("*")).verdict, Verdict::kPass);
  hairref::test::writeFile(dir + "/t.bin", std::string(reinterpret_cast<const char*>(ref.data.data()), ref.data.size() - 5));
  try {
    readRawBuffer(dir + "/t.bin", dir + "/c.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("t.bin:byte 187"), std::string::npos) << e.what();
  }
  // R16_FLOAT candidates are read as half floats.
  std::vector<uint16_t> halves{0x3C00, 0xC000};  // 1.0, -2.0
  hairref::test::writeFile(dir + "/h.bin", std::string(reinterpret_cast<const char*>(halves.data()), 4));
  hairref::test::writeFile(dir + "/h.json", R"({"count": 2, "fields": [{"name": "v", "format": "R16_FLOAT"}]})");
  Buffer h = readRawBuffer(dir + "/h.bin", dir + "/h.json");
  Buffer hr = makeFloatBuffer("h", "t", std::vector<float>{1.0f, -2.0f});
  EXPECT_EQ(diffBuffers(hr, h, defaultTolerances().at("*")).fields[0].maxAbs, 0.0);
}

// A GPU's raw dump of an SDK buffer with a padded stride: the layout gives only the
// stride; count, fields and the strand index come from the reference's frame folder, so
// a vertex off is named by strand and vertex.
TEST(Diff, RawDumpWithOnlyAPaddedStrideTakesTheReferencesLayoutAndStrands) {
  const std::string dir = hairref::test::tempDir("diff_raw_padded");
  std::string out;
  ASSERT_EQ(hairref::test::runCli("run " + hairref::test::sourceDir() + "/data/scenes/procedural-sdk11.toml --frames 1 --sim-only "
                                  "--quiet --out " + dir + "/run", &out), 0) << out;
  const std::string frame = dir + "/run/procedural-sdk11/frame_0000";
  const Buffer ref = readNpy(frame + "/particlePositions.npy");
  const Buffer off = readNpy(frame + "/g_StrandOffsets.npy");
  auto padded = [&](uint64_t bad) {  // each float4 followed by 16 bytes of padding
    std::string bytes;
    for (uint64_t i = 0; i < ref.count; ++i) {
      Vec4f p = ref.as<Vec4f>()[i];
      if (i == bad) p.y += 0.5f;
      bytes.append(reinterpret_cast<const char*>(&p), 16);
      bytes.append(16, '\xAB');
    }
    return bytes;
  };
  hairref::test::writeFile(dir + "/stride.json", R"({"stride": 32})");
  hairref::test::writeFile(dir + "/good.bin", padded(~0ull));
  EXPECT_EQ(hairref::test::runCli("diff " + frame + "/particlePositions.npy " + dir + "/good.bin --layout " + dir + "/stride.json", &out), 0)
      << out;
  EXPECT_NE(out.find("verdict: pass"), std::string::npos) << out;
  const uint32_t strand = 7, vertex = 3;
  const uint64_t bad = off.as<uint32_t>()[strand] + vertex;
  hairref::test::writeFile(dir + "/bad.bin", padded(bad));
  EXPECT_EQ(hairref::test::runCli("diff " + frame + "/particlePositions.npy " + dir + "/bad.bin --layout " + dir + "/stride.json", &out), 1)
      << out;
  EXPECT_NE(out.find("(strand 7, vertex 3)"), std::string::npos) << out;
  // 'reference': the reference's layout as it stands (packed float4 here).
  hairref::test::writeFile(dir + "/packed.bin", std::string(reinterpret_cast<const char*>(ref.data.data()), ref.data.size()));
  EXPECT_EQ(hairref::test::runCli("diff " + frame + "/particlePositions.npy " + dir + "/packed.bin --layout reference", &out), 0) << out;
  // The padded file read as packed has twice the bytes: unusable, the sizes named.
  EXPECT_EQ(hairref::test::runCli("diff " + frame + "/particlePositions.npy " + dir + "/good.bin --layout reference", &out), 2) << out;
  EXPECT_NE(out.find("bytes; the file has"), std::string::npos) << out;
}

TEST(Diff, CliFolderDiffExitCodes) {
  std::string dir = hairref::test::tempDir("diff_cli");
  std::string scene = hairref::test::sourceDir() + "/data/scenes/default.toml";
  std::string out;
  std::string common = " --set render.width=64 --set render.height=48 --set interpolate.strands_per_guide=4 --quiet";
  ASSERT_EQ(hairref::test::runCli("run " + scene + " --out " + dir + "/a --threads 1" + common, &out), 0) << out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + " --out " + dir + "/b --threads 2" + common, &out), 0) << out;
  std::string a = dir + "/a/default/frame_0000", b = dir + "/b/default/frame_0000";
  EXPECT_EQ(hairref::test::runCli("diff " + a + " " + b + " --json " + dir + "/r.json", &out), 0) << out;
  EXPECT_NE(out.find("verdict: pass"), std::string::npos) << out;
  // Corrupt one vertex of the candidate: fail, naming the strand and vertex.
  Buffer p = readNpy(b + "/g_HairVertexPositions.npy");
  p.name = "g_HairVertexPositions";
  p.as<float>()[4 * 100 + 1] *= 1.01f;
  writeNpy(b + "/g_HairVertexPositions.npy", p);
  EXPECT_EQ(hairref::test::runCli("diff " + a + " " + b, &out), 1) << out;
  EXPECT_NE(out.find("strand"), std::string::npos) << out;
  // Truncate another buffer: unusable, exit 2.
  std::string t = hairref::test::readFile(b + "/g_HairRestLengths.npy");
  hairref::test::writeFile(b + "/g_HairRestLengths.npy", t.substr(0, t.size() - 8));
  EXPECT_EQ(hairref::test::runCli("diff " + a + " " + b, &out), 2) << out;
  EXPECT_NE(out.find("unusable"), std::string::npos) << out;
}

TEST(Diff, ImagesFromPngAndExrCompareAsLinearRgb) {
  std::string dir = hairref::test::tempDir("diff_img");
  std::string out;
  ASSERT_EQ(hairref::test::runCli("run " + hairref::test::sourceDir() + "/data/scenes/default.toml --out " + dir +
                                      " --quiet --frames 1 --set render.width=48 --set render.height=36 --set interpolate.strands_per_guide=2",
                                  &out), 0) << out;
  std::string f = dir + "/default/frame_0000";
  // The EXR against the float image: identical; against its own 8-bit PNG: quantization only.
  RunDiff same = diffPaths(f + "/image.exr", f + "/image.npy", defaultTolerances());
  EXPECT_EQ(same.verdict, Verdict::kPass);
  RunDiff png = diffPaths(f + "/image.exr", f + "/image.png", defaultTolerances());
  ASSERT_EQ(png.buffers.size(), 1u);
  EXPECT_NE(png.verdict, Verdict::kUnusable);
  EXPECT_LT(png.buffers[0].fields[0].maxAbs, 0.01);  // half an 8-bit sRGB step at most, in linear
  RunDiff bad = diffPaths(f + "/image.exr", dir + "/missing.png", defaultTolerances());
  EXPECT_EQ(bad.verdict, Verdict::kUnusable);
}
