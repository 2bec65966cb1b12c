#include "runtime/device_upload.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include "core/error.h"
#include "mapping/polycell_map.h"
#include "runtime/tile_packing.h"
#include "vk/check.h"

namespace polytile {
namespace {

template <class Info>
Info makeInfo(VkStructureType type) {
  Info info{};
  info.sType = type;
  return info;
}

// A memory type in `type_bits` with all of `wanted`; throws when the device has none.
uint32_t findMemoryType(VkPhysicalDevice physical_device, uint32_t type_bits,
                        VkMemoryPropertyFlags wanted, const char* what) {
  VkPhysicalDeviceMemoryProperties properties;
  vkGetPhysicalDeviceMemoryProperties(physical_device, &properties);
  for (uint32_t i = 0; i < properties.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) && (properties.memoryTypes[i].propertyFlags & wanted) == wanted)
      return i;
  throw Error(std::string("the device has no memory type for ") + what);
}

VkDeviceMemory allocateFor(const PolytileUploadTarget& target,
                           const VkMemoryRequirements& requirements, VkMemoryPropertyFlags wanted,
                           const char* what) {
  auto info = makeInfo<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
  info.allocationSize = requirements.size;
  info.memoryTypeIndex =
      findMemoryType(target.physical_device, requirements.memoryTypeBits, wanted, what);
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateMemory(target.device, &info, nullptr, &memory));
  return memory;
}

void createBuffer(const PolytileUploadTarget& target, VkDeviceSize bytes, VkBufferUsageFlags usage,
                  VkMemoryPropertyFlags wanted, const char* what, VkBuffer& buffer,
                  VkDeviceMemory& memory) {
  auto info = makeInfo<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
  info.size = bytes;
  info.usage = usage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VK_CHECK(vkCreateBuffer(target.device, &info, nullptr, &buffer));
  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(target.device, buffer, &requirements);
  memory = allocateFor(target, requirements, wanted, what);
  VK_CHECK(vkBindBufferMemory(target.device, buffer, memory, 0));
}

constexpr VkMemoryPropertyFlags kHostVisible =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

// The staging buffer, its command buffer and fence; released however the upload ends.
struct UploadScratch {
  const PolytileUploadTarget& target;
  VkBuffer staging = VK_NULL_HANDLE;
  VkDeviceMemory staging_memory = VK_NULL_HANDLE;
  VkCommandBuffer command_buffer = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  ~UploadScratch() {
    if (fence) vkDestroyFence(target.device, fence, nullptr);
    if (command_buffer)
      vkFreeCommandBuffers(target.device, target.command_pool, 1, &command_buffer);
    if (staging) vkDestroyBuffer(target.device, staging, nullptr);
    if (staging_memory) vkFreeMemory(target.device, staging_memory, nullptr);
  }
};

