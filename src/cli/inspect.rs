//! `marrow inspect`: what is inside a model, as text or JSON.

use super::{print_out, ModelArg};
use crate::anim::{Aabb, Interpolation, NO_PARENT};
use crate::model::{ImageSource, Model, MorphTarget, Primitive};
use anyhow::Result;
use clap::Args;
use serde_json::{json, Value};
use std::fmt::Write;

#[derive(Args, Debug)]
pub struct InspectArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Print JSON instead of text
    #[arg(long)]
    json: bool,
    /// Instead of the contents: what baking the clips at each rate (samples per second) costs, in memory and in the largest position error against exact sampling, for palette and vertex bakes
    #[arg(long, value_name = "FPS,...", value_delimiter = ',',
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    bake: Vec<u32>,
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let model = args.model.load()?;
    if !args.bake.is_empty() {
        return super::bakes::run(&model, &args.bake, args.json);
    }
    let text = if args.json {
        let mut s = serde_json::to_string_pretty(&to_json(&model))?;
        s.push('\n');
        s
    } else {
        to_text(&model)
    };
    print_out(&text)
}

/// The interpolation modes a clip uses, in a fixed order.
fn interpolations(clip: &crate::anim::Clip) -> Vec<Interpolation> {
    let used: Vec<Interpolation> = clip.channels().iter().map(|c| c.interpolation).collect();
    [
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::CubicSpline,
    ]
    .into_iter()
    .filter(|i| used.contains(i))
    .collect()
}

fn children(model: &Model) -> Vec<Vec<usize>> {
    let mut children = vec![Vec::new(); model.nodes.len()];
    for (i, &p) in model.skeleton.parents.iter().enumerate() {
        if p != NO_PARENT {
            children[p as usize].push(i);
        }
    }
    children
}

fn node_label(model: &Model, i: usize, joints: &[bool]) -> String {
    let node = &model.nodes[i];
    let mut label = format!(
        "nodes[{}] {}",
        node.source,
        node.name.as_deref().unwrap_or("(unnamed)")
    );
    if joints[i] {
        label.push_str("  [joint]");
    }
    if let Some(m) = node.mesh {
        let _ = write!(label, "  mesh {m}");
    }
    if let Some(s) = node.skin {
        let _ = write!(label, "  skin {s}");
    }
    let weights = &model.skeleton.rest_weights[i];
    if !weights.is_empty() {
        let _ = write!(label, "  weights {weights:?}");
    }
    label
}

