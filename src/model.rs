//! Scene data: what a model file becomes once imported and validated, independent of its format.
//!
//! Owns the plain data every later stage reads: nodes (parent before child), meshes, skins,
//! clips, materials, texture references and cameras, and the bounds its vertices keep to while
//! animating (`bounds`). Holds no file-format types and does no
//! I/O; the invariants listed on each type are established by the importer and relied on
//! downstream.
#![warn(missing_docs)]

mod bounds;

pub use bounds::ModelBounds;

use crate::anim::{Clip, Influences, Skeleton, Skin};
use glam::{Vec2, Vec3, Vec4};
use std::path::PathBuf;
use std::sync::Arc;

/// An imported model. `nodes`, `skeleton.parents` and `skeleton.rest` share one index space in
/// which every parent precedes its children: marrow's node order. Every node index in the
/// model (skin joints, track targets, scene roots) is in that order; [`Node::source`] leads
/// back to the file's order.
///
/// Every index the model holds (node, mesh, skin, material, texture, image) is in range, and
/// the world space its nodes build is metres with Y up: glTF's own convention, COLLADA's
/// `unit` and `up_axis` are converted by a synthetic root node, FBX's by ufbx on loading. The importers guarantee all
/// of this; a hand-built model must keep it.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// The file name, for messages.
    pub name: String,
    /// Every node, in marrow's order.
    pub nodes: Vec<Node>,
    /// The node hierarchy and rest transforms, one entry per node of `nodes`.
    pub skeleton: Skeleton,
    /// Nodes the default scene draws, as roots of their subtrees (glTF: the default scene, else
    /// the first, else every root node; COLLADA: the synthetic root; FBX: the implicit root).
    pub scene_roots: Vec<u32>,
    /// Meshes, as [`Node::mesh`] indexes them.
    pub meshes: Vec<Mesh>,
    /// Skins, as [`Node::skin`] indexes them.
    pub skins: Vec<Skin>,
    /// Animations, in the file's order (COLLADA: one per `animation_clip`, else one for all
    /// its animations; FBX: one per animation stack).
    pub clips: Vec<Clip>,
    /// Materials, as [`Primitive::material`] indexes them.
    pub materials: Vec<Material>,
    /// Textures, as [`TextureRef::texture`] indexes them.
    pub textures: Vec<Texture>,
    /// Images, as [`Texture::image`] indexes them.
    pub images: Vec<Image>,
    /// The file's cameras, in its order (glTF `cameras`; none from COLLADA or FBX).
    pub cameras: Vec<SceneCamera>,
    /// What the importer changed on the way in (e.g. influences it dropped), for `inspect`.
    pub notes: Vec<String>,
    /// The format's extensions the file uses that the importer read (glTF: those of
    /// `extensionsUsed` in [`SUPPORTED_EXTENSIONS`](crate::import::SUPPORTED_EXTENSIONS)).
    pub extensions_read: Vec<String>,
    /// The optional extensions the file uses that the importer does not read: the model is
    /// drawn without them. (A file that requires one is refused.)
    pub extensions_ignored: Vec<String>,
    /// Where the drawn vertices can be in any pose of the clips, built by the importers from
    /// everything above ([`ModelBounds::of`]); code that changes the model afterwards calls
    /// [`Model::update_bounds`].
    pub bounds: ModelBounds,
}

/// A camera of the file: how it projects, and the node that places it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCamera {
    /// The camera's name in the file, if any.
    pub name: Option<String>,
    /// The first node (in the file's order) that carries it, in marrow's order; `None` when no
    /// node does. The camera looks down the node's -Z with +Y up; its scale is left out.
    pub node: Option<u32>,
    /// How it projects.
    pub projection: Projection,
}

