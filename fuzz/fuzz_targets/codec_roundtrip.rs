//! The chunk codec round trip: any block of quantised values with non-decreasing
//! times encodes, and decodes to the same values and to within 0.5 µs in time.
#![no_main]

use libfuzzer_sys::fuzz_target;
use server::store::codec::{SampleBlock, decode_chunk, encode_chunk};

fuzz_target!(|data: &[u8]| {
    let Some((&q, rest)) = data.split_first() else {
        return;
    };
    // ADXL345 full-resolution LSB, or a decimal quantum of a sketch's printout.
    let quantum = [0.0039 * 9.80665, 0.01, 0.001, 1.0][usize::from(q & 3)];
    let uniform = q & 4 != 0;
    let mut block = SampleBlock::with_capacity(rest.len() / 8);
    let mut t = 0.0;
    for (i, s) in rest.chunks_exact(8).enumerate() {
        let c = |k: usize| f64::from(i16::from_le_bytes([s[2 * k], s[2 * k + 1]]));
        t = if uniform { i as f64 * 1e-3 } else { t + f64::from(s[6]) * 1e-4 };
        block.push(t, [c(0) * quantum, c(1) * quantum, c(2) * quantum]);
    }
    if block.is_empty() {
        return;
    }
    let bytes = encode_chunk(&block, quantum).expect("a valid block encodes");
    let back = decode_chunk(&bytes).expect("an encoded chunk decodes");
    assert_eq!(back.len(), block.len());
    for (a, b) in back.t_s.iter().zip(&block.t_s) {
        assert!((a - b).abs() <= 0.5e-6 + 1e-12 * b.abs(), "time {a} vs {b}");
    }
    for (axis, (a, b)) in back.axes().into_iter().zip(block.axes()).enumerate() {
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() <= quantum * 1e-9, "axis {axis}: {u} vs {v}");
        }
    }
});
