//! The chunk codec: a compact, versioned, columnar encoding of a block of
//! three-axis samples.
//!
//! Samples are stored as chunks of a few thousand samples, not as a row per
//! sample. One hour of 1 kHz three-axis ADXL345 data (3.6 M samples, 86 MB as
//! `f64` columns) encodes to a few MB; `server/tests/codec.rs` measures it.
//!
//! # Encoding
//!
//! - **Values** are quantised per axis to integers `q = round(v / quantum)`,
//!   where `quantum_m_s2` is the resolution of the source: one ADXL345
//!   full-resolution LSB (3.9 mg = 0.038246 m/s²) for raw counts, 0.01 m/s² for a
//!   sketch printing two decimals. Values on the quantum grid decode to the
//!   identical `f64`: `k as f64 * quantum` for a count quantum, and `k as f64 / d`
//!   for a decimal quantum 1/d (d a power of ten), which is the correctly rounded
//!   printed decimal, exactly what a parser reading the text produced. Any other
//!   value decodes to within `quantum / 2` (plus one rounding).
//! - Each axis is a column of **linear-prediction residuals**, as in FLAC: per
//!   axis and chunk the encoder tries the fixed predictors and integer LPC, and
//!   keeps the one with the smallest estimated size (significant bits of the
//!   zigzag residuals, plus 24 bits per LPC coefficient):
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
//!   varint deltas. Either way decoded times are within 0.5 µs of the input.
//!   Timestamps must be non-decreasing.
//! - The payload (time column if any, then x, y, z) is **zstd**-compressed at
//!   level [`ZSTD_LEVEL`], and a CRC-32 closes the chunk so that any corruption
//!   is an error, never wrong data.
//!
//! # Byte layout, codec version 1 (all integers little-endian)
//!
//! ```text
//! offset  size  field
//!  0       4    magic "VLBC"
//!  4       1    codec version = 1
//!  5       1    time mode: 0 = uniform (t0 + i·dt), 1 = per-sample µs deltas
//!  6       3    predictor of x, y, z: 0, 1, 2 = fixed order; 0x80 | p = LPC of order p (1 ..= 32)
//!  9       4    n, samples in the chunk (u32, 1 ..= MAX_SAMPLES_PER_CHUNK)
//! 13       8    quantum_m_s2 (f64, finite, > 0)
//! 21       8    t0_s (f64, finite): time of the first sample
//! 29       8    dt_s (f64): sample period in uniform mode (> 0, or 0 when n = 1);
//!               0 in delta mode
//! 37       4    payload length before compression (u32)
//! 41       4    compressed length c (u32)
//! 45       c    zstd frame of the payload
//! 45+c     4    CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320) of bytes 0 .. 45+c
//!
//! payload = [time: n−1 varints, delta mode only] [x column] [y column] [z column]
//! column  = fixed: n residual varints
//!         | LPC p: varint s, p zigzag varint coefficients c_1 … c_p, n residual varints
//! ```
//!
//! Decoding checks every field (magic, version, modes, orders, lengths, CRC,
//! exact varint counts, no trailing bytes, integer ranges, monotone time) and
//! answers a [`CodecError`]; it never panics on any input.

use std::ops::Range;

/// Magic bytes that open every chunk.
pub const MAGIC: [u8; 4] = *b"VLBC";

/// The codec version this build writes (and the only one it reads).
pub const CODEC_VERSION: u8 = 1;

/// zstd compression level of the payload.
pub const ZSTD_LEVEL: i32 = 3;

/// zstd minimum match length used by the encoder (the largest zstd allows).
const ZSTD_MIN_MATCH: u32 = 7;

/// Resolution of stored timestamps: delta-mode times are whole microseconds
/// from `t0`; uniform mode is used only when it is exact to half of this.
pub const TIME_RESOLUTION_S: f64 = 1e-6;

/// Largest number of samples in one chunk (about 17 min at 1 kHz); bounds the
/// memory a decoder allocates for a chunk it has not yet verified.
pub const MAX_SAMPLES_PER_CHUNK: usize = 1 << 20;

/// Default chunk length for [`encode_chunks`]: 4096 samples (4.1 s at 1 kHz).
pub const DEFAULT_SAMPLES_PER_CHUNK: usize = 4096;

/// Largest |quantised integer| accepted, so that integers and their `f64`
/// products stay exact (2^50, well inside the 2^53 mantissa).
const MAX_QUANTISED: i64 = 1 << 50;

