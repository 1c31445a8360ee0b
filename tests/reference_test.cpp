// Golden frames: regenerate each committed reference and diff it against reference/ with
// the tolerances stored next to it (written only by scripts/regenerate_references.sh).
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "oracle/diff.h"
#include "test_util.h"

using namespace hairref;

TEST(Reference, DefaultSmallRegeneratesWithinItsTolerances) {
  const std::string ref = hairref::test::sourceDir() + "/reference/default-small";
  ASSERT_TRUE(std::filesystem::exists(ref + "/frame_0001/manifest.json"));
  auto gen = nlohmann::json::parse(hairref::test::readFile(ref + "/GENERATED.json"));
  std::string args;
  for (auto& a : gen["set"]) {
    args += ' ';
    args += a.get<std::string>();
  }
  std::string out = hairref::test::tempDir("reference_default_small");
  std::string log;
  // Appended piece by piece: GCC 12 at -O3 warns falsely (-Wrestrict) on "literal" + std::string&&.
  std::string cmd = "run ";
  for (const std::string& piece : {hairref::test::sourceDir(), std::string("/"), gen["scene"].get<std::string>(), std::string(" --out "),
                                   out, std::string(" --quiet --threads 2"), args})
    cmd += piece;
  ASSERT_EQ(hairref::test::runCli(cmd, &log), 0) << log;
  RunDiff d = diffPaths(ref + "/frame_0001", out + "/default/frame_0001", loadTolerances(ref + "/tolerances.json"));
  std::printf("%s", diffTable(d).c_str());
  EXPECT_GT(d.buffers.size(), 20u);
  EXPECT_NE(d.verdict, Verdict::kFail);
  EXPECT_NE(d.verdict, Verdict::kUnusable);
}
