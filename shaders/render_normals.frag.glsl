// Debug: object-space normals. The attachment is sRGB, so the shader writes the linear value
// whose encoding is n * 0.5 + 0.5: the stored bytes read back as the normal.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
// Unused here (the polytile modes map it); declared so the vertex stage's output is consumed.
layout(location = kRenderPolytilePositionLocation) in vec3 polytile_position;

layout(location = 0) out vec4 out_colour;

vec3 srgbToLinear(vec3 c) {
  return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

void main() {
  const float length_n = length(object_normal);
  const vec3 n = length_n > 0.0 ? object_normal / length_n : vec3(0.0, 1.0, 0.0);
  out_colour = vec4(srgbToLinear(n * 0.5 + 0.5), 1.0);
}
