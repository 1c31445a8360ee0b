#include "sim/sim.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/parallel.h"

namespace hairref {

std::string IntegrateParams::str() const {
  std::ostringstream os;
  os << "dt=" << dt << " substeps=" << substeps << " gravity=(" << gravity.x << "," << gravity.y << "," << gravity.z
     << ") damping=" << damping << "+" << dampingPerStiffness << "k gravity_scale=" << gravityBase << "+"
     << gravityPerSoftness << "(1-k) wind_scale=" << windBase << "+" << windPerSoftness << "(1-k)";
  if (slowSpeed > 0) os << " slow<" << slowSpeed << ":k*" << slowStiffnessScale;
  if (std::isfinite(fastSpeed)) os << " fast>" << fastSpeed << ":F*" << fastForceScale;
  if (restPull > 0) os << " rest_pull=" << restPull << "k within " << restPullRange;
  return os.str();
}

const char* residualStopName(ResidualStop s) {
  switch (s) {
    case ResidualStop::kNone: return "none";
    case ResidualStop::kConverged: return "converged";
    case ResidualStop::kMaxIterations: return "max_iterations";
    case ResidualStop::kStalled: return "stalled";
  }
  return "?";
}

const char* distanceOrderName(DistanceOrder o) {
  switch (o) {
    case DistanceOrder::kEvenOdd: return "even_odd";
    case DistanceOrder::kGaussSeidel: return "gauss_seidel";
    case DistanceOrder::kJacobi: return "jacobi";
    case DistanceOrder::kXpbd: return "xpbd";
    case DistanceOrder::kOddEven: return "odd_even";
  }
  return "?";
}

std::string DistanceParams::str() const {
  std::ostringstream os;
  os << "order=" << distanceOrderName(order);
  if (tolerance > 0) os << " to_residual=" << tolerance << " max_iterations=" << maxIterations;
  else os << " iterations=" << iterations;
  if (order == DistanceOrder::kXpbd) os << " compliance=" << compliance;
  if (order == DistanceOrder::kJacobi) os << " relax=" << jacobiRelax;
  return os.str();
}

std::string ShapeParams::str() const {
  std::ostringstream os;
  os << "shape=" << (method == ShapeMethod::kNone ? "none" : method == ShapeMethod::kAngular ? "angular" : "sdk11_springs");
  if (method != ShapeMethod::kNone) os << " stiffness=" << stiffness << (scaleByVertexStiffness ? "*k" : "");
  return os.str();
}

template <class Real>
std::vector<Real> restLengths(const std::vector<Vec4f>& rp, const std::vector<uint32_t>& off) {
  std::vector<Real> r(rp.size(), Real(0));
  for (size_t s = 0; s + 1 < off.size(); ++s)
    for (uint32_t i = off[s]; i + 1 < off[s + 1]; ++i) r[i] = length(Vec3<Real>(rp[i + 1].xyz()) - Vec3<Real>(rp[i].xyz()));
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
void applyVerlet(const IntegrateParams& p, const std::vector<uint32_t>& off, SimState<Real>& s, const VerletInputs<Real>& in) {
  const Real dt2 = Real(p.dt) * Real(p.dt);
  const Vec3<Real> g(p.gravity);
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      if (!isFree(float(s.pos[i].w))) continue;
      Vec3<Real> x = s.pos[i].xyz(), xp = s.prev[i].xyz();
      Vec3<Real> v = x - xp;
      Real speed = length(v);
      Real k = in.stiffness ? (*in.stiffness)[i] : Real(0);
      if (speed < Real(p.slowSpeed)) k = std::min(Real(1), k * Real(p.slowStiffnessScale));
      const Real c = Real(p.damping) + Real(p.dampingPerStiffness) * k;
      Vec3<Real> F = g * (Real(p.gravityBase) + Real(p.gravityPerSoftness) * (Real(1) - k));
      if (in.windAccel) F += (*in.windAccel)[i] * (Real(p.windBase) + Real(p.windPerSoftness) * (Real(1) - k));
      if (in.extraAccel) F += (*in.extraAccel)[i];
      if (speed > Real(p.fastSpeed)) F = F * Real(p.fastForceScale);
      Vec3<Real> xn;
      if (p.fma) {
        for (int a = 0; a < 3; ++a) xn[a] = std::fma(v[a], Real(1) - c, x[a]) + F[a] * dt2;
      } else if (p.reassociate) {
        xn = x + (v * (Real(1) - c) + F * dt2);
      } else {
        xn = (x + v * (Real(1) - c)) + F * dt2;
      }
      if (in.restWorld && p.restPull > 0) {
        Vec3<Real> d = (*in.restWorld)[i].xyz() - xn;
        if (length(d) < Real(p.restPullRange)) xn += d * (Real(p.restPull) * k);
      }
      s.prev[i].setXyz(x);
      s.pos[i].setXyz(xn);
    }
  });
}

namespace {
// The SDK 11 distance correction of one pair; returns true when degenerate.
template <class Real>
inline bool distancePair(Vec4<Real>& P, Vec4<Real>& Q, Real restLen, bool approxRsqrt = false) {
  bool fp = isFree(float(P.w)), fq = isFree(float(Q.w));
  if (!fp && !fq) return false;
  Vec3<Real> d = Q.xyz() - P.xyz();
  Real len = length(d);
  if (approxRsqrt) {  // GPU rsqrt: relative error up to 2^-22 (about 2 ulps in float)
    Real d2 = dot(d, d);
    len = d2 > Real(0) ? d2 * (Real(1) / std::sqrt(d2) * (Real(1) + Real(2.384185791015625e-7))) : Real(0);
  }
  Vec3<Real> delta = d * (Real(1) - restLen / std::max(len, Real(1e-7)));
  if (fp && fq) {
    P.setXyz(P.xyz() + delta * Real(0.5));
    Q.setXyz(Q.xyz() - delta * Real(0.5));
  } else if (fp) {
    P.setXyz(P.xyz() + delta);
  } else {
    Q.setXyz(Q.xyz() - delta);
  }
  return !(len > Real(1e-7));
}

#if defined(__SSE2__)
// Lane by lane a where m is set, else b.
inline __m128 selectPs(__m128 m, __m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b)); }

// The lanes set in a 4-bit movemask (x86-64's baseline has no popcnt instruction).
inline uint32_t laneCount(int mask) {
  static constexpr uint8_t kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
  return kBits[mask & 15];
}

