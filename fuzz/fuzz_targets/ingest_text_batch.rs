//! The WebSocket ingest's text batch `{"seq", "t0_s", "lines"}`: the JSON and
//! whatever lines it carries, at the stream's nominal rate. The input is used as
//! the frame itself, and (so the fuzzer reaches the line parsers quickly) as the
//! `lines` of a well-formed batch.
#![no_main]

use libfuzzer_sys::fuzz_target;
use server::http::ingest::{Frame, MAX_BATCH_SAMPLES, decode_frame};
use server::ingest::parse::FormatChoice;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = decode_frame(Frame::Text(&text), 400.0, FormatChoice::Auto);
    let batch = serde_json::json!({"seq": 3, "t0_s": 12.5, "lines": text}).to_string();
    if let Ok(b) = decode_frame(Frame::Text(&batch), 400.0, FormatChoice::Auto) {
        assert_eq!(b.seq, 3);
        assert!(b.block.len() <= MAX_BATCH_SAMPLES);
        assert!(b.block.t_s.len() == b.block.x_m_s2.len());
    }
});
