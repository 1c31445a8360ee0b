#include "oracle/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/npy.h"
#include "io/text.h"

namespace hairref {

namespace fs = std::filesystem;

namespace {

bool isFrameFolder(const fs::path& p) {
  return fs::is_directory(p) && p.filename().string().rfind("frame_", 0) == 0 && fs::exists(p / "manifest.json");
}

std::vector<std::string> framesIn(const fs::path& dir) {
  std::vector<std::string> f;
  for (const auto& e : fs::directory_iterator(dir))
    if (isFrameFolder(e.path())) f.push_back(e.path().filename().string());
  std::sort(f.begin(), f.end());
  return f;
}

std::string xmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) o += k[(v >> s) & 63];
  }
  if (i < in.size()) {
    uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
    o += k[(v >> 18) & 63];
    o += k[(v >> 12) & 63];
    o += i + 1 < in.size() ? k[(v >> 6) & 63] : '=';
    o += '=';
  }
  return o;
}

// The buffer that is furthest off: the worst verdict, then the most components over
// tolerance ("-" when all pass).
std::string worstBuffer(const RunDiff& d) {
  const BufferDiff* worst = nullptr;
  uint64_t worstOver = 0;
  for (const BufferDiff& b : d.buffers) {
    if (b.verdict == Verdict::kPass) continue;
    uint64_t over = 0;
    for (const FieldDiff& f : b.fields) over += f.overTolerance;
    if (!worst || int(b.verdict) > int(worst->verdict) || (b.verdict == worst->verdict && over > worstOver)) {
      worst = &b;
      worstOver = over;
    }
  }
  if (!worst) return "-";
  return worst->fields.empty() ? cat(worst->name, " (", worst->message, ")") : cat(worst->name, " (", worstOver, " over tolerance)");
}

}  // namespace

int frameToShow(const SequenceDiff& s) { return s.firstFailingFrame >= 0 ? s.firstFailingFrame : int(s.diffs.size()) - 1; }

std::vector<std::string> runFrames(const std::string& dir, std::string* framesDir) {
  if (!fs::is_directory(dir)) return {};
  std::vector<std::string> f = framesIn(dir);
  *framesDir = dir;
  if (!f.empty()) return f;
  std::vector<fs::path> subs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) subs.push_back(e.path());
  if (subs.size() != 1) return {};
  *framesDir = subs[0].string();
  return framesIn(subs[0]);
}

SequenceDiff diffRuns(const std::string& refRun, const std::string& candRun, const std::map<std::string, Tolerance>& tol) {
  std::string rd, cd;
  const std::vector<std::string> rf = runFrames(refRun, &rd), cf = runFrames(candRun, &cd);
  if (rf.empty()) fail(refRun, "", "not a run folder (no frame_NNNN folders with a manifest.json, here or in its one subfolder)");
  if (cf.empty()) fail(candRun, "", "not a run folder (no frame_NNNN folders with a manifest.json, here or in its one subfolder)");
  SequenceDiff s;
  for (const std::string& f : rf) {
    s.frames.push_back(f);
    RunDiff d;
    if (std::find(cf.begin(), cf.end(), f) == cf.end()) {
      d.buffers.push_back({"frame", Verdict::kFail, "missing in the candidate run", {}, toleranceFor(tol, "frame")});
      d.verdict = Verdict::kFail;
      d.firstDivergent = "frame";
    } else {
      d = diffPaths((fs::path(rd) / f).string(), (fs::path(cd) / f).string(), tol);
    }
    if (s.firstFailingFrame < 0 && (d.verdict == Verdict::kFail || d.verdict == Verdict::kUnusable)) {
      s.firstFailingFrame = int(s.diffs.size());
      s.firstDivergent = d.firstDivergent;
    }
    s.verdict = int(d.verdict) > int(s.verdict) ? d.verdict : s.verdict;
    s.diffs.push_back(std::move(d));
  }
  return s;
}

