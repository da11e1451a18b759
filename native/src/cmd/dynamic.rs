//! `aaubot dynamic`: plans a dynamic walk (heel strike, toe off; issue 21) at a speed, checks
//! it (the multibody ZMP against the support polygon, the joint limits) and writes its figures
//! and frames; `--search` finds the fastest speed whose plan holds (docs/dynamic.md).

use super::analyze::demand_json;
use super::{
    JSON, PARAMS, PRESET, RATE, SET, THREADS, integer, no_positionals, number, parse_opts,
};
use crate::CliError;
use crate::args::OptSpec;
use crate::files::SavePng;
use crate::plot::{Axes, Canvas, Rgb, colors, legend};
use aaubot_core::control::feedforward::{FeedforwardDemand, feedforward_demand};
use aaubot_core::control::posture::PostureSettings;
use aaubot_core::model::RobotModel;
use aaubot_core::trajectory::dynamic::swing::Contact;
use aaubot_core::trajectory::dynamic::{DynamicEvaluation, DynamicParams, DynamicPlan};
use aaubot_core::trajectory::track::ReferenceTrack;
use std::io::Write;

/// The options of `aaubot dynamic`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "speed",
        short: None,
        takes_value: true,
        help: "walking speed [m/s] (as --set dynamic.speed_mps=V; default 0.2)",
    },
    OptSpec {
        name: "steps",
        short: None,
        takes_value: true,
        help: "steps from standing to standing (default 20)",
    },
    OptSpec {
        name: "param",
        short: None,
        takes_value: true,
        help: "FIELD=VALUE of the dynamic gait's parameters, the same as --set dynamic.FIELD=VALUE (repeatable; docs/dynamic.md), e.g. pelvis_height_m=0.78",
    },
    OptSpec {
        name: "out",
        short: None,
        takes_value: true,
        help: "folder for plan.json, zmp.png (top view), timeline.png and frames.png (a contact sheet of one stride); with --search --closed-loop, closed_loop_speeds.png (the seeds that walked, the walks with a flight, the time the ZMP was on an edge, per speed)",
    },
    OptSpec {
        name: "limit-margin-deg",
        short: None,
        takes_value: true,
        help: "how far inside Table 7.2's limits the joints must stay for a plan to hold [deg] (default 2, the issue's)",
    },
    OptSpec {
        name: "search",
        short: None,
        takes_value: false,
        help: "find the fastest speed in (0, 1.5] m/s whose plan holds (IK, the multibody ZMP inside, the joints within their limits)",
    },
    OptSpec {
        name: "closed-loop",
        short: None,
        takes_value: false,
        help: "with --search: the fastest speed the closed loop walks (the dynamic scenario from standing to standing, no fall for any of --seeds; 0.05 m/s scan from 0.1, then bisection)",
    },
    OptSpec {
        name: "seeds",
        short: None,
        takes_value: true,
        help: "with --closed-loop: sensor seeds, a range A-B or a list (default 1-3)",
    },
    RATE,
    THREADS,
    PARAMS,
    PRESET,
    SET,
    JSON,
];

/// The model and the dynamic gait's parameters of the options: the configuration every front
/// reads (`--params`, `--preset`'s `dynamic` section, `--set dynamic.FIELD=VALUE`), then each
/// `--param FIELD=VALUE` as the same `--set dynamic.FIELD=VALUE` after them, then `--speed`
/// and `--steps`. One path parses and checks a dynamic parameter, [`Config::set`].
fn params_of(
    a: &crate::args::Args,
) -> Result<(aaubot_core::config::Config, DynamicParams), CliError> {
    let mut config = super::config_arg(a, "dynamic-walk")?;
    for p in a.values("param") {
        let (field, text) = p.split_once('=').ok_or_else(|| {
            CliError::Usage(format!(
                "--param {}: give FIELD=VALUE (the same as --set dynamic.FIELD=VALUE)",
                aaubot_core::limits::echo_quoted(p)
            ))
        })?;
        config = config
            .set(&format!("dynamic.{}", field.trim()), text)
            .map_err(|e| CliError::Usage(format!("--param {e}{}", fields_hint(field))))?;
    }
    let mut params = config.dynamic;
    params.speed_mps = number(a, "speed", params.speed_mps, 1e-3, 2.0)?;
    params.steps = integer(a, "steps", params.steps as u64, 2, 200)? as usize;
    params
        .validate()
        .map_err(|e| CliError::Usage(format!("{e}")))?;
    config.dynamic = params.clone();
    Ok((config, params))
}

