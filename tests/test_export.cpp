// polytile export: the .glb is valid glTF 2.0 binary, holds the mesh, _POLYTILE_POS and the
// EXT_polytile data byte for byte as the runtime include reads them (docs/gltf-extension.md),
// and reads back through the project's own glTF loader. The CLI refuses a mismatched mesh.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "asset/asset.h"
#include "core/error.h"
#include "export/gltf_export.h"
#include "io/image_io.h"
#include "io/mesh_io.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kAssets = fs::path(POLYTILE_SOURCE_DIR) / "assets";

struct Built {
  Mesh mesh;
  PolytileAsset asset;
};

const Built& bangle() {
  static const Built built = [] {
    Built b;
    b.mesh = loadMesh(kAssets / "bangle.obj");
    const Image texture = loadImage(kAssets / "cobblestone.png");
    BuildOptions options;
    options.polycube.grid.resolution = 16;
    options.polycube.voxelizer = Voxelizer::Cpu;
    options.tiles.tile_size = 32;
    options.tiles.synthesis.method = Synthesis::Quilt;
    // Coordinates on the mesh as read, so that the export holds its vertices as they are (an
    // asset that maps the mesh subdivided: ASubdividedAssetExportsTheMeshItMaps).
    options.subdivision_edge = 0.0;
    const BuildReport report = runBuildPipeline(b.mesh, texture, options, nullptr);
    b.asset = makeAsset(b.mesh, report, options);
    return b;
  }();
  return built;
}

uint32_t le32(const std::vector<uint8_t>& bytes, size_t at) {
  return uint32_t(bytes[at]) | uint32_t(bytes[at + 1]) << 8 | uint32_t(bytes[at + 2]) << 16 |
         uint32_t(bytes[at + 3]) << 24;
}

struct Glb {
  json document;
  std::vector<uint8_t> bin;
};

// Checks the container (header, two chunks, alignment, padding) and splits it.
Glb parseGlb(const std::vector<uint8_t>& bytes) {
  Glb glb;
  EXPECT_GE(bytes.size(), 28u);
  if (bytes.size() < 28) return glb;
  EXPECT_EQ(le32(bytes, 0), 0x46546C67u);  // "glTF"
  EXPECT_EQ(le32(bytes, 4), 2u);
  EXPECT_EQ(le32(bytes, 8), bytes.size());
  EXPECT_EQ(bytes.size() % 4, 0u);
  const uint32_t json_length = le32(bytes, 12);
  EXPECT_EQ(le32(bytes, 16), 0x4E4F534Au);  // "JSON"
  EXPECT_EQ(json_length % 4, 0u);
  const size_t bin_header = 20 + size_t(json_length);
  EXPECT_LE(bin_header + 8, bytes.size());
  if (bin_header + 8 > bytes.size()) return glb;
  const std::string text(bytes.begin() + 20, bytes.begin() + long(bin_header));
  EXPECT_NO_THROW(glb.document = json::parse(text));  // trailing spaces are whitespace
  const uint32_t bin_length = le32(bytes, bin_header);
  EXPECT_EQ(le32(bytes, bin_header + 4), 0x004E4942u);  // "BIN\0"
  EXPECT_EQ(bin_length % 4, 0u);
  EXPECT_EQ(bin_header + 8 + bin_length, bytes.size());
  glb.bin.assign(bytes.begin() + long(bin_header + 8), bytes.end());
  return glb;
}

// The bytes of bufferView `index`, after checking it lies in the one buffer.
std::vector<uint8_t> viewBytes(const Glb& glb, int index) {
  const json& view = glb.document.at("bufferViews").at(size_t(index));
  EXPECT_EQ(view.at("buffer"), 0);
  const size_t offset = view.value("byteOffset", size_t(0));
  const size_t length = view.at("byteLength");
  EXPECT_EQ(offset % 4, 0u);
  EXPECT_LE(offset + length, glb.bin.size());
  if (offset + length > glb.bin.size()) return {};
  return {glb.bin.begin() + long(offset), glb.bin.begin() + long(offset + length)};
}

