// Skinning shared by every shader that skins: linear blending (mirrors src/anim/skin_cpu.rs) or
// dual quaternions (mirrors src/anim/dual_quat.rs), chosen per pipeline by the specialization
// constant JOINT_FORM, so a pipeline carries only its own method's code.
//
// The caller defines `vec4 palette_row(uint i)` before including this file. The palette is
// counted in entries of three rows; joint j of a draw whose palette starts at entry `base` takes
// ROWS_PER_JOINT rows from row 3 base + ROWS_PER_JOINT j, holding (src/render/palette.rs
// `JointForm`, which sets both constants):
//   JOINT_FORM 0, linear blending: the top three rows of its affine skinning matrix (12 floats
//     instead of a mat4's 16: fewer loads per vertex).
//   JOINT_FORM 1, dual quaternions of joints that neither scale nor shear: the real part
//     (x, y, z, w), the dual part, a spare row.
//   JOINT_FORM 2, dual quaternions after a linear part (scale, shear, mirror; the paper's M = Q S
//     split): the real part, the dual part, the linear part's three rows (xyz), a spare row.
layout(constant_id = 1) const uint JOINT_FORM = 0u;
layout(constant_id = 2) const uint ROWS_PER_JOINT = 3u;

// A vertex's blend of its joints. After `end_skin`, r0..r2 are the rows of the 3x4 affine matrix
// that skin_point, skin_direction and normal_matrix apply, whatever the method.
struct Skin {
    // Linear blending: the blended matrix's rows. Dual quaternions: the blended linear part's
    // rows (JOINT_FORM 2), then the matrix end_skin makes.
    vec4 r0;
    vec4 r1;
    vec4 r2;
    // Dual quaternions: the blend of the joints' real and dual parts.
    vec4 real;
    vec4 dual;
    // Dual quaternions: the real part of the first influence with a weight (zero before it),
    // whose hemisphere every other influence's sign is chosen to lie in (the antipodality fix).
    vec4 pivot;
};

// Adds joint `joint` (of the draw starting at entry `base`) to `s` with `weight`.
void add_joint(inout Skin s, uint base, uint joint, float weight) {
    uint at = 3u * base + ROWS_PER_JOINT * joint;
    if (JOINT_FORM == 0u) {
        s.r0 += weight * palette_row(at);
        s.r1 += weight * palette_row(at + 1u);
        s.r2 += weight * palette_row(at + 2u);
    } else {
        vec4 real = palette_row(at);
        vec4 dual = palette_row(at + 1u);
        // A weight-0 influence is skipped on the CPU: it neither becomes the pivot nor adds.
        s.pivot = (s.pivot == vec4(0.0) && weight != 0.0) ? real : s.pivot;
        float signed_weight = dot(s.pivot, real) < 0.0 ? -weight : weight;
        s.real += signed_weight * real;
        s.dual += signed_weight * dual;
        if (JOINT_FORM == 2u) {
            s.r0 += weight * palette_row(at + 2u);
            s.r1 += weight * palette_row(at + 3u);
            s.r2 += weight * palette_row(at + 4u);
        }
    }
}

void add_influences(inout Skin s, uint base, uvec4 joints, vec4 weights) {
    add_joint(s, base, joints.x, weights.x);
    add_joint(s, base, joints.y, weights.y);
    add_joint(s, base, joints.z, weights.z);
    add_joint(s, base, joints.w, weights.w);
}

Skin no_skin() {
    return Skin(vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0));
}

// Ends the blend. Dual quaternions: the blended dual quaternion is normalised and, after the
// blended linear part, made the matrix rows (rotation R, translation t = 2 dual conj(real)):
// (R L) p + t is the CPU's R (L p) + t, and the cofactor of R L is R times L's, so normals turn
// by the blended rotation after the linear part's cofactor as on the CPU. A blend with no length
// left skins to zero, as on the CPU. Linear blending: nothing to do.
void end_skin(inout Skin s) {
    if (JOINT_FORM == 0u) {
        return;
    }
    float len = length(s.real);
    if (!(len > 0.0) || isinf(len)) {
        s.r0 = vec4(0.0);
        s.r1 = vec4(0.0);
        s.r2 = vec4(0.0);
        return;
    }
    vec4 q = s.real / len;
    vec4 d = s.dual / len;
    vec3 t = 2.0 * (q.w * d.xyz - d.w * q.xyz + cross(q.xyz, d.xyz));
    float x2 = q.x + q.x, y2 = q.y + q.y, z2 = q.z + q.z;
    float xx = q.x * x2, xy = q.x * y2, xz = q.x * z2;
    float yy = q.y * y2, yz = q.y * z2, zz = q.z * z2;
    float wx = q.w * x2, wy = q.w * y2, wz = q.w * z2;
    // Columns, as glam's Mat3::from_quat.
    mat3 r = mat3(1.0 - (yy + zz), xy + wz, xz - wy,
                  xy - wz, 1.0 - (xx + zz), yz + wx,
                  xz + wy, yz - wx, 1.0 - (xx + yy));
    mat3 m = JOINT_FORM == 2u ? r * transpose(mat3(s.r0.xyz, s.r1.xyz, s.r2.xyz)) : r;
    s.r0 = vec4(m[0][0], m[1][0], m[2][0], t.x);
    s.r1 = vec4(m[0][1], m[1][1], m[2][1], t.y);
    s.r2 = vec4(m[0][2], m[1][2], m[2][2], t.z);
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
