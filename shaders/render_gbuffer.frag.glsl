// The deferred path's raster half (DESIGN §4): the mapped position (_POLYTILE_POS, which is
// the object-space position when the asset has no polycube coordinates), its screen
// derivatives and the normal per pixel, for a compute pass to map as render_polytile.frag
// does. Fine derivatives: differences within the pixel's own row / column of its 2x2 quad,
// the footprint textureGrad will want. The normal's w says whether the pixel's triangle may
// need the thin-part blend (kThinParts), so the shade can take the pixels that cannot without it.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

// false: the triangles drawn cannot need the thin-part blend (Renderer::setThinPartTriangles).
layout(constant_id = 0) const bool kThinParts = true;

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
layout(location = kRenderPolytilePositionLocation) in vec3 polytile_position;

layout(location = kGBufferPositionLocation) out vec4 out_position;
layout(location = kGBufferDdxLocation) out vec4 out_ddx;
layout(location = kGBufferDdyLocation) out vec4 out_ddy;
layout(location = kGBufferNormalLocation) out vec4 out_normal;

void main() {
  const float length_n = length(object_normal);
  const vec3 n = length_n > 0.0 ? object_normal / length_n : vec3(0.0, 1.0, 0.0);
  out_position = vec4(polytile_position, 1.0);
  out_ddx = vec4(dFdxFine(polytile_position), 0.0);
  out_ddy = vec4(dFdyFine(polytile_position), 0.0);
  out_normal = vec4(n, kThinParts ? 1.0 : 0.0);
}
