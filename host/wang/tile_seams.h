#pragma once
// Internal to tile synthesis: the fixed geometry of the seam bands (computed once per tile
// size, gutter and band width, shared by all tiles and threads) and the two seam cutters.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "wang/tile_synthesis.h"

namespace polytile::wang {

struct TileGeometry {
  int tile_size = 0;  // T
  int gutter = 0;     // G
  int band = 0;       // band half-width W, texels
  int stored() const { return tile_size + 2 * gutter; }
  bool operator==(const TileGeometry&) const = default;
};

// The texels of one seam band, around the half-diagonal from the tile centre to corner k,
// between side_a = k and side_b = k + 1 (mod 4).
struct BandLayout {
  int side_a = 0;
  int side_b = 0;

  // Quilting: lines across the half-diagonal (t = distance along it, in half-diagonal steps),
  // from the centre outward. A line's texels are consecutive in `line_texels`, ordered from
  // side A to side B; consecutive lines hold 4-neighbours at across offsets differing by 1.
  struct Line {
    int32_t begin = 0;
    int32_t end = 0;
  };
  std::vector<Line> lines;
  std::vector<int32_t> line_texels;  // stored texel index
  std::vector<int16_t> line_across;  // across coordinate b (b <= 0 is side A geometrically)
  std::vector<int8_t> line_forced;   // -1 free, 0 must be side A, 1 must be side B

  // Graph cut: the free texels are the nodes, 4-neighbour pairs among them the n-links, and
  // fixed neighbours (outside the band, or forced) with label A or B the t-links.
  std::vector<int32_t> nodes;                 // stored texel index per node
  std::vector<std::array<int32_t, 2>> pairs;  // node ids, each unordered pair once
  struct Link {
    int32_t node = 0;
    int32_t fixed_texel = 0;
    uint8_t to_b = 0;  // 0: the fixed neighbour shows side A, 1: side B
  };
  std::vector<Link> links;
};

struct TileLayout {
  TileGeometry geometry;
  std::vector<uint8_t> geometric_labels;  // N * N
  std::array<BandLayout, 4> bands;
};

// The geometric label of tile texel (i, j) (see geometricLabels), and the side whose strip
// or gutter forces it (-1 for texels no strip constrains: the interior and corner squares).
uint8_t geometricLabel(int i, int j, int tile_size);
int forcedSide(int i, int j, int tile_size, int gutter);

// Builds the layout; the geometry must already be validated.
std::shared_ptr<const TileLayout> buildTileLayout(const TileGeometry& geometry);

// The four rotated diamonds of a tile read at every stored texel: layers[s][4 * texel].
// Texels outside a diamond's footprint hold zeros and are never labelled with it.
struct DiamondLayers {
  std::array<std::vector<uint8_t>, 4> layers;
};

// Per-thread scratch for the cutters: Boost graphs with the band structure built once, and
// the flow / DP arrays reused for every tile.
class SeamCutter {
 public:
  explicit SeamCutter(std::shared_ptr<const TileLayout> layout);
  ~SeamCutter();
  SeamCutter(const SeamCutter&) = delete;
  SeamCutter& operator=(const SeamCutter&) = delete;

  const TileLayout& layout() const { return *layout_; }

  // Overwrites the labels of band `band`'s free texels in `labels` (N * N, holding the
  // geometric labels there on entry) with the cut's choice.
  void cutQuilt(int band, const DiamondLayers& diamonds, std::vector<uint8_t>& labels);
  void cutGraph(int band, const DiamondLayers& diamonds, bool gradient_normalized,
                std::vector<uint8_t>& labels);

 private:
  struct BandGraph;
  std::shared_ptr<const TileLayout> layout_;
  std::array<std::unique_ptr<BandGraph>, 4> graphs_;
  std::vector<int64_t> dp_cost_;
  std::vector<int32_t> dp_from_;
};

}  // namespace polytile::wang
