// The fast subset of the convergence studies (CI): small sizes, and the monotone trends
// the theory predicts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/buffer.h"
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
  s.minTimedRuns = 1;  // these tests assert errors and orders, not times
  return s;
}
void printOrder(const StudyResult& r) {
  std::cout << r.spec.name << ": order " << r.fit.order << " [" << r.fit.lo << ", " << r.fit.hi << "] over " << r.fit.levels
            << " levels, pairwise";
  for (double o : r.pairOrders) std::cout << " " << o;
  std::cout << "; " << r.check.why << "\n";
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

// The declared orders, checked as the full studies check them (orders.h: the fit over the
// levels' differences within 0.5 of the declared order, which rejects the neighbours), at
// CI size: the reference continues the values' ratio, so it is the fourth level.
TEST(Studies, TimeStepAtFixedSimulatedTimeConvergesAtFirstOrder) {
  StudyResult r = runStudy(small("sim-dt", {"0.1", "0.05", "0.025"}, {"sim.dt=0.0125"}), "");
  expectDecreasing(r);
  ASSERT_EQ(r.points.size(), 3u);
  EXPECT_EQ(r.points[0].frames, 4);  // 0.4 / 0.1
  EXPECT_EQ(r.points[2].frames, 16);
  printOrder(r);
  EXPECT_EQ(r.fit.levels, 3);
  EXPECT_TRUE(r.check.pass) << r.check.why;
  EXPECT_DOUBLE_EQ(r.referenceRatio, 2.0);
  // What the report reads back is what was measured.
  const std::string dir = hairref::test::tempDir("study_roundtrip");
  writeStudyOutputs(r, dir);
  EXPECT_EQ(studyMarkdown(readStudyJson(dir + "/sim-dt.json"), ""), studyMarkdown(r, ""));
}

TEST(Studies, GridResolutionsInWorldUnitsConvergeAtTheirDeclaredOrders) {
  StudyResult rd = runStudy(small("density-grid", {"16", "32", "64"}, {"interhair.grid=128"}), "");
  expectDecreasing(rd);
  printOrder(rd);
  EXPECT_EQ(rd.fit.levels, 3);
  EXPECT_TRUE(rd.check.pass) << rd.check.why;
  StudySpec w = small("wind-grid", {"8", "16", "32"}, {"wind.grid=64"});
  w.frames = 2;
  StudyResult rw = runStudy(w, "");
  expectDecreasing(rw);
  printOrder(rw);
  EXPECT_TRUE(rw.check.pass) << rw.check.why;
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
  w.minTimedRuns = 1;
  w.fixed.push_back("wind.grid=16");
  w.fixed.push_back("assets.procedural.guides=40");
  expectDecreasing(runStudy(w, ""));
  StudySpec px = fromFile("render-samples", {"1", "4", "8"});
  px.fixed = {"render.width=96", "render.height=72", "interpolate.strands_per_guide=8"};
  px.minTimedRuns = 1;
  StudyResult r = runStudy(px, "");
  expectDecreasing(r);
  ASSERT_EQ(r.reductions.size(), 2u);  // no order for sampling: the error's reduction per step
  EXPECT_GT(r.reductions[0], 1.0);
  EXPECT_TRUE(r.pairOrders.empty());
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

namespace {
std::vector<std::string> studyFiles() {
  std::vector<std::string> f;
  for (auto& e : std::filesystem::directory_iterator(hairref::test::sourceDir() + "/data/studies"))
    if (e.path().extension() == ".toml") f.push_back(e.path().string());
  std::sort(f.begin(), f.end());
  return f;
}
double number(const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  return end == v.c_str() ? std::nan("") : x;
}
// A synthetic study over a file's own values: u(h) = 1 + c_k h^p in 8 components (float64),
// the reference at its own value, so analyseStudy sees exactly a method of order p.
StudyResult synthetic(const StudySpec& spec, double p) {
  StudyResult r;
  r.spec = spec;
  const bool grows = number(spec.values[1]) > number(spec.values[0]);
  auto u = [&](double x) {
    const double h = grows ? 1 / x : x;
    std::vector<double> v;
    for (int k = 0; k < 8; ++k) v.push_back(1 + 0.2 * (k + 1) * std::pow(h, p));
    return v;
  };
  const bool scalar = spec.metric == "tessellation" || spec.metric.rfind("diag.", 0) == 0;
  double refX = std::nan("");
  for (auto& o : spec.reference)
    if (o.rfind(spec.parameter + "=", 0) == 0) refX = number(o.substr(spec.parameter.size() + 1));
  const std::vector<double> ref = scalar ? std::vector<double>{} : u(refX);
  std::vector<Buffer> levels;
  for (auto& v : spec.values) {
    StudyPoint pt;
    pt.value = v;
    pt.x = number(v);
    pt.seconds = pt.x;  // any positive time
    const std::vector<double> uv = u(pt.x);
    if (scalar) {
      pt.rms = pt.max = uv[0] - 1;  // the error against the exact answer
    } else {
      double ss = 0;
      for (size_t k = 0; k < uv.size(); ++k) {
        ss += (uv[k] - ref[k]) * (uv[k] - ref[k]);
        pt.max = std::max(pt.max, std::abs(uv[k] - ref[k]));
      }
      pt.rms = std::sqrt(ss / double(uv.size()));
      levels.push_back(makeFloatBuffer("u", "test", uv));
    }
    r.points.push_back(pt);
  }
  const Buffer refBuffer = makeFloatBuffer("u", "test", ref);
  analyseStudy(r, levels, scalar ? nullptr : &refBuffer);
  return r;
}
}  // namespace

// Each declared-order study's check, fed a synthetic method of the declared order over the
// study's own values and reference, passes; fed the neighbouring orders, it fails.
TEST(Studies, EachDeclaredOrderCheckFailsASyntheticSequenceOfTheWrongOrder) {
  int checked = 0;
  for (const std::string& f : studyFiles()) {
    const StudySpec s = loadStudy(f);
    if (s.declaredOrder <= 0) continue;
    ++checked;
    const StudyResult right = synthetic(s, s.declaredOrder);
    EXPECT_TRUE(right.check.pass) << s.name << ": " << right.check.why;
    EXPECT_NEAR(right.fit.order, s.declaredOrder, 1e-9) << s.name;  // an exact power law: rounding only
    if (s.declaredOrder > 1) {
      const StudyResult lower = synthetic(s, s.declaredOrder - 1);
      EXPECT_FALSE(lower.check.pass) << s.name << " accepts order " << s.declaredOrder - 1 << ": " << lower.check.why;
    }
    const StudyResult higher = synthetic(s, s.declaredOrder + 1);
    EXPECT_FALSE(higher.check.pass) << s.name << " accepts order " << s.declaredOrder + 1 << ": " << higher.check.why;
  }
  EXPECT_EQ(checked, 5);  // density-grid, sim-dt, tessellation x2, wind-grid
}

// Richardson's estimate of each level's own error, from the level differences alone, is the
// exact error against the limit (u = 1) for a method that is exactly of the fitted order.
TEST(Studies, RichardsonEstimatesEachLevelsErrorAgainstTheLimit) {
  int checked = 0;
  for (const std::string& f : studyFiles()) {
    const StudySpec s = loadStudy(f);
    const StudyResult r = synthetic(s, s.declaredOrder);
    if (s.declaredOrder <= 0 || r.fitSource != "levels") continue;
    ++checked;
    double c2 = 0;
    for (int k = 0; k < 8; ++k) c2 += 0.04 * (k + 1) * (k + 1) / 8;
    const bool grows = number(s.values[1]) > number(s.values[0]);
    for (const StudyPoint& p : r.points) {
      if (s.fitFrom > 0 && (grows ? p.x < s.fitFrom : p.x > s.fitFrom)) {  // before fit_from: not asymptotic, no estimate
        EXPECT_TRUE(std::isnan(p.estimated)) << s.name << " at " << p.value;
        continue;
      }
      const double exact = std::sqrt(c2) * std::pow(grows ? 1 / p.x : p.x, s.declaredOrder);
      EXPECT_NEAR(p.estimated, exact, 1e-6 * exact) << s.name << " at " << p.value;
    }
  }
  EXPECT_EQ(checked, 3);  // density-grid, sim-dt, wind-grid (tessellation is against the exact curve)
}

TEST(Studies, EveryNumericStudyDeclaresAnOrderOrSaysWhyNone) {
  for (const std::string& f : studyFiles()) {
    const StudySpec s = loadStudy(f);
    if (std::isnan(number(s.values[0]))) continue;  // named variants (float / double, on / off)
    EXPECT_TRUE(s.declaredOrder > 0 || !s.orderNote.empty()) << s.name << ": declare an order or say why none applies (order_note)";
  }
}

// docs/accuracy.md is what `hairref converge --report docs/accuracy` makes of the committed
// data: every number in it is derived again here from the JSON beside the plots.
TEST(Studies, AccuracyPageIsDerivedFromItsCommittedData) {
  const std::string dir = hairref::test::sourceDir() + "/docs/accuracy";
  std::vector<StudyResult> results;
  std::vector<std::string> jsons;
  for (auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".json") jsons.push_back(e.path().string());
  std::sort(jsons.begin(), jsons.end());
  for (auto& j : jsons) {
    results.push_back(readStudyJson(j));
    EXPECT_TRUE(std::filesystem::exists(j.substr(0, j.size() - 5) + ".csv")) << j;
  }
  EXPECT_EQ(results.size(), studyFiles().size()) << "every study file has its committed result";
  const std::string page = accuracyReport(results, "accuracy/");
  std::ifstream f(hairref::test::sourceDir() + "/docs/accuracy.md");
  const std::string doc((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(page, doc) << "docs/accuracy.md differs from its data: rewrite it with build/hairref converge --report docs/accuracy "
                          "> docs/accuracy.md (the report changed), or rerun bash scripts/run_studies.sh (a study changed)";
  for (size_t at = page.find("](accuracy/"); at != std::string::npos; at = page.find("](accuracy/", at + 1)) {
    const std::string img = page.substr(at + 2, page.find(')', at) - at - 2);
    EXPECT_TRUE(std::filesystem::exists(hairref::test::sourceDir() + "/docs/" + img)) << img;
  }
}

TEST(Studies, DistributedPointsAssembleToTheInProcessStudy) {
  // The executors' path (each point a task, then the merge) gives the in-process study's
  // errors, level differences and fitted order bit for bit.
  const StudySpec s = small("density-grid", {"8", "16", "32"}, {"interhair.grid=64"});
  const StudyResult local = runStudy(s, "");
  const std::string dir = hairref::test::tempDir("study-points");
  for (int i : {2, -1, 0, 1}) runStudyPoint(s, "", i, dir);  // any order, as an array's tasks finish
  const StudyResult merged = assembleStudy(s, dir);
  ASSERT_EQ(merged.points.size(), local.points.size());
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  for (size_t i = 0; i < local.points.size(); ++i) {
    EXPECT_EQ(merged.points[i].rms, local.points[i].rms) << i;
    EXPECT_EQ(merged.points[i].max, local.points[i].max) << i;
    EXPECT_TRUE(same(merged.points[i].toNext, local.points[i].toNext)) << i;
  }
  EXPECT_GT(local.fit.levels, 1);
  EXPECT_EQ(merged.fit.order, local.fit.order);
  EXPECT_EQ(merged.fit.levels, local.fit.levels);
  EXPECT_EQ(merged.floor, local.floor);
  // A point that did not finish is named, not silently left out.
  std::filesystem::remove(dir + "/density-grid.point_001.json");
  EXPECT_FALSE(studyPointDone(s, 1, dir));
  try {
    assembleStudy(s, dir);
    ADD_FAILURE() << "a missing point must throw";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("task 2 (interhair.grid = 16): hairref converge-task"), std::string::npos) << e.what();
  }
  EXPECT_THROW(runStudyPoint(s, "", 3, dir), std::exception);
  // A point written for another version of the study (here: another reference) is not done.
  StudySpec edited = s;
  edited.reference = {"interhair.grid=128"};
  EXPECT_TRUE(studyPointDone(s, 0, dir));
  EXPECT_TRUE(studyPointDone(edited, 0, dir));   // the values' points do not depend on the reference
  EXPECT_FALSE(studyPointDone(edited, -1, dir));  // the reference's does
  edited.fixed.push_back("interhair.blur_sigma=2.0");
  EXPECT_FALSE(studyPointDone(edited, 0, dir));
}

TEST(Studies, ConvergeWithTheLocalExecutorWritesTheSameOutputs) {
  // The CLI's --executor local: the reference and two points as child processes, then the
  // merge into --out; its JSON holds the in-process errors.
  const std::string dir = hairref::test::tempDir("study-executor");
  std::string study = hairref::test::readFile(hairref::test::sourceDir() + "/data/studies/density-grid.toml");
  auto replace = [&](const std::string& from, const std::string& to) {
    const size_t p = study.find(from);
    ASSERT_NE(p, std::string::npos) << from;
    study.replace(p, from.size(), to);
  };
  replace("scene = \"../scenes/default.toml\"", "scene = \"" + hairref::test::sourceDir() + "/data/scenes/default.toml\"");
  replace("values = [8, 16, 32, 64, 128]", "values = [8, 16]");
  replace("interhair.grid=256", "interhair.grid=32");
  replace("\"interpolate.strands_per_guide=1\"", "\"interpolate.strands_per_guide=1\", \"assets.procedural.guides=40\"");
  hairref::test::writeFile(dir + "/density-grid.toml", study);
  std::string log;
  ASSERT_EQ(hairref::test::runCli("converge " + dir + "/density-grid.toml --executor local --jobs 2 --out " + dir + "/out", &log), 0) << log;
  const StudyResult r = readStudyJson(dir + "/out/density-grid.json");
  StudySpec s = loadStudy(dir + "/density-grid.toml");
  s.minTimedRuns = 1;
  const StudyResult local = runStudy(s, "");
  ASSERT_EQ(r.points.size(), 2u);
  for (size_t i = 0; i < 2; ++i) EXPECT_EQ(r.points[i].rms, local.points[i].rms) << i;  // JSON keeps 17 digits
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/density-grid_error.png"));
  // Slurm's scripts: one array task per point plus the reference, the merge after them.
  ASSERT_EQ(hairref::test::runCli("converge " + dir + "/density-grid.toml --executor slurm --dry-run --out " + dir + "/s", &log), 0) << log;
  for (const char* want : {"--array=0-2 ", "converge-task", "--task \"$SLURM_ARRAY_TASK_ID\"", "--merge", "--dependency=afterok:$ARRAY"})
    EXPECT_NE(log.find(want), std::string::npos) << want << "\n" << log;
}

TEST(Studies, AnEnsembleIsTheMeanAndSpreadOfItsOneUlpMembers) {
  // A diag.* metric over 3 members: the point holds their mean and sample standard deviation,
  // the members being the single runs with sim.perturb_seed = 1, 2, 3, evaluated here by hand.
  const std::string dir = hairref::test::tempDir("study-ensemble");
  const std::string scene = hairref::test::sourceDir() + "/data/scenes/default.toml";
  auto write = [&](const std::string& extra) {
    hairref::test::writeFile(dir + "/e.toml", "[study]\nname = \"e\"\nscene = \"" + scene +
        "\"\nparameter = \"sim.iterations\"\nvalues = [2, 8]\nmetric = \"diag.max_rel_length_error\"\n"
        "also = [\"diag.kinetic_energy\"]\nframes = 6\norder_note = \"a test\"\n"
        "fixed = [\"assets.procedural.guides=30\", \"interpolate.strands_per_guide=1\"]\n" + extra);
    StudySpec s = loadStudy(dir + "/e.toml");
    s.minTimedRuns = 1;
    return s;
  };
  const StudyResult r = runStudy(write("ensemble = 3\n"), "");
  StudySpec one = write("");
  for (size_t v = 0; v < 2; ++v) {
    std::vector<double> m, e;
    for (int k = 1; k <= 3; ++k) {
      StudySpec sk = one;
      sk.fixed.push_back("sim.perturb_seed=" + std::to_string(k));
      sk.values = {one.values[v]};
      const StudyResult rk = runStudy(sk, "");
      m.push_back(rk.points[0].rms);
      e.push_back(rk.points[0].also[0]);
    }
    const double mean = (m[0] + m[1] + m[2]) / 3;
    double q = 0;
    for (double x : m) q += (x - mean) * (x - mean);
    EXPECT_EQ(r.points[v].rms, mean) << v;
    EXPECT_EQ(r.points[v].spread, std::sqrt(q / 2)) << v;
    EXPECT_EQ(r.points[v].also[0], (e[0] + e[1] + e[2]) / 3) << v;
    EXPECT_GT(r.points[v].spread, 0.0) << "members one ulp apart still differ after 6 frames";
  }
  // The spread survives the JSON and the page shows it; a buffer metric cannot be an ensemble.
  writeStudyOutputs(r, dir + "/out");
  const StudyResult back = readStudyJson(dir + "/out/e.json");
  EXPECT_EQ(back.points[1].spread, r.points[1].spread);
  EXPECT_EQ(back.points[1].alsoSpread, r.points[1].alsoSpread);
  EXPECT_NE(studyMarkdown(back, "").find(" ± "), std::string::npos);
  hairref::test::writeFile(dir + "/b.toml", "[study]\nname = \"b\"\nscene = \"" + scene +
      "\"\nparameter = \"sim.iterations\"\nvalues = [2]\nmetric = \"g_HairVertexPositions\"\nensemble = 4\n");
  try {
    loadStudy(dir + "/b.toml");
    ADD_FAILURE() << "an ensemble of a buffer metric must be refused";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("study.ensemble"), std::string::npos) << e.what();
  }
}
