// The CPU reference voxelizer on hand-made cases with known answers, and its walk against a
// brute-force scan of the whole bounding box.
#include <random>

#include <gtest/gtest.h>

#include "core/grid.h"
#include "support/test_support.h"
#include "voxelize/voxelize.h"

namespace polytile {
namespace {

FixedTriangle fixedTriangle(glm::dvec3 a, glm::dvec3 b, glm::dvec3 c) {
  auto fix = [](glm::dvec3 p) { return glm::i64vec3(glm::round(p * double(kFixedPointScale))); };
  return {fix(a), fix(b), fix(c)};
}

// All voxels of the grid that the exact predicate accepts.
VoxelBits bruteForce(const FixedTriangle& tri, glm::ivec3 dims) {
  VoxelBits bits(dims);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        if (triangleTouchesBox(tri, {x, y, z})) bits.set(x, y, z);
  return bits;
}

VoxelBits walked(const FixedTriangle& tri, glm::ivec3 dims) {
  VoxelBits bits(dims);
  const TriangleWalk walk = planTriangleWalk(tri, dims);
  for (int row = 0; row < walk.rowCount(); ++row)
    walkTriangleRow(tri, walk, row, [&](glm::ivec3 v) { bits.set(v.x, v.y, v.z); });
  return bits;
}

TEST(TriangleBox, TriangleInsideOneCubeTouchesOnlyIt) {
  const FixedTriangle tri = fixedTriangle({3.2, 4.1, 5.3}, {3.7, 4.2, 5.4}, {3.3, 4.8, 5.6});
  const VoxelBits bits = walked(tri, {8, 8, 8});
  EXPECT_EQ(bits.count(), 1u);
  EXPECT_TRUE(bits.test(3, 4, 5));
}

TEST(TriangleBox, TriangleOnAGridPlaneTouchesBothSides) {
  // z = 4 exactly: the closed cubes of layer 3 and of layer 4 both touch it.
  const FixedTriangle tri = fixedTriangle({1.5, 1.5, 4}, {2.5, 1.5, 4}, {1.5, 2.5, 4});
  const VoxelBits bits = walked(tri, {8, 8, 8});
  EXPECT_TRUE(bits.test(1, 1, 3));
  EXPECT_TRUE(bits.test(1, 1, 4));
  EXPECT_FALSE(bits.test(1, 1, 2));
  EXPECT_FALSE(bits.test(1, 1, 5));
  EXPECT_EQ(bits, bruteForce(tri, {8, 8, 8}));
}

TEST(TriangleBox, VertexExactlyOnACubeCornerTouchesAllEight) {
  const FixedTriangle tri = fixedTriangle({4, 4, 4}, {4, 4, 4}, {4, 4, 4});
  const VoxelBits bits = walked(tri, {8, 8, 8});
  EXPECT_EQ(bits.count(), 8u);
}

TEST(TriangleBox, PlaneJustMissingACornerDoesNotTouchIt) {
  // Plane x + y + z = 3 + 1/256 passes 1/256 beyond cube (0,0,0)'s far corner (1,1,1)?  No:
  // the corner (1,1,1) has x+y+z = 3 < 3 + 1/256, so cube (0,0,0) misses; cube (1,0,0) does not.
  const double k = 3.0 + 1.0 / 256.0;
  const FixedTriangle tri = fixedTriangle({k, 0, 0}, {0, k, 0}, {0, 0, k});
  EXPECT_FALSE(triangleTouchesBox(tri, {0, 0, 0}));
  EXPECT_TRUE(triangleTouchesBox(tri, {1, 0, 0}));
  const FixedTriangle touching = fixedTriangle({3, 0, 0}, {0, 3, 0}, {0, 0, 3});
  EXPECT_TRUE(triangleTouchesBox(touching, {0, 0, 0}));
}

TEST(TriangleBox, LongDiagonalSliverTouchesALineOfCubes) {
  const glm::ivec3 dims(64, 64, 64);
  const FixedTriangle tri = fixedTriangle({2.1, 2.3, 2.2}, {61.7, 61.9, 61.8}, {61.8, 61.9, 61.7});
  const VoxelBits bits = walked(tri, dims);
  EXPECT_EQ(bits, bruteForce(tri, dims));
  // A sliver along the main diagonal touches O(n) cubes, not O(n^2) or O(n^3).
  EXPECT_GT(bits.count(), 59u);
  EXPECT_LT(bits.count(), 60u * 8u);
}

TEST(TriangleBox, WalkEqualsBruteForceOnRandomTriangles) {
  std::mt19937 rng(12345);
  const glm::ivec3 dims(13, 11, 9);
  std::uniform_real_distribution<double> coordinate(0.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    // Mix sizes; snap some coordinates onto grid planes to exercise exact touching.
    const double scale = trial % 3 == 0 ? 1.5 : (trial % 3 == 1 ? 5.0 : 12.0);
    glm::dvec3 corner[3];
    const glm::dvec3 base(coordinate(rng) * 8, coordinate(rng) * 8, coordinate(rng) * 6);
    for (auto& p : corner) {
      p = base + scale * glm::dvec3(coordinate(rng), coordinate(rng), coordinate(rng)) - scale / 2;
      if (trial % 5 == 0) p = glm::round(p);
      if (trial % 7 == 0) p.z = std::round(p.z);
      p = glm::clamp(p, glm::dvec3(0), glm::dvec3(dims));
    }
    const FixedTriangle tri = fixedTriangle(corner[0], corner[1], corner[2]);
    ASSERT_EQ(walked(tri, dims), bruteForce(tri, dims)) << "trial " << trial;
  }
}

TEST(TriangleBox, PredicateAgreesWithPointSamples) {
  // Any point of the triangle strictly inside a cube proves contact; the predicate must agree.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    glm::dvec3 p[3];
    for (auto& q : p) q = glm::dvec3(unit(rng), unit(rng), unit(rng)) * 6.0 + 1.0;
    const FixedTriangle tri = fixedTriangle(p[0], p[1], p[2]);
    const glm::dvec3 a = glm::dvec3(tri.a) / 256.0, b = glm::dvec3(tri.b) / 256.0,
                     c = glm::dvec3(tri.c) / 256.0;
    for (int s = 0; s < 200; ++s) {
      double r1 = unit(rng), r2 = unit(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      const glm::dvec3 q = a + r1 * (b - a) + r2 * (c - a);
      const glm::dvec3 cell = glm::floor(q);
      if (glm::any(glm::lessThan(glm::abs(q - cell - 0.5), glm::dvec3(1e-9)))) continue;
      ASSERT_TRUE(triangleTouchesBox(tri, glm::i64vec3(cell))) << trial;
    }
  }
}

TEST(VoxelizeReference, BoxOnGridPlanesTouchesTheShellOnBothSides) {
  const int n = 8;
  const Mesh box = test::axisAlignedBox({-1.0f, 0.5f, 2.0f}, {3.0f, 4.5f, 6.0f});
  const Grid grid = makeGrid(meshBounds(box), {.resolution = n});
  ASSERT_EQ(grid.dims, glm::ivec3(n + 4));
  const Voxels voxels = voxelizeReference(snapToLattice(box, grid), grid);
  // Faces lie on planes 2 and n + 2: cubes 1..n+2 touch, those 3..n miss the surface.
  EXPECT_EQ(voxels.cubes.count(), uint64_t((n + 2) * (n + 2) * (n + 2) - (n - 2) * (n - 2) * (n - 2)));
  // Dual cells: the surface lies on cell centre planes; cells 2..n+2 along an axis touch it,
  // those strictly inside (3..n+1 on every axis) miss.
  EXPECT_EQ(voxels.cells.count(), uint64_t((n + 1) * (n + 1) * (n + 1) - (n - 1) * (n - 1) * (n - 1)));
}

TEST(TriangleBox, MarginGrowsTheBoxOnEverySide) {
  // A triangle one fixed-point unit beyond each face of cube (3, 3, 3) in turn.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      glm::dvec3 a(3.5), b(3.5), c(3.5);
      const double beyond = side ? 4.0 + 1.0 / 256.0 : 3.0 - 1.0 / 256.0;
      a[axis] = b[axis] = c[axis] = beyond;
      b[(axis + 1) % 3] += 0.25;
      c[(axis + 2) % 3] += 0.25;
      const FixedTriangle tri = fixedTriangle(a, b, c);
      EXPECT_FALSE(triangleTouchesBox(tri, {3, 3, 3})) << axis << side;
      EXPECT_TRUE(triangleTouchesBox(tri, {3, 3, 3}, 1)) << axis << side;
    }
}

TEST(VoxelizeWithMargin, EqualsTheGrownPredicateOverTheWholeGrid) {
  // Small triangles (the grown bounding box tested whole) and large ones (the neighbours of
  // the walked voxels), against a scan of every voxel.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Grid grid;
  grid.dims = glm::ivec3(20, 18, 22);
  for (const double size : {0.6, 3.0, 15.0}) {
    SnappedMesh mesh;
    for (int t = 0; t < 40; ++t) {
      const glm::dvec3 corner =
          glm::dvec3(unit(rng), unit(rng), unit(rng)) * (glm::dvec3(grid.dims) - size);
      for (int k = 0; k < 3; ++k)
        mesh.vertices.push_back(
            glm::i64vec3(glm::round((corner + glm::dvec3(unit(rng), unit(rng), unit(rng)) * size) *
                                    double(kFixedPointScale))));
      mesh.triangles.push_back(glm::uvec3(3 * t, 3 * t + 1, 3 * t + 2));
    }
    for (const int64_t margin : {1, 5}) {
      const VoxelBits grown = voxelizeWithMargin(mesh, grid, Lattice::Cubes, margin);
      VoxelBits expected(grid.dims);
      for (const glm::uvec3& t : mesh.triangles) {
        const FixedTriangle tri{mesh.vertices[t.x], mesh.vertices[t.y], mesh.vertices[t.z]};
        for (int z = 0; z < grid.dims.z; ++z)
          for (int y = 0; y < grid.dims.y; ++y)
            for (int x = 0; x < grid.dims.x; ++x)
              if (triangleTouchesBox(tri, {x, y, z}, margin)) expected.set(x, y, z);
      }
      EXPECT_EQ(grown, expected) << "size " << size << " margin " << margin;
      EXPECT_GT(grown.count(), voxelizeReference(mesh, grid, Lattice::Cubes).count()) << size;
    }
  }
  EXPECT_THROW(voxelizeWithMargin({}, grid, Lattice::Cubes, kFixedPointScale / 2),
               std::invalid_argument);
}

// Points of the unsnapped mesh lie within half a fixed-point unit of the snapped triangles, so
// the cell a point rounds to can be one the snapped mesh only comes near; the margin holds it.
TEST(VoxelizeWithMargin, HoldsTheCellOfEveryPointOfTheUnsnappedMesh) {
  const Mesh mesh = test::loadSharedMesh("wingnut");
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = 64});
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  const VoxelBits exact = voxelizeReference(snapped, grid, Lattice::Cells);
  const VoxelBits grown = voxelizeWithMargin(snapped, grid, Lattice::Cells, 1);
  EXPECT_EQ(voxelizeWithMargin(snapped, grid, Lattice::Cells, 0), exact);
  for (size_t w = 0; w < exact.words.size(); ++w) ASSERT_EQ(exact.words[w] & ~grown.words[w], 0u);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  uint64_t points = 0, missed_exact = 0, missed_grown = 0;
  for (const glm::uvec3& tri : mesh.triangles) {
    const glm::dvec3 a = grid.toGrid(glm::dvec3(mesh.positions[tri.x]));
    const glm::dvec3 b = grid.toGrid(glm::dvec3(mesh.positions[tri.y]));
    const glm::dvec3 c = grid.toGrid(glm::dvec3(mesh.positions[tri.z]));
    for (int s = 0; s < 64; ++s) {
      double r1 = unit(rng), r2 = unit(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      const glm::ivec3 cell(glm::floor(a + r1 * (b - a) + r2 * (c - a) + 0.5));
      ++points;
      missed_exact += !exact.test(cell.x, cell.y, cell.z);
      missed_grown += !grown.test(cell.x, cell.y, cell.z);
    }
  }
  std::printf(
      "wingnut 64: %llu points, %llu in cells only the margin holds, %llu cells grown of %llu\n",
      (unsigned long long)points, (unsigned long long)missed_exact,
      (unsigned long long)(grown.count() - exact.count()), (unsigned long long)exact.count());
  EXPECT_EQ(missed_grown, 0u);
  EXPECT_GT(missed_exact, 0u);  // the case the margin is for does occur on this mesh
}

}  // namespace
}  // namespace polytile
