// The evaluation measures (DESIGN §5): the surface walk and the texel Jacobian on hand-made
// cases with known answers, then coverage, seam ratios (ours against the naive ablation) and
// distortion on shared meshes, determinism across thread counts, and `polytile eval`.
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "asset/asset.h"
#include "core/error.h"
#include "eval/evaluate.h"
#include "io/mesh_io.h"
#include "mapping/polycell_map.h"
#include "mapping/polycube_coordinates.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

struct Built {
  Mesh mesh;
  Image texture;
  PolytileAsset asset;
};

Built build(Mesh mesh, const std::string& texture, int resolution, int tile_size, int gutter,
            bool guard_thin_sheets = true) {
  Built b;
  b.mesh = std::move(mesh);
  b.texture = loadImage(test::sharedAsset("textures/" + texture));
  BuildOptions options;
  options.polycube.grid.resolution = resolution;
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.tiles.tile_size = tile_size;
  options.tiles.gutter = gutter;
  options.tiles.synthesis.method = Synthesis::Quilt;
  options.polycube.polycube.guard_thin_sheets = guard_thin_sheets;
  const BuildReport report = runBuildPipeline(b.mesh, b.texture, options, nullptr);
  b.asset = makeAsset(b.mesh, report, options);
  return b;
}

const Built& sharedBuilt(const std::string& name, const std::string& texture) {
  static std::map<std::string, Built> cache;
  auto found = cache.find(name);
  if (found != cache.end()) return found->second;
  return cache.emplace(name, build(test::loadSharedMesh(name), texture, 32, 32, 8)).first->second;
}

// ---- the walk ----

// The unit square in z = 0, split along its diagonal (0,0)-(1,1).
Mesh flatSquare() {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

TEST(SurfaceWalk, CrossesTheDiagonalOfAFlatSquareInAStraightLine) {
  const Mesh mesh = flatSquare();
  const SurfaceWalker walker(mesh);
  // From (0.7, 0.2) in triangle 0, towards -x + y, across the diagonal into triangle 1.
  const glm::dvec3 start(0.7, 0.2, 0.0);
  // Weights of (0,0), (1,0), (1,1) for (x, y) = a(1,0) + b(1,1): b = y, a = x - y.
  const glm::dvec3 lambda(1.0 - 0.7, 0.7 - 0.2, 0.2);
  for (const double degrees : {100.0, 135.0, 170.0}) {
    const double angle = degrees * std::numbers::pi / 180.0;
    const glm::dvec3 direction(std::cos(angle), std::sin(angle), 0.0);
    const double length = 0.45;
    const auto end = walker.walk(0, lambda, direction, length);
    ASSERT_TRUE(end.has_value()) << degrees;
    EXPECT_EQ(end->triangle, 1u) << degrees;
    EXPECT_EQ(end->crossings, 1u) << degrees;
    EXPECT_NEAR(end->position.z, 0.0, 1e-15);
    EXPECT_NEAR(glm::length(end->position - start), length, 1e-12) << degrees;
    EXPECT_LT(glm::length(end->position - (start + length * direction)), 1e-12) << degrees;
    const glm::dvec3 rebuilt = end->barycentric.x * glm::dvec3(mesh.positions[0]) +
                               end->barycentric.y * glm::dvec3(mesh.positions[2]) +
                               end->barycentric.z * glm::dvec3(mesh.positions[3]);
    EXPECT_LT(glm::length(rebuilt - end->position), 1e-12);
  }
  // A direction given with a normal component is projected onto the plane first.
  const auto tilted = walker.walk(0, lambda, glm::dvec3(-1, 1, 5), 0.3);
  ASSERT_TRUE(tilted.has_value());
  EXPECT_NEAR(tilted->position.z, 0.0, 1e-15);
  EXPECT_NEAR(glm::length(tilted->position - start), 0.3, 1e-12);
  // Short walks stay in their triangle; walks off the square's border are dropped.
  const auto inside = walker.walk(0, lambda, glm::dvec3(1, 0, 0), 0.1);
  ASSERT_TRUE(inside.has_value());
  EXPECT_EQ(inside->triangle, 0u);
  EXPECT_EQ(inside->crossings, 0u);
  EXPECT_FALSE(walker.walk(0, lambda, glm::dvec3(1, 0, 0), 0.5).has_value());
  EXPECT_FALSE(walker.walk(0, lambda, glm::dvec3(0, -1, 0), 0.25).has_value());
}

TEST(SurfaceWalk, UnfoldsAcrossAFold) {
  // Two unit squares meeting at a right angle along the x axis: z = 0 (y in [0, 1]) and
  // y = 0 (z in [0, 1]); a walk from (0.5, 0.5, 0) straight towards -y reaches the fold after
  // 0.5 and continues up +z for the rest of its length.
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {1, 0, 1}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 3, 2}, {0, 1, 4}, {0, 4, 5}};
  const SurfaceWalker walker(mesh);
  // (0.6, 0.3, 0) in triangle 0: weights of (0,0,0), (1,1,0), (1,0,0).
  const glm::dvec3 lambda(0.4, 0.3, 0.3);
  const auto end = walker.walk(0, lambda, glm::dvec3(0, -1, 0), 0.5);
  ASSERT_TRUE(end.has_value());
  EXPECT_LT(glm::length(end->position - glm::dvec3(0.6, 0.0, 0.2)), 1e-12);
  // At 45 degrees to the fold the angle to the edge is kept after unfolding (and the path
  // crosses the second square's diagonal too).
  const auto oblique = walker.walk(0, lambda, glm::dvec3(-1, -1, 0), 0.5 * std::sqrt(2.0));
  ASSERT_TRUE(oblique.has_value());
  EXPECT_EQ(oblique->crossings, 2u);
  EXPECT_LT(glm::length(oblique->position - glm::dvec3(0.1, 0.0, 0.2)), 1e-12);
}

// ---- the Jacobian ----

TEST(TexelDistortion, SingularValuesOfKnownMaps) {
  const glm::dvec3 x(1, 0, 0), y(0, 1, 0);
  const int t = 32;
  const double s = 0.5;
  // The identity of a face seen flat: d face_uv / d p = 1 / s on each axis.
  glm::dmat3x2 flat(0.0);
  flat[0][0] = 1 / s;
  flat[1][1] = 1 / s;
  TexelDistortion d = texelDistortion(flat, x, y, t, s);
  EXPECT_NEAR(d.sigma1, t / s, 1e-9);
  EXPECT_NEAR(d.anisotropy, 1.0, 1e-12);
  EXPECT_NEAR(d.area_scale, 1.0, 1e-12);
  // The same in a rotated tangent basis, and with the face axes swapped.
  const double c = std::cos(0.3), sn = std::sin(0.3);
  d = texelDistortion(flat, glm::dvec3(c, sn, 0), glm::dvec3(-sn, c, 0), t, s);
  EXPECT_NEAR(d.anisotropy, 1.0, 1e-12);
  EXPECT_NEAR(d.area_scale, 1.0, 1e-12);
  // Stretched 3x along u, halved along v, then sheared into a rotated frame.
  glm::dmat3x2 stretched(0.0);
  stretched[0] = glm::dvec2(3 * c, 3 * sn) / s;
  stretched[1] = glm::dvec2(-0.5 * sn, 0.5 * c) / s;
  d = texelDistortion(stretched, x, y, t, s);
  EXPECT_NEAR(d.sigma1, 3 * t / s, 1e-9);
  EXPECT_NEAR(d.sigma2, 0.5 * t / s, 1e-9);
  EXPECT_NEAR(d.anisotropy, 6.0, 1e-12);
  EXPECT_NEAR(d.area_scale, 1.5, 1e-12);
  // A squeezed axis: rank 1.
  glm::dmat3x2 squeezed(0.0);
  squeezed[0][0] = 1 / s;
  d = texelDistortion(squeezed, x, y, t, s);
  EXPECT_EQ(d.sigma2, 0.0);
  EXPECT_TRUE(std::isinf(d.anisotropy));
  EXPECT_EQ(d.area_scale, 0.0);
}

