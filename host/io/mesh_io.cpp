#include "io/mesh_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <tiny_gltf.h>
#include <tiny_obj_loader.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "io/file_bytes.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

constexpr uint64_t kMaxU64 = std::numeric_limits<uint64_t>::max();

// ---------------------------------------------------------------------------------------------
// Small helpers

// Library diagnostics are multi-line and may quote raw file bytes; an Error carries one
// printable line.
std::string firstLine(std::string_view text) {
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back())))
      line.remove_suffix(1);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.front())))
      line.remove_prefix(1);
    if (line.rfind("[json.exception.", 0) == 0 && line.find("] ") != std::string_view::npos)
      line.remove_prefix(line.find("] ") + 2);
    if (!line.empty()) {
      std::string out;
      for (const char c : line.substr(0, 200)) {
        const auto u = static_cast<unsigned char>(c);
        out += u < 0x20 || u >= 0x7f ? '?' : c;
      }
      return out;
    }
    start = end + 1;
  }
  return "no details given";
}

// Text from a file quoted into a message: control characters would break the one-line rule.
std::string printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 80)) out += std::iscntrl(static_cast<unsigned char>(c)) ? '?' : c;
  if (text.size() > 80) out += "...";
  return out;
}
std::string inQuotes(std::string_view text) {
  return "'" + printable(text) + "'";
}

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// a + b * c without wrapping; false on overflow.
bool mulAdd(uint64_t a, uint64_t b, uint64_t c, uint64_t* out) {
  if (c != 0 && b > (kMaxU64 - a) / c) return false;
  *out = a + b * c;
  return true;
}


