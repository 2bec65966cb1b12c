// Mesh input: the shared OBJ and glTF assets, glTF features built byte by byte here, and bad
// input that must end in polytile::Error with a useful message (never a crash).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/mesh.h"
#include "io/mesh_io.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kByte = 5120, kUnsignedByte = 5121, kShort = 5122, kUnsignedShort = 5123,
              kUnsignedInt = 5125, kFloat = 5126;

// ---------------------------------------------------------------------------------------------
// Helpers

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

fs::path writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

// Runs loadMesh and returns the Error's message; fails the test if it loads or throws
// anything other than polytile::Error.
std::string loadError(const fs::path& path, const MeshLoadOptions& options = {}) {
  try {
    const Mesh mesh = loadMesh(path, options);
    ADD_FAILURE() << path << " loaded (" << mesh.triangles.size() << " triangles), expected Error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << "multi-line message: " << message;
    EXPECT_NE(message.find(path.filename().string()), std::string::npos)
        << "message does not name the file: " << message;
    return message;
  } catch (const std::exception& e) {
    ADD_FAILURE() << path << " threw a non-polytile exception: " << e.what();
  }
  return {};
}

#define EXPECT_LOAD_ERROR(path, substring)                                             \
  do {                                                                                 \
    const std::string message_ = loadError(path);                                      \
    EXPECT_NE(message_.find(substring), std::string::npos) << "message: " << message_; \
  } while (0)

// Undirected edges used by exactly one triangle; 0 for a closed, welded mesh.
size_t boundaryEdges(const Mesh& mesh) {
  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const glm::uvec3& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = t[k], b = t[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  size_t boundary = 0;
  for (const auto& [edge, count] : uses) boundary += count == 1;
  return boundary;
}

glm::dvec3 triangleNormal(const Mesh& mesh, const glm::uvec3& t) {
  const glm::dvec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
  return glm::cross(b - a, c - a);
}

// True when every triangle faces away from the centroid of the mesh's vertices (convex input).
bool allTrianglesFaceOutward(const Mesh& mesh) {
  glm::dvec3 centre(0.0);
  for (const glm::vec3& p : mesh.positions) centre += glm::dvec3(p);
  centre /= double(mesh.positions.size());
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 mid = (glm::dvec3(mesh.positions[t.x]) + glm::dvec3(mesh.positions[t.y]) +
                            glm::dvec3(mesh.positions[t.z])) /
                           3.0;
    if (glm::dot(triangleNormal(mesh, t), mid - centre) <= 0.0) return false;
  }
  return true;
}

void expectNear(const glm::vec3& actual, const glm::dvec3& expected, double tolerance = 1e-5) {
  EXPECT_NEAR(actual.x, expected.x, tolerance);
  EXPECT_NEAR(actual.y, expected.y, tolerance);
  EXPECT_NEAR(actual.z, expected.z, tolerance);
}

// Builds small glTF files: JSON plus one binary buffer, written as .glb or .gltf + .bin.
class GltfWriter {
 public:
  json doc = {{"asset", {{"version", "2.0"}}}};
  std::string bin;

  // Appends bytes at a 4-byte boundary, plus a buffer view over them; returns the view.
  int addView(const void* data, size_t size, size_t stride = 0) {
    while (bin.size() % 4 != 0) bin.push_back('\0');
    json view = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", size}};
    if (stride != 0) view["byteStride"] = stride;
    bin.append(static_cast<const char*>(data), size);
    return push("bufferViews", view);
  }
  template <class T>
  int addView(const std::vector<T>& values, size_t stride = 0) {
    return addView(values.data(), values.size() * sizeof(T), stride);
  }

  int addAccessor(int view, int component_type, size_t count, const char* type,
                  json extra = json::object()) {
    json accessor = {{"componentType", component_type}, {"count", count}, {"type", type}};
    if (view >= 0) accessor["bufferView"] = view;
    accessor.update(extra);
    return push("accessors", accessor);
  }

  int addPositions(const std::vector<glm::vec3>& positions) {
    return addAccessor(addView(positions), kFloat, positions.size(), "VEC3");
  }

  template <class T>
  int addIndices(const std::vector<T>& indices) {
    const int type = sizeof(T) == 1   ? kUnsignedByte
                     : sizeof(T) == 2 ? kUnsignedShort
                                      : kUnsignedInt;
    return addAccessor(addView(indices), type, indices.size(), "SCALAR");
  }

  // One primitive: POSITION accessor, optional index accessor, mode (4 = TRIANGLES).
  static json primitive(int positions, int indices = -1, int mode = 4) {
    json p = {{"attributes", {{"POSITION", positions}}}, {"mode", mode}};
    if (indices >= 0) p["indices"] = indices;
    return p;
  }
  int addMesh(json primitives) {
    if (!primitives.is_array()) primitives = json::array({primitives});
    return push("meshes", json{{"primitives", primitives}});
  }
  int addNode(json node) { return push("nodes", node); }
  void setScene(const std::vector<int>& roots) {
    doc["scenes"] = json::array({json{{"nodes", roots}}});
    doc["scene"] = 0;
  }

  // `edit` may rewrite the JSON text (for content nlohmann cannot produce or dump).
  fs::path writeGlb(const fs::path& path, std::string (*edit)(std::string) = nullptr) {
    if (!doc.contains("buffers") && !bin.empty())
      doc["buffers"] = json::array({json{{"byteLength", bin.size()}}});
    std::string text = edit != nullptr ? edit(doc.dump()) : doc.dump();
    while (text.size() % 4 != 0) text.push_back(' ');
    std::string payload = bin;
    while (payload.size() % 4 != 0) payload.push_back('\0');
    std::string out = "glTF";
    const size_t total = 12 + 8 + text.size() + (payload.empty() ? 0 : 8 + payload.size());
    appendU32(out, 2);
    appendU32(out, uint32_t(total));
    appendU32(out, uint32_t(text.size()));
    appendU32(out, 0x4E4F534A);
    out += text;
    if (!payload.empty()) {
      appendU32(out, uint32_t(payload.size()));
      appendU32(out, 0x004E4942);
      out += payload;
    }
    return writeBytes(path, out);
  }

