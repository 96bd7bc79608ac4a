//! Geometry: a `<mesh>`'s polygon lists (`triangles`, `polylist`, `polygons`) into indexed
//! triangle primitives, one per list: positions, normals (made from the faces where the file
//! has none), the first texture coordinates with v flipped to glTF's direction, skin weights per
//! position when a controller gives them, and the material its symbol binds.

use super::skin::Weights;
use super::xml::{attribute, child, children, fault, input_stride, need, uints, Collada, Source};
use crate::import::geometry::face_normals;
use crate::import::influences::influence_sets;
use crate::import::Result;
use crate::model::{Mesh, Primitive, Topology};
use glam::{Vec2, Vec3};
use roxmltree::Node as X;
use std::collections::HashMap;

/// A geometry's triangles as one primitive per polygon list, with skin influences per position
/// when given; `materials` binds the lists' material symbols.
pub(super) fn mesh<'a, 'i>(
    c: &Collada<'a, 'i>,
    geometry: X<'a, 'i>,
    materials: &HashMap<String, u32>,
    influences: Option<&[Weights]>,
) -> Result<Mesh> {
    let mesh = child(geometry, "mesh")
        .ok_or_else(|| fault(geometry, "has no <mesh> (only meshes are supported)"))?;
    let vertices = need(mesh, "vertices")?;
    let position_input = children(vertices, "input")
        .find(|i| i.attribute("semantic") == Some("POSITION"))
        .ok_or_else(|| fault(vertices, "has no POSITION input"))?;
    let positions = c.source(position_input, attribute(position_input, "source")?)?;
    if positions.stride < 3 {
        return Err(fault(positions.node, "positions need 3 values each"));
    }
    if let Some(w) = influences {
        if w.len() != positions.count {
            return Err(fault(
                mesh,
                format!(
                    "{} skinned vertices for {} positions",
                    w.len(),
                    positions.count
                ),
            ));
        }
    }
    let mut primitives = Vec::new();
    for list in mesh.children().filter(|n| {
        matches!(
            n.tag_name().name(),
            "triangles"
                | "polylist"
                | "polygons"
                | "trifans"
                | "tristrips"
                | "lines"
                | "linestrips"
        )
    }) {
        primitives.push(primitive(c, list, &positions, materials, influences)?);
    }
    Ok(Mesh {
        name: geometry
            .attribute("name")
            .or(geometry.attribute("id"))
            .map(str::to_string),
        primitives,
        weights: Vec::new(),
        target_names: Vec::new(),
    })
}

