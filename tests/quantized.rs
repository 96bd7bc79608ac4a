//! `Quantized.gltf` (`tools/make_quantized.py`): every vertex encoding `KHR_mesh_quantization`
//! allows, dequantized by node transforms or inverse bind matrices, places the file's float
//! reference surface within half a quantization step, at rest and along the clip.

use glam::{Vec2, Vec3};
use marrow::anim::SkinningMethod;
use marrow::evaluate::{cpu_pose, cpu_positions, Placement};
use serde_json::Value;
use std::path::Path;

/// The angle between two directions, as the chord between their unit vectors (exact to f32
/// precision where `acos` of the dot product is not, below about 3e-4).
fn chord(a: Vec3, b: Vec3) -> f32 {
    a.normalize().distance(b.normalize())
}

/// Every quantized mesh against the reference, placed, at rest and along the clip: half a step
/// of its encoding per axis. A type's step is the extent it covers over
/// its levels: 2^bits − 1 unsigned, from the lowest value; 2^(bits−1) − 1 each way signed,
/// from the middle.
#[test]
fn every_quantized_encoding_places_the_reference_surface() {
    let model = marrow::import::load(Path::new("tests/assets/Quantized.gltf")).unwrap();
    let levels = |name: &str| -> f32 {
        let signed = !name.contains("UNSIGNED");
        let bits = if name.contains("BYTE") { 8 } else { 16 };
        if signed {
            2.0 * ((1u32 << (bits - 1)) - 1) as f32
        } else {
            ((1u32 << bits) - 1) as f32
        }
    };
    let report = cpu_pose(&model, None, 0.0);
    let by_name = |name: &str| {
        report
            .meshes
            .iter()
            .position(|m| m.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no mesh {name}"))
    };
    let mesh_of = |name: &str| {
        let m = model
            .meshes
            .iter()
            .find(|m| m.name.as_deref() == Some(name));
        &m.unwrap().primitives[0]
    };
    let reference = mesh_of("reference");
    let extent = (reference.max - reference.min).max_element();
    let mut checked = 0;
    for mesh in &model.meshes {
        let name = mesh.name.as_deref().unwrap();
        let Some(encoding) = name.strip_prefix("POSITION ") else {
            continue;
        };
        let p = &mesh.primitives[0];
        // Copies without the morph targets are compared with the reference's base shape.
        let reference_pose = &report.meshes[by_name("reference")];
        let placed_ref: Vec<[f32; 3]> = if p.morph_targets.is_empty() {
            let node = &report.nodes[reference_pose.node as usize];
            let world = glam::Mat4::from_cols_array(&node.world);
            cpu_positions(
                reference,
                Placement::Rigid(world),
                &[],
                SkinningMethod::Linear,
            )
            .iter()
            .map(|v| v.to_array())
            .collect()
        } else {
            reference_pose.positions.clone()
        };
        let placed = &report.meshes[by_name(name)].positions;
        let step = extent / levels(encoding);
        let bound = 0.5 * 3f32.sqrt() * step * (1 + p.morph_targets.len()) as f32 + 1e-6;
        let error = placed
            .iter()
            .zip(&placed_ref)
            .map(|(a, b)| Vec3::from(*a).distance(Vec3::from(*b)))
            .fold(0.0, f32::max);
        assert!(error <= bound, "{name}: {error} > {bound}");
        // Normals and tangents in normalized BYTE or SHORT: ½ / top per component.
        let direction_bound =
            |bits: u32| 3f32.sqrt() * 0.5 / ((1u32 << (bits - 1)) - 1) as f32 * 1.01;
        let normal_bits = if encoding.contains("BYTE") { 8 } else { 16 };
        let tangent_bits = 24 - normal_bits;
        for (n, r) in p.normals.iter().zip(&reference.normals) {
            let e = chord(*n, *r);
            assert!(
                e <= direction_bound(normal_bits),
                "{name}: normal off by {e}"
            );
        }
        for (t, r) in p
            .tangents
            .as_ref()
            .unwrap()
            .iter()
            .zip(reference.tangents.as_ref().unwrap())
        {
            let e = chord(t.truncate(), r.truncate());
            assert!(
                e <= direction_bound(tangent_bits),
                "{name}: tangent off by {e}"
            );
            assert_eq!(t.w, r.w, "{name}: handedness");
        }
        // Texture coordinates through the material's KHR_texture_transform.
        let json: Value =
            serde_json::from_slice(&std::fs::read("tests/assets/Quantized.gltf").unwrap()).unwrap();
        let transform = &json["materials"][p.material.unwrap() as usize]["pbrMetallicRoughness"]
            ["baseColorTexture"]["extensions"]["KHR_texture_transform"];
        let v2 =
            |v: &Value| Vec2::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32);
        let (offset, scale) = (v2(&transform["offset"]), v2(&transform["scale"]));
        let uv_extent = {
            let uvs = reference.uvs.as_ref().unwrap();
            let (lo, hi) = uvs
                .iter()
                .fold((Vec2::MAX, Vec2::MIN), |(l, h), &u| (l.min(u), h.max(u)));
            (hi - lo).max_element()
        };
        let uv_bound = 0.5 * 2f32.sqrt() * uv_extent / levels(encoding) + 1e-6;
        for (uv, r) in p
            .uvs
            .as_ref()
            .unwrap()
            .iter()
            .zip(reference.uvs.as_ref().unwrap())
        {
            let e = (offset + *uv * scale).distance(*r);
            assert!(
                e <= uv_bound,
                "{name}: texture coordinate off by {e} > {uv_bound}"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 8);

    // The skinned ones, whose dequantization is in their inverse bind matrices, along the clip.
    let skinned = mesh_of("skinned reference");
    let extent = (skinned.max - skinned.min).max_element();
    for t in [0.0, 0.4, 1.0, 1.55, 2.0] {
        let report = cpu_pose(&model, Some(0), t);
        let at = |name: &str| {
            let m = report
                .meshes
                .iter()
                .find(|m| m.name.as_deref() == Some(name));
            m.unwrap().positions.clone()
        };
        let want = at("skinned reference");
        for (name, levels) in [
            ("skinned SHORT", 65534.0),
            ("skinned UNSIGNED_SHORT normalized", 65535.0),
        ] {
            let bound = 0.5 * 3f32.sqrt() * extent / levels + 1e-6;
            let error = at(name)
                .iter()
                .zip(&want)
                .map(|(a, b)| Vec3::from(*a).distance(Vec3::from(*b)))
                .fold(0.0, f32::max);
            assert!(error <= bound, "{name} at {t}: {error} > {bound}");
        }
    }
}
