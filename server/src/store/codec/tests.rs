//! Unit tests of the chunk codec: reference values of its parts, round trips
//! of each column kind, the version-1 chunks committed before version 2, and
//! properties (exact round trip, corruption is an error, never a panic).

use super::checksum::crc32;
use super::varint::{MAX_VARINT_LEN, VarintReader, unzigzag, write_varint, zigzag};
use super::*;
use proptest::prelude::*;

const LSB_M_S2: f64 = 0.0039 * 9.80665;

fn uniform_block(n: usize, fs_hz: f64, mut counts: impl FnMut(usize) -> [i64; 3]) -> SampleBlock {
    let mut block = SampleBlock::with_capacity(n);
    for i in 0..n {
        let c = counts(i);
        block.push(
            i as f64 / fs_hz,
            [
                c[0] as f64 * LSB_M_S2,
                c[1] as f64 * LSB_M_S2,
                c[2] as f64 * LSB_M_S2,
            ],
        );
    }
    block
}

/// The blocks whose version-1 chunks are committed in `testdata/`: a short
/// one (uniform time, fixed predictors, a decimal quantum) and a longer one
/// (jittered time in µs deltas, LPC on a tone, ADXL345 counts).
fn golden_v1_blocks() -> [(SampleBlock, f64, &'static [u8]); 2] {
    let short = SampleBlock::new(
        (0..12).map(|i| 100.0 + f64::from(i) / 400.0).collect(),
        (0..12).map(|i| f64::from(i * 7 - 40) / 100.0).collect(),
        (0..12).map(|i| f64::from(-i) / 100.0).collect(),
        (0..12).map(|i| f64::from(981 + i % 3) / 100.0).collect(),
    )
    .unwrap();
    let mut tone = uniform_block(300, 1000.0, |i| {
        let phase = 2.0 * std::f64::consts::PI * 37.0 * i as f64 / 1000.0;
        let v = (900.0 * phase.sin()).round() as i64;
        [v, -v / 3 + (i % 5) as i64, 256 + (i % 2) as i64]
    });
    for (i, t) in tone.t_s.iter_mut().enumerate() {
        *t = 3.0 + (i as f64 * 1.0 + if i % 4 == 0 { 0.25 } else { 0.0 }) * 1e-3;
    }
    [
        (
            short,
            0.01,
            include_bytes!("../testdata/codec_v1_short.bin"),
        ),
        (
            tone,
            LSB_M_S2,
            include_bytes!("../testdata/codec_v1_tone.bin"),
        ),
    ]
}

#[test]
fn version_1_chunks_still_decode_as_they_did() {
    for (block, quantum, bytes) in golden_v1_blocks() {
        let header = read_header(bytes).unwrap();
        assert_eq!(header.version, 1);
        assert_eq!(header.quantum_m_s2, quantum);
        assert!(
            header
                .columns
                .iter()
                .all(|c| matches!(c, ColumnEncoding::Quantised(_)))
        );
        let decoded = decode_chunk(bytes).unwrap();
        // The values were on the grid, so version 1 stored them bit for bit.
        assert_eq!(decoded.axes(), block.axes());
        for (a, b) in decoded.t_s.iter().zip(&block.t_s) {
            assert!((a - b).abs() <= 0.5e-6, "{a} vs {b}");
        }
        // And the checks still hold: a flipped payload byte is an error.
        let mut damaged = bytes.to_vec();
        damaged[50] ^= 0x10;
        assert!(decode_chunk(&damaged).is_err());
    }
    let [(_, _, short), (_, _, tone)] = golden_v1_blocks();
    assert!(matches!(
        read_header(short).unwrap().time,
        TimeEncoding::Uniform { dt_s } if (dt_s - 0.0025).abs() < 1e-12
    ));
    let tone = read_header(tone).unwrap();
    assert_eq!(tone.time, TimeEncoding::Deltas);
    assert!(matches!(
        tone.columns[0],
        ColumnEncoding::Quantised(PredictorKind::Lpc { .. })
    ));
}

#[test]
fn grid_columns_cost_what_they_did_in_version_1() {
    // Two-decimal values (0.01 m/s²) and ADXL345 counts: every column stays
    // quantised with the predictor version 1 chose, and the zstd frame is the
    // version-1 frame byte for byte, so a chunk grows by the 3 column kind
    // bytes of the header and nothing else.
    for (block, quantum, v1) in golden_v1_blocks() {
        let v2 = encode_chunk(&block, quantum).unwrap();
        let (old, new) = (read_header(v1).unwrap(), read_header(&v2).unwrap());
        assert_eq!(new.version, 2);
        assert_eq!(new.columns, old.columns);
        assert_eq!(new.time, old.time);
        assert_eq!(
            v2[Layout::V2.header_len..v2.len() - TRAILER_LEN],
            v1[Layout::V1.header_len..v1.len() - TRAILER_LEN]
        );
        assert_eq!(v2.len(), v1.len() + 3);
        let n = block.len() as f64;
        eprintln!(
            "{} samples, quantum {quantum}: {:.2} bytes/sample (version 1: {:.2})",
            block.len(),
            v2.len() as f64 / n,
            v1.len() as f64 / n
        );
    }
}

#[test]
fn a_grid_column_is_stored_exactly_when_that_is_smaller() {
    // Powers of two on a unit grid: the integers take up to six varint bytes
    // and no predictor helps, while their bit patterns differ only in the
    // exponent, whose planes zstd squeezes to under a byte a value.
    let n = 4096;
    let mut state = 7u64;
    let powers: Vec<f64> = (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            f64::from(1u32 << ((state >> 59) as u32)) * f64::from(1u32 << ((state >> 33) % 16))
        })
        .collect();
    let counts: Vec<f64> = (0..n).map(|i| (i % 5) as f64).collect();
    let block = SampleBlock::new(
        (0..n).map(|i| i as f64 * 1e-3).collect(),
        powers.clone(),
        counts,
        powers.iter().map(|v| -v).collect(),
    )
    .unwrap();
    let (columns, size) = exact_round_trip(&block, 1.0);
    assert!(
        matches!(
            columns,
            [
                ColumnEncoding::Exact,
                ColumnEncoding::Quantised(_),
                ColumnEncoding::Exact
            ]
        ),
        "{columns:?}"
    );
    let per_value = size as f64 / (3 * n) as f64;
    eprintln!("powers of two: {per_value:.2} bytes per value");
    assert!(per_value < 1.5, "{per_value} bytes per value");
}

