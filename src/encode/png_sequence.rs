//! A PNG sequence: frame i as `frame_{i:04}.png` in a folder, each file whole or not at all.

use super::worker::Frame as Encode;
use crate::capture::FrameSink;
use crate::output::{prepare_folder, write_png, OutputError};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};

/// Frame i as `frame_{i:04}.png` in a folder (`frame_0000.png`, `frame_0001.png`, …), each
/// file whole or not at all, encoded on worker threads so that drawing never waits for
/// compression.
pub struct PngSequence {
    sender: Option<mpsc::SyncSender<Encode>>,
    workers: Vec<std::thread::JoinHandle<()>>,
    error: Arc<Mutex<Option<OutputError>>>,
}

impl PngSequence {
    /// Makes sure `dir` exists and takes files, then starts the encoders.
    pub fn new(dir: &Path) -> Result<Self, OutputError> {
        prepare_folder(dir)?;
        let threads = std::thread::available_parallelism()
            .map_or(2, |n| n.get())
            .clamp(1, 4);
        let (sender, receiver) = mpsc::sync_channel::<Encode>(threads * 2);
        let receiver = Arc::new(Mutex::new(receiver));
        let error = Arc::new(Mutex::new(None));
        let workers = (0..threads)
            .map(|_| {
                let receiver = receiver.clone();
                let error = error.clone();
                let dir = dir.to_path_buf();
                std::thread::spawn(move || loop {
                    let job = receiver.lock().unwrap_or_else(|p| p.into_inner()).recv();
                    let Ok(Encode { index, size, rgba }) = job else {
                        break;
                    };
                    if let Err(e) = write_png(&Self::file(&dir, index), size, &rgba) {
                        error
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(e);
                    }
                })
            })
            .collect();
        Ok(Self {
            sender: Some(sender),
            workers,
            error,
        })
    }

    /// The file frame `index` goes to in `dir`.
    pub fn file(dir: &Path, index: usize) -> PathBuf {
        dir.join(format!("frame_{index:04}.png"))
    }

    /// Closes the queue and waits for the workers to write what is in it.
    fn join(&mut self) {
        self.sender = None;
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

impl FrameSink for PngSequence {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        if let Some(s) = &self.sender {
            let _ = s.send(Encode { index, size, rgba });
        }
    }

    fn failed(&self) -> bool {
        self.error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_some()
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        self.join();
        match self.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Drop for PngSequence {
    fn drop(&mut self) {
        self.join();
    }
}
