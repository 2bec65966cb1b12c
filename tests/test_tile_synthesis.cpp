// Wang tile synthesis on the shared textures: the edge strips and gutters are exactly their
// side's diamond at every mip level (so tiles sharing an edge are continuous), the seams move
// off the diagonal and lower its cost, and the output does not depend on the thread count.
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/image_io.h"
#include "support/test_support.h"
#include "wang/tile_synthesis.h"

namespace polytile {
namespace {

constexpr int kGutter = 8;

const Image& texture(const std::string& name) {
  static std::map<std::string, Image> cache;
  auto it = cache.find(name);
  if (it == cache.end())
    it = cache.emplace(name, loadImage(test::sharedAsset("textures/" + name))).first;
  return it->second;
}

std::vector<DiamondSample> samplesOf(const std::string& name, int tile_size, uint64_t seed = 1) {
  return pickSamples(texture(name),
                     {.tile_size = tile_size, .gutter = kGutter, .pool_size = 4, .seed = seed});
}

TileKey randomKey(std::mt19937& rng, int pool) {
  TileKey key;
  for (TileSlot& slot : key.sides) {
    slot.sample = uint8_t(rng() % uint32_t(pool));
    slot.orientation = uint8_t(rng() % 4);
  }
  return key;
}

// The side whose strip or gutter holds tile texel (i, j), outside the corner squares; -1
// inside them and in the interior. Written from the contract, independently of the library.
int strictSide(int i, int j, int t, int g) {
  const bool along_i = i >= g && i < t - g, along_j = j >= g && j < t - g;
  if (along_i && j >= -g && j < g) return 0;
  if (along_j && i >= t - g && i < t + g) return 1;
  if (along_i && j >= t - g && j < t + g) return 2;
  if (along_j && i >= -g && i < g) return 3;
  return -1;
}

glm::u8vec4 texelAt(const std::vector<uint8_t>& level, int n, int col, int row) {
  const size_t k = (size_t(row) * n + col) * 4;
  return {level[k], level[k + 1], level[k + 2], level[k + 3]};
}

struct Method {
  Synthesis synthesis;
  bool gradient_normalized;
  std::string name;
};
const std::vector<Method> kMethods = {{Synthesis::Quilt, false, "quilt"},
                                      {Synthesis::GraphCut, false, "graphcut"},
                                      {Synthesis::GraphCut, true, "graphcut-normalized"}};

TileSynthesisOptions optionsFor(const Method& method, int tile_size) {
  return {.method = method.synthesis,
          .gradient_normalized = method.gradient_normalized,
          .tile_size = tile_size,
          .gutter = kGutter};
}

// Level 0: every texel is its label's diamond; strip and gutter texels outside the corner
// squares are labelled with their side.
void expectStripsExact(const std::vector<DiamondSample>& samples, const TileKey& key,
                       const TileImage& tile, int t, const std::string& what) {
  const int g = kGutter, n = t + 2 * g;
  ASSERT_EQ(tile.size, n) << what;
  ASSERT_EQ(tile.labels.size(), size_t(n) * n) << what;
  int wrong_labels = 0, wrong_texels = 0, wrong_strips = 0;
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col) {
      const int i = col - g, j = row - g;
      const int label = tile.labels[size_t(row) * n + col];
      const glm::u8vec4 texel = texelAt(tile.mips[0], n, col, row);
      if (texel != diamondTexel(samples, key, label, i, j, t, g)) ++wrong_texels;
      const int side = strictSide(i, j, t, g);
      if (side < 0) continue;
      if (label != side) ++wrong_labels;
      if (texel != diamondTexel(samples, key, side, i, j, t, g)) ++wrong_strips;
    }
  EXPECT_EQ(wrong_labels, 0) << what;
  EXPECT_EQ(wrong_texels, 0) << what;
  EXPECT_EQ(wrong_strips, 0) << what;
}

TEST(TileSynthesis, StripsAndGuttersAreExactlyTheirDiamond) {
  struct Case {
    std::string texture;
    int tile_size;
  };
  const std::vector<Case> cases = {{"gimp-brick.png", 32},     {"gimp-brick.png", 48},
                                   {"gimp-brick.png", 64},     {"gimp-walnut.png", 32},
                                   {"gimp-walnut.png", 64},    {"unsplash-water.jpg", 48},
                                   {"unsplash-water.jpg", 64}, {"unsplash-water.jpg", 128}};
  std::mt19937 rng(7);
  for (const Case& c : cases) {
    const std::vector<DiamondSample> samples = samplesOf(c.texture, c.tile_size);
    for (const Method& method : kMethods)
      for (int k = 0; k < 4; ++k) {
        const TileKey key = randomKey(rng, int(samples.size()));
        const TileImage tile = synthesizeTile(samples, key, optionsFor(method, c.tile_size));
        expectStripsExact(samples, key, tile, c.tile_size,
                          c.texture + " T=" + std::to_string(c.tile_size) + " " + method.name);
      }
  }
}

// The texels on both sides of each tile edge (the tile's own and its first gutter texel) are
// the edge's diamond along the whole edge, into the corner squares: only the two end texels
// may show another diamond. So two tiles sharing an edge agree along all of it, whatever
// their other edges, and bilinear reads across it see no seam next to a polycube vertex.
TEST(TileSynthesis, EdgeTexelsAreTheirDiamondIntoTheCorners) {
  std::mt19937 rng(11);
  for (const int t : {32, 64, 128}) {
    const std::vector<DiamondSample> samples = samplesOf("unsplash-water.jpg", t);
    const int g = kGutter, n = t + 2 * g;
    for (const Method& method : kMethods)
      for (int k = 0; k < 6; ++k) {
        const TileKey key = randomKey(rng, int(samples.size()));
        const TileImage tile = synthesizeTile(samples, key, optionsFor(method, t));
        int wrong = 0, checked = 0;
        for (int along = 1; along < t - 1; ++along)
          for (int depth = -1; depth <= 0; ++depth) {
            // (i, j) of the texel `depth` inside side s (0 on the tile, -1 in the gutter).
            const std::array<glm::ivec2, 4> texels = {
                glm::ivec2{along, depth}, glm::ivec2{t - 1 - depth, along},
                glm::ivec2{along, t - 1 - depth}, glm::ivec2{depth, along}};
            for (int side = 0; side < 4; ++side) {
              const glm::ivec2 ij = texels[size_t(side)];
              const int col = ij.x + g, row = ij.y + g;
              ++checked;
              if (tile.labels[size_t(row) * n + col] != side ||
                  texelAt(tile.mips[0], n, col, row) !=
                      diamondTexel(samples, key, side, ij.x, ij.y, t, g))
                ++wrong;
            }
          }
        EXPECT_EQ(wrong, 0) << "T=" << t << " " << method.name << " key " << k;
        EXPECT_EQ(checked, 4 * 2 * (t - 2));
      }
  }
}

TEST(TileSynthesis, MipLevelsHaveTheGutterSizes) {
  const std::vector<DiamondSample> samples = samplesOf("gimp-walnut.png", 64);
  const TileImage tile = synthesizeTile(samples, TileKey{}, {});
  ASSERT_EQ(tile.mips.size(), 4u);  // log2(8) + 1
  for (size_t l = 0; l < tile.mips.size(); ++l)
    EXPECT_EQ(tile.mips[l].size(), size_t(80 >> l) * size_t(80 >> l) * 4) << l;

  // Level 1 is the linear-light mean of 2x2 blocks, re-encoded with rounding.
  auto decode = [](int v) {
    const double s = v / 255.0;
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
  };
  auto encode = [](double l) {
    const double s = l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055;
    return int(std::lround(s * 255.0));
  };
  int off_by_more_than_rounding = 0;
  for (int row = 0; row < 40; ++row)
    for (int col = 0; col < 40; ++col) {
      const glm::u8vec4 out = texelAt(tile.mips[1], 40, col, row);
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        for (int d = 0; d < 4; ++d)
          sum += decode(texelAt(tile.mips[0], 80, 2 * col + d % 2, 2 * row + d / 2)[c]);
        if (std::abs(int(out[c]) - encode(sum / 4)) > 0) ++off_by_more_than_rounding;
      }
    }
  // float vs double may flip an exact .5 case; nothing more.
  EXPECT_LE(off_by_more_than_rounding, 2);
}

