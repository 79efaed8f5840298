/// Bare earth for the segmentation: height-field grid queries, reading a bare-earth mesh or a
/// float GeoTIFF DEM (OpenImageIO for the pixels, our own IFD scan for the GeoTIFF tags, which
/// OIIO 2.4 on Debian does not expose), and estimation from the surface mesh by a progressive
/// morphological filter (Zhang et al. 2003) over a per-cell minimum-height raster.
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/segment.hpp>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <queue>

namespace owt {

double BareEarth::height(double x, double y) const {
  if (empty()) return std::numeric_limits<double>::quiet_NaN();
  double fx = (x - x0) / cell, fy = (y - y0) / cell;
  fx = std::clamp(fx, 0.0, double(nx - 1));
  fy = std::clamp(fy, 0.0, double(ny - 1));
  int i = std::min(int(fx), std::max(nx - 2, 0)), j = std::min(int(fy), std::max(ny - 2, 0));
  double tx = fx - i, ty = fy - j;
  auto at = [&](int a, int b) { return double(z[std::size_t(std::min(b, ny - 1)) * nx + std::min(a, nx - 1)]); };
  return (1 - ty) * ((1 - tx) * at(i, j) + tx * at(i + 1, j)) + ty * ((1 - tx) * at(i, j + 1) + tx * at(i + 1, j + 1));
}

namespace {

/// Fills NaN cells: nearest known value (multi-source BFS), then Gauss–Seidel harmonic
/// relaxation of the filled cells (known cells fixed). All NaN: the grid is set to 0.
void fill_holes(std::vector<float>& z, int nx, int ny, int iterations = 200) {
  const std::size_t n = z.size();
  std::vector<char> known(n, 0);
  std::vector<int> dist(n, -1);
  std::queue<std::size_t> q;
  for (std::size_t k = 0; k < n; ++k)
    if (std::isfinite(z[k])) { known[k] = 1; dist[k] = 0; q.push(k); }
  if (q.empty()) { std::fill(z.begin(), z.end(), 0.f); return; }
  if (q.size() == n) return;
  while (!q.empty()) {
    std::size_t k = q.front(); q.pop();
    int i = int(k % nx), j = int(k / nx);
    const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
    for (int t = 0; t < 4; ++t) {
      int a = i + di[t], b = j + dj[t];
      if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
      std::size_t m = std::size_t(b) * nx + a;
      if (dist[m] >= 0) continue;
      dist[m] = dist[k] + 1;
      z[m] = z[k];
      q.push(m);
    }
  }
  std::vector<std::size_t> unknown;
  for (std::size_t k = 0; k < n; ++k) if (!known[k]) unknown.push_back(k);
  for (int it = 0; it < iterations; ++it) {
    double change = 0;
    for (std::size_t k : unknown) {
      int i = int(k % nx), j = int(k / nx);
      double s = 0; int c = 0;
      if (i > 0) { s += z[k - 1]; ++c; }
      if (i + 1 < nx) { s += z[k + 1]; ++c; }
      if (j > 0) { s += z[k - nx]; ++c; }
      if (j + 1 < ny) { s += z[k + nx]; ++c; }
      float v = float(s / c);
      change = std::max(change, double(std::fabs(v - z[k])));
      z[k] = v;
    }
    if (change < 1e-3) break;
  }
}

/// Sliding-window min (or max) of radius r along rows then columns (monotone deques, O(n)).
void minmax_filter(std::vector<float>& z, int nx, int ny, int r, bool take_min) {
  auto better = [take_min](float a, float b) { return take_min ? a <= b : a >= b; };
  std::vector<float> line, out;
  std::deque<int> dq;
  auto run = [&](int len) {
    out.assign(len, 0.f);
    dq.clear();
    int next = 0;
    for (int c = 0; c < len; ++c) {
      int hi = std::min(len - 1, c + r);
      while (next <= hi) {
        while (!dq.empty() && better(line[next], line[dq.back()])) dq.pop_back();
        dq.push_back(next++);
      }
      while (dq.front() < c - r) dq.pop_front();
      out[c] = line[dq.front()];
    }
  };
  line.resize(nx);
  for (int j = 0; j < ny; ++j) {
    std::copy(z.begin() + std::size_t(j) * nx, z.begin() + std::size_t(j + 1) * nx, line.begin());
    run(nx);
    std::copy(out.begin(), out.end(), z.begin() + std::size_t(j) * nx);
  }
  line.resize(ny);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) line[j] = z[std::size_t(j) * nx + i];
    run(ny);
    for (int j = 0; j < ny; ++j) z[std::size_t(j) * nx + i] = out[j];
  }
}