template <typename T>
std::vector<T> accessorValues(const Glb& glb, int accessor_index, int component_type,
                              const std::string& type, size_t count) {
  const json& accessor = glb.document.at("accessors").at(size_t(accessor_index));
  EXPECT_EQ(accessor.at("componentType"), component_type);
  EXPECT_EQ(accessor.at("type"), type);
  EXPECT_EQ(accessor.at("count"), count);
  EXPECT_EQ(accessor.value("byteOffset", 0), 0);
  const std::vector<uint8_t> bytes = viewBytes(glb, accessor.at("bufferView"));
  EXPECT_EQ(bytes.size(), count * sizeof(T));
  std::vector<T> values(bytes.size() / sizeof(T));
  std::memcpy(values.data(), bytes.data(), values.size() * sizeof(T));
  return values;
}

TEST(Export, GlbHoldsTheMeshAndTheExtension) {
  const Built& b = bangle();
  const Mesh& mesh = b.mesh;
  const PolytileAsset& asset = b.asset;
  EXPECT_FALSE(asset.polycube_positions.empty());  // the default build optimizes them
  GltfExportStats stats;
  const std::vector<uint8_t> bytes = exportGltfBinary(mesh, asset, &stats);
  EXPECT_EQ(stats.file_bytes, bytes.size());
  const Glb glb = parseGlb(bytes);
  const json& doc = glb.document;
  ASSERT_TRUE(doc.is_object());
  EXPECT_EQ(doc.at("asset").at("version"), "2.0");
  EXPECT_EQ(doc.at("extensionsUsed"), json::array({"EXT_polytile"}));
  EXPECT_FALSE(doc.contains("extensionsRequired"));
  ASSERT_EQ(doc.at("buffers").size(), 1u);
  EXPECT_EQ(doc.at("buffers")[0].at("byteLength"), glb.bin.size());
  EXPECT_FALSE(doc.at("buffers")[0].contains("uri"));
  EXPECT_EQ(doc.at("scene"), 0);
  EXPECT_EQ(doc.at("scenes")[0].at("nodes"), json::array({0}));
  EXPECT_EQ(doc.at("nodes")[0].at("mesh"), 0);
  ASSERT_EQ(doc.at("meshes").size(), 1u);
  ASSERT_EQ(doc.at("meshes")[0].at("primitives").size(), 1u);
  const json& primitive = doc.at("meshes")[0].at("primitives")[0];
  EXPECT_EQ(primitive.value("mode", 4), 4);

  const size_t vertices = mesh.positions.size();
  const json& attributes = primitive.at("attributes");
  const auto positions =
      accessorValues<glm::vec3>(glb, attributes.at("POSITION"), 5126, "VEC3", vertices);
  EXPECT_EQ(positions, mesh.positions);
  const json& position_accessor = doc.at("accessors").at(size_t(attributes.at("POSITION")));
  EXPECT_EQ(position_accessor.at("min").size(), 3u);
  EXPECT_EQ(position_accessor.at("max").size(), 3u);
  const auto normals =
      accessorValues<glm::vec3>(glb, attributes.at("NORMAL"), 5126, "VEC3", vertices);
  ASSERT_EQ(normals.size(), vertices);
  for (const glm::vec3& n : normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
  const auto polytile_positions =
      accessorValues<glm::vec3>(glb, attributes.at("_POLYTILE_POS"), 5126, "VEC3", vertices);
  EXPECT_EQ(polytile_positions,
            asset.polycube_positions.empty() ? mesh.positions : asset.polycube_positions);
  const auto indices = accessorValues<uint32_t>(glb, primitive.at("indices"), 5125, "SCALAR",
                                                mesh.triangles.size() * 3);
  ASSERT_EQ(indices.size(), mesh.triangles.size() * 3);
  EXPECT_EQ(std::memcmp(indices.data(), mesh.triangles.data(), indices.size() * 4), 0);

  // The extension, byte for byte what the runtime include binds.
  const json& ext = primitive.at("extensions").at("EXT_polytile");
  EXPECT_EQ(ext.at("version"), kGltfPolytileExtensionVersion);
  EXPECT_EQ(ext.at("attribute"), "_POLYTILE_POS");
  EXPECT_EQ(ext.at("optimized_positions"), !asset.polycube_positions.empty());
  EXPECT_EQ(ext.at("tile_size"), asset.tile_size);
  EXPECT_EQ(ext.at("gutter"), asset.gutter);
  EXPECT_EQ(ext.at("mip_levels"), asset.mip_levels);
  EXPECT_EQ(ext.at("tile_count"), asset.tile_count);
  EXPECT_EQ(ext.at("set_binding"), json({{"uniforms", 0}, {"tables", 1}, {"tiles", 2}}));
  const PolycellTables tables = buildPolycellTables(asset, &mesh);
  const std::vector<uint8_t> uniforms = viewBytes(glb, ext.at("uniforms"));
  ASSERT_EQ(uniforms.size(), 96u);
  EXPECT_EQ(std::memcmp(uniforms.data(), &tables.uniforms, 96), 0);
  const std::vector<uint8_t> words = viewBytes(glb, ext.at("tables"));
  ASSERT_EQ(words.size(), tables.words.size() * 4);
  EXPECT_EQ(std::memcmp(words.data(), tables.words.data(), words.size()), 0);

  // Tile images: level l is n = (T + 2G) >> l wide and tile_count * n high; decoded top-down
  // it is the asset's level l byte for byte (tile t at rows t n .. t n + n - 1, stored order).
  const json& tile_images = ext.at("tile_images");
  ASSERT_EQ(tile_images.size(), size_t(asset.mip_levels));
  const fs::path dir = test::scratchDir("export_images");
  for (int level = 0; level < asset.mip_levels; ++level) {
    const json& image = doc.at("images").at(size_t(tile_images[size_t(level)]));
    EXPECT_EQ(image.at("mimeType"), "image/png");
    const std::vector<uint8_t> png = viewBytes(glb, image.at("bufferView"));
    const fs::path path = dir / ("level" + std::to_string(level) + ".png");
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
    const Image decoded = loadImage(path);
    const int n = asset.storedSize(level);
    EXPECT_EQ(decoded.width, n);
    EXPECT_EQ(decoded.height, n * int(asset.tile_count));
    EXPECT_TRUE(decoded.rgba == asset.mip_texels[size_t(level)]) << "level " << level;
  }

  // The project's own glTF reader gets the same mesh back.
  const fs::path glb_path = dir / "bangle.glb";
  writeGltfBinary(glb_path, mesh, asset);
  EXPECT_EQ(fs::file_size(glb_path), bytes.size());
  const Mesh reread = loadMesh(glb_path);
  EXPECT_EQ(reread.positions, mesh.positions);
  EXPECT_EQ(reread.triangles.size(), mesh.triangles.size());
  EXPECT_TRUE(reread.triangles == mesh.triangles);
}

// Without polycube coordinates, _POLYTILE_POS repeats the positions (engines can always read
// it). (The bangle's build optimizes them, so the first test covers the other case.)
TEST(Export, WithoutPolycubeCoordinatesTheAttributeIsThePosition) {
  const Built& b = bangle();
  PolytileAsset asset = b.asset;
  asset.polycube_positions.clear();
  asset.optimization = "none";
  const Glb glb = parseGlb(exportGltfBinary(b.mesh, asset));
  const json& primitive = glb.document.at("meshes")[0].at("primitives")[0];
  EXPECT_EQ(primitive.at("extensions").at("EXT_polytile").at("optimized_positions"), false);
  EXPECT_EQ(accessorValues<glm::vec3>(glb, primitive.at("attributes").at("_POLYTILE_POS"), 5126,
                                      "VEC3", b.mesh.positions.size()),
            b.mesh.positions);
}

// An asset built with --optimize full maps the mesh subdivided: the .glb holds that mesh, so an
// engine draws the vertices the polycube positions belong to.
TEST(Export, ASubdividedAssetExportsTheMeshItMaps) {
  const Built& b = bangle();
  BuildOptions options = buildOptionsOf(b.asset);
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.optimization = Optimization::Full;
  options.subdivision_edge = -1.0;  // full's default (the bangle's asset has none)
  const BuildReport report =
      runBuildPipeline(b.mesh, loadImage(kAssets / "cobblestone.png"), options, nullptr);
  const PolytileAsset asset = makeAsset(b.mesh, report, options);
  ASSERT_GT(asset.subdivision_edge, 0.0);
  const Mesh mapped = assetMesh(asset, b.mesh, "test");
  ASSERT_GT(mapped.positions.size(), b.mesh.positions.size());
  GltfExportStats stats;
  const Glb glb = parseGlb(exportGltfBinary(b.mesh, asset, &stats));
  EXPECT_EQ(stats.vertices, mapped.positions.size());
  EXPECT_EQ(stats.triangles, mapped.triangles.size());
  const json& primitive = glb.document.at("meshes")[0].at("primitives")[0];
  const json& attributes = primitive.at("attributes");
  EXPECT_EQ(accessorValues<glm::vec3>(glb, attributes.at("POSITION"), 5126, "VEC3",
                                      mapped.positions.size()),
            mapped.positions);
  EXPECT_EQ(accessorValues<glm::vec3>(glb, attributes.at("_POLYTILE_POS"), 5126, "VEC3",
                                      mapped.positions.size()),
            asset.polycube_positions);
  EXPECT_EQ(primitive.at("extensions").at("EXT_polytile").at("optimized_positions"), true);
  // Read back, the export is the mesh the asset maps: assetMesh takes it as it is.
  const fs::path glb_path = test::scratchDir("export_subdivided") / "bangle.glb";
  writeGltfBinary(glb_path, b.mesh, asset);
  const Mesh reread = loadMesh(glb_path);
  EXPECT_EQ(reread.positions, mapped.positions);
  const Mesh again = assetMesh(asset, reread, "test");
  EXPECT_EQ(again.positions, mapped.positions);
  EXPECT_EQ(again.triangles, mapped.triangles);
}

TEST(Export, RefusesAnotherMesh) {
  const Built& b = bangle();
  const Mesh box = test::axisAlignedBox(glm::vec3(-1), glm::vec3(1));
  try {
    exportGltfBinary(box, b.asset);
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("another mesh"), std::string::npos);
  }
}

