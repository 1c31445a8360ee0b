#include "sim/wind.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "io/asset.h"

namespace hairref {

VelocityGrid VelocityGrid::uniform(int n, const Vec3d& lo, const Vec3d& hi, const Vec3d& vel) {
  VelocityGrid g;
  g.n = n;
  Vec3d ext = hi - lo;
  g.cell = std::max({ext.x, ext.y, ext.z, 1e-6}) / n;
  Vec3d c = (lo + hi) * 0.5;
  g.origin = c - Vec3d(1, 1, 1) * (g.cell * n * 0.5);
  g.v.assign(size_t(n) * n * n, Vec3f(vel));
  return g;
}

template <class Real>
Vec3<Real> VelocityGrid::sample(const Vec3<Real>& p) const {
  Vec3<Real> acc(0, 0, 0);
  int i0[3];
  Real f[3];
  for (int a = 0; a < 3; ++a) {
    Real x = (p[a] - Real(origin[a])) / Real(cell) - Real(0.5);
    x = std::clamp(x, Real(0), Real(n - 1));
    int i = std::min(int(std::floor(x)), n - 2 < 0 ? 0 : n - 2);
    i0[a] = i;
    f[a] = x - Real(i);
  }
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        int i = std::min(i0[0] + dx, n - 1), j = std::min(i0[1] + dy, n - 1), k = std::min(i0[2] + dz, n - 1);
        Real w = (dx ? f[0] : Real(1) - f[0]) * (dy ? f[1] : Real(1) - f[1]) * (dz ? f[2] : Real(1) - f[2]);
        acc += Vec3<Real>(v[(size_t(k) * n + j) * n + i]) * w;
      }
  return acc;
}

template <class Real>
void windForce(const VelocityGrid& g, double strength, const std::vector<Vec4<Real>>& pos, std::vector<Vec3<Real>>* accel) {
  accel->assign(pos.size(), Vec3<Real>(0, 0, 0));
  parallelFor(pos.size(), [&](size_t i) {
    if (isFree(float(pos[i].w))) (*accel)[i] = g.sample(pos[i].xyz()) * Real(strength);
  }, 256);
}

template Vec3f VelocityGrid::sample<float>(const Vec3f&) const;
template Vec3d VelocityGrid::sample<double>(const Vec3d&) const;
template void windForce<float>(const VelocityGrid&, double, const std::vector<Vec4f>&, std::vector<Vec3f>*);
template void windForce<double>(const VelocityGrid&, double, const std::vector<Vec4d>&, std::vector<Vec3d>*);

}  // namespace hairref
