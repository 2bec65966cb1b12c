#include "mapping/polycube_coordinates.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <utility>

#include "core/error.h"
#include "core/huge_page_allocator.h"
#include "core/worker_team.h"

namespace polytile {

std::string_view optimizationName(Optimization optimization) {
  switch (optimization) {
    case Optimization::Relax:
      return "relax";
    case Optimization::Full:
      return "full";
    default:
      return "none";
  }
}

Optimization parseOptimization(std::string_view name) {
  if (name == "none") return Optimization::None;
  if (name == "relax") return Optimization::Relax;
  if (name == "full") return Optimization::Full;
  throw Error("unknown optimization '" + std::string(name) + "'; use none, relax or full");
}

PolycubeCoordinatesOptions coordinatesOptionsFor(Optimization optimization,
                                                 PolycubeCoordinatesOptions options) {
  if (optimization == Optimization::Relax) {
    options.iterations = kRelaxIterations;
    options.repair_step_cost = kRelaxRepairStepCost;
  }
  options.refinement_sweeps = optimization == Optimization::Full    ? kFullRefinementSweeps
                              : optimization == Optimization::Relax ? kRelaxRefinementSweeps
                                                                    : 0;
  options.repair_passes = optimization == Optimization::Full    ? kFullRepairPasses
                          : optimization == Optimization::Relax ? kRelaxRepairPasses
                                                                : 0;
  return options;
}

namespace {

// Cap on a refinement point's emphasis. Measured with --optimize full over the shared meshes at
// 32 and 64: every distortion goal met on 19 of 28 against 17 without emphasis (wingnut 32
// and 64), mean compressed area 0.24% -> 0.17%; caps of 4 and 16 give much the same.
constexpr double kRefinementEmphasisCap = 8.0;

// How far (cubes) a refinement point's triangle may move before its point is mapped again.
// Measured with --optimize full against mapping every sweep: 0.68x the time over the shared
// meshes at 32 and 64 (teapot at 32: 761 -> 608 ms), the same distortion (means over the 28
// pairs: p95 1.578 both, compressed area 0.152% both).
constexpr double kRefinementRemapDrift = 0.01;

// The repair of near collapses (see optimizeOrdered): the points of a triangle it maps (a
// barycentric grid of 10), the anisotropy and the area scale (the evaluation's compressed
// bound) that mark a triangle, the cap on a point's cost (a collapsed point costs as much as a
// mapping that fails), the weight of compression against anisotropy, and the least gain a
// move must make.
const glm::dvec3 kRepairPoints[10] = {
    {1.0 / 12, 1.0 / 12, 10.0 / 12}, {4.0 / 12, 1.0 / 12, 7.0 / 12}, {7.0 / 12, 1.0 / 12, 4.0 / 12},
    {10.0 / 12, 1.0 / 12, 1.0 / 12}, {1.0 / 12, 4.0 / 12, 7.0 / 12}, {4.0 / 12, 4.0 / 12, 4.0 / 12},
    {7.0 / 12, 4.0 / 12, 1.0 / 12},  {1.0 / 12, 7.0 / 12, 4.0 / 12}, {4.0 / 12, 7.0 / 12, 1.0 / 12},
    {1.0 / 12, 10.0 / 12, 1.0 / 12}};
constexpr double kRepairAnisotropy = 10.0;
constexpr double kRepairCompression = 0.25;
constexpr double kRepairCostCap = 1e3;
constexpr double kRepairCompressionWeight = 12.0;
constexpr double kRepairGain = 0.999;
constexpr size_t kRepairRing = 32;  // neighbours whose mean a vertex tries (the first; valences ~6)
// The steps (cubes) along each axis, both ways, that a vertex tries where the positions its
// ring gives leave it unsettled (PolycubeCoordinatesOptions::repair_step_cost).
constexpr double kRepairSteps[3] = {0.1, 0.25, 0.5};

// 0 .. count - 1 ordered by key(i) in [0, buckets), ties by index (a counting sort); `begin`,
// if given, receives each bucket's first position (buckets + 1 entries).
template <class Key>
std::vector<uint32_t> countingOrder(size_t count, size_t buckets, const Key& key,
                                    std::vector<uint32_t>* begin = nullptr) {
  std::vector<uint32_t> next(buckets + 1, 0);
  for (size_t i = 0; i < count; ++i) ++next[size_t(key(i)) + 1];
  for (size_t b = 0; b < buckets; ++b) next[b + 1] += next[b];
  if (begin) *begin = next;
  std::vector<uint32_t> order(count);
  for (size_t i = 0; i < count; ++i) order[next[size_t(key(i))]++] = uint32_t(i);
  return order;
}

// The anisotropy s1 / s2 of a 2 x 2 map from its squared Frobenius norm s1^2 + s2^2 and its
// |determinant| s1 s2 (> 0): their ratio is a + 1 / a.
double anisotropyOf(double squared_norm, double det) {
  const double sum_of_ratios = squared_norm / det;
  return 0.5 * (sum_of_ratios + std::sqrt(std::max(sum_of_ratios * sum_of_ratios - 4.0, 0.0)));
}

// The squared Frobenius norm and the |determinant| of a 2 x 2 map: anisotropyOf's arguments.
std::pair<double, double> normAndDeterminant(const glm::dmat2& r) {
  return {r[0][0] * r[0][0] + r[0][1] * r[0][1] + r[1][0] * r[1][0] + r[1][1] * r[1][1],
          std::fabs(r[0][0] * r[1][1] - r[0][1] * r[1][0])};
}

// A mesh triangle in an orthonormal frame of its own plane: its area and the gradients of its
// three hat functions, so that the Jacobian of the piecewise-linear map to images x_i is
// sum_i x_i gradient_i^T (3 x 2). Degenerate triangles have area 0 and take no part.
struct TriangleFrame {
  glm::dvec2 gradient[3]{};
  double area = 0.0;
};

TriangleFrame triangleFrame(const glm::dvec3& p0, const glm::dvec3& p1, const glm::dvec3& p2) {
  TriangleFrame frame;
  const glm::dvec3 d1 = p1 - p0, d2 = p2 - p0;
  const glm::dvec3 normal = glm::cross(d1, d2);
  const double twice_area = glm::length(normal);
  const double length = glm::length(d1);
  if (!(twice_area > 1e-14 * glm::dot(d1, d1) + 1e-300) || !(length > 0.0)) return frame;
  const glm::dvec3 e1 = d1 / length, e2 = glm::cross(normal / twice_area, e1);
  // Edge matrix E = [u1 - u0, u2 - u0] = [[a, c], [b, d]]; J = [x1 - x0, x2 - x0] E^-1.
  const double a = length, b = 0.0, c = glm::dot(d2, e1), d = glm::dot(d2, e2);
  const double det = a * d - b * c;
  frame.gradient[1] = glm::dvec2(d, -c) / det;
  frame.gradient[2] = glm::dvec2(-b, a) / det;
  frame.gradient[0] = -frame.gradient[1] - frame.gradient[2];
  frame.area = 0.5 * twice_area;
  return frame;
}

// The similarity closest to the 3 x 2 Jacobian `j` (Frobenius) in the plane of the image
// triangle, oriented by `reference` (outward), its scale clamped to [low, high]: the local
// step of an as-similar-as-possible energy with bounded area change. A flipped image triangle
// gets an unflipped target, which pulls it back.
glm::dmat2x3 closestSimilarity(const glm::dmat2x3& j, const glm::dvec3& reference, double low,
                               double high) {
  glm::dvec3 normal = glm::cross(j[0], j[1]);
  const double length = glm::length(normal);
  if (length > 1e-12 * (glm::dot(j[0], j[0]) + glm::dot(j[1], j[1]))) {
    normal /= glm::dot(normal, reference) < 0.0 ? -length : length;
  } else {
    const double r = glm::length(reference);
    if (!(r > 0.0)) return j;
    normal = reference / r;
  }
  // The similarities of the plane are the pairs (c, normal x c), c in the plane; the closest
  // to (j0, j1) has c = (in-plane part of j0 - normal x j1) / 2 (normal x is a quarter turn,
  // an isometry of the plane), and its scale is |c|.
  glm::dvec3 c = 0.5 * (j[0] - glm::dot(j[0], normal) * normal - glm::cross(normal, j[1]));
  const double scale_squared = glm::dot(c, c);
  if (scale_squared > 1e-24 * (glm::dot(j[0], j[0]) + glm::dot(j[1], j[1])) + 1e-300) {
    const double scale = std::sqrt(scale_squared);
    c *= std::clamp(scale, low, high) / scale;
  } else {
    // No conformal part (a collapsed or reflected image): any direction, at the lowest scale.
    c = std::fabs(normal.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    c = low * glm::normalize(c - glm::dot(c, normal) * normal);
  }
  return glm::dmat2x3(c, glm::cross(normal, c));
}

// Unit vectors e_x, e_y, e_z: vector arithmetic on an axis known only at run time (writing a
// component by index would go through memory).
constexpr glm::dvec3 kAxisVector[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

// closestSimilarity for a Jacobian whose columns lie in the plane normal to axis `axis`, the
// image facing `facing` (+-1) along it (a triangle unfolded into a face plane): the same
// similarity, the normal known.
glm::dmat2x3 closestSimilarityInPlane(const glm::dmat2x3& j, int axis, double facing, double low,
                                      double high) {
  // In-plane axes u, w with e_u x e_w = e_axis, so n x e_u = facing e_w, n x e_w = -facing e_u.
  const glm::dvec3& e_u = kAxisVector[(axis + 1) % 3];
  const glm::dvec3& e_w = kAxisVector[(axis + 2) % 3];
  const double j0u = glm::dot(j[0], e_u), j0w = glm::dot(j[0], e_w);
  const double j1u = glm::dot(j[1], e_u), j1w = glm::dot(j[1], e_w);
  double cu = 0.5 * (j0u + facing * j1w), cw = 0.5 * (j0w - facing * j1u);
  const double scale_squared = cu * cu + cw * cw;
  if (scale_squared >= low * low && scale_squared <= high * high) {
    // Within the bounds: as it is.
  } else if (scale_squared > 1e-24 * (j0u * j0u + j0w * j0w + j1u * j1u + j1w * j1w) + 1e-300) {
    const double scale = std::sqrt(scale_squared);
    const double clamped = std::clamp(scale, low, high) / scale;
    cu *= clamped, cw *= clamped;
  } else {
    // As closestSimilarity: any direction at the lowest scale (e_y in the x plane, else e_x).
    cu = axis == 1 ? 0.0 : low;
    cw = axis == 1 ? low : 0.0;
  }
  return glm::dmat2x3(cu * e_u + cw * e_w, facing * (cu * e_w - cw * e_u));
}

void validate(const PolycubeCoordinatesOptions& options) {
  if (options.iterations < 0 || options.iterations > 10000)
    throw Error("relaxation iterations must be in [0, 10000], not " +
                std::to_string(options.iterations));
  if (!(options.step > 0.0 && options.step < 2.0))
    throw Error("relaxation step must be in (0, 2), not " + std::to_string(options.step));
  if (options.refinement_sweeps < 0 || options.refinement_sweeps > 10000)
    throw Error("refinement sweeps must be in [0, 10000], not " +
                std::to_string(options.refinement_sweeps));
  if (!(options.refinement_max_step > 0.0))
    throw Error("refinement step bound must be positive, not " +
                std::to_string(options.refinement_max_step));
  if (options.repair_passes < 0 || options.repair_passes > 100)
    throw Error("repair passes must be in [0, 100], not " + std::to_string(options.repair_passes));
  if (!(options.repair_step_cost >= 0.0))
    throw Error("repair step cost must be >= 0, not " + std::to_string(options.repair_step_cost));
  if (options.threads < 0)
    throw Error("relaxation threads must be >= 0, not " + std::to_string(options.threads));
  if (!(options.min_scale > 0.0 && options.min_scale <= 1.0 && options.max_scale >= 1.0))
    throw Error("relaxation scale bounds must satisfy 0 < min_scale <= 1 <= max_scale");
}

// The optimization of a mesh whose vertices are in Morton order (spatially coherent index
// ranges).
std::vector<glm::vec3> optimizeOrdered(const Mesh& mesh, const PolycellTables& tables,
                                       const PolycubeCoordinatesOptions& options,
                                       PolycubeCoordinatesStats* stats,
                                       std::span<const glm::vec3> initial) {
  const glm::dvec3 origin(tables.uniforms.origin);
  const double cube_size = 1.0 / double(tables.uniforms.origin.w);
  auto toObject = [&](const glm::dvec3& g) { return origin + g * cube_size; };

  // Start: every vertex's cell projection onto the polycube surface, on the side its normal
  // faces (as the renderer maps it).
  const size_t count = mesh.positions.size();
  // mapPoint's side choice on parts thinner than a cube: the normals the renderer interpolates.
  const std::vector<glm::vec3> float_normals = vertexNormals(mesh);
  const LargeVector<glm::dvec3> normals(float_normals.begin(), float_normals.end());
  WorkerTeam team(options.threads);
  LargeVector<glm::dvec3> image(count), facelet(count);
  LargeVector<uint8_t> mapped(count, 0);
  LargeVector<int8_t> plane_axis(count, -1);  // the facelet's axis (its face plane's); -1: none
  team.run(count, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      const glm::dvec3 position(mesh.positions[v]);
      PolycellPoint point;
      if (!initial.empty()) point = mapSurfacePoint(tables, glm::dvec3(initial[v]), normals[v]);
      if (point.kind != PolycellKind::Direct) point = mapSurfacePoint(tables, position, normals[v]);
      mapped[v] = point.mapped();
      image[v] = point.mapped() ? toObject(point.surface) : position;
      facelet[v] = point.mapped() ? point.facelet_normal : normals[v];
      plane_axis[v] = point.mapped() ? int8_t(point.facelet_axis) : int8_t(-1);
    }
  });
  const uint64_t unmapped = uint64_t(std::count(mapped.begin(), mapped.end(), uint8_t(0)));

  // Triangles in their own frames, and the triangles around each vertex (corner = 3t + c).
  const size_t triangles = mesh.triangles.size();
  LargeVector<TriangleFrame> frames(triangles);
  team.run(triangles, [&](size_t begin, size_t end) {
    for (size_t t = begin; t < end; ++t) {
      const glm::uvec3 tri = mesh.triangles[t];
      if (tri.x != tri.y && tri.y != tri.z && tri.x != tri.z)
        frames[t] =
            triangleFrame(glm::dvec3(mesh.positions[tri.x]), glm::dvec3(mesh.positions[tri.y]),
                          glm::dvec3(mesh.positions[tri.z]));
    }
  });
  LargeVector<uint32_t> first(count + 1, 0), corners(3 * triangles);
  for (const glm::uvec3& tri : mesh.triangles)
    for (int c = 0; c < 3; ++c) ++first[tri[c] + 1];
  for (size_t v = 0; v < count; ++v) first[v + 1] += first[v];
  {
    LargeVector<uint32_t> fill(first.begin(), first.end() - 1);
    for (size_t t = 0; t < triangles; ++t)
      for (int c = 0; c < 3; ++c) corners[fill[mesh.triangles[t][c]]++] = uint32_t(3 * t + c);
  }
  // J of triangle t with corner c at position(c) (its image, or an unfolded one).
  auto jacobianOf = [&](size_t t, const auto& position) {
    const TriangleFrame& f = frames[t];
    glm::dmat2x3 j(0.0);
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 x = position(c);
      j[0] += x * f.gradient[c].x;
      j[1] += x * f.gradient[c].y;
    }
    return j;
  };
  auto jacobian = [&](size_t t) {
    return jacobianOf(t, [&](int c) { return image[mesh.triangles[t][c]]; });
  };

