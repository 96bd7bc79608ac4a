//! Materials, textures and samplers, as references for the renderer to resolve.

use crate::model::{AlphaMode, Filter, Material, Sampler, Texture, TextureRef, Wrap};
use glam::{Vec3, Vec4};

fn reference(info: Option<gltf::texture::Info>) -> Option<TextureRef> {
    info.map(|i| TextureRef {
        texture: i.texture().index() as u32,
        tex_coord: i.tex_coord(),
    })
}

/// Every material of `document`: factors, texture references, alpha mode, sidedness and
/// whether it is unlit.
pub(super) fn materials(document: &gltf::Document) -> Vec<Material> {
    document
        .materials()
        .map(|m| {
            let pbr = m.pbr_metallic_roughness();
            Material {
                name: m.name().map(str::to_string),
                base_color: Vec4::from(pbr.base_color_factor()),
                base_color_texture: reference(pbr.base_color_texture()),
                metallic: pbr.metallic_factor(),
                roughness: pbr.roughness_factor(),
                metallic_roughness_texture: reference(pbr.metallic_roughness_texture()),
                emissive: Vec3::from(m.emissive_factor()),
                emissive_strength: m.emissive_strength().unwrap_or(1.0),
                emissive_texture: reference(m.emissive_texture()),
                ambient: None,
                normal_texture: m.normal_texture().map(|n| TextureRef {
                    texture: n.texture().index() as u32,
                    tex_coord: n.tex_coord(),
                }),
                normal_scale: m.normal_texture().map_or(1.0, |n| n.scale()),
                alpha_mode: match m.alpha_mode() {
                    gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                    gltf::material::AlphaMode::Mask => AlphaMode::Mask,
                    gltf::material::AlphaMode::Blend => AlphaMode::Blend,
                },
                alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
                double_sided: m.double_sided(),
                unlit: m.unlit(),
            }
        })
        .collect()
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
