// The per-cell projections (host/mapping/cell_projection.h), exhaustively over the 126 manifold
// patterns: images on real facelets, the face rules that make neighbouring cells agree,
// continuity, neighbour agreement in random manifold polycubes, Jacobians, onto-ness,
// orientation, symmetry and complement handling. The expected 2D face rules and the singular
// sets are derived here from the pattern alone, independently of the implementation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include <gtest/gtest.h>

#include "mapping/cell_projection.h"
#include "polycube/cell_config.h"
#include "polycube/polycube.h"

namespace polytile {
namespace {

bool solidAt(uint8_t pattern, int octant) { return (pattern >> octant) & 1; }

std::vector<uint8_t> manifoldPatterns() {
  std::vector<uint8_t> patterns;
  for (int pattern = 0; pattern < 256; ++pattern)
    if (!isTrivialPattern(uint8_t(pattern)) && isManifoldPattern(uint8_t(pattern)))
      patterns.push_back(uint8_t(pattern));
  return patterns;
}

glm::dvec3 randomInCell(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  return {uniform(rng), uniform(rng), uniform(rng)};
}

// ---- the 2D rule of a cell face, from the pattern alone ----

struct FaceRule {
  bool mixed = false;
  int solid_count = 0;
};

// The 4 octants adjacent to the face q[axis] = side / 2 (side = -1 or +1).
FaceRule faceRule(uint8_t pattern, int axis, int side) {
  FaceRule rule;
  for (int octant = 0; octant < 8; ++octant)
    if (((octant >> axis) & 1) == (side > 0 ? 1 : 0)) rule.solid_count += solidAt(pattern, octant);
  rule.mixed = rule.solid_count > 0 && rule.solid_count < 4;
  return rule;
}

// Image of `q` (on the face) under the face's 2D rule. `centre` receives the odd corner of an
// L crossing (false for a straight one).
glm::dvec3 faceRuleImage(uint8_t pattern, int axis, int side, const glm::dvec3& q,
                         bool* has_centre = nullptr, glm::dvec3* centre_out = nullptr) {
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  const int face_bit = side > 0 ? 1 << axis : 0;
  auto solid = [&](int su, int sw) {
    return solidAt(pattern, face_bit | (su << u) | (sw << w));
  };
  int count = 0;
  for (int su = 0; su < 2; ++su)
    for (int sw = 0; sw < 2; ++sw) count += solid(su, sw);
  glm::dvec3 image = q;
  image[axis] = 0.5 * side;
  if (has_centre) *has_centre = false;
  if (count == 2) {
    // Straight: the two solid quadrants share a side; the crossing line separates the halves.
    if (solid(0, 0) == solid(0, 1)) image[u] = 0.0;  // halves u < 0 / u > 0
    else if (solid(0, 0) == solid(1, 0)) image[w] = 0.0;
    else ADD_FAILURE() << "diagonal face in manifold pattern " << int(pattern);
    return image;
  }
  // L: the odd quadrant is the one whose solidity differs from the other three.
  int odd_u = 0, odd_w = 0;
  for (int su = 0; su < 2; ++su)
    for (int sw = 0; sw < 2; ++sw)
      if (solid(su, sw) == (count == 1)) odd_u = su, odd_w = sw;
  glm::dvec3 centre = image;
  centre[u] = odd_u ? 0.5 : -0.5;
  centre[w] = odd_w ? 0.5 : -0.5;
  const double du = q[u] - centre[u], dw = q[w] - centre[w];
  const double m = std::max(std::fabs(du), std::fabs(dw));
  image[u] = centre[u] + du * (0.5 / m);
  image[w] = centre[w] + dw * (0.5 / m);
  if (has_centre) *has_centre = true;
  if (centre_out) *centre_out = centre;
  return image;
}

// ---- singular sets: cell edges where the two face rules disagree, and L-rule centres ----

struct Segment {
  glm::dvec3 a, b;
};

struct SingularSet {
  std::vector<Segment> edges;
  std::vector<glm::dvec3> points;
  double distance(const glm::dvec3& q) const {
    double best = 1e9;
    for (const Segment& s : edges) {
      const glm::dvec3 ab = s.b - s.a;
      const double t = glm::clamp(glm::dot(q - s.a, ab) / glm::dot(ab, ab), 0.0, 1.0);
      best = std::min(best, glm::length(q - (s.a + t * ab)));
    }
    for (const glm::dvec3& p : points) best = std::min(best, glm::length(q - p));
    return best;
  }
};

SingularSet singularSet(uint8_t pattern) {
  SingularSet set;
  for (int t = 0; t < 3; ++t)  // edge direction
    for (int su = -1; su <= 1; su += 2)
      for (int sw = -1; sw <= 1; sw += 2) {
        const int u = (t + 1) % 3, w = (t + 2) % 3;
        const FaceRule fu = faceRule(pattern, u, su), fw = faceRule(pattern, w, sw);
        if (!fu.mixed || !fw.mixed) continue;
        bool disagree = false;
        for (double s : {-0.45, -0.2, 0.1, 0.35}) {
          glm::dvec3 q(0.0);
          q[t] = s;
          q[u] = 0.5 * su;
          q[w] = 0.5 * sw;
          if (glm::length(faceRuleImage(pattern, u, su, q) - faceRuleImage(pattern, w, sw, q)) >
              1e-9)
            disagree = true;
        }
        if (!disagree) continue;
        Segment segment;
        segment.a[t] = -0.5;
        segment.b[t] = 0.5;
        segment.a[u] = segment.b[u] = 0.5 * su;
        segment.a[w] = segment.b[w] = 0.5 * sw;
        set.edges.push_back(segment);
      }
  for (int axis = 0; axis < 3; ++axis)
    for (int side = -1; side <= 1; side += 2) {
      if (!faceRule(pattern, axis, side).mixed) continue;
      bool has_centre = false;
      glm::dvec3 centre(0.0);
      glm::dvec3 probe(0.1, 0.2, 0.3);
      probe[axis] = 0.5 * side;
      faceRuleImage(pattern, axis, side, probe, &has_centre, &centre);
      if (has_centre) set.points.push_back(centre);
    }
  return set;
}

// Stair6b only: the axis of the pattern's 180-degree rotation symmetry (canonical frame: from the
// midpoint of edge {x = 1/2, z = -1/2} through the centre to the midpoint of {x = -1/2, z = 1/2}).
// Any projection equivariant under that rotation sends the whole segment to the cell centre; ours
// is continuous there but its Jacobian grows like 1 / distance (docs/projections.md), so for the
// continuity and Jacobian checks it is treated like a singular set, with the same rate bound.
SingularSet compressedSet(uint8_t pattern) {
  SingularSet set = singularSet(pattern);
  const CellConfig& config = cellConfig(pattern);
  if (config.cell_class == CellClass::Stair6b) {
    const glm::dmat3 to_cell(cubeSymmetries()[config.symmetry].matrix);
    set.edges.push_back(
        {to_cell * glm::dvec3(0.5, 0.0, -0.5), to_cell * glm::dvec3(-0.5, 0.0, 0.5)});
  }
  return set;
}

// Planes (in the class's canonical frame) across which the projection switches piece, so the
// Jacobian jumps there; docs/projections.md. (Facelet changes are detected separately.)
double pieceBoundaryDistance(uint8_t pattern, const glm::dvec3& q) {
  const CellConfig& config = cellConfig(pattern);
  const glm::dmat3 to_cell(cubeSymmetries()[config.symmetry].matrix);
  const glm::dvec3 c = glm::transpose(to_cell) * q;
  const double r = std::sqrt(0.5);
  switch (config.cell_class) {
    case CellClass::L5: return std::fabs(c.x - c.y) * r;
    case CellClass::Tripod6a:
      return std::min({std::fabs(c.x - c.y), std::fabs(c.y - c.z), std::fabs(c.x - c.z)}) * r;
    case CellClass::Stair6b: return std::fabs(c.x - c.z) * r;
    default: return 1e9;
  }
}

// The facelet the result claims must be real: on plane `axis`, one side solid, named by octant.
void expectOnFacelet(uint8_t pattern, const glm::dvec3& q, const CellProjection& r) {
  ASSERT_TRUE(r.valid) << "pattern " << int(pattern) << " q " << q.x << " " << q.y << " " << q.z;
  ASSERT_GE(r.axis, 0);
  ASSERT_LT(r.axis, 3);
  ASSERT_GE(r.octant, 0);
  ASSERT_LT(r.octant, 8);
  EXPECT_LT(std::fabs(r.point[r.axis]), 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(std::fabs(r.point[i]), 0.5 + 1e-12);
    if (i != r.axis && std::fabs(r.point[i]) > 1e-12) {
      EXPECT_EQ((r.octant >> i) & 1, r.point[i] > 0 ? 1 : 0)
          << "octant does not contain the point, pattern " << int(pattern);
    }
  }
  EXPECT_TRUE(solidAt(pattern, r.octant)) << "pattern " << int(pattern);
  EXPECT_FALSE(solidAt(pattern, r.octant ^ (1 << r.axis))) << "pattern " << int(pattern);
}

int cellOctant(const glm::dmat3& to_cell, int octant) {
  const glm::dvec3 offset((octant & 1) ? 1 : -1, (octant & 2) ? 1 : -1, (octant & 4) ? 1 : -1);
  const glm::dvec3 image = to_cell * offset;
  return (image.x > 0 ? 1 : 0) | (image.y > 0 ? 2 : 0) | (image.z > 0 ? 4 : 0);
}

double maxAbs(const glm::dmat3& m) {
  double best = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) best = std::max(best, std::fabs(m[c][r]));
  return best;
}

const char* className(uint8_t pattern) {
  static thread_local std::string name;
  name = std::string(cellClassName(cellConfig(pattern).cell_class));
  return name.c_str();
}

// ---- 1. images lie on real facelets ----

TEST(CellProjection, ImagesLieOnRealFacelets) {
  std::mt19937_64 rng(1);
  const std::vector<uint8_t> patterns = manifoldPatterns();
  ASSERT_EQ(patterns.size(), 126u);
  for (uint8_t pattern : patterns)
    for (int i = 0; i < 20000; ++i) {
      const glm::dvec3 q = randomInCell(rng);
      expectOnFacelet(pattern, q, projectInCell(pattern, q));
      if (HasFatalFailure() || HasNonfatalFailure()) return;
    }
}

TEST(CellProjection, TrivialAndNonManifoldPatternsAreInvalid) {
  for (int pattern = 0; pattern < 256; ++pattern) {
    if (!isTrivialPattern(uint8_t(pattern)) && isManifoldPattern(uint8_t(pattern))) continue;
    EXPECT_FALSE(projectInCell(uint8_t(pattern), {0.1, 0.2, -0.3}).valid) << pattern;
  }
}

TEST(CellProjection, CanonicalPatternsUseTheCanonicalProjection) {
  std::mt19937_64 rng(7);
  for (CellClass c : {CellClass::Corner3, CellClass::Edge4a, CellClass::Flat4b, CellClass::L5,
                      CellClass::Tripod6a, CellClass::Stair6b}) {
    ASSERT_EQ(cellConfig(canonicalPattern(c)).symmetry, 0);
    for (int i = 0; i < 1000; ++i) {
      const glm::dvec3 q = randomInCell(rng);
      const CellProjection a = projectCanonical(c, q), b = projectInCell(canonicalPattern(c), q);
      ASSERT_TRUE(a.valid && b.valid);
      EXPECT_EQ(a.point, b.point);
      EXPECT_EQ(a.octant, b.octant);
      EXPECT_EQ(a.axis, b.axis);
    }
  }
}

// ---- 2. face rules ----

TEST(CellProjection, MixedFacesMapIntoThemselvesByThe2DRule) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  double max_off_face = 0.0, max_rule_error = 0.0;
  int faces = 0;
  for (uint8_t pattern : manifoldPatterns())
    for (int axis = 0; axis < 3; ++axis)
      for (int side = -1; side <= 1; side += 2) {
        if (!faceRule(pattern, axis, side).mixed) continue;
        ++faces;
        for (int i = 0; i < 2000; ++i) {
          glm::dvec3 q(uniform(rng), uniform(rng), uniform(rng));
          q[axis] = 0.5 * side;
          const CellProjection r = projectInCell(pattern, q);
          expectOnFacelet(pattern, q, r);
          const glm::dvec3 expected = faceRuleImage(pattern, axis, side, q);
          max_off_face = std::max(max_off_face, std::fabs(r.point[axis] - 0.5 * side));
          max_rule_error = std::max(max_rule_error, glm::length(r.point - expected));
          ASSERT_LT(std::fabs(r.point[axis] - 0.5 * side), 1e-12)
              << "pattern " << int(pattern) << " face " << axis << side;
          ASSERT_LT(glm::length(r.point - expected), 1e-12)
              << "pattern " << int(pattern) << " (" << className(pattern) << ") face " << axis
              << " " << side << " q " << q.x << " " << q.y << " " << q.z;
        }
      }
  std::printf("[ report ] %d mixed faces; max off-face %.3g, max deviation from 2D rule %.3g\n",
              faces, max_off_face, max_rule_error);
}

