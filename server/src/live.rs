//! Live fan-out of ingested batches to browsers: each stream has a bounded
//! broadcast channel; ingest publishes after commit and never waits for viewers; a
//! viewer that falls behind skips frames (told how many) instead of slowing ingest.
//!
//! Between replicas on one PostgreSQL database, each committed ingest batch also
//! sends a small [`BatchNotice`] with `pg_notify` inside its own transaction (so it
//! is delivered only on commit, in commit order). Every process runs one
//! [`listen`] task that, for a notice from another process and a stream with local
//! viewers, reads the batch's committed chunks and publishes them to its own hub.
//! A process publishes its own batches directly (no database round trip on the
//! ingest path, and local viewers keep working while the listener reconnects), so
//! the listener skips notices carrying its own [`LiveHub::origin`]. SQLite is one
//! process: the hub alone.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::broadcast;

use crate::db::Db;
pub use crate::db::notify::{BatchNotice, NOTIFY_CHANNEL};
use crate::store::SampleBlock;

/// Frames a viewer may fall behind before it skips.
pub const VIEWER_BUFFER: usize = 64;
/// Points per frame sent to viewers (min/max decimated).
pub const POINTS_PER_FRAME: usize = 240;

/// One committed batch, decimated for display, as JSON text.
pub type LiveFrame = Arc<str>;

/// The per-stream channels of this process.
#[derive(Debug)]
pub struct LiveHub {
    channels: Mutex<HashMap<i64, broadcast::Sender<LiveFrame>>>,
    origin: u64,
}

impl Default for LiveHub {
    fn default() -> Self {
        Self {
            channels: Mutex::default(),
            origin: rand::random(),
        }
    }
}

impl LiveHub {
    /// A random id of this hub (one per server process), sent with its batch notices.
    pub fn origin(&self) -> u64 {
        self.origin
    }

    /// Subscribes to a stream's committed batches.
    pub fn subscribe(&self, stream_id: i64) -> broadcast::Receiver<LiveFrame> {
        let mut channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        channels
            .entry(stream_id)
            .or_insert_with(|| broadcast::channel(VIEWER_BUFFER).0)
            .subscribe()
    }

    /// Whether anyone in this process watches the stream.
    pub fn has_viewers(&self, stream_id: i64) -> bool {
        let channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
        channels
            .get(&stream_id)
            .is_some_and(|s| s.receiver_count() > 0)
    }

    /// Publishes a committed batch to the stream's viewers, if any (never blocks).
    pub fn publish(&self, stream_id: i64, seq: i64, block: &SampleBlock) {
        let sender = {
            let mut channels = self.channels.lock().unwrap_or_else(|p| p.into_inner());
            match channels.get(&stream_id) {
                Some(s) if s.receiver_count() > 0 => s.clone(),
                Some(_) => {
                    channels.remove(&stream_id);
                    return;
                }
                None => return,
            }
        };
        let shown =
            crate::samples::decimate(block, POINTS_PER_FRAME).unwrap_or_else(|_| block.clone());
        let frame = serde_json::json!({
            "type": "samples", "stream_id": stream_id, "seq": seq, "samples": block.len(),
            "t_s": shown.t_s, "x_m_s2": shown.x_m_s2, "y_m_s2": shown.y_m_s2, "z_m_s2": shown.z_m_s2,
        });
        let _ = sender.send(Arc::from(frame.to_string()));
    }

    /// Publishes the batch a notice from another process points to, read from the
    /// database (calibrated like every read), when this process has viewers for it.
    async fn deliver(&self, db: &Db, payload: &str) {
        let notice: BatchNotice = match serde_json::from_str(payload) {
            Ok(n) => n,
            Err(e) => {
                tracing::warn!(error = %e, payload, "live fan-out: ignoring a malformed notice");
                return;
            }
        };
        if notice.origin == self.origin || !self.has_viewers(notice.stream_id) {
            return;
        }
        match crate::samples::read_chunk_range(
            db,
            notice.stream_id,
            notice.first_chunk,
            notice.chunks,
        )
        .await
        {
            Ok(block) => self.publish(notice.stream_id, notice.seq, &block),
            Err(e) => tracing::warn!(error = %e, stream_id = notice.stream_id, seq = notice.seq,
                "live fan-out: reading a notified batch failed; its viewers miss it"),
        }
    }
}

/// Receives the batch notices of every replica on the PostgreSQL pool and delivers
/// other processes' batches to `hub` until the pool is closed. Reconnects (with
/// backoff up to 5 s) when the connection is lost; batches committed while it was
/// down are stored but not shown live, and the loss is logged.
pub async fn listen(pool: sqlx::PgPool, db: Db, hub: Arc<LiveHub>) {
    use sqlx::postgres::PgListener;
    let mut backoff = Duration::from_millis(100);
    loop {
        if pool.is_closed() {
            return;
        }
        let mut listener = match PgListener::connect_with(&pool).await {
            Ok(l) => l,
            Err(e) => {
                tracing::warn!(error = %e, "live fan-out: cannot connect the listener; retrying");
                tokio::time::sleep(backoff).await;
                backoff = (backoff * 2).min(Duration::from_secs(5));
                continue;
            }
        };
        if let Err(e) = listener.listen(NOTIFY_CHANNEL).await {
            tracing::warn!(error = %e, "live fan-out: LISTEN failed; retrying");
            tokio::time::sleep(backoff).await;
            backoff = (backoff * 2).min(Duration::from_secs(5));
            continue;
        }
        tracing::info!(channel = NOTIFY_CHANNEL, "live fan-out: listening");
        backoff = Duration::from_millis(100);
        loop {
            match listener.try_recv().await {
                Ok(Some(notification)) => hub.deliver(&db, notification.payload()).await,
                Ok(None) => tracing::warn!(
                    "live fan-out: connection lost and re-established; batches committed meanwhile were not shown live"
                ),
                Err(sqlx::Error::PoolClosed) => return,
                Err(e) => {
                    tracing::warn!(error = %e, "live fan-out: listener failed; reconnecting");
                    break;
                }
            }
        }
    }
}
