// The large-asset benchmarks (issue 17): every stage on tressfx-ponytail-x3, AMD's ponytail
// replicated to 236,784 guide vertices with its head mesh as an SDF collider. Needs
// ../shared/data/tressfx-ponytail; each benchmark says so and skips without it.
// range(0) = threads where a benchmark takes it.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>

#include "core/parallel.h"
#include "geom/geom.h"
#include "geom/interpolate.h"
#include "io/formats.h"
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

// The scene with `copies` copies of the ponytail (the file's own 3 unless given); null when
// the shared data is absent. Each size is loaded once and kept.
const Large* large(int copies = 0) {
  static std::map<int, std::unique_ptr<Large>> loaded;
  auto& l = loaded[copies];
  if (l) return l.get();
  const auto dir = std::filesystem::path(HAIRREF_SOURCE_DIR).parent_path() / "shared" / "data" / "tressfx-ponytail";
  if (!std::filesystem::is_directory(dir)) return nullptr;
  l = std::make_unique<Large>();
  SceneOverrides ov;
  ov.assetsDir = dir.string();
  if (copies > 0) ov.set.push_back("assets.replicate=" + std::to_string(copies));
  l->scene = loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/tressfx-ponytail-x3.toml", ov);
  l->assets = loadSceneAssets(l->scene);
  l->rest = restLengths<float>(l->assets.hair.positions, l->assets.hair.strandOffsets);
  l->tess = tessellate(l->scene.tessellate, l->assets.hair.positions, l->assets.hair.strandOffsets, nullptr);
  l->strands = interpolateClump(l->scene.interpolate, l->tess);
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
// Counters: the BVH build (ms) and primary rays per second of the pixel loop (shading
// included), the numbers scripts/embree_side_by_side.sh sets against Embree's own tools.
// With HAIRREF_BENCH_OBJ=PATH the frame's geometry (ribbons, then the meshes) is written
// there as OBJ first, for those tools.
void BM_LargeRender(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(int(st.range(0)));
  const Large& L = *large();
  const InterpolatedStrands<float>& s = L.strands;
  Ribbons r = expandRibbons(s.pos, s.tangent, s.offsets, L.scene.render.camera.eye);
  if (const char* obj = std::getenv("HAIRREF_BENCH_OBJ")) {
    std::vector<TriMesh> all(1);
    all[0].name = "ribbons";
    for (const Vec4f& v : r.vertices) all[0].positions.push_back(v.xyz());
    all[0].triangles = r.triangles;
    all.insert(all.end(), L.assets.hair.meshes.begin(), L.assets.hair.meshes.end());
    writeObj(obj, all);
  }
  RenderDiagnostics d;
  for (auto _ : st) {
    ImageF img = renderFrame(L.scene.render, r, s.tangent, s.attr, L.assets.hair.meshes, &d);
    benchmark::DoNotOptimize(img.rgb.data());
  }
  size_t meshTriangles = 0;
  for (auto& m : L.assets.hair.meshes) meshTriangles += m.triangles.size();
  const double n = double(st.iterations());
  st.counters["triangles"] = double(r.triangles.size() + meshTriangles);
  st.counters["bvh_ms"] = d.bvhSeconds * 1000.0 / n;
  st.counters["bvh_Mprims_per_s"] = double(r.triangles.size() + meshTriangles) * n / d.bvhSeconds / 1e6;
  st.counters["primary_Mrays_per_s"] = double(d.rays) / d.pixelSeconds / 1e6;
}
BENCHMARK(BM_LargeRender)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// Scaling curves: each stage at 1 to 10 copies of the ponytail (4,933 to 49,330 guides),
// two threads. range(0) = stage (0 simulation step with spheres and the mesh SDF,
// 1 tessellation, 2 clump interpolation, 3 ribbons, 4 the 640x640 frame with its BVH build),
// range(1) = copies; two threads. Each is called once before the timed loop, so that the
// output buffers are allocated and touched (steady state: a sequence reuses them). Counters: guides, and bytes = the stage's output buffers (the image's
// four planes for the frame, the ribbons for ribbons). scripts/scaling.sh fits the exponent.
void BM_Scaling(benchmark::State& st) {
  if (skipWithoutData(st)) return;
  ThreadLimit tl(2);
  const Large& L = *large(int(st.range(1)));
  const int stage = int(st.range(0));
  auto bytes = [](const auto& v) { return double(v.size() * sizeof(v[0])); };
  double held = 0;
  if (stage == 0) {
    SimConfig c = L.scene.sim;
    c.skipStatic = false;
    Simulator<float> sim(c, L.assets.hair, L.assets.rootStiffness);
    uint64_t f = 0;
    sim.step(Mat4::identity(), f++, nullptr, nullptr);
    for (auto _ : st) benchmark::DoNotOptimize(sim.step(Mat4::identity(), f++, nullptr, nullptr));
    held = double(sim.heldBytes());
  } else if (stage == 1) {
    TessellatedGuides<float> out;
    tessellate(L.scene.tessellate, L.assets.hair.positions, L.assets.hair.strandOffsets, &out, nullptr);
    for (auto _ : st) {
      tessellate(L.scene.tessellate, L.assets.hair.positions, L.assets.hair.strandOffsets, &out, nullptr);
      benchmark::DoNotOptimize(out.pos.data());
    }
    held = bytes(out.offsets) + bytes(out.pos) + bytes(out.tangent) + bytes(out.frameY) + bytes(out.frameZ) + bytes(out.lengthToRoot);
  } else if (stage == 2) {
    InterpolatedStrands<float> out;
    interpolateClump(L.scene.interpolate, L.tess, &out);
    for (auto _ : st) {
      interpolateClump(L.scene.interpolate, L.tess, &out);
      benchmark::DoNotOptimize(out.pos.data());
    }
    held = bytes(out.offsets) + bytes(out.pos) + bytes(out.tangent) + bytes(out.attr) + bytes(out.info) + bytes(out.weights) +
           bytes(out.firstCollision);
  } else {
    const InterpolatedStrands<float>& s = L.strands;
    Ribbons r = expandRibbons(s.pos, s.tangent, s.offsets, L.scene.render.camera.eye);
    if (stage == 3) {
      for (auto _ : st) {
        expandRibbons(s.pos, s.tangent, s.offsets, L.scene.render.camera.eye, &r);
        benchmark::DoNotOptimize(r.vertices.data());
      }
      held = bytes(r.vertices) + bytes(r.triangles) + bytes(r.segmentVertex);
    } else {
      ImageF img = renderFrame(L.scene.render, r, s.tangent, s.attr, L.assets.hair.meshes, nullptr);
      for (auto _ : st) {
        img = renderFrame(L.scene.render, r, s.tangent, s.attr, L.assets.hair.meshes, nullptr);
        benchmark::DoNotOptimize(img.rgb.data());
      }
      held = bytes(img.rgb) + bytes(img.depth) + bytes(img.coverage) + bytes(img.shadow);
    }
  }
  static const char* names[] = {"sim_step", "tessellate", "interpolate", "ribbons", "render"};
  st.counters["guides"] = double(L.assets.hair.strandCount());
  st.counters["bytes"] = held;
  st.SetLabel(names[stage]);
}
// The simulation steps one state on: every size is timed over the same 10 steps (after
// the warm-up step), so that each measures the same stretch of the motion.
BENCHMARK(BM_Scaling)->ArgsProduct({{0}, {1, 2, 4, 7, 10}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(10);
BENCHMARK(BM_Scaling)->ArgsProduct({{1, 2, 3, 4}, {1, 2, 4, 7, 10}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
