#include "io/image_io.h"

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>

#include "core/atomic_file.h"
#include "core/error.h"

// Static, so these symbols can never clash with another copy of stb linked beside the library
// (tools/ and tests/ build their own).
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_ONLY_JPEG
#define STBI_ONLY_TGA
#define STBI_ONLY_BMP
#define STBI_NO_STDIO
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#include <stb_image.h>
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace polytile {
namespace {

namespace fs = std::filesystem;

// File names go into one-line messages, so control characters are escaped.
std::string printableName(const fs::path& path) {
  const std::string raw = path.filename().empty() ? path.string() : path.filename().string();
  std::string out;
  for (const char c : raw) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[(static_cast<unsigned char>(c) >> 4) & 15];
      out += kHex[static_cast<unsigned char>(c) & 15];
    } else {
      out += c;
    }
  }
  return out;
}

std::string readWholeFile(const fs::path& path, const std::string& what, uint64_t max_bytes) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (status.type() == fs::file_type::not_found)
    throw Error(what + ": cannot open: the file does not exist");
  if (ec) throw Error(what + ": cannot open: " + ec.message());
  if (!fs::is_regular_file(status)) throw Error(what + ": cannot open: not a regular file");
  const uint64_t size = fs::file_size(path, ec);
  if (ec) throw Error(what + ": cannot read: " + ec.message());
  if (size == 0) throw Error(what + ": the file is empty");
  if (size > max_bytes)
    throw Error(what + ": the file is " + std::to_string(size) + " bytes, more than the limit of " +
                std::to_string(max_bytes) + " bytes for an image");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(what + ": cannot open: " + std::strerror(errno));
  std::string bytes(static_cast<size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<uint64_t>(in.gcount()) != size)
    throw Error(what + ": cannot read the whole file (" + std::to_string(in.gcount()) + " of " +
                std::to_string(size) + " bytes)");
  return bytes;
}

uint32_t readBe32(const unsigned char* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

uint32_t readLe32(const unsigned char* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

// What the first bytes say, before stb looks: lets a damaged PNG/JPEG/BMP be reported as
// corrupt rather than as "not an image", and a 0-pixel header as such (stb only says
// "corrupt" for those). TGA has no signature, so it is left to stb.
struct Sniffed {
  bool has_signature = false;
  bool has_size = false;
  int64_t width = 0;
  int64_t height = 0;
};

Sniffed sniff(const std::string& bytes) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  Sniffed s;
  static constexpr unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n >= 8 && std::memcmp(p, kPng, 8) == 0) {
    s.has_signature = true;
    if (n >= 24 && std::memcmp(p + 12, "IHDR", 4) == 0) {
      s.has_size = true;
      s.width = readBe32(p + 16);
      s.height = readBe32(p + 20);
    }
  } else if (n >= 3 && p[0] == 0xff && p[1] == 0xd8 && p[2] == 0xff) {
    s.has_signature = true;
  } else if (n >= 2 && p[0] == 'B' && p[1] == 'M') {
    s.has_signature = true;
    if (n >= 26) {
      s.has_size = true;
      s.width = int32_t(readLe32(p + 18));
      const int32_t height = int32_t(readLe32(p + 22));  // negative: stored top-down
      s.height = height < 0 ? -int64_t(height) : height;
    }
  }
  return s;
}

std::string sizeText(int64_t width, int64_t height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

struct StbFree {
  void operator()(void* data) const { stbi_image_free(data); }
};

void appendBytes(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data),
                                             static_cast<size_t>(size));
}

}  // namespace

