// Polycube construction: fill, correction, manifold repair and surface, on hand-made cases with
// known answers and on every shared mesh.
#include <map>

#include <gtest/gtest.h>

#include "core/grid.h"
#include "polycube/polycube.h"
#include "support/test_support.h"
#include "voxelize/triangle_clip.h"
#include "voxelize/voxelize.h"

namespace polytile {
namespace {

Polycube polycubeOf(const Mesh& mesh, int resolution, PolycubeOptions options = {}) {
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
  return buildPolycube(mesh, grid, voxelizeReference(snapToLattice(mesh, grid), grid), options);
}

// Every edge joins exactly two faces and every vertex is manifold.
void expectManifold(const Polycube& polycube, const std::string& what) {
  EXPECT_EQ(polycube.stats.nonmanifold_vertices, 0u) << what;
  for (const PolycubeSurface::Vertex& vertex : polycube.surface.vertices)
    ASSERT_TRUE(isManifoldPattern(vertex.pattern)) << what;
  for (const PolycubeSurface::Edge& edge : polycube.surface.edges) {
    ASSERT_NE(edge.faces[1], PolycubeSurface::kNoFace) << what;
    ASSERT_EQ(edge.extra_faces, 0u) << what;
  }
}

TEST(Polycube, BoxOnGridPlanesIsExactlyItsCubes) {
  const int n = 8;
  const Mesh box = test::axisAlignedBox({0, 0, 0}, {2, 2, 2});
  for (Correction correction : {Correction::Thesis, Correction::CentreInside}) {
    const Polycube polycube = polycubeOf(box, n, {.correction = correction});
    EXPECT_EQ(polycube.stats.cubes, uint64_t(n * n * n)) << correctionName(correction);
    for (int z = 0; z < n + 4; ++z)
      for (int y = 0; y < n + 4; ++y)
        for (int x = 0; x < n + 4; ++x) {
          const bool inside = x >= 2 && x < n + 2 && y >= 2 && y < n + 2 && z >= 2 && z < n + 2;
          ASSERT_EQ(polycube.occupancy.at({x, y, z}), inside);
        }
    EXPECT_EQ(polycube.surface.faces.size(), size_t(6 * n * n));
    EXPECT_EQ(polycube.surface.eulerCharacteristic(), 2);
    EXPECT_EQ(polycube.stats.model_area_in_trivial_cells, 0.0);
    EXPECT_EQ(polycube.stats.unmapped_surface_vertices, 0u);
    expectManifold(polycube, "box");
  }
  // Without correction the polycube keeps the touched shell: one cube thicker on every side.
  EXPECT_EQ(polycubeOf(box, n, {.correction = Correction::None}).stats.cubes,
            uint64_t((n + 2) * (n + 2) * (n + 2)));
}

TEST(Polycube, SurfaceOfOneCube) {
  Occupancy occupancy({3, 3, 3});
  occupancy.solid[occupancy.index({1, 1, 1})] = 1;
  const PolycubeSurface surface = extractSurface(occupancy);
  EXPECT_EQ(surface.faces.size(), 6u);
  EXPECT_EQ(surface.edges.size(), 12u);
  EXPECT_EQ(surface.vertices.size(), 8u);
  EXPECT_EQ(surface.eulerCharacteristic(), 2);
  // Faces wind counter-clockwise seen from outside: (v1 - v0) x (v3 - v0) points outward.
  for (const PolycubeSurface::Face& face : surface.faces) {
    const glm::ivec3 p0 = surface.vertices[face.vertices[0]].lattice;
    const glm::ivec3 p1 = surface.vertices[face.vertices[1]].lattice;
    const glm::ivec3 p3 = surface.vertices[face.vertices[3]].lattice;
    const glm::ivec3 normal = glm::ivec3(glm::cross(glm::vec3(p1 - p0), glm::vec3(p3 - p0)));
    glm::ivec3 outward(0);
    outward[directionAxis(face.direction)] = directionSign(face.direction);
    EXPECT_EQ(normal, outward);
  }
}

TEST(Polycube, RepairJoinsCubesThatTouchOnlyAlongAnEdgeOrACorner) {
  Occupancy edge_contact({4, 4, 4});
  edge_contact.solid[edge_contact.index({1, 1, 1})] = 1;
  edge_contact.solid[edge_contact.index({2, 2, 1})] = 1;
  EXPECT_EQ(repairManifold(edge_contact), 1u);
  Occupancy corner_contact({4, 4, 4});
  corner_contact.solid[corner_contact.index({1, 1, 1})] = 1;
  corner_contact.solid[corner_contact.index({2, 2, 2})] = 1;
  EXPECT_EQ(repairManifold(corner_contact), 2u);
  for (const Occupancy* occupancy : {&edge_contact, &corner_contact}) {
    const PolycubeSurface surface = extractSurface(*occupancy);
    EXPECT_EQ(surface.eulerCharacteristic(), 2);
    for (const PolycubeSurface::Vertex& vertex : surface.vertices)
      EXPECT_TRUE(isManifoldPattern(vertex.pattern));
    for (const PolycubeSurface::Edge& edge : surface.edges) {
      EXPECT_NE(edge.faces[1], PolycubeSurface::kNoFace);
      EXPECT_EQ(edge.extra_faces, 0u);
    }
  }
}

TEST(Polycube, TriangleSmallerThanACube) {
  Mesh mesh;
  mesh.positions = {{0.1f, 0.1f, 0.1f}, {0.4f, 0.15f, 0.12f}, {0.2f, 0.35f, 0.18f}};
  mesh.triangles = {{0, 1, 2}};
  const Grid grid = makeGrid(meshBounds(mesh), {.cube_size = 1.0});
  const Voxels voxels = voxelizeReference(snapToLattice(mesh, grid), grid);
  // Its bounding box's minimum corner, vertex 0, lies on lattice vertex (2,2,2) by the grid's
  // construction, so it touches the 8 cubes around that vertex and no other.
  EXPECT_EQ(voxels.cubes.count(), 8u);
  for (int corner = 0; corner < 8; ++corner)
    EXPECT_TRUE(voxels.cubes.test(1 + (corner & 1), 1 + (corner >> 1 & 1), 1 + (corner >> 2 & 1)));
  const Polycube polycube = buildPolycube(mesh, grid, voxels, {.correction = Correction::None});
  EXPECT_EQ(polycube.stats.cubes, 8u);
  EXPECT_EQ(polycube.surface.faces.size(), 24u);
}

// A sheet a third of a cube thick, slanted through the grid at 32 cubes: the thinning leaves a
// staircase of cubes meeting at edges, which the manifold repair alone would join into a lace
// with handles (Euler characteristic -28); the guarded correction keeps it one surface.
TEST(Polycube, ThinSlantedSheetStaysOneSurface) {
  const Mesh mesh = test::tiltedPlate(0.3f / 32.0f, 48, 20.0f, 10.0f);
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = 32});
  const Voxels voxels = voxelizeReference(snapToLattice(mesh, grid), grid);
  const Polycube guarded = buildPolycube(mesh, grid, voxels);
  EXPECT_TRUE(guarded.stats.guarded_correction);
  EXPECT_EQ(guarded.surface.eulerCharacteristic(), 2);
  EXPECT_EQ(guarded.stats.nonmanifold_vertices, 0u);
  const Polycube unguarded = buildPolycube(mesh, grid, voxels, {.guard_thin_sheets = false});
  EXPECT_FALSE(unguarded.stats.guarded_correction);
  EXPECT_LT(unguarded.surface.eulerCharacteristic(), 0) << "the lace the guard prevents";
  EXPECT_EQ(unguarded.stats.nonmanifold_vertices, 0u);
}

struct MeshExpectation {
  int euler;          // 2 - 2 genus for closed manifold meshes
  bool closed;        // counts against the 0.5 % trivial-area bound (else 2 %)
  bool manifold_mesh; // Euler characteristic comparable
};
const std::map<std::string, MeshExpectation>& expectations() {
  static const std::map<std::string, MeshExpectation> kExpected = {
      {"bunny", {2, true, true}},        {"spot", {2, true, true}},
      {"spot_low_resolution", {2, true, true}}, {"teapot", {0, false, false}},
      {"cow", {1, true, false}},         {"fandisk", {2, true, true}},
      {"torus", {0, true, true}},        {"sphere", {2, true, true}},
      {"wingnut", {2, true, true}},      {"penguin", {2, true, true}},
      {"fish_low_resolution", {2, true, true}}, {"plane_holes", {0, false, false}},
      {"cube", {2, true, true}},         {"cube_no_bottom", {0, false, false}},
  };
  return kExpected;
}

class SharedMeshPolycube : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(SharedMeshPolycube, ManifoldCoveringAndCorrected) {
  const auto& [name, resolution] = GetParam();
  const Mesh mesh = test::loadSharedMesh(name);
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  const Voxels voxels = voxelizeReference(snapped, grid);

  // Every piece of every (snapped) triangle lies in a touched cube.
  const double scale = 1.0 / double(kFixedPointScale);
  uint64_t uncovered = 0;
  for (const glm::uvec3& tri : snapped.triangles)
    forEachVoxelPiece(glm::dvec3(snapped.vertices[tri.x]) * scale,
                      glm::dvec3(snapped.vertices[tri.y]) * scale,
                      glm::dvec3(snapped.vertices[tri.z]) * scale,
                      [&](glm::ivec3 cube, double) {
                        uncovered += !voxels.cubes.test(cube.x, cube.y, cube.z);
                      });
  EXPECT_EQ(uncovered, 0u);

  const Polycube polycube = buildPolycube(mesh, grid, voxels);
  expectManifold(polycube, name);
  // No shared mesh is a slanted sheet the correction would turn into a lace.
  EXPECT_FALSE(polycube.stats.guarded_correction) << name << " @" << resolution;
  const MeshExpectation& expected = expectations().at(name);
  if (expected.manifold_mesh && resolution >= 32) {
    EXPECT_EQ(polycube.surface.eulerCharacteristic(), expected.euler) << name << " @" << resolution;
  }
  if (resolution == 32 || resolution == 64) {
    EXPECT_LE(polycube.stats.model_area_in_trivial_cells, expected.closed ? 0.005 : 0.02)
        << name << " @" << resolution;
  }
}

std::vector<std::string> meshNames() {
  std::vector<std::string> names;
  for (const auto& [name, expected] : expectations()) names.push_back(name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(AllMeshes, SharedMeshPolycube,
                         ::testing::Combine(::testing::ValuesIn(meshNames()),
                                            ::testing::Values(16, 32, 64, 128)),
                         [](const auto& param_info) {
                           return std::get<0>(param_info.param) + "_" +
                                  std::to_string(std::get<1>(param_info.param));
                         });

TEST(Polycube, EveryMeshInTheAssetsFolderHasAnExpectation) {
  for (const std::string& name : test::sharedMeshNames())
    EXPECT_TRUE(expectations().count(name)) << name << " is new: add its expected topology";
}

TEST(Polycube, SameResultForAnyThreadCount) {
  const Mesh mesh = test::loadSharedMesh("bunny");
  const Polycube one = polycubeOf(mesh, 32, {.threads = 1});
  const Polycube two = polycubeOf(mesh, 32, {.threads = 2});
  EXPECT_EQ(one.occupancy.solid, two.occupancy.solid);
}

// The lowest row of cubes of an open box's walls lies in the band where the thesis rule
// decides, and thinning keeps it in places; the trivial-cell fixes then complete the row. With
// |w| alone (which differs by ~1e-4 along a wall) they added every other cube, a staircase of
// corners whose count grew with the resolution (138 corners and 130 L cells at 32, 266 and 258
// at 64); preferring the candidate that fills a notch leaves the corners of the box's shape,
// the same at any resolution (28 and 20).
TEST(Polycube, TrivialCellFixesCompleteAStraightRow) {
  const Mesh mesh = test::loadSharedMesh("cube_no_bottom");
  std::array<uint64_t, kCellClassCount> histogram[2];
  for (int i = 0; i < 2; ++i) {
    const Polycube polycube = polycubeOf(mesh, i ? 64 : 32);
    expectManifold(polycube, "cube_no_bottom");
    EXPECT_GT(polycube.stats.trivial_cell_fixes, 0u);
    EXPECT_EQ(polycube.stats.model_cells_trivial, 0u);
    histogram[i] = polycube.stats.config_histogram;
  }
  for (CellClass feature :
       {CellClass::Corner3, CellClass::L5, CellClass::Tripod6a, CellClass::Stair6b})
    EXPECT_EQ(histogram[0][size_t(feature)], histogram[1][size_t(feature)])
        << cellClassName(feature);
  EXPECT_LE(histogram[0][size_t(CellClass::Corner3)], 28u);
  EXPECT_LE(histogram[0][size_t(CellClass::L5)], 20u);
}

}  // namespace
}  // namespace polytile
