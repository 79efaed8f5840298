// libFuzzer target: command-line value parsing (--aoi, numeric flags, --threads clamp): every
// input gives a value or a UsageError, never another exception or a crash.
#include <owt/error.hpp>
#include <owt/flags.hpp>
#include <owt/limits.hpp>

#include <cmath>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    auto aoi = owt::parse_aoi(text);
    if (aoi && !((*aoi)[0] < (*aoi)[2] && (*aoi)[1] < (*aoi)[3])) std::abort();
  } catch (const owt::UsageError&) {
  }
  try {
    double v = owt::parse_number_flag("--voxel", text, 1e-3, 1e3);
    if (!(v >= 1e-3 && v <= 1e3)) std::abort();
  } catch (const owt::UsageError& e) {
    if (std::string(e.what()).size() > 400) std::abort();  // messages stay one short line
  }
  try {
    int n = owt::parse_int_flag("--threads", text, 0, 1 << 30);
    int c = owt::clamp_threads(n, nullptr);
    if (c < 0 || c > owt::max_threads()) std::abort();
  } catch (const owt::UsageError& e) {
    if (std::string(e.what()).size() > 400) std::abort();
  }
  return 0;
}
