#pragma once
// Generalized winding number (Jacobson et al. 2013): the signed solid angle a mesh subtends at a
// point, over 4π. 1 inside and 0 outside a closed, outward-oriented mesh; in between (often near
// ½) for open meshes and soups. The polycube correction uses it to ask "is this cube centre
// inside the model?" for up to ~10^5 points, so queries go through a BVH whose distant nodes
// are replaced by a second-order Taylor expansion of their solid angle about a dipole (Barill
// et al. 2018, "Fast winding numbers for soups and clouds"). Double precision throughout.
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "core/mesh.h"

namespace polytile {

struct WindingNumberOptions {
  // A BVH node is replaced by its far-field expansion (dipole plus first- and second-order
  // Taylor terms) when the query point is farther than accuracy × the node's radius from the
  // node's centre. Larger is slower and more exact; must be ≥ 1 so the expansion never applies
  // inside a node's bounding sphere. Measured max |fast − exact| over random points in the
  // bounding box of bunny, teapot, spot: 6e-3 at 2, 3e-3 at 2.5, 1.3e-3 at 3, 6e-4 at 3.5.
  double accuracy = 3.0;
};

class WindingNumber {
 public:
  // Builds the BVH (deterministic: the same mesh gives the same tree). Copies what it needs, so
  // `mesh` may be destroyed afterwards. Zero-area triangles are dropped (they subtend no solid
  // angle); an empty mesh gives 0 everywhere. Precondition: finite positions. Throws
  // polytile::Error if a triangle index is out of range or accuracy < 1.
  explicit WindingNumber(const Mesh& mesh, const WindingNumberOptions& options = {});

  // Winding number at p. Thread-safe (const, no shared mutable state) and deterministic. A
  // point exactly on the surface gets a finite value within the jump there (in [0, 1] for a
  // closed mesh): a triangle containing it counts ½, or 0 when p is on its edge or vertex.
  double at(const glm::dvec3& p) const;

  // Winding numbers at every point, in order. threads = 0 uses the hardware thread count. Each
  // point is evaluated exactly as by at(p), so results are bit-identical for any thread count.
  std::vector<double> at(std::span<const glm::dvec3> points, int threads = 0) const;

 private:
  // What traversal reads for every visited node, kept small for the cache.
  struct Node {
    glm::dvec3 centre;  // area-weighted centroid c of the subtree's triangles
    double radius;      // farthest triangle vertex from centre
    uint32_t first;     // leaf: first triangle; inner: index of the second child
    uint32_t count;     // leaf: triangle count (> 0); inner: 0, first child is this + 1
  };
  // Far-field expansion of a node's triangles about c: moments of the normal field,
  // ∫ n dA, ∫ n ⊗ (x − c) dA and ∫ n ⊗ (x − c) ⊗ (x − c) dA.
  struct Expansion {
    glm::dvec3 vector_area;       // Σ area × unit normal: the dipole moment (order 0)
    glm::dmat3 first_moment;      // [col j][row i] = ∫ n_i (x − c)_j dA (order 1)
    glm::dmat3 second_moment[3];  // [i][k][j] = ∫ n_i (x − c)_j (x − c)_k dA (order 2)
    glm::dvec3 second_sum_iik;    // [k] = Σ_i ∫ n_i (x − c)_i (x − c)_k dA, reused per query
    glm::dvec3 second_sum_ijj;    // [i] = Σ_j ∫ n_i (x − c)_j (x − c)_j dA
  };
  struct Triangle {
    glm::dvec3 a, b, c;
  };

  // Approximate solid angle of a node's triangles seen from p; r = centre − p, r2 = |r|².
  static double farField(const Expansion& expansion, const glm::dvec3& r, double r2);
  uint32_t build(std::vector<uint32_t>& order, uint32_t begin, uint32_t end,
                 const std::vector<glm::dvec3>& centroids, const std::vector<Triangle>& source);

  double accuracy_;
  std::vector<Node> nodes_;            // depth-first; nodes_[0] is the root when non-empty
  std::vector<Expansion> expansions_;  // one per node
  std::vector<Triangle> triangles_;    // in leaf order
};

// Exact sum over every triangle in mesh order, no acceleration: the reference for tests.
// Zero-area triangles contribute 0. Precondition: indices in range.
double windingNumberBruteForce(const Mesh& mesh, const glm::dvec3& p);

}  // namespace polytile
