#include "eval/surface_sampling.h"

#include <algorithm>
#include <random>

#include "core/error.h"

namespace polytile {

std::vector<SurfaceSample> sampleSurface(const Mesh& mesh, size_t count, uint64_t seed) {
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0.0;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3 tri = mesh.triangles[t];
    const glm::dvec3 a(mesh.positions[tri.x]), b(mesh.positions[tri.y]), c(mesh.positions[tri.z]);
    total += 0.5 * glm::length(glm::cross(b - a, c - a));
    cumulative[t] = total;
  }
  if (!(total > 0.0)) throw Error("cannot sample a mesh of zero area");
  // mt19937_64 and explicit conversions: std::uniform_real_distribution is not specified
  // bit for bit across standard libraries.
  std::mt19937_64 random(seed);
  auto unit = [&] { return double(random() >> 11) * 0x1.0p-53; };
  std::vector<SurfaceSample> samples(count);
  for (SurfaceSample& sample : samples) {
    const double pick = unit() * total;
    const size_t t = std::min(size_t(std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin()),
                              cumulative.size() - 1);
    double r1 = unit(), r2 = unit();
    if (r1 + r2 > 1.0) r1 = 1.0 - r1, r2 = 1.0 - r2;
    const glm::uvec3 tri = mesh.triangles[t];
    const glm::dvec3 a(mesh.positions[tri.x]), b(mesh.positions[tri.y]), c(mesh.positions[tri.z]);
    sample.triangle = uint32_t(t);
    sample.barycentric = {r1, r2};
    sample.position = a + r1 * (b - a) + r2 * (c - a);
    sample.normal = glm::normalize(glm::cross(b - a, c - a));
  }
  return samples;
}

}  // namespace polytile