/// One polygon list as a triangle primitive, its corners deduplicated by their indices.
fn primitive<'a, 'i>(
    c: &Collada<'a, 'i>,
    list: X<'a, 'i>,
    positions: &Source,
    materials: &HashMap<String, u32>,
    influences: Option<&[Weights]>,
) -> Result<Primitive> {
    let kind = list.tag_name().name();
    if !matches!(kind, "triangles" | "polylist" | "polygons") {
        return Err(fault(list, format!("<{kind}> is not supported")));
    }
    let inputs: Vec<X> = children(list, "input").collect();
    let stride = input_stride(&inputs)?;
    let find = |semantic: &str| -> Result<Option<(usize, X)>> {
        match inputs.iter().find(|i| {
            i.attribute("semantic") == Some(semantic)
                && (semantic != "TEXCOORD"
                    || i.attribute("set").is_none_or(|s| s == "0" || s == "1"))
        }) {
            Some(i) => Ok(Some((
                attribute(*i, "offset")?
                    .parse()
                    .map_err(|_| fault(*i, "bad offset"))?,
                *i,
            ))),
            None => Ok(None),
        }
    };
    let (vertex_at, _) = find("VERTEX")?.ok_or_else(|| fault(list, "has no VERTEX input"))?;
    let normal = with_stride(c, find("NORMAL")?, 3)?;
    let uv = with_stride(c, find("TEXCOORD")?, 2)?;
    let polygons = polygons(list, kind, stride)?;
    let mut prim_positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut weights: Vec<Weights> = Vec::new();
    let mut indices = Vec::new();
    let mut seen: HashMap<Vec<u32>, u32> = HashMap::new();
    for polygon in &polygons {
        if polygon.len() % stride != 0 || polygon.len() < 3 * stride {
            return Err(fault(
                list,
                format!(
                    "a polygon of {} indices with {stride} inputs",
                    polygon.len()
                ),
            ));
        }
        let mut corners = Vec::new();
        for corner in polygon.chunks(stride) {
            let key = corner.to_vec();
            let index = match seen.get(&key) {
                Some(&i) => i,
                None => {
                    let p = corner[vertex_at] as usize;
                    let xyz = positions.float_item(p)?;
                    prim_positions.push(Vec3::new(xyz[0], xyz[1], xyz[2]));
                    if let Some((o, s)) = &normal {
                        let n = s.float_item(corner[*o] as usize)?;
                        normals.push(Vec3::new(n[0], n[1], n[2]));
                    }
                    if let Some((o, s)) = &uv {
                        let t = s.float_item(corner[*o] as usize)?;
                        // COLLADA's v runs up the image, glTF's down.
                        uvs.push(Vec2::new(t[0], 1.0 - t[1]));
                    }
                    if let Some(w) = influences {
                        weights.push(w[p].clone());
                    }
                    let i = prim_positions.len() as u32 - 1;
                    seen.insert(key, i);
                    i
                }
            };
            corners.push(index);
        }
        // A fan: polygons are convex in practice.
        for k in 1..corners.len() - 1 {
            indices.extend([corners[0], corners[k], corners[k + 1]]);
        }
    }
    let n = prim_positions.len();
    let influence_sets = match influences {
        Some(_) => influence_sets(&weights),
        None => Vec::new(),
    };
    let (normals, normals_generated) = if normals.len() == n {
        (normals, false)
    } else {
        (
            face_normals(&prim_positions, Topology::Triangles, Some(&indices)),
            true,
        )
    };
    let (min, max) = prim_positions.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    Ok(Primitive {
        topology: Topology::Triangles,
        positions: prim_positions,
        normals,
        normals_generated,
        uvs: (uvs.len() == n && n > 0).then_some(uvs),
        uvs1: None,
        tangents: None,
        tangents_generated: false,
        influences: influence_sets,
        indices: Some(indices),
        material: list
            .attribute("material")
            .and_then(|s| materials.get(s).copied()),
        morph_targets: Vec::new(),
        min: if n > 0 { min } else { Vec3::ZERO },
        max: if n > 0 { max } else { Vec3::ZERO },
    })
}

/// The polygons of a list as lists of corners (each `stride` indices).
fn polygons(list: X, kind: &str, stride: usize) -> Result<Vec<Vec<u32>>> {
    let mut polygons: Vec<Vec<u32>> = Vec::new();
    match kind {
        "triangles" => {
            let p = uints(need(list, "p")?)?;
            polygons.extend(p.chunks(3 * stride).map(<[u32]>::to_vec));
        }
        "polylist" => {
            let vcount = uints(need(list, "vcount")?)?;
            let p = uints(need(list, "p")?)?;
            let mut at = 0;
            for &n in &vcount {
                let len = n as usize * stride;
                let corners = p.get(at..at + len).ok_or_else(|| {
                    fault(
                        list,
                        format!("<p> has {} indices, vcount needs more", p.len()),
                    )
                })?;
                polygons.push(corners.to_vec());
                at += len;
            }
        }
        _ => {
            for p in children(list, "p") {
                polygons.push(uints(p)?);
            }
        }
    }
    Ok(polygons)
}

/// The source an input names, refused when its elements have fewer than `least` values.
fn with_stride<'a, 'i>(
    c: &Collada<'a, 'i>,
    found: Option<(usize, X<'a, 'i>)>,
    least: usize,
) -> Result<Option<(usize, Source<'a, 'i>)>> {
    match found {
        Some((o, i)) => {
            let s = c.source(i, attribute(i, "source")?)?;
            if s.stride < least {
                return Err(fault(s.node, format!("needs {least} values per element")));
            }
            Ok(Some((o, s)))
        }
        None => Ok(None),
    }
}
