#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "render/render.h"

namespace hairref {

std::string RenderParams::str() const {
  std::ostringstream os;
  const char* tr[] = {"opaque", "exact", "peel", "a2c"};
  os << width << "x" << height << " samples=" << samples << (ssaa > 1 ? " ssaa=" + std::to_string(ssaa) : "") << " transparency=" << tr[int(transparency)] << (hairGeometry == HairGeometry::kCurves ? " geometry=curves" : " geometry=ribbons");
  if (transparency != Transparency::kOpaque) os << " alpha=" << hairAlpha;
  if (transparency == Transparency::kPeel) os << " layers=" << peelLayers;
  os << " eye=(" << camera.eye.x << "," << camera.eye.y << ","
     << camera.eye.z << ") fov=" << camera.fovYDeg << " spec_power=" << shading.specPower << "/" << shading.specPower2
     << " shifts=" << shading.primaryShift << "/" << shading.secondaryShift << " " << shadow.str() << " isa=" << embreeIsa;
  return os.str();
}

std::string ShadowParams::str() const {
  std::ostringstream os;
  switch (method) {
    case ShadowMethod::kNone: return "shadows=none";
    case ShadowMethod::kPcf:
      os << "shadows=pcf map=" << mapSize << "^2 taps=" << pcfTaps << (weighted ? " weighted sigma=" : " binary") ;
      if (weighted) os << sigma;
      os << " bias=" << bias << (perVertex ? " per-vertex" : " per-pixel");
      return os.str();
    case ShadowMethod::kOsm:
      os << "shadows=osm map=" << mapSize << "^2 slices=" << osmSlices << " opacity=" << opacity << (excludeSelf ? " self-excluded" : "");
      return os.str();
    case ShadowMethod::kDom:
      os << "shadows=dom map=" << mapSize << "^2 layers=" << domLayers << " spacing=" << domSpacing << " opacity=" << opacity
         << (excludeSelf ? " self-excluded" : "");
      return os.str();
    case ShadowMethod::kTransmittance:
      os << "shadows=transmittance (ray traced) opacity=" << opacity << " offset=" << rayOffset << (perVertex ? " per-vertex" : " per-pixel");
      return os.str();
  }
  return "";
}

double ShadowMap::visibility(const Vec3d& p, const ShadowParams& sp) const {
  // Texel coordinates of p in the light's frame.
  Vec3d q = p - origin;
  double u = dot(q, du) / dot(du, du) - 0.5, v = dot(q, dv) / dot(dv, dv) - 0.5, d = dot(q, dir);
  const int k = std::max(1, int(std::lround(std::sqrt(double(sp.pcfTaps)))));
  const int i0 = int(std::lround(u)) - (k - 1) / 2, j0 = int(std::lround(v)) - (k - 1) / 2;
  double occl = 0;
  for (int b = 0; b < k; ++b)
    for (int a = 0; a < k; ++a) {
      int i = i0 + a, j = j0 + b;
      if (i < 0 || j < 0 || i >= size || j >= size) continue;  // outside the map: lit
      float z = depth[size_t(j) * size_t(size) + size_t(i)];
      double dd = d - double(z) - sp.bias;
      if (!(dd > 0)) continue;
      occl += sp.weighted ? 1.0 - std::exp(-sp.sigma * dd) : 1.0;
    }
  return 1.0 - occl / double(k * k);
}

double ShadowMap::opacityVisibility(const Vec3d& p, const ShadowParams& sp, bool hairPoint) const {
  Vec3d q = p - origin;
  int i = int(std::lround(dot(q, du) / dot(du, du) - 0.5)), j = int(std::lround(dot(q, dv) / dot(dv, dv) - 0.5));
  if (i < 0 || j < 0 || i >= size || j >= size) return 1.0;
  const double z = dot(q, dir);
  const size_t t = size_t(j) * size_t(size) + size_t(i);
  if (!meshDepth.empty() && z > double(meshDepth[t]) + sp.bias) return 0.0;
  const float* c = &counts[t * size_t(levels + 1)];
  // Boundaries b_0 .. b_levels; the count is interpolated linearly within a level.
  auto boundary = [&](int k) {
    return sp.method == ShadowMethod::kOsm ? double(sliceDepth[size_t(k)]) : double(firstDepth[t]) + k * sp.domSpacing;
  };
  if (sp.method == ShadowMethod::kDom && !std::isfinite(firstDepth[t])) return 1.0;
  double n, self;  // self: how much of a crossing at depth z the interpolated count holds
  if (z <= boundary(0)) {
    n = 0;
    self = 0;
  } else if (z >= boundary(levels)) {
    n = c[levels];
    self = 1;
  } else {
    int k = 0;
    while (k + 1 < levels && z > boundary(k + 1)) ++k;
    double f = (z - boundary(k)) / (boundary(k + 1) - boundary(k));
    n = c[k] + (c[k + 1] - c[k]) * f;
    self = f;
  }
  if (sp.excludeSelf && hairPoint) n = std::max(0.0, n - self);
  return std::pow(1.0 - sp.opacity, n);
}

const std::vector<std::array<int, 2>>& standardSamplePattern(int count) {
  static const std::vector<std::array<int, 2>> k1{{0, 0}};
  static const std::vector<std::array<int, 2>> k2{{4, 4}, {-4, -4}};
  static const std::vector<std::array<int, 2>> k4{{-2, -6}, {6, -2}, {-6, 2}, {2, 6}};
  static const std::vector<std::array<int, 2>> k8{{1, -3}, {-1, 3}, {5, 1}, {-3, -5}, {-5, 5}, {-7, -1}, {3, 7}, {7, -7}};
  static const std::vector<std::array<int, 2>> k16{{1, 1},   {-1, -3}, {-3, 2}, {4, -1}, {-5, -2}, {2, 5},
                                                   {5, 3},   {3, -5},  {-2, 6}, {0, -7}, {-4, -6}, {-6, 4},
                                                   {-8, 0},  {7, -4},  {6, 7},  {-7, -8}};
  static const std::vector<std::array<int, 2>> kNone;
  switch (count) {
    case 1: return k1;
    case 2: return k2;
    case 4: return k4;
    case 8: return k8;
    case 16: return k16;
    default: return kNone;
  }
}

Vec3d compositeFragments(std::vector<ShadedFragment>& f, int maxLayers, const Vec3d& background, double* coverage) {
  std::sort(f.begin(), f.end(), [](const ShadedFragment& a, const ShadedFragment& b) { return a.t != b.t ? a.t < b.t : a.key < b.key; });
  Vec3d c(0, 0, 0);
  double A = 0;
  int layers = 0;
  for (const auto& fr : f) {
    if (layers++ >= maxLayers || A >= 1.0) break;
    c += fr.color * ((1.0 - A) * fr.alpha);
    A += (1.0 - A) * fr.alpha;
  }
  if (coverage) *coverage = A;
  return c + background * (1.0 - A);
}

KajiyaKay kajiyaKay(const Vec3d& T, const Vec3d& L, const Vec3d& E, double p) {
  double tl = dot(T, L), te = dot(T, E);
  double sinTL = std::sqrt(std::max(0.0, 1.0 - tl * tl));
  double sinTE = std::sqrt(std::max(0.0, 1.0 - te * te));
  double base = tl * te + sinTL * sinTE;
  return {sinTL, base > 0.0 ? std::pow(base, p) : 0.0};
}

void expandRibbons(const std::vector<Vec4f>& pw, const std::vector<Vec4f>& tan, const std::vector<uint32_t>& off,
                   const Vec3d& eyeD, Ribbons* out) {
  Ribbons& r = *out;
  const Vec3f eye(eyeD);
  const size_t nStrands = off.size() - 1;
  const size_t segs = pw.size() - nStrands;
  r.vertices.resize(pw.size() * 2);
  r.triangles.resize(segs * 2);
  r.segmentVertex.resize(segs);
  std::vector<uint32_t> degen(nStrands, 0);
  // Strand s owns segments [off[s] - s, off[s+1] - s - 1): independent, so parallel (N4).
  parallelFor(nStrands, [&](size_t s) {
    for (uint32_t i = off[s]; i < off[s + 1]; ++i) {
      Vec3f p = pw[i].xyz(), t = tan[i].xyz();
      Vec3f side = cross(t, eye - p);
      float l = length(side);
      if (!(l > 0.0f)) { ++degen[s]; side = Vec3f(0, 0, 0); }
      else side = side / l;
      Vec3f h = side * (0.5f * pw[i].w);
      r.vertices[2 * i] = Vec4f(p - h, 0.0f);
      r.vertices[2 * i + 1] = Vec4f(p + h, 0.0f);
      if (i + 1 < off[s + 1]) {
        uint32_t a = 2 * i, seg = i - uint32_t(s);
        r.triangles[2 * seg] = {a, a + 1, a + 2};
        r.triangles[2 * seg + 1] = {a + 1, a + 3, a + 2};
        r.segmentVertex[seg] = i;
      }
    }
  });
  r.degenerate = 0;
  for (auto d : degen) r.degenerate += d;
}

TriMesh obstacleMesh(const Obstacle& o, int slices, int stacks) {
  TriMesh m;
  m.name = o.name;
  const double pi = 3.14159265358979323846;
  if (o.kind == Obstacle::Kind::kSphere) {
    for (int i = 0; i <= stacks; ++i) {
      double th = pi * i / stacks;
      for (int j = 0; j <= slices; ++j) {
        double ph = 2 * pi * j / slices;
        Vec3d q(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
        m.positions.push_back(Vec3f(o.toHair.transformPoint(q)));
      }
    }
    for (int i = 0; i < stacks; ++i)
      for (int j = 0; j < slices; ++j) {
        uint32_t a = uint32_t(i * (slices + 1) + j), b = a + 1, c = a + uint32_t(slices + 1), d = c + 1;
        m.triangles.push_back({a, c, b});
        m.triangles.push_back({b, c, d});
      }
  } else {
    for (int i = 0; i <= 1; ++i)
      for (int j = 0; j <= slices; ++j) {
        double ph = 2 * pi * j / slices;
        m.positions.push_back(Vec3f(o.toHair.transformPoint(Vec3d(std::cos(ph), i ? 0.5 : -0.5, std::sin(ph)))));
      }
    for (int j = 0; j < slices; ++j) {
      uint32_t a = uint32_t(j), b = a + 1, c = a + uint32_t(slices + 1), d = c + 1;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  }
  return m;
}

}  // namespace hairref
