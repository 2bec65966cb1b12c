// Mesh subdivision for the polycube coordinates: the same surface (area, oriented area, boundary,
// manifold edges), the input's vertices first and untouched, no edge longer than asked, and the
// same result every time.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/mesh_subdivision.h"
#include "support/test_support.h"

namespace polytile {
namespace {

bool degenerate(const glm::uvec3& t) {
  return t.x == t.y || t.y == t.z || t.x == t.z;
}

bool inAxisPlane(const Mesh& mesh, const glm::uvec3& t) {
  const glm::vec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
  return (a.x == b.x && b.x == c.x) || (a.y == b.y && b.y == c.y) || (a.z == b.z && b.z == c.z);
}

// The longest edge of the triangles not in an axis plane (those are left long).
double longestEdge(const Mesh& mesh) {
  double longest = 0.0;
  for (const glm::uvec3& t : mesh.triangles) {
    if (degenerate(t) || inAxisPlane(mesh, t)) continue;
    for (int c = 0; c < 3; ++c)
      longest = std::max(longest, glm::length(glm::dvec3(mesh.positions[t[c]]) -
                                              glm::dvec3(mesh.positions[t[(c + 1) % 3]])));
  }
  return longest;
}

glm::dvec3 orientedArea(const Mesh& mesh) {
  glm::dvec3 sum(0.0);
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
    sum += 0.5 * glm::cross(b - a, c - a);
  }
  return sum;
}

// Directed edges of the non-degenerate triangles: (from, to) -> count.
struct EdgeCensus {
  size_t boundary = 0;      // undirected edges with one triangle
  size_t non_manifold = 0;  // with more than two, or two in the same direction
  double boundary_length = 0.0;
};

EdgeCensus edgeCensus(const Mesh& mesh) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (const glm::uvec3& t : mesh.triangles) {
    if (degenerate(t)) continue;
    for (int c = 0; c < 3; ++c) ++directed[{t[c], t[(c + 1) % 3]}];
  }
  EdgeCensus census;
  for (const auto& [edge, count] : directed) {
    const auto found = directed.find({edge.second, edge.first});
    const int reverse = found == directed.end() ? 0 : found->second;
    if (edge.first > edge.second && reverse > 0) continue;  // counted from the other side
    if (count + reverse == 1) {
      ++census.boundary;
      census.boundary_length += glm::length(glm::dvec3(mesh.positions[edge.first]) -
                                            glm::dvec3(mesh.positions[edge.second]));
    } else if (count != 1 || reverse != 1) {
      ++census.non_manifold;
    }
  }
  return census;
}

class MeshSubdivision : public ::testing::TestWithParam<std::string> {};

TEST_P(MeshSubdivision, KeepsTheSurfaceAndBoundsEveryEdge) {
  const Mesh mesh = test::loadSharedMesh(GetParam());
  const Bounds bounds = meshBounds(mesh);
  const double extent = std::max({bounds.extent().x, bounds.extent().y, bounds.extent().z});
  SubdivisionOptions options;
  options.max_edge = 0.3 * extent / 32.0;  // kFullSubdivisionEdge at 32 cubes
  SubdivisionStats stats;
  const Mesh subdivided = subdivideMesh(mesh, options, &stats);
  std::printf("%s: %zu -> %zu triangles, %zu -> %zu vertices in %d passes\n", GetParam().c_str(),
              mesh.triangles.size(), subdivided.triangles.size(), mesh.positions.size(),
              subdivided.positions.size(), stats.passes);
  EXPECT_TRUE(stats.complete);
  EXPECT_LE(longestEdge(subdivided), options.max_edge);
  ASSERT_GE(subdivided.positions.size(), mesh.positions.size());
  EXPECT_TRUE(
      std::equal(mesh.positions.begin(), mesh.positions.end(), subdivided.positions.begin()))
      << "the input's vertices come first, unchanged";
  // Only midpoints are added, so the surface is the same: area, oriented area (orientation
  // kept), bounds, boundary length and manifold edges.
  EXPECT_NEAR(meshArea(subdivided), meshArea(mesh), 1e-5 * meshArea(mesh));
  EXPECT_LT(glm::length(orientedArea(subdivided) - orientedArea(mesh)), 1e-5 * meshArea(mesh));
  const Bounds after = meshBounds(subdivided);
  EXPECT_EQ(after.min, bounds.min);
  EXPECT_EQ(after.max, bounds.max);
  const EdgeCensus before_edges = edgeCensus(mesh), after_edges = edgeCensus(subdivided);
  EXPECT_EQ(after_edges.non_manifold, before_edges.non_manifold);
  EXPECT_NEAR(after_edges.boundary_length, before_edges.boundary_length,
              1e-5 * (1.0 + before_edges.boundary_length));
  EXPECT_GE(after_edges.boundary, before_edges.boundary);
  // A function of the input alone.
  const Mesh again = subdivideMesh(mesh, options);
  EXPECT_EQ(again.positions, subdivided.positions);
  EXPECT_EQ(again.triangles, subdivided.triangles);
  // Nothing to split: the mesh itself.
  options.max_edge = 2.0 * longestEdge(mesh) + 1e-9;
  const Mesh same = subdivideMesh(mesh, options, &stats);
  EXPECT_EQ(stats.passes, 0);
  EXPECT_EQ(same.positions, mesh.positions);
  EXPECT_EQ(same.triangles, mesh.triangles);
}

