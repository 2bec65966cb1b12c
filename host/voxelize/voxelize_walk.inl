// Implementation of walkTriangleRow (included by voxelize.h). Mirrored by
// shaders/voxelize.comp.glsl; every step is integer arithmetic, so both enumerate the same
// candidates and the exact predicate decides.
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>

namespace polytile::voxel_detail {

// glm's cross and dot are floating point only.
inline glm::i64vec3 cross(const glm::i64vec3& a, const glm::i64vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline int64_t dot(const glm::i64vec3& a, const glm::i64vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

inline int64_t floorDiv(int64_t numerator, int64_t denominator) {
  int64_t quotient = numerator / denominator;
  if ((numerator % denominator != 0) && ((numerator < 0) != (denominator < 0))) --quotient;
  return quotient;
}
inline int64_t ceilDiv(int64_t numerator, int64_t denominator) {
  return -floorDiv(-numerator, denominator);
}
// Voxels i whose closed extent [256 i, 256 i + 256] meets the closed interval [lo, hi].
inline int64_t firstVoxelTouching(int64_t lo) { return ceilDiv(lo, kFixedPointScale) - 1; }
inline int64_t lastVoxelTouching(int64_t hi) { return floorDiv(hi, kFixedPointScale); }

}  // namespace polytile::voxel_detail

namespace polytile {

template <typename Visit>
void walkTriangleRow(const FixedTriangle& tri, const TriangleWalk& walk, int row, Visit&& visit) {
  using namespace voxel_detail;
  const int u = walk.axis_u, v = walk.axis_v, w = walk.axis_w;
  const int64_t row_index = walk.lo[v] + row;
  const int64_t slab_lo = row_index * kFixedPointScale, slab_hi = slab_lo + kFixedPointScale;

  // Extent along u of triangle ∩ slab: its corners all lie on triangle edges, so clip each
  // edge to the slab and take floor/ceil of the exact rational end points.
  const glm::i64vec3 corners[3] = {tri.a, tri.b, tri.c};
  int64_t u_min = INT64_MAX, u_max = INT64_MIN;
  for (int e = 0; e < 3; ++e) {
    glm::i64vec3 p = corners[e], q = corners[(e + 1) % 3];
    if (p[v] > q[v]) std::swap(p, q);
    if (q[v] < slab_lo || p[v] > slab_hi) continue;
    if (p[v] == q[v]) {
      u_min = std::min({u_min, p[u], q[u]});
      u_max = std::max({u_max, p[u], q[u]});
      continue;
    }
    const int64_t clip_lo = std::max(slab_lo, p[v]), clip_hi = std::min(slab_hi, q[v]);
    for (const int64_t at : {clip_lo, clip_hi}) {
      const int64_t numerator = p[u] * (q[v] - p[v]) + (at - p[v]) * (q[u] - p[u]);
      u_min = std::min(u_min, floorDiv(numerator, q[v] - p[v]));
      u_max = std::max(u_max, ceilDiv(numerator, q[v] - p[v]));
    }
  }
  if (u_min > u_max) return;
  const int64_t column_first = std::max<int64_t>(walk.lo[u], firstVoxelTouching(u_min));
  const int64_t column_last = std::min<int64_t>(walk.hi[u], lastVoxelTouching(u_max));

  const glm::i64vec3 normal = cross(tri.b - tri.a, tri.c - tri.a);
  const int64_t tri_w_min = std::min({tri.a[w], tri.b[w], tri.c[w]});
  const int64_t tri_w_max = std::max({tri.a[w], tri.b[w], tri.c[w]});
  for (int64_t column = column_first; column <= column_last; ++column) {
    int64_t w_min = tri_w_min, w_max = tri_w_max;
    if (normal[w] != 0) {
      // The plane's w over the column's four corner lines bounds triangle ∩ column.
      int64_t plane_min = INT64_MAX, plane_max = INT64_MIN;
      for (int corner = 0; corner < 4; ++corner) {
        const int64_t at_u = (column + (corner & 1)) * kFixedPointScale;
        const int64_t at_v = (row_index + (corner >> 1)) * kFixedPointScale;
        const int64_t numerator = tri.a[w] * normal[w] - normal[u] * (at_u - tri.a[u]) -
                                  normal[v] * (at_v - tri.a[v]);
        plane_min = std::min(plane_min, floorDiv(numerator, normal[w]));
        plane_max = std::max(plane_max, ceilDiv(numerator, normal[w]));
      }
      w_min = std::max(w_min, plane_min);
      w_max = std::min(w_max, plane_max);
      if (w_min > w_max) continue;
    }
    const int64_t depth_first = std::max<int64_t>(walk.lo[w], firstVoxelTouching(w_min));
    const int64_t depth_last = std::min<int64_t>(walk.hi[w], lastVoxelTouching(w_max));
    for (int64_t depth = depth_first; depth <= depth_last; ++depth) {
      glm::i64vec3 voxel;
      voxel[u] = column;
      voxel[v] = row_index;
      voxel[w] = depth;
      if (triangleTouchesBox(tri, voxel)) visit(glm::ivec3(voxel));
    }
  }
}

}  // namespace polytile
