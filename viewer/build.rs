//! With the `glow` feature: the WebGL2 renderer's GLSL ES 3.00, translated from the WGSL in
//! `shaders/` by naga at build time (on the build machine), so the page's WebGL2 build draws
//! with the same shaders as the wgpu renderer and carries no shader translator.
//! `viewer::gl_renderer` includes `OUT_DIR/<file>.<stage>.glsl`.

fn main() {
    #[cfg(feature = "glow")]
    glsl::write_all();
}

#[cfg(feature = "glow")]
mod glsl {
    use naga::back::glsl;
    use naga::valid::{Capabilities, ValidationFlags, Validator};
    use std::path::PathBuf;

    /// The shaders the WebGL2 renderer draws with (all four of `shaders/`).
    const FILES: [&str; 4] = ["scene", "shadow", "grid", "lines"];

    pub fn write_all() {
        let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../shaders");
        let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
        for name in FILES {
            let path = root.join(format!("{name}.wgsl"));
            println!("cargo:rerun-if-changed={}", path.display());
            let src = std::fs::read_to_string(&path).unwrap();
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
            let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
            for ep in &module.entry_points {
                let stage = match ep.stage {
                    naga::ShaderStage::Vertex => "vs",
                    naga::ShaderStage::Fragment => "fs",
                    other => panic!("{name}: unexpected stage {other:?}"),
                };
                // WebGL's clip space: z from -w to w, and y flipped as wgpu's GL backend does
                // (the renderer flips the picture back when it draws it on the page).
                let options = glsl::Options {
                    version: glsl::Version::Embedded {
                        version: 300,
                        is_webgl: true,
                    },
                    writer_flags: glsl::WriterFlags::ADJUST_COORDINATE_SPACE,
                    ..Default::default()
                };
                let pipeline = glsl::PipelineOptions {
                    shader_stage: ep.stage,
                    entry_point: ep.name.clone(),
                    multiview: None,
                };
                let mut text = String::new();
                glsl::Writer::new(
                    &mut text,
                    &module,
                    &info,
                    &options,
                    &pipeline,
                    naga::proc::BoundsCheckPolicies::default(),
                )
                .and_then(|mut w| w.write().map(|_| ()))
                .unwrap_or_else(|e| panic!("{name} {stage}: GLSL ES: {e}"));
                std::fs::write(out.join(format!("{name}.{stage}.glsl")), text).unwrap();
            }
        }
    }
}
