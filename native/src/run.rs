//! `aaubot run`: the closed-loop scenarios of Chapter 9 (core::scenario) with a report, CSV
//! telemetry and the figures of Sections 8.4 and 9.2.

use crate::files::SavePng;
use crate::plot::{Axes, Canvas, colors, legend};
use aaubot_core::dynamics::control_model::ACTUATED_COUNT;
use aaubot_core::model::RobotModel;
use aaubot_core::sim::{
    CONTROL_TESTS, ClosedLoop, LoopSettings, Report, SCENARIOS, ScenarioSpec, Telemetry,
};
use std::io::Write;
use std::path::Path;

/// Runs `spec` for `seconds` (`None`: [`ClosedLoop::walk_seconds`] of one cycle), writing a progress line per simulated second to `progress`.
pub fn run_scenario(
    model: &RobotModel,
    spec: &ScenarioSpec,
    settings: &LoopSettings,
    seconds: Option<f64>,
    progress: &mut dyn Write,
) -> Result<(ClosedLoop, Report), String> {
    let started = std::time::Instant::now();
    let mut run = ClosedLoop::new(model, spec, settings).map_err(|e| e.to_string())?;
    let seconds = seconds.unwrap_or_else(|| run.walk_seconds(1));
    run.run(seconds, &mut |t| {
        let _ = write!(progress, "\rrun {}: {t:.0} / {seconds:.0} s", spec.name);
        let _ = progress.flush();
    });
    let _ = writeln!(progress);
    let report = run.report(started.elapsed().as_secs_f64());
    Ok((run, report))
}

/// The list printed by `aaubot run --list`.
pub fn list_text() -> String {
    let mut s =
        String::from("scenarios (one gait cycle, 30 s, from double support on the right foot):\n");
    for sc in &SCENARIOS {
        s.push_str(&format!("  {:<18} {}\n", sc.name, sc.what));
    }
    s.push_str("the controller's own tests (standing from the gait's first posture; pushes while walking; the dynamic walk):\n");
    for sc in &CONTROL_TESTS {
        s.push_str(&format!("  {:<18} {}\n", sc.name, sc.what));
    }
    s
}

/// The steps the run completed, their mean time and length, and where its GCoM and ZMP were
/// against the support polygon (empty without a completed step: the standing scenarios).
fn steps_line(r: &Report) -> String {
    if r.steps == 0 {
        return String::new();
    }
    format!(
        "  {} steps completed, {:.3} s and {:.3} m each on average; GCoM outside the support {:.0} % of the time; ZMP {:.1} mm inside an area of support at worst, {:.2} s on a line or point, {:.3} s with both feet in the air\n",
        r.steps,
        r.mean_step_time_s,
        r.mean_step_length_m,
        100.0 * r.gcom_outside_support_fraction,
        r.min_zmp_margin_m * 1e3,
        r.zmp_on_edge_seconds,
        r.flight_seconds,
    )
}

