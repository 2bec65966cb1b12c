#include "eval/evaluate.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "eval/surface_sampling.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "render/render_setup.h"
#include "render_layout.h"
#include "wang/tile_set.h"

namespace polytile {

std::string_view evaluationShaderName(EvaluationShader shader) {
  switch (shader) {
    case EvaluationShader::Polytile:
      return "polytile";
    case EvaluationShader::Triplanar:
      return "triplanar";
    case EvaluationShader::Naive:
      return "naive";
  }
  return "polytile";
}

std::string_view thinPartSideName(ThinPartSide side) {
  return side == ThinPartSide::Own ? "own_side" : "other_side";
}

std::string_view seamCrossingName(SeamCrossing crossing) {
  switch (crossing) {
    case SeamCrossing::Coplanar:
      return "coplanar";
    case SeamCrossing::Convex:
      return "convex";
    case SeamCrossing::Concave:
      return "concave";
    case SeamCrossing::Corner:
      return "corner";
    case SeamCrossing::Vertex:
      return "vertex";
    case SeamCrossing::Apart:
      return "apart";
  }
  return "apart";
}

EvaluationShader parseEvaluationShader(std::string_view name) {
  for (EvaluationShader shader :
       {EvaluationShader::Polytile, EvaluationShader::Triplanar, EvaluationShader::Naive})
    if (name == evaluationShaderName(shader)) return shader;
  throw Error("unknown shader '" + std::string(name) + "'; use polytile, triplanar or naive");
}

std::string_view evaluationPositionsName(EvaluationPositions positions) {
  switch (positions) {
    case EvaluationPositions::Auto:
      return "auto";
    case EvaluationPositions::Raw:
      return "raw";
    case EvaluationPositions::Optimized:
      return "optimized";
  }
  return "auto";
}

EvaluationPositions parseEvaluationPositions(std::string_view name) {
  for (EvaluationPositions positions :
       {EvaluationPositions::Auto, EvaluationPositions::Raw, EvaluationPositions::Optimized})
    if (name == evaluationPositionsName(positions)) return positions;
  throw Error("unknown positions '" + std::string(name) + "'; use auto, raw or optimized");
}

// ---- walks on the surface ----

SurfaceWalker::SurfaceWalker(const Mesh& mesh) : mesh_(&mesh) {
  const size_t count = mesh.triangles.size();
  neighbour_.assign(count * 3, kNoNeighbour);
  // (edge key, triangle * 3 + k), sorted: edges shared by exactly two triangles are linked.
  std::vector<std::pair<uint64_t, uint32_t>> edges;
  edges.reserve(count * 3);
  for (uint32_t t = 0; t < count; ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = mesh.triangles[t][(k + 1) % 3], b = mesh.triangles[t][(k + 2) % 3];
      if (a == b) continue;
      edges.emplace_back((uint64_t(std::min(a, b)) << 32) | std::max(a, b), t * 3 + uint32_t(k));
    }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    if (j - i == 2) {
      neighbour_[edges[i].second] = edges[i + 1].second;
      neighbour_[edges[i + 1].second] = edges[i].second;
    }
    i = j;
  }
}

std::optional<SurfaceWalker::End> SurfaceWalker::walk(uint32_t triangle, glm::dvec3 barycentric,
                                                      glm::dvec3 direction, double length) const {
  const Mesh& mesh = *mesh_;
  uint32_t t = triangle;
  glm::dvec3 lambda = barycentric;
  double remaining = length;
  int entry = -1;  // local edge we came in through: never an exit right away
  for (uint32_t crossings = 0; crossings <= kMaxCrossings; ++crossings) {
    const glm::uvec3 tri = mesh.triangles[t];
    const glm::dvec3 p[3] = {glm::dvec3(mesh.positions[tri[0]]), glm::dvec3(mesh.positions[tri[1]]),
                             glm::dvec3(mesh.positions[tri[2]])};
    glm::dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
    const double area2 = glm::length(n);
    const double scale2 = glm::dot(p[1] - p[0], p[1] - p[0]) + glm::dot(p[2] - p[0], p[2] - p[0]);
    if (!(area2 > 1e-14 * scale2)) return std::nullopt;
    n /= area2;
    // Keep the direction tangent (unfolding rounds) and unit.
    direction -= glm::dot(direction, n) * n;
    const double direction_length = glm::length(direction);
    if (!(direction_length > 0)) return std::nullopt;
    direction /= direction_length;
    // Rate of change of each barycentric weight along the direction: grad lambda_k =
    // n x (p[k+2] - p[k+1]) / (2 area).
    glm::dvec3 rate;
    for (int k = 0; k < 3; ++k)
      rate[k] = glm::dot(glm::cross(n, p[(k + 2) % 3] - p[(k + 1) % 3]), direction) / area2;
    double exit_distance = std::numeric_limits<double>::infinity();
    int exit = -1;
    for (int k = 0; k < 3; ++k) {
      if (k == entry || !(rate[k] < 0)) continue;
      const double d = std::max(lambda[k], 0.0) / -rate[k];
      if (d < exit_distance) exit_distance = d, exit = k;
    }
    if (exit < 0 || remaining <= exit_distance) {
      lambda += remaining * rate;
      lambda = glm::max(lambda, glm::dvec3(0.0));
      lambda /= lambda.x + lambda.y + lambda.z;
      return End{lambda.x * p[0] + lambda.y * p[1] + lambda.z * p[2], t, lambda, crossings};
    }
    remaining -= exit_distance;
    lambda += exit_distance * rate;
    const uint32_t link = neighbour_[t * 3 + uint32_t(exit)];
    if (link == kNoNeighbour) return std::nullopt;
    // The crossing point on the edge (a, b) and the unfolded direction in the neighbour.
    const int ka = (exit + 1) % 3, kb = (exit + 2) % 3;
    double wa = std::max(lambda[ka], 0.0), wb = std::max(lambda[kb], 0.0);
    if (!(wa + wb > 0)) wa = wb = 0.5;
    const double sum = wa + wb;
    wa /= sum, wb /= sum;
    const glm::dvec3 x = wa * p[ka] + wb * p[kb];
    const glm::dvec3 edge = glm::normalize(p[kb] - p[ka]);
    const double along = glm::dot(direction, edge);
    const double across = std::sqrt(std::max(0.0, 1.0 - along * along));

    const uint32_t next = link / 3;
    const int opposite = int(link % 3);
    const glm::uvec3 next_tri = mesh.triangles[next];
    const glm::dvec3 apex(mesh.positions[next_tri[opposite]]);
    glm::dvec3 inward = (apex - x) - glm::dot(apex - x, edge) * edge;
    const double inward_length = glm::length(inward);
    if (!(inward_length > 0)) return std::nullopt;
    inward /= inward_length;
    direction = along * edge + across * inward;
    glm::dvec3 next_lambda(0.0);
    for (int k = 0; k < 3; ++k) {
      if (next_tri[k] == tri[ka])
        next_lambda[k] = wa;
      else if (next_tri[k] == tri[kb])
        next_lambda[k] = wb;
    }
    lambda = next_lambda;
    entry = opposite;
    t = next;
  }
  return std::nullopt;
}

