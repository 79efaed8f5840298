/// glTF 2.0 reader (.glb / .gltf through tinygltf, with our own bounds checks on every accessor)
/// and GLB writer (hand-built JSON + BIN chunk, embedded PNG/JPEG textures).
/// Axis convention: the project's local frame is Z up, glTF is Y up. The writer maps local
/// (x, y, z) to glTF (x, z, -y); the reader maps glTF world (X, Y, Z) back to local (X, -Z, Y).
/// V is flipped both ways (glTF UV origin top-left, OBJ/PLY bottom-left). See docs/formats-ply-gltf.md.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include "io/gltf_common.hpp"
#include "io/draco.hpp"

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>
#include <owt/output.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <unordered_map>

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the glTF code assumes a little-endian host");

namespace fs = std::filesystem;

namespace owt {
namespace {

using namespace io_detail;

constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// ------------------------------------------------------------------------------------------------
// Reader

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& m, std::string file, std::string dir, std::vector<std::string>* warnings,
             std::size_t budget)
      : m_(m), file_(std::move(file)), dir_(std::move(dir)), warnings_(warnings), budget_(budget) {}

  TriangleSoup run() {
    for (const std::string& ext : m_.extensionsRequired)
      if (ext != "KHR_mesh_quantization" && ext != "KHR_materials_unlit" && ext != "KHR_draco_mesh_compression" &&
          ext != "CESIUM_RTC")  // CESIUM_RTC: the 3D Tiles reader applies the centre; plain files stay relative to it
        fail("requires the unsupported extension " + ext);
    std::vector<int> roots;
    if (!m_.scenes.empty()) {
      int s = m_.defaultScene;
      if (s < 0 || static_cast<std::size_t>(s) >= m_.scenes.size()) s = 0;
      roots = m_.scenes[s].nodes;
    } else {
      std::vector<char> is_child(m_.nodes.size(), 0);
      for (const auto& n : m_.nodes)
        for (int c : n.children)
          if (c >= 0 && static_cast<std::size_t>(c) < m_.nodes.size()) is_child[c] = 1;
      for (std::size_t i = 0; i < m_.nodes.size(); ++i)
        if (!is_child[i]) roots.push_back(static_cast<int>(i));
    }
    std::vector<char> visited(m_.nodes.size(), 0);
    std::vector<std::pair<int, Mat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, identity()});
    while (!stack.empty()) {
      auto [n, parent] = stack.back();
      stack.pop_back();
      if (n < 0 || static_cast<std::size_t>(n) >= m_.nodes.size()) fail("node index " + std::to_string(n) + " out of range");
      if (visited[n]) fail("node " + std::to_string(n) + " is reached twice (cycle or shared child)");
      visited[n] = 1;
      const tinygltf::Node& node = m_.nodes[n];
      Mat4 world = mul(parent, local_matrix(node, n));
      if (node.mesh >= 0) add_mesh(node.mesh, world);
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) stack.push_back({*it, world});
    }
    if (m_.scenes.empty() && m_.nodes.empty())  // bare meshes without a node graph: each once, untransformed
      for (std::size_t i = 0; i < m_.meshes.size(); ++i) add_mesh(static_cast<int>(i), identity());
    if (!any_uv_) soup_.corner_uvs.clear();
    if (soup_.materials.empty()) soup_.face_material.clear();
    return std::move(soup_);
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const { throw InputError(file_, problem); }
  void warn(const std::string& w) {
    if (warnings_) warnings_->push_back(file_ + ": " + w);
  }

  Mat4 local_matrix(const tinygltf::Node& node, int n) const {
    Mat4 m = identity();
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) fail("node " + std::to_string(n) + ": matrix must have 16 numbers");
      for (int i = 0; i < 16; ++i) m[i] = node.matrix[i];
    } else {
      Mat4 t = identity(), r = identity(), s = identity();
      if (!node.translation.empty()) {
        if (node.translation.size() != 3) fail("node " + std::to_string(n) + ": translation must have 3 numbers");
        t[12] = node.translation[0]; t[13] = node.translation[1]; t[14] = node.translation[2];
      }
      if (!node.rotation.empty()) {
        if (node.rotation.size() != 4) fail("node " + std::to_string(n) + ": rotation must have 4 numbers");
        double x = node.rotation[0], y = node.rotation[1], z = node.rotation[2], w = node.rotation[3];
        double len = std::sqrt(x * x + y * y + z * z + w * w);
        if (!(len > 0)) fail("node " + std::to_string(n) + ": zero rotation quaternion");
        x /= len; y /= len; z /= len; w /= len;
        r[0] = 1 - 2 * (y * y + z * z); r[1] = 2 * (x * y + z * w);     r[2] = 2 * (x * z - y * w);
        r[4] = 2 * (x * y - z * w);     r[5] = 1 - 2 * (x * x + z * z); r[6] = 2 * (y * z + x * w);
        r[8] = 2 * (x * z + y * w);     r[9] = 2 * (y * z - x * w);     r[10] = 1 - 2 * (x * x + y * y);
      }
      if (!node.scale.empty()) {
        if (node.scale.size() != 3) fail("node " + std::to_string(n) + ": scale must have 3 numbers");
        s[0] = node.scale[0]; s[5] = node.scale[1]; s[10] = node.scale[2];
      }
      m = mul(t, mul(r, s));
    }
    for (double v : m)
      if (!std::isfinite(v)) fail("node " + std::to_string(n) + ": non-finite transform");
    return m;
  }

  View view(int acc_index, std::initializer_list<int> types, const std::string& what) const {
    if (acc_index < 0 || static_cast<std::size_t>(acc_index) >= m_.accessors.size())
      fail(what + ": accessor " + std::to_string(acc_index) + " out of range");
    const tinygltf::Accessor& a = m_.accessors[acc_index];
    const std::string where = what + " (accessor " + std::to_string(acc_index) + ")";
    if (a.sparse.isSparse) fail(where + ": sparse accessors are not supported");
    bool type_ok = false;
    for (int t : types) type_ok = type_ok || a.type == t;
    if (!type_ok) fail(where + ": unexpected accessor type " + std::to_string(a.type));
    View v;
    v.ctype = a.componentType;
    v.ncomp = a.type == TINYGLTF_TYPE_SCALAR ? 1 : a.type == TINYGLTF_TYPE_VEC2 ? 2 : a.type == TINYGLTF_TYPE_VEC3 ? 3 : 4;
    v.normalized = a.normalized;
    v.count = a.count;
    std::size_t cs = component_size(v.ctype);
    if (cs == 0) fail(where + ": invalid componentType " + std::to_string(v.ctype));
    std::size_t elem = cs * v.ncomp;
    if (a.bufferView < 0) {
      if (v.count > budget_) fail(where + ": absurd count " + std::to_string(v.count) + " for an accessor without data");
      return v;  // all zeros
    }
    if (static_cast<std::size_t>(a.bufferView) >= m_.bufferViews.size())
      fail(where + ": bufferView " + std::to_string(a.bufferView) + " out of range");
    const tinygltf::BufferView& bv = m_.bufferViews[a.bufferView];
    if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= m_.buffers.size())
      fail(where + ": buffer " + std::to_string(bv.buffer) + " out of range");
    const auto& data = m_.buffers[bv.buffer].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset)
      fail(where + ": bufferView " + std::to_string(a.bufferView) + " exceeds its buffer (" +
           std::to_string(bv.byteOffset) + "+" + std::to_string(bv.byteLength) + " > " + std::to_string(data.size()) + ")");
    v.stride = bv.byteStride ? bv.byteStride : elem;
    if (v.stride < elem) fail(where + ": byteStride smaller than the element size");
    if (v.count > 0) {
      if (a.byteOffset > bv.byteLength || elem > bv.byteLength - a.byteOffset ||
          (v.count - 1) > (bv.byteLength - a.byteOffset - elem) / v.stride)
        fail(where + ": " + std::to_string(v.count) + " elements exceed bufferView " + std::to_string(a.bufferView) +
             " (" + std::to_string(bv.byteLength) + " bytes)");
    }
    if (v.count > 0) v.base = data.data() + bv.byteOffset + a.byteOffset;
    return v;
  }

  /// The soup material for glTF material `gm` (created on first use).
  int32_t material(int gm) {
    if (gm < 0) return -1;
    if (static_cast<std::size_t>(gm) >= m_.materials.size()) fail("material " + std::to_string(gm) + " out of range");
    auto it = material_map_.find(gm);
    if (it != material_map_.end()) return it->second;
    const tinygltf::Material& gmat = m_.materials[gm];
    Material mat;
    mat.name = gmat.name.empty() ? "material" + std::to_string(gm) : gmat.name;
    const auto& f = gmat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() >= 3)
      for (int c = 0; c < 3; ++c) mat.diffuse[c] = static_cast<float>(std::isfinite(f[c]) ? f[c] : 1.0);
    int tex = gmat.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0) {
      if (static_cast<std::size_t>(tex) >= m_.textures.size()) fail("material " + std::to_string(gm) + ": texture index out of range");
      int src = m_.textures[tex].source;
      if (src >= 0) {
        if (static_cast<std::size_t>(src) >= m_.images.size()) fail("texture " + std::to_string(tex) + ": image index out of range");
        load_image(src, mat);
      }
    }
    int32_t id = static_cast<int32_t>(soup_.materials.size());
    soup_.materials.push_back(std::move(mat));
    material_map_[gm] = id;
    return id;
  }

  void load_image(int src, Material& mat) {
    auto cached = image_cache_.find(src);
    if (cached != image_cache_.end()) {
      mat.texture_data = cached->second.first;
      mat.texture_path = cached->second.second;
      return;
    }
    const tinygltf::Image& img = m_.images[src];
    std::shared_ptr<const std::string> data;
    std::string path;
    if (img.bufferView >= 0) {
      if (static_cast<std::size_t>(img.bufferView) >= m_.bufferViews.size()) fail("image " + std::to_string(src) + ": bufferView out of range");
      const auto& bv = m_.bufferViews[img.bufferView];
      if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= m_.buffers.size()) fail("image " + std::to_string(src) + ": buffer out of range");
      const auto& b = m_.buffers[bv.buffer].data;
      if (bv.byteOffset > b.size() || bv.byteLength > b.size() - bv.byteOffset)
        fail("image " + std::to_string(src) + ": bufferView exceeds its buffer");
      data = std::make_shared<const std::string>(reinterpret_cast<const char*>(b.data()) + bv.byteOffset, bv.byteLength);
      path = file_ + "#image" + std::to_string(src);
    } else if (!img.image.empty()) {  // data: URI, bytes kept by our image callback
      data = std::make_shared<const std::string>(reinterpret_cast<const char*>(img.image.data()), img.image.size());
      path = file_ + "#image" + std::to_string(src);
    } else if (!img.uri.empty()) {
      std::string uri = percent_decode(img.uri);
      if (uri.find("://") != std::string::npos) {
        warn("image " + std::to_string(src) + " refers to a remote URI " + uri + "; material untextured");
      } else {
        fs::path root = fs::absolute(dir_).lexically_normal();
        std::string full = (root / uri).lexically_normal().string();
        if (!path_is_inside(full, root.string()))
          fail("image " + std::to_string(src) + " uri '" + img.uri + "' lies outside the file's folder (refused)");
        std::error_code ec;
        std::string problem = fs::is_regular_file(full, ec) ? probe_image(full) : std::string("not found");
        if (!problem.empty()) warn("texture " + full + ": " + problem + "; material '" + mat.name + "' untextured");
        else path = full;
      }
    } else {
      warn("image " + std::to_string(src) + " has no data; material '" + mat.name + "' untextured");
    }
    if (data && mime_of(*data).empty()) {
      warn("image " + std::to_string(src) + " is neither PNG nor JPEG; material '" + mat.name + "' untextured");
      data.reset();
      path.clear();
    }
    image_cache_[src] = {data, path};
    mat.texture_data = data;
    mat.texture_path = path;
  }

  /// Decodes a KHR_draco_mesh_compression primitive; false when the primitive has none.
  /// `ids` receives the glTF attribute name -> Draco unique id of POSITION and TEXCOORD_n.
  bool decode_draco(const tinygltf::Primitive& prim, const std::string& what, DracoPrimitive& out,
                    std::map<std::string, int>& ids) const {
    auto it = prim.extensions.find("KHR_draco_mesh_compression");
    if (it == prim.extensions.end()) return false;
    const tinygltf::Value& ext = it->second;
    const std::string where = what + " KHR_draco_mesh_compression";
    if (!ext.IsObject() || !ext.Get("bufferView").IsInt() || !ext.Get("attributes").IsObject())
      fail(where + ": needs an integer bufferView and an attributes object");
    const tinygltf::Value& attrs = ext.Get("attributes");
    std::vector<int> wanted;
    for (const std::string& key : attrs.Keys()) {
      if (!attrs.Get(key).IsInt()) fail(where + ": attribute " + key + " is not an integer id");
      if (key == "POSITION" || key.rfind("TEXCOORD_", 0) == 0) {
        ids[key] = attrs.Get(key).GetNumberAsInt();
        wanted.push_back(ids[key]);
      }
    }
    if (!ids.count("POSITION")) fail(where + ": no POSITION attribute");
    const int bvi = ext.Get("bufferView").GetNumberAsInt();
    if (bvi < 0 || static_cast<std::size_t>(bvi) >= m_.bufferViews.size()) fail(where + ": bufferView out of range");
    const tinygltf::BufferView& bv = m_.bufferViews[bvi];
    if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= m_.buffers.size()) fail(where + ": buffer out of range");
    const auto& data = m_.buffers[bv.buffer].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset) fail(where + ": bufferView exceeds its buffer");
    out = decode_draco_mesh(data.data() + bv.byteOffset, bv.byteLength, wanted, budget_, file_, where);
    return true;
  }

  /// A view of a decoded Draco attribute; the glTF accessor only contributes its type.
  View draco_view(const DracoPrimitive& d, int id, int acc_index, std::initializer_list<int> types,
                  const std::string& what) const {
    if (acc_index < 0 || static_cast<std::size_t>(acc_index) >= m_.accessors.size())
      fail(what + ": accessor " + std::to_string(acc_index) + " out of range");
    const tinygltf::Accessor& a = m_.accessors[acc_index];
    bool type_ok = false;
    for (int t : types) type_ok = type_ok || a.type == t;
    if (!type_ok) fail(what + ": unexpected accessor type " + std::to_string(a.type));
    View v;
    v.ncomp = a.type == TINYGLTF_TYPE_VEC2 ? 2 : 3;
    if (d.components.at(id) < v.ncomp) fail(what + ": Draco attribute has fewer components than the accessor");
    v.ctype = kFloat;
    v.count = d.num_points;
    v.stride = 4 * static_cast<std::size_t>(d.components.at(id));
    if (v.count > 0) v.base = reinterpret_cast<const uint8_t*>(d.values.at(id).data());
    return v;
  }

  void add_mesh(int mesh_index, const Mat4& world) {
    if (static_cast<std::size_t>(mesh_index) >= m_.meshes.size()) fail("mesh index " + std::to_string(mesh_index) + " out of range");
    const tinygltf::Mesh& mesh = m_.meshes[mesh_index];
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& prim = mesh.primitives[pi];
      const std::string what = "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(pi);
      int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode != TINYGLTF_MODE_TRIANGLES) {
        warn(what + ": mode " + std::to_string(mode) + " is not TRIANGLES; skipped");
        continue;
      }
      auto pos_it = prim.attributes.find("POSITION");
      if (pos_it == prim.attributes.end()) fail(what + ": no POSITION attribute");
      DracoPrimitive draco;  // decoded KHR_draco_mesh_compression data the views below may point into
      std::map<std::string, int> draco_ids;
      const bool is_draco = decode_draco(prim, what, draco, draco_ids);
      auto attribute = [&](const std::string& name, int acc, std::initializer_list<int> types) {
        auto d = draco_ids.find(name);
        return d != draco_ids.end() ? draco_view(draco, d->second, acc, types, what + " " + name)
                                    : view(acc, types, what + " " + name);
      };
      View pos = attribute("POSITION", pos_it->second, {TINYGLTF_TYPE_VEC3});
      int32_t mat = material(prim.material);
      int tex_coord = 0;
      if (prim.material >= 0) tex_coord = std::max(0, m_.materials[prim.material].pbrMetallicRoughness.baseColorTexture.texCoord);
      View uv;
      bool has_uv = false;
      auto uv_it = prim.attributes.find("TEXCOORD_" + std::to_string(tex_coord));
      if (uv_it == prim.attributes.end()) uv_it = prim.attributes.find("TEXCOORD_0");
      if (uv_it != prim.attributes.end()) {
        uv = attribute(uv_it->first, uv_it->second, {TINYGLTF_TYPE_VEC2});
        if (uv.count != pos.count) fail(what + ": " + uv_it->first + " count differs from POSITION count");
        has_uv = true;
        any_uv_ = true;
      }
      View idx;
      if (is_draco) {
        idx.base = reinterpret_cast<const uint8_t*>(draco.indices.data());
        idx.count = draco.indices.size();
        idx.ctype = kUInt;
        idx.stride = 4;
      } else if (prim.indices >= 0) {
        idx = view(prim.indices, {TINYGLTF_TYPE_SCALAR}, what + " indices");
        if (idx.ctype != kUByte && idx.ctype != kUShort && idx.ctype != kUInt) fail(what + ": indices must be unsigned integers");
        if (idx.base == nullptr && idx.count > 0) fail(what + ": indices accessor without bufferView");
      }
      append_primitive(soup_, budget_, world, pos, has_uv ? &uv : nullptr,
                       (prim.indices >= 0 || is_draco) ? &idx : nullptr, mat, what,
                       [this](const std::string& problem) { fail(problem); });
    }
  }

  const tinygltf::Model& m_;
  std::string file_, dir_;
  std::vector<std::string>* warnings_;
  std::size_t budget_;
  TriangleSoup soup_;
  bool any_uv_ = false;
  std::map<int, int32_t> material_map_;
  std::map<int, std::pair<std::shared_ptr<const std::string>, std::string>> image_cache_;
};

