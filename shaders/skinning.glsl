// Linear-blend skinning shared by every shader that skins; mirrors src/anim/skin_cpu.rs.
// The caller defines `vec4 palette_row(uint i)` before including this file: joint i of a draw
// is rows 3 (base + i) .. 3 (base + i) + 2 of the palette, the top three rows of its affine
// skinning matrix (12 floats instead of a mat4's 16: fewer loads per vertex).

// Rows of a blended 3x4 affine matrix.
struct Skin {
    vec4 r0;
    vec4 r1;
    vec4 r2;
};

// Adds weight × joint `joint` (of the draw starting at `base`) to `s`.
void add_joint(inout Skin s, uint base, uint joint, float weight) {
    uint at = 3u * (base + joint);
    s.r0 += weight * palette_row(at);
    s.r1 += weight * palette_row(at + 1u);
    s.r2 += weight * palette_row(at + 2u);
}

void add_influences(inout Skin s, uint base, uvec4 joints, vec4 weights) {
    add_joint(s, base, joints.x, weights.x);
    add_joint(s, base, joints.y, weights.y);
    add_joint(s, base, joints.z, weights.z);
    add_joint(s, base, joints.w, weights.w);
}

Skin no_skin() {
    return Skin(vec4(0.0), vec4(0.0), vec4(0.0));
}

vec3 skin_point(Skin s, vec3 p) {
    vec4 q = vec4(p, 1.0);
    return vec3(dot(s.r0, q), dot(s.r1, q), dot(s.r2, q));
}

// A direction along the surface (a tangent) under the linear part.
vec3 skin_direction(Skin s, vec3 d) {
    return vec3(dot(s.r0.xyz, d), dot(s.r1.xyz, d), dot(s.r2.xyz, d));
}

// Cofactor matrix of the linear part: the inverse transpose up to a positive factor, signed so
// mirrored transforms keep normals outward.
mat3 normal_matrix(Skin s) {
    mat3 a = transpose(mat3(s.r0.xyz, s.r1.xyz, s.r2.xyz));
    mat3 c = mat3(cross(a[1], a[2]), cross(a[2], a[0]), cross(a[0], a[1]));
    return determinant(a) < 0.0 ? -c : c;
}