/// How a camera maps what it sees onto the image: glTF's two kinds, distances in world units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole.
    Perspective {
        /// Field of view from the image's top to its bottom, in radians, in (0, π).
        yfov: f32,
        /// Width over height as the file gives it (renderers may use the image's own).
        aspect_ratio: Option<f32>,
        /// Distance of the near plane, above 0.
        znear: f32,
        /// Distance of the far plane, beyond `znear`; `None` is infinitely far.
        zfar: Option<f32>,
    },
    /// Parallel rays.
    Orthographic {
        /// Half the width of the view, not 0.
        xmag: f32,
        /// Half the height of the view, not 0.
        ymag: f32,
        /// Distance of the near plane, 0 or more.
        znear: f32,
        /// Distance of the far plane, beyond `znear`.
        zfar: f32,
    },
}

/// One node of the hierarchy; its parent and rest transform are in [`Model::skeleton`] at the
/// same index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Node {
    /// The node's name in the file, if any.
    pub name: Option<String>,
    /// The node's index in the source file: glTF's `nodes[source]`; for COLLADA, 0 is the
    /// synthetic root and the file's nodes follow depth first in document order; for FBX, ufbx's
    /// node index (0 is the scene's implicit root). The sources of a model's nodes are
    /// `0..nodes.len()`, each once.
    pub source: u32,
    /// The mesh it draws, an index into [`Model::meshes`].
    pub mesh: Option<u32>,
    /// The skin that deforms its mesh, an index into [`Model::skins`]. Set only where the mesh
    /// has joint influences; such a node is placed by its joints alone.
    pub skin: Option<u32>,
}

/// A mesh: primitives drawn together by every node that names it.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// The mesh's name in the file, if any.
    pub name: Option<String>,
    /// Its primitives, in the file's order; all have the same number of morph targets.
    pub primitives: Vec<Primitive>,
    /// The morph targets' weights where no node or clip sets them (glTF `mesh.weights`; zeros
    /// where the file gives none), one per target.
    pub weights: Vec<f32>,
    /// The targets' names (glTF `extras.targetNames`), one per target where the file names
    /// them, else empty.
    pub target_names: Vec<String>,
}

impl Mesh {
    /// The number of morph targets of each of its primitives.
    pub fn morph_targets(&self) -> usize {
        self.weights.len()
    }
}

/// One morph target of a primitive: per-vertex displacements added, scaled by the target's
/// weight, to the bind-pose streams before skinning (glTF 2.0 §3.7.2.2). Each stream the target
/// has holds one finite delta per vertex of its primitive; a stream it lacks moves nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MorphTarget {
    /// Position displacements, in the mesh's own space.
    pub positions: Option<Vec<Vec3>>,
    /// Normal displacements (the morphed normal is renormalised after skinning).
    pub normals: Option<Vec<Vec3>>,
    /// Tangent displacements (xyz; the handedness in the base tangent's w is kept).
    pub tangents: Option<Vec<Vec3>>,
}

/// How a primitive's indices (or, without indices, its vertices in order) form elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// One point per index.
    Points,
    /// Index pairs (strips and loops are expanded at import).
    Lines,
    /// Index triples (strips and fans are expanded at import).
    Triangles,
}

impl Topology {
    /// A lowercase name for messages (`points`, `lines`, `triangles`).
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
    /// Per vertex, four indices into [`Skin::joints`](crate::anim::Skin::joints).
    pub joints: Vec<[u16; 4]>,
    /// Per vertex, the weights of those four joints.
    pub weights: Vec<[f32; 4]>,
}

