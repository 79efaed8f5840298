// Safe outputs: checked targets, atomic file writes, locked and atomically swapped folders.
#include <owt/error.hpp>
#include <owt/json_text.hpp>
#include <owt/output.hpp>
#include <owt/process.hpp>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace owt {

const char* const kOutputMarker = ".owtbuild-output";

namespace {

std::string unique_suffix() {
  static std::atomic<unsigned> counter{0};
  return std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

const char* kind_of(const fs::file_status& s) {
  switch (s.type()) {
    case fs::file_type::regular: return "a regular file";
    case fs::file_type::directory: return "a folder";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::fifo: return "a FIFO (named pipe)";
    case fs::file_type::socket: return "a socket";
    case fs::file_type::symlink: return "a symbolic link";
    default: return "not a regular file";
  }
}

// The folder that will hold `target` (its parent, "." for a bare name), as given.
fs::path parent_of(const fs::path& target) {
  fs::path p = target.parent_path();
  return p.empty() ? fs::path(".") : p;
}

// `path` without trailing separators ("out/" -> "out"), so parent_path and filename are the folder's.
fs::path strip_trailing(const std::string& path) {
  std::string s = path;
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return fs::path(s);
}

// The parent exists and is writable, or its nearest existing ancestor is writable (it will be
// created). Throws UsageError naming `shown`.
void check_parent_writable(const fs::path& parent, const std::string& shown) {
  fs::path p = parent;
  std::error_code ec;
  while (!fs::exists(p, ec)) {
    if (!p.has_parent_path()) {  // a relative path's first component: its ancestor is "."
      p = ".";
      break;
    }
    if (p.parent_path() == p) break;
    p = p.parent_path();
  }
  fs::file_status st = fs::status(p, ec);
  if (ec || !fs::exists(st)) throw UsageError(shown + ": cannot create its folder " + parent.string());
  if (!fs::is_directory(st))
    throw UsageError(shown + ": cannot create its folder: " + p.string() + " is " + kind_of(st));
  if (::access(p.c_str(), W_OK | X_OK) != 0)
    throw UsageError(shown + ": cannot write in " + p.string() + ": " + std::strerror(errno));
  // access() says yes to root everywhere; creating a file is the real test (read-only mounts,
  // /proc, /sys).
  const fs::path probe = p / (".owt-probe-" + unique_suffix());
  int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) throw UsageError(shown + ": cannot write in " + p.string() + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

// Removes `<stem>.owt-tmp-<pid>-<n><ext>` beside `target` left by processes that no longer run.
void remove_dead_temporaries(const fs::path& target) {
  const std::string prefix = target.stem().string() + ".owt-tmp-";
  std::error_code ec;
  fs::directory_iterator it(parent_of(target), ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (!process_alive(pid)) {
      std::error_code rm;
      fs::remove_all(it->path(), rm);
    }
  }
}

// The marker, or (outputs of versions before the marker) a run's report.json.
bool is_owtbuild_output(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir / kOutputMarker, ec)) return true;
  std::ifstream in(dir / "report.json");
  if (!in) return false;
  std::string head(4 << 20, '\0');  // keys are sorted: "format" may follow the building list
  in.read(&head[0], std::streamsize(head.size()));
  head.resize(std::size_t(in.gcount()));
  return head.find("\"owtbuild-report/") != std::string::npos;
}

}  // namespace

void check_output_file(const std::string& path) {
  if (path.empty()) throw UsageError("-o '': the output path is empty");
  if (!path.empty() && path.back() == '/') throw UsageError(path + ": is a folder name, expected a file");
  std::error_code ec;
  fs::file_status st = fs::status(path, ec);  // follows symlinks: -o link-to-/dev/null is a device
  if (fs::exists(st) && !fs::is_regular_file(st))
    throw UsageError(path + ": exists and is " + kind_of(st) + "; refusing to replace it (expected a file)");
  check_parent_writable(parent_of(fs::path(path)), path);
}

void check_output_folder(const std::string& path, bool overwrite) {
  if (path.empty()) throw UsageError("-o '': the output path is empty");
  const fs::path target = strip_trailing(path);
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == ".." || target == target.root_path())
    throw UsageError(path + ": cannot be an output folder (name it: e.g. " + (target / "out").string() + ")");
  std::error_code ec;
  fs::file_status st = fs::status(target, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st))
      throw UsageError(path + ": exists and is " + kind_of(st) + "; expected a folder (or a new name)");
    if (!overwrite && !is_owtbuild_output(target)) {
      fs::directory_iterator it(target, ec);
      if (ec) throw UsageError(path + ": cannot list the folder: " + ec.message());
      if (it != fs::directory_iterator())
        throw UsageError(path + ": folder is not empty and is not an owtbuild output (no " + kOutputMarker +
                         "); its content would be replaced: choose a new or empty folder, or pass --overwrite");
    }
  }
  check_parent_writable(parent_of(target), path);
}

