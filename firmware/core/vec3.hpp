// A 3-vector of a scalar type T (float on the board, double on the host).
// A plain aggregate rather than Eigen so the hot loops of the firmware core stay predictable in
// Debug builds and on the Cortex-M4F; host code converts to Eigen at its boundary when it needs to.
#pragma once

#include <cmath>

namespace hapticsim::core {

template <typename T>
struct Vec3 {
  T x{}, y{}, z{};

  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(T s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(T s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  constexpr Vec3& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
  constexpr bool operator==(const Vec3&) const = default;
};

template <typename T>
constexpr Vec3<T> operator*(T s, const Vec3<T>& v) { return v * s; }

template <typename T>
constexpr T dot(const Vec3<T>& a, const Vec3<T>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

template <typename T>
constexpr Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

template <typename T>
constexpr T norm_squared(const Vec3<T>& a) { return dot(a, a); }

// With -fno-math-errno this is a single vsqrt.f32 on the Cortex-M4F.
template <typename T>
inline T norm(const Vec3<T>& a) { return std::sqrt(dot(a, a)); }

template <typename T>
inline bool is_finite(const Vec3<T>& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

template <typename U, typename T>
constexpr Vec3<U> vec_cast(const Vec3<T>& a) { return {static_cast<U>(a.x), static_cast<U>(a.y), static_cast<U>(a.z)}; }

}  // namespace hapticsim::core
