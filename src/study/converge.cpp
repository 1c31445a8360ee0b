#include "study/converge.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <thread>
#include <tuple>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include <stb_easy_font.h>
#pragma GCC diagnostic pop

#include "hairref/build_info.h"
#include "core/error.h"
#include "core/sha256.h"
#include "core/timing.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "io/text.h"
#include "oracle/diff.h"
#include "geom/geom.h"
#include "pipeline/pipeline.h"

namespace fs = std::filesystem;

namespace hairref {

namespace {
// The shortest text that reads back as the same double (0.1, not 0.10000000000000001).
std::string shortestText(double v) {
  char b[32];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}
}  // namespace

StudySpec loadStudy(const std::string& path) {
  toml::table t;
  try {
    t = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    fail(path, cat(e.source().begin.line, ":", e.source().begin.column), cat("TOML syntax: ", e.description()));
  }
  const toml::table* st = t["study"].as_table();
  if (!st) fail(path, "", "a study needs a [study] table");
  StudySpec s;
  s.path = path;
  auto str = [&](const char* k, bool required) {
    auto v = (*st)[k].value<std::string>();
    if (!v && required) fail(path, "study", cat("key 'study.", k, "' (a string) is required"));
    return v.value_or("");
  };
  auto list = [&](const char* k) {
    std::vector<std::string> out;
    if (const toml::array* a = (*st)[k].as_array())
      for (auto& e : *a) {
        if (e.is_string()) out.push_back(e.value<std::string>().value());
        else fail(path, "study", cat("key 'study.", k, "': expected strings"));
      }
    return out;
  };
  s.name = str("name", true);
  s.title = str("title", false);
  s.scene = (fs::path(path).parent_path() / str("scene", true)).lexically_normal().string();
  s.parameter = str("parameter", true);
  s.metric = str("metric", true);
  s.fixed = list("fixed");
  s.reference = list("reference");
  s.also = list("also");
  s.timedStages = list("timed_stages");
  s.orderNote = str("order_note", false);
  for (auto& a : s.also)
    if (a.rfind("diag.", 0) != 0) fail(path, "study.also", cat("'", a, "': only diag.* metrics can be reported alongside"));
  s.simulatedTime = (*st)["simulated_time"].value<double>().value_or(0.0);
  if (s.simulatedTime < 0) fail(path, "study.simulated_time", "must be positive (or absent)");
  s.frames = int((*st)["frames"].value<int64_t>().value_or(1));
  s.simOnly = (*st)["sim_only"].value<bool>().value_or(true);
  s.declaredOrder = (*st)["declared_order"].value<double>().value_or(0.0);
  s.fitFrom = (*st)["fit_from"].value<double>().value_or(0.0);
  s.ensemble = int((*st)["ensemble"].value<int64_t>().value_or(1));
  if (s.ensemble < 1 || s.ensemble > 1000) fail(path, "study.ensemble", "must be 1 (a single run) to 1000");
  if (s.ensemble > 1 && s.metric.rfind("diag.", 0) != 0)
    fail(path, "study.ensemble", cat("needs a diag.* metric (a statistic of each run), not '", s.metric,
                                     "': a pointwise error against a reference is what chaos spoils"));
  const toml::node_view<const toml::node> sdk = (*st)["sdk_default"];
  if (sdk.is_integer()) s.sdkDefault = std::to_string(sdk.value<int64_t>().value());
  else if (sdk.is_floating_point()) s.sdkDefault = shortestText(sdk.value<double>().value());
  else if (auto d2 = sdk.value<std::string>()) s.sdkDefault = "\"" + *d2 + "\"";
  const toml::array* vals = (*st)["values"].as_array();
  if (!vals || vals->empty()) fail(path, "study", "key 'study.values' (a non-empty array) is required");
  for (auto& v : *vals) {
    std::ostringstream os;
    if (v.is_string()) os << '"' << v.value<std::string>().value() << '"';
    else if (v.is_integer()) os << v.value<int64_t>().value();
    else if (v.is_floating_point()) os << shortestText(v.value<double>().value());
    else if (v.is_boolean()) os << (v.value<bool>().value() ? "true" : "false");
    else fail(path, "study", "values must be strings, numbers or booleans");
    s.values.push_back(os.str());
  }
  for (auto&& [k, v] : *st) {
    static const std::vector<std::string> known{"name", "title", "scene", "parameter", "metric", "fixed", "reference", "frames", "sim_only", "declared_order", "values", "sdk_default", "also", "simulated_time", "timed_stages", "order_note", "fit_from", "ensemble"};
    if (std::find(known.begin(), known.end(), std::string(k.str())) == known.end())
      fail(path, cat(v.source().begin.line, ":", v.source().begin.column), cat("key 'study.", k.str(), "': unknown key"));
  }
  return s;
}

namespace {
struct Run {
  Buffer metric;
  double scalar = std::numeric_limits<double>::quiet_NaN();  // diag.* and tessellation metrics
  double seconds = 0;  // the timed stages' (spec.timedStages; all when empty)
  std::map<std::string, double> stages;
  std::vector<double> also;
  int frames = 0;
};

double diagnostic(const FrameOutput& f, const std::string& name, const std::string& where) {
  const SimDiagnostics& d = f.sim;
  if (name == "wind_rms_divergence") return f.wind.rmsDivergence;
  if (name == "wind_max_divergence") return f.wind.maxDivergence;
  if (name == "wind_pressure_residual") return f.wind.pressureResidual;
  if (name == "wind_pressure_iterations") return f.wind.pressureIterations;
  if (name == "max_rel_length_error") return d.maxRelLengthError;
  if (name == "rms_rel_length_error") return d.rmsRelLengthError;
  if (name == "max_angle_error") return d.maxAngleError;
  if (name == "max_penetration") return d.maxPenetration;
  if (name == "kinetic_energy") return d.kineticEnergy;
  fail(where, "study.metric", "unknown diagnostic '" + name + "' (max_rel_length_error, rms_rel_length_error, max_angle_error, max_penetration, kinetic_energy, "
       "wind_rms_divergence, wind_max_divergence, wind_pressure_residual, wind_pressure_iterations)");
}

// A timing that repeats until its median is stable: at least `minRuns` runs (3 when a run
// takes a second or more), then more until the median of all runs differs from the median
// without the last two by at most 2%, stopping at 25 runs or 20 s of runs. Runs are
// deterministic, so only the time varies; single short runs carry cache, page-fault and
// scheduling noise of tens of percent.
struct Timing {
  double median = 0, lo = 0, hi = 0;
  int runs = 0;
  size_t medianRun = 0;  // index of the run nearest the median (its stage times are reported)
};
double medianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
// `first`: the time of a run already made (it counts as the first).
Timing repeatUntilStable(const std::function<double()>& once, int minRuns, std::optional<double> first = std::nullopt) {
  std::vector<double> t{first ? *first : once()};
  const int least = t[0] >= 1.0 ? std::min(3, minRuns) : minRuns;
  double total = t[0];
  while (int(t.size()) < 25 && (int(t.size()) < least || total < 20.0)) {
    if (int(t.size()) >= least && t.size() >= 3) {
      const double all = medianOf(t), before = medianOf(std::vector<double>(t.begin(), t.end() - 2));
      if (std::abs(all - before) <= 0.02 * all) break;
    }
    t.push_back(once());
    total += t.back();
  }
  Timing r;
  r.runs = int(t.size());
  r.median = medianOf(t);
  std::vector<double> sorted = t;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  r.lo = sorted[(n - 1) / 4];
  r.hi = sorted[n - 1 - (n - 1) / 4];
  for (size_t i = 1; i < n; ++i)
    if (std::abs(t[i] - r.median) < std::abs(t[r.medianRun] - r.median)) r.medianRun = i;
  return r;
}

// Max distance between each tessellated segment's midpoint and the exact curve there, with
// the time of the tessellation itself (all guides in one call, as the pipeline makes it).
double tessellationError(const Scene& sc, const Buffer& guides, const std::vector<uint32_t>& off, int minRuns, Timing* time) {
  const std::vector<Vec4f> g(guides.as<Vec4f>(), guides.as<Vec4f>() + guides.count);
  TessellatedGuides<float> t;
  *time = repeatUntilStable([&] {
    Stopwatch sw;
    tessellate(sc.tessellate, g, off, &t, nullptr);
    return sw.seconds();
  }, minRuns);
  double e = 0;
  const int S = sc.tessellate.segments;
  for (size_t s = 0; s + 1 < off.size(); ++s) {
    std::vector<Vec3d> ctrl;
    for (uint32_t i = off[s]; i < off[s + 1]; ++i) ctrl.push_back(Vec3d(g[i].xyz()));
    for (size_t k = 0; k + 1 < ctrl.size(); ++k)
      for (int j = 0; j < S; ++j) {
        Vec3d exact;
        evaluateCurve(sc.tessellate, ctrl, double(k) + (j + 0.5) / S, &exact, nullptr);
        const size_t i = t.offsets[s] + k * size_t(S) + size_t(j);
        e = std::max(e, length((Vec3d(t.pos[i].xyz()) + Vec3d(t.pos[i + 1].xyz())) * 0.5 - exact));
      }
  }
  return e;
}

// One run of the study's scene with `extra` overrides; the tessellation metric times its
// own tessellation (repeated inside) and reports it as the run's only stage.
Run runOnce(const StudySpec& s, const std::string& assets, const std::vector<std::string>& extra, Timing* tessTime) {
  SceneOverrides ov;
  ov.assetsDir = assets;
  ov.frames = uint32_t(s.frames);
  ov.set = s.fixed;
  for (auto& e : extra) ov.set.push_back(e);
  Scene sc = loadScene(s.scene, ov);
  if (s.simulatedTime > 0) {
    const double steps = s.simulatedTime / sc.sim.integrate.dt;
    if (!(steps >= 0.5 && steps <= 1e6)) fail(s.path, "study.simulated_time", cat(s.simulatedTime, " / sim.dt ", sc.sim.integrate.dt, " is not a usable frame count"));
    sc.frames = uint32_t(std::lround(steps));
  }
  Pipeline p(sc, loadSceneAssets(sc));
  const bool imageMetric = s.metric == "image" || s.metric == "shadow" || s.metric == "coverage";
  const bool diagMetric = s.metric.rfind("diag.", 0) == 0, tessMetric = s.metric == "tessellation";
  if (tessMetric) p.selectDumps({"g_HairVertexPositions", "g_StrandOffsets"});
  else if (imageMetric || diagMetric) p.selectDumps({"none"});
  else p.selectDumps({s.metric});
  FrameOutput f;
  for (uint32_t fr = 0; fr < sc.frames; ++fr) f = p.runFrame(fr, s.simOnly && !imageMetric);
  Run r;
  r.frames = int(sc.frames);
  for (auto& a : s.also) r.also.push_back(diagnostic(f, a.substr(5), s.path));
  for (auto& t : p.stageTimes()) r.stages[t.stage] = t.seconds;
  if (imageMetric) {
    const ImageF& im = f.image;
    if (s.metric == "image") {
      std::vector<Vec3f> px(im.rgb.size() / 3);
      for (size_t i = 0; i < px.size(); ++i) px[i] = Vec3f(im.rgb[3 * i], im.rgb[3 * i + 1], im.rgb[3 * i + 2]);
      r.metric = makeRawBuffer("image", "render", Layout::single("rgb", Format::R32G32B32_FLOAT), px);
    } else {
      r.metric = makeFloatBuffer(s.metric, "render", s.metric == "shadow" ? im.shadow : im.coverage);
    }
  } else if (diagMetric) {
    r.scalar = diagnostic(f, s.metric.substr(5), s.path);
  } else if (tessMetric) {
    const Buffer *pos = nullptr, *off = nullptr;
    for (auto& b : f.buffers) {
      if (b.name == "g_HairVertexPositions") pos = &b;
      if (b.name == "g_StrandOffsets") off = &b;
    }
    if (!pos || !off || pos->layout.fields[0].format != Format::R32G32B32A32_FLOAT)
      fail(s.path, "study.metric", "the tessellation metric needs float guide positions");
    std::vector<uint32_t> o(off->as<uint32_t>(), off->as<uint32_t>() + off->count);
    Timing t;
    r.scalar = tessellationError(sc, *pos, o, s.minTimedRuns, &t);
    r.stages = {{"geom.tessellate", t.median}};
    if (tessTime) *tessTime = t;
  } else {
    for (auto& b : f.buffers)
      if (b.name == s.metric) r.metric = b;
    if (r.metric.name.empty()) fail(s.path, "study.metric", "the scene produced no buffer '" + s.metric + "'");
  }
  if (s.timedStages.empty() || tessMetric) {
    for (auto& [st, sec] : r.stages) r.seconds += sec;
  } else {
    for (auto& st : s.timedStages) {
      auto it = r.stages.find(st);
      if (it == r.stages.end()) {
        std::string ran;
        for (auto& [k, v] : r.stages) ran += (ran.empty() ? "" : ", ") + k;
        fail(s.path, "study.timed_stages", cat("stage '", st, "' did not run (stages: ", ran, ")"));
      }
      r.seconds += it->second;
    }
  }
  return r;
}

// A point: the metric of the first run, the time repeated until stable (timed = false: one
// run, as for the reference, whose time is for orientation only).
Run timedRun(const StudySpec& s, const std::string& assets, const std::vector<std::string>& extra, bool timed, Timing* timing) {
  Timing tess;
  Run first = runOnce(s, assets, extra, &tess);
  Timing t;
  t.median = t.lo = t.hi = first.seconds;
  t.runs = 1;
  if (s.metric == "tessellation") {
    t = tess;  // repeated inside, on the stage alone
  } else if (timed) {
    std::vector<Run> runs{first};
    t = repeatUntilStable([&] {
      runs.push_back(runOnce(s, assets, extra, nullptr));
      return runs.back().seconds;
    }, s.minTimedRuns, first.seconds);
    first.stages = runs[t.medianRun].stages;
    first.seconds = t.median;
  }
  if (timing) *timing = t;
  return first;
}

// The larger RMS and max absolute difference over the fields of b against a (one diff).
std::pair<double, double> difference(const Buffer& a, const Buffer& b, const StudySpec& s, const std::string& where) {
  BufferDiff d = diffBuffers(a, b, defaultTolerances().at("*"));
  if (d.verdict == Verdict::kUnusable) fail(s.path, where, "the metric buffer changed size: " + d.message);
  double rms = 0, max = 0;
  for (auto& fd : d.fields) {
    rms = std::max(rms, fd.rms);
    max = std::max(max, fd.maxAbs);
  }
  return {rms, max};
}

// The largest finite magnitude in a buffer of float32 or float64 fields only, and that
// format's unit roundoff (0, 0 for other layouts: no floor).
std::pair<double, double> magnitudeAndEpsilon(const Buffer& b) {
  auto is32 = [](Format f) { return f == Format::R32_FLOAT || f == Format::R32G32_FLOAT || f == Format::R32G32B32_FLOAT || f == Format::R32G32B32A32_FLOAT; };
  auto is64 = [](Format f) { return f == Format::X_R64_FLOAT || f == Format::X_R64G64B64_FLOAT || f == Format::X_R64G64B64A64_FLOAT; };
  if (b.layout.fields.empty()) return {0, 0};
  const bool f32 = std::all_of(b.layout.fields.begin(), b.layout.fields.end(), [&](const Field& f) { return is32(f.format); });
  const bool f64 = std::all_of(b.layout.fields.begin(), b.layout.fields.end(), [&](const Field& f) { return is64(f.format); });
  if (!f32 && !f64) return {0, 0};
  double m = 0;
  const size_t n = b.bytes() / (f32 ? 4 : 8);
  for (size_t i = 0; i < n; ++i) {
    const double v = f32 ? double(b.as<float>()[i]) : b.as<double>()[i];
    if (std::isfinite(v)) m = std::max(m, std::abs(v));
  }
  return {m, f32 ? std::ldexp(1.0, -24) : std::ldexp(1.0, -53)};
}

// The numeric value of `key=` among scene overrides (NaN when absent or not a number).
double overrideValue(const std::vector<std::string>& set, const std::string& key) {
  for (auto& o : set)
    if (o.rfind(key + "=", 0) == 0) {
      char* end = nullptr;
      const std::string v = o.substr(key.size() + 1);
      const double x = std::strtod(v.c_str(), &end);
      if (end != v.c_str()) return x;
    }
  return std::numeric_limits<double>::quiet_NaN();
}

// Whether two ratios are the same (within rounding of the values they come from).
bool sameRatio(double a, double b) { return std::abs(a - b) <= 1e-9 * std::abs(b); }

std::map<std::string, std::string> machineInfo() {
  std::map<std::string, std::string> m;
  m["cores"] = std::to_string(std::thread::hardware_concurrency());
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string line; std::getline(cpu, line);)
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      m["cpu"] = line.substr(line.find(':') + 2);
      break;
    }
  const std::time_t now = std::time(nullptr);
  char d[16];
  std::strftime(d, sizeof d, "%Y-%m-%d", std::gmtime(&now));
  m["date"] = d;
  m["compiler"] = build::kCompilerId;
  return m;
}

}  // namespace

