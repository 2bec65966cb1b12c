#pragma once
// The CPU twin of Renderer::render (no Vulkan): a barycentric rasterizer with a depth test,
// the same camera (render_setup.h) and the same shading formulas, evaluated at pixel centres
// with bilinear fetches from mip level 0. The readable spec of the render_* shaders.
#include <cstdint>
#include <vector>

#include "core/mesh.h"
#include "io/image_io.h"
#include "render/render.h"

namespace polytile {

struct ReferenceRender {
  Image image;                    // as Renderer::render with msaa = 1, mipmaps = false
  std::vector<uint8_t> coverage;  // 1 where a triangle covers the pixel centre
  std::vector<float> depth;       // eye-space depth (clip w) of the visible surface, or +inf
};

// One sample per pixel, at its centre; a pixel is covered when its centre lies inside a
// triangle or on its edge (no tie-breaking rule: the depth test keeps the first of equal
// depths). Triangles are not clipped: ones with a vertex behind the eye are skipped, pixels
// outside the depth range are discarded; the default framing never needs either.
// options.msaa, mipmaps and frames are ignored. Throws polytile::Error as checkRenderOptions
// does, for a texture a sampling mode needs but `texture` lacks, and for an invalid mesh.
ReferenceRender renderMeshReference(const Mesh& mesh, const Image& texture,
                                    const RenderOptions& options);

}  // namespace polytile
