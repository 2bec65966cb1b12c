// The deferred path's raster half (DESIGN §4): the mapped position (_POLYTILE_POS, which is
// the object-space position when the asset has no polycube coordinates), its screen
// derivatives and the normal per pixel, for a compute pass to map as render_polytile.frag
// does. Fine derivatives: differences within the pixel's own row / column of its 2x2 quad,
// the footprint textureGrad will want. The normal's w holds the case of the pixel's triangle
// (kCase: TriangleCase in host/mapping/polycell_map.h), so the shade can take each case's
// pixels with a pipeline specialized to it.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

// The TriangleCase of the triangles drawn (Renderer::setTriangleCases); 3, the default, needs
// everything.
layout(constant_id = 0) const uint kCase = 3u;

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
  out_normal = vec4(n, float(kCase));
}
