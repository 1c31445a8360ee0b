#pragma once
// Guide-hair simulation sub-stages (PIPELINE.md section 2), skeleton forms:
//   applyHeadTransform  pinned vertices follow the head (w < 0)
//   applyVerlet         x' = x + (1 - c)(x - x_prev) + F dt^2           (Verlet, damping c)
//   solveDistanceEvenOdd  the GPU's batches: (0,1)(2,3)... then (1,2)(3,4)...
//   collideObstacles    unit-sphere implicits under transforms (ellipsoids): push to surface
// Each works in place on the simulation state (the GPU ping-pongs two buffers; the
// pipeline copies a buffer out after any sub-stage a scene asks to dump).
//
// Space: hair space (SDK 11 left-handed). Units: the asset's. Precision: Real = float
// mirrors the GPU (rule N1), Real = double is the truth mode.
// Determinism: bitwise. Every sub-stage is parallel over strands only, strands are
// independent, and every per-vertex operation runs in a fixed order (rule N4).
#include <cstdint>
#include <string>
#include <vector>

#include "core/mat4.h"
#include "core/vec.h"
#include "io/asset.h"

namespace hairref {

template <class Real>
struct SimState {
  std::vector<Vec4<Real>> pos;   // g_HairVertexPositions: xyz, w = pin flag
  std::vector<Vec4<Real>> prev;  // g_HairVertexPositionsPrev
};

struct IntegrateParams {
  double dt = 0.1;                 // fixed step (not wall clock), SDK 11
  Vec3d gravity{0.0, -9.8, 0.0};   // acceleration, hair space; zero when the effect is off
  double damping = 0.02;           // c in (1 - c)
  std::string str() const;
};

struct DistanceParams {
  int iterations = 20;
  std::string str() const;
};

struct SimDiagnostics {
  double maxRelLengthError = 0;   // max |len - rest| / rest over all segments
  double rmsRelLengthError = 0;
  double maxPenetration = 0;      // deepest remaining penetration (object-space radius deficit x scale)
  uint64_t penetratingVertices = 0;
  uint64_t collisionsResolved = 0;
  uint64_t degenerate = 0;        // zero-length segments, points at an obstacle's centre (rule N6)
  uint64_t nonFinite = 0;         // NaN/Inf vertices after the step
};

// Rest lengths |p[i+1] - p[i]| of the rest pose, per vertex i (the segment to i+1); the
// last vertex of each strand gets 0. Computed in double then rounded to Real.
template <class Real>
std::vector<Real> restLengths(const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets);

template <class Real>
SimState<Real> initialState(const std::vector<Vec4f>& restPos);

// Pinned vertices := rest position under the head transform; prev := pos for them.
template <class Real>
void applyHeadTransform(const Mat4& head, const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets,
                        SimState<Real>& s);

// extraAccel: optional per-vertex acceleration (wind) added to gravity.
template <class Real>
void applyVerlet(const IntegrateParams& p, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                 const std::vector<Vec3<Real>>* extraAccel = nullptr);

// One batch of distance constraints: pairs (i, i+1) with i - first = parity (mod 2).
// delta = (Q - P)(1 - rest / max(|Q - P|, 1e-7)); free/free move 0.5 delta each,
// free/pinned moves the free one by all of delta (SDK 11).
template <class Real>
void solveDistanceBatch(int parity, const std::vector<Real>& rest, const std::vector<uint32_t>& offsets,
                        SimState<Real>& s, uint64_t* degenerate = nullptr);

// The per-step constraint loop: iterations x {even, odd, collide}.
template <class Real>
void solveConstraints(const DistanceParams& p, const std::vector<Real>& rest, const std::vector<Obstacle>* obstacles,
                      const std::vector<uint32_t>& offsets, SimState<Real>& s, SimDiagnostics* d);

// Push every free vertex inside an implicit out to its surface: for a sphere, in object space
// a point at radius r < 1 moves by (1 - r) along the radius, mapped back by the linear
// part of the transform. A point exactly at the centre is pushed along +y and counted.
// Cylinders push along the shorter of the axial and radial exits. Arithmetic in Real (N1).
template <class Real>
void collideObstacles(const std::vector<Obstacle>& obstacles, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                      uint64_t* resolved, uint64_t* degenerate);

template <class Real>
void measure(const std::vector<Real>& rest, const std::vector<Obstacle>* obstacles, const std::vector<uint32_t>& offsets,
             const SimState<Real>& s, SimDiagnostics* d);

}  // namespace hairref
