// Data layout of the polycell include (shaders/polytile.glsl), shared by C++
// (host/mapping/polycell_tables.cpp) and GLSL: written once, checked by static_assert on the
// C++ side. An engine binds three descriptors in the set it names with POLYTILE_SET:
//
//   binding kPolytileUniformsBinding  uniform PolytileUniforms (std140): grid, offsets, sizes
//   binding kPolytileTablesBinding    usamplerBuffer (uniform texel buffer, R32G32_UINT): all
//                                     lookup tables, one after another, at the texel offsets
//                                     the uniforms give; a texel is two 32-bit words
//   binding kPolytileTilesBinding     sampler2DArray: the Wang tiles with gutters and mips
//
// Lookup of a point g in grid coordinates (cube edge = 1): the cell is the nearest lattice
// vertex v = round(g). Its brick (kPolytileBrickSize^3 lattice vertices) is found in the brick
// index; a brick with no surface cell is absent, so memory follows the surface, not the grid
// volume. The brick's texel for v is the cell's record itself, or kPolytileNoCell, so a lookup
// reads the record one fetch after the brick and the facelet's face and tile one after that.
// Where every brick is stored, brick b at index b (kPolytileEveryBrick: small grids, where the
// whole volume costs little), a shader may skip reading the brick index (POLYTILE_EVERY_BRICK).
#ifndef POLYTILE_POLYTILE_LAYOUT_H
#define POLYTILE_POLYTILE_LAYOUT_H

#ifdef __cplusplus
#include <cstdint>

#include <glm/glm.hpp>

