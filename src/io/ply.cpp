/// PLY reader (ascii, binary little/big endian) and binary little-endian writer.
/// The reader is defensive: every count is checked against the bytes that follow before anything
/// is allocated, every read is bounds-checked, and every problem becomes an owt::InputError naming
/// the element, entry and (for ascii) line. See docs/formats-ply-gltf.md.
#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>
#include <owt/output.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace owt {
namespace {

enum class PType : uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

std::size_t type_size(PType t) {
  switch (t) {
    case PType::i8: case PType::u8: return 1;
    case PType::i16: case PType::u16: return 2;
    case PType::i32: case PType::u32: case PType::f32: return 4;
    case PType::f64: return 8;
  }
  return 1;
}
bool is_integer(PType t) { return t != PType::f32 && t != PType::f64; }

bool parse_type(std::string_view s, PType& t) {
  static const std::pair<const char*, PType> names[] = {
      {"char", PType::i8},    {"int8", PType::i8},    {"uchar", PType::u8},    {"uint8", PType::u8},
      {"short", PType::i16},  {"int16", PType::i16},  {"ushort", PType::u16},  {"uint16", PType::u16},
      {"int", PType::i32},    {"int32", PType::i32},  {"uint", PType::u32},    {"uint32", PType::u32},
      {"float", PType::f32},  {"float32", PType::f32}, {"double", PType::f64}, {"float64", PType::f64}};
  for (const auto& [n, ty] : names)
    if (s == n) { t = ty; return true; }
  return false;
}

enum class Role : uint8_t { skip, x, y, z, u, v, indices, texcoord, face_int };

struct Property {
  std::string name;
  bool is_list = false;
  PType count_type = PType::u8;
  PType type = PType::f32;
  Role role = Role::skip;
  int face_int_slot = -1;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
  std::size_t header_line = 0;
};

enum class Format { ascii, binary_le, binary_be };

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  std::vector<std::string> texture_files;
  std::size_t data_offset = 0;
  std::size_t lines = 0;  ///< header line count (ascii data starts on line lines+1)
};

std::string show(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 40)) out += (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) ? '?' : c;
  if (s.size() > 40) out += "...";
  return out + "'";
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

