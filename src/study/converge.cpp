#include "study/converge.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include <stb_easy_font.h>
#pragma GCC diagnostic pop

#include "core/error.h"
#include "io/image_io.h"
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
  for (auto& a : s.also)
    if (a.rfind("diag.", 0) != 0) fail(path, "study.also", cat("'", a, "': only diag.* metrics can be reported alongside"));
  s.simulatedTime = (*st)["simulated_time"].value<double>().value_or(0.0);
  if (s.simulatedTime < 0) fail(path, "study.simulated_time", "must be positive (or absent)");
  s.frames = int((*st)["frames"].value<int64_t>().value_or(1));
  s.simOnly = (*st)["sim_only"].value<bool>().value_or(true);
  s.declaredOrder = (*st)["declared_order"].value<double>().value_or(0.0);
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
    static const std::vector<std::string> known{"name", "title", "scene", "parameter", "metric", "fixed", "reference", "frames", "sim_only", "declared_order", "values", "sdk_default", "also", "simulated_time"};
    if (std::find(known.begin(), known.end(), std::string(k.str())) == known.end())
      fail(path, cat(v.source().begin.line, ":", v.source().begin.column), cat("key 'study.", k.str(), "': unknown key"));
  }
  return s;
}

namespace {
struct Run {
  Buffer metric;
  double scalar = std::numeric_limits<double>::quiet_NaN();  // diag.* and tessellation metrics
  double seconds = 0;
  std::map<std::string, double> stages;
  std::vector<double> also;
  int frames = 0;
};

double diagnostic(const FrameOutput& f, const std::string& name, const std::string& where) {
  const SimDiagnostics& d = f.sim;
  if (name == "wind_rms_divergence") return f.wind.rmsDivergence;
  if (name == "wind_max_divergence") return f.wind.maxDivergence;
  if (name == "wind_pressure_residual") return f.wind.pressureResidual;
  if (name == "max_rel_length_error") return d.maxRelLengthError;
  if (name == "rms_rel_length_error") return d.rmsRelLengthError;
  if (name == "max_angle_error") return d.maxAngleError;
  if (name == "max_penetration") return d.maxPenetration;
  if (name == "kinetic_energy") return d.kineticEnergy;
  fail(where, "study.metric", "unknown diagnostic '" + name + "' (max_rel_length_error, rms_rel_length_error, max_angle_error, max_penetration, kinetic_energy, "
       "wind_rms_divergence, wind_max_divergence, wind_pressure_residual)");
}

// Max distance between each tessellated segment's midpoint and the exact curve there.
double tessellationError(const Scene& sc, const Buffer& guides, const std::vector<uint32_t>& off) {
  double e = 0;
  for (size_t s = 0; s + 1 < off.size(); ++s) {
    std::vector<Vec3d> ctrl;
    std::vector<Vec4f> g;
    for (uint32_t i = off[s]; i < off[s + 1]; ++i) {
      Vec4f v = guides.as<Vec4f>()[i];
      ctrl.push_back(Vec3d(v.xyz()));
      g.push_back(v);
    }
    TessellatedGuides<float> t = tessellate(sc.tessellate, g, {0, uint32_t(g.size())}, nullptr);
    const int S = sc.tessellate.segments;
    for (size_t k = 0; k + 1 < ctrl.size(); ++k)
      for (int j = 0; j < S; ++j) {
        Vec3d exact;
        evaluateCurve(sc.tessellate, ctrl, double(k) + (j + 0.5) / S, &exact, nullptr);
        size_t i = k * size_t(S) + size_t(j);
        e = std::max(e, length((Vec3d(t.pos[i].xyz()) + Vec3d(t.pos[i + 1].xyz())) * 0.5 - exact));
      }
  }
  return e;
}

Run runOnce(const StudySpec& s, const std::string& assets, const std::vector<std::string>& extra) {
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
  for (auto& t : p.stageTimes()) {
    r.stages[t.stage] = t.seconds;
    r.seconds += t.seconds;
  }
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
    r.scalar = tessellationError(sc, *pos, o);
  } else {
    for (auto& b : f.buffers)
      if (b.name == s.metric) r.metric = b;
    if (r.metric.name.empty()) fail(s.path, "study.metric", "the scene produced no buffer '" + s.metric + "'");
  }
  return r;
}

// Runs are deterministic, so the metric is the first run's; a run shorter than half a
// second is timed twice more and keeps the median time (its stage times with it): single
// short runs carry cache, page-fault and scheduling noise of tens of percent.
Run timedRun(const StudySpec& s, const std::string& assets, const std::vector<std::string>& extra) {
  Run first = runOnce(s, assets, extra);
  if (first.seconds >= 0.5) return first;
  std::vector<Run> runs;
  runs.push_back(first);
  for (int i = 0; i < 2; ++i) runs.push_back(runOnce(s, assets, extra));
  std::sort(runs.begin(), runs.end(), [](const Run& a, const Run& b) { return a.seconds < b.seconds; });
  first.seconds = runs[1].seconds;
  first.stages = runs[1].stages;
  return first;
}
}  // namespace