// Longest side squared over area, 1 for an equilateral triangle (4 / sqrt(3) normalized away).
double aspect(const Mesh& mesh, const glm::uvec3& t) {
  const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
  const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
  const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
  return area > 0.0 ? longest * longest / area * std::sqrt(3.0) / 4.0 : 1e30;
}

// Area-weighted quantile of the aspects of the triangles not in an axis plane.
double aspectQuantile(const Mesh& mesh, double quantile) {
  std::vector<std::pair<double, double>> weighted;  // (aspect, area)
  double total = 0.0;
  for (const glm::uvec3& t : mesh.triangles) {
    if (degenerate(t) || inAxisPlane(mesh, t)) continue;
    const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
    const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
    weighted.emplace_back(aspect(mesh, t), area);
    total += area;
  }
  std::sort(weighted.begin(), weighted.end());
  double sum = 0.0;
  for (const auto& [value, area] : weighted)
    if ((sum += area) >= quantile * total) return value;
  return weighted.empty() ? 0.0 : weighted.back().first;
}

// The teapot's long thin triangles: splitting a triangle's short side with its long ones (red
// for two split sides) would keep every piece as thin as its parent; the blue split halves the
// long sides alone, so the pieces grow rounder and fewer.
TEST(MeshSubdivisionShapes, ThinTrianglesSplitIntoRounderPieces) {
  const Mesh mesh = test::loadSharedMesh("teapot");
  const Bounds bounds = meshBounds(mesh);
  const double extent = std::max({bounds.extent().x, bounds.extent().y, bounds.extent().z});
  SubdivisionOptions options;
  options.max_edge = 0.3 * extent / 32.0;
  const Mesh subdivided = subdivideMesh(mesh, options);
  const double before = aspectQuantile(mesh, 0.9), after = aspectQuantile(subdivided, 0.9);
  std::printf("teapot: area-weighted p90 aspect %.2f -> %.2f, %zu -> %zu triangles\n", before,
              after, mesh.triangles.size(), subdivided.triangles.size());
  EXPECT_LT(after, 0.75 * before);  // red: 4.21 -> 4.27
  // Red splits of the two-split triangles took the teapot to 184718 triangles.
  EXPECT_LT(subdivided.triangles.size(), 130000u);
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, MeshSubdivision,
                         ::testing::Values("sphere", "teapot", "plane_holes", "cow", "fandisk"));

// Triangles in axis planes keep their long edges (the cube's faces lie on polycube faces).
TEST(MeshSubdivisionLimits, AxisPlaneTrianglesStayWhole) {
  const Mesh cube = test::loadSharedMesh("cube");
  SubdivisionOptions options;
  options.max_edge = 0.01;
  SubdivisionStats stats;
  const Mesh same = subdivideMesh(cube, options, &stats);
  EXPECT_EQ(stats.passes, 0);
  EXPECT_EQ(same.triangles, cube.triangles);
  // The same box turned off the axes is split.
  Mesh turned = cube;
  const glm::dmat3 rotation(glm::dvec3(0.8, 0.6, 0), glm::dvec3(-0.6, 0.8, 0), glm::dvec3(0, 0, 1));
  for (glm::vec3& p : turned.positions) p = glm::vec3(rotation * glm::dvec3(p));
  options.max_edge = 0.3;
  const Mesh split = subdivideMesh(turned, options, &stats);
  EXPECT_GT(stats.passes, 0);
  // The side faces are split to 0.3; the top and bottom (still z = constant) only where they
  // meet the sides.
  EXPECT_LE(longestEdge(split), 0.3);
  EXPECT_NEAR(meshArea(split), meshArea(cube), 1e-5 * meshArea(cube));
}

TEST(MeshSubdivisionLimits, StopsAtTheTriangleBudgetAndRefusesNonPositiveEdges) {
  // A box turned off the axes (an axis-aligned one would not be split).
  Mesh box = test::axisAlignedBox(glm::vec3(0), glm::vec3(1));
  for (glm::vec3& p : box.positions)
    p = glm::vec3(0.8f * p.x - 0.6f * p.y, 0.6f * p.x + 0.8f * p.y, p.z + 0.5f * p.x);
  SubdivisionOptions options;
  options.max_edge = 1e-3;
  options.max_triangles = 5000;
  SubdivisionStats stats;
  const Mesh capped = subdivideMesh(box, options, &stats);
  EXPECT_FALSE(stats.complete);
  EXPECT_LE(capped.triangles.size(), options.max_triangles);
  EXPECT_GT(capped.triangles.size(), options.max_triangles / 4)
      << "stops at the last pass that fits";
  EXPECT_NEAR(meshArea(capped), meshArea(box), 1e-5);
  for (const double bad : {0.0, -1.0}) {
    options.max_edge = bad;
    EXPECT_THROW(subdivideMesh(box, options), Error);
  }
  // A degenerate triangle stays as it is.
  Mesh with_degenerate = box;
  with_degenerate.triangles.push_back({0, 0, 1});
  options = {};
  options.max_edge = 0.4;
  const Mesh subdivided = subdivideMesh(with_degenerate, options);
  EXPECT_EQ(
      std::count(subdivided.triangles.begin(), subdivided.triangles.end(), glm::uvec3(0, 0, 1)), 1);
  EXPECT_LE(longestEdge(subdivided), 0.4);
}

