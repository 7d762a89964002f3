//! A stored stream read chunk by chunk, for the analyses that stream
//! ([`analysis::replay`]): each pass reads the chunks the stream's identity covers
//! in pages from the database, decodes and calibrates them on a second thread a
//! few chunks ahead of the analysis, so an analysis of an 8-hour stream holds a
//! page of compressed chunks and a few decoded ones, not the stream.
//!
//! The passes over the times (to plan the segments) read no payload when every
//! chunk's time is uniform: its first time and sample period are columns of the
//! chunk's row (`uniform_dt_s`, migration 0006), read once for all the passes.
//! Otherwise (stamped chunks, or chunks stored before that column) the first pass
//! reads the chunks and keeps what the later ones need: each chunk's header `t0` and
//! `dt` when all are uniform, so the other passes over the times read nothing. The
//! first pass that reads the chunks keeps them, compressed, while they fit in
//! [`KEPT_BYTES`] (an hour of ADXL345 counts at 1 kHz does), so the database is read
//! once. SQLite reads a whole blob even for `substr(payload, 1, 48)`, so a prefix
//! costs as much as the chunk there; the prefixes are read only past the kept
//! budget, where PostgreSQL fetches the first TOAST slice alone.

use analysis::exposure::{CLIPPING_FRACTION, ClippingCount};
use analysis::replay::{Columns, Piece, Replay, UniformRun};

use crate::db::samples::StoredChunk;
use crate::db::{self, Db};
use crate::domain::Calibration;
use crate::store::codec::{self, UniformTime};

/// Chunks read from the database per query.
const PAGE_CHUNKS: i64 = 64;
/// Compressed chunks kept in memory between the passes of one analysis, bytes: a
/// stream this small (an hour of ADXL345 counts at 1 kHz is 12 MB) is read from the
/// database once, a longer one once by the passes over the times (whole, or its
/// headers alone) and once by the pass over the values.
const KEPT_BYTES: usize = 16 << 20;
/// Decoded samples handed from the decoding thread to the analysis at a time (at
/// least one chunk): one hand-over (a wake-up of the other thread) per batch, not
/// per chunk of a WebSocket stream's few hundred samples; about 1 MB decoded.
const BATCH_SAMPLES: usize = 1 << 15;
/// Batches the decoding thread reads ahead of the analysis.
const BATCHES_AHEAD: usize = 2;

/// The first `chunks` chunks of a stored stream, calibrated, as a [`Replay`]. It
/// blocks on the database: run it on the CPU pool, never on the async runtime.
pub struct StoredStream {
    db: Db,
    runtime: tokio::runtime::Handle,
    stream_id: i64,
    chunks: i64,
    samples: usize,
    calibration: Option<Calibration>,
    /// The axes the stream measured: the others read as zero whatever the calibration.
    measured: [bool; 3],
    clipping_range_m_s2: Option<f64>,
    clipping: Option<ClippingCount>,
    /// Every chunk, compressed, once the first pass that reads the chunks has read
    /// them all within [`KEPT_BYTES`].
    kept: Option<Vec<StoredChunk>>,
    /// Every chunk's time, once the chunks' columns or a pass over the times have
    /// found them all uniform.
    uniform: Option<Vec<UniformTime>>,
    /// Whether the chunks' time columns have been read.
    columns_read: bool,
    /// Whether a pass has read the chunks (the first one keeps them if they fit).
    read_once: bool,
    page_chunks: i64,
    kept_bytes: usize,
    /// Queries made to the database so far (pages and header pages).
    queries: std::sync::atomic::AtomicUsize,
    /// Where the passes over the values count the samples they read
    /// ([`crate::progress`]).
    progress: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
}

impl StoredStream {
    /// Chunks `0 .. chunks` of stream `stream_id` (`samples` in all, as far as the
    /// caller knows; the passes count them), with `calibration` applied, the
    /// clipping counted against `clipping_range_m_s2` on the values as stored.
    pub fn new(
        db: Db,
        runtime: tokio::runtime::Handle,
        stream_id: i64,
        chunks: i64,
        samples: usize,
        calibration: Option<Calibration>,
        clipping_range_m_s2: Option<f64>,
    ) -> Self {
        Self {
            db,
            runtime,
            stream_id,
            chunks,
            samples,
            calibration,
            measured: [true; 3],
            clipping_range_m_s2,
            clipping: None,
            kept: None,
            uniform: None,
            columns_read: false,
            read_once: false,
            page_chunks: PAGE_CHUNKS,
            kept_bytes: KEPT_BYTES,
            queries: Default::default(),
            progress: None,
        }
    }

