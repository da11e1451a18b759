//! aaubot-viewer: the wgpu scene renderer of AAU-BOT1. It draws a [`aaubot_core::scene::Scene`]
//! into any texture view: a window surface, an egui paint callback or an offscreen texture
//! ([`offscreen::Offscreen`], used by `aaubot render` and the frame tests, with no window and no
//! display), and the egui app with its 3-D view ([`app::App`]; as an eframe app for the desktop
//! window and the page with the `eframe` feature), and the gait lab ([`lab`]: the gait report,
//! C3D, the report's figures) that the CLI and the page share. No platform code lives here.

pub mod app;
pub mod camera;
#[cfg(feature = "eframe")]
pub mod eframe_app;
pub mod fonts;
pub mod lab;
pub mod offscreen;
pub mod renderer;
pub mod tuning;
pub mod viewport;

pub use camera::{CameraPreset, CameraView, OrbitCamera};
pub use offscreen::{Offscreen, RenderError};
pub use renderer::{Layers, SceneRenderer};
pub use viewport::Viewport3d;
