// Image decode/encode through OpenImageIO (8-bit RGB/RGBA).
#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/output.hpp>
#include <owt/soup.hpp>

#include <owt/io.hpp>
#include <owt/limits.hpp>
#include <owt/log.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <memory>
#include <stdexcept>

namespace owt {

namespace {

// Decoding needs the pixels and, for a channel count change, a second buffer of the same size.
double decode_cost(const OIIO::ImageSpec& spec) {
  const int channels = spec.nchannels >= 4 ? 4 : 3;
  const int read_channels = std::min(spec.nchannels, channels);
  const double px = double(spec.width) * double(spec.height);
  return px * channels + (read_channels == channels ? 0.0 : px * read_channels);
}

// Refuses an image whose header is invalid or whose decode would not fit the memory budget,
// before any pixel is read (a small file can claim 65500 x 65500 pixels).
void check_header(const OIIO::ImageSpec& spec, const std::string& name) {
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.width > 65536 || spec.height > 65536 ||
      spec.nchannels > 64)
    throw InputError(name, "image has invalid dimensions");
  const double cost = decode_cost(spec), cap = 0.5 * memory_budget_bytes();
  if (cost > cap)
    throw InputError(name, "image of " + std::to_string(spec.width) + " x " + std::to_string(spec.height) +
                               " pixels needs " + format_bytes(cost) + " to decode, more than half the memory budget of " +
                               format_bytes(memory_budget_bytes()) + " (--max-memory)");
}

// The encoded stream ends where its format says it must (JPEG EOI marker, PNG IEND chunk);
// trailing padding is allowed. An empty string when it does, else a warning text.
std::string truncation_warning(const std::string& tail) {
  std::size_t n = tail.size();
  while (n > 0 && (tail[n - 1] == '\0' || tail[n - 1] == '\n' || tail[n - 1] == '\r' || tail[n - 1] == ' ')) --n;
  const std::string t = tail.substr(0, n);
  if (t.find("IEND") != std::string::npos) return {};
  if (t.size() >= 2 && static_cast<unsigned char>(t[t.size() - 2]) == 0xFF &&
      static_cast<unsigned char>(t[t.size() - 1]) == 0xD9)
    return {};
  return "image data is truncated (no end marker); the missing part decodes as grey";
}

bool is_png(const std::string& head) {
  return head.size() >= 4 && static_cast<unsigned char>(head[0]) == 0x89 && head[1] == 'P' && head[2] == 'N' &&
         head[3] == 'G';
}
bool is_jpeg(const std::string& head) {
  return head.size() >= 2 && static_cast<unsigned char>(head[0]) == 0xFF && static_cast<unsigned char>(head[1]) == 0xD8;
}

// Walks a PNG's chunk stream (8-byte signature, then length/type/data/CRC chunks) from its
// chunk headers alone and returns a problem text when a chunk runs past the end of the data, or
// empty when every chunk is complete. libpng reports such a read past the end by longjmp-ing out
// of OpenImageIO's read callback, which leaks the callback's error string, so a truncated PNG is
// refused here instead, as is a stream that ends after a complete chunk but before IEND (libpng
// then reads past the end for the next chunk or the rest of the pixel data).
// read_at(offset, n) returns up to n bytes at offset.
std::string ascii_tag(std::string t) {
  for (char& c : t)
    if (c < 0x20 || c > 0x7e) c = '?';
  return t;
}

template <class ReadAt>
std::string png_chunk_problem(std::uint64_t size, ReadAt read_at) {
  std::uint64_t pos = 8;
  while (pos < size) {
    if (size - pos < 12)
      return "PNG is truncated: " + std::to_string(size - pos) + " bytes at byte " + std::to_string(pos) +
             " are too few for a chunk";
    const std::string h = read_at(pos, 8);
    if (h.size() < 8) return "PNG is truncated at byte " + std::to_string(pos);
    const std::uint64_t len = (std::uint64_t(static_cast<unsigned char>(h[0])) << 24) |
                              (std::uint64_t(static_cast<unsigned char>(h[1])) << 16) |
                              (std::uint64_t(static_cast<unsigned char>(h[2])) << 8) |
                              std::uint64_t(static_cast<unsigned char>(h[3]));
    const std::string type = h.substr(4, 4);
    if (len > size - pos - 12)
      return "PNG is truncated: chunk '" + ascii_tag(type) + "' at byte " + std::to_string(pos) + " needs " +
             std::to_string(len + 12) + " bytes, " + std::to_string(size - pos) + " are left";
    pos += len + 12;
    if (type == "IEND") return {};
  }
  return "PNG is truncated: no IEND chunk in its " + std::to_string(size) + " bytes";
}

Image decode(std::unique_ptr<OIIO::ImageInput> in, const std::string& name, const std::string& head,
             const std::string& tail) {
  if (!in) throw InputError(name, "not a readable image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  check_header(spec, name);
  if (is_png(head) || is_jpeg(head)) {
    std::string w = truncation_warning(tail);
    if (!w.empty()) log_warning(name + ": " + w);
  }
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels >= 4 ? 4 : 3;
  img.pixels.resize(std::size_t(img.width) * img.height * img.channels);
  // Read the first min(channels, nchannels) channels; grey images are expanded below.
  const int read_channels = std::min(spec.nchannels, img.channels);
  if (read_channels == img.channels) {
    if (!in->read_image(0, 0, 0, read_channels, OIIO::TypeDesc::UINT8, img.pixels.data()))
      throw InputError(name, "corrupt image data: " + in->geterror());
    in->close();
    return img;
  }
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

// The first and last bytes of a file (for the format and truncation checks).
void head_and_tail(const std::string& path, std::string& head, std::string& tail) {
  std::ifstream f(path, std::ios::binary);
  head.assign(8, '\0');
  f.read(&head[0], 8);
  head.resize(std::size_t(std::max<std::streamsize>(0, f.gcount())));
  f.clear();
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  const std::streamoff k = std::min<std::streamoff>(size, 64);
  f.seekg(size - k);
  tail.assign(std::size_t(k), '\0');
  f.read(&tail[0], k);
}

std::unique_ptr<OIIO::ImageInput> open_file(const std::string& path) {
  check_input_file(path);  // regular file within the size cap (not /dev/zero behind a .jpg)
  std::ifstream f(path, std::ios::binary);
  std::string head(8, '\0');
  f.read(&head[0], 8);
  head.resize(std::size_t(std::max<std::streamsize>(0, f.gcount())));
  if (is_png(head)) {
    f.clear();
    f.seekg(0, std::ios::end);
    const auto size = std::uint64_t(std::max<std::streamoff>(0, f.tellg()));
    const std::string problem = png_chunk_problem(size, [&](std::uint64_t at, std::size_t n) {
      std::string b(n, '\0');
      f.clear();
      f.seekg(std::streamoff(at));
      f.read(&b[0], std::streamsize(n));
      b.resize(std::size_t(std::max<std::streamsize>(0, f.gcount())));
      return b;
    });
    if (!problem.empty()) throw InputError(path, problem);
  }
  return OIIO::ImageInput::open(path);
}

std::unique_ptr<OIIO::ImageInput> open_memory(const std::string& bytes, const std::string& name,
                                              OIIO::Filesystem::IOMemReader& reader) {
  // Pick the format from the magic bytes; OIIO needs a name with the right extension.
  const bool png = is_png(bytes.substr(0, 8));
  if (png) {
    const std::string problem = png_chunk_problem(
        bytes.size(), [&](std::uint64_t at, std::size_t n) { return bytes.substr(std::size_t(at), n); });
    if (!problem.empty()) throw InputError(name, problem);
  }
  return OIIO::ImageInput::open(png ? "x.png" : "x.jpg", nullptr, &reader);
}

}  // namespace

Image read_image(const std::string& path) {
  auto in = open_file(path);
  std::string head, tail;
  head_and_tail(path, head, tail);
  return decode(std::move(in), path, head, tail);
}

Image read_image_from_memory(const std::string& bytes, const std::string& name) {
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  auto in = open_memory(bytes, name, reader);
  return decode(std::move(in), name, bytes.substr(0, 8), bytes.size() > 64 ? bytes.substr(bytes.size() - 64) : bytes);
}

Image load_material_texture(const Material& m) {
  if (m.texture_data) return read_image_from_memory(*m.texture_data, m.texture_path);
  if (m.texture_path.empty()) return {};
  return read_image(m.texture_path);
}

double material_texture_decode_bytes(const Material& m) {
  std::unique_ptr<OIIO::ImageInput> in;
  std::unique_ptr<OIIO::Filesystem::IOMemReader> reader;
  const std::string name = m.texture_path;
  if (m.texture_data) {
    reader = std::make_unique<OIIO::Filesystem::IOMemReader>(m.texture_data->data(), m.texture_data->size());
    in = open_memory(*m.texture_data, name, *reader);
  } else if (!m.texture_path.empty()) {
    in = open_file(m.texture_path);
  } else {
    return 0;
  }
  if (!in) throw InputError(name, "not a readable image: " + OIIO::geterror());
  check_header(in->spec(), name);
  const double px = double(in->spec().width) * double(in->spec().height);
  return px * (in->spec().nchannels >= 4 ? 4 : 3);
}

std::string probe_image(const std::string& path) {
  std::unique_ptr<OIIO::ImageInput> in;
  try {
    in = open_file(path);
  } catch (const InputError& e) {
    return e.problem();
  }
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
