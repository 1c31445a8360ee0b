#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "geom/geom.h"

namespace hairref {

std::string TessellateParams::str() const { return "method=" + method + " segments=" + std::to_string(segments); }

template <class Real>
void catmullRom(const Vec3<Real>& p0, const Vec3<Real>& p1, const Vec3<Real>& p2, const Vec3<Real>& p3, Real t,
                Vec3<Real>* pos, Vec3<Real>* deriv) {
  // p(t) = 1/2 [2 p1 + (p2 - p0) t + (2 p0 - 5 p1 + 4 p2 - p3) t^2 + (3 p1 - p0 - 3 p2 + p3) t^3]
  const Real h = Real(0.5);
  Vec3<Real> a = p1 * Real(2);
  Vec3<Real> b = p2 - p0;
  Vec3<Real> c = ((p0 * Real(2) - p1 * Real(5)) + p2 * Real(4)) - p3;
  Vec3<Real> d = ((p1 * Real(3) - p0) - p2 * Real(3)) + p3;
  if (pos) *pos = (a + (b + (c + d * t) * t) * t) * h;
  if (deriv) *deriv = (b + (c * Real(2) + d * (Real(3) * t)) * t) * h;
}

template <class Real>
void tessellate(const TessellateParams& p, const std::vector<Vec4<Real>>& gp, const std::vector<uint32_t>& go,
                TessellatedGuides<Real>* outp, TessellateDiagnostics* diag) {
  const uint32_t nGuides = uint32_t(go.size() - 1);
  const int S = std::max(1, p.segments);
  TessellatedGuides<Real>& out = *outp;
  out.offsets.resize(go.size());
  out.offsets[0] = 0;
  for (uint32_t g = 0; g < nGuides; ++g) out.offsets[g + 1] = out.offsets[g] + (go[g + 1] - go[g] - 1) * S + 1;
  const size_t n = out.offsets.back();
  out.pos.resize(n);
  out.tangent.resize(n);
  out.frameY.resize(n);
  out.frameZ.resize(n);
  out.lengthToRoot.resize(n);
  std::vector<uint32_t> degen(nGuides, 0);
  parallelFor(nGuides, [&](size_t g) {
    const uint32_t b = go[g], cnt = go[g + 1] - go[g];
    auto cp = [&](int i) -> Vec3<Real> {
      if (i < 0) return gp[b].xyz() * Real(2) - gp[b + 1].xyz();
      if (i >= int(cnt)) return gp[b + cnt - 1].xyz() * Real(2) - gp[b + cnt - 2].xyz();
      return gp[b + uint32_t(i)].xyz();
    };
    uint32_t o = out.offsets[g];
    for (uint32_t k = 0; k + 1 < cnt; ++k) {
      Vec3<Real> p0 = cp(int(k) - 1), p1 = cp(int(k)), p2 = cp(int(k) + 1), p3 = cp(int(k) + 2);
      int last = (k + 2 == cnt) ? S : S - 1;  // the last guide segment also emits its end point
      for (int j = 0; j <= last; ++j) {
        Vec3<Real> x, dx;
        catmullRom(p0, p1, p2, p3, Real(j) / Real(S), &x, &dx);
        if (j == 0) x = p1;  // knots exactly (the formula gives p1 up to rounding)
        if (j == S) x = p2;
        Real l = length(dx);
        Vec3<Real> t = l > Real(0) ? dx / l : Vec3<Real>(0, -1, 0);
        if (!(l > Real(0))) ++degen[g];
        out.pos[o] = Vec4<Real>(x, Real(0));
        out.tangent[o] = Vec4<Real>(t, Real(0));
        ++o;
      }
    }
    // Length to root (running chord) and normalized L in w.
    const uint32_t b2 = out.offsets[g], e2 = out.offsets[g + 1];
    Real acc = 0;
    out.lengthToRoot[b2] = 0;
    for (uint32_t i = b2 + 1; i < e2; ++i) {
      acc += length(out.pos[i].xyz() - out.pos[i - 1].xyz());
      out.lengthToRoot[i] = acc;
    }
    for (uint32_t i = b2; i < e2; ++i) out.pos[i].w = acc > Real(0) ? out.lengthToRoot[i] / acc : Real(0);
    // Rotation-minimizing frames by double reflection, from a root frame built against
    // a fixed reference axis (hair-space x, or y when the tangent is nearly along x).
    Vec3<Real> t0 = out.tangent[b2].xyz();
    Vec3<Real> ref = std::abs(t0.x) < Real(0.9) ? Vec3<Real>(1, 0, 0) : Vec3<Real>(0, 1, 0);
    Vec3<Real> y = normalize(cross(cross(t0, ref), t0));
    out.frameY[b2] = Vec4<Real>(y, Real(0));
    out.frameZ[b2] = Vec4<Real>(cross(t0, y), Real(0));
    for (uint32_t i = b2 + 1; i < e2; ++i) {
      Vec3<Real> xi = out.pos[i - 1].xyz(), xj = out.pos[i].xyz();
      Vec3<Real> ti = out.tangent[i - 1].xyz(), tj = out.tangent[i].xyz();
      Vec3<Real> yi = out.frameY[i - 1].xyz();
      Vec3<Real> v1 = xj - xi;
      Real c1 = dot(v1, v1);
      Vec3<Real> yL = yi, tL = ti;
      if (c1 > Real(0)) {
        yL = yi - v1 * (Real(2) / c1 * dot(v1, yi));
        tL = ti - v1 * (Real(2) / c1 * dot(v1, ti));
      }
      Vec3<Real> v2 = tj - tL;
      Real c2 = dot(v2, v2);
      Vec3<Real> yj = c2 > Real(0) ? yL - v2 * (Real(2) / c2 * dot(v2, yL)) : yL;
      // Re-orthonormalize against rounding drift.
      yj = normalize(yj - tj * dot(tj, yj));
      out.frameY[i] = Vec4<Real>(yj, Real(0));
      out.frameZ[i] = Vec4<Real>(cross(tj, yj), Real(0));
    }
  });
  if (diag)
    for (auto v : degen) diag->degenerateTangents += v;
}

template void catmullRom<float>(const Vec3f&, const Vec3f&, const Vec3f&, const Vec3f&, float, Vec3f*, Vec3f*);
template void catmullRom<double>(const Vec3d&, const Vec3d&, const Vec3d&, const Vec3d&, double, Vec3d*, Vec3d*);
template void tessellate<float>(const TessellateParams&, const std::vector<Vec4f>&, const std::vector<uint32_t>&,
                                TessellatedGuides<float>*, TessellateDiagnostics*);
template void tessellate<double>(const TessellateParams&, const std::vector<Vec4d>&, const std::vector<uint32_t>&,
                                 TessellatedGuides<double>*, TessellateDiagnostics*);

}  // namespace hairref
