// Sequences in chunks (src/cluster/sequence.h): the merged frames of a chunked run equal one
// uninterrupted run bit for bit; a rerun redoes only the chunk whose outputs no longer
// match; the merge names the chunks it lacks; scenes whose state cannot be stored are refused.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "cluster/sequence.h"
#include "test_util.h"

using namespace hairref;
using namespace hairref::test;
namespace fs = std::filesystem;

namespace {
const std::string kSmall = " --set render.width=48 --set render.height=36 --set interpolate.strands_per_guide=2";

// Every buffer and image file of a frame is the same bytes (not the manifest, whose timings
// differ, nor a .vdb grid: OpenVDB writes a fresh random UUID into each file).
void expectSameFrame(const fs::path& a, const fs::path& b) {
  int files = 0;
  for (auto& e : fs::directory_iterator(a)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".npy" && ext != ".png" && ext != ".exr") continue;
    ASSERT_TRUE(fs::exists(b / e.path().filename())) << b / e.path().filename();
    EXPECT_TRUE(readFile(e.path().string()) == readFile((b / e.path().filename()).string())) << e.path() << " differs";
    ++files;
  }
  EXPECT_GT(files, 10) << a;  // the default dump: every stage's buffers and the image planes
}
}  // namespace

TEST(Sequence, ChunksMergeToTheUninterruptedRunAndARerunRedoesOnlyTheBrokenChunk) {
  const std::string d = tempDir("sequence");
  const std::string scene = sourceDir() + "/data/scenes/default.toml";
  std::string log;
  ASSERT_EQ(runCli("run " + scene + " --frames 8 --quiet --out " + d + "/full" + kSmall, &log), 0) << log;
  // Frames 2..7 in chunks of 2, two at a time: the simulation still starts at frame 0.
  ASSERT_EQ(runCli("sequence " + scene + " --frames 2:8 --chunk-frames 2 --jobs 2 --quiet --out " + d + "/seq" + kSmall, &log), 0)
      << log;
  for (int f = 2; f < 8; ++f) {
    char name[16];
    std::snprintf(name, sizeof name, "frame_%04d", f);
    expectSameFrame(fs::path(d) / "full/default" / name, fs::path(d) / "seq/default" / name);
  }
  EXPECT_FALSE(fs::exists(fs::path(d) / "seq/default/frame_0001"));  // simulated, not rendered
  const auto manifest = nlohmann::json::parse(readFile(d + "/seq/sequence_manifest.json"));
  ASSERT_EQ(manifest.at("frames").size(), 6u);
  EXPECT_EQ(manifest.at("frames")[0].at("frame"), 2);
  EXPECT_EQ(manifest.at("chunks").size(), 3u);
  EXPECT_TRUE(manifest.at("build").contains("compiler"));
  EXPECT_GT(manifest.at("stage_seconds").at("render.trace").get<double>(), 0.0);
  const auto full3 = nlohmann::json::parse(readFile(d + "/full/default/frame_0003/manifest.json"));
  for (auto& b : full3.at("buffers"))
    EXPECT_EQ(manifest.at("frames")[1].at("buffers").at(b.at("name").get<std::string>()), b.at("sha256")) << b.at("name");

  // Break chunk 1 (frames 4-5): status and merge name it; the same command redoes it alone.
  const SequencePlan plan = readSequencePlan(d + "/seq");
  const fs::path chunk0 = fs::path(d) / "seq/chunks/000/done.json", chunk1 = fs::path(d) / "seq/chunks/001";
  const auto untouched = fs::last_write_time(chunk0);
  writeFile((chunk1 / "default/frame_0004/image.npy").string(), "broken");
  EXPECT_FALSE(sequenceChunkDone(plan, 1));
  EXPECT_TRUE(sequenceChunkDone(plan, 2));
  EXPECT_EQ(runCli("sequence-task " + d + "/seq --task status", &log), 1);
  EXPECT_NE(log.find("chunk 1  frames 4-5  NOT DONE"), std::string::npos) << log;
  EXPECT_EQ(runCli("sequence-task " + d + "/seq --task merge", &log), 1);
  EXPECT_NE(log.find("chunk 1 (frames 4-5)"), std::string::npos) << log;
  ASSERT_EQ(runCli("sequence " + scene + " --frames 2:8 --chunk-frames 2 --quiet --out " + d + "/seq" + kSmall, &log), 0) << log;
  EXPECT_TRUE(sequenceChunkDone(plan, 1));
  EXPECT_EQ(fs::last_write_time(chunk0), untouched);
  expectSameFrame(fs::path(d) / "full/default/frame_0004", fs::path(d) / "seq/default/frame_0004");
}

