//! Compute pipelines over storage buffers, and a one-shot dispatch that waits for the result.

use super::commands::submit_once;
use super::pipeline::{set_layout, shader_module};
use super::{memory_barrier, Buffer, Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

/// A compute pipeline whose bindings 0..n are descriptors of the given types, with a
/// push-constant block.
pub struct ComputePipeline {
    ctx: Arc<Context>,
    name: String,
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipeline: vk::Pipeline,
    bindings: u32,
}

impl ComputePipeline {
    pub fn new(
        ctx: &Arc<Context>,
        name: &str,
        spirv: &[u8],
        bindings: &[vk::DescriptorType],
        push_bytes: u32,
    ) -> Result<Self, GpuError> {
        Self::specialized(ctx, name, spirv, bindings, push_bytes, &[])
    }

    /// [`ComputePipeline::new`] with the shader's specialization constants 0, 1, … set to
    /// `specialization` (32-bit each).
    pub fn specialized(
        ctx: &Arc<Context>,
        name: &str,
        spirv: &[u8],
        bindings: &[vk::DescriptorType],
        push_bytes: u32,
        specialization: &[u32],
    ) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let module = shader_module(ctx, name, spirv)?;
        let mut pipeline = Self {
            ctx: ctx.clone(),
            name: name.into(),
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            bindings: bindings.len() as u32,
        };
        // Whatever is created below is destroyed by `pipeline`'s Drop if a later step fails.
        let result = (|| {
            pipeline.set_layout = set_layout(ctx, name, bindings, vk::ShaderStageFlags::COMPUTE)?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .size(push_bytes)];
            let set_layouts = [pipeline.set_layout];
            let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if push_bytes > 0 {
                info = info.push_constant_ranges(&ranges);
            }
            // SAFETY: one set layout of this device, and a push range of non-zero size only.
            pipeline.layout = unsafe { device.create_pipeline_layout(&info, None) }
                .check(format!("creating the layout of {name}"))?;
            let entries: Vec<vk::SpecializationMapEntry> = (0u32..)
                .zip(specialization)
                .map(|(id, _)| {
                    vk::SpecializationMapEntry::default()
                        .constant_id(id)
                        .offset(4 * id)
                        .size(4)
                })
                .collect();
            let constants = vk::SpecializationInfo::default()
                .map_entries(&entries)
                .data(bytemuck::cast_slice(specialization));
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main")
                .specialization_info(&constants);
            let info = vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(pipeline.layout);
            // SAFETY: `module` is a compute shader with entry point `main` whose bindings and
            // push block fit `pipeline.layout` and whose specialization constants are 32-bit,
            // as the shaders in shaders/ are written.
            pipeline.pipeline = unsafe {
                device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
            }
            .map_err(|(_, r)| r)
            .check(format!("creating compute pipeline {name}"))?[0];
            Ok(())
        })();
        // SAFETY: a shader module may be destroyed once the pipelines made from it exist.
        unsafe { device.destroy_shader_module(module, None) };
        result.map(|()| pipeline)
    }

    /// The layout of the set that [`ComputePipeline::record`] binds.
    pub fn set_layout(&self) -> vk::DescriptorSetLayout {
        self.set_layout
    }

    /// Records a dispatch of `groups` workgroups over `set` (made with
    /// [`ComputePipeline::set_layout`]) with push constants `push`.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        push: &[u8],
        groups: [u32; 3],
    ) {
        let device = &self.ctx.device;
        // SAFETY: `cmd` is recording outside a pass (the recording contract in `gpu`'s module
        // comment), and `set` was made with this pipeline's set layout.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipeline);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout,
                0,
                &[set],
                &[],
            );
        }
        if !push.is_empty() {
            // SAFETY: callers pass the bytes of the shader's push block, which the layout's
            // push range was sized for.
            unsafe {
                device.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::COMPUTE, 0, push)
            };
        }
        // SAFETY: the pipeline and its set are bound, and callers keep `groups` within
        // maxComputeWorkGroupCount (`run_once` below, `render`'s compute skinning when it is
        // made and by slicing instances).
        unsafe { device.cmd_dispatch(cmd, groups[0], groups[1], groups[2]) };
    }

    /// Runs `groups` workgroups over `buffers` (bound in order) and waits until the results
    /// are visible to the host.
    pub fn run_once(&self, buffers: &[&Buffer], push: &[u8], groups: u32) -> Result<(), GpuError> {
        let most = self.ctx.limits.max_compute_work_group_count[0];
        if groups > most {
            return Err(GpuError::Unsupported(format!(
                "{}: {groups} workgroups is more than this device dispatches at once ({most})",
                self.name
            )));
        }
        assert_eq!(
            buffers.len() as u32,
            self.bindings,
            "{}: one buffer per binding",
            self.name
        );
        let pool = DescriptorPool::new(&self.ctx, 1, self.bindings)?;
        let bindings: Vec<Binding> = buffers.iter().map(|&b| Binding::Storage(b)).collect();
        let set = pool.set(self.set_layout, &bindings)?;
        submit_once(&self.ctx, |cmd| {
            // Host writes before the submission are visible to it without a barrier.
            self.record(cmd, set, push, [groups, 1, 1]);
            memory_barrier(
                &self.ctx,
                cmd,
                (
                    vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
                (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
            );
        })
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        // SAFETY: the GPU is done with the pipeline (the lifetime rule in `gpu`'s module
        // comment); handles not made yet are null, which destroying ignores.
        unsafe {
            device.destroy_pipeline(self.pipeline, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// A descriptor pool for sets of storage buffers or of uniform texel buffers.
pub struct DescriptorPool {
    ctx: Arc<Context>,
    pool: vk::DescriptorPool,
}

impl DescriptorPool {
    pub fn new(ctx: &Arc<Context>, sets: u32, buffers_per_set: u32) -> Result<Self, GpuError> {
        let size = |ty| {
            vk::DescriptorPoolSize::default()
                .ty(ty)
                .descriptor_count(sets * buffers_per_set)
        };
        let sizes = [
            size(vk::DescriptorType::STORAGE_BUFFER),
            size(vk::DescriptorType::UNIFORM_TEXEL_BUFFER),
            size(vk::DescriptorType::STORAGE_TEXEL_BUFFER),
            size(vk::DescriptorType::UNIFORM_BUFFER),
            size(vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
        ];
        // SAFETY: callers ask for at least one set of at least one descriptor, so maxSets and
        // every descriptorCount are non-zero, as VkDescriptorPoolCreateInfo requires.
        let pool = unsafe {
            ctx.device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(sets)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .check("creating a descriptor pool")?;
        Ok(Self {
            ctx: ctx.clone(),
            pool,
        })
    }

    /// A set of `layout` with `bindings` at bindings 0, 1, …
    pub fn set(
        &self,
        layout: vk::DescriptorSetLayout,
        bindings: &[Binding],
    ) -> Result<vk::DescriptorSet, GpuError> {
        let layouts = [layout];
        // SAFETY: `layout` is a set layout of this device, and callers size the pool for the
        // sets they allocate; running out is an error result, not undefined behaviour.
        let set = unsafe {
            self.ctx.device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.pool)
                    .set_layouts(&layouts),
            )
        }
        .check("allocating a descriptor set")?[0];
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Storage(buffer) => [vk::DescriptorBufferInfo::default()
                    .buffer(buffer.raw)
                    .range(vk::WHOLE_SIZE)],
                Binding::Uniform(buffer, offset, range) => [vk::DescriptorBufferInfo::default()
                    .buffer(buffer.raw)
                    .offset(*offset)
                    .range(*range)],
                _ => [vk::DescriptorBufferInfo::default()],
            })
            .collect();
        let images: Vec<[vk::DescriptorImageInfo; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Texture(view, sampler) => [vk::DescriptorImageInfo::default()
                    .image_view(*view)
                    .sampler(*sampler)
                    .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)],
                _ => [vk::DescriptorImageInfo::default()],
            })
            .collect();
        let writes: Vec<vk::WriteDescriptorSet> = (0u32..)
            .zip(bindings.iter().zip(infos.iter().zip(&images)))
            .map(|(i, (binding, (info, image)))| {
                let write = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(i);
                match binding {
                    Binding::Storage(_) => write
                        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                        .buffer_info(info),
                    Binding::Texels(view) => write
                        .descriptor_type(vk::DescriptorType::UNIFORM_TEXEL_BUFFER)
                        .texel_buffer_view(std::slice::from_ref(view)),
                    Binding::StorageTexels(view) => write
                        .descriptor_type(vk::DescriptorType::STORAGE_TEXEL_BUFFER)
                        .texel_buffer_view(std::slice::from_ref(view)),
                    Binding::Uniform(..) => write
                        .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                        .buffer_info(info),
                    Binding::Texture(..) => write
                        .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                        .image_info(image),
                }
            })
            .collect();
        // SAFETY: the set is not bound by any command buffer yet, and each write's type is the
        // one its binding has in `layout` (callers pass bindings in the layout's order).
        unsafe { self.ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(set)
    }
}

/// One binding of a descriptor set.
pub enum Binding<'a> {
    Storage(&'a Buffer),
    /// A uniform texel buffer's view.
    Texels(vk::BufferView),
    /// A storage texel buffer's view.
    StorageTexels(vk::BufferView),
    /// `range` bytes of a uniform buffer from `offset`.
    Uniform(&'a Buffer, u64, u64),
    /// An image view in the shader-read layout, sampled by a sampler.
    Texture(vk::ImageView, vk::Sampler),
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        // SAFETY: the GPU is done with the pool's sets (the lifetime rule in `gpu`'s module
        // comment); destroying the pool frees them.
        unsafe { self.ctx.device.destroy_descriptor_pool(self.pool, None) };
    }
}