// ---- singular sets: invalid exactly there, valid elsewhere on the cell's corners and edges ----

TEST(CellProjection, InvalidExactlyOnSingularSets) {
  for (uint8_t pattern : manifoldPatterns()) {
    const SingularSet singular = singularSet(pattern);
    for (const Segment& s : singular.edges)
      for (double t : {0.0, 0.25, 0.5, 0.9, 1.0})
        EXPECT_FALSE(projectInCell(pattern, s.a + t * (s.b - s.a)).valid)
            << "pattern " << int(pattern) << " t " << t;
    for (const glm::dvec3& p : singular.points) EXPECT_FALSE(projectInCell(pattern, p).valid);
    // Every other corner, edge point and face point is regular.
    for (int corner = 0; corner < 8; ++corner) {
      const glm::dvec3 p((corner & 1) ? 0.5 : -0.5, (corner & 2) ? 0.5 : -0.5,
                         (corner & 4) ? 0.5 : -0.5);
      if (singular.distance(p) > 0) expectOnFacelet(pattern, p, projectInCell(pattern, p));
    }
    for (int t = 0; t < 3; ++t)
      for (int c = 0; c < 4; ++c)
        for (double s : {-0.3, 0.0, 0.4}) {
          glm::dvec3 p(0.0);
          p[t] = s;
          p[(t + 1) % 3] = (c & 1) ? 0.5 : -0.5;
          p[(t + 2) % 3] = (c & 2) ? 0.5 : -0.5;
          if (singular.distance(p) > 0) expectOnFacelet(pattern, p, projectInCell(pattern, p));
        }
  }
}

