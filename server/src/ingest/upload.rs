//! An uploaded capture, parsed and encoded while it arrives.
//!
//! The body is cut into batches of [`BATCH_BYTES`]; each batch is parsed on the CPU
//! pool while the next one is read off the connection. Samples are timed as they are
//! parsed ([`Parser::take_timed`]) and encoded into chunks written to a
//! [`ChunkSpool`] file, so the server holds two batches of text and one chunk of
//! samples, whatever the capture's length. Nothing is stored before the whole capture
//! has been parsed; the caller then stores the spool in one transaction
//! ([`crate::samples::append_spooled`]): all of it, or none.
//!
//! Captures timed by their arrival times (Serial Monitor prefixes without a device
//! clock) have their rate fitted over the whole capture: their samples wait in the
//! parser until [`CaptureUpload::finish`], as a whole-file parse holds them.

use tokio::task::JoinHandle;

use super::parse::{ParsedCapture, Parser, WarningCode};
use crate::http::error::{ApiError, ApiResult};
use crate::samples::{ChunkSpool, SAMPLES_PER_CHUNK, SampleError};
use crate::state::AppState;
use crate::store::SampleBlock;

/// Bytes of the body parsed at a time.
pub const BATCH_BYTES: usize = 1 << 20;

/// A capture being uploaded: feed its bytes, then [`CaptureUpload::finish`].
pub struct CaptureUpload {
    state: AppState,
    work: Option<Work>,
    in_flight: Option<JoinHandle<ApiResult<Work>>>,
    batch: Vec<u8>,
}

/// The parser and the spool, moved to the CPU pool for each batch.
struct Work {
    parser: Parser,
    kept: Kept,
}

/// The samples kept so far: the spool, and the first error writing it.
struct Kept {
    spool: Option<ChunkSpool>,
    error: Option<SampleError>,
}

/// A parsed upload: the summary, and the spool of its samples (when they were kept).
pub struct ParsedUpload {
    /// Counts, rate, segments, rejected lines and warnings of the whole capture;
    /// its `samples` are empty (they are in the spool).
    pub capture: ParsedCapture,
    /// Every accepted sample, encoded; `None` for a dry run.
    pub spool: Option<ChunkSpool>,
    /// False when the samples have no time base (nothing can be stored).
    pub timed: bool,
}

impl CaptureUpload {
    /// An upload parsed by `parser`; with `keep` its samples are encoded into a spool
    /// file in `spool_dir`, else (a dry run) only counted.
    ///
    /// # Errors
    /// 500 when the spool file cannot be created.
    pub fn new(
        state: AppState,
        parser: Parser,
        keep: bool,
        spool_dir: &std::path::Path,
    ) -> ApiResult<Self> {
        let spool = match keep {
            true => Some(ChunkSpool::create(spool_dir).map_err(ApiError::internal)?),
            false => None,
        };
        Ok(Self {
            state,
            work: Some(Work {
                parser,
                kept: Kept { spool, error: None },
            }),
            in_flight: None,
            batch: Vec::with_capacity(BATCH_BYTES),
        })
    }

    /// Takes the next bytes of the body (any size; lines may span calls).
    ///
    /// # Errors
    /// 500 when the CPU pool fails.
    pub async fn feed(&mut self, bytes: &[u8]) -> ApiResult<()> {
        self.batch.extend_from_slice(bytes);
        if self.batch.len() >= BATCH_BYTES {
            self.dispatch().await?;
        }
        Ok(())
    }

    /// Sends the batch to the CPU pool once the previous one is parsed.
    async fn dispatch(&mut self) -> ApiResult<()> {
        let work = self.settle().await?;
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_BYTES));
        let state = self.state.clone();
        self.in_flight = Some(tokio::spawn(async move {
            state.run_cpu(move || work.parse(&batch)).await
        }));
        Ok(())
    }

    /// The parser and spool, once the batch in flight (if any) is parsed.
    async fn settle(&mut self) -> ApiResult<Work> {
        match self.in_flight.take() {
            Some(handle) => handle.await.map_err(ApiError::internal)?,
            None => self
                .work
                .take()
                .ok_or_else(|| ApiError::internal("upload: parser lost")),
        }
    }

    /// Parses the rest, ends the capture and encodes its last samples.
    ///
    /// # Errors
    /// 422 when the codec refuses the samples (naming the column), 500 when the spool
    /// or the CPU pool fails.
    pub async fn finish(mut self) -> ApiResult<ParsedUpload> {
        if !self.batch.is_empty() {
            self.dispatch().await?;
        }
        let work = self.settle().await?;
        self.state
            .run_cpu(move || work.finish())
            .await?
            .map_err(crate::http::samples::sample_error)
    }
}

impl Work {
    fn parse(mut self, batch: &[u8]) -> Self {
        self.parser.feed(batch);
        if let Some(timed) = self.parser.take_timed(SAMPLES_PER_CHUNK) {
            self.kept
                .push(&SampleBlock::from(timed.samples), timed.quantum_m_s2);
        }
        self
    }

    fn finish(self) -> Result<ParsedUpload, SampleError> {
        let Work { parser, mut kept } = self;
        let mut capture = parser.finish();
        let rest = SampleBlock::from(std::mem::take(&mut capture.samples));
        let timed = rest.t_s.len() == rest.x_m_s2.len()
            && !capture
                .warnings
                .iter()
                .any(|w| w.code == WarningCode::TimeBaseChanged);
        if timed && !rest.is_empty() {
            kept.push(&rest, capture.quantum_m_s2);
        }
        if let Some(e) = kept.error {
            return Err(e);
        }
        let mut spool = kept.spool;
        if let Some(spool) = &mut spool {
            spool.finish()?;
        }
        Ok(ParsedUpload {
            capture,
            spool,
            timed,
        })
    }
}

impl Kept {
    fn push(&mut self, block: &SampleBlock, quantum_m_s2: f64) {
        if let (Some(spool), None) = (&mut self.spool, &self.error)
            && let Err(e) = spool.push(block, quantum_m_s2)
        {
            self.error = Some(e);
        }
    }
}
