//! Shader modules and graphics pipelines for dynamic rendering.

use super::{Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

/// A shader module from SPIR-V bytes; the caller destroys it once pipelines are built.
pub(crate) fn shader_module(
    ctx: &Context,
    name: &str,
    spirv: &[u8],
) -> Result<vk::ShaderModule, GpuError> {
    let words = crate::shaders::words(spirv).ok_or_else(|| GpuError::Vulkan {
        what: format!("{name}: the shader is not SPIR-V"),
        result: vk::Result::ERROR_INITIALIZATION_FAILED,
    })?;
    // SAFETY: `words` is whole 32-bit words starting with the SPIR-V magic number
    // (`shaders::words` checks), compiled by shaderc for Vulkan 1.3.
    unsafe {
        ctx.device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
    }
    .check(format!("creating shader module {name}"))
}

/// A descriptor set layout of one descriptor of each of `kinds` at bindings 0, 1, … for `stage`.
pub(crate) fn set_layout(
    ctx: &Context,
    name: &str,
    kinds: &[vk::DescriptorType],
    stage: vk::ShaderStageFlags,
) -> Result<vk::DescriptorSetLayout, GpuError> {
    let bindings: Vec<vk::DescriptorSetLayoutBinding> = (0u32..)
        .zip(kinds)
        .map(|(b, &kind)| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(kind)
                .descriptor_count(1)
                .stage_flags(stage)
        })
        .collect();
    // SAFETY: bindings are numbered 0, 1, … without repeats, one descriptor each.
    unsafe {
        ctx.device.create_descriptor_set_layout(
            &vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings),
            None,
        )
    }
    .check(format!("creating a descriptor set layout of {name}"))
}

#[derive(Clone, Copy, Debug)]
pub struct VertexAttribute {
    pub location: u32,
    pub format: vk::Format,
    pub offset: u32,
}

/// One interleaved vertex buffer (and optionally a per-instance `u32`), descriptors of `bindings`' types at bindings 0.. of set 0 for the vertex
/// stage, push constants for both stages, viewport and scissor set per frame.
pub struct GraphicsPipelineDesc<'a> {
    pub name: &'a str,
    pub vertex: &'a [u8],
    pub fragment: &'a [u8],
    pub stride: u32,
    pub attributes: &'a [VertexAttribute],
    pub bindings: &'a [vk::DescriptorType],
    /// Descriptors of set 1, for the fragment stage (a material's), when not empty.
    pub fragment_bindings: &'a [vk::DescriptorType],
    /// Blend by source alpha over what is drawn, testing depth without writing it.
    pub blend: bool,
    /// Values of the vertex shader's specialization constants 0, 1, … (32-bit each).
    pub specialization: &'a [u32],
    /// Values of the fragment shader's specialization constants 0, 1, … (32-bit each).
    pub fragment_specialization: &'a [u32],
    pub push_bytes: u32,
    /// The location of a `uint` the vertex shader reads once per instance from the buffer at
    /// vertex binding 1 (tightly packed `u32`s), if it has one.
    pub instance_input: Option<u32>,
    pub color_format: vk::Format,
    pub depth_format: vk::Format,
    /// Samples per pixel of the attachments it draws into.
    pub samples: vk::SampleCountFlags,
    pub topology: vk::PrimitiveTopology,
    /// Test and write depth; overlays drawn through the scene turn this off.
    pub depth_test: bool,
    /// Skip back faces (single-sided materials).
    pub cull_back: bool,
}

pub struct GraphicsPipeline {
    ctx: Arc<Context>,
    pub set_layout: vk::DescriptorSetLayout,
    /// Set 1's layout; null without fragment bindings.
    pub fragment_set_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub raw: vk::Pipeline,
}

