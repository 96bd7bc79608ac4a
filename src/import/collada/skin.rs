//! Skins: an `instance_controller`'s `<skin>`: the bind shape, joints found in the node tree
//! (under `<skeleton>` first), inverse bind matrices checked affine, and each position's vertex
//! weights, the eight largest kept and packed in sets of four as for glTF.
//! Morph controllers are refused.

use super::scene::Scene;
use super::xml::{
    attribute, child, children, fault, floats, input, input_stride, matrix, need, place, uints,
    Collada,
};
use crate::anim::Skin;
use crate::import::Result;
use glam::{Affine3A, Mat4};
use roxmltree::Node as X;

use crate::import::influences::keep_strongest;
pub(super) use crate::import::influences::Weights;

/// What an `instance_controller` binds: a skin, and the geometry it deforms with each of that
/// geometry's positions' weights.
pub(super) struct Controller<'a, 'i> {
    /// The skin: its joints and their inverse bind matrices, with one joint more, last, for
    /// the bind shape where a weight names joint -1.
    pub skin: Skin,
    /// The `<geometry>` the skin deforms.
    pub geometry: X<'a, 'i>,
    /// Weights per position index of `geometry`.
    pub weights: Vec<Weights>,
}

/// The controller `instance` names, its joints looked up in `scene`; a note joins `notes` when
/// a vertex loses influences to the limit.
pub(super) fn controller<'a, 'i>(
    c: &Collada<'a, 'i>,
    instance: X<'a, 'i>,
    scene: &Scene,
    notes: &mut Vec<String>,
) -> Result<Controller<'a, 'i>> {
    let controller = c.by_url(instance, attribute(instance, "url")?)?;
    let skin_xml = child(controller, "skin").ok_or_else(|| {
        fault(
            controller,
            "has no <skin> (morph controllers are not supported)",
        )
    })?;
    let geometry = c.by_url(skin_xml, attribute(skin_xml, "source")?)?;
    let shape = match child(skin_xml, "bind_shape_matrix") {
        Some(b) => {
            let v = floats(b)?;
            if v.len() != 16 {
                return Err(fault(b, "needs 16 values"));
            }
            matrix(&v)
        }
        None => Mat4::IDENTITY,
    };
    let joints_xml = need(skin_xml, "joints")?;
    let joint_names =
        input(joints_xml, "JOINT").ok_or_else(|| fault(joints_xml, "has no JOINT input"))?;
    let joint_names = c.source(joint_names, attribute(joint_names, "source")?)?;
    let ibm = input(joints_xml, "INV_BIND_MATRIX")
        .ok_or_else(|| fault(joints_xml, "has no INV_BIND_MATRIX input"))?;
    let ibm = c.source(ibm, attribute(ibm, "source")?)?;
    if ibm.stride != 16 || ibm.count < joint_names.count {
        return Err(fault(
            ibm.node,
            format!("{} matrices for {} joints", ibm.count, joint_names.count),
        ));
    }
    let skeleton_root = match child(instance, "skeleton").and_then(|s| s.text()) {
        Some(url) => Some(scene.find_node(instance, url.trim().trim_start_matches('#'), None)?),
        None => None,
    };
    // Joint indices are 16-bit on the GPU, and a skin needs a joint to follow.
    if joint_names.names.len() < joint_names.count {
        return Err(fault(
            joint_names.node,
            "joints need a Name_array or IDREF_array",
        ));
    }
    // One index more stays free for the bind shape (joint -1).
    if joint_names.count == 0 || joint_names.count >= u16::MAX as usize {
        return Err(fault(
            joint_names.node,
            format!("{} joints (need 1 to 65534)", joint_names.count),
        ));
    }
    let mut joints = Vec::new();
    let mut inverse_bind = Vec::new();
    for (j, name) in joint_names.names.iter().take(joint_names.count).enumerate() {
        let node = scene
            .find_node(joint_names.node, name, skeleton_root)
            .or_else(|_| scene.find_node(joint_names.node, name, None))?;
        joints.push(node);
        let m = matrix(ibm.float_item(j)?) * shape;
        let affine = Affine3A::from_mat4(m);
        if !Mat4::from(affine).abs_diff_eq(
            m,
            1e-4 * m
                .abs()
                .to_cols_array()
                .iter()
                .fold(1.0f32, |a, b| a.max(*b)),
        ) {
            return Err(fault(ibm.node, format!("matrix {j} is not affine")));
        }
        inverse_bind.push(affine);
    }
    let weights_xml = need(skin_xml, "vertex_weights")?;
    let weights = vertex_weights(c, weights_xml, joints.len(), notes)?;
    if weights
        .iter()
        .flatten()
        .any(|&(j, _)| j as usize == joints.len())
    {
        // Influences on the bind shape follow the synthetic root (the axis and unit
        // conversion every joint's world starts with): they stay where the bind shape
        // puts them.
        joints.push(0);
        inverse_bind.push(Affine3A::from_mat4(shape));
    }
    Ok(Controller {
        skin: Skin {
            name: controller.attribute("name").map(str::to_string),
            joints,
            inverse_bind,
        },
        geometry,
        weights,
    })
}

