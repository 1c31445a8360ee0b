// The fast subset of the convergence studies (CI): small sizes, and the monotone trends
// the theory predicts.
#include <gtest/gtest.h>

#include <iostream>

#include "study/converge.h"
#include "test_util.h"

using namespace hairref;

namespace {
StudySpec fromFile(const std::string& name, std::vector<std::string> values) {
  StudySpec s = loadStudy(hairref::test::sourceDir() + "/data/studies/" + name + ".toml");
  s.values = std::move(values);
  return s;
}
// A study file at CI size: the given values, a cheaper reference where given, 40 guides.
StudySpec small(const std::string& name, std::vector<std::string> values, std::vector<std::string> reference = {}) {
  StudySpec s = fromFile(name, std::move(values));
  if (!reference.empty()) s.reference = std::move(reference);
  s.fixed.push_back("assets.procedural.guides=40");
  return s;
}
void printOrders(const StudyResult& r) {
  std::cout << r.spec.name << " observed orders:";
  for (double o : r.observedOrders) std::cout << " " << o;
  std::cout << "\n";
}
void expectDecreasing(const StudyResult& r) {
  for (size_t i = 1; i < r.points.size(); ++i)
    EXPECT_LT(r.points[i].rms, r.points[i - 1].rms) << r.spec.name << " at " << r.points[i].value;
}
}  // namespace

TEST(Studies, ConstraintIterationsConvergeForEveryOrder) {
  for (const char* name : {"sim-iterations-even-odd", "sim-iterations-gauss-seidel", "sim-iterations-jacobi", "sim-iterations-xpbd"}) {
    // A looser solve than the files' 1e-7 for speed; XPBD keeps its 1024-iteration reference
    // (a compliant chain never reaches a length tolerance).
    StudySpec s = small(name, {"4", "16", "64"}, std::string(name) == "sim-iterations-xpbd" ? std::vector<std::string>{} : std::vector<std::string>{"sim.tolerance=1e-6"});
    StudyResult r = runStudy(s, "");
    ASSERT_EQ(r.points.size(), 3u);
    expectDecreasing(r);
  }
}

TEST(Studies, LengthResidualReportedAlongsideFallsWithIterations) {
  StudySpec s = small("sim-iterations-even-odd", {"4", "16", "64"}, {"sim.tolerance=1e-6"});
  ASSERT_EQ(s.also.front(), "diag.max_rel_length_error");
  StudyResult r = runStudy(s, "");
  for (size_t i = 1; i < r.points.size(); ++i) EXPECT_LT(r.points[i].also[0], r.points[i - 1].also[0]);
}

TEST(Studies, TimeStepAtFixedSimulatedTimeConvergesAtFirstOrder) {
  StudyResult r = runStudy(small("sim-dt", {"0.1", "0.05", "0.025"}, {"sim.dt=0.00625"}), "");
  expectDecreasing(r);
  ASSERT_EQ(r.points.size(), 3u);
  EXPECT_EQ(r.points[0].frames, 4);  // 0.4 / 0.1
  EXPECT_EQ(r.points[2].frames, 16);
  ASSERT_EQ(r.observedOrders.size(), 2u);
  printOrders(r);
  // Declared order 1; measured 0.94 and 1.08 here (40 guides, reference at dt / 4 of the
  // finest run). The bounds leave room for the reference's own error at this small size.
  for (double o : r.observedOrders) {
    EXPECT_GT(o, 0.5);
    EXPECT_LT(o, 1.5);
  }
}

TEST(Studies, GridResolutionsInWorldUnitsConverge) {
  StudyResult rd = runStudy(small("density-grid", {"8", "16", "32"}, {"interhair.grid=64"}), "");
  expectDecreasing(rd);
  ASSERT_EQ(rd.observedOrders.size(), 2u);
  printOrders(rd);
  EXPECT_GT(rd.observedOrders.back(), 1.5);  // declared 2; measured 1.91 here, 1.66 (16 -> 32) at full size
  StudySpec w = small("wind-grid", {"8", "16"}, {"wind.grid=32"});
  w.frames = 2;
  expectDecreasing(runStudy(w, ""));
}

TEST(Studies, Float32ErrorOfEachStageIsAtRoundingLevel) {
  for (const char* name : {"precision-density", "precision-wind", "precision-tessellate", "precision-interpolate"}) {
    StudyResult r = runStudy(small(name, {"\"float\"", "\"double\""}), "");
    ASSERT_EQ(r.points.size(), 2u);
    EXPECT_GT(r.points[0].max, 0.0) << name;   // float and double really differ
    EXPECT_LT(r.points[0].max, 1e-5) << name;  // by rounding only (magnitudes are O(1)-O(10))
    EXPECT_EQ(r.points[1].max, 0.0) << name;   // the double run is the reference itself
  }
}

TEST(Studies, JacobiSweepsApproachTheConvergedPressureAndSamplesTheSixteenSampleImage) {
  StudySpec w = fromFile("wind-jacobi", {"2", "8", "32"});
  w.fixed.push_back("wind.grid=16");
  w.fixed.push_back("assets.procedural.guides=40");
  expectDecreasing(runStudy(w, ""));
  StudySpec px = fromFile("render-samples", {"1", "4", "8"});
  px.fixed = {"render.width=96", "render.height=72", "interpolate.strands_per_guide=8"};
  StudyResult r = runStudy(px, "");
  expectDecreasing(r);
  EXPECT_EQ(r.observedOrders.size(), 1u);  // only 4 -> 8 doubles
}

TEST(Studies, StudyFilesAreValidatedWithPositions) {
  std::string dir = hairref::test::tempDir("study_bad");
  hairref::test::writeFile(dir + "/bad.toml", "[study]\nname = \"x\"\nscene = \"s.toml\"\nparameter = \"sim.dt\"\nmetric = \"m\"\nvalues = [1]\nbogus = 3\n");
  try {
    loadStudy(dir + "/bad.toml");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:7:9"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("study.bogus"), std::string::npos) << e.what();
  }
}
