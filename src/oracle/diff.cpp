#include "oracle/diff.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/exr.h"
#include "io/image_io.h"
#include "io/npy.h"
#include "io/text.h"

namespace fs = std::filesystem;

namespace hairref {

const char* verdictName(Verdict v) {
  switch (v) {
    case Verdict::kPass: return "pass";
    case Verdict::kWarn: return "warn";
    case Verdict::kFail: return "fail";
    case Verdict::kUnusable: return "unusable";
  }
  return "?";
}

double ulpDistance(float a, float b) {
  if (a == b) return 0;
  int32_t ia, ib;
  std::memcpy(&ia, &a, 4);
  std::memcpy(&ib, &b, 4);
  // Map the sign-magnitude bit patterns onto a monotone integer line.
  int64_t oa = ia < 0 ? int64_t(int32_t(0x80000000u)) - int64_t(ia) : int64_t(ia);
  int64_t ob = ib < 0 ? int64_t(int32_t(0x80000000u)) - int64_t(ib) : int64_t(ib);
  return double(oa > ob ? oa - ob : ob - oa);
}

const char* tolUnitName(TolUnit u) {
  switch (u) {
    case TolUnit::kComponent: return "component";
    case TolUnit::kVector: return "vector";
    case TolUnit::kScale: return "scale";
  }
  return "?";
}

int errBucket(double units) {
  if (!(units > 0)) return 0;
  if (!std::isfinite(units)) return kErrBuckets - 1;
  const int k = int(std::ceil(std::log2(units))) - kErrLog2Min + 1;
  return std::clamp(k, 1, kErrBuckets - 1);
}

double errBucketUpper(int b) { return b <= 0 ? 0.0 : std::ldexp(1.0, b - 1 + kErrLog2Min); }

namespace {

// The ulp of magnitude m in the field's format (TolUnit).
double formatUlp(const FormatInfo& fi, double m) {
  if (fi.kind == 'n') return 1.0 / 255.0;
  if (fi.kind == 'u' || fi.kind == 'i') return 1.0;
  const int mant = fi.componentBytes == 8 ? 52 : fi.componentBytes == 4 ? 23 : 10;
  const int minExp = fi.componentBytes == 8 ? -1022 : fi.componentBytes == 4 ? -126 : -14;
  int e = minExp + 1;  // zero (or no finite value): the format's smallest normal step
  if (m > 0 && std::isfinite(m)) std::frexp(m, &e);  // m in [2^(e-1), 2^e)
  return std::ldexp(1.0, std::max(e - 1, minExp) - mant);
}

float halfToFloat(uint16_t h) {
  uint32_t sign = uint32_t(h & 0x8000) << 16, exp = (h >> 10) & 0x1F, man = h & 0x3FF, bits;
  if (exp == 0) {
    if (man == 0) bits = sign;
    else {
      int e = -1;
      do { ++e; man <<= 1; } while (!(man & 0x400));
      bits = sign | uint32_t(127 - 15 - e) << 23 | (man & 0x3FF) << 13;
    }
  } else if (exp == 31) {
    bits = sign | 0x7F800000u | man << 13;
  } else {
    bits = sign | (exp + 127 - 15) << 23 | man << 13;
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

double component(const Buffer& b, uint64_t e, const Field& f, int c) {
  const FormatInfo& fi = formatInfo(f.format);
  const std::byte* p = b.data.data() + e * b.layout.stride + f.offset + size_t(c) * size_t(fi.componentBytes);
  switch (fi.kind) {
    case 'f':
      if (fi.componentBytes == 4) { float v; std::memcpy(&v, p, 4); return v; }
      if (fi.componentBytes == 8) { double v; std::memcpy(&v, p, 8); return v; }
      { uint16_t v; std::memcpy(&v, p, 2); return halfToFloat(v); }
    case 'u': { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case 'i': { int32_t v; std::memcpy(&v, p, 4); return v; }
    case 'n': return double(uint8_t(*p)) / 255.0;
  }
  return 0;
}

// A field's largest finite reference magnitude, as the ulp of its format (TolUnit::kScale).
double fieldScaleUlp(const Buffer& b, const Field& f, const std::optional<Format>& ulpFormat) {
  const FormatInfo& fi = formatInfo(f.format);
  double m = 0;
  for (uint64_t e = 0; e < b.count; ++e)
    for (int c = 0; c < fi.components; ++c)
      if (const double a = std::abs(component(b, e, f, c)); std::isfinite(a)) m = std::max(m, a);
  return formatUlp(formatInfo(ulpFormat.value_or(f.format)), m);
}

// The ulp a difference at element e is counted in (kComponent: unused, 0).
double elementUlp(const Buffer& b, uint64_t e, const Field& f, TolUnit u, double scaleUlp, const std::optional<Format>& ulpFormat) {
  if (u == TolUnit::kScale) return scaleUlp;
  if (u != TolUnit::kVector) return 0;
  const FormatInfo& fi = formatInfo(f.format);
  double len2 = 0;
  for (int c = 0; c < fi.components; ++c)
    if (const double a = component(b, e, f, c); std::isfinite(a)) len2 += a * a;
  return formatUlp(formatInfo(ulpFormat.value_or(f.format)), std::sqrt(len2));
}

// Two finite values apart, in the tolerance's units.
double unitsApart(double a, double b, TolUnit u, double ulp) {
  return u == TolUnit::kComponent ? ulpDistance(float(a), float(b)) : std::abs(a - b) / ulp;
}

int bucket(double ulps) {
  if (ulps == 0) return 0;
  if (ulps <= 1) return 1;
  if (ulps <= 4) return 2;
  if (ulps <= 16) return 3;
  if (ulps <= 256) return 4;
  if (ulps <= 4096) return 5;
  return 6;
}

}  // namespace

BufferDiff diffBuffers(const Buffer& ref, const Buffer& cand, const Tolerance& tol, const Buffer* offsets, int worstCount) {
  BufferDiff d;
  d.name = ref.name;
  d.tolerance = tol;
  auto unusable = [&](const std::string& m) { d.verdict = Verdict::kUnusable; d.message = m; return d; };
  if (cand.count != ref.count) return unusable(cat("candidate has ", cand.count, " elements, the reference ", ref.count));
  if (cand.data.size() != cand.count * cand.layout.stride) return unusable("candidate data size disagrees with its layout (truncated?)");
  std::vector<const Field*> cf;
  for (const Field& f : ref.layout.fields) {
    const Field* m = nullptr;
    for (const Field& g : cand.layout.fields)
      if (g.name == f.name || cand.layout.fields.size() == 1) m = &g;
    if (!m) return unusable("candidate has no field '" + f.name + "'");
    if (formatInfo(m->format).components != formatInfo(f.format).components)
      return unusable(cat("field '", f.name, "' has ", formatInfo(m->format).components, " components in the candidate, ",
                          formatInfo(f.format).components, " in the reference"));
    cf.push_back(m);
  }
  std::vector<uint32_t> off;
  if (offsets && offsets->count > 0) {
    off.resize(offsets->count);
    for (uint64_t i = 0; i < offsets->count; ++i) off[i] = uint32_t(component(*offsets, i, offsets->layout.fields[0], 0));
    if (off.back() != ref.count) off.clear();  // not indexed by these offsets
  }
  uint64_t beyondWarn = 0, total = 0, nanRefOnly = 0;
  for (size_t fi = 0; fi < ref.layout.fields.size(); ++fi) {
    const Field& f = ref.layout.fields[fi];
    FieldDiff fd;
    fd.field = f.name;
    fd.ulpHistogram.assign(7, 0);
    fd.errLog2.assign(kErrBuckets, 0);
    const FormatInfo& info = formatInfo(f.format);
    const int comps = info.components;
    double sumSq = 0;
    const double scaleUlp = tol.unit == TolUnit::kScale ? fieldScaleUlp(ref, f, tol.ulpFormat) : 0.0;
    for (uint64_t e = 0; e < ref.count; ++e) {
      const double unitUlp = elementUlp(ref, e, f, tol.unit, scaleUlp, tol.ulpFormat);
      for (int c = 0; c < comps; ++c) {
        double a = component(ref, e, f, c), b = component(cand, e, *cf[fi], c);
        ++fd.components;
        if (std::isnan(a)) ++fd.nanRef;
        if (std::isnan(b)) ++fd.nanCand;
        if (std::isinf(a)) ++fd.infRef;
        if (std::isinf(b)) ++fd.infCand;
        double ulps, ad;
        if (std::isnan(a) && !std::isnan(b)) {
          // The reference's own NaN (an ill-conditioned rule, e.g. the SDK's asin of a sine
          // rounded past 1): nothing to judge the candidate against. It warns, never fails,
          // and is counted apart; every other component is judged as usual.
          ++fd.nanRefOnly;
          ++fd.overTolerance;
          continue;
        }
        if (std::isnan(a) && std::isnan(b)) { ulps = 0; ad = 0; ++fd.nanBoth; }
        else if (!std::isfinite(a) || !std::isfinite(b)) { ulps = a == b ? 0 : std::numeric_limits<double>::infinity(); ad = ulps; }
        else { ad = std::abs(a - b); ulps = unitsApart(a, b, tol.unit, unitUlp); }
        const double rel = ad / std::max(std::abs(a), 1e-30);
        fd.maxAbs = std::max(fd.maxAbs, ad);
        if (std::isfinite(rel)) fd.maxRel = std::max(fd.maxRel, rel);
        fd.maxUlp = std::max(fd.maxUlp, ulps);
        if (std::isfinite(ad)) sumSq += ad * ad;
        ++fd.ulpHistogram[size_t(bucket(ulps))];
        const bool ok = ulps <= tol.maxUlp || ad <= tol.absFloor;
        if (std::isfinite(ulps)) ++fd.errLog2[size_t(ad <= tol.absFloor ? 0 : errBucket(ulps))];  // non-finite: counted apart
        if (!ok) ++fd.overTolerance;
        if (!ok && !(ulps <= tol.warnUlp)) ++fd.overWarn;
        if (!ok && (int(fd.worst.size()) < worstCount || ulps > fd.worst.back().ulps)) {
          Worst w{e, c, -1, -1, a, b, ulps};
          if (!off.empty()) {
            auto it = std::upper_bound(off.begin(), off.end(), uint32_t(e));
            w.strand = int64_t(it - off.begin()) - 1;
            w.vertex = int64_t(e) - int64_t(off[size_t(w.strand)]);
          }
          fd.worst.push_back(w);
          std::sort(fd.worst.begin(), fd.worst.end(), [](const Worst& x, const Worst& y) { return x.ulps > y.ulps; });
          if (int(fd.worst.size()) > worstCount) fd.worst.pop_back();
        }
      }
    }
    fd.rms = fd.components ? std::sqrt(sumSq / double(fd.components)) : 0.0;
    beyondWarn += fd.overWarn;
    nanRefOnly += fd.nanRefOnly;
    total += fd.components;
    if (fd.overTolerance > 0 && d.verdict == Verdict::kPass) d.verdict = Verdict::kWarn;
    d.fields.push_back(fd);
  }
  if (total && double(nanRefOnly) > std::max(tol.maxFailFraction, 1e-3) * double(total)) {
    // More of the reference is NaN than any rounding explains: the reference is broken.
    d.verdict = Verdict::kUnusable;
    d.message = cat("the reference is NaN at ", nanRefOnly, " of ", total, " components the candidate has finite: a broken reference");
    return d;
  }
  if (total && double(beyondWarn) > tol.maxFailFraction * double(total)) {
    d.verdict = Verdict::kFail;
    for (auto& fd : d.fields)
      if (!fd.worst.empty()) {
        const Worst& w = fd.worst.front();
        d.message = cat(fd.overWarn, " of ", fd.components, " components beyond ", tol.warnUlp,
                        tol.unit == TolUnit::kComponent ? " ulps" : cat(" ulps of the ", tolUnitName(tol.unit)), "; worst: element ", w.element,
                        w.strand >= 0 ? cat(" (strand ", w.strand, ", vertex ", w.vertex, ")") : std::string(), " component ",
                        w.component, ": reference ", w.ref, ", candidate ", w.cand);
        break;
      }
  }
  return d;
}

std::map<std::string, Tolerance> defaultTolerances() {
  std::map<std::string, Tolerance> t;
  t["*"] = {16, 1e-6, 4096, 0.0,
            "float32 rounding: reorderings and FMA contraction move a value by a few ulps; 16 ulps pass, up to 4096 "
            "(2.4e-4 relative) warn, any component beyond fails (one vertex 1% off is ~1e5 ulps)"};
  // Unit vectors: a component near zero carries the vector's rounding (~1e-7 of its unit
  // length), not its own, so an absolute floor at a few hundred ulps of 1.0 applies.
  t["~Tangent"] = {16, 2e-5, 4096, 0.0,
                   "unit tangents: components near zero are judged against the vector's length 1 (2e-5 = 168 ulps of 1.0; "
                   "an approximate rsqrt moves a normalized component by ~1e-6)"};
  t["~Frame"] = t["~Tangent"];
  t["~Frame"].reason = "unit frame axes: as for tangents";
  // The sdk11 frames rotate by asin(|x0 x x1|) each step; a GPU's asin is a polynomial, not
  // the C library's (lavapipe: 3.9e-4 at worst, VulkanRunner.TranscendentalsAgainstTheCLibrary;
  // fxc expands asin into one as well). Measured, the Vulkan build against the CPU on the
  // SDK asset over 30 moving frames (docs/gpu.md): frames 4.4e-4, tessellated frames
  // 2.5e-3 (Gram-Schmidt of a y nearly along the chord), interpolated positions 2.4e-3
  // (clump offsets along those frames). The floors are 4x those.
  // The SDK's asin(|x0 x x1|) goes NaN where the sine rounds past 1 (nearly perpendicular
  // segments, docs/sdk11.md "Fix options"); whose rounding crosses 1 differs between
  // correct builds, so a few axes may be NaN on one side only: 60 of 32,172 components
  // (0.19%) on the calibration's held-out head of seed 4. 0.5% may go beyond the warn bound.
  t["g_coordinateFrames"] = {16, 2e-3, 4096, 0.005,
                             "sdk11 frames (unit axes): GPU asin is a polynomial (4.4e-4 measured on lavapipe over 30 frames, 4x margin); "
                             "0.5% of components may go further: the SDK's asin goes NaN where a sine rounds past 1, on either side (0.19% measured)"};
  t["g_tessellatedCoordinateFrames"] = {16, 1e-2, 4096, 0.005,
                                        "tessellated sdk11 frames: the simulated frames' asin error through Gram-Schmidt (2.5e-3 measured, 4x margin); "
                                        "0.5% may go further, as for the simulated frames"};
  t["g_InterpolatedPositionAndWidth"] = {16, 1e-2, 4096, 0.0,
                                         "interpolated positions (hair units, head ~10): clump offsets along the tessellated frames; 2.4e-3 measured, 4x margin"};
  // The wind's textures hold R16 half floats, whose ulp is 2^13 float32 ulps: one rounding
  // step apart is 8,192 "ulps" here. The impulse's exp is the driver's (lavapipe 1.8e-7 off
  // the C library's), so a texel lands one step away, and the advection carries and grows
  // that: over 30 frames of the SDK asset at most 64 half steps beyond 0.04% of texels.
  const Tolerance r16 = {32768, 4e-6, 524288, 0.001,
                         "R16 texels: pass 4 half-float steps (2^13 float ulps each; floor 4e-6, 64 of the smallest steps), warn 64; "
                         "0.1% may go further (0.04% measured over 30 frames: the driver's exp moves a texel one step and advection grows it)"};
  Tolerance r16h = r16;
  r16h.ulpFormat = Format::R16_FLOAT;  // the texels' own steps for the calibrated units
  t["RENDER_TARGET_PRESSURE"] = r16h;
  t["g_FluidVelocityTexture"] = r16h;
  // The frame's inputs inherit those differences: the light-view depth of the hair moves
  // with the positions, a texel at a strip's edge can flip to empty, and a PCF tap (1/36)
  // flips where a depth crosses the comparison (measured on the SDK asset: z 2.4e-3, 2 of
  // 1M texels emptied, 0.04% of vertices off by a tap or more).
  t["g_ShadowMap"] = {16, 1e-2, 4096, 1e-4,
                      "light-view depth of the hair: positions move by 2.4e-3 (4x margin); 0.01% of texels may flip at strip edges (2 of 1M measured)"};
  t["g_HairVertexShadow"] = {16, 0.03, 4096, 0.002,
                             "ShadowPCF per vertex: one tap (1/36 = 0.028) may flip anywhere; more on 0.2% of vertices (0.04% measured)"};
  t["coverage"] = {16, 1e-6, 4096, 0.001,
                   "hair coverage in 1/8 steps (8x MSAA): a sample at a strip's edge flips when a vertex moves by 1e-4; 0.1% of pixels may"};
  t["image"] = {64, 1e-4, 1 << 20, 0.001,
                "linear colour: shading uses pow/exp from the C library (rule N7) and ray hits flip at edges; 0.1% of "
                "pixel components may differ more (silhouette samples)", TolUnit::kComponent, Format::R8_UNORM};
  return t;
}

std::map<std::string, Tolerance> tolerancesForMode(const std::string& mode) {
  auto t = defaultTolerances();
  if (mode == "frame" || mode == "sequence") return t;
  if (mode != "one-step") throw Error(cat("diff mode '", mode, "' (one-step, frame or sequence)"));
  // After one step from the same state (measured by tests/discrimination_test.cpp's harmless
  // variants from moving states), rounding-level changes stay within tens of ulps.
  t["*"] = {32, 1e-6, 256, 0.0,
            "one step from the same state: FMA, reassociation and an approximate rsqrt through 20 iterations move a value by at "
            "most ~30 ulps (measured); dt 0.1001 moves positions ~400"};
  return t;
}

std::map<std::string, Tolerance> loadTolerances(const std::string& path, std::map<std::string, Tolerance> t) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(readWholeFile(path));
  } catch (const nlohmann::json::exception& e) {
    fail(path, "", std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) fail(path, "", "tolerances are a JSON object of buffer names");
  for (auto& [name, v] : j.items()) {
    if (!v.is_object()) fail(path, name, "a tolerance is an object {\"max_ulp\", ..., \"reason\"}");
    Tolerance x = t.count(name) ? t[name] : t["*"];
    try {
    x.maxUlp = v.value("max_ulp", x.maxUlp);
    x.absFloor = v.value("abs_floor", x.absFloor);
    x.warnUlp = v.value("warn_ulp", x.warnUlp);
    x.maxFailFraction = v.value("max_fail_fraction", x.maxFailFraction);
    const std::string unit = v.value("unit", std::string(tolUnitName(x.unit)));
    if (unit == "component") x.unit = TolUnit::kComponent;
    else if (unit == "vector") x.unit = TolUnit::kVector;
    else if (unit == "scale") x.unit = TolUnit::kScale;
    else fail(path, name, cat("unit '", unit, "' (component, vector or scale)"));
    if (v.contains("ulp_format")) {
      Format f;
      const std::string fn = v["ulp_format"].is_string() ? v["ulp_format"].get<std::string>() : std::string("?");
      if (!parseFormat(fn, &f)) fail(path, name, cat("ulp_format '", fn, "' is not a format (R16_FLOAT, R8_UNORM, R32_FLOAT, ...)"));
      x.ulpFormat = f;
    }
    x.reason = v.value("reason", std::string());
    } catch (const nlohmann::json::exception& e) {
      fail(path, name, std::string("a value of the wrong type: ") + e.what());
    }
    if (x.reason.empty()) fail(path, name, "every tolerance needs a \"reason\"");
    t[name] = x;
  }
  return t;
}

const Tolerance& toleranceFor(const std::map<std::string, Tolerance>& t, const std::string& b) {
  auto it = t.find(b);
  if (it != t.end()) return it->second;
  for (auto& [k, v] : t)  // "~part": any buffer whose name contains part
    if (k.size() > 1 && k[0] == '~' && b.find(k.substr(1)) != std::string::npos) return v;
  return t.at("*");
}

Buffer readRawBuffer(const std::string& bin, const std::string& layoutPath, const Buffer* like) {
  nlohmann::json j = nlohmann::json::object();
  if (!(like && layoutPath == "reference")) {
    try {
      j = nlohmann::json::parse(readWholeFile(layoutPath));
    } catch (const nlohmann::json::exception& e) {
      fail(layoutPath, "", std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) fail(layoutPath, "", "a layout is a JSON object");
  }
  Buffer b;
  uint64_t end = 0;
  try {  // a value of the wrong JSON type is an error naming the file, like a wrong value
    b.name = j.value("name", like ? like->name : fs::path(bin).stem().string());
    b.indexedBy = j.value("indexed_by", like ? like->indexedBy : std::string());
    if (!j.contains("fields") && like) {
      b.layout.fields = like->layout.fields;
      for (const Field& f : b.layout.fields) end = std::max(end, uint64_t(f.offset) + formatBytes(f.format));
    } else {
      if (!j.contains("fields") || !j["fields"].is_array())
        fail(layoutPath, "", "a layout needs a \"fields\" array (or diff a reference .npy, whose fields it takes)");
      for (auto& f : j["fields"]) {
        Format fmt;
        std::string fname = f.value("format", std::string());
        if (!parseFormat(fname, &fmt)) fail(layoutPath, f.value("name", std::string("?")), "unknown format " + quoteText(fname));
        const uint64_t offset = f.value("offset", end);
        if (offset > 65536) fail(layoutPath, f.value("name", std::string("?")), cat("offset ", offset, " is past any element (64 KB)"));
        b.layout.fields.push_back({f.value("name", std::string("value")), fmt, uint32_t(offset)});
        end = std::max(end, offset + formatBytes(fmt));
      }
    }
    if (!j.contains("count") && !like) fail(layoutPath, "", "a layout needs \"count\" (or diff a reference .npy, whose count it takes)");
    b.count = j.contains("count") ? j["count"].get<uint64_t>() : like->count;
    const uint64_t stride = j.value("stride", like && !j.contains("fields") ? std::max<uint64_t>(like->layout.stride, end) : end);
    if (stride < end) fail(layoutPath, "stride", cat("stride ", stride, " is smaller than the fields (", end, " bytes)"));
    if (stride > 65536) fail(layoutPath, "stride", cat("stride ", stride, " is past any element (64 KB)"));
    b.layout.stride = uint32_t(stride);
  } catch (const nlohmann::json::exception& e) {
    fail(layoutPath, "", std::string("a value of the wrong type: ") + e.what());
  }
  std::string d = readWholeFile(bin);
  if (uint64_t(d.size()) != b.count * b.layout.stride)
    fail(bin, cat("byte ", d.size()), cat("layout says ", b.count, " x ", b.layout.stride, " = ", b.count * b.layout.stride,
                                          " bytes; the file has ", d.size()));
  b.data.resize(d.size());
  std::memcpy(b.data.data(), d.data(), d.size());
  return b;
}

namespace {
Verdict worse(Verdict a, Verdict b) { return int(a) > int(b) ? a : b; }

std::map<std::string, std::string> manifestFiles(const std::string& dir, std::string* image) {
  std::map<std::string, std::string> files;
  nlohmann::json m;
  try {
    m = nlohmann::json::parse(readWholeFile((fs::path(dir) / "manifest.json").string()));
  } catch (const nlohmann::json::exception& e) {
    fail((fs::path(dir) / "manifest.json").string(), "", std::string("not valid JSON: ") + e.what());
  }
  try {
    for (auto& b : m.at("buffers")) files[b.at("name").get<std::string>()] = (fs::path(dir) / b.at("file").get<std::string>()).string();
  } catch (const nlohmann::json::exception& e) {
    fail((fs::path(dir) / "manifest.json").string(), "buffers", std::string("not a hairref manifest: ") + e.what());
  }
  if (fs::exists(fs::path(dir) / "image.npy")) *image = (fs::path(dir) / "image.npy").string();
  return files;
}
}  // namespace

RunDiff diffPaths(const std::string& ref, const std::string& cand, const std::map<std::string, Tolerance>& tol) {
  RunDiff r;
  auto one = [&](const std::string& name, const std::string& rp, const std::string& cp, const Buffer* offsets) {
    BufferDiff d;
    d.name = name;
    try {
      Buffer a = readNpy(rp);
      Buffer b;
      try {
        b = readNpy(cp);
      } catch (const Error& e) {
        d.verdict = Verdict::kUnusable;
        d.message = e.what();
        r.buffers.push_back(d);
        return;
      }
      a.name = name;
      d = diffBuffers(a, b, toleranceFor(tol, name), offsets);
    } catch (const Error& e) {
      d.verdict = Verdict::kUnusable;
      d.message = e.what();
    }
    r.buffers.push_back(d);
  };
  if (fs::is_directory(ref) && fs::is_directory(cand)) {
    std::string ri, ci;
    auto rf = manifestFiles(ref, &ri);
    std::map<std::string, std::string> cf;
    bool candidateReadable = true;
    try {
      cf = manifestFiles(cand, &ci);
    } catch (const Error& e) {  // the table goes on: this frame is unusable, naming why
      r.buffers.push_back({"frame", Verdict::kUnusable, e.what(), {}, toleranceFor(tol, "frame")});
      candidateReadable = false;
    }
    if (candidateReadable) {
      std::map<std::string, Buffer> offsetBuffers;
      for (auto& [n, p] : rf)
        if (n.find("Offsets") != std::string::npos) offsetBuffers[n] = readNpy(p);
      nlohmann::json m = nlohmann::json::parse(readWholeFile((fs::path(ref) / "manifest.json").string()));
      std::map<std::string, std::string> indexedBy;
      for (auto& b : m["buffers"]) indexedBy[b["name"].get<std::string>()] = b.value("indexed_by", std::string());
      // In the reference manifest's order: the pipeline's, stage by stage.
      std::vector<std::string> order;
      for (auto& b : m["buffers"])
        if (rf.count(b["name"].get<std::string>())) order.push_back(b["name"].get<std::string>());
      for (auto& [n, p] : rf)
        if (std::find(order.begin(), order.end(), n) == order.end()) order.push_back(n);
      for (const std::string& n : order) {
        const std::string& p = rf[n];
        if (!cf.count(n)) {
          r.buffers.push_back({n, Verdict::kUnusable, "missing in the candidate", {}, toleranceFor(tol, n)});
          continue;
        }
        const Buffer* off = offsetBuffers.count(indexedBy[n]) ? &offsetBuffers[indexedBy[n]] : nullptr;
        one(n, p, cf[n], off);
      }
      // The image planes: one the reference has and the candidate lacks is a failure.
      auto missing = [&](const std::string& n) {
        r.buffers.push_back({n, Verdict::kFail, "missing in the candidate (the reference has this image plane)", {}, toleranceFor(tol, n)});
      };
      if (!ri.empty()) ci.empty() ? missing("image") : one("image", ri, ci, nullptr);
      for (const char* extra : {"depth", "coverage", "shadow"}) {
        fs::path a = fs::path(ref) / (std::string(extra) + ".npy"), b = fs::path(cand) / (std::string(extra) + ".npy");
        if (fs::exists(a)) fs::exists(b) ? one(extra, a.string(), b.string(), nullptr) : missing(extra);
      }
    }
  } else {
    auto isImage = [](const std::string& f) {
      std::string e = fs::path(f).extension().string();
      return e == ".png" || e == ".exr";
    };
    if (isImage(ref) || isImage(cand)) {
      // Images: PNG (sRGB, decoded to linear) or EXR (linear), compared as linear RGB.
      auto load = [&](const std::string& f) {
        int w = 0, h = 0;
        std::vector<float> rgb;
        if (fs::path(f).extension() == ".exr") rgb = readExrRgb(f, &w, &h);
        else if (fs::path(f).extension() == ".png") rgb = readPngLinear(f, &w, &h);
        else {  // image.npy: H x W x 3 float32
          Buffer b = readNpy(f);
          if (b.layout.fields[0].format != Format::R32G32B32_FLOAT) fail(f, "", "expected an H x W x 3 float32 image");
          rgb.resize(b.data.size() / 4);
          std::memcpy(rgb.data(), b.data.data(), b.data.size());
        }
        std::vector<Vec3f> px(rgb.size() / 3);
        for (size_t i = 0; i < px.size(); ++i) px[i] = Vec3f(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]);
        return makeRawBuffer("image", "render", Layout::single("rgb", Format::R32G32B32_FLOAT), px);
      };
      BufferDiff d;
      d.name = "image";
      try {
        Buffer a = load(ref), b = load(cand);
        d = diffBuffers(a, b, toleranceFor(tol, "image"));
      } catch (const Error& e) {
        d.verdict = Verdict::kUnusable;
        d.message = e.what();
      }
      r.buffers.push_back(d);
    } else {
      one(fs::path(ref).stem().string(), ref, cand, nullptr);
    }
  }
  for (auto& b : r.buffers) {
    r.verdict = worse(r.verdict, b.verdict);
    if (r.firstDivergent.empty() && (b.verdict == Verdict::kFail || b.verdict == Verdict::kUnusable)) r.firstDivergent = b.name;
  }
  return r;
}

void writeDiffPictures(const std::string& ref, const std::string& cand, const RunDiff& d, const std::string& dir,
                       const std::map<std::string, Tolerance>& tol) {
  fs::create_directories(dir);
  if (fs::is_directory(ref) && fs::exists(fs::path(ref) / "image.npy") && fs::exists(fs::path(cand) / "image.npy")) {
    Buffer a = readNpy((fs::path(ref) / "image.npy").string()), b = readNpy((fs::path(cand) / "image.npy").string());
    nlohmann::json m = nlohmann::json::parse(readWholeFile((fs::path(ref) / "manifest.json").string()));
    int w = m["image"]["width"], h = m["image"]["height"];
    if (a.count == b.count && a.count == uint64_t(w) * uint64_t(h)) {
      std::vector<float> rgb(size_t(w) * size_t(h) * 3);
      for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = std::min(1.0f, 10.0f * std::abs(b.as<float>()[i] - a.as<float>()[i]));
      writePngLinear((fs::path(dir) / "image_diff.png").string(), w, h, rgb);
    }
  }
  if (!fs::is_directory(ref)) return;
  for (auto& bd : d.buffers) {
    if (bd.verdict == Verdict::kPass || bd.verdict == Verdict::kUnusable || bd.fields.empty() || bd.fields[0].worst.empty() ||
        bd.fields[0].worst[0].strand < 0)
      continue;
    Buffer a = readNpy((fs::path(ref) / (bd.name + ".npy")).string()), b = readNpy((fs::path(cand) / (bd.name + ".npy")).string());
    nlohmann::json m = nlohmann::json::parse(readWholeFile((fs::path(ref) / "manifest.json").string()));
    std::string ix;
    for (auto& jb : m["buffers"])
      if (jb["name"] == bd.name) ix = jb.value("indexed_by", std::string());
    if (ix.empty()) continue;
    Buffer off = readNpy((fs::path(ref) / (ix + ".npy")).string());
    const uint32_t* o = off.as<uint32_t>();
    uint32_t strands = uint32_t(off.count - 1), width = 0;
    for (uint32_t s = 0; s < strands; ++s) width = std::max(width, o[s + 1] - o[s]);
    if (strands == 0 || width == 0 || strands > 20000) continue;
    const int comps = formatInfo(a.layout.fields[0].format).components;
    const Tolerance& t = toleranceFor(tol, bd.name);
    const Field& fa = a.layout.fields[0];
    const double scaleUlp = t.unit == TolUnit::kScale ? fieldScaleUlp(a, fa, t.ulpFormat) : 0.0;
    std::vector<float> rgb(size_t(strands) * width * 3, 0.05f);
    for (uint32_t s = 0; s < strands; ++s)
      for (uint32_t v = o[s]; v < o[s + 1] && v < a.count; ++v) {
        double worst = 0;
        const double unitUlp = elementUlp(a, v, fa, t.unit, scaleUlp, t.ulpFormat);
        for (int c = 0; c < comps; ++c) {
          // component(): any format (R16 halves, padded strides), not only packed float32.
          const double x = component(a, v, fa, c), y = component(b, v, b.layout.fields[0], c);
          worst = std::max(worst, std::abs(x - y) <= t.absFloor ? 0.0 : unitsApart(x, y, t.unit, unitUlp));
        }
        float lum = float(std::min(1.0, std::log2(1.0 + worst) / 24.0));
        size_t px = (size_t(s) * width + (v - o[s])) * 3;
        rgb[px] = worst > t.warnUlp ? 1.0f : lum;
        rgb[px + 1] = worst > t.warnUlp ? 0.0f : lum;
        rgb[px + 2] = worst > t.warnUlp ? 0.0f : lum;
      }
    // Each cell 4 x 4 pixels, so a person can see single vertices.
    const int z = 4;
    std::vector<float> big(size_t(strands) * z * width * z * 3);
    for (uint32_t yy = 0; yy < strands * z; ++yy)
      for (uint32_t xx = 0; xx < width * z; ++xx)
        for (int c = 0; c < 3; ++c) big[(size_t(yy) * width * z + xx) * 3 + c] = rgb[(size_t(yy / z) * width + xx / z) * 3 + c];
    writePngLinear((fs::path(dir) / (bd.name + "_strands.png")).string(), int(width * z), int(strands * z), big);
  }
}

std::string diffTable(const RunDiff& d) {
  std::ostringstream os;
  char line[512];
  std::snprintf(line, sizeof line, "%-40s %-9s %10s %10s %10s %10s %9s\n", "buffer", "verdict", "max abs", "max rel", "max ulp",
                "rms", "over tol");
  os << line;
  for (auto& b : d.buffers) {
    if (b.fields.empty()) {
      std::snprintf(line, sizeof line, "%-40s %-9s %s\n", b.name.c_str(), verdictName(b.verdict), b.message.c_str());
      os << line;
      continue;
    }
    for (auto& f : b.fields) {
      std::snprintf(line, sizeof line, "%-40s %-9s %10.3e %10.3e %10.3g %10.3e %9llu\n", b.name.c_str(), verdictName(b.verdict),
                    f.maxAbs, f.maxRel, f.maxUlp, f.rms, (unsigned long long)f.overTolerance);
      os << line;
      if (f.nanCand || f.infCand) os << "    candidate has " << f.nanCand << " NaN and " << f.infCand << " Inf components\n";
      if (f.nanRefOnly) os << "    reference is NaN at " << f.nanRefOnly << " components the candidate has finite (not judged: warn)\n";
      if (f.nanBoth) os << "    " << f.nanBoth << " components are NaN in both (passed as equal)\n";
    }
    if (!b.message.empty()) os << "    " << b.message << "\n";
  }
  if (!d.firstDivergent.empty()) os << "first divergent buffer (pipeline order): " << d.firstDivergent << "\n";
  os << "verdict: " << verdictName(d.verdict) << "\n";
  return os.str();
}

std::string diffJson(const RunDiff& d) {
  nlohmann::json j;
  j["verdict"] = verdictName(d.verdict);
  j["first_divergent"] = d.firstDivergent;
  for (auto& b : d.buffers) {
    nlohmann::json jb{{"name", b.name}, {"verdict", verdictName(b.verdict)}, {"message", b.message},
                      {"tolerance", {{"max_ulp", b.tolerance.maxUlp}, {"abs_floor", b.tolerance.absFloor},
                                     {"warn_ulp", b.tolerance.warnUlp}, {"max_fail_fraction", b.tolerance.maxFailFraction},
                                     {"unit", tolUnitName(b.tolerance.unit)}, {"reason", b.tolerance.reason}}}};
    if (b.tolerance.ulpFormat) jb["tolerance"]["ulp_format"] = formatInfo(*b.tolerance.ulpFormat).name;
    for (auto& f : b.fields) {
      nlohmann::json jf{{"field", f.field}, {"components", f.components}, {"max_abs", f.maxAbs}, {"max_rel", f.maxRel},
                        {"max_ulp", std::isfinite(f.maxUlp) ? f.maxUlp : -1.0}, {"rms", f.rms}, {"ulp_histogram", f.ulpHistogram},
                        {"over_tolerance", f.overTolerance}, {"nan_candidate", f.nanCand}, {"nan_both", f.nanBoth},
                        {"nan_reference_only", f.nanRefOnly},
                        {"inf_candidate", f.infCand}};
      for (auto& w : f.worst)
        jf["worst"].push_back({{"element", w.element}, {"component", w.component}, {"strand", w.strand}, {"vertex", w.vertex},
                               {"reference", w.ref}, {"candidate", w.cand}, {"ulps", std::isfinite(w.ulps) ? w.ulps : -1.0}});
      jb["fields"].push_back(jf);
    }
    j["buffers"].push_back(jb);
  }
  return j.dump(2);
}

}  // namespace hairref
