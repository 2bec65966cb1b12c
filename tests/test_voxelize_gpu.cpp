// voxelizeGpu against voxelizeReference, bit for bit, on both lattices: every shared mesh at
// several resolutions, hand-made triangles with exactly-touching cases, long rows, and the
// same work forced through tiny buffers, dispatches and item chunks, through the staging path
// of discrete GPUs, and through a GpuVoxelizer that reuses its buffers.
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "core/grid.h"
#include "support/test_support.h"
#include "vk/context.h"
#include "voxelize/voxelize.h"
#include "voxelize/voxelize_gpu.h"

namespace polytile {
namespace {

// "" when equal, else the counts and the first voxel that differs.
std::string difference(const VoxelBits& gpu, const VoxelBits& cpu) {
  if (gpu == cpu) return "";
  std::ostringstream out;
  out << "gpu " << gpu.count() << " voxels, cpu " << cpu.count();
  if (gpu.dims != cpu.dims) return out.str() + " (dims differ)";
  for (int z = 0; z < cpu.dims.z; ++z)
    for (int y = 0; y < cpu.dims.y; ++y)
      for (int x = 0; x < cpu.dims.x; ++x)
        if (gpu.test(x, y, z) != cpu.test(x, y, z)) {
          out << "; first difference at (" << x << ", " << y << ", " << z << "): gpu "
              << gpu.test(x, y, z) << ", cpu " << cpu.test(x, y, z);
          return out.str();
        }
  return out.str() + " (padding bits differ)";
}

// Both lattices agree with the reference; returns the GPU result.
Voxels expectSameAsReference(const SnappedMesh& mesh, const Grid& grid,
                             const VoxelizeGpuLimits& limits = {},
                             VoxelizeGpuStats* stats = nullptr) {
  const Voxels cpu = voxelizeReference(mesh, grid);
  Voxels gpu = voxelizeGpu(test::sharedContext(), mesh, grid, {}, limits, stats);
  EXPECT_EQ(difference(gpu.cubes, cpu.cubes), "") << "cubes";
  EXPECT_EQ(difference(gpu.cells, cpu.cells), "") << "cells";
  return gpu;
}

Grid cubeGrid(glm::ivec3 dims) {
  Grid grid;
  grid.dims = dims;
  return grid;
}

glm::i64vec3 fixed(glm::dvec3 p) {
  return glm::i64vec3(glm::round(p * double(kFixedPointScale)));
}

SnappedMesh triangles(const std::vector<std::array<glm::dvec3, 3>>& corners) {
  SnappedMesh mesh;
  for (const auto& tri : corners) {
    const uint32_t first = uint32_t(mesh.vertices.size());
    for (const glm::dvec3& p : tri) mesh.vertices.push_back(fixed(p));
    mesh.triangles.push_back({first, first + 1, first + 2});
  }
  return mesh;
}

class VoxelizeGpuMesh : public ::testing::TestWithParam<std::string> {};

TEST_P(VoxelizeGpuMesh, MatchesReferenceAtEveryResolution) {
  const Mesh mesh = test::loadSharedMesh(GetParam());
  for (int resolution : {16, 32, 64, 128}) {
    SCOPED_TRACE("resolution " + std::to_string(resolution));
    const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
    const Voxels gpu = expectSameAsReference(snapToLattice(mesh, grid), grid);
    EXPECT_GT(gpu.cubes.count(), 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, VoxelizeGpuMesh,
                         ::testing::ValuesIn(test::sharedMeshNames()),
                         [](const auto& param_info) { return param_info.param; });

TEST(VoxelizeGpu, OneTriangle) {
  const SnappedMesh mesh = triangles({{{{3.2, 4.1, 5.3}, {3.7, 4.2, 5.4}, {3.3, 4.8, 5.6}}}});
  const Voxels gpu = expectSameAsReference(mesh, cubeGrid({8, 8, 8}));
  EXPECT_EQ(gpu.cubes.count(), 1u);
  EXPECT_TRUE(gpu.cubes.test(3, 4, 5));
}

TEST(VoxelizeGpu, AxisAlignedFacesOnGridPlanes) {
  // A box whose faces lie on grid planes 2 and 9 (and, for the cells, on cell centre planes).
  SnappedMesh box;
  for (int i = 0; i < 8; ++i)
    box.vertices.push_back(fixed({i & 1 ? 9.0 : 2.0, i & 2 ? 9.0 : 2.0, i & 4 ? 9.0 : 2.0}));
  const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    box.triangles.push_back({q[0], q[1], q[2]});
    box.triangles.push_back({q[0], q[2], q[3]});
  }
  const Voxels gpu = expectSameAsReference(box, cubeGrid({12, 12, 12}));
  EXPECT_EQ(gpu.cubes.count(), uint64_t(9 * 9 * 9 - 5 * 5 * 5));  // cubes 1..9 minus 3..7
}

TEST(VoxelizeGpu, DegenerateTrianglesAndGridCorners) {
  const SnappedMesh mesh = triangles({
      {{{4, 4, 4}, {4, 4, 4}, {4, 4, 4}}},             // a point on a lattice vertex
      {{{1.5, 2, 3}, {6.5, 2, 3}, {4, 2, 3}}},         // a segment on a grid line
      {{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},             // on the grid's corner
      {{{10, 10, 10}, {10, 9.5, 10}, {9.5, 10, 10}}},  // on the far corner
  });
  expectSameAsReference(mesh, cubeGrid({10, 10, 10}));
}

TEST(VoxelizeGpu, LongDiagonalSliver) {
  const SnappedMesh mesh = triangles({{{{2.1, 2.3, 2.2}, {61.7, 61.9, 61.8}, {61.8, 61.9, 61.7}}}});
  const Voxels gpu = expectSameAsReference(mesh, cubeGrid({64, 64, 64}));
  EXPECT_GT(gpu.cubes.count(), 59u);
  EXPECT_LT(gpu.cubes.count(), 60u * 8u);
}

TEST(VoxelizeGpu, HugeTriangleWithLongRowsAt512) {
  const SnappedMesh mesh =
      triangles({{{{0.3, 0.2, 1.0}, {511.7, 3.1, 300.5}, {5.2, 511.9, 511.4}}}});
  VoxelizeGpuStats stats;
  const Voxels gpu = expectSameAsReference(mesh, cubeGrid({512, 512, 512}), {}, &stats);
  EXPECT_GT(gpu.cubes.count(), 100000u);
  EXPECT_LE(stats.items, 2u * 514u);  // items are rows (or blocks of rows): long, and few
}

TEST(VoxelizeGpu, RandomTrianglesWithExactContacts) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const glm::ivec3 dims(13, 11, 9);
  std::vector<std::array<glm::dvec3, 3>> corners;
  for (int trial = 0; trial < 2000; ++trial) {
    const double scale = trial % 3 == 0 ? 1.5 : (trial % 3 == 1 ? 5.0 : 12.0);
    const glm::dvec3 base(unit(rng) * 8, unit(rng) * 8, unit(rng) * 6);
    std::array<glm::dvec3, 3> tri;
    for (glm::dvec3& p : tri) {
      p = base + scale * glm::dvec3(unit(rng), unit(rng), unit(rng)) - scale / 2;
      if (trial % 5 == 0) p = glm::round(p);               // vertices on lattice points
      if (trial % 7 == 0) p.z = std::round(p.z);           // on grid planes
      if (trial % 11 == 0) p = glm::round(p * 2.0) / 2.0;  // on cell planes
      p = glm::clamp(p, glm::dvec3(0), glm::dvec3(dims));
    }
    corners.push_back(tri);
  }
  const SnappedMesh mesh = triangles(corners);
  // All at once, and one by one (an accident of one triangle can hide in the union).
  expectSameAsReference(mesh, cubeGrid(dims));
  for (size_t t = 0; t < 200; ++t) {
    const SnappedMesh single = triangles({corners[t]});
    ASSERT_EQ(difference(voxelizeGpu(test::sharedContext(), single, cubeGrid(dims), Lattice::Cells),
                         voxelizeReference(single, cubeGrid(dims), Lattice::Cells)),
              "")
        << "triangle " << t;
  }
}

TEST(VoxelizeGpu, ChunkedWorkGivesTheSameBits) {
  const Mesh mesh = test::loadSharedMesh("bunny");
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = 64});
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  VoxelizeGpuStats plain_stats, chunked_stats;
  const Voxels plain = expectSameAsReference(snapped, grid, {}, &plain_stats);
  EXPECT_EQ(plain_stats.triangle_chunks, 1u);
  EXPECT_EQ(plain_stats.layer_slabs, 2u);

