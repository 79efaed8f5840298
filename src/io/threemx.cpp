// ContextCapture 3MX export reader: the .3mx layer (JSON: SRS, SRSOrigin, root node file), the
// .3mxb node tree (walked in parallel), OpenCTM geometry of the leaves through libopenctm, and
// embedded JPEG/PNG textures kept encoded in Material::texture_data.
#include "io/threemx.hpp"

#include "io/aoi.hpp"
#include "io/parallel_parse.hpp"

#include <owt/error.hpp>
#include <owt/io.hpp>

#include <nlohmann/json.hpp>
#include <openctm.h>
#include <tbb/parallel_for_each.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>

namespace fs = std::filesystem;

namespace owt {
namespace threemx {

namespace {

using json = nlohmann::json;

uint32_t le32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(u[0]) | uint32_t(u[1]) << 8 | uint32_t(u[2]) << 16 | uint32_t(u[3]) << 24;
}

void put32(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(char((v >> (8 * k)) & 0xff));
}

// ------------------------------------------------------------------ OpenCTM stream walk
// Limits that no real mesh buffer reaches; they keep every size libopenctm computes in 32 bits.
constexpr uint32_t kMaxCount = 1u << 26;
constexpr uint32_t kMaxMaps = 64;
// LZMA cannot expand real mesh data anywhere near this (the sample's buffers expand 1-3x).
constexpr std::size_t kMaxExpansion = 4096;

class CtmWalk {
 public:
  CtmWalk(std::string_view b, const std::string& file, const std::string& what) : b_(b), file_(file), what_(what) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw InputError(file_, what_ + ": " + problem);
  }
  std::size_t pos() const { return pos_; }
  std::string_view slice(std::size_t from) const { return b_.substr(from, pos_ - from); }
  uint32_t u32(const char* field) {
    if (b_.size() - pos_ < 4) fail(std::string("OpenCTM data truncated in ") + field);
    uint32_t v = le32(b_.data() + pos_);
    pos_ += 4;
    return v;
  }
  void skip(std::size_t n, const char* field) {
    if (b_.size() - pos_ < n) fail(std::string("OpenCTM data truncated in ") + field);
    pos_ += n;
  }
  void tag(const char* expected) {
    if (b_.size() - pos_ < 4 || std::memcmp(b_.data() + pos_, expected, 4) != 0)
      fail(std::string("OpenCTM block '") + expected + "' expected at byte " + std::to_string(pos_));
    pos_ += 4;
  }
  void string(const char* field) { skip(u32(field), field); }
  // An LZMA-packed array: uint32 packed size, 5 bytes of LZMA properties, the packed bytes.
  // `unpacked` (the size the counts imply) must stay within kMaxExpansion of the packed size.
  void packed(std::size_t unpacked, const char* field) {
    const uint32_t n = u32(field);
    skip(5, field);
    skip(n, field);
    if (unpacked > kMaxExpansion * (std::size_t(n) + 16))
      fail(std::string("OpenCTM block ") + field + " claims " + std::to_string(unpacked) + " bytes from " +
           std::to_string(n) + " packed bytes (corrupt counts)");
  }

 private:
  std::string_view b_;
  std::size_t pos_ = 0;
  const std::string& file_;
  const std::string& what_;
};

// Memory source for ctmLoadCustom; short reads are zero-filled (the walk rules them out).
struct MemSource {
  std::string_view data;
  std::size_t pos = 0;
};

CTMuint CTMCALL mem_read(void* buf, CTMuint count, void* user) {
  auto* s = static_cast<MemSource*>(user);
  std::size_t n = std::min<std::size_t>(count, s->data.size() - s->pos);
  std::memcpy(buf, s->data.data() + s->pos, n);
  if (n < count) std::memset(static_cast<char*>(buf) + n, 0, count - n);
  s->pos += n;
  return CTMuint(n);
}

struct CtmContext {
  CTMcontext c = ctmNewContext(CTM_IMPORT);
  CtmContext() = default;
  CtmContext(const CtmContext&) = delete;
  CtmContext& operator=(const CtmContext&) = delete;
  ~CtmContext() {
    if (c) ctmFreeContext(c);
  }
};

bool is_jpeg(std::string_view d) { return d.size() >= 3 && d.substr(0, 3) == "\xFF\xD8\xFF"; }
bool is_png(std::string_view d) { return d.size() >= 8 && d.substr(0, 8) == std::string_view("\x89PNG\r\n\x1A\n", 8); }

}  // namespace

