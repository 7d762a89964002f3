//! Stored sample chunks (encoded by `store::codec`).

use super::Db;
use crate::on_pool;

/// One stored chunk, still encoded.
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct StoredChunk {
    /// Position of the chunk in the stream, from 0.
    pub seq: i64,
    /// Time of its first sample (s).
    pub t_start_s: f64,
    /// Time of its last sample (s).
    pub t_end_s: f64,
    /// Samples in the chunk.
    pub sample_count: i64,
    /// Codec version of the payload.
    pub codec_version: i64,
    /// The encoded payload.
    pub payload: Vec<u8>,
}

impl StoredChunk {
    /// The sample period when the chunk's times are uniform from `t_start_s`, as its
    /// header holds them (the `uniform_dt_s` column; `None` otherwise).
    pub fn uniform_dt_s(&self) -> Option<f64> {
        crate::store::codec::uniform_time_of_prefix(&self.payload)
            .filter(|u| {
                u.t0_s.to_bits() == self.t_start_s.to_bits()
                    && i64::try_from(u.samples) == Ok(self.sample_count)
            })
            .map(|u| u.dt_s)
    }
}

/// The chunks of a stream overlapping [from_s, to_s] (all when unbounded), in order.
pub async fn chunks(
    db: &Db,
    stream_id: i64,
    from_s: Option<f64>,
    to_s: Option<f64>,
) -> Result<Vec<StoredChunk>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, StoredChunk>(
        "select seq, t_start_s, t_end_s, sample_count, codec_version, payload from sample_chunks \
         where stream_id = $1 and ($2 is null or t_end_s >= $2) and ($3 is null or t_start_s <= $3) order by seq",
    )
    .bind(stream_id)
    .bind(from_s)
    .bind(to_s)
    .fetch_all(pool)
    .await)
}

/// The next free chunk sequence number of a stream.
pub async fn next_seq(db: &Db, stream_id: i64) -> Result<i64, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "select coalesce(max(seq) + 1, 0) from sample_chunks where stream_id = $1",
    )
    .bind(stream_id)
    .fetch_one(pool)
    .await)
}

/// Total encoded bytes stored for a stream.
pub async fn stored_bytes(db: &Db, stream_id: i64) -> Result<i64, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "select cast(coalesce(sum(length(payload)), 0) as bigint) from sample_chunks where stream_id = $1",
    )
    .bind(stream_id)
    .fetch_one(pool)
    .await)
}

/// The next free chunk sequence number of a stream, inside the open transaction `tx`
/// (a macro because the transaction's type differs per backend).
macro_rules! first_free_seq {
    ($tx:ident, $stream_id:expr) => {
        sqlx::query_scalar::<_, i64>(
            "select cast(coalesce(max(seq) + 1, 0) as bigint) from sample_chunks where stream_id = $1",
        )
        .bind($stream_id)
        .fetch_one(&mut *$tx)
        .await?
    };
}

/// Inserts one chunk as number `seq` of the stream, inside the open transaction `tx`.
macro_rules! insert_chunk {
    ($tx:ident, $stream_id:expr, $seq:expr, $chunk:expr) => {{
        let c = $chunk;
        sqlx::query(
            "insert into sample_chunks (stream_id, seq, t_start_s, t_end_s, sample_count, codec_version, payload, uniform_dt_s) \
             values ($1, $2, $3, $4, $5, $6, $7, $8)",
        )
        .bind($stream_id)
        .bind($seq)
        .bind(c.t_start_s)
        .bind(c.t_end_s)
        .bind(c.sample_count)
        .bind(c.codec_version)
        .bind(&c.payload)
        .bind(c.uniform_dt_s())
        .execute(&mut *$tx)
        .await?;
    }};
}

/// The stream's content digest (`store::digest`) inside the open transaction `tx`:
/// `None` for a stream stored before the digest existed (computed from its chunks
/// when first needed, `streams::content_or_compute`).
macro_rules! stored_digest {
    ($tx:ident, $stream_id:expr) => {{
        let stored: Option<(Option<String>, Option<i64>)> =
            sqlx::query_as("select content_digest, content_chunks from streams where id = $1")
                .bind($stream_id)
                .fetch_optional(&mut *$tx)
                .await?;
        match stored {
            Some((Some(hex), Some(chunks))) => {
                $crate::store::ContentDigest::from_stored(&hex, chunks)
            }
            _ => None,
        }
    }};
}
pub(crate) use stored_digest;

/// Stores the stream's advanced content digest inside the open transaction `tx`.
macro_rules! save_digest {
    ($tx:ident, $stream_id:expr, $digest:expr) => {
        if let Some(digest) = $digest {
            sqlx::query(
                "update streams set content_digest = $2, content_chunks = $3 where id = $1",
            )
            .bind($stream_id)
            .bind(digest.hex())
            .bind(digest.chunks())
            .execute(&mut *$tx)
            .await?;
        }
    };
}
pub(crate) use save_digest;

/// Inserts `chunks` after the stream's last chunk, inside the open transaction `tx`;
/// evaluates to the sequence number of the first.
macro_rules! insert_chunks {
    ($tx:ident, $stream_id:expr, $chunks:expr) => {{
        let first: i64 = first_free_seq!($tx, $stream_id);
        let mut digest = stored_digest!($tx, $stream_id);
        for (i, c) in $chunks.iter().enumerate() {
            insert_chunk!($tx, $stream_id, first + i as i64, c);
            if let Some(digest) = &mut digest {
                digest.push(&c.payload);
            }
        }
        save_digest!($tx, $stream_id, &digest);
        first
    }};
}