    /// The same stream with only `measured` axes (x, y, z) read: the others are zero.
    pub fn with_measured_axes(mut self, measured: [bool; 3]) -> Self {
        self.measured = measured;
        self
    }

    /// The same stream, counting the samples its passes over the values read into
    /// `read` (an analysis's [`crate::progress::Tracker`]).
    pub fn with_progress(mut self, read: std::sync::Arc<std::sync::atomic::AtomicU64>) -> Self {
        self.progress = Some(read);
        self
    }

    /// The same stream read `page_chunks` chunks per query, keeping at most
    /// `kept_bytes` of compressed chunks between passes (the defaults are
    /// [`PAGE_CHUNKS`] and [`KEPT_BYTES`]; tests read long streams' way on short ones).
    pub fn with_limits(mut self, page_chunks: i64, kept_bytes: usize) -> Self {
        self.page_chunks = page_chunks.max(1);
        self.kept_bytes = kept_bytes;
        self
    }

    /// Queries made to the database so far.
    pub fn queries(&self) -> usize {
        self.queries.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Runs one query on the database, blocking this thread, and counts it; an error
    /// is the source's, naming `what` was read.
    fn query<T>(
        &self,
        what: impl FnOnce() -> String,
        query: impl std::future::Future<Output = Result<T, sqlx::Error>>,
    ) -> analysis::Result<T> {
        self.queries
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.runtime
            .block_on(query)
            .map_err(|e| analysis::Error::Source {
                reason: format!("{} of stream {}: {e}", what(), self.stream_id),
            })
    }

    fn read_page(&self, first: i64) -> analysis::Result<Vec<StoredChunk>> {
        let count = self.page_chunks.min(self.chunks - first);
        self.query(
            || format!("reading chunks {first}.."),
            db::samples::chunk_range(&self.db, self.stream_id, first, count),
        )
    }

    /// The times of the page of chunks from `first`, read from their headers, when
    /// every one of them has uniform time (`None`: read the page whole).
    fn uniform_page_times(&self, first: i64) -> analysis::Result<Option<Vec<UniformTime>>> {
        let count = self.page_chunks.min(self.chunks - first);
        let prefixes = self.query(
            || format!("reading chunk headers {first}.."),
            db::samples::chunk_prefixes(&self.db, self.stream_id, first, count),
        )?;
        if prefixes.is_empty() {
            return Ok(None);
        }
        let mut times = Vec::with_capacity(prefixes.len());
        for (_, sample_count, prefix) in &prefixes {
            match codec::uniform_time_of_prefix(prefix) {
                Some(time) if time.samples as i64 == *sample_count => times.push(time),
                _ => return Ok(None),
            }
        }
        Ok(Some(times))
    }

    /// Every chunk's time from the chunks' columns, when all are uniform (`None`: one
    /// is not, or was stored before the `uniform_dt_s` column existed).
    fn uniform_times_of_columns(&self) -> analysis::Result<Option<Vec<UniformTime>>> {
        let rows = self.query(
            || "reading the chunks' times".to_string(),
            db::samples::chunk_times(&self.db, self.stream_id, 0, self.chunks),
        )?;
        if rows.len() as i64 != self.chunks {
            return Ok(None);
        }
        let time = |&(_, samples, t0_s, dt_s): &(i64, i64, f64, Option<f64>)| {
            let time = UniformTime {
                t0_s,
                dt_s: dt_s?,
                samples: usize::try_from(samples).ok()?,
            };
            time.is_valid().then_some(time)
        };
        Ok(rows.iter().map(time).collect())
    }

    /// Takes every chunk's time from the chunks' columns, the first time it is asked.
    fn read_time_columns(&mut self) -> analysis::Result<()> {
        if !std::mem::replace(&mut self.columns_read, true) {
            self.uniform = self.uniform_times_of_columns()?;
        }
        Ok(())
    }

    /// Whether the chunks, compressed, fit in the bytes kept between passes.
    fn fits_kept_budget(&self) -> analysis::Result<bool> {
        if self.kept_bytes == 0 {
            return Ok(false);
        }
        let bytes = self.query(
            || "sizing the chunks".to_string(),
            db::samples::chunk_bytes(&self.db, self.stream_id, 0, self.chunks),
        )?;
        Ok(usize::try_from(bytes).is_ok_and(|bytes| bytes <= self.kept_bytes))
    }

    /// Decodes `chunk` (the times alone in a [`Columns::Times`] pass), counts its
    /// clipped samples and calibrates it.
    fn decode(
        &self,
        chunk: &StoredChunk,
        columns: Columns,
        clipped: &mut [usize; 3],
    ) -> analysis::Result<Decoded> {
        let source_error = |e: codec::CodecError| analysis::Error::Source {
            reason: format!("chunk {} of stream {}: {e}", chunk.seq, self.stream_id),
        };
        if columns == Columns::Times {
            let t_s = codec::decode_times(&chunk.payload).map_err(source_error)?;
            return Ok(Decoded::Times(t_s));
        }
        let mut block = codec::decode_chunk(&chunk.payload).map_err(source_error)?;
        if let Some(range) = self.clipping_range_m_s2 {
            let threshold = CLIPPING_FRACTION * range;
            for (count, axis) in clipped.iter_mut().zip(block.axes()) {
                *count += axis.iter().filter(|v| v.abs() >= threshold).count();
            }
        }
        if let Some(c) = &self.calibration {
            crate::calibration::apply(&mut block, c);
            crate::calibration::fill_unmeasured(&mut block, self.measured, 0.0);
        }
        Ok(Decoded::All(block))
    }

    /// Reads and decodes every chunk in order, sending them to `out` in batches;
    /// stops when `out` is closed. Returns the samples and the clipped samples per
    /// axis. A pass over the times keeps the chunks (within the budget) and their
    /// uniform times for the passes after it.
    fn produce(
        &mut self,
        columns: Columns,
        out: &std::sync::mpsc::SyncSender<analysis::Result<Vec<Decoded>>>,
    ) -> analysis::Result<(usize, [usize; 3])> {
        let mut clipped = [0usize; 3];
        let mut samples = 0usize;
        let mut batch = Batcher::new(out);
        if let Some(kept) = self.kept.take() {
            for chunk in &kept {
                samples += chunk.sample_count as usize;
                if !batch.push(self.decode(chunk, columns, &mut clipped)) {
                    break;
                }
            }
            self.kept = Some(kept);
            batch.flush();
            return Ok((samples, clipped));
        }
        let times_pass = columns == Columns::Times;
        // What the first pass that reads the chunks keeps: them, if they fit the
        // budget; a pass over the times, their uniform times.
        let first_read = !std::mem::replace(&mut self.read_once, true);
        let mut kept = (first_read && self.fits_kept_budget()?).then(Vec::new);
        let mut kept_bytes = 0usize;
        let mut uniform = times_pass.then(Vec::new);
        let mut first = 0;
        while first < self.chunks {
            // Past the budget, a pass over uniform times reads the chunks' headers alone.
            if times_pass
                && kept.is_none()
                && uniform.is_some()
                && let Some(times) = self.uniform_page_times(first)?
            {
                first += times.len() as i64;
                for time in &times {
                    samples += time.samples;
                    let mut t_s = Vec::new();
                    time.times_into(&mut t_s);
                    if !batch.push(Ok(Decoded::Times(t_s))) {
                        return Ok((samples, clipped));
                    }
                }
                uniform.as_mut().expect("checked").extend(times);
                continue;
            }
            let page = self.read_page(first)?;
            if page.is_empty() {
                return Err(analysis::Error::Source {
                    reason: format!(
                        "stream {} holds {first} chunks, {} expected",
                        self.stream_id, self.chunks
                    ),
                });
            }
            first += page.len() as i64;
            for chunk in &page {
                samples += chunk.sample_count as usize;
                if let Some(times) = &mut uniform {
                    match codec::uniform_time_of_prefix(&chunk.payload) {
                        Some(time) if time.samples as i64 == chunk.sample_count => times.push(time),
                        _ => uniform = None,
                    }
                }
                if !batch.push(self.decode(chunk, columns, &mut clipped)) {
                    return Ok((samples, clipped));
                }
            }
            if let Some(chunks) = &mut kept {
                // Sized before the pass; a stream that grew meanwhile is cut at its identity.
                kept_bytes += page.iter().map(|c| c.payload.len()).sum::<usize>();
                match kept_bytes <= self.kept_bytes {
                    true => chunks.extend(page),
                    false => kept = None,
                }
            }
        }
        batch.flush();
        self.kept = kept;
        if times_pass {
            self.uniform = uniform;
        }
        Ok((samples, clipped))
    }
}

/// Decoded chunks gathered into batches of about [`BATCH_SAMPLES`] for the analysis
/// thread.
struct Batcher<'a> {
    out: &'a std::sync::mpsc::SyncSender<analysis::Result<Vec<Decoded>>>,
    batch: Vec<Decoded>,
    samples: usize,
    open: bool,
}

