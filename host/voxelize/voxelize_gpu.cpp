#include "voxelize/voxelize_gpu.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "vk/buffer.h"
#include "vk/context.h"
#include "vk/pipeline.h"
#include "voxelize_layout.h"

namespace polytile {
namespace {

using gpu::VoxelizePush;
using gpu::VoxelizeTriangle;

// std430 layouts of shaders/shared/voxelize_layout.h, as the shader sees them.
static_assert(sizeof(VoxelizeTriangle) == 48);
static_assert(offsetof(VoxelizeTriangle, a) == 0 && offsetof(VoxelizeTriangle, b) == 16 &&
              offsetof(VoxelizeTriangle, c) == 32);
static_assert(sizeof(VoxelizePush) == 48);
static_assert(offsetof(VoxelizePush, dims) == 0 && offsetof(VoxelizePush, base_item) == 16 &&
              offsetof(VoxelizePush, item_count) == 20 &&
              offsetof(VoxelizePush, triangle_count) == 24 &&
              offsetof(VoxelizePush, layer_words) == 28 && offsetof(VoxelizePush, z_begin) == 32 &&
              offsetof(VoxelizePush, z_end) == 36);

constexpr uint32_t kDefaultMaxItems = 1u << 31;  // base_item + invocation stays below 2^32

// One lattice to voxelize: its per-triangle row counts and z ranges come from the same
// planTriangleWalk the reference uses, so the prefix sums the shader searches match it.
struct LatticeJob {
  Lattice lattice = Lattice::Cubes;
  glm::ivec3 dims{0};
  int64_t offset = 0;
  std::vector<uint32_t> rows;               // per triangle
  std::vector<std::array<int, 2>> z_range;  // per triangle: voxel z [lo, hi]
};

struct TriangleChunk {
  size_t first = 0, count = 0;
  std::vector<uint64_t> items;              // per lattice job
  std::vector<std::array<int, 2>> z_range;  // per lattice job: union over the chunk
  gpu::Buffer triangles;
  std::vector<gpu::Buffer> first_items;  // per lattice job
  std::vector<VkDescriptorSet> sets;     // per lattice job
};

std::string vectorString(const glm::i64vec3& v) {
  return "(" + std::to_string(v.x) + ", " + std::to_string(v.y) + ", " + std::to_string(v.z) + ")";
}

std::vector<VoxelizeTriangle> fixedTriangles(const SnappedMesh& mesh, const Grid& grid) {
  const glm::i64vec3 top = glm::i64vec3(grid.dims) * kFixedPointScale;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const glm::i64vec3& p = mesh.vertices[i];
    if (glm::any(glm::lessThan(p, glm::i64vec3(0))) || glm::any(glm::greaterThan(p, top)))
      throw Error("voxelizeGpu: vertex " + std::to_string(i) + " at fixed-point " +
                  vectorString(p) + " lies outside the grid's range [0, " + vectorString(top) +
                  "]");
  }
  std::vector<VoxelizeTriangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3 index = mesh.triangles[t];
    if (std::max({index.x, index.y, index.z}) >= mesh.vertices.size())
      throw Error("voxelizeGpu: triangle " + std::to_string(t) + " indexes past the " +
                  std::to_string(mesh.vertices.size()) + " vertices");
    // Below 2^19 (kMaxGridDim * 256), so int32 holds every coordinate.
    const auto corner = [&](uint32_t v) { return glm::ivec4(glm::ivec3(mesh.vertices[v]), 0); };
    triangles.push_back({corner(index.x), corner(index.y), corner(index.z)});
  }
  return triangles;
}

LatticeJob planLattice(Lattice lattice, const Grid& grid, const SnappedMesh& mesh) {
  LatticeJob job;
  job.lattice = lattice;
  job.dims = latticeDims(grid, lattice);
  job.offset = latticeOffset(lattice);
  job.rows.resize(mesh.triangles.size());
  job.z_range.resize(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3 index = mesh.triangles[t];
    const FixedTriangle tri{mesh.vertices[index.x] + job.offset,
                            mesh.vertices[index.y] + job.offset,
                            mesh.vertices[index.z] + job.offset};
    const TriangleWalk walk = planTriangleWalk(tri, job.dims);
    job.rows[t] = uint32_t(walk.rowCount());
    job.z_range[t] = {walk.lo.z, walk.hi.z};
  }
  return job;
}

