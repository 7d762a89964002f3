//! The chunk codec: a compact, versioned, columnar encoding of a block of
//! three-axis samples.
//!
//! Samples are stored as chunks of a few thousand samples, not as a row per
//! sample. One hour of 1 kHz three-axis ADXL345 data (3.6 M samples, 86 MB as
//! `f64` columns) encodes to a few MB; `server/tests/codec.rs` measures it.
//!
//! Every finite value comes back bit for bit, on the source's grid or not;
//! times come back within 0.5 µs (bit for bit when the encoder had to store
//! them exactly).
//!
//! # Encoding
//!
//! - **Values.** Each acceleration column of a chunk is stored in one of three
//!   ways ([`ColumnEncoding`]), chosen per column and chunk by the encoder:
//!   - *quantised*, when every value of the column is exactly `dequantise(q)`
//!     for `q = round(v / quantum)`, |q| ≤ 2^50. `quantum_m_s2` is the
//!     resolution of the source: one ADXL345 full-resolution LSB (3.9 mg =
//!     0.038246 m/s²) for raw counts, 0.01 m/s² for a sketch printing two
//!     decimals. `dequantise(k)` is `k as f64 * quantum` for a count quantum
//!     and `k as f64 / d` for a decimal quantum 1/d (d a power of ten), which
//!     is the correctly rounded printed decimal, exactly what a parser reading
//!     the text produced; for a quantum of exactly g₀ / d (a sketch printing g
//!     with log₁₀ d decimals) it is `(k as f64 / d) · g₀`, the parser's own
//!     arithmetic (version 2 only: version 1 decodes it as `k · quantum`).
//!   - *corrected*, when the integers fit but some values are a few ulps off
//!     their grid point (a sketch printing g: `0.98 × 9.80665` is not always
//!     `98 × 0.0980665` in `f64`; or `−0.0`): the quantised column, then per
//!     value the signed distance in ulps (ordered bit patterns) from the grid
//!     point to the value, as zigzag varints. Used when smaller than exact.
//!   - *exact* otherwise (exponent notation from pandas or numpy `%.9g`, with
//!     no common decimal grid; integers past 2^50): the values' `f64` bit
//!     patterns byte-transposed, eight planes of n bytes, plane k holding byte
//!     k (most significant first) of every value (Parquet's BYTE_STREAM_SPLIT,
//!     big-endian), so that zstd finds the slowly changing sign, exponent and
//!     high mantissa bytes together: 6.8 bytes per value for numpy's `%.9g`,
//!     7.5 for pandas' full precision.
//!
//!   Of the encodings that hold a column, the encoder keeps the smallest: a
//!   quantised or corrected column of at most 2 bytes a value before
//!   compression as it is (exact cannot come near: its low mantissa bytes are
//!   noise), a larger one only if zstd makes it smaller than the exact column.
//! - A quantised column is a column of **linear-prediction residuals**, as in
//!   FLAC: per axis and chunk the encoder tries the fixed predictors and
//!   integer LPC, and keeps the one with the smallest estimated size
//!   (significant bits of the zigzag residuals, plus 24 bits per LPC
//!   coefficient):
//!
//!   ```text
//!   fixed 0: r[i] = q[i]
//!   fixed 1: r[i] = q[i] − q[i−1]                      (plain delta)
//!   fixed 2: r[i] = q[i] − 2·q[i−1] + q[i−2]           (delta of deltas)
//!   LPC p:   r[i] = q[i] − ⌊(Σ_{j=1..p} c_j·q[i−j]) / 2^s⌋    (i ≥ p)
//!   ```
//!
//!   The first sample(s) use lower orders (r[0] = q[0], then first
//!   differences). LPC coefficients come from the Levinson–Durbin recursion on
//!   the chunk's autocorrelation, orders 4, 8 and 16, quantised to integers
//!   with s = 14 fractional bits; encoder and decoder run the same integer
//!   arithmetic, so prediction is exact. LPC follows tones and resonances and
//!   leaves residuals near the sensor noise; a delta is the delta-encoding
//!   special case (fixed 1).
//! - Residuals are **zigzag**-mapped (`(r << 1) ^ (r >> 63)`, so small negative
//!   numbers stay small) and written as unsigned LEB128 **varints**.
//! - **Time** is `t0 + i·dt` when the timestamps are uniform: every `t[i]` lies
//!   within [`TIME_RESOLUTION_S`] / 2 of that line. Otherwise each sample's
//!   offset from `t0` is rounded to whole microseconds and stored as zigzag
//!   varint deltas, if every decoded time is within 0.5 µs of the input (not
//!   so for a span beyond 2^50 µs, or where `f64` spacing at large |t| is
//!   coarser than a microsecond). Otherwise the times are stored exactly,
//!   byte-transposed like exact values. Either way decoded times are within
//!   0.5 µs of the input. Timestamps must be non-decreasing.
//! - The payload (time column if any, then x, y, z) is **zstd**-compressed at
//!   level [`ZSTD_LEVEL`], and a CRC-32 closes the chunk so that any corruption
//!   is an error, never wrong data.
//!
//! # Byte layout, codec version 2 (all integers little-endian)
//!
//! ```text
//! offset  size  field
//!  0       4    magic "VLBC"
//!  4       1    codec version = 2
//!  5       1    time mode: 0 = uniform (t0 + i·dt), 1 = per-sample µs deltas, 2 = exact
//!  6       3    column kind of x, y, z: 0 = quantised, 1 = corrected, 2 = exact
//!  9       3    predictor of x, y, z: 0, 1, 2 = fixed order; 0x80 | p = LPC of order p
//!               (1 ..= 32); 0 for an exact column
//! 12       4    n, samples in the chunk (u32, 1 ..= MAX_SAMPLES_PER_CHUNK)
//! 16       8    quantum_m_s2 (f64, finite, > 0)
//! 24       8    t0_s (f64, finite): time of the first sample
//! 32       8    dt_s (f64): sample period in uniform mode (> 0, or 0 when n = 1);
//!               0 in the other modes
//! 40       4    payload length before compression (u32)
//! 44       4    compressed length c (u32)
//! 48       c    zstd frame of the payload
//! 48+c     4    CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320) of bytes 0 .. 48+c
//!
//! payload   = [time] [x column] [y column] [z column]
//! time      = uniform: nothing | deltas: n−1 zigzag varints of µs
//!           | exact: planes of t[1 ..] (t[0] = t0_s)
//! column    = quantised: residuals
//!           | corrected: residuals, n zigzag varints of ulps
//!           | exact: planes of v[0 ..]
//! planes    = 8 planes of m bytes: byte k of plane j is byte j, counted from the
//!             most significant, of the bit pattern of value k
//! residuals = fixed: n residual varints
//!           | LPC p: varint s, p zigzag varint coefficients c_1 … c_p, n residual varints
//! ```
//!
//! # Codec version 1 (read, no longer written)
//!
//! Chunks stored before exact columns existed: every column quantised, time
//! uniform or µs deltas, and a 45-byte header without the column kinds:
//! version byte 1 at 4, time mode at 5, predictors at 6–8, n at 9, quantum at
//! 13, t0 at 21, dt at 29, payload length at 37, compressed length at 41, zstd
//! frame from 45, CRC-32 after it. Their payload is a version-2 payload with
//! every column quantised; they decode exactly as they always did.
//!
//! Decoding checks every field (magic, version, modes, kinds, orders, lengths,
//! CRC, exact varint counts, no trailing bytes, integer ranges, finite values,
//! monotone time) and answers a [`CodecError`]; it never panics on any input.

