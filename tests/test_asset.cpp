// The asset file: a build round-trips through save and load unchanged, and damaged files are
// refused with a message instead of crashing or loading garbage.
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "asset/asset.h"
#include "core/error.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

const std::vector<uint8_t>& assetBytes() {
  static const std::vector<uint8_t> kBytes = [] {
    const Mesh mesh = test::loadSharedMesh("sphere");
    const Image texture = loadImage(test::sharedAsset("textures/gimp-walnut.png"));
    BuildOptions options;
    options.polycube.grid.resolution = 12;
    options.polycube.voxelizer = Voxelizer::Cpu;
    options.tiles.tile_size = 32;
    const BuildReport report = runBuildPipeline(mesh, texture, options, nullptr);
    return serializeAsset(makeAsset(mesh, report, options));
  }();
  return kBytes;
}

std::string errorOf(const std::vector<uint8_t>& bytes) {
  try {
    parseAsset(bytes, "damaged.ptl");
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

TEST(Asset, RoundTripsThroughAFile) {
  const fs::path path = test::scratchDir("asset") / "sphere.ptl";
  const PolytileAsset original = parseAsset(assetBytes(), "memory");
  saveAsset(original, path);
  const PolytileAsset loaded = loadAsset(path);
  EXPECT_EQ(serializeAsset(loaded), assetBytes());
  EXPECT_EQ(loaded.surface.faces.size(), loaded.faces.size());
  EXPECT_EQ(loaded.occupancy.solid, original.occupancy.solid);
  EXPECT_EQ(loaded.mesh, fingerprintMesh(test::loadSharedMesh("sphere")));
  EXPECT_EQ(loaded.parameters.synthesis, "graphcut");
  EXPECT_EQ(loaded.tile_size, 32);
  EXPECT_EQ(loaded.mip_levels, 4);
  EXPECT_EQ(loaded.mip_texels[0].size(), size_t(loaded.tile_count) * 48 * 48 * 4);
}

TEST(Asset, EveryTruncationIsRefused) {
  const std::vector<uint8_t>& bytes = assetBytes();
  for (size_t size = 0; size < bytes.size(); size += std::max<size_t>(1, bytes.size() / 997)) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(size));
    EXPECT_FALSE(errorOf(cut).empty()) << size;
  }
}

TEST(Asset, CorruptionOtherVersionsAndForeignFilesAreRefused) {
  std::vector<uint8_t> bytes = assetBytes();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> damaged = bytes;
    damaged[rng() % damaged.size()] ^= uint8_t(1 + rng() % 255);
    EXPECT_FALSE(errorOf(damaged).empty()) << trial;
  }
  std::vector<uint8_t> other_version = bytes;
  other_version[8] = 7;
  EXPECT_NE(errorOf(other_version).find("version 7"), std::string::npos) << errorOf(other_version);
  const std::string png = "\x89PNG\r\n\x1a\n not an asset";
  EXPECT_NE(errorOf(std::vector<uint8_t>(png.begin(), png.end())).find("not a polytile asset"),
            std::string::npos);
  EXPECT_NE(errorOf({}).find("not a polytile asset"), std::string::npos);
  EXPECT_THROW(loadAsset("/nonexistent/file.ptl"), Error);
}

}  // namespace
}  // namespace polytile