Header parse_header(std::string_view bytes, const std::string& file) {
  Header h;
  auto bad = [&](std::size_t line, const std::string& what) -> InputError {
    return InputError(file, "bad PLY header (line " + std::to_string(line) + "): " + what);
  };
  std::size_t pos = 0, line_no = 0;
  bool have_format = false, ended = false;
  while (pos < bytes.size()) {
    std::size_t nl = bytes.find('\n', pos);
    std::size_t line_end = nl == std::string_view::npos ? bytes.size() : nl;
    std::string_view line = bytes.substr(pos, line_end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl == std::string_view::npos ? bytes.size() : nl + 1;
    ++line_no;
    if (line.size() > 65536) throw bad(line_no, "line too long (not a PLY header?)");
    if (line_no == 1) {
      if (trim(line) != "ply") throw InputError(file, "not a PLY file (first line is not 'ply')");
      continue;
    }
    auto tok = split_ws(line);
    if (tok.empty()) continue;
    if (tok[0] == "comment" || tok[0] == "obj_info") {
      if (tok.size() >= 2 && tok[0] == "comment" && tok[1] == "TextureFile") {
        std::string_view rest = line.substr(tok[1].data() + tok[1].size() - line.data());
        rest = trim(rest);
        if (rest.empty()) throw bad(line_no, "TextureFile comment without a file name");
        h.texture_files.emplace_back(rest);
      }
      continue;
    }
    if (tok[0] == "format") {
      if (tok.size() < 2) throw bad(line_no, "format line without a format");
      if (tok[1] == "ascii") h.format = Format::ascii;
      else if (tok[1] == "binary_little_endian") h.format = Format::binary_le;
      else if (tok[1] == "binary_big_endian") h.format = Format::binary_be;
      else throw bad(line_no, "unknown format " + show(tok[1]));
      have_format = true;
      continue;
    }
    if (tok[0] == "element") {
      if (tok.size() != 3) throw bad(line_no, "expected 'element <name> <count>'");
      Element e;
      e.name = std::string(tok[1]);
      e.header_line = line_no;
      if (tok[2].empty() || tok[2][0] == '-') throw bad(line_no, "negative element count " + show(tok[2]));
      auto r = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != tok[2].data() + tok[2].size())
        throw bad(line_no, "invalid element count " + show(tok[2]));
      for (const auto& other : h.elements)
        if (other.name == e.name) throw bad(line_no, "duplicate element " + show(e.name));
      h.elements.push_back(std::move(e));
      continue;
    }
    if (tok[0] == "property") {
      if (h.elements.empty()) throw bad(line_no, "property before any element");
      Property p;
      if (tok.size() >= 2 && tok[1] == "list") {
        if (tok.size() != 5) throw bad(line_no, "expected 'property list <count type> <item type> <name>'");
        p.is_list = true;
        if (!parse_type(tok[2], p.count_type)) throw bad(line_no, "unknown type " + show(tok[2]));
        if (!parse_type(tok[3], p.type)) throw bad(line_no, "unknown type " + show(tok[3]));
        if (!is_integer(p.count_type)) throw bad(line_no, "list count type must be an integer type");
        p.name = std::string(tok[4]);
      } else {
        if (tok.size() != 3) throw bad(line_no, "expected 'property <type> <name>'");
        if (!parse_type(tok[1], p.type)) throw bad(line_no, "unknown type " + show(tok[1]));
        p.name = std::string(tok[2]);
      }
      h.elements.back().props.push_back(std::move(p));
      continue;
    }
    if (tok[0] == "end_header") {
      if (tok.size() != 1) throw bad(line_no, "garbage after end_header");
      ended = true;
      break;
    }
    throw bad(line_no, "unexpected keyword " + show(tok[0]));
  }
  if (!ended) throw InputError(file, "bad PLY header: no end_header line (truncated or not a PLY file)");
  if (!have_format) throw InputError(file, "bad PLY header: no format line");
  h.data_offset = pos;
  h.lines = line_no;
  return h;
}

inline void byteswap(uint8_t* p, std::size_t n) { std::reverse(p, p + n); }

constexpr bool host_little_endian() { return __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__; }

/// Context shared by both data readers for error messages.
struct Where {
  const std::string* file = nullptr;
  const Element* element = nullptr;
  uint64_t entry = 0;
};

/// Binary data reader: bounds-checked memcpy reads with optional byte swap.
class BinaryReader {
 public:
  BinaryReader(std::string_view data, bool swap, Where& where) : p_(reinterpret_cast<const uint8_t*>(data.data())),
      end_(p_ + data.size()), swap_(swap), where_(where) {}

  double real(PType t) {
    need(type_size(t));
    return load_real(t);
  }
  int64_t integer(PType t) {
    need(type_size(t));
    return load_int(t);
  }
  /// Skips `n` items of type t (n already checked non-negative).
  void skip(PType t, uint64_t n = 1) {
    std::size_t sz = type_size(t);
    if (n > remaining() / sz) truncated();
    p_ += n * sz;
  }
  /// True when `n` items of type t can follow (used to bound list allocations).
  bool can_hold(uint64_t n, PType t) const { return n <= remaining() / type_size(t); }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  std::string location() const { return ""; }
  [[noreturn]] void truncated() const {
    throw InputError(*where_.file, "truncated binary data in element '" + where_.element->name + "' at entry " +
                                       std::to_string(where_.entry) + " of " + std::to_string(where_.element->count));
  }
  [[noreturn]] void garbage(const std::string& what) const {
    throw InputError(*where_.file, "element '" + where_.element->name + "' entry " + std::to_string(where_.entry) +
                                       ": " + what);
  }

