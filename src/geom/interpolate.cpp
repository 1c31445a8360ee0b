#include "geom/interpolate.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "core/rng.h"
#include "sim/sim.h"

namespace hairref {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int kDeviationPoints = 7;
}  // namespace

std::string InterpolateParams::str() const {
  std::ostringstream os;
  os << "method=" << (method == InterpMethod::kClump ? "clump" : method == InterpMethod::kMulti ? "multi" : "both");
  if (method != InterpMethod::kMulti) os << " strands_per_guide=" << strandsPerGuide << " clump_width=" << clumpWidth;
  if (method != InterpMethod::kClump) os << " strands_per_triangle=" << strandsPerTriangle;
  os << " width=" << width << " tip_width=" << tipWidth << " width_jitter=" << widthJitter;
  if (curls) os << " curls=" << (curlTable ? "table" : "helix") << "(r=" << curlRadius << ",turns=" << curlTurns << ")";
  if (deviations) os << " deviations=" << deviationScale;
  if (densityMap) os << " density_map";
  if (thicknessMap) os << " thickness_map";
  if (lod) os << " lod(d0=" << lodDistance << ")";
  if (collisionFix) os << " collision_fix(blend=" << blendVertices << ")";
  os << " table=" << tableSize << " seed=" << seed;
  return os.str();
}

double lodFactor(double d0, double dist) { return std::pow(std::min(1.0, d0 / std::max(dist, 1e-9)), 1.2); }

Vec2f clumpOffset(uint64_t seed, uint32_t entry) {
  RngKey k{seed, entry, 0, Purpose::kClumpOffset};
  uint32_t draw = 0;
  for (int attempt = 0; attempt < 32; ++attempt) {
    Gaussian2 g = gaussianPair(k, draw);
    draw += g.drawsUsed;
    double x = 0.25 * g.x, y = 0.25 * g.y;
    if (x * x + y * y < 1.0) return {float(x), float(y)};
  }
  return {0.0f, 0.0f};  // (P(reject) ~ 1e-7 per try): deterministic fallback at the guide
}

AttributeTables buildAttributeTables(const InterpolateParams& p) {
  const uint32_t n = uint32_t(std::max(1, p.tableSize));
  AttributeTables t;
  t.clumpOffset.resize(n);
  t.barycentric.resize(n);
  t.widthScale.resize(n);
  t.curlPhase.resize(n);
  t.deviationSigma.resize(n);
  t.deviationRises.resize(n);
  t.deviationPoints.resize(size_t(n) * kDeviationPoints);
  t.keep.resize(n);
  for (uint32_t e = 0; e < n; ++e) {
    t.clumpOffset[e] = clumpOffset(p.seed, e);
    RngKey bk{p.seed, e, 0, Purpose::kBarycentric};
    float u = uniform01(bk, 0), v = uniform01(bk, 1);
    if (u + v > 1.0f) { u = 1.0f - u; v = 1.0f - v; }
    t.barycentric[e] = {u, v};
    t.widthScale[e] = float(1.0 + p.widthJitter * (2.0 * double(uniform01(RngKey{p.seed, e, 0, Purpose::kWidth}, 0)) - 1.0));
    RngKey dk{p.seed, e, 0, Purpose::kDeviation};
    t.curlPhase[e] = float(2.0 * kPi * double(uniform01(dk, 0)));
    float c = uniform01(dk, 1);
    t.deviationSigma[e] = c < 0.05f ? 1.2f : c < 0.20f ? 0.8f : c < 0.40f ? 0.12f : 0.0f;
    t.deviationRises[e] = (c >= 0.20f && c < 0.40f) ? 1 : 0;
    uint32_t draw = 2;
    for (int k = 0; k < kDeviationPoints; ++k) {
      Gaussian2 g = gaussianPair(dk, draw);
      draw += g.drawsUsed;
      t.deviationPoints[size_t(e) * kDeviationPoints + size_t(k)] = {float(g.x), float(g.y)};
    }
    t.keep[e] = uniform01(RngKey{p.seed, e, 1, Purpose::kWidth}, 0);
  }
  return t;
}

