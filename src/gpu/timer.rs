//! GPU timestamps: a query pool holding a few marks per frame in flight, read back in
//! nanoseconds once that frame's fence has been waited on.

use super::{Check, Context, GpuError};
use ash::vk;
use std::sync::Arc;

pub struct GpuTimer {
    ctx: Arc<Context>,
    pool: vk::QueryPool,
    marks: u32,
    period_ns: f64,
    valid_mask: u64,
    /// Whether slot i's marks were written by a submitted frame.
    written: Vec<std::cell::Cell<bool>>,
}

impl GpuTimer {
    /// `marks` timestamps for each of `slots` frames; `None` when the queue cannot time.
    pub fn new(ctx: &Arc<Context>, slots: usize, marks: u32) -> Result<Option<Self>, GpuError> {
        // SAFETY: `ctx.physical` was enumerated from `ctx.instance`.
        let families = unsafe {
            ctx.instance
                .get_physical_device_queue_family_properties(ctx.physical)
        };
        let bits = families
            .get(ctx.queue_family as usize)
            .map_or(0, |f| f.timestamp_valid_bits);
        if bits == 0 || ctx.limits.timestamp_period <= 0.0 {
            return Ok(None);
        }
        // SAFETY: a timestamp pool of at least one query needs no pipeline statistics flags.
        let pool = unsafe {
            ctx.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(slots as u32 * marks),
                None,
            )
        }
        .check("creating the timestamp query pool")?;
        Ok(Some(Self {
            ctx: ctx.clone(),
            pool,
            marks,
            period_ns: ctx.limits.timestamp_period as f64,
            valid_mask: if bits >= 64 {
                u64::MAX
            } else {
                (1u64 << bits) - 1
            },
            written: vec![std::cell::Cell::new(false); slots],
        }))
    }

    /// Resets `slot`'s marks; record before any [`GpuTimer::mark`] of the frame, outside a pass.
    pub fn reset(&self, cmd: vk::CommandBuffer, slot: usize) {
        // SAFETY: `cmd` is recording outside a pass (the recording contract in `gpu`'s module
        // comment), and the queries reset are `slot`'s, inside the pool.
        unsafe {
            self.ctx.device.cmd_reset_query_pool(
                cmd,
                self.pool,
                slot as u32 * self.marks,
                self.marks,
            )
        };
        self.written[slot].set(true);
    }

    /// Records mark `k` of `slot`: the time at which every command before it has finished.
    pub fn mark(&self, cmd: vk::CommandBuffer, slot: usize, k: u32) {
        debug_assert!(k < self.marks);
        // SAFETY: `cmd` is recording (the recording contract in `gpu`'s module comment), the
        // query is inside the pool and was reset earlier in the same frame (`reset`), and the
        // queue supports timestamps (checked in `new`).
        unsafe {
            self.ctx.device.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                self.pool,
                slot as u32 * self.marks + k,
            )
        };
    }

    /// Nanoseconds from mark 0 to each mark of `slot`'s last frame, whose fence must have been
    /// waited on; `None` if it recorded no marks.
    pub fn read(&self, slot: usize) -> Result<Option<Vec<f64>>, GpuError> {
        if !self.written[slot].get() {
            return Ok(None);
        }
        let mut ticks = vec![0u64; self.marks as usize];
        // SAFETY: the queries are inside the pool, callers read a slot only once the fence of
        // the frame that wrote it was waited on (so WAIT returns), and `ticks` holds one u64
        // per query, as TYPE_64 asks.
        unsafe {
            self.ctx.device.get_query_pool_results(
                self.pool,
                slot as u32 * self.marks,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .check("reading timestamps")?;
        let start = ticks[0] & self.valid_mask;
        Ok(Some(
            ticks
                .iter()
                .map(|&t| {
                    ((t & self.valid_mask).wrapping_sub(start) & self.valid_mask) as f64
                        * self.period_ns
                })
                .collect(),
        ))
    }
}

impl Drop for GpuTimer {
    fn drop(&mut self) {
        // Frames that write the queries are submitted by their targets; see "GPU lifetimes"
        // above. A lost device runs nothing more, so its error needs no handling here.
        let _ = self.ctx.wait_idle("waiting for frames before teardown");
        // SAFETY: the device is idle, so no command buffer that writes the pool is pending
        // (vkDestroyQueryPool: all submitted commands that refer to it must have completed).
        unsafe { self.ctx.device.destroy_query_pool(self.pool, None) };
    }
}