mod checksum;
mod predict;
mod time;
mod values;
mod varint;

#[cfg(test)]
mod tests;

use super::block::SampleBlock;
use std::ops::Range;

pub use predict::{MAX_LPC_ORDER, PredictorKind};
pub use values::ColumnEncoding;

use checksum::crc32;
use values::{ColumnScratch, Dequantiser, Learned};
use varint::{MAX_VARINT_LEN, VarintReader};

/// Magic bytes that open every chunk.
pub const MAGIC: [u8; 4] = *b"VLBC";

/// The codec version this build writes.
pub const CODEC_VERSION: u8 = 2;

/// The codec versions this build reads: 1 (every column quantised) and 2.
pub const READABLE_VERSIONS: [u8; 2] = [1, CODEC_VERSION];

/// zstd compression level of the payload.
pub const ZSTD_LEVEL: i32 = 3;

/// zstd minimum match length used by the encoder (the largest zstd allows).
const ZSTD_MIN_MATCH: u32 = 7;

/// Resolution of stored timestamps: delta-mode times are whole microseconds
/// from `t0`; uniform and delta modes are used only when every decoded time is
/// within half of this of the input.
pub const TIME_RESOLUTION_S: f64 = 1e-6;

/// Largest number of samples in one chunk (about 17 min at 1 kHz); bounds the
/// memory a decoder allocates for a chunk it has not yet verified.
pub const MAX_SAMPLES_PER_CHUNK: usize = 1 << 20;