/// Appends encoded chunks to a stream in one transaction, numbered from the next free sequence:
/// either all are stored or none.
pub async fn append(db: &Db, stream_id: i64, chunks: &[StoredChunk]) -> Result<(), sqlx::Error> {
    crate::in_transaction!(db, tx => {
        insert_chunks!(tx, stream_id, chunks);
    });
    Ok(())
}

/// As [`append`], with the chunks read one at a time from `next` (an upload's spool,
/// `samples::ChunkSpool`), so memory holds one chunk: all are stored or none. An error
/// from `next` rolls the transaction back.
pub async fn append_each(
    db: &Db,
    stream_id: i64,
    mut next: impl FnMut() -> std::io::Result<Option<StoredChunk>>,
) -> Result<usize, sqlx::Error> {
    let stored = crate::in_transaction!(db, tx => {
        let first: i64 = first_free_seq!(tx, stream_id);
        let mut count = 0usize;
        let mut digest = stored_digest!(tx, stream_id);
        while let Some(chunk) = next().map_err(sqlx::Error::Io)? {
            insert_chunk!(tx, stream_id, first + count as i64, &chunk);
            if let Some(digest) = &mut digest {
                digest.push(&chunk.payload);
            }
            count += 1;
        }
        save_digest!(tx, stream_id, &digest);
        count
    });
    Ok(stored)
}

/// The sequence number a WebSocket client should send next: one past the highest committed batch.
pub async fn next_batch_seq(db: &Db, stream_id: i64) -> Result<i64, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "select cast(coalesce(max(seq) + 1, 0) as bigint) from ingest_batches where stream_id = $1",
    )
    .bind(stream_id)
    .fetch_one(pool)
    .await)
}

/// The chunks of a stream with `first ≤ seq < first + count`, in order.
pub async fn chunk_range(
    db: &Db,
    stream_id: i64,
    first: i64,
    count: i64,
) -> Result<Vec<StoredChunk>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, StoredChunk>(
        "select seq, t_start_s, t_end_s, sample_count, codec_version, payload from sample_chunks \
         where stream_id = $1 and seq >= $2 and seq < $3 order by seq",
    )
    .bind(stream_id)
    .bind(first)
    .bind(first + count)
    .fetch_all(pool)
    .await)
}

/// The compressed bytes of chunks `first..first + count` of a stream (`length` reads
/// no blob: SQLite has it in the record header, PostgreSQL in the TOAST pointer).
pub async fn chunk_bytes(
    db: &Db,
    stream_id: i64,
    first: i64,
    count: i64,
) -> Result<i64, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "select cast(coalesce(sum(length(payload)), 0) as bigint) from sample_chunks \
         where stream_id = $1 and seq >= $2 and seq < $3",
    )
    .bind(stream_id)
    .bind(first)
    .bind(first + count)
    .fetch_one(pool)
    .await)
}

/// The times of chunks `first..first + count` of a stream as their columns hold them,
/// in order: position, sample count, first time and, for uniform time, the sample
/// period (`uniform_dt_s`). Reads no payload (SQLite answers from the index
/// `sample_chunks_times`).
pub async fn chunk_times(
    db: &Db,
    stream_id: i64,
    first: i64,
    count: i64,
) -> Result<Vec<(i64, i64, f64, Option<f64>)>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, (i64, i64, f64, Option<f64>)>(
        "select seq, sample_count, t_start_s, uniform_dt_s from sample_chunks \
         where stream_id = $1 and seq >= $2 and seq < $3 order by seq",
    )
    .bind(stream_id)
    .bind(first)
    .bind(first + count)
    .fetch_all(pool)
    .await)
}

/// The first 48 bytes of chunks `first..first + count` of a stream (their headers:
/// [`crate::store::codec::HEADER_PREFIX_LEN`]), in order, with their positions and
/// sample counts.
pub async fn chunk_prefixes(
    db: &Db,
    stream_id: i64,
    first: i64,
    count: i64,
) -> Result<Vec<(i64, i64, Vec<u8>)>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, (i64, i64, Vec<u8>)>(
        "select seq, sample_count, substr(payload, 1, 48) from sample_chunks \
         where stream_id = $1 and seq >= $2 and seq < $3 order by seq",
    )
    .bind(stream_id)
    .bind(first)
    .bind(first + count)
    .fetch_all(pool)
    .await)
}

/// Stores an ingest batch and its chunks in one transaction. Returns false, storing
/// nothing, when the batch was already committed (a resent duplicate). On PostgreSQL
/// the same transaction notifies the other replicas ([`super::notify::BatchNotice`]
/// from `origin`), so the notice is delivered exactly when the batch commits.
pub async fn append_batch(
    db: &Db,
    stream_id: i64,
    seq: i64,
    sample_count: i64,
    chunks: &[StoredChunk],
    origin: u64,
) -> Result<bool, sqlx::Error> {
    let notify = matches!(db, Db::Postgres(_));
    let stored = crate::in_transaction!(db, tx => {
        let inserted = sqlx::query(
            "insert into ingest_batches (stream_id, seq, sample_count, committed_at) values ($1, $2, $3, $4) \
             on conflict (stream_id, seq) do nothing",
        )
        .bind(stream_id)
        .bind(seq)
        .bind(sample_count)
        .bind(super::now())
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if inserted == 1 {
            let first_chunk = insert_chunks!(tx, stream_id, chunks);
            if notify {
                let notice = super::notify::BatchNotice {
                    origin, stream_id, seq, first_chunk, chunks: chunks.len() as i64,
                };
                sqlx::query("select pg_notify($1, $2)")
                    .bind(super::notify::NOTIFY_CHANNEL)
                    .bind(serde_json::to_string(&notice).unwrap_or_default())
                    .execute(&mut *tx)
                    .await?;
            }
        }
        inserted == 1
    });
    Ok(stored)
}
