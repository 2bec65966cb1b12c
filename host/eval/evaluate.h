#pragma once
// The measures of DESIGN §5, computed on the CPU from the reference mapper: coverage, seam
// ratios (tile edges, cell faces), distortion of surface -> tile texels, fallback area and
// repetition, for our tiles, the naive-tile ablation and the triplanar baseline (§6).
// Definitions in detail: docs/stats.md ("polytile eval").
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"

namespace polytile {

enum class EvaluationShader {
  Polytile,   // the asset's tiles through the polycell mapping
  Triplanar,  // three axis projections of the texture blended by |n|^4 (the renderer's twin)
  Naive,      // the asset's polycube with naive tiles (EdgeColouringOptions::naive): seams
};

std::string_view evaluationShaderName(EvaluationShader shader);  // "polytile", "triplanar", "naive"
// Throws polytile::Error listing the accepted names for anything else.
EvaluationShader parseEvaluationShader(std::string_view name);

inline constexpr size_t kMaxEvaluationSamples = size_t(100) * 1000 * 1000;

// Which per-vertex attribute the tiled shaders map (the runtime's _POLYTILE_POS): the asset's
// optimized polycube coordinates (PolytileAsset::polycube_positions) or the raw positions.
enum class EvaluationPositions {
  Auto,       // optimized when the asset has them, raw otherwise
  Raw,        // raw positions
  Optimized,  // the asset's positions; an error when it has none
};
std::string_view evaluationPositionsName(EvaluationPositions positions);  // "auto", "raw", ...
// Throws polytile::Error listing the accepted names for anything else.
EvaluationPositions parseEvaluationPositions(std::string_view name);

struct EvaluationOptions {
  EvaluationShader shader = EvaluationShader::Polytile;
  size_t samples = 1000000;  // surface samples M, in [1, kMaxEvaluationSamples]
  uint64_t seed = 1;         // samples and walk directions; same seed, same numbers
  int threads = 0;           // worker threads; 0 = std::thread::hardware_concurrency. The
                             // results do not depend on it.
  double texture_scale = 0;  // triplanar: object units per texture repeat; 0 = 1/8 of the
                             // bounding box diagonal (RenderOptions' default)
  // Polytile and naive: the attribute mapped. Triplanar always projects raw positions.
  EvaluationPositions positions = EvaluationPositions::Auto;
};

// Distortion of the map surface -> stored tile texels over the mapped samples (area-weighted:
// the samples are uniform by area). Percentiles are nearest-rank.
struct DistortionStats {
  double anisotropy_mean = 0;  // over samples with sigma2 > 0
  // The same mean with each sample's anisotropy capped at kAnisotropyCap: the mean without its
  // near-singular tail. Where the rendered map nearly folds, sigma1 / sigma2 grows without bound
  // over a vanishing area, and a few samples of 10^5 there can move the mean by a few hundredths
  // from one sample set to the next; the capped mean holds still.
  double anisotropy_capped_mean = 0;
  // nullopt when the percentile falls on samples with sigma2 = 0 (infinite anisotropy).
  std::optional<double> anisotropy_p95, anisotropy_p99;
  double area_scale_p05 = 0, area_scale_p95 = 0;
  double compressed_area_fraction = 0;  // area scale < kCompressedAreaScale
  double singular_area_fraction = 0;    // sigma2 = 0 (a fallback's squeezed axis)
};
inline constexpr double kCompressedAreaScale = 0.25;
inline constexpr double kAnisotropyCap = 10.0;

// Image-distance bins of the matched seam ratios: kSeamDistanceBinsPerOctave per doubling,
// from 2^kSeamDistanceMinOctave texels up (distances outside go to the end bins); a bin with
// fewer than kSeamMinReferencePairs reference pairs borrows the nearest bin that has them.
inline constexpr int kSeamDistanceBinsPerOctave = 4;
inline constexpr int kSeamDistanceMinOctave = -8;
inline constexpr int kSeamDistanceBins = 4 * 16;
inline constexpr uint64_t kSeamMinReferencePairs = 16;

// Walked pairs (p, p') and their colour differences |colour(p) - colour(p')|: Euclidean
// length of the linear-light RGB difference. "Different faces": the two mapped points lie on
// different polycube surface faces (a tile edge was crossed; faces with the same stored tile
// count as different). "Different cells": among pairs on the same face, the mapper read
// different lattice-vertex records (PolycellPoint::cell) — so tile edges, which run through
// cell centres, do not mix into the cell-face measure.
struct PairStats {
  uint64_t walked = 0;            // samples whose walk was tried (= samples)
  uint64_t dropped_boundary = 0;  // left through a boundary / non-manifold edge or a degenerate
                                  // triangle
  uint64_t unmapped = 0;          // p or p' unmapped (not measured)
  uint64_t measured = 0;          // pairs with both colours
  uint64_t different_faces = 0, same_face = 0;
  uint64_t different_faces_off_corners = 0;     // both points >= G texels from every face corner
  uint64_t different_cells = 0, same_cell = 0;  // of the same-face pairs
  uint64_t continuation_skipped = 0;            // measured pairs without a seamless prediction
  double mean_difference = 0;                   // over all measured pairs
  double mean_difference_different_faces = 0, mean_difference_same_face = 0;
  double mean_difference_different_faces_off_corners = 0;
  double mean_difference_different_cells = 0, mean_difference_same_cell = 0;
};

// How the two faces of a pair across a tile edge meet on the polycube. Along an edge they
// share, the pair is at a corner when either point lies within G texels (Chebyshev, face
// coordinates) of a face corner, else the faces lie in one plane or bend convexly or
// concavely; faces meeting only at a polycube vertex, or nowhere (the map jumps), are the
// last two.
enum class SeamCrossing { Coplanar, Convex, Concave, Corner, Vertex, Apart };
inline constexpr size_t kSeamCrossingCount = 6;
std::string_view seamCrossingName(SeamCrossing crossing);

struct ContinuationPart {
  uint64_t pairs = 0;
  std::optional<double> ratio;  // observed / predicted differences
  // The part's share of the excess of all tile-edge pairs, sum (observed - predicted) over
  // the part / over all; nullopt when the whole has no excess.
  std::optional<double> excess_share;
};

// Pairs across tile edges by the side of a thin part they map to: `own` when both ends'
// mappings that weigh more go through their own cell, `other` when an end's goes through the
// cell across (PolycellPoint::other_side: a side of a part thinner than a cube, ThinPartBlend).
enum class ThinPartSide { Own, Other };
inline constexpr size_t kThinPartSideCount = 2;
std::string_view thinPartSideName(ThinPartSide side);

// The measures that depend on the mapped attribute (one set per positions used).
struct EvaluationMeasures {
  // Fraction of samples mapped (fallbacks included). Triplanar colours everything: 1.
  double coverage = 0;
  // Fractions of samples mapped through a rectangular cell / the nearest-cell last resort;
  // nullopt for triplanar.
  std::optional<double> fallback_area_fraction, rectangular_area_fraction, nearest_area_fraction;
  // Fraction of samples whose colour mixes a thin part's two mappings (ThinPartBlend weight
  // strictly between 0 and 1); nullopt for triplanar.
  std::optional<double> thin_part_blend_area_fraction;
  PairStats pairs;
  // mean difference over different faces (cells) / over the same face (cell); nullopt for
  // triplanar or when a group is empty or its mean is 0.
  std::optional<double> seam_ratio_tile_edges, seam_ratio_cell_faces;
  // Diagnostics that split the tile-edge ratio into its causes: the same ratio without pairs
  // near face corners (where several tiles' diamonds meet), and the ratio of mean
  // |colour difference| per texel of distance between the two images on the polycube
  // (cancels the map's stretch, which the plain ratio sees where it concentrates at edges).
  std::optional<double> seam_ratio_tile_edges_off_corners, seam_ratio_tile_edges_per_texel;
  // The seam ratios with a denominator matched in image distance: each pair across a tile edge
  // (cell face) is compared with the mean difference of same-face (same-cell) pairs whose
  // images lie as far apart on the polycube (kSeamDistanceBinsPerOctave bins a doubling of
  // texels). A walk of fixed length on the mesh covers more texels where the map stretches,
  // and the map stretches most across polycube edges; this ratio sees a colour jump there, not
  // the stretch, but still what the tiles show along those lines (see below).
  std::optional<double> seam_ratio_tile_edges_matched, seam_ratio_cell_faces_matched;
  // The seam ratios against the seamless prediction, on the same pairs: the observed
  // difference of a pair across a tile edge (cell face) over the difference each end's own tile
  // predicts, continued along the step to first order (through its gutter, which holds the
  // continuation of its edge diamonds; pairs whose prediction leaves the gutter are skipped).
  // It compares each pair with itself, so neither the map's stretch nor what the tiles show
  // along particular lines (tile edges and cell faces run along the few samples' own centre
  // lines) moves it: continuous => 1. continuation_ratio_same_cell is the same ratio for pairs
  // within one cell, where the map is smooth: how close to 1 the first-order prediction is.
  std::optional<double> seam_ratio_tile_edges_continuation, seam_ratio_cell_faces_continuation;
  std::optional<double> continuation_ratio_same_cell;
  // seam_ratio_tile_edges_continuation split by how the two faces meet (SeamCrossing), where
  // seams come from: pairs (with a prediction) and their ratio, nullopt without pairs.
  std::array<ContinuationPart, kSeamCrossingCount> continuation_by_crossing{};
  // The same ratio split by ThinPartSide.
  std::array<ContinuationPart, kThinPartSideCount> continuation_by_side{};
  std::optional<DistortionStats> distortion;  // nullopt for triplanar
  // The distortion split by the triangles the samples lie on: those the renderer draws with the
  // thin-part blend (thinPartTriangles of the mapped attribute, TriangleCase::ThinPart: next to
  // a part thinner than a cube, whose two sides share its cells, or, conservatively, with
  // corner normals more than 90 degrees apart) and the others, with the former's fraction of
  // the mapped samples. No polycube is thinner than a cube, so about such a part the map takes
  // the part's rim around a thicker slab; the split tells that stretch from the rest of the
  // map's. nullopt for triplanar, and a part's stats where it has no mapped sample.
  std::optional<double> thin_part_triangle_area_fraction;
  std::optional<DistortionStats> distortion_thin_part_triangles, distortion_other_triangles;
};

// The measures of the positions used (the base), and with optimized positions also those of
// the raw positions on the same samples and the same walks (`raw`).
struct Evaluation : EvaluationMeasures {
  EvaluationShader shader = EvaluationShader::Polytile;
  uint64_t samples = 0;
  double walk_length = 0;                 // epsilon = 0.5 * s / T, object units
  bool optimized = false;                 // the base measures mapped the asset's polycube_positions
  std::optional<EvaluationMeasures> raw;  // when `optimized`
  std::optional<double> distinct_tiles_per_face;  // nullopt for triplanar
  uint32_t tiles = 0, faces = 0;                  // stored tiles (naive: its own), surface faces
  std::map<std::string, double> timings_ms;       // tables, naive_tiles, sampling, measures, total
};

// Evaluates one shader on `mesh` with `asset`, sampling the mesh the asset maps (assetMesh:
// the mesh or its subdivision, the same surface). `texture` is the sample image the asset was
// built from; triplanar and naive need it (naive rebuilds its tiles from the asset's build
// parameters), polytile ignores it. Throws polytile::Error when the mesh is not the asset's
// (fingerprint), a needed texture is missing, the sample count is out of range, the naive
// tiles cannot be built, or Optimized positions are asked of an asset without them (or with
// another count than the mesh's vertices). Deterministic for options.seed, whatever
// options.threads.
Evaluation evaluate(const Mesh& mesh, const PolytileAsset& asset, const Image* texture,
                    const EvaluationOptions& options = {});

// The stats JSON of `polytile eval` (keys: docs/stats.md); inapplicable measures are null.
std::string evaluationJson(const Evaluation& evaluation);

// Straight-line walks on a triangle mesh's surface, unfolded across edges (a discrete geodesic
// as long as no vertex is hit). Holds a pointer to `mesh`, which must outlive it.
class SurfaceWalker {
 public:
  // Links each triangle edge to the one other triangle sharing its two vertices (by index);
  // edges with one or more than two triangles are boundaries.
  explicit SurfaceWalker(const Mesh& mesh);

