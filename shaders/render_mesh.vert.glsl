// The vertex stage of every render pipeline (forward modes and the G-buffer): object-space
// position and normal pass through, so fragment stages shade in object space, where the
// polycube was built (DESIGN §4); so does the position the polytile modes map (_POLYTILE_POS:
// the optimized polycube coordinates, or the position again).
#version 460
#extension GL_GOOGLE_include_directive : require

#include "shared/render_layout.h"

layout(std140, set = kRenderSet, binding = kRenderUniformsBinding) uniform Uniforms {
  RenderUniforms u;
};

layout(location = kRenderPositionLocation) in vec3 in_position;
layout(location = kRenderNormalLocation) in vec3 in_normal;
layout(location = kRenderPolytilePositionLocation) in vec3 in_polytile_position;

layout(location = 0) out vec3 object_position;
layout(location = 1) out vec3 object_normal;
layout(location = kRenderPolytilePositionLocation) out vec3 polytile_position;

void main() {
  object_position = in_position;
  object_normal = in_normal;
  polytile_position = in_polytile_position;
  gl_Position = u.mvp * vec4(in_position, 1.0);
}
