#include "core/sdk11_math.h"

#include <cmath>

namespace hairref::sdk11 {

// ---- float4x4 arithmetic (D3DX and HLSL mul)

Float4x4 multiply(const Float4x4& a, const Float4x4& b) {
  Float4x4 o;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      o.m[i][j] = ((a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j]) + a.m[i][2] * b.m[2][j]) + a.m[i][3] * b.m[3][j];
  return o;
}

Float4x4 inverse(const Float4x4& a, bool* ok) {
  // Cofactors of the 2x2 minors of the top and bottom row pairs, then the adjugate.
  const auto& m = a.m;
  const float s0 = m[0][0] * m[1][1] - m[1][0] * m[0][1], s1 = m[0][0] * m[1][2] - m[1][0] * m[0][2];
  const float s2 = m[0][0] * m[1][3] - m[1][0] * m[0][3], s3 = m[0][1] * m[1][2] - m[1][1] * m[0][2];
  const float s4 = m[0][1] * m[1][3] - m[1][1] * m[0][3], s5 = m[0][2] * m[1][3] - m[1][2] * m[0][3];
  const float c5 = m[2][2] * m[3][3] - m[3][2] * m[2][3], c4 = m[2][1] * m[3][3] - m[3][1] * m[2][3];
  const float c3 = m[2][1] * m[3][2] - m[3][1] * m[2][2], c2 = m[2][0] * m[3][3] - m[3][0] * m[2][3];
  const float c1 = m[2][0] * m[3][2] - m[3][0] * m[2][2], c0 = m[2][0] * m[3][1] - m[3][0] * m[2][1];
  const float det = ((((s0 * c5 - s1 * c4) + s2 * c3) + s3 * c2) - s4 * c1) + s5 * c0;
  if (ok) *ok = det != 0.0f && std::isfinite(det);
  const float r = 1.0f / det;
  Float4x4 o;
  auto& q = o.m;
  q[0][0] = ((m[1][1] * c5 - m[1][2] * c4) + m[1][3] * c3) * r;
  q[0][1] = ((-m[0][1] * c5 + m[0][2] * c4) - m[0][3] * c3) * r;
  q[0][2] = ((m[3][1] * s5 - m[3][2] * s4) + m[3][3] * s3) * r;
  q[0][3] = ((-m[2][1] * s5 + m[2][2] * s4) - m[2][3] * s3) * r;
  q[1][0] = ((-m[1][0] * c5 + m[1][2] * c2) - m[1][3] * c1) * r;
  q[1][1] = ((m[0][0] * c5 - m[0][2] * c2) + m[0][3] * c1) * r;
  q[1][2] = ((-m[3][0] * s5 + m[3][2] * s2) - m[3][3] * s1) * r;
  q[1][3] = ((m[2][0] * s5 - m[2][2] * s2) + m[2][3] * s1) * r;
  q[2][0] = ((m[1][0] * c4 - m[1][1] * c2) + m[1][3] * c0) * r;
  q[2][1] = ((-m[0][0] * c4 + m[0][1] * c2) - m[0][3] * c0) * r;
  q[2][2] = ((m[3][0] * s4 - m[3][1] * s2) + m[3][3] * s0) * r;
  q[2][3] = ((-m[2][0] * s4 + m[2][1] * s2) - m[2][3] * s0) * r;
  q[3][0] = ((-m[1][0] * c3 + m[1][1] * c1) - m[1][2] * c0) * r;
  q[3][1] = ((m[0][0] * c3 - m[0][1] * c1) + m[0][2] * c0) * r;
  q[3][2] = ((-m[3][0] * s3 + m[3][1] * s1) - m[3][2] * s0) * r;
  q[3][3] = ((m[2][0] * s3 - m[2][1] * s1) + m[2][2] * s0) * r;
  return o;
}

Vec4f mulPoint4(const Vec3f& p, const Float4x4& M) {
  const auto& m = M.m;
  Vec4f o;
  o.x = ((m[3][0] + p.z * m[2][0]) + p.y * m[1][0]) + p.x * m[0][0];
  o.y = ((m[3][1] + p.z * m[2][1]) + p.y * m[1][1]) + p.x * m[0][1];
  o.z = ((m[3][2] + p.z * m[2][2]) + p.y * m[1][2]) + p.x * m[0][2];
  o.w = ((m[3][3] + p.z * m[2][3]) + p.y * m[1][3]) + p.x * m[0][3];
  return o;
}

Vec3f mulPoint(const Vec3f& p, const Float4x4& M) { return mulPoint4(p, M).xyz(); }

Vec3f mulNoTranslation(const Vec3f& v, const Float4x4& M) {
  Float4x4 t = M;
  t.m[3] = {0.0f, 0.0f, 0.0f, 1.0f};
  return mulPoint(v, t);
}

float length3(const Vec3f& v) { return std::sqrt(dot(v, v)); }

Vec3f normalize3(const Vec3f& v) { return v * (1.0f / std::sqrt(dot(v, v))); }

float d3dxLength(const Vec3f& v) { return std::sqrt((v.x * v.x + v.y * v.y) + v.z * v.z); }

Vec3f d3dxNormalize(const Vec3f& v) {
  const float l = d3dxLength(v);
  return l == 0.0f ? Vec3f(0, 0, 0) : v / l;
}

Vec3f mulPointHost(const Vec3f& p, const Float4x4& M) {
  const auto& m = M.m;
  return {((p.x * m[0][0] + p.y * m[1][0]) + p.z * m[2][0]) + m[3][0], ((p.x * m[0][1] + p.y * m[1][1]) + p.z * m[2][1]) + m[3][1],
          ((p.x * m[0][2] + p.y * m[1][2]) + p.z * m[2][2]) + m[3][2]};
}

}  // namespace hairref::sdk11
