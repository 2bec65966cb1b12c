#include "mapping/polycell_map.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>

#include "core/error.h"
#include "mapping/cell_projection.h"
#include "voxelize/voxelize.h"
#include "wang/edge_colouring.h"

namespace polytile {

uint32_t polycellFaceletMask(uint8_t pattern) {
  uint32_t mask = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const int lower = axis == 0 ? 1 : 0, higher = axis == 2 ? 1 : 2;
    for (int quadrant = 0; quadrant < 4; ++quadrant) {
      const int low = ((quadrant & 1) << lower) | (((quadrant >> 1) & 1) << higher);
      const int high = low | (1 << axis);
      if (((pattern >> low) & 1) != ((pattern >> high) & 1)) mask |= 1u << (4 * axis + quadrant);
    }
  }
  return mask;
}

uint32_t polycellConfigWord(uint8_t pattern) {
  const CellConfig& config = cellConfig(pattern);
  uint32_t word = uint32_t(config.cell_class) & gpu::kPolytileConfigClassMask;
  if (config.complement) word |= 1u << gpu::kPolytileConfigComplementBit;
  const glm::mat<3, 3, int>& m = cubeSymmetries()[config.symmetry].matrix;
  for (int column = 0; column < 3; ++column)
    for (int row = 0; row < 3; ++row) {
      if (m[column][row] == 0) continue;
      const uint32_t code = uint32_t(row) | (m[column][row] < 0 ? 4u : 0u);
      word |= code << (gpu::kPolytileConfigSymmetryShift + 3 * uint32_t(column));
    }
  word |= polycellFaceletMask(pattern) << gpu::kPolytileConfigFaceletShift;
  return word;
}

namespace {

constexpr uint32_t kBrickVolume = gpu::kPolytileBrickSize * gpu::kPolytileBrickSize * gpu::kPolytileBrickSize;

// Class priority of a rectangular cell's partner (thesis 4.2: 4b, 4a, 3, 5), then the rest.
int partnerRank(CellClass cell_class) {
  switch (cell_class) {
    case CellClass::Flat4b: return 0;
    case CellClass::Edge4a: return 1;
    case CellClass::Corner3: return 2;
    case CellClass::L5: return 3;
    case CellClass::Tripod6a: return 4;
    case CellClass::Stair6b: return 5;
    default: return -1;
  }
}

bool hasProjection(uint8_t pattern) { return partnerRank(cellConfig(pattern).cell_class) >= 0; }

constexpr glm::ivec3 kFaceSteps[6] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};

// The solid octant of the facelet `bit` (4 * axis + quadrant) of a pattern, and its direction
// (2 axis + 1 where the solid cube is on the + side, which faces -axis).
struct Facelet {
  int axis, solid, direction;
};
Facelet faceletOf(uint8_t pattern, int bit) {
  const int axis = bit / 4, quadrant = bit % 4;
  const int lower = axis == 0 ? 1 : 0, higher = axis == 2 ? 1 : 2;
  const int low = ((quadrant & 1) << lower) | (((quadrant >> 1) & 1) << higher);
  const int solid = ((pattern >> low) & 1) ? low : low | (1 << axis);
  return {axis, solid, 2 * axis + ((solid >> axis) & 1)};
}

struct Record {
  uint32_t kind = gpu::kPolytileKindDirect;
  glm::ivec3 target{0};
  int merge_axis = 0;
  bool merge_positive = false;
};

}  // namespace

uint32_t faceletTileWord(uint32_t tile, int rotation, Direction direction, int up_axis) {
  if (tile > gpu::kPolytileTileMask)
    throw Error("polycell tables: tile " + std::to_string(tile) + " exceeds the " +
                std::to_string(gpu::kPolytileTileMask + 1) + " a facelet word can index");
  // Rows of the centred stored tile coordinates as signed axes: the face's (u, v), each
  // counter-clockwise quarter turn taking (x, y) to (-y, x).
  const FaceFrame frame = faceFrame(direction, up_axis);
  auto row = [](const glm::ivec3& e) {
    const int axis = e.x != 0 ? 0 : e.y != 0 ? 1 : 2;
    return std::pair{axis, e[axis] < 0};
  };
  auto row_u = row(frame.u), row_v = row(frame.v);
  for (int r = 0; r < (rotation & 3); ++r) {
    const auto turned_u = std::pair{row_v.first, !row_v.second};
    row_v = row_u;
    row_u = turned_u;
  }
  const uint32_t code = uint32_t(row_u.first) | (row_u.second ? 4u : 0u) |
                        (uint32_t(row_v.first) << 3) | (row_v.second ? 32u : 0u);
  return tile | (code << gpu::kPolytileTileFrameShift) |
         (uint32_t(rotation & 3) << gpu::kPolytileRotationShift);
}

