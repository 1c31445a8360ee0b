#pragma once
// A triangle mesh as a collision obstacle: its signed distance field, built with
// OpenVDB's meshToSignedDistanceField (a narrow band outside, the whole interior inside;
// sign by flood fill, so the mesh should be closed) and copied into a dense grid the
// simulation samples (sim.h: SdfField).
// OpenVDB is included by mesh_sdf_vdb.cpp only (compile time).
#include "model/asset.h"
#include "sim/sim.h"

namespace hairref {

struct MeshSdfParams {
  double voxel = 0.0;     // 0: largest mesh extent / 64
  double bandVoxels = 3;  // band outside the surface (voxels); inside, the whole interior
  std::string str() const;
};

SdfField buildMeshSdf(const TriMesh& mesh, const MeshSdfParams& p);

}  // namespace hairref
