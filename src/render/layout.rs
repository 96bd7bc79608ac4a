//! The bytes the shaders read, laid out in Rust: vertex formats and how the pipelines feed
//! them to `shaders/`, push-constant blocks, the material uniform block and indirect draw
//! commands. Each is written twice, here and in GLSL; the tests below read the GLSL and check
//! every member's type and offset against these declarations. Holds no GPU objects.

use super::{Animation, HeatMap};
use crate::gpu::VertexAttribute;
use ash::vk;
use std::mem::{offset_of, size_of};

/// A vertex of the mesh pass, interleaved, as `mesh_skinned.glsl` reads it (see
/// [`skinning_attributes`]) and `skin_vertices.comp` reads it as [`VERTEX_TEXELS`] RGBA32UI
/// texels.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub joints0: [u16; 4],
    pub weights0: [f32; 4],
    pub joints1: [u16; 4],
    /// Unused: keeps `uv`, `weights1` and `tangent` each on one whole texel.
    pub spare: [u32; 2],
    /// xy: texture coordinate set 0, zw: set 1.
    pub uv: [f32; 4],
    pub weights1: [f32; 4],
    pub tangent: [f32; 4],
}

/// 16-byte texels per [`Vertex`] (`skin_vertices.comp`).
pub const VERTEX_TEXELS: u64 = (size_of::<Vertex>() / 16) as u64;

/// What `skin_vertices.comp` writes per vertex and instance, four RGBA32F texels, and
/// `mesh_unskinned.vert` reads ([`skinned_attributes`]).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SkinnedVertex {
    /// w: the weight of the joint the heat map shows.
    pub position: [f32; 4],
    pub normal: [f32; 4],
    /// xy: texture coordinate set 0, zw: set 1.
    pub uv: [f32; 4],
    pub tangent: [f32; 4],
}

/// 16-byte texels per [`SkinnedVertex`].
pub const SKINNED_TEXELS: u64 = (size_of::<SkinnedVertex>() / 16) as u64;

/// `local_size_x` of `skin_vertices.comp`.
pub const SKIN_WORKGROUP: u32 = 64;

/// `local_size_x` of `mix_palettes.comp`.
pub const MIX_WORKGROUP: u32 = 64;

/// `local_size_x` of `skin_pose.comp`.
pub const SKIN_POSE_WORKGROUP: u32 = 64;

fn attribute(location: u32, format: vk::Format, offset: usize) -> VertexAttribute {
    VertexAttribute {
        location,
        format,
        offset: offset as u32,
    }
}

/// [`Vertex`] as `mesh.vert` and `mesh_record.vert` (`mesh_skinned.glsl`) read it.
pub fn skinning_attributes() -> [VertexAttribute; 8] {
    use vk::Format as F;
    [
        attribute(0, F::R32G32B32_SFLOAT, offset_of!(Vertex, position)),
        attribute(1, F::R32G32B32_SFLOAT, offset_of!(Vertex, normal)),
        attribute(2, F::R16G16B16A16_UINT, offset_of!(Vertex, joints0)),
        attribute(3, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, weights0)),
        attribute(4, F::R16G16B16A16_UINT, offset_of!(Vertex, joints1)),
        attribute(5, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, weights1)),
        attribute(6, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, uv)),
        attribute(7, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, tangent)),
    ]
}

/// Where the mesh pass's vertex shaders read which instance they draw (`mesh_push.glsl`'s
/// `in_instance`, from [`super::cull::InstanceList`]).
pub const INSTANCE_LOCATION: u32 = 8;

/// [`Vertex`] as `mesh_unskinned.vert` reads it: the bind pose, influences ignored.
pub fn bind_pose_attributes() -> [VertexAttribute; 4] {
    use vk::Format as F;
    [
        attribute(0, F::R32G32B32_SFLOAT, offset_of!(Vertex, position)),
        attribute(1, F::R32G32B32_SFLOAT, offset_of!(Vertex, normal)),
        attribute(2, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, uv)),
        attribute(3, F::R32G32B32A32_SFLOAT, offset_of!(Vertex, tangent)),
    ]
}

