#include "polycube/polycube.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstdint>
#include <deque>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "polycube/winding_number.h"
#include "voxelize/triangle_clip.h"

namespace polytile {

namespace {

glm::ivec3 cornerOffset(int corner) { return {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1}; }

glm::ivec3 unitVector(int axis, int sign = 1) {
  glm::ivec3 unit(0);
  unit[axis] = sign;
  return unit;
}

// Solid = every cube not reachable from the grid border through untouched cubes.
Occupancy fillSolid(const VoxelBits& touched) {
  Occupancy occupancy(touched.dims);
  const glm::ivec3 dims = touched.dims;
  std::vector<uint8_t> outside(occupancy.solid.size(), 0);
  std::vector<uint32_t> queue;
  auto visit = [&](glm::ivec3 cube) {
    const size_t index = occupancy.index(cube);
    if (outside[index] || touched.test(cube.x, cube.y, cube.z)) return;
    outside[index] = 1;
    queue.push_back(uint32_t(index));
  };
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        if (x == 0 || y == 0 || z == 0 || x == dims.x - 1 || y == dims.y - 1 || z == dims.z - 1)
          visit({x, y, z});
  for (size_t head = 0; head < queue.size(); ++head) {
    const uint32_t index = queue[head];
    const glm::ivec3 cube(int(index % uint32_t(dims.x)), int(index / uint32_t(dims.x) % uint32_t(dims.y)),
                          int(index / (uint32_t(dims.x) * uint32_t(dims.y))));
    for (int axis = 0; axis < 3; ++axis)
      for (int sign = -1; sign <= 1; sign += 2) {
        const glm::ivec3 next = cube + unitVector(axis, sign);
        if (occupancy.inside(next)) visit(next);
      }
  }
  for (size_t i = 0; i < outside.size(); ++i) occupancy.solid[i] = !outside[i];
  return occupancy;
}

std::vector<glm::ivec3> touchedCubes(const VoxelBits& touched) {
  std::vector<glm::ivec3> cubes;
  for (int z = 0; z < touched.dims.z; ++z)
    for (int y = 0; y < touched.dims.y; ++y)
      for (int x = 0; x < touched.dims.x; ++x)
        if (touched.test(x, y, z)) cubes.push_back({x, y, z});
  return cubes;
}

// Thesis 3.1.2, one pass: a touched cube goes if any of its corners is a surface vertex whose
// dual cell the model misses. Decided on `before` only, so order and threads do not matter.
bool thesisRemoves(const Occupancy& before, const VoxelBits& cells, glm::ivec3 cube) {
  for (int corner = 0; corner < 8; ++corner) {
    const glm::ivec3 vertex = cube + cornerOffset(corner);
    if (!isTrivialPattern(before.pattern(vertex)) && !cells.test(vertex.x, vertex.y, vertex.z))
      return true;
  }
  return false;
}

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

struct Neighbourhood {
  glm::ivec3 offsets[26];
  std::vector<int> adjacent26[26];  // 26-adjacency among the 26 neighbours
  std::vector<int> adjacent6[26];   // 6-adjacency among the 18-neighbours
  bool in18[26];
  bool face_neighbour[26];
};

const Neighbourhood& neighbourhood() {
  static const Neighbourhood kNeighbourhood = [] {
    Neighbourhood n{};
    int count = 0;
    for (int z = -1; z <= 1; ++z)
      for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x)
          if (x || y || z) n.offsets[count++] = {x, y, z};
    for (int i = 0; i < 26; ++i) {
      const glm::ivec3 a = glm::abs(n.offsets[i]);
      n.in18[i] = a.x + a.y + a.z <= 2;
      n.face_neighbour[i] = a.x + a.y + a.z == 1;
    }
    for (int i = 0; i < 26; ++i)
      for (int j = 0; j < 26; ++j) {
        if (i == j) continue;
        const glm::ivec3 d = glm::abs(n.offsets[i] - n.offsets[j]);
        if (std::max({d.x, d.y, d.z}) == 1) n.adjacent26[i].push_back(j);
        if (d.x + d.y + d.z == 1 && n.in18[i] && n.in18[j]) n.adjacent6[i].push_back(j);
      }
    return n;
  }();
  return kNeighbourhood;
}

// One pass over the model cells in index order: a cell whose 8 cubes are all empty gets a
// model-touching cube face-adjacent to a solid cube (so no island appears), one with about the
// largest |w|; an all-solid cell loses a touching cube face-adjacent to an empty cube (so no
// cavity appears), one with about the smallest |w|. Among the candidates within
// kTrivialFixWindingTie of the best |w| the one with the most face neighbours of the kind it
// joins goes first: it fills a notch rather than starting a bump, so a row of such cells
// along a wall gets a straight row of cubes, not every other one (|w| alone differs by ~1e-4
// along it). Returns cubes changed.
constexpr double kTrivialFixWindingTie = 0.01;

uint64_t fixTrivialModelCells(Occupancy& occupancy, const VoxelBits& cells,
                              const std::vector<glm::ivec3>& model_cubes,
                              const std::vector<double>& winding, bool preserve_topology) {
  std::unordered_map<size_t, double> winding_of;
  winding_of.reserve(model_cubes.size());
  for (size_t i = 0; i < model_cubes.size(); ++i)
    winding_of[occupancy.index(model_cubes[i])] = winding[i];
  auto faceNeighbours = [&](glm::ivec3 cube, bool solid) {
    int count = 0;
    for (int axis = 0; axis < 3; ++axis)
      for (int sign = -1; sign <= 1; sign += 2)
        count += occupancy.at(cube + unitVector(axis, sign)) == solid;
    return count;
  };
  uint64_t changed = 0;
  const glm::ivec3 vertex_dims = occupancy.dims + 1;
  for (int z = 0; z < vertex_dims.z; ++z)
    for (int y = 0; y < vertex_dims.y; ++y)
      for (int x = 0; x < vertex_dims.x; ++x) {
        if (!cells.test(x, y, z)) continue;
        const uint8_t pattern = occupancy.pattern({x, y, z});
        if (!isTrivialPattern(pattern)) continue;
        const bool full = pattern == 0xFF;
        // Candidates best first; take the first whose change keeps its corners manifold (a
        // change that repair would undo helps nobody).
        struct Candidate {
          bool outside_tie;  // |w| further than the tie from the best
          int joined;        // minus the face neighbours of the kind the change joins
          double key;        // |w| to remove, -|w| to add: smaller is better
          int corner;
          auto operator<=>(const Candidate&) const = default;
        };
        Candidate ranked[8];
        int candidates = 0;
        double best_key = std::numeric_limits<double>::infinity();
        for (int corner = 0; corner < 8; ++corner) {
          const glm::ivec3 cube = glm::ivec3(x, y, z) - 1 + cornerOffset(corner);
          if (!occupancy.inside(cube)) continue;
          const auto it = winding_of.find(occupancy.index(cube));
          if (it == winding_of.end()) continue;
          const int joined = faceNeighbours(cube, !full);
          if (joined == 0) continue;
          const double key = full ? it->second : -it->second;
          best_key = std::min(best_key, key);
          ranked[candidates++] = {false, -joined, key, corner};
        }
        for (int i = 0; i < candidates; ++i)
          ranked[i].outside_tie = ranked[i].key > best_key + kTrivialFixWindingTie;
        for (int i = 1; i < candidates; ++i)  // insertion sort: at most 8 entries
          for (int j = i; j > 0 && ranked[j] < ranked[j - 1]; --j) std::swap(ranked[j], ranked[j - 1]);
        for (int r = 0; r < candidates; ++r) {
          const glm::ivec3 cube = glm::ivec3(x, y, z) - 1 + cornerOffset(ranked[r].corner);
          if (preserve_topology && !isSimpleCube(occupancy, cube)) continue;
          uint8_t& bit = occupancy.solid[occupancy.index(cube)];
          bit = full ? 0 : 1;
          bool manifold = true;
          for (int corner = 0; corner < 8 && manifold; ++corner)
            manifold = isManifoldPattern(occupancy.pattern(cube + cornerOffset(corner)));
          if (!manifold) {
            bit = full ? 1 : 0;
            continue;
          }
          ++changed;
          break;
        }
      }
  return changed;
}

// The smallest set of cubes around `vertex` that makes it manifold and can be added one by
// one, each simple, so repair changes no topology; 0 if there is none.
uint8_t topologyPreservingRepairMask(Occupancy& occupancy, glm::ivec3 vertex, uint8_t pattern,
                                     uint8_t allowed) {
  const uint8_t candidates = uint8_t(~pattern & allowed);
  for (int size = 1; size <= 8; ++size)
    for (int mask = 1; mask < 256; ++mask) {
      if ((mask & ~candidates) != 0 || std::popcount(unsigned(mask)) != size) continue;
      if (!isManifoldPattern(uint8_t(pattern | mask))) continue;
      // Try the additions in corner order, undoing them afterwards.
      bool simple = true;
      int added = 0;
      glm::ivec3 cubes[8];
      for (int corner = 0; corner < 8 && simple; ++corner) {
        if (!((mask >> corner) & 1)) continue;
        const glm::ivec3 cube = vertex - 1 + cornerOffset(corner);
        simple = isSimpleCube(occupancy, cube);
        occupancy.solid[occupancy.index(cube)] = 1;
        cubes[added++] = cube;
      }
      for (int i = 0; i < added; ++i) occupancy.solid[occupancy.index(cubes[i])] = 0;
      if (simple) return uint8_t(mask);
    }
  return 0;
}

// Change of the Euler characteristic of the union of closed solid cubes when `cube` (solid)
// is removed: the cube and every vertex, edge and face of it that no other solid cube holds.
int eulerChangeOnRemoval(const Occupancy& occupancy, glm::ivec3 cube) {
  auto solidOther = [&](glm::ivec3 c) { return c != cube && occupancy.at(c); };
  int lost_vertices = 0, lost_edges = 0, lost_faces = 0;
  for (int corner = 0; corner < 8; ++corner) {  // vertex cube + offset: cubes (v - 1 + o)
    const glm::ivec3 vertex = cube + cornerOffset(corner);
    bool held = false;
    for (int c = 0; c < 8 && !held; ++c) held = solidOther(vertex - 1 + cornerOffset(c));
    lost_vertices += !held;
  }
  for (int axis = 0; axis < 3; ++axis) {
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;
    for (int corner = 0; corner < 4; ++corner) {  // edges along axis at (b, c) offsets
      glm::ivec3 start = cube;
      start[b] += corner & 1;
      start[c] += corner >> 1;
      bool held = false;
      for (int k = 0; k < 4 && !held; ++k) {
        glm::ivec3 neighbour = start;
        neighbour[b] -= k & 1;
        neighbour[c] -= k >> 1;
        held = solidOther(neighbour);
      }
      lost_edges += !held;
    }
    for (int sign = -1; sign <= 1; sign += 2) lost_faces += !solidOther(cube + unitVector(axis, sign));
  }
  return -(lost_vertices - lost_edges + lost_faces - 1);
}

// True when every solid 26-neighbour of `cube` (already removed) is still reachable from the
// first through solid cubes: removing it split nothing.
bool neighboursStayConnected(const Occupancy& occupancy, glm::ivec3 cube) {
  const Neighbourhood& n = neighbourhood();
  std::vector<size_t> targets;
  for (const glm::ivec3& offset : n.offsets)
    if (occupancy.at(cube + offset)) targets.push_back(occupancy.index(cube + offset));
  if (targets.size() <= 1) return true;
  // Search from the first neighbour until every other one is reached (usually nearby).
  std::unordered_set<size_t> seen = {targets.front()};
  std::vector<glm::ivec3> stack;
  for (const glm::ivec3& offset : n.offsets)
    if (occupancy.at(cube + offset)) {
      stack.push_back(cube + offset);
      break;
    }
  size_t remaining = targets.size() - 1;
  while (!stack.empty() && remaining) {
    const glm::ivec3 at = stack.back();
    stack.pop_back();
    for (const glm::ivec3& offset : n.offsets) {
      const glm::ivec3 next = at + offset;
      if (!occupancy.at(next)) continue;
      if (!seen.insert(occupancy.index(next)).second) continue;
      if (std::find(targets.begin(), targets.end(), occupancy.index(next)) != targets.end())
        --remaining;
      stack.push_back(next);
    }
  }
  return remaining == 0;
}

}  // namespace

