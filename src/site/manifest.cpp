// Tile manifests (what a finished tile was made from) and the per-site lock (owt/site.hpp).
#include <owt/site.hpp>

#include <owt/io.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>

namespace owt {

namespace fs = std::filesystem;

namespace {

bool intersects(const Rect& a, const Rect& b) { return a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]; }

/// FNV-1a 64 of a text, as 16 hex digits.
std::string hash_text(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace

const char* owtbuild_version() { return "owtbuild 0.1.0"; }

nlohmann::json tile_manifest(const SitePlan& plan, int k, const nlohmann::json& parameters) {
  const PlanTile& t = plan.tiles.at(std::size_t(k));
  // Inputs: size + mtime of every production file (tile folder: summed sizes, newest mtime)
  // whose extent meets this tile's AOI, and a hash of the whole list (a tile added or removed
  // anywhere changes the plan, so every tile is checked again).
  nlohmann::json files = nlohmann::json::array();
  std::string list;
  for (const PlanSourceFile& f : plan.files) {
    list += f.path + "\n";
    if (!intersects(f.bbox, t.aoi)) continue;
    files.push_back({{"path", f.path}, {"size", f.size}, {"mtime_ns", f.mtime_ns}});
  }
  nlohmann::json p = parameters;
  for (const char* volatile_key : {"input", "aoi", "own_xy", "threads"}) p.erase(volatile_key);
  return {{"format", "owtbuild-tile-manifest/1"},
          {"version", owtbuild_version()},
          {"input", plan.input},
          {"input_state", "sizes and mtimes of the production files meeting the tile AOI, hash of the file list"},
          {"files", files},
          {"file_list_hash", hash_text(list)},
          {"tile", {{"index", t.index}, {"own", t.own}, {"aoi", t.aoi}}},
          {"parameters", p}};
}

bool tile_is_current(const std::string& site_dir, int k, const nlohmann::json& expected) {
  const fs::path path = fs::path(site_dir) / "tiles" / std::to_string(k) / "manifest.json";
  std::error_code ec;
  if (!fs::exists(path, ec)) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(read_file_bytes(path.string()));
    return j.at("key") == expected;
  } catch (const std::exception&) {
    return false;
  }
}

SiteLock::SiteLock(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return;
  }
  fd_ = fd;
}

SiteLock::~SiteLock() {
  if (fd_ >= 0) {
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
  }
}

}  // namespace owt
