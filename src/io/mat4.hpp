#pragma once
/// Column-major 4x4 transforms as glTF and 3D Tiles store them (internal to src/io): the one
/// copy of the matrix helpers the glTF, b3dm and tileset readers share.
#include <owt/vec.hpp>

#include <array>

namespace owt::io_detail {

using Mat4 = std::array<double, 16>;  ///< column-major: element (row r, column c) at c * 4 + r

inline Mat4 identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

/// a * b.
inline Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + rr] * b[c * 4 + k];
      r[c * 4 + rr] = s;
    }
  return r;
}

/// m applied to the point p (w = 1).
inline Vec3 transform_point(const Mat4& m, const Vec3& p) {
  return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12], m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
          m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
}

/// Determinant of the upper-left 3x3 (negative: the transform mirrors, so windings flip).
inline double det3(const Mat4& m) {
  return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
}

}  // namespace owt::io_detail
