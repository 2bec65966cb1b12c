#include "polycube/winding_number.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <thread>

#include "core/error.h"

namespace polytile {

namespace {

constexpr uint32_t kLeafSize = 8;
constexpr size_t kPointsPerTask = 256;  // small enough to balance, large enough to amortize

// Half the signed solid angle of triangle (a, b, c) seen from p (Van Oosterom & Strackee 1983)
// is the argument of the complex number returned here: tan(Ω/2) = a·(b×c) / (|a||b||c| +
// (a·b)|c| + (a·c)|b| + (b·c)|a|), positions relative to p. Positive when p is behind a
// counter-clockwise triangle. Returned as (real, imaginary) = (denominator, numerator).
glm::dvec2 halfSolidAngleVector(const glm::dvec3& a0, const glm::dvec3& b0, const glm::dvec3& c0,
                                const glm::dvec3& p) {
  const glm::dvec3 a = a0 - p, b = b0 - p, c = c0 - p;
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  const double numerator = glm::dot(a, glm::cross(b, c));
  const double denominator =
      la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
  return {denominator, numerator};
}

// The angle itself, in (−π, π]. atan2 gives a finite value even when p lies on the triangle
// (both parts 0: angle 0; p inside it: ±π).
double halfSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                      const glm::dvec3& p) {
  const glm::dvec2 v = halfSolidAngleVector(a, b, c, p);
  return std::atan2(v.y, v.x);
}

// Sums angles by multiplying complex numbers, so a query costs one atan2 instead of one per
// near triangle (atan2 was 40% of the query time). Arguments live in (−π, π] with the
// negative real axis at +π; `turns` counts the 2π wraps, detected from the half-planes the
// factors and the product lie in, which stay consistent with the rounded product.
class AngleSum {
 public:
  void add(glm::dvec2 w) {
    if (w.x == 0.0 && w.y == 0.0) return;  // p on a vertex or edge: angle 0, as atan2 says
    if (std::max(std::abs(w.x), std::abs(w.y)) < 0x1p-300) w = rescaled(w);
    const glm::dvec2 product(z_.x * w.x - z_.y * w.y, z_.x * w.y + z_.y * w.x);
    if (upper(z_) && upper(w) && !upper(product)) ++turns_;   // the sum passed +π
    if (z_.y < 0.0 && w.y < 0.0 && upper(product)) --turns_;  // the sum passed −π
    z_ = product;
    const double magnitude = std::max(std::abs(z_.x), std::abs(z_.y));
    if (magnitude > 0x1p+300 || magnitude < 0x1p-300) z_ = rescaled(z_);
  }
  double angle() const {
    const double principal = z_.y == 0.0 && z_.x < 0.0 ? std::numbers::pi : std::atan2(z_.y, z_.x);
    return principal + 2.0 * std::numbers::pi * turns_;
  }

 private:
  // Argument in (0, π].
  static bool upper(const glm::dvec2& v) { return v.y > 0.0 || (v.y == 0.0 && v.x < 0.0); }
  // Scaling by a power of two is exact: it keeps the argument bit for bit.
  static glm::dvec2 rescaled(const glm::dvec2& v) {
    int exponent = 0;
    std::frexp(std::max(std::abs(v.x), std::abs(v.y)), &exponent);
    return {std::ldexp(v.x, -exponent), std::ldexp(v.y, -exponent)};
  }

  glm::dvec2 z_{1.0, 0.0};
  int turns_ = 0;
};

glm::dvec3 vectorArea(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  return 0.5 * glm::cross(b - a, c - a);
}

bool hasArea(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 n = glm::cross(b - a, c - a);
  return n.x != 0.0 || n.y != 0.0 || n.z != 0.0;
}

// Sums of half solid angles are turned into winding numbers: w = Ω / 4π = (Ω/2) / 2π.
constexpr double kHalfAngleToWinding = 0.5 * std::numbers::inv_pi;

}  // namespace

