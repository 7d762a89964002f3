//! From sample times to contiguous segments on uniform grids.
//!
//! An Arduino capture is not one uniformly sampled record: the sketch stalls
//! (the timestamps jump), the board resets (time goes back), lines are lost or
//! printed twice, and the printed stamps jitter (integer `millis()`, seconds
//! printed with too few digits, host arrival times batched by USB). Every
//! analysis therefore works on a [`SegmentPlan`]: a sequence of segments, each
//! contiguous, each with its own fitted rate, each later weighted on its own
//! (filters start from rest at every segment start).
//!
//! ## Method (per capture, stated in every result)
//!
//! ```text
//! d_i = t_{i+1} − t_i                       intervals
//! reset:  d_i < 0                           (time goes back: a new clock)
//! m     = median of the positive d_i        (per reset-free stretch)
//! pause:  d_i > PAUSE_FACTOR · m            (PAUSE_FACTOR = 5)
//! ```
//!
//! Inside each stretch between pauses and resets, with T₀ = span / (n − 1) and
//! z = the fraction of intervals ≤ 0:
//!
//! - **Stamps finer than the sampling** (z ≤ 5 %, and the assignment below
//!   repairs at most 5 % of the samples): each sample is
//!   given the grid index k_i nearest to its stamp, tracking the least-squares
//!   line t = a + b·k of the indices given so far, so stamp jitter never
//!   accumulates. A sample on the index of the one before it is a duplicate and
//!   is dropped; an index that receives no sample (a lost line) is filled by
//!   linear interpolation between its neighbours. Values are not resampled:
//!   the jitter of such stamps is the quantisation of the printed clock, not of
//!   the sampling (the ADXL345 samples on its own oscillator), so moving values
//!   by it would add error.
//! - **Stamps coarser than the sampling** (z > 5 %, or more repairs: `%.6g`
//!   seconds, `millis()` above 1 kHz, host arrival times batched by USB): the
//!   samples are taken as consecutive, k_i = i, and reported as
//!   [`GridMethod::Consecutive`] with the stamps' resolution.
//!
//! Then, per segment, the rate is 1/b of the least-squares fit of t against k
//! (never the first and last stamps alone), the start is a, the jitter the
//! r.m.s. residual, and the duration N/fs with N the grid samples.
//!
//! Sources: the failure modes are those of `docs/sensors/formats.md` (§8: a
//! reset restarts the timing, the gap is not bridged); the least-squares rate
//! is the standard estimator of a clock's frequency from time stamps.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// An interval longer than this many typical intervals ends a segment (a pause).
pub const PAUSE_FACTOR: f64 = 5.0;
/// Above this fraction of non-increasing intervals the stamps are too coarse
/// for index assignment: samples are taken as consecutive.
pub const COARSE_ZERO_FRACTION: f64 = 0.05;
/// Above this fraction of samples lost or duplicated, an index assignment is
/// taken as a sign of stamps too coarse for it: samples are taken as consecutive.
pub const MAX_REPAIRED_FRACTION: f64 = 0.05;
/// Grid indices assigned before the running fit's slope replaces the mean interval.
const SLOPE_FIT_MIN_POINTS: f64 = 64.0;

/// Why a segment starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentCause {
    /// The first sample of the record.
    RecordStart,
    /// The time stamps jumped forward by more than [`PAUSE_FACTOR`] intervals.
    Pause,
    /// The time stamps went back: the clock restarted (a board reset).
    ClockReset,
}

/// How a segment's samples were put on its uniform grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GridMethod {
    /// Each sample at the grid index nearest its stamp; lost samples filled by
    /// linear interpolation, duplicates dropped.
    NearestIndex,
    /// Stamps too coarse to place samples: taken as consecutive.
    Consecutive,
}

