#pragma once
// Subdivision of a mesh's long edges at their midpoints (red-green refinement): the same
// surface, every edge at most a given length. The polycube coordinates are per vertex and
// interpolated linearly, so a triangle that spans several cubes cannot follow the polycube
// surface under it; on the subdivided mesh every triangle is a fraction of a cube.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/mesh.h"

namespace polytile {

struct SubdivisionOptions {
  double max_edge = 0.0;  // object-space length; edges longer than it are split (> 0)
  // No pass may take the mesh past this many triangles: the passes stop there, leaving edges
  // longer than max_edge (a mesh of huge triangles against tiny cubes).
  size_t max_triangles = size_t(1) << 22;
};

struct SubdivisionStats {
  int passes = 0;
  bool complete = true;  // false: stopped at max_triangles
};

// The input's vertices first, unchanged and in order, then the midpoints; every triangle's
// orientation kept. Each pass splits every edge longer than max_edge at its midpoint until no
// edge is longer: a triangle with three split edges into 4 (red), with two into 3 (blue: the
// corner between them cut off, the rest along its shorter diagonal), with one into 2 (green).
// Short edges stay whole, so a long thin triangle's pieces grow rounder pass by pass. Edges whose
// triangles all lie in axis planes (x, y or z constant) stay long: the polycube face under such a
// triangle is parallel to it, so coordinates interpolated across it stay on that face. Triangles
// with repeated indices are kept as they are. Deterministic: the result depends on the input alone.
// `origins`, if given, receives for each triangle of the result the input triangle it lies in.
// Throws polytile::Error for max_edge <= 0.
Mesh subdivideMesh(const Mesh& mesh, const SubdivisionOptions& options,
                   SubdivisionStats* stats = nullptr, std::vector<uint32_t>* origins = nullptr);

// A subdivision of `input` with its triangles' origins (subdivideMesh's `origins`).
struct SubdividedMesh {
  Mesh mesh;
  std::vector<uint32_t> origins;
};

// Per-vertex values of one subdivision of `input` (`from`, `values`: one per vertex) at the
// vertices of another (`to`): the input's own vertices, first in both, take theirs as they
// are; any other vertex lies in a triangle of `from` over the input triangle it lies in, and
// takes the values of that triangle's corners weighed by its barycentric coordinates there
// (the triangle it lies deepest in). Linear values (the positions themselves) carry over
// exactly, up to rounding. A vertex in no triangle keeps its own position. Throws
// polytile::Error where the sizes do not fit `input`.
std::vector<glm::vec3> valuesAtSubdivision(const Mesh& input, const SubdividedMesh& from,
                                           std::span<const glm::vec3> values,
                                           const SubdividedMesh& to);

}  // namespace polytile
