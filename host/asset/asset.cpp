#include "asset/asset.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/mesh_subdivision.h"

namespace polytile {

namespace {

constexpr char kMagic[8] = {'P', 'O', 'L', 'Y', 'T', 'I', 'L', 'E'};
// Version 1 files (no polycube coordinates) still load: raw positions, optimization "none";
// version 2 files (no subdivision) map the mesh itself.
constexpr uint32_t kOldestAssetVersion = 1;

uint64_t fnv1a(const void* data, size_t size, uint64_t hash = 0xcbf29ce484222325ull) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) hash = (hash ^ bytes[i]) * 0x100000001b3ull;
  return hash;
}

class Writer {
 public:
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&value);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void putString(const std::string& text) {
    put(uint32_t(text.size()));
    bytes.insert(bytes.end(), text.begin(), text.end());
  }
  void putBytes(const std::vector<uint8_t>& data) { bytes.insert(bytes.end(), data.begin(), data.end()); }
  std::vector<uint8_t> bytes;
};

class Reader {
 public:
  Reader(const std::vector<uint8_t>& data, size_t end, std::string what)
      : data_(data), end_(end), what_(std::move(what)) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T value;
    std::memcpy(&value, data_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::string getString() {
    const uint32_t size = get<uint32_t>();
    if (size > 4096) fail("a string field is implausibly long");
    need(size);
    std::string text(reinterpret_cast<const char*>(data_.data() + offset_), size);
    offset_ += size;
    return text;
  }
  void getBytes(std::vector<uint8_t>& out, uint64_t size) {
    need(size);
    out.assign(data_.begin() + std::ptrdiff_t(offset_), data_.begin() + std::ptrdiff_t(offset_ + size));
    offset_ += size;
  }
  size_t remaining() const { return end_ - offset_; }
  [[noreturn]] void fail(const std::string& why) const { throw Error(what_ + ": " + why); }

 private:
  void need(uint64_t size) {
    if (size > end_ - offset_) fail("truncated (the file ends inside its data)");
  }
  const std::vector<uint8_t>& data_;
  size_t end_;
  size_t offset_ = 0;
  std::string what_;
};

}  // namespace

MeshFingerprint fingerprintMesh(const Mesh& mesh) {
  MeshFingerprint fingerprint;
  fingerprint.vertices = mesh.positions.size();
  fingerprint.triangles = mesh.triangles.size();
  uint64_t hash = fnv1a(mesh.positions.data(), mesh.positions.size() * sizeof(glm::vec3));
  fingerprint.hash = fnv1a(mesh.triangles.data(), mesh.triangles.size() * sizeof(glm::uvec3), hash);
  return fingerprint;
}

std::vector<uint8_t> serializeAsset(const PolytileAsset& asset) {
  Writer w;
  for (char c : kMagic) w.put(c);
  w.put(kAssetVersion);
  const AssetBuildParameters& p = asset.parameters;
  w.put(int32_t(p.resolution));
  w.put(p.cube_size);
  w.putString(p.correction);
  w.put(int32_t(p.tile_size));
  w.put(int32_t(p.gutter));
  w.put(int32_t(p.samples));
  w.put(int32_t(p.samples_per_axis));
  w.put(int32_t(p.up_axis));
  w.putString(p.synthesis);
  w.put(uint8_t(p.gradient_normalized));
  w.put(p.seed);
  w.put(asset.mesh.vertices);
  w.put(asset.mesh.triangles);
  w.put(asset.mesh.hash);
  w.put(asset.grid.origin.x);
  w.put(asset.grid.origin.y);
  w.put(asset.grid.origin.z);
  w.put(asset.grid.cube_size);
  for (int axis = 0; axis < 3; ++axis) w.put(int32_t(asset.grid.dims[axis]));
  // Occupancy, one bit per cube, x fastest.
  std::vector<uint8_t> bits((asset.occupancy.solid.size() + 7) / 8, 0);
  for (size_t i = 0; i < asset.occupancy.solid.size(); ++i)
    if (asset.occupancy.solid[i]) bits[i / 8] |= uint8_t(1u << (i % 8));
  w.putBytes(bits);
  w.put(uint32_t(asset.faces.size()));
  for (const AssetFace& face : asset.faces) {
    w.put(face.tile);
    w.put(face.rotation);
  }
  w.put(int32_t(asset.tile_size));
  w.put(int32_t(asset.gutter));
  w.put(int32_t(asset.mip_levels));
  w.put(asset.tile_count);
  for (const std::vector<uint8_t>& level : asset.mip_texels) w.putBytes(level);
  // Version 2: the polycube coordinates; version 3: the subdivision they belong to.
  const uint64_t mapped_vertices =
      asset.subdivision_edge > 0 ? asset.subdivided.vertices : asset.mesh.vertices;
  if (!asset.polycube_positions.empty() && asset.polycube_positions.size() != mapped_vertices)
    throw Error("saveAsset: " + std::to_string(asset.polycube_positions.size()) +
                " polycube positions for a mapped mesh of " + std::to_string(mapped_vertices) +
                " vertices (one per vertex, or none)");
  w.putString(asset.optimization);
  w.put(asset.subdivision_edge);
  if (asset.subdivision_edge > 0) {
    w.put(asset.subdivided.vertices);
    w.put(asset.subdivided.triangles);
    w.put(asset.subdivided.hash);
  }
  w.put(uint64_t(asset.polycube_positions.size()));
  for (const glm::vec3& position : asset.polycube_positions) {
    w.put(position.x);
    w.put(position.y);
    w.put(position.z);
  }
  w.put(fnv1a(w.bytes.data(), w.bytes.size()));
  return std::move(w.bytes);
}