void write_atomically(const std::string& path, const std::function<void(const std::string&)>& write) {
  check_output_file(path);
  fs::path final_path(path);
  if (final_path.has_parent_path()) fs::create_directories(final_path.parent_path());
  remove_dead_temporaries(final_path);
  // Keep the extension last so format-by-extension writers (OIIO) still work.
  fs::path tmp = final_path.parent_path() /
                 (final_path.stem().string() + ".owt-tmp-" + unique_suffix() + final_path.extension().string());
  register_cleanup(tmp.string());
  try {
    write(tmp.string());
    // The target may have become a special file meanwhile; rename must never replace one.
    check_output_file(path);
    fs::rename(tmp, final_path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    unregister_cleanup(tmp.string());
    throw;
  }
  unregister_cleanup(tmp.string());
}

void write_json_file(const std::string& path, const nlohmann::json& j) {
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream o(tmp);
    o << dump_json(j, 1) << "\n";
    if (!o) throw std::runtime_error(tmp + ": write failed");
  });
}

OutputDir::OutputDir(const std::string& final_dir, bool overwrite) {
  check_output_folder(final_dir, overwrite);
  const fs::path target = strip_trailing(final_dir);
  final_ = target.string();
  const fs::path parent = parent_of(target);
  const std::string name = target.filename().string();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw UsageError(final_dir + ": cannot create its folder " + parent.string() + ": " + ec.message());

  // The lock lives beside the folder (the folder itself is replaced by commit). A lock file that
  // was unlinked by its previous holder between our open and flock is not the lock: retry.
  lock_path_ = (parent / ("." + name + ".owt-lock")).string();
  for (int attempt = 0;; ++attempt) {
    int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw UsageError(final_dir + ": cannot create the lock file " + lock_path_ + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      int err = errno;
      std::string holder;
      char buf[32] = {0};
      if (::pread(fd, buf, sizeof buf - 1, 0) > 0) holder = std::string(" by process ") + buf;
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      ::close(fd);
      if (err == EWOULDBLOCK)
        throw UsageError(final_dir + ": another owtbuild run is writing this folder (locked" + holder + " through " +
                         lock_path_ + "); wait for it or choose another -o");
      throw UsageError(final_dir + ": cannot lock " + lock_path_ + ": " + std::strerror(err));
    }
    struct stat a {}, b {};
    if (::fstat(fd, &a) == 0 && ::stat(lock_path_.c_str(), &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev) {
      lock_fd_ = fd;
      register_cleanup(lock_path_);  // an interrupted run leaves no lock file either
      break;
    }
    ::close(fd);
    if (attempt > 100) throw UsageError(final_dir + ": cannot lock " + lock_path_ + " (it keeps being replaced)");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
    // The PID is only informational.
  }

  try {
    // With the lock held no other run writes this folder: every staging or old copy beside it,
    // and staging of older versions inside it, belongs to a dead run.
    const std::string staging_prefix = "." + name + ".owt-staging-";
    for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec))
      if (it->path().filename().string().rfind(staging_prefix, 0) == 0) {
        std::error_code rm;
        fs::remove_all(it->path(), rm);
      }
    if (fs::is_directory(target, ec))
      for (fs::directory_iterator it(target, ec), end; !ec && it != end; it.increment(ec))
        if (it->path().filename().string().rfind(".staging.owt-tmp-", 0) == 0) {
          std::error_code rm;
          fs::remove_all(it->path(), rm);
        }

    staging_ = (parent / (staging_prefix + unique_suffix())).string();
    register_cleanup(staging_);
    fs::create_directory(staging_);
    std::ofstream(fs::path(staging_) / kOutputMarker) << "{\"format\": \"owtbuild-output/1\"}\n";
  } catch (...) {
    std::error_code rm;
    if (!staging_.empty()) {
      fs::remove_all(staging_, rm);
      unregister_cleanup(staging_);
    }
    release_lock();
    throw;
  }
}

void OutputDir::release_lock() {
  if (lock_fd_ < 0) return;
  // Unlink while holding the lock; a waiter that opened the old file sees a different inode.
  ::unlink(lock_path_.c_str());
  unregister_cleanup(lock_path_);
  ::close(lock_fd_);
  lock_fd_ = -1;
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
    unregister_cleanup(staging_);
  }
  release_lock();
}

std::string OutputDir::path(const std::string& relative) const {
  fs::path p = fs::path(staging_) / relative;
  fs::create_directories(p.parent_path());
  return p.string();
}

void OutputDir::commit() {
  std::error_code ec;
  fs::file_status st = fs::status(final_, ec);
  if (fs::exists(st) && !fs::is_directory(st))
    throw UsageError(final_ + ": became " + std::string(kind_of(st)) + " during the run; output left unwritten");
  // The renames run while an interrupt cannot remove anything: after them the staging path holds
  // the previous output (exchange) or nothing, and is deleted next.
  bool exchanged = false;
  without_interrupt_cleanup([&] {
    if (!fs::exists(st)) {
      fs::rename(staging_, final_);
      return;
    }
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) == 0) {
      exchanged = true;
      return;
    }
    if (errno != EINVAL && errno != ENOSYS && errno != EOPNOTSUPP)
      throw fs::filesystem_error("cannot put the output in place", staging_, final_,
                                 std::error_code(errno, std::generic_category()));
    // No atomic exchange on this filesystem: move the old folder aside (into the staging name,
    // which is cleaned up like staging), then the new one in; the gap is two renames long.
    const std::string aside = staging_ + "-old";
    register_cleanup(aside);
    fs::rename(final_, aside);
    fs::rename(staging_, final_);
    unregister_cleanup(staging_);
    staging_ = aside;
    exchanged = true;
  });
  committed_ = true;
  if (exchanged) fs::remove_all(staging_, ec);
  unregister_cleanup(staging_);
  release_lock();
}

}  // namespace owt
