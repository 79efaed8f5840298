#pragma once
/// Texturing (`owtbuild texture`, issue 5): gives a remeshed (or low-poly) surface the real photo
/// texture of the original textured soup again, in one atlas (see docs/texture.md).
///
///  1. charts: faces grouped by normal (or by the plane segments passed in), chart boundaries
///     cleaned by a max-flow cut (alpha expansion, Potts), charts that distort too much split;
///  2. per chart the projection onto its mean plane, LSCM (Eigen sparse) where that distorts,
///     scaled to a uniform texel size;
///  3. atlas packing (own skyline packer with rotations), gutters, several pages when needed;
///  4. bake: per texel a ray along the face normal (both ways, nearest hit within a bound) into
///     the source (Embree 3, packets of 8 or single rays; TBB threads), bilinear source lookup,
///     gutter dilation so mipmaps show no seams;
///  5. artist plane atlas: major walls / roofs rendered orthographically in their own plane.
/// No Embree / Eigen / CGAL types appear here; the source is read through owt::Source.
#include <owt/adjacency.hpp>
#include <owt/image.hpp>
#include <owt/segment.hpp>
#include <owt/soup.hpp>
#include <owt/source.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace owt {

/// Parameters of the texture stage (retexture / bake).
struct TextureParams {
  double texel_size = 0.02;  ///< metres per texel (uniform over the atlas); > 0
  int page_size = 4096;      ///< maximal page width and height in texels (>= 64)
  int gutter = 4;            ///< texels of padding around each chart, filled by dilation (>= 1)
  /// Charts: faces whose normal deviates more than this from the chart axis do not join it.
  double chart_angle_deg = 40.0;
  /// Weight of the boundary length against the normal deviation in the max-flow cleaning
  /// (0 = no cleaning). Dimensionless: boundary cost = weight * edge length * mean edge length.
  double chart_smoothness = 0.2;
  /// A chart is split when the area-weighted 95th percentile of its area stretch max(r, 1/r)
  /// exceeds 1 + max_stretch, or when any of its triangles is flipped in UV. Each chart is first
  /// projected onto its mean plane; LSCM runs only when that projection fails this test.
  double max_stretch = 0.15;
  /// The area stretch r is measured over square blocks of this many texels of the chart's UV
  /// plane (faces binned by UV centroid; 0 = per face). Blocks average out the voxel-scale
  /// normal noise of remeshed (marching-cubes) faces, which per face reads as distortion.
  double stretch_block = 8.0;
  /// A chart whose plane projection fails the stretch test and that has more faces than this is
  /// split before any LSCM solve (sparse factorisation cost grows faster than the face count).
  /// 0 = no cap.
  int max_chart_faces = 50000;
  /// Bake rays go both ways along the destination face normal; the nearest source hit within
  /// this distance (metres) is taken. 0 = 4 * texel_size + 0.25 m.
  double ray_distance = 0.0;
  bool packets = true;  ///< Embree rtcIntersect8 packets (true) or single rays rtcIntersect1
  int threads = 0;      ///< 0 = all cores
  /// Colour of texels whose ray found no source surface (and of unused atlas space).
  std::array<uint8_t, 3> background{0, 0, 0};
  /// Shrink each page to its used extent (rounded up to a multiple of 4) instead of page_size².
  bool crop_pages = true;
};

/// What the bake did.
struct BakeStats {
  std::size_t texels = 0;        ///< texels inside destination triangles (rays cast for them)
  std::size_t texels_hit = 0;    ///< of those, texels whose rays hit the source
  std::size_t texels_dilated = 0;///< gutter / missed texels filled from their neighbours
  std::size_t rays = 0;
  double seconds = 0;          ///< whole bake (includes the two below)
  double seconds_bvh = 0;      ///< Embree scene build over the source
  double seconds_dilate = 0;   ///< gutter dilation
  double coverage() const { return texels ? double(texels_hit) / double(texels) : 0.0; }
};

