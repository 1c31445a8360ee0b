// The Vulkan build of the sdk11 passes (gpu/sdk11_vulkan.h) on this machine's Vulkan
// device (lavapipe in CI) against the CPU passes: the simulation twin on its own (bit for
// bit under motion and a wind that moves the hair; close with angular forces on), then
// whole runs diffed by the oracle with its default tolerances (they must pass), then each
// injected shader bug (they must fail, naming the buffer the bug writes first).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <set>

#include "core/error.h"
#include "gpu/sdk11_vulkan.h"
#include "io/npy.h"
#include "oracle/diff.h"
#include "pipeline/pipeline.h"
#include "pipeline/sdk11_geometry.h"
#include "render/sdk11_render.h"
#include "test_util.h"

using namespace hairref;
namespace fs = std::filesystem;

namespace {

// The built-in procedural head under the sdk11 profile with the wind, the frame small and
// without shadows unless a test turns them on (the shadow pass is a GPU pass), at 4x MSAA
// so that lavapipe (1 or 4 samples) draws the main pass too.
Scene proceduralSdk11(uint32_t frames) {
  SceneOverrides ov;
  ov.frames = frames;
  Scene sc = loadScene(hairref::test::sourceDir() + "/data/scenes/procedural-sdk11.toml", ov);
  sc.sdk11Render.width = 64;
  sc.sdk11Render.height = 48;
  sc.sdk11Render.shadows = false;
  sc.sdk11Render.samples = 4;
  return sc;
}

// A Vulkan backend, or null (the test skips) where this machine has no device; the test
// command sets HAIRREF_REQUIRE_VULKAN, and then a missing device is a failure.
std::shared_ptr<Sdk11Backend> backendOrSkip(const Scene& sc, const std::string& bug, std::string* why) {
  try {
    return gpu::makeVulkanSdk11Backend(sc, {"", bug, HAIRREF_SHADER_DIR});
  } catch (const Error& e) {
    if (std::getenv("HAIRREF_REQUIRE_VULKAN")) ADD_FAILURE() << e.what();
    *why = e.what();
    return nullptr;
  }
}

std::string runTo(const Scene& sc, const std::string& name, std::shared_ptr<Sdk11Backend> backend) {
  RunOptions opt;
  opt.outDir = hairref::test::tempDir(name);
  opt.quiet = true;
  if (backend) opt.makeSdk11Backend = [backend](const Scene&) { return backend; };
  return runScene(sc, opt).outDir;
}

}  // namespace

// 8 steps of a turning, moving head (the roots follow, the implicits move, the wind
// blows) on the CPU and through the twin; returns the largest position difference and the
// count of float4 that differ in some bit.
// The largest coordinate difference between two position buffers.
double maxDifference(const std::vector<Vec4f>& a, const std::vector<Vec4f>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) d = std::max(d, std::fabs(double(a[i].xyz()[k]) - double(b[i].xyz()[k])));
  return d;
}

struct SimCompare {
  double maxAbs = 0;
  uint64_t differing = 0;
  std::vector<Vec4f> gpuPositions;
};
SimCompare compareSimulation(const Scene& sc, const Sdk11Backend& backend) {
  LoadedAssets la = loadSceneAssets(sc);
  sdk11::Simulation cpu(sc.sim.sdk11, la.hair, nullptr), gpu(sc.sim.sdk11, la.hair, nullptr);
  gpu.setDispatch(backend.updateParticlesSimulate);
  const sdk11::Float4x4 inc = sdk11::multiply(sdk11::d3dxRotationY(0.03f), sdk11::d3dxTranslation(0.05f, 0.0f, 0.02f));
  SimCompare c;
  for (int f = 0; f < 8; ++f) {
    cpu.frame(inc);
    gpu.frame(inc);
  }
  const auto& a = cpu.buffers().particlePositions;
  const auto& b = gpu.buffers().particlePositions;
  for (size_t i = 0; i < a.size(); ++i) c.differing += std::memcmp(&a[i], &b[i], sizeof(Vec4f)) != 0;
  c.maxAbs = maxDifference(a, b);
  c.gpuPositions = b;
  return c;
}

