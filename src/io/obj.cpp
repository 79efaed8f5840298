// OBJ + MTL reader (fast single-pass scanner) and OBJ + MTL writer.
//
// Reader: v, vt, f (v, v/vt, v/vt/vn, v//vn; negative = relative indices; polygons are
// ear-clipped in their plane), usemtl, mtllib; other statements are ignored. Errors name the file and line.
#include "text_scan.hpp"

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>
#include <owt/output.hpp>
#include <owt/polygon.hpp>

#include <cmath>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unordered_map>

namespace fs = std::filesystem;

namespace owt {

namespace {

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (scan::is_space(s[a]) || s[a] == '\n')) ++a;
  while (b > a && (scan::is_space(s[b - 1]) || s[b - 1] == '\n')) --b;
  return std::string(s.substr(a, b - a));
}

bool printable(std::string_view s) {
  for (unsigned char c : s)
    if (c < 0x20 && c != '\t') return false;
  return true;
}

// map_Kd [options] filename: skip option flags and their numeric / on|off arguments.
std::string texture_file_from_map_statement(std::string_view rest) {
  std::string s = trim(rest);
  std::size_t pos = 0;
  while (pos < s.size() && s[pos] == '-') {
    std::size_t sp = s.find_first_of(" \t", pos);
    if (sp == std::string::npos) return {};
    pos = s.find_first_not_of(" \t", sp);
    // Arguments: numbers or on/off, then the next token.
    while (pos != std::string::npos && pos < s.size()) {
      std::size_t e = s.find_first_of(" \t", pos);
      std::string tok = s.substr(pos, e == std::string::npos ? std::string::npos : e - pos);
      double d;
      bool numeric = !tok.empty() && scan::parse_double(tok.data(), tok.data() + tok.size(), d) == tok.data() + tok.size();
      if (!(numeric || tok == "on" || tok == "off") || e == std::string::npos) break;
      pos = s.find_first_not_of(" \t", e);
    }
    if (pos == std::string::npos) return {};
  }
  return s.substr(pos);
}

/// Line `l` starts with keyword `k` followed by white space.
inline bool has_keyword(std::string_view l, std::string_view k) {
  return l.size() > k.size() && l.substr(0, k.size()) == k && scan::is_space(l[k.size()]);
}

std::string resolve_checked(const std::string& name, const std::string& dir, const std::string& root,
                            const std::string& file, std::size_t line, const char* what) {
  std::string n = name;
  for (char& c : n)
    if (c == '\\') c = '/';  // Windows-written productions
  fs::path p = fs::path(n).is_absolute() ? fs::path(n) : fs::path(dir) / n;
  p = p.lexically_normal();
  if (!path_is_inside(p.string(), root))
    throw InputError(file, "line " + std::to_string(line) + ": " + what + " '" + name +
                               "' points outside the production folder " + root + " (refused)");
  return p.string();
}

}  // namespace

std::vector<Material> parse_mtl(std::string_view text, const std::string& file, const std::string& dir,
                                const std::string& root_dir, std::vector<std::string>* warnings,
                                bool check_textures) {
  std::vector<Material> out;
  const char* begin = text.data();
  const char* end = begin + text.size();
  const char* p = begin;
  std::size_t line = 0;
  while (p < end) {
    ++line;
    const char* le = scan::line_end(p, end);
    const char* q = scan::skip_space(p, le);
    std::string_view l(q, std::size_t(le - q));
    if (!printable(trim(l))) throw InputError(file, "line " + std::to_string(line) + ": binary data in MTL file");
    if (has_keyword(l, "newmtl")) {
      Material m;
      m.name = trim(l.substr(6));
      out.push_back(m);
    } else if (has_keyword(l, "Kd")) {
      if (out.empty()) throw InputError(file, "line " + std::to_string(line) + ": Kd before newmtl");
      const char* r = q + 2;
      for (int i = 0; i < 3; ++i) {
        double v;
        r = scan::skip_space(r, le);
        const char* nr = scan::parse_double(r, le, v);
        if (!nr || !std::isfinite(v)) throw InputError(file, "line " + std::to_string(line) + ": malformed Kd");
        out.back().diffuse[i] = float(v);
        r = nr;
      }
    } else if (has_keyword(l, "map_Kd")) {
      if (out.empty()) throw InputError(file, "line " + std::to_string(line) + ": map_Kd before newmtl");
      std::string name = texture_file_from_map_statement(l.substr(6));
      if (name.empty()) throw InputError(file, "line " + std::to_string(line) + ": map_Kd without a file name");
      std::string path = resolve_checked(name, dir, root_dir, file, line, "map_Kd");
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) {
        if (warnings) warnings->push_back(path + ": texture missing (referenced by " + file + "); material '" +
                                          out.back().name + "' left untextured");
      } else if (check_textures) {
        std::string problem = probe_image(path);
        if (!problem.empty()) {
          if (warnings) warnings->push_back(path + ": unreadable texture (" + problem + "); material '" +
                                            out.back().name + "' left untextured");
        } else {
          out.back().texture_path = path;
        }
      } else {
        out.back().texture_path = path;
      }
    }
    p = le < end ? le + 1 : end;
  }
  return out;
}

