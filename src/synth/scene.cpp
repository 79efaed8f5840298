/// Scene model of the synthetic inset: presets, the noisy sloped terrain (value-noise octaves +
/// slope + flattened pads), buildings (rect / L / T / U footprints with flat, gable, hip or shed
/// roofs) as closed polygonal solids, and the geometry of the planted floaters and sinkers.
#include "synth/synth_internal.hpp"

#include <owt/error.hpp>

#include <algorithm>
#include <cmath>
#include <map>

namespace owt::synth {

Preset get_preset(const std::string& name) {
  Preset p;
  p.name = name;
  if (name == "tiny") {
    p.tiles_x = p.tiles_y = 2;
    p.tile_size = 15;
    p.edge = 0.5;
    p.min_buildings = p.max_buildings = 1;
    p.complex_shapes = true;
    p.max_slope = 0.04;
    p.relief = 0.6;
    p.holes_per_tile = 1;
    p.bowties_per_tile = 1;
    p.sinkers = 1;
    p.floaters = 2;
    p.atlas_max = 1024;
    p.max_height = 9;
  } else if (name == "easy") {
    p.tiles_x = p.tiles_y = 3;
    p.tile_size = 30;
    p.edge = 0.4;
    p.min_buildings = 1;
    p.max_buildings = 3;
  } else if (name == "hard") {
    p.tiles_x = p.tiles_y = 3;
    p.tile_size = 30;
    p.edge = 0.35;
    p.min_buildings = 3;
    p.max_buildings = 4;
    p.max_slope = 0.12;
    p.relief = 2.5;
    p.noise_sigma = 0.02;
    p.flip_rate = 0.02;
    p.holes_per_tile = 4;
    p.bowties_per_tile = 3;
    p.sinkers = 2;
    p.floaters = 6;
  } else if (name == "bench") {
    p.tiles_x = p.tiles_y = 6;
    p.tile_size = 30;
    p.edge = 0.25;
    p.min_buildings = p.max_buildings = 4;
    p.texel = 0.03;
    p.floaters = 6;
    p.sinkers = 2;
  } else if (name == "site") {
    return site_preset(120);
  } else {
    throw UsageError("unknown synth preset '" + name + "' (expected tiny, easy, hard, bench or site)");
  }
  return p;
}

Preset site_preset(double size) {
  if (!(size >= 40 && size <= 5000)) throw UsageError("synth: --size must be in [40, 5000] metres for the site preset");
  Preset p;
  p.name = "site";
  p.tiles_x = p.tiles_y = std::max(1, int(std::lround(size / 30.0)));
  p.tile_size = size / p.tiles_x;
  p.edge = 0.4;
  p.complex_shapes = true;
  p.max_slope = 0.04;
  p.relief = 2.0;
  p.holes_per_tile = 1;
  p.bowties_per_tile = 0;
  p.sinkers = 0;
  p.floaters = 0;
  p.max_height = 10;
  p.grid_spacing = 20;
  p.grid_jitter = 1.5;
  return p;
}

// ---------------------------------------------------------------- geometry helpers

bool point_in_polygon(const std::vector<P2>& poly, double x, double y) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const P2 &a = poly[i], &b = poly[j];
    if ((a[1] > y) != (b[1] > y)) {
      double xi = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
      if (x < xi) inside = !inside;
    }
  }
  return inside;
}

double distance_to_polygon_boundary(const std::vector<P2>& poly, double x, double y) {
  double best = INFINITY;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const P2 &a = poly[i], &b = poly[(i + 1) % poly.size()];
    double dx = b[0] - a[0], dy = b[1] - a[1];
    double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? std::clamp(((x - a[0]) * dx + (y - a[1]) * dy) / l2, 0.0, 1.0) : 0.0;
    double ex = x - a[0] - t * dx, ey = y - a[1] - t * dy;
    best = std::min(best, ex * ex + ey * ey);
  }
  return std::sqrt(best);
}

double polygon_area_3d(const std::vector<Vec3>& pts, Vec3* normal_out) {
  Vec3 n{0, 0, 0};
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 &a = pts[i], &b = pts[(i + 1) % pts.size()];
    n.x += (a.y - b.y) * (a.z + b.z);
    n.y += (a.z - b.z) * (a.x + b.x);
    n.z += (a.x - b.x) * (a.y + b.y);
  }
  double len = norm(n);
  if (normal_out) *normal_out = len > 0 ? n / len : Vec3{0, 0, 1};
  return 0.5 * len;
}

const char* face_type_name(FaceType t) {
  switch (t) {
    case FaceType::wall: return "wall";
    case FaceType::roof: return "roof";
    case FaceType::floor: return "floor";
  }
  return "wall";
}