// ---- distortion ----

TexelDistortion texelDistortion(const glm::dmat3x2& face_jacobian, const glm::dvec3& tangent_u,
                                const glm::dvec3& tangent_v, int tile_size, double cube_size) {
  const glm::dvec2 cu = double(tile_size) * (face_jacobian * tangent_u);
  const glm::dvec2 cv = double(tile_size) * (face_jacobian * tangent_v);
  // M = [a b; c d] with columns cu, cv; closed-form singular values of a 2x2 matrix.
  const double a = cu.x, b = cv.x, c = cu.y, d = cv.y;
  const double q = std::hypot(a + d, c - b), r = std::hypot(a - d, b + c);
  TexelDistortion result;
  result.sigma1 = 0.5 * (q + r);
  result.sigma2 = 0.5 * std::fabs(q - r);
  // A true zero (a squeezed axis) and rounding noise against sigma1 are both "singular".
  if (result.sigma2 <= 1e-12 * result.sigma1) result.sigma2 = 0;
  result.anisotropy =
      result.sigma2 > 0 ? result.sigma1 / result.sigma2 : std::numeric_limits<double>::infinity();
  const double nominal = double(tile_size) / cube_size;
  result.area_scale = result.sigma1 * result.sigma2 / (nominal * nominal);
  return result;
}

glm::dmat2x3 attributeDifferential(const std::array<glm::dvec3, 3>& p,
                                   const std::array<glm::dvec3, 3>& a, const glm::dvec3& tangent_u,
                                   const glm::dvec3& tangent_v) {
  // L E = D with E the edges p1 - p0, p2 - p0 in (u, v) coordinates and D the attribute's
  // differences a1 - a0, a2 - a0: L = D E^-1.
  const glm::dvec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
  const double e1u = glm::dot(e1, tangent_u), e1v = glm::dot(e1, tangent_v);
  const double e2u = glm::dot(e2, tangent_u), e2v = glm::dot(e2, tangent_v);
  const double det = e1u * e2v - e2u * e1v;
  if (!(std::fabs(det) > 1e-14 * (glm::dot(e1, e1) + glm::dot(e2, e2)))) return glm::dmat2x3(0.0);
  const glm::dvec3 d1 = a[1] - a[0], d2 = a[2] - a[0];
  return glm::dmat2x3((e2v * d1 - e1v * d2) / det, (e1u * d2 - e2u * d1) / det);
}

namespace {

using Clock = std::chrono::steady_clock;
double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

uint64_t splitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// sRGB byte -> linear light, once.
const std::array<float, 256>& srgbTable() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[size_t(i)] = float(srgbToLinear(i / 255.0));
    return t;
  }();
  return table;
}

// Level-0 tiles (gutters included) in linear light, read bilinearly with the coordinates
// clamped inside each stored tile, as the runtime sampler does.
class LinearTiles {
 public:
  LinearTiles(int size, size_t tile_count, const std::vector<const uint8_t*>& tiles)
      : size_(size), texels_(size_t(size) * size_t(size) * tile_count) {
    const auto& table = srgbTable();
    const size_t per_tile = size_t(size) * size_t(size);
    for (size_t t = 0; t < tile_count; ++t)
      for (size_t i = 0; i < per_tile; ++i)
        for (int c = 0; c < 3; ++c)
          texels_[t * per_tile + i][c] = table[tiles[t][i * 4 + size_t(c)]];
  }

  // `texcoord` in [0, 1]^2 of the stored tile; row y holds v = (y + 0.5) / size.
  glm::dvec3 bilinear(uint32_t tile, glm::dvec2 texcoord) const {
    const double x = texcoord.x * size_ - 0.5, y = texcoord.y * size_ - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const double fx = x - x0, fy = y - y0;
    const int ix0 = std::clamp(int(x0), 0, size_ - 1), ix1 = std::clamp(int(x0) + 1, 0, size_ - 1);
    const int iy0 = std::clamp(int(y0), 0, size_ - 1), iy1 = std::clamp(int(y0) + 1, 0, size_ - 1);
    const size_t base = size_t(tile) * size_t(size_) * size_t(size_);
    auto texel = [&](int ix, int iy) {
      return glm::dvec3(texels_[base + size_t(iy) * size_t(size_) + size_t(ix)]);
    };
    return (1 - fy) * ((1 - fx) * texel(ix0, iy0) + fx * texel(ix1, iy0)) +
           fy * ((1 - fx) * texel(ix0, iy1) + fx * texel(ix1, iy1));
  }

 private:
  int size_;
  std::vector<glm::vec3> texels_;
};

// The input texture in linear light, bilinear with wrap-around (render_reference.cpp's twin:
// uv (0, 0) is the image's top-left corner).
class WrappedTexture {
 public:
  explicit WrappedTexture(const Image& image)
      : width_(image.width), height_(image.height), texels_(size_t(width_) * size_t(height_)) {
    const auto& table = srgbTable();
    for (size_t i = 0; i < texels_.size(); ++i)
      for (int c = 0; c < 3; ++c) texels_[i][c] = table[image.rgba[i * 4 + size_t(c)]];
  }

  glm::dvec3 bilinear(glm::dvec2 uv) const {
    const double x = uv.x * width_ - 0.5, y = uv.y * height_ - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const double fx = x - x0, fy = y - y0;
    auto texel = [&](double tx, double ty) {
      return glm::dvec3(
          texels_[size_t(wrap(ty, height_)) * size_t(width_) + size_t(wrap(tx, width_))]);
    };
    return (1 - fy) * ((1 - fx) * texel(x0, y0) + fx * texel(x0 + 1, y0)) +
           fy * ((1 - fx) * texel(x0, y0 + 1) + fx * texel(x0 + 1, y0 + 1));
  }

