#pragma once
// How an asset's tiles are packed into a sampler2DArray with mips, as shaders/polytile.glsl
// reads them (uniforms.offsets2.w, shared/polytile_layout.h): one tile per layer, or, past
// the device's maxImageArrayLayers, an atlas of columns x columns tiles per layer. Shared by
// PolycellResources (a polytile gpu::Context) and uploadPolytileAsset (the caller's device).
#include <cstdint>
#include <string_view>
#include <vector>

#include <vulkan/vulkan.h>

#include "asset/asset.h"

namespace polytile {

struct TileArrayPlan {
  uint32_t size = 0;     // texels a side of a layer at level 0 (columns * stored tile size)
  uint32_t columns = 1;  // tiles per atlas row: the value of uniforms.offsets2.w
  uint32_t layers = 0;
  uint32_t levels = 0;  // asset.mip_levels
  // Staging layout: asset.mip_texels[l] at level_offsets[l], back to back (staging_bytes in
  // all); `copies` take it into the image (bufferOffset relative to the staging start).
  std::vector<VkDeviceSize> level_offsets;
  VkDeviceSize staging_bytes = 0;
  std::vector<VkBufferImageCopy> copies;
};

// Throws polytile::Error, naming `device_name` and the limit, when the asset has no tiles or
// its tiles do not fit the device's array layers and image size.
TileArrayPlan planTileArray(const PolytileAsset& asset, const VkPhysicalDeviceLimits& limits,
                            std::string_view device_name);

// Throws polytile::Error when `table_texels` exceed maxTexelBufferElements (the tables are one
// uniform texel buffer of two-word texels, PolycellTables::words).
void checkTableLimits(uint64_t table_texels, const VkPhysicalDeviceLimits& limits,
                      std::string_view device_name);

}  // namespace polytile