/// One contiguous stretch of a record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeSegment {
    /// Index of its first input sample.
    pub start_index: usize,
    /// One past its last input sample.
    pub end_index: usize,
    /// Fitted time of its first grid sample, s (on the input's clock).
    pub start_s: f64,
    /// Fitted sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples on its grid (input samples − duplicates + filled).
    pub samples: usize,
    /// Grid samples filled by interpolation (lost lines).
    pub filled: usize,
    /// Input samples dropped as duplicates of the one before.
    pub duplicates: usize,
    /// r.m.s. residual of the stamps about the fitted line, s.
    pub jitter_s: f64,
    /// The smallest positive interval between stamps, s (their quantum when the
    /// stamps are coarser than the sampling).
    pub stamp_resolution_s: f64,
    /// How the samples were placed.
    pub method: GridMethod,
    /// Why it starts.
    pub cause: SegmentCause,
    /// Gap from the previous segment's end to this start, s (`None` for the first,
    /// negative after a reset).
    pub gap_s: Option<f64>,
    /// Grid index of each input sample when it is not simply its position.
    #[serde(skip)]
    grid_index: Option<Vec<u32>>,
}

impl TimeSegment {
    /// The input samples of `range` taken as consecutive grid samples from
    /// `start_s` at `sample_rate_hz`, nothing repaired (what `fit` refines).
    fn consecutive(
        range: std::ops::Range<usize>,
        start_s: f64,
        sample_rate_hz: f64,
        cause: SegmentCause,
    ) -> Self {
        Self {
            start_index: range.start,
            end_index: range.end,
            start_s,
            sample_rate_hz,
            samples: range.len(),
            filled: 0,
            duplicates: 0,
            jitter_s: 0.0,
            stamp_resolution_s: 0.0,
            method: GridMethod::Consecutive,
            cause,
            gap_s: None,
            grid_index: None,
        }
    }

    /// Duration N / fs of its grid, s.
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / self.sample_rate_hz
    }

    /// Input samples it covers.
    pub fn input_len(&self) -> usize {
        self.end_index - self.start_index
    }

    /// The segment's values of one axis on its uniform grid: `values` is the
    /// whole record's axis (the same indexing as the times it was planned from).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `values` is shorter than the plan's record.
    pub fn gridded(&self, values: &[f64]) -> Result<Vec<f64>> {
        if values.len() < self.end_index {
            return Err(Error::DimensionMismatch {
                parameter: "values".into(),
                expected: format!("at least {} samples", self.end_index),
                got: format!("{} samples", values.len()),
            });
        }
        let input = &values[self.start_index..self.end_index];
        let Some(index) = &self.grid_index else {
            return Ok(input.to_vec());
        };
        let mut out = Vec::with_capacity(self.samples);
        let mut previous: Option<(u32, f64)> = None;
        for (&k, &v) in index.iter().zip(input) {
            match previous {
                Some((pk, _)) if k == pk => continue, // duplicate: the first is kept
                Some((pk, pv)) => {
                    let steps = f64::from(k - pk);
                    for j in 1..(k - pk) {
                        out.push(pv + (v - pv) * f64::from(j) / steps);
                    }
                }
                None => {}
            }
            out.push(v);
            previous = Some((k, v));
        }
        Ok(out)
    }
}

/// The segments of a record, in time order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SegmentPlan {
    /// The segments.
    pub segments: Vec<TimeSegment>,
}

impl SegmentPlan {
    /// Total grid samples.
    pub fn samples(&self) -> usize {
        self.segments.iter().map(|s| s.samples).sum()
    }

    /// Sum of the segments' durations, s.
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(TimeSegment::duration_s).sum()
    }

    /// The longest segment (by duration).
    pub fn longest(&self) -> Option<&TimeSegment> {
        self.segments
            .iter()
            .max_by(|a, b| a.duration_s().total_cmp(&b.duration_s()))
    }

    /// A plan of one uniform segment of `n` samples at `sample_rate_hz` from 0 s
    /// (a record without time stamps).
    pub fn uniform(n: usize, sample_rate_hz: f64) -> Self {
        Self {
            segments: vec![TimeSegment::consecutive(
                0..n,
                0.0,
                sample_rate_hz,
                SegmentCause::RecordStart,
            )],
        }
    }
}