// ---- identity on the surface ----

TEST(CellProjection, SurfacePointsAreFixed) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform(0.0, 0.5);
  double max_move = 0.0;
  for (uint8_t pattern : manifoldPatterns()) {
    const SingularSet singular = singularSet(pattern);
    for (int axis = 0; axis < 3; ++axis)
      for (int quadrant = 0; quadrant < 8; ++quadrant) {
        if ((quadrant >> axis) & 1) continue;
        if (solidAt(pattern, quadrant) == solidAt(pattern, quadrant | (1 << axis))) continue;
        for (int i = 0; i < 500; ++i) {
          glm::dvec3 p(0.0);
          for (int k = 0; k < 3; ++k)
            if (k != axis) p[k] = ((quadrant >> k) & 1 ? 1 : -1) * uniform(rng);
          if (singular.distance(p) == 0) continue;
          const CellProjection r = projectInCell(pattern, p);
          expectOnFacelet(pattern, p, r);
          max_move = std::max(max_move, glm::length(r.point - p));
        }
      }
  }
  EXPECT_LT(max_move, 1e-12);
  std::printf("[ report ] surface points move by at most %.3g\n", max_move);
}

// ---- 3. continuity inside the cell ----
//
// Pairs of points 1e-7 apart must have images within 1e-5, skipping pairs within 1e-3 of a
// singular set (the count is reported). Near a singular edge whose two face rules disagree that
// flat bound is not achievable by any map obeying the face rules: turning around the edge at
// distance d (an arc of length pi d / 2) the image must travel between the two faces' images of
// the edge point, at least ~0.7 apart (e.g. L5, edge x = y = 1/2: (1/2, 0, w) and (0, 1/2, w)),
// so |dP/dq| averages at least ~0.45 / d on the arc: > 100 for d < 4.5e-3. So the test asserts
// jump <= max(1e-5, K * step / d): the flat bound far from singular sets and the blow-up rate
// K / d close to them (K = 2, a few times the lower bound; Stair6b K = 8, see docs). A real
// discontinuity would jump by O(0.1) whatever the step.
TEST(CellProjection, ContinuousInsideTheCell) {
  constexpr double kStep = 1e-7, kSkip = 1e-3, kFlat = 1e-5;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  struct Stats {
    int pairs = 0, skipped = 0, rate_bounded = 0;
    double max_rate = 0.0, max_jump = 0.0;
  };
  std::unordered_map<std::string, Stats> per_class;
  for (uint8_t pattern : manifoldPatterns()) {
    const SingularSet singular = compressedSet(pattern);
    const double k_rate = cellConfig(pattern).cell_class == CellClass::Stair6b ? 8.0 : 2.0;
    Stats& stats = per_class[className(pattern)];
    for (int i = 0; i < 40000; ++i) {
      // Half the pairs uniform, half concentrated near the singular set, where it matters.
      glm::dvec3 a = randomInCell(rng);
      const size_t parts = singular.edges.size() + singular.points.size();
      if (i % 2 && parts > 0) {
        const size_t part = size_t(i / 2) % parts;
        const size_t edge_count = singular.edges.size();
        glm::dvec3 base =
            part < edge_count ? singular.edges[part].a : singular.points[part - edge_count];
        if (part < singular.edges.size()) {
          const Segment& e = singular.edges[part];
          base += std::uniform_real_distribution<double>(0.0, 1.0)(rng) * (e.b - e.a);
        }
        const double r = std::pow(10.0, std::uniform_real_distribution<double>(-3.0, -0.5)(rng));
        a = glm::clamp(base + r * glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng))),
                       glm::dvec3(-0.5), glm::dvec3(0.5));
      }
      const glm::dvec3 b = glm::clamp(
          a + kStep * glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng))),
          glm::dvec3(-0.5), glm::dvec3(0.5));
      const double d = std::min(singular.distance(a), singular.distance(b));
      if (d < kSkip) {
        ++stats.skipped;
        continue;
      }
      const CellProjection ra = projectInCell(pattern, a), rb = projectInCell(pattern, b);
      ASSERT_TRUE(ra.valid && rb.valid);
      const double step = glm::length(a - b);
      if (step == 0.0) continue;
      const double jump = glm::length(ra.point - rb.point);
      ++stats.pairs;
      stats.max_jump = std::max(stats.max_jump, jump);
      if (d < 1.0) stats.max_rate = std::max(stats.max_rate, jump * d / step);
      if (jump > kFlat) ++stats.rate_bounded;
      ASSERT_LE(jump, std::max(kFlat, k_rate * step / d))
          << "pattern " << int(pattern) << " (" << className(pattern) << ") at " << a.x << " "
          << a.y << " " << a.z << ", distance to singular set " << d;
    }
  }
  for (const auto& [name, stats] : per_class)
    std::printf("[ report ] class %s: %d pairs, %d skipped (< 1e-3 from singular sets); max jump "
                "%.3g; %d pairs above the flat 1e-5 (all within the rate bound); max jump * d / "
                "step %.3g\n",
                name.c_str(), stats.pairs, stats.skipped, stats.max_jump, stats.rate_bounded,
                stats.max_rate);
}