/// tinygltf image callback: keeps the encoded bytes of data: URIs; bufferView images are read
/// later with our own bounds checks, so their (unchecked) pointer is ignored here.
bool keep_image_bytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
                      int size, void*) {
  if (image->bufferView >= 0) return true;
  if (bytes && size > 0) image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

struct FsContext {
  std::string root;
};

// Anything that exists (also a device, FIFO or broken link) counts as found, so fs_read reports
// why it is refused instead of tinygltf's "File not found".
bool fs_exists(const std::string& path, void*) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(path, ec));
}
std::string fs_expand(const std::string& path, void*) { return path; }
bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto* ctx = static_cast<const FsContext*>(user);
  if (!path_is_inside(path, ctx->root)) {
    if (err) *err += "'" + path + "' lies outside the file's folder (refused)\n";
    return false;
  }
  try {
    std::string bytes = read_file_bytes(path);
    out->assign(bytes.begin(), bytes.end());
    return true;
  } catch (const InputError& e) {
    if (err) *err += std::string(e.what()) + "\n";
    return false;
  }
}
bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is disabled\n";
  return false;
}

std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ';';
  return s.size() > 400 ? s.substr(0, 400) + "..." : s;
}

uint32_t rd32(std::string_view b, std::size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

/// Checks the GLB container before tinygltf sees it (precise messages; tinygltf 2.7 trusts the
/// BIN chunk header by 8 bytes). Returns the byte length tinygltf may read.
std::size_t check_glb(std::string_view b, const std::string& file) {
  if (b.size() < 20) throw InputError(file, "truncated GLB: " + std::to_string(b.size()) + " bytes, not even a header");
  if (rd32(b, 4) != 2) throw InputError(file, "GLB version " + std::to_string(rd32(b, 4)) + " is not 2");
  uint64_t length = rd32(b, 8);
  if (length > b.size())
    throw InputError(file, "truncated GLB: header says " + std::to_string(length) + " bytes, file has " + std::to_string(b.size()));
  if (length < 20) throw InputError(file, "bad GLB: declared length " + std::to_string(length) + " is too small");
  uint64_t json_len = rd32(b, 12);
  if (rd32(b, 16) != 0x4E4F534Au) throw InputError(file, "bad GLB: first chunk is not JSON");
  if (json_len == 0 || 20 + json_len > length)
    throw InputError(file, "truncated GLB: JSON chunk of " + std::to_string(json_len) + " bytes exceeds the file");
  uint64_t at = 20 + ((json_len + 3) & ~uint64_t(3));
  if (at < length) {
    if (at + 8 > length) throw InputError(file, "truncated GLB: incomplete BIN chunk header");
    uint64_t bin_len = rd32(b, static_cast<std::size_t>(at));
    if (rd32(b, static_cast<std::size_t>(at) + 4) != 0x004E4942u) throw InputError(file, "bad GLB: second chunk is not BIN");
    if (at + 8 + bin_len > length)
      throw InputError(file, "truncated GLB: BIN chunk of " + std::to_string(bin_len) + " bytes exceeds the file");
  }
  return static_cast<std::size_t>(length);
}

/// tinygltf 2.7 refuses an indices accessor without a bufferView, which is how Draco
/// primitives are written (the indices are in the Draco data). Returns the glTF JSON with
/// "indices" removed from every KHR_draco_mesh_compression primitive (decode_draco then
/// supplies them), or an empty string when nothing changes.
std::string without_draco_indices(std::string_view text) {
  if (text.find("KHR_draco_mesh_compression") == std::string_view::npos) return {};
  nlohmann::json doc = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("meshes") || !doc["meshes"].is_array()) return {};
  bool changed = false;
  for (auto& mesh : doc["meshes"])
    if (mesh.is_object() && mesh.contains("primitives") && mesh["primitives"].is_array())
      for (auto& prim : mesh["primitives"])
        if (prim.is_object() && prim.contains("indices") && prim.contains("extensions") && prim["extensions"].is_object() &&
            prim["extensions"].contains("KHR_draco_mesh_compression")) {
          prim.erase("indices");
          changed = true;
        }
  return changed ? doc.dump() : std::string();
}

}  // namespace

