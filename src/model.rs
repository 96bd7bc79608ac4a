//! Scene data: what a model file becomes once imported and validated, independent of its format.
//!
//! Owns the plain data every later stage reads: nodes (parent before child), meshes, skins,
//! clips, materials and texture references. Holds no file-format types and does no I/O; the
//! invariants listed on each type are established by the importer and relied on downstream.

use crate::anim::{Clip, Influences, Skeleton, Skin};
use glam::{Vec2, Vec3, Vec4};
use std::path::PathBuf;
use std::sync::Arc;

/// An imported model. `nodes`, `skeleton.parents` and `skeleton.rest` share one index space in
/// which every parent precedes its children.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// The file name, for messages.
    pub name: String,
    pub nodes: Vec<Node>,
    pub skeleton: Skeleton,
    /// Nodes the default scene draws, as roots of their subtrees.
    pub scene_roots: Vec<u32>,
    pub meshes: Vec<Mesh>,
    pub skins: Vec<Skin>,
    pub clips: Vec<Clip>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub images: Vec<Image>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Node {
    pub name: Option<String>,
    /// The node's index in the source file.
    pub source: u32,
    pub mesh: Option<u32>,
    /// Set only where the mesh has joint influences; such a node is placed by its joints alone.
    pub skin: Option<u32>,
}

#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub name: Option<String>,
    pub primitives: Vec<Primitive>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    Points,
    /// Index pairs (strips and loops are expanded at import).
    Lines,
    /// Index triples (strips and fans are expanded at import).
    Triangles,
}

impl Topology {
    pub fn name(self) -> &'static str {
        match self {
            Topology::Points => "points",
            Topology::Lines => "lines",
            Topology::Triangles => "triangles",
        }
    }
}

/// One set of four joint influences per vertex. Weights are decoded to floats; across all sets
/// of a vertex they are non-negative and sum to 1, and every joint with a non-zero weight is a
/// valid index into the skin of each node that draws the mesh (others are 0).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InfluenceSet {
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
}

/// Vertex streams of equal length, finite; `indices` (or the vertex order) follow `topology`.
#[derive(Clone, Debug)]
pub struct Primitive {
    pub topology: Topology,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// True where the file had no normals and they were computed from the faces.
    pub normals_generated: bool,
    pub uvs: Option<Vec<Vec2>>,
    /// Zero, one or two sets (up to eight influences per vertex).
    pub influences: Vec<InfluenceSet>,
    /// Every index is below the vertex count.
    pub indices: Option<Vec<u32>>,
    pub material: Option<u32>,
    pub morph_targets: usize,
    /// Bounds of the bind-pose positions.
    pub min: Vec3,
    pub max: Vec3,
}

impl Primitive {
    /// The influence sets as the CPU skinning reads them.
    pub fn influence_views(&self) -> Vec<Influences<'_>> {
        self.influences
            .iter()
            .map(|s| Influences {
                joints: &s.joints,
                weights: &s.weights,
            })
            .collect()
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The most non-zero influences on any one vertex.
    pub fn max_influences(&self) -> usize {
        (0..self.vertex_count())
            .map(|v| {
                self.influences
                    .iter()
                    .map(|s| s.weights[v].iter().filter(|&&w| w != 0.0).count())
                    .sum::<usize>()
            })
            .max()
            .unwrap_or(0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AlphaMode {
    Opaque,
    Mask,
    Blend,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureRef {
    pub texture: u32,
    pub tex_coord: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: Option<String>,
    pub base_color: Vec4,
    pub base_color_texture: Option<TextureRef>,
    pub metallic: f32,
    pub roughness: f32,
    /// Roughness in green, metalness in blue (glTF 3.9.2).
    pub metallic_roughness_texture: Option<TextureRef>,
    pub emissive: Vec3,
    pub emissive_strength: f32,
    pub emissive_texture: Option<TextureRef>,
    pub normal_texture: Option<TextureRef>,
    pub alpha_mode: AlphaMode,
    pub alpha_cutoff: f32,
    pub double_sided: bool,
}

impl Default for Material {
    /// glTF's default material.
    fn default() -> Self {
        Self {
            name: None,
            base_color: Vec4::ONE,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            emissive: Vec3::ZERO,
            emissive_strength: 1.0,
            emissive_texture: None,
            normal_texture: None,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    Nearest,
    Linear,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampler {
    pub mag: Filter,
    pub min: Filter,
    /// `None` samples the base level only.
    pub mipmap: Option<Filter>,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
}

impl Default for Sampler {
    fn default() -> Self {
        Self {
            mag: Filter::Linear,
            min: Filter::Linear,
            mipmap: Some(Filter::Linear),
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub image: u32,
    pub sampler: Sampler,
}

/// Where an image's encoded bytes are; images are decoded by the renderer, not at import.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageSource {
    Embedded(Arc<[u8]>),
    File(PathBuf),
    /// The reference itself is broken (bad data URI, view outside its buffer): why.
    Unreadable(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub name: Option<String>,
    pub mime_type: Option<String>,
    pub source: ImageSource,
}

impl Model {
    /// Node indices in source-file order: `by_source()[i]` is the node the file calls `nodes[i]`.
    pub fn by_source(&self) -> Vec<u32> {
        let mut map = vec![0; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            map[node.source as usize] = i as u32;
        }
        map
    }

    /// True for nodes that some skin uses as a joint.
    pub fn joint_flags(&self) -> Vec<bool> {
        let mut flags = vec![false; self.nodes.len()];
        for skin in &self.skins {
            for &j in &skin.joints {
                flags[j as usize] = true;
            }
        }
        flags
    }
}