#[test]
fn a_version_1_chunk_in_g_decodes_on_its_own_grid() {
    // Written by version 1 from hundredths of g scaled by g₀, with quantum
    // g₀ / 100: version 1 decoded k · quantum (one ulp off now and then), and
    // so it must still, though version 2 would store them as (k / 100) · g₀.
    let g0 = analysis::units::STANDARD_GRAVITY_M_S2;
    let bytes: &[u8] = include_bytes!("../testdata/codec_v1_g.bin");
    let header = read_header(bytes).unwrap();
    assert_eq!((header.version, header.quantum_m_s2), (1, g0 / 100.0));
    let decoded = decode_chunk(bytes).unwrap();
    let k = (0..20).map(|i| f64::from(i * 7 - 60));
    let version_1: Vec<f64> = k.map(|k| k * (g0 / 100.0)).collect();
    assert_eq!(decoded.x_m_s2, version_1);
    assert_eq!(decoded.z_m_s2, vec![100.0 * (g0 / 100.0); 20]);
    // Some of those differ from the parser's value by an ulp: the test can fail.
    let parsed: Vec<f64> = (0..20)
        .map(|i| f64::from(i * 7 - 60) / 100.0 * g0)
        .collect();
    assert_ne!(decoded.x_m_s2, parsed);
}

