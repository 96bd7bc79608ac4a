//! A model's materials on the GPU: its decoded images uploaded with mipmaps (colour as sRGB,
//! data as linear), one sampler per texture, and one descriptor set per material (set 1 of the
//! mesh pass: factors, whether the material is unlit, and for each texture the set it reads
//! and its transform; base colour, emissive, metallic-roughness and normal textures). An image
//! the importer could not read or decode, or one larger than the device takes, becomes a
//! warning, and its materials use their factors alone; so does a texture on a set above 1.

use super::layout::{MaterialBlock, TextureCoordinates};
use crate::gpu::{Binding, Buffer, Context, DescriptorPool, GpuError, Image, Sampler};
use crate::model::{
    AlphaMode, Filter, ImageSource, Material, Model, TextureRef, TextureTransform, Wrap,
};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Set 1 of the mesh pass (`mesh.frag`).
pub const MATERIAL_BINDINGS: [vk::DescriptorType; 5] = [
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
];

fn filter(f: Filter) -> vk::Filter {
    match f {
        Filter::Nearest => vk::Filter::NEAREST,
        Filter::Linear => vk::Filter::LINEAR,
    }
}

fn wrap(w: Wrap) -> vk::SamplerAddressMode {
    match w {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
        Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
    }
}

/// A model's material sets and everything they bind.
pub struct Materials {
    sets: Vec<vk::DescriptorSet>,
    /// Per set, whether some texture reads set 1 or is transformed (`mesh.frag`'s `OWN_UV`).
    own_uv: Vec<bool>,
    _pool: DescriptorPool,
    _blocks: Buffer,
    _images: Vec<[Option<Image>; 2]>,
    _samplers: Vec<Sampler>,
    _fallbacks: (Image, Image, Sampler),
    /// One line per image that could not be used.
    pub warnings: Vec<String>,
    /// Time spent uploading images.
    pub upload: std::time::Duration,
}