const HEADER_LEN: usize = 45;
const TRAILER_LEN: usize = 4;
const TIME_UNIFORM: u8 = 0;
const TIME_DELTAS: u8 = 1;
/// A zigzag varint of any accepted residual takes at most this many bytes.
const MAX_VARINT_LEN: usize = 10;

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
    #[error("unsupported chunk codec version {version} (this build reads {CODEC_VERSION})")]
    UnsupportedVersion {
        /// The version byte found.
        version: u8,
    },
}

impl CodecError {
    fn invalid(field: &str, reason: impl Into<String>) -> Self {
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

/// A block of three-axis samples as columns: time in seconds, acceleration in m/s².
///
/// The fields are public for cheap building and reading; [`SampleBlock::validate`]
/// (called by [`encode_chunk`]) checks equal lengths, finite values and
/// non-decreasing time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleBlock {
    /// Sample times (s), non-decreasing.
    pub t_s: Vec<f64>,
    /// x acceleration (m/s²).
    pub x_m_s2: Vec<f64>,
    /// y acceleration (m/s²).
    pub y_m_s2: Vec<f64>,
    /// z acceleration (m/s²).
    pub z_m_s2: Vec<f64>,
}

impl SampleBlock {
    /// Builds a block and validates it.
    ///
    /// # Errors
    /// As [`SampleBlock::validate`].
    pub fn new(
        t_s: Vec<f64>,
        x_m_s2: Vec<f64>,
        y_m_s2: Vec<f64>,
        z_m_s2: Vec<f64>,
    ) -> Result<Self, CodecError> {
        let block = Self {
            t_s,
            x_m_s2,
            y_m_s2,
            z_m_s2,
        };
        block.validate()?;
        Ok(block)
    }

    /// An empty block with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t_s: Vec::with_capacity(n),
            x_m_s2: Vec::with_capacity(n),
            y_m_s2: Vec::with_capacity(n),
            z_m_s2: Vec::with_capacity(n),
        }
    }

    /// Appends one sample: time (s) and (x, y, z) in m/s².
    pub fn push(&mut self, t_s: f64, [x, y, z]: [f64; 3]) {
        self.t_s.push(t_s);
        self.x_m_s2.push(x);
        self.y_m_s2.push(y);
        self.z_m_s2.push(z);
    }

    /// Appends every sample of `other`.
    pub fn append(&mut self, other: &SampleBlock) {
        self.t_s.extend_from_slice(&other.t_s);
        self.x_m_s2.extend_from_slice(&other.x_m_s2);
        self.y_m_s2.extend_from_slice(&other.y_m_s2);
        self.z_m_s2.extend_from_slice(&other.z_m_s2);
    }

    /// Number of samples (the length of `t_s`).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the block holds no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The three acceleration columns, x, y, z.
    pub fn axes(&self) -> [&[f64]; 3] {
        [&self.x_m_s2, &self.y_m_s2, &self.z_m_s2]
    }

    /// Time of the first sample (s), if any.
    pub fn t_start_s(&self) -> Option<f64> {
        self.t_s.first().copied()
    }

    /// Time of the last sample (s), if any.
    pub fn t_end_s(&self) -> Option<f64> {
        self.t_s.last().copied()
    }

    /// A copy of the samples at indices `range`, clamped to the block.
    pub fn slice(&self, range: Range<usize>) -> SampleBlock {
        let end = range.end.min(self.len());
        let start = range.start.min(end);
        let take = |v: &Vec<f64>| v.get(start..end).map(<[f64]>::to_vec).unwrap_or_default();
        SampleBlock {
            t_s: take(&self.t_s),
            x_m_s2: take(&self.x_m_s2),
            y_m_s2: take(&self.y_m_s2),
            z_m_s2: take(&self.z_m_s2),
        }
    }

    /// The samples with `from_s ≤ t ≤ to_s` (both ends inclusive), assuming the
    /// block is valid (non-decreasing time).
    pub fn window(&self, from_s: f64, to_s: f64) -> SampleBlock {
        let start = self.t_s.partition_point(|&t| t < from_s);
        let end = self.t_s.partition_point(|&t| t <= to_s);
        self.slice(start..end)
    }

    /// Checks the block: equal column lengths, finite values, non-decreasing time.
    ///
    /// # Errors
    /// [`CodecError::InvalidBlock`] naming the column and the first bad index.
    pub fn validate(&self) -> Result<(), CodecError> {
        let n = self.t_s.len();
        for (field, column) in [
            ("x_m_s2", &self.x_m_s2),
            ("y_m_s2", &self.y_m_s2),
            ("z_m_s2", &self.z_m_s2),
        ] {
            if column.len() != n {
                return Err(CodecError::invalid(
                    field,
                    format!("has {} samples, t_s has {n}", column.len()),
                ));
            }
        }
        for (field, column) in [
            ("t_s", &self.t_s),
            ("x_m_s2", &self.x_m_s2),
            ("y_m_s2", &self.y_m_s2),
            ("z_m_s2", &self.z_m_s2),
        ] {
            if let Some(i) = column.iter().position(|v| !v.is_finite()) {
                return Err(CodecError::invalid(
                    field,
                    format!("value at index {i} is not finite"),
                ));
            }
        }
        if let Some(i) = self.t_s.windows(2).position(|w| w[1] < w[0]) {
            return Err(CodecError::invalid(
                "t_s",
                format!("time decreases at index {}", i + 1),
            ));
        }
        Ok(())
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
}

