#include "wang/tile_synthesis.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

#include "core/error.h"
#include "wang/tile_seams.h"

namespace polytile {
namespace {

using wang::DiamondLayers;
using wang::SeamCutter;
using wang::TileGeometry;
using wang::TileLayout;

constexpr int kMaxTileSize = 1024;
constexpr int kMaxPoolSize = 256;  // TileSlot::sample is 8 bits
// Graph-cut time grows with the band area: at T = 1024 a 32-texel band takes ~0.5 s a tile,
// a 128-texel one ~5 s, for a seam hardly better.
constexpr int kMaxDefaultBand = 32;

bool isPowerOfTwo(int v) {
  return v > 0 && (v & (v - 1)) == 0;
}

int log2Exact(int v) {
  int l = 0;
  while ((1 << l) < v) ++l;
  return l;
}

// The largest (tile size, gutter) validateTileGeometry accepts whose samples (T + 2G a side)
// fit in `side` pixels: with `gutter`, else with the largest power of two below it that leaves
// a tile; (0, 0) where none does.
std::pair<int, int> largestTileGeometry(int side, int gutter) {
  for (int g = gutter; g >= 1; g /= 2) {
    // The largest multiple of g that leaves room for the gutters, made even.
    int tile = std::min((side - 2 * g) / g * g, kMaxTileSize / g * g);
    if (tile % 2 != 0) tile -= g;
    if (tile >= 4 * g) return {tile, g};
  }
  return {0, 0};
}

// "a 64-texel tile with an 8-texel gutter", for messages.
std::string tileGeometryText(int tile_size, int gutter) {
  // "an" where the number is said with a vowel first: eight..., eleven, eighteen.
  auto counted = [](int n) {
    const std::string digits = std::to_string(n);
    const bool vowel = digits[0] == '8' || n == 11 || n == 18;
    return std::string(vowel ? "an " : "a ") + digits;
  };
  return counted(tile_size) + "-texel tile with " + counted(gutter) + "-texel gutter";
}

TileGeometry checkedGeometry(const TileSynthesisOptions& options) {
  validateTileGeometry(options.tile_size, options.gutter);
  if (options.band < 0 || options.band > options.tile_size / 2)
    throw Error("seam band half-width " + std::to_string(options.band) +
                " must be 0 (the default) or 1.." + std::to_string(options.tile_size / 2) +
                " for " + std::to_string(options.tile_size) + "-texel tiles");
  if (options.threads < 0)
    throw Error("thread count " + std::to_string(options.threads) + " must be 0 (all) or more");
  const int band = options.band > 0 ? options.band : defaultSeamBand(options.tile_size);
  return {options.tile_size, options.gutter, band};
}

void checkInputs(std::span<const DiamondSample> samples, std::span<const TileKey> keys,
                 int tile_size, int gutter) {
  const int n = tile_size + 2 * gutter;
  for (size_t s = 0; s < samples.size(); ++s)
    if (samples[s].size != n || samples[s].rgba.size() != size_t(n) * n * 4)
      throw Error("sample " + std::to_string(s) + " is " + std::to_string(samples[s].size) +
                  " texels a side (" + std::to_string(samples[s].rgba.size()) + " bytes), but " +
                  tileGeometryText(tile_size, gutter) + " needs " + std::to_string(n) + "x" +
                  std::to_string(n) + " samples");
  for (const TileKey& key : keys)
    for (const TileSlot& slot : key.sides) {
      if (slot.sample >= samples.size())
        throw Error("a tile names sample " + std::to_string(slot.sample) + " but there are " +
                    std::to_string(samples.size()) + " samples");
      if (slot.orientation > 3)
        throw Error("a tile slot has orientation " + std::to_string(slot.orientation) +
                    " (quarter turns must be 0..3)");
    }
}

// Index into the unrotated sample of the texel that shows at (x, y) after `turns`
// counter-clockwise quarter turns (rotateCcw: original (p, q) -> (N - 1 - q, p)).
size_t rotatedSource(int turns, int x, int y, int n) {
  switch (turns & 3) {
    case 0:
      return size_t(y) * n + x;
    case 1:
      return size_t(n - 1 - x) * n + y;
    case 2:
      return size_t(n - 1 - y) * n + (n - 1 - x);
    default:
      return size_t(x) * n + (n - 1 - y);
  }
}

// rotatedSource as base + x * step_x + y * step_y, for the inner loops.
struct RotatedIndexing {
  ptrdiff_t base, step_x, step_y;
};

RotatedIndexing rotatedIndexing(int turns, int n) {
  const ptrdiff_t origin = ptrdiff_t(rotatedSource(turns, 0, 0, n));
  return {origin, ptrdiff_t(rotatedSource(turns, 1, 0, n)) - origin,
          ptrdiff_t(rotatedSource(turns, 0, 1, n)) - origin};
}

// Where stored texel (I, J) falls in side s's rotated sample: (I, J) + offset. The sample's
// centre (N/2, N/2) lands on the side's midpoint.
glm::ivec2 sideOffset(int side, int tile_size) {
  const int h = tile_size / 2;
  constexpr std::array<glm::ivec2, 4> kDirections = {glm::ivec2{0, 1}, glm::ivec2{-1, 0},
                                                     glm::ivec2{0, -1}, glm::ivec2{1, 0}};
  return kDirections[size_t(side)] * h;
}

void fillDiamondLayers(std::span<const DiamondSample> samples, const TileKey& key, int tile_size,
                       int gutter, DiamondLayers& diamonds) {
  const int n = tile_size + 2 * gutter;
  for (int s = 0; s < 4; ++s) {
    std::vector<uint8_t>& layer = diamonds.layers[size_t(s)];
    layer.assign(size_t(n) * n * 4, 0);
    const TileSlot slot = key.sides[size_t(s)];
    const uint8_t* source = samples[slot.sample].rgba.data();
    const glm::ivec2 offset = sideOffset(s, tile_size);
    const int row_begin = std::max(0, -offset.y), row_end = std::min(n, n - offset.y);
    const int col_begin = std::max(0, -offset.x), col_end = std::min(n, n - offset.x);
    const RotatedIndexing index = rotatedIndexing(slot.orientation, n);
    for (int row = row_begin; row < row_end; ++row) {
      ptrdiff_t from =
          index.base + (col_begin + offset.x) * index.step_x + (row + offset.y) * index.step_y;
      uint8_t* to = &layer[(size_t(row) * n + size_t(col_begin)) * 4];
      for (int col = col_begin; col < col_end; ++col, from += index.step_x, to += 4)
        std::memcpy(to, source + from * 4, 4);
    }
  }
}

bool insideFootprint(int side, int col, int row, int tile_size, int n) {
  const glm::ivec2 p = glm::ivec2(col, row) + sideOffset(side, tile_size);
  return p.x >= 0 && p.x < n && p.y >= 0 && p.y < n;
}

double seamCostOf(const DiamondLayers& diamonds, std::span<const uint8_t> labels, int tile_size,
                  int n) {
  double sum = 0;
  size_t pairs = 0;
  auto visit = [&](int c0, int r0, int c1, int r1) {
    const size_t u = size_t(r0) * n + c0, v = size_t(r1) * n + c1;
    const int lu = labels[u], lv = labels[v];
    if (lu == lv) return;
    if (!insideFootprint(lu, c0, r0, tile_size, n) || !insideFootprint(lu, c1, r1, tile_size, n) ||
        !insideFootprint(lv, c0, r0, tile_size, n) || !insideFootprint(lv, c1, r1, tile_size, n))
      return;
    const uint8_t* x = diamonds.layers[size_t(lu)].data();
    const uint8_t* y = diamonds.layers[size_t(lv)].data();
    int difference = 0;
    for (int c = 0; c < 3; ++c)
      difference += std::abs(int(x[u * 4 + c]) - int(y[u * 4 + c])) +
                    std::abs(int(x[v * 4 + c]) - int(y[v * 4 + c]));
    sum += difference;
    ++pairs;
  };
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col) {
      if (col + 1 < n) visit(col, row, col + 1, row);
      if (row + 1 < n) visit(col, row, col, row + 1);
    }
  // Two texels per pair, three channels, 255 levels.
  return pairs == 0 ? 0.0 : sum / (double(pairs) * 2.0 * 3.0 * 255.0);
}

// sRGB <-> linear for the mips, in 8.24 fixed point: integer sums do not depend on the order
// of the four texels, so a block and the same block seen rotated by a neighbouring tile give
// the same byte. Encoding returns the 8-bit value whose decoded midpoints bracket the mean,
// i.e. round(255 * encode(mean)): a bucket table gives the value at the bucket's start, and
// at most a step or two up reaches the exact one (no pow, no binary search per texel).
struct SrgbTables {
  static constexpr double kOne = 1 << 24;
  static constexpr int kBucketShift = 14;  // sums reach 4 << 24: 4096 buckets
  std::array<uint32_t, 256> to_linear;
  std::array<uint32_t, 256> thresholds;  // 4 x linear value of sRGB (v + 1/2) / 255; last: never
  std::vector<uint8_t> buckets;
  SrgbTables() {
    auto decode = [](double s) {
      return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
    };
    for (int v = 0; v < 256; ++v)
      to_linear[size_t(v)] = uint32_t(std::lround(decode(v / 255.0) * kOne));
    for (int v = 0; v < 255; ++v)
      thresholds[size_t(v)] = 4 * uint32_t(std::lround(decode((v + 0.5) / 255.0) * kOne));
    thresholds[255] = ~uint32_t(0);
    buckets.resize(((4u * to_linear[255]) >> kBucketShift) + 1);
    uint8_t v = 0;
    for (size_t b = 0; b < buckets.size(); ++b) {
      while (thresholds[v] <= (uint32_t(b) << kBucketShift)) ++v;
      buckets[b] = v;
    }
  }
  // The sRGB byte of the mean of four linear values, given their sum.
  uint8_t encodeMeanOf4(uint32_t sum) const {
    uint8_t v = buckets[sum >> kBucketShift];
    while (thresholds[v] <= sum) ++v;
    return v;
  }
};

const SrgbTables& srgbTables() {
  static const SrgbTables tables;
  return tables;
}

std::vector<uint8_t> downsample(const std::vector<uint8_t>& level, int n) {
  const SrgbTables& srgb = srgbTables();
  const int half = n / 2;
  std::vector<uint8_t> out(size_t(half) * half * 4);
  for (int row = 0; row < half; ++row)
    for (int col = 0; col < half; ++col) {
      const uint8_t* p00 = &level[(size_t(2 * row) * n + 2 * col) * 4];
      const uint8_t* p10 = p00 + 4;
      const uint8_t* p01 = p00 + size_t(n) * 4;
      const uint8_t* p11 = p01 + 4;
      uint8_t* o = &out[(size_t(row) * half + col) * 4];
      for (int c = 0; c < 3; ++c)
        o[c] = srgb.encodeMeanOf4(srgb.to_linear[p00[c]] + srgb.to_linear[p10[c]] +
                                  srgb.to_linear[p01[c]] + srgb.to_linear[p11[c]]);
      o[3] = uint8_t((int(p00[3]) + p10[3] + p01[3] + p11[3] + 2) / 4);
    }
  return out;
}

// Layouts depend only on (T, G, W): build each once per process, share across threads.
std::shared_ptr<const TileLayout> sharedLayout(const TileGeometry& geometry) {
  static std::mutex mutex;
  static std::vector<std::shared_ptr<const TileLayout>> cache;
  std::lock_guard lock(mutex);
  for (const auto& layout : cache)
    if (layout->geometry == geometry) return layout;
  if (cache.size() >= 4) cache.erase(cache.begin());
  cache.push_back(wang::buildTileLayout(geometry));
  return cache.back();
}

struct Scratch {
  explicit Scratch(const TileGeometry& geometry) : cutter(sharedLayout(geometry)) {}
  SeamCutter cutter;
  DiamondLayers diamonds;
};

// One per thread, kept while the geometry stays the same, so the graphs are built once.
Scratch& threadScratch(const TileGeometry& geometry) {
  thread_local std::unique_ptr<Scratch> scratch;
  if (!scratch || scratch->cutter.layout().geometry != geometry)
    scratch = std::make_unique<Scratch>(geometry);
  return *scratch;
}

TileImage synthesizeChecked(std::span<const DiamondSample> samples, const TileKey& key,
                            const TileSynthesisOptions& options, const TileGeometry& geometry) {
  Scratch& scratch = threadScratch(geometry);
  const TileLayout& layout = scratch.cutter.layout();
  const int n = geometry.stored();
  fillDiamondLayers(samples, key, geometry.tile_size, geometry.gutter, scratch.diamonds);

  TileImage tile;
  tile.size = n;
  tile.labels = layout.geometric_labels;
  for (int band = 0; band < 4; ++band) {
    if (options.method == Synthesis::Quilt)
      scratch.cutter.cutQuilt(band, scratch.diamonds, tile.labels);
    else
      scratch.cutter.cutGraph(band, scratch.diamonds, options.gradient_normalized, tile.labels);
  }

  std::vector<uint8_t> level(size_t(n) * n * 4);
  for (size_t texel = 0; texel < size_t(n) * n; ++texel)
    std::memcpy(&level[texel * 4], &scratch.diamonds.layers[tile.labels[texel]][texel * 4], 4);
  tile.seam_cost = seamCostOf(scratch.diamonds, tile.labels, geometry.tile_size, n);

  const int levels = log2Exact(geometry.gutter) + 1;
  tile.mips.reserve(size_t(levels));
  tile.mips.push_back(std::move(level));
  for (int l = 1; l < levels; ++l) tile.mips.push_back(downsample(tile.mips.back(), n >> (l - 1)));
  return tile;
}

// SplitMix64: tiny, well mixed, and the same sequence everywhere (std:: distributions are
// implementation-defined).
struct Random {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  uint64_t below(uint64_t bound) {  // uniform in [0, bound), by rejection
    const uint64_t limit = ~uint64_t(0) - ~uint64_t(0) % bound;
    uint64_t v;
    do v = next();
    while (v >= limit);
    return v % bound;
  }
};

}  // namespace

