//! Each parser with a fixed format (`?format=…`), unit and scale override, and a
//! nominal rate: the first bytes of the input choose them.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::parse_fixed(data));
