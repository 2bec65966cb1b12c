#pragma once
// The cube grid a polycube lives on (DESIGN §1) and the fixed-point lattice that makes the
// voxelization predicates exact.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "core/mesh.h"

namespace polytile {

// Fixed-point units per cube edge: vertices snap to 1/256 of a cube, so the products of three
// coordinate differences in the plane test stay below 2^60 for grids up to kMaxGridDim.
inline constexpr int64_t kFixedPointScale = 256;
// Largest --resolution, and the largest grid dimension it can produce (2 cubes margin a side).
inline constexpr int kMaxResolution = 1024;
inline constexpr int kGridMargin = 2;
inline constexpr int kMaxGridDim = kMaxResolution + 2 * kGridMargin;

struct GridOptions {
  int resolution = 32;    // cubes along the longest axis of the bounding box
  double cube_size = 0.0; // > 0: use this cube edge length instead of `resolution`
};

struct Grid {
  glm::dvec3 origin{0.0};  // world position of lattice vertex (0,0,0)
  double cube_size = 1.0;  // s
  glm::ivec3 dims{0};      // cubes per axis; lattice vertices are dims + 1 per axis

  size_t cubeCount() const { return size_t(dims.x) * size_t(dims.y) * size_t(dims.z); }
  glm::dvec3 toGrid(const glm::dvec3& p) const { return (p - origin) / cube_size; }
  glm::dvec3 toWorld(const glm::dvec3& g) const { return origin + g * cube_size; }
};

// origin = bbox_min - 2s, dims = ceil(extent / s) + 4 per axis (DESIGN §1), so faces of the
// bounding box lie exactly on grid planes. Throws polytile::Error for a resolution outside
// [1, kMaxResolution], a cube size that gives more than kMaxGridDim cubes on an axis, or a
// mesh whose extent is too small against its coordinates for the fixed-point lattice.
Grid makeGrid(const Bounds& bounds, const GridOptions& options);

// Mesh vertices in fixed-point grid coordinates: round((p - origin) / s * kFixedPointScale).
// Every coordinate lies in [0, dims * kFixedPointScale].
struct SnappedMesh {
  std::vector<glm::i64vec3> vertices;
  std::vector<glm::uvec3> triangles;
};
SnappedMesh snapToLattice(const Mesh& mesh, const Grid& grid);

}  // namespace polytile