namespace {

// A number from JSON, NaN where the writer stored null (NaN and infinities).
double jnum(const nlohmann::json& j, const char* k) {
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : std::numeric_limits<double>::quiet_NaN();
}

bool isScalarMetric(const StudySpec& s) { return s.metric.rfind("diag.", 0) == 0 || s.metric == "tessellation"; }

// One point's run: index -1 the reference (untimed), i >= 0 the value s.values[i].
struct PointRun {
  Run run;
  Timing timing;
  double spread = std::numeric_limits<double>::quiet_NaN();  // ensembles: the members' standard deviations
  std::vector<double> alsoSpread;
};
// Mean and sample standard deviation.
std::pair<double, double> meanAndSpread(const std::vector<double>& v) {
  double m = 0, q = 0;
  for (double x : v) m += x;
  m /= double(v.size());
  for (double x : v) q += (x - m) * (x - m);
  return {m, v.size() > 1 ? std::sqrt(q / double(v.size() - 1)) : 0.0};
}
PointRun runPoint(const StudySpec& s, const std::string& assets, int index) {
  PointRun p;
  if (index < 0) {
    p.run = timedRun(s, assets, s.reference, false, nullptr);
    p.timing.median = p.run.seconds;
    return p;
  }
  auto member = [&](int k) {
    std::vector<std::string> at{s.parameter + "=" + s.values[size_t(index)]};
    if (s.ensemble > 1) at.push_back(cat("sim.perturb_seed=", k));
    return at;
  };
  p.run = timedRun(s, assets, member(1), true, &p.timing);
  if (s.ensemble > 1) {
    std::vector<double> metric{p.run.scalar};
    std::vector<std::vector<double>> also(s.also.size());
    for (size_t j = 0; j < s.also.size(); ++j) also[j].push_back(p.run.also[j]);
    for (int k = 2; k <= s.ensemble; ++k) {
      const Run r = timedRun(s, assets, member(k), false, nullptr);
      metric.push_back(r.scalar);
      for (size_t j = 0; j < s.also.size(); ++j) also[j].push_back(r.also[j]);
    }
    std::tie(p.run.scalar, p.spread) = meanAndSpread(metric);
    p.alsoSpread.resize(s.also.size());
    for (size_t j = 0; j < s.also.size(); ++j) std::tie(p.run.also[j], p.alsoSpread[j]) = meanAndSpread(also[j]);
  }
  return p;
}

// The result from the reference and the points' runs: errors against the reference, then
// the analysis. Shared by the in-process study and the merge of distributed points.
StudyResult assemble(const StudySpec& s, PointRun ref, std::vector<PointRun> runs, const std::function<void(const std::string&)>& log) {
  StudyResult res;
  res.spec = s;
  res.machine = machineInfo();
  const bool scalar = isScalarMetric(s);
  res.referenceSeconds = ref.run.seconds;
  std::vector<Buffer> levels;
  for (size_t i = 0; i < runs.size(); ++i) {
    Run& r = runs[i].run;
    const Timing& t = runs[i].timing;
    const std::string& v = s.values[i];
    StudyPoint pt;
    if (scalar) {
      pt.rms = pt.max = r.scalar;
    } else {
      std::tie(pt.rms, pt.max) = difference(ref.run.metric, r.metric, s, v);
      levels.push_back(std::move(r.metric));
    }
    pt.value = v;
    char* end = nullptr;
    pt.x = std::strtod(v.c_str(), &end);
    if (end == v.c_str()) pt.x = std::numeric_limits<double>::quiet_NaN();
    pt.seconds = t.median;
    pt.secondsLo = t.lo;
    pt.secondsHi = t.hi;
    pt.timedRuns = t.runs;
    pt.stageSeconds = r.stages;
    pt.also = r.also;
    pt.spread = runs[i].spread;
    pt.alsoSpread = runs[i].alsoSpread;
    pt.frames = r.frames;
    res.points.push_back(pt);
    if (log) log(cat(s.name, ": ", s.parameter, " = ", v, "  rms ", pt.rms, "  max ", pt.max, "  ", t.median, " s (", t.runs, " runs)"));
  }
  analyseStudy(res, levels, scalar ? nullptr : &ref.run.metric);
  return res;
}

// What a point's result depends on: a point written for another spec (edited values,
// reference, fixed keys...), another scene file's text or another build is not this one's,
// and is rerun.
std::string pointKey(const StudySpec& s, int index) {
  const std::string sceneText = readWholeFile(s.scene);
  nlohmann::json k = {{"scene", s.scene},   {"scene_sha256", sha256Hex(sceneText.data(), sceneText.size())},
                      {"build", cat(build::kVersion, " ", build::kCompilerId, " ", build::kFlags)},
                      {"parameter", s.parameter}, {"metric", s.metric},     {"fixed", s.fixed},
                      {"frames", s.frames}, {"sim_only", s.simOnly},    {"also", s.also},         {"ensemble", s.ensemble},
                      {"simulated_time", s.simulatedTime},              {"timed_stages", s.timedStages}};
  if (index < 0) k["reference"] = s.reference;
  else k["value"] = s.values[size_t(index)];
  const std::string text = k.dump();
  return sha256Hex(text.data(), text.size());
}

std::string pointStem(const std::string& dir, const StudySpec& s, int index) {
  char name[32];
  if (index < 0) std::snprintf(name, sizeof name, "reference");
  else std::snprintf(name, sizeof name, "point_%03d", index);
  return (fs::path(dir) / (s.name + "." + name)).string();
}

}  // namespace