/// The list of the dynamic gait's fields where `field` is not one of them, for the error.
fn fields_hint(field: &str) -> String {
    let fields = serde_json::to_value(DynamicParams::default())
        .ok()
        .and_then(|v| v.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>()))
        .unwrap_or_default();
    if fields.iter().any(|f| f == field.trim()) {
        String::new()
    } else {
        format!(" (the fields: {})", fields.join(", "))
    }
}

/// Whether a plan holds: planned, the multibody ZMP inside, the joints `margin_rad` inside
/// their limits.
fn holds(e: &DynamicEvaluation, margin_rad: f64) -> bool {
    e.zmp_margin_m > 0.0 && e.joint_limit_margin_rad >= margin_rad
}

/// Heel strikes and toe offs of a plan (the contact changes Air -> Heel and Toe -> Air).
fn events(plan: &DynamicPlan) -> (usize, usize) {
    let s = plan.samples();
    let (mut strikes, mut offs) = (0, 0);
    for w in s.windows(2) {
        for side in 0..2 {
            let (a, b) = (w[0].feet[side].contact, w[1].feet[side].contact);
            strikes += usize::from(a == Contact::Air && b == Contact::Heel);
            offs += usize::from(a == Contact::Toe && b == Contact::Air);
        }
    }
    (strikes, offs)
}

/// The posture law's feedforward demand on the plan, from standing to standing
/// ([`feedforward_demand`]).
fn demand_of(
    model: &RobotModel,
    posture: &PostureSettings,
    plan: &DynamicPlan,
) -> Result<FeedforwardDemand, CliError> {
    let track = ReferenceTrack::of_dynamic(plan);
    feedforward_demand(model, posture, &track, track.span_s()).map_err(CliError::Failed)
}

/// The summary as JSON.
fn summary(
    plan: &DynamicPlan,
    e: &DynamicEvaluation,
    demand: serde_json::Value,
    margin_rad: f64,
    wall_s: f64,
) -> serde_json::Value {
    let p = plan.params();
    let (strikes, offs) = events(plan);
    let last = plan.steps().last().map_or(0.0, |s| s.to_x_m);
    serde_json::json!({
        "speed_mps": p.speed_mps,
        "steps": plan.steps().len(),
        "step_length_m": p.step_length_m(),
        "step_time_s": p.step_time_s(),
        "duration_s": p.duration_s(),
        "distance_m": last,
        "heel_strikes": strikes,
        "toe_offs": offs,
        "zmp_margin_m": e.zmp_margin_m,
        "zmp_margin_at_s": e.zmp_margin_at_s,
        "cart_tracking_m": e.cart_tracking_m,
        "joint_limit_margin_rad": e.joint_limit_margin_rad,
        "joint_limit_joint": e.joint_limit_joint,
        "joint_limit_at_s": e.joint_limit_at_s,
        "limit_margin_required_rad": margin_rad,
        "holds": holds(e, margin_rad),
        "feedforward_current": demand,
        "plan_wall_s": wall_s,
    })
}

