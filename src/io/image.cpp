// Image decode/encode through OpenImageIO (8-bit RGB/RGBA).
#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/output.hpp>
#include <owt/soup.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <memory>
#include <stdexcept>

namespace owt {

namespace {
Image decode(std::unique_ptr<OIIO::ImageInput> in, const std::string& name) {
  if (!in) throw InputError(name, "not a readable image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.width > 65536 || spec.height > 65536)
    throw InputError(name, "image has invalid dimensions");
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels >= 4 ? 4 : 3;
  img.pixels.resize(std::size_t(img.width) * img.height * img.channels);
  // Read the first min(channels, nchannels) channels; grey images are expanded below.
  const int read_channels = std::min(spec.nchannels, img.channels);
  std::vector<uint8_t> tmp(std::size_t(img.width) * img.height * read_channels);
  if (!in->read_image(0, 0, 0, read_channels, OIIO::TypeDesc::UINT8, tmp.data()))
    throw InputError(name, "corrupt image data: " + in->geterror());
  in->close();
  const std::size_t n = std::size_t(img.width) * img.height;
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < img.channels; ++c)
      img.pixels[i * img.channels + c] = tmp[i * read_channels + std::min(c, read_channels - 1)];
  if (read_channels < img.channels && img.channels == 4)
    for (std::size_t i = 0; i < n; ++i) img.pixels[i * 4 + 3] = 255;
  return img;
}
}  // namespace

Image read_image(const std::string& path) { return decode(OIIO::ImageInput::open(path), path); }

Image read_image_from_memory(const std::string& bytes, const std::string& name) {
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  // Pick the format from the magic bytes; OIIO needs a name with the right extension.
  std::string ext = (bytes.size() >= 4 && static_cast<unsigned char>(bytes[0]) == 0x89 && bytes[1] == 'P') ? "x.png"
                                                                                                           : "x.jpg";
  return decode(OIIO::ImageInput::open(ext, nullptr, &reader), name);
}

Image load_material_texture(const Material& m) {
  if (m.texture_data) return read_image_from_memory(*m.texture_data, m.texture_path);
  if (m.texture_path.empty()) return {};
  return read_image(m.texture_path);
}

std::string probe_image(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::string e = OIIO::geterror();
    return e.empty() ? "not a readable image" : e;
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0) return "image has invalid dimensions";
  return {};
}

void write_image(const std::string& path, const Image& image) {
  if (image.empty() || image.width <= 0 || image.height <= 0) throw std::invalid_argument("write_image: empty image");
  write_atomically(path, [&](const std::string& tmp) {
    auto out = OIIO::ImageOutput::create(tmp);
    if (!out) throw std::runtime_error(path + ": cannot create image writer: " + OIIO::geterror());
    OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::UINT8);
    spec.attribute("CompressionQuality", 92);  // JPEG
    // PNG: zlib level 3 and the single SUB row filter instead of level 6 with adaptive filters:
    // a 4096^2 atlas page encodes about twice as fast, for files about 20 % larger.
    spec.attribute("png:compressionLevel", 3);
    spec.attribute("png:filter", 16);  // PNG_FILTER_SUB
    if (!out->open(tmp, spec) || !out->write_image(OIIO::TypeDesc::UINT8, image.pixels.data()) || !out->close())
      throw std::runtime_error(path + ": cannot write image: " + out->geterror());
  });
}

}  // namespace owt