uint32_t readLe32(const unsigned char* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
uint16_t readLe16(const unsigned char* p) {
  return uint16_t(p[0] | p[1] << 8);
}

// ---------------------------------------------------------------------------------------------
// OBJ

bool isObjSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

// tinyobj turns coordinates it cannot parse ("nan", "inf") into 0 and overflowing ones into
// inf without a word, so every vertex line is checked here before its result is trusted.
void checkObjVertexLines(std::string_view text, const std::string& what) {
  size_t line_number = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    // Lines end at \n, \r\n or a lone \r, as tinyobj reads them.
    size_t end = text.find_first_of("\r\n", pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    if (end + 1 < text.size() && text[end] == '\r' && text[end + 1] == '\n') ++pos;
    ++line_number;
    size_t i = 0;
    while (i < line.size() && isObjSpace(line[i])) ++i;
    if (i + 1 >= line.size() || line[i] != 'v' || !isObjSpace(line[i + 1])) continue;
    i += 2;
    for (int axis = 0; axis < 3; ++axis) {
      while (i < line.size() && isObjSpace(line[i])) ++i;
      size_t token_end = i;
      while (token_end < line.size() && !isObjSpace(line[token_end])) ++token_end;
      const std::string_view token = line.substr(i, token_end - i);
      const std::string where = what + ": line " + std::to_string(line_number) + ": ";
      if (token.empty()) throw Error(where + "a vertex needs three coordinates");
      // from_chars rejects a leading '+', which OBJ writers sometimes emit.
      std::string_view number = token;
      if (number.size() > 1 && number[0] == '+' && number[1] != '-') number.remove_prefix(1);
      double value = 0.0;
      const auto [ptr, error] =
          std::from_chars(number.data(), number.data() + number.size(), value);
      if (error == std::errc::result_out_of_range)
        throw Error(where + "vertex coordinate " + inQuotes(token) + " is out of range");
      if (error != std::errc() || ptr != number.data() + number.size())
        throw Error(where + "vertex coordinate " + inQuotes(token) + " is not a number");
      if (!std::isfinite(value))
        throw Error(where + "vertex coordinate " + inQuotes(token) + " is not finite");
      if (std::fabs(value) > double(std::numeric_limits<float>::max()))
        throw Error(where + "vertex coordinate " + inQuotes(token) + " overflows a 32-bit float");
      i = token_end;
    }
  }
}

// tinyobj converts a `vw` (skin weight) line's joint id from float to int unchecked (undefined
// for 1e38); polytile ignores skin weights, so such lines are made comments first.
std::string withoutSkinWeights(const std::string& text) {
  std::string out = text;
  for (size_t pos = 0; pos < out.size();) {
    size_t i = pos;
    while (i < out.size() && (out[i] == ' ' || out[i] == '\t')) ++i;
    if (i + 2 < out.size() && out[i] == 'v' && out[i + 1] == 'w' &&
        (out[i + 2] == ' ' || out[i + 2] == '\t'))
      out[i] = '#';
    const size_t end = out.find_first_of("\r\n", pos);
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return out;
}

Mesh loadObj(const std::string& original, const std::string& what) {
  checkObjVertexLines(original, what);
  const std::string text = withoutSkinWeights(original);
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  // From a string, so no .mtl file is opened: materials do not matter here.
  if (!reader.ParseFromString(text, std::string(), config))
    throw Error(what + ": malformed OBJ: " +
                firstLine(reader.Error().empty() ? reader.Warning() : reader.Error()));
  // tinyobj drops polygons with out-of-range corners and only warns.
  if (reader.Warning().find("invalid vertex index") != std::string::npos)
    throw Error(what + ": a face uses a vertex index outside the file's vertices");

  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const size_t vertex_count = attrib.vertices.size() / 3;
  if (vertex_count > std::numeric_limits<uint32_t>::max())
    throw Error(what + ": more than 2^32 vertices");
  Mesh mesh;
  mesh.positions.resize(vertex_count);
  for (size_t v = 0; v < vertex_count; ++v)
    mesh.positions[v] =
        glm::vec3(attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2]);

  size_t face_number = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const tinyobj::mesh_t& faces = shape.mesh;
    size_t offset = 0;
    for (const unsigned int corners : faces.num_face_vertices) {
      ++face_number;
      if (offset + corners > faces.indices.size())
        throw Error(what + ": malformed OBJ: face " + std::to_string(face_number) +
                    " runs past tinyobj's index list");
      auto corner = [&](size_t k) -> uint32_t {
        const int index = faces.indices[offset + k].vertex_index;
        if (index < 0)
          throw Error(what + ": triangle " + std::to_string(face_number) +
                      " uses a relative vertex index reaching before the first vertex");
        if (static_cast<size_t>(index) >= vertex_count)
          throw Error(what + ": triangle " + std::to_string(face_number) + " uses vertex " +
                      std::to_string(int64_t(index) + 1) + " but the file has " +
                      std::to_string(vertex_count) + " vertices");
        return static_cast<uint32_t>(index);
      };
      // Triangulation leaves triangles; fan anything else rather than trust that.
      for (size_t k = 2; k < corners; ++k)
        mesh.triangles.emplace_back(corner(0), corner(k - 1), corner(k));
      offset += corners;
    }
  }
  if (mesh.triangles.empty()) {
    std::string message = what + ": the file has no triangles (no faces)";
    if (!reader.Warning().empty()) message += " (" + firstLine(reader.Warning()) + ")";
    throw Error(message);
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// glTF container and JSON checks (before tinygltf sees the file)

constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

struct GlbView {
  std::string_view json;
  const char* original = nullptr;
  uint32_t size = 0;    // bytes of data() that tinygltf parses
  std::string rebuilt;  // replaces the original when the container had to be rewritten
  const unsigned char* data() const {
    return reinterpret_cast<const unsigned char*>(rebuilt.empty() ? original : rebuilt.data());
  }
};

// tinygltf's own GLB checks miss the BIN chunk header when testing its length, so a crafted
// file could make it read past the end; everything is checked here first.
GlbView parseGlb(const std::string& bytes, const std::string& what) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const uint64_t size = bytes.size();
  if (size >= 4 && std::memcmp(p, "glTF", 4) != 0)
    throw Error(what + ": not a binary glTF file (no 'glTF' magic)");
  if (size < 12)
    throw Error(what + ": truncated GLB: " + std::to_string(size) +
                " bytes, shorter than the 12-byte header");
  if (readLe32(p + 4) != 2)
    throw Error(what + ": GLB container version " + std::to_string(readLe32(p + 4)) +
                " is not supported (only 2)");
  const uint64_t length = readLe32(p + 8);
  if (length > size)
    throw Error(what + ": truncated GLB: the header declares " + std::to_string(length) +
                " bytes but the file has " + std::to_string(size));
  if (length < 20)
    throw Error(what + ": malformed GLB: declared length " + std::to_string(length) +
                " leaves no room for the JSON chunk");
  const uint64_t json_length = readLe32(p + 12);
  if (readLe32(p + 16) != kChunkJson)
    throw Error(what + ": malformed GLB: the first chunk is not JSON");
  if (json_length == 0 || 20 + json_length > length)
    throw Error(what + ": truncated GLB: the JSON chunk (" + std::to_string(json_length) +
                " bytes) runs past the declared end");
  GlbView view;
  view.json = std::string_view(bytes.data() + 20, json_length);
  view.original = bytes.data();
  view.size = static_cast<uint32_t>(length);
  const uint64_t next = 20 + json_length;
  if (next == length) return view;
  if (next + 8 > length)
    throw Error(what + ": truncated GLB: incomplete chunk header at byte " + std::to_string(next));
  const uint64_t chunk_length = readLe32(p + next);
  if (next + 8 + chunk_length > length)
    throw Error(what + ": truncated GLB: a chunk of " + std::to_string(chunk_length) +
                " bytes at byte " + std::to_string(next) + " runs past the declared end");
  if (readLe32(p + next + 4) == kChunkBin) {
    if (chunk_length % 4 != 0)
      throw Error(what + ": malformed GLB: the BIN chunk length " + std::to_string(chunk_length) +
                  " is not a multiple of 4");
    return view;
  }
  // An unknown second chunk means there is no BIN chunk (it must come second); tinygltf
  // would reject it, so hand it the header and JSON alone.
  view.rebuilt.assign(bytes.data(), static_cast<size_t>(next));
  const auto new_length = static_cast<uint32_t>(next);
  for (int b = 0; b < 4; ++b)
    view.rebuilt[8 + b] = static_cast<char>((new_length >> (8 * b)) & 0xff);
  view.size = new_length;
  return view;
}

// Extensions that only touch materials, textures, lights or metadata cannot change the mesh;
// anything else that is required (compression, instancing, unknown) is refused.
bool extensionIsHarmless(std::string_view name) {
  if (name == "KHR_mesh_quantization") return true;  // decoded here
  for (std::string_view prefix : {"KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_",
                                  "KHR_lights_", "EXT_lights_", "KHR_xmp"})
    if (name.substr(0, prefix.size()) == prefix) return true;
  return false;
}

std::string percentDecode(std::string_view text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() &&
        std::isxdigit(static_cast<unsigned char>(text[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(text[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(text.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

// A relative URI that never climbs above the model's folder.
bool uriStaysInFolder(std::string_view uri) {
  const std::string path = percentDecode(uri);
  if (path.empty() || path[0] == '/' || path[0] == '\\') return false;
  const size_t colon = path.find(':');
  if (colon != std::string::npos && path.find_first_of("/\\") > colon) return false;  // scheme, C:
  int depth = 0;
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find_first_of("/\\", start);
    if (end == std::string::npos) end = path.size();
    const std::string_view part(path.data() + start, end - start);
    if (part == "..") {
      if (--depth < 0) return false;
    } else if (!part.empty() && part != ".") {
      ++depth;
    }
    start = end + 1;
  }
  return true;
}

const nlohmann::json* member(const nlohmann::json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

uint64_t jsonUnsigned(const nlohmann::json* value, uint64_t fallback) {
  if (value == nullptr) return fallback;
  if (value->is_number_unsigned()) return value->get<uint64_t>();
  if (value->is_number_integer() && value->get<int64_t>() >= 0) return value->get<uint64_t>();
  return kMaxU64;  // makes any range check below fail
}

// tinygltf converts `extras` recursively, so absurdly nested JSON would overflow the stack.
constexpr int kMaxJsonDepth = 128;

int jsonNestingDepth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

// Checks on the raw JSON: tinygltf would fail on Draco files with a confusing message, and
// its image path indexes buffers without a range check.
void checkGltfJson(std::string_view json_text, const std::string& what) {
  if (jsonNestingDepth(json_text) > kMaxJsonDepth)
    throw Error(what + ": malformed glTF JSON: nested more than " + std::to_string(kMaxJsonDepth) +
                " levels deep");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json_text.begin(), json_text.end());
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": malformed glTF JSON: " + firstLine(e.what()));
  }
  if (!doc.is_object()) throw Error(what + ": malformed glTF: the JSON is not an object");

  if (const nlohmann::json* required = member(doc, "extensionsRequired"); required != nullptr) {
    if (!required->is_array()) throw Error(what + ": malformed glTF: extensionsRequired");
    for (const nlohmann::json& name : *required) {
      if (!name.is_string()) throw Error(what + ": malformed glTF: extensionsRequired");
      if (!extensionIsHarmless(name.get<std::string>()))
        throw Error(what + ": requires extension " + printable(name.get<std::string>()) +
                    ", which polytile cannot decode");
    }
  }

  const nlohmann::json* buffers = member(doc, "buffers");
  if (buffers != nullptr && buffers->is_array())
    for (size_t b = 0; b < buffers->size(); ++b) {
      const nlohmann::json* uri = member((*buffers)[b], "uri");
      if (uri == nullptr || !uri->is_string()) continue;
      const std::string& text = uri->get_ref<const std::string&>();
      if (text.rfind("data:", 0) == 0) continue;
      if (!uriStaysInFolder(text))
        throw Error(what + ": buffer " + std::to_string(b) + " uri " + inQuotes(text) +
                    " is not a relative path inside the model's folder");
    }

  const nlohmann::json* images = member(doc, "images");
  const nlohmann::json* views = member(doc, "bufferViews");
  if (images != nullptr && images->is_array())
    for (size_t i = 0; i < images->size(); ++i) {
      const nlohmann::json* view_ref = member((*images)[i], "bufferView");
      if (view_ref == nullptr) continue;
      const std::string bad = what + ": image " + std::to_string(i) + " has a bad bufferView";
      const uint64_t v = jsonUnsigned(view_ref, kMaxU64);
      if (views == nullptr || !views->is_array() || v >= views->size()) throw Error(bad);
      const nlohmann::json& view = (*views)[v];
      const uint64_t b = jsonUnsigned(member(view, "buffer"), kMaxU64);
      if (buffers == nullptr || !buffers->is_array() || b >= buffers->size()) throw Error(bad);
      const uint64_t buffer_length = jsonUnsigned(member((*buffers)[b], "byteLength"), 0);
      const uint64_t offset = jsonUnsigned(member(view, "byteOffset"), 0);
      const uint64_t length = jsonUnsigned(member(view, "byteLength"), kMaxU64);
      if (offset >= buffer_length || length > buffer_length - offset) throw Error(bad);
    }
}

// ---------------------------------------------------------------------------------------------
// tinygltf callbacks

struct FsContext {
  fs::path folder;  // canonical
  uint64_t max_bytes = 0;
};

// Always "exists": the real checks happen in gltfReadFile, and tinygltf would otherwise fall
// back to looking in the current directory.
bool gltfFileExists(const std::string&, void*) {
  return true;
}

std::string gltfExpandPath(const std::string& path, void*) {
  return path;
}

bool gltfReadFile(std::vector<unsigned char>* out, std::string* err, const std::string& file,
                  void* user_data) {
  const auto& context = *static_cast<const FsContext*>(user_data);
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(fs::absolute(file, ec), ec);
  const fs::path relative = ec ? fs::path() : resolved.lexically_relative(context.folder);
  if (relative.empty() || *relative.begin() == "..") {
    *err = "refusing to read outside the model's folder";
    return false;
  }
  if (!fs::is_regular_file(resolved, ec)) {
    *err = "no such file";
    return false;
  }
  const uint64_t size = fs::file_size(resolved, ec);
  if (ec || size > context.max_bytes) {
    *err = ec ? ec.message()
              : "larger than the limit of " + std::to_string(context.max_bytes) + " bytes";
    return false;
  }
  std::ifstream in(resolved, std::ios::binary);
  out->resize(static_cast<size_t>(size));
  if (!in || !in.read(reinterpret_cast<char*>(out->data()), static_cast<std::streamsize>(size))) {
    *err = "cannot read";
    return false;
  }
  return true;
}

bool gltfWriteFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  *err = "writing is disabled";
  return false;
}

// Textures never matter to the mesh: skip decoding images entirely.
bool gltfIgnoreImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;
}

// ---------------------------------------------------------------------------------------------
// glTF geometry

class GltfMeshBuilder {
 public:
  GltfMeshBuilder(const tinygltf::Model& model, const std::string& what,
                  const MeshLoadOptions& options)
      : model_(model), what_(what), options_(options) {}

  Mesh build() {
    if (!model_.scenes.empty()) {
      const int scene = model_.defaultScene == -1 ? 0 : model_.defaultScene;
      if (scene < 0 || static_cast<size_t>(scene) >= model_.scenes.size())
        throw Error(what_ + ": the default scene " + std::to_string(scene) + " does not exist");
      addRoots(model_.scenes[static_cast<size_t>(scene)].nodes);
    } else if (!model_.nodes.empty()) {
      std::vector<bool> is_child(model_.nodes.size(), false);
      for (const tinygltf::Node& node : model_.nodes)
        for (const int child : node.children)
          if (child >= 0 && static_cast<size_t>(child) < is_child.size())
            is_child[static_cast<size_t>(child)] = true;
      std::vector<int> roots;
      for (size_t n = 0; n < model_.nodes.size(); ++n)
        if (!is_child[n]) roots.push_back(static_cast<int>(n));
      addRoots(roots);
    } else {
      for (size_t m = 0; m < model_.meshes.size(); ++m)
        addMesh(static_cast<int>(m), glm::dmat4(1.0));
    }
    if (mesh_.triangles.empty()) {
      std::string reason = "no mesh in the scene";
      if (skipped_primitives_ > 0) reason = "only points, lines or primitives without POSITION";
      throw Error(what_ + ": the file has no triangles (" + reason + ")");
    }
    return std::move(mesh_);
  }

 private:
  void addRoots(const std::vector<int>& roots) {
    std::vector<bool> visited(model_.nodes.size(), false);
    // An explicit stack: a long chain of nodes must not overflow the call stack.
    std::vector<std::pair<int, glm::dmat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it)
      stack.emplace_back(*it, glm::dmat4(1.0));
    while (!stack.empty()) {
      const auto [index, parent] = stack.back();
      stack.pop_back();
      if (index < 0 || static_cast<size_t>(index) >= model_.nodes.size())
        throw Error(what_ + ": the scene refers to node " + std::to_string(index) +
                    ", which does not exist");
      // glTF nodes form trees; a second visit means a cycle or a shared child, either of which
      // could loop forever or multiply the work exponentially.
      if (visited[static_cast<size_t>(index)])
        throw Error(what_ + ": node " + std::to_string(index) +
                    " appears twice in the node hierarchy (a node may have one parent)");
      visited[static_cast<size_t>(index)] = true;
      const tinygltf::Node& node = model_.nodes[static_cast<size_t>(index)];
      const glm::dmat4 world = parent * localTransform(node, index);
      if (node.mesh >= 0) addMesh(node.mesh, world);
      for (auto child = node.children.rbegin(); child != node.children.rend(); ++child)
        stack.emplace_back(*child, world);
    }
  }

  glm::dmat4 localTransform(const tinygltf::Node& node, int index) const {
    const std::string where = what_ + ": node " + std::to_string(index);
    auto check = [&](const std::vector<double>& values, size_t expected, const char* name) {
      if (!values.empty() && values.size() != expected)
        throw Error(where + " has a " + name + " of " + std::to_string(values.size()) +
                    " numbers, not " + std::to_string(expected));
      for (const double v : values)
        if (!std::isfinite(v)) throw Error(where + " has a non-finite " + name);
    };
    check(node.matrix, 16, "matrix");
    if (!node.matrix.empty()) return glm::make_mat4(node.matrix.data());  // both column-major
    check(node.translation, 3, "translation");
    check(node.rotation, 4, "rotation");
    check(node.scale, 3, "scale");
    glm::dmat4 transform(1.0);
    if (!node.translation.empty())
      transform = glm::translate(transform, glm::make_vec3(node.translation.data()));
    if (!node.rotation.empty()) {
      // glTF stores x, y, z, w.
      glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
      const double length = glm::length(q);
      if (!(length > 0.0)) throw Error(where + " has a zero rotation quaternion");
      transform *= glm::mat4_cast(q / length);
    }
    if (!node.scale.empty()) transform = glm::scale(transform, glm::make_vec3(node.scale.data()));
    return transform;
  }

  void addMesh(int mesh_index, const glm::dmat4& transform) {
    if (mesh_index < 0 || static_cast<size_t>(mesh_index) >= model_.meshes.size())
      throw Error(what_ + ": a node uses mesh " + std::to_string(mesh_index) +
                  ", which does not exist");
    const tinygltf::Mesh& mesh = model_.meshes[static_cast<size_t>(mesh_index)];
    // A mirroring transform turns counter-clockwise triangles clockwise.
    const bool flip = glm::determinant(glm::dmat3(transform)) < 0.0;
    for (size_t p = 0; p < mesh.primitives.size(); ++p)
      addPrimitive(
          mesh.primitives[p], transform, flip,
          what_ + ": mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(p));
  }

  void addPrimitive(const tinygltf::Primitive& primitive, const glm::dmat4& transform, bool flip,
                    const std::string& where) {
    const int mode = primitive.mode == -1 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE ||
        mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
      ++skipped_primitives_;
      return;
    }
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        mode != TINYGLTF_MODE_TRIANGLE_FAN)
      throw Error(where + " has unknown mode " + std::to_string(mode));
    const auto position = primitive.attributes.find("POSITION");
    if (position == primitive.attributes.end()) {
      ++skipped_primitives_;
      return;
    }

    const std::vector<glm::vec3> positions = readPositions(position->second, where);
    const uint64_t base = mesh_.positions.size();
    if (base + positions.size() > std::min<uint64_t>(options_.max_vertices, 1ull << 32))
      throw Error(what_ + ": more than " + std::to_string(options_.max_vertices) +
                  " vertices after instancing (the limit)");

    std::vector<uint32_t> indices;
    if (primitive.indices >= 0) {
      indices = readIndices(primitive.indices, where);
      for (size_t k = 0; k < indices.size(); ++k)
        if (indices[k] >= positions.size())
          throw Error(where + ": index " + std::to_string(k) + " is " + std::to_string(indices[k]) +
                      " but there are only " + std::to_string(positions.size()) + " vertices");
    } else {
      indices.resize(positions.size());
      for (size_t k = 0; k < indices.size(); ++k) indices[k] = static_cast<uint32_t>(k);
    }

    std::vector<glm::uvec3> triangles;
    const size_t n = indices.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (n % 3 != 0)
        throw Error(where + ": " + std::to_string(n) + " triangle corners, not a multiple of 3");
      triangles.reserve(n / 3);
      for (size_t k = 0; k + 2 < n; k += 3)
        triangles.emplace_back(indices[k], indices[k + 1], indices[k + 2]);
    } else {
      for (size_t k = 0; k + 2 < n; ++k) {
        glm::uvec3 t = mode == TINYGLTF_MODE_TRIANGLE_FAN
                           ? glm::uvec3(indices[k + 1], indices[k + 2], indices[0])
                           : (k % 2 == 0 ? glm::uvec3(indices[k], indices[k + 1], indices[k + 2])
                                         : glm::uvec3(indices[k], indices[k + 2], indices[k + 1]));
        // Repeated corners are strip restarts, not geometry.
        if (t.x != t.y && t.y != t.z && t.x != t.z) triangles.push_back(t);
      }
    }
    if (mesh_.triangles.size() + triangles.size() > options_.max_triangles)
      throw Error(what_ + ": more than " + std::to_string(options_.max_triangles) +
                  " triangles after instancing (the limit)");

    mesh_.positions.reserve(base + positions.size());
    constexpr double kFloatMax = std::numeric_limits<float>::max();
    // Without a transform the file's values, bit for bit (x * 1 + 0 would turn -0 into +0, and
    // a mesh written by polytile export would no longer be the one its asset fingerprints).
    const bool identity = transform == glm::dmat4(1.0);
    for (const glm::vec3& p : positions) {
      if (identity) {
        mesh_.positions.push_back(p);
        continue;
      }
      const glm::dvec3 q = glm::dvec3(transform * glm::dvec4(glm::dvec3(p), 1.0));
      // Non-finite source values are left for validateMesh, which names the vertex.
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) &&
          !(std::fabs(q.x) <= kFloatMax && std::fabs(q.y) <= kFloatMax &&
            std::fabs(q.z) <= kFloatMax))
        throw Error(where + ": the node transform moves a vertex beyond the 32-bit float range");
      mesh_.positions.emplace_back(q);
    }
    const auto offset = static_cast<uint32_t>(base);
    for (glm::uvec3 t : triangles) {
      if (flip) std::swap(t.y, t.z);
      mesh_.triangles.push_back(t + offset);
    }
  }

  // Bytes of `count` elements, `stride` apart, `offset` bytes into buffer view `view_index`,
  // after checking that every byte lies inside the view and the view inside its buffer.
  const unsigned char* checkedBytes(int view_index, uint64_t offset, uint64_t count,
                                    uint64_t element_size, uint64_t stride,
                                    const std::string& where) const {
    if (view_index < 0 || static_cast<size_t>(view_index) >= model_.bufferViews.size())
      throw Error(where + " uses buffer view " + std::to_string(view_index) +
                  ", which does not exist");
    const tinygltf::BufferView& view = model_.bufferViews[static_cast<size_t>(view_index)];
    const std::string view_name = "buffer view " + std::to_string(view_index);
    if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model_.buffers.size())
      throw Error(where + ": " + view_name + " uses buffer " + std::to_string(view.buffer) +
                  ", which does not exist");
    const std::vector<unsigned char>& data = model_.buffers[static_cast<size_t>(view.buffer)].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      throw Error(where + ": " + view_name + " (" + std::to_string(view.byteLength) +
                  " bytes from byte " + std::to_string(view.byteOffset) +
                  ") runs past the end of its buffer (" + std::to_string(data.size()) + " bytes)");
    uint64_t end = offset;  // one past the last byte read
    if (count > 0 &&
        (!mulAdd(offset, count - 1, stride, &end) || !mulAdd(end, 1, element_size, &end)))
      end = kMaxU64;
    if (end > view.byteLength)
      throw Error(where + ": " + std::to_string(count) + " elements of " +
                  std::to_string(element_size) + " bytes (stride " + std::to_string(stride) +
                  ") from byte " + std::to_string(offset) + " overrun " + view_name + " (" +
                  std::to_string(view.byteLength) + " bytes)");
    return data.data() + view.byteOffset + offset;
  }

  // Elements of an accessor, decoded one by one; absent data reads as zero (T{}) and sparse
  // substitutions are applied on top.
  template <class T, class Decode>
  std::vector<T> readElements(int accessor_index, uint64_t element_size, uint64_t limit,
                              Decode decode, const std::string& where) const {
    const tinygltf::Accessor& accessor = model_.accessors[static_cast<size_t>(accessor_index)];
    if (accessor.count > limit)
      throw Error(where + ": " + std::to_string(accessor.count) +
                  " elements, more than the limit of " + std::to_string(limit));
    std::vector<T> out(accessor.count);
    if (accessor.bufferView >= 0) {
      const size_t declared_stride =
          static_cast<size_t>(accessor.bufferView) < model_.bufferViews.size()
              ? model_.bufferViews[static_cast<size_t>(accessor.bufferView)].byteStride
              : 0;
      const uint64_t stride = declared_stride == 0 ? element_size : declared_stride;
      if (stride < element_size)
        throw Error(where + ": byteStride " + std::to_string(stride) +
                    " is smaller than an element (" + std::to_string(element_size) + " bytes)");
      const unsigned char* bytes = checkedBytes(accessor.bufferView, accessor.byteOffset,
                                                accessor.count, element_size, stride, where);
      for (size_t i = 0; i < out.size(); ++i) out[i] = decode(bytes + i * stride);
    }
    if (accessor.sparse.isSparse) {
      const auto& sparse = accessor.sparse;
      if (sparse.count < 1 || static_cast<uint64_t>(sparse.count) > accessor.count)
        throw Error(where + ": sparse count " + std::to_string(sparse.count) + " is outside 1.." +
                    std::to_string(accessor.count));
      if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0)
        throw Error(where + ": negative sparse byteOffset");
      const int index_type = sparse.indices.componentType;
      const uint64_t index_size = index_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE    ? 1
                                  : index_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? 2
                                  : index_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT   ? 4
                                                                                         : 0;
      if (index_size == 0)
        throw Error(where + ": sparse indices have component type " + std::to_string(index_type) +
                    " (expected an unsigned integer type)");
      const auto count = static_cast<uint64_t>(sparse.count);
      const unsigned char* index_bytes =
          checkedBytes(sparse.indices.bufferView, uint64_t(sparse.indices.byteOffset), count,
                       index_size, index_size, where + " (sparse indices)");
      const unsigned char* value_bytes =
          checkedBytes(sparse.values.bufferView, uint64_t(sparse.values.byteOffset), count,
                       element_size, element_size, where + " (sparse values)");
      for (uint64_t k = 0; k < count; ++k) {
        const uint64_t target = readUnsigned(index_bytes + k * index_size, index_type);
        if (target >= accessor.count)
          throw Error(where + ": sparse index " + std::to_string(target) + " is outside its " +
                      std::to_string(accessor.count) + " elements");
        out[target] = decode(value_bytes + k * element_size);
      }
    }
    return out;
  }

  static uint32_t readUnsigned(const unsigned char* p, int component_type) {
    switch (component_type) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return p[0];
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return readLe16(p);
      default:
        return readLe32(p);
    }
  }

  const tinygltf::Accessor& accessorAt(int index, const std::string& where) const {
    if (index < 0 || static_cast<size_t>(index) >= model_.accessors.size())
      throw Error(where + " uses accessor " + std::to_string(index) + ", which does not exist");
    return model_.accessors[static_cast<size_t>(index)];
  }

  std::vector<glm::vec3> readPositions(int index, const std::string& primitive) const {
    const std::string where = primitive + " POSITION accessor " + std::to_string(index);
    const tinygltf::Accessor& accessor = accessorAt(index, primitive);
    if (accessor.type != TINYGLTF_TYPE_VEC3) throw Error(where + " is not VEC3");
    const int type = accessor.componentType;
    const bool normalized = accessor.normalized;
    // Float, or KHR_mesh_quantization's integer types (normalized or not).
    uint64_t size = 0;
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        size = 4;
        break;
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        size = 1;
        break;
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        size = 2;
        break;
      default:
        throw Error(where + " has component type " + std::to_string(type) +
                    " (expected FLOAT, or BYTE/SHORT types with KHR_mesh_quantization)");
    }
    auto component = [type, normalized](const unsigned char* p) -> float {
      switch (type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
          return std::bit_cast<float>(readLe32(p));
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
          const auto c = static_cast<int8_t>(p[0]);
          return normalized ? std::max(float(c) / 127.0f, -1.0f) : float(c);
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          return normalized ? float(p[0]) / 255.0f : float(p[0]);
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          const auto c = static_cast<int16_t>(readLe16(p));
          return normalized ? std::max(float(c) / 32767.0f, -1.0f) : float(c);
        }
        default: {
          const uint16_t c = readLe16(p);
          return normalized ? float(c) / 65535.0f : float(c);
        }
      }
    };
    return readElements<glm::vec3>(
        index, 3 * size, options_.max_vertices,
        [&](const unsigned char* p) {
          return glm::vec3(component(p), component(p + size), component(p + 2 * size));
        },
        where);
  }

  std::vector<uint32_t> readIndices(int index, const std::string& primitive) const {
    const std::string where = primitive + " index accessor " + std::to_string(index);
    const tinygltf::Accessor& accessor = accessorAt(index, primitive);
    if (accessor.type != TINYGLTF_TYPE_SCALAR) throw Error(where + " is not SCALAR");
    const int type = accessor.componentType;
    const uint64_t size = type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE    ? 1
                          : type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? 2
                          : type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT   ? 4
                                                                           : 0;
    if (size == 0)
      throw Error(where + " has component type " + std::to_string(type) +
                  " (expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT)");
    // A strip of n corners makes n - 2 triangles.
    const uint64_t limit = std::min<uint64_t>(options_.max_triangles, 1ull << 60) * 3 + 2;
    return readElements<uint32_t>(
        index, size, limit, [type](const unsigned char* p) { return readUnsigned(p, type); },
        where);
  }

  const tinygltf::Model& model_;
  const std::string& what_;
  const MeshLoadOptions& options_;
  Mesh mesh_;
  size_t skipped_primitives_ = 0;
};