#[test]
fn crc32_check_value() {
    // The standard CRC-32 check value (Rocksoft model, "CRC-32/ISO-HDLC").
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

#[test]
fn zigzag_maps_small_magnitudes_to_small_codes() {
    // Protocol Buffers encoding table: 0→0, −1→1, 1→2, −2→3, 2147483647→4294967294.
    for (v, u) in [
        (0, 0),
        (-1, 1),
        (1, 2),
        (-2, 3),
        (2_147_483_647, 4_294_967_294),
    ] {
        assert_eq!(zigzag(v), u);
        assert_eq!(unzigzag(u), v);
    }
    assert_eq!(unzigzag(zigzag(i64::MIN)), i64::MIN);
}

#[test]
fn varint_matches_leb128_examples() {
    // LEB128 examples from the DWARF standard: 2 → 02, 127 → 7f, 128 → 80 01, 624485 → e5 8e 26.
    for (u, bytes) in [
        (2u64, vec![0x02]),
        (127, vec![0x7f]),
        (128, vec![0x80, 0x01]),
        (624_485, vec![0xe5, 0x8e, 0x26]),
    ] {
        let mut out = Vec::new();
        write_varint(u, &mut out);
        assert_eq!(out, bytes);
        let mut reader = VarintReader {
            bytes: &out,
            pos: 0,
        };
        assert_eq!(reader.next(), Ok(u));
    }
    let mut max = Vec::new();
    write_varint(u64::MAX, &mut max);
    assert_eq!(max.len(), MAX_VARINT_LEN);
    assert_eq!(
        VarintReader {
            bytes: &max,
            pos: 0
        }
        .next(),
        Ok(u64::MAX)
    );
    let overlong = [0xffu8; 10];
    assert!(
        VarintReader {
            bytes: &overlong,
            pos: 0
        }
        .next()
        .is_err()
    );
}

#[test]
fn uniform_block_round_trips_exactly_and_uses_uniform_time() {
    let block = uniform_block(5000, 1000.0, |i| {
        let s = (i as f64 * 0.3).sin();
        [(s * 200.0) as i64, -(s * 50.0) as i64, 256 + (i % 7) as i64]
    });
    let bytes = encode_chunk(&block, LSB_M_S2).unwrap();
    let header = read_header(&bytes).unwrap();
    assert_eq!(header.samples, 5000);
    assert!(matches!(header.time, TimeEncoding::Uniform { dt_s } if (dt_s - 1e-3).abs() < 1e-15));
    let decoded = decode_chunk(&bytes).unwrap();
    assert_eq!(decoded.x_m_s2, block.x_m_s2);
    assert_eq!(decoded.y_m_s2, block.y_m_s2);
    assert_eq!(decoded.z_m_s2, block.z_m_s2);
    for (a, b) in decoded.t_s.iter().zip(&block.t_s) {
        assert!((a - b).abs() <= 0.5e-6, "{a} vs {b}");
    }
}

#[test]
fn jittered_time_uses_microsecond_deltas() {
    // Device timestamps printed in ms with arrival jitter: not uniform.
    let mut block = uniform_block(100, 400.0, |i| [i as i64, 0, 0]);
    for (i, t) in block.t_s.iter_mut().enumerate() {
        *t = (i as f64 * 2.5 + if i % 3 == 0 { 1.0 } else { 0.0 }).floor() * 1e-3;
    }
    let bytes = encode_chunk(&block, LSB_M_S2).unwrap();
    assert_eq!(read_header(&bytes).unwrap().time, TimeEncoding::Deltas);
    let decoded = decode_chunk(&bytes).unwrap();
    for (a, b) in decoded.t_s.iter().zip(&block.t_s) {
        assert!((a - b).abs() <= 0.5e-6, "{a} vs {b}");
    }
    assert_eq!(decoded.x_m_s2, block.x_m_s2);
}

#[test]
fn single_sample_and_repeated_times_round_trip() {
    let one = SampleBlock::new(vec![12.5], vec![1.0], vec![-2.0], vec![9.81]).unwrap();
    let decoded = decode_chunk(&encode_chunk(&one, 0.01).unwrap()).unwrap();
    assert_eq!(decoded.t_s, vec![12.5]);
    assert_eq!(decoded.z_m_s2, vec![9.81]);
    let same_time =
        SampleBlock::new(vec![1.0; 3], vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]).unwrap();
    let decoded = decode_chunk(&encode_chunk(&same_time, 0.01).unwrap()).unwrap();
    assert_eq!(decoded.t_s, vec![1.0; 3]);
}

