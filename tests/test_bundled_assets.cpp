// The bundled demo assets in assets/ must be exactly what tools/asset_generator.h makes, and the
// mesh must be the clean genus-1 surface the demo relies on.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "../tools/asset_generator.h"
#include "core/mesh.h"
#include "io/mesh_io.h"
#include "polycube/winding_number.h"

// Static, so these symbols can never clash with another copy of stb in the library.
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_image.h>
#pragma GCC diagnostic pop

namespace polytile {
namespace {

const std::filesystem::path kAssets = std::filesystem::path(POLYTILE_SOURCE_DIR) / "assets";

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Regenerate with `build/polytile_make_assets assets` when the generator changes.
TEST(BundledAssets, MeshFileMatchesGenerator) {
  const std::string committed = readFile(kAssets / assets::kDemoMeshFile);
  const std::string generated = assets::demoMeshObj(assets::makeDemoMesh());
  ASSERT_FALSE(committed.empty());
  EXPECT_TRUE(committed == generated)
      << assets::kDemoMeshFile << " differs from the generator's output (" << committed.size()
      << " vs " << generated.size() << " bytes); run build/polytile_make_assets assets";
}

TEST(BundledAssets, MeshFileLoadsAsGenerated) {
  const Mesh generated = assets::makeDemoMesh();
  const Mesh loaded = loadMesh(kAssets / assets::kDemoMeshFile);
  ASSERT_EQ(loaded.positions.size(), generated.positions.size());
  EXPECT_EQ(loaded.triangles, generated.triangles);
  for (size_t v = 0; v < loaded.positions.size(); ++v)  // the loader's parser may round apart
    ASSERT_LT(glm::length(loaded.positions[v] - generated.positions[v]), 1e-6f) << "vertex " << v;
}

TEST(BundledAssets, MeshIsAClosedOrientedGenusOneSurface) {
  const Mesh mesh = assets::makeDemoMesh();
  const size_t vertex_count = mesh.positions.size();
  EXPECT_GE(mesh.triangles.size(), 3000u);
  EXPECT_LE(mesh.triangles.size(), 8000u);

  // Closed and consistently oriented: every directed edge once, and its reverse once.
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const glm::uvec3& t : mesh.triangles)
    for (int corner = 0; corner < 3; ++corner) {
      ASSERT_LT(t[corner], vertex_count);
      ++directed[{t[corner], t[(corner + 1) % 3]}];
    }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << "edge " << edge.first << "-" << edge.second << " repeated";
    ASSERT_EQ(directed.count({edge.second, edge.first}), 1u)
        << "edge " << edge.first << "-" << edge.second << " is a boundary or flips orientation";
  }
  const size_t edge_count = directed.size() / 2;

  // Vertex-manifold: the triangles around each vertex form a single fan, so walking from one
  // outgoing edge to the next comes back after visiting all of them.
  std::vector<std::map<uint32_t, uint32_t>> next_around(vertex_count);  // edge v→a to v→b
  for (const glm::uvec3& t : mesh.triangles)
    for (int corner = 0; corner < 3; ++corner)
      next_around[t[corner]][t[(corner + 1) % 3]] = t[(corner + 2) % 3];
  for (size_t v = 0; v < vertex_count; ++v) {
    ASSERT_GE(next_around[v].size(), 3u) << "vertex " << v << " unused or a spike";
    size_t steps = 0;
    uint32_t at = next_around[v].begin()->first;
    do {
      at = next_around[v].at(at);
      ++steps;
    } while (at != next_around[v].begin()->first && steps <= next_around[v].size());
    ASSERT_EQ(steps, next_around[v].size()) << "vertex " << v << " is not manifold";
  }

  // Connected (union-find over edges), so the Euler characteristic is that of one surface.
  std::vector<uint32_t> parent(vertex_count);
  std::iota(parent.begin(), parent.end(), 0u);
  const auto root = [&](uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const auto& [edge, count] : directed) parent[root(edge.first)] = root(edge.second);
  size_t components = 0;
  for (size_t v = 0; v < vertex_count; ++v) components += root(static_cast<uint32_t>(v)) == v;
  EXPECT_EQ(components, 1u);

  // χ = V − E + F = 2 − 2g: 0 for a torus.
  EXPECT_EQ(static_cast<long>(vertex_count) - static_cast<long>(edge_count) +
                static_cast<long>(mesh.triangles.size()),
            0);

