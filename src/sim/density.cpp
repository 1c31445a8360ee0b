#include "sim/density.h"

#include <atomic>
#include <cmath>
#include <sstream>

#include "core/parallel.h"

namespace hairref {

std::string DensityParams::str() const {
  std::ostringstream os;
  os << "grid=" << grid << "^3 blur=" << blurRadius << "/" << blurSigma << " threshold=" << threshold
     << " strength=" << strength << " force="
     << (force == DensityForce::kGradient ? "gradient" : force == DensityForce::kBertails ? "bertails" : "off (grid built, SDK 11)")
     << (obstacles ? " +obstacles" : "") << (worldUnits ? " units=world (per volume, sigma in hair units)" : "");
  return os.str();
}

int DensityParams::blurRadiusCells(double cell) const {
  if (blurRadius <= 0) return 0;
  return worldUnits ? std::clamp(int(std::ceil(3.0 * blurSigma / cell)), 1, 255) : blurRadius;
}

std::vector<double> gaussianKernel(int r, double sigma) {
  std::vector<double> k(size_t(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += (k[size_t(i + r)] = std::exp(-double(i * i) / (2 * sigma * sigma)));
  for (double& v : k) v /= sum;
  return k;
}

template <class Real, class Grid>
void splatDensity(const std::vector<Vec4<Real>>& pos, DensityFieldT<Grid>* f) {
  const GridFrame& g = f->frame;
  f->fixedMass.assign(g.cells(), 0);
  std::vector<uint8_t> clamped(pos.size(), 0);
  int64_t* mass = f->fixedMass.data();
  parallelFor(pos.size(), [&](size_t v) {
    Vec3d p(pos[v].xyz());
    if (!isFinite(p)) return;
    int i0[3];
    int64_t q[3];
    for (int a = 0; a < 3; ++a) {
      double x = (p[a] - (g.origin[a] + f->shift[a])) / g.cell - 0.5;
      if (x < 0 || x > g.n - 1) clamped[v] = 1;
      x = std::clamp(x, 0.0, double(g.n - 1));
      int i = std::min(int(std::floor(x)), g.n - 2);
      i0[a] = i;
      q[a] = int64_t((x - i) * 1024.0);  // 10-bit fraction in [0, 1024]
    }
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          int64_t w = (dx ? q[0] : 1024 - q[0]) * (dy ? q[1] : 1024 - q[1]) * (dz ? q[2] : 1024 - q[2]);
          if (w) std::atomic_ref<int64_t>(mass[g.index(i0[0] + dx, i0[1] + dy, i0[2] + dz)]).fetch_add(w, std::memory_order_relaxed);
        }
  }, 256);
  f->clamped = 0;
  for (uint8_t c : clamped) f->clamped += c;
}

template <class Grid>
void finishDensity(const DensityParams& p, const std::vector<Obstacle>& obstacles, DensityFieldT<Grid>* f) {
  const GridFrame& g = f->frame;
  const int n = g.n;
  std::vector<Grid> d(g.cells());
  if (p.worldUnits) {
    const double perVolume = 1.0 / (g.cell * g.cell * g.cell);
    for (size_t c = 0; c < d.size(); ++c) d[c] = Grid(double(f->fixedMass[c]) / double(kSplatOne) * perVolume);
  } else {
    for (size_t c = 0; c < d.size(); ++c) d[c] = Grid(double(f->fixedMass[c]) / double(kSplatOne));
  }
  if (p.obstacles && !obstacles.empty()) {
    std::vector<uint8_t> inside(g.cells(), 0);
    markObstacleCells(g, f->shift, obstacles, &inside);
    for (size_t c = 0; c < d.size(); ++c)
      if (inside[c]) d[c] += Grid(p.obstacleDensity);
  }
  if (const int r = p.blurRadiusCells(g.cell); r > 0) {
    const std::vector<double> ker = gaussianKernel(r, p.blurSigmaCells(g.cell));
    std::vector<Grid> tmp(d.size());
    for (int axis = 0; axis < 3; ++axis) {
      // Each line is independent: parallel over lines, taps summed in a fixed order.
      parallelFor(size_t(n) * n, [&](size_t line) {
        int a = int(line % n), b = int(line / n);
        auto at = [&](int u) { return axis == 0 ? g.index(u, a, b) : axis == 1 ? g.index(a, u, b) : g.index(a, b, u); };
        bool empty = true;
        for (int u = 0; u < n && empty; ++u) empty = d[at(u)] == Grid(0);
        if (empty) {  // most lines of a hair grid are empty: their blur is exactly zero
          for (int u = 0; u < n; ++u) tmp[at(u)] = Grid(0);
          return;
        }
        // Gather the line once (stride 1, n or n^2 in memory), blur it, scatter it back:
        // the same taps in the same order as a direct stencil, so the same bits.
        double vals[512];
        const size_t base = at(0), stride = size_t(n > 1 ? at(1) - at(0) : 1);
        for (int u = 0; u < n; ++u) vals[u] = double(d[base + size_t(u) * stride]);
        for (int t = 0; t < n; ++t) {
          double acc = 0;
          const int lo = std::max(-r, -t), hi = std::min(r, n - 1 - t);
          for (int o = lo; o <= hi; ++o) acc += ker[size_t(o + r)] * vals[t + o];
          tmp[base + size_t(t) * stride] = Grid(acc);
        }
      });
      d.swap(tmp);
    }
  }
  f->density = std::move(d);
  f->gradient.resize(g.cells());
  const Grid inv2h = Grid(0.5 / g.cell), invh = Grid(1.0 / g.cell);
  const size_t stride[3] = {1, size_t(n), size_t(n) * size_t(n)};
  parallelFor(size_t(n) * n, [&](size_t jk) {
    const int at[3] = {0, int(jk % n), int(jk / n)};
    for (int i = 0; i < n; ++i) {
      const size_t c = jk * size_t(n) + size_t(i);
      Vec3<Grid> grad;
      for (int a = 0; a < 3; ++a) {
        const int x = a == 0 ? i : at[a];
        const size_t lo = x > 0 ? c - stride[a] : c, hi = x < n - 1 ? c + stride[a] : c;
        const Grid diff = f->density[hi] - f->density[lo];
        grad[a] = diff * (x > 0 && x < n - 1 ? inv2h : invh);
      }
      f->gradient[c] = grad;
    }
  });
}

template <class Real>
void densityForce(const DensityParams& p, const DensityFieldT<Real>& f, const std::vector<Vec4<Real>>& pos,
                  std::vector<Vec3<Real>>* accel) {
  accel->assign(pos.size(), Vec3<Real>(0, 0, 0));
  if (p.force == DensityForce::kOff) return;
  parallelFor(pos.size(), [&](size_t v) {
    if (!isFree(float(pos[v].w)) || !isFinite(pos[v].xyz())) return;
    Vec3<Real> c = f.frame.coords(pos[v].xyz(), f.shift);
    Real dens = trilinear(f.density, f.frame.n, c);
    if (!(dens > Real(p.threshold))) return;
    Vec3<Real> g(trilinear(f.gradient, f.frame.n, c));
    if (p.force == DensityForce::kGradient) {
      (*accel)[v] = g * Real(-p.strength);
    } else {
      Real l = length(g);
      if (l > Real(0)) (*accel)[v] = g * (Real(-p.strength) / l);
    }
  }, 256);
}

template void splatDensity<float, float>(const std::vector<Vec4f>&, DensityFieldT<float>*);
template void splatDensity<double, double>(const std::vector<Vec4d>&, DensityFieldT<double>*);
template void finishDensity<float>(const DensityParams&, const std::vector<Obstacle>&, DensityFieldT<float>*);
template void finishDensity<double>(const DensityParams&, const std::vector<Obstacle>&, DensityFieldT<double>*);
template void densityForce<float>(const DensityParams&, const DensityFieldT<float>&, const std::vector<Vec4f>&, std::vector<Vec3f>*);
template void densityForce<double>(const DensityParams&, const DensityFieldT<double>&, const std::vector<Vec4d>&, std::vector<Vec3d>*);

}  // namespace hairref