#[test]
fn tones_pick_lpc_a_random_walk_a_delta_and_silence_order_zero() {
    let round_trip = |block: &SampleBlock| {
        let bytes = encode_chunk(block, LSB_M_S2).unwrap();
        assert_eq!(decode_chunk(&bytes).unwrap().axes(), block.axes());
        read_header(&bytes).unwrap().columns.map(|c| match c {
            ColumnEncoding::Quantised(kind) => kind,
            other => panic!("counts are quantised, not {other:?}"),
        })
    };
    // A sine is exactly AR(2): LPC leaves only the rounding to counts.
    let tone = uniform_block(4096, 1000.0, |i| {
        let phase = 2.0 * std::f64::consts::PI * 20.0 * i as f64 / 1000.0;
        let v = (2000.0 * phase.sin()).round() as i64;
        [v, -v, 256 + v / 2]
    });
    for kind in round_trip(&tone) {
        assert!(matches!(kind, PredictorKind::Lpc { .. }), "{kind:?}");
    }
    // A random walk: its first difference is white, so the delta is optimal.
    let mut state = 1u64;
    let mut walk = 0i64;
    let noisy = uniform_block(4096, 1000.0, |_| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        walk += ((state >> 60) as i64) - 7;
        [walk, walk, walk]
    });
    assert_eq!(round_trip(&noisy), [PredictorKind::Fixed { order: 1 }; 3]);
    let silent = uniform_block(4096, 1000.0, |_| [0, 0, 0]);
    assert_eq!(round_trip(&silent), [PredictorKind::Fixed { order: 0 }; 3]);
}

#[test]
fn extreme_lpc_inputs_round_trip() {
    // Full-scale square wave and alternating ±4096: Levinson meets |k| → 1.
    let square = uniform_block(2048, 3200.0, |i| {
        let v = if (i / 16) % 2 == 0 { 4095 } else { -4096 };
        [
            v,
            if i % 2 == 0 { 4095 } else { -4096 },
            (i as i64 * 37) % 8191 - 4096,
        ]
    });
    let bytes = encode_chunk(&square, LSB_M_S2).unwrap();
    assert_eq!(decode_chunk(&bytes).unwrap().axes(), square.axes());
}

#[test]
fn invalid_blocks_are_rejected_naming_the_column() {
    let field = |e: CodecError| match e {
        CodecError::InvalidBlock { field, .. } => field,
        other => panic!("unexpected {other:?}"),
    };
    let ok = || SampleBlock::new(vec![0.0, 1.0], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]).unwrap();
    let mut b = ok();
    b.y_m_s2.pop();
    assert_eq!(field(encode_chunk(&b, 0.01).unwrap_err()), "y_m_s2");
    let mut b = ok();
    b.z_m_s2[1] = f64::NAN;
    assert_eq!(field(encode_chunk(&b, 0.01).unwrap_err()), "z_m_s2");
    let mut b = ok();
    b.t_s[1] = -1.0;
    assert_eq!(field(encode_chunk(&b, 0.01).unwrap_err()), "t_s");
    assert_eq!(field(encode_chunk(&ok(), 0.0).unwrap_err()), "quantum_m_s2");
    assert_eq!(
        field(encode_chunk(&ok(), f64::NAN).unwrap_err()),
        "quantum_m_s2"
    );
    assert_eq!(
        field(encode_chunk(&SampleBlock::default(), 0.01).unwrap_err()),
        "t_s"
    );
    assert_eq!(
        field(encode_chunks(&ok(), 0.01, 0).unwrap_err()),
        "samples_per_chunk"
    );
}

#[test]
fn every_single_byte_corruption_is_detected() {
    let block = uniform_block(300, 1000.0, |i| [i as i64 % 17, -(i as i64), 256]);
    let bytes = encode_chunk(&block, LSB_M_S2).unwrap();
    for i in 0..bytes.len() {
        for flip in [0x01u8, 0x80, 0xff] {
            let mut damaged = bytes.clone();
            damaged[i] ^= flip;
            assert!(
                decode_chunk(&damaged).is_err(),
                "byte {i} ^ {flip:#x} went unnoticed"
            );
        }
    }
    for len in 0..bytes.len() {
        assert!(
            decode_chunk(&bytes[..len]).is_err(),
            "truncation to {len} went unnoticed"
        );
    }
    let mut future = bytes.clone();
    future[4] = 3;
    assert_eq!(
        decode_chunk(&future),
        Err(CodecError::UnsupportedVersion { version: 3 })
    );
}

