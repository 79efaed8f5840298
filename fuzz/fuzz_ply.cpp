// libFuzzer target: PLY parser (ascii and binary).
#include <owt/error.hpp>
#include <owt/io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    std::vector<std::string> warnings;
    owt::PlyMesh m = owt::parse_ply({reinterpret_cast<const char*>(data), size}, "fuzz.ply",
                                    "/nonexistent-owt-fuzz-root", &warnings, false);
    for (const owt::Tri& t : m.soup.triangles)
      for (uint32_t v : t)
        if (v >= m.soup.positions.size()) __builtin_trap();
  } catch (const owt::InputError&) {
  }
  return 0;
}
