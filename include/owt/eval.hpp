#pragma once
/// `owtbuild eval`: quality measures of docs/quality.md against a truth folder
/// (truth/truth.json "owtbuild-eval-truth/1", as written by owtbuild synth and by independent
/// generators).
#include <owt/distance.hpp>
#include <owt/image.hpp>
#include <owt/polygon.hpp>
#include <owt/soup.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace owt {

struct SegmentationParams {
  /// A result face belongs to a true surface when its centroid is within this distance of it.
  double tolerance = 0.5;
  /// True planar faces smaller than this are not counted in plane recall (m²).
  double min_face_area = 2.0;
  /// Output segments smaller than this are not counted in plane precision (m²).
  double min_segment_area = 2.0;
  int threads = 0;
};

struct EvalParams {
  std::string truth_dir;      ///< folder holding truth/truth.json (or the truth folder itself), or a
                              ///< hand-made reference .geojson (owt/reference.hpp)
  /// "remesh", "segment", "lod", "texture" (a retextured mesh, or the textured.obj of a run
  /// folder: remesh measures + texture), "reference" (a run folder against a hand-made
  /// reference), or "auto" (from the result and the truth, see docs/quality.md)
  std::string what = "auto";
  DistanceParams distance;
  SegmentationParams segmentation;  ///< (extension) ground / plane segmentation tolerances
};

/// Evaluates a result file (remeshed .ply, segmented .ply, a run output folder) against truth
/// and returns the measures as JSON. Throws InputError / UsageError.
nlohmann::json evaluate(const std::string& result_path, const EvalParams& params);

/// The true visible surface of a truth folder: visible terrain + building walls and roofs.
TriangleSoup load_true_visible_surface(const std::string& truth_dir);

// ---------------------------------------------------------------------------------------------
// Extensions (eval module): truth model, polygon triangulation and the individual measures, so
// that each measure can be used and tested on its own. Definitions: docs/quality.md.

/// One planar face of a true building (truth.json buildings[].faces[]).
struct TrueFace {
  int id = 0;
  std::string type;             ///< "wall", "roof" or "floor"
  std::vector<Vec3> polygon;    ///< planar, simple, possibly non-convex
  std::array<double, 4> plane{0, 0, 1, 0};  ///< nx, ny, nz, d (outward unit normal)
  double area = 0;              ///< m² (as stated by the truth; recomputed when absent)
  nlohmann::json color;         ///< the true colour function ({"fn", "params"}), null when absent
};

struct TrueBuilding {
  int id = 0;
  std::vector<TrueFace> faces;
};

/// A parsed truth folder ("owtbuild-eval-truth/1").
struct Truth {
  std::string dir;                      ///< the folder holding truth.json
  std::array<double, 4> domain{0, 0, 0, 0};  ///< xmin, ymin, xmax, ymax of the truth
  bool has_domain = false;
  std::string terrain_mesh;             ///< absolute path, may be empty
  std::string terrain_visible_mesh;     ///< absolute path, may be empty
  nlohmann::json terrain_color;         ///< terrain.color ({"fn", "params"}), null when absent
  std::vector<TrueBuilding> buildings;
};

/// Reads truth.json from `truth_dir` (a run folder holding truth/, the truth folder itself, or the
/// truth.json path). Throws InputError on a missing file, bad JSON or another schema.
Truth read_truth(const std::string& truth_dir);


/// The closed true solid of a building (all its faces, floors included), triangulated.
TriangleSoup true_building_solid(const TrueBuilding& building);
/// Walls and roofs of every building (no floors), triangulated.
TriangleSoup true_building_surfaces(const Truth& truth);
/// The visible terrain mesh of a truth (terrain_visible, or terrain when no visible mesh is given).
TriangleSoup load_true_terrain(const Truth& truth);


struct GroundSegmentationStats {
  /// Face-area weighted: share of area whose predicted class (label 1 = building vs not) equals
  /// the geometric truth class.
  double building_accuracy = 0;
  /// Area(pred building ∩ true building) / Area(pred building ∪ true building).
  double iou_building = 0;
  /// Three-class (ground / building / other) area-weighted accuracy.
  double accuracy = 0;
  double iou_ground = 0;
  /// confusion[true][pred] in m², classes 0 ground, 1 building, 2 other.
  std::array<std::array<double, 3>, 3> confusion{};
  double area = 0;
};

