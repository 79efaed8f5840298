// libFuzzer target: OBJ parser. Any input must give a soup or an owt::InputError, never a crash.
#include <owt/error.hpp>
#include <owt/io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  owt::ObjParseOptions opt;
  opt.check_textures = false;
  opt.root_dir = "/nonexistent-owt-fuzz-root";
  try {
    std::vector<std::string> warnings;
    owt::TriangleSoup s = owt::parse_obj({reinterpret_cast<const char*>(data), size}, "fuzz.obj",
                                         "/nonexistent-owt-fuzz-root", &warnings, opt);
    for (const owt::Tri& t : s.triangles)
      for (uint32_t v : t)
        if (v >= s.positions.size()) __builtin_trap();  // the parser must validate indices
  } catch (const owt::InputError&) {
  }
  return 0;
}
