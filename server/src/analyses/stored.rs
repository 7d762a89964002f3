//! A stored stream read chunk by chunk, for the analyses that stream
//! ([`analysis::replay`]): each pass reads the chunks the stream's identity covers
//! in pages from the database (only their headers when a pass needs the times and
//! those are uniform), decodes and calibrates them on a second thread a few chunks
//! ahead of the analysis, so an analysis of an 8-hour stream holds a page of
//! compressed chunks and a few decoded ones, not the stream.

use analysis::exposure::{CLIPPING_FRACTION, ClippingCount};
use analysis::replay::{Columns, Piece, Replay};

use crate::db::samples::StoredChunk;
use crate::db::{self, Db};
use crate::domain::Calibration;
use crate::store::codec;

/// Chunks read from the database per query.
const PAGE_CHUNKS: i64 = 64;
/// Compressed chunks kept in memory between the passes of one analysis, bytes: a
/// stream whose times are not uniform (read whole by the passes over the times)
/// and this small is read from the database once, a longer one once per pass.
const KEPT_BYTES: usize = 32 << 20;

/// The first `chunks` chunks of a stored stream, calibrated, as a [`Replay`]. It
/// blocks on the database: run it on the CPU pool, never on the async runtime.
pub struct StoredStream {
    db: Db,
    runtime: tokio::runtime::Handle,
    stream_id: i64,
    chunks: i64,
    samples: usize,
    calibration: Option<Calibration>,
    clipping_range_m_s2: Option<f64>,
    clipping: Option<ClippingCount>,
    /// The compressed chunks, while they fit in [`KEPT_BYTES`]; `None` once they
    /// did not (then every pass reads them again).
    kept: Option<Vec<StoredChunk>>,
    kept_complete: bool,
    page_chunks: i64,
    kept_bytes: usize,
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
            clipping_range_m_s2,
            clipping: None,
            kept: Some(Vec::new()),
            kept_complete: false,
            page_chunks: PAGE_CHUNKS,
            kept_bytes: KEPT_BYTES,
        }
    }

    /// The same stream read `page_chunks` chunks per query, keeping at most
    /// `kept_bytes` of compressed chunks between passes (the defaults are
    /// [`PAGE_CHUNKS`] and [`KEPT_BYTES`]; tests read long streams' way on short ones).
    pub fn with_limits(mut self, page_chunks: i64, kept_bytes: usize) -> Self {
        self.page_chunks = page_chunks.max(1);
        self.kept_bytes = kept_bytes;
        self
    }

    fn read_page(&self, first: i64) -> analysis::Result<Vec<StoredChunk>> {
        let count = self.page_chunks.min(self.chunks - first);
        self.runtime
            .block_on(db::samples::chunk_range(
                &self.db,
                self.stream_id,
                first,
                count,
            ))
            .map_err(|e| analysis::Error::Source {
                reason: format!("reading chunks {first}.. of stream {}: {e}", self.stream_id),
            })
    }

    /// The times of the page of chunks from `first`, read from their headers, when
    /// every one of them has uniform time (`None`: read the page whole).
    fn uniform_page_times(&self, first: i64) -> analysis::Result<Option<Vec<Vec<f64>>>> {
        let count = self.page_chunks.min(self.chunks - first);
        let prefixes = self
            .runtime
            .block_on(db::samples::chunk_prefixes(
                &self.db,
                self.stream_id,
                first,
                count,
            ))
            .map_err(|e| analysis::Error::Source {
                reason: format!(
                    "reading chunk headers {first}.. of stream {}: {e}",
                    self.stream_id
                ),
            })?;
        if prefixes.is_empty() {
            return Ok(None);
        }
        let mut times = Vec::with_capacity(prefixes.len());
        for (_, sample_count, prefix) in &prefixes {
            match codec::uniform_times_of_prefix(prefix) {
                Some(t_s) if t_s.len() as i64 == *sample_count => times.push(t_s),
                _ => return Ok(None),
            }
        }
        Ok(Some(times))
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
        }
        Ok(Decoded::All(block))
    }

    /// Reads and decodes every chunk in order, sending each to `out`; stops when
    /// `out` is closed. Returns the samples and the clipped samples per axis.
    fn produce(
        &mut self,
        columns: Columns,
        out: &std::sync::mpsc::SyncSender<analysis::Result<Decoded>>,
    ) -> analysis::Result<(usize, [usize; 3])> {
        let mut clipped = [0usize; 3];
        let mut samples = 0usize;
        let send = |decoded: analysis::Result<Decoded>| out.send(decoded).is_ok();
        if self.kept_complete {
            let kept = self.kept.take().unwrap_or_default();
            for chunk in &kept {
                samples += chunk.sample_count as usize;
                if !send(self.decode(chunk, columns, &mut clipped)) {
                    break;
                }
            }
            self.kept = Some(kept);
            return Ok((samples, clipped));
        }
        let mut first = 0;
        let mut kept_bytes = 0usize;
        // Only a pass that read every page whole can have kept them all.
        let mut read_whole = true;
        while first < self.chunks {
            if columns == Columns::Times {
                // Uniform times are in the chunks' headers: read those alone.
                if let Some(times) = self.uniform_page_times(first)? {
                    read_whole = false;
                    first += times.len() as i64;
                    for t_s in times {
                        samples += t_s.len();
                        if !send(Ok(Decoded::Times(t_s))) {
                            return Ok((samples, clipped));
                        }
                    }
                    continue;
                }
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
                if !send(self.decode(chunk, columns, &mut clipped)) {
                    return Ok((samples, clipped));
                }
            }
            // Kept for the next passes only when a pass over the times had to read
            // the chunks whole (their times are not uniform): an analysis's pass
            // over the values is its last.
            if let Some(kept) = &mut self.kept
                && columns == Columns::Times
            {
                kept_bytes += page.iter().map(|c| c.payload.len()).sum::<usize>();
                if kept_bytes <= self.kept_bytes {
                    kept.extend(page);
                } else {
                    self.kept = None;
                }
            }
        }
        self.kept_complete = read_whole && columns == Columns::Times && self.kept.is_some();
        if !self.kept_complete {
            self.kept = Some(Vec::new());
        }
        Ok((samples, clipped))
    }
}

