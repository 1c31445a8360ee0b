#include "geom/sdk11_tessellate.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace hairref::sdk11 {

namespace {

// basisMatrix, row by row (Hair.fx); 1/6 etc. rounded to float as the literals are.
const Float4x4 kBasis{{{{-1 / 6.0f, 3 / 6.0f, -3 / 6.0f, 1 / 6.0f},
                        {3 / 6.0f, -6 / 6.0f, 3 / 6.0f, 0.0f},
                        {-3 / 6.0f, 0.0f, 3 / 6.0f, 0.0f},
                        {1 / 6.0f, 4 / 6.0f, 1 / 6.0f, 0.0f}}}};

// mul(float3(u * u, u, 1), basisMatrixQuadratic): rows (0.5, -1, 0.5), (-1, 1, 0),
// (0.5, 0.5, 0), in mul's order (the constant row first). Every product is exact for u
// in {0, 0.5, 1}.
Vec3f quadraticBasis(float u) {
  const float t0 = u * u, t1 = u;
  return {(0.5f + t1 * -1.0f) + t0 * 0.5f, (0.5f + t1 * 1.0f) + t0 * -1.0f, (0.0f + t1 * 0.0f) + t0 * 0.5f};
}

}  // namespace

std::array<float, 4> bsplineBasis(float u) {
  const Vec4f b = mulPoint4(Vec3f((u * u) * u, u * u, u), kBasis);
  return {b.x, b.y, b.z, b.w};
}

ControlWindow controlWindow(const HairAdjacencyVertex& v) {
  if (v.u < 0.0f) return {v.controlVertexIndex, v.u + 2.0f, -1};
  if (v.u > 1.0f) return {v.controlVertexIndex, v.u - 2.0f, +1};
  return {v.controlVertexIndex, v.u, 0};
}

TessellationInput createTessellationInput(const HairAsset& a) {
  TessellationInput in;
  const uint32_t ns = a.strandCount();
  in.g_tessellatedMasterStrandRootIndex.resize(ns);
  in.g_Lengths.resize(ns);
  in.g_LengthsToRoots.assign(a.vertexCount(), 0.0f);
  int32_t end = 0;
  for (uint32_t s = 0; s < ns; ++s) {
    const uint32_t r = a.strandOffsets[s], e = a.strandOffsets[s + 1], n = e - r;
    if (n < 3)
      throw Error(cat("sdk11 tessellation: guide ", s, " has ", n, " vertices; the SDK's B-spline windows need at least 3"));
    // LoadHairFile.cpp: segments = n - 3 + 2, NUM_TESSELLATION_SEGMENTS per segment plus the end vertex.
    const uint32_t lengthStrand = uint32_t(kNumTessellationSegments) * (n - 1) + 1;
    end += int32_t(lengthStrand);
    in.g_tessellatedMasterStrandRootIndex[s] = end;
    in.g_TessellatedMasterStrandLengthMax = std::max(in.g_TessellatedMasterStrandLengthMax, lengthStrand);
    // CreateMasterStrandTesselatedInputVB: first segment (cvi = r, u - 2), middle
    // segments (cvi = v), last (cvi = e - 4, u + 2), then the end vertex (e - 4, 3).
    for (uint32_t seg = 0; seg + 1 < n; ++seg) {  // n - 1 segments
      for (int i = 0; i < kNumTessellationSegments; ++i) {
        const float u = float(i) / float(kNumTessellationSegments);
        if (seg == 0) in.g_TessellatedMasterStrandVBInitial.push_back({r, u - 2.0f});
        else if (seg == n - 2) in.g_TessellatedMasterStrandVBInitial.push_back({e - 4, u + 2.0f});
        else in.g_TessellatedMasterStrandVBInitial.push_back({r + seg - 1, u});
      }
    }
    in.g_TessellatedMasterStrandVBInitial.push_back({e - 4, 3.0f});  // e - 4 wraps for n = 3 at s = 0;
                                                                      // the window's + 1 brings it back
    // Lengths to root (CreateMasterStrandSpringLengthVBs): running float sum, then / total.
    float hairLength = 0.0f;
    for (uint32_t v = r + 1; v < e; ++v) {
      const Vec3f d = a.positions[v].xyz() - a.positions[v - 1].xyz();
      hairLength += std::sqrt((d.x * d.x + d.y * d.y) + d.z * d.z);
      in.g_LengthsToRoots[v] = hairLength;
    }
    for (uint32_t v = r; v < e; ++v) in.g_LengthsToRoots[v] /= hairLength;
    in.g_Lengths[s] = hairLength;
    in.g_maxHairLength = std::max(in.g_maxHairLength, hairLength);
  }
  return in;
}

void gramSchmidtOrthoNormalize(const Vec3f& x, Vec3f& y, Vec3f& z) {
  y = y - x * dot(x, y);
  y = normalize3(y);
  z = (z - x * dot(x, z)) - y * dot(y, z);
  z = normalize3(z);
}

