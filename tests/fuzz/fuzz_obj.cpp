// libFuzzer target: loadMesh on Wavefront OBJ bytes. Any exception other than polytile::Error,
// any crash, leak or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "fuzz_input.h"
#include "io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = polytile::fuzz::writeInput("input.obj", data, size);
  try {
    polytile::loadMesh(path);
  } catch (const polytile::Error&) {
  }
  return 0;
}