// d attribute / d surface: the images of the tangent basis under the triangle's linear map.
TEST(TexelDistortion, AttributeDifferentialOfLinearMaps) {
  const std::array<glm::dvec3, 3> p = {glm::dvec3(0.1, 0.2, 0.3), glm::dvec3(1.3, 0.4, -0.2),
                                       glm::dvec3(0.4, 1.1, 0.5)};
  const glm::dvec3 n = glm::normalize(glm::cross(p[1] - p[0], p[2] - p[0]));
  const glm::dvec3 u = glm::normalize(p[1] - p[0]), v = glm::cross(n, u);
  // The raw positions: the tangent basis itself.
  glm::dmat2x3 d = attributeDifferential(p, p, u, v);
  EXPECT_LT(glm::length(d[0] - u), 1e-12);
  EXPECT_LT(glm::length(d[1] - v), 1e-12);
  // An affine map a = M p + c: (M u, M v); the translation drops out.
  const glm::dmat3 m(glm::dvec3(2.0, 0.1, -0.3), glm::dvec3(0.2, 0.5, 0.4),
                     glm::dvec3(-1.0, 0.3, 1.5));
  const glm::dvec3 c(5.0, -2.0, 0.25);
  const std::array<glm::dvec3, 3> a = {m * p[0] + c, m * p[1] + c, m * p[2] + c};
  d = attributeDifferential(p, a, u, v);
  EXPECT_LT(glm::length(d[0] - m * u), 1e-12);
  EXPECT_LT(glm::length(d[1] - m * v), 1e-12);
  // Through a face Jacobian: the chain rule. The flat face map of the Jacobian test, after the
  // attribute halves one tangent direction: anisotropy 2, area scale 1/2 in units of the face.
  const std::array<glm::dvec3, 3> flat = {glm::dvec3(0, 0, 0), glm::dvec3(1, 0, 0),
                                          glm::dvec3(0, 1, 0)};
  const std::array<glm::dvec3, 3> squeezed = {glm::dvec3(0, 0, 0), glm::dvec3(1, 0, 0),
                                              glm::dvec3(0, 0.5, 0)};
  d = attributeDifferential(flat, squeezed, {1, 0, 0}, {0, 1, 0});
  glm::dmat3x2 face(0.0);
  face[0][0] = face[1][1] = 2.0;  // s = 0.5
  const TexelDistortion t = texelDistortion(face, d[0], d[1], 32, 0.5);
  EXPECT_NEAR(t.anisotropy, 2.0, 1e-12);
  EXPECT_NEAR(t.area_scale, 0.5, 1e-12);
  // A degenerate triangle maps nothing.
  const std::array<glm::dvec3, 3> line = {p[0], p[1], 0.5 * (p[0] + p[1])};
  d = attributeDifferential(line, a, u, v);
  EXPECT_EQ(d[0], glm::dvec3(0.0));
  EXPECT_EQ(d[1], glm::dvec3(0.0));
}

// A box with its faces on grid planes (longest side 1 at resolution 32: s = 1/32, and 0.75
// and 0.5 are whole cubes), built once.
const Built& gridBox() {
  static const Built box =
      build(test::axisAlignedBox({0, 0, 0}, {1, 0.75f, 0.5f}), "gimp-walnut.png", 32, 32, 8);
  return box;
}

// Every cell of the grid box is flat (4b) or an edge or corner whose projection centre lies
// on the model, so the map is the identity on every face: anisotropy and area scale 1.
TEST(Evaluate, AxisAlignedBoxIsUndistorted) {
  const Built& b = gridBox();
  EvaluationOptions options;
  options.samples = 100000;
  const Evaluation e = evaluate(b.mesh, b.asset, &b.texture, options);
  EXPECT_EQ(e.coverage, 1.0);
  ASSERT_TRUE(e.fallback_area_fraction.has_value());
  EXPECT_EQ(*e.fallback_area_fraction, 0.0);
  ASSERT_TRUE(e.distortion.has_value());
  const DistortionStats& d = *e.distortion;
  EXPECT_NEAR(d.anisotropy_mean, 1.0, 1e-6);
  EXPECT_NEAR(d.anisotropy_capped_mean, 1.0, 1e-6);
  ASSERT_TRUE(d.anisotropy_p99.has_value());
  EXPECT_NEAR(*d.anisotropy_p99, 1.0, 1e-6);
  EXPECT_NEAR(d.area_scale_p05, 1.0, 1e-6);
  EXPECT_NEAR(d.area_scale_p95, 1.0, 1e-6);
  EXPECT_EQ(d.compressed_area_fraction, 0.0);
  EXPECT_EQ(d.singular_area_fraction, 0.0);
  // The box's corner normals (shared by three faces) lie 109 degrees apart on every triangle, so
  // the renderer draws them all with the thin-part blend: every sample is on such a triangle.
  ASSERT_TRUE(e.thin_part_triangle_area_fraction && e.distortion_thin_part_triangles);
  EXPECT_EQ(*e.thin_part_triangle_area_fraction, 1.0);
  EXPECT_FALSE(e.distortion_other_triangles.has_value());
  EXPECT_EQ(e.distortion_thin_part_triangles->anisotropy_mean, d.anisotropy_mean);
  EXPECT_EQ(e.distortion_thin_part_triangles->anisotropy_p95, d.anisotropy_p95);
  EXPECT_EQ(e.pairs.dropped_boundary, 0u);  // closed
  // With the identity map the tiles alone decide: away from the corners, pairs across tile
  // edges differ no more than pairs within a tile, and against each pair's seamless
  // prediction the tile edges stay within the goal corners included (the texels along an edge
  // are its diamond into the corner squares); cell faces, where only the map could break,
  // match their prediction.
  ASSERT_TRUE(e.seam_ratio_tile_edges && e.seam_ratio_tile_edges_off_corners);
  ASSERT_TRUE(e.seam_ratio_tile_edges_continuation && e.seam_ratio_cell_faces_continuation &&
              e.continuation_ratio_same_cell);
  std::printf(
      "box: seam ratio tile edges %.4f, off corners %.4f, per texel %.4f, cell faces %.4f; "
      "against the seamless prediction: tile edges %.4f, cell faces %.4f, same cell %.4f\n",
      *e.seam_ratio_tile_edges, *e.seam_ratio_tile_edges_off_corners,
      e.seam_ratio_tile_edges_per_texel.value_or(-1), e.seam_ratio_cell_faces.value_or(-1),
      *e.seam_ratio_tile_edges_continuation, *e.seam_ratio_cell_faces_continuation,
      *e.continuation_ratio_same_cell);
  EXPECT_LE(*e.seam_ratio_tile_edges_off_corners, 1.10);
  EXPECT_LE(*e.seam_ratio_tile_edges_continuation, 1.10);
  EXPECT_NEAR(*e.seam_ratio_cell_faces_continuation, 1.0, 0.01);
  EXPECT_NEAR(*e.continuation_ratio_same_cell, 1.0, 0.01);
}

// The naive ablation's tiles meet at random: its seam ratios reach this, each crossing's too.
constexpr double kMinNaiveSeamRatio = 1.5;

