#include "pipeline/sdk11_geometry.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace hairref {

Sdk11Geometry::Sdk11Geometry(const HairAsset& asset, const LoadedAssets::Sdk11Maps& m, bool curly) : maps(&m) {
  tessInput = sdk11::createTessellationInput(asset);
  if (asset.guideTriangles.empty())
    throw Error(cat("sdk11 geometry: the asset has no multi-strand wisps (", asset.triangulationSource, ")"));
  interpInput = sdk11::createInterpolationInput(asset, tessInput, m.clumpCounts, m.wispCounts, asset.guideTriangles);
  constants.doCurlyHair = curly;
  constants.g_maxLengthToRoot = tessInput.g_maxHairLength;
}

void Sdk11Geometry::frame(const sdk11::Simulation& sim, const Vec3d& eye) {
  const sdk11::SimulateBuffers& b = sim.buffers();
  if (backend && backend->tessellate) {
    backend->tessellate(tessInput, b, &tess);
  } else {
    sdk11::tessellateGSBSplineSB(tessInput, b.particlePositions, &tess);
    sdk11::tessellateVSBSplineSBCFs(tessInput, b.g_coordinateFrames, &tess);
    sdk11::tessellateVSBSplineLengths(tessInput, &tess);
  }
  // OnFrameMove's LOD: g_Center = the origin under g_TotalTransform, the previous frame's
  // (OnFrameMove runs before the frame composes its increment).
  const auto& T = sim.previousTotalTransform().m;
  const Vec3f d = Vec3f(eye) - Vec3f(T[3][0], T[3][1], T[3][2]);
  const float dist = sdk11::d3dxLength(d);
  constants.g_fNumHairsLOD = float(std::pow(std::min(1.0, double(20.0f / dist)), 1.2));
  constants.g_fWidthHairsLOD = 1.0f / std::clamp(constants.g_fNumHairsLOD, 0.1f, 1.0f);
  constants.WorldToGrid = sim.lastPerFrame().WorldToGrid;
  obstacles = backend && backend->voxelizeObstacles
                  ? backend->voxelizeObstacles(sim.lastOnceOnly(), sim.implicits(), sim.gridToWorld(), constants.g_densityThreshold)
                  : sdk11::voxelizeObstacles(sim.lastOnceOnly(), sim.implicits(), sim.gridToWorld(), constants.g_densityThreshold);
  const sdk11::StrandVariables& sv = sim.strandVariables();
  const Image8 *clump = &maps->thicknessClump, *bary = &maps->thicknessBarycentric;
  if (backend && backend->renderCollisions) collisions = backend->renderCollisions(constants, tessInput, tess, sv, interpInput, obstacles, clump, bary);
  else collisions = sdk11::renderCollisions(constants, tessInput, tess, sv, interpInput, obstacles);
  if (backend && backend->renderInterpolatedHair) backend->renderInterpolatedHair(constants, tessInput, tess, sv, interpInput, collisions, clump, bary, &hair);
  else sdk11::renderInterpolatedHair(constants, tessInput, tess, sv, interpInput, collisions, clump, bary, &hair);
}

sdk11::Sdk11Scene Sdk11Geometry::frameScene(const sdk11::Simulation& sim, const HairAsset& asset, const TriMesh* face) const {
  sdk11::Sdk11Scene scn;
  scn.hair = &hair;
  scn.vars = &sim.strandVariables();
  scn.face = face;
  scn.scalp = maps->scalp ? &*maps->scalp : nullptr;
  scn.lightBoxTransform = sim.previousTotalTransform();
  scn.totalTransform = sim.totalTransform();
  scn.hairToWorld = sdk11::initialTotalTransform(asset);
  scn.maxHairLength = tessInput.g_maxHairLength;
  scn.scalpMaxRadius = sdk11::scalpMaxRadius(asset);
  scn.textures.hairTexture = maps->hairTexture ? &*maps->hairTexture : nullptr;
  scn.textures.specularNoise = maps->specularNoise ? &*maps->specularNoise : nullptr;
  scn.textures.hairSpecMaps = &maps->hairSpecMaps;
  if (backend) {
    scn.shadowMapPass = backend->shadowMapPass;
    scn.mainPass = backend->mainPass;
  }
  return scn;
}

}  // namespace hairref
