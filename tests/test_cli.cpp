// End-to-end checks of the owtbuild executable: exit codes, one-line errors, no partial output,
// and the contract's info JSON on the real Helsinki crop.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs owtbuild with `args` (shell-quoted by the caller), capturing stdout and stderr.
Result owtbuild(const std::string& args) {
  static int n = 0;
  fs::path err_file = fs::temp_directory_path() / ("owt_cli_err_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
  std::string cmd = std::string(OWT_BINARY) + " " + args + " 2>" + err_file.string() + " </dev/null";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t k;
  while ((k = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), k);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  fs::remove(err_file);
  return r;
}

using owt_test::TempDir;

const std::string kHelsinki = std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/tiny_test_c.ply";

}  // namespace

TEST(Cli, InfoJsonOnHelsinkiCrop) {
  if (!fs::exists(kHelsinki)) GTEST_SKIP() << "shared data not present";
  Result r = owtbuild("info --json " + kHelsinki);
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["vertices"], 1110);
  EXPECT_EQ(j["faces"], 1973);
  EXPECT_EQ(j["textures"], 1);
  EXPECT_TRUE(j["has_uvs"].get<bool>());
  for (const char* key : {"components", "boundary_edges", "nonmanifold_edges", "nonmanifold_vertices",
                          "degenerate_faces", "duplicate_faces", "self_intersecting_pairs", "area_m2", "closed",
                          "bbox_min", "bbox_max"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_FALSE(j["closed"].get<bool>());  // a crop of an open surface
  EXPECT_GT(j["boundary_edges"].get<int>(), 0);
  EXPECT_NEAR(j["bbox_min"][0].get<double>(), 7717, 1.0);
  EXPECT_NEAR(j["bbox_max"][2].get<double>(), 16.6, 0.1);
}

TEST(Cli, HelpAndUsageErrors) {
  EXPECT_EQ(owtbuild("--help").code, 0);
  EXPECT_EQ(owtbuild("info --help").code, 0);
  Result r = owtbuild("info");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("input"), std::string::npos) << r.err;
  EXPECT_EQ(owtbuild("frobnicate").code, 1);
  EXPECT_EQ(owtbuild("info x.obj --no-such-flag").code, 1);
}

TEST(Cli, BadInputIsOneLineErrorExitOne) {
  TempDir d;
  fs::path bad = d.path / "broken.obj";
  std::ofstream(bad) << "v 0 0 0\nv 1 0 0\nf 1 2 7\n";
  Result r = owtbuild("info " + bad.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(bad.string() + ": line 3: vertex index 7 out of range"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = owtbuild("info " + (d.path / "nothing.ply").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
}

TEST(Cli, FailedRunWritesNothing) {
  TempDir d;
  fs::path bad = d.path / "broken.obj";
  std::ofstream(bad) << "v 0 0 nan\n";
  fs::path out = d.path / "out";
  Result r = owtbuild("run " + bad.string() + " -o " + out.string());
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // Empty AOI: usage error, nothing written.
  if (fs::exists(kHelsinki)) {
    r = owtbuild("run " + kHelsinki + " -o " + out.string() + " --aoi 0,0,1,1");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("contains no face"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  std::size_t entries = 0;
  for (auto& e : fs::directory_iterator(d.path)) entries += e.path().filename() != "broken.obj";
  EXPECT_EQ(entries, 0u) << "a failed run left files beside its output folder";
}
