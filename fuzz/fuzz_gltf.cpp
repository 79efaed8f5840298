// libFuzzer target: glTF/GLB reader (through a temporary file, as the reader takes a path).
#include <owt/error.hpp>
#include <owt/io.hpp>

#include <cstdio>
#include <string>
#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/owt-fuzz-gltf-XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  const bool binary = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  const std::string path = dir + (binary ? "/in.glb" : "/in.gltf");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    std::vector<std::string> warnings;
    owt::TriangleSoup s = owt::read_gltf(path, &warnings);
    for (const owt::Tri& t : s.triangles)
      for (uint32_t v : t)
        if (v >= s.positions.size()) __builtin_trap();
  } catch (const owt::InputError&) {
  }
  return 0;
}
