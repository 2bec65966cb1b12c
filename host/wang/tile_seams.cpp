#include "wang/tile_seams.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <utility>

#include <boost/graph/boykov_kolmogorov_max_flow.hpp>
#include <boost/graph/compressed_sparse_row_graph.hpp>
#include <boost/property_map/property_map.hpp>

namespace polytile::wang {
namespace {

// Half-diagonal k runs from the tile centre towards corner k (0: (T, 0), 1: (T, T),
// 2: (0, T), 3: (0, 0)); "across" is that direction turned a quarter counter-clockwise, so it
// points from side k into side k + 1.
constexpr std::array<glm::ivec2, 4> kCornerDirection = {glm::ivec2{1, -1}, glm::ivec2{1, 1},
                                                        glm::ivec2{-1, 1}, glm::ivec2{-1, -1}};

glm::ivec2 acrossDirection(int band) {
  const glm::ivec2 c = kCornerDirection[size_t(band)];
  return {-c.y, c.x};
}

// Sum over R, G, B of |a - b|: the colour difference the seams minimize (sRGB-encoded values,
// which track perceived difference better than linear ones).
int colourL1(const uint8_t* a, const uint8_t* b) {
  return std::abs(int(a[0]) - int(b[0])) + std::abs(int(a[1]) - int(b[1])) +
         std::abs(int(a[2]) - int(b[2]));
}

int colourSquared(const uint8_t* a, const uint8_t* b) {
  const int r = int(a[0]) - int(b[0]), g = int(a[1]) - int(b[1]), bl = int(a[2]) - int(b[2]);
  return r * r + g * g + bl * bl;
}

// Keeps the normalized cost finite where both diamonds are flat along an edge.
constexpr float kGradientEpsilon = 3.0f;

// Integer capacities: plain costs are integers anyway (normalized ones are 8.8 fixed point),
// and exact sums keep the cut independent of the order the flow visits edges in.
using Capacity = int32_t;

}  // namespace

uint8_t geometricLabel(int i, int j, int tile_size) {
  // Doubled offsets from the tile centre: odd integers, so the comparisons are exact.
  const int x = 2 * i + 1 - tile_size, y = 2 * j + 1 - tile_size;
  const int ax = std::abs(x), ay = std::abs(y);
  if (ay > ax) return y < 0 ? 0 : 2;
  if (ax > ay) return x > 0 ? 1 : 3;
  // On a half-diagonal: the side before it counter-clockwise.
  if (x > 0) return y < 0 ? 0 : 1;
  return y > 0 ? 2 : 3;
}

int forcedSide(int i, int j, int tile_size, int gutter) {
  const int t = tile_size, g = gutter;
  const bool along_i = i >= g && i < t - g;  // outside the corner squares, along a row
  const bool along_j = j >= g && j < t - g;
  if (along_i && j < g) return 0;
  if (along_i && j >= t - g) return 2;
  if (along_j && i >= t - g) return 1;
  if (along_j && i < g) return 3;
  return -1;
}

std::shared_ptr<const TileLayout> buildTileLayout(const TileGeometry& geometry) {
  const int t = geometry.tile_size, g = geometry.gutter, n = geometry.stored();
  const int64_t band_squared = 2 * int64_t(geometry.band) * geometry.band;
  auto layout = std::make_shared<TileLayout>();
  layout->geometry = geometry;
  layout->geometric_labels.resize(size_t(n) * n);
  std::vector<int8_t> forced(size_t(n) * n);
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col) {
      layout->geometric_labels[size_t(row) * n + col] = geometricLabel(col - g, row - g, t);
      forced[size_t(row) * n + col] = int8_t(forcedSide(col - g, row - g, t, g));
    }

