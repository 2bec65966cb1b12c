#pragma once
// The polycell mapping's lookup data and its CPU reference mapper (DESIGN §4). The tables are
// exactly what shaders/polytile.glsl reads (layout: shaders/shared/polytile_layout.h); the CPU
// mapper reads the same words, in double precision, so the GPU mapper and the renderer can be
// checked against it.
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "asset/asset.h"
#include "core/mesh.h"
#include "polycube/cell_config.h"
#include "polytile_layout.h"

namespace polytile {

// The configuration word of an 8-cube pattern (polytile_layout.h: class, complement, symmetry,
// facelet mask).
uint32_t polycellConfigWord(uint8_t pattern);
// The facelet mask alone (bits 4 * axis + quadrant).
uint32_t polycellFaceletMask(uint8_t pattern);

struct PolycellTableStats {
  uint64_t bricks = 0;             // bricks stored: those holding a record, or every brick
  uint64_t direct_cells = 0;       // surface cells (their own projection)
  uint64_t rectangular_cells = 0;  // trivial model cells merged with a face neighbour
  uint64_t nearest_cells = 0;      // trivial model cells with no non-trivial face neighbour
  uint64_t facelets = 0;           // facelet texels: a surface face of a direct cell's facelet each
  uint64_t bytes = 0;        // uniforms + tables
  uint64_t dense_bytes = 0;  // what one record per lattice vertex would take instead
};

struct PolycellTables {
  gpu::PolytileUniforms uniforms{};
  // All tables, at the texel offsets in `uniforms`: texel i is words 2i and 2i + 1.
  std::vector<uint32_t> words;
  PolycellTableStats stats;
};

struct PolycellTablesOptions {
  // Grids of at most this many bricks (8^3 lattice vertices each) store every brick, brick b at
  // index b (gpu::kPolytileEveryBrick: a shader may skip the brick index), 2 MiB of brick
  // cells at most: any grid of up to 64 cubes along its longest axis; finer ones (but the
  // flattest) store only the bricks around the surface. 0: only the bricks that hold a record.
  uint64_t every_brick_limit = 1024;
};

// The facelet tile word of a surface face (gpu::kPolytileTileFrameShift): its stored tile, its
// rotation and the tile frame the two make with the face's frame (faceFrame with `up_axis`).
// Throws polytile::Error for a tile index beyond kPolytileTileMask.
uint32_t faceletTileWord(uint32_t tile, int rotation, Direction direction, int up_axis);

// Builds the lookup data of an asset. With `mesh` (the mesh the asset was built from), every
// trivial cell the mesh touches or comes within 1/256 cube of (voxelizeWithMargin: every
// point of the unsnapped mesh, not only of the snapped one) gets a fallback record: a
// rectangular cell with a non-trivial face neighbour (priority 4b, 4a, 3, 5, then the others;
// ties by direction order -x, +x, -y, +y, -z, +z) or, failing that, the nearest non-trivial
// cell by breadth-first search over face neighbours. The cells the asset's polycube coordinates
// touch (the mesh's triangles over asset.polycube_positions) get the same. Without a mesh only
// surface cells have records. Throws polytile::Error when the tables would not fit 32-bit word
// offsets.
PolycellTables buildPolycellTables(const PolytileAsset& asset, const Mesh* mesh = nullptr,
                                   const PolycellTablesOptions& options = {});

enum class PolycellKind : uint8_t { Unmapped, Direct, Rectangular, Nearest };

struct PolycellPoint {
  PolycellKind kind = PolycellKind::Unmapped;
  glm::ivec3 cell{0};                       // lattice vertex whose record was read (round(g))
  glm::ivec3 target{0};                     // lattice vertex whose projection was used
  CellClass cell_class = CellClass::Empty;  // of the target
  glm::dvec3 surface{0.0};                  // projected point, grid coordinates
  uint32_t face = 0;                        // polycube surface face (extractSurface order)
  glm::dvec2 face_uv{0.0};  // in [0, 1]^2, the face's frame (faceFrame with the up axis)
  uint32_t tile = 0;        // stored tile (array layer)
  uint32_t rotation = 0;
  glm::dvec2 tile_uv{0.0};  // stored tile coordinates in [0, 1]^2, gutter excluded
  // d face_uv / d object position (glm: 3 columns, 2 rows), within the projection piece used.
  glm::dmat3x2 face_jacobian{0.0};
  int facelet_axis = 0;            // the face's axis
  glm::dvec3 facelet_normal{0.0};  // its outward unit normal
  bool other_side = false;         // mapped through the cell across (thin parts, see mapPoint)
  // The cell across the facelet's plane can map to the opposite face (a slab one cube thick):
  // the record's slab bit, which lets the include skip the slab band's second mapping elsewhere.
  bool slab_across = false;
  bool mapped() const { return kind != PolycellKind::Unmapped; }
};

// A point mapped through its own cell and, on a side of a part thinner than a cube (sharing
// its cells with the other side: the face found faces away from the surface normal), through
// the cell across that face's plane, where the surface faces its way, with the weight the
// colour gives the latter (the smoothsteps of gpu::kPolytileAwayNear .. kPolytileAcrossHigh):
// blended, not switched, so the texture stays continuous where the normal turns. Where the
// face across is opposite the face found (a slab one cube thick), what the two cells' weights
// leave to neither fades over gpu::kPolytileSlabBand across the cell face between them, so the
// colour is continuous there too (the two cells' weights on that face add up to 1).
struct ThinPartBlend {
  PolycellPoint own;
  PolycellPoint across;      // unmapped where it has no weight; other_side set
  double across_weight = 0;  // in [0, 1]
  // `own` lies within kPolytileSlabBand of the cell face towards the cell across, its normal
  // short of facing its face: where a slab's rim would fade (the reference looks across).
  bool slab_band = false;
  // The mapping that weighs more (`across` from weight 1/2): mapPoint's.
  const PolycellPoint& dominant() const { return across_weight >= 0.5 ? across : own; }
};

// Maps an object-space point through the tables (the reference for polytileTextureBlend in
// polytile.glsl). Without a normal (zero) only through its own cell.
ThinPartBlend mapPointBlend(const PolycellTables& tables, const glm::dvec3& object_position,
                            const glm::dvec3& normal);

// The mapping that weighs more (polytileTextureBlend's `dominant`; without a normal,
// polytileMap's).
PolycellPoint mapPoint(const PolycellTables& tables, const glm::dvec3& object_position,
                       const glm::dvec3& normal = glm::dvec3(0.0));

// mapPoint's kind, cells, class, surface point and facelet (axis, normal, other_side) alone:
// no face, tile or Jacobian, for moving points over the surface (polycube coordinates).
PolycellPoint mapSurfacePoint(const PolycellTables& tables, const glm::dvec3& object_position,
                              const glm::dvec3& normal = glm::dvec3(0.0));

// mapPoint's kind and face Jacobian (face_jacobian) alone, exactly, at each of a few points with
// one normal (a triangle's points, say), for the map's derivatives (polycube coordinates): no
// face, tile or face coordinates, and a point in the same flat cell as the first, both mapped
// through it alone (not across a thin part), takes the first's, as a flat cell's projection is
// orthographic and its Jacobian the same throughout. Throws polytile::Error for spans of
// different sizes.
struct PointJacobian {
  PolycellKind kind = PolycellKind::Unmapped;
  glm::dmat3x2 face_jacobian{0.0};
};
void mapPointJacobians(const PolycellTables& tables, std::span<const glm::dvec3> object_positions,
                       const glm::dvec3& normal, std::span<PointJacobian> jacobians);

// Per triangle of `mesh`, 1 where polytileTextureBlend may give the cell across a thin part
// weight (its second pass), 0 where no point inside the triangle can. A triangle is 1 where a
// cell its box of `mapped_positions` (the attribute the include maps; empty: the mesh's
// positions) reaches has a facelet that may face away from the normal there (vertexNormals
// interpolated: bounded by the corners' cosines and the least length of their blend), or a
// facelet with a slab bit whose band the box reaches, the normal possibly short of facing it.
// A renderer draws the 0s with polytileMap alone (render_polytile.frag, kThinParts), which
// lavapipe runs markedly faster than the blend's loop. Points outside the triangle (MSAA's
// pixel centres) are not covered.
std::vector<uint8_t> thinPartTriangles(const PolycellTables& tables, const Mesh& mesh,
                                       std::span<const glm::vec3> mapped_positions = {});

// What the polycell modes' shader must do for a triangle's fragments, cheapest first: a
// renderer draws each case with a pipeline specialized to it (render_polytile.frag's
// kThinParts and kCells), which a CPU device runs without the other cases' code.
enum class TriangleCase : uint8_t {
  FlatCells = 0,    // every cell reached is a direct record of a Flat4b cell: an orthographic
                    // projection (gpu::kPolytileCellsFlat)
  DirectCells = 1,  // direct records, no Stair6b cell (gpu::kPolytileCellsDirect)
  AnyCells = 2,     // fallbacks or Stair6b cells too, but no thin-part blend
  ThinPart = 3,     // the thin-part blend may weigh the cell across (thinPartTriangles)
};
inline constexpr int kTriangleCaseCount = 4;
// A case's specialization constants (render_polytile.frag, shade_points.comp): whether it
// takes the thin-part blend (kThinParts), and the cells it maps through (kCells: a
// gpu::kPolytileCells* value).
inline uint32_t thinPartsConstant(TriangleCase c) {
  return c == TriangleCase::ThinPart ? 1u : 0u;
}
inline uint32_t cellsConstant(TriangleCase c) {
  return c == TriangleCase::FlatCells     ? gpu::kPolytileCellsFlat
         : c == TriangleCase::DirectCells ? gpu::kPolytileCellsDirect
                                          : gpu::kPolytileCellsAny;
}

// Per triangle of `mesh`, its case: ThinPart where thinPartTriangles says 1, else by the
// records of every cell its box of `mapped_positions` (empty: the mesh's positions) reaches,
// the cells polytileMap may read for a point inside the triangle (the same box and margin).
std::vector<TriangleCase> triangleCases(const PolycellTables& tables, const Mesh& mesh,
                                        std::span<const glm::vec3> mapped_positions = {});

// Texture coordinate in the stored tile image (gutters included) of stored tile coordinates,
// pinned to the circle of gpu::kPolytileCornerRadius texels around a tile corner within it
// (the corner pin of polytileTexcoord).
inline glm::dvec2 storedTexcoord(const gpu::PolytileUniforms& uniforms, const glm::dvec2& tile_uv) {
  const double t = uniforms.tiles.x, g = uniforms.tiles.y;
  glm::dvec2 texels = tile_uv * t;
  const glm::dvec2 corner = glm::floor(tile_uv + 0.5) * t;
  const glm::dvec2 from_corner = texels - corner;
  const double distance_to_corner = glm::length(from_corner);
  const double radius = double(gpu::kPolytileCornerRadius);
  if (distance_to_corner > 0.0 && distance_to_corner < radius)
    texels = corner + from_corner * (radius / distance_to_corner);
  return (glm::dvec2(g) + texels) / (t + 2.0 * g);
}

}  // namespace polytile
