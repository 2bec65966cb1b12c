#include "polycube/winding_number.h"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/mesh.h"
#include "support/test_support.h"

namespace polytile {
namespace {

// Reproducible uniform numbers in [0, 1) on every platform (splitmix64; std distributions are
// implementation-defined).
class Random {
 public:
  explicit Random(uint64_t seed) : state_(seed) {}
  double next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }

 private:
  uint64_t state_;
};

// Unit sphere: an octahedron subdivided `levels` times with vertices pushed onto the sphere,
// welded, counter-clockwise outward.
Mesh makeSphere(int levels) {
  Mesh mesh;
  mesh.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  mesh.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                    {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoints;
    const auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto [it, inserted] = midpoints.try_emplace(key, 0);
      if (inserted) {
        it->second = static_cast<uint32_t>(mesh.positions.size());
        mesh.positions.push_back(glm::normalize(mesh.positions[a] + mesh.positions[b]));
      }
      return it->second;
    };
    std::vector<glm::uvec3> finer;
    for (const glm::uvec3& t : mesh.triangles) {
      const uint32_t ab = midpoint(t.x, t.y), bc = midpoint(t.y, t.z), ca = midpoint(t.z, t.x);
      finer.insert(finer.end(), {{t.x, ab, ca}, {ab, t.y, bc}, {ca, bc, t.z}, {ab, bc, ca}});
    }
    mesh.triangles = std::move(finer);
  }
  return mesh;
}

std::vector<glm::dvec3> randomPointsInBounds(const Mesh& mesh, size_t count, uint64_t seed) {
  const Bounds bounds = meshBounds(mesh);
  Random random(seed);
  std::vector<glm::dvec3> points(count);
  for (glm::dvec3& p : points) {
    const double x = random.next(), y = random.next(), z = random.next();
    p = bounds.min + glm::dvec3(x, y, z) * bounds.extent();
  }
  return points;
}

// Points on random triangles, pushed off along the normal by up to ±offset: where the near
// field is largest and the polycube's cube centres lie.
std::vector<glm::dvec3> randomPointsNearSurface(const Mesh& mesh, size_t count, double offset,
                                                uint64_t seed) {
  Random random(seed);
  std::vector<glm::dvec3> points(count);
  for (glm::dvec3& p : points) {
    const auto index =
        static_cast<size_t>(random.next() * static_cast<double>(mesh.triangles.size()));
    const glm::uvec3 t = mesh.triangles[index];
    const glm::dvec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
    double u = random.next(), v = random.next();
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const glm::dvec3 n = glm::cross(b - a, c - a);
    const double length = glm::length(n);
    p = a + u * (b - a) + v * (c - a);
    if (length > 0.0) p += (2.0 * random.next() - 1.0) * offset * (n / length);
  }
  return points;
}

// Fast vs exact at random points of the bounding box; returns the exact values.
std::vector<double> expectFastMatchesBruteForce(const Mesh& mesh, size_t count, double tolerance) {
  const WindingNumber winding(mesh);
  const std::vector<glm::dvec3> points = randomPointsInBounds(mesh, count, 7);
  const std::vector<double> fast = winding.at(points);
  std::vector<double> exact(points.size());
  double worst = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    exact[i] = windingNumberBruteForce(mesh, points[i]);
    worst = std::max(worst, std::abs(fast[i] - exact[i]));
    EXPECT_NEAR(fast[i], exact[i], tolerance) << "point " << i;
  }
  std::printf("max |fast - exact| over %zu points: %.2e\n", count, worst);
  return exact;
}

