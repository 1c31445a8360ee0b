// The only simulation translation unit that includes OpenVDB (compile time).
#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>

#include <sstream>

#include "core/error.h"
#include "sim/mesh_sdf.h"

namespace hairref {

std::string MeshSdfParams::str() const {
  std::ostringstream os;
  os << "voxel=" << (voxel > 0 ? std::to_string(voxel) : std::string("extent/64")) << " band=" << bandVoxels;
  return os.str();
}

SdfField buildMeshSdf(const TriMesh& mesh, const MeshSdfParams& p) {
  if (mesh.triangles.empty()) throw Error("mesh SDF: mesh '" + mesh.name + "' has no triangles");
  openvdb::initialize();
  Vec3d lo(1e30, 1e30, 1e30), hi(-1e30, -1e30, -1e30);
  std::vector<openvdb::Vec3s> pts;
  pts.reserve(mesh.positions.size());
  for (auto& v : mesh.positions) {
    pts.emplace_back(v.x, v.y, v.z);
    for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], double(v[a])); hi[a] = std::max(hi[a], double(v[a])); }
  }
  std::vector<openvdb::Vec3I> tris;
  tris.reserve(mesh.triangles.size());
  for (auto& t : mesh.triangles) tris.emplace_back(t[0], t[1], t[2]);
  Vec3d ext = hi - lo;
  double voxel = p.voxel > 0 ? p.voxel : std::max({ext.x, ext.y, ext.z}) / 64.0;
  auto xform = openvdb::math::Transform::createLinearTransform(voxel);
  // Outside: a band of bandVoxels (hair beyond it is not near the mesh). Inside: the whole
  // interior (a band as wide as the mesh), so a vertex at any depth has a distance and a
  // gradient to push it out along; a narrow interior band left deep vertices at the constant
  // background, with no gradient, never pushed out.
  const float interior = float(std::max({ext.x, ext.y, ext.z}) / voxel) + 2.0f;
  openvdb::FloatGrid::Ptr grid = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(
      *xform, pts, tris, std::vector<openvdb::Vec4I>(), float(p.bandVoxels), interior);
  SdfField f;
  f.name = mesh.name;
  f.voxel = voxel;
  const int pad = int(std::ceil(p.bandVoxels)) + 1;
  openvdb::Coord cmin = xform->worldToIndexCellCentered(openvdb::Vec3d(lo.x, lo.y, lo.z)) - openvdb::Coord(pad);
  openvdb::Coord cmax = xform->worldToIndexCellCentered(openvdb::Vec3d(hi.x, hi.y, hi.z)) + openvdb::Coord(pad);
  f.nx = cmax.x() - cmin.x() + 1;
  f.ny = cmax.y() - cmin.y() + 1;
  f.nz = cmax.z() - cmin.z() + 1;
  openvdb::Vec3d o = xform->indexToWorld(cmin);
  f.origin = Vec3d(o.x(), o.y(), o.z());
  f.phi.resize(size_t(f.nx) * f.ny * f.nz);
  auto acc = grid->getConstAccessor();
  for (int k = 0; k < f.nz; ++k)
    for (int j = 0; j < f.ny; ++j)
      for (int i = 0; i < f.nx; ++i)
        f.phi[(size_t(k) * f.ny + j) * f.nx + i] = acc.getValue(cmin + openvdb::Coord(i, j, k));
  f.indexInterior();
  return f;
}

}  // namespace hairref