  struct BandTexel {
    int along, across;
    int32_t texel;
  };
  for (int k = 0; k < 4; ++k) {
    BandLayout& band = layout->bands[size_t(k)];
    band.side_a = k;
    band.side_b = (k + 1) % 4;
    const glm::ivec2 corner = kCornerDirection[size_t(k)], across = acrossDirection(k);
    std::vector<BandTexel> texels;
    for (int row = 0; row < n; ++row)
      for (int col = 0; col < n; ++col) {
        const int x = 2 * (col - g) + 1 - t, y = 2 * (row - g) + 1 - t;
        const int along = (x * corner.x + y * corner.y) / 2;  // x, y odd: exact
        const int b = (x * across.x + y * across.y) / 2;
        // Within min(W, 0.8 * distance along) of the half-diagonal: 0.8 < tan 45 deg keeps
        // the four bands apart. The band narrows the same way towards the tile corner, so the
        // cut never reaches the texels next to an edge, in the corner squares included: there
        // the edge's two tiles would show different diamonds (their other edges differ).
        // The texel next to an edge at d texels from the corner has along = T - 1 - d and
        // |b| = d, so 5 |b| < 4 (T - 1 - along) excludes it; gutters past the corner too.
        const int to_corner = t - 1 - along;
        if (along > 0 && 5 * std::abs(b) <= 4 * along && 5 * std::abs(b) < 4 * to_corner &&
            int64_t(b) * b <= band_squared)
          texels.push_back({along, b, row * n + col});
      }
    std::sort(texels.begin(), texels.end(), [](const BandTexel& a, const BandTexel& b) {
      return a.along != b.along ? a.along < b.along : a.across < b.across;
    });

    std::vector<int32_t> node_of(size_t(n) * n, -1);
    for (size_t m = 0; m < texels.size(); ++m) {
      const BandTexel& bt = texels[m];
      if (band.lines.empty() || texels[m - 1].along != bt.along)
        band.lines.push_back({int32_t(m), int32_t(m)});
      band.lines.back().end = int32_t(m + 1);
      assert(band.lines.back().begin == int32_t(m) || texels[m - 1].across + 2 == bt.across);
      band.line_texels.push_back(bt.texel);
      band.line_across.push_back(int16_t(bt.across));
      const int f = forced[size_t(bt.texel)];
      assert(f < 0 || f == band.side_a || f == band.side_b);
      band.line_forced.push_back(int8_t(f < 0 ? -1 : f == band.side_a ? 0 : 1));
      if (f < 0) {
        node_of[size_t(bt.texel)] = int32_t(band.nodes.size());
        band.nodes.push_back(bt.texel);
      }
    }

    for (int32_t u = 0; u < int32_t(band.nodes.size()); ++u) {
      const int32_t texel = band.nodes[size_t(u)];
      const int row = texel / n, col = texel % n;
      const std::array<std::pair<int, int>, 4> around = {
          std::pair{col + 1, row}, std::pair{col - 1, row}, std::pair{col, row + 1},
          std::pair{col, row - 1}};
      for (const auto& [c, r] : around) {
        if (c < 0 || c >= n || r < 0 || r >= n) continue;
        const int32_t other = r * n + c;
        const int32_t v = node_of[size_t(other)];
        if (v >= 0) {
          if (v > u) band.pairs.push_back({u, v});
          continue;
        }
        // Fixed: forced texels and texels outside the band keep their geometric label (a
        // neighbour in another band, only possible at the centre, is taken as fixed too).
        const int label = layout->geometric_labels[size_t(other)];
        if (label == band.side_a || label == band.side_b)
          band.links.push_back({u, other, uint8_t(label == band.side_b)});
      }
    }
  }
  return layout;
}

struct SeamCutter::BandGraph {
  using Graph = boost::compressed_sparse_row_graph<boost::directedS>;
  using Edge = boost::graph_traits<Graph>::edge_descriptor;

  Graph graph;
  int32_t source = 0;
  int32_t sink = 0;
  std::vector<std::array<int32_t, 2>> pair_edges;  // edge index of u -> v and v -> u
  std::vector<int32_t> link_edges;                 // source -> node or node -> sink
  std::vector<Capacity> capacity;
  std::vector<Capacity> residual;
  std::vector<Edge> reverse;
  std::vector<Edge> predecessor;
  std::vector<boost::default_color_type> color;
  std::vector<int64_t> distance;

