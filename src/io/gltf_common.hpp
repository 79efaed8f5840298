#pragma once
/// What the glTF 2.0, glTF 1.0 (b3dm) and 3D Tiles readers share (internal to src/io): column-major
/// 4x4 transforms, accessor component types and a validated accessor view, the instancing budget,
/// appending a primitive to the soup, image type sniffing and URI percent-decoding.
#include <owt/soup.hpp>
#include <owt/vec.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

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

constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kUInt = 5125, kFloat = 5126;

/// Bytes of one component of an accessor's component type (0 for an unknown type).
inline std::size_t component_size(int ct) {
  switch (ct) {
    case kByte: case kUByte: return 1;
    case kShort: case kUShort: return 2;
    case kUInt: case kFloat: return 4;
    default: return 0;
  }
}

/// A validated view of an accessor's bytes: element i, component c lies at
/// base + i * stride + c * component_size(ctype).
struct View {
  const uint8_t* base = nullptr;  ///< null: no bufferView, all zeros
  std::size_t count = 0, stride = 0;
  int ctype = kFloat, ncomp = 1;
  bool normalized = false;        ///< integer components map to [0, 1] / [-1, 1]

  double get(std::size_t i, int c) const {
    if (!base) return 0.0;
    const uint8_t* p = base + i * stride + c * component_size(ctype);
    switch (ctype) {
      case kFloat: { float f; std::memcpy(&f, p, 4); return f; }
      case kUInt: { uint32_t v; std::memcpy(&v, p, 4); return v; }
      case kUShort: { uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0 : v; }
      case kShort: { int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
      case kUByte: return normalized ? p[0] / 255.0 : p[0];
      case kByte: { int8_t v; std::memcpy(&v, p, 1); return normalized ? std::max(v / 127.0, -1.0) : v; }
    }
    return 0.0;
  }
  /// Element i as an index (unsigned byte, short or int).
  uint64_t index(std::size_t i) const {
    if (!base) return 0;
    const uint8_t* p = base + i * stride;
    switch (ctype) {
      case kUInt: { uint32_t v; std::memcpy(&v, p, 4); return v; }
      case kUShort: { uint16_t v; std::memcpy(&v, p, 2); return v; }
      default: return p[0];
    }
  }
};

/// Instancing (each node copies its mesh) can turn a tiny file into a huge soup: vertices and
/// triangles are each capped at max(2^20, 16 x file bytes).
inline std::size_t instancing_budget(std::size_t file_bytes) {
  return std::max<std::size_t>(std::size_t(1) << 20, 16 * file_bytes);
}

/// Appends one TRIANGLES primitive to `soup`: its positions moved by `world` and turned from glTF's
/// Y up to Z up, its texture coordinates (origin moved to the bottom left) when `uv` is given,
/// and its triangles from `idx` (vertex order when null), wound the other way when `world`
/// mirrors; every face gets material `mat`. Calls `fail(problem)`, which must throw, when the
/// soup would outgrow `budget` triangles or vertices, on a non-finite position or coordinate and
/// on an index out of range; `what` names the primitive in those problems.
template <class Fail>
void append_primitive(TriangleSoup& soup, std::size_t budget, const Mat4& world, const View& pos, const View* uv,
                      const View* idx, int32_t mat, const std::string& what, Fail&& fail) {
  const std::size_t ntri = (idx ? idx->count : pos.count) / 3;
  if (soup.triangles.size() + ntri > budget || soup.positions.size() + pos.count > budget ||
      soup.positions.size() + pos.count > std::numeric_limits<uint32_t>::max())
    fail("more than " + std::to_string(budget) + " triangles or vertices after instancing nodes (refused)");
  const bool flip = det3(world) < 0;
  const uint32_t base = static_cast<uint32_t>(soup.positions.size());
  soup.positions.reserve(soup.positions.size() + pos.count);
  for (std::size_t i = 0; i < pos.count; ++i) {
    const Vec3 g = transform_point(world, {pos.get(i, 0), pos.get(i, 1), pos.get(i, 2)});
    const Vec3 p{g.x, -g.z, g.y};  // glTF Y up -> local Z up
    if (!is_finite(p)) fail(what + ": non-finite (NaN/Inf) position at vertex " + std::to_string(i));
    soup.positions.push_back(p);
  }
  std::vector<Vec2f> vuv;
  if (uv) {
    vuv.resize(pos.count);
    for (std::size_t i = 0; i < pos.count; ++i) {
      const double u = uv->get(i, 0), v = uv->get(i, 1);
      if (!std::isfinite(u) || !std::isfinite(v)) fail(what + ": non-finite texture coordinate at vertex " + std::to_string(i));
      vuv[i] = {static_cast<float>(u), static_cast<float>(1.0 - v)};  // glTF UV origin is top-left
    }
  }
  soup.triangles.reserve(soup.triangles.size() + ntri);
  for (std::size_t t = 0; t < ntri; ++t) {
    uint64_t c[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = idx ? idx->index(3 * t + k) : 3 * t + k;
      if (c[k] >= pos.count)
        fail(what + ": index " + std::to_string(c[k]) + " out of range (" + std::to_string(pos.count) + " vertices)");
    }
    if (flip) std::swap(c[1], c[2]);
    soup.triangles.push_back({base + static_cast<uint32_t>(c[0]), base + static_cast<uint32_t>(c[1]), base + static_cast<uint32_t>(c[2])});
    soup.face_material.push_back(mat);
    for (int k = 0; k < 3; ++k) soup.corner_uvs.push_back(uv ? vuv[c[k]] : Vec2f{});
  }
}

/// "image/png" or "image/jpeg" from the leading bytes; empty for anything else.
inline std::string mime_of(std::string_view bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0) return "image/png";
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xD8 &&
      static_cast<unsigned char>(bytes[2]) == 0xFF)
    return "image/jpeg";
  return {};
}

/// %XX escapes of a URI decoded (malformed escapes are kept as they are).
inline std::string percent_decode(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

}  // namespace owt::io_detail
