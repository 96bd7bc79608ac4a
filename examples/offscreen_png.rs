//! Renders one frame of a model offscreen through the library and writes it to a PNG file.
//!
//!   cargo run --release --example offscreen_png [-- MODEL [TIME [OUT.png]]]
//!
//! Without arguments it draws the bundled `assets/Fox.glb` at 0.5 s of its first clip into
//! `fox.png`. Any Vulkan 1.3 device works, Mesa's lavapipe included.

use marrow::capture::{Capture, CaptureJob, CaptureModel, FrameSink, Viewpoint};
use marrow::gpu::{Context, ContextOptions};
use marrow::output::{write_png, OutputError};
use marrow::render::{SkinSetup, Skinning};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// Keeps the one frame the capture draws.
#[derive(Default)]
struct OneFrame(Option<((u32, u32), Vec<u8>)>);

impl FrameSink for OneFrame {
    fn frame(&mut self, _index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.0 = Some((size, rgba));
    }

    fn failed(&self) -> bool {
        false
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let model_path = args.next().map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/Fox.glb"),
        PathBuf::from,
    );
    let time: f32 = args.next().map_or(Ok(0.5), |a| a.parse())?;
    let out = PathBuf::from(args.next().unwrap_or_else(|| "fox.png".into()));

    let model = marrow::import::load(&model_path)?;
    let clip = (!model.clips.is_empty()).then_some(0);
    let ctx = Context::new(&ContextOptions::from_env(None))?;
    let job = CaptureJob {
        models: vec![CaptureModel {
            model,
            placement: None,
            clip,
        }],
        instances: 1,
        mixed_clips: false,
        setup: SkinSetup::new(Skinning::Vertex),
        camera: Viewpoint::default(),
        times: vec![time],
        looped: false,
        size: (640, 480),
        msaa: None,
        background: [0.1, 0.1, 0.12, 1.0],
        plain: false,
        cull: true,
        annotations: None,
    };
    let capture = Capture::new(&ctx, job, |warnings| {
        for w in warnings {
            eprintln!("warning: {w}");
        }
    })?;
    let mut frame = OneFrame::default();
    capture.run(&mut frame, &AtomicBool::new(false), |_| {})?;
    let (size, rgba) = frame.0.ok_or("the capture drew no frame")?;
    write_png(&out, size, &rgba)?;
    println!("{}: {}x{} at {time} s", out.display(), size.0, size.1);
    Ok(())
}
