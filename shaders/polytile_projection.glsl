// Per-cell projections of the polycell mapping (DESIGN §4) in GLSL, float precision: the port
// of the CPU reference host/mapping/cell_projection.{h,cpp}, checked against it by
// tests/test_cell_projection_gpu.cpp. A point q of a dual cell (cell-local, [-1/2, 1/2]^3)
// moves along a line whose direction its cell class chooses until it meets the polycube
// surface inside the cell. Derivations, per-class formulas, singular sets: docs/projections.md.
//
// An include file for any stage (no bindings, no extensions of its own; the includer has
// GL_GOOGLE_include_directive on, which also serves the layout include below). It defines
// only names starting with polytile / Polytile.
#ifndef POLYTILE_PROJECTION_GLSL
#define POLYTILE_PROJECTION_GLSL

#include "shared/polytile_layout.h"

// The cells served (kPolytileCells*): a constant the includer may define first (a
// specialization constant, say) for draws whose fragments it knows map through direct records
// only, of Flat4b cells or of no Stair6b cell; the other cases' code then drops out.
#ifndef POLYTILE_CELLS
#define POLYTILE_CELLS kPolytileCellsAny
#endif

struct PolytileProjection {
  vec3 point;     // projected point, cell-local, in [-1/2, 1/2]^3; q itself if !valid
  int octant;     // solid octant 0..7 (bit k = + side on axis k) of the facelet; -1 if !valid
  int axis;       // the facelet lies on the plane q[axis] = 0; -1 if !valid
  bool valid;     // false exactly on a singular set (cell corners / edges) or a class without
                  // a projection (empty, full, non-manifold)
  vec3 dpoint_x;  // d point / d q applied to the tangents tx and ty; zero if !valid
  vec3 dpoint_y;
  float step_squared;  // max(|dpoint_x|^2, |dpoint_y|^2); 0 if !valid
};

// Tolerance of the "on a plane" decisions (inside the cell, on a facelet edge); the double
// reference uses 1e-12. A crossing q + mu v is a difference of O(1) values after a few float
// operations (Vulkan allows 2.5 ulp for a division), so it is off by a few ulp of 1/2
// (ulp = 6e-8); 1e-6 is about 16 ulp. It is needed where the exact crossing lies on a facelet
// edge, e.g. the lines through the centre (Corner3's and Edge4a's diagonals end on three edges
// at once): rounding makes them miss every facelet by ~1e-8. A candidate that needs it loses to
// any that qualifies exactly (polytileCrossSurface), so it only decides near-misses.
const float polytileProjectionTolerance = 1e-6;

// A direction field v(q) with its derivatives along the two tangents (dv = d v / d q . t).
// Only the line through q matters, not the length of v: the crossing and its derivatives are
// the same for any length, so the fields stay unnormalized, except Stair6b's two, which its
// blend needs of unit length.
struct PolytileDirection {
  vec3 v;
  vec3 dvx;
  vec3 dvy;
  bool ok;
};

PolytileProjection polytileInvalidProjection(vec3 q) {
  return PolytileProjection(q, -1, -1, false, vec3(0.0), vec3(0.0), 0.0);
}

// The solid octants of the canonical frame (cell_config.cpp, canonicalPattern()).
uint polytileCanonicalPattern(uint cellClass) {
  switch (cellClass) {
    case 3u: return 0x01u;  // Corner3: {0}
    case 4u: return 0x03u;  // Edge4a: {0, 1}
    case 5u: return 0x0Fu;  // Flat4b: {0, 1, 2, 3}
    case 6u: return 0x07u;  // L5: {0, 1, 2}
    case 7u: return 0x17u;  // Tripod6a: {0, 1, 2, 4}
    case 8u: return 0x8Bu;  // Stair6b: {0, 1, 3, 7}
    default: return 0u;
  }
}

// v / |v| with its derivatives; ok = false where v = 0 (q on the field's own singular lines).
PolytileDirection polytileNormalized(vec3 v, vec3 dvx, vec3 dvy) {
  const float len = length(v);
  if (!(len > 0.0)) return PolytileDirection(vec3(0.0), vec3(0.0), vec3(0.0), false);
  const vec3 n = v / len;
  return PolytileDirection(n, (dvx - n * dot(n, dvx)) / len, (dvy - n * dot(n, dvy)) / len, true);
}

