// The polycell lookup tables and the CPU reference mapper: every sample of a real mesh maps onto
// a real polycube face, through the face's frame and tile, and the mapping is continuous across
// cell faces with mixed cubes.
#include <algorithm>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "eval/surface_sampling.h"
#include "mapping/cell_projection.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "support/test_support.h"
#include "wang/edge_colouring.h"

namespace polytile {
namespace {

struct Built {
  Mesh mesh;
  PolytileAsset asset;
  PolycellTables tables;
};

const Built& built(const std::string& name, int resolution) {
  static std::map<std::pair<std::string, int>, Built> cache;
  auto found = cache.find({name, resolution});
  if (found != cache.end()) return found->second;
  Built b;
  b.mesh = test::loadSharedMesh(name);
  const Image texture = loadImage(test::sharedAsset("textures/gimp-walnut.png"));
  BuildOptions options;
  options.polycube.grid.resolution = resolution;
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.tiles.tile_size = 32;
  options.tiles.synthesis.method = Synthesis::Quilt;
  const BuildReport report = runBuildPipeline(b.mesh, texture, options, nullptr);
  b.asset = makeAsset(b.mesh, report, options);
  b.tables = buildPolycellTables(b.asset, &b.mesh);
  return cache.emplace(std::make_pair(name, resolution), std::move(b)).first->second;
}

TEST(PolycellMap, ConfigWordsDescribeTheTable) {
  for (int p = 0; p < 256; ++p) {
    const uint8_t pattern = uint8_t(p);
    const uint32_t word = polycellConfigWord(pattern);
    EXPECT_EQ(word & ~gpu::kPolytileRecordConfigMask, 0u)
        << "pattern " << p << " overflows its record bits";
    const CellConfig& config = cellConfig(pattern);
    EXPECT_EQ(word & gpu::kPolytileConfigClassMask, uint32_t(config.cell_class));
    EXPECT_EQ((word >> gpu::kPolytileConfigComplementBit) & 1u, config.complement ? 1u : 0u);
    const glm::mat<3, 3, int>& m = cubeSymmetries()[config.symmetry].matrix;
    for (int column = 0; column < 3; ++column) {
      const uint32_t code = (word >> (gpu::kPolytileConfigSymmetryShift + 3 * column)) & 7u;
      glm::ivec3 decoded(0);
      decoded[int(code & 3u)] = (code & 4u) ? -1 : 1;
      EXPECT_EQ(decoded, m[column]) << "pattern " << p << " column " << column;
    }
    const uint32_t mask = word >> gpu::kPolytileConfigFaceletShift;
    EXPECT_EQ(std::popcount(mask), int(config.facelets)) << "pattern " << p;
  }
}

// The mapped point lies on the face the tables name, at the face coordinates reported.
void expectOnFace(const Built& b, const PolycellPoint& point) {
  const PolycubeSurface::Face& face = b.asset.surface.faces[point.face];
  const int axis = directionAxis(face.direction);
  const double plane = face.cube[axis] + (directionSign(face.direction) > 0 ? 1.0 : 0.0);
  EXPECT_NEAR(point.surface[axis], plane, 1e-9);
  for (int a = 0; a < 3; ++a) {
    if (a == axis) continue;
    EXPECT_GE(point.surface[a], face.cube[a] - 1e-9);
    EXPECT_LE(point.surface[a], face.cube[a] + 1.0 + 1e-9);
  }
  const FaceFrame frame = faceFrame(face.direction, b.asset.parameters.up_axis);
  // Reconstruct the point from its face coordinates.
  glm::dvec3 corner(face.cube);
  for (int a = 0; a < 3; ++a) {
    if (a == axis) corner[a] = plane;
    else if (frame.u[a] < 0 || frame.v[a] < 0) corner[a] += 1.0;
  }
  const glm::dvec3 rebuilt = corner + point.face_uv.x * glm::dvec3(frame.u) + point.face_uv.y * glm::dvec3(frame.v);
  EXPECT_LT(glm::length(rebuilt - point.surface), 1e-9);
  EXPECT_EQ(point.tile, b.asset.faces[point.face].tile);
  EXPECT_EQ(point.rotation, b.asset.faces[point.face].rotation);
}

// At resolution 128 the tables follow the surface, not the grid volume: bricks exist only
// around surface cells, so bytes per surface face stay bounded and far below one word per
// lattice vertex.
// The tile frame of a facelet word takes a point of the face to the same stored tile coordinates
// as the face's frame turned by the rotation (the CPU reference's way), for every face direction,
// up axis and rotation.
TEST(PolycellMap, TileFrameWordsTurnFaceCoordinatesLikeTheRotation) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> offset(-0.5, 0.5);
  for (int d = 0; d < 6; ++d)
    for (int up = 0; up < 3; ++up)
      for (int rotation = 0; rotation < 4; ++rotation) {
        const Direction direction = Direction(d);
        const uint32_t tile = 12345u + uint32_t(d);
        const uint32_t word = faceletTileWord(tile, rotation, direction, up);
        EXPECT_EQ(word & gpu::kPolytileTileMask, tile);
        EXPECT_EQ(word >> gpu::kPolytileRotationShift, uint32_t(rotation));
        const uint32_t frame = word >> gpu::kPolytileTileFrameShift;
        const int axis_u = int(frame & 3u), axis_v = int((frame >> 3) & 3u);
        ASSERT_LT(axis_u, 3);
        ASSERT_LT(axis_v, 3);
        const FaceFrame face = faceFrame(direction, up);
        for (int i = 0; i < 20; ++i) {
          // A point of the face from its solid cube's centre.
          glm::dvec3 p(offset(random), offset(random), offset(random));
          p[directionAxis(direction)] = 0.5 * directionSign(direction);
          glm::dvec2 t(glm::dot(glm::dvec3(face.u), p) + 0.5,
                       glm::dot(glm::dvec3(face.v), p) + 0.5);
          for (int r = 0; r < rotation; ++r) t = glm::dvec2(1.0 - t.y, t.x);
          const glm::dvec2 framed(0.5 + ((frame & 4u) ? -p[axis_u] : p[axis_u]),
                                  0.5 + ((frame & 32u) ? -p[axis_v] : p[axis_v]));
          EXPECT_NEAR(framed.x, t.x, 1e-12)
              << "direction " << d << " up " << up << " rotation " << rotation;
          EXPECT_NEAR(framed.y, t.y, 1e-12)
              << "direction " << d << " up " << up << " rotation " << rotation;
        }
      }
  EXPECT_THROW(faceletTileWord(gpu::kPolytileTileMask + 1u, 0, Direction::PosX, 1), Error);
}

TEST(PolycellMap, TablesScaleWithTheSurface) {
  const Mesh mesh = test::loadSharedMesh("bunny");
  double coarse_per_face = 0.0;
  for (int resolution : {32, 128}) {
    PolycubePipelineOptions options;
    options.grid.resolution = resolution;
    options.voxelizer = Voxelizer::Cpu;
    const Polycube polycube = runPolycubePipeline(mesh, options, nullptr).polycube;
    const PolycellTables tables = polycubeTables(polycube, mesh);
    const double per_face = double(tables.stats.bytes) / double(polycube.surface.faces.size());
    std::printf("bunny %d: %zu faces, %llu table bytes (%.1f per face), dense grid %llu bytes\n",
                resolution, polycube.surface.faces.size(), (unsigned long long)tables.stats.bytes,
                per_face, (unsigned long long)tables.stats.dense_bytes);
    EXPECT_LT(per_face, 400.0);
    // Volume-bound storage would grow ~4x per face from 32 to 128 (faces ~ n^2, volume ~ n^3).
    if (resolution == 32) {
      coarse_per_face = per_face;
    } else {
      EXPECT_LT(per_face, 1.2 * coarse_per_face);
    }
  }
}

class PolycellMapOnMesh : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(PolycellMapOnMesh, EverySampleMapsOntoItsFace) {
  const auto& [name, resolution] = GetParam();
  const Built& b = built(name, resolution);
  const auto samples = sampleSurface(b.mesh, 20000, 7);
  size_t unmapped = 0, fallback = 0;
  for (const SurfaceSample& sample : samples) {
    const PolycellPoint point = mapPoint(b.tables, sample.position);
    if (!point.mapped()) {
      ++unmapped;
      continue;
    }
    if (point.kind != PolycellKind::Direct) ++fallback;
    expectOnFace(b, point);
    EXPECT_TRUE(glm::all(glm::greaterThanEqual(point.tile_uv, glm::dvec2(0.0))) &&
                glm::all(glm::lessThanEqual(point.tile_uv, glm::dvec2(1.0))));
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_EQ(unmapped, 0u);
  RecordProperty("fallback_fraction", std::to_string(double(fallback) / double(samples.size())));
}

// The surface-only mapping (what the polycube coordinates' sweeps call) is mapPoint without
// the face, tile and Jacobian: the same cell, target, point and facelet, bit for bit, also on
// the thin parts' other side. Points off the surface too (the sweeps move vertices off it).
TEST_P(PolycellMapOnMesh, SurfacePointIsMapPointsSurfacePoint) {
  const auto& [name, resolution] = GetParam();
  const Built& b = built(name, resolution);
  const auto samples = sampleSurface(b.mesh, 20000, 11);
  const double cube = 1.0 / double(b.tables.uniforms.origin.w);
  size_t other_side = 0, mapped = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const SurfaceSample& sample = samples[i];
    const double offset = (double(i % 7) - 3.0) * 0.1 * cube;
    const glm::dvec3 position = sample.position + offset * sample.normal;
    for (const glm::dvec3& normal : {glm::dvec3(0.0), sample.normal}) {
      const PolycellPoint full = mapPoint(b.tables, position, normal);
      const PolycellPoint surface = mapSurfacePoint(b.tables, position, normal);
      ASSERT_EQ(surface.kind, full.kind) << "sample " << i;
      if (!full.mapped()) continue;
      ++mapped;
      other_side += full.other_side;
      EXPECT_EQ(surface.cell, full.cell);
      EXPECT_EQ(surface.target, full.target);
      EXPECT_EQ(surface.cell_class, full.cell_class);
      EXPECT_EQ(surface.surface, full.surface);
      EXPECT_EQ(surface.facelet_axis, full.facelet_axis);
      EXPECT_EQ(surface.facelet_normal, full.facelet_normal);
      EXPECT_EQ(surface.other_side, full.other_side);
      if (::testing::Test::HasFailure()) return;
    }
  }
  EXPECT_GT(mapped, samples.size());
  RecordProperty("other_side", std::to_string(other_side));
}

// The Jacobians of a few points (what the polycube coordinates' refinement and repair map) are
// mapPoint's, bit for bit, where the later points share the first's flat cell and where they do
// not, also on the thin parts' other side and off the surface.
TEST_P(PolycellMapOnMesh, PointJacobiansAreMapPointsJacobians) {
  const auto& [name, resolution] = GetParam();
  const Built& b = built(name, resolution);
  const auto samples = sampleSurface(b.mesh, 6000, 12);
  const double cube = 1.0 / double(b.tables.uniforms.origin.w);
  size_t shared_cell = 0, points = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const SurfaceSample& sample = samples[i];
    // A small triangle's worth of points around the sample, some a cell apart, some off it.
    glm::dvec3 positions[4];
    for (int k = 0; k < 4; ++k) {
      const double spread = (k == 3 ? 0.6 : 0.1) * cube;
      positions[k] = sample.position + (double(i % 5) - 2.0) * 0.1 * cube * sample.normal +
                     spread * glm::dvec3(k == 1, k == 2, k == 3);
    }
    // No normal, the surface's, and one along the surface (its faces found face neither way: the
    // slab band's test decides).
    const glm::dvec3 along = glm::cross(sample.normal, glm::dvec3(0.6, 0.0, 0.8));
    for (const glm::dvec3& normal : {glm::dvec3(0.0), sample.normal, along}) {
      PointJacobian jacobians[4];
      mapPointJacobians(b.tables, positions, normal, jacobians);
      const PolycellPoint first = mapPoint(b.tables, positions[0], normal);
      for (int k = 0; k < 4; ++k) {
        const PolycellPoint full = mapPoint(b.tables, positions[k], normal);
        ASSERT_EQ(jacobians[k].kind, full.kind) << "sample " << i << " point " << k;
        if (!full.mapped()) continue;
        ++points;
        shared_cell += k > 0 && full.cell == first.cell && full.cell_class == CellClass::Flat4b;
        ASSERT_EQ(jacobians[k].face_jacobian, full.face_jacobian)
            << "sample " << i << " point " << k;
      }
    }
  }
  EXPECT_GT(points, samples.size());
  EXPECT_GT(shared_cell, samples.size() / 4) << "few points share the first's flat cell";
  PointJacobian one[1];
  const glm::dvec3 two[2] = {samples[0].position, samples[1].position};
  EXPECT_THROW(mapPointJacobians(b.tables, two, glm::dvec3(0.0), one), Error);
}

// Points 1e-4 cube apart across a cell face whose four cubes are mixed map to the same surface
// point. Where the two faces' rules disagree at a cell edge no projection can be continuous
// (docs/projections.md): turning around the edge at distance d the image must travel ~0.7 cube
// along an arc of length ~pi d / 2, so the jump of a pair straddling the face near it is at
// least ~0.45 * 1e-4 / d. The test asserts the 1e-3 from 0.1 cube away and the blow-up
// bound K * 1e-4 / d (K = 2, 8 for 6b, as the projection tests) from 0.05 on, and reports the
// share of pairs within 1e-3 at 0.05 per class pair.
TEST_P(PolycellMapOnMesh, ContinuousAcrossMixedCellFaces) {
  const auto& [name, resolution] = GetParam();
  const Built& b = built(name, resolution);
  const Occupancy& occupancy = b.asset.occupancy;
  const auto samples = sampleSurface(b.mesh, 100000, 11);
  std::mt19937_64 random(3);
  constexpr double kStep = 1e-4;
  struct PairStats {
    size_t pairs = 0, within = 0;
    double worst = 0.0;
  };
  std::map<std::string, PairStats> by_classes;
  size_t pairs = 0;
  for (const SurfaceSample& sample : samples) {
    const glm::dvec3 g = b.asset.grid.toGrid(sample.position);
    // Move the sample onto the nearest cell face along a random axis, then straddle it.
    const int axis = int(random() % 3);
    glm::dvec3 on_face = glm::floor(g + 0.5);
    on_face[axis] = std::floor(g[axis]) + 0.5;
    for (int k = 0; k < 3; ++k)
      if (k != axis) on_face[k] = g[k];
    glm::ivec3 v0 = glm::ivec3(glm::floor(g + 0.5));
    v0[axis] = int(std::floor(g[axis]));
    // The four cubes around the face: v0's octants on the + side of the axis.
    int solid = 0;
    for (int c = 0; c < 8; ++c)
      if ((c >> axis) & 1) solid += occupancy.at(v0 - 1 + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1));
    if (solid == 0 || solid == 4) continue;
    double d = 1.0;  // distance to the face's edges, on which the singular sets lie
    for (int k = 0; k < 3; ++k)
      if (k != axis) d = std::min(d, 0.5 - std::fabs(on_face[k] - v0[k]));
    if (d < 0.05) continue;
    glm::dvec3 a = on_face, c = on_face;
    a[axis] -= 0.5 * kStep;
    c[axis] += 0.5 * kStep;
    const PolycellPoint pa = mapPoint(b.tables, b.asset.grid.toWorld(a));
    const PolycellPoint pc = mapPoint(b.tables, b.asset.grid.toWorld(c));
    if (pa.kind != PolycellKind::Direct || pc.kind != PolycellKind::Direct) continue;
    ++pairs;
    const double jump = glm::length(pa.surface - pc.surface);
    std::string key = std::string(cellClassName(pa.cell_class)) + "|" + std::string(cellClassName(pc.cell_class));
    if (pa.cell_class > pc.cell_class)
      key = std::string(cellClassName(pc.cell_class)) + "|" + std::string(cellClassName(pa.cell_class));
    PairStats& stats = by_classes[key];
    ++stats.pairs;
    stats.within += jump <= 1e-3;
    stats.worst = std::max(stats.worst, jump);
    const bool stair = pa.cell_class == CellClass::Stair6b || pc.cell_class == CellClass::Stair6b;
    const double bound = d >= 0.1 ? 1e-3 : std::max(1e-3, (stair ? 8.0 : 2.0) * kStep / d);
    EXPECT_LE(jump, bound) << key << " at distance " << d << " from the face's edges, cells "
                           << pa.cell.x << "," << pa.cell.y << "," << pa.cell.z;
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_GT(pairs, 1000u);
  std::string report;
  for (const auto& [key, stats] : by_classes)
    report += key + ": " + std::to_string(stats.pairs) + " pairs, " +
              std::to_string(100.0 * double(stats.within) / double(stats.pairs)) + "% within 1e-3, worst " +
              std::to_string(stats.worst) + "; ";
  RecordProperty("continuity", report);
  std::printf("%s_%d continuity: %s\n", name.c_str(), resolution, report.c_str());
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, PolycellMapOnMesh,
                         ::testing::Combine(::testing::Values("sphere", "bunny", "spot", "teapot", "torus"),
                                            ::testing::Values(16, 32)),
                         [](const auto& test_info) {
                           return std::get<0>(test_info.param) + "_" + std::to_string(std::get<1>(test_info.param));
                         });

// The records' slab bits let the include skip the slab band's second mapping: they must be set
// wherever the reference gives that mapping weight outside the thin-part rule (else the
// include would lose the fade), and off most of the band where the mesh has no slabs (else
// they would skip nothing).
// thinPartTriangles: no sample on a triangle it leaves out gives the cell across weight, with
// the normal the renderer interpolates (vertexNormals); and it leaves most of spot's out.
TEST(PolycellMap, ThinPartTrianglesHoldEveryBlendedSample) {
  for (const char* name : {"penguin", "spot"}) {
    const Built& b = built(name, 32);
    const std::vector<uint8_t> needs = thinPartTriangles(b.tables, b.mesh);
    ASSERT_EQ(needs.size(), b.mesh.triangles.size());
    const std::vector<glm::vec3> normals = vertexNormals(b.mesh);
    const auto samples = sampleSurface(b.mesh, 40000, 17);
    size_t weighted = 0, weighted_in_flagged = 0;
    for (const SurfaceSample& sample : samples) {
      const glm::uvec3 triangle = b.mesh.triangles[sample.triangle];
      const glm::dvec2 w = sample.barycentric;
      const glm::dvec3 normal = (1.0 - w.x - w.y) * glm::dvec3(normals[triangle.x]) +
                                w.x * glm::dvec3(normals[triangle.y]) +
                                w.y * glm::dvec3(normals[triangle.z]);
      const ThinPartBlend blend = mapPointBlend(b.tables, sample.position, normal);
      if (!(blend.across_weight > 0.0)) continue;
      ++weighted;
      weighted_in_flagged += needs[sample.triangle];
      EXPECT_TRUE(needs[sample.triangle]) << name << ": triangle " << sample.triangle
                                          << " left out, weight " << blend.across_weight;
    }
    const size_t flagged = size_t(std::count(needs.begin(), needs.end(), uint8_t(1)));
    std::printf("%s 32: %zu of %zu triangles may blend; %zu of %zu samples weigh the cell across\n",
                name, flagged, needs.size(), weighted, samples.size());
    EXPECT_EQ(weighted_in_flagged, weighted) << name;
    // Measured: penguin 2027 of 6720 (thin flippers and wings), spot 1650 of 23062.
    EXPECT_LT(double(flagged), (std::string(name) == "penguin" ? 0.4 : 0.1) * double(needs.size()))
        << name;
    if (std::string(name) == "penguin") {
      EXPECT_GT(weighted, 100u) << "no thin part seen";
    }
  }
  const Built& b = built("spot", 32);
  EXPECT_THROW(thinPartTriangles(b.tables, b.mesh, std::vector<glm::vec3>(3)), Error);
}

// triangleCases: a triangle is ThinPart exactly where thinPartTriangles flags it; every sample
// (points inside, and the triangle's corners) on a FlatCells triangle maps through a direct
// record of a Flat4b cell, on a DirectCells one through a direct record of no Stair6b cell, as
// the pipelines specialized to them assume. Both cheap cases hold much of spot.
TEST(PolycellMap, TriangleCasesHoldTheirSamples) {
  for (const char* name : {"spot", "penguin", "teapot"}) {
    const Built& b = built(name, 32);
    const std::vector<TriangleCase> cases = triangleCases(b.tables, b.mesh);
    const std::vector<uint8_t> thin_parts = thinPartTriangles(b.tables, b.mesh);
    ASSERT_EQ(cases.size(), b.mesh.triangles.size());
    size_t count[kTriangleCaseCount] = {};
    for (size_t t = 0; t < cases.size(); ++t) {
      ++count[int(cases[t])];
      ASSERT_EQ(cases[t] == TriangleCase::ThinPart, thin_parts[t] != 0)
          << name << ", triangle " << t;
    }
    std::vector<glm::dvec3> points;
    std::vector<uint32_t> triangle_of;
    for (const SurfaceSample& sample : sampleSurface(b.mesh, 40000, 23)) {
      points.push_back(sample.position);
      triangle_of.push_back(sample.triangle);
    }
    for (size_t t = 0; t < b.mesh.triangles.size(); t += 7)
      for (int corner = 0; corner < 3; ++corner) {
        points.push_back(glm::dvec3(b.mesh.positions[b.mesh.triangles[t][corner]]));
        triangle_of.push_back(uint32_t(t));
      }
    size_t checked = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const TriangleCase c = cases[triangle_of[i]];
      if (c != TriangleCase::FlatCells && c != TriangleCase::DirectCells) continue;
      const PolycellPoint point = mapPoint(b.tables, points[i]);
      if (!point.mapped()) continue;
      ++checked;
      ASSERT_EQ(point.kind, PolycellKind::Direct) << name << ", triangle " << triangle_of[i];
      if (c == TriangleCase::FlatCells)
        ASSERT_EQ(point.cell_class, CellClass::Flat4b) << name << ", triangle " << triangle_of[i];
      else
        ASSERT_NE(point.cell_class, CellClass::Stair6b) << name << ", triangle " << triangle_of[i];
    }
    std::printf(
        "%s 32: triangles by case (flat, direct, any, thin part) %zu %zu %zu %zu; %zu points "
        "checked\n",
        name, count[0], count[1], count[2], count[3], checked);
    EXPECT_GT(checked, 1000u) << name;
    if (std::string(name) == "spot") {
      // Measured: 5,665 flat and most of the rest direct.
      EXPECT_GT(double(count[0]), 0.15 * double(cases.size()));
      EXPECT_GT(double(count[0] + count[1]), 0.8 * double(cases.size()));
    }
  }
  const Built& b = built("spot", 32);
  EXPECT_THROW(triangleCases(b.tables, b.mesh, std::vector<glm::vec3>(3)), Error);
}

TEST(PolycellMap, SlabBitsCoverEveryWeightedSlabBandSample) {
  for (const char* name : {"penguin", "spot"}) {
    const Built& b = built(name, 32);
    const auto samples = sampleSurface(b.mesh, 40000, 13);
    size_t band = 0, band_slab = 0, weighted = 0;
    for (const SurfaceSample& sample : samples) {
      const ThinPartBlend blend = mapPointBlend(b.tables, sample.position, sample.normal);
      const PolycellPoint& own = blend.own;
      ASSERT_TRUE(own.mapped()) << name;
      const double away = glm::dot(own.facelet_normal, sample.normal);
      if (away < -double(gpu::kPolytileAwayNear)) continue;  // the thin-part rule's own lanes
      if (!blend.slab_band) continue;
      ++band;
      band_slab += own.slab_across;
      if (blend.across_weight > 0.0) {
        ++weighted;
        EXPECT_TRUE(own.slab_across) << name << ": weighted band sample at cell " << own.cell.x
                                     << " " << own.cell.y << " " << own.cell.z;
      }
    }
    std::printf(
        "%s 32: %zu of %zu samples in the slab band, %zu of them with the slab bit, %zu "
        "weighted\n",
        name, band, samples.size(), band_slab, weighted);
    EXPECT_GT(band, samples.size() / 200) << name;
    if (std::string(name) == "penguin") {
      EXPECT_GT(weighted, 0u) << "no slab seen";  // its flippers: half the band is slab
    } else {
      EXPECT_LT(band_slab, band / 3) << name;  // 186 of 1089 measured
    }
  }
}

}  // namespace
}  // namespace polytile
