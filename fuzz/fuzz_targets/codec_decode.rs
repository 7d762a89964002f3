//! The chunk codec's decoder on stored bytes. With the first byte odd, the length
//! field and CRC-32 trailer are fixed up first (version 1 or 2, by bit 1), so that
//! mutations reach the zstd payload, the varints, the column kinds and the
//! predictors instead of stopping at the checksum.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::codec_decode(data));