namespace {

// The four control values of a window: C0..C3 = src[first + c], with the repeated end.
template <class T, class Load>
std::array<T, 4> window(const ControlWindow& w, const Load& load) {
  if (w.repeat < 0) {
    const T c1 = load(w.first);
    return {c1, c1, load(w.first + 1), load(w.first + 2)};
  }
  if (w.repeat > 0) {
    const T c2 = load(w.first + 3);
    return {load(w.first + 1), load(w.first + 2), c2, c2};
  }
  return {load(w.first), load(w.first + 1), load(w.first + 2), load(w.first + 3)};
}

}  // namespace

void tessellateGSBSplineSB(const TessellationInput& in, const std::vector<Vec4f>& cv, TessellatedBuffers* out) {
  const uint32_t n = in.vertexCount();
  out->g_TessellatedMasterStrand.resize(n);
  out->g_TessellatedTangents.resize(n);
  parallelFor(size_t(n), [&](size_t k) {
    const ControlWindow w = controlWindow(in.g_TessellatedMasterStrandVBInitial[k]);
    const std::array<Vec4f, 4> C = window<Vec4f>(w, [&](uint32_t i) { return cv[i]; });
    const std::array<float, 4> b = bsplineBasis(w.u);
    Vec4f pos(0.0f, 0.0f, 0.0f, C[0].w);
    for (size_t c = 0; c < 4; ++c) {
      pos.x += b[c] * C[c].x;
      pos.y += b[c] * C[c].y;
      pos.z += b[c] * C[c].z;
      pos.w += b[c] * C[c].w;
    }
    const Vec3f bt = quadraticBasis(w.u);
    Vec3f t(0.0f, 0.0f, 0.0f);
    for (int c = 0; c < 3; ++c) t = t + (C[size_t(c) + 1].xyz() - C[size_t(c)].xyz()) * bt[c];
    out->g_TessellatedMasterStrand[k] = pos;
    out->g_TessellatedTangents[k] = Vec4f(t, 0.0f);
  });
}

void tessellateVSBSplineSBCFs(const TessellationInput& in, const std::vector<Vec4f>& cf, TessellatedBuffers* out) {
  const uint32_t n = in.vertexCount();
  const std::vector<Vec4f>& tm = out->g_TessellatedMasterStrand;
  out->g_tessellatedCoordinateFrames.resize(size_t(3) * n);
  parallelFor(size_t(n), [&](size_t k) {
    const ControlWindow w = controlWindow(in.g_TessellatedMasterStrandVBInitial[k]);
    // The frames' windows: u < 0 takes F(cvi), F(cvi + 1), F(cvi + 2) with [0] = [1]; u > 1
    // F(cvi + 1 .. cvi + 3) with [3] = [2]: the same control vertices as the positions.
    const auto Y = window<Vec3f>(w, [&](uint32_t i) { return cf[3 * size_t(i) + 1].xyz(); });
    const auto Z = window<Vec3f>(w, [&](uint32_t i) { return cf[3 * size_t(i) + 2].xyz(); });
    const std::array<float, 4> b = bsplineBasis(w.u);
    const Vec3f next = k + 1 < n ? tm[k + 1].xyz() : Vec3f(0.0f, 0.0f, 0.0f);  // Load out of range: 0
    const Vec3f x = normalize3(next - tm[k].xyz());
    Vec3f y(0.0f, 0.0f, 0.0f), z(0.0f, 0.0f, 0.0f);
    for (size_t c = 0; c < 4; ++c) y = y + Y[c] * b[c];
    for (size_t c = 0; c < 4; ++c) z = z + Z[c] * b[c];
    gramSchmidtOrthoNormalize(x, y, z);
    out->g_tessellatedCoordinateFrames[3 * k + 0] = Vec4f(x, 0.0f);
    out->g_tessellatedCoordinateFrames[3 * k + 1] = Vec4f(y, 0.0f);
    out->g_tessellatedCoordinateFrames[3 * k + 2] = Vec4f(z, 0.0f);
  });
}

void tessellateVSBSplineLengths(const TessellationInput& in, TessellatedBuffers* out) {
  const uint32_t n = in.vertexCount();
  out->g_TessellatedLengthsToRoots.resize(n);
  parallelFor(size_t(n), [&](size_t k) {
    const ControlWindow w = controlWindow(in.g_TessellatedMasterStrandVBInitial[k]);
    const auto L = window<float>(w, [&](uint32_t i) { return in.g_LengthsToRoots[i]; });
    const std::array<float, 4> b = bsplineBasis(w.u);
    float length = 0.0f;
    for (size_t c = 0; c < 4; ++c) length += b[c] * L[c];
    out->g_TessellatedLengthsToRoots[k] = length;
  });
}

}  // namespace hairref::sdk11
