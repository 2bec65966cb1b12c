#pragma once
// The headless renderer (DESIGN §4 "Two rendering paths", §6 baselines): a mesh drawn
// offscreen with a UV-free shading mode, read back as an Image, timed with GPU timestamps;
// and the first half of the deferred path, a G-buffer of object-space positions and their
// screen derivatives. No window system is involved.
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include "core/mesh.h"
#include "io/image_io.h"

namespace polytile {

namespace gpu {
class Context;
}
class PolycellResources;
enum class TriangleCase : uint8_t;  // mapping/polycell_map.h

enum class ShadingMode {
  Plain,      // object-space planar projection on the bounding box's largest plane, one fetch:
              // the cost floor
  Triplanar,  // three axis projections blended by |n|^4: the engine baseline (DESIGN §6)
  Normals,    // debug: the stored bytes are object-space normal * 0.5 + 0.5
  // The polycell mapping (shaders/polytile.glsl); these need Renderer::setPolycell.
  Polytile,     // the Wang tiles: polytile's own shading
  Cells,        // debug: cells coloured by class, fallback cells darker
  Distortion,   // debug: anisotropy of surface -> tile as a heat map (blue 1, red >= 4)
  TileBorders,  // the tiles with their borders drawn
};
inline bool isPolycellMode(ShadingMode mode) {
  return mode == ShadingMode::Polytile || mode == ShadingMode::Cells || mode == ShadingMode::Distortion ||
         mode == ShadingMode::TileBorders;
}
// render_polytile.frag's view constant of a polycell mode: 0 tiles, 1 cells, 2 distortion,
// 3 tile borders.
inline uint32_t polycellView(ShadingMode mode) {
  switch (mode) {
    case ShadingMode::Cells: return 1;
    case ShadingMode::Distortion: return 2;
    case ShadingMode::TileBorders: return 3;
    default: return 0;
  }
}

// An orbit camera around the centre of the mesh's bounding box, y up.
struct Camera {
  double yaw_degrees = 30;    // about +y, from +z towards +x
  double pitch_degrees = 20;  // above the horizon, in [-89, 89]
  double distance = 0;        // eye to bounding-box centre, object units; 0 = frame the
                              // bounding sphere (it fills the smaller image dimension)
  double fov_degrees = 40;    // vertical field of view, in [1, 170]
};

struct RenderOptions {
  int width = 1280, height = 720;  // pixels, each in [1, device limit]
  int msaa = 1;                    // samples per pixel: 1, 2, 4 or 8, as the device supports
  ShadingMode mode = ShadingMode::Triplanar;
  bool lit = true;  // a fixed directional light + ambient, so shape reads; false = unlit
                    // (measurements compare texture colours)
  Camera camera;
  glm::vec4 background{0.08f, 0.08f, 0.09f, 1};  // sRGB-encoded RGB (as a colour picker
                                                 // shows it), linear alpha; each in [0, 1]
  double texture_scale = 0;  // object units per texture repeat; 0 = 1/8 of the bounding box
                             // diagonal
  bool mipmaps = true;       // false: sample mip level 0 only, bilinear (as the CPU reference does)
  int frames = 1;            // renders of the same image, in [1, 10000], each timed separately
  // Frame (and scale the texture to) this box instead of the mesh's own bounds: renders of
  // different meshes of one model (the mesh, its polycube) then share one view.
  std::optional<Bounds> frame_bounds;
};

struct RenderResult {
  Image image;  // width x height, sRGB, top row first (like a PNG); the mesh has alpha 1
  // GPU time of each frame's render pass (timestamps before and after it), milliseconds;
  // empty when the queue has no timestamp support.
  std::vector<double> gpu_frame_ms;
};

// Object-space surface attributes per pixel, rows top first; what the deferred path's compute
// pass maps (DESIGN §4). Uncovered pixels hold zeros.
struct GBuffer {
  int width = 0, height = 0;
  std::vector<glm::vec4> position;  // xyz: the mapped position at the pixel centre, w = 1: the
                                    // polytile position attribute (setPolytilePositions)
                                    // when set, else the object-space position
  std::vector<glm::vec4> ddx, ddy;  // xyz: its change per pixel to the right / downwards
                                    // (dFdxFine, dFdyFine), w = 0
  std::vector<glm::vec4> normal;    // xyz: unit object-space normal (16-bit float), w = 1
  std::vector<uint8_t> coverage;    // 1 where the mesh covers the pixel centre, else 0
  // The case of the pixel's triangle (Renderer::setTriangleCases; ThinPart without it and on
  // uncovered pixels), for the shade's split (GpuPolycellMapper::ShadeInput::cases).
  std::vector<TriangleCase> cases;
  double gpu_ms = 0;                // GPU time of the pass (0 without timestamps)
};

// GPU resources for drawing one mesh with one texture: vertex buffers with area-weighted
// normals, the texture with its mip chain (built on the host in linear light), pipelines
// (built on first use per mode and sample count, through the context's pipeline cache) and
// the last size's render targets (a set for forward renders, one for G-buffer passes). Keep
// one for repeated renders (viewer, benchmarks); renderMesh and renderGBuffer are the one-shot
// forms. Must not outlive `context`; not thread-safe (neither is the Context).
class Renderer {
 public:
  // Throws polytile::Error when the mesh fails validateMesh or the texture is malformed
  // (empty, wrong byte count, larger than the device's image limit). An empty texture
  // ({}) is allowed: only modes that sample it (Plain, Triplanar) then throw.
  Renderer(gpu::Context& context, const Mesh& mesh, const Image& texture);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders into an R8G8B8A8_SRGB colour + D32 depth target (resolving MSAA) and reads the
  // image back. Throws polytile::Error, naming the option and the limit, for a 0 or
  // too large size, a sample count the device lacks, non-finite or out-of-range camera,
  // scale, background or frame count; VulkanError when the device fails.
  RenderResult render(const RenderOptions& options);

