//! The `vibrolab` command line.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

pub use crate::gateway::GatewayArgs;
pub use crate::simulate::SimulateArgs;

/// Vibrolab: human vibration measurement and biomechanical modelling.
#[derive(Debug, Parser)]
#[command(name = "vibrolab", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the server (API, web UI, ingestion).
    Serve(ServeArgs),
    /// Print the OpenAPI document.
    Openapi,
    /// Exposure assessment of a capture file, offline (no server).
    Analyze(AnalyzeArgs),
    /// What the parser makes of a capture file (format, rate, segments, every rejected
    /// line), offline, without analysing it: the upload's summary before uploading.
    Parse(ParseArgs),
    /// Solve a model file (the body of POST /api/v1/models/solve), offline.
    Modal {
        /// The model JSON: `{"mass", "stiffness", "damping"?}` or `{"template", "parameters"}`.
        file: PathBuf,
        /// Print the modal document as JSON.
        #[arg(long)]
        json: bool,
    },
    /// A virtual Arduino: print a simulated ADXL345 recording as a sketch does.
    Simulate(SimulateArgs),
    /// Stream serial ports (Arduino + ADXL345) into a session, spooled on disk.
    Gateway(GatewayArgs),
    /// Manage users directly in the database.
    User {
        /// What to do.
        #[command(subcommand)]
        action: UserAction,
        /// Database options.
        #[command(flatten)]
        db: DbArgs,
    },
    /// Manage API tokens directly in the database.
    Token {
        /// What to do.
        #[command(subcommand)]
        action: TokenAction,
        /// Database options.
        #[command(flatten)]
        db: DbArgs,
    },
}

/// Where the database is.
#[derive(Debug, clap::Args, Clone)]
pub struct DbArgs {
    /// `sqlite:…` or `postgres://…` (default: SQLite in the data dir).
    #[arg(long, env = "VIBROLAB_DATABASE_URL")]
    pub database_url: Option<String>,
    /// Directory for the embedded SQLite database.
    #[arg(long, env = "VIBROLAB_DATA_DIR", default_value = "vibrolab-data")]
    pub data_dir: PathBuf,
}

/// Options of `vibrolab serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "VIBROLAB_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Database options.
    #[command(flatten)]
    pub db: DbArgs,
    /// Directory of the web UI (default: ./web, or the repository's web/).
    #[arg(long, env = "VIBROLAB_WEB_DIR")]
    pub web_dir: Option<PathBuf>,
    /// Load the thesis's subjects A–D and simulated sessions.
    #[arg(long)]
    pub demo: bool,
    /// Largest accepted capture upload, in MiB.
    #[arg(long, env = "VIBROLAB_MAX_UPLOAD_MB", default_value_t = 256)]
    pub max_upload_mb: usize,
    /// Concurrent CPU-heavy jobs (analyses, reports); default: the number of cores.
    #[arg(long, env = "VIBROLAB_CPU_WORKERS")]
    pub cpu_workers: Option<usize>,
    /// How long a request waits for a database connection before it is answered 503, in
    /// milliseconds (default: 3000 on PostgreSQL, 10000 on SQLite).
    #[arg(long, env = "VIBROLAB_DB_ACQUIRE_TIMEOUT_MS")]
    pub db_acquire_timeout_ms: Option<u64>,
    /// Size limit of the SQLite database in 4 KiB pages (SQLite `max_page_count`); writes
    /// past it are answered 507 storage_full.
    #[arg(long, env = "VIBROLAB_SQLITE_MAX_PAGES")]
    pub sqlite_max_pages: Option<u64>,
    /// SQLite durability: `full` (every acknowledged write survives power loss) or
    /// `normal` (survives a crash of the process; the last commits may be lost on power loss).
    #[arg(long, env = "VIBROLAB_SQLITE_SYNCHRONOUS", default_value = "full")]
    pub sqlite_synchronous: crate::db::SqliteDurability,
    /// Seconds an upload body may send nothing before it is answered 408 and closed.
    #[arg(long, env = "VIBROLAB_BODY_TIMEOUT_S", default_value_t = 30.0)]
    pub body_timeout_s: f64,
    /// Seconds a WebSocket ingest connection may stay silent before it is closed.
    #[arg(long, env = "VIBROLAB_WS_IDLE_TIMEOUT_S", default_value_t = 60.0)]
    pub ws_idle_timeout_s: f64,
    /// Seconds a connection may take to send a whole request head (and may stay idle
    /// between requests) before it is closed.
    #[arg(long, env = "VIBROLAB_HEADER_READ_TIMEOUT_S", default_value_t = 30.0)]
    pub header_read_timeout_s: f64,
}

