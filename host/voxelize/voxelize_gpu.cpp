#include "voxelize/voxelize_gpu.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdlib>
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
static_assert(kMaxGridDim + 1 < (1 << gpu::kVoxelizeRowBits), "a row must fit its item code");
// The slabs of both lattices share one bits buffer and one submission up to this size;
// beyond it, batches of slabs take turns in it.
constexpr uint64_t kMaxBitsBatchBytes = uint64_t(512) << 20;

uint64_t alignUp(uint64_t value, uint64_t alignment) {
  return (value + alignment - 1) / alignment * alignment;
}

// One lattice to voxelize: per triangle, its items (row blocks of the shader's walk) and voxel
// z range.
struct LatticeJob {
  Lattice lattice = Lattice::Cubes;
  glm::ivec3 dims{0};
  int offset = 0;
  uint64_t layer_words = 0;
  std::vector<uint32_t> items;
  std::vector<std::array<int, 2>> z_range;
  uint64_t total_items = 0;                                // over all triangles
  std::array<int, 2> total_z_range{INT32_MAX, INT32_MIN};  // over triangles with items
};

struct TriangleChunk {
  size_t first = 0, count = 0;
  std::vector<uint64_t> items;              // per lattice job
  std::vector<std::array<int, 2>> z_range;  // per lattice job: union over the chunk
  // In the chunk's upload buffer: its triangles at offset 0, then per job its item codes.
  std::vector<VkDeviceSize> items_offset;
  VkDeviceSize upload_bytes = 0;
};

// Layers [z_begin, z_end) of one lattice at `offset` in the bits buffer of batch `batch`.
struct Slab {
  size_t job = 0;
  int z_begin = 0, z_end = 0;
  uint64_t bytes = 0;
  size_t batch = 0;
  VkDeviceSize offset = 0;
};

std::string vectorString(const glm::i64vec3& v) {
  return "(" + std::to_string(v.x) + ", " + std::to_string(v.y) + ", " + std::to_string(v.z) + ")";
}

void fixedTriangles(const SnappedMesh& mesh, const Grid& grid,
                    std::vector<VoxelizeTriangle>& triangles) {
  const glm::i64vec3 top = glm::i64vec3(grid.dims) * kFixedPointScale;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const glm::i64vec3& p = mesh.vertices[i];
    if (glm::any(glm::lessThan(p, glm::i64vec3(0))) || glm::any(glm::greaterThan(p, top)))
      throw Error("voxelizeGpu: vertex " + std::to_string(i) + " at fixed-point " +
                  vectorString(p) + " lies outside the grid's range [0, " + vectorString(top) +
                  "]");
  }
  triangles.resize(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3 index = mesh.triangles[t];
    if (std::max({index.x, index.y, index.z}) >= mesh.vertices.size())
      throw Error("voxelizeGpu: triangle " + std::to_string(t) + " indexes past the " +
                  std::to_string(mesh.vertices.size()) + " vertices");
    // Below 2^19 (kMaxGridDim * 256), so int32 holds every coordinate.
    const auto corner = [&](uint32_t v) { return glm::ivec4(glm::ivec3(mesh.vertices[v]), 0); };
    triangles[t] = {corner(index.x), corner(index.y), corner(index.z)};
  }
}

// Dominant normal axis as planTriangleWalk (and the shader) picks it: lowest index on ties;
// a degenerate triangle walks along z. The lattice offset does not change it.
int dominantAxis(const VoxelizeTriangle& t) {
  const glm::i64vec3 e1(t.b - t.a), e2(t.c - t.a);
  const int64_t x = std::abs(e1.y * e2.z - e1.z * e2.y), y = std::abs(e1.z * e2.x - e1.x * e2.z),
                z = std::abs(e1.x * e2.y - e1.y * e2.x);
  if (x >= y && x >= z && x > 0) return 0;
  if (y >= z && y > 0) return 1;
  return 2;
}

