// Cesium 3D Tiles contents from memory: b3dm v1 (feature table RTC_CENTER, embedded glTF 1.0
// binary or glTF 2.0 GLB), cmpt composites, bare GLB / glTF 2.0 JSON; and our own glTF 1.0
// decoder (tinygltf reads glTF 2.0 only): ids are object keys, KHR_binary_glTF carries the
// binary body, CESIUM_RTC the centre. Every length, offset and index is checked against the
// bytes it points into before it is used.
#include "io/gltf_common.hpp"
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/tiles3d.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the b3dm code assumes a little-endian host");

namespace owt {
namespace {

using namespace io_detail;

using nlohmann::json;

uint32_t rd32(std::string_view b, std::size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

/// Parses JSON text; InputError naming `file` and `what` when it is not a JSON object.
json parse_json_object(std::string_view text, const std::string& file, const std::string& what) {
  while (!text.empty() && (text.back() == '\0' || text.back() == ' ')) text.remove_suffix(1);  // padding
  json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) throw InputError(file, what + " is not valid JSON");
  if (!j.is_object()) throw InputError(file, what + " is not a JSON object");
  return j;
}

/// glTF 1.0 (binary, KHR_binary_glTF) to a TriangleSoup.
class Gltf1Reader {
 public:
  Gltf1Reader(const json& doc, std::string_view body, std::string file, std::vector<std::string>* warnings, std::size_t budget)
      : doc_(doc), body_(body), file_(std::move(file)), warnings_(warnings), budget_(budget) {}

  TriangleSoup run() {
    std::vector<std::string> roots;
    const json* scenes = table("scenes", false);
    if (scenes && !scenes->empty()) {
      const json* scene = nullptr;
      auto s = doc_.find("scene");
      if (s != doc_.end()) scene = &entry("scenes", *s, "scene");
      else scene = &scenes->begin().value();
      if (!scene->is_object()) fail("scene is not an object");
      auto nodes = scene->find("nodes");
      if (nodes != scene->end()) roots = id_list(*nodes, "scene nodes");
    } else if (const json* nodes = table("nodes", false)) {
      std::map<std::string, char> is_child;
      for (auto it = nodes->begin(); it != nodes->end(); ++it)
        if (it->is_object() && it->contains("children"))
          for (const std::string& c : id_list((*it)["children"], "node '" + it.key() + "' children")) is_child[c] = 1;
      for (auto it = nodes->begin(); it != nodes->end(); ++it)
        if (!is_child.count(it.key())) roots.push_back(it.key());
    }
    std::map<std::string, char> visited;
    std::vector<std::pair<std::string, Mat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, identity()});
    while (!stack.empty()) {
      auto [id, parent] = stack.back();
      stack.pop_back();
      const json& node = entry("nodes", json(id), "scene graph");
      if (!visited.emplace(id, 1).second) fail("node '" + id + "' is reached twice (cycle or shared child)");
      const Mat4 world = mul(parent, local_matrix(node, id));
      if (node.contains("meshes"))
        for (const std::string& m : id_list(node["meshes"], "node '" + id + "' meshes")) add_mesh(m, world);
      if (node.contains("mesh") && node["mesh"].is_string()) add_mesh(node["mesh"].get<std::string>(), world);
      if (node.contains("children")) {
        std::vector<std::string> ch = id_list(node["children"], "node '" + id + "' children");
        for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back({*it, world});
      }
    }
    if (!any_uv_) soup_.corner_uvs.clear();
    if (soup_.materials.empty()) soup_.face_material.clear();
    return std::move(soup_);
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const { throw InputError(file_, "glTF 1.0: " + problem); }
  void warn(const std::string& w) {
    if (warnings_) warnings_->push_back(file_ + ": " + w);
  }

  const json* table(const char* name, bool required) const {
    auto t = doc_.find(name);
    if (t == doc_.end()) {
      if (required) fail(std::string("no '") + name + "' object");
      return nullptr;
    }
    if (!t->is_object()) fail(std::string("'") + name + "' is not an object (glTF 1.0 keys entries by id)");
    return &*t;
  }

