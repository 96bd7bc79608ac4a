// The vertex shader of the skinned mesh pass (mesh.vert, and mesh_record.vert, which also
// stores what it computes): every vertex is morphed by its instance's active targets
// (morphing.glsl), placed by its instance's palette slice through skinning.glsl, then moved to
// its instance's place in the grid. Rigid meshes use a one-joint slice (their node's world
// matrix) and weight (1, 0, 0, 0). A crowd played from a palette bake reads palettes as exact
// animation does (mix_palettes.comp wrote them this frame); with baked vertices it skins
// nothing and reads its morphed, skinned vertex from the bake (baked.glsl). Specialization
// constant 0 is mesh_record.vert's RECORD_STRIDE; 1 and 2 are skinning.glsl's; 3 is ANIMATION.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in uvec4 in_joints0;
layout(location = 3) in vec4 in_weights0;
layout(location = 4) in uvec4 in_joints1;
layout(location = 5) in vec4 in_weights1;
layout(location = 6) in vec4 in_uv;  // xy: texture coordinate set 0, zw: set 1
layout(location = 7) in vec4 in_tangent;

// One texel per palette row (see src/render/palette.rs for why not a storage buffer), or with
// baked vertices the bake.
layout(set = 0, binding = 0) uniform samplerBuffer palette;

// Where the vertices come from: EXACT, skinned from the frame's palettes (however they were
// filled), or BAKED_VERTICES, read from a vertex bake.
layout(constant_id = 3) const uint ANIMATION = 0u;
const uint EXACT = 0u;
const uint BAKED_VERTICES = 1u;

vec4 palette_row(uint i) {
    return texelFetch(palette, int(i));
}

vec4 bake_texel(uint i) {
    return texelFetch(palette, int(i));
}

#include "baked.glsl"

// Every morph-target delta of the model (src/render/geometry.rs).
layout(set = 0, binding = 1) uniform samplerBuffer morph_deltas;

vec4 morph_delta(int i) {
    return texelFetch(morph_deltas, i);
}

#include "mesh_push.glsl"

#ifdef RECORD_POSITIONS
// Vertices of the whole model: instance i's vertex v is stored at i * RECORD_STRIDE + v.
layout(constant_id = 0) const uint RECORD_STRIDE = 1u;
layout(std430, set = 0, binding = 2) writeonly buffer Recorded { float xyz[]; } recorded;
#endif
#include "skinning.glsl"
#include "morphing.glsl"

layout(location = 0) out vec3 out_normal;
layout(location = 1) out float out_weight;
layout(location = 2) out vec3 out_position;
layout(location = 3) out vec4 out_uv;
layout(location = 4) out vec4 out_tangent;

// The weight of joint `joint` in one influence set (unused slots have weight 0).
float weight_of(uint joint, uvec4 joints, vec4 weights) {
    return dot(vec4(equal(joints, uvec4(joint))), weights);
}

void main() {
    uint instance = instance_index();
    vec3 position = in_position;
    vec3 normal = in_normal;
    vec3 tangent = in_tangent.xyz;
    if (ANIMATION == BAKED_VERTICES) {
        bake_locate(instance, push.flags >> BAKED_CLIP_SHIFT, (push.flags & MIXED_CLIPS) != 0u,
                    push.camera.w);
        uint per_vertex = baked_texels_per_vertex();
        uint at = uint(gl_VertexIndex) * per_vertex;
        position = baked_row(at).xyz;
        normal = baked_row(at + 1u).xyz;
        if (per_vertex > 2u) {
            tangent = baked_row(at + 2u).xyz;
        }
    } else {
        uint instance_base = instance * push.instance_joints;
        uint base = push.palette_base + instance_base;
        if (push.morph_entry >= 0) {
            add_morphs(position, normal, tangent, instance_base + uint(push.morph_entry),
                       push.morph_origin, uint(gl_VertexIndex));
        }
        Skin m = no_skin();
        add_influences(m, base, in_joints0, in_weights0);
        // Most vertices have at most four influences: skip the second set's loads then.
        if (in_weights1 != vec4(0.0)) {
            add_influences(m, base, in_joints1, in_weights1);
        }
        end_skin(m);
        position = skin_point(m, position);
        normal = normal_matrix(m) * normal;
        tangent = skin_direction(m, tangent);
    }
    out_position = position + grid_offset(instance);
#ifdef RECORD_POSITIONS
    uint at = 3u * (instance * RECORD_STRIDE + uint(gl_VertexIndex));
    recorded.xyz[at] = out_position.x;
    recorded.xyz[at + 1u] = out_position.y;
    recorded.xyz[at + 2u] = out_position.z;
#endif
    gl_Position = push.view_proj * vec4(out_position, 1.0);
    out_normal = normal;
    out_uv = in_uv;
    out_tangent = vec4(tangent, in_tangent.w);
    out_weight = push.weight_joint < 0
        ? -1.0
        : weight_of(uint(push.weight_joint), in_joints0, in_weights0)
            + weight_of(uint(push.weight_joint), in_joints1, in_weights1);
}
