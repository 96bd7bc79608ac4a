#version 450
// One directional light plus ambient over the material's base colour factor, lit on both sides.
// In the bone-weight view the base colour is a heat map of the selected joint's weight.

layout(location = 0) in vec3 in_normal;
layout(location = 1) in float in_weight;
layout(location = 2) in vec3 in_position;
layout(location = 0) out vec4 out_color;

#include "mesh_push.glsl"

// 0: neutral grey; towards 1: dark red, red, orange, yellow.
vec3 heat(float w) {
    if (w <= 0.0) {
        return vec3(0.35);
    }
    vec3 hot = mix(vec3(0.5, 0.0, 0.0), vec3(1.0, 0.1, 0.0), smoothstep(0.0, 0.5, w));
    return mix(hot, vec3(1.0, 0.95, 0.2), smoothstep(0.5, 1.0, w));
}

void main() {
    // Without normals in the file, each face is shaded flat from its own plane.
    vec3 n = push.flat_normals != 0u ? normalize(cross(dFdx(in_position), dFdy(in_position)))
                                     : normalize(in_normal);
    float diffuse = abs(dot(n, -push.light_direction.xyz));
    vec3 base = push.weight_joint < 0 ? push.base_color.rgb : heat(in_weight);
    vec3 color = base * (push.light_direction.w + (1.0 - push.light_direction.w) * diffuse);
    out_color = vec4(color, 1.0);
}
