// Test harness of shaders/polytile_projection.glsl (tests/test_cell_projection_gpu.cpp): one
// invocation per (configuration word, q) input, writing every field of the projection.
// Compiled at #version 450 on purpose: the include promises to need nothing newer.
#version 450
#extension GL_GOOGLE_include_directive : require

#include "polytile_projection.glsl"

layout(local_size_x = 64) in;

struct ProjectionInput {
  vec3 q;       // cell-local point
  uint config;  // polycellConfigWord(pattern)
};
struct ProjectionOutput {
  vec4 point;   // xyz; w = 0
  ivec4 info;   // octant, axis, valid (0 / 1), 0
  vec4 jacobian[3];  // columns; w = 0
};

layout(std430, set = 0, binding = 0) readonly buffer Inputs {
  ProjectionInput inputs[];
};
layout(std430, set = 0, binding = 1) writeonly buffer Outputs {
  ProjectionOutput outputs[];
};

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= uint(inputs.length())) return;
  const PolytileProjection p = polytileProjectInCell(inputs[i].config, inputs[i].q);
  outputs[i].point = vec4(p.point, 0.0);
  outputs[i].info = ivec4(p.octant, p.axis, p.valid ? 1 : 0, 0);
  for (int j = 0; j < 3; ++j) outputs[i].jacobian[j] = vec4(p.jacobian[j], 0.0);
}