// The tile-edge continuation split by how the faces meet: the grid box has flat and convex
// crossings only, and its identity map no jumps; with its own tiles every part matches its
// seamless prediction away from the corners, and with the naive ablation's the same parts see
// the seams.
TEST(Evaluate, CrossingsSplitTheTileEdgeContinuation) {
  const Built& b = gridBox();
  EvaluationOptions options;
  options.samples = 100000;
  const Evaluation ours = evaluate(b.mesh, b.asset, &b.texture, options);
  options.shader = EvaluationShader::Naive;
  const Evaluation naive = evaluate(b.mesh, b.asset, &b.texture, options);
  auto part = [](const Evaluation& e, SeamCrossing crossing) {
    return e.continuation_by_crossing[size_t(crossing)];
  };
  uint64_t pairs = 0;
  for (const ContinuationPart& p : ours.continuation_by_crossing) pairs += p.pairs;
  EXPECT_GT(pairs, 0u);
  EXPECT_LE(pairs, ours.pairs.different_faces);
  EXPECT_GE(pairs + ours.pairs.continuation_skipped, ours.pairs.different_faces);
  EXPECT_EQ(part(ours, SeamCrossing::Concave).pairs, 0u);
  EXPECT_EQ(part(ours, SeamCrossing::Apart).pairs, 0u);
  for (SeamCrossing crossing : {SeamCrossing::Coplanar, SeamCrossing::Convex}) {
    const ContinuationPart mine = part(ours, crossing), theirs = part(naive, crossing);
    ASSERT_TRUE(mine.ratio && theirs.ratio) << seamCrossingName(crossing);
    std::printf("box %s: %llu pairs, continuation %.4f (naive %.4f)\n",
                std::string(seamCrossingName(crossing)).c_str(), (unsigned long long)mine.pairs,
                *mine.ratio, *theirs.ratio);
    EXPECT_NEAR(*mine.ratio, 1.0, 0.02) << seamCrossingName(crossing);
    EXPECT_GE(*theirs.ratio, kMinNaiveSeamRatio) << seamCrossingName(crossing);
  }
  // No part of the box is thinner than a cube: no pair takes the other side.
  EXPECT_EQ(ours.continuation_by_side[size_t(ThinPartSide::Other)].pairs, 0u);
  EXPECT_EQ(ours.continuation_by_side[size_t(ThinPartSide::Own)].pairs, pairs);
}

// The cow at 32 (T 64, crinkle paper), built once.
const Built& cow32() {
  static const Built cow = build(test::loadSharedMesh("cow"), "gimp-crinklepaper.png", 32, 64, 8);
  return cow;
}

// The cow at 32: its ears and legs are thinner than a cube, so their two sides share cells and
// the side facing away maps through the cells across. Blended there rather than switched
// (ThinPartBlend), the texture stays within the seam goal; the pairs through the cells across
// are few and still above the rest (where the found face changes inside the blend's band).
TEST(Evaluate, ThinPartBlendKeepsTheCowWithinTheSeamGoal) {
  const Built& b = cow32();
  EvaluationOptions options;
  options.samples = 100000;
  const Evaluation e = evaluate(b.mesh, b.asset, &b.texture, options);
  const ContinuationPart own = e.continuation_by_side[size_t(ThinPartSide::Own)];
  const ContinuationPart other = e.continuation_by_side[size_t(ThinPartSide::Other)];
  uint64_t pairs = 0;
  for (const ContinuationPart& p : e.continuation_by_crossing) pairs += p.pairs;
  EXPECT_EQ(own.pairs + other.pairs, pairs);
  ASSERT_TRUE(e.seam_ratio_tile_edges_continuation && e.thin_part_blend_area_fraction);
  ASSERT_TRUE(own.ratio && other.ratio && own.excess_share && other.excess_share);
  std::printf(
      "cow 32: tile edges %.4f; own side %llu pairs, %.4f; other side %llu pairs, %.3f (%.0f%% "
      "of the excess); blended area %.4f\n",
      *e.seam_ratio_tile_edges_continuation, (unsigned long long)own.pairs, *own.ratio,
      (unsigned long long)other.pairs, *other.ratio, 100.0 * *other.excess_share,
      *e.thin_part_blend_area_fraction);
  EXPECT_LE(*e.seam_ratio_tile_edges_continuation, 1.10);
  EXPECT_NEAR(*own.excess_share + *other.excess_share, 1.0, 1e-9);
  EXPECT_GT(other.pairs, 0u) << "no pair maps through the cells across: no thin part seen";
  EXPECT_LT(other.pairs, pairs / 20);
  EXPECT_GT(*e.thin_part_blend_area_fraction, 0.0);
  EXPECT_LT(*e.thin_part_blend_area_fraction, 0.05);
}

// Where the face found faces away from the normal, the cell across maps the point mirrored into
// it through their shared cell face. Clamped onto that face instead, the point could not move
// along the face's axis, and where the face across lies in another axis (the rim of a part
// thinner than a cube) its tile coordinates then change along one direction only: a singular
// mapping (the cow at 32, clamped: 0.17% of the area with the optimized positions, 0.38% with
// the raw ones).
TEST(Evaluate, ThinPartsMapThroughTheCellAcrossWithoutSingularities) {
  const Built& b = cow32();
  EvaluationOptions options;
  options.samples = 200000;
  const Evaluation e = evaluate(b.mesh, b.asset, &b.texture, options);
  ASSERT_TRUE(e.optimized && e.raw && e.distortion && e.raw->distortion &&
              e.thin_part_blend_area_fraction);
  std::printf("cow 32: singular area %.5f optimized, %.5f raw; blended area %.4f\n",
              e.distortion->singular_area_fraction, e.raw->distortion->singular_area_fraction,
              *e.thin_part_blend_area_fraction);
  EXPECT_GT(*e.thin_part_blend_area_fraction, 0.0) << "no thin part seen";
  EXPECT_EQ(e.distortion->singular_area_fraction, 0.0);
  EXPECT_EQ(e.raw->distortion->singular_area_fraction, 0.0);
}

// A sheet a third of a cube thick, slanted through the grid at 32 cubes (ThinSlantedSheetStays
// OneSurface in test_polycube.cpp): guarded, its polycube is one slab and the texture keeps
// within the thin meshes' seam goal at a low distortion; the lace the correction makes
// unguarded shows seams and stretch (measured with 10^5 samples, crinkle paper: seam ratio 1.12,
// continuation 1.06, anisotropy mean 1.36, p95 1.82 against 2.00, 1.69, 3.55 and 5.98).
TEST(Evaluate, ThinSlantedSheetMapsWithoutSeams) {
  const Mesh plate = test::tiltedPlate(0.3f / 32.0f, 48, 20.0f, 10.0f);
  EvaluationOptions options;
  options.samples = 100000;
  const Built guarded = build(plate, "gimp-crinklepaper.png", 32, 64, 8);
  const Evaluation e = evaluate(guarded.mesh, guarded.asset, &guarded.texture, options);
  const Built lace = build(plate, "gimp-crinklepaper.png", 32, 64, 8, false);
  const Evaluation l = evaluate(lace.mesh, lace.asset, &lace.texture, options);
  ASSERT_TRUE(e.seam_ratio_tile_edges && e.seam_ratio_tile_edges_continuation && e.distortion);
  ASSERT_TRUE(l.seam_ratio_tile_edges && l.seam_ratio_tile_edges_continuation && l.distortion);
  std::printf(
      "slanted sheet at 32: seam ratio %.3f (continuation %.3f), anisotropy mean %.3f (capped "
      "%.3f), p95 %.3f, compressed %.5f; unguarded %.3f (%.3f), %.3f (%.3f), %.3f, %.5f\n",
      *e.seam_ratio_tile_edges, *e.seam_ratio_tile_edges_continuation,
      e.distortion->anisotropy_mean, e.distortion->anisotropy_capped_mean,
      e.distortion->anisotropy_p95.value_or(-1), e.distortion->compressed_area_fraction,
      *l.seam_ratio_tile_edges, *l.seam_ratio_tile_edges_continuation,
      l.distortion->anisotropy_mean, l.distortion->anisotropy_capped_mean,
      l.distortion->anisotropy_p95.value_or(-1), l.distortion->compressed_area_fraction);
  EXPECT_EQ(e.coverage, 1.0);
  EXPECT_LE(*e.seam_ratio_tile_edges_continuation, 1.25);  // the thin meshes' goal
  EXPECT_LT(e.distortion->anisotropy_capped_mean, 1.5);
  EXPECT_LT(*e.distortion->anisotropy_p95, 2.0);
  // The same measures see the lace.
  EXPECT_GT(l.distortion->anisotropy_capped_mean, e.distortion->anisotropy_capped_mean + 0.3);
  EXPECT_GT(*l.seam_ratio_tile_edges, *e.seam_ratio_tile_edges + 0.2);
}