CtmMesh decode_ctm(std::string_view bytes, const std::string& file, const std::string& what) {
  CtmWalk w(bytes, file, what);
  w.tag("OCTM");
  if (uint32_t version = w.u32("header"); version != 5)
    w.fail("unsupported OpenCTM version " + std::to_string(version) + " (expected 5)");
  const std::size_t method_at = w.pos();
  const uint32_t method = w.u32("header");
  const bool raw = std::memcmp(bytes.data() + method_at, "RAW\0", 4) == 0;
  const bool mg1 = std::memcmp(bytes.data() + method_at, "MG1\0", 4) == 0;
  const bool mg2 = std::memcmp(bytes.data() + method_at, "MG2\0", 4) == 0;
  if (!raw && !mg1 && !mg2) w.fail("unknown OpenCTM compression method");
  const uint32_t nv = w.u32("header"), nt = w.u32("header");
  const uint32_t nuv = w.u32("header"), nattr = w.u32("header"), flags = w.u32("header");
  if (nv == 0 || nt == 0) w.fail("OpenCTM mesh without vertices or triangles");
  if (nv > kMaxCount || nt > kMaxCount) w.fail("OpenCTM vertex or triangle count out of range (corrupt header)");
  if (nuv > kMaxMaps || nattr > kMaxMaps) w.fail("OpenCTM map count out of range (corrupt header)");
  const bool normals = flags & 1;
  w.string("comment");

  // Walk every block, keeping the byte ranges of those we hand on: indices, vertices (and for
  // MG2 its header and grid indices), the first UV map. Normals and attributes are dropped.
  std::string out;
  out.append("OCTM", 4);
  put32(out, 5);
  put32(out, method);
  put32(out, nv);
  put32(out, nt);
  put32(out, nuv > 0 ? 1 : 0);
  put32(out, 0);  // attribute maps
  put32(out, 0);  // flags: no normals
  put32(out, 0);  // empty comment
  auto keep = [&](std::size_t from) { out.append(w.slice(from)); };
  const std::size_t v3 = std::size_t(nv) * 12, t3 = std::size_t(nt) * 12;
  std::size_t from = w.pos();
  if (raw) {
    w.tag("INDX"), w.skip(t3, "INDX");
    w.tag("VERT"), w.skip(v3, "VERT");
    keep(from);
    if (normals) w.tag("NORM"), w.skip(v3, "NORM");
    for (uint32_t m = 0; m < nuv; ++m) {
      from = w.pos();
      w.tag("TEXC"), w.string("TEXC"), w.string("TEXC"), w.skip(std::size_t(nv) * 8, "TEXC");
      if (m == 0) keep(from);
    }
    for (uint32_t m = 0; m < nattr; ++m) w.tag("ATTR"), w.string("ATTR"), w.skip(std::size_t(nv) * 16, "ATTR");
  } else if (mg1) {
    w.tag("INDX"), w.packed(t3, "INDX");
    w.tag("VERT"), w.packed(v3, "VERT");
    keep(from);
    if (normals) w.tag("NORM"), w.packed(v3, "NORM");
    for (uint32_t m = 0; m < nuv; ++m) {
      from = w.pos();
      w.tag("TEXC"), w.string("TEXC"), w.string("TEXC"), w.packed(std::size_t(nv) * 8, "TEXC");
      if (m == 0) keep(from);
    }
    for (uint32_t m = 0; m < nattr; ++m) w.tag("ATTR"), w.string("ATTR"), w.packed(std::size_t(nv) * 16, "ATTR");
  } else {
    w.tag("MG2H"), w.skip(44, "MG2H");
    w.tag("VERT"), w.packed(v3, "VERT");
    w.tag("GIDX"), w.packed(std::size_t(nv) * 4, "GIDX");
    w.tag("INDX"), w.packed(t3, "INDX");
    keep(from);
    if (normals) w.tag("NORM"), w.packed(v3, "NORM");
    for (uint32_t m = 0; m < nuv; ++m) {
      from = w.pos();
      w.tag("TEXC"), w.string("TEXC"), w.string("TEXC"), w.skip(4, "TEXC"), w.packed(std::size_t(nv) * 8, "TEXC");
      if (m == 0) keep(from);
    }
    for (uint32_t m = 0; m < nattr; ++m)
      w.tag("ATTR"), w.string("ATTR"), w.skip(4, "ATTR"), w.packed(std::size_t(nv) * 16, "ATTR");
  }

  CtmContext ctx;
  if (!ctx.c) w.fail("cannot create an OpenCTM context");
  MemSource src{out};
  ctmLoadCustom(ctx.c, mem_read, &src);
  if (CTMenum e = ctmGetError(ctx.c); e != CTM_NONE) {
    std::string why = e == CTM_INVALID_MESH ? "invalid mesh (vertex index out of range or non-finite coordinates)"
                                            : std::string("cannot decode OpenCTM data: ") + ctmErrorString(e);
    w.fail(why);
  }
  const CTMuint got_v = ctmGetInteger(ctx.c, CTM_VERTEX_COUNT), got_t = ctmGetInteger(ctx.c, CTM_TRIANGLE_COUNT);
  const CTMfloat* p = ctmGetFloatArray(ctx.c, CTM_VERTICES);
  const CTMuint* t = ctmGetIntegerArray(ctx.c, CTM_INDICES);
  if (got_v != nv || got_t != nt || !p || !t) w.fail("OpenCTM decoder returned an inconsistent mesh");
  CtmMesh m;
  m.positions.assign(p, p + std::size_t(nv) * 3);
  m.indices.assign(t, t + std::size_t(nt) * 3);
  // libopenctm checks these too; the reader does not rely on it.
  for (float f : m.positions)
    if (!std::isfinite(f)) w.fail("non-finite vertex coordinate");
  for (uint32_t i : m.indices)
    if (i >= nv) w.fail("vertex index " + std::to_string(i) + " out of range (" + std::to_string(nv) + " vertices)");
  if (nuv > 0) {
    const CTMfloat* uv = ctmGetFloatArray(ctx.c, CTM_UV_MAP_1);
    if (!uv) w.fail("OpenCTM decoder returned no UV map");
    m.uvs.assign(uv, uv + std::size_t(nv) * 2);
    for (float f : m.uvs)
      if (!std::isfinite(f)) w.fail("non-finite texture coordinate");
  }
  return m;
}

