//! The mesh pass: a model's instances drawn into a colour and depth target by one of three
//! [`Skinning`] paths and one skinning method ([`SkinSetup`]), with their materials, from the
//! model's packed geometry and its instances' palettes (one per frame in flight: posed on the
//! CPU, or by [`Animation`] mixed from its palette bake on the GPU at the clock it plays) or
//! its vertex bake. Owns the pass's pipelines and the list of draws, and records them for the
//! instances each frame draws (`cull`'s list, which the shaders read through
//! `instance_index()`): opaque first, blended ones sorted back to front.

use super::baked::{clip_code, Bake};
use super::compute_skinning::ComputeSkinning;
use super::crowd::{ClipTime, Crowd};
use super::cull::InstanceList;
use super::geometry::Geometry;
use super::layout::{
    animation_code, baked_flags, bind_pose_attributes, morph_entry, skinned_attributes,
    skinning_attributes, weight_joint, IndirectDraw, MeshPush, SkinnedVertex, Vertex, FLAT_NORMALS,
    INSTANCE_LOCATION, NO_TEXCOORD_1, PLAIN,
};
use super::material::{Materials, MATERIAL_BINDINGS};
use super::palette::{JointForm, PaletteLayout, PaletteRing, PaletteWriter};
use super::palette_mix::PaletteMix;
use super::pass::DEPTH_FORMAT;
use crate::anim::SkinningMethod;
use crate::gpu::{Context, GpuError, GraphicsPipeline, GraphicsPipelineDesc};
use crate::model::{AlphaMode, Model};
use ash::vk;
use glam::{Mat4, Vec3};
use std::sync::Arc;

/// Where vertices are skinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skinning {
    /// The vertex shader skins from the palette as it draws: `--skinning`'s default, since it
    /// is never far behind the compute pass on CPU devices and well ahead of it when their
    /// cores are busy (docs/PERFORMANCE.md).
    Vertex,
    /// A compute pass skins every instance into a vertex buffer first; the draw only places.
    Compute,
    /// No skinning: every instance drawn in bind pose (the baseline skinning is measured
    /// against).
    None,
}

impl Skinning {
    /// The path's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Skinning::Vertex => "vertex",
            Skinning::Compute => "compute",
            Skinning::None => "none",
        }
    }
}

/// How a crowd is animated: posed on the CPU every frame, or played on the GPU from a bake made
/// at load (`super::baked`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Animation {
    /// Every instance sampled, posed and its palette uploaded each frame: `--animation`'s
    /// default.
    Exact,
    /// Each clip's palettes sampled `fps` times a second at load; each instance's time comes
    /// from its number and the frame's clock, and a pass on the GPU mixes the two samples
    /// around it into the frame's palettes, which the draws read as exact ones.
    Baked { fps: u32 },
    /// Each clip's morphed and skinned vertices (positions, normals, tangents) sampled `fps`
    /// times a second at load, mixed by the vertex shader: the explicit system.
    VertexBaked { fps: u32 },
}

impl Animation {
    /// Samples per second of a bake when none is given.
    pub const DEFAULT_FPS: u32 = 60;

    /// Samples per second of the bake; `None` for [`Animation::Exact`].
    pub fn fps(self) -> Option<u32> {
        match self {
            Animation::Exact => None,
            Animation::Baked { fps } | Animation::VertexBaked { fps } => Some(fps),
        }
    }
}

impl std::fmt::Display for Animation {
    /// The command line's form: `exact`, `baked=FPS`, `vertex-baked=FPS`.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Animation::Exact => write!(f, "exact"),
            Animation::Baked { fps } => write!(f, "baked={fps}"),
            Animation::VertexBaked { fps } => write!(f, "vertex-baked={fps}"),
        }
    }
}

/// How a stage's frames are skinned and animated: the path, the method and the animation, one
/// choice for every model on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SkinSetup {
    /// Where vertices are skinned.
    pub skinning: Skinning,
    /// How each vertex blends its joints (on the vertex and compute paths; the unskinned path
    /// blends none).
    pub method: SkinningMethod,
    /// Posed on the CPU every frame, or played from a bake.
    pub animation: Animation,
}

