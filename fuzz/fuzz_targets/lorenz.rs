//! Arbitrary RS485 bytes into both decoder modes: no panic, telegrams within their limits.
#![no_main]
use aaubot_core::io::lorenz::{LorenzDecoder, LorenzEvent};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for mut d in [
        LorenzDecoder::new(),
        LorenzDecoder::streaming(2),
        LorenzDecoder::streaming(1),
    ] {
        d.feed(data, |e| {
            if let LorenzEvent::Telegram(t) = e {
                assert!(t.data().len() <= 255);
            }
        });
    }
});