StudyResult runStudy(const StudySpec& s, const std::string& assets, const std::function<void(const std::string&)>& log) {
  StudyResult res;
  res.spec = s;
  const bool scalar = s.metric.rfind("diag.", 0) == 0 || s.metric == "tessellation";
  Run ref = scalar ? Run{} : timedRun(s, assets, s.reference);
  res.referenceSeconds = ref.seconds;
  if (log) log(cat(s.name, ": reference ", ref.seconds, " s"));
  for (const std::string& v : s.values) {
    Run r = timedRun(s, assets, {s.parameter + "=" + v});
    StudyPoint pt;
    if (scalar) {
      pt.rms = pt.max = r.scalar;
    } else {
      BufferDiff d = diffBuffers(ref.metric, r.metric, defaultTolerances().at("*"));
      if (d.verdict == Verdict::kUnusable) fail(s.path, v, "the metric buffer changed size: " + d.message);
      for (auto& fd : d.fields) { pt.rms = std::max(pt.rms, fd.rms); pt.max = std::max(pt.max, fd.maxAbs); }
    }
    pt.value = v;
    char* end = nullptr;
    pt.x = std::strtod(v.c_str(), &end);
    if (end == v.c_str()) pt.x = std::numeric_limits<double>::quiet_NaN();
    pt.seconds = r.seconds;
    pt.stageSeconds = r.stages;
    pt.also = r.also;
    pt.frames = r.frames;
    res.points.push_back(pt);
    if (log) log(cat(s.name, ": ", s.parameter, " = ", v, "  rms ", pt.rms, "  max ", pt.max, "  ", r.seconds, " s"));
  }
  for (size_t i = 1; i < res.points.size(); ++i) {
    const auto &a = res.points[i - 1], &b = res.points[i];
    // The parameter doubles (iterations, segments) or halves (a time step) between them.
    const bool doubles = std::abs(b.x - 2 * a.x) < 1e-9 * std::abs(b.x), halves = std::abs(a.x - 2 * b.x) < 1e-9 * std::abs(a.x);
    if (std::isfinite(a.x) && (doubles || halves) && a.rms > 0 && b.rms > 0)
      res.observedOrders.push_back(std::log2(a.rms / b.rms));
  }
  // The knee: the first point from which every further step cuts the error by less than
  // 25% (more time buys little accuracy there); none if the last step still cuts more.
  for (size_t i = res.points.size(); i-- > 1;) {
    const double a = res.points[i - 1].rms, b = res.points[i].rms;
    if (!(a > 0) || b <= 0.75 * a) break;
    res.knee = int(i - 1);
  }
  return res;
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

void writeLogLogPlot(const std::string& path, const std::string& xLabel, const std::vector<double>& x, const std::vector<double>& y) {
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
    lx = px;
    ly = py;
  }
  drawText(img, W, H, float(W / 2 - 3 * int(xLabel.size())), float(H - m + 16), xLabel + " (log)");
  drawText(img, W, H, 4, 8, "RMS error (log)");
  drawText(img, W, H, 2, float(H - m - 4), axisLabel(std::pow(10.0, y0)));
  drawText(img, W, H, 2, float(m - 4), axisLabel(std::pow(10.0, y1)));
  drawText(img, W, H, float(m - 10), float(H - m + 4), axisLabel(std::pow(10.0, x0)));
  drawText(img, W, H, float(W - m - 20), float(H - m + 4), axisLabel(std::pow(10.0, x1)));
  writePngLinear(path, W, H, img);
}