// Barycentric coordinates of p in triangle t of `mesh`, and p's distance to its plane.
std::pair<glm::dvec3, double> barycentric(const Mesh& mesh, const glm::uvec3& t,
                                          const glm::dvec3& p) {
  const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
  const glm::dvec3 n = glm::cross(b - a, c - a);
  const double area2 = glm::dot(n, n);
  const double u = glm::dot(glm::cross(c - p, a - p), n) / area2;  // weight of b
  const double w = glm::dot(glm::cross(a - p, b - p), n) / area2;  // weight of c
  return {glm::dvec3(1.0 - u - w, u, w), std::fabs(glm::dot(p - a, n)) / std::sqrt(area2)};
}

// Each triangle of a subdivision lies in the input triangle its origin names, and values of one
// subdivision carry over to another: the positions of a coarser one, interpolated at a finer
// one's vertices, give those vertices (linear values carry over exactly).
TEST_P(MeshSubdivision, OriginsLocateEveryTriangleAndValuesCarryOver) {
  const Mesh mesh = test::loadSharedMesh(GetParam());
  const Bounds bounds = meshBounds(mesh);
  const double extent = std::max({bounds.extent().x, bounds.extent().y, bounds.extent().z});
  SubdivisionOptions options;
  options.max_edge = 0.6 * extent / 32.0;
  SubdividedMesh coarse, fine;
  coarse.mesh = subdivideMesh(mesh, options, nullptr, &coarse.origins);
  options.max_edge = 0.3 * extent / 32.0;
  fine.mesh = subdivideMesh(mesh, options, nullptr, &fine.origins);
  EXPECT_EQ(fine.mesh.triangles, subdivideMesh(mesh, options).triangles)
      << "origins change nothing";
  ASSERT_EQ(fine.origins.size(), fine.mesh.triangles.size());
  const double tolerance = 1e-5 * extent;
  size_t outside = 0;
  for (size_t t = 0; t < fine.mesh.triangles.size(); ++t) {
    const glm::uvec3 input = mesh.triangles[fine.origins[t]];
    if (degenerate(input)) continue;
    for (int c = 0; c < 3; ++c) {
      const auto [lambda, distance] =
          barycentric(mesh, input, glm::dvec3(fine.mesh.positions[fine.mesh.triangles[t][c]]));
      outside += distance > tolerance || std::min({lambda.x, lambda.y, lambda.z}) < -1e-4;
    }
  }
  EXPECT_EQ(outside, 0u) << "corners outside their origin triangle";

  const std::vector<glm::vec3> carried =
      valuesAtSubdivision(mesh, coarse, coarse.mesh.positions, fine);
  ASSERT_EQ(carried.size(), fine.mesh.positions.size());
  double worst = 0.0;
  for (size_t v = 0; v < carried.size(); ++v)
    worst = std::max(worst, double(glm::length(carried[v] - fine.mesh.positions[v])));
  EXPECT_LT(worst, tolerance) << "positions carry over exactly";
  const std::vector<glm::vec3>& values = coarse.mesh.positions;
  EXPECT_THROW(valuesAtSubdivision(mesh, coarse, std::span(values).first(values.size() - 1), fine),
               Error);
  SubdividedMesh unlabelled = fine;
  unlabelled.origins.pop_back();
  EXPECT_THROW(valuesAtSubdivision(mesh, coarse, values, unlabelled), Error);
}

// Big triangles split into many pieces (looked up through a grid), a sliver and a degenerate
// triangle: the positions carry over from a coarser subdivision to a finer one all the same.
TEST(MeshSubdivisionLimits, ValuesCarryOverBigSliverAndDegenerateTriangles) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {10, 0, 0}, {0, 10, 1}, {10, 10, 3}, {5, 1e-6f, 0}};
  mesh.triangles = {{0, 1, 2}, {1, 3, 2}, {0, 4, 1}, {0, 0, 3}};
  SubdividedMesh coarse, fine;
  SubdivisionOptions options;
  options.max_edge = 1.0;
  coarse.mesh = subdivideMesh(mesh, options, nullptr, &coarse.origins);
  options.max_edge = 0.5;
  fine.mesh = subdivideMesh(mesh, options, nullptr, &fine.origins);
  ASSERT_GT(coarse.mesh.triangles.size(), 200u);
  const std::vector<glm::vec3> carried =
      valuesAtSubdivision(mesh, coarse, coarse.mesh.positions, fine);
  double worst = 0.0;
  for (size_t v = 0; v < carried.size(); ++v)
    worst = std::max(worst, double(glm::length(carried[v] - fine.mesh.positions[v])));
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
}  // namespace polytile