  const json& entry(const char* table_name, const json& id, const std::string& what) const {
    if (!id.is_string()) fail(what + ": " + table_name + " reference is not a string id");
    const json* t = table(table_name, true);
    auto e = t->find(id.get<std::string>());
    if (e == t->end()) fail(what + ": " + table_name + " '" + id.get<std::string>() + "' not found");
    if (!e->is_object()) fail(what + ": " + table_name + " '" + id.get<std::string>() + "' is not an object");
    return *e;
  }

  std::vector<std::string> id_list(const json& v, const std::string& what) const {
    if (!v.is_array()) fail(what + " is not an array");
    std::vector<std::string> out;
    for (const json& e : v) {
      if (!e.is_string()) fail(what + ": entry is not a string id");
      out.push_back(e.get<std::string>());
    }
    return out;
  }

  /// A non-negative integer member (default when absent).
  uint64_t uint_member(const json& o, const char* key, uint64_t def, const std::string& what) const {
    auto it = o.find(key);
    if (it == o.end()) return def;
    if (it->is_number_unsigned()) return it->get<uint64_t>();
    if (it->is_number_integer() && it->get<int64_t>() >= 0) return static_cast<uint64_t>(it->get<int64_t>());
    if (it->is_number_float()) {
      const double d = it->get<double>();
      if (d >= 0 && d < 9007199254740992.0 && d == std::floor(d)) return static_cast<uint64_t>(d);
    }
    fail(what + ": '" + key + "' is not a non-negative integer");
  }

  std::vector<double> numbers(const json& v, std::size_t n, const std::string& what) const {
    if (!v.is_array() || v.size() != n) fail(what + " must be an array of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (const json& e : v) {
      if (!e.is_number() || !std::isfinite(e.get<double>())) fail(what + " must hold finite numbers");
      out.push_back(e.get<double>());
    }
    return out;
  }

  Mat4 local_matrix(const json& node, const std::string& id) const {
    const std::string what = "node '" + id + "'";
    Mat4 m = identity();
    if (node.contains("matrix")) {
      std::vector<double> v = numbers(node["matrix"], 16, what + " matrix");
      std::copy(v.begin(), v.end(), m.begin());
      return m;
    }
    Mat4 t = identity(), r = identity(), s = identity();
    if (node.contains("translation")) {
      std::vector<double> v = numbers(node["translation"], 3, what + " translation");
      t[12] = v[0]; t[13] = v[1]; t[14] = v[2];
    }
    if (node.contains("rotation")) {
      std::vector<double> q = numbers(node["rotation"], 4, what + " rotation");
      double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(len > 0)) fail(what + ": zero rotation quaternion");
      const double x = q[0] / len, y = q[1] / len, z = q[2] / len, w = q[3] / len;
      r[0] = 1 - 2 * (y * y + z * z); r[1] = 2 * (x * y + z * w);     r[2] = 2 * (x * z - y * w);
      r[4] = 2 * (x * y - z * w);     r[5] = 1 - 2 * (x * x + z * z); r[6] = 2 * (y * z + x * w);
      r[8] = 2 * (x * z + y * w);     r[9] = 2 * (y * z - x * w);     r[10] = 1 - 2 * (x * x + y * y);
    }
    if (node.contains("scale")) {
      std::vector<double> v = numbers(node["scale"], 3, what + " scale");
      s[0] = v[0]; s[5] = v[1]; s[10] = v[2];
    }
    return mul(t, mul(r, s));
  }

