// Push constants of the mesh pass; src/render/layout.rs `MeshPush` is the same layout.
layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 camera;           // xyz: the eye, in the space positions are drawn in; w: the clock
                           // of a vertex-baked crowd (baked.glsl), seconds into the chosen clip
    vec4 light_direction;  // xyz: direction the light travels, world space; w: ambient share
    uint palette_base;     // first palette entry of this draw, in instance 0's palette
    int weight_joint;      // joint (index in the draw's skin) whose weights are shown, or below
    uint flags;            // FLAT_NORMALS | PLAIN | NO_TEXCOORD_1 | MIXED_CLIPS; from bit
                           // BAKED_CLIP_SHIFT up, the clip a vertex-baked crowd plays
                           // (baked.glsl)
    uint instance_joints;  // palette entries per instance
    uint grid_columns;     // instances per row of the crowd's grid
    float grid_spacing;    // distance between neighbours in the grid
    int morph_entry;       // first palette entry of the draw's morph-target list (morphing.glsl)
                           // in instance 0's palette, or -1: no morph targets
    int morph_origin;      // where the draw's deltas sit in morph_deltas (morphing.glsl)
} push;

// `weight_joint` naming no joint (src/render/layout.rs `weight_joint`): WEIGHTS_OFF (-1), no
// heat map, materials are shaded; NO_JOINT (2147483647), a heat map of another skin's joint,
// so every weight here reads 0.

// The file had no normals: shade each face flat (glTF 3.7.2.1).
const uint FLAT_NORMALS = 1u;
// Textures off: the material's factors alone, to look at form.
const uint PLAIN = 2u;
// The primitive has no texture coordinate set 1: textures that read it are left out.
const uint NO_TEXCOORD_1 = 4u;
// A vertex-baked crowd's instance i plays the clip i places after the chosen one.
const uint MIXED_CLIPS = 8u;
const uint BAKED_CLIP_SHIFT = 16u;

#ifndef MESH_FRAGMENT
// Which instance this is: draw instance k is the k-th of the instances the frame draws (those
// the camera sees), read once per instance from src/render/cull.rs's list at location
// INSTANCE_LOCATION (src/render/layout.rs).
layout(location = 8) in uint in_instance;

uint instance_index() {
    return in_instance;
}
#endif

// Instance `i`'s offset from instance 0; src/render/crowd.rs `Crowd::offset` mirrors it.
vec3 grid_offset(uint i) {
    return vec3(float(i % push.grid_columns), 0.0, float(i / push.grid_columns)) * push.grid_spacing;
}
