#include "oracle/calibrate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/text.h"
#include "oracle/report.h"

namespace hairref {

namespace fs = std::filesystem;

namespace {

// Vectors are judged against their length, scalars against the field's scale.
TolUnit unitFor(const std::string& formatName) {
  Format f;
  if (!parseFormat(formatName, &f)) return TolUnit::kScale;
  return formatInfo(f).components >= 2 ? TolUnit::kVector : TolUnit::kScale;
}

// Integer buffers (offsets, counts, indices) have no rounding: their bound is what was
// measured, 0 when nothing differed, never the 1-unit floor of the float buffers.
bool isInteger(const std::string& formatName) {
  Format f;
  return parseFormat(formatName, &f) && (formatInfo(f).kind == 'u' || formatInfo(f).kind == 'i');
}

// The smallest bucket bound that leaves at most `fraction` of n components above it.
int quantileBucket(const std::vector<uint64_t>& h, uint64_t n, double fraction) {
  uint64_t above = n;
  for (int b = 0; b < int(h.size()); ++b) {
    above -= h[size_t(b)];
    if (double(above) <= fraction * double(n)) return b;
  }
  return int(h.size()) - 1;
}

double shareUpTo(const std::vector<uint64_t>& h, double units) {
  uint64_t n = 0, in = 0;
  for (size_t b = 0; b < h.size(); ++b) {
    n += h[b];
    if (errBucketUpper(int(b)) <= units) in += h[b];
  }
  return n ? double(in) / double(n) : 1.0;
}

std::string unitWords(const Tolerance& t) {
  return cat(t.unit == TolUnit::kVector ? "ulps of the vector's length" : "ulps of the buffer's scale",
             t.ulpFormat ? cat(" (", formatInfo(*t.ulpFormat).name, " steps)") : std::string());
}

}  // namespace

Calibration calibrate(const std::vector<CalibrationPair>& pairs, const std::map<std::string, Tolerance>& base, double margin,
                      const std::string& mode) {
  if (pairs.empty()) throw Error("calibrate: no runs given");
  if (!(margin >= 1)) throw Error(cat("calibrate: margin ", margin, " (at least 1: warn at margin x the measured)"));
  Calibration c;
  c.margin = margin;
  c.mode = mode;
  // The measuring tolerances: every buffer of each pair's first reference frame (the
  // pipeline's order, the first pair's first) in its unit, with no absolute floor, so each
  // difference is counted as it is.
  std::map<std::string, Tolerance> measure = base;
  std::vector<std::string> order;
  std::map<std::string, bool> integer;
  auto add = [&](const std::string& name, TolUnit unit) {
    if (std::find(order.begin(), order.end(), name) != order.end()) return;
    Tolerance t = toleranceFor(base, name);
    t.unit = unit;
    t.absFloor = 0;
    measure[name] = t;
    order.push_back(name);
  };
  for (const CalibrationPair& p : pairs) {
    std::string rd;
    const std::vector<std::string> first = runFrames(p.reference, &rd);
    if (first.empty()) fail(p.reference, "", "not a run folder (no frame_NNNN folders with a manifest.json)");
    const nlohmann::json manifest = nlohmann::json::parse(readWholeFile((fs::path(rd) / first[0] / "manifest.json").string()));
    for (const auto& b : manifest.at("buffers")) {
      const std::string format = b.at("fields").at(0).at("format").get<std::string>();
      add(b.at("name").get<std::string>(), unitFor(format));
      integer[b.at("name").get<std::string>()] = isInteger(format);
    }
    if (manifest.contains("image") && manifest["image"].is_object() && fs::exists(fs::path(rd) / first[0] / "image.npy")) {
      add("image", TolUnit::kScale);
      add("coverage", TolUnit::kScale);
    }
  }
  std::map<std::string, BufferCalibration> cal;
  for (const CalibrationPair& p : pairs) {
    c.candidates.push_back(p.candidate);
    std::string rd, cd;
    const std::vector<std::string> rf = runFrames(p.reference, &rd), cf = runFrames(p.run, &cd);
    if (rf.empty()) fail(p.reference, "", "not a run folder");
    if (cf.empty()) fail(p.run, "", "not a run folder");
    uint64_t shared = 0;
    for (const std::string& f : rf) {
      if (std::find(cf.begin(), cf.end(), f) == cf.end()) continue;
      ++shared;
      ++c.framePairs;
      const RunDiff d = diffPaths((fs::path(rd) / f).string(), (fs::path(cd) / f).string(), measure);
      for (const BufferDiff& bd : d.buffers) {
        if (bd.verdict == Verdict::kUnusable)
          throw Error(cat("calibrate: ", p.candidate, " ", f, ": ", bd.name, " is unusable: ", bd.message));
        if (!measure.count(bd.name)) continue;
        BufferCalibration& b = cal[bd.name];
        b.buffer = bd.name;
        b.unit = measure[bd.name].unit;
        if (b.pooled.empty()) b.pooled.assign(kErrBuckets, 0);
        std::vector<uint64_t> h(kErrBuckets, 0);
        uint64_t n = 0;
        for (const FieldDiff& fd : bd.fields) {
          for (int k = 0; k < kErrBuckets; ++k) h[size_t(k)] += fd.errLog2[size_t(k)];
          // Components non-finite on one side only are counted apart (the table shows them)
          // and left out of the quantile: a harmless build's NaN must not stretch a bound
          // to "anything finite passes".
          const uint64_t oneSided = fd.nanCand + fd.nanRef - 2 * fd.nanBoth + (fd.infCand > fd.infRef ? fd.infCand - fd.infRef : fd.infRef - fd.infCand);
          b.nonFinite += oneSided;
          n += fd.components - oneSided;
        }
        for (int k = 0; k < kErrBuckets; ++k) b.pooled[size_t(k)] += h[size_t(k)];
        b.components += n;
        ++b.frames;
        const double q = errBucketUpper(quantileBucket(h, n, measure[bd.name].maxFailFraction));
        if (b.at.empty() || q > b.quantile) {
          b.quantile = q;
          b.at = p.candidate + " " + f;
        }
      }
    }
    if (!shared) throw Error(cat("calibrate: ", p.reference, " and ", p.run, " have no frame in common"));
  }
  for (const std::string& name : order) {
    if (!cal.count(name)) continue;
    BufferCalibration b = cal[name];
    const Tolerance& m = measure[name];
    Tolerance t;
    t.unit = b.unit;
    t.ulpFormat = m.ulpFormat;
    t.absFloor = 0;
    t.maxUlp = integer[name] ? b.quantile : std::max(1.0, b.quantile);
    t.warnUlp = t.maxUlp * margin;
    t.maxFailFraction = m.maxFailFraction;
    std::ostringstream r;
    r << "calibrated (" << mode << "): " << b.frames << " frames of ";
    for (size_t i = 0; i < c.candidates.size(); ++i) r << (i ? ", " : "") << c.candidates[i];
    r << "; " << (m.maxFailFraction > 0 ? cat("the ", (1 - m.maxFailFraction) * 100, "% quantile") : std::string("the largest difference"))
       << " was " << b.quantile << " " << unitWords(t) << " (" << b.at << "); pass that, warn " << margin << "x";
    if (m.maxFailFraction > 0) r << ", " << m.maxFailFraction * 100 << "% of components may go further (the default's share)";
    t.reason = r.str();
    b.tolerance = t;
    c.buffers.push_back(b);
  }
  return c;
}

std::string calibrationJson(const Calibration& c) {
  nlohmann::ordered_json j;
  for (const BufferCalibration& b : c.buffers) {
    j[b.buffer] = {{"unit", tolUnitName(b.tolerance.unit)}, {"max_ulp", b.tolerance.maxUlp}, {"abs_floor", b.tolerance.absFloor},
                   {"warn_ulp", b.tolerance.warnUlp}, {"max_fail_fraction", b.tolerance.maxFailFraction}, {"reason", b.tolerance.reason}};
    if (b.tolerance.ulpFormat) j[b.buffer]["ulp_format"] = formatInfo(*b.tolerance.ulpFormat).name;
  }
  return j.dump(2) + "\n";
}

std::string calibrationTable(const Calibration& c) {
  std::ostringstream os;
  os << "Calibration (" << c.mode << "), " << c.framePairs << " frame pairs of ";
  for (size_t i = 0; i < c.candidates.size(); ++i) os << (i ? ", " : "") << c.candidates[i];
  os << "; margin " << c.margin << ". Differences in the unit's ulps (vector: of the element's length; scale: of the buffer's "
        "largest value); shares of all components.\n\n"
     << "| buffer | unit | frames | = 0 | <= 1 | <= 16 | <= 256 | <= 4096 | largest | Q | measured at | pass | warn |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char line[640];
  for (const BufferCalibration& b : c.buffers) {
    int top = 0;
    for (int k = 0; k < kErrBuckets; ++k)
      if (b.pooled[size_t(k)]) top = k;
    const double zero = b.components ? double(b.pooled[0]) / double(b.components) : 1.0;
    std::snprintf(line, sizeof line, "| %s | %s | %llu | %.4f | %.4f | %.4f | %.4f | %.6f | %.3g | %.3g | %s | %.3g | %.3g |%s\n",
                  b.buffer.c_str(), tolUnitName(b.unit), (unsigned long long)b.frames, zero, shareUpTo(b.pooled, 1),
                  shareUpTo(b.pooled, 16), shareUpTo(b.pooled, 256), shareUpTo(b.pooled, 4096), errBucketUpper(top), b.quantile,
                  b.at.c_str(), b.tolerance.maxUlp, b.tolerance.warnUlp,
                  b.nonFinite ? cat(" ", b.nonFinite, " non-finite in one run only").c_str() : "");
    os << line;
  }
  return os.str();
}

}  // namespace hairref