/// Default chunk length for [`encode_chunks`]: 4096 samples (4.1 s at 1 kHz).
pub const DEFAULT_SAMPLES_PER_CHUNK: usize = 4096;

/// Largest |quantised integer| of a quantised column, so that integers and
/// their `f64` products stay exact (2^50, well inside the 2^53 mantissa).
const MAX_QUANTISED: i64 = 1 << 50;

const TRAILER_LEN: usize = 4;
const TIME_UNIFORM: u8 = 0;
const TIME_DELTAS: u8 = 1;
const TIME_EXACT: u8 = 2;

/// What went wrong while encoding or decoding a chunk.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CodecError {
    /// The block to encode is unusable; `field` names the column.
    #[error("{field}: {reason}")]
    InvalidBlock {
        /// The offending column (`t_s`, `x_m_s2`, …) or parameter.
        field: String,
        /// Why, in words.
        reason: String,
    },
    /// The bytes are not a chunk of this codec, or are damaged.
    #[error("corrupt chunk: {reason}")]
    Corrupt {
        /// What check failed.
        reason: String,
    },
    /// A chunk written by a codec version this build does not read.
    #[error("unsupported chunk codec version {version} (this build reads 1 and {CODEC_VERSION})")]
    UnsupportedVersion {
        /// The version byte found.
        version: u8,
    },
}

impl CodecError {
    pub(super) fn invalid(field: &str, reason: impl Into<String>) -> Self {
        Self::InvalidBlock {
            field: field.to_owned(),
            reason: reason.into(),
        }
    }

    fn corrupt(reason: impl Into<String>) -> Self {
        Self::Corrupt {
            reason: reason.into(),
        }
    }
}

/// How a chunk stores its timestamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeEncoding {
    /// `t[i] = t0_s + i·dt_s`.
    Uniform {
        /// Sample period (s); 0 for a single-sample chunk.
        dt_s: f64,
    },
    /// Per-sample offsets from `t0_s` in whole microseconds, delta-coded.
    Deltas,
    /// Each time's `f64` bit pattern, byte-transposed like an exact column
    /// (codec version 2): for times the microsecond grid cannot hold.
    Exact,
}

/// The fixed-size header of an encoded chunk, readable without decompressing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChunkHeader {
    /// Codec version byte.
    pub version: u8,
    /// Number of samples.
    pub samples: usize,
    /// Quantisation step of the quantised and corrected columns (m/s²).
    pub quantum_m_s2: f64,
    /// Time of the first sample (s).
    pub t0_s: f64,
    /// How the timestamps are stored.
    pub time: TimeEncoding,
    /// How the x, y and z columns are stored.
    pub columns: [ColumnEncoding; 3],
}

/// One encoded chunk of a longer block, with its time span for window queries.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedChunk {
    /// Time of the chunk's first sample (s).
    pub t_start_s: f64,
    /// Time of the chunk's last sample (s).
    pub t_end_s: f64,
    /// Number of samples in the chunk.
    pub samples: usize,
    /// The chunk, as written by [`encode_chunk`].
    pub bytes: Vec<u8>,
}

impl EncodedChunk {
    /// Whether the chunk holds samples in `[from_s, to_s]` (inclusive).
    pub fn overlaps(&self, from_s: f64, to_s: f64) -> bool {
        self.t_start_s <= to_s && self.t_end_s >= from_s
    }
}

