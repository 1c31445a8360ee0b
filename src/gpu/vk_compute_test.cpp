// The Vulkan runner on the CPU's Vulkan driver (lavapipe in CI): the driver's
// transcendentals against the C library's, the tessellation and obstacle-voxel twins bit
// for bit with the CPU passes once every float operation is marked NoContraction, and the
// loader's decorations.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <random>

#include "core/error.h"
#include "gpu/vk_compute.h"
#include "geom/sdk11_interpolate.h"
#include "geom/sdk11_tessellate.h"
#include "sim/sdk11_fluid.h"
#include "sim/sdk11_host.h"

using namespace hairref;
using namespace hairref::sdk11;

namespace {
// A runner for one compiled twin, or null when this machine has no Vulkan device (the test
// command sets HAIRREF_REQUIRE_VULKAN, and then a missing device is a failure).
std::unique_ptr<gpu::ShaderRunner> runnerFor(const std::string& entry, std::string* skip) {
  gpu::SpirvModule mod = gpu::loadSpirv(std::string(HAIRREF_SHADER_DIR) + "/" + entry + ".spv", true);
  EXPECT_GT(mod.noContractionAdded, 0u);
  try {
    return std::make_unique<gpu::ShaderRunner>(mod, entry);
  } catch (const Error& e) {
    if (std::getenv("HAIRREF_REQUIRE_VULKAN")) ADD_FAILURE() << "no Vulkan device: " << e.what();
    *skip = e.what();
    return nullptr;
  }
}
std::vector<uint8_t> bytesOf(const void* p, size_t n) { return std::vector<uint8_t>((const uint8_t*)p, (const uint8_t*)p + n); }
}  // namespace

// The loader marks a vertex shader's position Invariant (the main pass draws the face in a
// depth pre-pass and again at depth Equal, through different pipelines) and leaves other
// stages alone; the module's own decorations are kept.
TEST(VulkanRunner, VertexPositionsAreMarkedInvariant) {
  const std::string dir = HAIRREF_SHADER_DIR;
  EXPECT_EQ(gpu::loadSpirv(dir + "/MeshVS.spv", true).invariantAdded, 1u);
  EXPECT_EQ(gpu::loadSpirv(dir + "/InterpolateGSVS.spv", true).invariantAdded, 1u);
  EXPECT_EQ(gpu::loadSpirv(dir + "/RenderPS.spv", true).invariantAdded, 0u);
  EXPECT_EQ(gpu::loadSpirv(dir + "/UpdateParticlesSimulate.spv", true).invariantAdded, 0u);
}

// The driver's asin, sin, cos and exp against the C library's (rule N7) on [0, 1] (exp on
// [-4, 0]), the ranges the frame rotation, the multi-strand blend and the wind's impulse
// feed them: where the Vulkan build's frames, blend and wind part from the CPU's (docs/gpu.md). Printed, and bounded from above so a
// driver far worse than measured fails.
TEST(VulkanRunner, TranscendentalsAgainstTheCLibrary) {
  std::string skip;
  auto run = runnerFor("transcendentals", &skip);
  if (!run) GTEST_SKIP() << "no Vulkan device here: " << skip;
  const uint32_t n = 1 << 16;
  std::vector<Vec4f> v(n);
  for (uint32_t i = 0; i < n; ++i) v[i] = Vec4f(float(i) / float(n - 1), 0, 0, 0);
  run->setBuffer("values", v.data(), v.size() * sizeof(Vec4f));
  run->setUniformMembers("Count", {bytesOf(&n, 4)});
  run->dispatch((n + 63) / 64);
  std::vector<Vec4f> out(n);
  run->read("values", out.data(), out.size() * sizeof(Vec4f));
  double err[4] = {0, 0, 0, 0};
  uint32_t identical[4] = {0, 0, 0, 0};
  for (uint32_t i = 0; i < n; ++i) {
    const float x = v[i].x, ref[4] = {std::asin(x), std::sin(x), std::cos(x), std::exp(-4.0f * x)};
    const float got[4] = {out[i].x, out[i].y, out[i].z, out[i].w};
    for (int k = 0; k < 4; ++k) {
      err[k] = std::max(err[k], std::fabs(double(got[k]) - double(ref[k])));
      identical[k] += std::memcmp(&got[k], &ref[k], 4) == 0;
    }
  }
  std::printf("%s: max |error| asin %.3g, sin %.3g, cos %.3g, exp %.3g; bit-identical %u, %u, %u, %u of %u\n",
              run->deviceName().c_str(), err[0], err[1], err[2], err[3], identical[0], identical[1], identical[2], identical[3], n);
  EXPECT_LT(err[0], 1e-3);  // lavapipe (LLVM 15): 3.9e-4, a polynomial, not the C library's asin
  EXPECT_LT(err[1], 1e-5);
  EXPECT_LT(err[2], 1e-5);
  EXPECT_LT(err[3], 1e-5);
}

