#pragma once
// The runtime include's resources (shaders/polytile.glsl) on a device the caller owns: an
// engine keeps its instance, device, queue and command pool and gets plain Vulkan handles
// back. docs/integration.md walks through the whole integration.
//
//   PolytileDeviceObjects objects = uploadPolytileAsset(asset, mesh, {physical, device, queue,
//   pool},
//                                                       VK_SHADER_STAGE_FRAGMENT_BIT);
//   ... vkCmdBindDescriptorSets(cmd, ..., layout, /*firstSet=*/POLYTILE_SET, 1, &objects.set, 0,
//   nullptr); destroyPolytileDeviceObjects(device, objects);  // after the GPU is done with them
#include <cstdint>

#include <vulkan/vulkan.h>

#include "asset/asset.h"
#include "core/mesh.h"
#include "mapping/polycell_map.h"
#include "polytile_layout.h"

namespace polytile {

// Where uploadPolytileAsset works. `queue` must come from the family `command_pool` was
// created for; the resources are owned by that family (exclusive sharing), so another
// family's queue needs a queue family ownership transfer before using them.
struct PolytileUploadTarget {
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  VkCommandPool command_pool = VK_NULL_HANDLE;
  // At most this many array layers for the tiles (0: the device's maxImageArrayLayers); past
  // the cap they are packed into atlases, as past the device's limit (uniforms.offsets2.w).
  uint32_t max_array_layers = 0;
};

// Every handle uploadPolytileAsset made; the caller owns them all. `set` is written with the
// three bindings of polytile_layout.h and stays valid until the pool is destroyed.
struct PolytileDeviceObjects {
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;  // use it at index POLYTILE_SET
  VkDescriptorPool pool = VK_NULL_HANDLE;             // holds `set` only
  VkDescriptorSet set = VK_NULL_HANDLE;
  VkBuffer uniforms = VK_NULL_HANDLE;  // PolytileUniforms, host-visible
  VkBuffer tables = VK_NULL_HANDLE;    // the lookup tables, device-local
  // R32G32_UINT view of `tables` (uniform texel buffer)
  VkBufferView tables_view = VK_NULL_HANDLE;
  VkImage tiles = VK_NULL_HANDLE;      // RGBA8 sRGB 2D array with mips, SHADER_READ_ONLY_OPTIMAL
  VkImageView tiles_view = VK_NULL_HANDLE;
  VkSampler sampler = VK_NULL_HANDLE;  // trilinear, clamp to edge
  VkDeviceMemory uniforms_memory = VK_NULL_HANDLE, tables_memory = VK_NULL_HANDLE,
                 tiles_memory = VK_NULL_HANDLE;
  gpu::PolytileUniforms uniform_values{};  // what `uniforms` holds
  uint64_t device_bytes = 0;               // uniforms + tables + tiles
};

// Builds the lookup tables of `asset` with `mesh` (the mesh it was built from, or the mesh it
// maps, assetMesh, as a glTF export holds it: for the fallback records of buildPolycellTables),
// packs the tiles like PolycellResources, uploads both through one staging buffer and one
// submission on `target.queue`, and waits for it (vkQueueWaitIdle is not used; a fence is). The
// tiles are ready for `stages` of any command submitted to that queue afterwards. Throws
// polytile::Error for a mesh that is neither, when the device's limits (texel buffer elements,
// array layers, image size) cannot hold the asset, naming the limit; polytile::VulkanError when a
// Vulkan call fails. Nothing leaks on either.
PolytileDeviceObjects uploadPolytileAsset(const PolytileAsset& asset, const Mesh& mesh,
                                          const PolytileUploadTarget& target,
                                          VkShaderStageFlags stages);

// The same with lookup tables already built (buildPolycellTables of `asset`, possibly with
// another face table, as the naive ablation's).
PolytileDeviceObjects uploadPolytileTables(const PolycellTables& tables, const PolytileAsset& asset,
                                           const PolytileUploadTarget& target, VkShaderStageFlags stages);

// Destroys every non-null handle in `objects` and resets it. The caller makes sure the GPU
// no longer uses them (a fence, vkDeviceWaitIdle).
void destroyPolytileDeviceObjects(VkDevice device, PolytileDeviceObjects& objects);

}  // namespace polytile
