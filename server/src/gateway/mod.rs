//! `vibrolab gateway`: serial ports (Arduino + ADXL345) to the server's
//! WebSocket ingest, with an on-disk spool so that nothing is lost while the
//! network or the server is away, or the gateway itself restarts.
//!
//! Per port: a blocking thread reads, parses (the ingest parser, incrementally),
//! times and batches the samples and fsyncs each batch to the port's spool
//! ([`spool`]) before a tokio task sends it as a binary `VLB1` frame
//! ([`link`]); a batch leaves the spool only when the server acknowledged it
//! (= committed). Usage, guarantees and the time base: `docs/gateway.md`.

pub mod api;
pub mod link;
pub mod port;
pub mod spool;
pub mod status;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

/// Options of `vibrolab gateway`.
#[derive(Debug, clap::Args)]
pub struct GatewayArgs {
    /// The server, `http://host:port`.
    #[arg(long, env = "VIBROLAB_SERVER")]
    pub server: String,
    /// An API token (researcher member of the session's study, or admin).
    #[arg(long, env = "VIBROLAB_TOKEN", hide_env_values = true)]
    pub token: String,
    /// The session the streams belong to.
    #[arg(long)]
    pub session: i64,
    /// A serial port and the placement it measures, `PATH=PLACEMENT[:LABEL][@BAUD]`
    /// (baud 115200 by default; a label tells co-located sensors apart, e.g.
    /// `/dev/ttyACM1=elbow:reference`); repeat for several sensors.
    #[arg(long, required = true)]
    pub port: Vec<PortSpec>,
    /// Directory of the on-disk spool (batches wait here until acknowledged).
    #[arg(long, env = "VIBROLAB_SPOOL", default_value = "vibrolab-spool")]
    pub spool: PathBuf,
    /// Nominal sample rate (Hz) of a stream the gateway creates.
    #[arg(long, default_value_t = 400.0)]
    pub rate: f64,
}

/// The session's clock: seconds since the session's `started_at` (else its
/// `created_at`), from the host's wall clock. Shared by every port of a
/// gateway, so their streams line up, and continuous across restarts.
#[derive(Debug, Clone, Copy)]
pub struct SessionClock {
    zero_unix_s: f64,
}

impl SessionClock {
    /// A clock whose zero is `zero_unix_s` (Unix seconds).
    pub fn new(zero_unix_s: f64) -> Self {
        Self { zero_unix_s }
    }

    /// Now on the session clock (s).
    pub fn now_s(&self) -> f64 {
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        unix - self.zero_unix_s
    }
}

/// One `--port PATH=PLACEMENT[@BAUD]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortSpec {
    /// Device path (`/dev/ttyACM0`).
    pub path: String,
    /// Placement of the stream, the closed set's name (`drill` given: `handle`).
    pub placement: String,
    /// The stream's label, telling co-located sensors apart (`""`: none).
    pub label: String,
    /// The placement as given (and `-label`): the name of the port's spool directory
    /// (so a spool written before the placements were a closed set is still found).
    pub spool_name: String,
    /// Baud rate (default 115 200).
    pub baud: u32,
}

impl PortSpec {
    /// The port's stream as people name it: `elbow`, or `elbow:reference`.
    pub fn name(&self) -> String {
        match self.label.as_str() {
            "" => self.placement.clone(),
            label => format!("{}:{label}", self.placement),
        }
    }
}

/// Default baud rate of `--port`.
pub const DEFAULT_BAUD: u32 = 115_200;

