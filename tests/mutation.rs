//! A deterministic mutation sweep: thousands of corrupted copies of the sample models, each
//! imported and, when it loads, posed and skinned. Every one must give a result or an error,
//! never a panic. `MARROW_MUTATIONS` (per model, default 600) and `MARROW_MUTATION_SEED` widen
//! the sweep: `MARROW_MUTATIONS=100000 cargo test --release --test mutation`.

use marrow::evaluate::cpu_pose;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// xorshift64*: reproducible without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Numbers worth planting: boundaries, huge counts, NaN and infinity bit patterns.
const INTERESTING: &[u32] = &[
    0,
    1,
    2,
    3,
    4,
    0x7f,
    0xff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x7fc0_0000,
    0x7f80_0000,
    0xff80_0000,
];

fn mutate(rng: &mut Rng, original: &[u8]) -> Vec<u8> {
    let mut bytes = original.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(bytes.len());
        match rng.below(6) {
            0 => bytes[at] ^= 1 << rng.below(8),
            1 => bytes[at] = rng.next() as u8,
            2 => {
                let v = INTERESTING[rng.below(INTERESTING.len())].to_le_bytes();
                let end = (at + 4).min(bytes.len());
                bytes[at..end].copy_from_slice(&v[..end - at]);
            }
            3 => bytes.truncate(at),
            4 => {
                // Rewrite a JSON digit, the likeliest way to change a count, index or offset.
                if let Some(p) = bytes[at..].iter().position(u8::is_ascii_digit) {
                    bytes[at + p] = b"0123456789"[rng.below(10)];
                }
            }
            _ => {
                let len = rng.below(64).min(bytes.len() - at);
                let chunk = bytes[at..at + len].to_vec();
                let to = rng.below(bytes.len());
                bytes.splice(to..to, chunk);
            }
        }
        if bytes.is_empty() {
            break;
        }
    }
    bytes
}

#[test]
fn mutated_models_never_panic() {
    let models = [
        "assets/Fox.glb",
        "tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb",
        "tests/assets/RiggedSimple/glTF-Binary/RiggedSimple.glb",
        "tests/assets/SimpleSkin/glTF-Embedded/SimpleSkin.gltf",
        "tests/assets/InterpolationTest/glTF-Binary/InterpolationTest.glb",
        "tests/assets/BoxAnimated/glTF-Embedded/BoxAnimated.gltf",
        "tests/assets/AnimatedTriangle/glTF-Embedded/AnimatedTriangle.gltf",
        "tests/assets/RiggedSimple/COLLADA/riggedSimple.dae",
        "tests/assets/LibraryAnimationClips/COLLADA/library_animation_clips.dae",
        "tests/assets/ManyInfluences.gltf",
        "tests/assets/SimpleMorph/glTF/SimpleMorph.gltf",
        "tests/assets/MorphSparse.gltf",
        "tests/assets/MorphSkin.gltf",
        "tests/assets/Unlit.gltf",
        "tests/assets/CandyWrapper.gltf",
        "tests/assets/Quantized.gltf",
        "tests/assets/CesiumMan/glTF-Packed/CesiumMan_Meshopt.glb",
        "tests/assets/CesiumMan/glTF-Packed/CesiumMan_MeshoptKHR.glb",
        "tests/assets/BoxAnimated/glTF-Packed/BoxAnimated_Meshopt.glb",
        "tests/assets/SimpleMorph/glTF-Packed/SimpleMorph_Meshopt.glb",
        "tests/assets/RiggedSimple/FBX/RiggedSimple.fbx",
        "tests/assets/RiggedSimple/FBX/RiggedSimple_ascii.fbx",
        "tests/assets/SimpleMorph/FBX/SimpleMorph_ascii.fbx",
        "tests/assets/MorphSkin.fbx",
        "tests/assets/TextureTransform.gltf",
    ];
    let per_model = std::env::var("MARROW_MUTATIONS")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(600);
    let seed = std::env::var("MARROW_MUTATION_SEED")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0x9E37_79B9_7F4A_7C15);
    let mut rng = Rng(seed);
    let (mut loaded, mut refused) = (0, 0);
    let (mut fbx_loaded, mut fbx_refused) = (0, 0);
    for name in models {
        let fbx = name.ends_with(".fbx");
        let original = std::fs::read(name).unwrap();
        for i in 0..per_model {
            let bytes = mutate(&mut rng, &original);
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                match marrow::import::from_bytes("mutant", &bytes, None) {
                    Ok(model) => {
                        let clip = (!model.clips.is_empty()).then_some(0);
                        let duration = clip.map_or(0.0, |c| model.clips[c].duration());
                        for t in [-1.0, 0.0, duration * 0.5, duration, duration + 1.0] {
                            cpu_pose(&model, clip, t);
                        }
                        true
                    }
                    Err(e) => {
                        let line = e.to_string();
                        assert!(
                            line.starts_with("mutant: ") && !line.contains('\n'),
                            "{line}"
                        );
                        false
                    }
                }
            }));
            match outcome {
                Ok(true) if fbx => fbx_loaded += 1,
                Ok(false) if fbx => fbx_refused += 1,
                Ok(true) => loaded += 1,
                Ok(false) => refused += 1,
                Err(_) => {
                    let path = std::env::temp_dir()
                        .join(format!("marrow-mutant-{i}-{}", name.replace('/', "_")));
                    std::fs::write(&path, &bytes).unwrap();
                    panic!(
                        "{name} mutation {i} panicked; input saved to {}",
                        path.display()
                    );
                }
            }
        }
    }
    println!("{loaded} mutants loaded and posed, {refused} refused (FBX: {fbx_loaded} and {fbx_refused})");
    assert!(loaded > 0 && refused > 0 && fbx_loaded > 0 && fbx_refused > 0);
}
