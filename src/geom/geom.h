#pragma once
// Geometry stages (PIPELINE.md section 3):
//   tessellate   guides -> smooth curves, `segments` sub-segments per guide segment:
//                - Catmull-Rom (default) with uniform, centripetal or chordal knots
//                  (alpha = 0, 0.5, 1; Barry-Goldman pyramid), phantom end points
//                  P(-1) = 2P0 - P1, P(n) = 2P(n-1) - P(n-2); passes through every vertex;
//                - the SDK 11 uniform cubic B-spline with the end control points duplicated
//                  once (approximating: starts at (5 P0 + P1) / 6); the SDK uses 2 segments;
//                - linear (the polyline itself).
//                Analytic tangent from the basis derivative; rotation-minimizing frames by
//                double reflection (Wang et al. 2008, "Computation of rotation minimizing
//                frames"); length to root as the running chord length.
//   evaluateCurve  the exact curve at any parameter (double), for error measurement.
// Interpolation into final strands: geom/interpolate.h.
// Accuracy: Catmull-Rom interpolates the control points exactly; between them its error
// against the underlying smooth curve is O(h^3) in position at the knots' spacing h
// (uniform), O(h^4) only at segment midpoints (superconvergence).
// Determinism: bitwise; parallel over guides (tessellation) or strands (interpolation).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec.h"

namespace hairref {

enum class CurveBasis { kCatmullRom, kBSpline, kLinear };
struct TessellateParams {
  CurveBasis basis = CurveBasis::kCatmullRom;
  double alpha = 0.0;   // Catmull-Rom knot exponent: 0 uniform, 0.5 centripetal, 1 chordal
  int segments = 2;     // sub-segments per guide segment
  std::string str() const;
};

// The exact curve of one guide (control points p[0..n-1]) at parameter u in [0, n-1]
// (segment floor(u), local t = u - floor(u)): position and derivative d/du.
void evaluateCurve(const TessellateParams& p, const std::vector<Vec3d>& ctrl, double u, Vec3d* pos, Vec3d* deriv);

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

// Delaunay triangulation (Bowyer-Watson, double precision) of 2D points, used to build
// the multi-strand triangles over the roots' scalp uv when the asset has none.
// Duplicate points are skipped and counted.
struct TriangulationResult {
  std::vector<std::array<uint32_t, 3>> triangles;
  uint32_t duplicatesSkipped = 0;
};
TriangulationResult delaunay2d(const std::vector<Vec2f>& pts);

}  // namespace hairref
