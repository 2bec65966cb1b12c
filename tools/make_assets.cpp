// polytile_make_assets <out_dir>: writes the bundled demo assets (see asset_generator.h) into
// out_dir. The repository's assets/ folder is regenerated with `build/polytile_make_assets assets`.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "asset_generator.h"
#include "core/atomic_file.h"
#include "core/error.h"

// Static, so these symbols can never clash with another copy of stb in the library.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace {

void appendBytes(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data),
                                             static_cast<size_t>(size));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <out_dir>\n", argv[0]);
    return 2;
  }
  try {
    namespace assets = polytile::assets;
    const std::filesystem::path out_dir = argv[1];
    std::filesystem::create_directories(out_dir);

    const polytile::Mesh mesh = assets::makeDemoMesh();
    const std::filesystem::path mesh_path = out_dir / assets::kDemoMeshFile;
    polytile::writeFileAtomically(mesh_path, assets::demoMeshObj(mesh));

    const int size = assets::kDemoTextureSize;
    const std::vector<uint8_t> pixels = assets::makeDemoTexture(size);
    std::string png;
    if (!stbi_write_png_to_func(appendBytes, &png, size, size, 3, pixels.data(), size * 3))
      throw polytile::Error("could not encode " + std::string(assets::kDemoTextureFile));
    const std::filesystem::path texture_path = out_dir / assets::kDemoTextureFile;
    polytile::writeFileAtomically(texture_path, png);

    std::printf("wrote %s (%zu vertices, %zu triangles)\nwrote %s (%dx%d RGB)\n",
                mesh_path.string().c_str(), mesh.positions.size(), mesh.triangles.size(),
                texture_path.string().c_str(), size, size);
    return 0;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "polytile_make_assets: %s\n", error.what());
    return 1;
  }
}
