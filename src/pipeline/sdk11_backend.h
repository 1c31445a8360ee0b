#pragma once
// Where the sdk11 profile's shader passes run. Without a backend every pass is the CPU's
// (sim/sdk11_simulate.h, geom/sdk11_tessellate.h, geom/sdk11_interpolate.h); a backend
// replaces the passes it has twins for (gpu/sdk11_vulkan.h: the Vulkan build) and the
// others stay on the CPU, fed with the backend's read-back buffers. The run folder is the
// same either way, so `hairref diff CPU_RUN GPU_RUN` compares the two pass by pass.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "geom/sdk11_interpolate.h"
#include "geom/sdk11_tessellate.h"
#include "render/sdk11_render.h"
#include "sim/sdk11_host.h"

namespace hairref {

struct Sdk11Backend {
  std::string name;                             // "vulkan"
  std::map<std::string, std::string> manifest;  // device, driver, shader hashes, injected bug
  // The passes it runs (SDK pass name -> backend); the others run on the CPU.
  std::map<std::string, std::string> passes;
  sdk11::Simulation::Dispatch updateParticlesSimulate;
  // The wind fluid's passes (voxelized obstacles, advection, impulse, divergence, Jacobi, projection).
  sdk11::Fluid::Passes fluidPasses;
  // TessellateGSBSplineSB, TessellateVSBSplineSBCFs, TessellateVSBSplineLengths.
  std::function<void(const sdk11::TessellationInput&, const sdk11::SimulateBuffers&, sdk11::TessellatedBuffers*)> tessellate;
  std::function<sdk11::ObstacleTexture(const sdk11::CbOnceOnly&, const std::vector<sdk11::Implicit>&,
                                       const sdk11::Float4x4& gridToWorld, float densityThreshold)>
      voxelizeObstacles;
  // InterpolateDSMultiStrandCollisionsWithGS, then InterpolateDSMultiStrand and
  // InterpolateDSSingleStrand (the draws' layout is the host's, as the hull shaders' counts).
  std::function<sdk11::CollisionsTexture(const sdk11::InterpolateConstants&, const sdk11::TessellationInput&,
                                         const sdk11::TessellatedBuffers&, const sdk11::StrandVariables&,
                                         const sdk11::InterpolationInput&, const sdk11::ObstacleTexture&, const Image8* clumpMap,
                                         const Image8* baryMap)>
      renderCollisions;
  std::function<void(const sdk11::InterpolateConstants&, const sdk11::TessellationInput&, const sdk11::TessellatedBuffers&,
                     const sdk11::StrandVariables&, const sdk11::InterpolationInput&, const sdk11::CollisionsTexture&,
                     const Image8* clumpMap, const Image8* baryMap, sdk11::InterpolatedHair*)>
      renderInterpolatedHair;
  // The shadow map's depth pass (InterpolateGSDepthVS + RenderDepthPSSmall), then ShadowPCF per vertex.
  std::function<void(const sdk11::Sdk11ShadowPass&, std::vector<float>* map, std::vector<float>* vertexShadow)> shadowMapPass;
  // The main pass (depth pre-pass, floor, face, scalp, hair strips with RenderPS; MSAA, resolve).
  std::function<void(const sdk11::Sdk11MainPass&, std::vector<std::array<uint8_t, 4>>*, std::vector<float>*)> mainPass;
  // Device time per pass, summed since the start (seconds; empty without timestamps).
  std::function<std::map<std::string, double>()> deviceSeconds;
};

}  // namespace hairref
