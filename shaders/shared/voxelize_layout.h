// Data layout of voxelize.comp, shared by C++ (host/voxelize/voxelize_gpu.cpp) and GLSL:
// written once, std430, checked by static_assert in voxelize_gpu.cpp.
#ifndef POLYTILE_VOXELIZE_LAYOUT_H
#define POLYTILE_VOXELIZE_LAYOUT_H

#ifdef __cplusplus
#include <cstdint>

#include <glm/glm.hpp>

namespace polytile::gpu {
using uint = uint32_t;
using ivec4 = glm::ivec4;
#define POLYTILE_CONSTANT inline constexpr
#else
#define POLYTILE_CONSTANT const
#endif

// Invocations per workgroup; one invocation walks one item: kVoxelizeRowsPerItem rows (fewer
// at the end) of one triangle's voxel bounding box, rows along v of voxelize.comp's frame. A
// triangle has ceil(rows / kVoxelizeRowsPerItem) items: large ones are spread over many
// invocations, small ones pay their setup (loads, edge bounds) once for all their rows.
POLYTILE_CONSTANT uint kVoxelizeGroupSize = 64u;
POLYTILE_CONSTANT uint kVoxelizeRowsPerItem = 8u;

// An item is coded as (triangle << kVoxelizeRowBits) | first row, triangle within its chunk
// (loaded rather than searched for: lavapipe runs divergent loads one lane at a time). Rows
// are below kMaxGridDim + 1 < 2^11, so a chunk holds at most 2^21 triangles.
POLYTILE_CONSTANT uint kVoxelizeRowBits = 11u;
POLYTILE_CONSTANT uint kVoxelizeMaxChunkTriangles = 1u << (32u - kVoxelizeRowBits);

// Descriptor set 0 bindings.
POLYTILE_CONSTANT uint kVoxelizeTrianglesBinding = 0u;  // VoxelizeTriangle[triangle_count]
POLYTILE_CONSTANT uint kVoxelizeItemsBinding = 1u;      // uint[item_count]: item codes, in
                                                        // triangle order, per lattice
POLYTILE_CONSTANT uint kVoxelizeBitsBinding = 2u;       // uint words of layers [z_begin, z_end)
POLYTILE_CONSTANT uint kVoxelizeBindingCount = 3u;

// One triangle in fixed-point grid coordinates (SnappedMesh, before the lattice offset);
// .w unused. Coordinates are below 2^19, so int32 holds them; the shader widens to int64.
struct VoxelizeTriangle {
  ivec4 a;
  ivec4 b;
  ivec4 c;
};

// Push constants of one dispatch.
struct VoxelizePush {
  ivec4 dims;           // .xyz: voxels per axis of the lattice; .w: latticeOffset (fixed point)
  uint base_item;       // item of this dispatch's invocation 0, within the triangle chunk
  uint item_count;      // items of the triangle chunk (and lattice)
  uint triangle_count;  // triangles in the triangle chunk
  uint layer_words;     // 32-bit words per z layer (VoxelBits::layer_words)
  int z_begin;          // the bits binding holds layers [z_begin, z_end)
  int z_end;
  uint padding0;
  uint padding1;
};

#ifdef __cplusplus
}  // namespace polytile::gpu
#endif
#undef POLYTILE_CONSTANT

#endif  // POLYTILE_VOXELIZE_LAYOUT_H
