#pragma once
// Guide-hair simulation sub-stages (PIPELINE.md section 2).
//   applyHeadTransform   pinned vertices follow the head (w < 0)
//   applyVerlet          x' = x + (1 - c)(x - x_prev) + F dt^2, with the SDK 11 per-vertex
//                        stiffness rules as knobs (damping, gravity and wind scaling,
//                        speed-dependent stiffness and force, rest-pose pull)
//   distance constraints four orders: the GPU's even/odd batches (0,1)(2,3)... then
//                        (1,2)(3,4)..., sequential Gauss-Seidel root to tip, Jacobi, and
//                        XPBD (Macklin et al. 2016, compliance alpha, iteration-count
//                        independent stiffness)
//   shape                2D angular constraints against rest directions in a frame carried
//                        root to tip (twist ignored), or the SDK 11 i -> i+2 springs in two
//                        batches of four-vertex groups
//   collideObstacles     implicits (unit sphere / cylinder / capsule under a transform) and
//                        an optional signed distance field; 'no-move' spheres pull toward rest
// Each works in place on the simulation state (the GPU ping-pongs two buffers; the
// pipeline copies a buffer out after any sub-stage a scene asks to dump).
//
// Space: hair space (SDK 11 left-handed). Units: the asset's. Precision: Real = float
// mirrors the GPU (rule N1), Real = double is the truth mode.
// Determinism: bitwise. Every sub-stage is parallel over strands only, strands are
// independent, and every per-vertex operation runs in a fixed order (rule N4).
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/mat4.h"
#include "core/vec.h"
#include "model/asset.h"