void validateTileGeometry(int tile_size, int gutter) {
  const std::string t = std::to_string(tile_size), g = std::to_string(gutter);
  if (tile_size <= 0 || tile_size > kMaxTileSize)
    throw Error("tile size " + t + " must be 1.." + std::to_string(kMaxTileSize) + " texels");
  if (gutter < 1 || !isPowerOfTwo(gutter))
    throw Error("gutter " + g + " must be a power of two, at least 1 texel");
  if (tile_size % gutter != 0)
    throw Error("tile size " + t + " must be a multiple of the gutter " + g);
  if (tile_size % 2 != 0) throw Error("tile size " + t + " must be even");
  if (tile_size < 4 * gutter)
    throw Error("tile size " + t + " must be at least 4 x the gutter " + g + " (" +
                std::to_string(4 * gutter) + ") so the seams fit between the edge strips");
}

void checkTextureFitsTiles(int width, int height, int tile_size, int gutter) {
  validateTileGeometry(tile_size, gutter);
  const int needed = tile_size + 2 * gutter;
  if (width >= needed && height >= needed) return;
  const auto [tile, fitting_gutter] = largestTileGeometry(std::min(width, height), gutter);
  std::string fits = "; no tile fits it";
  if (tile > 0)
    fits = "; --tile-size " + std::to_string(tile) +
           (fitting_gutter != gutter ? " --gutter " + std::to_string(fitting_gutter) : "") +
           " fits it";
  throw Error("the texture is " + std::to_string(width) + "x" + std::to_string(height) +
              " pixels; " + tileGeometryText(tile_size, gutter) + " needs samples of " +
              std::to_string(needed) + "x" + std::to_string(needed) + fits);
}

