#include "export/gltf_export.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "io/image_io.h"
#include "mapping/polycell_map.h"
#include "render/render_setup.h"

namespace polytile {
namespace {

using nlohmann::json;

// glTF enums.
constexpr int kFloat = 5126;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kTriangles = 4;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kGlbVersion = 2;
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

// The BIN chunk under construction: every view starts 4-byte aligned (float and uint32
// accessors need it).
struct BinaryBuilder {
  std::vector<uint8_t> bytes;
  json views = json::array();

  int add(const void* data, size_t size, int target = 0) {
    while (bytes.size() % 4 != 0) bytes.push_back(0);
    json view = {{"buffer", 0}, {"byteOffset", bytes.size()}, {"byteLength", size}};
    if (target != 0) view["target"] = target;
    const auto* p = static_cast<const uint8_t*>(data);
    bytes.insert(bytes.end(), p, p + size);
    views.push_back(std::move(view));
    return int(views.size()) - 1;
  }
};

void appendBytes(std::vector<uint8_t>* out, const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

void appendLe32(std::vector<uint8_t>* out, uint32_t value) {
  const uint8_t b[4] = {uint8_t(value), uint8_t(value >> 8), uint8_t(value >> 16),
                        uint8_t(value >> 24)};
  appendBytes(out, b, 4);
}

// One PNG of all tiles of a level, stacked: image row t * n + r is stored row r of tile t
// (rows bottom-up in the tile, so the file is in upload order; docs/gltf-extension.md).
std::vector<uint8_t> encodeTileLevel(const PolytileAsset& asset, int level) {
  const uint64_t n = uint64_t(asset.storedSize(level));
  const uint64_t height = n * asset.tile_count;
  if (height > uint64_t(std::numeric_limits<int>::max() / 8))
    throw Error("cannot export: " + std::to_string(asset.tile_count) + " tiles of " +
                std::to_string(n) + " texels make a PNG too tall for one image");
  const std::vector<uint8_t>& texels = asset.mip_texels[size_t(level)];
  if (texels.size() != n * height * 4)
    throw Error("cannot export: the asset's mip level " + std::to_string(level) + " holds " +
                std::to_string(texels.size()) + " bytes, not " + std::to_string(n * height * 4));
  const Image stacked{int(n), int(height), texels};
  return encodePng(stacked, "the tiles of mip level " + std::to_string(level));
}

json floats(const glm::vec3& v) {
  return json::array({v.x, v.y, v.z});
}

}  // namespace

std::vector<uint8_t> exportGltfBinary(const Mesh& input_mesh, const PolytileAsset& asset,
                                      GltfExportStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  // The mesh the asset maps: an engine draws the subdivision the positions belong to.
  const Mesh mesh = assetMesh(asset, input_mesh, "export");
  if (asset.tile_count == 0 || asset.mip_levels <= 0 ||
      asset.mip_texels.size() != size_t(asset.mip_levels))
    throw Error("cannot export: the asset has no tiles");
  if (!asset.polycube_positions.empty() && asset.polycube_positions.size() != mesh.positions.size())
    throw Error("cannot export: the asset has " + std::to_string(asset.polycube_positions.size()) +
                " polycube positions for " + std::to_string(mesh.positions.size()) + " vertices");

  const PolycellTables tables = buildPolycellTables(asset, &mesh);
  const std::vector<glm::vec3> normals = vertexNormals(mesh);
  const std::vector<glm::vec3>& polytile_positions =
      asset.polycube_positions.empty() ? mesh.positions : asset.polycube_positions;

  const size_t vertex_count = mesh.positions.size();
  BinaryBuilder bin;
  json accessors = json::array();
  auto vec3Accessor = [&](const std::vector<glm::vec3>& values, bool bounds) {
    const int view = bin.add(values.data(), values.size() * sizeof(glm::vec3), kArrayBuffer);
    json accessor = {{"bufferView", view},
                     {"componentType", kFloat},
                     {"count", values.size()},
                     {"type", "VEC3"}};
    if (bounds) {
      glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
      for (const glm::vec3& p : values) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
      }
      accessor["min"] = floats(lo);
      accessor["max"] = floats(hi);
    }
    accessors.push_back(std::move(accessor));
    return int(accessors.size()) - 1;
  };
  // POSITION needs min and max (glTF 2.0 §5.1.1); the others carry them for engines' culling.
  const int position_accessor = vec3Accessor(mesh.positions, true);
  const int normal_accessor = vec3Accessor(normals, false);
  const int polytile_accessor = vec3Accessor(polytile_positions, true);
  static_assert(sizeof(glm::uvec3) == 12);
  const int index_view = bin.add(mesh.triangles.data(), mesh.triangles.size() * sizeof(glm::uvec3),
                                 kElementArrayBuffer);
  accessors.push_back({{"bufferView", index_view},
                       {"componentType", kUnsignedInt},
                       {"count", mesh.triangles.size() * 3},
                       {"type", "SCALAR"}});
  const int index_accessor = int(accessors.size()) - 1;

