//! Per-port counters and the status display: one line per port, redrawn about
//! once a second on a terminal; plain log lines otherwise.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The serial side of a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PortState {
    /// Not open yet.
    Opening = 0,
    /// Open and reading.
    Open = 1,
    /// Could not be opened or read (unplugged?); retried.
    Error = 2,
    /// Closed at shutdown.
    Closed = 3,
}

/// The server side of a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum LinkState {
    /// First connection attempt.
    Connecting = 0,
    /// Connected, batches flowing.
    Connected = 1,
    /// Lost; reconnecting with back-off.
    Reconnecting = 2,
    /// Stopped at shutdown.
    Stopped = 3,
}

/// Counters of one port, shared by its reader, its link and the display.
#[derive(Debug)]
pub struct PortStatus {
    /// Placement (stream) name.
    pub placement: String,
    /// Serial device path.
    pub path: String,
    port: AtomicU8,
    link: AtomicU8,
    /// Samples parsed.
    pub samples: AtomicU64,
    /// Batches sent (resends included).
    pub sent: AtomicU64,
    /// Batches acknowledged by the server.
    pub acked: AtomicU64,
    /// Batches in the spool, not yet acknowledged.
    pub spooled: AtomicU64,
    /// Lines rejected by the parser.
    pub rejected: AtomicU64,
    last_error: Mutex<String>,
}

impl PortStatus {
    /// Fresh counters.
    pub fn new(placement: &str, path: &str) -> Self {
        Self {
            placement: placement.to_string(),
            path: path.to_string(),
            port: AtomicU8::new(PortState::Opening as u8),
            link: AtomicU8::new(LinkState::Connecting as u8),
            samples: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            acked: AtomicU64::new(0),
            spooled: AtomicU64::new(0),
            rejected: AtomicU64::new(0),
            last_error: Mutex::new(String::new()),
        }
    }

    /// Sets the serial state, logging a change (with `why` for errors).
    pub fn set_port(&self, state: PortState, why: &str) {
        let old = self.port.swap(state as u8, Ordering::Relaxed);
        if !why.is_empty() {
            *self.last_error.lock().unwrap_or_else(|e| e.into_inner()) = why.to_string();
        }
        if old != state as u8 {
            self.log(&format!("port {}{}", port_name(state), suffix(why)));
        }
    }

    /// Sets the server state, logging a change.
    pub fn set_link(&self, state: LinkState, why: &str) {
        let old = self.link.swap(state as u8, Ordering::Relaxed);
        if state == LinkState::Connected {
            self.last_error
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clear();
        }
        if !why.is_empty() {
            *self.last_error.lock().unwrap_or_else(|e| e.into_inner()) = why.to_string();
        }
        if old != state as u8 {
            self.log(&format!("server {}{}", link_name(state), suffix(why)));
        }
    }

    /// A one-off event line for this port.
    pub fn log(&self, message: &str) {
        eprintln!(
            "{} {} {}: {message}",
            chrono::Utc::now().format("%H:%M:%S%.3f"),
            self.placement,
            self.path
        );
    }

    fn line(&self, rate: f64) -> String {
        let port = self.port.load(Ordering::Relaxed);
        let link = self.link.load(Ordering::Relaxed);
        let state = if port == PortState::Error as u8 {
            "port-error"
        } else if link == LinkState::Connected as u8 {
            "connected"
        } else if link == LinkState::Connecting as u8 {
            "connecting"
        } else if link == LinkState::Reconnecting as u8 {
            "reconnecting"
        } else {
            "stopped"
        };
        let mut line = format!(
            "{:<10} {:<16} {:<12} {:>7.1} samples/s  sent {:>6}  acked {:>6}  spooled {:>5}  rejected {:>4}",
            self.placement,
            self.path,
            state,
            rate,
            self.sent.load(Ordering::Relaxed),
            self.acked.load(Ordering::Relaxed),
            self.spooled.load(Ordering::Relaxed),
            self.rejected.load(Ordering::Relaxed),
        );
        if state != "connected" {
            let error = self.last_error.lock().unwrap_or_else(|e| e.into_inner());
            if !error.is_empty() {
                line.push_str("  (");
                line.push_str(&error.chars().take(60).collect::<String>());
                line.push(')');
            }
        }
        line
    }
}

fn port_name(state: PortState) -> &'static str {
    match state {
        PortState::Opening => "opening",
        PortState::Open => "open",
        PortState::Error => "error",
        PortState::Closed => "closed",
    }
}

fn link_name(state: LinkState) -> &'static str {
    match state {
        LinkState::Connecting => "connecting",
        LinkState::Connected => "connected",
        LinkState::Reconnecting => "reconnecting",
        LinkState::Stopped => "stopped",
    }
}

fn suffix(why: &str) -> String {
    if why.is_empty() {
        String::new()
    } else {
        format!(": {why}")
    }
}

/// Prints the status of every port until `stop` fires: redrawn in place every
/// second on a terminal, one log line per port every `LOG_EVERY` otherwise.
pub async fn display(
    ports: Vec<std::sync::Arc<PortStatus>>,
    mut stop: tokio::sync::watch::Receiver<bool>,
) {
    const LOG_EVERY: Duration = Duration::from_secs(10);
    let tty = std::io::stdout().is_terminal();
    let mut last: Vec<u64> = ports
        .iter()
        .map(|p| p.samples.load(Ordering::Relaxed))
        .collect();
    let mut at = Instant::now();
    let mut logged = Instant::now();
    let mut drawn = false;
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = stop.changed() => break,
        }
        let elapsed = at.elapsed().as_secs_f64().max(1e-3);
        at = Instant::now();
        let lines: Vec<String> = ports
            .iter()
            .zip(&mut last)
            .map(|(p, last)| {
                let now = p.samples.load(Ordering::Relaxed);
                let rate = now.saturating_sub(*last) as f64 / elapsed;
                *last = now;
                p.line(rate)
            })
            .collect();
        let mut out = std::io::stdout().lock();
        if tty {
            if drawn {
                let _ = write!(out, "\x1b[{}A", lines.len());
            }
            for line in &lines {
                let _ = writeln!(out, "\x1b[2K{line}");
            }
            drawn = true;
        } else if logged.elapsed() >= LOG_EVERY {
            logged = Instant::now();
            for line in &lines {
                let _ = writeln!(out, "{} {line}", chrono::Utc::now().format("%H:%M:%S"));
            }
        }
        let _ = out.flush();
    }
    let mut out = std::io::stdout().lock();
    for p in &ports {
        let _ = writeln!(out, "final {}", p.line(0.0));
    }
}