/// [`SkinnedVertex`] as `mesh_unskinned.vert` reads it.
pub fn skinned_attributes() -> [VertexAttribute; 4] {
    use vk::Format as F;
    [
        attribute(
            0,
            F::R32G32B32A32_SFLOAT,
            offset_of!(SkinnedVertex, position),
        ),
        attribute(1, F::R32G32B32_SFLOAT, offset_of!(SkinnedVertex, normal)),
        attribute(2, F::R32G32B32A32_SFLOAT, offset_of!(SkinnedVertex, uv)),
        attribute(
            3,
            F::R32G32B32A32_SFLOAT,
            offset_of!(SkinnedVertex, tangent),
        ),
    ]
}

/// The push constants of the mesh pass (`mesh_push.glsl`'s `Push`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MeshPush {
    pub view_proj: [f32; 16],
    /// xyz: the eye; w: a baked crowd's clock, seconds into the chosen clip.
    pub camera: [f32; 4],
    pub light_direction: [f32; 4],
    pub palette_base: u32,
    /// See [`weight_joint`].
    pub weight_joint: i32,
    pub flags: u32,
    pub instance_joints: u32,
    pub grid_columns: u32,
    pub grid_spacing: f32,
    /// See [`morph_entry`].
    pub morph_entry: i32,
    pub morph_origin: i32,
}

/// [`MeshPush::flags`]: the file had no normals, so faces are shaded flat.
pub const FLAT_NORMALS: u32 = 1;
/// [`MeshPush::flags`]: a baked crowd's instance i plays the clip i places after the chosen one.
pub const MIXED_CLIPS: u32 = 8;
/// [`MeshPush::flags`] from this bit up: the clip a baked crowd plays (its number in the bake).
pub const BAKED_CLIP_SHIFT: u32 = 16;

/// The [`MeshPush::flags`] of a baked crowd told to play clip `clip` (see
/// `super::baked::clip_code`), `mixed` as [`super::Crowd::mixed`].
pub fn baked_flags(clip: u32, mixed: bool) -> u32 {
    clip << BAKED_CLIP_SHIFT | if mixed { MIXED_CLIPS } else { 0 }
}

/// `mesh_skinned.glsl`'s `ANIMATION` (its specialization constant 3): vertices skinned from the
/// frame's palettes, or read from a vertex bake.
pub const EXACT: u32 = 0;
pub const BAKED_VERTICES: u32 = 1;

/// The `ANIMATION` the vertex shaders draw `animation` with: a palette bake's crowd is drawn as
/// an exact one, from the palettes `mix_palettes.comp` wrote for the frame.
pub fn animation_code(animation: Animation) -> u32 {
    match animation {
        Animation::Exact | Animation::Baked { .. } => EXACT,
        Animation::VertexBaked { .. } => BAKED_VERTICES,
    }
}

/// [`MeshPush::flags`]: textures off, materials' factors alone.
pub const PLAIN: u32 = 2;
/// [`MeshPush::flags`]: the primitive has no texture coordinate set 1, so textures that read
/// it are left out (their factors alone).
pub const NO_TEXCOORD_1: u32 = 4;

/// The push constants of `skin_vertices.comp`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SkinPush {
    pub vertex_count: u32,
    pub first_vertex: u32,
    pub palette_base: u32,
    pub instance_joints: u32,
    pub first_out: u32,
    /// See [`weight_joint`].
    pub weight_joint: i32,
    /// The entry of the frame's list of drawn instances that invocation y = 0 skins.
    pub first_instance: u32,
    /// See [`morph_entry`].
    pub morph_entry: i32,
    pub morph_origin: i32,
}

/// The push constants of `mix_palettes.comp`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MixPush {
    /// Palette rows per instance.
    pub rows: u32,
    /// The entry of the frame's list of drawn instances that invocation y = 0 mixes.
    pub first_instance: u32,
    /// Seconds into the chosen clip.
    pub clock: f32,
    /// The chosen clip's number in the bake (`super::baked::clip_code`).
    pub clip: u32,
    /// 1 when instance i plays the clip i places after the chosen one.
    pub mixed_clips: u32,
}

/// The push constants of `skin_pose.comp`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SkinPosePush {
    pub vertex_count: u32,
    pub influence_sets: u32,
    pub palette_base: u32,
    /// See [`morph_entry`].
    pub morph_entry: i32,
}