// ---- pieces agree on the planes that separate them (canonical frames) ----

TEST(CellProjection, PiecesAgreeOnTheirBoundaries) {
  std::mt19937_64 rng(10);
  struct Boundary {
    CellClass cell_class;
    glm::dvec3 normal;  // the piece boundary is the plane normal . q = 0
  };
  const double r = std::sqrt(0.5);
  const Boundary boundaries[] = {
      {CellClass::L5, {r, -r, 0}},       {CellClass::Tripod6a, {r, -r, 0}},
      {CellClass::Tripod6a, {0, r, -r}}, {CellClass::Tripod6a, {r, 0, -r}},
      {CellClass::Stair6b, {r, 0, -r}},
  };
  double worst = 0.0;
  for (const Boundary& boundary : boundaries) {
    const SingularSet singular = compressedSet(canonicalPattern(boundary.cell_class));
    for (int i = 0; i < 20000; ++i) {
      glm::dvec3 q = randomInCell(rng);
      q -= glm::dot(q, boundary.normal) * boundary.normal;  // onto the plane
      if (glm::any(glm::greaterThan(glm::abs(q), glm::dvec3(0.5))) || singular.distance(q) < 0.01)
        continue;
      const CellProjection a = projectCanonical(boundary.cell_class, q + 1e-10 * boundary.normal);
      const CellProjection b = projectCanonical(boundary.cell_class, q - 1e-10 * boundary.normal);
      ASSERT_TRUE(a.valid && b.valid);
      worst = std::max(worst, glm::length(a.point - b.point));
      ASSERT_LT(glm::length(a.point - b.point), 1e-7)
          << cellClassName(boundary.cell_class) << " at " << q.x << " " << q.y << " " << q.z;
    }
  }
  std::printf("[ report ] piece boundaries: max difference across a boundary (2e-10 apart) %.3g\n",
              worst);
}