  // The polycube's area against the mesh's sets the scale of an ideal map; each triangle's
  // target similarity keeps its scale within [min_scale, max_scale] of it.
  const double polycube_area = double(tables.uniforms.bricks.w) * cube_size * cube_size;
  const double mesh_area = meshArea(mesh);
  const double scale = mesh_area > 0.0 ? std::sqrt(polycube_area / mesh_area) : 1.0;
  const double low = options.min_scale * scale, high = options.max_scale * scale;

  // Local/global iterations of an as-similar-as-possible energy: the sum over triangles of
  // area * |J - T|^2, J the Jacobian of mesh triangle -> image triangle (3 x 2) and T the
  // similarity closest to it with bounded scale (local step). For images on one face that is
  // the map the renderer applies; across a polycube edge the triangle unfolded into one plane
  // stands in for it (unfold_edges, below; else the image chord), which the cell projection
  // of a small triangle near the edge is close to. The global step is one Gauss-Seidel sweep (in
  // the order below), over-relaxed by `step`: each vertex moves towards the minimizer of its
  // triangles' energy (a 3D point; the Hessian is a multiple of the identity, so within a flat face
  // its projection is the constrained minimizer) and back onto the surface through its cell.
  //
  // Vertex v's gradient is sum over its corners (t, c) of area_t (J_t - T_t) g_c, and
  // J_t g_c = sum_i x_i (g_i . g_c): a cotangent Laplacian row of weights area_t (g_i . g_c)
  // on the triangle's three images (computed where used: storing them per corner would take
  // more memory than the rest together), less area_t T_t g_c with T_t from the local step; the
  // Hessian, sum of area_t |g_c|^2, is fixed.
  LargeVector<double> hessians(count, 0.0);
  team.run(count, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v)
      for (uint32_t k = first[v]; k < first[v + 1]; ++k) {
        const TriangleFrame& f = frames[corners[k] / 3];
        const glm::dvec2 g = f.gradient[corners[k] % 3];
        if (f.area > 0.0) hessians[v] += f.area * glm::dot(g, g);
      }
  });
  LargeVector<glm::dmat2x3> targets(triangles, glm::dmat2x3(0.0));  // T_t

  // The global step in parallel, the same whatever the thread count: the vertices (in Morton
  // order, see optimizePolycubeCoordinates) fall into kBlocks index ranges, compact patches of
  // the surface; a vertex whose neighbours all lie in its own block (interior) reads and is
  // read by its block only, so the blocks' interiors sweep concurrently; the vertices next to
  // another block (interface) then sweep in levels (below). Boundary vertices move like the others
  // (a free boundary; the bounded target scale keeps it from shrinking): measured with full on
  // the meshes with boundaries, against keeping them at their projections (medians of seeds 1-3),
  // teapot at 32 anisotropy mean / p95 / compressed area 1.96 / 1.81 / 0.66% -> 1.31 / 1.57 /
  // 0.10%, at 64 1.52 / 1.66 / 0.28% -> 1.37 / 1.62 / 0.19%, plane_holes at 64 p95 1.85 -> 1.73.
  constexpr size_t kBlocks = 8;
  std::vector<std::vector<uint32_t>> interiors(kBlocks);
  std::vector<uint32_t> interface;
  {
    auto blockOf = [&](size_t v) { return v * kBlocks / count; };
    // 0: not swept, 1: interior, 2: interface.
    LargeVector<uint8_t> place(count, 0);
    team.run(count, [&](size_t begin, size_t end) {
      for (size_t v = begin; v < end; ++v) {
        if (!mapped[v] || !(hessians[v] > 0.0)) continue;
        bool inside = true;
        for (uint32_t k = first[v]; k < first[v + 1] && inside; ++k)
          for (int i = 0; i < 3; ++i)
            inside = inside && blockOf(mesh.triangles[corners[k] / 3][i]) == blockOf(v);
        place[v] = inside ? 1 : 2;
      }
    });
    for (size_t v = 0; v < count; ++v)
      if (place[v] != 0) (place[v] == 1 ? interiors[blockOf(v)] : interface).push_back(uint32_t(v));
  }
  // The interface swept in index order, as on one thread, but level by level (level
  // scheduling): a vertex's level is one more than the highest of its interface neighbours
  // before it, so it runs after those have moved and before those after it, and the vertices of
  // a level, no two of them neighbours, run concurrently. The same result as the serial sweep
  // on any number of threads. Measured on spot at 64 (3563 interface vertices of 46575 in 94
  // levels) and the teapot at 32 (2493 of 19416 in 99): the interface's share of a sweep
  // roughly halves on two threads.
  std::vector<uint32_t> interface_order;           // by level, then index
  std::vector<uint32_t> interface_level_begin{0};  // level l: [begin[l], begin[l + 1])
  {
    std::vector<int32_t> level(interface.empty() ? 0 : count, -1);
    int32_t levels = 0;
    for (const uint32_t v : interface) {
      int32_t l = 0;
      for (uint32_t k = first[v]; k < first[v + 1]; ++k)
        for (int i = 0; i < 3; ++i) {
          const uint32_t u = mesh.triangles[corners[k] / 3][i];
          if (u < v && level[u] >= 0) l = std::max(l, level[u] + 1);
        }
      level[v] = l;
      levels = std::max(levels, l + 1);
    }
    interface_order = countingOrder(
        interface.size(), size_t(levels), [&](size_t i) { return level[interface[i]]; },
        &interface_level_begin);
    for (uint32_t& v : interface_order) v = interface[v];
  }
  // A vertex moved to `target` and back onto the surface through its cell; kept (false) where
  // that is not a surface cell of its own, or, with `same_facing`, a facelet facing elsewhere.
  auto moveTo = [&](uint32_t v, const glm::dvec3& target, bool same_facing = false) {
    const PolycellPoint point = mapSurfacePoint(tables, target, normals[v]);
    if (point.kind != PolycellKind::Direct || (same_facing && point.facelet_normal != facelet[v]))
      return false;
    image[v] = toObject(point.surface);
    facelet[v] = point.facelet_normal;
    plane_axis[v] = int8_t(point.facelet_axis);
    return true;
  };
  const size_t interface_levels = interface_level_begin.size() - 1;
  std::vector<std::atomic<uint32_t>> level_done(interface_levels);
  auto sweepVertices = [&](const auto& update) {
    team.run(kBlocks, [&](size_t begin, size_t end) {
      for (size_t b = begin; b < end; ++b)
        for (const uint32_t v : interiors[b]) update(v);
    });
    // Each thread claims the next vertex in level order and waits, before moving it, for the
    // level before to be done: a claimed vertex is always in the hands of a running thread, so
    // the wait ends whichever threads take part.
    for (std::atomic<uint32_t>& done : level_done) done.store(0, std::memory_order_relaxed);
    std::atomic<size_t> next{0};
    team.run(
        size_t(team.size()),
        [&](size_t, size_t) {
          size_t level = 0;
          for (;;) {
            const size_t i = next.fetch_add(1, std::memory_order_relaxed);
            if (i >= interface_order.size()) return;
            while (interface_level_begin[level + 1] <= i) ++level;
            if (level > 0) {
              const uint32_t before =
                  interface_level_begin[level] - interface_level_begin[level - 1];
              for (int spins = 0; level_done[level - 1].load(std::memory_order_acquire) < before;)
                if (++spins > 64) std::this_thread::yield();
            }
            try {
              update(interface_order[i]);
            } catch (...) {
              // Counted all the same: no wait is left hanging.
              level_done[level].fetch_add(1, std::memory_order_release);
              throw;
            }
            level_done[level].fetch_add(1, std::memory_order_release);
          }
        },
        size_t(team.size()));
  };

  // Across a polycube edge (a triangle's images on two face planes that meet in a line), the
  // energy takes the triangle unfolded into the plane of the vertex it moves: the images on the
  // other plane turned about the line into it, beyond the line from that vertex. The cell
  // projection of the chord follows the unfolded triangle, not the chord, which is shorter
  // across the edge (by up to 1/sqrt 2): on the chord the relaxation stretches such triangles
  // (the energy sees them squeezed) and the rendered map shows it. Their target similarity is made
  // afresh for each vertex move, from the unfolded triangle as it then is: measured on spot and the
  // sphere at 32, a target per plane from the local step reads p95 1.66 / 2.14 against 1.60 / 1.99.
  // Measured with relax over the shared meshes at 32 and 64 against the chord: mean p95
  // 2.30 -> 2.10 (lower on every pair but the cubes), mean compressed area 0.38% -> 0.35%,
  // median of the means 1.48 -> 1.47, yet single collapsed triangles raise the means of some
  // coarse thin meshes at 32 (plane_holes). Under full's refinement too: measured over the same
  // pairs against the chord, mean p95 1.545 -> 1.535, mean compressed area 0.088% -> 0.079%,
  // every goal met on 20 pairs against 19; the penguin at 32 p95 2.33 -> 1.98 and, with water,
  // the seam ratio 1.106 -> 1.079 (10^6 samples; the goal is 1.10).
  const double same_plane = 1e-9 * cube_size;
  // x, on a plane of axis `axis_x`, unfolded about the line that plane shares with the plane
  // `axis_to` = `plane_to` into the latter, on the other side of the line from `side` (the sign,
  // along axis_x, of where the latter's own facelets lie).
  auto unfoldPoint = [](const glm::dvec3& x, int axis_x, int axis_to, double plane_to,
                        double side) {
    const double height = x[axis_to] - plane_to;
    return x - height * kAxisVector[axis_to] -
           std::copysign(std::abs(height), side) * kAxisVector[axis_x];
  };
  // u's image unfolded into the plane of v's (axis `axis_v`): about the line the two planes
  // share, or, from a parallel plane, first into the riser between them (the plane `riser_axis`
  // = `riser_plane` of a third corner: a stair step); as it is without one.
  auto unfolded = [&](uint32_t v, int axis_v, uint32_t u, int riser_axis,
                      double riser_plane) -> glm::dvec3 {
    glm::dvec3 x = image[u];
    int axis_u = plane_axis[u];
    if (axis_u < 0) return x;
    const double plane_v = image[v][axis_v];
    if (axis_u == axis_v) {
      if (riser_axis < 0 || std::abs(x[axis_v] - plane_v) <= same_plane) return x;
      // The riser's facelets run from u's plane towards v's.
      x = unfoldPoint(x, axis_v, riser_axis, riser_plane, plane_v - x[axis_v]);
      axis_u = riser_axis;
    }
    const double side = image[v][axis_u] - x[axis_u];  // v's side of the line, within its plane
    if (side == 0.0) return x;
    return unfoldPoint(x, axis_u, axis_v, plane_v, side);
  };
  // Whether triangle t unfolds into one plane: its images on two planes of different axes, or
  // on three of which two are parallel, facing the same way, and the third (the riser) is not
  // (the local step decides; a sweep that then moves a corner onto another plane unfolds what
  // it can). Three planes of three axes meet at a polycube corner, where no unfolding is flat.
  auto unfoldable = [&](const glm::uvec3& tri) {
    int axes[3];
    double planes[3], facing[3];
    int distinct = 0;
    for (int c = 0; c < 3; ++c) {
      const int axis = plane_axis[tri[c]];
      if (axis < 0) return false;
      bool seen = false;
      for (int k = 0; k < distinct; ++k)
        seen = seen || (axes[k] == axis && std::abs(planes[k] - image[tri[c]][axis]) <= same_plane);
      if (!seen) {
        axes[distinct] = axis, planes[distinct] = image[tri[c]][axis];
        facing[distinct] = facelet[tri[c]][axis];
        ++distinct;
      }
    }
    if (distinct == 2) return axes[0] != axes[1];
    if (distinct != 3) return false;
    // A stair step: the parallel planes face the same way. Facing apart they are the two sides
    // of a slab, which the renderer maps side by side (through the cells across where thin):
    // unfolded over its rim, the cow at 32 read a seam ratio of 1.109 against 1.049
    // (Evaluate.ThinPartBlendKeepsTheCowWithinTheSeamGoal).
    for (int k = 0; k < 3; ++k) {
      const int l = (k + 1) % 3, m = (k + 2) % 3;
      if (axes[k] == axes[l]) return axes[m] != axes[k] && facing[k] == facing[l];
    }
    return false;
  };
  LargeVector<uint8_t> unfold(options.unfold_edges ? triangles : 0, 0);

  int sweeps = 0;
  for (; sweeps < options.iterations; ++sweeps) {
    team.run(triangles, [&](size_t begin, size_t end) {
      for (size_t t = begin; t < end; ++t) {
        const TriangleFrame& f = frames[t];
        if (!(f.area > 0.0)) continue;
        const glm::uvec3 tri = mesh.triangles[t];
        if (options.unfold_edges && (unfold[t] = unfoldable(tri))) continue;
        const glm::dvec3 reference = facelet[tri.x] + facelet[tri.y] + facelet[tri.z];
        targets[t] = closestSimilarity(jacobian(t), reference, low, high);
      }
    });
    sweepVertices([&](uint32_t v) {
      glm::dvec3 gradient(0.0);
      const int axis_v = options.unfold_edges ? plane_axis[v] : -1;
      for (uint32_t k = first[v]; k < first[v + 1]; ++k) {
        const uint32_t t = corners[k] / 3;
        const TriangleFrame& f = frames[t];
        if (!(f.area > 0.0)) continue;
        const glm::uvec3 tri = mesh.triangles[t];
        const glm::dvec2 g = f.gradient[corners[k] % 3];
        if (axis_v >= 0 && unfold[t]) {
          int riser_axis = -1;
          double riser_plane = 0.0;
          for (int c = 0; c < 3; ++c) {
            const int axis = plane_axis[tri[c]];
            if (axis >= 0 && axis != axis_v) riser_axis = axis, riser_plane = image[tri[c]][axis];
          }
          const glm::dmat2x3 j = jacobianOf(t, [&](int c) {
            return tri[c] == v ? image[v] : unfolded(v, axis_v, tri[c], riser_axis, riser_plane);
          });
          const glm::dmat2x3 target =
              closestSimilarityInPlane(j, axis_v, facelet[v][axis_v], low, high);
          gradient += f.area * ((j[0] - target[0]) * g.x + (j[1] - target[1]) * g.y);
          continue;
        }
        const glm::dmat2x3& target = targets[t];
        gradient += f.area * glm::dot(f.gradient[0], g) * image[tri.x] +
                    f.area * glm::dot(f.gradient[1], g) * image[tri.y] +
                    f.area * glm::dot(f.gradient[2], g) * image[tri.z] -
                    f.area * (target[0] * g.x + target[1] * g.y);
      }
      const glm::dvec3 move = gradient / hessians[v];
      // Over-relaxed only where the longer move lands on a facelet facing the same way: across
      // a polycube edge, or to the far side of a thin part, it overshoots and folds (penguin at
      // 32 unguarded: seam ratio 1.06 -> 1.14, compressed area 2.9% -> 3.7%).
      if (options.step != 1.0 && moveTo(v, image[v] - options.step * move, true)) return;
      moveTo(v, image[v] - move);
    });
  }

  // Where the rendered map at a point marks its triangle for the repair of near collapses
  // (below): collapsed, compressed below the goal's bound, or more anisotropic than
  // kRepairAnisotropy. `squared` and `det` are its Jacobian's squared norm and |determinant|.
  const double compressed_det = kRepairCompression / (cube_size * cube_size);  // in face_uv
  auto marksTriangle = [&](double squared, double det) {
    return !(det > 0.0) || det < compressed_det || anisotropyOf(squared, det) > kRepairAnisotropy;
  };

  // Refinement of the map the renderer applies: a mesh triangle -> its attribute triangle
  // (the chord) -> the cell projection onto the faces. The chord energy above stands in for
  // it well within a face but not where a triangle bends over a polycube edge (most of the
  // area when triangles are about a cube large). Per sweep, at three interior points of each
  // triangle: F = d face_uv / d attribute there (the projection's Jacobian), the rendered
  // Jacobian R = F J and its closest similarity S with bounded scale (local step); then each
  // vertex takes a Gauss-Newton step of sum_points e area/3 |F J - S|^2 (e: the emphasis
  // below), F, S and e held (its Hessian is rank 2: regularized), at most max_step cubes long,
  // and back onto the surface.
  //
  // F at a point changes only as its attribute moves: a triangle's points are mapped again once
  // its vertices have moved kRefinementRemapDrift cubes (the most any of them moved, summed
  // over the sweeps) since they last were; S and e follow J every sweep.
  //
  // A vertex's step needs of each of its triangles only the sums over the triangle's points of
  // w F^T F and w F^T S (the gradient of the points' energy is A J g - B g, the Hessian |g|^2 A,
  // g the corner's barycentric gradient), so the triangles' pass sums them once a sweep and the
  // vertices read 15 numbers a triangle rather than 3 points' F, S and w (on the teapot at 32,
  // the vertex steps in 0.61x the instructions, the refinement in 0.91x).
  //
  // The point Jacobians and the sums are stored in float: they are most of the memory, and a
  // first touch of a page costs about 9 us on the project's 2-core reference machine (measured
  // there, cold, with points' F, S and w in float rather than double: full on the teapot at 32
  // 556 -> 497 ms, relax on spot at 32 74 -> 64 ms; the same distortion figures over the shared
  // meshes to 3 decimals).
  struct TriangleTarget {
    glm::mat3 a{0.0f};    // sum over the points of w F^T F
    glm::mat2x3 b{0.0f};  // sum over the points of w F^T S, S the target similarity of F J
    bool any = false;     // some point has a target (w > 0)
  };
  const size_t refined = options.refinement_sweeps > 0 ? triangles : 0;
  // Per point, d face_uv / d object position at its attribute; 0 where the point is not in a
  // direct cell (then it has no target).
  LargeVector<glm::mat3x2> point_jacobians(3 * refined);
  LargeVector<TriangleTarget> triangle_targets(refined);
  LargeVector<double> drift(refined, 0.0);                                    // per triangle, cubes
  LargeVector<double> moved(options.refinement_sweeps > 0 ? count : 0, 0.0);  // last sweep's
  const double face_low = low / cube_size, face_high = high / cube_size;  // face_uv per unit
  // The last sweep's points mark the repair's first triangles (see below).
  LargeVector<uint8_t> suspect(refined > 0 && options.repair_passes > 0 ? triangles : 0, 0);
  const glm::dvec3 kInteriorPoints[3] = {
      {4.0 / 6, 1.0 / 6, 1.0 / 6}, {1.0 / 6, 4.0 / 6, 1.0 / 6}, {1.0 / 6, 1.0 / 6, 4.0 / 6}};
  for (int refinement = 0; refinement < options.refinement_sweeps; ++refinement) {
    const bool mark_suspects = refinement + 1 == options.refinement_sweeps && !suspect.empty();
    team.run(triangles, [&](size_t begin, size_t end) {
      for (size_t t = begin; t < end; ++t) {
        TriangleTarget& sums = triangle_targets[t];
        sums = TriangleTarget{};
        const TriangleFrame& f = frames[t];
        if (!(f.area > 0.0)) continue;
        const glm::uvec3 tri = mesh.triangles[t];
        const glm::dmat2x3 j = jacobian(t);
        const double moved_since = drift[t] + std::max({moved[tri.x], moved[tri.y], moved[tri.z]});
        const bool remap = refinement == 0 || !(moved_since < kRefinementRemapDrift);
        drift[t] = remap ? 0.0 : moved_since;
        if (remap) {
          const glm::dvec3 normal = normals[tri.x] + normals[tri.y] + normals[tri.z];
          glm::dvec3 points[3];
          for (int p = 0; p < 3; ++p) {
            const glm::dvec3& w = kInteriorPoints[p];
            points[p] = w.x * image[tri.x] + w.y * image[tri.y] + w.z * image[tri.z];
          }
          PointJacobian jacobians[3];
          mapPointJacobians(tables, points, normal, jacobians);
          for (int p = 0; p < 3; ++p)
            point_jacobians[3 * t + p] = jacobians[p].kind == PolycellKind::Direct
                                             ? glm::mat3x2(jacobians[p].face_jacobian)
                                             : glm::mat3x2(0.0f);
        }
        glm::dmat3 a(0.0);
        glm::dmat2x3 b(0.0);
        for (int p = 0; p < 3; ++p) {
          const glm::dmat3x2 point_f(point_jacobians[3 * t + p]);
          const glm::dmat2 rendered = point_f * j;
          const auto [squared, det] = normAndDeterminant(rendered);
          if (mark_suspects) suspect[t] |= uint8_t(marksTriangle(squared, det));
          // Conformal part q (rotation and scale) of the 2 x 2 rendered Jacobian.
          const double qx = 0.5 * (rendered[0][0] + rendered[1][1]);
          const double qy = 0.5 * (rendered[0][1] - rendered[1][0]);
          const double q = std::sqrt(qx * qx + qy * qy);
          if (!(q > 1e-12 * face_low) || !std::isfinite(q)) continue;
          const double k = std::clamp(q, face_low, face_high) / q;
          const glm::dmat2 similarity(glm::dvec2(k * qx, k * qy), glm::dvec2(-k * qy, k * qx));
          // Weighted by how far R is from a similarity: (s1 + s2)^2 / (4 s1 s2) for an unfolded
          // R with singular values s1, s2, capped. The few points a squeeze over a polycube
          // edge leaves badly stretched then count more than the many nearly right ones. So,
          // too, do points compressed below the lower scale bound, by the ratio of the bound's
          // area to theirs: measured with full over the shared meshes at 32 and 64, mean compressed
          // area 0.093% -> 0.088% (bunny at 32, 10^6 samples: 0.023% -> 0.016%; the relaxation
          // alone 0.013%), p95 the same to 0.002.
          const double emphasis =
              std::clamp(std::max(q * q, face_low * face_low) / std::max(det, 1e-300), 1.0,
                         kRefinementEmphasisCap);
          const double weight = emphasis * f.area / 3.0;
          if (!(weight > 0.0)) continue;
          const glm::dmat2x3 transposed = glm::transpose(point_f);
          a += weight * (transposed * point_f);
          b += weight * (transposed * similarity);
          sums.any = true;
        }
        sums.a = glm::mat3(a);
        sums.b = glm::mat2x3(b);
      }
    });
    sweepVertices([&](uint32_t v) {
      moved[v] = 0.0;
      glm::dvec3 gradient(0.0);
      glm::dmat3 hessian(0.0);
      for (uint32_t k = first[v]; k < first[v + 1]; ++k) {
        const uint32_t t = corners[k] / 3, c = corners[k] % 3;
        const TriangleTarget& sums = triangle_targets[t];
        if (!sums.any) continue;  // also where the triangle has no area
        const glm::dmat2x3 j = jacobian(t);
        const glm::dvec2 g = frames[t].gradient[c];
        const glm::dmat3 a(sums.a);
        gradient += a * (j * g) - glm::dmat2x3(sums.b) * g;
        hessian += glm::dot(g, g) * a;
      }
      const double trace = hessian[0][0] + hessian[1][1] + hessian[2][2];
      if (!(trace > 0.0)) return;
      glm::dvec3 step = -(glm::inverse(hessian + glm::dmat3(1e-3 * trace)) * gradient);
      const double length = glm::length(step) / cube_size;
      if (!std::isfinite(length)) return;
      if (length > options.refinement_max_step) step *= options.refinement_max_step / length;
      const glm::dvec3 before = image[v];
      moveTo(v, image[v] + step);
      moved[v] = glm::length(image[v] - before) / cube_size;
    });
  }

  // Repair of near collapses. The refinement holds each point's projection Jacobian F, so it
  // cannot see where a point would leave the part of a cell whose projection runs along the
  // image triangle's plane: there the rendered map collapses to a line (its anisotropy grows as
  // 1 / distance, an integral that diverges), and the Gauss-Newton steps leave it. A pass marks
  // the triangles whose rendered map is at some point more anisotropic than kRepairAnisotropy or
  // more compressed than the goal's bound (kRepairCompression); each corner of a marked triangle
  // then tries a few positions (below), mapped through its cell, and takes the one whose
  // triangles' rendered cost is lowest, or the first that leaves none of them marked. The first
  // pass marks from the last refinement sweep's points (or, without one, maps kRepairPoints
  // points of every triangle but those in one facelet or two: onOnePlane); later passes map again
  // only the triangles around vertices that moved. Measured with full on the cow at 64 (21
  // points in every triangle): the points over an anisotropy of 20, 0.10% of the area, carried
  // 0.22 of the mean of 1.51; repaired, 0.013% of the area and 0.007 of 1.29. Marking from an
  // anisotropy of 5 instead of 10 gains nothing. Measured with relax (one pass) on the 12 pairs
  // of the six shared meshes it left short of a goal at 32 and 64, marking from the sweep's
  // three points rather than mapping ten: the same mean compressed area to 0.002% (0.151%, from
  // 0.337% unrepaired), the repair's time on the teapot at 32 16.7 + 11.5 ms (marks + moves)
  // -> 16.4 ms; moving by colours rather than in the blocks, 11.0 ms, and stopping at the
  // first position that leaves no triangle marked, 8.8 ms, at the same distortion (every goal
  // met on the same pairs, mean compressed area 0.141%).
  uint64_t repaired = 0;
  if (options.repair_passes > 0) {
    // A point's cost, from the squared norm and the |determinant| of its rendered Jacobian: the
    // capped anisotropy plus, where it is compressed below the bound, by how far; *mark whether
    // it is more anisotropic than kRepairAnisotropy or compressed.
    auto pointCost = [&](double squared, double det, bool* mark) {
      if (!(det > 0.0)) {
        if (mark) *mark = true;
        return kRepairCostCap;
      }
      const double anisotropy = anisotropyOf(squared, det);
      const double compression = std::max(compressed_det / det - 1.0, 0.0);
      if (mark) *mark = *mark || marksTriangle(squared, det);
      return std::min(anisotropy + kRepairCompressionWeight * compression, kRepairCostCap);
    };
    // Where triangle t's three images lie in one facelet (one unit square of a face plane), or
    // in two side by side with a corner in each (so the triangle lies in them), facing the side
    // its normals face, the cell projection leaves the images' plane as it is, so the rendered
    // map is the triangle's own Jacobian in the face's frame at every point: its squared norm
    // and |determinant| (in face_uv), known without mapping a point. nullopt where that does not
    // hold. Checked against mapping the points, with full on spot and the teapot at 32 and the
    // cow at 64 (one facelet): the same marks on every such triangle (57-62% of them), the same
    // coordinates, the repair in 0.5-0.7x its time. Over two facelets F J at the refinement's
    // points agreed to 1e-6 where the normals face the plane squarely (150k points on the
    // teapot, spot, the cow, the penguin and plane_holes at 32), and the coordinates are the
    // same; relax on the teapot at 32 takes 1.3% fewer instructions.
    auto onOnePlane = [&](size_t t) -> std::optional<std::pair<double, double>> {
      const glm::uvec3 tri = mesh.triangles[t];
      const int axis = plane_axis[tri.x];
      if (axis < 0 || plane_axis[tri.y] != axis || plane_axis[tri.z] != axis ||
          facelet[tri.y] != facelet[tri.x] || facelet[tri.z] != facelet[tri.x])
        return std::nullopt;
      const glm::dvec3 normal = normals[tri.x] + normals[tri.y] + normals[tri.z];
      if (!(glm::dot(normal, facelet[tri.x]) > 0.0)) return std::nullopt;
      const double plane = (image[tri.x][axis] - origin[axis]) / cube_size;
      const int lower = axis == 0 ? 1 : 0, higher = axis == 2 ? 1 : 2;
      glm::dvec2 box_low(std::numeric_limits<double>::infinity()), box_high(-box_low);
      for (int c = 0; c < 3; ++c) {
        const glm::dvec3 g = (image[tri[c]] - origin) / cube_size;
        if (std::abs(g[axis] - plane) > 1e-9) return std::nullopt;
        const glm::dvec2 in_plane(std::floor(g[lower]), std::floor(g[higher]));
        box_low = glm::min(box_low, in_plane);
        box_high = glm::max(box_high, in_plane);
      }
      if ((box_high.x - box_low.x) + (box_high.y - box_low.y) > 1.0) return std::nullopt;
      // Its columns lie in the face plane: the singular values of F J are those of J / cube.
      const glm::dmat2x3 j = jacobian(t) / cube_size;
      return std::pair(glm::dot(j[0], j[0]) + glm::dot(j[1], j[1]),
                       glm::length(glm::cross(j[0], j[1])));
    };
    // Rendered cost of triangle t: the area times the mean of its points' costs (a point the
    // renderer does not map directly costs the cap); *mark whether any point is marked or
    // unmapped; *worst raised to the most a point costs.
    auto renderedCost = [&](size_t t, bool* mark, double* worst = nullptr) {
      const TriangleFrame& f = frames[t];
      if (mark) *mark = false;
      if (!(f.area > 0.0)) return 0.0;
      if (const auto flat = onOnePlane(t)) {
        const double cost = pointCost(flat->first, flat->second, mark);
        if (worst) *worst = std::max(*worst, cost);
        return f.area * cost;
      }
      const glm::uvec3 tri = mesh.triangles[t];
      const glm::dmat2x3 j = jacobian(t);
      const glm::dvec3 normal = normals[tri.x] + normals[tri.y] + normals[tri.z];
      constexpr size_t kPoints = std::size(kRepairPoints);
      glm::dvec3 points[kPoints];
      for (size_t p = 0; p < kPoints; ++p) {
        const glm::dvec3& w = kRepairPoints[p];
        points[p] = w.x * image[tri.x] + w.y * image[tri.y] + w.z * image[tri.z];
      }
      PointJacobian jacobians[kPoints];
      mapPointJacobians(tables, points, normal, jacobians);
      double sum = 0.0;
      for (const PointJacobian& point : jacobians) {
        // A point not mapped directly costs as a collapsed one.
        const auto [squared, det] = point.kind == PolycellKind::Direct
                                        ? normAndDeterminant(point.face_jacobian * j)
                                        : std::pair(0.0, 0.0);
        const double cost = pointCost(squared, det, mark);
        sum += cost;
        if (worst) *worst = std::max(*worst, cost);
      }
      return f.area * sum / double(kPoints);
    };
    LargeVector<uint8_t> remap(triangles, 1), marked(triangles, 0), repair(count, 0);
    LargeVector<uint8_t> moved_vertex(count, 0), ever_moved(count, 0), colour(count, 0);
    for (int pass = 0; pass < options.repair_passes; ++pass) {
      team.run(triangles, [&](size_t begin, size_t end) {
        for (size_t t = begin; t < end; ++t) {
          if (!remap[t]) continue;
          if (pass == 0 && !suspect.empty()) {
            marked[t] = suspect[t];
            continue;
          }
          bool mark = false;
          renderedCost(t, &mark);
          marked[t] = mark;
        }
      });
      std::fill(repair.begin(), repair.end(), uint8_t(0));
      for (size_t t = 0; t < triangles; ++t)
        if (remap[t] && marked[t])
          for (int c = 0; c < 3; ++c) repair[mesh.triangles[t][c]] = 1;
      std::fill(moved_vertex.begin(), moved_vertex.end(), uint8_t(0));
      auto repairVertex = [&](uint32_t v) {
        // The rendered cost of v's triangles, or a partial sum once that reaches `bound`.
        // Its triangles are tried dearest first (by their cost where v starts): a position is
        // given up once the partial sum reaches `bound`, which the dearest reach soonest. A sum
        // of them all is taken in corner order, so the costs compared are those of the corners'
        // own order.
        const uint32_t corner_count = first[v + 1] - first[v];
        std::vector<double> triangle_cost(corner_count);
        std::vector<uint32_t> dearest_first(corner_count);
        auto localCost = [&](double bound, bool* mark, double* worst = nullptr) {
          double partial = 0.0;
          for (const uint32_t i : dearest_first) {
            if (!(partial < bound)) return partial;
            bool triangle_mark = false;
            triangle_cost[i] =
                renderedCost(corners[first[v] + i] / 3, mark ? &triangle_mark : nullptr, worst);
            partial += triangle_cost[i];
            if (mark) *mark = *mark || triangle_mark;
          }
          double sum = 0.0;
          for (const double cost : triangle_cost) sum += cost;
          return sum;
        };
        // The neighbours, each once, in the order of v's corners.
        uint32_t ring[kRepairRing];
        size_t neighbours = 0;
        glm::dvec3 mean(0.0);
        for (uint32_t k = first[v]; k < first[v + 1]; ++k)
          for (int c = 0; c < 3; ++c) {
            const uint32_t u = mesh.triangles[corners[k] / 3][c];
            if (u == v || std::find(ring, ring + neighbours, u) != ring + neighbours) continue;
            if (neighbours < kRepairRing) ring[neighbours++] = u;
          }
        if (neighbours == 0) return;
        for (size_t i = 0; i < neighbours; ++i) mean += image[ring[i]];
        mean /= double(neighbours);
        // The candidates: the mean of the neighbours' images, half and a quarter of the way
        // there, and the vertex's own cell projection (where the relaxation began); then, where
        // none of these settles it, steps along the axes (below). Measured on the cow and the
        // teapot at 64, each of the first kinds is the best for some vertices: the mean and the
        // steps towards it for about 6 in 10, the cell projection for 1 in 10 (and half the way to
        // a neighbour, tried before the steps were, for 3 in 10: the steps do as well without).
        const glm::dvec3 start = image[v], start_facelet = facelet[v];
        const int8_t start_axis = plane_axis[v];
        // A position is taken only where no point of v's triangles then costs more than the
        // most one did before (or kRepairAnisotropy): the points are few, and a move that lowers
        // their sum can leave a band of a small triangle between them stretched (spot at 32,
        // relax: a triangle over a polycube corner over an anisotropy of 10 on 65% of its area,
        // the mean 1.25 -> 1.33 on one seed of 2*10^5 samples). Measured over the shared meshes
        // at 32 and 64 (medians of seeds 1-3), with relax every goal met on the same 20 pairs,
        // mean compressed area 0.062% -> 0.066%; with full on the same 24, 0.023% -> 0.027%.
        double start_worst = 0.0;
        for (uint32_t i = 0; i < corner_count; ++i) dearest_first[i] = i;
        double best = localCost(std::numeric_limits<double>::infinity(), nullptr, &start_worst);
        std::stable_sort(dearest_first.begin(), dearest_first.end(), [&](uint32_t a, uint32_t b) {
          return triangle_cost[a] > triangle_cost[b];
        });
        const double worst_bound = std::max(start_worst, kRepairAnisotropy);
        glm::dvec3 best_image = start, best_facelet = start_facelet;
        int8_t best_axis = start_axis;
        bool settled = false;  // at a position that leaves none of v's triangles marked
        auto tryAt = [&](const glm::dvec3& target) {
          if (settled || !moveTo(v, target)) return;
          bool mark = false;
          double worst = 0.0;
          const double cost = localCost(kRepairGain * best, &mark, &worst);
          if (cost < kRepairGain * best && worst <= worst_bound)
            best = cost, best_image = image[v], best_facelet = facelet[v],
            best_axis = plane_axis[v], settled = !mark;
          image[v] = start, facelet[v] = start_facelet, plane_axis[v] = start_axis;
        };
        tryAt(mean);
        tryAt(0.5 * (start + mean));
        tryAt(0.75 * start + 0.25 * mean);
        tryAt(glm::dvec3(mesh.positions[v]));
        // A fold over a corner or a stair step of the polycube can need the vertex further from
        // its neighbours than any of them lies, or off their side: where no candidate above has
        // settled it and a point of its triangles cost more than options.repair_step_cost where
        // it started, it tries steps along the axes, shortest first. Measured over the shared
        // meshes at 32 and 64 (medians of seeds 1-3), against the candidates above and half the
        // way to each neighbour, without the steps: relax (from a cost of 30) meets every goal on
        // 17 pairs against 16 (the teapot at 32: 1.321 -> 1.294), the mean of the anisotropy
        // means 1.305 -> 1.290 (the cow at 32 1.532 -> 1.472), mean compressed area 0.076% ->
        // 0.034%, mean p95 1.743 -> 1.734, in 0.98x the instructions on the teapot at 32; full
        // (from 10) on the same 21 pairs, 1.229 -> 1.218 (the penguin at 32 1.393 -> 1.322),
        // 0.032% -> 0.011%, 1.577 -> 1.568, in 1.01x. With the neighbours' midpoints kept, the
        // same pairs and much the same figures (relax from 10: 1.287 against 1.288) in 1.05x.
        if (!settled && start_worst > options.repair_step_cost)
          for (const double step : kRepairSteps)
            for (int axis = 0; axis < 3; ++axis)
              for (const double sign : {1.0, -1.0})
                tryAt(start + sign * step * cube_size * kAxisVector[axis]);
        image[v] = best_image, facelet[v] = best_facelet, plane_axis[v] = best_axis;
        if (best_image != start) moved_vertex[v] = 1, ever_moved[v] = 1;
      };
      // The vertices to repair are few and clustered (the corners of marked triangles), so
      // rather than in the relaxation's blocks they run by colours: each takes the lowest
      // colour that none of its neighbours to repair, coloured before it (in index order),
      // has; as a vertex reads the images of its neighbours alone, one colour's vertices run
      // in parallel, the colours in turn. The same on any number of threads. A vertex with 64 or
      // more such neighbours (none in the shared meshes) runs alone, after the colours.
      constexpr int kRepairColours = 64;
      std::vector<std::vector<uint32_t>> by_colour(kRepairColours + 1);
      for (size_t v = 0; v < count; ++v) {
        if (!repair[v]) continue;
        uint64_t taken = 0;
        for (uint32_t k = first[v]; k < first[v + 1]; ++k)
          for (int c = 0; c < 3; ++c) {
            const uint32_t u = mesh.triangles[corners[k] / 3][c];
            if (u < v && repair[u] && colour[u] < kRepairColours) taken |= uint64_t(1) << colour[u];
          }
        colour[v] = uint8_t(taken == ~uint64_t(0) ? kRepairColours : std::countr_one(taken));
        by_colour[colour[v]].push_back(uint32_t(v));
      }
      for (int c = 0; c < kRepairColours; ++c)
        team.run(
            by_colour[c].size(),
            [&](size_t begin, size_t end) {
              for (size_t i = begin; i < end; ++i) repairVertex(by_colour[c][i]);
            },
            by_colour[c].size());  // one vertex a part: their costs differ widely
      for (const uint32_t v : by_colour[kRepairColours]) repairVertex(v);
      if (std::find(moved_vertex.begin(), moved_vertex.end(), uint8_t(1)) == moved_vertex.end())
        break;
      for (size_t t = 0; t < triangles; ++t) {
        const glm::uvec3 tri = mesh.triangles[t];
        remap[t] = moved_vertex[tri.x] || moved_vertex[tri.y] || moved_vertex[tri.z];
      }
    }
    repaired = uint64_t(std::count(ever_moved.begin(), ever_moved.end(), uint8_t(1)));
  }

  // Where the mesh is coarse against the cubes, a triangle's interpolated attribute cuts deep
  // under the polycube surface, where the cell projections are no better than the raw
  // position's: blend towards the raw position by the vertex's mean edge length (in cubes).
  LargeVector<double> weight(count);
  team.run(count, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) {
      // v's edges in the order of its triangles, each triangle's in order (a triangle with v
      // at two corners, degenerate, once): the sum a pass over the triangles would make.
      double sum = 0.0, edges = 0.0;
      for (uint32_t k = first[v]; k < first[v + 1]; ++k) {
        if (k > first[v] && corners[k - 1] / 3 == corners[k] / 3) continue;
        const glm::uvec3 t = mesh.triangles[corners[k] / 3];
        for (int c = 0; c < 3; ++c) {
          const uint32_t a = t[c], b = t[(c + 1) % 3];
          if (a != v && b != v) continue;
          const double l =
              glm::length(glm::dvec3(mesh.positions[a]) - glm::dvec3(mesh.positions[b]));
          if (a == v) sum += l, edges += 1;
          if (b == v) sum += l, edges += 1;
        }
      }
      const double length = edges > 0 ? sum / edges / cube_size : 0.0;
      weight[v] = std::clamp(
          (options.coarse_edge - length) / (options.coarse_edge - options.fine_edge), 0.0, 1.0);
    }
  });
  auto blended = [&](uint32_t v) {
    const glm::dvec3 raw(mesh.positions[v]);
    return raw + weight[v] * (image[v] - raw);
  };
  // Corners blended by different weights can collapse their triangle (between an image flipped
  // against the mesh and the raw triangle lies a zero area): such a triangle's blended corners
  // take their images after all. Two passes (a corner taken back can collapse its other
  // triangles). Measured with relax over the shared meshes at 32 and 64 (medians of 3 seeds):
  // the mean of the anisotropy means 1.79 -> 1.65 (cow at 32 6.53 -> 2.74, wingnut at 32
  // 1.99 -> 1.51), mean p95 and compressed area the same to 0.002.
  LargeVector<uint8_t> collapses(triangles, 0);
  for (int pass = 0; pass < 2; ++pass) {
    team.run(triangles, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i) {
        const glm::uvec3 t = mesh.triangles[i];
        collapses[i] = 0;
        if (weight[t.x] == weight[t.y] && weight[t.y] == weight[t.z]) continue;
        const glm::dvec3 image_normal =
            glm::cross(image[t.y] - image[t.x], image[t.z] - image[t.x]);
        const glm::dvec3 b0 = blended(t.x), b1 = blended(t.y), b2 = blended(t.z);
        // The blended triangle's area along the image's normal, below a quarter of the image's.
        collapses[i] = glm::dot(glm::cross(b1 - b0, b2 - b0), image_normal) <
                       0.25 * glm::dot(image_normal, image_normal);
      }
    });
    team.run(count, [&](size_t begin, size_t end) {
      for (size_t v = begin; v < end; ++v)
        for (uint32_t k = first[v]; k < first[v + 1]; ++k)
          if (collapses[corners[k] / 3]) weight[v] = 1.0;
    });
  }
  std::vector<glm::vec3> positions(count);
  team.run(count, [&](size_t begin, size_t end) {
    for (size_t v = begin; v < end; ++v) positions[v] = glm::vec3(blended(uint32_t(v)));
  });
  if (stats) {
    stats->vertices = count;
    stats->unmapped_vertices = unmapped;
    stats->iterations = sweeps;
    stats->refinement_sweeps = options.refinement_sweeps;
    stats->repaired_vertices = repaired;
  }
  return positions;
}