BareEarth make_grid(const Box3& box, double cell) {
  if (!(cell > 0)) throw UsageError("bare earth: cell size must be > 0");
  BareEarth g;
  g.cell = cell;
  g.x0 = box.min.x;
  g.y0 = box.min.y;
  double cells = (box.max.x - box.min.x) / cell * ((box.max.y - box.min.y) / cell);
  if (cells > 4e8) throw UsageError("bare earth: grid too large for cell " + std::to_string(cell) + " m");
  g.nx = int(std::floor((box.max.x - box.min.x) / cell)) + 1;
  g.ny = int(std::floor((box.max.y - box.min.y) / cell)) + 1;
  g.z.assign(std::size_t(g.nx) * g.ny, std::numeric_limits<float>::quiet_NaN());
  return g;
}

// --- GeoTIFF tags (first IFD, classic TIFF) ---
struct GeoTags {
  std::vector<double> scale, tiepoint, transform;
  bool has_nodata = false;
  double nodata = 0;
};

GeoTags read_geotiff_tags(const std::string& path) {
  std::string b = read_file_bytes(path);
  auto fail = [&](const std::string& why) -> GeoTags { throw InputError(path, why); };
  if (b.size() < 8) return fail("not a TIFF file");
  bool le = b[0] == 'I' && b[1] == 'I';
  if (!le && !(b[0] == 'M' && b[1] == 'M')) return fail("not a TIFF file");
  auto u16 = [&](std::size_t o) -> uint32_t {
    if (o + 2 > b.size()) throw InputError(path, "truncated TIFF");
    auto c0 = uint8_t(b[o]), c1 = uint8_t(b[o + 1]);
    return le ? (c0 | (c1 << 8)) : ((c0 << 8) | c1);
  };
  auto u32 = [&](std::size_t o) -> uint32_t {
    return le ? (u16(o) | (u16(o + 2) << 16)) : ((u16(o) << 16) | u16(o + 2));
  };
  auto f64 = [&](std::size_t o) -> double {
    if (o + 8 > b.size()) throw InputError(path, "truncated TIFF");
    uint64_t v = 0;
    for (int k = 0; k < 8; ++k) {
      uint64_t c = uint8_t(b[o + k]);
      v |= le ? (c << (8 * k)) : (c << (8 * (7 - k)));
    }
    double d;
    std::memcpy(&d, &v, 8);
    return d;
  };
  uint32_t magic = u16(2);
  if (magic == 43) return fail("BigTIFF DEMs are not supported");
  if (magic != 42) return fail("not a TIFF file");
  std::size_t ifd = u32(4);
  uint32_t n = u16(ifd);
  GeoTags t;
  for (uint32_t k = 0; k < n; ++k) {
    std::size_t e = ifd + 2 + 12 * std::size_t(k);
    uint32_t tag = u16(e), type = u16(e + 2), count = u32(e + 4);
    auto doubles = [&]() {
      std::vector<double> v;
      if (type != 12) throw InputError(path, "GeoTIFF tag " + std::to_string(tag) + " is not DOUBLE");
      if (count > 4096) throw InputError(path, "GeoTIFF tag too long");
      std::size_t o = u32(e + 8);
      for (uint32_t c = 0; c < count; ++c) v.push_back(f64(o + 8 * std::size_t(c)));
      return v;
    };
    if (tag == 33550) t.scale = doubles();
    else if (tag == 33922) t.tiepoint = doubles();
    else if (tag == 34264) t.transform = doubles();
    else if (tag == 42113 && type == 2) {
      std::size_t o = count <= 4 ? e + 8 : u32(e + 8);
      if (o + count > b.size()) return fail("truncated TIFF");
      std::string s(b.data() + o, count);
      s = s.c_str();
      try { t.nodata = std::stod(s); t.has_nodata = true; } catch (...) {}
    }
  }
  return t;
}

