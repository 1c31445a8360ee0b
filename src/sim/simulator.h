#pragma once
// The simulation of one scene: owns the state, the rest data, the per-vertex stiffness,
// and the grids of the effects the scene names (none other is constructed). One call to
// step() advances one frame:
//   head transform -> [density splat/blur/gradient] -> [wind fluid] -> substeps x
//   {Verlet -> constraints (distance, shape, collisions) -> no-move} -> frames -> measure
// NaN/Inf containment: a strand with a non-finite vertex at the start or end of a step is
// restored to its rest pose under the head transform and counted (diagnostics and the
// manifest report it), so it cannot spread through the grids to other strands.
// Static detection: when the head has not moved, no time-varying force acts (no wind)
// and the previous step left the state bitwise unchanged, the step is skipped; its
// result would be identical (tested: Simulator.StaticStepSkipLeavesResultUnchanged).
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "model/asset.h"
#include "sim/density.h"
#include "sim/fluid.h"
#include "sim/mesh_sdf.h"
#include "sim/sdk11_host.h"
#include "sim/sim.h"

namespace hairref {

// Which simulation runs: the generic solvers (the talk and custom profiles, and the truth
// modes), or the SDK 11's own passes (sdk11_simulate.h), float32 only.
enum class SimProfile { kGeneric, kSdk11 };

struct SimConfig {
  SimProfile profile = SimProfile::kGeneric;
  sdk11::HostParams sdk11;             // the sdk11 profile's host values
  IntegrateParams integrate;
  DistanceParams distance;
  ShapeParams shape;
  bool collisions = true;
  double noMovePull = 0.525;           // SDK 11
  double stiffness = 0.0;              // constant root stiffness when no map is given
  double tipStiffnessScale = 1.0;      // k(L) = k_root * lerp(1, tipScale, L)
  bool updateFrames = false;           // maintain the SDK 11 per-vertex frames (dumpable)
  std::optional<DensityParams> density;
  std::optional<WindParams> wind;
  std::optional<MeshSdfParams> meshSdf;  // collide with the asset's first mesh through an SDF
  bool skipStatic = true;       // skip a step that cannot change a bit (a fixed point, head at rest)
  bool skipUnmovedHead = true;  // the head stage does nothing per vertex while the head rests
  // The per-step diagnostics (lengths, angles, penetration, energy: sim.measure). Off, a
  // step reports zeros there; containment of NaN/Inf and its counts stay.
  bool diagnostics = true;
  // Before the first step, project the rest pose out of the obstacles with this many
  // constraint iterations and zero the velocity (assets whose rest pose intersects their
  // obstacles, like the SDK 11 long hair, otherwise start with a collision "pop").
  int initialProjection = 0;
  // An ensemble member (studies' `ensemble`, docs/accuracy.md): every free coordinate of the
  // starting pose moved by one ulp, up or down as this seed draws (0: none), at rest.
  uint64_t perturbSeed = 0;
  double collisionPushSign = 1.0;  // -1: an injected bug for the discrimination suite
  uint64_t seed = 1;
};

using StageTimer = std::function<void(const char* stage, double seconds)>;

template <class Real>
class Simulator {
 public:
  // rootStiffness: per strand, in [0, 1] (from the stiffness map); empty = config.stiffness.
  // The sdk11 profile samples stiffnessMap itself (CreateForceVB) and composes the
  // animation's recorded increments in float, as the SDK host does.
  // The simulator keeps a reference to `asset` (and the animation and map it is given): the
  // caller's must outlive it, so a temporary asset is refused at compile time.
  Simulator(const SimConfig& cfg, HairAsset&& asset, const std::vector<float>& rootStiffness = {},
            const Image8* stiffnessMap = nullptr, const HeadAnimation* animation = nullptr) = delete;
  Simulator(const SimConfig& cfg, const HairAsset& asset, const std::vector<float>& rootStiffness = {},
            const Image8* stiffnessMap = nullptr, const HeadAnimation* animation = nullptr);

  SimDiagnostics step(const Mat4& head, uint64_t frame, const SimObserver<Real>* observe = nullptr,
                      const StageTimer* timer = nullptr);

