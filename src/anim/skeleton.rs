//! The runtime shape of a model's node hierarchy and its skins.

use super::hierarchy::NO_PARENT;
use super::transform::Transform;
use glam::Affine3A;

/// A model's whole node hierarchy (every node, not only joints), in marrow's parent-before-child
/// order: `parents[i] < i` or [`NO_PARENT`]. The importers build it so; code that builds one by
/// hand can check it with [`Skeleton::is_ordered`], which [`Pose::new`](super::Pose::new)
/// asserts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    /// Each node's parent index, or [`NO_PARENT`] for a root.
    pub parents: Vec<u32>,
    /// Each node's local transform when no clip drives it (one per node, same index).
    pub rest: Vec<Transform>,
    /// Each node's morph-target weights when no clip drives them (one list per node, same
    /// index; empty for a node whose mesh has no morph targets, or that has no mesh).
    pub rest_weights: Vec<Vec<f32>>,
}

impl Skeleton {
    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// True for a model without nodes.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// True when every parent comes before its child and the arrays agree in length.
    pub fn is_ordered(&self) -> bool {
        self.rest.len() == self.parents.len()
            && self.rest_weights.len() == self.parents.len()
            && self
                .parents
                .iter()
                .enumerate()
                .all(|(i, &p)| p == NO_PARENT || (p as usize) < i)
    }
}

/// A skin: the nodes that act as its joints and one inverse bind matrix per joint (affine, as
/// every bind pose built from node transforms is).
///
/// The importers guarantee that `joints` and `inverse_bind` have the same length, that every
/// joint is a node of the model's [`Skeleton`], and that a skin has at most 65,536 joints (a
/// vertex names its joints with `u16`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skin {
    /// The skin's name in the file, if any.
    pub name: Option<String>,
    /// The joints' node indices, in marrow's node order (not the file's). A vertex influence
    /// naming joint `j` follows node `joints[j]`.
    pub joints: Vec<u32>,
    /// Per joint, the matrix that takes the mesh's bind-pose space into that joint's space
    /// (glTF `inverseBindMatrices`; identity where the file has none).
    pub inverse_bind: Vec<Affine3A>,
}
