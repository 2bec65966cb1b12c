#pragma once
// Conservative voxelization (DESIGN §1): which closed cubes of the grid each triangle touches,
// for primal cubes and for dual cells, decided by exact integer predicates on the fixed-point
// lattice so the GPU and the CPU reference agree bit for bit.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "core/grid.h"

namespace polytile {

// One bit per voxel, x fastest, then y, then z. Each z layer is padded to whole 32-bit words
// so z slabs are word ranges (the GPU path splits work on layers).
struct VoxelBits {
  glm::ivec3 dims{0};
  uint64_t layer_words = 0;     // 32-bit words per z layer
  std::vector<uint32_t> words;  // dims.z * layer_words

  explicit VoxelBits(glm::ivec3 voxel_dims = glm::ivec3(0));
  // Bit within its z layer.
  uint64_t layerBit(int x, int y) const { return uint64_t(x) + uint64_t(dims.x) * uint64_t(y); }
  bool test(int x, int y, int z) const {
    const uint64_t bit = layerBit(x, y);
    return (words[uint64_t(z) * layer_words + (bit >> 5)] >> (bit & 31)) & 1u;
  }
  void set(int x, int y, int z) {
    const uint64_t bit = layerBit(x, y);
    words[uint64_t(z) * layer_words + (bit >> 5)] |= 1u << (bit & 31);
  }
  uint64_t count() const;
  bool operator==(const VoxelBits& other) const = default;
};

// Which lattice to voxelize: primal cubes (cube (i,j,k) = origin + [i, i+1] * s) or dual cells
// (cell of lattice vertex (i,j,k) = origin + [i - 1/2, i + 1/2] * s; dims + 1 of them per axis).
enum class Lattice { Cubes, Cells };

// Fixed-point offset that turns a lattice into "unit boxes [256 i, 256 (i + 1)]": dual cells
// are primal cubes of the mesh shifted by half a cube.
inline constexpr int64_t latticeOffset(Lattice lattice) {
  return lattice == Lattice::Cells ? kFixedPointScale / 2 : 0;
}
inline glm::ivec3 latticeDims(const Grid& grid, Lattice lattice) {
  return lattice == Lattice::Cells ? grid.dims + 1 : grid.dims;
}

struct Voxels {
  VoxelBits cubes;  // grid.dims
  VoxelBits cells;  // grid.dims + 1
};

// ---- the exact predicate and the candidate walk, shared in spirit with voxelize.comp.glsl ----

// Fixed-point triangle already offset into the lattice's frame.
struct FixedTriangle {
  glm::i64vec3 a, b, c;
};

// True iff the closed box [256 * cube - margin, 256 * (cube + 1) + margin] and the closed
// triangle intersect. Exact (separating axis theorem with the 13 axes, in 64-bit integers).
bool triangleTouchesBox(const FixedTriangle& tri, const glm::i64vec3& cube, int64_t margin = 0);

// The walk that makes work grow with touched voxels: rows of the triangle's bounding box
// along its second non-dominant axis, per row a range of columns, per column the few voxels
// along the dominant normal axis that the plane can reach.
struct TriangleWalk {
  int axis_w = 2, axis_u = 0, axis_v = 1;  // w = dominant normal axis
  glm::ivec3 lo{0}, hi{-1};               // inclusive voxel bounding box, clamped to dims
  int rowCount() const { return hi[axis_v] >= lo[axis_v] ? hi[axis_v] - lo[axis_v] + 1 : 0; }
};
TriangleWalk planTriangleWalk(const FixedTriangle& tri, glm::ivec3 dims);

// Calls visit(voxel) for every voxel of row `row` (0-based within the walk) that the triangle
// touches, in a fixed order.
template <typename Visit>
void walkTriangleRow(const FixedTriangle& tri, const TriangleWalk& walk, int row, Visit&& visit);

// ---- stages ----

struct VoxelizeOptions {
  bool cubes = true;  // voxelize primal cubes
  bool cells = true;  // voxelize dual cells
};

// CPU reference: the readable specification of the stage, single-threaded.
Voxels voxelizeReference(const SnappedMesh& mesh, const Grid& grid,
                         const VoxelizeOptions& options = {});
VoxelBits voxelizeReference(const SnappedMesh& mesh, const Grid& grid, Lattice lattice);

// The voxels whose boxes, grown by `margin` fixed-point units on every side, the snapped mesh
// touches: a superset of voxelizeReference (equal at margin 0). With a margin of at least the
// snapping error (half a unit) every point of the unsnapped mesh lies in a voxel it holds,
// which the lookup tables need (a point reads the record of the cell it lies in).
VoxelBits voxelizeWithMargin(const SnappedMesh& mesh, const Grid& grid, Lattice lattice,
                             int64_t margin);

}  // namespace polytile

#include "voxelize/voxelize_walk.inl"
