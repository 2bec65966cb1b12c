// libFuzzer target: loadMesh on glTF bytes: a .glb when the input starts with the "glTF" magic,
// a .gltf otherwise. A small external buffer, buffer.bin, sits beside the input so buffer URIs
// have something inside the model's folder to find (and nothing outside it).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/error.h"
#include "fuzz_input.h"
#include "io/mesh_io.h"

namespace {

void writeExternalBuffer() {
  // A triangle: three float3 positions, then uint16 indices 0 1 2 and padding (42 bytes).
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t indices[3] = {0, 1, 2};
  uint8_t bytes[sizeof positions + sizeof indices];
  std::memcpy(bytes, positions, sizeof positions);
  std::memcpy(bytes + sizeof positions, indices, sizeof indices);
  polytile::fuzz::writeInput("buffer.bin", bytes, sizeof bytes);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool buffer_written = (writeExternalBuffer(), true);
  (void)buffer_written;
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  const auto path = polytile::fuzz::writeInput(binary ? "input.glb" : "input.gltf", data, size);
  // Limits far below the defaults: an accessor may declare 2^28 elements in a few bytes, and the
  // point here is the parser, not how much memory a declared count may take.
  polytile::MeshLoadOptions options;
  options.max_vertices = 1u << 20;
  options.max_triangles = 1u << 20;
  try {
    polytile::loadMesh(path, options);
  } catch (const polytile::Error&) {
  }
  return 0;
}