bool isSimpleCube(const Occupancy& occupancy, glm::ivec3 cube) {
  const Neighbourhood& n = neighbourhood();
  bool solid[26];
  for (int i = 0; i < 26; ++i) solid[i] = occupancy.at(cube + n.offsets[i]);
  auto components = [&](bool want_solid, bool restrict18, const std::vector<int>* adjacency,
                        bool count_only_face_adjacent) {
    int found = 0;
    bool seen[26] = {};
    int stack[26];
    for (int start = 0; start < 26; ++start) {
      if (seen[start] || solid[start] != want_solid || (restrict18 && !n.in18[start])) continue;
      bool touches_face = false;
      int top = 0;
      stack[top++] = start;
      seen[start] = true;
      while (top) {
        const int at = stack[--top];
        touches_face |= n.face_neighbour[at];
        for (int next : adjacency[at])
          if (!seen[next] && solid[next] == want_solid && (!restrict18 || n.in18[next])) {
            seen[next] = true;
            stack[top++] = next;
          }
      }
      if (!count_only_face_adjacent || touches_face) ++found;
    }
    return found;
  };
  return components(true, false, n.adjacent26, false) == 1 &&
         components(false, true, n.adjacent6, true) == 1;
}

uint64_t repairManifold(Occupancy& occupancy) {
  const glm::ivec3 vertex_dims = occupancy.dims + 1;
  auto vertexIndex = [&](glm::ivec3 v) {
    return int64_t(v.x) + int64_t(vertex_dims.x) * (int64_t(v.y) + int64_t(vertex_dims.y) * v.z);
  };
  auto vertexAt = [&](int64_t index) {
    return glm::ivec3(int(index % vertex_dims.x), int(index / vertex_dims.x % vertex_dims.y),
                      int(index / (int64_t(vertex_dims.x) * vertex_dims.y)));
  };
  std::set<int64_t> pending;
  for (int z = 0; z < vertex_dims.z; ++z)
    for (int y = 0; y < vertex_dims.y; ++y)
      for (int x = 0; x < vertex_dims.x; ++x)
        if (!isManifoldPattern(occupancy.pattern({x, y, z}))) pending.insert(vertexIndex({x, y, z}));
  uint64_t added = 0;
  while (!pending.empty()) {
    const glm::ivec3 vertex = vertexAt(*pending.begin());
    pending.erase(pending.begin());
    const uint8_t pattern = occupancy.pattern(vertex);
    if (isManifoldPattern(pattern)) continue;
    uint8_t allowed = 0;
    for (int corner = 0; corner < 8; ++corner)
      if (occupancy.inside(vertex - 1 + cornerOffset(corner))) allowed |= uint8_t(1u << corner);
    uint8_t mask = topologyPreservingRepairMask(occupancy, vertex, pattern, allowed);
    if (mask == 0) mask = manifoldRepairMask(pattern, allowed);
    if (mask == 0) mask = uint8_t(allowed & ~pattern);  // fill what the grid allows
    for (int corner = 0; corner < 8; ++corner) {
      if (!((mask >> corner) & 1)) continue;
      const glm::ivec3 cube = vertex - 1 + cornerOffset(corner);
      occupancy.solid[occupancy.index(cube)] = 1;
      ++added;
      for (int other = 0; other < 8; ++other) {  // the cube's corners may have changed class
        const glm::ivec3 neighbour = cube + cornerOffset(other);
        if (!isManifoldPattern(occupancy.pattern(neighbour)))
          pending.insert(vertexIndex(neighbour));
      }
    }
  }
  return added;
}

