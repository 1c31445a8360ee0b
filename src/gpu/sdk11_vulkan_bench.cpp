// The Vulkan build's passes (gpu/sdk11_vulkan.h) on nvidia-longhair under its recorded
// motion, timed on the device: each iteration's time is the device time between timestamp
// queries around the dispatch (manual time), so the host's constants, the transfers and the
// read-backs are not in it; the counter host_ms has the whole call. The device is
// $HAIRREF_VULKAN_DEVICE (lavapipe, nvidia, an index; default the first). Iteration counts
// are fixed: the device time of a pass is small beside the host's work around it, so a
// minimum device time would run the host for minutes.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "gpu/sdk11_vulkan.h"
#include "pipeline/sdk11_geometry.h"
#include "render/sdk11_render.h"

using namespace hairref;

namespace {

struct VulkanBench {
  Scene sc;
  LoadedAssets la;
  std::shared_ptr<Sdk11Backend> backend;
  std::unique_ptr<sdk11::Simulation> sim;
  sdk11::TessellationInput tessIn;
  sdk11::TessellatedBuffers tess;
  VulkanBench(const std::string& dir, bool wind) {
    SceneOverrides ov;
    ov.assetsDir = dir;
    sc = loadScene(std::string(HAIRREF_SOURCE_DIR) + "/data/scenes/nvidia-longhair-sdk11.toml", ov);
    sc.sim.sdk11.g_applyHForce = wind;
    la = loadSceneAssets(sc);
    const char* dev = std::getenv("HAIRREF_VULKAN_DEVICE");
    backend = gpu::makeVulkanSdk11Backend(sc, {dev ? dev : "", "", ""});
    sim = std::make_unique<sdk11::Simulation>(sc.sim.sdk11, la.hair, la.stiffnessMap ? &*la.stiffnessMap : nullptr);
    sim->setDispatch(backend->updateParticlesSimulate);
    for (int f = 0; f < 6; ++f) sim->frame(increment(f));
    tessIn = sdk11::createTessellationInput(la.hair);
    geom = std::make_unique<Sdk11Geometry>(la.hair, *la.sdk11Maps, false);
    geom->backend = backend.get();
    geom->frame(*sim, Vec3d(sc.sdk11Render.eye));
  }
  std::unique_ptr<Sdk11Geometry> geom;
  sdk11::Float4x4 increment(uint64_t f) const {
    const auto& inc = la.animation->increments;
    return sdk11::fromRowMajor(inc[size_t(f) % inc.size()]);
  }
  double seconds(const std::string& pass) const {
    auto s = backend->deviceSeconds();
    return s.count(pass) ? s[pass] : 0.0;
  }
  double allSeconds() const {
    double t = 0;
    for (const auto& [pass, sec] : backend->deviceSeconds()) t += sec;
    return t;
  }
};

VulkanBench* bench(benchmark::State& st, bool wind) {
  const std::string dir = std::string(HAIRREF_SOURCE_DIR) + "/../shared/data/nvidia-longhair";
  if (!std::filesystem::exists(dir)) {
    st.SkipWithError("needs ../shared/data/nvidia-longhair (the SDK's asset)");
    return nullptr;
  }
  static std::unique_ptr<VulkanBench> b[2];
  try {
    if (!b[wind]) b[wind] = std::make_unique<VulkanBench>(dir, wind);
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
    return nullptr;
  }
  return b[wind].get();
}

// One UpdateParticlesSimulate dispatch a frame (range(0) = 1 with the wind texture).
void BM_VulkanUpdateParticlesSimulate(benchmark::State& st) {
  VulkanBench* b = bench(st, st.range(0) != 0);
  if (!b) return;
  uint64_t f = 6;
  double host = 0;
  for (auto _ : st) {
    const double before = b->seconds("UpdateParticlesSimulate");
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(b->sim->frame(b->increment(f++)));
    host += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.SetIterationTime(b->seconds("UpdateParticlesSimulate") - before);
  }
  st.counters["host_ms"] = benchmark::Counter(1e3 * host / double(st.iterations()));
  st.counters["strands"] = double(b->sim->buffers().strandCount());
  st.SetLabel(b->backend->manifest.at("device"));
}
BENCHMARK(BM_VulkanUpdateParticlesSimulate)->Arg(0)->Arg(1)->Iterations(200)->UseManualTime()->Unit(benchmark::kMicrosecond);

// The three tessellation passes (TessellateGSBSplineSB, ...SBCFs, ...Lengths) together.
void BM_VulkanTessellation(benchmark::State& st) {
  VulkanBench* b = bench(st, false);
  if (!b) return;
  auto total = [&] {
    return b->seconds("TessellateGSBSplineSB") + b->seconds("TessellateVSBSplineSBCFs") + b->seconds("TessellateVSBSplineLengths");
  };
  for (auto _ : st) {
    const double before = total();
    b->backend->tessellate(b->tessIn, b->sim->buffers(), &b->tess);
    st.SetIterationTime(total() - before);
  }
  st.counters["vertices"] = double(b->tessIn.vertexCount());
  st.SetLabel(b->backend->manifest.at("device"));
}
BENCHMARK(BM_VulkanTessellation)->Iterations(100)->UseManualTime()->Unit(benchmark::kMicrosecond);

// The collision pass and the two interpolation domain shaders (about 18,600 strands, 900,000
// vertices), on the tessellation of the sixth frame.
void BM_VulkanInterpolation(benchmark::State& st) {
  VulkanBench* b = bench(st, false);
  if (!b) return;
  auto total = [&] {
    return b->seconds("InterpolateDSMultiStrandCollisionsWithGS") + b->seconds("InterpolateDSMultiStrand") +
           b->seconds("InterpolateDSSingleStrand");
  };
  Sdk11Geometry& g = *b->geom;
  const LoadedAssets::Sdk11Maps& m = *b->la.sdk11Maps;
  for (auto _ : st) {
    const double before = total();
    g.collisions = b->backend->renderCollisions(g.constants, g.tessInput, g.tess, b->sim->strandVariables(), g.interpInput, g.obstacles,
                                                &m.thicknessClump, &m.thicknessBarycentric);
    b->backend->renderInterpolatedHair(g.constants, g.tessInput, g.tess, b->sim->strandVariables(), g.interpInput, g.collisions,
                                       &m.thicknessClump, &m.thicknessBarycentric, &g.hair);
    st.SetIterationTime(total() - before);
  }
  st.counters["vertices"] = double(g.hair.vertices.size());
  st.SetLabel(b->backend->manifest.at("device"));
}
BENCHMARK(BM_VulkanInterpolation)->Iterations(20)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_VulkanVoxelizeObstacles(benchmark::State& st) {
  VulkanBench* b = bench(st, false);
  if (!b) return;
  for (auto _ : st) {
    const double before = b->seconds("voxelizeObstacles");
    benchmark::DoNotOptimize(b->backend->voxelizeObstacles(b->sim->lastOnceOnly(), b->sim->implicits(), b->sim->gridToWorld(), 2.0f));
    st.SetIterationTime(b->seconds("voxelizeObstacles") - before);
  }
  st.SetLabel(b->backend->manifest.at("device"));
}
BENCHMARK(BM_VulkanVoxelizeObstacles)->Iterations(100)->UseManualTime()->Unit(benchmark::kMicrosecond);

// The seed's two frame settings (docs/gpu.md): 0 = 1920 x 1200 with 8x MSAA; 1 = 1280 x 1024
// with 2x SSAA and 8x MSAA, drawn as its supersampled 2560 x 2048 target (the SSAA
// down-sample, one filter pass, is not in it).
sdk11::Sdk11RenderParams seedSetting(const Scene& sc, int64_t setting) {
  sdk11::Sdk11RenderParams p = sc.sdk11Render;
  p.width = setting == 0 ? 1920 : 2560;
  p.height = setting == 0 ? 1200 : 2048;
  p.samples = 8;
  return p;
}

// The bench, where the device draws the main pass at the SDK's 8x MSAA (else skipped).
VulkanBench* drawingBench(benchmark::State& st) {
  VulkanBench* b = bench(st, false);
  if (b && !b->backend->mainPass) {
    st.SkipWithError(b->backend->manifest.at("main_pass").c_str());
    return nullptr;
  }
  return b;
}

// A whole frame on the device at a seed setting (range(0)): the shadow map, ShadowPCF and
// the main pass, and with range(1) = 1 (hair moving) also the simulation step, the
// tessellation and the interpolation before it; with 0 (static) the hair of the sixth frame
// is drawn again. The time is the device time of every pass in the frame; host_ms is the
// whole call with the host's work and the read-backs of every buffer.
void BM_VulkanFrame(benchmark::State& st) {
  VulkanBench* b = drawingBench(st);
  if (!b) return;
  const sdk11::Sdk11RenderParams p = seedSetting(b->sc, st.range(0));
  const bool moving = st.range(1) != 0;
  const TriMesh* face = b->la.hair.meshes.empty() ? nullptr : &b->la.hair.meshes[0];
  uint64_t f = 6, triangles = 0;
  double host = 0;
  for (auto _ : st) {
    const double before = b->allSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    if (moving) {
      b->sim->frame(b->increment(f++));
      b->geom->frame(*b->sim, Vec3d(b->sc.sdk11Render.eye));
    }
    const sdk11::Sdk11Frame fr = sdk11::renderSdk11Frame(p, b->geom->frameScene(*b->sim, b->la.hair, face));
    benchmark::DoNotOptimize(fr.pixels.data());
    host += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.SetIterationTime(b->allSeconds() - before);
    triangles = 2 * (b->geom->hair.vertices.size() - b->geom->hair.strandCount()) + (face ? face->triangles.size() : 0);
  }
  st.counters["host_ms"] = benchmark::Counter(1e3 * host / double(st.iterations()));
  st.counters["hair_triangles"] = double(triangles);
  st.SetLabel(cat(b->backend->manifest.at("device"), ", ", p.width, "x", p.height, " ", p.samples, "x MSAA, ", moving ? "moving" : "static"));
}
BENCHMARK(BM_VulkanFrame)->ArgsProduct({{0, 1}, {0, 1}})->Iterations(10)->UseManualTime()->Unit(benchmark::kMillisecond);

// The main pass alone (depth pre-pass, floor, face, scalp, hair strips with RenderPS) at a
// seed setting, on the sixth frame's hair.
void BM_VulkanMainPass(benchmark::State& st) {
  VulkanBench* b = drawingBench(st);
  if (!b) return;
  const sdk11::Sdk11RenderParams p = seedSetting(b->sc, st.range(0));
  const TriMesh* face = b->la.hair.meshes.empty() ? nullptr : &b->la.hair.meshes[0];
  for (auto _ : st) {
    const double before = b->seconds("MainPass");
    benchmark::DoNotOptimize(sdk11::renderSdk11Frame(p, b->geom->frameScene(*b->sim, b->la.hair, face)).pixels.data());
    st.SetIterationTime(b->seconds("MainPass") - before);
  }
  st.SetLabel(cat(b->backend->manifest.at("device"), ", ", p.width, "x", p.height, " ", p.samples, "x MSAA"));
}
BENCHMARK(BM_VulkanMainPass)->Arg(0)->Arg(1)->Iterations(10)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