/// Runs `aaubot dynamic` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("dynamic", argv, OPTS)?;
    no_positionals("dynamic", &a, OPTS)?;
    let (config, params) = params_of(&a)?;
    if a.has("closed-loop") {
        return closed_loop_search(&a, &config, out, err);
    }
    for closed_only in ["seeds", "rate", "threads"] {
        if a.value(closed_only).is_some() {
            return Err(CliError::Usage(format!(
                "--{closed_only} is for --search --closed-loop"
            )));
        }
    }
    let model = config.model.clone();
    let margin_rad = number(&a, "limit-margin-deg", 2.0, 0.0, 20.0)?.to_radians();
    if a.has("search") {
        let posture = &config.control.posture;
        return search(
            &model,
            posture,
            &params,
            margin_rad,
            a.has("json"),
            out,
            err,
        );
    }
    let started = std::time::Instant::now();
    let plan = DynamicPlan::new(&model, &params).map_err(|e| CliError::Failed(e.to_string()))?;
    let e = plan.evaluate(&model);
    let wall_s = started.elapsed().as_secs_f64();
    let demand = demand_of(&model, &config.control.posture, &plan)?;
    let s = summary(&plan, &e, demand_json(&model, &demand), margin_rad, wall_s);
    if let Some(dir) = a.value("out") {
        write_outputs(&model, &plan, &e, &s, std::path::Path::new(dir))?;
        let _ = writeln!(
            err,
            "wrote {dir}/plan.json, zmp.png, timeline.png, frames.png"
        );
    }
    if a.has("json") {
        print_json(out, &s);
    } else {
        let _ = write!(out, "{}", text(&s));
    }
    Ok(())
}

fn text(s: &serde_json::Value) -> String {
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    let c = &s["feedforward_current"];
    let g = |k: &str| c[k].as_f64().unwrap_or(f64::NAN);
    let part = |k: &str| c["worst_parts_a"][k].as_f64().unwrap_or(f64::NAN);
    let currents = format!(
        "  feedforward currents (no tracking error): {:.2} x the limit at worst ({}, {:.2} s: inertial {:.1}, load {:.1}, friction {:.1}, rotor {:.1} A), over the limit {:.2} s; in single support {:.2} x ({}, {:.2} s: inertial {:.1}, rotor {:.1} A), over it {:.2} s\n",
        g("worst_peak_over_limit"),
        c["worst_joint"].as_str().unwrap_or("?"),
        g("worst_at_s"),
        part("inertial"),
        part("load"),
        part("friction"),
        part("rotor"),
        g("worst_seconds_over_limit"),
        g("worst_peak_over_limit_single_support"),
        c["worst_joint_single_support"].as_str().unwrap_or("?"),
        g("worst_at_s_single_support"),
        c["worst_parts_a_single_support"]["inertial"]
            .as_f64()
            .unwrap_or(f64::NAN),
        c["worst_parts_a_single_support"]["rotor"]
            .as_f64()
            .unwrap_or(f64::NAN),
        g("worst_seconds_over_limit_single_support"),
    );
    let plan = format!(
        "dynamic walk at {:.2} m/s: {} steps of {:.3} m in {:.3} s, {:.2} m in {:.1} s\n  heel strikes {}, toe offs {}\n  multibody ZMP: {:.1} mm inside the support polygon at worst ({:.2} s); cart-table ZMP within {:.1} mm of its reference\n  joint limits (Table 7.2): {:.3} rad to spare at worst (joint {}, {:.2} s)\n  {} (the joints {:.1} deg inside their limits asked); planned in {:.2} s\n",
        f("speed_mps"),
        s["steps"],
        f("step_length_m"),
        f("step_time_s"),
        f("distance_m"),
        f("duration_s"),
        s["heel_strikes"],
        s["toe_offs"],
        1e3 * f("zmp_margin_m"),
        f("zmp_margin_at_s"),
        1e3 * f("cart_tracking_m"),
        f("joint_limit_margin_rad"),
        s["joint_limit_joint"],
        f("joint_limit_at_s"),
        if s["holds"] == true {
            "the plan holds"
        } else {
            "the plan does NOT hold"
        },
        f("limit_margin_required_rad").to_degrees(),
        f("plan_wall_s"),
    );
    plan + &currents
}

/// `--json`: `value` pretty-printed on `out`.
fn print_json(out: &mut dyn Write, value: &impl serde::Serialize) {
    let _ = writeln!(
        out,
        "{}",
        serde_json::to_string_pretty(value).unwrap_or_default()
    );
}

