// libFuzzer target: one .3mxb node file from memory (container, JSON header, OpenCTM geometry of
// the leaves through libopenctm, embedded texture checks).
#include "io/threemx.hpp"

#include <owt/error.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    owt::threemx::NodeFile nf = owt::threemx::parse_3mxb(bytes, "fuzz.3mxb");
    std::vector<std::string> warnings;
    owt::TriangleSoup s = owt::threemx::read_leaves(nf, bytes, "fuzz.3mxb", &warnings);
    for (const owt::Tri& t : s.triangles)
      for (uint32_t v : t)
        if (v >= s.positions.size()) __builtin_trap();
    if (s.has_uvs() && s.corner_uvs.size() != 3 * s.triangles.size()) __builtin_trap();
  } catch (const owt::InputError&) {
  }
  return 0;
}
