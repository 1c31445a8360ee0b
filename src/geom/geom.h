#pragma once
// Geometry stages (PIPELINE.md section 3), skeleton forms:
//   tessellate   guides -> smooth curves: uniform Catmull-Rom with phantom end points
//                P(-1) = 2P0 - P1, P(n) = 2P(n-1) - P(n-2); `segments` sub-segments per
//                guide segment; analytic tangent; rotation-minimizing frames by double
//                reflection (Wang et al. 2008, "Computation of rotation minimizing
//                frames"); length to root as the running chord length.
//   interpolateClump  clump-based strands: P = G + r(L) (cx Y + cy Z), r = w (0.7 (1-L)
//                + 0.05 L), (cx, cy) Gaussian with sigma 0.25 rejected outside the unit
//                disc (SDK 11), drawn from the counter-based RNG keyed by strand id.
// Accuracy: Catmull-Rom interpolates the control points exactly; its error against the
// underlying smooth curve is O(h^4) in position at the knots' spacing h (uniform).
// Determinism: bitwise; parallel over guides (tessellation) or strands (interpolation).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"

namespace hairref {

struct TessellateParams {
  std::string method = "catmull_rom";  // the only basis of the skeleton
  int segments = 2;                    // sub-segments per guide segment
  std::string str() const;
};

template <class Real>
struct TessellatedGuides {
  std::vector<uint32_t> offsets;     // per guide, into the arrays below
  std::vector<Vec4<Real>> pos;       // g_TessellatedMasterStrand: xyz, w = L (normalized length, 0 root .. 1 tip)
  std::vector<Vec4<Real>> tangent;   // g_TessellatedTangents: unit tangent, w = 0
  std::vector<Vec4<Real>> frameY;    // g_TessellatedCoordFrames (y axis), w = 0
  std::vector<Vec4<Real>> frameZ;    // (z axis), w = 0
  std::vector<Real> lengthToRoot;    // g_TessellatedLengthsToRoots
};

struct TessellateDiagnostics {
  uint64_t degenerateTangents = 0;  // zero-length derivative (coincident control points)
};

// Catmull-Rom point and derivative on the segment (p1, p2) at t in [0, 1].
template <class Real>
void catmullRom(const Vec3<Real>& p0, const Vec3<Real>& p1, const Vec3<Real>& p2, const Vec3<Real>& p3, Real t,
                Vec3<Real>* pos, Vec3<Real>* deriv);

// Writes into *out, reusing its storage across frames (first-touch page faults dominate
// fresh allocations on small machines; the GPU's buffers are preallocated too).
template <class Real>
void tessellate(const TessellateParams& p, const std::vector<Vec4<Real>>& guidePos,
                const std::vector<uint32_t>& guideOffsets, TessellatedGuides<Real>* out, TessellateDiagnostics* d);
template <class Real>
TessellatedGuides<Real> tessellate(const TessellateParams& p, const std::vector<Vec4<Real>>& guidePos,
                                   const std::vector<uint32_t>& guideOffsets, TessellateDiagnostics* d) {
  TessellatedGuides<Real> t;
  tessellate(p, guidePos, guideOffsets, &t, d);
  return t;
}

struct InterpolateParams {
  std::string method = "clump";
  int strandsPerGuide = 16;
  double clumpWidth = 0.5;    // the SDK's clumpWidth (world units)
  double width = 0.02;        // strand width at the root, world units
  double tipWidth = 0.3;      // width at the tip as a fraction of the root width (taper)
  double widthJitter = 0.25;  // per-strand random width scale in [1 - j, 1 + j]
  uint64_t seed = 1;
  std::string str() const;
};

template <class Real>
struct InterpolatedStrands {
  std::vector<uint32_t> offsets;     // per strand
  std::vector<Vec4<Real>> pos;       // g_InterpolatedPositionAndWidth: xyz, w = width
  std::vector<Vec4<Real>> tangent;   // g_InterpolatedTangent: xyz, w = 0
  std::vector<Vec4<Real>> attr;      // g_InterpolatedIdAlphaTex: (strand id, alpha, L, guide)
};

// Clump offsets of one strand (a pure function of seed and strand id).
Vec2f clumpOffset(uint64_t seed, uint32_t strand);

template <class Real>
void interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g, InterpolatedStrands<Real>* out);
template <class Real>
InterpolatedStrands<Real> interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g) {
  InterpolatedStrands<Real> s;
  interpolateClump(p, g, &s);
  return s;
}

// Delaunay triangulation (Bowyer-Watson, double precision) of 2D points, used to build
// the multi-strand triangles over the roots' scalp uv when the asset has none.
// Duplicate points are skipped and counted.
struct TriangulationResult {
  std::vector<std::array<uint32_t, 3>> triangles;
  uint32_t duplicatesSkipped = 0;
};
TriangulationResult delaunay2d(const std::vector<Vec2f>& pts);

}  // namespace hairref
