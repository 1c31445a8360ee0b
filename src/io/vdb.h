#pragma once
// OpenVDB .vdb export of dense cell-centred grids (density, velocity, SDF), so the
// grids open in Houdini, Blender or any OpenVDB tool. Zero cells stay inactive.
#include <string>
#include <vector>

#include "core/vec.h"

namespace hairref {

struct DenseGridView {
  std::string name;
  int nx = 0, ny = 0, nz = 0;
  Vec3d origin{0, 0, 0};  // corner of cell (0,0,0)
  double voxel = 1.0;
  const float* scalar = nullptr;  // nx*ny*nz, x fastest
  const Vec3f* vector = nullptr;
};

void writeVdb(const std::string& path, const std::vector<DenseGridView>& grids);

}  // namespace hairref