impl Materials {
    /// Decodes and uploads `model`'s images and makes a set for each material and one more for
    /// primitives without one (glTF's default material), laid out for `set_layout`.
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        set_layout: vk::DescriptorSetLayout,
    ) -> Result<Self, GpuError> {
        let started = std::time::Instant::now();
        let mut warnings = Vec::new();
        // Which images some material uses, as colour (sRGB) and as data (linear).
        let mut used = vec![[false; 2]; model.images.len()];
        for m in &model.materials {
            for (r, encoding) in textures_of(m) {
                if let Some(t) = r.and_then(|r| model.textures.get(r.texture as usize)) {
                    if let Some(u) = used.get_mut(t.image as usize) {
                        u[encoding as usize] = true;
                    }
                }
            }
        }
        let mut images: Vec<[Option<Image>; 2]> = Vec::new();
        for (i, image) in model.images.iter().enumerate() {
            let mut uploaded = [None, None];
            if used[i] == [false; 2] {
                images.push(uploaded);
                continue;
            }
            let name = image
                .name
                .as_deref()
                .map_or_else(|| format!("images[{i}]"), |n| format!("images[{i}] '{n}'"));
            let largest = ctx.limits.max_image_dimension2_d;
            let decoded = image.pixels.as_ref().map_err(Clone::clone).and_then(|p| {
                if p.width > largest || p.height > largest {
                    Err(format!(
                        "{}x{} pixels is more than this device's {largest} a side",
                        p.width, p.height
                    ))
                } else {
                    Ok(p)
                }
            });
            match decoded {
                Ok(p) => {
                    let extent = vk::Extent2D {
                        width: p.width,
                        height: p.height,
                    };
                    for encoding in [Encoding::Srgb, Encoding::Linear] {
                        if used[i][encoding as usize] {
                            uploaded[encoding as usize] = Some(Image::texture(
                                ctx,
                                &format!("{} {name}", model.name),
                                extent,
                                &p.rgba,
                                encoding == Encoding::Srgb,
                            )?);
                        }
                    }
                }
                Err(problem) => {
                    let place = match &image.source {
                        ImageSource::File(path) => format!("{name} ({})", path.display()),
                        _ => name,
                    };
                    warnings.push(format!(
                        "{}: {place}: {problem}; its materials use their factors",
                        model.name
                    ));
                }
            }
            images.push(uploaded);
        }
        let mut samplers = Vec::new();
        for texture in &model.textures {
            let s = texture.sampler;
            samplers.push(Sampler::new(
                ctx,
                filter(s.mag),
                filter(s.min),
                s.mipmap.map(|m| match m {
                    Filter::Nearest => vk::SamplerMipmapMode::NEAREST,
                    Filter::Linear => vk::SamplerMipmapMode::LINEAR,
                }),
                [wrap(s.wrap_s), wrap(s.wrap_t)],
            )?);
        }
        let one_pixel = |name, rgba: [u8; 4]| {
            let extent = vk::Extent2D {
                width: 1,
                height: 1,
            };
            Image::texture(ctx, name, extent, &rgba, false)
        };
        // What a missing texture reads: white (factors alone), or a flat normal.
        let white = one_pixel("white texture", [255; 4])?;
        let flat = one_pixel("flat normal texture", [128, 128, 255, 255])?;
        let nearest = Sampler::new(
            ctx,
            vk::Filter::NEAREST,
            vk::Filter::NEAREST,
            None,
            [vk::SamplerAddressMode::REPEAT; 2],
        )?;
        let default = Material {
            // Primitives without a material: glTF's default, but dielectric so that a single
            // light shows their form instead of a dark metal.
            metallic: 0.0,
            ..Material::default()
        };
        let all: Vec<&Material> = model.materials.iter().chain([&default]).collect();
        let stride = (std::mem::size_of::<MaterialBlock>() as u64)
            .next_multiple_of(ctx.limits.min_uniform_buffer_offset_alignment.max(1));
        let mut bytes = vec![0u8; stride as usize * all.len()];
        let mut own_uv = Vec::new();
        let texture_of = |r: Option<TextureRef>, encoding: Encoding| {
            // Sets 0 and 1 are drawn; others fall back to the factor.
            let r = r.filter(|r| r.tex_coord <= 1)?;
            let texture = model.textures.get(r.texture as usize)?;
            let image = images.get(texture.image as usize)?[encoding as usize].as_ref()?;
            Some((image.view, samplers[r.texture as usize].raw))
        };
        for (k, m) in all.iter().enumerate() {
            let normal_scale = match texture_of(m.normal_texture, Encoding::Linear) {
                Some(_) => m.normal_scale,
                None => 0.0,
            };
            // A fallback texture is one texel: where it is read does not matter.
            let uv = |r: Option<TextureRef>, encoding| {
                coordinates(r.filter(|_| texture_of(r, encoding).is_some()))
            };
            let uvs = [
                uv(m.base_color_texture, Encoding::Srgb),
                uv(m.metallic_roughness_texture, Encoding::Linear),
                uv(m.normal_texture, Encoding::Linear),
                uv(m.emissive_texture, Encoding::Srgb),
            ];
            own_uv.push(uvs.iter().any(|c| *c != coordinates(None)));
            let block = MaterialBlock {
                base_color: m.base_color.to_array(),
                emissive: (m.emissive * m.emissive_strength)
                    .extend(normal_scale)
                    .to_array(),
                params: [
                    m.metallic,
                    m.roughness,
                    match m.alpha_mode {
                        AlphaMode::Mask => m.alpha_cutoff,
                        _ => -1.0,
                    },
                    (m.alpha_mode == AlphaMode::Blend) as u32 as f32,
                ],
                ambient: m.ambient.map_or([0.0; 4], |a| a.extend(1.0).to_array()),
                base_color_uv: uvs[0],
                metallic_roughness_uv: uvs[1],
                normal_uv: uvs[2],
                emissive_uv: uvs[3],
                unlit: m.unlit as u32 as f32,
            };
            bytes[k * stride as usize..][..std::mem::size_of::<MaterialBlock>()]
                .copy_from_slice(bytemuck::bytes_of(&block));
        }
        let mut blocks = Buffer::new(
            ctx,
            &format!("{} materials", model.name),
            bytes.len() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        blocks.write(&bytes)?;
        let pool = DescriptorPool::new(ctx, all.len() as u32, MATERIAL_BINDINGS.len() as u32)?;
        let mut sets = Vec::new();
        for (k, m) in all.iter().enumerate() {
            let bind = |r, encoding, fallback: &Image| {
                let (view, sampler) =
                    texture_of(r, encoding).unwrap_or((fallback.view, nearest.raw));
                Binding::Texture(view, sampler)
            };
            sets.push(pool.set(
                set_layout,
                &[
                    Binding::Uniform(
                        &blocks,
                        k as u64 * stride,
                        std::mem::size_of::<MaterialBlock>() as u64,
                    ),
                    bind(m.base_color_texture, Encoding::Srgb, &white),
                    bind(m.emissive_texture, Encoding::Srgb, &white),
                    bind(m.metallic_roughness_texture, Encoding::Linear, &white),
                    bind(m.normal_texture, Encoding::Linear, &flat),
                ],
            )?);
        }
        Ok(Self {
            sets,
            own_uv,
            _pool: pool,
            _blocks: blocks,
            _images: images,
            _samplers: samplers,
            _fallbacks: (white, flat, nearest),
            warnings,
            upload: started.elapsed(),
        })
    }

    /// The set of material `m`, or of the default material.
    pub fn set(&self, m: Option<u32>) -> vk::DescriptorSet {
        self.sets[self.index(m)]
    }

    /// Whether material `m` (or the default) needs `mesh.frag` built with `OWN_UV` = 1: a
    /// texture of it reads set 1 or is transformed.
    pub fn own_uv(&self, m: Option<u32>) -> bool {
        self.own_uv[self.index(m)]
    }

    fn index(&self, m: Option<u32>) -> usize {
        m.map_or(self.sets.len() - 1, |m| m as usize)
    }
}

/// How an image's bytes are read: colour is sRGB-encoded, data (metallic-roughness, normals)
/// linear (glTF 3.9).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Srgb = 0,
    Linear = 1,
}

/// Where texture reference `r` reads, as `mesh.frag` takes it: set 0 untransformed without one.
fn coordinates(r: Option<TextureRef>) -> TextureCoordinates {
    let (set, transform) = r.map_or((0, TextureTransform::default()), |r| {
        (r.tex_coord, r.transform)
    });
    let [u, v] = transform.rows();
    TextureCoordinates {
        u: u.extend(set as f32).to_array(),
        v: v.extend(0.0).to_array(),
    }
}

fn textures_of(m: &Material) -> [(Option<TextureRef>, Encoding); 4] {
    [
        (m.base_color_texture, Encoding::Srgb),
        (m.emissive_texture, Encoding::Srgb),
        (m.metallic_roughness_texture, Encoding::Linear),
        (m.normal_texture, Encoding::Linear),
    ]
}
