#pragma once
// The model layer: the types stages share (the hair asset, obstacles, meshes, head
// motion, 8-bit maps), in hair space (the SDK 11's left-handed space after its loader
// conventions), independent of any file format. io/ fills them; stages only read them.
#include <array>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "core/mat4.h"
#include "core/vec.h"

namespace hairref {

// Pin flags carried in position.w, as in the SDK 11 build.
inline constexpr float kPinned = -1.0f;    // first two vertices of a strand: not simulated
inline constexpr float kInterior = 0.0f;
inline constexpr float kTip = 1.0f;
inline bool isFree(float w) { return w >= 0.0f; }

// An implicit obstacle: the unit sphere, the unit cylinder (axis y in [-0.5, 0.5],
// radius 1) or a capsule (radius 1 around the y segment [-h, h]) under an object-to-hair
// transform. Spheres under non-uniform scale are ellipsoids.
struct Obstacle {
  enum class Kind { kSphere, kCylinder, kCapsule };
  Kind kind = Kind::kSphere;
  std::string name;                 // 'head', 'chin', ... from the file's comment
  std::set<std::string> labels;     // every quoted label on the comment lines
  Mat4 toHair;                      // object -> hair space (row vectors, p' = p M)
  Mat4 toObject;                    // its inverse
  double capsuleHalfLength = 0.5;   // capsule: unit radius around the y axis segment [-h, h]
  // The SDK 11 collision file's own record: scale, rotation (radians) and translation as
  // float, the way Hair.cpp reads them; the sdk11 host builds its float matrices from it.
  bool hasSdkRecord = false;
  Vec3f sdkScale{1, 1, 1}, sdkRotation{0, 0, 0}, sdkTranslation{0, 0, 0};
  bool isHead() const { return labels.count("head") > 0; }
  bool noMove() const {
    return labels.count("no-move") > 0 || labels.count("noMove") > 0 || labels.count("NoMoveConstraint") > 0;
  }
  // A sphere in hair space that contains the implicit (conservative: Frobenius norm of
  // the linear part times the object-space extent, plus a relative margin). Used to
  // reject far points before the exact test; never changes a result.
  Vec3d boundCentre() const { return toHair.transformPoint(Vec3d(0, 0, 0)); }
  double boundRadius() const;
  // Whether a hair-space point lies strictly inside the implicit.
  bool contains(const Vec3d& p) const;
  bool interpolationObstacle() const { return labels.count("barycentricObstacle") > 0; }
};

struct TriMesh {
  std::string name;
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;  // may be empty
  std::vector<Vec2f> uvs;      // may be empty (TEXCOORD0 of an .sdkmesh)
  std::vector<std::array<uint32_t, 3>> triangles;
};

struct HairAsset {
  std::string name;
  std::string source;                  // files it came from
  std::vector<Vec4f> positions;        // all guide vertices, guide after guide; w = pin flag
  std::vector<uint32_t> strandOffsets; // strand s is [offsets[s], offsets[s+1])
  // The positions in double as the file gave them (z flip applied), before the rounding to
  // float; only the SDK 11 loader fills it (its initial frames are computed from them).
  std::vector<Vec3d> sourcePositions;
  std::vector<Vec2f> rootUv;           // per strand scalp uv (empty when the format has none)
  std::vector<Obstacle> obstacles;
  std::vector<TriMesh> meshes;         // render (and shadow) geometry
  // Multi-strand (barycentric) triangles over guides, from a file or built by hairref.
  std::vector<std::array<uint32_t, 3>> guideTriangles;
  std::string triangulationSource;
  Mat4 scalpToMesh;                    // SDK 11 'scalpToMesh'
  Mat4 initialTotalTransform;          // SDK 11 'InitialTotalTransform'
  std::vector<std::string> notes;      // what the loaders did: flips, pins, padding, gaps

  uint32_t strandCount() const { return strandOffsets.empty() ? 0 : uint32_t(strandOffsets.size() - 1); }
  uint32_t vertexCount() const { return uint32_t(positions.size()); }
  uint32_t strandSize(uint32_t s) const { return strandOffsets[s + 1] - strandOffsets[s]; }
  // Append one strand; sets pin flags by the SDK rule unless keepW.
  void addStrand(const std::vector<Vec4f>& verts);
  void validate(const std::string& where) const;  // throws on NaN, empty strands, bad offsets
};

// The SDK 11 pin rule: the first two vertices pinned, interior 0, tip +1.
void setSdkPinFlags(std::vector<Vec4f>& strand, int pinnedAtRoot = 2, int pinnedAtTip = 0);

// Head motion: one hair-space transform per frame (row vectors).
struct HeadAnimation {
  std::string source;
  std::vector<Mat4> frames;
  // The per-frame increments as recorded, float as the SDK reads them (only for files of
  // increments): the sdk11 host composes these itself, in float, one frame at a time.
  std::vector<std::array<float, 16>> increments;
  // Frame f uses frames[f % size] (a recorded take loops; the manifest says so).
  const Mat4& at(uint64_t frame) const { return frames[frame % frames.size()]; }
};

// An 8-bit texture (DDS RGBA8 or raw), channels in RGBA order after loading.
struct Image8 {
  std::string source;
  int width = 0, height = 0, channels = 0;
  std::vector<uint8_t> texels;
  // Bilinear sample of one channel at uv in [0,1]^2 (clamped), value in [0,1].
  float sample(float u, float v, int channel) const;
};

}  // namespace hairref
