//! Storage: one interface over two concrete pools, SQLite (the embedded default)
//! and PostgreSQL.
//!
//! sqlx's `Any` driver cannot decode dates or JSON, so each query is written once
//! with `$N` placeholders (which SQLite accepts too) and compiled against both
//! pools by [`on_pool!`]: the body is type-checked twice, once per backend, so a
//! column type that one backend cannot decode fails the build, not a request.

pub mod analyses;
pub mod audit;
pub mod ingest_writer;
pub mod meter_logs;
pub mod notify;
pub mod samples;
pub mod sensors;
pub mod sessions;
pub mod streams;
pub mod studies;
pub mod subjects;
pub mod users;

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use anyhow::Context;
use sqlx::postgres::{PgPool, PgPoolOptions};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

/// Migrations of the SQLite dialect (`migrations/sqlite`).
pub static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/sqlite");
/// Migrations of the PostgreSQL dialect (`migrations/postgres`).
pub static POSTGRES_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/postgres");

/// A connection pool to one of the two supported backends.
#[derive(Clone, Debug)]
pub enum Db {
    /// Embedded SQLite file (WAL journal).
    Sqlite(SqlitePool),
    /// PostgreSQL server.
    Postgres(PgPool),
}

/// Which backend a [`Db`] talks to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// SQLite.
    Sqlite,
    /// PostgreSQL.
    Postgres,
}

/// Runs `$body` with `$pool` bound to the concrete pool of `$db`, compiled once per backend.
#[macro_export]
macro_rules! on_pool {
    ($db:expr, $pool:ident => $body:expr) => {
        match $db {
            $crate::db::Db::Sqlite($pool) => $body,
            $crate::db::Db::Postgres($pool) => $body,
        }
    };
}

/// Runs `$body` inside a transaction `$tx` on the concrete pool of `$db`; commits when
/// `$body` returns `Ok`, rolls back (by drop) otherwise.
#[macro_export]
macro_rules! in_transaction {
    ($db:expr, $tx:ident => $body:expr) => {
        match $db {
            $crate::db::Db::Sqlite(pool) => {
                let mut $tx = pool.begin().await?;
                let out = $body;
                $tx.commit().await?;
                out
            }
            $crate::db::Db::Postgres(pool) => {
                let mut $tx = pool.begin().await?;
                let out = $body;
                $tx.commit().await?;
                out
            }
        }
    };
}

/// Pool settings that a deployment may tune (`vibrolab serve` flags).
#[derive(Debug, Clone, Copy, Default)]
pub struct DbOptions {
    /// How long a request waits for a pooled connection before it is answered 503
    /// (`None`: 3 s on PostgreSQL, 10 s on SQLite, whose single writer makes waits normal).
    pub acquire_timeout: Option<Duration>,
    /// SQLite `max_page_count`: a hard size limit of the database file, in pages of 4 KiB
    /// (`None`: SQLite's own limit). Writes past it fail with "database or disk is full".
    pub sqlite_max_page_count: Option<u64>,
    /// SQLite `synchronous` in WAL mode: when a commit (an ingest ack, an upload's 2xx)
    /// reaches the disk.
    pub sqlite_synchronous: SqliteDurability,
}

/// When a SQLite commit is synced to disk (`PRAGMA synchronous`, WAL mode).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SqliteDurability {
    /// `FULL`: the WAL is synced at every commit, so every acknowledged write survives
    /// power loss and OS crashes as well as a crash of the process. The default.
    #[default]
    Full,
    /// `NORMAL`: commits survive a crash of the process (they are in the OS page cache)
    /// but the last ones may be lost on power loss; faster with few concurrent writers.
    Normal,
}

impl std::str::FromStr for SqliteDurability {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "full" => Ok(Self::Full),
            "normal" => Ok(Self::Normal),
            other => Err(format!("expected full or normal, got {other:?}")),
        }
    }
}

/// How often the WAL of a SQLite database is copied into its file.
pub const SQLITE_CHECKPOINT_PERIOD: Duration = Duration::from_secs(1);

/// Copies committed WAL frames into the database file every
/// [`SQLITE_CHECKPOINT_PERIOD`] (`PRAGMA wal_checkpoint(PASSIVE)`: it waits for no
/// reader or writer and copies what it can), until the pool is closed. Durability does
/// not depend on it: a commit is in the WAL, synced as `synchronous` says, before it is
/// acknowledged; the checkpoint only keeps the WAL short. Done here rather than by
/// SQLite's automatic checkpoint, which runs inside the commit that grows the WAL
/// past 1000 pages: an upload of an hour (80 MB of chunks) waited about 0.3 s more
/// for its own checkpoint, and a small ingest commit after it could wait for it too.
/// The task holds a clone of the pool: the pool lives until it is closed
/// ([`Db::close`]) or the runtime ends.
async fn checkpoint_in_background(pool: SqlitePool) {
    let mut tick = tokio::time::interval(SQLITE_CHECKPOINT_PERIOD);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tick.tick().await;
        if pool.is_closed() {
            return;
        }
        if let Err(e) = sqlx::query("pragma wal_checkpoint(passive)")
            .execute(&pool)
            .await
        {
            if pool.is_closed() {
                return;
            }
            tracing::warn!(error = %e, "SQLite WAL checkpoint failed; retrying");
        }
    }
}