// The shader's items of each triangle: blocks of kVoxelizeRowsPerItem rows of its voxel
// bounding box (clamped to the lattice) along v, which is z unless w is, then y; computed as
// the shader computes them. Both lattices in one pass over the triangles.
void planItems(const std::vector<VoxelizeTriangle>& triangles, std::vector<LatticeJob>& jobs) {
  for (LatticeJob& job : jobs) {
    job.items.resize(triangles.size());
    job.z_range.resize(triangles.size());
    job.total_items = 0;
    job.total_z_range = {INT32_MAX, INT32_MIN};
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    const VoxelizeTriangle& tri = triangles[t];
    const int v = dominantAxis(tri) == 2 ? 1 : 2;
    const glm::ivec3 low = glm::min(tri.a, glm::min(tri.b, tri.c));
    const glm::ivec3 high = glm::max(tri.a, glm::max(tri.b, tri.c));
    for (LatticeJob& job : jobs) {
      // Voxels whose closed extent meets [low, high]; coordinates are non-negative.
      const glm::ivec3 lo = glm::max(glm::ivec3(0), ((low + job.offset + 255) >> 8) - 1);
      const glm::ivec3 hi = glm::min(job.dims - 1, (high + job.offset) >> 8);
      const bool empty = lo.x > hi.x || lo.y > hi.y || lo.z > hi.z;
      const uint32_t rows = empty ? 0u : uint32_t(hi[v] - lo[v] + 1);
      const uint32_t items = (rows + gpu::kVoxelizeRowsPerItem - 1) / gpu::kVoxelizeRowsPerItem;
      job.items[t] = items;
      job.z_range[t] = {lo.z, hi.z};
      job.total_items += items;
      if (items > 0) {
        job.total_z_range[0] = std::min(job.total_z_range[0], lo.z);
        job.total_z_range[1] = std::max(job.total_z_range[1], hi.z);
      }
    }
  }
}

// Greedy split into chunks whose triangle and item-code bindings fit `max_buffer_bytes`, whose
// upload buffer fits `max_allocation` and whose item count fits `max_items` for every lattice.
void splitTriangles(const std::vector<LatticeJob>& jobs, size_t triangle_count,
                    uint64_t max_buffer_bytes, uint64_t max_allocation, uint64_t max_items,
                    std::vector<TriangleChunk>& chunks) {
  const uint64_t max_triangles = std::min({max_buffer_bytes / sizeof(VoxelizeTriangle),
                                           (max_allocation / 2 - 4096) / sizeof(VoxelizeTriangle),
                                           uint64_t(gpu::kVoxelizeMaxChunkTriangles)});
  // The item codes of each lattice have a binding too, and the upload buffer holds them all:
  // half of it for the triangles, half for the codes.
  const uint64_t max_chunk_items =
      std::min({max_items, max_buffer_bytes / sizeof(uint32_t),
                (max_allocation / 2) / (jobs.size() * sizeof(uint32_t))});
  if (max_triangles == 0)
    throw Error("voxelizeGpu: a storage buffer of " + std::to_string(max_buffer_bytes) +
                " bytes cannot hold one " + std::to_string(sizeof(VoxelizeTriangle)) +
                "-byte triangle");
  chunks.clear();
  // Usually everything fits one chunk: no pass over the triangles.
  bool one_chunk = triangle_count <= max_triangles;
  for (const LatticeJob& job : jobs) one_chunk = one_chunk && job.total_items <= max_chunk_items;
  if (one_chunk) {
    TriangleChunk& chunk = chunks.emplace_back();
    chunk.count = triangle_count;
    for (const LatticeJob& job : jobs) {
      chunk.items.push_back(job.total_items);
      chunk.z_range.push_back(job.total_z_range);
    }
    return;
  }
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
      if (jobs[j].items[t] > max_chunk_items)
        throw Error("voxelizeGpu: triangle " + std::to_string(t) + " has " +
                    std::to_string(jobs[j].items[t]) + " items, more than the " +
                    std::to_string(max_chunk_items) + " a dispatch chunk may hold");
      if (fits && chunks.back().items[j] + jobs[j].items[t] > max_chunk_items) fits = false;
    }
    if (!fits) start(t);
    TriangleChunk& chunk = chunks.back();
    ++chunk.count;
    for (size_t j = 0; j < jobs.size(); ++j) {
      chunk.items[j] += jobs[j].items[t];
      if (jobs[j].items[t] > 0) {
        chunk.z_range[j][0] = std::min(chunk.z_range[j][0], jobs[j].z_range[t][0]);
        chunk.z_range[j][1] = std::max(chunk.z_range[j][1], jobs[j].z_range[t][1]);
      }
    }
  }
}