std::string_view correctionName(Correction correction) {
  switch (correction) {
    case Correction::None: return "none";
    case Correction::Thesis: return "thesis";
    case Correction::CentreInside: return "centre-inside";
  }
  return "?";
}

Correction parseCorrection(std::string_view name) {
  for (Correction c : {Correction::None, Correction::Thesis, Correction::CentreInside})
    if (name == correctionName(c)) return c;
  throw Error("unknown correction '" + std::string(name) +
              "' (expected none, thesis or centre-inside)");
}

uint8_t Occupancy::pattern(glm::ivec3 vertex) const {
  uint8_t bits = 0;
  for (int corner = 0; corner < 8; ++corner)
    if (at(vertex - 1 + cornerOffset(corner))) bits |= uint8_t(1u << corner);
  return bits;
}

uint64_t Occupancy::count() const {
  return uint64_t(std::count(solid.begin(), solid.end(), uint8_t(1)));
}

PolycubeSurface extractSurface(const Occupancy& occupancy) {
  PolycubeSurface surface;
  const glm::ivec3 vertex_dims = occupancy.dims + 1;
  auto vertexKey = [&](glm::ivec3 v) {
    return uint64_t(v.x) + uint64_t(vertex_dims.x) * (uint64_t(v.y) + uint64_t(vertex_dims.y) * uint64_t(v.z));
  };
  std::unordered_map<uint64_t, uint32_t> vertex_ids, edge_ids;
  auto vertexId = [&](glm::ivec3 v) {
    auto [it, inserted] = vertex_ids.try_emplace(vertexKey(v), uint32_t(surface.vertices.size()));
    if (inserted) surface.vertices.push_back({v, occupancy.pattern(v)});
    return it->second;
  };
  auto edgeId = [&](glm::ivec3 a, glm::ivec3 b, uint32_t face) {
    const glm::ivec3 start = glm::min(a, b);
    const int axis = a.x != b.x ? 0 : (a.y != b.y ? 1 : 2);
    auto [it, inserted] =
        edge_ids.try_emplace(vertexKey(start) * 3 + uint64_t(axis), uint32_t(surface.edges.size()));
    if (inserted) surface.edges.push_back({start, uint8_t(axis), {face, PolycubeSurface::kNoFace}, 0});
    else {
      PolycubeSurface::Edge& edge = surface.edges[it->second];
      if (edge.faces[1] == PolycubeSurface::kNoFace) edge.faces[1] = face;
      else ++edge.extra_faces;
    }
    return it->second;
  };
  const glm::ivec3 dims = occupancy.dims;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const glm::ivec3 cube(x, y, z);
        if (!occupancy.at(cube)) continue;
        for (int d = 0; d < 6; ++d) {
          const Direction direction = Direction(d);
          const int axis = directionAxis(direction), sign = directionSign(direction);
          if (occupancy.at(cube + unitVector(axis, sign))) continue;
          // Corners CCW seen from outside: (b, c) = (0,0), (1,0), (1,1), (0,1) with b x c = axis
          // for the + face; reversed for the - face.
          const int b = (axis + 1) % 3, c = (axis + 2) % 3;
          glm::ivec3 base = cube;
          if (sign > 0) base[axis] += 1;
          glm::ivec3 corners[4] = {base, base + unitVector(b), base + unitVector(b) + unitVector(c),
                                   base + unitVector(c)};
          if (sign < 0) std::swap(corners[1], corners[3]);
          PolycubeSurface::Face face;
          face.cube = cube;
          face.direction = direction;
          const uint32_t face_id = uint32_t(surface.faces.size());
          for (int k = 0; k < 4; ++k) face.vertices[size_t(k)] = vertexId(corners[k]);
          for (int k = 0; k < 4; ++k) face.edges[size_t(k)] = edgeId(corners[k], corners[(k + 1) % 4], face_id);
          surface.faces.push_back(face);
        }
      }
  return surface;
}

