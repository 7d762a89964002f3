//! Shared application state, cloned into every handler.

use std::sync::Arc;

use crate::config::Config;
use crate::db::Db;
use crate::telemetry::Metrics;

/// What every handler can reach.
#[derive(Clone)]
pub struct AppState {
    /// The database.
    pub db: Db,
    /// The validated configuration.
    pub config: Arc<Config>,
    /// Request and ingest counters for `/metrics`.
    pub metrics: Arc<Metrics>,
    /// Bounds concurrent CPU-heavy work (analyses, password hashing) so it cannot starve ingest.
    pub cpu: Arc<tokio::sync::Semaphore>,
    /// Failed sign-in counter.
    pub login_limiter: Arc<crate::auth::LoginLimiter>,
    /// An argon2 hash of a random password, verified against when a username does not
    /// exist so that sign-in timing does not reveal which usernames exist.
    pub dummy_hash: Arc<String>,
    /// Live fan-out of committed ingest batches to viewers.
    pub live: Arc<crate::live::LiveHub>,
    /// Stores WebSocket ingest batches (grouped into shared transactions on SQLite).
    pub ingest_writer: Arc<crate::db::ingest_writer::IngestWriter>,
    /// The stored analyses being computed, and how far they are.
    pub progress: Arc<crate::progress::ProgressBoard>,
}

impl AppState {
    /// State over a database with a configuration.
    pub fn new(db: Db, config: Config) -> Self {
        let permits = config.cpu_workers.max(1);
        Self {
            db,
            config: Arc::new(config),
            metrics: Arc::new(Metrics::default()),
            cpu: Arc::new(tokio::sync::Semaphore::new(permits)),
            login_limiter: Arc::new(crate::auth::LoginLimiter::default()),
            live: Arc::new(crate::live::LiveHub::default()),
            ingest_writer: Arc::default(),
            progress: Arc::default(),
            dummy_hash: Arc::new(
                crate::auth::hash_password(&crate::auth::generate_password()).unwrap_or_default(),
            ),
        }
    }

    /// Runs CPU-heavy `work` on the blocking pool, at most `cpu_workers` at a time,
    /// carrying the current tracing span.
    ///
    /// # Errors
    /// [`CpuPoolError`] when the pool is closed or `work` panicked.
    pub async fn run_cpu<T, F>(&self, work: F) -> Result<T, CpuPoolError>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let _permit = self
            .cpu
            .acquire()
            .await
            .map_err(|e| CpuPoolError(e.to_string()))?;
        let span = tracing::Span::current();
        tokio::task::spawn_blocking(move || span.in_scope(work))
            .await
            .map_err(|e| CpuPoolError(e.to_string()))
    }
}

/// The CPU pool could not run a piece of work (closed at shutdown, or the work
/// panicked): an internal error for whoever asked.
#[derive(Debug)]
pub struct CpuPoolError(pub String);

impl std::fmt::Display for CpuPoolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the CPU pool could not run the work: {}", self.0)
    }
}

impl std::error::Error for CpuPoolError {}

impl From<CpuPoolError> for crate::error::ApiError {
    fn from(e: CpuPoolError) -> Self {
        Self::internal(e)
    }
}
