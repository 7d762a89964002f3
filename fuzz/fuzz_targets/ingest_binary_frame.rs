//! The WebSocket ingest's binary `VLB1` frame decoder (docs/ingest-protocol.md).
#![no_main]

use libfuzzer_sys::fuzz_target;
use server::http::ingest::{BINARY_HEADER_LEN, Frame, decode_frame};
use server::ingest::parse::FormatChoice;

fuzz_target!(|data: &[u8]| {
    if let Ok(batch) = decode_frame(Frame::Binary(data), 400.0, FormatChoice::Auto) {
        // A frame that decodes holds exactly n samples of 12 bytes after the header.
        assert_eq!(data.len(), BINARY_HEADER_LEN + 12 * batch.block.len());
        assert!(batch.seq >= 0);
        assert!(batch.quantum_m_s2.is_finite() && batch.quantum_m_s2 > 0.0);
    }
});
