//! The trajectory figures: joint angles with their limits (Figure 7.6), the stability margin over
//! the cycle (Figure 7.7), the GCoM path over the footprints (Figure 7.8), and the keyframes of the
//! gait (for `docs/trajectory.md`), the valid variants of a search (Figures 7.4/7.5) and the robot
//! through a step from four views (Figure 7.9).

use crate::files::SavePng;
use crate::plot::{Axes, Canvas, colors, legend};
use aaubot_core::model::NUM_JOINTS;
use aaubot_core::trajectory::{GaitPlan, ReferenceSample, SupportPhase};
use std::path::Path;

/// Shades the double support phases of one cycle on `axes`.
fn shade_dsp(c: &mut Canvas, axes: &Axes, plan: &GaitPlan) {
    let p = plan.params();
    for start in [0.0, p.step_s()] {
        axes.shade_x(c, start, start + p.dsp_s(), colors::SHADE);
    }
}

/// Figure 7.6: every joint angle over the cycle in degrees, physical limits solid red, the
/// search's limits (2 deg inside) dashed.
pub fn joint_angles(
    plan: &GaitPlan,
    reference: &[ReferenceSample],
    path: &Path,
) -> std::io::Result<()> {
    let model = plan.model();
    let (cols, rows) = (4, 5);
    let (cw, ch) = (300.0, 170.0);
    let mut c = Canvas::new(
        (cols as f64 * cw) as usize + 20,
        (rows as f64 * ch) as usize + 40,
    );
    c.text(20.0, 8.0, "Joint angles over the gait cycle [deg] vs time [s]; red: limits (Table 7.2), dashed: search limits (2 deg margin)", colors::BLACK, 1);
    let t: Vec<f64> = reference.iter().map(|r| r.sample.time_s).collect();
    let t_end = plan.cycle_s();
    for j in 0..NUM_JOINTS {
        let (col, row) = (j % cols, j / cols);
        let rect = (
            col as f64 * cw + 55.0,
            row as f64 * ch + 45.0,
            cw - 75.0,
            ch - 60.0,
        );
        let v: Vec<f64> = reference
            .iter()
            .map(|r| r.sample.q[j].to_degrees())
            .collect();
        let (lo, hi) = (
            model.lower_rad[j].to_degrees(),
            model.upper_rad[j].to_degrees(),
        );
        let chosen =
            model.params().joints[j].limit_source == aaubot_core::model::LimitSource::Chosen;
        let vmin = v.iter().copied().fold(f64::INFINITY, f64::min);
        let vmax = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // Show the limits when they are near the motion (the thesis's axes), else zoom on it.
        let (ya, yb) = if chosen {
            (vmin - 5.0, vmax + 5.0)
        } else {
            (lo.min(vmin) - 3.0, hi.max(vmax) + 3.0)
        };
        let axes = Axes::new(rect, (0.0, t_end), (ya, yb));
        shade_dsp(&mut c, &axes, plan);
        axes.draw_frame(&mut c, &model.joint_label(j), "", "");
        if !chosen {
            axes.hline(&mut c, lo, colors::RED, 0.0);
            axes.hline(&mut c, hi, colors::RED, 0.0);
            axes.hline(&mut c, lo + 2.0, colors::RED, 4.0);
            axes.hline(&mut c, hi - 2.0, colors::RED, 4.0);
        }
        axes.series(&mut c, &t, &v, colors::BLUE, 1.5);
    }
    c.save(path)
}