/// Splits a record's sample times into segments and fits each one's rate (see
/// the module docs for the method).
///
/// `t_s`: one time per sample, s, on any clock (device or host). Segments of a
/// single sample are kept and get `fallback_rate_hz` (or the rate of the
/// nearest longer segment).
///
/// # Errors
/// [`Error::InsufficientData`] (`t_s`) for fewer than 2 samples;
/// [`Error::NonFinite`] (`t_s`); [`Error::InvalidParameter`] (`t_s`) when no
/// segment has two distinct times (no rate can be measured).
pub fn plan_segments(t_s: &[f64]) -> Result<SegmentPlan> {
    if t_s.len() < 2 {
        return Err(Error::InsufficientData {
            parameter: "t_s".into(),
            needed: 2,
            got: t_s.len(),
        });
    }
    crate::signal::check_finite("t_s", t_s)?;
    let mut segments = Vec::new();
    for (stretch, cause) in split(t_s) {
        let mut seg = fit(t_s, stretch, cause);
        seg.gap_s = segments
            .last()
            .map(|p: &TimeSegment| seg.start_s - (p.start_s + p.duration_s()));
        segments.push(seg);
    }
    // One-sample segments have no interval of their own: borrow a neighbour's rate.
    let measured: Vec<(usize, f64)> = segments
        .iter()
        .enumerate()
        .filter(|(_, s)| s.input_len() > 1 && s.sample_rate_hz.is_finite())
        .map(|(i, s)| (i, s.sample_rate_hz))
        .collect();
    if measured.is_empty() {
        return Err(Error::invalid(
            "t_s",
            "the time stamps never advance: no sample rate can be measured",
        ));
    }
    for (i, seg) in segments.iter_mut().enumerate() {
        if seg.input_len() <= 1 || !seg.sample_rate_hz.is_finite() {
            let nearest = measured
                .iter()
                .min_by_key(|(j, _)| j.abs_diff(i))
                .map(|(_, r)| *r)
                .unwrap_or(1.0);
            seg.sample_rate_hz = nearest;
        }
    }
    Ok(SegmentPlan { segments })
}

/// Ranges of samples between resets and pauses, with the cause of each start.
fn split(t_s: &[f64]) -> Vec<(std::ops::Range<usize>, SegmentCause)> {
    // Reset-free stretches first: their typical interval sets the pause threshold.
    let mut stretches = Vec::new();
    let mut start = 0;
    let mut cause = SegmentCause::RecordStart;
    for i in 1..t_s.len() {
        if t_s[i] < t_s[i - 1] {
            stretches.push((start..i, cause));
            start = i;
            cause = SegmentCause::ClockReset;
        }
    }
    stretches.push((start..t_s.len(), cause));
    let mut out = Vec::new();
    for (range, cause) in stretches {
        let typical = median_positive_interval(&t_s[range.clone()]);
        let mut start = range.start;
        let mut cause = cause;
        if let Some(m) = typical {
            for i in range.start + 1..range.end {
                if t_s[i] - t_s[i - 1] > PAUSE_FACTOR * m {
                    out.push((start..i, cause));
                    start = i;
                    cause = SegmentCause::Pause;
                }
            }
        }
        out.push((start..range.end, cause));
    }
    out
}