/// Each position's (joint, weight) list, the eight largest kept.
fn vertex_weights(
    c: &Collada,
    weights: X,
    joints: usize,
    notes: &mut Vec<String>,
) -> Result<Vec<Weights>> {
    let count: usize = attribute(weights, "count")?
        .parse()
        .map_err(|_| fault(weights, "bad count"))?;
    let inputs: Vec<X> = children(weights, "input").collect();
    let stride = input_stride(&inputs)?;
    let offset = |semantic: &str| -> Result<(usize, X)> {
        let i = inputs
            .iter()
            .find(|i| i.attribute("semantic") == Some(semantic))
            .ok_or_else(|| fault(weights, format!("has no {semantic} input")))?;
        let o = attribute(*i, "offset")?
            .parse::<usize>()
            .map_err(|_| fault(*i, "bad offset"))?;
        Ok((o, *i))
    };
    let (joint_at, _) = offset("JOINT")?;
    let (weight_at, weight_input) = offset("WEIGHT")?;
    let weight_source = c.source(weight_input, attribute(weight_input, "source")?)?;
    let vcount = uints(need(weights, "vcount")?)?;
    // Joint -1 means the bind shape itself, so <v> holds signed indices.
    let v_node = need(weights, "v")?;
    let v: Vec<i64> = v_node
        .text()
        .unwrap_or("")
        .split_ascii_whitespace()
        .map(|w| {
            w.parse::<i64>()
                .ok()
                .filter(|&x| x >= -1 && x <= u32::MAX as i64)
                .ok_or_else(|| fault(v_node, format!("'{w}' is not an index")))
        })
        .collect::<Result<_>>()?;
    if vcount.len() != count {
        return Err(fault(
            weights,
            format!("vcount has {} entries for {count} vertices", vcount.len()),
        ));
    }
    let total: usize = vcount.iter().map(|&n| n as usize).sum();
    if total.checked_mul(stride).is_none_or(|n| n != v.len()) {
        return Err(fault(
            weights,
            format!(
                "<v> has {} indices, vcount needs {} × {stride}",
                v.len(),
                total
            ),
        ));
    }
    let mut out = Vec::with_capacity(count);
    let mut at = 0;
    for &n in &vcount {
        let mut list = Vec::with_capacity(n as usize);
        for _ in 0..n {
            // Joint -1 is the bind shape itself: index `joints`, which the caller makes a joint
            // that does not move.
            let j = match v[at + joint_at] {
                -1 => joints,
                j if (j as usize) < joints => j as usize,
                j => {
                    return Err(fault(
                        weights,
                        format!("joint index {j} is not below {joints}"),
                    ))
                }
            };
            let w = usize::try_from(v[at + weight_at])
                .map_err(|_| fault(weights, "a weight index of -1"))?;
            at += stride;
            let weight = *weight_source
                .floats
                .get(w)
                .ok_or_else(|| fault(weights, format!("weight index {w} is outside its source")))?;
            if weight < 0.0 {
                return Err(fault(weights, format!("negative weight {weight}")));
            }
            if weight > 0.0 {
                list.push((j as u16, weight));
            }
        }
        out.push(list);
    }
    notes.extend(keep_strongest(&mut out).note(&place(weights)));
    Ok(out)
}
