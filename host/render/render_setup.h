#pragma once
// What the GPU renderer and its CPU reference both derive from the mesh and the options:
// option checks, camera matrices, shading parameters, vertex normals and the texture's mip
// chain. No Vulkan: this is half of the readable spec of the renderer.
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "core/mesh.h"
#include "io/image_io.h"
#include "render/render.h"

namespace polytile {

// Throws polytile::Error, naming `what` ("render") and the option, for values no device could
// render: sizes below 1 or above kMaxRenderDimension, msaa not 1/2/4/8, frames outside
// [1, 10000], non-finite numbers, pitch outside [-89, 89], fov outside [1, 170], negative
// distance or texture_scale, background outside [0, 1]. Device limits are checked by the
// Renderer.
void checkRenderOptions(const RenderOptions& options, std::string_view what);
inline constexpr int kMaxRenderDimension = 1 << 16;  // beyond any device's framebuffer
inline constexpr int kMaxRenderFrames = 10000;

// Camera and shading parameters in object space (the renderer shades in object space, so
// the model matrix is the identity).
struct RenderView {
  glm::dmat4 view{1.0};          // object -> eye (right-handed, looking down -z, y up)
  glm::dmat4 projection{1.0};    // eye -> Vulkan clip space (y down, depth in [0, 1])
  glm::dmat4 mvp{1.0};           // projection * view
  glm::dvec3 eye{0.0};           // camera position
  glm::dvec3 light{0.0};         // unit direction towards the light: from the upper left
                                 // behind the viewer, fixed to the camera
  double texture_frequency = 1;  // texture repeats per object unit (1 / texture_scale)
  // Plain: uv = (dot(plain_u, p), dot(plain_v, p)) * texture_frequency, the plane of the
  // bounding box's two largest extents; v runs down +y when y is one of them (upright).
  glm::dvec3 plain_u{1, 0, 0}, plain_v{0, 0, 1};
};

// The view for a mesh with bounding box `bounds` (non-empty). Precondition: options passed
// checkRenderOptions.
RenderView makeRenderView(const Bounds& bounds, const RenderOptions& options);

// sRGB transfer functions (IEC 61966-2-1), on [0, 1].
double srgbToLinear(double encoded);
double linearToSrgb(double linear);
// round(linearToSrgb(clamp(linear, 0, 1)) * 255).
uint8_t encodeSrgb8(double linear);

// Level 0 is `texture`; each next level halves both sizes (rounding down, at least 1) down to
// 1 x 1, each texel the area-weighted box average of the texels it covers, in linear light
// (RGB decoded from sRGB; alpha linear). Precondition: a non-empty, well-formed image.
std::vector<Image> mipChain(const Image& texture);

// Throws polytile::Error (naming `what`) unless the image is non-empty and holds
// width * height * 4 bytes.
void checkTexture(const Image& texture, std::string_view what);

}  // namespace polytile
