// Generalized winding number queries near the surface of spot (23k triangles), 1 and 2
// threads, and the exact brute-force sum for scale.
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "io/mesh_io.h"
#include "polycube/winding_number.h"

namespace {

using namespace polytile;

const Mesh& spot() {
  static const Mesh kSpot = loadMesh(std::string(POLYTILE_SHARED_ASSETS) + "/meshes/spot.obj");
  return kSpot;
}

// Points on random triangles, pushed off the surface by up to 1% of the diagonal.
std::vector<glm::dvec3> pointsNearSurface(const Mesh& mesh, size_t count) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double offset = 0.01 * glm::length(meshBounds(mesh).extent());
  std::vector<glm::dvec3> points(count);
  for (glm::dvec3& p : points) {
    const glm::uvec3 t = mesh.triangles[size_t(unit(rng) * double(mesh.triangles.size())) % mesh.triangles.size()];
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const glm::dvec3 p0 = mesh.positions[t.x], p1 = mesh.positions[t.y], p2 = mesh.positions[t.z];
    p = p0 + a * (p1 - p0) + b * (p2 - p0) +
        offset * (2.0 * glm::dvec3(unit(rng), unit(rng), unit(rng)) - 1.0);
  }
  return points;
}

void BM_WindingNumberBuild(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(WindingNumber(spot()));
}
BENCHMARK(BM_WindingNumberBuild)->Unit(benchmark::kMillisecond);

void BM_WindingNumberQueries(benchmark::State& state) {
  const WindingNumber winding(spot());
  const std::vector<glm::dvec3> points = pointsNearSurface(spot(), 20000);
  for (auto _ : state) benchmark::DoNotOptimize(winding.at(points, int(state.range(0))));
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(points.size()));
}
BENCHMARK(BM_WindingNumberQueries)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_WindingNumberBruteForce(benchmark::State& state) {
  const std::vector<glm::dvec3> points = pointsNearSurface(spot(), 64);
  for (auto _ : state)
    for (const glm::dvec3& p : points) benchmark::DoNotOptimize(windingNumberBruteForce(spot(), p));
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(points.size()));
}
BENCHMARK(BM_WindingNumberBruteForce)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
