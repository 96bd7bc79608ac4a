//! Compute pipelines over storage buffers, and a one-shot dispatch that waits for the result.

use super::{Buffer, Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

/// A compute pipeline whose bindings 0..n are storage buffers, with a push-constant block.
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
        bindings: u32,
        push_bytes: u32,
    ) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let words = crate::shaders::words(spirv).ok_or_else(|| GpuError::Vulkan {
            what: format!("{name}: the shader is not SPIR-V"),
            result: vk::Result::ERROR_INVALID_SHADER_NV,
        })?;
        let module = unsafe {
            device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
        }
        .check(format!("creating shader module {name}"))?;
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = (0..bindings)
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let mut pipeline = Self {
            ctx: ctx.clone(),
            name: name.into(),
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
            bindings,
        };
        // Whatever is created below is destroyed by `pipeline`'s Drop if a later step fails.
        let result = (|| {
            pipeline.set_layout = unsafe {
                device.create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                    None,
                )
            }
            .check(format!("creating the descriptor set layout of {name}"))?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .size(push_bytes)];
            let set_layouts = [pipeline.set_layout];
            let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if push_bytes > 0 {
                info = info.push_constant_ranges(&ranges);
            }
            pipeline.layout = unsafe { device.create_pipeline_layout(&info, None) }
                .check(format!("creating the layout of {name}"))?;
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            let info = vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(pipeline.layout);
            pipeline.pipeline = unsafe {
                device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
            }
            .map_err(|(_, r)| r)
            .check(format!("creating compute pipeline {name}"))?[0];
            Ok(())
        })();
        unsafe { device.destroy_shader_module(module, None) };
        result.map(|()| pipeline)
    }

    /// Runs `groups` workgroups over `buffers` (bound in order) and waits until the results
    /// are visible to the host.
    pub fn run_once(&self, buffers: &[&Buffer], push: &[u8], groups: u32) -> Result<(), GpuError> {
        assert_eq!(
            buffers.len() as u32,
            self.bindings,
            "{}: one buffer per binding",
            self.name
        );
        Dispatch::new(&self.ctx)?.run(self, buffers, push, groups)
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        unsafe {
            device.destroy_pipeline(self.pipeline, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// Transient objects of one submission: command pool and buffer, descriptor pool, fence.
pub struct Dispatch {
    ctx: Arc<Context>,
    command_pool: vk::CommandPool,
    descriptor_pool: vk::DescriptorPool,
    fence: vk::Fence,
}

impl Dispatch {
    pub fn new(ctx: &Arc<Context>) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let mut d = Self {
            ctx: ctx.clone(),
            command_pool: vk::CommandPool::null(),
            descriptor_pool: vk::DescriptorPool::null(),
            fence: vk::Fence::null(),
        };
        d.command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family),
                None,
            )
        }
        .check("creating a command pool")?;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(16)];
        d.descriptor_pool = unsafe {
            device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(1)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .check("creating a descriptor pool")?;
        d.fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }
            .check("creating a fence")?;
        Ok(d)
    }

    fn run(
        self,
        pipeline: &ComputePipeline,
        buffers: &[&Buffer],
        push: &[u8],
        groups: u32,
    ) -> Result<(), GpuError> {
        let device = &self.ctx.device;
        let name = &pipeline.name;
        let layouts = [pipeline.set_layout];
        let set = unsafe {
            device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.descriptor_pool)
                    .set_layouts(&layouts),
            )
        }
        .check(format!("allocating the descriptor set of {name}"))?[0];
        let infos: Vec<[vk::DescriptorBufferInfo; 1]> = buffers
            .iter()
            .map(|b| {
                [vk::DescriptorBufferInfo::default()
                    .buffer(b.raw)
                    .range(vk::WHOLE_SIZE)]
            })
            .collect();
        let writes: Vec<vk::WriteDescriptorSet> = infos
            .iter()
            .enumerate()
            .map(|(i, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(i as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(info)
            })
            .collect();
        unsafe { device.update_descriptor_sets(&writes, &[]) };
        let cmd = unsafe {
            device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(self.command_pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )
        }
        .check("allocating a command buffer")?[0];
        unsafe {
            device
                .begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .check("beginning a command buffer")?;
            // Host writes before the dispatch are made visible by the submission itself.
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline.pipeline);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                pipeline.layout,
                0,
                &[set],
                &[],
            );
            if !push.is_empty() {
                device.cmd_push_constants(
                    cmd,
                    pipeline.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
            device.cmd_dispatch(cmd, groups, 1, 1);
            let to_host = [vk::MemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                .dst_access_mask(vk::AccessFlags2::HOST_READ)];
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().memory_barriers(&to_host),
            );
            device
                .end_command_buffer(cmd)
                .check("ending a command buffer")?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
            device
                .queue_submit2(self.ctx.queue, &submit, self.fence)
                .check(format!("submitting {name}"))?;
            device
                .wait_for_fences(&[self.fence], true, u64::MAX)
                .check(format!("waiting for {name}"))?;
        }
        Ok(())
    }
}

impl Drop for Dispatch {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        unsafe {
            device.destroy_fence(self.fence, None);
            device.destroy_descriptor_pool(self.descriptor_pool, None);
            device.destroy_command_pool(self.command_pool, None);
        }
    }
}