  fs::path writeGltf(const fs::path& path) {
    const std::string bin_name = path.stem().string() + ".bin";
    if (!doc.contains("buffers"))
      doc["buffers"] = json::array({json{{"byteLength", bin.size()}, {"uri", bin_name}}});
    writeBytes(path.parent_path() / bin_name, bin);
    return writeBytes(path, doc.dump(1));
  }

  static void appendU32(std::string& out, uint32_t v) {
    for (int b = 0; b < 4; ++b) out.push_back(char((v >> (8 * b)) & 0xff));
  }

 private:
  int push(const char* key, json value) {
    json& array = doc[key];
    if (array.is_null()) array = json::array();
    array.push_back(std::move(value));
    return int(array.size()) - 1;
  }
};

// A unit square in z = 0 (two counter-clockwise triangles seen from +z).
const std::vector<glm::vec3> kSquare = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
const std::vector<glm::uvec3> kSquareTriangles = {{0, 1, 2}, {0, 2, 3}};

// A tetrahedron with outward (counter-clockwise from outside) triangles.
const std::vector<glm::vec3> kTetra = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const std::vector<uint16_t> kTetraIndices = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

// A one-mesh file with the square mesh instanced by a single root node.
GltfWriter squareFile() {
  GltfWriter w;
  const int positions = w.addPositions(kSquare);
  const int indices = w.addIndices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3});
  w.addMesh(GltfWriter::primitive(positions, indices));
  w.setScene({w.addNode({{"mesh", 0}})});
  return w;
}

// ---------------------------------------------------------------------------------------------
// Shared OBJ assets (counts and boundary edges from ../shared/assets/README.md)

struct ObjExpectation {
  const char* name;
  size_t triangles;
  size_t boundary_edges;
};

const ObjExpectation kSharedObjs[] = {
    {"bunny", 6598, 0},
    {"spot", 23062, 0},
    {"spot_low_resolution", 1654, 0},
    {"teapot", 6320, 1036},
    {"cow", 5804, 0},
    {"fandisk", 12946, 0},
    {"torus", 4608, 0},
    {"sphere", 1280, 0},
    {"wingnut", 6090, 0},
    {"penguin", 6720, 0},
    {"fish_low_resolution", 1886, 0},
    {"plane_holes", 16747, 341},
    {"cube", 48, 0},
    {"cube_no_bottom", 40, 8},
};

TEST(MeshIoObj, EverySharedMeshLoadsWithTheDocumentedTopology) {
  for (const ObjExpectation& expected : kSharedObjs) {
    SCOPED_TRACE(expected.name);
    const Mesh mesh = test::loadSharedMesh(expected.name);
    EXPECT_EQ(mesh.triangles.size(), expected.triangles);
    // Closed meshes having no boundary edge proves one vertex per `v` (welded as in the file).
    EXPECT_EQ(boundaryEdges(mesh), expected.boundary_edges);
    EXPECT_GT(meshArea(mesh), 0.0);
  }
}

TEST(MeshIoObj, EverySharedMeshIsCoveredByTheTable) {
  for (const std::string& name : test::sharedMeshNames()) {
    bool found = false;
    for (const ObjExpectation& expected : kSharedObjs) found = found || name == expected.name;
    EXPECT_TRUE(found) << name << ".obj is not in the expectations table";
  }
}

TEST(MeshIoObj, CubeBoundsAndWeldedVertexCount) {
  const Mesh mesh = test::loadSharedMesh("cube");
  const Bounds bounds = meshBounds(mesh);
  const glm::dvec3 extent = bounds.extent();
  EXPECT_GT(extent.x, 0.0);
  EXPECT_DOUBLE_EQ(extent.x, extent.y);
  EXPECT_DOUBLE_EQ(extent.x, extent.z);
  // Closed genus-0 triangle mesh: V = F / 2 + 2 when every vertex is shared.
  EXPECT_EQ(mesh.positions.size(), mesh.triangles.size() / 2 + 2);
}

TEST(MeshIoObj, BunnyLoadsQuickly) {
  const auto start = std::chrono::steady_clock::now();
  const Mesh mesh = loadMesh(test::sharedAsset("meshes/bunny.obj"));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(mesh.triangles.size(), 6598u);
  // Well under a second in Release; the bound leaves room for Debug and sanitizer builds.
  EXPECT_LT(seconds, 5.0);
}

TEST(MeshIoObj, PolygonsNegativeIndicesAndSlashFormsLoad) {
  const fs::path dir = test::scratchDir("mesh_io_obj_forms");
  const fs::path path = writeBytes(dir / "forms.OBJ",
                                   "# comment\n"
                                   "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                   "vn 0 0 1\nvt 0 0\n"
                                   "mtllib missing.mtl\nusemtl nothing\n"
                                   "f 1/1/1 2/1/1 3/1/1 4/1/1\n"  // quad
                                   "v +0.5 0.5 1e30\n"
                                   "f -1//1 -5//1 -4//1\n"  // relative indices
                                   "l 1 2\n");
  const Mesh mesh = loadMesh(path);
  ASSERT_EQ(mesh.positions.size(), 5u);
  ASSERT_EQ(mesh.triangles.size(), 3u);
  EXPECT_EQ(mesh.triangles[2], glm::uvec3(4, 0, 1));
  EXPECT_FLOAT_EQ(mesh.positions[4].z, 1e30f);
  for (size_t t = 0; t < 2; ++t) EXPECT_GT(triangleNormal(mesh, mesh.triangles[t]).z, 0.0);
}

TEST(MeshIoObj, ExtremeFiniteCoordinatesLoad) {
  const fs::path dir = test::scratchDir("mesh_io_obj_extreme");
  const fs::path path =
      writeBytes(dir / "huge.obj", "v 1e30 0 0\nv 0 1e30 0\nv -1e30 -1e30 1e30\nf 1 2 3\n");
  const Mesh mesh = loadMesh(path);
  ASSERT_EQ(mesh.triangles.size(), 1u);
  EXPECT_FLOAT_EQ(mesh.positions[0].x, 1e30f);
  EXPECT_FLOAT_EQ(mesh.positions[2].z, 1e30f);
}

// ---------------------------------------------------------------------------------------------
// Shared glTF assets

