#pragma once
// Conservative voxelization on the GPU (DESIGN §1): shaders/voxelize.comp.glsl, one
// invocation per (triangle, row) of the reference walk. Same bits as voxelizeReference.
#include <cstdint>

#include "voxelize/voxelize.h"

namespace polytile {

namespace gpu {
class Context;
}

// How the GPU voxelizer splits its work. Zero fields take the device's limits; tests set
// small values to exercise every split.
struct VoxelizeGpuLimits {
  // Largest storage buffer binding (default: maxStorageBufferRange, capped by the largest
  // allocation). The bitset is split into slabs of whole z layers, the triangles into chunks.
  uint64_t max_buffer_bytes = 0;
  uint32_t max_workgroups = 0;  // per dispatch (default: maxComputeWorkGroupCount[0])
  uint32_t max_items = 0;       // (triangle, row) items per triangle chunk (default: 2^31)
};

// What a run did, for tests and benchmarks.
struct VoxelizeGpuStats {
  uint64_t triangle_chunks = 0;  // uploads of triangles (shared by both lattices)
  uint64_t layer_slabs = 0;      // bitset slabs, summed over lattices (one submission each)
  uint64_t dispatches = 0;
  uint64_t items = 0;  // (triangle, row) items, summed over lattices
};

// Same result as voxelizeReference, bit for bit; both lattices from one upload of the
// triangles. Preconditions of SnappedMesh: indices in range, coordinates in
// [0, dims * kFixedPointScale] (else polytile::Error). Throws polytile::Error, with the
// numbers, when the grid exceeds kMaxGridDim or the work cannot be split within the device
// limits; VulkanError when the device fails (out of memory, lost).
Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options = {});
VoxelBits voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                      Lattice lattice);

// The same with explicit limits; fills *stats when given.
Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options, const VoxelizeGpuLimits& limits,
                   VoxelizeGpuStats* stats = nullptr);

}  // namespace polytile
