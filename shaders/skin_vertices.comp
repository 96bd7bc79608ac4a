#version 450
// The compute skinning path: skins one draw's vertices for every instance of a crowd into a
// vertex buffer that mesh_unskinned.vert then draws. Reads the mesh pass's own interleaved
// vertices (src/render/scene.rs `Vertex`, 18 words each) and writes position and normal (6
// floats) per vertex, instance after instance. Invocation (x, y): vertex x of instance y.

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 0) readonly buffer Palette { vec4 rows[]; } palette;

vec4 palette_row(uint i) {
    return palette.rows[i];
}
layout(std430, set = 0, binding = 1) readonly buffer Vertices { uint words[]; } vertices;
layout(std430, set = 0, binding = 2) writeonly buffer Skinned { float values[]; } skinned;

layout(push_constant) uniform Push {
    uint vertex_count;     // vertices of the draw
    uint first_vertex;     // its first vertex in `vertices`
    uint palette_base;     // its first palette entry in instance 0's palette
    uint instance_joints;  // palette entries per instance
    uint first_out;        // where instance 0's first skinned vertex goes in `skinned`
} push;

#include "skinning.glsl"

const uint WORDS = 18u;

vec3 vec3_at(uint w) {
    return uintBitsToFloat(uvec3(vertices.words[w], vertices.words[w + 1u], vertices.words[w + 2u]));
}

vec4 vec4_at(uint w) {
    return uintBitsToFloat(
        uvec4(vertices.words[w], vertices.words[w + 1u], vertices.words[w + 2u], vertices.words[w + 3u]));
}

// Four u16 joint indices packed in two words.
uvec4 joints_at(uint w) {
    uint a = vertices.words[w];
    uint b = vertices.words[w + 1u];
    return uvec4(a & 0xffffu, a >> 16, b & 0xffffu, b >> 16);
}

void main() {
    uint v = gl_GlobalInvocationID.x;
    uint instance = gl_GlobalInvocationID.y;
    if (v >= push.vertex_count) {
        return;
    }
    uint w = (push.first_vertex + v) * WORDS;
    uint base = push.palette_base + instance * push.instance_joints;
    Skin m = no_skin();
    add_influences(m, base, joints_at(w + 6u), vec4_at(w + 8u));
    vec4 weights1 = vec4_at(w + 14u);
    if (weights1 != vec4(0.0)) {
        add_influences(m, base, joints_at(w + 12u), weights1);
    }
    vec3 p = skin_point(m, vec3_at(w));
    vec3 n = normal_matrix(m) * vec3_at(w + 3u);
    uint o = 6u * (push.first_out + instance * push.vertex_count + v);
    skinned.values[o] = p.x;
    skinned.values[o + 1u] = p.y;
    skinned.values[o + 2u] = p.z;
    skinned.values[o + 3u] = n.x;
    skinned.values[o + 4u] = n.y;
    skinned.values[o + 5u] = n.z;
}
