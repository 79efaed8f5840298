// libFuzzer target: image header checks and decode (PNG/JPEG bytes as embedded in a GLB), under a
// 64 MiB memory budget: a header claiming more must be refused before any pixel is allocated.
#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/limits.hpp>

#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  owt::set_memory_budget_bytes(64.0 * 1024 * 1024);
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    owt::Image img = owt::read_image_from_memory(bytes, "fuzz.img");
    // A decoded image stays within half the budget and matches its size.
    if (img.pixels.size() != std::size_t(img.width) * img.height * img.channels ||
        double(img.pixels.size()) > 32.0 * 1024 * 1024)
      std::abort();
  } catch (const owt::InputError&) {
  }
  return 0;
}
