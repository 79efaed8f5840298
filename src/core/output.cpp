// Atomic file writes and staged output directories: a failed command leaves no partial output.
#include <owt/output.hpp>

#include <atomic>
#include <filesystem>
#include <system_error>

#include <unistd.h>

namespace fs = std::filesystem;

namespace owt {

namespace {
std::string unique_suffix() {
  static std::atomic<unsigned> counter{0};
  return ".owt-tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}
}  // namespace

void write_atomically(const std::string& path, const std::function<void(const std::string&)>& write) {
  fs::path final_path(path);
  if (final_path.has_parent_path()) fs::create_directories(final_path.parent_path());
  // Keep the extension last so format-by-extension writers (OIIO) still work.
  fs::path tmp = final_path.parent_path() /
                 (final_path.stem().string() + unique_suffix() + final_path.extension().string());
  try {
    write(tmp.string());
    fs::rename(tmp, final_path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

OutputDir::OutputDir(const std::string& final_dir) : final_(final_dir) {
  fs::path f = fs::absolute(fs::path(final_dir)).lexically_normal();
  if (f.filename().empty()) f = f.parent_path();
  fs::create_directories(f.parent_path());
  staging_ = (f.parent_path() / ("." + f.filename().string() + unique_suffix())).string();
  fs::create_directories(staging_);
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

std::string OutputDir::path(const std::string& relative) const {
  fs::path p = fs::path(staging_) / relative;
  fs::create_directories(p.parent_path());
  return p.string();
}

void OutputDir::commit() {
  fs::create_directories(final_);
  // Move every staged file into place (directories are merged).
  for (auto it = fs::recursive_directory_iterator(staging_); it != fs::recursive_directory_iterator(); ++it) {
    fs::path rel = fs::relative(it->path(), staging_);
    fs::path dst = fs::path(final_) / rel;
    if (it->is_directory()) {
      fs::create_directories(dst);
    } else {
      fs::create_directories(dst.parent_path());
      fs::rename(it->path(), dst);
    }
  }
  std::error_code ec;
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace owt
