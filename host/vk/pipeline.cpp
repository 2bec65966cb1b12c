#include "vk/pipeline.h"

#include <algorithm>
#include <cassert>
#include <vector>

#include "vk/shaders.h"

namespace polytile::gpu {

UniqueDescriptorSetLayout computeSetLayout(VkDevice device,
                                           std::span<const VkDescriptorType> types) {
  std::vector<VkDescriptorSetLayoutBinding> bindings(types.size());
  for (uint32_t i = 0; i < types.size(); ++i)
    bindings[i] = {i, types[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  auto info = makeInfo<VkDescriptorSetLayoutCreateInfo>(
      VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
  info.bindingCount = uint32_t(bindings.size());
  info.pBindings = bindings.data();
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorSetLayout(device, &info, nullptr, &set_layout));
  return UniqueDescriptorSetLayout(device, set_layout);
}

UniqueDescriptorSetLayout storageBufferSetLayout(VkDevice device, uint32_t count) {
  const std::vector<VkDescriptorType> types(count, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
  return computeSetLayout(device, types);
}

UniquePipelineLayout computePipelineLayout(VkDevice device,
                                           std::span<const VkDescriptorSetLayout> set_layouts,
                                           uint32_t push_constant_bytes) {
  const VkPushConstantRange push_range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  auto info = makeInfo<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
  info.setLayoutCount = uint32_t(set_layouts.size());
  info.pSetLayouts = set_layouts.data();
  info.pushConstantRangeCount = push_constant_bytes > 0 ? 1 : 0;
  info.pPushConstantRanges = &push_range;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreatePipelineLayout(device, &info, nullptr, &layout));
  return UniquePipelineLayout(device, layout);
}

namespace {
UniqueDescriptorPool descriptorPool(VkDevice device, uint32_t max_sets,
                                    std::span<const VkDescriptorPoolSize> sizes, bool free_sets) {
  auto info = makeInfo<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
  info.flags = free_sets ? VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT : 0;
  info.maxSets = std::max(max_sets, 1u);
  info.poolSizeCount = uint32_t(sizes.size());
  info.pPoolSizes = sizes.data();
  VkDescriptorPool pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorPool(device, &info, nullptr, &pool));
  return UniqueDescriptorPool(device, pool);
}
}  // namespace

UniqueDescriptorPool computeSetPool(VkDevice device, uint32_t max_sets,
                                    std::span<const VkDescriptorType> types) {
  std::vector<VkDescriptorPoolSize> sizes;
  for (const VkDescriptorType type : types) {
    const auto same =
        std::find_if(sizes.begin(), sizes.end(),
                     [&](const VkDescriptorPoolSize& size) { return size.type == type; });
    if (same != sizes.end())
      same->descriptorCount += std::max(max_sets, 1u);
    else
      sizes.push_back({type, std::max(max_sets, 1u)});
  }
  return descriptorPool(device, max_sets, sizes, true);
}

UniquePipeline createComputePipeline(const Context& context, std::string_view shader_id,
                                     VkPipelineLayout layout,
                                     const VkSpecializationInfo* specialization) {
  const VkDevice device = context.device();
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
  pipeline_info.stage.pSpecializationInfo = specialization;
  pipeline_info.layout = layout;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VK_CHECK(vkCreateComputePipelines(device, context.pipelineCache(), 1, &pipeline_info, nullptr,
                                    &pipeline));
  return UniquePipeline(device, pipeline);
}

void writeStorageBuffers(VkDevice device, VkDescriptorSet set,
                         std::span<const BufferBinding> buffers, uint32_t first_binding) {
  std::vector<VkDescriptorBufferInfo> infos;
  std::vector<VkWriteDescriptorSet> writes;
  infos.reserve(buffers.size());
  for (uint32_t i = 0; i < buffers.size(); ++i) {
    infos.push_back({buffers[i].buffer, buffers[i].offset, buffers[i].size});
    auto write = makeInfo<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    write.dstSet = set;
    write.dstBinding = first_binding + i;
    write.descriptorCount = 1;
    write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    write.pBufferInfo = &infos.back();
    writes.push_back(write);
  }
  vkUpdateDescriptorSets(device, uint32_t(writes.size()), writes.data(), 0, nullptr);
}

UniqueBufferView texelBufferView(VkDevice device, VkBuffer buffer, VkFormat format,
                                 VkDeviceSize size) {
  auto info = makeInfo<VkBufferViewCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO);
  info.buffer = buffer;
  info.format = format;
  info.offset = 0;
  info.range = size;
  VkBufferView view = VK_NULL_HANDLE;
  VK_CHECK(vkCreateBufferView(device, &info, nullptr, &view));
  return UniqueBufferView(device, view);
}

void writeUniformTexelBuffer(VkDevice device, VkDescriptorSet set, uint32_t binding,
                             VkBufferView view) {
  auto write = makeInfo<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
  write.dstSet = set;
  write.dstBinding = binding;
  write.descriptorCount = 1;
  write.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
  write.pTexelBufferView = &view;
  vkUpdateDescriptorSets(device, 1, &write, 0, nullptr);
}

ComputePipeline::ComputePipeline(const Context& context, std::string_view shader_id,
                                 uint32_t storage_buffers, uint32_t push_constant_bytes)
    : storage_buffers_(storage_buffers), push_constant_bytes_(push_constant_bytes) {
  assert(push_constant_bytes % 4 == 0);
  if (push_constant_bytes > context.limits().maxPushConstantsSize)
    throw Error(std::string(shader_id) + " needs " + std::to_string(push_constant_bytes) +
                " bytes of push constants; " + std::string(context.deviceName()) + " allows " +
                std::to_string(context.limits().maxPushConstantsSize));
  const VkDevice device = context.device();
  set_layout_ = storageBufferSetLayout(device, storage_buffers);
  const VkDescriptorSetLayout set_layout = set_layout_.get();
  layout_ = computePipelineLayout(device, std::span(&set_layout, 1), push_constant_bytes);
  pipeline_ = createComputePipeline(context, shader_id, layout_.get());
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
  pool_ = descriptorPool(device_, max_sets, std::span(&size, 1), false);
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
  writeStorageBuffers(device_, set, buffers);
  return set;
}

}  // namespace polytile::gpu
