#pragma once
// Wang tile synthesis (DESIGN §3): diamond samples cut from the input image, and tiles made
// of four half-diamonds whose diagonal junctions are hidden by seams (image quilting or graph
// cut), with a gutter holding the continuation across each edge, and linear-light mips.
//
// Tile geometry (T = tile size, G = gutter, N = T + 2G):
// - Tile texel (i, j): i along +x (u), j along +y (v), j = 0 is the bottom row; its centre is
//   at (i + 1/2, j + 1/2); the tile square is [0, T]^2. A stored tile is N texels a side and
//   covers x, y in [-G, T + G): stored texel (I, J) = tile texel (I - G, J - G), row-major,
//   row J = 0 (the bottom) first, RGBA8 sRGB.
// - Sides: 0 bottom (y = 0), 1 right (x = T), 2 top (y = T), 3 left (x = 0).
// - Side s shows one sample, rotated counter-clockwise by o quarter turns, centred on the
//   side's midpoint. It reaches G texels past the tile centre, so D_s (the rotated sample
//   read at a tile texel) is defined on side s's half of the stored tile plus G texels.
// - Strips: the texels within G of side s, and the gutter texels beyond it, outside the 2G x
//   2G squares around the tile corners, are exactly D_s (byte-equal), at every mip level.
// - Seams: the half-diagonal from the centre to corner k (between sides k and k + 1) has a band
//   of texels within min(W, 0.8 t) of it, t = distance along it (0.8 < tan 45 deg keeps the
//   four bands apart). A cut picks side k or k + 1 for each band texel. Band texels in a strip
//   stay forced; texels outside the band keep their geometric label, and the cut pays for
//   disagreeing with them (Kwatra's constraint region), so seams meet the band edge smoothly.
// - Sharing an edge: if tile B's frame is tile A's frame turned counter-clockwise by r
//   quarter turns and B lies across A's side s, the common slot is B's side (s + 2 - r) mod 4
//   with orientation (o - r) mod 4. In one frame (r = 0): A side 0 = (id, o) continues into
//   B side 2 = (id, o) — the same orientation, since o is measured in the tile frame.
#include <array>
#include <compare>
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "io/image_io.h"