  // No degenerate triangles, and outward: positive signed volume.
  double volume = 0.0, smallest_area = 1e30;
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
    smallest_area = std::min(smallest_area, 0.5 * glm::length(glm::cross(b - a, c - a)));
    volume += glm::dot(a, glm::cross(b, c)) / 6.0;
  }
  EXPECT_GT(smallest_area, 1e-5);
  EXPECT_GT(volume, 0.1);
}

TEST(BundledAssets, MeshIsUnitSizedCentredAndFreeOfSelfIntersections) {
  const Mesh mesh = assets::makeDemoMesh();
  const Bounds bounds = meshBounds(mesh);
  const glm::dvec3 centre = 0.5 * (bounds.min + bounds.max);
  EXPECT_LT(glm::length(centre), 1e-5);
  const glm::dvec3 extent = bounds.extent();
  EXPECT_GT(std::max({extent.x, extent.y, extent.z}), 1.0);
  EXPECT_LT(std::max({extent.x, extent.y, extent.z}), 2.5);
  EXPECT_LT(extent.y, extent.x);  // y-up: the ring lies flat

  // A self-intersecting surface has regions of winding number 2 or −1; a clean one only 0
  // and 1. The hole (the origin) is outside.
  const WindingNumber winding(mesh);
  EXPECT_NEAR(windingNumberBruteForce(mesh, glm::dvec3(0.0)), 0.0, 1e-9);
  constexpr int kSteps = 24;
  for (int i = 0; i < kSteps; ++i)
    for (int j = 0; j < kSteps; ++j)
      for (int k = 0; k < kSteps; ++k) {
        const glm::dvec3 f = (glm::dvec3(i, j, k) + 0.5) / static_cast<double>(kSteps);
        const glm::dvec3 p = bounds.min + f * extent;
        const double w = winding.at(p);
        EXPECT_TRUE(std::abs(w) < 0.01 || std::abs(w - 1.0) < 0.01)
            << "w = " << w << " at " << p.x << " " << p.y << " " << p.z;
      }
}

TEST(BundledAssets, TextureFileMatchesGenerator) {
  const std::filesystem::path path = kAssets / assets::kDemoTextureFile;
  int width = 0, height = 0, channels = 0;
  stbi_uc* decoded = stbi_load(path.string().c_str(), &width, &height, &channels, 3);
  ASSERT_NE(decoded, nullptr) << path << ": " << stbi_failure_reason();
  const std::vector<uint8_t> committed(decoded, decoded + static_cast<size_t>(width) * height * 3);
  stbi_image_free(decoded);
  ASSERT_EQ(width, assets::kDemoTextureSize);
  ASSERT_EQ(height, assets::kDemoTextureSize);
  EXPECT_EQ(channels, 3);
  const std::vector<uint8_t> generated = assets::makeDemoTexture(assets::kDemoTextureSize);
  EXPECT_TRUE(committed == generated)
      << assets::kDemoTextureFile << " differs from the generator; run "
      << "build/polytile_make_assets assets";
}

TEST(BundledAssets, TextureIsStructuredNotFlat) {
  const int size = assets::kDemoTextureSize;
  const std::vector<uint8_t> pixels = assets::makeDemoTexture(size);
  ASSERT_EQ(pixels.size(), static_cast<size_t>(size) * size * 3);
  EXPECT_EQ(pixels, assets::makeDemoTexture(size));  // deterministic
  // Contrast between dark joints and lit stones, and a spread of colours.
  double sum = 0.0, sum_squares = 0.0;
  int darkest = 255, brightest = 0;
  for (size_t i = 0; i < pixels.size(); i += 3) {
    const int luma = (pixels[i] * 3 + pixels[i + 1] * 6 + pixels[i + 2]) / 10;
    darkest = std::min(darkest, luma), brightest = std::max(brightest, luma);
    sum += luma, sum_squares += static_cast<double>(luma) * luma;
  }
  const double count = static_cast<double>(size) * size;
  const double deviation = std::sqrt(sum_squares / count - (sum / count) * (sum / count));
  EXPECT_GT(brightest - darkest, 120);
  EXPECT_GT(deviation, 20.0);
}

}  // namespace
}  // namespace polytile
