// Determinism: the same scene gives bit-identical buffers for any thread count and run.
#include <gtest/gtest.h>

#include <map>

#include "core/sha256.h"
#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace hairref;

namespace {
std::map<std::string, std::string> hashes(const Scene& sc, int threads) {
  RunOptions o;
  o.threads = threads;
  o.writeFiles = false;
  o.quiet = true;
  RunResult r = runScene(sc, o);
  std::map<std::string, std::string> h;
  for (auto& f : r.frames) {
    for (auto& b : f.buffers) h[std::to_string(f.frame) + "/" + b.name] = sha256Hex(b.data.data(), b.data.size());
    h[std::to_string(f.frame) + "/image"] = sha256Hex(f.image.rgb.data(), f.image.rgb.size() * 4);
  }
  return h;
}

void expectSameAcrossThreadsAndRuns(const Scene& sc) {
  auto a = hashes(sc, 1), b = hashes(sc, 2), c = hashes(sc, 1), d = hashes(sc, 2);
  ASSERT_FALSE(a.empty());
  for (auto& [k, v] : a) {
    EXPECT_EQ(v, b[k]) << k << " differs between 1 and 2 threads";
    EXPECT_EQ(v, c[k]) << k << " differs between two 1-thread runs";
    EXPECT_EQ(v, d[k]) << k << " differs between two 2-thread runs";
  }
}
}  // namespace

TEST(Determinism, DefaultSceneBitIdenticalFor1And2ThreadsTwice) {
  SceneOverrides ov;
  ov.frames = 2;
  Scene sc = loadScene(hairref::test::sourceDir() + "/data/scenes/default.toml", ov);
  sc.render.width = 160;  // the image path is the same at any size; keep the test quick
  sc.render.height = 120;
  expectSameAcrossThreadsAndRuns(sc);
}

TEST(Determinism, WindAndDoublePrecisionBitIdenticalAcrossThreads) {
  Scene sc = parseScene("s.toml",
                        "[scene]\nframes = 2\nprecision = \"double\"\n[assets.procedural]\nguides = 40\n"
                        "[effects]\nwind = true\ninterhair = true\n[wind]\ngrid = 8\nambient = [0.5, 0, 0.2]\n"
                        "[interpolate]\nstrands_per_guide = 8\n[render]\nwidth = 64\nheight = 48\nsamples = 8\n");
  expectSameAcrossThreadsAndRuns(sc);
}

TEST(Determinism, NvidiaLonghairBitIdenticalAcrossThreads) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair", dir);
  sc.render.width = 96;
  sc.render.height = 60;
  sc.interpolate.strandsPerGuide = 8;
  expectSameAcrossThreadsAndRuns(sc);
}

TEST(Determinism, Sdk11ProfileBitIdenticalAcrossThreads) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair-sdk11", dir);
  sc.frames = 7;  // past the four frames without integration, under recorded motion (geometry included)
  sc.sdk11Render.width = 96;
  sc.sdk11Render.height = 60;
  sc.sdk11Render.shadowMapSize = 256;
  expectSameAcrossThreadsAndRuns(sc);
}

// One-step diffs under the sdk11 profile: a run seeded from frame 6 of a full run (its
// particlePositions and previousParticlePositions) and started at frame 7 reproduces the
// full run's frame 7 bit for bit: the host catches its transforms and frame counter up.
// Without wind: the fluid's state is not part of the seed.
TEST(Determinism, Sdk11SeededStepReproducesTheFullRun) {
  HAIRREF_REQUIRE_DATA(dir, "nvidia-longhair");
  Scene sc = hairref::test::shippedScene("nvidia-longhair-sdk11", dir);
  sc.sim.sdk11.g_applyHForce = false;
  sc.frames = 8;
  RunOptions full;
  full.outDir = hairref::test::tempDir("sdk11_full");
  full.simOnly = true;
  full.quiet = true;
  full.dump = {"particlePositions", "previousParticlePositions", "g_coordinateFrames"};
  RunResult a = runScene(sc, full);
  RunOptions seeded = full;
  seeded.outDir = hairref::test::tempDir("sdk11_seeded");
  seeded.seedState = a.outDir + "/frame_0006";
  seeded.startFrame = 7;
  sc.frames = 1;
  RunResult b = runScene(sc, seeded);
  const std::string want = hairref::test::readFile(a.outDir + "/frame_0007/particlePositions.npy");
  const std::string got = hairref::test::readFile(b.outDir + "/frame_0007/particlePositions.npy");
  ASSERT_FALSE(want.empty());
  EXPECT_TRUE(got == want) << "the seeded frame 7 differs from the full run's";
  // The seed matters: frame 7 run from the rest pose instead differs.
  RunOptions fresh = seeded;
  fresh.seedState.clear();
  fresh.outDir = hairref::test::tempDir("sdk11_fresh");
  RunResult c = runScene(sc, fresh);
  EXPECT_FALSE(hairref::test::readFile(c.outDir + "/frame_0007/particlePositions.npy") == want);
}
