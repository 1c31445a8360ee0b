// The command-line tool: help, info, run outputs, and one-line errors with exit codes.
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "test_util.h"

using hairref::test::runCli;
using hairref::test::sourceDir;

TEST(Cli, HelpExplainsSubcommands) {
  std::string out;
  EXPECT_EQ(runCli("--help", &out), 0);
  EXPECT_NE(out.find("run"), std::string::npos);
  EXPECT_NE(out.find("info"), std::string::npos);
  EXPECT_EQ(runCli("run --help", &out), 0);
  EXPECT_NE(out.find("--dump"), std::string::npos);
  EXPECT_NE(out.find("--threads"), std::string::npos);
}

TEST(Cli, InfoListsStagesAndBuffers) {
  std::string out;
  ASSERT_EQ(runCli("info " + sourceDir() + "/data/scenes/default.toml", &out), 0) << out;
  EXPECT_NE(out.find("166 strands"), std::string::npos) << out;
  EXPECT_NE(out.find("sim.constraints"), std::string::npos);
  EXPECT_EQ(out.find("sim.wind"), std::string::npos);
  EXPECT_NE(out.find("g_HairVertexPositions"), std::string::npos);
  EXPECT_NE(out.find("R32G32B32A32_FLOAT"), std::string::npos);
}

TEST(Cli, RunWritesFramePngBuffersAndManifest) {
  std::string dir = hairref::test::tempDir("cli_run");
  std::string out;
  ASSERT_EQ(runCli("run " + sourceDir() + "/data/scenes/default.toml --out " + dir + " --threads 2", &out), 0) << out;
  EXPECT_NE(out.find("render.trace"), std::string::npos) << out;
  EXPECT_NE(out.find("peak memory"), std::string::npos);
  std::string f = dir + "/default/frame_0000";
  EXPECT_TRUE(std::filesystem::exists(f + "/image.png"));
  EXPECT_TRUE(std::filesystem::exists(f + "/g_HairVertexPositions.npy"));
  std::string exr = hairref::test::readFile(f + "/image.exr");
  ASSERT_GT(exr.size(), 4u);
  EXPECT_EQ(exr.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));  // OpenEXR magic
  auto m = nlohmann::json::parse(hairref::test::readFile(f + "/manifest.json"));
  EXPECT_EQ(m["threads"], 2);
  EXPECT_EQ(m["asset"]["strands"], 166);
  EXPECT_EQ(m["embree"]["isa"], "sse4.2");
  EXPECT_FALSE(m["build"]["flags"].get<std::string>().empty());
  EXPECT_NE(m["build"]["flags"].get<std::string>().find("-ffp-contract=off"), std::string::npos);
  bool sawPositions = false;
  for (auto& b : m["buffers"]) {
    EXPECT_EQ(b["sha256"].get<std::string>().size(), 64u);
    if (b["name"] == "g_HairVertexPositions") {
      sawPositions = true;
      EXPECT_EQ(b["fields"][0]["format"], "R32G32B32A32_FLOAT");
      EXPECT_EQ(b["stride"], 16);
    }
  }
  EXPECT_TRUE(sawPositions);
  EXPECT_GT(m["peak_rss_bytes"].get<uint64_t>(), 0u);
}

TEST(Cli, ErrorsAreOneLineWithNonZeroExit) {
  std::string dir = hairref::test::tempDir("cli_err");
  hairref::test::writeFile(dir + "/bad.toml", "[sim]\niterations = \"many\"\n");
  std::string out;
  EXPECT_EQ(runCli("run " + dir + "/bad.toml --out " + dir, &out), 1);
  EXPECT_NE(out.find("bad.toml:2:14: key 'sim.iterations'"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_EQ(runCli("run " + dir + "/missing.toml", &out), 1);
  EXPECT_NE(out.find("missing.toml: cannot open"), std::string::npos) << out;
  EXPECT_EQ(runCli("run " + sourceDir() + "/data/scenes/default.toml --dump g_Nope --out " + dir, &out), 1);
  EXPECT_NE(out.find("unknown buffer 'g_Nope'"), std::string::npos) << out;
  EXPECT_EQ(runCli("bogus", &out), 2);
  hairref::test::writeFile(dir + "/assets.toml", "[assets]\nkind = \"sdk11\"\ndir = \"nowhere\"\n");
  EXPECT_EQ(runCli("run " + dir + "/assets.toml --out " + dir, &out), 1);
  EXPECT_NE(out.find("asset folder does not exist"), std::string::npos) << out;
  EXPECT_EQ(runCli("converge", &out), 1);
  EXPECT_NE(out.find("give study files"), std::string::npos) << out;
  EXPECT_EQ(runCli("converge --report " + dir, &out), 1);
  EXPECT_NE(out.find("no study results (*.json)"), std::string::npos) << out;
  hairref::test::writeFile(dir + "/x.json", "{\"study\": 3}");
  EXPECT_EQ(runCli("converge --report " + dir, &out), 1);
  EXPECT_NE(out.find("x.json: not a study result"), std::string::npos) << out;
}
