//! The node tree: ufbx's nodes in depth-first order from its root (the FBX scene's implicit
//! root, index 0), each with the local transform ufbx evaluated from FBX's transform model, and
//! the model's node list and skeleton.
//!
//! Knows nothing of geometry, skins or curves; `geometry` says which node draws which mesh.

use super::geometry::Meshes;
use super::{element_place, name};
use crate::anim::{Skeleton, Transform, NO_PARENT};
use crate::import::{Fault, Result};
use crate::model::Node;
use glam::{Affine3A, DMat4, DVec3, DVec4, Quat, Vec3};

/// The scene's nodes in marrow's order.
pub(super) struct Scene {
    /// Per marrow node, the ufbx node's typed id (its index in `scene.nodes`).
    pub order: Vec<u32>,
    /// Per ufbx node (by typed id), its marrow index.
    pub index: Vec<u32>,
    parents: Vec<u32>,
    rest: Vec<Transform>,
    names: Vec<Option<String>>,
}

impl Scene {
    /// Every node of `scene`, its root first, each after its parent.
    pub(super) fn read(scene: &ufbx::Scene) -> Result<Self> {
        let count = scene.nodes.len();
        let mut index = vec![u32::MAX; count];
        let mut order = Vec::with_capacity(count);
        let mut parents = Vec::with_capacity(count);
        let mut rest = Vec::with_capacity(count);
        let mut names = Vec::with_capacity(count);
        let mut stack: Vec<(&ufbx::Node, u32)> = vec![(&scene.root_node, NO_PARENT)];
        while let Some((node, parent)) = stack.pop() {
            let id = node.element.typed_id as usize;
            if id >= count || index[id] != u32::MAX {
                return Err(Fault::new(
                    element_place("node", &node.element),
                    "is reached twice in the node tree",
                ));
            }
            if node.inherit_mode != ufbx::InheritMode::Normal {
                return Err(Fault::new(
                    element_place("node", &node.element),
                    "inherits its parent's scale in a way that cannot be posed",
                ));
            }
            index[id] = order.len() as u32;
            order.push(id as u32);
            parents.push(parent);
            rest.push(transform(&node.local_transform).ok_or_else(|| {
                Fault::new(
                    element_place("node", &node.element),
                    "its transform is not finite",
                )
            })?);
            names.push(name(&node.element));
            let me = index[id];
            // Reversed, so children come out of the stack in the file's order.
            for child in node.children.iter().rev() {
                stack.push((child, me));
            }
        }
        if order.len() != count {
            return Err(Fault::whole(format!(
                "{} of {count} nodes are outside the scene's node tree",
                count - order.len()
            )));
        }
        Ok(Self {
            order,
            index,
            parents,
            rest,
            names,
        })
    }

    /// The number of nodes.
    pub(super) fn len(&self) -> usize {
        self.order.len()
    }

    /// The model's nodes: each with its file name, its source (ufbx's node index) and the mesh
    /// and skin `meshes` gave it.
    pub(super) fn model_nodes(&self, meshes: &Meshes) -> Vec<Node> {
        (0..self.len())
            .map(|i| Node {
                name: self.names[i].clone(),
                source: self.order[i],
                mesh: meshes.node_mesh[i],
                skin: meshes.node_skin[i],
            })
            .collect()
    }

    /// Parents, rest transforms and the rest weights of each node's mesh.
    pub(super) fn skeleton(&self, meshes: &Meshes) -> Skeleton {
        Skeleton {
            parents: self.parents.clone(),
            rest: self.rest.clone(),
            rest_weights: meshes
                .node_mesh
                .iter()
                .map(|m| m.map_or(Vec::new(), |m| meshes.meshes[m as usize].weights.clone()))
                .collect(),
        }
    }
}

/// A ufbx transform as marrow's, `None` where it is not finite.
pub(super) fn transform(t: &ufbx::Transform) -> Option<Transform> {
    let translation = vec3(t.translation);
    let scale = vec3(t.scale);
    let q = Quat::from_xyzw(
        t.rotation.x as f32,
        t.rotation.y as f32,
        t.rotation.z as f32,
        t.rotation.w as f32,
    );
    let finite = translation.is_finite() && scale.is_finite() && q.is_finite();
    let rotation = unit(q);
    finite.then_some(Transform {
        translation,
        rotation,
        scale,
    })
}

/// `q` normalised; the identity where it has no length.
pub(super) fn unit(q: Quat) -> Quat {
    if q.length_squared() > 1e-12 {
        q.normalize()
    } else {
        Quat::IDENTITY
    }
}

/// A ufbx vector as f32.
pub(super) fn vec3(v: ufbx::Vec3) -> Vec3 {
    Vec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A ufbx 3×4 matrix as an affine transform, `None` where it is not finite.
pub(super) fn affine(m: &ufbx::Matrix) -> Option<Affine3A> {
    let d = DMat4::from_cols(
        DVec4::new(m.m00, m.m10, m.m20, 0.0),
        DVec4::new(m.m01, m.m11, m.m21, 0.0),
        DVec4::new(m.m02, m.m12, m.m22, 0.0),
        DVec3::new(m.m03, m.m13, m.m23).extend(1.0),
    );
    let a = Affine3A::from_mat4(d.as_mat4());
    a.is_finite().then_some(a)
}