// Four constraints of one even/odd batch at once, one per SSE lane: the pairs (v[0], v[1]),
// (v[2], v[3]), (v[4], v[5]), (v[6], v[7]) with rest lengths rest[0], rest[2], rest[4],
// rest[6]. Lane by lane these are distancePair's float operations in its order (IEEE single
// precision, no contraction: rule N2), with its branches as masks: std::max(len, eps) is
// maxps(eps, len) (len when NaN, as std::max), a pinned end keeps its bits (a blend, not a
// multiply by zero), and delta * 1 is delta. So the batch's bits are the scalar loop's.
inline uint32_t distancePairs4(Vec4f* v, const float* rest) {
  float* f = &v[0].x;
  static_assert(sizeof(Vec4f) == 4 * sizeof(float));
  __m128 px = _mm_loadu_ps(f), py = _mm_loadu_ps(f + 8), pz = _mm_loadu_ps(f + 16), pw = _mm_loadu_ps(f + 24);
  __m128 qx = _mm_loadu_ps(f + 4), qy = _mm_loadu_ps(f + 12), qz = _mm_loadu_ps(f + 20), qw = _mm_loadu_ps(f + 28);
  _MM_TRANSPOSE4_PS(px, py, pz, pw);  // now components: px = the four P.x, ...
  _MM_TRANSPOSE4_PS(qx, qy, qz, qw);
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f), eps = _mm_set1_ps(1e-7f);
  const __m128 fp = _mm_cmpge_ps(pw, zero), fq = _mm_cmpge_ps(qw, zero);  // isFree: w >= 0
  const __m128 dx = _mm_sub_ps(qx, px), dy = _mm_sub_ps(qy, py), dz = _mm_sub_ps(qz, pz);
  const __m128 len = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz)));
  const __m128 r = _mm_setr_ps(rest[0], rest[2], rest[4], rest[6]);
  const __m128 k = _mm_sub_ps(one, _mm_div_ps(r, _mm_max_ps(eps, len)));
  const __m128 ex = _mm_mul_ps(dx, k), ey = _mm_mul_ps(dy, k), ez = _mm_mul_ps(dz, k);
  const __m128 cp = selectPs(fq, half, one), cq = selectPs(fp, half, one);  // both free: half each
  px = selectPs(fp, _mm_add_ps(px, _mm_mul_ps(ex, cp)), px);
  py = selectPs(fp, _mm_add_ps(py, _mm_mul_ps(ey, cp)), py);
  pz = selectPs(fp, _mm_add_ps(pz, _mm_mul_ps(ez, cp)), pz);
  qx = selectPs(fq, _mm_sub_ps(qx, _mm_mul_ps(ex, cq)), qx);
  qy = selectPs(fq, _mm_sub_ps(qy, _mm_mul_ps(ey, cq)), qy);
  qz = selectPs(fq, _mm_sub_ps(qz, _mm_mul_ps(ez, cq)), qz);
  _MM_TRANSPOSE4_PS(px, py, pz, pw);
  _MM_TRANSPOSE4_PS(qx, qy, qz, qw);
  _mm_storeu_ps(f, px); _mm_storeu_ps(f + 8, py); _mm_storeu_ps(f + 16, pz); _mm_storeu_ps(f + 24, pw);
  _mm_storeu_ps(f + 4, qx); _mm_storeu_ps(f + 12, qy); _mm_storeu_ps(f + 20, qz); _mm_storeu_ps(f + 28, qw);
  // Degenerate: a constraint with a free end whose length is not above eps.
  const __m128 degenerate = _mm_andnot_ps(_mm_cmpgt_ps(len, eps), _mm_or_ps(fp, fq));
  return laneCount(_mm_movemask_ps(degenerate));
}
#endif

template <class F>
void perStrandCount(size_t nStrands, uint64_t* total, F&& f) {
  std::vector<uint32_t> c(nStrands, 0);
  parallelFor(nStrands, [&](size_t st) { c[st] = f(st); });
  if (total)
    for (uint32_t v : c) *total += v;
}
}  // namespace

// Per-strand kernels: each public sub-stage is parallelFor over strands of its kernel;
// solveConstraints also runs all iterations of one strand inside one task (the same
// operations in the same order, so the same bits, with far fewer parallel regions).
template <class Real>
uint32_t distanceBatchStrand(size_t st, int parity, const std::vector<Real>& rest, const std::vector<uint32_t>& off,
                             SimState<Real>& s, bool approx = false) {
  uint32_t n = 0;
  uint32_t i = off[st] + uint32_t(parity);
#if defined(__SSE2__)
  if constexpr (std::is_same_v<Real, float>)
    if (!approx)
      for (; i + 7 < off[st + 1]; i += 8) n += distancePairs4(&s.pos[i], &rest[i]);
#endif
  for (; i + 1 < off[st + 1]; i += 2) n += distancePair(s.pos[i], s.pos[i + 1], rest[i], approx);
  return n;
}

template <class Real>
uint32_t gaussSeidelStrand(size_t st, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s) {
  uint32_t n = 0;
  for (uint32_t i = off[st]; i + 1 < off[st + 1]; ++i) n += distancePair(s.pos[i], s.pos[i + 1], rest[i]);
  return n;
}

template <class Real>
uint32_t jacobiStrand(size_t st, double relax, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                      std::vector<Vec3<Real>>& scratch) {
  uint32_t n = 0;
  const uint32_t b = off[st], e = off[st + 1];
  for (uint32_t i = b; i < e; ++i) scratch[i] = Vec3<Real>(0, 0, 0);
  for (uint32_t i = b; i + 1 < e; ++i) {
    Vec4<Real> P = s.pos[i], Q = s.pos[i + 1];
    n += distancePair(P, Q, rest[i]);  // on copies: every correction from the same state
    scratch[i] += P.xyz() - s.pos[i].xyz();
    scratch[i + 1] += Q.xyz() - s.pos[i + 1].xyz();
  }
  // End vertices are in one constraint, interior vertices in two.
  for (uint32_t i = b; i < e; ++i) {
    const Real count = (i == b || i + 1 == e) ? Real(1) : Real(2);
    if (isFree(float(s.pos[i].w))) s.pos[i].setXyz(s.pos[i].xyz() + scratch[i] * (Real(relax) / count));
  }
  return n;
}

template <class Real>
uint32_t xpbdStrand(size_t st, Real alphaTilde, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                    std::vector<Real>& lambda) {
  uint32_t n = 0;
  for (uint32_t i = off[st]; i + 1 < off[st + 1]; ++i) {
    Vec4<Real>& P = s.pos[i];
    Vec4<Real>& Q = s.pos[i + 1];
    Real wp = isFree(float(P.w)) ? Real(1) : Real(0), wq = isFree(float(Q.w)) ? Real(1) : Real(0);
    if (wp + wq == Real(0)) continue;
    Vec3<Real> d = Q.xyz() - P.xyz();
    Real len = length(d);
    if (!(len > Real(1e-7))) { ++n; continue; }
    Vec3<Real> nrm = d / len;
    Real C = len - rest[i];
    Real& lam = lambda[i];
    Real dl = (-C - alphaTilde * lam) / (wp + wq + alphaTilde);
    lam += dl;
    // grad_P C = -nrm, grad_Q C = +nrm
    P.setXyz(P.xyz() - nrm * (wp * dl));
    Q.setXyz(Q.xyz() + nrm * (wq * dl));
  }
  return n;
}

template <class Real>
void solveDistanceBatch(int parity, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                        uint64_t* degenerate) {
  perStrandCount(off.size() - 1, degenerate, [&](size_t st) { return distanceBatchStrand(st, parity, rest, off, s); });
}

template <class Real>
void solveDistanceGaussSeidel(const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                              uint64_t* degenerate) {
  perStrandCount(off.size() - 1, degenerate, [&](size_t st) { return gaussSeidelStrand(st, rest, off, s); });
}

template <class Real>
void solveDistanceJacobi(double relax, const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s,
                         std::vector<Vec3<Real>>* scratch, uint64_t* degenerate) {
  scratch->resize(s.pos.size());
  perStrandCount(off.size() - 1, degenerate, [&](size_t st) { return jacobiStrand(st, relax, rest, off, s, *scratch); });
}

template <class Real>
void solveDistanceXpbd(double compliance, double dt, const std::vector<Real>& rest, const std::vector<uint32_t>& off,
                       SimState<Real>& s, std::vector<Real>* lambda, uint64_t* degenerate) {
  const Real alphaTilde = Real(compliance) / (Real(dt) * Real(dt));
  perStrandCount(off.size() - 1, degenerate, [&](size_t st) { return xpbdStrand(st, alphaTilde, rest, off, s, *lambda); });
}