StudyResult runStudy(const StudySpec& s, const std::string& assets, const std::function<void(const std::string&)>& log) {
  PointRun ref;
  if (!isScalarMetric(s)) ref = runPoint(s, assets, -1);
  if (log) log(cat(s.name, ": reference ", ref.run.seconds, " s"));
  std::vector<PointRun> runs;
  for (size_t i = 0; i < s.values.size(); ++i) {
    runs.push_back(runPoint(s, assets, int(i)));
    if (log) log(cat(s.name, ": ", s.parameter, " = ", s.values[i], " ran (", runs.back().timing.median, " s, ", runs.back().timing.runs, " runs)"));
  }
  return assemble(s, std::move(ref), std::move(runs), log);
}

void runStudyPoint(const StudySpec& s, const std::string& assets, int index, const std::string& dir) {
  if (index < -1 || index >= int(s.values.size()))
    throw Error(cat(s.path, ": study task ", index + 1, " does not exist (0 is the reference, 1..", s.values.size(), " the values)"));
  PointRun p;
  if (index >= 0 || !isScalarMetric(s)) p = runPoint(s, assets, index);
  fs::create_directories(dir);
  const std::string stem = pointStem(dir, s, index);
  if (!isScalarMetric(s)) writeNpy(stem + ".npy", p.run.metric);
  nlohmann::json j = {{"study", s.name},          {"index", index},          {"key", pointKey(s, index)},          {"scalar", p.run.scalar},
                      {"seconds", p.run.seconds}, {"stages", p.run.stages},  {"also", p.run.also},
                      {"frames", p.run.frames},   {"median", p.timing.median}, {"lo", p.timing.lo},
                      {"hi", p.timing.hi},        {"runs", p.timing.runs},   {"spread", p.spread},
                      {"also_spread", p.alsoSpread}};
  std::ofstream f(stem + ".json.tmp");
  f << j.dump(1) << "\n";
  if (!f) fail(stem + ".json", "", "cannot write");
  f.close();
  fs::rename(stem + ".json.tmp", stem + ".json");  // written last: its presence means the point is complete
}

