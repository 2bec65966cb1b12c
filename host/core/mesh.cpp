#include "core/mesh.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace polytile {

Bounds meshBounds(const Mesh& mesh) {
  Bounds bounds;
  bounds.min = glm::dvec3(std::numeric_limits<double>::infinity());
  bounds.max = -bounds.min;
  for (const glm::uvec3& tri : mesh.triangles)
    for (int corner = 0; corner < 3; ++corner) {
      const glm::dvec3 p = mesh.positions[tri[corner]];
      bounds.min = glm::min(bounds.min, p);
      bounds.max = glm::max(bounds.max, p);
    }
  return bounds;
}

static double triangleArea(const Mesh& mesh, const glm::uvec3& tri) {
  const glm::dvec3 a = mesh.positions[tri.x], b = mesh.positions[tri.y], c = mesh.positions[tri.z];
  return 0.5 * glm::length(glm::cross(b - a, c - a));
}

std::vector<glm::vec3> vertexNormals(const Mesh& mesh) {
  std::vector<glm::dvec3> sums(mesh.positions.size(), glm::dvec3(0.0));
  for (const glm::uvec3& tri : mesh.triangles) {
    const glm::dvec3 a = mesh.positions[tri.x], b = mesh.positions[tri.y],
                     c = mesh.positions[tri.z];
    const glm::dvec3 weighted = glm::cross(b - a, c - a);  // length = twice the area
    for (int corner = 0; corner < 3; ++corner) sums[tri[corner]] += weighted;
  }
  std::vector<glm::vec3> normals(sums.size());
  for (size_t v = 0; v < sums.size(); ++v) {
    const double length = glm::length(sums[v]);
    normals[v] = length > 0 ? glm::vec3(sums[v] / length) : glm::vec3(0, 1, 0);
  }
  return normals;
}

double meshArea(const Mesh& mesh) {
  double area = 0.0;
  for (const glm::uvec3& tri : mesh.triangles) area += triangleArea(mesh, tri);
  return area;
}

void validateMesh(const Mesh& mesh, const std::string& what) {
  if (mesh.triangles.empty()) throw Error(what + ": the mesh has no triangles");
  const size_t vertex_count = mesh.positions.size();
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int corner = 0; corner < 3; ++corner)
      if (mesh.triangles[t][corner] >= vertex_count)
        throw Error(what + ": triangle " + std::to_string(t) + " uses vertex " +
                    std::to_string(mesh.triangles[t][corner]) + " but the mesh has only " +
                    std::to_string(vertex_count) + " vertices");
  for (size_t v = 0; v < vertex_count; ++v) {
    const glm::vec3& p = mesh.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw Error(what + ": vertex " + std::to_string(v) + " has a non-finite coordinate");
  }
  bool any_area = false;
  for (const glm::uvec3& tri : mesh.triangles)
    if (triangleArea(mesh, tri) > 0.0) {
      any_area = true;
      break;
    }
  if (!any_area) throw Error(what + ": every triangle has zero area");
}

}  // namespace polytile
