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
     << " strength=" << strength << (hairObstacles ? " +hair obstacles" : "") << (worldUnits ? " units=world" : "");
  return os.str();
}

WindParams WindParams::inGridUnits(double cell) const {
  WindParams g = *this;
  if (!worldUnits) return g;
  g.worldUnits = false;
  g.ambient = ambient / cell;
  g.impulse = impulse / cell;
  g.sourceRadius = sourceRadius / cell;
  g.hairObstacleDensity = hairObstacleDensity * cell * cell * cell;
  g.strength = strength * cell;  // force = velocity in hair units x strength
  return g;
}

template <class G>
WindFluidT<G>::WindFluidT(const WindParams& params, const GridFrame& frame) : p_params_(params.inGridUnits(frame.cell)), frame_(frame) {
  const WindParams& p = p_params_;
  const size_t c = frame.cells();
  u_.assign(c, Vec3<G>(p.ambient));
  tmp_.assign(c, Vec3<G>(0, 0, 0));
  p_.assign(c, G(0));
  p2_.assign(c, G(0));
  div_.assign(c, G(0));
  solid_.assign(c, 0);
  self_.assign(c, 0);
  solidNbr_.assign(c, 0);
  clean_.assign(size_t(frame.n) * size_t(frame.n), 0);
  const size_t n = size_t(frame.n);
  const size_t off[6] = {1, 1, n, n, n * n, n * n};
  std::copy(off, off + 6, off_);
}

