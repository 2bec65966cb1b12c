// The configuration table: 126 manifold patterns in exactly 6 classes, each entry's transform
// maps its class's canonical pattern onto it.
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "polycube/cell_config.h"

namespace polytile {
namespace {

TEST(CellConfig, ManifoldPatternsFallIntoSixClasses) {
  std::map<CellClass, int> counts;
  for (int pattern = 0; pattern < 256; ++pattern) ++counts[cellConfig(uint8_t(pattern)).cell_class];
  EXPECT_EQ(counts[CellClass::Empty], 1);
  EXPECT_EQ(counts[CellClass::Full], 1);
  EXPECT_EQ(counts[CellClass::NonManifold], 128);
  EXPECT_EQ(counts[CellClass::Corner3], 16);
  EXPECT_EQ(counts[CellClass::Edge4a], 24);
  EXPECT_EQ(counts[CellClass::Flat4b], 6);
  EXPECT_EQ(counts[CellClass::L5], 48);
  EXPECT_EQ(counts[CellClass::Tripod6a], 8);
  EXPECT_EQ(counts[CellClass::Stair6b], 24);
}

TEST(CellConfig, TransformMapsCanonicalOntoPattern) {
  for (int pattern = 0; pattern < 256; ++pattern) {
    const CellConfig& config = cellConfig(uint8_t(pattern));
    if (isTrivialPattern(uint8_t(pattern)) || config.cell_class == CellClass::NonManifold) continue;
    uint8_t image = transformPattern(config.symmetry, canonicalPattern(config.cell_class));
    if (config.complement) image = uint8_t(~image);
    EXPECT_EQ(image, pattern) << "pattern " << pattern;
    EXPECT_EQ(config.facelets, cellConfig(canonicalPattern(config.cell_class)).facelets);
  }
}

TEST(CellConfig, FaceletCountsNameTheClasses) {
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::Corner3)).facelets, 3);
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::Edge4a)).facelets, 4);
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::Flat4b)).facelets, 4);
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::L5)).facelets, 5);
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::Tripod6a)).facelets, 6);
  EXPECT_EQ(cellConfig(canonicalPattern(CellClass::Stair6b)).facelets, 6);
}

TEST(CellConfig, SymmetriesFormTheFullOctahedralGroup) {
  std::set<std::vector<int>> distinct;
  int mirrors = 0;
  for (const CubeSymmetry& symmetry : cubeSymmetries()) {
    std::vector<int> entries;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) entries.push_back(symmetry.matrix[c][r]);
    distinct.insert(entries);
    mirrors += symmetry.mirror;
  }
  EXPECT_EQ(distinct.size(), 48u);
  EXPECT_EQ(mirrors, 24);
  EXPECT_EQ(cubeSymmetries()[0].matrix, (glm::mat<3, 3, int>(1)));
}

TEST(CellConfig, StaircaseNeedsMirrorsUnderRotationsOnly) {
  // With rotations only the 6b patterns split into two mirror-image families of 12.
  int with_mirror = 0;
  for (int pattern = 0; pattern < 256; ++pattern) {
    const CellConfig& config = cellConfig(uint8_t(pattern));
    if (config.cell_class != CellClass::Stair6b) continue;
    bool reachable_by_rotation = false;
    for (int s = 0; s < kCubeSymmetryCount; ++s)
      if (!cubeSymmetries()[size_t(s)].mirror) {
        const uint8_t image = transformPattern(s, canonicalPattern(CellClass::Stair6b));
        reachable_by_rotation |= image == pattern || uint8_t(~image) == pattern;
      }
    with_mirror += !reachable_by_rotation;
  }
  EXPECT_EQ(with_mirror, 12);
}

TEST(CellConfig, EdgeOrCornerOnlyContactIsNonManifold) {
  EXPECT_EQ(cellConfig(0x09).cell_class, CellClass::NonManifold);  // cubes 0 and 3 share an edge
  EXPECT_EQ(cellConfig(0x81).cell_class, CellClass::NonManifold);  // cubes 0 and 7 share a corner
  EXPECT_EQ(cellConfig(0x7E).cell_class, CellClass::NonManifold);  // complement of the latter
}

TEST(CellConfig, RepairMaskMakesEveryPatternManifold) {
  for (int pattern = 0; pattern < 256; ++pattern) {
    const uint8_t mask = manifoldRepairMask(uint8_t(pattern));
    EXPECT_EQ(mask & pattern, 0);
    EXPECT_TRUE(isManifoldPattern(uint8_t(pattern | mask))) << pattern;
    if (isManifoldPattern(uint8_t(pattern))) {
      EXPECT_EQ(mask, 0);
    }
  }
  EXPECT_EQ(manifoldRepairMask(0x09), 0x02);  // one cube joins the edge-adjacent pair
}

}  // namespace
}  // namespace polytile