PolycellTables buildPolycellTables(const PolytileAsset& asset, const Mesh* mesh,
                                   const PolycellTablesOptions& options) {
  const Occupancy& occupancy = asset.occupancy;
  const PolycubeSurface& surface = asset.surface;
  const glm::ivec3 lattice = occupancy.dims + 1;
  auto vertexIndex = [&](glm::ivec3 v) {
    return uint64_t(v.x) + uint64_t(lattice.x) * (uint64_t(v.y) + uint64_t(lattice.y) * uint64_t(v.z));
  };
  auto inLattice = [&](glm::ivec3 v) {
    return glm::all(glm::greaterThanEqual(v, glm::ivec3(0))) && glm::all(glm::lessThan(v, lattice));
  };

  // Surface face of (cube, direction).
  std::unordered_map<uint64_t, uint32_t> face_of;
  face_of.reserve(surface.faces.size() * 2);
  auto faceKey = [&](glm::ivec3 cube, int direction) {
    return occupancy.index(cube) * 6 + uint64_t(direction);
  };
  for (uint32_t f = 0; f < surface.faces.size(); ++f)
    face_of.emplace(faceKey(surface.faces[f].cube, int(surface.faces[f].direction)), f);

  // Records: surface cells first (in surface vertex order), then fallbacks.
  std::vector<glm::ivec3> record_cells;
  std::vector<Record> records;
  std::unordered_map<uint64_t, uint32_t> record_of;
  for (const PolycubeSurface::Vertex& vertex : surface.vertices) {
    if (!hasProjection(vertex.pattern)) continue;
    record_of.emplace(vertexIndex(vertex.lattice), uint32_t(records.size()));
    record_cells.push_back(vertex.lattice);
    records.push_back({gpu::kPolytileKindDirect, vertex.lattice, 0, false});
  }
  PolycellTableStats stats;
  stats.direct_cells = records.size();

  if (mesh != nullptr) {
    // Grown by twice the snapping error, so every point of the unsnapped mesh (and of its
    // interpolation in float on a GPU) finds a record in the cell it lies in.
    constexpr int64_t kCellMargin = 1;
    VoxelBits cells = voxelizeWithMargin(snapToLattice(*mesh, asset.grid), asset.grid,
                                         Lattice::Cells, kCellMargin);
    // Interpolated polycube coordinates cut under the surface between vertices on different
    // faces: their cells need records too.
    if (asset.polycube_positions.size() == mesh->positions.size()) {
      Mesh attribute = *mesh;
      attribute.positions = asset.polycube_positions;
      const VoxelBits more = voxelizeWithMargin(snapToLattice(attribute, asset.grid), asset.grid,
                                                Lattice::Cells, kCellMargin);
      for (size_t w = 0; w < cells.words.size(); ++w) cells.words[w] |= more.words[w];
    }
    for (int z = 0; z < lattice.z; ++z)
      for (int y = 0; y < lattice.y; ++y)
        for (int x = 0; x < lattice.x; ++x) {
          if (!cells.test(x, y, z)) continue;
          const glm::ivec3 v(x, y, z);
          if (hasProjection(occupancy.pattern(v))) continue;
          Record record;
          int best_rank = 99;
          for (int d = 0; d < 6; ++d) {
            const glm::ivec3 n = v + kFaceSteps[d];
            if (!inLattice(n)) continue;
            const int rank = partnerRank(cellConfig(occupancy.pattern(n)).cell_class);
            if (rank < 0 || rank >= best_rank) continue;
            best_rank = rank;
            record.kind = gpu::kPolytileKindRectangular;
            record.target = n;
            record.merge_axis = d / 2;
            record.merge_positive = (d & 1) != 0;
          }
          if (best_rank == 99) {
            // Last resort: breadth-first over face neighbours to the nearest non-trivial cell.
            std::deque<glm::ivec3> queue{v};
            std::unordered_map<uint64_t, bool> seen{{vertexIndex(v), true}};
            bool found = false;
            while (!queue.empty() && !found) {
              const glm::ivec3 c = queue.front();
              queue.pop_front();
              for (int d = 0; d < 6 && !found; ++d) {
                const glm::ivec3 n = c + kFaceSteps[d];
                if (!inLattice(n) || !seen.emplace(vertexIndex(n), true).second) continue;
                if (hasProjection(occupancy.pattern(n))) {
                  record.kind = gpu::kPolytileKindNearest;
                  record.target = n;
                  found = true;
                }
                queue.push_back(n);
              }
            }
            if (!found) continue;  // no surface at all: stays unmapped
          }
          if (record.kind == gpu::kPolytileKindRectangular) ++stats.rectangular_cells;
          else ++stats.nearest_cells;
          record_of.emplace(vertexIndex(v), uint32_t(records.size()));
          record_cells.push_back(v);
          records.push_back(record);
        }
  }

  // Facelet faces of every direct cell, in facelet bit order.
  std::vector<uint32_t> facelet_faces;
  std::vector<uint32_t> facelet_base(records.size(), 0);
  // The directions of each record's facelets, a bit each (Direction: 2 axis + 1 for -e_axis).
  std::vector<uint8_t> directions(records.size(), 0);
  for (size_t r = 0; r < stats.direct_cells; ++r) {
    const glm::ivec3 v = record_cells[r];
    const uint8_t pattern = occupancy.pattern(v);
    facelet_base[r] = uint32_t(facelet_faces.size());
    const uint32_t mask = polycellFaceletMask(pattern);
    for (int bit = 0; bit < 12; ++bit) {
      if (!((mask >> bit) & 1u)) continue;
      const auto [axis, solid, direction] = faceletOf(pattern, bit);
      const glm::ivec3 cube = v - 1 + glm::ivec3(solid & 1, (solid >> 1) & 1, (solid >> 2) & 1);
      directions[r] |= uint8_t(1u << direction);
      const auto found = face_of.find(faceKey(cube, direction));
      if (found == face_of.end()) throw Error("polycell tables: a facelet has no surface face (corrupt polycube)");
      facelet_faces.push_back(found->second);
    }
  }
  for (size_t r = stats.direct_cells; r < records.size(); ++r) {
    const uint32_t target = record_of.at(vertexIndex(records[r].target));
    facelet_base[r] = facelet_base[target];
    directions[r] = directions[target];
  }
  stats.facelets = facelet_faces.size();
  if (facelet_faces.size() > gpu::kPolytileFaceletBaseMask)
    throw Error("polycell tables: " + std::to_string(facelet_faces.size()) +
                " facelets exceed the record's 26-bit index");

  // Slab bits: per direction of a record's facelets, whether the cell one step against the
  // normal has a record with a facelet of the opposite direction.
  std::vector<uint8_t> slab_directions(records.size(), 0);
  for (size_t r = 0; r < records.size(); ++r)
    for (int direction = 0; direction < 6; ++direction) {
      if (!((directions[r] >> direction) & 1)) continue;
      glm::ivec3 across = record_cells[r];
      across[direction / 2] += (direction & 1) ? 1 : -1;  // one step against the normal
      if (!inLattice(across)) continue;
      const auto found = record_of.find(vertexIndex(across));
      if (found != record_of.end() && ((directions[found->second] >> (direction ^ 1)) & 1))
        slab_directions[r] |= uint8_t(1u << direction);
    }

  // Bricks that hold a record, in brick index order.
  const glm::ivec3 bricks = (lattice + int(gpu::kPolytileBrickSize) - 1) >> int(gpu::kPolytileBrickShift);
  const uint64_t brick_count = uint64_t(bricks.x) * uint64_t(bricks.y) * uint64_t(bricks.z);
  std::vector<uint32_t> brick_index(brick_count, gpu::kPolytileNoCell);
  auto brickOf = [&](glm::ivec3 v) {
    const glm::ivec3 b = v >> int(gpu::kPolytileBrickShift);
    return uint64_t(b.x) + uint64_t(bricks.x) * (uint64_t(b.y) + uint64_t(bricks.y) * uint64_t(b.z));
  };
  for (const glm::ivec3& v : record_cells) brick_index[brickOf(v)] = 0;
  // A small grid stores every brick, brick b at index b: the include may then skip the brick
  // index (kPolytileEveryBrick).
  const bool every_brick = brick_count <= options.every_brick_limit;
  uint32_t used_bricks = 0;
  for (uint32_t& b : brick_index)
    if (b == 0 || every_brick) b = used_bricks++;
  stats.bricks = used_bricks;

  // In texels of two words.
  const uint64_t nearest_count = stats.nearest_cells;
  const uint64_t total = brick_count + uint64_t(used_bricks) * kBrickVolume +
                         nearest_count * gpu::kPolytileNearestTexels + facelet_faces.size();
  if (total >= (uint64_t(1) << 32))
    throw Error("polycell tables: " + std::to_string(total) + " texels exceed 32-bit offsets");

  PolycellTables tables;
  gpu::PolytileUniforms& u = tables.uniforms;
  u.origin = glm::vec4(glm::vec3(asset.grid.origin), float(1.0 / asset.grid.cube_size));
  u.lattice = glm::ivec4(lattice, asset.parameters.up_axis);
  u.bricks = glm::ivec4(bricks, int(surface.faces.size()));
  u.tiles = glm::ivec4(asset.tile_size, asset.gutter, asset.mip_levels, int(asset.tile_count));
  u.offsets.x = every_brick ? gpu::kPolytileEveryBrick : 0u;
  u.offsets.y = 0;
  u.offsets.z = uint32_t(u.offsets.y + brick_count);
  u.offsets.w = uint32_t(u.offsets.z + uint64_t(used_bricks) * kBrickVolume);
  u.offsets2.x = uint32_t(u.offsets.w + nearest_count * gpu::kPolytileNearestTexels);
  u.offsets2.y = 0;
  u.offsets2.z = uint32_t(total);
  u.offsets2.w = 1;  // one tile per layer; PolycellResources packs atlases where needed

  std::vector<uint32_t>& w = tables.words;
  w.assign(size_t(2 * total), 0);
  auto texel = [&](uint64_t index) { return &w[size_t(2 * index)]; };
  for (uint64_t b = 0; b < brick_count; ++b) texel(u.offsets.y + b)[0] = brick_index[b];
  for (uint64_t c = u.offsets.z; c < u.offsets.w; ++c) texel(c)[0] = gpu::kPolytileNoCell;
  uint32_t nearest = 0;
  for (size_t r = 0; r < records.size(); ++r) {
    const glm::ivec3 v = record_cells[r];
    const glm::ivec3 local = v & int(gpu::kPolytileBrickSize - 1);
    const uint64_t slot =
        u.offsets.z + uint64_t(brick_index[brickOf(v)]) * kBrickVolume + uint64_t(local.x) +
        gpu::kPolytileBrickSize * (uint64_t(local.y) + gpu::kPolytileBrickSize * uint64_t(local.z));
    const Record& record = records[r];
    uint32_t* out = texel(slot);
    out[0] = polycellConfigWord(occupancy.pattern(record.target)) |
             (record.kind << gpu::kPolytileKindShift) |
             (uint32_t(record.merge_axis) << gpu::kPolytileMergeAxisShift) |
             (record.merge_positive ? 1u << gpu::kPolytileMergeSideBit : 0u);
    const uint32_t facelet_word =
        facelet_base[r] | (uint32_t(slab_directions[r]) << gpu::kPolytileSlabShift);
    if (record.kind != gpu::kPolytileKindNearest) {
      out[1] = facelet_word;
      continue;
    }
    out[1] = nearest;
    uint32_t* entry = texel(u.offsets.w + uint64_t(nearest++) * gpu::kPolytileNearestTexels);
    entry[0] = facelet_word;
    entry[1] = uint32_t(record.target.x) | (uint32_t(record.target.y) << 16);
    entry[2] = uint32_t(record.target.z);
  }
  for (size_t i = 0; i < facelet_faces.size(); ++i) {
    const AssetFace& face = asset.faces[facelet_faces[i]];
    uint32_t* out = texel(u.offsets2.x + i);
    out[0] = facelet_faces[i];
    out[1] = faceletTileWord(face.tile, face.rotation, surface.faces[facelet_faces[i]].direction,
                             asset.parameters.up_axis);
  }

  stats.bytes = total * 8 + sizeof(gpu::PolytileUniforms);
  stats.dense_bytes = uint64_t(lattice.x) * uint64_t(lattice.y) * uint64_t(lattice.z) * 8;
  tables.stats = stats;
  return tables;
}