namespace hairref {

template <class Real>
struct SimState {
  std::vector<Vec4<Real>> pos;   // g_HairVertexPositions: xyz, w = pin flag
  std::vector<Vec4<Real>> prev;  // g_HairVertexPositionsPrev
};

struct IntegrateParams {
  double dt = 0.1;                 // fixed step (not wall clock), SDK 11
  int substeps = 1;                // steps per frame, each of dt / substeps
  Vec3d gravity{0.0, -9.8, 0.0};   // acceleration, hair space; zero when the effect is off
  // Per-vertex stiffness k in [0, 1] scales these (defaults: no dependence on k).
  double damping = 0.02, dampingPerStiffness = 0.0;  // c = damping + dampingPerStiffness k      (SDK 0.02, 0.03)
  double gravityBase = 1.0, gravityPerSoftness = 0.0; // g scale = base + perSoftness (1 - k)    (SDK 0.07, 1.13)
  double windBase = 1.0, windPerSoftness = 0.0;       // wind scale = base + perSoftness (1 - k) (SDK 5, 5)
  double slowSpeed = 0.0, slowStiffnessScale = 1.0;   // |x - x_prev| < slowSpeed: k = min(1, k s) (SDK 0.01, 5)
  double fastSpeed = std::numeric_limits<double>::infinity(), fastForceScale = 1.0;  // (SDK 0.5, 0.5)
  double restPull = 0.0, restPullRange = 0.0;         // x += (rest - x) restPull k within range (SDK 0.0475, 1.6)
  // Harmless numerical variants a GPU build may use (the discrimination suite checks the
  // diff lets them pass): fused multiply-add for (1 - c) v + x, or a reassociated sum.
  bool fma = false, reassociate = false;
  std::string str() const;
};

enum class DistanceOrder { kEvenOdd, kGaussSeidel, kJacobi, kXpbd, kOddEven };
const char* distanceOrderName(DistanceOrder o);

struct DistanceParams {
  int iterations = 20;
  DistanceOrder order = DistanceOrder::kEvenOdd;
  double tolerance = 0.0;    // > 0: truth mode, iterate until the combined residual (sim.cpp) < tolerance
  int maxIterations = 100000;
  double compliance = 0.0;   // XPBD alpha (inverse stiffness, units length / force)
  double jacobiRelax = 1.0;  // Jacobi over-relaxation of the averaged corrections
  bool approxRsqrt = false;  // |d| from a reciprocal square root with GPU-like error (2^-22 relative)
  std::string str() const;
};

enum class ShapeMethod { kNone, kAngular, kSdk11Springs };
struct ShapeParams {
  ShapeMethod method = ShapeMethod::kNone;
  double stiffness = 0.5;       // fraction of the correction applied per iteration
  bool scaleByVertexStiffness = false;  // multiply by the per-vertex k (stiffness map)
  double frameBlend = 0.1;      // SDK 11 frames: x axis blended toward the segment by this
  std::string str() const;
};

// How a to-residual (truth mode) solve ended: below the tolerance, at max_iterations, or
// stopped early because its rate of decrease cannot reach the tolerance in time (collisions
// fighting the lengths); kNone for a fixed iteration count.
enum class ResidualStop { kNone, kConverged, kMaxIterations, kStalled };
const char* residualStopName(ResidualStop s);

struct SimDiagnostics {
  double maxRelLengthError = 0;   // max |len - rest| / rest over all segments
  double rmsRelLengthError = 0;
  double maxAngleError = 0;       // max |bend angle - rest bend angle| (radians), interior vertices
  double maxPenetration = 0;      // deepest remaining penetration into an obstacle (hair units)
  uint64_t penetratingVertices = 0;
  uint64_t collisionsResolved = 0;
  uint64_t degenerate = 0;        // zero-length segments, points at an obstacle's centre (rule N6)
  uint64_t nonFinite = 0;         // NaN/Inf vertices the step made (Simulator: counted before containment)
  uint64_t nonFiniteFrames = 0;   // coordinate-frame axes with a NaN/Inf (sdk11: the SDK's asin rule)
  uint64_t strandsReset = 0;      // strands with a NaN/Inf restored to their rest pose (contained)
  double kineticEnergy = 0;       // 0.5 sum |x - x_prev|^2 / dt^2 over free vertices (unit mass)
  int iterationsUsed = 0;
  ResidualStop residualStop = ResidualStop::kNone;  // to-residual solves (the last substep's)
  double residual = 0;            // its last combined residual (length error or penetration / mean rest)
  bool skipped = false;           // static step detected and skipped
};

// Called after each sub-stage when set: tag is e.g. "integrate", "iter3.even", "iter3.collide".
template <class Real>
using SimObserver = std::function<void(const std::string& tag, const SimState<Real>& s)>;

// Rest lengths |p[i+1] - p[i]| of the rest pose, per vertex i (the segment to i+1); the
// last vertex of each strand gets 0. Computed in Real exactly as the constraint computes
// |Q - P|, so the rest pose is a bitwise fixed point of the distance constraints.
template <class Real>
std::vector<Real> restLengths(const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets);

template <class Real>
SimState<Real> initialState(const std::vector<Vec4f>& restPos);

// Pinned vertices := rest position under the head transform; prev := pos for them.
template <class Real>
void applyHeadTransform(const Mat4& head, const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets,
                        SimState<Real>& s);

// Per-vertex inputs of the Verlet step; every pointer may be null.
template <class Real>
struct VerletInputs {
  const std::vector<Vec3<Real>>* extraAccel = nullptr;    // inter-hair forces (added to gravity)
  const std::vector<Vec3<Real>>* windAccel = nullptr;     // wind (scaled by the wind rule)
  const std::vector<Real>* stiffness = nullptr;           // k per vertex (default 0)
  const std::vector<Vec4<Real>>* restWorld = nullptr;     // rest pose under the head transform (rest pull)
};

template <class Real>
void applyVerlet(const IntegrateParams& p, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                 const VerletInputs<Real>& in = {});
// Back-compatible form: one extra acceleration per vertex.
template <class Real>
void applyVerlet(const IntegrateParams& p, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                 const std::vector<Vec3<Real>>* extraAccel) {
  VerletInputs<Real> in;
  in.extraAccel = extraAccel;
  applyVerlet(p, offsets, s, in);
}

// One batch of distance constraints: pairs (i, i+1) with i - first = parity (mod 2).
// delta = (Q - P)(1 - rest / max(|Q - P|, 1e-7)); free/free move 0.5 delta each,
// free/pinned moves the free one by all of delta (SDK 11).
template <class Real>
void solveDistanceBatch(int parity, const std::vector<Real>& rest, const std::vector<uint32_t>& offsets,
                        SimState<Real>& s, uint64_t* degenerate = nullptr);
// Gauss-Seidel: (0,1), (1,2), ... in order, each reading the previous one's result.
template <class Real>
void solveDistanceGaussSeidel(const std::vector<Real>& rest, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                              uint64_t* degenerate = nullptr);
// Jacobi: every correction from the same state, averaged per vertex, scaled by relax.
template <class Real>
void solveDistanceJacobi(double relax, const std::vector<Real>& rest, const std::vector<uint32_t>& offsets,
                         SimState<Real>& s, std::vector<Vec3<Real>>* scratch, uint64_t* degenerate = nullptr);
// XPBD, Gauss-Seidel order: lambda per constraint accumulated over a step's iterations.
template <class Real>
void solveDistanceXpbd(double compliance, double dt, const std::vector<Real>& rest, const std::vector<uint32_t>& offsets,
                       SimState<Real>& s, std::vector<Real>* lambda, uint64_t* degenerate = nullptr);

// Rest data for the shape constraints.
template <class Real>
struct ShapeRest {
  std::vector<Vec3<Real>> localDir;   // angular: rest direction of (i, i+1) in vertex i's carried frame
  std::vector<Vec3<Real>> rootY;      // angular: rest y axis of each strand's root frame (hair space)
  std::vector<Real> springRest;       // SDK springs: |p[i+2] - p[i]| at rest (0 where absent)
};
template <class Real>
ShapeRest<Real> shapeRest(const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets);

// Angular constraints, root to tip per strand; the root frame turns with the head.
template <class Real>
void solveAngular(const ShapeParams& p, const ShapeRest<Real>& r, const Mat4& head, const std::vector<Real>* stiffness,
                  const std::vector<Real>& rest, const std::vector<uint32_t>& offsets, SimState<Real>& s);
// SDK 11 i -> i+2 springs; batch 0 = groups starting at 0, 4, 8, ...; batch 1 at 2, 6, ...
template <class Real>
void solveSdkSpringBatch(int batch, const ShapeParams& p, const ShapeRest<Real>& r, const std::vector<Real>* stiffness,
                         const std::vector<uint32_t>& offsets, SimState<Real>& s);

// SDK 11 per-vertex coordinate frames (3 x float4 per vertex: x, y, z axes): x blended
// toward the segment direction by frameBlend from the previous frame's x, y and z
// rotated along by the minimal rotation, then propagated root to tip by parallel
// transport of the parent's y so frames do not drift apart.
template <class Real>
void updateFrames(double frameBlend, const std::vector<uint32_t>& offsets, const SimState<Real>& s,
                  std::vector<Vec4<Real>>* frames /* 3 per vertex */);

// Signed distance field obstacle (dense grid, mesh space), built by sim/mesh_sdf.
struct SdfField {
  std::string name;
  int nx = 0, ny = 0, nz = 0;
  Vec3d origin{0, 0, 0};  // world position of sample (0,0,0)
  double voxel = 1.0;
  std::vector<float> phi;  // x fastest; negative inside
  bool empty() const { return phi.empty(); }
  // Trilinear distance and its gradient (finite differences of the trilinear field).
  double sample(const Vec3d& p, Vec3d* grad) const;
  // The index box of the samples with phi < 0 (indexInterior; until then every point may be
  // inside). A point whose 8 trilinear corners all lie outside it samples phi >= 0 exactly
  // (a lerp of non-negative values rounds to a non-negative value), so it cannot collide:
  // mayBeInside is a cull that never changes a result.
  void indexInterior();
  bool mayBeInside(const Vec3d& p) const;
  // The box of this field's space outside of which mayBeInside is false, one voxel wider on
  // every side than its index test needs (so the rounding of a transform into the field
  // cannot cross it), unbounded on a side where the interior reaches the clamped edge, and
  // empty (lo > hi) when there is no interior; unbounded everywhere before indexInterior.
  void interiorBounds(Vec3d* lo, Vec3d* hi) const;
  bool interiorIndexed = false;
  int negLo[3] = {0, 0, 0}, negHi[3] = {-1, -1, -1};
};

struct ObstacleSet {
  std::vector<Obstacle> implicits;       // at the current head pose
  std::vector<std::pair<Vec3d, double>> bounds;  // bounding sphere (centre, r^2) per implicit; see prepare()
  void prepare() {
    bounds.clear();
    for (auto& o : implicits) bounds.push_back({o.boundCentre(), o.boundRadius() * o.boundRadius()});
  }
  const SdfField* sdf = nullptr;         // in mesh space; moves with the head
  Mat4 sdfToHair, hairToSdf;             // head transform and its inverse
  double pushSign = 1.0;                 // -1 only in the discrimination suite (an injected bug)
};

// The hair-space box around the SDF's interior: SdfField::interiorBounds mapped through
// sdfToHair (the box of its 8 corners). A vertex outside it maps outside the interior's
// index box (the field's one-voxel margin covers the transforms' rounding), where
// mayBeInside is false, so its transform into the field and its sample are skipped without
// changing a result. Unbounded when the field's box is.
struct SdfHairBox {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  Vec3d lo{-kInf, -kInf, -kInf}, hi{kInf, kInf, kInf};
  bool contains(const Vec3d& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
};
SdfHairBox sdfHairBox(const ObstacleSet& set);

// Push every free vertex inside an implicit out to its surface: for a sphere, in object
// space a point at radius r < 1 moves by (1 - r) along the radius, mapped back by the
// linear part of the transform (the centre is pushed along +y and counted). Cylinders
// push along the shorter of the axial and radial exits; capsules along the normal of the
// nearest axis point. Then the SDF: phi < 0 moves by -phi along its gradient.
// Obstacles labelled 'no-move' are skipped here (see applyNoMove). Arithmetic in Real (N1).
template <class Real>
void collideObstacles(const ObstacleSet& obs, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                      uint64_t* resolved, uint64_t* degenerate);
template <class Real>
void collideObstacles(const std::vector<Obstacle>& obstacles, const std::vector<uint32_t>& offsets, SimState<Real>& s,
                      uint64_t* resolved, uint64_t* degenerate) {
  ObstacleSet set;
  set.implicits = obstacles;
  collideObstacles(set, offsets, s, resolved, degenerate);
}

// 'No-move' spheres: a free vertex inside one moves toward its rest position (under the
// head transform) by pull (SDK 11: 0.525) of the difference, the move clamped to unit length.
template <class Real>
void applyNoMove(const std::vector<Obstacle>& obstacles, double pull, const std::vector<Vec4<Real>>& restWorld,
                 const std::vector<uint32_t>& offsets, SimState<Real>& s);

// The per-step constraint loop: iterations x {distance (per order), shape, collide}.
template <class Real>
struct ConstraintInputs {
  const ObstacleSet* obstacles = nullptr;
  const ShapeParams* shape = nullptr;
  const ShapeRest<Real>* shapeRest = nullptr;
  const std::vector<Real>* stiffness = nullptr;
  Mat4 head;
  double dt = 0.1;
  const SimObserver<Real>* observe = nullptr;
};
template <class Real>
void solveConstraints(const DistanceParams& p, const std::vector<Real>& rest, const ConstraintInputs<Real>& in,
                      const std::vector<uint32_t>& offsets, SimState<Real>& s, SimDiagnostics* d);
// Back-compatible form: distance and implicit collisions only.
template <class Real>
void solveConstraints(const DistanceParams& p, const std::vector<Real>& rest, const std::vector<Obstacle>* obstacles,
                      const std::vector<uint32_t>& offsets, SimState<Real>& s, SimDiagnostics* d) {
  ObstacleSet set;
  if (obstacles) set.implicits = *obstacles;
  ConstraintInputs<Real> in;
  in.obstacles = obstacles ? &set : nullptr;
  solveConstraints(p, rest, in, offsets, s, d);
}

// The bend angle at each inner vertex of the rest pose (0 at strand ends) with its cosine
// and sine, for measure's angle error.
struct RestBends {
  std::vector<double> angle, cos, sin;
};
RestBends restBends(const std::vector<Vec4f>& restPos, const std::vector<uint32_t>& offsets);

// Diagnostics of a state: length and angle errors (the angle error needs the rest bends),
// penetrations, energy, non-finite.
template <class Real>
void measure(const std::vector<Real>& rest, const ObstacleSet* obstacles, const std::vector<uint32_t>& offsets,
             const SimState<Real>& s, SimDiagnostics* d, const RestBends* restBend = nullptr, double dt = 0.1);
template <class Real>
void measure(const std::vector<Real>& rest, const std::vector<Obstacle>* obstacles, const std::vector<uint32_t>& offsets,
             const SimState<Real>& s, SimDiagnostics* d) {
  ObstacleSet set;
  if (obstacles) set.implicits = *obstacles;
  measure(rest, obstacles ? &set : nullptr, offsets, s, d);
}

}  // namespace hairref