int defaultSeamBand(int tile_size) {
  return std::clamp(tile_size / 8, 2, kMaxDefaultBand);
}

std::string_view synthesisName(Synthesis method) {
  switch (method) {
    case Synthesis::Quilt:
      return "quilt";
    case Synthesis::GraphCut:
      return "graphcut";
  }
  return "?";
}

Synthesis parseSynthesis(std::string_view name) {
  if (name == "quilt") return Synthesis::Quilt;
  if (name == "graphcut") return Synthesis::GraphCut;
  throw Error("unknown tile synthesis \"" + std::string(name) + "\" (use quilt or graphcut)");
}

std::vector<DiamondSample> pickSamples(const Image& image, const SampleOptions& options) {
  validateTileGeometry(options.tile_size, options.gutter);
  if (options.pool_size < 1 || options.pool_size > kMaxPoolSize)
    throw Error("sample pool size " + std::to_string(options.pool_size) + " must be 1.." +
                std::to_string(kMaxPoolSize));
  checkTextureFitsTiles(image.width, image.height, options.tile_size, options.gutter);
  const int n = options.tile_size + 2 * options.gutter;
  if (image.rgba.size() != size_t(image.width) * size_t(image.height) * 4)
    throw Error("texture data holds " + std::to_string(image.rgba.size()) + " bytes, not " +
                std::to_string(image.width) + "x" + std::to_string(image.height) + " RGBA pixels");

  const uint64_t span_x = uint64_t(image.width - n) + 1, span_y = uint64_t(image.height - n) + 1;
  const uint64_t positions = span_x * span_y;
  Random random{options.seed ^ 0x706f6c7974696c65ull};  // "polytile"
  std::vector<glm::ivec2> picked;
  auto spread = [&](glm::ivec2 p) {  // squared distance to the nearest earlier pick
    int64_t nearest = std::numeric_limits<int64_t>::max();
    for (const glm::ivec2 q : picked) {
      const int64_t dx = p.x - q.x, dy = p.y - q.y;
      nearest = std::min(nearest, dx * dx + dy * dy);
    }
    return nearest;
  };
  // Best of a few candidates: spreads the pool over the image without pinning it to corners.
  constexpr int kCandidates = 4, kRetries = 256;
  for (int k = 0; k < options.pool_size; ++k) {
    glm::ivec2 best{0};
    int64_t best_spread = -1;
    for (int c = 0; c < kCandidates || (best_spread == 0 && c < kCandidates + kRetries); ++c) {
      const glm::ivec2 p{int(random.below(span_x)), int(random.below(span_y))};
      const int64_t s = spread(p);
      if (s > best_spread) {
        best = p;
        best_spread = s;
      }
    }
    if (best_spread == 0 && uint64_t(k) < positions) {  // crowded: first free position
      for (uint64_t index = 0; index < positions; ++index) {
        const glm::ivec2 p{int(index % span_x), int(index / span_x)};
        if (spread(p) > 0) {
          best = p;
          break;
        }
      }
    }
    picked.push_back(best);
  }

  std::vector<DiamondSample> samples;
  samples.reserve(picked.size());
  for (const glm::ivec2 origin : picked) {
    DiamondSample sample;
    sample.size = n;
    sample.source_origin = origin;
    sample.rgba.resize(size_t(n) * n * 4);
    for (int q = 0; q < n; ++q) {  // sample row q (upward) = image row origin.y + N - 1 - q
      const size_t image_row = size_t(origin.y) + size_t(n - 1 - q);
      std::memcpy(&sample.rgba[size_t(q) * n * 4],
                  &image.rgba[(image_row * size_t(image.width) + size_t(origin.x)) * 4],
                  size_t(n) * 4);
    }
    samples.push_back(std::move(sample));
  }
  return samples;
}