// Compares `a`'s texels at stored (col, row) with `b`'s at map(col, row) on every mip level,
// over the texels of `a` for which select(i, j) holds (tile texel units of level 0).
template <class Select, class Map>
int mismatchesAcrossEdge(const TileImage& a, const TileImage& b, int t, Select select, Map map) {
  int mismatches = 0;
  for (size_t l = 0; l < a.mips.size(); ++l) {
    const int s = 1 << l, n = (t + 2 * kGutter) / s;
    for (int row = 0; row < n; ++row)
      for (int col = 0; col < n; ++col) {
        // A level-l texel covers level-0 texels [col * s, col * s + s): select on all of them.
        bool all = true;
        for (int dj = 0; dj < s && all; ++dj)
          for (int di = 0; di < s && all; ++di)
            all = select(col * s + di - kGutter, row * s + dj - kGutter);
        if (!all) continue;
        const glm::ivec2 other = map(col, row, n, t / s);
        if (texelAt(a.mips[l], n, col, row) != texelAt(b.mips[l], n, other.x, other.y))
          ++mismatches;
      }
  }
  return mismatches;
}

TEST(TileSynthesis, GuttersMatchTheNeighbourAcrossEveryEdgeAtEveryLevel) {
  std::mt19937 rng(11);
  for (const std::string name : {"gimp-brick.png", "unsplash-water.jpg"})
    for (const int t : {32, 64}) {
      const std::vector<DiamondSample> samples = samplesOf(name, t);
      for (const Method& method : kMethods) {
        const TileSynthesisOptions options = optionsFor(method, t);
        const int g = kGutter;
        const std::string what = name + " T=" + std::to_string(t) + " " + method.name;
        const TileKey a = randomKey(rng, 4);

        // B below A in the same frame: A's side 0 is B's side 2, same orientation.
        TileKey below = randomKey(rng, 4);
        below.sides[2] = a.sides[0];
        // C right of A, same frame: A's side 1 is C's side 3.
        TileKey right = randomKey(rng, 4);
        right.sides[3] = a.sides[1];
        // D below A, turned half a turn: the shared slot is D's side 0, orientation + 2.
        TileKey turned = randomKey(rng, 4);
        turned.sides[0] = {a.sides[0].sample, uint8_t((a.sides[0].orientation + 2) % 4)};
        // E left of A, its frame a quarter turn counter-clockwise from A's (r = 1): A's
        // side 3 is E's side (3 + 2 - 1) % 4 = 0, orientation - 1.
        TileKey quarter = randomKey(rng, 4);
        quarter.sides[0] = {a.sides[3].sample, uint8_t((a.sides[3].orientation + 3) % 4)};

        const TileImage ta = synthesizeTile(samples, a, options);
        const TileImage tb = synthesizeTile(samples, below, options);
        const TileImage tc = synthesizeTile(samples, right, options);
        const TileImage td = synthesizeTile(samples, turned, options);
        const TileImage te = synthesizeTile(samples, quarter, options);

        auto strip_or_gutter = [&](int side) {
          return [=](int i, int j) { return strictSide(i, j, t, g) == side; };
        };
        // Same frame, below: A (col, row) shows what B shows at (col, row + T).
        EXPECT_EQ(
            mismatchesAcrossEdge(ta, tb, t, strip_or_gutter(0),
                                 [](int c, int r, int, int tl) { return glm::ivec2(c, r + tl); }),
            0)
            << what << " below";
        EXPECT_EQ(
            mismatchesAcrossEdge(tb, ta, t, strip_or_gutter(2),
                                 [](int c, int r, int, int tl) { return glm::ivec2(c, r - tl); }),
            0)
            << what << " below, seen from B";
        // Same frame, right: A (col, row) is C (col - T, row).
        EXPECT_EQ(
            mismatchesAcrossEdge(ta, tc, t, strip_or_gutter(1),
                                 [](int c, int r, int, int tl) { return glm::ivec2(c - tl, r); }),
            0)
            << what << " right";
        // Half a turn, below: A tile texel (i, j) is D tile texel (T - 1 - i, -1 - j).
        EXPECT_EQ(mismatchesAcrossEdge(ta, td, t, strip_or_gutter(0),
                                       [](int c, int r, int n, int tl) {
                                         return glm::ivec2(n - 1 - c, n - 1 - r - tl);
                                       }),
                  0)
            << what << " turned";
        // Quarter turn, left: physical = A's frame; E's frame is A's turned by +90 deg, so
        // E tile texel (ie, je) sits at A texel (-1 - je, ie): A (i, j) = E (j, -1 - i).
        EXPECT_EQ(mismatchesAcrossEdge(
                      ta, te, t, strip_or_gutter(3),
                      [](int c, int r, int n, int tl) { return glm::ivec2(r, n - 1 - c - tl); }),
                  0)
            << what << " quarter";
      }
    }
}

