//! The format detector and whichever parser it picks, fed the way a serial port
//! delivers bytes: in arbitrary pieces. Feeding in pieces must give the same capture
//! as feeding the whole (the parser is a stream parser).
#![no_main]

use libfuzzer_sys::fuzz_target;
use server::ingest::parse::{ParseOptions, Parser, parse_bytes};

fuzz_target!(|data: &[u8]| {
    let Some((&split, bytes)) = data.split_first() else {
        return;
    };
    let whole = parse_bytes(bytes, ParseOptions::default());
    let mut parser = Parser::new(ParseOptions::default());
    let piece = usize::from(split).max(1);
    for chunk in bytes.chunks(piece) {
        parser.feed(chunk);
    }
    let pieces = parser.finish();
    assert_eq!(whole, pieces, "feeding in {piece}-byte pieces changed the capture");
    let s = &whole.samples;
    assert!(s.x_m_s2.len() == s.y_m_s2.len() && s.y_m_s2.len() == s.z_m_s2.len());
    assert!(s.t_s.is_empty() || s.t_s.len() == s.x_m_s2.len());
});