// The distortion split at the cow's thin parts (ears, horns, legs and tail at 32): the two sets
// of triangles make up the whole, and the thin parts' are where the map stretches (measured
// with 10^5 samples: 19% of the area, anisotropy mean 2.6 there against 1.30 elsewhere).
TEST(Evaluate, DistortionSplitsAtThinParts) {
  const Built& b = cow32();
  EvaluationOptions options;
  options.samples = 100000;
  const Evaluation e = evaluate(b.mesh, b.asset, &b.texture, options);
  ASSERT_TRUE(e.raw);
  for (const EvaluationMeasures* m : {static_cast<const EvaluationMeasures*>(&e), &*e.raw}) {
    ASSERT_TRUE(m->distortion && m->thin_part_triangle_area_fraction &&
                m->distortion_thin_part_triangles && m->distortion_other_triangles);
    const DistortionStats &all = *m->distortion, &thin = *m->distortion_thin_part_triangles,
                          &elsewhere = *m->distortion_other_triangles;
    const double f = *m->thin_part_triangle_area_fraction;
    std::printf(
        "cow 32 %s: thin parts %.3f of the area, anisotropy mean %.3f (capped %.3f) there, "
        "%.3f (%.3f) elsewhere, %.3f (%.3f) in all\n",
        m == &e ? "optimized" : "raw", f, thin.anisotropy_mean, thin.anisotropy_capped_mean,
        elsewhere.anisotropy_mean, elsewhere.anisotropy_capped_mean, all.anisotropy_mean,
        all.anisotropy_capped_mean);
    EXPECT_GT(f, 0.05);
    EXPECT_LT(f, 0.5);
    // No singular sample (ThinPartsMapThroughTheCellAcrossWithoutSingularities): each mean of
    // the whole is the parts' weighted by their areas.
    ASSERT_EQ(all.singular_area_fraction, 0.0);
    EXPECT_NEAR(all.anisotropy_mean, f * thin.anisotropy_mean + (1 - f) * elsewhere.anisotropy_mean,
                1e-9);
    EXPECT_NEAR(all.anisotropy_capped_mean,
                f * thin.anisotropy_capped_mean + (1 - f) * elsewhere.anisotropy_capped_mean, 1e-9);
    EXPECT_NEAR(all.compressed_area_fraction,
                f * thin.compressed_area_fraction + (1 - f) * elsewhere.compressed_area_fraction,
                1e-9);
    EXPECT_GT(thin.anisotropy_mean, elsewhere.anisotropy_mean);
    EXPECT_GT(*thin.anisotropy_p95, *elsewhere.anisotropy_p95);
  }
}

// At 32 the penguin's flippers are slabs one cube thick: the cell across is the slab's other
// side, and where the rim crosses the cell face between the two cells in the middle of the
// slab the mapping jumps from one side to the other unless the colour fades across that face
// (kPolytileSlabBand: 1.056 and 1.076 here; without the fade, 1.141 with crinkle paper and
// 1.152 with water).
TEST(Evaluate, SlabFadeKeepsThePenguinWithinTheSeamGoal) {
  const Mesh mesh = test::loadSharedMesh("penguin");
  for (const char* texture : {"gimp-crinklepaper.png", "unsplash-water.jpg"}) {
    const Built b = build(mesh, texture, 32, 64, 8);
    EvaluationOptions options;
    options.samples = 100000;
    const Evaluation e = evaluate(b.mesh, b.asset, &b.texture, options);
    ASSERT_TRUE(e.seam_ratio_tile_edges_continuation && e.seam_ratio_cell_faces_continuation &&
                e.thin_part_blend_area_fraction)
        << texture;
    const ContinuationPart other = e.continuation_by_side[size_t(ThinPartSide::Other)];
    std::printf(
        "penguin 32 with %s: tile edges %.4f, cell faces %.4f, other side %llu pairs, "
        "blended area %.4f\n",
        texture, *e.seam_ratio_tile_edges_continuation, *e.seam_ratio_cell_faces_continuation,
        (unsigned long long)other.pairs, *e.thin_part_blend_area_fraction);
    EXPECT_EQ(e.coverage, 1.0) << texture;
    EXPECT_LE(*e.seam_ratio_tile_edges_continuation, 1.10) << texture;
    EXPECT_LE(*e.seam_ratio_cell_faces_continuation, 1.10) << texture;
    EXPECT_GT(other.pairs, 0u) << texture << ": no pair maps through the cells across";
    EXPECT_LT(*e.thin_part_blend_area_fraction, 0.05) << texture;
  }
}

// ---- shared meshes ----

struct MeshCase {
  std::string mesh;
  std::string texture;
  double max_seam_ratio;  // ours; the naive ablation must reach kMinNaiveSeamRatio
};
void PrintTo(const MeshCase& c, std::ostream* os) {
  *os << c.mesh << " with " << c.texture;
}

class EvaluateOnMesh : public ::testing::TestWithParam<MeshCase> {};

