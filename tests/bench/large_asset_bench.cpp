// The large-asset benchmarks (issue 17): every stage on tressfx-ponytail-x3, AMD's ponytail
// replicated to 236,784 guide vertices with its head mesh as an SDF collider. Needs
// ../shared/data/tressfx-ponytail; each benchmark says so and skips without it.
// range(0) = threads where a benchmark takes it.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <memory>

#include "core/parallel.h"
#include "geom/geom.h"
#include "geom/interpolate.h"
#include "pipeline/pipeline.h"
#include "render/render.h"
#include "sim/sim.h"

using namespace hairref;

namespace {

struct Large {
  Scene scene;
  LoadedAssets assets;
  std::vector<float> rest;
  // The geometry stages' inputs at rest, made once: tessellated guides, their clump strands.
  TessellatedGuides<float> tess;
  InterpolatedStrands<float> strands;
};

// Null when the shared data is absent.
const Large* large() {
  static std::unique_ptr<Large> l = []() -> std::unique_ptr<Large> {
    const auto dir = std::filesystem::path(HAIRREF_SOURCE_DIR).parent_path() / "shared" / "data" / "tressfx-ponytail";
    if (!std::filesystem::is_directory(dir)) return nullptr;
    auto p = std::make_unique<Large>();
    SceneOverrides ov;
    ov.assetsDir = dir.string();
    p->scene = loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/tressfx-ponytail-x3.toml", ov);
    p->assets = loadSceneAssets(p->scene);
    p->rest = restLengths<float>(p->assets.hair.positions, p->assets.hair.strandOffsets);
    p->tess = tessellate(p->scene.tessellate, p->assets.hair.positions, p->assets.hair.strandOffsets, nullptr);
    p->strands = interpolateClump(p->scene.interpolate, p->tess);
    return p;
  }();
  return l.get();
}
bool skipWithoutData(benchmark::State& st) {
  if (large()) return false;
  st.SkipWithError("needs ../shared/data/tressfx-ponytail");
  return true;
}

// A full simulation step (the scene's 20 iterations): range(1) = 0 the spheres, 1 spheres
// and the mesh SDF, 2 no collisions and no diagnostics (the distance constraints with the
// step's fixed costs). Counters: each stage's ms per step, ns per vertex-iteration of the
// whole step. The static-step skip is off (the same state would be skipped).
void BM_LargeSimStep(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  SimConfig c = L.scene.sim;
  if (st.range(1) != 1) c.meshSdf.reset();
  if (st.range(1) == 2) {
    c.collisions = false;
    c.diagnostics = false;
  }
  c.skipStatic = false;
  Simulator<float> sim(c, L.assets.hair, L.assets.rootStiffness);
  std::map<std::string, double> stageSeconds;
  StageTimer timer = [&](const char* name, double sec) { stageSeconds[name] += sec; };
  uint64_t f = 0;
  for (auto _ : st) {
    SimDiagnostics d = sim.step(Mat4::identity(), f++, nullptr, &timer);
    benchmark::DoNotOptimize(d);
  }
  const double vi = double(L.assets.hair.vertexCount()) * c.distance.iterations;
  st.counters["ns_per_vertex_iter"] = benchmark::Counter(vi, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  for (auto& [name, sec] : stageSeconds) st.counters[name.substr(4) + "_ms"] = sec * 1000.0 / double(st.iterations());
  st.SetLabel(std::to_string(L.assets.hair.vertexCount()) + " vertices" +
              (st.range(1) == 0 ? ", spheres" : st.range(1) == 1 ? ", spheres + mesh SDF" : ", no collisions or diagnostics") +
              ", threads=" + std::to_string(tl.threads()));
}
BENCHMARK(BM_LargeSimStep)->ArgsProduct({{1, 2}, {0, 1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();

// The distance constraints alone: 20 even/odd iterations on the stretched rest pose.
void BM_LargeDistance(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  SimState<float> s = initialState<float>(L.assets.hair.positions);
  for (auto& p : s.pos) p.y *= 1.01f;
  const int iterations = 20;
  const uint64_t constraints = L.assets.hair.vertexCount() - L.assets.hair.strandCount();
  for (auto _ : st) {
    for (int i = 0; i < iterations; ++i) {
      solveDistanceBatch(0, L.rest, L.assets.hair.strandOffsets, s);
      solveDistanceBatch(1, L.rest, L.assets.hair.strandOffsets, s);
    }
    benchmark::DoNotOptimize(s.pos.data());
  }
  st.counters["ns_per_constraint_iter"] = benchmark::Counter(double(constraints) * iterations,
                                                             benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.SetLabel("threads=" + std::to_string(tl.threads()));
}
BENCHMARK(BM_LargeDistance)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LargeTessellate(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  TessellatedGuides<float> out;
  for (auto _ : st) {
    tessellate(L.scene.tessellate, L.assets.hair.positions, L.assets.hair.strandOffsets, &out, nullptr);
    benchmark::DoNotOptimize(out.pos.data());
  }
  st.counters["vertices"] = double(out.pos.size());
}
BENCHMARK(BM_LargeTessellate)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LargeInterpolate(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  InterpolatedStrands<float> out;
  for (auto _ : st) {
    interpolateClump(L.scene.interpolate, L.tess, &out);
    benchmark::DoNotOptimize(out.pos.data());
  }
  st.counters["strands"] = double(out.offsets.size() - 1);
}
BENCHMARK(BM_LargeInterpolate)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LargeRibbons(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  const InterpolatedStrands<float>& s = L.strands;
  Ribbons r;
  for (auto _ : st) {
    expandRibbons(s.pos, s.tangent, s.offsets, L.scene.render.camera.eye, &r);
    benchmark::DoNotOptimize(r.vertices.data());
  }
  st.counters["triangles"] = double(r.triangles.size());
}
BENCHMARK(BM_LargeRibbons)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The scene's frame: 640x640, 1 sample, its head mesh; the BVH is built inside, every frame.
void BM_LargeRender(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  const InterpolatedStrands<float>& s = L.strands;
  Ribbons r = expandRibbons(s.pos, s.tangent, s.offsets, L.scene.render.camera.eye);
  RenderDiagnostics d;
  for (auto _ : st) {
    ImageF img = renderFrame(L.scene.render, r, s.tangent, s.attr, L.assets.hair.meshes, &d);
    benchmark::DoNotOptimize(img.rgb.data());
  }
  st.counters["triangles"] = double(r.triangles.size());
}
BENCHMARK(BM_LargeRender)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace
