// Optimized polycube coordinates: every vertex ends on the polycube surface, the result is
// deterministic, and the map's distortion drops against raw positions on real meshes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/mesh_subdivision.h"
#include "eval/surface_sampling.h"
#include "mapping/polycell_map.h"
#include "mapping/polycube_coordinates.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"

namespace polytile {
namespace {

struct Distortion {
  double anisotropy_mean = 0, anisotropy_p95 = 0, anisotropy_p99 = 0;
  double scale_p05 = 0, scale_p95 = 0, compressed = 0;
  double collapsing = 0;  // the fraction of samples with an anisotropy over 20 (or singular)
};

// Surface -> face coordinates through the attribute `positions` (raw when empty), per sample:
// face_jacobian at the interpolated attribute times the triangle's linear map.
Distortion measure(const Mesh& mesh, const PolycellTables& tables,
                   const std::vector<glm::vec3>& positions, double cube_size, int samples = 50000) {
  std::vector<double> anisotropy, scale;
  const std::vector<glm::vec3> normals = vertexNormals(mesh);
  for (const SurfaceSample& sample : sampleSurface(mesh, samples, 3)) {
    const glm::uvec3 t = mesh.triangles[sample.triangle];
    const glm::dvec3 p0(mesh.positions[t.x]), p1(mesh.positions[t.y]), p2(mesh.positions[t.z]);
    const glm::dvec3 e1 = glm::normalize(p1 - p0), e2 = glm::normalize(glm::cross(sample.normal, e1));
    // Tangent coordinates of the triangle's edges, and the attribute's edges.
    const glm::dmat2 tangent(glm::dvec2(glm::dot(p1 - p0, e1), glm::dot(p1 - p0, e2)),
                             glm::dvec2(glm::dot(p2 - p0, e1), glm::dot(p2 - p0, e2)));
    glm::dvec3 a0 = p0, a1 = p1, a2 = p2;
    if (!positions.empty()) a0 = positions[t.x], a1 = positions[t.y], a2 = positions[t.z];
    const glm::dvec3 a = a0 + sample.barycentric.x * (a1 - a0) + sample.barycentric.y * (a2 - a0);
    // The side of a thin part the renderer shows: the interpolated vertex normal.
    const glm::dvec3 normal = glm::dvec3(normals[t.x]) +
                              sample.barycentric.x * glm::dvec3(normals[t.y] - normals[t.x]) +
                              sample.barycentric.y * glm::dvec3(normals[t.z] - normals[t.x]);
    const PolycellPoint point = mapPoint(tables, a, normal);
    if (!point.mapped()) continue;
    // d a / d tangent = [a1 - a0, a2 - a0] * tangent^-1 (3 x 2).
    const glm::dmat2 inverse = glm::inverse(tangent);
    const glm::dvec3 da_du = (a1 - a0) * inverse[0][0] + (a2 - a0) * inverse[0][1];
    const glm::dvec3 da_dv = (a1 - a0) * inverse[1][0] + (a2 - a0) * inverse[1][1];
    const glm::dvec2 ju = point.face_jacobian * da_du * cube_size, jv = point.face_jacobian * da_dv * cube_size;
    const double p = glm::dot(ju, ju) + glm::dot(jv, jv), det = std::fabs(ju.x * jv.y - ju.y * jv.x);
    const double root = std::sqrt(std::max(p * p - 4 * det * det, 0.0));
    const double s1 = std::sqrt(0.5 * (p + root)), s2 = std::sqrt(std::max(0.5 * (p - root), 0.0));
    anisotropy.push_back(s2 > 0 ? s1 / s2 : 1e9);
    scale.push_back(s1 * s2);
  }
  Distortion d;
  auto percentile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, size_t(q * double(v.size())))];
  };
  double sum = 0;
  size_t finite = 0;
  for (double x : anisotropy)
    if (x < 1e9) sum += x, ++finite;
  d.anisotropy_mean = sum / double(finite);
  d.anisotropy_p95 = percentile(anisotropy, 0.95);
  d.anisotropy_p99 = percentile(anisotropy, 0.99);
  d.scale_p05 = percentile(scale, 0.05);
  d.scale_p95 = percentile(scale, 0.95);
  d.compressed = double(std::count_if(scale.begin(), scale.end(), [](double x) { return x < 0.25; })) / double(scale.size());
  d.collapsing =
      double(std::count_if(anisotropy.begin(), anisotropy.end(), [](double x) { return x > 20; })) /
      double(anisotropy.size());
  return d;
}