namespace {

// Per cube, the dominant axis directions of the model's faces there (bit 2 axis + 1 where the
// normal points down that axis), from points of every triangle at most a quarter cube apart.
std::vector<uint8_t> modelFaceDirections(const Mesh& mesh, const Grid& grid,
                                         const Occupancy& shape) {
  std::vector<uint8_t> directions(shape.solid.size(), 0);
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 a = grid.toGrid(glm::dvec3(mesh.positions[t.x]));
    const glm::dvec3 b = grid.toGrid(glm::dvec3(mesh.positions[t.y]));
    const glm::dvec3 c = grid.toGrid(glm::dvec3(mesh.positions[t.z]));
    const glm::dvec3 n = glm::cross(b - a, c - a);
    if (!(glm::length(n) > 0.0)) continue;
    const glm::dvec3 m = glm::abs(n);
    const int axis = m.x >= m.y && m.x >= m.z ? 0 : m.y >= m.z ? 1 : 2;
    const uint8_t bit = uint8_t(1u << (2 * axis + (n[axis] < 0.0 ? 1 : 0)));
    const double longest = std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
    const int steps = std::clamp(int(std::ceil(longest / 0.25)), 1, 1 << 12);
    for (int i = 0; i <= steps; ++i)
      for (int j = 0; i + j <= steps; ++j) {
        const glm::dvec3 q = a + (b - a) * (double(i) / steps) + (c - a) * (double(j) / steps);
        const glm::ivec3 cube(glm::floor(q));
        if (shape.inside(cube)) directions[shape.index(cube)] |= bit;
      }
  }
  return directions;
}

