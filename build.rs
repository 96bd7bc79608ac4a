//! Compiles every GLSL shader in `shaders/` (`.vert`, `.frag`, `.comp`) to SPIR-V in `$OUT_DIR`,
//! resolving `#include "file"` against `shaders/`. A shader error fails the build with
//! shaderc's `file:line` message.

use std::path::{Path, PathBuf};

fn main() {
    let shaders = Path::new("shaders");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed=shaders");

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failed = false;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(shaders)
        .expect("shaders/ folder")
        .map(|e| e.expect("shaders/ entry").path())
        .collect();
    entries.sort();
    for path in entries {
        println!("cargo:rerun-if-changed={}", path.display());
        let kind = match path.extension().and_then(|e| e.to_str()) {
            Some("vert") => shaderc::ShaderKind::Vertex,
            Some("frag") => shaderc::ShaderKind::Fragment,
            Some("comp") => shaderc::ShaderKind::Compute,
            _ => continue,
        };
        let source = std::fs::read_to_string(&path).expect("readable shader");
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        options.set_target_env(
            shaderc::TargetEnv::Vulkan,
            shaderc::EnvVersion::Vulkan1_3 as u32,
        );
        options.set_optimization_level(shaderc::OptimizationLevel::Performance);
        options.set_generate_debug_info();
        options.set_include_callback(|name, _, _, _| {
            let included = shaders.join(name);
            std::fs::read_to_string(&included)
                .map(|content| shaderc::ResolvedInclude {
                    resolved_name: included.display().to_string(),
                    content,
                })
                .map_err(|e| format!("{}: {e}", included.display()))
        });
        let name = path.display().to_string();
        match compiler.compile_into_spirv(&source, kind, &name, "main", Some(&options)) {
            Ok(artifact) => {
                let file = path.file_name().expect("file name").to_string_lossy();
                std::fs::write(out.join(format!("{file}.spv")), artifact.as_binary_u8())
                    .expect("writable OUT_DIR");
            }
            Err(e) => {
                eprintln!("{e}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
