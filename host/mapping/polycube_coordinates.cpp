#include "mapping/polycube_coordinates.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>

#include "core/error.h"

namespace polytile {

std::string_view optimizationName(Optimization optimization) {
  return optimization == Optimization::Relax ? "relax" : "none";
}

Optimization parseOptimization(std::string_view name) {
  if (name == "none") return Optimization::None;
  if (name == "relax") return Optimization::Relax;
  throw Error("unknown optimization '" + std::string(name) + "'; use none or relax");
}

namespace {

// One weighted neighbour of a vertex.
struct Neighbour {
  uint32_t vertex;
  double weight;
};

// Clamped cotangent weights of the mesh's edges (the Dirichlet energy's; negative ones, from
// obtuse angles, clamped to a small positive value so the average stays convex), as adjacency
// lists in vertex order. Duplicate edges from the two triangles beside an edge are summed.
std::vector<std::vector<Neighbour>> cotangentNeighbours(const Mesh& mesh) {
  std::vector<std::vector<Neighbour>> neighbours(mesh.positions.size());
  auto add = [&](uint32_t a, uint32_t b, double weight) {
    for (Neighbour& n : neighbours[a])
      if (n.vertex == b) {
        n.weight += weight;
        return;
      }
    neighbours[a].push_back({b, weight});
  };
  for (const glm::uvec3& triangle : mesh.triangles) {
    const uint32_t v[3] = {triangle.x, triangle.y, triangle.z};
    for (int corner = 0; corner < 3; ++corner) {
      const uint32_t i = v[corner], j = v[(corner + 1) % 3], k = v[(corner + 2) % 3];
      if (i == j || j == k || i == k) continue;
      // The angle at i faces edge (j, k).
      const glm::dvec3 a = glm::dvec3(mesh.positions[j]) - glm::dvec3(mesh.positions[i]);
      const glm::dvec3 b = glm::dvec3(mesh.positions[k]) - glm::dvec3(mesh.positions[i]);
      const double sine = glm::length(glm::cross(a, b));
      if (!(sine > 0.0)) continue;
      const double cotangent = std::max(glm::dot(a, b) / sine, 0.01);
      add(j, k, 0.5 * cotangent);
      add(k, j, 0.5 * cotangent);
    }
  }
  return neighbours;
}

}  // namespace

std::vector<glm::vec3> optimizePolycubeCoordinates(const Mesh& mesh, const PolycellTables& tables,
                                                   const PolycubeCoordinatesOptions& options,
                                                   PolycubeCoordinatesStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (options.iterations < 0 || options.iterations > 10000)
    throw Error("relaxation iterations must be in [0, 10000], not " + std::to_string(options.iterations));
  if (!(options.step > 0.0 && options.step <= 1.0))
    throw Error("relaxation step must be in (0, 1], not " + std::to_string(options.step));
  const glm::dvec3 origin(tables.uniforms.origin);
  const double cube_size = 1.0 / double(tables.uniforms.origin.w);
  auto toObject = [&](const glm::dvec3& g) { return origin + g * cube_size; };

  // Start: every vertex's cell projection onto the polycube surface.
  const size_t count = mesh.positions.size();
  std::vector<glm::dvec3> image(count);
  std::vector<uint8_t> mapped(count, 0);
  uint64_t unmapped = 0;
  for (size_t v = 0; v < count; ++v) {
    const PolycellPoint point = mapPoint(tables, glm::dvec3(mesh.positions[v]));
    mapped[v] = point.mapped();
    image[v] = point.mapped() ? toObject(point.surface) : glm::dvec3(mesh.positions[v]);
    unmapped += !point.mapped();
  }

  // Relaxation: each sweep moves every vertex part of the way to the cotangent-weighted
  // average of its neighbours' images and projects it back onto the surface through its cell,
  // lowering the map's Dirichlet energy (a discrete harmonic map onto the polycube, started at
  // the raw projection, so it stays near it). Gauss-Seidel in vertex order: deterministic.
  const std::vector<std::vector<Neighbour>> neighbours = cotangentNeighbours(mesh);
  // Boundary vertices (on an edge with one triangle) stay at their projection: free ones
  // would slide inwards.
  std::vector<uint8_t> fixed(count, 0);
  {
    std::map<std::pair<uint32_t, uint32_t>, int> edge_count;
    for (const glm::uvec3& t : mesh.triangles) {
      const uint32_t v3[3] = {t.x, t.y, t.z};
      for (int c = 0; c < 3; ++c) ++edge_count[{std::min(v3[c], v3[(c + 1) % 3]), std::max(v3[c], v3[(c + 1) % 3])}];
    }
    for (const auto& [edge, n] : edge_count)
      if (n != 2) fixed[edge.first] = fixed[edge.second] = 1;
  }
  int sweeps = 0;
  for (; sweeps < options.iterations; ++sweeps) {
    for (size_t v = 0; v < count; ++v) {
      if (!mapped[v] || neighbours[v].empty() || fixed[v]) continue;
      glm::dvec3 sum(0.0);
      double total = 0.0;
      for (const Neighbour& n : neighbours[v]) {
        if (!mapped[n.vertex]) continue;
        sum += n.weight * image[n.vertex];
        total += n.weight;
      }
      if (!(total > 0.0)) continue;
      const glm::dvec3 moved = image[v] + options.step * (sum / total - image[v]);
      const PolycellPoint point = mapPoint(tables, moved);
      if (point.kind == PolycellKind::Direct) image[v] = toObject(point.surface);
    }
  }

  // Where the mesh is coarse against the cubes, a triangle's interpolated attribute cuts deep
  // under the polycube surface, where the cell projections are no better than the raw
  // position's: blend towards the raw position by the vertex's mean edge length (in cubes).
  std::vector<double> edge_sum(count, 0.0), edge_n(count, 0.0);
  for (const glm::uvec3& t : mesh.triangles) {
    const uint32_t v3[3] = {t.x, t.y, t.z};
    for (int c = 0; c < 3; ++c) {
      const double l = glm::length(glm::dvec3(mesh.positions[v3[c]]) - glm::dvec3(mesh.positions[v3[(c + 1) % 3]]));
      edge_sum[v3[c]] += l, edge_n[v3[c]] += 1;
      edge_sum[v3[(c + 1) % 3]] += l, edge_n[v3[(c + 1) % 3]] += 1;
    }
  }
  std::vector<glm::vec3> positions(count);
  for (size_t v = 0; v < count; ++v) {
    const double length = edge_n[v] > 0 ? edge_sum[v] / edge_n[v] / cube_size : 0.0;
    const double w = std::clamp((options.coarse_edge - length) / (options.coarse_edge - options.fine_edge), 0.0, 1.0);
    positions[v] = glm::vec3(glm::dvec3(mesh.positions[v]) + w * (image[v] - glm::dvec3(mesh.positions[v])));
  }
  if (stats) {
    stats->vertices = count;
    stats->unmapped_vertices = unmapped;
    stats->iterations = sweeps;
    stats->milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  return positions;
}

}  // namespace polytile
