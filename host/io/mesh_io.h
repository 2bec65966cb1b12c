#pragma once
// Mesh input: Wavefront OBJ and glTF 2.0 (.gltf with external or data: buffers, .glb).
#include <cstdint>
#include <filesystem>

#include "core/mesh.h"

namespace polytile {

struct MeshLoadOptions {
  // Files larger than this are refused before reading (external glTF buffers count one by one).
  uint64_t max_file_bytes = 2ull << 30;
  // glTF can expand far beyond its file size (instancing, sparse accessors without data), so
  // the output is capped before anything that size is allocated.
  uint64_t max_vertices = 1ull << 28;
  uint64_t max_triangles = 1ull << 28;
};

// Loads a triangle mesh from .obj, .gltf or .glb (chosen by extension, case-insensitive).
//
// OBJ: one Mesh vertex per `v` line, in file order, so the mesh stays welded as in the file;
// polygons are triangulated; normals, texture coordinates, materials and lines are ignored.
//
// glTF: the scene `scene` names (scene 0 when unset; when the file has no scenes, every root
// node; when it has no nodes, every mesh once, untransformed) is walked with node transforms
// applied in double precision. Each mesh instance appends one vertex per POSITION element and
// its triangles (TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN; points and lines are skipped),
// with winding flipped under mirroring transforms so triangles stay outward. Sparse
// accessors and KHR_mesh_quantization positions are decoded; morph targets, skins, materials
// and images are ignored (images are never decoded). Buffers may only be data: URIs or files
// inside the model's folder. Files requiring any other geometry-changing extension (Draco,
// meshopt, GPU instancing, unknown ones) are refused.
//
// Throws polytile::Error, with a one-line message that starts with the file name, for any
// problem: unreadable, empty, too large, truncated, malformed, unsupported extension,
// non-finite or float-overflowing coordinates, out-of-range indices or reads, no triangles,
// or only zero-area triangles. The result always passes validateMesh.
Mesh loadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

}  // namespace polytile