#[test]
fn chunks_cover_the_block_with_their_time_spans() {
    let block = uniform_block(10_000, 1000.0, |i| [i as i64, 0, 0]);
    let chunks = encode_chunks(&block, LSB_M_S2, DEFAULT_SAMPLES_PER_CHUNK).unwrap();
    assert_eq!(
        chunks.iter().map(|c| c.samples).collect::<Vec<_>>(),
        [4096, 4096, 1808]
    );
    assert_eq!(chunks[1].t_start_s, 4.096);
    assert_eq!(chunks[1].t_end_s, 8.191);
    assert!(chunks[1].overlaps(8.0, 9.0) && !chunks[0].overlaps(4.2, 9.0));
    let window = decode_window(
        chunks
            .iter()
            .filter(|c| c.overlaps(4.0, 4.2))
            .map(|c| c.bytes.as_slice()),
        4.0,
        4.2,
    )
    .unwrap();
    assert_eq!(window.len(), 201);
    assert_eq!(window.x_m_s2, block.window(4.0, 4.2).x_m_s2);
    assert_eq!(chunk_ranges(0, 10).count(), 0);
}

/// Encodes with `quantum`, checks the bit-exact round trip, and answers the
/// column encodings and the chunk's size.
fn exact_round_trip(block: &SampleBlock, quantum: f64) -> ([ColumnEncoding; 3], usize) {
    let bytes = encode_chunk(block, quantum).unwrap();
    let decoded = decode_chunk(&bytes).unwrap();
    for (a, b) in decoded.axes().iter().zip(block.axes()) {
        let bits = |c: &[f64]| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(a), bits(b));
    }
    (read_header(&bytes).unwrap().columns, bytes.len())
}

#[test]
fn exponent_notation_values_are_stored_exactly() {
    // pandas' full precision and numpy's %.9g: no common decimal grid.
    let printed = [
        "-8.71113e-05",
        "1.2246468e-16",
        "0.99999998",
        "-0.000123456789012",
        "9.8066500000000005",
        "3.0000000000000004",
    ];
    let values: Vec<f64> = printed.iter().map(|p| p.parse().unwrap()).collect();
    let n = values.len();
    let block = SampleBlock::new(
        (0..n).map(|i| i as f64 * 1e-3).collect(),
        values.clone(),
        values.iter().map(|v| -v).collect(),
        values.iter().rev().copied().collect(),
    )
    .unwrap();
    for quantum in [0.01, 1e-9, LSB_M_S2] {
        let (columns, _) = exact_round_trip(&block, quantum);
        assert!(
            columns
                .iter()
                .all(|c| !matches!(c, ColumnEncoding::Quantised(_))),
            "{columns:?}"
        );
    }
}

#[test]
fn values_printed_in_g_are_quantised_as_the_parser_scaled_them() {
    // A sketch printing g with two decimals: the parser's 0.98 × 9.80665, which
    // is not always 98 × 0.0980665, the version-1 grid point.
    let g0 = analysis::units::STANDARD_GRAVITY_M_S2;
    let block = uniform_block(4096, 1000.0, |i| {
        let v = (300.0 * (i as f64 * 0.2).sin()) as i64;
        [v, -v, 100 + (i % 3) as i64]
    });
    let in_g = |c: &Vec<f64>| -> Vec<f64> {
        c.iter()
            .map(|v| (v / LSB_M_S2).round() / 100.0 * g0)
            .collect()
    };
    let block = SampleBlock::new(
        block.t_s.clone(),
        in_g(&block.x_m_s2),
        in_g(&block.y_m_s2),
        in_g(&block.z_m_s2),
    )
    .unwrap();
    let (columns, _) = exact_round_trip(&block, g0 / 100.0);
    assert!(
        columns
            .iter()
            .all(|c| matches!(c, ColumnEncoding::Quantised(_))),
        "{columns:?}"
    );
}

