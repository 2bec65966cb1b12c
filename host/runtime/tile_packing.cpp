#include "runtime/tile_packing.h"

#include <algorithm>
#include <string>

#include "core/error.h"

namespace polytile {

void checkTableLimits(uint64_t table_texels, const VkPhysicalDeviceLimits& limits,
                      std::string_view device_name) {
  if (table_texels > limits.maxTexelBufferElements)
    throw Error("the polycell tables need " + std::to_string(table_texels) + " texels; " +
                std::string(device_name) + " binds at most " +
                std::to_string(limits.maxTexelBufferElements) +
                " (maxTexelBufferElements): use a coarser cube size");
}

TileArrayPlan planTileArray(const PolytileAsset& asset, const VkPhysicalDeviceLimits& limits,
                            std::string_view device_name) {
  TileArrayPlan plan;
  // Tiles go one per array layer; past maxImageArrayLayers, each layer holds an atlas of
  // columns x columns tiles (their gutters keep filtering inside each slot at every level).
  const uint32_t tile_size = uint32_t(asset.storedSize(0));
  const uint32_t max_layers = std::max(limits.maxImageArrayLayers, 1u);
  while (uint64_t(plan.columns) * plan.columns * max_layers < asset.tile_count) ++plan.columns;
  const uint64_t size = uint64_t(plan.columns) * tile_size;
  if (asset.tile_count == 0 || size > limits.maxImageDimension2D)
    throw Error("the asset's " + std::to_string(asset.tile_count) + " tiles of " +
                std::to_string(tile_size) + " texels do not fit " + std::string(device_name) +
                "'s tile arrays (" + std::to_string(max_layers) + " layers of at most " +
                std::to_string(limits.maxImageDimension2D) + " texels a side)");
  const uint32_t per_layer = plan.columns * plan.columns;
  plan.size = uint32_t(size);
  plan.layers = (asset.tile_count + per_layer - 1) / per_layer;
  plan.levels = uint32_t(asset.mip_levels);
  // Level by level: one copy for all layers with one tile each, else one per tile.
  for (uint32_t level = 0; level < plan.levels; ++level) {
    const uint32_t n = uint32_t(asset.storedSize(int(level)));
    plan.level_offsets.push_back(plan.staging_bytes);
    if (plan.columns == 1) {
      VkBufferImageCopy copy{};
      copy.bufferOffset = plan.staging_bytes;
      copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, level, 0, asset.tile_count};
      copy.imageExtent = {n, n, 1};
      plan.copies.push_back(copy);
    } else {
      for (uint32_t tile = 0; tile < asset.tile_count; ++tile) {
        const uint32_t slot = tile % per_layer;
        VkBufferImageCopy copy{};
        copy.bufferOffset = plan.staging_bytes + VkDeviceSize(tile) * n * n * 4;
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, level, tile / per_layer, 1};
        copy.imageOffset = {int32_t((slot % plan.columns) * n), int32_t((slot / plan.columns) * n),
                            0};
        copy.imageExtent = {n, n, 1};
        plan.copies.push_back(copy);
      }
    }
    plan.staging_bytes += asset.mip_texels[level].size();
  }
  return plan;
}

}  // namespace polytile
