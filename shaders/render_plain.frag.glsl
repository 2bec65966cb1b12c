// The cost floor (DESIGN §6): one planar projection of the object-space position on the
// bounding box's largest plane (axes chosen on the host: plain_u, plain_v), one fetch.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

layout(std140, set = kRenderSet, binding = kRenderUniformsBinding) uniform Uniforms {
  RenderUniforms u;
};
layout(set = kRenderSet, binding = kRenderTextureBinding) uniform sampler2D albedo_texture;

// Lit (RenderOptions::lit): a constant, not a uniform, because a CPU device runs both sides of a
// branch, so an unlit frame would light every pixel too (5% of spot's unlit frame on lavapipe).
layout(constant_id = 0) const bool kLit = true;

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
// Unused here (the polytile modes map it); declared so the vertex stage's output is consumed.
layout(location = kRenderPolytilePositionLocation) in vec3 polytile_position;

layout(location = 0) out vec4 out_colour;

void main() {
  const vec2 uv = vec2(dot(u.plain_u.xyz, object_position), dot(u.plain_v.xyz, object_position)) *
                  u.texture_params.x;
  const vec3 albedo = texture(albedo_texture, uv).rgb;
  vec3 colour = albedo;
  if (kLit) {
    const float length_n = length(object_normal);
    const vec3 n = length_n > 0.0 ? object_normal / length_n : vec3(0.0, 1.0, 0.0);
    colour = renderLight(albedo, n, u.camera_position.xyz - object_position,
                         u.light_direction.xyz, true);
  }
  out_colour = vec4(colour, 1.0);
}