/// Default wait for a PostgreSQL connection: short, so an unreachable database is
/// reported (503) quickly rather than holding requests.
pub const POSTGRES_ACQUIRE_TIMEOUT: Duration = Duration::from_secs(3);
/// Default wait for a SQLite connection.
pub const SQLITE_ACQUIRE_TIMEOUT: Duration = Duration::from_secs(10);
/// PostgreSQL pool size.
pub const POSTGRES_MAX_CONNECTIONS: u32 = 16;
/// SQLite pool size.
pub const SQLITE_MAX_CONNECTIONS: u32 = 8;

impl Db {
    /// Connects to `url` (`sqlite://…` or `postgres://…`) and applies the migrations.
    pub async fn connect(url: &str) -> anyhow::Result<Self> {
        Self::connect_with(url, &DbOptions::default()).await
    }

    /// As [`Db::connect`], with pool settings.
    pub async fn connect_with(url: &str, options: &DbOptions) -> anyhow::Result<Self> {
        let db = if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            let pool = PgPoolOptions::new()
                .max_connections(POSTGRES_MAX_CONNECTIONS)
                .acquire_timeout(options.acquire_timeout.unwrap_or(POSTGRES_ACQUIRE_TIMEOUT))
                .connect(url)
                .await
                .context("connecting to PostgreSQL")?;
            Db::Postgres(pool)
        } else if url.starts_with("sqlite:") {
            let mut sqlite = SqliteConnectOptions::from_str(url)
                .context("parsing the SQLite URL")?
                .create_if_missing(true)
                .journal_mode(SqliteJournalMode::Wal)
                .synchronous(match options.sqlite_synchronous {
                    SqliteDurability::Full => SqliteSynchronous::Full,
                    SqliteDurability::Normal => SqliteSynchronous::Normal,
                })
                .foreign_keys(true)
                .busy_timeout(Duration::from_secs(10))
                // Checkpoints run in the background (`checkpoint_in_background`), not in
                // the commit that grows the WAL past 1000 pages: an upload's answer does
                // not wait for its chunks to be copied into the database file.
                .pragma("wal_autocheckpoint", "0");
            if let Some(pages) = options.sqlite_max_page_count {
                sqlite = sqlite.pragma("max_page_count", pages.to_string());
            }
            let pool = SqlitePoolOptions::new()
                .max_connections(SQLITE_MAX_CONNECTIONS)
                .acquire_timeout(options.acquire_timeout.unwrap_or(SQLITE_ACQUIRE_TIMEOUT))
                .connect_with(sqlite)
                .await
                .context("opening the SQLite database")?;
            Db::Sqlite(pool)
        } else {
            anyhow::bail!("database URL must start with sqlite: or postgres://");
        };
        db.migrate().await?;
        if let Db::Sqlite(pool) = &db {
            tokio::spawn(checkpoint_in_background(pool.clone()));
        }
        Ok(db)
    }

    /// Opens (creating if needed) the SQLite database `vibrolab.db` inside `dir`.
    pub async fn open_sqlite_in(dir: &Path) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating data directory {}", dir.display()))?;
        let path = dir.join("vibrolab.db");
        Self::connect(&format!("sqlite://{}", path.display())).await
    }

    /// Applies pending migrations of this backend's dialect.
    pub async fn migrate(&self) -> anyhow::Result<()> {
        match self {
            Db::Sqlite(pool) => SQLITE_MIGRATOR
                .run(pool)
                .await
                .context("migrating SQLite")?,
            Db::Postgres(pool) => POSTGRES_MIGRATOR
                .run(pool)
                .await
                .context("migrating PostgreSQL")?,
        }
        Ok(())
    }

    /// Which backend this is.
    pub fn backend(&self) -> Backend {
        match self {
            Db::Sqlite(_) => Backend::Sqlite,
            Db::Postgres(_) => Backend::Postgres,
        }
    }

    /// A cheap round trip, for `/healthz`.
    pub async fn ping(&self) -> Result<(), sqlx::Error> {
        on_pool!(self, pool => sqlx::query("select 1").execute(pool).await.map(|_| ()))
    }

    /// Closes the pool, waiting for connections to be returned.
    pub async fn close(&self) {
        on_pool!(self, pool => pool.close().await)
    }
}

/// A page of a list: `limit` items from `offset`, and the `total` matching the filters.
#[derive(Debug, Clone, Copy, serde::Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct Page {
    /// Maximum items to return (1–500, default 50).
    pub limit: Option<i64>,
    /// Items to skip (default 0).
    pub offset: Option<i64>,
}

impl Page {
    /// The effective limit, clamped to 1..=500.
    pub fn limit(&self) -> i64 {
        self.limit.unwrap_or(50).clamp(1, 500)
    }

    /// The effective offset, at least 0.
    pub fn offset(&self) -> i64 {
        self.offset.unwrap_or(0).max(0)
    }
}

/// Current time, truncated to microseconds so SQLite text and PostgreSQL
/// `timestamptz` round-trip the same value.
pub fn now() -> chrono::DateTime<chrono::Utc> {
    let now = chrono::Utc::now();
    chrono::DateTime::from_timestamp_micros(now.timestamp_micros()).unwrap_or(now)
}