/// Figure 7.7: the stability margin over the cycle, double support shaded.
pub fn stability_margin(
    plan: &GaitPlan,
    reference: &[ReferenceSample],
    path: &Path,
) -> std::io::Result<()> {
    let mut c = Canvas::new(900, 380);
    let t: Vec<f64> = reference.iter().map(|r| r.sample.time_s).collect();
    let m: Vec<f64> = reference
        .iter()
        .map(|r| r.sample.margin_m * 1000.0)
        .collect();
    let hi = m.iter().copied().fold(0.0, f64::max) * 1.15 + 1.0;
    let lo = m.iter().copied().fold(0.0, f64::min).min(0.0) - 2.0;
    let axes = Axes::new((70.0, 40.0, 800.0, 290.0), (0.0, plan.cycle_s()), (lo, hi));
    shade_dsp(&mut c, &axes, plan);
    axes.draw_frame(&mut c, "Stability margin d_sm [mm]: distance of the GCoM to the support area (grey: double support)", "time [s]", "");
    axes.hline(&mut c, 0.0, colors::RED, 0.0);
    axes.series(&mut c, &t, &m, colors::BLUE, 2.0);
    let (imin, vmin) =
        m.iter().enumerate().fold(
            (0, f64::INFINITY),
            |a, (i, v)| if *v < a.1 { (i, *v) } else { a },
        );
    let (x, y) = axes.px(t[imin], vmin);
    c.dot(x, y, 4.0, colors::RED);
    let label = format!("min {:.1} mm at {:.2} s", vmin, t[imin]);
    // Keep the label inside the canvas near the right edge.
    let lx = if x + 8.0 + Canvas::text_width(&label, 1) > c.width as f64 - 4.0 {
        x - 8.0 - Canvas::text_width(&label, 1)
    } else {
        x + 8.0
    };
    c.text(lx, y + 6.0, &label, colors::RED, 1);
    c.save(path)
}

/// Figure 7.8: the GCoM over the footprints, coloured by phase: red first DSP (feet R1, L1),
/// green left support, blue second DSP (R2, L1), magenta right support.
pub fn gcom_path(
    plan: &GaitPlan,
    reference: &[ReferenceSample],
    path: &Path,
) -> std::io::Result<()> {
    let mut c = Canvas::new(900, 560);
    // Footprints: the feet at t = 0 (R1, L1) and after their swings (R2, L2).
    let (r1, l1) = plan.feet(0.0);
    let r2 = plan.feet(plan.params().step_s() + 1.0).0;
    let l2 = plan.feet(plan.cycle_s() + 1.0).1;
    let prints = [("R1", r1), ("L1", l1), ("R2", r2), ("L2", l2)]
        .map(|(n, toe)| (n, plan.foot_outline(toe), toe));
    let mut xs: Vec<f64> = prints
        .iter()
        .flat_map(|(_, p, _)| p.iter().map(|v| v.x))
        .collect();
    let mut ys: Vec<f64> = prints
        .iter()
        .flat_map(|(_, p, _)| p.iter().map(|v| v.y))
        .collect();
    xs.extend(reference.iter().map(|r| r.sample.gcom.x));
    ys.extend(reference.iter().map(|r| r.sample.gcom.y));
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min) - 0.03,
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.03,
    );
    let (y0, y1) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min) - 0.03,
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.03,
    );
    // Equal scale on both axes.
    let (w, h) = (800.0, 460.0);
    let scale = (w / (x1 - x0)).min(h / (y1 - y0));
    let rect = (70.0, 40.0, (x1 - x0) * scale, (y1 - y0) * scale);
    let axes = Axes::new(rect, (x0, x1), (y0, y1));
    axes.draw_frame(
        &mut c,
        "GCoM path over the footprints (x forward, y left) [m]",
        "x [m]",
        "y [m]",
    );
    for (name, poly, toe) in &prints {
        let mut pts: Vec<(f64, f64)> = poly.iter().map(|v| axes.px(v.x, v.y)).collect();
        if let Some(f) = pts.first().copied() {
            pts.push(f);
        }
        c.polyline(&pts, colors::GREY, 1.5);
        let (tx, ty) = axes.px(toe.x - 0.04, toe.y);
        c.text(tx, ty - 8.0, name, colors::GREY, 2);
    }
    let color =
        |s: &ReferenceSample| match (s.sample.phase, s.sample.time_s < plan.params().step_s()) {
            (SupportPhase::DoubleSupport, true) => colors::RED,
            (SupportPhase::LeftSupport, _) => colors::GREEN,
            (SupportPhase::DoubleSupport, false) => colors::BLUE,
            (SupportPhase::RightSupport, _) => colors::MAGENTA,
        };
    for w in reference.windows(2) {
        let (a, b) = (
            axes.px(w[0].sample.gcom.x, w[0].sample.gcom.y),
            axes.px(w[1].sample.gcom.x, w[1].sample.gcom.y),
        );
        c.line(a.0, a.1, b.0, b.1, color(&w[0]), 2.5);
    }
    legend(
        &mut c,
        &axes,
        &[
            ("DSP 0-6 s", colors::RED),
            ("SSP-L 6-15 s", colors::GREEN),
            ("DSP 15-21 s", colors::BLUE),
            ("SSP-R 21-30 s", colors::MAGENTA),
        ],
    );
    c.save(path)
}

