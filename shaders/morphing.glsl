// Morph targets (glTF 2.0 §3.7.2.2), applied before skinning; mirrors src/anim/morph.rs, with
// the layouts of src/render/morph.rs. The caller defines `vec4 palette_row(uint i)` and
// `vec4 morph_delta(int i)` before including this file.
//
// A draw's active targets are listed from palette entry `entry` on: row 0 holds (count, texels
// per vertex, texels per target, 0), then each row two (target, weight) pairs. The deltas of
// target t for vertex v start at texel origin + v * (texels per vertex) + t * (texels per
// target): position, then normal, then tangent, as far as the mesh's targets move them. Only
// listed targets, those with a weight other than 0, cost anything per vertex.

void add_morphs(inout vec3 position, inout vec3 normal, inout vec3 tangent, uint entry,
                int origin, uint vertex) {
    uint row = 3u * entry;
    vec4 head = palette_row(row);
    uint count = uint(head.x);
    uint per_target = uint(head.z);
    int first = origin + int(vertex * uint(head.y));
    for (uint i = 0u; i < count; ++i) {
        vec4 pairs = palette_row(row + 1u + i / 2u);
        vec2 pair = (i % 2u) == 0u ? pairs.xy : pairs.zw;
        int at = first + int(uint(pair.x) * per_target);
        position += pair.y * morph_delta(at).xyz;
        if (per_target > 1u) {
            normal += pair.y * morph_delta(at + 1).xyz;
        }
        if (per_target > 2u) {
            tangent += pair.y * morph_delta(at + 2).xyz;
        }
    }
}