TEST(WindingNumber, ProceduralSphereIsOneInsideZeroOutside) {
  const Mesh sphere = makeSphere(4);  // 2048 triangles; inscribed radius > 0.99
  const WindingNumber winding(sphere);
  Random random(1);
  for (int i = 0; i < 500; ++i) {
    const glm::dvec3 direction = glm::normalize(
        glm::dvec3(random.next(), random.next(), random.next()) - glm::dvec3(0.5) + 1e-9);
    const glm::dvec3 inside = direction * (0.95 * random.next());
    const glm::dvec3 outside = direction * (1.05 + 3.0 * random.next());
    EXPECT_NEAR(winding.at(inside), 1.0, 1e-3);
    EXPECT_NEAR(winding.at(outside), 0.0, 1e-3);
    EXPECT_NEAR(windingNumberBruteForce(sphere, inside), 1.0, 1e-9);
    EXPECT_NEAR(windingNumberBruteForce(sphere, outside), 0.0, 1e-9);
  }
  // Far away only the root's expansion is evaluated.
  EXPECT_NEAR(winding.at({100.0, -50.0, 20.0}), 0.0, 1e-9);
}

TEST(WindingNumber, SharedSphereIsOneInsideZeroOutside) {
  const Mesh sphere = test::loadSharedMesh("sphere");
  const WindingNumber winding(sphere);
  for (const glm::dvec3& p : {glm::dvec3(0.0), glm::dvec3(0.3, -0.2, 0.5), glm::dvec3(0, 0.85, 0)})
    EXPECT_NEAR(winding.at(p), 1.0, 1e-3) << p.x << " " << p.y << " " << p.z;
  for (const glm::dvec3& p :
       {glm::dvec3(1.2, 0, 0), glm::dvec3(0.9, 0.9, 0.9), glm::dvec3(0, -5, 0)})
    EXPECT_NEAR(winding.at(p), 0.0, 1e-3) << p.x << " " << p.y << " " << p.z;
}

TEST(WindingNumber, FastMatchesBruteForceOnBunny) {
  expectFastMatchesBruteForce(test::loadSharedMesh("bunny"), 2000, 2e-3);
}

TEST(WindingNumber, FastMatchesBruteForceOnOpenTeapot) {
  const std::vector<double> exact =
      expectFastMatchesBruteForce(test::loadSharedMesh("teapot"), 2000, 2e-3);
  // The teapot is open, so the winding number is not just 0 or 1 there.
  size_t fractional = 0;
  for (double w : exact) fractional += std::abs(w) > 0.1 && std::abs(w) < 0.9;
  EXPECT_GT(fractional, 20u);
}

TEST(WindingNumber, OpenBoxIsFractionalInside) {
  const Mesh box = test::loadSharedMesh("cube_no_bottom");  // [-1, 1]³ without one face
  const WindingNumber winding(box);
  const double fast = winding.at(glm::dvec3(0.0));
  const double exact = windingNumberBruteForce(box, glm::dvec3(0.0));
  EXPECT_GT(fast, 0.2);
  EXPECT_LT(fast, 0.95);
  EXPECT_NEAR(fast, exact, 1e-12);
  // Five of the six faces, each subtending 4π/6 from the centre.
  EXPECT_NEAR(exact, 5.0 / 6.0, 1e-9);
  expectFastMatchesBruteForce(box, 2000, 2e-3);
}

TEST(WindingNumber, ResultsIndependentOfThreadCount) {
  const Mesh bunny = test::loadSharedMesh("bunny");
  const WindingNumber winding(bunny);
  const double diagonal = glm::length(meshBounds(bunny).extent());
  const std::vector<glm::dvec3> points = randomPointsNearSurface(bunny, 5000, 0.02 * diagonal, 3);
  const std::vector<double> one = winding.at(points, 1);
  const std::vector<double> two = winding.at(points, 2);
  const std::vector<double> automatic = winding.at(points);
  ASSERT_EQ(one.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    ASSERT_EQ(one[i], two[i]) << "point " << i;  // bit-identical, not just close
    ASSERT_EQ(one[i], automatic[i]) << "point " << i;
    ASSERT_EQ(one[i], winding.at(points[i])) << "point " << i;
  }
  EXPECT_TRUE(winding.at(std::span<const glm::dvec3>{}, 2).empty());
}