  /// The bytes of a bufferView (inside the binary body).
  std::string_view buffer_view(const json& id, const std::string& what) const {
    const json& bv = entry("bufferViews", id, what);
    const std::string where = what + " (bufferView '" + id.get<std::string>() + "')";
    auto buf = bv.find("buffer");
    if (buf == bv.end() || !buf->is_string()) fail(where + ": no buffer id");
    if (buf->get<std::string>() != "binary_glTF") {
      entry("buffers", *buf, where);
      fail(where + ": buffer '" + buf->get<std::string>() + "' is not the binary body (only KHR_binary_glTF is read)");
    }
    const uint64_t off = uint_member(bv, "byteOffset", 0, where);
    const uint64_t len = uint_member(bv, "byteLength", 0, where);
    if (off > body_.size() || len > body_.size() - off)
      fail(where + ": " + std::to_string(off) + "+" + std::to_string(len) + " exceeds the binary body (" +
           std::to_string(body_.size()) + " bytes)");
    return body_.substr(off, len);
  }

  View accessor(const json& id, std::initializer_list<const char*> types, const std::string& what) const {
    const json& a = entry("accessors", id, what);
    const std::string where = what + " (accessor '" + id.get<std::string>() + "')";
    View v;
    auto type = a.find("type");
    if (type == a.end() || !type->is_string()) fail(where + ": no type");
    bool type_ok = false;
    for (const char* t : types) type_ok = type_ok || *type == t;
    if (!type_ok) fail(where + ": unexpected type " + type->get<std::string>());
    const std::string ts = type->get<std::string>();
    v.ncomp = ts == "SCALAR" ? 1 : ts == "VEC2" ? 2 : ts == "VEC3" ? 3 : 4;
    v.ctype = static_cast<int>(uint_member(a, "componentType", 0, where));
    const std::size_t cs = component_size(v.ctype);
    if (cs == 0) fail(where + ": invalid componentType " + std::to_string(v.ctype));
    v.count = uint_member(a, "count", 0, where);
    if (!a.contains("bufferView")) fail(where + ": no bufferView");
    std::string_view data = buffer_view(a["bufferView"], where);
    const std::size_t elem = cs * std::size_t(v.ncomp);
    const uint64_t stride = uint_member(a, "byteStride", 0, where);
    v.stride = stride ? stride : elem;
    if (v.stride < elem || v.stride > 255 + elem) fail(where + ": byteStride " + std::to_string(stride) + " is invalid");
    const uint64_t off = uint_member(a, "byteOffset", 0, where);
    if (v.count > 0 && (off > data.size() || elem > data.size() - off || (v.count - 1) > (data.size() - off - elem) / v.stride))
      fail(where + ": " + std::to_string(v.count) + " elements exceed their bufferView (" + std::to_string(data.size()) + " bytes)");
    if (v.count > 0) v.base = reinterpret_cast<const uint8_t*>(data.data()) + off;
    return v;
  }

  /// The texture id a material's diffuse colour comes from, or empty; sets `colour` when the
  /// diffuse is a constant.
  std::string diffuse_texture(const json& mat, std::array<float, 3>& colour) const {
    auto from_values = [&](const json& values) -> std::string {
      if (!values.is_object()) return {};
      auto d = values.find("diffuse");
      if (d == values.end()) return {};
      if (d->is_string()) return d->get<std::string>();
      if (d->is_array() && d->size() >= 3)
        for (int c = 0; c < 3; ++c)
          if ((*d)[c].is_number() && std::isfinite((*d)[c].get<double>())) colour[c] = static_cast<float>((*d)[c].get<double>());
      return {};
    };
    if (mat.contains("values")) {
      std::string t = from_values(mat["values"]);
      if (!t.empty()) return t;
    }
    if (mat.contains("extensions") && mat["extensions"].is_object() && mat["extensions"].contains("KHR_materials_common")) {
      const json& common = mat["extensions"]["KHR_materials_common"];
      if (common.is_object() && common.contains("values")) {
        std::string t = from_values(common["values"]);
        if (!t.empty()) return t;
      }
    }
    // Exporters with their own techniques (ContextCapture: "tex") name the texture in any value.
    const json* textures = table("textures", false);
    if (textures && mat.contains("values") && mat["values"].is_object())
      for (const json& v : mat["values"])
        if (v.is_string() && textures->contains(v.get<std::string>())) return v.get<std::string>();
    return {};
  }