TEST(MeshIoGltf, SharedCubeWithExternalBuffer) {
  const Mesh mesh = loadMesh(test::sharedAsset("gltf/Cube/Cube.gltf"));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.positions.size(), 36u);  // the file splits every corner; kept as it is
  const Bounds bounds = meshBounds(mesh);
  expectNear(glm::vec3(bounds.min), glm::dvec3(-1.0), 1e-5);
  expectNear(glm::vec3(bounds.max), glm::dvec3(1.0), 1e-5);
  EXPECT_NEAR(meshArea(mesh), 24.0, 1e-3);
  EXPECT_TRUE(allTrianglesFaceOutward(mesh));
}

TEST(MeshIoGltf, SharedBox01Glb) {
  const Mesh mesh = loadMesh(test::sharedAsset("gltf/box01.glb"));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.positions.size(), 32u);
  const Bounds bounds = meshBounds(mesh);
  expectNear(glm::vec3(bounds.min), glm::dvec3(-0.5));
  expectNear(glm::vec3(bounds.max), glm::dvec3(0.5));
  EXPECT_NEAR(meshArea(mesh), 6.0, 1e-5);
}

// The file's only sparse accessor is a morph target, which loadMesh ignores: base positions.
TEST(MeshIoGltf, SharedSparseCubeUsesBasePositions) {
  const Mesh mesh = loadMesh(test::sharedAsset("gltf/singleBlendshapeCube_sparse.glb"));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.positions.size(), 24u);
  const Bounds bounds = meshBounds(mesh);
  expectNear(glm::vec3(bounds.min), glm::dvec3(-0.005), 1e-7);
  expectNear(glm::vec3(bounds.max), glm::dvec3(0.005), 1e-7);
}

// Splits a GLB into its JSON and BIN chunk (test-side parser, independent of the loader).
std::pair<json, std::string> splitGlb(const std::string& glb) {
  uint32_t json_length = 0, bin_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  std::memcpy(&bin_length, glb.data() + 20 + json_length, 4);
  return {json::parse(glb.substr(20, json_length)), glb.substr(28 + json_length, bin_length)};
}

std::vector<float> floatsAt(const std::string& bin, size_t offset, size_t count) {
  std::vector<float> out(count);
  std::memcpy(out.data(), bin.data() + offset, count * sizeof(float));
  return out;
}

// Points POSITION at the sparse target accessor, with the base positions as its base, and
// compares with the substitution done by hand from the JSON's buffer views.
TEST(MeshIoGltf, SharedSparseValuesAreApplied) {
  auto [doc, bin] = splitGlb(readBytes(test::sharedAsset("gltf/singleBlendshapeCube_sparse.glb")));
  json& sparse_accessor = doc["accessors"][6];
  ASSERT_TRUE(sparse_accessor.contains("sparse"));
  ASSERT_FALSE(sparse_accessor.contains("bufferView"));
  sparse_accessor["bufferView"] = doc["accessors"][3]["bufferView"];
  json& primitive = doc["meshes"][0]["primitives"][0];
  primitive["attributes"]["POSITION"] = 6;
  primitive.erase("targets");

  const json& views = doc["bufferViews"];
  const auto base = floatsAt(bin, views[3]["byteOffset"].get<size_t>(), 24 * 3);
  const auto values = floatsAt(bin, views[7]["byteOffset"].get<size_t>(), 12 * 3);
  std::vector<uint16_t> indices(12);
  std::memcpy(indices.data(), bin.data() + views[6]["byteOffset"].get<size_t>(), 24);
  std::vector<glm::dvec3> expected(24);
  for (size_t v = 0; v < 24; ++v) expected[v] = {base[3 * v], base[3 * v + 1], base[3 * v + 2]};
  for (size_t k = 0; k < 12; ++k)
    expected[indices[k]] = {values[3 * k], values[3 * k + 1], values[3 * k + 2]};

  GltfWriter w;
  w.doc = doc;
  w.bin = bin;
  const fs::path path = w.writeGlb(test::scratchDir("mesh_io_sparse_shared") / "sparse.glb");
  const Mesh mesh = loadMesh(path);
  ASSERT_EQ(mesh.positions.size(), 24u);
  size_t changed = 0;
  for (size_t v = 0; v < 24; ++v) {
    expectNear(mesh.positions[v], expected[v], 0.0);
    changed += expected[v] != glm::dvec3(base[3 * v], base[3 * v + 1], base[3 * v + 2]);
  }
  EXPECT_GT(changed, 0u) << "the sparse values should differ from the base";
}

// ---------------------------------------------------------------------------------------------
// glTF features, built here

TEST(MeshIoGltf, IndexComponentTypes) {
  const fs::path dir = test::scratchDir("mesh_io_index_types");
  for (const int bits : {8, 16, 32}) {
    SCOPED_TRACE(bits);
    GltfWriter w;
    const int positions = w.addPositions(kSquare);
    const std::vector<uint32_t> wide = {0, 1, 2, 0, 2, 3};
    int indices = -1;
    if (bits == 8) indices = w.addIndices(std::vector<uint8_t>(wide.begin(), wide.end()));
    if (bits == 16) indices = w.addIndices(std::vector<uint16_t>(wide.begin(), wide.end()));
    if (bits == 32) indices = w.addIndices(wide);
    w.addMesh(GltfWriter::primitive(positions, indices));
    w.setScene({w.addNode({{"mesh", 0}})});
    const Mesh mesh = loadMesh(w.writeGlb(dir / ("square" + std::to_string(bits) + ".glb")));
    EXPECT_EQ(mesh.triangles, kSquareTriangles);
    ASSERT_EQ(mesh.positions.size(), 4u);
    for (size_t v = 0; v < 4; ++v) expectNear(mesh.positions[v], kSquare[v], 0.0);
  }
}

