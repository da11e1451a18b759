//! The trajectory search of Section 7.4: a grid over the five varied parameters of Table 7.1,
//! each variant scored by its minimum stability margin over a cycle; invalid ones keep the
//! condition that failed. The grid is enumerated in a fixed order, so any runner (one thread or
//! many) that evaluates variant `i` with [`evaluate_variant`] gets the same results.

use super::{GaitParams, GaitPlan, Invalid};
use crate::model::RobotModel;
use alloc::vec::Vec;

/// Values of each varied parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchGrid {
    /// Min. pelvis height h_p,min [m].
    pub pelvis_height_min_m: Vec<f64>,
    /// Pelvis height rise h_p,max - h_p,min [m].
    pub pelvis_height_rise_m: Vec<f64>,
    /// Max. pelvis x-movement [m].
    pub pelvis_x_movement_m: Vec<f64>,
    /// Max. pelvis y-movement factor (of y_fd / 2).
    pub pelvis_y_factor: Vec<f64>,
    /// Max. torso roll [rad].
    pub torso_roll_max_rad: Vec<f64>,
}

/// `start, start + step, ...`, `count` values (computed from the index, no drift).
fn range(start: f64, step: f64, count: usize) -> Vec<f64> {
    (0..count).map(|i| start + step * i as f64).collect()
}

/// [`range`] of decimal values, each rounded to 1e-12 so that it reads as the table's decimal
/// (0.79, not 0.78999...).
fn decimals(start: f64, step: f64, count: usize) -> Vec<f64> {
    range(start, step, count)
        .into_iter()
        .map(|v| libm::round(v * 1e12) / 1e12)
        .collect()
}

const PI_14: f64 = core::f64::consts::PI / 14.0;

impl SearchGrid {
    /// Search A as Table 7.1 prints it: 9 x 9 x 11 x 7 = 6237 variants (h_p,min 0.71-0.79 m).
    pub fn a() -> Self {
        Self {
            pelvis_height_min_m: decimals(0.71, 0.01, 9),
            pelvis_height_rise_m: alloc::vec![0.03],
            pelvis_x_movement_m: decimals(0.06, 0.015, 9),
            pelvis_y_factor: decimals(0.8, 0.05, 11),
            torso_roll_max_rad: range(0.0, 0.4 * PI_14, 7),
        }
    }

    /// Search B of Table 7.1: 3 x 11 x 7 x 3 = 693 variants.
    pub fn b() -> Self {
        Self {
            pelvis_height_min_m: alloc::vec![0.78],
            pelvis_height_rise_m: alloc::vec![0.025, 0.03, 0.035],
            pelvis_x_movement_m: decimals(0.135, 0.003, 11),
            pelvis_y_factor: decimals(1.04, 0.02, 7),
            torso_roll_max_rad: alloc::vec![1.6 * PI_14, 1.8 * PI_14, 2.0 * PI_14],
        }
    }

    /// Search C, our extension (not in the thesis): a wider neighbourhood of Table 7.3 than B,
    /// for studies of how the margin falls off around it: 5 x 3 x 7 x 6 x 5 = 3150 variants.
    pub fn c() -> Self {
        Self {
            pelvis_height_min_m: decimals(0.770, 0.005, 5),
            pelvis_height_rise_m: alloc::vec![0.02, 0.03, 0.04],
            pelvis_x_movement_m: decimals(0.09, 0.015, 7),
            pelvis_y_factor: decimals(0.98, 0.04, 6),
            torso_roll_max_rad: range(1.2 * PI_14, 0.4 * PI_14, 5),
        }
    }

    /// Number of variants.
    pub fn len(&self) -> usize {
        self.pelvis_height_min_m.len()
            * self.pelvis_height_rise_m.len()
            * self.pelvis_x_movement_m.len()
            * self.pelvis_y_factor.len()
            * self.torso_roll_max_rad.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Variant `i` (row-major: torso roll fastest), on top of the fixed parameters of `base`.
    pub fn variant(&self, base: &GaitParams, i: usize) -> GaitParams {
        let mut r = i;
        let mut pick = |v: &Vec<f64>| {
            let k = r % v.len();
            r /= v.len();
            v[k]
        };
        let roll = pick(&self.torso_roll_max_rad);
        let y = pick(&self.pelvis_y_factor);
        let x = pick(&self.pelvis_x_movement_m);
        let rise = pick(&self.pelvis_height_rise_m);
        let h = pick(&self.pelvis_height_min_m);
        GaitParams {
            pelvis_height_min_m: h,
            pelvis_height_rise_m: rise,
            pelvis_x_movement_m: x,
            pelvis_y_factor: y,
            torso_roll_max_rad: roll,
            ..base.clone()
        }
    }
}

/// The score of one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantResult {
    /// Index in the grid.
    pub index: usize,
    /// The gait.
    pub params: GaitParams,
    /// Minimum margin over the samples taken [m] (up to the failure for an invalid variant
    /// stopped early).
    pub min_margin_m: f64,
    /// When the margin was smallest [s].
    pub min_margin_time_s: f64,
    /// The first failed validity condition, `None` for a valid variant.
    pub invalid: Option<Invalid>,
}

