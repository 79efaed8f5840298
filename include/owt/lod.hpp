#pragma once
/// Low-poly building models (issue 6, first part): from a segmented surface, one closed planar
/// solid per building by stitching its segments' boundaries into polygons whose corners lie
/// where their planes meet; validation, and a footprint-prism fallback. See docs/lod.md.
#include <owt/georef.hpp>
#include <owt/segment.hpp>
#include <owt/soup.hpp>
#include <owt/source.hpp>
#include <owt/texture.hpp>

#include <string>
#include <vector>

namespace owt {

struct LodParams {
  /// Non-ground faces without a segment (rounded corners, unplanar strips) next to a building
  /// join the adjacent segment whose plane is nearest, up to this many rings of faces ...
  int fill_rings = 30;
  /// ... and only when their centroid is within this distance (m) of that plane.
  double fill_max_distance = 1.0;
  /// Adjacent segments of one building whose normals differ by less than this (degrees, 0 = off)
  /// and whose area centroids lie within `coplanar_distance` (m) of the other's plane are one
  /// region with a refitted plane.
  double coplanar_angle_deg = 10.0;
  double coplanar_distance = 0.3;
  /// Wall planes whose normal is within this many degrees of horizontal are made exactly
  /// vertical through the area centroid of their faces (0 = off).
  double vertical_wall_deg = 5.0;
  /// Boundary runs (consecutive edges against the same neighbour region) shorter than this (m)
  /// are noise and join their neighbours; > 0.
  double min_run_length = 0.3;
  /// The ground plane of a building is horizontal at this quantile of the heights of its seam
  /// against the ground (0 = lowest, 0.5 = median). Low: on sloped terrain a building's floor
  /// (and the foot of its walls) is at the lowest terrain point of its footprint, as in the
  /// truth of both synthetic generators; not 0, so one low outlier edge does not set it.
  double ground_quantile = 0.05;
  /// Mesh boundary edges (holes, cracks) lower than this (m) above the ground seam height count
  /// as ground seam; higher ones are gaps that join their neighbouring runs.
  double ground_gap_height = 0.5;
  /// Corners closer than this (m) are one corner (where four or more planes meet); its position
  /// is then the least-squares point of all their planes.
  double corner_merge_distance = 0.25;
  /// A corner solved from its planes may move at most this far (m) from where the mesh has it.
  double max_corner_shift = 2.0;
  /// Three planes whose unit normals' triple product is below this meet in no point (ground and
  /// a flat roof, two parallel walls): such a corner in a region's cycle means the cycle lost a
  /// neighbour to a mesh gap, and the neighbour the other cycles saw there is put back
  /// (docs/lod.md, "Stitching"); in [0, 1), 0 = off. 0.1 is about 6 degrees.
  double degenerate_corner_sine = 0.1;
  /// Every model polygon must be planar within this (m).
  double planarity_tolerance = 0.01;
  /// Weight of the pull towards the mesh position in the corner least squares (keeps
  /// near-parallel plane triples bounded); dimensionless, >= 0.
  double corner_regularization = 1e-6;
  /// Fallback footprint: hull corners closer than this (m) to the chord of their neighbours are
  /// dropped (a slightly smaller footprint with far fewer walls).
  double footprint_simplify = 0.2;
  /// Allow the footprint-prism fallback for buildings whose stitched model fails validation.
  bool fallback = true;
  /// Check self-intersections (exact; the most expensive validation step).
  bool check_self_intersections = true;

