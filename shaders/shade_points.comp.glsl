// The deferred path's compute pass (DESIGN §4): every covered G-buffer pixel's object-space
// position, screen derivatives and normal (packed by GpuPolycellMapper::shade as texels)
// through the polycell include, sampled with polytileSample exactly as the forward shader does,
// then lit like render_polytile.frag. Specialized like it to the case of the pixels' triangles
// (TriangleCase in host/mapping/polycell_map.h): kThinParts false, they cannot need the
// thin-part blend and take polytileMap alone; kCells, the cells they map through; kEveryBrick,
// the tables' layout; kLit, the lighting (as render_polytile.frag: a CPU device runs both sides
// of a branch, so a lighting flag would light every unlit pixel too).
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"
layout(constant_id = 0) const bool kThinParts = true;
layout(constant_id = 1) const uint kCells = 2u;  // kPolytileCells*
layout(constant_id = 2) const bool kEveryBrick = false;  // the tables store every brick
layout(constant_id = 3) const bool kLit = true;
#define POLYTILE_CELLS kCells
#define POLYTILE_EVERY_BRICK kEveryBrick
#define POLYTILE_SET 1
#include "polytile.glsl"

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) uniform samplerBuffer shade_input;  // unpackShadeInput
layout(std430, set = 0, binding = 1) writeonly buffer Colours { vec4 colours[]; };  // linear RGB

layout(push_constant) uniform Shade {
  uint first;
  uint count;
  uint mip0;             // 1: level 0 only (RenderOptions::mipmaps off)
  vec4 camera_position;  // object space
  vec4 light_direction;  // object space, unit, towards the light
} shade;

void main() {
  const uint i = shade.first + gl_GlobalInvocationID.x;
  if (i >= shade.count) return;
  vec3 p, dx, dy, normal;
  unpackShadeInput(shade_input, i, p, dx, dy, normal);
  // Level 0 only: a zero footprint samples level 0 bilinearly, as textureLod(..., 0) would, with
  // one texture instruction rather than two (a CPU device runs both sides of a branch).
  vec3 albedo;  // magenta where unmapped
  if (kThinParts) {
    PolytileMapping dominant;
    albedo = polytileTextureBlend(p, normal, dx, dy, shade.mip0 != 0u, dominant).rgb;
  } else {
    PolytileMapping m = polytileMap(p, dx, dy);
    if (shade.mip0 != 0u) m.footprint = 0.0;
    albedo = polytileSample(m).rgb;
  }
  const float length_n = length(normal);
  const vec3 n = length_n > 0.0 ? normal / length_n : vec3(0.0, 1.0, 0.0);
  colours[i] = vec4(renderLight(albedo, n, shade.camera_position.xyz - p, shade.light_direction.xyz, kLit),
                    1.0);
}
