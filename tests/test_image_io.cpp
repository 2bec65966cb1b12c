// Image input: the shared textures, every channel layout and bit depth stb reads, TGA/BMP/JPEG,
// and bad files (each a one-line polytile::Error naming the file). PNG output round-trips.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/image_io.h"
#include "support/test_support.h"

// Static, so these symbols can never clash with another copy of stb in the library.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace polytile {
namespace {

namespace fs = std::filesystem;

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  ASSERT_TRUE(out) << path;
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

template <class F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// ---- a minimal PNG writer for what stb_image_write cannot make: 16-bit and odd headers ----

uint32_t crc32(const std::string& bytes) {
  uint32_t crc = 0xffffffffu;
  for (const char c : bytes) {
    crc ^= uint8_t(c);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xffffffffu;
}

uint32_t adler32(const std::string& bytes) {
  uint32_t a = 1, b = 0;
  for (const char c : bytes) {
    a = (a + uint8_t(c)) % 65521;
    b = (b + a) % 65521;
  }
  return (b << 16) | a;
}

void appendBe32(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out += char((v >> shift) & 0xff);
}

void appendChunk(std::string& png, const std::string& type, const std::string& data) {
  appendBe32(png, uint32_t(data.size()));
  const std::string body = type + data;
  png += body;
  appendBe32(png, crc32(body));
}

// zlib stream of stored (uncompressed) deflate blocks.
std::string zlibStored(const std::string& raw) {
  std::string out = "\x78\x01";
  size_t at = 0;
  do {
    const size_t length = std::min<size_t>(raw.size() - at, 65535);
    const bool last = at + length == raw.size();
    out += char(last ? 1 : 0);
    out += char(length & 0xff);
    out += char(length >> 8);
    out += char(~length & 0xff);
    out += char((~length >> 8) & 0xff);
    out += raw.substr(at, length);
    at += length;
  } while (at < raw.size());
  appendBe32(out, adler32(raw));
  return out;
}

// A PNG of `width` x `height` with `channels` 16-bit samples per pixel (colour type from the
// channel count), samples[k] in row-major order, filter 0 on every row.
std::string png16(uint32_t width, uint32_t height, int channels,
                  const std::vector<uint16_t>& samples) {
  static const int kColourType[5] = {0, 0, 4, 2, 6};
  std::string ihdr;
  appendBe32(ihdr, width);
  appendBe32(ihdr, height);
  ihdr += char(16);
  ihdr += char(kColourType[channels]);
  ihdr += std::string(3, '\0');
  std::string raw;
  for (uint32_t row = 0; row < height; ++row) {
    raw += '\0';
    for (uint32_t k = 0; k < width * uint32_t(channels); ++k) {
      const uint16_t v = samples[size_t(row) * width * channels + k];
      raw += char(v >> 8);
      raw += char(v & 0xff);
    }
  }
  std::string png = "\x89PNG\r\n\x1a\n";
  appendChunk(png, "IHDR", ihdr);
  appendChunk(png, "IDAT", zlibStored(raw));
  appendChunk(png, "IEND", "");
  return png;
}

void appendBytes(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data), size_t(size));
}

// Deterministic test pixels with `channels` channels.
std::vector<uint8_t> pattern(int width, int height, int channels) {
  std::vector<uint8_t> pixels(size_t(width) * height * channels);
  for (size_t k = 0; k < pixels.size(); ++k) pixels[k] = uint8_t((k * 37 + k / 7) & 0xff);
  return pixels;
}

// What loadImage should return for `channels`-channel 8-bit pixels.
std::vector<uint8_t> expandToRgba(const std::vector<uint8_t>& pixels, int channels) {
  std::vector<uint8_t> rgba;
  for (size_t p = 0; p < pixels.size() / channels; ++p) {
    const uint8_t* v = &pixels[p * channels];
    if (channels <= 2)
      rgba.insert(rgba.end(), {v[0], v[0], v[0]});
    else
      rgba.insert(rgba.end(), {v[0], v[1], v[2]});
    rgba.push_back(channels == 2 ? v[1] : channels == 4 ? v[3] : 255);
  }
  return rgba;
}

