#pragma once
// Helpers shared by the test executables.
#include <filesystem>
#include <string>
#include <string_view>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"

namespace polytile::gpu {
class Context;
}

namespace polytile::test {

// Path of a file under ../shared/assets (relative to the repository root). A missing asset
// fails the calling test loudly (throws after recording a failure): tests never skip silently.
std::filesystem::path sharedAsset(std::string_view relative);

// Loads ../shared/assets/meshes/<name>.obj (fails the test if missing or unreadable).
Mesh loadSharedMesh(std::string_view name);

// Every mesh under ../shared/assets/meshes, by stem ("bunny", "spot", ...), sorted.
std::vector<std::string> sharedMeshNames();

// A closed box [lo, hi] of 12 outward-facing triangles.
Mesh axisAlignedBox(glm::vec3 lo, glm::vec3 hi);

// A closed plate 1 x 1 x `thickness`, each face a grid of squares of side about 1 / `squares`
// (two triangles each, vertices shared), centred on the origin and turned `tilt_x_degrees`
// about x, then `tilt_y_degrees` about y: a sheet that runs slanted through a voxel grid.
Mesh tiltedPlate(float thickness, int squares, float tilt_x_degrees, float tilt_y_degrees);

// A fresh, empty directory for a test's outputs (removed and recreated on each call).
std::filesystem::path scratchDir(std::string_view name);

// The polytile command line run with `arguments` (shell-quoted by the caller), stdout and
// stderr captured together; `environment` ("DISPLAY=:3", "-u DISPLAY") goes to env(1) first.
struct CliResult {
  int exit_code = -1;  // -1 when it did not exit normally
  std::string output;
};
CliResult runCli(const std::string& arguments, const std::string& environment = "");

// A quick asset for tests: `mesh` at `resolution` with the CPU voxelizer, quilted tiles of
// `tile_size` texels (gutter 8) from `texture`, the default optimization.
PolytileAsset buildTestAsset(const Mesh& mesh, const Image& texture, int resolution, int tile_size = 32);

// The Vulkan context shared by the tests of one executable, created on first use with
// validation on (always: not only when POLYTILE_VALIDATION=1) and destroyed when the test
// program ends. From its creation on, every test during which its validation error count
// rises fails.
gpu::Context& sharedContext();

}  // namespace polytile::test