/// Encodes a block as one chunk (layout in the module docs).
///
/// `quantum_m_s2` is the resolution of the source (m/s²). Columns whose values
/// are all on that grid are stored as integers; the others near it or exactly
/// (see the module docs). Every value decodes bit for bit; times within 0.5 µs.
///
/// # Errors
/// [`CodecError::InvalidBlock`] for an empty, invalid (unequal lengths,
/// non-finite values, decreasing time; the error names the column) or
/// over-long block (more than [`MAX_SAMPLES_PER_CHUNK`]), or a quantum that is
/// not a positive finite number (`quantum_m_s2`). Never for a value off the
/// grid.
pub fn encode_chunk(block: &SampleBlock, quantum_m_s2: f64) -> Result<Vec<u8>, CodecError> {
    encode_chunk_with(block, quantum_m_s2, &mut ColumnChoices::default())
}

/// What the encoder learned about the axis columns of one capture, carried from
/// chunk to chunk ([`encode_chunks`] and a [`crate::samples::ChunkSpool`] keep one).
///
/// A column whose integers take more than [`values`]' two bytes a value (pandas'
/// full-precision floats on a 10⁻¹² grid, noise on large counts) is compressed both
/// as integers and exact, and the smaller kept: three zstd passes where one would
/// do. The winner of that comparison is remembered per axis, and the following
/// chunks take it without compressing both, comparing again every
/// [`ColumnChoices::RECHECK_EVERY`] chunks in case the signal changed. Every choice
/// is lossless; the bytes of a chunk then depend on the chunks before it in the
/// capture, not on its samples alone.
#[derive(Debug, Default, Clone)]
pub struct ColumnChoices {
    learned: [Option<Learned>; 3],
    chunks: usize,
}

impl ColumnChoices {
    /// Chunks between two full comparisons of an axis's encodings.
    pub const RECHECK_EVERY: usize = 16;
}

