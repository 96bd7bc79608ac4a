//! Materials, textures and samplers, as references for the renderer to resolve; each texture
//! reference's set and `KHR_texture_transform`, checked.

use crate::import::{Fault, Result};
use crate::model::{
    AlphaMode, Filter, Material, Mesh, Sampler, Texture, TextureRef, TextureTransform, Wrap,
};
use glam::{Vec2, Vec3, Vec4};

/// A texture reference's `KHR_texture_transform`, as the file gives it.
struct Extension {
    offset: [f32; 2],
    rotation: f32,
    scale: [f32; 2],
    tex_coord: Option<u32>,
}

impl From<gltf::texture::TextureTransform<'_>> for Extension {
    fn from(t: gltf::texture::TextureTransform) -> Self {
        Self {
            offset: t.offset(),
            rotation: t.rotation(),
            scale: t.scale(),
            tex_coord: t.tex_coord(),
        }
    }
}

/// A texture reference: its set (the extension's `texCoord` over the reference's own) and its
/// transform, every value finite. A set the importer does not read (2 and above) is noted.
fn reference(
    texture: gltf::Texture,
    tex_coord: u32,
    extension: Option<Extension>,
    place: &str,
    notes: &mut Vec<String>,
) -> Result<TextureRef> {
    let mut transform = TextureTransform::default();
    let mut tex_coord = tex_coord;
    if let Some(e) = extension {
        let at = |name: &str| format!("{place}.extensions.KHR_texture_transform.{name}");
        for (name, values) in [
            ("offset", &e.offset[..]),
            ("rotation", &[e.rotation][..]),
            ("scale", &e.scale[..]),
        ] {
            if let Some(x) = values.iter().find(|x| !x.is_finite()) {
                return Err(Fault::new(at(name), format!("is {x} (it must be finite)")));
            }
        }
        transform = TextureTransform {
            offset: Vec2::from(e.offset),
            rotation: e.rotation,
            scale: Vec2::from(e.scale),
        };
        tex_coord = e.tex_coord.unwrap_or(tex_coord);
    }
    if tex_coord >= 2 {
        notes.push(format!(
            "{place} reads TEXCOORD_{tex_coord}, but only TEXCOORD_0 and TEXCOORD_1 are \
             imported: drawn with its factor alone"
        ));
    }
    Ok(TextureRef {
        texture: texture.index() as u32,
        tex_coord,
        transform,
    })
}

/// The reference of a `textureInfo`, where there is one.
fn info(
    info: Option<gltf::texture::Info>,
    place: &str,
    notes: &mut Vec<String>,
) -> Result<Option<TextureRef>> {
    info.map(|i| {
        let extension = i.texture_transform().map(Extension::from);
        reference(i.texture(), i.tex_coord(), extension, place, notes)
    })
    .transpose()
}

/// The normal texture's reference. The gltf crate reads `KHR_texture_transform` on
/// `textureInfo` only; on `normalTextureInfo` it is parsed here, with the same schema.
fn normal(
    normal: Option<gltf::material::NormalTexture>,
    place: &str,
    notes: &mut Vec<String>,
) -> Result<Option<TextureRef>> {
    let Some(n) = normal else {
        return Ok(None);
    };
    let extension = match n.extension_value("KHR_texture_transform") {
        None => None,
        Some(value) => {
            let t: gltf::json::extensions::texture::TextureTransform =
                serde_json::from_value(value.clone()).map_err(|e| {
                    Fault::new(
                        format!("{place}.extensions.KHR_texture_transform"),
                        e.to_string(),
                    )
                })?;
            Some(Extension {
                offset: t.offset.0,
                rotation: t.rotation.0,
                scale: t.scale.0,
                tex_coord: t.tex_coord,
            })
        }
    };
    reference(n.texture(), n.tex_coord(), extension, place, notes).map(Some)
}