#[test]
fn values_a_few_ulps_off_the_grid_are_corrected_and_stay_small() {
    // Hundredths computed as k × 0.01 (4.3100000000000005), not printed and
    // parsed (4.31 = 431 / 100): one ulp off the decimal grid, now and then.
    let tone = uniform_block(4096, 1000.0, |i| {
        let v = (300.0 * (i as f64 * 0.2).sin()) as i64;
        [v, -v, 981 + (i % 3) as i64]
    });
    let scaled =
        |c: &Vec<f64>| -> Vec<f64> { c.iter().map(|v| (v / LSB_M_S2).round() * 0.01).collect() };
    let block = SampleBlock::new(
        tone.t_s.clone(),
        scaled(&tone.x_m_s2),
        scaled(&tone.y_m_s2),
        scaled(&tone.z_m_s2),
    )
    .unwrap();
    let (columns, size) = exact_round_trip(&block, 0.01);
    // z, 9.81 ..= 9.83, happens to be on the grid.
    assert!(
        matches!(
            columns,
            [
                ColumnEncoding::Corrected(_),
                ColumnEncoding::Corrected(_),
                ColumnEncoding::Quantised(_)
            ]
        ),
        "{columns:?}"
    );
    // The integer path plus a fraction of a byte of corrections; exact would take ~6.
    assert!(size < 3 * 4096 * 2, "{size} bytes");

    // −0.0 is one ulp below +0.0.
    let zeros = SampleBlock::new(
        vec![0.0, 1.0, 2.0],
        vec![-0.0, 0.0, 0.25],
        vec![0.0; 3],
        vec![1.0; 3],
    )
    .unwrap();
    let (columns, _) = exact_round_trip(&zeros, 0.01);
    assert!(matches!(columns[0], ColumnEncoding::Corrected(_)));
    assert!(matches!(columns[1], ColumnEncoding::Quantised(_)));
}

#[test]
fn values_beyond_the_integer_range_are_stored_exactly() {
    let block = SampleBlock::new(
        vec![0.0, 1.0],
        vec![1e300, -1e-300],
        vec![f64::MAX, f64::MIN_POSITIVE],
        vec![5e-324, 0.0],
    )
    .unwrap();
    let (columns, _) = exact_round_trip(&block, 0.01);
    assert_eq!(columns[0], ColumnEncoding::Exact);
    assert_eq!(columns[1], ColumnEncoding::Exact);
}

#[test]
fn times_the_microsecond_grid_cannot_hold_are_stored_exactly() {
    // A span beyond 2^50 µs (36 years) from a board clock that jumped.
    let block = SampleBlock::new(
        vec![0.0, 1.0, 2e9, 2e9 + 0.123_456_789],
        vec![0.0; 4],
        vec![0.0; 4],
        vec![0.0; 4],
    )
    .unwrap();
    let bytes = encode_chunk(&block, 0.01).unwrap();
    assert_eq!(read_header(&bytes).unwrap().time, TimeEncoding::Exact);
    assert_eq!(decode_chunk(&bytes).unwrap().t_s, block.t_s);
}

/// A column of `n` values: on the grid of `quantum`, near it (hundredths as
/// `k × 0.01`), on it but for one value, off it, printed as Python and numpy
/// print (`repr`'s shortest round trip, `%.9g`, `%.6g`) and parsed back, or any
/// finite `f64` at all (subnormals, ±0, ±1e308).
fn arb_column(n: usize, quantum: f64) -> impl Strategy<Value = Vec<f64>> {
    let grid = Dequantiser::version_2(quantum);
    let on_grid = prop::collection::vec(-100_000i64..100_000, n)
        .prop_map(move |k| k.into_iter().map(|k| grid.value(k)).collect::<Vec<_>>());
    let any_finite = prop::num::f64::POSITIVE
        | prop::num::f64::NEGATIVE
        | prop::num::f64::NORMAL
        | prop::num::f64::SUBNORMAL
        | prop::num::f64::ZERO;
    prop_oneof![
        on_grid.clone(),
        prop::collection::vec(-2000i64..2000, n)
            .prop_map(|k| k.into_iter().map(|k| k as f64 * 0.01).collect()),
        (on_grid, any::<prop::sample::Index>(), any_finite).prop_map(|(mut v, i, x)| {
            let i = i.index(v.len());
            v[i] = x;
            v
        }),
        prop::collection::vec(-1e4..1e4f64, n),
        prop::collection::vec((-20.0..20.0f64, -12i32..3, 0usize..3), n).prop_map(|values| {
            values
                .into_iter()
                .map(|(mantissa, exponent, style)| {
                    let v = mantissa * 10f64.powi(exponent);
                    // Rust's `{}` is the shortest round trip, as Python's repr;
                    // `{:.8e}` and `{:.5e}` are the digits of `%.9g` and `%.6g`.
                    let printed = match style {
                        0 => format!("{v}"),
                        1 => format!("{v:.8e}"),
                        _ => format!("{v:.5e}"),
                    };
                    printed.parse::<f64>().expect("a printed f64 parses")
                })
                .collect()
        }),
        prop::collection::vec(any_finite, n),
    ]
}