// Without a node transform the positions are the file's bits, negative zeros included (an
// asset's fingerprint of a mesh written by polytile export depends on them); with one, they
// are transformed.
TEST(MeshIoGltf, UntransformedPositionsKeepTheirBits) {
  const std::vector<glm::vec3> square = {{-0.0f, 0, 0}, {1, -0.0f, 0}, {1, 1, -0.0f}, {0, 1, 0}};
  const std::vector<uint32_t> indices = {0, 1, 2, 0, 2, 3};
  const fs::path dir = test::scratchDir("mesh_io_signed_zero");
  for (const bool moved : {false, true}) {
    GltfWriter w;
    w.addMesh(GltfWriter::primitive(w.addPositions(square), w.addIndices(indices)));
    w.setScene(
        {w.addNode(moved ? json{{"mesh", 0}, {"translation", {1, 0, 0}}} : json{{"mesh", 0}})});
    const Mesh mesh = loadMesh(w.writeGlb(dir / (moved ? "moved.glb" : "still.glb")));
    ASSERT_EQ(mesh.positions.size(), square.size());
    if (!moved) {
      EXPECT_EQ(
          std::memcmp(mesh.positions.data(), square.data(), square.size() * sizeof(glm::vec3)), 0);
    } else {
      for (size_t v = 0; v < square.size(); ++v)
        expectNear(mesh.positions[v], square[v] + glm::vec3(1, 0, 0), 0.0);
    }
  }
}

TEST(MeshIoGltf, NonIndexedPrimitiveAndExternalBin) {
  GltfWriter w;
  const std::vector<glm::vec3> soup = {kSquare[0], kSquare[1], kSquare[2],
                                       kSquare[0], kSquare[2], kSquare[3]};
  w.addMesh(GltfWriter::primitive(w.addPositions(soup)));
  w.setScene({w.addNode({{"mesh", 0}})});
  const Mesh mesh = loadMesh(w.writeGltf(test::scratchDir("mesh_io_soup") / "soup.GLTF"));
  const std::vector<glm::uvec3> expected = {{0, 1, 2}, {3, 4, 5}};
  EXPECT_EQ(mesh.triangles, expected);
  EXPECT_DOUBLE_EQ(meshArea(mesh), 1.0);
}

TEST(MeshIoGltf, InterleavedStrideAndOffsets) {
  GltfWriter w;
  w.bin = std::string(8, '\x7f');  // bytes before the view, skipped by its byteOffset
  std::vector<float> interleaved;  // [position, normal] per vertex, 24 bytes
  for (const glm::vec3& p : kSquare)
    interleaved.insert(interleaved.end(), {p.x, p.y, p.z, 0, 0, 1});
  const int view = w.addView(interleaved, 24);
  ASSERT_EQ(w.doc["bufferViews"][view]["byteOffset"], 8);
  const int positions = w.addAccessor(view, kFloat, 4, "VEC3");
  const int normals = w.addAccessor(view, kFloat, 4, "VEC3", {{"byteOffset", 12}});
  // The last three vertices, through the accessor's own byteOffset.
  const int tail = w.addAccessor(view, kFloat, 3, "VEC3", {{"byteOffset", 24}});
  json primitive =
      GltfWriter::primitive(positions, w.addIndices(std::vector<uint8_t>{0, 1, 2, 0, 2, 3}));
  primitive["attributes"]["NORMAL"] = normals;
  w.addMesh(json::array({primitive, GltfWriter::primitive(tail)}));
  w.setScene({w.addNode({{"mesh", 0}})});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_stride") / "stride.glb"));
  ASSERT_EQ(mesh.positions.size(), 7u);
  for (size_t v = 0; v < 4; ++v) expectNear(mesh.positions[v], kSquare[v], 0.0);
  for (size_t v = 0; v < 3; ++v) expectNear(mesh.positions[4 + v], kSquare[1 + v], 0.0);
  const std::vector<glm::uvec3> expected = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}};
  EXPECT_EQ(mesh.triangles, expected);
}

TEST(MeshIoGltf, SparseAccessorWithoutBaseBufferView) {
  GltfWriter w;
  const std::vector<uint8_t> targets = {1, 2, 3};
  const std::vector<glm::vec3> values = {{2, 0, 0}, {2, 2, 0}, {0, 2, 0}};
  json sparse = {
      {"count", 3},
      {"indices", {{"bufferView", w.addView(targets)}, {"componentType", kUnsignedByte}}},
      {"values", {{"bufferView", w.addView(values)}}}};
  const int positions = w.addAccessor(-1, kFloat, 4, "VEC3", {{"sparse", sparse}});
  w.addMesh(
      GltfWriter::primitive(positions, w.addIndices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3})));
  w.setScene({w.addNode({{"mesh", 0}})});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_sparse") / "sparse.glb"));
  ASSERT_EQ(mesh.positions.size(), 4u);
  expectNear(mesh.positions[0], glm::dvec3(0.0), 0.0);  // not substituted: zero
  for (size_t k = 0; k < 3; ++k) expectNear(mesh.positions[targets[k]], values[k], 0.0);
  EXPECT_DOUBLE_EQ(meshArea(mesh), 4.0);
}

TEST(MeshIoGltf, QuantizedPositions) {
  GltfWriter w;
  w.doc["extensionsUsed"] = {"KHR_mesh_quantization"};
  w.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  // Normalized SHORT, padded to 8 bytes per vertex as the extension requires.
  const std::vector<int16_t> shorts = {0,      0,     0, 0, 32767,  0, 0, 0,
                                       -32768, 16384, 0, 0, -32767, 0, 0, 0};
  const int normalized =
      w.addAccessor(w.addView(shorts, 8), kShort, 4, "VEC3", {{"normalized", true}});
  // Non-normalized UNSIGNED_BYTE (plain integers) and normalized BYTE.
  const std::vector<uint8_t> ubytes = {0, 0, 0, 0, 200, 0, 0, 0, 0, 3, 0, 0};
  const int plain = w.addAccessor(w.addView(ubytes, 4), kUnsignedByte, 3, "VEC3");
  const std::vector<int8_t> sbytes = {0, 0, 0, 0, 127, 0, 0, 0, 0, -128, 0, 0};
  const int bytes = w.addAccessor(w.addView(sbytes, 4), kByte, 3, "VEC3", {{"normalized", true}});
  const std::vector<uint16_t> ushorts = {0, 0, 0, 0, 65535, 0, 0, 0, 0, 32768, 0, 0};
  const int unsigned_shorts =
      w.addAccessor(w.addView(ushorts, 8), kUnsignedShort, 3, "VEC3", {{"normalized", true}});
  w.addMesh(json::array(
      {GltfWriter::primitive(normalized, w.addIndices(std::vector<uint8_t>{0, 1, 2, 0, 2, 3})),
       GltfWriter::primitive(plain), GltfWriter::primitive(bytes),
       GltfWriter::primitive(unsigned_shorts)}));
  w.setScene({w.addNode({{"mesh", 0}})});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_quantized") / "quantized.glb"));
  ASSERT_EQ(mesh.positions.size(), 13u);
  expectNear(mesh.positions[1], {1.0, 0.0, 0.0}, 1e-7);
  expectNear(mesh.positions[2], {-1.0, 16384.0 / 32767.0, 0.0}, 1e-7);  // -32768 clamps to -1
  expectNear(mesh.positions[3], {-1.0, 0.0, 0.0}, 1e-7);
  expectNear(mesh.positions[5], {200.0, 0.0, 0.0}, 0.0);
  expectNear(mesh.positions[6], {0.0, 3.0, 0.0}, 0.0);
  expectNear(mesh.positions[8], {1.0, 0.0, 0.0}, 1e-7);
  expectNear(mesh.positions[9], {0.0, -1.0, 0.0}, 1e-7);  // -128 clamps to -1
  expectNear(mesh.positions[11], {1.0, 0.0, 0.0}, 1e-7);
  expectNear(mesh.positions[12], {0.0, 32768.0 / 65535.0, 0.0}, 1e-7);
  EXPECT_EQ(mesh.triangles.size(), 5u);
}