 private:
  void need(std::size_t n) {
    if (remaining() < n) truncated();
  }
  template <typename T>
  T load() {
    T v;
    if (swap_) {
      uint8_t b[sizeof(T)];
      std::memcpy(b, p_, sizeof(T));
      byteswap(b, sizeof(T));
      std::memcpy(&v, b, sizeof(T));
    } else {
      std::memcpy(&v, p_, sizeof(T));
    }
    p_ += sizeof(T);
    return v;
  }
  double load_real(PType t) {
    switch (t) {
      case PType::i8: return load<int8_t>();
      case PType::u8: return load<uint8_t>();
      case PType::i16: return load<int16_t>();
      case PType::u16: return load<uint16_t>();
      case PType::i32: return load<int32_t>();
      case PType::u32: return load<uint32_t>();
      case PType::f32: return load<float>();
      case PType::f64: return load<double>();
    }
    return 0;
  }
  int64_t load_int(PType t) {
    switch (t) {
      case PType::i8: return load<int8_t>();
      case PType::u8: return load<uint8_t>();
      case PType::i16: return load<int16_t>();
      case PType::u16: return load<uint16_t>();
      case PType::i32: return load<int32_t>();
      case PType::u32: return load<uint32_t>();
      case PType::f32: return float_to_int(load<float>());
      case PType::f64: return float_to_int(load<double>());
    }
    return 0;
  }
  int64_t float_to_int(double d) const {
    if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9e15) garbage("non-integral value where an integer is expected");
    return static_cast<int64_t>(d);
  }

  const uint8_t* p_;
  const uint8_t* end_;
  bool swap_;
  Where& where_;
};

/// Ascii data reader: whitespace-separated tokens parsed with std::from_chars; tracks lines.
class AsciiReader {
 public:
  AsciiReader(std::string_view data, std::size_t first_line, Where& where)
      : s_(data), line_(first_line), where_(where) {}

  double real(PType) {
    std::string_view tok = token();
    double d;
    if (!parse_double(tok, d)) garbage("expected a number, got " + show(tok));
    return d;
  }
  int64_t integer(PType) {
    std::string_view tok = token();
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (b != e && *b == '+') ++b;
    int64_t v;
    auto r = std::from_chars(b, e, v);
    if (r.ec == std::errc() && r.ptr == e) return v;
    double d;
    if (parse_double(tok, d) && std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9e15) return static_cast<int64_t>(d);
    garbage("expected an integer, got " + show(tok));
  }
  void skip(PType, uint64_t n = 1) {
    for (uint64_t i = 0; i < n; ++i) token();
  }
  /// Each ascii item takes at least 2 bytes (digit + separator); bounds list allocations.
  bool can_hold(uint64_t n, PType) const { return n <= (s_.size() - pos_) / 2 + 1; }
  std::size_t remaining() const { return s_.size() - pos_; }
  [[noreturn]] void truncated() const {
    throw InputError(*where_.file, "truncated ascii data in element '" + where_.element->name + "' at entry " +
                                       std::to_string(where_.entry) + " of " + std::to_string(where_.element->count) +
                                       " (line " + std::to_string(line_) + ")");
  }
  [[noreturn]] void garbage(const std::string& what) const {
    throw InputError(*where_.file, "line " + std::to_string(line_) + " (element '" + where_.element->name +
                                       "' entry " + std::to_string(where_.entry) + "): " + what);
  }

 private:
  static bool parse_double(std::string_view tok, double& d) {
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (b != e && *b == '+') ++b;
    auto r = std::from_chars(b, e, d);
    return r.ec == std::errc() && r.ptr == e;
  }
  std::string_view token() {
    while (pos_ < s_.size()) {
      char c = s_[pos_];
      if (c == '\n') ++line_;
      else if (c != ' ' && c != '\t' && c != '\r' && c != '\f' && c != '\v') break;
      ++pos_;
    }
    if (pos_ >= s_.size()) truncated();
    std::size_t b = pos_;
    while (pos_ < s_.size()) {
      char c = s_[pos_];
      if (c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '\f' || c == '\v') break;
      ++pos_;
    }
    return s_.substr(b, pos_ - b);
  }

