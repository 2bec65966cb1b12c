#pragma once
// Conservative voxelization on the GPU (DESIGN §1): shaders/voxelize.comp.glsl, one
// invocation per item (a block of up to 8 rows of one triangle's voxel bounding box), which
// solves the reference's separating-axis test as integer intervals. Same bits as
// voxelizeReference.
#include <cstdint>
#include <memory>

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
  uint32_t max_items = 0;       // items (triangle, row block) per triangle chunk (default: 2^31)
  // Copy through device-local buffers even where the device shares host memory (a CPU or
  // integrated device, which otherwise uses the host-visible buffers directly): the path a
  // discrete GPU takes, for tests on lavapipe.
  bool staging = false;
};

// What a run did, for tests and benchmarks.
struct VoxelizeGpuStats {
  uint64_t triangle_chunks = 0;  // uploads of triangles (shared by both lattices)
  uint64_t layer_slabs = 0;      // bitset slabs, summed over lattices
  uint64_t submissions = 0;      // submitAndWait calls (1 unless the bitsets exceed 512 MiB)
  uint64_t dispatches = 0;
  uint64_t items = 0;              // (triangle, row block) items, summed over lattices
  uint64_t buffers_allocated = 0;  // GPU buffers created by this run (0 when all were reused)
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

// voxelizeGpu for a program that voxelizes more than once: it keeps its GPU buffers between
// calls, growing them as needed. On lavapipe, fresh buffers cost more than the voxelization
// itself at high resolutions (the first touch of every page of a new allocation faults).
// Destroy it before its Context; like the Context, use it from one thread.
class GpuVoxelizer {
 public:
  explicit GpuVoxelizer(gpu::Context& context, const VoxelizeGpuLimits& limits = {});
  ~GpuVoxelizer();
  GpuVoxelizer(GpuVoxelizer&&) noexcept;
  GpuVoxelizer& operator=(GpuVoxelizer&&) noexcept;

  // As voxelizeGpu (same errors). The overload with `out` overwrites it, reusing its words'
  // storage; the lattices that options leave out come back empty.
  Voxels voxelize(const SnappedMesh& mesh, const Grid& grid, const VoxelizeOptions& options = {},
                  VoxelizeGpuStats* stats = nullptr);
  void voxelize(const SnappedMesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                Voxels& out, VoxelizeGpuStats* stats = nullptr);

 private:
  struct Scratch;
  gpu::Context* context_;
  VoxelizeGpuLimits limits_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace polytile
