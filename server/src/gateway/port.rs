//! One serial port: a blocking thread that reads the port, parses the lines,
//! gives the samples their times on the session clock, and spools batches.
//!
//! One thread does the reading, parsing and spooling: the serial read is the
//! only thing that blocks for long, it has a short timeout so batches are cut
//! on time, and while a batch is fsynced the kernel's serial buffer holds the
//! next bytes (a few ms at 115 200 baud is a few hundred bytes).

use std::io::{ErrorKind, Read};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use analysis::units::SampleRate;

use super::SessionClock;
use super::spool::Spool;
use super::status::{PortState, PortStatus};
use crate::ingest::parse::{FirstLinePolicy, FormatChoice, ParseOptions, Parser, TakenSamples};
use crate::ingest::protocol::{self, BatchFrame};

/// A batch is cut after this long …
pub const BATCH_INTERVAL: Duration = Duration::from_millis(200);
/// … or at this many samples.
pub const BATCH_SAMPLES: usize = 4096;
/// Serial read timeout.
const READ_TIMEOUT: Duration = Duration::from_millis(50);
/// Wait before reopening a port that failed.
const REOPEN_AFTER: Duration = Duration::from_secs(1);
/// Bytes without a line end kept back before they are parsed anyway.
const MAX_CARRY: usize = 4096;

/// What a port thread needs.
pub struct PortTask {
    /// Device path.
    pub path: String,
    /// Baud rate.
    pub baud: u32,
    /// Nominal sample rate of the stream (Hz).
    pub rate_hz: f64,
    /// The stream's spool.
    pub spool: Arc<Mutex<Spool>>,
    /// Woken after each spooled batch.
    pub notify: Arc<tokio::sync::Notify>,
    /// Counters.
    pub status: Arc<PortStatus>,
    /// Set at shutdown.
    pub stop: Arc<AtomicBool>,
    /// The session clock shared by all ports.
    pub clock: SessionClock,
}

/// The time base of one stream: sample times on the session clock.
///
/// A segment (the port opened, the board reset) is anchored at the arrival
/// time of its first sample, but never before the previous sample plus one
/// period, so times only increase (also across gateway restarts: the last time
/// is kept in the spool). Within a segment, sample `k` is at
/// `anchor + k / nominal rate`, or `anchor + (device time − device time at the
/// anchor)` when the sketch prints a timestamp.
#[derive(Debug)]
pub struct Timebase {
    period_s: f64,
    last_t_s: Option<f64>,
    anchor: Option<Anchor>,
}

#[derive(Debug, Clone, Copy)]
struct Anchor {
    t_s: f64,
    count: u64,
    device_s: Option<f64>,
}

impl Timebase {
    /// A time base at `rate_hz`, continuing after `last_t_s`.
    pub fn new(rate_hz: f64, last_t_s: Option<f64>) -> Self {
        Self {
            period_s: 1.0 / rate_hz,
            last_t_s,
            anchor: None,
        }
    }

    /// Starts a new segment at the next sample.
    pub fn restart(&mut self) {
        self.anchor = None;
    }

    /// True when the next sample starts a segment (a jump in time).
    pub fn at_segment_start(&self) -> bool {
        self.anchor.is_none()
    }

    /// The time of the next sample, which arrived at `arrival_s` and, if the
    /// format prints one, has device time `device_s`.
    pub fn next(&mut self, arrival_s: f64, device_s: Option<f64>) -> f64 {
        let earliest = self
            .last_t_s
            .map_or(f64::NEG_INFINITY, |t| t + self.period_s);
        let anchor = self.anchor.get_or_insert(Anchor {
            t_s: arrival_s.max(earliest),
            count: 0,
            device_s,
        });
        let t = match (anchor.device_s, device_s) {
            (Some(d0), Some(d)) => anchor.t_s + (d - d0),
            _ => anchor.t_s + anchor.count as f64 * self.period_s,
        };
        anchor.count += 1;
        self.last_t_s = Some(t);
        t
    }
}