fn median_positive_interval(t: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Running least-squares line t = a + b·k.
#[derive(Debug, Default, Clone, Copy)]
struct LineFit {
    n: f64,
    sk: f64,
    st: f64,
    skk: f64,
    skt: f64,
}

impl LineFit {
    fn push(&mut self, k: f64, t: f64) {
        self.n += 1.0;
        self.sk += k;
        self.st += t;
        self.skk += k * k;
        self.skt += k * t;
    }

    /// (a, b), or `None` with fewer than two distinct k.
    fn line(&self) -> Option<(f64, f64)> {
        let det = self.n * self.skk - self.sk * self.sk;
        if self.n < 2.0 || det <= 0.0 {
            return None;
        }
        let b = (self.n * self.skt - self.sk * self.st) / det;
        let a = (self.st - b * self.sk) / self.n;
        Some((a, b))
    }
}

fn fit(t_s: &[f64], range: std::ops::Range<usize>, cause: SegmentCause) -> TimeSegment {
    let t = &t_s[range.clone()];
    let n = t.len();
    let mut seg = TimeSegment::consecutive(range, t[0], f64::NAN, cause);
    let span = t[n - 1] - t[0];
    if n < 2 || span <= 0.0 {
        return seg;
    }
    let t0 = span / (n - 1) as f64;
    let resolution = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let non_increasing = t.windows(2).filter(|w| w[1] <= w[0]).count();
    seg.stamp_resolution_s = resolution;
    let coarse = non_increasing as f64 > COARSE_ZERO_FRACTION * (n - 1) as f64;
    let assigned = if coarse { None } else { assign_indices(t, t0) };
    let mut line = LineFit::default();
    match assigned {
        Some(assignment) => {
            seg.method = GridMethod::NearestIndex;
            seg.duplicates = assignment.duplicates;
            seg.filled = assignment.filled;
            seg.samples = assignment.samples;
            line = assignment.line;
            if seg.filled > 0 || seg.duplicates > 0 {
                seg.grid_index = Some(assignment.index);
            }
        }
        None => {
            for (i, v) in t.iter().enumerate() {
                line.push(i as f64, v - t[0]);
            }
        }
    }
    let Some((a, b)) = line.line().filter(|(_, b)| *b > 0.0) else {
        return seg;
    };
    // Residual r.m.s. about the fitted line.
    let mut sum_sq = 0.0;
    let mut count = 0.0;
    match &seg.grid_index {
        Some(index) => {
            let mut previous = None;
            for (&k, v) in index.iter().zip(t) {
                if previous == Some(k) {
                    continue;
                }
                previous = Some(k);
                let r = v - t[0] - (a + b * f64::from(k));
                sum_sq += r * r;
                count += 1.0;
            }
        }
        None => {
            for (i, v) in t.iter().enumerate() {
                let r = v - t[0] - (a + b * i as f64);
                sum_sq += r * r;
                count += 1.0;
            }
        }
    }
    seg.jitter_s = (sum_sq / count).sqrt();
    seg.start_s = t[0] + a;
    seg.sample_rate_hz = 1.0 / b;
    seg
}

/// Grid indices from stamps finer than the sampling (see the module docs).
struct Assignment {
    index: Vec<u32>,
    line: LineFit,
    samples: usize,
    filled: usize,
    duplicates: usize,
}

/// Each sample at the grid index nearest its stamp, tracking the running fit.
/// `None` when the stamps are too coarse for it: more than
/// [`MAX_REPAIRED_FRACTION`] of the samples would be lost or duplicated lines,
/// which real captures are not (a stamp quantum near or above the interval is).
fn assign_indices(t: &[f64], t0: f64) -> Option<Assignment> {
    let n = t.len();
    let mut index = Vec::with_capacity(n);
    let mut line = LineFit::default();
    let (mut filled, mut duplicates) = (0usize, 0usize);
    let mut k: u32 = 0;
    index.push(0);
    line.push(0.0, 0.0);
    for &ti in &t[1..] {
        // Until the fit has enough points its slope is noisier than the mean
        // interval T₀ (whose bias, the lost-line fraction, matters only far out).
        let (a, b) = match line.line() {
            Some(fitted) if line.n >= SLOPE_FIT_MIN_POINTS => fitted,
            _ => ((line.st - t0 * line.sk) / line.n, t0),
        };
        let predicted = ((ti - t[0] - a) / b).round();
        // Never back: a stamp early by more than half an interval is a duplicate.
        let next = if predicted <= f64::from(k) {
            k
        } else {
            predicted.min(f64::from(u32::MAX)) as u32
        };
        if next == k {
            duplicates += 1;
        } else {
            filled += (next - k - 1) as usize;
            k = next;
            line.push(f64::from(k), ti - t[0]);
        }
        index.push(k);
    }
    if (filled + duplicates) as f64 > MAX_REPAIRED_FRACTION * n as f64 {
        return None;
    }
    Some(Assignment {
        index,
        line,
        samples: k as usize + 1,
        filled,
        duplicates,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_rel(got: f64, want: f64, rel: f64) {
        assert!(
            (got / want - 1.0).abs() <= rel,
            "got {got}, want {want} (±{rel})"
        );
    }

    #[test]
    fn uniform_stamps_are_one_segment_at_their_rate() {
        let t: Vec<f64> = (0..10_000).map(|i| 3.0 + i as f64 / 1000.0).collect();
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 1);
        let s = &plan.segments[0];
        assert_rel(s.sample_rate_hz, 1000.0, 1e-12);
        assert_eq!(s.samples, 10_000);
        assert!((s.start_s - 3.0).abs() < 1e-9);
        assert_eq!(s.method, GridMethod::NearestIndex);
    }

    #[test]
    fn a_pause_splits_and_each_side_keeps_the_rate() {
        // 30 s, a 5 s stall, 30 s: (n−1)/(t_last − t_first) would say 923 Hz.
        let mut t: Vec<f64> = (0..30_000).map(|i| i as f64 / 1000.0).collect();
        t.extend((0..30_000).map(|i| 35.0 + i as f64 / 1000.0));
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 2);
        assert_eq!(plan.segments[1].cause, SegmentCause::Pause);
        assert_eq!(plan.segments[1].start_index, 30_000);
        for s in &plan.segments {
            assert_rel(s.sample_rate_hz, 1000.0, 1e-9);
        }
        assert_rel(plan.duration_s(), 60.0, 1e-9);
        assert!((plan.segments[1].gap_s.unwrap() - 5.0).abs() < 1e-6);
    }

    #[test]
    fn a_reset_splits_where_time_goes_back() {
        let mut t: Vec<f64> = (0..4000).map(|i| 10.0 + i as f64 / 400.0).collect();
        t.extend((0..4000).map(|i| 0.012 + i as f64 / 400.0));
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 2);
        assert_eq!(plan.segments[1].cause, SegmentCause::ClockReset);
        assert!(plan.segments[1].gap_s.unwrap() < 0.0);
    }

    #[test]
    fn integer_millis_at_400_hz_fit_the_true_rate_without_resampling() {
        let t: Vec<f64> = (0..40_000)
            .map(|i| (i as f64 * 2.5 + 0.7).floor() / 1000.0)
            .collect();
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 1);
        let s = &plan.segments[0];
        assert_eq!(s.method, GridMethod::NearestIndex);
        assert_eq!((s.filled, s.duplicates), (0, 0));
        assert_rel(s.sample_rate_hz, 400.0, 1e-6);
        assert!(s.jitter_s < 0.5e-3);
    }

    #[test]
    fn lost_lines_are_filled_and_duplicates_dropped() {
        let mut t: Vec<f64> = (0..1000).map(|i| i as f64 / 100.0).collect();
        t.remove(500); // a lost line
        t.insert(200, t[200]); // a line printed twice
        let values: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let plan = plan_segments(&t).unwrap();
        let s = &plan.segments[0];
        assert_eq!((s.filled, s.duplicates, s.samples), (1, 1, 1000));
        let grid = s.gridded(&values).unwrap();
        assert_eq!(grid.len(), 1000);
        for (i, v) in grid.iter().enumerate() {
            assert!((v - 2.0 * i as f64 / 100.0).abs() < 1e-9, "{i}: {v}");
        }
    }

    #[test]
    fn quantised_stamps_are_taken_as_consecutive_at_the_fitted_rate() {
        // `%.6g` seconds past 1000 s: 10 ms steps at 1 kHz.
        let t: Vec<f64> = (0..60_000)
            .map(|i| ((1000.0 + i as f64 / 1000.0) * 100.0).floor() / 100.0)
            .collect();
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 1);
        let s = &plan.segments[0];
        assert_eq!(s.method, GridMethod::Consecutive);
        assert!((s.stamp_resolution_s - 0.01).abs() < 1e-9);
        assert_rel(s.sample_rate_hz, 1000.0, 1e-4);
        assert_eq!(s.samples, 60_000);
    }

    #[test]
    fn batched_arrival_stamps_fit_the_rate_and_still_see_a_pause() {
        // 16 lines per USB transfer, each transfer stamped on arrival, 400 Hz.
        let mut t: Vec<f64> = (0..8000)
            .map(|i| ((i / 16) * 16 + 15) as f64 / 400.0 + 0.002)
            .collect();
        t.extend((0..8000).map(|i| 25.0 + ((i / 16) * 16 + 15) as f64 / 400.0));
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 2);
        for s in &plan.segments {
            assert_eq!(s.method, GridMethod::Consecutive);
            assert_rel(s.sample_rate_hz, 400.0, 1e-3);
        }
    }

    #[test]
    fn too_few_or_frozen_stamps_are_errors() {
        assert!(matches!(
            plan_segments(&[1.0]),
            Err(Error::InsufficientData { .. })
        ));
        assert!(plan_segments(&[1.0, 1.0, 1.0]).is_err());
        assert!(matches!(
            plan_segments(&[0.0, f64::NAN]),
            Err(Error::NonFinite { .. })
        ));
    }
}
