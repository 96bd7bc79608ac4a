#version 450
// The material of the mesh pass: glTF metallic-roughness under one directional light plus an
// ambient share, base colour and emissive textures (sRGB, decoded by the sampler),
// metallic-roughness texture, alpha MASK and BLEND. Each texture reads texture coordinate set 0
// or 1 (in_uv.xy or .zw) through its own KHR_texture_transform. Lit on both sides: a back face
// turns its normal towards the eye. An unlit material (KHR_materials_unlit) is its base colour
// alone, no light and no emission. In the bone-weight view the base colour is a heat map of the
// selected joint's weight, lit whatever the material.

layout(location = 0) in vec3 in_normal;
layout(location = 1) in float in_weight;
layout(location = 2) in vec3 in_position;
layout(location = 3) in vec4 in_uv;  // xy: set 0, zw: set 1
layout(location = 4) in vec4 in_tangent;
layout(location = 0) out vec4 out_color;

// mesh_push.glsl leaves out what only vertex shaders can read.
#define MESH_FRAGMENT
#include "mesh_push.glsl"

// Where one texture reads (src/render/layout.rs `TextureCoordinates`).
struct TextureCoordinates {
    vec4 u;  // xyz: u' = dot(xyz, (u, v, 1)); w: the set, 0 or 1
    vec4 v;  // xyz: v' = dot(xyz, (u, v, 1))
};

// src/render/layout.rs `MaterialBlock`.
layout(std140, set = 1, binding = 0) uniform Material {
    vec4 base_color;  // linear RGBA factor
    vec4 emissive;    // rgb: factor × strength; w: normal map scale (0: none)
    vec4 params;      // metallic, roughness, alpha cutoff (< 0: not MASK), 1 for BLEND
    vec4 ambient;     // rgb: the file's ambient colour; w: 1 when it has one
    TextureCoordinates base_color_uv;
    TextureCoordinates metallic_roughness_uv;
    TextureCoordinates normal_uv;
    TextureCoordinates emissive_uv;
    float unlit;      // 1: KHR_materials_unlit
} material;
layout(set = 1, binding = 1) uniform sampler2D base_color_texture;
layout(set = 1, binding = 2) uniform sampler2D emissive_texture;
layout(set = 1, binding = 3) uniform sampler2D metallic_roughness_texture;
layout(set = 1, binding = 4) uniform sampler2D normal_texture;

const float PI = 3.14159265;

// 1: each texture reads its own coordinates (texture_uv); 0: the material's textures all read
// set 0 as stored, so one set of coordinates and its derivatives serves every sample: with 1 for
// every material, ten Foxes or CesiumMen at 1280x720 took 10-30% more CPU time a frame on
// lavapipe (docs/PERFORMANCE.md). src/render/scene.rs picks it per material.
layout(constant_id = 0) const uint OWN_UV = 1u;

// The coordinates a texture reads: its set's, transformed (KHR_texture_transform).
vec2 texture_uv(TextureCoordinates c) {
    if (OWN_UV == 0u) {
        return in_uv.xy;
    }
    vec3 st = vec3(c.u.w > 0.5 ? in_uv.zw : in_uv.xy, 1.0);
    return vec2(dot(c.u.xyz, st), dot(c.v.xyz, st));
}

// False for a texture on set 1 of a primitive without one: its factor is drawn alone.
bool readable(TextureCoordinates c) {
    return OWN_UV == 0u || c.u.w < 0.5 || (push.flags & NO_TEXCOORD_1) == 0u;
}

// 0: neutral grey; towards 1: dark red, red, orange, yellow.
vec3 heat(float w) {
    if (w <= 0.0) {
        return vec3(0.35);
    }
    vec3 hot = mix(vec3(0.5, 0.0, 0.0), vec3(1.0, 0.1, 0.0), smoothstep(0.0, 0.5, w));
    return mix(hot, vec3(1.0, 0.95, 0.2), smoothstep(0.5, 1.0, w));
}

