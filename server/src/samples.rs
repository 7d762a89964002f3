//! Storing and reading a stream's samples: parsed captures in, encoded chunks
//! to the database, windows (optionally decimated for plots) out.

use crate::db::{self, Db, ingest_writer::IngestWriter, samples::StoredChunk};
use crate::store::{self, ContentDigest, SampleBlock, codec};

/// Samples the codec refuses are the request's fault (422 naming `samples`); the
/// database's and the spool's failures are the server's.
impl From<SampleError> for crate::error::ApiError {
    fn from(e: SampleError) -> Self {
        match e {
            SampleError::Codec(c) => Self::validation("samples", c.to_string()),
            SampleError::Db(d) => d.into(),
            SampleError::Spool(e) => Self::internal(e),
        }
    }
}

/// Samples per stored chunk: 4096 (4 s at 1 kHz), so a window query decodes little more than it needs.
pub const SAMPLES_PER_CHUNK: usize = codec::DEFAULT_SAMPLES_PER_CHUNK;

/// Why samples could not be stored or read.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// The block or quantum was rejected by the codec.
    #[error("{0}")]
    Codec(#[from] store::CodecError),
    /// The database failed.
    #[error(transparent)]
    Db(#[from] sqlx::Error),
    /// The upload's spool file could not be written or read.
    #[error("upload spool: {0}")]
    Spool(#[from] std::io::Error),
}

/// Encodes a block into stored chunks of [`SAMPLES_PER_CHUNK`] samples.
fn encode(block: &SampleBlock, quantum_m_s2: f64) -> Result<Vec<StoredChunk>, SampleError> {
    Ok(
        codec::encode_chunks(block, quantum_m_s2, SAMPLES_PER_CHUNK)?
            .into_iter()
            .map(|c| StoredChunk {
                seq: 0,
                t_start_s: c.t_start_s,
                t_end_s: c.t_end_s,
                sample_count: c.samples as i64,
                codec_version: i64::from(codec::CODEC_VERSION),
                payload: c.bytes,
            })
            .collect(),
    )
}

/// Encodes `block` (every value bit for bit: as integers on the `quantum_m_s2` grid where it
/// can, exactly otherwise) and appends it to the stream in one transaction: all of it is
/// stored, or none.
pub async fn append(
    db: &Db,
    stream_id: i64,
    block: &SampleBlock,
    quantum_m_s2: f64,
) -> Result<usize, SampleError> {
    if block.is_empty() {
        return Ok(0);
    }
    db::samples::append(db, stream_id, &encode(block, quantum_m_s2)?).await?;
    Ok(block.len())
}

/// Encoded chunks of an upload, written to a file while the capture is parsed so that
/// the upload holds one chunk of samples in memory, whatever the capture's length;
/// stored afterwards in one transaction ([`append_spooled`]). Samples come in any
/// number at a time and leave in chunks of [`SAMPLES_PER_CHUNK`], as
/// [`codec::encode_chunks`] cuts a whole block. The file is removed when the spool
/// is dropped.
///
/// Each chunk is encoded on the finest value grid seen up to it (a grid only gets
/// finer as more decimals appear, and a value on a coarser grid lies on every finer
/// one), so every value is stored bit for bit, as [`append`] stores it. Which
/// encoding an axis took is carried from chunk to chunk ([`codec::ColumnChoices`]).
#[derive(Debug)]
pub struct ChunkSpool {
    path: std::path::PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    pending: SampleBlock,
    quantum_m_s2: f64,
    /// What the encoder learned about each axis, carried across the capture's chunks.
    choices: codec::ColumnChoices,
    chunks: usize,
    samples: usize,
}

impl ChunkSpool {
    /// A new, empty spool file in `dir` (created if missing).
    ///
    /// # Errors
    /// The file system's.
    pub fn create(dir: &std::path::Path) -> std::io::Result<Self> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT: AtomicU64 = AtomicU64::new(0);
        std::fs::create_dir_all(dir)?;
        let path = dir.join(format!(
            "upload-{}-{}.chunks",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)?;
        Ok(Self {
            path,
            file: std::io::BufWriter::with_capacity(1 << 16, file),
            pending: SampleBlock::default(),
            quantum_m_s2: 1.0,
            choices: codec::ColumnChoices::default(),
            chunks: 0,
            samples: 0,
        })
    }

    /// Adds samples whose values are integer multiples of `quantum_m_s2` (or off every
    /// grid); every full chunk is encoded and written.
    ///
    /// # Errors
    /// [`SampleError::Codec`] for a block the codec refuses (decreasing times, …),
    /// [`SampleError::Spool`] when the file cannot be written.
    pub fn push(&mut self, block: &SampleBlock, quantum_m_s2: f64) -> Result<(), SampleError> {
        self.pending.append(block);
        self.quantum_m_s2 = quantum_m_s2;
        let full = self.pending.len() / SAMPLES_PER_CHUNK * SAMPLES_PER_CHUNK;
        if full > 0 {
            let rest = self.pending.slice(full..self.pending.len());
            let head = std::mem::replace(&mut self.pending, rest);
            self.write(&head.slice(0..full))?;
        }
        Ok(())
    }

    /// Encodes and writes the last, partial chunk.
    ///
    /// # Errors
    /// As [`ChunkSpool::push`].
    pub fn finish(&mut self) -> Result<(), SampleError> {
        let last = std::mem::take(&mut self.pending);
        if !last.is_empty() {
            self.write(&last)?;
        }
        std::io::Write::flush(&mut self.file)?;
        Ok(())
    }

    /// Samples written so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    fn write(&mut self, block: &SampleBlock) -> Result<(), SampleError> {
        use std::io::Write;
        let chunks = codec::encode_chunks_with(
            block,
            self.quantum_m_s2,
            SAMPLES_PER_CHUNK,
            &mut self.choices,
        )?;
        for chunk in chunks {
            let len = u32::try_from(chunk.bytes.len())
                .map_err(|_| std::io::Error::other("chunk larger than 4 GiB"))?;
            self.file.write_all(&chunk.t_start_s.to_le_bytes())?;
            self.file.write_all(&chunk.t_end_s.to_le_bytes())?;
            self.file.write_all(&(chunk.samples as u64).to_le_bytes())?;
            self.file.write_all(&len.to_le_bytes())?;
            self.file.write_all(&chunk.bytes)?;
            self.chunks += 1;
            self.samples += chunk.samples;
        }
        Ok(())
    }

    /// Reads the chunks back, in order, one per call.
    fn reader(
        &mut self,
    ) -> std::io::Result<impl FnMut() -> std::io::Result<Option<StoredChunk>> + '_> {
        use std::io::{Read, Seek};
        std::io::Write::flush(&mut self.file)?;
        let mut file = std::io::BufReader::with_capacity(1 << 16, self.file.get_ref());
        file.seek(std::io::SeekFrom::Start(0))?;
        let mut left = self.chunks;
        Ok(move || {
            if left == 0 {
                return Ok(None);
            }
            left -= 1;
            let mut head = [0u8; 28];
            file.read_exact(&mut head)?;
            let field = |at: usize| <[u8; 8]>::try_from(&head[at..at + 8]).unwrap_or_default();
            let len = u32::from_le_bytes([head[24], head[25], head[26], head[27]]) as usize;
            let mut payload = vec![0; len];
            file.read_exact(&mut payload)?;
            Ok(Some(StoredChunk {
                seq: 0,
                t_start_s: f64::from_le_bytes(field(0)),
                t_end_s: f64::from_le_bytes(field(8)),
                sample_count: i64::from_le_bytes(field(16)),
                codec_version: i64::from(codec::CODEC_VERSION),
                payload,
            }))
        })
    }
}

