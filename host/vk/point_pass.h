#pragma once
// A compute pass over a batch of points, the shape of every per-point pass beyond
// ComputePipeline's (the polycell mapper's map and shade, the baselines' deferred shade): a
// descriptor set of its own plus one set of the caller's (the polycell include's, or the
// renderer's), invocations in groups of kPointGroupSize with push constants {first, count}
// followed by the caller's.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <vulkan/vulkan.h>

#include "vk/context.h"
#include "vk/gpu_timer.h"
#include "vk/handle.h"

namespace polytile::gpu {

inline constexpr uint32_t kPointGroupSize = 64;  // the shaders' local_size_x

class PointPass {
 public:
  // Embedded shader `shader_id` with `specialization` (none when null). Its own set holds one
  // descriptor of each of `types` (uniform texel buffers first, then storage buffers);
  // `shared_layout` is the caller's set, at index `shared_index` (0 or 1), the own set at the
  // other. `extra_push_bytes` follow {first, count} in the push constants.
  PointPass(Context& context, std::string_view shader_id, std::span<const VkDescriptorType> types,
            VkDescriptorSetLayout shared_layout, uint32_t shared_index, uint32_t extra_push_bytes,
            const VkSpecializationInfo* specialization = nullptr);
  // The same with a pipeline per entry of `specializations` (at least one), for run's ranges.
  // Each pipeline is built when a range first uses it: a caller that never shades a case pays
  // no compile for it.
  PointPass(Context& context, std::string_view shader_id, std::span<const VkDescriptorType> types,
            VkDescriptorSetLayout shared_layout, uint32_t shared_index, uint32_t extra_push_bytes,
            std::span<const VkSpecializationInfo> specializations);

  // What one submission took, milliseconds: the dispatches' GPU time (0 without timestamps)
  // and the host time from submission to its fence.
  struct Times {
    double gpu_ms = 0.0;
    double submit_ms = 0.0;
  };
  // One submission over `count` points: the own set gets `texels` at binding 0 when given and
  // `storage` after it, the caller's set is `shared_set`; `extra` is pushed after
  // {first, count}. Waits; the storage buffers' writes are visible to the host after it.
  Times run(VkDescriptorSet shared_set, VkBufferView texels, std::span<const VkBuffer> storage,
            uint32_t count, std::span<const std::byte> extra = {});
  // Points [first, end) with the pipeline of specialization `pipeline`.
  struct Range {
    uint32_t pipeline = 0;
    uint32_t first = 0, end = 0;
  };
  // One submission over `ranges` of the same buffers, each with its pipeline (the shader sees
  // {first, end} as {first, count}): one submission's fixed cost, not one a range.
  Times run(VkDescriptorSet shared_set, VkBufferView texels, std::span<const VkBuffer> storage,
            std::span<const Range> ranges, std::span<const std::byte> extra = {});

 private:
  Context& context_;
  uint32_t shared_index_ = 0;
  uint32_t extra_push_bytes_ = 0;
  UniqueDescriptorSetLayout set_layout_;
  UniquePipelineLayout layout_;
  // A specialization's constants, copied (the caller's may not outlive the constructor).
  struct Specialization {
    std::vector<VkSpecializationMapEntry> entries;
    std::vector<std::byte> data;
  };
  std::string shader_id_;
  std::vector<Specialization> specializations_;  // empty: none
  std::vector<UniquePipeline> pipelines_;        // one a specialization, null until first used
  VkPipeline pipeline(uint32_t index);
  UniqueDescriptorPool pool_;
  GpuTimer timer_;
};

}  // namespace polytile::gpu