TEST_P(EvaluateOnMesh, SeamlessAgainstNaive) {
  const MeshCase& c = GetParam();
  const Built& b = sharedBuilt(c.mesh, c.texture);
  EvaluationOptions options;
  options.samples = 100000;
  const Evaluation ours = evaluate(b.mesh, b.asset, &b.texture, options);
  options.shader = EvaluationShader::Naive;
  const Evaluation naive = evaluate(b.mesh, b.asset, &b.texture, options);
  options.shader = EvaluationShader::Triplanar;
  const Evaluation triplanar = evaluate(b.mesh, b.asset, &b.texture, options);

  const DistortionStats& d = ours.distortion.value();
  std::printf(
      "%s: coverage %.6f, seam ratio tile edges %.4f (naive %.4f), off corners %.4f (naive %.4f), "
      "per texel %.4f (naive %.4f), cell faces %.4f (naive %.4f), "
      "anisotropy mean %.3f p95 %.3f p99 %.3f, area scale p05 %.3f p95 %.3f, compressed %.5f, "
      "singular %.5f, fallback %.5f, tiles/face %.3f (naive %.3f), pairs %llu/%llu/%llu, "
      "mean difference ours %.4f naive %.4f triplanar %.4f; %.0f + %.0f + %.0f ms\n",
      c.mesh.c_str(), ours.coverage, ours.seam_ratio_tile_edges.value_or(-1),
      naive.seam_ratio_tile_edges.value_or(-1), ours.seam_ratio_tile_edges_off_corners.value_or(-1),
      naive.seam_ratio_tile_edges_off_corners.value_or(-1),
      ours.seam_ratio_tile_edges_per_texel.value_or(-1),
      naive.seam_ratio_tile_edges_per_texel.value_or(-1), ours.seam_ratio_cell_faces.value_or(-1),
      naive.seam_ratio_cell_faces.value_or(-1), d.anisotropy_mean, d.anisotropy_p95.value_or(-1),
      d.anisotropy_p99.value_or(-1), d.area_scale_p05, d.area_scale_p95, d.compressed_area_fraction,
      d.singular_area_fraction, ours.fallback_area_fraction.value_or(-1),
      ours.distinct_tiles_per_face.value_or(-1), naive.distinct_tiles_per_face.value_or(-1),
      (unsigned long long)ours.pairs.measured, (unsigned long long)ours.pairs.different_faces,
      (unsigned long long)ours.pairs.different_cells, ours.pairs.mean_difference,
      naive.pairs.mean_difference, triplanar.pairs.mean_difference, ours.timings_ms.at("total"),
      naive.timings_ms.at("total"), triplanar.timings_ms.at("total"));

  if (ours.raw)
    std::printf(
        "%s: raw positions: coverage %.6f, seam ratio tile edges %.4f, cell faces %.4f, "
        "anisotropy mean %.3f p95 %.3f\n",
        c.mesh.c_str(), ours.raw->coverage, ours.raw->seam_ratio_tile_edges.value_or(-1),
        ours.raw->seam_ratio_cell_faces.value_or(-1), ours.raw->distortion->anisotropy_mean,
        ours.raw->distortion->anisotropy_p95.value_or(-1));
  // Interpolated polycube coordinates cut under the polycube surface between vertices that
  // project onto different facets: cells the raw mesh does not touch, without records.
  const char* coverage_note = ours.optimized ? " (optimized positions)" : "";
  EXPECT_EQ(ours.coverage, 1.0) << coverage_note;
  EXPECT_EQ(naive.coverage, 1.0) << coverage_note;
  if (ours.raw) {
    EXPECT_EQ(ours.raw->coverage, 1.0);
  }
  EXPECT_EQ(triplanar.coverage, 1.0);
  ASSERT_TRUE(ours.seam_ratio_tile_edges && ours.seam_ratio_cell_faces);
  ASSERT_TRUE(naive.seam_ratio_tile_edges.has_value());
  EXPECT_GE(*naive.seam_ratio_tile_edges, kMinNaiveSeamRatio);
  // The goal (DESIGN §5) is c.max_seam_ratio for ours, held against each pair's seamless
  // prediction (EvaluationMeasures::seam_ratio_tile_edges_continuation). The plain ratio
  // (1.2-1.5 measured) also counts the map's stretch across polycube edges, where a walk of
  // fixed length on the mesh covers more texels, and the content of the few samples' centre
  // lines along which tile edges and cell faces run: it asserts what it can tell apart,
  // matched tiles removing most of the naive tiles' seam signal.
  EXPECT_LE(*ours.seam_ratio_tile_edges, 0.5 * *naive.seam_ratio_tile_edges);
  EXPECT_LE(*ours.seam_ratio_cell_faces, 1.2);  // 1.06-1.18 measured
  std::printf(
      "%s: against the seamless prediction: tile edges %.4f (naive %.4f, raw %.4f), cell faces "
      "%.4f (raw %.4f), same cell %.4f, skipped %llu; matched in image distance %.4f\n",
      c.mesh.c_str(), ours.seam_ratio_tile_edges_continuation.value_or(-1),
      naive.seam_ratio_tile_edges_continuation.value_or(-1),
      ours.raw ? ours.raw->seam_ratio_tile_edges_continuation.value_or(-1) : -1.0,
      ours.seam_ratio_cell_faces_continuation.value_or(-1),
      ours.raw ? ours.raw->seam_ratio_cell_faces_continuation.value_or(-1) : -1.0,
      ours.continuation_ratio_same_cell.value_or(-1),
      (unsigned long long)ours.pairs.continuation_skipped,
      ours.seam_ratio_tile_edges_matched.value_or(-1));
  ASSERT_TRUE(ours.seam_ratio_tile_edges_continuation && ours.seam_ratio_cell_faces_continuation &&
              ours.continuation_ratio_same_cell && naive.seam_ratio_tile_edges_continuation);
  EXPECT_LE(*ours.seam_ratio_tile_edges_continuation, c.max_seam_ratio);
  EXPECT_LE(*ours.seam_ratio_cell_faces_continuation, c.max_seam_ratio);
  EXPECT_GE(*naive.seam_ratio_tile_edges_continuation, kMinNaiveSeamRatio);
  EXPECT_NEAR(*ours.continuation_ratio_same_cell, 1.0, 0.01);
  if (ours.raw) {
    ASSERT_TRUE(ours.raw->seam_ratio_tile_edges_continuation.has_value());
    EXPECT_LE(*ours.raw->seam_ratio_tile_edges_continuation, c.max_seam_ratio) << "raw";
  }
  // Predictions leave the gutter only where the map stretches over G texels in half a texel.
  EXPECT_LT(ours.pairs.continuation_skipped, ours.pairs.measured / 100);
  // Enough pairs on both sides of the ratio to mean something.
  EXPECT_GT(ours.pairs.different_faces, 500u);
  EXPECT_GT(ours.pairs.different_cells, 500u);
  EXPECT_EQ(ours.pairs.measured + ours.pairs.dropped_boundary + ours.pairs.unmapped, ours.samples);
  // The naive tiles sit on the same polycube: same faces, same mapping.
  EXPECT_EQ(naive.faces, ours.faces);
  EXPECT_EQ(naive.distortion->anisotropy_mean, d.anisotropy_mean);
  EXPECT_GT(*naive.distinct_tiles_per_face, *ours.distinct_tiles_per_face);
  // Triplanar: no tiles, no seams to measure, no mapping distortion.
  EXPECT_FALSE(triplanar.seam_ratio_tile_edges.has_value());
  EXPECT_FALSE(triplanar.distortion.has_value());
  EXPECT_FALSE(triplanar.fallback_area_fraction.has_value());
  // Sanity of the distortion figures.
  EXPECT_GE(d.anisotropy_mean, 1.0);
  EXPECT_LE(d.area_scale_p05, d.area_scale_p95);
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, EvaluateOnMesh,
                         ::testing::Values(MeshCase{"sphere", "gimp-walnut.png", 1.10},
                                           MeshCase{"bunny", "gimp-brick.png", 1.10},
                                           MeshCase{"spot", "gimp-walnut.png", 1.10},
                                           MeshCase{"teapot", "gimp-brick.png", 1.25}),
                         [](const auto& test_info) { return test_info.param.mesh; });

// Every shared mesh, the textures taken in turn, against the seamless prediction alone: the
// goal (1.10 closed, 1.25 open or thin), the naive ablation far above it, cell faces within
// the goal, and the optimized positions no worse than raw ones on the same pairs. At 64 cubes
// with the default tiles (T = 64); the penguin at 32, whose flippers are one cube thick, has a
// test of its own above (scripts/eval-seams has the whole matrix).
class SeamsOnMesh : public ::testing::TestWithParam<MeshCase> {};

TEST_P(SeamsOnMesh, MatchTheSeamlessPrediction) {
  const MeshCase& c = GetParam();
  const Built b = build(test::loadSharedMesh(c.mesh), c.texture, 64, 64, 8);
  EvaluationOptions options;
  // 4*10^5 samples: at 10^5 the tile edge ratio moves by up to 0.03 from seed to seed (the torus
  // with water, seeds 1-3: 1.029-1.075 optimized, 1.013-1.031 raw), as much as the margin over
  // raw allowed below; at 4*10^5 by about 0.01 (1.035-1.049, 1.028-1.043).
  options.samples = 400000;
  const Evaluation ours = evaluate(b.mesh, b.asset, &b.texture, options);
  options.shader = EvaluationShader::Naive;
  const Evaluation naive = evaluate(b.mesh, b.asset, &b.texture, options);
  ASSERT_TRUE(ours.seam_ratio_tile_edges_continuation && ours.seam_ratio_cell_faces_continuation &&
              ours.continuation_ratio_same_cell && naive.seam_ratio_tile_edges_continuation);
  const EvaluationMeasures& raw = ours.raw ? *ours.raw : ours;
  ASSERT_TRUE(raw.seam_ratio_tile_edges_continuation.has_value());
  std::printf(
      "%s with %s: tile edges %.4f (raw %.4f, naive %.4f), cell faces %.4f, same cell %.4f\n",
      c.mesh.c_str(), c.texture.c_str(), *ours.seam_ratio_tile_edges_continuation,
      *raw.seam_ratio_tile_edges_continuation, *naive.seam_ratio_tile_edges_continuation,
      *ours.seam_ratio_cell_faces_continuation, *ours.continuation_ratio_same_cell);
  EXPECT_EQ(ours.coverage, 1.0);
  EXPECT_LE(*ours.seam_ratio_tile_edges_continuation, c.max_seam_ratio);
  EXPECT_LE(*ours.seam_ratio_tile_edges_continuation,
            *raw.seam_ratio_tile_edges_continuation + 0.03);
  EXPECT_LE(*ours.seam_ratio_cell_faces_continuation, c.max_seam_ratio);
  EXPECT_GE(*naive.seam_ratio_tile_edges_continuation, kMinNaiveSeamRatio);
  EXPECT_NEAR(*ours.continuation_ratio_same_cell, 1.0, 0.01);
  EXPECT_GT(ours.pairs.different_faces, 500u);
  EXPECT_LT(ours.pairs.continuation_skipped, ours.pairs.measured / 100);
}

