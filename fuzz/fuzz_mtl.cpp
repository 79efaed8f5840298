// libFuzzer target: MTL parser.
#include <owt/error.hpp>
#include <owt/io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    std::vector<std::string> warnings;
    owt::parse_mtl({reinterpret_cast<const char*>(data), size}, "fuzz.mtl", "/nonexistent-owt-fuzz-root",
                   "/nonexistent-owt-fuzz-root", &warnings, false);
  } catch (const owt::InputError&) {
  }
  return 0;
}