TriangleSoup read_gltf(const std::string& path, std::vector<std::string>* warnings) {
  std::string dir = fs::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return parse_gltf(read_file_bytes(path), path, dir, warnings);
}

TriangleSoup parse_gltf(std::string_view bytes, const std::string& path, const std::string& dir,
                        std::vector<std::string>* warnings) {
  FsContext ctx{fs::absolute(dir).lexically_normal().string()};

  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keep_image_bytes, nullptr);
  tinygltf::FsCallbacks cb{};
  cb.FileExists = &fs_exists;
  cb.ExpandFilePath = &fs_expand;
  cb.ReadWholeFile = &fs_read;
  cb.WriteWholeFile = &fs_write;
  cb.user_data = &ctx;
  loader.SetFsCallbacks(cb);
  std::string err, warn;
  bool ok = false;
  std::string rewritten;  // the input with Draco primitives' indices removed, when it has any
  try {
    if (bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0) {
      std::size_t length = check_glb(bytes, path);
      const uint32_t json_len = rd32(bytes, 12);
      std::string js = without_draco_indices(bytes.substr(20, json_len));
      if (!js.empty()) {
        while (js.size() % 4) js.push_back(' ');
        const std::size_t rest = 20 + ((std::size_t(json_len) + 3) & ~std::size_t(3));
        const std::string_view tail = rest < length ? bytes.substr(rest, length - rest) : std::string_view();
        const uint32_t total = static_cast<uint32_t>(20 + js.size() + tail.size());
        const uint32_t header[5] = {0x46546C67u, 2, total, static_cast<uint32_t>(js.size()), 0x4E4F534Au};
        rewritten.assign(reinterpret_cast<const char*>(header), 20);
        rewritten += js;
        rewritten += tail;
        bytes = rewritten;
        length = rewritten.size();
      }
      ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                       static_cast<unsigned int>(length), ctx.root);
    } else {
      std::size_t first = bytes.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
      if (first == std::string::npos || bytes[first] != '{')
        throw InputError(path, "neither a GLB (no 'glTF' magic) nor glTF JSON");
      if (bytes.size() > std::numeric_limits<unsigned int>::max()) throw InputError(path, "glTF JSON larger than 4 GB");
      rewritten = without_draco_indices(bytes);
      if (!rewritten.empty()) bytes = rewritten;
      ok = loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), ctx.root);
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, std::string("glTF parse failed: ") + e.what());
  }
  if (!ok) throw InputError(path, "invalid glTF: " + one_line(err.empty() ? warn : err));
  if (!warn.empty() && warnings) warnings->push_back(path + ": " + one_line(warn));
  GltfReader reader(model, path, dir, warnings, instancing_budget(bytes.size()));
  return reader.run();
}