INSTANTIATE_TEST_SUITE_P(
    SharedMeshes, SeamsOnMesh,
    ::testing::Values(
        MeshCase{"bunny", "gimp-burlap.png", 1.10}, MeshCase{"cow", "gimp-crinklepaper.png", 1.10},
        MeshCase{"cube", "gimp-rock.png", 1.10},
        MeshCase{"cube_no_bottom", "gimp-stone33.png", 1.25},
        MeshCase{"fandisk", "gimp-walnut.png", 1.10},
        MeshCase{"fish_low_resolution", "unsplash-water.jpg", 1.25},
        MeshCase{"penguin", "gimp-brick.png", 1.10},
        MeshCase{"plane_holes", "gimp-burlap.png", 1.25},
        MeshCase{"sphere", "gimp-crinklepaper.png", 1.10}, MeshCase{"spot", "gimp-rock.png", 1.10},
        MeshCase{"spot_low_resolution", "gimp-stone33.png", 1.10},
        MeshCase{"teapot", "gimp-walnut.png", 1.25}, MeshCase{"torus", "unsplash-water.jpg", 1.10},
        MeshCase{"wingnut", "gimp-brick.png", 1.25}),
    [](const auto& test_info) { return test_info.param.mesh; });

std::string withoutTimings(const std::string& json) {
  nlohmann::json parsed = nlohmann::json::parse(json);
  parsed.erase("timings_ms");
  return parsed.dump();
}

TEST(Evaluate, SameNumbersForAnyThreadCount) {
  const Built& b = sharedBuilt("spot", "gimp-walnut.png");
  EvaluationOptions options;
  options.samples = 20000;
  options.seed = 5;
  for (const EvaluationShader shader : {EvaluationShader::Polytile, EvaluationShader::Triplanar}) {
    options.shader = shader;
    options.threads = 1;
    const std::string one =
        withoutTimings(evaluationJson(evaluate(b.mesh, b.asset, &b.texture, options)));
    options.threads = 3;
    const std::string three =
        withoutTimings(evaluationJson(evaluate(b.mesh, b.asset, &b.texture, options)));
    EXPECT_EQ(one, three);
  }
}

TEST(Evaluate, RejectsAnotherMeshAndAMissingTexture) {
  const Built& b = sharedBuilt("sphere", "gimp-walnut.png");
  Mesh moved = b.mesh;
  moved.positions[0].x += 1e-3f;
  EXPECT_THROW(evaluate(moved, b.asset, &b.texture), Error);
  EvaluationOptions options;
  options.shader = EvaluationShader::Triplanar;
  EXPECT_THROW(evaluate(b.mesh, b.asset, nullptr, options), Error);
  options.shader = EvaluationShader::Naive;
  EXPECT_THROW(evaluate(b.mesh, b.asset, nullptr, options), Error);
  options.shader = EvaluationShader::Polytile;
  options.samples = 0;
  EXPECT_THROW(evaluate(b.mesh, b.asset, nullptr, options), Error);
  EXPECT_EQ(parseEvaluationShader("naive"), EvaluationShader::Naive);
  EXPECT_THROW(parseEvaluationShader("uv"), Error);
}

// ---- mapped attributes (polycube coordinates) ----

// The stats JSON without what does not depend on the measures' values.
nlohmann::json measuresOnly(const std::string& json) {
  nlohmann::json parsed = nlohmann::json::parse(json);
  for (const char* key : {"timings_ms", "positions", "raw", "shader", "samples", "walk_length",
                          "distinct_tiles_per_face", "tiles", "faces"})
    parsed.erase(key);
  return parsed;
}

PolytileAsset withoutPositions(PolytileAsset asset) {
  asset.polycube_positions.clear();
  asset.optimization = "none";
  return asset;
}

// The raw positions given as the attribute: the same numbers as raw positions, exactly, in the
// top-level keys and the `raw` object alike.
TEST(EvaluatePositions, RawPositionsAsTheAttributeGiveTheRawMeasures) {
  const Built& b = sharedBuilt("spot", "gimp-walnut.png");
  const PolytileAsset raw_asset = withoutPositions(b.asset);
  PolytileAsset same = raw_asset;
  // One position per vertex of the mesh the asset maps (spot subdivided to relax's edges).
  same.polycube_positions = assetMesh(b.asset, b.mesh, "spot").positions;
  same.optimization = "relax";
  EvaluationOptions options;
  options.samples = 20000;
  options.threads = 2;
  for (const EvaluationShader shader : {EvaluationShader::Polytile, EvaluationShader::Triplanar}) {
    options.shader = shader;
    const Evaluation raw = evaluate(b.mesh, raw_asset, &b.texture, options);
    EXPECT_FALSE(raw.optimized);
    EXPECT_FALSE(raw.raw.has_value());
    const std::string raw_json = evaluationJson(raw);
    EXPECT_EQ(nlohmann::json::parse(raw_json).at("positions"), "raw");
    EXPECT_TRUE(nlohmann::json::parse(raw_json).at("raw").is_null());
    const Evaluation both = evaluate(b.mesh, same, &b.texture, options);
    const std::string both_json = evaluationJson(both);
    const nlohmann::json parsed = nlohmann::json::parse(both_json);
    if (shader == EvaluationShader::Triplanar) {
      // Triplanar projects raw positions whatever the asset holds.
      EXPECT_FALSE(both.optimized);
      EXPECT_EQ(parsed.at("positions"), "raw");
      EXPECT_EQ(measuresOnly(both_json), measuresOnly(raw_json));
      continue;
    }
    ASSERT_TRUE(both.optimized);
    ASSERT_TRUE(both.raw.has_value());
    EXPECT_EQ(parsed.at("positions"), "optimized");
    EXPECT_EQ(measuresOnly(both_json), measuresOnly(raw_json));
    EXPECT_EQ(parsed.at("raw"), measuresOnly(raw_json));
    EXPECT_EQ(both.coverage, raw.coverage);
    EXPECT_EQ(both.distortion->anisotropy_mean, raw.distortion->anisotropy_mean);
    EXPECT_EQ(both.seam_ratio_tile_edges, raw.seam_ratio_tile_edges);
    // Raw positions asked of the asset with positions: the same, without the `raw` object.
    options.positions = EvaluationPositions::Raw;
    const Evaluation forced = evaluate(b.mesh, same, &b.texture, options);
    EXPECT_FALSE(forced.optimized);
    EXPECT_FALSE(forced.raw.has_value());
    EXPECT_EQ(measuresOnly(evaluationJson(forced)), measuresOnly(raw_json));
    options.positions = EvaluationPositions::Auto;
  }
  // Optimized positions of an asset without them, and positions of another vertex count.
  options.shader = EvaluationShader::Polytile;
  options.positions = EvaluationPositions::Optimized;
  EXPECT_THROW(evaluate(b.mesh, raw_asset, &b.texture, options), Error);
  options.positions = EvaluationPositions::Auto;
  PolytileAsset short_positions = same;
  short_positions.polycube_positions.pop_back();
  EXPECT_THROW(evaluate(b.mesh, short_positions, &b.texture, options), Error);
  EXPECT_EQ(parseEvaluationPositions("optimized"), EvaluationPositions::Optimized);
  EXPECT_THROW(parseEvaluationPositions("relax"), Error);
}