// ---- cross-checks against the thesis (Table 4.1) ----

// Type 5 row: direction (r/t - r, 1 - s, 1 - t) if t >= r, (1 - r, 1 - s, t/r - t) if t < r, in
// [0,1]^3 coordinates. With (r, s, t) = (1/2 - x, 1/2 - z, 1/2 - y) it is exactly our L5: the
// image lies on the line through q in that direction.
TEST(CellProjection, ThesisType5RowIsOurLProjection) {
  std::mt19937_64 rng(11);
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const glm::dvec3 q = randomInCell(rng);
    const double rr = 0.5 - q.x, ss = 0.5 - q.z, tt = 0.5 - q.y;
    glm::dvec3 thesis = tt >= rr ? glm::dvec3(rr / tt - rr, 1 - ss, 1 - tt)
                                 : glm::dvec3(1 - rr, 1 - ss, tt / rr - tt);
    const glm::dvec3 direction(-thesis.x, -thesis.z, -thesis.y);  // back to (x, y, z)
    const CellProjection p = projectCanonical(CellClass::L5, q);
    ASSERT_TRUE(p.valid);
    const glm::dvec3 moved = p.point - q;
    if (glm::length(moved) < 1e-9) continue;
    const double sine =
        glm::length(glm::cross(moved, direction)) / (glm::length(moved) * glm::length(direction));
    worst = std::max(worst, sine);
    ASSERT_LT(sine, 1e-9) << q.x << " " << q.y << " " << q.z;
  }
  std::printf("[ report ] thesis type-5 row vs our L5 direction: max sine %.3g\n", worst);
}

// Type 6a row (central from the corner of the octant opposite the tripod's centre cube, here
// (1/2, 1/2, 1/2)) cannot be used: on the mixed face x = +1/2 it maps q = (1/2, -0.4, 0.3) to
// (1/2, 0, 0.389), on the plane y = 0 between two empty octants, while the face rule (central
// from (1/2, -1/2, -1/2)) gives (1/2, -0.4375, 0), on the facelet between octants 1 and 5.
TEST(CellProjection, ThesisTripodRowWouldBreakTheFaceRule) {
  const uint8_t pattern = canonicalPattern(CellClass::Tripod6a);
  const glm::dvec3 q(0.5, -0.4, 0.3), corner(0.5);
  const glm::dvec3 d = q - corner;
  const double m = std::max({std::fabs(d.x), std::fabs(d.y), std::fabs(d.z)});
  const glm::dvec3 thesis = corner + d * (0.5 / m);
  EXPECT_NEAR(thesis.y, 0.0, 1e-12);
  EXPECT_FALSE(solidAt(pattern, 1 | 4) || solidAt(pattern, 1 | 2 | 4));  // both sides empty
  const CellProjection ours = projectInCell(pattern, q);
  EXPECT_LT(glm::length(ours.point - faceRuleImage(pattern, 0, +1, q)), 1e-12);
  EXPECT_LT(glm::length(ours.point - glm::dvec3(0.5, -0.4375, 0.0)), 1e-12);
}

