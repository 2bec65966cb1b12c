// Wang tiles on the polycube: across every polycube edge (flat, convex, concave) the two
// faces' tiles, each read in its own frame through its rotation, show the edge's diamond, and
// their gutters hold what the neighbour shows — at every mip level that has a gutter.
#include <gtest/gtest.h>

#include "core/grid.h"
#include "io/image_io.h"
#include "polycube/polycube.h"
#include "support/test_support.h"
#include "voxelize/voxelize.h"
#include "wang/tile_set.h"

namespace polytile {
namespace {

int dot(glm::ivec3 a, glm::ivec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// A face's square in doubled texel units of mip level `level`: tile coordinates (i, j) of a
// texel centre are ((2i + 1) / 2, (2j + 1) / 2); positions are kept doubled to stay integer.
struct FaceGeometry {
  glm::ivec3 origin2;  // 2 * T_l * (corner with the smallest u and v)
  glm::ivec3 centre2;  // 2 * T_l * face centre
  FaceFrame frame;
};

FaceGeometry faceGeometry(const PolycubeSurface& surface, const TileSet& set, uint32_t face, int level) {
  const int t = set.tile_size >> level;
  FaceGeometry geometry;
  geometry.frame = set.colouring.face_frames[face];
  glm::ivec3 sum(0), best(0);
  int best_score = INT32_MAX;
  for (uint32_t vertex : surface.faces[face].vertices) {
    const glm::ivec3 p = surface.vertices[vertex].lattice;
    sum += p;
    const int score = dot(p, geometry.frame.u) + dot(p, geometry.frame.v);
    if (score < best_score) best_score = score, best = p;
  }
  geometry.origin2 = 2 * t * best;
  geometry.centre2 = t * sum / 2;
  return geometry;
}

glm::ivec3 worldOf(const FaceGeometry& g, glm::ivec2 texel) {
  return g.origin2 + (2 * texel.x + 1) * g.frame.u + (2 * texel.y + 1) * g.frame.v;
}
glm::ivec2 texelOf(const FaceGeometry& g, glm::ivec3 world2) {
  const glm::ivec3 d = world2 - g.origin2;
  return {(dot(d, g.frame.u) - 1) / 2, (dot(d, g.frame.v) - 1) / 2};
}

// Tile coordinates of the texel at distance `depth` from side `side` (0 = the row just inside,
// -1 the first row beyond it), `along` texels along the side.
glm::ivec2 stripTexel(int side, int along, int depth, int t) {
  switch (side) {
    case 0: return {along, depth};
    case 1: return {t - 1 - depth, along};
    case 2: return {along, t - 1 - depth};
    default: return {depth, along};
  }
}

// Folds a point lying beyond face f across the edge onto face g: same distance from the edge,
// now inside g.
glm::ivec3 foldAcross(glm::ivec3 p2, const FaceGeometry& f, const FaceGeometry& g,
                      glm::ivec3 edge_mid2) {
  const glm::ivec3 out_f = glm::sign(edge_mid2 - f.centre2);  // f's outward direction at the edge
  const glm::ivec3 in_g = glm::sign(g.centre2 - edge_mid2);   // g's inward direction
  const int beyond = dot(p2 - edge_mid2, out_f);
  return p2 - beyond * out_f + beyond * in_g;
}

struct EdgeReport {
  size_t edges = 0;
  size_t diamond_mismatches = 0;  // edges whose rows do not show the edge's diamond
  size_t gutter_mismatches = 0;   // edges whose gutter disagrees with the neighbour, any level
};

EdgeReport checkEdges(const PolycubeSurface& surface, const TileSet& set) {
  EdgeReport report;
  const int t0 = set.tile_size, g0 = set.gutter;
  for (uint32_t e = 0; e < surface.edges.size(); ++e) {
    const PolycubeSurface::Edge& edge = surface.edges[e];
    ++report.edges;
    const uint32_t f = edge.faces[0], g = edge.faces[1];
    const auto sides = faceEdgeSides(surface, f, set.colouring.face_frames[f]);
    const auto& f_edges = surface.faces[f].edges;
    const int side = sides[size_t(std::find(f_edges.begin(), f_edges.end(), e) - f_edges.begin())];
    const TileKey& key = set.colouring.face_keys[f];
    bool diamond_ok = true, gutter_ok = true;
    for (int level = 0; level < set.mipLevels(); ++level) {
      const int t = t0 >> level, gutter = g0 >> level;
      const FaceGeometry fg = faceGeometry(surface, set, f, level), gg = faceGeometry(surface, set, g, level);
      glm::ivec3 edge_mid2 = surface.vertices[surface.faces[f].vertices[0]].lattice * 0;
      for (int k = 0; k < 4; ++k)
        if (surface.faces[f].edges[size_t(k)] == e)
          edge_mid2 = t * (surface.vertices[surface.faces[f].vertices[size_t(k)]].lattice +
                           surface.vertices[surface.faces[f].vertices[size_t((k + 1) % 4)]].lattice);
      for (int along = gutter; along < t - gutter; ++along) {
        for (int depth = -gutter; depth < gutter; ++depth) {
          const glm::ivec2 in_f = stripTexel(side, along, depth, t);
          const glm::u8vec4 f_texel = faceTexel(set, f, level, in_f.x, in_f.y);
          if (level == 0) {
            // f's rows show the edge's diamond, as does g's row across the edge.
            const glm::u8vec4 diamond = diamondTexel(set.samples, key, side, in_f.x, in_f.y, t0, g0);
            if (depth >= 0 && f_texel != diamond) diamond_ok = false;
            if (depth == -1) {
              const glm::ivec2 in_g = texelOf(gg, foldAcross(worldOf(fg, in_f), fg, gg, edge_mid2));
              if (faceTexel(set, g, 0, in_g.x, in_g.y) != diamond) diamond_ok = false;
            }
          }
          if (depth < 0) {
            // f's gutter holds what g shows there.
            const glm::ivec2 in_g = texelOf(gg, foldAcross(worldOf(fg, in_f), fg, gg, edge_mid2));
            if (f_texel != faceTexel(set, g, level, in_g.x, in_g.y)) gutter_ok = false;
          }
        }
      }
    }
    report.diamond_mismatches += !diamond_ok;
    report.gutter_mismatches += !gutter_ok;
  }
  return report;
}

Polycube polycubeOf(const Mesh& mesh, int resolution) {
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
  return buildPolycube(mesh, grid, voxelizeReference(snapToLattice(mesh, grid), grid));
}

TileSetOptions tileOptions(int tile_size, uint64_t seed = 7) {
  TileSetOptions options;
  options.tile_size = tile_size;
  options.gutter = 8;
  options.colouring.seed = seed;
  return options;
}

const Image& brick() {
  static const Image kBrick = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  return kBrick;
}

class SharedMeshWang : public ::testing::TestWithParam<std::string> {};

TEST_P(SharedMeshWang, EveryEdgeShowsItsDiamondAndGuttersMatch) {
  const Mesh mesh = test::loadSharedMesh(GetParam());
  const Polycube polycube = polycubeOf(mesh, 32);
  // Tile sizes need not be powers of two: alternate 32 and 48.
  const int tile_size = GetParam().size() % 2 ? 48 : 32;
  const TileSet set = buildTileSet(polycube.surface, brick(), tileOptions(tile_size));
  const EdgeReport report = checkEdges(polycube.surface, set);
  EXPECT_EQ(report.edges, polycube.surface.edges.size());
  EXPECT_EQ(report.diamond_mismatches, 0u) << GetParam();
  EXPECT_EQ(report.gutter_mismatches, 0u) << GetParam();
  // Stored tiles are the canonical keys; each face reads its key through its rotation.
  for (size_t f = 0; f < set.faces.size(); ++f)
    ASSERT_EQ(rotateKey(set.colouring.face_keys[f], set.faces[f].rotation), set.keys[set.faces[f].tile]);
}

INSTANTIATE_TEST_SUITE_P(AllMeshes, SharedMeshWang, ::testing::ValuesIn(test::sharedMeshNames()),
                         [](const auto& param_info) { return param_info.param; });

TEST(WangTiles, NaiveAblationFailsTheCheck) {
  const Polycube polycube = polycubeOf(test::loadSharedMesh("bunny"), 32);
  TileSetOptions options = tileOptions(32);
  options.colouring.naive = true;
  const TileSet set = buildTileSet(polycube.surface, brick(), options);
  const EdgeReport report = checkEdges(polycube.surface, set);
  EXPECT_GT(report.diamond_mismatches, report.edges * 9 / 10);
  EXPECT_GT(report.gutter_mismatches, report.edges * 9 / 10);
}

TEST(WangTiles, SideFacesKeepSamplesUpright) {
  const Polycube polycube = polycubeOf(test::loadSharedMesh("spot_low_resolution"), 32);
  for (int up = 0; up < 3; ++up) {
    EdgeColouringOptions options;
    options.up_axis = up;
    const EdgeColouring colouring = colourEdges(polycube.surface, options);
    size_t upright_checked = 0;
    for (const PolycubeSurface::Edge& edge : polycube.surface.edges) {
      const uint32_t f = edge.faces[0], g = edge.faces[1];
      const bool f_side = directionAxis(polycube.surface.faces[f].direction) != up;
      const bool g_side = directionAxis(polycube.surface.faces[g].direction) != up;
      for (uint32_t face : {f, g}) {
        const bool side_face = face == f ? f_side : g_side;
        if (!side_face) continue;
        const auto sides = faceEdgeSides(polycube.surface, face, colouring.face_frames[face]);
        const auto& edges = polycube.surface.faces[face].edges;
        for (int k = 0; k < 4; ++k)
          if (&polycube.surface.edges[edges[size_t(k)]] == &edge) {
            EXPECT_EQ(colouring.face_keys[face].sides[sides[size_t(k)]].orientation, 0);
            ++upright_checked;
          }
      }
    }
    EXPECT_GT(upright_checked, 100u);
  }
}

TEST(WangTiles, EdgesDrawFromTheirAxisGroup) {
  const Polycube polycube = polycubeOf(test::loadSharedMesh("torus"), 32);
  EdgeColouringOptions options;
  options.pool_size = 6;
  options.samples_per_axis = 2;
  const EdgeColouring colouring = colourEdges(polycube.surface, options);
  for (int axis = 0; axis < 3; ++axis) EXPECT_EQ(colouring.axis_samples[size_t(axis)].size(), 2u);
  for (size_t e = 0; e < polycube.surface.edges.size(); ++e) {
    const auto& group = colouring.axis_samples[polycube.surface.edges[e].axis];
    EXPECT_NE(std::find(group.begin(), group.end(), colouring.edge_sample[e]), group.end());
  }
}

TEST(WangTiles, DeterministicForASeedWhateverTheThreadCount) {
  const Polycube polycube = polycubeOf(test::loadSharedMesh("spot_low_resolution"), 24);
  TileSetOptions one = tileOptions(32, 11), two = tileOptions(32, 11), other = tileOptions(32, 12);
  one.synthesis.threads = 1;
  two.synthesis.threads = 2;
  const TileSet a = buildTileSet(polycube.surface, brick(), one);
  const TileSet b = buildTileSet(polycube.surface, brick(), two);
  const TileSet c = buildTileSet(polycube.surface, brick(), other);
  ASSERT_EQ(a.tiles.size(), b.tiles.size());
  for (size_t t = 0; t < a.tiles.size(); ++t) EXPECT_EQ(a.tiles[t].mips, b.tiles[t].mips);
  bool differs = a.tiles.size() != c.tiles.size();
  for (size_t t = 0; !differs && t < a.tiles.size(); ++t) differs = a.tiles[t].mips != c.tiles[t].mips;
  EXPECT_TRUE(differs);
}

TEST(WangTiles, RotatingAKeyFourTimesIsTheIdentity) {
  TileKey key;
  key.sides = {TileSlot{1, 0}, TileSlot{2, 3}, TileSlot{0, 1}, TileSlot{3, 2}};
  EXPECT_EQ(rotateKey(key, 4), key);
  EXPECT_EQ(rotateKey(rotateKey(key, 1), 3), key);
  EXPECT_EQ(rotateKey(key, 1).sides[1], (TileSlot{1, 1}));
}

TEST(WangTiles, ArraysSplitAtTheLayerLimit) {
  const Polycube polycube = polycubeOf(test::loadSharedMesh("sphere"), 16);
  TileSetOptions options = tileOptions(32);
  options.max_layers_per_array = 7;
  const TileSet set = buildTileSet(polycube.surface, brick(), options);
  ASSERT_GT(set.tiles.size(), 7u);
  EXPECT_EQ(set.arrayCount(), (set.tiles.size() + 6) / 7);
  for (uint32_t t = 0; t < set.tiles.size(); ++t) {
    EXPECT_LT(set.layerOf(t), 7u);
    EXPECT_EQ(set.arrayOf(t) * 7 + set.layerOf(t), t);
  }
}

}  // namespace
}  // namespace polytile
