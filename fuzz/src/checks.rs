//! The property each fuzz target checks, one function per target, on any bytes.
//!
//! The libFuzzer binaries in `fuzz_targets/` call these; so does the regression
//! test `server/tests/fuzz_corpus.rs` (which includes this file with `#[path]`),
//! replaying the committed corpus in `fuzz/corpus-seed/` on stable Rust in every
//! test run. A panic is a finding.

use analysis::units::SampleRate;
use server::http::ingest::{Frame, decode_frame};
use server::ingest::parse::{
    FirstLinePolicy, Format, FormatChoice, ParseOptions, Parser, PrintedUnit, SensorScale,
    parse_bytes,
};
use server::ingest::protocol::{HEADER_LEN as BINARY_HEADER_LEN, MAX_BATCH_SAMPLES};
use server::store::SampleBlock;
use server::store::codec::{MAGIC, decode_chunk, encode_chunk, read_header};

/// A target's property: panics on an input that breaks it.
pub type Check = fn(&[u8]);

/// Every target: its name (the folder of its corpus) and its check.
pub const TARGETS: [(&str, Check); 6] = [
    ("parse_auto", parse_auto),
    ("parse_fixed", parse_fixed),
    ("ingest_binary_frame", ingest_binary_frame),
    ("ingest_text_batch", ingest_text_batch),
    ("codec_decode", codec_decode),
    ("codec_roundtrip", codec_roundtrip),
];

/// The format detector and whichever parser it picks, fed the way a serial port
/// delivers bytes: in arbitrary pieces. Feeding in pieces must give the same capture
/// as feeding the whole (the parser is a stream parser).
pub fn parse_auto(data: &[u8]) {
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
    assert_eq!(
        whole, pieces,
        "feeding in {piece}-byte pieces changed the capture"
    );
    let s = &whole.samples;
    assert!(s.x_m_s2.len() == s.y_m_s2.len() && s.y_m_s2.len() == s.z_m_s2.len());
    assert!(s.t_s.is_empty() || s.t_s.len() == s.x_m_s2.len());
}

const FORMATS: [Format; 6] = [
    Format::AdafruitSensortest,
    Format::SparkfunExample,
    Format::I2cdevlibRaw,
    Format::TutorialXaYaZa,
    Format::SerialPlotter,
    Format::Csv,
];

/// Each parser with a fixed format (`?format=…`), unit and scale override, and a
/// nominal rate: the first bytes of the input choose them. Every value is finite.
pub fn parse_fixed(data: &[u8]) {
    let [f, u, r, rest @ ..] = data else {
        return;
    };
    let units = match u & 3 {
        0 => None,
        1 => Some(PrintedUnit::MetresPerSecondSquared),
        2 => Some(PrintedUnit::StandardGravity),
        _ => Some(PrintedUnit::Counts),
    };
    let scale = (u & 4 != 0).then_some(SensorScale::FullResolution);
    let options = ParseOptions {
        format: FormatChoice::Fixed(FORMATS[usize::from(*f) % FORMATS.len()]),
        units,
        scale,
        nominal_rate: SampleRate::new(f64::from(*r) * 10.0).ok(),
        first_line: [
            FirstLinePolicy::Auto,
            FirstLinePolicy::Keep,
            FirstLinePolicy::Drop,
        ][usize::from(r % 3)],
    };
    let capture = parse_bytes(rest, options);
    let s = &capture.samples;
    assert!(s.x_m_s2.len() == s.y_m_s2.len() && s.y_m_s2.len() == s.z_m_s2.len());
    assert!(
        s.x_m_s2
            .iter()
            .chain(&s.y_m_s2)
            .chain(&s.z_m_s2)
            .all(|v| v.is_finite())
    );
}

/// The WebSocket ingest's binary `VLB1` frame decoder (docs/ingest-protocol.md): a
/// frame that decodes holds exactly n samples of 12 bytes after the header.
pub fn ingest_binary_frame(data: &[u8]) {
    if let Ok(batch) = decode_frame(Frame::Binary(data), 400.0, FormatChoice::Auto) {
        assert_eq!(data.len(), BINARY_HEADER_LEN + 12 * batch.block.len());
        assert!(batch.seq >= 0);
        assert!(batch.quantum_m_s2.is_finite() && batch.quantum_m_s2 > 0.0);
    }
}