// Greedy split into chunks whose triangle buffer fits `max_buffer_bytes` and whose item
// count fits `max_items` for every lattice.
std::vector<TriangleChunk> splitTriangles(const std::vector<LatticeJob>& jobs,
                                          size_t triangle_count, uint64_t max_buffer_bytes,
                                          uint64_t max_items) {
  const uint64_t max_triangles = max_buffer_bytes / sizeof(VoxelizeTriangle);
  if (max_triangles == 0)
    throw Error("voxelizeGpu: a storage buffer of " + std::to_string(max_buffer_bytes) +
                " bytes cannot hold one " + std::to_string(sizeof(VoxelizeTriangle)) +
                "-byte triangle");
  std::vector<TriangleChunk> chunks;
  const auto start = [&](size_t first) {
    TriangleChunk chunk;
    chunk.first = first;
    chunk.items.assign(jobs.size(), 0);
    chunk.z_range.assign(jobs.size(), {INT32_MAX, INT32_MIN});
    chunks.push_back(std::move(chunk));
  };
  for (size_t t = 0; t < triangle_count; ++t) {
    bool fits = !chunks.empty() && chunks.back().count < max_triangles;
    for (size_t j = 0; j < jobs.size(); ++j) {
      if (jobs[j].rows[t] > max_items)
        throw Error("voxelizeGpu: triangle " + std::to_string(t) + " has " +
                    std::to_string(jobs[j].rows[t]) + " rows, more than the " +
                    std::to_string(max_items) + " items a dispatch chunk may hold");
      if (fits && chunks.back().items[j] + jobs[j].rows[t] > max_items) fits = false;
    }
    if (!fits) start(t);
    TriangleChunk& chunk = chunks.back();
    ++chunk.count;
    for (size_t j = 0; j < jobs.size(); ++j) {
      chunk.items[j] += jobs[j].rows[t];
      if (jobs[j].rows[t] > 0) {
        chunk.z_range[j][0] = std::min(chunk.z_range[j][0], jobs[j].z_range[t][0]);
        chunk.z_range[j][1] = std::max(chunk.z_range[j][1], jobs[j].z_range[t][1]);
      }
    }
  }
  return chunks;
}