/// A one-paragraph summary of a report.
pub fn summary(r: &Report) -> String {
    let worst = r
        .max_tracking_error_deg
        .iter()
        .enumerate()
        .fold(
            (0, 0.0),
            |acc, (i, e)| if *e > acc.1 { (i, *e) } else { acc },
        );
    format!(
        "{}: {} after {:.1} s{}\n  max tracking error {:.2} deg ({}), UKF RMS angle error up to {:.2e} rad\n  min stability margin {:.1} mm, peak current {:.2} x i_N, balance corrections up to {:.2} / {:.2} deg\n  pelvis advanced {:.3} m ({:.3} m/s, {} landings of which {} heel strikes, {} lift-offs of which {} toe offs, cost of transport {:.2}); phase estimator up to {:.2} s behind a touch-down; phases DS {:.1} s, SSP-L {:.1} s, SSP-R {:.1} s; {:.2} s wall ({:.0}x real time)\n",
        r.scenario,
        if r.completed {
            "COMPLETED"
        } else if r.fell {
            "FELL"
        } else {
            "NOT COMPLETED (contact pattern off plan)"
        },
        r.seconds,
        r.fall_reason
            .as_ref()
            .map(|f| format!(" ({f})"))
            .unwrap_or_default(),
        r.max_tracking_error_deg_all,
        r.joints.get(worst.0).cloned().unwrap_or_default(),
        r.ukf_rms_angle_error_rad_all,
        r.min_stability_margin_m * 1e3,
        r.peak_current_over_nominal
            .iter()
            .copied()
            .fold(0.0, f64::max),
        r.max_compensation_deg[0],
        r.max_compensation_deg[1],
        r.pelvis_advance_m,
        r.mean_speed_mps,
        r.landings,
        r.heel_strikes,
        r.lift_offs,
        r.toe_offs,
        r.cost_of_transport,
        r.max_phase_detection_delay_s,
        r.phase_seconds.double_support,
        r.phase_seconds.left_support,
        r.phase_seconds.right_support,
        r.wall_seconds,
        r.seconds / r.wall_seconds.max(1e-9),
    ) + &steps_line(r)
        + &duty_line(r)
        + &limit_line(r)
        + &if r.max_step_offset_m != [0.0, 0.0] {
            format!(
                "  step adjustment: feet up to {:.1} cm forward or back, {:.1} cm sideways of their planned places\n",
                100.0 * r.max_step_offset_m[0],
                100.0 * r.max_step_offset_m[1]
            )
        } else {
            String::new()
        }
        + &if r.filter_stiffness_scale != 1.0 {
            format!(
                "  the filter's gear stiffness adapted to the IMU: {:.3} x the model's\n",
                r.filter_stiffness_scale
            )
        } else {
            String::new()
        }
        + if r.estimator_in_the_loop {
            ""
        } else {
            "  estimator out of the loop (Section 8.4's evaluation): the controller was given the true state; the UKF figures are the filter's beside it\n"
        }
}

/// The joint nearest its Table 7.2 range in one line (past it where negative).
fn limit_line(r: &Report) -> String {
    let worst = r
        .joint_limit_margin_rad
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1));
    match worst {
        Some((j, m)) if m.is_finite() => format!(
            "  joint limits (Table 7.2): {:.2} deg to spare at worst ({}){}\n",
            m.to_degrees(),
            r.joints.get(j).cloned().unwrap_or_default(),
            if *m < 0.0 { ": PAST THE LIMIT" } else { "" }
        ),
        _ => String::new(),
    }
}

