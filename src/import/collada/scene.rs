//! The visual scene: its node tree in depth-first order under one synthetic root, each node's
//! transform elements (`matrix`, `translate`, `rotate`, `scale`) and the rest pose they compose
//! to, joints found by name, and the model's node list.
//!
//! The synthetic root turns Z up into Y up and the unit into the metre, as COLLADA2GLTF does,
//! so a .dae and its .glb land in the same place. Knows nothing of geometry, skins or curves.

use super::xml::{attribute, child, children, fault, floats, matrix, Collada};
use crate::anim::{Skeleton, Transform, NO_PARENT};
use crate::import::geometry::decompose;
use crate::import::{Fault, Result};
use crate::model::Node;
use glam::{Mat4, Vec3};
use roxmltree::Node as X;

/// A transform element of a node: its sid, its kind (`matrix`, `translate`, `rotate`, `scale`)
/// and its values.
pub(super) type Element<'a> = (Option<&'a str>, &'a str, Vec<f32>);

/// One node of the visual scene, in depth-first order.
pub(super) struct SceneNode<'a, 'i> {
    /// The `<node>` element.
    pub xml: X<'a, 'i>,
    /// Its parent's skeleton index (0: the synthetic root).
    pub parent: u32,
    /// Its transform elements in order.
    pub elements: Vec<Element<'a>>,
}

/// The visual scene as a skeleton: index 0 is the synthetic root, index `i + 1` is `nodes[i]`.
pub(super) struct Scene<'a, 'i> {
    /// The file's nodes, depth first.
    pub nodes: Vec<SceneNode<'a, 'i>>,
    /// Parents and rest transforms, the synthetic root first.
    pub skeleton: Skeleton,
    /// The synthetic root's name: the file's up axis.
    root_name: &'static str,
}

impl<'a, 'i> Scene<'a, 'i> {
    /// The visual scene that `<scene>` instances, under the root that converts axis and unit.
    pub(super) fn read(c: &Collada<'a, 'i>, root: X<'a, 'i>) -> Result<Self> {
        let (root_name, world) = up_axis_and_unit(root)?;
        let scene_ref = child(root, "scene")
            .and_then(|s| child(s, "instance_visual_scene"))
            .ok_or_else(|| Fault::new("scene", "no <instance_visual_scene>"))?;
        let visual = c.by_url(scene_ref, attribute(scene_ref, "url")?)?;
        let nodes = node_tree(visual)?;
        let mut parents = vec![NO_PARENT];
        let mut rest = vec![decompose(&world).ok_or_else(|| Fault::new("asset", "bad axis"))?];
        for n in &nodes {
            parents.push(n.parent);
            rest.push(to_transform(n.xml, &compose(&n.elements))?);
        }
        Ok(Self {
            nodes,
            skeleton: Skeleton {
                rest_weights: vec![Vec::new(); parents.len()],
                parents,
                rest,
            },
            root_name,
        })
    }

    /// The skeleton index of the node a joint `name` names (its sid, else its id, else its
    /// name), searched under `within` when given.
    pub(super) fn find_node(&self, from: X, name: &str, within: Option<u32>) -> Result<u32> {
        let parents = &self.skeleton.parents;
        let under = |i: usize| {
            within.is_none_or(|r| {
                let mut k = i as u32;
                loop {
                    if k == r {
                        return true;
                    }
                    k = parents[k as usize];
                    if k == NO_PARENT {
                        return false;
                    }
                }
            })
        };
        let hit = |key: &dyn Fn(&SceneNode) -> bool| {
            self.nodes
                .iter()
                .enumerate()
                .position(|(i, n)| under(i + 1) && key(n))
                .map(|i| i as u32 + 1)
        };
        hit(&|n| n.xml.attribute("sid") == Some(name))
            .or_else(|| hit(&|n| n.xml.attribute("id") == Some(name)))
            .or_else(|| hit(&|n| n.xml.attribute("name") == Some(name)))
            .ok_or_else(|| fault(from, format!("joint '{name}' names no node")))
    }

