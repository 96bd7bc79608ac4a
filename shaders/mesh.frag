#version 450
// One directional light plus ambient over the material's base colour factor, lit on both sides.

layout(location = 0) in vec3 in_normal;
layout(location = 0) out vec4 out_color;

#include "mesh_push.glsl"

void main() {
    vec3 n = normalize(in_normal);
    float diffuse = abs(dot(n, -push.light_direction.xyz));
    vec3 color = push.base_color.rgb * (push.light_direction.w + (1.0 - push.light_direction.w) * diffuse);
    out_color = vec4(color, 1.0);
}