namespace {
// Parallel transport of a unit vector y from tangent a to tangent b (both unit): the
// minimal rotation taking a to b, applied to y (Rodrigues' formula, stable form).
template <class Real>
Vec3<Real> transport(const Vec3<Real>& y, const Vec3<Real>& a, const Vec3<Real>& b) {
  Real c = dot(a, b);
  Vec3<Real> axis = cross(a, b);
  if (c <= Real(-1) + Real(1e-6)) return y - a * (Real(2) * dot(a, y));  // reversed: reflect
  // R y = y c + (axis x y) + axis (axis . y) / (1 + c)
  return (y * c + cross(axis, y)) + axis * (dot(axis, y) / (Real(1) + c));
}

template <class Real>
Vec3<Real> orthoY(const Vec3<Real>& t, const Vec3<Real>& y) {
  Vec3<Real> r = y - t * dot(t, y);
  Real l = length(r);
  if (l > Real(1e-12)) return r / l;
  Vec3<Real> ref = std::abs(t.x) < Real(0.9) ? Vec3<Real>(1, 0, 0) : Vec3<Real>(0, 1, 0);
  return normalize(cross(cross(t, ref), t));
}
}  // namespace

template <class Real>
ShapeRest<Real> shapeRest(const std::vector<Vec4f>& rp, const std::vector<uint32_t>& off) {
  ShapeRest<Real> r;
  r.localDir.assign(rp.size(), Vec3<Real>(0, 0, 0));
  r.springRest.assign(rp.size(), Real(0));
  r.rootY.resize(off.size() - 1);
  for (size_t st = 0; st + 1 < off.size(); ++st) {
    const uint32_t b = off[st], e = off[st + 1];
    for (uint32_t i = b; i + 2 < e; ++i) r.springRest[i] = Real(length(Vec3d(rp[i + 2].xyz()) - Vec3d(rp[i].xyz())));
    // Frame carried along the rest strand: x = segment direction, y transported.
    Vec3<Real> t = normalize(Vec3<Real>(rp[b + 1].xyz()) - Vec3<Real>(rp[b].xyz()));
    Vec3<Real> y = orthoY(t, Vec3<Real>(1, 0, 0));
    r.rootY[st] = y;
    for (uint32_t i = b + 1; i + 1 < e; ++i) {
      Vec3<Real> d = normalize(Vec3<Real>(rp[i + 1].xyz()) - Vec3<Real>(rp[i].xyz()));
      Vec3<Real> z = cross(t, y);
      r.localDir[i] = Vec3<Real>(dot(d, t), dot(d, y), dot(d, z));  // in the parent segment's frame
      y = orthoY(d, transport(y, t, d));
      t = d;
    }
  }
  return r;
}

template <class Real>
void angularStrand(size_t st, const ShapeParams& p, const ShapeRest<Real>& r, const Mat4& head, const std::vector<Real>* stiffness,
                   const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s) {
  {
    const uint32_t b = off[st], e = off[st + 1];
    if (e - b < 3) return;
    Vec3<Real> t = normalize(s.pos[b + 1].xyz() - s.pos[b].xyz());
    Vec3<Real> y = orthoY(t, head.transformVector(r.rootY[st]));
    for (uint32_t i = b + 1; i + 1 < e; ++i) {
      Vec3<Real> z = cross(t, y);
      const Vec3<Real>& ld = r.localDir[i];
      Vec3<Real> target = s.pos[i].xyz() + ((t * ld.x + y * ld.y) + z * ld.z) * rest[i];
      Real k = Real(p.stiffness) * (p.scaleByVertexStiffness && stiffness ? (*stiffness)[i] : Real(1));
      // Equal and opposite when both are free (momentum preserving, as TressFX's local
      // shape constraints); a pinned parent leaves all of the move to the child.
      Vec3<Real> corr = (target - s.pos[i + 1].xyz()) * k;
      const bool childFree = isFree(float(s.pos[i + 1].w)), parentFree = isFree(float(s.pos[i].w));
      if (childFree && parentFree) {
        s.pos[i + 1].setXyz(s.pos[i + 1].xyz() + corr * Real(0.5));
        s.pos[i].setXyz(s.pos[i].xyz() - corr * Real(0.5));
      } else if (childFree) {
        s.pos[i + 1].setXyz(s.pos[i + 1].xyz() + corr);
      }
      Vec3<Real> d = s.pos[i + 1].xyz() - s.pos[i].xyz();
      Real l = length(d);
      if (!(l > Real(1e-12))) continue;  // keep the frame through a zero-length segment
      d = d / l;
      y = orthoY(d, transport(y, t, d));
      t = d;
    }
  }
}

template <class Real>
void solveAngular(const ShapeParams& p, const ShapeRest<Real>& r, const Mat4& head, const std::vector<Real>* stiffness,
                  const std::vector<Real>& rest, const std::vector<uint32_t>& off, SimState<Real>& s) {
  parallelFor(off.size() - 1, [&](size_t st) { angularStrand(st, p, r, head, stiffness, rest, off, s); });
}

template <class Real>
void springBatchStrand(size_t st, int batch, const ShapeParams& p, const ShapeRest<Real>& r, const std::vector<Real>* stiffness,
                       const std::vector<uint32_t>& off, SimState<Real>& s) {
  {
    const uint32_t b = off[st], e = off[st + 1];
    for (uint32_t g = b + uint32_t(2 * batch); g + 2 < e; g += 4) {
      for (uint32_t i = g; i < g + 2 && i + 2 < e; ++i) {
        Vec4<Real>& P = s.pos[i];
        Vec4<Real>& Q = s.pos[i + 2];
        Real k = Real(p.stiffness) * (p.scaleByVertexStiffness && stiffness ? (*stiffness)[i] : Real(1));
        Vec4<Real> P2 = P, Q2 = Q;
        distancePair(P2, Q2, r.springRest[i]);
        P.setXyz(P.xyz() + (P2.xyz() - P.xyz()) * k);
        Q.setXyz(Q.xyz() + (Q2.xyz() - Q.xyz()) * k);
      }
    }
  }
}

template <class Real>
void solveSdkSpringBatch(int batch, const ShapeParams& p, const ShapeRest<Real>& r, const std::vector<Real>* stiffness,
                         const std::vector<uint32_t>& off, SimState<Real>& s) {
  parallelFor(off.size() - 1, [&](size_t st) { springBatchStrand(st, batch, p, r, stiffness, off, s); });
}

template <class Real>
void updateFrames(double blend, const std::vector<uint32_t>& off, const SimState<Real>& s, std::vector<Vec4<Real>>* frames) {
  std::vector<Vec4<Real>>& F = *frames;
  const bool init = F.size() != 3 * s.pos.size();
  if (init) F.assign(3 * s.pos.size(), Vec4<Real>());
  parallelFor(off.size() - 1, [&](size_t st) {
    const uint32_t b = off[st], e = off[st + 1];
    Vec3<Real> parentX, parentY;
    for (uint32_t i = b; i < e; ++i) {
      uint32_t j = i + 1 < e ? i + 1 : i;
      uint32_t a = i + 1 < e ? i : i - 1;
      Vec3<Real> seg = normalize(s.pos[j].xyz() - s.pos[a].xyz());
      if (!(length(seg) > Real(0))) seg = i > b ? parentX : Vec3<Real>(0, -1, 0);
      Vec3<Real> xOld = init ? seg : F[3 * i].xyz();
      Vec3<Real> yOld = init ? orthoY(seg, Vec3<Real>(1, 0, 0)) : F[3 * i + 1].xyz();
      Vec3<Real> xNew = normalize(xOld + (seg - xOld) * Real(blend));
      Vec3<Real> yNew = i == b ? orthoY(xNew, transport(yOld, xOld, xNew)) : orthoY(xNew, transport(parentY, parentX, xNew));
      F[3 * i] = Vec4<Real>(xNew, Real(0));
      F[3 * i + 1] = Vec4<Real>(yNew, Real(0));
      F[3 * i + 2] = Vec4<Real>(cross(xNew, yNew), Real(0));
      parentX = xNew;
      parentY = yNew;
    }
  });
}