  // Tiny buffers split the triangles and the bitset; tiny dispatches and item chunks split
  // the work further.
  const VoxelizeGpuLimits tiny{.max_buffer_bytes = 4096, .max_workgroups = 3, .max_items = 700};
  const Voxels chunked = expectSameAsReference(snapped, grid, tiny, &chunked_stats);
  EXPECT_TRUE(chunked.cubes == plain.cubes && chunked.cells == plain.cells);
  EXPECT_GT(chunked_stats.triangle_chunks, 10u);
  EXPECT_GT(chunked_stats.layer_slabs, 10u);
  EXPECT_GT(chunked_stats.dispatches, 2 * chunked_stats.triangle_chunks);
  EXPECT_EQ(chunked_stats.items, plain_stats.items);
}

// The shader sets exactly the voxels that pass triangleTouchesBox (it solves the test, it does
// not walk the reference's candidates): that is the reference's result only because the
// reference's walk reaches every voxel that passes. Check that premise by brute force.
TEST(VoxelizeGpu, ReferenceSetsExactlyTheVoxelsThatPassTheTest) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Grid grid = cubeGrid({9, 8, 7});
  uint64_t voxels = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::array<glm::dvec3, 3> tri;
    for (glm::dvec3& p : tri) {
      p = glm::dvec3(unit(rng) * 9, unit(rng) * 8, unit(rng) * 7);
      if (trial % 4 == 0) p = glm::round(p * 2.0) / 2.0;  // on grid and cell planes
      if (trial % 9 == 0) p = tri[0];                     // degenerate
    }
    const SnappedMesh mesh = triangles({tri});
    for (Lattice lattice : {Lattice::Cubes, Lattice::Cells}) {
      const VoxelBits reference = voxelizeReference(mesh, grid, lattice);
      const glm::ivec3 dims = latticeDims(grid, lattice);
      const int64_t offset = latticeOffset(lattice);
      const FixedTriangle fixed_tri{mesh.vertices[0] + offset, mesh.vertices[1] + offset,
                                    mesh.vertices[2] + offset};
      VoxelBits brute(dims);
      for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
          for (int x = 0; x < dims.x; ++x)
            if (triangleTouchesBox(fixed_tri, {x, y, z})) brute.set(x, y, z);
      ASSERT_EQ(difference(reference, brute), "") << "trial " << trial;
      voxels += brute.count();
    }
  }
  EXPECT_GT(voxels, 300u * 20u);
}

