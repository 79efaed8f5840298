// Atomic file writes and staged output directories: a failed command leaves no partial output.
#include <owt/output.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <unistd.h>

namespace fs = std::filesystem;

namespace owt {

namespace {
std::string unique_suffix() {
  static std::atomic<unsigned> counter{0};
  return ".owt-tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}
}  // namespace

void write_json_file(const std::string& path, const nlohmann::json& j) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream o(tmp);
    o << j.dump(1) << "\n";
    if (!o) throw std::runtime_error(tmp + ": write failed");
  });
}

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
  // Staging lives inside the output folder, so nothing is ever written outside it.
  std::error_code ec;
  created_final_ = !fs::exists(final_, ec);
  fs::create_directories(final_);
  staging_ = (fs::path(final_) / (".staging" + unique_suffix())).string();
  fs::create_directories(staging_);
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
    if (created_final_ && fs::is_empty(final_, ec)) fs::remove(final_, ec);
  }
}

std::string OutputDir::path(const std::string& relative) const {
  fs::path p = fs::path(staging_) / relative;
  fs::create_directories(p.parent_path());
  return p.string();
}

void OutputDir::commit() {
  // Move every staged file into place (directories are merged).
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(staging_); it != fs::recursive_directory_iterator(); ++it)
    if (!it->is_directory()) files.push_back(it->path());
  for (const fs::path& f : files) {
    fs::path dst = fs::path(final_) / fs::relative(f, staging_);
    fs::create_directories(dst.parent_path());
    fs::rename(f, dst);
  }
  std::error_code ec;
  fs::remove_all(staging_, ec);
  committed_ = true;
}

}  // namespace owt