impl GraphicsPipeline {
    pub fn new(ctx: &Arc<Context>, desc: &GraphicsPipelineDesc) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let name = desc.name;
        let mut me = Self {
            ctx: ctx.clone(),
            set_layout: vk::DescriptorSetLayout::null(),
            fragment_set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            raw: vk::Pipeline::null(),
        };
        me.set_layout = set_layout(ctx, name, desc.bindings, vk::ShaderStageFlags::VERTEX)?;
        let mut set_layouts = vec![me.set_layout];
        if !desc.fragment_bindings.is_empty() {
            me.fragment_set_layout = set_layout(
                ctx,
                name,
                desc.fragment_bindings,
                vk::ShaderStageFlags::FRAGMENT,
            )?;
            set_layouts.push(me.fragment_set_layout);
        }
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(desc.push_bytes)];
        // SAFETY: set layouts of this device, and one push range for both stages whose size
        // callers keep within maxPushConstantsSize (at most 128 bytes here).
        me.layout = unsafe {
            device.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&set_layouts)
                    .push_constant_ranges(&ranges),
                None,
            )
        }
        .check(format!("creating the layout of {name}"))?;

        let vertex = shader_module(ctx, &format!("{name} vertex shader"), desc.vertex)?;
        let fragment = match shader_module(ctx, &format!("{name} fragment shader"), desc.fragment) {
            Ok(f) => f,
            Err(e) => {
                // SAFETY: no pipeline was made from `vertex`.
                unsafe { device.destroy_shader_module(vertex, None) };
                return Err(e);
            }
        };
        let entries = |values: &[u32]| -> Vec<vk::SpecializationMapEntry> {
            (0u32..)
                .zip(values)
                .map(|(id, _)| {
                    vk::SpecializationMapEntry::default()
                        .constant_id(id)
                        .offset(4 * id)
                        .size(4)
                })
                .collect()
        };
        let (vertex_entries, fragment_entries) = (
            entries(desc.specialization),
            entries(desc.fragment_specialization),
        );
        let specialization = vk::SpecializationInfo::default()
            .map_entries(&vertex_entries)
            .data(bytemuck::cast_slice(desc.specialization));
        let fragment_specialization = vk::SpecializationInfo::default()
            .map_entries(&fragment_entries)
            .data(bytemuck::cast_slice(desc.fragment_specialization));
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vertex)
                .name(c"main")
                .specialization_info(&specialization),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fragment)
                .name(c"main")
                .specialization_info(&fragment_specialization),
        ];
        let mut binding = vec![vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(desc.stride)
            .input_rate(vk::VertexInputRate::VERTEX)];
        let mut attributes: Vec<vk::VertexInputAttributeDescription> = desc
            .attributes
            .iter()
            .map(|a| {
                vk::VertexInputAttributeDescription::default()
                    .location(a.location)
                    .binding(0)
                    .format(a.format)
                    .offset(a.offset)
            })
            .collect();
        if let Some(location) = desc.instance_input {
            binding.push(
                vk::VertexInputBindingDescription::default()
                    .binding(1)
                    .stride(4)
                    .input_rate(vk::VertexInputRate::INSTANCE),
            );
            attributes.push(
                vk::VertexInputAttributeDescription::default()
                    .location(location)
                    .binding(1)
                    .format(vk::Format::R32_UINT)
                    .offset(0),
            );
        }
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&binding)
            .vertex_attribute_descriptions(&attributes);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(desc.topology);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(if desc.cull_back {
                vk::CullModeFlags::BACK
            } else {
                vk::CullModeFlags::NONE
            })
            // glTF's front faces are counter-clockwise; the projection's y flip (Vulkan's
            // y-down clip space) keeps them so in Vulkan's sense.
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample =
            vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(desc.samples);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_test)
            .depth_write_enable(desc.depth_test && !desc.blend)
            .depth_compare_op(vk::CompareOp::LESS);
        let blend_attachments = [vk::PipelineColorBlendAttachmentState::default()
            .color_write_mask(vk::ColorComponentFlags::RGBA)
            .blend_enable(desc.blend)
            .src_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
            .dst_color_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .color_blend_op(vk::BlendOp::ADD)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
            .alpha_blend_op(vk::BlendOp::ADD)];
        let blend =
            vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let color_formats = [desc.color_format];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&color_formats)
            .depth_attachment_format(desc.depth_format);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(me.layout)
            .push_next(&mut rendering);
        // SAFETY: every state the dynamic-rendering pipeline needs is given (viewport and
        // scissor are dynamic, counted here), the attribute formats and specialization
        // constants match what the shaders declare, and `rendering` names the attachments'
        // formats as VK_KHR_dynamic_rendering requires.
        let result =
            unsafe { device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) };
        // SAFETY: shader modules may be destroyed once the pipelines made from them exist.
        unsafe {
            device.destroy_shader_module(vertex, None);
            device.destroy_shader_module(fragment, None);
        }
        me.raw = result
            .map_err(|(_, r)| r)
            .check(format!("creating graphics pipeline {name}"))?[0];
        Ok(me)
    }
}

impl Drop for GraphicsPipeline {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        // SAFETY: the GPU is done with the pipeline (the lifetime rule in `gpu`'s module
        // comment); handles not made yet are null, which destroying ignores.
        unsafe {
            device.destroy_pipeline(self.raw, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
            device.destroy_descriptor_set_layout(self.fragment_set_layout, None);
        }
    }
}