/// A valid block and a quantum: times uniform or with random steps, from a t0
/// near zero or far from it (where `f64` spacing exceeds a microsecond).
fn arb_block() -> impl Strategy<Value = (SampleBlock, f64)> {
    (
        1usize..200,
        prop_oneof![Just(LSB_M_S2), Just(0.01), 1e-6..10.0f64],
    )
        .prop_flat_map(|(n, quantum)| {
            let steps = prop_oneof![
                prop::collection::vec(0.0..0.1f64, n),
                prop::collection::vec(0.0..1e9f64, n),
                (1e-4..1.0f64).prop_map(move |dt| vec![dt; n]),
            ];
            let t0 = prop_oneof![-1e5..1e5f64, -1e15..1e15f64];
            (
                arb_column(n, quantum),
                arb_column(n, quantum),
                arb_column(n, quantum),
                steps,
                t0,
            )
                .prop_map(move |(x, y, z, steps, t0)| {
                    let t_s = (0..n)
                        .scan(t0, |t, i| {
                            if i > 0 {
                                *t += steps[i];
                            }
                            Some(*t)
                        })
                        .collect();
                    (
                        SampleBlock {
                            t_s,
                            x_m_s2: x,
                            y_m_s2: y,
                            z_m_s2: z,
                        },
                        quantum,
                    )
                })
        })
}

proptest! {
    #[test]
    fn every_finite_value_round_trips_bit_exactly((block, quantum) in arb_block()) {
        let decoded = decode_chunk(&encode_chunk(&block, quantum).unwrap()).unwrap();
        prop_assert_eq!(decoded.len(), block.len());
        for (a, b) in decoded.axes().iter().zip(block.axes()) {
            for (u, v) in a.iter().zip(b) {
                prop_assert_eq!(u.to_bits(), v.to_bits());
            }
        }
        for (u, v) in decoded.t_s.iter().zip(&block.t_s) {
            // The encoder checks each decoded time against the input.
            prop_assert!((u - v).abs() <= 0.5e-6, "{} vs {}", u, v);
        }
        prop_assert!(decoded.validate().is_ok());
    }

    #[test]
    fn on_grid_values_round_trip_exactly(
        counts in prop::collection::vec((-4096i64..4096, -4096i64..4096, -4096i64..4096), 1..300),
    ) {
        let block = uniform_block(counts.len(), 800.0, |i| [counts[i].0, counts[i].1, counts[i].2]);
        let decoded = decode_chunk(&encode_chunk(&block, LSB_M_S2).unwrap()).unwrap();
        prop_assert_eq!(decoded.axes(), block.axes());
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = decode_chunk(&bytes);
    }

    #[test]
    fn damaged_chunks_are_errors(
        (block, quantum) in arb_block(),
        position in any::<prop::sample::Index>(),
        flip in 1u8..=255,
    ) {
        let mut bytes = encode_chunk(&block, quantum).unwrap();
        let i = position.index(bytes.len());
        bytes[i] ^= flip;
        prop_assert!(decode_chunk(&bytes).is_err());
    }

    #[test]
    fn resealed_damage_never_panics(
        (block, quantum) in arb_block(),
        position in any::<prop::sample::Index>(),
        value in any::<u8>(),
    ) {
        // Re-seal the checksum so the field checks, zstd and the payload
        // parser, not the CRC, must cope with the damage.
        let mut bytes = encode_chunk(&block, quantum).unwrap();
        let body = bytes.len() - TRAILER_LEN;
        bytes[5 + position.index(body - 5)] = value;
        let crc = crc32(&bytes[..body]);
        bytes[body..].copy_from_slice(&crc.to_le_bytes());
        let _ = decode_chunk(&bytes);
    }
}

