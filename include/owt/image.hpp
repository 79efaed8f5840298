#pragma once
/// 8-bit RGB(A) images through OpenImageIO.
#include <cstdint>
#include <string>
#include <vector>

namespace owt {

struct Image {
  int width = 0, height = 0, channels = 0;  ///< channels: 3 (RGB) or 4 (RGBA)
  std::vector<uint8_t> pixels;              ///< row-major, top row first
  bool empty() const { return pixels.empty(); }
  uint8_t* at(int x, int y) { return pixels.data() + (std::size_t(y) * width + x) * channels; }
  const uint8_t* at(int x, int y) const { return pixels.data() + (std::size_t(y) * width + x) * channels; }
};

/// Decodes an image file to 8-bit RGB (or RGBA when it has alpha). Throws InputError naming the
/// file when it is not a regular file, cannot be decoded, or when its header claims a size whose
/// decode needs more than half the memory budget (owt::memory_budget_bytes, `--max-memory`):
/// the header is checked before any pixel memory is allocated, so a small file claiming
/// 65500 x 65500 pixels is refused, not decoded. A PNG that ends before its IEND chunk is
/// refused ("PNG is truncated ..."); a JPEG without its end marker is decoded with a logged
/// warning (the missing part decodes as grey).
Image read_image(const std::string& path);
/// Decodes encoded image bytes (PNG/JPEG, e.g. embedded in a GLB) with the same checks;
/// `name` is used in errors.
Image read_image_from_memory(const std::string& bytes, const std::string& name);
/// The material's texture, from its file or embedded bytes; empty Image when untextured.
/// Throws InputError when it cannot be decoded.
struct Material;
Image load_material_texture(const Material& m);
/// Bytes the material's texture takes once decoded (width x height x 3 or 4), from its header
/// only; 0 when untextured. Throws InputError like read_image for a bad or oversized header.
double material_texture_decode_bytes(const Material& m);
/// Opens only the header; returns an empty string when readable, else the problem.
std::string probe_image(const std::string& path);
/// Writes PNG/JPEG by extension, atomically (temporary name, then rename). Throws std::runtime_error.
void write_image(const std::string& path, const Image& image);

}  // namespace owt