bool studyPointDone(const StudySpec& s, int index, const std::string& dir) {
  const std::string stem = pointStem(dir, s, index);
  if (!fs::exists(stem + ".json") || (!isScalarMetric(s) && !fs::exists(stem + ".npy"))) return false;
  try {
    return nlohmann::json::parse(readWholeFile(stem + ".json")).value("key", "") == pointKey(s, index);
  } catch (const std::exception&) {
    return false;
  }
}

StudyResult assembleStudy(const StudySpec& s, const std::string& dir, const std::function<void(const std::string&)>& log) {
  // Missing points named by their task index (0 the reference, I the value I-1), as the
  // executors number them, with the command that reruns each.
  std::string missing;
  for (int i = -1; i < int(s.values.size()); ++i)
    if (!studyPointDone(s, i, dir))
      missing += cat("\n  task ", i + 1, " (", i < 0 ? std::string("the reference") : s.parameter + " = " + s.values[size_t(i)],
                     "): hairref converge-task ", s.path, " --task ", i + 1, " --points ", dir);
  if (!missing.empty())
    throw Error(cat(dir, ": study ", s.name, " lacks results for (or holds another version of the study's):", missing,
                    "\nthen merge again (or rerun the converge command, which redoes only these)"));
  auto read = [&](int index) {
    const std::string stem = pointStem(dir, s, index);
    PointRun p;
    try {
      const auto j = nlohmann::json::parse(readWholeFile(stem + ".json"));
      p.run.scalar = jnum(j, "scalar");
      p.run.seconds = j.at("seconds");
      p.run.stages = j.at("stages").get<std::map<std::string, double>>();
      for (auto& v : j.at("also")) p.run.also.push_back(v.is_number() ? v.get<double>() : std::nan(""));  // NaN was written as null
      p.run.frames = j.at("frames");
      p.timing.median = j.at("median");
      p.timing.lo = j.at("lo");
      p.timing.hi = j.at("hi");
      p.timing.runs = j.at("runs");
      p.spread = jnum(j, "spread");
      for (auto& v : j.at("also_spread")) p.alsoSpread.push_back(v.is_number() ? v.get<double>() : std::nan(""));
    } catch (const nlohmann::json::exception& e) {
      fail(stem + ".json", "", cat("not a study point: ", e.what()));
    }
    if (!isScalarMetric(s)) {
      p.run.metric = readNpy(stem + ".npy");
      p.run.metric.name = s.metric;
    }
    return p;
  };
  std::vector<PointRun> runs;
  for (int i = 0; i < int(s.values.size()); ++i) runs.push_back(read(i));
  return assemble(s, read(-1), std::move(runs), log);
}

namespace {
// The price of accuracy is fitted on Richardson's estimates where the reference is less than
// 16x finer than the finest level (its own error then biases the finest levels' errors).
bool costOnEstimates(const StudyResult& r) {
  return r.referenceRatio > 0 && r.referenceRatio < 16 &&
         std::any_of(r.points.begin(), r.points.end(), [](const StudyPoint& p) { return std::isfinite(p.estimated); });
}
}  // namespace

void analyseStudy(StudyResult& res, const std::vector<Buffer>& levels, const Buffer* reference) {
  const StudySpec& s = res.spec;
  auto& P = res.points;
  if (reference) {
    const auto [scale, eps] = magnitudeAndEpsilon(*reference);
    res.floor = roundingFloor(scale, eps);
  }
  for (auto& p : P) p.belowFloor = !(p.rms > res.floor);
  const size_t n = P.size();
  const bool numeric = n >= 2 && std::all_of(P.begin(), P.end(), [](const StudyPoint& p) { return std::isfinite(p.x) && p.x > 0; });
  if (numeric) {
    // The step size h falls as the parameter refines: 1/x when the values grow (grid cells,
    // iterations, segments), x when they shrink (a time step).
    const bool grows = P[1].x > P[0].x;
    auto h = [&](double x) { return grows ? 1 / x : x; };
    const double refX = overrideValue(s.reference, s.parameter);
    if (std::isfinite(refX) && refX > 0) res.referenceRatio = h(P.back().x) / h(refX);
    // Consecutive levels' differences; the reference is the next level when it continues
    // the values' ratio.
    if (!levels.empty()) {
      for (size_t i = 0; i + 1 < n; ++i) P[i].toNext = difference(levels[i], levels[i + 1], s, P[i + 1].value).first;
      if (res.referenceRatio > 1 && sameRatio(res.referenceRatio, h(P[n - 2].x) / h(P[n - 1].x))) P[n - 1].toNext = P[n - 1].rms;
    }
    // What the order is fitted on: the level differences (reference-free) for buffers, the
    // errors themselves where they are against an exact answer.
    std::vector<double> hs, qs;
    for (auto& p : P) {
      const double q = levels.empty() ? p.rms : p.toNext;
      const bool asymptotic = !(s.fitFrom > 0) || h(p.x) <= h(s.fitFrom) * (1 + 1e-12);
      if (asymptotic && std::isfinite(q) && q > res.floor) {
        hs.push_back(h(p.x));
        qs.push_back(q);
      }
    }
    if (s.declaredOrder > 0) {
      res.fitSource = levels.empty() ? "exact" : "levels";
      res.fit = fitOrder(hs, qs);
      res.check = checkOrder(res.fit, s.declaredOrder);
      for (size_t i = 0; i + 1 < hs.size(); ++i) res.pairOrders.push_back(std::log2(qs[i] / qs[i + 1]) / std::log2(hs[i] / hs[i + 1]));
      if (res.referenceRatio > 1 && res.fit.levels >= 2 && res.fit.order > 0)
        res.referenceError = richardsonError(P.back().rms, res.referenceRatio, res.fit.order);
      // Each level's own error by Richardson extrapolation: the difference to the next level
      // is E_i - E_next along the same leading term, so E_i = d + d / (r^p - 1).
      if (res.fitSource == "levels" && res.fit.levels >= 2 && res.fit.order > 0)
        for (size_t i = 0; i < n; ++i) {
          if (s.fitFrom > 0 && h(P[i].x) > h(s.fitFrom) * (1 + 1e-12)) continue;  // not yet asymptotic
          const double next = i + 1 < n ? h(P[i + 1].x) : (res.referenceRatio > 1 ? h(P.back().x) / res.referenceRatio : NAN);
          const double d = i + 1 < n ? P[i].toNext : P[i].rms;  // the last level's difference is to the reference
          if (std::isfinite(d) && d > res.floor && std::isfinite(next)) P[i].estimated = d + richardsonError(d, h(P[i].x) / next, res.fit.order);
        }
    } else {
      for (size_t i = 0; i + 1 < n; ++i)
        if (!P[i].belowFloor && !P[i + 1].belowFloor) res.reductions.push_back(P[i].rms / P[i + 1].rms);
    }
    // The price of accuracy, on the errors costOnEstimates chooses.
    const bool estimates = costOnEstimates(res);
    std::vector<double> ts, es;
    for (auto& p : P)
      if (!p.belowFloor && (!estimates || std::isfinite(p.estimated))) {
        ts.push_back(p.seconds);
        es.push_back(estimates ? p.estimated : p.rms);
      }
    // Only where time buys something measurable: three points, and the slowest point's first
    // quartile at least 1.5x the fastest point's third (a sweep whose times overlap in
    // their noise has no price to fit).
    auto byTime = [](const StudyPoint& x, const StudyPoint& y) { return x.seconds < y.seconds; };
    const StudyPoint& fast = *std::min_element(P.begin(), P.end(), byTime);
    const StudyPoint& slow = *std::max_element(P.begin(), P.end(), byTime);
    const bool costs = ts.size() >= 3 && slow.secondsLo >= 1.5 * fast.secondsHi;
    res.halvingCost = costs ? halvingCost(ts, es) : std::numeric_limits<double>::quiet_NaN();
  }
  // The knee: the first point from which every further step cuts the error by less than
  // 25% (more time buys little accuracy there); none if the last step still cuts more.
  for (size_t i = n; i-- > 1;) {
    const double a = P[i - 1].rms, b = P[i].rms;
    if (!(a > 0) || b <= 0.75 * a) break;
    res.knee = int(i - 1);
  }
}

