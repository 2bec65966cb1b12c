#include "mapping/cell_projection.h"

#include <array>
#include <cmath>
#include <utility>

namespace polytile {

namespace {

// Every projection here is "move q along a line until it meets the surface": a class (and the
// piece of the cell q is in) only chooses the line's direction v(q). The meeting point, its
// facelet and the Jacobian are then computed the same way for all classes (crossSurface).
struct Direction {
  glm::dvec3 v{0.0};
  glm::dmat3 jv{0.0};  // jv[j][i] = d v_i / d q_j (glm columns are derivatives)
  bool ok = false;
};

// Tolerance for "on a plane" decisions: the arithmetic is exact up to rounding of O(1) values.
constexpr double kTolerance = 1e-12;

glm::dmat3 fromRows(const glm::dvec3& r0, const glm::dvec3& r1, const glm::dvec3& r2) {
  return glm::transpose(glm::dmat3(r0, r1, r2));
}

// Lines meeting the cell edges {x = 1/2, y = 1/2} and {y = -1/2, z = -1/2} (a two-line
// congruence), as a polynomial direction pointing towards the first edge. Used for L5 (piece
// x >= y) and Tripod6a (chamber x >= y >= z); see docs/projections.md.
Direction edgePairDirection(const glm::dvec3& q, bool derivatives) {
  const double x = q.x, y = q.y, z = q.z;
  Direction d;
  d.v = {(0.5 - x) * (0.5 + y), (0.5 - y) * (0.5 + y), (0.5 + z) * (0.5 - y)};
  if (derivatives)
    d.jv = fromRows({-(0.5 + y), 0.5 - x, 0.0}, {0.0, -2.0 * y, 0.0}, {0.0, -(0.5 + z), 0.5 - y});
  d.ok = true;
  return d;
}

// Direction computed in permuted coordinates (sorted[m] = q[index[m]]), mapped back.
Direction permuteBack(const Direction& sorted, const int index[3], bool derivatives) {
  Direction d;
  d.ok = sorted.ok;
  for (int m = 0; m < 3; ++m) {
    d.v[index[m]] = sorted.v[m];
    if (derivatives)
      for (int n = 0; n < 3; ++n) d.jv[index[n]][index[m]] = sorted.jv[n][m];
  }
  return d;
}

Direction cornerDirection(const glm::dvec3& q) {  // central from the corner (-1/2, -1/2, -1/2)
  Direction d;
  d.v = q + glm::dvec3(0.5);
  d.jv = glm::dmat3(1.0);
  d.ok = true;
  return d;
}

Direction edgeDirection(const glm::dvec3& q) {  // central from the edge {y = -1/2, z = -1/2}
  Direction d;
  d.v = {0.0, q.y + 0.5, q.z + 0.5};
  d.jv = fromRows({0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0});
  d.ok = true;
  return d;
}

Direction flatDirection() {  // orthographic onto z = 0
  Direction d;
  d.v = {0.0, 0.0, 1.0};
  d.ok = true;
  return d;
}

// L5: two pieces, mirror images across x = y.
Direction lDirection(const glm::dvec3& q, bool derivatives) {
  if (q.x >= q.y) return edgePairDirection(q, derivatives);
  const int index[3] = {1, 0, 2};
  return permuteBack(edgePairDirection({q.y, q.x, q.z}, derivatives), index, derivatives);
}

// Tripod6a: six chambers of the coordinate order.
Direction tripodDirection(const glm::dvec3& q, bool derivatives) {
  int index[3] = {0, 1, 2};
  if (q[index[0]] < q[index[1]]) std::swap(index[0], index[1]);
  if (q[index[1]] < q[index[2]]) std::swap(index[1], index[2]);
  if (q[index[0]] < q[index[1]]) std::swap(index[0], index[1]);
  return permuteBack(edgePairDirection({q[index[0]], q[index[1]], q[index[2]]}, derivatives), index,
                     derivatives);
}

// v / |v| and, with `derivatives`, its Jacobian; false when v = 0 (q on the congruence's own
// lines).
bool normalize(const glm::dvec3& v, const glm::dmat3& jv, bool derivatives, glm::dvec3& n,
               glm::dmat3& jn) {
  const double length = glm::length(v);
  if (!(length > 0.0)) return false;
  n = v / length;
  if (derivatives) jn = (glm::dmat3(1.0) - glm::outerProduct(n, n)) * jv / length;
  return true;
}

// Stair6b: a blend of two two-line congruences, T(e1, e11) (exact on faces x+, z+, y+, y-) and
// its image T(e3, e12) (exact on x-, z-, y+, y-), weighted by w = 1 on x+ and z+, 0 on x- and
// z-; on y+ and y- both are orthographic in the same direction, so any blend is. w is constant
// on half-planes through the edges {x = 1/2, z = -1/2} and {x = -1/2, z = 1/2}, where it jumps
// (those two edges are singular anyway: the face rules disagree there). No piecewise two-line
// construction can turn between the two families continuously; the blend can. Known weakness:
// near the segment (1/2, 0, -1/2) - (-1/2, 0, 1/2), which symmetry sends to the centre, the lines
// run nearly parallel to the y = 0 facelets and |J| grows like 1/distance.
Direction stairDirection(const glm::dvec3& q, bool derivatives) {
  const double x = q.x, y = q.y, z = q.z;
  Direction d;
  const double h = 1.0 - std::fabs(x - z);
  if (!(h > 0.0)) return d;
  const double w = glm::clamp(0.5 + 0.5 * (x + z) / h, 0.0, 1.0);
  const double s = x >= z ? 1.0 : -1.0;
  const glm::dvec3 grad_w(0.5 * (1.0 / h + s * (x + z) / (h * h)), 0.0,
                          0.5 * (1.0 / h - s * (x + z) / (h * h)));
  const glm::dvec3 d1((0.5 - x) * (0.5 + y), (0.5 - y) * (0.5 + y), (z - 0.5) * (0.5 - y));
  const glm::dmat3 j1 =
      fromRows({-(0.5 + y), 0.5 - x, 0.0}, {0.0, -2.0 * y, 0.0}, {0.0, 0.5 - z, 0.5 - y});
  const glm::dvec3 d3((0.5 + x) * (0.5 + y), -(0.5 - y) * (0.5 + y), -(0.5 + z) * (0.5 - y));
  const glm::dmat3 j3 =
      fromRows({0.5 + y, 0.5 + x, 0.0}, {0.0, 2.0 * y, 0.0}, {0.0, 0.5 + z, -(0.5 - y)});
  glm::dvec3 n1(0.0), n3(0.0);
  glm::dmat3 jn1(0.0), jn3(0.0);
  const bool ok1 = normalize(d1, j1, derivatives, n1, jn1),
             ok3 = normalize(d3, j3, derivatives, n3, jn3);
  // d1 vanishes only on e1, e11 (where w = 1), d3 only on e3, e12 (w = 0): singular edges.
  if ((w > 0.0 && !ok1) || (w < 1.0 && !ok3)) return d;
  d.v = w * n1 + (1.0 - w) * n3;
  if (derivatives) d.jv = glm::outerProduct(n1 - n3, grad_w) + w * jn1 + (1.0 - w) * jn3;
  d.ok = true;
  return d;
}

// Without `derivatives` the direction's Jacobian may be left zero.
Direction canonicalDirection(CellClass cell_class, const glm::dvec3& q, bool derivatives) {
  switch (cell_class) {
    case CellClass::Corner3: return cornerDirection(q);
    case CellClass::Edge4a: return edgeDirection(q);
    case CellClass::Flat4b: return flatDirection();
    case CellClass::L5:
      return lDirection(q, derivatives);
    case CellClass::Tripod6a:
      return tripodDirection(q, derivatives);
    case CellClass::Stair6b:
      return stairDirection(q, derivatives);
    default: return {};
  }
}

// Where the line q + mu v meets a facelet of `pattern`: of the (at most three) points where it
// meets the planes q[k] = 0, the one inside the cell whose two adjacent octants are one solid,
// one empty. Each class's line meets the surface exactly once inside the cell, so at most one
// candidate qualifies (several only where they coincide, on a facelet edge: then the nearest,
// of equally near ones the lowest axis). The candidates are tried nearest first, so the first
// that qualifies is the one.
CellProjection crossSurface(uint8_t pattern, const glm::dvec3& q, const Direction& d,
                            bool derivatives) {
  CellProjection result;
  double mus[3] = {0.0, 0.0, 0.0};
  int order[3], candidates = 0;
  for (int k = 0; k < 3; ++k) {
    if (d.v[k] == 0.0) continue;
    mus[k] = -q[k] / d.v[k];
    // Insertion by |mu|, after the equally near ones (lower axes).
    int at = candidates++;
    for (; at > 0 && std::fabs(mus[order[at - 1]]) > std::fabs(mus[k]); --at)
      order[at] = order[at - 1];
    order[at] = k;
  }
  for (int c = 0; c < candidates; ++c) {
    const int k = order[c];
    const double mu = mus[k];
    glm::dvec3 point = q + mu * d.v;
    point[k] = 0.0;
    bool inside = true;
    int quadrant = 0, ambiguous = 0;  // sign bits of the two in-plane coordinates
    for (int i = 0; i < 3; ++i) {
      if (i == k) continue;
      if (std::fabs(point[i]) > 0.5 + kTolerance) inside = false;
      if (point[i] > kTolerance) quadrant |= 1 << i;
      else if (point[i] >= -kTolerance) ambiguous |= 1 << i;  // on a facelet edge: either side
    }
    if (!inside) continue;
    int solid_octant = -1;
    for (int subset = ambiguous;; subset = (subset - 1) & ambiguous) {
      const int low = quadrant | subset, high = low | (1 << k);
      const bool low_solid = (pattern >> low) & 1, high_solid = (pattern >> high) & 1;
      if (low_solid != high_solid) {
        solid_octant = low_solid ? low : high;
        break;
      }
      if (subset == 0) break;
    }
    if (solid_octant < 0) continue;
    result.valid = true;
    result.axis = k;
    result.octant = solid_octant;
    result.point = glm::clamp(point, glm::dvec3(-0.5), glm::dvec3(0.5));
    if (derivatives) {
      // P = q + mu(q) v(q) with mu = -q_k / v_k: dP/dq = I + v (grad mu)^T + mu dv/dq.
      glm::dvec3 grad_mu(0.0);
      for (int j = 0; j < 3; ++j)
        grad_mu[j] = (j == k ? -1.0 / d.v[k] : 0.0) + q[k] * d.jv[j][k] / (d.v[k] * d.v[k]);
      result.jacobian = glm::dmat3(1.0) + glm::outerProduct(d.v, grad_mu) + mu * d.jv;
      for (int j = 0; j < 3; ++j) result.jacobian[j][k] = 0.0;  // exactly: P_k is 0 identically
    }
    break;
  }
  return result;
}

CellProjection invalidProjection(const glm::dvec3& q) {
  CellProjection result;
  result.point = q;
  return result;
}

bool isManifoldClass(CellClass cell_class) {
  return cell_class != CellClass::Empty && cell_class != CellClass::Full &&
         cell_class != CellClass::NonManifold;
}

}  // namespace

CellProjection projectCanonical(CellClass cell_class, const glm::dvec3& q,
                                ProjectionJacobian jacobian) {
  if (!isManifoldClass(cell_class)) return invalidProjection(q);
  const bool derivatives = jacobian == ProjectionJacobian::Compute;
  const Direction d = canonicalDirection(cell_class, q, derivatives);
  if (!d.ok || d.v == glm::dvec3(0.0)) return invalidProjection(q);
  CellProjection result = crossSurface(canonicalPattern(cell_class), q, d, derivatives);
  if (!result.valid) return invalidProjection(q);
  return result;
}

namespace {

// A cube symmetry as projectInCell applies it: the signed permutation taking canonical-frame
// offsets to cell-frame offsets (and back, exactly), as where it sends each axis with its sign,
// and each octant. Built once from cubeSymmetries().
struct SymmetryFrame {
  std::array<int, 3> axis{};     // the cell axis of canonical axis j
  std::array<double, 3> sign{};  // canonical q[j] = sign[j] * cell q[axis[j]]
  std::array<uint8_t, 8> octant{};
};

const std::array<SymmetryFrame, kCubeSymmetryCount>& symmetryFrames() {
  static const std::array<SymmetryFrame, kCubeSymmetryCount> frames = [] {
    std::array<SymmetryFrame, kCubeSymmetryCount> built{};
    for (int s = 0; s < kCubeSymmetryCount; ++s) {
      const glm::mat<3, 3, int>& symmetry = cubeSymmetries()[size_t(s)].matrix;
      SymmetryFrame& frame = built[size_t(s)];
      for (int axis = 0; axis < 3; ++axis)
        for (int row = 0; row < 3; ++row)
          if (symmetry[axis][row] != 0) {
            frame.axis[size_t(axis)] = row;
            frame.sign[size_t(axis)] = double(symmetry[axis][row]);
          }
      for (int octant = 0; octant < 8; ++octant) {
        const glm::dvec3 offset((octant & 1) ? 1.0 : -1.0, (octant & 2) ? 1.0 : -1.0,
                                (octant & 4) ? 1.0 : -1.0);
        const glm::dvec3 cell_offset = glm::dmat3(symmetry) * offset;
        frame.octant[size_t(octant)] =
            uint8_t((cell_offset.x > 0 ? 1 : 0) | (cell_offset.y > 0 ? 2 : 0) |
                    (cell_offset.z > 0 ? 4 : 0));
      }
    }
    return built;
  }();
  return frames;
}

// projectInCell for a Flat4b cell, in the cell's own frame: its field is orthographic onto the
// canonical plane z = 0, so the crossing is q with the coordinate of that plane's axis zeroed,
// every in-plane point is on a facelet (the canonical solid octants are the four below the
// plane), and the Jacobian is the identity less that axis. The same decisions as crossSurface
// in the canonical frame (the signed permutation moves coordinates exactly): most cells of a
// polycube are flat, and the general path's frame changes and line search are most of the
// coordinate optimization's mapping time.
CellProjection projectFlat(const SymmetryFrame& frame, bool complement, const glm::dvec3& q,
                           ProjectionJacobian jacobian) {
  CellProjection result;
  int canonical_octant = 0;  // z bit 0: the solid side; in-plane bits: a coordinate >= -tol
  for (int j = 0; j < 2; ++j) {
    const double coordinate = frame.sign[size_t(j)] * q[frame.axis[size_t(j)]];
    if (std::fabs(coordinate) > 0.5 + kTolerance) return invalidProjection(q);
    if (coordinate >= -kTolerance) canonical_octant |= 1 << j;
  }
  const int axis = frame.axis[2];
  result.valid = true;
  result.point = glm::clamp(q, glm::dvec3(-0.5), glm::dvec3(0.5));
  result.point[axis] = 0.0;
  if (jacobian == ProjectionJacobian::Compute) {
    result.jacobian = glm::dmat3(1.0);
    result.jacobian[axis][axis] = 0.0;
  }
  result.axis = axis;
  result.octant = frame.octant[size_t(canonical_octant)];
  if (complement) result.octant ^= 1 << axis;
  return result;
}

}  // namespace

CellProjection projectInCell(uint8_t pattern, const glm::dvec3& q, ProjectionJacobian jacobian) {
  const CellConfig& config = cellConfig(pattern);
  if (!isManifoldClass(config.cell_class)) return invalidProjection(q);
  // The symmetry maps canonical-frame offsets to cell-frame offsets; it is a signed permutation,
  // so its inverse is its transpose and every transform below is exact.
  const SymmetryFrame& frame = symmetryFrames()[config.symmetry];
  if (config.cell_class == CellClass::Flat4b)
    return projectFlat(frame, config.complement, q, jacobian);
  // The frame changes as the signed permutations they are (the matrix products' other terms
  // are zeros): q_canonical[j] = sign[j] q[axis[j]], and back.
  glm::dvec3 canonical_q;
  for (size_t j = 0; j < 3; ++j) canonical_q[int(j)] = frame.sign[j] * q[frame.axis[j]];
  const CellProjection canonical = projectCanonical(config.cell_class, canonical_q, jacobian);
  if (!canonical.valid) return invalidProjection(q);
  CellProjection result;
  result.valid = true;
  for (size_t j = 0; j < 3; ++j)
    result.point[frame.axis[j]] = frame.sign[j] * canonical.point[int(j)];
  if (jacobian == ProjectionJacobian::Compute)
    for (size_t k = 0; k < 3; ++k)
      for (size_t i = 0; i < 3; ++i)
        result.jacobian[frame.axis[k]][frame.axis[i]] =
            frame.sign[i] * frame.sign[k] * canonical.jacobian[int(k)][int(i)];
  result.axis = frame.axis[size_t(canonical.axis)];
  result.octant = frame.octant[size_t(canonical.octant)];
  // Complement: same surface, solid and empty swapped; the solid side is across the facelet.
  if (config.complement) result.octant ^= 1 << result.axis;
  return result;
}

}  // namespace polytile