  // Not vertex data: no target (they are bound as a uniform and a storage buffer).
  static_assert(sizeof(gpu::PolytileUniforms) == 96);
  const int uniforms_view = bin.add(&tables.uniforms, sizeof(tables.uniforms));
  const int tables_view = bin.add(tables.words.data(), tables.words.size() * sizeof(uint32_t));

  json images = json::array();
  json tile_images = json::array();
  std::vector<uint64_t> png_sizes;
  for (int level = 0; level < asset.mip_levels; ++level) {
    const std::vector<uint8_t> png = encodeTileLevel(asset, level);
    png_sizes.push_back(png.size());
    const int view = bin.add(png.data(), png.size());
    images.push_back({{"bufferView", view},
                      {"mimeType", "image/png"},
                      {"name", "polytile tiles, level " + std::to_string(level)}});
    tile_images.push_back(int(images.size()) - 1);
  }
  while (bin.bytes.size() % 4 != 0) bin.bytes.push_back(0);

  const json extension = {
      {"version", kGltfPolytileExtensionVersion},
      {"attribute", "_POLYTILE_POS"},
      {"optimized_positions", !asset.polycube_positions.empty()},
      {"uniforms", uniforms_view},
      {"tables", tables_view},
      {"tile_size", asset.tile_size},
      {"gutter", asset.gutter},
      {"mip_levels", asset.mip_levels},
      {"tile_count", asset.tile_count},
      {"tile_images", tile_images},
      {"set_binding",
       {{"uniforms", gpu::kPolytileUniformsBinding},
        {"tables", gpu::kPolytileTablesBinding},
        {"tiles", gpu::kPolytileTilesBinding}}},
  };
  json primitive = {
      {"attributes",
       {{"POSITION", position_accessor},
        {"NORMAL", normal_accessor},
        {"_POLYTILE_POS", polytile_accessor}}},
      {"indices", index_accessor},
      {"mode", kTriangles},
      {"extensions", {{kGltfPolytileExtension, extension}}},
  };
  const json document = {
      {"asset", {{"version", "2.0"}, {"generator", "polytile 0.1.0"}}},
      {"extensionsUsed", json::array({kGltfPolytileExtension})},
      {"scene", 0},
      {"scenes", json::array({{{"nodes", json::array({0})}}})},
      {"nodes", json::array({{{"mesh", 0}, {"name", "polytile"}}})},
      {"meshes", json::array({{{"name", "polytile"}, {"primitives", json::array({primitive})}}})},
      {"accessors", accessors},
      {"bufferViews", bin.views},
      {"buffers", json::array({{{"byteLength", bin.bytes.size()}}})},
      {"images", images},
  };

  std::string text = document.dump();
  while (text.size() % 4 != 0) text += ' ';
  const uint64_t total = 12 + 8 + uint64_t(text.size()) + 8 + uint64_t(bin.bytes.size());
  if (total > std::numeric_limits<uint32_t>::max())
    throw Error("cannot export: the .glb would be " + std::to_string(total) +
                " bytes, more than the format's 4 GiB");

  std::vector<uint8_t> out;
  out.reserve(size_t(total));
  appendLe32(&out, kGlbMagic);
  appendLe32(&out, kGlbVersion);
  appendLe32(&out, uint32_t(total));
  appendLe32(&out, uint32_t(text.size()));
  appendLe32(&out, kChunkJson);
  appendBytes(&out, text.data(), text.size());
  appendLe32(&out, uint32_t(bin.bytes.size()));
  appendLe32(&out, kChunkBin);
  appendBytes(&out, bin.bytes.data(), bin.bytes.size());

  if (stats != nullptr) {
    stats->vertices = vertex_count;
    stats->triangles = mesh.triangles.size();
    stats->optimized_positions = !asset.polycube_positions.empty();
    stats->uniform_bytes = sizeof(tables.uniforms);
    stats->table_words = tables.words.size();
    stats->tile_image_bytes = png_sizes;
    stats->json_bytes = text.size();
    stats->binary_bytes = bin.bytes.size();
    stats->file_bytes = out.size();
    stats->milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

void writeGltfBinary(const std::filesystem::path& path, const Mesh& mesh,
                     const PolytileAsset& asset, GltfExportStats* stats) {
  const std::vector<uint8_t> bytes = exportGltfBinary(mesh, asset, stats);
  writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()),
                                             bytes.size()));
}

std::string gltfExportStatsJson(const GltfExportStats& stats) {
  const json out = {
      {"vertices", stats.vertices},
      {"triangles", stats.triangles},
      {"optimized_positions", stats.optimized_positions},
      {"uniform_bytes", stats.uniform_bytes},
      {"table_words", stats.table_words},
      {"tile_image_bytes", stats.tile_image_bytes},
      {"json_bytes", stats.json_bytes},
      {"binary_bytes", stats.binary_bytes},
      {"file_bytes", stats.file_bytes},
      {"milliseconds", stats.milliseconds},
  };
  return out.dump(2) + "\n";
}

}  // namespace polytile
