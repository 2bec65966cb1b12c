// Writes the fuzz seed corpora (tests/fuzz/corpus/<target>/) and the bad-input corpus
// (tests/data/bad/ with manifest.tsv), all made here from scratch: small valid files, then
// hand-damaged ones. Run from the repository root after changing a reader or the asset format:
//   build-fuzz/tests/fuzz/polytile_make_corpus .
// The outputs are committed; the bad corpus's expected messages are checked by
// tests/test_bad_inputs.cpp.
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "asset/asset.h"
#include "polycube/polycube.h"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace fs = std::filesystem;
using Bytes = std::string;

namespace {

fs::path output_root;
std::ofstream manifest;

void writeBytes(const fs::path& path, const Bytes& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

void seed(const std::string& target, const std::string& name, const Bytes& bytes) {
  writeBytes(output_root / "tests/fuzz/corpus" / target / name, bytes);
}

// A bad-corpus file and its manifest line: kind (mesh, texture, asset) and the substring the
// one-line error must contain.
void bad(const std::string& name, const std::string& kind, const std::string& expected,
         const Bytes& bytes) {
  writeBytes(output_root / "tests/data/bad" / name, bytes);
  manifest << name << '\t' << kind << '\t' << expected << '\n';
}

// ---------------------------------------------------------------------------------------------
// Byte helpers

void putLe16(Bytes& out, uint32_t v) {
  for (int b = 0; b < 2; ++b) out += char((v >> (8 * b)) & 0xff);
}
void putLe32(Bytes& out, uint32_t v) {
  for (int b = 0; b < 4; ++b) out += char((v >> (8 * b)) & 0xff);
}
void putBe32(Bytes& out, uint32_t v) {
  for (int b = 3; b >= 0; --b) out += char((v >> (8 * b)) & 0xff);
}
template <class T>
void putRaw(Bytes& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

std::string base64(const Bytes& bytes) {
  static constexpr char kDigits[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += kDigits[(v >> 18) & 63];
    out += kDigits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kDigits[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[v & 63] : '=';
  }
  return out;
}

uint32_t crc32(const Bytes& bytes) {
  uint32_t crc = 0xffffffffu;
  for (const char c : bytes) {
    crc ^= uint8_t(c);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

// ---------------------------------------------------------------------------------------------
// OBJ

const char* kTetrahedron =
    "# tetrahedron\n"
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
    "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

void objFiles() {
  seed("obj", "tetrahedron.obj", kTetrahedron);
  seed("obj", "cube_quads_uv_normals.obj",
       "o cube\nmtllib cube.mtl\nusemtl stone\n"
       "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
       "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 -1\nvn 0 0 1\nvn 1 0 0\n"
       "g sides\ns 1\n"
       "f 1/1/1 4/4/1 3/3/1 2/2/1\nf 5/1/2 6/2/2 7/3/2 8/4/2\nf 1//3 2//3 6//3 5//3\n"
       "f 2/2 3/3 7/3 6/2\nf 3 4 8 7\nf 4 1 5 8\n");
  seed("obj", "negative_indices.obj",
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf -4 -3 -1\nf -3 -2 -1\n");
  seed("obj", "hexagon_fan.obj",
       "v 1 0 0\nv 0.5 0.866 0\nv -0.5 0.866 0\nv -1 0 0\nv -0.5 -0.866 0\nv 0.5 -0.866 0\n"
       "f 1 2 3 4 5 6\nl 1 4\np 2\n");
  seed("obj", "crlf_tabs_plus.obj",
       "v\t+0.0\t0\t0\r\nv +1e0 0 0 \r\nv 0 1.5E-1 0\r\nv 0 0 -2.25e+1\r\n"
       "f 1 2 3\r\nf 1 3 4 \r\n");
  seed("obj", "weights_and_comments.obj",
       "# comment\nv 0 0 0 1\nv 1 0 0 1 0.5 0.5 0.5\nv 0 1 0\n\n   \nf 1 2 3\n");
  seed("obj", "truncated.obj", std::string(kTetrahedron).substr(0, 52));

  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  bad("obj_empty.obj", "mesh", "the file is empty", "");
  bad("obj_vertices_only.obj", "mesh", "no triangles", tri);
  bad("obj_comments_only.obj", "mesh", "no triangles", "# nothing\n# here\n");
  bad("obj_nan.obj", "mesh", "not finite", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_inf.obj", "mesh", "not finite", "v 0 -inf 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_float_overflow.obj", "mesh", "overflows a 32-bit float",
      "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_double_overflow.obj", "mesh", "out of range",
      "v 0 0 1e400\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_not_a_number.obj", "mesh", "is not a number",
      "v 0 0 0\nv 1.0.0 0 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_two_coordinates.obj", "mesh", "a vertex needs three coordinates",
      "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n");
  bad("obj_index_past_end.obj", "mesh", "uses vertex 99 but the file has 3 vertices",
      tri + "f 1 2 99\n");
  bad("obj_negative_index_before_start.obj", "mesh", "reaching before the first vertex",
      tri + "f -1 -2 -9\n");
  bad("obj_zero_index.obj", "mesh", "zero value for face index", tri + "f 0 1 2\n");
  bad("obj_collinear.obj", "mesh", "zero area", "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 2\n");
  bad("obj_binary_garbage.obj", "mesh", "no triangles",
      Bytes("\x7f\x45\x4c\x46\x02\x01\x01\x00\x00\x00\xff\xfe\x00v\x01f\x00\x00", 18));
  bad("obj_tiny_extent_far_away.obj", "mesh", "too small against its coordinates",
      "v 100000000 100000000 100000000\nv 100000008 100000000 100000000\n"
      "v 100000000 100000008 100000000\nf 1 2 3\n");
  // tinyobj ends a line at a lone "\r" too, so the NaN check must as well.
  bad("obj_nan_after_lone_cr.obj", "mesh", "not finite", "v 0 0 0\rv nan 0 0\rv 0 1 0\nf 1 2 3\n");
  // Found by fuzz_obj: tinyobj casts a skin weight's joint id to int unchecked (undefined for
  // 1e38); polytile ignores skin weights.
  bad("obj_skin_weight_joint_overflow.obj", "mesh", "no triangles", "vw 0 1e38 0.5\n" + tri);
  bad("mesh_wrong_extension.stl", "mesh", "unsupported file type", "solid x\nendsolid x\n");
  bad("mesh_no_extension", "mesh", "unsupported file type", kTetrahedron);
}

// ---------------------------------------------------------------------------------------------
// glTF

// One triangle: three float3 positions then uint16 indices 0 1 2 and two bytes of padding.
Bytes triangleBuffer() {
  Bytes out;
  for (const float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) putRaw(out, f);
  for (const uint16_t i : {0, 1, 2, 0}) putLe16(out, i);
  return out;
}

std::string dataUri(const Bytes& bytes) {
  return "data:application/octet-stream;base64," + base64(bytes);
}

// A glTF document around one mesh: `buffers`, `views`, `accessors` and `primitive` are the
// JSON of those parts; `extra` is added at the top level (with a leading comma).
std::string gltfJson(const std::string& buffers, const std::string& views,
                     const std::string& accessors, const std::string& primitive,
                     const std::string& extra = "") {
  return "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
         "\"nodes\":[{\"mesh\":0}],\"meshes\":[{\"primitives\":[" +
         primitive + "]}],\"buffers\":[" + buffers + "],\"bufferViews\":[" + views +
         "],\"accessors\":[" + accessors + "]" + extra + "}";
}

const std::string kTriangleViews =
    "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
    "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}";
const std::string kTriangleAccessors =
    "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
    "\"min\":[0,0,0],\"max\":[1,1,0]},"
    "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}";
const std::string kTrianglePrimitive = "{\"attributes\":{\"POSITION\":0},\"indices\":1}";

std::string embeddedBuffer(const Bytes& bytes) {
  return "{\"byteLength\":" + std::to_string(bytes.size()) + ",\"uri\":\"" + dataUri(bytes) + "\"}";
}

std::string triangleGltf(const std::string& extra = "") {
  return gltfJson(embeddedBuffer(triangleBuffer()), kTriangleViews, kTriangleAccessors,
                  kTrianglePrimitive, extra);
}

// A GLB container: header, JSON chunk (space-padded to 4), then the given raw chunks.
Bytes glb(const std::string& json, const std::vector<std::pair<uint32_t, Bytes>>& chunks) {
  std::string padded = json;
  while (padded.size() % 4 != 0) padded += ' ';
  Bytes body;
  putLe32(body, uint32_t(padded.size()));
  putLe32(body, 0x4E4F534A);
  body += padded;
  for (const auto& [type, data] : chunks) {
    putLe32(body, uint32_t(data.size()));
    putLe32(body, type);
    body += data;
  }
  Bytes out = "glTF";
  putLe32(out, 2);
  putLe32(out, uint32_t(12 + body.size()));
  return out + body;
}

constexpr uint32_t kBin = 0x004E4942;

Bytes triangleGlb() {
  const std::string json =
      gltfJson("{\"byteLength\":44}", kTriangleViews, kTriangleAccessors, kTrianglePrimitive);
  return glb(json, {{kBin, triangleBuffer()}});
}

void gltfFiles() {
  seed("gltf", "triangle_embedded.gltf", triangleGltf());
  // The harness writes buffer.bin (the same triangle, 42 bytes) beside each input.
  seed("gltf", "triangle_external.gltf",
       gltfJson("{\"byteLength\":42,\"uri\":\"buffer.bin\"}", kTriangleViews, kTriangleAccessors,
                kTrianglePrimitive));
  seed("gltf", "triangle.glb", triangleGlb());
  seed("gltf", "unknown_second_chunk.glb",
       glb(gltfJson(embeddedBuffer(triangleBuffer()), kTriangleViews, kTriangleAccessors,
                    kTrianglePrimitive),
           {{0x12345678, Bytes(8, 'x')}}));
  {
    // A strip and a fan over four non-indexed positions.
    Bytes quad;
    for (const float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 1.f, 1.f, 0.f})
      putRaw(quad, f);
    const std::string accessor =
        "{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"}";
    const std::string view = "{\"buffer\":0,\"byteLength\":48}";
    seed("gltf", "strip_and_fan.gltf",
         gltfJson(embeddedBuffer(quad), view, accessor,
                  "{\"attributes\":{\"POSITION\":0},\"mode\":5},"
                  "{\"attributes\":{\"POSITION\":0},\"mode\":6},"
                  "{\"attributes\":{\"POSITION\":0},\"mode\":1}"));
    // Interleaved with a stride of 16 (the fourth float ignored).
    Bytes strided;
    for (int v = 0; v < 3; ++v)
      for (const float f : {float(v == 1), float(v == 2), 0.f, 7.f}) putRaw(strided, f);
    seed("gltf", "strided.gltf",
         gltfJson(embeddedBuffer(strided), "{\"buffer\":0,\"byteLength\":48,\"byteStride\":16}",
                  "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"}",
                  "{\"attributes\":{\"POSITION\":0}}"));
  }
  seed("gltf", "node_hierarchy.gltf",
       "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":["
       "{\"children\":[1,2],\"translation\":[1,2,3],\"rotation\":[0,0.7071068,0,0.7071068]},"
       "{\"mesh\":0,\"scale\":[-1,1,1]},"
       "{\"mesh\":0,\"matrix\":[2,0,0,0,0,2,0,0,0,0,2,0,5,0,0,1]}],"
       "\"meshes\":[{\"primitives\":[" +
           kTrianglePrimitive + "]}],\"buffers\":[" + embeddedBuffer(triangleBuffer()) +
           "],\"bufferViews\":[" + kTriangleViews + "],\"accessors\":[" + kTriangleAccessors +
           "]}");
  seed("gltf", "no_scenes_no_nodes.gltf",
       "{\"asset\":{\"version\":\"2.0\"},\"meshes\":[{\"primitives\":[" + kTrianglePrimitive +
           "]}],\"buffers\":[" + embeddedBuffer(triangleBuffer()) + "],\"bufferViews\":[" +
           kTriangleViews + "],\"accessors\":[" + kTriangleAccessors + "]}");
  {
    // Sparse: positions start as zeros (no bufferView) and two are substituted.
    Bytes sparse;
    for (const uint16_t i : {1, 2}) putLe16(sparse, i);
    for (const float f : {1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) putRaw(sparse, f);
    seed("gltf", "sparse.gltf",
         gltfJson(embeddedBuffer(sparse),
                  "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":4},"
                  "{\"buffer\":0,\"byteOffset\":4,\"byteLength\":24}",
                  "{\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"sparse\":{\"count\":2,"
                  "\"indices\":{\"bufferView\":0,\"componentType\":5123},"
                  "\"values\":{\"bufferView\":1}}}",
                  "{\"attributes\":{\"POSITION\":0}}"));
    // KHR_mesh_quantization: normalized SHORT positions, 6 bytes each, 8 apart (attributes
    // are 4-byte aligned).
    Bytes quantized;
    for (const int16_t s : {0, 0, 0, 0, 32767, 0, 0, 0, 0, 32767, 0, 0}) putRaw(quantized, s);
    seed("gltf", "quantized.gltf",
         gltfJson(embeddedBuffer(quantized), "{\"buffer\":0,\"byteLength\":24,\"byteStride\":8}",
                  "{\"bufferView\":0,\"componentType\":5122,\"normalized\":true,\"count\":3,"
                  "\"type\":\"VEC3\"}",
                  "{\"attributes\":{\"POSITION\":0}}",
                  ",\"extensionsUsed\":[\"KHR_mesh_quantization\"],"
                  "\"extensionsRequired\":[\"KHR_mesh_quantization\"]"));
  }
  seed("gltf", "truncated.gltf", triangleGltf().substr(0, 150));

  // --- bad glTF ---
  const std::string buffer = embeddedBuffer(triangleBuffer());
  bad("gltf_malformed_json.gltf", "mesh", "malformed glTF JSON", "{\"asset\":{\"version\":");
  bad("gltf_not_an_object.gltf", "mesh", "the JSON is not an object", "[1, 2, 3]");
  bad("gltf_deep_nesting.gltf", "mesh", "nested more than 128 levels deep",
      "{\"asset\":{\"version\":\"2.0\"},\"extras\":" + std::string(300, '[') +
          std::string(300, ']') + "}");
  bad("gltf_draco_required.gltf", "mesh", "requires extension KHR_draco_mesh_compression",
      triangleGltf(",\"extensionsRequired\":[\"KHR_draco_mesh_compression\"]"));
  bad("gltf_uri_parent_folder.gltf", "mesh", "is not a relative path inside the model's folder",
      gltfJson("{\"byteLength\":42,\"uri\":\"../secret.bin\"}", kTriangleViews, kTriangleAccessors,
               kTrianglePrimitive));
  bad("gltf_uri_absolute.gltf", "mesh", "is not a relative path inside the model's folder",
      gltfJson("{\"byteLength\":42,\"uri\":\"/etc/passwd\"}", kTriangleViews, kTriangleAccessors,
               kTrianglePrimitive));
  bad("gltf_uri_percent_encoded.gltf", "mesh", "is not a relative path inside the model's folder",
      gltfJson("{\"byteLength\":42,\"uri\":\"sub/%2e%2e/%2E%2E/secret.bin\"}", kTriangleViews,
               kTriangleAccessors, kTrianglePrimitive));
  bad("gltf_uri_scheme.gltf", "mesh", "is not a relative path inside the model's folder",
      gltfJson("{\"byteLength\":42,\"uri\":\"file:///etc/passwd\"}", kTriangleViews,
               kTriangleAccessors, kTrianglePrimitive));
  bad("gltf_uri_missing_file.gltf", "mesh", "cannot load glTF",
      gltfJson("{\"byteLength\":42,\"uri\":\"not_here.bin\"}", kTriangleViews, kTriangleAccessors,
               kTrianglePrimitive));
  bad("gltf_bad_base64.gltf", "mesh", "cannot load glTF",
      gltfJson("{\"byteLength\":42,\"uri\":\"data:application/octet-stream;base64,@@@@\"}",
               kTriangleViews, kTriangleAccessors, kTrianglePrimitive));
  {
    Bytes out_of_range = triangleBuffer();
    out_of_range[36] = 7;  // first index 7 of 3 vertices
    bad("gltf_index_out_of_range.gltf", "mesh", "but there are only 3 vertices",
        gltfJson(embeddedBuffer(out_of_range), kTriangleViews, kTriangleAccessors,
                 kTrianglePrimitive));
  }
  bad("gltf_view_past_buffer.gltf", "mesh", "runs past the end of its buffer",
      gltfJson(buffer,
               "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
               "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":600}",
               kTriangleAccessors, kTrianglePrimitive));
  bad("gltf_accessor_overrun.gltf", "mesh", "overrun buffer view 0",
      gltfJson(buffer, kTriangleViews,
               "{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\"},"
               "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}",
               kTrianglePrimitive));
  bad("gltf_stride_too_small.gltf", "mesh", "is smaller than an element",
      gltfJson(buffer,
               "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36,\"byteStride\":4},"
               "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}",
               kTriangleAccessors, kTrianglePrimitive));
  {
    Bytes sparse;
    for (const uint16_t i : {9, 0}) putLe16(sparse, i);
    for (const float f : {1.f, 0.f, 0.f}) putRaw(sparse, f);
    bad("gltf_sparse_index_out_of_range.gltf", "mesh", "sparse index 9 is outside",
        gltfJson(embeddedBuffer(sparse),
                 "{\"buffer\":0,\"byteOffset\":0,\"byteLength\":4},"
                 "{\"buffer\":0,\"byteOffset\":4,\"byteLength\":12}",
                 "{\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"sparse\":{\"count\":1,"
                 "\"indices\":{\"bufferView\":0,\"componentType\":5123},"
                 "\"values\":{\"bufferView\":1}}}",
                 "{\"attributes\":{\"POSITION\":0}}"));
  }
  const std::string mesh_parts = "\"meshes\":[{\"primitives\":[" + kTrianglePrimitive +
                                 "]}],\"buffers\":[" + buffer + "],\"bufferViews\":[" +
                                 kTriangleViews + "],\"accessors\":[" + kTriangleAccessors + "]";
  auto withNodes = [&](const std::string& head) {
    return "{\"asset\":{\"version\":\"2.0\"}," + head + "," + mesh_parts + "}";
  };
  bad("gltf_node_cycle.gltf", "mesh", "appears twice in the node hierarchy",
      withNodes("\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"children\":[1]},"
                "{\"mesh\":0,\"children\":[0]}]"));
  bad("gltf_missing_scene.gltf", "mesh", "scene",
      withNodes("\"scene\":5,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]"));
  // JSON has no infinity, and a number too large for a double is refused as such.
  bad("gltf_number_overflow.gltf", "mesh", "number overflow",
      withNodes("\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,"
                "\"matrix\":[1e999,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}]"));
  bad("gltf_zero_quaternion.gltf", "mesh", "zero rotation quaternion",
      withNodes("\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,\"rotation\":[0,0,0,0]}]"));
  bad("gltf_transform_overflow.gltf", "mesh", "beyond the 32-bit float range",
      withNodes("\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0,\"scale\":[1e300,1,1]}]"));
  bad("gltf_unknown_mode.gltf", "mesh", "unknown mode 9",
      gltfJson(buffer, kTriangleViews, kTriangleAccessors,
               "{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":9}"));
  bad("gltf_points_only.gltf", "mesh", "only points, lines or primitives without POSITION",
      gltfJson(buffer, kTriangleViews, kTriangleAccessors,
               "{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":0}"));
  bad("gltf_no_mesh.gltf", "mesh", "no mesh in the scene", "{\"asset\":{\"version\":\"2.0\"}}");
  bad("gltf_index_count_not_multiple_of_3.gltf", "mesh", "not a multiple of 3",
      gltfJson(buffer, kTriangleViews,
               "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"
               "{\"bufferView\":1,\"componentType\":5121,\"count\":4,\"type\":\"SCALAR\"}",
               kTrianglePrimitive));
  bad("gltf_position_component_type.gltf", "mesh", "has component type 5125",
      gltfJson(buffer, kTriangleViews,
               "{\"bufferView\":0,\"componentType\":5125,\"count\":3,\"type\":\"VEC3\"},"
               "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}",
               kTrianglePrimitive));
  bad("gltf_huge_declared_count.gltf", "mesh", "more than the limit",
      gltfJson(buffer, kTriangleViews,
               "{\"componentType\":5126,\"count\":1073741824,\"type\":\"VEC3\"}",
               "{\"attributes\":{\"POSITION\":0}}"));
  {
    Bytes infinite = triangleBuffer();
    const float inf = std::numeric_limits<float>::infinity();
    std::memcpy(infinite.data() + 12, &inf, 4);
    bad("gltf_infinite_position.gltf", "mesh", "non-finite coordinate",
        gltfJson(embeddedBuffer(infinite), kTriangleViews, kTriangleAccessors, kTrianglePrimitive));
  }

  // --- bad GLB ---
  const Bytes good = triangleGlb();
  auto patched = [&](size_t offset, uint32_t value) {
    Bytes out = good;
    for (int b = 0; b < 4; ++b) out[offset + size_t(b)] = char((value >> (8 * b)) & 0xff);
    return out;
  };
  bad("glb_bad_magic.glb", "mesh", "no 'glTF' magic", "gLTF" + good.substr(4));
  bad("glb_short_header.glb", "mesh", "shorter than the 12-byte header", good.substr(0, 10));
  bad("glb_version_1.glb", "mesh", "GLB container version 1 is not supported", patched(4, 1));
  bad("glb_length_past_end.glb", "mesh", "the header declares", patched(8, 100000));
  bad("glb_json_chunk_past_end.glb", "mesh", "the JSON chunk", patched(12, 100000));
  bad("glb_first_chunk_not_json.glb", "mesh", "the first chunk is not JSON", patched(16, kBin));
  {
    const size_t bin_header = 20 + size_t(uint8_t(good[12])) + (size_t(uint8_t(good[13])) << 8);
    bad("glb_bin_chunk_past_end.glb", "mesh", "runs past the declared end",
        patched(bin_header, 4000));
    Bytes odd =
        glb(gltfJson("{\"byteLength\":42}", kTriangleViews, kTriangleAccessors, kTrianglePrimitive),
            {{kBin, triangleBuffer() + "xx"}});
    bad("glb_bin_length_not_multiple_of_4.glb", "mesh", "is not a multiple of 4", odd);
    Bytes incomplete = good.substr(0, bin_header + 4);
    for (int b = 0; b < 4; ++b)
      incomplete[8 + size_t(b)] = char((incomplete.size() >> (8 * b)) & 0xff);
    bad("glb_incomplete_chunk_header.glb", "mesh", "incomplete chunk header", incomplete);
  }
  bad("glb_truncated.glb", "mesh", "truncated GLB", good.substr(0, good.size() / 2));
}

// ---------------------------------------------------------------------------------------------
// Images

Bytes pngChunk(const char* type, const Bytes& data) {
  Bytes out;
  putBe32(out, uint32_t(data.size()));
  const Bytes body = std::string(type, 4) + data;
  out += body;
  putBe32(out, crc32(body));
  return out;
}

Bytes zlib(const Bytes& raw) {
  int length = 0;
  unsigned char* compressed = stbi_zlib_compress(
      reinterpret_cast<unsigned char*>(const_cast<char*>(raw.data())), int(raw.size()), &length, 8);
  Bytes out(reinterpret_cast<const char*>(compressed), size_t(length));
  STBIW_FREE(compressed);
  return out;
}

// A PNG from filtered scanlines: `raw` holds, per row, a filter byte then the row's bytes.
Bytes png(uint32_t width, uint32_t height, int bit_depth, int colour_type, const Bytes& raw,
          const Bytes& extra_chunks = "") {
  Bytes ihdr;
  putBe32(ihdr, width);
  putBe32(ihdr, height);
  ihdr += char(bit_depth);
  ihdr += char(colour_type);
  ihdr += std::string(3, '\0');
  return "\x89PNG\r\n\x1a\n" + pngChunk("IHDR", ihdr) + extra_chunks + pngChunk("IDAT", zlib(raw)) +
         pngChunk("IEND", "");
}

std::vector<uint8_t> pattern(int width, int height, int channels) {
  std::vector<uint8_t> pixels(size_t(width * height * channels));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < channels; ++c)
        pixels[size_t((y * width + x) * channels + c)] = uint8_t((x * 37 + y * 11 + c * 80) & 0xff);
  return pixels;
}

void appendToString(void* context, void* data, int size) {
  static_cast<Bytes*>(context)->append(static_cast<const char*>(data), size_t(size));
}

Bytes stbPng(int width, int height, int channels) {
  Bytes out;
  const auto pixels = pattern(width, height, channels);
  stbi_write_png_to_func(appendToString, &out, width, height, channels, pixels.data(),
                         width * channels);
  return out;
}
Bytes stbJpeg(int width, int height, int channels, int quality) {
  Bytes out;
  const auto pixels = pattern(width, height, channels);
  stbi_write_jpg_to_func(appendToString, &out, width, height, channels, pixels.data(), quality);
  return out;
}
Bytes stbBmp(int width, int height, int channels) {
  Bytes out;
  const auto pixels = pattern(width, height, channels);
  stbi_write_bmp_to_func(appendToString, &out, width, height, channels, pixels.data());
  return out;
}
Bytes stbTga(int width, int height, int channels, bool rle) {
  Bytes out;
  const auto pixels = pattern(width, height, channels);
  stbi_write_tga_with_rle = rle ? 1 : 0;
  stbi_write_tga_to_func(appendToString, &out, width, height, channels, pixels.data());
  return out;
}

// A BITMAPINFOHEADER BMP header (54 bytes) for `bpp` bits per pixel, with `data_size` bytes of
// pixels said to follow.
Bytes bmpHeader(int32_t width, int32_t height, uint16_t bpp, uint32_t data_size) {
  Bytes out = "BM";
  putLe32(out, 54 + data_size);
  putLe32(out, 0);
  putLe32(out, 54);
  putLe32(out, 40);
  putLe32(out, uint32_t(width));
  putLe32(out, uint32_t(height));
  putLe16(out, 1);
  putLe16(out, bpp);
  putLe32(out, 0);
  putLe32(out, data_size);
  putLe32(out, 2835);
  putLe32(out, 2835);
  putLe32(out, 0);
  putLe32(out, 0);
  return out;
}

// SOI, a baseline SOF0 segment for one 8-bit component of the given size (all a JPEG header
// parser needs), then EOI.
Bytes jpegWithSize(uint16_t width, uint16_t height) {
  const char segment[] = {'\xff',
                          '\xd8',
                          '\xff',
                          '\xc0',
                          0,
                          11,
                          8,
                          char(height >> 8),
                          char(height & 0xff),
                          char(width >> 8),
                          char(width & 0xff),
                          1,
                          1,
                          0x11,
                          0,
                          '\xff',
                          '\xd9'};
  return Bytes(segment, sizeof segment);
}

void imageFiles() {
  Bytes rows16;  // 4x4 RGB, 16 bits per channel, filter 0 (none)
  for (int y = 0; y < 4; ++y) {
    rows16 += '\0';
    for (int x = 0; x < 4 * 3; ++x) rows16 += Bytes{char(x * 20), char(y * 60)};
  }
  Bytes palette_rows;  // 4x4 palette indices, filters 0..3 in turn
  for (int y = 0; y < 4; ++y) palette_rows += Bytes{char(y), 0, 1, 2, 1};
  seed("image", "rgba_8x8.png", stbPng(8, 8, 4));
  seed("image", "grey_5x3.png", stbPng(5, 3, 1));
  seed("image", "grey_alpha_4x4.png", stbPng(4, 4, 2));
  seed("image", "rgb16_4x4.png", png(4, 4, 16, 2, rows16));
  seed("image", "palette_4x4.png",
       png(4, 4, 8, 3, palette_rows,
           pngChunk("PLTE", Bytes("\xff\0\0\0\xff\0\0\0\xff", 9)) +
               pngChunk("tRNS", Bytes("\x80", 1))));
  seed("image", "rgb_16x16.jpg", stbJpeg(16, 16, 3, 90));
  seed("image", "grey_9x7.jpg", stbJpeg(9, 7, 1, 50));
  seed("image", "rgb_6x5.bmp", stbBmp(6, 5, 3));
  {
    Bytes top_down = bmpHeader(2, -2, 32, 16);
    for (int i = 0; i < 16; ++i) top_down += char(i * 16);
    seed("image", "bgra_2x2_top_down.bmp", top_down);
  }
  seed("image", "rgba_7x3_rle.tga", stbTga(7, 3, 4, true));
  seed("image", "rgb_4x4.tga", stbTga(4, 4, 3, false));
  {
    const Bytes full = stbPng(8, 8, 3);
    seed("image", "truncated.png", full.substr(0, full.size() - 20));
  }

  bad("img_empty.png", "texture", "the file is empty", "");
  bad("img_text.png", "texture", "not a PNG, JPEG, TGA or BMP image",
      "this is a text file, not an image\n");
  {
    // A 1x1 GIF: a format stb could read but polytile does not accept.
    static constexpr char kGif[] =
        "GIF89a\x01\0\x01\0\x80\0\0\0\0\0\xff\xff\xff,\0\0\0\0\x01\0\x01\0\0\x02\x02\x44\x01\0;";
    bad("img_gif.gif", "texture", "not a PNG, JPEG, TGA or BMP image",
        Bytes(kGif, sizeof kGif - 1));
  }
  {
    const Bytes full = stbPng(64, 64, 3);
    bad("img_png_truncated.png", "texture", "truncated", full.substr(0, full.size() / 3));
    // Found by fuzz_image: stb allocates an IDAT chunk's declared length before reading it.
    Bytes idat_length;
    putBe32(idat_length, 0x4c4c4c13);
    bad("img_png_chunk_length_huge.png", "texture", "truncated",
        full.substr(0, 33) + idat_length + "IDAT" + full.substr(41, 40));
  }
  bad("img_png_zero_width.png", "texture", "the image is 0x8 pixels", png(0, 8, 8, 2, ""));
  bad("img_png_huge.png", "texture", "more than the limit of",
      png(100000, 100000, 8, 2, Bytes(64, '\0')));
  bad("img_png_bad_zlib.png", "texture", "truncated or corrupt",
      "\x89PNG\r\n\x1a\n" + png(4, 4, 8, 2, "").substr(8, 25) +
          pngChunk("IDAT", Bytes("\x78\x9c\xff\xff\xff\xff\xff\xff", 8)) + pngChunk("IEND", ""));
  bad("img_png_no_idat.png", "texture", "truncated or corrupt",
      "\x89PNG\r\n\x1a\n" + png(4, 4, 8, 2, "").substr(8, 25) + pngChunk("IEND", ""));
  bad("img_png_bad_bit_depth.png", "texture", "truncated or corrupt",
      png(4, 4, 7, 2, Bytes(4 * 13, '\0')));
  {
    const Bytes full = stbJpeg(32, 32, 3, 90);
    bad("img_jpeg_truncated.jpg", "texture", "truncated or corrupt",
        full.substr(0, full.size() / 2));
  }
  bad("img_jpeg_zero_height.jpg", "texture", "truncated or corrupt", jpegWithSize(16, 0));
  bad("img_jpeg_huge.jpg", "texture", "more than the limit of", jpegWithSize(65535, 65535));
  {
    // Found by fuzz_image: a DHT table whose 16 code counts sum past 256 makes stb_image 2.27
    // write beyond its Huffman table.
    Bytes overflow = stbJpeg(16, 16, 3, 90);
    const size_t dht = overflow.find("\xff\xc4");
    for (size_t k = 0; k < 16; ++k) overflow[dht + 5 + k] = char(0x20);
    bad("img_jpeg_huffman_overflow.jpg", "texture", "more than 256 codes", overflow);
    // Found by fuzz_image next: stb also takes a file starting with fill bytes for a JPEG.
    bad("img_jpeg_fill_bytes_then_huffman_overflow.jpg", "texture", "more than 256 codes",
        "\xff\xff" + overflow);
  }
  bad("img_jpeg_header_only.jpg", "texture", "truncated or corrupt", Bytes("\xff\xd8\xff", 3));
  {
    const Bytes full = stbBmp(16, 16, 3);
    bad("img_bmp_truncated.bmp", "texture", "truncated", full.substr(0, 80));
  }
  bad("img_bmp_zero_width.bmp", "texture", "the image is 0x8 pixels", bmpHeader(0, 8, 24, 0));
  bad("img_bmp_huge.bmp", "texture", "more than the limit of", bmpHeader(1000000, 1000000, 24, 0));
  bad("img_bmp_height_int_min.bmp", "texture", "more than the limit of",
      bmpHeader(4, std::numeric_limits<int32_t>::min(), 24, 64) + Bytes(64, '\x55'));
  bad("img_bmp_bad_bits_per_pixel.bmp", "texture", "truncated or corrupt",
      bmpHeader(4, 4, 7, 64) + Bytes(64, '\x55'));
  {
    Bytes tga = stbTga(16, 16, 3, false);
    bad("img_tga_truncated.tga", "texture", "truncated", tga.substr(0, 40));
    Bytes bad_type = tga.substr(0, 18);
    bad_type[2] = 5;  // no such TGA image type
    bad("img_tga_bad_type.tga", "texture", "not a PNG, JPEG, TGA or BMP image", bad_type);
  }
}

// ---------------------------------------------------------------------------------------------
// Assets

polytile::PolytileAsset smallAsset(glm::ivec3 dims, int tile_size, int gutter) {
  polytile::PolytileAsset asset;
  asset.parameters.resolution = dims.x;
  asset.parameters.correction = "centre-inside";
  asset.parameters.tile_size = tile_size;
  asset.parameters.gutter = gutter;
  asset.parameters.samples = 4;
  asset.parameters.samples_per_axis = 2;
  asset.parameters.synthesis = "quilt";
  asset.parameters.seed = 7;
  asset.mesh = {8, 12, 0x1234};
  asset.grid.origin = glm::dvec3(-1.0);
  asset.grid.cube_size = 0.5;
  asset.grid.dims = dims;
  asset.occupancy = polytile::Occupancy(dims);
  for (uint8_t& solid : asset.occupancy.solid) solid = 1;
  asset.surface = polytile::extractSurface(asset.occupancy);
  asset.tile_size = tile_size;
  asset.gutter = gutter;
  asset.mip_levels = std::countr_zero(unsigned(gutter)) + 1;
  asset.tile_count = 2;
  for (size_t f = 0; f < asset.surface.faces.size(); ++f)
    asset.faces.push_back({uint32_t(f % 2), uint8_t(f % 4)});
  for (int level = 0; level < asset.mip_levels; ++level) {
    const size_t side = size_t(asset.storedSize(level));
    std::vector<uint8_t> texels(asset.tile_count * side * side * 4);
    for (size_t i = 0; i < texels.size(); ++i) texels[i] = uint8_t(i * 7 + size_t(level));
    asset.mip_texels.push_back(std::move(texels));
  }
  return asset;
}

Bytes toBytes(const std::vector<uint8_t>& bytes) {
  return Bytes(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

uint64_t fnv1a(const Bytes& bytes, size_t size) {
  uint64_t hash = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < size; ++i) hash = (hash ^ uint8_t(bytes[i])) * 0x100000001b3ull;
  return hash;
}

// Rewrites the trailing checksum, so a damaged asset reaches the check it is meant for.
Bytes resealed(Bytes bytes) {
  const uint64_t checksum = fnv1a(bytes, bytes.size() - 8);
  std::memcpy(bytes.data() + bytes.size() - 8, &checksum, 8);
  return bytes;
}

// Offsets of fields in an asset serialized from smallAsset(): after the magic (8), version (4),
// resolution (4), cube size (8) and the correction string (4 + 13).
struct AssetLayout {
  size_t dims;         // three int32
  size_t cube_size;    // double
  size_t face_count;   // uint32
  size_t tile_fields;  // tile size, gutter, mip levels (int32), tile count (uint32)
};

AssetLayout layoutOf(const polytile::PolytileAsset& asset) {
  const size_t strings =
      4 + asset.parameters.correction.size() + 4 + asset.parameters.synthesis.size();
  const size_t parameters = 4 + 8 + 4 * 5 + 1 + 8 + strings;
  const size_t header = 8 + 4 + parameters + 24;  // + mesh fingerprint
  AssetLayout layout;
  layout.cube_size = header + 24;
  layout.dims = layout.cube_size + 8;
  layout.face_count = layout.dims + 12 + (asset.occupancy.solid.size() + 7) / 8;
  layout.tile_fields = layout.face_count + 4 + asset.faces.size() * 5;
  return layout;
}

Bytes withField(Bytes bytes, size_t offset, const void* value, size_t size) {
  std::memcpy(bytes.data() + offset, value, size);
  return resealed(bytes);
}

// The same asset in version 1: the current version less its polycube fields (the optimization
// string, the subdivision edge, the count and the positions), which follow the tiles; polytile
// writes the current version only, reads 1 and 2 too. `asset` has no subdivision.
Bytes versionOne(const polytile::PolytileAsset& asset) {
  Bytes bytes = toBytes(polytile::serializeAsset(asset));
  const size_t section =
      4 + asset.optimization.size() + 8 + 8 + 12 * asset.polycube_positions.size();
  bytes.erase(bytes.size() - 8 - section, section);
  const uint32_t version = 1;
  std::memcpy(bytes.data() + 8, &version, 4);
  return resealed(bytes);
}

// Version 2: the current version less the subdivision edge (`asset` has no subdivision).
Bytes versionTwo(const polytile::PolytileAsset& asset) {
  Bytes bytes = toBytes(polytile::serializeAsset(asset));
  const size_t edge = bytes.size() - 8 - 12 * asset.polycube_positions.size() - 8 - 8;
  bytes.erase(edge, 8);
  const uint32_t version = 2;
  std::memcpy(bytes.data() + 8, &version, 4);
  return resealed(bytes);
}

std::vector<uint8_t> fromBytes(const Bytes& bytes) {
  return {bytes.begin(), bytes.end()};
}

void assetFiles() {
  const polytile::PolytileAsset one = smallAsset({1, 1, 1}, 4, 1);
  const Bytes good = toBytes(polytile::serializeAsset(one));
  polytile::parseAsset(polytile::serializeAsset(one), "seed");  // the seed must be valid
  seed("asset", "one_cube.ptl", good);
  polytile::parseAsset(fromBytes(versionOne(one)), "seed");
  seed("asset", "one_cube_v1.ptl", versionOne(one));
  // Polycube coordinates for the 8 vertices of the fingerprint.
  polytile::PolytileAsset bar = smallAsset({3, 1, 2}, 8, 2);
  for (int v = 0; v < 8; ++v)
    bar.polycube_positions.push_back(
        glm::vec3(float(v & 1), float((v >> 1) & 1), float(v >> 2)) * 0.5f - 1.0f);
  bar.optimization = "relax";
  const Bytes bar_bytes = toBytes(polytile::serializeAsset(bar));
  seed("asset", "bar_two_mips.ptl", bar_bytes);
  polytile::parseAsset(polytile::serializeAsset(bar), "seed");
  polytile::parseAsset(fromBytes(versionTwo(bar)), "seed");
  seed("asset", "bar_two_mips_v2.ptl", versionTwo(bar));
  // Positions of a subdivided mesh: 12 vertices (the fingerprint's 8 and 4 midpoints).
  polytile::PolytileAsset subdivided = bar;
  subdivided.subdivision_edge = 0.3;
  subdivided.subdivided = {12, 20, 0x1234};
  for (int v = 8; v < 12; ++v) subdivided.polycube_positions.push_back(glm::vec3(0.25f * float(v)));
  const Bytes subdivided_bytes = toBytes(polytile::serializeAsset(subdivided));
  polytile::parseAsset(polytile::serializeAsset(subdivided), "seed");
  seed("asset", "bar_subdivided.ptl", subdivided_bytes);

  const AssetLayout at = layoutOf(one);
  auto patched32 = [&](size_t offset, int32_t value) {
    return withField(good, offset, &value, sizeof value);
  };
  bad("asset_empty.ptl", "asset", "not a polytile asset", "");
  bad("asset_wrong_magic.ptl", "asset", "not a polytile asset", "POLYTILX" + good.substr(8));
  bad("asset_text.ptl", "asset", "not a polytile asset", "hello, this is not an asset at all\n");
  bad("asset_version_4.ptl", "asset", "asset version 4", patched32(8, 4));
  {
    Bytes flipped = good;
    flipped[good.size() / 2] ^= 0x10;
    bad("asset_checksum_mismatch.ptl", "asset", "checksum mismatch", flipped);
  }
  bad("asset_truncated.ptl", "asset", "truncated", resealed(good.substr(0, good.size() - 60)));
  bad("asset_truncated_in_header.ptl", "asset", "truncated", resealed(good.substr(0, 40)));
  bad("asset_long_string.ptl", "asset", "implausibly long", patched32(24, 1 << 20));
  bad("asset_zero_grid_dimension.ptl", "asset", "grid dimension 0 out of range",
      patched32(at.dims + 4, 0));
  bad("asset_huge_grid_dimension.ptl", "asset", "grid dimension 5000 out of range",
      patched32(at.dims, 5000));
  {
    const double zero = 0.0;
    bad("asset_zero_cube_size.ptl", "asset", "bad cube size",
        withField(good, at.cube_size, &zero, sizeof zero));
  }
  {
    // Found by fuzz_asset: the largest grid the format allows, declared in a file of a few
    // hundred bytes, was allocated (1 GiB) before the file was found too short for it.
    Bytes huge = good;
    for (int axis = 0; axis < 3; ++axis) {
      const int32_t dim = polytile::kMaxGridDim;
      std::memcpy(huge.data() + at.dims + 4 * size_t(axis), &dim, 4);
    }
    bad("asset_max_grid_tiny_file.ptl", "asset", "truncated (occupancy)", resealed(huge));
  }
  {
    Bytes rotation = good;
    rotation[at.face_count + 4 + 4] = 9;  // first face's rotation
    bad("asset_bad_rotation.ptl", "asset", "rotation > 3", resealed(rotation));
    Bytes tile = good;
    tile[at.face_count + 4] = 5;  // first face's tile of 2
    bad("asset_tile_index_out_of_range.ptl", "asset", "tile index out of range", resealed(tile));
  }
  bad("asset_face_count_too_large.ptl", "asset", "truncated (face table)",
      patched32(at.face_count, 1 << 30));
  bad("asset_gutter_not_power_of_two.ptl", "asset", "bad tile size",
      patched32(at.tile_fields + 4, 3));
  // Found by fuzz_asset: 4 * gutter overflowed int in the tile size check.
  bad("asset_gutter_2_pow_30.ptl", "asset", "bad tile size",
      patched32(at.tile_fields + 4, 1 << 30));
  bad("asset_tile_size_over_1024.ptl", "asset", "bad tile size", patched32(at.tile_fields, 2048));
  bad("asset_mip_levels.ptl", "asset", "bad mip level count", patched32(at.tile_fields + 8, 4));
  bad("asset_tile_count_too_large.ptl", "asset", "truncated (tile texels)",
      patched32(at.tile_fields + 12, 1 << 28));
  {
    Bytes trailing = good;
    trailing.insert(trailing.size() - 8, "junk");
    bad("asset_trailing_bytes.ptl", "asset", "unexpected bytes after the polycube positions",
        resealed(trailing));
    Bytes trailing_v1 = versionOne(one);
    trailing_v1.insert(trailing_v1.size() - 8, "junk");
    bad("asset_v1_trailing_bytes.ptl", "asset", "unexpected bytes after the tiles",
        resealed(trailing_v1));
  }
  {
    // The polycube positions: a count that is neither 0 nor the 8 vertices, a NaN, a cut.
    const size_t count_offset = bar_bytes.size() - 8 - 12 * 8 - 8;
    const uint64_t seven = 7;
    bad("asset_polycube_position_count.ptl", "asset",
        "7 polycube positions for a mapped mesh of 8 vertices",
        withField(bar_bytes, count_offset, &seven, sizeof seven));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    bad("asset_polycube_position_nan.ptl", "asset", "polycube position of vertex 2 is not finite",
        withField(bar_bytes, count_offset + 8 + 12 * 2 + 8, &nan, sizeof nan));
    bad("asset_polycube_positions_truncated.ptl", "asset", "truncated (polycube positions)",
        resealed(bar_bytes.substr(0, bar_bytes.size() - 8 - 20) + Bytes(8, '\0')));
    // The subdivision: a negative edge; positions for the mesh, not its 12-vertex subdivision.
    const double negative = -0.5;
    bad("asset_subdivision_edge_negative.ptl", "asset", "subdivision edge out of range",
        withField(bar_bytes, count_offset - 8, &negative, sizeof negative));
    const size_t subdivided_count = subdivided_bytes.size() - 8 - 12 * 12 - 8;
    const uint64_t eight = 8;
    bad("asset_subdivided_position_count.ptl", "asset",
        "8 polycube positions for a mapped mesh of 12 vertices",
        withField(subdivided_bytes, subdivided_count, &eight, sizeof eight));
  }
  {
    // Two cubes in the grid but a face table for one: 6 entries for 10 faces.
    polytile::PolytileAsset mismatch = one;
    mismatch.grid.dims = {2, 1, 1};
    mismatch.occupancy = polytile::Occupancy(mismatch.grid.dims);
    for (uint8_t& solid : mismatch.occupancy.solid) solid = 1;
    bad("asset_face_table_mismatch.ptl", "asset", "does not match the polycube",
        toBytes(polytile::serializeAsset(mismatch)));
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: polytile_make_corpus REPOSITORY_ROOT\n";
    return 2;
  }
  output_root = argv[1];
  fs::create_directories(output_root / "tests/data/bad");
  fs::remove_all(output_root / "tests/fuzz/corpus");
  for (const auto& entry : fs::directory_iterator(output_root / "tests/data/bad"))
    if (entry.path().filename() != "README.md") fs::remove(entry.path());
  manifest.open(output_root / "tests/data/bad/manifest.tsv");
  manifest << "# file\tkind\texpected error substring (generated by tests/fuzz/make_corpus.cpp)\n";
  objFiles();
  gltfFiles();
  imageFiles();
  assetFiles();
  std::cout << "wrote tests/fuzz/corpus/ and tests/data/bad/\n";
  return 0;
}