// At the SDK's wind (0.05). Open (docs/gpu.md): at 0.15, the strongest slider setting,
// 261 of 4,593 vertices differ after 8 frames, by up to 7.9e-6; the cause is not found yet.
TEST(VulkanBackend, SimulationTwinIsBitIdenticalUnderMotionAndWind) {
  Scene sc = proceduralSdk11(1);
  std::string why;
  auto backend = backendOrSkip(sc, "", &why);
  if (!backend) GTEST_SKIP() << why;
  const SimCompare c = compareSimulation(sc, *backend);
  EXPECT_EQ(c.differing, 0u) << backend->manifest.at("device") << ": max |difference| " << c.maxAbs;
  Scene still = sc;
  still.sim.sdk11.g_applyHForce = false;
  const SimCompare calm = compareSimulation(still, *backend);
  const double moved = maxDifference(c.gpuPositions, calm.gpuPositions);
  std::printf("the wind moves the hair by %.3g in 8 frames\n", moved);
  EXPECT_GT(moved, 5e-4);  // the wind is in play: 1.6e-3 measured
}

// AddAngularForces is off in the SDK but the twin has it: with it on, the positions follow
// the frames, whose asin differs on the GPU (VulkanRunner.TranscendentalsAgainstTheCLibrary),
// so they cannot be bit for bit; they stay within 1e-3 hair units (measured 2.1e-4)
// while the forces themselves move the hair by far more than that (so the branch runs).
TEST(VulkanBackend, SimulationTwinWithAngularForcesStaysClose) {
  Scene sc = proceduralSdk11(1);
  std::string why;
  auto backend = backendOrSkip(sc, "", &why);
  if (!backend) GTEST_SKIP() << why;
  const SimCompare off = compareSimulation(sc, *backend);
  sc.sim.sdk11.g_addAngularForces = true;
  const SimCompare on = compareSimulation(sc, *backend);
  const double moved = maxDifference(on.gpuPositions, off.gpuPositions);
  std::printf("angular forces: CPU vs GPU max |difference| %.3g; the forces move the hair by %.3g\n", on.maxAbs, moved);
  EXPECT_LT(on.maxAbs, 1e-3);
  EXPECT_GT(moved, 100 * on.maxAbs);
}