TEST(TileSynthesis, SeamsLeaveTheDiagonalAndGraphCutLowersItsCost) {
  for (const std::string name : {"gimp-brick.png", "gimp-walnut.png", "unsplash-water.jpg"}) {
    const int t = 64;
    const std::vector<DiamondSample> samples = samplesOf(name, t, 3);
    const std::vector<uint8_t> diagonal = geometricLabels(t, kGutter);
    std::mt19937 rng(5);
    double diagonal_sum = 0, quilt_sum = 0, graph_sum = 0;
    for (int k = 0; k < 6; ++k) {
      const TileKey key = randomKey(rng, 4);
      const double diagonal_cost = seamCost(samples, key, diagonal, t, kGutter);
      for (const Method& method : kMethods) {
        const TileImage tile = synthesizeTile(samples, key, optionsFor(method, t));
        int moved = 0;
        for (size_t texel = 0; texel < diagonal.size(); ++texel)
          moved += tile.labels[texel] != diagonal[texel];
        EXPECT_GT(moved, 20) << name << " " << method.name;
        EXPECT_NEAR(tile.seam_cost, seamCost(samples, key, tile.labels, t, kGutter), 1e-12);
        if (method.synthesis == Synthesis::GraphCut && !method.gradient_normalized) {
          EXPECT_LE(tile.seam_cost, diagonal_cost) << name << " key " << k;
          graph_sum += tile.seam_cost;
        }
        if (method.synthesis == Synthesis::Quilt) quilt_sum += tile.seam_cost;
      }
      diagonal_sum += diagonal_cost;
    }
    EXPECT_LT(graph_sum, 0.9 * diagonal_sum) << name;
    EXPECT_LT(quilt_sum, diagonal_sum) << name;
  }
}