// The attribute translated by a constant vector: d attribute / d surface is unchanged, so
// where the cell projection is the same map on both sides (the box's faces: flat cells project
// orthogonally onto their grid plane) the distortion is too; the texture moves (other colours).
TEST(EvaluatePositions, TranslatedAttributeOnABox) {
  const Built b =
      build(test::axisAlignedBox({0, 0, 0}, {1, 0.75f, 0.5f}), "gimp-walnut.png", 32, 32, 8);
  const PolytileAsset raw_asset = withoutPositions(b.asset);
  const double s = raw_asset.grid.cube_size;
  EvaluationOptions options;
  options.samples = 100000;
  options.threads = 2;
  for (const glm::dvec3 shift :
       {glm::dvec3(0.25 * s, 0, 0), glm::dvec3(0.2 * s, 0.1 * s, -0.15 * s),
        glm::dvec3(3.0 * s, 0, 0)}) {
    PolytileAsset shifted = raw_asset;
    for (const glm::vec3& position : b.mesh.positions)
      shifted.polycube_positions.push_back(glm::vec3(glm::dvec3(position) + shift));
    const Evaluation e = evaluate(b.mesh, shifted, &b.texture, options);
    ASSERT_TRUE(e.raw && e.distortion && e.raw->distortion);
    const DistortionStats& d = *e.distortion;
    const DistortionStats& r = *e.raw->distortion;
    std::printf(
        "box shifted by (%.3f, %.3f, %.3f) cubes: coverage %.5f (raw %.5f), fallback %.5f, "
        "anisotropy mean %.4f (raw %.4f) p95 %.4f (raw %.4f) p99 %.4f (raw %.4f), area scale "
        "p05 %.4f (raw %.4f) p95 %.4f (raw %.4f), compressed %.5f, singular %.5f, seam ratio "
        "%.4f (raw %.4f), mean difference %.4f (raw %.4f)\n",
        shift.x / s, shift.y / s, shift.z / s, e.coverage, e.raw->coverage,
        e.fallback_area_fraction.value_or(-1), d.anisotropy_mean, r.anisotropy_mean,
        d.anisotropy_p95.value_or(-1), r.anisotropy_p95.value_or(-1), d.anisotropy_p99.value_or(-1),
        r.anisotropy_p99.value_or(-1), d.area_scale_p05, r.area_scale_p05, d.area_scale_p95,
        r.area_scale_p95, d.compressed_area_fraction, d.singular_area_fraction,
        e.seam_ratio_tile_edges.value_or(-1), e.raw->seam_ratio_tile_edges.value_or(-1),
        e.pairs.mean_difference, e.raw->pairs.mean_difference);
    EXPECT_EQ(e.raw->coverage, 1.0);
    EXPECT_EQ(r.anisotropy_mean, 1.0);
    // The same walks, other colours: the texture moved under the samples.
    EXPECT_EQ(e.pairs.dropped_boundary, e.raw->pairs.dropped_boundary);
    EXPECT_NE(e.pairs.mean_difference_same_face, e.raw->pairs.mean_difference_same_face);
    if (shift.x == 3.0 * s) {
      // Three cubes off, the attribute leaves the grid (a 2-cube margin) at the +x end:
      // unmapped there. (The cells it touches inside the grid have records: the tables cover
      // the attribute mesh too.)
      EXPECT_LT(e.coverage, 0.95);
      continue;
    }
    EXPECT_EQ(e.coverage, 1.0);
    EXPECT_EQ(d.singular_area_fraction, 0.0);
    EXPECT_EQ(d.compressed_area_fraction, 0.0);
    EXPECT_LT(d.anisotropy_mean, 1.05);  // 1.018 and 1.032 measured: bands beside the edges
    if (shift.y == 0 && shift.z == 0) {
      // Along x alone the faces' interiors (flat cells) see a tangential shift (y and z faces)
      // or a normal one projected away (x faces): the identity map beyond 95% of the area.
      EXPECT_NEAR(*d.anisotropy_p95, 1.0, 1e-6);
      EXPECT_NEAR(d.area_scale_p05, 1.0, 1e-6);
      EXPECT_NEAR(d.area_scale_p95, 1.0, 1e-6);
    }
  }
}

// Raw against optimized polycube coordinates on the same samples and walks.
TEST(EvaluatePositions, OptimizedAgainstRawOnSharedMeshes) {
  for (const auto& [name, texture] :
       {std::pair<std::string, std::string>{"spot", "gimp-walnut.png"},
        {"bunny", "gimp-brick.png"}}) {
    const Built& b = sharedBuilt(name, texture);
    PolytileAsset asset = b.asset;
    const bool from_build = !asset.polycube_positions.empty();
    if (!from_build) {
      asset.polycube_positions =
          optimizePolycubeCoordinates(b.mesh, buildPolycellTables(asset, &b.mesh));
      asset.optimization = "relax";
    }
    EvaluationOptions options;
    options.samples = 100000;
    const Evaluation e = evaluate(b.mesh, asset, &b.texture, options);
    ASSERT_TRUE(e.optimized);
    ASSERT_TRUE(e.raw && e.distortion && e.raw->distortion);
    const EvaluationMeasures& raw = *e.raw;
    const DistortionStats& o = *e.distortion;
    const DistortionStats& r = *raw.distortion;
    std::printf("%s (%zu vertices, 32 cubes, positions %s), raw -> optimized:\n", name.c_str(),
                b.mesh.positions.size(), from_build ? "from the build" : "optimized here");
    std::printf("  coverage %.5f -> %.5f, fallback %.5f -> %.5f\n", raw.coverage, e.coverage,
                raw.fallback_area_fraction.value_or(-1), e.fallback_area_fraction.value_or(-1));
    std::printf("  anisotropy mean %.3f -> %.3f, p95 %.3f -> %.3f, p99 %.3f -> %.3f\n",
                r.anisotropy_mean, o.anisotropy_mean, r.anisotropy_p95.value_or(-1),
                o.anisotropy_p95.value_or(-1), r.anisotropy_p99.value_or(-1),
                o.anisotropy_p99.value_or(-1));
    std::printf(
        "  area scale p05 %.3f -> %.3f, p95 %.3f -> %.3f, compressed %.5f -> %.5f, "
        "singular %.5f -> %.5f\n",
        r.area_scale_p05, o.area_scale_p05, r.area_scale_p95, o.area_scale_p95,
        r.compressed_area_fraction, o.compressed_area_fraction, r.singular_area_fraction,
        o.singular_area_fraction);
    std::printf(
        "  seam ratio tile edges %.4f -> %.4f, off corners %.4f -> %.4f, per texel %.4f "
        "-> %.4f, cell faces %.4f -> %.4f; %.0f ms for both\n",
        raw.seam_ratio_tile_edges.value_or(-1), e.seam_ratio_tile_edges.value_or(-1),
        raw.seam_ratio_tile_edges_off_corners.value_or(-1),
        e.seam_ratio_tile_edges_off_corners.value_or(-1),
        raw.seam_ratio_tile_edges_per_texel.value_or(-1),
        e.seam_ratio_tile_edges_per_texel.value_or(-1), raw.seam_ratio_cell_faces.value_or(-1),
        e.seam_ratio_cell_faces.value_or(-1), e.timings_ms.at("total"));
    // The same samples and walks: the walk's drops do not depend on the attribute.
    EXPECT_EQ(e.pairs.walked, raw.pairs.walked);
    EXPECT_EQ(e.pairs.dropped_boundary, raw.pairs.dropped_boundary);
    // What the optimized coordinates are for, with a margin (p95 measured: spot 5.4 -> 1.8,
    // bunny 5.6 -> 3.2); the other figures are reported above.
    EXPECT_LT(*o.anisotropy_p95, 0.9 * *r.anisotropy_p95);
    // The capped mean is the mean with its tail cut: never above it, never below 1; the raw
    // positions' tail (singular at the projection centres, DESIGN §4) always reaches the cap.
    for (const DistortionStats* d : {&o, &r}) {
      EXPECT_LE(d->anisotropy_capped_mean, d->anisotropy_mean);
      EXPECT_GE(d->anisotropy_capped_mean, 1.0);
    }
    EXPECT_LT(r.anisotropy_capped_mean, r.anisotropy_mean);
    // The mean, over three sample sets: where the rendered map folds (sigma2 crosses 0 along a
    // line) the mean of sigma1 / sigma2 has no finite limit, and one sample of 10^5 next to
    // the fold can outweigh the rest (bunny, seeds 1 to 4: 3.63, 1.97, 1.76, 1.77 against raw
    // 2.74, 2.67, 2.55, 2.46). Their median is the figure the coordinates move.
    std::vector<double> optimized_means = {o.anisotropy_mean}, raw_means = {r.anisotropy_mean};
    for (const uint64_t seed : {2, 3}) {
      EvaluationOptions reseeded = options;
      reseeded.seed = seed;
      const Evaluation again = evaluate(b.mesh, asset, &b.texture, reseeded);
      ASSERT_TRUE(again.distortion && again.raw && again.raw->distortion);
      optimized_means.push_back(again.distortion->anisotropy_mean);
      raw_means.push_back(again.raw->distortion->anisotropy_mean);
    }
    std::sort(optimized_means.begin(), optimized_means.end());
    std::sort(raw_means.begin(), raw_means.end());
    std::printf("  anisotropy mean over seeds 1..3: raw %.3f %.3f %.3f, optimized %.3f %.3f %.3f\n",
                raw_means[0], raw_means[1], raw_means[2], optimized_means[0], optimized_means[1],
                optimized_means[2]);
    EXPECT_LT(optimized_means[1], 0.9 * raw_means[1]);
    EXPECT_GE(e.coverage, 0.999);
  }
}

