//! The capture library with a sink of its own: every frame reaches the sink once, in index
//! order, whole and at the job's size; a capture stopped before its first frame delivers none,
//! is abandoned rather than finished, and still tears down cleanly.

mod common;
use common::*;
use marrow::capture::{Capture, CaptureJob, CaptureModel, FrameSink, Progress, Viewpoint};
use marrow::output::OutputError;
use marrow::render::{SkinSetup, Skinning};
use std::sync::atomic::AtomicBool;

/// The frames taken, and the calls that ended the capture (finish or abandon).
#[derive(Default)]
struct Frames(Vec<(usize, (u32, u32), Vec<u8>)>, Vec<&'static str>);

impl FrameSink for Frames {
    fn frame(&mut self, index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.0.push((index, size, rgba));
    }

    fn failed(&self) -> bool {
        false
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        self.1.push("finish");
        Ok(())
    }

    fn abandon(&mut self) -> Result<(), OutputError> {
        self.1.push("abandon");
        Ok(())
    }
}

fn fox_job(times: Vec<f32>) -> CaptureJob {
    let model = marrow::import::load(std::path::Path::new(FOX)).unwrap();
    CaptureJob {
        models: vec![CaptureModel {
            model,
            placement: None,
            clip: Some(0),
        }],
        instances: 1,
        mixed_clips: false,
        setup: SkinSetup::new(Skinning::Vertex),
        camera: Viewpoint::default(),
        times,
        looped: true,
        size: (64, 48),
        msaa: None,
        background: [0.0, 0.0, 0.0, 1.0],
        plain: false,
        cull: true,
        annotations: None,
    }
}

#[test]
fn a_stopped_capture_delivers_nothing_and_tears_down_cleanly() {
    let ctx = validated_context();
    let capture = Capture::new(
        &ctx,
        fox_job(vec![0.0, 0.1, 0.2]),
        |w| assert!(w.is_empty()),
    )
    .unwrap();
    let mut sink = Frames::default();
    let stop = AtomicBool::new(true);
    let mut events = Vec::new();
    let delivered = capture.run(&mut sink, &stop, |p| events.push(p)).unwrap();
    assert_eq!(delivered, 0);
    assert!(sink.0.is_empty());
    assert_eq!(sink.1, ["abandon"]);
    assert_eq!(events, [Progress::Delivered]);
}

#[test]
fn every_frame_reaches_the_sink_once_in_order() {
    let ctx = validated_context();
    let times: Vec<f32> = (0..5).map(|i| i as f32 * 0.2).collect();
    let capture = Capture::new(&ctx, fox_job(times), |w| assert!(w.is_empty())).unwrap();
    assert_eq!(capture.frames(), 5);
    let mut sink = Frames::default();
    let mut events = Vec::new();
    let delivered = capture
        .run(&mut sink, &AtomicBool::new(false), |p| events.push(p))
        .unwrap();
    assert_eq!(delivered, 5);
    assert_eq!(sink.1, ["finish"]);
    let indices: Vec<usize> = sink.0.iter().map(|(i, _, _)| *i).collect();
    assert_eq!(indices, [0, 1, 2, 3, 4]);
    assert!(sink
        .0
        .iter()
        .all(|(_, size, rgba)| *size == (64, 48) && rgba.len() == 64 * 48 * 4));
    assert_ne!(sink.0[0].2, sink.0[2].2, "the fox moves between frames");
    let drawn: Vec<Progress> = (1..=5).map(Progress::Drawn).collect();
    assert_eq!(events[..5], drawn[..]);
    assert_eq!(events[5..], [Progress::Delivered]);
}