namespace {

// What mapThroughCell computes beyond the surface point and its facelet: the face Jacobian, or
// that and the face, tile and their coordinates.
enum class MapDetail { Surface, Jacobian, Full };

// The record of lattice vertex v (its texel: two words), or null where it has none.
const uint32_t* recordOf(const PolycellTables& tables, const glm::ivec3& v) {
  const gpu::PolytileUniforms& u = tables.uniforms;
  const std::vector<uint32_t>& w = tables.words;
  if (!(glm::all(glm::greaterThanEqual(v, glm::ivec3(0))) &&
        glm::all(glm::lessThan(v, glm::ivec3(u.lattice)))))
    return nullptr;
  const glm::ivec3 b = v >> int(gpu::kPolytileBrickShift);
  const uint32_t brick =
      w[2 * (u.offsets.y + uint32_t(b.x) +
             uint32_t(u.bricks.x) * (uint32_t(b.y) + uint32_t(u.bricks.y) * uint32_t(b.z)))];
  if (brick == gpu::kPolytileNoCell) return nullptr;
  const glm::ivec3 local = v & int(gpu::kPolytileBrickSize - 1);
  const uint32_t* record =
      &w[2 * (size_t(u.offsets.z) + size_t(brick) * kBrickVolume + uint32_t(local.x) +
              gpu::kPolytileBrickSize *
                  (uint32_t(local.y) + gpu::kPolytileBrickSize * uint32_t(local.z)))];
  return record[0] == gpu::kPolytileNoCell ? nullptr : record;
}

// The pattern of a record's configuration word: its class, complement and symmetry say it.
uint8_t patternOfConfig(uint32_t config) {
  constexpr uint32_t kKeyBits = gpu::kPolytileConfigFaceletShift;
  static const std::vector<uint8_t> pattern_of = [] {
    std::vector<uint8_t> made(size_t(1) << kKeyBits, 0);
    for (int pattern = 0; pattern < 256; ++pattern)
      if (hasProjection(uint8_t(pattern))) {
        uint8_t& entry = made[polycellConfigWord(uint8_t(pattern)) & ((1u << kKeyBits) - 1u)];
        if (entry != 0) throw Error("polycell tables: two patterns share a configuration word");
        entry = uint8_t(pattern);
      }
    return made;
  }();
  return pattern_of[config & ((1u << kKeyBits) - 1u)];
}

// What a record says: the target's pattern and cell, the kind and the facelet word (y: the
// target's facelet base and the record's slab bits).
struct RecordView {
  uint32_t head = 0;  // the target's configuration word, kind and merge (polytile_layout.h)
  uint32_t kind = gpu::kPolytileKindDirect;
  uint8_t pattern = 0;
  glm::ivec3 target{0};
  uint32_t facelet_word = 0;
  CellClass cellClass() const { return CellClass(head & gpu::kPolytileConfigClassMask); }
  // The target's facelet mask (polycellFaceletMask of its pattern), held in the word.
  uint32_t faceletMask() const {
    return (head & gpu::kPolytileRecordConfigMask) >> gpu::kPolytileConfigFaceletShift;
  }
};
// A nearest record's entry in the nearest table (rare: kept out of viewRecord's way).
void readNearestEntry(const PolycellTables& tables, uint32_t entry_index, RecordView& view) {
  const uint32_t* entry = &tables.words[2 * (size_t(tables.uniforms.offsets.w) +
                                             size_t(entry_index) * gpu::kPolytileNearestTexels)];
  view.facelet_word = entry[0];
  view.target = glm::ivec3(int(entry[1] & 0xFFFFu), int(entry[1] >> 16), int(entry[2]));
}

inline RecordView viewRecord(const PolycellTables& tables, const uint32_t* record,
                             const glm::ivec3& v) {
  RecordView view;
  view.head = record[0];
  view.kind = (record[0] >> gpu::kPolytileKindShift) & 3u;
  view.pattern = patternOfConfig(record[0]);
  view.target = v;
  view.facelet_word = record[1];
  if (view.kind == gpu::kPolytileKindRectangular) [[unlikely]] {
    view.target[int((record[0] >> gpu::kPolytileMergeAxisShift) & 3u)] +=
        ((record[0] >> gpu::kPolytileMergeSideBit) & 1u) ? 1 : -1;
  } else if (view.kind == gpu::kPolytileKindNearest) [[unlikely]] {
    readNearestEntry(tables, record[1], view);
  }
  return view;
}

// A signed unit axis: e = sign * e_axis.
struct Along {
  int axis = 0;
  double sign = 0.0;
};
// The axes of a face frame (faceFrame) as signed unit axes.
struct FaceAxes {
  Along u, v;
};
// faceFrame(direction, up_axis)'s axes, made once for every direction and up axis: the mapper
// reads them for every point it maps with derivatives.
const FaceAxes& faceAxes(Direction direction, int up_axis) {
  static const std::array<std::array<FaceAxes, 6>, 3> table = [] {
    std::array<std::array<FaceAxes, 6>, 3> made{};
    auto along = [](const glm::ivec3& e) {
      for (int a = 0; a < 3; ++a)
        if (e[a] != 0) return Along{a, double(e[a])};
      return Along{};
    };
    for (int up = 0; up < 3; ++up)
      for (int d = 0; d < 6; ++d) {
        const FaceFrame frame = faceFrame(Direction(d), up);
        made[size_t(up)][size_t(d)] = {along(frame.u), along(frame.v)};
      }
    return made;
  }();
  return table[size_t(up_axis)][size_t(direction)];
}

// The mapping of grid point g through the record of lattice vertex v (normally round(g)). With
// `outside` (the cell across a thin part), g may lie in a neighbouring cell: it is mirrored
// through their shared face into v's. `detail` says what beyond the surface point and its facelet
// it computes.
PolycellPoint mapThroughCell(const PolycellTables& tables, const glm::dvec3& g, const glm::ivec3& v,
                             bool outside, MapDetail detail) {
  const gpu::PolytileUniforms& u = tables.uniforms;
  const std::vector<uint32_t>& w = tables.words;
  PolycellPoint result;
  const double inverse_size = double(u.origin.w);
  const glm::ivec3 lattice(u.lattice);
  if (!(glm::all(glm::greaterThanEqual(v, glm::ivec3(0))) && glm::all(glm::lessThan(v, lattice)))) return result;
  result.cell = v;
  const uint32_t* record = recordOf(tables, v);
  if (record == nullptr) return result;
  const RecordView view = viewRecord(tables, record, v);
  const uint8_t pattern = view.pattern;
  const uint32_t kind = view.kind;
  const glm::ivec3 target = view.target;
  result.target = target;
  result.cell_class = view.cellClass();

  // Cell-local coordinates of the target and d q / d g (diagonal).
  glm::dvec3 q = g - glm::dvec3(target);
  glm::dvec3 dq_dg(1.0);
  if (kind == gpu::kPolytileKindRectangular) {
    // The two cells as one box, squeezed along the merge axis onto the target cell.
    const int axis = int((view.head >> gpu::kPolytileMergeAxisShift) & 3u);
    const double side = ((view.head >> gpu::kPolytileMergeSideBit) & 1u) ? 1.0 : -1.0;
    q[axis] = (q[axis] + 0.5 * side) * 0.5;
    dq_dg[axis] = 0.5;
  } else if (kind == gpu::kPolytileKindNearest) {
    for (int axis = 0; axis < 3; ++axis)
      if (std::fabs(q[axis]) > 0.5) dq_dg[axis] = 0.0;
  } else if (outside) {
    // The cell across a thin part: g mirrored through the cell face it lies beyond, so that a
    // face of another axis there still sees it move (clamped onto the cell face, the mapping
    // would be rank 1 there); on the face both are g itself. g lies in the neighbouring cell,
    // so its mirror image lies in this one.
    for (int axis = 0; axis < 3; ++axis)
      if (std::fabs(q[axis]) > 0.5) {
        q[axis] = (q[axis] > 0.0 ? 1.0 : -1.0) * (1.0 - std::fabs(q[axis]));
        dq_dg[axis] = -1.0;
      }
  }
  q = glm::clamp(q, glm::dvec3(-0.5), glm::dvec3(0.5));

  const CellProjection projection = projectInCell(
      pattern, q,
      detail == MapDetail::Surface ? ProjectionJacobian::Skip : ProjectionJacobian::Compute);
  if (!projection.valid) return result;
  const int axis = projection.axis, octant = projection.octant;
  result.surface = glm::dvec3(target) + projection.point;
  result.facelet_axis = axis;
  result.facelet_normal = glm::dvec3(0.0);
  result.facelet_normal[axis] = ((octant >> axis) & 1) ? -1.0 : 1.0;  // out of the solid cube
  result.slab_across =
      (view.facelet_word >> (gpu::kPolytileSlabShift + 2 * axis + ((octant >> axis) & 1))) & 1u;
  const PolycellKind mapped_kind = kind == gpu::kPolytileKindDirect ? PolycellKind::Direct
                                   : kind == gpu::kPolytileKindRectangular
                                       ? PolycellKind::Rectangular
                                       : PolycellKind::Nearest;
  if (detail == MapDetail::Surface) {
    result.kind = mapped_kind;
    return result;
  }

  // The facelet's surface face.
  if (detail == MapDetail::Full) {
    const int lower = axis == 0 ? 1 : 0, higher = axis == 2 ? 1 : 2;
    const uint32_t bit =
        uint32_t(4 * axis + ((octant >> lower) & 1) + 2 * ((octant >> higher) & 1));
    const uint32_t facelet = uint32_t(std::popcount(view.faceletMask() & ((1u << bit) - 1u)));
    const uint32_t* facelet_texel =
        &w[2 *
           (size_t(u.offsets2.x) + (view.facelet_word & gpu::kPolytileFaceletBaseMask) + facelet)];
    result.face = facelet_texel[0];
    const uint32_t face_word = facelet_texel[1];
    result.tile = face_word & gpu::kPolytileTileMask;
    result.rotation = face_word >> gpu::kPolytileRotationShift;
  }

  // The face's frame; its axes are signed unit vectors: e = sign * e_axis.
  const FaceAxes& frame = faceAxes(Direction(2 * axis + ((octant >> axis) & 1)), u.lattice.w);
  // d face_uv / d object = rows (u, v) . J . dq/dg / s: row u of column c is
  // sign_u J[c][axis_u] dq/dg[c] / s.
  for (int c = 0; c < 3; ++c) {
    result.face_jacobian[c][0] =
        frame.u.sign * (projection.jacobian[c][frame.u.axis] * dq_dg[c] * inverse_size);
    result.face_jacobian[c][1] =
        frame.v.sign * (projection.jacobian[c][frame.v.axis] * dq_dg[c] * inverse_size);
  }

  result.kind = mapped_kind;
  if (detail == MapDetail::Jacobian) return result;

  // Face coordinates in the face's frame, origin at its corner of smallest u and v.
  const glm::dvec3 cube =
      glm::dvec3(target - 1 + glm::ivec3(octant & 1, (octant >> 1) & 1, (octant >> 2) & 1));
  auto coordinate = [&](const Along& e) {
    return e.sign > 0.0 ? result.surface[e.axis] - cube[e.axis]
                        : cube[e.axis] + 1.0 - result.surface[e.axis];
  };
  const glm::dvec2 face_uv(coordinate(frame.u), coordinate(frame.v));
  // Stored tile coordinates: turn counter-clockwise `rotation` times about the centre.
  result.face_uv = glm::clamp(face_uv, 0.0, 1.0);
  glm::dvec2 t = result.face_uv;
  for (uint32_t r = 0; r < result.rotation; ++r) t = glm::dvec2(1.0 - t.y, t.x);
  result.tile_uv = t;
  return result;
}

double smoothStep(double low, double high, double x) {
  const double t = std::clamp((x - low) / (high - low), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// What decides whether blendThrough looks at the cell across a thin part, from `own` (grid point
// g mapped through its own cell) and the surface normal of length `length` (> 0): how far the
// face found faces away from the normal, how far g is into the band at the cell face towards the
// cell across (0 outside, 1 on the face), and whether either calls for the cell across.
struct AcrossTest {
  double away = 0.0, towards_across = 0.0;
  bool in_band = false, looks_across = false;
};

AcrossTest acrossTest(const PolycellPoint& own, const glm::dvec3& g, const glm::dvec3& normal,
                      double length) {
  AcrossTest test;
  test.away = glm::dot(own.facelet_normal, normal) / length;
  const int axis = own.facelet_axis;
  test.towards_across = -(g[axis] - double(own.cell[axis])) * own.facelet_normal[axis];
  const double band = double(gpu::kPolytileSlabBand);
  // The include also asks for own.slab_across here, which changes nothing (without it the
  // mapping across weighs 0) but work; the reference keeps the rule whole.
  test.in_band = test.towards_across > 0.5 - band && test.away < double(gpu::kPolytileAwayFar);
  test.looks_across = test.away < -double(gpu::kPolytileAwayNear) || test.in_band;
  return test;
}

// The point of grid position g mapped through its own cell (the lattice vertex nearest g), and
// the test that says whether the cell across a thin part weighs in; `own` is unmapped outside
// the lattice or where the own cell does not map g.
struct OwnMapping {
  PolycellPoint own;
  glm::dvec3 g{0.0};
  double normal_length = 0.0;
  AcrossTest test;  // computed only where own is mapped and the normal is not zero
};

OwnMapping mapOwn(const PolycellTables& tables, const glm::dvec3& object_position,
                  const glm::dvec3& normal, MapDetail detail) {
  const gpu::PolytileUniforms& u = tables.uniforms;
  const glm::dvec3 g = (object_position - glm::dvec3(u.origin)) * double(u.origin.w);
  const glm::dvec3 rounded = glm::floor(g + 0.5);
  const bool inside = glm::all(glm::greaterThanEqual(rounded, glm::dvec3(0.0))) &&
                      glm::all(glm::lessThan(rounded, glm::dvec3(glm::ivec3(u.lattice))));
  // The mapping made in place and one object returned: this is the coordinate optimization's
  // most frequent call, where copying the mapped point took 2% of its instructions.
  OwnMapping result{
      inside ? mapThroughCell(tables, g, glm::ivec3(rounded), false, detail) : PolycellPoint{}, g,
      0.0, AcrossTest{}};
  if (!inside) return result;
  result.normal_length = glm::length(normal);
  if (result.own.mapped() && result.normal_length > 0.0)
    result.test = acrossTest(result.own, result.g, normal, result.normal_length);
  return result;
}

// The blend of `own` (mapOwn's, its test looking across) with the cell across the face's plane.
ThinPartBlend blendAcross(const PolycellTables& tables, OwnMapping own_mapping,
                          const glm::dvec3& normal, MapDetail detail) {
  ThinPartBlend blend;
  blend.own = std::move(own_mapping.own);
  const glm::dvec3& g = own_mapping.g;
  const double length = own_mapping.normal_length;
  const double away = own_mapping.test.away, towards_across = own_mapping.test.towards_across;
  const int axis = blend.own.facelet_axis;
  const double band = double(gpu::kPolytileSlabBand);
  blend.slab_band = own_mapping.test.in_band;
  // The cell across the face's plane, on the far side from the face found.
  glm::ivec3 across = blend.own.cell;
  across[axis] += blend.own.facelet_normal[axis] > 0.0 ? -1 : 1;
  PolycellPoint other = mapThroughCell(tables, g, across, true, detail);
  if (!other.mapped()) return blend;
  const double facing = glm::dot(other.facelet_normal, normal) / length;
  const auto thin_weight = [](double found, double towards) {
    return smoothStep(gpu::kPolytileAwayNear, gpu::kPolytileAwayFar, -found) *
           smoothStep(gpu::kPolytileAcrossLow, gpu::kPolytileAcrossHigh, towards);
  };
  double weight = thin_weight(away, facing);
  if (glm::dot(other.facelet_normal, blend.own.facelet_normal) < -0.5) {
    // Opposite faces: what the thin-part weights of the two cells leave to neither fades
    // across the cell face (symmetric: the two cells' weights at the face add up to 1).
    const double unclaimed = 1.0 - weight - thin_weight(facing, away);
    weight += unclaimed * smoothStep(0.5 - band, 0.5 + band, towards_across);
  }
  if (!(weight > 0.0)) return blend;
  other.other_side = true;
  blend.across = other;
  blend.across_weight = weight;
  return blend;
}

ThinPartBlend blendThrough(const PolycellTables& tables, const glm::dvec3& object_position,
                           const glm::dvec3& normal, MapDetail detail) {
  OwnMapping own = mapOwn(tables, object_position, normal, detail);
  if (own.test.looks_across) return blendAcross(tables, std::move(own), normal, detail);
  ThinPartBlend blend;
  blend.own = std::move(own.own);
  blend.slab_band = own.test.in_band;
  return blend;
}

// blendThrough(...).dominant() without a blend where the point's own cell decides alone (then
// *own_only, when given, is set): most points of a surface, which skip the blend's two mappings'
// worth of initialization and copies (the coordinate optimization's most frequent calls).
PolycellPoint dominantThrough(const PolycellTables& tables, const glm::dvec3& object_position,
                              const glm::dvec3& normal, MapDetail detail,
                              bool* own_only = nullptr) {
  OwnMapping own = mapOwn(tables, object_position, normal, detail);
  if (own_only) *own_only = !own.test.looks_across;
  if (!own.test.looks_across) return std::move(own.own);
  return blendAcross(tables, std::move(own), normal, detail).dominant();
}

}  // namespace

ThinPartBlend mapPointBlend(const PolycellTables& tables, const glm::dvec3& object_position,
                            const glm::dvec3& normal) {
  return blendThrough(tables, object_position, normal, MapDetail::Full);
}

namespace {

// The lattice vertices whose cells a triangle's points may map through: its box of mapped
// positions in grid units, and the vertices nearest to any point of it.
class TriangleCells {
 public:
  // Rounding in the interpolation and the include's float grid coordinates: a margin, in cubes.
  static constexpr double kMargin = 1e-3;
  struct Box {
    glm::dvec3 low, high;  // grid coordinates; not finite where a position is not
    glm::ivec3 from, to;   // lattice vertices, inclusive, clamped to the lattice
  };
  explicit TriangleCells(const PolycellTables& tables)
      : origin_(tables.uniforms.origin),
        inverse_size_(double(tables.uniforms.origin.w)),
        last_(glm::ivec3(tables.uniforms.lattice) - 1) {}
  Box box(std::span<const glm::vec3> positions, const glm::uvec3& triangle) const {
    Box b{glm::dvec3(std::numeric_limits<double>::infinity()),
          glm::dvec3(-std::numeric_limits<double>::infinity()), glm::ivec3(0), glm::ivec3(-1)};
    for (int corner = 0; corner < 3; ++corner) {
      const glm::dvec3 g = (glm::dvec3(positions[triangle[corner]]) - origin_) * inverse_size_;
      b.low = glm::min(b.low, g);
      b.high = glm::max(b.high, g);
    }
    if (!(std::isfinite(b.low.x + b.low.y + b.low.z) &&
          std::isfinite(b.high.x + b.high.y + b.high.z)))
      return b;  // no vertices (from > to)
    // Clamped in double first: the conversion of a far-off value would be undefined.
    const glm::dvec3 lowest(0.0), highest(last_);
    b.from = glm::ivec3(glm::clamp(glm::floor(b.low + 0.5 - kMargin), lowest, highest));
    b.to = glm::ivec3(glm::clamp(glm::floor(b.high + 0.5 + kMargin), lowest, highest));
    return b;
  }

 private:
  glm::dvec3 origin_;
  double inverse_size_;
  glm::ivec3 last_;
};

}  // namespace

std::vector<uint8_t> thinPartTriangles(const PolycellTables& tables, const Mesh& mesh,
                                       std::span<const glm::vec3> mapped_positions) {
  const std::span<const glm::vec3> positions =
      mapped_positions.empty() ? std::span<const glm::vec3>(mesh.positions) : mapped_positions;
  if (positions.size() != mesh.positions.size())
    throw Error("thinPartTriangles: " + std::to_string(positions.size()) +
                " mapped positions for " + std::to_string(mesh.positions.size()) + " vertices");
  const std::vector<glm::vec3> normals = vertexNormals(mesh);
  const TriangleCells cells_of(tables);
  std::vector<uint8_t> needs(mesh.triangles.size(), 0);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3 triangle = mesh.triangles[t];
    const TriangleCells::Box box = cells_of.box(positions, triangle);
    const glm::dvec3 low = box.low, high = box.high;
    // The interpolated normal n = sum w_i n_i (unit n_i, w_i >= 0) is at least sqrt(c) long, c
    // the least dot product of two corners' normals; so dot(d, n) / |n| >= -kPolytileAwayNear
    // holds inside wherever every corner has dot(d, n_i) >= -kPolytileAwayNear sqrt(c).
    glm::dvec3 unit[3];
    bool normals_ok = true;
    for (int corner = 0; corner < 3; ++corner) {
      const glm::dvec3 n(normals[triangle[corner]]);
      const double length = glm::length(n);
      normals_ok = normals_ok && length > 0.0 && std::isfinite(length);
      unit[corner] = normals_ok ? n / length : glm::dvec3(0.0);
    }
    const double least_dot = std::min(
        {1.0, glm::dot(unit[0], unit[1]), glm::dot(unit[1], unit[2]), glm::dot(unit[2], unit[0])});
    if (!normals_ok || !(least_dot > 0.0) ||
        !(std::isfinite(low.x + low.y + low.z) && std::isfinite(high.x + high.y + high.z))) {
      needs[t] = 1;
      continue;
    }
    // A margin for the float interpolation and normalization.
    const double least_facing = -double(gpu::kPolytileAwayNear) * std::sqrt(least_dot) + 1e-3;
    const glm::ivec3 from = box.from, to = box.to;
    for (int z = from.z; z <= to.z && !needs[t]; ++z)
      for (int y = from.y; y <= to.y && !needs[t]; ++y)
        for (int x = from.x; x <= to.x && !needs[t]; ++x) {
          const glm::ivec3 cell(x, y, z);
          const uint32_t* record = recordOf(tables, cell);
          if (record == nullptr) continue;
          const RecordView view = viewRecord(tables, record, cell);
          const uint8_t pattern = view.pattern;
          const uint32_t mask = view.faceletMask();
          for (int bit = 0; bit < 12 && !needs[t]; ++bit) {
            if (!((mask >> bit) & 1u)) continue;
            const Facelet facelet = faceletOf(pattern, bit);
            const int axis = facelet.axis;
            const double facelet_normal =
                (facelet.direction & 1) ? -1.0 : 1.0;  // out of the solid cube
            double least = 1.0;  // of the corners' cosines with the facelet's normal
            for (int corner = 0; corner < 3; ++corner)
              least = std::min(least, unit[corner][axis] * facelet_normal);
            // The thin-part rule: the face found faces away.
            if (least < least_facing) needs[t] = 1;
            // The slab band: the bit, a point within kPolytileSlabBand of the cell face against
            // the normal, and a normal short of facing the face (the cosine then exceeds the
            // corners' least, as |n| <= 1).
            const bool slab =
                (view.facelet_word >> (gpu::kPolytileSlabShift + facelet.direction)) & 1u;
            const double band_edge = 0.5 - double(gpu::kPolytileSlabBand) - TriangleCells::kMargin;
            const double plane = double(cell[axis]);
            const bool reaches_band = facelet_normal > 0.0 ? low[axis] < plane - band_edge
                                                           : high[axis] > plane + band_edge;
            if (slab && reaches_band && least < double(gpu::kPolytileAwayFar) + 1e-3) needs[t] = 1;
          }
        }
  }
  return needs;
}

std::vector<TriangleCase> triangleCases(const PolycellTables& tables, const Mesh& mesh,
                                        std::span<const glm::vec3> mapped_positions) {
  const std::vector<uint8_t> thin_parts = thinPartTriangles(tables, mesh, mapped_positions);
  const std::span<const glm::vec3> positions =
      mapped_positions.empty() ? std::span<const glm::vec3>(mesh.positions) : mapped_positions;
  const TriangleCells cells_of(tables);
  std::vector<TriangleCase> cases(mesh.triangles.size(), TriangleCase::ThinPart);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (thin_parts[t]) continue;
    const TriangleCells::Box box = cells_of.box(positions, mesh.triangles[t]);
    bool flat = true, direct = true;
    for (int z = box.from.z; z <= box.to.z && direct; ++z)
      for (int y = box.from.y; y <= box.to.y && direct; ++y)
        for (int x = box.from.x; x <= box.to.x && direct; ++x) {
          const uint32_t* record = recordOf(tables, glm::ivec3(x, y, z));
          if (record == nullptr) continue;  // unmapped in every case
          const uint32_t kind = (record[0] >> gpu::kPolytileKindShift) & 3u;
          const auto cell_class = CellClass(record[0] & gpu::kPolytileConfigClassMask);
          direct = kind == gpu::kPolytileKindDirect && cell_class != CellClass::Stair6b;
          flat = flat && cell_class == CellClass::Flat4b;
        }
    cases[t] = !direct ? TriangleCase::AnyCells
               : flat  ? TriangleCase::FlatCells
                       : TriangleCase::DirectCells;
  }
  return cases;
}