/// `weight_joint` when no heat map is drawn: the shaders shade materials.
pub const WEIGHTS_OFF: i32 = -1;
/// `weight_joint` when the heat map shows a joint of another skin: every weight reads 0.
pub const NO_JOINT: i32 = i32::MAX;

/// The `weight_joint` push constant of a draw of `skin` under `heat_map`: the index of the joint
/// shown when it is one of `skin`'s, [`NO_JOINT`] when it is not, [`WEIGHTS_OFF`] without a
/// heat map. The only place the shaders' integers stand for [`HeatMap`]'s `Option`s.
pub fn weight_joint(skin: Option<u32>, heat_map: Option<HeatMap>) -> i32 {
    match heat_map {
        None => WEIGHTS_OFF,
        Some(HeatMap {
            joint: Some((s, joint)),
        }) if skin == Some(s) => joint as i32,
        Some(_) => NO_JOINT,
    }
}

/// `morph_entry` when a draw has no morph targets.
pub const NO_MORPHS: i32 = -1;

/// The `morph_entry` push constant of a draw whose morph-target list starts at palette entry
/// `entry` (in instance 0's palette): [`NO_MORPHS`] for `None`.
pub fn morph_entry(entry: Option<u32>) -> i32 {
    entry.map_or(NO_MORPHS, |e| e as i32)
}

/// `VkDrawIndexedIndirectCommand`, as `cmd_draw_indexed_indirect` reads it.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IndirectDraw {
    pub index_count: u32,
    pub instance_count: u32,
    pub first_index: u32,
    pub vertex_offset: i32,
    pub first_instance: u32,
}

/// `mesh.frag`'s `Material` uniform block, std140.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialBlock {
    pub base_color: [f32; 4],
    /// rgb: emissive factor × strength; w: normal map scale (0: no normal map).
    pub emissive: [f32; 4],
    /// metallic, roughness, alpha cutoff (MASK; negative otherwise), blend (1 for BLEND).
    pub params: [f32; 4],
    /// rgb: the ambient colour; w: 1 when the material has one (else ambient takes the base).
    pub ambient: [f32; 4],
    /// Where each texture reads: its set and transform.
    pub base_color_uv: TextureCoordinates,
    pub metallic_roughness_uv: TextureCoordinates,
    pub normal_uv: TextureCoordinates,
    pub emissive_uv: TextureCoordinates,
    /// 1 for an unlit material: the base colour is drawn as it is.
    pub unlit: f32,
}

/// Which texture coordinate set a texture reads and how they are transformed, as two rows
/// (`mesh.frag`'s `texture_uv`): u' = `u.xyz` · (u, v, 1), v' = `v.xyz` · (u, v, 1); `u.w` is
/// the set (0 or 1), `v.w` unused. `mesh.frag` declares the same struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TextureCoordinates {
    pub u: [f32; 4],
    pub v: [f32; 4],
}

/// A coloured vertex of the overlays (`overlay.vert`), in world or clip space.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OverlayVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// [`OverlayVertex`] as `overlay.vert` reads it.
pub fn overlay_attributes() -> [VertexAttribute; 2] {
    [
        attribute(
            0,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(OverlayVertex, position),
        ),
        attribute(
            1,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(OverlayVertex, color),
        ),
    ]
}

/// The push constants of `overlay.vert`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OverlayPush {
    pub view_proj: [f32; 16],
}

#[cfg(test)]
mod tests {
    use super::*;

    const MESH_PUSH: &str = include_str!("../../shaders/mesh_push.glsl");
    const MESH_SKINNED: &str = include_str!("../../shaders/mesh_skinned.glsl");
    const MESH_UNSKINNED: &str = include_str!("../../shaders/mesh_unskinned.vert");
    const MESH_FRAG: &str = include_str!("../../shaders/mesh.frag");
    const SKIN_VERTICES: &str = include_str!("../../shaders/skin_vertices.comp");
    const SKIN_POSE: &str = include_str!("../../shaders/skin_pose.comp");
    const MIX_PALETTES: &str = include_str!("../../shaders/mix_palettes.comp");
    const OVERLAY_VERT: &str = include_str!("../../shaders/overlay.vert");

