//! SPIR-V compiled from `shaders/` by `build.rs`, as 32-bit words ready for a shader module.

macro_rules! spirv {
    ($file:literal) => {{
        const BYTES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv"));
        BYTES
    }};
}

/// Compute shader that skins vertices into a storage buffer (`skin_pose.comp`).
pub const SKIN_POSE_COMP: &[u8] = spirv!("skin_pose.comp");
/// The compute skinning path (`skin_vertices.comp`).
pub const SKIN_VERTICES_COMP: &[u8] = spirv!("skin_vertices.comp");
/// The palette bake's per-frame mix of every drawn instance's palette (`mix_palettes.comp`).
pub const MIX_PALETTES_COMP: &[u8] = spirv!("mix_palettes.comp");
/// The skinned mesh pass (`mesh.vert`, `mesh.frag`), and its vertex shader for vertices skinned
/// already or not at all (`mesh_unskinned.vert`).
pub const MESH_VERT: &[u8] = spirv!("mesh.vert");
pub const MESH_UNSKINNED_VERT: &[u8] = spirv!("mesh_unskinned.vert");
/// `mesh.vert` storing each vertex's position too, to read back what the vertex path computes.
pub const MESH_RECORD_VERT: &[u8] = spirv!("mesh_record.vert");
pub const MESH_FRAG: &[u8] = spirv!("mesh.frag");
/// World-space coloured lines drawn over the scene (`overlay.vert`, `overlay.frag`).
pub const OVERLAY_VERT: &[u8] = spirv!("overlay.vert");
pub const OVERLAY_FRAG: &[u8] = spirv!("overlay.frag");

/// SPIR-V bytes as words; `None` when the length is not a multiple of four or the magic number
/// is missing.
pub fn words(spirv: &[u8]) -> Option<Vec<u32>> {
    if !spirv.len().is_multiple_of(4) {
        return None;
    }
    let words: Vec<u32> = spirv
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (words.first() == Some(&0x0723_0203)).then_some(words)
}

#[cfg(test)]
mod tests {
    #[test]
    fn shaders_are_spirv() {
        for spirv in [
            super::SKIN_POSE_COMP,
            super::SKIN_VERTICES_COMP,
            super::MIX_PALETTES_COMP,
            super::MESH_VERT,
            super::MESH_UNSKINNED_VERT,
            super::MESH_RECORD_VERT,
            super::MESH_FRAG,
            super::OVERLAY_VERT,
            super::OVERLAY_FRAG,
        ] {
            let words = super::words(spirv).expect("SPIR-V magic");
            assert!(words.len() > 5);
        }
    }
}
