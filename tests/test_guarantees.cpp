// The promises of docs/guarantees.md under hostile input and a hostile environment: bounded
// memory (image headers, file sizes), outputs that never replace devices, never mix two runs and
// never keep stale files, interrupted runs that leave nothing behind, paths that are not UTF-8,
// checks before the first stage, and clear one-line messages. Each test failed before its fix.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>
#include <owt/json_text.hpp>
#include <owt/limits.hpp>
#include <owt/output.hpp>
#include <owt/soup.hpp>
#include <owt/texture.hpp>

#include "test_support.hpp"

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <set>
#include <sstream>
#include <thread>

#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;
using owt_test::TempDir;

namespace {

using Result = owt_test::CommandResult;

// Runs owtbuild with `args` (shell-quoted by the caller), capturing stdout and stderr.
Result owtbuild(const std::string& args) { return owt_test::run_command(OWT_BINARY, args); }

// Starts owtbuild in the background (no shell), stderr to `err_file`; returns its pid.
pid_t spawn_owtbuild(const std::vector<std::string>& args, const std::string& err_file) {
  pid_t pid = fork();
  if (pid == 0) {
    FILE* e = std::freopen(err_file.c_str(), "w", stderr);
    (void)e;
    FILE* o = std::freopen("/dev/null", "w", stdout);
    (void)o;
    std::vector<char*> argv;
    std::string bin = OWT_BINARY;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(bin.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

const std::string kSample = std::string(OWT_DATA_DIR) + "/samples/tiny-1/production";

// The files (relative paths) below `dir`, recursively.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (!it->is_directory()) out.insert(fs::relative(it->path(), dir).string());
  return out;
}

// Entries of `dir` whose name contains ".owt-" (staging, temporaries, locks of owtbuild).
std::vector<std::string> debris(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().find(".owt-") != std::string::npos ||
        it->path().filename().string().find(".staging") != std::string::npos)
      out.push_back(it->path().string());
  return out;
}

// A small JPEG / PNG of w x h, written by libowt itself.
std::string write_test_image(const std::string& path, int w, int h) {
  owt::Image img;
  img.width = w;
  img.height = h;
  img.channels = 3;
  img.pixels.resize(std::size_t(w) * h * 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = uint8_t((i * 37) ^ (i >> 7));
  owt::write_image(path, img);
  return path;
}

uint32_t crc32(const unsigned char* p, std::size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

// Patches the size in a JPEG's SOF0/SOF2 header (the decompression-bomb pattern).
std::string patch_jpeg_size(std::string jpg, int w, int h) {
  for (std::size_t i = 2; i + 9 < jpg.size(); ++i)
    if (uint8_t(jpg[i]) == 0xFF && (uint8_t(jpg[i + 1]) == 0xC0 || uint8_t(jpg[i + 1]) == 0xC2)) {
      jpg[i + 5] = char(h >> 8);
      jpg[i + 6] = char(h & 255);
      jpg[i + 7] = char(w >> 8);
      jpg[i + 8] = char(w & 255);
      return jpg;
    }
  ADD_FAILURE() << "no SOF marker";
  return jpg;
}

// Patches the IHDR size of a PNG and fixes the chunk CRC, so the header is valid.
std::string patch_png_size(std::string png, uint32_t w, uint32_t h) {
  // signature (8), length (4), "IHDR" at 12, width at 16, height at 20, CRC after 13 data bytes at 29.
  auto put = [&](std::size_t at, uint32_t v) {
    for (int k = 0; k < 4; ++k) png[at + k] = char((v >> (24 - 8 * k)) & 255);
  };
  put(16, w);
  put(20, h);
  put(29, crc32(reinterpret_cast<const unsigned char*>(png.data()) + 12, 17));
  return png;
}

// A textured quad OBJ whose map_Kd is `texture` (a file name beside it).
std::string write_textured_quad(const TempDir& d, const std::string& name, const std::string& texture) {
  d.write(name + ".mtl", "newmtl m\nKd 1 1 1\nmap_Kd " + texture + "\n");
  return d.write(name + ".obj",
                 "mtllib " + fs::path(name).filename().string() + ".mtl\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\n"
                 "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
}

// Restores the default memory budget at scope exit.
struct BudgetGuard {
  explicit BudgetGuard(double bytes) { owt::set_memory_budget_bytes(bytes); }
  ~BudgetGuard() { owt::set_memory_budget_bytes(0); }
};

bool is_char_device(const char* p) {
  struct stat st {};
  return ::lstat(p, &st) == 0 && S_ISCHR(st.st_mode);
}

}  // namespace

// ---- 1. decompression bombs: the header is checked against the budget before decoding ----

TEST(Guarantees, JpegClaimingHugeSizeIsRefusedBeforeDecoding) {
  TempDir d;
  const std::string small = write_test_image(d.file("small.jpg"), 256, 192);
  const std::string bomb = d.file("bomb.jpg");
  owt_test::write_bytes(bomb, patch_jpeg_size(owt_test::slurp(small), 65500, 65500));
  BudgetGuard budget(8.0 * 1024 * 1024 * 1024);  // 8 GiB: 65500^2 x 3 = 12 GiB does not fit
  try {
    owt::read_image(bomb);
    FAIL() << "decoded a 65500 x 65500 image";
  } catch (const owt::InputError& e) {
    EXPECT_EQ(e.file(), bomb);
    EXPECT_NE(std::string(e.what()).find("65500 x 65500"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--max-memory"), std::string::npos) << e.what();
  }
  // The same bytes embedded (GLB images go through read_image_from_memory).
  EXPECT_THROW(owt::read_image_from_memory(owt_test::slurp(bomb), "model.glb#image0"), owt::InputError);
  owt::Material m;
  m.texture_path = "model.glb#image0";
  m.texture_data = std::make_shared<std::string>(owt_test::slurp(bomb));
  EXPECT_THROW(owt::material_texture_decode_bytes(m), owt::InputError);
  // The unpatched image still decodes.
  EXPECT_EQ(owt::read_image(small).width, 256);
}

TEST(Guarantees, PngClaimingHugeSizeIsRefused) {
  TempDir d;
  const std::string small = write_test_image(d.file("small.png"), 64, 64);
  const std::string bomb = d.file("bomb.png");
  owt_test::write_bytes(bomb, patch_png_size(owt_test::slurp(small), 60000, 60000));
  BudgetGuard budget(8.0 * 1024 * 1024 * 1024);
  EXPECT_THROW(owt::read_image(bomb), owt::InputError);
  EXPECT_THROW(owt::read_image_from_memory(owt_test::slurp(bomb), "x.glb#0"), owt::InputError);
}

// A PNG cut anywhere before the end of its IEND chunk (inside the header or the pixel data, or
// between chunks) is refused as truncated, from a file and from memory.
TEST(Guarantees, TruncatedPngIsRefusedNamingTheChunk) {
  TempDir d;
  const std::string full = owt_test::slurp(write_test_image(d.file("full.png"), 64, 64));
  ASSERT_GT(full.size(), 100u);
  for (std::size_t cut : {std::size_t(13), std::size_t(30), std::size_t(33), full.size() / 2, full.size() - 13,
                          full.size() - 12}) {
    const std::string path = d.file("cut" + std::to_string(cut) + ".png");
    owt_test::write_bytes(path, full.substr(0, cut));
    try {
      owt::read_image(path);
      ADD_FAILURE() << "a PNG cut at byte " << cut << " decoded";
    } catch (const owt::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("PNG is truncated"), std::string::npos) << e.what();
    }
    EXPECT_THROW(owt::read_image_from_memory(full.substr(0, cut), "x.glb#0"), owt::InputError) << cut;
    EXPECT_NE(owt::probe_image(path).find("truncated"), std::string::npos) << cut;
  }
  EXPECT_EQ(owt::read_image(d.file("full.png")).width, 64);
  EXPECT_EQ(owt::read_image_from_memory(full, "x.glb#0").height, 64);
}

TEST(Guarantees, PerImageAndTotalTextureBudget) {
  TempDir d;
  const std::string a = write_test_image(d.file("a.png"), 512, 512);  // 768 KiB decoded
  const std::string b = write_test_image(d.file("b.png"), 512, 512);
  owt::TriangleSoup soup;
  soup.materials.resize(2);
  soup.materials[0].texture_path = a;
  soup.materials[1].texture_path = b;
  {
    BudgetGuard budget(4.0 * 1024 * 1024);  // half = 2 MiB: both fit
    EXPECT_EQ(owt::load_textures(soup).size(), 2u);
  }
  {
    BudgetGuard budget(2.5 * 1024 * 1024);  // half = 1.25 MiB: one fits, two do not
    EXPECT_EQ(owt::read_image(a).width, 512);
    try {
      owt::load_textures(soup);
      FAIL() << "two textures beyond the budget were decoded";
    } catch (const owt::InputError& e) {
      EXPECT_EQ(e.file(), b);
    }
  }
  {
    BudgetGuard budget(1.0 * 1024 * 1024);  // half = 512 KiB: not even one
    EXPECT_THROW(owt::read_image(a), owt::InputError);
  }
}

TEST(Guarantees, OnlyTexturesOfUsedMaterialsAreDecodedAndCounted) {
  // A crop (a site tile) keeps the whole input's material list: the textures no face uses are
  // neither decoded nor counted against the budget, nor read at all (b does not exist).
  TempDir d;
  const std::string a = write_test_image(d.file("a.png"), 512, 512);  // 768 KiB decoded
  const std::string c = write_test_image(d.file("c.png"), 512, 512);
  owt::TriangleSoup soup;
  soup.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  soup.triangles = {{0, 1, 2}};
  soup.face_material = {0};
  soup.materials.resize(3);
  soup.materials[0].texture_path = a;
  soup.materials[1].texture_path = d.file("b.png");
  soup.materials[2].texture_path = c;
  BudgetGuard budget(2.5 * 1024 * 1024);  // half = 1.25 MiB: one fits, two do not
  const std::vector<owt::Image> t = owt::load_textures(soup);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].width, 512);
  EXPECT_TRUE(t[1].empty());
  EXPECT_TRUE(t[2].empty());
  soup.face_material = {2};
  EXPECT_EQ(owt::load_textures(soup)[2].width, 512);
  soup.face_material = {1};
  EXPECT_THROW(owt::load_textures(soup), owt::InputError);  // used and missing: an error again
}

TEST(Guarantees, CliRefusesImageBombNamingTheFile) {
  TempDir d;
  const std::string small = write_test_image(d.file("small.jpg"), 256, 192);
  owt_test::write_bytes(d.file("bomb.jpg"), patch_jpeg_size(owt_test::slurp(small), 65500, 65500));
  const std::string obj = write_textured_quad(d, "quad", "bomb.jpg");
  // At the default budget (75 % of RAM) as well as at an explicit one.
  for (const std::string extra : {std::string(), std::string(" --max-memory 2G")}) {
    Result r = owtbuild("texture " + q(obj) + " --source " + q(obj) + " -o " + q(d.file("out")) + extra);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("bomb.jpg"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("memory budget"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d.file("out")));
  }
}

TEST(Guarantees, TruncatedJpegIsUsedWithWarning) {
  TempDir d;
  const std::string full = owt_test::slurp(write_test_image(d.file("full.jpg"), 256, 256));
  const std::string cut = d.file("cut.jpg");
  owt_test::write_bytes(cut, full.substr(0, full.size() * 2 / 3));
  const std::string obj = write_textured_quad(d, "quad", "cut.jpg");
  Result r = owtbuild("texture " + q(obj) + " --source " + q(obj) + " -o " + q(d.file("out")));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("cut.jpg"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  // The complete image gives no such warning.
  const std::string obj2 = write_textured_quad(d, "quad2", "full.jpg");
  r = owtbuild("texture " + q(obj2) + " --source " + q(obj2) + " -o " + q(d.file("out2")));
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("truncated"), std::string::npos) << r.err;
}

// ---- 2. outputs onto special files ----

TEST(Guarantees, FileOutputNeverReplacesSpecialFiles) {
  TempDir d;
  const std::string fifo = d.file("pipe.ply");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  auto writer = [](const std::string& tmp) { std::ofstream(tmp) << "x"; };
  EXPECT_THROW(owt::write_atomically(fifo, writer), owt::UsageError);
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_THROW(owt::write_atomically("/dev/null", writer), owt::UsageError);
  EXPECT_TRUE(is_char_device("/dev/null"));
  // A symlink to a device is a device.
  fs::create_symlink("/dev/null", d.file("link.ply"));
  EXPECT_THROW(owt::write_atomically(d.file("link.ply"), writer), owt::UsageError);
  EXPECT_TRUE(debris(d.path).empty());
}

TEST(Guarantees, FolderOutputRefusesNonDirectories) {
  TempDir d;
  const std::string fifo = d.file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_THROW(owt::OutputDir out(fifo), owt::UsageError);
  EXPECT_THROW(owt::OutputDir out("/dev/null"), owt::UsageError);
  const std::string file = d.write("plain.txt", "keep me");
  EXPECT_THROW(owt::OutputDir out(file), owt::UsageError);
  EXPECT_EQ(owt_test::slurp(file), "keep me");
  EXPECT_TRUE(is_char_device("/dev/null"));
}

// `-o out/sample` in a fresh checkout (the README's sample command): a relative output whose
// parent folder does not exist yet is created under the current directory.
TEST(Guarantees, RelativeOutputWithMissingParentIsCreated) {
  TempDir d;
  const fs::path cwd = fs::current_path();
  fs::current_path(d.path);
  try {
    EXPECT_NO_THROW(owt::check_output_folder("out/sample", false));
    owt::OutputDir out("out/sample");
    owt_test::write_bytes(out.path("report.json"), "{}");
    out.commit();
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  fs::current_path(cwd);
  EXPECT_TRUE(fs::is_regular_file(d.path / "out" / "sample" / "report.json"));
}

TEST(Guarantees, CliOutputOntoDevNullAndFifoIsRefused) {
  TempDir d;
  const std::string obj = d.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string fifo = d.file("pipe.ply");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  for (const std::string& target : {std::string("/dev/null"), fifo}) {
    Result r = owtbuild("remesh " + q(obj) + " -o " + q(target) + " --voxel 0.1");
    EXPECT_EQ(r.code, 1) << target << ": " << r.err;
    EXPECT_NE(r.err.find(target), std::string::npos) << r.err;
    r = owtbuild("run " + q(obj) + " -o " + q(target) + " --voxel 0.1");
    EXPECT_EQ(r.code, 1) << target << ": " << r.err;
  }
  EXPECT_TRUE(is_char_device("/dev/null"));
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

// ---- 4. non-regular and oversized input files ----

TEST(Guarantees, InputsThatAreNotRegularFilesAreRefused) {
  TempDir d;
  fs::create_symlink("/dev/zero", d.file("z.obj"));
  fs::create_symlink("/dev/urandom", d.file("r.ply"));
  ASSERT_EQ(::mkfifo(d.file("f.obj").c_str(), 0644), 0);
  for (const char* name : {"z.obj", "r.ply", "f.obj"}) {
    try {
      owt::read_file_bytes(d.file(name));
      FAIL() << name << " was read";
    } catch (const owt::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
    }
    Result r = owtbuild("info " + q(d.file(name)));
    EXPECT_EQ(r.code, 1) << name << ": " << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
  }
}

TEST(Guarantees, InputFilesAreCappedByTheBudget) {
  TempDir d;
  const std::string f = d.write("big.obj", std::string(4096, '#'));
  {
    BudgetGuard budget(4096);  // half = 2 KiB
    EXPECT_THROW(owt::read_file_bytes(f), owt::InputError);
  }
  EXPECT_EQ(owt::read_file_bytes(f).size(), 4096u);
}

// ---- 5. locks ----

TEST(Guarantees, SecondWriterOfAFolderIsRefused) {
  TempDir d;
  const std::string dir = d.file("out");
  owt::OutputDir first(dir);
  try {
    owt::OutputDir second(dir);
    FAIL() << "two writers of one folder";
  } catch (const owt::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("another owtbuild run"), std::string::npos) << e.what();
  }
  std::ofstream(first.path("a.txt")) << "a";
  first.commit();
  EXPECT_EQ(owt_test::slurp(dir + "/a.txt"), "a");
  // Released at commit: the next writer gets it.
  owt::OutputDir third(dir);
  EXPECT_NO_THROW(third.commit());
  EXPECT_TRUE(debris(d.path).empty());
}

TEST(Guarantees, CliConcurrentRunsIntoOneFolder) {
  TempDir d;
  const std::string out = d.file("out");
  const std::string lock = d.file(".out.owt-lock");
  pid_t first = spawn_owtbuild({"run", kSample, "-o", out, "--threads", "1"}, d.file("first.err"));
  ASSERT_GT(first, 0);
  for (int i = 0; i < 400 && !fs::exists(lock); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  ASSERT_TRUE(fs::exists(lock)) << "the first run did not take the lock: " << owt_test::slurp(d.file("first.err"));
  Result second = owtbuild("run " + q(kSample) + " -o " + q(out));
  int status = 0;
  waitpid(first, &status, 0);
  EXPECT_EQ(second.code, 1) << second.err;
  EXPECT_NE(second.err.find("another owtbuild run"), std::string::npos) << second.err;
  EXPECT_NE(second.err.find(out), std::string::npos) << second.err;
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << owt_test::slurp(d.file("first.err"));
  EXPECT_TRUE(fs::exists(out + "/report.json"));
  EXPECT_TRUE(debris(d.path).empty());
}

// ---- 6. a run owns its output folder ----

TEST(Guarantees, CommitReplacesTheWholeFolder) {
  TempDir d;
  const std::string dir = d.file("out");
  {
    owt::OutputDir a(dir);
    std::ofstream(a.path("buildings/99/model.glb")) << "old";
    std::ofstream(a.path("model_atlas1.png")) << "old";
    a.commit();
  }
  std::ofstream(dir + "/foreign.txt") << "someone's";  // added later into an owtbuild output
  {
    owt::OutputDir b(dir);
    std::ofstream(b.path("buildings/0/model.glb")) << "new";
    b.commit();
  }
  EXPECT_EQ(listing(dir), (std::set<std::string>{"buildings/0/model.glb", owt::kOutputMarker}));
  EXPECT_TRUE(debris(d.path).empty());
}

TEST(Guarantees, ForeignNonEmptyFolderNeedsOverwrite) {
  TempDir d;
  const std::string dir = d.file("home");
  d.write("home/thesis.tex", "years of work");
  try {
    owt::OutputDir out(dir);
    FAIL() << "a foreign folder would be replaced";
  } catch (const owt::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
  }
  EXPECT_EQ(owt_test::slurp(dir + "/thesis.tex"), "years of work");
  // An output of a version before the marker (a run's report.json) is recognised.
  d.write("legacy/report.json", "{\"command\": \"run\", \"format\": \"owtbuild-report/1\"}\n");
  d.write("legacy/remeshed.ply", "old");
  EXPECT_NO_THROW(owt::OutputDir(d.file("legacy")).commit());
  EXPECT_FALSE(fs::exists(d.file("legacy/remeshed.ply")));
  // An empty folder is fine, and --overwrite replaces a foreign one.
  fs::create_directories(d.file("empty"));
  EXPECT_NO_THROW(owt::OutputDir(d.file("empty")).commit());
  owt::OutputDir out(dir, true);
  out.commit();
  EXPECT_FALSE(fs::exists(dir + "/thesis.tex"));
  Result r = owtbuild("run " + q(kSample) + " -o " + q(d.path.string()));  // the test folder itself
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
}

TEST(Guarantees, FailedCommitKeepsThePreviousOutput) {
  TempDir d;
  const std::string dir = d.file("out");
  {
    owt::OutputDir a(dir);
    std::ofstream(a.path("report.json")) << "{}";
    a.commit();
  }
  {
    owt::OutputDir b(dir);
    std::ofstream(b.path("half.txt")) << "x";
    // destroyed without commit: a failed run
  }
  EXPECT_EQ(listing(dir), (std::set<std::string>{"report.json", owt::kOutputMarker}));
  EXPECT_TRUE(debris(d.path).empty());
}

// ---- 7. interrupted runs ----

TEST(Guarantees, DeadRunsLeftoversAreCleanedAtTheNextStart) {
  TempDir d;
  // A dead process's staging beside the folder, old-style staging inside, a dead temporary PLY.
  const long dead_pid = 4194305;  // above the largest possible pid_max
  d.write(".out.owt-staging-" + std::to_string(dead_pid) + "-0/remeshed.ply", "partial");
  d.write("out/" + std::string(owt::kOutputMarker), "{}");
  d.write("out/.staging.owt-tmp-" + std::to_string(dead_pid) + "-3/x.ply", "partial");
  d.write("m.owt-tmp-" + std::to_string(dead_pid) + "-0.ply", "partial");
  const std::string live = d.write("m.owt-tmp-" + std::to_string(::getpid()) + "-999.ply", "a live writer");
  {
    owt::OutputDir out(d.file("out"));
    out.commit();
  }
  owt::write_atomically(d.file("m.ply"), [](const std::string& tmp) { std::ofstream(tmp) << "ply"; });
  EXPECT_EQ(debris(d.path), std::vector<std::string>{live});
}

TEST(Guarantees, CliInterruptedRunLeavesNothing) {
  for (int sig : {SIGTERM, SIGINT}) {
    TempDir d;
    const std::string out = d.file("out");
    pid_t pid = spawn_owtbuild({"run", kSample, "-o", out, "--threads", "1"}, d.file("err"));
    // Wait until the run has its staging folder, then a little into the compute.
    for (int i = 0; i < 400 && debris(d.path).empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ::kill(pid, sig);
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << owt_test::slurp(d.file("err"));
    EXPECT_TRUE(debris(d.path).empty()) << debris(d.path).front();
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(Guarantees, CliKilledRemeshLeavesNoTemporaryPly) {
  TempDir d;
  const std::string out = d.file("r.ply");
  pid_t pid = spawn_owtbuild({"remesh", kSample, "-o", out, "--voxel", "0.03", "--threads", "1"}, d.file("err"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ::kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(debris(d.path).empty());
  // SIGKILL cannot be caught: the next run removes what the dead one left.
  d.write("r.owt-tmp-4194305-0.ply", "partial");
  Result r = owtbuild("remesh " + q(kSample) + " -o " + q(out) + " --voxel 0.2");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(debris(d.path).empty());
}

// ---- 8. paths that are not UTF-8 ----

TEST(Guarantees, NonUtf8PathsSurviveIntoJson) {
  nlohmann::json j = {{"path", std::string("/data/caf\xe9/x.obj")}};
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);
  const std::string text = owt::dump_json(j);
  EXPECT_EQ(nlohmann::json::parse(text)["path"], "/data/caf\xef\xbf\xbd/x.obj");  // U+FFFD

  TempDir d;
  const std::string folder = d.file("caf\xe9");
  fs::create_directories(folder);
  write_test_image(folder + "/t\xe9x.jpg", 32, 32);
  const std::string obj = write_textured_quad(d, "caf\xe9/quad", "t\xe9x.jpg");
  Result r = owtbuild("info --json " + q(obj));
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json info = nlohmann::json::parse(r.out);
  EXPECT_EQ(info["textures"], 1);
  EXPECT_NE(r.out.find("t\xef\xbf\xbdx.jpg"), std::string::npos) << r.out;
  // A whole run from and into non-UTF-8 folders: report.json is valid JSON.
  fs::copy(kSample, folder + "/production", fs::copy_options::recursive);
  const std::string out = d.file("\xffout");
  r = owtbuild("run " + q(folder + "/production") + " -o " + q(out) + " --voxel 0.1 --threads 2");
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json rep = nlohmann::json::parse(owt_test::slurp(out + "/report.json"));
  EXPECT_NE(rep["parameters"]["input"].get<std::string>().find("caf\xef\xbf\xbd"), std::string::npos);
}

// ---- 3. threads ----

TEST(Guarantees, ThreadCountIsClamped) {
  std::string w;
  EXPECT_EQ(owt::clamp_threads(0, &w), 0);
  EXPECT_EQ(owt::clamp_threads(3, &w), 3);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(owt::clamp_threads(10000, &w), owt::max_threads());
  EXPECT_LE(owt::max_threads(), 256);
  EXPECT_NE(w.find("10000"), std::string::npos) << w;
  TempDir d;
  const std::string obj = d.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Result r = owtbuild("info " + q(obj) + " --threads 10000");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("--threads 10000"), std::string::npos) << r.err;
  r = owtbuild("info " + q(obj) + " --threads 99999999999");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("out of range"), std::string::npos) << r.err;
}

// ---- 9. every location is checked before the first stage ----

namespace {
// One line on stderr, exit 1, naming `what`.
void expect_early_error(const std::string& args, const std::string& what) {
  Result r = owtbuild(args);
  EXPECT_EQ(r.code, 1) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << args << "\n" << r.err;
  // No stage ran: the only line is the error (stage logs would come first).
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
  EXPECT_EQ(r.err.find("owt-tmp"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("owt-staging"), std::string::npos) << r.err;
}
}  // namespace

TEST(Guarantees, OutputAndInputLocationsAreCheckedFirst) {
  TempDir d;
  const std::string file = d.write("file.txt", "x");
  fs::create_directories(d.file("dir"));
  const std::string s = q(kSample);
  expect_early_error("run " + s + " -o /proc/owt_guarantees_out", "/proc/owt_guarantees_out");
  expect_early_error("run " + s + " -o " + q(file), file);
  expect_early_error("run " + s + " -o ''", "-o");
  expect_early_error("remesh " + s + " -o " + q(d.file("dir")), d.file("dir"));
  expect_early_error("remesh " + s + " -o ''", "-o");
  expect_early_error("remesh " + s + " -o /proc/owt_guarantees.ply", "/proc/owt_guarantees.ply");
  expect_early_error("run " + s + " -o " + q(d.file("out")) + " --bare-earth " + q(d.file("nothere.obj")),
                     d.file("nothere.obj"));
  expect_early_error("segment " + s + " -o " + q(d.file("s.ply")) + " --bare-earth " + q(d.file("nothere.obj")),
                     d.file("nothere.obj"));
  expect_early_error("texture " + s + " --source " + q(d.file("nosource")) + " -o " + q(d.file("t")),
                     d.file("nosource"));
  expect_early_error("run " + q(d.file("noinput")) + " -o " + q(d.file("out")), d.file("noinput"));
  EXPECT_EQ(owt_test::slurp(file), "x");
  EXPECT_FALSE(fs::exists(d.file("out")));
  EXPECT_TRUE(debris(d.path).empty());
}

// ---- 10. messages ----

TEST(Guarantees, NumericFlagMessagesAreShortAndExact) {
  TempDir d;
  const std::string obj = d.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Result r = owtbuild("remesh " + q(obj) + " -o " + q(d.file("r.ply")) + " --voxel abc");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a number"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("range"), std::string::npos) << r.err;
  for (const char* v : {"1e308", "-1", "0"}) {
    r = owtbuild("remesh " + q(obj) + " -o " + q(d.file("r.ply")) + " --voxel " + v);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("out of range"), std::string::npos) << r.err;
    EXPECT_LT(r.err.size(), 200u) << r.err;
  }
  r = owtbuild("run " + q(obj) + " -o " + q(d.file("o")) + " --texel 1e-9");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.find("texel-size"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 200u) << r.err;
  // A texel that makes a triangle larger than a page: the advice names flags that exist.
  const std::string quad = d.write("quad.obj", "v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nf 1 2 3\nf 1 3 4\n");
  r = owtbuild("texture " + q(quad) + " --source " + q(quad) + " -o " + q(d.file("t")) + " --texel 0.001 --page-size 64");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(r.err.find("texel-size"), std::string::npos) << r.err;
}

TEST(Guarantees, SymlinkLoopInDataIsNotARawFilesystemError) {
  TempDir d;
  fs::copy(kSample, d.file("prod"), fs::copy_options::recursive);
  fs::create_symlink("Tile_loop", d.file("prod/Data/Tile_loop"));
  fs::create_symlink("loop.obj", d.file("prod/Data/Tile_+000_+000/loop.obj"));
  Result r = owtbuild("info " + q(d.file("prod")));
  EXPECT_EQ(r.err.find("filesystem error"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("loop.obj"), std::string::npos) << r.err;
  fs::remove(d.file("prod/Data/Tile_+000_+000/loop.obj"));
  r = owtbuild("info " + q(d.file("prod")));
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST(Guarantees, RefusedGltfBufferSaysWhy) {
  TempDir d;
  ASSERT_EQ(::mkfifo(d.file("buf.bin").c_str(), 0644), 0);
  nlohmann::json doc = {{"asset", {{"version", "2.0"}}},
                        {"buffers", {{{"uri", "buf.bin"}, {"byteLength", 36}}}},
                        {"bufferViews", {{{"buffer", 0}, {"byteLength", 36}}}},
                        {"accessors",
                         {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
                           {"min", {0, 0, 0}}, {"max", {1, 1, 0}}}}},
                        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}}}}}}},
                        {"nodes", {{{"mesh", 0}}}},
                        {"scenes", {{{"nodes", {0}}}}}};
  const std::string gltf = d.write("x.gltf", doc.dump());
  Result r = owtbuild("info " + q(gltf));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err.find("File not found"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("FIFO"), std::string::npos) << r.err;
}

TEST(Guarantees, DegenerateInputFailsTheSameInRemeshAndRun) {
  TempDir d;
  // Every face has zero area.
  const std::string obj = d.write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n");
  Result rem = owtbuild("remesh " + q(obj) + " -o " + q(d.file("r.ply")));
  Result run = owtbuild("run " + q(obj) + " -o " + q(d.file("o")));
  EXPECT_EQ(rem.code, 1) << rem.err;
  EXPECT_EQ(run.code, 1) << run.err;
  EXPECT_FALSE(fs::exists(d.file("r.ply")));
  EXPECT_FALSE(fs::exists(d.file("o")));
  for (const Result* r : {&rem, &run}) {
    EXPECT_EQ(r->err.find("destination mesh"), std::string::npos) << r->err;
    EXPECT_NE(r->err.find(obj), std::string::npos) << r->err;
  }
}

// ---- 11. exit codes ----

TEST(Guarantees, RunWithNoBuildingOkIsAFailure) {
  TempDir d;
  Result r = owtbuild("run " + q(kSample) + " -o " + q(d.file("o")) + " --page-size 64");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("building"), std::string::npos) << r.err;
}

