#pragma once
// Convergence studies: sweep one scene key, measure the error of a buffer against a
// reference run (a converged solve, double precision, more samples) and the time per
// stage, and write CSV, JSON, a markdown table and PNG plots (error vs parameter, error vs
// time). Studies are TOML files under data/studies/ (docs/accuracy.md lists them):
//   [study] name, scene (relative to the study file), parameter, values, metric, reference
//   (overrides of the reference run), fixed (overrides of every run), frames, sim_only,
//   declared_order (0: none), sdk_default, also (further diag.* metrics of the same runs,
//   reported as extra columns), simulated_time (> 0: each run's frame count is
//   round(simulated_time / sim.dt) of that run, so a time-step sweep ends at one time)
// Metrics: a buffer name (RMS/max difference against the reference run), "image",
// "shadow", "coverage" (the frame's float images), "diag.<field>" (a diagnostic of the
// last frame itself, e.g. diag.max_rel_length_error or diag.wind_rms_divergence), or "tessellation" (the tessellated
// polyline's midpoint distance to the exact curve of the simulated guides).
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace hairref {

struct StudySpec {
  std::string path, name, title, scene, parameter, metric;
  std::vector<std::string> values;  // TOML values as written, e.g. "8" or "\"bspline\""
  std::vector<std::string> fixed, reference, also;
  int frames = 1;
  double simulatedTime = 0;
  bool simOnly = true;
  double declaredOrder = 0;
  std::string sdkDefault;  // the SDK 11 value of the parameter, placed on the curve in the report
};

StudySpec loadStudy(const std::string& path);

struct StudyPoint {
  std::string value;
  double x = 0;           // numeric value (NaN when not a number)
  double rms = 0, max = 0;
  double seconds = 0;     // wall time of the measured stages over all frames
  std::map<std::string, double> stageSeconds;
  std::vector<double> also;  // the values of spec.also, in order
  int frames = 0;
};

struct StudyResult {
  StudySpec spec;
  double referenceSeconds = 0;
  std::vector<StudyPoint> points;
  std::vector<double> observedOrders;  // log2(e(a) / e(b)) between consecutive values where b = 2a or a = 2b
  int knee = -1;                       // index of the knee: past it, doubling the time buys < 25% error
};

StudyResult runStudy(const StudySpec& s, const std::string& assetsDir, const std::function<void(const std::string&)>& log = {});
// CSV, JSON, <name>.md and <name>_error.png / <name>_time.png into dir.
void writeStudyOutputs(const StudyResult& r, const std::string& dir);
std::string studyMarkdown(const StudyResult& r, const std::string& imagePrefix);

// A log-log line plot with markers (x > 0, y > 0), written as PNG.
void writeLogLogPlot(const std::string& path, const std::string& xLabel, const std::vector<double>& x, const std::vector<double>& y);

}  // namespace hairref