/// The fixed-size header of an encoded chunk, readable without decompressing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChunkHeader {
    /// Codec version byte.
    pub version: u8,
    /// Number of samples.
    pub samples: usize,
    /// Quantisation step of the values (m/s²).
    pub quantum_m_s2: f64,
    /// Time of the first sample (s).
    pub t0_s: f64,
    /// How the timestamps are stored.
    pub time: TimeEncoding,
    /// Predictor of the x, y and z columns.
    pub predictors: [PredictorKind; 3],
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
/// `quantum_m_s2` is the resolution of the source (m/s²); the codec is lossless
/// for values on that grid and otherwise rounds to the nearest grid point.
///
/// # Errors
/// [`CodecError::InvalidBlock`] for an empty, invalid or over-long block
/// (more than [`MAX_SAMPLES_PER_CHUNK`]), a quantum that is not a positive
/// finite number (`quantum_m_s2`), a value whose quantised integer exceeds 2^50,
/// or a time span that does not fit in microseconds.
pub fn encode_chunk(block: &SampleBlock, quantum_m_s2: f64) -> Result<Vec<u8>, CodecError> {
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
    let time = match uniform_period(&block.t_s) {
        Some(dt_s) => TimeEncoding::Uniform { dt_s },
        None => {
            write_time_deltas(&block.t_s, &mut payload)?;
            TimeEncoding::Deltas
        }
    };

    let mut predictor_bytes = [0u8; 3];
    let mut quantised = Vec::with_capacity(n);
    let mut residuals = Vec::with_capacity(n);
    for (axis, (field, column)) in ["x_m_s2", "y_m_s2", "z_m_s2"]
        .into_iter()
        .zip(block.axes())
        .enumerate()
    {
        quantise(field, column, quantum_m_s2, &mut quantised)?;
        let predictor = best_predictor(&quantised, &mut residuals);
        predictor_bytes[axis] = predictor.header_byte();
        if let Predictor::Lpc {
            coefficients,
            shift,
        } = &predictor
        {
            write_varint(u64::from(*shift), &mut payload);
            for &c in coefficients {
                write_varint(zigzag(c), &mut payload);
            }
        }
        predictor.residuals(&quantised, &mut residuals);
        for &r in &residuals {
            write_varint(zigzag(r), &mut payload);
        }
    }

    let compressed = compress(&payload)
        .map_err(|e| CodecError::invalid("block", format!("zstd compression failed: {e}")))?;
    let payload_len = u32::try_from(payload.len())
        .map_err(|_| CodecError::invalid("block", "payload exceeds 4 GiB"))?;
    let compressed_len = u32::try_from(compressed.len())
        .map_err(|_| CodecError::invalid("block", "compressed payload exceeds 4 GiB"))?;
    let samples = u32::try_from(n)
        .map_err(|_| CodecError::invalid("t_s", "too many samples for one chunk"))?;

    let mut out = Vec::with_capacity(HEADER_LEN + compressed.len() + TRAILER_LEN);
    out.extend_from_slice(&MAGIC);
    out.push(CODEC_VERSION);
    let dt_s = match time {
        TimeEncoding::Uniform { dt_s } => {
            out.push(TIME_UNIFORM);
            dt_s
        }
        TimeEncoding::Deltas => {
            out.push(TIME_DELTAS);
            0.0
        }
    };
    out.extend_from_slice(&predictor_bytes);
    out.extend_from_slice(&samples.to_le_bytes());
    out.extend_from_slice(&quantum_m_s2.to_le_bytes());
    out.extend_from_slice(&t0_s.to_le_bytes());
    out.extend_from_slice(&dt_s.to_le_bytes());
    out.extend_from_slice(&payload_len.to_le_bytes());
    out.extend_from_slice(&compressed_len.to_le_bytes());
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

/// Reads and checks the header and checksum of a chunk without decompressing it.
///
/// # Errors
/// [`CodecError::Corrupt`] for wrong magic, lengths, checksum or header fields;
/// [`CodecError::UnsupportedVersion`] for another codec version.
pub fn read_header(bytes: &[u8]) -> Result<ChunkHeader, CodecError> {
    parse_header(bytes).map(|(header, _)| header)
}

/// Decodes a chunk written by [`encode_chunk`].
///
/// # Errors
/// [`CodecError::Corrupt`] if any check fails (see the module docs);
/// [`CodecError::UnsupportedVersion`] for another codec version. Never panics.
pub fn decode_chunk(bytes: &[u8]) -> Result<SampleBlock, CodecError> {
    let (header, compressed) = parse_header(bytes)?;
    let n = header.samples;
    let payload_len = read_u32(bytes, 37) as usize;
    let payload = zstd::bulk::decompress(compressed, payload_len)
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
    let t_s = match header.time {
        TimeEncoding::Uniform { dt_s } => (0..n).map(|i| header.t0_s + i as f64 * dt_s).collect(),
        TimeEncoding::Deltas => read_time_deltas(&mut reader, header.t0_s, n)?,
    };
    let mut axes: [Vec<f64>; 3] = Default::default();
    for (column, kind) in axes.iter_mut().zip(header.predictors) {
        *column = read_column(&mut reader, n, kind, header.quantum_m_s2)?;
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
            let bytes = encode_chunk(&part, quantum_m_s2)?;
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

/// The period `dt` if every `t[i]` is within half a [`TIME_RESOLUTION_S`] of
/// `t[0] + i·dt`, with `dt` from the end points; a single sample has `dt = 0`.
fn uniform_period(t_s: &[f64]) -> Option<f64> {
    let n = t_s.len();
    if n == 1 {
        return Some(0.0);
    }
    let t0 = t_s[0];
    let dt = (t_s[n - 1] - t0) / (n - 1) as f64;
    if !(dt > 0.0 && dt.is_finite()) {
        return None;
    }
    let tolerance = TIME_RESOLUTION_S / 2.0;
    t_s.iter()
        .enumerate()
        .all(|(i, &t)| (t - (t0 + i as f64 * dt)).abs() <= tolerance)
        .then_some(dt)
}

fn write_time_deltas(t_s: &[f64], payload: &mut Vec<u8>) -> Result<(), CodecError> {
    let t0 = t_s[0];
    let mut previous_us = 0i64;
    for (i, &t) in t_s.iter().enumerate().skip(1) {
        let offset_us = ((t - t0) / TIME_RESOLUTION_S).round();
        if offset_us.abs() > MAX_QUANTISED as f64 {
            return Err(CodecError::invalid(
                "t_s",
                format!("time at index {i} is too far from the chunk start for microseconds"),
            ));
        }
        let offset_us = offset_us as i64;
        write_varint(zigzag(offset_us - previous_us), payload);
        previous_us = offset_us;
    }
    Ok(())
}

fn read_time_deltas(
    reader: &mut VarintReader<'_>,
    t0_s: f64,
    n: usize,
) -> Result<Vec<f64>, CodecError> {
    let mut t_s = Vec::with_capacity(n);
    t_s.push(t0_s);
    let mut offset_us = 0i64;
    for _ in 1..n {
        let delta = unzigzag(reader.next()?);
        if delta < 0 {
            return Err(CodecError::corrupt("time decreases"));
        }
        offset_us = offset_us
            .checked_add(delta)
            .filter(|o| *o <= MAX_QUANTISED)
            .ok_or_else(|| CodecError::corrupt("time offset out of range"))?;
        t_s.push(t0_s + offset_us as f64 * TIME_RESOLUTION_S);
    }
    Ok(t_s)
}

fn quantise(
    field: &str,
    column: &[f64],
    quantum_m_s2: f64,
    out: &mut Vec<i64>,
) -> Result<(), CodecError> {
    out.clear();
    for (i, &v) in column.iter().enumerate() {
        let q = (v / quantum_m_s2).round();
        if q.abs() > MAX_QUANTISED as f64 {
            return Err(CodecError::invalid(
                field,
                format!("value {v} at index {i} is out of range for quantum {quantum_m_s2} m/s²"),
            ));
        }
        out.push(q as i64);
    }
    Ok(())
}

/// How one column is predicted (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PredictorKind {
    /// Fixed polynomial predictor of order 0, 1 or 2.
    Fixed {
        /// The order.
        order: u8,
    },
    /// Linear prediction with `order` quantised coefficients stored in the payload.
    Lpc {
        /// Number of coefficients, 1 ..= [`MAX_LPC_ORDER`].
        order: u8,
    },
}

impl PredictorKind {
    fn from_header_byte(byte: u8) -> Option<Self> {
        match byte {
            0..=2 => Some(Self::Fixed { order: byte }),
            _ if byte & LPC_FLAG != 0 => {
                let order = byte & !LPC_FLAG;
                (1..=MAX_LPC_ORDER as u8)
                    .contains(&order)
                    .then_some(Self::Lpc { order })
            }
            _ => None,
        }
    }
}

/// Highest LPC order a chunk may use.
pub const MAX_LPC_ORDER: usize = 32;
/// Header flag of an LPC predictor byte; the low bits are the order.
const LPC_FLAG: u8 = 0x80;
/// Fractional bits of the quantised LPC coefficients the encoder writes.
const LPC_SHIFT: u8 = 14;
/// Largest shift and |coefficient| a decoder accepts.
const MAX_LPC_SHIFT: u64 = 30;
const MAX_LPC_COEFFICIENT: i64 = 1 << 20;
/// LPC orders the encoder tries.
const LPC_ORDERS: [usize; 3] = [4, 8, 16];
/// The encoder tries LPC only when every |q| is below this, which keeps
/// Σ c·q inside i64 (2^20 · 2^31 · 32 = 2^56).
const LPC_INPUT_LIMIT: i64 = 1 << 31;

#[derive(Debug, Clone, PartialEq)]
enum Predictor {
    Fixed(u8),
    Lpc { coefficients: Vec<i64>, shift: u8 },
}

impl Predictor {
    fn header_byte(&self) -> u8 {
        match self {
            Predictor::Fixed(order) => *order,
            // Orders are at most MAX_LPC_ORDER (32), so they fit in the low bits.
            Predictor::Lpc { coefficients, .. } => LPC_FLAG | coefficients.len() as u8,
        }
    }

    /// Residuals of `q` into `out`. Fixed: the polynomial differences, lower
    /// orders at the start. LPC: `q[i] − ⌊Σ c_j q[i−1−j] / 2^shift⌋` for
    /// i ≥ order, first differences before. Inputs are bounded (2^50 fixed,
    /// 2^31 LPC), so nothing overflows.
    fn residuals(&self, q: &[i64], out: &mut Vec<i64>) {
        out.clear();
        match self {
            Predictor::Fixed(order) => out.extend((0..q.len()).map(|i| match (order, i) {
                (0, _) | (_, 0) => q[i],
                (1, _) | (_, 1) => q[i] - q[i - 1],
                _ => q[i] - 2 * q[i - 1] + q[i - 2],
            })),
            Predictor::Lpc {
                coefficients,
                shift,
            } => {
                let p = coefficients.len();
                for i in 0..q.len() {
                    let r = if i == 0 {
                        q[0]
                    } else if i < p {
                        q[i] - q[i - 1]
                    } else {
                        let sum: i64 = coefficients
                            .iter()
                            .zip(q[i - p..i].iter().rev())
                            .map(|(c, v)| c * v)
                            .sum();
                        q[i] - (sum >> shift)
                    };
                    out.push(r);
                }
            }
        }
    }
}

/// Approximate coded size in bits: significant bits of each zigzag residual.
fn cost_bits(residuals: &[i64]) -> u64 {
    residuals
        .iter()
        .map(|&r| u64::from(65 - zigzag(r).leading_zeros()))
        .sum()
}

/// The predictor with the smallest estimated size among fixed orders 0–2 and
/// LPC of orders [`LPC_ORDERS`] (coefficients counted at 24 bits each).
fn best_predictor(q: &[i64], scratch: &mut Vec<i64>) -> Predictor {
    let mut best = Predictor::Fixed(1);
    let mut best_bits = u64::MAX;
    let mut consider = |candidate: Predictor, overhead: u64, scratch: &mut Vec<i64>| {
        candidate.residuals(q, scratch);
        let bits = cost_bits(scratch) + overhead;
        if bits < best_bits {
            best_bits = bits;
            best = candidate;
        }
    };
    for order in 0..=2 {
        consider(Predictor::Fixed(order), 0, scratch);
    }
    if q.iter().all(|v| v.abs() < LPC_INPUT_LIMIT) {
        for (order, a) in lpc_coefficients(q) {
            let scale = f64::from(1u32 << LPC_SHIFT);
            let coefficients = a
                .iter()
                .map(|c| {
                    ((c * scale).round() as i64)
                        .clamp(1 - MAX_LPC_COEFFICIENT, MAX_LPC_COEFFICIENT - 1)
                })
                .collect();
            let candidate = Predictor::Lpc {
                coefficients,
                shift: LPC_SHIFT,
            };
            consider(candidate, 8 + 24 * order as u64, scratch);
        }
    }
    best
}

/// Linear-prediction coefficients a_1 … a_p (x̂[i] = Σ a_j x[i−j]) for each
/// order in [`LPC_ORDERS`] that fits the column, by the Levinson–Durbin
/// recursion on the autocorrelation (Makhoul, "Linear prediction: a tutorial
/// review", Proc. IEEE 63(4), 1975, eqs. 38–42).
fn lpc_coefficients(q: &[i64]) -> Vec<(usize, Vec<f64>)> {
    let max_order = LPC_ORDERS[LPC_ORDERS.len() - 1];
    if q.len() <= 4 * max_order {
        return Vec::new();
    }
    let x: Vec<f64> = q.iter().map(|&v| v as f64).collect();
    let r: Vec<f64> = (0..=max_order)
        .map(|k| x.iter().zip(&x[k..]).map(|(a, b)| a * b).sum())
        .collect();
    if r[0] <= 0.0 {
        return Vec::new();
    }
    let mut a = vec![0.0; max_order];
    let mut previous = vec![0.0; max_order];
    // A tiny white-noise floor keeps the recursion well conditioned.
    let mut error = r[0] * (1.0 + 1e-9);
    let mut out = Vec::new();
    for m in 0..max_order {
        let acc = r[m + 1] - (0..m).map(|j| a[j] * r[m - j]).sum::<f64>();
        let k = acc / error;
        if !k.is_finite() || k.abs() >= 1.0 {
            break;
        }
        previous[..m].copy_from_slice(&a[..m]);
        a[m] = k;
        for j in 0..m {
            a[j] = previous[j] - k * previous[m - 1 - j];
        }
        error *= 1.0 - k * k;
        if LPC_ORDERS.contains(&(m + 1)) {
            out.push((m + 1, a[..=m].to_vec()));
        }
    }
    out
}

fn read_column(
    reader: &mut VarintReader<'_>,
    n: usize,
    kind: PredictorKind,
    quantum_m_s2: f64,
) -> Result<Vec<f64>, CodecError> {
    let out_of_range = || CodecError::corrupt("quantised value out of range");
    let mut q: Vec<i64> = Vec::with_capacity(n);
    match kind {
        PredictorKind::Fixed { order } => {
            for i in 0..n {
                let r = i128::from(unzigzag(reader.next()?));
                let prediction = match (order, i) {
                    (0, _) | (_, 0) => 0,
                    (1, _) | (_, 1) => i128::from(q[i - 1]),
                    _ => 2 * i128::from(q[i - 1]) - i128::from(q[i - 2]),
                };
                q.push(bounded(prediction + r).ok_or_else(out_of_range)?);
            }
        }
        PredictorKind::Lpc { order } => {
            let shift = reader.next()?;
            if shift > MAX_LPC_SHIFT {
                return Err(CodecError::corrupt(format!("LPC shift {shift}")));
            }
            let coefficients = (0..order)
                .map(|_| {
                    let c = unzigzag(reader.next()?);
                    if c.abs() >= MAX_LPC_COEFFICIENT {
                        return Err(CodecError::corrupt(format!("LPC coefficient {c}")));
                    }
                    Ok(i128::from(c))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let p = coefficients.len();
            for i in 0..n {
                let r = i128::from(unzigzag(reader.next()?));
                let prediction = if i == 0 {
                    0
                } else if i < p {
                    i128::from(q[i - 1])
                } else {
                    // |c| < 2^20, |q| ≤ 2^50, p ≤ 32: |Σ| < 2^75, no i128 overflow.
                    let sum: i128 = coefficients
                        .iter()
                        .zip(q[i - p..i].iter().rev())
                        .map(|(c, &v)| c * i128::from(v))
                        .sum();
                    sum >> shift
                };
                q.push(bounded(prediction + r).ok_or_else(out_of_range)?);
            }
        }
    }
    Ok(dequantise(q, quantum_m_s2))
}

/// Integers back to values. A decimal quantum (0.01 m/s² for a sketch printing two
/// decimals) is the reciprocal of an integer d; then `k / d` is the correctly rounded
/// value of the printed decimal — the same `f64` a parser reading "4.31" gets —
/// whereas `k · 0.01` can be one ulp off (4.3100000000000005). Other quanta (one
/// ADXL345 count) decode as `k · quantum`, bit-identical to how counts were scaled.
fn dequantise(q: Vec<i64>, quantum_m_s2: f64) -> Vec<f64> {
    let divisor = 1.0 / quantum_m_s2;
    let decimal = divisor >= 1.0 && (divisor - divisor.round()).abs() < 1e-9 * divisor && {
        let d = divisor.round();
        // Only powers of ten: exactly what a printed decimal resolution is.
        (0..=9).any(|e| d == 10f64.powi(e))
    };
    if decimal {
        let d = divisor.round();
        q.into_iter().map(|k| k as f64 / d).collect()
    } else {
        q.into_iter().map(|k| k as f64 * quantum_m_s2).collect()
    }
}

/// `v` as i64 if |v| ≤ 2^50 (the quantised range).
fn bounded(v: i128) -> Option<i64> {
    (v.abs() <= i128::from(MAX_QUANTISED)).then_some(v as i64)
}

fn parse_header(bytes: &[u8]) -> Result<(ChunkHeader, &[u8]), CodecError> {
    if bytes.len() < HEADER_LEN + TRAILER_LEN {
        return Err(CodecError::corrupt(format!(
            "{} bytes is shorter than a chunk header",
            bytes.len()
        )));
    }
    if bytes[0..4] != MAGIC {
        return Err(CodecError::corrupt("bad magic"));
    }
    let version = bytes[4];
    if version != CODEC_VERSION {
        return Err(CodecError::UnsupportedVersion { version });
    }
    let compressed_len = read_u32(bytes, 41) as usize;
    if bytes.len() != HEADER_LEN + compressed_len + TRAILER_LEN {
        return Err(CodecError::corrupt(format!(
            "chunk is {} bytes, header says {}",
            bytes.len(),
            HEADER_LEN + compressed_len + TRAILER_LEN
        )));
    }
    let body_len = HEADER_LEN + compressed_len;
    if crc32(&bytes[..body_len]) != read_u32(bytes, body_len) {
        return Err(CodecError::corrupt("checksum mismatch"));
    }

    let samples = read_u32(bytes, 9) as usize;
    if samples == 0 || samples > MAX_SAMPLES_PER_CHUNK {
        return Err(CodecError::corrupt(format!("sample count {samples}")));
    }
    let quantum_m_s2 = read_f64(bytes, 13);
    if !(quantum_m_s2.is_finite() && quantum_m_s2 > 0.0) {
        return Err(CodecError::corrupt(format!("quantum {quantum_m_s2}")));
    }
    let t0_s = read_f64(bytes, 21);
    if !t0_s.is_finite() {
        return Err(CodecError::corrupt("t0 is not finite"));
    }
    let dt_s = read_f64(bytes, 29);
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
        TIME_DELTAS => {
            if dt_s != 0.0 {
                return Err(CodecError::corrupt("sample period set in delta mode"));
            }
            TimeEncoding::Deltas
        }
        mode => return Err(CodecError::corrupt(format!("time mode {mode}"))),
    };
    let mut predictors = [PredictorKind::Fixed { order: 0 }; 3];
    let mut extra_varints = 0;
    for (kind, &byte) in predictors.iter_mut().zip(&bytes[6..9]) {
        *kind = PredictorKind::from_header_byte(byte)
            .ok_or_else(|| CodecError::corrupt(format!("predictor byte {byte:#04x}")))?;
        if let PredictorKind::Lpc { order } = kind {
            extra_varints += 1 + usize::from(*order);
        }
    }
    let payload_len = read_u32(bytes, 37) as usize;
    let varints = extra_varints
        + match time {
            TimeEncoding::Uniform { .. } => 3 * samples,
            TimeEncoding::Deltas => 4 * samples - 1,
        };
    if payload_len < varints || payload_len > varints * MAX_VARINT_LEN {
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
        predictors,
    };
    Ok((header, &bytes[HEADER_LEN..body_len]))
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

fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

fn unzigzag(u: u64) -> i64 {
    ((u >> 1) as i64) ^ -((u & 1) as i64)
}

fn write_varint(mut u: u64, out: &mut Vec<u8>) {
    while u >= 0x80 {
        out.push((u as u8) | 0x80);
        u >>= 7;
    }
    out.push(u as u8);
}

struct VarintReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl VarintReader<'_> {
    /// Reads one LEB128 varint, rejecting truncation and values past 64 bits.
    fn next(&mut self) -> Result<u64, CodecError> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = *self
                .bytes
                .get(self.pos)
                .ok_or_else(|| CodecError::corrupt("payload ends inside a varint"))?;
            self.pos += 1;
            let bits = u64::from(byte & 0x7f);
            if shift == 63 && bits > 1 {
                return Err(CodecError::corrupt("varint overflows 64 bits"));
            }
            value |= bits << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(CodecError::corrupt("varint longer than 10 bytes"))
    }
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), the zlib/PNG checksum.
/// Check value: `crc32(b"123456789") == 0xCBF43926`.
fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |crc, &b| {
        CRC32_TABLE[((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8)
    })
}

const CRC32_TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
};

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const LSB_M_S2: f64 = 0.0039 * 9.80665;

    fn uniform_block(
        n: usize,
        fs_hz: f64,
        mut counts: impl FnMut(usize) -> [i64; 3],
    ) -> SampleBlock {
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
            (short, 0.01, include_bytes!("testdata/codec_v1_short.bin")),
            (tone, LSB_M_S2, include_bytes!("testdata/codec_v1_tone.bin")),
        ]
    }

    #[test]
    fn version_1_chunks_are_committed_as_this_encoder_writes_them() {
        // The golden chunks that later codec versions must keep decoding.
        for (block, quantum, golden) in golden_v1_blocks() {
            assert_eq!(encode_chunk(&block, quantum).unwrap(), golden);
            assert_eq!(decode_chunk(golden).unwrap().axes(), block.axes());
        }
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
        assert!(
            matches!(header.time, TimeEncoding::Uniform { dt_s } if (dt_s - 1e-3).abs() < 1e-15)
        );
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
        assert!((decoded.z_m_s2[0] - 9.81).abs() <= 0.005 + 1e-12);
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
            read_header(&bytes).unwrap().predictors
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
        let ok =
            || SampleBlock::new(vec![0.0, 1.0], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]).unwrap();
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
        let mut b = ok();
        b.x_m_s2[0] = 1e300;
        assert_eq!(field(encode_chunk(&b, 0.01).unwrap_err()), "x_m_s2");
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
        future[4] = 2;
        assert_eq!(
            decode_chunk(&future),
            Err(CodecError::UnsupportedVersion { version: 2 })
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

    fn arb_block() -> impl Strategy<Value = (SampleBlock, f64)> {
        (
            1usize..200,
            prop_oneof![Just(LSB_M_S2), Just(0.01), 1e-6..10.0f64],
        )
            .prop_flat_map(|(n, quantum)| {
                let values = prop::collection::vec(-1e4..1e4f64, n);
                let steps = prop::collection::vec(0.0..0.1f64, n);
                (values.clone(), values.clone(), values, steps, -1e5..1e5f64).prop_map(
                    move |(x, y, z, steps, t0)| {
                        let t_s = steps
                            .iter()
                            .scan(t0, |t, dt| {
                                *t += dt;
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
                    },
                )
            })
    }

    proptest! {
        #[test]
        fn off_grid_values_are_within_half_a_quantum((block, quantum) in arb_block()) {
            let decoded = decode_chunk(&encode_chunk(&block, quantum).unwrap()).unwrap();
            prop_assert_eq!(decoded.len(), block.len());
            for (a, b) in decoded.axes().iter().zip(block.axes()) {
                for (u, v) in a.iter().zip(b) {
                    // quantum/2 from rounding, plus one ulp-scale rounding of k·quantum.
                    prop_assert!((u - v).abs() <= quantum / 2.0 + 1e-12 * v.abs().max(1.0));
                }
            }
            for (u, v) in decoded.t_s.iter().zip(&block.t_s) {
                // 0.5 µs from the microsecond grid, plus f64 rounding at |t| ≤ 1e5 s.
                prop_assert!((u - v).abs() <= 0.5e-6 + 1e-10);
            }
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
}
