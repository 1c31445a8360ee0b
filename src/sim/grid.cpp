#include "sim/grid.h"

#include "core/parallel.h"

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

void markObstacleCells(const GridFrame& g, const Vec3d& shift, const std::vector<Obstacle>& obstacles,
                       std::vector<uint8_t>* inside) {
  const int n = g.n;
  for (const Obstacle& o : obstacles) {
    const Vec3d bc = o.boundCentre();
    const double br = o.boundRadius(), br2 = br * br;
    // Cell centres x_i = origin + shift + (i + 0.5) cell within br of bc: a box of cells,
    // widened by one cell on each side so that rounding never drops a cell that the exact
    // bound test below would keep.
    int lo[3], hi[3];
    bool empty = false;
    for (int a = 0; a < 3; ++a) {
      const double o0 = g.origin[a] + shift[a];
      lo[a] = int(std::max(-1.0, std::floor((bc[a] - br - o0) / g.cell - 0.5))) - 1;
      hi[a] = int(std::min(double(n), std::ceil((bc[a] + br - o0) / g.cell - 0.5))) + 1;
      lo[a] = std::max(lo[a], 0);
      hi[a] = std::min(hi[a], n - 1);
      if (!(lo[a] <= hi[a])) empty = true;
    }
    if (empty) continue;
    const int nj = hi[1] - lo[1] + 1, nk = hi[2] - lo[2] + 1;
    parallelFor(size_t(nj) * size_t(nk), [&](size_t line) {
      const int j = lo[1] + int(line % size_t(nj)), k = lo[2] + int(line / size_t(nj));
      for (int i = lo[0]; i <= hi[0]; ++i) {
        const Vec3d w = g.origin + shift + Vec3d(i + 0.5, j + 0.5, k + 0.5) * g.cell;
        const Vec3d dc = w - bc;
        if (dot(dc, dc) > br2) continue;
        if (o.contains(w)) (*inside)[g.index(i, j, k)] = 1;
      }
    }, 4);
  }
}

}  // namespace hairref