impl<'a> Batcher<'a> {
    fn new(out: &'a std::sync::mpsc::SyncSender<analysis::Result<Vec<Decoded>>>) -> Self {
        Self {
            out,
            batch: Vec::new(),
            samples: 0,
            open: true,
        }
    }

    /// Adds a chunk (an error is sent at once); false once the analysis has stopped.
    fn push(&mut self, decoded: analysis::Result<Decoded>) -> bool {
        match decoded {
            Ok(decoded) => {
                self.samples += decoded.len();
                self.batch.push(decoded);
                if self.samples >= BATCH_SAMPLES {
                    self.flush();
                }
            }
            Err(e) => {
                self.flush();
                self.open = self.open && self.out.send(Err(e)).is_ok();
            }
        }
        self.open
    }

    /// Sends what is gathered.
    fn flush(&mut self) {
        if self.open && !self.batch.is_empty() {
            self.samples = 0;
            self.open = self.out.send(Ok(std::mem::take(&mut self.batch))).is_ok();
        }
    }
}

/// One decoded chunk.
enum Decoded {
    Times(Vec<f64>),
    All(crate::store::SampleBlock),
}

impl Decoded {
    /// Samples in the chunk.
    fn len(&self) -> usize {
        match self {
            Decoded::Times(t_s) => t_s.len(),
            Decoded::All(block) => block.len(),
        }
    }
}

