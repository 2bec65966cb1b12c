#include <algorithm>
#include <bit>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "voxelize/voxelize.h"

namespace polytile {

VoxelBits::VoxelBits(glm::ivec3 voxel_dims) : dims(voxel_dims) {
  const uint64_t layer_bits = uint64_t(std::max(dims.x, 0)) * uint64_t(std::max(dims.y, 0));
  layer_words = (layer_bits + 31) / 32;
  words.assign(layer_words * uint64_t(std::max(dims.z, 0)), 0u);
}

uint64_t VoxelBits::count() const {
  uint64_t total = 0;
  for (uint32_t word : words) total += uint64_t(std::popcount(word));
  return total;
}

static int64_t abs64(int64_t value) { return value < 0 ? -value : value; }

bool triangleTouchesBox(const FixedTriangle& tri, const glm::i64vec3& cube, int64_t margin) {
  const int64_t half_size = kFixedPointScale / 2 + margin;
  const glm::i64vec3 centre = cube * kFixedPointScale + kFixedPointScale / 2;
  const glm::i64vec3 p[3] = {tri.a - centre, tri.b - centre, tri.c - centre};

  // Box face normals: the bounding boxes must overlap (closed: touching counts).
  for (int axis = 0; axis < 3; ++axis) {
    const int64_t lo = std::min({p[0][axis], p[1][axis], p[2][axis]});
    const int64_t hi = std::max({p[0][axis], p[1][axis], p[2][axis]});
    if (lo > half_size || hi < -half_size) return false;
  }
  // Triangle normal: the box must reach the triangle's plane.
  const glm::i64vec3 normal = voxel_detail::cross(p[1] - p[0], p[2] - p[0]);
  const int64_t plane_offset = voxel_detail::dot(normal, p[0]);
  const int64_t plane_radius = half_size * (abs64(normal.x) + abs64(normal.y) + abs64(normal.z));
  if (abs64(plane_offset) > plane_radius) return false;
  // Edge x box-axis directions.
  for (int e = 0; e < 3; ++e) {
    const glm::i64vec3 edge = p[(e + 1) % 3] - p[e];
    for (int axis = 0; axis < 3; ++axis) {
      glm::i64vec3 unit(0);
      unit[axis] = 1;
      const glm::i64vec3 direction = voxel_detail::cross(edge, unit);
      const int64_t radius =
          half_size * (abs64(direction.x) + abs64(direction.y) + abs64(direction.z));
      const int64_t d0 = voxel_detail::dot(direction, p[0]), d1 = voxel_detail::dot(direction, p[1]),
                    d2 = voxel_detail::dot(direction, p[2]);
      if (std::min({d0, d1, d2}) > radius || std::max({d0, d1, d2}) < -radius) return false;
    }
  }
  return true;
}

TriangleWalk planTriangleWalk(const FixedTriangle& tri, glm::ivec3 dims) {
  using namespace voxel_detail;
  TriangleWalk walk;
  const glm::i64vec3 normal = voxel_detail::cross(tri.b - tri.a, tri.c - tri.a);
  const glm::i64vec3 magnitude(abs64(normal.x), abs64(normal.y), abs64(normal.z));
  // Dominant axis, lowest index on ties; a degenerate triangle walks along z.
  walk.axis_w = 2;
  if (magnitude.x >= magnitude.y && magnitude.x >= magnitude.z && magnitude.x > 0) walk.axis_w = 0;
  else if (magnitude.y >= magnitude.z && magnitude.y > 0) walk.axis_w = 1;
  walk.axis_u = (walk.axis_w + 1) % 3;
  walk.axis_v = (walk.axis_w + 2) % 3;
  for (int axis = 0; axis < 3; ++axis) {
    const int64_t lo = std::min({tri.a[axis], tri.b[axis], tri.c[axis]});
    const int64_t hi = std::max({tri.a[axis], tri.b[axis], tri.c[axis]});
    walk.lo[axis] = int(std::max<int64_t>(0, firstVoxelTouching(lo)));
    walk.hi[axis] = int(std::min<int64_t>(dims[axis] - 1, lastVoxelTouching(hi)));
  }
  for (int axis = 0; axis < 3; ++axis)
    if (walk.lo[axis] > walk.hi[axis]) walk.hi = walk.lo - 1;  // outside the grid: no rows
  return walk;
}

// Calls visit(triangle) for every triangle of `mesh` in the fixed-point frame of `lattice`.
template <typename Visit>
static void forEachFixedTriangle(const SnappedMesh& mesh, Lattice lattice, Visit&& visit) {
  const int64_t offset = latticeOffset(lattice);
  for (const glm::uvec3& indices : mesh.triangles)
    visit(FixedTriangle{mesh.vertices[indices.x] + offset, mesh.vertices[indices.y] + offset,
                        mesh.vertices[indices.z] + offset});
}

VoxelBits voxelizeReference(const SnappedMesh& mesh, const Grid& grid, Lattice lattice) {
  const glm::ivec3 dims = latticeDims(grid, lattice);
  VoxelBits bits(dims);
  forEachFixedTriangle(mesh, lattice, [&](const FixedTriangle& tri) {
    const TriangleWalk walk = planTriangleWalk(tri, dims);
    for (int row = 0; row < walk.rowCount(); ++row)
      walkTriangleRow(tri, walk, row, [&](glm::ivec3 voxel) { bits.set(voxel.x, voxel.y, voxel.z); });
  });
  return bits;
}

VoxelBits voxelizeWithMargin(const SnappedMesh& mesh, const Grid& grid, Lattice lattice,
                             int64_t margin) {
  if (margin < 0 || margin >= kFixedPointScale / 2)
    throw std::invalid_argument("voxelizeWithMargin: margin outside [0, half a voxel)");
  if (margin == 0) return voxelizeReference(mesh, grid, lattice);
  constexpr int64_t kSmallBox = 512;  // voxels: test the whole grown bounding box
  const glm::ivec3 dims = latticeDims(grid, lattice);
  VoxelBits bits(dims);
  auto grow = [&](const FixedTriangle& tri, glm::ivec3 voxel) {
    if (!bits.test(voxel.x, voxel.y, voxel.z) &&
        triangleTouchesBox(tri, glm::i64vec3(voxel), margin))
      bits.set(voxel.x, voxel.y, voxel.z);
  };
  std::vector<glm::ivec3> touched;
  forEachFixedTriangle(mesh, lattice, [&](const FixedTriangle& tri) {
    glm::ivec3 lo, hi;  // the grown bounding box
    for (int axis = 0; axis < 3; ++axis) {
      const int64_t low = std::min({tri.a[axis], tri.b[axis], tri.c[axis]}) - margin;
      const int64_t high = std::max({tri.a[axis], tri.b[axis], tri.c[axis]}) + margin;
      lo[axis] = int(std::max<int64_t>(0, voxel_detail::firstVoxelTouching(low)));
      hi[axis] = int(std::min<int64_t>(dims[axis] - 1, voxel_detail::lastVoxelTouching(high)));
    }
    const glm::i64vec3 extent = glm::max(glm::i64vec3(hi - lo + 1), glm::i64vec3(0));
    if (extent.x * extent.y * extent.z <= kSmallBox) {  // a mapped mesh's triangles mostly
      for (int z = lo.z; z <= hi.z; ++z)
        for (int y = lo.y; y <= hi.y; ++y)
          for (int x = lo.x; x <= hi.x; ++x) grow(tri, {x, y, z});
      return;
    }
    // A voxel the grown predicate accepts holds a point within the margin (under a voxel) of
    // the triangle, so it is one of the 26 neighbours of a voxel the triangle touches: for a
    // large triangle the work grows with its touched voxels, not with its bounding box.
    touched.clear();
    const TriangleWalk walk = planTriangleWalk(tri, dims);
    for (int row = 0; row < walk.rowCount(); ++row)
      walkTriangleRow(tri, walk, row, [&](glm::ivec3 voxel) {
        bits.set(voxel.x, voxel.y, voxel.z);
        touched.push_back(voxel);
      });
    for (const glm::ivec3& voxel : touched)
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const glm::ivec3 n = voxel + glm::ivec3(dx, dy, dz);
            if (glm::all(glm::greaterThanEqual(n, lo)) && glm::all(glm::lessThanEqual(n, hi)))
              grow(tri, n);
          }
  });
  return bits;
}

Voxels voxelizeReference(const SnappedMesh& mesh, const Grid& grid,
                         const VoxelizeOptions& options) {
  Voxels voxels;
  if (options.cubes) voxels.cubes = voxelizeReference(mesh, grid, Lattice::Cubes);
  if (options.cells) voxels.cells = voxelizeReference(mesh, grid, Lattice::Cells);
  return voxels;
}

}  // namespace polytile
