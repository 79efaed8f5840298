/// The texture of a low-poly model (issue 6): an atlas of the model's own triangles, baked from
/// the source photo texture with the texture stage's baker (rays along the model face normal,
/// nearest source hit). See docs/lod.md "Texture".
#include <owt/error.hpp>
#include <owt/lod.hpp>

namespace owt {

TexturedMesh texture_model(const BuildingModel& model, const Source& source, const TextureParams& params) {
  if (model.solid.triangles.empty()) throw UsageError("texture_model: building " + std::to_string(model.id) + " has no geometry");
  std::vector<std::array<int, 2>> page_sizes;
  TexturedMesh tm;
  tm.soup = make_atlas_uvs(model.solid, params, nullptr, &page_sizes, &tm.charts, &tm.charts_split);
  tm.pages = bake(tm.soup, page_sizes, source, params, &tm.bake);
  return tm;
}

}  // namespace owt