// ------------------------------------------------------------------------------------------------
// Writer

namespace {

struct CornerKey {
  uint32_t v;
  uint32_t u_bits, v_bits;
  bool operator==(const CornerKey& o) const { return v == o.v && u_bits == o.u_bits && v_bits == o.v_bits; }
};
struct CornerHash {
  std::size_t operator()(const CornerKey& k) const {
    uint64_t h = k.v * 0x9E3779B97F4A7C15ull;
    h ^= (uint64_t(k.u_bits) << 32 | k.v_bits) + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

class BinBuilder {
 public:
  /// Appends `n` bytes as a new bufferView (4-byte aligned); returns its index.
  int add_view(const void* data, std::size_t n, int target, nlohmann::json& views) {
    while (bin_.size() % 4) bin_.push_back('\0');
    nlohmann::json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", n}};
    if (target) v["target"] = target;
    bin_.append(static_cast<const char*>(data), n);
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
  std::string& bytes() { return bin_; }

 private:
  std::string bin_;
};

void png_sink(void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size); }

/// Encoded PNG/JPEG bytes of a material texture: embedded data or the file as it is; other
/// formats are decoded and re-encoded as PNG.
std::string texture_bytes(const Material& m, std::string& mime) {
  std::string bytes = m.texture_data ? *m.texture_data : read_file_bytes(m.texture_path);
  mime = mime_of(bytes);
  if (!mime.empty()) return bytes;
  Image img = m.texture_data ? read_image_from_memory(bytes, m.texture_path) : read_image(m.texture_path);
  std::string png;
  if (img.empty() || !stbi_write_png_to_func(&png_sink, &png, img.width, img.height, img.channels, img.pixels.data(),
                                             img.width * img.channels))
    throw InputError(m.texture_path, "cannot re-encode texture as PNG");
  mime = "image/png";
  return png;
}

/// The JSON arrays and the binary chunk a GLB is built from.
struct GlbParts {
  nlohmann::json accessors = nlohmann::json::array(), views = nlohmann::json::array(),
                 primitives = nlohmann::json::array(), materials = nlohmann::json::array(),
                 textures = nlohmann::json::array(), images = nlohmann::json::array();
  BinBuilder bin;
};

/// Checks the soup's per-corner and per-face arrays and vertex indices (std::invalid_argument)
/// and parses `extras_json` (null when empty; must be a JSON object).
nlohmann::json checked_extras(const TriangleSoup& soup, const std::string& extras_json) {
  using nlohmann::json;
  const std::size_t nf = soup.num_faces();
  if (soup.has_uvs() && soup.corner_uvs.size() != 3 * nf) throw std::invalid_argument("write_glb: corner_uvs size mismatch");
  if (soup.has_materials() && soup.face_material.size() != nf) throw std::invalid_argument("write_glb: face_material size mismatch");
  for (const Tri& t : soup.triangles)
    for (uint32_t v : t)
      if (v >= soup.num_vertices()) throw std::invalid_argument("write_glb: vertex index out of range");
  json extras;
  if (!extras_json.empty()) {
    extras = json::parse(extras_json, nullptr, false);
    if (extras.is_discarded() || !extras.is_object()) throw std::invalid_argument("write_glb: extras is not a JSON object");
  }
  return extras;
}

/// Faces grouped by material; -1 (and out-of-range ids) form the last group.
std::vector<std::vector<uint32_t>> material_groups(const TriangleSoup& soup) {
  const int nm = static_cast<int>(soup.materials.size());
  std::vector<std::vector<uint32_t>> groups(nm + 1);
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    int m = soup.material_of(f);
    groups[(m >= 0 && m < nm) ? m : nm].push_back(static_cast<uint32_t>(f));
  }
  return groups;
}

/// The vertices of a face group, one per distinct (vertex, UV) corner: positions minus `offset`
/// in glTF axes (Y up), UVs with the top-left origin, and the corner indices.
void weld_corners(const TriangleSoup& soup, const std::vector<uint32_t>& faces, const Vec3& offset,
                  std::vector<float>& pos, std::vector<float>& uv, std::vector<uint32_t>& idx) {
  std::unordered_map<CornerKey, uint32_t, CornerHash> map;
  map.reserve(faces.size() * 2);
  idx.reserve(faces.size() * 3);
  for (uint32_t f : faces)
    for (int k = 0; k < 3; ++k) {
      uint32_t v = soup.triangles[f][k];
      CornerKey key{v, 0, 0};
      Vec2f t;
      if (soup.has_uvs()) {
        t = soup.corner_uvs[3 * f + k];
        t.v = 1.0f - t.v;  // glTF UV origin is top-left
        std::memcpy(&key.u_bits, &t.u, 4);
        std::memcpy(&key.v_bits, &t.v, 4);
      }
      auto [it, inserted] = map.emplace(key, static_cast<uint32_t>(pos.size() / 3));
      if (inserted) {
        const Vec3 p = soup.positions[v] - offset;
        pos.push_back(static_cast<float>(p.x));
        pos.push_back(static_cast<float>(p.z));   // local Z up -> glTF Y up
        pos.push_back(static_cast<float>(-p.y));
        if (soup.has_uvs()) { uv.push_back(t.u); uv.push_back(t.v); }
      }
      idx.push_back(it->second);
    }
}

/// The glTF material of soup material g (its texture embedded when textured and the soup has
/// UVs, else its diffuse colour); returns its index in parts.materials.
std::size_t add_material(const TriangleSoup& soup, int g, GlbParts& parts) {
  using nlohmann::json;
  const Material& m = soup.materials[g];
  json gm;
  gm["name"] = m.name.empty() ? "material" + std::to_string(g) : m.name;
  json pbr = {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}};
  if (m.textured() && soup.has_uvs()) {
    std::string mime;
    std::string bytes = texture_bytes(m, mime);
    int bv = parts.bin.add_view(bytes.data(), bytes.size(), 0, parts.views);
    parts.images.push_back({{"bufferView", bv}, {"mimeType", mime}});
    parts.textures.push_back({{"sampler", 0}, {"source", parts.images.size() - 1}});
    pbr["baseColorTexture"] = {{"index", parts.textures.size() - 1}};
  } else {
    pbr["baseColorFactor"] = json::array({m.diffuse[0], m.diffuse[1], m.diffuse[2], 1.0f});
  }
  gm["pbrMetallicRoughness"] = pbr;
  parts.materials.push_back(gm);
  return parts.materials.size() - 1;
}

/// One triangle primitive for the faces of material group g (g == number of materials: no
/// material): position (with bounds), UV and index accessors, and its material.
void add_primitive(const TriangleSoup& soup, int g, const std::vector<uint32_t>& faces, const Vec3& offset,
                   GlbParts& parts) {
  using nlohmann::json;
  std::vector<float> pos, uv;
  std::vector<uint32_t> idx;
  weld_corners(soup, faces, offset, pos, uv, idx);
  const std::size_t nv = pos.size() / 3;
  std::array<float, 3> mn{INFINITY, INFINITY, INFINITY}, mx{-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < nv; ++i)
    for (int c = 0; c < 3; ++c) {
      mn[c] = std::min(mn[c], pos[3 * i + c]);
      mx[c] = std::max(mx[c], pos[3 * i + c]);
    }
  for (int c = 0; c < 3; ++c)
    if (!std::isfinite(mn[c]) || !std::isfinite(mx[c])) throw std::invalid_argument("write_glb: non-finite position");
  auto& accessors = parts.accessors;
  json prim;
  int pv = parts.bin.add_view(pos.data(), pos.size() * 4, kArrayBuffer, parts.views);
  accessors.push_back({{"bufferView", pv}, {"componentType", kFloat}, {"count", nv}, {"type", "VEC3"},
                       {"min", json::array({mn[0], mn[1], mn[2]})}, {"max", json::array({mx[0], mx[1], mx[2]})}});
  prim["attributes"]["POSITION"] = accessors.size() - 1;
  if (soup.has_uvs()) {
    int tv = parts.bin.add_view(uv.data(), uv.size() * 4, kArrayBuffer, parts.views);
    accessors.push_back({{"bufferView", tv}, {"componentType", kFloat}, {"count", nv}, {"type", "VEC2"}});
    prim["attributes"]["TEXCOORD_0"] = accessors.size() - 1;
  }
  int iv;
  int ictype;
  if (nv < 65535) {
    std::vector<uint16_t> i16(idx.begin(), idx.end());
    iv = parts.bin.add_view(i16.data(), i16.size() * 2, kElementArrayBuffer, parts.views);
    ictype = kUShort;
  } else {
    iv = parts.bin.add_view(idx.data(), idx.size() * 4, kElementArrayBuffer, parts.views);
    ictype = kUInt;
  }
  accessors.push_back({{"bufferView", iv}, {"componentType", ictype}, {"count", idx.size()}, {"type", "SCALAR"}});
  prim["indices"] = accessors.size() - 1;
  prim["mode"] = 4;
  if (g < static_cast<int>(soup.materials.size())) prim["material"] = add_material(soup, g, parts);
  parts.primitives.push_back(prim);
}

/// The glTF document: asset (with extras), one node (translated by `offset`, with the mesh when
/// there are primitives), one scene, materials, textures with one sampler, accessors, views and
/// the buffer. Pads the binary chunk to 4 bytes.
nlohmann::json glb_document(const nlohmann::json& extras, const Vec3& offset, GlbParts& parts) {
  using nlohmann::json;
  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", "owtbuild"}};
  if (!extras.is_null()) doc["asset"]["extras"] = extras;
  json node = {{"name", "owt"}};
  if (offset.x != 0 || offset.y != 0 || offset.z != 0) node["translation"] = json::array({offset.x, offset.z, -offset.y});
  if (!parts.primitives.empty()) {
    json mesh = json::object();
    mesh["primitives"] = parts.primitives;
    doc["meshes"] = json::array();
    doc["meshes"].push_back(mesh);
    node["mesh"] = 0;
  }
  doc["nodes"] = json::array();
  doc["nodes"].push_back(node);
  json scene = json::object();
  scene["nodes"] = json::array({0});
  if (!extras.is_null()) scene["extras"] = extras;
  doc["scenes"] = json::array();
  doc["scenes"].push_back(scene);
  doc["scene"] = 0;
  if (!parts.materials.empty()) doc["materials"] = parts.materials;
  if (!parts.textures.empty()) {
    doc["textures"] = parts.textures;
    doc["images"] = parts.images;
    json sampler = {{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 33071}, {"wrapT", 33071}};
    doc["samplers"] = json::array();
    doc["samplers"].push_back(sampler);
  }
  std::string& b = parts.bin.bytes();
  while (b.size() % 4) b.push_back('\0');
  if (!b.empty()) {
    doc["accessors"] = parts.accessors;
    doc["bufferViews"] = parts.views;
    json buffer = json::object();
    buffer["byteLength"] = b.size();
    doc["buffers"] = json::array();
    doc["buffers"].push_back(buffer);
  }
  return doc;
}

/// Writes the GLB container (header, JSON chunk padded with spaces, BIN chunk when not empty)
/// atomically to `path`; throws std::invalid_argument beyond the 4 GB GLB limit.
void write_glb_container(const std::string& path, std::string js, const std::string& b) {
  while (js.size() % 4) js.push_back(' ');
  const uint64_t total = 12 + 8 + js.size() + (b.empty() ? 0 : 8 + b.size());
  if (total > std::numeric_limits<uint32_t>::max()) throw std::invalid_argument("write_glb: output exceeds 4 GB (GLB limit)");

  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) throw std::runtime_error("cannot open " + tmp + " for writing");
    auto u32 = [&](uint32_t v) { os.write(reinterpret_cast<const char*>(&v), 4); };
    u32(0x46546C67u);  // "glTF"
    u32(2);
    u32(static_cast<uint32_t>(total));
    u32(static_cast<uint32_t>(js.size()));
    u32(0x4E4F534Au);  // JSON
    os.write(js.data(), static_cast<std::streamsize>(js.size()));
    if (!b.empty()) {
      u32(static_cast<uint32_t>(b.size()));
      u32(0x004E4942u);  // BIN
      os.write(b.data(), static_cast<std::streamsize>(b.size()));
    }
    os.close();
    if (!os) throw std::runtime_error("write failed: " + tmp);
  });
}

}  // namespace

void write_glb(const std::string& path, const TriangleSoup& soup, const std::string& extras_json, const Vec3& offset) {
  const nlohmann::json extras = checked_extras(soup, extras_json);
  const auto groups = material_groups(soup);
  GlbParts parts;
  for (int g = 0; g < static_cast<int>(groups.size()); ++g)
    if (!groups[g].empty()) add_primitive(soup, g, groups[g], offset, parts);
  const nlohmann::json doc = glb_document(extras, offset, parts);
  write_glb_container(path, doc.dump(), parts.bin.bytes());
}

}  // namespace owt
