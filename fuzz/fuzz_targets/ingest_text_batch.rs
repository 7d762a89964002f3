//! The WebSocket ingest's text batch `{"seq", "t0_s", "lines"}`: the JSON and
//! whatever lines it carries, at the stream's nominal rate. The input is used as
//! the frame itself, and (so the fuzzer reaches the line parsers quickly) as the
//! `lines` of a well-formed batch.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::ingest_text_batch(data));
