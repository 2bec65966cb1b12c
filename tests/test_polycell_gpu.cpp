// The runtime include on the GPU (shaders/polytile.glsl through map_points.comp) against the
// CPU reference mapper: same face and kind, the 2D point within 1e-4 of a tile, on real meshes.
#include <algorithm>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "eval/surface_sampling.h"
#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"
#include "vk/context.h"

namespace polytile {
namespace {

class PolycellGpu : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

// Distance from g to the nearest cell boundary (half-integer plane): where float and double
// may pick different cells.
double cellBoundaryDistance(const glm::dvec3& g) {
  double d = 1.0;
  for (int k = 0; k < 3; ++k) d = std::min(d, std::fabs(g[k] - std::floor(g[k]) - 0.5));
  return d;
}

// Distance of a face point to its face's border or to the facelet lines through the middle,
// where float and double may pick neighbouring faces for the same surface point.
double faceBorderDistance(const glm::dvec2& uv) {
  double d = 1.0;
  for (int k = 0; k < 2; ++k)
    d = std::min({d, uv[k], 1.0 - uv[k], std::fabs(uv[k] - 0.5)});
  return d;
}

// What compareWithCpu saw.
struct Comparison {
  size_t compared = 0, ambiguous = 0, mapped = 0, singular = 0;
  std::map<PolycellKind, size_t> compared_by_kind;
  double worst = 0.0;
  size_t comparedOf(PolycellKind kind) const {
    const auto found = compared_by_kind.find(kind);
    return found == compared_by_kind.end() ? 0 : found->second;
  }
};

// Maps `points` on the GPU and with the CPU reference, and expects the same kind and face
// and, for mapped points away from singular sets, the same tile and rotation and tile_uv
// within 1e-4. Points within 1e-4 of a cell boundary or a face border, where float and double
// may decide differently, are counted as ambiguous when the two differ.
Comparison compareWithCpu(const PolytileAsset& asset, const PolycellTables& tables,
                          const std::vector<glm::vec3>& points) {
  gpu::Context& context = test::sharedContext();
  PolycellResources resources(context, tables, asset);
  GpuPolycellMapper mapper(context, resources);
  const std::vector<GpuPolycellPoint> gpu_points = mapper.map(points);
  Comparison c;
  EXPECT_EQ(gpu_points.size(), points.size());
  if (gpu_points.size() != points.size()) return c;
  const double s = asset.grid.cube_size;
  for (size_t i = 0; i < points.size(); ++i) {
    const glm::dvec3 p(points[i]);  // the float position both mappers see
    const PolycellPoint cpu = mapPoint(tables, p);
    const GpuPolycellPoint& gpu = gpu_points[i];
    const glm::dvec3 g = asset.grid.toGrid(p);
    const bool near_boundary = cellBoundaryDistance(g) < 1e-4 || (cpu.mapped() && faceBorderDistance(cpu.face_uv) < 1e-4);
    if (gpu.kind != cpu.kind || (cpu.mapped() && gpu.face != cpu.face)) {
      if (near_boundary) {
        ++c.ambiguous;
        continue;
      }
      ADD_FAILURE() << "point " << i << ": cpu kind " << int(cpu.kind) << " face " << cpu.face << " uv "
                    << cpu.face_uv.x << "," << cpu.face_uv.y << " gpu kind " << int(gpu.kind) << " face " << gpu.face
                    << " uv " << gpu.face_uv.x << "," << gpu.face_uv.y;
      if (::testing::Test::HasFailure() && i > 10) break;
      continue;
    }
    ++c.compared;
    ++c.compared_by_kind[cpu.kind];
    if (!cpu.mapped()) continue;
    ++c.mapped;
    // Next to a singular set the projection amplifies float rounding of q by |J| ~ 1/distance
    // (docs/projections.md): such points are counted, not compared.
    const glm::dmat3x2 jacobian = cpu.face_jacobian * s;
    const double gain = std::max({glm::length(glm::dvec2(jacobian[0])), glm::length(glm::dvec2(jacobian[1])),
                                  glm::length(glm::dvec2(jacobian[2]))});
    if (gain > 50.0) {
      ++c.singular;
      continue;
    }
    EXPECT_EQ(gpu.tile, cpu.tile);
    EXPECT_EQ(gpu.rotation, cpu.rotation);
    const double error = glm::length(glm::dvec2(gpu.tile_uv) - cpu.tile_uv);
    c.worst = std::max(c.worst, error);
    EXPECT_LE(error, 1e-4) << "point " << i << " class " << cellClassName(cpu.cell_class);
  }
  return c;
}

TEST_P(PolycellGpu, AgreesWithTheCpuReference) {
  const auto& [name, resolution] = GetParam();
  const Mesh mesh = test::loadSharedMesh(name);
  const Image texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  const PolytileAsset asset = test::buildTestAsset(mesh, texture, resolution);
  const PolycellTables tables = buildPolycellTables(asset, &mesh);

  // Points on the mesh, and points off it (a cube's worth around), where fallbacks and the
  // unmapped answer are exercised too.
  std::vector<glm::vec3> points;
  for (const SurfaceSample& sample : sampleSurface(mesh, 30000, 5))
    points.push_back(glm::vec3(sample.position));
  std::mt19937_64 random(9);
  const double s = asset.grid.cube_size;
  for (const SurfaceSample& sample : sampleSurface(mesh, 10000, 6)) {
    glm::dvec3 offset;
    for (int k = 0; k < 3; ++k) offset[k] = (double(random() >> 11) * 0x1.0p-53 - 0.5) * 2.0 * s;
    points.push_back(glm::vec3(sample.position + offset));
  }

  const Comparison c = compareWithCpu(asset, tables, points);
  EXPECT_LT(double(c.ambiguous), 0.005 * double(points.size()))
      << c.ambiguous << " ambiguous points";
  EXPECT_GT(c.mapped, 30000u * 99 / 100);
  EXPECT_LT(double(c.singular), 0.01 * double(c.mapped))
      << c.singular << " points next to singular sets";
  RecordProperty("worst_tile_uv_error", std::to_string(c.worst));
  std::printf(
      "%s_%d: %zu compared (%zu rectangular), %zu mapped, %zu ambiguous, %zu near singular sets, "
      "worst tile_uv error %.3g\n",
      name.c_str(), resolution, c.compared, c.comparedOf(PolycellKind::Rectangular), c.mapped,
      c.ambiguous, c.singular, c.worst);
}

// Both fallbacks on the GPU as on the CPU: plane_holes at 16 has rectangular cells and cells
// with no non-trivial face neighbour, whose record reads its target from the nearest table.
// Points spread over every cell whose centre maps through a fallback.
TEST(PolycellGpuFallbacks, RectangularAndNearestCellsAgreeWithTheCpuReference) {
  const Mesh mesh = test::loadSharedMesh("plane_holes");
  const Image texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  const PolytileAsset asset = test::buildTestAsset(mesh, texture, 16);
  const PolycellTables tables = buildPolycellTables(asset, &mesh);
  ASSERT_GT(tables.stats.nearest_cells, 0u);
  ASSERT_GT(tables.stats.rectangular_cells, 0u);

  std::vector<glm::vec3> points;
  std::mt19937_64 random(3);
  const glm::ivec3 lattice(tables.uniforms.lattice);
  for (int z = 0; z < lattice.z; ++z)
    for (int y = 0; y < lattice.y; ++y)
      for (int x = 0; x < lattice.x; ++x) {
        const glm::dvec3 centre(x, y, z);
        const PolycellPoint point =
            mapPoint(tables, asset.grid.origin + centre * asset.grid.cube_size);
        if (point.kind != PolycellKind::Rectangular && point.kind != PolycellKind::Nearest)
          continue;
        for (int i = 0; i < 400; ++i) {
          glm::dvec3 offset;
          for (int k = 0; k < 3; ++k) offset[k] = (double(random() >> 11) * 0x1.0p-53 - 0.5) * 0.98;
          points.push_back(glm::vec3(asset.grid.origin + (centre + offset) * asset.grid.cube_size));
        }
      }

  const Comparison c = compareWithCpu(asset, tables, points);
  const size_t nearest = c.comparedOf(PolycellKind::Nearest);
  const size_t rectangular = c.comparedOf(PolycellKind::Rectangular);
  EXPECT_GE(nearest, 400u * tables.stats.nearest_cells / 2);
  EXPECT_GE(rectangular, 400u * tables.stats.rectangular_cells / 2);
  EXPECT_LT(double(c.ambiguous), 0.005 * double(points.size()))
      << c.ambiguous << " ambiguous points";
  std::printf(
      "plane_holes_16 fallbacks: %zu points, %zu nearest and %zu rectangular compared, %zu "
      "ambiguous, %zu "
      "near singular sets, worst tile_uv error %.3g\n",
      points.size(), nearest, rectangular, c.ambiguous, c.singular, c.worst);
}

// Past the array layers the tiles go into atlases (host/runtime/tile_packing.h), which the
// include finds by the tile's slot: a cap of 3 layers packs spot's tiles 2 x 2 or more to a layer,
// and every point reads the texels it reads with one tile a layer.
TEST(PolycellGpuAtlas, AtlasSlotsReadTheTexelsOfTheirTiles) {
  const Mesh mesh = test::loadSharedMesh("spot");
  const Image texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  const PolytileAsset asset = test::buildTestAsset(mesh, texture, 16);
  ASSERT_GT(asset.tile_count, 3u * 3u) << "too few tiles to need more than 2 x 2 a layer";
  const PolycellTables tables = buildPolycellTables(asset, &mesh);
  std::vector<glm::vec3> points;
  for (const SurfaceSample& sample : sampleSurface(mesh, 20000, 8))
    points.push_back(glm::vec3(sample.position));

  gpu::Context& context = test::sharedContext();
  PolycellResources layered(context, tables, asset);
  PolycellResources packed(context, tables, asset,
                           VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT, 3);
  const std::vector<GpuPolycellPoint> one_a_layer = GpuPolycellMapper(context, layered).map(points);
  const std::vector<GpuPolycellPoint> atlas = GpuPolycellMapper(context, packed).map(points);
  ASSERT_EQ(one_a_layer.size(), points.size());
  ASSERT_EQ(atlas.size(), points.size());
  size_t mapped = 0;
  std::vector<bool> tile_seen(asset.tile_count, false);
  float worst = 0.0f;
  for (size_t i = 0; i < points.size(); ++i) {
    const GpuPolycellPoint &a = one_a_layer[i], &b = atlas[i];
    ASSERT_EQ(a.kind, b.kind) << "point " << i;
    if (a.kind == PolycellKind::Unmapped) continue;
    ++mapped;
    ASSERT_EQ(a.tile, b.tile) << "point " << i;
    tile_seen[a.tile] = true;
    // The same texels, weighed by coordinates rounded in a layer of another size.
    const float difference = glm::length(glm::vec3(a.colour) - glm::vec3(b.colour));
    worst = std::max(worst, difference);
    EXPECT_LT(difference, 2e-3f) << "point " << i << " tile " << a.tile;
  }
  EXPECT_GT(mapped, points.size() * 99 / 100);
  // Tiles beyond the first layer's slots and in later rows are read.
  EXPECT_GT(std::count(tile_seen.begin(), tile_seen.end(), true), 9);
  std::printf("atlas: %u tiles, %zu mapped points, worst colour difference %.2g\n",
              asset.tile_count, mapped, worst);
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, PolycellGpu,
                         ::testing::Combine(::testing::Values("sphere", "bunny", "teapot"), ::testing::Values(16, 64)),
                         [](const auto& test_info) {
                           return std::get<0>(test_info.param) + "_" + std::to_string(std::get<1>(test_info.param));
                         });

}  // namespace
}  // namespace polytile
