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

using Result = owt_test::CommandResult;

// Runs owtbuild with `args` (shell-quoted by the caller), capturing stdout and stderr.
Result owtbuild(const std::string& args) { return owt_test::run_command(OWT_BINARY, args); }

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

// `owtbuild info --json` against scripts/independent_info.py (numpy, written separately) on the
// bundled sample, the independently generated inset 42 and the real Helsinki crop.
TEST(Cli, InfoAgreesWithIndependentCounter) {
  const std::string python = "/usr/bin/python3";
  ASSERT_EQ(std::system((python + " -c 'import numpy' 2>/dev/null").c_str()), 0)
      << "python3-numpy is missing (scripts/install-deps.sh installs it)";
  const std::string script = std::string(OWT_DATA_DIR) + "/../scripts/independent_info.py";
  std::vector<std::string> inputs = {std::string(OWT_DATA_DIR) + "/samples/tiny-1/production"};
  for (const char* rel : {"/synthetic-inset-42/production", "/helsinki-sum-cc/tiny_test_c.ply"})
    if (fs::exists(std::string(OWT_SHARED_DATA_DIR) + rel)) inputs.push_back(std::string(OWT_SHARED_DATA_DIR) + rel);
  for (const std::string& in : inputs) {
    Result ours = owtbuild("info --json --no-self-intersections " + in);
    ASSERT_EQ(ours.code, 0) << ours.err;
    nlohmann::json a = nlohmann::json::parse(ours.out);
    FILE* p = popen((python + " " + script + " " + in).c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string text;
    char buf[4096];
    std::size_t k;
    while ((k = fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, k);
    ASSERT_EQ(pclose(p), 0) << in;
    nlohmann::json b = nlohmann::json::parse(text);
    for (const char* key : {"vertices", "faces", "boundary_edges", "nonmanifold_edges", "inconsistent_edges",
                            "degenerate_faces", "duplicate_faces", "components", "largest_component_faces",
                            "unreferenced_vertices"})
      EXPECT_EQ(a[key], b[key]) << in << ": " << key;
    EXPECT_NEAR(a["area_m2"].get<double>(), b["area_m2"].get<double>(), 1e-6 * b["area_m2"].get<double>()) << in;
  }
}
