// Conservative voxelization, one invocation per (triangle, row) item: the GPU twin of
// voxelizeReference (host/voxelize/voxelize_reference.cpp and voxelize_walk.inl), ported step
// for step in 64-bit integers so both decide every voxel identically.
//
// The host lists each triangle's rows (planTriangleWalk(...).rowCount()) as an exclusive
// prefix sum; an invocation finds its triangle by binary search, re-plans it and walks one row.
// The walk runs in the triangle's (u, v, w) frame — coordinates rotated so the dominant normal
// axis w is .z, u is .x and v is .y — which is a cyclic permutation of the axes: every cross
// product, dot product and bound of the reference takes the same integer values in it.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

#include "shared/voxelize_layout.h"

layout(local_size_x = kVoxelizeGroupSize) in;

layout(std430, set = 0, binding = kVoxelizeTrianglesBinding) readonly buffer Triangles {
  VoxelizeTriangle triangles[];
};
layout(std430, set = 0, binding = kVoxelizeFirstItemBinding) readonly buffer FirstItems {
  uint first_item[];
};
layout(std430, set = 0, binding = kVoxelizeBitsBinding) buffer Bits {
  uint bits[];
};
layout(push_constant) uniform PushConstants {
  VoxelizePush push;
};

const int64_t kScale = 256l;  // kFixedPointScale
const int64_t kHalf = kScale / 2l;
const int64_t kInt64Max = 0x7fffffffffffffffl;
const int64_t kInt64Min = -kInt64Max - 1l;

int64_t abs64(int64_t x) { return x < 0l ? -x : x; }
int64_t min64(int64_t x, int64_t y) { return x < y ? x : y; }
int64_t max64(int64_t x, int64_t y) { return x > y ? x : y; }
i64vec3 cross64(i64vec3 a, i64vec3 b) {
  return i64vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
int64_t dot64(i64vec3 a, i64vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Floor of n / d. Divides non-negative operands only: GLSL leaves the rounding of negative
// integer division and remainder unspecified, C++ truncates.
int64_t floorDiv(int64_t n, int64_t d) {
  if (d < 0l) {
    n = -n;
    d = -d;
  }
  return n >= 0l ? n / d : -((-n + d - 1l) / d);
}
int64_t ceilDiv(int64_t n, int64_t d) { return -floorDiv(-n, d); }
// Voxels i whose closed extent [256 i, 256 i + 256] meets the closed interval [lo, hi].
int64_t firstVoxelTouching(int64_t lo) { return ceilDiv(lo, kScale) - 1l; }
int64_t lastVoxelTouching(int64_t hi) { return floorDiv(hi, kScale); }

// triangleTouchesBox: the closed box [256 cube, 256 (cube + 1)] meets the closed triangle.
bool triangleTouchesBox(i64vec3 a, i64vec3 b, i64vec3 c, i64vec3 cube) {
  const i64vec3 centre = cube * kScale + kHalf;
  const i64vec3 p[3] = i64vec3[3](a - centre, b - centre, c - centre);
  // Box face normals: the bounding boxes must overlap (closed: touching counts).
  for (int axis = 0; axis < 3; ++axis) {
    const int64_t lo = min64(p[0][axis], min64(p[1][axis], p[2][axis]));
    const int64_t hi = max64(p[0][axis], max64(p[1][axis], p[2][axis]));
    if (lo > kHalf || hi < -kHalf) return false;
  }
  // Triangle normal: the box must reach the triangle's plane.
  const i64vec3 normal = cross64(p[1] - p[0], p[2] - p[0]);
  const int64_t plane_offset = dot64(normal, p[0]);
  const int64_t plane_radius = kHalf * (abs64(normal.x) + abs64(normal.y) + abs64(normal.z));
  if (abs64(plane_offset) > plane_radius) return false;
  // Edge x box-axis directions.
  for (int e = 0; e < 3; ++e) {
    const i64vec3 edge = p[(e + 1) % 3] - p[e];
    for (int axis = 0; axis < 3; ++axis) {
      i64vec3 unit = i64vec3(0l);
      unit[axis] = 1l;
      const i64vec3 direction = cross64(edge, unit);
      const int64_t radius =
          kHalf * (abs64(direction.x) + abs64(direction.y) + abs64(direction.z));
      const int64_t d0 = dot64(direction, p[0]), d1 = dot64(direction, p[1]),
                    d2 = dot64(direction, p[2]);
      if (min64(d0, min64(d1, d2)) > radius || max64(d0, max64(d1, d2)) < -radius) return false;
    }
  }
  return true;
}

// xyz -> (u, v, w) with w the dominant axis, u = (w + 1) % 3, v = (w + 2) % 3; and back.
i64vec3 toWalkFrame(i64vec3 p, int w) { return w == 0 ? p.yzx : (w == 1 ? p.zxy : p); }
ivec3 toWalkFrame(ivec3 p, int w) { return w == 0 ? p.yzx : (w == 1 ? p.zxy : p); }
ivec3 fromWalkFrame(ivec3 q, int w) { return w == 0 ? q.zxy : (w == 1 ? q.yzx : q); }

void setBit(ivec3 voxel) {
  const uint bit = uint(voxel.x) + uint(push.dims.x) * uint(voxel.y);
  const uint word = uint(voxel.z - push.z_begin) * push.layer_words + (bit >> 5u);
  atomicOr(bits[word], 1u << (bit & 31u));
}

void main() {
  const uint item = push.base_item + gl_GlobalInvocationID.x;
  if (item >= push.item_count) return;

  // The last triangle whose first item is <= item owns it (triangles without rows share
  // their successor's first item, so they are never the last).
  uint lo = 0u, hi = push.triangle_count;
  while (hi - lo > 1u) {
    const uint mid = (lo + hi) >> 1u;
    if (first_item[mid] <= item) lo = mid;
    else hi = mid;
  }
  const int row = int(item - first_item[lo]);
  const VoxelizeTriangle t = triangles[lo];
  const int64_t offset = int64_t(push.dims.w);
  const i64vec3 a = i64vec3(t.a.xyz) + offset, b = i64vec3(t.b.xyz) + offset,
                c = i64vec3(t.c.xyz) + offset;

  // planTriangleWalk: dominant normal axis (lowest index on ties; degenerate: z) and the
  // voxel bounding box clamped to the lattice.
  const i64vec3 normal_xyz = cross64(b - a, c - a);
  const int64_t mx = abs64(normal_xyz.x), my = abs64(normal_xyz.y), mz = abs64(normal_xyz.z);
  int w = 2;
  if (mx >= my && mx >= mz && mx > 0l) w = 0;
  else if (my >= mz && my > 0l) w = 1;
  ivec3 box_lo, box_hi;
  for (int axis = 0; axis < 3; ++axis) {
    box_lo[axis] = int(max64(0l, firstVoxelTouching(min64(a[axis], min64(b[axis], c[axis])))));
    box_hi[axis] = int(min64(int64_t(push.dims[axis] - 1),
                             lastVoxelTouching(max64(a[axis], max64(b[axis], c[axis])))));
  }
  if (any(greaterThan(box_lo, box_hi))) return;  // the host gave such triangles no rows
  // Only voxels in the layers this dispatch's bits binding holds are kept: narrowing the
  // walk's clamps to them drops the others and changes nothing else.
  ivec3 keep_lo = box_lo, keep_hi = box_hi;
  keep_lo.z = max(keep_lo.z, push.z_begin);
  keep_hi.z = min(keep_hi.z, push.z_end - 1);
  if (keep_lo.z > keep_hi.z) return;

  // walkTriangleRow, in the (u, v, w) frame.
  const i64vec3 ta = toWalkFrame(a, w), tb = toWalkFrame(b, w), tc = toWalkFrame(c, w);
  const ivec3 lo_uvw = toWalkFrame(box_lo, w);
  const ivec3 keep_lo_uvw = toWalkFrame(keep_lo, w), keep_hi_uvw = toWalkFrame(keep_hi, w);
  const int row_index32 = lo_uvw.y + row;
  if (row_index32 < keep_lo_uvw.y || row_index32 > keep_hi_uvw.y) return;
  const int64_t row_index = int64_t(row_index32);
  const int64_t slab_lo = row_index * kScale, slab_hi = slab_lo + kScale;

  // Extent along u of triangle ∩ slab: its corners all lie on triangle edges, so clip each
  // edge to the slab and take floor/ceil of the exact rational end points.
  const i64vec3 corners[3] = i64vec3[3](ta, tb, tc);
  int64_t u_min = kInt64Max, u_max = kInt64Min;
  for (int e = 0; e < 3; ++e) {
    i64vec3 p = corners[e], q = corners[(e + 1) % 3];
    if (p.y > q.y) {
      const i64vec3 swap = p;
      p = q;
      q = swap;
    }
    if (q.y < slab_lo || p.y > slab_hi) continue;
    if (p.y == q.y) {
      u_min = min64(u_min, min64(p.x, q.x));
      u_max = max64(u_max, max64(p.x, q.x));
      continue;
    }
    const int64_t clip[2] = int64_t[2](max64(slab_lo, p.y), min64(slab_hi, q.y));
    for (int end = 0; end < 2; ++end) {
      const int64_t numerator = p.x * (q.y - p.y) + (clip[end] - p.y) * (q.x - p.x);
      u_min = min64(u_min, floorDiv(numerator, q.y - p.y));
      u_max = max64(u_max, ceilDiv(numerator, q.y - p.y));
    }
  }
  if (u_min > u_max) return;
  const int64_t column_first = max64(int64_t(keep_lo_uvw.x), firstVoxelTouching(u_min));
  const int64_t column_last = min64(int64_t(keep_hi_uvw.x), lastVoxelTouching(u_max));

  const i64vec3 normal = cross64(tb - ta, tc - ta);
  const int64_t tri_w_min = min64(ta.z, min64(tb.z, tc.z));
  const int64_t tri_w_max = max64(ta.z, max64(tb.z, tc.z));
  for (int64_t column = column_first; column <= column_last; ++column) {
    int64_t w_min = tri_w_min, w_max = tri_w_max;
    if (normal.z != 0l) {
      // The plane's w over the column's four corner lines bounds triangle ∩ column. The
      // reference takes min/max of floor/ceil(numerator / normal.w) over the corners; both
      // are monotone in the numerator, so dividing only its extremes gives the same bounds
      // with 2 of the 8 (slow, 64-bit) divisions.
      int64_t numerator_min = kInt64Max, numerator_max = kInt64Min;
      for (int corner = 0; corner < 4; ++corner) {
        const int64_t at_u = (column + int64_t(corner & 1)) * kScale;
        const int64_t at_v = (row_index + int64_t(corner >> 1)) * kScale;
        const int64_t numerator =
            ta.z * normal.z - normal.x * (at_u - ta.x) - normal.y * (at_v - ta.y);
        numerator_min = min64(numerator_min, numerator);
        numerator_max = max64(numerator_max, numerator);
      }
      const bool rising = normal.z > 0l;
      const int64_t plane_min = floorDiv(rising ? numerator_min : numerator_max, normal.z);
      const int64_t plane_max = ceilDiv(rising ? numerator_max : numerator_min, normal.z);
      w_min = max64(w_min, plane_min);
      w_max = min64(w_max, plane_max);
      if (w_min > w_max) continue;
    }
    const int64_t depth_first = max64(int64_t(keep_lo_uvw.z), firstVoxelTouching(w_min));
    const int64_t depth_last = min64(int64_t(keep_hi_uvw.z), lastVoxelTouching(w_max));
    for (int64_t depth = depth_first; depth <= depth_last; ++depth) {
      const i64vec3 voxel = i64vec3(column, row_index, depth);
      if (triangleTouchesBox(ta, tb, tc, voxel)) setBit(fromWalkFrame(ivec3(voxel), w));
    }
  }
}
