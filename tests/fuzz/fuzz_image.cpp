// libFuzzer target: loadImage on PNG, JPEG, TGA or BMP bytes (recognized by content).
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "fuzz_input.h"
#include "io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = polytile::fuzz::writeInput("input.img", data, size);
  // 2^22 pixels (16 MiB of RGBA) instead of 2^28: a header alone may declare the maximum.
  polytile::ImageLoadOptions options;
  options.max_pixels = 1u << 22;
  try {
    polytile::loadImage(path, options);
  } catch (const polytile::Error&) {
  }
  return 0;
}