namespace {

/// The polygon of one f statement: (vertex, uv) per corner, uv -1 when none.
using FaceCorners = std::vector<std::pair<int64_t, int64_t>>;

/// Appends triangle (a, b, c) of `poly` with its corner uvs and material.
inline void add_triangle(const FaceCorners& poly, std::size_t a, std::size_t b, std::size_t c, int32_t material,
                         TriangleSoup& soup, std::vector<int64_t>& face_vt) {
  soup.triangles.push_back({uint32_t(poly[a].first), uint32_t(poly[b].first), uint32_t(poly[c].first)});
  face_vt.push_back(poly[a].second);
  face_vt.push_back(poly[b].second);
  face_vt.push_back(poly[c].second);
  soup.face_material.push_back(material);
}

/// n-gons (e.g. model OBJs with non-convex walls): ear clipping in their plane; a degenerate
/// polygon falls back to a fan so no face is lost silently.
void add_ngon(const FaceCorners& poly, int32_t material, TriangleSoup& soup, std::vector<int64_t>& face_vt) {
  std::vector<Vec3> corners(poly.size());
  for (std::size_t k = 0; k < poly.size(); ++k) corners[k] = soup.positions[std::size_t(poly[k].first)];
  auto tris = triangulate_polygon_indices(corners);
  if (tris.size() == poly.size() - 2)
    for (const auto& t : tris) add_triangle(poly, t[0], t[1], t[2], material, soup, face_vt);
  else
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) add_triangle(poly, 0, k, k + 1, material, soup, face_vt);
}

/// Appends the triangles of a face of 3 to 4096 corners.
inline void add_polygon(const FaceCorners& poly, int32_t material, TriangleSoup& soup, std::vector<int64_t>& face_vt) {
  if (poly.size() == 3)
    add_triangle(poly, 0, 1, 2, material, soup, face_vt);
  else
    add_ngon(poly, material, soup, face_vt);
}

/// `usemtl name`: the index of the material; a name no mtllib defined becomes a new untextured
/// material (with a warning).
int32_t use_material(const std::string& name, const std::string& file, TriangleSoup& soup,
                     std::unordered_map<std::string, int32_t>& material_index, std::vector<std::string>* warnings) {
  auto it = material_index.find(name);
  if (it == material_index.end()) {
    if (warnings) warnings->push_back(file + ": usemtl '" + name + "' is not defined in any mtllib");
    Material m;
    m.name = name;
    it = material_index.emplace(name, int32_t(soup.materials.size())).first;
    soup.materials.push_back(m);
  }
  return it->second;
}

/// `mtllib name` at `line`: adds the library's materials not defined yet (a missing library
/// is a warning; one outside `root` is an InputError).
void load_mtllib(const std::string& name, std::size_t line, const std::string& file, const std::string& dir,
                 const std::string& root, bool check_textures, TriangleSoup& soup,
                 std::unordered_map<std::string, int32_t>& material_index, std::vector<std::string>* warnings) {
  std::string path = resolve_checked(name, dir, root, file, line, "mtllib");
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    if (warnings) warnings->push_back(path + ": material library missing (referenced by " + file +
                                      "); faces left untextured");
    return;
  }
  std::string mtl = read_file_bytes(path);
  for (Material& m : parse_mtl(mtl, path, fs::path(path).parent_path().string(), root, warnings, check_textures)) {
    if (material_index.count(m.name)) continue;
    material_index.emplace(m.name, int32_t(soup.materials.size()));
    soup.materials.push_back(std::move(m));
  }
}