fn to_text(model: &Model) -> String {
    let joints = model.joint_flags();
    let children = children(model);
    let mut out = String::new();
    let joint_count = joints.iter().filter(|&&j| j).count();
    let _ = writeln!(
        out,
        "{}: {} nodes ({} joints), {} meshes, {} skins, {} clips, {} materials",
        model.name,
        model.nodes.len(),
        joint_count,
        model.meshes.len(),
        model.skins.len(),
        model.clips.len(),
        model.materials.len()
    );
    let _ = writeln!(out, "\nnodes:");
    let mut stack: Vec<(usize, usize)> = model
        .skeleton
        .parents
        .iter()
        .enumerate()
        .filter(|(_, &p)| p == NO_PARENT)
        .map(|(i, _)| (i, 0))
        .rev()
        .collect();
    while let Some((i, depth)) = stack.pop() {
        let _ = writeln!(
            out,
            "  {}{}",
            "  ".repeat(depth),
            node_label(model, i, &joints)
        );
        stack.extend(children[i].iter().rev().map(|&c| (c, depth + 1)));
    }
    let _ = writeln!(out, "\nskins:");
    for (i, skin) in model.skins.iter().enumerate() {
        let _ = writeln!(
            out,
            "  skins[{i}] {}: {} joints",
            skin.name.as_deref().unwrap_or("(unnamed)"),
            skin.joints.len()
        );
    }
    let _ = writeln!(out, "\nmeshes:");
    for (i, mesh) in model.meshes.iter().enumerate() {
        let _ = writeln!(
            out,
            "  meshes[{i}] {}",
            mesh.name.as_deref().unwrap_or("(unnamed)")
        );
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let _ = writeln!(
                out,
                "    primitive {p}: {}, {} vertices, {}, up to {} influences per vertex{}{}{}{}",
                prim.topology.name(),
                prim.vertex_count(),
                prim.indices
                    .as_ref()
                    .map_or("not indexed".to_string(), |x| format!(
                        "{} indices",
                        x.len()
                    )),
                prim.max_influences(),
                if prim.normals_generated {
                    ", normals computed"
                } else {
                    ""
                },
                match (&prim.uvs, &prim.uvs1) {
                    (Some(_), Some(_)) => ", uv sets 0 and 1",
                    (Some(_), None) => ", uv",
                    (None, Some(_)) => ", uv set 1",
                    (None, None) => "",
                },
                prim.material
                    .map_or(String::new(), |m| format!(", material {m}")),
                if prim.morph_targets.is_empty() {
                    String::new()
                } else {
                    format!(
                        ", {} morph targets ({})",
                        prim.morph_targets.len(),
                        target_streams(prim).join(", ")
                    )
                },
            );
        }
        if mesh.morph_targets() > 0 {
            let targets: Vec<String> = (0..mesh.morph_targets())
                .map(|t| match mesh.target_names.get(t) {
                    Some(name) => format!("{t} {name} {}", mesh.weights[t]),
                    None => format!("{t} {}", mesh.weights[t]),
                })
                .collect();
            let _ = writeln!(out, "    targets (default weights): {}", targets.join(", "));
        }
    }
    let _ = writeln!(out, "\nclips:");
    for (i, clip) in model.clips.iter().enumerate() {
        let modes: Vec<&str> = interpolations(clip).iter().map(|m| m.name()).collect();
        let _ = writeln!(
            out,
            "  clips[{i}] {}: {:.3} s, {} channels ({})",
            clip.name().unwrap_or("(unnamed)"),
            clip.duration(),
            clip.channel_count(),
            modes.join(", ")
        );
        for track in clip.weights() {
            let node = &model.nodes[track.node() as usize];
            let _ = writeln!(
                out,
                "    weights of nodes[{}] {}: {} targets, {}, {} keys",
                node.source,
                node.name.as_deref().unwrap_or("(unnamed)"),
                track.width(),
                track.interpolation(),
                clip.timelines()[track.timeline()].times().len()
            );
        }
    }
    write_bounds(&mut out, model);
    let _ = writeln!(out, "\nmaterials:");
    for (i, m) in model.materials.iter().enumerate() {
        let c = m.base_color;
        let e = m.emissive * m.emissive_strength;
        let _ = writeln!(
            out,
            "  materials[{i}] {}: base colour ({:.3}, {:.3}, {:.3}, {:.3}){}, emissive ({:.3}, {:.3}, {:.3}){}{}",
            m.name.as_deref().unwrap_or("(unnamed)"),
            c.x,
            c.y,
            c.z,
            c.w,
            m.base_color_texture.map_or(String::new(), |t| format!(" × texture {}", t.texture)),
            e.x,
            e.y,
            e.z,
            m.emissive_texture.map_or(String::new(), |t| format!(" × texture {}", t.texture)),
            if m.unlit { ", unlit (base colour alone)" } else { "" },
        );
        if let Some(a) = m.ambient {
            let _ = writeln!(out, "    ambient ({:.3}, {:.3}, {:.3})", a.x, a.y, a.z);
        }
        for (name, r) in m.textures() {
            let Some(r) = r.filter(|r| r.tex_coord != 0 || !r.transform.is_identity()) else {
                continue;
            };
            let _ = write!(
                out,
                "    {name} texture {}: TEXCOORD_{}",
                r.texture, r.tex_coord
            );
            let t = r.transform;
            if !t.is_identity() {
                let _ = write!(
                    out,
                    ", offset ({:.3}, {:.3}), rotation {:.3} rad, scale ({:.3}, {:.3})",
                    t.offset.x, t.offset.y, t.rotation, t.scale.x, t.scale.y
                );
            }
            out.push('\n');
        }
    }
    if !model.extensions_read.is_empty() || !model.extensions_ignored.is_empty() {
        let _ = writeln!(out, "\nextensions:");
        let list = |names: &[String]| match names {
            [] => "none".to_string(),
            names => names.join(", "),
        };
        let _ = writeln!(out, "  read: {}", list(&model.extensions_read));
        let _ = writeln!(
            out,
            "  ignored (optional, not read): {}",
            list(&model.extensions_ignored)
        );
    }
    if !model.notes.is_empty() {
        let _ = writeln!(out, "\nnotes:");
        for note in &model.notes {
            let _ = writeln!(out, "  {note}");
        }
    }
    out
}