TEST(TileSynthesis, GeometricLabelsAreTheFourTriangles) {
  const int t = 32, g = 8, n = t + 2 * g;
  const std::vector<uint8_t> labels = geometricLabels(t, g);
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col) {
      const double x = col - g + 0.5 - t / 2.0, y = row - g + 0.5 - t / 2.0;
      const int label = labels[size_t(row) * n + col];
      if (std::abs(y) > std::abs(x)) {
        EXPECT_EQ(label, y < 0 ? 0 : 2);
      } else if (std::abs(x) > std::abs(y)) {
        EXPECT_EQ(label, x > 0 ? 1 : 3);
      }
    }
  // On the half-diagonals: the side before it counter-clockwise.
  EXPECT_EQ(labels[size_t(g + 0) * n + (g + t - 1)], 0);  // near corner (T, 0)
  EXPECT_EQ(labels[size_t(g + t - 1) * n + (g + t - 1)], 1);
  EXPECT_EQ(labels[size_t(g + t - 1) * n + g], 2);
  EXPECT_EQ(labels[size_t(g) * n + g], 3);
}

TEST(TileSynthesis, DiamondTexelPlacesEachSideAsSpecified) {
  const int t = 32, g = 8, n = t + 2 * g;
  const std::vector<DiamondSample> samples = samplesOf("gimp-walnut.png", t);
  for (int o = 0; o < 4; ++o) {
    TileKey key;
    for (int s = 0; s < 4; ++s) key.sides[size_t(s)] = {uint8_t(s), uint8_t(o)};
    std::array<std::vector<uint8_t>, 4> rotated;
    for (int s = 0; s < 4; ++s) rotated[size_t(s)] = rotateSampleCcw(samples[size_t(s)].rgba, n, o);
    auto sample = [&](int s, int p, int q) { return texelAt(rotated[size_t(s)], n, p, q); };
    for (int p = 0; p < n; ++p)
      for (int q = 0; q < n; ++q) {
        const int h = t / 2;
        auto check = [&](int s, int i, int j) {
          if (i < -g || i >= t + g || j < -g || j >= t + g) return;
          ASSERT_EQ(diamondTexel(samples, key, s, i, j, t, g), sample(s, p, q))
              << "side " << s << " o " << o << " p " << p << " q " << q;
        };
        check(0, p - g, q - h - g);
        check(1, p + h - g, q - g);
        check(2, p - g, q + h - g);
        check(3, p - h - g, q - g);
      }
    // Beyond G past the centre the side's sample ends.
    EXPECT_EQ(diamondTexel(samples, key, 0, 0, t / 2 + g, t, g), glm::u8vec4(0));
  }
}

