#pragma once
// 4x4 matrices in the D3DX row-vector convention: p' = p M, translation in row 3.
#include <array>
#include <string>

#include "core/vec.h"

namespace hairref {

struct Mat4 {
  // m[row][col]
  std::array<std::array<double, 4>, 4> m{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};

  static Mat4 identity() { return Mat4{}; }
  static Mat4 fromRowMajor(const double* v16);
  static Mat4 scale(double sx, double sy, double sz);
  static Mat4 rotationX(double rad);
  static Mat4 rotationY(double rad);
  static Mat4 rotationZ(double rad);
  static Mat4 translation(double tx, double ty, double tz);

  Mat4 operator*(const Mat4& o) const;  // this applied first, then o (row vectors)
  Mat4 inverse(bool* ok = nullptr) const;
  bool isFinite() const;
  bool operator==(const Mat4& o) const { return m == o.m; }

  template <class T> Vec3<T> transformPoint(const Vec3<T>& p) const {
    return {T((double(p.x) * m[0][0] + double(p.y) * m[1][0]) + (double(p.z) * m[2][0] + m[3][0])),
            T((double(p.x) * m[0][1] + double(p.y) * m[1][1]) + (double(p.z) * m[2][1] + m[3][1])),
            T((double(p.x) * m[0][2] + double(p.y) * m[1][2]) + (double(p.z) * m[2][2] + m[3][2]))};
  }
  // The linear part only (no translation): used to map displacements.
  template <class T> Vec3<T> transformVector(const Vec3<T>& v) const {
    return {T((double(v.x) * m[0][0] + double(v.y) * m[1][0]) + double(v.z) * m[2][0]),
            T((double(v.x) * m[0][1] + double(v.y) * m[1][1]) + double(v.z) * m[2][1]),
            T((double(v.x) * m[0][2] + double(v.y) * m[1][2]) + double(v.z) * m[2][2])};
  }
};

}  // namespace hairref
