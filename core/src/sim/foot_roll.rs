//! Heel strike and toe off in the plant's contact forces (issue 21): how each foot lands and
//! leaves, from the vertical force on its heel (the contact points behind the toe joint's
//! ball: the two 45 deg heel corners and the three on the heel's half circle,
//! [`crate::plant::HEEL_POINTS`]) against the whole foot's.
//!
//! - A **landing** ([`touchdowns`], the run report's `landings`): a foot that has carried is
//!   off the ground once its force stays below 1 % of the weight for 50 ms, and lands when it
//!   rises above 5 % again (the hysteresis and the wait keep a bouncing contact from counting
//!   twice; "having carried" keeps the first samples, before the plant's first contact forces,
//!   out); the touch-down is the first sample of that rise above 1 %.
//! - It is a **heel strike** when the heel carries at least [`HEEL_SHARE`] of the foot's force
//!   for the first [`HOLD_S`] of the landing (heel first), and later less than that before the
//!   foot leaves (the front loaded: foot flat). A
//!   foot set down flat loads its heel and ball together and is not one.
//! - A **lift-off** is the last sample above 1 % before such 50 ms off the ground; it is a
//!   **toe off** when the heel carried at most 1 - [`HEEL_SHARE`] of the foot's force for the
//!   last [`HOLD_S`] before it (the foot rolling about its toe joint), having carried more
//!   than that earlier in the stance.
//!
//! The thresholds are ours (the thesis describes the events, Section 2.3, not their detection):
//! 80 % leaves room for the spring contacts' share of a rolling foot's other end, and 20 ms
//! is five samples at 250 Hz, longer than a contact spring's bounce.

use alloc::vec::Vec;

/// The share of a foot's force its heel carries for a heel strike (at least) and its front
/// for a toe off (at least).
pub const HEEL_SHARE: f64 = 0.8;
/// How long the heel alone (at a landing) or the front alone (before a lift-off) must carry
/// [s].
pub const HOLD_S: f64 = 0.02;

/// Counts over both feet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FootRoll {
    /// Landings (as the run report's `landings`).
    pub landings: usize,
    /// Of them, heel strikes.
    pub heel_strikes: usize,
    /// Lift-offs.
    pub lift_offs: usize,
    /// Of them, toe offs.
    pub toe_offs: usize,
}

/// One foot's stance: the samples from its touch-down (or the run's start) to its last
/// sample above 1 % of the weight, and whether each end is a landing / a lift-off (not the
/// run's start or end).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Stance {
    from: usize,
    to: usize,
    landed: bool,
    lifted: bool,
}

/// Heel strikes and toe offs of both feet in the vertical forces sampled every `dt` [s]:
/// `total[k]` a sample's whole-foot forces (right, left) [N], `heel[k]` their heels' part.
pub fn foot_roll(total: &[[f64; 2]], heel: &[[f64; 2]], weight_n: f64, dt: f64) -> FootRoll {
    let hold = (libm::round(HOLD_S / dt) as usize).max(1);
    let mut out = FootRoll::default();
    for foot in 0..2 {
        let f: Vec<f64> = total.iter().map(|s| s[foot]).collect();
        let h: Vec<f64> = heel.iter().map(|s| s[foot]).collect();
        for s in stances(&f, weight_n, dt) {
            let share = |k: usize| h[k] / f[k].max(1e-9);
            let loaded = |k: usize| f[k] >= 0.01 * weight_n;
            let samples = || (s.from..=s.to).filter(|&k| loaded(k));
            if s.landed {
                out.landings += 1;
                let first: Vec<usize> = samples().take(hold).collect();
                let heel_first =
                    first.len() == hold && first.iter().all(|&k| share(k) >= HEEL_SHARE);
                let flat_later = samples().skip(hold).any(|k| share(k) < HEEL_SHARE);
                out.heel_strikes += usize::from(heel_first && flat_later);
            }
            if s.lifted {
                out.lift_offs += 1;
                let last: Vec<usize> = samples().rev().take(hold).collect();
                let toe_last =
                    last.len() == hold && last.iter().all(|&k| share(k) <= 1.0 - HEEL_SHARE);
                let heel_before = samples()
                    .rev()
                    .skip(hold)
                    .any(|k| share(k) > 1.0 - HEEL_SHARE);
                out.toe_offs += usize::from(toe_last && heel_before);
            }
        }
    }
    out
}

/// Landings of both feet in the vertical forces `total` (right, left) [N] sampled every `dt`
/// [s], as the sample index of each touch-down, in time order.
pub fn touchdowns(total: &[[f64; 2]], weight_n: f64, dt: f64) -> Vec<usize> {
    let mut found: Vec<usize> = (0..2)
        .flat_map(|foot| {
            let f: Vec<f64> = total.iter().map(|s| s[foot]).collect();
            stances(&f, weight_n, dt)
                .into_iter()
                .filter(|s| s.landed)
                .map(|s| s.from)
        })
        .collect();
    found.sort_unstable();
    found
}

/// The landings of [`touchdowns`] after which the foot goes on to carry at least `loaded` of
/// the weight before it leaves (Eq. 6.14's "loaded", e.g. the phase estimator's
/// `on_fraction`): the touch-downs a phase estimator should answer with a double support. A
/// swing foot's scuff, touching the ground for a moment at a few per cent of the weight, is a
/// landing by the rule of the module's opening but not one of these.
pub fn loaded_touchdowns(total: &[[f64; 2]], weight_n: f64, dt: f64, loaded: f64) -> Vec<usize> {
    let mut found: Vec<usize> = (0..2)
        .flat_map(|foot| {
            let f: Vec<f64> = total.iter().map(|s| s[foot]).collect();
            stances(&f, weight_n, dt)
                .into_iter()
                .filter(|s| s.landed && f[s.from..=s.to].iter().any(|&x| x >= loaded * weight_n))
                .map(|s| s.from)
                .collect::<Vec<_>>()
        })
        .collect();
    found.sort_unstable();
    found
}