namespace {

// Uniform cubic B-spline through m control points (ends clamped by repetition) at s in [0, 1].
Vec2f bsplineProfile(const Vec2f* pts, int m, double s) {
  double x = s * (m - 1);
  int k = std::min(int(std::floor(x)), m - 2);
  double t = x - k;
  auto at = [&](int i) { return pts[std::clamp(i, 0, m - 1)]; };
  Vec2f q0 = at(k - 1), q1 = at(k), q2 = at(k + 1), q3 = at(k + 2);
  double b0 = (1 - t) * (1 - t) * (1 - t) / 6, b1 = (3 * t * t * t - 6 * t * t + 4) / 6, b2 = (-3 * t * t * t + 3 * t * t + 3 * t + 1) / 6,
         b3 = t * t * t / 6;
  return {float(((b0 * q0.x + b1 * q1.x) + b2 * q2.x) + b3 * q3.x), float(((b0 * q0.y + b1 * q1.y) + b2 * q2.y) + b3 * q3.y)};
}

template <class Real>
struct GuideSample {
  Vec3<Real> pos, tangent, y, z;
  Real L;
};

// Vertex v of M along a guide: the guide's own vertex v when it has M vertices, else the
// point at the same fraction v / (M - 1) of its vertices, interpolated linearly.
template <class Real>
GuideSample<Real> sampleGuide(const TessellatedGuides<Real>& g, uint32_t gi, uint32_t v, uint32_t M) {
  const uint32_t b = g.offsets[gi], m = g.offsets[gi + 1] - b;
  uint32_t i;
  Real t;
  if (m == M) {
    i = std::min(v, m - 2);
    t = v > m - 2 ? Real(1) : Real(0);
  } else {
    Real x = M > 1 ? Real(v) * Real(m - 1) / Real(M - 1) : Real(0);
    i = std::min(uint32_t(std::max(Real(0), std::floor(x))), m - 2);
    t = x - Real(i);
  }
  if (t == Real(1)) { ++i; t = Real(0); }
  const uint32_t a = b + i, c = a + 1;
  GuideSample<Real> r;
  if (t == Real(0) || a + 1 >= g.offsets[gi + 1]) {
    r.pos = g.pos[a].xyz(); r.tangent = g.tangent[a].xyz(); r.y = g.frameY[a].xyz(); r.z = g.frameZ[a].xyz(); r.L = g.pos[a].w;
    return r;
  }
  r.pos = lerp(g.pos[a].xyz(), g.pos[c].xyz(), t);
  r.tangent = normalize(lerp(g.tangent[a].xyz(), g.tangent[c].xyz(), t));
  Vec3<Real> y = lerp(g.frameY[a].xyz(), g.frameY[c].xyz(), t);
  r.y = normalize(y - r.tangent * dot(r.tangent, y));
  r.z = cross(r.tangent, r.y);
  r.L = g.pos[a].w + (g.pos[c].w - g.pos[a].w) * t;
  return r;
}

struct StrandPlan {
  uint32_t id;        // global candidate id (clump: g K + c; multi: clumps + t T + c)
  uint8_t multi;
  uint32_t guide[3];
  float w[3];
  uint32_t vertices;
  float widthScale;   // map thickness x LOD width scale
  Vec2f uv;
};

}  // namespace

