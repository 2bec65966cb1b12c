#pragma once
// Points drawn uniformly by area on a mesh (DESIGN §5): the samples every measure averages
// over. Seeded and independent of the thread count.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "core/mesh.h"

namespace polytile {

struct SurfaceSample {
  glm::dvec3 position{0.0};
  glm::dvec3 normal{0.0};  // the triangle's unit normal (counter-clockwise outward)
  uint32_t triangle = 0;
  glm::dvec2 barycentric{0.0};  // weights of the triangle's second and third vertex
};

// `count` samples; zero-area triangles are never chosen. Same seed, same samples.
// Precondition: the mesh has positive area.
std::vector<SurfaceSample> sampleSurface(const Mesh& mesh, size_t count, uint64_t seed);

}  // namespace polytile