// `mesh` with one vertex per distinct position, in the order of their first vertices, and in
// `index` each input vertex's vertex there.
Mesh weldedMesh(const Mesh& mesh, std::vector<uint32_t>& index) {
  // The positions sorted with their indices beside them (ties by index), not the indices through
  // the mesh: the comparisons then read memory in order (spot subdivided at 64, 46k vertices:
  // 4.0 -> 3.5 ms; with the Morton and triangle orders, 10.9 -> 5.5 ms).
  struct Keyed {
    glm::vec3 position;
    uint32_t vertex;
  };
  std::vector<Keyed> by_position(mesh.positions.size());
  for (size_t v = 0; v < by_position.size(); ++v) by_position[v] = {mesh.positions[v], uint32_t(v)};
  std::sort(by_position.begin(), by_position.end(), [](const Keyed& a, const Keyed& b) {
    return std::tie(a.position.x, a.position.y, a.position.z, a.vertex) <
           std::tie(b.position.x, b.position.y, b.position.z, b.vertex);
  });
  // The lowest-index vertex at each vertex's position (itself if none is lower).
  std::vector<uint32_t> first(mesh.positions.size());
  for (size_t i = 0; i < by_position.size(); ++i) {
    const uint32_t v = by_position[i].vertex;
    const bool same = i > 0 && by_position[i - 1].position == by_position[i].position;
    first[v] = same ? first[by_position[i - 1].vertex] : v;
  }
  Mesh welded;
  index.assign(mesh.positions.size(), 0);
  for (size_t v = 0; v < mesh.positions.size(); ++v) {
    if (first[v] == v) {
      index[v] = uint32_t(welded.positions.size());
      welded.positions.push_back(mesh.positions[v]);
    }
    index[v] = index[first[v]];
  }
  welded.triangles.reserve(mesh.triangles.size());
  for (const glm::uvec3& t : mesh.triangles)
    welded.triangles.emplace_back(index[t.x], index[t.y], index[t.z]);
  return welded;
}