template <class Real>
void interpolate(const InterpolateParams& p, const AttributeTables& T, const TessellatedGuides<Real>& g,
                 const std::vector<Vec2f>& rootUv, const std::vector<std::array<uint32_t, 3>>& tris,
                 const std::vector<Obstacle>& obstacles, InterpolatedStrands<Real>* outp, InterpolateDiagnostics* d) {
  InterpolatedStrands<Real>& out = *outp;
  InterpolateDiagnostics diag;
  const uint32_t nGuides = uint32_t(g.offsets.size() - 1);
  const uint32_t tableN = uint32_t(T.clumpOffset.size());
  // ---- LOD
  double f = 1.0;
  if (p.lod && nGuides > 0) {
    Vec3d c(0, 0, 0);
    for (uint32_t gi = 0; gi < nGuides; ++gi) c += Vec3d(g.pos[g.offsets[gi]].xyz());
    f = lodFactor(p.lodDistance, length(p.eye - c / double(nGuides)));
  }
  diag.lodFactor = f;
  const double lodWidth = 1.0 / std::max(0.1, f);
  auto vertsFor = [&](uint32_t m) { return f >= 1.0 ? m : std::max(2u, uint32_t(std::ceil(double(m - 1) * f)) + 1); };
  auto mapValue = [&](const Image8* img, int ch, Vec2f uv) { return img ? double(img->sample(uv.x, uv.y, ch)) : 1.0; };
  auto density = [&](Vec2f uv) {
    double full = mapValue(p.densityMap, p.densityChannel, uv);
    return p.lodDensityMap ? mapValue(p.lodDensityMap, p.densityChannel, uv) + (full - mapValue(p.lodDensityMap, p.densityChannel, uv)) * f : full;
  };
  auto thickness = [&](Vec2f uv) {
    double full = mapValue(p.thicknessMap, p.thicknessChannel, uv);
    return p.lodThicknessMap ? mapValue(p.lodThicknessMap, p.thicknessChannel, uv) + (full - mapValue(p.lodThicknessMap, p.thicknessChannel, uv)) * f : full;
  };
  // ---- plan: which strands exist, their guides and weights (serial, in id order)
  std::vector<StrandPlan> plan;
  const bool clump = p.method != InterpMethod::kMulti, multi = p.method != InterpMethod::kClump;
  const uint32_t K = uint32_t(std::max(0, p.strandsPerGuide)), TT = uint32_t(std::max(0, p.strandsPerTriangle));
  if (clump) {
    for (uint32_t gi = 0; gi < nGuides; ++gi) {
      Vec2f uv = gi < rootUv.size() ? rootUv[gi] : Vec2f{0.5f, 0.5f};
      double keepP = density(uv) * f;
      for (uint32_t c = 0; c < K; ++c) {
        uint32_t id = gi * K + c;
        if (double(T.keep[id % tableN]) >= keepP) { ++diag.dropped; continue; }
        float ws = float(thickness(uv) * lodWidth);
        plan.push_back({id, 0, {gi, gi, gi}, {1, 0, 0}, vertsFor(g.offsets[gi + 1] - g.offsets[gi]), ws, uv});
      }
    }
  }
  if (multi) {
    const uint32_t base = nGuides * K;
    for (uint32_t t = 0; t < tris.size(); ++t) {
      const auto& tri = tris[t];
      for (uint32_t c = 0; c < TT; ++c) {
        uint32_t id = base + t * TT + c;
        uint32_t e = id % tableN;
        float u = T.barycentric[e].x, v = T.barycentric[e].y;
        float w0 = 1.0f - u - v;
        Vec2f uv{0.5f, 0.5f};
        if (!rootUv.empty())
          uv = {w0 * rootUv[tri[0]].x + u * rootUv[tri[1]].x + v * rootUv[tri[2]].x,
                w0 * rootUv[tri[0]].y + u * rootUv[tri[1]].y + v * rootUv[tri[2]].y};
        if (double(T.keep[e]) >= density(uv) * f) { ++diag.dropped; continue; }
        uint32_t m = 0;
        for (uint32_t k = 0; k < 3; ++k) m = std::max(m, g.offsets[tri[k] + 1] - g.offsets[tri[k]]);
        float ws = float(thickness(uv) * lodWidth);
        plan.push_back({id, 1, {tri[0], tri[1], tri[2]}, {w0, u, v}, vertsFor(m), ws, uv});
      }
    }
  }
  // ---- storage
  const size_t ns = plan.size();
  out.offsets.resize(ns + 1);
  out.offsets[0] = 0;
  for (size_t s = 0; s < ns; ++s) out.offsets[s + 1] = out.offsets[s] + plan[s].vertices;
  const size_t nv = out.offsets.back();
  out.pos.resize(nv);
  out.tangent.resize(nv);
  out.attr.resize(nv);
  out.info.resize(ns);
  out.weights.resize(ns);
  out.firstCollision.assign(ns, 0xFFFFFFFFu);
  std::vector<const Obstacle*> interpObs;
  for (auto& o : obstacles)
    if (o.interpolationObstacle()) interpObs.push_back(&o);
  const bool anyObstacle = !interpObs.empty() || p.sdf;
  auto inside = [&](const Vec3d& x) {
    for (const Obstacle* ob : interpObs)
      if (ob->contains(x)) return true;
    return p.sdf && p.sdf->sample(p.hairToSdf.transformPoint(x), nullptr) < 0.0;
  };
  std::vector<uint32_t> penBefore(ns, 0), penAfter(ns, 0);
  const Real cw = Real(p.clumpWidth);
  parallelFor(ns, [&](size_t s) {
    const StrandPlan& sp = plan[s];
    const uint32_t e = uint32_t(int64_t(sp.id) + p.strandIndexOffset) % tableN;
    const Vec2f c = T.clumpOffset[e];
    const Real widthScale = Real(T.widthScale[e]) * Real(sp.widthScale);
    const uint32_t dom = sp.multi ? (sp.w[0] >= sp.w[1] && sp.w[0] >= sp.w[2] ? 0 : sp.w[1] >= sp.w[2] ? 1 : 2) : 0;
    out.info[s] = Vec4f(float(sp.multi), float(sp.guide[0]), float(sp.guide[1]), float(sp.guide[2]));
    out.weights[s] = Vec4f(sp.w[0], sp.w[1], sp.w[2], float(widthScale));
    const uint32_t o0 = out.offsets[s], M = sp.vertices;
    auto extraOffset = [&](Real L) {
      Vec2f off{0, 0};
      if (p.curls) {
        if (p.curlTable && p.curlPoints.size() >= 2) {
          Vec2f a = bsplineProfile(p.curlPoints.data(), int(p.curlPoints.size()), double(L));
          Vec2f a0 = bsplineProfile(p.curlPoints.data(), int(p.curlPoints.size()), 0.0);
          off.x += a.x - a0.x;
          off.y += a.y - a0.y;
        } else {
          double ph = double(T.curlPhase[e]), ang = 2 * kPi * p.curlTurns * double(L) + ph;
          off.x += float(p.curlRadius * (std::cos(ang) - std::cos(ph)));
          off.y += float(p.curlRadius * (std::sin(ang) - std::sin(ph)));
        }
      }
      if (p.deviations && T.deviationSigma[e] > 0) {
        const Vec2f* pts = &T.deviationPoints[size_t(e) * kDeviationPoints];
        Vec2f a = bsplineProfile(pts, kDeviationPoints, double(L)), a0 = bsplineProfile(pts, kDeviationPoints, 0.0);
        double sc = p.deviationScale * T.deviationSigma[e] * double(L) * (T.deviationRises[e] ? double(L) : 1.0);
        off.x += float((a.x - a0.x) * sc);
        off.y += float((a.y - a0.y) * sc);
      }
      return off;
    };
    auto clumpPoint = [&](const GuideSample<Real>& gs) {
      const Real r = cw * (Real(p.clumpRoot) * (Real(1) - gs.L) + Real(p.clumpTip) * gs.L);
      Vec2f x = extraOffset(gs.L);
      return gs.pos + gs.y * (r * Real(c.x) + Real(x.x)) + gs.z * (r * Real(c.y) + Real(x.y));
    };
    uint32_t firstHit = 0xFFFFFFFFu;
    for (uint32_t v = 0; v < M; ++v) {
      Vec3<Real> x, t;
      Real L;
      if (!sp.multi) {
        GuideSample<Real> gs = sampleGuide(g, sp.guide[0], v, M);
        x = clumpPoint(gs);
        t = gs.tangent;
        L = gs.L;
      } else {
        GuideSample<Real> gs[3] = {sampleGuide(g, sp.guide[0], v, M), sampleGuide(g, sp.guide[1], v, M), sampleGuide(g, sp.guide[2], v, M)};
        const Real w0 = Real(sp.w[0]), w1 = Real(sp.w[1]), w2 = Real(sp.w[2]);
        x = (gs[0].pos * w0 + gs[1].pos * w1) + gs[2].pos * w2;
        t = normalize((gs[0].tangent * w0 + gs[1].tangent * w1) + gs[2].tangent * w2);
        L = (gs[0].L * w0 + gs[1].L * w1) + gs[2].L * w2;
        Vec2f xo = extraOffset(L);
        x += gs[dom].y * Real(xo.x) + gs[dom].z * Real(xo.y);
        if (anyObstacle && firstHit == 0xFFFFFFFFu && inside(Vec3d(x))) firstHit = v;
      }
      const Real w = Real(p.width) * widthScale * ((Real(1) - L) + Real(p.tipWidth) * L);
      out.pos[o0 + v] = Vec4<Real>(x, w);
      out.tangent[o0 + v] = Vec4<Real>(t, Real(0));
      out.attr[o0 + v] = Vec4<Real>(Real(sp.id), Real(1), L, Real(sp.guide[dom]));
    }
    if (sp.multi && anyObstacle) {
      // Penetration before the fix, then the blend toward the dominant guide's clump strand.
      for (uint32_t v = 0; v < M; ++v) penBefore[s] += inside(Vec3d(out.pos[o0 + v].xyz()));
      out.firstCollision[s] = firstHit;
      if (p.collisionFix && firstHit != 0xFFFFFFFFu) {
        const Real B = Real(std::max(1, p.blendVertices));
        for (uint32_t v = 0; v < M; ++v) {
          Real w = std::clamp((Real(v) - Real(firstHit) + B) / B, Real(0), Real(1));
          if (w == Real(0)) continue;
          w = Real(std::sin((double(w) - 0.5) * kPi) / 2 + 0.5);
          GuideSample<Real> gs = sampleGuide(g, sp.guide[dom], v, M);
          Vec3<Real> cx = clumpPoint(gs);
          out.pos[o0 + v].setXyz(lerp(out.pos[o0 + v].xyz(), cx, w));
          out.tangent[o0 + v].setXyz(normalize(lerp(out.tangent[o0 + v].xyz(), gs.tangent, w)));
        }
      }
      for (uint32_t v = 0; v < M; ++v) penAfter[s] += inside(Vec3d(out.pos[o0 + v].xyz()));
    }
  });
  for (size_t s = 0; s < ns; ++s) {
    if (plan[s].multi) { ++diag.multiStrands; diag.multiVertices += plan[s].vertices; }
    else ++diag.clumpStrands;
    diag.penetratingBefore += penBefore[s];
    diag.penetratingAfter += penAfter[s];
  }
  if (d) *d = diag;
}

template <class Real>
void interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g, InterpolatedStrands<Real>* out) {
  InterpolateParams q = p;
  q.method = InterpMethod::kClump;
  interpolate(q, buildAttributeTables(q), g, {}, {}, {}, out, nullptr);
}

#define HAIRREF_INSTANTIATE(Real)                                                                                     \
  template void interpolate<Real>(const InterpolateParams&, const AttributeTables&, const TessellatedGuides<Real>&,   \
                                  const std::vector<Vec2f>&, const std::vector<std::array<uint32_t, 3>>&,            \
                                  const std::vector<Obstacle>&, InterpolatedStrands<Real>*, InterpolateDiagnostics*); \
  template void interpolateClump<Real>(const InterpolateParams&, const TessellatedGuides<Real>&, InterpolatedStrands<Real>*);
HAIRREF_INSTANTIATE(float)
HAIRREF_INSTANTIATE(double)
#undef HAIRREF_INSTANTIATE

}  // namespace hairref
