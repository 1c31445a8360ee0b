// The one-step workflow of docs/oracle.md end to end through the CLI: seed a run from a
// candidate's frame N, step once, diff frame N + 1 with --mode one-step. The same build
// passes, a build with the batches swapped fails, and seeding keeps the reference's own pin
// flags (a candidate that lost them cannot pass them on).
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "io/npy.h"
#include "test_util.h"

using namespace hairref;
namespace fs = std::filesystem;

TEST(OneStep, SeededStepPassesTheSameBuildFailsAnotherAndKeepsTheReferencePins) {
  const std::string dir = hairref::test::tempDir("one_step");
  const std::string scene = hairref::test::sourceDir() + "/data/scenes/default.toml";
  const std::string small = " --set render.width=32 --set render.height=24 --set interpolate.strands_per_guide=2 --quiet";
  std::string out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + " --frames 3 --out " + dir + "/ref" + small, &out), 0) << out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + " --frames 3 --out " + dir + "/bug --set 'sim.order=\"odd_even\"'" + small, &out), 0)
      << out;
  auto seeded = [&](const std::string& from, const std::string& to) {
    return hairref::test::runCli("run " + scene + " --seed-state " + from + " --start-frame 2 --frames 1 --out " + to + small, &out);
  };
  // The reference's own step from its frame 1: the same bits as its frame 2.
  ASSERT_EQ(seeded(dir + "/ref/default/frame_0001", dir + "/s_ref"), 0) << out;
  EXPECT_EQ(hairref::test::runCli("diff " + dir + "/s_ref/default/frame_0002 " + dir + "/ref/default/frame_0002 --mode one-step", &out), 0)
      << out;
  EXPECT_NE(out.find("verdict: pass"), std::string::npos) << out;
  // The odd-before-even build's frame 2 against the reference's step from the bug's frame 1.
  ASSERT_EQ(seeded(dir + "/bug/default/frame_0001", dir + "/s_bug"), 0) << out;
  EXPECT_EQ(hairref::test::runCli("diff " + dir + "/s_bug/default/frame_0002 " + dir + "/bug/default/frame_0002 --mode one-step", &out), 1)
      << out;
  EXPECT_NE(out.find("first divergent buffer (pipeline order): g_HairVertexPositions"), std::string::npos) << out;
  // A candidate whose pin flags are lost (w = 0 everywhere): the seeded step keeps the
  // reference's, so its frame 2 equals the reference's, flags included.
  const std::string lost = dir + "/lost";
  fs::create_directories(lost);
  for (const char* name : {"g_HairVertexPositions", "g_HairVertexPositionsPrev"}) {
    Buffer b = readNpy(dir + "/ref/default/frame_0001/" + name + ".npy");
    for (uint64_t i = 0; i < b.count; ++i) b.as<Vec4f>()[i].w = 0.0f;
    b.name = name;
    writeNpy(lost + "/" + name + ".npy", b);
  }
  ASSERT_EQ(seeded(lost, dir + "/s_lost"), 0) << out;
  const Buffer a = readNpy(dir + "/ref/default/frame_0002/g_HairVertexPositions.npy");
  const Buffer c = readNpy(dir + "/s_lost/default/frame_0002/g_HairVertexPositions.npy");
  ASSERT_EQ(a.count, c.count);
  size_t pinned = 0, same = 0;
  for (uint64_t i = 0; i < a.count; ++i) {
    pinned += a.as<Vec4f>()[i].w != 0.0f;
    same += a.as<Vec4f>()[i].w == c.as<Vec4f>()[i].w;
  }
  EXPECT_GT(pinned, 0u) << "the reference has pinned roots";
  EXPECT_EQ(same, size_t(a.count));
  // Modes that do not fit the paths are errors.
  EXPECT_NE(hairref::test::runCli("diff " + dir + "/ref/default/frame_0002 " + dir + "/bug/default/frame_0002 --mode sequence", &out), 0);
  EXPECT_NE(out.find("--mode sequence compares two runs"), std::string::npos) << out;
}

// --one-step-from: every frame of a run is one step of this build from a candidate's
// previous frame, the sdk11 wind's textures included. Seeded from its own run it is that
// run bit for bit (so the seed is the whole state); seeded from another build, each frame's
// diff holds that build's one step; the wind textures are taken from the candidate.
TEST(OneStep, WholeRunFromACandidateIsOneStepPerFrame) {
  const std::string dir = hairref::test::tempDir("one_step_run");
  const std::string scene = hairref::test::sourceDir() + "/data/scenes/procedural-sdk11.toml";
  const std::string args = " --frames 8 --sim-only --quiet";
  std::string out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + args + " --out " + dir + "/ref", &out), 0) << out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + args + " --out " + dir + "/self --one-step-from " + dir + "/ref", &out), 0) << out;
  const std::string run = "/procedural-sdk11/frame_000";
  for (int f = 0; f < 8; ++f)
    for (const char* b : {"particlePositions", "previousParticlePositions", "g_FluidVelocityTexture", "RENDER_TARGET_PRESSURE"}) {
      const std::string file = run + std::to_string(f) + "/" + b + ".npy";
      EXPECT_TRUE(hairref::test::readFile(dir + "/ref" + file) == hairref::test::readFile(dir + "/self" + file)) << file;
    }
  // Another rule (the frame-angle fix): its own run parts from the reference at the first
  // integrating frame; the one-step run from it fails the one-step diff there too.
  ASSERT_EQ(hairref::test::runCli("run " + scene + args + " --out " + dir + "/fix --set sim.fix_frame_angle=true", &out), 0) << out;
  ASSERT_EQ(hairref::test::runCli("run " + scene + args + " --out " + dir + "/from_fix --one-step-from " + dir + "/fix", &out), 0) << out;
  EXPECT_EQ(hairref::test::runCli("diff " + dir + "/from_fix " + dir + "/fix --mode one-step", &out), 1) << out;
  EXPECT_NE(out.find("first divergent buffer (pipeline order): g_coordinateFrames"), std::string::npos) << out;
  // The wind comes from the candidate: doubled x velocities in its frame 5 reach frame 6.
  const std::string bent = dir + "/bent";
  fs::copy(dir + "/ref", bent, fs::copy_options::recursive);
  Buffer v = readNpy(dir + "/ref" + run + "5/g_FluidVelocityTexture.npy");
  for (uint64_t i = 0; i < v.count; ++i) v.as<Vec4f>()[i].x *= 2.0f;
  v.name = "g_FluidVelocityTexture";
  writeNpy(bent + run + "5/g_FluidVelocityTexture.npy", v);
  ASSERT_EQ(hairref::test::runCli("run " + scene + args + " --out " + dir + "/from_bent --one-step-from " + bent, &out), 0) << out;
  const std::string w5 = run + "5/g_FluidVelocityTexture.npy", w6 = run + "6/g_FluidVelocityTexture.npy";
  EXPECT_TRUE(hairref::test::readFile(dir + "/from_bent" + w5) == hairref::test::readFile(dir + "/ref" + w5));
  EXPECT_FALSE(hairref::test::readFile(dir + "/from_bent" + w6) == hairref::test::readFile(dir + "/ref" + w6));
  // A candidate without the frames the run needs is an error naming the folder.
  EXPECT_NE(hairref::test::runCli("run " + scene + " --frames 10 --sim-only --quiet --out " + dir + "/short --one-step-from " + dir + "/ref", &out), 0);
  EXPECT_NE(out.find("no frame_0008"), std::string::npos) << out;
}