// Vertex order by the Morton code of the position (10 bits an axis over the bounding box),
// ties by index.
std::vector<uint32_t> mortonOrder(const Mesh& mesh) {
  std::vector<uint32_t> order(mesh.positions.size());
  for (size_t v = 0; v < order.size(); ++v) order[v] = uint32_t(v);
  if (mesh.triangles.empty()) return order;
  const Bounds bounds = meshBounds(mesh);
  const glm::dvec3 extent = glm::max(bounds.extent(), glm::dvec3(1e-300));
  auto spread = [](uint64_t x) {  // bit i of 10 to bit 3i
    x &= 0x3FF;
    x = (x | (x << 16)) & 0x30000FF;
    x = (x | (x << 8)) & 0x300F00F;
    x = (x | (x << 4)) & 0x30C30C3;
    return (x | (x << 2)) & 0x9249249;
  };
  std::vector<uint32_t> keys(mesh.positions.size());
  for (size_t v = 0; v < keys.size(); ++v) {
    const glm::dvec3 unit = (glm::dvec3(mesh.positions[v]) - bounds.min) / extent;
    const glm::u64vec3 cell(glm::clamp(unit * 1024.0, glm::dvec3(0.0), glm::dvec3(1023.0)));
    keys[v] = uint32_t(spread(cell.x) | spread(cell.y) << 1 | spread(cell.z) << 2);
  }
  // A radix sort of the 30-bit codes, 10 bits a pass: ties keep index order.
  for (int shift = 0; shift < 30; shift += 10) {
    const std::vector<uint32_t> by_digit = countingOrder(
        order.size(), 1024, [&](size_t i) { return (keys[order[i]] >> shift) & 1023u; });
    std::vector<uint32_t> sorted(order.size());
    for (size_t i = 0; i < sorted.size(); ++i) sorted[i] = order[by_digit[i]];
    order.swap(sorted);
  }
  return order;
}

}  // namespace