void SdfField::indexInterior() {
  for (int a = 0; a < 3; ++a) { negLo[a] = std::numeric_limits<int>::max(); negHi[a] = -1; }
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (phi[(size_t(k) * ny + j) * nx + i] < 0) {
          const int c[3] = {i, j, k};
          for (int a = 0; a < 3; ++a) { negLo[a] = std::min(negLo[a], c[a]); negHi[a] = std::max(negHi[a], c[a]); }
        }
  interiorIndexed = true;
}

bool SdfField::mayBeInside(const Vec3d& p) const {
  if (!interiorIndexed) return true;
  const int dims[3] = {nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    // The same corner index as sample(); its corners are i and i + 1 (clamped there).
    const double x = std::clamp((p[a] - origin[a]) / voxel, 0.0, double(dims[a] - 1));
    const int i = std::min(int(std::floor(x)), std::max(0, dims[a] - 2));
    if (i + 1 < negLo[a] || i > negHi[a]) return false;
  }
  return true;
}

void SdfField::interiorBounds(Vec3d* lo, Vec3d* hi) const {
  const double inf = std::numeric_limits<double>::infinity();
  const int dims[3] = {nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    (*lo)[a] = -inf;
    (*hi)[a] = inf;
    if (!interiorIndexed) continue;
    if (negHi[a] < negLo[a]) {  // no interior sample: nothing may be inside
      (*lo)[a] = inf;
      (*hi)[a] = -inf;
      continue;
    }
    // mayBeInside accepts the corner index i in [negLo - 1, negHi]: x >= negLo - 1 unless
    // that is the clamped edge 0, and x < negHi + 1 unless negHi reaches dims - 2.
    if (negLo[a] - 1 > 0) (*lo)[a] = origin[a] + (negLo[a] - 2) * voxel;
    if (negHi[a] < dims[a] - 2) (*hi)[a] = origin[a] + (negHi[a] + 2) * voxel;
  }
}

double SdfField::sample(const Vec3d& p, Vec3d* grad) const {
  double g[3];
  int i0[3];
  const int dims[3] = {nx, ny, nz};
  for (int a = 0; a < 3; ++a) {
    double x = (p[a] - origin[a]) / voxel;
    x = std::clamp(x, 0.0, double(dims[a] - 1));
    int i = std::min(int(std::floor(x)), std::max(0, dims[a] - 2));
    i0[a] = i;
    g[a] = x - i;
  }
  auto at = [&](int i, int j, int k) {
    i = std::min(i, nx - 1); j = std::min(j, ny - 1); k = std::min(k, nz - 1);
    return double(phi[(size_t(k) * ny + j) * nx + i]);
  };
  double c[2][2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) c[dz][dy][dx] = at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
  double fx = g[0], fy = g[1], fz = g[2];
  auto lerp1 = [](double a, double b, double t) { return a + (b - a) * t; };
  double c00 = lerp1(c[0][0][0], c[0][0][1], fx), c01 = lerp1(c[0][1][0], c[0][1][1], fx);
  double c10 = lerp1(c[1][0][0], c[1][0][1], fx), c11 = lerp1(c[1][1][0], c[1][1][1], fx);
  double c0 = lerp1(c00, c01, fy), c1 = lerp1(c10, c11, fy);
  double v = lerp1(c0, c1, fz);
  if (grad) {
    double gx = lerp1(lerp1(c[0][0][1] - c[0][0][0], c[0][1][1] - c[0][1][0], fy),
                      lerp1(c[1][0][1] - c[1][0][0], c[1][1][1] - c[1][1][0], fy), fz);
    double gy = lerp1(c01 - c00, c11 - c10, fz);
    double gz = c1 - c0;
    *grad = Vec3d(gx, gy, gz) / voxel;
  }
  return v;
}

SdfHairBox sdfHairBox(const ObstacleSet& set) {
  SdfHairBox b;  // unbounded
  if (!set.sdf) return b;
  Vec3d lo, hi;
  set.sdf->interiorBounds(&lo, &hi);
  if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z) {
    std::swap(b.lo, b.hi);  // empty
    return b;
  }
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(lo[a]) || !std::isfinite(hi[a])) return b;
  // The box is exact only where hairToSdf undoes sdfToHair as the affine maps that
  // transformPoint applies (it ignores the fourth column, so the composition here does too;
  // a head's LU inverse need not have that column exactly (0,0,0,1)): anything else (a
  // singular head, a non-finite one) keeps every vertex tested, as before the box.
  const Mat4 &S = set.sdfToHair, &H = set.hairToSdf;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) {
      double round = (S.m[i][0] * H.m[0][j] + S.m[i][1] * H.m[1][j]) + S.m[i][2] * H.m[2][j];
      if (i == 3) round += H.m[3][j];
      if (!(std::abs(round - (i == j ? 1.0 : 0.0)) < 1e-9)) return b;
    }
  Bounds3d box;
  for (int c = 0; c < 8; ++c)
    box.grow(set.sdfToHair.transformPoint(Vec3d(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z)));
  if (!isFinite(box.lo) || !isFinite(box.hi)) return b;
  b.lo = box.lo;
  b.hi = box.hi;
  return b;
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
  Real halfLength;
  Affine<Real> toHair, toObject;
  Vec3<Real> centre;  // bounding sphere (quick reject, exact test unchanged)
  Real radius2;
};

template <class Real>
std::vector<ObstacleT<Real>> convert(const ObstacleSet& set) {
  std::vector<ObstacleT<Real>> r;
  for (size_t i = 0; i < set.implicits.size(); ++i) {
    const Obstacle& o = set.implicits[i];
    if (o.noMove()) continue;
    std::pair<Vec3d, double> b = i < set.bounds.size() ? set.bounds[i] : std::make_pair(o.boundCentre(), o.boundRadius() * o.boundRadius());
    r.push_back({o.kind, Real(o.capsuleHalfLength), Affine<Real>(o.toHair), Affine<Real>(o.toObject), Vec3<Real>(b.first), Real(b.second)});
  }
  return r;
}

// Strand-level cull: the obstacles whose bounding sphere (centre, radius^2, from
// sphere(i)) meets the box [lo, hi], in order, into near[]. Returns their count, or 65
// when more than 64 do (then every obstacle is tested). A NaN or infinite distance counts
// as meeting. Skipping the others is exact only while the vertex is still in the box: a
// push can move it out (into an obstacle the cull skipped), so collideStrand tests every
// later obstacle once that happens.
template <class Real, class Sphere>
uint32_t obstaclesNearBox(const Vec3<Real>& lo, const Vec3<Real>& hi, uint32_t count, const Sphere& sphere, uint32_t near[64]) {
  uint32_t n = 0;
  for (uint32_t oi = 0; oi < count; ++oi) {
    const auto [c, r2] = sphere(oi);
    Real d2 = 0;
    for (int a = 0; a < 3; ++a) {
      const Real e = c[a] < lo[a] ? lo[a] - c[a] : (c[a] > hi[a] ? c[a] - hi[a] : Real(0));
      d2 += e * e;
    }
    if (!(d2 > r2) || !std::isfinite(d2)) {
      if (n == 64) return 65;
      near[n++] = oi;
    }
  }
  return n;
}