TEST(VoxelizeGpu, DegenerateAndThinTriangles) {
  SnappedMesh mesh = triangles({
      {{{2.5, 3.5, 0.5}, {2.5, 3.5, 11.5}, {2.5, 3.5, 6.0}}},   // a segment along z
      {{{0.5, 2.0, 4.0}, {11.0, 2.0, 4.0}, {5.0, 2.0, 4.0}}},   // along x, on grid planes
      {{{3.0, 0.2, 7.7}, {3.0, 11.9, 7.7}, {3.0, 11.9, 7.7}}},  // along y, a repeated vertex
      {{{1.1, 1.3, 1.7}, {10.3, 9.9, 10.1}, {5.7, 5.6, 5.9}}},  // a long, nearly flat sliver
  });
  // Triangles of 1 / 2 in the fixed-point lattice: the normal's dominant component is 1,
  // the plane's slab up to 3 cubes thick, and its depth range up to 5 voxels.
  for (int i = 0; i < 12; ++i) {
    const uint32_t first = uint32_t(mesh.vertices.size());
    const glm::i64vec3 p(300 + 200 * i, 900 + 150 * i, 1024 + 7 * i);
    mesh.vertices.push_back(p);
    mesh.vertices.push_back(p + glm::i64vec3(1, i % 3 == 0 ? 1 : 0, 600));
    mesh.vertices.push_back(p + glm::i64vec3(i % 2, 1, 2 * i - 500));
    mesh.triangles.push_back({first, first + 1, first + 2});
  }
  const Voxels gpu = expectSameAsReference(mesh, cubeGrid({12, 12, 12}));
  EXPECT_GT(gpu.cubes.count(), 30u);
}

TEST(VoxelizeGpu, StagingPathGivesTheSameBits) {
  // What a discrete GPU does (device-local buffers and copies), here on lavapipe.
  const Mesh mesh = test::loadSharedMesh("spot");
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = 48});
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  VoxelizeGpuStats stats;
  expectSameAsReference(snapped, grid, {.staging = true}, &stats);
  EXPECT_EQ(stats.submissions, 1u);
  expectSameAsReference(
      snapped, grid,
      {.max_buffer_bytes = 8192, .max_workgroups = 2, .max_items = 500, .staging = true}, &stats);
  EXPECT_GT(stats.triangle_chunks, 10u);
}

