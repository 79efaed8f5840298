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

/// Decodes an image file to 8-bit RGB (or RGBA when it has alpha). Throws InputError.
Image read_image(const std::string& path);
/// Decodes encoded image bytes (PNG/JPEG); `name` is used in errors.
Image read_image_from_memory(const std::string& bytes, const std::string& name);
/// The material's texture, from its file or embedded bytes; empty Image when untextured.
/// Throws InputError when it cannot be decoded.
struct Material;
Image load_material_texture(const Material& m);
/// Opens only the header; returns an empty string when readable, else the problem.
std::string probe_image(const std::string& path);
/// Writes PNG/JPEG by extension, atomically (temporary name, then rename). Throws std::runtime_error.
void write_image(const std::string& path, const Image& image);

}  // namespace owt