  std::string_view s_;
  std::size_t pos_ = 0;
  std::size_t line_;
  Where& where_;
};

/// Everything the element loop produces.
struct PlyData {
  std::vector<Vec3> positions;
  std::vector<Vec2f> vertex_uvs;  ///< when the vertex element has u,v
  bool vertex_uvs_present = false;
  std::vector<Tri> triangles;
  std::vector<Vec2f> corner_uvs;
  bool face_uvs_present = false;
  std::vector<FaceIntProperty> face_props;
  bool vertices_read = false;
  std::size_t short_faces = 0;  ///< faces with fewer than 3 vertices (skipped)
};

template <typename Reader>
void read_vertices(Reader& rd, const Element& el, Where& where, PlyData& out) {
  out.positions.resize(static_cast<std::size_t>(el.count));
  if (out.vertex_uvs_present) out.vertex_uvs.resize(static_cast<std::size_t>(el.count));
  for (uint64_t i = 0; i < el.count; ++i) {
    where.entry = i;
    Vec3 p;
    Vec2f uv;
    for (const Property& pr : el.props) {
      if (pr.is_list) {
        int64_t n = rd.integer(pr.count_type);
        if (n < 0) rd.garbage("negative list count " + std::to_string(n) + " for '" + pr.name + "'");
        rd.skip(pr.type, static_cast<uint64_t>(n));
        continue;
      }
      switch (pr.role) {
        case Role::x: p.x = rd.real(pr.type); break;
        case Role::y: p.y = rd.real(pr.type); break;
        case Role::z: p.z = rd.real(pr.type); break;
        case Role::u: uv.u = static_cast<float>(rd.real(pr.type)); break;
        case Role::v: uv.v = static_cast<float>(rd.real(pr.type)); break;
        default: rd.skip(pr.type); break;
      }
    }
    if (!is_finite(p)) rd.garbage("non-finite (NaN/Inf) vertex coordinate");
    out.positions[i] = p;
    if (out.vertex_uvs_present) {
      if (!std::isfinite(uv.u) || !std::isfinite(uv.v)) rd.garbage("non-finite (NaN/Inf) vertex texture coordinate");
      out.vertex_uvs[i] = uv;
    }
  }
  out.vertices_read = true;
}