TEST(Export, Cli) {
  const Built& b = bangle();
  const fs::path dir = test::scratchDir("export_cli");
  const fs::path asset_path = dir / "bangle.polytile";
  saveAsset(b.asset, asset_path);
  const std::string mesh = (kAssets / "bangle.obj").string();

  const fs::path out = dir / "bangle.glb", stats = dir / "stats.json";
  const test::CliResult ok = test::runCli("export --mesh '" + mesh + "' --asset '" +
                                          asset_path.string() + "' -o '" + out.string() +
                                          "' --stats '" + stats.string() + "'");
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_EQ(fs::file_size(out), exportGltfBinary(b.mesh, b.asset).size());
  std::ifstream stats_file(stats);
  const json stats_json = json::parse(stats_file);
  EXPECT_EQ(stats_json.at("file_bytes"), fs::file_size(out));
  EXPECT_EQ(stats_json.at("triangles"), b.mesh.triangles.size());

  const fs::path other = dir / "other.glb";
  const test::CliResult bad = test::runCli(
      "export --mesh '" + test::sharedAsset("meshes/cube.obj").string() + "' --asset '" +
      asset_path.string() + "' -o '" + other.string() + "'");
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("polytile: error: "), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("another mesh"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_FALSE(fs::exists(other));
}

}  // namespace
}  // namespace polytile
