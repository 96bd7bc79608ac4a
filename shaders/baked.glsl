// Baked animation: a crowd played from clips sampled once at load (src/render/baked.rs lays
// the bake out, src/anim/bake.rs says when the samples are taken), each instance's clip and
// time worked out here from its number and the frame's clock, and a row of the pose at that
// time read as the mix of the two samples around it. mix_palettes.comp mixes every instance's
// palette so once a frame; mesh_skinned.glsl mixes a vertex bake's stored vertices. The
// includer defines `vec4 bake_texel(uint i)` (texel i of the bake) first.
//
// The bake: texel 0 holds (clips, texels per sample, texels per vertex, 0); texel 1 + c holds
// clip c's (first texel, samples, duration, samples per second), the rest pose being clip
// `clips`, one sample; each sample is the texels of one pose (a palette laid out as
// src/render/palette.rs lays out a frame's, or every vertex's skinned position, normal and
// tangent). Every number is stored as a float, exact up to 2^24, which the bake's size cap
// keeps texel indices under.

// The first texels of the two samples around this invocation's instance's time, and how far
// it is from the first towards the second (bake_locate).
uint baked_a = 0u;
uint baked_b = 0u;
float baked_fraction = 0.0;

// `x` modulo `d` (above 0) for x in [0, 2d), as Rust's f32::rem_euclid gives it.
float rem_euclid(float x, float d) {
    float r = x - d * trunc(x / d);
    return r < 0.0 ? r + d : r;
}

// Finds the samples for `instance` of a crowd told to play clip `chosen` at `clock` seconds:
// what src/render/crowd.rs `Crowd::clip_time` gives it (instance 0 the chosen clip and time,
// the others spread over the clip by the golden ratio, and with `mixed` the clip `instance`
// places on), then the samples around that time as src/anim/bake.rs `BakeTimes::locate` finds
// them.
void bake_locate(uint instance, uint chosen, bool mixed, float clock) {
    vec4 head = bake_texel(0u);
    uint clips = uint(head.x);
    uint clip = chosen;
    float time = clock;
    if (instance != 0u && chosen < clips) {
        if (mixed) {
            clip = (chosen + instance) % clips;
        }
        float duration = bake_texel(1u + clip).z;
        if (duration > 0.0) {
            float phase = fract(float(instance) * 0.618034) * duration;
            time = rem_euclid(time + phase, duration);
        }
    }
    vec4 entry = bake_texel(1u + clip);
    uint samples = uint(entry.y);
    float fps = entry.w;
    uint a = 0u;
    float fraction = 0.0;
    if (samples >= 2u) {
        a = min(uint(max(floor(time * fps), 0.0)), samples - 2u);
        float from = float(a) / fps;
        float to = a + 2u >= samples ? entry.z : float(a + 1u) / fps;
        fraction = clamp((time - from) / (to - from), 0.0, 1.0);
    }
    uint stride = uint(head.y);
    baked_a = uint(entry.x) + a * stride;
    baked_b = samples >= 2u ? baked_a + stride : baked_a;
    baked_fraction = fraction;
}

// Texel `i` of a sample: of the pose at the time bake_locate found, mixed as src/anim/bake.rs
// `lerp_rows` mixes two samples.
vec4 baked_row(uint i) {
    vec4 a = bake_texel(baked_a + i);
    return a + baked_fraction * (bake_texel(baked_b + i) - a);
}

// Texels per vertex of a vertex bake: position, normal, and tangent where there is one.
uint baked_texels_per_vertex() {
    return uint(bake_texel(0u).z);
}
