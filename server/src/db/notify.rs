//! The database layer's contract with the live view: the notice a committed ingest
//! batch sends, in the same transaction, to every replica listening on
//! [`NOTIFY_CHANNEL`] (PostgreSQL `NOTIFY`). `db::samples` sends it; `live` listens.

use serde::{Deserialize, Serialize};

/// The PostgreSQL notification channel of committed ingest batches.
pub const NOTIFY_CHANNEL: &str = "vibrolab_live";

/// What a committed ingest batch tells the other replicas (well under the 8000-byte
/// NOTIFY limit): where to read it, not the samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BatchNotice {
    /// `LiveHub::origin` of the process that committed it.
    pub origin: u64,
    /// The stream.
    pub stream_id: i64,
    /// The ingest batch's sequence number.
    pub seq: i64,
    /// Sequence number of its first stored chunk.
    pub first_chunk: i64,
    /// Chunks it was stored in (consecutive from `first_chunk`).
    pub chunks: i64,
}
