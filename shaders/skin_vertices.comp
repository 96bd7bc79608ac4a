#version 450
// The compute skinning path: morphs (morphing.glsl) and skins one draw's vertices for every
// instance of a crowd the frame draws into a vertex buffer that mesh_unskinned.vert then draws. Reads the mesh
// pass's own vertices (src/render/layout.rs `Vertex`, seven RGBA32UI texels each) and writes
// four RGBA32F texels per vertex (src/render/layout.rs `SkinnedVertex`): position (w: the
// weight of the joint the heat map shows), normal, texture coordinates (both sets), tangent;
// instance after instance. Invocation (x, y): vertex x of the y-th instance drawn. Every buffer is a texel
// buffer: on CPU devices texel fetches gather per lane where storage buffer loads loop over
// lanes. A crowd played from a palette bake is skinned as exact animation is, from the
// palettes mix_palettes.comp wrote this frame.

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) uniform samplerBuffer palette;
layout(set = 0, binding = 1) uniform usamplerBuffer vertices;
layout(set = 0, binding = 2, rgba32f) uniform writeonly imageBuffer skinned;
layout(set = 0, binding = 3) uniform samplerBuffer morph_deltas;
// The instances the frame draws (src/render/cull.rs): only those are skinned.
layout(set = 0, binding = 4) uniform usamplerBuffer drawn_instances;

layout(push_constant) uniform Push {
    uint vertex_count;     // vertices of the draw
    uint first_vertex;     // its first vertex in `vertices`
    uint palette_base;     // its first palette entry in instance 0's palette
    uint instance_joints;  // palette entries per instance
    uint first_out;        // where instance 0's first skinned vertex goes in `skinned`
    int weight_joint;      // joint whose weight goes in the position's w for the heat map, or:
                           // WEIGHTS_OFF (-1), no heat map; NO_JOINT (2147483647), another skin's
    uint first_instance;   // entry of drawn_instances of invocation y = 0 (dispatches come
                           // in slices)
    int morph_entry;       // first palette entry of the morph-target list in instance 0's
                           // palette (morphing.glsl), or -1: no morph targets
    int morph_origin;      // where the draw's deltas sit in morph_deltas (morphing.glsl)
} push;

vec4 palette_row(uint i) {
    return texelFetch(palette, int(i));
}

vec4 morph_delta(int i) {
    return texelFetch(morph_deltas, i);
}

#include "skinning.glsl"
#include "morphing.glsl"

float weight_of(uint joint, uvec4 joints, vec4 weights) {
    return dot(vec4(equal(joints, uvec4(joint))), weights);
}

// Four u16 joint indices packed in two words.
uvec4 unpack_joints(uvec2 w) {
    return uvec4(w.x & 0xffffu, w.x >> 16, w.y & 0xffffu, w.y >> 16);
}

void main() {
    uint v = gl_GlobalInvocationID.x;
    uint instance = texelFetch(drawn_instances, int(push.first_instance + gl_GlobalInvocationID.y)).x;
    if (v >= push.vertex_count) {
        return;
    }
    int t = 7 * int(push.first_vertex + v);
    uvec4 a = texelFetch(vertices, t);      // position.xyz, normal.x
    uvec4 b = texelFetch(vertices, t + 1);  // normal.yz, joints0
    vec4 weights0 = uintBitsToFloat(texelFetch(vertices, t + 2));
    uint instance_base = instance * push.instance_joints;
    uint base = push.palette_base + instance_base;
    Skin m = no_skin();
    uvec4 joints0 = unpack_joints(b.zw);
    add_influences(m, base, joints0, weights0);
    uint shown = uint(max(push.weight_joint, 0));
    float weight = weight_of(shown, joints0, weights0);
    vec4 weights1 = uintBitsToFloat(texelFetch(vertices, t + 5));
    if (weights1 != vec4(0.0)) {
        uvec4 d = texelFetch(vertices, t + 3);  // joints1, spare
        uvec4 joints1 = unpack_joints(d.xy);
        add_influences(m, base, joints1, weights1);
        weight += weight_of(shown, joints1, weights1);
    }
    end_skin(m);
    vec3 position = uintBitsToFloat(a.xyz);
    vec3 normal = uintBitsToFloat(uvec3(a.w, b.xy));
    vec4 uv = uintBitsToFloat(texelFetch(vertices, t + 4));  // set 0, set 1
    vec4 tangent = uintBitsToFloat(texelFetch(vertices, t + 6));
    if (push.morph_entry >= 0) {
        add_morphs(position, normal, tangent.xyz, instance_base + uint(push.morph_entry),
                   push.morph_origin, push.first_vertex + v);
    }
    int o = 4 * int(push.first_out + instance * push.vertex_count + v);
    imageStore(skinned, o, vec4(skin_point(m, position), push.weight_joint < 0 ? 0.0 : weight));
    imageStore(skinned, o + 1, vec4(normal_matrix(m) * normal, 0.0));
    imageStore(skinned, o + 2, uv);
    imageStore(skinned, o + 3, vec4(skin_direction(m, tangent.xyz), tangent.w));
}
