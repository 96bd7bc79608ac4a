#version 450
// The palette bake's pass (src/render/palette_mix.rs): before the frame is drawn, every
// instance the frame draws gets the palette of its own clip time, each row the mix of the two
// samples around that time (baked.glsl), written where exact animation's CPU upload puts it
// (instance i's palette from row i × rows), so that the draws read it as they read exact
// palettes: one fetch per row. Invocation (x, y): row x of the y-th instance drawn.

layout(local_size_x = 64) in;

layout(set = 0, binding = 0) uniform samplerBuffer bake;
layout(set = 0, binding = 1, rgba32f) uniform writeonly imageBuffer palettes;
// The instances the frame draws (src/render/cull.rs): only those are mixed.
layout(set = 0, binding = 2) uniform usamplerBuffer drawn_instances;

layout(push_constant) uniform Push {
    uint rows;             // palette rows per instance
    uint first_instance;   // entry of drawn_instances of invocation y = 0 (dispatches come
                           // in slices)
    float clock;           // seconds into the chosen clip
    uint clip;             // the chosen clip (its number in the bake)
    uint mixed_clips;      // 1 when instance i plays the clip i places after the chosen one
} push;

vec4 bake_texel(uint i) {
    return texelFetch(bake, int(i));
}

#include "baked.glsl"

void main() {
    uint row = gl_GlobalInvocationID.x;
    if (row >= push.rows) {
        return;
    }
    uint instance =
        texelFetch(drawn_instances, int(push.first_instance + gl_GlobalInvocationID.y)).x;
    bake_locate(instance, push.clip, push.mixed_clips != 0u, push.clock);
    imageStore(palettes, int(instance * push.rows + row), baked_row(row));
}