  const SimState<Real>& state() const { return state_; }
  // Writable access: the next step redoes its head stage in full (it cannot know what changed).
  SimState<Real>& state() { headCurrent_ = false; return state_; }
  // The state was replaced from outside (a one-step seed): the next step may not be skipped
  // as static, since the last fixed point was another state's.
  void stateReplaced() { havePrevious_ = false; lastWasFixedPoint_ = false; headCurrent_ = false; }
  const std::vector<Real>& rest() const { return rest_; }
  const std::vector<Real>& stiffness() const { return stiffness_; }
  const std::vector<Vec4<Real>>& frames() const { return frames_; }
  const ShapeRest<Real>& shapeRest() const { return shapeRest_; }
  // The grids hold Real: float as on the GPU, double in a double-precision run.
  const DensityFieldT<Real>* density() const { return density_ ? &*density_ : nullptr; }
  const WindFluidT<Real>* wind() const { return wind_.get(); }
  const SdfField* sdf() const { return sdf_ ? &*sdf_ : nullptr; }
  const std::vector<Vec3<Real>>& interHairAccel() const { return hairAccel_; }
  const std::vector<Vec3<Real>>& windAccel() const { return windAccel_; }
  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  const WindDiagnostics& windDiagnostics() const { return windDiag_; }
  // The SDK 11 simulation's buffers and constants (sdk11 profile), else null.
  const sdk11::Simulation* sdk11() const { return sdk_.get(); }
  sdk11::Simulation* sdk11() { return sdk_.get(); }
  // The sdk11 dispatch and fluid passes on a backend (sdk11::Simulation::setDispatch,
  // setFluidPasses); no-op in other profiles.
  void setSdk11Passes(sdk11::Simulation::Dispatch d, sdk11::Fluid::Passes fluid) {
    if (!sdk_) return;
    sdk_->setDispatch(std::move(d));
    sdk_->setFluidPasses(std::move(fluid));
  }
  uint64_t skippedSteps() const { return skipped_; }
  uint64_t skippedHeadStages() const { return skippedHead_; }
  // Bytes held per sub-stage ("sim.density", "sim.wind", ...) or all ("").
  uint64_t heldBytes(const std::string& stage = "") const;

 private:
  void restWorldUnder(const Mat4& head);
  void moveObstacles(const Mat4& head);
  SimDiagnostics stepSdk11(const Mat4& head, uint64_t frame, const StageTimer* timer);
  void containNonFinite(SimDiagnostics* d);  // adds to d->nonFinite and d->strandsReset

  SimConfig cfg_;
  const HairAsset& asset_;
  const std::vector<uint32_t>& off_;
  SimState<Real> state_;
  std::vector<Real> rest_, stiffness_;
  RestBends restBend_;  // rest-pose bend per vertex (the angle-error diagnostic)
  ShapeRest<Real> shapeRest_;
  std::vector<Vec4<Real>> restWorld_, frames_;
  std::vector<Obstacle> obstacles_;
  std::optional<DensityFieldT<Real>> density_;
  std::unique_ptr<WindFluidT<Real>> wind_;
  std::optional<SdfField> sdf_;
  std::unique_ptr<sdk11::Simulation> sdk_;
  const HeadAnimation* animation_ = nullptr;
  // The last step's head stage ran under headApplied_ and the state has not been handed out
  // writable since: pinned vertices, rest targets and finiteness are still that stage's.
  bool headCurrent_ = false;
  Mat4 headApplied_;
  uint64_t skippedHead_ = 0;
  uint64_t sdkNextFrame_ = 0;  // the frame the sdk11 host expects next
  std::vector<Vec3<Real>> hairAccel_, windAccel_;
  WindDiagnostics windDiag_;
  // Static detection.
  bool havePrevious_ = false, lastWasFixedPoint_ = false;
  Mat4 lastHead_;
  SimState<Real> before_;
  std::vector<Vec4<Real>> framesBefore_;
  SimDiagnostics lastDiag_;
  uint64_t skipped_ = 0;
};

}  // namespace hairref
