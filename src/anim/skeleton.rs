//! The runtime shape of a model's node hierarchy and its skins.

use super::hierarchy::NO_PARENT;
use super::transform::Transform;
use glam::Affine3A;

/// Nodes in parent-before-child order: `parents[i] < i` or [`NO_PARENT`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    pub parents: Vec<u32>,
    /// Each node's transform when no clip drives it.
    pub rest: Vec<Transform>,
}

impl Skeleton {
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// True when every parent comes before its child and the arrays agree in length.
    pub fn is_ordered(&self) -> bool {
        self.rest.len() == self.parents.len()
            && self
                .parents
                .iter()
                .enumerate()
                .all(|(i, &p)| p == NO_PARENT || (p as usize) < i)
    }
}

/// A skin: the nodes that act as its joints and one inverse bind matrix per joint (affine, as
/// every bind pose built from node transforms is).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skin {
    pub name: Option<String>,
    pub joints: Vec<u32>,
    pub inverse_bind: Vec<Affine3A>,
}
