//! Materials: `library_materials` through their effects' common profile (phong, blinn,
//! lambert, constant) into diffuse, emissive and ambient colours, sidedness and the diffuse
//! texture's image, a file beside the model; and the `instance_material` bindings that give
//! a polygon list's material symbol its material.

use super::xml::{attribute, child, children, fault, floats, need, Collada};
use crate::import::Result;
use crate::model::{Image, ImageSource, Material, Sampler, Texture, TextureRef, TextureTransform};
use glam::Vec4;
use roxmltree::Node as X;
use std::collections::HashMap;
use std::path::Path;

/// The file's materials and the textures and images they use.
pub(super) struct Materials<'a> {
    /// In `library_materials` order.
    pub materials: Vec<Material>,
    /// The diffuse textures, one per material that has one.
    pub textures: Vec<Texture>,
    /// The textures' images.
    pub images: Vec<Image>,
    /// Material ids to their indices.
    index: HashMap<&'a str, u32>,
}

impl<'a> Materials<'a> {
    /// Every material of `library_materials`; external images are relative to `base`.
    pub(super) fn read(c: &Collada<'a, '_>, root: X<'a, '_>, base: Option<&Path>) -> Result<Self> {
        let mut materials = Vec::new();
        let mut index: HashMap<&str, u32> = HashMap::new();
        let mut images: Vec<Image> = Vec::new();
        let mut textures: Vec<Texture> = Vec::new();
        if let Some(library) = child(root, "library_materials") {
            for m in children(library, "material") {
                let effect = need(m, "instance_effect")?;
                let effect = c.by_url(effect, attribute(effect, "url")?)?;
                let material = effect_material(c, effect, base, &mut images, &mut textures)?;
                if let Some(id) = m.attribute("id") {
                    index.insert(id, materials.len() as u32);
                }
                materials.push(Material {
                    name: m
                        .attribute("name")
                        .or(m.attribute("id"))
                        .map(str::to_string),
                    ..material
                });
            }
        }
        Ok(Self {
            materials,
            textures,
            images,
            index,
        })
    }

    /// The materials an `instance_geometry` or `instance_controller` binds, by symbol.
    pub(super) fn bindings(&self, instance: X) -> HashMap<String, u32> {
        instance
            .descendants()
            .filter(|d| d.has_tag_name("instance_material"))
            .filter_map(|im| {
                let symbol = im.attribute("symbol")?;
                let target = im.attribute("target")?.trim_start_matches('#');
                Some((symbol.to_string(), *self.index.get(target)?))
            })
            .collect()
    }
}

/// The common profile's colours and diffuse texture of `effect`.
fn effect_material(
    c: &Collada,
    effect: X,
    base: Option<&Path>,
    images: &mut Vec<Image>,
    textures: &mut Vec<Texture>,
) -> Result<Material> {
    let mut m = Material {
        // Phong-era materials are not metals.
        metallic: 0.0,
        roughness: 0.7,
        ..Material::default()
    };
    let Some(profile) = child(effect, "profile_COMMON") else {
        return Ok(m);
    };
    let Some(technique) = child(profile, "technique") else {
        return Ok(m);
    };
    let Some(shading) = ["phong", "blinn", "lambert", "constant"]
        .iter()
        .find_map(|s| child(technique, s))
    else {
        return Ok(m);
    };
    let colour = |n: X| -> Result<Option<Vec4>> {
        match child(n, "color") {
            Some(col) => {
                let v = floats(col)?;
                if v.len() < 3 {
                    return Err(fault(col, "needs 3 or 4 values"));
                }
                Ok(Some(Vec4::new(
                    v[0],
                    v[1],
                    v[2],
                    v.get(3).copied().unwrap_or(1.0),
                )))
            }
            None => Ok(None),
        }
    };
    if let Some(diffuse) = child(shading, "diffuse") {
        if let Some(col) = colour(diffuse)? {
            m.base_color = col;
        }
        if let Some(tex) = child(diffuse, "texture") {
            if let Some(image) = texture_image(c, profile, tex, base) {
                images.push(image);
                textures.push(Texture {
                    image: images.len() as u32 - 1,
                    sampler: Sampler::default(),
                });
                m.base_color = Vec4::ONE;
                m.base_color_texture = Some(TextureRef {
                    texture: textures.len() as u32 - 1,
                    tex_coord: 0,
                    transform: TextureTransform::default(),
                });
            }
        }
    }
    if let Some(emission) = child(shading, "emission") {
        if let Some(col) = colour(emission)? {
            m.emissive = col.truncate();
        }
    }
    if let Some(ambient) = child(shading, "ambient") {
        m.ambient = colour(ambient)?.map(Vec4::truncate);
    }
    m.double_sided = effect
        .descendants()
        .any(|d| d.has_tag_name("double_sided") && d.text().map(str::trim) == Some("1"));
    Ok(m)
}

/// `<texture texture="sampler">` → newparam sampler2D → surface → image → file.
fn texture_image(c: &Collada, profile: X, tex: X, base: Option<&Path>) -> Option<Image> {
    let param = |sid: &str| {
        profile
            .descendants()
            .find(|d| d.has_tag_name("newparam") && d.attribute("sid") == Some(sid))
    };
    let name = tex.attribute("texture")?;
    let image_id = match param(name) {
        Some(sampler) => {
            let source = sampler
                .descendants()
                .find(|d| d.has_tag_name("source"))
                .and_then(|s| s.text());
            match source.map(str::trim).and_then(param) {
                Some(surface) => surface
                    .descendants()
                    .find(|d| d.has_tag_name("init_from"))
                    .and_then(|i| i.text())?
                    .trim()
                    .to_string(),
                // COLLADA 1.5: the sampler names the image itself.
                None => sampler
                    .descendants()
                    .find(|d| d.has_tag_name("instance_image"))
                    .and_then(|i| i.attribute("url"))?
                    .trim_start_matches('#')
                    .to_string(),
            }
        }
        None => name.to_string(),
    };
    let image = c.by_id(&image_id)?;
    let init = image.descendants().find(|d| d.has_tag_name("init_from"))?;
    let uri = init
        .children()
        .find(|d| d.has_tag_name("ref"))
        .and_then(|r| r.text())
        .or(init.text())?
        .trim();
    let source = match base {
        Some(base) => {
            let relative = uri.strip_prefix("file://").unwrap_or(uri);
            if Path::new(relative).is_absolute() || relative.split(['/', '\\']).any(|p| p == "..") {
                ImageSource::Unreadable(format!("'{uri}' is not a file beside the model"))
            } else {
                ImageSource::File(base.join(relative))
            }
        }
        None => ImageSource::Unreadable("external files are not allowed here".into()),
    };
    Some(crate::import::image::image(
        image
            .attribute("name")
            .or(image.attribute("id"))
            .map(str::to_string),
        None,
        source,
    ))
}