    /// `source` without its `//` comments.
    fn code(source: &str) -> String {
        source
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// The members (type, name) of the block declared `uniform NAME {` or `buffer NAME {`, and
    /// the layout its qualifier gives it.
    fn block(source: &str, name: &str) -> (Vec<(String, String)>, &'static str) {
        let code = code(source);
        let start = [format!("uniform {name} {{"), format!("buffer {name} {{")]
            .iter()
            .find_map(|b| code.find(b.as_str()))
            .unwrap_or_else(|| panic!("no block {name}"));
        let qualifier = &code[code[..start].rfind("layout(").expect("a layout")..start];
        let rule = if qualifier.contains("std140") {
            "std140"
        } else {
            // Push-constant blocks are std430 unless declared otherwise.
            assert!(
                qualifier.contains("std430") || qualifier.contains("push_constant"),
                "{name}: {qualifier}"
            );
            "std430"
        };
        let body = &code[code[start..].find('{').unwrap() + start + 1..];
        let body = &body[..body.find('}').unwrap()];
        let members = body
            .split(';')
            .map(str::trim)
            .filter(|m| !m.is_empty())
            .map(|m| {
                let words: Vec<&str> = m.split_whitespace().collect();
                assert_eq!(words.len(), 2, "{name}: member {m}");
                (words[0].to_string(), words[1].to_string())
            })
            .collect();
        (members, rule)
    }

    /// Size and base alignment of a GLSL type under `rule` (the types the blocks use).
    fn size_and_alignment(ty: &str, rule: &str) -> (usize, usize) {
        let (size, alignment) = match ty {
            "float" | "int" | "uint" => (4, 4),
            "vec2" | "ivec2" | "uvec2" => (8, 8),
            "vec3" | "ivec3" | "uvec3" => (12, 16),
            "vec4" | "ivec4" | "uvec4" => (16, 16),
            // Four vec4 columns.
            "mat4" => (64, 16),
            // Two vec4s (`texture_coordinates_match_mesh_frag`): the same under both rules.
            "TextureCoordinates" => (32, 16),
            other => panic!("add {other} to the layout rules"),
        };
        // std140 and std430 differ only for arrays and for structs whose alignment is below
        // 16, which no block holds.
        assert!(rule == "std140" || rule == "std430");
        (size, alignment)
    }

    /// The Rust type a GLSL type is written as here.
    fn rust_type(ty: &str) -> &'static str {
        match ty {
            "float" => "f32",
            "int" => "i32",
            "uint" => "u32",
            "vec2" => "[f32; 2]",
            "vec3" => "[f32; 3]",
            "vec4" => "[f32; 4]",
            "mat4" => "[f32; 16]",
            "TextureCoordinates" => std::any::type_name::<TextureCoordinates>(),
            other => panic!("no Rust type for {other}"),
        }
    }

    /// (name, offset, type name, size) of a field.
    type Field = (&'static str, usize, &'static str, usize);

    fn field_type<T, F>(_: fn(&T) -> &F) -> (&'static str, usize) {
        (std::any::type_name::<F>(), size_of::<F>())
    }

    macro_rules! fields {
        ($t:ty { $($f:ident),* $(,)? }) => {
            vec![$({
                let (ty, size) = field_type(|s: &$t| &s.$f);
                (stringify!($f), offset_of!($t, $f), ty, size)
            }),*]
        };
    }

    /// Checks a Rust struct against GLSL block `name` of `source`: the same members in the same
    /// order, each of the matching type at the offset the block's layout rule gives it, and
    /// nothing after the last member.
    fn assert_block(source: &str, name: &str, fields: &[Field], size: usize) {
        let (members, rule) = block(source, name);
        let names: Vec<&str> = members.iter().map(|(_, n)| n.as_str()).collect();
        let rust: Vec<&str> = fields.iter().map(|f| f.0).collect();
        assert_eq!(names, rust, "{name}: members");
        let mut end = 0usize;
        for ((ty, member), &(_, offset, rust_ty, _)) in members.iter().zip(fields) {
            let (bytes, alignment) = size_and_alignment(ty, rule);
            let expected = end.next_multiple_of(alignment);
            assert_eq!(offset, expected, "{name}.{member}: offset ({rule})");
            assert_eq!(rust_ty, rust_type(ty), "{name}.{member}: type");
            end = expected + bytes;
        }
        assert_eq!(size, end, "{name}: size");
    }