// ---- the command line ----

using RunResult = test::CliResult;
using test::runCli;

TEST(Cli, EvalWritesMeasuresAndRejectsMismatches) {
  const fs::path dir = test::scratchDir("eval_cli");
  const fs::path cube = test::sharedAsset("meshes/cube.obj");
  const fs::path sphere = test::sharedAsset("meshes/sphere.obj");
  const fs::path texture = test::sharedAsset("textures/gimp-brick.png");
  const Built b = build(loadMesh(cube), "gimp-brick.png", 8, 16, 4);
  const fs::path asset = dir / "cube.ptl";
  saveAsset(b.asset, asset);
  const std::string common = " --asset '" + asset.string() + "' --samples 5000 --threads 2";

  for (const std::string shader : {"polytile", "naive", "triplanar"}) {
    const fs::path stats = dir / (shader + ".json");
    const RunResult ok =
        runCli("eval --mesh '" + cube.string() + "'" + common + " --texture '" + texture.string() +
               "' --shader " + shader + " --stats '" + stats.string() + "'");
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    EXPECT_NE(ok.output.find("coverage"), std::string::npos) << ok.output;
    std::ifstream in(stats);
    const nlohmann::json json = nlohmann::json::parse(in);
    EXPECT_EQ(json.at("shader"), shader);
    EXPECT_EQ(json.at("samples"), 5000);
    EXPECT_EQ(json.at("coverage"), 1.0);
    for (const char* key :
         {"seam_ratio_tile_edges", "seam_ratio_cell_faces", "anisotropy_mean",
          "anisotropy_capped_mean", "anisotropy_p95", "anisotropy_p99", "area_scale_p05",
          "area_scale_p95", "compressed_area_fraction", "fallback_area_fraction",
          "distinct_tiles_per_face", "thin_part_triangle_area_fraction",
          "distortion_other_triangles", "pairs", "timings_ms"}) {
      ASSERT_TRUE(json.contains(key)) << key;
      if (shader == "triplanar" && std::string(key) != "pairs" && std::string(key) != "timings_ms")
        EXPECT_TRUE(json.at(key).is_null()) << key;
      else
        EXPECT_FALSE(json.at(key).is_null()) << shader << " " << key;
    }
    // The cube (its faces' own normals) has no part thinner than a cube: every sample is on
    // another triangle.
    ASSERT_TRUE(json.contains("distortion_thin_part_triangles"));
    EXPECT_TRUE(json.at("distortion_thin_part_triangles").is_null());
    if (shader != "triplanar") {
      EXPECT_EQ(json.at("thin_part_triangle_area_fraction"), 0.0);
      EXPECT_EQ(json.at("distortion_other_triangles").at("anisotropy_mean"),
                json.at("anisotropy_mean"));
    }
  }

  // The positions mapped: the asset's polycube coordinates when it has them, raw ones beside.
  {
    const fs::path stats = dir / "positions.json";
    const RunResult ok = runCli("eval --mesh '" + cube.string() + "'" + common + " --stats '" +
                                stats.string() + "'");
    ASSERT_EQ(ok.exit_code, 0) << ok.output;
    std::ifstream in(stats);
    const nlohmann::json json = nlohmann::json::parse(in);
    const bool optimized = !b.asset.polycube_positions.empty();
    EXPECT_EQ(json.at("positions"), optimized ? "optimized" : "raw");
    EXPECT_EQ(json.at("raw").is_object(), optimized);
    if (optimized) {
      EXPECT_TRUE(json.at("raw").at("anisotropy_p95").is_number());
      EXPECT_NE(ok.output.find("  optimized: coverage"), std::string::npos) << ok.output;
      EXPECT_NE(ok.output.find("  raw: coverage"), std::string::npos) << ok.output;
    }
    const RunResult raw = runCli("eval --mesh '" + cube.string() + "'" + common +
                                 " --positions raw --stats '" + stats.string() + "'");
    ASSERT_EQ(raw.exit_code, 0) << raw.output;
    std::ifstream raw_in(stats);
    const nlohmann::json raw_json = nlohmann::json::parse(raw_in);
    EXPECT_EQ(raw_json.at("positions"), "raw");
    EXPECT_TRUE(raw_json.at("raw").is_null());
    if (optimized) {
      EXPECT_EQ(raw_json.at("anisotropy_p95"), json.at("raw").at("anisotropy_p95"));
      EXPECT_EQ(raw_json.at("seam_ratio_tile_edges"), json.at("raw").at("seam_ratio_tile_edges"));
    }
    PolytileAsset plain = b.asset;
    plain.polycube_positions.clear();
    plain.optimization = "none";
    const fs::path plain_path = dir / "plain.ptl";
    saveAsset(plain, plain_path);
    const RunResult missing = runCli("eval --mesh '" + cube.string() + "' --asset '" +
                                     plain_path.string() + "' --samples 100 --positions optimized");
    EXPECT_EQ(missing.exit_code, 1) << missing.output;
    EXPECT_NE(missing.output.find("no optimized polycube positions"), std::string::npos)
        << missing.output;
  }

  const fs::path stats = dir / "bad.json";
  RunResult bad = runCli("eval --mesh '" + sphere.string() + "'" + common + " --stats '" +
                         stats.string() + "'");
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("another mesh"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  bad = runCli("eval --mesh '" + cube.string() + "'" + common + " --shader triplanar --stats '" +
               stats.string() + "'");
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("--texture"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(stats));
}

}  // namespace
}  // namespace polytile
