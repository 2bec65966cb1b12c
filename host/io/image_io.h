#pragma once
// Texture input and PNG output. Decoding is stb_image's, limited to PNG, JPEG, TGA and BMP,
// behind size checks so a hostile file cannot make it allocate without bound; encoding is
// stb_image_write's with zlib's deflate.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace polytile {

// 8-bit sRGB-encoded RGBA, rows top-to-bottom as in the file: (0, 0) is the top-left pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4 bytes, row-major
};

struct ImageLoadOptions {
  // Images with more pixels are refused after reading the header, before decoding.
  uint64_t max_pixels = 1ull << 28;
};

// Loads a PNG, JPEG, TGA or BMP image (recognized by content, not by extension). Grey, grey +
// alpha, RGB and RGBA become RGBA (alpha 255 when absent); 16-bit channels are rounded to 8.
// Colour profiles and gamma chunks are ignored: the samples are taken as sRGB.
// Throws polytile::Error, one line starting with the file name, when the file is missing,
// unreadable, empty, too large, not one of those formats, 0 pixels wide or high, over
// max_pixels, or truncated/corrupt.
Image loadImage(const std::filesystem::path& path, const ImageLoadOptions& options = {});

// Writes `image` as an 8-bit RGBA PNG, atomically (a failed write leaves `path` untouched).
// Throws polytile::Error when the image is empty or its rgba size is not width * height * 4,
// or when the file cannot be written.
void writePng(const std::filesystem::path& path, const Image& image);

// The PNG file bytes of `image` (8-bit RGBA, rows as stored). Throws polytile::Error like
// writePng; `what` names the image in the message.
std::vector<uint8_t> encodePng(const Image& image, const std::string& what);

}  // namespace polytile
