//! Materials: each FBX material's diffuse (base) colour and factor, emissive colour and factor,
//! opacity, and its diffuse texture: the bytes the file embeds, else a file beside the model.
//! ufbx maps the FBX material models (Phong, Lambert, and the PBR extensions) onto one PBR
//! set; marrow reads its base, emission and opacity maps. Like COLLADA's, these are not metals.

use super::name;
use crate::model::{AlphaMode, Image, ImageSource, Material, Sampler, Texture, TextureRef, Wrap};
use glam::{Vec3, Vec4};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The file's materials and the textures and images they use.
pub(super) struct Materials {
    /// In the file's order.
    pub materials: Vec<Material>,
    /// The diffuse textures, one per FBX texture some material uses.
    pub textures: Vec<Texture>,
    /// The textures' images.
    pub images: Vec<Image>,
    /// ufbx material typed id -> index.
    index: HashMap<u32, u32>,
}

impl Materials {
    /// Every material of `scene`; named image files are relative to `base`.
    pub(super) fn read(scene: &ufbx::Scene, base: Option<&Path>) -> Self {
        let mut out = Self {
            materials: Vec::new(),
            textures: Vec::new(),
            images: Vec::new(),
            index: HashMap::new(),
        };
        let mut texture_of: HashMap<u32, u32> = HashMap::new();
        for m in &scene.materials {
            let pbr = &m.pbr;
            let colour = |map: &ufbx::MaterialMap, fallback: Vec4| {
                if map.has_value {
                    let v = map.value_vec4;
                    Vec4::new(v.x as f32, v.y as f32, v.z as f32, v.w as f32)
                } else {
                    fallback
                }
            };
            let factor = |map: &ufbx::MaterialMap| {
                if map.has_value {
                    map.value_vec4.x as f32
                } else {
                    1.0
                }
            };
            let base_rgb = colour(&pbr.base_color, Vec4::ONE).truncate() * factor(&pbr.base_factor);
            let opacity = factor(&pbr.opacity);
            let emissive = colour(&pbr.emission_color, Vec4::ZERO).truncate()
                * if pbr.emission_factor.has_value {
                    pbr.emission_factor.value_vec4.x as f32
                } else {
                    1.0
                };
            let diffuse = pbr
                .base_color
                .texture
                .as_ref()
                .or(m.fbx.diffuse_color.texture.as_ref())
                .filter(|t| t.type_ == ufbx::TextureType::File);
            let base_color_texture = diffuse.map(|t| {
                let id = t.element.typed_id;
                let texture = *texture_of.entry(id).or_insert_with(|| {
                    out.images.push(image(t, base));
                    let wrap = |w: ufbx::WrapMode| match w {
                        ufbx::WrapMode::Clamp => Wrap::ClampToEdge,
                        _ => Wrap::Repeat,
                    };
                    out.textures.push(Texture {
                        image: out.images.len() as u32 - 1,
                        sampler: Sampler {
                            wrap_s: wrap(t.wrap_u),
                            wrap_t: wrap(t.wrap_v),
                            ..Sampler::default()
                        },
                    });
                    out.textures.len() as u32 - 1
                });
                TextureRef {
                    texture,
                    tex_coord: 0,
                    transform: Default::default(),
                }
            });
            let finite = |v: Vec3| if v.is_finite() { v } else { Vec3::ZERO };
            let opacity = if opacity.is_finite() {
                opacity.clamp(0.0, 1.0)
            } else {
                1.0
            };
            out.index
                .insert(m.element.typed_id, out.materials.len() as u32);
            out.materials.push(Material {
                name: name(&m.element),
                base_color: finite(base_rgb).extend(opacity),
                base_color_texture,
                metallic: 0.0,
                roughness: 0.7,
                emissive: finite(emissive),
                alpha_mode: if opacity < 1.0 {
                    AlphaMode::Blend
                } else {
                    AlphaMode::Opaque
                },
                ..Material::default()
            });
        }
        out
    }

    /// The index of material `m`.
    pub(super) fn index_of(&self, m: &ufbx::Material) -> Option<u32> {
        self.index.get(&m.element.typed_id).copied()
    }
}

/// A texture's image: the bytes the file embeds, else the file it names beside the model.
fn image(t: &ufbx::Texture, base: Option<&Path>) -> Image {
    let content: &[u8] = &t.content;
    let source = if !content.is_empty() {
        ImageSource::Embedded(Arc::from(content))
    } else {
        let relative = if t.relative_filename.is_empty() {
            &*t.filename
        } else {
            &*t.relative_filename
        };
        match base {
            _ if relative.is_empty() => ImageSource::Unreadable("the texture names no file".into()),
            Some(base) => {
                let parts: Vec<&str> = relative.split(['/', '\\']).collect();
                if Path::new(relative).is_absolute() || parts.contains(&"..") {
                    ImageSource::Unreadable(format!("'{relative}' is not a file beside the model"))
                } else {
                    ImageSource::File(parts.iter().fold(base.to_path_buf(), |p, s| p.join(s)))
                }
            }
            None => ImageSource::Unreadable("external files are not allowed here".into()),
        }
    };
    crate::import::image::image(name(&t.element), None, source)
}