/// [`encode_chunk`] with what earlier chunks of the same capture taught the
/// encoder ([`ColumnChoices`]).
///
/// # Errors
/// As [`encode_chunk`].
pub fn encode_chunk_with(
    block: &SampleBlock,
    quantum_m_s2: f64,
    choices: &mut ColumnChoices,
) -> Result<Vec<u8>, CodecError> {
    block.validate()?;
    let n = block.len();
    if n == 0 {
        return Err(CodecError::invalid(
            "t_s",
            "a chunk needs at least one sample",
        ));
    }
    if n > MAX_SAMPLES_PER_CHUNK {
        return Err(CodecError::invalid(
            "t_s",
            format!("{n} samples exceed the chunk limit of {MAX_SAMPLES_PER_CHUNK}"),
        ));
    }
    if !(quantum_m_s2.is_finite() && quantum_m_s2 > 0.0) {
        return Err(CodecError::invalid(
            "quantum_m_s2",
            format!("must be a positive finite number, got {quantum_m_s2}"),
        ));
    }

    let t0_s = block.t_s[0];
    let mut payload = Vec::with_capacity(n * 4);
    let time = time::write_time(&block.t_s, &mut payload);
    let dequantiser = Dequantiser::version_2(quantum_m_s2);
    let mut scratch = ColumnScratch::default();
    let recheck = choices.chunks.is_multiple_of(ColumnChoices::RECHECK_EVERY);
    choices.chunks += 1;
    let mut axis = 0;
    let columns = block.axes().map(|column| {
        let learned = &mut choices.learned[axis];
        axis += 1;
        values::write_column(
            column,
            quantum_m_s2,
            dequantiser,
            &mut scratch,
            &mut payload,
            learned,
            recheck,
        )
    });

    let compressed = compress(&payload)
        .map_err(|e| CodecError::invalid("block", format!("zstd compression failed: {e}")))?;
    let payload_len = u32::try_from(payload.len())
        .map_err(|_| CodecError::invalid("block", "payload exceeds 4 GiB"))?;
    let compressed_len = u32::try_from(compressed.len())
        .map_err(|_| CodecError::invalid("block", "compressed payload exceeds 4 GiB"))?;
    let samples = u32::try_from(n)
        .map_err(|_| CodecError::invalid("t_s", "too many samples for one chunk"))?;

    let layout = Layout::V2;
    let mut out = Vec::with_capacity(layout.header_len + compressed.len() + TRAILER_LEN);
    out.extend_from_slice(&MAGIC);
    out.push(CODEC_VERSION);
    let (mode, dt_s) = match time {
        TimeEncoding::Uniform { dt_s } => (TIME_UNIFORM, dt_s),
        TimeEncoding::Deltas => (TIME_DELTAS, 0.0),
        TimeEncoding::Exact => (TIME_EXACT, 0.0),
    };
    out.push(mode);
    let header_bytes = columns.map(ColumnEncoding::header_bytes);
    out.extend(header_bytes.iter().map(|(kind, _)| kind));
    out.extend(header_bytes.iter().map(|(_, predictor)| predictor));
    out.extend_from_slice(&samples.to_le_bytes());
    out.extend_from_slice(&quantum_m_s2.to_le_bytes());
    out.extend_from_slice(&t0_s.to_le_bytes());
    out.extend_from_slice(&dt_s.to_le_bytes());
    out.extend_from_slice(&payload_len.to_le_bytes());
    out.extend_from_slice(&compressed_len.to_le_bytes());
    debug_assert_eq!(out.len(), layout.header_len);
    out.extend_from_slice(&compressed);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// zstd at [`ZSTD_LEVEL`] with the longest minimum match (7 bytes): residual
/// bytes are low-entropy noise in which short random repeats abound, and
/// coding them as matches costs more than leaving them to the literal coder.
///
/// The compression context is made once per thread and reused (its parameters are
/// sticky, so the output is the same as from a fresh one): making it costs more than
/// compressing a 1000-sample chunk.
fn compress(payload: &[u8]) -> std::io::Result<Vec<u8>> {
    thread_local! {
        static COMPRESSOR: std::cell::RefCell<Option<zstd::bulk::Compressor<'static>>> =
            const { std::cell::RefCell::new(None) };
    }
    COMPRESSOR.with(|cell| {
        let mut cell = cell.borrow_mut();
        let compressor = match &mut *cell {
            Some(compressor) => compressor,
            None => {
                let mut compressor = zstd::bulk::Compressor::new(ZSTD_LEVEL)?;
                compressor.set_parameter(zstd::zstd_safe::CParameter::MinMatch(ZSTD_MIN_MATCH))?;
                cell.insert(compressor)
            }
        };
        compressor.compress(payload)
    })
}

/// zstd decompression of at most `capacity` bytes, in a context made once per thread
/// (making one costs about as much as decompressing a 1000-sample chunk).
fn decompress(compressed: &[u8], capacity: usize) -> std::io::Result<Vec<u8>> {
    thread_local! {
        static DECOMPRESSOR: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> =
            const { std::cell::RefCell::new(None) };
    }
    DECOMPRESSOR.with(|cell| {
        let mut cell = cell.borrow_mut();
        let decompressor = match &mut *cell {
            Some(decompressor) => decompressor,
            None => cell.insert(zstd::bulk::Decompressor::new()?),
        };
        decompressor.decompress(compressed, capacity)
    })
}

/// Reads and checks the header and checksum of a chunk without decompressing it.
///
/// # Errors
/// [`CodecError::Corrupt`] for wrong magic, lengths, checksum or header fields;
/// [`CodecError::UnsupportedVersion`] for another codec version.
pub fn read_header(bytes: &[u8]) -> Result<ChunkHeader, CodecError> {
    parse_header(bytes).map(|(header, _, _)| header)
}

/// Decodes a chunk written by [`encode_chunk`], of any readable version
/// ([`READABLE_VERSIONS`]).
///
/// # Errors
/// [`CodecError::Corrupt`] if any check fails (see the module docs);
/// [`CodecError::UnsupportedVersion`] for another codec version. Never panics.
pub fn decode_chunk(bytes: &[u8]) -> Result<SampleBlock, CodecError> {
    let (header, layout, compressed) = parse_header(bytes)?;
    let n = header.samples;
    let payload_len = read_u32(bytes, layout.payload_len) as usize;
    let payload = decompress(compressed, payload_len)
        .map_err(|e| CodecError::corrupt(format!("zstd: {e}")))?;
    if payload.len() != payload_len {
        return Err(CodecError::corrupt(format!(
            "payload is {} bytes, header says {payload_len}",
            payload.len()
        )));
    }

    let mut reader = VarintReader {
        bytes: &payload,
        pos: 0,
    };
    let t_s = time::read_time(&mut reader, header.time, header.t0_s, n)?;
    // Version 1 knew no g₀ grid: its chunks decode as they always did.
    let dequantiser = match header.version {
        1 => Dequantiser::version_1(header.quantum_m_s2),
        _ => Dequantiser::version_2(header.quantum_m_s2),
    };
    let mut axes: [Vec<f64>; 3] = Default::default();
    for (column, encoding) in axes.iter_mut().zip(header.columns) {
        *column = values::read_column(&mut reader, n, encoding, dequantiser)?;
    }
    if reader.pos != payload.len() {
        return Err(CodecError::corrupt(format!(
            "{} trailing payload bytes",
            payload.len() - reader.pos
        )));
    }
    let [x_m_s2, y_m_s2, z_m_s2] = axes;
    Ok(SampleBlock {
        t_s,
        x_m_s2,
        y_m_s2,
        z_m_s2,
    })
}

/// The times of a chunk alone, as [`decode_chunk`] gives them: from the header
/// for uniform time (no decompression), else from the whole chunk.
///
/// # Errors
/// As [`decode_chunk`].
pub fn decode_times(bytes: &[u8]) -> Result<Vec<f64>, CodecError> {
    let (header, _, _) = parse_header(bytes)?;
    match header.time {
        TimeEncoding::Uniform { dt_s } => {
            Ok(time::uniform_times(header.t0_s, dt_s, header.samples))
        }
        _ => Ok(decode_chunk(bytes)?.t_s),
    }
}

/// Bytes at the start of a chunk that hold its header in every readable version
/// (`db::samples::chunk_prefixes` reads this many).
pub const HEADER_PREFIX_LEN: usize = 48;

/// The time of a chunk whose samples are evenly spaced, as its header holds it:
/// `t_i = t0_s + i·dt_s` for `i < samples`, exactly as [`decode_chunk`] computes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformTime {
    pub t0_s: f64,
    pub dt_s: f64,
    pub samples: usize,
}

