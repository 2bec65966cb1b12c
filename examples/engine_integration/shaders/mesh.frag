#version 460
#extension GL_GOOGLE_include_directive : require
// The engine's set 0 is its own (empty here); polytile lives in set 1.
#define POLYTILE_SET 1
#include "polytile.glsl"

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
layout(location = 2) in vec3 polytile_position;
layout(location = 0) out vec4 out_colour;

layout(push_constant) uniform Constants {
  mat4 mvp;
  vec4 light;  // xyz: unit direction towards the light; w = 1: unlit (the texture's colours)
} constants;

void main() {
  // Derivatives of the mapped position, never of a tile coordinate.
  const vec4 albedo = polytileTexture(polytile_position, dFdx(polytile_position), dFdy(polytile_position));
  const vec3 n = normalize(object_normal);
  const float diffuse = abs(dot(n, constants.light.xyz));  // two-sided
  out_colour = vec4(constants.light.w > 0.5 ? albedo.rgb : albedo.rgb * (0.25 + 0.75 * diffuse), 1.0);
}
