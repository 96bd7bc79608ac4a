#version 450
// The mesh pass for vertices that need no skinning here: ones the compute pass has already
// skinned (skin_vertices.comp), or bind-pose vertices drawn unskinned to measure what skinning
// costs. Only the instance's place in the grid is added.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec4 in_normal;

// The compute path's normals carry the weight the heat map shows in w.
layout(constant_id = 0) const uint WEIGHTS_IN_NORMALS = 0u;

#include "mesh_push.glsl"

layout(location = 0) out vec3 out_normal;
layout(location = 1) out float out_weight;
layout(location = 2) out vec3 out_position;

void main() {
    out_position = in_position + grid_offset(uint(gl_InstanceIndex));
    gl_Position = push.view_proj * vec4(out_position, 1.0);
    out_normal = in_normal.xyz;
    out_weight = WEIGHTS_IN_NORMALS != 0u && push.weight_joint >= 0 ? in_normal.w : -1.0;
}