TEST(VulkanBackend, RunPassesTheOracleWithDefaultTolerances) {
  Scene sc = proceduralSdk11(6);  // past the four frames without integration
  sc.sdk11Render.shadows = true;  // the shadow map's depth pass on the graphics pipeline
  sc.sdk11Render.shadowMapSize = 256;
  std::string why;
  auto backend = backendOrSkip(sc, "", &why);
  if (!backend) GTEST_SKIP() << why;
  const std::string cpu = runTo(sc, "vk_cpu", nullptr), gpu = runTo(sc, "vk_gpu", backend);
  const auto tol = defaultTolerances();
  for (uint32_t f = 0; f < sc.frames; ++f) {
    const std::string frame = cat("frame_", f < 10 ? "000" : "00", f);
    const RunDiff d = diffPaths(cpu + "/" + frame, gpu + "/" + frame, tol);
    EXPECT_NE(d.verdict, Verdict::kFail) << frame << "\n" << diffTable(d);
    EXPECT_TRUE(d.firstDivergent.empty()) << frame;
    bool sawPositions = false, sawVoxels = false;
    for (const BufferDiff& b : d.buffers) {
      sawPositions |= b.name == "particlePositions";
      sawVoxels |= b.name == "Texture_Voxelized_Obstacles";
      static const std::set<std::string> exact = {"RENDER_TARGET_OBSTACLES", "particlePositions", "g_TessellatedMasterStrand",
                                                  "Texture_Voxelized_Obstacles", "coverage"};
      if (exact.count(b.name)) {
        for (const FieldDiff& fd : b.fields) EXPECT_EQ(fd.maxUlp, 0) << b.name << " " << frame << ": bit for bit on lavapipe (measured)";
      }
      // The impulse's exp is the driver's (VulkanRunner.TranscendentalsAgainstTheCLibrary), so
      // a wind value can land one R16 step away: 4.8e-7 at most, measured.
      if (b.name == "RENDER_TARGET_PRESSURE" || b.name == "g_FluidVelocityTexture") {
        for (const FieldDiff& fd : b.fields) EXPECT_LT(fd.maxAbs, 1e-6) << b.name << " " << frame;
      }
    }
    EXPECT_TRUE(sawPositions && sawVoxels);
  }
  // The manifest says where each pass ran.
  const std::string m = hairref::test::readFile(gpu + "/frame_0000/manifest.json");
  EXPECT_NE(m.find("\"UpdateParticlesSimulate\": \"vulkan\""), std::string::npos);
  EXPECT_NE(m.find("spirv_sha256.UpdateParticlesSimulate"), std::string::npos);
  EXPECT_NE(m.find("\"main_pass\": \"vulkan, 4x MSAA\""), std::string::npos) << "the main pass ran on the device";
  EXPECT_NE(m.find("\"RenderPS\": \"vulkan\""), std::string::npos);
}

// A device without the scene's MSAA sample count (lavapipe has no 8x) leaves the main pass
// on the CPU and says so; the graphics runner refuses the count outright.
TEST(VulkanBackend, MainPassStaysOnTheCpuWithoutTheSampleCount) {
  Scene sc = proceduralSdk11(1);
  sc.sdk11Render.samples = 8;
  std::string why;
  auto backend = backendOrSkip(sc, "", &why);
  if (!backend) GTEST_SKIP() << why;
  auto device = gpu::Device::open("");
  const bool has8 = (device->info().sampleCounts & 8u) != 0;
  EXPECT_EQ(bool(backend->mainPass), has8);
  EXPECT_EQ(backend->passes.at("RenderPS"), has8 ? "vulkan" : "cpu");
  if (!has8) {
    EXPECT_NE(backend->manifest.at("main_pass").find("cannot draw with 8 samples"), std::string::npos) << backend->manifest.at("main_pass");
    const gpu::SpirvModule vs = gpu::loadSpirv(cat(HAIRREF_SHADER_DIR, "/MeshVS.spv"), true);
    const gpu::SpirvModule ps = gpu::loadSpirv(cat(HAIRREF_SHADER_DIR, "/MeshPS.spv"), true);
    EXPECT_THROW(gpu::ShaderRunner(device, {{&vs, "MeshVS", &ps, "MeshPS"}}, gpu::TargetDesc{4, 4, 8, {gpu::TargetFormat::kRGBA8}}), Error);
  }
}

