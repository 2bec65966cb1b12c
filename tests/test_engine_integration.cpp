// The package as an engine sees it: install the current build into a prefix, configure and
// build examples/engine_integration against it (find_package(polytile CONFIG), its own
// shaders including the installed polytile.glsl), run it on its own Vulkan device and compare
// its frame with `polytile render` of the same view.
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "asset/asset.h"
#include "core/error.h"
#include "io/image_io.h"
#include "runtime/tile_packing.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

struct Command {
  int exit_code = -1;
  std::string output;
};

// Runs `command` through the shell, stdout and stderr together.
Command run(const std::string& command) {
  Command result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t read = 0;
  while ((read = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), read);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string quoted(const fs::path& path) {
  std::string text = "'";
  text += path.string();
  text += '\'';
  return text;
}

bool isBackground(const Image& image, int pixel) {
  for (int c = 0; c < 3; ++c)
    if (image.rgba[size_t(pixel) * 4 + c] != image.rgba[c]) return false;  // the top-left pixel
  return true;
}

TEST(EngineIntegration, InstalledPackageRendersTheAssetOnTheCallersDevice) {
  const fs::path dir = fs::path(POLYTILE_BINARY_DIR) / "engine_integration_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path prefix = dir / "prefix", build = dir / "build";
  const std::string cmake = quoted(POLYTILE_CMAKE_COMMAND);

  Command step =
      run(cmake + " --install " + quoted(POLYTILE_BINARY_DIR) + " --prefix " + quoted(prefix));
  ASSERT_EQ(step.exit_code, 0) << step.output;
  std::string flags;
#if defined(__SANITIZE_ADDRESS__)
  flags =
      " -DCMAKE_CXX_FLAGS='-fsanitize=address,undefined' "
      "-DCMAKE_EXE_LINKER_FLAGS='-fsanitize=address,undefined'";
#endif
  step =
      run(cmake + " -S " + quoted(fs::path(POLYTILE_SOURCE_DIR) / "examples/engine_integration") +
          " -B " + quoted(build) + " -G " + quoted(POLYTILE_CMAKE_GENERATOR) +
          " -DCMAKE_BUILD_TYPE=Release" + " -DCMAKE_PREFIX_PATH=" + quoted(prefix) + flags);
  ASSERT_EQ(step.exit_code, 0) << step.output;
  step = run(cmake + " --build " + quoted(build));
  ASSERT_EQ(step.exit_code, 0) << step.output;

  const fs::path mesh = fs::path(POLYTILE_SOURCE_DIR) / "assets/bangle.obj";
  const fs::path asset = dir / "bangle.polytile";
  const test::CliResult built =
      test::runCli("build --mesh " + quoted(mesh) + " --texture " +
                   quoted(fs::path(POLYTILE_SOURCE_DIR) / "assets/cobblestone.png") +
                   " --resolution 16 --tile-size 32 --optimize full -o " + quoted(asset));
  ASSERT_EQ(built.exit_code, 0) << built.output;
  // --optimize full maps the mesh subdivided: the example draws polytile::assetMesh's vertices.
  EXPECT_NE(built.output.find("(the mesh subdivided to edges of at most"), std::string::npos)
      << built.output;

  // Lit: the example's own shading. The test environment sets VK_DRIVER_FILES (lavapipe) and
  // POLYTILE_VALIDATION=1, which the example passes on to its own instance.
  const fs::path lit = dir / "lit.png", unlit = dir / "unlit.png",
                 reference = dir / "reference.png";
  const std::string example =
      quoted(build / "engine_integration") + " " + quoted(mesh) + " " + quoted(asset) + " ";
  step = run(example + quoted(lit));
  ASSERT_EQ(step.exit_code, 0) << step.output;
  EXPECT_EQ(step.output.find("Validation"), std::string::npos) << step.output;
  const Image image = loadImage(lit);
  ASSERT_EQ(image.width, 320);
  ASSERT_EQ(image.height, 240);
  int covered = 0;
  for (int pixel = 0; pixel < image.width * image.height; ++pixel)
    covered += isBackground(image, pixel) ? 0 : 1;
  EXPECT_GT(covered, image.width * image.height / 10) << "the mesh covers " << covered << " pixels";

  // Unlit, against polytile's own renderer of the same view: same coverage, same texels.
  step = run(example + quoted(unlit) + " --unlit");
  ASSERT_EQ(step.exit_code, 0) << step.output;
  const test::CliResult rendered =
      test::runCli("render --mesh " + quoted(mesh) + " --asset " + quoted(asset) +
                   " --shader polytile --unlit --width 320 --height 240 -o " + quoted(reference));
  ASSERT_EQ(rendered.exit_code, 0) << rendered.output;
  const Image ours = loadImage(unlit), theirs = loadImage(reference);
  ASSERT_EQ(ours.width, theirs.width);
  ASSERT_EQ(ours.height, theirs.height);
  int both = 0, either = 0, close = 0;
  double difference = 0;
  for (int pixel = 0; pixel < ours.width * ours.height; ++pixel) {
    const bool a = !isBackground(ours, pixel), b = !isBackground(theirs, pixel);
    either += a || b ? 1 : 0;
    if (!(a && b)) continue;
    ++both;
    int largest = 0;
    for (int c = 0; c < 3; ++c)
      largest = std::max(largest, std::abs(int(ours.rgba[size_t(pixel) * 4 + c]) -
                                           int(theirs.rgba[size_t(pixel) * 4 + c])));
    difference += largest;
    close += largest <= 8 ? 1 : 0;
  }
  ASSERT_GT(both, 0);
  std::printf("coverage: %d both, %d either; mean max-channel difference %.3f; %.4f within 8\n",
              both, either, difference / both, double(close) / both);
  EXPECT_GT(double(both) / either, 0.98);
  EXPECT_LT(difference / both, 4.0);
  EXPECT_GT(double(close) / both, 0.95);
}

// Past maxImageArrayLayers the tiles go into atlases: 10 tiles, 4 layers -> 2 x 2 per layer,
// 3 layers; every level gets one copy per tile at its slot (uniforms.offsets2.w = columns).
TEST(EngineIntegration, TilePlanPacksAtlasColumnsPastTheLayerLimit) {
  PolytileAsset asset;
  asset.tile_size = 16;
  asset.gutter = 4;
  asset.mip_levels = 3;
  asset.tile_count = 10;
  for (int level = 0; level < 3; ++level)
    asset.mip_texels.emplace_back(size_t(asset.tile_count) * asset.storedSize(level) *
                                  asset.storedSize(level) * 4);
  VkPhysicalDeviceLimits limits{};
  limits.maxImageArrayLayers = 4;
  limits.maxImageDimension2D = 4096;
  const TileArrayPlan plan = planTileArray(asset, limits, "test device");
  EXPECT_EQ(plan.columns, 2u);
  EXPECT_EQ(plan.layers, 3u);
  EXPECT_EQ(plan.size, 48u);
  ASSERT_EQ(plan.copies.size(), 30u);
  const VkBufferImageCopy& last = plan.copies[29];  // tile 9, level 2: layer 2, slot 1
  EXPECT_EQ(last.imageSubresource.mipLevel, 2u);
  EXPECT_EQ(last.imageSubresource.baseArrayLayer, 2u);
  EXPECT_EQ(last.imageOffset.x, 6);
  EXPECT_EQ(last.imageOffset.y, 0);
  EXPECT_EQ(last.bufferOffset, plan.level_offsets[2] + 9 * 6 * 6 * 4);
  EXPECT_EQ(plan.staging_bytes, 10u * (24 * 24 + 12 * 12 + 6 * 6) * 4);

  limits.maxImageArrayLayers = 1 << 11;  // one tile per layer: one copy per level
  const TileArrayPlan layered = planTileArray(asset, limits, "test device");
  EXPECT_EQ(layered.columns, 1u);
  EXPECT_EQ(layered.layers, 10u);
  EXPECT_EQ(layered.copies.size(), 3u);

  limits.maxImageArrayLayers = 1;
  limits.maxImageDimension2D = 64;  // 4 x 4 tiles of 24 texels do not fit
  EXPECT_THROW(planTileArray(asset, limits, "test device"), Error);
}

}  // namespace
}  // namespace polytile