/// One decoded chunk.
enum Decoded {
    Times(Vec<f64>),
    All(crate::store::SampleBlock),
}

/// Decoded chunks a pass reads ahead of the analysis (on a thread of its own).
const DECODED_AHEAD: usize = 4;

impl Replay for StoredStream {
    fn len(&self) -> usize {
        self.samples
    }

    fn replay(
        &mut self,
        columns: Columns,
        visit: &mut dyn FnMut(Piece<'_>) -> analysis::Result<()>,
    ) -> analysis::Result<()> {
        // Chunks are read and decoded on a second thread while the analysis
        // consumes the previous ones.
        let (tx, rx) = std::sync::mpsc::sync_channel(DECODED_AHEAD);
        let (visited, produced) = std::thread::scope(|scope| {
            let producer = scope.spawn(|| {
                let result = self.produce(columns, &tx);
                drop(tx);
                result
            });
            let visited = rx.iter().try_for_each(|decoded| match decoded? {
                Decoded::Times(t_s) => visit(Piece {
                    t_s: &t_s,
                    axes: [&[], &[], &[]],
                }),
                Decoded::All(block) => visit(Piece {
                    t_s: &block.t_s,
                    axes: block.axes(),
                }),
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

    /// A 400 Hz capture of 60 000 samples (15 chunks) with two stalls (stored
    /// streams never go back in time: a reset is stored as a pause).
    fn damaged() -> SampleBlock {
        let mut block = SampleBlock::with_capacity(60_000);
        for i in 0..60_000 {
            let t = match i {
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
            placement: "handle".into(),
            sensor_id: None,
            sample_rate_hz: 400.0,
            axis_orientation: String::new(),
            calibration: None,
        };
        let stream = db::streams::create(&db, session, &fields).await.unwrap();
        let block = damaged();
        crate::samples::append(&db, stream.id, &block, 0.01)
            .await
            .unwrap();
        let (content, _) = db::streams::content(&db, stream.id).await.unwrap();
        assert!(content.chunks() >= 10, "{} chunks", content.chunks());
        // The whole stream as the store gives it back (times within 0.5 µs of the input).
        let block = crate::samples::read_raw(&db, stream.id, None, None)
            .await
            .unwrap();

        let runtime = tokio::runtime::Handle::current();
        let (whole, kept, reread) = tokio::task::spawn_blocking(move || {
            let choices = ExposureChoices::default();
            let kind = ExposureKind::HandArm;
            let stored = || {
                StoredStream::new(
                    db.clone(),
                    runtime.clone(),
                    stream.id,
                    content.chunks(),
                    60_000,
                    None,
                    None,
                )
            };
            let m = Measurement::new(block, None, Some(400.0), None).unwrap();
            let whole = exposure(&m, kind, 8.0, choices).unwrap();
            let mut kept = stored();
            let from_kept = exposure_replay(&mut kept, 400.0, kind, 8.0, choices).unwrap();
            assert!(
                kept.kept_complete,
                "a small stream is read from the database once"
            );
            let mut paged = stored().with_limits(3, 0);
            let from_pages = exposure_replay(&mut paged, 400.0, kind, 8.0, choices).unwrap();
            assert!(!paged.kept_complete);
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