/// Statements the reader skips: vn, vp, groups, smoothing groups, lines, points, free-form.
bool ignored_statement(std::string_view l) {
  if (l.empty()) return true;
  const char c0 = l[0];
  return c0 == 'v' || c0 == 'g' || c0 == 'o' || c0 == 's' || c0 == 'l' || c0 == 'p' || has_keyword(l, "cstype") ||
         has_keyword(l, "deg") || has_keyword(l, "curv") || has_keyword(l, "parm") || has_keyword(l, "end");
}

/// The error for a line that is no OBJ statement the reader knows.
std::string bad_statement_problem(std::string_view l) {
  if (!printable(l)) return "binary data in OBJ file";
  return "unknown statement '" + trim(l.substr(0, std::min<std::size_t>(l.size(), 24))) + "'";
}

/// Per-corner uvs from the vt indices (-1: none, (0, 0)).
void attach_corner_uvs(const std::vector<Vec2f>& uvs, const std::vector<int64_t>& face_vt, TriangleSoup& soup) {
  soup.corner_uvs.resize(face_vt.size());
  for (std::size_t i = 0; i < face_vt.size(); ++i)
    soup.corner_uvs[i] = face_vt[i] >= 0 ? uvs[std::size_t(face_vt[i])] : Vec2f{0, 0};
}

}  // namespace

