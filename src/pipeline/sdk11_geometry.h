#pragma once
// One frame of the sdk11 profile's geometry, in OnD3D11FrameRender's order after the
// simulation: the three tessellation passes, the obstacle voxelization, the collision
// pass, then the M and S interpolation draws (geom/sdk11_tessellate.h,
// geom/sdk11_interpolate.h); render/sdk11_render.h draws the result.
#include <cstdint>
#include <vector>

#include "geom/sdk11_interpolate.h"
#include "geom/sdk11_tessellate.h"
#include "pipeline/pipeline.h"
#include "pipeline/sdk11_backend.h"
#include "render/sdk11_render.h"
#include "sim/sdk11_host.h"

namespace hairref {

struct Sdk11Geometry {
  sdk11::TessellationInput tessInput;
  sdk11::InterpolationInput interpInput;
  sdk11::InterpolateConstants constants;
  sdk11::TessellatedBuffers tess;
  sdk11::ObstacleTexture obstacles;
  sdk11::CollisionsTexture collisions;
  sdk11::InterpolatedHair hair;
  const LoadedAssets::Sdk11Maps* maps = nullptr;
  const Sdk11Backend* backend = nullptr;  // runs the passes it has twins for (null: all on the CPU)

  Sdk11Geometry(const HairAsset& asset, const LoadedAssets::Sdk11Maps& maps, bool curly);
  // eye: the camera (for the LOD factors, from |eye - g_Center|).
  void frame(const sdk11::Simulation& sim, const Vec3d& eye);
  // What renderSdk11Frame draws from this frame: the hair, the simulation's transforms and
  // strand variables, the asset's light-box sizes, the textures and meshes (face: null for
  // none), with a backend's shadow and main passes when it has them.
  sdk11::Sdk11Scene frameScene(const sdk11::Simulation& sim, const HairAsset& asset, const TriMesh* face) const;
};

}  // namespace hairref
