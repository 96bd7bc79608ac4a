#version 450
// Coloured lines in world space (the skeleton overlay), drawn through the scene.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec4 in_color;

layout(push_constant) uniform Push {
    mat4 view_proj;
} push;

layout(location = 0) out vec4 out_color;

void main() {
    gl_Position = push.view_proj * vec4(in_position, 1.0);
    out_color = in_color;
}
