#include "sim/fluid.h"

#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "core/rng.h"
#include "sim/density.h"

namespace hairref {

std::string WindParams::str() const {
  std::ostringstream os;
  os << "grid=" << grid << "^3 impulse=" << impulse << " dir=(" << direction.x << "," << direction.y << "," << direction.z
     << ") variation=" << variation << "/" << smoothFrames << "f dt=" << timeStep << " pressure="
     << (pressureTolerance > 0 ? "to residual " + std::to_string(pressureTolerance) : std::to_string(jacobiIterations) + " Jacobi")
     << " strength=" << strength << (hairObstacles ? " +hair obstacles" : "");
  return os.str();
}

WindFluid::WindFluid(const WindParams& p, const GridFrame& frame) : p_params_(p), frame_(frame) {
  const size_t c = frame.cells();
  u_.assign(c, Vec3f(p.ambient));
  tmp_.assign(c, Vec3f(0, 0, 0));
  p_.assign(c, 0.0f);
  p2_.assign(c, 0.0f);
  div_.assign(c, 0.0f);
  solid_.assign(c, 0);
}

double WindFluid::noise(uint64_t f) const {
  const int m = std::max(1, p_params_.smoothFrames);
  double s = 0;
  for (int j = 0; j < m; ++j) {
    uint64_t fr = f >= uint64_t(j) ? f - uint64_t(j) : 0;
    s += 2.0 * double(uniform01(RngKey{p_params_.seed, 0, uint32_t(fr), Purpose::kWind}, 0)) - 1.0;
  }
  return s / m;
}

void WindFluid::divergence(std::vector<float>* out) const {
  // Central differences; a wall neighbour repeats the cell's own velocity (open
  // boundary), a solid neighbour contributes zero velocity. Uses the neighbour table.
  const int n = frame_.n;
  out->resize(frame_.cells());
  parallelFor(size_t(n) * n, [&](size_t jk) {
    const size_t base = jk * size_t(n);
    for (size_t c = base; c < base + size_t(n); ++c) {
      if (solid_[c]) { (*out)[c] = 0.0f; continue; }
      const uint32_t* q = &nbr_[6 * c];
      float dv = 0;
      for (int a = 0; a < 3; ++a) {
        uint32_t lo = q[2 * a], hi = q[2 * a + 1];
        float ul = (lo & kSolidBit) ? 0.0f : u_[lo & kIndexMask][a], uh = (hi & kSolidBit) ? 0.0f : u_[hi & kIndexMask][a];
        dv += 0.5f * (uh - ul);
      }
      (*out)[c] = dv;
    }
  });
}

WindDiagnostics WindFluid::step(uint64_t f, const Vec3d& shift, const std::vector<Obstacle>& obstacles,
                                const std::vector<int64_t>* hairMass) {
  const WindParams& P = p_params_;
  const int n = frame_.n;
  const float dt = float(P.timeStep);
  shift_ = shift;
  WindDiagnostics d;
  // ---- 1. impulse
  d.impulseScale = 1.0 + P.variation * noise(f);
  const Vec3d dir = normalize(P.direction);
  const Vec3d src = Vec3d(n * 0.5, n * 0.5, n * 0.5) - dir * (n * 0.5 - P.sourceRadius - 0.5);
  const float amount = float(P.impulse * d.impulseScale);
  // Only the cells within the source sphere's box can receive the impulse.
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, int(std::floor(src[a] - P.sourceRadius - 0.5)));
    hi[a] = std::min(n - 1, int(std::ceil(src[a] + P.sourceRadius)));
  }
  for (int k = lo[2]; k <= hi[2]; ++k)
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int i = lo[0]; i <= hi[0]; ++i) {
        double r = length(Vec3d(i + 0.5, j + 0.5, k + 0.5) - src);
        if (r < P.sourceRadius) u_[frame_.index(i, j, k)] += Vec3f(dir) * (amount * float(1.0 - r / P.sourceRadius));
      }
  // ---- 2. semi-Lagrangian advection
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      size_t c = frame_.index(i, j, k);
      Vec3f back = Vec3f(float(i), float(j), float(k)) - u_[c] * dt;
      for (int a = 0; a < 3; ++a) back[a] = std::clamp(back[a], 0.0f, float(n - 1));
      tmp_[c] = trilinear(u_, n, back);
    }
  });
  u_.swap(tmp_);
  // ---- 3. obstacles
  std::vector<std::pair<Vec3d, double>> bound;
  for (auto& o : obstacles) bound.push_back({o.boundCentre(), o.boundRadius() * o.boundRadius()});
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      size_t c = frame_.index(i, j, k);
      uint8_t s = 0;
      if (hairMass && P.hairObstacles && double((*hairMass)[c]) > P.hairObstacleDensity * double(kSplatOne)) s = 1;
      if (!s && P.implicitObstacles) {
        Vec3d w = frame_.origin + shift_ + Vec3d(i + 0.5, j + 0.5, k + 0.5) * frame_.cell;
        for (size_t oi = 0; oi < obstacles.size(); ++oi) {
          Vec3d dc = w - bound[oi].first;
          if (dot(dc, dc) > bound[oi].second) continue;
          Vec3d q = obstacles[oi].toObject.transformPoint(w);
          if (dot(q, q) < 1.0) { s = 1; break; }
        }
      }
      solid_[c] = s;
      if (s) u_[c] = Vec3f(0, 0, 0);
    }
  });
  for (uint8_t s : solid_) d.solidCells += s;
  // ---- 4. pressure: lap(p) = div, Neumann at walls and solids (neighbour := self).
  // Each fluid cell's six neighbour indices, with "self" standing in for walls and
  // solids, are built once per frame so the sweeps are branch-free.
  nbr_.resize(frame_.cells() * 6);
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      size_t c = frame_.index(i, j, k);
      const int di[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
      for (int q = 0; q < 6; ++q) {
        int a = i + di[q][0], b = j + di[q][1], e = k + di[q][2];
        uint32_t idx = uint32_t(c);
        if (a >= 0 && b >= 0 && e >= 0 && a < n && b < n && e < n) {
          size_t o = frame_.index(a, b, e);
          idx = solid_[o] ? (uint32_t(c) | kSolidBit) : uint32_t(o);
        }
        nbr_[6 * c + size_t(q)] = idx;
      }
    }
  });
  divergence(&div_);
  auto nbsum = [&](const std::vector<float>& p, size_t c) {
    const uint32_t* q = &nbr_[6 * c];
    return ((p[q[0] & kIndexMask] + p[q[1] & kIndexMask]) + (p[q[2] & kIndexMask] + p[q[3] & kIndexMask])) +
           (p[q[4] & kIndexMask] + p[q[5] & kIndexMask]);
  };
  auto sweep = [&](const std::vector<float>& in, std::vector<float>& out) {
    parallelFor(size_t(n) * n, [&](size_t jk) {
      const size_t base = jk * size_t(n);
      for (size_t c = base; c < base + size_t(n); ++c) out[c] = solid_[c] ? 0.0f : (nbsum(in, c) - div_[c]) * (1.0f / 6.0f);
    });
  };
  auto residual = [&](const std::vector<float>& p) {
    std::vector<float> rowMax(size_t(n) * n, 0.0f);
    parallelFor(size_t(n) * n, [&](size_t jk) {
      const size_t base = jk * size_t(n);
      for (size_t c = base; c < base + size_t(n); ++c)
        if (!solid_[c]) rowMax[jk] = std::max(rowMax[jk], std::abs((nbsum(p, c) - 6.0f * p[c]) - div_[c]));
    });
    float m = 0;
    for (float v : rowMax) m = std::max(m, v);
    return double(m);
  };
  std::fill(p_.begin(), p_.end(), 0.0f);
  int its = 0;
  if (P.pressureTolerance > 0) {
    while (its < P.maxPressureIterations) {
      sweep(p_, p2_);
      p_.swap(p2_);
      ++its;
      if (its % 16 == 0 && residual(p_) < P.pressureTolerance) break;
    }
  } else {
    for (; its < P.jacobiIterations; ++its) {
      sweep(p_, p2_);
      p_.swap(p2_);
    }
  }
  d.pressureIterations = its;
  d.pressureResidual = residual(p_);
  // ---- 5. projection
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      size_t c = frame_.index(i, j, k);
      if (solid_[c]) continue;
      const uint32_t* q = &nbr_[6 * c];
      Vec3f g(0.5f * (p_[q[1] & kIndexMask] - p_[q[0] & kIndexMask]), 0.5f * (p_[q[3] & kIndexMask] - p_[q[2] & kIndexMask]),
              0.5f * (p_[q[5] & kIndexMask] - p_[q[4] & kIndexMask]));
      u_[c] -= g;
    }
  });
  std::vector<float>& div = p2_;  // scratch: the pressure solve is done with it
  divergence(&div);
  // Per-line partial sums, then summed in line order (a fixed-order reduction: rule N4).
  std::vector<double> lineSum(size_t(n) * n, 0.0), lineMax(size_t(n) * n, 0.0);
  std::vector<uint32_t> lineFluid(size_t(n) * n, 0);
  parallelFor(size_t(n) * n, [&](size_t jk) {
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c) {
      if (solid_[c]) continue;
      lineSum[jk] += double(div[c]) * div[c];
      lineMax[jk] = std::max(lineMax[jk], double(std::abs(div[c])));
      ++lineFluid[jk];
    }
  });
  double sum = 0, mx = 0;
  uint64_t fluid = 0;
  for (size_t l = 0; l < lineSum.size(); ++l) { sum += lineSum[l]; mx = std::max(mx, lineMax[l]); fluid += lineFluid[l]; }
  d.maxDivergence = mx;
  d.rmsDivergence = fluid ? std::sqrt(sum / double(fluid)) : 0.0;
  return d;
}

template <class Real>
void WindFluid::sample(const std::vector<Vec4<Real>>& pos, std::vector<Vec3<Real>>* accel) const {
  accel->assign(pos.size(), Vec3<Real>(0, 0, 0));
  const Real s = Real(p_params_.strength);
  parallelFor(pos.size(), [&](size_t v) {
    if (!isFree(float(pos[v].w)) || !isFinite(pos[v].xyz())) return;
    (*accel)[v] = Vec3<Real>(trilinear(u_, frame_.n, frame_.coords(pos[v].xyz(), shift_))) * s;
  }, 256);
}

template void WindFluid::sample<float>(const std::vector<Vec4f>&, std::vector<Vec3f>*) const;
template void WindFluid::sample<double>(const std::vector<Vec4d>&, std::vector<Vec3d>*) const;

}  // namespace hairref
