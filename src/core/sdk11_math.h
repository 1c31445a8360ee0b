#pragma once
// HLSL and D3DX arithmetic in float32, in the operation orders the SDK 11 Hair sample's
// shaders and host get (shared by the sdk11 simulation, geometry and rendering passes):
//   mul(float4(p, 1), M)  = ((M3 + p.z M2) + p.y M1) + p.x M0   (rows Mi of M: the order
//                           glslang's SPIR-V gets on a Vulkan driver, measured bit for bit
//                           by the independent check; fxc's DXBC chain mul y, mad x, mad z,
//                           add w would be ((y M1 + x M0) + z M2) + M3)
//   dot(a, b)             = (a.x b.x + a.y b.y) + a.z b.z,   length(v) = sqrt(dot(v, v))
//   normalize(v)          = v * (1 / sqrt(dot(v, v)))        (0 for v = 0 gives NaN, as on the GPU)
// and the host's D3DX matrix helpers and MSVC rand().
#include <array>
#include <cstdint>

#include "core/vec.h"

namespace hairref::sdk11 {

// A D3DX / HLSL row_major float4x4 in the row-vector convention (p' = p M, translation
// in row 3). m[row][col], float32.
struct Float4x4 {
  std::array<std::array<float, 4>, 4> m{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
  static Float4x4 identity() { return {}; }
  bool operator==(const Float4x4& o) const { return m == o.m; }
};
// D3DXMatrixMultiply(&out, &a, &b): out = a b, each element a sum of four products left
// to right in float.
Float4x4 multiply(const Float4x4& a, const Float4x4& b);
// D3DXMatrixInverse in float (cofactor expansion; D3DX's own order is not published, so
// this is one of the few places an SDK run may differ by ulps: docs/sdk11.md).
Float4x4 inverse(const Float4x4& a, bool* ok = nullptr);

// mul(float4(p, 1), M).xyz
Vec3f mulPoint(const Vec3f& p, const Float4x4& M);
// mul(float4(p, 1), M), all four components (WorldToGrid).
Vec4f mulPoint4(const Vec3f& p, const Float4x4& M);
// mul(float4(v, 1), M).xyz with M's translation row removed (_41.._43 = 0, _44 = 1), as
// SphereConstraint and CylinderConstraint do: the linear part plus an explicit +0.
Vec3f mulNoTranslation(const Vec3f& v, const Float4x4& M);
float length3(const Vec3f& v);
Vec3f normalize3(const Vec3f& v);
// The host's D3DXVec3Length / D3DXVec3Normalize (assumed v / |v|; zero stays zero).
float d3dxLength(const Vec3f& v);
Vec3f d3dxNormalize(const Vec3f& v);

// MSVC's rand(): the LCG seeded with 1, 15-bit results (the SDK's initial frames draw from it).
struct MsvcRand {
  uint32_t state = 1;
  int next() {
    state = state * 214013u + 2531011u;
    return int((state >> 16) & 0x7FFFu);
  }
};

// The host's row vector times matrix (Hair.cpp vectorMatrixMultiply, and the order assumed
// for D3DXVec3TransformCoord): x M0 + y M1 + z M2 + M3, left to right as C++ evaluates it.
Vec3f mulPointHost(const Vec3f& p, const Float4x4& M);

}  // namespace hairref::sdk11
