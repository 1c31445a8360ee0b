#pragma once
// Interpolation: from tessellated guides to final strands (PIPELINE.md section 3).
//   clump        P = G + r(L) (cx Y + cy Z) in the guide's frame; r = w (a (1 - L) + b L)
//                (SDK 11: a = 0.7, b = 0.05), (cx, cy) Gaussian sigma 0.25 inside the unit disc
//   multi        P = sum ci Gi over the three guides of a scalp triangle, (u, v) uniform,
//                reflected when u + v > 1 (SDK 11); guides are sampled at equal fractions
//                of their vertex index v / (M - 1) (guides differ in vertex count; the
//                SDK instead takes the same index on all three, geom/sdk11_interpolate.h)
//   both         the union of the two sets (the talk's combination)
// On top: curls (helix or a 13-point designed table, added to the offsets), random
// deviations (7-point uniform B-spline per strand: 5% sigma 1.2, 15% sigma 0.8, 20% sigma
// 0.12 rising to the tip, 60% none), width taper and random width, scalp density and
// thickness maps, LOD (count factor min(1, d0 / dist)^1.2, width / max(0.1, factor),
// segments x factor), and collision avoidance for multi strands (first vertex inside an
// interpolation obstacle; below it blend toward the clump position of the dominant guide:
// w = clamp((v - c + B) / B), smoothed as sin((w - 1/2) pi) / 2 + 1/2; SDK 11: B = 60).
// Random attributes come from tables of `tableSize` (SDK 11: 1,024) entries built from
// the counter-based RNG (rule N5); strand s uses entry s mod tableSize, as the GPU does.
// Determinism: bitwise; parallel over strands.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/mat4.h"
#include "core/vec.h"
#include "geom/geom.h"
#include "model/asset.h"

namespace hairref {

enum class InterpMethod { kClump, kMulti, kBoth };

struct InterpolateParams {
  InterpMethod method = InterpMethod::kClump;
  int strandsPerGuide = 16;        // clump strands per guide (before maps and LOD)
  int strandsPerTriangle = 16;     // multi strands per scalp triangle
  double clumpWidth = 0.5;         // clump radius scale (hair units; the SDK's g_clumpWidth is 1.0)
  double clumpRoot = 0.7, clumpTip = 0.05;  // r(L) profile
  double width = 0.02;             // strand width at the root (hair units)
  double tipWidth = 0.3;           // width at the tip as a fraction of the root width
  double widthJitter = 0.25;       // per-strand width scale in [1 - j, 1 + j]
  // curls
  bool curls = false;
  bool curlTable = false;          // false: procedural helix; true: `curlPoints` B-spline
  double curlRadius = 0.1, curlTurns = 6.0;
  std::vector<Vec2f> curlPoints;   // 13 control points (x, y) in the strand frame
  // random deviations
  bool deviations = false;
  double deviationScale = 0.1;     // hair units per unit sigma
  // maps (channels of Image8, sampled at the root uv); null = uniform
  const Image8* densityMap = nullptr;
  const Image8* thicknessMap = nullptr;
  int densityChannel = 0, thicknessChannel = 1;
  // Designer LOD maps: at LOD factor f the density and thickness are lerp(lod map, map, f)
  const Image8* lodDensityMap = nullptr;
  const Image8* lodThicknessMap = nullptr;
  // LOD
  bool lod = false;
  double lodDistance = 20.0;       // SDK 11: factor = min(1, 20 / dist)^1.2
  Vec3d eye{0, 0, 0};              // camera, hair space (set by the pipeline)
  // collision avoidance (multi strands)
  bool collisionFix = false;
  int blendVertices = 60;          // B; 60 in SDK 11, 3 for the talk's short region
  // An SDF obstacle (mesh) also marks collisions when given: phi(head^-1 p) < 0.
  const struct SdfField* sdf = nullptr;
  Mat4 hairToSdf;
  uint64_t seed = 1;
  int tableSize = 1024;
  int strandIndexOffset = 0;       // != 0 only in the discrimination suite (an injected bug)
  std::string str() const;
};

// The 1,024-entry attribute tables of the GPU build.
struct AttributeTables {
  std::vector<Vec2f> clumpOffset;      // g_ClumpOffsets: (cx, cy), |c| < 1 (sigma 0.25)
  std::vector<Vec2f> barycentric;      // g_BarycentricCoords: (u, v), u + v <= 1
  std::vector<float> widthScale;       // g_StrandWidths: in [1 - j, 1 + j]
  std::vector<float> curlPhase;        // radians
  std::vector<float> deviationSigma;   // 0 for strands without deviation
  std::vector<uint8_t> deviationRises; // 1: sigma rises root to tip (the 0.12 class)
  std::vector<Vec2f> deviationPoints;  // 7 per entry, unit Gaussian (scaled by sigma)
  std::vector<float> keep;             // uniform in [0, 1): map density / LOD rejection
};
AttributeTables buildAttributeTables(const InterpolateParams& p);

template <class Real>
struct InterpolatedStrands {
  std::vector<uint32_t> offsets;     // per strand
  std::vector<Vec4<Real>> pos;       // g_InterpolatedPositionAndWidth: xyz, w = width
  std::vector<Vec4<Real>> tangent;   // g_InterpolatedTangent: xyz, w = 0
  std::vector<Vec4<Real>> attr;      // g_InterpolatedIdAlphaTex: (strand id, alpha, L, guide)
  std::vector<Vec4<float>> info;     // g_InterpolatedStrandInfo: (kind 0 clump / 1 multi, guide0, guide1, guide2)
  std::vector<Vec4<float>> weights;  // g_InterpolatedStrandWeights: (w0, w1, w2, width scale)
  std::vector<uint32_t> firstCollision;  // g_FirstCollidingVertex per strand (0xFFFFFFFF: none)
};

struct InterpolateDiagnostics {
  uint64_t clumpStrands = 0, multiStrands = 0, dropped = 0;
  uint64_t multiVertices = 0;
  uint64_t penetratingBefore = 0, penetratingAfter = 0;  // multi-strand vertices inside obstacles
  double lodFactor = 1.0;
  int segmentsUsed = 0;
};

// Clump offsets of one table entry (a pure function of seed and entry).
Vec2f clumpOffset(uint64_t seed, uint32_t entry);

template <class Real>
void interpolate(const InterpolateParams& p, const AttributeTables& tables, const TessellatedGuides<Real>& g,
                 const std::vector<Vec2f>& rootUv, const std::vector<std::array<uint32_t, 3>>& triangles,
                 const std::vector<Obstacle>& obstacles, InterpolatedStrands<Real>* out, InterpolateDiagnostics* d);

// Clump-only convenience (tables built from p).
template <class Real>
void interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g, InterpolatedStrands<Real>* out);
template <class Real>
InterpolatedStrands<Real> interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g) {
  InterpolatedStrands<Real> s;
  interpolateClump(p, g, &s);
  return s;
}

// The LOD factor for a camera distance (1 = full detail).
double lodFactor(double lodDistance, double distance);

}  // namespace hairref
