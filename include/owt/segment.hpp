#pragma once
/// Segmentation (`owtbuild segment`, issue 4) of a remeshed surface into ground, buildings
/// (instances, planar segments) and other clutter. See docs/segment.md.
///
///  1. bare earth: given (mesh or float GeoTIFF DEM, read_bare_earth) or estimated from the mesh
///     by a progressive morphological filter over a min-height raster (estimate_bare_earth);
///  2. initial partition: deterministic region growing of planes on the face dual graph;
///     wall planes = near-vertical planes at least `wall_min_height` tall;
///  3. ground cut: binary min-cut (Boykov–Kolmogorov) on the dual graph, ground seeds (upright,
///     near the bare earth) tied to the source, wall faces to the sink, Katz–Tal edge capacities
///     from dihedral angles (concave creases are cheap to cut);
///  4. planes of the non-ground faces: region growing, graph-cut boundary refinement
///     (multi-label alpha-expansion or sequential binary cuts), merge of near-coplanar neighbours,
///     absorption of tiny segments; curved segments (quadric fit: tree crowns, blobs) are clutter;
///  5. instances: connected groups of planar non-ground faces with a wall or enough height.
#include <owt/adjacency.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/soup.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace owt {

/// A bare-earth height field z(x, y) on a regular grid (cell centres at x0 + i*cell, y0 + j*cell).
struct BareEarth {
  double x0 = 0, y0 = 0, cell = 1;
  int nx = 0, ny = 0;
  std::vector<float> z;  ///< nx*ny, row-major (j*nx + i); every value finite (holes are filled)
  bool empty() const { return nx <= 0 || ny <= 0; }
  /// Bilinear height at (x, y); outside the grid the nearest border value. Empty grid: NaN.
  double height(double x, double y) const;
};

struct BareEarthParams {
  double cell = 1.0;            ///< raster cell (m) of the estimate / of a rasterised mesh; > 0
  /// Progressive morphological filter: windows 1, 3, 5, ... cells, doubling up to this size (m);
  /// it must exceed the largest building's smaller footprint dimension.
  double max_window = 60.0;
  double slope = 0.3;           ///< terrain slope allowed between windows (dz per m)
  double dh0 = 0.3;             ///< initial elevation threshold (m)
  double dh_max = 4.0;          ///< largest elevation threshold (m): lower structures stay in the estimate
};

/// Reads a bare earth: `.obj` / `.ply` mesh (rasterised at params.cell, z = highest surface of
/// the cell — a bare earth is a height field) or a single-band float GeoTIFF (`.tif`/`.tiff`,
/// ModelPixelScale + ModelTiepoint or ModelTransformation tags; GDAL_NODATA cells filled from
/// neighbours). Throws InputError for unreadable or unsupported files.
BareEarth read_bare_earth(const std::string& path, const BareEarthParams& params = {});

/// Rasterises a height-field mesh (the highest triangle above each cell centre; cells no
/// triangle covers are filled from their neighbours). Empty soup gives an empty grid.
BareEarth bare_earth_from_mesh(const TriangleSoup& soup, double cell);

/// Estimates the bare earth of a surface mesh (progressive morphological filter, Zhang et al.
/// 2003, over the per-cell minimum height; non-ground cells refilled by harmonic interpolation).
BareEarth estimate_bare_earth(const TriangleSoup& soup, const BareEarthParams& params = {});

enum class RefineMethod {
  none,
  alpha_expansion,  ///< multi-label alpha-expansion per building (CGAL::alpha_expansion_graphcut)
  binary,           ///< sequential binary min-cuts along each pair of adjacent segments
};

