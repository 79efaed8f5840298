#pragma once
/// OGC 3D Tiles 1.1 tileset of a run (`tiles/tileset.json`, see docs/formats.md): the site placed
/// on the globe by the root `transform` (local production frame -> ECEF), one tile per building
/// with its model GLB, the retextured patch as its own content below a coarser level, and the
/// building id, status and figures as 3D Tiles 1.1 tile metadata.
///
/// Axes: glTF content is Y-up and write_glb stores local (x, y, z) as glTF (x, z, -y); a 3D Tiles
/// viewer first turns glTF Y-up into Z-up ((x, y, z) -> (x, -z, y)), which gives back the local
/// frame, and then applies the tile transforms. Bounding volumes are therefore in the local frame.
#include <owt/georef.hpp>
#include <owt/image.hpp>
#include <owt/soup.hpp>
#include <owt/vec.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace owt {

/// Column-major 4x4 matrix, the order of a 3D Tiles `transform`.
using Mat4 = std::array<double, 16>;

/// The affine map from the local production frame (metres, Z up) to ECEF (WGS84) used as the
/// root transform, taken at `centre` (a local point, e.g. the site's bounding-box centre).
/// ENU:lat,lon frames: exact (GeographicLib's LocalCartesian is affine). UTM: the exact map at
/// `centre` plus its Jacobian there (central differences of GeographicLib's UTM -> geodetic ->
/// geocentric chain), so grid convergence and the UTM scale factor are included; the error is
/// second order in the distance d from the centre (about d^2 / 2R: 1 mm at 100 m, 8 cm at 1 km).
/// Throws UsageError when the georeference is unknown.
Mat4 local_to_ecef_matrix(const Georef& g, const Vec3& centre);
/// m * (p, 1).
Vec3 transform_point(const Mat4& m, const Vec3& p);

/// One building tile.
struct TilesetBuilding {
  int id = -1;
  std::string status, reason;   ///< as in report.json
  std::string uri;              ///< content URI relative to tileset.json (e.g. ../buildings/3/model.glb)
  Box3 box;                     ///< bounds of the content in the local frame
  nlohmann::json figures = nlohmann::json::object();  ///< report.json's per-building object
};

/// The retextured patch: the full content and a coarser level above it.
struct TilesetPatch {
  std::string fine_uri, coarse_uri;  ///< relative to tileset.json
  Box3 fine_box, coarse_box;         ///< local frame
  double coarse_error = 0;           ///< metres: geometric error of the coarse level against the fine one
  std::size_t fine_faces = 0, coarse_faces = 0;
};

struct TilesetInput {
  Georef georef;
  std::vector<TilesetBuilding> buildings;
  std::optional<TilesetPatch> patch;
};

/// The tileset.json document: asset version 1.1, a metadata schema (classes `building`, `patch`),
/// a root without content (transform, box of everything, refine ADD) whose children are the
/// patch's coarse tile (refine REPLACE, child: the full patch, geometricError 0) and one leaf
/// tile per building (geometricError 0, metadata: id, status, reason, polygons, faces, volume,
/// texture coverage, distances). Bounding boxes are padded by 1 cm so float content fits.
/// Throws UsageError when the georeference is unknown or nothing has a bounding box.
nlohmann::json make_tileset(const TilesetInput& input);

/// Parameters of the coarse level of the patch.
struct CoarsePatchParams {
  double spacing = 2.0;  ///< grid spacing (m) of the height field
  double texel = 0.25;   ///< metres per texel of its top-down colour image
  int threads = 0;       ///< 0 = all cores
};

/// The coarse level: a regular XY grid over `fine` whose heights are the first hit of vertical
/// rays from above (the surface seen from the sky), textured with a top-down orthographic picture
/// of `fine` (colours from `textures`, as for sample_texture). Grid cells whose corners miss the
/// surface are left out. `error` is the largest vertical gap, over the image's texels, between
/// the fine surface's top and the grid. Throws UsageError for an empty mesh or bad parameters.
struct CoarsePatch {
  TriangleSoup soup;  ///< one material with the colour image as embedded PNG
  Image image;
  double error = 0;
};
CoarsePatch make_coarse_patch(const TriangleSoup& fine, const std::vector<Image>& textures,
                              const CoarsePatchParams& params = {});

}  // namespace owt
