#pragma once
// Loaders for the NVIDIA Direct3D SDK 11 "Hair" sample's asset formats
// (../shared/data/nvidia-longhair/SOURCE.md), following the SDK loader's conventions:
// hair vertices are read with z negated (Maya right-handed -> D3D left-handed), and
// implicits are built as basePoseToMeshBind * Scale * RotX * RotY * RotZ * Translation
// (row vectors) times inverse('InitialTotalTransform').
#include <string>

#include "model/asset.h"

namespace hairref {

inline constexpr int kMaxVerticesPerStrand = 4096;
inline constexpr uint64_t kMaxStrands = 1u << 22;
inline constexpr int kMaxImageSide = 16384;

struct Sdk11HairOptions {
  bool flipZ = true;         // the SDK's Maya -> D3D flip
  bool shortHair = false;    // SDK "short hair": keep the first shortVertices of each strand
  int shortVertices = 13;
};

// hair_vertices.txt: per guide a line "N //", a line "t u v", then N lines "x y z".
void loadSdk11Hair(const std::string& path, const Sdk11HairOptions& opt, HairAsset* asset);

// collision_objects.txt: appends obstacles, sets scalpToMesh and initialTotalTransform.
void loadSdk11Collisions(const std::string& path, HairAsset* asset);

// RecordedTransforms*.txt: one row-major 4x4 per non-empty line. With accumulate (the
// default for the SDK files: their rows are near-identity per-frame increments; as
// absolute poses the head would move < 0.1 units and < 3 degrees, accumulated they give a
// +-40 degree head turn), frame f is the product M_0 M_1 ... M_f (row vectors: each
// increment applied after the previous pose).
HeadAnimation loadRecordedTransforms(const std::string& path, bool accumulate = false);

// Uncompressed 32-bit DDS (128-byte header then texels), returned as RGBA.
Image8 loadDds(const std::string& path);
// Every stored level of a DDS (its mip chain: DDSD_MIPMAPCOUNT levels, each half the size).
std::vector<Image8> loadDdsLevels(const std::string& path);
// Raw 8-bit single-channel map; width*height must equal the file size.
Image8 loadRaw8(const std::string& path, int width, int height);

// A multi-strand triangulation file: one triangle per line, three 0-based guide
// indices; '#' starts a comment.
std::vector<std::array<uint32_t, 3>> loadTriangulation(const std::string& path, uint32_t guideCount);

}  // namespace hairref