impl std::str::FromStr for PortSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (path, rest) = s
            .rsplit_once('=')
            .ok_or_else(|| format!("{s:?} is not PATH=PLACEMENT[:LABEL][@BAUD]"))?;
        let (rest, baud) = match rest.split_once('@') {
            Some((placement, baud)) => (
                placement,
                baud.parse::<u32>().ok().filter(|b| *b > 0).ok_or_else(|| {
                    format!("baud rate {baud:?} in {s:?} is not a positive integer")
                })?,
            ),
            None => (rest, DEFAULT_BAUD),
        };
        let (placement, label) = rest.split_once(':').unwrap_or((rest, ""));
        if path.is_empty() {
            return Err(format!("no device path in {s:?}"));
        }
        if placement.is_empty()
            || !placement
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!(
                "placement {placement:?} in {s:?}: use letters, digits, '_' or '-'"
            ));
        }
        let known = crate::placement::Placement::parse(placement)
            .map_err(|e| format!("--port {s:?}: {e}"))?;
        if rest.contains(':') && label.is_empty() {
            return Err(format!("no label after ':' in {s:?}"));
        }
        let label = crate::domain::stream_label(label).map_err(|_| {
            format!("label {label:?} in {s:?}: use at most 32 letters, digits, '_' or '-'")
        })?;
        let spool_name = match label.as_str() {
            "" => placement.to_string(),
            label => format!("{placement}-{label}"),
        };
        Ok(Self {
            path: path.to_string(),
            placement: known.name.to_string(),
            label,
            spool_name,
            baud,
        })
    }
}

/// Cached in the spool so that a restart works while the server is away.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SessionFile {
    server: String,
    session_id: i64,
    clock_zero_unix_s: f64,
}

fn session_dir(spool: &Path, session_id: i64) -> PathBuf {
    spool.join(format!("session-{session_id}"))
}

