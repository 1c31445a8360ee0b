#include <algorithm>
#include <cmath>
#include <map>

#include "geom/geom.h"

namespace hairref {

namespace {
struct P2 { double x, y; };
// > 0 when d lies inside the circumcircle of the counter-clockwise triangle (a, b, c).
double inCircle(const P2& a, const P2& b, const P2& c, const P2& d) {
  double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y, cdx = c.x - d.x, cdy = c.y - d.y;
  double ad = adx * adx + ady * ady, bd = bdx * bdx + bdy * bdy, cd = cdx * cdx + cdy * cdy;
  return adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx);
}
double orient(const P2& a, const P2& b, const P2& c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }
}  // namespace

TriangulationResult delaunay2d(const std::vector<Vec2f>& in) {
  TriangulationResult res;
  std::vector<P2> pts;
  std::vector<uint32_t> ids;
  {
    std::map<std::pair<float, float>, uint32_t> seen;
    for (uint32_t i = 0; i < in.size(); ++i) {
      if (!seen.emplace(std::make_pair(in[i].x, in[i].y), i).second) { ++res.duplicatesSkipped; continue; }
      pts.push_back({double(in[i].x), double(in[i].y)});
      ids.push_back(i);
    }
  }
  if (pts.size() < 3) return res;
  double minx = pts[0].x, maxx = minx, miny = pts[0].y, maxy = miny;
  for (auto& p : pts) { minx = std::min(minx, p.x); maxx = std::max(maxx, p.x); miny = std::min(miny, p.y); maxy = std::max(maxy, p.y); }
  double span = std::max(maxx - minx, maxy - miny) * 20 + 1;
  double cx = 0.5 * (minx + maxx), cy = 0.5 * (miny + maxy);
  const uint32_t n = uint32_t(pts.size());
  pts.push_back({cx - span, cy - span});
  pts.push_back({cx + span, cy - span});
  pts.push_back({cx, cy + span});
  std::vector<std::array<uint32_t, 3>> tris{{n, n + 1, n + 2}};
  for (uint32_t i = 0; i < n; ++i) {
    std::vector<std::array<uint32_t, 3>> keep;
    std::map<std::pair<uint32_t, uint32_t>, int> edges;  // boundary of the cavity
    for (auto& t : tris) {
      if (inCircle(pts[t[0]], pts[t[1]], pts[t[2]], pts[i]) > 0) {
        for (int e = 0; e < 3; ++e) {
          uint32_t a = t[e], b = t[(e + 1) % 3];
          auto key = std::make_pair(std::min(a, b), std::max(a, b));
          edges[key] += 1;
        }
      } else {
        keep.push_back(t);
      }
    }
    // Re-create triangles from the cavity's boundary edges, counter-clockwise.
    for (auto& t : tris) {
      if (!(inCircle(pts[t[0]], pts[t[1]], pts[t[2]], pts[i]) > 0)) continue;
      for (int e = 0; e < 3; ++e) {
        uint32_t a = t[e], b = t[(e + 1) % 3];
        if (edges[std::make_pair(std::min(a, b), std::max(a, b))] == 1) keep.push_back({a, b, i});
      }
    }
    tris.swap(keep);
  }
  for (auto& t : tris) {
    if (t[0] >= n || t[1] >= n || t[2] >= n) continue;
    std::array<uint32_t, 3> r{ids[t[0]], ids[t[1]], ids[t[2]]};
    if (orient(pts[t[0]], pts[t[1]], pts[t[2]]) < 0) std::swap(r[1], r[2]);
    res.triangles.push_back(r);
  }
  std::sort(res.triangles.begin(), res.triangles.end());
  return res;
}

}  // namespace hairref
