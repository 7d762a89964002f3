//! The format detector and whichever parser it picks, fed the way a serial port
//! delivers bytes: in arbitrary pieces. Feeding in pieces must give the same capture
//! as feeding the whole (the parser is a stream parser).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| vibrolab_fuzz::parse_auto(data));
