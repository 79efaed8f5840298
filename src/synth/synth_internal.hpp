#pragma once
/// Internal types of the synthetic inset generator (src/synth). Not a public header: the
/// generator is reached through owt/synth.hpp; tests may include this for white-box checks.
#include <owt/image.hpp>
#include <owt/vec.hpp>

#include <nlohmann/json.hpp>

#include "../core/hash.hpp"  // relative: bench/ includes this header without src/ on its path

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace owt::synth {

// ---------------------------------------------------------------- randomness (deterministic)

using hash_detail::mix64;  // splitmix64 finaliser
inline uint64_t hash_combine(uint64_t a, uint64_t b) { return mix64(a ^ (mix64(b) + 0x632be59bd9b4e019ULL)); }
/// Hash of (seed, i, j) mapped to [0, 1).
inline double hash01(uint64_t seed, int64_t i, int64_t j) {
  uint64_t h = hash_combine(hash_combine(seed, uint64_t(i)), uint64_t(j));
  return double(h >> 11) * (1.0 / 9007199254740992.0);
}

/// splitmix64 stream generator; never seeded from the environment.
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(mix64(seed ^ 0x5851f42d4c957f2dULL)) {}
  /// The finaliser of the state before the step (mix64 adds the step itself).
  uint64_t next() {
    const uint64_t z = mix64(s_);
    s_ += 0x9e3779b97f4a7c15ULL;
    return z;
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Integer in [lo, hi] inclusive.
  int range(int lo, int hi) { return lo + int(next() % uint64_t(hi - lo + 1)); }
  /// Standard normal (Box-Muller, one value per call).
  double normal();
  uint32_t seed32() { return uint32_t(next() >> 33); }

 private:
  uint64_t s_;
};

/// Smooth value noise in [0,1] with unit lattice spacing.
double value_noise(uint64_t seed, double x, double y);

// ---------------------------------------------------------------- presets

/// All knobs of one preset (see docs/synth.md).
struct Preset {
  std::string name;
  int tiles_x = 3, tiles_y = 3;
  double tile_size = 30, overlap = 1;
  double edge = 0.4;            ///< target triangle edge length of the production mesh (m)
  int min_buildings = 1, max_buildings = 3;
  bool complex_shapes = true;   ///< L/T/U footprints allowed
  double max_slope = 0.05;      ///< terrain gradient magnitude bound
  double relief = 1.0;          ///< amplitude of the largest noise octave (m)
  double noise_sigma = 0.01;    ///< vertex noise (m)
  double flip_rate = 0.01;      ///< share of surface faces flipped
  int holes_per_tile = 2, bowties_per_tile = 1;
  int sinkers = 1, floaters = 3;
  int atlas_max = 2048;         ///< atlas side bound (texels)
  double texel = 0.025;         ///< target texel size (m)
  double bare_noise = 0.03;     ///< bare-earth vertex noise (m)
  double max_height = 15;
  /// > 0 (preset "site"): one building per node (i, j) of a grid with this spacing (m), nodes
  /// at multiples of the spacing and jittered by up to `grid_jitter`, so buildings straddle
  /// every processing-tile border that is a multiple of the spacing.
  double grid_spacing = 0;
  double grid_jitter = 0;
};
/// Throws UsageError for an unknown name.
Preset get_preset(const std::string& name);
/// The "site" preset for a square domain of `size` metres (production tiles of about 30 m).
/// Throws UsageError when size is not in [40, 5000].
Preset site_preset(double size);

// ---------------------------------------------------------------- colour functions

/// A procedural surface colour: a pure function of the 3D point. Serialised as
/// {"fn": name, "params": {...}} in truth.json.
struct ColourFn {
  enum Kind { brick, roof_tiles, membrane, ground, plain } kind = plain;
  Vec3 origin{0, 0, 0}, u{1, 0, 0}, v{0, 1, 0};  ///< surface frame (brick, roof_tiles, membrane)
  uint64_t seed = 0;
  std::array<double, 3> color{0.5, 0.5, 0.5};
  std::array<double, 3> color2{0.8, 0.78, 0.74};  ///< mortar / asphalt
  double block_w = 0.25, block_h = 0.08, joint = 0.015;
  double floor_h = 3, sill = 0.9, win_w = 1.2, win_h = 1.4, win_pitch = 2.8, win_off = 1.0, top = 10, length = 10;
  double strip = 1.0;                            ///< membrane seam spacing
  std::vector<std::array<double, 5>> roads;      ///< ground: x0, y0, dx, dy, width
  std::array<double, 3> eval(const Vec3& p) const;
  nlohmann::json to_json() const;
  static ColourFn from_json(const nlohmann::json& j);  ///< throws UsageError
};

// ---------------------------------------------------------------- scene

using P2 = std::array<double, 2>;

struct Octave {
  double amp, wavelength;
  uint64_t seed;
};
/// Terrain flattening around a footprint: height = z0 within r0 of the footprint, blended to
/// the raw terrain at r1.
struct Pad {
  std::vector<P2> ring;
  double z0 = 0, r0 = 0.5, r1 = 4;
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;  ///< ring bbox
};
struct Terrain {
  double z_base = 100, gx = 0, gy = 0, cx = 0, cy = 0;
  std::vector<Octave> octaves;
  std::vector<Pad> pads;
  double raw(double x, double y) const;
  double height(double x, double y) const;
};

enum class FaceType { wall, roof, floor };
const char* face_type_name(FaceType t);

/// One planar polygon of a true building solid; `loop` indexes Building::verts, CCW seen from
/// outside.
struct BFace {
  int id = 0;
  FaceType type = FaceType::wall;
  std::vector<int> loop;
  Vec3 normal;  ///< outward unit normal
  double d = 0; ///< plane offset: dot(normal, p) + d = 0
  Vec3 origin, u, v;  ///< in-plane orthonormal frame, cross(u, v) = normal
  double area = 0;
  ColourFn colour;
};

struct Building {
  int id = 1;
  std::string shape, roof_type;
  double base_z = 0, eave_height = 0, height = 0, roof_slope = 0;
  std::vector<P2> footprint;  ///< CCW, world XY
  P2 center{0, 0};
  double orientation_deg = 0;
  std::vector<Vec3> verts;
  std::vector<BFace> faces;
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;  ///< footprint bbox
};

/// A planted defect component (floater or sinker) with its own small mesh.
struct Blob {
  std::string kind;  ///< "floater_closed", "floater_open", "under_roof", "under_ground"
  int building = 0;  ///< sinker under a roof: its building id
  Vec3 center;
  double radius = 0;
  int tile = 0;      ///< index of the one tile that carries it
  std::vector<Vec3> pos;
  std::vector<Tri> tris;
};

struct Scene {
  uint64_t seed = 1;
  Preset preset;
  double size_x = 0, size_y = 0;
  std::string srs = "EPSG:32633";
  Vec3 srs_origin;
  Terrain terrain;
  ColourFn ground_colour;
  std::vector<Building> buildings;
  std::vector<Blob> sinkers, floaters;
  int num_tiles() const { return preset.tiles_x * preset.tiles_y; }
  /// Tile extent xmin, ymin, xmax, ymax (with overlap, clipped to the domain).
  std::array<double, 4> tile_extent(int ix, int iy) const;
  /// The tile whose core (without overlap) contains (x, y).
  int owner_tile(double x, double y) const;
};

Scene make_scene(uint64_t seed, const Preset& preset);

// ---------------------------------------------------------------- geometry helpers

bool point_in_polygon(const std::vector<P2>& poly, double x, double y);
double distance_to_polygon_boundary(const std::vector<P2>& poly, double x, double y);
double polygon_area_3d(const std::vector<Vec3>& pts, Vec3* normal_out = nullptr);

// ---------------------------------------------------------------- tiles

/// Surface code of a production face: -1 defect, 0 ground, building b face k -> b*1000 + k.
inline int surface_code(int building, int face) { return building * 1000 + face; }

struct TileMesh {
  std::string name;
  int ix = 0, iy = 0;
  std::array<double, 4> extent{};
  std::vector<Vec3> clean;  ///< noise-free positions (before the vertex noise)
  std::vector<Vec3> pos;    ///< written positions (noise, rounded to 0.1 mm)
  std::vector<Tri> tris;
  std::vector<int> surface; ///< per face, see surface_code
  std::vector<uint32_t> flipped;  ///< indices of flipped faces
  std::size_t hole_faces = 0, holes = 0, bowties = 0, bowtie_faces = 0, crop_fixed = 0;
  std::size_t sinker_faces = 0, floater_faces = 0, sinkers = 0, floaters = 0;
};

/// Triangulates the visible surface for tile (ix, iy) independently (own jitter), crops it
/// to the tile extent and plants the defects.
TileMesh build_tile(const Scene& scene, int ix, int iy);

/// Ground minus footprints over the whole domain, regular spacing, no noise (truth).
void triangulate_visible_terrain(const Scene& scene, double spacing, std::vector<Vec3>& pos,
                                 std::vector<Tri>& tris);

struct TileTexture {
  Image atlas;
  double texel = 0;
  std::vector<Vec2f> corner_uvs;  ///< 3 per face
};
/// Packs one chart per surface into an atlas and renders it from the true colour functions.
TileTexture texture_tile(const Scene& scene, const TileMesh& tile);

/// Colour function of a surface code (ground or a building face); nullptr for defects.
const ColourFn* surface_colour(const Scene& scene, int surface);

}  // namespace owt::synth
