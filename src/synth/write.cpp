/// write_synth_inset: builds the scene, triangulates and textures every tile in parallel (TBB,
/// results independent of the thread count) and writes the ContextCapture-style production,
/// the bare earth and the truth folder through a staging OutputDir (nothing half-written).
#include "synth/synth_internal.hpp"

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/output.hpp>
#include <owt/synth.hpp>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>

namespace owt {
namespace {

using synth::Building;
using synth::Scene;
using synth::TileMesh;
using synth::TileTexture;
using json = nlohmann::json;

void write_text(const std::string& path, const std::string& text) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(text.data(), std::streamsize(text.size()));
    out.close();
    if (!out) throw std::runtime_error(path + ": cannot write");
  });
}

void appendf(std::string& s, const char* fmt, double a, double b) {
  char buf[96];
  int n = std::snprintf(buf, sizeof buf, fmt, a, b);
  s.append(buf, std::size_t(n));
}
void appendf(std::string& s, const char* fmt, double a, double b, double c) {
  char buf[128];
  int n = std::snprintf(buf, sizeof buf, fmt, a, b, c);
  s.append(buf, std::size_t(n));
}

/// ContextCapture-style tile OBJ: mtllib, v, vt, usemtl, f v/vt.
std::string tile_obj_text(const TileMesh& tm, const TileTexture& tt) {
  std::string s;
  s.reserve(tm.tris.size() * 90);
  s += "mtllib " + tm.name + ".mtl\n";
  for (const Vec3& p : tm.pos) appendf(s, "v %.4f %.4f %.4f\n", p.x, p.y, p.z);
  // one vt per distinct (vertex, uv)
  std::map<std::pair<uint32_t, std::pair<float, float>>, uint32_t> vt_index;
  std::vector<uint32_t> corner_vt(tm.tris.size() * 3);
  std::string vts;
  for (std::size_t f = 0; f < tm.tris.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Vec2f& uv = tt.corner_uvs[f * 3 + k];
      auto key = std::make_pair(tm.tris[f][k], std::make_pair(uv.u, uv.v));
      auto it = vt_index.find(key);
      if (it == vt_index.end()) {
        it = vt_index.emplace(key, uint32_t(vt_index.size() + 1)).first;
        appendf(vts, "vt %.6f %.6f\n", uv.u, uv.v);
      }
      corner_vt[f * 3 + k] = it->second;
    }
  s += vts;
  s += "usemtl " + tm.name + "_0\n";
  char buf[160];
  for (std::size_t f = 0; f < tm.tris.size(); ++f) {
    const Tri& t = tm.tris[f];
    int n = std::snprintf(buf, sizeof buf, "f %u/%u %u/%u %u/%u\n", t[0] + 1, corner_vt[f * 3], t[1] + 1,
                          corner_vt[f * 3 + 1], t[2] + 1, corner_vt[f * 3 + 2]);
    s.append(buf, std::size_t(n));
  }
  return s;
}

