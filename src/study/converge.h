#pragma once
// Convergence studies: sweep one scene key, measure the error of a buffer against a
// reference run (a converged solve, double precision, more samples) and the time per
// stage, and write CSV, JSON, a markdown table and PNG plots (error vs parameter, error vs
// time). Studies are TOML files under data/studies/ (docs/accuracy.md lists them):
//   [study] name, scene (relative to the study file), parameter, values, metric, reference
//   (overrides of the reference run), fixed (overrides of every run), frames, sim_only,
//   declared_order (0: none), fit_from (the parameter value from which the order is fitted:
//   coarser levels are shown but not yet asymptotic), order_note (why no order applies, when none is declared),
//   sdk_default, also (further diag.* metrics of the same runs, reported as extra columns),
//   ensemble (diag.* metrics: the mean and spread over N runs one ulp apart),
//   simulated_time (> 0: each run's frame count is round(simulated_time / sim.dt) of that
//   run, so a time-step sweep ends at one time), timed_stages (the stages the knob changes:
//   a point's time is theirs alone; absent: every stage that ran)
// Metrics: a buffer name (RMS/max difference against the reference run), "image",
// "shadow", "coverage" (the frame's float images), "diag.<field>" (a diagnostic of the
// last frame itself, e.g. diag.max_rel_length_error or diag.wind_rms_divergence), or "tessellation" (the tessellated
// polyline's midpoint distance to the exact curve of the simulated guides).
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "study/orders.h"

namespace hairref {

struct StudySpec {
  std::string path, name, title, scene, parameter, metric;
  std::vector<std::string> values;  // TOML values as written, e.g. "8" or "\"bspline\""
  std::vector<std::string> fixed, reference, also, timedStages;
  std::string orderNote;  // why no order applies (declared_order 0)
  int frames = 1;
  double simulatedTime = 0;
  bool simOnly = true;
  double declaredOrder = 0;
  double fitFrom = 0;  // 0: every level
  std::string sdkDefault;  // the SDK 11 value of the parameter, placed on the curve in the report
  // Timing: each point runs at least this often (3 when a run takes a second or more), then
  // until its median time is stable (docs/accuracy.md says the rule). Tests set 1.
  int minTimedRuns = 5;
  // diag.* metrics of chaotic runs: each point is the mean over this many runs whose starting
  // poses differ by one ulp per coordinate (sim.perturb_seed = 1..N), with their standard
  // deviation (StudyPoint::spread); only member 1 is timed. 1: a single run.
  int ensemble = 1;
};

StudySpec loadStudy(const std::string& path);

struct StudyPoint {
  std::string value;
  double x = 0;           // numeric value (NaN when not a number)
  double rms = 0, max = 0;
  double seconds = 0;     // median wall time of the timed stages over all frames
  double secondsLo = 0, secondsHi = 0;  // the quartiles of the timed runs (the spread)
  int timedRuns = 0;
  std::map<std::string, double> stageSeconds;  // every stage, of the median run
  // RMS difference to the next finer level (the reference when it continues the sequence),
  // which needs no reference: orders of declared-order buffer studies are fitted on it.
  double toNext = std::nan("");
  // Declared-order buffer studies: Richardson's estimate of this level's own error against
  // the converged answer, toNext * r^p / (r^p - 1) for the fitted order p and the ratio r to
  // the next level (or to the reference); it needs no converged reference. NaN otherwise.
  double estimated = std::nan("");
  bool belowFloor = false;  // the error is rounding (roundingFloor), left out of fits
  std::vector<double> also;  // the values of spec.also, in order
  // With spec.ensemble > 1: rms = max = the members' mean, spread = their sample standard
  // deviation; alsoSpread the same for each also (also holds the means). NaN otherwise.
  double spread = std::nan("");
  std::vector<double> alsoSpread;
  int frames = 0;
};

struct StudyResult {
  StudySpec spec;
  double referenceSeconds = 0;
  std::vector<StudyPoint> points;
  // Declared-order studies: the order fitted over the levels ("levels": on the differences
  // between consecutive levels, reference-free; "exact": on the errors against an exact
  // answer), the pairwise orders between consecutive levels, and the check of the
  // declared order. Other numeric studies: the error's reduction factor per step.
  OrderFit fit;
  std::string fitSource;
  std::vector<double> pairOrders, reductions;
  OrderCheck check;
  double referenceRatio = 0;  // how many times finer the reference's step is than the finest level's (0: not a level)
  double referenceError = std::nan("");  // Richardson's estimate of the reference's own RMS error
  double floor = 0;           // the rounding floor of the metric (0: none applies)
  double halvingCost = std::nan("");  // time factor to halve the error (orders.h)
  int knee = -1;  // index of the knee: from it on, every further step cuts the error by < 25%
  std::map<std::string, std::string> machine;  // cores, cpu, date, compiler of the run
};

StudyResult runStudy(const StudySpec& s, const std::string& assetsDir, const std::function<void(const std::string&)>& log = {});
// The same study as independent tasks (hairref converge --executor, docs/cluster.md): one
// point alone (index -1: the reference run; i: s.values[i]) writes DIR/<study>.point_NNN.json
// (or .reference.json) and, for buffer metrics, the metric buffer beside it as .npy;
// assembleStudy reads them back into what runStudy returns for the spec (the errors, orders
// and analysis bit for bit; the times are the tasks' own). A point is done when its result
// was written for this spec (a key of what it depends on); the merge names the missing
// ones by task index (0 the reference, I the value I-1) with the command that reruns each.
void runStudyPoint(const StudySpec& s, const std::string& assetsDir, int index, const std::string& dir);
bool studyPointDone(const StudySpec& s, int index, const std::string& dir);
StudyResult assembleStudy(const StudySpec& s, const std::string& dir, const std::function<void(const std::string&)>& log = {});
// The analysis runStudy ends with, over r.points (value, x, rms, max, seconds set): the
// rounding floor from the reference's magnitude (buffer metrics; null: none), the levels'
// differences (levels: each point's metric buffer, empty for scalar metrics), the order fit
// and its check or the reductions, the reference's Richardson error, the halving cost and
// the knee. Public so that tests can feed it sequences of a known order.
struct Buffer;
void analyseStudy(StudyResult& r, const std::vector<Buffer>& levels, const Buffer* reference);
// CSV, JSON, <name>.md and <name>_error.png / <name>_time.png into dir.
void writeStudyOutputs(const StudyResult& r, const std::string& dir);
// A result as writeStudyOutputs wrote it (its JSON): everything the report prints.
StudyResult readStudyJson(const std::string& path);
std::string studyMarkdown(const StudyResult& r, const std::string& imagePrefix);
// docs/accuracy.md from the results (scripts/run_studies.sh): the summary (knees, SDK
// defaults, the price of halving the error, orders) and each stage's sections.
std::string accuracyReport(const std::vector<StudyResult>& results, const std::string& imagePrefix);

// A log-log line plot with markers (x > 0, y > 0), written as PNG; the points at indices
// `sdk` (the SDK 11 default) and `knee` get rings (-1: none).
void writeLogLogPlot(const std::string& path, const std::string& xLabel, const std::string& yLabel, const std::vector<double>& x,
                     const std::vector<double>& y, int sdk = -1, int knee = -1);

}  // namespace hairref
