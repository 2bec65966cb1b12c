#include "core/grid.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace polytile {

// Number of cubes that cover `extent`: ceil, but a ratio within rounding noise of an integer
// counts as that integer, so a mesh whose extent is exactly N cubes gets exactly N.
static int cubesCovering(double extent, double cube_size) {
  const double ratio = extent / cube_size;
  const double nearest = std::round(ratio);
  if (std::abs(ratio - nearest) <= 1e-9 * std::max(1.0, nearest)) return int(nearest);
  return int(std::ceil(ratio));
}

Grid makeGrid(const Bounds& bounds, const GridOptions& options) {
  const glm::dvec3 extent = bounds.extent();
  const double longest = std::max({extent.x, extent.y, extent.z});
  const double magnitude = std::max({std::abs(bounds.min.x), std::abs(bounds.min.y),
                                     std::abs(bounds.min.z), std::abs(bounds.max.x),
                                     std::abs(bounds.max.y), std::abs(bounds.max.z)});
  if (!(longest > 0.0) || !std::isfinite(longest))
    throw Error("the mesh has no extent: all its vertices coincide");
  if (longest < 1e-7 * magnitude) {
    std::ostringstream message;
    message << "the mesh's extent (" << longest << ") is too small against its coordinates ("
            << magnitude << ") to place it on the fixed-point lattice; recentre the mesh";
    throw Error(message.str());
  }
  Grid grid;
  if (options.cube_size > 0.0) {
    if (!std::isfinite(options.cube_size)) throw Error("cube size must be finite");
    grid.cube_size = options.cube_size;
  } else {
    if (options.resolution < 1 || options.resolution > kMaxResolution)
      throw Error("resolution " + std::to_string(options.resolution) + " is outside [1, " +
                  std::to_string(kMaxResolution) + "]");
    grid.cube_size = longest / options.resolution;
  }
  grid.origin = bounds.min - double(kGridMargin) * grid.cube_size;
  for (int axis = 0; axis < 3; ++axis) {
    const double cubes = extent[axis] / grid.cube_size;
    if (cubes > kMaxResolution) {
      std::ostringstream message;
      message << "cube size " << grid.cube_size << " needs " << std::ceil(cubes)
              << " cubes along axis " << "xyz"[axis] << "; the maximum is " << kMaxResolution
              << " (use a larger cube size)";
      throw Error(message.str());
    }
    grid.dims[axis] = cubesCovering(extent[axis], grid.cube_size) + 2 * kGridMargin;
  }
  return grid;
}

SnappedMesh snapToLattice(const Mesh& mesh, const Grid& grid) {
  SnappedMesh snapped;
  snapped.triangles = mesh.triangles;
  snapped.vertices.resize(mesh.positions.size());
  const glm::i64vec3 upper = glm::i64vec3(grid.dims) * kFixedPointScale;
  for (size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::dvec3 g = grid.toGrid(glm::dvec3(mesh.positions[v])) * double(kFixedPointScale);
    // Clamp in double first: unused vertices far outside the bounds must not overflow llround.
    for (int axis = 0; axis < 3; ++axis)
      snapped.vertices[v][axis] =
          std::llround(std::clamp(g[axis], 0.0, double(upper[axis])));
  }
  return snapped;
}

}  // namespace polytile