  struct End {
    glm::dvec3 position{0.0};
    uint32_t triangle = 0;
    glm::dvec3 barycentric{0.0};  // weights of the triangle's three vertices
    uint32_t crossings = 0;       // mesh edges crossed
  };
  // Walks `length` from the point with weights `barycentric` (three, summing to 1) in
  // `triangle`, starting along `direction` (projected onto the triangle's plane; must not be
  // normal to it). Inside a triangle the path is straight; at an edge it continues in the
  // neighbour, keeping its angle to the edge. nullopt when it leaves through a boundary edge,
  // meets a zero-area triangle, or crosses more than kMaxCrossings edges.
  std::optional<End> walk(uint32_t triangle, glm::dvec3 barycentric, glm::dvec3 direction,
                          double length) const;

  static constexpr uint32_t kMaxCrossings = 256;

 private:
  static constexpr uint32_t kNoNeighbour = ~0u;
  const Mesh* mesh_;
  std::vector<uint32_t> neighbour_;  // per triangle * 3 + k (the edge opposite vertex k)
};

// Singular values of the map surface -> stored tile texels at a point: face_jacobian (d
// face_uv / d object position) restricted to the orthonormal tangent basis (u, v), times the
// tile size T (texels per face). area_scale = sigma1 * sigma2 / (T / s)^2, 1 for a face seen
// flat at its true size.
struct TexelDistortion {
  double sigma1 = 0, sigma2 = 0;  // sigma1 >= sigma2 >= 0
  double anisotropy = 0;          // sigma1 / sigma2; +infinity when sigma2 = 0
  double area_scale = 0;
};
TexelDistortion texelDistortion(const glm::dmat3x2& face_jacobian, const glm::dvec3& tangent_u,
                                const glm::dvec3& tangent_v, int tile_size, double cube_size);

// d attribute / d surface of a triangle: the images of its orthonormal tangent basis (u, v)
// under the linear map of its plane that takes its vertices p[k] to the attribute values a[k]
// (columns: the images of u and of v). With a = p it is (u, v) up to rounding; texelDistortion
// of face_jacobian(at the interpolated attribute) with these columns is the distortion of the
// map surface -> texels through the attribute. Zero for a triangle without area in (u, v).
glm::dmat2x3 attributeDifferential(const std::array<glm::dvec3, 3>& p,
                                   const std::array<glm::dvec3, 3>& a, const glm::dvec3& tangent_u,
                                   const glm::dvec3& tangent_v);

}  // namespace polytile