/// A box as `[x, y, z] to [x, y, z], size a × b × c`, or `none` for an empty one.
fn box_text(b: &Aabb) -> String {
    if b.is_empty() {
        return "none".to_string();
    }
    let v = |p: glam::Vec3| format!("[{:.4}, {:.4}, {:.4}]", p.x, p.y, p.z);
    let s = b.size();
    format!(
        "{} to {}, size {:.4} × {:.4} × {:.4}",
        v(b.min),
        v(b.max),
        s.x,
        s.y,
        s.z
    )
}

/// How far `b` reaches outside `rest`, as a share of the rest box's largest side.
fn beyond(b: &Aabb, rest: &Aabb) -> f32 {
    let out = (rest.min - b.min)
        .max(b.max - rest.max)
        .max_element()
        .max(0.0);
    out / rest.size().max_element().max(f32::MIN_POSITIVE)
}

/// The bounds section: rest pose, each clip, and the largest node box.
fn write_bounds(out: &mut String, model: &Model) {
    let b = &model.bounds;
    let _ = writeln!(
        out,
        "\nbounds (model space, from {} node boxes placed by the joints; they hold every vertex \
         at every time):",
        b.nodes.len()
    );
    let _ = writeln!(out, "  rest pose: {}", box_text(&b.rest));
    for (i, (clip, aabb)) in model.clips.iter().zip(&b.clips).enumerate() {
        let reach = beyond(aabb, &b.rest);
        let _ = writeln!(
            out,
            "  clips[{i}] {}: {}{}",
            clip.name().unwrap_or("(unnamed)"),
            box_text(aabb),
            if reach > 0.005 {
                format!(
                    ", reaching {:.0}% of the rest box's size outside it",
                    100.0 * reach
                )
            } else {
                String::new()
            }
        );
    }
    if let Some(largest) = b.largest_node() {
        let node = &model.nodes[largest.node as usize];
        let _ = writeln!(
            out,
            "  largest node box: nodes[{}] {}, in its own space: {}",
            node.source,
            node.name.as_deref().unwrap_or("(unnamed)"),
            box_text(&largest.aabb)
        );
    }
}

/// A box as JSON: `{"min": [x, y, z], "max": [x, y, z]}`, or null for an empty one.
fn box_json(b: &Aabb) -> Value {
    if b.is_empty() {
        return Value::Null;
    }
    json!({ "min": b.min.to_array(), "max": b.max.to_array() })
}

/// The streams a primitive's morph targets move (`POSITION`, `NORMAL`, `TANGENT`), each named
/// once if any target has it.
fn target_streams(p: &Primitive) -> Vec<&'static str> {
    let has = |f: fn(&MorphTarget) -> bool| p.morph_targets.iter().any(f);
    [
        ("POSITION", has(|t| t.positions.is_some())),
        ("NORMAL", has(|t| t.normals.is_some())),
        ("TANGENT", has(|t| t.tangents.is_some())),
    ]
    .into_iter()
    .filter_map(|(name, present)| present.then_some(name))
    .collect()
}

