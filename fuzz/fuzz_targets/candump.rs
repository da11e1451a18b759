//! Arbitrary text as a candump log line: parse returns a line or a typed error.
#![no_main]
use aaubot_core::io::can::parse_candump;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = core::str::from_utf8(data) {
        for line in s.lines() {
            let _ = parse_candump(line);
        }
    }
});