// ---- 4. neighbouring cells agree on shared faces in random manifold polycubes ----

TEST(CellProjection, NeighbouringCellsAgreeOnSharedFaces) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  int mixed_faces = 0, samples = 0;
  double max_gap = 0.0;
  for (int grid = 0; grid < 40; ++grid) {
    Occupancy occupancy(glm::ivec3(6));
    const double density = 0.25 + 0.5 * (grid % 5) / 4.0;
    std::bernoulli_distribution solid(density);
    for (auto& cube : occupancy.solid) cube = solid(rng) ? 1 : 0;
    repairManifold(occupancy);
    for (int z = 0; z <= 6; ++z)
      for (int y = 0; y <= 6; ++y)
        for (int x = 0; x <= 6; ++x)
          ASSERT_TRUE(isManifoldPattern(occupancy.pattern({x, y, z})) ||
                      isTrivialPattern(occupancy.pattern({x, y, z})));
    for (int z = 0; z <= 6; ++z)
      for (int y = 0; y <= 6; ++y)
        for (int x = 0; x <= 6; ++x)
          for (int axis = 0; axis < 3; ++axis) {
            const glm::ivec3 v(x, y, z);
            glm::ivec3 n = v;
            n[axis] += 1;
            if (n[axis] > 6) continue;
            const uint8_t pv = occupancy.pattern(v), pn = occupancy.pattern(n);
            if (!faceRule(pv, axis, +1).mixed) continue;
            ASSERT_TRUE(faceRule(pn, axis, -1).mixed);
            ++mixed_faces;
            for (int i = 0; i < 20; ++i) {
              glm::dvec3 q(uniform(rng), uniform(rng), uniform(rng));
              q[axis] = 0.5;
              glm::dvec3 qn = q;
              qn[axis] = -0.5;
              const CellProjection rv = projectInCell(pv, q), rn = projectInCell(pn, qn);
              ASSERT_TRUE(rv.valid && rn.valid);
              const glm::dvec3 gv = glm::dvec3(v) + rv.point, gn = glm::dvec3(n) + rn.point;
              const double gap = glm::length(gv - gn);
              max_gap = std::max(max_gap, gap);
              ASSERT_LT(gap, 1e-9) << "vertices " << x << " " << y << " " << z << " axis " << axis
                                   << " patterns " << int(pv) << " " << int(pn);
              // Same facelet: the same solid cube (vertex - 1 + octant offset) and plane axis,
              // unless the point sits on a facelet edge.
              const glm::ivec3 cube_v =
                  v - 1 + glm::ivec3(rv.octant & 1, (rv.octant >> 1) & 1, (rv.octant >> 2) & 1);
              const glm::ivec3 cube_n =
                  n - 1 + glm::ivec3(rn.octant & 1, (rn.octant >> 1) & 1, (rn.octant >> 2) & 1);
              glm::dvec3 local = gv - glm::dvec3(v);
              int on_edges = 0;
              for (int k = 0; k < 3; ++k) on_edges += std::fabs(local[k]) < 1e-9;
              if (on_edges == 1) {
                EXPECT_EQ(cube_v, cube_n);
                EXPECT_EQ(rv.axis, rn.axis);
              }
              ++samples;
            }
          }
  }
  EXPECT_GT(mixed_faces, 1000);
  std::printf("[ report ] %d mixed shared faces, %d samples, max gap between the two cells %.3g\n",
              mixed_faces, samples, max_gap);
}

// ---- 5. Jacobian against finite differences ----

TEST(CellProjection, JacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(6);
  std::unordered_map<std::string, std::pair<int, double>> per_class;  // tested, max error
  for (uint8_t pattern : manifoldPatterns()) {
    const SingularSet singular = compressedSet(pattern);
    auto& stats = per_class[className(pattern)];
    for (int i = 0; i < 5000; ++i) {
      const glm::dvec3 q = glm::clamp(randomInCell(rng), glm::dvec3(-0.499), glm::dvec3(0.499));
      if (singular.distance(q) < 0.02 || pieceBoundaryDistance(pattern, q) < 1e-4) continue;
      const CellProjection r = projectInCell(pattern, q);
      ASSERT_TRUE(r.valid);
      const double h = 1e-6;
      glm::dmat3 fd(0.0);
      bool same_piece = true;
      for (int j = 0; j < 3; ++j) {
        glm::dvec3 step(0.0);
        step[j] = h;
        const CellProjection plus = projectInCell(pattern, q + step);
        const CellProjection minus = projectInCell(pattern, q - step);
        if (plus.axis != r.axis || minus.axis != r.axis || plus.octant != r.octant ||
            minus.octant != r.octant)
          same_piece = false;
        fd[j] = (plus.point - minus.point) / (2 * h);
      }
      if (!same_piece) continue;
      const double error = maxAbs(fd - r.jacobian);
      ++stats.first;
      stats.second = std::max(stats.second, error);
      ASSERT_LT(error, 1e-5) << "pattern " << int(pattern) << " (" << className(pattern)
                             << ") q " << q.x << " " << q.y << " " << q.z;
      // The image never leaves the facelet plane: row `axis` of the Jacobian is zero.
      for (int j = 0; j < 3; ++j) EXPECT_EQ(r.jacobian[j][r.axis], 0.0);
    }
  }
  for (const auto& [name, stats] : per_class)
    std::printf("[ report ] class %s: %d Jacobians checked, max error vs finite differences %.3g\n",
                name.c_str(), stats.first, stats.second);
}