  explicit BandGraph(const BandLayout& band) {
    const int32_t nodes = int32_t(band.nodes.size());
    source = nodes;
    sink = nodes + 1;
    std::vector<std::pair<int32_t, int32_t>> edges;
    for (const auto& [u, v] : band.pairs) {
      edges.push_back({u, v});
      edges.push_back({v, u});
    }
    std::vector<uint8_t> has_a(static_cast<size_t>(nodes), 0);
    std::vector<uint8_t> has_b(static_cast<size_t>(nodes), 0);
    for (const BandLayout::Link& link : band.links)
      (link.to_b ? has_b : has_a)[size_t(link.node)] = 1;
    for (int32_t u = 0; u < nodes; ++u) {
      if (has_a[size_t(u)]) {
        edges.push_back({source, u});
        edges.push_back({u, source});
      }
      if (has_b[size_t(u)]) {
        edges.push_back({u, sink});
        edges.push_back({sink, u});
      }
    }
    std::sort(edges.begin(), edges.end());
    graph = Graph(boost::edges_are_sorted, edges.begin(), edges.end(), size_t(nodes) + 2);
    // Sorted input keeps its order, so edge index = position in `edges`.
    auto index_of = [&](int32_t from, int32_t to) {
      const auto it = std::lower_bound(edges.begin(), edges.end(), std::pair{from, to});
      assert(it != edges.end() && *it == std::pair(from, to));
      return int32_t(it - edges.begin());
    };
    std::vector<Edge> by_index(edges.size());
    const auto edge_index = get(boost::edge_index, graph);
    for (auto [it, end] = boost::edges(graph); it != end; ++it)
      by_index[get(edge_index, *it)] = *it;
    reverse.resize(edges.size());
    for (size_t e = 0; e < edges.size(); ++e)
      reverse[e] = by_index[size_t(index_of(edges[e].second, edges[e].first))];
    for (const auto& [u, v] : band.pairs) pair_edges.push_back({index_of(u, v), index_of(v, u)});
    for (const BandLayout::Link& link : band.links)
      link_edges.push_back(link.to_b ? index_of(link.node, sink) : index_of(source, link.node));
    capacity.resize(edges.size());
    residual.resize(edges.size());
    predecessor.resize(size_t(nodes) + 2);
    color.resize(size_t(nodes) + 2);
    distance.resize(size_t(nodes) + 2);
  }
};

SeamCutter::SeamCutter(std::shared_ptr<const TileLayout> layout) : layout_(std::move(layout)) {
  size_t longest = 0;
  for (const BandLayout& band : layout_->bands)
    longest = std::max(longest, band.line_texels.size());
  dp_cost_.resize(longest);
  dp_from_.resize(longest);
}

SeamCutter::~SeamCutter() = default;

void SeamCutter::cutQuilt(int band_index, const DiamondLayers& diamonds,
                          std::vector<uint8_t>& labels) {
  const BandLayout& band = layout_->bands[size_t(band_index)];
  const uint8_t* a = diamonds.layers[size_t(band.side_a)].data();
  const uint8_t* b = diamonds.layers[size_t(band.side_b)].data();
  constexpr int64_t kInfinite = std::numeric_limits<int64_t>::max() / 4;

  // The path texel of a line is its last side-A texel; the path moves by one across step
  // between lines, so consecutive path texels are 4-neighbours (Efros & Freeman's +-1).
  // Forced texels bound where it may be on each line.
  auto allowedRange = [&](const BandLayout::Line& line) {
    int32_t lo = line.begin, hi = line.end - 1;
    for (int32_t m = line.begin; m < line.end; ++m) {
      if (band.line_forced[size_t(m)] == 0) lo = std::max(lo, m);
      if (band.line_forced[size_t(m)] == 1) hi = std::min(hi, m - 1);
    }
    return std::pair{lo, hi};
  };

  for (size_t l = 0; l < band.lines.size(); ++l) {
    const BandLayout::Line& line = band.lines[l];
    const auto [lo, hi] = allowedRange(line);
    for (int32_t m = line.begin; m < line.end; ++m) {
      dp_cost_[size_t(m)] = kInfinite;
      dp_from_[size_t(m)] = -1;
      if (m < lo || m > hi) continue;
      const size_t texel = size_t(band.line_texels[size_t(m)]) * 4;
      const int64_t error = colourSquared(a + texel, b + texel);
      if (l == 0) {
        dp_cost_[size_t(m)] = error;
        continue;
      }
      const BandLayout::Line& previous = band.lines[l - 1];
      const int first_across = band.line_across[size_t(previous.begin)];
      for (const int step : {-1, 1}) {
        const int offset = band.line_across[size_t(m)] + step - first_across;
        if (offset < 0 || offset % 2 != 0) continue;
        const int32_t p = previous.begin + offset / 2;
        if (p >= previous.end || dp_cost_[size_t(p)] >= kInfinite) continue;
        if (dp_cost_[size_t(p)] + error < dp_cost_[size_t(m)]) {
          dp_cost_[size_t(m)] = dp_cost_[size_t(p)] + error;
          dp_from_[size_t(m)] = p;
        }
      }
    }
  }
  if (band.lines.empty()) return;

  const BandLayout::Line& last = band.lines.back();
  int32_t best = -1;
  for (int32_t m = last.begin; m < last.end; ++m)
    if (dp_cost_[size_t(m)] < kInfinite &&
        (best < 0 || dp_cost_[size_t(m)] < dp_cost_[size_t(best)]))
      best = m;
  // The geometric diagonal is always a valid path, so this only guards against layout bugs.
  assert(best >= 0);
  if (best < 0) return;
  for (size_t l = band.lines.size(); l-- > 0;) {
    const BandLayout::Line& line = band.lines[l];
    for (int32_t m = line.begin; m < line.end; ++m)
      if (band.line_forced[size_t(m)] < 0)
        labels[size_t(band.line_texels[size_t(m)])] =
            uint8_t(m <= best ? band.side_a : band.side_b);
    best = dp_from_[size_t(best)];
    assert(l == 0 || best >= 0);
    if (best < 0) break;
  }
}