/// Vertex streams of equal length, finite; `indices` (or the vertex order) follow `topology`.
/// Positions, normals and tangents are in the mesh's own space: the node's local space for a
/// rigid mesh, the bind-pose space of its skin for a skinned one.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// How `indices` (or the vertex order) form elements.
    pub topology: Topology,
    /// Bind-pose vertex positions, in the file's units (glTF's are metres).
    pub positions: Vec<Vec3>,
    /// One normal per vertex: the file's as stored, or, where it has none, unit-length
    /// area-weighted face normals (+Z where the faces give no direction).
    pub normals: Vec<Vec3>,
    /// True where the file had no normals and they were computed from the faces.
    pub normals_generated: bool,
    /// The first texture-coordinate set (glTF `TEXCOORD_0`), decoded to floats, with glTF's
    /// orientation (v grows downwards; COLLADA's are flipped to it).
    pub uvs: Option<Vec<Vec2>>,
    /// The second set (glTF `TEXCOORD_1`), decoded like `uvs`. Sets 2 and above are not
    /// imported.
    pub uvs1: Option<Vec<Vec2>>,
    /// xyz: tangent, w: handedness of the bitangent; present when the file has them or when a
    /// normal map needs them (then generated by MikkTSpace).
    pub tangents: Option<Vec<Vec4>>,
    /// True where the tangents were generated by MikkTSpace.
    pub tangents_generated: bool,
    /// Zero, one or two sets (up to eight influences per vertex: a file's strongest eight,
    /// renormalised, where it gives more; [`Model::notes`] says so).
    pub influences: Vec<InfluenceSet>,
    /// Every index is below the vertex count, and lists hold whole elements (pairs, triples).
    pub indices: Option<Vec<u32>>,
    /// Its material, an index into [`Model::materials`]; `None` draws the renderer's default.
    pub material: Option<u32>,
    /// Its morph targets, as many as [`Mesh::weights`] has weights.
    pub morph_targets: Vec<MorphTarget>,
    /// Lower corner of the bind-pose positions' bounds (zero without vertices). Skinned
    /// vertices may move outside these bounds.
    pub min: Vec3,
    /// Upper corner of the bind-pose positions' bounds (zero without vertices).
    pub max: Vec3,
}

impl Primitive {
    /// The influence sets as the CPU skinning ([`crate::anim::skin_vertices`]) reads them;
    /// allocates one small view per set.
    pub fn influence_views(&self) -> Vec<Influences<'_>> {
        self.influences
            .iter()
            .map(|s| Influences {
                joints: &s.joints,
                weights: &s.weights,
            })
            .collect()
    }

    /// The number of vertices (of every stream).
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The most non-zero influences on any one vertex (0 for a rigid primitive); walks every
    /// vertex.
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

/// How a material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AlphaMode {
    /// Alpha is ignored: the surface is opaque.
    Opaque,
    /// Fully opaque where alpha reaches [`Material::alpha_cutoff`], invisible elsewhere.
    Mask,
    /// Alpha blends the surface over what is behind it.
    Blend,
}

/// A material's use of one texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// An index into [`Model::textures`].
    pub texture: u32,
    /// The `TEXCOORD_n` set it reads (glTF: `KHR_texture_transform`'s `texCoord` where it
    /// gives one, else the reference's own). Sets 0 and 1 are imported ([`Primitive::uvs`],
    /// [`Primitive::uvs1`]); a texture on a set its primitive lacks, or on set 2 or above, is
    /// drawn with its factor alone, and [`Model::notes`] says so.
    pub tex_coord: u32,
    /// How the set's coordinates are moved before the texture is read.
    pub transform: TextureTransform,
}

/// An affine map of texture coordinates (`KHR_texture_transform`): scale, then rotation, then
/// offset, `T(offset) · R(rotation) · S(scale)`. Every value is finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureTransform {
    /// Added last, in texture coordinates.
    pub offset: Vec2,
    /// Radians, counter-clockwise in texture space (u right, v down): a point on the u axis
    /// turns towards negative v. So do the extension's JSON example and the Khronos sample
    /// viewer; the GLSL sample in the extension's README has the transpose (glTF issue #1563).
    pub rotation: f32,
    /// Multiplies u and v first.
    pub scale: Vec2,
}

impl Default for TextureTransform {
    /// The identity: coordinates read as stored.
    fn default() -> Self {
        Self {
            offset: Vec2::ZERO,
            rotation: 0.0,
            scale: Vec2::ONE,
        }
    }
}

