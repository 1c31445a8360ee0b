#pragma once
// The Vulkan build of the sdk11 profile's shader passes: the HLSL twins in gpu/shaders/
// (one file per SDK pass, named after it), compiled to SPIR-V at build time and run by
// gpu/vk_compute.h on one device. It is a pipeline/sdk11_backend.h backend: the passes it
// has run on the GPU, the host code (Hair.cpp's constants, the wind fluid) and the passes
// without a twin yet stay on the CPU, and every GPU buffer is read back after its pass
// so the run folder has it under the SDK's name.
//
// GPU passes: the wind's six (fluidVoxelizeObstacles, fluidAdvectVelocity,
// fluidGaussianImpulse, fluidDivergence, fluidJacobiSweep, fluidProject);
// UpdateParticlesSimulate; TessellateGSBSplineSB, TessellateVSBSplineSBCFs,
// TessellateVSBSplineLengths; voxelizeObstacles; InterpolateDSMultiStrandCollisionsWithGS,
// InterpolateDSMultiStrand, InterpolateDSSingleStrand; the shadow map (InterpolateGSDepthVS
// + RenderDepthPSSmall, graphics) and ShadowPCF. docs/gpu.md has the table.
#include <memory>
#include <string>
#include <vector>

#include "gpu/vk_compute.h"
#include "pipeline/pipeline.h"
#include "pipeline/sdk11_backend.h"

namespace hairref::gpu {

// One injected shader bug of the discrimination suite: the pass whose shader is built with
// -DHAIRREF_BUG_<name> (CMakeLists.txt builds <entry>.<name>.spv), what it does, and the
// buffer the oracle must name as the first to diverge.
struct ShaderBug {
  std::string name, entry, what, firstDivergent;
};
const std::vector<ShaderBug>& shaderBugs();

struct VulkanOptions {
  std::string device;     // Device::open's selector ("" the first, lavapipe, nvidia, an index)
  std::string bug;        // a ShaderBug name, or "" for the correct shaders
  std::string shaderDir;  // the .spv files; "" = $HAIRREF_SHADER_DIR, else the build's folder
};
// Throws on a scene the twins cannot run (another profile, a fix the shaders lack), an
// unknown bug, a missing .spv or no Vulkan device, each saying how to fix it.
std::shared_ptr<Sdk11Backend> makeVulkanSdk11Backend(const Scene& scene, const VulkanOptions& options);

// UpdateParticlesSimulate's resources from the host's buffers, shared with the independent
// check of the SDK's own shader (sdk11_shader_check.cpp): the cbuffers member by member
// and the static texel buffers.
std::vector<std::vector<uint8_t>> perFrameMembers(const sdk11::CbPerFrame& c);
std::vector<std::vector<uint8_t>> onceOnlyMembers(const sdk11::CbOnceOnly& c);
void bindSimulateStatics(ShaderRunner& run, const sdk11::SimulateBuffers& b);

}  // namespace hairref::gpu
