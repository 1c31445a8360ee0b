#include "sim/sim.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"

namespace hairref {

std::string IntegrateParams::str() const {
  std::ostringstream os;
  os << "dt=" << dt << " gravity=(" << gravity.x << "," << gravity.y << "," << gravity.z << ") damping=" << damping;
  return os.str();
}
std::string DistanceParams::str() const { return "order=even_odd iterations=" + std::to_string(iterations); }

template <class Real>
std::vector<Real> restLengths(const std::vector<Vec4f>& rp, const std::vector<uint32_t>& off) {
  std::vector<Real> r(rp.size(), Real(0));
  for (size_t s = 0; s + 1 < off.size(); ++s)
    for (uint32_t i = off[s]; i + 1 < off[s + 1]; ++i) r[i] = Real(length(Vec3d(rp[i + 1].xyz()) - Vec3d(rp[i].xyz())));
  return r;
}

template <class Real>
SimState<Real> initialState(const std::vector<Vec4f>& rp) {
  SimState<Real> s;
  s.pos.resize(rp.size());
  for (size_t i = 0; i < rp.size(); ++i) s.pos[i] = Vec4<Real>(rp[i]);
  s.prev = s.pos;
  return s;
}

template <class Real>
void applyHeadTransform(const Mat4& head, const std::vector<Vec4f>& rp, const std::vector<uint32_t>& off, SimState<Real>& s) {
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      if (isFree(rp[i].w)) continue;
      Vec3<Real> p = head.transformPoint(Vec3<Real>(rp[i].xyz()));
      s.pos[i].setXyz(p);
      s.prev[i].setXyz(p);
    }
  });
}

template <class Real>
void applyVerlet(const IntegrateParams& p, const std::vector<uint32_t>& off, SimState<Real>& s,
                 const std::vector<Vec3<Real>>* extra) {
  const Real keep = Real(1) - Real(p.damping);
  const Real dt2 = Real(p.dt) * Real(p.dt);
  const Vec3<Real> step = Vec3<Real>(p.gravity) * dt2;  // F dt^2, hoisted: the same for every vertex
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      if (!isFree(float(s.pos[i].w))) continue;
      Vec3<Real> x = s.pos[i].xyz(), xp = s.prev[i].xyz();
      Vec3<Real> xn = (x + (x - xp) * keep) + step;
      if (extra) xn += (*extra)[i] * dt2;
      s.prev[i].setXyz(x);
      s.pos[i].setXyz(xn);
    }
  });
}

template <class Real>
void solveDistanceBatch(int parity, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                        uint64_t* degenerate) {
  std::vector<uint32_t> degen(off.size() - 1, 0);
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st] + uint32_t(parity); i + 1 < off[st + 1]; i += 2) {
      Vec4<Real>& P = s.pos[i];
      Vec4<Real>& Q = s.pos[i + 1];
      bool fp = isFree(float(P.w)), fq = isFree(float(Q.w));
      if (!fp && !fq) continue;
      Vec3<Real> d = Q.xyz() - P.xyz();
      Real len = length(d);
      if (!(len > Real(1e-7))) ++degen[st];
      Vec3<Real> delta = d * (Real(1) - rest[i] / std::max(len, Real(1e-7)));
      if (fp && fq) {
        P.setXyz(P.xyz() + delta * Real(0.5));
        Q.setXyz(Q.xyz() - delta * Real(0.5));
      } else if (fp) {
        P.setXyz(P.xyz() + delta);
      } else {
        Q.setXyz(Q.xyz() - delta);
      }
    }
  });
  if (degenerate)
    for (uint32_t v : degen) *degenerate += v;
}

namespace {
// The obstacle transform in Real, applied as the GPU applies mul(float4(p, 1), M): each
// output is ((p.x m0j + p.y m1j) + p.z m2j) + m3j, in that order (rule N1).
template <class Real>
struct Affine {
  Real m[4][3];
  explicit Affine(const Mat4& a) {
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 3; ++j) m[i][j] = Real(a.m[i][j]);
  }
  Vec3<Real> point(const Vec3<Real>& p) const {
    Vec3<Real> r;
    for (int j = 0; j < 3; ++j) r[j] = ((p.x * m[0][j] + p.y * m[1][j]) + p.z * m[2][j]) + m[3][j];
    return r;
  }
  Vec3<Real> vector(const Vec3<Real>& v) const {
    Vec3<Real> r;
    for (int j = 0; j < 3; ++j) r[j] = (v.x * m[0][j] + v.y * m[1][j]) + v.z * m[2][j];
    return r;
  }
};

template <class Real>
struct ObstacleT {
  Obstacle::Kind kind;
  Affine<Real> toHair, toObject;
};

template <class Real>
std::vector<ObstacleT<Real>> convert(const std::vector<Obstacle>& obs) {
  std::vector<ObstacleT<Real>> r;
  for (auto& o : obs) r.push_back({o.kind, Affine<Real>(o.toHair), Affine<Real>(o.toObject)});
  return r;
}