 private:
  static int wrap(double i, int size) {
    const double m = std::fmod(i, double(size));
    return std::clamp(int(m < 0 ? m + size : m), 0, size - 1);
  }
  int width_, height_;
  std::vector<glm::vec3> texels_;
};

// Pair counts and difference sums by image distance (see kSeamDistanceBinsPerOctave).
struct DistanceBins {
  std::array<uint64_t, kSeamDistanceBins> count{};
  std::array<double, kSeamDistanceBins> sum{};

  static size_t binOf(double texels) {
    const double position =
        (std::log2(std::max(texels, 1e-300)) - kSeamDistanceMinOctave) * kSeamDistanceBinsPerOctave;
    return size_t(std::clamp(std::floor(position), 0.0, double(kSeamDistanceBins - 1)));
  }
  void insert(double texels, double difference) {
    const size_t bin = binOf(texels);
    ++count[bin];
    sum[bin] += difference;
  }
  void add(const DistanceBins& o) {
    for (size_t b = 0; b < count.size(); ++b) count[b] += o.count[b], sum[b] += o.sum[b];
  }
};

// Sum of the differences of `pairs` over the sum of what `reference` pairs at the same image
// distance differ on average (the nearest bin with kSeamMinReferencePairs where a bin has
// fewer).
std::optional<double> matchedRatio(const DistanceBins& pairs, const DistanceBins& reference) {
  double observed = 0, expected = 0;
  uint64_t counted = 0;
  for (int b = 0; b < kSeamDistanceBins; ++b) {
    if (pairs.count[size_t(b)] == 0) continue;
    int nearest = -1;
    for (int offset = 0; offset < kSeamDistanceBins && nearest < 0; ++offset)
      for (const int candidate : {b - offset, b + offset})
        if (candidate >= 0 && candidate < kSeamDistanceBins &&
            reference.count[size_t(candidate)] >= kSeamMinReferencePairs) {
          nearest = candidate;
          break;
        }
    if (nearest < 0) return std::nullopt;
    const double mean = reference.sum[size_t(nearest)] / double(reference.count[size_t(nearest)]);
    observed += pairs.sum[size_t(b)];
    expected += mean * double(pairs.count[size_t(b)]);
    counted += pairs.count[size_t(b)];
  }
  if (counted == 0 || !(expected > 0)) return std::nullopt;
  return observed / expected;
}

// How faces a and b of a pair across a tile edge meet (SeamCrossing); `near_corner`: either
// point lies within G texels of a face corner.
SeamCrossing seamCrossing(const PolycubeSurface& surface, uint32_t a, uint32_t b,
                          bool near_corner) {
  const PolycubeSurface::Face& face_a = surface.faces[a];
  const PolycubeSurface::Face& face_b = surface.faces[b];
  auto shares = [](const std::array<uint32_t, 4>& x, const std::array<uint32_t, 4>& y) {
    for (uint32_t i : x)
      if (std::find(y.begin(), y.end(), i) != y.end()) return true;
    return false;
  };
  if (!shares(face_a.edges, face_b.edges))
    return shares(face_a.vertices, face_b.vertices) ? SeamCrossing::Vertex : SeamCrossing::Apart;
  if (near_corner) return SeamCrossing::Corner;
  if (face_a.direction == face_b.direction) return SeamCrossing::Coplanar;
  // Convex where b's centre lies behind a's plane.
  glm::dvec3 normal_a(0.0), normal_b(0.0);
  normal_a[directionAxis(face_a.direction)] = directionSign(face_a.direction);
  normal_b[directionAxis(face_b.direction)] = directionSign(face_b.direction);
  const glm::dvec3 centre_a = glm::dvec3(face_a.cube) + 0.5 + 0.5 * normal_a;
  const glm::dvec3 centre_b = glm::dvec3(face_b.cube) + 0.5 + 0.5 * normal_b;
  return glm::dot(normal_a, centre_b - centre_a) > 0.0 ? SeamCrossing::Concave
                                                       : SeamCrossing::Convex;
}

// Observed pair differences against the seamless prediction (see predictedDifference).
struct ContinuationTotals {
  uint64_t count = 0;
  double observed = 0, predicted = 0;
  void add(const ContinuationTotals& o) {
    count += o.count, observed += o.observed, predicted += o.predicted;
  }
  std::optional<double> ratio() const {
    if (count == 0 || !(predicted > 0)) return std::nullopt;
    return observed / predicted;
  }
};

struct ChunkTotals {
  uint64_t mapped = 0, rectangular = 0, nearest = 0, blended = 0;
  uint64_t dropped = 0, unmapped_pairs = 0, measured = 0;
  uint64_t different_faces = 0, same_face = 0, different_cells = 0, same_cell = 0;
  uint64_t off_corners = 0, per_texel_different = 0, per_texel_same = 0;
  double sum_all = 0, sum_different_faces = 0, sum_same_face = 0, sum_different_cells = 0,
         sum_same_cell = 0, sum_off_corners = 0, sum_per_texel_different = 0,
         sum_per_texel_same = 0;
  DistanceBins across_faces, same_face_bins, across_cells, same_cell_bins;
  ContinuationTotals continued_faces, continued_cells, continued_same;
  std::array<ContinuationTotals, kSeamCrossingCount> continued_crossings;
  std::array<ContinuationTotals, kThinPartSideCount> continued_sides;
  uint64_t continuation_skipped = 0;

  void add(const ChunkTotals& o) {
    continued_faces.add(o.continued_faces), continued_cells.add(o.continued_cells);
    for (size_t k = 0; k < kSeamCrossingCount; ++k)
      continued_crossings[k].add(o.continued_crossings[k]);
    for (size_t k = 0; k < kThinPartSideCount; ++k) continued_sides[k].add(o.continued_sides[k]);
    continued_same.add(o.continued_same), continuation_skipped += o.continuation_skipped;
    across_faces.add(o.across_faces), same_face_bins.add(o.same_face_bins);
    across_cells.add(o.across_cells), same_cell_bins.add(o.same_cell_bins);
    mapped += o.mapped, rectangular += o.rectangular, nearest += o.nearest;
    blended += o.blended;
    dropped += o.dropped, unmapped_pairs += o.unmapped_pairs, measured += o.measured;
    different_faces += o.different_faces, same_face += o.same_face;
    different_cells += o.different_cells, same_cell += o.same_cell;
    sum_all += o.sum_all, sum_different_faces += o.sum_different_faces;
    sum_same_face += o.sum_same_face, sum_different_cells += o.sum_different_cells;
    sum_same_cell += o.sum_same_cell;
    off_corners += o.off_corners, sum_off_corners += o.sum_off_corners;
    per_texel_different += o.per_texel_different, per_texel_same += o.per_texel_same;
    sum_per_texel_different += o.sum_per_texel_different;
    sum_per_texel_same += o.sum_per_texel_same;
  }
};

// Nearest-rank percentile of sorted-on-demand values (p in (0, 1]).
double percentile(std::vector<double>& values, double p) {
  const size_t n = values.size();
  size_t rank = size_t(std::ceil(p * double(n)));
  rank = std::clamp<size_t>(rank, 1, n);
  std::nth_element(values.begin(), values.begin() + ptrdiff_t(rank - 1), values.end());
  return values[rank - 1];
}

// The distortion of the mapped samples i (anisotropy not NaN) for which include(i) holds, from
// each sample's anisotropy (infinite where sigma2 = 0) and area scale, summed in sample order;
// nullopt without one.
template <class Include>
std::optional<DistortionStats> distortionOver(const std::vector<double>& anisotropy,
                                              const std::vector<double>& area_scale,
                                              const Include& include) {
  std::vector<double> anisotropies, scales;
  uint64_t finite = 0, singular = 0, compressed = 0;
  double sum = 0, capped_sum = 0;
  for (size_t i = 0; i < anisotropy.size(); ++i) {
    const double a = anisotropy[i];
    if (std::isnan(a) || !include(i)) continue;
    anisotropies.push_back(a);
    scales.push_back(area_scale[i]);
    compressed += area_scale[i] < kCompressedAreaScale;
    if (std::isfinite(a)) {
      ++finite;
      sum += a;
      capped_sum += std::min(a, kAnisotropyCap);
    } else {
      ++singular;
    }
  }
  if (anisotropies.empty()) return std::nullopt;
  DistortionStats d;
  d.anisotropy_mean = finite > 0 ? sum / double(finite) : 0.0;
  d.anisotropy_capped_mean = finite > 0 ? capped_sum / double(finite) : 0.0;
  d.compressed_area_fraction = double(compressed) / double(anisotropies.size());
  d.singular_area_fraction = double(singular) / double(anisotropies.size());
  const double p95 = percentile(anisotropies, 0.95), p99 = percentile(anisotropies, 0.99);
  if (std::isfinite(p95)) d.anisotropy_p95 = p95;
  if (std::isfinite(p99)) d.anisotropy_p99 = p99;
  d.area_scale_p05 = percentile(scales, 0.05);
  d.area_scale_p95 = percentile(scales, 0.95);
  return d;
}

std::optional<double> ratio(double numerator, uint64_t numerator_count, double denominator,
                            uint64_t denominator_count) {
  if (numerator_count == 0 || denominator_count == 0) return std::nullopt;
  const double mean_denominator = denominator / double(denominator_count);
  if (!(mean_denominator > 0)) return std::nullopt;
  return numerator / double(numerator_count) / mean_denominator;
}

constexpr size_t kChunk = 4096;

}  // namespace

