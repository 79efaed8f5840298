// libFuzzer target: 3D Tiles content from memory (b3dm with glTF 1.0 or 2.0, cmpt, GLB v1/v2).
#include <owt/error.hpp>
#include <owt/tiles3d.hpp>

#include <string>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    std::vector<std::string> warnings;
    owt::TileContent c = owt::parse_tile_content(std::string_view(reinterpret_cast<const char*>(data), size),
                                                 "fuzz.b3dm", "/nonexistent-fuzz-dir", &warnings);
    for (const owt::Tri& t : c.soup.triangles)
      for (uint32_t v : t)
        if (v >= c.soup.positions.size()) __builtin_trap();
    if (c.soup.has_uvs() && c.soup.corner_uvs.size() != 3 * c.soup.triangles.size()) __builtin_trap();
    if (c.soup.has_materials() && c.soup.face_material.size() != c.soup.triangles.size()) __builtin_trap();
  } catch (const owt::InputError&) {
  }
  return 0;
}