// ------------------------------------------------------------------ .3mxb container
NodeFile parse_3mxb(std::string_view bytes, const std::string& file) {
  if (bytes.size() < 9) throw InputError(file, "truncated 3MXB file (" + std::to_string(bytes.size()) + " bytes)");
  if (bytes.substr(0, 5) != "3MXBO") throw InputError(file, "not a 3MXB file (bad magic, expected \"3MXBO\")");
  const std::size_t hsize = le32(bytes.data() + 5);
  if (hsize > bytes.size() - 9)
    throw InputError(file, "header size " + std::to_string(hsize) + " runs past the end of the file (" +
                               std::to_string(bytes.size()) + " bytes)");
  json h = json::parse(bytes.substr(9, hsize), nullptr, false);
  if (h.is_discarded()) throw InputError(file, "malformed JSON header");
  if (!h.is_object()) throw InputError(file, "JSON header is not an object");
  auto str = [&](const json& o, const char* key, const std::string& what) -> std::string {
    auto it = o.find(key);
    if (it == o.end()) return {};
    if (!it->is_string()) throw InputError(file, what + ": \"" + key + "\" is not a string");
    return it->get<std::string>();
  };

  NodeFile nf;
  std::map<std::string, std::size_t> by_id;
  std::size_t offset = 9 + hsize;
  if (auto it = h.find("resources"); it != h.end()) {
    if (!it->is_array()) throw InputError(file, "\"resources\" is not an array");
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& r = (*it)[i];
      const std::string what = "resource " + std::to_string(i);
      if (!r.is_object()) throw InputError(file, what + " is not an object");
      Resource res;
      res.id = str(r, "id", what);
      res.type = str(r, "type", what);
      res.format = str(r, "format", what);
      res.texture = str(r, "texture", what);
      if (res.id.empty()) throw InputError(file, what + " has no id");
      if (!by_id.emplace(res.id, i).second) throw InputError(file, "duplicate resource id '" + res.id + "'");
      if (res.is_buffer()) {
        auto s = r.find("size");
        if (s == r.end() || !s->is_number_unsigned())
          throw InputError(file, "resource '" + res.id + "': \"size\" missing or not a non-negative integer");
        const uint64_t size = s->get<uint64_t>();
        if (size > bytes.size() - offset)
          throw InputError(file, "resource '" + res.id + "' (" + std::to_string(size) + " bytes at byte " +
                                     std::to_string(offset) + ") runs past the end of the file (" +
                                     std::to_string(bytes.size()) + " bytes)");
        res.offset = offset;
        res.size = std::size_t(size);
        offset += res.size;
      }
      nf.resources.push_back(std::move(res));
    }
  }
  auto nodes = h.find("nodes");
  if (nodes == h.end() || !nodes->is_array()) throw InputError(file, "header has no \"nodes\" array");
  for (std::size_t i = 0; i < nodes->size(); ++i) {
    const json& n = (*nodes)[i];
    std::string what = "node " + std::to_string(i);
    if (!n.is_object()) throw InputError(file, what + " is not an object");
    Node node;
    node.id = str(n, "id", what);
    if (node.id.empty()) node.id = "#" + std::to_string(i);
    what = "node '" + node.id + "'";
    auto list = [&](const char* key) {
      std::vector<std::string> v;
      auto it = n.find(key);
      if (it == n.end()) return v;
      if (!it->is_array()) throw InputError(file, what + ": \"" + key + "\" is not an array");
      for (const json& e : *it) {
        if (!e.is_string()) throw InputError(file, what + ": \"" + key + "\" holds a non-string");
        v.push_back(e.get<std::string>());
      }
      return v;
    };
    node.children = list("children");
    for (const std::string& c : node.children)
      if (c.empty() || c.find('\0') != std::string::npos) throw InputError(file, what + ": empty or invalid child path");
    for (const std::string& id : list("resources")) {
      auto r = by_id.find(id);
      if (r == by_id.end()) throw InputError(file, what + " names unknown resource '" + id + "'");
      node.resources.push_back(r->second);
    }
    nf.nodes.push_back(std::move(node));
  }
  return nf;
}