std::vector<VoxelBits> voxelizeLattices(gpu::Context& context, const SnappedMesh& mesh,
                                        const Grid& grid, const std::vector<Lattice>& lattices,
                                        const VoxelizeGpuLimits& limits, VoxelizeGpuStats* stats) {
  if (glm::any(glm::lessThan(grid.dims, glm::ivec3(1))) ||
      glm::any(glm::greaterThan(grid.dims, glm::ivec3(kMaxGridDim))))
    throw Error("voxelizeGpu: grid of " + vectorString(glm::i64vec3(grid.dims)) +
                " cubes; each axis must be in [1, " + std::to_string(kMaxGridDim) + "]");
  VoxelizeGpuStats local_stats;
  VoxelizeGpuStats& counts = stats ? *stats : local_stats;
  counts = {};

  std::vector<VoxelBits> results;
  for (Lattice lattice : lattices) results.emplace_back(latticeDims(grid, lattice));
  const std::vector<VoxelizeTriangle> triangles = fixedTriangles(mesh, grid);
  if (triangles.empty() || lattices.empty()) return results;

  const VkPhysicalDeviceLimits& device_limits = context.limits();
  uint64_t max_buffer_bytes =
      std::min<uint64_t>(device_limits.maxStorageBufferRange, context.maxAllocationSize());
  if (limits.max_buffer_bytes)
    max_buffer_bytes = std::min(max_buffer_bytes, limits.max_buffer_bytes);
  const uint32_t max_workgroups =
      limits.max_workgroups
          ? std::min(limits.max_workgroups, device_limits.maxComputeWorkGroupCount[0])
          : device_limits.maxComputeWorkGroupCount[0];
  const uint64_t max_items =
      limits.max_items ? std::min(limits.max_items, kDefaultMaxItems) : kDefaultMaxItems;

  std::vector<LatticeJob> jobs;
  for (Lattice lattice : lattices) jobs.push_back(planLattice(lattice, grid, mesh));
  std::vector<TriangleChunk> chunks =
      splitTriangles(jobs, triangles.size(), max_buffer_bytes, max_items);

  // Bitset slabs of whole z layers, one buffer pair reused by every slab of every lattice.
  std::vector<int> slab_layers(jobs.size());
  uint64_t slab_bytes_max = 0;
  for (size_t j = 0; j < jobs.size(); ++j) {
    const uint64_t layer_bytes = results[j].layer_words * sizeof(uint32_t);
    const uint64_t layers = max_buffer_bytes / layer_bytes;
    if (layers == 0)
      throw Error("voxelizeGpu: one z layer of " + std::to_string(jobs[j].dims.x) + " x " +
                  std::to_string(jobs[j].dims.y) + " voxels needs " + std::to_string(layer_bytes) +
                  " bytes, more than a storage buffer may hold (" +
                  std::to_string(max_buffer_bytes) + ")");
    slab_layers[j] = int(std::min<uint64_t>(layers, uint64_t(jobs[j].dims.z)));
    slab_bytes_max = std::max(slab_bytes_max, uint64_t(slab_layers[j]) * layer_bytes);
  }
  const gpu::Buffer bits(context, slab_bytes_max, gpu::MemoryDomain::Device,
                         VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                             VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  const gpu::Buffer readback(context, slab_bytes_max, gpu::MemoryDomain::Readback,
                             VK_BUFFER_USAGE_TRANSFER_DST_BIT);

  const gpu::ComputePipeline& pipeline = context.computePipeline(
      "voxelize.comp", gpu::kVoxelizeBindingCount, uint32_t(sizeof(VoxelizePush)));
  gpu::DescriptorPool pool(context, uint32_t(chunks.size() * jobs.size()),
                           uint32_t(chunks.size() * jobs.size() * gpu::kVoxelizeBindingCount));
  for (TriangleChunk& chunk : chunks) {
    chunk.triangles =
        gpu::uploadBuffer(context, std::span(triangles).subspan(chunk.first, chunk.count));
    for (size_t j = 0; j < jobs.size(); ++j) {
      std::vector<uint32_t> first_items(chunk.count);
      uint32_t next = 0;
      for (size_t i = 0; i < chunk.count; ++i) {
        first_items[i] = next;
        next += jobs[j].rows[chunk.first + i];
      }
      chunk.first_items.push_back(
          gpu::uploadBuffer(context, std::span<const uint32_t>(first_items)));
      const gpu::BufferBinding bindings[gpu::kVoxelizeBindingCount] = {
          {chunk.triangles.get()}, {chunk.first_items.back().get()}, {bits.get()}};
      chunk.sets.push_back(pool.allocate(pipeline, bindings));
    }
  }
  counts.triangle_chunks = chunks.size();

  for (size_t j = 0; j < jobs.size(); ++j) {
    const LatticeJob& job = jobs[j];
    VoxelBits& out = results[j];
    for (int z_begin = 0; z_begin < job.dims.z; z_begin += slab_layers[j]) {
      const int z_end = std::min(job.dims.z, z_begin + slab_layers[j]);
      const uint64_t slab_bytes = uint64_t(z_end - z_begin) * out.layer_words * sizeof(uint32_t);
      context.submitAndWait([&](VkCommandBuffer cmd) {
        // Earlier submissions (uploads, the previous slab's copy) before the clear.
        gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                           VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT,
                           VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
        vkCmdFillBuffer(cmd, bits.get(), 0, slab_bytes, 0);
        gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                           VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
        bool first_dispatch = true;
        for (const TriangleChunk& chunk : chunks) {
          const uint64_t items = chunk.items[j];
          if (items == 0 || chunk.z_range[j][1] < z_begin || chunk.z_range[j][0] >= z_end) continue;
          pipeline.bind(cmd, chunk.sets[j]);
          const uint64_t groups = (items + gpu::kVoxelizeGroupSize - 1) / gpu::kVoxelizeGroupSize;
          for (uint64_t group = 0; group < groups; group += max_workgroups) {
            // The atomics commute, but synchronization validation (rightly) sees two
            // dispatches writing one buffer: order them.
            if (!first_dispatch)
              gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                 VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
            first_dispatch = false;
            VoxelizePush push{};
            push.dims = glm::ivec4(job.dims, int(job.offset));
            push.base_item = uint32_t(group * gpu::kVoxelizeGroupSize);
            push.item_count = uint32_t(items);
            push.triangle_count = uint32_t(chunk.count);
            push.layer_words = uint32_t(out.layer_words);
            push.z_begin = z_begin;
            push.z_end = z_end;
            pipeline.push(cmd, push);
            vkCmdDispatch(cmd, uint32_t(std::min<uint64_t>(groups - group, max_workgroups)), 1, 1);
            ++counts.dispatches;
          }
        }
        gpu::memoryBarrier(cmd,
                           VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                           VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
        const VkBufferCopy region{0, 0, slab_bytes};
        vkCmdCopyBuffer(cmd, bits.get(), readback.get(), 1, &region);
        gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
      });
      std::memcpy(out.words.data() + uint64_t(z_begin) * out.layer_words, readback.mapped(),
                  slab_bytes);
      ++counts.layer_slabs;
    }
    for (const TriangleChunk& chunk : chunks) counts.items += chunk.items[j];
  }
  return results;
}

}  // namespace

Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options, const VoxelizeGpuLimits& limits,
                   VoxelizeGpuStats* stats) {
  std::vector<Lattice> lattices;
  if (options.cubes) lattices.push_back(Lattice::Cubes);
  if (options.cells) lattices.push_back(Lattice::Cells);
  std::vector<VoxelBits> bits = voxelizeLattices(context, mesh, grid, lattices, limits, stats);
  Voxels voxels;
  size_t next = 0;
  if (options.cubes) voxels.cubes = std::move(bits[next++]);
  if (options.cells) voxels.cells = std::move(bits[next++]);
  return voxels;
}

Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options) {
  return voxelizeGpu(context, mesh, grid, options, VoxelizeGpuLimits{});
}

VoxelBits voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                      Lattice lattice) {
  return std::move(voxelizeLattices(context, mesh, grid, {lattice}, {}, nullptr).front());
}

}  // namespace polytile
