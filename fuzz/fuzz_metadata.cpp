// libFuzzer target: metadata.xml parser.
#include <owt/error.hpp>
#include <owt/io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    owt::parse_metadata_xml({reinterpret_cast<const char*>(data), size}, "metadata.xml");
  } catch (const owt::InputError&) {
  }
  return 0;
}
