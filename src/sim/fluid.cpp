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
  self_.assign(c, 0);
  solidNbr_.assign(c, 0);
  clean_.assign(size_t(frame.n) * size_t(frame.n), 0);
  const size_t n = size_t(frame.n);
  const size_t off[6] = {1, 1, n, n, n * n, n * n};
  std::copy(off, off + 6, off_);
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

// Neighbour q of a cell (q = 2a for -axis a, 2a + 1 for +axis a): the cell itself when
// bit q of its mask is set (a wall, or for the pressure a solid: Neumann), else c + offset.
namespace {
inline size_t neighbour(size_t c, uint8_t mask, int q, const size_t off[6]) {
  return (mask >> q) & 1u ? c : (q & 1 ? c + off[q] : c - off[q]);
}
}  // namespace

// Central-difference divergence at fluid cell c: a wall neighbour repeats the cell's own
// velocity (open boundary), a solid neighbour contributes zero velocity. Solid neighbours
// are never read (their velocity may be being zeroed by another line's task).
float WindFluid::divergenceAt(size_t c) const {
  const uint8_t self = self_[c], sol = solidNbr_[c];
  float dv = 0;
  if (!self) {  // an inner cell with six fluid neighbours (most cells): direct indices
    dv += 0.5f * (u_[c + off_[1]].x - u_[c - off_[0]].x);
    dv += 0.5f * (u_[c + off_[3]].y - u_[c - off_[2]].y);
    dv += 0.5f * (u_[c + off_[5]].z - u_[c - off_[4]].z);
    return dv;
  }
  for (int a = 0; a < 3; ++a) {
    const int ql = 2 * a, qh = 2 * a + 1;
    float ul = (sol >> ql) & 1u ? 0.0f : u_[neighbour(c, self, ql, off_)][a];
    float uh = (sol >> qh) & 1u ? 0.0f : u_[neighbour(c, self, qh, off_)][a];
    dv += 0.5f * (uh - ul);
  }
  return dv;
}

