//! A model's geometry on the GPU: every primitive's vertices packed into one vertex buffer of
//! [`Vertex`], its triangles into one u32 index buffer and its morph-target deltas into one
//! texel buffer (laid out by `super::morph`), with where each primitive sits in them. Owns those
//! three buffers; knows nothing of nodes, instances or skinning paths.

use super::layout::Vertex;
use super::morph::MorphLayout;
use crate::gpu::{Buffer, Context, GpuError, TexelView};
use crate::model::{Model, Primitive, Topology};
use ash::vk;
use glam::Vec2;
use std::sync::Arc;

/// A primitive's place in the shared vertex and index buffers.
pub struct PrimitiveRange {
    pub first_vertex: u32,
    pub vertex_count: u32,
    pub first_index: u32,
    /// 0 for primitives that are not triangles (points and lines are not drawn).
    pub index_count: u32,
    /// Where the shaders find its deltas: the texel of the model's vertex 0, so that vertex v's
    /// deltas start at `morph_origin + v × texels per vertex` (see `morphing.glsl`); 0 without
    /// morph targets.
    pub morph_origin: i32,
}

/// One vertex and one index buffer holding every primitive of a model.
pub struct Geometry {
    /// Every vertex, mesh after mesh, primitive after primitive; also seen as texels by the
    /// compute path.
    pub vertices: Buffer,
    pub vertex_count: u32,
    pub indices: Buffer,
    /// Every morph-target delta (one zero texel where the model has none, so there is always a
    /// view to bind), seen as RGBA32F texels.
    pub morph_deltas: TexelView,
    _morph_buffer: Buffer,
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
        let mut deltas: Vec<glam::Vec4> = Vec::new();
        let first_vertices = first_vertices(model);
        for (mesh, first_vertices) in model.meshes.iter().zip(&first_vertices) {
            first_of_mesh.push(primitives.len());
            let morph = MorphLayout::of(&mesh.primitives);
            for (prim, &first_vertex) in mesh.primitives.iter().zip(first_vertices) {
                debug_assert_eq!(first_vertex as usize, vertices.len());
                let first_vertex = first_vertex as i64;
                let morph_origin = match morph {
                    Some(layout) => {
                        let origin =
                            deltas.len() as i64 - first_vertex * layout.per_vertex() as i64;
                        deltas.extend(layout.deltas(prim));
                        i32::try_from(origin).map_err(|_| too_many_deltas(model, deltas.len()))?
                    }
                    None => 0,
                };
                let first_index = indices.len() as u32;
                match (&prim.indices, prim.topology) {
                    (_, Topology::Points | Topology::Lines) => {}
                    (Some(i), Topology::Triangles) => indices.extend_from_slice(i),
                    (None, Topology::Triangles) => indices.extend(0..prim.vertex_count() as u32),
                }
                primitives.push(PrimitiveRange {
                    first_vertex: first_vertex as u32,
                    vertex_count: prim.vertex_count() as u32,
                    first_index,
                    index_count: indices.len() as u32 - first_index,
                    morph_origin,
                });
                vertices.extend(vertices_of(prim));
            }
        }
        let vertex_count = vertices.len() as u32;
        if deltas.len() as u64 > ctx.limits.max_texel_buffer_elements as u64 {
            return Err(too_many_deltas(model, deltas.len()));
        }
        if deltas.is_empty() {
            deltas.push(glam::Vec4::ZERO);
        }
        let morph_buffer = Buffer::upload(
            ctx,
            &format!("{} morph deltas", model.name),
            vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            &deltas,
        )?;
        let morph_deltas = TexelView::new(ctx, &morph_buffer, vk::Format::R32G32B32A32_SFLOAT)?;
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
            morph_deltas,
            _morph_buffer: morph_buffer,
            primitives,
            first_of_mesh,
        })
    }

    /// The index in [`Geometry::primitives`] of primitive `p` of mesh `mesh`.
    pub fn primitive(&self, mesh: u32, p: usize) -> usize {
        self.first_of_mesh[mesh as usize] + p
    }
}

/// Where each primitive's first vertex sits in the packed vertex buffer, per mesh and
/// primitive: every mesh's primitives one after another, in the model's order.
pub fn first_vertices(model: &Model) -> Vec<Vec<u32>> {
    let mut next = 0u32;
    model
        .meshes
        .iter()
        .map(|mesh| {
            mesh.primitives
                .iter()
                .map(|p| {
                    next += p.vertex_count() as u32;
                    next - p.vertex_count() as u32
                })
                .collect()
        })
        .collect()
}

fn too_many_deltas(model: &Model, texels: usize) -> GpuError {
    GpuError::Unsupported(format!(
        "{}: its morph targets need {texels} delta texels or more, more than this device's \
         texel buffers hold",
        model.name
    ))
}

/// A primitive's vertices as the mesh pass reads them.
fn vertices_of(prim: &Primitive) -> Vec<Vertex> {
    let set = |s: usize| prim.influences.get(s);
    // Both texture coordinate sets, zeros for one the primitive lacks.
    let uv = |v: usize| {
        let of = |set: &Option<Vec<Vec2>>| set.as_ref().map_or(Vec2::ZERO, |uv| uv[v]);
        let (a, b) = (of(&prim.uvs), of(&prim.uvs1));
        [a.x, a.y, b.x, b.y]
    };
    (0..prim.vertex_count())
        .map(|v| Vertex {
            position: prim.positions[v].to_array(),
            normal: prim.normals[v].to_array(),
            joints0: set(0).map_or([0; 4], |s| s.joints[v]),
            // A mesh without influences is placed whole by palette entry 0.
            weights0: set(0).map_or([1.0, 0.0, 0.0, 0.0], |s| s.weights[v]),
            joints1: set(1).map_or([0; 4], |s| s.joints[v]),
            spare: [0; 2],
            uv: uv(v),
            tangent: prim
                .tangents
                .as_ref()
                .map_or([1.0, 0.0, 0.0, 1.0], |t| t[v].to_array()),
            weights1: set(1).map_or([0.0; 4], |s| s.weights[v]),
        })
        .collect()
}