// The distortion goals of the low-distortion mapping (p95 at most `max_p95`: the goal's 1.8,
// or less to keep room).
void expectDistortionGoals(const Distortion& d, double max_p95 = 1.8) {
  EXPECT_LE(d.anisotropy_mean, 1.3);
  EXPECT_LE(d.anisotropy_p95, max_p95);
  EXPECT_LE(d.compressed, 0.001);
  EXPECT_GE(d.scale_p05, 0.5);
  EXPECT_LE(d.scale_p95, 2.5);
}

class PolycubeCoordinates : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

// A shared mesh's asset (walnut tiles) at a resolution and its lookup tables.
struct Scene {
  Mesh mesh;
  PolytileAsset asset;
  PolycellTables tables;
  Scene(const std::string& name, int resolution) : mesh(test::loadSharedMesh(name)) {
    asset = test::buildTestAsset(mesh, loadImage(test::sharedAsset("textures/gimp-walnut.png")),
                                 resolution);
    tables = buildPolycellTables(asset, &mesh);
  }
};

// A scene's mesh subdivided to edges of at most `edge` cubes (as a build maps it) and the
// lookup tables with its fallback records.
struct Subdivided {
  Mesh mesh;
  PolycellTables tables;
  Subdivided(const Scene& scene, double edge) {
    SubdivisionOptions subdivision;
    subdivision.max_edge = edge * scene.asset.grid.cube_size;
    mesh = subdivideMesh(scene.mesh, subdivision);
    tables = buildPolycellTables(scene.asset, &mesh);
  }
};

TEST_P(PolycubeCoordinates, OnTheSurfaceAndLessDistorted) {
  const auto& [name, resolution] = GetParam();
  const Scene scene(name, resolution);
  const Mesh& mesh = scene.mesh;
  const PolytileAsset& asset = scene.asset;
  const PolycellTables& tables = scene.tables;
  PolycubeCoordinatesStats stats;
  const std::vector<glm::vec3> positions = optimizePolycubeCoordinates(mesh, tables, {}, &stats);
  ASSERT_EQ(positions.size(), mesh.positions.size());
  EXPECT_EQ(stats.unmapped_vertices, 0u);
  EXPECT_EQ(positions, optimizePolycubeCoordinates(mesh, tables)) << "deterministic";
  for (int threads : {1, 3}) {
    PolycubeCoordinatesOptions options;
    options.threads = threads;
    EXPECT_EQ(positions, optimizePolycubeCoordinates(mesh, tables, options))
        << "the same on " << threads << " threads";
  }
  // Without the blend towards raw positions on coarse parts, each vertex lies on the polycube
  // surface: its own cell projection moves it by float rounding only.
  PolycubeCoordinatesOptions unblended;
  unblended.fine_edge = 1e9;
  unblended.coarse_edge = 2e9;
  for (const glm::vec3& position : optimizePolycubeCoordinates(mesh, tables, unblended)) {
    const PolycellPoint point = mapPoint(tables, glm::dvec3(position));
    ASSERT_TRUE(point.mapped());
    EXPECT_LT(glm::length(asset.grid.toWorld(point.surface) - glm::dvec3(position)), 1e-4 * asset.grid.cube_size);
  }
  const Distortion raw = measure(mesh, tables, {}, asset.grid.cube_size);
  const Distortion optimized = measure(mesh, tables, positions, asset.grid.cube_size);
  std::printf("%s %d (%.1f ms, %d sweeps): anisotropy mean %.3f -> %.3f, p95 %.3f -> %.3f, p99 %.3f -> %.3f; "
              "area scale p05 %.3f -> %.3f, p95 %.3f -> %.3f; compressed %.4f -> %.4f\n",
              name.c_str(), resolution, stats.milliseconds, stats.iterations, raw.anisotropy_mean,
              optimized.anisotropy_mean, raw.anisotropy_p95, optimized.anisotropy_p95, raw.anisotropy_p99,
              optimized.anisotropy_p99, raw.scale_p05, optimized.scale_p05, raw.scale_p95, optimized.scale_p95,
              raw.compressed, optimized.compressed);
  // Never worse; on a mesh finer than the cubes (spot: 11.5k vertices) at the goal of mean
  // 1.3 / p95 1.8 within a few percent. Coarse meshes (sphere: 642 vertices, edges ~4 cubes at 32) keep their
  // raw positions: interpolation across a triangle larger than a cube cuts under the surface.
  EXPECT_LE(optimized.anisotropy_p95, raw.anisotropy_p95 * 1.0001);
  EXPECT_LE(optimized.compressed, raw.compressed * 1.0001);
  if (name == "spot") {
    EXPECT_LT(optimized.anisotropy_mean, 1.35);
    EXPECT_LT(optimized.anisotropy_p95, 1.95);
    EXPECT_LT(optimized.compressed, 0.002);
  }
  // Cubes about as large as the triangles (bunny: edges ~0.9 cubes at 32): most triangles
  // bend across polycube edges, yet the as-similar-as-possible map keeps p95 well under raw.
  if (name == "bunny") {
    EXPECT_LT(optimized.anisotropy_p95, 3.6);
    EXPECT_LT(optimized.compressed, 0.006);
  }
}

// --optimize full on the mesh it maps (subdivided): the relaxation (its triangles across polycube
// edges unfolded), then sweeps on the map the renderer applies. Against the relaxation alone
// they lower the compressed area and the mean where single points are badly off, at a p95
// within a few percent (measured at 32, mean / p95 / compressed: spot 1.216 -> 1.206 / 1.449 ->
// 1.482 / 0.02% -> 0.02%, bunny 1.227 -> 1.227 / 1.513 -> 1.543 / 0.03% -> 0.01%, sphere 1.223
// -> 1.230 / 1.470 -> 1.486 / 0.01% -> 0%, teapot 1.467 -> 1.351 / 1.559 -> 1.560 / 0.10% ->
// 0.05%; over the shared meshes at 32 and 64, every goal met on 20 pairs against 17); on spot
// every distortion goal is met. The same on any thread count. The repair of near collapses
// that follows the sweeps is left out here.
TEST_P(PolycubeCoordinates, FullRefinementLowersTheRenderedDistortion) {
  const auto& [name, resolution] = GetParam();
  const Scene scene(name, resolution);
  const PolytileAsset& asset = scene.asset;
  // The mesh full maps: subdivided to kFullSubdivisionEdge cubes.
  const Subdivided subdivided(scene, kFullSubdivisionEdge);
  const Mesh& mesh = subdivided.mesh;
  const PolycellTables& tables = subdivided.tables;
  PolycubeCoordinatesOptions full = coordinatesOptionsFor(Optimization::Full);
  EXPECT_EQ(full.refinement_sweeps, kFullRefinementSweeps);
  full.repair_passes = 0;  // the repair after the sweeps: FullRepairsNearCollapses
  EXPECT_EQ(coordinatesOptionsFor(Optimization::Relax, full).refinement_sweeps,
            kRelaxRefinementSweeps);
  EXPECT_EQ(coordinatesOptionsFor(Optimization::Relax, full).iterations, kRelaxIterations);
  PolycubeCoordinatesStats stats;
  const std::vector<glm::vec3> refined = optimizePolycubeCoordinates(mesh, tables, full, &stats);
  EXPECT_EQ(stats.refinement_sweeps, kFullRefinementSweeps);
  PolycubeCoordinatesOptions one_thread = full;
  one_thread.threads = 1;
  EXPECT_EQ(refined, optimizePolycubeCoordinates(mesh, tables, one_thread)) << "thread count";
  // 2*10^5 samples: a compressed area of 0.05% is then 100 samples, and the comparison below is
  // not decided by a handful of them (at 5*10^4, spot 32 read 0.048% -> 0.054%, at 2*10^5 and
  // 4*10^5 0.04% -> 0.03%).
  constexpr int kSamples = 200000;
  // Against its own start: the same relaxation, without the sweeps.
  PolycubeCoordinatesOptions unrefined = full;
  unrefined.refinement_sweeps = 0;
  const Distortion relaxed =
      measure(mesh, tables, optimizePolycubeCoordinates(mesh, tables, unrefined),
              asset.grid.cube_size, kSamples);
  const Distortion d = measure(mesh, tables, refined, asset.grid.cube_size, kSamples);
  std::printf(
      "%s %d full (%.1f ms): anisotropy mean %.3f -> %.3f, p95 %.3f -> %.3f; area scale "
      "p05 %.3f, p95 %.3f; compressed %.4f -> %.4f\n",
      name.c_str(), resolution, stats.milliseconds, relaxed.anisotropy_mean, d.anisotropy_mean,
      relaxed.anisotropy_p95, d.anisotropy_p95, d.scale_p05, d.scale_p95, relaxed.compressed,
      d.compressed);
  EXPECT_LE(d.compressed, relaxed.compressed * 1.0001 + 1e-4);
  EXPECT_LE(d.anisotropy_mean, relaxed.anisotropy_mean * 1.01);
  EXPECT_LE(d.anisotropy_p95, relaxed.anisotropy_p95 * 1.03);
  if (name == "teapot") {
    EXPECT_LT(d.anisotropy_mean, relaxed.anisotropy_mean * 0.95);
  }
  if (name == "spot") expectDistortionGoals(d);
}

// A build's --optimize full relaxes on two levels (runCoordinateStage): kFullCoarseIterations on
// the mesh subdivided to edges of kFullCoarseEdgeFactor times kFullSubdivisionEdge, then
// kFullIterations on the finer mesh from there. Against 15 iterations on the finer mesh alone,
// the rendered map is less distorted (polytile eval at 32, 2*10^5 samples, medians of seeds 1-3,
// anisotropy mean / p95: spot 1.204 / 1.483 -> 1.171 / 1.436, bunny 1.222 / 1.543 -> 1.186 /
// 1.486, sphere 1.229 / 1.486 -> 1.213 / 1.485, teapot 1.249 / 1.560 -> 1.213 / 1.509), and the
// stage is the same on any thread count.
TEST_P(PolycubeCoordinates, FullRelaxesOnTwoLevels) {
  const auto& [name, resolution] = GetParam();
  const Scene scene(name, resolution);
  BuildOptions options;
  options.optimization = Optimization::Full;
  BuildReport report;
  report.polycube.polycube = polycubeOf(scene.asset);
  runCoordinateStage(scene.mesh, options, report);
  const Subdivided subdivided(scene, kFullSubdivisionEdge);
  ASSERT_EQ(report.mapped_mesh.triangles, subdivided.mesh.triangles);
  EXPECT_GT(report.coarse_vertices, 0u);
  EXPECT_LT(report.coarse_vertices, report.mapped_mesh.positions.size() / 2);
  EXPECT_EQ(report.coordinates.iterations, kFullIterations);
  EXPECT_EQ(report.coordinates.refinement_sweeps, kFullRefinementSweeps);
  PolycubeCoordinatesOptions one_level = coordinatesOptionsFor(Optimization::Full);
  one_level.iterations = 15;
  const std::vector<glm::vec3> single =
      optimizePolycubeCoordinates(subdivided.mesh, subdivided.tables, one_level);
  constexpr int kSamples = 200000;
  const double cube = scene.asset.grid.cube_size;
  const Distortion alone = measure(subdivided.mesh, subdivided.tables, single, cube, kSamples);
  const Distortion two =
      measure(subdivided.mesh, subdivided.tables, report.polycube_positions, cube, kSamples);
  std::printf(
      "%s %d full on one level -> two (%zu coarser vertices): anisotropy mean %.3f -> %.3f, "
      "p95 %.3f -> %.3f; compressed %.4f -> %.4f\n",
      name.c_str(), resolution, report.coarse_vertices, alone.anisotropy_mean, two.anisotropy_mean,
      alone.anisotropy_p95, two.anisotropy_p95, alone.compressed, two.compressed);
  EXPECT_LT(two.anisotropy_mean, alone.anisotropy_mean - 0.005);
  EXPECT_LE(two.anisotropy_p95, alone.anisotropy_p95);
  EXPECT_LE(two.compressed, alone.compressed * 1.5 + 1e-4);
  options.coordinates.threads = 1;
  BuildReport one_thread;
  one_thread.polycube.polycube = report.polycube.polycube;
  runCoordinateStage(scene.mesh, options, one_thread);
  EXPECT_EQ(one_thread.polycube_positions, report.polycube_positions) << "thread count";
}

