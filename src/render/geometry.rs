//! A model's geometry on the GPU: every primitive's vertices packed into one vertex buffer of
//! [`Vertex`], its triangles into one u32 index buffer and its morph-target deltas into one
//! texel buffer (laid out by `super::morph`), with where each primitive sits in them. Owns those
//! three buffers, and which vertices the triangles name in place of identical ones; knows
//! nothing of nodes, instances or skinning paths.

use super::layout::Vertex;
use super::morph::MorphLayout;
use crate::gpu::{Buffer, Context, GpuError, TexelView};
use crate::model::{AlphaMode, Model, Primitive, Topology};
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
    /// (vertex, the earlier vertex its triangles name instead), both counted from
    /// `first_vertex`, for every vertex drawn exactly as an earlier one ([`shared_vertices`]):
    /// the draw never shades these.
    pub drawn_as: Vec<(u32, u32)>,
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
                let packed = vertices_of(prim);
                let drawn_as = shared_vertices(prim, &packed);
                let named = |v: u32| drawn_as.as_ref().map_or(v, |d| d[v as usize]);
                match (&prim.indices, prim.topology) {
                    (_, Topology::Points | Topology::Lines) => {}
                    (Some(i), Topology::Triangles) => {
                        indices.extend(in_cache_order(model, prim, i.iter().map(|&v| named(v))))
                    }
                    (None, Topology::Triangles) => indices.extend(in_cache_order(
                        model,
                        prim,
                        (0..prim.vertex_count() as u32).map(named),
                    )),
                }
                primitives.push(PrimitiveRange {
                    first_vertex: first_vertex as u32,
                    vertex_count: prim.vertex_count() as u32,
                    first_index,
                    index_count: indices.len() as u32 - first_index,
                    morph_origin,
                    drawn_as: drawn_as.map_or_else(Vec::new, |d| {
                        (0..).zip(d).filter(|&(v, r)| v != r).collect()
                    }),
                });
                vertices.extend(packed);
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

/// The triangles `indices` of `prim` in the order meshoptimizer gives for a post-transform
/// vertex cache, so that fewer vertices are shaded again (lavapipe shades the distinct indices
/// of each run of triangles once; CesiumMan's own order had it shade most vertices several
/// times). Left in the file's order where the material blends, which depends on it. The
/// picture is the same in any order: the depth test keeps the nearest surface, and only
/// coplanar triangles of one primitive could swap which one shows.
fn in_cache_order(model: &Model, prim: &Primitive, indices: impl Iterator<Item = u32>) -> Vec<u32> {
    let indices: Vec<u32> = indices.collect();
    let blends = prim
        .material
        .and_then(|m| model.materials.get(m as usize))
        .is_some_and(|m| m.alpha_mode == AlphaMode::Blend);
    if blends {
        indices
    } else {
        meshopt::optimize_vertex_cache(&indices, prim.vertex_count())
    }
}

/// For each vertex of `prim` (packed as `vertices`), the first vertex that the mesh pass draws
/// exactly as it: the same [`Vertex`], its normal left out where the normals were generated
/// (the pass then shades each face flat from its own plane and reads none). Triangles name
/// those first vertices, so that a vertex shared by several triangles is shaded once (lavapipe
/// shades each distinct index of a run of triangles once, as a GPU's post-transform cache
/// does): a glTF primitive without indices, as Fox's, lists each triangle's three corners, a
/// quarter of them distinct. `None` where no vertex is drawn as another, or where morph targets
/// (read per vertex) could tell them apart.
fn shared_vertices(prim: &Primitive, vertices: &[Vertex]) -> Option<Vec<u32>> {
    const WORDS: usize = std::mem::size_of::<Vertex>() / 4;
    if !prim.morph_targets.is_empty() || prim.topology != Topology::Triangles {
        return None;
    }
    let mut first = std::collections::HashMap::with_capacity(vertices.len());
    let drawn_as: Vec<u32> = (0..)
        .zip(vertices)
        .map(|(v, vertex)| {
            let mut drawn = *vertex;
            if prim.normals_generated {
                drawn.normal = [0.0; 3];
            }
            *first
                .entry(bytemuck::cast::<Vertex, [u32; WORDS]>(drawn))
                .or_insert(v)
        })
        .collect();
    (first.len() < vertices.len()).then_some(drawn_as)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::MorphTarget;
    use glam::Vec3;

    /// Two triangles of a unit square without indices, corners listed as a file without
    /// indices lists them: (0, 1, 2) and (2, 1, 3), so corners 3 and 4 repeat 2 and 1. Each
    /// corner has its face's normal, as generated ones are.
    fn square() -> Primitive {
        let corners =
            [0.0, 1.0, 2.0, 2.0, 1.0, 3.0].map(|c: f32| Vec3::new(c % 2.0, (c / 2.0).floor(), 0.0));
        Primitive {
            topology: Topology::Triangles,
            positions: corners.to_vec(),
            normals: vec![Vec3::Z, Vec3::Z, Vec3::Z, Vec3::X, Vec3::X, Vec3::X],
            normals_generated: true,
            uvs: None,
            uvs1: None,
            tangents: None,
            tangents_generated: false,
            influences: Vec::new(),
            indices: None,
            material: None,
            morph_targets: Vec::new(),
            min: Vec3::ZERO,
            max: Vec3::new(1.0, 1.0, 0.0),
        }
    }

    fn shared(prim: &Primitive) -> Option<Vec<u32>> {
        shared_vertices(prim, &vertices_of(prim))
    }

    #[test]
    fn repeated_corners_are_drawn_as_their_first() {
        assert_eq!(shared(&square()), Some(vec![0, 1, 2, 2, 1, 5]));
    }

    #[test]
    fn corners_apart_in_anything_drawn_stay_apart() {
        // Normals from the file are drawn: the two faces' corners differ.
        let stored = Primitive {
            normals_generated: false,
            ..square()
        };
        assert_eq!(shared(&stored), None);
        // So are texture coordinates.
        let uvs = Primitive {
            uvs: Some((0..6).map(|i| Vec2::splat(i as f32)).collect()),
            ..square()
        };
        assert_eq!(shared(&uvs), None);
        // Morph targets are read per vertex.
        let morphed = Primitive {
            morph_targets: vec![MorphTarget {
                positions: Some(vec![Vec3::ZERO; 6]),
                normals: None,
                tangents: None,
            }],
            ..square()
        };
        assert_eq!(shared(&morphed), None);
    }
}