    /// (location, type, name) of every vertex input of a shader.
    fn vertex_inputs(source: &str) -> Vec<(u32, String, String)> {
        code(source)
            .lines()
            .filter_map(|l| {
                let l = l.trim();
                let rest = l.strip_prefix("layout(location = ")?;
                let (location, rest) = rest.split_once(')')?;
                let rest = rest.trim().strip_prefix("in ")?;
                let (ty, name) = rest.trim_end_matches(';').split_once(' ')?;
                Some((location.parse().ok()?, ty.into(), name.trim().into()))
            })
            .collect()
    }

    /// (components, is float, bytes) of a vertex format.
    fn format_info(format: vk::Format) -> (usize, bool, usize) {
        use vk::Format as F;
        match format {
            F::R32G32_SFLOAT => (2, true, 8),
            F::R32G32B32_SFLOAT => (3, true, 12),
            F::R32G32B32A32_SFLOAT => (4, true, 16),
            F::R16G16B16A16_UINT => (4, false, 8),
            other => panic!("add {other:?} to the formats"),
        }
    }

    /// Checks that `attributes` feed every vertex input of `source` from the field named like
    /// it (`in_x` from `x`) of a vertex of `stride` bytes: at its offset, in a format of the
    /// input's kind (float or integer) with no more components than the input has (Vulkan
    /// fills in the rest) and no more bytes than the field holds.
    fn assert_inputs(
        source: &str,
        attributes: &[VertexAttribute],
        fields: &[Field],
        stride: usize,
    ) {
        let inputs = vertex_inputs(source);
        assert_eq!(inputs.len(), attributes.len(), "one attribute per input");
        for (location, ty, name) in inputs {
            let a = attributes
                .iter()
                .find(|a| a.location == location)
                .unwrap_or_else(|| panic!("no attribute for {name} at {location}"));
            let field = name.strip_prefix("in_").expect("inputs are named in_*");
            let &(_, offset, _, bytes) = fields
                .iter()
                .find(|f| f.0 == field)
                .unwrap_or_else(|| panic!("no field {field}"));
            let (components, float, format_bytes) = format_info(a.format);
            let glsl_components = ty.chars().last().and_then(|c| c.to_digit(10)).unwrap_or(1);
            assert_eq!(a.offset as usize, offset, "{name}: offset");
            assert_eq!(
                float,
                !ty.starts_with('u') && !ty.starts_with('i'),
                "{name}: kind"
            );
            assert!(components <= glsl_components as usize, "{name}: components");
            assert!(format_bytes <= bytes, "{name}: bytes");
            assert!(offset + format_bytes <= stride, "{name}: inside the vertex");
        }
    }

    fn vertex_fields() -> Vec<Field> {
        fields!(Vertex {
            position,
            normal,
            joints0,
            weights0,
            joints1,
            uv,
            weights1,
            tangent
        })
    }

    fn skinned_fields() -> Vec<Field> {
        fields!(SkinnedVertex {
            position,
            normal,
            uv,
            tangent
        })
    }

