#pragma once
// Small fixed-size vectors with a spelled-out operation order.
//
// Why not Eigen here: Eigen may vectorize a 3-term dot product in a different order
// depending on alignment and ISA; these types keep the order fixed and visible
// (rule N4/N8): dot(a, b) = (a.x*b.x + a.y*b.y) + a.z*b.z, always.
#include <cmath>
#include <cstdint>
#include <vector>

namespace hairref {

template <class T>
struct Vec3 {
  T x{}, y{}, z{};
  constexpr Vec3() = default;
  constexpr Vec3(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
  template <class U>
  constexpr explicit Vec3(const Vec3<U>& o) : x(T(o.x)), y(T(o.y)), z(T(o.z)) {}
  constexpr T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(T s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(T s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  constexpr Vec3& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
  constexpr bool operator==(const Vec3& o) const { return x == o.x && y == o.y && z == o.z; }
};

template <class T> constexpr Vec3<T> operator*(T s, const Vec3<T>& v) { return v * s; }
template <class T> constexpr T dot(const Vec3<T>& a, const Vec3<T>& b) {
  return (a.x * b.x + a.y * b.y) + a.z * b.z;
}
template <class T> constexpr Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> constexpr Vec3<T> mul(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.x * b.x, a.y * b.y, a.z * b.z};
}
template <class T> inline T length(const Vec3<T>& v) { return std::sqrt(dot(v, v)); }
template <class T> inline Vec3<T> normalize(const Vec3<T>& v) {
  T l = length(v);
  return l > T(0) ? v / l : Vec3<T>(T(0), T(0), T(0));
}
template <class T> inline bool isFinite(const Vec3<T>& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
template <class T> constexpr Vec3<T> lerp(const Vec3<T>& a, const Vec3<T>& b, T t) {
  return a + (b - a) * t;
}

template <class T>
struct Vec4 {
  T x{}, y{}, z{}, w{};
  constexpr Vec4() = default;
  constexpr Vec4(T x_, T y_, T z_, T w_) : x(x_), y(y_), z(z_), w(w_) {}
  constexpr Vec4(const Vec3<T>& v, T w_) : x(v.x), y(v.y), z(v.z), w(w_) {}
  template <class U>
  constexpr explicit Vec4(const Vec4<U>& o) : x(T(o.x)), y(T(o.y)), z(T(o.z)), w(T(o.w)) {}
  constexpr Vec3<T> xyz() const { return {x, y, z}; }
  constexpr void setXyz(const Vec3<T>& v) { x = v.x; y = v.y; z = v.z; }
  constexpr bool operator==(const Vec4& o) const { return x == o.x && y == o.y && z == o.z && w == o.w; }
};

using Vec3f = Vec3<float>;
using Vec3d = Vec3<double>;
using Vec4f = Vec4<float>;
using Vec4d = Vec4<double>;

struct Vec2f { float x{}, y{}; };

// Axis-aligned bounds in double (min/max only: exact, order-free).
struct Bounds3d {
  Vec3d lo{1e30, 1e30, 1e30}, hi{-1e30, -1e30, -1e30};
  void grow(const Vec3f& p) { grow(Vec3d(p)); }
  void grow(const Vec3d& p) {
    for (int a = 0; a < 3; ++a) {
      const double v = p[a];
      if (v < lo[a]) lo[a] = v;  // same choice as std::min / std::max on ties
      if (hi[a] < v) hi[a] = v;
    }
  }
  void grow(const std::vector<Vec4f>& ps) {
    for (auto& p : ps) grow(p.xyz());
  }
};

}  // namespace hairref
