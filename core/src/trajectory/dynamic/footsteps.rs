//! The footstep plan of a dynamic walk: from standing, feet side by side, through a half step,
//! steps of the commanded length, and a closing step that brings the feet side by side again.

use super::DynamicParams;
use alloc::vec::Vec;

/// One step: the `side` foot (0 right, 1 left) lifts at `lift_s` and lands at `land_s` with
/// its toe joint at `x_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footstep {
    /// The swinging foot: 0 right, 1 left.
    pub side: usize,
    /// Lift-off (end of its toe off) [s].
    pub lift_s: f64,
    /// Touch-down (heel strike) [s].
    pub land_s: f64,
    /// Where it stood: its toe joint's x [m].
    pub from_x_m: f64,
    /// Where it lands: its toe joint's x when flat [m].
    pub to_x_m: f64,
}

/// The steps of `p`: `p.steps` of them, the first a half step (the walk accelerates), the last
/// the closing step (the feet end side by side), the rest `p.step_length_m()` each; the right
/// foot first. Step k lifts at `p.first_lift_s() + k (t_ss + t_ds)`.
pub fn plan(p: &DynamicParams) -> Vec<Footstep> {
    let length = p.step_length_m();
    let mut x = [0.0f64; 2];
    let mut steps = Vec::with_capacity(p.steps);
    for k in 0..p.steps {
        let side = k % 2;
        let other = x[1 - side];
        let ahead = if k == 0 {
            0.5 * length
        } else if k + 1 == p.steps {
            0.0
        } else {
            length
        };
        let lift_s = p.first_lift_s() + k as f64 * (p.single_support_s() + p.double_support_s());
        steps.push(Footstep {
            side,
            lift_s,
            land_s: lift_s + p.single_support_s(),
            from_x_m: x[side],
            to_x_m: other + ahead,
        });
        x[side] = other + ahead;
    }
    steps
}