void SeamCutter::cutGraph(int band_index, const DiamondLayers& diamonds, bool gradient_normalized,
                          std::vector<uint8_t>& labels) {
  const BandLayout& band = layout_->bands[size_t(band_index)];
  if (band.nodes.empty()) return;
  std::unique_ptr<BandGraph>& slot = graphs_[size_t(band_index)];
  if (!slot) slot = std::make_unique<BandGraph>(band);  // only graph-cut threads pay for it
  BandGraph& graph = *slot;
  const uint8_t* a = diamonds.layers[size_t(band.side_a)].data();
  const uint8_t* b = diamonds.layers[size_t(band.side_b)].data();

  // Kwatra et al.: M(s, t) = |A(s) - B(s)| + |A(t) - B(t)|, optionally divided by the
  // gradients along the edge, |A(s) - A(t)| and |B(s) - B(t)| standing in for the
  // directional derivative at each end.
  auto cost = [&](int32_t s_texel, int32_t t_texel) {
    const size_t s = size_t(s_texel) * 4, t = size_t(t_texel) * 4;
    const int m = colourL1(a + s, b + s) + colourL1(a + t, b + t);
    if (!gradient_normalized) return Capacity(m);
    const float gradient = float(2 * colourL1(a + s, a + t) + 2 * colourL1(b + s, b + t));
    return Capacity(std::lround(256.0f * float(m) / (gradient + kGradientEpsilon)));
  };
  std::fill(graph.capacity.begin(), graph.capacity.end(), 0);
  for (size_t p = 0; p < band.pairs.size(); ++p) {
    const auto [u, v] = band.pairs[p];
    const Capacity m = cost(band.nodes[size_t(u)], band.nodes[size_t(v)]);
    graph.capacity[size_t(graph.pair_edges[p][0])] = m;
    graph.capacity[size_t(graph.pair_edges[p][1])] = m;
  }
  for (size_t l = 0; l < band.links.size(); ++l) {
    const BandLayout::Link& link = band.links[l];
    graph.capacity[size_t(graph.link_edges[l])] +=
        cost(band.nodes[size_t(link.node)], link.fixed_texel);
  }

  const auto edge_index = get(boost::edge_index, graph.graph);
  const auto vertex_index = get(boost::vertex_index, graph.graph);
  boost::boykov_kolmogorov_max_flow(
      graph.graph, boost::make_iterator_property_map(graph.capacity.begin(), edge_index),
      boost::make_iterator_property_map(graph.residual.begin(), edge_index),
      boost::make_iterator_property_map(graph.reverse.begin(), edge_index),
      boost::make_iterator_property_map(graph.predecessor.begin(), vertex_index),
      boost::make_iterator_property_map(graph.color.begin(), vertex_index),
      boost::make_iterator_property_map(graph.distance.begin(), vertex_index), vertex_index,
      size_t(graph.source), size_t(graph.sink));

  // The source tree after the flow is the source side of a minimum cut.
  const auto black = boost::color_traits<boost::default_color_type>::black();
  for (size_t u = 0; u < band.nodes.size(); ++u)
    labels[size_t(band.nodes[u])] = uint8_t(graph.color[u] == black ? band.side_a : band.side_b);
}

}  // namespace polytile::wang