namespace {
// Text into the plot with stb_easy_font (its quads filled as axis-aligned rectangles).
void drawText(std::vector<float>& img, int W, int H, float x, float y, const std::string& text) {
  static char buf[60000];
  int quads = stb_easy_font_print(x, y, const_cast<char*>(text.c_str()), nullptr, buf, sizeof buf);
  const float* v = reinterpret_cast<const float*>(buf);
  for (int q = 0; q < quads; ++q) {
    const float* p = v + q * 16;  // 4 vertices of (x, y, z, colour)
    int x0 = int(p[0]), y0 = int(p[1]), x1 = int(p[8]), y1 = int(p[9]);
    for (int yy = std::max(0, y0); yy < std::min(H, y1); ++yy)
      for (int xx = std::max(0, x0); xx < std::min(W, x1); ++xx)
        for (int c = 0; c < 3; ++c) img[(size_t(yy) * W + size_t(xx)) * 3 + c] = 0.0f;
  }
}
// Whether the parameter's values are numbers (a curve to plot, orders and a knee).
bool hasCurve(const StudyResult& r) {
  return std::any_of(r.points.begin(), r.points.end(), [](const StudyPoint& p) { return std::isfinite(p.x); });
}
std::string axisLabel(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2g", v);  // 64, 0.012, 3e-07
  return b;
}
}  // namespace

void writeLogLogPlot(const std::string& path, const std::string& xLabel, const std::string& yLabel, const std::vector<double>& x,
                     const std::vector<double>& y, int sdk, int knee) {
  const int W = 480, H = 320, m = 40;
  std::vector<float> img(size_t(W) * H * 3, 1.0f);
  auto put = [&](int px, int py, float r, float g, float b) {
    if (px < 0 || py < 0 || px >= W || py >= H) return;
    size_t i = (size_t(py) * W + size_t(px)) * 3;
    img[i] = r; img[i + 1] = g; img[i + 2] = b;
  };
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (size_t i = 0; i < x.size(); ++i)
    if (x[i] > 0 && y[i] > 0) {
      x0 = std::min(x0, std::log10(x[i])); x1 = std::max(x1, std::log10(x[i]));
      y0 = std::min(y0, std::log10(y[i])); y1 = std::max(y1, std::log10(y[i]));
    }
  if (x0 > x1) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
  if (y1 - y0 < 1e-12) { y0 -= 0.5; y1 += 0.5; }
  auto X = [&](double v) { return m + int((std::log10(v) - x0) / (x1 - x0) * (W - 2 * m)); };
  auto Y = [&](double v) { return H - m - int((std::log10(v) - y0) / (y1 - y0) * (H - 2 * m)); };
  for (int i = m; i <= W - m; ++i) { put(i, H - m, 0, 0, 0); put(i, m, 0.8f, 0.8f, 0.8f); }
  for (int j = m; j <= H - m; ++j) { put(m, j, 0, 0, 0); put(W - m, j, 0.8f, 0.8f, 0.8f); }
  // Decade grid lines.
  for (double d = std::ceil(y0); d <= y1; d += 1)
    for (int i = m; i < W - m; i += 4) put(i, Y(std::pow(10.0, d)), 0.7f, 0.7f, 0.7f);
  for (double d = std::ceil(x0); d <= x1; d += 1)
    for (int j = m; j < H - m; j += 4) put(X(std::pow(10.0, d)), j, 0.7f, 0.7f, 0.7f);
  int lx = -1, ly = -1;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!(x[i] > 0 && y[i] > 0)) continue;
    int px = X(x[i]), py = Y(y[i]);
    if (lx >= 0) {
      int n = std::max(std::abs(px - lx), std::abs(py - ly)) + 1;
      for (int k = 0; k <= n; ++k) put(lx + (px - lx) * k / n, ly + (py - ly) * k / n, 0.1f, 0.2f, 0.8f);
    }
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -3; dx <= 3; ++dx) put(px + dx, py + dy, 0.8f, 0.1f, 0.1f);
    // Rings: the SDK 11 default green (inner), the knee orange (outer).
    for (int k = -9; k <= 9; ++k)
      for (int w = 0; w < 2; ++w) {
        if (int(i) == sdk) {
          const int r = 6 + w;
          put(px + k * r / 9, py - r, 0.1f, 0.6f, 0.1f); put(px + k * r / 9, py + r, 0.1f, 0.6f, 0.1f);
          put(px - r, py + k * r / 9, 0.1f, 0.6f, 0.1f); put(px + r, py + k * r / 9, 0.1f, 0.6f, 0.1f);
        }
        if (int(i) == knee) {
          const int r = 9 + w;
          put(px + k * r / 9, py - r, 1.0f, 0.55f, 0.0f); put(px + k * r / 9, py + r, 1.0f, 0.55f, 0.0f);
          put(px - r, py + k * r / 9, 1.0f, 0.55f, 0.0f); put(px + r, py + k * r / 9, 1.0f, 0.55f, 0.0f);
        }
      }
    lx = px;
    ly = py;
  }
  drawText(img, W, H, float(W / 2 - 3 * int(xLabel.size())), float(H - m + 16), xLabel + " (log)");
  drawText(img, W, H, 4, 8, yLabel + " (log)");
  if (sdk >= 0 || knee >= 0) drawText(img, W, H, float(W / 2 - 40), 8, std::string(sdk >= 0 ? "inner ring: SDK 11 default  " : "") + (knee >= 0 ? "outer ring: knee" : ""));
  drawText(img, W, H, 2, float(H - m - 4), axisLabel(std::pow(10.0, y0)));
  drawText(img, W, H, 2, float(m - 4), axisLabel(std::pow(10.0, y1)));
  drawText(img, W, H, float(m - 10), float(H - m + 4), axisLabel(std::pow(10.0, x0)));
  drawText(img, W, H, float(W - m - 20), float(H - m + 4), axisLabel(std::pow(10.0, x1)));
  writePngLinear(path, W, H, img);
}

