#pragma once
// The Wang tile stage as a whole: samples from the texture, edge colouring on the polycube
// surface, one synthesized tile per distinct key, and per face the tile and its rotation.
#include <cstdint>
#include <functional>
#include <vector>

#include "io/image_io.h"
#include "polycube/polycube.h"
#include "wang/edge_colouring.h"
#include "wang/tile_synthesis.h"

namespace polytile {

struct TileSetOptions {
  int tile_size = 64;        // T, texels along a tile edge
  int gutter = 8;            // G, border texels per side (a power of two; T a multiple, T >= 4G)
  EdgeColouringOptions colouring;
  TileSynthesisOptions synthesis;  // its tile_size and gutter are overwritten by the above
  int max_layers_per_array = 2048; // device maxImageArrayLayers: tiles beyond go to more arrays
};

// Where a face's tile lives and how to read it: face texel at tile coordinates x equals the
// stored tile's texel at x rotated counter-clockwise by `rotation` quarter turns about the
// tile centre.
struct FaceTile {
  uint32_t tile = 0;  // index into TileSet::tiles
  uint8_t rotation = 0;
};

struct TileSet {
  int tile_size = 0;
  int gutter = 0;
  int max_layers_per_array = 2048;
  std::vector<DiamondSample> samples;
  EdgeColouring colouring;
  std::vector<TileKey> keys;     // canonical, one per stored tile
  std::vector<TileImage> tiles;  // synthesized, with gutters and mips
  std::vector<FaceTile> faces;   // per polycube surface face
  double mean_seam_cost = 0.0;

  uint32_t arrayOf(uint32_t tile) const { return tile / uint32_t(max_layers_per_array); }
  uint32_t layerOf(uint32_t tile) const { return tile % uint32_t(max_layers_per_array); }
  uint32_t arrayCount() const {
    return uint32_t((tiles.size() + size_t(max_layers_per_array) - 1) / size_t(max_layers_per_array));
  }
  int mipLevels() const;  // log2(gutter) + 1
};

// Timings of the stage's steps, in milliseconds.
struct TileSetTimings {
  double samples_ms = 0, colouring_ms = 0, synthesis_ms = 0;
};

// Builds the tile set of a polycube surface. Throws polytile::Error for bad sizes or a texture
// too small for the samples. Deterministic for a seed, whatever the thread count.
TileSet buildTileSet(const PolycubeSurface& surface, const Image& texture,
                     const TileSetOptions& options, TileSetTimings* timings = nullptr,
                     const std::function<void(size_t done, size_t total)>& progress = {});

// Face texel (i, j) of `face` at mip `level`, tile coordinates (i, j in [-G, T + G) >> level),
// read from the stored tile through the face's rotation. RGBA8 sRGB.
glm::u8vec4 faceTexel(const TileSet& set, uint32_t face, int level, int i, int j);

}  // namespace polytile