// The coordinates `options` give, and those without the repair, measured at 2*10^5 samples; the
// repair's result checked to be the same on one thread.
struct RepairEffect {
  Distortion before, after;
  unsigned long long moved = 0;  // vertices the repair moved
};
RepairEffect repairEffect(const Mesh& mesh, const PolycellTables& tables,
                          const PolycubeCoordinatesOptions& options, double cube_size) {
  constexpr int kSamples = 200000;
  PolycubeCoordinatesStats stats;
  const std::vector<glm::vec3> repaired =
      optimizePolycubeCoordinates(mesh, tables, options, &stats);
  PolycubeCoordinatesOptions one_thread = options;
  one_thread.threads = 1;
  EXPECT_EQ(repaired, optimizePolycubeCoordinates(mesh, tables, one_thread)) << "thread count";
  PolycubeCoordinatesOptions unrepaired = options;
  unrepaired.repair_passes = 0;
  RepairEffect effect;
  effect.before = measure(mesh, tables, optimizePolycubeCoordinates(mesh, tables, unrepaired),
                          cube_size, kSamples);
  effect.after = measure(mesh, tables, repaired, cube_size, kSamples);
  effect.moved = stats.repaired_vertices;
  std::printf(
      "  unrepaired -> repaired (%llu vertices moved): anisotropy mean %.3f -> %.3f, p95 %.3f -> "
      "%.3f; compressed %.4f -> %.4f; over 20 %.5f -> %.5f\n",
      effect.moved, effect.before.anisotropy_mean, effect.after.anisotropy_mean,
      effect.before.anisotropy_p95, effect.after.anisotropy_p95, effect.before.compressed,
      effect.after.compressed, effect.before.collapsing, effect.after.collapsing);
  return effect;
}

// The repair's gains: the collapsing (anisotropy over 20) and compressed areas halved, the mean
// lower by more than 0.05, at a p95 at most `p95_ratio` times the unrepaired one.
void expectRepairGains(const RepairEffect& effect, double p95_ratio) {
  EXPECT_LE(effect.after.collapsing, 0.5 * effect.before.collapsing);
  EXPECT_LE(effect.after.compressed, 0.5 * effect.before.compressed);
  EXPECT_LT(effect.after.anisotropy_mean, effect.before.anisotropy_mean - 0.05);
  EXPECT_LE(effect.after.anisotropy_p95, effect.before.anisotropy_p95 * p95_ratio);
}

// --optimize full ends with passes of the repair of near collapses: where a triangle's rendered
// map nearly collapses to a line at some point inside it (the projection there runs along the
// image triangle's plane) or squeezes its area under the compressed bound, its corners try a
// few positions and take the one whose triangles' rendered cost is lowest. The refinement holds
// each point's projection Jacobian and cannot see that. On the cow at 64 (thin legs and ears)
// such points carried a fifth of the mean anisotropy; repaired, every distortion goal is met.
// The same on any thread count.
TEST(PolycubeCoordinates, FullRepairsNearCollapses) {
  const Scene scene("cow", 64);
  const Subdivided subdivided(scene, kFullSubdivisionEdge);
  const PolycubeCoordinatesOptions full = coordinatesOptionsFor(Optimization::Full);
  EXPECT_EQ(full.repair_passes, kFullRepairPasses);
  std::printf("cow 64 full:\n");
  const RepairEffect effect =
      repairEffect(subdivided.mesh, subdivided.tables, full, scene.asset.grid.cube_size);
  EXPECT_GT(effect.moved, 100u);
  expectRepairGains(effect, 1.005);
  expectDistortionGoals(effect.after);
}

// --optimize relax ends with one pass of the repair, its triangles marked by the refinement
// sweep's points. On the teapot at 32 (thin spout and handle) it takes the compressed area and
// the mean down where the sweep leaves near collapses, at a p95 within 1% (measured: mean 1.390
// -> 1.295, p95 1.738 -> 1.741, compressed 0.12% -> 0.02%): the mean to the goal's 1.3, which
// the positions in a vertex's ring alone leave it above (1.312, compressed 0.05%; the steps
// along the axes take the rest). Without the sweep the repair marks by mapping the points, and
// takes them down as far (1.651 -> 1.312, 1.805 -> 1.816, 0.21% -> 0.03%). The same on any
// thread count.
TEST(PolycubeCoordinates, RelaxRepairsNearCollapses) {
  const Scene scene("teapot", 32);
  const Subdivided subdivided(scene, kRelaxSubdivisionEdge);
  EXPECT_EQ(coordinatesOptionsFor(Optimization::Relax).repair_passes, kRelaxRepairPasses);
  for (const int sweeps : {kRelaxRefinementSweeps, 0}) {
    PolycubeCoordinatesOptions relax = coordinatesOptionsFor(Optimization::Relax);
    ASSERT_GT(relax.repair_passes, 0);
    relax.refinement_sweeps = sweeps;
    std::printf("teapot 32 relax, %d refinement sweeps:\n", sweeps);
    const RepairEffect effect =
        repairEffect(subdivided.mesh, subdivided.tables, relax, scene.asset.grid.cube_size);
    EXPECT_GT(effect.moved, 20u);
    expectRepairGains(effect, 1.01);
    EXPECT_LE(effect.after.compressed, 0.25 * effect.before.compressed);
    if (sweeps > 0) {
      EXPECT_LE(effect.after.anisotropy_mean, 1.3);
    }
  }
}