// ---- 12. inputs that do not overlap ----

namespace {
// `src` OBJ with every vertex moved by (dx, 0, 0); other lines unchanged.
std::string shifted_obj(const std::string& src, double dx) {
  std::istringstream in(owt_test::slurp(src));
  std::ostringstream out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) {
      std::istringstream l(line.substr(2));
      double x, y, z;
      l >> x >> y >> z;
      out << "v " << x + dx << " " << y << " " << z << "\n";
    } else {
      out << line << "\n";
    }
  }
  return out.str();
}
}  // namespace

TEST(Guarantees, NonOverlappingBareEarthAndSourceAreRefused) {
  TempDir d;
  const std::string be = d.write("be.obj", shifted_obj(std::string(OWT_DATA_DIR) + "/samples/tiny-1/bare_earth.obj", 1e4));
  const std::string ply = d.file("r.ply");
  Result r = owtbuild("remesh " + q(kSample) + " -o " + q(ply) + " --voxel 0.2");
  ASSERT_EQ(r.code, 0) << r.err;
  r = owtbuild("segment " + q(ply) + " -o " + q(d.file("s.ply")) + " --bare-earth " + q(be));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("be.obj"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("overlap"), std::string::npos) << r.err;
  const std::string far = d.write("far.obj", "v 1e4 0 0\nv 10010 0 0\nv 10010 10 0\nf 1 2 3\n");
  r = owtbuild("texture " + q(ply) + " --source " + q(far) + " -o " + q(d.file("t")));
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("far.obj"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("overlap"), std::string::npos) << r.err;
}

// ---- memory: commands under ulimit -v at their stated budget ----

TEST(Guarantees, CommandsUnderAddressSpaceLimit) {
  TempDir d;
  // 3 GiB of address space for a 1 GiB budget (thread stacks and libraries take address space
  // without memory). The process must end normally: exit 0, or 1 with a one-line error.
  const std::string lim = "bash -c 'ulimit -v 3145728; exec " + std::string(OWT_BINARY) + " ";
  for (const std::string& args :
       {"run " + q(kSample) + " -o " + q(d.file("o")) + " --max-memory 1G --threads 2",
        "remesh " + q(kSample) + " -o " + q(d.file("r.ply")) + " --max-memory 1G --voxel 0.01",
        "info " + q(kSample) + " --max-memory 1G"}) {
    std::string cmd = lim + args + "' 2>" + d.file("err") + " >/dev/null";
    int status = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(status)) << args;
    const std::string err = owt_test::slurp(d.file("err"));
    const int code = WEXITSTATUS(status);
    EXPECT_TRUE(code == 0 || code == 1) << args << ": exit " << code << "\n" << err;
    if (code == 1) EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_EQ(err.find("terminate"), std::string::npos) << err;
  }
}