WindDiagnostics WindFluid::step(uint64_t f, const Vec3d& shift, const std::vector<Obstacle>& obstacles,
                                const std::vector<int64_t>* hairMass) {
  const WindParams& P = p_params_;
  const int n = frame_.n;
  const size_t lines = size_t(n) * size_t(n);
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
  // The trilinear lookup of grid.h, unrolled for this grid: the coordinates are clamped
  // to [0, n-1], so truncation is floor; the same lerps in the same order (same bits).
  parallelFor(lines, [&](size_t jk) {
    const int j = int(jk % n), k = int(jk / n);
    const size_t base = jk * size_t(n), nn = size_t(n);
    const float top = float(n - 1);
    const int maxLo = std::max(0, n - 2);
    for (int i = 0; i < n; ++i) {
      const size_t c = base + size_t(i);
      const Vec3f back = Vec3f(float(i), float(j), float(k)) - u_[c] * dt;
      int i0[3], i1[3];
      float w[3];
      for (int a = 0; a < 3; ++a) {
        const float x = std::isnan(back[a]) ? 0.0f : std::clamp(back[a], 0.0f, top);
        i0[a] = std::min(int(x), maxLo);
        i1[a] = std::min(i0[a] + 1, n - 1);
        w[a] = x - float(i0[a]);
      }
      const Vec3f* r00 = &u_[(size_t(i0[2]) * nn + size_t(i0[1])) * nn];
      const Vec3f* r10 = &u_[(size_t(i0[2]) * nn + size_t(i1[1])) * nn];
      const Vec3f* r01 = &u_[(size_t(i1[2]) * nn + size_t(i0[1])) * nn];
      const Vec3f* r11 = &u_[(size_t(i1[2]) * nn + size_t(i1[1])) * nn];
      auto lx = [&](const Vec3f* row) { const Vec3f& a = row[i0[0]]; const Vec3f& b = row[i1[0]]; return a + (b - a) * w[0]; };
      const Vec3f y0 = lx(r00), y1 = lx(r10);
      const Vec3f z0 = y0 + (y1 - y0) * w[1];
      const Vec3f y2 = lx(r01), y3 = lx(r11);
      const Vec3f z1 = y2 + (y3 - y2) * w[1];
      tmp_[c] = z0 + (z1 - z0) * w[2];
    }
  });
  u_.swap(tmp_);
  // ---- 3. obstacles: hair above the density threshold, then the implicits' cells
  parallelFor(lines, [&](size_t jk) {
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c)
      solid_[c] = hairMass && P.hairObstacles && double((*hairMass)[c]) > P.hairObstacleDensity * double(kSplatOne);
  });
  if (P.implicitObstacles) markObstacleCells(frame_, shift_, obstacles, &solid_);
  // ---- 4. neighbour masks, solid velocities to zero, divergence (one pass). For the
  // pressure, walls and solids stand in as "self" (Neumann), so the sweeps are branch-free.
  std::vector<uint32_t> lineSolid(lines, 0);
  const std::vector<uint8_t> noSolids(size_t(n), 0);
  parallelFor(lines, [&](size_t jk) {
    const int j = int(jk % n), k = int(jk / n);
    const size_t base = jk * size_t(n);
    // This line's solid flags and its four neighbour lines' (a wall: none, and a wall bit).
    const uint8_t* row = &solid_[base];
    const uint8_t* ym = j > 0 ? row - off_[2] : noSolids.data();
    const uint8_t* yp = j < n - 1 ? row + off_[3] : noSolids.data();
    const uint8_t* zm = k > 0 ? row - off_[4] : noSolids.data();
    const uint8_t* zp = k < n - 1 ? row + off_[5] : noSolids.data();
    const uint8_t walls = uint8_t((j == 0 ? 4u : 0u) | (j == n - 1 ? 8u : 0u) | (k == 0 ? 16u : 0u) | (k == n - 1 ? 32u : 0u));
    for (int i = 0; i < n; ++i) {
      const size_t c = base + size_t(i);
      const uint8_t sol = uint8_t((i > 0 ? row[i - 1] : 0u) | (i < n - 1 ? row[i + 1] << 1 : 0u) | (ym[i] << 2) | (yp[i] << 3) |
                                  (zm[i] << 4) | (zp[i] << 5));
      self_[c] = uint8_t(sol | walls | (i == 0 ? 1u : 0u) | (i == n - 1 ? 2u : 0u));
      solidNbr_[c] = sol;
      if (row[i]) {
        u_[c] = Vec3f(0, 0, 0);
        div_[c] = 0.0f;
        ++lineSolid[jk];
      }
    }
    bool clean = j > 0 && j < n - 1 && k > 0 && k < n - 1;
    for (int i = 1; i < n - 1 && clean; ++i) clean = self_[base + size_t(i)] == 0 && !row[i];
    clean_[jk] = clean;
    for (size_t c = base; c < base + size_t(n); ++c)
      if (!solid_[c]) div_[c] = divergenceAt(c);
  });
  for (uint32_t s : lineSolid) d.solidCells += s;
  // ---- 5. pressure: lap(p) = div by Jacobi sweeps from p = 0
  auto nbsum = [&](const std::vector<float>& p, size_t c) {
    const uint8_t m = self_[c];
    if (!m) return ((p[c - off_[0]] + p[c + off_[1]]) + (p[c - off_[2]] + p[c + off_[3]])) + (p[c - off_[4]] + p[c + off_[5]]);
    return ((p[neighbour(c, m, 0, off_)] + p[neighbour(c, m, 1, off_)]) +
            (p[neighbour(c, m, 2, off_)] + p[neighbour(c, m, 3, off_)])) +
           (p[neighbour(c, m, 4, off_)] + p[neighbour(c, m, 5, off_)]);
  };
  auto sweep = [&](const std::vector<float>& in, std::vector<float>& out) {
    parallelFor(lines, [&](size_t jk) {
      const size_t base = jk * size_t(n), end = base + size_t(n);
      auto cell = [&](size_t c) { out[c] = solid_[c] ? 0.0f : (nbsum(in, c) - div_[c]) * (1.0f / 6.0f); };
      if (!clean_[jk] || n < 3) {
        for (size_t c = base; c < end; ++c) cell(c);
        return;
      }
      // A clean line (inner, no solid in or beside it): the inner cells' stencil is
      // direct, in a loop the compiler vectorizes (the same operations per cell).
      cell(base);
      const float* __restrict pi = in.data();
      const float* __restrict dv = div_.data();
      float* __restrict po = out.data();
      const size_t sy = off_[2], sz = off_[4];
      for (size_t c = base + 1; c + 1 < end; ++c)
        po[c] = ((((pi[c - 1] + pi[c + 1]) + (pi[c - sy] + pi[c + sy])) + (pi[c - sz] + pi[c + sz])) - dv[c]) * (1.0f / 6.0f);
      cell(end - 1);
    });
  };
  auto residualAt = [&](const std::vector<float>& p, size_t c) { return std::abs((nbsum(p, c) - 6.0f * p[c]) - div_[c]); };
  std::fill(p_.begin(), p_.end(), 0.0f);
  int its = 0;
  if (P.pressureTolerance > 0) {
    std::vector<float> lineMax(lines);
    while (its < P.maxPressureIterations) {
      sweep(p_, p2_);
      p_.swap(p2_);
      ++its;
      if (its % 16) continue;
      parallelFor(lines, [&](size_t jk) {
        float m = 0;
        for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c)
          if (!solid_[c]) m = std::max(m, residualAt(p_, c));
        lineMax[jk] = m;
      });
      float m = 0;
      for (float v : lineMax) m = std::max(m, v);
      if (double(m) < P.pressureTolerance) break;
    }
  } else {
    for (; its < P.jacobiIterations; ++its) {
      sweep(p_, p2_);
      p_.swap(p2_);
    }
  }
  d.pressureIterations = its;
  // ---- 6. projection u -= grad(p), with the pressure residual of the same neighbours
  std::vector<float> lineResidual(lines, 0.0f);
  parallelFor(lines, [&](size_t jk) {
    float m = 0;
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c) {
      if (solid_[c]) continue;
      m = std::max(m, residualAt(p_, c));
      size_t nb[6];
      for (int q = 0; q < 6; ++q) nb[q] = neighbour(c, self_[c], q, off_);
      u_[c] -= Vec3f(0.5f * (p_[nb[1]] - p_[nb[0]]), 0.5f * (p_[nb[3]] - p_[nb[2]]), 0.5f * (p_[nb[5]] - p_[nb[4]]));
    }
    lineResidual[jk] = m;
  });
  float res = 0;
  for (float v : lineResidual) res = std::max(res, v);
  d.pressureResidual = double(res);
  // ---- 7. the divergence left after projection: per-line partial sums, then summed in
  // line order (a fixed-order reduction: rule N4).
  std::vector<double> lineSum(lines, 0.0), lineMax(lines, 0.0);
  std::vector<uint32_t> lineFluid(lines, 0);
  parallelFor(lines, [&](size_t jk) {
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c) {
      if (solid_[c]) continue;
      const float dv = divergenceAt(c);
      lineSum[jk] += double(dv) * dv;
      lineMax[jk] = std::max(lineMax[jk], double(std::abs(dv)));
      ++lineFluid[jk];
    }
  });
  double sum = 0, mx = 0;
  uint64_t fluid = 0;
  for (size_t l = 0; l < lines; ++l) { sum += lineSum[l]; mx = std::max(mx, lineMax[l]); fluid += lineFluid[l]; }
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
