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
  const int n = frame_.n;
  out->resize(frame_.cells());
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      int c[3] = {i, j, k};
      float dv = 0;
      for (int a = 0; a < 3; ++a) {
        int lo[3] = {i, j, k}, hi[3] = {i, j, k};
        lo[a] = std::max(0, c[a] - 1);
        hi[a] = std::min(n - 1, c[a] + 1);
        size_t il = frame_.index(lo[0], lo[1], lo[2]), ih = frame_.index(hi[0], hi[1], hi[2]);
        float ul = solid_[il] ? 0.0f : u_[il][a], uh = solid_[ih] ? 0.0f : u_[ih][a];
        dv += 0.5f * (uh - ul);
      }
      (*out)[frame_.index(i, j, k)] = solid_[frame_.index(i, j, k)] ? 0.0f : dv;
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
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      double r = length(Vec3d(i + 0.5, j + 0.5, k + 0.5) - src);
      if (r < P.sourceRadius) u_[frame_.index(i, j, k)] += Vec3f(dir) * (amount * float(1.0 - r / P.sourceRadius));
    }
  });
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
  parallelFor(size_t(n) * n, [&](size_t jk) {
    int j = int(jk % n), k = int(jk / n);
    for (int i = 0; i < n; ++i) {
      size_t c = frame_.index(i, j, k);
      uint8_t s = 0;
      if (hairMass && P.hairObstacles && double((*hairMass)[c]) > P.hairObstacleDensity * double(kSplatOne)) s = 1;
      if (!s && P.implicitObstacles) {
        Vec3d w = frame_.origin + shift_ + Vec3d(i + 0.5, j + 0.5, k + 0.5) * frame_.cell;
        for (auto& o : obstacles) {
          Vec3d q = o.toObject.transformPoint(w);
          if (dot(q, q) < 1.0) { s = 1; break; }
        }
      }
      solid_[c] = s;
      if (s) u_[c] = Vec3f(0, 0, 0);
    }
  });
  for (uint8_t s : solid_) d.solidCells += s;
  // ---- 4. pressure: lap(p) = div, Neumann at walls and solids (neighbour := self).
  divergence(&div_);
  auto nb = [&](const std::vector<float>& p, int i, int j, int k, size_t self) {
    if (i < 0 || j < 0 || k < 0 || i >= n || j >= n || k >= n) return p[self];
    size_t c = frame_.index(i, j, k);
    return solid_[c] ? p[self] : p[c];
  };
  auto sweep = [&](const std::vector<float>& in, std::vector<float>& out) {
    parallelFor(size_t(n) * n, [&](size_t jk) {
      int j = int(jk % n), k = int(jk / n);
      for (int i = 0; i < n; ++i) {
        size_t c = frame_.index(i, j, k);
        if (solid_[c]) { out[c] = 0; continue; }
        float s = ((nb(in, i - 1, j, k, c) + nb(in, i + 1, j, k, c)) + (nb(in, i, j - 1, k, c) + nb(in, i, j + 1, k, c))) +
                  (nb(in, i, j, k - 1, c) + nb(in, i, j, k + 1, c));
        out[c] = (s - div_[c]) * (1.0f / 6.0f);
      }
    });
  };
  auto residual = [&](const std::vector<float>& p) {
    std::vector<float> rowMax(size_t(n) * n, 0.0f);
    parallelFor(size_t(n) * n, [&](size_t jk) {
      int j = int(jk % n), k = int(jk / n);
      for (int i = 0; i < n; ++i) {
        size_t c = frame_.index(i, j, k);
        if (solid_[c]) continue;
        float s = ((nb(p, i - 1, j, k, c) + nb(p, i + 1, j, k, c)) + (nb(p, i, j - 1, k, c) + nb(p, i, j + 1, k, c))) +
                  (nb(p, i, j, k - 1, c) + nb(p, i, j, k + 1, c));
        rowMax[jk] = std::max(rowMax[jk], std::abs((s - 6.0f * p[c]) - div_[c]));
      }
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
      Vec3f g(0.5f * (nb(p_, i + 1, j, k, c) - nb(p_, i - 1, j, k, c)), 0.5f * (nb(p_, i, j + 1, k, c) - nb(p_, i, j - 1, k, c)),
              0.5f * (nb(p_, i, j, k + 1, c) - nb(p_, i, j, k - 1, c)));
      u_[c] -= g;
    }
  });
  std::vector<float> div;
  divergence(&div);
  double sum = 0, mx = 0;
  uint64_t fluid = 0;
  for (size_t c = 0; c < div.size(); ++c) {
    if (solid_[c]) continue;
    sum += double(div[c]) * div[c];
    mx = std::max(mx, double(std::abs(div[c])));
    ++fluid;
  }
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