  int32_t material(const json& id) {
    if (!id.is_string()) fail("primitive material is not a string id");
    const std::string key = id.get<std::string>();
    auto it = material_map_.find(key);
    if (it != material_map_.end()) return it->second;
    const json& gm = entry("materials", id, "primitive");
    Material mat;
    mat.name = gm.contains("name") && gm["name"].is_string() ? gm["name"].get<std::string>() : key;
    const std::string tex = diffuse_texture(gm, mat.diffuse);
    if (!tex.empty()) {
      const json& t = entry("textures", json(tex), "material '" + key + "'");
      if (t.contains("source")) load_image(t["source"], mat);
    }
    const int32_t index = static_cast<int32_t>(soup_.materials.size());
    soup_.materials.push_back(std::move(mat));
    material_map_[key] = index;
    return index;
  }

  void load_image(const json& id, Material& mat) {
    const json& img = entry("images", id, "texture of material '" + mat.name + "'");
    const std::string key = id.get<std::string>();
    auto cached = image_cache_.find(key);
    if (cached != image_cache_.end()) {
      mat.texture_data = cached->second;
      if (cached->second) mat.texture_path = file_ + "#image " + key;
      return;
    }
    std::shared_ptr<const std::string> data;
    const json* ext = nullptr;
    if (img.contains("extensions") && img["extensions"].is_object() && img["extensions"].contains("KHR_binary_glTF"))
      ext = &img["extensions"]["KHR_binary_glTF"];
    if (ext && ext->is_object() && ext->contains("bufferView")) {
      std::string_view bytes = buffer_view((*ext)["bufferView"], "image '" + key + "'");
      if (mime_of(bytes).empty())
        warn("image '" + key + "' is neither PNG nor JPEG; material '" + mat.name + "' untextured");
      else
        data = std::make_shared<const std::string>(bytes);
    } else {
      warn("image '" + key + "' is not in the binary body (external or data: URIs are not read); material '" +
           mat.name + "' untextured");
    }
    image_cache_[key] = data;
    mat.texture_data = data;
    if (data) mat.texture_path = file_ + "#image " + key;
  }

  void add_mesh(const std::string& mesh_id, const Mat4& world) {
    const json& mesh = entry("meshes", json(mesh_id), "node");
    auto prims = mesh.find("primitives");
    if (prims == mesh.end()) return;
    if (!prims->is_array()) fail("mesh '" + mesh_id + "': primitives is not an array");
    for (std::size_t pi = 0; pi < prims->size(); ++pi) {
      const json& prim = (*prims)[pi];
      const std::string what = "mesh '" + mesh_id + "' primitive " + std::to_string(pi);
      if (!prim.is_object()) fail(what + " is not an object");
      const uint64_t mode = uint_member(prim, "mode", 4, what);
      if (mode != 4) {
        warn(what + ": mode " + std::to_string(mode) + " is not TRIANGLES; skipped");
        continue;
      }
      auto attrs = prim.find("attributes");
      if (attrs == prim.end() || !attrs->is_object() || !attrs->contains("POSITION")) fail(what + ": no POSITION attribute");
      const View pos = accessor((*attrs)["POSITION"], {"VEC3"}, what + " POSITION");
      if (pos.ctype != kFloat) fail(what + ": POSITION must be FLOAT (glTF 1.0)");
      View uv;
      const bool has_uv = attrs->contains("TEXCOORD_0");
      if (has_uv) {
        uv = accessor((*attrs)["TEXCOORD_0"], {"VEC2"}, what + " TEXCOORD_0");
        if (uv.ctype != kFloat) fail(what + ": TEXCOORD_0 must be FLOAT (glTF 1.0)");
        if (uv.count != pos.count) fail(what + ": TEXCOORD_0 count differs from POSITION count");
        any_uv_ = true;
      }
      const bool indexed = prim.contains("indices");
      View idx;
      if (indexed) {
        idx = accessor(prim["indices"], {"SCALAR"}, what + " indices");
        if (idx.ctype != kUByte && idx.ctype != kUShort && idx.ctype != kUInt) fail(what + ": indices must be unsigned integers");
      }
      const int32_t mat = prim.contains("material") ? material(prim["material"]) : -1;
      append_primitive(soup_, budget_, world, pos, has_uv ? &uv : nullptr, indexed ? &idx : nullptr, mat, what,
                       [this](const std::string& problem) { fail(problem); });
    }
  }