std::string mesh_obj_text(const std::vector<Vec3>& pos, const std::vector<Tri>& tris, const char* vfmt) {
  std::string s;
  s.reserve(pos.size() * 30 + tris.size() * 24);
  for (const Vec3& p : pos) appendf(s, vfmt, p.x, p.y, p.z);
  char buf[96];
  for (const Tri& t : tris) {
    int n = std::snprintf(buf, sizeof buf, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
    s.append(buf, std::size_t(n));
  }
  return s;
}

std::string building_obj_text(const Building& b) {
  std::string s = "# owtbuild synth: true solid of building " + std::to_string(b.id) + " (" + b.shape + ", " +
                  b.roof_type + " roof)\n";
  for (const Vec3& p : b.verts) appendf(s, "v %.6f %.6f %.6f\n", p.x, p.y, p.z);
  for (const auto& f : b.faces) {
    s += std::string("g ") + synth::face_type_name(f.type) + "_" + std::to_string(f.id) + "\nf";
    for (int i : f.loop) s += " " + std::to_string(i + 1);
    s += "\n";
  }
  return s;
}

json vec3(const Vec3& v) { return json::array({v.x, v.y, v.z}); }

json building_json(const Building& b) {
  json j;
  j["id"] = b.id;
  j["shape"] = b.shape;
  j["roof_type"] = b.roof_type;
  j["base_z"] = b.base_z;
  j["eave_height"] = b.eave_height;
  j["height"] = b.height;
  j["roof_slope"] = b.roof_slope;
  j["footprint"] = b.footprint;
  j["center"] = b.center;
  j["orientation_deg"] = b.orientation_deg;
  j["mesh"] = "building_" + std::to_string(b.id) + ".obj";
  json faces = json::array();
  for (const auto& f : b.faces) {
    json fj;
    fj["id"] = f.id;
    fj["type"] = synth::face_type_name(f.type);
    json poly = json::array();
    for (int i : f.loop) poly.push_back(vec3(b.verts[i]));
    fj["polygon"] = poly;
    fj["plane"] = json::array({f.normal.x, f.normal.y, f.normal.z, f.d});
    fj["area"] = f.area;
    fj["frame"] = {{"origin", vec3(f.origin)}, {"u", vec3(f.u)}, {"v", vec3(f.v)}};
    fj["color"] = f.colour.to_json();
    faces.push_back(fj);
  }
  j["faces"] = faces;
  return j;
}

json blob_json(const synth::Blob& bl, const Scene& sc) {
  json j;
  j["kind"] = bl.kind;
  if (bl.building > 0) j["building"] = bl.building;
  j["center"] = vec3(bl.center);
  j["radius"] = bl.radius;
  j["faces"] = bl.tris.size();
  j["closed"] = bl.kind == "floater_closed";
  int ix = bl.tile % sc.preset.tiles_x, iy = bl.tile / sc.preset.tiles_x;
  char name[64];
  std::snprintf(name, sizeof name, "Tile_%+04d_%+04d", ix, iy);
  j["tile"] = name;
  return j;
}

struct TileResult {
  std::string name;
  std::array<double, 4> extent{};
  std::size_t triangles = 0, vertices = 0;
  double texel = 0;
  std::size_t hole_faces = 0, holes = 0, bowties = 0, bowtie_faces = 0, crop_fixed = 0;
  std::size_t sinkers = 0, floaters = 0, sinker_faces = 0, floater_faces = 0;
  std::vector<uint32_t> flipped;
  std::vector<int> surface;
};

/// What truth.json and labels.json keep of a tile (flipped and surface are moved out of tm).
TileResult tile_result(TileMesh& tm, const TileTexture& tt) {
  TileResult r;
  r.name = tm.name;
  r.extent = tm.extent;
  r.triangles = tm.tris.size();
  r.vertices = tm.pos.size();
  r.texel = tt.texel;
  r.hole_faces = tm.hole_faces;
  r.holes = tm.holes;
  r.bowties = tm.bowties;
  r.bowtie_faces = tm.bowtie_faces;
  r.crop_fixed = tm.crop_fixed;
  r.sinkers = tm.sinkers;
  r.floaters = tm.floaters;
  r.sinker_faces = tm.sinker_faces;
  r.floater_faces = tm.floater_faces;
  r.flipped = std::move(tm.flipped);
  r.surface = std::move(tm.surface);
  return r;
}

/// production/Data/<tile>/<tile>.obj, .mtl and _0.jpg.
void write_tile(const OutputDir& out, const TileMesh& tm, const TileTexture& tt) {
  const std::string rel = "production/Data/" + tm.name + "/" + tm.name;
  write_text(out.path(rel + ".obj"), tile_obj_text(tm, tt));
  write_text(out.path(rel + ".mtl"), "newmtl " + tm.name + "_0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd " +
                                         tm.name + "_0.jpg\n");
  write_image(out.path(rel + "_0.jpg"), tt.atlas);
}

/// Builds, textures and writes every tile in parallel (`threads` 0: TBB's choice); results in
/// tile order.
std::vector<TileResult> write_production_tiles(const Scene& sc, const OutputDir& out, int threads) {
  const int nt = sc.num_tiles();
  std::vector<TileResult> results(static_cast<std::size_t>(nt));
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(0, nt, [&](int t) {
      int ix = t % sc.preset.tiles_x, iy = t / sc.preset.tiles_x;
      TileMesh tm = synth::build_tile(sc, ix, iy);
      TileTexture tt = synth::texture_tile(sc, tm);
      write_tile(out, tm, tt);
      results[std::size_t(t)] = tile_result(tm, tt);
    });
  });
  return results;
}

/// production/metadata.xml: the SRS and its origin.
void write_metadata(const Scene& sc, const OutputDir& out) {
  char origin[128];
  std::snprintf(origin, sizeof origin, "%.3f,%.3f,%.3f", sc.srs_origin.x, sc.srs_origin.y, sc.srs_origin.z);
  write_text(out.path("production/metadata.xml"),
             std::string("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<ModelMetadata version=\"1\">\n"
                         "\t<!--Spatial Reference System-->\n\t<SRS>") +
                 sc.srs + "</SRS>\n\t<!--Origin in Spatial Reference System-->\n\t<SRSOrigin>" + origin +
                 "</SRSOrigin>\n\t<Texture>\n\t\t<ColorSource>Visible</ColorSource>\n\t</Texture>\n</ModelMetadata>\n");
}

