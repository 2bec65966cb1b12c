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
  vec4 jacobian[3];  // columns; w of 0 and 2: step_squared of the calls with tangents x, y and z, 0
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
  // The Jacobian's columns: the derivatives along the unit vectors, two per call.
  const PolytileProjection p =
      polytileProjectInCell(inputs[i].config, inputs[i].q, vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0));
  const PolytileProjection pz =
      polytileProjectInCell(inputs[i].config, inputs[i].q, vec3(0.0, 0.0, 1.0), vec3(0.0));
  outputs[i].point = vec4(p.point, 0.0);
  outputs[i].info = ivec4(p.octant, p.axis, p.valid ? 1 : 0, 0);
  // w: the longer step's squared length (step_squared) of each call.
  outputs[i].jacobian[0] = vec4(p.dpoint_x, p.step_squared);
  outputs[i].jacobian[1] = vec4(p.dpoint_y, 0.0);
  outputs[i].jacobian[2] = vec4(pz.dpoint_x, pz.step_squared);
}