SequenceDiff singleDiff(const RunDiff& d) {
  SequenceDiff s;
  s.frames.push_back("");
  s.diffs.push_back(d);
  s.verdict = d.verdict;
  if (d.verdict == Verdict::kFail || d.verdict == Verdict::kUnusable) {
    s.firstFailingFrame = 0;
    s.firstDivergent = d.firstDivergent;
  }
  return s;
}

std::string sequenceTable(const SequenceDiff& s) {
  std::ostringstream os;
  char line[512];
  std::snprintf(line, sizeof line, "%-12s %-9s %-36s %s\n", "frame", "verdict", "first divergent", "worst buffer");
  os << line;
  for (size_t i = 0; i < s.diffs.size(); ++i) {
    const RunDiff& d = s.diffs[i];
    std::snprintf(line, sizeof line, "%-12s %-9s %-36s %s\n", s.frames[i].c_str(), verdictName(d.verdict),
                  d.firstDivergent.empty() ? "-" : d.firstDivergent.c_str(), worstBuffer(d).c_str());
    os << line;
  }
  if (s.firstFailingFrame >= 0)
    os << "the runs part at " << s.frames[size_t(s.firstFailingFrame)] << ": " << s.firstDivergent << " (pipeline order)\n";
  os << "verdict: " << verdictName(s.verdict) << " (" << s.diffs.size() << " frames)\n";
  return os.str();
}

std::string sequenceJson(const SequenceDiff& s) {
  nlohmann::json j;
  j["verdict"] = verdictName(s.verdict);
  j["first_failing_frame"] = s.firstFailingFrame >= 0 ? s.frames[size_t(s.firstFailingFrame)] : "";
  j["first_divergent"] = s.firstDivergent;
  for (size_t i = 0; i < s.diffs.size(); ++i) {
    nlohmann::json f = nlohmann::json::parse(diffJson(s.diffs[i]));
    f["frame"] = s.frames[i];
    j["frames"].push_back(f);
  }
  return j.dump(2);
}

std::string junitXml(const SequenceDiff& s) {
  size_t tests = 0, failures = 0, errors = 0;
  std::ostringstream body;
  for (size_t i = 0; i < s.diffs.size(); ++i) {
    const RunDiff& d = s.diffs[i];
    const std::string suite = s.frames[i].empty() ? "diff" : s.frames[i];
    size_t f = 0, e = 0;
    for (const BufferDiff& b : d.buffers) {
      f += b.verdict == Verdict::kFail;
      e += b.verdict == Verdict::kUnusable;
    }
    body << "  <testsuite name=\"" << xmlEscape(suite) << "\" tests=\"" << d.buffers.size() << "\" failures=\"" << f
         << "\" errors=\"" << e << "\">\n";
    for (const BufferDiff& b : d.buffers) {
      body << "    <testcase classname=\"hairref.diff." << xmlEscape(suite) << "\" name=\"" << xmlEscape(b.name) << "\"";
      double maxUlp = 0;
      uint64_t over = 0;
      for (const FieldDiff& fd : b.fields) {
        maxUlp = std::max(maxUlp, fd.maxUlp);
        over += fd.overTolerance;
      }
      const std::string what = b.message.empty() ? cat(over, " components over tolerance, max ", maxUlp, " ulps") : b.message;
      if (b.verdict == Verdict::kPass) body << "/>\n";
      else if (b.verdict == Verdict::kWarn) body << "><system-out>warn: " << xmlEscape(what) << "</system-out></testcase>\n";
      else if (b.verdict == Verdict::kFail) body << "><failure message=\"" << xmlEscape(what) << "\"/></testcase>\n";
      else body << "><error message=\"" << xmlEscape(what) << "\"/></testcase>\n";
    }
    body << "  </testsuite>\n";
    tests += d.buffers.size();
    failures += f;
    errors += e;
  }
  std::ostringstream os;
  os << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"hairref diff\" tests=\"" << tests << "\" failures=\""
     << failures << "\" errors=\"" << errors << "\">\n"
     << body.str() << "</testsuites>\n";
  return os.str();
}