  const json& doc_;
  std::string_view body_;
  std::string file_;
  std::vector<std::string>* warnings_;
  std::size_t budget_;
  TriangleSoup soup_;
  bool any_uv_ = false;
  std::map<std::string, int32_t> material_map_;
  std::map<std::string, std::shared_ptr<const std::string>> image_cache_;
};

/// CESIUM_RTC centre of a glTF JSON document, when present.
bool cesium_rtc(const json& doc, const std::string& file, Vec3& rtc) {
  auto ext = doc.find("extensions");
  if (ext == doc.end() || !ext->is_object()) return false;
  auto c = ext->find("CESIUM_RTC");
  if (c == ext->end()) return false;
  if (!c->is_object() || !c->contains("center")) throw InputError(file, "CESIUM_RTC has no center");
  const json& v = (*c)["center"];
  if (!v.is_array() || v.size() != 3) throw InputError(file, "CESIUM_RTC center must be 3 numbers");
  for (int k = 0; k < 3; ++k) {
    if (!v[k].is_number() || !std::isfinite(v[k].get<double>())) throw InputError(file, "CESIUM_RTC center must be 3 finite numbers");
    rtc[k] = v[k].get<double>();
  }
  return true;
}

/// glTF 2.0 GLB: tinygltf through parse_gltf, plus the CESIUM_RTC centre some b3dm writers put
/// into glTF 2.0 too.
TileContent parse_glb2(std::string_view bytes, const std::string& file, const std::string& dir,
                       std::vector<std::string>* warnings) {
  TileContent out;
  out.soup = parse_gltf(bytes, file, dir, warnings);  // validates the container first
  const uint32_t json_len = rd32(bytes, 12);
  std::string_view js = bytes.substr(20, json_len);
  if (js.find("CESIUM_RTC") != std::string_view::npos)
    out.has_rtc = cesium_rtc(parse_json_object(js, file, "GLB JSON chunk"), file, out.rtc);
  return out;
}

/// The glTF inside a b3dm: version 1 (our decoder) or 2 (tinygltf).
TileContent parse_embedded_gltf(std::string_view g, const std::string& file, const std::string& dir,
                                std::vector<std::string>* warnings) {
  if (g.size() < 12 || g.compare(0, 4, "glTF") != 0) throw InputError(file, "b3dm: embedded data is not a binary glTF (no 'glTF' magic)");
  const uint32_t version = rd32(g, 4);
  if (version == 2) return parse_glb2(g, file, dir, warnings);
  if (version != 1) throw InputError(file, "b3dm: embedded binary glTF version " + std::to_string(version) + " (expected 1 or 2)");
  TileContent out;
  out.soup = parse_gltf1_binary(g, file, warnings, &out.rtc, &out.has_rtc);
  return out;
}