impl UniformTime {
    /// Whether a chunk can hold it: 1 to [`MAX_SAMPLES_PER_CHUNK`] samples, finite
    /// times, a positive period (0 for one sample).
    pub fn is_valid(&self) -> bool {
        let (t0_s, dt_s, samples) = (self.t0_s, self.dt_s, self.samples);
        (1..=MAX_SAMPLES_PER_CHUNK).contains(&samples)
            && t0_s.is_finite()
            && if samples == 1 {
                dt_s == 0.0
            } else {
                dt_s.is_finite() && dt_s > 0.0 && (t0_s + (samples - 1) as f64 * dt_s).is_finite()
            }
    }

    /// The chunk's times, into `t_s` (cleared first).
    pub fn times_into(&self, t_s: &mut Vec<f64>) {
        t_s.clear();
        t_s.extend((0..self.samples).map(|i| time::uniform_time(self.t0_s, self.dt_s, i)));
    }
}

/// The time of a chunk from the first [`HEADER_PREFIX_LEN`] bytes alone (or more:
/// the whole chunk), when it is uniform (`None` otherwise, or for a prefix that is
/// no valid header): what a pass over a stream's times reads instead of decoding
/// whole chunks. The checksum covers the whole chunk and is not checked here;
/// every pass that reads the values does.
pub fn uniform_time_of_prefix(prefix: &[u8]) -> Option<UniformTime> {
    if prefix.len() < Layout::V1.header_len || prefix[0..4] != MAGIC {
        return None;
    }
    let layout = Layout::of(prefix[4])?;
    if prefix.len() < layout.header_len || prefix[5] != TIME_UNIFORM {
        return None;
    }
    let time = UniformTime {
        t0_s: read_f64(prefix, layout.t0),
        dt_s: read_f64(prefix, layout.dt),
        samples: read_u32(prefix, layout.samples) as usize,
    };
    time.is_valid().then_some(time)
}