fn to_json(model: &Model) -> Value {
    let joints = model.joint_flags();
    let by_source = model.by_source();
    let nodes: Vec<Value> = by_source
        .iter()
        .map(|&i| {
            let node = &model.nodes[i as usize];
            let parent = model.skeleton.parents[i as usize];
            let children: Vec<u32> = children(model)[i as usize]
                .iter()
                .map(|&c| model.nodes[c].source)
                .collect();
            json!({
                "index": node.source,
                "name": node.name,
                "parent": (parent != NO_PARENT).then(|| model.nodes[parent as usize].source),
                "children": children,
                "joint": joints[i as usize],
                "mesh": node.mesh,
                "skin": node.skin,
                "weights": model.skeleton.rest_weights[i as usize],
            })
        })
        .collect();
    let skins: Vec<Value> = model
        .skins
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "joints": s.joints.iter().map(|&j| model.nodes[j as usize].source).collect::<Vec<_>>(),
            })
        })
        .collect();
    let meshes: Vec<Value> = model
        .meshes
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "weights": m.weights,
                "target_names": m.target_names,
                "primitives": m.primitives.iter().map(|p| json!({
                    "topology": p.topology.name(),
                    "vertices": p.vertex_count(),
                    "indices": p.indices.as_ref().map(Vec::len),
                    "influence_sets": p.influences.len(),
                    "max_influences": p.max_influences(),
                    "normals_generated": p.normals_generated,
                    "uv": p.uvs.is_some(),
                    "uv1": p.uvs1.is_some(),
                    "material": p.material,
                    "morph_targets": p.morph_targets.len(),
                    "morph_streams": target_streams(p),
                    "min": p.min.to_array(),
                    "max": p.max.to_array(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let clips: Vec<Value> = model
        .clips
        .iter()
        .map(|c| {
            json!({
                "name": c.name(),
                "duration": c.duration(),
                "channels": c.channel_count(),
                "interpolation": interpolations(c).iter().map(|m| m.name()).collect::<Vec<_>>(),
                "weight_channels": c.weights().iter().map(|t| json!({
                    "node": model.nodes[t.node() as usize].source,
                    "targets": t.width(),
                    "interpolation": t.interpolation().name(),
                    "keys": c.timelines()[t.timeline()].times().len(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let materials: Vec<Value> = model
        .materials
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "base_color": m.base_color.to_array(),
                "base_color_texture": m.base_color_texture.map(|t| t.texture),
                "emissive": m.emissive.to_array(),
                "emissive_strength": m.emissive_strength,
                "emissive_texture": m.emissive_texture.map(|t| t.texture),
                "ambient": m.ambient.map(|a| a.to_array()),
                "unlit": m.unlit,
                "textures": m.textures().into_iter().filter_map(|(name, r)| r.map(|r| json!({
                    "use": name,
                    "texture": r.texture,
                    "tex_coord": r.tex_coord,
                    "offset": r.transform.offset.to_array(),
                    "rotation": r.transform.rotation,
                    "scale": r.transform.scale.to_array(),
                }))).collect::<Vec<_>>(),
            })
        })
        .collect();
    let images: Vec<Value> = model
        .images
        .iter()
        .map(|i| {
            json!({
                "name": i.name,
                "mime_type": i.mime_type,
                "source": match &i.source {
                    ImageSource::Embedded(b) => format!("embedded, {} bytes", b.len()),
                    ImageSource::File(p) => p.display().to_string(),
                    ImageSource::Unreadable(why) => format!("unreadable: {why}"),
                },
                "width": i.pixels.as_ref().ok().map(|p| p.width),
                "height": i.pixels.as_ref().ok().map(|p| p.height),
                "problem": i.pixels.as_ref().err(),
            })
        })
        .collect();
    json!({
        "model": model.name,
        "nodes": nodes,
        "scene_roots": model.scene_roots.iter().map(|&r| model.nodes[r as usize].source).collect::<Vec<_>>(),
        "skins": skins,
        "meshes": meshes,
        "clips": clips,
        "materials": materials,
        "textures": model.textures.iter().map(|t| json!({"image": t.image})).collect::<Vec<_>>(),
        "images": images,
        "bounds": {
            "rest": box_json(&model.bounds.rest),
            "clips": model.bounds.clips.iter().map(box_json).collect::<Vec<_>>(),
            "node_boxes": model.bounds.nodes.len(),
            "largest_node_box": model.bounds.largest_node().map(|n| json!({
                "node": model.nodes[n.node as usize].source,
                "name": model.nodes[n.node as usize].name,
                "box": box_json(&n.aabb),
            })),
        },
        "extensions": {
            "read": model.extensions_read,
            "ignored": model.extensions_ignored,
        },
        "notes": model.notes,
    })
}
