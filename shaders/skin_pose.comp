#version 450
// Morphs and skins bind-pose vertices into a storage buffer: the GPU twin of the CPU reference
// morphing and skinning, read back by `pose --gpu` and the GPU = CPU tests. With no influence
// sets the vertices are rigid and take palette[palette_base] whole (a node's world matrix).

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Palette { vec4 rows[]; } palette;

vec4 palette_row(uint i) {
    return palette.rows[i];
}
layout(std430, set = 0, binding = 1) readonly buffer Positions { float xyz[]; } positions;
layout(std430, set = 0, binding = 2) readonly buffer Joints { uvec4 sets[]; } joints;
layout(std430, set = 0, binding = 3) readonly buffer Weights { vec4 sets[]; } weights;
layout(std430, set = 0, binding = 4) writeonly buffer Skinned { float xyz[]; } skinned;
layout(std430, set = 0, binding = 5) readonly buffer Deltas { vec4 texels[]; } deltas;

vec4 morph_delta(int i) {
    return deltas.texels[i];
}

layout(push_constant) uniform Push {
    uint vertex_count;
    uint influence_sets;
    uint palette_base;
    int morph_entry;   // the morph-target list's palette entry (morphing.glsl), or -1: none
} push;

#include "skinning.glsl"
#include "morphing.glsl"

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= push.vertex_count) {
        return;
    }
    Skin m = no_skin();
    if (push.influence_sets == 0) {
        add_joint(m, push.palette_base, 0u, 1.0);
    }
    for (uint s = 0; s < push.influence_sets; ++s) {
        uint i = v * push.influence_sets + s;
        add_influences(m, push.palette_base, joints.sets[i], weights.sets[i]);
    }
    end_skin(m);
    vec3 p = vec3(positions.xyz[3 * v], positions.xyz[3 * v + 1], positions.xyz[3 * v + 2]);
    if (push.morph_entry >= 0) {
        vec3 normal = vec3(0.0);
        vec3 tangent = vec3(0.0);
        add_morphs(p, normal, tangent, uint(push.morph_entry), 0, v);
    }
    vec3 q = skin_point(m, p);
    skinned.xyz[3 * v] = q.x;
    skinned.xyz[3 * v + 1] = q.y;
    skinned.xyz[3 * v + 2] = q.z;
}
