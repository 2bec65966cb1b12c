#include "core/mesh_subdivision.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"

namespace polytile {

namespace {

constexpr uint32_t kUnsplit = UINT32_MAX;

bool degenerate(const glm::uvec3& t) {
  return t.x == t.y || t.y == t.z || t.x == t.z;
}

// A triangle in a plane x, y or z = constant (exactly, as the file gives it; its midpoints keep
// the constant exactly).
bool inAxisPlane(const Mesh& mesh, const glm::uvec3& t) {
  const glm::vec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
  for (int axis = 0; axis < 3; ++axis)
    if (a[axis] == b[axis] && b[axis] == c[axis]) return true;
  return false;
}

// The mesh's distinct edges (lower, higher vertex), sorted, and for each triangle side
// (3 t + c, from corner c to c + 1) the index of its edge; degenerate triangles' sides get none.
// An edge is `curved` when a triangle on it is not in an axis plane.
struct EdgeTable {
  std::vector<uint64_t> keys;
  std::vector<uint32_t> side_edge;
  std::vector<uint8_t> curved;
};

EdgeTable edgeTable(const Mesh& mesh) {
  EdgeTable table;
  const size_t triangles = mesh.triangles.size();
  table.side_edge.assign(3 * triangles, kUnsplit);
  // The sides bucketed by their lower vertex (a counting sort), each bucket (a vertex's few
  // sides) ordered by the higher vertex: edges numbered in (lower, higher) order in O(sides).
  std::vector<uint32_t> bucket_start(mesh.positions.size() + 1, 0);
  auto lower = [&](const glm::uvec3& t, int c) { return std::min(t[c], t[(c + 1) % 3]); };
  auto higher = [&](const glm::uvec3& t, int c) { return std::max(t[c], t[(c + 1) % 3]); };
  for (const glm::uvec3& t : mesh.triangles) {
    if (degenerate(t)) continue;
    for (int c = 0; c < 3; ++c) ++bucket_start[lower(t, c) + 1];
  }
  for (size_t v = 0; v + 1 < bucket_start.size(); ++v) bucket_start[v + 1] += bucket_start[v];
  struct Side {
    uint32_t higher, side;
    bool operator<(const Side& other) const {
      return higher != other.higher ? higher < other.higher : side < other.side;
    }
  };
  std::vector<Side> sides(bucket_start.back());
  {
    std::vector<uint32_t> fill(bucket_start.begin(), bucket_start.end() - 1);
    for (size_t t = 0; t < triangles; ++t) {
      const glm::uvec3 tri = mesh.triangles[t];
      if (degenerate(tri)) continue;
      for (int c = 0; c < 3; ++c)
        sides[fill[lower(tri, c)]++] = {higher(tri, c), uint32_t(3 * t + uint32_t(c))};
    }
  }
  std::vector<uint8_t> curved_triangle(triangles, 0);
  for (size_t t = 0; t < triangles; ++t)
    curved_triangle[t] = !degenerate(mesh.triangles[t]) && !inAxisPlane(mesh, mesh.triangles[t]);
  table.keys.reserve(sides.size() / 2 + 1);
  table.curved.reserve(sides.size() / 2 + 1);
  for (size_t v = 0; v + 1 < bucket_start.size(); ++v) {
    const auto begin = sides.begin() + bucket_start[v], end = sides.begin() + bucket_start[v + 1];
    std::sort(begin, end);
    for (auto side = begin; side != end; ++side) {
      if (side == begin || side->higher != (side - 1)->higher) {
        table.keys.push_back(uint64_t(v) << 32 | side->higher);
        table.curved.push_back(0);
      }
      const uint32_t edge = uint32_t(table.keys.size() - 1);
      table.side_edge[side->side] = edge;
      table.curved[edge] = table.curved[edge] || curved_triangle[side->side / 3];
    }
  }
  return table;
}

// Whether an edge needs splitting (as the passes mark them), without the edge table: an edge is
// curved when some triangle on it is not in an axis plane, so a long curved edge is a long side
// of such a triangle.
bool hasLongCurvedEdge(const Mesh& mesh, double max_squared) {
  for (const glm::uvec3& t : mesh.triangles) {
    if (degenerate(t) || inAxisPlane(mesh, t)) continue;
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 d =
          glm::dvec3(mesh.positions[t[(c + 1) % 3]]) - glm::dvec3(mesh.positions[t[c]]);
      if (glm::dot(d, d) > max_squared) return true;
    }
  }
  return false;
}

}  // namespace