TileContent parse_b3dm(std::string_view b, const std::string& file, const std::string& dir,
                       std::vector<std::string>* warnings) {
  if (b.size() < 28) throw InputError(file, "truncated b3dm: " + std::to_string(b.size()) + " bytes, the header needs 28");
  const uint32_t version = rd32(b, 4);
  if (version != 1) throw InputError(file, "b3dm version " + std::to_string(version) + " is not 1");
  const uint64_t length = rd32(b, 8);
  if (length > b.size())
    throw InputError(file, "truncated b3dm: header says " + std::to_string(length) + " bytes, file has " + std::to_string(b.size()));
  uint64_t header = 28, ftj = rd32(b, 12), ftb = rd32(b, 16), btj = rd32(b, 20), btb = rd32(b, 24);
  // Two legacy headers (as CesiumJS detects them): a value that reads like the start of JSON
  // or glTF ('{"' or 'gl' in the high bytes) where a length is expected.
  constexpr uint64_t kLegacy = 570425344;
  if (btj >= kLegacy) {  // magic, version, byteLength, batchLength, batchTableByteLength
    header = 20; btj = ftb; btb = 0; ftj = 0; ftb = 0;
  } else if (btb >= kLegacy) {  // ..., batchTableJsonByteLength, batchTableBinaryByteLength, batchLength
    header = 24; btj = ftj; btb = ftb; ftj = 0; ftb = 0;
  }
  if (length < header) throw InputError(file, "bad b3dm: byteLength " + std::to_string(length) + " is smaller than its header");
  const uint64_t gltf_at = header + ftj + ftb + btj + btb;
  if (gltf_at > length)
    throw InputError(file, "bad b3dm: feature and batch tables (" + std::to_string(gltf_at - header) +
                               " bytes) run past byteLength " + std::to_string(length));
  TileContent out;
  if (ftj > 0) {
    const json ft = parse_json_object(b.substr(header, ftj), file, "b3dm feature table");
    auto rtc = ft.find("RTC_CENTER");
    if (rtc != ft.end()) {
      if (rtc->is_array()) {
        if (rtc->size() != 3) throw InputError(file, "b3dm feature table: RTC_CENTER must have 3 numbers");
        for (int k = 0; k < 3; ++k) {
          if (!(*rtc)[k].is_number() || !std::isfinite((*rtc)[k].get<double>()))
            throw InputError(file, "b3dm feature table: RTC_CENTER must hold finite numbers");
          out.rtc[k] = (*rtc)[k].get<double>();
        }
      } else if (rtc->is_object() && rtc->contains("byteOffset") && (*rtc)["byteOffset"].is_number_unsigned()) {
        const uint64_t off = (*rtc)["byteOffset"].get<uint64_t>();
        if (off > ftb || 12 > ftb - off) throw InputError(file, "b3dm feature table: RTC_CENTER byteOffset past the binary body");
        for (int k = 0; k < 3; ++k) {
          float f;
          std::memcpy(&f, b.data() + header + ftj + off + 4 * k, 4);
          if (!std::isfinite(f)) throw InputError(file, "b3dm feature table: RTC_CENTER is not finite");
          out.rtc[k] = f;
        }
      } else {
        throw InputError(file, "b3dm feature table: RTC_CENTER must be 3 numbers or a binary reference");
      }
      out.has_rtc = true;
    }
  }
  TileContent g = parse_embedded_gltf(b.substr(gltf_at, length - gltf_at), file, dir, warnings);
  out.soup = std::move(g.soup);
  if (g.has_rtc) {  // CESIUM_RTC (glTF 1.0) is the centre the glTF positions are relative to
    out.rtc = g.rtc;
    out.has_rtc = true;
  }
  return out;
}

TileContent parse_content(std::string_view bytes, const std::string& file, const std::string& dir,
                          std::vector<std::string>* warnings, int depth);

TileContent parse_cmpt(std::string_view b, const std::string& file, const std::string& dir,
                       std::vector<std::string>* warnings, int depth) {
  if (depth > 4) throw InputError(file, "cmpt nested more than 4 deep (refused)");
  if (b.size() < 16) throw InputError(file, "truncated cmpt: " + std::to_string(b.size()) + " bytes, the header needs 16");
  if (rd32(b, 4) != 1) throw InputError(file, "cmpt version " + std::to_string(rd32(b, 4)) + " is not 1");
  const uint64_t length = rd32(b, 8);
  if (length > b.size() || length < 16)
    throw InputError(file, "bad cmpt: byteLength " + std::to_string(length) + " (file has " + std::to_string(b.size()) + " bytes)");
  const uint32_t n = rd32(b, 12);
  TileContent out;
  uint64_t at = 16;
  std::vector<TileContent> inner;
  for (uint32_t i = 0; i < n; ++i) {
    if (at + 12 > length) throw InputError(file, "truncated cmpt: inner tile " + std::to_string(i) + " header past the end");
    const uint64_t len = rd32(b, static_cast<std::size_t>(at) + 8);
    if (len < 12 || len > length - at) throw InputError(file, "bad cmpt: inner tile " + std::to_string(i) + " byteLength " + std::to_string(len));
    inner.push_back(parse_content(b.substr(at, len), file, dir, warnings, depth + 1));
    at += len;
  }
  // One centre for all: the first inner tile's; the others' positions are shifted onto it.
  for (const TileContent& t : inner)
    if (t.has_rtc && !out.has_rtc) {
      out.rtc = t.rtc;
      out.has_rtc = true;
    }
  for (TileContent& t : inner) {
    const Vec3 shift = t.rtc - out.rtc;
    for (Vec3& p : t.soup.positions) p += shift;
    append_soup(out.soup, t.soup);
  }
  return out;
}

