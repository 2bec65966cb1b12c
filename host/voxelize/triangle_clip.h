#pragma once
// Splits a triangle into its pieces inside unit voxels, with their areas: the exact measure
// behind "model area in trivial cells" and the tests that every triangle lies in the union of
// its voxels.
#include <functional>

#include <glm/glm.hpp>

namespace polytile {

// Triangle in voxel units (voxel (i,j,k) = [i, i+1] x [j, j+1] x [k, k+1]). Calls
// visit(voxel, area) for every voxel that holds a piece of positive area. Points on a voxel
// boundary belong to the voxel above it, so areas sum to the triangle's area exactly once,
// even for triangles lying in a voxel plane. Voxels outside `dims` are not clipped away: the
// caller decides (they only occur for triangles outside the grid).
void forEachVoxelPiece(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                       const std::function<void(glm::ivec3 voxel, double area)>& visit);

}  // namespace polytile
