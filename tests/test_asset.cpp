// The asset file: a build round-trips through save and load unchanged, and damaged files are
// refused with a message instead of crashing or loading garbage.
#include <cstring>
#include <fstream>
#include <limits>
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
    options.subdivision_edge = 0.0;  // positions per vertex of the mesh itself
    const BuildReport report = runBuildPipeline(mesh, texture, options, nullptr);
    return serializeAsset(makeAsset(mesh, report, options));
  }();
  return kBytes;
}

// The trailing checksum rewritten, so a patched asset reaches the check it is meant for.
std::vector<uint8_t> resealed(std::vector<uint8_t> bytes) {
  uint64_t hash = 0xcbf29ce484222325ull;
  for (size_t i = 0; i + 8 < bytes.size(); ++i) hash = (hash ^ bytes[i]) * 0x100000001b3ull;
  std::memcpy(bytes.data() + bytes.size() - 8, &hash, 8);
  return bytes;
}

// The sphere asset with `count` polycube positions (vertex v moved by v * 1e-3 along x).
PolytileAsset withPositions(size_t count) {
  PolytileAsset asset = parseAsset(assetBytes(), "memory");
  const Mesh mesh = test::loadSharedMesh("sphere");
  asset.polycube_positions.clear();
  for (size_t v = 0; v < count; ++v)
    asset.polycube_positions.push_back(mesh.positions[v % mesh.positions.size()] +
                                       glm::vec3(1e-3f * float(v), 0, 0));
  asset.optimization = count ? "relax" : "none";
  return asset;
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

TEST(Asset, RoundTripsPolycubePositions) {
  const PolytileAsset original = withPositions(test::loadSharedMesh("sphere").positions.size());
  const std::vector<uint8_t> bytes = serializeAsset(original);
  const PolytileAsset loaded = parseAsset(bytes, "memory");
  EXPECT_EQ(loaded.optimization, "relax");
  EXPECT_EQ(loaded.polycube_positions, original.polycube_positions);  // float32 stored exactly
  EXPECT_EQ(serializeAsset(loaded), bytes);

  const PolytileAsset raw = parseAsset(serializeAsset(withPositions(0)), "memory");
  EXPECT_TRUE(raw.polycube_positions.empty());
  EXPECT_EQ(raw.optimization, "none");
}

// Version 1 (no polycube fields) still loads, as raw positions: a file the version-1 writer
// made (tests/data/asset_v1, kept byte for byte), and the sphere asset cut back to version 1.
TEST(Asset, VersionOneStillLoads) {
  const fs::path fixture = fs::path(POLYTILE_SOURCE_DIR) / "tests/data/asset_v1/bar_two_mips.ptl";
  const PolytileAsset old = loadAsset(fixture);
  EXPECT_TRUE(old.polycube_positions.empty());
  EXPECT_EQ(old.optimization, "none");
  EXPECT_EQ(old.grid.dims, glm::ivec3(3, 1, 2));
  EXPECT_EQ(old.tile_count, 2u);
  EXPECT_EQ(old.surface.faces.size(), old.faces.size());
  // Written again it is version 2 and loads to the same asset.
  const std::vector<uint8_t> rewritten = serializeAsset(old);
  uint32_t version = 0;
  std::memcpy(&version, rewritten.data() + 8, 4);
  EXPECT_EQ(version, kAssetVersion);
  const PolytileAsset again = parseAsset(rewritten, "memory");
  EXPECT_EQ(again.occupancy.solid, old.occupancy.solid);
  EXPECT_EQ(again.mip_texels, old.mip_texels);

  // Current bytes less the section ("none" string: 4 + 4 bytes, subdivision edge 0: 8, count:
  // 8), marked version 1.
  const std::vector<uint8_t> current = serializeAsset(withPositions(0));
  std::vector<uint8_t> v1(current.begin(), current.end() - 8 - 24);
  v1.resize(v1.size() + 8);
  const uint32_t one = 1;
  std::memcpy(v1.data() + 8, &one, 4);
  const PolytileAsset cut = parseAsset(resealed(v1), "v1.ptl");
  EXPECT_TRUE(cut.polycube_positions.empty());
  EXPECT_EQ(cut.optimization, "none");
  EXPECT_EQ(serializeAsset(cut), current);
  // Trailing bytes are still refused in version 1.
  v1.insert(v1.end() - 8, {1, 2, 3, 4});
  EXPECT_NE(errorOf(resealed(v1)).find("unexpected bytes after the tiles"), std::string::npos)
      << errorOf(resealed(v1));
}

TEST(Asset, PolycubePositionsAreChecked) {
  const size_t vertices = test::loadSharedMesh("sphere").positions.size();
  EXPECT_THROW(serializeAsset(withPositions(vertices - 1)), Error);
  const std::vector<uint8_t> bytes = serializeAsset(withPositions(vertices));
  const size_t count_offset = bytes.size() - 8 - 12 * vertices - 8;
  const auto patchedCount = [&](uint64_t count) {
    std::vector<uint8_t> patched = bytes;
    std::memcpy(patched.data() + count_offset, &count, 8);
    return errorOf(resealed(patched));
  };
  const std::string wrong = patchedCount(vertices - 1);
  EXPECT_NE(wrong.find(std::to_string(vertices - 1) + " polycube positions for a mapped mesh of " +
                       std::to_string(vertices) + " vertices"),
            std::string::npos)
      << wrong;
  EXPECT_NE(patchedCount(uint64_t(1) << 60).find("polycube positions for a mapped mesh of"),
            std::string::npos);
  EXPECT_EQ(patchedCount(vertices), "");

  for (const float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::vector<uint8_t> patched = bytes;
    std::memcpy(patched.data() + count_offset + 8 + 12 * 5 + 4, &bad, 4);  // vertex 5, y
    const std::string error = errorOf(resealed(patched));
    EXPECT_NE(error.find("polycube position of vertex 5 is not finite"), std::string::npos)
        << error;
  }
  // Cut inside the positions.
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 8 - 6);
  cut.resize(cut.size() + 8);
  EXPECT_NE(errorOf(resealed(cut)).find("truncated"), std::string::npos) << errorOf(resealed(cut));
}

