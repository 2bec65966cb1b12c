#include "vk/pipeline.h"

#include <algorithm>
#include <cassert>
#include <vector>

#include "vk/shaders.h"

namespace polytile::gpu {

ComputePipeline::ComputePipeline(const Context& context, std::string_view shader_id,
                                 uint32_t storage_buffers, uint32_t push_constant_bytes)
    : storage_buffers_(storage_buffers), push_constant_bytes_(push_constant_bytes) {
  assert(push_constant_bytes % 4 == 0);
  if (push_constant_bytes > context.limits().maxPushConstantsSize)
    throw Error(std::string(shader_id) + " needs " + std::to_string(push_constant_bytes) +
                " bytes of push constants; " + std::string(context.deviceName()) + " allows " +
                std::to_string(context.limits().maxPushConstantsSize));
  const VkDevice device = context.device();

  std::vector<VkDescriptorSetLayoutBinding> bindings(storage_buffers);
  for (uint32_t i = 0; i < storage_buffers; ++i)
    bindings[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  auto set_info = makeInfo<VkDescriptorSetLayoutCreateInfo>(
      VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
  set_info.bindingCount = storage_buffers;
  set_info.pBindings = bindings.data();
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &set_layout));
  set_layout_ = UniqueDescriptorSetLayout(device, set_layout);

  const VkPushConstantRange push_range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  auto layout_info =
      makeInfo<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &set_layout;
  layout_info.pushConstantRangeCount = push_constant_bytes > 0 ? 1 : 0;
  layout_info.pPushConstantRanges = &push_range;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreatePipelineLayout(device, &layout_info, nullptr, &layout));
  layout_ = UniquePipelineLayout(device, layout);

  const std::span<const uint32_t> code = embeddedShader(shader_id);
  auto module_info =
      makeInfo<VkShaderModuleCreateInfo>(VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO);
  module_info.codeSize = code.size_bytes();
  module_info.pCode = code.data();
  VkShaderModule module = VK_NULL_HANDLE;
  VK_CHECK(vkCreateShaderModule(device, &module_info, nullptr, &module));
  const UniqueShaderModule shader(device, module);  // only needed until the pipeline exists

  auto pipeline_info =
      makeInfo<VkComputePipelineCreateInfo>(VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO);
  pipeline_info.stage = makeInfo<VkPipelineShaderStageCreateInfo>(
      VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO);
  pipeline_info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  pipeline_info.stage.module = module;
  pipeline_info.stage.pName = "main";
  pipeline_info.layout = layout;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VK_CHECK(vkCreateComputePipelines(device, context.pipelineCache(), 1, &pipeline_info, nullptr,
                                    &pipeline));
  pipeline_ = UniquePipeline(device, pipeline);
}

void ComputePipeline::bind(VkCommandBuffer command_buffer, VkDescriptorSet set) const {
  vkCmdBindPipeline(command_buffer, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.get());
  vkCmdBindDescriptorSets(command_buffer, VK_PIPELINE_BIND_POINT_COMPUTE, layout_.get(), 0, 1, &set,
                          0, nullptr);
}

void ComputePipeline::pushBytes(VkCommandBuffer command_buffer, const void* data,
                                uint32_t size) const {
  assert(size == push_constant_bytes_);
  vkCmdPushConstants(command_buffer, layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, size, data);
}

DescriptorPool::DescriptorPool(const Context& context, uint32_t max_sets,
                               uint32_t max_storage_buffers)
    : device_(context.device()) {
  const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                  std::max(max_storage_buffers, 1u)};
  auto info = makeInfo<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
  info.maxSets = std::max(max_sets, 1u);
  info.poolSizeCount = 1;
  info.pPoolSizes = &size;
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorPool(device_, &info, nullptr, &pool));
  pool_ = UniqueDescriptorPool(device_, pool);
}

VkDescriptorSet DescriptorPool::allocate(const ComputePipeline& pipeline,
                                         std::span<const BufferBinding> buffers) {
  assert(buffers.size() == pipeline.storageBufferCount());
  const VkDescriptorSetLayout set_layout = pipeline.setLayout();
  auto allocate_info =
      makeInfo<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
  allocate_info.descriptorPool = pool_.get();
  allocate_info.descriptorSetCount = 1;
  allocate_info.pSetLayouts = &set_layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateDescriptorSets(device_, &allocate_info, &set));

  std::vector<VkDescriptorBufferInfo> infos;
  std::vector<VkWriteDescriptorSet> writes;
  infos.reserve(buffers.size());
  for (uint32_t i = 0; i < buffers.size(); ++i) {
    infos.push_back({buffers[i].buffer, buffers[i].offset, buffers[i].size});
    auto write = makeInfo<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    write.dstSet = set;
    write.dstBinding = i;
    write.descriptorCount = 1;
    write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    write.pBufferInfo = &infos.back();
    writes.push_back(write);
  }
  vkUpdateDescriptorSets(device_, uint32_t(writes.size()), writes.data(), 0, nullptr);
  return set;
}

}  // namespace polytile::gpu