// Object-space displacement that takes q out of the unit implicit, or false if outside.
template <class Real>
bool exitDisplacement(Obstacle::Kind kind, Real halfLength, const Vec3<Real>& q, Vec3<Real>* move, bool* degenerate) {
  if (kind == Obstacle::Kind::kSphere || kind == Obstacle::Kind::kCapsule) {
    Vec3<Real> c(0, 0, 0);
    if (kind == Obstacle::Kind::kCapsule) c.y = std::clamp(q.y, -halfLength, halfLength);
    Vec3<Real> r3 = q - c;
    Real r2 = dot(r3, r3);
    if (!(r2 < Real(1))) return false;
    Real r = std::sqrt(r2);
    Vec3<Real> dir = r > Real(0) ? r3 / r : Vec3<Real>(0, 1, 0);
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

#if defined(__SSE2__)
// The four-lane implicit pass takes spheres and capsules (cylinders stay scalar) and at most
// 64 obstacles (the near list's mask).
bool lanesCollide(const std::vector<ObstacleT<float>>& obs) {
  if (obs.size() > 64) return false;
  for (const auto& o : obs)
    if (o.kind == Obstacle::Kind::kCylinder) return false;
  return true;
}

// Four consecutive vertices v[0..3] through the spheres and capsules, one per SSE lane:
// collideStrand's scalar loop lane by lane (the bounding-sphere test, Affine's point and
// vector in their order, exitDisplacement's sphere and capsule arithmetic, the push, the
// strand-box cull), its branches as masks. IEEE single precision in both and no
// contraction (rule N2), so the same bits; std::clamp is two selects, as its comparisons.
void implicits4(Vec4f* v, const std::vector<ObstacleT<float>>& obs, bool cullOn, uint64_t nearMask, float pushSign,
                const Vec3f& lo, const Vec3f& hi, uint32_t* nres, uint32_t* ndeg) {
  float* f = &v[0].x;
  __m128 px = _mm_loadu_ps(f), py = _mm_loadu_ps(f + 4), pz = _mm_loadu_ps(f + 8), pw = _mm_loadu_ps(f + 12);
  _MM_TRANSPOSE4_PS(px, py, pz, pw);
  auto set1 = [](float x) { return _mm_set1_ps(x); };
  const __m128 zero = _mm_setzero_ps(), one = set1(1.0f);
  const __m128 active = _mm_cmpge_ps(pw, zero);  // isFree
  __m128 culled = cullOn ? active : zero;        // lanes still inside the strand's box
  const __m128 blx = set1(lo.x), bly = set1(lo.y), blz = set1(lo.z), bhx = set1(hi.x), bhy = set1(hi.y), bhz = set1(hi.z);
  for (uint32_t oi = 0; oi < uint32_t(obs.size()); ++oi) {
    const auto& o = obs[oi];
    // Culled lanes test only the near obstacles; the others every obstacle.
    __m128 test = (nearMask >> oi) & 1 ? active : _mm_andnot_ps(culled, active);
    if (!_mm_movemask_ps(test)) continue;
    const __m128 dcx = _mm_sub_ps(px, set1(o.centre.x)), dcy = _mm_sub_ps(py, set1(o.centre.y)), dcz = _mm_sub_ps(pz, set1(o.centre.z));
    const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dcx, dcx), _mm_mul_ps(dcy, dcy)), _mm_mul_ps(dcz, dcz));
    test = _mm_andnot_ps(_mm_cmpgt_ps(d2, set1(o.radius2)), test);  // dot(dc, dc) > r^2: skipped
    if (!_mm_movemask_ps(test)) continue;
    const auto& M = o.toObject.m;
    auto point = [&](int j) {
      return _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(px, set1(M[0][j])), _mm_mul_ps(py, set1(M[1][j]))), _mm_mul_ps(pz, set1(M[2][j]))),
                        set1(M[3][j]));
    };
    const __m128 qx = point(0), qy = point(1), qz = point(2);
    __m128 cy = zero;
    if (o.kind == Obstacle::Kind::kCapsule) {
      const __m128 h = set1(o.halfLength), nh = set1(-o.halfLength);
      cy = selectPs(_mm_cmplt_ps(qy, nh), nh, qy);  // std::clamp(q.y, -h, h)
      cy = selectPs(_mm_cmplt_ps(h, cy), h, cy);
    }
    const __m128 rx = _mm_sub_ps(qx, zero), ry = _mm_sub_ps(qy, cy), rz = _mm_sub_ps(qz, zero);
    const __m128 r2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(rx, rx), _mm_mul_ps(ry, ry)), _mm_mul_ps(rz, rz));
    const __m128 inside = _mm_and_ps(test, _mm_cmplt_ps(r2, one));
    const int insideBits = _mm_movemask_ps(inside);
    if (!insideBits) continue;
    const __m128 r = _mm_sqrt_ps(r2);
    const __m128 positive = _mm_cmpgt_ps(r, zero);
    const __m128 dx = selectPs(positive, _mm_div_ps(rx, r), zero), dy = selectPs(positive, _mm_div_ps(ry, r), one),
                 dz = selectPs(positive, _mm_div_ps(rz, r), zero);
    const __m128 depth = _mm_sub_ps(one, r);
    const __m128 mx = _mm_mul_ps(dx, depth), my = _mm_mul_ps(dy, depth), mz = _mm_mul_ps(dz, depth);
    const auto& H = o.toHair.m;
    auto vec = [&](int j) {
      return _mm_mul_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(mx, set1(H[0][j])), _mm_mul_ps(my, set1(H[1][j]))), _mm_mul_ps(mz, set1(H[2][j]))),
                        set1(pushSign));
    };
    px = selectPs(inside, _mm_add_ps(px, vec(0)), px);
    py = selectPs(inside, _mm_add_ps(py, vec(1)), py);
    pz = selectPs(inside, _mm_add_ps(pz, vec(2)), pz);
    *nres += laneCount(insideBits);
    *ndeg += laneCount(_mm_movemask_ps(_mm_andnot_ps(positive, inside)));
    // A pushed lane stays culled only while inside the box.
    const __m128 inBox = _mm_and_ps(_mm_and_ps(_mm_and_ps(_mm_cmpge_ps(px, blx), _mm_cmple_ps(px, bhx)), _mm_and_ps(_mm_cmpge_ps(py, bly), _mm_cmple_ps(py, bhy))),
                                    _mm_and_ps(_mm_cmpge_ps(pz, blz), _mm_cmple_ps(pz, bhz)));
    culled = selectPs(inside, _mm_and_ps(culled, inBox), culled);
  }
  _MM_TRANSPOSE4_PS(px, py, pz, pw);
  _mm_storeu_ps(f, px); _mm_storeu_ps(f + 4, py); _mm_storeu_ps(f + 8, pz); _mm_storeu_ps(f + 12, pw);
}
#endif

template <class Real>
void collideStrand(size_t st, const std::vector<ObstacleT<Real>>& obs, const ObstacleSet& set, const SdfHairBox& sdfBox,
                   const std::vector<uint32_t>& off, SimState<Real>& s, uint32_t* nresOut, uint32_t* ndegOut) {
  uint32_t& nres = *nresOut;
  uint32_t& ndeg = *ndegOut;
  {
    // Strand-level cull: obstacles whose bounding sphere misses the strand's box are
    // skipped while the vertex stays in the box, where they cannot contain it; once a push
    // moves it out, every later obstacle is tested, as without the cull (so the cull never
    // changes a result; test Collide.CullKeepsAVertexPushedOutOfOneSphereIntoAnother).
    Vec3<Real> lo = s.pos[off[st]].xyz(), hi = lo;
    for (uint32_t i = off[st] + 1; i < off[st + 1]; ++i)
      for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], s.pos[i].xyz()[a]); hi[a] = std::max(hi[a], s.pos[i].xyz()[a]); }
    uint32_t near[64];
    const uint32_t nNear = obstaclesNearBox(lo, hi, uint32_t(obs.size()), [&](uint32_t oi) { return std::pair(obs[oi].centre, obs[oi].radius2); }, near);
    auto inBox = [&](const Vec3<Real>& p) {
      return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
    };
    auto implicits = [&](Vec3<Real>& p) {
      bool culled = nNear <= 64;  // false: every obstacle is tested
      uint32_t nextNear = 0;
      for (uint32_t oi = 0; oi < uint32_t(obs.size()); ++oi) {
        if (culled) {
          if (nextNear == nNear || near[nextNear] != oi) continue;
          ++nextNear;
        }
        const auto& o = obs[oi];
        Vec3<Real> dc = p - o.centre;
        if (dot(dc, dc) > o.radius2) continue;
        bool deg = false;
        Vec3<Real> move;
        if (exitDisplacement(o.kind, o.halfLength, o.toObject.point(p), &move, &deg)) {
          p += o.toHair.vector(move) * Real(set.pushSign);  // mapped back without translation
          ++nres;
          culled = culled && inBox(p);
        }
        if (deg) ++ndeg;
      }
    };
    auto meshSdf = [&](Vec3<Real>& p) {
      if (!set.sdf || !sdfBox.contains(Vec3d(p))) return;
      // The SDF is sampled in double (a dense reference field, not a GPU buffer).
      // Outside the interior's box nothing can collide; the gradient only where it will.
      Vec3d q = set.hairToSdf.transformPoint(Vec3d(p));
      Vec3d g;
      if (set.sdf->mayBeInside(q) && set.sdf->sample(q, nullptr) < 0) {
        const double phi = set.sdf->sample(q, &g);
        // Along the gradient by the depth; where the gradient vanishes (a point of the
        // medial axis, such as a sphere's centre) along +y, as the implicits push their
        // centre, and counted as degenerate (rule N6).
        const double gl = length(g);
        Vec3d dir(0, 1, 0);
        if (gl > 0)
          dir = g / gl;
        else
          ++ndeg;
        p = Vec3<Real>(Vec3d(p) + set.sdfToHair.transformVector(dir * -phi));
        ++nres;
      }
    };
    uint32_t i = off[st];
