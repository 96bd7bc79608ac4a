//! Command submission: a one-shot helper for uploads and readbacks, and the per-frame
//! command buffers and fences of frames in flight.

use super::{Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

/// A command pool with `count` primary command buffers and one signalled fence each, for
/// frames in flight: frame `i` waits on `fences[i]` before reusing `buffers[i]`.
pub struct FrameCommands {
    ctx: Arc<Context>,
    pool: vk::CommandPool,
    pub buffers: Vec<vk::CommandBuffer>,
    pub fences: Vec<vk::Fence>,
    /// Whether fence i waits for a submission that was made (a failed one never signals it).
    pending: Vec<std::cell::Cell<bool>>,
}

impl FrameCommands {
    pub fn new(ctx: &Arc<Context>, count: u32) -> Result<Self, GpuError> {
        let device = &ctx.device;
        let pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(ctx.queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .check("creating a command pool")?;
        let mut me = Self {
            ctx: ctx.clone(),
            pool,
            buffers: Vec::new(),
            fences: Vec::new(),
            pending: vec![std::cell::Cell::new(false); count as usize],
        };
        me.buffers = unsafe {
            device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(count),
            )
        }
        .check("allocating command buffers")?;
        for _ in 0..count {
            let fence = unsafe {
                device.create_fence(
                    &vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED),
                    None,
                )
            }
            .check("creating a fence")?;
            me.fences.push(fence);
        }
        Ok(me)
    }

    /// Waits until frame `i`'s previous submission has finished.
    pub fn wait(&self, i: usize) -> Result<(), GpuError> {
        if !self.pending[i].get() {
            return Ok(());
        }
        unsafe {
            self.ctx
                .device
                .wait_for_fences(&[self.fences[i]], true, u64::MAX)
        }
        .check("waiting for a frame")
    }

    /// Resets frame `i`'s fence and command buffer and begins recording into it.
    pub fn begin(&self, i: usize) -> Result<vk::CommandBuffer, GpuError> {
        let device = &self.ctx.device;
        let cmd = self.buffers[i];
        unsafe {
            device
                .reset_fences(&[self.fences[i]])
                .check("resetting a frame fence")?;
            // Unsignalled until a submission succeeds: never waited on before then.
            self.pending[i].set(false);
            device
                .reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .check("resetting a command buffer")?;
            device
                .begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .check("beginning a command buffer")?;
        }
        Ok(cmd)
    }

    /// Ends frame `i`'s recording and submits it, signalling its fence when done.
    pub fn submit(&self, i: usize) -> Result<(), GpuError> {
        self.submit_waiting(i, &[], &[])
    }

    /// Like [`FrameCommands::submit`], waiting for `waits` (each before colour output) and
    /// signalling `signals` when done.
    pub fn submit_waiting(
        &self,
        i: usize,
        waits: &[vk::Semaphore],
        signals: &[vk::Semaphore],
    ) -> Result<(), GpuError> {
        let device = &self.ctx.device;
        let cmd = self.buffers[i];
        let waits: Vec<vk::SemaphoreSubmitInfo> = waits
            .iter()
            .map(|&s| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(s)
                    .stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
            })
            .collect();
        let signals: Vec<vk::SemaphoreSubmitInfo> = signals
            .iter()
            .map(|&s| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(s)
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            })
            .collect();
        unsafe {
            device
                .end_command_buffer(cmd)
                .check("ending a command buffer")?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let submit = [vk::SubmitInfo2::default()
                .command_buffer_infos(&cmds)
                .wait_semaphore_infos(&waits)
                .signal_semaphore_infos(&signals)];
            self.ctx
                .submit(&submit, self.fences[i])
                .check("submitting a frame")?;
        }
        self.pending[i].set(true);
        Ok(())
    }
}

impl Drop for FrameCommands {
    fn drop(&mut self) {
        let device = &self.ctx.device;
        unsafe {
            let pending: Vec<vk::Fence> = self
                .fences
                .iter()
                .zip(&self.pending)
                .filter(|(_, p)| p.get())
                .map(|(&f, _)| f)
                .collect();
            if !pending.is_empty() {
                let _ = device.wait_for_fences(&pending, true, u64::MAX);
            }
            for &f in &self.fences {
                device.destroy_fence(f, None);
            }
            device.destroy_command_pool(self.pool, None);
        }
    }
}

/// Records commands with `record`, submits them and waits for them to finish.
pub fn submit_once(
    ctx: &Arc<Context>,
    record: impl FnOnce(vk::CommandBuffer),
) -> Result<(), GpuError> {
    let frame = FrameCommands::new(ctx, 1)?;
    let cmd = frame.begin(0)?;
    record(cmd);
    frame.submit(0)?;
    frame.wait(0)
}