/// The values (and colours) a panel draws at sample `i`.
type Series<'a> = Box<dyn Fn(usize) -> Vec<(f64, crate::plot::Rgb)> + 'a>;

/// The keyframes of our gait (docs/trajectory.md): pelvis x (relative to the average walk),
/// y and height, torso roll, arm phase and the swing feet over one cycle, keyframes as dots.
pub fn keyframes(plan: &GaitPlan, path: &Path) -> std::io::Result<()> {
    let p = plan.params();
    let n = 600;
    let t: Vec<f64> = (0..=n)
        .map(|i| plan.cycle_s() * i as f64 / n as f64)
        .collect();
    let targets: Vec<_> = t.iter().map(|&ti| plan.target(ti)).collect();
    let feet: Vec<_> = t.iter().map(|&ti| plan.feet(ti)).collect();
    let step = p.step_s();
    let key_t = [
        0.0,
        p.dsp_s(),
        p.max_ankle_height_time_fraction * step,
        step,
        step + p.dsp_s(),
        step + p.max_ankle_height_time_fraction * step,
        2.0 * step,
    ];
    let mut c = Canvas::new(1000, 900);
    c.text(20.0, 8.0, "The static gait keyframes, Table 7.3 (dots: Figure 7.3's situations, t = 0, 6, 9, 15, 21, 24, 30 s; grey: double support)", colors::BLACK, 1);
    let panels: [(&str, Series); 5] = [
        (
            "pelvis x - v_avg t [m]",
            Box::new(|i: usize| {
                vec![(
                    targets[i].pelvis.translation.x - p.average_speed_mps * t[i],
                    colors::BLUE,
                )]
            }),
        ),
        (
            "pelvis y [m] (feet at 0 and y_fd)",
            Box::new(|i: usize| {
                vec![
                    (targets[i].pelvis.translation.y, colors::BLUE),
                    (0.0, colors::GREEN),
                    (p.feet_distance_m, colors::BLUE),
                ]
            }),
        ),
        (
            "pelvis height [m]",
            Box::new(|i: usize| vec![(targets[i].pelvis.translation.z, colors::BLUE)]),
        ),
        (
            "torso roll theta_17 [deg] and right arm theta_18 [deg]",
            Box::new(|i: usize| {
                let r = &targets[i].torso_rotation;
                vec![
                    (r.y_axis.z.atan2(r.z_axis.z).to_degrees(), colors::BLUE),
                    (targets[i].arm_pitch_rad[0].to_degrees(), colors::ORANGE),
                ]
            }),
        ),
        (
            "toe joint height [m]: right (green), left (blue)",
            Box::new(|i: usize| vec![(feet[i].0.z, colors::GREEN), (feet[i].1.z, colors::BLUE)]),
        ),
    ];
    for (k, (title, f)) in panels.iter().enumerate() {
        let rect = (80.0, 40.0 + k as f64 * 170.0, 880.0, 120.0);
        let series_count = f(0).len();
        let mut all = Vec::new();
        for i in 0..t.len() {
            all.extend(f(i).into_iter().map(|(v, _)| v));
        }
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.08 * (hi - lo).max(1e-3);
        let axes = Axes::new(rect, (0.0, plan.cycle_s()), (lo - pad, hi + pad));
        shade_dsp(&mut c, &axes, plan);
        axes.draw_frame(&mut c, title, if k == 4 { "time [s]" } else { "" }, "");
        for s in 0..series_count {
            let ys: Vec<f64> = (0..t.len()).map(|i| f(i)[s].0).collect();
            axes.series(&mut c, &t, &ys, f(0)[s].1, 2.0);
        }
        for &kt in &key_t {
            let i = ((kt / plan.cycle_s()) * n as f64).round() as usize;
            let (x, y) = axes.px(t[i.min(n)], f(i.min(n))[0].0);
            c.dot(x, y, 3.5, colors::RED);
        }
    }
    c.save(path)
}