Mesh subdivideMesh(const Mesh& mesh, const SubdivisionOptions& options, SubdivisionStats* stats,
                   std::vector<uint32_t>* origins) {
  if (!(options.max_edge > 0.0))
    throw Error("subdivision edge length must be positive, not " +
                std::to_string(options.max_edge));
  SubdivisionStats local;
  Mesh current = mesh;
  // Each triangle's input triangle, kept beside the triangles as they split.
  std::vector<uint32_t> origin;
  if (origins) {
    origin.resize(mesh.triangles.size());
    for (size_t t = 0; t < origin.size(); ++t) origin[t] = uint32_t(t);
  }
  const double max_squared = options.max_edge * options.max_edge;
  while (hasLongCurvedEdge(current, max_squared)) {
    const EdgeTable table = edgeTable(current);
    std::vector<uint8_t> split(table.keys.size(), 0);
    for (size_t e = 0; e < table.keys.size(); ++e) {
      const glm::dvec3 a = current.positions[table.keys[e] >> 32];
      const glm::dvec3 b = current.positions[table.keys[e] & 0xFFFFFFFFu];
      const glm::dvec3 d = b - a;
      split[e] = table.curved[e] && glm::dot(d, d) > max_squared;
    }
    const size_t triangles = current.triangles.size();
    size_t next_triangles = 0;
    for (size_t t = 0; t < triangles; ++t) {
      const uint32_t* sides = &table.side_edge[3 * t];
      const int count =
          sides[0] == kUnsplit ? 0 : split[sides[0]] + split[sides[1]] + split[sides[2]];
      next_triangles += size_t(count) + (count == 3);  // 1, 2, 3 or 4
    }
    if (next_triangles > options.max_triangles) {
      local.complete = false;
      break;
    }
    // Midpoints numbered in edge order after the existing vertices.
    std::vector<uint32_t> midpoint(table.keys.size(), kUnsplit);
    Mesh next;
    next.positions = std::move(current.positions);
    // Grown once: each reallocation would copy the positions and touch fresh pages.
    next.positions.reserve(next.positions.size() +
                           size_t(std::count(split.begin(), split.end(), uint8_t(1))));
    for (size_t e = 0; e < table.keys.size(); ++e) {
      if (!split[e]) continue;
      midpoint[e] = uint32_t(next.positions.size());
      const glm::vec3 a = next.positions[table.keys[e] >> 32];
      const glm::vec3 b = next.positions[table.keys[e] & 0xFFFFFFFFu];
      next.positions.push_back(0.5f * (a + b));
    }
    if (next.positions.size() > UINT32_MAX) throw Error("subdivision: too many vertices");
    next.triangles.reserve(next_triangles);
    std::vector<uint32_t> next_origin;
    if (origins) next_origin.reserve(next_triangles);
    for (size_t t = 0; t < triangles; ++t) {
      const glm::uvec3 tri = current.triangles[t];
      const uint32_t* sides = &table.side_edge[3 * t];
      const int count =
          sides[0] == kUnsplit ? 0 : split[sides[0]] + split[sides[1]] + split[sides[2]];
      if (count == 0) {
        next.triangles.push_back(tri);
      } else if (count == 3) {
        // Corners a b c, midpoints ab bc ca: three corner triangles and the middle one.
        const uint32_t ab = midpoint[sides[0]], bc = midpoint[sides[1]], ca = midpoint[sides[2]];
        next.triangles.push_back({tri.x, ab, ca});
        next.triangles.push_back({ab, tri.y, bc});
        next.triangles.push_back({ca, bc, tri.z});
        next.triangles.push_back({ab, bc, ca});
      } else if (count == 2) {
        // Blue: the corner between the split sides p q r -> q r, r p cut off, and the rest (a
        // quadrilateral p q m_qr m_rp) cut along its shorter diagonal. Splitting the third side
        // too (red) would keep a long thin triangle's shape through every pass; this way the
        // pieces' long sides halve while the short side stays, and they grow rounder.
        int c = 0;
        while (split[sides[c]]) ++c;  // the unsplit side p -> q
        const uint32_t p = tri[c], q = tri[(c + 1) % 3], r = tri[(c + 2) % 3];
        const uint32_t qr = midpoint[sides[(c + 1) % 3]], rp = midpoint[sides[(c + 2) % 3]];
        next.triangles.push_back({qr, r, rp});
        auto squared = [&](uint32_t i, uint32_t j) {
          const glm::dvec3 d = glm::dvec3(next.positions[i]) - glm::dvec3(next.positions[j]);
          return glm::dot(d, d);
        };
        if (squared(p, qr) <= squared(q, rp)) {
          next.triangles.push_back({p, q, qr});
          next.triangles.push_back({p, qr, rp});
        } else {
          next.triangles.push_back({p, q, rp});
          next.triangles.push_back({q, qr, rp});
        }
      } else {
        // Green: the split side c -> c + 1 and the opposite corner c + 2.
        int c = 0;
        while (!split[sides[c]]) ++c;
        const uint32_t a = tri[c], b = tri[(c + 1) % 3], opposite = tri[(c + 2) % 3];
        const uint32_t m = midpoint[sides[c]];
        next.triangles.push_back({a, m, opposite});
        next.triangles.push_back({m, b, opposite});
      }
      if (origins) next_origin.resize(next.triangles.size(), origin[t]);
    }
    current = std::move(next);
    origin.swap(next_origin);
    ++local.passes;
  }
  if (stats) *stats = local;
  if (origins) *origins = std::move(origin);
  return current;
}

