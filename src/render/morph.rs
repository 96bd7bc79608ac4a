//! Morph targets on the GPU: how a primitive's deltas are laid out as texels, and how each
//! instance's list of active targets (a bake's sample: of every target) is written into its palette. `morphing.glsl` reads both;
//! this module is the one place their layout is written in Rust. Holds no GPU objects.
//!
//! A primitive's deltas run vertex after vertex, and within a vertex target after target, each
//! target taking [`MorphLayout::per_target`] texels (position, then normal, then tangent, as
//! far as the mesh's targets move them), so one vertex's deltas are contiguous. The list sits in
//! a palette entry's rows: row 0 holds (active count, texels per vertex, texels per target, 0),
//! then each row two (target, weight) pairs, every number stored as a float (exact up to 2^24,
//! and safe from devices that flush denormals, which small integers' bit patterns would be).

use super::palette::JointRows;
use crate::model::Primitive;
use glam::Vec4;

/// How one mesh's deltas are laid out (every primitive of a mesh has the same targets).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MorphLayout {
    /// The mesh's morph targets.
    pub targets: u32,
    /// Texels per target and vertex: 1 (positions), 2 (and normals) or 3 (and tangents).
    pub per_target: u32,
}

impl MorphLayout {
    /// The layout of the deltas of `primitives` (a mesh's, which share their targets); `None`
    /// where no target moves anything.
    pub fn of(primitives: &[Primitive]) -> Option<Self> {
        let targets = primitives.iter().flat_map(|p| &p.morph_targets);
        let (mut positions, mut normals, mut tangents) = (false, false, false);
        for t in targets {
            positions |= t.positions.is_some();
            normals |= t.normals.is_some();
            tangents |= t.tangents.is_some();
        }
        let per_target = if tangents {
            3
        } else if normals {
            2
        } else if positions {
            1
        } else {
            return None;
        };
        Some(Self {
            targets: primitives[0].morph_targets.len() as u32,
            per_target,
        })
    }

    /// Texels per vertex.
    pub fn per_vertex(&self) -> u32 {
        self.targets * self.per_target
    }

    /// Palette entries a list of every target needs: the header row and a row per two targets.
    pub fn list_entries(&self) -> u32 {
        (1 + self.targets.div_ceil(2)).div_ceil(3)
    }

    /// `primitive`'s deltas as texels, laid out as the module comment says.
    pub fn deltas(&self, primitive: &Primitive) -> Vec<Vec4> {
        let mut out = Vec::with_capacity(primitive.vertex_count() * self.per_vertex() as usize);
        for v in 0..primitive.vertex_count() {
            for t in &primitive.morph_targets {
                let at = |stream: &Option<Vec<glam::Vec3>>| {
                    stream.as_ref().map_or(Vec4::ZERO, |d| d[v].extend(0.0))
                };
                out.extend(
                    [at(&t.positions), at(&t.normals), at(&t.tangents)]
                        .into_iter()
                        .take(self.per_target as usize),
                );
            }
        }
        out
    }

    /// Writes the list of the targets whose weight is not 0 into `entries`
    /// ([`MorphLayout::list_entries`] of them).
    pub fn write_list(&self, weights: &[f32], entries: &mut [JointRows]) {
        self.write_targets(weights, |w| w != 0.0, entries);
    }

    /// Writes the list of every target, whatever its weight: a bake's, whose samples must list
    /// the same targets in the same rows for their rows to be mixed.
    pub fn write_every(&self, weights: &[f32], entries: &mut [JointRows]) {
        self.write_targets(weights, |_| true, entries);
    }

    fn write_targets(
        &self,
        weights: &[f32],
        listed: impl Fn(f32) -> bool,
        entries: &mut [JointRows],
    ) {
        let rows: &mut [Vec4] = bytemuck::cast_slice_mut(entries);
        let mut active = 0;
        for (t, &w) in weights.iter().enumerate().filter(|(_, &w)| listed(w)) {
            let row = &mut rows[1 + active / 2];
            let pair = [t as f32, w];
            if active % 2 == 0 {
                (row.x, row.y) = (pair[0], pair[1]);
            } else {
                (row.z, row.w) = (pair[0], pair[1]);
            }
            active += 1;
        }
        rows[0] = Vec4::new(
            active as f32,
            self.per_vertex() as f32,
            self.per_target as f32,
            0.0,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::MorphTarget;
    use glam::Vec3;

    #[test]
    fn lists_only_active_targets_in_pairs() {
        let layout = MorphLayout {
            targets: 5,
            per_target: 2,
        };
        assert_eq!(layout.list_entries(), 2);
        let mut entries = [[Vec4::splat(9.0); 3]; 2];
        layout.write_list(&[0.0, 0.5, 0.0, 0.25, 1.0], &mut entries);
        let rows: &[Vec4] = bytemuck::cast_slice(&entries);
        assert_eq!(rows[0], Vec4::new(3.0, 10.0, 2.0, 0.0));
        assert_eq!(rows[1], Vec4::new(1.0, 0.5, 3.0, 0.25));
        assert_eq!(rows[2].truncate().truncate(), glam::Vec2::new(4.0, 1.0));
    }

    #[test]
    fn deltas_run_vertex_by_vertex_with_missing_streams_zero() {
        let target = |p: f32, n: Option<f32>| MorphTarget {
            positions: Some(vec![Vec3::splat(p), Vec3::splat(p + 1.0)]),
            normals: n.map(|n| vec![Vec3::splat(n); 2]),
            tangents: None,
        };
        let primitive = Primitive {
            morph_targets: vec![target(1.0, Some(5.0)), target(3.0, None)],
            ..two_vertices()
        };
        let layout = MorphLayout::of(std::slice::from_ref(&primitive)).unwrap();
        assert_eq!(
            layout,
            MorphLayout {
                targets: 2,
                per_target: 2
            }
        );
        let texels = layout.deltas(&primitive);
        let x: Vec<f32> = texels.iter().map(|t| t.x).collect();
        assert_eq!(x, [1.0, 5.0, 3.0, 0.0, 2.0, 5.0, 4.0, 0.0]);
    }

    fn two_vertices() -> Primitive {
        Primitive {
            topology: crate::model::Topology::Points,
            positions: vec![Vec3::ZERO; 2],
            normals: vec![Vec3::Z; 2],
            normals_generated: false,
            uvs: None,
            uvs1: None,
            tangents: None,
            tangents_generated: false,
            influences: Vec::new(),
            indices: None,
            material: None,
            morph_targets: Vec::new(),
            min: Vec3::ZERO,
            max: Vec3::ZERO,
        }
    }
}