// --optimize relax on the mesh it maps (subdivided to kRelaxSubdivisionEdge cubes): its energy
// takes a triangle across a polycube edge unfolded into one plane, as the cell projection shows
// it, rather than as its chord. That lowers p95 against the chord and keeps the compressed
// area within a sample's noise.
TEST_P(PolycubeCoordinates, UnfoldedEdgesLowerTheRelaxedDistortion) {
  const auto& [name, resolution] = GetParam();
  const Scene scene(name, resolution);
  const Subdivided subdivided(scene, kRelaxSubdivisionEdge);
  const Mesh& mesh = subdivided.mesh;
  const PolycellTables& tables = subdivided.tables;
  const PolycubeCoordinatesOptions relax = coordinatesOptionsFor(Optimization::Relax);
  EXPECT_TRUE(relax.unfold_edges);
  EXPECT_TRUE(coordinatesOptionsFor(Optimization::Full).unfold_edges);
  // The relaxation alone, whose energy this is (relax's refinement sweeps then take some of the
  // same gain on the rendered map: bunny's p95 2.83 -> 2.79 with them).
  PolycubeCoordinatesOptions relaxation = relax;
  relaxation.refinement_sweeps = 0;
  PolycubeCoordinatesOptions chord = relaxation;
  chord.unfold_edges = false;
  constexpr int kSamples = 200000;
  const Distortion unfolded =
      measure(mesh, tables, optimizePolycubeCoordinates(mesh, tables, relaxation),
              scene.asset.grid.cube_size, kSamples);
  const Distortion chorded = measure(mesh, tables, optimizePolycubeCoordinates(mesh, tables, chord),
                                     scene.asset.grid.cube_size, kSamples);
  std::printf(
      "%s %d relax, chord -> unfolded: anisotropy mean %.3f -> %.3f, p95 %.3f -> %.3f; "
      "compressed %.4f -> %.4f; area scale %.3f..%.3f\n",
      name.c_str(), resolution, chorded.anisotropy_mean, unfolded.anisotropy_mean,
      chorded.anisotropy_p95, unfolded.anisotropy_p95, chorded.compressed, unfolded.compressed,
      unfolded.scale_p05, unfolded.scale_p95);
  // Measured p95 chord -> unfolded: spot 1.83 -> 1.61, bunny 2.98 -> 2.87, sphere 2.21 -> 1.99,
  // teapot 2.86 -> 2.78; compressed within 0.02% (bunny 0.11% -> 0.13%).
  EXPECT_LE(unfolded.anisotropy_p95, 0.98 * chorded.anisotropy_p95);
  EXPECT_LE(unfolded.compressed, chorded.compressed + 0.0005);
  if (name == "spot")  // relax as a build runs it, p95 with room
    expectDistortionGoals(measure(mesh, tables, optimizePolycubeCoordinates(mesh, tables, relax),
                                  scene.asset.grid.cube_size, kSamples),
                          1.7);
}