/// `vibrolab user …`
#[derive(Debug, Subcommand)]
pub enum UserAction {
    /// Create a user; the password is read from VIBROLAB_NEW_PASSWORD or generated and printed.
    Create {
        /// Username.
        username: String,
        /// admin, researcher or student.
        #[arg(long, default_value = "researcher")]
        role: String,
    },
    /// List users.
    List,
}

/// `vibrolab token …`
#[derive(Debug, Subcommand)]
pub enum TokenAction {
    /// Create an API token for a user and print it once.
    Create {
        /// Username.
        username: String,
        /// Label.
        #[arg(long, default_value = "cli")]
        name: String,
    },
}

/// Options of `vibrolab analyze`.
#[derive(Debug, clap::Args)]
pub struct AnalyzeArgs {
    /// The capture: a Serial Monitor log, a sketch's output, a CSV with a unit-suffixed
    /// header, or a WAV or UFF58 file of a professional chain.
    pub file: PathBuf,
    /// auto, wav, uff58, adafruit_sensortest, sparkfun_example, i2cdevlib_raw, tutorial_xa_ya_za,
    /// serial_plotter or csv.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// WAV: the axis each channel carries, x, y, z or - (skipped), e.g. `x,y,z,-`; a
    /// three-channel file defaults to x,y,z.
    #[arg(long)]
    pub channels: Option<String>,
    /// WAV: m/s² per unit of the stored sample, one value or one per channel (integer
    /// PCM: per count, required; float: default 1, already m/s²).
    #[arg(long)]
    pub scale_m_s2_per_unit: Option<String>,
    /// hand-arm (ISO 5349) or whole-body (ISO 2631-1); by default the placement's
    /// (a handle, the default placement: hand-arm; a seat, floor, deck or platform:
    /// whole-body), as the server's `GET /streams/{id}/exposure`.
    #[arg(long)]
    pub kind: Option<String>,
    /// Where the sensor sat: one of the placements of `GET /placements` (handle, seat,
    /// floor, deck, platform; hand, wrist, elbow, knee …; drill and scooter accepted).
    /// A body placement's figures are transmission, not exposure, and say so.
    #[arg(long, default_value = "handle")]
    pub placement: String,
    /// The subject's posture: standing, seated or recumbent (whole-body guidance).
    #[arg(long, default_value = "")]
    pub posture: String,
    /// Sample rate (Hz) for captures without timestamps.
    #[arg(long)]
    pub sample_rate: Option<f64>,
    /// Daily exposure time (h).
    #[arg(long, default_value_t = 8.0)]
    pub exposure_hours: f64,
    /// Running r.m.s. for MTVV: linear (1 s window) or exponential (τ = 1 s, "slow").
    #[arg(long, default_value = "linear")]
    pub running_rms: String,
    /// Seconds at the start of every segment filtered but not counted (settled start).
    #[arg(long, default_value_t = 0.0)]
    pub exclude_start_s: f64,
    /// A laboratory's ISO 5349-2 uncertainty budget, as a study keeps it (JSON:
    /// `{"contributions": [...], "coverage_factor": 2}`): A(8) is given ± U.
    #[arg(long, value_name = "FILE")]
    pub uncertainty_budget: Option<PathBuf>,
    /// Print the exposure document as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Options of `vibrolab parse`.
#[derive(Debug, clap::Args)]
pub struct ParseArgs {
    /// The capture: a Serial Monitor log, a sketch's output, or a CSV with a unit-suffixed header.
    pub file: PathBuf,
    /// auto, adafruit_sensortest, sparkfun_example, i2cdevlib_raw, tutorial_xa_ya_za, serial_plotter or csv.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Sample rate (Hz) for captures without timestamps.
    #[arg(long)]
    pub sample_rate: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}