// ---- orientation: no folds (the map from planes parallel to the facelet keeps orientation) ----

TEST(CellProjection, PreservesOrientation) {
  std::mt19937_64 rng(8);
  std::unordered_map<std::string, double> min_det;
  for (uint8_t pattern : manifoldPatterns()) {
    const SingularSet singular = singularSet(pattern);
    double& best = min_det.try_emplace(className(pattern), 1e9).first->second;
    for (int i = 0; i < 5000; ++i) {
      const glm::dvec3 q = randomInCell(rng);
      if (singular.distance(q) < 1e-3) continue;
      const CellProjection r = projectInCell(pattern, q);
      const int u = (r.axis + 1) % 3, w = (r.axis + 2) % 3;
      const double det =
          r.jacobian[u][u] * r.jacobian[w][w] - r.jacobian[w][u] * r.jacobian[u][w];
      best = std::min(best, det);
      ASSERT_GT(det, 0.0) << "fold, pattern " << int(pattern) << " (" << className(pattern)
                          << ")";
    }
  }
  for (const auto& [name, det] : min_det)
    std::printf("[ report ] class %s: min in-plane Jacobian determinant %.3g\n", name.c_str(),
                det);
}

// ---- 6. onto: every facelet point is (nearly) the image of a sampled cell point ----

TEST(CellProjection, OntoEveryFacelet) {
  constexpr int kGrid = 51;  // cell samples per axis (spacing 0.02)
  constexpr double kBin = 0.02;
  auto key = [](int i, int j, int k) { return (int64_t(i) * 1000 + j) * 1000 + k; };
  double worst = 0.0;
  for (uint8_t pattern : manifoldPatterns()) {
    std::unordered_map<int64_t, std::vector<glm::dvec3>> bins;
    for (int i = 0; i < kGrid; ++i)
      for (int j = 0; j < kGrid; ++j)
        for (int k = 0; k < kGrid; ++k) {
          const glm::dvec3 q = glm::dvec3(i, j, k) / double(kGrid - 1) - 0.5;
          const CellProjection r = projectInCell(pattern, q);
          if (!r.valid) continue;
          const glm::ivec3 b = glm::ivec3(glm::floor((r.point + 0.5) / kBin));
          bins[key(b.x, b.y, b.z)].push_back(r.point);
        }
    for (int axis = 0; axis < 3; ++axis)
      for (int quadrant = 0; quadrant < 8; ++quadrant) {
        if ((quadrant >> axis) & 1) continue;
        if (solidAt(pattern, quadrant) == solidAt(pattern, quadrant | (1 << axis))) continue;
        for (int a = 0; a <= 10; ++a)
          for (int c = 0; c <= 10; ++c) {
            glm::dvec3 s(0.0);
            const int u = (axis + 1) % 3, w = (axis + 2) % 3;
            s[u] = ((quadrant >> u) & 1 ? 1 : -1) * 0.05 * a;
            s[w] = ((quadrant >> w) & 1 ? 1 : -1) * 0.05 * c;
            const glm::ivec3 b = glm::ivec3(glm::floor((s + 0.5) / kBin));
            double nearest = 1e9;
            for (int di = -1; di <= 1; ++di)
              for (int dj = -1; dj <= 1; ++dj)
                for (int dk = -1; dk <= 1; ++dk) {
                  const auto it = bins.find(key(b.x + di, b.y + dj, b.z + dk));
                  if (it == bins.end()) continue;
                  for (const glm::dvec3& p : it->second)
                    nearest = std::min(nearest, glm::length(p - s));
                }
            worst = std::max(worst, nearest);
            ASSERT_LT(nearest, 0.02) << "pattern " << int(pattern) << " facelet sample " << s.x
                                     << " " << s.y << " " << s.z;
          }
      }
  }
  std::printf("[ report ] onto: every facelet sample within %.3g of a sampled image\n", worst);
}

// ---- 7. symmetry (including mirrors) and complement ----

