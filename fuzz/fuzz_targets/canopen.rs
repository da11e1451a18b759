//! Any 11-bit id and 0-8 bytes: decode never panics, and what decodes re-encodes to its frame id.
#![no_main]
use aaubot_core::io::{can::CanFrame, canopen};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let id = u16::from_le_bytes([data[0], data[1]]) & 0x7FF;
    let body = &data[2..data.len().min(10)];
    if let Some(frame) = CanFrame::data_frame(id, body)
        && let Ok(msg) = canopen::decode(&frame)
    {
        assert_eq!(canopen::encode(&msg).map(|f| f.cob_id()), Ok(id));
    }
});
