// Linear-blend skinning shared by every shader that skins; mirrors src/anim/skin_cpu.rs.
// The caller declares `readonly buffer` Palette { mat4 joints[]; } named `palette` before
// including this file, and passes the first palette entry of the instance.

mat4 skin_matrix(uint base, uvec4 joints, vec4 weights) {
    return weights.x * palette.joints[base + joints.x]
         + weights.y * palette.joints[base + joints.y]
         + weights.z * palette.joints[base + joints.z]
         + weights.w * palette.joints[base + joints.w];
}

// Cofactor matrix of the upper 3x3: the inverse transpose up to a positive factor, signed so
// mirrored transforms keep normals outward.
mat3 normal_matrix(mat4 m) {
    mat3 a = mat3(m);
    mat3 c = mat3(cross(a[1], a[2]), cross(a[2], a[0]), cross(a[0], a[1]));
    return determinant(a) < 0.0 ? -c : c;
}
