//! The bounds on every quantity that sizes an allocation or a loop, in one place: a value
//! outside them is refused when its configuration is validated, with the field named and the
//! limit stated, before any work starts (`docs/limits.md` lists them with their reasons).
//!
//! They are far outside what the thesis uses (30 s cycles, 250 Hz, 0.30 m steps) and inside
//! what one run can hold in memory and time on a small machine.

/// Shortest gait cycle, l_step / v_avg [s]: a static gait of a 1.8 m robot in under a second
/// is no static gait, and shorter cycles hold too few control samples to plan.
pub const MIN_CYCLE_S: f64 = 1.0;

/// Longest gait cycle [s] (20 times the thesis's 30 s): one cycle's reference is kept in memory.
pub const MAX_CYCLE_S: f64 = 600.0;

/// Longest step length l_step [m]: the legs reach about 0.7 m; anything longer fails V_l, but
/// the planner must not be handed 1e15.
pub const MAX_STEP_LENGTH_M: f64 = 2.0;

/// Most samples of one planned cycle (the controller's reference, a trajectory sampling):
/// about 0.5 kB each, so 125 MB at most (600 s at 400 Hz, 125 s at 2 kHz).
pub const MAX_CYCLE_SAMPLES: usize = 250_000;

/// Lowest control rate accepted [Hz]: the ideal cycle falls after 1.3 s at 100 Hz and 6.3 s at
/// 150 Hz on the Table 7.3 gait, so nothing below 100 Hz is a useful experiment.
pub const MIN_CONTROL_RATE_HZ: f64 = 100.0;

/// Below this control rate the loop does not hold the ideal cycle [Hz] (200 Hz does, 150 Hz
/// falls): runs below it are accepted with a warning.
pub const HOLDING_CONTROL_RATE_HZ: f64 = 200.0;

/// Highest control rate [Hz]: the plant runs at 2 kHz, and the control period is a whole number
/// of plant steps.
pub const MAX_CONTROL_RATE_HZ: f64 = 2000.0;

/// Longest simulated run [s] (one hour of robot time: 120 thesis cycles).
pub const MAX_SIMULATED_S: f64 = 3600.0;

/// Most frames one render writes.
pub const MAX_RENDER_FRAMES: usize = 100_000;

/// Largest configuration file read whole (a model, gait or preset in JSON) [bytes]: the
/// presets the page writes are a few kB.
pub const MAX_CONFIG_FILE_BYTES: u64 = 4 << 20;

/// Longest piece of offending input echoed in an error [bytes].
pub const MAX_ECHO_BYTES: usize = 48;

/// `text` cut to [`MAX_ECHO_BYTES`] on a character boundary, with the length of what was cut.
pub fn echo(text: &str) -> alloc::string::String {
    if text.len() <= MAX_ECHO_BYTES {
        return alloc::string::String::from(text);
    }
    let mut end = MAX_ECHO_BYTES;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    alloc::format!("{}... ({} bytes)", &text[..end], text.len())
}

/// `text` quoted (as `{:?}` writes it) and cut by [`echo`]: how an error shows offending input.
pub fn echo_quoted(text: &str) -> alloc::string::String {
    echo(&alloc::format!("{text:?}"))
}

/// `Ok` for a finite `v >= 0`; the error names `name` (a configuration key).
pub fn non_negative(name: &str, v: f64) -> Result<(), alloc::string::String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(alloc::format!("{name} = {v}: must be finite and >= 0"))
    }
}

/// `Ok` for a finite `v > 0`; the error names `name`.
pub fn positive(name: &str, v: f64) -> Result<(), alloc::string::String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(alloc::format!("{name} = {v}: must be finite and > 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echo_cuts_long_input_on_a_character_boundary() {
        assert_eq!(echo("short"), "short");
        let long = "é".repeat(1000);
        let e = echo(&long);
        assert!(e.len() < 80, "{e}");
        assert!(e.ends_with("(2000 bytes)"), "{e}");
    }
}
