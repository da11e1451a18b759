//! Every WGSL file in `shaders/` parses, validates with no optional capability (what WebGPU and
//! the WebGL2 downlevel limits allow), and translates to SPIR-V (Vulkan, lavapipe) and to
//! GLSL ES 3.00 for WebGL2, for each of its entry points. Also checks what the renderer relies
//! on: the shared `Camera` uniform, no storage buffers (WebGL2 has none), at most 16 vertex
//! attributes.

use naga::back::{glsl, spv};
use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::path::PathBuf;

fn shader_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shaders"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .collect();
    files.sort();
    files
}

fn module_of(path: &PathBuf) -> (naga::Module, naga::valid::ModuleInfo) {
    let src = std::fs::read_to_string(path).unwrap();
    let module = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
    (module, info)
}

#[test]
fn the_renderer_has_its_four_shaders() {
    let names: Vec<String> = shader_files()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["grid.wgsl", "lines.wgsl", "scene.wgsl", "shadow.wgsl"]
    );
}

#[test]
fn every_shader_validates_and_translates_for_vulkan_and_webgl2() {
    for path in shader_files() {
        let (module, info) = module_of(&path);
        assert!(
            !module.entry_points.is_empty(),
            "{}: no entry point",
            path.display()
        );
        let words = spv::write_vec(&module, &info, &spv::Options::default(), None)
            .unwrap_or_else(|e| panic!("{}: SPIR-V: {e}", path.display()));
        assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
        for ep in &module.entry_points {
            let options = glsl::Options {
                version: glsl::Version::Embedded {
                    version: 300,
                    is_webgl: true,
                },
                ..Default::default()
            };
            let pipeline = glsl::PipelineOptions {
                shader_stage: ep.stage,
                entry_point: ep.name.clone(),
                multiview: None,
            };
            let mut out = String::new();
            let mut writer = glsl::Writer::new(
                &mut out,
                &module,
                &info,
                &options,
                &pipeline,
                naga::proc::BoundsCheckPolicies::default(),
            )
            .unwrap_or_else(|e| panic!("{} {}: GLSL ES: {e}", path.display(), ep.name));
            writer
                .write()
                .unwrap_or_else(|e| panic!("{} {}: GLSL ES: {e}", path.display(), ep.name));
            assert!(
                out.starts_with("#version 300 es"),
                "{}",
                &out[..40.min(out.len())]
            );
        }
    }
}

#[test]
fn shaders_stay_within_webgl2_limits_and_share_the_camera() {
    for path in shader_files() {
        let (module, _) = module_of(&path);
        for (_, g) in module.global_variables.iter() {
            assert!(
                !matches!(g.space, naga::AddressSpace::Storage { .. }),
                "{}: storage buffer {:?} (WebGL2 has none)",
                path.display(),
                g.name
            );
        }
        for ep in &module.entry_points {
            if ep.stage == naga::ShaderStage::Vertex {
                let attributes = ep.function.arguments.iter().map(|a| match &a.binding {
                    Some(naga::Binding::Location { .. }) => 1,
                    None => match &module.types[a.ty].inner {
                        naga::TypeInner::Struct { members, .. } => members
                            .iter()
                            .filter(|m| matches!(m.binding, Some(naga::Binding::Location { .. })))
                            .count(),
                        _ => 0,
                    },
                    _ => 0,
                });
                let n: usize = attributes.sum();
                assert!(n <= 16, "{}: {n} vertex attributes", path.display());
            }
        }
        // The camera uniform: same members, same size, group 0 binding 0, in every file.
        let (handle, camera) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Camera"))
            .unwrap_or_else(|| panic!("{}: no Camera", path.display()));
        let naga::TypeInner::Struct { members, span } = &camera.inner else {
            panic!("Camera is not a struct");
        };
        let names: Vec<_> = members.iter().map(|m| m.name.clone().unwrap()).collect();
        assert_eq!(
            names,
            ["view_proj", "eye", "light_dir"],
            "{}",
            path.display()
        );
        assert_eq!(*span, 96, "{}", path.display());
        let bound = module.global_variables.iter().any(|(_, g)| {
            g.ty == handle
                && g.binding
                    .as_ref()
                    .is_some_and(|b| b.group == 0 && b.binding == 0)
        });
        assert!(bound, "{}: Camera not at group 0 binding 0", path.display());
    }
}