WindingNumber::WindingNumber(const Mesh& mesh, const WindingNumberOptions& options)
    : accuracy_(options.accuracy) {
  if (!(options.accuracy >= 1.0))
    throw Error("winding number: accuracy must be at least 1 (got " +
                std::to_string(options.accuracy) + ")");
  const size_t vertex_count = mesh.positions.size();
  std::vector<Triangle> source;
  source.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3& tri = mesh.triangles[t];
    if (tri.x >= vertex_count || tri.y >= vertex_count || tri.z >= vertex_count)
      throw Error("winding number: triangle " + std::to_string(t) +
                  " has a vertex index out of range");
    const Triangle triangle{mesh.positions[tri.x], mesh.positions[tri.y], mesh.positions[tri.z]};
    if (hasArea(triangle.a, triangle.b, triangle.c)) source.push_back(triangle);
  }
  if (source.empty()) return;

  std::vector<glm::dvec3> centroids(source.size());
  std::vector<uint32_t> order(source.size());
  for (size_t t = 0; t < source.size(); ++t) {
    centroids[t] = (source[t].a + source[t].b + source[t].c) / 3.0;
    order[t] = static_cast<uint32_t>(t);
  }
  // A binary tree with leaves of ≥ kLeafSize/2 triangles has fewer than this many nodes.
  nodes_.reserve(2 * (source.size() / (kLeafSize / 2) + 1));
  expansions_.reserve(nodes_.capacity());
  triangles_.reserve(source.size());
  build(order, 0, static_cast<uint32_t>(source.size()), centroids, source);
}

uint32_t WindingNumber::build(std::vector<uint32_t>& order, uint32_t begin, uint32_t end,
                              const std::vector<glm::dvec3>& centroids,
                              const std::vector<Triangle>& source) {
  const uint32_t index = static_cast<uint32_t>(nodes_.size());
  nodes_.push_back({});
  expansions_.push_back({});

  // Expansion point: the area-weighted centroid (it makes the order-1 term small).
  double area = 0.0;
  glm::dvec3 weighted_centroid(0.0);
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi = -lo;
  for (uint32_t i = begin; i < end; ++i) {
    const Triangle& t = source[order[i]];
    const double a = glm::length(vectorArea(t.a, t.b, t.c));
    area += a;
    weighted_centroid += a * centroids[order[i]];
    lo = glm::min(lo, centroids[order[i]]);
    hi = glm::max(hi, centroids[order[i]]);
  }
  Node node{};
  Expansion expansion{};
  node.centre = weighted_centroid / area;

  // Moments of the normal field, exact per triangle (n is constant on it): ∫ (x − c) dA =
  // area (centroid − c) and ∫ (x − c)(x − c)ᵀ dA = area/12 (Σ v vᵀ + s sᵀ), with v the
  // vertices relative to c and s their sum.
  double radius_squared = 0.0;
  for (uint32_t i = begin; i < end; ++i) {
    const Triangle& t = source[order[i]];
    const glm::dvec3 n = vectorArea(t.a, t.b, t.c);
    const glm::dvec3 v0 = t.a - node.centre, v1 = t.b - node.centre, v2 = t.c - node.centre;
    const glm::dvec3 sum = v0 + v1 + v2;
    for (const glm::dvec3& v : {v0, v1, v2})
      radius_squared = std::max(radius_squared, glm::dot(v, v));
    const glm::dmat3 spread = (glm::outerProduct(v0, v0) + glm::outerProduct(v1, v1) +
                               glm::outerProduct(v2, v2) + glm::outerProduct(sum, sum)) /
                              12.0;
    expansion.vector_area += n;
    expansion.first_moment += glm::outerProduct(n, sum / 3.0);
    for (int axis = 0; axis < 3; ++axis) expansion.second_moment[axis] += n[axis] * spread;
  }
  node.radius = std::sqrt(radius_squared);
  for (int axis = 0; axis < 3; ++axis) {
    const glm::dmat3& t = expansion.second_moment[axis];
    expansion.second_sum_iik += t[axis];
    expansion.second_sum_ijj[axis] = t[0][0] + t[1][1] + t[2][2];
  }

  if (end - begin <= kLeafSize) {
    node.first = static_cast<uint32_t>(triangles_.size());
    node.count = end - begin;
    for (uint32_t i = begin; i < end; ++i) triangles_.push_back(source[order[i]]);
  } else {
    // Median split on the longest axis of the centroid bounds; ties broken by index so the
    // partition does not depend on the selection algorithm.
    const glm::dvec3 extent = hi - lo;
    const int axis =
        extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    const uint32_t middle = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + middle, order.begin() + end,
                     [&](uint32_t l, uint32_t r) {
                       const double cl = centroids[l][axis], cr = centroids[r][axis];
                       return cl < cr || (cl == cr && l < r);
                     });
    build(order, begin, middle, centroids, source);
    node.first = build(order, middle, end, centroids, source);
  }
  nodes_[index] = node;
  expansions_[index] = expansion;
  return index;
}

