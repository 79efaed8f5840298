#pragma once
/// Writing outputs safely: never a partial file, never a mix of two runs, never onto a device.
///
/// File outputs (`remesh -o x.ply`) are written to a temporary name beside the target and renamed
/// over it. Folder outputs (`run -o dir`, `texture -o dir`, `synth -o dir`) are built whole in a
/// staging folder beside the target and swapped in with one atomic rename, so the folder is always
/// either the complete previous output or the complete new one. See docs/guarantees.md.
#include <nlohmann/json.hpp>

#include <functional>
#include <string>

namespace owt {

/// Name of the marker file every folder output contains (".owtbuild-output"): a non-empty folder
/// without it (or, from versions before the marker, without a report.json of format
/// owtbuild-report/*) is not replaced unless asked to (`--overwrite`).
extern const char* const kOutputMarker;

/// Checks, before any work, that `path` can be written as a file output: not empty, not an
/// existing directory or special file (device, FIFO, socket; symlinks followed), and its parent
/// folder exists or can be created and is writable. Throws UsageError("<path>: <reason>").
void check_output_file(const std::string& path);

/// Checks, before any work, that `path` can be a folder output: not empty, not an existing
/// non-directory, not a non-empty folder without the owtbuild marker unless `overwrite`, and its
/// parent folder exists or can be created and is writable. Throws UsageError("<path>: <reason>").
void check_output_folder(const std::string& path, bool overwrite);

/// Calls `write(tmp)` with a temporary path beside `path` (`<stem>.owt-tmp-<pid>-<n><ext>`), then
/// renames tmp to `path`. Runs check_output_file first; removes the temporary files of dead
/// processes beside `path`; the temporary file is removed on any exception and on SIGINT/SIGTERM
/// (see install_signal_cleanup), and the exception propagates.
void write_atomically(const std::string& path, const std::function<void(const std::string& tmp)>& write);

/// Writes `j` as indented JSON text to `path` through write_atomically (invalid UTF-8 in
/// strings replaced, see dump_json).
void write_json_file(const std::string& path, const nlohmann::json& j);

/// A folder output. The constructor checks the target (check_output_folder), takes an exclusive
/// lock (flock on `<parent>/.<name>.owt-lock`; a second writer of the same folder gets
/// UsageError naming the folder), removes what dead runs left beside it, and creates the staging
/// folder `<parent>/.<name>.owt-staging-<pid>-<n>` with the marker file. commit() replaces the
/// target by the staging folder atomically (renameat2 RENAME_EXCHANGE, then the old content is
/// deleted). Destroying an uncommitted OutputDir removes the staging folder: a failed run leaves
/// the previous output untouched and nothing new. The staging folder is also removed on
/// SIGINT/SIGTERM/SIGHUP.
class OutputDir {
 public:
  explicit OutputDir(const std::string& final_dir, bool overwrite = false);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  const std::string& staging_dir() const { return staging_; }
  const std::string& final_dir() const { return final_; }
  /// Path of `relative` inside the staging directory (parent folders created).
  std::string path(const std::string& relative) const;
  /// Puts the staged folder in place of the final one (created if absent); the previous content
  /// of the final folder is deleted. Throws std::filesystem::filesystem_error.
  void commit();

 private:
  void release_lock();
  std::string final_, staging_, lock_path_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

}  // namespace owt