namespace {
// Numbers in the report: 3 significant digits (the data files keep every bit).
std::string g3(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
std::string errorName(const StudySpec& s) { return isScalarMetric(s) ? "error" : "RMS error"; }
std::string timedWhat(const StudySpec& s) {
  if (s.metric == "tessellation") return "`geom.tessellate` alone (the tessellation of the simulated guides, all in one call)";
  if (s.timedStages.empty()) return "every stage that ran";
  std::string o;
  for (size_t i = 0; i < s.timedStages.size(); ++i) o += (i ? ", `" : "`") + s.timedStages[i] + "`";
  return o + " (the stages the knob changes)";
}
}  // namespace

std::string studyMarkdown(const StudyResult& r, const std::string& prefix) {
  const StudySpec& s = r.spec;
  std::ostringstream os;
  os << "### " << (s.title.empty() ? s.name : s.title) << "\n\n";
  os << "`hairref converge " << fs::path(s.path).filename().string() << "`: `" << s.parameter << "`";
  if (s.reference.empty() || isScalarMetric(s)) {
    os << ", metric `" << s.metric << "` (the value itself; no reference run).";
  } else {
    os << " against the reference (";
    for (size_t i = 0; i < s.reference.size(); ++i) os << (i ? ", " : "") << "`" << s.reference[i] << "`";
    os << "), metric `" << s.metric << "` (RMS and max absolute error), reference time " << g3(r.referenceSeconds) << " s.";
  }
  os << " Time: " << timedWhat(s) << ", the median of repeated runs with its interquartile range.\n\n";
  if (s.ensemble > 1)
    os << "Each value is the mean ± standard deviation over an ensemble of " << s.ensemble
       << " runs whose starting poses differ by one ulp per coordinate (`sim.perturb_seed` = 1.." << s.ensemble
       << "); the time is member 1's.\n\n";
  const bool stages = s.simOnly;  // simulation studies list every stage's time (absent = not built)
  const bool levels = std::any_of(r.points.begin(), r.points.end(), [](const StudyPoint& p) { return std::isfinite(p.toNext); });
  const bool estimated = std::any_of(r.points.begin(), r.points.end(), [](const StudyPoint& p) { return std::isfinite(p.estimated); });
  if (s.simulatedTime > 0) os << "Every run ends at simulated time " << s.simulatedTime << " (frames = time / sim.dt).\n\n";
  os << "| " << s.parameter << " | " << errorName(s) << " | max error |" << (levels ? " to next level |" : "") << (estimated ? " estimated error |" : "");
  for (auto& a : s.also) os << " " << a << " |";
  os << (s.simulatedTime > 0 ? " frames |" : "") << " time s | spread s | runs |" << (stages ? " stages (ms, all frames) |" : "") << "\n|---|---|---|";
  if (levels) os << "---|";
  if (estimated) os << "---|";
  for (size_t i = 0; i < s.also.size(); ++i) os << "---|";
  os << (s.simulatedTime > 0 ? "---|" : "") << "---|---|---|" << (stages ? "---|" : "") << "\n";
  const bool ensemble = s.ensemble > 1;
  for (auto& p : r.points) {
    os << "| " << p.value << " | " << g3(p.rms) << (ensemble ? " ± " + g3(p.spread) : "")
       << (p.belowFloor && p.rms > 0 ? " (rounding)" : "") << " | " << (ensemble ? "-" : g3(p.max)) << " |";
    if (levels) os << " " << g3(p.toNext) << " |";
    if (estimated) os << " " << g3(p.estimated) << " |";
    for (size_t i = 0; i < p.also.size(); ++i) os << " " << g3(p.also[i]) << (ensemble ? " ± " + g3(p.alsoSpread[i]) : "") << " |";
    if (s.simulatedTime > 0) os << " " << p.frames << " |";
    os << " " << g3(p.seconds) << " | " << g3(p.secondsLo) << "-" << g3(p.secondsHi) << " | " << p.timedRuns << " |";
    if (stages) {
      for (auto& [st, sec] : p.stageSeconds) os << " " << st.substr(st.find('.') + 1) << " " << std::round(sec * 1e4) / 10;
      os << " |";
    }
    os << "\n";
  }
  os << "\n";
  if (r.floor > 0) os << "Rounding floor " << g3(r.floor) << " (16 ulps of the reference's largest magnitude): errors at or below it are rounding and stay out of the fits.\n\n";
  if (s.declaredOrder > 0) {
    os << "**Order** (declared " << s.declaredOrder << "), fitted on "
       << (r.fitSource == "levels" ? "the differences between consecutive levels (no reference needed)" : "the errors against the exact answer");
    if (s.fitFrom > 0) os << " from `" << s.parameter << " = " << s.fitFrom << "` on (coarser levels are not yet asymptotic)";
    if (r.fit.levels >= 2) {
      os << " over " << r.fit.levels << " levels: " << g3(r.fit.order);
      if (r.fit.levels >= 3) os << ", 95% interval [" << g3(r.fit.lo) << ", " << g3(r.fit.hi) << "]";
      os << "; pairwise";
      for (double o : r.pairOrders) os << " " << g3(o);
    }
    os << ". Check: " << (r.check.pass ? "pass" : "FAIL") << ", " << r.check.why << ".\n\n";
    if (r.referenceRatio > 0) {
      os << "The reference's step is " << g3(r.referenceRatio) << "x finer than the finest level's";
      if (std::isfinite(r.referenceError))
        os << "; its own RMS error by Richardson extrapolation (the fitted order) is about " << g3(r.referenceError) << ", "
           << g3(100 * r.referenceError / r.points.back().rms) << "% of the finest level's error";
      os << ".\n\n";
    }
  } else if (hasCurve(r)) {
    const std::string note = s.orderNote.empty() ? "none declared" : s.orderNote;
    os << "**No order**: " << note << (note.back() == '.' ? "" : ".");
    if (!r.reductions.empty()) {
      os << " Error reduction per step:";
      for (double f : r.reductions) os << " " << g3(f) << "x";
    }
    os << "\n\n";
  }
  if (!hasCurve(r)) return os.str();  // a choice between named variants (float or double): no curve, no knee
  if (std::isfinite(r.halvingCost))
    os << "To halve the error: " << (r.halvingCost > 1000 ? std::string("over 1000") : g3(r.halvingCost))
       << "x the time (log-log fit of " << (costOnEstimates(r) ? "the estimated error" : "error")
       << " against time over the measured range, rounding-level points left out).\n\n";
  else if (r.points.size() >= 3)
    os << "To halve the error: no price measurable (the time does not grow across the range by more than its noise, or the error does not fall with it).\n\n";
  if (r.knee >= 0) {
    const auto& k = r.points[size_t(r.knee)];
    os << "Knee: `" << s.parameter << " = " << k.value << "` (" << errorName(s) << " " << g3(k.rms) << ", " << g3(k.seconds)
       << " s): from there on each step cuts the error by less than 25%.";
  } else {
    os << "No knee in this range: the last step still cuts the error by 25% or more.";
  }
  for (auto& p : r.points)
    if (!s.sdkDefault.empty() && p.value == s.sdkDefault) {
      os << " The SDK 11 default (`" << s.sdkDefault << "`) has " << errorName(s) << " " << g3(p.rms) << " in " << g3(p.seconds) << " s";
      if (r.knee >= 0 && r.points[size_t(r.knee)].rms > 0 && r.points[size_t(r.knee)].seconds > 0)
        os << ": " << g3(p.rms / r.points[size_t(r.knee)].rms) << "x the knee's error at " << g3(p.seconds / r.points[size_t(r.knee)].seconds) << "x its time";
      os << ".";
    }
  os << "\n\n![error](" << prefix << s.name << "_error.png) ![time](" << prefix << s.name << "_time.png)\n\n";
  return os.str();
}

void writeStudyOutputs(const StudyResult& r, const std::string& dir) {
  fs::create_directories(dir);
  const StudySpec& s = r.spec;
  const std::string base = (fs::path(dir) / s.name).string();
  std::ofstream csv(base + ".csv");
  csv << "value,x,rms_error,max_error,to_next_level,estimated_error,seconds,seconds_q1,seconds_q3,timed_runs,frames";
  for (auto& a : s.also) csv << "," << a;
  if (s.ensemble > 1) {
    csv << ",spread";
    for (auto& a : s.also) csv << "," << a << "_spread";
  }
  csv << "\n";
  nlohmann::json j;
  j["study"] = s.name;
  j["file"] = fs::path(s.path).filename().string();
  j["title"] = s.title;
  j["parameter"] = s.parameter;
  j["metric"] = s.metric;
  j["reference"] = s.reference;
  j["fixed"] = s.fixed;
  j["also"] = s.also;
  j["timed_stages"] = s.timedStages;
  j["order_note"] = s.orderNote;
  j["sim_only"] = s.simOnly;
  j["simulated_time"] = s.simulatedTime;
  j["sdk_default"] = s.sdkDefault;
  j["declared_order"] = s.declaredOrder;
  j["fit_from"] = s.fitFrom;
  j["ensemble"] = s.ensemble;
  j["reference_seconds"] = r.referenceSeconds;
  j["fit"] = {{"source", r.fitSource}, {"order", r.fit.order}, {"lo", r.fit.lo}, {"hi", r.fit.hi}, {"levels", r.fit.levels}};
  j["check"] = {{"pass", r.check.pass}, {"resolved", r.check.resolved}, {"why", r.check.why}};
  j["pair_orders"] = r.pairOrders;
  j["reductions"] = r.reductions;
  j["reference_ratio"] = r.referenceRatio;
  j["reference_error"] = r.referenceError;  // NaN is written as null
  j["rounding_floor"] = r.floor;
  j["halving_cost"] = r.halvingCost;
  j["knee"] = r.knee;  // index into points, -1: none in the range
  j["machine"] = r.machine;
  std::vector<double> xs, es, ts;
  int sdk = -1;
  for (auto& p : r.points) {
    if (p.value == s.sdkDefault) sdk = int(&p - r.points.data());
    csv << p.value << "," << p.x << "," << p.rms << "," << p.max << "," << p.toNext << "," << p.estimated << "," << p.seconds << "," << p.secondsLo << ","
        << p.secondsHi << "," << p.timedRuns << "," << p.frames;
    for (double a : p.also) csv << "," << a;
    if (s.ensemble > 1) {
      csv << "," << p.spread;
      for (double a : p.alsoSpread) csv << "," << a;
    }
    csv << "\n";
    nlohmann::json also, alsoSpread;
    for (size_t i = 0; i < p.also.size(); ++i) also[s.also[i]] = p.also[i];
    for (size_t i = 0; i < p.alsoSpread.size(); ++i) alsoSpread[s.also[i]] = p.alsoSpread[i];
    j["points"].push_back({{"value", p.value}, {"x", p.x}, {"rms_error", p.rms}, {"max_error", p.max}, {"to_next_level", p.toNext},
                           {"estimated_error", p.estimated}, {"below_floor", p.belowFloor}, {"seconds", p.seconds}, {"seconds_q1", p.secondsLo}, {"seconds_q3", p.secondsHi},
                           {"timed_runs", p.timedRuns}, {"frames", p.frames}, {"also", also}, {"stages", p.stageSeconds}});
    if (s.ensemble > 1) {
      j["points"].back()["spread"] = p.spread;
      j["points"].back()["also_spread"] = alsoSpread;
    }
    xs.push_back(p.x);
    es.push_back(p.rms);
    ts.push_back(p.seconds);
  }
  std::ofstream(base + ".json") << j.dump(2) << "\n";
  std::ofstream(base + ".md") << studyMarkdown(r, "");
  if (!hasCurve(r)) return;  // named variants: no plot
  writeLogLogPlot(base + "_error.png", s.parameter, errorName(s), xs, es, sdk, r.knee);
  writeLogLogPlot(base + "_time.png", "seconds", errorName(s), ts, es, sdk, r.knee);
}

StudyResult readStudyJson(const std::string& path) {
  std::ifstream f(path);
  if (!f) fail(path, "", "cannot open the study result");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const nlohmann::json::exception& e) {
    fail(path, "", cat("JSON: ", e.what()));
  }
  try {
    StudyResult r;
    StudySpec& s = r.spec;
    s.name = j.at("study");
    s.path = j.at("file");
    s.title = j.at("title");
    s.parameter = j.at("parameter");
    s.metric = j.at("metric");
    s.reference = j.at("reference").get<std::vector<std::string>>();
    s.fixed = j.at("fixed").get<std::vector<std::string>>();
    s.also = j.at("also").get<std::vector<std::string>>();
    s.timedStages = j.at("timed_stages").get<std::vector<std::string>>();
    s.orderNote = j.at("order_note");
    s.simOnly = j.at("sim_only");
    s.simulatedTime = j.at("simulated_time");
    s.sdkDefault = j.at("sdk_default");
    s.declaredOrder = j.at("declared_order");
    s.fitFrom = j.at("fit_from");
    s.ensemble = j.value("ensemble", 1);
    r.referenceSeconds = j.at("reference_seconds");
    const auto& fit = j.at("fit");
    r.fitSource = fit.at("source");
    r.fit.order = jnum(fit, "order");
    r.fit.lo = jnum(fit, "lo");
    r.fit.hi = jnum(fit, "hi");
    r.fit.levels = fit.at("levels");
    r.check.pass = j.at("check").at("pass");
    r.check.resolved = j.at("check").at("resolved");
    r.check.why = j.at("check").at("why");
    r.pairOrders = j.at("pair_orders").get<std::vector<double>>();
    r.reductions = j.at("reductions").get<std::vector<double>>();
    r.referenceRatio = j.at("reference_ratio");
    r.referenceError = jnum(j, "reference_error");
    r.floor = j.at("rounding_floor");
    r.halvingCost = jnum(j, "halving_cost");
    r.knee = j.at("knee");
    r.machine = j.at("machine").get<std::map<std::string, std::string>>();
    for (auto& q : j.at("points")) {
      StudyPoint p;
      p.value = q.at("value");
      p.x = jnum(q, "x");
      p.rms = jnum(q, "rms_error");
      p.max = jnum(q, "max_error");
      p.toNext = jnum(q, "to_next_level");
      p.estimated = jnum(q, "estimated_error");
      p.belowFloor = q.at("below_floor");
      p.seconds = q.at("seconds");
      p.secondsLo = q.at("seconds_q1");
      p.secondsHi = q.at("seconds_q3");
      p.timedRuns = q.at("timed_runs");
      p.frames = q.at("frames");
      for (auto& a : s.also) p.also.push_back(jnum(q.at("also"), a.c_str()));
      if (s.ensemble > 1) {
        p.spread = jnum(q, "spread");
        for (auto& a : s.also) p.alsoSpread.push_back(jnum(q.at("also_spread"), a.c_str()));
      }
      p.stageSeconds = q.at("stages").get<std::map<std::string, double>>();
      r.points.push_back(p);
    }
    return r;
  } catch (const nlohmann::json::exception& e) {
    fail(path, "", cat("not a study result: ", e.what()));
  }
}