/// The drives' duty in one line: the joints longest over nominal, at the limit, and with the
/// most full-scale current reversals.
fn duty_line(r: &Report) -> String {
    let top = |v: &[f64]| {
        let mut k: Vec<usize> = (0..v.len()).collect();
        k.sort_by(|a, b| v[*b].total_cmp(&v[*a]));
        k.iter()
            .take(3)
            .filter(|&&j| v[j] > 0.0)
            .map(|&j| format!("{} {:.1} s", r.joints[j], v[j]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let reversals: Vec<f64> = r.current_reversals.iter().map(|&n| n as f64).collect();
    let mut k: Vec<usize> = (0..reversals.len()).collect();
    k.sort_by(|a, b| reversals[*b].total_cmp(&reversals[*a]));
    let rev: Vec<String> = k
        .iter()
        .take(3)
        .filter(|&&j| reversals[j] > 0.0)
        .map(|&j| format!("{} {}", r.joints[j], r.current_reversals[j]))
        .collect();
    format!(
        "  over i_N: {}; at the limit: {} (in true single support: {}); full-scale reversals: {}\n",
        or_none(top(&r.seconds_over_nominal)),
        or_none(top(&r.seconds_at_limit)),
        or_none(top(&r.seconds_at_limit_single_support)),
        or_none(rev.join(", "))
    )
}

fn or_none(s: String) -> String {
    if s.is_empty() { "none".into() } else { s }
}

/// Telemetry as CSV (`ClosedLoop::telemetry_csv`, shared with the app's export).
pub fn csv(run: &ClosedLoop) -> String {
    run.telemetry_csv()
}

/// A grid of one small plot per actuated joint: `series` gives (label, colour, values).
fn joint_grid(
    run: &ClosedLoop,
    title: &str,
    unit: &str,
    series: &dyn Fn(&Telemetry, usize) -> Vec<f64>,
    labels: &[(&str, [u8; 3])],
    path: &Path,
) -> std::io::Result<()> {
    let tel = &run.telemetry;
    let model = run.plant().model();
    let (cols, rows) = (4, 5);
    let (cw, ch) = (300.0, 170.0);
    let mut c = Canvas::new(
        (cols as f64 * cw) as usize + 20,
        (rows as f64 * ch) as usize + 40,
    );
    c.text(20.0, 8.0, title, colors::BLACK, 1);
    let t: Vec<f64> = tel.iter().map(|s| s.time_s).collect();
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-3);
    for a in 0..ACTUATED_COUNT {
        let (col, row) = (a % cols, a / cols);
        let rect = (
            col as f64 * cw + 55.0,
            row as f64 * ch + 45.0,
            cw - 75.0,
            ch - 60.0,
        );
        let values: Vec<Vec<f64>> = (0..labels.len())
            .map(|k| tel.iter().map(|s| series(s, a)[k]).collect())
            .collect();
        let lo = values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.08 * (hi - lo).max(1e-9);
        let axes = Axes::new(rect, (0.0, t_end), (lo - pad, hi + pad));
        let j = aaubot_core::dynamics::control_model::ACTUATED[a];
        axes.draw_frame(&mut c, &model.joint_label(j), "t [s]", unit);
        for (k, (_, color)) in labels.iter().enumerate() {
            axes.series(&mut c, &t, &values[k], *color, 1.2);
        }
        if a == 0 {
            legend(&mut c, &axes, labels);
        }
    }
    c.save(path)
}

/// The figures of a run into `dir`: Figures 9.1-9.4 and 8.5-8.7.
pub fn figures(run: &ClosedLoop, dir: &Path) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let name = figure_tag(run);
    let mut written = Vec::new();
    let mut save = |file: &str, f: &dyn Fn(&Path) -> std::io::Result<()>| -> std::io::Result<()> {
        let p = dir.join(file);
        f(&p)?;
        written.push(p.display().to_string());
        Ok(())
    };
    let deg = |x: f64| x.to_degrees();
    save("fig9_1_joint_angles.png", &|p| {
        joint_grid(
            run,
            &format!("Figure 9.1 ({name}): joint angle reference (red) and actual (blue) [deg]"),
            "deg",
            &|s, a| vec![deg(s.q_ref[a]), deg(s.q[a])],
            &[("reference", colors::RED), ("actual", colors::BLUE)],
            p,
        )
    })?;
    save("fig9_2_tracking_error.png", &|p| {
        joint_grid(
            run,
            &format!("Figure 9.2 ({name}): tracking error reference - actual [deg]"),
            "deg",
            &|s, a| vec![deg(s.q_ref[a] - s.q[a])],
            &[("error", colors::BLUE)],
            p,
        )
    })?;
    save("fig9_3_balance.png", &|p| balance_figure(run, p))?;
    save("fig9_4_currents.png", &|p| {
        let cm = aaubot_core::dynamics::control_model::ControlModel::new(run.plant().model());
        let nominal: Vec<f64> = cm.drives.iter().map(|d| d.nominal_current_a).collect();
        joint_grid(
            run,
            &format!(
                "Figure 9.4 ({name}): motor current / i_N (blue) and joint rate [rad/s] (green)"
            ),
            "",
            &|s, a| vec![s.current_a[a] / nominal[a], s.qd[a]],
            &[("i / i_N", colors::BLUE), ("rate", colors::GREEN)],
            p,
        )
    })?;
    save("fig8_5_ukf_angles.png", &|p| {
        joint_grid(
            run,
            &format!("Figure 8.5 ({name}): true (blue) and estimated (red) joint angles [deg]"),
            "deg",
            &|s, a| vec![deg(s.q[a]), deg(s.q_est[a])],
            &[("true", colors::BLUE), ("estimate", colors::RED)],
            p,
        )
    })?;
    save("fig8_6_ukf_rates.png", &|p| {
        joint_grid(
            run,
            &format!("Figure 8.6 ({name}): true (blue) and estimated (red) joint rates [rad/s]"),
            "rad/s",
            &|s, a| vec![s.qd[a], s.qd_est[a]],
            &[("true", colors::BLUE), ("estimate", colors::RED)],
            p,
        )
    })?;
    save("fig8_7_ukf_error.png", &|p| {
        joint_grid(
            run,
            &format!("Figure 8.7 ({name}): estimation error of the joint angles [mrad]"),
            "mrad",
            &|s, a| vec![1e3 * (s.q_est[a] - s.q[a])],
            &[("error", colors::BLUE)],
            p,
        )
    })?;
    save("fig_foot_roll.png", &|p| foot_roll_figure(run, p))?;
    Ok(written)
}

/// The window of the foot-roll figure [s]: three steps of the dynamic walk from its fifth
/// (when it has its speed), or the whole of a static run.
fn foot_roll_window(run: &ClosedLoop) -> (f64, f64) {
    let end = run.telemetry.last().map_or(1.0, |s| s.time_s).max(1e-3);
    if !run.spec().task.walks_dynamic() {
        return (0.0, end);
    }
    let singles: Vec<(f64, f64)> = run
        .track()
        .phase_runs()
        .iter()
        .filter(|r| r.0 != aaubot_core::trajectory::SupportPhase::DoubleSupport)
        .map(|r| (r.1, r.2))
        .collect();
    match (singles.get(4), singles.get(7)) {
        (Some(a), Some(b)) if a.0 < end => (a.0 - 0.2, b.0.min(end)),
        _ => (0.0, end),
    }
}

/// Heel strike and toe off in the contact forces: per foot the whole sole's vertical force,
/// its heel's part and its front's (toe and ball), over [`foot_roll_window`]. A heel strike
/// shows as the heel alone rising first, a toe off as the front alone carrying last.
fn foot_roll_figure(run: &ClosedLoop, path: &Path) -> std::io::Result<()> {
    let (t0, t1) = foot_roll_window(run);
    let tel: Vec<&Telemetry> = run
        .telemetry
        .iter()
        .filter(|s| (t0..=t1).contains(&s.time_s))
        .collect();
    let t: Vec<f64> = tel.iter().map(|s| s.time_s).collect();
    let top = tel.iter().flat_map(|s| s.foot_force_n).fold(10.0, f64::max);
    let mut c = Canvas::new(1000, 910);
    c.text(
        20.0,
        8.0,
        &format!(
            "Heel strike and toe off ({}): vertical force on the sole (black), its heel (red), its front: toe and ball (blue) [N]",
            figure_tag(run)
        ),
        colors::BLACK,
        1,
    );
    for foot in 0..2 {
        let axes = Axes::new(
            (70.0, 40.0 + foot as f64 * 290.0, 900.0, 230.0),
            (t0, t1),
            (-0.05 * top, 1.05 * top),
        );
        axes.draw_frame(&mut c, ["right foot", "left foot"][foot], "t [s]", "N");
        let whole: Vec<f64> = tel.iter().map(|s| s.foot_force_n[foot]).collect();
        let heel: Vec<f64> = tel.iter().map(|s| s.heel_force_n[foot]).collect();
        let front: Vec<f64> = whole.iter().zip(&heel).map(|(a, h)| a - h).collect();
        axes.series(&mut c, &t, &whole, colors::BLACK, 1.2);
        axes.series(&mut c, &t, &heel, colors::RED, 1.2);
        axes.series(&mut c, &t, &front, colors::BLUE, 1.2);
        legend(
            &mut c,
            &axes,
            &[
                ("sole", colors::BLACK),
                ("heel", colors::RED),
                ("toe and ball", colors::BLUE),
            ],
        );
    }
    support_margins_panel(&mut c, &tel, (t0, t1));
    c.save(path)
}

/// The foot roll figure's third panel: the plant's ZMP and GCoM against its support polygon
/// over `window` [mm] (`Telemetry::zmp_margin_m`, `margin_m`), the ZMP at 0 where a foot turns
/// about an edge alone; the samples with both feet in the air shaded red.
fn support_margins_panel(c: &mut Canvas, tel: &[&Telemetry], window: (f64, f64)) {
    // A flight's -1 m would flatten the panel: both margins are drawn within [-150, ...] mm.
    let clip = |m: f64| (1e3 * m).max(-150.0);
    let t: Vec<f64> = tel.iter().map(|s| s.time_s).collect();
    let zmp: Vec<f64> = tel.iter().map(|s| clip(s.zmp_margin_m)).collect();
    let gcom: Vec<f64> = tel.iter().map(|s| clip(s.margin_m)).collect();
    let lo = gcom.iter().chain(&zmp).copied().fold(0.0, f64::min) - 5.0;
    let hi = gcom.iter().chain(&zmp).copied().fold(0.0, f64::max) * 1.1 + 5.0;
    let axes = Axes::new((70.0, 620.0, 900.0, 230.0), window, (lo, hi));
    for (s, &time) in tel.iter().zip(&t) {
        if s.zmp_margin_m <= -1.0 {
            axes.shade_x(c, time, time + 0.004, colors::RED);
        }
    }
    axes.draw_frame(
        c,
        "inside the support polygon: the ZMP (centre of pressure) and the GCoM [mm]; red: no foot on the ground",
        "t [s]",
        "mm",
    );
    axes.hline(c, 0.0, colors::GREY, 0.0);
    axes.series(c, &t, &gcom, colors::GREY, 1.2);
    axes.series(c, &t, &zmp, colors::BLUE, 1.2);
    legend(c, &axes, &[("ZMP", colors::BLUE), ("GCoM", colors::GREY)]);
}

/// The run as the figures' titles name it: the scenario, and where the controller was given
/// the plant's true state instead of the filter's (`control/filter/in_the_loop = false`,
/// Section 8.4's evaluation) that too, so that a figure cannot pass for a closed-loop one.
fn figure_tag(run: &ClosedLoop) -> String {
    let name = run.spec().name;
    if run.settings().control.filter.in_the_loop {
        name.to_string()
    } else {
        format!("{name}, UKF out of the loop: the controller had the true state")
    }
}

/// Figure 9.3: planned GCoM, actual GCoM and the controller's balance point per axis, with the
/// compensation angles below.
fn balance_figure(run: &ClosedLoop, path: &Path) -> std::io::Result<()> {
    let tel = &run.telemetry;
    let t: Vec<f64> = tel.iter().map(|s| s.time_s).collect();
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-3);
    let mut c = Canvas::new(1000, 760);
    c.text(20.0, 8.0, &format!("Figure 9.3 ({}): balance. GCoM planned (red), actual (blue), balance point used (green) [m]; compensation [deg]", figure_tag(run)), colors::BLACK, 1);
    for k in 0..2 {
        let axis = ["x", "y"][k];
        let r = |s: &Telemetry| s.gcom_ref[k];
        let a = |s: &Telemetry| s.gcom[k];
        let z = |s: &Telemetry| s.zmp_est[k];
        let all: Vec<f64> = tel.iter().flat_map(|s| [r(s), a(s), z(s)]).collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let axes = Axes::new(
            (70.0, 40.0 + k as f64 * 370.0, 900.0, 200.0),
            (0.0, t_end),
            (lo - 0.01, hi + 0.01),
        );
        axes.draw_frame(&mut c, &format!("GCoM {axis}"), "t [s]", "m");
        for (f, color) in [
            (&r as &dyn Fn(&Telemetry) -> f64, colors::RED),
            (&a, colors::BLUE),
            (&z, colors::GREEN),
        ] {
            let v: Vec<f64> = tel.iter().map(f).collect();
            axes.series(&mut c, &t, &v, color, 1.2);
        }
        legend(
            &mut c,
            &axes,
            &[
                ("planned", colors::RED),
                ("actual", colors::BLUE),
                ("used", colors::GREEN),
            ],
        );
        let comp: Vec<f64> = tel
            .iter()
            .map(|s| s.compensation_rad[k].to_degrees())
            .collect();
        let m = comp.iter().copied().map(f64::abs).fold(0.1, f64::max);
        let axes = Axes::new(
            (70.0, 280.0 + k as f64 * 370.0, 900.0, 90.0),
            (0.0, t_end),
            (-1.1 * m, 1.1 * m),
        );
        axes.draw_frame(
            &mut c,
            &format!("compensation theta_{} [deg]", 16 + k),
            "t [s]",
            "deg",
        );
        axes.series(&mut c, &t, &comp, colors::BLUE, 1.2);
    }
    c.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The figures of a run whose controller had the true state say so in their titles.
    #[test]
    fn figures_of_a_run_with_the_filter_out_of_the_loop_say_so() {
        let model = aaubot_core::model::RobotModel::thesis();
        let spec = aaubot_core::sim::scenario("ideal").unwrap();
        let mut settings = aaubot_core::sim::LoopSettings::default();
        let in_loop = ClosedLoop::new(&model, spec, &settings).unwrap();
        assert_eq!(figure_tag(&in_loop), "ideal");
        settings.control.filter.in_the_loop = false;
        let beside = ClosedLoop::new(&model, spec, &settings).unwrap();
        assert!(figure_tag(&beside).contains("UKF out of the loop"));
    }
}