/// Splits a block into consecutive chunks of `samples_per_chunk` samples (the
/// last one shorter) and encodes each, recording its time span.
///
/// # Errors
/// [`CodecError::InvalidBlock`] if `samples_per_chunk` is 0 or above
/// [`MAX_SAMPLES_PER_CHUNK`], or as [`encode_chunk`].
pub fn encode_chunks(
    block: &SampleBlock,
    quantum_m_s2: f64,
    samples_per_chunk: usize,
) -> Result<Vec<EncodedChunk>, CodecError> {
    encode_chunks_with(
        block,
        quantum_m_s2,
        samples_per_chunk,
        &mut ColumnChoices::default(),
    )
}

/// [`encode_chunks`] carrying `choices` from chunk to chunk (and from call to call:
/// a spool encodes a capture in several blocks).
///
/// # Errors
/// As [`encode_chunks`].
pub fn encode_chunks_with(
    block: &SampleBlock,
    quantum_m_s2: f64,
    samples_per_chunk: usize,
    choices: &mut ColumnChoices,
) -> Result<Vec<EncodedChunk>, CodecError> {
    if samples_per_chunk == 0 || samples_per_chunk > MAX_SAMPLES_PER_CHUNK {
        return Err(CodecError::invalid(
            "samples_per_chunk",
            format!("must be 1 ..= {MAX_SAMPLES_PER_CHUNK}, got {samples_per_chunk}"),
        ));
    }
    block.validate()?;
    chunk_ranges(block.len(), samples_per_chunk)
        .map(|range| {
            let part = block.slice(range);
            let bytes = encode_chunk_with(&part, quantum_m_s2, choices)?;
            Ok(EncodedChunk {
                t_start_s: part.t_s[0],
                t_end_s: part.t_s[part.len() - 1],
                samples: part.len(),
                bytes,
            })
        })
        .collect()
}

/// Decodes chunks (in time order) and keeps the samples with
/// `from_s ≤ t ≤ to_s`: the read path of a window query.
///
/// # Errors
/// As [`decode_chunk`].
pub fn decode_window<'a>(
    chunks: impl IntoIterator<Item = &'a [u8]>,
    from_s: f64,
    to_s: f64,
) -> Result<SampleBlock, CodecError> {
    let mut out = SampleBlock::default();
    for bytes in chunks {
        out.append(&decode_chunk(bytes)?.window(from_s, to_s));
    }
    Ok(out)
}

/// The index ranges `[0, k), [k, 2k), …` covering `n` samples in chunks of `k`.
pub fn chunk_ranges(n: usize, samples_per_chunk: usize) -> impl Iterator<Item = Range<usize>> {
    let k = samples_per_chunk.max(1);
    (0..n.div_ceil(k)).map(move |c| c * k..((c + 1) * k).min(n))
}

/// Where a codec version keeps its header fields.
#[derive(Debug, Clone, Copy)]
struct Layout {
    header_len: usize,
    /// Offset of the three column kind bytes; `None` in version 1 (all quantised).
    kinds: Option<usize>,
    predictors: usize,
    samples: usize,
    quantum: usize,
    t0: usize,
    dt: usize,
    payload_len: usize,
    compressed_len: usize,
}

impl Layout {
    const V1: Layout = Layout {
        header_len: 45,
        kinds: None,
        predictors: 6,
        samples: 9,
        quantum: 13,
        t0: 21,
        dt: 29,
        payload_len: 37,
        compressed_len: 41,
    };
    const V2: Layout = Layout {
        header_len: 48,
        kinds: Some(6),
        predictors: 9,
        samples: 12,
        quantum: 16,
        t0: 24,
        dt: 32,
        payload_len: 40,
        compressed_len: 44,
    };

    fn of(version: u8) -> Option<Layout> {
        match version {
            1 => Some(Self::V1),
            2 => Some(Self::V2),
            _ => None,
        }
    }
}

