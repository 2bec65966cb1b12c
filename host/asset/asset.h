#pragma once
// The polytile asset: everything a renderer needs to texture a mesh — the polycube (grid and
// occupancy), per surface face its tile and rotation, and the tiles with gutters and mips —
// plus the build parameters and a fingerprint of the mesh it was built from. One file,
// versioned, checksummed; layout in docs/asset-format.md.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/grid.h"
#include "core/mesh.h"
#include "polycube/polycube.h"

namespace polytile {

inline constexpr uint32_t kAssetVersion = 3;

struct AssetBuildParameters {
  int resolution = 0;       // 0 when built from an explicit cube size
  double cube_size = 0.0;
  std::string correction;   // "centre-inside", ...
  int tile_size = 0;
  int gutter = 0;
  int samples = 0;
  int samples_per_axis = 0;
  int up_axis = 1;
  std::string synthesis;    // "graphcut" or "quilt"
  bool gradient_normalized = false;
  uint64_t seed = 0;
};

struct MeshFingerprint {
  uint64_t vertices = 0;
  uint64_t triangles = 0;
  uint64_t hash = 0;  // FNV-1a over positions and indices
  bool operator==(const MeshFingerprint&) const = default;
};
MeshFingerprint fingerprintMesh(const Mesh& mesh);

struct PolytileAsset;
// Throws polytile::Error ("<what>: the asset was built from another mesh (...)") unless `mesh`
// is the one `asset` was built from (fingerprint). `what` names the context ("render",
// "bunny.ptl", ...).
void checkAssetMesh(const PolytileAsset& asset, const Mesh& mesh, const std::string& what);

// The mesh whose vertices the asset's polycube positions belong to: `mesh` itself, or its
// subdivision when the asset was built with one (PolytileAsset::subdivision_edge). `mesh` is
// the mesh the asset was built from (checked as checkAssetMesh does; the subdivision is redone
// and checked against the one the asset recorded) or that subdivision itself (as a glTF export
// holds it), returned as it is. Throws polytile::Error naming `what`.
Mesh assetMesh(const PolytileAsset& asset, const Mesh& mesh, const std::string& what);

struct AssetFace {
  uint32_t tile = 0;
  uint8_t rotation = 0;  // face texel x = stored texel at x turned counter-clockwise this often
};

struct PolytileAsset {
  AssetBuildParameters parameters;
  MeshFingerprint mesh;
  Grid grid;
  Occupancy occupancy;
  PolycubeSurface surface;         // derived from occupancy on load (not stored)
  std::vector<AssetFace> faces;    // per surface face, in extractSurface order
  int tile_size = 0;               // T
  int gutter = 0;                  // G
  int mip_levels = 0;              // log2(G) + 1
  uint32_t tile_count = 0;
  // Per level l: tile_count tiles of ((T + 2G) >> l)^2 RGBA8 sRGB texels, rows bottom-up.
  std::vector<std::vector<uint8_t>> mip_texels;

  // Optimized polycube coordinates (_POLYTILE_POS): one object-space position per vertex of the
  // mapped mesh (assetMesh: the mesh, or its subdivision), mapped instead of the raw position;
  // empty = raw positions.
  std::vector<glm::vec3> polycube_positions;
  std::string optimization = "none";  // how they were made (Optimization names)
  // Version 3: the mapped mesh is the mesh subdivided to edges of at most this many cubes
  // (subdivideMesh), whose fingerprint is `subdivided`; 0 = the mesh itself.
  double subdivision_edge = 0.0;
  MeshFingerprint subdivided;

  int storedSize(int level) const { return (tile_size + 2 * gutter) >> level; }
};

// Writes atomically. Throws polytile::Error on I/O failure or when polycube_positions holds
// neither 0 nor one position per vertex of the mapped mesh.
void saveAsset(const PolytileAsset& asset, const std::filesystem::path& path);

// Reads and validates the whole file: magic, version, sizes, checksum, consistency of the
// face table with the occupancy. Throws polytile::Error naming the problem (truncated,
// corrupt, other version, not an asset).
PolytileAsset loadAsset(const std::filesystem::path& path);

// Same from bytes in memory (the fuzz target and tests use it). `what` names the source.
PolytileAsset parseAsset(const std::vector<uint8_t>& bytes, const std::string& what);
std::vector<uint8_t> serializeAsset(const PolytileAsset& asset);

}  // namespace polytile