TEST(WindingNumber, PointsOnTheSurfaceAreFinite) {
  const Mesh sphere = makeSphere(2);
  const WindingNumber winding(sphere);
  for (const glm::uvec3& t : sphere.triangles) {
    const glm::dvec3 a = sphere.positions[t.x], b = sphere.positions[t.y],
                     c = sphere.positions[t.z];
    for (const glm::dvec3& p : {a, 0.5 * (a + b), (a + b + c) / 3.0}) {
      const double fast = winding.at(p), exact = windingNumberBruteForce(sphere, p);
      EXPECT_TRUE(std::isfinite(fast));
      EXPECT_TRUE(std::isfinite(exact));
      // On the surface the value jumps from 1 to 0; it must stay within that range.
      EXPECT_GE(exact, -0.01);
      EXPECT_LE(exact, 1.01);
      EXPECT_GE(fast, -0.01);
      EXPECT_LE(fast, 1.01);
    }
  }
}

TEST(WindingNumber, ZeroAreaTrianglesContributeNothing) {
  const Mesh sphere = makeSphere(2);
  Mesh padded = sphere;
  const uint32_t base = static_cast<uint32_t>(padded.positions.size());
  padded.positions.push_back({0.1f, 0.2f, 0.3f});
  padded.positions.push_back({0.2f, 0.4f, 0.6f});  // collinear with the next two
  padded.positions.push_back({0.0f, 0.0f, 0.0f});
  padded.triangles.push_back({base, base + 1, base + 2});
  padded.triangles.push_back({0, 0, 1});
  padded.triangles.insert(padded.triangles.begin(), {base + 1, base + 1, base + 1});
  const WindingNumber plain(sphere), with_degenerate(padded);
  // Points on the degenerate triangles' line, where they would be most likely to misbehave.
  for (const glm::dvec3& p : {glm::dvec3(0.15, 0.3, 0.45), glm::dvec3(0.1, 0.2, 0.3),
                              glm::dvec3(0.05, 0.1, 0.15), glm::dvec3(0.5, -0.1, 0.2)}) {
    EXPECT_EQ(plain.at(p), with_degenerate.at(p));
    EXPECT_EQ(windingNumberBruteForce(sphere, p), windingNumberBruteForce(padded, p));
    EXPECT_NEAR(with_degenerate.at(p), 1.0, 1e-3);
  }
}

TEST(WindingNumber, EmptyAndInvalidInput) {
  EXPECT_EQ(WindingNumber(Mesh{}).at(glm::dvec3(0.0)), 0.0);
  EXPECT_EQ(windingNumberBruteForce(Mesh{}, glm::dvec3(0.0)), 0.0);
  Mesh bad;
  bad.positions = {{0, 0, 0}, {1, 0, 0}};
  bad.triangles = {{0, 1, 2}};
  EXPECT_THROW(WindingNumber{bad}, Error);
  EXPECT_THROW(WindingNumber(makeSphere(1), WindingNumberOptions{.accuracy = 0.5}), Error);
}

TEST(WindingNumber, HigherAccuracyConvergesToExact) {
  const Mesh spot = test::loadSharedMesh("spot");
  const std::vector<glm::dvec3> points = randomPointsInBounds(spot, 300, 11);
  double previous = 1.0;
  for (double accuracy : {2.0, 4.0, 8.0}) {
    const WindingNumber winding(spot, {.accuracy = accuracy});
    double worst = 0.0;
    for (const glm::dvec3& p : points)
      worst = std::max(worst, std::abs(winding.at(p) - windingNumberBruteForce(spot, p)));
    EXPECT_LT(worst, previous) << "accuracy " << accuracy;
    previous = worst;
  }
  EXPECT_LT(previous, 1e-4);
}

}  // namespace
}  // namespace polytile