impl SkinSetup {
    /// Skinning on `skinning`'s path, every other choice at its default (linear blending,
    /// exact animation).
    pub fn new(skinning: Skinning) -> Self {
        Self {
            skinning,
            method: SkinningMethod::Linear,
            animation: Animation::Exact,
        }
    }

    /// Why no renderer draws this setup, in one line, or `None`: a bake plays on the vertex or
    /// compute path, baked vertices are skinned by linear blending, and they leave the compute
    /// path nothing to skin.
    pub fn unsupported(&self) -> Option<String> {
        let Self {
            skinning,
            method,
            animation,
        } = *self;
        if matches!(animation, Animation::VertexBaked { .. }) && method != SkinningMethod::Linear {
            return Some(format!(
                "--animation {animation} bakes vertices skinned by linear blending; \
                 --skinning-method {} is played exactly or from baked palettes (--animation \
                 exact or baked)",
                method.name()
            ));
        }
        match (skinning, animation) {
            (_, Animation::Exact)
            | (Skinning::Vertex, _)
            | (Skinning::Compute, Animation::Baked { .. }) => None,
            (Skinning::None, _) => Some(format!(
                "--animation {animation} plays a bake on the vertex or compute path; \
                 --skinning none draws the bind pose"
            )),
            (Skinning::Compute, _) => Some(format!(
                "--animation {animation} draws baked vertices in the vertex shader, with \
                 nothing left to skin on the compute path; use --skinning vertex"
            )),
        }
    }
}

/// One primitive of one drawn node, drawn for every instance.
pub struct Draw {
    /// Its index in [`Geometry::primitives`].
    pub primitive: usize,
    pub palette_base: u32,
    pub skin: Option<u32>,
    pub material: Option<u32>,
    pub double_sided: bool,
    pub blend: bool,
    pub flat_normals: bool,
    /// Its material's textures read their own coordinates (`mesh.frag`'s `OWN_UV`).
    pub own_uv: bool,
    /// The primitive has no texture coordinate set 1: its material's textures on that set are
    /// left out.
    pub no_uv1: bool,
    /// The middle of the primitive's bounds, in its mesh's space: what blended draws are sorted
    /// by, once placed.
    pub centre: Vec3,
    /// Where the compute path writes this draw's skinned vertices (instance 0's first).
    pub first_out: u32,
    /// The `morph_entry` and `morph_origin` of the shaders (`morphing.glsl`).
    pub morph_entry: i32,
    pub morph_origin: i32,
}

impl Draw {
    /// Which of [`SceneRenderer`]'s pipelines draws it: double-sided, blended and own texture
    /// coordinates as bits 0, 1 and 2.
    pub fn pipeline(&self) -> usize {
        self.double_sided as usize | (self.blend as usize) << 1 | (self.own_uv as usize) << 2
    }
}

/// The bone-weight view of a model: its vertices coloured by one joint's weights instead of
/// their materials.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeatMap {
    /// (skin, joint index in it) whose weights are shown; `None` when the joint shown is not
    /// this model's, so every vertex of it weighs 0.
    pub joint: Option<(u32, u32)>,
}

/// What a model is seen with: camera (with the model's placement folded in) and light.
#[derive(Clone, Copy, Debug)]
pub struct FrameView {
    pub view_proj: Mat4,
    /// The eye, in the model space `view_proj` starts from.
    pub camera: Vec3,
    /// The direction the light travels, world space.
    pub light_direction: Vec3,
    /// Textures off: materials' factors alone.
    pub plain: bool,
    /// Drawn as a heat map of joint weights instead of the materials.
    pub heat_map: Option<HeatMap>,
}

/// What [`SceneRenderer::record_draws`] draws with: pipelines indexed as
/// `SceneRenderer::pipelines`, set 0 where they have one, the vertices, and the instances drawn
/// (their list, the buffer of it the draws read, and on the compute path the indirect
/// commands drawing them).
pub(super) struct DrawInputs<'a> {
    pub pipelines: [&'a GraphicsPipeline; 8],
    pub set: Option<vk::DescriptorSet>,
    pub vertices: vk::Buffer,
    pub drawn: &'a [u32],
    pub instances: vk::Buffer,
    pub indirect: Option<vk::Buffer>,
}

