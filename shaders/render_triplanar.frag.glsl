// Triplanar mapping, the engine baseline (DESIGN §6): three axis-aligned projections of the
// object-space position, blended by weights |n|^k normalized to sum 1. The CPU twin is
// shade() in host/render/render_reference.cpp.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

layout(std140, set = kRenderSet, binding = kRenderUniformsBinding) uniform Uniforms {
  RenderUniforms u;
};
layout(set = kRenderSet, binding = kRenderTextureBinding) uniform sampler2D albedo_texture;

// Lit (RenderOptions::lit), as render_plain.frag.
layout(constant_id = 0) const bool kLit = true;

layout(location = 0) in vec3 object_position;
layout(location = 1) in vec3 object_normal;
// Unused here (the polytile modes map it); declared so the vertex stage's output is consumed.
layout(location = kRenderPolytilePositionLocation) in vec3 polytile_position;

layout(location = 0) out vec4 out_colour;

void main() {
  const float length_n = length(object_normal);
  const vec3 n = length_n > 0.0 ? object_normal / length_n : vec3(0.0, 1.0, 0.0);
  vec3 w = pow(abs(n), vec3(u.texture_params.y));
  w /= w.x + w.y + w.z;  // >= 1/9 for a unit n: the largest |component| is >= 1/sqrt(3)
  const vec3 q = object_position * u.texture_params.x;
  // Projections along x, y, z; v runs down +y on the side projections so textures stand up.
  const vec3 albedo = w.x * texture(albedo_texture, vec2(q.z, -q.y)).rgb +
                      w.y * texture(albedo_texture, q.xz).rgb +
                      w.z * texture(albedo_texture, vec2(q.x, -q.y)).rgb;
  out_colour = vec4(renderLight(albedo, n, u.camera_position.xyz - object_position,
                                u.light_direction.xyz, kLit),
                    1.0);
}
