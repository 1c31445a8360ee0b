// The sdk11 profile under its own recorded motion, with the wind, for two passes over the
// take (the second composes on top of the first, as the SDK's loop mode does): nothing
// goes non-finite (the sdk11 path contains nothing, so a NaN would show), every vertex
// stays within its strand's length of its root, and neither the stretch nor the energy
// grows from the first pass to the second.
//
// The segment lengths themselves are not near rest: the asset's rest pose penetrates its
// implicits and the SDK starts from it, so the collisions stretch segments by up to 2.2x
// their rest length in the first frames, and vertices held between overlapping implicits
// and the rest pull keep up to 0.67 of relative stretch for good (measured when this test
// was written: 0.514 over frames 10-99, 0.668 over 100-1214, 0.663 over the second pass).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "pipeline/pipeline.h"
#include "sim/simulator.h"
#include "test_util.h"

using namespace hairref;

TEST(Sdk11Stability, TwoPassesOfTheRecordedTakeWithWind) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair-sdk11", dir);
  LoadedAssets la = loadSceneAssets(sc);
  ASSERT_TRUE(la.animation && !la.animation->increments.empty());
  Simulator<float> sim(sc.sim, la.hair, la.rootStiffness, la.stiffnessMap ? &*la.stiffnessMap : nullptr, &*la.animation);
  const HairAsset& a = la.hair;
  std::vector<double> strandLength(a.strandCount(), 0.0);
  for (uint32_t s = 0; s < a.strandCount(); ++s)
    for (uint32_t i = a.strandOffsets[s]; i + 1 < a.strandOffsets[s + 1]; ++i)
      strandLength[s] += length(Vec3d(a.positions[i + 1].xyz()) - Vec3d(a.positions[i].xyz()));
  const uint64_t take = la.animation->increments.size(), frames = 2 * take;
  double maxReach = 0, relFirst = 0, relSecond = 0, keFirst = 0, keSecond = 0;
  for (uint64_t f = 0; f < frames; ++f) {
    SimDiagnostics d = sim.step(la.animation->at(f), f);
    ASSERT_EQ(d.nonFinite, 0u) << "frame " << f;
    if (f >= 100 && f < take) {  // the first pass once the start-up pop has settled
      relFirst = std::max(relFirst, d.maxRelLengthError);
      keFirst = std::max(keFirst, d.kineticEnergy);
    } else if (f >= take) {
      relSecond = std::max(relSecond, d.maxRelLengthError);
      keSecond = std::max(keSecond, d.kineticEnergy);
    }
    const auto& pos = sim.state().pos;
    for (uint32_t s = 0; s < a.strandCount(); ++s) {
      const Vec3d root(pos[a.strandOffsets[s]].xyz());
      for (uint32_t i = a.strandOffsets[s]; i < a.strandOffsets[s + 1]; ++i)
        maxReach = std::max(maxReach, length(Vec3d(pos[i].xyz()) - root) / strandLength[s]);
    }
  }
  std::printf("sdk11 soak: %llu frames; max reach %.4f strand lengths; max relative stretch %.3f then %.3f; "
              "max kinetic energy %.3g then %.3g\n",
              (unsigned long long)frames, maxReach, relFirst, relSecond, keFirst, keSecond);
  // Reach: a vertex farther from its root than its strand is long means the strand as a
  // whole stretched; 1.05 allows 5% (the largest seen was 1.028).
  EXPECT_LT(maxReach, 1.05);
  // No growth: a drift or a slow blow-up would raise the second pass above the first. The
  // margins allow for the second pass seeing the head at another composed pose.
  EXPECT_LT(relSecond, 1.25 * relFirst);
  EXPECT_LT(keSecond, 2.0 * keFirst);
}

// The SDK's frame rotation takes asin(|x0 x x1|): where two segments are nearly
// perpendicular the sine rounds past 1 and the frame goes NaN, in the SDK as here (rule for
// rule). On the procedural head of seed 4 that happens at frames 8, 10 and 11 (20 axes each,
// measured when this test was written). The run must count it, keep the positions finite
// (the frames do not feed back into them), and the atan2 fix must remove it.
TEST(Sdk11Stability, NanFramesOfTheSdksAsinAreCountedAndStayOutOfThePositions) {
  SceneOverrides ov;
  ov.frames = 12;
  ov.set = {"scene.seed=4"};
  Scene sc = loadScene(hairref::test::sourceDir() + "/data/scenes/procedural-sdk11.toml", ov);
  for (const bool fix : {false, true}) {
    sc.sim.sdk11.fixes.frameAngle = fix;
    RunOptions opt;
    opt.writeFiles = false;
    opt.simOnly = true;
    opt.quiet = true;
    opt.dump = {"particlePositions"};
    const RunResult r = runScene(sc, opt);
    uint64_t nanFrames = 0, framesWithNan = 0;
    for (const FrameOutput& fo : r.frames) {
      EXPECT_EQ(fo.sim.nonFinite, 0u);
      for (const Buffer& b : fo.buffers)
        for (uint64_t i = 0; i < b.count; ++i) ASSERT_TRUE(isFinite(b.as<Vec4f>()[i].xyz())) << b.name << " " << i;
      nanFrames += fo.sim.nonFiniteFrames;
      framesWithNan += fo.sim.nonFiniteFrames > 0;
    }
    ASSERT_EQ(r.frames.size(), 12u);
    if (fix) {
      EXPECT_EQ(nanFrames, 0u) << "atan2 has no domain to leave";
    } else {
      EXPECT_EQ(framesWithNan, 3u);
      EXPECT_EQ(nanFrames, 60u);
    }
  }
}
