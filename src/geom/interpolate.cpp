#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/parallel.h"
#include "core/rng.h"
#include "geom/geom.h"

namespace hairref {

std::string InterpolateParams::str() const {
  std::ostringstream os;
  os << "method=" << method << " strands_per_guide=" << strandsPerGuide << " clump_width=" << clumpWidth
     << " width=" << width << " tip_width=" << tipWidth << " width_jitter=" << widthJitter << " seed=" << seed;
  return os.str();
}

Vec2f clumpOffset(uint64_t seed, uint32_t strand) {
  RngKey k{seed, strand, 0, Purpose::kClumpOffset};
  uint32_t draw = 0;
  for (int attempt = 0; attempt < 32; ++attempt) {
    Gaussian2 g = gaussianPair(k, draw);
    draw += g.drawsUsed;
    double x = 0.25 * g.x, y = 0.25 * g.y;
    if (x * x + y * y < 1.0) return {float(x), float(y)};
  }
  return {0.0f, 0.0f};  // (P(reject) ~ 1e-7 per try): deterministic fallback at the guide
}

template <class Real>
void interpolateClump(const InterpolateParams& p, const TessellatedGuides<Real>& g, InterpolatedStrands<Real>* outp) {
  const uint32_t nGuides = uint32_t(g.offsets.size() - 1);
  const uint32_t K = uint32_t(std::max(1, p.strandsPerGuide));
  const uint32_t nStrands = nGuides * K;
  InterpolatedStrands<Real>& out = *outp;
  out.offsets.resize(nStrands + 1);
  out.offsets[0] = 0;
  for (uint32_t s = 0; s < nStrands; ++s) {
    uint32_t gi = s / K;
    out.offsets[s + 1] = out.offsets[s] + (g.offsets[gi + 1] - g.offsets[gi]);
  }
  const size_t n = out.offsets.back();
  out.pos.resize(n);
  out.tangent.resize(n);
  out.attr.resize(n);
  parallelFor(nStrands, [&](size_t s) {
    const uint32_t gi = uint32_t(s) / K;
    const Vec2f c = clumpOffset(p.seed, uint32_t(s));
    const Real u = Real(uniform01(RngKey{p.seed, uint32_t(s), 0, Purpose::kWidth}, 0));
    const Real widthScale = Real(1) + Real(p.widthJitter) * (Real(2) * u - Real(1));
    const Real cw = Real(p.clumpWidth);
    uint32_t o = out.offsets[s];
    for (uint32_t v = g.offsets[gi]; v < g.offsets[gi + 1]; ++v, ++o) {
      const Real L = g.pos[v].w;
      const Real r = cw * (Real(0.7) * (Real(1) - L) + Real(0.05) * L);
      Vec3<Real> off = g.frameY[v].xyz() * (r * Real(c.x)) + g.frameZ[v].xyz() * (r * Real(c.y));
      Vec3<Real> x = g.pos[v].xyz() + off;
      Real w = Real(p.width) * widthScale * ((Real(1) - L) + Real(p.tipWidth) * L);
      out.pos[o] = Vec4<Real>(x, w);
      out.tangent[o] = g.tangent[v];
      out.attr[o] = Vec4<Real>(Real(s), Real(1), L, Real(gi));
    }
  });
}

template void interpolateClump<float>(const InterpolateParams&, const TessellatedGuides<float>&, InterpolatedStrands<float>*);
template void interpolateClump<double>(const InterpolateParams&, const TessellatedGuides<double>&, InterpolatedStrands<double>*);

}  // namespace hairref