TEST(TileSynthesis, RotateSampleCcwIsTheSpecifiedPermutation) {
  const int n = 5;
  std::vector<uint8_t> rgba(size_t(n) * n * 4);
  for (size_t k = 0; k < rgba.size(); ++k) rgba[k] = uint8_t(k * 7 + 3);
  const std::vector<uint8_t> once = rotateSampleCcw(rgba, n, 1);
  for (int q = 0; q < n; ++q)
    for (int p = 0; p < n; ++p) EXPECT_EQ(texelAt(once, n, n - 1 - q, p), texelAt(rgba, n, p, q));
  EXPECT_EQ(rotateSampleCcw(rgba, n, 4), rgba);
  EXPECT_EQ(rotateSampleCcw(rgba, n, 2), rotateSampleCcw(once, n, 1));
  EXPECT_EQ(rotateSampleCcw(rgba, n, 3), rotateSampleCcw(rotateSampleCcw(once, n, 1), n, 1));
  EXPECT_EQ(rotateSampleCcw(rgba, n, -1), rotateSampleCcw(rgba, n, 3));
}

TEST(TileSynthesis, OutputDoesNotDependOnTheThreadCount) {
  const std::vector<DiamondSample> samples = samplesOf("unsplash-water.jpg", 64);
  std::mt19937 rng(3);
  std::vector<TileKey> keys;
  for (int k = 0; k < 12; ++k) keys.push_back(randomKey(rng, 4));
  for (const Method& method : kMethods) {
    TileSynthesisOptions options = optionsFor(method, 64);
    options.threads = 1;
    const std::vector<TileImage> one = synthesizeTiles(samples, keys, options);
    options.threads = 2;
    const std::thread::id caller = std::this_thread::get_id();
    size_t last = 0, calls = 0;
    const std::vector<TileImage> two =
        synthesizeTiles(samples, keys, options, [&](size_t done, size_t total) {
          EXPECT_EQ(std::this_thread::get_id(), caller);
          EXPECT_EQ(total, keys.size());
          EXPECT_GE(done, last);
          last = done;
          ++calls;
        });
    EXPECT_EQ(last, keys.size());
    EXPECT_GE(calls, 1u);
    options.threads = 5;  // more threads than cores
    const std::vector<TileImage> five = synthesizeTiles(samples, keys, options);
    ASSERT_EQ(one.size(), keys.size());
    ASSERT_EQ(two.size(), keys.size());
    for (size_t k = 0; k < keys.size(); ++k) {
      EXPECT_EQ(one[k].mips, two[k].mips) << method.name << " " << k;
      EXPECT_EQ(one[k].labels, two[k].labels) << method.name << " " << k;
      EXPECT_EQ(one[k].seam_cost, two[k].seam_cost) << method.name << " " << k;
      EXPECT_EQ(one[k].mips, five[k].mips) << method.name << " " << k;
      const TileImage alone = synthesizeTile(samples, keys[k], options);
      EXPECT_EQ(one[k].mips, alone.mips) << method.name << " " << k;
    }
  }
  EXPECT_TRUE(synthesizeTiles(samples, {}, {}).empty());
}