// ---------------------------------------------------------------- terrain

double Terrain::raw(double x, double y) const {
  double z = z_base + gx * (x - cx) + gy * (y - cy);
  for (const auto& o : octaves) z += o.amp * (2.0 * value_noise(o.seed, x / o.wavelength, y / o.wavelength) - 1.0);
  return z;
}

double Terrain::height(double x, double y) const {
  double z = raw(x, y);
  for (const auto& p : pads) {
    if (x < p.xmin - p.r1 || x > p.xmax + p.r1 || y < p.ymin - p.r1 || y > p.ymax + p.r1) continue;
    double d = point_in_polygon(p.ring, x, y) ? 0.0 : distance_to_polygon_boundary(p.ring, x, y);
    if (d >= p.r1) continue;
    if (d <= p.r0) return p.z0;
    double t = (d - p.r0) / (p.r1 - p.r0);
    double w = t * t * (3 - 2 * t);
    return p.z0 + (z - p.z0) * w;
  }
  return z;
}

std::array<double, 4> Scene::tile_extent(int ix, int iy) const {
  double t = preset.tile_size, o = preset.overlap;
  return {std::max(0.0, ix * t - o), std::max(0.0, iy * t - o), std::min(size_x, (ix + 1) * t + o),
          std::min(size_y, (iy + 1) * t + o)};
}

int Scene::owner_tile(double x, double y) const {
  int ix = std::clamp(int(std::floor(x / preset.tile_size)), 0, preset.tiles_x - 1);
  int iy = std::clamp(int(std::floor(y / preset.tile_size)), 0, preset.tiles_y - 1);
  return iy * preset.tiles_x + ix;
}