/// Removes the spool files in `dir` left by uploads of server processes that no longer
/// run (killed mid-upload: a spool is otherwise removed when it is dropped). Files of a
/// live process, such as another replica sharing the data directory, are kept.
/// Returns how many were removed.
pub fn remove_stale_spools(dir: &std::path::Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix("upload-"))
            .and_then(|n| n.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let alive = std::path::Path::new("/proc").join(pid.to_string()).exists();
        if !alive && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

impl Drop for ChunkSpool {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Stores a finished spool's chunks after the stream's last chunk in one transaction,
/// reading them one at a time: all of them are stored, or none. Returns the samples stored.
///
/// # Errors
/// [`SampleError::Db`], or [`SampleError::Spool`] when the file cannot be read back
/// (the transaction is then rolled back).
pub async fn append_spooled(
    db: &Db,
    stream_id: i64,
    spool: &mut ChunkSpool,
) -> Result<usize, SampleError> {
    let samples = spool.samples();
    db::samples::append_each(db, stream_id, spool.reader()?).await?;
    Ok(samples)
}

/// Appends a WebSocket ingest batch exactly once: the batch row and its chunks in one
/// transaction (on SQLite shared with the batches of other streams waiting at the same
/// moment, see [`crate::db::ingest_writer`]). Returns after the commit; `Ok(false)` when
/// batch `seq` was already committed (nothing stored). On PostgreSQL the commit is
/// announced to the other replicas as from `origin` (see `live`).
pub async fn append_batch(
    db: &Db,
    writer: &IngestWriter,
    stream_id: i64,
    seq: i64,
    block: &SampleBlock,
    quantum_m_s2: f64,
    origin: u64,
) -> Result<bool, SampleError> {
    let chunks = if block.is_empty() {
        Vec::new()
    } else {
        encode(block, quantum_m_s2)?
    };
    Ok(writer
        .append_batch(db, stream_id, seq, block.len() as i64, chunks, origin)
        .await?)
}

/// The stream's samples with `from_s ≤ t ≤ to_s` (unbounded ends when `None`), with the
/// stream's calibration applied (what analyses, exports and viewers see).
pub async fn read(
    db: &Db,
    stream_id: i64,
    from_s: Option<f64>,
    to_s: Option<f64>,
) -> Result<SampleBlock, SampleError> {
    let mut block = read_raw(db, stream_id, from_s, to_s).await?;
    calibrate(db, stream_id, &mut block).await?;
    Ok(block)
}

/// Applies the stream's calibration to `block`, read from it, its unmeasured axes
/// kept at zero.
async fn calibrate(db: &Db, stream_id: i64, block: &mut SampleBlock) -> Result<(), SampleError> {
    if let Some(c) = db::streams::calibration(db, stream_id).await? {
        crate::calibration::apply(block, &c);
        let measured = db::streams::axes(db, stream_id).await?.0;
        crate::calibration::fill_unmeasured(block, measured, 0.0);
    }
    Ok(())
}

/// The samples of stored chunks `first..first + count` (one ingest batch), calibrated.
pub async fn read_chunk_range(
    db: &Db,
    stream_id: i64,
    first: i64,
    count: i64,
) -> Result<SampleBlock, SampleError> {
    let chunks = db::samples::chunk_range(db, stream_id, first, count).await?;
    let mut block = decode(&chunks)?;
    calibrate(db, stream_id, &mut block).await?;
    Ok(block)
}

/// As [`read`], without the calibration: the values as received.
pub async fn read_raw(
    db: &Db,
    stream_id: i64,
    from_s: Option<f64>,
    to_s: Option<f64>,
) -> Result<SampleBlock, SampleError> {
    let chunks = db::samples::chunks(db, stream_id, from_s, to_s).await?;
    let from = from_s.unwrap_or(f64::NEG_INFINITY);
    let to = to_s.unwrap_or(f64::INFINITY);
    Ok(codec::decode_window(
        chunks.iter().map(|c| c.payload.as_slice()),
        from,
        to,
    )?)
}

/// Keeps at most `max_points` samples for a plot: each bucket's minimum and maximum per
/// axis, in time order, so peaks survive (`analysis::decimate`).
pub fn decimate(block: &SampleBlock, max_points: usize) -> Result<SampleBlock, analysis::Error> {
    if block.len() <= max_points {
        return Ok(block.clone());
    }
    let [x, y, z] = block.axes();
    let indices = analysis::decimate::min_max_indices(&block.t_s, &[x, y, z], max_points)?;
    let mut out = SampleBlock::with_capacity(indices.len());
    for i in indices {
        out.push(
            block.t_s[i],
            [block.x_m_s2[i], block.y_m_s2[i], block.z_m_s2[i]],
        );
    }
    Ok(out)
}

/// The identity of what an analysis was computed from: the stream's content digest
/// (its chunks, in order: `store::digest`) and the calibration applied to them.
pub fn input_hash(
    content: &ContentDigest,
    calibration: Option<&crate::domain::Calibration>,
) -> String {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(b"chunks");
    hasher.update(content.hex());
    hasher.update(content.chunks().to_le_bytes());
    if let Some(c) = calibration {
        hasher.update(b"calibration");
        for v in c.offset_m_s2.iter().chain(&c.gain) {
            hasher.update(v.to_le_bytes());
        }
    }
    hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Decodes stored chunks (in order) into one block.
pub fn decode(chunks: &[StoredChunk]) -> Result<SampleBlock, SampleError> {
    Ok(codec::decode_window(
        chunks.iter().map(|c| c.payload.as_slice()),
        f64::NEG_INFINITY,
        f64::INFINITY,
    )?)
}

/// Serialises a block as a `.npy` file (NumPy format 1.0): a little-endian float64
/// array of shape (n, 4), columns t_s, x_m_s2, y_m_s2, z_m_s2.
pub fn to_npy(block: &SampleBlock) -> Vec<u8> {
    let n = block.len();
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({n}, 4), }}");
    // Magic (6) + version (2) + header length (2) + header, padded with spaces to a multiple of 64, ending in \n.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + n * 32);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for i in 0..n {
        for v in [
            block.t_s[i],
            block.x_m_s2[i],
            block.y_m_s2[i],
            block.z_m_s2[i],
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Serialises a block as CSV with a unit-suffixed header: `t_s,x_m_s2,y_m_s2,z_m_s2`;
/// an axis not `measured` is an empty field.
pub fn to_csv(block: &SampleBlock, measured: [bool; 3]) -> String {
    use std::fmt::Write;
    let mut out = String::with_capacity(16 + block.len() * 40);
    out.push_str("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    let axes = block.axes();
    for i in 0..block.len() {
        let _ = write!(out, "{}", block.t_s[i]);
        for (values, measured) in axes.iter().zip(measured) {
            out.push(',');
            if measured {
                let _ = write!(out, "{}", values[i]);
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_spools_go_and_live_ones_stay() {
        let dir = std::env::temp_dir().join(format!("vibrolab-spool-test-{}", std::process::id()));
        let live = ChunkSpool::create(&dir).unwrap();
        // No process has pid 4294967295 (Linux pids stay below 2^22).
        let dead = dir.join("upload-4294967295-0.chunks");
        std::fs::write(&dead, b"left by a killed server").unwrap();
        let other = dir.join("notes.txt");
        std::fs::write(&other, b"not a spool").unwrap();
        assert_eq!(remove_stale_spools(&dir), 1);
        assert!(!dead.exists() && other.exists() && live.path.exists());
        drop(live);
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "a dropped spool is removed"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn npy_header_is_aligned_and_data_follows() {
        let mut block = SampleBlock::default();
        block.push(0.0, [1.0, 2.0, 3.0]);
        block.push(0.5, [4.0, 5.0, 6.0]);
        let npy = to_npy(&block);
        let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
        assert_eq!(
            (10 + header_len) % 64,
            0,
            "NumPy requires 64-byte alignment of the data"
        );
        assert!(
            std::str::from_utf8(&npy[10..10 + header_len])
                .unwrap()
                .contains("'shape': (2, 4)")
        );
        let data = &npy[10 + header_len..];
        assert_eq!(data.len(), 2 * 4 * 8);
        assert_eq!(f64::from_le_bytes(data[32..40].try_into().unwrap()), 0.5);
        assert_eq!(f64::from_le_bytes(data[56..64].try_into().unwrap()), 6.0);
    }

    #[test]
    fn decimation_keeps_a_single_spike() {
        let mut block = SampleBlock::default();
        for i in 0..10_000 {
            let spike = if i == 7_777 { 150.0 } else { 0.0 };
            block.push(i as f64 * 1e-3, [spike, -spike, 9.81]);
        }
        let d = decimate(&block, 200).unwrap();
        assert!(d.len() <= 200);
        assert!(d.x_m_s2.contains(&150.0) && d.y_m_s2.contains(&-150.0));
    }

    #[test]
    fn csv_has_unit_suffixed_header() {
        let mut block = SampleBlock::default();
        block.push(0.0025, [0.5, -1.0, 9.81]);
        assert_eq!(
            to_csv(&block, [true; 3]),
            "t_s,x_m_s2,y_m_s2,z_m_s2\n0.0025,0.5,-1,9.81\n"
        );
    }
}