#[test]
fn pandas_printed_values_on_the_parsers_finest_grid_round_trip() {
    // What an upload of pandas' to_csv() hands the codec: 17-digit values and the
    // parser's finest quantum (1e-12 m/s², no value on it).
    let n = 4096;
    let block = SampleBlock {
        t_s: (0..n).map(|i| i as f64 / 1000.0).collect(),
        x_m_s2: (0..n)
            .map(|i| 2.0 * std::f64::consts::SQRT_2 * (500.0 * i as f64 / 1000.0).sin())
            .collect(),
        y_m_s2: (0..n)
            .map(|i| 1e-5 * ((i * 7919) % 113) as f64 - 5e-4)
            .collect(),
        z_m_s2: (0..n)
            .map(|i| 9.80665 + std::f64::consts::SQRT_2 * (500.0 * i as f64 / 1000.0 + 1.0).sin())
            .collect(),
    };
    let chunks = encode_chunks(&block, 1e-12, 4096).unwrap();
    let back = decode_window(
        chunks.iter().map(|c| c.bytes.as_slice()),
        f64::NEG_INFINITY,
        f64::INFINITY,
    )
    .unwrap();
    for (name, a, b) in [
        ("x", &block.x_m_s2, &back.x_m_s2),
        ("y", &block.y_m_s2, &back.y_m_s2),
        ("z", &block.z_m_s2, &back.z_m_s2),
    ] {
        let bad: Vec<(f64, f64)> = a
            .iter()
            .zip(b)
            .filter(|(p, q)| p.to_bits() != q.to_bits())
            .map(|(p, q)| (*p, *q))
            .take(3)
            .collect();
        assert!(bad.is_empty(), "{name}: {bad:?}");
    }
}

/// The times a chunk's header gives, when they are uniform.
fn uniform_times(prefix: &[u8]) -> Option<Vec<f64>> {
    let time = uniform_time_of_prefix(prefix)?;
    let mut t_s = vec![f64::NAN; 3];
    time.times_into(&mut t_s);
    Some(t_s)
}

#[test]
fn uniform_times_read_from_the_header_are_the_decoded_times() {
    let block = uniform_block(4096, 3200.0, |i| [i as i64, 0, 1]);
    let bytes = encode_chunk(&block, LSB_M_S2).unwrap();
    let from_header = uniform_times(&bytes[..HEADER_PREFIX_LEN]).unwrap();
    assert_eq!(
        uniform_time_of_prefix(&bytes),
        uniform_time_of_prefix(&bytes[..HEADER_PREFIX_LEN])
    );
    assert_eq!(from_header, decode_chunk(&bytes).unwrap().t_s);
    assert_eq!(decode_times(&bytes).unwrap(), from_header);
    // Version 1 chunks, whose header is shorter.
    for (_, _, v1) in golden_v1_blocks() {
        if let Some(t) = uniform_times(&v1[..HEADER_PREFIX_LEN.min(v1.len())]) {
            assert_eq!(t, decode_chunk(v1).unwrap().t_s);
        }
    }
    // Per-sample times are not in the header; a damaged magic is no header.
    let mut jittered = uniform_block(100, 400.0, |i| [i as i64, 0, 0]);
    jittered.t_s[50] += 0.7e-3;
    let bytes = encode_chunk(&jittered, LSB_M_S2).unwrap();
    assert!(uniform_times(&bytes[..HEADER_PREFIX_LEN]).is_none());
    assert_eq!(
        decode_times(&bytes).unwrap(),
        decode_chunk(&bytes).unwrap().t_s
    );
    let mut damaged = encode_chunk(&block, LSB_M_S2).unwrap();
    damaged[0] ^= 1;
    assert!(uniform_times(&damaged[..HEADER_PREFIX_LEN]).is_none());
}