void upload(const PolytileAsset& asset, const PolycellTables& tables,
            const PolytileUploadTarget& target, VkShaderStageFlags stages,
            PolytileDeviceObjects& out) {
  const VkDevice device = target.device;
  VkPhysicalDeviceProperties properties;
  vkGetPhysicalDeviceProperties(target.physical_device, &properties);
  VkPhysicalDeviceLimits limits = properties.limits;
  if (target.max_array_layers > 0)
    limits.maxImageArrayLayers = std::min(limits.maxImageArrayLayers, target.max_array_layers);
  const uint64_t table_bytes = uint64_t(tables.words.size()) * 4;
  checkTableLimits(tables.words.size() / 2, limits, properties.deviceName);
  const TileArrayPlan plan = planTileArray(asset, limits, properties.deviceName);
  out.uniform_values = tables.uniforms;
  out.uniform_values.offsets2.w = plan.columns;

  // Uniforms: host-visible, written once.
  createBuffer(target, sizeof(gpu::PolytileUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
               kHostVisible, "the polytile uniforms", out.uniforms, out.uniforms_memory);
  void* mapped = nullptr;
  VK_CHECK(vkMapMemory(device, out.uniforms_memory, 0, VK_WHOLE_SIZE, 0, &mapped));
  std::memcpy(mapped, &out.uniform_values, sizeof(gpu::PolytileUniforms));
  vkUnmapMemory(device, out.uniforms_memory);

  // A uniform texel buffer rather than a storage buffer: a CPU device gathers texel fetches in
  // vector registers but loads storage buffer words lane by lane.
  createBuffer(target, table_bytes,
               VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
               VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, "the polytile tables", out.tables,
               out.tables_memory);
  auto table_view_info =
      makeInfo<VkBufferViewCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO);
  table_view_info.buffer = out.tables;
  // Two words a texel: a cell's record, or a facelet's face and tile, in one fetch (uniform
  // texel buffer support of the format is required).
  table_view_info.format = VK_FORMAT_R32G32_UINT;
  table_view_info.range = VK_WHOLE_SIZE;
  VK_CHECK(vkCreateBufferView(device, &table_view_info, nullptr, &out.tables_view));

  auto image_info = makeInfo<VkImageCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO);
  image_info.imageType = VK_IMAGE_TYPE_2D;
  image_info.format = VK_FORMAT_R8G8B8A8_SRGB;
  image_info.extent = {plan.size, plan.size, 1};
  image_info.mipLevels = plan.levels;
  image_info.arrayLayers = plan.layers;
  image_info.samples = VK_SAMPLE_COUNT_1_BIT;
  image_info.tiling = VK_IMAGE_TILING_OPTIMAL;
  image_info.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  image_info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  image_info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  VK_CHECK(vkCreateImage(device, &image_info, nullptr, &out.tiles));
  VkMemoryRequirements image_requirements;
  vkGetImageMemoryRequirements(device, out.tiles, &image_requirements);
  out.tiles_memory = allocateFor(target, image_requirements, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                                 "the tile array");
  VK_CHECK(vkBindImageMemory(device, out.tiles, out.tiles_memory, 0));
  auto view_info = makeInfo<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
  view_info.image = out.tiles;
  view_info.viewType = VK_IMAGE_VIEW_TYPE_2D_ARRAY;
  view_info.format = image_info.format;
  view_info.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, plan.levels, 0, plan.layers};
  VK_CHECK(vkCreateImageView(device, &view_info, nullptr, &out.tiles_view));

  // One staging buffer: the tables, then the tile levels (16-byte aligned, a multiple of the
  // texel size as copies to images need).
  const VkDeviceSize tiles_offset = (table_bytes + 15) & ~VkDeviceSize(15);
  UploadScratch scratch{target};
  createBuffer(target, tiles_offset + plan.staging_bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
               kHostVisible, "the staging buffer", scratch.staging, scratch.staging_memory);
  VK_CHECK(vkMapMemory(device, scratch.staging_memory, 0, VK_WHOLE_SIZE, 0, &mapped));
  auto* bytes = static_cast<uint8_t*>(mapped);
  std::memcpy(bytes, tables.words.data(), table_bytes);
  for (uint32_t level = 0; level < plan.levels; ++level)
    std::memcpy(bytes + tiles_offset + plan.level_offsets[level], asset.mip_texels[level].data(),
                asset.mip_texels[level].size());
  vkUnmapMemory(device, scratch.staging_memory);
  std::vector<VkBufferImageCopy> copies = plan.copies;
  for (VkBufferImageCopy& copy : copies) copy.bufferOffset += tiles_offset;

  auto allocate =
      makeInfo<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
  allocate.commandPool = target.command_pool;
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VK_CHECK(vkAllocateCommandBuffers(device, &allocate, &scratch.command_buffer));
  const VkCommandBuffer cmd = scratch.command_buffer;
  auto begin = makeInfo<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  const VkBufferCopy table_copy{0, 0, table_bytes};
  vkCmdCopyBuffer(cmd, scratch.staging, out.tables, 1, &table_copy);
  auto barrier = makeInfo<VkImageMemoryBarrier>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER);
  barrier.srcQueueFamilyIndex = barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.image = out.tiles;
  barrier.subresourceRange = view_info.subresourceRange;
  barrier.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  barrier.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  barrier.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0,
                       nullptr, 0, nullptr, 1, &barrier);
  vkCmdCopyBufferToImage(cmd, scratch.staging, out.tiles, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                         uint32_t(copies.size()), copies.data());
  // Later submissions to this queue read the tables and tiles in any shader stage.
  barrier.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  barrier.newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
  barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
  auto memory_barrier = makeInfo<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
  memory_barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  memory_barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0,
                       1, &memory_barrier, 0, nullptr, 1, &barrier);
  VK_CHECK(vkEndCommandBuffer(cmd));
  auto fence_info = makeInfo<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
  VK_CHECK(vkCreateFence(device, &fence_info, nullptr, &scratch.fence));
  auto submit = makeInfo<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd;
  VK_CHECK(vkQueueSubmit(target.queue, 1, &submit, scratch.fence));
  VK_CHECK(
      vkWaitForFences(device, 1, &scratch.fence, VK_TRUE, std::numeric_limits<uint64_t>::max()));
  out.device_bytes = sizeof(gpu::PolytileUniforms) + table_bytes + plan.staging_bytes;

  // Trilinear within a tile; the gutters make clamping at the stored image's edge harmless.
  auto sampler_info = makeInfo<VkSamplerCreateInfo>(VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO);
  sampler_info.magFilter = sampler_info.minFilter = VK_FILTER_LINEAR;
  sampler_info.mipmapMode = VK_SAMPLER_MIPMAP_MODE_LINEAR;
  sampler_info.addressModeU = sampler_info.addressModeV = sampler_info.addressModeW =
      VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  sampler_info.maxLod = float(plan.levels - 1);
  VK_CHECK(vkCreateSampler(device, &sampler_info, nullptr, &out.sampler));

  const VkDescriptorSetLayoutBinding bindings[] = {
      {gpu::kPolytileUniformsBinding, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, stages, nullptr},
      {gpu::kPolytileTablesBinding, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 1, stages, nullptr},
      {gpu::kPolytileTilesBinding, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, stages, nullptr}};
  auto set_info = makeInfo<VkDescriptorSetLayoutCreateInfo>(
      VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
  set_info.bindingCount = 3;
  set_info.pBindings = bindings;
  VK_CHECK(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &out.set_layout));
  const VkDescriptorPoolSize pool_sizes[] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1},
                                             {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 1},
                                             {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1}};
  auto pool_info =
      makeInfo<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
  pool_info.maxSets = 1;
  pool_info.poolSizeCount = 3;
  pool_info.pPoolSizes = pool_sizes;
  VK_CHECK(vkCreateDescriptorPool(device, &pool_info, nullptr, &out.pool));
  auto set_allocate =
      makeInfo<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
  set_allocate.descriptorPool = out.pool;
  set_allocate.descriptorSetCount = 1;
  set_allocate.pSetLayouts = &out.set_layout;
  VK_CHECK(vkAllocateDescriptorSets(device, &set_allocate, &out.set));

  const VkDescriptorBufferInfo uniform_info{out.uniforms, 0, sizeof(gpu::PolytileUniforms)};
  const VkDescriptorImageInfo image_descriptor{out.sampler, out.tiles_view,
                                               VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
  VkWriteDescriptorSet writes[3];
  for (int i = 0; i < 3; ++i) {
    writes[i] = makeInfo<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    writes[i].dstSet = out.set;
    writes[i].dstBinding = bindings[i].binding;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = bindings[i].descriptorType;
  }
  writes[0].pBufferInfo = &uniform_info;
  writes[1].pTexelBufferView = &out.tables_view;
  writes[2].pImageInfo = &image_descriptor;
  vkUpdateDescriptorSets(device, 3, writes, 0, nullptr);
}

}  // namespace

