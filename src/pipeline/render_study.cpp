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
  auto run = [&](const std::string& group, const std::string& truthName, const Rendered& truth, const std::string& name,
                 const std::vector<std::string>& keys) {
    Rendered r = renderWith(o, keys);
    RenderErrorRow row{group, name, truthName};
    compare(truth.image, r.image, &row);
    row.seconds = r.seconds;
    std::string file = group + "-" + name;
    for (char& c : file)
      if (c == ' ' || c == '=') c = '_';
    row.png = save(r.image, file);
    rows.push_back(row);
  };
  // ---- shadows against ray-traced transmittance (1 sample, opaque hair)
  {
    const std::vector<std::string> base{"render.samples=1", "render.transparency=\"opaque\""};
    auto with = [&](std::vector<std::string> k) { k.insert(k.begin(), base.begin(), base.end()); return k; };
    Rendered truth = renderWith(o, with({"shadows.method=\"transmittance\""}));
    save(truth.image, "shadows-truth");
    rows.push_back({"shadows", "transmittance (truth)", "-", 0, 0, 0, truth.seconds, ""});
    std::vector<int> taps = o.quick ? std::vector<int>{1, 36} : std::vector<int>{1, 4, 16, 36};
    for (int t : taps) run("shadows", "transmittance", truth, "pcf taps=" + std::to_string(t), with({"shadows.method=\"pcf\"", "shadows.pcf_taps=" + std::to_string(t)}));
    std::vector<int> slices = o.quick ? std::vector<int>{4, 32} : std::vector<int>{4, 8, 16, 32};
    for (int k : slices) run("shadows", "transmittance", truth, "osm slices=" + std::to_string(k), with({"shadows.method=\"osm\"", "shadows.osm_slices=" + std::to_string(k)}));
    std::vector<int> layers = o.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 3, 4};
    for (int k : layers) run("shadows", "transmittance", truth, "dom layers=" + std::to_string(k), with({"shadows.method=\"dom\"", "shadows.dom_layers=" + std::to_string(k)}));
  }
  // ---- transparency against exact compositing (8 samples, alpha 0.5, no shadows)
  {
    const std::vector<std::string> base{"render.samples=8", "render.hair_alpha=0.5", "shadows.method=\"none\""};
    auto with = [&](std::vector<std::string> k) { k.insert(k.begin(), base.begin(), base.end()); return k; };
    Rendered truth = renderWith(o, with({"render.transparency=\"exact\""}));
    save(truth.image, "transparency-truth");
    rows.push_back({"transparency", "exact (truth)", "-", 0, 0, 0, truth.seconds, ""});
    std::vector<int> layers = o.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 2, 4, 8};
    for (int k : layers) run("transparency", "exact", truth, "peel layers=" + std::to_string(k), with({"render.transparency=\"peel\"", "render.peel_layers=" + std::to_string(k)}));
    run("transparency", "exact", truth, "alpha-to-coverage", with({"render.transparency=\"a2c\""}));
    run("transparency", "exact", truth, "opaque", with({"render.transparency=\"opaque\""}));
  }
  // ---- camera-facing ribbons against Embree's smooth flat Catmull-Rom curves
  {
    const std::vector<std::string> base{"render.transparency=\"opaque\"", "shadows.method=\"none\"", "render.samples=8"};
    auto with = [&](std::vector<std::string> k) { k.insert(k.begin(), base.begin(), base.end()); return k; };
    Rendered truth = renderWith(o, with({"render.geometry=\"curves\""}));
    save(truth.image, "geometry-truth");
    rows.push_back({"geometry", "flat Catmull-Rom curves (truth)", "-", 0, 0, 0, truth.seconds, ""});
    run("geometry", "curves", truth, "ribbons", with({"render.geometry=\"ribbons\""}));
  }
  // ---- samples against 16 (opaque, no shadows)
  {
    const std::vector<std::string> base{"render.transparency=\"opaque\"", "shadows.method=\"none\""};
    auto with = [&](std::vector<std::string> k) { k.insert(k.begin(), base.begin(), base.end()); return k; };
    Rendered truth = renderWith(o, with({"render.samples=16"}));
    save(truth.image, "samples-truth");
    rows.push_back({"samples", "16 (truth)", "-", 0, 0, 0, truth.seconds, ""});
    std::vector<int> counts = o.quick ? std::vector<int>{1, 8} : std::vector<int>{1, 2, 4, 8};
    for (int k : counts) run("samples", "16 samples", truth, "samples=" + std::to_string(k), with({"render.samples=" + std::to_string(k)}));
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