/// One foot's stances in its force `f`, by the landing rule of the module's opening.
fn stances(f: &[f64], weight_n: f64, dt: f64) -> Vec<Stance> {
    let wait = libm::ceil(0.05 / dt) as usize;
    let (lo, hi) = (0.01 * weight_n, 0.05 * weight_n);
    let mut out = Vec::new();
    let (mut below, mut airborne, mut carried) = (0usize, false, false);
    let (mut rise, mut last_loaded) = (0, None::<usize>);
    // The stance under way: its start and whether it began with a landing.
    let mut open: Option<(usize, bool)> = None;
    for (k, &x) in f.iter().enumerate() {
        if x < lo {
            below += 1;
            if carried && below >= wait && !airborne {
                airborne = true;
                if let (Some((from, landed)), Some(to)) = (open.take(), last_loaded) {
                    out.push(Stance {
                        from,
                        to,
                        landed,
                        lifted: true,
                    });
                }
            }
        } else {
            if below > 0 {
                rise = k;
            }
            below = 0;
            last_loaded = Some(k);
            if x > hi {
                if !carried {
                    open = Some((0, false));
                }
                carried = true;
                if airborne {
                    airborne = false;
                    open = Some((rise, true));
                }
            }
        }
    }
    if let (Some((from, landed)), Some(to)) = (open, last_loaded) {
        out.push(Stance {
            from,
            to,
            landed,
            lifted: false,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    const W: f64 = 600.0;
    const DT: f64 = 0.004;

    /// One foot (the right; the left stands) over `n` samples: `at(k)` its (total, heel).
    fn foot(n: usize, at: impl Fn(usize) -> (f64, f64)) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let (mut total, mut heel) = (vec![], vec![]);
        for k in 0..n {
            let (t, h) = at(k);
            total.push([t, 300.0]);
            heel.push([h, 150.0]);
        }
        (total, heel)
    }

    #[test]
    fn a_heel_first_landing_rolled_onto_the_toe_before_lifting_is_a_heel_strike_and_a_toe_off() {
        // Standing flat, lift at 100 (toe alone for 20 samples before), land at 300 on the
        // heel alone for 20 samples, then flat.
        let (t, h) = foot(500, |k| match k {
            0..80 => (300.0, 150.0),
            80..100 => (300.0, 10.0),
            100..300 => (0.0, 0.0),
            300..320 => (200.0, 200.0),
            _ => (300.0, 150.0),
        });
        let r = foot_roll(&t, &h, W, DT);
        assert_eq!(
            r,
            FootRoll {
                landings: 1,
                heel_strikes: 1,
                lift_offs: 1,
                toe_offs: 1
            }
        );
    }

    #[test]
    fn a_flat_landing_and_a_flat_lift_are_neither() {
        let (t, h) = foot(500, |k| match k {
            100..300 => (0.0, 0.0),
            _ => (300.0, 150.0),
        });
        let r = foot_roll(&t, &h, W, DT);
        assert_eq!(
            (r.landings, r.heel_strikes, r.lift_offs, r.toe_offs),
            (1, 0, 1, 0)
        );
        // The heel alone for less than the hold (3 samples of 5) is not a heel strike either,
        // nor a foot that lands on its heel and never comes flat.
        let (t, h) = foot(500, |k| match k {
            100..300 => (0.0, 0.0),
            300..303 => (200.0, 200.0),
            _ => (300.0, 150.0),
        });
        assert_eq!(foot_roll(&t, &h, W, DT).heel_strikes, 0);
        let (t, h) = foot(500, |k| match k {
            100..300 => (0.0, 0.0),
            _ => (300.0, 300.0),
        });
        assert_eq!(foot_roll(&t, &h, W, DT).heel_strikes, 0);
    }

    #[test]
    fn a_swing_foots_scuff_is_a_landing_but_not_a_loaded_one() {
        // Lifted at 100; a scuff at 150-175 (6 % of the weight, 0.1 s), off again; the real
        // landing at 300 carries half the weight.
        let (t, _) = foot(500, |k| match k {
            100..150 | 175..300 => (0.0, 0.0),
            150..175 => (36.0, 36.0),
            _ => (300.0, 150.0),
        });
        assert_eq!(touchdowns(&t, W, DT), vec![150, 300]);
        assert_eq!(loaded_touchdowns(&t, W, DT, 0.15), vec![300]);
        // At a threshold below the scuff's load both count.
        assert_eq!(loaded_touchdowns(&t, W, DT, 0.05), vec![150, 300]);
    }

    #[test]
    fn a_bounce_shorter_than_50_ms_is_one_stance_and_the_run_ends_are_no_events() {
        // Off for 8 samples (32 ms) at 200: still one stance; the run starts and ends on the
        // ground, so nothing lands or lifts.
        let (t, h) = foot(400, |k| match k {
            200..208 => (0.0, 0.0),
            _ => (300.0, 150.0),
        });
        assert_eq!(foot_roll(&t, &h, W, DT), FootRoll::default());
        assert_eq!(foot_roll(&[], &[], W, DT), FootRoll::default());
    }
}
