#include "support/test_support.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "io/mesh_io.h"

namespace polytile::test {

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

std::filesystem::path scratchDir(std::string_view name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "polytile-tests" / std::string(name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace polytile::test
