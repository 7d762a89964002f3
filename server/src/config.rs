//! Configuration of `vibrolab serve`: flags, or the matching `VIBROLAB_*`
//! environment variables, validated before anything starts.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Validated server configuration.
#[derive(Clone)]
pub struct Config {
    /// Address to listen on (port 0 picks a free port, for tests).
    pub addr: SocketAddr,
    /// `sqlite:…` or `postgres://…`; `None` = SQLite in `data_dir`.
    pub database_url: Option<String>,
    /// Where the embedded SQLite database lives.
    pub data_dir: PathBuf,
    /// Directory of the static web UI.
    pub web_dir: PathBuf,
    /// Password for the first admin; generated and printed once when absent.
    pub admin_password: Option<String>,
    /// Load the thesis's subjects and simulated sessions on start.
    pub demo: bool,
    /// Largest accepted upload (bytes).
    pub max_upload_bytes: usize,
    /// Largest accepted JSON body (bytes).
    pub max_json_bytes: usize,
    /// Concurrent CPU-heavy jobs (analyses, reports).
    pub cpu_workers: usize,
    /// Database pool settings (connection wait, SQLite size limit).
    pub db: crate::db::DbOptions,
    /// An upload whose body sends nothing for this long is answered 408 and closed.
    pub body_timeout: Duration,
    /// A WebSocket ingest connection that sends nothing (or reads no ack) for this long is closed.
    pub ws_idle_timeout: Duration,
    /// A connection that has not sent a whole request head this long after it opened (or
    /// after its previous response) is closed.
    pub header_read_timeout: Duration,
}

/// Default [`Config::body_timeout`].
pub const DEFAULT_BODY_TIMEOUT: Duration = Duration::from_secs(30);
/// Default [`Config::ws_idle_timeout`].
pub const DEFAULT_WS_IDLE_TIMEOUT: Duration = Duration::from_secs(60);
/// Default [`Config::header_read_timeout`].
pub const DEFAULT_HEADER_READ_TIMEOUT: Duration = Duration::from_secs(30);

impl std::fmt::Debug for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Config")
            .field("addr", &self.addr)
            .field(
                "database_url",
                &self.database_url.as_deref().map(redact_url),
            )
            .field("data_dir", &self.data_dir)
            .field("web_dir", &self.web_dir)
            .field(
                "admin_password",
                &self.admin_password.as_ref().map(|_| "<redacted>"),
            )
            .field("demo", &self.demo)
            .field("max_upload_bytes", &self.max_upload_bytes)
            .field("max_json_bytes", &self.max_json_bytes)
            .field("cpu_workers", &self.cpu_workers)
            .field("db", &self.db)
            .field("body_timeout", &self.body_timeout)
            .field("ws_idle_timeout", &self.ws_idle_timeout)
            .field("header_read_timeout", &self.header_read_timeout)
            .finish()
    }
}

/// A database URL with any password replaced, for logs.
pub fn redact_url(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let creds = &url[scheme + 3..at];
            match creds.split_once(':') {
                Some((user, _)) => format!("{}{user}:***{}", &url[..scheme + 3], &url[at..]),
                None => url.to_string(),
            }
        }
        _ => url.to_string(),
    }
}

impl Config {
    /// Defaults for tests: loopback, port 0, a given data dir, a known admin password.
    pub fn for_tests(data_dir: PathBuf, database_url: Option<String>) -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
            database_url,
            data_dir,
            web_dir: default_web_dir(),
            admin_password: Some("admin-password-for-tests".into()),
            demo: false,
            max_upload_bytes: 64 * 1024 * 1024,
            max_json_bytes: 1024 * 1024,
            cpu_workers: 2,
            db: crate::db::DbOptions::default(),
            body_timeout: DEFAULT_BODY_TIMEOUT,
            ws_idle_timeout: DEFAULT_WS_IDLE_TIMEOUT,
            header_read_timeout: DEFAULT_HEADER_READ_TIMEOUT,
        }
    }

    /// The database URL to connect to.
    pub fn effective_database_url(&self) -> String {
        match &self.database_url {
            Some(url) => url.clone(),
            None => format!("sqlite://{}", self.data_dir.join("vibrolab.db").display()),
        }
    }
}

/// `web/` beside the working directory, else beside the executable's workspace.
pub fn default_web_dir() -> PathBuf {
    let cwd = PathBuf::from("web");
    if cwd.join("index.html").exists() {
        return cwd;
    }
    // Running from a cargo target dir inside the repository: walk up to find web/.
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1) {
            let candidate = dir.join("web");
            if candidate.join("index.html").exists() {
                return candidate;
            }
        }
    }
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../web");
    if manifest.join("index.html").exists() {
        manifest
    } else {
        cwd
    }
}
