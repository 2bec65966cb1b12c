#include "wang/edge_colouring.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "core/error.h"

namespace polytile {

namespace {

glm::ivec3 cross(glm::ivec3 a, glm::ivec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// splitmix64: a portable, seedable stream (std distributions differ between libraries).
uint64_t mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
// Uniform in [0, n), from a hash of (seed, purpose, index): independent of visiting order.
uint32_t pick(uint64_t seed, uint64_t purpose, uint64_t index, uint32_t n) {
  const uint64_t h = mix(mix(mix(seed) ^ purpose) ^ index);
  return uint32_t((h >> 11) % n);
}

constexpr uint64_t kAxisPool = 1, kEdgeSample = 2, kNaiveSample = 3, kNaiveOrientation = 4;

}  // namespace

FaceFrame faceFrame(Direction direction, int up_axis) {
  const int axis = directionAxis(direction);
  FaceFrame frame;
  frame.n = glm::ivec3(0);
  frame.n[axis] = directionSign(direction);
  glm::ivec3 up(0);
  up[up_axis] = 1;
  if (axis != up_axis) {
    frame.v = up;
    frame.u = cross(frame.v, frame.n);
  } else {
    // Top and bottom: u along the axis after up (x for y-up), v completes the frame.
    frame.u = glm::ivec3(0);
    frame.u[(up_axis + 1) % 3] = 1;
    frame.v = cross(frame.n, frame.u);
  }
  return frame;
}

int unfoldRotation(const FaceFrame& from, const FaceFrame& to, int edge_axis) {
  glm::ivec3 a(0);
  a[edge_axis] = 1;
  // Rotation about the edge that takes to.n onto from.n: identity for coplanar faces, else a
  // quarter turn one way or the other.
  auto rotate = [&](glm::ivec3 d) {
    if (to.n == from.n) return d;
    const glm::ivec3 turned = cross(a, d) + a * (a.x * d.x + a.y * d.y + a.z * d.z);
    if (cross(a, to.n) == from.n) return turned;
    return -cross(a, d) + a * (a.x * d.x + a.y * d.y + a.z * d.z);
  };
  const glm::ivec3 u = rotate(to.u);
  if (u == from.u) return 0;
  if (u == from.v) return 1;
  if (u == -from.u) return 2;
  return 3;
}

std::array<uint8_t, 4> faceEdgeSides(const PolycubeSurface& surface, uint32_t face,
                                     const FaceFrame& frame) {
  const PolycubeSurface::Face& f = surface.faces[face];
  glm::ivec3 twice_centre(0);
  for (uint32_t vertex : f.vertices) twice_centre += surface.vertices[vertex].lattice;
  // In quarter units: centre * 4 = sum of the four corners; edge midpoint * 4 = 2 (a + b).
  std::array<uint8_t, 4> sides{};
  for (int k = 0; k < 4; ++k) {
    const glm::ivec3 a = surface.vertices[f.vertices[size_t(k)]].lattice;
    const glm::ivec3 b = surface.vertices[f.vertices[size_t((k + 1) % 4)]].lattice;
    const glm::ivec3 d = 2 * (a + b) - twice_centre;
    const int du = d.x * frame.u.x + d.y * frame.u.y + d.z * frame.u.z;
    const int dv = d.x * frame.v.x + d.y * frame.v.y + d.z * frame.v.z;
    sides[size_t(k)] = uint8_t(du > 0 ? 1 : du < 0 ? 3 : dv > 0 ? 2 : 0);
  }
  return sides;
}

EdgeColouring colourEdges(const PolycubeSurface& surface, const EdgeColouringOptions& options) {
  if (options.pool_size < 1 || options.pool_size > 255)
    throw Error("--samples " + std::to_string(options.pool_size) + " is outside [1, 255]");
  if (options.samples_per_axis < 1 || options.samples_per_axis > options.pool_size)
    throw Error("--samples-per-axis " + std::to_string(options.samples_per_axis) +
                " must be between 1 and --samples (" + std::to_string(options.pool_size) + ")");
  if (options.up_axis < 0 || options.up_axis > 2) throw Error("the up axis must be x, y or z");

  EdgeColouring colouring;
  // Each axis group draws samples_per_axis distinct pool samples (a seeded partial shuffle).
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<uint8_t> pool(size_t(options.pool_size));
    std::iota(pool.begin(), pool.end(), uint8_t(0));
    for (int i = 0; i < options.samples_per_axis; ++i) {
      const uint32_t j = uint32_t(i) + pick(options.seed, kAxisPool, uint64_t(axis) * 256 + uint64_t(i),
                                            uint32_t(options.pool_size - i));
      std::swap(pool[size_t(i)], pool[j]);
    }
    pool.resize(size_t(options.samples_per_axis));
    colouring.axis_samples[size_t(axis)] = pool;
  }