impl TextureTransform {
    /// The map as two rows: `u' = rows[0] · (u, v, 1)` and `v' = rows[1] · (u, v, 1)`.
    pub fn rows(&self) -> [Vec3; 2] {
        let (s, c) = self.rotation.sin_cos();
        [
            Vec3::new(c * self.scale.x, s * self.scale.y, self.offset.x),
            Vec3::new(-s * self.scale.x, c * self.scale.y, self.offset.y),
        ]
    }

    /// Where `uv` reads the texture.
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let p = uv.extend(1.0);
        let [u, v] = self.rows();
        Vec2::new(u.dot(p), v.dot(p))
    }

    /// True when coordinates are read as stored.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }
}

/// A metallic-roughness material (glTF 2.0 §3.9). Factors are linear; each texture multiplies
/// its factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name in the file, if any.
    pub name: Option<String>,
    /// Linear RGBA factor (COLLADA: the diffuse colour).
    pub base_color: Vec4,
    /// sRGB-encoded RGBA texture, multiplied by `base_color`.
    pub base_color_texture: Option<TextureRef>,
    /// Metalness, 0 (dielectric) to 1 (metal).
    pub metallic: f32,
    /// Perceptual roughness, 0 (smooth) to 1 (rough).
    pub roughness: f32,
    /// Roughness in green, metalness in blue (glTF 3.9.2).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// Linear RGB emitted light factor (COLLADA: the emission colour).
    pub emissive: Vec3,
    /// Multiplies `emissive` (`KHR_materials_emissive_strength`; 1 without it).
    pub emissive_strength: f32,
    /// sRGB-encoded RGB texture, multiplied by `emissive`.
    pub emissive_texture: Option<TextureRef>,
    /// The ambient light's colour on this surface, where the file gives one (COLLADA's common
    /// profile); without it, ambient light takes the base colour.
    pub ambient: Option<Vec3>,
    /// Tangent-space normal map (linear data).
    pub normal_texture: Option<TextureRef>,
    /// Scales the normal map's x and y.
    pub normal_scale: f32,
    /// How alpha is used.
    pub alpha_mode: AlphaMode,
    /// The alpha threshold of [`AlphaMode::Mask`] (0.5 unless the file says otherwise).
    pub alpha_cutoff: f32,
    /// True where back faces are drawn too (glTF `doubleSided`).
    pub double_sided: bool,
    /// Drawn without light (`KHR_materials_unlit`): the surface's colour is the base colour
    /// (`base_color` × `base_color_texture`); alpha and sidedness still apply, every other
    /// property is only a fallback for renderers without the extension.
    pub unlit: bool,
}

impl Material {
    /// Its texture references by use, each named as messages name it: base colour,
    /// metallic-roughness, normal, emissive.
    pub fn textures(&self) -> [(&'static str, Option<TextureRef>); 4] {
        [
            ("base colour", self.base_color_texture),
            ("metallic-roughness", self.metallic_roughness_texture),
            ("normal", self.normal_texture),
            ("emissive", self.emissive_texture),
        ]
    }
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
            ambient: None,
            normal_texture: None,
            normal_scale: 1.0,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            unlit: false,
        }
    }
}

/// Texel filtering.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// The nearest texel (or mip level).
    Nearest,
    /// Linear between texels (or mip levels).
    Linear,
}

/// What texture coordinates outside `[0, 1]` read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// The texture tiles.
    Repeat,
    /// The texture tiles, every other copy mirrored.
    MirroredRepeat,
    /// The edge texels extend outwards.
    ClampToEdge,
}

/// How a texture is filtered and wrapped (glTF `sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampler {
    /// Filter when magnified.
    pub mag: Filter,
    /// Filter within a mip level when minified.
    pub min: Filter,
    /// `None` samples the base level only.
    pub mipmap: Option<Filter>,
    /// Wrapping along u.
    pub wrap_s: Wrap,
    /// Wrapping along v.
    pub wrap_t: Wrap,
}

