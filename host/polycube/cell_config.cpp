#include "polycube/cell_config.h"

#include <bit>
#include <cassert>

namespace polytile {

namespace {

glm::ivec3 cornerOffset(int corner) {  // in {-1, +1}^3: twice the cube centre minus the vertex
  return {(corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1};
}
int cornerIndex(glm::ivec3 offset) {
  return (offset.x > 0 ? 1 : 0) | (offset.y > 0 ? 2 : 0) | (offset.z > 0 ? 4 : 0);
}

// Connectedness of a set of corners under face adjacency (corners differing in one bit).
bool faceConnected(uint8_t set) {
  if (set == 0) return true;
  uint8_t reached = uint8_t(1u << std::countr_zero(unsigned(set)));
  for (bool grew = true; grew;) {
    grew = false;
    for (int c = 0; c < 8; ++c)
      if ((reached >> c) & 1)
        for (int bit = 1; bit < 8; bit <<= 1) {
          const int neighbour = c ^ bit;
          if (((set >> neighbour) & 1) && !((reached >> neighbour) & 1)) {
            reached |= uint8_t(1u << neighbour);
            grew = true;
          }
        }
  }
  return reached == set;
}

int countFacelets(uint8_t pattern) {
  int facelets = 0;
  for (int c = 0; c < 8; ++c)
    for (int bit = 1; bit < 8; bit <<= 1)
      if (c < (c ^ bit) && (((pattern >> c) ^ (pattern >> (c ^ bit))) & 1)) ++facelets;
  return facelets;
}

std::array<CubeSymmetry, kCubeSymmetryCount> makeSymmetries() {
  std::array<CubeSymmetry, kCubeSymmetryCount> symmetries{};
  const int permutations[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  int next = 0;
  for (const auto& permutation : permutations)
    for (int signs = 0; signs < 8; ++signs) {
      glm::mat<3, 3, int> matrix(0);
      for (int column = 0; column < 3; ++column)  // column j: image of axis j
        matrix[column][permutation[column]] = (signs >> column) & 1 ? -1 : 1;
      const int determinant = int(glm::determinant(glm::dmat3(matrix)) > 0 ? 1 : -1);
      symmetries[size_t(next++)] = {matrix, determinant < 0};
    }
  return symmetries;  // permutation (0,1,2) with signs 0 comes first: the identity
}

struct Table {
  std::array<CellConfig, 256> configs{};
  std::array<uint8_t, kCellClassCount> canonical{};
};

Table makeTable() {
  Table table;
  table.canonical[size_t(CellClass::Corner3)] = 0x01;
  table.canonical[size_t(CellClass::Edge4a)] = 0x03;
  table.canonical[size_t(CellClass::Flat4b)] = 0x0F;
  table.canonical[size_t(CellClass::L5)] = 0x07;
  table.canonical[size_t(CellClass::Tripod6a)] = 0x17;
  table.canonical[size_t(CellClass::Stair6b)] = 0x8B;
  const CellClass manifold_classes[] = {CellClass::Corner3, CellClass::Edge4a, CellClass::Flat4b,
                                        CellClass::L5,      CellClass::Tripod6a, CellClass::Stair6b};
  for (int pattern = 0; pattern < 256; ++pattern) {
    CellConfig& config = table.configs[size_t(pattern)];
    config.facelets = uint8_t(countFacelets(uint8_t(pattern)));
    if (pattern == 0) continue;
    if (pattern == 0xFF) {
      config.cell_class = CellClass::Full;
      continue;
    }
    config.cell_class = CellClass::NonManifold;
    if (!faceConnected(uint8_t(pattern)) || !faceConnected(uint8_t(~pattern))) continue;
    bool found = false;
    for (int complement = 0; complement < 2 && !found; ++complement)
      for (int mirror = 0; mirror < 2 && !found; ++mirror)
        for (int symmetry = 0; symmetry < kCubeSymmetryCount && !found; ++symmetry) {
          if (cubeSymmetries()[size_t(symmetry)].mirror != bool(mirror)) continue;
          for (CellClass cell_class : manifold_classes) {
            uint8_t image = transformPattern(symmetry, table.canonical[size_t(cell_class)]);
            if (complement) image = uint8_t(~image);
            if (image == pattern) {
              config.cell_class = cell_class;
              config.symmetry = uint8_t(symmetry);
              config.complement = complement;
              found = true;
              break;
            }
          }
        }
    assert(found && "a face-connected pattern must belong to one of the six classes");
  }
  return table;
}

const Table& table() {
  static const Table kTable = makeTable();
  return kTable;
}

}  // namespace

std::string_view cellClassName(CellClass cell_class) {
  switch (cell_class) {
    case CellClass::Empty: return "empty";
    case CellClass::Full: return "full";
    case CellClass::NonManifold: return "nonmanifold";
    case CellClass::Corner3: return "3";
    case CellClass::Edge4a: return "4a";
    case CellClass::Flat4b: return "4b";
    case CellClass::L5: return "5";
    case CellClass::Tripod6a: return "6a";
    case CellClass::Stair6b: return "6b";
  }
  return "?";
}

const std::array<CubeSymmetry, kCubeSymmetryCount>& cubeSymmetries() {
  static const std::array<CubeSymmetry, kCubeSymmetryCount> kSymmetries = makeSymmetries();
  return kSymmetries;
}

uint8_t transformPattern(int symmetry, uint8_t pattern) {
  const glm::mat<3, 3, int>& matrix = cubeSymmetries()[size_t(symmetry)].matrix;
  uint8_t image = 0;
  for (int c = 0; c < 8; ++c)
    if ((pattern >> c) & 1) image |= uint8_t(1u << cornerIndex(matrix * cornerOffset(c)));
  return image;
}

uint8_t canonicalPattern(CellClass cell_class) { return table().canonical[size_t(cell_class)]; }

const CellConfig& cellConfig(uint8_t pattern) { return table().configs[pattern]; }

uint8_t manifoldRepairMask(uint8_t pattern, uint8_t allowed) {
  if (isManifoldPattern(pattern)) return 0;
  const uint8_t candidates = uint8_t(~pattern & allowed);
  uint8_t best = 0;
  int best_count = 9;
  for (int mask = 1; mask < 256; ++mask) {
    if ((mask & ~candidates) != 0) continue;
    const int count = std::popcount(unsigned(mask));
    if (count < best_count && isManifoldPattern(uint8_t(pattern | mask))) {
      best = uint8_t(mask);
      best_count = count;
    }
  }
  return best;  // 0 only if no allowed addition helps (the caller then adds every allowed cube)
}

}  // namespace polytile