/// Samples being gathered into the next batch.
#[derive(Debug, Default)]
struct Pending {
    t_s: Vec<f64>,
    counts: Vec<[i32; 3]>,
    quantum_m_s2: f64,
    started: Option<Instant>,
}

impl Pending {
    fn frame(&mut self, period_s: f64) -> Option<BatchFrame> {
        if self.counts.is_empty() {
            return None;
        }
        let n = self.t_s.len();
        let t0_s = self.t_s[0];
        // Within a segment the nominal-rate times are exactly t0 + i·period; with
        // device times the batch gets their mean step (see docs/gateway.md).
        let dt_s = if n > 1 {
            let step = (self.t_s[n - 1] - t0_s) / (n - 1) as f64;
            if step > 0.0 && step.is_finite() {
                step
            } else {
                period_s
            }
        } else {
            period_s
        };
        let frame = BatchFrame {
            seq: 0,
            t0_s,
            dt_s,
            quantum_m_s2: self.quantum_m_s2,
            counts: std::mem::take(&mut self.counts),
        };
        self.t_s.clear();
        self.started = None;
        Some(frame)
    }
}

/// Turns parsed samples into spooled batches.
struct Batcher {
    timebase: Timebase,
    pending: Pending,
    period_s: f64,
}

impl Batcher {
    fn push(&mut self, taken: &TakenSamples, now_s: f64, out: &mut Vec<BatchFrame>) {
        let mut starts = taken.segment_starts.iter().map(|(i, _)| *i).peekable();
        for i in 0..taken.len() {
            if starts.peek() == Some(&i) {
                starts.next();
                self.timebase.restart();
            }
            if self.timebase.at_segment_start()
                || self.pending.counts.len() >= BATCH_SAMPLES.min(protocol::MAX_BATCH_SAMPLES)
            {
                out.extend(self.pending.frame(self.period_s));
            }
            let q = taken.quantum_m_s2;
            if !self.pending.counts.is_empty() && self.pending.quantum_m_s2 != q {
                out.extend(self.pending.frame(self.period_s));
            }
            let arrival = taken
                .arrival_s
                .as_ref()
                .and_then(|a| a.get(i).copied())
                .unwrap_or(now_s);
            let device = taken.device_s.as_ref().map(|d| d[i]);
            let t = self.timebase.next(arrival, device);
            let count = |v: f64| (v / q).round() as i32;
            self.pending.quantum_m_s2 = q;
            self.pending.started.get_or_insert_with(Instant::now);
            self.pending.t_s.push(t);
            self.pending.counts.push([
                count(taken.x_m_s2[i]),
                count(taken.y_m_s2[i]),
                count(taken.z_m_s2[i]),
            ]);
        }
    }

    fn due(&self) -> bool {
        self.pending
            .started
            .is_some_and(|s| s.elapsed() >= BATCH_INTERVAL)
    }
}

/// Everything up to and including the last line end of `bytes`, and the rest.
fn split_at_line_end(bytes: &[u8]) -> (&[u8], &[u8]) {
    match bytes.iter().rposition(|&b| b == b'\n' || b == b'\r') {
        Some(end) => bytes.split_at(end + 1),
        None => (&[], bytes),
    }
}