fn parse_header(bytes: &[u8]) -> Result<(ChunkHeader, Layout, &[u8]), CodecError> {
    // The shortest header (version 1) bounds the reads of magic and version.
    if bytes.len() < Layout::V1.header_len + TRAILER_LEN {
        return Err(CodecError::corrupt(format!(
            "{} bytes is shorter than a chunk header",
            bytes.len()
        )));
    }
    if bytes[0..4] != MAGIC {
        return Err(CodecError::corrupt("bad magic"));
    }
    let version = bytes[4];
    let layout = Layout::of(version).ok_or(CodecError::UnsupportedVersion { version })?;
    if bytes.len() < layout.header_len + TRAILER_LEN {
        return Err(CodecError::corrupt(format!(
            "{} bytes is shorter than a version {version} chunk header",
            bytes.len()
        )));
    }
    let compressed_len = read_u32(bytes, layout.compressed_len) as usize;
    let body_len = layout.header_len + compressed_len;
    if bytes.len() != body_len + TRAILER_LEN {
        return Err(CodecError::corrupt(format!(
            "chunk is {} bytes, header says {}",
            bytes.len(),
            body_len + TRAILER_LEN
        )));
    }
    if crc32(&bytes[..body_len]) != read_u32(bytes, body_len) {
        return Err(CodecError::corrupt("checksum mismatch"));
    }

    let samples = read_u32(bytes, layout.samples) as usize;
    if samples == 0 || samples > MAX_SAMPLES_PER_CHUNK {
        return Err(CodecError::corrupt(format!("sample count {samples}")));
    }
    let quantum_m_s2 = read_f64(bytes, layout.quantum);
    if !(quantum_m_s2.is_finite() && quantum_m_s2 > 0.0) {
        return Err(CodecError::corrupt(format!("quantum {quantum_m_s2}")));
    }
    let t0_s = read_f64(bytes, layout.t0);
    if !t0_s.is_finite() {
        return Err(CodecError::corrupt("t0 is not finite"));
    }
    let dt_s = read_f64(bytes, layout.dt);
    let time = match bytes[5] {
        TIME_UNIFORM => {
            let valid = if samples == 1 {
                dt_s == 0.0
            } else {
                dt_s.is_finite() && dt_s > 0.0 && (t0_s + (samples - 1) as f64 * dt_s).is_finite()
            };
            if !valid {
                return Err(CodecError::corrupt(format!("sample period {dt_s}")));
            }
            TimeEncoding::Uniform { dt_s }
        }
        TIME_DELTAS | TIME_EXACT if dt_s != 0.0 => {
            return Err(CodecError::corrupt(
                "sample period set outside uniform mode",
            ));
        }
        TIME_DELTAS => TimeEncoding::Deltas,
        TIME_EXACT if version >= 2 => TimeEncoding::Exact,
        mode => return Err(CodecError::corrupt(format!("time mode {mode}"))),
    };
    let mut columns = [ColumnEncoding::Exact; 3];
    for (axis, column) in columns.iter_mut().enumerate() {
        let predictor = bytes[layout.predictors + axis];
        let kind = layout.kinds.map_or(0, |offset| bytes[offset + axis]);
        *column = ColumnEncoding::from_header_bytes(kind, predictor).ok_or_else(|| {
            CodecError::corrupt(format!(
                "column kind {kind} with predictor byte {predictor:#04x}"
            ))
        })?;
    }
    let payload_len = read_u32(bytes, layout.payload_len) as usize;
    let (mut varints, mut fixed) = match time {
        TimeEncoding::Uniform { .. } => (0, 0),
        TimeEncoding::Deltas => (samples - 1, 0),
        TimeEncoding::Exact => ColumnEncoding::Exact.payload_parts(samples - 1),
    };
    for column in columns {
        let (v, f) = column.payload_parts(samples);
        varints += v;
        fixed += f;
    }
    if payload_len < fixed + varints || payload_len > fixed + varints * MAX_VARINT_LEN {
        return Err(CodecError::corrupt(format!(
            "payload length {payload_len} for {samples} samples"
        )));
    }
    let header = ChunkHeader {
        version,
        samples,
        quantum_m_s2,
        t0_s,
        time,
        columns,
    };
    Ok((header, layout, &bytes[layout.header_len..body_len]))
}

/// Caller guarantees `offset + 4 <= bytes.len()` (checked in `parse_header`).
fn read_u32(bytes: &[u8], offset: usize) -> u32 {
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[offset..offset + 4]);
    u32::from_le_bytes(word)
}

fn read_f64(bytes: &[u8], offset: usize) -> f64 {
    let mut word = [0u8; 8];
    word.copy_from_slice(&bytes[offset..offset + 8]);
    f64::from_le_bytes(word)
}