// Where a vertex's mean edge is between fine_edge and coarse_edge cubes, its position blends
// its image with its raw position. A triangle whose corners blend by different weights between
// an image flipped against the mesh and the raw triangle would pass through zero area: its
// blended corners take their images instead. On the cow at 32 (relax, the mesh subdivided to
// a cube) no such triangle is left collapsed, and the mean anisotropy is not carried by a
// collapsed one (measured: 4.89 before the guard, 2.64 after, in polytile eval).
TEST(PolycubeCoordinates, BlendedCornersCollapseNoTriangle) {
  const Scene scene("cow", 32);
  // Edges of a cube, so that vertices' mean edges fall between fine_edge and coarse_edge (on
  // relax's own half-cube edges every vertex takes its image).
  const Subdivided subdivided(scene, 1.0);
  const Mesh& mesh = subdivided.mesh;
  const PolycellTables& tables = subdivided.tables;
  const PolycubeCoordinatesOptions relax = coordinatesOptionsFor(Optimization::Relax);
  const std::vector<glm::vec3> blended = optimizePolycubeCoordinates(mesh, tables, relax);
  PolycubeCoordinatesOptions unblended = relax;
  unblended.fine_edge = 1e9;
  unblended.coarse_edge = 2e9;
  const std::vector<glm::vec3> images = optimizePolycubeCoordinates(mesh, tables, unblended);
  size_t mixed = 0, collapsed = 0;
  for (const glm::uvec3& t : mesh.triangles) {
    bool moved[3];
    for (int c = 0; c < 3; ++c) moved[c] = blended[t[c]] != images[t[c]];
    if (moved[0] == moved[1] && moved[1] == moved[2]) continue;  // one weight (or all images)
    ++mixed;
    const glm::dvec3 i0(images[t.x]), i1(images[t.y]), i2(images[t.z]);
    const glm::dvec3 b0(blended[t.x]), b1(blended[t.y]), b2(blended[t.z]);
    const glm::dvec3 image_normal = glm::cross(i1 - i0, i2 - i0);
    if (glm::dot(glm::cross(b1 - b0, b2 - b0), image_normal) <
        0.25 * glm::dot(image_normal, image_normal))
      ++collapsed;
  }
  std::printf("cow 32 relax: %zu triangles with corners blended apart, %zu collapsed\n", mixed,
              collapsed);
  EXPECT_GT(mixed, 100u) << "the blend no longer reaches the cow's subdivided mesh";
  EXPECT_EQ(collapsed, 0u);
}

// A mesh in patches that share positions but not vertices (the teapot's Bezier patches) maps as
// the welded mesh does: its seams are no boundary whose vertices stay put. The sphere cut in two
// at x = 0, the vertices of one half's triangles copied, gets the welded sphere's coordinates
// exactly, the copies those of their originals.
TEST(PolycubeCoordinates, PatchSeamsMapAsTheWeldedMesh) {
  const Scene scene("sphere", 16);
  const Mesh& mesh = scene.mesh;
  Mesh patches = mesh;
  const uint32_t count = uint32_t(mesh.positions.size());
  patches.positions.insert(patches.positions.end(), mesh.positions.begin(), mesh.positions.end());
  size_t cut = 0;
  for (glm::uvec3& t : patches.triangles) {
    const glm::vec3 centroid = mesh.positions[t.x] + mesh.positions[t.y] + mesh.positions[t.z];
    if (centroid.x > 0.0f) t += glm::uvec3(count), ++cut;
  }
  ASSERT_GT(cut, 0u);
  ASSERT_LT(cut, mesh.triangles.size());
  const PolycubeCoordinatesOptions full = coordinatesOptionsFor(Optimization::Full);
  const std::vector<glm::vec3> welded = optimizePolycubeCoordinates(mesh, scene.tables, full);
  const std::vector<glm::vec3> cut_apart = optimizePolycubeCoordinates(patches, scene.tables, full);
  ASSERT_EQ(cut_apart.size(), 2 * welded.size());
  for (uint32_t v = 0; v < count; ++v) {
    EXPECT_EQ(cut_apart[v], welded[v]) << "vertex " << v;
    EXPECT_EQ(cut_apart[count + v], welded[v]) << "copy of vertex " << v;
  }
}

// Boundary vertices move like the others (a free boundary): on the teapot (its lid's rim, the
// spout's mouth) a boundary kept at its projections leaves thin triangles along it collapsed
// where the rim is a wall over a face (measured here at 32 with full: anisotropy mean / p95 /
// compressed area 1.99 / 1.83 / 0.72% kept, 1.35 / 1.57 / 0.10% free; 1.25 / 1.56 / 0.01% free
// with the repair of near collapses).
TEST(PolycubeCoordinates, FreeBoundariesKeepTheTeapotsRimsUncollapsed) {
  const Scene scene("teapot", 32);
  const Subdivided subdivided(scene, kFullSubdivisionEdge);
  const std::vector<glm::vec3> positions = optimizePolycubeCoordinates(
      subdivided.mesh, subdivided.tables, coordinatesOptionsFor(Optimization::Full));
  const Distortion d =
      measure(subdivided.mesh, subdivided.tables, positions, scene.asset.grid.cube_size);
  std::printf("teapot 32 full: anisotropy mean %.3f, p95 %.3f, compressed %.4f\n",
              d.anisotropy_mean, d.anisotropy_p95, d.compressed);
  EXPECT_LE(d.anisotropy_p95, 1.7);
  EXPECT_LE(d.compressed, 0.002);
}