// Every class's field, in the sorted frame (polytileProjectInCell), has components
// v_i = (a_i + b_i s_i)(c_i + d_i s_y): Corner3 the line from the corner K, Edge4a from the
// edge {y = -1/2, z = -1/2}, Flat4b orthographic, L5 and Tripod6a the lines meeting the cell
// edges {x = 1/2, y = 1/2} and {y = -1/2, z = -1/2} in their chamber, Stair6b its two fields
// T(e1, e11) and T(e3, e12) (docs/projections.md). One formula, not one branch a class: a
// shader runs the branches of every class its lanes take, and on a CPU device all of them.
PolytileDirection polytileBilinearField(vec3 a, vec3 b, vec3 c, vec3 d, vec3 s, vec3 tx, vec3 ty) {
  const vec3 first = a + b * s;
  const vec3 second = c + d * s.y;
  const vec3 v = first * second;
  return PolytileDirection(v, b * tx * second + first * d * tx.y, b * ty * second + first * d * ty.y,
                           any(notEqual(v, vec3(0.0))));
}

PolytileDirection polytileCanonicalDirection(uint cellClass, vec3 s, vec3 tx, vec3 ty) {
  const PolytileDirection none = PolytileDirection(vec3(0.0), vec3(0.0), vec3(0.0), false);
  if (cellClass < 3u || cellClass > 8u) return none;
  const bool edge_pair = cellClass >= 6u;  // L5, Tripod6a and both fields of Stair6b
  const bool stair = POLYTILE_CELLS == kPolytileCellsAny && cellClass == 8u;
  const vec3 a = cellClass == 3u   ? vec3(0.5)
                 : cellClass == 4u ? vec3(0.0, 0.5, 0.5)
                 : cellClass == 5u ? vec3(0.0, 0.0, 1.0)
                 : stair           ? vec3(0.5, 0.5, -0.5)
                                   : vec3(0.5);
  const vec3 b = cellClass == 3u   ? vec3(1.0)
                 : cellClass == 4u ? vec3(0.0, 1.0, 1.0)
                 : cellClass == 5u ? vec3(0.0)
                                   : vec3(-1.0, -1.0, 1.0);
  const vec3 c = edge_pair ? vec3(0.5) : vec3(1.0);
  const vec3 d = edge_pair ? vec3(1.0, 1.0, -1.0) : vec3(0.0);
  const PolytileDirection field = polytileBilinearField(a, b, c, d, s, tx, ty);
  if (!stair) return field;
  const PolytileDirection n1 = polytileNormalized(field.v, field.dvx, field.dvy);

  // Stair6b: w T(e1, e11) + (1 - w) T(e3, e12), w = 1 on faces x+, z+ and 0 on x-, z-
  // (docs/projections.md, "Blend").
  const float x = s.x, z = s.z;
  const float h = 1.0 - abs(x - z);
  if (!(h > 0.0)) return none;
  const float w = clamp(0.5 + 0.5 * (x + z) / h, 0.0, 1.0);
  const float sign_xz = x >= z ? 1.0 : -1.0;
  const vec3 grad_w = vec3(0.5 * (1.0 / h + sign_xz * (x + z) / (h * h)), 0.0,
                           0.5 * (1.0 / h - sign_xz * (x + z) / (h * h)));
  const PolytileDirection field3 =
      polytileBilinearField(vec3(0.5, -0.5, -0.5), vec3(1.0, 1.0, -1.0), c, d, s, tx, ty);
  const PolytileDirection n3 = polytileNormalized(field3.v, field3.dvx, field3.dvy);
  // T(e1, e11) vanishes only on e1, e11 (where w = 1), T(e3, e12) only on e3, e12 (w = 0).
  if ((w > 0.0 && !n1.ok) || (w < 1.0 && !n3.ok)) return none;
  const vec3 difference = n1.v - n3.v;
  return PolytileDirection(w * n1.v + (1.0 - w) * n3.v,
                           difference * dot(grad_w, tx) + w * n1.dvx + (1.0 - w) * n3.dvx,
                           difference * dot(grad_w, ty) + w * n1.dvy + (1.0 - w) * n3.dvy, true);
}

// The solid octant of `pattern` whose facelet on the plane q[k] = 0 holds `point`, with
// `low` the octant on the - side of the plane; -1 if the plane there separates nothing.
int polytileSeparatedOctant(uint pattern, int k, int low) {
  const int high = low | (1 << k);
  const bool low_solid = ((pattern >> low) & 1u) != 0u;
  const bool high_solid = ((pattern >> high) & 1u) != 0u;
  return low_solid != high_solid ? (low_solid ? low : high) : -1;
}

// The solid octant of the facelet of `pattern` holding `point` (on the plane q[k] = 0), or -1
// if none does. An in-plane coordinate within `tolerance` of 0 is on a facelet edge: either
// side will do. The C++ loop tries the subsets of those coordinates' bits from all of them
// down to none; this takes the same first success without a loop.
int polytileFaceletOctant(uint pattern, int k, vec3 point, float tolerance) {
  const int lower = k == 0 ? 1 : 0, higher = k == 2 ? 1 : 2;  // the in-plane axes
  const int quadrant = (point[lower] > tolerance ? 1 << lower : 0) |
                       (point[higher] > tolerance ? 1 << higher : 0);
  const bool lower_ambiguous = abs(point[lower]) <= tolerance;
  const bool higher_ambiguous = abs(point[higher]) <= tolerance;
  int octant = polytileSeparatedOctant(pattern, k, quadrant);
  int candidate = polytileSeparatedOctant(pattern, k, quadrant | (1 << lower));
  if (lower_ambiguous && candidate >= 0) octant = candidate;
  candidate = polytileSeparatedOctant(pattern, k, quadrant | (1 << higher));
  if (higher_ambiguous && candidate >= 0) octant = candidate;
  candidate = polytileSeparatedOctant(pattern, k, quadrant | (1 << lower) | (1 << higher));
  if (lower_ambiguous && higher_ambiguous && candidate >= 0) octant = candidate;
  return octant;
}

// Where the line q + mu v meets a facelet of `pattern`: of the points where it meets the
// planes q[k] = 0, the one inside the cell between a solid and an empty octant (nearest to q
// if several, which happens only where they coincide, on a facelet edge). Candidates that
// qualify only within the tolerance (rounding put them just off their facelet or the cell) are
// tried only when none qualifies exactly: otherwise a point a rounding away from a facelet
// edge could take the facelet across it, far from the reference's crossing where the lines
// run nearly parallel to the facelets (Stair6b near its axis). The candidates are tried in
// the order the line meets their planes, nearest first, so the first that qualifies is the
// one; each is a loop iteration, not a branch: a CPU device runs both sides of a branch, but a
// loop only as long as one of its lanes is still in it, and most lanes stop at the first
// candidate (the counter is reset for the tolerant round, so the compiler does not unroll the
// loop into branches).
PolytileProjection polytileCrossSurface(uint pattern, vec3 q, PolytileDirection d, vec3 tx,
                                        vec3 ty) {
  PolytileProjection result = polytileInvalidProjection(q);
  // The planes by |mu|, the plane the line runs along (v_k = 0) last; a stable sort, so of two
  // at the same distance the lower axis comes first, as in the reference.
  vec3 mus;
  for (int k = 0; k < 3; ++k) mus[k] = d.v[k] != 0.0 ? -q[k] / d.v[k] : 0.0;
  vec3 sorted_reach = mix(abs(mus), vec3(1e30), equal(d.v, vec3(0.0)));
  ivec3 order = ivec3(0, 1, 2);
  if (sorted_reach.y < sorted_reach.x) { order.xy = order.yx; sorted_reach.xy = sorted_reach.yx; }
  if (sorted_reach.z < sorted_reach.y) { order.yz = order.zy; sorted_reach.yz = sorted_reach.zy; }
  if (sorted_reach.y < sorted_reach.x) { order.xy = order.yx; sorted_reach.xy = sorted_reach.yx; }
  float tolerance = 0.0;
  int i = 0;
  while (true) {
    const int k = i == 0 ? order.x : (i == 1 ? order.y : order.z);
    const float mu = mus[k];
    vec3 point = q + mu * d.v;
    point[k] = 0.0;
    const float extent = max(abs(point.x), max(abs(point.y), abs(point.z)));
    const int solid_octant = d.v[k] != 0.0 && extent <= 0.5 + tolerance
                                 ? polytileFaceletOctant(pattern, k, point, tolerance)
                                 : -1;
    if (solid_octant >= 0) {
      result.valid = true;
      result.axis = k;
      result.octant = solid_octant;
      result.point = clamp(point, vec3(-0.5), vec3(0.5));
      break;
    }
    ++i;
    if (i == 3) {
      if (tolerance > 0.0) break;
      tolerance = polytileProjectionTolerance;
      i = 0;
    }
  }
  if (!result.valid) return result;
  // Once, for the crossing chosen: P = q + mu(q) v(q) with mu = -q_k / v_k, so
  // dP t = t + v (grad mu . t) + mu dv t with grad mu . t = -(t_k + mu (dv t)_k) / v_k.
  const int k = result.axis;
  const float vk = d.v[k];
  const float mu = mus[k];
  result.dpoint_x = tx + d.v * (-(tx[k] + mu * d.dvx[k]) / vk) + mu * d.dvx;
  result.dpoint_y = ty + d.v * (-(ty[k] + mu * d.dvy[k]) / vk) + mu * d.dvy;
  result.dpoint_x[k] = 0.0;  // P_k is 0 identically
  result.dpoint_y[k] = 0.0;
  result.step_squared =
      max(dot(result.dpoint_x, result.dpoint_x), dot(result.dpoint_y, result.dpoint_y));
  return result;
}