void main() {
    bool plain = (push.flags & PLAIN) != 0u;
    vec4 base = material.base_color;
    vec3 emissive = material.emissive.rgb;
    float metallic = material.params.x;
    float roughness = material.params.y;
    if (!plain) {
        // Sampled whatever `readable` says, so that the derivatives are defined.
        vec4 b = texture(base_color_texture, texture_uv(material.base_color_uv));
        base *= readable(material.base_color_uv) ? b : vec4(1.0);
        vec3 e = texture(emissive_texture, texture_uv(material.emissive_uv)).rgb;
        emissive *= readable(material.emissive_uv) ? e : vec3(1.0);
        vec4 mr = texture(metallic_roughness_texture, texture_uv(material.metallic_roughness_uv));
        mr = readable(material.metallic_roughness_uv) ? mr : vec4(1.0);
        roughness *= mr.g;
        metallic *= mr.b;
    }
    if (material.params.z >= 0.0 && base.a < material.params.z) {
        discard;
    }
    if (push.weight_joint >= 0) {
        base = vec4(heat(in_weight), 1.0);
        emissive = vec3(0.0);
        metallic = 0.0;
        roughness = 1.0;
    }
    // Without normals in the file, each face is shaded flat from its own plane.
    vec3 n = (push.flags & FLAT_NORMALS) != 0u ? cross(dFdx(in_position), dFdy(in_position))
                                                : in_normal;
    n = normalize(n);
    vec3 v = normalize(push.camera.xyz - in_position);
    float facing = dot(n, v) < 0.0 ? -1.0 : 1.0;
    n *= facing;
    float normal_scale = material.emissive.w;
    if (normal_scale != 0.0 && !plain && readable(material.normal_uv)) {
        // Tangent space from the interpolated tangent, re-orthogonalised (glTF 3.9.3).
        vec3 t = in_tangent.xyz - n * dot(n, in_tangent.xyz);
        if (dot(t, t) > 1e-12) {
            t = normalize(t);
            vec3 b = cross(n, t) * in_tangent.w * facing;
            vec3 m = texture(normal_texture, texture_uv(material.normal_uv)).xyz * 2.0 - 1.0;
            m.xy *= normal_scale;
            n = normalize(m.x * t + m.y * b + m.z * n);
        }
    }
    vec3 l = -normalize(push.light_direction.xyz);
    float ambient = push.light_direction.w;
    float n_l = max(dot(n, l), 0.0);
    float n_v = max(dot(n, v), 1e-4);
    vec3 h = normalize(l + v);
    float n_h = max(dot(n, h), 0.0);
    // GGX distribution, Smith-Schlick visibility, Schlick Fresnel (glTF Appendix B).
    float a = max(roughness * roughness, 1e-3);
    float a2 = a * a;
    float q = n_h * n_h * (a2 - 1.0) + 1.0;
    float d = a2 / (PI * q * q);
    float k = a / 2.0;
    float vis = 0.25 / ((n_l * (1.0 - k) + k) * (n_v * (1.0 - k) + k));
    vec3 f0 = mix(vec3(0.04), base.rgb, metallic);
    // Powers by multiplication: pow() is a log and an exp on CPU devices.
    float f1 = 1.0 - max(dot(v, h), 0.0);
    float f2 = f1 * f1;
    vec3 fresnel = f0 + (1.0 - f0) * (f2 * f2 * f1);
    vec3 diffuse = (1.0 - fresnel) * (1.0 - metallic) * base.rgb;
    vec3 specular = fresnel * d * vis;
    vec3 lit = (diffuse + PI * specular) * n_l * (1.0 - ambient);
    // Ambient light takes the base colour, unless the file gives the surface its own (COLLADA).
    vec3 ambient_color = material.ambient.w > 0.5 && push.weight_joint < 0 ? material.ambient.rgb
                                                                          : base.rgb;
    // Unlit (KHR_materials_unlit): the base colour alone, chosen here rather than by returning
    // early, which makes lavapipe's memory grow with every frame.
    bool unlit = material.unlit > 0.5 && push.weight_joint < 0;
    vec3 color = unlit ? base.rgb : ambient_color * ambient + lit + emissive;
    float alpha = material.params.w > 0.5 ? base.a : 1.0;
    out_color = vec4(color, alpha);
}