TEST(MeshIoGltf, NodeHierarchyTransforms) {
  GltfWriter w;
  const std::vector<glm::vec3> triangle = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  w.addMesh(GltfWriter::primitive(w.addPositions(triangle)));
  // child: a matrix translating by (0, 5, 0), column-major
  const int child =
      w.addNode({{"mesh", 0}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 5, 0, 1}}});
  // parent: T(10, 0, 0) * R(90 degrees about z) * S(2)
  const double h = std::sqrt(0.5);
  const int parent = w.addNode({{"translation", {10, 0, 0}},
                                {"rotation", {0, 0, h, h}},
                                {"scale", {2, 2, 2}},
                                {"children", {child}}});
  w.setScene({parent});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_hierarchy") / "tree.glb"));
  ASSERT_EQ(mesh.positions.size(), 3u);
  // (1,0,0) -> (1,5,0) -> scale (2,10,0) -> rotate (-10,2,0) -> translate (0,2,0)
  expectNear(mesh.positions[0], {0.0, 2.0, 0.0});
  // (0,1,0) -> (0,6,0) -> (0,12,0) -> (-12,0,0) -> (-2,0,0)
  expectNear(mesh.positions[1], {-2.0, 0.0, 0.0});
  // (0,0,1) -> (0,5,1) -> (0,10,2) -> (-10,0,2) -> (0,0,2)
  expectNear(mesh.positions[2], {0.0, 0.0, 2.0});
}

TEST(MeshIoGltf, MirroringNodeFlipsWinding) {
  GltfWriter w;
  w.addMesh(GltfWriter::primitive(w.addPositions(kTetra), w.addIndices(kTetraIndices)));
  w.setScene({w.addNode({{"mesh", 0}, {"scale", {-1, 1, 1}}, {"translation", {5, 0, 0}}})});
  const fs::path dir = test::scratchDir("mesh_io_mirror");
  const Mesh mesh = loadMesh(w.writeGlb(dir / "mirror.glb"));
  ASSERT_EQ(mesh.triangles.size(), 4u);
  expectNear(mesh.positions[1], {4.0, 0.0, 0.0});
  EXPECT_TRUE(allTrianglesFaceOutward(mesh));
  // The first triangle (0, 2, 1) faces -z before and after mirroring in x.
  EXPECT_LT(triangleNormal(mesh, mesh.triangles[0]).z, 0.0);

  // A matrix with negative determinant (two negative axes give a positive one: no flip).
  GltfWriter m;
  m.addMesh(GltfWriter::primitive(m.addPositions(kTetra), m.addIndices(kTetraIndices)));
  const int mirror =
      m.addNode({{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1}}, {"mesh", 0}});
  const int double_mirror = m.addNode({{"scale", {-1, -1, 1}}, {"mesh", 0}});
  m.setScene({mirror, double_mirror});
  const Mesh both = loadMesh(m.writeGlb(dir / "mirror2.glb"));
  ASSERT_EQ(both.triangles.size(), 8u);
  Mesh first, second;
  first.positions.assign(both.positions.begin(), both.positions.begin() + 4);
  second.positions.assign(both.positions.begin() + 4, both.positions.end());
  for (size_t t = 0; t < 4; ++t) {
    first.triangles.push_back(both.triangles[t]);
    second.triangles.push_back(both.triangles[t + 4] - glm::uvec3(4));
  }
  EXPECT_TRUE(allTrianglesFaceOutward(first));
  EXPECT_TRUE(allTrianglesFaceOutward(second));
}

TEST(MeshIoGltf, TwoInstancesOfOneMesh) {
  GltfWriter w = squareFile();
  w.addNode({{"mesh", 0}, {"translation", {0, 0, 3}}});
  w.setScene({0, 1});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_instances") / "two.glb"));
  ASSERT_EQ(mesh.positions.size(), 8u);
  ASSERT_EQ(mesh.triangles.size(), 4u);
  for (size_t v = 0; v < 4; ++v) {
    expectNear(mesh.positions[v], kSquare[v], 0.0);
    expectNear(mesh.positions[v + 4], glm::dvec3(kSquare[v]) + glm::dvec3(0, 0, 3), 0.0);
  }
  EXPECT_EQ(mesh.triangles[2], kSquareTriangles[0] + glm::uvec3(4));
  EXPECT_EQ(mesh.triangles[3], kSquareTriangles[1] + glm::uvec3(4));
}