TriangleSoup read_leaves(const NodeFile& nf, std::string_view bytes, const std::string& file,
                         std::vector<std::string>* warnings, int* leaves, const std::string& name_prefix) {
  auto warn = [&](const std::string& w) {
    if (warnings) warnings->push_back(file + ": " + w);
  };
  TriangleSoup soup;
  int nleaves = 0;
  std::map<std::size_t, int32_t> material_of_texture;
  for (const Node& node : nf.nodes) {
    if (!node.children.empty()) continue;
    ++nleaves;
    for (std::size_t ri : node.resources) {
      const Resource& r = nf.resources[ri];
      const std::string what = "node '" + node.id + "' geometry '" + r.id + "'";
      if (r.type == "textureBuffer" || r.type == "textureFile") continue;  // reached through a geometry
      if (r.type != "geometryBuffer") {
        warn(what + ": resource type '" + r.type + "' is not supported (ContextCapture writes geometryBuffer); skipped");
        continue;
      }
      if (r.format != "ctm") {
        warn(what + ": geometry format '" + r.format + "' is not supported (expected ctm); skipped");
        continue;
      }
      CtmMesh m = decode_ctm(bytes.substr(r.offset, r.size), file, what);
      int32_t mat = -1;
      if (!r.texture.empty()) {
        std::size_t ti = nf.resources.size();
        for (std::size_t k = 0; k < nf.resources.size(); ++k)
          if (nf.resources[k].id == r.texture) ti = k;
        if (ti == nf.resources.size()) throw InputError(file, what + " names unknown texture '" + r.texture + "'");
        const Resource& tex = nf.resources[ti];
        if (m.uvs.empty()) {
          warn(what + " has a texture but no UVs; untextured");
        } else if (auto found = material_of_texture.find(ti); found != material_of_texture.end()) {
          mat = found->second;
        } else if (tex.type != "textureBuffer") {
          warn(what + ": texture '" + tex.id + "' of type '" + tex.type + "' is not supported; untextured");
        } else {
          std::string_view data = bytes.substr(tex.offset, tex.size);
          if (!is_jpeg(data) && !is_png(data)) {
            warn("texture '" + tex.id + "' is neither JPEG nor PNG; " + what + " untextured");
          } else {
            Material material;
            material.name = (name_prefix.empty() ? fs::path(file).stem().string() : name_prefix) + "_" + tex.id;
            material.texture_path = file + "#" + tex.id;
            material.texture_data = std::make_shared<const std::string>(data);
            mat = int32_t(soup.materials.size());
            soup.materials.push_back(std::move(material));
            material_of_texture[ti] = mat;
          }
        }
      }
      const uint32_t base = uint32_t(soup.positions.size());
      const std::size_t nv = m.positions.size() / 3, nt = m.indices.size() / 3;
      if (soup.positions.size() + nv > std::size_t(UINT32_MAX)) throw InputError(file, "too many vertices");
      for (std::size_t i = 0; i < nv; ++i)
        soup.positions.push_back({m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]});
      const std::size_t f0 = soup.triangles.size();
      for (std::size_t f = 0; f < nt; ++f)
        soup.triangles.push_back({base + m.indices[3 * f], base + m.indices[3 * f + 1], base + m.indices[3 * f + 2]});
      if (mat >= 0 || soup.has_materials()) {
        soup.face_material.resize(f0, -1);
        soup.face_material.resize(soup.triangles.size(), mat);
      }
      if (mat >= 0 || soup.has_uvs()) {
        soup.corner_uvs.resize(3 * f0, Vec2f{0, 0});
        for (std::size_t f = 0; f < nt; ++f)
          for (int k = 0; k < 3; ++k) {
            const uint32_t v = m.indices[3 * f + k];
            soup.corner_uvs.push_back(mat >= 0 ? Vec2f{m.uvs[2 * v], m.uvs[2 * v + 1]} : Vec2f{0, 0});
          }
      }
    }
  }
  if (leaves) *leaves = nleaves;
  return soup;
}

}  // namespace threemx

