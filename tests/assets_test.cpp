// The real assets in ../shared/data load through their scenes with the expected counts.
#include <gtest/gtest.h>

#include <cmath>

#include "io/formats.h"
#include "io/sdk11.h"
#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace hairref;

namespace {
LoadedAssets loadShipped(const std::string& scene, const std::string& dir) {
  return loadSceneAssets(hairref::test::shippedScene(scene, dir));
}
}  // namespace

TEST(RealAssets, NvidiaLonghairHas166GuidesAnd4593Vertices) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  LoadedAssets la = loadShipped("nvidia-longhair", dir);
  const HairAsset& a = la.hair;
  EXPECT_EQ(a.strandCount(), 166u);
  EXPECT_EQ(a.vertexCount(), 4593u);
  uint32_t mn = 1000, mx = 0;
  for (uint32_t s = 0; s < a.strandCount(); ++s) { mn = std::min(mn, a.strandSize(s)); mx = std::max(mx, a.strandSize(s)); }
  EXPECT_EQ(mn, 7u);
  EXPECT_EQ(mx, 40u);
  EXPECT_EQ(a.obstacles.size(), 8u);
  EXPECT_TRUE(a.obstacles[0].isHead());
  // Roots lie near the head ellipsoid's surface (object-space radius close to 1).
  for (uint32_t s = 0; s < a.strandCount(); ++s) {
    Vec3d q = a.obstacles[0].toObject.transformPoint(Vec3d(a.positions[a.strandOffsets[s]].xyz()));
    EXPECT_NEAR(length(q), 1.0, 0.2) << "root of strand " << s;
  }
  EXPECT_EQ(a.rootUv.size(), 166u);
  EXPECT_GT(a.guideTriangles.size(), 200u);
  EXPECT_NE(a.triangulationSource.find("built by hairref"), std::string::npos);
  ASSERT_FALSE(a.meshes.empty());
  EXPECT_EQ(a.meshes[0].positions.size(), 907u);
  std::vector<TriMesh> scalp = loadSdkMesh(dir + "/scalp_mesh.sdkmesh");
  EXPECT_EQ(scalp[0].positions.size(), 292u);
  EXPECT_EQ(scalp[0].triangles.size(), 467u);
}

TEST(RealAssets, NvidiaLonghairMapsAndAnimations) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Image8 st = loadDds(dir + "/stiffnessMap.dds");
  EXPECT_EQ(st.width, 256);
  EXPECT_EQ(st.height, 256);
  Image8 raw = loadRaw8(dir + "/DensityMapBarycentric.raw", 256, 256);
  EXPECT_EQ(raw.texels.size(), 65536u);
  HeadAnimation anim = loadRecordedTransforms(dir + "/animations/RecordedTransforms.txt");
  EXPECT_EQ(anim.frames.size(), 1215u);  // a leading blank line, then 1,215 transforms
  for (auto& m : anim.frames) EXPECT_TRUE(m.isFinite());
}

TEST(RealAssets, SintelLiteIs228By32) {
  HAIRREF_REQUIRE_DATA(dir, "sintel-lite");
  LoadedAssets la = loadShipped("sintel-lite", dir);
  EXPECT_EQ(la.hair.strandCount(), 228u);
  EXPECT_EQ(la.hair.vertexCount(), 228u * 32u);
  ASSERT_EQ(la.hair.meshes.size(), 1u);
  EXPECT_EQ(la.hair.meshes[0].positions.size(), 3046u);
  EXPECT_EQ(la.hair.meshes[0].triangles.size(), 5952u);
}

TEST(RealAssets, PonytailIs4933By16WithEveryStrandKept) {
  HAIRREF_REQUIRE_DATA(dir, "tressfx-ponytail");
  LoadedAssets la = loadShipped("tressfx-ponytail", dir);
  EXPECT_EQ(la.hair.strandCount(), 4933u);  // 876 + 3,066 + 517 + 474; AMD's loader keeps 4,800
  EXPECT_EQ(la.hair.vertexCount(), 4933u * 16u);
  EXPECT_EQ(la.hair.obstacles.size(), 3u);
  // back.tfx has both ends pinned: its strands' last two vertices are pinned.
  uint32_t back0 = 876 + 3066;
  EXPECT_EQ(la.hair.positions[la.hair.strandOffsets[back0 + 1] - 1].w, kPinned);
  EXPECT_EQ(la.hair.positions[la.hair.strandOffsets[1] - 1].w, kTip);
}

TEST(RealAssets, NvidiaLonghairRendersAFrame) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair", dir);
  sc.render.width = 120;
  sc.render.height = 75;
  Pipeline p(sc, loadSceneAssets(sc));
  FrameOutput f = p.runFrame(0);
  EXPECT_EQ(f.sim.nonFinite, 0u);
  EXPECT_GT(f.render.hairHits, 0u);
  EXPECT_GT(f.render.meshHits, 0u);
  // 18,260 strands as configured.
  for (auto& b : f.buffers)
    if (b.name == "g_InterpolatedStrandOffsets") { EXPECT_EQ(b.count, 166u * 110u + 1u); }
}