// Whether removing `cube` (solid) leaves every one of its eight corners that is manifold now
// manifold.
bool removalKeepsCornersManifold(Occupancy& occupancy, glm::ivec3 cube) {
  uint8_t& bit = occupancy.solid[occupancy.index(cube)];
  bool before[8];
  for (int corner = 0; corner < 8; ++corner)
    before[corner] = isManifoldPattern(occupancy.pattern(cube + cornerOffset(corner)));
  bit = 0;
  bool keeps = true;
  for (int corner = 0; corner < 8 && keeps; ++corner)
    keeps = !before[corner] || isManifoldPattern(occupancy.pattern(cube + cornerOffset(corner)));
  bit = 1;
  return keeps;
}

}  // namespace

Polycube buildPolycube(const Mesh& mesh, const Grid& grid, const Voxels& voxels,
                       const PolycubeOptions& options) {
  Polycube polycube{grid, Occupancy(grid.dims), {}, {}};
  const VoxelBits& touched = voxels.cubes;
  const VoxelBits& cells = voxels.cells;
  if (touched.dims != grid.dims || cells.dims != grid.dims + 1)
    throw std::logic_error("buildPolycube: voxel dims do not match the grid");

  const Occupancy filled = fillSolid(touched);
  PolycubeStats base;
  base.model_cubes = touched.count();
  base.filled_cubes = filled.count();

  const std::vector<glm::ivec3> model_cubes = touchedCubes(touched);
  std::vector<double> winding_at_cube;  // |w| at the centre of model_cubes[i] (CentreInside)
  if (options.correction == Correction::CentreInside) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<glm::dvec3> centres(model_cubes.size());
    for (size_t i = 0; i < model_cubes.size(); ++i)
      centres[i] = grid.toWorld(glm::dvec3(model_cubes[i]) + 0.5);
    const WindingNumber winding(mesh);
    winding_at_cube = winding.at(centres, options.threads);
    for (double& w : winding_at_cube) w = std::abs(w);
    base.winding_ms = millisecondsSince(start);
  }
  const glm::ivec3 vertex_dims = grid.dims + 1;
  auto countNonManifold = [&](const Occupancy& occupancy) {
    uint64_t count = 0;
    for (int z = 0; z < vertex_dims.z; ++z)
      for (int y = 0; y < vertex_dims.y; ++y)
        for (int x = 0; x < vertex_dims.x; ++x)
          count += !isManifoldPattern(occupancy.pattern({x, y, z}));
    return count;
  };

  // The correction, the manifold repair and the trivial cells' fixes. `guarded` (thin sheets,
  // below): the thinning keeps every cube where the model's faces point both ways along an axis
  // (both sides of a part thinner than a cube) and removes no cube that would make a manifold
  // corner non-manifold.
  auto correct = [&](bool guarded, PolycubeStats& stats) {
    stats = base;
    Occupancy occupancy = filled;
    if (options.correction != Correction::None) {
      std::vector<uint8_t> keep(model_cubes.size(), 1);
      if (options.correction == Correction::Thesis) {
        for (size_t i = 0; i < model_cubes.size(); ++i)
          keep[i] = !thesisRemoves(occupancy, cells, model_cubes[i]);
      } else {
        const std::vector<uint8_t> directions =
            guarded ? modelFaceDirections(mesh, grid, occupancy) : std::vector<uint8_t>{};
        auto twoSided = [&](glm::ivec3 cube) {
          const uint8_t bits = directions[occupancy.index(cube)];
          return (bits & (bits >> 1) & 0x15) != 0;
        };
        for (size_t i = 0; i < model_cubes.size(); ++i) {
          const double inside = winding_at_cube[i];
          if (inside >= options.inside_above || (guarded && twoSided(model_cubes[i])))
            keep[i] = 1;
          else if (inside <= options.outside_below)
            keep[i] = 0;
          else
            keep[i] = !thesisRemoves(occupancy, cells, model_cubes[i]);
        }
        if (options.preserve_topology) {
          // Homotopic thinning: most-outside cubes first, repeated while any goes.
          std::vector<size_t> order;
          for (size_t i = 0; i < model_cubes.size(); ++i)
            if (!keep[i]) order.push_back(i);
          std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
            return winding_at_cube[a] < winding_at_cube[b];
          });
          auto removable = [&](glm::ivec3 cube) {
            return !guarded || removalKeepsCornersManifold(occupancy, cube);
          };
          // Then cut handles the conservative shell made where the model's parts come within a
          // cube of each other: a wanted removal that raises the Euler characteristic by one
          // without splitting the polycube; and thin again after each cut.
          for (bool changed = true; changed;) {
            changed = false;
            for (bool removed_any = true; removed_any;) {
              removed_any = false;
              for (size_t& i : order) {
                if (i == SIZE_MAX || !isSimpleCube(occupancy, model_cubes[i]) ||
                    !removable(model_cubes[i]))
                  continue;
                occupancy.solid[occupancy.index(model_cubes[i])] = 0;
                ++stats.removed_by_correction;
                removed_any = true;
                i = SIZE_MAX;
              }
            }
            for (size_t& i : order) {
              if (i == SIZE_MAX) continue;
              const glm::ivec3 cube = model_cubes[i];
              if (eulerChangeOnRemoval(occupancy, cube) != 1 || !removable(cube)) continue;
              occupancy.solid[occupancy.index(cube)] = 0;
              if (!neighboursStayConnected(occupancy, cube)) {
                occupancy.solid[occupancy.index(cube)] = 1;
                continue;
              }
              ++stats.removed_by_correction;
              ++stats.handles_cut;
              i = SIZE_MAX;
              changed = true;
              break;
            }
          }
          std::fill(keep.begin(), keep.end(), 1);  // already applied
        }
      }
      for (size_t i = 0; i < model_cubes.size(); ++i)
        if (!keep[i]) {
          occupancy.solid[occupancy.index(model_cubes[i])] = 0;
          ++stats.removed_by_correction;
        }
    }
    stats.nonmanifold_before_repair = countNonManifold(occupancy);
    if (options.manifold_repair) stats.added_by_repair = repairManifold(occupancy);
    if (!winding_at_cube.empty()) {
      for (int round = 0; round < options.trivial_cell_rounds; ++round) {
        const uint64_t fixes = fixTrivialModelCells(occupancy, cells, model_cubes, winding_at_cube,
                                                    options.preserve_topology);
        if (fixes == 0) break;
        stats.trivial_cell_fixes += fixes;
        if (options.manifold_repair) stats.added_by_repair += repairManifold(occupancy);
      }
    }
    stats.nonmanifold_vertices =
        options.manifold_repair ? countNonManifold(occupancy) : stats.nonmanifold_before_repair;
    return occupancy;
  };
  PolycubeStats& stats = polycube.stats;
  Occupancy occupancy = correct(false, stats);
  PolycubeSurface surface = extractSurface(occupancy);
  // Thin sheets: on a part thinner than a cube that runs slanted through the grid the thinning
  // leaves a staircase of cubes meeting at edges, and the manifold repair's additions there join
  // it into a lace (a plate a third of a cube thick, tilted 20 and 10 degrees, at 32 cubes, with
  // relax, walnut, 2*10^5 samples: Euler characteristic -28, anisotropy mean 6.46, seam ratio
  // 1.77). Where the result has fewer handles than the conservative shell repaired alone, the
  // correction runs again guarded (the plate: 2, 1.35, 1.17). No shared mesh meets the test at 16
  // to 128 cubes, so their polycubes are as they were.
  if (options.correction == Correction::CentreInside && options.manifold_repair &&
      options.guard_thin_sheets) {
    const int64_t corrected = surface.eulerCharacteristic();
    if (corrected < 2) {
      Occupancy shell = filled;
      repairManifold(shell);
      if (corrected < extractSurface(shell).eulerCharacteristic()) {
        PolycubeStats guarded_stats;
        Occupancy guarded = correct(true, guarded_stats);
        PolycubeSurface guarded_surface = extractSurface(guarded);
        if (guarded_surface.eulerCharacteristic() > corrected) {
          occupancy = std::move(guarded);
          surface = std::move(guarded_surface);
          stats = guarded_stats;
          stats.guarded_correction = true;
        }
      }
    }
  }
  stats.cubes = occupancy.count();

  polycube.surface = std::move(surface);
  for (const PolycubeSurface::Vertex& vertex : polycube.surface.vertices) {
    ++stats.config_histogram[size_t(cellConfig(vertex.pattern).cell_class)];
    if (!cells.test(vertex.lattice.x, vertex.lattice.y, vertex.lattice.z)) ++stats.unmapped_surface_vertices;
  }
  for (int z = 0; z < vertex_dims.z; ++z)
    for (int y = 0; y < vertex_dims.y; ++y)
      for (int x = 0; x < vertex_dims.x; ++x)
        if (cells.test(x, y, z)) {
          ++stats.model_cells;
          stats.model_cells_trivial += isTrivialPattern(occupancy.pattern({x, y, z}));
        }

  // Area per dual cell, on the same snapped triangles the voxelization saw.
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  double total_area = 0.0, trivial_area = 0.0;
  const double half = 0.5, scale = 1.0 / double(kFixedPointScale);
  for (const glm::uvec3& tri : snapped.triangles) {
    const glm::dvec3 a = glm::dvec3(snapped.vertices[tri.x]) * scale + half;
    const glm::dvec3 b = glm::dvec3(snapped.vertices[tri.y]) * scale + half;
    const glm::dvec3 c = glm::dvec3(snapped.vertices[tri.z]) * scale + half;
    forEachVoxelPiece(a, b, c, [&](glm::ivec3 cell, double area) {
      total_area += area;
      if (isTrivialPattern(occupancy.pattern(cell))) trivial_area += area;
    });
  }
  stats.model_area_in_trivial_cells = total_area > 0.0 ? trivial_area / total_area : 0.0;
  polycube.occupancy = std::move(occupancy);
  return polycube;
}

