//! The parameter table: the one source of every tuning slider (name, unit, range, thesis
//! reference). The default of each entry is not repeated here: it is the value the core's
//! `Default` gives ([`crate::app::App::get_param`] on a fresh app), so the table cannot drift
//! from the thesis values the core documents.
//!
//! Keys are those of `App::set_param` and the web page's `aaubot.setParam`:
//! `gait.<field>` (Table 7.1), `control/<JSON pointer>` (`core::scenario::ControlParams`),
//! `plant/<field>` (`core::scenario::Perturbation`, the plant of the closed-loop scenarios) and
//! `dynamic.<field>` (`core::trajectory::dynamic::DynamicParams`, the `dynamic-walk` scenario).

/// How an entry is edited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A number on a slider over `min..=max`, logarithmic when `log`.
    Number {
        /// Low end of the slider.
        min: f64,
        /// High end of the slider.
        max: f64,
        /// Logarithmic (for weights and noise variances spanning decades).
        log: bool,
    },
    /// On / off.
    Switch,
    /// One of these names.
    Choice(&'static [&'static str]),
}

/// One tunable parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tunable {
    /// The `setParam` key.
    pub key: &'static str,
    /// The panel group (one of [`GROUPS`]).
    pub group: &'static str,
    /// What the slider is labelled.
    pub label: &'static str,
    /// SI unit ("" for a pure number).
    pub unit: &'static str,
    /// How it is edited.
    pub kind: Kind,
    /// Where the thesis defines it (or why we chose it).
    pub reference: &'static str,
}

/// The panel groups, in the order the panel shows them.
pub const GROUPS: [&str; 8] = [
    "Balance (Section 6.4)",
    "Posture LQR (Section 6.3)",
    "Friction compensation (Eq. 6.11)",
    "UKF (Section 8.3)",
    "Phase (Section 6.5)",
    "Trajectory (Table 7.1)",
    "Plant perturbation (Chapter 9)",
    "Dynamic walk (scenarios dynamic-walk and dynamic, docs/dynamic.md)",
];

const fn num(
    key: &'static str,
    group: usize,
    label: &'static str,
    unit: &'static str,
    min: f64,
    max: f64,
    reference: &'static str,
) -> Tunable {
    Tunable {
        key,
        group: GROUPS[group],
        label,
        unit,
        kind: Kind::Number {
            min,
            max,
            log: false,
        },
        reference,
    }
}

const fn log(
    key: &'static str,
    group: usize,
    label: &'static str,
    unit: &'static str,
    min: f64,
    max: f64,
    reference: &'static str,
) -> Tunable {
    Tunable {
        kind: Kind::Number {
            min,
            max,
            log: true,
        },
        ..num(key, group, label, unit, min, max, reference)
    }
}

const fn switch(
    key: &'static str,
    group: usize,
    label: &'static str,
    reference: &'static str,
) -> Tunable {
    Tunable {
        kind: Kind::Switch,
        ..num(key, group, label, "", 0.0, 1.0, reference)
    }
}

const fn choice(
    key: &'static str,
    group: usize,
    label: &'static str,
    options: &'static [&'static str],
    reference: &'static str,
) -> Tunable {
    Tunable {
        kind: Kind::Choice(options),
        ..num(key, group, label, "", 0.0, 1.0, reference)
    }
}

/// The LQR weights of one joint group (Eq. 6.12: Q on angle, rate and integral, R on the
/// acceleration command).
macro_rules! lqr_group {
    ($g:literal, $name:literal) => {
        [
            log(
                concat!("control/posture/", $g, "/angle"),
                1,
                concat!($name, " Q angle"),
                "1/rad^2",
                1e2,
                1e6,
                "Eq. 6.12 (Q)",
            ),
            log(
                concat!("control/posture/", $g, "/rate"),
                1,
                concat!($name, " Q rate"),
                "1/(rad/s)^2",
                1.0,
                1e4,
                "Eq. 6.12 (Q)",
            ),
            log(
                concat!("control/posture/", $g, "/integral"),
                1,
                concat!($name, " Q integral"),
                "1/(rad s)^2",
                1e2,
                1e7,
                "Eq. 6.12 (Q, integral action)",
            ),
            log(
                concat!("control/posture/", $g, "/effort"),
                1,
                concat!($name, " R"),
                "1/(rad/s^2)^2",
                1e-2,
                1e2,
                "Eq. 6.12 (R)",
            ),
        ]
    };
}

const LEGS: [Tunable; 4] = lqr_group!("legs", "legs");
const WAIST: [Tunable; 4] = lqr_group!("waist", "waist");
const ARMS: [Tunable; 4] = lqr_group!("arms", "arms");

