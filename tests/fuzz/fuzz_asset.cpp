// libFuzzer target: parseAsset on asset bytes in memory. Random mutations would almost never
// carry a matching checksum, so unless bit 0 of the last byte is set the harness rewrites the
// trailing FNV-1a checksum first and the fuzzer reaches the parser behind it.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "asset/asset.h"
#include "core/error.h"

namespace {

// The asset's checksum (asset.cpp): 64-bit FNV-1a over everything before it.
uint64_t fnv1a(const uint8_t* data, size_t size) {
  uint64_t hash = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < size; ++i) hash = (hash ^ data[i]) * 0x100000001b3ull;
  return hash;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  if (size >= 8 && (data[size - 1] & 1) == 0) {
    const uint64_t checksum = fnv1a(bytes.data(), size - 8);
    std::memcpy(bytes.data() + size - 8, &checksum, 8);
  }
  try {
    polytile::parseAsset(bytes, "fuzz.ptl");
  } catch (const polytile::Error&) {
  }
  return 0;
}