TEST(MeshIoGltf, TriangleStripAndFan) {
  GltfWriter w;
  // A strip zig-zagging along x in the z = 0 plane: 0 (0,0) 1 (0,1) 2 (1,0) 3 (1,1) 4 (2,0)
  const std::vector<glm::vec3> strip = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {2, 0, 0}};
  const int strip_positions = w.addPositions(strip);
  const std::vector<glm::vec3> fan = {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int fan_positions = w.addPositions(fan);
  w.addMesh(json::array(
      {GltfWriter::primitive(strip_positions, w.addIndices(std::vector<uint8_t>{1, 0, 3, 2, 4}), 5),
       GltfWriter::primitive(fan_positions, -1, 6),
       GltfWriter::primitive(strip_positions, -1, 1)}));  // lines: skipped
  w.setScene({w.addNode({{"mesh", 0}})});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_strip") / "strip.glb"));
  ASSERT_EQ(mesh.triangles.size(), 5u);  // 3 from the strip, 2 from the fan
  for (const glm::uvec3& t : mesh.triangles)
    EXPECT_GT(triangleNormal(mesh, t).z, 0.0) << t.x << " " << t.y << " " << t.z;
  EXPECT_DOUBLE_EQ(meshArea(mesh), 1.5 + 1.0);
  // The spec's order: triangle 1 of a strip is (v1, v3, v2), fan triangle 0 is (v1, v2, v0).
  EXPECT_EQ(mesh.triangles[1], glm::uvec3(0, 2, 3));
  EXPECT_EQ(mesh.triangles[3], glm::uvec3(5 + 1, 5 + 2, 5 + 0));
}

TEST(MeshIoGltf, NoScenesUsesRootNodesAndNoNodesUsesMeshes) {
  const fs::path dir = test::scratchDir("mesh_io_no_scene");
  GltfWriter w = squareFile();
  w.doc.erase("scenes");
  w.doc.erase("scene");
  const int parent = w.addNode({{"translation", {0, 0, 7}}, {"children", {0}}});
  EXPECT_EQ(parent, 1);
  const Mesh rooted = loadMesh(w.writeGlb(dir / "roots.glb"));
  ASSERT_EQ(rooted.positions.size(), 4u);  // node 0 only through its parent
  EXPECT_FLOAT_EQ(rooted.positions[0].z, 7.0f);

  w.doc.erase("nodes");
  const Mesh bare = loadMesh(w.writeGlb(dir / "bare.glb"));
  ASSERT_EQ(bare.positions.size(), 4u);
  EXPECT_FLOAT_EQ(bare.positions[0].z, 0.0f);
}

// A GLB whose buffer is an external file, with an unknown chunk where BIN would be.
TEST(MeshIoGltf, GlbWithExternalBufferAndUnknownChunk) {
  const fs::path dir = test::scratchDir("mesh_io_glb_chunks");
  GltfWriter w = squareFile();
  writeBytes(dir / "square.bin", w.bin);
  w.doc["buffers"] = json::array({json{{"byteLength", w.bin.size()}, {"uri", "square.bin"}}});
  w.bin.clear();
  std::string glb = readBytes(w.writeGlb(dir / "external.glb"));
  GltfWriter::appendU32(glb, 4);
  glb += "XTRA1234";
  const uint32_t total = uint32_t(glb.size());
  std::memcpy(glb.data() + 8, &total, 4);
  const Mesh mesh = loadMesh(writeBytes(dir / "chunks.glb", glb));
  EXPECT_EQ(mesh.triangles, kSquareTriangles);
  EXPECT_DOUBLE_EQ(meshArea(mesh), 1.0);
}

