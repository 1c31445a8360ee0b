#pragma once
// Wind, skeleton form: a coarse velocity grid (n^3 cells over the scene bounds) holding a
// uniform source velocity, sampled trilinearly at each free vertex; the force added to
// the Verlet step is velocity x strength. The semi-Lagrangian fluid (advection,
// impulses, pressure projection) of PIPELINE.md builds on this grid in the simulation
// issue. A uniform field is a fixed point of advection, so this is also its first test.
// Exists only when a scene names the wind effect (no grid is allocated otherwise).
#include <cstdint>
#include <vector>

#include "core/vec.h"

namespace hairref {

struct VelocityGrid {
  int n = 0;
  Vec3d origin{0, 0, 0};  // corner of cell (0,0,0), hair space
  double cell = 1.0;      // cell size
  std::vector<Vec3f> v;   // g_WindVelocity, x fastest: index (k * n + j) * n + i, values at cell centres

  static VelocityGrid uniform(int n, const Vec3d& lo, const Vec3d& hi, const Vec3d& velocity);
  uint64_t bytes() const { return v.size() * sizeof(Vec3f); }
  // Trilinear interpolation between cell centres, clamped at the border.
  template <class Real> Vec3<Real> sample(const Vec3<Real>& p) const;
};

// Per-vertex acceleration from the wind for free vertices (zero for pinned).
template <class Real>
void windForce(const VelocityGrid& g, double strength, const std::vector<Vec4<Real>>& pos, std::vector<Vec3<Real>>* accel);

}  // namespace hairref