// The tessellation passes' twins (shaders/Tessellate*.hlsl, named after the SDK passes)
// against geom/sdk11_tessellate.cpp over strands of 3 to 40 control vertices with random
// positions and frames: bit for bit.
TEST(VulkanRunner, TessellationTwinsMatchTheCpuPassesBitForBit) {
  std::string skip;
  auto pos = runnerFor("TessellateGSBSplineSB", &skip);
  if (!pos) GTEST_SKIP() << "no Vulkan device here: " << skip;
  auto frames = runnerFor("TessellateVSBSplineSBCFs", &skip);
  auto lengths = runnerFor("TessellateVSBSplineLengths", &skip);
  ASSERT_TRUE(frames && lengths);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  HairAsset a;
  a.strandOffsets = {0};
  for (int s = 0; s < 60; ++s) {
    const int n = 3 + (s * 7) % 38;
    Vec3f p(u(rng), u(rng), u(rng));
    for (int i = 0; i < n; ++i) {
      a.positions.push_back(Vec4f(p, i < 2 ? -1.0f : (i == n - 1 ? 1.0f : 0.0f)));
      p = p + Vec3f(0.3f * u(rng), -0.5f + 0.1f * u(rng), 0.3f * u(rng));
    }
    a.strandOffsets.push_back(uint32_t(a.positions.size()));
  }
  std::vector<Vec4f> cf(3 * a.positions.size());
  for (auto& f : cf) f = Vec4f(u(rng), u(rng), u(rng), 0.0f);
  const TessellationInput in = createTessellationInput(a);
  TessellatedBuffers cpu;
  tessellateGSBSplineSB(in, a.positions, &cpu);
  tessellateVSBSplineSBCFs(in, cf, &cpu);
  tessellateVSBSplineLengths(in, &cpu);
  const uint32_t n = in.vertexCount();
  const uint32_t groups = (n + 63) / 64;
  for (gpu::ShaderRunner* r : {pos.get(), frames.get(), lengths.get()}) {
    r->setBuffer("g_TessellatedMasterStrandVBInitial", in.g_TessellatedMasterStrandVBInitial.data(), n * sizeof(HairAdjacencyVertex));
    r->setUniformMembers("Tessellation", {bytesOf(&n, 4)});
  }
  std::vector<Vec4f> gpuPos(n), gpuTan(n), gpuFrames(3 * size_t(n));
  std::vector<float> gpuLen(n);
  pos->setBuffer("g_MasterStrandSB", a.positions.data(), a.positions.size() * sizeof(Vec4f));
  pos->setBuffer("g_TessellatedMasterStrand", gpuPos.data(), n * sizeof(Vec4f));
  pos->setBuffer("g_TessellatedTangents", gpuTan.data(), n * sizeof(Vec4f));
  pos->dispatch(groups);
  pos->read("g_TessellatedMasterStrand", gpuPos.data(), n * sizeof(Vec4f));
  pos->read("g_TessellatedTangents", gpuTan.data(), n * sizeof(Vec4f));
  frames->setBuffer("g_coordinateFramesSB", cf.data(), cf.size() * sizeof(Vec4f));
  frames->setBuffer("g_TessellatedMasterStrand", gpuPos.data(), n * sizeof(Vec4f));
  frames->setBuffer("g_tessellatedCoordinateFrames", gpuFrames.data(), gpuFrames.size() * sizeof(Vec4f));
  frames->dispatch(groups);
  frames->read("g_tessellatedCoordinateFrames", gpuFrames.data(), gpuFrames.size() * sizeof(Vec4f));
  lengths->setBuffer("g_LengthsToRoots", in.g_LengthsToRoots.data(), in.g_LengthsToRoots.size() * sizeof(float));
  lengths->setBuffer("g_TessellatedLengthsToRoots", gpuLen.data(), n * sizeof(float));
  lengths->dispatch(groups);
  lengths->read("g_TessellatedLengthsToRoots", gpuLen.data(), n * sizeof(float));
  auto differing = [](const void* x, const void* y, size_t count, size_t stride) {
    size_t d = 0;
    for (size_t i = 0; i < count; ++i) d += std::memcmp((const char*)x + i * stride, (const char*)y + i * stride, stride) != 0;
    return d;
  };
  EXPECT_EQ(differing(cpu.g_TessellatedMasterStrand.data(), gpuPos.data(), n, 16), 0u) << "positions on " << pos->deviceName();
  EXPECT_EQ(differing(cpu.g_TessellatedTangents.data(), gpuTan.data(), n, 16), 0u) << "tangents";
  EXPECT_EQ(differing(cpu.g_tessellatedCoordinateFrames.data(), gpuFrames.data(), 3 * size_t(n), 16), 0u) << "frames";
  EXPECT_EQ(differing(cpu.g_TessellatedLengthsToRoots.data(), gpuLen.data(), n, 4), 0u) << "lengths";
}