    /// The model's nodes, the synthetic root first; `meshes` and `skins` are indexed like the
    /// skeleton.
    pub(super) fn model_nodes(&self, meshes: &[Option<u32>], skins: &[Option<u32>]) -> Vec<Node> {
        let mut model_nodes = vec![Node {
            name: Some(self.root_name.to_string()),
            source: 0,
            mesh: None,
            skin: None,
        }];
        for (i, n) in self.nodes.iter().enumerate() {
            model_nodes.push(Node {
                name: n
                    .xml
                    .attribute("name")
                    .or(n.xml.attribute("id"))
                    .map(str::to_string),
                source: i as u32 + 1,
                mesh: meshes[i + 1],
                skin: skins[i + 1],
            });
        }
        model_nodes
    }
}

/// The synthetic root's name and transform: `asset/up_axis` turned to Y up, `asset/unit` scaled
/// to the metre.
fn up_axis_and_unit(root: X) -> Result<(&'static str, Mat4)> {
    let asset = child(root, "asset");
    let up = asset
        .and_then(|a| child(a, "up_axis"))
        .and_then(|u| u.text())
        .map(str::trim)
        .unwrap_or("Y_UP");
    let metre = asset
        .and_then(|a| child(a, "unit"))
        .and_then(|u| u.attribute("meter"))
        .map_or(Ok(1.0), |m| m.parse::<f32>())
        .map_err(|_| Fault::new("asset/unit", "bad 'meter'"))?;
    if !(metre.is_finite() && metre > 0.0) {
        return Err(Fault::new("asset/unit", "'meter' must be above 0"));
    }
    let (name, axis) = match up {
        "Y_UP" => ("Y_UP", Mat4::IDENTITY),
        "Z_UP" => ("Z_UP", Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2)),
        "X_UP" => ("X_UP", Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)),
        other => {
            return Err(Fault::new(
                "asset/up_axis",
                format!("'{other}' is not X_UP, Y_UP or Z_UP"),
            ))
        }
    };
    Ok((name, axis * Mat4::from_scale(Vec3::splat(metre))))
}

/// The nodes of `visual`, depth first, each with its parent's index (0 for the top ones).
fn node_tree<'a, 'i>(visual: X<'a, 'i>) -> Result<Vec<SceneNode<'a, 'i>>> {
    let mut nodes: Vec<SceneNode> = Vec::new();
    let mut stack: Vec<(X, u32)> = children(visual, "node").map(|n| (n, 0)).collect();
    stack.reverse();
    while let Some((n, parent)) = stack.pop() {
        if child(n, "instance_node").is_some() {
            return Err(fault(n, "<instance_node> is not supported"));
        }
        let mut elements = Vec::new();
        for e in n.children().filter(X::is_element) {
            let kind = e.tag_name().name();
            let width = match kind {
                "matrix" => 16,
                "translate" | "scale" => 3,
                "rotate" => 4,
                "lookat" | "skew" => return Err(fault(e, format!("<{kind}> is not supported"))),
                _ => continue,
            };
            let v = floats(e)?;
            if v.len() != width {
                return Err(fault(e, format!("{} values, need {width}", v.len())));
            }
            elements.push((e.attribute("sid"), kind, v));
        }
        let index = nodes.len() as u32 + 1;
        nodes.push(SceneNode {
            xml: n,
            parent,
            elements,
        });
        let mut kids: Vec<X> = children(n, "node").collect();
        kids.reverse();
        stack.extend(kids.into_iter().map(|k| (k, index)));
    }
    Ok(nodes)
}

fn element_matrix(kind: &str, v: &[f32]) -> Mat4 {
    match kind {
        "matrix" => matrix(v),
        "translate" => Mat4::from_translation(Vec3::new(v[0], v[1], v[2])),
        "scale" => Mat4::from_scale(Vec3::new(v[0], v[1], v[2])),
        "rotate" => {
            let axis = Vec3::new(v[0], v[1], v[2]);
            if axis.length_squared() < 1e-12 {
                Mat4::IDENTITY
            } else {
                Mat4::from_axis_angle(axis.normalize(), v[3].to_radians())
            }
        }
        _ => Mat4::IDENTITY,
    }
}

/// The matrix of transform elements applied in document order.
pub(super) fn compose(elements: &[Element]) -> Mat4 {
    elements.iter().fold(Mat4::IDENTITY, |m, (_, kind, v)| {
        m * element_matrix(kind, v)
    })
}

/// `m` as translation, rotation and scale, refused (at `n`) where it shears or projects.
pub(super) fn to_transform(n: X, m: &Mat4) -> Result<Transform> {
    decompose(m).ok_or_else(|| fault(n, "the transform shears or projects; it cannot be posed"))
}