TEST(TileSynthesis, ProgressExceptionsStopTheWorkers) {
  const std::vector<DiamondSample> samples = samplesOf("gimp-walnut.png", 32);
  std::vector<TileKey> keys(40);
  TileSynthesisOptions options{.tile_size = 32, .gutter = 8, .threads = 2};
  EXPECT_THROW(
      synthesizeTiles(samples, keys, options, [](size_t, size_t) { throw Error("cancelled"); }),
      Error);
}

TEST(PickSamples, SeededDistinctAndCutFromTheImage) {
  const Image& image = texture("unsplash-water.jpg");
  const SampleOptions options{.tile_size = 64, .gutter = 8, .pool_size = 6, .seed = 42};
  const std::vector<DiamondSample> a = pickSamples(image, options);
  const std::vector<DiamondSample> b = pickSamples(image, options);
  SampleOptions other = options;
  other.seed = 43;
  const std::vector<DiamondSample> c = pickSamples(image, other);
  ASSERT_EQ(a.size(), 6u);
  std::set<std::pair<int, int>> positions;
  bool any_different = false;
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].size, 80);
    EXPECT_EQ(a[k].source_origin, b[k].source_origin);
    EXPECT_EQ(a[k].rgba, b[k].rgba);
    any_different |= a[k].source_origin != c[k].source_origin;
    positions.insert({a[k].source_origin.x, a[k].source_origin.y});
    const glm::ivec2 o = a[k].source_origin;
    ASSERT_GE(o.x, 0);
    ASSERT_GE(o.y, 0);
    ASSERT_LE(o.x + 80, image.width);
    ASSERT_LE(o.y + 80, image.height);
    // Row 0 of the sample is its bottom row: image row o.y + N - 1.
    for (int q = 0; q < 80; q += 7)
      for (int p = 0; p < 80; p += 5)
        ASSERT_EQ(texelAt(a[k].rgba, 80, p, q),
                  texelAt(image.rgba, image.width, o.x + p, o.y + 79 - q));
  }
  EXPECT_EQ(positions.size(), a.size());
  EXPECT_TRUE(any_different);

  // An image exactly N x N allows one position only; N + 1 allows four, all used.
  Image exact{80, 80, std::vector<uint8_t>(80 * 80 * 4, 9)};
  EXPECT_EQ(pickSamples(exact, options).size(), 6u);
  Image roomy{81, 81, std::vector<uint8_t>(81 * 81 * 4, 9)};
  SampleOptions four = options;
  four.pool_size = 4;
  std::set<std::pair<int, int>> corners;
  for (const DiamondSample& s : pickSamples(roomy, four))
    corners.insert({s.source_origin.x, s.source_origin.y});
  EXPECT_EQ(corners.size(), 4u);
}

