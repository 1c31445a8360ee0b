// The fast subset of the convergence studies (CI): small sizes, and the monotone trends
// the theory predicts.
#include <gtest/gtest.h>

#include "study/converge.h"
#include "test_util.h"

using namespace hairref;

namespace {
StudySpec fromFile(const std::string& name, std::vector<std::string> values) {
  StudySpec s = loadStudy(hairref::test::sourceDir() + "/data/studies/" + name + ".toml");
  s.values = std::move(values);
  return s;
}
void expectDecreasing(const StudyResult& r) {
  for (size_t i = 1; i < r.points.size(); ++i)
    EXPECT_LT(r.points[i].rms, r.points[i - 1].rms) << r.spec.name << " at " << r.points[i].value;
}
}  // namespace

TEST(Studies, ConstraintIterationsConvergeForEveryOrder) {
  for (const char* name : {"sim-iterations-even-odd", "sim-iterations-gauss-seidel", "sim-iterations-jacobi", "sim-iterations-xpbd"}) {
    StudySpec s = fromFile(name, {"4", "16", "64"});
    s.reference = {"sim.tolerance=1e-6"};
    s.fixed.push_back("assets.procedural.guides=40");
    StudyResult r = runStudy(s, "");
    ASSERT_EQ(r.points.size(), 3u);
    expectDecreasing(r);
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