/// Every tunable parameter.
#[rustfmt::skip]
pub const TUNABLES: [Tunable; 96] = [
    // Balance.
    switch("control/balance/enabled", 0, "balance on", "Section 6.4"),
    num("control/balance/kp_rad_per_m/0", 0, "Kp x", "rad/m", 0.0, 5.0, "Section 6.4 (PI, x)"),
    num("control/balance/kp_rad_per_m/1", 0, "Kp y", "rad/m", 0.0, 5.0, "Section 6.4 (PI, y)"),
    num("control/balance/ki_rad_per_m_s/0", 0, "Ki x", "rad/(m s)", 0.0, 20.0, "Section 6.4 (PI, x)"),
    num("control/balance/ki_rad_per_m_s/1", 0, "Ki y", "rad/(m s)", 0.0, 20.0, "Section 6.4 (PI, y)"),
    num("control/balance/limit_rad", 0, "compensation limit", "rad", 0.0, 0.3, "Section 6.4 (theta_16, theta_17)"),
    num("control/balance/filter_time_constant_s", 0, "error low-pass", "s", 0.0, 2.0, "Section 6.4 (docs/control.md)"),
    num("control/balance/start_delay_s", 0, "start delay", "s", 0.0, 5.0, "ours (docs/control.md)"),
    // Posture.
    LEGS[0], LEGS[1], LEGS[2], LEGS[3],
    WAIST[0], WAIST[1], WAIST[2], WAIST[3],
    ARMS[0], ARMS[1], ARMS[2], ARMS[3],
    num("control/posture/feedforward", 1, "feedforward gain", "", 0.0, 2.0, "Eq. 6.10 (theta_ddot_ref)"),
    num("control/posture/current_limit_factor", 1, "current limit", "x i_N", 0.5, 4.0, "Eq. 6.17"),
    switch("control/posture/motor_inertia", 1, "motor inertia G I_m v", "ours (docs/control.md)"),
    choice("control/posture/double_support_load", 1, "DSP weight on the feet", &["blend", "distributed", "constrained"], "Eq. 6.10 / App. D.2.1 / ours"),
    log("control/posture/chain_prior", 1, "closed chain: pull to D.2.1's share", "", 0.01, 100.0, "ours (docs/control.md)"),
    num("control/posture/chain_contact_fraction", 1, "closed chain: both feet carry above", "x m g", 0.0, 1.0, "ours (docs/control.md)"),
    switch("control/posture/chain_sole_limits", 1, "closed chain: wrench within the sole", "ours (docs/control.md)"),
    num("control/posture/chain_feedback_scale", 1, "both feet carry: share of feedback on M", "", 0.0, 1.0, "ours (docs/control.md; 1: Eq. 6.1)"),
    choice("control/independent/schedule", 1, "App. E gains per phase", &["single", "switched", "blended"], "App. E / Section 6.3 (ours: blended)"),
    num("control/independent/feedforward", 1, "App. E feedforward share", "", 0.0, 2.0, "Figure E.4 (ours: holding current)"),
    // Friction compensation.
    switch("control/posture/friction/enabled", 2, "friction compensation on", "Eq. 6.11"),
    num("control/posture/friction/coulomb_nm", 2, "Coulomb estimate", "Nm", 0.0, 20.0, "Appendix C (10.19)"),
    num("control/posture/friction/viscous_nms_per_rad", 2, "viscous estimate", "Nm s/rad", 0.0, 10.0, "Appendix C (5.28)"),
    log("control/posture/friction/epsilon_rate_rad_s", 2, "epsilon_1", "rad/s", 1e-4, 1e-1, "Eq. 6.11"),
    log("control/posture/friction/epsilon_error_rad", 2, "epsilon_2", "rad", 1e-4, 1e-1, "Eq. 6.11"),
    // UKF.
    log("control/filter/process_noise/0", 3, "Q motor rate", "(rad/s)^2", 1e-10, 1e-2, "Eq. 8.15"),
    log("control/filter/process_noise/1", 3, "Q gear torsion", "rad^2", 1e-10, 1e-2, "Eq. 8.15"),
    log("control/filter/process_noise/2", 3, "Q joint angle", "rad^2", 1e-10, 1e-2, "Eq. 8.15"),
    log("control/filter/process_noise/3", 3, "Q joint rate", "(rad/s)^2", 1e-10, 1e-2, "Eq. 8.15"),
    log("control/filter/observation_noise/0", 3, "R motor angle", "rad^2", 1e-8, 1e-1, "Eq. 8.16"),
    log("control/filter/observation_noise/1", 3, "R motor rate", "(rad/s)^2", 1e-8, 1e-1, "Eq. 8.16"),
    log("control/filter/ukf/alpha", 3, "alpha", "", 1e-4, 1.0, "Eq. 8.17"),
    num("control/filter/ukf/beta", 3, "beta", "", 0.0, 4.0, "Eq. 8.17"),
    log("control/filter/ukf/kappa", 3, "kappa", "", 1e-8, 10.0, "Eq. 8.17"),
    log("control/filter/initial_covariance", 3, "P_xx(0)", "", 1e-14, 1e-4, "Eq. 8.18"),
    log("control/filter/dead_zone_rad_s", 3, "dead zone", "rad/s", 1e-5, 1e-1, "Section 8.3.3"),
    switch("control/filter/ukf/redraw", 3, "redraw sigma points", "ours (docs/control.md)"),
    switch("control/filter/in_the_loop", 3, "UKF in the loop (off: the controller sees the truth)", "Section 8.4"),
    num("control/filter/imu_stiffness_time_s", 3, "adapt K_g to the IMU's tilt (0: off)", "s", 0.0, 5.0, "ours (docs/control.md)"),
    log("control/filter/imu_stiffness_deadband_rad", 3, "its dead zone", "rad", 1e-4, 1e-1, "ours (docs/control.md)"),
    // Phase.
    num("control/phase/on_fraction", 4, "foot loaded above", "x m g", 0.01, 0.5, "Eq. 6.14"),
    num("control/phase/off_fraction", 4, "foot unloaded below", "x m g", 0.0, 0.4, "Eq. 6.14 (hysteresis, ours)"),
    switch("control/phase/left_fts_defective", 4, "left FTS defective", "Section 6.2"),
    choice("control/phase/weight_mode", 4, "double support weight", &["gcom", "forces", "half"], "Eq. 6.15 (gcom)"),
    switch("control/phase/foot_weight_compensation", 4, "add the feet's weight back", "ours (docs/control.md)"),
    choice("control/phase/double_support_y", 4, "double support y from", &["forces", "model-gcom"], "Section 6.2 (forces)"),
    num("control/phase/ken/toe_bend_rad", 4, "Ken: toe support above", "rad", 0.005, 0.2, "Eq. 6.12-6.13 (ours: 3 deg)"),
    num("control/phase/ken/heel_share", 4, "Ken: heel = CoP in rear share", "", 0.05, 0.95, "Eq. 6.12-6.13 (ours: 1/4)"),
    num("control/phase/ken/heel_strike_s", 4, "Ken: heel window after loading", "s", 0.02, 1.0, "Eq. 6.12-6.13 (ours: 0.25 s)"),
    num("control/phase/ken/hold_s", 4, "Ken: phase must hold", "s", 0.0, 0.2, "ours (20 ms, docs/control.md)"),
    // Trajectory.
    num("gait.average_speed_mps", 5, "average speed v_avg", "m/s", 0.002, 0.05, "Table 7.1"),
    num("gait.step_length_m", 5, "step length l_step", "m", 0.1, 0.5, "Table 7.1"),
    num("gait.ssp_fraction", 5, "SSP share of a step", "", 0.3, 0.9, "Table 7.1"),
    num("gait.max_ankle_height_m", 5, "max ankle height h_a,max", "m", 0.03, 0.25, "Table 7.1"),
    num("gait.max_ankle_height_length_fraction", 5, "h_a,max at step length share", "", 0.2, 0.8, "Table 7.1"),
    num("gait.max_ankle_height_time_fraction", 5, "h_a,max at step time share", "", 0.2, 0.8, "Table 7.1"),
    num("gait.feet_distance_m", 5, "feet distance y_fd", "m", 0.15, 0.35, "Table 7.1 (docs/model.md)"),
    num("gait.arm_pitch_amplitude_rad", 5, "arm pitch amplitude", "rad", 0.0, 1.0, "Table 7.1"),
    num("gait.pelvis_x_offset_m", 5, "pelvis x offset", "m", -0.1, 0.1, "ours (docs/trajectory.md)"),
    num("gait.pelvis_height_min_m", 5, "min pelvis height h_p,min", "m", 0.6, 0.9, "Table 7.1"),
    num("gait.pelvis_height_rise_m", 5, "pelvis height rise", "m", 0.0, 0.08, "Table 7.1"),
    num("gait.pelvis_x_movement_m", 5, "pelvis x movement x_p,max", "m", 0.05, 0.3, "Table 7.1"),
    num("gait.pelvis_y_factor", 5, "pelvis y factor", "x y_fd/2", 0.5, 1.5, "Table 7.1"),
    num("gait.torso_roll_max_rad", 5, "max torso roll theta_17,max", "rad", 0.0, 1.0, "Table 7.1"),
    // Plant perturbation.
    choice("plant/mass", 6, "missing mass placed", &["nominal", "torso", "legs"], "Section 9.1"),
    log("plant/gear_stiffness_factor", 6, "gear stiffness K_g factor", "", 0.05, 20.0, "Section 8.4 (x10, /10)"),
    num("plant/coulomb_factor", 6, "Coulomb friction factor", "", 0.0, 2.0, "Section 9.2.3 (+-10 %)"),
    // The dynamic walk (beyond the thesis: issue 21).
    num("dynamic.speed_mps", 7, "walking speed", "m/s", 0.05, 1.0, "thesis line ~259: 1 m/s asked (docs/dynamic.md)"),
    num("dynamic.step_time_per_mps_s", 7, "cadence: step time shorter per m/s", "s/(m/s)", 0.0, 1.5, "ours: a person's 0.3 (docs/dynamic.md)"),
    num("dynamic.step_time_min_s", 7, "cadence: shortest step time", "s", 0.3, 0.85, "ours: a person's 0.55 (docs/dynamic.md)"),
    num("dynamic.pelvis_height_m", 7, "pelvis height", "m", 0.70, 0.85, "ours (docs/dynamic.md)"),
    num("dynamic.double_support_fraction", 7, "double support share of a step", "", 0.1, 0.5, "Section 2.3 (docs/dynamic.md)"),
    num("dynamic.swing_height_m", 7, "swing foot lift", "m", 0.0, 0.1, "ours (docs/dynamic.md)"),
    num("dynamic.heel_strike_rad", 7, "heel strike pitch (toe up)", "rad", 0.0, 0.3, "Section 2.3.1 (docs/dynamic.md)"),
    num("dynamic.toe_off_rad", 7, "toe off pitch (heel up)", "rad", 0.0, 0.3, "Section 2.3.1 (docs/dynamic.md)"),
    num("dynamic.swing_toe_down_rad", 7, "mid-swing toe down", "rad", -0.2, 0.5, "ours: the ankle's range (docs/dynamic.md)"),
    num("dynamic.strike_speed_mps", 7, "heel strike speed (down)", "m/s", 0.0, 0.3, "ours: 0, landing at rest (docs/dynamic.md)"),
    switch("control/stabilizer/enabled", 7, "DCM stabiliser on", "ours (docs/dynamic.md)"),
    num("control/stabilizer/gain/0", 7, "DCM gain x", "", 0.0, 3.0, "ours (docs/dynamic.md)"),
    num("control/stabilizer/gain/1", 7, "DCM gain y", "", 0.0, 3.0, "ours (docs/dynamic.md)"),
    num("control/stabilizer/limit_rad", 7, "ankle correction limit", "rad", 0.0, 0.3, "ours (docs/dynamic.md)"),
    switch("control/stepping/enabled", 7, "step adjustment on", "ours: capture point (docs/dynamic.md, Stepping)"),
    num("control/stepping/gain/0", 7, "step adjustment gain x", "", 0.0, 2.0, "ours: 0.5 (docs/dynamic.md, Stepping)"),
    num("control/stepping/gain/1", 7, "step adjustment gain y", "", 0.0, 2.0, "ours: 1 = the capture point (docs/dynamic.md, Stepping)"),
    num("control/stepping/deadband_m/0", 7, "step adjustment dead zone x", "m", 0.0, 0.1, "ours: 0.02 (docs/dynamic.md, Stepping)"),
    num("control/stepping/max_outward_m", 7, "step adjustment: widest step out", "m", 0.0, 0.2, "ours: 0.1 (docs/dynamic.md, Stepping)"),
];

/// The table entry of `key`.
pub fn tunable(key: &str) -> Option<&'static Tunable> {
    TUNABLES.iter().find(|t| t.key == key)
}

/// The entries of `group`, in table order.
pub fn group(name: &str) -> impl Iterator<Item = &'static Tunable> + '_ {
    TUNABLES.iter().filter(move |t| t.group == name)
}

impl Tunable {
    /// `value` clamped into the slider's range (non-finite values give the range's low end).
    pub fn clamp(&self, value: f64) -> f64 {
        match self.kind {
            Kind::Number { min, max, .. } if value.is_finite() => value.clamp(min, max),
            Kind::Number { min, .. } => min,
            _ => value,
        }
    }

    /// The slider label with its unit, as `Kp x [rad/m]`.
    pub fn label_with_unit(&self) -> String {
        if self.unit.is_empty() {
            self.label.to_string()
        } else {
            format!("{} [{}]", self.label, self.unit)
        }
    }
}