namespace polytile::gpu {
using uint = uint32_t;
using vec4 = glm::vec4;
using ivec4 = glm::ivec4;
using uvec4 = glm::uvec4;
#define POLYTILE_CONSTANT inline constexpr
#else
#define POLYTILE_CONSTANT const
#endif

POLYTILE_CONSTANT uint kPolytileUniformsBinding = 0u;
POLYTILE_CONSTANT uint kPolytileTablesBinding = 1u;
POLYTILE_CONSTANT uint kPolytileTilesBinding = 2u;

// Lattice vertices per brick edge (a power of two) and its log2.
POLYTILE_CONSTANT uint kPolytileBrickSize = 8u;
POLYTILE_CONSTANT uint kPolytileBrickShift = 3u;
POLYTILE_CONSTANT uint kPolytileNoCell = 0xFFFFFFFFu;
// PolytileUniforms::offsets.x, flag bits: every brick is stored, in brick index order.
POLYTILE_CONSTANT uint kPolytileEveryBrick = 1u;

// Configuration word of an 8-cube pattern (cell_config.h bit order), held in cell records:
//   bits 0..3   cell class (CellClass: 3 Corner3 .. 8 Stair6b; 0..2 have no projection)
//   bit  4      complement (solid and empty swapped against the canonical pattern)
//   bits 5..13  the symmetry M (canonical -> cell) by columns: column j = sign * e_axis, with
//               axis in bits 5 + 3j .. 6 + 3j and sign (1 = negative) in bit 7 + 3j
//   bits 14..25 facelet mask: bit 4 * axis + quadrant set when the facelet on plane
//               q[axis] = 0 in that quadrant separates a solid octant from an empty one;
//               quadrant bit 0 = the lower other axis positive, bit 1 = the higher one
POLYTILE_CONSTANT uint kPolytileConfigClassMask = 0xFu;
POLYTILE_CONSTANT uint kPolytileConfigComplementBit = 4u;
POLYTILE_CONSTANT uint kPolytileConfigSymmetryShift = 5u;
POLYTILE_CONSTANT uint kPolytileConfigFaceletShift = 14u;

// The cells a shader's fragments map through (POLYTILE_CELLS, polytile_projection.glsl): a
// renderer that knows them for a draw (triangleCases in host/mapping/polycell_map.h) narrows
// the include to them, and a CPU device then runs only their code.
POLYTILE_CONSTANT uint kPolytileCellsFlat = 0u;    // direct records of Flat4b cells
POLYTILE_CONSTANT uint kPolytileCellsDirect = 1u;  // direct records, no Stair6b cell
POLYTILE_CONSTANT uint kPolytileCellsAny = 2u;     // any record (the default)

// A cell record is one texel, its brick's texel for the cell (uniforms.offsets.z):
//   x: bits 0..25 the configuration word of the cell whose projection is used (the target),
//      bits 26..27 kind, bits 28..29 merge axis and bit 30 merge side (1 = the target is the
//      cell's neighbour on the + side) of a rectangular cell; kPolytileNoCell where the cell has
//      no record
//   y: bits 0..25 index of the target's first facelet texel: its surface faces, one texel per
//      set bit of its facelet mask in bit order; bits 26..31 one bit per facelet direction
//      (2 axis + 1 for the normal -e_axis): set where the cell across that facelet's plane (one
//      step against the normal) has a record whose target has a facelet of the opposite
//      direction, a slab one cube thick (kPolytileSlabBand: elsewhere the band's second
//      mapping would weigh nothing, so the include does not look). A nearest record's y is
//      instead the index of its entry in the nearest table (uniforms.offsets.w): two texels,
//      (a y word as above, target lattice vertex x | y << 16) and (its z, 0).
// A direct record's target is its own cell, a rectangular one's the neighbour across its merge
// side: only the last resort (rare) reads a target, so a lookup reads one texel for the cell.
POLYTILE_CONSTANT uint kPolytileRecordConfigMask = 0x3FFFFFFu;
POLYTILE_CONSTANT uint kPolytileKindDirect = 0u;       // the cell's own projection
POLYTILE_CONSTANT uint kPolytileKindRectangular = 1u;  // trivial cell merged with a neighbour
POLYTILE_CONSTANT uint kPolytileKindNearest = 2u;      // last resort: nearest non-trivial cell
POLYTILE_CONSTANT uint kPolytileKindShift = 26u;
POLYTILE_CONSTANT uint kPolytileMergeAxisShift = 28u;
POLYTILE_CONSTANT uint kPolytileMergeSideBit = 30u;
POLYTILE_CONSTANT uint kPolytileNearestTexels = 2u;  // texels of a nearest table entry
POLYTILE_CONSTANT uint kPolytileFaceletBaseMask = 0x3FFFFFFu;
POLYTILE_CONSTANT uint kPolytileSlabShift = 26u;

// Facelet texels: x the facelet's surface face, y that face's stored tile (bits 0..23) | tile
// frame << 24 | rotation << 30 (face texel x = stored texel at x turned counter-clockwise
// `rotation` quarter turns about the centre). The tile frame is the face frame and the rotation
// in one: stored tile coordinate c (u, v) = 1/2 + sign_c * (p - centre)[axis_c] for a point p
// on the face, centre that of the face's solid cube, with axis_c in bits 3c..3c+1 and sign_c
// negative where bit 3c+2 is set (faceletTileWord in host/mapping/polycell_map.h), so the
// include neither builds the face's frame nor turns its coordinates.
POLYTILE_CONSTANT uint kPolytileTileMask = 0xFFFFFFu;
POLYTILE_CONSTANT uint kPolytileTileFrameShift = 24u;
POLYTILE_CONSTANT uint kPolytileRotationShift = 30u;

// Within this many level-0 texels of a tile corner, lookups read the texel circle of that
// radius around the corner, in the same direction (polytileStoredTexcoord / storedTexcoord).
// The texels along a tile edge are the edge's diamond in both tiles except the edge's end
// texel, which can only be one of the two diamonds meeting at the corner; bilinear reads
// within 1.5 texels of a corner reach it. Pinned to the circle, both tiles read the same texels
// on their shared edge, so the texture is continuous there up to the polycube vertex itself.
POLYTILE_CONSTANT float kPolytileCornerRadius = 1.5f;

// Thin parts: a side of a part thinner than a cube shares its cells with the other side, so
// where the face found faces away from the surface normal, the cell across that face's plane
// maps it instead. The two are blended rather than switched, so the texture stays continuous
// where the normal turns: the cell across weighs smoothstep in how far the found face faces
// away (cosine with the unit normal from -kPolytileAwayNear, weight 0, to -kPolytileAwayFar,
// weight 1) times smoothstep in how well the face across faces the normal's way (cosine from
// kPolytileAcrossLow, 0, to kPolytileAcrossHigh, 1).
POLYTILE_CONSTANT float kPolytileAwayNear = 0.3f;
POLYTILE_CONSTANT float kPolytileAwayFar = 0.7f;
POLYTILE_CONSTANT float kPolytileAcrossLow = -0.5f;
POLYTILE_CONSTANT float kPolytileAcrossHigh = 0.5f;
// Where the cell across projects onto the opposite face (a slab one cube thick: the face found
// is one side of it, the face across the other), the rim of the slab, whose normal is
// neither's, crosses the cell face between the two cells in the middle of the slab, and there
// the mapping jumps from one side to the other. Within kPolytileSlabBand cubes of that cell
// face the colour fades from one side into the other (weight 1/2 on the face itself), as far
// as the normal leaves the thin-part weights short of 1 (they take over where it faces a side).
POLYTILE_CONSTANT float kPolytileSlabBand = 0.2f;

struct PolytileUniforms {
  vec4 origin;     // xyz: object-space position of lattice vertex (0,0,0); w: 1 / cube size
  ivec4 lattice;   // xyz: lattice vertices per axis (cube dims + 1); w: up axis (0, 1, 2)
  ivec4 bricks;    // xyz: bricks per axis; w: number of surface faces
  ivec4 tiles;     // x: T, y: G, z: mip levels, w: stored tiles (layers)
  uvec4 offsets;   // x: flags (kPolytileEveryBrick); texel offsets in the tables: y brick
                   // index, z brick cells (the records), w the nearest table
  uvec4 offsets2;  // x: facelets, y: 0 (unused), z: total texels, w: tiles per atlas row:
                   // each array layer holds w x w stored tiles (1 unless there are more
                   // tiles than the device's array layers); tile t is in layer t / w^2, at
                   // column (t % w^2) % w and row (t % w^2) / w
};

#ifdef __cplusplus
static_assert(sizeof(PolytileUniforms) == 96, "std140 layout of PolytileUniforms");
}  // namespace polytile::gpu
#endif
#undef POLYTILE_CONSTANT

#endif  // POLYTILE_POLYTILE_LAYOUT_H