TEST(VoxelizeGpu, VoxelizerReusesItsBuffers) {
  const Mesh mesh = test::loadSharedMesh("bunny");
  const Grid small = makeGrid(meshBounds(mesh), {.resolution = 40});
  const Grid large = makeGrid(meshBounds(mesh), {.resolution = 96});
  const SnappedMesh small_mesh = snapToLattice(mesh, small);
  const SnappedMesh large_mesh = snapToLattice(mesh, large);
  const Voxels small_cpu = voxelizeReference(small_mesh, small);
  const Voxels large_cpu = voxelizeReference(large_mesh, large);

  GpuVoxelizer voxelizer(test::sharedContext());
  Voxels out;
  VoxelizeGpuStats stats;
  voxelizer.voxelize(small_mesh, small, {}, out, &stats);
  EXPECT_GT(stats.buffers_allocated, 0u);
  EXPECT_EQ(stats.submissions, 1u);
  EXPECT_EQ(difference(out.cubes, small_cpu.cubes), "");
  EXPECT_EQ(difference(out.cells, small_cpu.cells), "");
  // Same size again: nothing allocated. Larger: the buffers grow. Smaller again: the bits
  // that the larger run left in them must not show.
  voxelizer.voxelize(small_mesh, small, {}, out, &stats);
  EXPECT_EQ(stats.buffers_allocated, 0u);
  EXPECT_EQ(difference(out.cubes, small_cpu.cubes), "");
  voxelizer.voxelize(large_mesh, large, {}, out, &stats);
  EXPECT_GT(stats.buffers_allocated, 0u);
  EXPECT_EQ(difference(out.cubes, large_cpu.cubes), "");
  EXPECT_EQ(difference(out.cells, large_cpu.cells), "");
  voxelizer.voxelize(small_mesh, small, {}, out, &stats);
  EXPECT_EQ(stats.buffers_allocated, 0u);
  EXPECT_EQ(difference(out.cubes, small_cpu.cubes), "");
  EXPECT_EQ(difference(out.cells, small_cpu.cells), "");
  // A lattice left out comes back empty; the other is still right.
  voxelizer.voxelize(small_mesh, small, {.cubes = false, .cells = true}, out, &stats);
  EXPECT_TRUE(out.cubes.words.empty());
  EXPECT_EQ(difference(out.cells, small_cpu.cells), "");
  const Voxels returned = voxelizer.voxelize(large_mesh, large);
  EXPECT_TRUE(returned.cubes == large_cpu.cubes && returned.cells == large_cpu.cells);
}

TEST(VoxelizeGpu, OneLatticeAndOptions) {
  const Mesh mesh = test::loadSharedMesh("sphere");
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = 20});
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  gpu::Context& context = test::sharedContext();
  EXPECT_EQ(difference(voxelizeGpu(context, snapped, grid, Lattice::Cells),
                       voxelizeReference(snapped, grid, Lattice::Cells)),
            "");
  const Voxels cubes_only = voxelizeGpu(context, snapped, grid, {.cubes = true, .cells = false});
  EXPECT_EQ(difference(cubes_only.cubes, voxelizeReference(snapped, grid, Lattice::Cubes)), "");
  EXPECT_TRUE(cubes_only.cells.words.empty());
}

TEST(VoxelizeGpu, EmptyMeshGivesEmptyBitsets) {
  const Voxels voxels = voxelizeGpu(test::sharedContext(), SnappedMesh{}, cubeGrid({5, 6, 7}));
  EXPECT_EQ(voxels.cubes.dims, glm::ivec3(5, 6, 7));
  EXPECT_EQ(voxels.cells.dims, glm::ivec3(6, 7, 8));
  EXPECT_EQ(voxels.cubes.count() + voxels.cells.count(), 0u);
}

TEST(VoxelizeGpu, OutOfRangeInputIsAnErrorWithNumbers) {
  gpu::Context& context = test::sharedContext();
  const SnappedMesh outside = triangles({{{{1, 1, 1}, {2, 1, 1}, {1, 9, 1}}}});
  try {
    voxelizeGpu(context, outside, cubeGrid({8, 8, 8}));
    FAIL() << "expected polytile::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("2304"), std::string::npos) << error.what();
  }
  SnappedMesh bad_index = triangles({{{{1, 1, 1}, {2, 1, 1}, {1, 2, 1}}}});
  bad_index.triangles[0].z = 7;
  EXPECT_THROW(voxelizeGpu(context, bad_index, cubeGrid({8, 8, 8})), Error);
  EXPECT_THROW(voxelizeGpu(context, SnappedMesh{}, cubeGrid({kMaxGridDim + 1, 8, 8})), Error);
  // A buffer limit below one z layer cannot be met: say so instead of capping silently.
  const SnappedMesh one = triangles({{{{1, 1, 1}, {2, 1, 1}, {1, 2, 1}}}});
  try {
    voxelizeGpu(context, one, cubeGrid({64, 64, 8}), {}, {.max_buffer_bytes = 256});
    FAIL() << "expected polytile::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("512 bytes"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace polytile
