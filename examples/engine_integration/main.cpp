// engine_integration <mesh> <asset.polytile> <out.png> [--unlit]: what an engine does to texture a
// mesh with polytile. It owns its Vulkan instance, device, queue and command pool; polytile only
// uploads the asset (uploadPolytileAsset) and provides the shader include. One 320x240 frame
// is rendered offscreen with our own shaders (shaders/mesh.*) and written as a PNG.
// Honours the loader's VK_DRIVER_FILES (the first device is used) and, with
// POLYTILE_VALIDATION=1, enables the Khronos validation layer.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>
#include <glm/glm.hpp>

#include "asset/asset.h"
#include "io/mesh_io.h"
#include "render/render_setup.h"
#include "runtime/device_upload.h"
#include "vk/check.h"

#include "mesh_frag.h"
#include "mesh_vert.h"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb_image_write.h>

namespace {

constexpr uint32_t kWidth = 320, kHeight = 240;
constexpr VkFormat kColourFormat = VK_FORMAT_R8G8B8A8_SRGB, kDepthFormat = VK_FORMAT_D32_SFLOAT;

struct PushConstants {
  glm::mat4 mvp;
  glm::vec4 light;
};

struct Engine {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t family = 0;
  VkCommandPool pool = VK_NULL_HANDLE;
  std::vector<VkDeviceMemory> memories;  // freed at the end, with everything else below
  std::vector<VkBuffer> buffers;
  std::vector<VkImage> images;
  std::vector<VkImageView> views;

