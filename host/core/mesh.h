#pragma once
// The triangle mesh every stage starts from: positions in object space and indexed triangles.
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace polytile {

struct Mesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::uvec3> triangles;  // indices into positions, counter-clockwise outward
};

struct Bounds {
  glm::dvec3 min{0.0};
  glm::dvec3 max{0.0};
  glm::dvec3 extent() const { return max - min; }
};

// Bounding box of the vertices that triangles use. Precondition: at least one triangle.
Bounds meshBounds(const Mesh& mesh);

// The vertex normals every stage shades and maps with: the area-weighted sum of the adjacent
// triangles' normals (the cross products), normalized ((0, 1, 0) for vertices no triangle
// with area uses). Smooth across every edge: meshes are loaded welded.
std::vector<glm::vec3> vertexNormals(const Mesh& mesh);

// Total surface area (double precision).
double meshArea(const Mesh& mesh);

// Throws polytile::Error when the mesh cannot be processed: no triangles, indices out of
// range, non-finite coordinates, or only zero-area triangles. `what` names the source in the
// message ("bunny.obj").
void validateMesh(const Mesh& mesh, const std::string& what);

}  // namespace polytile