impl Replay for StoredStream {
    fn len(&self) -> usize {
        self.samples
    }

    /// Every chunk's time from the chunks' columns when all are uniform: the planner
    /// then reads no time at all for a stream on one line.
    fn uniform_runs(&mut self) -> analysis::Result<Option<Vec<UniformRun>>> {
        self.read_time_columns()?;
        Ok(self.uniform.as_ref().map(|times| {
            times
                .iter()
                .map(|t| UniformRun {
                    t0_s: t.t0_s,
                    dt_s: t.dt_s,
                    samples: t.samples,
                })
                .collect()
        }))
    }

    fn replay(
        &mut self,
        columns: Columns,
        visit: &mut dyn FnMut(Piece<'_>) -> analysis::Result<()>,
    ) -> analysis::Result<()> {
        if columns == Columns::Times {
            self.read_time_columns()?;
        }
        if columns == Columns::Times
            && let Some(uniform) = &self.uniform
        {
            // The times of every chunk are known: nothing to read.
            let mut t_s = Vec::new();
            for time in uniform {
                time.times_into(&mut t_s);
                visit(Piece {
                    t_s: &t_s,
                    axes: [&[], &[], &[]],
                })?;
            }
            return Ok(());
        }
        // Chunks are read and decoded on a second thread while the analysis
        // consumes the previous ones.
        let progress = self.progress.clone().filter(|_| columns == Columns::All);
        let (tx, rx) = std::sync::mpsc::sync_channel(BATCHES_AHEAD);
        let (visited, produced) = std::thread::scope(|scope| {
            let producer = scope.spawn(|| {
                let result = self.produce(columns, &tx);
                drop(tx);
                result
            });
            let visited = rx.iter().try_for_each(|batch| {
                let batch = batch?;
                if let Some(read) = &progress {
                    let samples: usize = batch.iter().map(Decoded::len).sum();
                    read.fetch_add(samples as u64, std::sync::atomic::Ordering::Relaxed);
                }
                batch.iter().try_for_each(|decoded| match decoded {
                    Decoded::Times(t_s) => visit(Piece {
                        t_s,
                        axes: [&[], &[], &[]],
                    }),
                    Decoded::All(block) => visit(Piece {
                        t_s: &block.t_s,
                        axes: block.axes(),
                    }),
                })
            });
            // Stops the producer if the analysis stopped first.
            drop(rx);
            let produced = producer.join().unwrap_or_else(|_| {
                Err(analysis::Error::Source {
                    reason: "the chunk reader panicked".into(),
                })
            });
            (visited, produced)
        });
        visited?;
        let (samples, clipped) = produced?;
        self.samples = samples;
        if columns == Columns::All {
            self.clipping = self.clipping_range_m_s2.map(|range_m_s2| ClippingCount {
                range_m_s2,
                samples: clipped,
            });
        }
        Ok(())
    }

    fn clipping(&self) -> Option<ClippingCount> {
        self.clipping
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyses::{ExposureChoices, Measurement, exposure, exposure_replay};
    use crate::store::SampleBlock;
    use analysis::exposure::ExposureKind;

    /// A 400 Hz capture of 60 000 samples (15 chunks), with two stalls when
    /// `stalled` (stored streams never go back in time: a reset is stored as a pause).
    fn capture(stalled: bool) -> SampleBlock {
        let mut block = SampleBlock::with_capacity(60_000);
        for i in 0..60_000 {
            let t = match i {
                _ if !stalled => i as f64 / 400.0,
                0..20_000 => i as f64 / 400.0,
                20_000..40_000 => 53.0 + i as f64 / 400.0,
                _ => 200.0 + i as f64 / 400.0,
            };
            let s = (std::f64::consts::TAU * 31.5 * t).sin();
            let q = |v: f64| (v / 0.01).round() * 0.01;
            block.push(t, [q(3.0 * s), q(-s), q(9.81 + 0.5 * s)]);
        }
        block
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_stream_read_page_by_page_from_the_database_is_the_whole_stream() {
        let dir = std::env::temp_dir().join(format!("vibrolab_stored_{}", std::process::id()));
        let db = Db::open_sqlite_in(&dir).await.unwrap();
        db::users::create(&db, "admin", "not-a-hash", crate::domain::Role::Admin)
            .await
            .unwrap();
        crate::demo::load(&db).await.unwrap();
        let Db::Sqlite(pool) = &db else {
            unreachable!()
        };
        let session: i64 = sqlx::query_scalar("select id from sessions order by id limit 1")
            .fetch_one(pool)
            .await
            .unwrap();
        let fields = db::streams::StreamFields {
            placement: "hand".into(),
            label: String::new(),
            sensor_id: None,
            sample_rate_hz: 400.0,
            axis_orientation: String::new(),
            calibration: None,
            kind: db::streams::StreamKind::Samples,
        };
        let stream = db::streams::create(&db, session, &fields).await.unwrap();
        let block = capture(true);
        crate::samples::append(&db, stream.id, &block, 0.01)
            .await
            .unwrap();
        let fields = db::streams::StreamFields {
            placement: "wrist".into(),
            label: String::new(),
            ..fields
        };
        let clean = db::streams::create(&db, session, &fields).await.unwrap();
        crate::samples::append(&db, clean.id, &capture(false), 0.01)
            .await
            .unwrap();
        let (clean_content, _) = db::streams::content(&db, clean.id).await.unwrap();
        let (content, _) = db::streams::content(&db, stream.id).await.unwrap();
        assert!(content.chunks() >= 10, "{} chunks", content.chunks());
        // The whole stream as the store gives it back (times within 0.5 µs of the input).
        let block = crate::samples::read_raw(&db, stream.id, None, None)
            .await
            .unwrap();

        let runtime = tokio::runtime::Handle::current();
        let pool = pool.clone();
        let (whole, kept, reread) = tokio::task::spawn_blocking(move || {
            let choices = ExposureChoices::default();
            let kind = ExposureKind::HandArm;
            let stored_stream = |id, chunks| {
                StoredStream::new(db.clone(), runtime.clone(), id, chunks, 60_000, None, None)
            };
            let stored = || stored_stream(stream.id, content.chunks());
            let m = Measurement::new(block, None, Some(400.0), None).unwrap();
            let whole = exposure(&m, kind, 8.0, choices).unwrap();
            let board = std::sync::Arc::new(crate::progress::ProgressBoard::default());
            let tracker = board.start(stream.id, "exposure", 60_000);
            let mut kept = stored().with_progress(tracker.counter());
            let from_kept = exposure_replay(&mut kept, 400.0, kind, 8.0, choices).unwrap();
            // Its one pass over the values counted every sample it read.
            let progress = board.of_stream(stream.id);
            assert_eq!(progress[0].samples_read, 60_000);
            assert_eq!(progress[0].fraction, 1.0);
            drop(tracker);
            assert!(board.of_stream(stream.id).is_empty());
            let pages = (content.chunks() as usize).div_ceil(PAGE_CHUNKS as usize);
            assert_eq!(
                kept.queries(),
                2 + pages,
                "a small stream whose times are not all uniform: its chunks' time columns, \
                 its size, then the chunks read from the database once"
            );
            let mut paged = stored().with_limits(3, 0);
            let from_pages = exposure_replay(&mut paged, 400.0, kind, 8.0, choices).unwrap();
            assert!(paged.kept.is_none() && paged.uniform.is_none());
            // Uniform times: the passes over them read the chunks' time columns once and
            // no payload; the values are read once.
            let chunks = clean_content.chunks();
            let mut kept_clean = stored_stream(clean.id, chunks);
            let from_kept_clean =
                exposure_replay(&mut kept_clean, 400.0, kind, 8.0, choices).unwrap();
            assert_eq!(
                kept_clean.queries(),
                2 + (chunks as usize).div_ceil(PAGE_CHUNKS as usize),
                "its time columns, its size, its chunks once"
            );
            let mut columns = stored_stream(clean.id, chunks).with_limits(3, 0);
            let from_columns = exposure_replay(&mut columns, 400.0, kind, 8.0, choices).unwrap();
            assert!(columns.kept.is_none() && columns.uniform.is_some());
            assert_eq!(columns.queries(), 1 + (chunks as usize).div_ceil(3));
            assert_eq!(
                serde_json::to_value(&from_kept_clean).unwrap(),
                serde_json::to_value(&from_columns).unwrap()
            );
            // Chunks stored before the time columns existed: past the budget the times
            // come from the headers (read once), within it from the chunks kept.
            runtime
                .block_on(
                    sqlx::query(
                        "update sample_chunks set uniform_dt_s = null where stream_id = $1",
                    )
                    .bind(clean.id)
                    .execute(&pool),
                )
                .unwrap();
            let mut headers = stored_stream(clean.id, chunks).with_limits(3, 0);
            let from_headers = exposure_replay(&mut headers, 400.0, kind, 8.0, choices).unwrap();
            assert!(headers.kept.is_none() && headers.uniform.is_some());
            assert_eq!(headers.queries(), 1 + 2 * (chunks as usize).div_ceil(3));
            let mut sized = stored_stream(clean.id, chunks).with_limits(3, 1000);
            let from_sized = exposure_replay(&mut sized, 400.0, kind, 8.0, choices).unwrap();
            assert!(sized.kept.is_none() && sized.uniform.is_some());
            assert_eq!(sized.queries(), 2 + 2 * (chunks as usize).div_ceil(3));
            assert_eq!(
                serde_json::to_value(&from_headers).unwrap(),
                serde_json::to_value(&from_sized).unwrap()
            );
            // The time columns put every chunk on one line: planned from the chunks'
            // sums, without the passes over 60 000 stamps that the headers' way makes;
            // the same plan and figures, to the rounding of the passes' sums.
            let (a, b) = (&from_columns, &from_headers);
            assert_eq!(a.samples, b.samples);
            assert_eq!(a.segments.len(), 1);
            assert_eq!(b.segments.len(), 1);
            let (sa, sb) = (&a.segments[0], &b.segments[0]);
            assert!((sa.sample_rate_hz / sb.sample_rate_hz - 1.0).abs() < 1e-12);
            assert_eq!(
                (sa.samples, sa.filled, sa.duplicates),
                (sb.samples, sb.filled, sb.duplicates)
            );
            for (x, y) in a.axes.iter().zip(b.axes.iter()) {
                assert!((x.weighted_rms_m_s2 / y.weighted_rms_m_s2 - 1.0).abs() < 1e-12);
                assert!((x.vdv_m_s1_75 / y.vdv_m_s1_75 - 1.0).abs() < 1e-12);
            }
            (whole, from_kept, from_pages)
        })
        .await
        .unwrap();
        assert_eq!(whole.segments.len(), 3, "{:?}", whole.segments);
        for doc in [&kept, &reread] {
            assert_eq!(doc.samples, whole.samples);
            assert_eq!(
                serde_json::to_value(&doc.segments).unwrap(),
                serde_json::to_value(&whole.segments).unwrap()
            );
            for (a, b) in doc.axes.iter().zip(whole.axes.iter()) {
                assert!((a.weighted_rms_m_s2 / b.weighted_rms_m_s2 - 1.0).abs() < 1e-12);
                assert!((a.vdv_m_s1_75 / b.vdv_m_s1_75 - 1.0).abs() < 1e-12);
            }
        }
        // The same chunks read per page and from memory: the same bits.
        assert_eq!(
            serde_json::to_value(&kept).unwrap(),
            serde_json::to_value(&reread).unwrap()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
