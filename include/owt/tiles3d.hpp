#pragma once
/// Cesium 3D Tiles content decoding from memory: `b3dm` (v1, with an embedded glTF 1.0 binary
/// (KHR_binary_glTF, CESIUM_RTC) or glTF 2.0 GLB), `cmpt` composites of those, and bare `glb` /
/// glTF 2.0 JSON content (3D Tiles 1.1). The tileset traversal is owt::read_3dtiles (io.hpp).
#include <owt/soup.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace owt {

/// One decoded tile content.
struct TileContent {
  /// Triangles in the tile's Z-up frame, relative to `rtc`: glTF node transforms applied, then
  /// glTF Y up mapped to Z up ((x, y, z)_gltf -> (x, -z, y)). Embedded textures are kept in
  /// Material::texture_data, texture_path is "<file>#image<id>".
  TriangleSoup soup;
  /// Centre the positions are relative to: b3dm feature table RTC_CENTER or glTF CESIUM_RTC
  /// (the latter wins when both are present); zero when neither is.
  Vec3 rtc{0, 0, 0};
  bool has_rtc = false;
};

/// Decodes one tile content by its magic: "b3dm", "cmpt", "glTF" (GLB v1 or v2) or a JSON glTF
/// 2.0 (`dir` resolves its external buffers/images; they must lie in `dir`). `i3dm` and `pnts`
/// contents (instances, points) are skipped with a warning. Throws InputError("<file>: ...")
/// on any malformed input: truncated data, wrong magic or version, lengths past the end, JSON
/// errors, accessors past their buffers, out-of-range indices, NaN/Inf positions.
TileContent parse_tile_content(std::string_view bytes, const std::string& file, const std::string& dir,
                               std::vector<std::string>* warnings);

/// Decodes a glTF 1.0 binary (KHR_binary_glTF: "glTF", version 1, JSON content, binary body)
/// as used inside b3dm: scene nodes (matrix or TRS), triangle primitives, POSITION,
/// TEXCOORD_0, indices (ubyte/ushort/uint), the diffuse texture of each material (technique
/// value "diffuse", KHR_materials_common, or the first value naming a texture). Output frame as
/// TileContent::soup; `rtc` receives CESIUM_RTC's centre when present.
TriangleSoup parse_gltf1_binary(std::string_view bytes, const std::string& file, std::vector<std::string>* warnings,
                                Vec3* rtc = nullptr, bool* has_rtc = nullptr);

}  // namespace owt