template <class F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TileSynthesis, RejectsBadGeometryAndInputs) {
  EXPECT_EQ(errorOf([] {
              pickSamples(Image{40, 40, std::vector<uint8_t>(40 * 40 * 4)}, SampleOptions{});
            }),
            "the texture is 40x40 pixels; a 64-texel tile with an 8-texel gutter needs samples "
            "of 80x80; --tile-size 32 --gutter 4 fits it");
  for (const auto& [t, g] : std::vector<std::pair<int, int>>{
           {60, 8}, {16, 8}, {64, 6}, {64, 0}, {2048, 8}, {0, 8}, {-64, 8}, {1032, 8}, {5, 1}})
    EXPECT_THROW(validateTileGeometry(t, g), Error) << t << " " << g;
  EXPECT_NO_THROW(validateTileGeometry(1024, 8));
  EXPECT_NO_THROW(validateTileGeometry(4, 1));
  EXPECT_NO_THROW(validateTileGeometry(32, 8));
  EXPECT_NE(errorOf([] { validateTileGeometry(60, 8); }).find("60"), std::string::npos);
  EXPECT_NE(errorOf([] { validateTileGeometry(16, 8); }).find("32"), std::string::npos);
  EXPECT_NE(errorOf([] { validateTileGeometry(2048, 8); }).find("1024"), std::string::npos);

  const std::vector<DiamondSample> samples = samplesOf("gimp-walnut.png", 32);
  TileSynthesisOptions options{.tile_size = 32, .gutter = 8};
  TileKey missing;
  missing.sides[2].sample = 4;
  EXPECT_THROW(synthesizeTile(samples, missing, options), Error);
  TileKey turned;
  turned.sides[1].orientation = 4;
  EXPECT_THROW(synthesizeTile(samples, turned, options), Error);
  options.tile_size = 48;  // samples are 48 texels, 48 + 16 needed
  EXPECT_THROW(synthesizeTile(samples, TileKey{}, options), Error);
  options.tile_size = 32;
  options.band = -1;
  EXPECT_THROW(synthesizeTile(samples, TileKey{}, options), Error);
  options.band = 0;
  options.gutter = 3;
  EXPECT_THROW(synthesizeTile(samples, TileKey{}, options), Error);
  EXPECT_THROW(pickSamples(texture("gimp-walnut.png"), {.pool_size = 0}), Error);
  EXPECT_THROW(pickSamples(texture("gimp-walnut.png"), {.pool_size = 257}), Error);
  EXPECT_NO_THROW(pickSamples(texture("gimp-rock.png"), {}));  // 127x80 holds 80x80 samples
  EXPECT_THROW(pickSamples(texture("gimp-rock.png"), {.tile_size = 128}), Error);

  EXPECT_EQ(parseSynthesis("quilt"), Synthesis::Quilt);
  EXPECT_EQ(parseSynthesis("graphcut"), Synthesis::GraphCut);
  EXPECT_EQ(synthesisName(Synthesis::GraphCut), "graphcut");
  EXPECT_EQ(synthesisName(Synthesis::Quilt), "quilt");
  EXPECT_THROW(parseSynthesis("cut"), Error);
}

TEST(TileSynthesis, BandWidthsAllKeepTheStripsExact) {
  const std::vector<DiamondSample> samples = samplesOf("gimp-brick.png", 64);
  std::mt19937 rng(9);
  for (const int band : {1, 2, 4, 12, 32})
    for (const Method& method : kMethods) {
      TileSynthesisOptions options = optionsFor(method, 64);
      options.band = band;
      const TileKey key = randomKey(rng, 4);
      expectStripsExact(samples, key, synthesizeTile(samples, key, options), 64,
                        "band " + std::to_string(band) + " " + method.name);
    }
}

}  // namespace
}  // namespace polytile