// `buffer` if it holds `size` bytes, else a new one with a quarter to spare (within the
// allocation limit), so that slowly growing inputs do not reallocate every call.
gpu::Buffer& ensureBuffer(gpu::Context& context, gpu::Buffer& buffer, VkDeviceSize size,
                          gpu::MemoryDomain domain, VkBufferUsageFlags usage, uint64_t& allocated) {
  if (buffer.get() && buffer.size() >= size) return buffer;
  buffer = gpu::Buffer();  // free the old memory first
  buffer =
      gpu::Buffer(context, std::min(size + size / 4, context.maxAllocationSize()), domain, usage);
  ++allocated;
  return buffer;
}

}  // namespace

// Host-side planning storage and GPU buffers, kept across calls.
struct GpuVoxelizer::Scratch {
  std::vector<VoxelizeTriangle> triangles;
  std::vector<LatticeJob> jobs;
  std::vector<TriangleChunk> chunks;
  std::vector<Slab> slabs;
  // Per chunk: host-visible triangles and item codes, and (staging path) their device copy.
  std::vector<gpu::Buffer> uploads, device_uploads;
  gpu::Buffer bits, readback;  // the bitsets of one batch of slabs; readback: staging path
};

GpuVoxelizer::GpuVoxelizer(gpu::Context& context, const VoxelizeGpuLimits& limits)
    : context_(&context), limits_(limits), scratch_(std::make_unique<Scratch>()) {}
GpuVoxelizer::~GpuVoxelizer() = default;
GpuVoxelizer::GpuVoxelizer(GpuVoxelizer&&) noexcept = default;
GpuVoxelizer& GpuVoxelizer::operator=(GpuVoxelizer&&) noexcept = default;

Voxels GpuVoxelizer::voxelize(const SnappedMesh& mesh, const Grid& grid,
                              const VoxelizeOptions& options, VoxelizeGpuStats* stats) {
  Voxels voxels;
  voxelize(mesh, grid, options, voxels, stats);
  return voxels;
}

