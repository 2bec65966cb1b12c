#pragma once
// Wang tiles on the polycube (DESIGN §3): every polycube edge gets one diamond sample, placed
// once in the plane unfolded across the edge, so the two faces beside it see the same texture
// there; each face's four (sample, orientation) slots form its tile key.
#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "polycube/polycube.h"
#include "wang/tile_synthesis.h"

namespace polytile {

// A face's 2D frame: tile +x along u, tile +y along v, u x v = n (outward). Side faces (normal
// perpendicular to the up axis) have v = up so oriented textures stand upright; top and
// bottom faces use one fixed frame.
struct FaceFrame {
  glm::ivec3 u{1, 0, 0}, v{0, 1, 0}, n{0, 0, 1};
};
FaceFrame faceFrame(Direction direction, int up_axis);

// Quarter turns k such that, with `to` unfolded across their shared edge into the plane of
// `from`, to's frame is from's frame rotated counter-clockwise by k. Both frames must belong to
// faces sharing an edge along `edge_axis`.
int unfoldRotation(const FaceFrame& from, const FaceFrame& to, int edge_axis);

// Which tile side (0 bottom, 1 right, 2 top, 3 left) each of the face's edges lies on.
std::array<uint8_t, 4> faceEdgeSides(const PolycubeSurface& surface, uint32_t face,
                                     const FaceFrame& frame);

struct EdgeColouringOptions {
  int pool_size = 4;         // samples in the pool (--samples)
  int samples_per_axis = 2;  // drawn from the pool for each edge axis group (--samples-per-axis)
  int up_axis = 1;           // 0 x, 1 y, 2 z (--up)
  uint64_t seed = 1;
  // Ablation: every face gets four independent random (sample, orientation) slots, so tiles
  // do not match across edges. Only for measuring seams.
  bool naive = false;
};

struct EdgeColouring {
  std::array<std::vector<uint8_t>, 3> axis_samples;  // pool indices allowed per edge axis
  std::vector<uint8_t> edge_sample;                  // per surface edge
  std::vector<TileKey> face_keys;                    // per surface face, in the face's frame
  std::vector<FaceFrame> face_frames;
};

// Throws polytile::Error for pool_size outside [1, 255], samples_per_axis outside
// [1, pool_size] or up_axis outside [0, 2]. Precondition: a manifold surface (two faces an
// edge). Deterministic for a seed.
EdgeColouring colourEdges(const PolycubeSurface& surface, const EdgeColouringOptions& options);

// The key seen after rotating a tile's content counter-clockwise by `quarter_turns`.
TileKey rotateKey(const TileKey& key, int quarter_turns);

// Distinct tiles: every face key made canonical over its four rotations.
struct TileAssignment {
  std::vector<TileKey> tiles;          // canonical keys, sorted: the stored tiles
  std::vector<uint32_t> face_tile;     // per face: index into tiles
  std::vector<uint8_t> face_rotation;  // per face: r with tiles[face_tile] == rotateKey(face key, r)
};
TileAssignment assignTiles(const std::vector<TileKey>& face_keys);

}  // namespace polytile
