// Data layout of the render_* shaders, shared by C++ (host/render/renderer.cpp) and GLSL:
// written once, std140, checked by static_assert in host/render/renderer.cpp.
//
// Descriptor set 0 belongs to the renderer (uniforms + the user's texture). Set 1 is left
// free for the polycell include (shaders/polytile.glsl, compiled with `#define POLYTILE_SET
// 1`), so the polytile shading mode adds one set layout and changes nothing here.
#ifndef POLYTILE_RENDER_LAYOUT_H
#define POLYTILE_RENDER_LAYOUT_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>

namespace polytile::gpu {
using uint = uint32_t;
using vec4 = glm::vec4;
using mat4 = glm::mat4;
#define POLYTILE_CONSTANT inline constexpr
#else
#define POLYTILE_CONSTANT const
#endif

POLYTILE_CONSTANT uint kRenderSet = 0u;          // the renderer's own bindings
POLYTILE_CONSTANT uint kRenderPolytileSet = 1u;  // reserved: the polycell include's bindings

// Set 0 bindings.
POLYTILE_CONSTANT uint kRenderUniformsBinding = 0u;  // uniform RenderUniforms (all stages)
POLYTILE_CONSTANT uint kRenderTextureBinding = 1u;   // sampler2D: the texture with its mips

// Vertex attributes, one tightly packed vec3 binding each (host/render/renderer.cpp).
POLYTILE_CONSTANT uint kRenderPositionLocation = 0u;  // vec3, object space
POLYTILE_CONSTANT uint kRenderNormalLocation = 1u;    // vec3, object space, area-weighted
// vec3, object space: _POLYTILE_POS (DESIGN §4: optimized polycube coordinates), the position
// the polytile modes and the G-buffer map; the renderer binds the positions here when an
// asset has none. render_mesh.vert passes it on at the same varying location.
POLYTILE_CONSTANT uint kRenderPolytilePositionLocation = 2u;

// Colour attachments of the G-buffer pass (render_gbuffer.frag), in attachment order.
POLYTILE_CONSTANT uint kGBufferPositionLocation = 0u;  // RGBA32F: mapped position
                                                       // (_POLYTILE_POS), w = 1
POLYTILE_CONSTANT uint kGBufferDdxLocation = 1u;       // RGBA32F: dFdx(mapped position), w = 0
POLYTILE_CONSTANT uint kGBufferDdyLocation = 2u;       // RGBA32F: dFdy(mapped position), w = 0
POLYTILE_CONSTANT uint kGBufferNormalLocation = 3u;    // RGBA16F: object normal, w = 1
POLYTILE_CONSTANT uint kGBufferTargetCount = 4u;

// Shading constants, the same in the CPU reference (host/render/render_reference.cpp).
POLYTILE_CONSTANT float kTriplanarSharpness = 4.0f;  // weights |n|^k, normalized to sum 1
POLYTILE_CONSTANT float kAmbient = 0.3f;             // lit = albedo * (a + (1 - a) max(n.l, 0))

// One draw's parameters (std140: every member is 16-byte aligned, no padding appears).
struct RenderUniforms {
  mat4 mvp;              // object space -> clip space (Vulkan: y down, depth in [0, 1])
  mat4 model;            // object -> world; identity: the renderer shades in object space
  vec4 camera_position;  // object space, w = 1
  vec4 light_direction;  // object space, unit, pointing towards the light; w = 0
  vec4 texture_params;   // x: texture repeats per object unit (1 / texture_scale);
                         // y: triplanar exponent k; z, w: 0 (lighting is each
                         // pipeline's kLit specialization constant)
  vec4 plain_u;          // Plain: u = dot(plain_u.xyz, p) * texture_params.x
  vec4 plain_v;          // Plain: v = dot(plain_v.xyz, p) * texture_params.x
};

// The deferred shades' input (shade_points.comp, shade_baseline.comp): per covered G-buffer
// pixel three RGBA32F texels of a uniform texel buffer, (p.xyz, dx.x), (dx.yz, dy.xy),
// (dy.z, n.xyz) with p the mapped position, dx and dy its screen derivatives and n the normal.
// A texel buffer rather than a storage buffer: CPU devices read a storage buffer one lane at a
// time, texels with one gather per channel.
POLYTILE_CONSTANT uint kShadeTexelsPerPixel = 3u;

#ifdef __cplusplus
// Packs `pixels` (indices into the planes) in the shade input layout, kShadeTexelsPerPixel
// texels each, into `texels`.
inline void packShadeInput(const vec4* positions, const vec4* ddx, const vec4* ddy,
                           const vec4* normals, const uint* pixels, std::size_t count, vec4* texels) {
  for (std::size_t k = 0; k < count; ++k) {
    const vec4 &p = positions[pixels[k]], &dx = ddx[pixels[k]], &dy = ddy[pixels[k]],
               &n = normals[pixels[k]];
    texels[3 * k + 0] = vec4(p.x, p.y, p.z, dx.x);
    texels[3 * k + 1] = vec4(dx.y, dx.z, dy.x, dy.y);
    texels[3 * k + 2] = vec4(dy.z, n.x, n.y, n.z);
  }
}
}  // namespace polytile::gpu
#else
// The shade input of packed pixel i (kShadeTexelsPerPixel texels from texel 3i).
void unpackShadeInput(samplerBuffer texels, uint i, out vec3 p, out vec3 dx, out vec3 dy, out vec3 n) {
  const vec4 a = texelFetch(texels, int(3u * i)), b = texelFetch(texels, int(3u * i + 1u)),
             c = texelFetch(texels, int(3u * i + 2u));
  p = a.xyz;
  dx = vec3(a.w, b.xy);
  dy = vec3(b.zw, c.x);
  n = c.yzw;
}

// Helpers shared by the render_*.frag shaders (GLSL only).

// Lambert + ambient, applied after texturing when `lit`. `n` (unit) is turned towards the
// eye first, so back faces of open meshes are lit like front faces (the renderer does not
// cull); `to_eye` = camera position - p, `light` = unit direction towards the light.
vec3 renderLight(vec3 albedo, vec3 n, vec3 to_eye, vec3 light, bool lit) {
  if (!lit) return albedo;
  if (dot(n, to_eye) < 0.0) n = -n;
  return albedo * (kAmbient + (1.0 - kAmbient) * max(dot(n, light), 0.0));
}
#endif
#undef POLYTILE_CONSTANT

#endif  // POLYTILE_RENDER_LAYOUT_H