double WindingNumber::farField(const Expansion& expansion, const glm::dvec3& r, double r2) {
  // Ω = ∫ n·f(x − p) dA with f(r) = r / |r|³, f Taylor-expanded about r = c − p to second
  // order: ∂_j f_i = δ_ij / |r|³ − 3 r_i r_j / |r|⁵ and
  // ∂_j ∂_k f_i = −3 (δ_ij r_k + δ_ik r_j + δ_jk r_i) / |r|⁵ + 15 r_i r_j r_k / |r|⁷.
  const double inv_r2 = 1.0 / r2;
  const double inv_r3 = inv_r2 / std::sqrt(r2);
  const double inv_r5 = inv_r3 * inv_r2;
  const double inv_r7 = inv_r5 * inv_r2;
  const glm::dmat3& m = expansion.first_moment;
  const double order0 = glm::dot(expansion.vector_area, r) * inv_r3;
  const double order1 = (m[0][0] + m[1][1] + m[2][2]) * inv_r3 - 3.0 * glm::dot(r, m * r) * inv_r5;
  double cubic = 0.0;
  for (int axis = 0; axis < 3; ++axis)
    cubic += r[axis] * glm::dot(r, expansion.second_moment[axis] * r);
  const double order2 =
      0.5 *
      (-3.0 *
           (2.0 * glm::dot(expansion.second_sum_iik, r) + glm::dot(expansion.second_sum_ijj, r)) *
           inv_r5 +
       15.0 * cubic * inv_r7);
  return order0 + order1 + order2;
}

double WindingNumber::at(const glm::dvec3& p) const {
  if (nodes_.empty()) return 0.0;
  const double accuracy_squared = accuracy_ * accuracy_;
  double half_angle = 0.0;  // far field
  AngleSum near;
  // The stack holds at most depth + 1 nodes; a median split has depth ≤ log2(n / 4) + 1.
  uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const uint32_t index = stack[--top];
    const Node& node = nodes_[index];
    const glm::dvec3 d = node.centre - p;
    const double distance_squared = glm::dot(d, d);
    if (distance_squared > accuracy_squared * node.radius * node.radius) {
      half_angle += 0.5 * farField(expansions_[index], d, distance_squared);
    } else if (node.count > 0) {
      for (uint32_t t = node.first; t < node.first + node.count; ++t)
        near.add(halfSolidAngleVector(triangles_[t].a, triangles_[t].b, triangles_[t].c, p));
    } else {
      assert(top + 2 <= 64);
      stack[top++] = node.first;
      stack[top++] = index + 1;
    }
  }
  return (half_angle + near.angle()) * kHalfAngleToWinding;
}

std::vector<double> WindingNumber::at(std::span<const glm::dvec3> points, int threads) const {
  std::vector<double> result(points.size());
  const size_t tasks = (points.size() + kPointsPerTask - 1) / kPointsPerTask;
  size_t thread_count = threads > 0 ? static_cast<size_t>(threads)
                                    : std::max<size_t>(1, std::thread::hardware_concurrency());
  thread_count = std::min(thread_count, tasks);
  std::atomic<size_t> next_task{0};
  // Each point is computed by at(p) alone, so which thread takes which block cannot change
  // any result; dynamic scheduling only balances the uneven near-field cost.
  const auto work = [&] {
    for (size_t task = next_task++; task < tasks; task = next_task++) {
      const size_t begin = task * kPointsPerTask;
      const size_t end = std::min(points.size(), begin + kPointsPerTask);
      for (size_t i = begin; i < end; ++i) result[i] = at(points[i]);
    }
  };
  if (thread_count <= 1) {
    work();
    return result;
  }
  {
    // Joined at the end of this scope, before result can be moved out.
    std::vector<std::jthread> workers;
    workers.reserve(thread_count - 1);
    for (size_t i = 1; i < thread_count; ++i) workers.emplace_back(work);
    work();
  }
  return result;
}

double windingNumberBruteForce(const Mesh& mesh, const glm::dvec3& p) {
  double half_angle = 0.0;
  for (const glm::uvec3& tri : mesh.triangles) {
    const glm::dvec3 a = mesh.positions[tri.x], b = mesh.positions[tri.y],
                     c = mesh.positions[tri.z];
    if (hasArea(a, b, c)) half_angle += halfSolidAngle(a, b, c, p);
  }
  return half_angle * kHalfAngleToWinding;
}

}  // namespace polytile
