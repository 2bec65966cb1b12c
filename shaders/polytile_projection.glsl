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

struct PolytileProjection {
  vec3 point;     // projected point, cell-local, in [-1/2, 1/2]^3; q itself if !valid
  int octant;     // solid octant 0..7 (bit k = + side on axis k) of the facelet; -1 if !valid
  int axis;       // the facelet lies on the plane q[axis] = 0; -1 if !valid
  bool valid;     // false exactly on a singular set (cell corners / edges) or a class without
                  // a projection (empty, full, non-manifold)
  mat3 jacobian;  // d point / d q, column j = derivative along q[j]; zero if !valid
};

// Tolerance of the "on a plane" decisions (inside the cell, on a facelet edge); the double
// reference uses 1e-12. A crossing q + mu v is a difference of O(1) values after a few float
// operations (Vulkan allows 2.5 ulp for a division), so it is off by a few ulp of 1/2
// (ulp = 6e-8); 1e-6 is about 16 ulp. It is needed where the exact crossing lies on a facelet
// edge, e.g. the lines through the centre (Corner3's and Edge4a's diagonals end on three edges
// at once): rounding makes them miss every facelet by ~1e-8. A candidate that needs it loses to
// any that qualifies exactly (polytileCrossSurface), so it only decides near-misses.
const float polytileProjectionTolerance = 1e-6;

// A direction field v(q) with its Jacobian jv (column j = d v / d q_j).
struct PolytileDirection {
  vec3 v;
  mat3 jv;
  bool ok;
};

PolytileProjection polytileInvalidProjection(vec3 q) {
  return PolytileProjection(q, -1, -1, false, mat3(0.0));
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

// The matrix with rows r0, r1, r2 (GLSL constructors take columns).
mat3 polytileFromRows(vec3 r0, vec3 r1, vec3 r2) { return transpose(mat3(r0, r1, r2)); }

// Lines meeting the cell edges {x = 1/2, y = 1/2} and {y = -1/2, z = -1/2}: L5's piece x >= y
// and Tripod6a's chamber x >= y >= z.
PolytileDirection polytileEdgePairDirection(vec3 q) {
  const float x = q.x, y = q.y, z = q.z;
  const vec3 v = vec3((0.5 - x) * (0.5 + y), (0.5 - y) * (0.5 + y), (0.5 + z) * (0.5 - y));
  const mat3 jv = polytileFromRows(vec3(-(0.5 + y), 0.5 - x, 0.0), vec3(0.0, -2.0 * y, 0.0),
                                   vec3(0.0, -(0.5 + z), 0.5 - y));
  return PolytileDirection(v, jv, true);
}

// The edge-pair field in sorted coordinates (sorted = P^T q, P a permutation), mapped back:
// exact, the entries of P are 0 and 1.
PolytileDirection polytileSortedEdgePairDirection(mat3 P, vec3 q) {
  const PolytileDirection sorted = polytileEdgePairDirection(transpose(P) * q);
  return PolytileDirection(P * sorted.v, P * sorted.jv * transpose(P), true);
}

// The permutation matrix whose column m is e_{index[m]}.
mat3 polytilePermutation(ivec3 index) {
  mat3 P = mat3(0.0);
  P[0][index.x] = 1.0;
  P[1][index.y] = 1.0;
  P[2][index.z] = 1.0;
  return P;
}

// L5: two pieces, mirror images across x = y.
PolytileDirection polytileLDirection(vec3 q) {
  return polytileSortedEdgePairDirection(
      polytilePermutation(q.x >= q.y ? ivec3(0, 1, 2) : ivec3(1, 0, 2)), q);
}

// Tripod6a: six chambers of the coordinate order (the same sort as the C++).
PolytileDirection polytileTripodDirection(vec3 q) {
  ivec3 index = ivec3(0, 1, 2);
  if (q[index.x] < q[index.y]) index.xy = index.yx;
  if (q[index.y] < q[index.z]) index.yz = index.zy;
  if (q[index.x] < q[index.y]) index.xy = index.yx;
  return polytileSortedEdgePairDirection(polytilePermutation(index), q);
}

// v / |v| and its Jacobian; ok = false when v = 0 (q on the congruence's own lines).
PolytileDirection polytileNormalized(vec3 v, mat3 jv) {
  const float len = length(v);
  if (!(len > 0.0)) return PolytileDirection(vec3(0.0), mat3(0.0), false);
  const vec3 n = v / len;
  return PolytileDirection(n, (mat3(1.0) - outerProduct(n, n)) * jv / len, true);
}

// Stair6b: w T(e1, e11) + (1 - w) T(e3, e12), unit directions, w = 1 on faces x+, z+ and 0 on
// x-, z- (docs/projections.md, "Blend").
PolytileDirection polytileStairDirection(vec3 q) {
  const PolytileDirection none = PolytileDirection(vec3(0.0), mat3(0.0), false);
  const float x = q.x, y = q.y, z = q.z;
  const float h = 1.0 - abs(x - z);
  if (!(h > 0.0)) return none;
  const float w = clamp(0.5 + 0.5 * (x + z) / h, 0.0, 1.0);
  const float s = x >= z ? 1.0 : -1.0;
  const vec3 grad_w = vec3(0.5 * (1.0 / h + s * (x + z) / (h * h)), 0.0,
                           0.5 * (1.0 / h - s * (x + z) / (h * h)));
  const vec3 d1 = vec3((0.5 - x) * (0.5 + y), (0.5 - y) * (0.5 + y), (z - 0.5) * (0.5 - y));
  const mat3 j1 = polytileFromRows(vec3(-(0.5 + y), 0.5 - x, 0.0), vec3(0.0, -2.0 * y, 0.0),
                                   vec3(0.0, 0.5 - z, 0.5 - y));
  const vec3 d3 = vec3((0.5 + x) * (0.5 + y), -(0.5 - y) * (0.5 + y), -(0.5 + z) * (0.5 - y));
  const mat3 j3 = polytileFromRows(vec3(0.5 + y, 0.5 + x, 0.0), vec3(0.0, 2.0 * y, 0.0),
                                   vec3(0.0, 0.5 + z, -(0.5 - y)));
  const PolytileDirection n1 = polytileNormalized(d1, j1), n3 = polytileNormalized(d3, j3);
  // d1 vanishes only on e1, e11 (where w = 1), d3 only on e3, e12 (w = 0): singular edges.
  if ((w > 0.0 && !n1.ok) || (w < 1.0 && !n3.ok)) return none;
  return PolytileDirection(w * n1.v + (1.0 - w) * n3.v,
                           outerProduct(n1.v - n3.v, grad_w) + w * n1.jv + (1.0 - w) * n3.jv,
                           true);
}

PolytileDirection polytileCanonicalDirection(uint cellClass, vec3 q) {
  switch (cellClass) {
    case 3u: return PolytileDirection(q + vec3(0.5), mat3(1.0), true);  // from the corner K
    case 4u:  // from the edge {y = -1/2, z = -1/2}
      return PolytileDirection(vec3(0.0, q.y + 0.5, q.z + 0.5),
                               mat3(vec3(0.0), vec3(0.0, 1.0, 0.0), vec3(0.0, 0.0, 1.0)), true);
    case 5u: return PolytileDirection(vec3(0.0, 0.0, 1.0), mat3(0.0), true);  // orthographic
    case 6u: return polytileLDirection(q);
    case 7u: return polytileTripodDirection(q);
    case 8u: return polytileStairDirection(q);
    default: return PolytileDirection(vec3(0.0), mat3(0.0), false);
  }
}

// The solid octant of the facelet of `pattern` holding `point` (on the plane q[k] = 0), or -1
// if none does. An in-plane coordinate within `tolerance` of 0 is on a facelet edge: either
// side will do (the C++ loop, with the tolerance as a parameter).
int polytileFaceletOctant(uint pattern, int k, vec3 point, float tolerance) {
  int quadrant = 0, ambiguous = 0;  // sign bits of the two in-plane coordinates
  for (int i = 0; i < 3; ++i) {
    if (i == k) continue;
    if (point[i] > tolerance) quadrant |= 1 << i;
    else if (point[i] >= -tolerance) ambiguous |= 1 << i;
  }
  for (int subset = ambiguous;; subset = (subset - 1) & ambiguous) {  // subsets of ambiguous
    const int low = quadrant | subset, high = low | (1 << k);
    const bool low_solid = ((pattern >> low) & 1u) != 0u;
    const bool high_solid = ((pattern >> high) & 1u) != 0u;
    if (low_solid != high_solid) return low_solid ? low : high;
    if (subset == 0) return -1;
  }
}

// Where the line q + mu v meets a facelet of `pattern`: of the points where it meets the
// planes q[k] = 0, the one inside the cell between a solid and an empty octant (nearest to q
// if several, which happens only where they coincide, on a facelet edge). A candidate that
// qualifies only within the tolerance (rounding put it just off its facelet or the cell) is
// taken only when none qualifies exactly: otherwise a point a rounding away from a facelet
// edge could take the facelet across it, far from the reference's crossing where the lines
// run nearly parallel to the facelets (Stair6b near its axis).
PolytileProjection polytileCrossSurface(uint pattern, vec3 q, PolytileDirection d) {
  PolytileProjection result = polytileInvalidProjection(q);
  float best_mu = 0.0;
  bool best_tolerated = true;
  for (int k = 0; k < 3; ++k) {
    if (d.v[k] == 0.0) continue;
    const float mu = -q[k] / d.v[k];
    vec3 point = q + mu * d.v;
    point[k] = 0.0;
    const float extent = max(abs(point.x), max(abs(point.y), abs(point.z)));
    int solid_octant = extent <= 0.5 ? polytileFaceletOctant(pattern, k, point, 0.0) : -1;
    const bool tolerated = solid_octant < 0;
    if (tolerated && extent <= 0.5 + polytileProjectionTolerance)
      solid_octant = polytileFaceletOctant(pattern, k, point, polytileProjectionTolerance);
    if (solid_octant < 0) continue;
    if (result.valid && ((tolerated && !best_tolerated) ||
                         (tolerated == best_tolerated && abs(mu) >= best_mu)))
      continue;
    best_mu = abs(mu);
    best_tolerated = tolerated;
    result.valid = true;
    result.axis = k;
    result.octant = solid_octant;
    result.point = clamp(point, vec3(-0.5), vec3(0.5));
  }
  if (!result.valid) return result;
  // Once, for the crossing chosen: P = q + mu(q) v(q) with mu = -q_k / v_k, so
  // dP/dq = I + v (grad mu)^T + mu dv/dq.
  const int k = result.axis;
  const float vk = d.v[k];
  const float mu = -q[k] / vk;
  vec3 grad_mu;
  for (int j = 0; j < 3; ++j) grad_mu[j] = (j == k ? -1.0 / vk : 0.0) + q[k] * d.jv[j][k] / (vk * vk);
  result.jacobian = mat3(1.0) + outerProduct(d.v, grad_mu) + mu * d.jv;
  for (int j = 0; j < 3; ++j) result.jacobian[j][k] = 0.0;  // P_k is 0 identically
  return result;
}

// The projection in the canonical frame of `cellClass` (CellClass values: 3 Corner3 ..
// 8 Stair6b; others are invalid): q, the point, axis, octant and Jacobian are canonical-frame.
PolytileProjection polytileProjectCanonical(uint cellClass, vec3 q) {
  const PolytileDirection d = polytileCanonicalDirection(cellClass, q);
  if (!d.ok || all(equal(d.v, vec3(0.0)))) return polytileInvalidProjection(q);
  const PolytileProjection result =
      polytileCrossSurface(polytileCanonicalPattern(cellClass), q, d);
  return result.valid ? result : polytileInvalidProjection(q);
}

// projectInCell: `configWord` is the pattern's configuration word (polytile_layout.h, produced
// by polycellConfigWord). M (canonical -> cell) is a signed permutation, so q_c = M^T q,
// P = M P_c and J = M J_c M^T are exact; the complement has the same surface, its solid octant
// is the one across the facelet.
PolytileProjection polytileProjectInCell(uint configWord, vec3 q) {
  const uint cell_class = configWord & kPolytileConfigClassMask;
  mat3 M = mat3(0.0);
  uvec3 codes;  // per column j: the row of its non-zero entry | 4 when it is -1
  for (int j = 0; j < 3; ++j) {
    codes[j] = (configWord >> (kPolytileConfigSymmetryShift + 3u * uint(j))) & 7u;
    M[j][codes[j] & 3u] = (codes[j] & 4u) != 0u ? -1.0 : 1.0;
  }
  const PolytileProjection canonical = polytileProjectCanonical(cell_class, transpose(M) * q);
  if (!canonical.valid) return polytileInvalidProjection(q);
  PolytileProjection result;
  result.valid = true;
  result.point = M * canonical.point;
  result.jacobian = M * canonical.jacobian * transpose(M);
  result.axis = int(codes[canonical.axis] & 3u);
  // Canonical octant bit j (the sign on axis j) lands on row codes[j] & 3, flipped if negative.
  result.octant = 0;
  for (int j = 0; j < 3; ++j)
    result.octant |= (((canonical.octant >> j) ^ int(codes[j] >> 2u)) & 1) << int(codes[j] & 3u);
  if (((configWord >> kPolytileConfigComplementBit) & 1u) != 0u) result.octant ^= 1 << result.axis;
  return result;
}

#endif  // POLYTILE_PROJECTION_GLSL
