#pragma once
/// Readers and writers for the formats of docs/formats.md. Every reader throws owt::InputError
/// ("<file>: <problem>") on malformed input: truncated files, garbage, out-of-range indices,
/// NaN/Inf coordinates, paths that escape the production folder. Missing or unreadable textures
/// are not errors: the reader appends a warning and leaves the material untextured.
#include <owt/georef.hpp>
#include <owt/soup.hpp>

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace owt {

/// Parameters of the ingest stage.
struct IngestParams {
  /// Crop rectangle xmin,ymin,xmax,ymax in the local frame (faces kept by centroid).
  std::optional<std::array<double, 4>> aoi;
  /// Worker threads for parsing tiles (0 = all cores).
  int threads = 0;
  /// Open each texture's header to check it is a readable image (decoding stays lazy).
  bool check_textures = true;
};

/// What ingest produced.
struct Ingested {
  TriangleSoup soup;
  Georef georef;                      ///< from metadata.xml; unknown for a plain mesh file
  std::string kind;                   ///< "production", "3mx", "3dtiles", "obj", "ply", "gltf"
  int tiles = 0;                      ///< tiles read (production: tile folders; 3mx: leaf nodes; 3dtiles: leaf contents)
  std::size_t faces_cropped = 0;      ///< faces removed by the AOI
  std::vector<std::string> warnings;  ///< one line each, naming the file
};

/// Reads any supported input: a production folder, its metadata.xml, a 3MX export (.3mx or its
/// folder), or one .obj/.ply/.glb/.gltf.
/// Throws InputError on bad input, UsageError for an AOI that leaves no face.
Ingested read_input(const std::string& path, const IngestParams& params = {});

/// Reads an OBJ production (folder or metadata.xml path): discovers all tiles (finest LOD per
/// tile folder) and parses them in parallel.
Ingested read_production(const std::string& path, const IngestParams& params = {});

/// Reads a ContextCapture 3MX export (the .3mx layer file, or a folder holding one directly or in
/// Scene/): SRS and SRSOrigin from the layer, the leaf nodes of the .3mxb tree (the finest level
/// of detail; node files parsed in parallel), OpenCTM geometry in the layer's local frame,
/// embedded textures kept encoded in Material::texture_data. Node files that are referenced but
/// absent are skipped with one warning each; a corrupt node file is an InputError naming it.
Ingested read_3mx(const std::string& path, const IngestParams& params = {});

/// Parses metadata.xml text. `file` names the source in errors.
Georef parse_metadata_xml(std::string_view xml, const std::string& file);

/// Options of the OBJ parser.
struct ObjParseOptions {
  /// Directory that every referenced file (mtllib, map_Kd) must lie in (after resolving "..").
  /// Empty: the OBJ's own directory.
  std::string root_dir;
  bool check_textures = true;
};

/// Reads one OBJ file with its MTL libraries. Polygons are triangulated by ear clipping in
/// their plane (non-convex faces stay exact).
TriangleSoup read_obj(const std::string& path, std::vector<std::string>* warnings,
                      const ObjParseOptions& options = {});
/// Parses OBJ text; `file` names it in errors and `dir` resolves relative mtllib paths.
TriangleSoup parse_obj(std::string_view text, const std::string& file, const std::string& dir,
                       std::vector<std::string>* warnings, const ObjParseOptions& options = {});
/// Parses MTL text into materials; texture paths are resolved against `dir` and must stay in
/// `root_dir`.
std::vector<Material> parse_mtl(std::string_view text, const std::string& file, const std::string& dir,
                                const std::string& root_dir, std::vector<std::string>* warnings,
                                bool check_textures);

/// A named per-face integer property (PLY `property int <name>` on the face element).
using FaceIntProperty = std::pair<std::string, std::vector<int32_t>>;

struct PlyMesh {
  TriangleSoup soup;
  std::vector<FaceIntProperty> face_int_properties;  ///< every scalar int-like face property
};

/// Reads ascii or binary (little/big endian) PLY: vertex x,y,z (float/double), face
/// vertex_indices (or vertex_index) lists (polygons fan-triangulated), per-face `texcoord`
/// lists (6 floats per triangle) or per-vertex u,v / s,t / texture_u,texture_v, and a
/// `comment TextureFile <name>` (CGAL/MeshLab) which becomes material 0.
PlyMesh read_ply(const std::string& path, std::vector<std::string>* warnings);
PlyMesh parse_ply(std::string_view bytes, const std::string& file, const std::string& dir,
                  std::vector<std::string>* warnings, bool check_textures = true);

/// Reads .glb / .gltf (tinygltf): all triangle primitives of all nodes with their world
/// transforms, TEXCOORD_0, baseColorTexture as material texture (embedded images stay in memory
/// in Material::texture_data; texture_path is then "<file>#image<i>" for messages).
TriangleSoup read_gltf(const std::string& path, std::vector<std::string>* warnings);
/// read_gltf on bytes in memory: `path` names them in messages, external buffers and images are
/// resolved in (and must lie inside) `dir`. Also decodes KHR_draco_mesh_compression.
TriangleSoup parse_gltf(std::string_view bytes, const std::string& path, const std::string& dir,
                        std::vector<std::string>* warnings);

/// Reads a Cesium 3D Tiles export (a tileset JSON, or a folder whose root holds one; see
/// find_tileset_json): follows external tilesets, reads the finest level (REPLACE: tiles without
/// present children; ADD: every content), maps ECEF to a local ENU frame at the centre of the
/// root bounding volume (Georef "ENU:lat,lon", origin (0, 0, height)). Contents are parsed in
/// parallel; absent or escaping content paths are skipped with one warning each. See
/// docs/formats.md.
Ingested read_3dtiles(const std::string& path, const IngestParams& params = {});
/// The root tileset of folder `dir`: tileset.json, or else the first (by name) top-level .json
/// file that is a tileset (a JSON object with "asset" and "root"); empty when there is none.
std::string find_tileset_json(const std::string& dir);

/// Writes binary little-endian PLY: double x,y,z; `list uchar int vertex_indices`; then one
/// `property int <name>` per face property (each vector must have num_faces entries);
/// per-face `texcoord` lists when the soup has UVs. Written to a temporary name, then renamed.
void write_ply(const std::string& path, const TriangleSoup& soup,
               const std::vector<FaceIntProperty>& face_properties = {});

/// Writes <path> (.obj), <stem>.mtl beside it, and copies each material's texture beside it
/// (PNG/JPEG as it is). Atomic per file.
void write_obj(const std::string& path, const TriangleSoup& soup);

/// Writes a GLB (glTF Y-up: local (x, y, z) is stored as (x, z, -y)) with one primitive per
/// material, embedded textures, and `extras` (a JSON object
/// text, may be empty) on the asset/scene. Positions are written as float relative to
/// `offset` (the node carries the translation), so large coordinates keep precision.
void write_glb(const std::string& path, const TriangleSoup& soup, const std::string& extras_json = "",
               const Vec3& offset = {0, 0, 0});

/// True when `path` (after lexical normalisation and symlink resolution where it exists) lies
/// inside `root`.
bool path_is_inside(const std::string& path, const std::string& root);

/// Reads a whole file into memory; throws InputError when it cannot be read, when it is not a
/// regular file (a device such as /dev/zero, a FIFO; symlinks are followed), or when it is larger
/// than half the memory budget (owt::memory_budget_bytes, `--max-memory`).
std::string read_file_bytes(const std::string& path);

/// Checks that `path` names an existing regular file that read_file_bytes would accept (same
/// reasons, same InputError), without reading it; `what` names the role in the message
/// ("--bare-earth"), e.g. "--bare-earth x.obj: no such file".
void check_input_file(const std::string& path, const std::string& what = "");

}  // namespace owt
