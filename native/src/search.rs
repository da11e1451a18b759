//! `aaubot search`: the trajectory search of Section 7.4 on a thread pool, with a progress bar.
//! Variants are handed out by index and results stored by index, so the outcome does not depend
//! on the number of threads.

use aaubot_core::model::RobotModel;
use aaubot_core::trajectory::GaitParams;
use aaubot_core::trajectory::search::{SearchGrid, VariantResult, evaluate_variant};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Settings of one search.
#[derive(Clone, Debug)]
pub struct SearchSettings {
    /// Sampling rate over the cycle [Hz] (100).
    pub rate_hz: f64,
    /// Joint limit margin [rad] (Section 7.4: 2 deg).
    pub limit_margin_rad: f64,
    /// Worker threads (at least 1).
    pub threads: usize,
    /// Evaluate every variant over the whole cycle instead of stopping at its first failure.
    pub full_cycle: bool,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            limit_margin_rad: 2f64.to_radians(),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            full_cycle: false,
        }
    }
}

/// Evaluates every variant of `grid`; `progress(done, total)` is called from the calling thread
/// about ten times a second.
pub fn run(
    model: &RobotModel,
    grid: &SearchGrid,
    base: &GaitParams,
    settings: &SearchSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<VariantResult> {
    let total = grid.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<VariantResult>>> = Mutex::new(vec![None; total]);
    std::thread::scope(|s| {
        for _ in 0..settings.threads.max(1) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    let r = evaluate_variant(
                        model,
                        grid,
                        base,
                        i,
                        settings.rate_hz,
                        settings.limit_margin_rad,
                        !settings.full_cycle,
                    );
                    results
                        .lock()
                        .expect("no worker panics while holding the lock")[i] = Some(r);
                    done.fetch_add(1, Ordering::Relaxed);
                }
            });
        }
        loop {
            let d = done.load(Ordering::Relaxed);
            progress(d, total);
            if d >= total {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    results
        .into_inner()
        .expect("workers finished")
        .into_iter()
        .map(|r| r.expect("every variant evaluated"))
        .collect()
}

/// A one-line progress bar: `[######....] 3400/6930  12.3 s, ~11 s left`.
pub fn progress_line(done: usize, total: usize, elapsed: Duration) -> String {
    let width = 30;
    let filled = (done * width)
        .checked_div(total)
        .unwrap_or(width)
        .min(width);
    let secs = elapsed.as_secs_f64();
    let left = if done > 0 && done < total {
        format!(
            ", ~{:.0} s left",
            secs * (total - done) as f64 / done as f64
        )
    } else {
        String::new()
    };
    format!(
        "[{}{}] {done}/{total}  {secs:.1} s{left}",
        "#".repeat(filled),
        ".".repeat(width - filled)
    )
}

/// Counts of invalid variants by failed condition: (reach, angle, margin).
pub fn invalid_counts(results: &[VariantResult]) -> (usize, usize, usize) {
    let mut c = (0, 0, 0);
    for r in results {
        match r.invalid.map(|i| i.reason.condition()) {
            Some("reach") => c.0 += 1,
            Some("angle") => c.1 += 1,
            Some("margin") => c.2 += 1,
            _ => {}
        }
    }
    c
}

/// Valid and total variants per minimum pelvis height, in the grid's order.
pub fn valid_by_height(grid: &SearchGrid, results: &[VariantResult]) -> Vec<(f64, usize, usize)> {
    grid.pelvis_height_min_m
        .iter()
        .map(|&h| {
            let at: Vec<_> = results
                .iter()
                .filter(|r| r.params.pelvis_height_min_m == h)
                .collect();
            let valid = at.iter().filter(|r| r.invalid.is_none()).count();
            (h, valid, at.len())
        })
        .collect()
}

/// First failures by condition and, for V_a and V_l, by joint or leg: `("angle j3", 5236)`,
/// most frequent first (ties by name).
pub fn failure_reasons(results: &[VariantResult]) -> Vec<(String, usize)> {
    use aaubot_core::ik::IkError;
    use aaubot_core::trajectory::InvalidReason;
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for r in results {
        let Some(inv) = r.invalid else { continue };
        let key = match inv.reason {
            InvalidReason::Angle(IkError::JointLimit { joint, .. }) => format!("angle j{joint}"),
            InvalidReason::Reach(e) => match e {
                IkError::Unreachable { leg, .. }
                | IkError::AnkleOutOfReach { leg }
                | IkError::Singular { leg }
                | IkError::NoConvergence { leg } => format!("reach {leg:?}").to_lowercase(),
                _ => "reach".to_string(),
            },
            other => other.condition().to_string(),
        };
        *counts.entry(key).or_default() += 1;
    }
    let mut v: Vec<_> = counts.into_iter().collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    v
}

/// Times a search; returns the results and the seconds it took.
pub fn timed(
    model: &RobotModel,
    grid: &SearchGrid,
    base: &GaitParams,
    settings: &SearchSettings,
    progress: &mut dyn FnMut(usize, usize, Duration),
) -> (Vec<VariantResult>, f64) {
    let t = Instant::now();
    let r = run(model, grid, base, settings, &mut |d, n| {
        progress(d, n, t.elapsed())
    });
    (r, t.elapsed().as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        // Variants are handed out by index and stored by index: one thread and three give the
        // same results, bit for bit (search B at 10 Hz, full cycles).
        let model = RobotModel::thesis();
        let grid = SearchGrid::b();
        let base = GaitParams::thesis_best();
        let with = |threads| {
            let s = SearchSettings {
                rate_hz: 10.0,
                threads,
                full_cycle: true,
                ..SearchSettings::default()
            };
            run(&model, &grid, &base, &s, &mut |_, _| {})
        };
        let (one, three) = (with(1), with(3));
        assert_eq!(one.len(), 693);
        for (a, b) in one.iter().zip(&three) {
            assert_eq!(a.index, b.index);
            assert_eq!(a.min_margin_m.to_bits(), b.min_margin_m.to_bits());
            assert_eq!(a.invalid, b.invalid);
        }
        let by_height = valid_by_height(&grid, &one);
        assert_eq!(by_height.len(), 1);
        assert_eq!(by_height[0].2, 693);
        let failures: usize = failure_reasons(&one).iter().map(|f| f.1).sum();
        assert_eq!(failures + by_height[0].1, 693);
    }

    #[test]
    fn progress_line_shape() {
        let l = progress_line(15, 30, Duration::from_secs(2));
        assert!(
            l.starts_with("[###############...............] 15/30"),
            "{l}"
        );
        assert!(l.contains("~2 s left"));
    }
}