template <typename Reader>
void read_faces(Reader& rd, const Element& el, Where& where, PlyData& out) {
  std::vector<int64_t> idx;
  std::vector<float> tc;
  std::vector<int32_t> ints(out.face_props.size());
  const std::size_t nv = out.positions.size();
  out.triangles.reserve(static_cast<std::size_t>(el.count));
  if (out.face_uvs_present) out.corner_uvs.reserve(3 * static_cast<std::size_t>(el.count));
  for (auto& fp : out.face_props) fp.second.reserve(static_cast<std::size_t>(el.count));
  for (uint64_t f = 0; f < el.count; ++f) {
    where.entry = f;
    idx.clear();
    tc.clear();
    for (const Property& pr : el.props) {
      if (pr.is_list) {
        int64_t n = rd.integer(pr.count_type);
        if (n < 0) rd.garbage("negative list count " + std::to_string(n) + " for '" + pr.name + "'");
        if (!rd.can_hold(static_cast<uint64_t>(n), pr.type)) rd.truncated();
        if (pr.role == Role::indices) {
          idx.resize(static_cast<std::size_t>(n));
          for (auto& v : idx) {
            v = rd.integer(pr.type);
            if (out.vertices_read && (v < 0 || static_cast<uint64_t>(v) >= nv))
              rd.garbage("vertex index " + std::to_string(v) + " out of range (" + std::to_string(nv) + " vertices)");
            if (v < 0 || v > int64_t(std::numeric_limits<uint32_t>::max()))
              rd.garbage("vertex index " + std::to_string(v) + " out of range");
          }
        } else if (pr.role == Role::texcoord) {
          tc.resize(static_cast<std::size_t>(n));
          for (auto& v : tc) {
            v = static_cast<float>(rd.real(pr.type));
            if (!std::isfinite(v)) rd.garbage("non-finite (NaN/Inf) texcoord");
          }
        } else {
          rd.skip(pr.type, static_cast<uint64_t>(n));
        }
        continue;
      }
      if (pr.role == Role::face_int) ints[pr.face_int_slot] = static_cast<int32_t>(rd.integer(pr.type));
      else rd.skip(pr.type);
    }
    if (idx.size() < 3) {
      ++out.short_faces;
      continue;
    }
    if (out.face_uvs_present && !tc.empty() && tc.size() != 2 * idx.size())
      rd.garbage("texcoord list has " + std::to_string(tc.size()) + " values, expected " +
                 std::to_string(2 * idx.size()) + " for a " + std::to_string(idx.size()) + "-vertex face");
    for (std::size_t j = 1; j + 1 < idx.size(); ++j) {
      out.triangles.push_back({static_cast<uint32_t>(idx[0]), static_cast<uint32_t>(idx[j]), static_cast<uint32_t>(idx[j + 1])});
      if (out.face_uvs_present) {
        if (tc.empty()) {
          out.corner_uvs.insert(out.corner_uvs.end(), 3, Vec2f{0.f, 0.f});
        } else {
          for (std::size_t k : {std::size_t(0), j, j + 1}) out.corner_uvs.push_back({tc[2 * k], tc[2 * k + 1]});
        }
      }
      for (std::size_t s = 0; s < ints.size(); ++s) out.face_props[s].second.push_back(ints[s]);
    }
  }
}

template <typename Reader>
void skip_element(Reader& rd, const Element& el, Where& where) {
  if (el.props.empty()) return;
  for (uint64_t i = 0; i < el.count; ++i) {
    where.entry = i;
    for (const Property& pr : el.props) {
      if (pr.is_list) {
        int64_t n = rd.integer(pr.count_type);
        if (n < 0) rd.garbage("negative list count " + std::to_string(n) + " for '" + pr.name + "'");
        rd.skip(pr.type, static_cast<uint64_t>(n));
      } else {
        rd.skip(pr.type);
      }
    }
  }
}

template <typename Reader>
void read_body(Reader& rd, const Header& h, Where& where, PlyData& out) {
  for (const Element& el : h.elements) {
    where.element = &el;
    where.entry = 0;
    if (el.name == "vertex") read_vertices(rd, el, where, out);
    else if (el.name == "face") read_faces(rd, el, where, out);
    else skip_element(rd, el, where);
  }
}