/// Retries `what` with back-off until it succeeds, the server refuses, or stop.
async fn with_retry<T, F, Fut>(what: &str, stop: &AtomicBool, mut attempt: F) -> anyhow::Result<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = anyhow::Result<T>>,
{
    let mut backoff = link::Backoff::new();
    loop {
        match attempt().await {
            Ok(v) => return Ok(v),
            Err(e) if e.downcast_ref::<api::Refused>().is_some() => return Err(e),
            Err(e) => {
                let delay = backoff.delay();
                eprintln!("{what}: {e:#}; retrying in {:.1} s", delay.as_secs_f64());
                let until = tokio::time::Instant::now() + delay;
                while tokio::time::Instant::now() < until {
                    if stop.load(Ordering::Relaxed) {
                        bail!("{what}: stopped");
                    }
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
    }
}

async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    let mut term = match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
        Ok(term) => term,
        Err(_) => {
            let _ = ctrl_c.await;
            return;
        }
    };
    tokio::select! {
        _ = ctrl_c => {}
        _ = term.recv() => {}
    }
}

/// `vibrolab gateway`.
///
/// # Errors
/// Bad arguments, an unusable spool, or a server that refuses the token or session.
pub async fn run(args: GatewayArgs) -> anyhow::Result<ExitCode> {
    let mut seen = std::collections::HashSet::new();
    for port in &args.port {
        if !seen.insert((port.placement.clone(), port.label.clone())) {
            bail!(
                "--port: placement {:?} is given twice{}",
                port.placement,
                match port.label.as_str() {
                    "" => " (label co-located sensors: PATH=PLACEMENT:LABEL)".to_string(),
                    label => format!(" with label {label:?}"),
                }
            );
        }
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        bail!("--rate: must be a positive number of Hz");
    }
    let api = api::Api::new(&args.server, &args.token)?;
    let stop = Arc::new(AtomicBool::new(false));
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    {
        let stop = stop.clone();
        tokio::spawn(async move {
            shutdown_signal().await;
            stop.store(true, Ordering::Relaxed);
            let _ = stop_tx.send(true);
        });
    }

    let dir = session_dir(&args.spool, args.session);
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("--spool: creating {}", dir.display()))?;
    let session_file = dir.join("session.json");
    let cached: Option<SessionFile> = std::fs::read(&session_file)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .filter(|s: &SessionFile| s.server == args.server && s.session_id == args.session);
    let clock_zero = match cached {
        Some(s) => s.clock_zero_unix_s,
        None => {
            let zero = with_retry("reading the session", &stop, || {
                api.session_clock_zero(args.session)
            })
            .await?;
            let doc = SessionFile {
                server: args.server.clone(),
                session_id: args.session,
                clock_zero_unix_s: zero,
            };
            std::fs::write(&session_file, serde_json::to_vec(&doc)?)
                .with_context(|| format!("writing {}", session_file.display()))?;
            zero
        }
    };
    let clock = SessionClock::new(clock_zero);

    let mut threads = Vec::new();
    let mut links = Vec::new();
    let mut statuses = Vec::new();
    for spec in &args.port {
        let (spool, messages) = spool::Spool::open(&dir.join(&spec.spool_name))
            .with_context(|| format!("--spool for {}", spec.name()))?;
        let status = Arc::new(status::PortStatus::new(&spec.name(), &spec.path));
        for message in messages {
            status.log(&message);
        }
        let mut spool = spool;
        let (stream_id, rate_hz) = match (spool.state().stream_id, spool.state().rate_hz) {
            (Some(id), Some(rate)) => (id, rate),
            _ => {
                let stream = with_retry(
                    &format!("finding the {} stream", spec.name()),
                    &stop,
                    || api.stream_for(args.session, &spec.placement, &spec.label, args.rate),
                )
                .await?;
                spool.update(|s| {
                    s.stream_id = Some(stream.id);
                    s.rate_hz = Some(stream.sample_rate_hz);
                })?;
                (stream.id, stream.sample_rate_hz)
            }
        };
        status.log(&format!(
            "stream {stream_id} at {rate_hz} Hz; {} batches waiting in the spool",
            spool.pending()
        ));
        status
            .spooled
            .store(spool.pending() as u64, Ordering::Relaxed);
        let spool = Arc::new(Mutex::new(spool));
        let notify = Arc::new(tokio::sync::Notify::new());
        let task = port::PortTask {
            path: spec.path.clone(),
            baud: spec.baud,
            rate_hz,
            spool: spool.clone(),
            notify: notify.clone(),
            status: status.clone(),
            stop: stop.clone(),
            clock,
        };
        threads.push(
            std::thread::Builder::new()
                .name(format!("port-{}", spec.spool_name))
                .spawn(move || task.run())
                .context("starting a port thread")?,
        );
        links.push(tokio::spawn(
            link::LinkTask {
                api: api.clone(),
                stream_id,
                spool,
                notify,
                status: status.clone(),
                stop: stop_rx.clone(),
            }
            .run(),
        ));
        statuses.push(status);
    }
    let (done_tx, done_rx) = tokio::sync::watch::channel(false);
    let display = tokio::spawn(status::display(statuses, done_rx));
    let mut stop_wait = stop_rx.clone();
    let _ = stop_wait.wait_for(|s| *s).await;
    // Port threads spool their last batch and unfinished line, then end.
    tokio::task::spawn_blocking(move || {
        for thread in threads {
            let _ = thread.join();
        }
    })
    .await
    .context("joining the port threads")?;
    for link in links {
        let _ = tokio::time::timeout(Duration::from_secs(2), link).await;
    }
    let _ = done_tx.send(true);
    let _ = display.await;
    eprintln!(
        "gateway stopped; unacknowledged batches stay in {}",
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn port_specs() {
        let p: PortSpec = "/dev/ttyACM0=drill".parse().unwrap();
        assert_eq!(
            (p.path.as_str(), p.placement.as_str(), p.baud),
            ("/dev/ttyACM0", "handle", 115_200)
        );
        assert_eq!(p.spool_name, "drill");
        assert!(
            "/dev/x=bench_rig"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("unknown placement")
        );
        let p: PortSpec = "/dev/ttyUSB1=elbow@9600".parse().unwrap();
        assert_eq!((p.placement.as_str(), p.baud), ("elbow", 9600));
        assert_eq!(p.label, "");
        let p: PortSpec = "/dev/ttyUSB2=elbow:reference@9600".parse().unwrap();
        assert_eq!(
            (p.placement.as_str(), p.label.as_str(), p.baud),
            ("elbow", "reference", 9600)
        );
        assert_eq!(p.spool_name, "elbow-reference");
        assert!(
            "/dev/x=elbow:"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("no label")
        );
        assert!(
            "/dev/x=elbow:../up"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("label")
        );
        assert!(
            "/dev/ttyACM0"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("PATH=PLACEMENT")
        );
        assert!(
            "/dev/x=knee@fast"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("baud")
        );
        assert!(
            "/dev/x=../etc"
                .parse::<PortSpec>()
                .unwrap_err()
                .contains("placement")
        );
    }
}
