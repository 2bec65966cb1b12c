#version 460
// Object-space position and normal for lighting; the mapped position (_POLYTILE_POS or the
// position again) interpolated like any attribute.
layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec3 in_polytile_position;
layout(location = 0) out vec3 object_position;
layout(location = 1) out vec3 object_normal;
layout(location = 2) out vec3 polytile_position;

layout(push_constant) uniform Constants {
  mat4 mvp;
  vec4 light;  // xyz: unit direction towards the light, object space; w = 1: unlit
} constants;

void main() {
  object_position = in_position;
  object_normal = in_normal;
  polytile_position = in_polytile_position;
  gl_Position = constants.mvp * vec4(in_position, 1.0);
}
