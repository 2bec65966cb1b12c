#include "wang/tile_set.h"

#include <bit>
#include <chrono>

#include "core/error.h"

namespace polytile {

namespace {
double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

int TileSet::mipLevels() const { return std::countr_zero(unsigned(gutter)) + 1; }

TileSet buildTileSet(const PolycubeSurface& surface, const Image& texture,
                     const TileSetOptions& options, TileSetTimings* timings,
                     const std::function<void(size_t done, size_t total)>& progress) {
  if (options.max_layers_per_array < 1) throw std::logic_error("max_layers_per_array < 1");
  TileSet set;
  set.tile_size = options.tile_size;
  set.gutter = options.gutter;
  set.max_layers_per_array = options.max_layers_per_array;

  auto start = std::chrono::steady_clock::now();
  SampleOptions sample_options;
  sample_options.tile_size = options.tile_size;
  sample_options.gutter = options.gutter;
  sample_options.pool_size = options.colouring.pool_size;
  sample_options.seed = options.colouring.seed;
  set.samples = pickSamples(texture, sample_options);
  if (timings) timings->samples_ms = millisecondsSince(start);

  start = std::chrono::steady_clock::now();
  set.colouring = colourEdges(surface, options.colouring);
  const TileAssignment assignment = assignTiles(set.colouring.face_keys);
  set.keys = assignment.tiles;
  set.faces.resize(surface.faces.size());
  for (size_t f = 0; f < surface.faces.size(); ++f)
    set.faces[f] = {assignment.face_tile[f], assignment.face_rotation[f]};
  if (timings) timings->colouring_ms = millisecondsSince(start);

  start = std::chrono::steady_clock::now();
  TileSynthesisOptions synthesis = options.synthesis;
  synthesis.tile_size = options.tile_size;
  synthesis.gutter = options.gutter;
  set.tiles = synthesizeTiles(set.samples, set.keys, synthesis, progress);
  double seam_sum = 0;
  for (const TileImage& tile : set.tiles) seam_sum += tile.seam_cost;
  set.mean_seam_cost = set.tiles.empty() ? 0.0 : seam_sum / double(set.tiles.size());
  if (timings) timings->synthesis_ms = millisecondsSince(start);
  return set;
}

glm::u8vec4 faceTexel(const TileSet& set, uint32_t face, int level, int i, int j) {
  const FaceTile& face_tile = set.faces[face];
  const TileImage& tile = set.tiles[face_tile.tile];
  const int n = tile.size >> level, g = set.gutter >> level;
  // Stored index of face texel (i, j), turned counter-clockwise `rotation` times.
  int x = i + g, y = j + g;
  for (int r = 0; r < face_tile.rotation; ++r) {
    const int turned_x = n - 1 - y;
    y = x;
    x = turned_x;
  }
  const uint8_t* texel = &tile.mips[size_t(level)][(size_t(y) * size_t(n) + size_t(x)) * 4];
  return {texel[0], texel[1], texel[2], texel[3]};
}

}  // namespace polytile