/// Figures 7.4 / 7.5: every valid variant of a search, its minimum stability margin against each
/// varied parameter (one panel per parameter that takes more than one value), the best circled.
/// Points of one parameter value are spread sideways by their index so that they do not hide
/// each other; invalid variants are counted in the title.
pub fn search_variants(
    name: &str,
    grid: &aaubot_core::trajectory::search::SearchGrid,
    results: &[aaubot_core::trajectory::search::VariantResult],
    path: &Path,
) -> std::io::Result<()> {
    let labels = [
        ("min pelvis height h_p,min [m]", 1.0),
        ("pelvis height rise [m]", 1.0),
        ("pelvis x-movement x_p,max [m]", 1.0),
        ("pelvis y-movement factor (of y_fd / 2)", 1.0),
        ("max torso roll [pi/14]", 14.0 / std::f64::consts::PI),
    ];
    let values = [
        &grid.pelvis_height_min_m,
        &grid.pelvis_height_rise_m,
        &grid.pelvis_x_movement_m,
        &grid.pelvis_y_factor,
        &grid.torso_roll_max_rad,
    ];
    let panels: Vec<usize> = (0..5).filter(|&k| values[k].len() > 1).collect();
    let valid: Vec<_> = results.iter().filter(|r| r.invalid.is_none()).collect();
    let best = aaubot_core::trajectory::search::best(results);
    let (pw, ph) = (540.0, 300.0);
    let cols = 2;
    let rows = panels.len().div_ceil(cols).max(1);
    let mut c = Canvas::new(
        (cols as f64 * pw) as usize + 20,
        (rows as f64 * ph) as usize + 50,
    );
    c.text(
        20.0,
        8.0,
        &format!(
            "Search {name}: {} valid of {} variants, minimum stability margin [mm] against each parameter (red circle: best)",
            valid.len(),
            results.len()
        ),
        colors::BLACK,
        1,
    );
    let margins: Vec<f64> = valid.iter().map(|r| r.min_margin_m * 1e3).collect();
    let (lo, hi) = if margins.is_empty() {
        (0.0, 1.0)
    } else {
        (
            margins.iter().copied().fold(f64::INFINITY, f64::min),
            margins.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let pad = 0.08 * (hi - lo).max(1.0);
    for (slot, &k) in panels.iter().enumerate() {
        let (col, row) = (slot % cols, slot / cols);
        let rect = (
            col as f64 * pw + 70.0,
            row as f64 * ph + 55.0,
            pw - 100.0,
            ph - 85.0,
        );
        let scale = labels[k].1;
        let v = values[k];
        let step = (v[1] - v[0]) * scale;
        let (x0, x1) = (
            v[0] * scale - 0.6 * step,
            v[v.len() - 1] * scale + 0.6 * step,
        );
        let axes = Axes::new(rect, (x0, x1), (lo - pad, hi + pad));
        axes.draw_frame(&mut c, labels[k].0, "", "margin [mm]");
        let n = valid.len().max(1) as f64;
        for (i, r) in valid.iter().enumerate() {
            let x = r.params.varied()[k] * scale + (i as f64 / n - 0.5) * 0.7 * step;
            let (px, py) = axes.px(x, r.min_margin_m * 1e3);
            c.dot(px, py, 1.6, colors::BLUE);
        }
        if let Some(b) = best {
            let i = valid.iter().position(|r| r.index == b.index).unwrap_or(0);
            let x = b.params.varied()[k] * scale + (i as f64 / n - 0.5) * 0.7 * step;
            let (px, py) = axes.px(x, b.min_margin_m * 1e3);
            for a in 0..48 {
                let (t0, t1) = (
                    a as f64 / 48.0 * std::f64::consts::TAU,
                    (a + 1) as f64 / 48.0 * std::f64::consts::TAU,
                );
                c.line(
                    px + 8.0 * t0.cos(),
                    py + 8.0 * t0.sin(),
                    px + 8.0 * t1.cos(),
                    py + 8.0 * t1.sin(),
                    colors::RED,
                    2.0,
                );
            }
        }
    }
    c.save(path)
}