/// Two triangles per cell of an nx x ny grid of (nx + 1) x (ny + 1) row-major vertices.
std::vector<Tri> grid_triangles(int nx, int ny) {
  std::vector<Tri> tris;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = uint32_t(j * (nx + 1) + i), b = a + 1, c = a + uint32_t(nx + 1), d = c + 1;
      tris.push_back({a, b, d});
      tris.push_back({a, d, c});
    }
  return tris;
}

/// bare_earth.obj: the terrain on a 1 m grid over the whole domain, with clamped Gaussian noise
/// of preset.bare_noise.
void write_bare_earth(const Scene& sc, uint64_t seed, const OutputDir& out) {
  synth::Rng rng(synth::hash_combine(seed, 0xba5e));
  int nx = int(std::lround(sc.size_x)), ny = int(std::lround(sc.size_y));
  std::vector<Vec3> pos;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = sc.size_x * i / nx, y = sc.size_y * j / ny;
      double z = sc.terrain.height(x, y) + std::clamp(rng.normal(), -3.0, 3.0) * sc.preset.bare_noise;
      pos.push_back({x, y, z});
    }
  write_text(out.path("bare_earth.obj"), "# owtbuild synth: bare earth, 1 m grid\n" +
                                             mesh_obj_text(pos, grid_triangles(nx, ny), "v %.4f %.4f %.4f\n"));
}

/// truth/terrain.obj (whole ground on a 0.5 m grid), truth/terrain_visible.obj (the ground
/// with the footprints cut out) and truth/building_<id>.obj (the true solids).
void write_truth_meshes(const Scene& sc, const OutputDir& out) {
  const double s = 0.5;
  int nx = int(std::lround(sc.size_x / s)), ny = int(std::lround(sc.size_y / s));
  std::vector<Vec3> pos;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = sc.size_x * i / nx, y = sc.size_y * j / ny;
      pos.push_back({x, y, sc.terrain.height(x, y)});
    }
  std::vector<Tri> tris = grid_triangles(nx, ny);
  write_text(out.path("truth/terrain.obj"), mesh_obj_text(pos, tris, "v %.4f %.4f %.4f\n"));
  synth::triangulate_visible_terrain(sc, s, pos, tris);
  write_text(out.path("truth/terrain_visible.obj"), mesh_obj_text(pos, tris, "v %.6f %.6f %.6f\n"));
  for (const Building& b : sc.buildings)
    write_text(out.path("truth/building_" + std::to_string(b.id) + ".obj"), building_obj_text(b));
}

SynthSummary summarise(const Scene& sc, const std::vector<TileResult>& results) {
  SynthSummary sum;
  sum.tiles = sc.num_tiles();
  sum.buildings = int(sc.buildings.size());
  for (const TileResult& r : results) {
    sum.faces += r.triangles;
    sum.vertices += r.vertices;
    sum.flipped += r.flipped.size();
    sum.hole_faces += r.hole_faces;
    sum.holes += r.holes;
    sum.bowties += r.bowties;
    sum.bowtie_faces += r.bowtie_faces;
    sum.defect_faces += r.sinker_faces + r.floater_faces;
  }
  sum.sinkers = sc.sinkers.size();
  sum.floaters = sc.floaters.size();
  return sum;
}

/// A tile's entry in truth.json "production": "tiles".
json tile_json(const TileResult& r) {
  json tj;
  tj["name"] = r.name;
  tj["extent"] = r.extent;
  tj["triangles"] = r.triangles;
  tj["vertices"] = r.vertices;
  tj["texel_m"] = std::round(r.texel * 1e4) / 1e4;
  tj["hole_faces"] = r.hole_faces;
  tj["holes"] = r.holes;
  tj["bowties"] = r.bowties;
  tj["bowtie_faces"] = r.bowtie_faces;
  tj["fins"] = 0;
  tj["flipped"] = r.flipped.size();
  tj["sinkers"] = r.sinkers;
  tj["floaters"] = r.floaters;
  tj["sinker_faces"] = r.sinker_faces;
  tj["floater_faces"] = r.floater_faces;
  tj["crop_fixed_faces"] = r.crop_fixed;
  return tj;
}

/// A tile's entry in labels.json: per face class, surface code, and the flipped faces.
json tile_labels_json(const TileResult& r) {
  json lj;
  lj["name"] = r.name;
  lj["faces"] = r.surface.size();
  std::vector<int> cls(r.surface.size());
  for (std::size_t f = 0; f < cls.size(); ++f) cls[f] = r.surface[f] < 0 ? 3 : (r.surface[f] == 0 ? 0 : 1);
  lj["class"] = cls;
  lj["surface"] = r.surface;
  lj["flipped"] = r.flipped;
  return lj;
}