std::string summaryJson(const SequenceDiff& s, const std::string& ref, const std::string& cand) {
  nlohmann::json j;
  j["reference"] = ref;
  j["candidate"] = cand;
  j["verdict"] = verdictName(s.verdict);
  j["frames"] = s.diffs.size();
  j["first_failing_frame"] = s.firstFailingFrame >= 0 ? s.frames[size_t(s.firstFailingFrame)] : "";
  j["first_divergent"] = s.firstDivergent;
  std::map<std::string, size_t> frames, buffers;
  for (const char* v : {"pass", "warn", "fail", "unusable"}) frames[v] = buffers[v] = 0;
  for (const RunDiff& d : s.diffs) {
    ++frames[verdictName(d.verdict)];
    for (const BufferDiff& b : d.buffers) ++buffers[verdictName(b.verdict)];
  }
  j["frame_verdicts"] = frames;
  j["buffer_verdicts"] = buffers;
  return j.dump(2);
}

std::string htmlReport(const SequenceDiff& s, const std::string& refFrames, const std::string& candFrames,
                       const std::map<std::string, Tolerance>& tol) {
  auto colour = [](Verdict v) {
    return v == Verdict::kPass ? "#cfc" : v == Verdict::kWarn ? "#ffc" : v == Verdict::kFail ? "#fcc" : "#ddd";
  };
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>hairref diff: " << verdictName(s.verdict) << "</title>\n"
    << "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;"
       "font-size:13px}td.n{text-align:right;font-family:monospace}img{image-rendering:pixelated;max-width:100%;border:1px solid #999}"
       "</style></head><body>\n";
  h << "<h1>hairref diff: " << verdictName(s.verdict) << "</h1>\n<p>reference <code>" << xmlEscape(refFrames)
    << "</code><br>candidate <code>" << xmlEscape(candFrames) << "</code></p>\n";
  if (s.firstFailingFrame >= 0)
    h << "<p><b>The runs part at " << xmlEscape(s.frames[size_t(s.firstFailingFrame)]) << "</b>: first divergent buffer "
      << xmlEscape(s.firstDivergent) << " (pipeline order).</p>\n";
  if (s.diffs.size() > 1) {
    h << "<h2>Frames</h2>\n<table><tr><th>frame</th><th>verdict</th><th>first divergent</th><th>worst buffer</th></tr>\n";
    for (size_t i = 0; i < s.diffs.size(); ++i)
      h << "<tr style=\"background:" << colour(s.diffs[i].verdict) << "\"><td>" << xmlEscape(s.frames[i]) << "</td><td>"
        << verdictName(s.diffs[i].verdict) << "</td><td>" << xmlEscape(s.diffs[i].firstDivergent) << "</td><td>"
        << xmlEscape(worstBuffer(s.diffs[i])) << "</td></tr>\n";
    h << "</table>\n";
  }
  const int show = frameToShow(s);
  if (show < 0) return h.str() + "</body></html>\n";
  const RunDiff& d = s.diffs[size_t(show)];
  const std::string frame = s.frames[size_t(show)];
  h << "<h2>Buffers" << (frame.empty() ? "" : " of " + xmlEscape(frame)) << "</h2>\n"
    << "<table><tr><th>buffer</th><th>verdict</th><th>max abs</th><th>max rel</th><th>max ulp</th><th>rms</th><th>over tol</th>"
       "<th>tolerance (reason)</th></tr>\n";
  char num[64];
  auto n = [&](double v) {
    std::snprintf(num, sizeof num, "%.3g", v);
    return std::string(num);
  };
  for (const BufferDiff& b : d.buffers) {
    const std::string tolText = cat(b.tolerance.maxUlp, " ulps or ", b.tolerance.absFloor, "; warn ", b.tolerance.warnUlp, "; ",
                                    b.tolerance.maxFailFraction * 100, "% may exceed (", b.tolerance.reason, ")");
    if (b.fields.empty())
      h << "<tr style=\"background:" << colour(b.verdict) << "\"><td>" << xmlEscape(b.name) << "</td><td>" << verdictName(b.verdict)
        << "</td><td colspan=6>" << xmlEscape(b.message) << "</td></tr>\n";
    for (const FieldDiff& f : b.fields)
      h << "<tr style=\"background:" << colour(b.verdict) << "\"><td>" << xmlEscape(b.name) << "</td><td>" << verdictName(b.verdict)
        << "</td><td class=n>" << n(f.maxAbs) << "</td><td class=n>" << n(f.maxRel) << "</td><td class=n>" << n(f.maxUlp)
        << "</td><td class=n>" << n(f.rms) << "</td><td class=n>" << f.overTolerance << "</td><td>" << xmlEscape(tolText)
        << "</td></tr>\n";
  }
  h << "</table>\n<h2>Worst elements</h2>\n<table><tr><th>buffer</th><th>element</th><th>strand</th><th>vertex</th>"
       "<th>component</th><th>reference</th><th>candidate</th><th>ulps</th></tr>\n";
  for (const BufferDiff& b : d.buffers) {
    if (b.verdict == Verdict::kPass) continue;
    for (const FieldDiff& f : b.fields)
      for (const Worst& w : f.worst)
        h << "<tr><td>" << xmlEscape(b.name) << "</td><td class=n>" << w.element << "</td><td class=n>"
          << (w.strand >= 0 ? cat(w.strand) : "-") << "</td><td class=n>" << (w.vertex >= 0 ? cat(w.vertex) : "-")
          << "</td><td class=n>" << w.component << "</td><td class=n>" << n(w.ref) << "</td><td class=n>" << n(w.cand)
          << "</td><td class=n>" << n(w.ulps) << "</td></tr>\n";
  }
  h << "</table>\n";
  // The difference pictures of that frame, inlined.
  const std::string refFrame = frame.empty() ? refFrames : (fs::path(refFrames) / frame).string();
  const std::string candFrame = frame.empty() ? candFrames : (fs::path(candFrames) / frame).string();
  if (fs::is_directory(refFrame) && fs::is_directory(candFrame)) {
    const fs::path pics = fs::temp_directory_path() / cat("hairref_report_", std::hash<std::string>{}(refFrame + candFrame));
    fs::remove_all(pics);
    try {
      writeDiffPictures(refFrame, candFrame, d, pics.string(), tol);
    } catch (const Error&) {
      // Pictures are a help, not the verdict: a frame whose buffers cannot be drawn has none.
    }
    std::vector<fs::path> pngs;
    if (fs::exists(pics))
      for (const auto& e : fs::directory_iterator(pics))
        if (e.path().extension() == ".png") pngs.push_back(e.path());
    std::sort(pngs.begin(), pngs.end());
    if (!pngs.empty()) h << "<h2>Difference pictures</h2>\n";
    for (const fs::path& p : pngs)
      h << "<h3>" << xmlEscape(p.filename().string()) << "</h3>\n<img alt=\"" << xmlEscape(p.filename().string())
        << "\" src=\"data:image/png;base64," << base64(readWholeFile(p.string())) << "\">\n";
    fs::remove_all(pics);
    h << "<p>image_diff.png: |candidate - reference| x 10 per pixel. &lt;buffer&gt;_strands.png: a row per strand, a column per "
         "vertex, brightness the log2 of the ulp error, red beyond the warn bound.</p>\n";
  }
  h << "</body></html>\n";
  return h.str();
}

