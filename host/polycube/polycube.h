#pragma once
// The polycube (DESIGN §2): solid fill of the voxelized mesh, correction, manifold repair and
// the extracted surface with its adjacency.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "core/grid.h"
#include "core/mesh.h"
#include "polycube/cell_config.h"
#include "voxelize/voxelize.h"

namespace polytile {

// How the conservative, filled polycube is thinned so the model crosses its surface.
enum class Correction {
  None,          // keep every cube the model touches, plus the fill
  Thesis,        // one pass of thesis 3.1.2: drop a touched cube if one of its surface-vertex
                 // corners has a dual cell the model misses (decided on the occupancy before)
  CentreInside,  // keep a touched cube iff its centre is inside by generalized winding number;
                 // where |w| is ambiguous (open meshes) the thesis rule decides
};
std::string_view correctionName(Correction correction);  // "none", "thesis", "centre-inside"
// Throws polytile::Error for an unknown name.
Correction parseCorrection(std::string_view name);

struct PolycubeOptions {
  Correction correction = Correction::CentreInside;
  // CentreInside: |w| >= inside_above keeps the cube, |w| <= outside_below drops it, values in
  // between defer to the thesis rule.
  double outside_below = 0.3;
  double inside_above = 0.7;
  // CentreInside: remove cubes only while they are simple for the (26, 6) topology of the
  // union of closed cubes, most-outside first, so correction never punches holes through
  // parts thinner than a cube (which would add handles) nor splits the polycube.
  bool preserve_topology = true;
  // CentreInside: afterwards, give every model cell left trivial (all 8 cubes solid or all
  // empty) a surface by adding (removing) one of its model-touching cubes next to the
  // polycube's boundary, then repair again; a few deterministic rounds.
  int trivial_cell_rounds = 4;
  bool manifold_repair = true;  // add cubes until every lattice vertex is manifold
  // CentreInside: where the corrected polycube has fewer handles (a lower Euler characteristic)
  // than the conservative shell after the manifold repair alone, the correction runs again
  // guarded against a part thinner than a cube (buildPolycube).
  bool guard_thin_sheets = true;
  int threads = 0;              // winding-number queries; 0 = hardware threads
};

// Solid cubes, one byte each, x fastest. Cubes outside the grid count as empty.
struct Occupancy {
  glm::ivec3 dims{0};
  std::vector<uint8_t> solid;

  explicit Occupancy(glm::ivec3 cube_dims = glm::ivec3(0))
      : dims(cube_dims), solid(size_t(cube_dims.x) * size_t(cube_dims.y) * size_t(cube_dims.z), 0) {}
  bool inside(glm::ivec3 cube) const {
    return glm::all(glm::greaterThanEqual(cube, glm::ivec3(0))) &&
           glm::all(glm::lessThan(cube, dims));
  }
  size_t index(glm::ivec3 cube) const {
    return size_t(cube.x) + size_t(dims.x) * (size_t(cube.y) + size_t(dims.y) * size_t(cube.z));
  }
  bool at(glm::ivec3 cube) const { return inside(cube) && solid[index(cube)]; }
  // Occupancy pattern of the 8 cubes around lattice vertex `vertex` (cell_config.h bit order).
  uint8_t pattern(glm::ivec3 vertex) const;
  uint64_t count() const;
};

// Face directions: +x, -x, +y, -y, +z, -z.
enum class Direction : uint8_t { PosX, NegX, PosY, NegY, PosZ, NegZ };
inline int directionAxis(Direction direction) { return int(direction) / 2; }
inline int directionSign(Direction direction) { return int(direction) % 2 == 0 ? 1 : -1; }

// The boundary of the union of solid cubes. Faces list their corners counter-clockwise seen
// from outside; edge k of a face joins its corners k and k + 1.
struct PolycubeSurface {
  struct Face {
    glm::ivec3 cube{0};  // the solid cube the face belongs to
    Direction direction = Direction::PosX;
    std::array<uint32_t, 4> vertices{};
    std::array<uint32_t, 4> edges{};
  };
  struct Edge {
    glm::ivec3 start{0};  // lattice vertex; the edge runs to start + unit(axis)
    uint8_t axis = 0;
    std::array<uint32_t, 2> faces{kNoFace, kNoFace};
    uint32_t extra_faces = 0;  // faces beyond two: non-zero only on a non-manifold surface
  };
  struct Vertex {
    glm::ivec3 lattice{0};
    uint8_t pattern = 0;  // occupancy of the 8 cubes around it
  };
  static constexpr uint32_t kNoFace = 0xFFFFFFFFu;

  std::vector<Face> faces;
  std::vector<Edge> edges;
  std::vector<Vertex> vertices;

  int64_t eulerCharacteristic() const {
    return int64_t(vertices.size()) - int64_t(edges.size()) + int64_t(faces.size());
  }
};

// True when adding or removing `cube` leaves the topology of the union of closed solid cubes
// unchanged: its solid 26-neighbours form one 26-component and the empty cubes of its 18-
// neighbourhood one 6-component adjacent to it (Bertrand & Malandain's characterization).
bool isSimpleCube(const Occupancy& occupancy, glm::ivec3 cube);

// Adds cubes, lattice vertex by lattice vertex in index order, until every vertex is manifold
// (each addition is the smallest that fixes its vertex). Returns the number of cubes added.
uint64_t repairManifold(Occupancy& occupancy);

// Extracts faces, edges and vertices in a deterministic order (cubes in index order, then
// directions in enum order).
PolycubeSurface extractSurface(const Occupancy& occupancy);

struct PolycubeStats {
  uint64_t model_cubes = 0;            // cubes the model touches (primal voxels)
  uint64_t filled_cubes = 0;           // after the solid fill
  uint64_t removed_by_correction = 0;
  uint64_t handles_cut = 0;            // non-simple removals that each cut one handle
  uint64_t added_by_repair = 0;
  uint64_t trivial_cell_fixes = 0;     // cubes added or removed to give model cells a surface
  uint64_t nonmanifold_before_repair = 0;
  uint64_t nonmanifold_vertices = 0;   // after repair: 0 when repair is on
  uint64_t cubes = 0;                  // final
  uint64_t model_cells = 0;            // dual cells the model touches
  uint64_t model_cells_trivial = 0;    // ... whose 8 cubes are all solid or all empty (set K)
  double model_area_in_trivial_cells = 0.0;  // fraction of the model's area in those cells
  uint64_t unmapped_surface_vertices = 0;    // surface vertices whose cell misses the model
  std::array<uint64_t, kCellClassCount> config_histogram{};  // surface vertices by class
  double winding_ms = 0.0;  // time spent on winding numbers (CentreInside)
  bool guarded_correction = false;  // the correction ran guarded (guard_thin_sheets)
};

struct Polycube {
  Grid grid;
  Occupancy occupancy;
  PolycubeSurface surface;
  PolycubeStats stats;
};

// Builds the polycube of `mesh` on `grid` from its voxelization (both lattices). Deterministic
// for any thread count.
Polycube buildPolycube(const Mesh& mesh, const Grid& grid, const Voxels& voxels,
                       const PolycubeOptions& options = {});

// Bytes the polycube of a grid needs at most (voxel bits, occupancy, fill queue, surface):
// checked against --max-memory before anything is allocated.
uint64_t polycubeMemoryEstimate(const Grid& grid);

// Writes the surface as an OBJ of quads in the mesh's object space (atomically).
void writePolycubeObj(const Polycube& polycube, const std::string& path);

}  // namespace polytile