BareEarth read_geotiff_dem(const std::string& path) {
  GeoTags tags = read_geotiff_tags(path);
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw InputError(path, "cannot open as an image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  int w = spec.width, h = spec.height;
  if (w < 1 || h < 1 || double(w) * h > 4e8) throw InputError(path, "bad DEM size");
  std::vector<float> px(std::size_t(w) * h);
  if (!in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, px.data()))
    throw InputError(path, "cannot read the DEM pixels: " + in->geterror());
  in->close();
  // pixel (i, j) centre -> model: x = ox + (i + 0.5) sx, y = oy - (j + 0.5) sy (north up)
  double sx = 0, sy = 0, ox = 0, oy = 0;
  if (tags.transform.size() == 16) {
    const auto& m = tags.transform;
    if (std::fabs(m[1]) > 1e-12 || std::fabs(m[4]) > 1e-12)
      throw InputError(path, "rotated GeoTIFF DEMs are not supported");
    sx = m[0]; sy = -m[5]; ox = m[3]; oy = m[7];
  } else if (tags.scale.size() >= 2 && tags.tiepoint.size() >= 6) {
    sx = tags.scale[0]; sy = tags.scale[1];
    ox = tags.tiepoint[3] - tags.tiepoint[0] * sx;
    oy = tags.tiepoint[4] + tags.tiepoint[1] * sy;
  } else {
    throw InputError(path, "no GeoTIFF georeferencing (ModelPixelScale + ModelTiepoint or ModelTransformation)");
  }
  if (!(sx > 0) || !(std::fabs(sy) > 0) || std::fabs(std::fabs(sx) - std::fabs(sy)) > 1e-6 * std::fabs(sx))
    throw InputError(path, "DEM pixels must be square and positive");
  BareEarth g;
  g.cell = sx;
  g.nx = w;
  g.ny = h;
  g.x0 = ox + 0.5 * sx;
  g.z.resize(px.size());
  // Grid rows go up in y; the raster's go down when sy > 0 (north-up).
  bool flip = sy > 0;
  g.y0 = flip ? oy - (h - 0.5) * sy : oy + 0.5 * (-sy);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      float v = px[std::size_t(j) * w + i];
      if (tags.has_nodata && v == float(tags.nodata)) v = std::numeric_limits<float>::quiet_NaN();
      if (!std::isfinite(v) || std::fabs(v) > 1e7) v = std::numeric_limits<float>::quiet_NaN();
      int row = flip ? h - 1 - j : j;
      g.z[std::size_t(row) * w + i] = v;
    }
  bool any = std::any_of(g.z.begin(), g.z.end(), [](float v) { return std::isfinite(v); });
  if (!any) throw InputError(path, "the DEM has no valid height");
  fill_holes(g.z, g.nx, g.ny);
  return g;
}

