#pragma once
/// Roof-driven LoD2.2 models (docs/lod.md, "Roof-driven models"): for a building whose stitched
/// model fails, its own footprint from a raster of its faces (regularised), its roof planes
/// (near-parallel ones merged), the footprint partitioned by their intersection lines, wall
/// traces and roof boundaries (CGAL arrangement), every cell labelled with a roof plane by a
/// graph cut, small parts absorbed, and the cells extruded to the floor into a closed solid.
#include <owt/lod.hpp>

#include "lod/footprint.hpp"

#include <string>
#include <vector>

namespace owt::lod_detail {

/// Top-surface raster of one building: per pixel the highest point of its faces (NaN = none)
/// and whether it owns the pixel (its surface there is at least as high as every other
/// building's).
struct BuildingRaster {
  Grid grid;
  std::vector<float> top;
  std::vector<uint8_t> own;
  double zmin = INFINITY, zmax = -INFINITY;  ///< of its faces
  double xmin = INFINITY, ymin = INFINITY, xmax = -INFINITY, ymax = -INFINITY;
};

/// Samples triangles at half a pixel spacing into the raster `top` (max z per pixel).
void rasterize_faces(const TriangleSoup& soup, const std::vector<uint32_t>& faces, const Grid& g, std::vector<float>& top);

/// The raster of building `faces`, with `others` (faces of the other buildings near it) taking
/// the pixels where their surface is higher. `cell` in metres.
BuildingRaster building_raster(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                               const std::vector<uint32_t>& others, double cell);

/// The regularised footprint of a raster; `theta` receives its dominant direction (radians).
/// `wall_angles` / `wall_weights`: horizontal directions of wall planes (extra evidence).
Ring2 building_footprint(const BuildingRaster& r, const std::vector<double>& wall_angles,
                         const std::vector<double>& wall_weights, const LodParams& p, double* theta);

/// Builds the roof-driven model of building `faces` (face segment ids `fseg` into `planes`)
/// over `footprint` at floor height `ground_z` into `m` (polygons, solid, volume). Returns an
/// empty string on success, else why it failed.
std::string roof_driven_model(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                              const std::vector<int32_t>& fseg, const std::vector<Plane>& planes,
                              const BuildingRaster& raster, const Ring2& footprint, double theta,
                              double ground_z, const LodParams& p, BuildingModel& m);

/// Fills polygons / solid / volume of `m` from corners and index polygons, flipping the model
/// when it is oriented inward (lod.cpp). Returns an error text (empty when triangulated).
std::string assemble(BuildingModel& m, const std::vector<Vec3>& corners, const std::vector<std::vector<int>>& polys,
                     const std::vector<SurfaceType>& types);

}  // namespace owt::lod_detail
