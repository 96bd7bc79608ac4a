//! Compares the GIF palettes on one capture: a palette per frame against one global palette,
//! by file size, encoding time and how close the decoded frames come to the drawn ones (PSNR
//! over the pixels the model covers). The figures are in docs/PERFORMANCE.md, "GIF palettes".
//!
//!   cargo run --release --example gif_palettes [-- MODEL [FRAMES [WxH]]]
//!
//! Without arguments: 24 frames of CesiumMan at 512×512, 30 frames per second.

use marrow::capture::{Capture, CaptureJob, CaptureModel, FrameSink, Viewpoint};
use marrow::encode::{Gif, GifPalette};
use marrow::gpu::{Context, ContextOptions};
use marrow::output::OutputError;
use marrow::render::{SkinSetup, Skinning};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Keeps every frame the capture draws.
#[derive(Default)]
struct Frames(Vec<((u32, u32), Vec<u8>)>);

impl FrameSink for Frames {
    fn frame(&mut self, _index: usize, size: (u32, u32), rgba: Vec<u8>) {
        self.0.push((size, rgba));
    }

    fn failed(&self) -> bool {
        false
    }

    fn finish(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
}

/// The frames of the GIF at `path`, as RGBA.
fn decode_gif(path: &Path) -> Result<Vec<Vec<u8>>, Box<dyn std::error::Error>> {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(path)?)?;
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame()? {
        frames.push(frame.buffer.to_vec());
    }
    Ok(frames)
}

/// Peak signal-to-noise ratio in dB over the pixels of `drawn` unlike its top-left pixel (the
/// background), RGB only.
fn psnr_on_model(drawn: &[u8], decoded: &[u8]) -> f64 {
    let background = &drawn[..4];
    let (mut squared, mut count) = (0.0, 0usize);
    for (p, q) in drawn.chunks_exact(4).zip(decoded.chunks_exact(4)) {
        if p != background {
            for c in 0..3 {
                squared += (p[c] as f64 - q[c] as f64).powi(2);
            }
            count += 3;
        }
    }
    10.0 * (255.0f64.powi(2) / (squared / count.max(1) as f64).max(1e-12)).log10()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let model_path = args.next().map_or_else(
        || {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb")
        },
        PathBuf::from,
    );
    let frames: usize = args.next().map_or(Ok(24), |a| a.parse())?;
    let size = match args.next() {
        Some(s) => {
            let (w, h) = s.split_once('x').ok_or("size as WxH")?;
            (w.parse()?, h.parse()?)
        }
        None => (512, 512),
    };
    let fps = 30.0;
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
        msaa: None,
        annotations: None,
        times: (0..frames).map(|i| i as f32 / fps).collect(),
        looped: true,
        size,
        background: [0.03, 0.03, 0.04, 1.0],
        plain: false,
        cull: true,
    };
    let capture = Capture::new(&ctx, job, |_| {})?;
    let mut drawn = Frames::default();
    capture.run(&mut drawn, &AtomicBool::new(false), |_| {})?;

    let folder = std::env::temp_dir().join(format!("marrow-gif-palettes-{}", std::process::id()));
    std::fs::create_dir_all(&folder)?;
    println!(
        "{frames} frames of {}, {}x{}",
        model_path.display(),
        size.0,
        size.1
    );
    println!("palette     bytes  encoding ms/frame  PSNR on the model (mean, worst)");
    for (name, palette) in [
        ("per frame", GifPalette::PerFrame),
        ("global", GifPalette::Global),
    ] {
        let path = folder.join(format!("{}.gif", name.replace(' ', "_")));
        let started = Instant::now();
        let mut gif = Gif::new(&path, fps, false, palette)?;
        for (i, (size, rgba)) in drawn.0.iter().enumerate() {
            gif.frame(i, *size, rgba.clone());
        }
        gif.finish()?;
        let ms = started.elapsed().as_secs_f64() * 1000.0 / frames as f64;
        let decoded = decode_gif(&path)?;
        let psnr: Vec<f64> = drawn
            .0
            .iter()
            .zip(&decoded)
            .map(|((_, d), g)| psnr_on_model(d, g))
            .collect();
        let mean = psnr.iter().sum::<f64>() / psnr.len() as f64;
        let worst = psnr.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "{name:<9} {:>8}  {ms:>17.1}  {mean:.2} dB, {worst:.2} dB",
            std::fs::metadata(&path)?.len()
        );
    }
    std::fs::remove_dir_all(&folder)?;
    Ok(())
}
