//! The chunk codec round trip: any block of finite values (counts, or arbitrary
//! `f64`s off any grid) with non-decreasing times encodes, and decodes to the
//! same values bit for bit and to within 0.5 µs in time.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::codec_roundtrip(data));
