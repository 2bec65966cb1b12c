// The deferred path of the baselines (DESIGN §6): every covered G-buffer pixel's object-space
// position, its screen derivatives and normal (packed by Renderer::shadeGBuffer as texels)
// shaded as render_plain.frag (kTriplanar false) or render_triplanar.frag (true) do, with
// textureGrad from the G-buffer's derivatives where the forward shaders differentiate
// implicitly. The mode and the lighting are specialization constants: a CPU device runs both
// sides of a branch.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

layout(local_size_x = 64) in;

layout(constant_id = 0) const bool kTriplanar = false;
// Lit (RenderOptions::lit), a constant for the same reason, as in render_plain.frag.
layout(constant_id = 1) const bool kLit = true;

layout(std140, set = kRenderSet, binding = kRenderUniformsBinding) uniform Uniforms {
  RenderUniforms u;
};
layout(set = kRenderSet, binding = kRenderTextureBinding) uniform sampler2D albedo_texture;

layout(set = 1, binding = 0) uniform samplerBuffer shade_input;  // unpackShadeInput
layout(std430, set = 1, binding = 1) writeonly buffer Colours { vec4 colours[]; };  // linear RGB

layout(push_constant) uniform Shade {
  uint first;
  uint count;
} shade;

// The texel at uv with the footprint of uv's screen steps duv_dx, duv_dy.
vec3 fetch(vec2 uv, vec2 duv_dx, vec2 duv_dy) { return textureGrad(albedo_texture, uv, duv_dx, duv_dy).rgb; }

void main() {
  const uint i = shade.first + gl_GlobalInvocationID.x;
  if (i >= shade.count) return;
  vec3 p, dx, dy, normal;
  unpackShadeInput(shade_input, i, p, dx, dy, normal);
  const float length_n = length(normal);
  const vec3 n = length_n > 0.0 ? normal / length_n : vec3(0.0, 1.0, 0.0);
  const float frequency = u.texture_params.x;
  vec3 albedo;
  if (kTriplanar) {
    vec3 w = pow(abs(n), vec3(u.texture_params.y));
    w /= w.x + w.y + w.z;
    const vec3 q = p * frequency, qx = dx * frequency, qy = dy * frequency;
    albedo = w.x * fetch(vec2(q.z, -q.y), vec2(qx.z, -qx.y), vec2(qy.z, -qy.y)) +
             w.y * fetch(q.xz, qx.xz, qy.xz) + w.z * fetch(vec2(q.x, -q.y), vec2(qx.x, -qx.y), vec2(qy.x, -qy.y));
  } else {
    const mat2x3 axes = mat2x3(u.plain_u.xyz, u.plain_v.xyz);
    albedo = fetch(p * axes * frequency, dx * axes * frequency, dy * axes * frequency);
  }
  colours[i] =
      vec4(renderLight(albedo, n, u.camera_position.xyz - p, u.light_direction.xyz, kLit), 1.0);
}