std::vector<uint8_t> rotateSampleCcw(std::span<const uint8_t> rgba, int size, int quarter_turns) {
  if (size <= 0 || rgba.size() != size_t(size) * size_t(size) * 4)
    throw Error("rotateSampleCcw: " + std::to_string(rgba.size()) + " bytes are not " +
                std::to_string(size) + "x" + std::to_string(size) + " RGBA texels");
  std::vector<uint8_t> out(rgba.size());
  const int turns = ((quarter_turns % 4) + 4) % 4;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      std::memcpy(&out[(size_t(y) * size + x) * 4], &rgba[rotatedSource(turns, x, y, size) * 4], 4);
  return out;
}

glm::u8vec4 diamondTexel(std::span<const DiamondSample> samples, const TileKey& key, int side,
                         int i, int j, int tile_size, int gutter) {
  validateTileGeometry(tile_size, gutter);
  checkInputs(samples, std::span(&key, 1), tile_size, gutter);
  if (side < 0 || side > 3) throw Error("tile side " + std::to_string(side) + " is not 0..3");
  const int n = tile_size + 2 * gutter;
  const glm::ivec2 p = glm::ivec2(i + gutter, j + gutter) + sideOffset(side, tile_size);
  if (p.x < 0 || p.x >= n || p.y < 0 || p.y >= n) return glm::u8vec4(0);
  const TileSlot slot = key.sides[size_t(side)];
  const uint8_t* texel =
      &samples[slot.sample].rgba[rotatedSource(slot.orientation, p.x, p.y, n) * 4];
  return {texel[0], texel[1], texel[2], texel[3]};
}

