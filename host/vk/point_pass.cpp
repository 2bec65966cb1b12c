#include "vk/point_pass.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include "core/error.h"
#include "vk/buffer.h"
#include "vk/check.h"
#include "vk/pipeline.h"

namespace polytile::gpu {
namespace {
struct PointBatch {
  uint32_t first, count;
};
}  // namespace

PointPass::PointPass(Context& context, std::string_view shader_id,
                     std::span<const VkDescriptorType> types, VkDescriptorSetLayout shared_layout,
                     uint32_t shared_index, uint32_t extra_push_bytes,
                     const VkSpecializationInfo* specialization)
    : PointPass(context, shader_id, types, shared_layout, shared_index, extra_push_bytes,
                specialization ? std::span(specialization, 1)
                               : std::span<const VkSpecializationInfo>()) {}

PointPass::PointPass(Context& context, std::string_view shader_id,
                     std::span<const VkDescriptorType> types, VkDescriptorSetLayout shared_layout,
                     uint32_t shared_index, uint32_t extra_push_bytes,
                     std::span<const VkSpecializationInfo> specializations)
    : context_(context),
      shared_index_(shared_index),
      extra_push_bytes_(extra_push_bytes),
      shader_id_(shader_id),
      timer_(context) {
  const VkDevice device = context.device();
  set_layout_ = computeSetLayout(device, types);
  VkDescriptorSetLayout set_layouts[2];
  set_layouts[shared_index_] = shared_layout;
  set_layouts[1 - shared_index_] = set_layout_.get();
  layout_ = computePipelineLayout(device, set_layouts, sizeof(PointBatch) + extra_push_bytes);
  for (const VkSpecializationInfo& specialization : specializations) {
    const auto* bytes = static_cast<const std::byte*>(specialization.pData);
    specializations_.push_back(
        {std::vector(specialization.pMapEntries,
                     specialization.pMapEntries + specialization.mapEntryCount),
         std::vector(bytes, bytes + specialization.dataSize)});
  }
  pipelines_.resize(std::max<size_t>(1, specializations_.size()));
  pool_ = computeSetPool(device, 1, types);
}

VkPipeline PointPass::pipeline(uint32_t index) {
  UniquePipeline& made = pipelines_[index];
  if (!made) {
    if (specializations_.empty()) {
      made = createComputePipeline(context_, shader_id_, layout_.get(), nullptr);
    } else {
      const Specialization& s = specializations_[index];
      const VkSpecializationInfo info{uint32_t(s.entries.size()), s.entries.data(), s.data.size(),
                                      s.data.data()};
      made = createComputePipeline(context_, shader_id_, layout_.get(), &info);
    }
  }
  return made.get();
}

PointPass::Times PointPass::run(VkDescriptorSet shared_set, VkBufferView texels,
                                std::span<const VkBuffer> storage, uint32_t count,
                                std::span<const std::byte> extra) {
  const Range all{0, 0, count};
  return run(shared_set, texels, storage, std::span(&all, 1), extra);
}

PointPass::Times PointPass::run(VkDescriptorSet shared_set, VkBufferView texels,
                                std::span<const VkBuffer> storage, std::span<const Range> ranges,
                                std::span<const std::byte> extra) {
  for (const Range& range : ranges)
    if (range.pipeline >= pipelines_.size() || range.first > range.end)
      throw Error("PointPass::run: range [" + std::to_string(range.first) + ", " +
                  std::to_string(range.end) + ") of pipeline " + std::to_string(range.pipeline) +
                  " (the pass has " + std::to_string(pipelines_.size()) + ")");
  const VkDevice device = context_.device();
  auto allocate =
      makeInfo<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
  allocate.descriptorPool = pool_.get();
  allocate.descriptorSetCount = 1;
  const VkDescriptorSetLayout raw_set_layout = set_layout_.get();
  allocate.pSetLayouts = &raw_set_layout;
  VkDescriptorSet own_set = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateDescriptorSets(device, &allocate, &own_set));
  if (texels != VK_NULL_HANDLE) writeUniformTexelBuffer(device, own_set, 0, texels);
  std::vector<BufferBinding> bindings;
  for (const VkBuffer buffer : storage) bindings.push_back({buffer});
  writeStorageBuffers(device, own_set, bindings, texels != VK_NULL_HANDLE ? 1 : 0);

  std::vector<std::byte> push(sizeof(PointBatch) + extra_push_bytes_);
  if (!extra.empty())  // memcpy from a null pointer is undefined even for 0 bytes
    std::memcpy(push.data() + sizeof(PointBatch), extra.data(),
                std::min<size_t>(extra.size(), extra_push_bytes_));
  const uint32_t max_groups = context_.limits().maxComputeWorkGroupCount[0];
  const auto submitted = std::chrono::steady_clock::now();
  // Built before recording: a compile inside the recording would hold the command buffer.
  for (const Range& range : ranges)
    if (range.first != range.end) pipeline(range.pipeline);
  context_.submitAndWait([&](VkCommandBuffer command_buffer) {
    timer_.begin(command_buffer);
    VkDescriptorSet sets[2];
    sets[shared_index_] = shared_set;
    sets[1 - shared_index_] = own_set;
    vkCmdBindDescriptorSets(command_buffer, VK_PIPELINE_BIND_POINT_COMPUTE, layout_.get(), 0, 2,
                            sets, 0, nullptr);
    for (const Range& range : ranges) {
      if (range.first == range.end) continue;
      vkCmdBindPipeline(command_buffer, VK_PIPELINE_BIND_POINT_COMPUTE,
                        pipelines_[range.pipeline].get());
      const uint32_t groups = (range.end - range.first + kPointGroupSize - 1) / kPointGroupSize;
      for (uint32_t group = 0; group < groups; group += max_groups) {
        const PointBatch batch{range.first + group * kPointGroupSize, range.end};
        std::memcpy(push.data(), &batch, sizeof(batch));
        vkCmdPushConstants(command_buffer, layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                           uint32_t(push.size()), push.data());
        vkCmdDispatch(command_buffer, std::min(max_groups, groups - group), 1, 1);
      }
    }
    timer_.end(command_buffer);
    memoryBarrier(command_buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                  VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  });
  const double submit_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - submitted)
          .count();
  VK_CHECK(vkFreeDescriptorSets(device, pool_.get(), 1, &own_set));
  return {timer_.milliseconds().value_or(0.0), submit_ms};
}

}  // namespace polytile::gpu