std::string lower_ext(const std::string& path) {
  auto dot = path.find_last_of('.');
  std::string e = dot == std::string::npos ? "" : path.substr(dot + 1);
  for (auto& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

BareEarth bare_earth_from_mesh(const TriangleSoup& soup, double cell) {
  if (soup.num_faces() == 0) return {};
  BareEarth g = make_grid(soup.bbox(), cell);
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if (std::fabs(det) < 1e-12) continue;
    int i0 = std::max(0, int(std::ceil((std::min({a.x, b.x, c.x}) - g.x0) / cell)));
    int i1 = std::min(g.nx - 1, int(std::floor((std::max({a.x, b.x, c.x}) - g.x0) / cell)));
    int j0 = std::max(0, int(std::ceil((std::min({a.y, b.y, c.y}) - g.y0) / cell)));
    int j1 = std::min(g.ny - 1, int(std::floor((std::max({a.y, b.y, c.y}) - g.y0) / cell)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        double x = g.x0 + i * cell, y = g.y0 + j * cell;
        double l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
        double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
        double l0 = 1 - l1 - l2;
        const double e = -1e-9;
        if (l0 < e || l1 < e || l2 < e) continue;
        float zv = float(l0 * a.z + l1 * b.z + l2 * c.z);
        float& dst = g.z[std::size_t(j) * g.nx + i];
        if (!(dst >= zv)) dst = zv;
      }
  }
  fill_holes(g.z, g.nx, g.ny);
  return g;
}

BareEarth read_bare_earth(const std::string& path, const BareEarthParams& params) {
  std::string ext = lower_ext(path);
  if (ext == "tif" || ext == "tiff") return read_geotiff_dem(path);
  TriangleSoup soup;
  std::vector<std::string> warnings;
  if (ext == "obj") {
    ObjParseOptions opt;
    opt.check_textures = false;
    soup = read_obj(path, &warnings, opt);
  } else if (ext == "ply") {
    soup = read_ply(path, &warnings).soup;
  } else {
    throw InputError(path, "unsupported bare-earth format (use .obj, .ply or a float GeoTIFF .tif)");
  }
  if (soup.num_faces() == 0) throw InputError(path, "the bare-earth mesh has no faces");
  return bare_earth_from_mesh(soup, params.cell);
}

BareEarth estimate_bare_earth(const TriangleSoup& soup, const BareEarthParams& p) {
  if (!(p.cell > 0) || !(p.max_window > 0) || !(p.slope >= 0) || !(p.dh0 >= 0) || !(p.dh_max >= p.dh0))
    throw UsageError("bare earth: need cell > 0, max_window > 0, slope >= 0, 0 <= dh0 <= dh_max");
  if (soup.num_faces() == 0) return {};
  BareEarth g = make_grid(soup.bbox(), p.cell);
  // Per-cell minimum over face corners and centroids (walls bring their foot into the cell).
  auto put = [&](const Vec3& v) {
    int i = int(std::lround((v.x - g.x0) / p.cell)), j = int(std::lround((v.y - g.y0) / p.cell));
    if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return;
    float& dst = g.z[std::size_t(j) * g.nx + i];
    if (!(dst <= v.z)) dst = float(v.z);
  };
  for (const auto& v : soup.positions) if (is_finite(v)) put(v);
  for (std::size_t f = 0; f < soup.num_faces(); ++f)
    put((soup.corner(f, 0) + soup.corner(f, 1) + soup.corner(f, 2)) / 3.0);
  fill_holes(g.z, g.nx, g.ny, 50);
  const std::vector<float> base = g.z;
  std::vector<char> nonground(base.size(), 0);
  std::vector<float> surf = base;
  int max_r = std::max(1, int(std::ceil(0.5 * p.max_window / p.cell)));
  int prev_w = 1;
  for (int k = 0;; ++k) {
    int r = k == 0 ? 1 : (1 << k);  // windows 3, 5, 9, 17, ... cells
    r = std::min(r, max_r);
    int w = 2 * r + 1;
    double dh = k == 0 ? p.dh0 : std::min(p.dh_max, p.slope * (w - prev_w) * p.cell + p.dh0);
    minmax_filter(surf, g.nx, g.ny, r, true);
    minmax_filter(surf, g.nx, g.ny, r, false);
    for (std::size_t c = 0; c < base.size(); ++c)
      if (base[c] - surf[c] > dh) nonground[c] = 1;
    prev_w = w;
    if (r >= max_r) break;
  }
  for (std::size_t c = 0; c < base.size(); ++c)
    g.z[c] = nonground[c] ? std::numeric_limits<float>::quiet_NaN() : base[c];
  fill_holes(g.z, g.nx, g.ny, 400);
  return g;
}

}  // namespace owt