template <class G>
double WindFluidT<G>::noise(uint64_t f) const {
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
template <class G>
G WindFluidT<G>::divergenceAt(size_t c) const {
  const uint8_t self = self_[c], sol = solidNbr_[c];
  G dv = 0;
  if (!self) {  // an inner cell with six fluid neighbours (most cells): direct indices
    dv += G(0.5) * (u_[c + off_[1]].x - u_[c - off_[0]].x);
    dv += G(0.5) * (u_[c + off_[3]].y - u_[c - off_[2]].y);
    dv += G(0.5) * (u_[c + off_[5]].z - u_[c - off_[4]].z);
    return dv;
  }
  for (int a = 0; a < 3; ++a) {
    const int ql = 2 * a, qh = 2 * a + 1;
    G ul = (sol >> ql) & 1u ? G(0) : u_[neighbour(c, self, ql, off_)][a];
    G uh = (sol >> qh) & 1u ? G(0) : u_[neighbour(c, self, qh, off_)][a];
    dv += G(0.5) * (uh - ul);
  }
  return dv;
}

template <class G>
WindDiagnostics WindFluidT<G>::step(uint64_t f, const Vec3d& shift, const std::vector<Obstacle>& obstacles,
                                const std::vector<int64_t>* hairMass) {
  const WindParams& P = p_params_;
  const int n = frame_.n;
  const size_t lines = size_t(n) * size_t(n);
  const G dt = G(P.timeStep);
  shift_ = shift;
  WindDiagnostics d;
  // ---- 1. impulse
  d.impulseScale = 1.0 + P.variation * noise(f);
  const Vec3d dir = normalize(P.direction);
  const Vec3d src = Vec3d(n * 0.5, n * 0.5, n * 0.5) - dir * (n * 0.5 - P.sourceRadius - 0.5);
  const G amount = G(P.impulse * d.impulseScale);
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
        if (r < P.sourceRadius) u_[frame_.index(i, j, k)] += Vec3<G>(dir) * (amount * G(1.0 - r / P.sourceRadius));
      }
  // ---- 2. semi-Lagrangian advection
  // The trilinear lookup of grid.h, unrolled for this grid: the coordinates are clamped
  // to [0, n-1], so truncation is floor; the same lerps in the same order (same bits).
  parallelFor(lines, [&](size_t jk) {
    const int j = int(jk % n), k = int(jk / n);
    const size_t base = jk * size_t(n), nn = size_t(n);
    const G top = G(n - 1);
    const int maxLo = std::max(0, n - 2);
    for (int i = 0; i < n; ++i) {
      const size_t c = base + size_t(i);
      const Vec3<G> back = Vec3<G>(G(i), G(j), G(k)) - u_[c] * dt;
      int i0[3], i1[3];
      G w[3];
      for (int a = 0; a < 3; ++a) {
        const G x = std::isnan(back[a]) ? G(0) : std::clamp(back[a], G(0), top);
        i0[a] = std::min(int(x), maxLo);
        i1[a] = std::min(i0[a] + 1, n - 1);
        w[a] = x - G(i0[a]);
      }
      const Vec3<G>* r00 = &u_[(size_t(i0[2]) * nn + size_t(i0[1])) * nn];
      const Vec3<G>* r10 = &u_[(size_t(i0[2]) * nn + size_t(i1[1])) * nn];
      const Vec3<G>* r01 = &u_[(size_t(i1[2]) * nn + size_t(i0[1])) * nn];
      const Vec3<G>* r11 = &u_[(size_t(i1[2]) * nn + size_t(i1[1])) * nn];
      auto lx = [&](const Vec3<G>* row) { const Vec3<G>& a = row[i0[0]]; const Vec3<G>& b = row[i1[0]]; return a + (b - a) * w[0]; };
      const Vec3<G> y0 = lx(r00), y1 = lx(r10);
      const Vec3<G> z0 = y0 + (y1 - y0) * w[1];
      const Vec3<G> y2 = lx(r01), y3 = lx(r11);
      const Vec3<G> z1 = y2 + (y3 - y2) * w[1];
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
        u_[c] = Vec3<G>(0, 0, 0);
        div_[c] = G(0);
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
  auto nbsum = [&](const std::vector<G>& p, size_t c) {
    const uint8_t m = self_[c];
    if (!m) return ((p[c - off_[0]] + p[c + off_[1]]) + (p[c - off_[2]] + p[c + off_[3]])) + (p[c - off_[4]] + p[c + off_[5]]);
    return ((p[neighbour(c, m, 0, off_)] + p[neighbour(c, m, 1, off_)]) +
            (p[neighbour(c, m, 2, off_)] + p[neighbour(c, m, 3, off_)])) +
           (p[neighbour(c, m, 4, off_)] + p[neighbour(c, m, 5, off_)]);
  };
  auto sweep = [&](const std::vector<G>& in, std::vector<G>& out) {
    parallelFor(lines, [&](size_t jk) {
      const size_t base = jk * size_t(n), end = base + size_t(n);
      auto cell = [&](size_t c) { out[c] = solid_[c] ? G(0) : (nbsum(in, c) - div_[c]) * (G(1) / G(6)); };
      if (!clean_[jk] || n < 3) {
        for (size_t c = base; c < end; ++c) cell(c);
        return;
      }
      // A clean line (inner, no solid in or beside it): the inner cells' stencil is
      // direct, in a loop the compiler vectorizes (the same operations per cell).
      cell(base);
      const G* __restrict pi = in.data();
      const G* __restrict dv = div_.data();
      G* __restrict po = out.data();
      const size_t sy = off_[2], sz = off_[4];
      for (size_t c = base + 1; c + 1 < end; ++c)
        po[c] = ((((pi[c - 1] + pi[c + 1]) + (pi[c - sy] + pi[c + sy])) + (pi[c - sz] + pi[c + sz])) - dv[c]) * (G(1) / G(6));
      cell(end - 1);
    });
  };
  auto residualAt = [&](const std::vector<G>& p, size_t c) { return std::abs((nbsum(p, c) - G(6) * p[c]) - div_[c]); };
  std::fill(p_.begin(), p_.end(), G(0));
  int its = 0;
  if (P.pressureTolerance > 0) {
    std::vector<G> lineMax(lines);
    while (its < P.maxPressureIterations) {
      sweep(p_, p2_);
      p_.swap(p2_);
      ++its;
      if (its % 16) continue;
      parallelFor(lines, [&](size_t jk) {
        G m = 0;
        for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c)
          if (!solid_[c]) m = std::max(m, residualAt(p_, c));
        lineMax[jk] = m;
      });
      G m = 0;
      for (G v : lineMax) m = std::max(m, v);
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
  std::vector<G> lineResidual(lines, G(0));
  parallelFor(lines, [&](size_t jk) {
    G m = 0;
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c) {
      if (solid_[c]) continue;
      m = std::max(m, residualAt(p_, c));
      size_t nb[6];
      for (int q = 0; q < 6; ++q) nb[q] = neighbour(c, self_[c], q, off_);
      u_[c] -= Vec3<G>(G(0.5) * (p_[nb[1]] - p_[nb[0]]), G(0.5) * (p_[nb[3]] - p_[nb[2]]), G(0.5) * (p_[nb[5]] - p_[nb[4]]));
    }
    lineResidual[jk] = m;
  });
  G res = 0;
  for (G v : lineResidual) res = std::max(res, v);
  d.pressureResidual = double(res);
  // ---- 7. the divergence left after projection: per-line partial sums, then summed in
  // line order (a fixed-order reduction: rule N4).
  std::vector<double> lineSum(lines, 0.0), lineMax(lines, 0.0);
  std::vector<uint32_t> lineFluid(lines, 0);
  parallelFor(lines, [&](size_t jk) {
    for (size_t c = jk * size_t(n); c < (jk + 1) * size_t(n); ++c) {
      if (solid_[c]) continue;
      const G dv = divergenceAt(c);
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

template <class G>
void WindFluidT<G>::sample(const std::vector<Vec4<G>>& pos, std::vector<Vec3<G>>* accel) const {
  accel->assign(pos.size(), Vec3<G>(0, 0, 0));
  const G s = G(p_params_.strength);
  parallelFor(pos.size(), [&](size_t v) {
    if (!isFree(float(pos[v].w)) || !isFinite(pos[v].xyz())) return;
    (*accel)[v] = trilinear(u_, frame_.n, frame_.coords(pos[v].xyz(), shift_)) * s;
  }, 256);
}

template class WindFluidT<float>;
template class WindFluidT<double>;

}  // namespace hairref