  // For a caller that presents the image itself (the viewer): records the render of
  // `options` (options.frames ignored) into `command_buffer`, which the caller submits, and
  // returns the colour image it draws (options.width x height, R8G8B8A8_SRGB, one sample),
  // which is in VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL with its writes made available to the
  // transfer stage once the commands have run. The image stays valid until a call with
  // another size or sample count. The previously recorded frame must have completed (the
  // uniforms are rewritten now). Throws like render().
  VkImage recordRender(VkCommandBuffer command_buffer, const RenderOptions& options);
  // GPU time of the last rendered or recorded frame's render pass, in milliseconds (waits
  // for it); nullopt when the queue has no timestamps.
  std::optional<double> lastGpuFrameMs();

  // The polycell include's resources for the polytile modes (bound as set 1). They must
  // outlive the Renderer's use of them; nullptr detaches.
  void setPolycell(const PolycellResources* resources);

  // Optimized polycube coordinates (_POLYTILE_POS, PolytileAsset::polycube_positions): one
  // object-space position per mesh vertex, which the polytile modes and the G-buffer map
  // instead of the vertex's own position (lighting and the other modes keep the real one).
  // Copied to the device (waits). An empty span returns to the raw positions. Throws
  // polytile::Error when the count is not the mesh's vertex count or a value is not finite.
  void setPolytilePositions(std::span<const glm::vec3> positions);
  // Per triangle, its TriangleCase (triangleCases of the tables and positions drawn): the
  // polycell modes draw each case with a pipeline specialized to it, cheapest first (the same
  // image; markedly faster on CPU devices), except with MSAA, whose pixel centres may lie
  // outside their triangle; the G-buffer marks each pixel's case (GBuffer::cases) for the
  // deferred shade. Empty: every triangle ThinPart, the pipeline that handles everything (the
  // default). Throws polytile::Error on a size other than the mesh's triangles or a value that
  // is no TriangleCase.
  void setTriangleCases(std::span<const TriangleCase> cases);

  // The G-buffer pass for options.width x options.height with options.camera (the mode,
  // lighting, texture and frames are ignored; msaa must be 1). Throws like render().
  GBuffer renderGBuffer(const RenderOptions& options);
  // The deferred path of the baselines (ShadingMode::Plain or Triplanar), the like-for-like
  // comparison for the polytile deferred path: a compute pass over the covered pixels of
  // `gbuffer` (from renderGBuffer of a Renderer without polytile positions, so it holds the
  // object-space positions) with the forward shader's texture lookup, textureGrad from the
  // G-buffer's derivatives, and its lighting, for options' mode, camera, lighting and
  // mipmaps. Linear RGB per pixel, alpha 1 where covered, zeros elsewhere. Throws
  // polytile::Error for another mode, without a texture, with polytile positions set, or for
  // a G-buffer whose planes differ in size or whose size is not options'.
  std::vector<glm::vec4> shadeGBuffer(const GBuffer& gbuffer, const RenderOptions& options);
  // Host time of the last shadeGBuffer's submissions, submit to fence, in milliseconds: CPU
  // devices' timestamps do not cover compute work (GpuPolycellMapper::lastShadeSubmitMs).
  double lastShadeSubmitMs() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One-shot forms of Renderer::render and Renderer::renderGBuffer (each builds its pipelines:
// hundreds of milliseconds on lavapipe).
RenderResult renderMesh(gpu::Context& context, const Mesh& mesh, const Image& texture,
                        const RenderOptions& options);
GBuffer renderGBuffer(gpu::Context& context, const Mesh& mesh, const RenderOptions& options);

}  // namespace polytile