/// Ground segmentation measures of a labelled result (label per face: 0 ground, 1 building,
/// 2 other; other values count as 2). Truth class per face from geometry: building when its
/// centroid is within `tolerance` of a true wall/roof and nearer to it than to the terrain;
/// ground when within `tolerance` of the terrain (and not building); other otherwise.
GroundSegmentationStats ground_segmentation(const TriangleSoup& result, const std::vector<int32_t>& label,
                                            const TriangleSoup& true_buildings, const TriangleSoup& true_terrain,
                                            const SegmentationParams& params = {});

struct PlaneSegmentationStats {
  std::size_t true_faces = 0;       ///< true wall/roof faces of area >= min_face_area
  std::size_t matched_faces = 0;
  std::size_t segments = 0;         ///< output segments (id >= 0) of area >= min_segment_area
  std::size_t matched_segments = 0;
  double recall = 0, precision = 0;
  struct Face {
    int building = 0, face = 0;
    std::string type;
    double area = 0;
    int best_segment = -1;          ///< -1 when no segment overlaps it
    double overlap = 0, segment_area = 0;
    bool matched = false;
  };
  std::vector<Face> faces;
};

/// Plane segmentation measures (face property `segment`, -1 = none). A result face overlaps
/// the true face it projects onto (inside the polygon, within `tolerance` of its plane, nearest
/// one when several); overlap(true face, segment) = area of such result faces of that segment.
PlaneSegmentationStats plane_segmentation(const TriangleSoup& result, const std::vector<int32_t>& segment,
                                          const Truth& truth, const SegmentationParams& params = {});

// ---------------------------------------------------------------------------------------------
// Texture measures (docs/quality.md "Texture")

using ColourFunction = std::function<std::array<float, 3>(const Vec3&)>;

/// True surfaces with a colour function per triangle (the truth side of the texture measures).
struct ColouredSurface {
  TriangleSoup soup;                  ///< true surfaces, triangulated
  std::vector<uint32_t> face_fn;      ///< per triangle of `soup`: index into `fns`
  std::vector<ColourFunction> fns;    ///< RGB in [0,1] at a point of the surface
  std::vector<std::string> fn_class;  ///< per fn: "ground", "wall", "roof" or "floor"
};

/// The coloured true visible surface of a truth: visible terrain (terrain.color) + every wall and
/// roof (faces[].color), colour functions evaluated by owt::synth_colour_function. Throws
/// UsageError, saying which function, when one is missing or not one this project can evaluate
/// (e.g. another generator's "wall"): such a truth's texture is not measurable.
ColouredSurface true_coloured_surface(const Truth& truth);
/// All faces of one building (floor included), coloured. Throws UsageError as above.
ColouredSurface true_coloured_building(const TrueBuilding& building);

struct TextureEvalParams {
  double samples_per_m2 = 50;         ///< area-uniform sample density on the textured mesh
  std::size_t max_samples = 2000000;  ///< density is lowered to fit
  uint64_t seed = 1;
  /// Samples farther than this from every true surface (floaters, trees, excess geometry) are
  /// not scored: their true colour is undefined (m). Infinity scores every sample.
  double max_distance = 0.25;
  std::array<uint8_t, 3> background{0, 0, 0};  ///< texel colour of "no texture" (bake background)
  int threads = 0;
};

struct TextureStats {
  double psnr = 0;   ///< dB, RGB, 8-bit scale, over covered scored samples (99 when exact)
  double mae = 0;    ///< mean absolute error per channel (0..255)
  double coverage = 0;  ///< covered / scored samples
  std::size_t samples = 0;  ///< all samples
  std::size_t scored = 0;   ///< within max_distance of the truth
  std::size_t covered = 0;  ///< scored samples whose texture is not background
};

struct TextureQuality {
  /// Every class but "floor" (the bottom of a solid is never seen; its samples are in `classes`).
  TextureStats all;
  /// The same per class of the nearest true surface (fn_class), e.g. {"ground", stats}.
  std::vector<std::pair<std::string, TextureStats>> classes;
};

/// Texture PSNR / MAE / coverage of a textured mesh (corner UVs + decoded `textures` per material,
/// see owt::load_textures) against the true colour at the nearest point of `truth`: area-uniform
/// deterministic stratified samples, model colour by owt::sample_texture (bilinear). A sample is
/// covered when its face has a decoded texture and its colour is not exactly `background`.
/// Throws UsageError on bad parameters.
TextureQuality texture_quality(const TriangleSoup& textured, const std::vector<Image>& textures,
                               const ColouredSurface& truth, const TextureEvalParams& params = {});

/// Number of planar regions of a mesh: triangles joined across shared edges (vertices welded by
/// position) when their planes agree within `angle_deg` and `offset` metres.
std::size_t count_planar_regions(const TriangleSoup& soup, double angle_deg = 1.0, double offset = 0.01);

}  // namespace owt