TileContent parse_content(std::string_view bytes, const std::string& file, const std::string& dir,
                          std::vector<std::string>* warnings, int depth) {
  if (bytes.size() >= 4) {
    const std::string_view magic = bytes.substr(0, 4);
    if (magic == "b3dm") return parse_b3dm(bytes, file, dir, warnings);
    if (magic == "cmpt") return parse_cmpt(bytes, file, dir, warnings, depth);
    if (magic == "glTF") {
      if (bytes.size() >= 8 && rd32(bytes, 4) == 1) {
        TileContent out;
        out.soup = parse_gltf1_binary(bytes, file, warnings, &out.rtc, &out.has_rtc);
        return out;
      }
      return parse_glb2(bytes, file, dir, warnings);
    }
    if (magic == "i3dm" || magic == "pnts") {
      if (warnings) warnings->push_back(file + ": " + std::string(magic) + " content (instances / points) is not read; skipped");
      return {};
    }
  }
  const std::size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && bytes[first] == '{') {
    TileContent out;
    out.soup = parse_gltf(bytes, file, dir, warnings);
    return out;
  }
  throw InputError(file, "unknown tile content (expected b3dm, cmpt, glb or glTF JSON)");
}

}  // namespace

TriangleSoup parse_gltf1_binary(std::string_view b, const std::string& file, std::vector<std::string>* warnings,
                                Vec3* rtc, bool* has_rtc) {
  if (b.size() < 20) throw InputError(file, "truncated glTF 1.0 binary: " + std::to_string(b.size()) + " bytes, the header needs 20");
  if (b.compare(0, 4, "glTF") != 0) throw InputError(file, "not a binary glTF (no 'glTF' magic)");
  if (rd32(b, 4) != 1) throw InputError(file, "binary glTF version " + std::to_string(rd32(b, 4)) + " is not 1");
  const uint64_t length = rd32(b, 8);
  if (length > b.size())
    throw InputError(file, "truncated glTF 1.0 binary: header says " + std::to_string(length) + " bytes, " +
                               std::to_string(b.size()) + " present");
  const uint64_t content_length = rd32(b, 12);
  if (rd32(b, 16) != 0) throw InputError(file, "glTF 1.0 binary: contentFormat " + std::to_string(rd32(b, 16)) + " is not 0 (JSON)");
  if (length < 20 || content_length > length - 20)
    throw InputError(file, "glTF 1.0 binary: JSON content of " + std::to_string(content_length) + " bytes runs past length " +
                               std::to_string(length));
  const json doc = parse_json_object(b.substr(20, content_length), file, "glTF 1.0 JSON content");
  Vec3 centre;
  const bool found = cesium_rtc(doc, file, centre);
  if (rtc && found) *rtc = centre;
  if (has_rtc) *has_rtc = found;
  const std::string_view body = b.substr(20 + content_length, length - 20 - content_length);
  Gltf1Reader reader(doc, body, file, warnings, instancing_budget(b.size()));
  return reader.run();
}

TileContent parse_tile_content(std::string_view bytes, const std::string& file, const std::string& dir,
                               std::vector<std::string>* warnings) {
  return parse_content(bytes, file, dir, warnings, 0);
}

}  // namespace owt