// The obstacle voxels' twin (shaders/voxelizeObstacles.hlsl) against
// geom/sdk11_interpolate.cpp::voxelizeObstacles: rotated, scaled spheres (tagged and not),
// a cylinder and a no-move sphere in a rotated grid, all 32^3 texels bit for bit.
TEST(VulkanRunner, ObstacleVoxelTwinMatchesTheCpuPassBitForBit) {
  std::string skip;
  auto run = runnerFor("voxelizeObstacles", &skip);
  if (!run) GTEST_SKIP() << "no Vulkan device here: " << skip;
  CbOnceOnly cb;
  cb.g_NumSphereImplicits = 3;
  cb.g_NumCylinderImplicits = 1;
  cb.g_NumSphereNoMoveImplicits = 1;
  const Float4x4 spheres[3] = {
      multiply(multiply(d3dxScaling(2.4f, 2.8f, 3.0f), d3dxRotationY(0.3f)), d3dxTranslation(0.02f, 1.1f, 0.16f)),
      multiply(multiply(d3dxScaling(1.2f, 1.0f, 1.1f), d3dxRotationX(-0.4f)), d3dxTranslation(0.0f, -0.8f, -1.3f)),
      multiply(d3dxScaling(1.5f, 1.5f, 1.5f), d3dxTranslation(3.0f, 0.0f, 0.0f))};
  for (int s = 0; s < 3; ++s) cb.CollisionSphereInverseTransformations[size_t(s)] = inverse(spheres[s]);
  cb.CollisionCylinderInverseTransformations[0] =
      inverse(multiply(multiply(d3dxScaling(1.6f, 2.8f, 1.6f), d3dxRotationZ(0.2f)), d3dxTranslation(0.0f, -1.5f, -0.5f)));
  cb.SphereNoMoveImplicitInverseTransform[0] = inverse(multiply(d3dxScaling(0.8f, 0.8f, 0.8f), d3dxTranslation(-3.0f, 1.0f, 0.5f)));
  std::vector<Implicit> implicits(5);
  implicits[0] = {Implicit::Type::kSphere, {}, true};
  implicits[1] = {Implicit::Type::kSphere, {}, true};
  implicits[2] = {Implicit::Type::kSphere, {}, false};  // not an interpolation obstacle: not voxelized
  implicits[3] = {Implicit::Type::kCylinder, {}, true};
  implicits[4] = {Implicit::Type::kSphereNoMove, {}, true};
  const Float4x4 gridToWorld = multiply(multiply(d3dxScaling(12.0f, 12.0f, 12.0f), d3dxRotationY(0.5f)), d3dxTranslation(0.1f, -0.3f, 0.2f));
  const ObstacleTexture cpu = voxelizeObstacles(cb, implicits, gridToWorld, 10.4f);
  const float inside = roundToHalf(10.4f * 2 + 0.0001f);
  const uint32_t sphereTags = 0x3, cylinderTags = 0x1, noMoveTags = 0x1;
  std::vector<float> gpuOut(cpu.texels.size(), -1.0f);
  run->setBuffer("Texture_Voxelized_Obstacles", gpuOut.data(), gpuOut.size() * sizeof(float));
  run->setUniformMembers("Obstacles", {bytesOf(gridToWorld.m.data(), 64), bytesOf(cb.CollisionSphereInverseTransformations.data(), 640),
                                       bytesOf(cb.CollisionCylinderInverseTransformations.data(), 640),
                                       bytesOf(cb.SphereNoMoveImplicitInverseTransform[0].m.data(), 64), bytesOf(&cb.g_NumSphereImplicits, 4),
                                       bytesOf(&cb.g_NumCylinderImplicits, 4), bytesOf(&cb.g_NumSphereNoMoveImplicits, 4),
                                       bytesOf(&sphereTags, 4), bytesOf(&cylinderTags, 4), bytesOf(&noMoveTags, 4), bytesOf(&inside, 4)});
  run->dispatch(1, 32, 32);
  run->read("Texture_Voxelized_Obstacles", gpuOut.data(), gpuOut.size() * sizeof(float));
  size_t filled = 0, differing = 0;
  for (size_t t = 0; t < cpu.texels.size(); ++t) {
    filled += cpu.texels[t] > 0.0f;
    differing += std::memcmp(&cpu.texels[t], &gpuOut[t], 4) != 0;
  }
  EXPECT_GT(filled, 1000u);  // the implicits cover part of the grid
  EXPECT_EQ(differing, 0u) << "on " << run->deviceName();
}
