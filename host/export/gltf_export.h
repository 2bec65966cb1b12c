#pragma once
// Export of a textured mesh to one glTF 2.0 binary (.glb): the mesh with normals and its
// _POLYTILE_POS attribute, plus the lookup data and the Wang tiles of the polytile asset under
// the EXT_polytile primitive extension, so an engine needs no polytile code to load it
// (schema and binding: docs/gltf-extension.md).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "asset/asset.h"
#include "core/mesh.h"

namespace polytile {

inline constexpr const char* kGltfPolytileExtension = "EXT_polytile";
inline constexpr int kGltfPolytileExtensionVersion = 3;

// Sizes of what was written (docs/gltf-extension.md, "Export statistics").
struct GltfExportStats {
  uint64_t vertices = 0;
  uint64_t triangles = 0;
  bool optimized_positions = false;  // _POLYTILE_POS holds asset.polycube_positions
  uint64_t uniform_bytes = 0;        // 96
  uint64_t table_words = 0;
  std::vector<uint64_t> tile_image_bytes;  // PNG size per mip level
  uint64_t json_bytes = 0;                 // JSON chunk, padding included
  uint64_t binary_bytes = 0;               // BIN chunk, padding included
  uint64_t file_bytes = 0;
  double milliseconds = 0.0;
};

// The .glb bytes of `mesh` textured by `asset`: the mesh the asset maps (assetMesh: the mesh,
// or its subdivision when the asset was built with one). Precondition-like checks on user data
// throw polytile::Error (one line): the asset was built from another mesh (fingerprint), the asset
// has no tiles, or the tables do not fit 32-bit offsets. `stats`, when given, is filled.
std::vector<uint8_t> exportGltfBinary(const Mesh& mesh, const PolytileAsset& asset,
                                      GltfExportStats* stats = nullptr);

// exportGltfBinary written atomically to `path` (a failure leaves `path` untouched).
void writeGltfBinary(const std::filesystem::path& path, const Mesh& mesh,
                     const PolytileAsset& asset, GltfExportStats* stats = nullptr);

// The statistics as a JSON object (docs/gltf-extension.md).
std::string gltfExportStatsJson(const GltfExportStats& stats);

}  // namespace polytile