void GpuVoxelizer::voxelize(const SnappedMesh& mesh, const Grid& grid,
                            const VoxelizeOptions& options, Voxels& out, VoxelizeGpuStats* stats) {
  if (glm::any(glm::lessThan(grid.dims, glm::ivec3(1))) ||
      glm::any(glm::greaterThan(grid.dims, glm::ivec3(kMaxGridDim))))
    throw Error("voxelizeGpu: grid of " + vectorString(glm::i64vec3(grid.dims)) +
                " cubes; each axis must be in [1, " + std::to_string(kMaxGridDim) + "]");
  VoxelizeGpuStats local_stats;
  VoxelizeGpuStats& counts = stats ? *stats : local_stats;
  counts = {};
  gpu::Context& context = *context_;
  Scratch& scratch = *scratch_;

  std::vector<VoxelBits*> results;
  std::vector<Lattice> lattices;
  if (options.cubes) {
    lattices.push_back(Lattice::Cubes);
    results.push_back(&out.cubes);
  } else {
    out.cubes = VoxelBits();
  }
  if (options.cells) {
    lattices.push_back(Lattice::Cells);
    results.push_back(&out.cells);
  } else {
    out.cells = VoxelBits();
  }
  std::vector<VoxelizeTriangle>& triangles = scratch.triangles;
  fixedTriangles(mesh, grid, triangles);
  if (triangles.empty() || lattices.empty()) {
    for (size_t j = 0; j < lattices.size(); ++j)
      *results[j] = VoxelBits(latticeDims(grid, lattices[j]));
    return;
  }

  const VkPhysicalDeviceLimits& device_limits = context.limits();
  const uint64_t max_allocation = context.maxAllocationSize();
  uint64_t max_buffer_bytes =
      std::min<uint64_t>(device_limits.maxStorageBufferRange, max_allocation);
  if (limits_.max_buffer_bytes)
    max_buffer_bytes = std::min(max_buffer_bytes, limits_.max_buffer_bytes);
  const uint32_t max_workgroups =
      limits_.max_workgroups
          ? std::min(limits_.max_workgroups, device_limits.maxComputeWorkGroupCount[0])
          : device_limits.maxComputeWorkGroupCount[0];
  const uint64_t max_items =
      limits_.max_items ? std::min(limits_.max_items, kDefaultMaxItems) : kDefaultMaxItems;
  const VkDeviceSize alignment =
      std::max<VkDeviceSize>(device_limits.minStorageBufferOffsetAlignment, sizeof(uint32_t));
  // A CPU or integrated device reads and writes host-visible memory as fast as its own:
  // bind the upload and result buffers directly, with no copies.
  const VkPhysicalDeviceType device_type = context.properties().deviceType;
  const bool direct = !limits_.staging && (device_type == VK_PHYSICAL_DEVICE_TYPE_CPU ||
                                           device_type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU);

  std::vector<LatticeJob>& jobs = scratch.jobs;
  jobs.resize(lattices.size());
  for (size_t j = 0; j < jobs.size(); ++j) {
    jobs[j].lattice = lattices[j];
    jobs[j].dims = latticeDims(grid, lattices[j]);
    jobs[j].offset = int(latticeOffset(lattices[j]));
    jobs[j].layer_words = VoxelBits(glm::ivec3(jobs[j].dims.x, jobs[j].dims.y, 0)).layer_words;
  }
  planItems(triangles, jobs);
  std::vector<TriangleChunk>& chunks = scratch.chunks;
  splitTriangles(jobs, triangles.size(), max_buffer_bytes, max_allocation, max_items, chunks);
  counts.triangle_chunks = chunks.size();

  // Upload: per chunk its triangles and, per lattice, its items' (triangle, row) codes.
  if (scratch.uploads.size() < chunks.size()) {
    scratch.uploads.resize(chunks.size());
    scratch.device_uploads.resize(chunks.size());
  }
  for (size_t c = 0; c < chunks.size(); ++c) {
    TriangleChunk& chunk = chunks[c];
    VkDeviceSize size = chunk.count * sizeof(VoxelizeTriangle);
    chunk.items_offset.clear();
    for (size_t j = 0; j < jobs.size(); ++j) {
      size = alignUp(size, alignment);
      chunk.items_offset.push_back(size);
      size += std::max<uint64_t>(chunk.items[j], 1) * sizeof(uint32_t);
    }
    chunk.upload_bytes = size;
    const gpu::Buffer& upload =
        ensureBuffer(context, scratch.uploads[c], size, gpu::MemoryDomain::Upload,
                     VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                     counts.buffers_allocated);
    std::memcpy(upload.mapped(), triangles.data() + chunk.first,
                chunk.count * sizeof(VoxelizeTriangle));
    for (size_t j = 0; j < jobs.size(); ++j) {
      uint32_t* code = reinterpret_cast<uint32_t*>(upload.mapped() + chunk.items_offset[j]);
      const uint32_t* items = jobs[j].items.data() + chunk.first;
      for (uint32_t i = 0; i < uint32_t(chunk.count); ++i)
        for (uint32_t item = 0; item < items[i]; ++item)
          *code++ = (i << gpu::kVoxelizeRowBits) | (item * gpu::kVoxelizeRowsPerItem);
    }
    if (!direct)
      ensureBuffer(context, scratch.device_uploads[c], size, gpu::MemoryDomain::Device,
                   VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                   counts.buffers_allocated);
  }
  const auto chunkBuffer = [&](size_t c) {
    return direct ? scratch.uploads[c].get() : scratch.device_uploads[c].get();
  };

  // Bitset slabs of whole z layers, packed into batches that share one buffer.
  std::vector<Slab>& slabs = scratch.slabs;
  slabs.clear();
  uint64_t batch_capacity = 0;
  for (size_t j = 0; j < jobs.size(); ++j) {
    const uint64_t layer_bytes = jobs[j].layer_words * sizeof(uint32_t);
    const uint64_t layers = max_buffer_bytes / layer_bytes;
    if (layers == 0)
      throw Error("voxelizeGpu: one z layer of " + std::to_string(jobs[j].dims.x) + " x " +
                  std::to_string(jobs[j].dims.y) + " voxels needs " + std::to_string(layer_bytes) +
                  " bytes, more than a storage buffer may hold (" +
                  std::to_string(max_buffer_bytes) + ")");
    const int slab_layers = int(std::min<uint64_t>(layers, uint64_t(jobs[j].dims.z)));
    for (int z_begin = 0; z_begin < jobs[j].dims.z; z_begin += slab_layers) {
      Slab slab;
      slab.job = j;
      slab.z_begin = z_begin;
      slab.z_end = std::min(jobs[j].dims.z, z_begin + slab_layers);
      slab.bytes = uint64_t(slab.z_end - slab.z_begin) * layer_bytes;
      slabs.push_back(slab);
      batch_capacity = std::max(batch_capacity, alignUp(slab.bytes, alignment));
    }
  }
  batch_capacity = std::max(batch_capacity, std::min(kMaxBitsBatchBytes, max_allocation));
  size_t batch_count = 0;
  uint64_t bits_bytes = 0, batch_end = 0;
  for (Slab& slab : slabs) {
    if (batch_count == 0 || batch_end + slab.bytes > batch_capacity) {
      ++batch_count;
      batch_end = 0;
    }
    slab.batch = batch_count - 1;
    slab.offset = batch_end;
    batch_end = alignUp(batch_end + slab.bytes, alignment);
    bits_bytes = std::max(bits_bytes, slab.offset + slab.bytes);
  }
  counts.layer_slabs = slabs.size();
  const VkBufferUsageFlags bits_usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  const gpu::Buffer& bits =
      ensureBuffer(context, scratch.bits, bits_bytes,
                   direct ? gpu::MemoryDomain::Readback : gpu::MemoryDomain::Device, bits_usage,
                   counts.buffers_allocated);
  if (!direct)
    ensureBuffer(context, scratch.readback, bits_bytes, gpu::MemoryDomain::Readback,
                 VK_BUFFER_USAGE_TRANSFER_DST_BIT, counts.buffers_allocated);
  const std::byte* bits_host = direct ? bits.mapped() : scratch.readback.mapped();

  // One descriptor set per (slab, chunk) pair that has work.
  const auto works = [&](const Slab& slab, const TriangleChunk& chunk) {
    return chunk.items[slab.job] > 0 && chunk.z_range[slab.job][1] >= slab.z_begin &&
           chunk.z_range[slab.job][0] < slab.z_end;
  };
  uint32_t set_count = 0;
  for (const Slab& slab : slabs)
    for (const TriangleChunk& chunk : chunks) set_count += works(slab, chunk) ? 1 : 0;
  const gpu::ComputePipeline& pipeline = context.computePipeline(
      "voxelize.comp", gpu::kVoxelizeBindingCount, uint32_t(sizeof(VoxelizePush)));
  gpu::DescriptorPool pool(context, set_count, set_count * gpu::kVoxelizeBindingCount);

  for (size_t j = 0; j < jobs.size(); ++j) {
    // Shape only: the words are appended slab by slab from the mapped result, never zeroed.
    VoxelBits& result = *results[j];
    const uint64_t layer_words = jobs[j].layer_words;
    result.dims = jobs[j].dims;
    result.layer_words = layer_words;
    result.words.clear();
    result.words.reserve(layer_words * uint64_t(jobs[j].dims.z));
  }
  for (size_t batch = 0; batch < batch_count; ++batch) {
    const auto first_slab =
        std::find_if(slabs.begin(), slabs.end(), [&](const Slab& s) { return s.batch == batch; });
    const auto last_slab =
        std::find_if(first_slab, slabs.end(), [&](const Slab& s) { return s.batch != batch; });
    const uint64_t batch_bytes = (last_slab - 1)->offset + (last_slab - 1)->bytes;
    context.submitAndWait([&](VkCommandBuffer cmd) {
      // Earlier submissions (the previous call's or batch's reads of the bits and uploads)
      // before the copies and the clear.
      gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                         VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT,
                         VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
      if (batch == 0 && !direct)
        for (size_t c = 0; c < chunks.size(); ++c) {
          const VkBufferCopy region{0, 0, chunks[c].upload_bytes};
          vkCmdCopyBuffer(cmd, scratch.uploads[c].get(), scratch.device_uploads[c].get(), 1,
                          &region);
        }
      vkCmdFillBuffer(cmd, bits.get(), 0, batch_bytes, 0);
      gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                         VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
      bool first_dispatch = true;
      for (auto slab = first_slab; slab != last_slab; ++slab) {
        const LatticeJob& job = jobs[slab->job];
        for (size_t c = 0; c < chunks.size(); ++c) {
          const TriangleChunk& chunk = chunks[c];
          if (!works(*slab, chunk)) continue;
          const uint64_t items = chunk.items[slab->job];
          const gpu::BufferBinding bindings[gpu::kVoxelizeBindingCount] = {
              {chunkBuffer(c), 0, chunk.count * sizeof(VoxelizeTriangle)},
              {chunkBuffer(c), chunk.items_offset[slab->job], items * sizeof(uint32_t)},
              {bits.get(), slab->offset, slab->bytes}};
          pipeline.bind(cmd, pool.allocate(pipeline, bindings));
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
            push.dims = glm::ivec4(job.dims, job.offset);
            push.base_item = uint32_t(group * gpu::kVoxelizeGroupSize);
            push.item_count = uint32_t(items);
            push.triangle_count = uint32_t(chunk.count);
            push.layer_words = uint32_t(job.layer_words);
            push.z_begin = slab->z_begin;
            push.z_end = slab->z_end;
            pipeline.push(cmd, push);
            vkCmdDispatch(cmd, uint32_t(std::min<uint64_t>(groups - group, max_workgroups)), 1, 1);
            ++counts.dispatches;
          }
        }
      }
      gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
                         direct ? VK_PIPELINE_STAGE_HOST_BIT : VK_PIPELINE_STAGE_TRANSFER_BIT,
                         direct ? VK_ACCESS_HOST_READ_BIT : VK_ACCESS_TRANSFER_READ_BIT);
      if (!direct) {
        const VkBufferCopy region{0, 0, batch_bytes};
        vkCmdCopyBuffer(cmd, bits.get(), scratch.readback.get(), 1, &region);
        gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
      }
    });
    ++counts.submissions;
    for (auto slab = first_slab; slab != last_slab; ++slab) {
      const uint32_t* words = reinterpret_cast<const uint32_t*>(bits_host + slab->offset);
      std::vector<uint32_t>& words_out = results[slab->job]->words;
      words_out.insert(words_out.end(), words, words + slab->bytes / sizeof(uint32_t));
    }
  }
  for (const TriangleChunk& chunk : chunks)
    for (uint64_t items : chunk.items) counts.items += items;
}

Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options, const VoxelizeGpuLimits& limits,
                   VoxelizeGpuStats* stats) {
  return GpuVoxelizer(context, limits).voxelize(mesh, grid, options, stats);
}

Voxels voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                   const VoxelizeOptions& options) {
  return voxelizeGpu(context, mesh, grid, options, VoxelizeGpuLimits{});
}

VoxelBits voxelizeGpu(gpu::Context& context, const SnappedMesh& mesh, const Grid& grid,
                      Lattice lattice) {
  const bool cubes = lattice == Lattice::Cubes;
  Voxels voxels = voxelizeGpu(context, mesh, grid, {.cubes = cubes, .cells = !cubes});
  return std::move(cubes ? voxels.cubes : voxels.cells);
}

}  // namespace polytile
