//! How far the analyses being computed are: every stored analysis that reads a
//! stream's chunks registers here while it runs and counts the samples its passes
//! over the values have read ([`crate::analyses::stored::StoredStream::with_progress`]);
//! `GET /streams/{id}/progress` lists them, and the UI shows a computing card's
//! percentage from it. An hour at 1 kHz is computed in a fraction of a second; an
//! 8-hour shift at 3.2 kHz takes several, which is when it matters.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde::Serialize;
use utoipa::ToSchema;

/// The analyses running now.
#[derive(Debug, Default)]
pub struct ProgressBoard {
    next: AtomicU64,
    running: Mutex<HashMap<u64, Running>>,
}

#[derive(Debug)]
struct Running {
    stream_id: i64,
    analysis: String,
    samples_per_pass: u64,
    started: Instant,
    read: Arc<AtomicU64>,
}

/// One running analysis, as `GET /streams/{id}/progress` shows it.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Progress {
    /// What is computed (`exposure`, `spectrum`, `third_octave`, …).
    pub analysis: String,
    /// Samples read so far by its passes over the values (a pass reads the stream
    /// once; the exposure makes one, after planning from the chunks' times).
    pub samples_read: u64,
    /// Samples of the stream, read once per pass.
    pub samples_per_pass: u64,
    /// How far the current pass over the values is, 0 to 1.
    pub fraction: f64,
    /// Seconds since it started.
    pub elapsed_s: f64,
}

/// A registered analysis: counts what it reads, and leaves the board when dropped.
#[derive(Debug)]
pub struct Tracker {
    board: Arc<ProgressBoard>,
    id: u64,
    read: Arc<AtomicU64>,
}

impl Tracker {
    /// The counter its stream adds the samples it reads to.
    pub fn counter(&self) -> Arc<AtomicU64> {
        self.read.clone()
    }
}

impl Drop for Tracker {
    fn drop(&mut self) {
        self.board.lock().remove(&self.id);
    }
}

impl ProgressBoard {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, Running>> {
        // A panic while holding the lock leaves a map that is still consistent.
        self.running.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Registers `analysis` of stream `stream_id` (`samples` long) until the
    /// tracker is dropped.
    pub fn start(self: &Arc<Self>, stream_id: i64, analysis: &str, samples: u64) -> Tracker {
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        let read = Arc::new(AtomicU64::new(0));
        self.lock().insert(
            id,
            Running {
                stream_id,
                analysis: analysis.to_string(),
                samples_per_pass: samples,
                started: Instant::now(),
                read: read.clone(),
            },
        );
        Tracker {
            board: self.clone(),
            id,
            read,
        }
    }

    /// The analyses of stream `stream_id` running now, oldest first.
    pub fn of_stream(&self, stream_id: i64) -> Vec<Progress> {
        let mut running: Vec<(Instant, Progress)> = self
            .lock()
            .values()
            .filter(|r| r.stream_id == stream_id)
            .map(|r| {
                let read = r.read.load(Ordering::Relaxed);
                let per_pass = r.samples_per_pass.max(1);
                let fraction = if read > 0 && read % per_pass == 0 {
                    1.0
                } else {
                    (read % per_pass) as f64 / per_pass as f64
                };
                (
                    r.started,
                    Progress {
                        analysis: r.analysis.clone(),
                        samples_read: read,
                        samples_per_pass: r.samples_per_pass,
                        fraction,
                        elapsed_s: r.started.elapsed().as_secs_f64(),
                    },
                )
            })
            .collect();
        running.sort_by_key(|(started, _)| *started);
        running.into_iter().map(|(_, p)| p).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_analysis_is_listed_while_it_runs_with_what_it_has_read() {
        let board = Arc::new(ProgressBoard::default());
        let tracker = board.start(7, "exposure", 1000);
        let other = board.start(8, "spectrum", 10);
        tracker.counter().fetch_add(250, Ordering::Relaxed);
        let listed = board.of_stream(7);
        assert_eq!(listed.len(), 1);
        assert_eq!(
            (listed[0].analysis.as_str(), listed[0].samples_read),
            ("exposure", 250)
        );
        assert!((listed[0].fraction - 0.25).abs() < 1e-12);
        tracker.counter().fetch_add(750, Ordering::Relaxed);
        assert_eq!(board.of_stream(7)[0].fraction, 1.0);
        drop(tracker);
        assert!(board.of_stream(7).is_empty());
        assert_eq!(board.of_stream(8).len(), 1);
        drop(other);
        assert!(board.lock().is_empty());
    }
}