// The v / vt / f scanning stays inline in the one loop below: it runs once per line of
// production OBJs of millions of lines, and splitting it would pass the reader state through
// calls in the innermost loop. The per-statement work off that path (materials, n-gons,
// unknown statements, the corner uvs) is in the helpers above.
TriangleSoup parse_obj(std::string_view text, const std::string& file, const std::string& dir,
                       std::vector<std::string>* warnings, const ObjParseOptions& options) {
  const std::string root = options.root_dir.empty() ? dir : options.root_dir;
  TriangleSoup soup;
  std::vector<Vec2f> uvs;
  std::vector<int64_t> face_vt;  // per corner vt index, -1 none
  bool any_vt = false;
  std::unordered_map<std::string, int32_t> material_index;
  int32_t current_material = -1;
  bool any_material = false;

  const char* begin = text.data();
  const char* end = begin + text.size();
  const char* p = begin;
  soup.positions.reserve(text.size() / 80);
  soup.triangles.reserve(text.size() / 60);

  auto fail = [&](const char* at, const std::string& problem) -> void {
    throw InputError(file, "line " + std::to_string(scan::line_of(begin, at)) + ": " + problem);
  };
  FaceCorners poly;  // the current f statement

  while (p < end) {
    const char* q = scan::skip_space(p, end);
    if (q >= end) break;
    const char c0 = *q;
    if (c0 == '\n') { p = q + 1; continue; }
    if (c0 == '#') { p = scan::skip_line(q, end); continue; }
    const char c1 = q + 1 < end ? q[1] : '\n';
    if (c0 == 'v' && scan::is_space(c1)) {
      Vec3 v;
      const char* r = q + 2;
      for (int i = 0; i < 3; ++i) {
        r = scan::skip_space(r, end);
        const char* nr = scan::parse_double(r, end, v[i]);
        if (!nr) fail(q, "malformed vertex");
        r = nr;
      }
      if (!is_finite(v)) fail(q, "vertex coordinate is NaN or infinite");
      soup.positions.push_back(v);
      // Optional w or vertex colour: ignore the rest of the line, but reject binary junk.
      r = scan::skip_space(r, end);
      if (r < end && *r != '\n' && !(scan::is_digit(*r) || *r == '-' || *r == '+' || *r == '.' || *r == '#'))
        fail(q, "malformed vertex");
      p = scan::skip_line(r, end);
    } else if (c0 == 'v' && c1 == 't' && q + 2 < end && scan::is_space(q[2])) {
      double u = 0, v = 0;
      const char* r = scan::skip_space(q + 3, end);
      const char* nr = scan::parse_double(r, end, u);
      if (!nr) fail(q, "malformed texture coordinate");
      r = scan::skip_space(nr, end);
      nr = scan::parse_double(r, end, v);
      if (!nr) v = 0, nr = r;  // 1D texture coordinate
      if (!std::isfinite(u) || !std::isfinite(v)) fail(q, "texture coordinate is NaN or infinite");
      uvs.push_back({float(u), float(v)});
      p = scan::skip_line(nr, end);
    } else if (c0 == 'f' && scan::is_space(c1)) {
      poly.clear();
      const char* r = q + 2;
      const int64_t nv = int64_t(soup.positions.size()), nt = int64_t(uvs.size());
      for (;;) {
        r = scan::skip_space(r, end);
        if (r >= end || *r == '\n' || *r == '#') break;
        int64_t vi, ti = 0;
        const char* nr = scan::parse_int(r, end, vi);
        if (!nr) fail(q, "malformed face");
        r = nr;
        if (r < end && *r == '/') {
          ++r;
          if (r < end && *r != '/') {
            nr = scan::parse_int(r, end, ti);
            if (!nr) fail(q, "malformed face texture index");
            r = nr;
          }
          if (r < end && *r == '/') {
            ++r;
            int64_t ni;
            nr = scan::parse_int(r, end, ni);
            if (!nr) fail(q, "malformed face normal index");
            r = nr;
          }
        }
        if (r < end && !scan::is_space(*r) && *r != '\n' && *r != '#') fail(q, "malformed face");
        int64_t v = vi > 0 ? vi - 1 : nv + vi;
        if (vi == 0 || v < 0 || v >= nv)
          fail(q, "vertex index " + std::to_string(vi) + " out of range (" + std::to_string(nv) + " vertices so far)");
        int64_t t = -1;
        if (ti != 0) {
          t = ti > 0 ? ti - 1 : nt + ti;
          if (t < 0 || t >= nt)
            fail(q, "texture index " + std::to_string(ti) + " out of range (" + std::to_string(nt) + " so far)");
          any_vt = true;
        }
        poly.emplace_back(v, t);
      }
      if (poly.size() < 3) fail(q, "face with fewer than 3 vertices");
      if (poly.size() > 4096) fail(q, "face with more than 4096 vertices");
      add_polygon(poly, current_material, soup, face_vt);
      p = scan::skip_line(r, end);
    } else {
      const char* le = scan::line_end(q, end);
      std::string_view l(q, std::size_t(le - q));
      if (has_keyword(l, "usemtl")) {
        current_material = use_material(trim(l.substr(6)), file, soup, material_index, warnings);
        any_material = true;
      } else if (has_keyword(l, "mtllib")) {
        load_mtllib(trim(l.substr(6)), scan::line_of(begin, q), file, dir, root, options.check_textures, soup,
                    material_index, warnings);
      } else if (!ignored_statement(l)) {
        fail(q, bad_statement_problem(l));
      }
      p = le < end ? le + 1 : end;
    }
  }
  if (any_vt) attach_corner_uvs(uvs, face_vt, soup);
  if (!any_material) soup.face_material.clear();
  return soup;
}

TriangleSoup read_obj(const std::string& path, std::vector<std::string>* warnings, const ObjParseOptions& options) {
  std::string text = read_file_bytes(path);
  std::string dir = fs::absolute(fs::path(path)).parent_path().lexically_normal().string();
  return parse_obj(text, path, dir, warnings, options);
}

namespace {

void copy_texture_beside(const Material& m, const fs::path& dir, std::string& out_name) {
  if (m.texture_data) {
    const std::string& d = *m.texture_data;
    bool png = d.size() >= 4 && static_cast<unsigned char>(d[0]) == 0x89 && d[1] == 'P';
    out_name = m.name + (png ? ".png" : ".jpg");
    write_atomically((dir / out_name).string(), [&](const std::string& tmp) {
      std::ofstream o(tmp, std::ios::binary);
      o.write(d.data(), std::streamsize(d.size()));
      if (!o) throw std::runtime_error(tmp + ": write failed");
    });
    return;
  }
  fs::path src(m.texture_path);
  out_name = src.filename().string();
  fs::path dst = dir / out_name;
  std::error_code ec;
  if (fs::exists(dst, ec) && fs::equivalent(src, dst, ec)) return;
  write_atomically(dst.string(), [&](const std::string& tmp) { fs::copy_file(src, tmp, fs::copy_options::overwrite_existing); });
}

std::string mtl_name(std::string s) {
  for (char& c : s)
    if (scan::is_space(c) || c == '\n') c = '_';
  return s.empty() ? std::string("material") : s;
}

}  // namespace

