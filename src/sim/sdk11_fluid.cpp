#include "sim/sdk11_fluid.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "core/parallel.h"

namespace hairref::sdk11 {

float roundToHalf(float x) {
  // D3D's conversion to a lower-range float: round toward zero, clamp to the largest
  // finite value (no new infinities), keep NaN, Inf and representable denormals.
  if (!std::isfinite(x) || x == 0.0f) return x;
  const float a = std::fabs(x);
  float r;
  if (a >= 65504.0f) {
    r = 65504.0f;
  } else {
    // Quantum of the half grid at |x|: 2^(e - 10) for normals (e >= -14), 2^-24 below.
    int e;
    std::frexp(a, &e);  // a = m 2^e, m in [0.5, 1)
    const float q = std::ldexp(1.0f, std::max(e - 1, -14) - 10);
    r = std::trunc(a / q) * q;  // a / q is exact (a power of two)
  }
  return x < 0.0f ? -r : r;
}

Fluid::Fluid(const FluidParams& p) : p_(p), n_(p.size) {
  if (n_ < 4 || n_ > 256) throw Error(cat("sdk11 fluid: grid size ", n_, " is outside 4..256"));
  const size_t cells = size_t(n_) * size_t(n_) * size_t(n_);
  vel0_.width = vel0_.height = vel0_.depth = n_;
  vel0_.texels.assign(cells, Vec4f(0, 0, 0, 0));  // Fluid::Reset
  vel1_.assign(cells, Vec4f(0, 0, 0, 0));
  pressure_.assign(cells, 0.0f);
  temp_.assign(cells, 0.0f);
  div_.assign(cells, 0.0f);
  obstacles_.assign(cells, kObstacleExterior);
}

uint64_t Fluid::bytes() const {
  return (vel0_.texels.size() + vel1_.size()) * sizeof(Vec4f) + (pressure_.size() + temp_.size() + div_.size() + obstacles_.size()) * sizeof(float);
}

bool Fluid::isBoundary(int i, int j, int k) const {
  // Point samples clamp to the edge texel.
  i = std::clamp(i, 0, n_ - 1);
  j = std::clamp(j, 0, n_ - 1);
  k = std::clamp(k, 0, n_ - 1);
  return obstacles_[index(i, j, k)] == kObstacleBoundary;
}

// Every pass draws the slices 1..n-2 with the quad's inner pixels 1..n-2.
template <class F>
void Fluid::forInner(F&& f) {
  parallelFor(size_t(n_ - 2), [&](size_t kk) {
    const int k = int(kk) + 1;
    for (int j = 1; j < n_ - 1; ++j)
      for (int i = 1; i < n_ - 1; ++i) f(i, j, k);
  }, 1);
}

void Fluid::voxelizeObstacles(const CbOnceOnly& cb, const Float4x4& gridToWorld, FluidStepInfo* info) {
  std::fill(obstacles_.begin(), obstacles_.end(), kObstacleExterior);
  const float N = float(n_);
  const ImplicitCull cull = ImplicitCull::of(cb);  // a cell outside an implicit's ball is outside it
  forInner([&](int i, int j, int k) {
    // PS_DEMUX_TO_3D_OBSTACLE_TEX: grid-local ((i+.5)/n - .5, .5 - (j+.5)/n, k/n - .5).
    const float tx = (float(i) + 0.5f) / N, ty = (float(j) + 0.5f) / N, tz = float(k);
    const Vec3f local(tx - 0.5f, 0.5f - ty, tz / N - 0.5f);
    const Vec3f p = mulPoint(local, gridToWorld);
    float value = kObstacleExterior;
    bool claimed = false;
    const Vec4f p4(p, 0.0f);
    for (int s = 0; s < cb.g_NumSphereImplicits && !claimed; ++s) {
      if (cullOutside(cull.sphere[size_t(s)], p4)) continue;
      const float distanceToPush = 1.0f - length3(mulPoint(p, cb.CollisionSphereInverseTransformations[size_t(s)]));
      if (distanceToPush < 0.0f) continue;
      value = distanceToPush > 0.4f ? kObstacleInterior : kObstacleBoundary;
      claimed = true;
    }
    for (int c = 0; c < cb.g_NumCylinderImplicits && !claimed; ++c) {
      if (cullOutside(cull.cylinder[size_t(c)], p4)) continue;
      Vec3f t = mulPoint(p, cb.CollisionCylinderInverseTransformations[size_t(c)]);
      if (!(std::fabs(t.y) < 0.5f)) continue;
      const float hmy = 0.5f - std::fabs(t.y);
      t.y = 0.0f;
      const float l = length3(t);
      if (!(l < 1.0f)) continue;
      if (hmy < 0.5f && hmy > 0.0f && hmy < 1.0f - l) value = std::fabs(hmy) > 0.2f ? kObstacleInterior : kObstacleBoundary;
      else value = (1.0f - l) > 0.2f ? kObstacleInterior : kObstacleBoundary;
      claimed = true;
    }
    obstacles_[index(i, j, k)] = value;
  });
  if (info)
    for (float v : obstacles_) {
      info->boundaryCells += v == kObstacleBoundary;
      info->interiorCells += v == kObstacleInterior;
    }
}

void Fluid::advectVelocity() {
  const float N = float(n_), dt = p_.timestep;
  forInner([&](int i, int j, int k) {
    const size_t c = index(i, j, k);
    if (obstacles_[c] <= kObstacleBoundary) {  // IsNonEmptyCell
      vel1_[c] = store(Vec4f(0, 0, 0, 0));
      return;
    }
    const Vec4f v = vel0_.texels[c];
    const Vec3f pos(float(i) + 0.5f - dt * v.x, float(j) + 0.5f - dt * v.y, float(k) - dt * v.z);
    const Vec3f npos(pos.x / N, pos.y / N, (pos.z + 0.5f) / N);
    const Vec4f r = vel0_.sampleLinearClamp(npos, p_.filterFractionBits);
    vel1_[c] = store(Vec4f(r.x * 1.0f, r.y * 1.0f, r.z * 1.0f, r.w * 1.0f));  // decayAmount = 1
  });
}

void Fluid::gaussianImpulse(const Vec3f& center, const Vec3f& color, float radius) {
  forInner([&](int i, int j, int k) {
    const size_t c = index(i, j, k);
    if (obstacles_[c] <= kObstacleBoundary) return;  // returns 0 with alpha 0: the blend keeps dst
    const Vec3f cell0(float(i) + 0.5f, float(j) + 0.5f, float(k));
    const float dist = length3(cell0 - center) * radius;
    const float a = std::exp(-dist * dist);
    // AlphaBlending: SRC_ALPHA / INV_SRC_ALPHA on rgb, ONE / ONE on alpha.
    const Vec4f d = vel1_[c];
    const float ia = 1.0f - a;
    vel1_[c] = store(Vec4f(color.x * a + d.x * ia, color.y * a + d.y * ia, color.z * a + d.z * ia, a + d.w));
  });
}

void Fluid::divergence() {
  forInner([&](int i, int j, int k) {
    auto field = [&](int x, int y, int z) {
      // A boundary neighbour contributes the obstacle velocity (0: never written).
      if (isBoundary(x, y, z)) return Vec4f(0, 0, 0, 0);
      return vel1_[index(std::clamp(x, 0, n_ - 1), std::clamp(y, 0, n_ - 1), std::clamp(z, 0, n_ - 1))];
    };
    const Vec4f L = field(i - 1, j, k), R = field(i + 1, j, k), B = field(i, j - 1, k), T = field(i, j + 1, k);
    const Vec4f D = field(i, j, k - 1), U = field(i, j, k + 1);
    div_[index(i, j, k)] = store(0.5f * (((R.x - L.x) + (T.y - B.y)) + (U.z - D.z)));
  });
}

void Fluid::jacobiSweep(const std::vector<float>& src, std::vector<float>& dst) {
  forInner([&](int i, int j, int k) {
    const float pC = src[index(i, j, k)];
    auto p = [&](int x, int y, int z) { return isBoundary(x, y, z) ? pC : src[index(x, y, z)]; };
    // pL + pR + pB + pT + pU + pD - bC, left to right.
    const float sum = ((((p(i - 1, j, k) + p(i + 1, j, k)) + p(i, j - 1, k)) + p(i, j + 1, k)) + p(i, j, k + 1)) + p(i, j, k - 1);
    dst[index(i, j, k)] = store((sum - div_[index(i, j, k)]) / 6.0f);
  });
}

void Fluid::jacobi() {
  // for (iteration < m_nJacobiIterations / 2.0): PRESSURE -> TEMPSCALAR -> PRESSURE;
  // the pressure is never cleared between frames (a warm start).
  for (int it = 0; double(it) < double(p_.jacobiIterations) / 2.0; ++it) {
    jacobiSweep(pressure_, temp_);
    jacobiSweep(temp_, pressure_);
  }
}

void Fluid::project() {
  const float invRho = 1.0f / p_.rho;
  forInner([&](int i, int j, int k) {
    const size_t c = index(i, j, k);
    if (isBoundary(i, j, k)) {
      vel0_.texels[c] = Vec4f(0, 0, 0, 0);  // GetObstVelocity
      return;
    }
    const float pC = pressure_[c];
    Vec3f mask(1, 1, 1), obstV(0, 0, 0);
    auto p = [&](int x, int y, int z, float* m) {
      if (isBoundary(x, y, z)) { *m = 0.0f; return pC; }
      return pressure_[index(x, y, z)];
    };
    const float pL = p(i - 1, j, k, &mask.x), pR = p(i + 1, j, k, &mask.x);
    const float pB = p(i, j - 1, k, &mask.y), pT = p(i, j + 1, k, &mask.y);
    const float pD = p(i, j, k - 1, &mask.z), pU = p(i, j, k + 1, &mask.z);
    const Vec3f grad(0.5f * (pR - pL), 0.5f * (pT - pB), 0.5f * (pU - pD));
    const Vec3f v = vel1_[c].xyz() - grad * invRho;
    const Vec3f out = mul(mask, v) + obstV;
    vel0_.texels[c] = store(Vec4f(out, 0.0f));  // .w is never assigned in PS_PROJECT
  });
}

FluidStepInfo Fluid::step(const CbOnceOnly& implicits, const Float4x4& gridToWorld, MsvcRand* rand) {
  FluidStepInfo info;
  auto random01 = [&] { return float(double(rand->next()) / (32767.0 + 1.0)); };  // Hair.cpp random(): [0, 1)
  auto lilrand = [&] { return (float(rand->next()) / 32767.0f - 0.5f) * 5.0f; };  // Fluid.cpp
  // ---- stepFluidSimulation (Hair.cpp)
  // D3DXVec3Normalize, the identity InvInitialRotationScale of run time, normalized again.
  const Vec3f windNorm = d3dxNormalize(d3dxNormalize(p_.g_windVector));
  const float half = float(n_) / 2.0f;
  for (int a = 0; a < 3; ++a) {
    float c = half - windNorm[a] * half;
    if (c < 0.0f) c = 0.0f;
    if (c >= float(n_)) c = float(n_ - 1);
    info.impulseCell[a] = int(c);  // Impulse(int x, int y, int z)
  }
  ++time_;
  if (!offsetsDrawn_) {  // the two static initializers, in declaration order
    prevRandOffset_ = (random01() - 0.5f) * p_.g_windImpulseRandomness;
    currRandOffset_ = (random01() - 0.5f) * p_.g_windImpulseRandomness;
    offsetsDrawn_ = true;
  }
  const int interval = p_.g_windImpulseRandomnessSmoothingInterval;
  if (time_ % interval == 0) {
    time_ = 0;
    prevRandOffset_ = currRandOffset_;
    currRandOffset_ = (random01() - 0.5f) * p_.g_windImpulseRandomness;
  }
  const float t = float(time_) / float(interval);
  const float smoothVariation = t * currRandOffset_ + (1.0f - t) * prevRandOffset_;
  info.windForce = std::max(p_.g_WindForce + smoothVariation, 0.0f);
  const Vec3f color = windNorm * info.windForce;
  float windScale = (p_.g_WindForce - 0.05f) / (0.15f - 0.05f);
  windScale = std::clamp(windScale, 0.0f, 1.0f);
  const float gridDiagonal = std::sqrt(float(3 * n_ * n_));
  const float lower = float(0.065 * 166 / double(gridDiagonal)), upper = float(0.025 * 166 / double(gridDiagonal));
  info.impulseSize = windScale * upper + (1.0f - windScale) * lower;
  // The centre's three lilrand() draws are constructor arguments: MSVC evaluates them right to left.
  // (Fluid::Update draws them after the advection, which draws nothing: the order of the
  // draws is the SDK's.)
  const float jz = lilrand(), jy = lilrand(), jx = lilrand();
  info.center = Vec3f(float(info.impulseCell[0]) + jx * p_.randCenterScale, float(info.impulseCell[1]) + jy * p_.randCenterScale,
                      float(info.impulseCell[2]) + jz * p_.randCenterScale);
  // ---- the obstacles, then Fluid::Update: advect, impulse (AddExternalForces), divergence, pressure, project
  if (passes_) {
    passes_({&implicits, gridToWorld, info.center, color, info.impulseSize}, *this);
  } else {
    voxelizeObstacles(implicits, gridToWorld, nullptr);
    advectVelocity();
    gaussianImpulse(info.center, color, info.impulseSize);
    divergence();
    jacobi();
    project();
  }
  for (float v : obstacles_) {
    info.boundaryCells += v == kObstacleBoundary;
    info.interiorCells += v == kObstacleInterior;
  }
  // Diagnostic: the divergence left in VELOCITY0 over fluid cells (same stencil, double).
  for (int k = 1; k < n_ - 1; ++k)
    for (int j = 1; j < n_ - 1; ++j)
      for (int i = 1; i < n_ - 1; ++i) {
        if (obstacles_[index(i, j, k)] <= kObstacleBoundary) continue;
        auto v = [&](int x, int y, int z) { return vel0_.texels[index(x, y, z)]; };
        const double d = 0.5 * ((double(v(i + 1, j, k).x) - v(i - 1, j, k).x) + (double(v(i, j + 1, k).y) - v(i, j - 1, k).y) +
                                (double(v(i, j, k + 1).z) - v(i, j, k - 1).z));
        info.maxDivergenceAfter = std::max(info.maxDivergenceAfter, std::fabs(d));
      }
  return info;
}

}  // namespace hairref::sdk11