Evaluation evaluate(const Mesh& input_mesh, const PolytileAsset& asset, const Image* texture,
                    const EvaluationOptions& options) {
  const Clock::time_point start = Clock::now();
  // Sampled on the mesh the asset maps (its subdivision, when it was built with one).
  const Mesh mesh = assetMesh(asset, input_mesh, "eval");
  if (options.samples < 1 || options.samples > kMaxEvaluationSamples)
    throw Error("samples must be in [1, " + std::to_string(kMaxEvaluationSamples) + "], not " +
                std::to_string(options.samples));
  const bool triplanar = options.shader == EvaluationShader::Triplanar;
  const bool naive = options.shader == EvaluationShader::Naive;
  if ((triplanar || naive) && (texture == nullptr || texture->rgba.empty()))
    throw Error(std::string("the ") + std::string(evaluationShaderName(options.shader)) +
                " shader needs the texture the asset was built from (--texture)");
  if (texture != nullptr && !texture->rgba.empty()) checkTexture(*texture, "eval");
  if (!(options.texture_scale >= 0) || !std::isfinite(options.texture_scale))
    throw Error("eval: the texture scale must be a finite number >= 0");
  const bool has_positions = !asset.polycube_positions.empty();
  if (options.positions == EvaluationPositions::Optimized && !has_positions)
    throw Error("eval: the asset has no optimized polycube positions (built with optimization '" +
                asset.optimization + "'); use raw or auto positions");
  if (has_positions && asset.polycube_positions.size() != mesh.positions.size())
    throw Error("eval: the asset has " + std::to_string(asset.polycube_positions.size()) +
                " polycube positions for " + std::to_string(mesh.positions.size()) +
                " mesh vertices");
  const unsigned threads = options.threads > 0 ? unsigned(options.threads)
                                               : std::max(1u, std::thread::hardware_concurrency());

  Evaluation result;
  result.shader = options.shader;
  result.optimized = !triplanar && has_positions && options.positions != EvaluationPositions::Raw;
  result.samples = options.samples;
  result.faces = uint32_t(asset.surface.faces.size());
  const int tile_size = asset.tile_size;
  const double cube_size = asset.grid.cube_size;
  result.walk_length = 0.5 * cube_size / double(tile_size);

  // The mapping and the tiles it reads.
  Clock::time_point step = Clock::now();
  PolycellTables tables;
  std::optional<LinearTiles> tiles;
  if (!triplanar) {
    tables = buildPolycellTables(asset, &mesh);
    result.timings_ms["tables"] = millisecondsSince(step);
    const int stored = asset.storedSize(0);
    if (naive) {
      step = Clock::now();
      TileSetOptions tile_options = tileSetOptionsOf(asset, int(threads));
      tile_options.colouring.naive = true;
      const TileSet set = buildTileSet(asset.surface, *texture, tile_options);
      const gpu::PolytileUniforms& u = tables.uniforms;
      for (uint64_t i = 0; i < tables.stats.facelets; ++i) {
        uint32_t* facelet = &tables.words[2 * (u.offsets2.x + i)];  // (face, tile word)
        const uint32_t face_index = facelet[0];
        const auto& face = set.faces.at(face_index);
        facelet[1] =
            faceletTileWord(face.tile, face.rotation, asset.surface.faces.at(face_index).direction,
                            asset.parameters.up_axis);
      }
      tables.uniforms.tiles.w = int(set.tiles.size());
      std::vector<const uint8_t*> pointers;
      for (const TileImage& tile : set.tiles) pointers.push_back(tile.mips[0].data());
      tiles.emplace(stored, set.tiles.size(), pointers);
      result.tiles = uint32_t(set.tiles.size());
      result.timings_ms["naive_tiles"] = millisecondsSince(step);
    } else {
      std::vector<const uint8_t*> pointers;
      const size_t per_tile = size_t(stored) * size_t(stored) * 4;
      for (uint32_t t = 0; t < asset.tile_count; ++t)
        pointers.push_back(asset.mip_texels[0].data() + size_t(t) * per_tile);
      tiles.emplace(stored, asset.tile_count, pointers);
      result.tiles = asset.tile_count;
    }
    result.distinct_tiles_per_face =
        result.faces == 0 ? 0.0 : double(result.tiles) / double(result.faces);
  }

  std::optional<WrappedTexture> wrapped;
  // Interpolated vertex normals, as the renderer has them: triplanar's weights, and the
  // polycell mapping's side choice on thin parts (mapPoint's normal).
  const std::vector<glm::vec3> vertex_normals = vertexNormals(mesh);
  double frequency = 1;
  if (triplanar) {
    wrapped.emplace(*texture);
    const double diagonal = glm::length(meshBounds(mesh).extent());
    const double scale = options.texture_scale > 0 ? options.texture_scale : diagonal / 8.0;
    frequency = 1.0 / std::max(scale, 1e-30);
  }

  step = Clock::now();
  const std::vector<SurfaceSample> samples = sampleSurface(mesh, options.samples, options.seed);
  const SurfaceWalker walker(mesh);
  result.timings_ms["sampling"] = millisecondsSince(step);

  step = Clock::now();
  const size_t count = samples.size();
  const size_t chunks = (count + kChunk - 1) / kChunk;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // The attributes mapped: [0] the positions used, [1] the raw positions alongside optimized
  // ones. Triplanar projects raw positions (one set, attribute unused).
  struct AttributeSet {
    const std::vector<glm::vec3>* attribute = nullptr;
    std::vector<ChunkTotals> totals;
    std::vector<double> anisotropy, area_scale;
  };
  std::vector<AttributeSet> sets(result.optimized ? 2 : 1);
  sets[0].attribute = result.optimized ? &asset.polycube_positions : &mesh.positions;
  if (result.optimized) sets[1].attribute = &mesh.positions;
  for (AttributeSet& set : sets) {
    set.totals.resize(chunks);
    set.anisotropy.assign(triplanar ? 0 : count, nan);
    set.area_scale.assign(triplanar ? 0 : count, nan);
  }
  const uint64_t direction_stream = splitMix64(options.seed ^ 0x6576616C2D77616Cull);

  struct Colour {
    bool valid = false;
    glm::dvec3 rgb{0.0};
    ThinPartBlend blend;  // the colour mixes its two mappings (thin parts)
    PolycellPoint point;  // the one that weighs more
  };
  auto attributeAt = [&](const AttributeSet& set, const glm::uvec3& tri, const glm::dvec3& lambda) {
    const std::vector<glm::vec3>& a = *set.attribute;
    return lambda.x * glm::dvec3(a[tri.x]) + lambda.y * glm::dvec3(a[tri.y]) +
           lambda.z * glm::dvec3(a[tri.z]);
  };
  // `position` on the mesh surface, at weights `lambda` of `triangle`.
  auto colourAt = [&](const AttributeSet& set, const glm::dvec3& position, uint32_t triangle,
                      const glm::dvec3& lambda) {
    Colour c;
    const glm::uvec3 tri = mesh.triangles[triangle];
    if (triplanar) {
      glm::dvec3 n = lambda.x * glm::dvec3(vertex_normals[tri.x]) +
                     lambda.y * glm::dvec3(vertex_normals[tri.y]) +
                     lambda.z * glm::dvec3(vertex_normals[tri.z]);
      const double length = glm::length(n);
      n = length > 0 ? n / length : glm::dvec3(0, 1, 0);
      glm::dvec3 w;
      for (int a = 0; a < 3; ++a) w[a] = std::pow(std::abs(n[a]), double(gpu::kTriplanarSharpness));
      w /= w.x + w.y + w.z;
      const glm::dvec3 q = position * frequency;
      c.rgb = w.x * wrapped->bilinear({q.z, -q.y}) + w.y * wrapped->bilinear({q.x, q.z}) +
              w.z * wrapped->bilinear({q.x, -q.y});
      c.valid = true;
      return c;
    }
    const glm::dvec3 normal = lambda.x * glm::dvec3(vertex_normals[tri.x]) +
                              lambda.y * glm::dvec3(vertex_normals[tri.y]) +
                              lambda.z * glm::dvec3(vertex_normals[tri.z]);
    c.blend = mapPointBlend(tables, attributeAt(set, tri, lambda), normal);
    c.point = c.blend.dominant();
    if (!c.point.mapped()) return c;
    auto fetch = [&](const PolycellPoint& point) {
      return tiles->bilinear(point.tile, storedTexcoord(tables.uniforms, point.tile_uv));
    };
    const double w = c.blend.across_weight;
    c.rgb = w >= 1.0  ? fetch(c.blend.across)
            : w > 0.0 ? (1.0 - w) * fetch(c.blend.own) + w * fetch(c.blend.across)
                      : fetch(c.blend.own);
    c.valid = true;
    return c;
  };

  // Chebyshev distance of face coordinates to the nearest face corner, in fractions of a face;
  // within G texels of a corner the diamonds of the corner vertex's edges meet.
  auto cornerDistance = [](const glm::dvec2& uv) {
    return std::max(std::min(uv.x, 1.0 - uv.x), std::min(uv.y, 1.0 - uv.y));
  };
  const double corner_margin = double(asset.gutter) / double(tile_size);

  // The colour `from`'s tile shows `delta` (object units of the mapped attribute) away from
  // `from`, the map continued to first order; nullopt where that leaves the gutter.
  const double gutter_texels = double(asset.gutter);
  auto continuedPoint = [&](const PolycellPoint& point,
                            const glm::dvec3& delta) -> std::optional<glm::dvec3> {
    glm::dvec2 d = point.face_jacobian * delta;
    for (uint32_t r = 0; r < point.rotation; ++r) d = glm::dvec2(-d.y, d.x);
    const glm::dvec2 uv = point.tile_uv + d;
    const glm::dvec2 outside = glm::abs(uv - glm::clamp(uv, 0.0, 1.0)) * double(tile_size);
    // Bilinear reads one texel further out.
    if (std::max(outside.x, outside.y) > gutter_texels - 1.0) return std::nullopt;
    return tiles->bilinear(point.tile, storedTexcoord(tables.uniforms, uv));
  };
  // A blended colour continues both its mappings, mixed with the same weight (the weight's own
  // change over the step, gradual across the blend's band, is not predicted).
  auto continuedColour = [&](const Colour& from,
                             const glm::dvec3& delta) -> std::optional<glm::dvec3> {
    const double w = from.blend.across_weight;
    if (w >= 1.0) return continuedPoint(from.blend.across, delta);
    const auto own = continuedPoint(from.blend.own, delta);
    if (!own || !(w > 0.0)) return own;
    const auto across = continuedPoint(from.blend.across, delta);
    if (!across) return std::nullopt;
    return (1.0 - w) * *own + w * *across;
  };
  auto predictedDifference = [&](const Colour& here, const Colour& there,
                                 const glm::dvec3& attribute_step) -> std::optional<double> {
    const auto from_here = continuedColour(here, attribute_step);
    const auto from_there = continuedColour(there, -attribute_step);
    if (!from_here || !from_there) return std::nullopt;
    return 0.5 * (glm::length(here.rgb - *from_here) + glm::length(there.rgb - *from_there));
  };

  auto runChunk = [&](size_t chunk) {
    const size_t end = std::min(count, (chunk + 1) * kChunk);
    for (size_t i = chunk * kChunk; i < end; ++i) {
      const SurfaceSample& sample = samples[i];
      const glm::dvec3 lambda(1.0 - sample.barycentric.x - sample.barycentric.y,
                              sample.barycentric.x, sample.barycentric.y);
      const glm::uvec3 tri = mesh.triangles[sample.triangle];
      const std::array<glm::dvec3, 3> corners = {glm::dvec3(mesh.positions[tri.x]),
                                                 glm::dvec3(mesh.positions[tri.y]),
                                                 glm::dvec3(mesh.positions[tri.z])};
      const glm::dvec3 tangent_u = glm::normalize(corners[1] - corners[0]);
      const glm::dvec3 tangent_v = glm::cross(sample.normal, tangent_u);
      // One walk per sample, shared by every attribute set.
      const uint64_t bits = splitMix64(direction_stream + uint64_t(i));
      const double angle = double(bits >> 11) * 0x1.0p-53 * 2.0 * std::numbers::pi;
      const glm::dvec3 direction = std::cos(angle) * tangent_u + std::sin(angle) * tangent_v;
      const auto walked = walker.walk(sample.triangle, lambda, direction, result.walk_length);

      for (AttributeSet& set : sets) {
        ChunkTotals& out = set.totals[chunk];
        const Colour here = colourAt(set, sample.position, sample.triangle, lambda);
        if (!triplanar && here.valid) {
          ++out.mapped;
          out.rectangular += here.point.kind == PolycellKind::Rectangular;
          out.nearest += here.point.kind == PolycellKind::Nearest;
          out.blended += here.blend.across_weight > 0.0 && here.blend.across_weight < 1.0;
          // surface -> texels = face_jacobian(at the attribute) x d attribute / d surface.
          const std::array<glm::dvec3, 3> values = {glm::dvec3((*set.attribute)[tri.x]),
                                                    glm::dvec3((*set.attribute)[tri.y]),
                                                    glm::dvec3((*set.attribute)[tri.z])};
          const glm::dmat2x3 differential =
              attributeDifferential(corners, values, tangent_u, tangent_v);
          const TexelDistortion d = texelDistortion(here.point.face_jacobian, differential[0],
                                                    differential[1], tile_size, cube_size);
          set.anisotropy[i] = d.anisotropy;
          set.area_scale[i] = d.area_scale;
        }
        if (triplanar) ++out.mapped;

        if (!walked) {
          ++out.dropped;
          continue;
        }
        if (!here.valid) {
          ++out.unmapped_pairs;
          continue;
        }
        const Colour there = colourAt(set, walked->position, walked->triangle, walked->barycentric);
        if (!there.valid) {
          ++out.unmapped_pairs;
          continue;
        }
        const double difference = glm::length(here.rgb - there.rgb);
        ++out.measured;
        out.sum_all += difference;
        if (triplanar) continue;
        // Distance between the two images on the polycube, in texels, to first order: the
        // attribute's step through each end's projection Jacobian, averaged. Unlike the chord
        // between the images it does not shrink where the pair straddles a bent polycube edge.
        const glm::dvec3 attribute_step =
            attributeAt(set, mesh.triangles[walked->triangle], walked->barycentric) -
            attributeAt(set, tri, lambda);
        const double texels = 0.5 * double(tile_size) *
                              (glm::length(here.point.face_jacobian * attribute_step) +
                               glm::length(there.point.face_jacobian * attribute_step));
        const bool across_face = here.point.face != there.point.face;
        // Within G texels of a face corner, where the diamonds of a polycube vertex's edges meet.
        const bool near_corner =
            across_face && (cornerDistance(here.point.face_uv) < corner_margin ||
                            cornerDistance(there.point.face_uv) < corner_margin);
        const bool across_cell = here.point.cell != there.point.cell;
        // The seamless prediction of each end's colour from the other: its tile continued
        // along the step (through the gutter across a tile edge), to first order.
        const auto predicted = predictedDifference(here, there, attribute_step);
        if (predicted) {
          ContinuationTotals& c = across_face   ? out.continued_faces
                                  : across_cell ? out.continued_cells
                                                : out.continued_same;
          ++c.count;
          c.observed += difference;
          c.predicted += *predicted;
          if (across_face) {
            ContinuationTotals& part = out.continued_crossings[size_t(
                seamCrossing(asset.surface, here.point.face, there.point.face, near_corner))];
            ++part.count;
            part.observed += difference;
            part.predicted += *predicted;
            const ThinPartSide side = here.point.other_side || there.point.other_side
                                          ? ThinPartSide::Other
                                          : ThinPartSide::Own;
            ContinuationTotals& by_side = out.continued_sides[size_t(side)];
            ++by_side.count;
            by_side.observed += difference;
            by_side.predicted += *predicted;
          }
        } else {
          ++out.continuation_skipped;
        }
        if (across_face) {
          ++out.different_faces;
          out.sum_different_faces += difference;
          if (!near_corner) {
            ++out.off_corners;
            out.sum_off_corners += difference;
          }
          if (texels > 0) {
            ++out.per_texel_different;
            out.sum_per_texel_different += difference / texels;
          }
          out.across_faces.insert(texels, difference);
          continue;
        }
        ++out.same_face;
        out.sum_same_face += difference;
        out.same_face_bins.insert(texels, difference);
        if (texels > 0) {
          ++out.per_texel_same;
          out.sum_per_texel_same += difference / texels;
        }
        if (across_cell) {
          ++out.different_cells;
          out.sum_different_cells += difference;
          out.across_cells.insert(texels, difference);
        } else {
          ++out.same_cell;
          out.sum_same_cell += difference;
          out.same_cell_bins.insert(texels, difference);
        }
      }
    }
  };

  // Fixed chunks, any thread order; totals are reduced in chunk order below.
  std::atomic<size_t> next_chunk{0};
  std::exception_ptr failure;
  std::atomic<bool> failed{false};
  auto worker = [&] {
    try {
      for (size_t c; !failed && (c = next_chunk.fetch_add(1)) < chunks;) runChunk(c);
    } catch (...) {
      if (!failed.exchange(true)) failure = std::current_exception();
    }
  };
  const unsigned worker_count = unsigned(std::min<size_t>(threads, std::max<size_t>(chunks, 1)));
  if (worker_count <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (unsigned w = 0; w < worker_count; ++w) pool.emplace_back(worker);
    for (std::thread& thread : pool) thread.join();
  }
  if (failure) std::rethrow_exception(failure);

  auto summarize = [&](AttributeSet& set) {
    EvaluationMeasures measures;
    ChunkTotals sum;
    for (const ChunkTotals& chunk : set.totals) sum.add(chunk);
    const double m = double(count);
    measures.coverage = double(sum.mapped) / m;
    PairStats& pairs = measures.pairs;
    pairs.walked = count;
    pairs.dropped_boundary = sum.dropped;
    pairs.unmapped = sum.unmapped_pairs;
    pairs.measured = sum.measured;
    auto mean = [](double s, uint64_t n) { return n ? s / double(n) : 0.0; };
    pairs.mean_difference = mean(sum.sum_all, sum.measured);
    if (triplanar) return measures;
    measures.rectangular_area_fraction = double(sum.rectangular) / m;
    measures.nearest_area_fraction = double(sum.nearest) / m;
    measures.fallback_area_fraction = double(sum.rectangular + sum.nearest) / m;
    measures.thin_part_blend_area_fraction = double(sum.blended) / m;
    pairs.different_faces = sum.different_faces;
    pairs.same_face = sum.same_face;
    pairs.different_cells = sum.different_cells;
    pairs.same_cell = sum.same_cell;
    pairs.mean_difference_different_faces = mean(sum.sum_different_faces, sum.different_faces);
    pairs.mean_difference_same_face = mean(sum.sum_same_face, sum.same_face);
    pairs.mean_difference_different_cells = mean(sum.sum_different_cells, sum.different_cells);
    pairs.mean_difference_same_cell = mean(sum.sum_same_cell, sum.same_cell);
    pairs.different_faces_off_corners = sum.off_corners;
    pairs.mean_difference_different_faces_off_corners = mean(sum.sum_off_corners, sum.off_corners);
    measures.seam_ratio_tile_edges =
        ratio(sum.sum_different_faces, sum.different_faces, sum.sum_same_face, sum.same_face);
    measures.seam_ratio_cell_faces =
        ratio(sum.sum_different_cells, sum.different_cells, sum.sum_same_cell, sum.same_cell);
    measures.seam_ratio_tile_edges_off_corners =
        ratio(sum.sum_off_corners, sum.off_corners, sum.sum_same_face, sum.same_face);
    measures.seam_ratio_tile_edges_per_texel =
        ratio(sum.sum_per_texel_different, sum.per_texel_different, sum.sum_per_texel_same,
              sum.per_texel_same);
    measures.seam_ratio_tile_edges_continuation = sum.continued_faces.ratio();
    measures.seam_ratio_cell_faces_continuation = sum.continued_cells.ratio();
    measures.continuation_ratio_same_cell = sum.continued_same.ratio();
    const double excess = sum.continued_faces.observed - sum.continued_faces.predicted;
    auto part = [&](const ContinuationTotals& totals) {
      ContinuationPart split{totals.count, totals.ratio(), std::nullopt};
      if (excess > 0) split.excess_share = (totals.observed - totals.predicted) / excess;
      return split;
    };
    for (size_t k = 0; k < kSeamCrossingCount; ++k)
      measures.continuation_by_crossing[k] = part(sum.continued_crossings[k]);
    for (size_t k = 0; k < kThinPartSideCount; ++k)
      measures.continuation_by_side[k] = part(sum.continued_sides[k]);
    pairs.continuation_skipped = sum.continuation_skipped;
    measures.seam_ratio_tile_edges_matched = matchedRatio(sum.across_faces, sum.same_face_bins);
    measures.seam_ratio_cell_faces_matched = matchedRatio(sum.across_cells, sum.same_cell_bins);
    if (sum.mapped > 0) {
      measures.distortion =
          distortionOver(set.anisotropy, set.area_scale, [](size_t) { return true; });
      const std::vector<uint8_t> thin = thinPartTriangles(tables, mesh, *set.attribute);
      auto onThinPart = [&](size_t i) { return thin[samples[i].triangle] != 0; };
      measures.distortion_thin_part_triangles =
          distortionOver(set.anisotropy, set.area_scale, onThinPart);
      measures.distortion_other_triangles =
          distortionOver(set.anisotropy, set.area_scale, [&](size_t i) { return !onThinPart(i); });
      uint64_t mapped = 0, on_thin_parts = 0;
      for (size_t i = 0; i < set.anisotropy.size(); ++i)
        if (!std::isnan(set.anisotropy[i])) ++mapped, on_thin_parts += onThinPart(i);
      measures.thin_part_triangle_area_fraction = double(on_thin_parts) / double(mapped);
    }
    return measures;
  };
  static_cast<EvaluationMeasures&>(result) = summarize(sets[0]);
  if (result.optimized) result.raw = summarize(sets[1]);
  result.timings_ms["measures"] = millisecondsSince(step);
  result.timings_ms["total"] = millisecondsSince(start);
  return result;
}

