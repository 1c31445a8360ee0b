#include "sim/grid.h"

namespace hairref {

GridFrame GridFrame::around(int n, const Vec3d& lo, const Vec3d& hi, double pad) {
  GridFrame g;
  g.n = n;
  Vec3d ext = hi - lo;
  double side = std::max({ext.x, ext.y, ext.z, 1e-6}) * (1.0 + 2.0 * pad);
  g.cell = side / n;
  Vec3d c = (lo + hi) * 0.5;
  g.origin = c - Vec3d(1, 1, 1) * (side * 0.5);
  return g;
}

}  // namespace hairref