    #[test]
    fn mesh_push_matches_mesh_push_glsl() {
        let fields = fields!(MeshPush {
            view_proj,
            camera,
            light_direction,
            palette_base,
            weight_joint,
            flags,
            instance_joints,
            grid_columns,
            grid_spacing,
            morph_entry,
            morph_origin,
        });
        assert_block(MESH_PUSH, "Push", &fields, size_of::<MeshPush>());
        let declared: Vec<String> = block(MESH_PUSH, "Push")
            .0
            .iter()
            .map(|(ty, name)| format!("{ty} {name}"))
            .collect();
        assert_eq!(
            declared,
            [
                "mat4 view_proj",
                "vec4 camera",
                "vec4 light_direction",
                "uint palette_base",
                "int weight_joint",
                "uint flags",
                "uint instance_joints",
                "uint grid_columns",
                "float grid_spacing",
                "int morph_entry",
                "int morph_origin"
            ]
        );
        assert_eq!(offset_of!(MeshPush, camera), 64);
        assert_eq!(offset_of!(MeshPush, light_direction), 80);
        assert_eq!(offset_of!(MeshPush, palette_base), 96);
        assert_eq!(offset_of!(MeshPush, weight_joint), 100);
        assert_eq!(offset_of!(MeshPush, flags), 104);
        assert_eq!(offset_of!(MeshPush, instance_joints), 108);
        assert_eq!(offset_of!(MeshPush, grid_spacing), 116);
        assert_eq!(offset_of!(MeshPush, morph_origin), 124);
        assert_eq!(size_of::<MeshPush>(), 128);
        // The pipelines' push range; lavapipe, like the Vulkan minimum, offers 128 bytes.
        assert!(size_of::<MeshPush>() <= 128);
        let flag = |name: &str| {
            let line = code(MESH_PUSH)
                .lines()
                .find(|l| l.contains(&format!("const uint {name} =")))
                .map(str::to_string)
                .unwrap_or_else(|| panic!("no {name}"));
            line.split('=')
                .nth(1)
                .unwrap()
                .trim()
                .trim_end_matches(';')
                .to_string()
        };
        assert_eq!(flag("FLAT_NORMALS"), format!("{FLAT_NORMALS}u"));
        assert_eq!(flag("PLAIN"), format!("{PLAIN}u"));
        assert_eq!(flag("NO_TEXCOORD_1"), format!("{NO_TEXCOORD_1}u"));
        assert_eq!(flag("MIXED_CLIPS"), format!("{MIXED_CLIPS}u"));
        assert_eq!(flag("BAKED_CLIP_SHIFT"), format!("{BAKED_CLIP_SHIFT}u"));
        assert_eq!(baked_flags(3, true), 3 << 16 | 8);
    }

    /// `mesh_skinned.glsl` names the animations as written here, and takes its animation as
    /// specialization constant 3; a palette bake is drawn as exact animation is.
    #[test]
    fn animation_codes_match_mesh_skinned_glsl() {
        let skinned = code(MESH_SKINNED);
        for (name, value) in [("EXACT", EXACT), ("BAKED_VERTICES", BAKED_VERTICES)] {
            assert!(
                skinned.contains(&format!("const uint {name} = {value}u;")),
                "{name}"
            );
        }
        // The fourth specialization constant the mesh pipelines set (`SceneRenderer::new`).
        assert!(skinned.contains("layout(constant_id = 3) const uint ANIMATION"));
        assert_eq!(
            animation_code(Animation::VertexBaked { fps: 3 }),
            BAKED_VERTICES
        );
        assert_eq!(animation_code(Animation::Baked { fps: 3 }), EXACT);
    }

    #[test]
    fn skin_push_matches_skin_vertices_comp() {
        let fields = fields!(SkinPush {
            vertex_count,
            first_vertex,
            palette_base,
            instance_joints,
            first_out,
            weight_joint,
            first_instance,
            morph_entry,
            morph_origin,
        });
        assert_block(SKIN_VERTICES, "Push", &fields, size_of::<SkinPush>());
        assert!(code(SKIN_VERTICES).contains(&format!("local_size_x = {SKIN_WORKGROUP})")));
    }

    #[test]
    fn mix_push_matches_mix_palettes_comp() {
        let fields = fields!(MixPush {
            rows,
            first_instance,
            clock,
            clip,
            mixed_clips,
        });
        assert_block(MIX_PALETTES, "Push", &fields, size_of::<MixPush>());
        assert!(code(MIX_PALETTES).contains(&format!("local_size_x = {MIX_WORKGROUP})")));
    }

