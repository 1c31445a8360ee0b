#include "pipeline/render_study.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/timing.h"
#include "io/image_io.h"
#include "pipeline/pipeline.h"

namespace fs = std::filesystem;

namespace hairref {

namespace {

struct Rendered {
  ImageF image;
  double seconds = 0;
};

Rendered renderWith(const RenderStudyOptions& o, const std::vector<std::string>& extra) {
  SceneOverrides ov = o.base;
  ov.frames = 1;
  ov.set.push_back("render.width=" + std::to_string(o.width));
  ov.set.push_back("render.height=" + std::to_string(o.height));
  for (auto& e : extra) ov.set.push_back(e);
  Scene sc = loadScene(o.scenePath, ov);
  Pipeline p(sc, loadSceneAssets(sc));
  p.selectDumps({"none"});
  FrameOutput f = p.runFrame(0);
  Rendered r;
  for (auto& t : p.stageTimes())
    if (t.stage == "render.trace") r.seconds = t.seconds;
  r.image = std::move(f.image);
  return r;
}

void compare(const ImageF& truth, const ImageF& v, RenderErrorRow* row) {
  double s = 0, m = 0;
  for (size_t i = 0; i < truth.rgb.size(); ++i) {
    double d = double(v.rgb[i]) - double(truth.rgb[i]);
    s += d * d;
    m = std::max(m, std::abs(d));
  }
  row->rmsColor = std::sqrt(s / double(truth.rgb.size()));
  row->maxColor = m;
  double ss = 0;
  size_t n = 0;
  for (size_t i = 0; i < truth.shadow.size(); ++i) {
    if (!(truth.coverage[i] > 0) || !(v.coverage[i] > 0)) continue;
    double d = double(v.shadow[i]) - double(truth.shadow[i]);
    ss += d * d;
    ++n;
  }
  row->rmsShadow = n ? std::sqrt(ss / double(n)) : 0.0;
}

}  // namespace

std::vector<RenderErrorRow> renderErrorStudy(const RenderStudyOptions& o) {
  if (!o.outDir.empty()) fs::create_directories(o.outDir);
  std::vector<RenderErrorRow> rows;
  auto save = [&](const ImageF& im, const std::string& name) -> std::string {
    if (o.outDir.empty()) return "";
    std::string path = (fs::path(o.outDir) / (name + ".png")).string();
    writePngLinear(path, im.width, im.height, im.rgb);
    return path;
  };
  // One family of variants against its truth: `base` keys apply to the truth and to every
  // variant; the truth is rendered, saved and listed first.
  struct Family {
    std::string group, truthName;
    std::vector<std::string> base;
    Rendered truth;
    std::vector<std::string> with(std::vector<std::string> k) const {
      k.insert(k.begin(), base.begin(), base.end());
      return k;
    }
  };
  auto family = [&](const std::string& group, const std::string& truthName, const std::string& truthLabel,
                    std::vector<std::string> base, const std::string& truthKey) {
    Family f{group, truthName, std::move(base), {}};
    f.truth = renderWith(o, f.with({truthKey}));
    save(f.truth.image, group + "-truth");
    rows.push_back({group, truthLabel + " (truth)", "-", 0, 0, 0, f.truth.seconds, ""});
    return f;
  };
  auto run = [&](const Family& f, const std::string& name, const std::vector<std::string>& keys) {
    Rendered r = renderWith(o, f.with(keys));
    RenderErrorRow row{f.group, name, f.truthName};
    compare(f.truth.image, r.image, &row);
    row.seconds = r.seconds;
    std::string file = f.group + "-" + name;
    for (char& c : file)
      if (c == ' ' || c == '=') c = '_';
    row.png = save(r.image, file);
    rows.push_back(row);
  };
  auto sweep = [&](const Family& f, const std::string& label, const std::string& key, const std::vector<int>& values,
                   const std::vector<std::string>& extra) {
    for (int v : values) {
      std::vector<std::string> keys = extra;
      keys.push_back(key + "=" + std::to_string(v));
      run(f, label + "=" + std::to_string(v), keys);
    }
  };
  // ---- shadows against ray-traced transmittance (1 sample, opaque hair)
  {
    Family f = family("shadows", "transmittance", "transmittance", {"render.samples=1", "render.transparency=\"opaque\""},
                      "shadows.method=\"transmittance\"");
    sweep(f, "pcf taps", "shadows.pcf_taps", o.quick ? std::vector<int>{1, 36} : std::vector<int>{1, 4, 16, 36}, {"shadows.method=\"pcf\""});
    const std::vector<int> slices = o.quick ? std::vector<int>{4, 32} : std::vector<int>{4, 8, 16, 32};
    const std::vector<int> layers = o.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 3, 4};
    sweep(f, "osm slices", "shadows.osm_slices", slices, {"shadows.method=\"osm\""});
    sweep(f, "dom layers", "shadows.dom_layers", layers, {"shadows.method=\"dom\""});
    // The same maps with the shaded strand's own crossing removed, as the truth removes it:
    // what is left is the method's own error (slicing, interpolation).
    sweep(f, "osm self-excluded slices", "shadows.osm_slices", slices, {"shadows.method=\"osm\"", "shadows.exclude_self=true"});
    sweep(f, "dom self-excluded layers", "shadows.dom_layers", layers, {"shadows.method=\"dom\"", "shadows.exclude_self=true"});
  }
  // ---- transparency against exact compositing (8 samples, alpha 0.5, no shadows)
  {
    Family f = family("transparency", "exact", "exact", {"render.samples=8", "render.hair_alpha=0.5", "shadows.method=\"none\""},
                      "render.transparency=\"exact\"");
    sweep(f, "peel layers", "render.peel_layers", o.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 4, 8}, {"render.transparency=\"peel\""});
    run(f, "alpha-to-coverage", {"render.transparency=\"a2c\""});
    run(f, "opaque", {"render.transparency=\"opaque\""});
  }
  // ---- camera-facing ribbons against Embree's smooth flat Catmull-Rom curves
  {
    Family f = family("geometry", "curves", "flat Catmull-Rom curves",
                      {"render.transparency=\"opaque\"", "shadows.method=\"none\"", "render.samples=8"}, "render.geometry=\"curves\"");
    run(f, "ribbons", {"render.geometry=\"ribbons\""});
  }
  // ---- samples against 16 (opaque, no shadows)
  {
    Family f = family("samples", "16 samples", "16", {"render.transparency=\"opaque\"", "shadows.method=\"none\""}, "render.samples=16");
    // 16 is the truth's own setting: its row must measure exactly 0 (a deterministic render
    // and a comparison that sees no difference where there is none).
    sweep(f, "samples", "render.samples", o.quick ? std::vector<int>{1, 8, 16} : std::vector<int>{1, 2, 4, 8, 16}, {});
  }
  if (!o.outDir.empty()) std::ofstream(fs::path(o.outDir) / "render_errors.md") << renderErrorTable(rows);
  return rows;
}

std::string renderErrorTable(const std::vector<RenderErrorRow>& rows) {
  std::ostringstream os;
  os << "| group | variant | against | RMS colour | max colour | RMS shadow | render s |\n|---|---|---|---|---|---|---|\n";
  os.setf(std::ios::scientific);
  os.precision(3);
  for (auto& r : rows) {
    os << "| " << r.group << " | " << r.variant << " | " << r.truth << " | " << r.rmsColor << " | " << r.maxColor << " | ";
    if (r.group == "shadows") os << r.rmsShadow;
    else os << "-";
    os.unsetf(std::ios::scientific);
    os.setf(std::ios::fixed);
    os << " | " << r.seconds << " |\n";
    os.unsetf(std::ios::fixed);
    os.setf(std::ios::scientific);
  }
  return os.str();
}

}  // namespace hairref