/// A textured mesh: `soup` has corner_uvs, face_material = page index, and one material per page
/// (texture_path empty until write_textured_mesh writes the pages).
struct TexturedMesh {
  TriangleSoup soup;
  std::vector<Image> pages;  ///< RGB, one per material of `soup`
  std::size_t charts = 0;        ///< final charts in the atlas
  std::size_t charts_split = 0;  ///< splits done for distortion, flips or page size
  double atlas_fill = 0;         ///< texels inside triangles / total page texels
  BakeStats bake;
  /// Wall times: seconds_param = the whole atlas (make_atlas_uvs), of which seconds_charts for
  /// make_charts and seconds_pack for the packing.
  double seconds_charts = 0, seconds_param = 0, seconds_pack = 0;
};

/// Decoded textures of a soup, indexed like its materials (an empty Image for an untextured
/// material and for one no face uses). Throws InputError when a texture cannot be decoded.
std::vector<Image> load_textures(const TriangleSoup& soup);

/// Colour (RGB in [0,1]) of `soup` at a point of face `face` given by barycentric coordinates
/// (weights of corners 0,1,2): bilinear lookup of the material texture at the interpolated UV
/// (clamped to the image), the material's diffuse colour when untextured or without UVs, and
/// mid grey without material. `textures` as from load_textures (or TexturedMesh::pages).
std::array<float, 3> sample_texture(const TriangleSoup& soup, const std::vector<Image>& textures,
                                    std::size_t face, const std::array<double, 3>& barycentric);

/// Chart id per face (0..n-1, every chart edge-connected through welded vertices).
/// `face_segment` (optional, one per face, -1 = none) seeds the charts with plane segments.
std::vector<int32_t> make_charts(const TriangleSoup& mesh, const TextureParams& params = {},
                                 const std::vector<int32_t>* face_segment = nullptr);

/// Charts + LSCM + packing: returns `mesh` with corner_uvs, face_material = page and one material
/// per page, and the page sizes (width, height). Does not bake.
/// `adjacency`: the mesh's face adjacency through its exact-position weld (for a mesh whose
/// vertices are unique by position, as every remeshed surface, that is face_adjacency(mesh)),
/// or null to build it here.
TriangleSoup make_atlas_uvs(const TriangleSoup& mesh, const TextureParams& params,
                            const std::vector<int32_t>* face_segment, std::vector<std::array<int, 2>>* page_sizes,
                            std::size_t* charts = nullptr, std::size_t* charts_split = nullptr,
                            double* seconds_charts = nullptr, double* seconds_pack = nullptr,
                            const FaceAdjacency* adjacency = nullptr);

/// Bakes `source` (the textured input, its decoded textures and its ray caster) onto
/// `destination`, which must carry corner_uvs and face_material = page index into `page_sizes`.
/// Returns one RGB image per page. Usable on any UV-mapped destination (the low-poly models
/// too). Throws UsageError on inconsistent input.
std::vector<Image> bake(const TriangleSoup& destination, const std::vector<std::array<int, 2>>& page_sizes,
                        const Source& source, const TextureParams& params = {}, BakeStats* stats = nullptr);

/// The whole stage: atlas for `destination`, baked from `source`. Throws UsageError for bad
/// parameters or an empty destination.
TexturedMesh retexture(const TriangleSoup& destination, const Source& source, const TextureParams& params = {},
                       const std::vector<int32_t>* face_segment = nullptr,
                       const FaceAdjacency* adjacency = nullptr);

/// Writes `<dir>/<stem>_atlas<i>.png`, `<dir>/<stem>.obj` (+ .mtl) and `<dir>/<stem>.glb`
/// (glb with `extras_json` and positions relative to `offset`). Sets the materials' texture_path
/// in `mesh.soup` to the written PNGs.
void write_textured_mesh(TexturedMesh& mesh, const std::string& dir, const std::string& stem = "textured",
                         const std::string& extras_json = "", const Vec3& offset = {0, 0, 0});

// ---------------------------------------------------------------------------------------------
// Artist plane atlas