/// `--search --closed-loop`: the fastest speed the closed loop walks for every seed
/// ([`crate::walk_search`]), as a table or JSON.
fn closed_loop_search(
    a: &crate::args::Args,
    config: &aaubot_core::config::Config,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), CliError> {
    use crate::walk_search::{WalkSearch, fastest_walking, table};
    if !a.has("search") {
        return Err(CliError::Usage(
            "--closed-loop goes with --search (the fastest speed the closed loop walks)".into(),
        ));
    }
    let mut spec = WalkSearch::default();
    if let Some(text) = a.value("seeds") {
        spec.seeds = super::matrix::seeds(text)?;
    }
    spec.rate_hz = super::control_rate(a, err)?;
    spec.threads = integer(a, "threads", spec.threads as u64, 1, 256)? as usize;
    let result = fastest_walking(config, &spec, err);
    if let Some(dir) = a.value("out") {
        let dir = std::path::Path::new(dir);
        let png = dir.join("closed_loop_speeds.png");
        std::fs::create_dir_all(dir)
            .and_then(|()| crate::walk_search::figure(&result, &spec, &png))
            .map_err(|e| CliError::Failed(format!("{}: {e}", dir.display())))?;
        let _ = writeln!(err, "wrote {}", png.display());
    }
    if a.has("json") {
        print_json(out, &result);
    } else {
        let _ = write!(out, "{}", table(&result, &spec));
    }
    Ok(())
}

