/// The texture of a low-poly model (issue 6): an atlas of the model's own triangles, baked from
/// the source photo texture with the texture stage's baker (rays along the model face normal,
/// nearest source hit). Triangles too long for one atlas page at the texel size (the fan of a large
/// tank roof) are bisected first, so every model can be textured at the run's texel size. See
/// docs/lod.md "Texture".
#include <owt/error.hpp>
#include <owt/lod.hpp>
#include <owt/soup.hpp>

namespace owt {

TexturedMesh texture_model(const BuildingModel& model, const Source& source, const TextureParams& params) {
  if (model.solid.triangles.empty()) throw UsageError("texture_model: building " + std::to_string(model.id) + " has no geometry");
  std::vector<std::array<int, 2>> page_sizes;
  TexturedMesh tm;
  // A triangle's chart spans at most its longest edge; keep that inside a page with its gutters
  // (10 % margin for the rounding of the chart rectangle).
  const double max_edge = 0.9 * double(params.page_size - 2 * params.gutter - 2) * params.texel_size;
  TriangleSoup solid = model.solid;
  if (max_edge > 0) bisect_long_edges(solid, max_edge);
  tm.soup = make_atlas_uvs(solid, params, nullptr, &page_sizes, &tm.charts, &tm.charts_split);
  tm.pages = bake(tm.soup, page_sizes, source, params, &tm.bake);
  return tm;
}

}  // namespace owt