/// The WebSocket ingest's text batch `{"seq", "t0_s", "lines"}`: the JSON and
/// whatever lines it carries, at the stream's nominal rate. The input is used as
/// the frame itself, and (so the fuzzer reaches the line parsers quickly) as the
/// `lines` of a well-formed batch.
pub fn ingest_text_batch(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = decode_frame(Frame::Text(&text), 400.0, FormatChoice::Auto);
    let batch = serde_json::json!({"seq": 3, "t0_s": 12.5, "lines": text}).to_string();
    if let Ok(b) = decode_frame(Frame::Text(&batch), 400.0, FormatChoice::Auto) {
        assert_eq!(b.seq, 3);
        assert!(b.block.len() <= MAX_BATCH_SAMPLES);
        assert!(b.block.t_s.len() == b.block.x_m_s2.len());
    }
}

fn crc32(bytes: &[u8]) -> u32 {
    // CRC-32/ISO-HDLC, bitwise (the codec uses a table; the value is the same).
    !bytes.iter().fold(!0u32, |mut crc, &b| {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                0xEDB8_8320 ^ (crc >> 1)
            } else {
                crc >> 1
            };
        }
        crc
    })
}

/// The chunk codec's decoder on stored bytes. With the first byte odd, the
/// length field and CRC-32 trailer are fixed up first (for codec version 2 if
/// the first byte has bit 1 set, else version 1), so that mutations reach the
/// zstd payload, the varints, the column kinds and the predictors instead of
/// stopping at the checksum.
pub fn codec_decode(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    // Header length and offset of the compressed length, per version.
    let (version, header_len, length_at) = if mode & 2 != 0 {
        (2u8, 48, 44)
    } else {
        (1u8, 45, 41)
    };
    let mut chunk = rest.to_vec();
    if mode & 1 == 1 && chunk.len() >= header_len {
        chunk[..4].copy_from_slice(&MAGIC);
        chunk[4] = version;
        let compressed = (chunk.len() - header_len) as u32;
        chunk[length_at..length_at + 4].copy_from_slice(&compressed.to_le_bytes());
        let crc = crc32(&chunk);
        chunk.extend_from_slice(&crc.to_le_bytes());
    }
    let header = read_header(&chunk);
    if let Ok(block) = decode_chunk(&chunk) {
        let header = header.expect("a chunk that decodes has a valid header");
        assert_eq!(block.len(), header.samples);
        assert!(block.validate().is_ok(), "a decoded chunk is a valid block");
    }
}

/// The chunk codec round trip: any block of finite values with non-decreasing
/// times encodes, and decodes to the same values bit for bit and to within
/// 0.5 µs in time. The first byte picks the quantum, uniform or stepped time,
/// and whether x takes arbitrary `f64` bit patterns (off any grid) instead of
/// counts.
pub fn codec_roundtrip(data: &[u8]) {
    let Some((&q, rest)) = data.split_first() else {
        return;
    };
    // ADXL345 full-resolution LSB, or a decimal quantum of a sketch's printout.
    let quantum = [0.0039 * 9.80665, 0.01, 0.001, 1.0][usize::from(q & 3)];
    let uniform = q & 4 != 0;
    let raw_x = q & 8 != 0;
    let mut block = SampleBlock::with_capacity(rest.len() / 8);
    let mut t = 0.0;
    for (i, s) in rest.chunks_exact(8).enumerate() {
        let c = |k: usize| f64::from(i16::from_le_bytes([s[2 * k], s[2 * k + 1]]));
        t = if uniform {
            i as f64 * 1e-3
        } else {
            t + f64::from(s[6]) * 1e-4
        };
        let bits = f64::from_bits(u64::from_le_bytes(s.try_into().expect("8 bytes")));
        let x = if raw_x && bits.is_finite() {
            bits
        } else {
            c(0) * quantum
        };
        block.push(t, [x, c(1) * quantum, c(2) * quantum]);
    }
    if block.is_empty() {
        return;
    }
    let bytes = encode_chunk(&block, quantum).expect("a valid block encodes");
    let back = decode_chunk(&bytes).expect("an encoded chunk decodes");
    assert_eq!(back.len(), block.len());
    for (a, b) in back.t_s.iter().zip(&block.t_s) {
        assert!((a - b).abs() <= 0.5e-6, "time {a} vs {b}");
    }
    for (axis, (a, b)) in back.axes().into_iter().zip(block.axes()).enumerate() {
        for (u, v) in a.iter().zip(b) {
            assert_eq!(u.to_bits(), v.to_bits(), "axis {axis}: {u} vs {v}");
        }
    }
}