std::vector<glm::vec3> valuesAtSubdivision(const Mesh& input, const SubdividedMesh& from,
                                           std::span<const glm::vec3> values,
                                           const SubdividedMesh& to) {
  const size_t input_vertices = input.positions.size(), input_triangles = input.triangles.size();
  if (values.size() != from.mesh.positions.size() ||
      from.origins.size() != from.mesh.triangles.size() ||
      to.origins.size() != to.mesh.triangles.size() ||
      from.mesh.positions.size() < input_vertices || to.mesh.positions.size() < input_vertices)
    throw Error("valuesAtSubdivision: the subdivisions do not fit their values or the input mesh");
  for (const std::vector<uint32_t>* origins : {&from.origins, &to.origins})
    for (const uint32_t origin : *origins)
      if (origin >= input_triangles)
        throw Error("valuesAtSubdivision: a triangle origin out of range");
  std::vector<glm::vec3> result(to.mesh.positions);
  std::vector<uint8_t> done(result.size(), 0);
  for (size_t v = 0; v < input_vertices; ++v) result[v] = values[v], done[v] = 1;
  // `from`'s triangles by input triangle (a counting sort).
  std::vector<uint32_t> begin(input_triangles + 1, 0), by_origin(from.origins.size());
  for (const uint32_t origin : from.origins) ++begin[origin + 1];
  for (size_t t = 0; t < input_triangles; ++t) begin[t + 1] += begin[t];
  {
    std::vector<uint32_t> fill(begin.begin(), begin.end() - 1);
    for (size_t t = 0; t < from.origins.size(); ++t)
      by_origin[fill[from.origins[t]]++] = uint32_t(t);
  }
  const Mesh& from_mesh = from.mesh;
  // (u, w) of p in the frame of corners a, a + e1, a + e2 (in their plane): p's barycentric
  // coordinates there are (1 - u - w, u, w).
  struct Frame {
    glm::dvec3 a, e1, e2;
    double g11, g12, g22, det;
  };
  auto frameOf = [](const Mesh& mesh, const glm::uvec3& c) {
    Frame f;
    f.a = glm::dvec3(mesh.positions[c.x]);
    f.e1 = glm::dvec3(mesh.positions[c.y]) - f.a;
    f.e2 = glm::dvec3(mesh.positions[c.z]) - f.a;
    f.g11 = glm::dot(f.e1, f.e1), f.g12 = glm::dot(f.e1, f.e2), f.g22 = glm::dot(f.e2, f.e2);
    f.det = f.g11 * f.g22 - f.g12 * f.g12;
    return f;
  };
  auto coordinates = [](const Frame& f, const glm::dvec3& p) {
    const glm::dvec3 d = p - f.a;
    const double d1 = glm::dot(d, f.e1), d2 = glm::dot(d, f.e2);
    return glm::dvec2((f.g22 * d1 - f.g12 * d2) / f.det, (f.g11 * d2 - f.g12 * d1) / f.det);
  };
  auto depth = [](const glm::dvec2& uw) { return std::min({1.0 - uw.x - uw.y, uw.x, uw.y}); };
  // Per input triangle with many `from` triangles, a grid over its (u, w) square listing the
  // triangles whose (u, w) boxes meet each cell: a point is looked for among its cell's only
  // (the triangle it lies in meets that cell), which finds the triangle the whole list would.
  constexpr uint32_t kGridFrom = 16;
  struct Grid {
    bool made = false;
    int size = 0;  // cells a side; 0: none (few triangles, or a degenerate input triangle)
    Frame frame;   // the input triangle's
    std::vector<uint32_t> begin, items;
  };
  // The cell of coordinate x in [0, 1) over n cells, clamped (the conversion happens in range;
  // NaN goes to 0).
  auto cellOf = [](double x, int n) {
    const double c = std::floor(x * double(n));
    return c >= 0.0 ? (c < double(n - 1) ? int(c) : n - 1) : 0;
  };
  std::vector<Grid> grids(input_triangles);
  auto gridOf = [&](uint32_t origin) -> const Grid& {
    Grid& grid = grids[origin];
    if (grid.made) return grid;
    grid.made = true;
    const uint32_t count = begin[origin + 1] - begin[origin];
    grid.frame = frameOf(input, input.triangles[origin]);
    const Frame& input_frame = grid.frame;
    if (count <= kGridFrom || !(input_frame.det > 0.0)) return grid;
    grid.size = int(std::ceil(std::sqrt(double(count))));
    const int n = grid.size;
    std::vector<glm::ivec4> boxes(count);  // cells from (x, y) to (z, w), inclusive
    auto cell = [&](double x) { return cellOf(x, n); };
    for (uint32_t i = 0; i < count; ++i) {
      const glm::uvec3 c = from_mesh.triangles[by_origin[begin[origin] + i]];
      glm::dvec2 low(std::numeric_limits<double>::infinity()), high(-low);
      for (int k = 0; k < 3; ++k) {
        const glm::dvec2 uw = coordinates(input_frame, glm::dvec3(from_mesh.positions[c[k]]));
        low = glm::min(low, uw), high = glm::max(high, uw);
      }
      constexpr double kMargin = 1e-9;  // rounding of the coordinates
      boxes[i] = glm::ivec4(cell(low.x - kMargin), cell(low.y - kMargin), cell(high.x + kMargin),
                            cell(high.y + kMargin));
    }
    grid.begin.assign(size_t(n) * n + 1, 0);
    for (const glm::ivec4& b : boxes)
      for (int y = b.y; y <= b.w; ++y)
        for (int x = b.x; x <= b.z; ++x) ++grid.begin[size_t(y) * n + x + 1];
    for (size_t k = 0; k + 1 < grid.begin.size(); ++k) grid.begin[k + 1] += grid.begin[k];
    grid.items.resize(grid.begin.back());
    std::vector<uint32_t> fill(grid.begin.begin(), grid.begin.end() - 1);
    for (uint32_t i = 0; i < count; ++i)
      for (int y = boxes[i].y; y <= boxes[i].w; ++y)
        for (int x = boxes[i].x; x <= boxes[i].z; ++x)
          grid.items[fill[size_t(y) * n + x]++] = by_origin[begin[origin] + i];
    return grid;
  };
  for (size_t f = 0; f < to.mesh.triangles.size(); ++f) {
    const uint32_t origin = to.origins[f];
    for (int corner = 0; corner < 3; ++corner) {
      const uint32_t v = to.mesh.triangles[f][corner];
      if (done[v]) continue;
      const glm::dvec3 p(to.mesh.positions[v]);
      std::span<const uint32_t> candidates(by_origin.data() + begin[origin],
                                           begin[origin + 1] - begin[origin]);
      if (const Grid& grid = gridOf(origin); grid.size > 0) {
        const glm::dvec2 uw = coordinates(grid.frame, p);
        const int n = grid.size;
        const size_t k = size_t(cellOf(uw.y, n)) * size_t(n) + size_t(cellOf(uw.x, n));
        candidates =
            std::span(grid.items.data() + grid.begin[k], grid.begin[k + 1] - grid.begin[k]);
      }
      double deepest = -std::numeric_limits<double>::infinity();
      glm::dvec2 weights(0.0);
      uint32_t in = UINT32_MAX;
      for (const uint32_t t : candidates) {
        const Frame frame = frameOf(from_mesh, from_mesh.triangles[t]);
        if (!(frame.det > 0.0)) continue;
        const glm::dvec2 uw = coordinates(frame, p);
        if (depth(uw) > deepest) deepest = depth(uw), weights = uw, in = t;
      }
      if (in == UINT32_MAX) continue;
      const glm::uvec3 c = from_mesh.triangles[in];
      result[v] =
          glm::vec3((1.0 - weights.x - weights.y) * glm::dvec3(values[c.x]) +
                    weights.x * glm::dvec3(values[c.y]) + weights.y * glm::dvec3(values[c.z]));
      done[v] = 1;
    }
  }
  return result;
}

}  // namespace polytile
