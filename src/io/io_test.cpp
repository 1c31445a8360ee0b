// Loader tests: good files, and malformed ones (truncated, wrong counts, NaN, huge
// counts), each of which must fail with an error naming the file and the place.
#include <gtest/gtest.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "io/exr.h"
#include "io/formats.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "io/sdk11.h"
#include "test_util.h"

using namespace hairref;
using hairref::test::tempDir;
using hairref::test::writeFile;

namespace {

// Expects fn to throw hairref::Error whose message contains every fragment.
template <class F>
void expectError(F&& fn, std::initializer_list<const char*> fragments) {
  try {
    fn();
    ADD_FAILURE() << "expected an error containing '" << *fragments.begin() << "'";
  } catch (const Error& e) {
    std::string msg = e.what();
    for (const char* f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "message: " << msg << "\nmissing: " << f;
  }
}

template <class T> void put(std::string& s, size_t off, T v) {
  if (s.size() < off + sizeof(T)) s.resize(off + sizeof(T), '\0');
  std::memcpy(&s[off], &v, sizeof(T));
}

const char* kTwoGuides =
    "3 // \r\n"
    "t 0.5 0.25\r\n"
    "0 1 2\r\n"
    "0 0 2\r\n"
    "0 -1 2\r\n"
    "\r\n"
    "2 //\n"
    "t 0.1 0.2\n"
    "1 1 1\n"
    "1 0 1\n";

}  // namespace

TEST(Sdk11Hair, ReadsGuidesWithZFlipAndPinFlags) {
  std::string d = tempDir("sdk11_good");
  writeFile(d + "/h.txt", kTwoGuides);
  HairAsset a;
  loadSdk11Hair(d + "/h.txt", {}, &a);
  ASSERT_EQ(a.strandCount(), 2u);
  EXPECT_EQ(a.vertexCount(), 5u);
  EXPECT_EQ(a.positions[0].z, -2.0f);  // z negated
  EXPECT_EQ(a.positions[0].w, kPinned);
  EXPECT_EQ(a.positions[1].w, kPinned);
  EXPECT_EQ(a.positions[2].w, kTip);
  EXPECT_FLOAT_EQ(a.rootUv[0].x, 0.5f);
  EXPECT_FLOAT_EQ(a.rootUv[1].y, 0.2f);
  Sdk11HairOptions keep;
  keep.flipZ = false;
  HairAsset b;
  loadSdk11Hair(d + "/h.txt", keep, &b);
  EXPECT_EQ(b.positions[0].z, 2.0f);
}

TEST(Sdk11Hair, ShortHairKeepsFirstVertices) {
  std::string d = tempDir("sdk11_short");
  writeFile(d + "/h.txt", kTwoGuides);
  Sdk11HairOptions o;
  o.shortHair = true;
  o.shortVertices = 2;
  HairAsset a;
  loadSdk11Hair(d + "/h.txt", o, &a);
  EXPECT_EQ(a.vertexCount(), 4u);
}

TEST(Sdk11Hair, MalformedFilesNameFileAndLine) {
  std::string d = tempDir("sdk11_bad");
  writeFile(d + "/trunc.txt", "3 //\nt 0 0\n1 2 3\n4 5 6\n");
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/trunc.txt", {}, &a); }, {"trunc.txt", "line 4", "2 of 3"});
  writeFile(d + "/nan.txt", "2 //\nt 0 0\n1 nan 3\n4 5 6\n");
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/nan.txt", {}, &a); }, {"nan.txt:line 3", "not finite"});
  writeFile(d + "/huge.txt", "999999999 //\nt 0 0\n1 2 3\n");
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/huge.txt", {}, &a); }, {"huge.txt:line 1", "999999999"});
  writeFile(d + "/garbage.txt", "2 //\nt 0 0\n1 2 x3\n4 5 6\n");
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/garbage.txt", {}, &a); }, {"line 3", "x3"});
  writeFile(d + "/nouv.txt", "2 //\n1 2 3\n4 5 6\n");
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/nouv.txt", {}, &a); }, {"line 2", "t u v"});
  expectError([&] { HairAsset a; loadSdk11Hair(d + "/missing.txt", {}, &a); }, {"missing.txt", "cannot open"});
}

// A wrong file (another format, one endless line) gets a short error that says what was
// expected and what the file looks like, quoting at most about 60 characters.
TEST(Sdk11Hair, AWrongFileSaysWhatItLooksLikeInAShortLine) {
  std::string d = tempDir("sdk11_wrong");
  auto message = [&](const std::string& bytes) {
    writeFile(d + "/h.txt", bytes);
    try {
      HairAsset a;
      loadSdk11Hair(d + "/h.txt", {}, &a);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string longLine = message(std::string(6000, 'x') + "\n");
  EXPECT_LT(longLine.size(), 400u) << longLine;
  EXPECT_NE(longLine.find("... (6000 bytes)"), std::string::npos) << longLine;
  EXPECT_NE(longLine.find("this reads the SDK 11 hair text"), std::string::npos) << longLine;
  std::string tfx(320, '\0');
  const float version = 4.0f;
  std::memcpy(tfx.data(), &version, 4);
  const std::string binary = message(tfx);
  EXPECT_LT(binary.size(), 400u) << binary;
  EXPECT_NE(binary.find("looks like a TressFX .tfx file"), std::string::npos) << binary;
  EXPECT_NE(binary.find("\\x00"), std::string::npos) << "bytes that are not text are escaped: " << binary;
  EXPECT_NE(message("\x89PNG\r\n\x1a\n" + std::string(40, '\0')).find("looks like a PNG image"), std::string::npos);
  EXPECT_NE(message("v 1 2 3\nv 4 5 6\nf 1 2 3\n").find("looks like text starting 'v 1 2 3'"), std::string::npos);
  // Deeper in the file the hint is left out: the file is the right kind, the line is wrong.
  EXPECT_EQ(message("2 //\nt 0 0\n1 2 x3\n4 5 6\n").find("looks like"), std::string::npos);
}

TEST(Sdk11Collisions, BuildsScaleRotateTranslateTimesInverseInitialTransform) {
  std::string d = tempDir("coll");
  writeFile(d + "/c.txt",
            "# comment\n"
            "// 's' this is the 'head'\n// 'barycentricObstacle'\n// 'basePoseToMeshBind'\n"
            "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n2 3 4\n0 0 0\n1 2 3\n\n"
            "// 'c' 'X' this is the 'arm'\n// 'basePoseToMeshBind'\n"
            "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n1 1 1\n0 0 1.5707963267948966\n0 0 0\n"
            "// 'scalpToMesh'\n1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
            "// 'InitialTotalTransform'\n1 0 0 0 0 1 0 0 0 0 -1 0 0 0 0 1 // \n");
  HairAsset a;
  loadSdk11Collisions(d + "/c.txt", &a);
  ASSERT_EQ(a.obstacles.size(), 2u);
  const Obstacle& h = a.obstacles[0];
  EXPECT_EQ(h.name, "head");
  EXPECT_TRUE(h.isHead());
  EXPECT_TRUE(h.interpolationObstacle());
  // Unit-sphere point (0,0,1): scaled to (0,0,4), translated to (1,2,7), z-flipped by the
  // inverse InitialTotalTransform to (1,2,-7).
  Vec3d p = h.toHair.transformPoint(Vec3d(0, 0, 1));
  EXPECT_NEAR(p.x, 1, 1e-12);
  EXPECT_NEAR(p.y, 2, 1e-12);
  EXPECT_NEAR(p.z, -7, 1e-12);
  EXPECT_EQ(a.obstacles[1].kind, Obstacle::Kind::kCylinder);
  EXPECT_FALSE(a.obstacles[1].interpolationObstacle());
  EXPECT_TRUE(a.obstacles[1].labels.count("X"));
  Vec3d q = a.obstacles[1].toHair.transformPoint(Vec3d(1, 0, 0));  // RotZ(pi/2): +x -> +y
  EXPECT_NEAR(q.y, 1, 1e-12);
}

TEST(Sdk11Collisions, MalformedBlocks) {
  std::string d = tempDir("coll_bad");
  writeFile(d + "/c.txt", "// 's' this is the 'head'\n// 'basePoseToMeshBind'\n1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n2 3\n");
  expectError([&] { HairAsset a; loadSdk11Collisions(d + "/c.txt", &a); }, {"c.txt:line 4", "expected 3 numbers for scale"});
  writeFile(d + "/z.txt", "// 's' this is the 'head'\n// 'basePoseToMeshBind'\n1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n0 1 1\n0 0 0\n0 0 0\n");
  expectError([&] { HairAsset a; loadSdk11Collisions(d + "/z.txt", &a); }, {"z.txt:line 4", "zero"});
}

TEST(RecordedTransforms, ReadsRowsAndRejectsShortLines) {
  std::string d = tempDir("xf");
  writeFile(d + "/t.txt", "\n1 0 0 0 0 1 0 0 0 0 1 0 0.5 0 0 1\n1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
  HeadAnimation a = loadRecordedTransforms(d + "/t.txt");
  ASSERT_EQ(a.frames.size(), 2u);
  EXPECT_EQ(a.frames[0].m[3][0], 0.5);
  EXPECT_EQ(&a.at(2), &a.frames[0]);  // loops
  writeFile(d + "/bad.txt", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\n");
  expectError([&] { loadRecordedTransforms(d + "/bad.txt"); }, {"bad.txt:line 1", "expected 16 numbers"});
}

namespace {
std::string makeDds(uint32_t w, uint32_t h, uint32_t flags = 0x40, uint32_t bits = 32) {
  std::string s(128, '\0');
  std::memcpy(&s[0], "DDS ", 4);
  put<uint32_t>(s, 4, 124);
  put<uint32_t>(s, 12, h);
  put<uint32_t>(s, 16, w);
  put<uint32_t>(s, 76, 32);
  put<uint32_t>(s, 80, flags);
  put<uint32_t>(s, 88, bits);
  put<uint32_t>(s, 92, 0x00ff0000);
  put<uint32_t>(s, 96, 0x0000ff00);
  put<uint32_t>(s, 100, 0x000000ff);
  for (uint32_t i = 0; i < w * h; ++i) {
    uint8_t px[4] = {uint8_t(i), 10, 200, 0};  // B G R X in memory
    s.append(reinterpret_cast<char*>(px), 4);
  }
  return s;
}
}  // namespace

TEST(Dds, ReadsBgrxAsRgbaAndRejectsBadHeaders) {
  std::string d = tempDir("dds");
  writeFile(d + "/ok.dds", makeDds(4, 2));
  Image8 im = loadDds(d + "/ok.dds");
  EXPECT_EQ(im.width, 4);
  EXPECT_EQ(im.height, 2);
  EXPECT_EQ(im.texels[0], 200);  // R
  EXPECT_EQ(im.texels[1], 10);   // G
  EXPECT_EQ(im.texels[2 + 4 * 3], 3);  // B of texel 3
  EXPECT_EQ(im.texels[3], 255);  // no alpha mask -> opaque
  std::string t = makeDds(4, 2);
  t.resize(t.size() - 5);
  writeFile(d + "/trunc.dds", t);
  expectError([&] { loadDds(d + "/trunc.dds"); }, {"trunc.dds", "truncated"});
  std::string huge = makeDds(1, 1);
  put<uint32_t>(huge, 16, 1u << 30);
  writeFile(d + "/huge.dds", huge);
  expectError([&] { loadDds(d + "/huge.dds"); }, {"huge.dds:byte 12", "outside"});
  writeFile(d + "/dxt.dds", makeDds(1, 1, 0x4, 0));
  expectError([&] { loadDds(d + "/dxt.dds"); }, {"compressed"});
  writeFile(d + "/not.dds", "hello, this is not a dds file at all.........");
  expectError([&] { loadDds(d + "/not.dds"); }, {"not.dds", "shorter"});
}

TEST(Raw8, SizeMustMatch) {
  std::string d = tempDir("raw");
  writeFile(d + "/m.raw", std::string(16, '\x80'));
  Image8 m = loadRaw8(d + "/m.raw", 4, 4);
  EXPECT_NEAR(m.sample(0.5f, 0.5f, 0), 128.0f / 255.0f, 1e-6);
  expectError([&] { loadRaw8(d + "/m.raw", 8, 8); }, {"m.raw", "64 bytes", "16"});
}

namespace {
// A minimal valid SDKMESH with one mesh: 3 vertices (stride 32: pos, normal, uv), 3 16-bit indices.
std::string makeSdkMesh() {
  std::string s;
  s.resize(104 + 288 + 32 + 224 + 3 * 32 + 6, '\0');
  const uint64_t vbOff = 104, ibOff = vbOff + 288, meshOff = ibOff + 32, vdata = meshOff + 224, idata = vdata + 3 * 32;
  put<uint32_t>(s, 0, 101);
  put<uint32_t>(s, 32, 1);
  put<uint32_t>(s, 36, 1);
  put<uint32_t>(s, 40, 1);
  put<uint64_t>(s, 56, vbOff);
  put<uint64_t>(s, 64, ibOff);
  put<uint64_t>(s, 72, meshOff);
  put<uint64_t>(s, vbOff, 3);
  put<uint64_t>(s, vbOff + 8, 96);
  put<uint64_t>(s, vbOff + 16, 32);
  // decl: position float3 @0, normal float3 @12, end
  put<uint16_t>(s, vbOff + 24, 0); put<uint16_t>(s, vbOff + 26, 0); put<uint8_t>(s, vbOff + 28, 2); put<uint8_t>(s, vbOff + 30, 0);
  put<uint16_t>(s, vbOff + 32, 0); put<uint16_t>(s, vbOff + 34, 12); put<uint8_t>(s, vbOff + 36, 2); put<uint8_t>(s, vbOff + 38, 3);
  put<uint16_t>(s, vbOff + 40, 0xFF); put<uint8_t>(s, vbOff + 44, 17);
  put<uint64_t>(s, vbOff + 280, vdata);
  put<uint64_t>(s, ibOff, 3);
  put<uint64_t>(s, ibOff + 8, 6);
  put<uint32_t>(s, ibOff + 16, 0);
  put<uint64_t>(s, ibOff + 24, idata);
  std::memcpy(&s[meshOff], "tri", 3);
  put<uint8_t>(s, meshOff + 100, 1);
  put<uint32_t>(s, meshOff + 104, 0);
  put<uint32_t>(s, meshOff + 168, 0);
  float v[3][8] = {{0, 0, 0, 0, 0, 1, 0, 0}, {1, 0, 0, 0, 0, 1, 1, 0}, {0, 1, 0, 0, 0, 1, 0, 1}};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 8; ++k) put<float>(s, vdata + 32 * i + 4 * k, v[i][k]);
  put<uint16_t>(s, idata, 0); put<uint16_t>(s, idata + 2, 1); put<uint16_t>(s, idata + 4, 2);
  return s;
}
}  // namespace

TEST(SdkMesh, ReadsPositionsNormalsIndicesAndChecksBounds) {
  std::string d = tempDir("sdkmesh");
  writeFile(d + "/m.sdkmesh", makeSdkMesh());
  auto meshes = loadSdkMesh(d + "/m.sdkmesh");
  ASSERT_EQ(meshes.size(), 1u);
  EXPECT_EQ(meshes[0].name, "tri");
  ASSERT_EQ(meshes[0].positions.size(), 3u);
  EXPECT_EQ(meshes[0].positions[1].x, 1.0f);
  EXPECT_EQ(meshes[0].normals[2].z, 1.0f);
  ASSERT_EQ(meshes[0].triangles.size(), 1u);
  EXPECT_EQ(meshes[0].triangles[0][2], 2u);
  std::string t = makeSdkMesh();
  t.resize(t.size() - 4);
  writeFile(d + "/trunc.sdkmesh", t);
  expectError([&] { loadSdkMesh(d + "/trunc.sdkmesh"); }, {"trunc.sdkmesh:byte", "indices"});
  std::string huge = makeSdkMesh();
  put<uint64_t>(huge, 104, uint64_t(1) << 40);  // vertex count
  writeFile(d + "/huge.sdkmesh", huge);
  expectError([&] { loadSdkMesh(d + "/huge.sdkmesh"); }, {"huge.sdkmesh:byte", "vertices"});
  // Found by fuzzing (scripts/fuzz.sh, sdkmesh): 2^59 vertices of stride 32 wrap to 0 bytes,
  // passed the size check and threw std::length_error from the allocation.
  std::string wraps = makeSdkMesh();
  put<uint64_t>(wraps, 104, uint64_t(1) << 59);
  writeFile(d + "/wraps.sdkmesh", wraps);
  expectError([&] { loadSdkMesh(d + "/wraps.sdkmesh"); }, {"wraps.sdkmesh:byte 104", "cannot be in a file"});
  // Found by the long fuzz run: a NORMAL element past the stride was read beyond the
  // vertex data (ASan heap-buffer-overflow); the offset is now checked like POSITION's.
  std::string normalPast = makeSdkMesh();
  put<uint16_t>(normalPast, 104 + 34, 28);  // the normal's offset: 28 + 12 > stride 32
  writeFile(d + "/normal.sdkmesh", normalPast);
  expectError([&] { loadSdkMesh(d + "/normal.sdkmesh"); }, {"normal.sdkmesh:byte 120", "NORMAL element at offset 28"});
  std::string badIdx = makeSdkMesh();
  put<uint16_t>(badIdx, badIdx.size() - 2, 7);
  writeFile(d + "/idx.sdkmesh", badIdx);
  expectError([&] { loadSdkMesh(d + "/idx.sdkmesh"); }, {"index 7 is outside"});
  std::string nan = makeSdkMesh();
  put<float>(nan, 104 + 288 + 32 + 224 + 4, std::numeric_limits<float>::quiet_NaN());
  writeFile(d + "/nan.sdkmesh", nan);
  expectError([&] { loadSdkMesh(d + "/nan.sdkmesh"); }, {"NaN"});
}

TEST(CyHair, WriteReadRoundTripAndMalformed) {
  std::string d = tempDir("cyhair");
  HairAsset a;
  a.addStrand({{0, 0, 0, 0}, {0, 1, 0, 0}, {0, 2, 0.5f, 0}});
  a.addStrand({{1, 0, 0, 0}, {1, -1, 0, 0}});
  std::vector<float> thick{0.1f, 0.2f, 0.3f, 0.4f, 0.5f};
  writeCyHair(d + "/h.hair", a, &thick, "test");
  HairAsset b;
  CyHairExtras ex;
  loadCyHair(d + "/h.hair", &b, &ex);
  ASSERT_EQ(b.strandCount(), 2u);
  ASSERT_EQ(b.vertexCount(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(b.positions[i].xyz(), a.positions[i].xyz());
  EXPECT_EQ(ex.thickness, thick);
  EXPECT_EQ(ex.info, "test");
  std::string f = hairref::test::readFile(d + "/h.hair");
  writeFile(d + "/trunc.hair", f.substr(0, f.size() - 8));  // cuts into the thickness array
  expectError([&] { HairAsset c; loadCyHair(d + "/trunc.hair", &c); }, {"trunc.hair:byte", "thickness"});
  std::string wrong = f;
  put<uint32_t>(wrong, 8, 6);  // point count disagrees with the segments
  writeFile(d + "/count.hair", wrong);
  expectError([&] { HairAsset c; loadCyHair(d + "/count.hair", &c); }, {"count.hair", "differs"});
  std::string huge = f;
  put<uint32_t>(huge, 4, 0xFFFFFFFFu);
  writeFile(d + "/huge.hair", huge);
  expectError([&] { HairAsset c; loadCyHair(d + "/huge.hair", &c); }, {"huge.hair:byte 4", "outside"});
  // Found by fuzzing (scripts/fuzz.sh, cyhair): no hairs and no points with a thickness
  // array flagged passed a null pointer to memcpy (undefined behaviour).
  std::string empty = f.substr(0, 128);
  put<uint32_t>(empty, 4, 0);
  put<uint32_t>(empty, 8, 0);
  writeFile(d + "/empty.hair", empty);
  expectError([&] { HairAsset c; loadCyHair(d + "/empty.hair", &c); }, {"empty.hair:byte 4", "holds no hair"});
  std::string nan = f;
  put<float>(nan, 128 + 4 + 12 * 2 + 4, std::numeric_limits<float>::infinity());
  writeFile(d + "/nan.hair", nan);
  expectError([&] { HairAsset c; loadCyHair(d + "/nan.hair", &c); }, {"point 2", "NaN or Inf"});
  writeFile(d + "/sig.hair", std::string(200, 'x'));
  expectError([&] { HairAsset c; loadCyHair(d + "/sig.hair", &c); }, {"HAIR"});
}

namespace {
std::string makeTfx3(uint32_t strands, uint32_t vps, int bothEnds) {
  std::string s(296, '\0');
  put<float>(s, 0, 3.0f);
  put<uint32_t>(s, 4, strands);
  put<uint32_t>(s, 8, vps);
  put<int32_t>(s, 16, bothEnds);
  for (uint32_t i = 0; i < strands * vps; ++i) {
    float v[3] = {float(i / vps), -float(i % vps), 0.0f};
    s.append(reinterpret_cast<char*>(v), 12);
  }
  return s;
}
std::string makeTfx4(uint32_t strands, uint32_t vps) {
  std::string s(160, '\0');
  put<float>(s, 0, 4.0f);
  put<uint32_t>(s, 4, strands);
  put<uint32_t>(s, 8, vps);
  put<uint32_t>(s, 12, 160);
  for (uint32_t i = 0; i < strands * vps; ++i) {
    float v[4] = {float(i / vps), -float(i % vps), 0.0f, (i % vps) < 2 ? 0.0f : 1.0f};
    s.append(reinterpret_cast<char*>(v), 16);
  }
  return s;
}
}  // namespace

TEST(Tfx, Version3KeepsEveryStrandAndPinsLikeAmd) {
  std::string d = tempDir("tfx3");
  writeFile(d + "/a.tfx", makeTfx3(70, 4, 1));
  HairAsset a;
  loadTfx(d + "/a.tfx", &a);
  EXPECT_EQ(a.strandCount(), 70u);  // AMD would truncate to 64
  EXPECT_EQ(a.positions[0].w, kPinned);
  EXPECT_EQ(a.positions[1].w, kPinned);
  EXPECT_EQ(a.positions[2].w, kPinned);  // both ends pinned
  EXPECT_EQ(a.positions[3].w, kPinned);
  ASSERT_FALSE(a.notes.empty());
  EXPECT_NE(a.notes.back().find("truncates to 64"), std::string::npos);
}

TEST(Tfx, Version4MapsPinFlags) {
  std::string d = tempDir("tfx4");
  writeFile(d + "/a.tfx", makeTfx4(3, 4));
  HairAsset a;
  loadTfx(d + "/a.tfx", &a);
  EXPECT_EQ(a.strandCount(), 3u);
  EXPECT_EQ(a.positions[1].w, kPinned);
  EXPECT_EQ(a.positions[2].w, kInterior);
  EXPECT_EQ(a.positions[3].w, kTip);
  EXPECT_NE(a.notes.back().find("unpadded"), std::string::npos);
}

TEST(Tfx, Malformed) {
  std::string d = tempDir("tfx_bad");
  std::string t = makeTfx3(2, 4, 0);
  writeFile(d + "/trunc.tfx", t.substr(0, t.size() - 1));
  expectError([&] { HairAsset a; loadTfx(d + "/trunc.tfx", &a); }, {"trunc.tfx:byte 296", "float3 vertices"});
  std::string huge = makeTfx4(1, 4);
  put<uint32_t>(huge, 4, 4000000000u);
  writeFile(d + "/huge.tfx", huge);
  expectError([&] { HairAsset a; loadTfx(d + "/huge.tfx", &a); }, {"huge.tfx:byte 4"});
  std::string nan = makeTfx4(1, 4);
  put<float>(nan, 160 + 16 + 4, std::numeric_limits<float>::quiet_NaN());
  writeFile(d + "/nan.tfx", nan);
  expectError([&] { HairAsset a; loadTfx(d + "/nan.tfx", &a); }, {"vertex 1 of strand 0", "NaN"});
  std::string ver = makeTfx4(1, 4);
  put<float>(ver, 0, 5.0f);
  writeFile(d + "/ver.tfx", ver);
  expectError([&] { HairAsset a; loadTfx(d + "/ver.tfx", &a); }, {"version 5"});
  // Found by fuzzing (scripts/fuzz.sh, tfx): a version past int's range was converted to
  // int (undefined behaviour) before it was checked.
  put<float>(ver, 0, 3.0e9f);
  writeFile(d + "/hugever.tfx", ver);
  expectError([&] { HairAsset a; loadTfx(d + "/hugever.tfx", &a); }, {"hugever.tfx:byte 0", "is not a TressFX version"});
}

TEST(Obj, TrianglesPolygonsAndNegativeIndices) {
  std::string d = tempDir("obj");
  writeFile(d + "/m.obj", "# quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4 -3 -2\n");
  TriMesh m = loadObj(d + "/m.obj");
  EXPECT_EQ(m.positions.size(), 4u);
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(m.triangles[2], (std::array<uint32_t, 3>{0, 1, 2}));
  writeFile(d + "/bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  expectError([&] { loadObj(d + "/bad.obj"); }, {"bad.obj:line 3", "outside"});
  writeFile(d + "/nan.obj", "v 0 nan 0\n");
  expectError([&] { loadObj(d + "/nan.obj"); }, {"nan.obj:line 1", "not finite"});
}

TEST(Obj, WrittenMeshesReadBackBitForBit) {
  // Two meshes, one OBJ: the second's indices are offset by the first's vertex count, and
  // awkward floats (a subnormal, 1/3, a large value) survive the 9-digit text.
  std::string d = tempDir("objw");
  TriMesh a, b;
  a.name = "first";
  a.positions = {{0, 0, 0}, {1.0f / 3.0f, 1e-40f, -2}, {3.4e38f, 0.1f, 7}};
  a.triangles = {{0, 1, 2}};
  b.positions = {{1, 1, 1}, {2, 1, 1}, {1, 2, 1}, {2, 2, 1}};
  b.triangles = {{0, 1, 2}, {1, 3, 2}};
  writeObj(d + "/w.obj", {a, b});
  TriMesh m = loadObj(d + "/w.obj");
  ASSERT_EQ(m.positions.size(), 7u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(m.positions[i], a.positions[i]);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(m.positions[3 + i], b.positions[i]);
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(m.triangles[2], (std::array<uint32_t, 3>{4, 6, 5}));
  expectError([&] { writeObj(d + "/no/such/dir/w.obj", {a}); }, {"w.obj", "cannot open for writing"});
}

TEST(Triangulation, FileIsValidated) {
  std::string d = tempDir("tri");
  writeFile(d + "/t.txt", "# guides\n0 1 2\n2 1 3\n");
  auto t = loadTriangulation(d + "/t.txt", 4);
  ASSERT_EQ(t.size(), 2u);
  expectError([&] { loadTriangulation(d + "/t.txt", 3); }, {"t.txt:line 3", "outside"});
  writeFile(d + "/rep.txt", "0 0 1\n");
  expectError([&] { loadTriangulation(d + "/rep.txt", 4); }, {"repeats"});
}

TEST(Npy, WriteReadRoundTripAndHeaderAlignment) {
  std::string d = tempDir("npy");
  std::vector<Vec4f> v{{1, 2, 3, 4}, {5, 6, 7, 8}, {9, 10, 11, 12}};
  Buffer b = makeFloat4Buffer("g_P", "t", v);
  writeNpy(d + "/p.npy", b);
  std::string raw = hairref::test::readFile(d + "/p.npy");
  uint16_t hl;
  std::memcpy(&hl, &raw[8], 2);
  EXPECT_EQ((10 + hl) % 64, 0u);
  EXPECT_NE(raw.find("'shape': (3, 4)"), std::string::npos);
  Buffer r = readNpy(d + "/p.npy");
  EXPECT_EQ(r.count, 3u);
  EXPECT_EQ(r.layout.fields[0].format, Format::R32G32B32A32_FLOAT);
  EXPECT_EQ(r.data, b.data);
  Layout l = Layout::packed({{"pos", Format::R32G32B32A32_FLOAT}, {"id", Format::R32_UINT}});
  Buffer s{"g_S", "t", "", l, 2, "", std::vector<std::byte>(40)};
  EXPECT_NE(npyHeader(s).find("'names': ['pos', 'id']"), std::string::npos);
  writeFile(d + "/short.npy", raw.substr(0, raw.size() - 4));
  expectError([&] { readNpy(d + "/short.npy"); }, {"short.npy", "data bytes"});
  // Found by fuzzing (scripts/fuzz.sh, npy): a shape entry that is no number threw
  // std::invalid_argument out of the loader, and a missing tuple read past the header.
  auto withShape = [&](const std::string& shape) {
    std::string bad = raw;
    const size_t at = bad.find("(3, 4)");
    bad.replace(at, 6, shape + std::string(6 - shape.size(), ' '));
    writeFile(d + "/shape.npy", bad);
  };
  withShape("(3, x)");
  expectError([&] { readNpy(d + "/shape.npy"); }, {"shape.npy:header", "shape entry 'x'"});
  withShape("3, 4 ");
  expectError([&] { readNpy(d + "/shape.npy"); }, {"shape.npy:header", "not a '(n, ...)' tuple"});
  // Found by the long fuzz run: a (0, 4) shape, no data, handed memcpy a null pointer (UBSan).
  withShape("(0, 4)");
  std::string empty = hairref::test::readFile(d + "/shape.npy");
  writeFile(d + "/empty.npy", empty.substr(0, empty.size() - 48));
  Buffer e = readNpy(d + "/empty.npy");
  EXPECT_EQ(e.count, 0u);
  EXPECT_TRUE(e.data.empty());
}

TEST(Png, ATruncatedOrWrongFileIsAnError) {
  std::string d = tempDir("png");
  std::vector<float> rgb(8 * 6 * 3, 0.25f);
  writePngLinear(d + "/ok.png", 8, 6, rgb);
  int w = 0, h = 0;
  EXPECT_EQ(readPngLinear(d + "/ok.png", &w, &h).size(), rgb.size());
  EXPECT_EQ(w, 8);
  EXPECT_EQ(h, 6);
  std::string raw = hairref::test::readFile(d + "/ok.png");
  const size_t idat = raw.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  writeFile(d + "/cut.png", raw.substr(0, idat + 8));
  const std::string where = cat("cut.png:byte ", idat - 4);
  expectError([&] { readPngLinear(d + "/cut.png", &w, &h); }, {where.c_str(), "chunk 'IDAT'", "runs past the end"});
  // Found by the long fuzz run: an empty IDAT chunk made stb hand memcpy a null buffer
  // (UBSan). It carries nothing, so the image reads as without it.
  std::string withEmpty = raw;
  withEmpty.insert(idat - 4, std::string("\0\0\0\0IDAT\x35\xAF\x06\x1E", 12));
  writeFile(d + "/empty_idat.png", withEmpty);
  EXPECT_EQ(readPngLinear(d + "/empty_idat.png", &w, &h), readPngLinear(d + "/ok.png", &w, &h));
  writeFile(d + "/text.png", "P3 8 6 255\n");
  expectError([&] { readPngLinear(d + "/text.png", &w, &h); }, {"text.png:byte 0", "not a PNG", "text starting 'P3"});
}

TEST(Png, AHeaderMuchLargerThanItsDataIsRefusedBeforeDecoding) {
  // Found by the long fuzz run (a 10-second timeout): IHDR 4,390,918 x 65 over 0x66 bytes of
  // IDAT had stb allocate 856 MB. Refused before stb sees the file: past 2^26 pixels, and
  // below that wherever the IDAT bytes could not hold the scanlines (deflate inflates at
  // most ~1032:1: this file's ~60 bytes, at most 62 KB).
  std::string d = tempDir("png_big");
  std::vector<float> rgb(8 * 6 * 3, 0.25f);
  writePngLinear(d + "/ok.png", 8, 6, rgb);
  std::string raw = hairref::test::readFile(d + "/ok.png");
  auto put32 = [&](size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k) raw[at + size_t(k)] = char((v >> (24 - 8 * k)) & 0xFF);
  };
  put32(16, 4390918);
  put32(20, 65);
  writeFile(d + "/huge.png", raw);
  int w = 0, h = 0;
  expectError([&] { readPngLinear(d + "/huge.png", &w, &h); }, {"huge.png:IHDR", "4390918 x 65 is out of range"});
  put32(16, 8000);
  put32(20, 8000);
  writeFile(d + "/big.png", raw);
  expectError([&] { readPngLinear(d + "/big.png", &w, &h); }, {"big.png:IDAT", "cannot inflate to the 8000 x 8000 image"});
}

TEST(Exr, AHeaderClaimingMoreThanTheFileHoldsIsRefused) {
  // A 4 x 2 image written and read back, then its dataWindow attribute's maximum corner
  // moved to (8999, 8999): 81 million pixels.
  std::string d = tempDir("exr_big");
  std::vector<float> rgb(4 * 2 * 3, 0.5f);
  writeExr(d + "/ok.exr", 4, 2, rgb, {});
  int w = 0, h = 0;
  EXPECT_EQ(readExrRgb(d + "/ok.exr", &w, &h), rgb);
  const std::string ok = hairref::test::readFile(d + "/ok.exr");
  // A copy of ok.exr with int32 values written at byte offsets, as `name` in d.
  auto patched = [&](const std::string& name, std::vector<std::pair<size_t, int32_t>> edits) {
    std::string bytes = ok;
    for (auto [offset, value] : edits) std::memcpy(&bytes[offset], &value, 4);
    writeFile(d + "/" + name, bytes);
    return d + "/" + name;
  };
  const size_t at = ok.find(std::string("dataWindow\0box2i\0", 17));
  ASSERT_NE(at, std::string::npos);
  const size_t box = at + 17 + 4;  // name, type, then the 4-byte size; then xmin ymin xmax ymax
  const std::string big = patched("big.exr", {{box + 8, 8999}, {box + 12, 8999}});
  const std::string bigAt = cat("big.exr:byte ", box);
  expectError([&] { readExrRgb(big, &w, &h); }, {bigAt.c_str(), "data window 9000 x 9000 is out of range"});
  // Found by the third long fuzz run (a 12-second timeout): a window 458,753 wide, which
  // OpenEXR's reader sized its line buffers for as it opened the file; the window is now
  // bounded by the header walk, before OpenEXR sees it.
  const std::string wide = patched("wide.exr", {{box + 8, 458752}, {box + 12, 4}});
  expectError([&] { readExrRgb(wide, &w, &h); }, {"wide.exr:byte", "data window 458753 x 5 is out of range"});
  // Found by the long fuzz run (a 10-second timeout): an 81-byte file whose attribute
  // claimed 2 GB, which OpenEXR allocated before looking further; now refused by the
  // header walk.
  const std::string claim = patched("claim.exr", {{at + 17, 0x7FFFFFF0}});
  const std::string where = cat("claim.exr:byte ", at + 17);
  expectError([&] { readExrRgb(claim, &w, &h); }, {where.c_str(), "attribute 'dataWindow' ('box2i') claims 2147483632 bytes"});
  // Found by the same run: a channel list whose entries run past its declared size put
  // OpenEXR out of step with the header (it parses them from the stream), into a garbage
  // attribute it allocated at megabytes. Now the list must end exactly at its size.
  const size_t ch = ok.find(std::string("channels\0chlist\0", 16));
  ASSERT_NE(ch, std::string::npos);
  int32_t chSize;
  std::memcpy(&chSize, &ok[ch + 16], 4);
  // One entry (name 'B', 16 bytes) fewer than it holds.
  const std::string chl = patched("chlist.exr", {{ch + 16, chSize - 18}});
  expectError([&] { readExrRgb(chl, &w, &h); }, {"chlist.exr:byte", "attribute 'channels' of type 'chlist'"});
  const std::string smallBox = patched("box.exr", {{at + 17, 3}});
  expectError([&] { readExrRgb(smallBox, &w, &h); }, {"box.exr:byte", "has size 3; the type is 16 bytes"});
  writeFile(d + "/text.exr", "not an image\n");
  expectError([&] { readExrRgb(d + "/text.exr", &w, &h); }, {"text.exr:byte 0", "not an OpenEXR image", "text starting 'not an image'"});
}

TEST(Exr, ADataWindowWithANegativeOriginReadsItsPixels) {
  // Another program's render with its data window at (-3, -1)..(0, 0): 4 x 2 pixels, each
  // (x, y, x + 10 y) in window coordinates. Found by the fuzz smoke: the frame buffer's base
  // was the pixels' address less an unsigned offset, which wrapped (undefined behaviour that
  // UBSan reports) for any window left of or above (0, 0).
  std::string d = tempDir("exr_origin");
  const Imath::Box2i window(Imath::V2i(-3, -1), Imath::V2i(0, 0));
  std::vector<float> written;
  for (int y = -1; y <= 0; ++y)
    for (int x = -3; x <= 0; ++x) written.insert(written.end(), {float(x), float(y), float(x + 10 * y)});
  {
    Imf::Header header(window, window);
    Imf::FrameBuffer fb;
    for (int c = 0; c < 3; ++c) {
      const char* name = c == 0 ? "R" : c == 1 ? "G" : "B";
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      fb.insert(name, Imf::Slice::Make(Imf::FLOAT, written.data() + c, window, 3 * sizeof(float), 12 * sizeof(float)));
    }
    Imf::OutputFile out((d + "/origin.exr").c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(2);
  }
  int w = 0, h = 0;
  const std::vector<float> read = readExrRgb(d + "/origin.exr", &w, &h);
  EXPECT_EQ(w, 4);
  EXPECT_EQ(h, 2);
  EXPECT_EQ(read, written);
  ASSERT_EQ(read.size(), 24u);  // the window's first pixel, (-3, -1), by value (the writer used Slice::Make too)
  EXPECT_EQ(read[0], -3.0f);
  EXPECT_EQ(read[1], -1.0f);
  EXPECT_EQ(read[2], -13.0f);
}

TEST(Png, SrgbEncodingOfKnownValues) {
  EXPECT_EQ(linearToSrgb8(0.0f), 0);
  EXPECT_EQ(linearToSrgb8(1.0f), 255);
  EXPECT_EQ(linearToSrgb8(0.5f), 188);  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.7354 -> 187.5 -> 188
  EXPECT_EQ(linearToSrgb8(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(linearToSrgb8(0.002f), 7);   // linear segment: 12.92 * 0.002 * 255 = 6.59
}