Image loadImage(const std::filesystem::path& path, const ImageLoadOptions& options) {
  const std::string what = printableName(path);
  // Compressed data is never larger than a few bytes per pixel plus headers and metadata;
  // stb takes an int length.
  const uint64_t pixel_bytes_limit =
      options.max_pixels > (uint64_t(INT_MAX) >> 3) ? uint64_t(INT_MAX) : options.max_pixels * 8;
  const uint64_t max_bytes = std::min<uint64_t>(INT_MAX, pixel_bytes_limit + (16u << 20));
  const std::string bytes = readWholeFile(path, what, max_bytes);
  const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int length = static_cast<int>(bytes.size());

  const Sniffed sniffed = sniff(bytes);
  if (sniffed.has_size && (sniffed.width <= 0 || sniffed.height <= 0))
    throw Error(what + ": the image is " + sizeText(sniffed.width, sniffed.height) + " pixels");

  // Refuse absurd sizes from the header before stb does with a vaguer message.
  if (sniffed.has_size && uint64_t(sniffed.width) * uint64_t(sniffed.height) > options.max_pixels)
    throw Error(what + ": the image is " + sizeText(sniffed.width, sniffed.height) +
                " pixels, more than the limit of " + std::to_string(options.max_pixels) + " pixels");

  int width = 0, height = 0, channels = 0;
  if (!stbi_info_from_memory(data, length, &width, &height, &channels)) {
    if (sniffed.has_signature)
      throw Error(what + ": the image is truncated or corrupt: " + stbi_failure_reason());
    throw Error(what + ": not a PNG, JPEG, TGA or BMP image");
  }
  height = std::abs(height);  // stb reports a top-down BMP's height as stored: negative
  if (width <= 0 || height <= 0)
    throw Error(what + ": the image is " + sizeText(width, height) + " pixels");
  const uint64_t pixels = uint64_t(width) * uint64_t(height);
  if (pixels > options.max_pixels)
    throw Error(what + ": the image is " + sizeText(width, height) + " pixels, more than the " +
                "limit of " + std::to_string(options.max_pixels) + " pixels");

  Image image;
  image.width = width;
  image.height = height;
  image.rgba.resize(pixels * 4);
  int decoded_width = 0, decoded_height = 0, decoded_channels = 0;
  if (stbi_is_16_bit_from_memory(data, length)) {
    std::unique_ptr<stbi_us, StbFree> decoded(stbi_load_16_from_memory(
        data, length, &decoded_width, &decoded_height, &decoded_channels, 4));
    if (!decoded)
      throw Error(what + ": the image is truncated or corrupt: " + stbi_failure_reason());
    if (decoded_width != width || decoded_height != height)
      throw Error(what + ": the image is corrupt: its size changed while decoding");
    for (size_t k = 0; k < image.rgba.size(); ++k)
      image.rgba[k] = static_cast<uint8_t>((uint32_t(decoded.get()[k]) * 255 + 32767) / 65535);
  } else {
    std::unique_ptr<stbi_uc, StbFree> decoded(
        stbi_load_from_memory(data, length, &decoded_width, &decoded_height, &decoded_channels, 4));
    if (!decoded)
      throw Error(what + ": the image is truncated or corrupt: " + stbi_failure_reason());
    if (decoded_width != width || decoded_height != height)
      throw Error(what + ": the image is corrupt: its size changed while decoding");
    std::memcpy(image.rgba.data(), decoded.get(), image.rgba.size());
  }
  return image;
}

void writePng(const std::filesystem::path& path, const Image& image) {
  const std::string what = printableName(path);
  if (image.width <= 0 || image.height <= 0)
    throw Error("cannot write " + what + ": the image is " + sizeText(image.width, image.height) +
                " pixels");
  if (image.width > INT_MAX / 4 ||
      image.rgba.size() != uint64_t(image.width) * uint64_t(image.height) * 4)
    throw Error("cannot write " + what + ": the image data holds " +
                std::to_string(image.rgba.size()) + " bytes, not " +
                sizeText(image.width, image.height) + " RGBA pixels");
  std::string encoded;
  if (!stbi_write_png_to_func(appendBytes, &encoded, image.width, image.height, 4,
                              image.rgba.data(), image.width * 4))
    throw Error("cannot write " + what + ": PNG encoding failed (out of memory?)");
  writeFileAtomically(path, encoded);
}

}  // namespace polytile