// ------------------------------------------------------------------ the layer and the tree
namespace {

// The .3mx layer file named by `path`: the file itself, or the single *.3mx in the folder (or
// in its Scene/ subfolder, where ContextCapture puts it). Empty when there is none.
fs::path find_layer(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return path;
  for (const fs::path& dir : {path, path / "Scene"}) {
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> found;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
      if (ext == ".3mx" && e.is_regular_file(ec)) found.push_back(e.path());
    }
    if (found.size() > 1)
      throw InputError(dir.string(), "holds " + std::to_string(found.size()) + " .3mx layer files; name one");
    if (found.size() == 1) return found[0];
  }
  return {};
}

struct Layer {
  Georef georef;
  fs::path root_file;
};

Layer parse_layer(const std::string& text, const fs::path& file, std::vector<std::string>& warnings) {
  const std::string f = file.string();
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw InputError(f, "malformed 3MX layer JSON");
  auto layers = j.find("layers");
  if (layers == j.end() || !layers->is_array()) throw InputError(f, "no \"layers\" array");
  const nlohmann::json* mesh = nullptr;
  int pyramids = 0;
  for (const auto& l : *layers)
    if (l.is_object() && l.value("type", nlohmann::json()).is_string() && l["type"] == "meshPyramid") {
      if (!mesh) mesh = &l;
      ++pyramids;
    }
  if (!mesh) throw InputError(f, "no layer of type meshPyramid");
  if (pyramids > 1) warnings.push_back(f + ": " + std::to_string(pyramids) + " meshPyramid layers; only the first is read");
  Layer out;
  auto root = mesh->find("root");
  if (root == mesh->end() || !root->is_string() || root->get<std::string>().empty())
    throw InputError(f, "meshPyramid layer has no \"root\" node file");
  const std::string rel = root->get<std::string>();
  if (rel.find('\0') != std::string::npos) throw InputError(f, "invalid root path");
  out.root_file = (file.parent_path() / rel).lexically_normal();
  if (auto srs = mesh->find("SRS"); srs != mesh->end()) {
    if (!srs->is_string()) throw InputError(f, "\"SRS\" is not a string");
    std::string s = srs->get<std::string>();
    try {
      if (!s.empty()) validate_srs(s);
      out.georef.srs = s;
    } catch (const UsageError& e) {
      warnings.push_back(f + ": " + e.what() + "; georeference unknown, coordinates stay in the layer's frame");
    }
  }
  if (auto o = mesh->find("SRSOrigin"); o != mesh->end()) {
    if (!o->is_array() || o->size() != 3 || !(*o)[0].is_number() || !(*o)[1].is_number() || !(*o)[2].is_number())
      throw InputError(f, "\"SRSOrigin\" is not an array of 3 numbers");
    out.georef.origin = {(*o)[0].get<double>(), (*o)[1].get<double>(), (*o)[2].get<double>()};
    if (!is_finite(out.georef.origin)) throw InputError(f, "\"SRSOrigin\" is not finite");
  }
  return out;
}