  // --- roof-driven models (docs/lod.md, "Roof-driven models"), where stitching fails ---
  bool stitch = true;                 ///< try the cycle stitching first (off: roof-driven only)
  bool roof_driven = true;            ///< roof-driven reconstruction before any prism
  double footprint_cell = 0.25;       ///< raster pixel (m) of footprints and surface heights; > 0
  double footprint_closing = 0.5;     ///< morphological closing radius (m) of the occupancy
  double outline_tolerance = 0.3;     ///< Douglas–Peucker tolerance (m) of the traced outline
  double snap_angle_deg = 15;         ///< edges/lines within this of the dominant direction (or its normal) snap to it
  double parallel_angle_deg = 8;      ///< consecutive outline edges closer than this in direction are parallel (merged or jogged)
  double min_edge_length = 1.0;       ///< outline edges and jogs shorter than this (m) are dropped
  double roof_min_plane_area = 1.0;   ///< roof / wall segments smaller than this (m²) give no plane or line
  /// Footprint edges move to the walls the capture saw under the eaves (docs/lod.md, "Walls at
  /// the observed wall planes"): at most wall_snap_max_inward (m) in, wall_snap_max_outward
  /// out, when at least wall_snap_min_area (m²) of vertical surface of any label faces out
  /// through the edge at one offset.
  bool wall_snap = true;
  double wall_snap_max_inward = 1.5;
  double wall_snap_max_outward = 0.5;
  double wall_snap_min_area = 2.0;
  /// Roof segments steeper than this (degrees from horizontal) are no roof plane: a retaining
  /// wall, an embankment or a tank's shell that the segmentation calls roof (|n.z| above its
  /// wall_max_nz) extends far outside the building's height range when intersected.
  double roof_max_slope_deg = 60;
  double roof_merge_angle_deg = 5;    ///< roof planes closer than this in normal ...
  double roof_merge_distance = 0.3;   ///< ... and height (m, at the smaller one's centroid) are one plane
  double intersection_min_angle_deg = 10;  ///< roof planes more parallel than this are never intersected
  double line_merge_angle_deg = 3;    ///< a partition line this close in direction ...
  double line_merge_distance = 0.3;   ///< ... and offset (m) to an earlier line or footprint edge is dropped
  int max_roof_planes = 24;           ///< largest roof planes kept per building
  int max_lines = 64;                 ///< partition lines kept per building
  double label_truncation = 2.0;      ///< data term: |plane height - surface height| capped at this (m)
  double label_smoothness = 0.2;      ///< graph cut: cost per m of boundary between different planes (m²/m)
  /// Size rule for rooftop tanks and stair heads: a roof part (connected cells of one plane)
  /// smaller than this (m²) is absorbed into its neighbour with the longest shared boundary;
  /// larger parts stay as their own blocks with vertical walls.
  double roof_part_min_area = 2.0;
  double min_roof_height = 0.5;       ///< a roof plane must be this far (m) above the floor over its cell
  double bbox_tolerance = 1.0;        ///< every roof-driven corner within the building's box grown by this (m)
  /// A building with a face within this distance (m, horizontal) of the mesh's outer boundary
  /// is cut by the edge of the capture: status partial.
  double partial_margin = 0.5;
  /// Bake rays of a model's texture reach this far (m) both ways along the face normal when the
  /// texture parameters leave `ray_distance` at its default: a regularised wall or roof lies up
  /// to about `bbox_tolerance` off the capture's surface (an outline snapped to the dominant
  /// direction, a curved roof cut into planes), farther than the patch's default reach.
  double texture_ray_distance = 1.5;
};

/// CityGML semantic surface type of a model polygon. Strings only at the file boundary (CityJSON)
/// and in messages.
enum class SurfaceType { roof, wall, ground };
/// "RoofSurface", "WallSurface", "GroundSurface".
const char* to_cityjson_name(SurfaceType t);

/// Status of a building model. Strings only at the file boundary (report.json, CityJSON).
enum class ModelStatus {
  ok,        ///< a valid model of the whole building (stitched or roof-driven)
  partial,   ///< a valid model of what the capture holds: the building is cut by its edge
  fallback,  ///< a footprint prism: both the stitching and the roof-driven path failed
  failed,    ///< no geometry
};
/// "ok", "partial", "fallback", "failed".
const char* to_string(ModelStatus s);

/// How the geometry of a model was made.
enum class ModelMethod { none, stitched, roof_driven, prism };
/// "none", "stitched", "roof_driven", "prism".
const char* to_string(ModelMethod m);

struct BuildingModel {
  int id = -1;                 ///< building instance id of the Segmentation
  ModelStatus status = ModelStatus::failed;
  ModelMethod method = ModelMethod::none;
  std::string reason;          ///< why the stitched (and roof-driven) model was rejected / why nothing was built
  std::vector<std::vector<Vec3>> polygons;  ///< planar, outward (counter-clockwise seen from outside)
  std::vector<SurfaceType> polygon_types;   ///< one per polygon
  TriangleSoup solid;          ///< triangulated polygons, shared corners (closed 2-manifold)
  double volume = 0;           ///< m³
  int walls_moved = 0;         ///< roof-driven: footprint edges moved to observed walls (LodParams::wall_snap)
};

/// Checks a model (closed, 2-manifold, no self-intersections, planar polygons, positive volume)
/// and returns an empty string when it is valid, otherwise the first problem found.
std::string validate_model(const BuildingModel& model, const LodParams& params = {});

/// One model per building instance of `seg` (id order). A building whose stitched model fails
/// gets a roof-driven model; when that fails too, a footprint prism (status fallback with both
/// reasons) or status failed; buildings cut by the mesh's outer boundary are partial. One
/// failing building never stops the others. Throws UsageError for bad params or a segmentation whose
/// per-face arrays do not match the soup.
std::vector<BuildingModel> build_models(const TriangleSoup& soup, const Segmentation& seg,
                                        const LodParams& params = {});

/// Which of `points` (samples of model `m`) no camera can see: more than `depth` (m) under
/// `earth` (when not empty: a wall extruded to the lowest terrain point of a footprint on a
/// slope) or within `shared` (m) of another model of `models` (other id; a wall shared with a
/// neighbour). 1 = hidden. For the model -> capture distance of the run report.
std::vector<char> hidden_model_samples(const std::vector<Vec3>& points, const BuildingModel& m,
                                       const std::vector<BuildingModel>& models, const BareEarth& earth,
                                       double depth = 0.3, double shared = 0.1);

/// The footprint prism of a set of points: convex hull of their XY (corners closer than
/// `simplify` metres to the chord of their neighbours dropped) from z0 to z1 (> z0).
/// Status fallback, method prism; empty polygons when the hull is degenerate.
BuildingModel footprint_prism(const std::vector<Vec3>& points, double z0, double z1, double simplify = 0.2);

/// The texture of a model as the run stage writes it: an atlas of the model's own triangles
/// (make_atlas_uvs, no segment seeds) baked from the run's `source` (its one ray caster) with
/// `params` (texel size, ray distance, ...). Throws UsageError for a model without geometry.
TexturedMesh texture_model(const BuildingModel& model, const Source& source, const TextureParams& params = {});

/// Writes CityJSON 2.0: one Building per model with polygons (status ok, partial or fallback), geometry
/// LoD 2.2 Solid with semantic surfaces; `transform` scale 0.001 and translate = georef origin +
/// the minimum corner of all models; metadata.referenceSystem from epsg_code(georef) when the
/// georef is known. Written atomically.
void write_cityjson(const std::string& path, const std::vector<BuildingModel>& models, const Georef& georef);

}  // namespace owt