std::vector<uint8_t> geometricLabels(int tile_size, int gutter) {
  validateTileGeometry(tile_size, gutter);
  const int n = tile_size + 2 * gutter;
  std::vector<uint8_t> labels(size_t(n) * n);
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col)
      labels[size_t(row) * n + col] = wang::geometricLabel(col - gutter, row - gutter, tile_size);
  return labels;
}

double seamCost(std::span<const DiamondSample> samples, const TileKey& key,
                std::span<const uint8_t> labels, int tile_size, int gutter) {
  validateTileGeometry(tile_size, gutter);
  checkInputs(samples, std::span(&key, 1), tile_size, gutter);
  const int n = tile_size + 2 * gutter;
  if (labels.size() != size_t(n) * n)
    throw Error("seamCost: " + std::to_string(labels.size()) + " labels for " + std::to_string(n) +
                "x" + std::to_string(n) + " texels");
  for (const uint8_t label : labels)
    if (label > 3) throw Error("seamCost: label " + std::to_string(label) + " is not a side");
  DiamondLayers diamonds;
  fillDiamondLayers(samples, key, tile_size, gutter, diamonds);
  return seamCostOf(diamonds, labels, tile_size, n);
}

TileImage synthesizeTile(std::span<const DiamondSample> samples, const TileKey& key,
                         const TileSynthesisOptions& options) {
  const TileGeometry geometry = checkedGeometry(options);
  checkInputs(samples, std::span(&key, 1), options.tile_size, options.gutter);
  return synthesizeChecked(samples, key, options, geometry);
}

