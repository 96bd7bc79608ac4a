#version 450
// The mesh pass for vertices that need no skinning here: ones the compute pass has already
// skinned (skin_vertices.comp), or bind-pose vertices drawn unskinned to measure what skinning
// costs. Only the instance's place in the grid is added.

layout(location = 0) in vec4 in_position;  // w: the heat map's weight, from the compute pass
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_uv;  // xy: texture coordinate set 0, zw: set 1
layout(location = 3) in vec4 in_tangent;

// Whether in_position.w carries the weight the heat map shows (the compute pass's vertices).
layout(constant_id = 0) const uint WEIGHT_IN_POSITION = 0u;

#include "mesh_push.glsl"

layout(location = 0) out vec3 out_normal;
layout(location = 1) out float out_weight;
layout(location = 2) out vec3 out_position;
layout(location = 3) out vec4 out_uv;
layout(location = 4) out vec4 out_tangent;

void main() {
    out_position = in_position.xyz + grid_offset(instance_index());
    gl_Position = push.view_proj * vec4(out_position, 1.0);
    out_normal = in_normal;
    out_weight = WEIGHT_IN_POSITION != 0u && push.weight_joint >= 0 ? in_position.w : -1.0;
    out_uv = in_uv;
    out_tangent = in_tangent;
}