    #[test]
    fn skin_pose_push_matches_skin_pose_comp() {
        let fields = fields!(SkinPosePush {
            vertex_count,
            influence_sets,
            palette_base,
            morph_entry,
        });
        assert_block(SKIN_POSE, "Push", &fields, size_of::<SkinPosePush>());
        assert!(code(SKIN_POSE).contains(&format!("local_size_x = {SKIN_POSE_WORKGROUP})")));
        // Its storage buffers hold, per element, one palette row, one influence set's four
        // joints and four weights, one morph delta texel.
        for (buffer, element) in [
            ("Palette", "vec4"),
            ("Joints", "uvec4"),
            ("Weights", "vec4"),
            ("Deltas", "vec4"),
        ] {
            let (members, _) = block(SKIN_POSE, buffer);
            assert_eq!(members[0].0, element, "{buffer}");
        }
        assert_eq!(
            size_of::<super::super::palette::JointRows>(),
            3 * size_of::<glam::Vec4>()
        );
        assert_eq!(size_of::<glam::UVec4>(), 16);
    }

    #[test]
    fn material_block_matches_mesh_frag() {
        let fields = fields!(MaterialBlock {
            base_color,
            emissive,
            params,
            ambient,
            base_color_uv,
            metallic_roughness_uv,
            normal_uv,
            emissive_uv,
            unlit,
        });
        assert_block(MESH_FRAG, "Material", &fields, size_of::<MaterialBlock>());
    }

    #[test]
    fn texture_coordinates_match_mesh_frag() {
        let code = code(MESH_FRAG);
        let start = code
            .find("struct TextureCoordinates {")
            .expect("the struct");
        let body = &code[start..];
        let body = &body[body.find('{').unwrap() + 1..body.find('}').unwrap()];
        let members: Vec<String> = body
            .split(';')
            .map(|m| m.split_whitespace().collect::<Vec<_>>().join(" "))
            .filter(|m| !m.is_empty())
            .collect();
        assert_eq!(members, ["vec4 u", "vec4 v"]);
        assert_eq!(offset_of!(TextureCoordinates, u), 0);
        assert_eq!(offset_of!(TextureCoordinates, v), 16);
        assert_eq!(size_of::<TextureCoordinates>(), 32);
    }

    #[test]
    fn overlay_vertex_and_push_match_overlay_vert() {
        let fields = fields!(OverlayPush { view_proj });
        assert_block(OVERLAY_VERT, "Push", &fields, size_of::<OverlayPush>());
        let fields = fields!(OverlayVertex { position, color });
        let stride = size_of::<OverlayVertex>();
        assert_inputs(OVERLAY_VERT, &overlay_attributes(), &fields, stride);
    }

    #[test]
    fn vertex_attributes_match_the_vertex_shaders() {
        let stride = size_of::<Vertex>();
        assert_inputs(
            MESH_SKINNED,
            &skinning_attributes(),
            &vertex_fields(),
            stride,
        );
        assert_inputs(
            MESH_UNSKINNED,
            &bind_pose_attributes(),
            &vertex_fields(),
            stride,
        );
        let stride = size_of::<SkinnedVertex>();
        assert_inputs(
            MESH_UNSKINNED,
            &skinned_attributes(),
            &skinned_fields(),
            stride,
        );
    }