/// One major plane of a building.
struct AtlasPlane {
  int id = 0;
  PlaneType type = PlaneType::wall;          ///< planes.json spells it "wall" or "roof"
  std::array<double, 4> plane{0, 0, 1, 0};   ///< nx, ny, nz, d with n·p + d = 0 (unit normal)
  double area = 0;                           ///< m² of its faces
  std::vector<uint32_t> faces;               ///< faces of the mesh that lie on it
};

struct PlaneAtlasParams {
  double texel_size = 0.02;  ///< metres per texel
  int page_size = 4096;      ///< max atlas width/height; planes that do not fit are left out
  int gutter = 4;            ///< texels between planes (dilated)
  double min_area = 2.0;     ///< planes smaller than this (m²) are not major
  /// Normal z above which a plane is a roof (else a wall).
  double roof_min_nz = 0.3;
  double ray_distance = 0.0;  ///< as TextureParams::ray_distance
  int threads = 0;
};

/// Major planes of a building: segments (id >= 0) of faces labelled building (label 1; ground 0
/// and other labels never enter) with area >= min_area, plane fitted by area-weighted normal.
/// `faces` restricts to one building (nullptr = all faces).
std::vector<AtlasPlane> major_planes(const TriangleSoup& mesh, const std::vector<int32_t>& label,
                                     const std::vector<int32_t>& segment, const std::vector<uint32_t>* faces,
                                     const PlaneAtlasParams& params = {});

struct PlaneAtlasEntry {
  AtlasPlane plane;
  int x = 0, y = 0, w = 0, h = 0;  ///< atlas rectangle in texels (top-left origin)
  bool rotated = false;            ///< plane u axis runs along the atlas y axis
  /// Texel (x, y) of the rectangle has its centre at origin + (x - this->x + .5) t u + (y - this->y + .5) t v.
  std::array<double, 3> origin{}, u{}, v{};
};

struct PlaneAtlas {
  Image image;  ///< RGBA; alpha 0 outside the planes' faces (so no ground texel can appear)
  std::vector<PlaneAtlasEntry> planes;
  std::vector<int> skipped;  ///< plane ids that did not fit the page
  double texel_size = 0;
};

/// Renders each plane orthographically in its own plane: a texel is used when its centre
/// projects into one of the plane's (non-ground) faces; its colour comes from a ray along the
/// plane normal into `source`. Faces with label 0 are never rendered.
PlaneAtlas render_plane_atlas(const TriangleSoup& mesh, const std::vector<int32_t>& label,
                              const std::vector<AtlasPlane>& planes, const Source& source,
                              const PlaneAtlasParams& params = {});

/// planes.json text: {"texel_size", "width", "height", "planes": [{id, type, plane, area,
/// rect:[x,y,w,h], rotated, origin, u, v}]}.
std::string plane_atlas_json(const PlaneAtlas& atlas);
/// Writes planes.png and planes.json (atomically).
void write_plane_atlas(const PlaneAtlas& atlas, const std::string& png_path, const std::string& json_path);

// ---------------------------------------------------------------------------------------------
// Texture quality

struct TextureScore {
  double psnr = 0;      ///< dB over RGB, 8-bit scale, samples that hit a non-background texel
  double mae = 0;       ///< mean absolute error (0..255)
  double coverage = 0;  ///< share of samples whose texel is not background
  std::size_t samples = 0;
};

/// PSNR (dB) of a mean squared colour error on the 8-bit scale: 10 log10(255² / mse), at most
/// 99 dB; 99 for mse 0 (an exact match). The one conversion of texture_score and the evaluator.
double psnr_from_mse(double mse);

/// Compares the colour of a textured soup (sample_texture) with a reference colour function at
/// `count` area-uniform sample points (deterministic). `truth(p, face)` returns RGB in [0,1];
/// a sample whose textured colour equals `background` exactly counts as not covered.
TextureScore texture_score(const TriangleSoup& textured, const std::vector<Image>& textures,
                           const std::function<std::array<float, 3>(const Vec3&, std::size_t)>& truth,
                           std::size_t count, uint64_t seed = 1, std::array<uint8_t, 3> background = {0, 0, 0});

}  // namespace owt
