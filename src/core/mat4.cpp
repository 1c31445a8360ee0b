#include "core/mat4.h"

#include <Eigen/Dense>
#include <cmath>

namespace hairref {

Mat4 Mat4::fromRowMajor(const double* v) {
  Mat4 r;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r.m[i][j] = v[i * 4 + j];
  return r;
}

Mat4 Mat4::scale(double sx, double sy, double sz) {
  Mat4 r;
  r.m[0][0] = sx; r.m[1][1] = sy; r.m[2][2] = sz;
  return r;
}

// D3DX conventions (row vectors): p' = p R.
Mat4 Mat4::rotationX(double a) {
  Mat4 r;
  double c = std::cos(a), s = std::sin(a);
  r.m[1][1] = c; r.m[1][2] = s; r.m[2][1] = -s; r.m[2][2] = c;
  return r;
}
Mat4 Mat4::rotationY(double a) {
  Mat4 r;
  double c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c; r.m[0][2] = -s; r.m[2][0] = s; r.m[2][2] = c;
  return r;
}
Mat4 Mat4::rotationZ(double a) {
  Mat4 r;
  double c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c; r.m[0][1] = s; r.m[1][0] = -s; r.m[1][1] = c;
  return r;
}
Mat4 Mat4::translation(double tx, double ty, double tz) {
  Mat4 r;
  r.m[3][0] = tx; r.m[3][1] = ty; r.m[3][2] = tz;
  return r;
}

Mat4 Mat4::operator*(const Mat4& o) const {
  Mat4 r;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      r.m[i][j] = (m[i][0] * o.m[0][j] + m[i][1] * o.m[1][j]) + (m[i][2] * o.m[2][j] + m[i][3] * o.m[3][j]);
  return r;
}

Mat4 Mat4::inverse(bool* ok) const {
  Eigen::Matrix4d a;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) a(i, j) = m[i][j];
  Eigen::FullPivLU<Eigen::Matrix4d> lu(a);
  bool inv = lu.isInvertible();
  if (ok) *ok = inv;
  Mat4 r;
  if (!inv) return r;
  Eigen::Matrix4d b = lu.inverse();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r.m[i][j] = b(i, j);
  return r;
}

bool Mat4::isFinite() const {
  for (auto& row : m)
    for (double v : row)
      if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace hairref