PolytileAsset parseAsset(const std::vector<uint8_t>& bytes, const std::string& what) {
  if (bytes.size() < sizeof(kMagic) + 4 + 8 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw Error(what + ": not a polytile asset");
  Reader r(bytes, bytes.size() - 8, what);
  for (size_t i = 0; i < sizeof kMagic; ++i) r.get<char>();
  const uint32_t version = r.get<uint32_t>();
  if (version < kOldestAssetVersion || version > kAssetVersion)
    r.fail("asset version " + std::to_string(version) + "; this polytile reads versions " +
           std::to_string(kOldestAssetVersion) + " to " + std::to_string(kAssetVersion) +
           " (rebuild it with polytile build)");
  uint64_t stored_checksum;
  std::memcpy(&stored_checksum, bytes.data() + bytes.size() - 8, 8);
  if (stored_checksum != fnv1a(bytes.data(), bytes.size() - 8))
    r.fail("corrupt (checksum mismatch)");

  PolytileAsset asset;
  AssetBuildParameters& p = asset.parameters;
  p.resolution = r.get<int32_t>();
  p.cube_size = r.get<double>();
  p.correction = r.getString();
  p.tile_size = r.get<int32_t>();
  p.gutter = r.get<int32_t>();
  p.samples = r.get<int32_t>();
  p.samples_per_axis = r.get<int32_t>();
  p.up_axis = r.get<int32_t>();
  if (p.up_axis < 0 || p.up_axis > 2)
    r.fail("up axis " + std::to_string(p.up_axis) + " out of range");
  p.synthesis = r.getString();
  p.gradient_normalized = r.get<uint8_t>() != 0;
  p.seed = r.get<uint64_t>();
  asset.mesh.vertices = r.get<uint64_t>();
  asset.mesh.triangles = r.get<uint64_t>();
  asset.mesh.hash = r.get<uint64_t>();
  asset.grid.origin.x = r.get<double>();
  asset.grid.origin.y = r.get<double>();
  asset.grid.origin.z = r.get<double>();
  asset.grid.cube_size = r.get<double>();
  for (int axis = 0; axis < 3; ++axis) {
    asset.grid.dims[axis] = r.get<int32_t>();
    if (asset.grid.dims[axis] < 1 || asset.grid.dims[axis] > kMaxGridDim)
      r.fail("grid dimension " + std::to_string(asset.grid.dims[axis]) + " out of range");
  }
  if (!(asset.grid.cube_size > 0) || !std::isfinite(asset.grid.cube_size)) r.fail("bad cube size");
  // Before allocating: a header of a few bytes may declare 1028^3 cubes.
  const uint64_t cubes = uint64_t(asset.grid.dims.x) * uint64_t(asset.grid.dims.y) *
                        uint64_t(asset.grid.dims.z);
  if ((cubes + 7) / 8 > r.remaining()) r.fail("truncated (occupancy)");
  asset.occupancy = Occupancy(asset.grid.dims);
  std::vector<uint8_t> bits;
  r.getBytes(bits, (asset.occupancy.solid.size() + 7) / 8);
  for (size_t i = 0; i < asset.occupancy.solid.size(); ++i)
    asset.occupancy.solid[i] = (bits[i / 8] >> (i % 8)) & 1;

  const uint32_t face_count = r.get<uint32_t>();
  if (uint64_t(face_count) * 5 > r.remaining()) r.fail("truncated (face table)");
  asset.faces.resize(face_count);
  for (AssetFace& face : asset.faces) {
    face.tile = r.get<uint32_t>();
    face.rotation = r.get<uint8_t>();
    if (face.rotation > 3) r.fail("corrupt face table (rotation > 3)");
  }
  asset.tile_size = r.get<int32_t>();
  asset.gutter = r.get<int32_t>();
  asset.mip_levels = r.get<int32_t>();
  asset.tile_count = r.get<uint32_t>();
  if (asset.gutter < 1 || asset.gutter > 256 || !std::has_single_bit(unsigned(asset.gutter)) ||
      asset.tile_size < 4 * asset.gutter ||
      asset.tile_size > 1024 || asset.tile_size % asset.gutter != 0)
    r.fail("bad tile size " + std::to_string(asset.tile_size) + " / gutter " + std::to_string(asset.gutter));
  if (asset.mip_levels != std::countr_zero(unsigned(asset.gutter)) + 1) r.fail("bad mip level count");
  for (const AssetFace& face : asset.faces)
    if (face.tile >= asset.tile_count) r.fail("corrupt face table (tile index out of range)");
  asset.mip_texels.resize(size_t(asset.mip_levels));
  for (int level = 0; level < asset.mip_levels; ++level) {
    const uint64_t side = uint64_t(asset.storedSize(level));
    const uint64_t size = uint64_t(asset.tile_count) * side * side * 4;
    if (size > r.remaining()) r.fail("truncated (tile texels)");
    r.getBytes(asset.mip_texels[size_t(level)], size);
  }
  if (version >= 2) {
    asset.optimization = r.getString();
    if (version >= 3) {
      asset.subdivision_edge = r.get<double>();
      if (!(asset.subdivision_edge >= 0 && asset.subdivision_edge <= 1e6))
        r.fail("corrupt (subdivision edge out of range)");
      if (asset.subdivision_edge > 0) {
        asset.subdivided.vertices = r.get<uint64_t>();
        asset.subdivided.triangles = r.get<uint64_t>();
        asset.subdivided.hash = r.get<uint64_t>();
      }
    }
    const uint64_t mapped_vertices =
        asset.subdivision_edge > 0 ? asset.subdivided.vertices : asset.mesh.vertices;
    const uint64_t count = r.get<uint64_t>();
    if (count != 0 && count != mapped_vertices)
      r.fail("corrupt (" + std::to_string(count) + " polycube positions for a mapped mesh of " +
             std::to_string(mapped_vertices) + " vertices; expected one per vertex, or none)");
    if (count > r.remaining() / 12) r.fail("truncated (polycube positions)");
    asset.polycube_positions.resize(size_t(count));
    for (uint64_t v = 0; v < count; ++v) {
      glm::vec3& position = asset.polycube_positions[size_t(v)];
      position.x = r.get<float>();
      position.y = r.get<float>();
      position.z = r.get<float>();
      if (!std::isfinite(position.x) || !std::isfinite(position.y) || !std::isfinite(position.z))
        r.fail("corrupt (polycube position of vertex " + std::to_string(v) + " is not finite)");
    }
    if (r.remaining() != 0) r.fail("corrupt (unexpected bytes after the polycube positions)");
  } else if (r.remaining() != 0) {
    r.fail("corrupt (unexpected bytes after the tiles)");
  }

  asset.surface = extractSurface(asset.occupancy);
  if (asset.surface.faces.size() != asset.faces.size())
    r.fail("corrupt (the face table does not match the polycube: " + std::to_string(face_count) +
           " entries for " + std::to_string(asset.surface.faces.size()) + " faces)");
  return asset;
}

void saveAsset(const PolytileAsset& asset, const std::filesystem::path& path) {
  const std::vector<uint8_t> bytes = serializeAsset(asset);
  writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

PolytileAsset loadAsset(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw Error(path.string() + ": cannot open");
  const std::streamoff size = file.tellg();
  if (size < 0) throw Error(path.string() + ": cannot read");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  file.seekg(0);
  if (!file.read(reinterpret_cast<char*>(bytes.data()), size)) throw Error(path.string() + ": cannot read");
  return parseAsset(bytes, path.string());
}

void checkAssetMesh(const PolytileAsset& asset, const Mesh& mesh, const std::string& what) {
  const MeshFingerprint fingerprint = fingerprintMesh(mesh);
  if (fingerprint == asset.mesh) return;
  const bool same_counts = fingerprint.vertices == asset.mesh.vertices && fingerprint.triangles == asset.mesh.triangles;
  throw Error(what + ": the asset was built from another mesh (" + std::to_string(asset.mesh.vertices) +
              " vertices, " + std::to_string(asset.mesh.triangles) + " triangles; this one has " +
              std::to_string(fingerprint.vertices) + " and " + std::to_string(fingerprint.triangles) +
              (same_counts ? ", other positions)" : ")"));
}

Mesh assetMesh(const PolytileAsset& asset, const Mesh& mesh, const std::string& what) {
  // Already the mapped mesh: a subdivided asset's glTF export read back.
  if (asset.subdivision_edge > 0 && fingerprintMesh(mesh) == asset.subdivided) return mesh;
  checkAssetMesh(asset, mesh, what);
  if (!(asset.subdivision_edge > 0)) return mesh;
  SubdivisionOptions options;
  options.max_edge = asset.subdivision_edge * asset.grid.cube_size;
  Mesh subdivided = subdivideMesh(mesh, options);
  if (fingerprintMesh(subdivided) != asset.subdivided)
    throw Error(what + ": the asset's subdivision of the mesh (" +
                std::to_string(asset.subdivided.vertices) + " vertices) is not this polytile's (" +
                std::to_string(subdivided.positions.size()) + "); rebuild it with polytile build");
  return subdivided;
}

}  // namespace polytile
