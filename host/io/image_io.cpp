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

#include <zlib.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "io/file_bytes.h"

namespace {
// PNG's deflate stream through zlib instead of stb's own compressor: about twice as fast on
// rendered images and a third smaller. stb_image_write frees the result with free(); null on
// failure, which it reports as a failed write.
unsigned char* zlibCompress(unsigned char* data, int length, int* out_length, int /*quality*/) {
  uLongf bound = compressBound(uLong(length));
  auto* out = static_cast<unsigned char*>(std::malloc(bound));
  if (!out) return nullptr;
  if (compress2(out, &bound, data, uLong(length), Z_DEFAULT_COMPRESSION) != Z_OK) {
    std::free(out);
    return nullptr;
  }
  *out_length = int(bound);
  return out;
}
}  // namespace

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
#define STBIW_ZLIB_COMPRESS zlibCompress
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
  std::string bytes = readFileBytes(path, what, max_bytes, " for an image");
  if (bytes.empty()) throw Error(what + ": the file is empty");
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
  bool png = false;
  bool maybe_jpeg = false;  // stb takes any file starting 0xFF (fill bytes), then SOI, as JPEG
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
    s.png = true;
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
  s.maybe_jpeg = n >= 1 && p[0] == 0xff;
  return s;
}

// stb_image 2.27 (Debian 12) builds a JPEG Huffman table without checking that its 16 code
// counts sum to at most 256, and writes past the table when they do (fixed upstream in 2.28).
// Every DHT segment stb would read is checked first, walking the markers as stb does.
bool jpegHuffmanTablesFit(const std::string& bytes) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  auto at = [&](size_t index) -> unsigned { return index < n ? p[index] : 0; };  // as stb reads
  size_t i = 0;
  while (i + 1 < n) {
    const unsigned marker = p[i + 1];
    // Entropy-coded data, stuffed 0xFF00, fill bytes, and markers without a length (SOI too).
    if (p[i] != 0xff || marker == 0xff) {
      ++i;
      continue;
    }
    if (marker == 0x00 || marker == 0x01 || (marker >= 0xd0 && marker <= 0xd9)) {
      i += 2;
      continue;
    }
    const int64_t length = int64_t(at(i + 2) << 8 | at(i + 3));
    if (marker == 0xc4) {
      int64_t left = length - 2;
      size_t table = i + 4;
      while (left > 0) {
        unsigned codes = 0;
        for (size_t k = 1; k <= 16; ++k) codes += at(table + k);
        if (codes > 256) return false;
        left -= 17 + int64_t(codes);
        table += 17 + codes;
      }
      if (left != 0) return true;  // stb refuses the segment after reading it
    }
    i += 2 + size_t(length);
  }
  return true;
}

// stb_image allocates each IDAT chunk's declared length (up to 2 GiB) before reading it, so a
// PNG is first walked chunk by chunk: every chunk must lie inside the file.
bool pngChunksFit(const std::string& bytes) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t offset = 8;
  while (offset + 8 <= bytes.size()) {
    const uint64_t length = readBe32(p + offset);
    if (offset + 12 + length > bytes.size()) return false;
    if (std::memcmp(p + offset + 4, "IEND", 4) == 0) return true;
    offset += 12 + size_t(length);
  }
  return true;  // no IEND: stb reports that itself
}

// stb reads zeros past the end of a file instead of failing (BMP and TGA pixels, for one), so
// it reads through callbacks that note when it asked for bytes that are not there. stb refills
// its 128-byte buffer with short reads near the end; any other short read, or a refill that
// finds nothing (stb refills only when it needs the next byte), means a truncated file.
struct BoundedReader {
  const std::string& bytes;
  size_t position = 0;
  bool read_past_end = false;

  stbi_io_callbacks callbacks() const {
    stbi_io_callbacks io;
    io.read = [](void* user, char* out, int size) {
      auto& self = *static_cast<BoundedReader*>(user);
      const size_t count = std::min(size_t(size), self.bytes.size() - self.position);
      if (count < size_t(size) && (count == 0 || size != 128)) self.read_past_end = true;
      std::memcpy(out, self.bytes.data() + self.position, count);
      self.position += count;
      return int(count);
    };
    io.skip = [](void* user, int count) {
      auto& self = *static_cast<BoundedReader*>(user);
      const int64_t target = int64_t(self.position) + count;
      self.position = size_t(std::clamp<int64_t>(target, 0, int64_t(self.bytes.size())));
    };
    io.eof = [](void* user) {
      const auto& self = *static_cast<const BoundedReader*>(user);
      return int(self.position >= self.bytes.size());
    };
    return io;
  }
};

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
  if (sniffed.png && !pngChunksFit(bytes))
    throw Error(what +
                ": the image is truncated or corrupt: a PNG chunk runs past the end of the file");
  if (sniffed.maybe_jpeg && !jpegHuffmanTablesFit(bytes))
    throw Error(
        what + ": the image is truncated or corrupt: a JPEG Huffman table has more than 256 codes");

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
  int decoded_width = 0, decoded_height = 0, decoded_channels = 0;
  BoundedReader reader{bytes};
  const stbi_io_callbacks io = reader.callbacks();
  auto checkDecoded = [&](const void* decoded) {
    if (!decoded)
      throw Error(what + ": the image is truncated or corrupt: " + stbi_failure_reason());
    if (reader.read_past_end)
      throw Error(what + ": the image is truncated or corrupt: the file ends inside the pixels");
    if (decoded_width != width || decoded_height != height)
      throw Error(what + ": the image is corrupt: its size changed while decoding");
    image.rgba.resize(pixels * 4);  // only now: the header alone may declare max_pixels
  };
  if (stbi_is_16_bit_from_memory(data, length)) {
    std::unique_ptr<stbi_us, StbFree> decoded(stbi_load_16_from_callbacks(
        &io, &reader, &decoded_width, &decoded_height, &decoded_channels, 4));
    checkDecoded(decoded.get());
    for (size_t k = 0; k < image.rgba.size(); ++k)
      image.rgba[k] = static_cast<uint8_t>((uint32_t(decoded.get()[k]) * 255 + 32767) / 65535);
  } else {
    std::unique_ptr<stbi_uc, StbFree> decoded(stbi_load_from_callbacks(
        &io, &reader, &decoded_width, &decoded_height, &decoded_channels, 4));
    checkDecoded(decoded.get());
    std::memcpy(image.rgba.data(), decoded.get(), image.rgba.size());
  }
  return image;
}

void writePng(const std::filesystem::path& path, const Image& image) {
  const std::vector<uint8_t> encoded = encodePng(image, printableName(path));
  writeFileAtomically(path, std::string(encoded.begin(), encoded.end()));
}

std::vector<uint8_t> encodePng(const Image& image, const std::string& what) {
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
  return std::vector<uint8_t>(encoded.begin(), encoded.end());
}

}  // namespace polytile
