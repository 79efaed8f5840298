// File helpers shared by the readers: whole-file reads and the "stays inside the folder" check.
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/limits.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace owt {

namespace {
const char* not_regular_kind(const struct stat& st) {
  if (S_ISDIR(st.st_mode)) return "is a directory, expected a file";
  if (S_ISCHR(st.st_mode)) return "is a character device, not a regular file";
  if (S_ISBLK(st.st_mode)) return "is a block device, not a regular file";
  if (S_ISFIFO(st.st_mode)) return "is a FIFO (named pipe), not a regular file";
  if (S_ISSOCK(st.st_mode)) return "is a socket, not a regular file";
  return "is not a regular file";
}

// Throws unless `st` is a regular file within the size cap; `name` is the path as shown.
void check_regular(const struct stat& st, const std::string& name) {
  if (!S_ISREG(st.st_mode)) throw InputError(name, not_regular_kind(st));
  const double cap = 0.5 * memory_budget_bytes();
  if (double(st.st_size) > cap)
    throw InputError(name, "is " + format_bytes(double(st.st_size)) + ", more than half the memory budget of " +
                               format_bytes(memory_budget_bytes()) + " (--max-memory)");
}
}  // namespace

void check_input_file(const std::string& path, const std::string& what) {
  const std::string shown = what.empty() ? path : what + " " + path;
  if (path.empty()) throw InputError(what, "empty path");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(shown, std::strerror(errno));
  check_regular(st, shown);
  if (::access(path.c_str(), R_OK) != 0) throw InputError(shown, std::string("cannot read: ") + std::strerror(errno));
}

std::string read_file_bytes(const std::string& path) {
  // Open first, then check what was opened (no window for a swap); O_NONBLOCK so that opening a
  // FIFO does not wait for a writer.
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    struct stat st {};
    if (errno != ENOENT && ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
      throw InputError(path, "is a directory, expected a file");
    throw InputError(path, std::string("cannot open: ") + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    int e = errno;
    ::close(fd);
    throw InputError(path, std::string("cannot stat: ") + std::strerror(e));
  }
  try {
    check_regular(st, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  std::string data;
  // The file may grow while it is read: never read more than the size it had, plus one byte to
  // notice the growth.
  const std::size_t expected = std::size_t(st.st_size);
  data.resize(expected + 1);
  std::size_t got = 0;
  bool failed = false;
  while (got < data.size()) {
    ssize_t n = ::read(fd, &data[got], data.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      failed = true;
      break;
    }
    if (n == 0) break;
    got += std::size_t(n);
  }
  ::close(fd);
  if (failed) throw InputError(path, "read error");
  if (got > expected) throw InputError(path, "file grew while being read");
  data.resize(got);
  return data;
}

namespace {
// Canonical where the path exists (symlinks resolved), lexically normalised otherwise.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec).lexically_normal();
  fs::path c = fs::weakly_canonical(abs, ec);
  return ec ? abs : c;
}
}  // namespace

bool path_is_inside(const std::string& path, const std::string& root) {
  fs::path p = resolved(path), r = resolved(root);
  auto pi = p.begin();
  for (auto ri = r.begin(); ri != r.end(); ++ri, ++pi) {
    if (ri->empty()) continue;  // trailing separator
    if (pi == p.end() || *pi != *ri) return false;
  }
  return true;
}

}  // namespace owt