struct SegmentParams {
  // --- ground ---
  double ground_seed_height = 0.3;  ///< |z - bare earth| below this (m) + upright = ground seed
  double ground_seed_min_nz = 0.85; ///< upright: normal z above this
  double ground_height_sigma = 0.8; ///< soft data term: ground likelihood exp(-(h/sigma)^2)
  double nonground_height = 4.5;    ///< faces higher than this above the bare earth: sink seeds
  double ground_smoothness = 2.0;   ///< weight of the edge (Katz–Tal) term against the data term
  double convex_eta = 0.2;          ///< Katz–Tal: convex creases cost eta, concave ones 1
  // --- planes ---
  double plane_distance = 0.15;     ///< region growing: centroid distance to the plane (m)
  double plane_angle_deg = 20.0;    ///< region growing: face normal vs plane normal
  double min_plane_area = 1.0;      ///< regions smaller than this (m²) are not planes
  double wall_max_nz = 0.3;         ///< |n.z| below this: the plane is a wall (else a roof)
  double wall_min_height = 3.05;    ///< wall planes for the ground cut are at least this tall (m)
  double merge_angle_deg = 6.0;     ///< adjacent segments whose planes agree are merged
  double merge_distance = 0.2;      ///< ... and whose centroids lie this close to the other plane
  double absorb_area = 2.0;         ///< segments / unplanar patches below this (m²) are absorbed
  double absorb_width = 0.5;        ///< ... and so are strips narrower than this (area / diagonal, m)
  double absorb_distance = 0.4;     ///< an unplanar face joins an adjacent segment within this (m)
  /// binary by default: same eval scores as alpha-expansion on inset 42, faster (docs/segment.md)
  RefineMethod refine = RefineMethod::binary;
  double refine_smoothness = 1.0;   ///< pairwise weight in the refinement (per m of edge)
  int refine_band = 4;              ///< binary cuts: rings of faces either side of a boundary
  // --- clutter (trees, cars, blobs: label 2) ---
  /// A planar segment whose quadric fit (w = a u² + b uv + c v² + ... in its plane's frame) has
  /// a principal curvature radius below this (m) is not a plane but clutter: the region growing
  /// tiles a tree crown or a blob with small curved patches (radii 3-15 m), while walls and roofs,
  /// noisy or with rounded edges, fit with radii > 100 m (docs/segment.md). 0 = off.
  double clutter_max_radius = 25.0;
  /// Segments at least this large (m²) stay planes whatever their curvature (a bent or bulging
  /// real wall / roof): the region growing cannot tile a crown of radius below ~10 m with
  /// patches this large (tree patches measured up to 19 m², docs/segment.md).
  double clutter_max_area = 30.0;
  /// A curved segment facing up within ~25° of flat (n.z >= 0.9) with at least this share of
  /// its area in faces within 10° of its plane stays a plane: a small flat roof whose rounded
  /// eaves bend the quadric fit (a shed, a container; measured 0.51-0.95 on the real samples'
  /// small roofs, at most 0.34 on 90 % of the tree and slope patches, docs/segment.md). 1 = off.
  double clutter_flat_roof_share = 0.5;
  // --- buildings ---
  double building_min_area = 10.0;  ///< planar area (m²) of a building instance
  double building_min_height = 2.5; ///< top above the bare earth (m) of a building instance
  double building_wall_height = 2.0; ///< an instance needs a wall segment at least this tall (m)
  /// Segmented parts joined by at most this much unsegmented non-ground surface (m, centroid to
  /// centroid) are one instance: the underside of an eave or a rounded corner that the clutter
  /// test dropped separates a hall's roof from its walls (docs/segment.md). 0 = only connected
  /// segmented faces.
  double building_gap = 1.0;
  /// An instance needs a roof segment (|n.z| >= wall_max_nz) of at least this area (m²): a drone
  /// sees every roof, while the side of a tree crown, a rock face or a retaining wall in a slope
  /// passes as a wall alone (docs/segment.md, docs/real-data.md). Instances with a face within
  /// `capture_edge_margin` of the surface's outer boundary are exempt (a building cut by the edge
  /// of the capture may show only a wall). 0 = off.
  double building_min_roof_area = 4.0;
  double capture_edge_margin = 0.5;  ///< metres, horizontally (as lod's partial_margin)
  /// Storage tanks are not buildings (docs/segment.md, "Tanks"): an instance whose steep faces
  /// (|n.z| < 0.5) are at least `tank_min_steep_share` of its area (a building shows the drone
  /// mostly roof) and lie on a vertical cylinder becomes "other". The cylinder: a robust circle fit
  /// to their horizontal positions with a radius in [tank_min_radius, tank_max_radius] m, at
  /// least `tank_min_inliers` of their area within max(0.3 m, 3 % of the radius) of it at an
  /// RMS of at most `tank_max_residual` × radius, over an arc of at least `tank_min_arc_deg`
  /// (a tank cut by the capture's edge shows less than half). Straight walls fit a huge radius or
  /// a short arc, a rectangle's walls leave a residual near a tenth of the radius.
  /// tank_max_radius 0 = off.
  double tank_min_steep_share = 0.5;
  double tank_min_radius = 1.5;
  double tank_max_radius = 40.0;
  double tank_min_inliers = 0.6;
  double tank_max_residual = 0.03;
  double tank_min_arc_deg = 75.0;
  /// Tree crowns and overgrown rock are not buildings (docs/segment.md, "Vegetation"): an
  /// instance is dropped when more than this share of its area shows plant green in the source
  /// photo texture (the per-face mask of face_vegetation, owt/vegetation.hpp, passed to
  /// segment_mesh; without a mask the rule is off). 1 = off.
  double vegetation_max_share = 0.3;
  /// Attached buildings (docs/segment.md, "Attached buildings"): the roof segments of an
  /// instance (facing up, at most 60° steep) that meet at a convex edge (a ridge, a hip, the
  /// bend of a vault) or are nearly coplanar are one roof unit; units that meet only at a
  /// valley, a step or through walls are different buildings. An
  /// instance with two or more units of at least this roof area (m²) is split: every segment
  /// goes to the unit nearest to it over the surface, smaller units (stair heads, rooftop
  /// tanks, dormers) with it. A unit whose part fails the area or height rule joins the others.
  /// 0 = off.
  double split_min_roof_area = 15.0;
  double vegetation_ray_distance = 1.0;  ///< m, both ways along the face normal into the source
  BareEarthParams bare_earth;       ///< used when no bare earth is given
  int threads = 0;                  ///< 0 = all cores
};

