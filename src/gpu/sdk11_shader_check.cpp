// hairref_shader_check: runs a compiled UpdateParticlesSimulate compute shader (the SDK's
// own HairSimulateCS.hlsl, or a port of it) on a Vulkan device, step by step from the
// sdk11 profile's state with the sdk11 host's constants and wind texture, and compares
// its particle positions with hairref's CPU passes after every step.
// scripts/sdk11_shader_check.sh compiles the shader and runs the standard checks.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "core/error.h"
#include "gpu/sdk11_vulkan.h"
#include "pipeline/pipeline.h"
#include "sim/sdk11_host.h"

using namespace hairref;

namespace {

int32_t orderedBits(float f) {
  int32_t i;
  std::memcpy(&i, &f, 4);
  return i < 0 ? int32_t(0x80000000u - uint32_t(i)) : i;
}

struct Compare {
  uint64_t elements = 0, identical = 0;
  double maxAbs = 0, maxRelToMagnitude = 0;
  uint64_t maxUlp = 0;
  bool nonFinite = false;
};
Compare compare(const std::vector<Vec4f>& a, const std::vector<Vec4f>& b) {
  Compare c;
  for (size_t i = 0; i < a.size(); ++i) {
    const float x[3] = {a[i].x, a[i].y, a[i].z}, y[3] = {b[i].x, b[i].y, b[i].z};
    const double mag = std::sqrt(double(a[i].x) * a[i].x + double(a[i].y) * a[i].y + double(a[i].z) * a[i].z);
    bool same = true;
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(x[k]) || !std::isfinite(y[k])) c.nonFinite = true;
      const double d = std::fabs(double(x[k]) - double(y[k]));
      same = same && std::memcmp(&x[k], &y[k], 4) == 0;
      c.maxAbs = std::max(c.maxAbs, d);
      if (mag > 0) c.maxRelToMagnitude = std::max(c.maxRelToMagnitude, d / mag);
      c.maxUlp = std::max<uint64_t>(c.maxUlp, uint64_t(std::llabs(int64_t(orderedBits(x[k])) - orderedBits(y[k]))));
    }
    ++c.elements;
    c.identical += same;
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Runs a compiled UpdateParticlesSimulate (SPIR-V) on a Vulkan device from hairref's sdk11 state and\n"
               "compares the particle positions with the CPU passes after every step (docs/sdk11.md)."};
  std::string spv, scenePath, assets, entry = "UpdateParticlesSimulate", json;
  int frames = 10;
  bool still = false, noWind = false, keepContraction = false;
  std::vector<std::string> sets;
  app.add_option("--spv", spv, "The compiled shader (glslangValidator -V ... -o X.spv)")->required();
  app.add_option("--scene", scenePath, "An sdk11-profile scene")->default_val("data/scenes/nvidia-longhair-sdk11.toml");
  app.add_option("--assets", assets, "Folder with the scene's asset files");
  app.add_option("--frames", frames, "Steps to run and compare")->default_val(10);
  app.add_flag("--still", still, "Keep the head still (identity increments) instead of the recorded motion");
  app.add_flag("--no-wind", noWind, "Run without the wind fluid (g_bApplyHorizontalForce = 0)");
  app.add_flag("--allow-contraction", keepContraction, "Do not add NoContraction (let the driver fuse a*b+c)");
  app.add_option("--entry", entry, "Entry point")->default_val("UpdateParticlesSimulate");
  app.add_option("--set", sets, "Override a scene key (as hairref run --set)");
  app.add_option("--json", json, "Write the per-step comparison here");
  CLI11_PARSE(app, argc, argv);
  try {
    SceneOverrides ov;
    ov.assetsDir = assets;
    ov.set = sets;
    if (noWind) ov.set.push_back("effects.wind=false");
    Scene sc = loadScene(scenePath, ov);
    if (sc.sim.profile != SimProfile::kSdk11) throw Error(cat(scenePath, ": the check needs sim.profile = \"sdk11\""));
    LoadedAssets la = loadSceneAssets(sc);
    sdk11::Simulation cpu(sc.sim.sdk11, la.hair, la.stiffnessMap ? &*la.stiffnessMap : nullptr);
    gpu::SpirvModule mod = gpu::loadSpirv(spv, !keepContraction);
    gpu::ShaderRunner gpuRun(mod, entry);
    std::fprintf(stderr, "device: %s; %u arithmetic results marked NoContraction\n", gpuRun.deviceName().c_str(), mod.noContractionAdded);
    const sdk11::SimulateBuffers& b = cpu.buffers();
    auto vecBytes = [](const auto& v) { return v.size() * sizeof(v[0]); };
    gpuRun.setBuffer("particlePositions", b.particlePositions.data(), vecBytes(b.particlePositions));
    gpuRun.setBuffer("previousParticlePositions", b.previousParticlePositions.data(), vecBytes(b.previousParticlePositions));
    gpuRun.setBuffer("g_coordinateFrames", b.g_coordinateFrames.data(), vecBytes(b.g_coordinateFrames));
    gpu::bindSimulateStatics(gpuRun, b);
    std::vector<float> zeroTex(4 * 2 * 2 * 2, 0.0f);
    const bool wind = sc.sim.sdk11.g_applyHForce;
    if (!wind) gpuRun.setImage3D("g_FluidVelocityTexture", 2, 2, 2, zeroTex.data());
    std::string report = "[";
    int failures = 0;
    std::vector<Vec4f> pos(b.particlePositions.size()), prev(pos.size());
    for (int f = 0; f < frames; ++f) {
      sdk11::Float4x4 inc;
      if (!still && la.animation && !la.animation->increments.empty())
        inc = sdk11::fromRowMajor(la.animation->increments[size_t(f) % la.animation->increments.size()]);
      cpu.frame(inc);
      gpuRun.setUniformMembers("cbPerFrame", gpu::perFrameMembers(cpu.lastPerFrame()));
      gpuRun.setUniformMembers("cbOnceOnly", gpu::onceOnlyMembers(cpu.lastOnceOnly()));
      if (wind) {
        const sdk11::VelocityTexture3D& v = cpu.fluid()->velocity();
        gpuRun.setImage3D("g_FluidVelocityTexture", v.width, v.height, v.depth, &v.texels[0].x);
      }
      const double sec = gpuRun.dispatch(b.strandCount());
      gpuRun.read("particlePositions", pos.data(), vecBytes(pos));
      gpuRun.read("previousParticlePositions", prev.data(), vecBytes(prev));
      const Compare cp = compare(b.particlePositions, pos), cq = compare(b.previousParticlePositions, prev);
      std::printf("step %2d: positions %6llu/%llu bit-identical, max |d| %.3g (%.3g of |x|, %llu ulp); prev %llu/%llu; %.2f ms\n",
                  f + 1, (unsigned long long)cp.identical, (unsigned long long)cp.elements, cp.maxAbs, cp.maxRelToMagnitude,
                  (unsigned long long)cp.maxUlp, (unsigned long long)cq.identical, (unsigned long long)cq.elements, sec * 1e3);
      failures += cp.identical != cp.elements;
      report += cat(f ? "," : "", "{\"step\":", f + 1, ",\"identical\":", cp.identical, ",\"elements\":", cp.elements,
                    ",\"max_abs\":", cp.maxAbs, ",\"max_rel_to_magnitude\":", cp.maxRelToMagnitude, ",\"max_ulp\":", cp.maxUlp,
                    ",\"prev_identical\":", cq.identical, ",\"non_finite\":", cp.nonFinite ? "true" : "false", ",\"ms\":", sec * 1e3, "}");
    }
    report += "]\n";
    if (!json.empty()) std::ofstream(json) << cat("{\"device\":\"", gpuRun.deviceName(), "\",\"still\":", still ? "true" : "false",
                                                  ",\"wind\":", wind ? "true" : "false", ",\"steps\":", report, "}\n");
    std::printf("%s: %d of %d steps differ from the CPU passes in some bit\n", gpuRun.deviceName().c_str(), failures, frames);
    return failures ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hairref_shader_check: %s\n", e.what());
    return 2;
  }
}