/// A model's instances on the GPU and the recording of their draws.
pub struct SceneRenderer {
    pub(super) ctx: Arc<Context>,
    pub setup: SkinSetup,
    /// Indexed by [`Draw::pipeline`]: back faces culled or not, opaque or blended, textures on
    /// set 0 as stored or each on its own coordinates (`mesh.frag`'s `OWN_UV`). The first is
    /// always made, since the sets are made with its layouts; the others only when a draw uses
    /// them, since on a CPU device each costs a shader compilation at start-up. Their layouts
    /// are identical, so the same sets bind to all of them.
    pipelines: [Option<GraphicsPipeline>; 8],
    materials: Materials,
    pub(super) geometry: Geometry,
    /// Opaque before blended, single-sided before double-sided within each.
    pub(super) draws: Vec<Draw>,
    pub palette: PaletteLayout,
    /// Every instance's palettes (with a palette bake, written by `mix`); with a vertex bake,
    /// instance 0's alone. Baked, the CPU never poses them, so blended draws are sorted by the
    /// bind pose.
    pub palettes: PaletteRing,
    /// A palette bake's pass that fills each frame's palettes.
    mix: Option<PaletteMix>,
    pub(super) compute: Option<ComputeSkinning>,
    /// The instances each frame draws ([`SceneRenderer::set_drawn`]); all until told otherwise.
    pub(super) drawn: InstanceList,
    /// The baked modes' clips and poses: mixed into `palettes` each frame, or (a vertex bake)
    /// read by the vertex shader in their place.
    pub bake: Option<Bake>,
    /// The clock the baked modes play: the clip chosen and the time in it (see
    /// [`SceneRenderer::set_clock`]).
    pub(super) clock: ClipTime,
    /// The model's clips, for naming the rest pose to the shaders.
    clips: usize,
}

