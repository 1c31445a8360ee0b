#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "geom/geom.h"

namespace hairref {

std::string TessellateParams::str() const {
  std::ostringstream os;
  os << "basis=" << (basis == CurveBasis::kCatmullRom ? "catmull_rom" : basis == CurveBasis::kBSpline ? "bspline" : "linear");
  if (basis == CurveBasis::kCatmullRom) os << " alpha=" << alpha << (alpha == 0 ? " (uniform)" : alpha == 0.5 ? " (centripetal)" : alpha == 1 ? " (chordal)" : "");
  os << " segments=" << segments;
  return os.str();
}

namespace {

// Catmull-Rom with knot exponent alpha on (p1, p2) at local t in [0, 1] (Barry-Goldman).
// Returns false when a knot interval degenerates (coincident points with alpha > 0).
template <class Real>
bool catmullRomAlpha(const Vec3<Real>& p0, const Vec3<Real>& p1, const Vec3<Real>& p2, const Vec3<Real>& p3, Real alpha, Real t,
                     Vec3<Real>* pos, Vec3<Real>* deriv) {
  auto knot = [&](const Vec3<Real>& a, const Vec3<Real>& b) {
    Real d = length(b - a);
    return std::max(std::pow(d, alpha), Real(1e-12));
  };
  const Real t0 = 0, t1 = t0 + knot(p0, p1), t2 = t1 + knot(p1, p2), t3 = t2 + knot(p2, p3);
  const Real u = t1 + (t2 - t1) * t;
  const Vec3<Real> A1 = p0 * ((t1 - u) / (t1 - t0)) + p1 * ((u - t0) / (t1 - t0));
  const Vec3<Real> A2 = p1 * ((t2 - u) / (t2 - t1)) + p2 * ((u - t1) / (t2 - t1));
  const Vec3<Real> A3 = p2 * ((t3 - u) / (t3 - t2)) + p3 * ((u - t2) / (t3 - t2));
  const Vec3<Real> B1 = A1 * ((t2 - u) / (t2 - t0)) + A2 * ((u - t0) / (t2 - t0));
  const Vec3<Real> B2 = A2 * ((t3 - u) / (t3 - t1)) + A3 * ((u - t1) / (t3 - t1));
  if (pos) *pos = B1 * ((t2 - u) / (t2 - t1)) + B2 * ((u - t1) / (t2 - t1));
  if (deriv) {
    const Vec3<Real> dA1 = (p1 - p0) / (t1 - t0), dA2 = (p2 - p1) / (t2 - t1), dA3 = (p3 - p2) / (t3 - t2);
    const Vec3<Real> dB1 = (A2 - A1) / (t2 - t0) + dA1 * ((t2 - u) / (t2 - t0)) + dA2 * ((u - t0) / (t2 - t0));
    const Vec3<Real> dB2 = (A3 - A2) / (t3 - t1) + dA2 * ((t3 - u) / (t3 - t1)) + dA3 * ((u - t1) / (t3 - t1));
    const Vec3<Real> dC = (B2 - B1) / (t2 - t1) + dB1 * ((t2 - u) / (t2 - t1)) + dB2 * ((u - t1) / (t2 - t1));
    *deriv = dC * (t2 - t1);  // d/dt of the local parameter
  }
  return (t1 - t0) > Real(1e-12) && (t2 - t1) > Real(1e-12) && (t3 - t2) > Real(1e-12);
}

// Uniform cubic B-spline segment over control points q0..q3 at t in [0, 1].
template <class Real>
void bspline(const Vec3<Real>& q0, const Vec3<Real>& q1, const Vec3<Real>& q2, const Vec3<Real>& q3, Real t, Vec3<Real>* pos,
             Vec3<Real>* deriv) {
  const Real s = Real(1) - t, t2 = t * t, t3 = t2 * t;
  const Real sixth = Real(1) / Real(6);
  if (pos)
    *pos = (((q0 * (s * s * s) + q1 * ((Real(3) * t3 - Real(6) * t2) + Real(4))) + q2 * (((Real(-3) * t3 + Real(3) * t2) + Real(3) * t) + Real(1))) +
            q3 * t3) * sixth;
  if (deriv)
    *deriv = (((q0 * (Real(-3) * s * s) + q1 * (Real(9) * t2 - Real(12) * t)) + q2 * ((Real(-9) * t2 + Real(6) * t) + Real(3))) +
              q3 * (Real(3) * t2)) * sixth;
}

// One curve point of a guide with n control points at segment k, local t.
template <class Real, class CP>
bool curvePoint(const TessellateParams& p, CP&& cp, int n, int k, Real t, Vec3<Real>* x, Vec3<Real>* dx) {
  switch (p.basis) {
    case CurveBasis::kLinear:
      *x = cp(k) + (cp(k + 1) - cp(k)) * t;
      *dx = cp(k + 1) - cp(k);
      return true;
    case CurveBasis::kBSpline: {
      // Control polygon with each end duplicated once: Q = P0, P0, P1, ..., P(n-1), P(n-1).
      auto q = [&](int i) { return cp(std::clamp(i - 1, 0, n - 1)); };
      bspline(q(k), q(k + 1), q(k + 2), q(k + 3), t, x, dx);
      return true;
    }
    case CurveBasis::kCatmullRom:
    default:
      if (p.alpha == 0.0) {
        catmullRom(cp(k - 1), cp(k), cp(k + 1), cp(k + 2), t, x, dx);
        return true;
      }
      return catmullRomAlpha(cp(k - 1), cp(k), cp(k + 1), cp(k + 2), Real(p.alpha), t, x, dx);
  }
}

}  // namespace

void evaluateCurve(const TessellateParams& p, const std::vector<Vec3d>& ctrl, double u, Vec3d* pos, Vec3d* deriv) {
  const int n = int(ctrl.size());
  auto cp = [&](int i) -> Vec3d {
    if (i < 0) return ctrl[0] * 2.0 - ctrl[1];
    if (i >= n) return ctrl[size_t(n - 1)] * 2.0 - ctrl[size_t(n - 2)];
    return ctrl[size_t(i)];
  };
  int k = std::clamp(int(std::floor(u)), 0, n - 2);
  Vec3d x, dx;
  curvePoint(p, cp, n, k, u - k, &x, &dx);
  if (pos) *pos = x;
  if (deriv) *deriv = dx;
}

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
    const bool interpolating = p.basis != CurveBasis::kBSpline;
    for (uint32_t k = 0; k + 1 < cnt; ++k) {
      int last = (k + 2 == cnt) ? S : S - 1;  // the last guide segment also emits its end point
      for (int j = 0; j <= last; ++j) {
        Vec3<Real> x, dx;
        if (!curvePoint(p, cp, int(cnt), int(k), Real(j) / Real(S), &x, &dx)) ++degen[g];
        if (interpolating && j == 0) x = cp(int(k));  // knots exactly (the formula gives them up to rounding)
        if (interpolating && j == S) x = cp(int(k) + 1);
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