void write_obj(const std::string& path, const TriangleSoup& soup) {
  fs::path obj_path(path);
  fs::path dir = obj_path.parent_path().empty() ? fs::path(".") : obj_path.parent_path();
  fs::create_directories(dir);
  const std::string stem = obj_path.stem().string();
  const bool have_materials = soup.has_materials() && !soup.materials.empty();
  if (have_materials) {
    std::string mtl;
    for (std::size_t m = 0; m < soup.materials.size(); ++m) {
      const Material& mat = soup.materials[m];
      char buf[256];
      std::snprintf(buf, sizeof buf, "newmtl %s\nKa 1 1 1\nKd %g %g %g\nKs 0 0 0\nd 1\nillum 1\n",
                    mtl_name(mat.name).c_str(), mat.diffuse[0], mat.diffuse[1], mat.diffuse[2]);
      mtl += buf;
      if (mat.textured()) {
        std::string tex;
        copy_texture_beside(mat, dir, tex);
        mtl += "map_Kd " + tex + "\n";
      }
      mtl += "\n";
    }
    write_atomically((dir / (stem + ".mtl")).string(), [&](const std::string& tmp) {
      std::ofstream o(tmp, std::ios::binary);
      o << mtl;
      if (!o) throw std::runtime_error(tmp + ": write failed");
    });
  }
  write_atomically(path, [&](const std::string& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw std::runtime_error(tmp + ": cannot create");
    std::vector<char> buffer(1 << 20);
    std::setvbuf(f, buffer.data(), _IOFBF, buffer.size());
    if (have_materials) std::fprintf(f, "mtllib %s.mtl\n", stem.c_str());
    // Numbers via std::to_chars (shortest text that reads back to the same value; several
    // times faster than printf's %.17g) into a chunk that is flushed when nearly full.
    std::string chunk;
    chunk.reserve(1 << 20);
    char num[64];
    auto put = [&](const char* lit) { chunk += lit; };
    auto put_num = [&](auto value) {
      auto r = std::to_chars(num, num + sizeof num, value);
      chunk.append(num, r.ptr);
    };
    auto flush = [&](bool force) {
      if (force || chunk.size() > (1u << 20) - 256) {
        std::fwrite(chunk.data(), 1, chunk.size(), f);
        chunk.clear();
      }
    };
    for (const Vec3& v : soup.positions) {
      put("v ");
      put_num(v.x);
      put(" ");
      put_num(v.y);
      put(" ");
      put_num(v.z);
      put("\n");
      flush(false);
    }
    for (const Vec2f& t : soup.corner_uvs) {
      put("vt ");
      put_num(t.u);
      put(" ");
      put_num(t.v);
      put("\n");
      flush(false);
    }
    int32_t current = -2;
    const bool uvs = soup.has_uvs();
    for (std::size_t i = 0; i < soup.triangles.size(); ++i) {
      if (have_materials && soup.face_material[i] != current) {
        current = soup.face_material[i];
        if (current >= 0) {
          put("usemtl ");
          chunk += mtl_name(soup.materials[current].name);
          put("\n");
        }
      }
      const Tri& t = soup.triangles[i];
      put("f");
      for (int k = 0; k < 3; ++k) {
        put(" ");
        put_num(t[k] + 1);
        if (uvs) {
          put("/");
          put_num(3 * i + k + 1);
        }
      }
      put("\n");
      flush(false);
    }
    flush(true);
    bool bad = std::ferror(f) != 0;
    if (std::fclose(f) != 0 || bad) throw std::runtime_error(tmp + ": write failed");
  });
}

}  // namespace owt