enum class PlaneType { wall = 0, roof = 1 };

/// One planar segment: n·x + d = 0, unit normal oriented like the surface.
struct Plane {
  Vec3 n{0, 0, 1};
  double d = 0;
  PlaneType type = PlaneType::roof;
  double area = 0;    ///< m² of its faces
  int building = -1;  ///< instance id
  double zmin = 0, zmax = 0;
};

struct Segmentation {
  /// Per face (order of the input soup, or of soup_from_mesh for a SurfaceMesh):
  std::vector<int32_t> label;     ///< 0 ground, 1 building, 2 other
  std::vector<int32_t> segment;   ///< planar segment id (index into planes), -1 for ground/other
  std::vector<int32_t> building;  ///< instance id 0..buildings-1, -1 for ground/other
  std::vector<Plane> planes;
  std::size_t ground_faces = 0, building_faces = 0, other_faces = 0;
  std::size_t buildings = 0, walls = 0, roofs = 0;
  std::size_t initial_planes = 0, wall_seed_planes = 0;
  std::size_t clutter_segments = 0;  ///< planar segments dropped as curved clutter
  std::size_t tanks = 0;             ///< instances dropped as storage tanks (SegmentParams::tank_*)
  std::size_t vegetation = 0;        ///< instances dropped as vegetation (SegmentParams::vegetation_max_share)
  /// instances dropped because their top is not building_min_height over the ground around them
  /// (basins, pits: the bare earth under a pit is its floor)
  std::size_t sunken = 0;
  std::size_t split_instances = 0;   ///< instances that are parts of a split group (SegmentParams::split_min_roof_area)
  double maxflow = 0;             ///< value of the ground cut
  bool bare_earth_estimated = false;
  BareEarth bare_earth;           ///< the one used
  double seconds_bare_earth = 0, seconds_graph = 0, seconds_initial = 0, seconds_maxflow = 0,
         seconds_planes = 0, seconds_refine = 0, seconds_instances = 0, seconds_total = 0;
  std::vector<std::string> warnings;
};

/// Segments a triangle surface (faces joined across edges shared by exactly two faces, on
/// vertex indices: `adjacency` as face_adjacency(soup) returns it, or null to build it here).
/// `bare_earth` may be null (then estimated). `face_vegetation` (1 per face showing plant green
/// in the source, see owt/vegetation.hpp) may be null: then no instance is dropped as
/// vegetation. Throws UsageError for bad params or an adjacency or vegetation mask of another
/// size.
Segmentation segment_mesh(const TriangleSoup& soup, const BareEarth* bare_earth, const SegmentParams& params = {},
                          const FaceAdjacency* adjacency = nullptr,
                          const std::vector<uint8_t>* face_vegetation = nullptr);

/// The face properties of CONTRACT.md: {"label", "segment", "building"}.
std::vector<FaceIntProperty> segmentation_properties(const Segmentation& s);
/// Writes segmented.ply (write_ply with the three properties).
void write_segmented_ply(const std::string& path, const TriangleSoup& soup, const Segmentation& s);
/// Counts/timings as JSON-friendly pairs for the run report.
nlohmann::json segmentation_counts(const Segmentation& s);

/// Parses "alpha" / "alpha_expansion", "binary", "none"; throws UsageError.
RefineMethod parse_refine_method(const std::string& text);
/// "alpha_expansion", "binary" or "none".
const char* to_string(RefineMethod method);

}  // namespace owt
