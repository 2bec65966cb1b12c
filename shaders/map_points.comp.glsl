// Maps a batch of object-space points through the polycell include (the compute mapper):
// the same code the fragment shaders run, for evaluation, baking and the GPU-vs-CPU tests.
#version 460
#extension GL_GOOGLE_include_directive : require

#define POLYTILE_SET 1
#include "polytile.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Points { vec4 points[]; };
// Per point: (kind, class | rotation << 8, face, tile), (face_uv, tile_uv), (surface, 0), colour.
layout(std430, set = 0, binding = 1) writeonly buffer Ids { uvec4 ids[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Values { vec4 values[]; };

layout(push_constant) uniform Batch {
  uint first;  // index of the first point of this dispatch
  uint count;  // points in all
} batch;

void main() {
  const uint i = batch.first + gl_GlobalInvocationID.x;
  if (i >= batch.count) return;
  const PolytileMapping m = polytileMap(points[i].xyz, vec3(0.0), vec3(0.0));
  ids[i] = uvec4(m.kind, m.cell_class | (m.rotation << 8), m.face, m.tile);
  vec4 colour = vec4(0.0);
  if (m.kind != kPolytileUnmapped)
    colour = textureLod(polytile_tiles, polytileTexcoord(m.tile, m.tile_uv), 0.0);
  values[3u * i] = vec4(m.face_uv, m.tile_uv);
  values[3u * i + 1u] = vec4(m.surface, 0.0);
  values[3u * i + 2u] = colour;
}