  uint32_t memoryType(uint32_t bits, VkMemoryPropertyFlags wanted) const {
    VkPhysicalDeviceMemoryProperties properties;
    vkGetPhysicalDeviceMemoryProperties(physical, &properties);
    for (uint32_t i = 0; i < properties.memoryTypeCount; ++i)
      if ((bits & (1u << i)) && (properties.memoryTypes[i].propertyFlags & wanted) == wanted)
        return i;
    throw std::runtime_error("no suitable memory type");
  }
  VkDeviceMemory allocate(const VkMemoryRequirements& requirements, VkMemoryPropertyFlags wanted) {
    VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    info.allocationSize = requirements.size;
    info.memoryTypeIndex = memoryType(requirements.memoryTypeBits, wanted);
    VkDeviceMemory memory;
    VK_CHECK(vkAllocateMemory(device, &info, nullptr, &memory));
    memories.push_back(memory);
    return memory;
  }
  // A host-visible buffer holding `bytes` (or zeros when `data` is null); returns its mapping.
  VkBuffer buffer(VkDeviceSize size, VkBufferUsageFlags usage, const void* data,
                  void** mapping = nullptr) {
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = usage;
    VkBuffer buffer;
    VK_CHECK(vkCreateBuffer(device, &info, nullptr, &buffer));
    buffers.push_back(buffer);
    VkMemoryRequirements requirements;
    vkGetBufferMemoryRequirements(device, buffer, &requirements);
    const VkDeviceMemory memory = allocate(
        requirements, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    VK_CHECK(vkBindBufferMemory(device, buffer, memory, 0));
    void* mapped;
    VK_CHECK(vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &mapped));
    if (data) std::memcpy(mapped, data, size);
    if (mapping) *mapping = mapped;
    return buffer;
  }
  VkImageView attachment(VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect,
                         VkImage* out) {
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {kWidth, kHeight, 1};
    info.mipLevels = info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.usage = usage;
    VkImage image;
    VK_CHECK(vkCreateImage(device, &info, nullptr, &image));
    images.push_back(image);
    VkMemoryRequirements requirements;
    vkGetImageMemoryRequirements(device, image, &requirements);
    VK_CHECK(vkBindImageMemory(device, image,
                               allocate(requirements, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT), 0));
    VkImageViewCreateInfo view_info{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view_info.image = image;
    view_info.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view_info.format = format;
    view_info.subresourceRange = {aspect, 0, 1, 0, 1};
    VkImageView view;
    VK_CHECK(vkCreateImageView(device, &view_info, nullptr, &view));
    views.push_back(view);
    if (out) *out = image;
    return view;
  }
};

void createDevice(Engine& e) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "polytile engine_integration";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo instance_info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  instance_info.pApplicationInfo = &app;
  const char* validation = "VK_LAYER_KHRONOS_validation";
  const char* wanted = std::getenv("POLYTILE_VALIDATION");
  if (wanted && std::string(wanted) == "1") {
    uint32_t count = 0;
    vkEnumerateInstanceLayerProperties(&count, nullptr);
    std::vector<VkLayerProperties> layers(count);
    vkEnumerateInstanceLayerProperties(&count, layers.data());
    for (const VkLayerProperties& layer : layers)
      if (std::strcmp(layer.layerName, validation) == 0) {
        instance_info.enabledLayerCount = 1;
        instance_info.ppEnabledLayerNames = &validation;
      }
  }
  VK_CHECK(vkCreateInstance(&instance_info, nullptr, &e.instance));
  uint32_t count = 1;
  const VkResult result = vkEnumeratePhysicalDevices(e.instance, &count, &e.physical);
  if ((result != VK_SUCCESS && result != VK_INCOMPLETE) || count == 0)
    throw std::runtime_error("no Vulkan device");
  vkGetPhysicalDeviceQueueFamilyProperties(e.physical, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(e.physical, &count, families.data());
  while (e.family < count && !(families[e.family].queueFlags & VK_QUEUE_GRAPHICS_BIT)) ++e.family;
  if (e.family == count) throw std::runtime_error("the device has no graphics queue");
  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = e.family;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  VK_CHECK(vkCreateDevice(e.physical, &device_info, nullptr, &e.device));
  vkGetDeviceQueue(e.device, e.family, 0, &e.queue);
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = e.family;
  VK_CHECK(vkCreateCommandPool(e.device, &pool_info, nullptr, &e.pool));
}

VkShaderModule shaderModule(VkDevice device, const uint32_t* code, size_t bytes) {
  VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  info.codeSize = bytes;
  info.pCode = code;
  VkShaderModule module;
  VK_CHECK(vkCreateShaderModule(device, &info, nullptr, &module));
  return module;
}

int run(const char* mesh_path, const char* asset_path, const char* png_path, bool unlit) {
  const polytile::PolytileAsset asset = polytile::loadAsset(asset_path);
  // The vertices the asset's coordinates belong to: the mesh, or its subdivision.
  const polytile::Mesh mesh = polytile::assetMesh(asset, polytile::loadMesh(mesh_path), mesh_path);
  Engine e;
  createDevice(e);

  // 1. polytile's resources on our device, for our fragment stage.
  polytile::PolytileDeviceObjects polytile_objects = polytile::uploadPolytileAsset(
      asset, mesh, {e.physical, e.device, e.queue, e.pool}, VK_SHADER_STAGE_FRAGMENT_BIT);

  // 2. Vertex data: position, normal, and the position polytile maps (_POLYTILE_POS if any).
  const std::vector<glm::vec3> normals = polytile::vertexNormals(mesh);
  const std::vector<glm::vec3>& mapped =
      asset.polycube_positions.empty() ? mesh.positions : asset.polycube_positions;
  const VkDeviceSize vertex_bytes = mesh.positions.size() * sizeof(glm::vec3);
  const VkBuffer vertex_buffers[3] = {
      e.buffer(vertex_bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, mesh.positions.data()),
      e.buffer(vertex_bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, normals.data()),
      e.buffer(vertex_bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, mapped.data())};
  const VkBuffer index_buffer = e.buffer(mesh.triangles.size() * sizeof(glm::uvec3),
                                         VK_BUFFER_USAGE_INDEX_BUFFER_BIT, mesh.triangles.data());

  // 3. Targets, render pass, pipeline: set 0 is ours (empty), set 1 polytile's.
  VkImage colour_image;
  const VkImageView colour_view = e.attachment(
      kColourFormat, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
      VK_IMAGE_ASPECT_COLOR_BIT, &colour_image);
  const VkImageView depth_view =
      e.attachment(kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                   VK_IMAGE_ASPECT_DEPTH_BIT, nullptr);
  VkAttachmentDescription attachments[2] = {};
  attachments[0] = {0,
                    kColourFormat,
                    VK_SAMPLE_COUNT_1_BIT,
                    VK_ATTACHMENT_LOAD_OP_CLEAR,
                    VK_ATTACHMENT_STORE_OP_STORE,
                    VK_ATTACHMENT_LOAD_OP_DONT_CARE,
                    VK_ATTACHMENT_STORE_OP_DONT_CARE,
                    VK_IMAGE_LAYOUT_UNDEFINED,
                    VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL};
  attachments[1] = {0,
                    kDepthFormat,
                    VK_SAMPLE_COUNT_1_BIT,
                    VK_ATTACHMENT_LOAD_OP_CLEAR,
                    VK_ATTACHMENT_STORE_OP_DONT_CARE,
                    VK_ATTACHMENT_LOAD_OP_DONT_CARE,
                    VK_ATTACHMENT_STORE_OP_DONT_CARE,
                    VK_IMAGE_LAYOUT_UNDEFINED,
                    VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  const VkAttachmentReference colour_ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  const VkAttachmentReference depth_ref{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  VkSubpassDescription subpass{};
  subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  subpass.colorAttachmentCount = 1;
  subpass.pColorAttachments = &colour_ref;
  subpass.pDepthStencilAttachment = &depth_ref;
  // The copy to the readback buffer waits for the colour writes.
  const VkSubpassDependency dependency{0,
                                       VK_SUBPASS_EXTERNAL,
                                       VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                                       VK_PIPELINE_STAGE_TRANSFER_BIT,
                                       VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                                       VK_ACCESS_TRANSFER_READ_BIT,
                                       0};
  VkRenderPassCreateInfo pass_info{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  pass_info.attachmentCount = 2;
  pass_info.pAttachments = attachments;
  pass_info.subpassCount = 1;
  pass_info.pSubpasses = &subpass;
  pass_info.dependencyCount = 1;
  pass_info.pDependencies = &dependency;
  VkRenderPass render_pass;
  VK_CHECK(vkCreateRenderPass(e.device, &pass_info, nullptr, &render_pass));
  const VkImageView framebuffer_views[2] = {colour_view, depth_view};
  VkFramebufferCreateInfo framebuffer_info{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  framebuffer_info.renderPass = render_pass;
  framebuffer_info.attachmentCount = 2;
  framebuffer_info.pAttachments = framebuffer_views;
  framebuffer_info.width = kWidth;
  framebuffer_info.height = kHeight;
  framebuffer_info.layers = 1;
  VkFramebuffer framebuffer;
  VK_CHECK(vkCreateFramebuffer(e.device, &framebuffer_info, nullptr, &framebuffer));

  VkDescriptorSetLayoutCreateInfo empty_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  VkDescriptorSetLayout engine_set_layout;
  VK_CHECK(vkCreateDescriptorSetLayout(e.device, &empty_info, nullptr, &engine_set_layout));
  const VkDescriptorSetLayout set_layouts[2] = {engine_set_layout, polytile_objects.set_layout};
  const VkPushConstantRange push_range{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                                       sizeof(PushConstants)};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 2;
  layout_info.pSetLayouts = set_layouts;
  layout_info.pushConstantRangeCount = 1;
  layout_info.pPushConstantRanges = &push_range;
  VkPipelineLayout pipeline_layout;
  VK_CHECK(vkCreatePipelineLayout(e.device, &layout_info, nullptr, &pipeline_layout));

  const VkShaderModule vert = shaderModule(e.device, kMesh_vert, sizeof(kMesh_vert));
  const VkShaderModule frag = shaderModule(e.device, kMesh_frag, sizeof(kMesh_frag));
  VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
  stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
  stages[0].module = vert;
  stages[0].pName = "main";
  stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
  stages[1].module = frag;
  stages[1].pName = "main";
  VkVertexInputBindingDescription vertex_bindings[3];
  VkVertexInputAttributeDescription vertex_attributes[3];
  for (uint32_t i = 0; i < 3; ++i) {
    vertex_bindings[i] = {i, sizeof(glm::vec3), VK_VERTEX_INPUT_RATE_VERTEX};
    vertex_attributes[i] = {i, i, VK_FORMAT_R32G32B32_SFLOAT, 0};
  }
  VkPipelineVertexInputStateCreateInfo vertex_input{
      VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  vertex_input.vertexBindingDescriptionCount = vertex_input.vertexAttributeDescriptionCount = 3;
  vertex_input.pVertexBindingDescriptions = vertex_bindings;
  vertex_input.pVertexAttributeDescriptions = vertex_attributes;
  VkPipelineInputAssemblyStateCreateInfo assembly{
      VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  const VkViewport viewport{0, 0, float(kWidth), float(kHeight), 0, 1};
  const VkRect2D scissor{{0, 0}, {kWidth, kHeight}};
  VkPipelineViewportStateCreateInfo viewport_state{
      VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  viewport_state.viewportCount = viewport_state.scissorCount = 1;
  viewport_state.pViewports = &viewport;
  viewport_state.pScissors = &scissor;
  VkPipelineRasterizationStateCreateInfo raster{
      VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  raster.cullMode = VK_CULL_MODE_NONE;
  raster.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo multisample{
      VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo depth{
      VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  depth.depthTestEnable = depth.depthWriteEnable = VK_TRUE;
  depth.depthCompareOp = VK_COMPARE_OP_LESS;
  VkPipelineColorBlendAttachmentState blend_attachment{};
  blend_attachment.colorWriteMask = 0xF;
  VkPipelineColorBlendStateCreateInfo blend{
      VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  blend.attachmentCount = 1;
  blend.pAttachments = &blend_attachment;
  VkGraphicsPipelineCreateInfo pipeline_info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  pipeline_info.stageCount = 2;
  pipeline_info.pStages = stages;
  pipeline_info.pVertexInputState = &vertex_input;
  pipeline_info.pInputAssemblyState = &assembly;
  pipeline_info.pViewportState = &viewport_state;
  pipeline_info.pRasterizationState = &raster;
  pipeline_info.pMultisampleState = &multisample;
  pipeline_info.pDepthStencilState = &depth;
  pipeline_info.pColorBlendState = &blend;
  pipeline_info.layout = pipeline_layout;
  pipeline_info.renderPass = render_pass;
  VkPipeline pipeline;
  VK_CHECK(
      vkCreateGraphicsPipelines(e.device, VK_NULL_HANDLE, 1, &pipeline_info, nullptr, &pipeline));

  // 4. One frame. The camera is polytile's default view of the bounding box (any would do).
  polytile::RenderOptions view_options;
  view_options.width = int(kWidth);
  view_options.height = int(kHeight);
  const polytile::RenderView view =
      polytile::makeRenderView(polytile::meshBounds(mesh), view_options);
  const PushConstants constants{glm::mat4(view.mvp),
                                glm::vec4(glm::vec3(view.light), unlit ? 1.0f : 0.0f)};
  void* pixels = nullptr;
  const VkBuffer readback = e.buffer(VkDeviceSize(kWidth) * kHeight * 4,
                                     VK_BUFFER_USAGE_TRANSFER_DST_BIT, nullptr, &pixels);
  VkCommandBufferAllocateInfo allocate{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  allocate.commandPool = e.pool;
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VkCommandBuffer cmd;
  VK_CHECK(vkAllocateCommandBuffers(e.device, &allocate, &cmd));
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
  VkClearValue clears[2];
  clears[0].color = {{0.0f, 0.0f, 0.0f, 1.0f}};
  clears[1].depthStencil = {1.0f, 0};
  VkRenderPassBeginInfo pass_begin{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  pass_begin.renderPass = render_pass;
  pass_begin.framebuffer = framebuffer;
  pass_begin.renderArea = scissor;
  pass_begin.clearValueCount = 2;
  pass_begin.pClearValues = clears;
  vkCmdBeginRenderPass(cmd, &pass_begin, VK_SUBPASS_CONTENTS_INLINE);
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_layout, /*firstSet=*/1, 1,
                          &polytile_objects.set, 0, nullptr);
  vkCmdPushConstants(cmd, pipeline_layout, push_range.stageFlags, 0, sizeof(constants), &constants);
  const VkDeviceSize offsets[3] = {0, 0, 0};
  vkCmdBindVertexBuffers(cmd, 0, 3, vertex_buffers, offsets);
  vkCmdBindIndexBuffer(cmd, index_buffer, 0, VK_INDEX_TYPE_UINT32);
  vkCmdDrawIndexed(cmd, uint32_t(mesh.triangles.size() * 3), 1, 0, 0, 0);
  vkCmdEndRenderPass(cmd);
  const VkBufferImageCopy copy{
      0, 0, 0, {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1}, {0, 0, 0}, {kWidth, kHeight, 1}};
  vkCmdCopyImageToBuffer(cmd, colour_image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback, 1,
                         &copy);
  VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                       &to_host, 0, nullptr, 0, nullptr);
  VK_CHECK(vkEndCommandBuffer(cmd));
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence;
  VK_CHECK(vkCreateFence(e.device, &fence_info, nullptr, &fence));
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd;
  VK_CHECK(vkQueueSubmit(e.queue, 1, &submit, fence));
  VK_CHECK(vkWaitForFences(e.device, 1, &fence, VK_TRUE, std::numeric_limits<uint64_t>::max()));
  const bool written =
      stbi_write_png(png_path, int(kWidth), int(kHeight), 4, pixels, int(kWidth) * 4) != 0;

  // 5. Teardown: ours, then polytile's, then the device.
  vkDestroyFence(e.device, fence, nullptr);
  vkDestroyPipeline(e.device, pipeline, nullptr);
  vkDestroyShaderModule(e.device, vert, nullptr);
  vkDestroyShaderModule(e.device, frag, nullptr);
  vkDestroyPipelineLayout(e.device, pipeline_layout, nullptr);
  vkDestroyDescriptorSetLayout(e.device, engine_set_layout, nullptr);
  vkDestroyFramebuffer(e.device, framebuffer, nullptr);
  vkDestroyRenderPass(e.device, render_pass, nullptr);
  polytile::destroyPolytileDeviceObjects(e.device, polytile_objects);
  for (VkImageView v : e.views) vkDestroyImageView(e.device, v, nullptr);
  for (VkImage i : e.images) vkDestroyImage(e.device, i, nullptr);
  for (VkBuffer b : e.buffers) vkDestroyBuffer(e.device, b, nullptr);
  for (VkDeviceMemory m : e.memories) vkFreeMemory(e.device, m, nullptr);
  vkDestroyCommandPool(e.device, e.pool, nullptr);
  vkDestroyDevice(e.device, nullptr);
  vkDestroyInstance(e.instance, nullptr);
  if (!written) throw std::runtime_error(std::string("cannot write ") + png_path);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const bool unlit = argc == 5 && std::string(argv[4]) == "--unlit";
  if (argc != 4 && !unlit) {
    std::fprintf(stderr, "usage: %s <mesh> <asset.polytile> <out.png> [--unlit]\n", argv[0]);
    return 2;
  }
  try {
    return run(argv[1], argv[2], argv[3], unlit);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engine_integration: %s\n", error.what());
    return 1;
  }
}