// projectInCell, with the derivative of the point along the tangents tx and ty (d q of two
// screen steps; pass the unit vectors for the Jacobian's columns). `configWord` is the
// pattern's configuration word (polytile_layout.h, produced by polycellConfigWord). M
// (canonical -> cell) is a signed permutation; L5 and Tripod6a further sort the coordinates
// into their chamber (a permutation P that leaves their canonical pattern as it is), so the
// field is the one formula above in the sorted frame s = (M P)^T q. Points and tangents move
// between frames exactly (the entries are 0 and +-1); the complement has the same surface, its
// solid octant is the one across the facelet.
PolytileProjection polytileProjectInCell(uint configWord, vec3 q, vec3 tx, vec3 ty) {
  uvec3 codes;  // per column j of M: the row of its non-zero entry | 4 when it is -1
  for (int j = 0; j < 3; ++j) codes[j] = (configWord >> (kPolytileConfigSymmetryShift + 3u * uint(j))) & 7u;
  if (POLYTILE_CELLS == kPolytileCellsFlat) {
    // Flat4b's field is v = e_z in the sorted frame (which M alone gives: no chamber): the line
    // meets the plane z = 0 at (s.x, s.y, 0), covered by the pattern's facelets wherever the
    // cell is, so polytileCrossSurface's point, octant, tolerance rounds and derivatives come
    // without the field or the frames. The sorted z is the cell's row codes[2]: the crossing is
    // q with that coordinate zeroed (M moves coordinates exactly), the tangents likewise; the
    // sorted octant's in-plane bits are s_j >= -tolerance (s_j = +-q[row j]: a coordinate on a
    // facelet edge takes the + side, as polytileFaceletOctant does), its z bit 0 (the solid
    // side).
    const int axis = int(codes[2] & 3u);
    vec3 point = q;
    point[axis] = 0.0;
    const float extent = max(abs(point.x), max(abs(point.y), abs(point.z)));
    const float tolerance = extent <= 0.5 ? 0.0 : polytileProjectionTolerance;
    if (!(extent <= 0.5 + tolerance)) return polytileInvalidProjection(q);
    PolytileProjection result;
    result.valid = true;
    result.point = clamp(point, vec3(-0.5), vec3(0.5));
    result.dpoint_x = tx;
    result.dpoint_x[axis] = 0.0;
    result.dpoint_y = ty;
    result.dpoint_y[axis] = 0.0;
    result.step_squared =
        max(dot(result.dpoint_x, result.dpoint_x), dot(result.dpoint_y, result.dpoint_y));
    result.axis = axis;
    result.octant = int(codes[2] >> 2u) << axis;
    for (int j = 0; j < 2; ++j) {
      const int row = int(codes[j] & 3u);
      const bool negative = (codes[j] & 4u) != 0u;
      const bool high = (negative ? -q[row] : q[row]) >= -tolerance;
      result.octant |= int(high != negative) << row;
    }
    if (((configWord >> kPolytileConfigComplementBit) & 1u) != 0u) result.octant ^= 1 << axis;
    return result;
  }
  const uint cell_class = configWord & kPolytileConfigClassMask;
  vec3 canonical;  // M^T q
  for (int j = 0; j < 3; ++j) canonical[j] = (codes[j] & 4u) != 0u ? -q[codes[j] & 3u] : q[codes[j] & 3u];
  // The chamber: L5 orders x, y; Tripod6a all three (the C++ sort, the same swaps).
  ivec3 index = ivec3(0, 1, 2);
  if (cell_class == 6u || cell_class == 7u) {
    if (canonical[index.x] < canonical[index.y]) index.xy = index.yx;
    if (cell_class == 7u) {
      if (canonical[index.y] < canonical[index.z]) index.yz = index.zy;
      if (canonical[index.x] < canonical[index.y]) index.xy = index.yx;
    }
  }
  const uvec3 sorted_codes = uvec3(codes[index.x], codes[index.y], codes[index.z]);
  // s = (M P)^T q: the chamber's order of the canonical coordinates; the tangents likewise, by
  // selects rather than a matrix product (a CPU device runs selects cheaper).
  const vec3 s = vec3(canonical[index.x], canonical[index.y], canonical[index.z]);
  vec3 sx, sy;
  for (int j = 0; j < 3; ++j) {
    const uint row = sorted_codes[j] & 3u;
    const float sign_j = (sorted_codes[j] & 4u) != 0u ? -1.0 : 1.0;
    sx[j] = sign_j * tx[row];
    sy[j] = sign_j * ty[row];
  }

  const PolytileDirection d = polytileCanonicalDirection(cell_class, s, sx, sy);
  if (!d.ok || all(equal(d.v, vec3(0.0)))) return polytileInvalidProjection(q);
  const PolytileProjection sorted = polytileCrossSurface(polytileCanonicalPattern(cell_class), s, d, sx, sy);
  if (!sorted.valid) return polytileInvalidProjection(q);
  // Back to the cell by M P: column j is e_row, signed, built from selects (a write at a
  // per-lane index costs a CPU device more).
  mat3 R;
  for (int j = 0; j < 3; ++j)
    R[j] = mix(vec3(0.0), vec3((sorted_codes[j] & 4u) != 0u ? -1.0 : 1.0),
               equal(uvec3(sorted_codes[j] & 3u), uvec3(0u, 1u, 2u)));
  PolytileProjection result;
  result.valid = true;
  result.point = R * sorted.point;
  result.dpoint_x = R * sorted.dpoint_x;
  result.dpoint_y = R * sorted.dpoint_y;
  result.step_squared = sorted.step_squared;  // R is an isometry
  result.axis = int(sorted_codes[sorted.axis] & 3u);
  // Sorted octant bit j (the sign on axis j) lands on row sorted_codes[j] & 3, flipped if
  // negative.
  result.octant = 0;
  for (int j = 0; j < 3; ++j)
    result.octant |= (((sorted.octant >> j) ^ int(sorted_codes[j] >> 2u)) & 1) << int(sorted_codes[j] & 3u);
  if (((configWord >> kPolytileConfigComplementBit) & 1u) != 0u) result.octant ^= 1 << result.axis;
  return result;
}

#endif  // POLYTILE_PROJECTION_GLSL
