// Google Benchmarks, one per stage (built, not run by the test command).
// Data: ../shared/data when present (nvidia-longhair, tressfx-ponytail), otherwise the
// procedural default. Arg(0) = thread count (0 = all cores).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>

#include "core/parallel.h"
#include "core/timing.h"
#include "geom/geom.h"
#include "geom/interpolate.h"
#include "pipeline/pipeline.h"
#include "pipeline/sdk11_geometry.h"
#include "render/sdk11_render.h"
#include "render/render.h"
#include "sim/sdk11_host.h"
#include "sim/sim.h"

using namespace hairref;

namespace {

std::string dataDir(const std::string& name) {
  auto p = std::filesystem::path(HAIRREF_SOURCE_DIR).parent_path() / "shared" / "data" / name;
  return std::filesystem::is_directory(p) ? p.string() : "";
}

Scene sceneFor(const std::string& name) {
  std::string dir = dataDir(name == "tressfx-ponytail" ? "tressfx-ponytail" : "nvidia-longhair");
  SceneOverrides ov;
  ov.assetsDir = dir;
  std::string file = dir.empty() ? "default" : name;
  return loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/" + file + ".toml", ov);
}

struct Fixture {
  Scene scene;
  HairAsset asset;
  std::vector<float> rest;
  explicit Fixture(const std::string& name) : scene(sceneFor(name)) {
    asset = loadSceneAssets(scene).hair;
    rest = restLengths<float>(asset.positions, asset.strandOffsets);
  }
};

Fixture& longhair() { static Fixture f("nvidia-longhair"); return f; }
Fixture& ponytail() { static Fixture f("tressfx-ponytail"); return f; }

// One frame of the sdk11 profile (the SDK's own passes, nvidia-longhair under its recorded
// motion): range(0) = threads, range(1) = 1 with the wind fluid, 0 without. Counters give
// the dispatch's and the fluid's share.
void BM_Sdk11Frame(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  const std::string dir = dataDir("nvidia-longhair");
  if (dir.empty()) {
    st.SkipWithError("needs ../shared/data/nvidia-longhair (the SDK's asset)");
    return;
  }
  static Scene sc = [&] {
    SceneOverrides ov;
    ov.assetsDir = dir;
    return loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/nvidia-longhair-sdk11.toml", ov);
  }();
  static LoadedAssets la = loadSceneAssets(sc);
  sdk11::HostParams p = sc.sim.sdk11;
  p.g_applyHForce = st.range(1) != 0;
  sdk11::Simulation sim(p, la.hair, la.stiffnessMap ? &*la.stiffnessMap : nullptr);
  uint64_t f = 0;
  for (auto _ : st) {
    sdk11::Float4x4 inc;
    if (la.animation && !la.animation->increments.empty())
      inc = sdk11::fromRowMajor(la.animation->increments[f % la.animation->increments.size()]);
    benchmark::DoNotOptimize(sim.frame(inc));
    ++f;
  }
  st.counters["vertices"] = double(sim.buffers().particlePositions.size());
}
BENCHMARK(BM_Sdk11Frame)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

// The sdk11 geometry (three tessellation passes, the obstacle voxels, the collision pass
// and the HYBRID interpolation: about 18,500 strands, 900,000 vertices) and the sdk11 frame
// (shadow map, 8x MSAA at 1024 x 768, range(1) = 1; 512 x 384 for 0) after six frames of
// the recorded motion. range(0) = threads.
struct Sdk11Bench {
  Scene sc;
  LoadedAssets la;
  std::unique_ptr<sdk11::Simulation> sim;
  std::unique_ptr<Sdk11Geometry> geom;
  TriMesh face;
  explicit Sdk11Bench(const std::string& dir) {
    SceneOverrides ov;
    ov.assetsDir = dir;
    sc = loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/nvidia-longhair-sdk11.toml", ov);
    la = loadSceneAssets(sc);
    sim = std::make_unique<sdk11::Simulation>(sc.sim.sdk11, la.hair, la.stiffnessMap ? &*la.stiffnessMap : nullptr);
    for (int f = 0; f < 6; ++f) sim->frame(sdk11::fromRowMajor(la.animation->increments[size_t(f)]));
    geom = std::make_unique<Sdk11Geometry>(la.hair, *la.sdk11Maps, false);
    geom->frame(*sim, Vec3d(sc.sdk11Render.eye));
    face = la.hair.meshes.empty() ? TriMesh{} : la.hair.meshes[0];
  }
};
Sdk11Bench* sdk11Bench(benchmark::State& st) {
  const std::string dir = dataDir("nvidia-longhair");
  if (dir.empty()) {
    st.SkipWithError("needs ../shared/data/nvidia-longhair (the SDK's asset)");
    return nullptr;
  }
  static Sdk11Bench b(dir);
  return &b;
}

void BM_Sdk11Geometry(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Sdk11Bench* b = sdk11Bench(st);
  if (!b) return;
  for (auto _ : st) b->geom->frame(*b->sim, Vec3d(b->sc.sdk11Render.eye));
  st.counters["strands"] = double(b->geom->hair.strandCount());
  st.counters["vertices"] = double(b->geom->hair.vertices.size());
}
BENCHMARK(BM_Sdk11Geometry)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Sdk11Render(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Sdk11Bench* b = sdk11Bench(st);
  if (!b) return;
  sdk11::Sdk11RenderParams p = b->sc.sdk11Render;
  if (st.range(1) == 0) {
    p.width = 512;
    p.height = 384;
  }
  const sdk11::Sdk11Scene scn = b->geom->frameScene(*b->sim, b->la.hair, b->face.triangles.empty() ? nullptr : &b->face);
  for (auto _ : st) benchmark::DoNotOptimize(sdk11::renderSdk11Frame(p, scn));
}
BENCHMARK(BM_Sdk11Render)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

// One full simulation step of the SDK 11 profile on nvidia-longhair. range(0) = threads,
// range(1) = effects bitmask: 1 density forces (gradient, on), 2 wind (32^3 fluid),
// 4 shape (SDK springs), 8 collisions. 15 = everything, the target (3 ms).
void BM_SimStep(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  const int fx = int(st.range(1));
  static Scene sc = [] {
    std::string dir = dataDir("nvidia-longhair");
    SceneOverrides ov;
    ov.assetsDir = dir;
    return loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/" + (dir.empty() ? "default" : "nvidia-longhair-generic") + ".toml", ov);
  }();
  static LoadedAssets la = loadSceneAssets(sc);
  SimConfig c = sc.sim;
  if (fx & 1) {
    if (!c.density) c.density = DensityParams{};
    c.density->force = DensityForce::kGradient;
  } else {
    c.density.reset();
  }
  if (fx & 2) { if (!c.wind) c.wind = WindParams{}; } else { c.wind.reset(); }
  if (!(fx & 4)) c.shape.method = ShapeMethod::kNone;
  c.collisions = (fx & 8) != 0;
  c.skipStatic = false;
  Simulator<float> sim(c, la.hair, la.rootStiffness);
  uint64_t f = 0;
  std::map<std::string, double> stageSeconds;
  StageTimer timer = [&](const char* name, double sec) { stageSeconds[name] += sec; };
  for (auto _ : st) {
    SimDiagnostics d = sim.step(la.animation ? la.animation->at(f) : Mat4::identity(), f, nullptr, &timer);
    ++f;
    benchmark::DoNotOptimize(d);
  }
  st.counters["sim_MB"] = double(sim.heldBytes()) / (1024.0 * 1024.0);
  for (auto& [name, sec] : stageSeconds) st.counters[name.substr(4) + "_ms"] = sec * 1000.0 / double(st.iterations());
  st.SetLabel(std::string(fx & 1 ? "+density" : "") + (fx & 2 ? "+wind" : "") + (fx & 4 ? "+shape" : "") +
              (fx & 8 ? "+collide" : "") + " threads=" + std::to_string(tl.threads()));
}
BENCHMARK(BM_SimStep)
    ->Args({2, 0})->Args({2, 8})->Args({2, 12})->Args({2, 13})->Args({2, 14})->Args({2, 15})->Args({1, 15})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DistanceEvenOddPonytail(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Fixture& f = ponytail();
  SimState<float> s = initialState<float>(f.asset.positions);
  // Stretch every free vertex a little so the solve does real work each iteration.
  for (auto& p : s.pos) p.y *= 1.01f;
  const int iterations = 20;
  uint64_t constraints = f.asset.vertexCount() - f.asset.strandCount();
  for (auto _ : st) {
    for (int i = 0; i < iterations; ++i) {
      solveDistanceBatch(0, f.rest, f.asset.strandOffsets, s);
      solveDistanceBatch(1, f.rest, f.asset.strandOffsets, s);
    }
    benchmark::DoNotOptimize(s.pos.data());
  }
  st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(constraints) * iterations);
  st.counters["ns_per_constraint_iter"] = benchmark::Counter(double(constraints) * iterations,
                                                             benchmark::Counter::kIsIterationInvariantRate |
                                                                 benchmark::Counter::kInvert);
  st.SetLabel(std::to_string(f.asset.strandCount()) + " strands; threads=" + std::to_string(tl.threads()));
}
BENCHMARK(BM_DistanceEvenOddPonytail)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Tessellate(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Fixture& f = longhair();
  std::vector<Vec4f> pos = f.asset.positions;
  TessellatedGuides<float> out;
  for (auto _ : st) {
    tessellate(f.scene.tessellate, pos, f.asset.strandOffsets, &out, nullptr);
    benchmark::DoNotOptimize(out.pos.data());
  }
}
BENCHMARK(BM_Tessellate)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_InterpolateClump(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Fixture& f = longhair();
  TessellatedGuides<float> t = tessellate(f.scene.tessellate, f.asset.positions, f.asset.strandOffsets, nullptr);
  InterpolatedStrands<float> out;
  InterpolateParams p = f.scene.interpolate;
  for (auto _ : st) {
    interpolateClump(p, t, &out);
    benchmark::DoNotOptimize(out.pos.data());
  }
  st.SetLabel(std::to_string(f.asset.strandCount() * uint32_t(p.strandsPerGuide)) + " strands, " +
              std::to_string(out.pos.size()) + " vertices");
}
BENCHMARK(BM_InterpolateClump)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Tessellation + interpolation of nvidia-longhair (range(0) = segments, range(1) =
// strands per guide): (1, 110) is the talk's 990K-triangle case, (2, 118) its 2.1M case.
void BM_Geometry(benchmark::State& st) {
  ThreadLimit tl(2);
  Fixture& f = longhair();
  TessellateParams tp = f.scene.tessellate;
  tp.segments = int(st.range(0));
  InterpolateParams ip = f.scene.interpolate;
  ip.strandsPerGuide = int(st.range(1));
  AttributeTables tables = buildAttributeTables(ip);
  TessellatedGuides<float> t;
  InterpolatedStrands<float> out;
  for (auto _ : st) {
    tessellate(tp, f.asset.positions, f.asset.strandOffsets, &t, nullptr);
    interpolate(ip, tables, t, f.asset.rootUv, f.asset.guideTriangles, f.asset.obstacles, &out, nullptr);
    benchmark::DoNotOptimize(out.pos.data());
  }
  uint64_t tris = 2 * (out.pos.size() - (out.offsets.size() - 1));
  st.counters["strands"] = double(out.offsets.size() - 1);
  st.counters["Mtriangles"] = double(tris) / 1e6;
}
BENCHMARK(BM_Geometry)->Args({1, 110})->Args({2, 110})->Args({2, 118})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Ribbons(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Fixture& f = longhair();
  TessellatedGuides<float> t = tessellate(f.scene.tessellate, f.asset.positions, f.asset.strandOffsets, nullptr);
  InterpolatedStrands<float> s = interpolateClump(f.scene.interpolate, t);
  Ribbons r;
  for (auto _ : st) {
    expandRibbons(s.pos, s.tangent, s.offsets, f.scene.render.camera.eye, &r);
    benchmark::DoNotOptimize(r.vertices.data());
  }
  st.SetLabel(std::to_string(r.triangles.size()) + " triangles");
}
BENCHMARK(BM_Ribbons)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderFrame(benchmark::State& st) {
  ThreadLimit tl(int(st.range(0)));
  Fixture& f = longhair();
  TessellatedGuides<float> t = tessellate(f.scene.tessellate, f.asset.positions, f.asset.strandOffsets, nullptr);
  InterpolatedStrands<float> s = interpolateClump(f.scene.interpolate, t);
  Ribbons r = expandRibbons(s.pos, s.tangent, s.offsets, f.scene.render.camera.eye);
  RenderParams p = f.scene.render;
  RenderDiagnostics d;
  for (auto _ : st) {
    ImageF img = renderFrame(p, r, s.tangent, s.attr, f.asset.meshes, &d);
    benchmark::DoNotOptimize(img.rgb.data());
  }
  st.counters["rays_per_s"] = benchmark::Counter(double(p.width) * p.height * p.samples, benchmark::Counter::kIsIterationInvariantRate);
  st.SetLabel(std::to_string(p.width) + "x" + std::to_string(p.height) + "x" + std::to_string(p.samples) + ", " +
              std::to_string(r.triangles.size()) + " triangles");
}
BENCHMARK(BM_RenderFrame)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// The two frames of nvidia-longhair at 18,260 strands, 1920x1200, 8 samples:
// range(0) = 0: the generic renderer's fast mode (ribbons, Kajiya-Kay with shifted highlights,
// 36 adjacent PCF taps, each sample shaded: not the SDK's frame, which BM_Sdk11Render times);
// 1: ground truth (exact compositing at alpha 0.5, ray-traced transmittance).
void BM_Frame1920(benchmark::State& st) {
  ThreadLimit tl(2);
  Fixture& f = longhair();
  TessellatedGuides<float> t = tessellate(f.scene.tessellate, f.asset.positions, f.asset.strandOffsets, nullptr);
  InterpolatedStrands<float> s = interpolateClump(f.scene.interpolate, t);
  Ribbons r = expandRibbons(s.pos, s.tangent, s.offsets, f.scene.render.camera.eye);
  RenderParams p = f.scene.render;
  p.width = 1920;
  p.height = 1200;
  p.samples = 8;
  p.shading.ks2 = 0.5 * p.shading.ks;
  p.shading.primaryJitter = 0.3;
  p.shading.secondaryShift = -0.3;
  if (st.range(0) == 0) {
    p.shadow.method = ShadowMethod::kPcf;
    p.shadow.pcfTaps = 36;
  } else {
    p.shadow.method = ShadowMethod::kTransmittance;
    p.transparency = Transparency::kExact;
    p.hairAlpha = 0.5;
  }
  RenderDiagnostics d;
  for (auto _ : st) {
    ImageF img = renderFrame(p, r, s.tangent, s.attr, f.asset.meshes, &d, &s.pos, &s.offsets);
    benchmark::DoNotOptimize(img.rgb.data());
  }
  st.counters["primary_rays_per_s"] = benchmark::Counter(double(p.width) * p.height * p.samples, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["peak_MB"] = double(peakRssBytes()) / (1024.0 * 1024.0);
  st.SetLabel(st.range(0) == 0 ? "gpu-equivalent: 36-tap PCF" : "truth: exact compositing + transmittance");
}
BENCHMARK(BM_Frame1920)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace
