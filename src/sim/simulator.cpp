#include "sim/simulator.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "core/error.h"

#include "core/parallel.h"
#include "core/rng.h"
#include "core/timing.h"

namespace hairref {

namespace {
template <class T> uint64_t vb(const std::vector<T>& v) { return v.size() * sizeof(T); }
template <class Real> bool sameBits(const std::vector<Vec4<Real>>& a, const std::vector<Vec4<Real>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec4<Real>)) == 0;
}
}  // namespace

template <class Real>
Simulator<Real>::Simulator(const SimConfig& cfg, const HairAsset& asset, const std::vector<float>& rootStiffness,
                           const Image8* stiffnessMap, const HeadAnimation* animation)
    : cfg_(cfg), asset_(asset), off_(asset.strandOffsets), animation_(animation) {
  const auto& rp = asset.positions;
  state_ = initialState<Real>(rp);
  restBend_ = restBends(rp, off_);
  obstacles_ = asset.obstacles;
  if (cfg.profile == SimProfile::kSdk11) {
    if (cfg.perturbSeed != 0) throw Error("perturbSeed belongs to the generic solvers; the sdk11 profile runs the SDK's own state");
    if constexpr (!std::is_same_v<Real, float>) {
      throw Error("the sdk11 profile is the SDK's float32 passes; run it with scene.precision = \"float\" "
                  "(the generic profiles have a double truth mode)");
    } else {
      sdk_ = std::make_unique<sdk11::Simulation>(cfg.sdk11, asset, stiffnessMap);
      const sdk11::SimulateBuffers& b = sdk_->buffers();
      stiffness_ = b.g_stiffness;
      frames_ = b.g_coordinateFrames;
      // Rest lengths for the diagnostics: the SDK's, 0 at strand tips.
      rest_ = b.particleDistanceConstraintLengths;
      shapeRest_.springRest.assign(rp.size(), 0.0f);
      for (size_t i = 0; i < rp.size(); ++i) shapeRest_.springRest[i] = b.particleAngularLengthAndStiffness[i][0];
      for (uint32_t s = 0; s + 1 < off_.size(); ++s) rest_[off_[s + 1] - 1] = 0.0f;
      return;
    }
  }
  rest_ = restLengths<Real>(rp, off_);
  // Per-vertex stiffness: root value blended toward tipScale x root along the rest length.
  stiffness_.assign(rp.size(), Real(0));
  for (uint32_t s = 0; s + 1 < off_.size(); ++s) {
    double kRoot = rootStiffness.empty() ? cfg.stiffness : double(rootStiffness[s]);
    double total = 0;
    for (uint32_t i = off_[s]; i + 1 < off_[s + 1]; ++i) total += double(rest_[i]);
    double acc = 0;
    for (uint32_t i = off_[s]; i < off_[s + 1]; ++i) {
      double L = total > 0 ? acc / total : 0.0;
      stiffness_[i] = Real(std::clamp(kRoot * ((1.0 - L) + cfg.tipStiffnessScale * L), 0.0, 1.0));
      if (i + 1 < off_[s + 1]) acc += double(rest_[i]);
    }
  }
  if (cfg.shape.method != ShapeMethod::kNone) shapeRest_ = hairref::shapeRest<Real>(rp, off_);
  Bounds3d box;
  box.grow(rp);
  const Vec3d lo = box.lo, hi = box.hi;
  if (cfg.density) {
    density_.emplace();
    density_->frame = GridFrame::around(cfg.density->grid, lo, hi, cfg.density->pad);
    density_->fixedMass.assign(density_->frame.cells(), 0);
    density_->density.assign(density_->frame.cells(), Real(0));
    density_->gradient.assign(density_->frame.cells(), Vec3<Real>(0, 0, 0));
  }
  if (cfg.wind) wind_ = std::make_unique<WindFluidT<Real>>(*cfg.wind, GridFrame::around(cfg.wind->grid, lo, hi, cfg.wind->pad));
  if (cfg.meshSdf && !asset.meshes.empty()) sdf_ = buildMeshSdf(asset.meshes[0], *cfg.meshSdf);
  if (cfg.initialProjection > 0 && cfg.collisions) {
    ObstacleSet set;
    set.implicits = obstacles_;
    if (sdf_) {
      set.sdf = &*sdf_;
      set.hairToSdf = set.sdfToHair = Mat4::identity();
    }
    DistanceParams dp = cfg.distance;
    dp.iterations = cfg.initialProjection;
    dp.tolerance = 0;
    ConstraintInputs<Real> cin;
    cin.obstacles = &set;
    cin.dt = cfg.integrate.dt;
    SimDiagnostics d;
    solveConstraints(dp, rest_, cin, off_, state_, &d);
    state_.prev = state_.pos;
  }
  if (cfg.perturbSeed != 0) {
    // One ulp per coordinate of each free vertex (pinned ones follow the head), at rest
    // (prev = pos): two members differ by rounding only.
    for (uint32_t s = 0; s + 1 < off_.size(); ++s)
      for (uint32_t i = off_[s]; i < off_[s + 1]; ++i) {
        if (!isFree(rp[i].w)) continue;
        Vec4<Real>& p = state_.pos[i];
        Real* c[3] = {&p.x, &p.y, &p.z};
        for (uint32_t k = 0; k < 3; ++k) {
          const bool up = uniform01(RngKey{cfg.perturbSeed, i, k, Purpose::kPerturb}, 0) < 0.5f;
          *c[k] = std::nextafter(*c[k], up ? std::numeric_limits<Real>::infinity() : -std::numeric_limits<Real>::infinity());
        }
        state_.prev[i] = p;
      }
  }
  if (cfg.updateFrames) updateFrames(cfg.shape.frameBlend, off_, state_, &frames_);
}

template <class Real>
uint64_t Simulator<Real>::heldBytes(const std::string& stage) const {
  uint64_t integ = vb(state_.pos) + vb(state_.prev) + vb(stiffness_) + vb(restWorld_) + vb(before_.pos) + vb(before_.prev) + vb(framesBefore_);
  if (sdk_ && sdk_->fluid() && stage == "sim.wind") return sdk_->fluid()->bytes();
  if (sdk_) {
    const sdk11::SimulateBuffers& b = sdk_->buffers();
    integ += vb(b.particlePositions) + vb(b.previousParticlePositions) + vb(b.g_coordinateFrames) + vb(b.g_stiffness) +
             vb(b.g_OriginalMasterStrand) + vb(b.particleDistanceConstraintLengths) +
             vb(b.particleAngularLengthAndStiffness) + vb(b.g_OriginalVectors) + vb(b.g_SimulationStrandOffsets);
  }
  uint64_t cons = vb(rest_) + vb(restBend_.angle) + vb(restBend_.cos) + vb(restBend_.sin) + vb(shapeRest_.localDir) + vb(shapeRest_.rootY) + vb(shapeRest_.springRest) + vb(frames_) +
                  (sdf_ ? vb(sdf_->phi) : 0);
  uint64_t dens = density_ ? density_->bytes() + vb(hairAccel_) : 0;
  uint64_t wind = wind_ ? wind_->bytes() + vb(windAccel_) : 0;
  if (stage == "sim.integrate") return integ;
  if (stage == "sim.constraints") return cons;
  if (stage == "sim.density") return dens;
  if (stage == "sim.wind") return wind;
  if (stage.empty()) return integ + cons + dens + wind;
  return 0;
}

template <class Real>
void Simulator<Real>::restWorldUnder(const Mat4& head) {
  restWorld_.resize(asset_.positions.size());
  parallelFor(off_.size() - 1, [&](size_t s) {
    for (uint32_t i = off_[s]; i < off_[s + 1]; ++i) {
      const Vec4f& r = asset_.positions[i];
      restWorld_[i] = Vec4<Real>(head.transformPoint(Vec3<Real>(r.xyz())), Real(r.w));
    }
  });
}

template <class Real>
void Simulator<Real>::moveObstacles(const Mat4& head) {
  for (size_t i = 0; i < obstacles_.size(); ++i) {
    obstacles_[i].toHair = asset_.obstacles[i].toHair * head;
    obstacles_[i].toObject = obstacles_[i].toHair.inverse();
  }
}

template <class Real>
SimDiagnostics Simulator<Real>::stepSdk11(const Mat4& head, uint64_t frame, const StageTimer* timer) {
  SimDiagnostics d;
  if constexpr (std::is_same_v<Real, float>) {
    Stopwatch sw;
    // The head increment of a frame: the recorded row as the SDK reads it, else the
    // double animation's own increment rounded to float.
    auto incrementAt = [&](uint64_t f) {
      sdk11::Float4x4 inc;
      if (animation_ && !animation_->increments.empty()) {
        inc = sdk11::fromRowMajor(animation_->increments[f % animation_->increments.size()]);
      } else if (animation_ && !animation_->frames.empty()) {
        const Mat4 m = f == 0 ? animation_->at(0) : animation_->at(f - 1).inverse() * animation_->at(f);
        for (size_t r = 0; r < 4; ++r)
          for (size_t c = 0; c < 4; ++c) inc.m[r][c] = float(m.m[r][c]);
      }
      return inc;
    };
    // A run that starts later (a seeded one-step diff) first brings the host's transforms
    // and frame counter up to this frame; the state itself comes from state(), which the
    // caller may have seeded.
    for (; sdkNextFrame_ < frame; ++sdkNextFrame_) sdk_->skipFrame(incrementAt(sdkNextFrame_));
    sdk11::SimulateBuffers& b = sdk_->buffers();
    b.particlePositions = state_.pos;
    b.previousParticlePositions = state_.prev;
    moveObstacles(head);
    const sdk11::SimulateDiagnostics sd = sdk_->frame(incrementAt(frame));
    sdkNextFrame_ = frame + 1;
    state_.pos = b.particlePositions;
    state_.prev = b.previousParticlePositions;
    frames_ = b.g_coordinateFrames;
    d.degenerate = sd.sphereCentres + sd.cylinderAxes;
    // The SDK's frame rotation takes asin(|x0 x x1|), NaN where the sine rounds past 1
    // (nearly perpendicular segments); counted so the run says so (docs/sdk11.md).
    for (const Vec4<Real>& v : frames_) d.nonFiniteFrames += !isFinite(v.xyz());
    if (timer && *timer) (*timer)("sim.update_particles", sw.seconds());
    d.iterationsUsed = cfg_.sdk11.g_NumTotalConstraintIterations;
    if (cfg_.diagnostics) {
      Stopwatch sm;
      ObstacleSet set;
      set.implicits = obstacles_;
      set.prepare();
      measure(rest_, cfg_.collisions ? &set : nullptr, off_, state_, &d, &restBend_, double(cfg_.sdk11.g_timeStep));
      if (timer && *timer) (*timer)("sim.measure", sm.seconds());
    }
  }
  return d;
}

template <class Real>
void Simulator<Real>::containNonFinite(SimDiagnostics* d) {
  // Per strand: how many of its vertices are NaN or Inf (pos or prev), counted before the
  // strand is restored, so a solver that makes NaN shows in d->nonFinite even though the
  // state it leaves is finite.
  std::vector<uint32_t> bad(off_.size() - 1, 0);
  parallelFor(off_.size() - 1, [&](size_t s) {
    for (uint32_t i = off_[s]; i < off_[s + 1]; ++i)
      bad[s] += !isFinite(state_.pos[i].xyz()) || !isFinite(state_.prev[i].xyz());
    if (bad[s] == 0) return;
    for (uint32_t i = off_[s]; i < off_[s + 1]; ++i) state_.pos[i] = state_.prev[i] = restWorld_[i];
  });
  for (uint32_t b : bad) {
    d->nonFinite += b;
    d->strandsReset += b > 0;
  }
}

template <class Real>
SimDiagnostics Simulator<Real>::step(const Mat4& head, uint64_t frame, const SimObserver<Real>* observe,
                                     const StageTimer* timer) {
  if (sdk_) return stepSdk11(head, frame, timer);
  auto time = [&](const char* stage, Stopwatch& sw) { if (timer && *timer) (*timer)(stage, sw.seconds()); };
  // ---- static detection
  if (cfg_.skipStatic && havePrevious_ && lastWasFixedPoint_ && !wind_ && head == lastHead_) {
    ++skipped_;
    SimDiagnostics d = lastDiag_;
    d.skipped = true;
    return d;
  }
  SimDiagnostics d;
  SimDiagnostics contained;  // what containNonFinite found (measure sees only the contained state)
  const bool track = cfg_.skipStatic && !wind_;  // wind varies every frame: never static
  if (track) {
    before_ = state_;
    if (cfg_.updateFrames) framesBefore_ = frames_;
  }
  // ---- sim.head
  {
    Stopwatch sw;
    // Nothing per vertex when the head has not moved since the last step's head stage and
    // nobody has written the state since: the pinned vertices sit where that stage put them
    // (no solver moves a pinned vertex), the rest targets are that head's, and the last
    // step ended with containment.
    if (cfg_.skipUnmovedHead && headCurrent_ && head == headApplied_) {
      ++skippedHead_;
    } else {
      restWorldUnder(head);
      applyHeadTransform(head, asset_.positions, off_, state_);
      containNonFinite(&contained);
    }
    moveObstacles(head);
    time("sim.head", sw);
  }
  const Vec3d shift(head.m[3][0], head.m[3][1], head.m[3][2]);
  // ---- sim.density
  if (density_) {
    Stopwatch sw;
    density_->shift = shift;
    splatDensity(state_.pos, &*density_);
    finishDensity(*cfg_.density, obstacles_, &*density_);
    densityForce(*cfg_.density, *density_, state_.pos, &hairAccel_);
    time("sim.density", sw);
  }
  // ---- sim.wind
  if (wind_) {
    Stopwatch sw;
    std::vector<int64_t> ownMass;
    const std::vector<int64_t>* mass = nullptr;
    if (cfg_.wind->hairObstacles) {
      if (density_ && density_->frame.n == wind_->frame().n) {
        mass = &density_->fixedMass;
      } else {
        DensityFieldT<Real> tmp;
        tmp.frame = wind_->frame();
        tmp.shift = shift;
        splatDensity(state_.pos, &tmp);
        ownMass = std::move(tmp.fixedMass);
        mass = &ownMass;
      }
    }
    windDiag_ = wind_->step(frame, shift, cfg_.collisions ? obstacles_ : std::vector<Obstacle>{}, mass);
    wind_->sample(state_.pos, &windAccel_);
    time("sim.wind", sw);
  }
  // ---- substeps
  ObstacleSet set;
  set.implicits = obstacles_;
  set.prepare();
  set.pushSign = cfg_.collisionPushSign;
  if (sdf_) {
    set.sdf = &*sdf_;
    set.sdfToHair = head;
    set.hairToSdf = head.inverse();
  }
  IntegrateParams ip = cfg_.integrate;
  ip.dt = cfg_.integrate.dt / std::max(1, cfg_.integrate.substeps);
  VerletInputs<Real> vin;
  vin.extraAccel = density_ ? &hairAccel_ : nullptr;
  vin.windAccel = wind_ ? &windAccel_ : nullptr;
  vin.stiffness = &stiffness_;
  vin.restWorld = &restWorld_;
  ConstraintInputs<Real> cin;
  cin.obstacles = cfg_.collisions ? &set : nullptr;
  cin.shape = &cfg_.shape;
  cin.shapeRest = &shapeRest_;
  cin.stiffness = &stiffness_;
  cin.head = head;
  cin.dt = ip.dt;
  cin.observe = observe;
  for (int sub = 0; sub < std::max(1, cfg_.integrate.substeps); ++sub) {
    {
      Stopwatch sw;
      applyVerlet(ip, off_, state_, vin);
      if (observe && *observe) (*observe)("integrate", state_);
      time("sim.integrate", sw);
    }
    Stopwatch sw;
    solveConstraints(cfg_.distance, rest_, cin, off_, state_, &d);
    if (cfg_.collisions) applyNoMove(obstacles_, cfg_.noMovePull, restWorld_, off_, state_);
    time("sim.constraints", sw);
  }
  // ---- frames, containment, diagnostics
  {
    Stopwatch sw;
    containNonFinite(&contained);  // first, so a restored strand's frames follow its rest pose
    if (cfg_.updateFrames) updateFrames(cfg_.shape.frameBlend, off_, state_, &frames_);
    if (cfg_.diagnostics) measure(rest_, cfg_.collisions ? &set : nullptr, off_, state_, &d, &restBend_, ip.dt);
    d.nonFinite += contained.nonFinite;
    d.strandsReset += contained.strandsReset;
    if (cfg_.updateFrames)
      for (const Vec4<Real>& v : frames_) d.nonFiniteFrames += !isFinite(v.xyz());
    time("sim.measure", sw);
  }
  headApplied_ = head;
  headCurrent_ = true;
  if (track) {
    // A fixed point of everything the step writes: the frames too, which keep blending
    // toward their segments (and re-normalising) after the positions have settled.
    lastWasFixedPoint_ = sameBits(before_.pos, state_.pos) && sameBits(before_.prev, state_.prev) &&
                         (!cfg_.updateFrames || sameBits(framesBefore_, frames_));
    lastHead_ = head;
    havePrevious_ = true;
    lastDiag_ = d;
  }
  return d;
}

template class Simulator<float>;
template class Simulator<double>;

}  // namespace hairref
