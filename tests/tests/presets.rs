//! A property test of the configuration as every front reads it (the page's preset, `render
//! --preset`): structured random presets with extreme values (0, +-1e-300, +-1e308, huge
//! arrays, wrong types) in random fields of the default preset are either refused with an
//! error naming the part, the running state untouched, or accepted, and then one simulated
//! second runs without a panic, an abort or a hang. `fuzz/` has the same over arbitrary bytes
//! (`cargo fuzz run preset`).

use aaubot_core::model::RobotModel;
use aaubot_core::trajectory::GaitParams;
use aaubot_viewer::app::App;
use serde_json::Value;

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn pick<T: Clone>(&mut self, v: &[T]) -> T {
        v[(self.next() as usize) % v.len()].clone()
    }
}

/// JSON pointers of every number in `v`.
fn numbers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(at),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| numbers(x, format!("{at}/{i}"), out)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| numbers(x, format!("{at}/{k}"), out)),
        _ => {}
    }
}

#[test]
fn random_extreme_presets_are_refused_or_run_one_second() {
    let mut app = App::new(RobotModel::thesis(), GaitParams::default());
    app.set_scenario("ideal");
    let default: Value = serde_json::from_str(&app.preset_json()).unwrap();
    let mut leaves = Vec::new();
    numbers(&default, String::new(), &mut leaves);
    assert!(leaves.len() > 200, "{} numbers in a preset", leaves.len());
    let extremes: Vec<Value> = vec![
        0.into(),
        1e-300.into(),
        (-1e-300).into(),
        1e308.into(),
        (-1e308).into(),
        (-1).into(),
        u64::MAX.into(),
        Value::from(vec![1.0; 100_000]),
        Value::String("NaN".into()),
        Value::Null,
        Value::Bool(true),
    ];
    let mut rng = Lcg(2026);
    let (mut refused, mut ran) = (0, 0);
    for case in 0..150 {
        let mut v = default.clone();
        for _ in 0..1 + rng.next() % 3 {
            let at = rng.pick(&leaves);
            *v.pointer_mut(&at).unwrap() = rng.pick(&extremes);
        }
        let text = v.to_string();
        let before = app.preset_json();
        match app.load_preset(&text) {
            Err(e) => {
                assert!(!e.is_empty());
                assert_eq!(
                    app.preset_json(),
                    before,
                    "case {case}: a refused preset changed the state"
                );
                refused += 1;
            }
            Ok(()) => {
                // Accepted: one simulated second runs (or the scenario stops with its reason).
                let _ = app.seek(1.0);
                ran += 1;
                app.load_preset(&default.to_string()).unwrap();
            }
        }
    }
    assert!(refused > 20 && ran > 5, "{refused} refused, {ran} ran");
    // Text that is not JSON at all, and JSON's missing NaN / infinity, are refused.
    for bad in [
        "{",
        "NaN",
        r#"{"gait": {"average_speed_mps": NaN}}"#,
        r#"{"gait": {"step_length_m": 1e999}}"#,
        "[]",
        "\u{0}",
    ] {
        assert!(app.load_preset(bad).is_err(), "{bad}");
    }
}
