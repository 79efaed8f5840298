#pragma once
/// Writing outputs without leaving partial files behind.
#include <nlohmann/json.hpp>

#include <functional>
#include <string>

namespace owt {

/// Calls `write(tmp)` with a temporary path beside `path`, then renames tmp to `path`.
/// On any exception the temporary file is removed and the exception propagates.
void write_atomically(const std::string& path, const std::function<void(const std::string& tmp)>& write);

/// Writes `j` as indented JSON text to `path` through write_atomically.
void write_json_file(const std::string& path, const nlohmann::json& j);

/// A staging directory for a command's outputs, inside the output folder
/// (`<final>/.staging.owt-tmp-*`): files are written there and moved into the final directory by
/// commit(). Destroying an uncommitted OutputDir removes the staging directory (and the output
/// folder itself when this object created it and it is empty), so a failed run leaves nothing.
class OutputDir {
 public:
  explicit OutputDir(const std::string& final_dir);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  const std::string& staging_dir() const { return staging_; }
  const std::string& final_dir() const { return final_; }
  /// Path of `relative` inside the staging directory (parent folders created).
  std::string path(const std::string& relative) const;
  /// Moves every staged file into the final directory (created if needed).
  void commit();

 private:
  std::string final_, staging_;
  bool committed_ = false, created_final_ = false;
};

}  // namespace owt