/// Every material of `document`: factors, texture references, alpha mode, sidedness and
/// whether it is unlit.
pub(super) fn materials(
    document: &gltf::Document,
    notes: &mut Vec<String>,
) -> Result<Vec<Material>> {
    document
        .materials()
        .map(|m| {
            let place = format!("materials[{}]", m.index().unwrap_or(0));
            let pbr = m.pbr_metallic_roughness();
            let pbr_place = format!("{place}.pbrMetallicRoughness");
            Ok(Material {
                name: m.name().map(str::to_string),
                base_color: Vec4::from(pbr.base_color_factor()),
                base_color_texture: info(
                    pbr.base_color_texture(),
                    &format!("{pbr_place}.baseColorTexture"),
                    notes,
                )?,
                metallic: pbr.metallic_factor(),
                roughness: pbr.roughness_factor(),
                metallic_roughness_texture: info(
                    pbr.metallic_roughness_texture(),
                    &format!("{pbr_place}.metallicRoughnessTexture"),
                    notes,
                )?,
                emissive: Vec3::from(m.emissive_factor()),
                emissive_strength: m.emissive_strength().unwrap_or(1.0),
                emissive_texture: info(
                    m.emissive_texture(),
                    &format!("{place}.emissiveTexture"),
                    notes,
                )?,
                ambient: None,
                normal_texture: normal(
                    m.normal_texture(),
                    &format!("{place}.normalTexture"),
                    notes,
                )?,
                normal_scale: m.normal_texture().map_or(1.0, |n| n.scale()),
                alpha_mode: match m.alpha_mode() {
                    gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                    gltf::material::AlphaMode::Mask => AlphaMode::Mask,
                    gltf::material::AlphaMode::Blend => AlphaMode::Blend,
                },
                alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
                double_sided: m.double_sided(),
                unlit: m.unlit(),
            })
        })
        .collect()
}

/// One note per primitive of `meshes` whose material has a texture on TEXCOORD_1 that the
/// primitive lacks: the renderer draws those textures with their factors alone.
pub(super) fn missing_sets(meshes: &[Mesh], materials: &[Material]) -> Vec<String> {
    let mut notes = Vec::new();
    for (m, mesh) in meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let Some(k) = prim.material.filter(|_| prim.uvs1.is_none()) else {
                continue;
            };
            let Some(material) = materials.get(k as usize) else {
                continue;
            };
            let uses: Vec<&str> = material
                .textures()
                .into_iter()
                .filter(|(_, r)| r.is_some_and(|r| r.tex_coord == 1))
                .map(|(name, _)| name)
                .collect();
            let what = match uses.as_slice() {
                [] => continue,
                [one] => {
                    format!("the {one} texture of materials[{k}] reads: drawn with its factor")
                }
                more => format!(
                    "the {} textures of materials[{k}] read: drawn with their factors",
                    more.join(" and ")
                ),
            };
            notes.push(format!(
                "meshes[{m}].primitives[{p}] has no TEXCOORD_1, which {what} alone"
            ));
        }
    }
    notes
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// Every texture of `document`: its image and its sampler's filters and wrapping.
pub(super) fn textures(document: &gltf::Document) -> Vec<Texture> {
    use gltf::texture::{MagFilter, MinFilter};
    document
        .textures()
        .map(|t| {
            let s = t.sampler();
            let (min, mipmap) = match s.min_filter() {
                None => (Filter::Linear, Some(Filter::Linear)),
                Some(MinFilter::Nearest) => (Filter::Nearest, None),
                Some(MinFilter::Linear) => (Filter::Linear, None),
                Some(MinFilter::NearestMipmapNearest) => (Filter::Nearest, Some(Filter::Nearest)),
                Some(MinFilter::LinearMipmapNearest) => (Filter::Linear, Some(Filter::Nearest)),
                Some(MinFilter::NearestMipmapLinear) => (Filter::Nearest, Some(Filter::Linear)),
                Some(MinFilter::LinearMipmapLinear) => (Filter::Linear, Some(Filter::Linear)),
            };
            Texture {
                image: t.source().index() as u32,
                sampler: Sampler {
                    mag: match s.mag_filter() {
                        Some(MagFilter::Nearest) => Filter::Nearest,
                        _ => Filter::Linear,
                    },
                    min,
                    mipmap,
                    wrap_s: wrap(s.wrap_s()),
                    wrap_t: wrap(s.wrap_t()),
                },
            }
        })
        .collect()
}
