//! An uploaded capture, parsed and encoded while it arrives.
//!
//! The body is cut into batches of [`BATCH_BYTES`]; each batch is parsed on the CPU
//! pool while the next one is read off the connection, and the samples timed from it
//! ([`Parser::take_timed`]) are encoded into chunks and written to a [`ChunkSpool`]
//! file by a second CPU task while the parser goes on with the next batch. The server
//! holds a few batches of text and their samples, whatever the capture's length. Nothing is stored before the whole capture
//! has been parsed; the caller then stores the spool in one transaction
//! ([`crate::samples::append_spooled`]): all of it, or none.
//!
//! Captures timed by their arrival times (Serial Monitor prefixes without a device
//! clock) have their rate fitted over the whole capture: their samples wait in the
//! parser until [`CaptureUpload::finish`], as a whole-file parse holds them.

use tokio::task::JoinHandle;

use super::parse::{ParsedCapture, Parser, WarningCode};
use crate::error::{ApiError, ApiResult};
use crate::samples::{ChunkSpool, SAMPLES_PER_CHUNK, SampleError};
use crate::state::AppState;
use crate::store::SampleBlock;

/// Bytes of the body parsed at a time.
pub const BATCH_BYTES: usize = 4 << 20;

/// A capture being uploaded: feed its bytes, then [`CaptureUpload::finish`].
///
/// Two stages run on the CPU pool at once: the parser on batch k while the samples
/// timed from batch k − 1 are encoded and written to the spool. Each stage holds one
/// task in flight, so order is kept and memory stays bounded.
pub struct CaptureUpload {
    state: AppState,
    parse: Stage<Parsed>,
    encode: Stage<Kept>,
    batch: Vec<u8>,
}

/// What the parse stage hands back: the parser, the samples it timed, and the batch
/// buffer it read (emptied, for the next batch: fresh pages for every 4 MiB of an
/// upload cost more than the copy into them).
struct Parsed {
    parser: Parser,
    timed: Option<SampleBlockAt>,
    spare: Vec<u8>,
}

/// Timed samples on their value grid, on their way to the spool.
struct SampleBlockAt {
    block: SampleBlock,
    quantum_m_s2: f64,
}

/// What a stage owns: idle with it, or lent to the task in flight.
enum Stage<T> {
    Idle(T),
    Busy(JoinHandle<ApiResult<T>>),
    Lost,
}

impl<T> Stage<T> {
    /// What the stage owns, once its task (if any) is done.
    async fn settle(&mut self) -> ApiResult<T> {
        match std::mem::replace(self, Self::Lost) {
            Self::Idle(value) => Ok(value),
            Self::Busy(handle) => handle.await.map_err(ApiError::internal)?,
            Self::Lost => Err(ApiError::internal("upload: a stage failed before")),
        }
    }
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
            parse: Stage::Idle(Parsed {
                parser,
                timed: None,
                spare: Vec::with_capacity(BATCH_BYTES),
            }),
            encode: Stage::Idle(Kept { spool, error: None }),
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

    /// Sends the batch to the parser once it is done with the previous one, and the
    /// samples that one timed to the encoder once it is done with its own.
    async fn dispatch(&mut self) -> ApiResult<()> {
        let Parsed {
            mut parser,
            timed,
            spare,
        } = self.parse.settle().await?;
        self.encode_next(timed).await?;
        let mut batch = std::mem::replace(&mut self.batch, spare);
        let state = self.state.clone();
        self.parse = Stage::Busy(tokio::spawn(async move {
            state
                .run_cpu(move || {
                    // The rows of a settled CSV on every core (the encoder's task
                    // interleaves with them).
                    let threads = std::thread::available_parallelism().map_or(1, usize::from);
                    parser.feed_in_parallel(&batch, threads);
                    let timed = parser.take_timed(SAMPLES_PER_CHUNK).map(|t| SampleBlockAt {
                        block: SampleBlock::from(t.samples),
                        quantum_m_s2: t.quantum_m_s2,
                    });
                    batch.clear();
                    Parsed {
                        parser,
                        timed,
                        spare: batch,
                    }
                })
                .await
                .map_err(ApiError::from)
        }));
        Ok(())
    }

    /// Hands `timed` (if any) to the encoder, once it is done with the previous samples.
    async fn encode_next(&mut self, timed: Option<SampleBlockAt>) -> ApiResult<()> {
        let Some(timed) = timed else {
            return Ok(());
        };
        let mut kept = self.encode.settle().await?;
        let state = self.state.clone();
        self.encode = Stage::Busy(tokio::spawn(async move {
            state
                .run_cpu(move || {
                    kept.push(&timed.block, timed.quantum_m_s2);
                    kept
                })
                .await
                .map_err(ApiError::from)
        }));
        Ok(())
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
        let Parsed { parser, timed, .. } = self.parse.settle().await?;
        self.encode_next(timed).await?;
        let kept = self.encode.settle().await?;
        self.state
            .run_cpu(move || kept.finish(parser))
            .await?
            .map_err(ApiError::from)
    }
}

impl Kept {
    /// Ends the capture: its last samples join the spool, which is closed.
    fn finish(mut self, parser: Parser) -> Result<ParsedUpload, SampleError> {
        let mut capture = parser.finish();
        let rest = SampleBlock::from(std::mem::take(&mut capture.samples));
        let timed = rest.t_s.len() == rest.x_m_s2.len()
            && !capture
                .warnings
                .iter()
                .any(|w| w.code == WarningCode::TimeBaseChanged);
        if timed && !rest.is_empty() {
            self.push(&rest, capture.quantum_m_s2);
        }
        if let Some(e) = self.error {
            return Err(e);
        }
        let mut spool = self.spool;
        if let Some(spool) = &mut spool {
            spool.finish()?;
        }
        Ok(ParsedUpload {
            capture,
            spool,
            timed,
        })
    }

    fn push(&mut self, block: &SampleBlock, quantum_m_s2: f64) {
        if let (Some(spool), None) = (&mut self.spool, &self.error)
            && let Err(e) = spool.push(block, quantum_m_s2)
        {
            self.error = Some(e);
        }
    }
}