std::vector<glm::vec3> optimizePolycubeCoordinates(const Mesh& mesh, const PolycellTables& tables,
                                                   const PolycubeCoordinatesOptions& options,
                                                   PolycubeCoordinatesStats* stats,
                                                   std::span<const glm::vec3> start) {
  const auto clock_start = std::chrono::steady_clock::now();
  validate(options);
  if (!start.empty() && start.size() != mesh.positions.size())
    throw Error("polycube coordinates: " + std::to_string(start.size()) + " start positions for " +
                std::to_string(mesh.positions.size()) + " vertices");
  // The work runs on a copy renumbered in Morton order: neighbours near in memory, and index
  // ranges that are compact patches (the parallel blocks). Triangles follow their lowest
  // vertex. The result does not depend on the thread count, only on this order.
  // Vertices at one position (a seam between patches that the mesh does not weld) are one
  // vertex here: else the seam is a boundary whose vertices stay at their projections.
  // Measured on the teapot (Bezier patches, 403 shared positions; its boundary then held at
  // its projections), medians of seeds 1-3:
  // full at 64, anisotropy mean / p95 / compressed area 1.62 / 1.83 / 0.33% -> 1.52 / 1.66 /
  // 0.28%, at 32 p95 2.16 -> 1.81; relax at 32 2.28 / 2.75 / 1.00% -> 1.71 / 2.56 / 0.89%.
  std::vector<uint32_t> unique_index;
  const Mesh unique = weldedMesh(mesh, unique_index);
  const std::vector<uint32_t> order = mortonOrder(unique);
  std::vector<uint32_t> renumber(order.size());
  for (size_t i = 0; i < order.size(); ++i) renumber[order[i]] = uint32_t(i);
  Mesh sorted;
  sorted.positions.resize(order.size());
  for (size_t i = 0; i < order.size(); ++i) sorted.positions[i] = unique.positions[order[i]];
  sorted.triangles.reserve(mesh.triangles.size());
  for (const glm::uvec3& t : unique.triangles)
    sorted.triangles.emplace_back(renumber[t.x], renumber[t.y], renumber[t.z]);
  {
    const std::vector<uint32_t> by_lowest =
        countingOrder(sorted.triangles.size(), order.size(), [&](size_t t) {
          const glm::uvec3& tri = sorted.triangles[t];
          return std::min({tri.x, tri.y, tri.z});
        });
    std::vector<glm::uvec3> triangles(by_lowest.size());
    for (size_t i = 0; i < triangles.size(); ++i) triangles[i] = sorted.triangles[by_lowest[i]];
    sorted.triangles.swap(triangles);
  }
  // A welded vertex starts where the first of its vertices does.
  std::vector<glm::vec3> sorted_start;
  if (!start.empty()) {
    sorted_start.resize(order.size());
    for (size_t v = mesh.positions.size(); v-- > 0;)
      sorted_start[renumber[unique_index[v]]] = start[v];
  }
  const std::vector<glm::vec3> sorted_positions =
      optimizeOrdered(sorted, tables, options, stats, sorted_start);
  std::vector<glm::vec3> positions(mesh.positions.size());
  for (size_t v = 0; v < mesh.positions.size(); ++v)
    positions[v] = sorted_positions[renumber[unique_index[v]]];
  if (stats)
    stats->milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - clock_start)
            .count();
  return positions;
}

}  // namespace polytile
