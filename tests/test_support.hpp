#pragma once
// Helpers shared by the test files: a self-removing temporary folder, whole-file I/O, a command
// runner, the bad-parameter check of the stages and a closed box mesh.
#include <owt/error.hpp>
#include <owt/soup.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace owt_test {

/// A closed axis-aligned box [lo, hi] as an indexed soup: 8 vertices (vertex k has the hi
/// coordinate on x, y, z where bit 0, 1, 2 of k is set), 12 outward counter-clockwise faces.
inline owt::TriangleSoup box_soup(const owt::Vec3& lo, const owt::Vec3& hi) {
  owt::TriangleSoup s;
  for (int k = 0; k < 8; ++k) s.positions.push_back({k & 1 ? hi.x : lo.x, k & 2 ? hi.y : lo.y, k & 4 ? hi.z : lo.z});
  const uint32_t q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    s.triangles.push_back({f[0], f[1], f[2]});
    s.triangles.push_back({f[0], f[2], f[3]});
  }
  return s;
}

/// A fresh folder under the system temp dir, removed with everything in it at scope exit.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    static int counter = 0;
    std::random_device rd;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = std::filesystem::temp_directory_path() /
           ("owt_test_" + std::string(info ? info->name() : "x") + "_" + std::to_string(rd()) + "_" +
            std::to_string(counter++));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// Path of `name` inside the folder (not created).
  std::string file(const std::string& name) const { return (path / name).string(); }
  /// Writes `content` to `rel` (parent folders created) and returns its path.
  std::string write(const std::string& rel, const std::string& content) const {
    std::filesystem::path p = path / rel;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream os(path, std::ios::binary);
  os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string slurp(const std::string& path) {
  std::ifstream is(path, std::ios::binary);
  std::stringstream ss;
  ss << is.rdbuf();
  return ss.str();
}

/// Exit code (-1 when it did not exit normally), stdout and stderr of a command.
struct CommandResult {
  int code = -1;
  std::string out, err;
};

/// Runs `binary args` through the shell (args shell-quoted by the caller), stdin from /dev/null,
/// capturing stdout and stderr.
inline CommandResult run_command(const std::string& binary, const std::string& args) {
  static int n = 0;
  const std::filesystem::path err_file =
      std::filesystem::temp_directory_path() / ("owt_cmd_err_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
  const std::string cmd = binary + " " + args + " 2>" + err_file.string() + " </dev/null";
  CommandResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t k;
  while ((k = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), k);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = slurp(err_file.string());
  std::filesystem::remove(err_file);
  return r;
}

/// Parameter checks: each entry of `bad` spoils one field of default parameters; `call(p)` must
/// throw a UsageError whose message starts with "<stage>: <field> must be " and carries the
/// value ("(got ...)").
template <class P, class Call>
void expect_each_bad_field_named(const std::string& stage,
                                 const std::vector<std::pair<std::string, std::function<void(P&)>>>& bad, Call call) {
  for (const auto& [field, spoil] : bad) {
    P p;
    spoil(p);
    try {
      call(p);
      ADD_FAILURE() << field << ": accepted";
    } catch (const owt::UsageError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(stage + ": " + field + " must be ", 0), 0u) << what;
      EXPECT_NE(what.find(" (got "), std::string::npos) << what;
    }
  }
}

}  // namespace owt_test
