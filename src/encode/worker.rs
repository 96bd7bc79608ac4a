//! One background thread that stores frames in order, fed through a short queue, so that the
//! capture draws the next frame while this one is encoded.

use crate::output::OutputError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;

/// A frame on its way to a worker.
pub(super) struct Frame {
    pub index: usize,
    pub size: (u32, u32),
    pub rgba: Vec<u8>,
}

/// Frames queued for one thread, which owns the encoder `T` and hands it back when the queue
/// closes, so that the sink decides whether to finish the file or throw it away.
pub(super) struct Worker<T> {
    sender: Option<mpsc::SyncSender<Frame>>,
    thread: Option<JoinHandle<Result<T, OutputError>>>,
    failed: Arc<AtomicBool>,
}

/// Frames that may wait for the worker: enough to cover a slow frame, few enough to bound
/// memory (a 4K RGBA frame is 33 MB).
const QUEUE: usize = 3;

impl<T: Send + 'static> Worker<T> {
    /// Starts the thread: `store` takes each frame into `state`; the first error ends the
    /// thread and makes [`Worker::failed`] true.
    pub fn spawn(
        name: &str,
        mut state: T,
        mut store: impl FnMut(&mut T, Frame) -> Result<(), OutputError> + Send + 'static,
    ) -> Self {
        let (sender, receiver) = mpsc::sync_channel::<Frame>(QUEUE);
        let failed = Arc::new(AtomicBool::new(false));
        let flag = failed.clone();
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                for frame in receiver {
                    if let Err(e) = store(&mut state, frame) {
                        flag.store(true, Ordering::Relaxed);
                        return Err(e);
                    }
                }
                Ok(state)
            })
            .expect("a thread for the encoder");
        Self {
            sender: Some(sender),
            thread: Some(thread),
            failed,
        }
    }

    /// Queues a frame, waiting while the queue is full; dropped when the worker has failed.
    pub fn send(&self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        if let Some(s) = &self.sender {
            let _ = s.send(Frame { index, size, rgba });
        }
    }

    /// Whether storing a frame has failed.
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }

    /// Closes the queue, waits for the frames in it and returns the encoder, or the first
    /// error; `None` when it was already joined.
    pub fn join(&mut self) -> Option<Result<T, OutputError>> {
        self.sender = None;
        let thread = self.thread.take()?;
        Some(
            thread
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p)),
        )
    }
}

impl<T> Drop for Worker<T> {
    fn drop(&mut self) {
        self.sender = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