PolytileDeviceObjects uploadPolytileAsset(const PolytileAsset& asset, const Mesh& mesh,
                                          const PolytileUploadTarget& target,
                                          VkShaderStageFlags stages) {
  // The tables' fallback records are of the mapped mesh.
  const Mesh mapped = assetMesh(asset, mesh, "upload");
  return uploadPolytileTables(buildPolycellTables(asset, &mapped), asset, target, stages);
}

PolytileDeviceObjects uploadPolytileTables(const PolycellTables& tables, const PolytileAsset& asset,
                                           const PolytileUploadTarget& target, VkShaderStageFlags stages) {
  PolytileDeviceObjects objects;
  try {
    upload(asset, tables, target, stages, objects);
  } catch (...) {
    destroyPolytileDeviceObjects(target.device, objects);
    throw;
  }
  return objects;
}

void destroyPolytileDeviceObjects(VkDevice device, PolytileDeviceObjects& objects) {
  if (objects.pool) vkDestroyDescriptorPool(device, objects.pool, nullptr);
  if (objects.set_layout) vkDestroyDescriptorSetLayout(device, objects.set_layout, nullptr);
  if (objects.sampler) vkDestroySampler(device, objects.sampler, nullptr);
  if (objects.tiles_view) vkDestroyImageView(device, objects.tiles_view, nullptr);
  if (objects.tiles) vkDestroyImage(device, objects.tiles, nullptr);
  if (objects.tables_view) vkDestroyBufferView(device, objects.tables_view, nullptr);
  if (objects.tables) vkDestroyBuffer(device, objects.tables, nullptr);
  if (objects.uniforms) vkDestroyBuffer(device, objects.uniforms, nullptr);
  for (VkDeviceMemory memory :
       {objects.tiles_memory, objects.tables_memory, objects.uniforms_memory})
    if (memory) vkFreeMemory(device, memory, nullptr);
  objects = PolytileDeviceObjects{};
}

}  // namespace polytile
