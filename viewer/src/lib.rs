//! aaubot-viewer: the scene renderers of AAU-BOT1 (wgpu with the default `wgpu` feature; WebGL2
//! through glow with the `glow` feature, for the page's WebGL2 build: [`gl_renderer`]). The wgpu one draws a [`aaubot_core::scene::Scene`]
//! into any texture view: a window surface, an egui paint callback or an offscreen texture
//! ([`offscreen::Offscreen`], used by `aaubot render` and the frame tests, with no window and no
//! display), and the egui app with its 3-D view ([`app::App`]; as an eframe app for the desktop
//! window and the page with the `eframe` feature), and the gait lab ([`lab`]: the gait report,
//! C3D, the report's figures) that the CLI and the page share. No platform code lives here.

pub mod app;
pub mod camera;
pub mod draw_list;
#[cfg(feature = "eframe")]
pub mod eframe_app;
pub mod fonts;
#[cfg(feature = "glow")]
#[allow(unsafe_code)] // glow's calls are unsafe: the module keeps them to valid GL objects.
pub mod gl_renderer;
pub mod lab;
#[cfg(feature = "wgpu")]
pub mod offscreen;
#[cfg(feature = "wgpu")]
pub mod renderer;
pub mod tuning;
#[cfg(feature = "wgpu")]
pub mod viewport;

pub use camera::{CameraPreset, CameraView, OrbitCamera};
pub use draw_list::Layers;
#[cfg(feature = "wgpu")]
pub use offscreen::{Offscreen, RenderError};
#[cfg(feature = "wgpu")]
pub use renderer::SceneRenderer;
#[cfg(feature = "wgpu")]
pub use viewport::Viewport3d;