#if defined(__SSE2__)
    if constexpr (std::is_same_v<Real, float>) {
      // Four vertices at a time through the spheres and capsules (vertices are independent
      // in this pass), then each through the SDF, as one at a time does.
      if (lanesCollide(obs)) {
        uint64_t nearMask = 0;
        for (uint32_t k = 0; k < nNear && nNear <= 64; ++k) nearMask |= uint64_t(1) << near[k];
        for (; i + 4 <= off[st + 1]; i += 4) {
          implicits4(&s.pos[i], obs, nNear <= 64, nearMask, float(set.pushSign), lo, hi, &nres, &ndeg);
          if (set.sdf)
            for (uint32_t k = i; k < i + 4; ++k) {
              if (!isFree(float(s.pos[k].w))) continue;
              Vec3<Real> p = s.pos[k].xyz();
              meshSdf(p);
              s.pos[k].setXyz(p);
            }
        }
      }
    }
#endif
    for (; i < off[st + 1]; ++i) {
      if (!isFree(float(s.pos[i].w))) continue;
      Vec3<Real> p = s.pos[i].xyz();
      implicits(p);
      meshSdf(p);
      s.pos[i].setXyz(p);
    }
  }
}

template <class Real>
void collideObstacles(const ObstacleSet& set, const std::vector<uint32_t>& off, SimState<Real>& s, uint64_t* resolved,
                      uint64_t* degenerate) {
  const auto obs = convert<Real>(set);
  const SdfHairBox sdfBox = sdfHairBox(set);
  std::vector<uint32_t> nres(off.size() - 1, 0), ndeg(off.size() - 1, 0);
  parallelFor(off.size() - 1, [&](size_t st) { collideStrand(st, obs, set, sdfBox, off, s, &nres[st], &ndeg[st]); });
  for (size_t st = 0; st < nres.size(); ++st) {
    if (resolved) *resolved += nres[st];
    if (degenerate) *degenerate += ndeg[st];
  }
}

template <class Real>
void applyNoMove(const std::vector<Obstacle>& obs, double pull, const std::vector<Vec4<Real>>& restWorld,
                 const std::vector<uint32_t>& off, SimState<Real>& s) {
  std::vector<const Obstacle*> nm;
  for (auto& o : obs)
    if (o.noMove()) nm.push_back(&o);
  if (nm.empty()) return;
  parallelFor(off.size() - 1, [&](size_t st) {
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      if (!isFree(float(s.pos[i].w))) continue;
      for (const Obstacle* o : nm) {
        Vec3d q = o->toObject.transformPoint(Vec3d(s.pos[i].xyz()));
        if (!(dot(q, q) < 1.0)) continue;
        Vec3<Real> move = (restWorld[i].xyz() - s.pos[i].xyz()) * Real(pull);
        Real l = length(move);
        if (l > Real(1)) move = move / l;
        s.pos[i].setXyz(s.pos[i].xyz() + move);
      }
    }
  });
}

template <class Real>
void solveConstraints(const DistanceParams& p, const std::vector<Real>& rest, const ConstraintInputs<Real>& in,
                      const std::vector<uint32_t>& off, SimState<Real>& s, SimDiagnostics* d) {
  std::vector<Vec3<Real>> scratch;
  std::vector<Real> lambda;
  if (p.order == DistanceOrder::kXpbd) lambda.assign(s.pos.size(), Real(0));
  const bool toResidual = p.tolerance > 0;
  const int maxIt = toResidual ? p.maxIterations : p.iterations;
  const ShapeMethod shape = in.shape ? in.shape->method : ShapeMethod::kNone;
  const bool observing = in.observe && *in.observe;
  if (!toResidual && !observing) {
    // Fused: every iteration of one strand in one task (strands are independent).
    if (p.order == DistanceOrder::kJacobi) scratch.resize(s.pos.size());
    const Real alphaTilde = Real(p.compliance) / (Real(in.dt) * Real(in.dt));
    std::vector<ObstacleT<Real>> obs;
    SdfHairBox sdfBox;
    if (in.obstacles) {
      obs = convert<Real>(*in.obstacles);
      sdfBox = sdfHairBox(*in.obstacles);
    }
    const size_t ns = off.size() - 1;
    std::vector<uint32_t> degen(ns, 0), nres(ns, 0), ndeg(ns, 0);
    parallelFor(ns, [&](size_t st) {
      for (int k = 0; k < p.iterations; ++k) {
        switch (p.order) {
          case DistanceOrder::kEvenOdd:
          case DistanceOrder::kOddEven: {
            const int first = p.order == DistanceOrder::kEvenOdd ? 0 : 1;
            degen[st] += distanceBatchStrand(st, first, rest, off, s, p.approxRsqrt);
            degen[st] += distanceBatchStrand(st, 1 - first, rest, off, s, p.approxRsqrt);
            break;
          }
          case DistanceOrder::kGaussSeidel: degen[st] += gaussSeidelStrand(st, rest, off, s); break;
          case DistanceOrder::kJacobi: degen[st] += jacobiStrand(st, p.jacobiRelax, rest, off, s, scratch); break;
          case DistanceOrder::kXpbd: degen[st] += xpbdStrand(st, alphaTilde, rest, off, s, lambda); break;
        }
        if (shape == ShapeMethod::kAngular) {
          angularStrand(st, *in.shape, *in.shapeRest, in.head, in.stiffness, rest, off, s);
        } else if (shape == ShapeMethod::kSdk11Springs) {
          springBatchStrand(st, 0, *in.shape, *in.shapeRest, in.stiffness, off, s);
          springBatchStrand(st, 1, *in.shape, *in.shapeRest, in.stiffness, off, s);
        }
        if (in.obstacles) collideStrand(st, obs, *in.obstacles, sdfBox, off, s, &nres[st], &ndeg[st]);
      }
    }, 4);
    for (size_t st = 0; st < ns; ++st) {
      d->degenerate += degen[st] + ndeg[st];
      d->collisionsResolved += nres[st];
    }
    d->iterationsUsed = p.iterations;
    return;
  }
  auto observe = [&](int it, const char* what) {
    if (observing) (*in.observe)("iter" + std::to_string(it) + "." + what, s);
  };
  // Truth mode's stop: the combined residual, the largest relative length error or
  // penetration depth (relative to the mean rest segment) after an iteration, below the
  // tolerance. Where collisions fight the lengths no iteration gets there: every 64
  // iterations the residual's rate of decrease over the last 64 predicts how many more are
  // needed, and when that exceeds twice what max_iterations leaves (or the residual no
  // longer falls), the solve stops and says so (d->residualStop) instead of running on.
  double meanRest = 0;
  size_t restCount = 0;
  for (Real r : rest)
    if (r > Real(0)) { meanRest += double(r); ++restCount; }
  meanRest = restCount ? meanRest / double(restCount) : 1.0;
  auto combinedResidual = [&] {
    SimDiagnostics m;
    measure(rest, in.obstacles, off, s, &m);
    return std::max(m.maxRelLengthError, m.maxPenetration / meanRest);
  };
  constexpr int kWindow = 64;
  double windowStart = 0;
  int it = 0;
  if (toResidual) d->residualStop = ResidualStop::kMaxIterations;
  for (; it < maxIt; ++it) {
    switch (p.order) {
      case DistanceOrder::kEvenOdd:
      case DistanceOrder::kOddEven: {
        const int first = p.order == DistanceOrder::kEvenOdd ? 0 : 1;
        perStrandCount(off.size() - 1, &d->degenerate, [&](size_t st) { return distanceBatchStrand(st, first, rest, off, s, p.approxRsqrt); });
        observe(it, first == 0 ? "even" : "odd");
        perStrandCount(off.size() - 1, &d->degenerate, [&](size_t st) { return distanceBatchStrand(st, 1 - first, rest, off, s, p.approxRsqrt); });
        observe(it, first == 0 ? "odd" : "even");
        break;
      }
      case DistanceOrder::kGaussSeidel:
        solveDistanceGaussSeidel(rest, off, s, &d->degenerate);
        observe(it, "distance");
        break;
      case DistanceOrder::kJacobi:
        solveDistanceJacobi(p.jacobiRelax, rest, off, s, &scratch, &d->degenerate);
        observe(it, "distance");
        break;
      case DistanceOrder::kXpbd:
        solveDistanceXpbd(p.compliance, in.dt, rest, off, s, &lambda, &d->degenerate);
        observe(it, "distance");
        break;
    }
    if (shape == ShapeMethod::kAngular) {
      solveAngular(*in.shape, *in.shapeRest, in.head, in.stiffness, rest, off, s);
      observe(it, "shape");
    } else if (shape == ShapeMethod::kSdk11Springs) {
      solveSdkSpringBatch(0, *in.shape, *in.shapeRest, in.stiffness, off, s);
      solveSdkSpringBatch(1, *in.shape, *in.shapeRest, in.stiffness, off, s);
      observe(it, "shape");
    }
    if (in.obstacles) {
      collideObstacles(*in.obstacles, off, s, &d->collisionsResolved, &d->degenerate);
      observe(it, "collide");
    }
    if (toResidual) {
      const double r = combinedResidual();
      d->residual = r;
      if (r < p.tolerance) {
        d->residualStop = ResidualStop::kConverged;
        ++it;
        break;
      }
      if ((it + 1) % kWindow == 0) {
        if (it + 1 > kWindow) {
          const double rate = std::pow(r / windowStart, 1.0 / kWindow);  // per iteration
          const double needed = rate < 1 ? std::log(p.tolerance / r) / std::log(rate) : INFINITY;
          if (!(needed <= 2.0 * double(maxIt - it - 1))) {
            d->residualStop = ResidualStop::kStalled;
            ++it;
            break;
          }
        }
        windowStart = r;
      }
    }
  }
  d->iterationsUsed = it;
}