namespace {

// ---------------------------------------------------------------- buildings

struct Frame2 {
  double cx, cy, c, s;
  P2 to_world(double lx, double ly) const { return {cx + c * lx - s * ly, cy + s * lx + c * ly}; }
};

/// CCW footprint in the building's local frame.
std::vector<P2> local_footprint(const std::string& shape, double a, double b, Rng& rng) {
  if (shape == "L") {
    double d = rng.uniform(-a + 0.45 * a, a - 0.55 * a);   // x of the inner corner
    double c = rng.uniform(-b + 0.45 * b, b - 0.55 * b);   // y of the inner corner
    return {{-a, -b}, {a, -b}, {a, c}, {d, c}, {d, b}, {-a, b}};
  }
  if (shape == "T") {
    double e = rng.uniform(0.3, 0.45) * a;  // half width of the stem
    double c = rng.uniform(-0.1, 0.3) * b;  // y where the bar starts
    return {{-e, -b}, {e, -b}, {e, c}, {a, c}, {a, b}, {-a, b}, {-a, c}, {-e, c}};
  }
  if (shape == "U") {
    double w = rng.uniform(0.3, 0.38) * a;  // width of each arm
    double c = rng.uniform(-0.35, 0.1) * b; // bottom of the notch
    return {{-a, -b}, {a, -b}, {a, b}, {a - w, b}, {a - w, c}, {-a + w, c}, {-a + w, b}, {-a, b}};
  }
  return {{-a, -b}, {a, -b}, {a, b}, {-a, b}};
}

Vec3 horiz_perp(const Vec3& n, const Vec3& fallback) {
  Vec3 u = cross(Vec3{0, 0, 1}, n);
  if (norm(u) < 1e-9) return fallback;
  return normalized(u);
}

void add_face(Building& b, std::vector<int> loop, FaceType type, const Vec3& local_x) {
  BFace f;
  f.id = int(b.faces.size());
  f.type = type;
  f.loop = std::move(loop);
  std::vector<Vec3> pts;
  for (int i : f.loop) pts.push_back(b.verts[i]);
  f.area = polygon_area_3d(pts, &f.normal);
  if (type == FaceType::wall) {
    f.normal.z = 0;  // exactly vertical
    f.normal = normalized(f.normal);
  } else if (std::fabs(f.normal.x) < 1e-12 && std::fabs(f.normal.y) < 1e-12) {
    f.normal = {0, 0, f.normal.z > 0 ? 1.0 : -1.0};
  }
  f.origin = pts[0];
  if (type == FaceType::wall) {
    f.u = normalized(Vec3{pts[1].x - pts[0].x, pts[1].y - pts[0].y, 0});
    f.v = {0, 0, 1};
  } else if (type == FaceType::roof && std::fabs(f.normal.z) < 0.999999) {
    // v points up the slope, u along the eave: cross(u, v) = normal.
    Vec3 up{0, 0, 1};
    f.v = normalized(up - f.normal * dot(up, f.normal));
    f.u = cross(f.v, f.normal);
  } else {
    f.u = horiz_perp(f.normal, local_x);
    f.v = cross(f.normal, f.u);
  }
  f.d = -dot(f.normal, f.origin);
  b.faces.push_back(std::move(f));
}

// Wall pattern calibration (docs/synth.md "Calibration"): a perfect bake at 2 cm texels scores
// 28-32 dB on walls, like the reference generator's patterns (issue 6).
constexpr double kJoint = 0.03;  ///< mortar joint width (m): 1.5 texels at 2 cm
constexpr double kMortarBlend = 0.4;
constexpr std::array<double, 3> kLightMortar{0.80, 0.78, 0.74};

struct Style {
  std::array<double, 3> wall, mortar, roof;
  double block_w, block_h, win_pitch;
  uint64_t seed;
};

void assign_colours(Building& b, const Style& st) {
  for (auto& f : b.faces) {
    ColourFn& c = f.colour;
    c.seed = hash_combine(st.seed, uint64_t(f.id));
    c.origin = f.origin;
    c.u = f.u;
    c.v = f.v;
    if (f.type == FaceType::wall) {
      c.kind = ColourFn::brick;
      c.color = st.wall;
      c.color2 = st.mortar;
      c.block_w = st.block_w;
      c.block_h = st.block_h;
      c.joint = kJoint;
      c.win_pitch = st.win_pitch;
      double len = norm(b.verts[f.loop[1]] - b.verts[f.loop[0]]);
      c.length = len;
      // lowest top of the wall above its base (gable ends: the eave)
      double top = INFINITY;
      for (std::size_t k = 2; k < f.loop.size(); ++k) top = std::min(top, b.verts[f.loop[k]].z - f.origin.z);
      c.top = top;
      int n = int(std::floor((len - 0.6 - c.win_w) / c.win_pitch)) + 1;
      c.win_off = n >= 1 ? 0.5 * (len - (n - 1) * c.win_pitch - c.win_w) : len + 1;
    } else if (f.type == FaceType::roof) {
      if (b.roof_type == "gable" || b.roof_type == "hip") {
        c.kind = ColourFn::roof_tiles;
        c.color = st.roof;
        c.block_w = 0.3;
        c.block_h = 0.34;
      } else {
        c.kind = ColourFn::membrane;
        c.color = {0.55 * st.roof[0] + 0.25, 0.55 * st.roof[1] + 0.25, 0.55 * st.roof[2] + 0.25};
        c.strip = 1.0;
      }
    } else {
      c.kind = ColourFn::plain;
      c.color = {0.4, 0.4, 0.4};
    }
  }
}

Building make_building(int id, const std::string& shape, const std::string& roof, double a, double b_half,
                       const Frame2& fr, double eave, double slope, Rng& rng, const Terrain& terrain) {
  Building b;
  b.id = id;
  b.shape = shape;
  b.roof_type = roof;
  b.center = {fr.cx, fr.cy};
  b.orientation_deg = std::atan2(fr.s, fr.c) * 180.0 / M_PI;
  std::vector<P2> loc = local_footprint(shape, a, b_half, rng);
  for (const auto& p : loc) b.footprint.push_back(fr.to_world(p[0], p[1]));
  b.xmin = b.ymin = INFINITY;
  b.xmax = b.ymax = -INFINITY;
  for (const auto& p : b.footprint) {
    b.xmin = std::min(b.xmin, p[0]);
    b.xmax = std::max(b.xmax, p[0]);
    b.ymin = std::min(b.ymin, p[1]);
    b.ymax = std::max(b.ymax, p[1]);
  }
  // Base: the lowest raw terrain height over the footprint.
  double zmin = INFINITY;
  for (double x = b.xmin; x <= b.xmax; x += 0.25)
    for (double y = b.ymin; y <= b.ymax; y += 0.25)
      if (point_in_polygon(b.footprint, x, y) || distance_to_polygon_boundary(b.footprint, x, y) < 0.3)
        zmin = std::min(zmin, terrain.raw(x, y));
  for (const auto& p : b.footprint) zmin = std::min(zmin, terrain.raw(p[0], p[1]));
  b.base_z = zmin;
  b.roof_slope = (roof == "flat") ? 0.0 : slope;
  b.eave_height = eave;
  const int n = int(loc.size());
  auto top_local = [&](double lx, double ly) {
    if (roof == "shed") return eave + slope * (ly + b_half);
    return eave;
  };
  // vertices: bottom ring 0..n-1, top ring n..2n-1, then ridge vertices
  for (int i = 0; i < n; ++i) b.verts.push_back({b.footprint[i][0], b.footprint[i][1], b.base_z});
  for (int i = 0; i < n; ++i)
    b.verts.push_back({b.footprint[i][0], b.footprint[i][1], b.base_z + top_local(loc[i][0], loc[i][1])});
  Vec3 local_x{fr.c, fr.s, 0};
  double rise = slope * b_half;
  if (roof == "gable" || roof == "hip") {
    // rectangular footprint only: corners 0 (-a,-b), 1 (a,-b), 2 (a,b), 3 (-a,b); ridge along x
    double rx = roof == "hip" ? a - b_half : a;
    P2 r0 = fr.to_world(-rx, 0), r1 = fr.to_world(rx, 0);
    b.verts.push_back({r0[0], r0[1], b.base_z + eave + rise});  // 8
    b.verts.push_back({r1[0], r1[1], b.base_z + eave + rise});  // 9
    b.height = eave + rise;
    const int R0 = 8, R1 = 9;
    if (roof == "gable") {
      add_face(b, {0, 1, 5, 4}, FaceType::wall, local_x);
      add_face(b, {1, 2, 6, R1, 5}, FaceType::wall, local_x);
      add_face(b, {2, 3, 7, 6}, FaceType::wall, local_x);
      add_face(b, {3, 0, 4, R0, 7}, FaceType::wall, local_x);
      add_face(b, {4, 5, R1, R0}, FaceType::roof, local_x);
      add_face(b, {6, 7, R0, R1}, FaceType::roof, local_x);
    } else {
      for (int i = 0; i < 4; ++i) add_face(b, {i, (i + 1) % 4, 4 + (i + 1) % 4, 4 + i}, FaceType::wall, local_x);
      add_face(b, {4, 5, R1, R0}, FaceType::roof, local_x);
      add_face(b, {5, 6, R1}, FaceType::roof, local_x);
      add_face(b, {6, 7, R0, R1}, FaceType::roof, local_x);
      add_face(b, {7, 4, R0}, FaceType::roof, local_x);
    }
  } else {
    for (int i = 0; i < n; ++i) add_face(b, {i, (i + 1) % n, n + (i + 1) % n, n + i}, FaceType::wall, local_x);
    std::vector<int> top;
    for (int i = 0; i < n; ++i) top.push_back(n + i);
    add_face(b, top, FaceType::roof, local_x);
    b.height = roof == "shed" ? eave + slope * 2 * b_half : eave;
  }
  std::vector<int> floor;
  for (int i = n - 1; i >= 0; --i) floor.push_back(i);
  add_face(b, floor, FaceType::floor, local_x);
  return b;
}

// ---------------------------------------------------------------- defect blobs

void icosphere(Blob& bl, Rng& rng) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Tri> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                        {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                        {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
  auto midpoint = [&](uint32_t a, uint32_t b) {
    auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    v.push_back((v[a] + v[b]) * 0.5);
    return mid[key] = uint32_t(v.size() - 1);
  };
  std::vector<Tri> g;
  for (const auto& tr : f) {
    uint32_t a = midpoint(tr[0], tr[1]), b = midpoint(tr[1], tr[2]), c = midpoint(tr[2], tr[0]);
    g.push_back({tr[0], a, c});
    g.push_back({tr[1], b, a});
    g.push_back({tr[2], c, b});
    g.push_back({a, b, c});
  }
  double sx = rng.uniform(0.7, 1.3), sy = rng.uniform(0.7, 1.3), sz = rng.uniform(0.6, 1.2);
  for (auto& p : v) {
    Vec3 q = normalized(p) * (bl.radius * rng.uniform(0.85, 1.15));
    bl.pos.push_back(bl.center + Vec3{q.x * sx, q.y * sy, q.z * sz});
  }
  bl.tris = g;
}

void open_patch(Blob& bl, Rng& rng) {
  // a curved, tilted 5x5 grid patch (a torn piece of surface)
  const int n = 5;
  double ang = rng.uniform(0, 2 * M_PI), tilt = rng.uniform(-0.6, 0.6);
  Vec3 u{std::cos(ang), std::sin(ang), 0};
  Vec3 w = normalized(Vec3{-u.y, u.x, tilt});
  Vec3 nrm = normalized(cross(u, w));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double s = (2.0 * i / n - 1) * bl.radius, t = (2.0 * j / n - 1) * bl.radius;
      double bulge = 0.4 * bl.radius * (1 - (s * s + t * t) / (2 * bl.radius * bl.radius));
      bl.pos.push_back(bl.center + u * s + w * t + nrm * bulge);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      bl.tris.push_back({a, b, d});
      bl.tris.push_back({a, d, c});
    }
}

void sheet(Blob& bl, const Terrain* follow, double depth, Rng& rng) {
  // a roughly horizontal disc-shaped sheet of 0.5 m grid triangles
  const double s = 0.5;
  int n = int(std::ceil(2 * bl.radius / s));
  std::map<std::pair<int, int>, uint32_t> idx;
  uint64_t wseed = rng.next();
  auto vert = [&](int i, int j) {
    auto it = idx.find({i, j});
    if (it != idx.end()) return it->second;
    double x = bl.center.x - bl.radius + i * s, y = bl.center.y - bl.radius + j * s;
    double z = follow ? follow->height(x, y) - depth : bl.center.z;
    z += 0.1 * (value_noise(wseed, x / 1.5, y / 1.5) - 0.5);
    bl.pos.push_back({x, y, z});
    return idx[{i, j}] = uint32_t(bl.pos.size() - 1);
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double cx = -bl.radius + (i + 0.5) * s, cy = -bl.radius + (j + 0.5) * s;
      if (cx * cx + cy * cy > bl.radius * bl.radius) continue;
      uint32_t a = vert(i, j), b = vert(i + 1, j), c = vert(i, j + 1), d = vert(i + 1, j + 1);
      bl.tris.push_back({a, b, d});
      bl.tris.push_back({a, d, c});
    }
}

bool near_building(const std::vector<Building>& bs, double x, double y, double margin) {
  for (const auto& b : bs)
    if (x > b.xmin - margin && x < b.xmax + margin && y > b.ymin - margin && y < b.ymax + margin) return true;
  return false;
}

double road_distance(const std::array<double, 5>& rd, double x, double y) {
  double n = std::hypot(rd[2], rd[3]);
  return std::fabs((x - rd[0]) * -rd[3] / n + (y - rd[1]) * rd[2] / n);
}

// ---------------------------------------------------------------- scene composition

/// Terrain of a size_x x size_y domain: base height, a uniform slope of at most
/// preset.max_slope in a random direction, and three value-noise octaves (no pads yet).
Terrain make_terrain(double size_x, double size_y, const Preset& preset, Rng& rng) {
  Terrain T;
  T.z_base = std::round(rng.uniform(80, 320) * 100) / 100;
  double ang = rng.uniform(0, 2 * M_PI), g = rng.uniform(0.3, 1.0) * preset.max_slope;
  T.gx = g * std::cos(ang);
  T.gy = g * std::sin(ang);
  T.cx = size_x / 2;
  T.cy = size_y / 2;
  T.octaves = {{preset.relief, 35.0, rng.next() >> 12},
               {0.4 * preset.relief, 15.0, rng.next() >> 12},
               {0.1 * preset.relief, 6.0, rng.next() >> 12}};
  return T;
}

/// Grass ground colour with one asphalt road across the domain.
ColourFn make_ground_colour(double size_x, double size_y, Rng& rng) {
  ColourFn G;
  G.kind = ColourFn::ground;
  G.seed = rng.next() >> 12;
  G.color = {0.28 + rng.uniform(-0.03, 0.03), 0.42 + rng.uniform(-0.04, 0.04), 0.17};
  G.color2 = {0.27, 0.27, 0.28};
  double rx = rng.uniform(0.1, 0.9) * size_x, ry = rng.uniform(0.1, 0.9) * size_y;
  double ra = rng.uniform(0, M_PI);
  G.roads.push_back({rx, ry, std::cos(ra), std::sin(ra), rng.uniform(5.0, 7.0)});
  return G;
}

constexpr double kBorderMargin = 3.0;  ///< buildings stay this far inside the domain (m)

/// How many buildings to place and how: at random, or (site preset) one per inner node of a
/// grid with nodes at multiples of preset.grid_spacing.
struct Layout {
  int count = 0;
  double pad_r1 = 0;  ///< Pad::r1 of every building
  bool grid = false;
  int grid_nx = 0;    ///< grid nodes per row
};

Layout building_layout(const Scene& sc, Rng& rng) {
  const Preset& preset = sc.preset;
  Layout L;
  L.count = rng.range(preset.min_buildings, preset.max_buildings);
  L.pad_r1 = 4.0 + 20.0 * preset.max_slope;
  L.grid = preset.grid_spacing > 0;
  if (L.grid) {
    L.grid_nx = std::max(0, int(std::ceil(sc.size_x / preset.grid_spacing)) - 1);
    const int grid_ny = std::max(0, int(std::ceil(sc.size_y / preset.grid_spacing)) - 1);
    L.count = L.grid_nx * grid_ny;
    L.pad_r1 = 3.0;
  }
  return L;
}

/// Shape, footprint half sizes and roof of one candidate building.
struct BuildingDraw {
  std::string shape = "rect", roof;
  double a = 0, b = 0;  ///< local half length and half width (m)
  double slope = 0, eave = 0;
};

/// Draws the shape (L/T/U only with preset.complex_shapes), the half sizes (by preset), the
/// roof (L/T/U: flat or shed) and the eave height, lowering the roof slope or the eave so
/// that the building stays under preset.max_height.
BuildingDraw draw_building(const Preset& preset, bool grid, Rng& br) {
  BuildingDraw d;
  double u = br.uniform();
  if (preset.complex_shapes) d.shape = u < 0.4 ? "rect" : (u < 0.65 ? "L" : (u < 0.85 ? "T" : "U"));
  double& a = d.a;
  double& b = d.b;
  if (preset.name == "tiny") {
    a = br.uniform(4.0, 6.0);
    b = br.uniform(3.0, 4.5);
  } else if (grid) {
    a = br.uniform(3.5, 5.5);
    b = br.uniform(2.5, std::min(4.0, a - 0.5));
  } else {
    a = br.uniform(5.5, 11.0);
    b = br.uniform(4.0, std::min(8.0, a - 1.0));
  }
  if (d.shape != "rect") {
    a = std::max(a, 6.0);
    b = std::max(b, 5.0);
    if (preset.name == "tiny") a = std::min(a, 6.0), b = std::min(b, 5.0);
  }
  std::string& roof = d.roof;
  double v = br.uniform();
  if (d.shape == "rect") roof = v < 0.25 ? "flat" : (v < 0.55 ? "gable" : (v < 0.8 ? "hip" : "shed"));
  else roof = v < 0.6 ? "flat" : "shed";
  if (roof == "hip" && a - b < 1.5) roof = "gable";
  double& slope = d.slope;
  double& eave = d.eave;
  slope = roof == "shed" ? br.uniform(0.1, 0.25) : br.uniform(0.45, 0.85);
  double rise = roof == "flat" ? 0 : (roof == "shed" ? 2 * b * slope : b * slope);
  eave = br.uniform(3.0, std::max(3.2, preset.max_height - 1.0));
  if (eave + rise > preset.max_height) {
    if (roof != "flat") {
      slope = std::max(0.05, (preset.max_height - eave) / (roof == "shed" ? 2 * b : b));
      rise = roof == "shed" ? 2 * b * slope : b * slope;
    }
    eave = std::min(eave, preset.max_height - rise);
  }
  return d;
}

/// A circle of radius R at (cx, cy) keeps `gap` from the circumcircle of every building.
bool clear_of_buildings(const std::vector<Building>& bs, double cx, double cy, double R, double gap) {
  for (const auto& o : bs) {
    double Ro = 0;
    for (const auto& p : o.footprint) Ro = std::max(Ro, std::hypot(p[0] - o.center[0], p[1] - o.center[1]));
    if (std::hypot(cx - o.center[0], cy - o.center[1]) < R + Ro + gap) return false;
  }
  return true;
}

/// The footprint lies on one side of every road, 2 m clear of its edge.
bool clear_of_roads(const std::vector<std::array<double, 5>>& roads, const std::vector<P2>& footprint) {
  for (const auto& rd : roads) {
    int sgn = 0;
    for (const auto& p : footprint) {
      double n = std::hypot(rd[2], rd[3]);
      double across = (p[0] - rd[0]) * -rd[3] / n + (p[1] - rd[1]) * rd[2] / n;
      int s = across > 0 ? 1 : -1;
      if (sgn == 0) sgn = s;
      if (s != sgn || road_distance(rd, p[0], p[1]) < 0.5 * rd[4] + 2.0) return false;
    }
  }
  return true;
}

/// Wall, mortar and roof colours and the wall pattern sizes of one building.
Style draw_style(Rng& br) {
  Style st;
  st.seed = br.next() >> 12;
  const std::array<std::array<double, 3>, 4> walls = {{{0.62, 0.30, 0.22}, {0.72, 0.42, 0.30}, {0.84, 0.80, 0.70}, {0.55, 0.36, 0.28}}};
  const std::array<std::array<double, 3>, 4> roofs = {{{0.55, 0.22, 0.16}, {0.32, 0.32, 0.34}, {0.45, 0.28, 0.2}, {0.6, 0.6, 0.58}}};
  st.wall = walls[br.range(0, 3)];
  // Mortar: the wall colour 40 % of the way to light grey (a recessed joint, visible but not
  // white), so that a 2 cm bake resolves the pattern (docs/synth.md "Calibration").
  for (int k = 0; k < 3; ++k) st.mortar[k] = st.wall[k] + kMortarBlend * (kLightMortar[k] - st.wall[k]);
  st.roof = roofs[br.range(0, 3)];
  st.block_w = br.uniform(0.45, 0.60);  // large-format blocks (see docs/synth.md "Calibration")
  st.block_h = br.uniform(0.22, 0.30);
  st.win_pitch = br.uniform(2.4, 3.4);
  return st;
}

/// The terrain flattening around a building's footprint.
Pad building_pad(const Building& bd, double r1) {
  Pad pad;
  pad.ring = bd.footprint;
  pad.z0 = bd.base_z;
  pad.r0 = 0.5;
  pad.r1 = r1;
  pad.xmin = bd.xmin;
  pad.xmax = bd.xmax;
  pad.ymin = bd.ymin;
  pad.ymax = bd.ymax;
  return pad;
}

enum class Attempt { placed, retry, give_up };

/// Attempt `attempt` at building k, from its own random stream: draws the building and its
/// position (random, or at its grid node), and adds it with its pad when it fits the domain,
/// keeps clear of the other buildings and (before attempt 300) of the road; from attempt 300
/// on the road is dropped instead. give_up: a grid node too close to the border.
Attempt try_place_building(Scene& sc, const Layout& L, int k, int attempt) {
  const Preset& preset = sc.preset;
  const double margin = kBorderMargin;
  Rng br(hash_combine(hash_combine(sc.seed, 0xb1d), uint64_t(k * 1000 + attempt)));
  BuildingDraw d = draw_building(preset, L.grid, br);
  if (d.eave < 2.8) return Attempt::retry;
  double R = std::hypot(d.a, d.b);
  double cx = br.uniform(margin + R, sc.size_x - margin - R), cy = br.uniform(margin + R, sc.size_y - margin - R);
  if (L.grid) {
    if (d.shape != "rect") d.a = std::min(d.a, 6.0), d.b = std::min(d.b, 5.0);
    R = std::hypot(d.a, d.b);
    cx = preset.grid_spacing * (1 + k % L.grid_nx) + br.uniform(-preset.grid_jitter, preset.grid_jitter);
    cy = preset.grid_spacing * (1 + k / L.grid_nx) + br.uniform(-preset.grid_jitter, preset.grid_jitter);
    if (cx - R < margin || cy - R < margin || cx + R > sc.size_x - margin || cy + R > sc.size_y - margin)
      return Attempt::give_up;
  }
  if (sc.size_x - 2 * (margin + R) < 0 || sc.size_y - 2 * (margin + R) < 0) return Attempt::retry;
  double th = br.uniform(0, 2 * M_PI);
  Frame2 fr{cx, cy, std::cos(th), std::sin(th)};
  if (!clear_of_buildings(sc.buildings, cx, cy, R, L.grid ? 1.0 : 2 * L.pad_r1 + 1)) return Attempt::retry;
  Building bd =
      make_building(int(sc.buildings.size()) + 1, d.shape, d.roof, d.a, d.b, fr, d.eave, d.slope, br, sc.terrain);
  auto& roads = sc.ground_colour.roads;
  const bool clear_of_road = clear_of_roads(roads, bd.footprint);
  if (!clear_of_road && attempt < 300) return Attempt::retry;
  if (!clear_of_road) roads.clear();  // give up the road rather than the building
  assign_colours(bd, draw_style(br));
  sc.terrain.pads.push_back(building_pad(bd, L.pad_r1));
  sc.buildings.push_back(std::move(bd));
  return Attempt::placed;
}

/// Up to 400 attempts per building; a building that finds no place is left out.
void place_buildings(Scene& sc, const Layout& L) {
  for (int k = 0; k < L.count; ++k)
    for (int attempt = 0; attempt < 400; ++attempt)
      if (try_place_building(sc, L, k, attempt) != Attempt::retry) break;
}

/// A horizontal sheet inside building b at 60 % of its eave height, centred on the footprint
/// point farthest from the walls (0.25 m search grid).
Blob under_roof_sinker(const Building& b, Rng& dr) {
  Blob bl;
  double best = -1;
  P2 c{0, 0};
  for (double x = b.xmin; x <= b.xmax; x += 0.25)
    for (double y = b.ymin; y <= b.ymax; y += 0.25)
      if (point_in_polygon(b.footprint, x, y)) {
        double d = distance_to_polygon_boundary(b.footprint, x, y);
        if (d > best) best = d, c = {x, y};
      }
  bl.kind = "under_roof";
  bl.building = b.id;
  bl.radius = std::min(3.5, best - 0.4);
  bl.center = {c[0], c[1], b.base_z + 0.6 * b.eave_height};
  sheet(bl, nullptr, 0, dr);
  return bl;
}

/// A random spot at least `margin` inside the scene, at least `clearance` from every building
/// when one of 200 draws finds it (else the last draw).
std::pair<double, double> spot_away_from_buildings(const Scene& sc, double margin, double clearance, Rng& dr) {
  double x = 0, y = 0;
  for (int a = 0; a < 200; ++a) {
    x = dr.uniform(margin, sc.size_x - margin);
    y = dr.uniform(margin, sc.size_y - margin);
    if (!near_building(sc.buildings, x, y, clearance)) break;
  }
  return {x, y};
}

/// A sheet following the terrain 0.8-1.5 m below it, preferably 5 m away from buildings.
Blob under_ground_sinker(const Scene& sc, Rng& dr) {
  Blob bl;
  bl.kind = "under_ground";
  const auto [x, y] = spot_away_from_buildings(sc, 4, 5, dr);
  bl.radius = dr.uniform(2.0, 3.0);
  double depth = dr.uniform(0.8, 1.5);
  bl.center = {x, y, sc.terrain.height(x, y) - depth};
  sheet(bl, &sc.terrain, depth, dr);
  return bl;
}

/// Floater k: a closed blob (even k) or an open patch 2.5-9 m above the terrain, preferably
/// 1.5 m away from buildings.
Blob floater(const Scene& sc, int k, Rng& dr) {
  Blob bl;
  const auto [x, y] = spot_away_from_buildings(sc, 2, 1.5, dr);
  bl.radius = dr.uniform(0.25, 0.7);
  bl.center = {x, y, sc.terrain.height(x, y) + dr.uniform(2.5, 9.0)};
  if (k % 2 == 0) {
    bl.kind = "floater_closed";
    icosphere(bl, dr);
  } else {
    bl.kind = "floater_open";
    open_patch(bl, dr);
  }
  return bl;
}

/// preset.sinkers sinkers (alternately under a roof, cycling through the buildings, and under
/// the ground) and preset.floaters floaters, each owned by the tile whose core holds its centre.
void plant_blobs(Scene& sc) {
  Rng dr(hash_combine(sc.seed, 0xdefec7));
  for (int k = 0; k < sc.preset.sinkers; ++k) {
    Blob bl = k % 2 == 0 && !sc.buildings.empty()
                  ? under_roof_sinker(sc.buildings[std::size_t(k / 2) % sc.buildings.size()], dr)
                  : under_ground_sinker(sc, dr);
    bl.tile = sc.owner_tile(bl.center.x, bl.center.y);
    sc.sinkers.push_back(std::move(bl));
  }
  for (int k = 0; k < sc.preset.floaters; ++k) {
    Blob bl = floater(sc, k, dr);
    bl.tile = sc.owner_tile(bl.center.x, bl.center.y);
    sc.floaters.push_back(std::move(bl));
  }
}

}  // namespace

