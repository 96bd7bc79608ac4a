//! A model's geometry on the GPU: every primitive's vertices packed into one vertex buffer of
//! [`Vertex`] and its triangles into one u32 index buffer, with where each primitive sits in
//! them. Owns those two buffers; knows nothing of nodes, instances or skinning paths.

use super::layout::Vertex;
use crate::gpu::{Buffer, Context, GpuError};
use crate::model::{Model, Primitive, Topology};
use ash::vk;
use std::sync::Arc;

/// A primitive's place in the shared vertex and index buffers.
pub struct PrimitiveRange {
    pub first_vertex: u32,
    pub vertex_count: u32,
    pub first_index: u32,
    /// 0 for primitives that are not triangles (points and lines are not drawn).
    pub index_count: u32,
}

/// One vertex and one index buffer holding every primitive of a model.
pub struct Geometry {
    /// Every vertex, mesh after mesh, primitive after primitive; also seen as texels by the
    /// compute path.
    pub vertices: Buffer,
    pub vertex_count: u32,
    pub indices: Buffer,
    /// In the order of the model's meshes and their primitives.
    pub primitives: Vec<PrimitiveRange>,
    /// Per mesh, the index in `primitives` of its first primitive.
    first_of_mesh: Vec<usize>,
}

impl Geometry {
    /// Packs and uploads `model`'s primitives.
    pub fn new(ctx: &Arc<Context>, model: &Model) -> Result<Self, GpuError> {
        let mut primitives = Vec::new();
        let mut first_of_mesh = Vec::new();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for mesh in &model.meshes {
            first_of_mesh.push(primitives.len());
            for prim in &mesh.primitives {
                let first_index = indices.len() as u32;
                match (&prim.indices, prim.topology) {
                    (_, Topology::Points | Topology::Lines) => {}
                    (Some(i), Topology::Triangles) => indices.extend_from_slice(i),
                    (None, Topology::Triangles) => indices.extend(0..prim.vertex_count() as u32),
                }
                primitives.push(PrimitiveRange {
                    first_vertex: vertices.len() as u32,
                    vertex_count: prim.vertex_count() as u32,
                    first_index,
                    index_count: indices.len() as u32 - first_index,
                });
                vertices.extend(vertices_of(prim));
            }
        }
        let vertex_count = vertices.len() as u32;
        let vertices = Buffer::upload(
            ctx,
            &format!("{} vertices", model.name),
            vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            &vertices,
        )?;
        let indices = Buffer::upload(
            ctx,
            &format!("{} indices", model.name),
            vk::BufferUsageFlags::INDEX_BUFFER,
            &indices,
        )?;
        Ok(Self {
            vertices,
            vertex_count,
            indices,
            primitives,
            first_of_mesh,
        })
    }

    /// The index in [`Geometry::primitives`] of primitive `p` of mesh `mesh`.
    pub fn primitive(&self, mesh: u32, p: usize) -> usize {
        self.first_of_mesh[mesh as usize] + p
    }
}

/// A primitive's vertices as the mesh pass reads them.
fn vertices_of(prim: &Primitive) -> Vec<Vertex> {
    let set = |s: usize| prim.influences.get(s);
    (0..prim.vertex_count())
        .map(|v| Vertex {
            position: prim.positions[v].to_array(),
            normal: prim.normals[v].to_array(),
            joints0: set(0).map_or([0; 4], |s| s.joints[v]),
            // A mesh without influences is placed whole by palette entry 0.
            weights0: set(0).map_or([1.0, 0.0, 0.0, 0.0], |s| s.weights[v]),
            joints1: set(1).map_or([0; 4], |s| s.joints[v]),
            uv: prim.uvs.as_ref().map_or([0.0; 2], |uv| uv[v].to_array()),
            tangent: prim
                .tangents
                .as_ref()
                .map_or([1.0, 0.0, 0.0, 1.0], |t| t[v].to_array()),
            weights1: set(1).map_or([0.0; 4], |s| s.weights[v]),
        })
        .collect()
}
