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
        // SAFETY: `ctx.queue_family` is the family the device was created with a queue of.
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
        // SAFETY: `pool` is a command pool of this device, used by this thread only.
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
            // SAFETY: a plain fence, created signalled so the first wait returns at once.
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
        // SAFETY: the fence belongs to this device, and a successful submission will signal it
        // (`pending`), so the wait ends.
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
        // SAFETY: callers wait for frame `i` first (`wait`), so neither its fence nor its
        // command buffer belongs to pending work, as resetting requires.
        unsafe { device.reset_fences(&[self.fences[i]]) }.check("resetting a frame fence")?;
        // Unsignalled until a submission succeeds: never waited on before then.
        self.pending[i].set(false);
        // SAFETY: as above; the pool was made with RESET_COMMAND_BUFFER, which resetting one
        // buffer requires.
        unsafe { device.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()) }
            .check("resetting a command buffer")?;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the buffer was just reset, so it is in the initial state beginning requires.
        unsafe { device.begin_command_buffer(cmd, &begin) }.check("beginning a command buffer")?;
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
        // SAFETY: `cmd` was begun by `begin(i)` and is recording, outside any pass (recording
        // functions end what they begin).
        unsafe { device.end_command_buffer(cmd) }.check("ending a command buffer")?;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default()
            .command_buffer_infos(&cmds)
            .wait_semaphore_infos(&waits)
            .signal_semaphore_infos(&signals)];
        self.ctx
            .submit(&submit, self.fences[i])
            .check("submitting a frame")?;
        self.pending[i].set(true);
        Ok(())
    }

    /// Waits until every frame's previous submission has finished.
    pub fn wait_all(&self) -> Result<(), GpuError> {
        let pending: Vec<vk::Fence> = self
            .fences
            .iter()
            .zip(&self.pending)
            .filter(|(_, p)| p.get())
            .map(|(&f, _)| f)
            .collect();
        if pending.is_empty() {
            return Ok(());
        }
        // SAFETY: the fences belong to this device, and successful submissions will signal
        // them, so the wait ends.
        unsafe { self.ctx.device.wait_for_fences(&pending, true, u64::MAX) }
            .check("waiting for the frames in flight")
    }
}

impl Drop for FrameCommands {
    fn drop(&mut self) {
        // A lost device runs nothing more: destroying is then safe too.
        let _ = self.wait_all();
        let device = &self.ctx.device;
        // SAFETY: no submitted frame is still pending (waited above), so no fence is in use by
        // a queue and no command buffer of the pool is pending, as destroying them requires.
        unsafe {
            for &f in &self.fences {
                device.destroy_fence(f, None);
            }
            device.destroy_command_pool(self.pool, None);
        }
    }
}

/// A bare command pool, for a library that allocates, submits and frees its own command
/// buffers from it (the panel renderer's texture uploads); destroyed once the device is idle.
pub struct CommandPool {
    ctx: Arc<Context>,
    pub raw: vk::CommandPool,
}

impl CommandPool {
    pub fn new(ctx: &Arc<Context>) -> Result<Self, GpuError> {
        // SAFETY: `ctx.queue_family` is the family the device was created with a queue of.
        let raw = unsafe {
            ctx.device.create_command_pool(
                &vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family),
                None,
            )
        }
        .check("creating a command pool")?;
        Ok(Self {
            ctx: ctx.clone(),
            raw,
        })
    }
}

impl Drop for CommandPool {
    fn drop(&mut self) {
        // A lost device runs nothing more: destroying is then safe too.
        let _ = self
            .ctx
            .wait_idle("waiting before destroying a command pool");
        // SAFETY: the device is idle, so no command buffer allocated from the pool is pending
        // (vkDestroyCommandPool), and the pool is destroyed once.
        unsafe { self.ctx.device.destroy_command_pool(self.raw, None) };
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