    /// `skin_vertices.comp` reads a [`Vertex`] as seven RGBA32UI texels (`t`, `t + 1`, …) and
    /// writes a [`SkinnedVertex`] as four RGBA32F texels (`o`, `o + 1`, …).
    #[test]
    fn skin_vertices_comp_reads_vertices_and_writes_skinned_vertices_as_texels() {
        let comp = code(SKIN_VERTICES);
        assert!(comp.contains(&format!("int t = {VERTEX_TEXELS} * int(")));
        assert!(comp.contains(&format!("int o = {SKINNED_TEXELS} * int(")));
        assert_eq!(size_of::<Vertex>() % 16, 0);
        assert_eq!(size_of::<SkinnedVertex>() % 16, 0);
        // Texel, component: what it unpacks from each.
        let texel = |offset: usize| (offset / 16, offset % 16 / 4);
        assert_eq!(texel(offset_of!(Vertex, position)), (0, 0)); // a.xyz
        assert_eq!(texel(offset_of!(Vertex, normal)), (0, 3)); // a.w, b.xy
        assert_eq!(texel(offset_of!(Vertex, joints0)), (1, 2)); // b.zw, two u16 each
        assert_eq!(texel(offset_of!(Vertex, weights0)), (2, 0)); // t + 2
        assert_eq!(texel(offset_of!(Vertex, joints1)), (3, 0)); // d.xy
        assert_eq!(texel(offset_of!(Vertex, uv)), (4, 0)); // t + 4, both sets
        assert_eq!(texel(offset_of!(Vertex, weights1)), (5, 0)); // t + 5
        assert_eq!(texel(offset_of!(Vertex, tangent)), (6, 0)); // t + 6
        assert_eq!(size_of::<Vertex>(), 7 * 16);
        // The line fetching each whole-texel field names it (in code or comment).
        for (field, offset) in [
            ("joints1", offset_of!(Vertex, joints1)),
            ("uv", offset_of!(Vertex, uv)),
            ("weights1", offset_of!(Vertex, weights1)),
            ("tangent", offset_of!(Vertex, tangent)),
        ] {
            let fetch = format!("texelFetch(vertices, t + {})", offset / 16);
            let line = SKIN_VERTICES
                .lines()
                .find(|l| l.contains(&fetch))
                .unwrap_or_else(|| panic!("no {fetch}"));
            assert!(line.contains(field), "{fetch} is not {field}: {line}");
        }
        for (store, offset) in [
            (
                "imageStore(skinned, o, ",
                offset_of!(SkinnedVertex, position),
            ),
            (
                "imageStore(skinned, o + 1, ",
                offset_of!(SkinnedVertex, normal),
            ),
            ("imageStore(skinned, o + 2, ", offset_of!(SkinnedVertex, uv)),
            (
                "imageStore(skinned, o + 3, ",
                offset_of!(SkinnedVertex, tangent),
            ),
        ] {
            assert!(comp.contains(store), "{store}");
            let k = store
                .split("o + ")
                .nth(1)
                .map_or(0, |k| k[..1].parse().unwrap());
            assert_eq!(offset, 16 * k, "{store}");
        }
    }

    #[test]
    fn indirect_draw_is_vulkans_command() {
        use vk::DrawIndexedIndirectCommand as C;
        assert_eq!(size_of::<IndirectDraw>(), size_of::<C>());
        assert_eq!(
            offset_of!(IndirectDraw, index_count),
            offset_of!(C, index_count)
        );
        assert_eq!(
            offset_of!(IndirectDraw, instance_count),
            offset_of!(C, instance_count)
        );
        assert_eq!(
            offset_of!(IndirectDraw, first_index),
            offset_of!(C, first_index)
        );
        assert_eq!(
            offset_of!(IndirectDraw, vertex_offset),
            offset_of!(C, vertex_offset)
        );
        assert_eq!(
            offset_of!(IndirectDraw, first_instance),
            offset_of!(C, first_instance)
        );
    }

    /// The shaders' comments name the values that stand for no joint, as written here.
    #[test]
    fn weight_joint_sentinels_match_the_shaders() {
        for source in [MESH_PUSH, SKIN_VERTICES] {
            assert!(source.contains(&format!("WEIGHTS_OFF ({WEIGHTS_OFF})")));
            assert!(source.contains(&format!("NO_JOINT ({NO_JOINT})")));
        }
        let shown = |joint| Some(HeatMap { joint });
        assert_eq!(weight_joint(Some(2), None), WEIGHTS_OFF);
        assert_eq!(weight_joint(Some(2), shown(Some((2, 5)))), 5);
        assert_eq!(weight_joint(Some(1), shown(Some((2, 5)))), NO_JOINT);
        assert_eq!(weight_joint(None, shown(Some((2, 5)))), NO_JOINT);
        assert_eq!(weight_joint(Some(2), shown(None)), NO_JOINT);
    }

    #[test]
    fn the_instance_input_is_where_the_pipelines_feed_it() {
        assert_eq!(
            vertex_inputs(MESH_PUSH),
            [(
                INSTANCE_LOCATION,
                "uint".to_string(),
                "in_instance".to_string()
            )]
        );
        for attributes in [
            &skinning_attributes()[..],
            &bind_pose_attributes(),
            &skinned_attributes(),
        ] {
            assert!(attributes.iter().all(|a| a.location != INSTANCE_LOCATION));
        }
        assert!(code(MESH_FRAG).contains("#define MESH_FRAGMENT\n#include \"mesh_push.glsl\""));
    }
}