/// Evaluates variant `index` of `grid` at `rate_hz` with the limit margin of Section 7.4. With
/// `stop_early`, like the thesis's assertion blocks, an invalid variant stops at its first
/// failure; without it every variant is sampled over the whole cycle (its margin then covers
/// every reachable sample).
pub fn evaluate_variant(
    model: &RobotModel,
    grid: &SearchGrid,
    base: &GaitParams,
    index: usize,
    rate_hz: f64,
    limit_margin_rad: f64,
    stop_early: bool,
) -> VariantResult {
    let params = grid.variant(base, index);
    let (min_margin_m, min_margin_time_s, invalid) = match GaitPlan::new(model, &params) {
        Ok(plan) => {
            let ev = plan.evaluate(rate_hz, limit_margin_rad, stop_early);
            (ev.min_margin_m, ev.min_margin_time_s, ev.first_invalid)
        }
        // A grid value outside the parameters' domain: not a gait at all.
        Err(_) => (
            f64::NEG_INFINITY,
            0.0,
            Some(Invalid {
                time_s: 0.0,
                reason: super::InvalidReason::Margin(f64::NEG_INFINITY),
            }),
        ),
    };
    VariantResult {
        index,
        params,
        min_margin_m,
        min_margin_time_s,
        invalid,
    }
}

/// The best valid variant: largest minimum margin, ties to the lower index.
pub fn best(results: &[VariantResult]) -> Option<&VariantResult> {
    results
        .iter()
        .filter(|r| r.invalid.is_none())
        .max_by(|a, b| {
            a.min_margin_m
                .total_cmp(&b.min_margin_m)
                .then(b.index.cmp(&a.index))
        })
}

/// The gait a dysfunctional pattern walks: `base` itself when it is valid under its pattern
/// (Figure 7.2's conditions at 100 Hz with the 2 deg limit margin), else the most stable valid
/// variant of search A around it (Table 7.1's grid, the pattern kept): "the gait search finds
/// the most stable variant under the pattern". `Err` with `base`'s first failure when no
/// variant is valid.
pub fn gait_for_pattern(model: &RobotModel, base: &GaitParams) -> Result<GaitParams, Invalid> {
    let margin = 2f64.to_radians();
    let plan = GaitPlan::new(model, base).map_err(|_| Invalid {
        time_s: 0.0,
        reason: super::InvalidReason::NoSamples,
    })?;
    let ev = plan.evaluate(100.0, margin, true);
    let Some(first) = ev.first_invalid else {
        return Ok(base.clone());
    };
    let grid = SearchGrid::a();
    let results: Vec<VariantResult> = (0..grid.len())
        .map(|i| evaluate_variant(model, &grid, base, i, 100.0, margin, true))
        .collect();
    best(&results).map(|b| b.params.clone()).ok_or(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_sizes_of_table_7_1() {
        assert_eq!(SearchGrid::a().len(), 6237);
        assert_eq!(SearchGrid::b().len(), 693);
        assert_eq!(SearchGrid::c().len(), 3150);
        let b = SearchGrid::b();
        let last = b.pelvis_x_movement_m.last().copied().unwrap();
        assert!((last - 0.165).abs() < 1e-12);
        assert!((b.pelvis_y_factor.last().unwrap() - 1.16).abs() < 1e-12);
        let a = SearchGrid::a();
        assert!((a.torso_roll_max_rad[6] - 2.4 * PI_14).abs() < 1e-12);
        assert!((a.pelvis_y_factor[10] - 1.3).abs() < 1e-12);
        assert!((a.pelvis_x_movement_m[8] - 0.18).abs() < 1e-12);
    }

    #[test]
    fn variants_enumerate_every_combination_once() {
        let g = SearchGrid::b();
        let base = GaitParams::thesis_best();
        let mut seen: Vec<[u64; 5]> = (0..g.len())
            .map(|i| g.variant(&base, i).varied().map(f64::to_bits))
            .collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), g.len());
    }
}