uint64_t polycubeMemoryEstimate(const Grid& grid) {
  const uint64_t cubes = grid.cubeCount();
  const glm::u64vec3 v = glm::u64vec3(grid.dims + 1);
  const uint64_t vertices = v.x * v.y * v.z;
  // bits for both lattices, occupancy up to four times during correction (the filled shell, the
  // corrected result and, guarding a thin sheet, the repaired shell and the guarded result) with
  // the model's face directions, fill flags + queue, and the surface (bounded by a few faces per
  // cube near the surface: estimate by cubes / 4).
  return (cubes + vertices) / 8 + 5 * cubes + 4 * cubes + (cubes / 4) * 64;
}

void writePolycubeObj(const Polycube& polycube, const std::string& path) {
  writeFileAtomically(path, [&](std::ostream& out) {
    out << "# polytile polycube: " << polycube.surface.faces.size() << " faces\n";
    out << std::setprecision(9);
    for (const PolycubeSurface::Vertex& vertex : polycube.surface.vertices) {
      const glm::dvec3 p = polycube.grid.toWorld(glm::dvec3(vertex.lattice));
      out << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
    }
    for (const PolycubeSurface::Face& face : polycube.surface.faces)
      out << "f " << face.vertices[0] + 1 << ' ' << face.vertices[1] + 1 << ' '
          << face.vertices[2] + 1 << ' ' << face.vertices[3] + 1 << '\n';
  });
}

}  // namespace polytile