TEST(MeshIoGltf, HarmlessRequiredExtensionsAndDataUriImages) {
  GltfWriter w = squareFile();
  w.doc["extensionsRequired"] = {"KHR_texture_transform", "KHR_materials_unlit"};
  w.doc["images"] = json::array({json{{"uri", "data:image/png;base64,AAAA"}}});
  const Mesh mesh = loadMesh(w.writeGlb(test::scratchDir("mesh_io_harmless") / "ext.glb"));
  EXPECT_EQ(mesh.triangles.size(), 2u);
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(MeshIoErrors, MissingFileAndUnsupportedExtension) {
  const fs::path dir = test::scratchDir("mesh_io_missing");
  EXPECT_LOAD_ERROR(dir / "nothing.obj", "does not exist");
  EXPECT_LOAD_ERROR(writeBytes(dir / "model.stl", "solid x\nendsolid x\n"), "unsupported");
  EXPECT_LOAD_ERROR(writeBytes(dir / "noext", "v 0 0 0\n"), "unsupported");
  fs::create_directories(dir / "folder.obj");
  EXPECT_LOAD_ERROR(dir / "folder.obj", "not a regular file");
}

TEST(MeshIoErrors, EmptyFiles) {
  const fs::path dir = test::scratchDir("mesh_io_empty");
  EXPECT_LOAD_ERROR(writeBytes(dir / "empty.obj", ""), "no triangles");
  EXPECT_LOAD_ERROR(writeBytes(dir / "empty.glb", ""), "empty");
  EXPECT_LOAD_ERROR(writeBytes(dir / "empty.gltf", ""), "empty");
  EXPECT_LOAD_ERROR(writeBytes(dir / "vertices.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
                    "no triangles");
  EXPECT_LOAD_ERROR(writeBytes(dir / "comments.obj", "# nothing\n\n"), "no triangles");
}

TEST(MeshIoErrors, FileSizeLimit) {
  MeshLoadOptions options;
  options.max_file_bytes = 1000;
  const std::string message = loadError(test::sharedAsset("meshes/bunny.obj"), options);
  EXPECT_NE(message.find("more than the limit of 1000 bytes"), std::string::npos) << message;
}

TEST(MeshIoErrors, TruncatedAndGarbageGlb) {
  const fs::path dir = test::scratchDir("mesh_io_truncated");
  const std::string glb = readBytes(test::sharedAsset("gltf/box01.glb"));
  EXPECT_LOAD_ERROR(writeBytes(dir / "half.glb", glb.substr(0, glb.size() / 2)), "truncated");
  EXPECT_LOAD_ERROR(writeBytes(dir / "header.glb", glb.substr(0, 10)), "truncated");
  EXPECT_LOAD_ERROR(writeBytes(dir / "json.glb", glb.substr(0, 16)), "truncated");
  std::mt19937 random(7);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = char(random());
  EXPECT_LOAD_ERROR(writeBytes(dir / "garbage.glb", garbage), "not a binary glTF");
  EXPECT_LOAD_ERROR(writeBytes(dir / "garbage.gltf", garbage), "malformed glTF JSON");
  EXPECT_LOAD_ERROR(writeBytes(dir / "text.glb", "solid cube\n"), "not a binary glTF");
  std::string version = glb;
  version[4] = 1;
  EXPECT_LOAD_ERROR(writeBytes(dir / "v1.glb", version), "version");
}

// Every prefix of a small GLB and many corrupted copies must load or throw polytile::Error.
TEST(MeshIoErrors, CorruptedGlbNeverCrashes) {
  const fs::path dir = test::scratchDir("mesh_io_fuzz");
  GltfWriter w = squareFile();
  w.addNode({{"mesh", 0}, {"scale", {-1, 1, 1}}});
  w.setScene({0, 1});
  const std::string glb = readBytes(w.writeGlb(dir / "seed.glb"));
  const fs::path path = dir / "case.glb";
  auto attempt = [&](const std::string& bytes) {
    writeBytes(path, bytes);
    try {
      loadMesh(path);
    } catch (const Error&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "non-polytile exception: " << e.what();
    }
  };
  for (size_t length = 0; length < glb.size(); ++length) attempt(glb.substr(0, length));
  std::mt19937 random(1234);
  for (int round = 0; round < 2000; ++round) {
    std::string bytes = glb;
    const int flips = 1 + int(random() % 4);
    for (int f = 0; f < flips; ++f) bytes[random() % bytes.size()] = char(random());
    attempt(bytes);
  }
}

TEST(MeshIoErrors, ObjNonFiniteAndOverflowingCoordinates) {
  const fs::path dir = test::scratchDir("mesh_io_obj_nan");
  const std::string face = "v 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_LOAD_ERROR(writeBytes(dir / "nan.obj", "v nan 0 0\n" + face), "not finite");
  EXPECT_LOAD_ERROR(writeBytes(dir / "inf.obj", "v inf 0 0\n" + face), "not finite");
  EXPECT_LOAD_ERROR(writeBytes(dir / "neg_inf.obj", "v 0 -inf 0\n" + face), "line 1");
  EXPECT_LOAD_ERROR(writeBytes(dir / "big.obj", "v 0 0 1e39\n" + face), "overflows a 32-bit float");
  EXPECT_LOAD_ERROR(writeBytes(dir / "huge.obj", "v 0 0 1e400\n" + face), "out of range");
  EXPECT_LOAD_ERROR(writeBytes(dir / "word.obj", "v 0 zero 0\n" + face), "not a number");
  EXPECT_LOAD_ERROR(writeBytes(dir / "short.obj", "v 0 0\n" + face), "three coordinates");
}

TEST(MeshIoErrors, ObjBadFaces) {
  const fs::path dir = test::scratchDir("mesh_io_obj_faces");
  const std::string vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
  EXPECT_LOAD_ERROR(writeBytes(dir / "range.obj", vertices + "f 1 2 99\n"), "uses vertex 99");
  EXPECT_LOAD_ERROR(writeBytes(dir / "quad.obj", vertices + "f 1 2 4 99\n"), "vertex index");
  EXPECT_LOAD_ERROR(writeBytes(dir / "relative.obj", vertices + "f -1 -2 -9\n"),
                    "before the first vertex");
  EXPECT_LOAD_ERROR(writeBytes(dir / "zero.obj", vertices + "f 0 1 2\n"), "malformed OBJ");
  EXPECT_LOAD_ERROR(writeBytes(dir / "flat.obj", vertices + "f 1 1 2\nf 1 2 1\n"), "zero area");
  EXPECT_LOAD_ERROR(writeBytes(dir / "line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
                    "zero area");
}

TEST(MeshIoErrors, GltfAccessorOverrunsBuffer) {
  const fs::path dir = test::scratchDir("mesh_io_overrun");
  GltfWriter w = squareFile();
  w.doc["accessors"][0]["count"] = 1000;
  EXPECT_LOAD_ERROR(w.writeGltf(dir / "overrun.gltf"), "overrun");

  GltfWriter huge = squareFile();
  huge.doc["accessors"][0]["byteOffset"] = 18446744073709551610ull;  // wraps if added naively
  EXPECT_LOAD_ERROR(huge.writeGltf(dir / "offset.gltf"), "overrun");

  GltfWriter stride = squareFile();
  stride.doc["bufferViews"][0]["byteStride"] = 252;
  EXPECT_LOAD_ERROR(stride.writeGlb(dir / "stride.glb"), "overrun");

  GltfWriter view = squareFile();
  view.doc["bufferViews"][1]["byteOffset"] = 4000;
  EXPECT_LOAD_ERROR(view.writeGlb(dir / "view.glb"), "runs past the end of its buffer");

  GltfWriter index = squareFile();
  index.addIndices(std::vector<uint16_t>{0, 1, 7});
  index.doc["meshes"][0]["primitives"][0]["indices"] = 2;
  EXPECT_LOAD_ERROR(index.writeGlb(dir / "index.glb"), "index 2 is 7");

  GltfWriter sparse = squareFile();
  sparse.doc["accessors"][0]["sparse"] = {
      {"count", 1},
      {"indices", {{"bufferView", 1}, {"componentType", kUnsignedShort}}},
      {"values", {{"bufferView", 0}, {"byteOffset", 40}}}};
  EXPECT_LOAD_ERROR(sparse.writeGlb(dir / "sparse.glb"), "sparse values");
}

TEST(MeshIoErrors, GltfStructuralProblems) {
  const fs::path dir = test::scratchDir("mesh_io_structure");
  GltfWriter cycle = squareFile();
  cycle.doc["nodes"][0]["children"] = {0};
  EXPECT_LOAD_ERROR(cycle.writeGlb(dir / "cycle.glb"), "appears twice");

  GltfWriter missing_node = squareFile();
  missing_node.setScene({5});
  EXPECT_LOAD_ERROR(missing_node.writeGlb(dir / "node.glb"), "node 5");

  GltfWriter scene = squareFile();
  scene.doc["scene"] = 3;
  EXPECT_LOAD_ERROR(scene.writeGlb(dir / "scene.glb"), "scene 3 does not exist");

  GltfWriter lines = squareFile();
  lines.doc["meshes"][0]["primitives"][0]["mode"] = 1;
  EXPECT_LOAD_ERROR(lines.writeGlb(dir / "lines.glb"), "no triangles");

  GltfWriter mode = squareFile();
  mode.doc["meshes"][0]["primitives"][0]["mode"] = 9;
  EXPECT_LOAD_ERROR(mode.writeGlb(dir / "mode.glb"), "unknown mode 9");

  GltfWriter type = squareFile();
  type.doc["accessors"][0]["componentType"] = kUnsignedInt;
  EXPECT_LOAD_ERROR(type.writeGlb(dir / "type.glb"), "component type");

  GltfWriter nan = squareFile();
  nan.doc["nodes"][0]["scale"] = {1, 1, 1, 1};
  EXPECT_LOAD_ERROR(nan.writeGlb(dir / "scale.glb"), "scale of 4 numbers");

  GltfWriter flat = squareFile();
  flat.doc["nodes"][0]["scale"] = {1, 0, 1};
  EXPECT_LOAD_ERROR(flat.writeGlb(dir / "flat.glb"), "zero area");

  GltfWriter far = squareFile();
  far.doc["nodes"][0]["scale"] = {1e30, 1e30, 1e30};
  far.doc["nodes"][0]["translation"] = {1e30, 0, 0};
  far.doc["accessors"][0]["max"] = {1e30, 1e30, 1e30};
  const Mesh mesh = loadMesh(far.writeGlb(dir / "far.glb"));  // large but finite: fine
  EXPECT_FLOAT_EQ(mesh.positions[2].y, 1e30f);

  GltfWriter overflow = squareFile();
  overflow.doc["nodes"][0]["scale"] = {1e300, 1, 1};
  EXPECT_LOAD_ERROR(overflow.writeGlb(dir / "overflow.glb"), "beyond the 32-bit float range");

  GltfWriter matrix = squareFile();
  matrix.doc["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  matrix.doc["nodes"][0]["matrix"][5] = nullptr;  // how JSON writers emit NaN
  EXPECT_LOAD_ERROR(matrix.writeGlb(dir / "matrix.glb"), "matrix of 5 numbers, not 16");

  GltfWriter nan_position = squareFile();
  const float nan_value = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_position.bin.data() + 16, &nan_value, 4);  // vertex 1, y
  EXPECT_LOAD_ERROR(nan_position.writeGlb(dir / "nan.glb"), "vertex 1 has a non-finite");

  GltfWriter deep = squareFile();  // tinygltf would recurse once per level
  deep.doc["nodes"][0]["extras"] = "DEEP";
  EXPECT_LOAD_ERROR(deep.writeGlb(dir / "deep.glb",
                                  [](std::string text) {
                                    const std::string nesting =
                                        std::string(100000, '[') + std::string(100000, ']');
                                    return text.replace(text.find("\"DEEP\""), 6, nesting);
                                  }),
                    "nested more than");

  GltfWriter asset = squareFile();
  asset.doc.erase("asset");
  EXPECT_LOAD_ERROR(asset.writeGlb(dir / "asset.glb"), "cannot load glTF");
}

TEST(MeshIoErrors, GltfRequiredDraco) {
  GltfWriter w;
  w.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  w.doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  const int view = w.addView(std::string(16, 'x').data(), 16);
  w.addAccessor(-1, kUnsignedShort, 3, "SCALAR");
  w.addAccessor(-1, kFloat, 3, "VEC3");
  json primitive = GltfWriter::primitive(1, 0);
  primitive["extensions"]["KHR_draco_mesh_compression"] = {{"bufferView", view},
                                                           {"attributes", {{"POSITION", 0}}}};
  w.addMesh(primitive);
  w.setScene({w.addNode({{"mesh", 0}})});
  const fs::path dir = test::scratchDir("mesh_io_draco");
  EXPECT_LOAD_ERROR(w.writeGltf(dir / "model.gltf"),
                    "model.gltf: requires extension KHR_draco_mesh_compression, which polytile "
                    "cannot decode");
  GltfWriter meshopt = squareFile();
  meshopt.doc["extensionsRequired"] = {"EXT_meshopt_compression"};
  EXPECT_LOAD_ERROR(meshopt.writeGlb(dir / "model.glb"), "requires extension EXT_meshopt");
  GltfWriter unknown = squareFile();
  unknown.doc["extensionsRequired"] = {"VENDOR_magic"};
  EXPECT_LOAD_ERROR(unknown.writeGlb(dir / "unknown.glb"), "VENDOR_magic");
}

TEST(MeshIoErrors, GltfBufferOutsideFolder) {
  const fs::path dir = test::scratchDir("mesh_io_escape");
  fs::create_directories(dir / "model");
  writeBytes(dir / "secret.bin", std::string(256, '\0'));
  for (const char* uri : {"../../etc/passwd", "../secret.bin", "/etc/passwd",
                          "sub/../../secret.bin", "%2e%2e/secret.bin", "file:///etc/passwd"}) {
    SCOPED_TRACE(uri);
    GltfWriter w = squareFile();
    w.doc["buffers"] = json::array({json{{"byteLength", w.bin.size()}, {"uri", uri}}});
    EXPECT_LOAD_ERROR(w.writeGltf(dir / "model" / "escape.gltf"), "inside the model's folder");
  }
  // A symbolic link inside the folder pointing out is caught when the file is opened.
  fs::create_symlink(dir / "secret.bin", dir / "model" / "link.bin");
  GltfWriter w = squareFile();
  w.doc["buffers"] = json::array({json{{"byteLength", 256}, {"uri", "link.bin"}}});
  EXPECT_LOAD_ERROR(w.writeGltf(dir / "model" / "link.gltf"), "outside the model's folder");
  // A sub-folder is fine.
  GltfWriter inside = squareFile();
  fs::create_directories(dir / "model" / "data");
  writeBytes(dir / "model" / "data" / "square.bin", inside.bin);
  inside.doc["buffers"] =
      json::array({json{{"byteLength", inside.bin.size()}, {"uri", "./data/../data/square.bin"}}});
  const fs::path gltf = dir / "model" / "inside.gltf";
  writeBytes(gltf, inside.doc.dump());
  EXPECT_EQ(loadMesh(gltf).triangles.size(), 2u);
}

TEST(MeshIoErrors, GltfMissingOrShortBuffer) {
  const fs::path dir = test::scratchDir("mesh_io_buffer");
  GltfWriter w = squareFile();
  const fs::path path = w.writeGltf(dir / "short.gltf");
  writeBytes(dir / "short.bin", w.bin.substr(0, 10));
  EXPECT_LOAD_ERROR(path, "cannot load glTF");
  fs::remove(dir / "short.bin");
  EXPECT_LOAD_ERROR(path, "cannot load glTF");
}

}  // namespace
}  // namespace polytile
