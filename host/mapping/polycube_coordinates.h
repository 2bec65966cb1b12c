#pragma once
// Low-distortion polycube coordinates (DESIGN §4 "Distortion"): per mesh vertex a position on
// the polycube surface, interpolated by the rasterizer instead of the raw position and brought
// back onto the surface by the cell projection, so the texture follows a smooth map of the
// mesh onto the polycube rather than the raw positions' staircase projection.
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "core/mesh.h"
#include "mapping/polycell_map.h"

namespace polytile {

enum class Optimization {
  None,   // raw positions (the thesis's mapping)
  Relax,  // on the mesh subdivided to about half a cube: cell projection of every vertex, then
          // a bounded number of relaxation sweeps, one on the map the renderer applies and one
          // pass of the repair of near collapses (kRelaxIterations, kRelaxRefinementSweeps,
          // kRelaxRepairPasses)
  Full,   // on the mesh subdivided finer: more of both, then the repair of near collapses
          // (kFullRepairPasses; lower distortion, some 8x the time), the relaxation first on the
          // mesh subdivided coarser (kFullCoarseIterations, then kFullIterations)
};
std::string_view optimizationName(Optimization optimization);  // "none", "relax", "full"
// Throws polytile::Error listing the names for anything else.
Optimization parseOptimization(std::string_view name);

struct PolycubeCoordinatesOptions {
  int iterations = 15;  // local/global iterations (each O(vertices + triangles))
  // Each vertex moves this multiple of the way to its energy minimizer where it then lands on
  // a facelet facing the same way (else the way itself): 1 is a Gauss-Seidel sweep, (1, 2)
  // over-relaxed.
  // Measured over the shared meshes at 32 and 64 against 30 sweeps at 1: relax in 0.63x the
  // time, mean compressed area 1.335% -> 1.295%; full in 0.88x, every goal met on 20 of 28
  // against 19, mean compressed area 0.166% -> 0.152%.
  double step = 1.7;
  // The relaxation's energy takes a triangle across a polycube edge unfolded into one plane,
  // as its cell projection shows it, rather than its chord (see optimizePolycubeCoordinates).
  bool unfold_edges = true;
  // Bounds on a triangle's target scale, relative to sqrt(polycube area / mesh area): the
  // map is as similar as possible (low anisotropy) with its area change kept within them.
  double min_scale = 0.8;
  double max_scale = 1.2;
  // Vertices whose mean edge is at most fine_edge cubes take the optimized position; at
  // coarse_edge and beyond the raw one; linear in between (see optimizePolycubeCoordinates).
  double fine_edge = 0.5;
  double coarse_edge = 1.5;
  // Then sweeps of the rendered map's own energy (see optimizePolycubeCoordinates), each vertex
  // moving at most refinement_max_step cubes a sweep (longer Gauss-Newton steps can fold it).
  int refinement_sweeps = 0;
  double refinement_max_step = 0.1;
  // Then passes of the repair of near collapses: corners of triangles whose rendered map nearly
  // collapses somewhere, or is compressed, moved to the best of a few positions (see
  // optimizePolycubeCoordinates).
  int repair_passes = 0;
  // A vertex to repair that the positions its ring gives leave unsettled also tries steps along
  // the axes where a point of its triangles costs more than this (its anisotropy, capped, plus
  // a compression term; 10 is the anisotropy that marks a triangle). Relax takes
  // kRelaxRepairStepCost.
  double repair_step_cost = 10.0;
  int threads = 0;  // worker threads; 0 = std::thread::hardware_concurrency (same result for any)
};

// Optimization::Full's refinement sweeps. Measured after the unfolded relaxation against it
// alone: spot at 32 anisotropy mean / p95 1.216 / 1.449 -> 1.206 / 1.482, the teapot at 32
// 1.467 / 1.559 -> 1.351 / 1.560; over the shared meshes at 32 and 64 every goal met on 20
// pairs against 17, mean compressed area 0.151% -> 0.079%.
inline constexpr int kFullRefinementSweeps = 8;
// Optimization::Full's passes of the repair of near collapses. Measured with full over the
// shared meshes at 32 and 64 (medians of seeds 1-3) against none: every goal met on 24 pairs
// against 20, mean compressed area 0.079% -> 0.022%, mean of the anisotropy means 1.283 ->
// 1.218, mean p95 1.535 -> 1.528, in 1.12-1.35x the time (teapot at 32: 474 -> 561 ms, the cow
// at 64: 1222 -> 1654 ms). With compression weighed 4 instead of 12 and 2 passes, 23 pairs; 2
// passes at 12 meet the goals on the same pairs of the hardest 8 with a larger compressed area
// (teapot at 64: 0.088% against 0.076%).
inline constexpr int kFullRepairPasses = 3;
// Optimization::Full's relaxation on two levels (runCoordinateStage): kFullCoarseIterations on
// the mesh subdivided to edges of twice kFullSubdivisionEdge, their coordinates interpolated at
// the finer mesh's vertices, there kFullIterations. On the finer mesh alone a sweep moves a
// distortion across a few of its short edges, so the large-scale part of it settles slowly;
// the coarser mesh has about a quarter of the vertices and twice the reach a sweep. Measured
// over the shared meshes at 32 and 64 (medians of seeds 1-3), against 15 iterations on the
// finer mesh alone: every goal met on 21 pairs against 20 (plane_holes at 64), the mean of the
// anisotropy means 1.256 -> 1.229, mean p95 1.620 -> 1.577, mean compressed area 0.030% ->
// 0.032%, in 0.89x the instructions on the teapot at 32; on seed 1, 10 + 5 iterations: 21
// pairs, 1.243, 1.589 in 0.83x; 10 + 3: 20 pairs, 1.246 in 0.78x.
inline constexpr int kFullCoarseIterations = 20;
inline constexpr int kFullIterations = 5;
// Optimization::Relax's iterations and refinement sweeps, on the mesh subdivided to about half
// a cube (kRelaxSubdivisionEdge). Measured without the repair, on edges of half a cube, with
// relax over the shared meshes at 32 and 64 (medians of seeds 1-3): 10 + 2 meet every goal on
// 19 pairs, mean p95 1.579, but take the teapot at 32 1.5x its tile synthesis; 5 + 1 meet them
// on 18 (wingnut at 32 lost: mean 1.38), mean p95 1.614, in 0.91x; 3 + 1 on 17. With the
// repair, 4 iterations instead of 5 raise the mean of the anisotropy means of the six meshes
// short of a goal 1.369 -> 1.417. On edges of a cube, 15 + 0 -> 10 + 2 had lowered the mean
// p95 2.071 -> 2.013.
inline constexpr int kRelaxIterations = 5;
inline constexpr int kRelaxRefinementSweeps = 1;
// Optimization::Relax's passes of the repair of near collapses. Measured with relax over the
// shared meshes at 32 and 64 (medians of seeds 1-3), on edges of half a cube, against none:
// every goal met on 20 pairs against 18 (the penguin at 64, wingnut at 32), mean compressed area
// 0.150% -> 0.063%, mean of the anisotropy means 1.357 -> 1.259, mean p95 1.614 -> 1.616; the
// teapot at 32 in 1.05x its tile synthesis, so relax maps edges of 0.55 cubes
// (kRelaxSubdivisionEdge). A second pass lowers the compressed area further (the six meshes
// then short of a goal: 0.151% -> 0.103%) but meets the goals on no more pairs.
inline constexpr int kRelaxRepairPasses = 1;
// Optimization::Relax's repair_step_cost: the steps for the vertices whose points cost the
// most, within the tile synthesis time. Measured with relax over the shared meshes at 32 and 64
// (medians of seeds 1-3): every goal met on 17 pairs either way, mean compressed area 0.034%
// against 0.023% from 10, in 0.94x the instructions on the teapot at 32 (780M against 821M);
// from 10, the teapot at 32 took 0.90-1.03 of its tile synthesis time over eight runs.
inline constexpr double kRelaxRepairStepCost = 30.0;

// `options` for an optimization level: Relax's iterations, refinement sweeps, repair passes and
// repair step cost, Full's refinement sweeps and repair passes (its iterations as given), none
// for None.
PolycubeCoordinatesOptions coordinatesOptionsFor(Optimization optimization,
                                                 PolycubeCoordinatesOptions options = {});

struct PolycubeCoordinatesStats {
  uint64_t vertices = 0;
  uint64_t unmapped_vertices = 0;  // kept at their raw position (no cell record)
  int iterations = 0;
  int refinement_sweeps = 0;
  uint64_t repaired_vertices = 0;  // vertices the repair of near collapses moved
  double milliseconds = 0.0;
};

// Per-vertex object-space positions on the polycube surface of `tables` for `mesh` (the mesh
// the tables were built for): each vertex's cell projection on the side its normal faces, then
// local/global iterations of an as-similar-as-possible energy of mesh triangle -> image
// triangle, each vertex moved to its minimizer and projected back through its cell, then
// `refinement_sweeps` sweeps of the energy of the map the renderer applies (mesh -> interpolated
// attribute -> cell projection), then `repair_passes` passes of a local search for the corners of
// triangles whose rendered map nearly collapses or is compressed at some point, then blended
// towards the raw position where the mesh is coarse against the cubes (but for the corners of a
// triangle the blend would collapse). Vertices at one position (patches the mesh does not weld)
// move as one. Deterministic, and the same on any number of threads. Memory O(vertices +
// triangles). Throws polytile::Error for options out of range.
// `start`, if not empty (one per vertex), replaces the raw positions as what the start projects
// through the cells: a coarser level's coordinates carried over (see runCoordinateStage).
std::vector<glm::vec3> optimizePolycubeCoordinates(const Mesh& mesh, const PolycellTables& tables,
                                                   const PolycubeCoordinatesOptions& options = {},
                                                   PolycubeCoordinatesStats* stats = nullptr,
                                                   std::span<const glm::vec3> start = {});

}  // namespace polytile