PolycellPoint mapPoint(const PolycellTables& tables, const glm::dvec3& object_position,
                       const glm::dvec3& normal) {
  return dominantThrough(tables, object_position, normal, MapDetail::Full);
}

void mapPointJacobians(const PolycellTables& tables, std::span<const glm::dvec3> object_positions,
                       const glm::dvec3& normal, std::span<PointJacobian> jacobians) {
  if (jacobians.size() != object_positions.size())
    throw Error("mapPointJacobians: " + std::to_string(jacobians.size()) + " results for " +
                std::to_string(object_positions.size()) + " points");
  const gpu::PolytileUniforms& u = tables.uniforms;
  const double length = glm::length(normal);
  // Whether the point at object position p, mapped through `own` (its own cell's mapping),
  // stays with it: blendThrough then looks at no cell across a thin part.
  auto staysWith = [&](const PolycellPoint& own, const glm::dvec3& p) {
    const glm::dvec3 g = (p - glm::dvec3(u.origin)) * double(u.origin.w);
    return glm::floor(g + 0.5) == glm::dvec3(own.cell) &&
           !(length > 0.0 && acrossTest(own, g, normal, length).looks_across);
  };
  // The first point's mapping where it is through a flat cell of its own, not across a thin
  // part: a later point in that cell that does not look across either has its Jacobian.
  std::optional<PolycellPoint> flat;
  for (size_t i = 0; i < object_positions.size(); ++i) {
    if (flat && staysWith(*flat, object_positions[i])) {
      jacobians[i] = jacobians[0];
      continue;
    }
    bool own_only = false;
    const PolycellPoint point =
        dominantThrough(tables, object_positions[i], normal, MapDetail::Jacobian, &own_only);
    jacobians[i] = {point.kind, point.face_jacobian};
    if (i == 0 && own_only && point.kind == PolycellKind::Direct &&
        point.cell_class == CellClass::Flat4b && staysWith(point, object_positions[0]))
      flat = point;
  }
}

PolycellPoint mapSurfacePoint(const PolycellTables& tables, const glm::dvec3& object_position,
                              const glm::dvec3& normal) {
  return dominantThrough(tables, object_position, normal, MapDetail::Surface);
}

}  // namespace polytile