/// Assigns roles to the properties; checks the vertex/face layout; returns the face element.
void assign_roles(Header& h, const std::string& file, PlyData& out) {
  Element* vertex = nullptr;
  Element* face = nullptr;
  for (Element& e : h.elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "face") face = &e;
  }
  if (!vertex) throw InputError(file, "bad PLY header: no 'vertex' element");
  bool has[5] = {false, false, false, false, false};
  for (Property& p : vertex->props) {
    if (p.is_list) continue;
    Role r = Role::skip;
    if (p.name == "x") r = Role::x;
    else if (p.name == "y") r = Role::y;
    else if (p.name == "z") r = Role::z;
    else if (p.name == "u" || p.name == "s" || p.name == "texture_u" || p.name == "texture_s") r = Role::u;
    else if (p.name == "v" || p.name == "t" || p.name == "texture_v" || p.name == "texture_t") r = Role::v;
    if (r == Role::skip) continue;
    int k = static_cast<int>(r) - 1;
    if (has[k]) continue;  // first of u/s/texture_u wins
    has[k] = true;
    p.role = r;
  }
  if (!has[0] || !has[1] || !has[2]) throw InputError(file, "bad PLY header: the vertex element lacks x, y or z");
  out.vertex_uvs_present = has[3] && has[4];
  if (!out.vertex_uvs_present)
    for (Property& p : vertex->props)
      if (p.role == Role::u || p.role == Role::v) p.role = Role::skip;
  if (vertex->count > std::numeric_limits<uint32_t>::max())
    throw InputError(file, "too many vertices (" + std::to_string(vertex->count) + "; at most 2^32-1 supported)");
  if (!face) return;
  bool has_indices = false;
  for (Property& p : face->props) {
    if (p.is_list) {
      if (!has_indices && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        if (!is_integer(p.type)) throw InputError(file, "bad PLY header: face '" + p.name + "' must be an integer list");
        p.role = Role::indices;
        has_indices = true;
      } else if (!out.face_uvs_present && p.name == "texcoord") {
        p.role = Role::texcoord;
        out.face_uvs_present = true;
      }
    } else if (is_integer(p.type)) {
      bool dup = false;
      for (const auto& fp : out.face_props) dup = dup || fp.first == p.name;
      if (dup) continue;
      p.role = Role::face_int;
      p.face_int_slot = static_cast<int>(out.face_props.size());
      out.face_props.push_back({p.name, {}});
    }
  }
  if (!has_indices && face->count > 0)
    throw InputError(file, "bad PLY header: the face element has no vertex_indices list");
}

/// Rejects counts the file cannot possibly hold before anything is allocated.
void check_counts(const Header& h, std::size_t data_bytes, const std::string& file) {
  const bool ascii = h.format == Format::ascii;
  long double need = 0;
  for (const Element& e : h.elements) {
    std::size_t per = 0;
    for (const Property& p : e.props) per += ascii ? 2 : type_size(p.is_list ? p.count_type : p.type);
    long double el_need = static_cast<long double>(e.count) * per;
    need += el_need;
    long double avail = static_cast<long double>(data_bytes) + (ascii ? 1 : 0);
    if (el_need > avail || need > avail)
      throw InputError(file, "element '" + e.name + "' declares " + std::to_string(e.count) +
                                 " entries but only " + std::to_string(data_bytes) +
                                 " bytes of data follow the header (absurd count or truncated file)");
  }
}

std::string lexical_abs(const fs::path& p) {
  std::error_code ec;
  fs::path a = fs::absolute(p, ec);
  if (ec) a = p;
  return a.lexically_normal().string();
}

void resolve_textures(const Header& h, const std::string& file, const std::string& dir, bool check_textures,
                      std::vector<std::string>* warnings, TriangleSoup& soup) {
  const std::string root = dir.empty() ? std::string(".") : dir;
  for (const std::string& name : h.texture_files) {
    Material m;
    m.name = fs::path(name).stem().string();
    if (m.name.empty()) m.name = "material" + std::to_string(soup.materials.size());
    std::string full = lexical_abs(fs::path(root) / name);
    if (!path_is_inside(full, lexical_abs(root)))
      throw InputError(file, "TextureFile '" + name + "' lies outside the PLY's folder (refused)");
    std::error_code ec;
    if (!fs::is_regular_file(full, ec)) {
      if (warnings) warnings->push_back(file + ": texture " + full + " not found; material '" + m.name + "' is untextured");
    } else {
      std::string problem = check_textures ? probe_image(full) : std::string();
      if (!problem.empty()) {
        if (warnings) warnings->push_back(file + ": texture " + full + " is unreadable (" + problem + "); material '" + m.name + "' is untextured");
      } else {
        m.texture_path = full;
      }
    }
    soup.materials.push_back(std::move(m));
  }
}

}  // namespace