struct Visit {
  fs::path file;
  std::string referrer;  // "<file>: node '<id>'" that named it, for warnings
};

struct Part {
  std::string key;  // the node file's path: parts are concatenated in this order
  TriangleSoup soup;
  std::vector<std::string> warnings;
  std::size_t cropped = 0;
  int leaves = 0;
};

}  // namespace

Ingested read_3mx(const std::string& path, const IngestParams& params) {
  if (params.aoi) detail::check_aoi(*params.aoi);
  std::error_code ec;
  fs::path layer_file = find_layer(fs::path(path));
  if (layer_file.empty()) throw InputError(path, "no .3mx layer file found (not a 3MX export)");
  layer_file = fs::absolute(layer_file, ec).lexically_normal();
  Ingested out;
  out.kind = "3mx";
  Layer layer = parse_layer(read_file_bytes(layer_file.string()), layer_file, out.warnings);
  out.georef = layer.georef;
  const fs::path export_root = layer_file.parent_path();
  if (!path_is_inside(layer.root_file.string(), export_root.string()))
    throw InputError(layer_file.string(), "root node file lies outside the export folder (refused)");

  {
    std::error_code sec;
    if (!fs::exists(fs::status(layer.root_file, sec)))
      throw InputError(layer.root_file.string(), "root node file named by " + layer_file.string() + " is missing");
  }

  std::mutex mutex;
  std::set<std::string> visited;
  std::vector<Part> parts;
  std::vector<std::string> absent;
  io_detail::FirstError<std::string> errors;  // by file: the first in name order is rethrown

  auto visit = [&](const Visit& v, tbb::feeder<Visit>& feeder) {
    const std::string file = v.file.string();
    errors.run(file, [&] {
      std::error_code sec;
      fs::file_status st = fs::status(v.file, sec);
      const bool missing = sec == std::errc::no_such_file_or_directory || sec == std::errc::not_a_directory;
      if (sec && !missing) throw InputError(file, "cannot open: " + sec.message());
      if (sec || !fs::exists(st)) {
        std::lock_guard<std::mutex> lock(mutex);
        absent.push_back(v.referrer + " names " + file + ", which is absent; skipped");
        return;
      }
      fs::path canonical = fs::canonical(v.file, sec);
      if (sec) throw InputError(file, "cannot resolve: " + sec.message());
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!visited.insert(canonical.string()).second) {
          absent.push_back(v.referrer + " names " + file + " again (read once)");
          return;
        }
      }
      const std::string bytes = read_file_bytes(file);
      const threemx::NodeFile nf = threemx::parse_3mxb(bytes, file);
      Part part;
      part.key = file;
      // Materials are named after the node file's path in the export ("Data_Tile_3_..._texture0"):
      // unique, and usable as a file name by writers.
      std::string prefix = v.file.lexically_relative(export_root).replace_extension().generic_string();
      std::replace(prefix.begin(), prefix.end(), '/', '_');
      part.soup = threemx::read_leaves(nf, bytes, file, &part.warnings, &part.leaves, prefix);
      if (params.aoi) {
        const auto& a = *params.aoi;
        part.cropped = crop_xy(part.soup, a[0], a[1], a[2], a[3]);
      }
      std::vector<Visit> children;
      for (const threemx::Node& n : nf.nodes)
        for (const std::string& c : n.children) {
          fs::path child = (v.file.parent_path() / c).lexically_normal();
          if (!path_is_inside(child.string(), export_root.string()))
            throw InputError(file, "node '" + n.id + "': child '" + c + "' lies outside the export folder (refused)");
          children.push_back({child, file + ": node '" + n.id + "'"});
        }
      {
        std::lock_guard<std::mutex> lock(mutex);
        parts.push_back(std::move(part));
      }
      for (Visit& c : children) feeder.add(std::move(c));
    });
  };

  const int threads = params.threads > 0 ? params.threads : tbb::this_task_arena::max_concurrency();
  tbb::task_arena arena(threads);
  std::vector<Visit> roots{{layer.root_file, layer_file.string() + ": root"}};
  arena.execute([&] { tbb::parallel_for_each(roots.begin(), roots.end(), visit); });
  errors.rethrow_first();

  std::sort(parts.begin(), parts.end(), [](const Part& a, const Part& b) { return a.key < b.key; });
  std::sort(absent.begin(), absent.end());
  std::vector<TriangleSoup> soups;
  soups.reserve(parts.size());
  for (Part& p : parts) {
    out.tiles += p.leaves;
    out.faces_cropped += p.cropped;
    out.warnings.insert(out.warnings.end(), p.warnings.begin(), p.warnings.end());
    if (!p.soup.triangles.empty()) soups.push_back(std::move(p.soup));
  }
  out.warnings.insert(out.warnings.end(), absent.begin(), absent.end());
  out.soup = concatenate_soups(soups);
  if (params.aoi && out.soup.triangles.empty()) detail::throw_empty_aoi(*params.aoi, path);
  if (out.soup.triangles.empty()) throw InputError(path, "3MX export contains no faces in its leaf nodes");
  return out;
}

}  // namespace owt