TEST(CellProjection, EquivariantUnderSymmetriesAndComplement) {
  std::mt19937_64 rng(9);
  double max_point = 0.0, max_jacobian = 0.0;
  for (uint8_t pattern : manifoldPatterns()) {
    for (int s = 0; s < kCubeSymmetryCount; ++s) {
      const uint8_t image = transformPattern(s, pattern);
      const glm::dmat3 m(cubeSymmetries()[size_t(s)].matrix);
      for (int i = 0; i < 100; ++i) {
        const glm::dvec3 q = randomInCell(rng);
        const CellProjection r = projectInCell(pattern, q), ri = projectInCell(image, m * q);
        ASSERT_TRUE(r.valid && ri.valid);
        max_point = std::max(max_point, glm::length(ri.point - m * r.point));
        max_jacobian =
            std::max(max_jacobian, maxAbs(ri.jacobian - m * r.jacobian * glm::transpose(m)));
        ASSERT_LT(glm::length(ri.point - m * r.point), 1e-12)
            << "pattern " << int(pattern) << " (" << className(pattern) << ") symmetry " << s
            << (cubeSymmetries()[size_t(s)].mirror ? " (mirror)" : "");
        EXPECT_EQ(ri.octant, cellOctant(m, r.octant));
        glm::dvec3 axis_vector(0.0);
        axis_vector[r.axis] = 1.0;
        EXPECT_EQ(std::fabs((m * axis_vector)[ri.axis]), 1.0);
      }
    }
    const uint8_t complement = uint8_t(~pattern);
    for (int i = 0; i < 2000; ++i) {
      const glm::dvec3 q = randomInCell(rng);
      const CellProjection r = projectInCell(pattern, q), rc = projectInCell(complement, q);
      ASSERT_TRUE(r.valid && rc.valid);
      ASSERT_LT(glm::length(rc.point - r.point), 1e-12) << "pattern " << int(pattern);
      EXPECT_EQ(rc.axis, r.axis);
      EXPECT_EQ(rc.octant, r.octant ^ (1 << r.axis));
      max_jacobian = std::max(max_jacobian, maxAbs(rc.jacobian - r.jacobian));
    }
  }
  EXPECT_LT(max_jacobian, 1e-9);
  std::printf("[ report ] symmetry/complement: max point difference %.3g, max Jacobian "
              "difference %.3g\n",
              max_point, max_jacobian);
}

// projectInCell takes its pattern's symmetry as a signed permutation of coordinates and Flat4b
// cells by a shortcut of their own (the orthographic field needs no line search): both must
// give exactly what the matrices give, the canonical projection moved into the cell's frame,
// also on facelet edges and cell faces, where the tolerance decides the octant.
TEST(CellProjection, EveryPatternIsItsCanonicalProjectionExactly) {
  std::mt19937_64 rng(13);
  const double edges[] = {0.0, 1e-13, -1e-13, 0.5, -0.5, 0.25};
  std::uniform_int_distribution<int> pick(0, int(std::size(edges)) - 1);
  std::uniform_int_distribution<int> coin(0, 2);
  int flat_cells = 0;
  for (uint8_t pattern : manifoldPatterns()) {
    const CellConfig& config = cellConfig(pattern);
    flat_cells += config.cell_class == CellClass::Flat4b;
    const glm::dmat3 m(cubeSymmetries()[config.symmetry].matrix);
    for (int i = 0; i < 400; ++i) {
      glm::dvec3 q = randomInCell(rng);
      for (int a = 0; a < 3; ++a)
        if (coin(rng) == 0) q[a] = edges[pick(rng)];
      const CellProjection canonical =
          projectCanonical(config.cell_class, glm::transpose(m) * q, ProjectionJacobian::Compute);
      const CellProjection r = projectInCell(pattern, q, ProjectionJacobian::Compute);
      ASSERT_EQ(r.valid, canonical.valid) << "pattern " << int(pattern);
      if (!r.valid) continue;
      ASSERT_EQ(r.point, m * canonical.point)
          << "pattern " << int(pattern) << " (" << className(pattern) << ")";
      ASSERT_EQ(r.jacobian, m * canonical.jacobian * glm::transpose(m))
          << "pattern " << int(pattern);
      glm::dvec3 axis_vector(0.0);
      axis_vector[canonical.axis] = 1.0;
      EXPECT_EQ(std::fabs((m * axis_vector)[r.axis]), 1.0);
      const int octant = cellOctant(m, canonical.octant);
      EXPECT_EQ(r.octant, config.complement ? octant ^ (1 << r.axis) : octant)
          << "pattern " << int(pattern);
      const CellProjection skipped = projectInCell(pattern, q, ProjectionJacobian::Skip);
      EXPECT_EQ(skipped.point, r.point);
      EXPECT_EQ(skipped.octant, r.octant);
      EXPECT_EQ(skipped.jacobian, glm::dmat3(0.0));
    }
  }
  EXPECT_GT(flat_cells, 0);
}

}  // namespace
}  // namespace polytile
