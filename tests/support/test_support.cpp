#include "support/test_support.h"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "io/mesh_io.h"
#include "pipeline/build_pipeline.h"
#include "vk/context.h"

namespace polytile::test {

PolytileAsset buildTestAsset(const Mesh& mesh, const Image& texture, int resolution, int tile_size) {
  BuildOptions options;
  options.polycube.grid.resolution = resolution;
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.tiles.tile_size = tile_size;
  options.tiles.synthesis.method = Synthesis::Quilt;
  return makeAsset(mesh, runBuildPipeline(mesh, texture, options, nullptr), options);
}

CliResult runCli(const std::string& arguments, const std::string& environment) {
  const std::string command = (environment.empty() ? "" : "env " + environment + " ") +
                              std::string(POLYTILE_CLI) + " " + arguments + " 2>&1";
  CliResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t read = 0;
  while ((read = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), read);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::filesystem::path sharedAsset(std::string_view relative) {
  const std::filesystem::path path = std::filesystem::path(POLYTILE_SHARED_ASSETS) / relative;
  if (!std::filesystem::exists(path)) {
    ADD_FAILURE() << "shared asset missing: " << path
                  << " (tests need ../shared/assets beside the repository)";
    throw std::runtime_error("shared asset missing: " + path.string());
  }
  return path;
}

Mesh loadSharedMesh(std::string_view name) {
  return loadMesh(sharedAsset("meshes/" + std::string(name) + ".obj"));
}

std::vector<std::string> sharedMeshNames() {
  const std::filesystem::path dir = sharedAsset("meshes");
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (entry.path().extension() == ".obj") names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

Mesh axisAlignedBox(glm::vec3 lo, glm::vec3 hi) {
  Mesh mesh;
  for (int i = 0; i < 8; ++i)
    mesh.positions.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    mesh.triangles.push_back({q[0], q[1], q[2]});
    mesh.triangles.push_back({q[0], q[2], q[3]});
  }
  return mesh;
}

Mesh tiltedPlate(float thickness, int squares, float tilt_x_degrees, float tilt_y_degrees) {
  Mesh mesh;
  std::map<std::tuple<int, int, int>, uint32_t> index;  // lattice point -> vertex
  const int across = std::max(1, int(std::lround(float(squares) * thickness)));
  const glm::ivec3 steps(squares, squares, across);
  auto vertex = [&](glm::ivec3 p) {
    const auto [it, added] =
        index.emplace(std::tuple(p.x, p.y, p.z), uint32_t(mesh.positions.size()));
    if (added)
      mesh.positions.push_back(glm::vec3(p) / glm::vec3(steps) * glm::vec3(1, 1, thickness) -
                               glm::vec3(0.5f, 0.5f, 0.5f * thickness));
    return it->second;
  };
  // Each face: the axes u, v it spans (u x v outward) and its fixed coordinate.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      if (side == 0) std::swap(u, v);
      for (int i = 0; i < steps[u]; ++i)
        for (int j = 0; j < steps[v]; ++j) {
          glm::ivec3 corner[4];
          for (int k = 0; k < 4; ++k) {
            corner[k][axis] = side * steps[axis];
            corner[k][u] = i + (k == 1 || k == 2);
            corner[k][v] = j + (k >= 2);
          }
          const uint32_t a = vertex(corner[0]), b = vertex(corner[1]), c = vertex(corner[2]),
                         d = vertex(corner[3]);
          mesh.triangles.push_back({a, b, c});
          mesh.triangles.push_back({a, c, d});
        }
    }
  const float cx = std::cos(glm::radians(tilt_x_degrees)),
              sx = std::sin(glm::radians(tilt_x_degrees));
  const float cy = std::cos(glm::radians(tilt_y_degrees)),
              sy = std::sin(glm::radians(tilt_y_degrees));
  for (glm::vec3& p : mesh.positions) {
    p = glm::vec3(p.x, cx * p.y - sx * p.z, sx * p.y + cx * p.z);   // about x
    p = glm::vec3(cy * p.x + sy * p.z, p.y, -sy * p.x + cy * p.z);  // then about y
  }
  return mesh;
}

std::filesystem::path scratchDir(std::string_view name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "polytile-tests" / std::string(name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

namespace {

std::unique_ptr<gpu::Context>& sharedContextStorage() {
  static std::unique_ptr<gpu::Context> context;
  return context;
}

// Fails the running test when the shared context saw validation errors during it (a test
// event listener, so every test is covered without a fixture), and destroys the context at
// the end of the program, before static destructors run.
class ValidationErrorListener : public ::testing::EmptyTestEventListener {
 public:
  void OnTestStart(const ::testing::TestInfo& /*test*/) override { errors_before_ = errors(); }
  void OnTestEnd(const ::testing::TestInfo& /*test*/) override {
    const uint64_t now = errors();
    EXPECT_EQ(now, errors_before_)
        << now - errors_before_ << " Vulkan validation error(s) during this test (see stderr)";
    errors_before_ = now;
  }
  void OnTestProgramEnd(const ::testing::UnitTest& /*unit_test*/) override {
    sharedContextStorage().reset();
  }

 private:
  static uint64_t errors() {
    const auto& context = sharedContextStorage();
    return context ? context->validationErrorCount() : 0;
  }
  uint64_t errors_before_ = 0;  // 0 when the context is created mid-test: creation counts
};

}  // namespace

gpu::Context& sharedContext() {
  std::unique_ptr<gpu::Context>& context = sharedContextStorage();
  if (!context) {
    // Validation on whatever the environment says: tests must never run unvalidated.
    context = std::make_unique<gpu::Context>(gpu::ContextOptions{.validation = true});
    // gtest owns and deletes the listener.
    ::testing::UnitTest::GetInstance()->listeners().Append(new ValidationErrorListener);
  }
  return *context;
}

}  // namespace polytile::test