/// truth.json "terrain": the height function's parameters, the ground colour and the meshes.
json terrain_json(const Scene& sc) {
  json tp;
  const auto& T = sc.terrain;
  tp["z_base"] = T.z_base;
  tp["gx"] = T.gx;
  tp["gy"] = T.gy;
  tp["cx"] = T.cx;
  tp["cy"] = T.cy;
  json oct = json::array();
  for (const auto& o : T.octaves) oct.push_back(json::array({o.amp, o.wavelength, o.seed}));
  tp["octaves"] = oct;
  tp["noise"] = "owt-value-noise (quintic fade, splitmix64 lattice hash)";
  json pads = json::array();
  for (const auto& p : T.pads) pads.push_back({{"ring", p.ring}, {"z0", p.z0}, {"r0", p.r0}, {"r1", p.r1}});
  tp["pads"] = pads;
  return {{"params", tp}, {"color", sc.ground_colour.to_json()}, {"mesh", "terrain.obj"},
          {"visible_mesh", "terrain_visible.obj"}, {"bare_earth", "../bare_earth.obj"}};
}

/// truth.json "defects": the blobs and the counts of the planted mesh defects.
json defects_json(const Scene& sc, const SynthSummary& sum) {
  json d;
  json sj = json::array(), fj = json::array();
  for (const auto& b : sc.sinkers) sj.push_back(blob_json(b, sc));
  for (const auto& b : sc.floaters) fj.push_back(blob_json(b, sc));
  d["sinkers"] = sj;
  d["floaters"] = fj;
  d["vertex_noise_sigma"] = sc.preset.noise_sigma;
  d["flipped"] = sum.flipped;
  d["hole_faces"] = sum.hole_faces;
  d["holes"] = sum.holes;
  d["bowties"] = sum.bowties;
  d["bowtie_faces"] = sum.bowtie_faces;
  return d;
}

/// truth/truth.json (owtbuild-eval-truth/1).
void write_truth_json(const Scene& sc, uint64_t seed, const SynthSummary& sum, const std::vector<TileResult>& results,
                      const OutputDir& out) {
  const synth::Preset& preset = sc.preset;
  json t;
  t["format"] = "owtbuild-eval-truth/1";
  t["generator"] = "owtbuild synth";
  t["seed"] = seed;
  t["preset"] = preset.name;
  t["size"] = sc.size_x;
  t["srs"] = sc.srs;
  t["srs_origin"] = vec3(sc.srs_origin);
  t["domain"] = json::array({0.0, 0.0, sc.size_x, sc.size_y});
  t["tiling"] = {{"tile_size", preset.tile_size}, {"overlap", preset.overlap}, {"tiles_x", preset.tiles_x},
                 {"tiles_y", preset.tiles_y}};
  t["classes"] = {{"0", "ground"}, {"1", "building"}, {"2", "tree"}, {"3", "defect"}};
  t["terrain"] = terrain_json(sc);
  json bj = json::array();
  for (const Building& b : sc.buildings) bj.push_back(building_json(b));
  t["buildings"] = bj;
  t["trees"] = json::array();
  t["defects"] = defects_json(sc, sum);
  json tiles = json::array();
  for (const TileResult& r : results) tiles.push_back(tile_json(r));
  t["production"] = {{"tiles", tiles}, {"total_triangles", sum.faces}, {"total_vertices", sum.vertices}};
  write_text(out.path("truth/truth.json"), t.dump(1) + "\n");
}

/// truth/labels.json (owtbuild-synth-labels/1).
void write_labels_json(const std::vector<TileResult>& results, const OutputDir& out) {
  json label_tiles = json::array();
  for (const TileResult& r : results) label_tiles.push_back(tile_labels_json(r));
  json labels;
  labels["format"] = "owtbuild-synth-labels/1";
  labels["classes"] = {{"0", "ground"}, {"1", "building"}, {"3", "defect"}};
  labels["surface"] = "per face: -1 defect, 0 ground, building b face k = 1000*b + k";
  labels["tiles"] = label_tiles;
  write_text(out.path("truth/labels.json"), labels.dump() + "\n");
}

}  // namespace

SynthSummary write_synth_inset(const std::string& dir, const SynthParams& params) {
  const synth::Preset preset = params.preset == "site" && params.size > 0 ? synth::site_preset(params.size) : synth::get_preset(params.preset);
  if (params.threads < 0) throw UsageError("synth: --threads must be >= 0");
  const Scene sc = synth::make_scene(params.seed, preset);
  OutputDir out(dir);

  const std::vector<TileResult> results = write_production_tiles(sc, out, params.threads);
  write_metadata(sc, out);
  write_bare_earth(sc, params.seed, out);
  write_truth_meshes(sc, out);
  const SynthSummary sum = summarise(sc, results);
  write_truth_json(sc, params.seed, sum, results, out);
  write_labels_json(results, out);

  out.commit();
  return sum;
}

}  // namespace owt