TEST(Sequence, RefusesWhatItCannotReproduce) {
  const std::string d = tempDir("sequence-errors");
  const std::string scene = sourceDir() + "/data/scenes/default.toml";
  std::string log;
  // The talk profile's wind grid is not in the stored state.
  EXPECT_EQ(runCli("sequence " + scene + " --frames 0:4 --out " + d + "/w --set effects.wind=true", &log), 1);
  EXPECT_NE(log.find("effects.wind"), std::string::npos) << log;
  EXPECT_NE(log.find("--set effects.wind=false"), std::string::npos) << log;
  EXPECT_EQ(runCli("sequence " + scene + " --frames 4 --out " + d + "/f", &log), 1);
  EXPECT_NE(log.find("is not A:B"), std::string::npos) << log;
  EXPECT_EQ(runCli("sequence " + scene + " --frames 3:3 --out " + d + "/e", &log), 1);
  EXPECT_NE(log.find("is empty"), std::string::npos) << log;
  // A folder keeps one plan: the same folder with other frames is refused, not mixed.
  ASSERT_EQ(runCli("sequence " + scene + " --frames 0:2 --quiet --out " + d + "/p" + kSmall, &log), 0) << log;
  EXPECT_EQ(runCli("sequence " + scene + " --frames 0:3 --quiet --out " + d + "/p" + kSmall, &log), 1);
  EXPECT_NE(log.find("another sequence's plan"), std::string::npos) << log;
  EXPECT_EQ(runCli("sequence-task " + d + "/p --task chunk:9", &log), 1);
  EXPECT_NE(log.find("chunk 9 does not exist"), std::string::npos) << log;
}

TEST(Sequence, SlurmScriptsCarryTheOptionsAndOneArrayTaskPerChunk) {
  const std::string d = tempDir("sequence-slurm");
  std::string log;
  ASSERT_EQ(runCli("sequence " + sourceDir() + "/data/scenes/default.toml --frames 0:24 --chunk-frames 6 --executor slurm "
                   "--dry-run --partition short --time 00:20:00 --mem 3G --cpus-per-task 4 --out " + d + kSmall, &log), 0)
      << log;
  for (const char* want : {"#SBATCH --partition=short", "#SBATCH --time=00:20:00", "#SBATCH --mem=3G", "#SBATCH --cpus-per-task=4",
                           "--task \"chunk:$SLURM_ARRAY_TASK_ID\"", "--array=0-3 ", "--dependency=afterok:$FIRST",
                           "--dependency=afterok:$ARRAY", "--task merge", "--task sim"})
    EXPECT_NE(log.find(want), std::string::npos) << want << "\n" << log;
  // Without --time and --mem, the defaults come from one timed frame.
  ASSERT_EQ(runCli("sequence " + sourceDir() + "/data/scenes/default.toml --frames 0:24 --chunk-frames 6 --executor slurm "
                   "--dry-run --out " + d + kSmall, &log), 0) << log;
  EXPECT_NE(log.find("one frame took"), std::string::npos) << log;
  EXPECT_NE(log.find("#SBATCH --time=00:05:00"), std::string::npos) << log;  // 3 x 6 x (well under a second): the 5-minute floor
}