namespace {

using Json = nlohmann::ordered_json;

Json optionalJson(const std::optional<double>& value) {
  return value ? Json(*value) : Json(nullptr);
}

// The distortion keys, in `json` (null where `d` is nullopt).
void distortionJson(Json& json, const std::optional<DistortionStats>& d) {
  json["anisotropy_mean"] = d ? Json(d->anisotropy_mean) : Json(nullptr);
  json["anisotropy_capped_mean"] = d ? Json(d->anisotropy_capped_mean) : Json(nullptr);
  json["anisotropy_p95"] = d ? optionalJson(d->anisotropy_p95) : Json(nullptr);
  json["anisotropy_p99"] = d ? optionalJson(d->anisotropy_p99) : Json(nullptr);
  json["area_scale_p05"] = d ? Json(d->area_scale_p05) : Json(nullptr);
  json["area_scale_p95"] = d ? Json(d->area_scale_p95) : Json(nullptr);
  json["compressed_area_fraction"] = d ? Json(d->compressed_area_fraction) : Json(nullptr);
  json["singular_area_fraction"] = d ? Json(d->singular_area_fraction) : Json(nullptr);
}

// The keys of one measure set, in `json`.
void measuresJson(Json& json, const EvaluationMeasures& e, bool tiled) {
  json["coverage"] = e.coverage;
  json["seam_ratio_tile_edges"] = optionalJson(e.seam_ratio_tile_edges);
  json["seam_ratio_cell_faces"] = optionalJson(e.seam_ratio_cell_faces);
  json["seam_ratio_tile_edges_off_corners"] = optionalJson(e.seam_ratio_tile_edges_off_corners);
  json["seam_ratio_tile_edges_per_texel"] = optionalJson(e.seam_ratio_tile_edges_per_texel);
  json["seam_ratio_tile_edges_matched"] = optionalJson(e.seam_ratio_tile_edges_matched);
  json["seam_ratio_cell_faces_matched"] = optionalJson(e.seam_ratio_cell_faces_matched);
  json["seam_ratio_tile_edges_continuation"] = optionalJson(e.seam_ratio_tile_edges_continuation);
  json["seam_ratio_cell_faces_continuation"] = optionalJson(e.seam_ratio_cell_faces_continuation);
  json["continuation_ratio_same_cell"] = optionalJson(e.continuation_ratio_same_cell);
  auto partJson = [](const ContinuationPart& part) {
    Json result;
    result["pairs"] = part.pairs;
    result["ratio"] = optionalJson(part.ratio);
    result["excess_share"] = optionalJson(part.excess_share);
    return result;
  };
  if (tiled) {
    Json& crossings = json["continuation_by_crossing"];
    for (size_t k = 0; k < kSeamCrossingCount; ++k)
      crossings[std::string(seamCrossingName(SeamCrossing(k)))] =
          partJson(e.continuation_by_crossing[k]);
    Json& sides = json["continuation_by_side"];
    for (size_t k = 0; k < kThinPartSideCount; ++k)
      sides[std::string(thinPartSideName(ThinPartSide(k)))] = partJson(e.continuation_by_side[k]);
  } else {
    json["continuation_by_crossing"] = nullptr;
    json["continuation_by_side"] = nullptr;
  }
  distortionJson(json, e.distortion);
  json["fallback_area_fraction"] = optionalJson(e.fallback_area_fraction);
  json["rectangular_area_fraction"] = optionalJson(e.rectangular_area_fraction);
  json["nearest_area_fraction"] = optionalJson(e.nearest_area_fraction);
  json["thin_part_blend_area_fraction"] = optionalJson(e.thin_part_blend_area_fraction);
  json["thin_part_triangle_area_fraction"] = optionalJson(e.thin_part_triangle_area_fraction);
  auto distortionPart = [&](const char* key, const std::optional<DistortionStats>& part) {
    if (part) {
      distortionJson(json[key], part);
    } else {
      json[key] = nullptr;
    }
  };
  distortionPart("distortion_thin_part_triangles", e.distortion_thin_part_triangles);
  distortionPart("distortion_other_triangles", e.distortion_other_triangles);
  const PairStats& p = e.pairs;
  Json& pairs = json["pairs"];
  pairs["walked"] = p.walked;
  pairs["dropped_boundary"] = p.dropped_boundary;
  pairs["unmapped"] = p.unmapped;
  pairs["measured"] = p.measured;
  pairs["different_faces"] = tiled ? Json(p.different_faces) : Json(nullptr);
  pairs["same_face"] = tiled ? Json(p.same_face) : Json(nullptr);
  pairs["different_faces_off_corners"] =
      tiled ? Json(p.different_faces_off_corners) : Json(nullptr);
  pairs["different_cells"] = tiled ? Json(p.different_cells) : Json(nullptr);
  pairs["same_cell"] = tiled ? Json(p.same_cell) : Json(nullptr);
  pairs["continuation_skipped"] = tiled ? Json(p.continuation_skipped) : Json(nullptr);
  Json& means = json["mean_difference"];
  means["all"] = p.mean_difference;
  means["different_faces"] =
      tiled && p.different_faces ? Json(p.mean_difference_different_faces) : Json(nullptr);
  means["same_face"] = tiled && p.same_face ? Json(p.mean_difference_same_face) : Json(nullptr);
  means["different_faces_off_corners"] = tiled && p.different_faces_off_corners
                                             ? Json(p.mean_difference_different_faces_off_corners)
                                             : Json(nullptr);
  means["different_cells"] =
      tiled && p.different_cells ? Json(p.mean_difference_different_cells) : Json(nullptr);
  means["same_cell"] = tiled && p.same_cell ? Json(p.mean_difference_same_cell) : Json(nullptr);
}

}  // namespace

std::string evaluationJson(const Evaluation& e) {
  const bool tiled = e.shader != EvaluationShader::Triplanar;
  Json json;
  json["shader"] = std::string(evaluationShaderName(e.shader));
  json["samples"] = e.samples;
  json["walk_length"] = e.walk_length;
  json["positions"] = e.optimized ? "optimized" : "raw";
  measuresJson(json, e, tiled);
  json["distinct_tiles_per_face"] = optionalJson(e.distinct_tiles_per_face);
  json["tiles"] = tiled ? Json(e.tiles) : Json(nullptr);
  json["faces"] = e.faces;
  if (e.raw) {
    measuresJson(json["raw"], *e.raw, tiled);
  } else {
    json["raw"] = nullptr;
  }
  Json& timings = json["timings_ms"];
  for (const char* key : {"tables", "naive_tiles", "sampling", "measures", "total"}) {
    const auto found = e.timings_ms.find(key);
    if (found != e.timings_ms.end()) timings[key] = found->second;
  }
  return json.dump(2) + "\n";
}

}  // namespace polytile