Scene make_scene(uint64_t seed, const Preset& preset) {
  Scene sc;
  sc.seed = seed;
  sc.preset = preset;
  sc.size_x = preset.tiles_x * preset.tile_size;
  sc.size_y = preset.tiles_y * preset.tile_size;
  Rng rng(hash_combine(seed, 0x5ce7e));
  sc.srs = "EPSG:32633";
  sc.srs_origin = {std::round(rng.uniform(380000, 620000) / 10) * 10, std::round(rng.uniform(5500000, 5900000) / 10) * 10, 0};
  sc.terrain = make_terrain(sc.size_x, sc.size_y, preset, rng);
  sc.ground_colour = make_ground_colour(sc.size_x, sc.size_y, rng);

  const Layout layout = building_layout(sc, rng);
  if (layout.grid) sc.ground_colour.roads.clear();  // the site grid has no road
  place_buildings(sc, layout);
  plant_blobs(sc);
  return sc;
}

const ColourFn* surface_colour(const Scene& scene, int surface) {
  if (surface < 0) return nullptr;
  if (surface == 0) return &scene.ground_colour;
  int b = surface / 1000, k = surface % 1000;
  if (b < 1 || b > int(scene.buildings.size())) return nullptr;
  const Building& bd = scene.buildings[b - 1];
  if (k < 0 || k >= int(bd.faces.size())) return nullptr;
  return &bd.faces[k].colour;
}

}  // namespace owt::synth