impl SceneRenderer {
    /// Uploads `model` to draw `instances` of it as `setup` says into `color_format` passes of
    /// `samples` samples per pixel, with palettes for `in_flight` frames (baking its clips
    /// first for the baked modes). One line for a setup that cannot be drawn: a bake without
    /// skinning or of dual quaternions, baked vertices on the compute path, a bake above its
    /// cap.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ctx: &Arc<Context>,
        model: &Model,
        color_format: vk::Format,
        samples: vk::SampleCountFlags,
        setup: SkinSetup,
        instances: u32,
        in_flight: usize,
    ) -> Result<Self, GpuError> {
        let SkinSetup {
            skinning,
            method,
            animation,
        } = setup;
        let form = JointForm::of(method, model);
        if let Some(reason) = setup.unsupported() {
            return Err(GpuError::Unsupported(reason));
        }
        // The palette, then the morph deltas.
        let palette_texels = [vk::DescriptorType::UNIFORM_TEXEL_BUFFER; 2];
        // mesh_unskinned.vert's constant 0: whether positions carry a heat-map weight.
        let (vertex, stride, attributes, bindings, weight_in_position) = match skinning {
            Skinning::Vertex => (
                crate::shaders::MESH_VERT,
                std::mem::size_of::<Vertex>(),
                skinning_attributes().to_vec(),
                &palette_texels[..],
                0,
            ),
            Skinning::Compute => (
                crate::shaders::MESH_UNSKINNED_VERT,
                std::mem::size_of::<SkinnedVertex>(),
                skinned_attributes().to_vec(),
                &[][..],
                1,
            ),
            Skinning::None => (
                crate::shaders::MESH_UNSKINNED_VERT,
                std::mem::size_of::<Vertex>(),
                bind_pose_attributes().to_vec(),
                &[][..],
                0,
            ),
        };
        // mesh.vert's constants 1 and 2 (skinning.glsl) and 3 (ANIMATION), mesh_unskinned.vert's 0.
        let [joint_form, rows_per_joint] = form.constants();
        let specialization = match skinning {
            Skinning::Vertex => vec![0, joint_form, rows_per_joint, animation_code(animation)],
            _ => vec![weight_in_position],
        };
        let own_uv_values = [[0], [1]];
        let desc = |name, cull_back, blend, own_uv: bool| GraphicsPipelineDesc {
            name,
            vertex,
            fragment: crate::shaders::MESH_FRAG,
            stride: stride as u32,
            attributes: &attributes,
            bindings,
            fragment_bindings: &MATERIAL_BINDINGS,
            blend,
            specialization: &specialization,
            fragment_specialization: &own_uv_values[own_uv as usize],
            push_bytes: std::mem::size_of::<MeshPush>() as u32,
            instance_input: Some(INSTANCE_LOCATION),
            color_format,
            depth_format: DEPTH_FORMAT,
            samples,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            depth_test: true,
            cull_back,
        };
        // Pipeline i: double-sided = bit 0, blended = bit 1, own texture coordinates = bit 2.
        const NAMES: [&str; 8] = [
            "mesh",
            "mesh, double-sided",
            "mesh, blended",
            "mesh, blended, double-sided",
            "mesh, own uv",
            "mesh, double-sided, own uv",
            "mesh, blended, own uv",
            "mesh, blended, double-sided, own uv",
        ];
        let make = |i: usize| {
            let (double_sided, blend, own_uv) = (i & 1 != 0, i & 2 != 0, i & 4 != 0);
            GraphicsPipeline::new(ctx, &desc(NAMES[i], !double_sided, blend, own_uv))
        };
        let mut pipelines: [Option<GraphicsPipeline>; 8] = Default::default();
        let first = pipelines[0].insert(make(0)?);
        let (set_layout, fragment_set_layout) = (first.set_layout, first.fragment_set_layout);
        let materials = Materials::new(ctx, model, fragment_set_layout)?;
        let own_uv = |m: Option<u32>| materials.own_uv(m);
        let drawn = model.drawn_nodes();
        let palette = PaletteLayout::new(model, &drawn, form);
        let geometry = Geometry::new(ctx, model)?;
        let mut draws = Vec::new();
        let mut skinned_vertices = 0u64;
        for (i, node) in model.nodes.iter().enumerate() {
            let (Some(mesh), true) = (node.mesh, drawn[i]) else {
                continue;
            };
            let palette_base = match node.skin {
                Some(s) => palette.skin_base[s as usize],
                None => palette
                    .rigid
                    .iter()
                    .find(|(n, _)| *n == i)
                    .map(|&(_, e)| e)
                    .expect("rigid node has an entry"),
            };
            for (p, prim) in model.meshes[mesh as usize].primitives.iter().enumerate() {
                let primitive = geometry.primitive(mesh, p);
                let range = &geometry.primitives[primitive];
                if range.index_count == 0 {
                    continue;
                }
                let material = prim.material.map(|m| &model.materials[m as usize]);
                draws.push(Draw {
                    primitive,
                    palette_base,
                    skin: node.skin,
                    material: prim.material,
                    flat_normals: prim.normals_generated,
                    own_uv: own_uv(prim.material),
                    no_uv1: prim.uvs1.is_none(),
                    double_sided: material.is_some_and(|m| m.double_sided),
                    blend: material.is_some_and(|m| m.alpha_mode == AlphaMode::Blend),
                    centre: 0.5 * (prim.min + prim.max),
                    first_out: skinned_vertices as u32,
                    morph_entry: morph_entry(palette.morph_entry(i)),
                    morph_origin: range.morph_origin,
                });
                skinned_vertices += range.vertex_count as u64 * instances.max(1) as u64;
            }
        }
        // Opaque before blended, and single-sided first within each, so the pipeline changes
        // at most seven times per model.
        draws.sort_by_key(|d| (d.blend, d.double_sided, d.own_uv));
        for d in &draws {
            if pipelines[d.pipeline()].is_none() {
                pipelines[d.pipeline()] = Some(make(d.pipeline())?);
            }
        }
        let vertex_set =
            (skinning == Skinning::Vertex).then_some((set_layout, geometry.morph_deltas.raw));
        let vertex_baked = matches!(animation, Animation::VertexBaked { .. });
        let bake = Bake::new(
            ctx,
            model,
            &palette,
            animation,
            vertex_set.filter(|_| vertex_baked),
        )?;
        let palettes = PaletteRing::new(
            ctx,
            palette.len,
            if vertex_baked { 1 } else { instances },
            in_flight,
            vertex_set.filter(|_| !vertex_baked),
            match animation {
                Animation::Baked { .. } => PaletteWriter::Gpu,
                _ => PaletteWriter::Cpu,
            },
        )?;
        let drawn = InstanceList::new(ctx, &model.name, instances, in_flight)?;
        let mix = match (&bake, animation) {
            (Some(bake), Animation::Baked { .. }) => Some(PaletteMix::new(
                ctx,
                &model.name,
                bake,
                &palettes,
                palette.len,
                &drawn,
            )?),
            _ => None,
        };
        let mut compute = match skinning {
            Skinning::Compute => {
                let views: Vec<vk::BufferView> = (0..in_flight).map(|f| palettes.view(f)).collect();
                Some(ComputeSkinning::new(
                    ctx,
                    &model.name,
                    &geometry,
                    &draws,
                    &views,
                    &palette,
                    &drawn,
                )?)
            }
            _ => None,
        };
        if let Some(compute) = &mut compute {
            for f in 0..in_flight {
                compute.set_drawn(f, drawn.list(f))?;
            }
        }
        Ok(Self {
            ctx: ctx.clone(),
            setup,
            bake,
            mix,
            clock: (None, 0.0),
            clips: model.clips.len(),
            pipelines,
            materials,
            geometry,
            draws,
            palette,
            palettes,
            compute,
            drawn,
        })
    }

    /// Makes frame `f` draw only the instances `keep` says yes to (every instance is still
    /// animated, and skinned on the compute path); the GPU must be done with frame `f`.
    /// Returns how many it draws.
    pub fn set_drawn(&mut self, f: usize, keep: impl Fn(u32) -> bool) -> Result<u32, GpuError> {
        let count = self.drawn.set(f, keep)?;
        if let Some(compute) = &mut self.compute {
            compute.set_drawn(f, self.drawn.list(f))?;
        }
        Ok(count)
    }

    /// What the baked modes play from now on: `to`'s clip and time, from which the shaders
    /// work out every instance's (as [`Crowd::clip_time`] does). Exact animation ignores it.
    pub fn set_clock(&mut self, to: ClipTime) {
        self.clock = to;
    }

    /// The clock as the shaders take it: the clip's number in the bake and the time.
    pub(super) fn baked_clock(&self) -> (u32, f32) {
        (clip_code(self.clock.0, self.clips), self.clock.1)
    }

    /// The vertex bake, which the vertex shader reads in place of the palettes.
    fn vertex_bake(&self) -> Option<&Bake> {
        self.bake
            .as_ref()
            .filter(|_| matches!(self.setup.animation, Animation::VertexBaked { .. }))
    }

    /// What the vertex shader reads for frame `f`: the vertex bake, or that frame's palettes.
    pub(super) fn palette_view(&self, f: usize) -> vk::BufferView {
        self.vertex_bake()
            .map_or_else(|| self.palettes.view(f), Bake::view)
    }

    /// The draw calls [`SceneRenderer::draw`] records for `crowd`: one per draw (instanced, or
    /// indirect on the compute path), or one per instance of each draw on a compute path
    /// without indirect draws.
    pub fn draw_calls(&self, crowd: &Crowd) -> u32 {
        let draws = self.draws.len() as u32;
        match (
            &self.compute,
            self.compute.as_ref().and_then(|c| c.indirect(0)),
        ) {
            (Some(_), None) => draws * crowd.count,
            _ => draws,
        }
    }

    /// One line per image of the model that could not be used.
    pub fn warnings(&self) -> &[String] {
        &self.materials.warnings
    }

    /// How long decoding and uploading the model's images took.
    pub fn texture_upload(&self) -> std::time::Duration {
        self.materials.upload
    }

    /// The bytes the animation keeps on the device: every frame in flight's palettes (a
    /// palette bake's mixed ones too), the bake, and the compute path's skinned vertices of
    /// every frame in flight.
    pub fn animation_bytes(&self) -> u64 {
        self.palettes.bytes()
            + self.bake.as_ref().map_or(0, |b| b.bytes)
            + self.compute.as_ref().map_or(0, |c| c.output_bytes())
    }

    /// Records what must run before the pass for frame `f`, each with the barrier that makes
    /// its output visible to what reads it: a palette bake's mixing of every instance the frame
    /// draws into its palettes, then the compute path's skinning of them (with the weights
    /// `heat_map` shows). Nothing for exact animation on the other paths.
    pub fn record_before_pass(
        &self,
        cmd: vk::CommandBuffer,
        f: usize,
        crowd: &Crowd,
        heat_map: Option<HeatMap>,
    ) {
        let drawn = self.drawn.list(f).len() as u32;
        if let Some(mix) = &self.mix {
            mix.record(cmd, f, drawn, self.baked_clock(), crowd.mixed);
        }
        if let Some(compute) = &self.compute {
            compute.record(cmd, f, drawn, heat_map);
        }
    }

    /// Records every instance's draws for frame `f` into a pass begun with
    /// [`super::begin_pass`] (after [`SceneRenderer::record_before_pass`]), with `view` for
    /// camera and light.
    pub fn draw(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        f: usize,
        crowd: &Crowd,
        view: &FrameView,
    ) {
        let vertices = match &self.compute {
            Some(c) => c.output(f).raw,
            None => self.geometry.vertices.raw,
        };
        // No draw asks for a pipeline that was not made.
        let first = self.pipelines[0].as_ref().expect("always made");
        let pipeline = |i: usize| self.pipelines[i].as_ref().unwrap_or(first);
        let inputs = DrawInputs {
            pipelines: std::array::from_fn(pipeline),
            set: self
                .vertex_bake()
                .map_or_else(|| self.palettes.set(f), Bake::set),
            vertices,
            drawn: self.drawn.list(f),
            instances: self.drawn.buffer(f),
            indirect: self
                .compute
                .as_ref()
                .and_then(|c| c.indirect(f))
                .map(|b| b.raw),
        };
        self.record_draws(cmd, extent, &inputs, crowd, view);
    }

    /// The draws of [`SceneRenderer::draw`] with `inputs`: opaque draws first, then blended
    /// ones from the farthest to the nearest.
    pub(super) fn record_draws(
        &self,
        cmd: vk::CommandBuffer,
        extent: vk::Extent2D,
        inputs: &DrawInputs,
        crowd: &Crowd,
        view: &FrameView,
    ) {
        let device = &self.ctx.device;
        let pipelines = inputs.pipelines;
        // What the pipelines' layouts share: sets and push constants bind through the first.
        let layout = pipelines[0].layout;
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: extent.width as f32,
            height: extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: `cmd` is recording inside a pass begun by `begin_pass` (the recording
        // contract in `gpu`'s module comment), and viewport and scissor are the pipelines'
        // dynamic state.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipelines[0].raw);
            device.cmd_set_viewport(cmd, 0, &[viewport]);
            device.cmd_set_scissor(cmd, 0, &[extent.into()]);
        }
        if let Some(set) = inputs.set {
            // SAFETY: `set` was made with set 0's layout of these pipelines.
            unsafe {
                device.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    layout,
                    0,
                    &[set],
                    &[],
                )
            };
        }
        // SAFETY: the vertex, instance-list and index buffers were made with the usages they
        // are bound for; the instance list holds an entry for every instance drawn below.
        unsafe {
            device.cmd_bind_vertex_buffers(cmd, 0, &[inputs.vertices, inputs.instances], &[0, 0]);
            device.cmd_bind_index_buffer(cmd, self.geometry.indices.raw, 0, vk::IndexType::UINT32);
        }
        let opaque = self.draws.iter().take_while(|d| !d.blend).count();
        let mut order: Vec<usize> = (0..self.draws.len()).collect();
        // Each draw's centre placed by its first palette entry (a rigid node's world, a skin's
        // first joint) of instance 0, as last animated.
        let rows = self.palettes.staging();
        let form = self.palette.form;
        let depth = |d: &usize| {
            let draw = &self.draws[*d];
            let placed = rows
                .get(draw.palette_base as usize..draw.palette_base as usize + form.entries())
                .map_or(draw.centre, |joint| {
                    form.transform_point(joint, draw.centre)
                });
            view.view_proj.project_point3(placed).z
        };
        order[opaque..].sort_by(|a, b| depth(b).total_cmp(&depth(a)));
        let drawn = inputs.drawn.len() as u32;
        if drawn == 0 {
            return;
        }
        let (clip, clock) = self.baked_clock();
        let baked = match self.vertex_bake() {
            Some(_) => baked_flags(clip, crowd.mixed),
            None => 0,
        };
        let mut bound = 0;
        for d in order {
            let draw = &self.draws[d];
            let which = draw.pipeline();
            if which != bound {
                bound = which;
                // SAFETY: the pipelines share one layout, so the sets and push constants bound
                // stay valid across the switch.
                unsafe {
                    device.cmd_bind_pipeline(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        pipelines[which].raw,
                    )
                };
            }
            let range = &self.geometry.primitives[draw.primitive];
            let flags = if draw.flat_normals { FLAT_NORMALS } else { 0 }
                | if view.plain { PLAIN } else { 0 }
                | if draw.no_uv1 { NO_TEXCOORD_1 } else { 0 }
                | baked;
            let push = MeshPush {
                view_proj: view.view_proj.to_cols_array(),
                camera: view.camera.extend(clock).to_array(),
                light_direction: view.light_direction.extend(0.3).to_array(),
                palette_base: draw.palette_base,
                weight_joint: weight_joint(draw.skin, view.heat_map),
                flags,
                instance_joints: self.palette.len as u32,
                grid_columns: crowd.columns,
                grid_spacing: crowd.spacing,
                morph_entry: draw.morph_entry,
                morph_origin: draw.morph_origin,
            };
            // SAFETY: the material's set was made with set 1's layout of these pipelines, and
            // `push` is the `Push` block both stages declare, within the layout's push range.
            unsafe {
                device.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    layout,
                    1,
                    &[self.materials.set(draw.material)],
                    &[],
                );
                device.cmd_push_constants(
                    cmd,
                    layout,
                    vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                    0,
                    bytemuck::bytes_of(&push),
                );
            }
            match (self.setup.skinning, inputs.indirect) {
                // Each instance's skinned copy sits at its own vertex offset.
                (Skinning::Compute, Some(commands)) => {
                    let stride = std::mem::size_of::<IndirectDraw>();
                    // SAFETY: `commands` holds `drawn` commands per draw, in draw order, each
                    // within the index and skinned vertex buffers (`ComputeSkinning::set_drawn`);
                    // the device has multiDrawIndirect and drawIndirectFirstInstance
                    // (`ComputeSkinning::new` makes the commands only then), and the stride is
                    // the command's size.
                    unsafe {
                        device.cmd_draw_indexed_indirect(
                            cmd,
                            commands,
                            (d * drawn as usize * stride) as u64,
                            drawn,
                            stride as u32,
                        )
                    };
                }
                (Skinning::Compute, None) => {
                    for (k, &i) in (0u32..).zip(inputs.drawn) {
                        let first = draw.first_out + i * range.vertex_count;
                        // SAFETY: instance i's skinned copy of the range lies inside the bound
                        // vertex buffer, the indices inside the index buffer, and entry k of the
                        // instance list (which names i) inside its buffer.
                        unsafe {
                            device.cmd_draw_indexed(
                                cmd,
                                range.index_count,
                                1,
                                range.first_index,
                                first as i32,
                                k,
                            )
                        };
                    }
                }
                // SAFETY: the range's indices lie inside the index buffer and name vertices of
                // its primitive inside the bound vertex buffer.
                _ => unsafe {
                    device.cmd_draw_indexed(
                        cmd,
                        range.index_count,
                        drawn,
                        range.first_index,
                        range.first_vertex as i32,
                        0,
                    )
                },
            }
        }
    }
}

impl Drop for SceneRenderer {
    fn drop(&mut self) {
        // Frames that draw this model are submitted by their targets; see "GPU lifetimes" in
        // `crate::gpu`.
        // A lost device runs nothing more, so its error needs no handling here.
        let _ = self.ctx.wait_idle("waiting for frames before teardown");
    }
}
