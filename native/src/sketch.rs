//! `aaubot scene`: the render-ready scene (core::scene) of a state as JSON, and a CPU wireframe
//! sketch of it (side, front and top orthographic views) as a PNG. It is an inspection tool for
//! the scene data and needs no GPU; the shaded pictures come from the wgpu renderer.

use crate::plot::{Canvas, Rgb, colors};
use crate::report::v3;
use aaubot_core::DVec3;
use aaubot_core::scene::{MarkerKind, SUPPORT_RGB, Scene};
use serde_json::{Value, json};

fn rgb8(c: [f32; 3]) -> Rgb {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// The scene as JSON (every field of [`Scene`], SI units, world frame).
pub fn scene_json(scene: &Scene) -> Value {
    let links: Vec<Value> = scene
        .links
        .iter()
        .map(|b| {
            json!({
                "link": b.link + 1,
                "part": format!("{:?}", b.part).to_lowercase(),
                "center_m": v3(b.center_m),
                "rotation_cols": [v3(b.rotation.x_axis), v3(b.rotation.y_axis), v3(b.rotation.z_axis)],
                "half_extent_m": v3(b.half_extent_m),
            })
        })
        .collect();
    let markers: serde_json::Map<String, Value> = scene
        .markers
        .iter()
        .map(|m| (m.kind.label().to_lowercase(), v3(m.position_m)))
        .collect();
    json!({
        "time_s": scene.time_s,
        "ground_z_m": scene.ground_z_m,
        "pelvis_m": v3(scene.pelvis_m),
        "links": links,
        "bones": scene.bones.iter().map(|s| json!([v3(s.from_m), v3(s.to_m)])).collect::<Vec<_>>(),
        "footprints": scene.footprints.iter().map(|f| json!({
            "foot": format!("{:?}", f.foot).to_lowercase(),
            "outline_m": f.outline_m.iter().map(|p| v3(*p)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "support_polygon_m": scene.support_polygon_m.iter().map(|p| v3(*p)).collect::<Vec<_>>(),
        "markers": markers,
        "contact_forces": scene.contact_forces.iter().map(|a| json!({
            "origin_m": v3(a.origin_m), "force_n": v3(a.force_n),
        })).collect::<Vec<_>>(),
    })
}

/// An orthographic view: which world axes go right and up on the page.
#[derive(Clone, Copy)]
struct View {
    title: &'static str,
    right: usize,
    up: usize,
}

const VIEWS: [View; 3] = [
    View {
        title: "side (x right, z up)",
        right: 0,
        up: 2,
    },
    View {
        title: "front (y right, z up)",
        right: 1,
        up: 2,
    },
    View {
        title: "top (x right, y up)",
        right: 0,
        up: 1,
    },
];

/// Three views of `scene` side by side, `panel` pixels square each.
pub fn sketch(scene: &Scene, panel: usize, caption: &str) -> Canvas {
    let mut c = Canvas::new(3 * panel, panel + 30);
    let (lo, hi) = scene.bounds();
    let mid = (lo + hi) * 0.5;
    let span = (hi - lo).max_element().max(0.5) * 1.15;
    for (i, view) in VIEWS.iter().enumerate() {
        let x0 = (i * panel) as f64;
        let scale = panel as f64 / span;
        let to_px = |p: DVec3| {
            let r = p[view.right] - mid[view.right];
            let u = p[view.up] - mid[view.up];
            (
                x0 + panel as f64 * 0.5 + r * scale,
                30.0 + panel as f64 * 0.5 - u * scale,
            )
        };
        c.text(x0 + 8.0, 8.0, view.title, colors::BLACK, 1);
        // Ground line in the elevations.
        if view.up == 2 {
            let (_, gy) = to_px(DVec3::new(0.0, 0.0, scene.ground_z_m));
            c.line(x0, gy, x0 + panel as f64, gy, colors::GREY, 1.0);
        }
        let poly: Vec<(f64, f64)> = scene.support_polygon_m.iter().map(|p| to_px(*p)).collect();
        if poly.len() > 1 {
            let mut closed = poly.clone();
            closed.push(poly[0]);
            c.polyline(&closed, rgb8(SUPPORT_RGB), 2.0);
        }
        for f in &scene.footprints {
            let mut pts: Vec<(f64, f64)> = f.outline_m.iter().map(|p| to_px(*p)).collect();
            if let Some(first) = pts.first().copied() {
                pts.push(first);
            }
            c.polyline(&pts, colors::GREY, 1.0);
        }
        for b in &scene.links {
            let color = rgb8(b.part.rgb());
            let corner = |k: usize| {
                let s = DVec3::new(
                    if k & 1 == 0 { -1.0 } else { 1.0 },
                    if k & 2 == 0 { -1.0 } else { 1.0 },
                    if k & 4 == 0 { -1.0 } else { 1.0 },
                );
                b.center_m + b.rotation * (s * b.half_extent_m)
            };
            for k in 0..8 {
                for bit in [1, 2, 4] {
                    if k & bit == 0 {
                        let (ax, ay) = to_px(corner(k));
                        let (bx, by) = to_px(corner(k | bit));
                        c.line(ax, ay, bx, by, color, 1.0);
                    }
                }
            }
        }
        for s in &scene.bones {
            let (ax, ay) = to_px(s.from_m);
            let (bx, by) = to_px(s.to_m);
            c.line(ax, ay, bx, by, colors::BLACK, 1.5);
        }
        for a in &scene.contact_forces {
            let (ax, ay) = to_px(a.origin_m);
            let (bx, by) = to_px(a.tip_m());
            c.line(ax, ay, bx, by, rgb8(MarkerKind::Cop.rgb()), 1.0);
        }
        for m in &scene.markers {
            let (x, y) = to_px(m.position_m);
            c.dot(x, y, 4.0, rgb8(m.kind.rgb()));
        }
    }
    // Legend of the markers at the bottom of the top view.
    let mut lx = 2.0 * panel as f64 + 8.0;
    for m in &scene.markers {
        c.dot(lx + 4.0, panel as f64 + 22.0, 4.0, rgb8(m.kind.rgb()));
        c.text(
            lx + 12.0,
            panel as f64 + 18.0,
            m.kind.label(),
            colors::BLACK,
            1,
        );
        lx += 60.0;
    }
    c.text(8.0, panel as f64 + 18.0, caption, colors::BLACK, 1);
    c
}
