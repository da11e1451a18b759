//! Gait events of clinical gait analysis from the feet's vertical contact forces: foot strike
//! (initial contact) and foot off (toe off) per foot, as a force plate detects them: the force
//! crossing a threshold and staying across it for a hold time, with hysteresis (a strike above
//! 5 % of body weight, an off below 2 %), so a foot that chatters on the ground as weight moves
//! onto it gives one event, not ten.
//!
//! In the thesis's static gait the swing foot approaches the ground with zero speed, so it
//! touches down (and leaves) some tenths of a second away from the planned phase change:
//! `docs/gait-analysis.md` gives the offsets measured and why.

use alloc::vec::Vec;
use serde::Serialize;

/// What happened to a foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// Initial contact: the foot's force rose above the threshold ("Foot Strike" in C3D).
    FootStrike,
    /// Toe off: the force fell below the threshold ("Foot Off").
    FootOff,
}

impl EventKind {
    /// The label gait-lab software uses (Vicon Nexus, the C3D EVENT group).
    pub fn c3d_label(self) -> &'static str {
        match self {
            EventKind::FootStrike => "Foot Strike",
            EventKind::FootOff => "Foot Off",
        }
    }
}

/// One event.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GaitEvent {
    /// When [s].
    pub time_s: f64,
    /// Which foot: 0 right, 1 left.
    pub foot: usize,
    /// Strike or off.
    pub kind: EventKind,
}

impl GaitEvent {
    /// `Right` / `Left`, the C3D EVENT context.
    pub fn context(&self) -> &'static str {
        if self.foot == 0 { "Right" } else { "Left" }
    }
}

/// How events are detected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventSettings {
    /// Force above which a foot strikes, as a share of body weight (a 5 % threshold is common
    /// on force plates; 31 N for AAU-BOT1's 64 kg).
    pub strike_of_weight: f64,
    /// Force below which a foot is off, as a share of body weight (below the strike's: the
    /// hysteresis that keeps a lightly loaded foot from flickering).
    pub off_of_weight: f64,
    /// Time the force must stay across the threshold [s].
    pub hold_s: f64,
    /// Samples before this time are the robot settling onto its feet after being placed at
    /// t = 0 (the lighter foot's force hovers around the threshold then): no events, and each
    /// foot starts in the state it has here [s].
    pub settle_s: f64,
}

impl Default for EventSettings {
    fn default() -> Self {
        Self {
            strike_of_weight: 0.05,
            off_of_weight: 0.02,
            hold_s: 0.1,
            settle_s: 1.0,
        }
    }
}

/// The events in `samples` (time [s], vertical force per foot (right, left) [N]), in time
/// order, for a robot of weight `weight_n`. A foot's state at the first sample after the
/// settling time is where it starts, not an event; an event is timed at the first sample
/// across the threshold.
pub fn detect(
    samples: &[(f64, [f64; 2])],
    weight_n: f64,
    settings: &EventSettings,
) -> Vec<GaitEvent> {
    let (strike, off) = (
        settings.strike_of_weight * weight_n,
        settings.off_of_weight * weight_n,
    );
    let mut events = Vec::new();
    let start = samples.partition_point(|s| s.0 < settings.settle_s);
    let samples = &samples[start..];
    let Some(first) = samples.first() else {
        return events;
    };
    for foot in 0..2 {
        let mut loaded = first.1[foot] > strike;
        // The first sample of a run across the threshold, while it has not yet held.
        let mut candidate: Option<f64> = None;
        for &(t, force) in samples {
            let across = if loaded {
                force[foot] < off
            } else {
                force[foot] > strike
            };
            match (across, candidate) {
                (true, None) => candidate = Some(t),
                (true, Some(start)) if t - start >= settings.hold_s => {
                    loaded = !loaded;
                    let kind = if loaded {
                        EventKind::FootStrike
                    } else {
                        EventKind::FootOff
                    };
                    events.push(GaitEvent {
                        time_s: start,
                        foot,
                        kind,
                    });
                    candidate = None;
                }
                (false, _) => candidate = None,
                _ => {}
            }
        }
    }
    events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    events
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(f: impl Fn(f64) -> [f64; 2]) -> Vec<(f64, [f64; 2])> {
        (0..=1000)
            .map(|i| i as f64 * 0.01)
            .map(|t| (t, f(t)))
            .collect()
    }

    #[test]
    fn nothing_is_an_event_while_the_robot_settles() {
        let s = series(|t| [300.0, if t < 0.5 { 10.0 } else { 300.0 }]);
        assert!(detect(&s, 600.0, &EventSettings::default()).is_empty());
    }

    #[test]
    fn a_lift_and_a_touch_down_are_two_events_timed_at_the_crossing() {
        let s = series(|t| [if (2.0..6.0).contains(&t) { 0.0 } else { 300.0 }, 300.0]);
        let e = detect(&s, 600.0, &EventSettings::default());
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].foot, e[0].kind), (0, EventKind::FootOff));
        assert!((e[0].time_s - 2.0).abs() < 1e-9);
        assert_eq!(e[1].kind, EventKind::FootStrike);
        assert!((e[1].time_s - 6.0).abs() < 1e-9);
    }

    #[test]
    fn chatter_shorter_than_the_hold_is_no_event() {
        // Contact lost for 50 ms at 3 s: under the 100 ms hold.
        let s = series(|t| [if (3.0..3.05).contains(&t) { 0.0 } else { 300.0 }, 0.0]);
        assert!(detect(&s, 600.0, &EventSettings::default()).is_empty());
        assert!(detect(&[], 600.0, &EventSettings::default()).is_empty());
    }
}