namespace {
// The report's stage of a study, from its name.
std::string stageOf(const std::string& n) {
  auto starts = [&](const char* p) { return n.rfind(p, 0) == 0; };
  if (starts("effect-")) return "5 Effects on demand";
  if (starts("sim-") || starts("density-") || starts("wind-") || n == "precision-sim" || n == "precision-density" || n == "precision-wind") return "1 Simulation";
  if (starts("tessellation-") || n == "strand-count" || n == "lod" || n == "precision-tessellate" || n == "precision-interpolate") return "2 Geometry";
  if (starts("render-") || starts("shadows-") || starts("transparency-") || n == "precision-render") return "3 Rendering";
  return "4 Other";
}
// Where the SDK default sits on a curve: its point, or a log-log interpolation between the
// two measured values around it ("" when outside the range or not a number).
bool sdkDefaultPoint(const StudyResult& r, double* e, double* t, bool* interpolated) {
  char* end = nullptr;
  const double x = std::strtod(r.spec.sdkDefault.c_str(), &end);
  if (r.spec.sdkDefault.empty() || end == r.spec.sdkDefault.c_str()) return false;
  const StudyPoint *lo = nullptr, *hi = nullptr;
  for (auto& p : r.points) {
    if (p.x == x) { *e = p.rms; *t = p.seconds; *interpolated = false; return true; }
    if (p.x < x && (!lo || p.x > lo->x)) lo = &p;
    if (p.x > x && (!hi || p.x < hi->x)) hi = &p;
  }
  if (!lo || !hi || !(lo->rms > 0 && hi->rms > 0 && lo->seconds > 0 && hi->seconds > 0)) return false;
  const double w = std::log(x / lo->x) / std::log(hi->x / lo->x);
  *e = std::exp((1 - w) * std::log(lo->rms) + w * std::log(hi->rms));
  *t = std::exp((1 - w) * std::log(lo->seconds) + w * std::log(hi->seconds));
  *interpolated = true;
  return true;
}
}  // namespace