TEST(ImageIo, LoadsTheSharedTexturesAtTheirSizes) {
  struct Expected {
    const char* name;
    int width, height;
  };
  for (const Expected& e :
       {Expected{"gimp-brick.png", 96, 96}, Expected{"gimp-stone33.png", 156, 156},
        Expected{"gimp-walnut.png", 128, 128}, Expected{"gimp-burlap.png", 96, 96},
        Expected{"gimp-rock.png", 127, 80}, Expected{"gimp-crinklepaper.png", 128, 128},
        // The README's 535x534 is the EXIF tag, left over from the
        // original; the JPEG frame itself is 300x300.
        Expected{"unsplash-water.jpg", 300, 300}}) {
    const Image image = loadImage(test::sharedAsset(std::string("textures/") + e.name));
    EXPECT_EQ(image.width, e.width) << e.name;
    EXPECT_EQ(image.height, e.height) << e.name;
    ASSERT_EQ(image.rgba.size(), size_t(e.width) * e.height * 4) << e.name;
    // Real textures are not flat.
    int distinct_red = 0;
    std::vector<bool> seen(256);
    for (size_t p = 0; p < image.rgba.size(); p += 4)
      if (!seen[image.rgba[p]]) seen[image.rgba[p]] = true, ++distinct_red;
    EXPECT_GT(distinct_red, 16) << e.name;
  }
}

TEST(ImageIo, ReadsEightBitPngInEveryChannelLayout) {
  const fs::path dir = test::scratchDir("image_io_png8");
  const int width = 7, height = 5;  // odd sizes catch row-stride mistakes
  for (int channels = 1; channels <= 4; ++channels) {
    const std::vector<uint8_t> pixels = pattern(width, height, channels);
    std::string png;
    ASSERT_TRUE(stbi_write_png_to_func(appendBytes, &png, width, height, channels, pixels.data(),
                                       width * channels));
    const fs::path path = dir / ("c" + std::to_string(channels) + ".png");
    writeBytes(path, png);
    const Image image = loadImage(path);
    EXPECT_EQ(image.width, width);
    EXPECT_EQ(image.height, height);
    EXPECT_EQ(image.rgba, expandToRgba(pixels, channels)) << channels << " channels";
  }
}

TEST(ImageIo, RoundsSixteenBitPngToEightBits) {
  const fs::path dir = test::scratchDir("image_io_png16");
  const std::vector<uint16_t> levels = {0,     1,     128, 129, 32767, 32768, 32896, 65406,
                                        65407, 65535, 257, 514, 12345, 54321, 40000, 100};
  auto to8 = [](uint16_t v) { return uint8_t((uint32_t(v) * 255 + 32767) / 65535); };
  EXPECT_EQ(to8(65535), 255);
  EXPECT_EQ(to8(257), 1);
  for (int channels = 1; channels <= 4; ++channels) {
    const uint32_t width = 4, height = 4;
    std::vector<uint16_t> samples(width * height * channels);
    for (size_t k = 0; k < samples.size(); ++k)
      samples[k] = levels[(k * 5 + k / 3) % levels.size()];
    const fs::path path = dir / ("c" + std::to_string(channels) + ".png");
    writeBytes(path, png16(width, height, channels, samples));
    const Image image = loadImage(path);
    ASSERT_EQ(image.width, 4);
    ASSERT_EQ(image.height, 4);
    std::vector<uint8_t> eight(samples.size());
    for (size_t k = 0; k < samples.size(); ++k) eight[k] = to8(samples[k]);
    EXPECT_EQ(image.rgba, expandToRgba(eight, channels)) << channels << " channels";
  }
}

TEST(ImageIo, ReadsTgaBmpAndJpeg) {
  const fs::path dir = test::scratchDir("image_io_formats");
  const int width = 9, height = 6;
  for (const int channels : {3, 4}) {
    const std::vector<uint8_t> pixels = pattern(width, height, channels);
    for (const int rle : {0, 1}) {
      stbi_write_tga_with_rle = rle;
      std::string tga;
      ASSERT_TRUE(
          stbi_write_tga_to_func(appendBytes, &tga, width, height, channels, pixels.data()));
      const fs::path path =
          dir / ("c" + std::to_string(channels) + "r" + std::to_string(rle) + ".tga");
      writeBytes(path, tga);
      EXPECT_EQ(loadImage(path).rgba, expandToRgba(pixels, channels)) << "tga " << channels;
    }
    std::string bmp;
    ASSERT_TRUE(stbi_write_bmp_to_func(appendBytes, &bmp, width, height, channels, pixels.data()));
    const fs::path path = dir / ("c" + std::to_string(channels) + ".bmp");
    writeBytes(path, bmp);
    EXPECT_EQ(loadImage(path).rgba, expandToRgba(pixels, channels)) << "bmp " << channels;
  }
  // JPEG is lossy: a flat colour comes back within a few levels.
  const std::vector<uint8_t> flat = [] {
    std::vector<uint8_t> v;
    for (int p = 0; p < 16 * 16; ++p) v.insert(v.end(), {200, 120, 40});
    return v;
  }();
  std::string jpg;
  ASSERT_TRUE(stbi_write_jpg_to_func(appendBytes, &jpg, 16, 16, 3, flat.data(), 95));
  writeBytes(dir / "flat.jpeg", jpg);
  const Image image = loadImage(dir / "flat.jpeg");
  ASSERT_EQ(image.width, 16);
  ASSERT_EQ(image.height, 16);
  for (size_t p = 0; p < image.rgba.size(); p += 4) {
    EXPECT_NEAR(image.rgba[p], 200, 4);
    EXPECT_NEAR(image.rgba[p + 1], 120, 4);
    EXPECT_NEAR(image.rgba[p + 2], 40, 4);
    EXPECT_EQ(image.rgba[p + 3], 255);
  }
}