std::string writeStrandsUsda(const std::string& refFrame, const std::string& candFrame, const RunDiff& d,
                             const std::map<std::string, Tolerance>& tol, const std::string& path) {
  const nlohmann::json m = nlohmann::json::parse(readWholeFile((fs::path(refFrame) / "manifest.json").string()));
  std::map<std::string, std::string> indexedBy;
  std::vector<std::string> order;
  for (const auto& b : m["buffers"]) {
    const std::string ix = b.value("indexed_by", std::string());
    if (ix.empty()) continue;
    indexedBy[b["name"].get<std::string>()] = ix;
    order.push_back(b["name"].get<std::string>());
  }
  auto usable = [&](const std::string& n) {
    if (!indexedBy.count(n) || !fs::exists(fs::path(candFrame) / (n + ".npy"))) return false;
    const Buffer b = readNpy((fs::path(refFrame) / (n + ".npy")).string());
    const FormatInfo& fi = formatInfo(b.layout.fields[0].format);
    return fi.kind == 'f' && fi.componentBytes == 4 && fi.components >= 3 && b.layout.stride == uint32_t(4 * fi.components);
  };
  std::string name;
  if (usable(d.firstDivergent)) name = d.firstDivergent;
  else if (usable("particlePositions")) name = "particlePositions";
  else
    for (const std::string& n : order)
      if (name.empty() && usable(n)) name = n;
  if (name.empty()) fail(refFrame, "manifest.json", "no strand-indexed float buffer of 3 or 4 components to export");
  const Buffer a = readNpy((fs::path(refFrame) / (name + ".npy")).string());
  const Buffer b = readNpy((fs::path(candFrame) / (name + ".npy")).string());
  const Buffer off = readNpy((fs::path(refFrame) / (indexedBy[name] + ".npy")).string());
  if (a.count != b.count) fail(candFrame, name, cat("has ", b.count, " elements, the reference ", a.count));
  const int comps = formatInfo(a.layout.fields[0].format).components;
  const uint32_t* o = off.as<uint32_t>();
  const size_t strands = off.count - 1;
  if (off.count < 2 || o[strands] != a.count) fail(refFrame, indexedBy[name], cat("does not index ", name, "'s ", a.count, " elements"));
  const Tolerance& t = toleranceFor(tol, name);
  std::ostringstream u;
  u << "#usda 1.0\n(\n    doc = \"hairref diff: " << name << " of " << refFrame << " (reference) and " << candFrame
    << " (candidate); primvars:error = the largest component difference per vertex\"\n    upAxis = \"Y\"\n)\n\n"
    << "def Xform \"hairref\"\n{\n";
  std::vector<float> err(a.count, 0.0f);
  std::vector<bool> beyond(a.count, false);
  for (uint64_t v = 0; v < a.count; ++v)
    for (int c = 0; c < 3; ++c) {
      const float x = a.as<float>()[v * uint64_t(comps) + uint64_t(c)], y = b.as<float>()[v * uint64_t(comps) + uint64_t(c)];
      const float e = std::fabs(x - y);
      err[v] = std::max(err[v], std::isnan(e) ? INFINITY : e);
      beyond[v] = beyond[v] || (std::isnan(e) || (e > t.absFloor && ulpDistance(x, y) > t.warnUlp));
    }
  for (int side = 0; side < 2; ++side) {
    const Buffer& p = side == 0 ? a : b;
    u << "    def BasisCurves \"" << (side == 0 ? "reference" : "candidate") << "\"\n    {\n        uniform token type = \"linear\"\n"
      << "        int[] curveVertexCounts = [";
    for (size_t s = 0; s < strands; ++s) u << (s ? ", " : "") << o[s + 1] - o[s];
    u << "]\n        point3f[] points = [";
    for (uint64_t v = 0; v < p.count; ++v) {
      const float* q = p.as<float>() + v * uint64_t(comps);
      u << (v ? ", " : "") << "(" << q[0] << ", " << q[1] << ", " << q[2] << ")";
    }
    u << "]\n        float[] widths = [0.02] (\n            interpolation = \"constant\"\n        )\n";
    u << "        float[] primvars:error = [";
    for (uint64_t v = 0; v < p.count; ++v) u << (v ? ", " : "") << (std::isfinite(err[v]) ? err[v] : 1e30f);
    u << "] (\n            interpolation = \"vertex\"\n        )\n        color3f[] primvars:displayColor = [";
    for (uint64_t v = 0; v < p.count; ++v) u << (v ? ", " : "") << (beyond[v] ? "(1, 0, 0)" : side == 0 ? "(0.6, 0.6, 0.6)" : "(0.3, 0.5, 0.9)");
    u << "] (\n            interpolation = \"vertex\"\n        )\n    }\n";
  }
  u << "}\n";
  std::ofstream f(path);
  if (!f) fail(path, "", "cannot write the .usda file");
  f << u.str();
  return name;
}

}  // namespace hairref
