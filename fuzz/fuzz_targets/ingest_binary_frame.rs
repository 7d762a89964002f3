//! The WebSocket ingest's binary `VLB1` frame decoder (docs/ingest-protocol.md).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::ingest_binary_frame(data));
