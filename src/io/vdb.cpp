// The only I/O translation unit that includes OpenVDB.
#include "io/vdb.h"

#include <openvdb/openvdb.h>

#include "core/error.h"

namespace hairref {

void writeVdb(const std::string& path, const std::vector<DenseGridView>& grids) {
  openvdb::initialize();
  openvdb::GridPtrVec out;
  for (auto& g : grids) {
    auto xform = openvdb::math::Transform::createLinearTransform(g.voxel);
    xform->postTranslate(openvdb::Vec3d(g.origin.x + 0.5 * g.voxel, g.origin.y + 0.5 * g.voxel, g.origin.z + 0.5 * g.voxel));
    auto idx = [&](int i, int j, int k) { return (size_t(k) * g.ny + size_t(j)) * g.nx + size_t(i); };
    if (g.scalar) {
      auto grid = openvdb::FloatGrid::create(0.0f);
      auto acc = grid->getAccessor();
      for (int k = 0; k < g.nz; ++k)
        for (int j = 0; j < g.ny; ++j)
          for (int i = 0; i < g.nx; ++i)
            if (float v = g.scalar[idx(i, j, k)]; v != 0.0f) acc.setValue(openvdb::Coord(i, j, k), v);
      grid->setTransform(xform);
      grid->setName(g.name);
      grid->setGridClass(openvdb::GRID_FOG_VOLUME);
      out.push_back(grid);
    } else if (g.vector) {
      auto grid = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 0));
      auto acc = grid->getAccessor();
      for (int k = 0; k < g.nz; ++k)
        for (int j = 0; j < g.ny; ++j)
          for (int i = 0; i < g.nx; ++i) {
            const Vec3f& v = g.vector[idx(i, j, k)];
            if (v.x != 0 || v.y != 0 || v.z != 0) acc.setValue(openvdb::Coord(i, j, k), openvdb::Vec3s(v.x, v.y, v.z));
          }
      grid->setTransform(xform);
      grid->setName(g.name);
      grid->setVectorType(openvdb::VEC_CONTRAVARIANT_RELATIVE);
      out.push_back(grid);
    }
  }
  try {
    openvdb::io::File f(path);
    f.write(out);
    f.close();
  } catch (const std::exception& e) {
    fail(path, "", std::string("cannot write .vdb: ") + e.what());
  }
}

}  // namespace hairref