namespace {
double bendAngle(const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  Vec3d u = normalize(b - a), w = normalize(c - b);
  return std::atan2(length(cross(u, w)), dot(u, w));
}
}  // namespace

RestBends restBends(const std::vector<Vec4f>& rp, const std::vector<uint32_t>& off) {
  RestBends b;
  b.angle.assign(rp.size(), 0.0);
  for (size_t st = 0; st + 1 < off.size(); ++st)
    for (uint32_t i = off[st] + 1; i + 1 < off[st + 1]; ++i)
      b.angle[i] = bendAngle(Vec3d(rp[i - 1].xyz()), Vec3d(rp[i].xyz()), Vec3d(rp[i + 1].xyz()));
  b.cos.resize(rp.size());
  b.sin.resize(rp.size());
  for (size_t i = 0; i < rp.size(); ++i) {
    b.cos[i] = std::cos(b.angle[i]);
    b.sin[i] = std::sin(b.angle[i]);
  }
  return b;
}

namespace {
// One bend of a strand for the angle error: atan2's arguments (|u x w|, u . w) and c, the
// cosine of its error computed without the angle: cos(a - r) = (x cos r + y sin r) / |(x, y)|,
// where |(x, y)| = |u| |w| is 1 to a few ulps for unit directions u and w, so it is left
// out; NaN where a direction is zero (atan2(0, 0) is 0, whatever c would say).
struct Bend {
  double x, y, c;
  uint32_t i;
};
// The largest |atan2(y, x) - rest| over a strand's bends, bit for bit what evaluating every
// one gives, with atan2 only where it can matter. Both angles lie in [0, pi] (y >= 0), so
// the error does too, where the cosine falls: a smaller c is a larger error. The bend of the
// smallest c goes first; after it, a bend whose c exceeds the record's by more than kMargin
// has a true error below the record's by more than kMargin (|cos a - cos b| <= |a - b|),
// which is far above what c's rounding and the lengths of u and w (a few 1e-16) and atan2's and
// the subtraction's (about 1e-15 on [0, pi]) can bridge, so its error cannot raise the
// maximum and is not evaluated. A NaN c is never skipped.
double largestBendError(const std::vector<Bend>& bends, const std::vector<double>& rest) {
  constexpr double kMargin = 1e-12;
  size_t first = 0;
  for (size_t k = 1; k < bends.size(); ++k)
    if (bends[k].c < bends[first].c) first = k;
  double maxA = 0, cRecord = 1;  // no error yet: cos 0
  auto visit = [&](const Bend& b) {
    if (b.c > cRecord + kMargin) return;
    const double now = std::atan2(b.y, b.x);
    if (!std::isfinite(now)) return;
    const double e = std::abs(now - rest[b.i]);
    if (e > maxA) {
      maxA = e;
      cRecord = b.c;
    }
  };
  if (!bends.empty()) visit(bends[first]);
  for (size_t k = 0; k < bends.size(); ++k)
    if (k != first) visit(bends[k]);
  return maxA;
}
}  // namespace