impl Default for Sampler {
    /// What glTF uses where a texture names no sampler or leaves a field out: linear filtering
    /// with linear mipmaps, repeating.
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

/// An image and how to sample it.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// An index into [`Model::images`].
    pub image: u32,
    /// Filtering and wrapping.
    pub sampler: Sampler,
}

/// Where an image's encoded bytes are.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageSource {
    /// Bytes the model file carries itself: a buffer view or a data URI.
    Embedded(Arc<[u8]>),
    /// A relative URI (percent-decoded) joined to the model's folder; read at import.
    File(PathBuf),
    /// The reference itself is broken (bad data URI, view outside its buffer): why.
    Unreadable(String),
}

/// Decoded RGBA8 pixels, rows top to bottom, the bytes as the file encodes them (no colour-space
/// conversion; whether they are sRGB depends on the texture's use).
#[derive(Clone, PartialEq)]
pub struct Pixels {
    /// Width in pixels, 1 to 16,384.
    pub width: u32,
    /// Height in pixels, 1 to 16,384.
    pub height: u32,
    /// `width × height × 4` bytes.
    pub rgba: Vec<u8>,
}

impl std::fmt::Debug for Pixels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pixels({}x{})", self.width, self.height)
    }
}

/// An image as the file names it, decoded at import.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// The image's name in the file, if any.
    pub name: Option<String>,
    /// The MIME type the file declares, if any (decoding goes by content, not by this).
    pub mime_type: Option<String>,
    /// Where the encoded bytes are.
    pub source: ImageSource,
    /// Decoded at import; where the image could not be read or decoded, why (a model with a
    /// broken image still loads, and its materials use their factors).
    pub pixels: Result<Arc<Pixels>, String>,
}

impl Model {
    /// Node indices in source-file order: `by_source()[i]` is the node the file calls `nodes[i]`.
    /// Allocates the map; relies on the sources being `0..nodes.len()` (see [`Node::source`]).
    pub fn by_source(&self) -> Vec<u32> {
        let mut map = vec![0; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            map[node.source as usize] = i as u32;
        }
        map
    }

    /// True for nodes that some skin uses as a joint, one flag per node in marrow's order;
    /// allocates.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The extension's own example: offset (0, 1), a quarter turn and half scale show "the lower
    /// left quadrant of the source image, rotated clockwise 90°".
    #[test]
    fn texture_transforms_follow_the_extensions_example() {
        let t = TextureTransform {
            offset: Vec2::new(0.0, 1.0),
            rotation: std::f32::consts::FRAC_PI_2,
            scale: Vec2::splat(0.5),
        };
        let close = |a: Vec2, b: [f32; 2]| (a - Vec2::from(b)).length() < 1e-6;
        // The image's top left corner shows its bottom left, its top right the centre.
        assert!(close(t.apply(Vec2::new(0.0, 0.0)), [0.0, 1.0]));
        assert!(close(t.apply(Vec2::new(1.0, 0.0)), [0.0, 0.5]));
        assert!(close(t.apply(Vec2::new(0.0, 1.0)), [0.5, 1.0]));
        assert!(close(t.apply(Vec2::new(1.0, 1.0)), [0.5, 0.5]));
        // Scale first, then rotation: a stretched u turns whole.
        let stretched = TextureTransform {
            scale: Vec2::new(2.0, 1.0),
            rotation: std::f32::consts::FRAC_PI_2,
            ..TextureTransform::default()
        };
        assert!(close(stretched.apply(Vec2::X), [0.0, -2.0]));
        assert!(TextureTransform::default().is_identity());
        assert!(!t.is_identity());
        assert_eq!(
            TextureTransform::default().rows(),
            [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)]
        );
    }
}
