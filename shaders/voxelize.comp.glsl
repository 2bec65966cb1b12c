// Conservative voxelization, one invocation per item (up to kVoxelizeRowsPerItem rows of one
// triangle): the GPU twin of voxelizeReference (host/voxelize/voxelize_reference.cpp). It sets
// exactly the voxels whose closed box passes triangleTouchesBox, the reference's exact 13-axis
// separating-axis test, but solves that test as integer intervals instead of evaluating it.
//
// Why the bits are the reference's. The separating-axis test is exact: it passes iff the
// closed box meets the closed triangle. Every voxel that meets the triangle lies on the
// reference's walk (rows of the bounding box, the triangle's extent per row, the plane's per
// column), so the reference sets exactly the voxels of the lattice that pass the test. So
// does this shader: it walks exactly those voxels.
//
// The test as intervals. A test with integer direction d passes for voxel c (box centre
// 256 c + 128) iff min_i d.V_i - 128 |d|_1 <= d.(256 c + 128) <= max_i d.V_i + 128 |d|_1, i.e.
//   lo(d) = ceil((min_i d.V_i - 128 |d|_1 - 128 sum(d)) / 256) <= d.c
//        <= floor((max_i d.V_i + 128 |d|_1 - 128 sum(d)) / 256) = hi(d)
// (d.c is an integer). The walk runs in a frame (u, v, w) of the axes, w the dominant normal
// axis, rows along v, columns along u, depths along w; each test is a linear constraint with
// at most three non-zero coefficients, solved exactly for the innermost free coordinate:
//   - the 3 box axes: the bounding box clamps rows, columns and depths;
//   - cross(edge, e_w), in (u, v): the columns of a row;
//   - cross(edge, e_u), in (v, w): the depths of a row;
//   - cross(edge, e_v), in (u, w): the depths of a column;
//   - the normal n: the depths of a column, [ceil((lo - n_u u - n_v v) / n_w),
//     floor((hi - n_u u - n_v v) / n_w)], at most 5 of them (|n_u|, |n_v| <= |n_w|).
// A permutation of the axes keeps the set of tests (a cross product at most changes sign, and
// the interval of -d is the negated interval of d), so the frame changes nothing. Every depth
// of a column's range passes all 13 tests, and every voxel that passes them is in the range.
// The bounds move by a constant from row to row or column to column; they are kept as exact
// floor quotient and remainder and stepped with additions (SteppedBounds, the plane's rem_*).
//
// Ranges, so that every intermediate fits. Fixed-point coordinates are in
// [0, 1028 * 256 + 128] < 2^18.01 (kMaxGridDim cubes and the dual lattice's half-cube offset),
// voxel indices in [0, 1029] < 2^10.01. Edge components are below 2^18.01 in magnitude, so the
// two-term edge tests' d.c are below 2^29.02, their bounds (edgeTestBounds) below 2^29.03 and
// the stepped numerators below 2^29.6: int32. The normal's components are below 2^37.01 (from
// int32 x int32 products), n.V below 2^56.6, the plane bounds below 2^48.7 and the plane's
// numerators below 2^49: int64. The plane's depth quotients lie within 3100 of 0: the plane's
// w moves at most one cube per cube along u or v, and u, v, V / 256 are all in [0, 1030].
//
// Divisions are exact but start from a float estimate (lavapipe emulates 64-bit division, and
// even 32-bit division is scalar on x86): see floorDivExact and floorDivSmall.
//
// Cost model (lavapipe, Mesa 22): a SIMD group of 8 invocations executes every branch of an
// if under a lane mask, each loop as long as its longest lane and at least once, and each
// memory access in divergent control flow one lane at a time. So there are no early returns,
// loads come first, and the bits of a word are gathered in a small cache before their atomicOr.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

#include "shared/voxelize_layout.h"

layout(local_size_x = kVoxelizeGroupSize) in;

layout(std430, set = 0, binding = kVoxelizeTrianglesBinding) readonly buffer Triangles {
  VoxelizeTriangle triangles[];
};
layout(std430, set = 0, binding = kVoxelizeItemsBinding) readonly buffer Items {
  uint items[];
};
layout(std430, set = 0, binding = kVoxelizeBitsBinding) buffer Bits {
  uint bits[];
};
layout(push_constant) uniform PushConstants {
  VoxelizePush push;
};

// ---- exact division ----
// Vulkan bounds fp32 division by 2.5 ulp and integer-to-float conversion by 1 ulp, so a float
// quotient E of integers n / d has a relative error below 2^-21.3. Integer checks then correct
// it; floats only choose where the exact integer result is looked for.

// floor(n / d) for 0 < d < 2^19 and |n| < 2^30, any quotient: floor(E) is within
// 2^30 2^-21.3 + 1 < 400 of it, the remainder's quotient within 400 2^-21.3 < 2^-12 of an
// integer step, and the last check fixes the rounding of that. All products stay below 2^31.
int floorDivExact(int n, int d) {
  int q = int(floor(float(n) / float(d)));
  q += int(floor(float(n - q * d) / float(d)));
  const int rem = n - q * d;
  return q + (rem < 0 ? -1 : (rem >= d ? 1 : 0));
}

ivec3 floorDiv3(ivec3 n, ivec3 d) {
  return ivec3(floorDivExact(n.x, d.x), floorDivExact(n.y, d.y), floorDivExact(n.z, d.z));
}

// floor(n / d) for d > 0 and |n / d| < 2^12 (the plane's depths): floor(E) is within 1 of it.
// Returns the quotient in q and the remainder n - q d, in [0, d); q d stays below 2^51.
int64_t floorDivSmall(int64_t n, int64_t d, out int q) {
  q = int(clamp(floor(float(n) / float(d)), -8192.0, 8192.0));
  int64_t rem = n - int64_t(q) * d;
  q += rem < 0l ? -1 : (rem >= d ? 1 : 0);
  rem += rem < 0l ? d : (rem >= d ? -d : 0l);
  return rem;
}

// ---- edge tests ----

// Bounds [lo, hi] of the edge test d.c for the two-term direction (d0 on axis p, d1 on axis
// q) and the vertices' fixed-point coordinates (p_i, q_i). Each d.V_i is split as
// 256 (d0 (p_i >> 8) + d1 (q_i >> 8)) + (d0 (p_i & 255) + d1 (q_i & 255)), so everything stays
// in int32: a vertex's bound is the first term plus a rounded shift of the second less
// 128 (|d|_1 + sum(d)); floor and ceil are monotone, so the min / max over the vertices of
// their bounds are the bounds of the min / max. (Arithmetic shifts floor.)
ivec2 edgeTestBounds(int d0, int d1, ivec3 p, ivec3 q) {
  const int radius = 128 * (abs(d0) + abs(d1)), centre = 128 * (d0 + d1);
  const ivec3 high = d0 * (p >> 8) + d1 * (q >> 8);
  const ivec3 low = d0 * (p & 255) + d1 * (q & 255);
  const ivec3 lo = high - ((radius + centre - low) >> 8);
  const ivec3 hi = high + ((low + radius - centre) >> 8);
  return ivec2(min(lo.x, min(lo.y, lo.z)), max(hi.x, max(hi.y, hi.z)));
}

// Three edge tests (one per edge) alpha x in [low + step p, high + step p], as bounds on x that
// move with a position p (a row or a column), kept exactly as floor quotients and remainders:
// ceil(m / |alpha|) as floor((m + |alpha| - 1) / |alpha|). A test with alpha = 0 bounds no
// coordinate but holds for every x or none: with |alpha| taken as 1 the quotients are the
// numerators, and it holds iff lo_q <= 0 <= hi_q.
struct SteppedBounds {
  ivec3 coefficient;  // |alpha|, or 1
  bvec3 test_only;    // alpha = 0
  ivec3 step_q, step_r;
  ivec3 lo_q, lo_r, hi_q, hi_r;
};

// The constants of the bounds; lo_q and hi_q hold the numerators' offsets until moveTo.
SteppedBounds steppedBounds(ivec3 alpha, ivec3 low, ivec3 high, ivec3 step) {
  SteppedBounds b;
  const bvec3 negative = lessThan(alpha, ivec3(0));  // negate all: |alpha| x in [-high, -low]
  b.coefficient = max(abs(alpha), ivec3(1));
  b.test_only = equal(alpha, ivec3(0));
  b.lo_q = mix(low, -high, negative) + b.coefficient - 1;
  b.hi_q = mix(high, -low, negative);
  const ivec3 step_n = mix(step, -step, negative);
  b.step_q = floorDiv3(step_n, b.coefficient);
  b.step_r = step_n - b.step_q * b.coefficient;
  return b;
}

// The bounds of `b` (fresh from steppedBounds) at position p.
SteppedBounds moveTo(SteppedBounds b, int p) {
  const ivec3 step = b.step_q * b.coefficient + b.step_r;
  const ivec3 lo_at = b.lo_q + step * p, hi_at = b.hi_q + step * p;
  b.lo_q = floorDiv3(lo_at, b.coefficient);
  b.lo_r = lo_at - b.lo_q * b.coefficient;
  b.hi_q = floorDiv3(hi_at, b.coefficient);
  b.hi_r = hi_at - b.hi_q * b.coefficient;
  return b;
}

// p -> p + 1: each numerator grows by step = step_q |alpha| + step_r, 0 <= step_r < |alpha|,
// so one carry keeps the remainders in [0, |alpha|).
void advance(inout SteppedBounds b) {
  b.lo_q += b.step_q;
  b.lo_r += b.step_r;
  const bvec3 lo_carry = greaterThanEqual(b.lo_r, b.coefficient);
  b.lo_q += ivec3(lo_carry);
  b.lo_r -= mix(ivec3(0), b.coefficient, lo_carry);
  b.hi_q += b.step_q;
  b.hi_r += b.step_r;
  const bvec3 hi_carry = greaterThanEqual(b.hi_r, b.coefficient);
  b.hi_q += ivec3(hi_carry);
  b.hi_r -= mix(ivec3(0), b.coefficient, hi_carry);
}

// [first, last] of x allowed by all three tests (empty: first > last).
ivec2 boundsRange(SteppedBounds b) {
  const bvec3 pass = bvec3(uvec3(lessThanEqual(b.lo_q, ivec3(0))) &
                           uvec3(greaterThanEqual(b.hi_q, ivec3(0))));
  const ivec3 first = mix(b.lo_q, mix(ivec3(1 << 30), ivec3(-(1 << 30)), pass), b.test_only);
  const ivec3 last = mix(b.hi_q, mix(ivec3(-(1 << 30)), ivec3(1 << 30), pass), b.test_only);
  return ivec2(max(first.x, max(first.y, first.z)), min(last.x, min(last.y, last.z)));
}

// ---- writing bits ----
// A 4-entry cache of pending (word, mask) pairs: a word's bits reach memory in one atomicOr,
// when another word takes its slot or at the end of the item. Keys keep a column's words apart
// (depths along x: its bits span at most 2 consecutive words; otherwise one word per depth,
// reused by the next columns while they stay in the same 32 voxels along x).
uvec4 cache_word = uvec4(0u), cache_mask = uvec4(0u);

// Adds `mask` of `word` to slot `key`; returns in (evicted_word, evicted_mask) what it
// displaces there (mask 0: nothing).
void cacheBits(uint word, uint mask, uint key, out uint evicted_word, out uint evicted_mask) {
  const bvec4 slot = equal(uvec4(key), uvec4(0u, 1u, 2u, 3u));
  const uint old_word = slot.x ? cache_word.x
                               : (slot.y ? cache_word.y : (slot.z ? cache_word.z : cache_word.w));
  const uint old_mask = slot.x ? cache_mask.x
                               : (slot.y ? cache_mask.y : (slot.z ? cache_mask.z : cache_mask.w));
  const bool same = old_word == word;
  evicted_word = old_word;
  evicted_mask = same ? 0u : old_mask;
  cache_word = mix(cache_word, uvec4(word), slot);
  cache_mask = mix(cache_mask, uvec4((same ? old_mask : 0u) | mask), slot);
}

// The cache's pending words: one loop iteration per word (the most any lane has), not four.
void flushCache() {
  uint pending = (cache_mask.x != 0u ? 1u : 0u) | (cache_mask.y != 0u ? 2u : 0u) |
                 (cache_mask.z != 0u ? 4u : 0u) | (cache_mask.w != 0u ? 8u : 0u);
  while (pending != 0u) {
    const int s = findLSB(pending);
    pending &= pending - 1u;
    atomicOr(bits[cache_word[s]], cache_mask[s]);
  }
}

void main() {
  // Loads first, for every lane (lanes past the end reload the last item and walk nothing).
  const uint item = push.base_item + gl_GlobalInvocationID.x;
  const bool has_item = item < push.item_count;
  const uint code = items[min(item, push.item_count - 1u)];
  const int first_row = int(code & ((1u << kVoxelizeRowBits) - 1u));
  const VoxelizeTriangle t = triangles[code >> kVoxelizeRowBits];
  const ivec3 offset = ivec3(push.dims.w);
  const ivec3 a = t.a.xyz + offset, b = t.b.xyz + offset, c = t.c.xyz + offset;

  // Dominant normal axis w as planTriangleWalk picks it (lowest index on ties; degenerate:
  // z); u = x unless w is, v = z unless w is. planRows (voxelize_gpu.cpp) counts rows so too.
  const ivec3 e1 = b - a, e2 = c - a;
  const i64vec3 normal = i64vec3(int64_t(e1.y) * e2.z - int64_t(e1.z) * e2.y,
                                 int64_t(e1.z) * e2.x - int64_t(e1.x) * e2.z,
                                 int64_t(e1.x) * e2.y - int64_t(e1.y) * e2.x);
  const i64vec3 magnitude = abs(normal);
  int w = 2;
  if (magnitude.x >= magnitude.y && magnitude.x >= magnitude.z && magnitude.x > 0l) w = 0;
  else if (magnitude.y >= magnitude.z && magnitude.y > 0l) w = 1;
  // Everything below is in the (u, v, w) frame: .x = u, .y = v, .z = w.
  const ivec3 pa = w == 0 ? a.yzx : (w == 1 ? a.xzy : a);
  const ivec3 pb = w == 0 ? b.yzx : (w == 1 ? b.xzy : b);
  const ivec3 pc = w == 0 ? c.yzx : (w == 1 ? c.xzy : c);
  const ivec3 dims = w == 0 ? push.dims.yzx : (w == 1 ? push.dims.xzy : push.dims.xyz);
  // A voxel's bit address x + dims.x y + 32 layer_words (z - z_begin) (below 2^30: a slab
  // binding holds at most 2^27 bytes), and its steps along u, v, w.
  const ivec3 stride_xyz = ivec3(1, push.dims.x, 32 * int(push.layer_words));
  const ivec3 stride = w == 0 ? stride_xyz.yzx : (w == 1 ? stride_xyz.xzy : stride_xyz);
  const int z_in_frame = w == 2 ? 2 : 1;  // z is w, or else v

  // Voxel bounding box (voxels whose closed extent meets the vertices' range), clamped to
  // the lattice; coordinates are non-negative, so shifts floor. The item's rows are
  // [first_row, first_row + kVoxelizeRowsPerItem) of the box.
  const ivec3 box_min = min(pa, min(pb, pc)), box_max = max(pa, max(pb, pc));
  ivec3 lo = max(ivec3(0), ((box_min + 255) >> 8) - 1);
  ivec3 hi = min(dims - 1, box_max >> 8);
  const int rows_begin = lo.y + first_row;
  const int rows_end = min(hi.y + 1, rows_begin + int(kVoxelizeRowsPerItem));
  // Only the layers this dispatch's bits binding holds: narrowing the box to them drops the
  // other voxels and changes nothing else.
  lo[z_in_frame] = max(lo[z_in_frame], push.z_begin);
  hi[z_in_frame] = min(hi[z_in_frame], push.z_end - 1);
  const bool has_work = has_item && all(lessThanEqual(lo, hi));
  const int v_first = max(rows_begin, lo.y);
  const int v_last = has_work ? min(rows_end - 1, hi.y) : v_first - 1;
  const int address_base = stride_xyz.z * -push.z_begin;

  // Edges and the bounds of their 9 tests (cross(edge, e_u) = (0, d.w, -d.v), cross(edge, e_v)
  // = (-d.w, 0, d.u), cross(edge, e_w) = (d.v, -d.u, 0)).
  const ivec3 edge[3] = ivec3[3](pb - pa, pc - pb, pa - pc);
  const ivec3 us = ivec3(pa.x, pb.x, pc.x), vs = ivec3(pa.y, pb.y, pc.y);
  const ivec3 ws = ivec3(pa.z, pb.z, pc.z);
  ivec2 vw_bounds[3], uw_bounds[3], uv_bounds[3];
  for (int e = 0; e < 3; ++e) {
    const ivec3 d = edge[e];
    vw_bounds[e] = edgeTestBounds(d.z, -d.y, vs, ws);
    uw_bounds[e] = edgeTestBounds(-d.z, d.x, us, ws);
    uv_bounds[e] = edgeTestBounds(d.y, -d.x, us, vs);
  }
  const ivec3 edge_u = ivec3(edge[0].x, edge[1].x, edge[2].x);
  const ivec3 edge_v = ivec3(edge[0].y, edge[1].y, edge[2].y);
  const ivec3 edge_w = ivec3(edge[0].z, edge[1].z, edge[2].z);
  // d.v u - d.u v in [uv], i.e. d.v u in [uv + d.u v]: the columns of a row;
  // d.w v - d.v w in [vw], i.e. -d.v w in [vw - d.w v]: the depths of a row;
  // -d.w u + d.u w in [uw], i.e. d.u w in [uw + d.w u]: the depths of a column.
  SteppedBounds row_columns = moveTo(
      steppedBounds(edge_v, ivec3(uv_bounds[0].x, uv_bounds[1].x, uv_bounds[2].x),
                    ivec3(uv_bounds[0].y, uv_bounds[1].y, uv_bounds[2].y), edge_u),
      v_first);
  SteppedBounds row_depths = moveTo(
      steppedBounds(-edge_v, ivec3(vw_bounds[0].x, vw_bounds[1].x, vw_bounds[2].x),
                    ivec3(vw_bounds[0].y, vw_bounds[1].y, vw_bounds[2].y), -edge_w),
      v_first);
  const SteppedBounds column_depths_at_0 =
      steppedBounds(edge_u, ivec3(uw_bounds[0].x, uw_bounds[1].x, uw_bounds[2].x),
                    ivec3(uw_bounds[0].y, uw_bounds[1].y, uw_bounds[2].y), edge_w);

  // Plane: n.c in [plane_lo, plane_hi] with n_w > 0, or n = 0 (a degenerate triangle: the
  // plane test always holds). In the frame the normal is the permuted one, up to sign.
  i64vec3 n = w == 0 ? normal.yzx : (w == 1 ? normal.xzy : normal);
  if (n.z < 0l) n = -n;
  const int64_t n_dot_a = n.x * int64_t(pa.x) + n.y * int64_t(pa.y) + n.z * int64_t(pa.z);
  const int64_t radius = 128l * (abs(n.x) + abs(n.y) + abs(n.z));
  const int64_t centre = 128l * (n.x + n.y + n.z);
  const int64_t plane_lo = -((radius + centre - n_dot_a) >> 8);
  const int64_t plane_hi = (n_dot_a + radius - centre) >> 8;
  const bool degenerate = n.z == 0l;
  const int64_t n_w = degenerate ? 1l : n.z;

  for (int v = v_first; v <= v_last; ++v) {
    const ivec2 column_range = boundsRange(row_columns), depth_range = boundsRange(row_depths);
    advance(row_columns);
    advance(row_depths);
    const int column_first = max(lo.x, column_range.x), column_last = min(hi.x, column_range.y);
    const int row_depth_first = max(lo.z, depth_range.x);
    const int row_depth_last = min(hi.z, depth_range.y);

    // The plane's depth bounds at the first column, ceil(n_lo / n_w) and floor(n_hi / n_w)
    // for n_lo/hi = plane_lo/hi - n_u u - n_v v, as quotient and remainder (for a degenerate
    // triangle these are 0 and unused).
    int depth_lo, depth_hi;
    const int64_t at_first = n.x * int64_t(column_first) + n.y * int64_t(v);
    int64_t rem_lo = floorDivSmall(plane_lo - at_first + n_w - 1l, n_w, depth_lo);
    int64_t rem_hi = floorDivSmall(plane_hi - at_first, n_w, depth_hi);
    SteppedBounds column_depths = moveTo(column_depths_at_0, column_first);

    const int address_row = address_base + stride.y * v;
    for (int u = column_first; u <= column_last; ++u) {
      // Every depth in [depth_first, depth_last] passes all 13 tests.
      const ivec2 column_depth_range = boundsRange(column_depths);
      advance(column_depths);
      int depth_first = max(row_depth_first, column_depth_range.x);
      int depth_last = min(row_depth_last, column_depth_range.y);
      if (!degenerate) {
        depth_first = max(depth_first, depth_lo);
        depth_last = min(depth_last, depth_hi);
      }
      uint address = uint(address_row + stride.x * u + stride.z * depth_first);
      for (int depth = depth_first; depth <= depth_last; ++depth) {
        const uint word = address >> 5u;
        uint evicted_word, evicted_mask;
        cacheBits(word, 1u << (address & 31u), w == 0 ? word & 3u : uint(depth) & 3u,
                  evicted_word, evicted_mask);
        if (evicted_mask != 0u) atomicOr(bits[evicted_word], evicted_mask);
        address += uint(stride.z);
      }
      // Next column: n_lo and n_hi drop by n_u, and |n_u| <= n_w.
      rem_lo -= n.x;
      rem_hi -= n.x;
      if (rem_lo < 0l) {
        rem_lo += n_w;
        --depth_lo;
      } else if (rem_lo >= n_w) {
        rem_lo -= n_w;
        ++depth_lo;
      }
      if (rem_hi < 0l) {
        rem_hi += n_w;
        --depth_hi;
      } else if (rem_hi >= n_w) {
        rem_hi -= n_w;
        ++depth_hi;
      }
    }
  }
  flushCache();
}
