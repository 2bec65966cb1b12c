#pragma once
// `polytile render`: a mesh drawn with one of polytile's shaders or a baseline, one view or a
// turntable of views side by side (DESIGN §4, §6).
#include <string>
#include <string_view>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"
#include "render/render.h"

namespace polytile {

namespace gpu {
class Context;
}

enum class RenderShader {
  Polytile,    // the asset's Wang tiles through the polycell mapping
  Triplanar,   // the engine baseline (needs the texture)
  Naive,       // the asset's polycube with unmatched tiles: the seam ablation (needs the texture)
  Polycube,    // the tiled polycube itself, in the mesh's view
  Cells,       // cells coloured by class
  Distortion,  // anisotropy heat map
  Borders,     // the tiles with their borders drawn
  Plain,       // one planar fetch: the cost floor (needs the texture)
};
std::string_view renderShaderName(RenderShader shader);
// Throws polytile::Error listing the names for anything else.
RenderShader parseRenderShader(std::string_view name);
bool renderShaderNeedsTexture(RenderShader shader);
// The renderer's mode that draws `shader` (naive and polycube draw ShadingMode::Polytile, with
// other tiles or another mesh).
ShadingMode shadingModeOf(RenderShader shader);

struct RenderViewOptions {
  RenderShader shader = RenderShader::Polytile;
  RenderOptions render;  // size, msaa, camera, lighting; its mode is set from `shader`
  int turntable = 1;     // views at yaw + 360 k / turntable, side by side (1 = one view)
  int threads = 0;       // tile synthesis for the naive tiles
  bool deferred = false;  // polycell shaders: G-buffer + compute mapping (renderDeferred);
                          // needs msaa 1 and gives no GPU frame times
  bool raw_positions = false;  // true: map the raw positions even when the asset has polycube
                               // coordinates (PolytileAsset::polycube_positions)
};

struct RenderViewResult {
  Image image;  // turntable * width x height
  std::vector<double> gpu_frame_ms;  // of every view's frames
  uint64_t polycell_bytes = 0;       // device memory of the tables and tiles
  // Whether the mapping used the asset's polycube coordinates: a polycell shader on the mesh
  // (not the polycube shader, which draws the polycube itself), an asset that has them, and
  // raw_positions off.
  bool optimized_coordinates = false;
};

// Renders `mesh` (the mesh the asset was built from) with `asset`, mapping the asset's polycube
// coordinates where it has them; `texture` is needed by the shaders that sample it
// (renderShaderNeedsTexture), else may be null. Throws polytile::Error for a mesh that is not
// the asset's, a missing texture, bad sizes (turntable in [1, 64]).
RenderViewResult renderView(gpu::Context& context, const Mesh& mesh, const PolytileAsset& asset,
                            const Image* texture, const RenderViewOptions& options);

// The deferred path (DESIGN §4): the renderer's G-buffer pass, then the polycell mapping of
// every pixel in a compute pass (GpuPolycellMapper::shade), composed over the background.
// Same image as renderer.render(options) in ShadingMode::Polytile up to rounding, polytile
// positions included (the G-buffer holds the mapped position; lighting sees it only in the
// eye-facing test of the normal); msaa must be 1. `mesh` is the renderer's mesh (for the
// default framing).
class Renderer;
class GpuPolycellMapper;
Image renderDeferred(Renderer& renderer, GpuPolycellMapper& mapper, const Mesh& mesh, const RenderOptions& options);

// The polycube surface of an asset as a triangle mesh in the mesh's object space.
Mesh polycubeMesh(const PolytileAsset& asset);

}  // namespace polytile
