#pragma once
// Per-cell projections of the polycell mapping (DESIGN §4), CPU reference: a point of a dual
// cell is moved along a line until it meets the polycube surface inside that cell. Derivations,
// formulas per class and the properties they guarantee: docs/projections.md.
//
// Cell of lattice vertex v: local coordinates q = g - v in [-1/2, 1/2]^3. Octant c (0..7) is
// the cube with sign (-/+) per axis given by bits 0, 1, 2 of c (cell_config.h order). The
// surface inside the cell is made of "facelets": quarter faces on the planes q[a] = 0 that
// separate a solid octant from an empty one.
//
// Written to be ported to GLSL: plain double math, no allocation, a few comparisons per point.
#include <cstdint>

#include <glm/glm.hpp>

#include "polycube/cell_config.h"

namespace polytile {

struct CellProjection {
  glm::dvec3 point{0.0};   // projected point on the surface, cell-local coordinates
  int octant = -1;         // the solid octant (0..7) whose face the point lies on; -1 if !valid
  int axis = -1;           // 0, 1, 2: the facelet lies on the plane q[axis] = 0; -1 if !valid
  bool valid = false;      // false only exactly on a singular set (a projection centre: cell
                           // corners and edges only) or for a trivial / non-manifold pattern
  glm::dmat3 jacobian{0.0};  // d point / d q (glm column j = derivative along q[j]) within the
                             // piece that was selected; zero if !valid
};

// Whether a projection computes its Jacobian (Skip: `jacobian` stays zero, for callers that
// need the point alone; the point, octant and axis are the same either way).
enum class ProjectionJacobian : bool { Skip, Compute };

// Projects `q` (cell-local, inside the closed cell) onto the surface of the cell whose 8-cube
// occupancy is `pattern`, for all 126 manifold patterns. Guarantees (tested exhaustively in
// tests/test_cell_projection.cpp):
//  - the image lies on a real facelet of `pattern`, `octant` names its solid side;
//  - on a cell face whose four octants are mixed the face maps into itself by that face's 2D
//    rule (straight crossing: orthographic onto the crossing line; L crossing: central from the
//    face corner inside the odd quadrant), so neighbouring cells agree on shared faces;
//  - continuous inside the cell, identity on the surface (so onto), fold-free; singular only on
//    cell edges/corners where two face rules disagree (or a rule's centre), where |J| grows like
//    1/distance as it must. Stair6b also compresses the axis of its half-turn symmetry (through
//    the cell centre) onto the centre, with |J| ~ 1/distance there too (docs/projections.md);
//  - equivariant under the 48 cube symmetries and solid/empty complement.
// Trivial and non-manifold patterns return valid = false.
CellProjection projectInCell(uint8_t pattern, const glm::dvec3& q,
                             ProjectionJacobian jacobian = ProjectionJacobian::Compute);

// The same projection in the canonical frame of `cell_class` (canonicalPattern(cell_class) is
// the solid set): `q`, the result point, axis, octant and Jacobian are all canonical-frame.
CellProjection projectCanonical(CellClass cell_class, const glm::dvec3& q,
                                ProjectionJacobian jacobian = ProjectionJacobian::Compute);

}  // namespace polytile
