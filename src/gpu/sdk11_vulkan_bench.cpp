// The Vulkan build's passes (gpu/sdk11_vulkan.h) on nvidia-longhair under its recorded
// motion, timed on the device: each iteration's time is the device time between timestamp
// queries around the dispatch (manual time), so the host's constants, the transfers and the
// read-backs are not in it; the counter host_ms has the whole call. The device is
// $HAIRREF_VULKAN_DEVICE (lavapipe, nvidia, an index; default the first).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "gpu/sdk11_vulkan.h"
#include "pipeline/sdk11_geometry.h"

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
BENCHMARK(BM_VulkanUpdateParticlesSimulate)->Arg(0)->Arg(1)->UseManualTime()->Unit(benchmark::kMicrosecond);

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
BENCHMARK(BM_VulkanTessellation)->UseManualTime()->Unit(benchmark::kMicrosecond);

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
BENCHMARK(BM_VulkanInterpolation)->UseManualTime()->Unit(benchmark::kMicrosecond);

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
BENCHMARK(BM_VulkanVoxelizeObstacles)->UseManualTime()->Unit(benchmark::kMicrosecond);

}  // namespace
