//! Group commit of WebSocket ingest batches on SQLite.
//!
//! SQLite has one writer at a time. With a connection per ingest session, concurrent
//! sessions queue on the write lock inside SQLite's busy handler, which sleeps (1, 2, 5 …
//! 100 ms) between attempts, and every batch pays its own commit. Instead, every session
//! hands its encoded batch to one writer task, which takes all batches waiting at that
//! moment (at most [`MAX_GROUP_BATCHES`]), stores them in **one** transaction and answers
//! each only after that transaction has committed. The guarantee is unchanged: an answer
//! `Ok` means the batch is committed; a crash before the commit loses only batches that no
//! one was told were stored. Each batch is still stored whole or not at all, and a resent
//! batch is still recognised by its `(stream_id, seq)` row.
//!
//! PostgreSQL takes concurrent writers itself (row locks, and its WAL flush already
//! groups concurrent commits), so its batches go straight to [`super::samples::append_batch`].

use std::sync::OnceLock;

use sqlx::sqlite::SqlitePool;
use tokio::sync::{mpsc, oneshot};

use super::Db;
use super::samples::StoredChunk;

/// Most batches committed in one transaction.
pub const MAX_GROUP_BATCHES: usize = 256;

/// Batches waiting for the writer (back-pressure beyond this: senders wait).
const QUEUE: usize = 1024;

struct Job {
    stream_id: i64,
    seq: i64,
    sample_count: i64,
    chunks: Vec<StoredChunk>,
    done: oneshot::Sender<Result<bool, sqlx::Error>>,
}

/// Stores ingest batches, grouping concurrent ones into one transaction on SQLite.
#[derive(Debug, Default)]
pub struct IngestWriter {
    sqlite: OnceLock<mpsc::Sender<Job>>,
}

impl IngestWriter {
    /// Stores a batch and its chunks atomically; `Ok(false)` (nothing stored) when batch
    /// `seq` of the stream was already committed. Returns only after the commit.
    ///
    /// # Errors
    /// The database error of the transaction that would have stored the batch.
    pub async fn append_batch(
        &self,
        db: &Db,
        stream_id: i64,
        seq: i64,
        sample_count: i64,
        chunks: Vec<StoredChunk>,
        origin: u64,
    ) -> Result<bool, sqlx::Error> {
        let pool = match db {
            Db::Sqlite(pool) => pool,
            Db::Postgres(_) => {
                return super::samples::append_batch(
                    db,
                    stream_id,
                    seq,
                    sample_count,
                    &chunks,
                    origin,
                )
                .await;
            }
        };
        let sender = self.sqlite.get_or_init(|| {
            let (tx, rx) = mpsc::channel(QUEUE);
            tokio::spawn(run(pool.clone(), rx));
            tx
        });
        let (done, answer) = oneshot::channel();
        let job = Job {
            stream_id,
            seq,
            sample_count,
            chunks,
            done,
        };
        sender
            .send(job)
            .await
            .map_err(|_| sqlx::Error::PoolClosed)?;
        answer.await.map_err(|_| sqlx::Error::PoolClosed)?
    }
}

/// The writer task: one transaction per group of waiting batches, answers after commit.
async fn run(pool: SqlitePool, mut jobs: mpsc::Receiver<Job>) {
    let mut group = Vec::with_capacity(MAX_GROUP_BATCHES);
    while jobs.recv_many(&mut group, MAX_GROUP_BATCHES).await > 0 {
        match commit(&pool, &group).await {
            Ok(stored) => {
                for (job, stored) in group.drain(..).zip(stored) {
                    let _ = job.done.send(Ok(stored));
                }
            }
            // A batch the schema refuses (its stream was deleted meanwhile) must not fail
            // the others: each is retried alone. Anything else (busy, I/O) fails them all,
            // and their clients resend.
            Err(e) if group.len() > 1 && refused_by_schema(&e) => {
                for job in group.drain(..) {
                    let one = commit(&pool, std::slice::from_ref(&job)).await;
                    let _ = job.done.send(one.map(|stored| stored[0]));
                }
            }
            Err(e) => {
                let message = e.to_string();
                let mut group = group.drain(..);
                if let Some(first) = group.next() {
                    let _ = first.done.send(Err(e));
                }
                for job in group {
                    let _ = job.done.send(Err(sqlx::Error::Protocol(message.clone())));
                }
            }
        }
    }
}

fn refused_by_schema(e: &sqlx::Error) -> bool {
    e.as_database_error()
        .is_some_and(|d| !matches!(d.kind(), sqlx::error::ErrorKind::Other))
}

/// Stores `group` in one transaction; for each batch, whether it was new.
async fn commit(pool: &SqlitePool, group: &[Job]) -> Result<Vec<bool>, sqlx::Error> {
    let now = super::now();
    let mut tx = pool.begin().await?;
    let mut stored = Vec::with_capacity(group.len());
    for job in group {
        let inserted = sqlx::query(
            "insert into ingest_batches (stream_id, seq, sample_count, committed_at) values ($1, $2, $3, $4) \
             on conflict (stream_id, seq) do nothing",
        )
        .bind(job.stream_id)
        .bind(job.seq)
        .bind(job.sample_count)
        .bind(now)
        .execute(&mut *tx)
        .await?
        .rows_affected()
            == 1;
        if inserted {
            let mut digest = super::samples::stored_digest!(tx, job.stream_id);
            for c in &job.chunks {
                if let Some(digest) = &mut digest {
                    digest.push(&c.payload);
                }
                // Numbered after the stream's last chunk in the same statement: one round trip.
                sqlx::query(
                    "insert into sample_chunks (stream_id, seq, t_start_s, t_end_s, sample_count, codec_version, payload, uniform_dt_s) \
                     select $1, coalesce(max(seq) + 1, 0), $2, $3, $4, $5, $6, $7 from sample_chunks where stream_id = $1",
                )
                .bind(job.stream_id)
                .bind(c.t_start_s)
                .bind(c.t_end_s)
                .bind(c.sample_count)
                .bind(c.codec_version)
                .bind(&c.payload)
                .bind(c.uniform_dt_s())
                .execute(&mut *tx)
                .await?;
            }
            super::samples::save_digest!(tx, job.stream_id, &digest);
        }
        stored.push(inserted);
    }
    tx.commit().await?;
    Ok(stored)
}