namespace polytile {

struct SampleOptions {
  int tile_size = 64;  // T texels; see validateTileGeometry
  int gutter = 8;      // G texels
  int pool_size = 4;   // how many samples to cut, 1..256 (tile keys store the id in 8 bits)
  uint64_t seed = 1;   // same seed, same image -> same samples
};

// An N x N patch (N = T + 2G) copied from the image without resampling. Its "diamond" is the
// region |x - N/2| + |y - N/2| <= T/2 (plus the seam bands' margin); the whole square is kept.
struct DiamondSample {
  int size = 0;                 // N
  glm::ivec2 source_origin{0};  // top-left pixel of the patch in the image
  std::vector<uint8_t> rgba;    // N * N * 4, RGBA8 sRGB, row 0 = the patch's bottom row
};

// Throws polytile::Error naming the numbers unless 1 <= G, G is a power of two, T is a
// multiple of G, T is even, T >= 4G and T <= 1024 (so the seams fit between the strips).
void validateTileGeometry(int tile_size, int gutter);
// validateTileGeometry, then that a width x height texture holds the geometry's samples
// (T + 2G a side); else throws polytile::Error naming the largest tile that fits (the gutter
// kept, else the largest power of two below it that leaves a tile), or that none does.
void checkTextureFitsTiles(int width, int height, int tile_size, int gutter);

// options.pool_size samples at seeded random positions, spread out (best of several
// candidates) and distinct while the image has room. Deterministic for a given image and
// options, on every platform (own RNG, no std:: distributions).
// Throws polytile::Error for a bad geometry or pool size, an image smaller than N x N, or one
// whose rgba size is not width * height * 4.
std::vector<DiamondSample> pickSamples(const Image& image, const SampleOptions& options);

// One side of a tile: which sample, and how many counter-clockwise quarter turns (0..3).
struct TileSlot {
  uint8_t sample = 0;
  uint8_t orientation = 0;
  auto operator<=>(const TileSlot&) const = default;
};

struct TileKey {
  std::array<TileSlot, 4> sides;  // 0 bottom, 1 right, 2 top, 3 left
  auto operator<=>(const TileKey&) const = default;
};

enum class Synthesis {
  Quilt,     // Efros & Freeman 2001: minimum-error boundary cut, dynamic programming
  GraphCut,  // Kwatra et al. 2003: binary min-cut (Boykov-Kolmogorov) per seam band
};

std::string_view synthesisName(Synthesis method);  // "quilt", "graphcut"
// Throws polytile::Error listing the accepted names for anything else.
Synthesis parseSynthesis(std::string_view name);

// Seam costs compare the two diamonds' sRGB-encoded R, G, B (8-bit values, which track
// perceived difference better than linear ones): squared differences for quilting, absolute
// (L1) differences for graph cut.
struct TileSynthesisOptions {
  Synthesis method = Synthesis::GraphCut;
  // Graph cut only: divide each edge cost by the colour gradients along it (Kwatra's
  // normalization), which moves seams into busy regions where they show less.
  bool gradient_normalized = false;
  int tile_size = 64;  // T; must match the samples (N = T + 2G)
  int gutter = 8;      // G
  // Half-width of each seam band, in texels perpendicular to its half-diagonal, further
  // limited to 0.8 x the distance along it from the tile centre. 0 = defaultSeamBand().
  int band = 0;
  int threads = 0;  // synthesizeTiles worker threads; 0 = std::thread::hardware_concurrency
};

// The band half-width used when options.band is 0: T / 8, clamped to 2..32. Measured on the
// shared textures at T = 32..128, wider bands lower the graph-cut seam cost by under 5% for
// up to 1.2x the time; narrower ones raise it quickly (T = 64, water: W = 2, 4, 8 give 0.089,
// 0.071, 0.061 against 0.117 for the plain diagonal).
int defaultSeamBand(int tile_size);

struct TileImage {
  int size = 0;  // N = T + 2G
  // Level l is N / 2^l texels a side, l = 0..log2(G); RGBA8 sRGB, rows bottom-up. Each level
  // box-filters the previous one in linear light (alpha linearly), so blocks never straddle
  // a tile edge or a strip boundary.
  std::vector<std::vector<uint8_t>> mips;
  std::vector<uint8_t> labels;  // N * N: which side's diamond each level-0 texel shows
  // Mean colour difference across the seam: over 4-neighbour texel pairs (u, v) whose labels
  // differ, (|X(u) - Y(u)| + |X(v) - Y(v)|) / 2 with X, Y their diamonds and |.| the mean
  // absolute sRGB difference of R, G, B in [0, 1]. 0 when there is no seam.
  double seam_cost = 0;
};

// Synthesizes one tile. Throws polytile::Error for a bad geometry or band, samples whose size
// is not T + 2G, or a key naming a missing sample or an orientation above 3.
TileImage synthesizeTile(std::span<const DiamondSample> samples, const TileKey& key,
                         const TileSynthesisOptions& options);

// All keys, each computed independently on options.threads std::threads, so the output is
// byte-identical for any thread count; result k belongs to keys[k]. progress(done, total),
// if set, is called on the calling thread only (at least once, with done == total at the
// end). Errors (validated up front) and exceptions from progress are rethrown after the
// workers stop.
std::vector<TileImage> synthesizeTiles(
    std::span<const DiamondSample> samples, std::span<const TileKey> keys,
    const TileSynthesisOptions& options,
    const std::function<void(size_t done, size_t total)>& progress = {});

// The sample turned counter-clockwise by quarter_turns (any integer, taken mod 4): original
// texel (p, q) lands at (N - 1 - q, p) per turn. Throws polytile::Error unless `rgba` is
// size * size * 4 bytes.
std::vector<uint8_t> rotateSampleCcw(std::span<const uint8_t> rgba, int size, int quarter_turns);

// D_s(i, j): side s's rotated sample read at tile texel (i, j), i, j in [-G, T + G). Outside
// the sample's footprint (beyond G texels past the tile centre) it returns (0, 0, 0, 0).
// Throws polytile::Error like synthesizeTile for bad geometry, samples or key, or a side
// outside 0..3.
glm::u8vec4 diamondTexel(std::span<const DiamondSample> samples, const TileKey& key, int side,
                         int i, int j, int tile_size, int gutter);

// The label every stored texel gets without seam optimization: the side whose triangle
// (tile centre + that side, extended into the gutter) holds its centre; a texel exactly on a
// half-diagonal goes to the side before it counter-clockwise (corner (T, 0): side 0).
std::vector<uint8_t> geometricLabels(int tile_size, int gutter);

// TileImage::seam_cost of the tile `labels` (N * N, values 0..3) would make from `key`.
double seamCost(std::span<const DiamondSample> samples, const TileKey& key,
                std::span<const uint8_t> labels, int tile_size, int gutter);

}  // namespace polytile
