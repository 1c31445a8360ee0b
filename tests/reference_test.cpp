// Golden frames bound to the toolchain that made them (reference/*/GENERATED.json, written
// only by scripts/regenerate_references.sh): each is regenerated; on the same toolchain
// (compiler, flags, C library, Embree ISA) every buffer's hash must be the recorded one,
// bit for bit; on another, the buffers the golden keeps are diffed with its tolerances
// (reference/NAME/tolerances.json, else the calibrated sequence set of the sdk11 profile).
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "oracle/diff.h"
#include "test_util.h"

using namespace hairref;
namespace fs = std::filesystem;

namespace {

bool sameToolchain(const nlohmann::json& gen, const nlohmann::json& m) {
  return gen["compiler"] == m["build"]["compiler"] && gen["flags"] == m["build"]["flags"] && gen["c_library"] == m["build"]["c_library"] &&
         gen["embree"]["isa"] == m["embree"]["isa"];
}

// ref: a golden's folder (reference/NAME, or a copy).
void regenerateAndCheck(const std::string& ref) {
  const std::string name = fs::path(ref).filename().string();
  const auto gen = nlohmann::json::parse(hairref::test::readFile(ref + "/GENERATED.json"));
  std::string frameDir;
  for (const auto& e : fs::directory_iterator(ref))
    if (e.is_directory() && e.path().filename().string().rfind("frame_", 0) == 0) frameDir = e.path().filename().string();
  ASSERT_FALSE(frameDir.empty()) << ref;
  std::string args;
  for (auto& a : gen["set"]) {
    args += ' ';
    args += a.get<std::string>();
  }
  std::string out = hairref::test::tempDir("reference_" + name);
  std::string log;
  // Appended piece by piece: GCC 12 at -O3 warns falsely (-Wrestrict) on "literal" + std::string&&.
  std::string cmd = "run ";
  for (const std::string& piece : {hairref::test::sourceDir(), std::string("/"), gen["scene"].get<std::string>(), std::string(" --out "),
                                   out, std::string(" --quiet --threads 2"), args})
    cmd += piece;
  ASSERT_EQ(hairref::test::runCli(cmd, &log), 0) << log;
  std::string sceneDir;
  for (const auto& e : fs::directory_iterator(out)) sceneDir = e.path().string();
  const std::string fresh = sceneDir + "/" + frameDir;
  const auto m = nlohmann::json::parse(hairref::test::readFile(fresh + "/manifest.json"));
  if (sameToolchain(gen, m)) {
    std::map<std::string, std::string> now;
    for (const auto& b : m["buffers"]) now[b["name"]] = b["sha256"];
    if (m.contains("image") && m["image"].is_object()) now["image"] = m["image"]["rgb_sha256"];
    ASSERT_TRUE(gen.contains("hashes")) << "GENERATED.json has no hashes (bash scripts/regenerate_references.sh)";
    EXPECT_EQ(now.size(), gen["hashes"].size());
    for (const auto& [buffer, hash] : gen["hashes"].items())
      EXPECT_EQ(now[buffer], hash.get<std::string>()) << name << ": " << buffer << " is not the golden's, bit for bit, on the toolchain "
                                                      << "that made it (a changed rule? bash scripts/regenerate_references.sh)";
    return;
  }
  std::printf("%s: another toolchain than the golden's (%s, %s): diffed with its tolerances\n", name.c_str(),
              m["build"]["compiler"].get<std::string>().c_str(), m["embree"]["isa"].get<std::string>().c_str());
  const std::string tolFile = fs::exists(ref + "/tolerances.json") ? ref + "/tolerances.json"
                                                                     : hairref::test::sourceDir() + "/data/tolerances/sdk11-sequence.json";
  RunDiff d = diffPaths(ref + "/" + frameDir, fresh, loadTolerances(tolFile));
  std::printf("%s", diffTable(d).c_str());
  EXPECT_GT(d.buffers.size(), 5u);
  EXPECT_NE(d.verdict, Verdict::kFail);
  EXPECT_NE(d.verdict, Verdict::kUnusable);
}

}  // namespace

TEST(Reference, DefaultSmallRegeneratesBitForBitOnItsToolchain) {
  regenerateAndCheck(hairref::test::sourceDir() + "/reference/default-small");
}
TEST(Reference, Sdk11ProceduralRegeneratesBitForBitOnItsToolchain) {
  regenerateAndCheck(hairref::test::sourceDir() + "/reference/sdk11-procedural");
}
// The other branch: the same golden said to come from another compiler is diffed with its
// tolerances (and passes: the toolchain is in fact this one).
TEST(Reference, AGoldenFromAnotherToolchainIsDiffedWithItsTolerances) {
  const std::string copy = hairref::test::tempDir("golden_copy") + "/default-small";
  fs::copy(hairref::test::sourceDir() + "/reference/default-small", copy, fs::copy_options::recursive);
  auto gen = nlohmann::json::parse(hairref::test::readFile(copy + "/GENERATED.json"));
  gen["compiler"] = "Clang 99.0.0";
  hairref::test::writeFile(copy + "/GENERATED.json", gen.dump(2));
  testing::internal::CaptureStdout();
  regenerateAndCheck(copy);
  const std::string said = testing::internal::GetCapturedStdout();
  EXPECT_NE(said.find("another toolchain than the golden's"), std::string::npos) << said;
  EXPECT_NE(said.find("verdict: pass"), std::string::npos) << said;
}
