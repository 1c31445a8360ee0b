// Calibration, hand-evaluated: a candidate that differs from the reference by a known
// number of ulps of a vertex's length gets exactly that bound (rounded up to a power of
// two), warns up to the margin, and the tolerances it writes judge the next candidate.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "core/error.h"
#include "io/npy.h"
#include "oracle/calibrate.h"
#include "oracle/report.h"
#include "test_util.h"

using namespace hairref;
namespace fs = std::filesystem;

namespace {
// A copy of run `from` whose particlePositions vertex 40 moves by `units` ulps of its
// length along x in frame `frame`.
std::string nudgedRun(const std::string& from, const std::string& to, int frame, double units) {
  fs::copy(from, to, fs::copy_options::recursive);
  const std::string file = to + "/procedural-sdk11/frame_000" + std::to_string(frame) + "/particlePositions.npy";
  Buffer b = readNpy(file);
  Vec4f& p = b.as<Vec4f>()[40];
  int e = 0;
  std::frexp(std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z + double(p.w) * p.w), &e);
  p.x = float(double(p.x) + units * std::ldexp(1.0, e - 1 - 23));
  b.name = "particlePositions";
  writeNpy(file, b);
  return to;
}
}  // namespace

TEST(Calibrate, BoundsAreTheMeasuredDifferenceAndJudgeTheNextCandidate) {
  const std::string dir = hairref::test::tempDir("calibrate");
  std::string out;
  ASSERT_EQ(hairref::test::runCli("run " + hairref::test::sourceDir() + "/data/scenes/procedural-sdk11.toml --frames 4 --sim-only "
                                  "--quiet --out " + dir + "/ref", &out), 0) << out;
  const std::string cand = nudgedRun(dir + "/ref", dir + "/cand", 2, 3.0);
  const Calibration c = calibrate({{"nudged", dir + "/ref", cand}}, tolerancesForMode("one-step"), 4, "one-step");
  EXPECT_EQ(c.framePairs, 4u);
  const BufferCalibration* pos = nullptr;
  for (const BufferCalibration& b : c.buffers)
    if (b.buffer == "particlePositions") pos = &b;
  ASSERT_NE(pos, nullptr);
  EXPECT_EQ(pos->unit, TolUnit::kVector);
  EXPECT_EQ(pos->frames, 4u);
  EXPECT_EQ(pos->quantile, 4.0) << "3 units lie in the bucket (2, 4]";
  EXPECT_EQ(pos->at, "nudged frame_0002");
  EXPECT_EQ(pos->tolerance.maxUlp, 4.0);
  EXPECT_EQ(pos->tolerance.warnUlp, 16.0);
  EXPECT_EQ(pos->pooled[size_t(errBucket(3.0))], 1u) << "one component moved";
  // Untouched buffers keep the floor of 1 unit.
  for (const BufferCalibration& b : c.buffers) {
    if (b.buffer == "g_coordinateFrames") {
      EXPECT_EQ(b.tolerance.maxUlp, 1.0);
    }
  }
  // The written file: the calibrated candidate passes; 12 units warn; 20 units fail.
  hairref::test::writeFile(dir + "/t.json", calibrationJson(c));
  const auto tol = loadTolerances(dir + "/t.json", tolerancesForMode("one-step"));
  EXPECT_EQ(tol.at("particlePositions").unit, TolUnit::kVector);
  EXPECT_EQ(diffRuns(dir + "/ref", cand, tol).verdict, Verdict::kPass);
  EXPECT_EQ(diffRuns(dir + "/ref", nudgedRun(dir + "/ref", dir + "/c12", 3, 12.0), tol).verdict, Verdict::kWarn);
  const SequenceDiff bad = diffRuns(dir + "/ref", nudgedRun(dir + "/ref", dir + "/c20", 3, 20.0), tol);
  EXPECT_EQ(bad.verdict, Verdict::kFail);
  EXPECT_EQ(bad.firstDivergent, "particlePositions");
  // A candidate's NaN is counted apart and leaves the bound alone (it would otherwise be
  // the top bucket: "anything finite passes").
  const std::string nan = nudgedRun(dir + "/ref", dir + "/nan", 1, std::numeric_limits<double>::quiet_NaN());
  const Calibration withNan = calibrate({{"nudged", dir + "/ref", cand}, {"nan", dir + "/ref", nan}}, tolerancesForMode("one-step"), 4, "one-step");
  for (const BufferCalibration& b : withNan.buffers)
    if (b.buffer == "particlePositions") {
      EXPECT_EQ(b.quantile, 4.0);
      EXPECT_EQ(b.nonFinite, 1u);
    }
  // The CLI: the same numbers in the table; a malformed pair is an error naming it.
  EXPECT_EQ(hairref::test::runCli("calibrate nudged:" + dir + "/ref:" + cand + " --out " + dir + "/cli.json", &out), 0) << out;
  EXPECT_NE(out.find("| particlePositions | vector | 4 |"), std::string::npos) << out;
  EXPECT_EQ(hairref::test::readFile(dir + "/cli.json"), calibrationJson(c));
  EXPECT_NE(hairref::test::runCli("calibrate " + dir + "/ref --out " + dir + "/x.json", &out), 0);
  EXPECT_NE(out.find("is not NAME:REFERENCE_RUN:CANDIDATE_RUN"), std::string::npos) << out;
}