std::string accuracyReport(const std::vector<StudyResult>& results, const std::string& prefix) {
  std::vector<const StudyResult*> order;
  for (auto& r : results) order.push_back(&r);
  std::stable_sort(order.begin(), order.end(), [](const StudyResult* a, const StudyResult* b) { return stageOf(a->spec.name) < stageOf(b->spec.name); });
  std::ostringstream os;
  const auto m = results.empty() ? std::map<std::string, std::string>{} : results.front().machine;
  auto get = [&](const char* k) { auto it = m.find(k); return it == m.end() ? std::string("?") : it->second; };
  os << "# Accuracy: what each knob's error costs in time\n\n"
     << "Made by `bash scripts/run_studies.sh` on " << get("cores") << " cores (" << get("cpu") << "), " << get("compiler") << ", "
     << get("date") << ": `hairref converge data/studies/*.toml` writes each study's CSV and JSON into `docs/accuracy/`, and "
     << "`hairref converge --report docs/accuracy` writes this page from them alone (a test derives it again and compares). "
     << "The times are hairref's CPU times; the GPU build's time per point is not here yet: it needs the H100 run of issue 13.\n\n"
     << "Each study sweeps one scene key and measures the error of one buffer against a reference run (a converged solve, a "
        "truth mode, a finer grid, more samples), or a value against its exact answer, and the time of the stages the knob "
        "changes. Rules:\n\n"
     << "- **Orders** are fitted by least squares over every level above the rounding floor, with a 95% interval (Student t); "
        "for buffers on the differences between consecutive levels, which need no reference, so a reference only a few times "
        "finer cannot bias them. A declared order passes its check when the fit lies within 0.5 of it, which rejects the "
        "neighbouring orders. Each level's own error is also estimated by Richardson extrapolation, from its difference to "
        "the next level and the fitted order (the \"estimated error\" column, which needs no converged reference); where the "
        "reference is less than 16x finer than the finest level, its own error is stated and the price of accuracy is fitted "
        "on those estimates instead of on the errors against it. Studies without an order (iteration counts converge geometrically, "
        "samples statistically) say why and give the error's reduction per step instead.\n"
     << "- **Rounding floor**: errors within 16 ulps of the reference's largest magnitude are rounding, marked and left out.\n"
     << "- **Time**: the median of repeated runs (at least 5, or 3 when a run takes a second, then until the median moves by "
        "less than 2%, at most 25 runs or 20 s), the interquartile range as the spread; \"to halve the error\" is 2^(-1/q) "
        "for the log-log slope q of error against time.\n"
     << "- **Knee**: the first point from which every further step cuts the error by less than 25%.\n\n"
     << "Grid-resolution studies use world units (`interhair.units`, `wind.units`) so that every resolution means the same "
        "field. float32-against-double studies isolate one stage where its inputs can be made the same numbers in both runs. "
        "The effect-* studies give each effect's cost: with an effect off its stage is absent (never constructed, zero time).\n\n"
     << "## Summary: orders, the price of accuracy, knees and the SDK 11 defaults\n\n"
     << "| stage | study | order (declared) | to halve the error | knee | SDK 11 default | default's error / knee's | default's time / knee's |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const StudyResult* r : order) {
    if (!hasCurve(*r) || r->points.size() < 2) continue;  // float / double, effect on / off: no curve
    std::string ord = "-";
    if (r->spec.declaredOrder > 0)
      ord = r->fit.levels >= 2 ? cat(g3(r->fit.order), r->fit.levels >= 3 ? cat(" [", g3(r->fit.lo), ", ", g3(r->fit.hi), "]") : std::string(), " (",
                                     r->spec.declaredOrder, r->check.pass ? (r->check.resolved ? ", pass)" : ", pass, interval wide)") : ", FAIL)")
                               : cat("- (", r->spec.declaredOrder, ")");
    const std::string halve = !std::isfinite(r->halvingCost) ? "-" : r->halvingCost > 1000 ? "over 1000x time" : g3(r->halvingCost) + "x time";
    const std::string knee = r->knee >= 0 ? cat("`", r->points[size_t(r->knee)].value, "` (", g3(r->points[size_t(r->knee)].rms), ")") : "none in range";
    std::string c0 = "-", c1, c2;
    double e, t;
    bool interp;
    if (sdkDefaultPoint(*r, &e, &t, &interp)) {
      c0 = cat("`", r->spec.sdkDefault, "`", interp ? " (interpolated)" : "");
      if (r->knee >= 0 && r->points[size_t(r->knee)].rms > 0 && r->points[size_t(r->knee)].seconds > 0) {
        c1 = g3(e / r->points[size_t(r->knee)].rms) + "x";
        c2 = g3(t / r->points[size_t(r->knee)].seconds) + "x";
      } else {
        c1 = g3(e);
        c2 = g3(t) + " s";
      }
    }
    os << "| " << stageOf(r->spec.name).substr(2) << " | " << (r->spec.title.empty() ? r->spec.name : r->spec.title) << " | " << ord << " | " << halve
       << " | " << knee << " | " << c0 << " | " << c1 << " | " << c2 << " |\n";
  }
  os << "\n";
  std::string current;
  for (const StudyResult* r : order) {
    const std::string st = stageOf(r->spec.name);
    if (st != current) {
      os << "## " << st.substr(2) << "\n\n";
      current = st;
    }
    os << studyMarkdown(*r, prefix);
  }
  return os.str();
}

}  // namespace hairref