PlyMesh parse_ply(std::string_view bytes, const std::string& file, const std::string& dir,
                  std::vector<std::string>* warnings, bool check_textures) {
  Header h = parse_header(bytes, file);
  PlyData data;
  assign_roles(h, file, data);
  std::string_view body = bytes.substr(h.data_offset);
  check_counts(h, body.size(), file);
  Where where;
  where.file = &file;
  if (h.format == Format::ascii) {
    AsciiReader rd(body, h.lines + 1, where);
    read_body(rd, h, where, data);
  } else {
    bool swap = (h.format == Format::binary_le) != host_little_endian();
    BinaryReader rd(body, swap, where);
    read_body(rd, h, where, data);
  }
  // Faces read before the vertex element are validated now.
  const std::size_t nv = data.positions.size();
  for (std::size_t t = 0; t < data.triangles.size(); ++t)
    for (uint32_t v : data.triangles[t])
      if (v >= nv)
        throw InputError(file, "triangle " + std::to_string(t) + ": vertex index " + std::to_string(v) +
                                   " out of range (" + std::to_string(nv) + " vertices)");
  if (data.short_faces > 0 && warnings)
    warnings->push_back(file + ": " + std::to_string(data.short_faces) + " faces with fewer than 3 vertices skipped");

  PlyMesh mesh;
  TriangleSoup& soup = mesh.soup;
  soup.positions = std::move(data.positions);
  soup.triangles = std::move(data.triangles);
  if (data.face_uvs_present) {
    soup.corner_uvs = std::move(data.corner_uvs);
  } else if (data.vertex_uvs_present) {
    soup.corner_uvs.resize(3 * soup.triangles.size());
    for (std::size_t t = 0; t < soup.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) soup.corner_uvs[3 * t + k] = data.vertex_uvs[soup.triangles[t][k]];
  }
  resolve_textures(h, file, dir, check_textures, warnings, soup);
  if (!soup.materials.empty()) {
    soup.face_material.assign(soup.triangles.size(), 0);
    if (soup.materials.size() > 1) {
      const std::vector<int32_t>* texnumber = nullptr;
      for (const auto& fp : data.face_props)
        if (fp.first == "texnumber") texnumber = &fp.second;
      std::size_t bad = 0;
      if (texnumber) {
        for (std::size_t t = 0; t < soup.triangles.size(); ++t) {
          int32_t m = (*texnumber)[t];
          if (m < 0 || static_cast<std::size_t>(m) >= soup.materials.size()) { soup.face_material[t] = -1; ++bad; }
          else soup.face_material[t] = m;
        }
      }
      if (bad > 0 && warnings)
        warnings->push_back(file + ": " + std::to_string(bad) + " faces have a texnumber outside the " +
                            std::to_string(soup.materials.size()) + " TextureFile entries; left without material");
    }
  }
  mesh.face_int_properties = std::move(data.face_props);
  return mesh;
}

PlyMesh read_ply(const std::string& path, std::vector<std::string>* warnings) {
  std::string bytes = read_file_bytes(path);
  std::string dir = fs::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return parse_ply(bytes, path, dir, warnings, true);
}

namespace {

std::string image_extension(const std::string& bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0) return ".png";
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xD8 &&
      static_cast<unsigned char>(bytes[2]) == 0xFF)
    return ".jpg";
  return ".bin";
}

/// Puts material 0's texture beside `ply_path`; returns the file name for the TextureFile comment.
std::string place_texture(const std::string& ply_path, const Material& m) {
  fs::path out_dir = fs::path(ply_path).parent_path();
  if (m.texture_data) {
    std::string name = fs::path(ply_path).stem().string() + "_texture" + image_extension(*m.texture_data);
    fs::path dest = out_dir / name;
    write_atomically(dest.string(), [&](const std::string& tmp) {
      std::ofstream os(tmp, std::ios::binary);
      os.write(m.texture_data->data(), static_cast<std::streamsize>(m.texture_data->size()));
      if (!os) throw std::runtime_error("cannot write " + tmp);
    });
    return name;
  }
  fs::path src(m.texture_path);
  std::string name = src.filename().string();
  fs::path dest = out_dir / name;
  std::error_code ec;
  if (!fs::is_regular_file(src, ec)) throw InputError(m.texture_path, "texture not found; cannot copy it beside " + ply_path);
  if (fs::exists(dest, ec) && fs::equivalent(src, dest, ec)) return name;
  write_atomically(dest.string(), [&](const std::string& tmp) {
    fs::copy_file(src, tmp, fs::copy_options::overwrite_existing);
  });
  return name;
}