std::string studyMarkdown(const StudyResult& r, const std::string& prefix) {
  std::ostringstream os;
  os << "### " << (r.spec.title.empty() ? r.spec.name : r.spec.title) << "\n\n";
  os << "`hairref converge " << fs::path(r.spec.path).filename().string() << "`: `" << r.spec.parameter << "`";
  if (r.spec.reference.empty() || r.spec.metric.rfind("diag.", 0) == 0 || r.spec.metric == "tessellation") {
    os << ", metric `" << r.spec.metric << "` (the value itself; no reference run).\n\n";
  } else {
    os << " against the reference (";
    for (size_t i = 0; i < r.spec.reference.size(); ++i) os << (i ? ", " : "") << "`" << r.spec.reference[i] << "`";
    os << "), metric `" << r.spec.metric << "` (RMS and max absolute error), reference time " << r.referenceSeconds << " s.\n\n";
  }
  const bool stages = r.spec.simOnly;  // simulation studies list every stage's time (absent = not built)
  if (r.spec.simulatedTime > 0) os << "Every run ends at simulated time " << r.spec.simulatedTime << " (frames = time / sim.dt).\n\n";
  os << "| " << r.spec.parameter << " | RMS error | max error |";
  for (auto& a : r.spec.also) os << " " << a << " |";
  os << (r.spec.simulatedTime > 0 ? " frames |" : "") << " time s |" << (stages ? " stages (ms, all frames) |" : "") << "\n|---|---|---|";
  for (size_t i = 0; i < r.spec.also.size(); ++i) os << "---|";
  os << (r.spec.simulatedTime > 0 ? "---|" : "") << "---|" << (stages ? "---|" : "") << "\n";
  for (auto& p : r.points) {
    os << "| " << p.value << " | " << p.rms << " | " << p.max << " |";
    for (double a : p.also) os << " " << a << " |";
    if (r.spec.simulatedTime > 0) os << " " << p.frames << " |";
    os << " " << p.seconds << " |";
    if (stages) {
      for (auto& [st, sec] : p.stageSeconds) os << " " << st.substr(st.find('.') + 1) << " " << std::round(sec * 1e4) / 10;
      os << " |";
    }
    os << "\n";
  }
  if (!r.observedOrders.empty()) {
    os << "\nObserved order (log2 of the error ratio as the parameter doubles or halves):";
    for (double o : r.observedOrders) os << " " << std::round(o * 100) / 100;
    if (r.spec.declaredOrder > 0) os << " (declared " << r.spec.declaredOrder << ")";
    os << "\n";
  }
  if (!hasCurve(r)) {  // a choice between named variants (float or double): no curve, no knee
    os << "\n";
    return os.str();
  }
  if (r.knee >= 0) {
    const auto& k = r.points[size_t(r.knee)];
    os << "\nKnee: `" << r.spec.parameter << " = " << k.value << "` (RMS " << k.rms << ", " << k.seconds
       << " s): from there on each step cuts the error by less than 25%.";
  } else {
    os << "\nNo knee in this range: the last step still cuts the error by 25% or more.";
  }
  if (!r.spec.sdkDefault.empty()) {
    for (auto& p : r.points)
      if (p.value == r.spec.sdkDefault) {
        os << " The SDK 11 default (`" << r.spec.sdkDefault << "`) has RMS " << p.rms << " in " << p.seconds << " s";
        if (r.knee >= 0 && r.points[size_t(r.knee)].rms > 0)
          os << ": " << p.rms / r.points[size_t(r.knee)].rms << "x the knee's error at " << (r.points[size_t(r.knee)].seconds > 0 ? p.seconds / r.points[size_t(r.knee)].seconds : 0.0) << "x its time";
        os << ".";
      }
  }
  os << "\n\n![error](" << prefix << r.spec.name << "_error.png) ![time](" << prefix << r.spec.name << "_time.png)\n\n";
  return os.str();
}

void writeStudyOutputs(const StudyResult& r, const std::string& dir) {
  fs::create_directories(dir);
  const std::string base = (fs::path(dir) / r.spec.name).string();
  std::ofstream csv(base + ".csv");
  csv << "value,x,rms_error,max_error,seconds,frames";
  for (auto& a : r.spec.also) csv << "," << a;
  csv << "\n";
  nlohmann::json j;
  j["study"] = r.spec.name;
  j["parameter"] = r.spec.parameter;
  j["metric"] = r.spec.metric;
  j["reference"] = r.spec.reference;
  j["reference_seconds"] = r.referenceSeconds;
  j["observed_orders"] = r.observedOrders;
  j["also"] = r.spec.also;
  j["title"] = r.spec.title.empty() ? r.spec.name : r.spec.title;
  j["knee"] = r.knee;  // index into points, -1: none in the range
  j["sdk_default"] = r.spec.sdkDefault;
  j["declared_order"] = r.spec.declaredOrder;
  if (r.spec.simulatedTime > 0) j["simulated_time"] = r.spec.simulatedTime;
  std::vector<double> xs, es, ts;
  for (auto& p : r.points) {
    csv << p.value << "," << p.x << "," << p.rms << "," << p.max << "," << p.seconds << "," << p.frames;
    for (double a : p.also) csv << "," << a;
    csv << "\n";
    nlohmann::json also;
    for (size_t i = 0; i < p.also.size(); ++i) also[r.spec.also[i]] = p.also[i];
    j["points"].push_back({{"value", p.value}, {"rms_error", p.rms}, {"max_error", p.max}, {"seconds", p.seconds}, {"frames", p.frames},
                           {"also", also}, {"stages", p.stageSeconds}});
    xs.push_back(p.x);
    es.push_back(p.rms);
    ts.push_back(p.seconds);
  }
  std::ofstream(base + ".json") << j.dump(2);
  std::ofstream(base + ".md") << studyMarkdown(r, "");
  if (!hasCurve(r)) return;  // named variants: no plot
  writeLogLogPlot(base + "_error.png", r.spec.parameter, xs, es);
  writeLogLogPlot(base + "_time.png", "seconds", ts, es);
}

}  // namespace hairref