TEST(VulkanBackend, EveryInjectedShaderBugFailsNamingItsBuffer) {
  // Four frames: the procedural head's wind is weak (texels near R16's smallest steps), and
  // the fluid bugs need three frames to reach 64 half-float steps; the others show in frame 0.
  const Scene sc = proceduralSdk11(4);
  std::string why;
  if (!backendOrSkip(sc, "", &why)) GTEST_SKIP() << why;
  const std::string cpu = runTo(sc, "bug_cpu", nullptr);
  Scene shadowed = sc;  // the shadow pass's bug needs the shadow map
  shadowed.frames = 2;
  shadowed.sdk11Render.shadows = true;
  shadowed.sdk11Render.shadowMapSize = 256;
  const std::string cpuShadowed = runTo(shadowed, "bug_cpu_shadowed", nullptr);
  // A shading bug needs pixels and light: at 64 x 48 the hair covers too few, and without
  // shadows the highlights saturate alike (measured: PRIMARY_SHIFT_SIGN passes as a warning).
  Scene large = sc;
  large.frames = 2;
  large.sdk11Render.width = 256;
  large.sdk11Render.height = 192;
  large.sdk11Render.shadows = true;
  const std::string cpuLarge = runTo(large, "bug_cpu_large", nullptr);
  {  // the reference has something inside the voxelized obstacles, so NO_SHRINK can show
    const Buffer v = readNpy(cpu + "/frame_0000/Texture_Voxelized_Obstacles.npy");
    size_t filled = 0;
    for (size_t i = 0; i < v.count; ++i) filled += v.as<float>()[i] > 0.0f;
    ASSERT_GT(filled, 100u);
  }
  // Every bug module CMake builds is in the list (and the loop below checks the reverse).
  for (const auto& f : fs::directory_iterator(HAIRREF_SHADER_DIR)) {
    const std::string stem = f.path().stem().string();  // ENTRY.BUG for a bug module
    const size_t dot = stem.find('.');
    if (dot == std::string::npos) continue;
    bool listed = false;
    for (const gpu::ShaderBug& bug : gpu::shaderBugs()) listed |= bug.entry == stem.substr(0, dot) && bug.name == stem.substr(dot + 1);
    EXPECT_TRUE(listed) << f.path() << " is built but not in gpu::shaderBugs()";
  }
  const auto tol = defaultTolerances();
  for (const gpu::ShaderBug& bug : gpu::shaderBugs()) {
    ASSERT_TRUE(fs::exists(cat(HAIRREF_SHADER_DIR, "/", bug.entry, ".", bug.name, ".spv"))) << bug.name << ": CMakeLists.txt builds it";
    const bool shadowPass = bug.entry == "InterpolateGSDepthVS", shading = bug.entry == "RenderPS";
    Scene run = shadowPass ? shadowed : shading ? large : sc;
    run.frames = bug.entry.rfind("fluid", 0) == 0 ? 4 : 2;
    const std::string gpu = runTo(run, "bug_" + bug.name, backendOrSkip(run, bug.name, &why));
    const std::string& ref = shadowPass ? cpuShadowed : shading ? cpuLarge : cpu;
    std::string first;  // in the first frame that fails
    for (uint32_t f = 0; f < run.frames && first.empty(); ++f) {
      const std::string frame = cat("frame_000", f);
      const RunDiff d = diffPaths(ref + "/" + frame, gpu + "/" + frame, tol);
      if (d.verdict == Verdict::kFail) first = d.firstDivergent;
    }
    EXPECT_EQ(first, bug.firstDivergent) << bug.name << " (" << bug.what << ")";
  }
}

// The CLI's errors for what the Vulkan build cannot do: a device that is not there (the
// message lists the ones there are), a scene of another profile, an unknown bug name.
TEST(VulkanBackend, CliSaysWhatIsWrong) {
  std::string why;
  if (!backendOrSkip(proceduralSdk11(1), "", &why)) GTEST_SKIP() << why;
  const std::string src = hairref::test::sourceDir(), out = hairref::test::tempDir("vk_cli");
  std::string text;
  EXPECT_EQ(hairref::test::runCli("run " + src + "/data/scenes/procedural-sdk11.toml --frames 1 --backend vulkan --device 99 --out " + out, &text), 1);
  EXPECT_NE(text.find("no device matches '99'"), std::string::npos) << text;
  EXPECT_NE(text.find("devices here:"), std::string::npos) << text;
  EXPECT_EQ(hairref::test::runCli("run " + src + "/data/scenes/default.toml --frames 1 --backend vulkan --out " + out, &text), 1);
  EXPECT_NE(text.find("runs the sdk11 profile's shaders"), std::string::npos) << text;
  EXPECT_EQ(hairref::test::runCli("run " + src + "/data/scenes/procedural-sdk11.toml --frames 1 --backend vulkan --inject-shader-bug NOPE --out " + out, &text), 1);
  EXPECT_NE(text.find("unknown shader bug 'NOPE' (there are: ODD_BEFORE_EVEN"), std::string::npos) << text;
  EXPECT_EQ(hairref::test::runCli("run " + src + "/data/scenes/procedural-sdk11.toml --frames 1 --device lavapipe --out " + out, &text), 1);
  EXPECT_NE(text.find("need --backend vulkan"), std::string::npos) << text;
}