// --optimize full maps the mesh subdivided to edges of kFullSubdivisionEdge cubes. It meets
// every distortion goal of the low-distortion mapping on meshes whose triangles are about a
// cube or more, where the coordinates of the mesh itself cannot follow the polycube surface
// (bunny: edges of 0.9 cubes at 32, sphere: 2.4), on the wingnut's plates and rims and on an
// open box (measured, mean / p95 / compressed / area scale: bunny 1.22 / 1.55 / 0.00% /
// 0.88..2.32; sphere 1.23 / 1.49 / 0% / 0.92..2.30; wingnut 1.21 / 1.58 / 0.00% /
// 0.83..2.03; cube_no_bottom 1.00 / 1.00 / 0.01% / 1.00..1.00).
class SubdividedCoordinates : public ::testing::TestWithParam<std::string> {};

TEST_P(SubdividedCoordinates, FullMeetsEveryDistortionGoal) {
  const std::string& name = GetParam();
  const Scene scene(name, 32);
  const Subdivided subdivided(scene, kFullSubdivisionEdge);
  const Mesh& mesh = subdivided.mesh;
  const PolycellTables& tables = subdivided.tables;
  PolycubeCoordinatesStats stats;
  const std::vector<glm::vec3> positions =
      optimizePolycubeCoordinates(mesh, tables, coordinatesOptionsFor(Optimization::Full), &stats);
  EXPECT_EQ(stats.unmapped_vertices, 0u);
  const Distortion raw = measure(mesh, tables, {}, scene.asset.grid.cube_size);
  const Distortion d = measure(mesh, tables, positions, scene.asset.grid.cube_size);
  std::printf(
      "%s 32 subdivided (%zu vertices, %.1f ms): anisotropy mean %.3f -> %.3f, p95 %.3f -> "
      "%.3f; area scale p05 %.3f, p95 %.3f; compressed %.4f -> %.4f\n",
      name.c_str(), mesh.positions.size(), stats.milliseconds, raw.anisotropy_mean,
      d.anisotropy_mean, raw.anisotropy_p95, d.anisotropy_p95, d.scale_p05, d.scale_p95,
      raw.compressed, d.compressed);
  expectDistortionGoals(d);
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, SubdividedCoordinates,
                         ::testing::Values("bunny", "sphere", "wingnut", "cube_no_bottom"));

TEST(PolycubeCoordinatesOptions, OutOfRangeIsRefusedWithTheValue) {
  const Scene scene("sphere", 8);
  const Mesh& mesh = scene.mesh;
  const PolycellTables& tables = scene.tables;
  auto refused = [&](PolycubeCoordinatesOptions options, const std::string& message) {
    try {
      optimizePolycubeCoordinates(mesh, tables, options);
      ADD_FAILURE() << "accepted: " << message;
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(message), std::string::npos) << error.what();
    }
  };
  PolycubeCoordinatesOptions options;
  options.iterations = -1;
  refused(options, "relaxation iterations must be in [0, 10000], not -1");
  options = {};
  options.step = 0.0;
  refused(options, "relaxation step must be in (0, 2)");
  options.step = 2.0;
  refused(options, "relaxation step must be in (0, 2)");
  options = {};
  options.refinement_sweeps = 10001;
  refused(options, "refinement sweeps must be in [0, 10000], not 10001");
  options = {};
  options.repair_passes = -1;
  refused(options, "repair passes must be in [0, 100], not -1");
  options = {};
  options.repair_step_cost = std::nan("");
  refused(options, "repair step cost must be >= 0");
  options = {};
  options.refinement_max_step = 0.0;
  refused(options, "refinement step bound must be positive");
  options = {};
  options.threads = -2;
  refused(options, "relaxation threads must be >= 0, not -2");
  options = {};
  options.max_scale = 0.5;
  refused(options, "scale bounds");
  EXPECT_THROW(parseOptimization("fast"), Error);
  EXPECT_EQ(parseOptimization("full"), Optimization::Full);
  EXPECT_EQ(optimizationName(Optimization::Full), "full");
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, PolycubeCoordinates,
                         ::testing::Combine(::testing::Values("spot", "bunny", "sphere", "teapot"), ::testing::Values(32)),
                         [](const auto& test_info) {
                           return std::get<0>(test_info.param) + "_" + std::to_string(std::get<1>(test_info.param));
                         });

}  // namespace
}  // namespace polytile