template <class Real>
void measure(const std::vector<Real>& rest, const ObstacleSet* obs, const std::vector<uint32_t>& off, const SimState<Real>& s,
             SimDiagnostics* d, const RestBends* restBend, double dt) {
  // Per-strand partial results, then summed in strand order (a fixed-order reduction: N4).
  const size_t ns = off.size() - 1;
  struct Part { double sumSq = 0, maxE = 0, maxA = 0, maxPen = 0, ke = 0; uint64_t segs = 0, pen = 0, bad = 0; };
  std::vector<Part> parts(ns);
  std::vector<const Obstacle*> solidObs;
  std::vector<std::pair<Vec3d, double>> solidBound;
  if (obs)
    for (const Obstacle& o : obs->implicits)
      if (!o.noMove()) {
        solidObs.push_back(&o);
        solidBound.push_back({o.boundCentre(), o.boundRadius() * o.boundRadius()});
      }
  const SdfHairBox sdfBox = obs ? sdfHairBox(*obs) : SdfHairBox{};
  parallelFor(ns, [&](size_t st) {
    Part& pt = parts[st];
    // Only obstacles whose bounding sphere meets the strand's box are tested per vertex.
    uint32_t near[64], nNear = 0;
    if (!solidObs.empty()) {
      Bounds3d box;
      for (uint32_t i = off[st]; i < off[st + 1]; ++i) box.grow(Vec3d(s.pos[i].xyz()));
      nNear = obstaclesNearBox(box.lo, box.hi, uint32_t(solidObs.size()), [&](uint32_t oi) { return solidBound[oi]; }, near);
    }
    const uint32_t nTest = nNear > 64 ? uint32_t(solidObs.size()) : nNear;
    // Each segment's length and direction once, for the length error at its first vertex and
    // the bend angles at both of its vertices (the same expressions as bendAngle's).
    Vec3d unitBefore;
    bool unitBeforeOk = false;  // unitBefore has length 1 (to rounding), not 0
    bool haveBefore = false;  // the segment into vertex i has two finite ends
    thread_local std::vector<Bend> bends;  // this strand's, for largestBendError
    bends.clear();
    for (uint32_t i = off[st]; i < off[st + 1]; ++i) {
      Vec3d p(s.pos[i].xyz());
      if (!isFinite(p)) { ++pt.bad; continue; }  // haveBefore stays false: the previous vertex saw this one
      if (isFree(float(s.pos[i].w))) {
        Vec3d v = p - Vec3d(s.prev[i].xyz());
        if (isFinite(v)) pt.ke += 0.5 * dot(v, v) / (dt * dt);
      }
      // The bends beside a non-finite vertex are unknown: left out (not the angle of a zero
      // direction).
      const bool hasNext = i + 1 < off[st + 1] && isFinite(Vec3d(s.pos[i + 1].xyz()));
      Vec3d unitAfter;
      bool unitAfterOk = false;
      if (i + 1 < off[st + 1]) {
        const Vec3d seg = Vec3d(s.pos[i + 1].xyz()) - p;
        const double len = length(seg);
        unitAfter = len > 0 ? seg / len : Vec3d(0, 0, 0);  // normalize(seg)
        // 1 to rounding only where len and its square are normal (always, from float
        // positions; a double state can reach lengths whose square under- or overflows).
        unitAfterOk = len > 0x1p-500 && len < 0x1p500;
        if (rest[i] > Real(0)) {
          double e = std::abs(len - double(rest[i])) / double(rest[i]);
          if (std::isfinite(e)) { pt.sumSq += e * e; pt.maxE = std::max(pt.maxE, e); }
          ++pt.segs;
        }
      }
      if (restBend && haveBefore && hasNext) {
        const double y = length(cross(unitBefore, unitAfter)), x = dot(unitBefore, unitAfter);
        const double c = unitBeforeOk && unitAfterOk ? x * restBend->cos[i] + y * restBend->sin[i] : std::nan("");
        bends.push_back({x, y, c, i});
      }
      unitBefore = unitAfter;
      unitBeforeOk = unitAfterOk;
      haveBefore = hasNext;
      if (obs && isFree(float(s.pos[i].w))) {
        for (uint32_t q = 0; q < nTest; ++q) {
          const uint32_t oi = nNear > 64 ? q : near[q];
          const Obstacle& o = *solidObs[oi];
          Vec3d dc = p - solidBound[oi].first;
          if (dot(dc, dc) > solidBound[oi].second) continue;
          bool deg = false;
          Vec3d move;
          if (exitDisplacement(o.kind, o.capsuleHalfLength, o.toObject.transformPoint(p), &move, &deg)) {
            // Counted beyond rounding: deeper than 1e-5 of the implicit's own size.
            if (length(move) > 1e-5) { ++pt.pen; pt.maxPen = std::max(pt.maxPen, length(o.toHair.transformVector(move))); }
          }
        }
        if (obs->sdf && sdfBox.contains(p)) {
          const Vec3d q = obs->hairToSdf.transformPoint(p);
          const double phi = obs->sdf->mayBeInside(q) ? obs->sdf->sample(q, nullptr) : 0.0;
          if (phi < -1e-6) { ++pt.pen; pt.maxPen = std::max(pt.maxPen, -phi); }
        }
      }
    }
    if (restBend) pt.maxA = largestBendError(bends, restBend->angle);
  }, 4);
  Part t;
  for (auto& pt : parts) {
    t.sumSq += pt.sumSq; t.maxE = std::max(t.maxE, pt.maxE); t.maxA = std::max(t.maxA, pt.maxA);
    t.maxPen = std::max(t.maxPen, pt.maxPen); t.ke += pt.ke; t.segs += pt.segs; t.pen += pt.pen; t.bad += pt.bad;
  }
  d->maxRelLengthError = t.maxE;
  d->rmsRelLengthError = t.segs ? std::sqrt(t.sumSq / double(t.segs)) : 0.0;
  d->maxAngleError = t.maxA;
  d->maxPenetration = t.maxPen;
  d->penetratingVertices = t.pen;
  d->nonFinite = t.bad;
  d->kineticEnergy = t.ke;
}

#define HAIRREF_INSTANTIATE(Real)                                                                                       \
  template std::vector<Real> restLengths<Real>(const std::vector<Vec4f>&, const std::vector<uint32_t>&);                \
  template SimState<Real> initialState<Real>(const std::vector<Vec4f>&);                                               \
  template void applyHeadTransform<Real>(const Mat4&, const std::vector<Vec4f>&, const std::vector<uint32_t>&,         \
                                         SimState<Real>&);                                                            \
  template void applyVerlet<Real>(const IntegrateParams&, const std::vector<uint32_t>&, SimState<Real>&,              \
                                  const VerletInputs<Real>&);                                                         \
  template void solveDistanceBatch<Real>(int, const std::vector<Real>&, const std::vector<uint32_t>&, SimState<Real>&, \
                                         uint64_t*);                                                                   \
  template void solveDistanceGaussSeidel<Real>(const std::vector<Real>&, const std::vector<uint32_t>&, SimState<Real>&, \
                                               uint64_t*);                                                             \
  template void solveDistanceJacobi<Real>(double, const std::vector<Real>&, const std::vector<uint32_t>&,              \
                                          SimState<Real>&, std::vector<Vec3<Real>>*, uint64_t*);                       \
  template void solveDistanceXpbd<Real>(double, double, const std::vector<Real>&, const std::vector<uint32_t>&,        \
                                        SimState<Real>&, std::vector<Real>*, uint64_t*);                               \
  template ShapeRest<Real> shapeRest<Real>(const std::vector<Vec4f>&, const std::vector<uint32_t>&);                   \
  template void solveAngular<Real>(const ShapeParams&, const ShapeRest<Real>&, const Mat4&, const std::vector<Real>*,  \
                                   const std::vector<Real>&, const std::vector<uint32_t>&, SimState<Real>&);           \
  template void solveSdkSpringBatch<Real>(int, const ShapeParams&, const ShapeRest<Real>&, const std::vector<Real>*,   \
                                          const std::vector<uint32_t>&, SimState<Real>&);                              \
  template void updateFrames<Real>(double, const std::vector<uint32_t>&, const SimState<Real>&,                        \
                                   std::vector<Vec4<Real>>*);                                                          \
  template void collideObstacles<Real>(const ObstacleSet&, const std::vector<uint32_t>&, SimState<Real>&, uint64_t*,   \
                                       uint64_t*);                                                                     \
  template void applyNoMove<Real>(const std::vector<Obstacle>&, double, const std::vector<Vec4<Real>>&,                \
                                  const std::vector<uint32_t>&, SimState<Real>&);                                      \
  template void solveConstraints<Real>(const DistanceParams&, const std::vector<Real>&, const ConstraintInputs<Real>&,  \
                                       const std::vector<uint32_t>&, SimState<Real>&, SimDiagnostics*);               \
  template void measure<Real>(const std::vector<Real>&, const ObstacleSet*, const std::vector<uint32_t>&,              \
                              const SimState<Real>&, SimDiagnostics*, const RestBends*, double);
HAIRREF_INSTANTIATE(float)
HAIRREF_INSTANTIATE(double)
#undef HAIRREF_INSTANTIATE

}  // namespace hairref