// The main pass alone: the same hair, shadow map and scene drawn by the CPU rasterizer and
// by the graphics pipeline (the procedural head, and the SDK asset with its face, scalp
// and textures where ../shared/data has it), 4x MSAA. Measured on lavapipe: coverage bit
// for bit but for one pixel; bytes equal 98.3% (procedural) and 97.4% (SDK asset), one
// step 1.5-1.7% (the resolve's and pow's rounding), 2 steps or more 0.006% and 1.16%, 8 or
// more 0.002% and 0.15%: samples where crossing strips lie at nearly equal depth and the
// two rasterizers' depth interpolation picks different strands (docs/gpu.md). The bounds
// are about twice those (8 steps and more: 3x).
TEST(VulkanBackend, MainPassTwinDrawsTheCpuFrame) {
  std::vector<Scene> scenes = {proceduralSdk11(6)};
  const std::string asset = hairref::test::sourceDir() + "/../shared/data/nvidia-longhair";
  if (fs::exists(asset)) {
    SceneOverrides ov;
    ov.assetsDir = asset;
    ov.frames = 6;
    scenes.push_back(loadScene(hairref::test::sourceDir() + "/data/scenes/nvidia-longhair-sdk11.toml", ov));
  }
  for (Scene& sc : scenes) {
    sc.sdk11Render.width = 256;
    sc.sdk11Render.height = 192;
    sc.sdk11Render.samples = 4;
    sc.sdk11Render.shadows = true;
    std::string why;
    auto backend = backendOrSkip(sc, "", &why);
    if (!backend) GTEST_SKIP() << why;
    LoadedAssets la = loadSceneAssets(sc);
    sdk11::Simulation sim(sc.sim.sdk11, la.hair, la.stiffnessMap ? &*la.stiffnessMap : nullptr);
    for (uint32_t f = 0; f < sc.frames; ++f)
      sim.frame(la.animation && !la.animation->increments.empty() ? sdk11::fromRowMajor(la.animation->increments[f]) : sdk11::Float4x4());
    Sdk11Geometry geom(la.hair, *la.sdk11Maps, false);
    geom.frame(sim, Vec3d(sc.sdk11Render.eye));
    const TriMesh* face = la.hair.meshes.empty() ? nullptr : &la.hair.meshes[0];
    sdk11::Sdk11Scene scn = geom.frameScene(sim, la.hair, face);
    const sdk11::Sdk11Frame cpu = sdk11::renderSdk11Frame(sc.sdk11Render, scn);
    scn.mainPass = backend->mainPass;
    const sdk11::Sdk11Frame gpu = sdk11::renderSdk11Frame(sc.sdk11Render, scn);
    ASSERT_EQ(cpu.pixels.size(), gpu.pixels.size());
    size_t steps[4] = {0, 0, 0, 0}, coverage = 0, hairPixels = 0;  // byte differences 0, 1, 2..7, 8+
    for (size_t i = 0; i < cpu.pixels.size(); ++i) {
      coverage += cpu.hairCoverage[i] != gpu.hairCoverage[i];
      hairPixels += cpu.hairCoverage[i] > 0;
      for (int c = 0; c < 3; ++c) {
        const int d = std::abs(int(cpu.pixels[i][size_t(c)]) - int(gpu.pixels[i][size_t(c)]));
        ++steps[d == 0 ? 0 : d == 1 ? 1 : d < 8 ? 2 : 3];
      }
    }
    const double n = 3.0 * double(cpu.pixels.size());
    std::printf("%s main pass on %s: %zu hair pixels; bytes equal %.4f, one step %.4f, 2-7 %.5f, 8+ %.5f; coverage differs at %zu\n",
                sc.name.c_str(), backend->manifest.at("device").c_str(), hairPixels, double(steps[0]) / n, double(steps[1]) / n,
                double(steps[2]) / n, double(steps[3]) / n, coverage);
    EXPECT_GT(hairPixels, 1000u) << "the hair is in the frame";
    EXPECT_GT(double(steps[0]) / n, 0.97) << sc.name;
    EXPECT_LT(double(steps[1]) / n, 0.035) << sc.name;
    EXPECT_LT(double(steps[2] + steps[3]) / n, 0.025) << sc.name;
    EXPECT_LT(double(steps[3]) / n, 0.005) << sc.name;
    EXPECT_LE(double(coverage), 0.001 * double(cpu.pixels.size())) << sc.name;
  }
}