// Object-space displacement that takes q out of the unit implicit, or false if outside.
// Sphere: a point at radius r < 1 moves by (1 - r) along the radius (the centre is pushed
// along +y and counted as degenerate). Cylinder (axis y in [-0.5, 0.5], radius 1): the
// shorter of the radial exit (1 - rho) and the axial exit (0.5 - |y|).
template <class Real>
bool exitDisplacement(Obstacle::Kind kind, const Vec3<Real>& q, Vec3<Real>* move, bool* degenerate) {
  if (kind == Obstacle::Kind::kSphere) {
    Real r2 = dot(q, q);
    if (!(r2 < Real(1))) return false;
    Real r = std::sqrt(r2);
    Vec3<Real> dir = r > Real(0) ? q / r : Vec3<Real>(0, 1, 0);
    *degenerate = !(r > Real(0));
    *move = dir * (Real(1) - r);
    return true;
  }
  Real rho2 = q.x * q.x + q.z * q.z;
  Real ay = std::abs(q.y);
  if (!(rho2 < Real(1)) || !(ay < Real(0.5))) return false;
  Real rho = std::sqrt(rho2);
  Real radial = Real(1) - rho, axial = Real(0.5) - ay;
  if (axial < radial) {
    *move = Vec3<Real>(0, q.y >= Real(0) ? axial : -axial, 0);
  } else {
    *degenerate = !(rho > Real(0));
    Vec3<Real> dir = rho > Real(0) ? Vec3<Real>(q.x / rho, 0, q.z / rho) : Vec3<Real>(1, 0, 0);
    *move = dir * radial;
  }
  return true;
}
}  // namespace

template <class Real>
void collideObstacles(const std::vector<Obstacle>& obsIn, const std::vector<uint32_t>& off, SimState<Real>& s,
                      uint64_t* resolved, uint64_t* degenerate) {
  const auto obs = convert<Real>(obsIn);
  std::vector<uint32_t> nres(off.size() - 1, 0), ndeg(off.size() - 1, 0);
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      if (!isFree(float(s.pos[i].w))) continue;
      Vec3<Real> p = s.pos[i].xyz();
      for (const auto& o : obs) {
        bool deg = false;
        Vec3<Real> move;
        if (exitDisplacement(o.kind, o.toObject.point(p), &move, &deg)) {
          p += o.toHair.vector(move);  // mapped back without translation
          ++nres[st];
        }
        if (deg) ++ndeg[st];
      }
      s.pos[i].setXyz(p);
    }
  });
  for (size_t st = 0; st < nres.size(); ++st) {
    if (resolved) *resolved += nres[st];
    if (degenerate) *degenerate += ndeg[st];
  }
}

template <class Real>
void solveConstraints(const DistanceParams& p, const std::vector<Real>& rest, const std::vector<Obstacle>* obs,
                      const std::vector<uint32_t>& off, SimState<Real>& s, SimDiagnostics* d) {
  for (int it = 0; it < p.iterations; ++it) {
    solveDistanceBatch(0, rest, off, s, &d->degenerate);
    solveDistanceBatch(1, rest, off, s, &d->degenerate);
    if (obs) collideObstacles(*obs, off, s, &d->collisionsResolved, &d->degenerate);
  }
}

template <class Real>
void measure(const std::vector<Real>& rest, const std::vector<Obstacle>* obs, const std::vector<uint32_t>& off,
             const SimState<Real>& s, SimDiagnostics* d) {
  // Sums in double, in vertex order (a serial, fixed-order reduction: rule N4).
  double sumSq = 0, maxE = 0, maxPen = 0;
  uint64_t segs = 0, pen = 0, bad = 0;
  for (size_t st = 0; st + 1 < off.size(); ++st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      Vec3d p(s.pos[i].xyz());
      if (!isFinite(p)) { ++bad; continue; }
      if (i + 1 < off[st + 1] && rest[i] > Real(0)) {
        double e = std::abs(length(Vec3d(s.pos[i + 1].xyz()) - p) - double(rest[i])) / double(rest[i]);
        if (std::isfinite(e)) { sumSq += e * e; maxE = std::max(maxE, e); }
        ++segs;
      }
      if (obs && isFree(float(s.pos[i].w))) {
        for (const Obstacle& o : *obs) {
          bool deg = false;
          Vec3d move;
          Vec3d q = o.toObject.transformPoint(p);
          if (exitDisplacement(o.kind, q, &move, &deg)) {
            double depth = length(o.toHair.transformVector(move));
            if (depth > 1e-6) {
              ++pen;
              maxPen = std::max(maxPen, depth);
            }
          }
        }
      }
    }
  }
  d->maxRelLengthError = maxE;
  d->rmsRelLengthError = segs ? std::sqrt(sumSq / double(segs)) : 0.0;
  d->maxPenetration = maxPen;
  d->penetratingVertices = pen;
  d->nonFinite = bad;
}

#define HAIRREF_INSTANTIATE(Real)                                                                                     \
  template std::vector<Real> restLengths<Real>(const std::vector<Vec4f>&, const std::vector<uint32_t>&);              \
  template SimState<Real> initialState<Real>(const std::vector<Vec4f>&);                                             \
  template void applyHeadTransform<Real>(const Mat4&, const std::vector<Vec4f>&, const std::vector<uint32_t>&,       \
                                         SimState<Real>&);                                                          \
  template void applyVerlet<Real>(const IntegrateParams&, const std::vector<uint32_t>&, SimState<Real>&,            \
                                  const std::vector<Vec3<Real>>*);                                                  \
  template void solveDistanceBatch<Real>(int, const std::vector<Real>&, const std::vector<uint32_t>&, SimState<Real>&, \
                                         uint64_t*);                                                                 \
  template void solveConstraints<Real>(const DistanceParams&, const std::vector<Real>&, const std::vector<Obstacle>*, \
                                       const std::vector<uint32_t>&, SimState<Real>&, SimDiagnostics*);             \
  template void collideObstacles<Real>(const std::vector<Obstacle>&, const std::vector<uint32_t>&, SimState<Real>&,  \
                                       uint64_t*, uint64_t*);                                                        \
  template void measure<Real>(const std::vector<Real>&, const std::vector<Obstacle>*, const std::vector<uint32_t>&,  \
                              const SimState<Real>&, SimDiagnostics*);
HAIRREF_INSTANTIATE(float)
HAIRREF_INSTANTIATE(double)
#undef HAIRREF_INSTANTIATE

}  // namespace hairref
