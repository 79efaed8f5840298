#pragma once
// Internal pieces of the ContextCapture 3MX reader (src/io/threemx.cpp), exposed for the tests
// and the fuzzer: the .3mxb container, OpenCTM geometry buffers, and the leaf geometry of one
// node file. The public entry point is owt::read_3mx (owt/io.hpp).
#include <owt/soup.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace owt::threemx {

/// One entry of a .3mxb header's "resources" array. Buffer resources (textureBuffer,
/// geometryBuffer) own the byte range [offset, offset + size) of the file; the buffers follow
/// the header in the order of the array.
struct Resource {
  std::string id, type, format;
  std::string texture;  ///< geometry only: id of its texture resource, empty when untextured
  std::size_t offset = 0, size = 0;
  bool is_buffer() const { return type == "textureBuffer" || type == "geometryBuffer"; }
};

/// One entry of a .3mxb header's "nodes" array. A node without children is a leaf: the finest
/// level of detail of its part of the scene.
struct Node {
  std::string id;
  std::vector<std::string> children;   ///< node files (paths relative to this file's folder)
  std::vector<std::size_t> resources;  ///< indices into NodeFile::resources
};

struct NodeFile {
  std::vector<Node> nodes;
  std::vector<Resource> resources;
};

/// Parses a .3mxb container: "3MXBO", uint32 little-endian header size, the JSON header, and
/// the byte ranges of the buffers (which must lie inside `bytes`). Throws InputError(file, ...)
/// on a bad magic, a header size or buffer sizes past the end, malformed JSON, a node naming an
/// unknown resource, or duplicate resource ids.
NodeFile parse_3mxb(std::string_view bytes, const std::string& file);

/// An OpenCTM mesh as decoded: 3 floats per vertex, 3 indices per triangle, 2 floats per vertex
/// for the first UV map (empty when the buffer has none).
struct CtmMesh {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
  std::vector<float> uvs;
};

/// Decodes one OpenCTM buffer (RAW, MG1 or MG2) with libopenctm. The stream is first walked and
/// bounds-checked here (counts, block sizes, strings, a cap on the LZMA expansion), and only the
/// indices, vertices and first UV map are handed to the library, so corrupt input cannot make it
/// allocate without bound or read past the buffer. Throws InputError(file, "<what>: ...").
CtmMesh decode_ctm(std::string_view bytes, const std::string& file, const std::string& what);

/// The geometry of the leaf nodes of one parsed node file: one part per geometry buffer,
/// positions as stored (the layer's local frame), UVs per corner, embedded textures attached as
/// Material::texture_data (named "<file>#<texture id>", not decoded). `leaves` receives the
/// number of leaf nodes (empty ones included). Unsupported resource kinds are warnings.
TriangleSoup read_leaves(const NodeFile& nf, std::string_view bytes, const std::string& file,
                         std::vector<std::string>* warnings, int* leaves = nullptr);

}  // namespace owt::threemx