  const size_t face_count = surface.faces.size();
  colouring.face_frames.resize(face_count);
  colouring.face_keys.resize(face_count);
  std::vector<std::array<uint8_t, 4>> sides(face_count);
  for (uint32_t f = 0; f < face_count; ++f) {
    colouring.face_frames[f] = faceFrame(surface.faces[f].direction, options.up_axis);
    sides[f] = faceEdgeSides(surface, f, colouring.face_frames[f]);
  }

  if (options.naive) {
    for (uint32_t f = 0; f < face_count; ++f)
      for (int s = 0; s < 4; ++s) {
        TileSlot& slot = colouring.face_keys[f].sides[size_t(s)];
        slot.sample = uint8_t(pick(options.seed, kNaiveSample, uint64_t(f) * 4 + uint64_t(s),
                                   uint32_t(options.pool_size)));
        slot.orientation =
            uint8_t(pick(options.seed, kNaiveOrientation, uint64_t(f) * 4 + uint64_t(s), 4));
      }
    return colouring;
  }

  colouring.edge_sample.resize(surface.edges.size());
  for (uint32_t e = 0; e < surface.edges.size(); ++e) {
    const PolycubeSurface::Edge& edge = surface.edges[e];
    const std::vector<uint8_t>& group = colouring.axis_samples[edge.axis];
    const uint8_t sample = group[pick(options.seed, kEdgeSample, e, uint32_t(group.size()))];
    colouring.edge_sample[e] = sample;
    // The sample stands upright (orientation 0) in the frame of a side face when the edge has
    // one, else in the first face's frame; the other face sees it turned by the unfolding.
    uint32_t reference = edge.faces[0], other = edge.faces[1];
    auto isSideFace = [&](uint32_t f) { return directionAxis(surface.faces[f].direction) != options.up_axis; };
    if (!isSideFace(reference) && isSideFace(other)) std::swap(reference, other);
    const int k = unfoldRotation(colouring.face_frames[reference], colouring.face_frames[other], edge.axis);
    auto place = [&](uint32_t f, int orientation) {
      const auto& f_edges = surface.faces[f].edges;
      const int slot = int(std::find(f_edges.begin(), f_edges.end(), e) - f_edges.begin());
      colouring.face_keys[f].sides[sides[f][size_t(slot)]] = {sample, uint8_t(orientation)};
    };
    place(reference, 0);
    place(other, (4 - k) % 4);
  }
  return colouring;
}

TileKey rotateKey(const TileKey& key, int quarter_turns) {
  const int turns = ((quarter_turns % 4) + 4) % 4;
  TileKey rotated;
  for (int s = 0; s < 4; ++s) {
    const TileSlot& slot = key.sides[size_t(s)];
    rotated.sides[size_t((s + turns) % 4)] = {slot.sample, uint8_t((slot.orientation + turns) % 4)};
  }
  return rotated;
}

TileAssignment assignTiles(const std::vector<TileKey>& face_keys) {
  TileAssignment assignment;
  std::vector<TileKey> canonical(face_keys.size());
  std::vector<uint8_t> rotation(face_keys.size());
  for (size_t f = 0; f < face_keys.size(); ++f) {
    canonical[f] = face_keys[f];
    for (int r = 1; r < 4; ++r) {
      const TileKey candidate = rotateKey(face_keys[f], r);
      if (candidate < canonical[f]) {
        canonical[f] = candidate;
        rotation[f] = uint8_t(r);
      }
    }
  }
  assignment.tiles = canonical;
  std::sort(assignment.tiles.begin(), assignment.tiles.end());
  assignment.tiles.erase(std::unique(assignment.tiles.begin(), assignment.tiles.end()),
                         assignment.tiles.end());
  assignment.face_tile.resize(face_keys.size());
  for (size_t f = 0; f < face_keys.size(); ++f)
    assignment.face_tile[f] = uint32_t(
        std::lower_bound(assignment.tiles.begin(), assignment.tiles.end(), canonical[f]) -
        assignment.tiles.begin());
  assignment.face_rotation = rotation;
  return assignment;
}

}  // namespace polytile
