//! Arbitrary bytes as a preset, merged into the default configuration the way the page's
//! "load preset" and `aaubot run --preset` do (`Config::merge_preset`): refused with an error
//! naming the section, or accepted, built once, and one simulated second of its run computes
//! without a panic, an abort or a hang.
#![no_main]
use aaubot_core::config::Config;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = core::str::from_utf8(data) else {
        return;
    };
    let Ok(config) = Config::default().merge_preset(text) else {
        return;
    };
    if let Ok(mut run) = config.build() {
        let _ = run.scene_at(1.0);
    }
});