impl PortTask {
    /// Runs until `stop` is set: opens the port (retrying while it fails), reads, spools.
    pub fn run(self) {
        let (last_t_s, format, mut carry) = {
            let spool = self.spool.lock().unwrap_or_else(|e| e.into_inner());
            let state = spool.state();
            (state.last_t_s, state.format, state.carry.clone())
        };
        let mut batcher = Batcher {
            timebase: Timebase::new(self.rate_hz, last_t_s),
            pending: Pending::default(),
            period_s: 1.0 / self.rate_hz,
        };
        let mut format = format;
        while !self.stop.load(Ordering::Relaxed) {
            let port = serialport::new(&self.path, self.baud)
                .timeout(READ_TIMEOUT)
                .open();
            let mut port = match port {
                Ok(port) => port,
                Err(e) => {
                    self.status.set_port(PortState::Error, &e.to_string());
                    self.pause(REOPEN_AFTER);
                    continue;
                }
            };
            self.status.set_port(PortState::Open, "");
            let mut parser = Parser::new(ParseOptions {
                format: format.map_or(FormatChoice::Auto, FormatChoice::Fixed),
                nominal_rate: SampleRate::new(self.rate_hz).ok(),
                first_line: FirstLinePolicy::Auto,
                ..Default::default()
            });
            batcher.timebase.restart();
            // Bytes of a line cut by the last clean shutdown come first.
            let mut tail = std::mem::take(&mut carry);
            let mut buf = vec![0u8; 4096];
            let failure = loop {
                if self.stop.load(Ordering::Relaxed) {
                    break None;
                }
                match port.read(&mut buf) {
                    Ok(n) => {
                        tail.extend_from_slice(&buf[..n]);
                        let now = self.clock.now_s();
                        let rest = split_at_line_end(&tail).1.len();
                        let fed = if rest > MAX_CARRY {
                            tail.len()
                        } else {
                            tail.len() - rest
                        };
                        if fed > 0 {
                            parser.feed_at(&tail[..fed], now);
                            tail.drain(..fed);
                        }
                    }
                    Err(e)
                        if e.kind() == ErrorKind::TimedOut
                            || e.kind() == ErrorKind::Interrupted => {}
                    Err(e) => break Some(e.to_string()),
                }
                self.absorb(&mut parser, &mut batcher, false);
                if format.is_none() && parser.format().is_some() {
                    format = parser.format();
                    let mut spool = self.spool.lock().unwrap_or_else(|e| e.into_inner());
                    if let Err(e) = spool.update(|s| s.format = format) {
                        self.status.log(&format!("saving the detected format: {e}"));
                    }
                }
            };
            drop(port);
            // The parser's held or undetected lines belong to this opening.
            self.absorb(&mut parser, &mut batcher, true);
            self.spool_batch(&mut batcher);
            match failure {
                Some(why) => {
                    self.status.set_port(PortState::Error, &why);
                    // A line cut by the failure is not completed by the next opening.
                    tail.clear();
                    self.pause(REOPEN_AFTER);
                }
                None => carry = tail,
            }
        }
        let mut spool = self.spool.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = spool.update(|s| s.carry = carry) {
            self.status.log(&format!("saving the unfinished line: {e}"));
        }
        self.status.set_port(PortState::Closed, "");
    }

    /// Takes the parsed samples into the batcher and spools finished batches
    /// (all of them when `last`).
    fn absorb(&self, parser: &mut Parser, batcher: &mut Batcher, last: bool) {
        let taken = if last {
            parser.take_samples_final()
        } else {
            parser.take_samples()
        };
        self.status
            .rejected
            .fetch_add(taken.rejected.len() as u64, Ordering::Relaxed);
        self.status
            .samples
            .fetch_add(taken.len() as u64, Ordering::Relaxed);
        let mut frames = Vec::new();
        batcher.push(&taken, self.clock.now_s(), &mut frames);
        if last || batcher.due() {
            frames.extend(batcher.pending.frame(batcher.period_s));
        }
        for frame in frames {
            self.spool_frame(frame);
        }
    }

    fn spool_batch(&self, batcher: &mut Batcher) {
        if let Some(frame) = batcher.pending.frame(batcher.period_s) {
            self.spool_frame(frame);
        }
    }