// The calibrated one-step tolerances (data/tolerances/sdk11-one-step.json, from
// scripts/calibrate_tolerances.sh) on a head the calibration never saw (procedural seed 7),
// every moving frame judged one step at a time: the Vulkan build passes; the odd batch
// before the even one fails at every frame (the constraints run from the first); a time step 0.1% long is at
// the edge (up to ~90 ulps of |p| after one step, 3x the worst harmless build's 32): every
// frame warns, none fails (docs/oracle.md, "Calibration").
TEST(VulkanBackend, CalibratedOneStepTolerancesPassAHeldOutHeadAndFailABug) {
  std::string why;
  if (!backendOrSkip(proceduralSdk11(1), "", &why)) GTEST_SKIP() << why;
  const std::string src = hairref::test::sourceDir(), out = hairref::test::tempDir("vk_calibrated");
  const std::string run = "run " + src + "/data/scenes/procedural-sdk11.toml --frames 8 --sim-only --quiet --set scene.seed=7 ";
  const std::string tol = " --mode one-step --tolerances " + src + "/data/tolerances/sdk11-one-step.json";
  auto verdicts = [](const std::string& table) {
    std::map<std::string, int> n;
    std::istringstream in(table);
    std::string frame, verdict;
    for (std::string line; std::getline(in, line);) {
      std::istringstream l(line);
      if (l >> frame >> verdict && frame.rfind("frame_", 0) == 0) ++n[verdict];
    }
    return n;
  };
  std::string text;
  for (const std::string bug : {"", "ODD_BEFORE_EVEN", "TIME_STEP"}) {
    const std::string cand = out + "/vk" + bug, steps = out + "/one_step" + bug;
    ASSERT_EQ(hairref::test::runCli(run + "--backend vulkan --out " + cand + (bug.empty() ? "" : " --inject-shader-bug " + bug), &text), 0)
        << text;
    ASSERT_EQ(hairref::test::runCli(run + "--one-step-from " + cand + " --out " + steps, &text), 0) << text;
    const int status = hairref::test::runCli("diff " + steps + " " + cand + tol, &text);
    const auto n = verdicts(text);
    if (bug.empty()) {
      EXPECT_EQ(status, 0) << "a false alarm: " << text;
      EXPECT_EQ(n.count("fail"), 0u) << text;
    } else if (bug == "ODD_BEFORE_EVEN") {
      EXPECT_EQ(status, 1) << text;
      EXPECT_NE(text.find("the runs part at frame_0000: particlePositions"), std::string::npos) << text;
      EXPECT_EQ(n.at("fail"), 8) << "every frame fails: " << text;
    } else {
      EXPECT_EQ(status, 0) << text;
      EXPECT_EQ(n.at("warn"), 8) << "every frame is flagged: " << text;
    }
  }
}