/// The fastest speed in (0, 1.5] m/s whose plan holds, by bisection between a speed that
/// holds and one that does not (after a coarse scan in 0.1 m/s).
fn search(
    model: &RobotModel,
    posture: &PostureSettings,
    base: &DynamicParams,
    margin_rad: f64,
    json: bool,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> Result<(), CliError> {
    let mut rows = Vec::new();
    let mut try_speed = |v: f64, rows: &mut Vec<serde_json::Value>| -> bool {
        let p = DynamicParams {
            speed_mps: v,
            ..base.clone()
        };
        let started = std::time::Instant::now();
        let (ok, row) = match DynamicPlan::new(model, &p) {
            Ok(plan) => {
                let e = plan.evaluate(model);
                let wall = started.elapsed().as_secs_f64();
                let demand = match demand_of(model, posture, &plan) {
                    Ok(d) => demand_json(model, &d),
                    Err(e) => serde_json::json!({"error": format!("{e:?}")}),
                };
                (
                    holds(&e, margin_rad),
                    summary(&plan, &e, demand, margin_rad, wall),
                )
            }
            Err(e) => (
                false,
                serde_json::json!({"speed_mps": v, "holds": false, "why": e.to_string()}),
            ),
        };
        let _ = writeln!(
            err,
            "dynamic --search: {v:.3} m/s {}",
            if ok { "holds" } else { "does not hold" }
        );
        rows.push(row);
        ok
    };
    let mut best: Option<f64> = None;
    let mut fail: Option<f64> = None;
    for k in 1..=15 {
        let v = 0.1 * k as f64;
        if try_speed(v, &mut rows) {
            best = Some(v);
        } else if best.is_some() {
            fail = Some(v);
            break;
        }
    }
    if let (Some(mut lo), Some(mut hi)) = (best, fail) {
        for _ in 0..5 {
            let mid = 0.5 * (lo + hi);
            if try_speed(mid, &mut rows) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        best = Some(lo);
    }
    let result = serde_json::json!({"fastest_holding_mps": best, "tried": rows});
    if json {
        print_json(out, &result);
    } else {
        match best {
            Some(v) => {
                let _ = writeln!(out, "fastest speed whose plan holds: {v:.3} m/s");
            }
            None => {
                let _ = writeln!(
                    out,
                    "no speed in 0.1-1.5 m/s holds (--json says why each failed; --limit-margin-deg 0 asks only that the joints stay within their limits)"
                );
            }
        }
    }
    Ok(())
}

/// plan.json, zmp.png, timeline.png, frames.png in `dir`.
fn write_outputs(
    model: &RobotModel,
    plan: &DynamicPlan,
    e: &DynamicEvaluation,
    s: &serde_json::Value,
    dir: &std::path::Path,
) -> Result<(), CliError> {
    let fail = |what: &str, e: String| CliError::Failed(format!("{}: {what}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(|e| fail("cannot create", e.to_string()))?;
    crate::files::write_atomic(
        dir.join("plan.json"),
        serde_json::to_string_pretty(s).unwrap_or_default(),
    )
    .map_err(|e| fail("plan.json", e))?;
    top_view(model, plan, e)
        .save(&dir.join("zmp.png"))
        .map_err(|e| fail("zmp.png", e.to_string()))?;
    timeline(plan, e)
        .save(&dir.join("timeline.png"))
        .map_err(|e| fail("timeline.png", e.to_string()))?;
    let sheet = frames(model, plan).map_err(|e| fail("frames.png", e))?;
    crate::files::write_atomic(dir.join("frames.png"), sheet).map_err(|e| fail("frames.png", e))?;
    Ok(())
}

/// The colours of the figures' series.
const REFERENCE: Rgb = colors::GREY;
const MULTIBODY: Rgb = colors::MAGENTA;
const COM: Rgb = colors::BLUE;
const FEET: Rgb = colors::GREEN;

/// The top view: each footprint where the foot stands, the ZMP reference, the multibody ZMP
/// and the CoM.
fn top_view(model: &RobotModel, plan: &DynamicPlan, e: &DynamicEvaluation) -> Canvas {
    let s = plan.samples();
    let xs: Vec<f64> = s.iter().map(|x| x.com.x).collect();
    let x_hi = plan.steps().last().map_or(1.0, |st| st.to_x_m) + 0.15;
    let w = 1200usize;
    let h = 460usize;
    let mut c = Canvas::new(w, h);
    let axes = Axes::new(
        (70.0, 40.0, w as f64 - 100.0, h as f64 - 90.0),
        (-0.35, x_hi.max(xs.iter().copied().fold(0.0, f64::max))),
        (-0.15, 0.40),
    );
    axes.draw_frame(
        &mut c,
        "dynamic walk, top view: footprints, ZMP reference, multibody ZMP (Eq. 2.9), CoM",
        "x [m]",
        "y [m]",
    );
    let g = &model.params().foot;
    let outline = |x: f64, y: f64| -> Vec<(f64, f64)> {
        let back = g.heel_centre_x_m - g.half_width_m;
        [
            (g.toe_front_x_m, g.half_width_m),
            (back, g.half_width_m),
            (back, -g.half_width_m),
            (g.toe_front_x_m, -g.half_width_m),
            (g.toe_front_x_m, g.half_width_m),
        ]
        .iter()
        .map(|(dx, dy)| axes.px(x + dx, y + dy))
        .collect()
    };
    let y_of = |side: usize| {
        if side == 0 {
            0.0
        } else {
            plan.params().feet_distance_m
        }
    };
    for side in 0..2 {
        c.polyline(&outline(0.0, y_of(side)), FEET, 1.2);
    }
    for st in plan.steps() {
        c.polyline(&outline(st.to_x_m, y_of(st.side)), FEET, 1.2);
    }
    let path = |c: &mut Canvas, pts: Vec<(f64, f64)>, color: Rgb, width: f64| {
        let px: Vec<(f64, f64)> = pts.iter().map(|(x, y)| axes.px(*x, *y)).collect();
        c.polyline(&px, color, width);
    };
    path(
        &mut c,
        s.iter().map(|x| (x.zmp_ref.x, x.zmp_ref.y)).collect(),
        REFERENCE,
        2.0,
    );
    path(
        &mut c,
        e.multibody_zmp.iter().map(|p| (p.x, p.y)).collect(),
        MULTIBODY,
        1.0,
    );
    path(
        &mut c,
        s.iter().map(|x| (x.com.x, x.com.y)).collect(),
        COM,
        1.5,
    );
    legend(
        &mut c,
        &axes,
        &[
            ("footprints", FEET),
            ("ZMP reference", REFERENCE),
            ("multibody ZMP", MULTIBODY),
            ("CoM", COM),
        ],
    );
    c
}

/// x and y of the ZMP reference, the multibody ZMP and the CoM over time, single supports
/// shaded.
fn timeline(plan: &DynamicPlan, e: &DynamicEvaluation) -> Canvas {
    let s = plan.samples();
    let t: Vec<f64> = s.iter().map(|x| x.time_s).collect();
    let t_end = t.last().copied().unwrap_or(1.0);
    let (w, h) = (1200usize, 700usize);
    let mut c = Canvas::new(w, h);
    for (row, (name, pick)) in [
        ("x [m]", (|p: glam::DVec2| p.x) as fn(glam::DVec2) -> f64),
        ("y [m]", |p: glam::DVec2| p.y),
    ]
    .into_iter()
    .enumerate()
    {
        let reference: Vec<f64> = s.iter().map(|x| pick(x.zmp_ref)).collect();
        let multibody: Vec<f64> = e.multibody_zmp.iter().map(|p| pick(*p)).collect();
        let com: Vec<f64> = s.iter().map(|x| pick(x.com.truncate())).collect();
        let lo = reference
            .iter()
            .chain(&com)
            .copied()
            .fold(f64::INFINITY, f64::min)
            - 0.1;
        let hi = reference
            .iter()
            .chain(&com)
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            + 0.1;
        let axes = Axes::new(
            (70.0, 40.0 + row as f64 * 330.0, w as f64 - 100.0, 270.0),
            (0.0, t_end),
            (lo, hi),
        );
        for st in plan.steps() {
            axes.shade_x(&mut c, st.lift_s, st.land_s, colors::SHADE);
        }
        axes.draw_frame(
            &mut c,
            &format!("ZMP and CoM {name} over time (single support shaded)"),
            "t [s]",
            name,
        );
        axes.series(&mut c, &t, &reference, REFERENCE, 2.0);
        axes.series(&mut c, &t, &multibody, MULTIBODY, 1.0);
        axes.series(&mut c, &t, &com, COM, 1.5);
        if row == 0 {
            legend(
                &mut c,
                &axes,
                &[
                    ("ZMP reference", REFERENCE),
                    ("multibody ZMP", MULTIBODY),
                    ("CoM", COM),
                ],
            );
        }
    }
    c
}

/// A contact sheet of one stride from the side, rendered offscreen: twelve instants from the
/// third step's lift-off to the fifth's (toe off, swing, heel strike, foot flat of each foot).
fn frames(model: &RobotModel, plan: &DynamicPlan) -> Result<Vec<u8>, String> {
    use aaubot_core::kinematics::KinematicsData;
    use aaubot_core::scene::Scene;
    let steps = plan.steps();
    let k = 2.min(steps.len().saturating_sub(1));
    let a = steps[k].lift_s - 0.5 * plan.params().double_support_s();
    let b = steps.get(k + 2).map_or(a + 2.0, |s| s.lift_s);
    let (width, height) = (640u32, 480u32);
    let mut off = aaubot_viewer::Offscreen::new(width, height).map_err(|e| e.to_string())?;
    let mut kin = KinematicsData::default();
    let mut thumbs = Vec::new();
    let samples = plan.samples();
    let n = 12;
    for i in 0..n {
        let t = a + (b - a) * i as f64 / (n - 1) as f64;
        let s = &samples[plan.index_at(t)];
        plan.place(s, &mut kin);
        let scene =
            Scene::from_kinematics(model, &kin, s.time_s, 0.0).map_err(|e| e.to_string())?;
        let cam =
            aaubot_viewer::OrbitCamera::preset(aaubot_viewer::CameraPreset::Side, &scene).view();
        thumbs.push(off.render(&scene, &cam).map_err(|e| e.to_string())?);
    }
    let (sw, sh, sheet) = crate::render::contact_sheet(&thumbs, width, height, 2, 4);
    Ok(crate::render::rgba_png(sw, sh, &sheet))
}