    fn spool_frame(&self, frame: BatchFrame) {
        let mut frame = Some(frame);
        while let Some(f) = frame.take() {
            let result = {
                let mut spool = self.spool.lock().unwrap_or_else(|e| e.into_inner());
                let result = spool.append(f.clone());
                self.status
                    .spooled
                    .store(spool.pending() as u64, Ordering::Relaxed);
                result
            };
            match result {
                Ok(_) => self.notify.notify_one(),
                Err(e) => {
                    // A full or failing disk: keep the batch and retry, the
                    // serial buffer meanwhile fills (and then drops) on its own.
                    self.status
                        .log(&format!("spooling a batch failed: {e}; retrying"));
                    std::thread::sleep(Duration::from_millis(500));
                    frame = Some(f);
                    if self.stop.load(Ordering::Relaxed) {
                        self.status
                            .log("shutting down with a batch that could not be spooled");
                        return;
                    }
                }
            }
        }
    }

    fn pause(&self, how_long: Duration) {
        let until = Instant::now() + how_long;
        while Instant::now() < until && !self.stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_times_continue_and_never_go_back() {
        let mut tb = Timebase::new(100.0, None);
        assert_eq!(tb.next(5.0, None), 5.0);
        assert!((tb.next(5.5, None) - 5.01).abs() < 1e-12);
        // A reopened port whose first sample arrives "earlier" than the time base
        // ran (the nominal rate was too slow) continues after the last sample.
        tb.restart();
        assert!((tb.next(4.0, None) - 5.02).abs() < 1e-12);
        tb.restart();
        assert_eq!(tb.next(9.0, None), 9.0);
        // Restarted gateway: the spool's last time is the floor.
        let mut tb = Timebase::new(100.0, Some(20.0));
        assert!((tb.next(3.0, None) - 20.01).abs() < 1e-12);
    }

    #[test]
    fn device_times_keep_their_steps() {
        let mut tb = Timebase::new(400.0, None);
        assert_eq!(tb.next(10.0, Some(1.000)), 10.0);
        assert!((tb.next(10.3, Some(1.003)) - 10.003).abs() < 1e-12);
        assert!((tb.next(10.3, Some(1.005)) - 10.005).abs() < 1e-12);
    }

    #[test]
    fn only_whole_lines_are_parsed() {
        assert_eq!(
            split_at_line_end(b"a\r\nb\r\nc"),
            (&b"a\r\nb\r\n"[..], &b"c"[..])
        );
        assert_eq!(split_at_line_end(b"abc"), (&b""[..], &b"abc"[..]));
        assert_eq!(split_at_line_end(b"a\r"), (&b"a\r"[..], &b""[..]));
    }

    #[test]
    fn batches_break_at_a_reset_and_keep_every_sample() {
        let mut text = String::from("Accelerometer Test\r\n");
        for i in 0..30 {
            text.push_str(&format!(
                "X: {:.2}  Y: -3.33  Z: 10.16  m/s^2 \r\n",
                f64::from(i) * 0.01
            ));
        }
        text.push_str("Accelerometer Test\r\n");
        for i in 0..20 {
            text.push_str(&format!(
                "X: {:.2}  Y: 1.00  Z: 9.81  m/s^2 \r\n",
                f64::from(i) * -0.5
            ));
        }
        let mut parser = Parser::new(ParseOptions {
            nominal_rate: SampleRate::new(100.0).ok(),
            ..Default::default()
        });
        parser.feed_at(text.as_bytes(), 50.0);
        let taken = parser.take_samples_final();
        assert_eq!(taken.len(), 50);
        let mut batcher = Batcher {
            timebase: Timebase::new(100.0, None),
            pending: Pending::default(),
            period_s: 0.01,
        };
        let mut frames = Vec::new();
        batcher.push(&taken, 50.0, &mut frames);
        frames.extend(batcher.pending.frame(0.01));
        // The reset re-anchors: a new batch, after the last sample of the first.
        assert_eq!(
            frames.iter().map(|f| f.counts.len()).collect::<Vec<_>>(),
            [30, 20]
        );
        assert_eq!(frames[0].counts[29], [29, -333, 1016]);
        assert_eq!(frames[1].counts[3], [-150, 100, 981]);
        assert!((frames[0].t0_s - 50.0).abs() < 1e-12);
        assert!((frames[1].t0_s - 50.30).abs() < 1e-9, "{}", frames[1].t0_s);
    }
}
