#pragma once
// Loaders (and one writer) for the other asset formats: DXUT .sdkmesh, Cem Yuksel's
// .hair (cyHair), AMD TressFX .tfx 3.x / 4.x, Wavefront OBJ.
#include <string>

#include "model/asset.h"

namespace hairref {

// .sdkmesh: every mesh's first vertex stream (float3 position; float3 normal when
// present) and its index buffer (16 or 32 bit, triangle lists).
std::vector<TriMesh> loadSdkMesh(const std::string& path);

// cyHair .hair: 128-byte header 'HAIR', hair count, point count, array flags, defaults,
// info; then segments (u16 per hair), points (float3), thickness, transparency, colours.
struct CyHairExtras {
  std::vector<float> thickness;     // per point, empty if absent
  std::vector<float> transparency;  // per point, empty if absent
  std::vector<Vec3f> colors;        // per point, empty if absent
  float defaultThickness = 1.0f, defaultTransparency = 0.0f;
  Vec3f defaultColor{1, 1, 1};
  std::string info;
};
void loadCyHair(const std::string& path, HairAsset* asset, CyHairExtras* extras = nullptr);
// Writes positions (and thickness when given, per point) of the asset.
void writeCyHair(const std::string& path, const HairAsset& asset, const std::vector<float>* thickness = nullptr,
                 const std::string& info = "written by hairref");

// TressFX .tfx 3.x (float3 vertices, 296-byte header) and 4.x (float4, 160-byte header),
// detected from the version field. Every strand is kept (AMD's 3.x loader truncates to
// a multiple of 64, 4.x pads): the asset's notes say what the AMD loader would have done.
void loadTfx(const std::string& path, HairAsset* asset);

// OBJ triangle mesh (v, vn, f; polygons fanned into triangles; negative indices).
TriMesh loadObj(const std::string& path);
// Writes the meshes as one OBJ ('o NAME', 'v x y z' with 9 significant digits, so that
// loadObj reads the same floats back, 'f a b c'), for other tools (Embree's viewer and
// buildbench, Blender).
void writeObj(const std::string& path, const std::vector<TriMesh>& meshes);

}  // namespace hairref