std::vector<TileImage> synthesizeTiles(
    std::span<const DiamondSample> samples, std::span<const TileKey> keys,
    const TileSynthesisOptions& options,
    const std::function<void(size_t done, size_t total)>& progress) {
  const TileGeometry geometry = checkedGeometry(options);
  checkInputs(samples, keys, options.tile_size, options.gutter);
  const size_t total = keys.size();
  std::vector<TileImage> tiles(total);
  size_t threads = options.threads > 0 ? size_t(options.threads)
                                       : std::max(1u, std::thread::hardware_concurrency());
  threads = std::max<size_t>(1, std::min(threads, total));

  if (threads == 1) {
    for (size_t k = 0; k < total; ++k) {
      tiles[k] = synthesizeChecked(samples, keys[k], options, geometry);
      if (progress) progress(k + 1, total);
    }
    if (progress && total == 0) progress(0, 0);
    return tiles;
  }

  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::condition_variable changed;
  size_t done = 0, finished_workers = 0;  // guarded by mutex
  std::exception_ptr failure;             // guarded by mutex
  {
    std::vector<std::jthread> workers;
    workers.reserve(threads);
    for (size_t w = 0; w < threads; ++w)
      workers.emplace_back([&] {
        try {
          while (!stop) {
            const size_t k = next++;
            if (k >= total) break;
            tiles[k] = synthesizeChecked(samples, keys[k], options, geometry);
            std::lock_guard lock(mutex);
            ++done;
            changed.notify_one();
          }
        } catch (...) {
          stop = true;
          std::lock_guard lock(mutex);
          if (!failure) failure = std::current_exception();
        }
        std::lock_guard lock(mutex);
        ++finished_workers;
        changed.notify_one();
      });
    try {
      size_t reported = 0;
      std::unique_lock lock(mutex);
      // Report every change, and the last one even when the workers finish before this
      // thread first looks.
      for (;;) {
        changed.wait(lock, [&] { return done != reported || finished_workers == threads; });
        if (done != reported) {
          reported = done;
          if (progress && !failure) {
            lock.unlock();
            progress(reported, total);
            lock.lock();
          }
        }
        if (finished_workers == threads && done == reported) break;
      }
    } catch (...) {
      stop = true;  // the workers finish their current tile; the jthreads join on the way out
      throw;
    }
  }
  if (failure) std::rethrow_exception(failure);
  return tiles;
}

}  // namespace polytile