// The up axis picks the face frames the mapper indexes by it: one other than x, y or z is refused
// (a sealed file, so the checksum passes).
TEST(Asset, AnUpAxisOutOfRangeIsRefused) {
  PolytileAsset asset = parseAsset(assetBytes(), "memory");
  for (const int bad : {3, -1}) {
    asset.parameters.up_axis = bad;
    const std::string error = errorOf(serializeAsset(asset));
    EXPECT_NE(error.find("up axis " + std::to_string(bad) + " out of range"), std::string::npos)
        << error;
  }
  asset.parameters.up_axis = 2;
  EXPECT_EQ(errorOf(serializeAsset(asset)), "");
}

// Version 2 (positions, no subdivision fields) still loads, its positions of the mesh itself.
TEST(Asset, VersionTwoStillLoads) {
  const size_t vertices = test::loadSharedMesh("sphere").positions.size();
  const PolytileAsset with_positions = withPositions(vertices);
  const std::vector<uint8_t> current = serializeAsset(with_positions);
  // The subdivision edge (8 bytes) sits before the count and the positions.
  const size_t edge_offset = current.size() - 8 - 12 * vertices - 8 - 8;
  std::vector<uint8_t> v2(current.begin(), current.begin() + std::ptrdiff_t(edge_offset));
  v2.insert(v2.end(), current.begin() + std::ptrdiff_t(edge_offset + 8), current.end());
  const uint32_t two = 2;
  std::memcpy(v2.data() + 8, &two, 4);
  const PolytileAsset old = parseAsset(resealed(v2), "v2.ptl");
  EXPECT_EQ(old.subdivision_edge, 0.0);
  EXPECT_EQ(old.polycube_positions, with_positions.polycube_positions);
  EXPECT_EQ(serializeAsset(old), current);
}

// A build with --optimize full maps the mesh subdivided (sphere at 12 cubes: edges of about a
// cube): the asset records the subdivision, its positions are per subdivided vertex, and
// assetMesh remakes the same subdivision from the mesh.
TEST(Asset, RoundTripsASubdivision) {
  const Mesh mesh = test::loadSharedMesh("sphere");
  BuildOptions options;
  options.polycube.grid.resolution = 12;
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.tiles.tile_size = 32;
  options.optimization = Optimization::Full;
  EXPECT_EQ(subdivisionEdgeFor(options), kFullSubdivisionEdge);
  const BuildReport report = runBuildPipeline(
      mesh, loadImage(test::sharedAsset("textures/gimp-walnut.png")), options, nullptr);
  const PolytileAsset asset = makeAsset(mesh, report, options);
  EXPECT_EQ(asset.subdivision_edge, kFullSubdivisionEdge);
  ASSERT_GT(report.mapped_mesh.positions.size(), mesh.positions.size());
  EXPECT_EQ(asset.polycube_positions.size(), report.mapped_mesh.positions.size());
  EXPECT_EQ(asset.subdivided, fingerprintMesh(report.mapped_mesh));
  EXPECT_EQ(asset.mesh, fingerprintMesh(mesh));

  const std::vector<uint8_t> bytes = serializeAsset(asset);
  const PolytileAsset loaded = parseAsset(bytes, "memory");
  EXPECT_EQ(loaded.subdivision_edge, asset.subdivision_edge);
  EXPECT_EQ(loaded.subdivided, asset.subdivided);
  EXPECT_EQ(loaded.polycube_positions, asset.polycube_positions);
  EXPECT_EQ(serializeAsset(loaded), bytes);
  const Mesh mapped = assetMesh(loaded, mesh, "test");
  EXPECT_EQ(mapped.positions, report.mapped_mesh.positions);
  EXPECT_EQ(mapped.triangles, report.mapped_mesh.triangles);
  EXPECT_EQ(buildOptionsOf(loaded).subdivision_edge, kFullSubdivisionEdge);

  // Another mesh, or a subdivision this polytile does not make, is refused with a message.
  Mesh other = mesh;
  other.positions[0].x += 1e-3f;
  EXPECT_THROW(assetMesh(loaded, other, "test"), Error);
  PolytileAsset foreign = loaded;
  foreign.subdivided.hash ^= 1;
  try {
    assetMesh(foreign, mesh, "render");
    ADD_FAILURE() << "a foreign subdivision was accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("render: the asset's subdivision of the mesh"),
              std::string::npos)
        << error.what();
  }
  // The positions count must be the subdivided mesh's.
  PolytileAsset short_positions = loaded;
  short_positions.polycube_positions.resize(mesh.positions.size());
  EXPECT_THROW(serializeAsset(short_positions), Error);
  // Without an optimization nothing is subdivided, whatever the edge asked.
  options.optimization = Optimization::None;
  options.subdivision_edge = 0.3;
  EXPECT_EQ(subdivisionEdgeFor(options), 0.0);
  options.optimization = Optimization::Relax;
  options.subdivision_edge = -1.0;
  EXPECT_EQ(subdivisionEdgeFor(options), kRelaxSubdivisionEdge);
  options.subdivision_edge = 0.0;
  EXPECT_EQ(subdivisionEdgeFor(options), 0.0) << "relax on the mesh itself when asked";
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