TEST(ImageIo, WritePngRoundTripsAndReplacesAtomically) {
  const fs::path dir = test::scratchDir("image_io_write");
  Image image{5, 3, expandToRgba(pattern(5, 3, 4), 4)};
  const fs::path path = dir / "out.png";
  writePng(path, image);
  const Image back = loadImage(path);
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.rgba, image.rgba);
  // Top-to-bottom rows: the first row in memory is the first in the file.
  EXPECT_EQ(std::vector<uint8_t>(back.rgba.begin(), back.rgba.begin() + 20),
            std::vector<uint8_t>(image.rgba.begin(), image.rgba.begin() + 20));

  // Bad images fail before anything is written; the old file stays.
  const std::string before = readBytes(path);
  EXPECT_THROW(writePng(path, Image{}), Error);
  EXPECT_THROW(writePng(path, Image{5, 3, std::vector<uint8_t>(10)}), Error);
  EXPECT_EQ(readBytes(path), before);
  EXPECT_THROW(writePng(dir / "missing-folder" / "out.png", image), Error);
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename(), "out.png") << "left behind: " << entry.path();
}

TEST(ImageIo, BadFilesAreOneLineErrorsNamingTheFile) {
  const fs::path dir = test::scratchDir("image_io_bad");
  std::string good;
  const std::vector<uint8_t> pixels = pattern(32, 32, 4);
  ASSERT_TRUE(stbi_write_png_to_func(appendBytes, &good, 32, 32, 4, pixels.data(), 32 * 4));

  auto expectError = [&](const std::string& name, const std::string& bytes,
                         const std::string& reason) {
    const fs::path path = dir / name;
    writeBytes(path, bytes);
    const std::string message = errorOf([&] { loadImage(path); });
    EXPECT_EQ(message.rfind(name + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << name << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  };
  expectError("empty.png", "", "empty");
  expectError("truncated.png", good.substr(0, good.size() / 2), "truncated or corrupt");
  expectError("header-only.png", good.substr(0, 33), "truncated or corrupt");
  expectError("signature.png", good.substr(0, 8), "truncated or corrupt");
  std::string corrupt = good;
  for (size_t k = 50; k < 90; ++k) corrupt[k] = char(~corrupt[k]);  // inside the IDAT stream
  expectError("corrupt.png", corrupt, "truncated or corrupt");
  std::mt19937 rng(1234);
  std::string noise(4096, '\0');
  for (char& c : noise) c = char(rng() & 0xff);
  expectError("noise.png", noise, "not a PNG, JPEG, TGA or BMP image");
  expectError("text.png", "This is not an image, just some text.\n", "not a PNG, JPEG, TGA or BMP");
  expectError("zero.png", png16(0, 0, 4, {}), "0x0 pixels");
  expectError("zero-wide.png", png16(0, 5, 1, {}), "0x5 pixels");
  std::string bmp;
  ASSERT_TRUE(stbi_write_bmp_to_func(appendBytes, &bmp, 4, 4, 3, pixels.data()));
  std::string zero_bmp = bmp;
  zero_bmp.replace(18, 4, std::string(4, '\0'));  // biWidth
  expectError("zero.bmp", zero_bmp, "0x4 pixels");
  expectError("truncated.bmp", bmp.substr(0, 40), "truncated or corrupt");
  std::string jpg;
  ASSERT_TRUE(stbi_write_jpg_to_func(appendBytes, &jpg, 32, 32, 4, pixels.data(), 90));
  expectError("header.jpg", jpg.substr(0, 20), "truncated or corrupt");

  EXPECT_NE(errorOf([&] { loadImage(dir / "nonexistent.png"); }).find("does not exist"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { loadImage(dir); }).find("not a regular file"), std::string::npos);

  writeBytes(dir / "big.png", good);
  const std::string message =
      errorOf([&] { loadImage(dir / "big.png", ImageLoadOptions{.max_pixels = 1000}); });
  EXPECT_NE(message.find("32x32 pixels, more than the limit of 1000"), std::string::npos)
      << message;
  EXPECT_NO_THROW(loadImage(dir / "big.png", ImageLoadOptions{.max_pixels = 1024}));
}

}  // namespace
}  // namespace polytile