Mesh loadGltf(const std::string& bytes, const fs::path& path, bool binary, const std::string& what,
              const MeshLoadOptions& options) {
  GlbView glb;
  std::string_view json_text = bytes;
  if (binary) {
    glb = parseGlb(bytes, what);
    json_text = glb.json;
  } else if (bytes.size() > std::numeric_limits<uint32_t>::max()) {
    throw Error(what + ": a .gltf file over 4 GiB is not supported");
  }
  checkGltfJson(json_text, what);

  std::error_code ec;
  FsContext context;
  context.folder = fs::weakly_canonical(fs::absolute(path, ec).parent_path(), ec);
  if (ec) throw Error(what + ": cannot resolve the model's folder: " + ec.message());
  context.max_bytes = options.max_file_bytes;

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(gltfIgnoreImage, nullptr);
  loader.SetFsCallbacks(
      tinygltf::FsCallbacks{gltfFileExists, gltfExpandPath, gltfReadFile, gltfWriteFile, &context});
  tinygltf::Model model;
  std::string err, warn;
  const std::string base_dir = context.folder.string();
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), glb.size, base_dir)
             : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(),
                                          static_cast<unsigned int>(bytes.size()), base_dir);
  if (!ok) throw Error(what + ": cannot load glTF: " + firstLine(err.empty() ? warn : err));
  return GltfMeshBuilder(model, what, options).build();
}

}  // namespace

Mesh loadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  const std::string what =
      printable(path.filename().empty() ? path.string() : path.filename().string());
  const std::string ext = lowerExtension(path);
  if (ext != ".obj" && ext != ".gltf" && ext != ".glb")
    throw Error(what + ": unsupported file type " + inQuotes(ext.empty() ? "(none)" : ext) +
                " (polytile reads .obj, .gltf and .glb)");
  const std::string bytes = readFileBytes(path, what, options.max_file_bytes);
  if (bytes.empty()) throw Error(what + ": the file is empty, so it has no triangles");
  Mesh mesh =
      ext == ".obj" ? loadObj(bytes, what) : loadGltf(bytes, path, ext == ".glb", what, options);
  validateMesh(mesh, what);
  return mesh;
}

}  // namespace polytile