void put_le(std::string& buf, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  if constexpr (host_little_endian()) {
    buf.append(c, n);
  } else {
    for (std::size_t i = 0; i < n; ++i) buf.push_back(c[n - 1 - i]);
  }
}

}  // namespace

void write_ply(const std::string& path, const TriangleSoup& soup, const std::vector<FaceIntProperty>& face_properties) {
  const std::size_t nf = soup.num_faces();
  for (const auto& [name, values] : face_properties) {
    if (values.size() != nf)
      throw std::invalid_argument("write_ply: face property '" + name + "' has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(nf) + " faces");
    if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos || name == "vertex_indices" || name == "texcoord")
      throw std::invalid_argument("write_ply: invalid face property name '" + name + "'");
  }
  if (soup.has_uvs() && soup.corner_uvs.size() != 3 * nf)
    throw std::invalid_argument("write_ply: corner_uvs has " + std::to_string(soup.corner_uvs.size()) + " entries for " +
                                std::to_string(nf) + " faces");
  if (soup.num_vertices() > static_cast<std::size_t>(std::numeric_limits<int32_t>::max()))
    throw std::invalid_argument("write_ply: too many vertices for int indices");
  for (const Tri& t : soup.triangles)
    for (uint32_t v : t)
      if (v >= soup.num_vertices()) throw std::invalid_argument("write_ply: vertex index out of range");

  std::string texture_name;
  if (!soup.materials.empty() && soup.materials[0].textured()) {
    texture_name = place_texture(path, soup.materials[0]);
    if (texture_name.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument("write_ply: texture file name contains a line break");
  }

  std::ostringstream hs;
  hs << "ply\nformat binary_little_endian 1.0\ncomment Written by owtbuild\n";
  if (!texture_name.empty()) hs << "comment TextureFile " << texture_name << "\n";
  hs << "element vertex " << soup.num_vertices() << "\nproperty double x\nproperty double y\nproperty double z\n";
  hs << "element face " << nf << "\nproperty list uchar int vertex_indices\n";
  for (const auto& fp : face_properties) hs << "property int " << fp.first << "\n";
  if (soup.has_uvs()) hs << "property list uchar float texcoord\n";
  hs << "end_header\n";
  const std::string header = hs.str();

  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) throw std::runtime_error("cannot open " + tmp + " for writing");
    os.write(header.data(), static_cast<std::streamsize>(header.size()));
    std::string buf;
    constexpr std::size_t kFlush = 1 << 20;
    buf.reserve(kFlush + 256);
    auto flush = [&](bool force) {
      if (buf.size() >= kFlush || force) {
        os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
        buf.clear();
      }
    };
    for (const Vec3& p : soup.positions) {
      put_le(buf, &p.x, 8);
      put_le(buf, &p.y, 8);
      put_le(buf, &p.z, 8);
      flush(false);
    }
    for (std::size_t f = 0; f < nf; ++f) {
      buf.push_back(3);
      for (uint32_t v : soup.triangles[f]) {
        int32_t i = static_cast<int32_t>(v);
        put_le(buf, &i, 4);
      }
      for (const auto& fp : face_properties) put_le(buf, &fp.second[f], 4);
      if (soup.has_uvs()) {
        buf.push_back(6);
        for (int k = 0; k < 3; ++k) {
          const Vec2f& uv = soup.corner_uvs[3 * f + k];
          put_le(buf, &uv.u, 4);
          put_le(buf, &uv.v, 4);
        }
      }
      flush(false);
    }
    flush(true);
    os.close();
    if (!os) throw std::runtime_error("write failed: " + tmp);
  });
}

}  // namespace owt
