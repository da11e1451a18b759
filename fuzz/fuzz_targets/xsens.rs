//! Arbitrary RS232 bytes: no panic; every frame's MTData parse returns a value or an error.
#![no_main]
use aaubot_core::io::xsens::{MtDecoder, MtEvent, parse_mtdata};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut d = MtDecoder::new();
    d.feed(data, |e| {
        if let MtEvent::Frame(f) = e {
            let _ = parse_mtdata(f.data, 0x0806, 0x0000_0001);
            let _ = parse_mtdata(f.data, 0x0004, 0x0000_0005);
        }
    });
});
