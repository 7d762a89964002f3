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

use crate::replay::{Columns, InMemory, Piece, Replay, UniformRun};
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
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
    /// Grid index of each input sample when it is not simply its position (a
    /// whole-record plan of a repaired segment).
    #[serde(skip)]
    grid_index: Option<Vec<u32>>,
    /// Some samples were lost or repeated: the grid is not the input.
    #[serde(skip)]
    repaired: bool,
    /// The stamp of its first input sample, s.
    #[serde(skip)]
    first_stamp_s: f64,
    /// The mean interval T₀ the grid indices were assigned with, s.
    #[serde(skip)]
    assignment_t0_s: f64,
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
            repaired: false,
            first_stamp_s: start_s,
            assignment_t0_s: 0.0,
        }
    }

    /// Duration N / fs of its grid, s.
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / self.sample_rate_hz
    }

    /// Whether samples were lost or repeated: its grid is not its input samples
    /// ([`SegmentGrid`] makes it).
    pub fn repaired(&self) -> bool {
        self.repaired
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
        if self.repaired && self.grid_index.is_none() {
            return Err(Error::invalid(
                "t_s",
                "a segment planned piece by piece is gridded from its time stamps (SegmentGrid)",
            ));
        }
        let mut out = [Vec::with_capacity(self.samples)];
        SegmentGrid::new(self).push(&[], &[&values[self.start_index..self.end_index]], &mut out)?;
        let [out] = out;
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
    let mut plan = plan_replay(&mut InMemory::times(t_s))?;
    // Whole records are gridded from their values alone: keep the repaired indices.
    for segment in &mut plan.segments {
        if segment.repaired {
            let mut assigner = Assigner::new(segment.first_stamp_s, segment.assignment_t0_s);
            let index = t_s[segment.start_index..segment.end_index]
                .iter()
                .map(|&t| assigner.next(t).0)
                .collect();
            segment.grid_index = Some(index);
        }
    }
    Ok(plan)
}

/// [`plan_segments`] of a record read piece by piece: four passes over its times
/// (resets and interval medians, pauses, fits, residuals), holding only per-segment
/// sums, so a stream of any length is planned in bounded memory. The segments of
/// a repaired grid keep no index: a replay grids them again ([`SegmentGrid`]).
///
/// # Errors
/// As [`plan_segments`]; the source's errors.
pub fn plan_replay(source: &mut dyn Replay) -> Result<SegmentPlan> {
    if let Some(runs) = source.uniform_runs()?
        && let Some(plan) = plan_of_one_line(&runs)
    {
        return Ok(plan);
    }
    let stretches = reset_stretches(source)?;
    let n = stretches.last().map_or(0, |s| s.range.end);
    if n < 2 {
        return Err(Error::InsufficientData {
            parameter: "t_s".into(),
            needed: 2,
            got: n,
        });
    }
    let mut segments = pause_segments(source, &stretches)?;
    fit_lines(source, &mut segments)?;
    fit_residuals(source, &mut segments)?;
    let mut plan = Vec::with_capacity(segments.len());
    for stats in segments {
        let mut seg = stats.segment;
        seg.gap_s = plan
            .last()
            .map(|p: &TimeSegment| seg.start_s - (p.start_s + p.duration_s()));
        plan.push(seg);
    }
    let mut segments = plan;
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

/// Deviation from one line, in intervals, up to which runs of evenly spaced
/// samples are planned without a pass over their times ([`plan_of_one_line`]).
const ONE_LINE_TOLERANCE: f64 = 0.01;

/// The plan of a record whose times are `runs` of evenly spaced samples lying on
/// one line: every run's first and last sample (so, the times being linear within
/// a run, every sample) within [`ONE_LINE_TOLERANCE`] of an interval of the chord
/// from the record's first stamp to its last. The passes over the times would find
/// no reset (no interval ≤ 0), no pause (none over 1.02 intervals), stamps finer
/// than the sampling and every sample at its own grid index: one segment, nothing
/// repaired, its line fitted to all the stamps. This computes that segment from
/// the runs' closed-form sums, equal to the passes' result to the rounding of the
/// sums, in time proportional to the runs, not the samples. `None` when the runs
/// do not lie on one line (or are not valid runs): the passes plan them.
fn plan_of_one_line(runs: &[UniformRun]) -> Option<SegmentPlan> {
    let n: usize = runs.iter().map(|r| r.samples).sum();
    let (first, last) = (runs.first()?, runs.last()?);
    if n < 2 || runs.iter().any(|r| r.samples == 0) {
        return None;
    }
    let first_stamp_s = first.t0_s;
    let span_s = last.last_s() - first_stamp_s;
    let interval_s = span_s / (n - 1) as f64;
    if !(interval_s.is_finite() && interval_s > 0.0 && first_stamp_s.is_finite()) {
        return None;
    }
    let tolerance_s = ONE_LINE_TOLERANCE * interval_s;
    let mut fit = LineFit::default();
    let mut resolution_s = f64::INFINITY;
    let mut previous_s = f64::NAN;
    for (run, r) in runs.iter().zip(run_moments(runs)) {
        let (t_first, t_last) = (run.t0_s, run.last_s());
        let off_line = |t: f64, k: f64| (t - (first_stamp_s + k * interval_s)).abs();
        if !(off_line(t_first, r.p) <= tolerance_s
            && off_line(t_last, r.p + r.m - 1.0) <= tolerance_s)
        {
            return None;
        }
        if run.samples > 1 {
            resolution_s = resolution_s.min(run.dt_s);
        }
        if r.p > 0.0 {
            resolution_s = resolution_s.min(t_first - previous_s);
        }
        // Σ over j < m of k = p + j and o = c + j·d (the offset from the first stamp).
        let c = t_first - first_stamp_s;
        fit.n += r.m;
        fit.sk += r.m * r.p + r.s1;
        fit.skk += r.m * r.p * r.p + 2.0 * r.p * r.s1 + r.s2;
        fit.st += r.m * c + r.dt * r.s1;
        fit.skt += r.p * (r.m * c + r.dt * r.s1) + c * r.s1 + r.dt * r.s2;
        previous_s = t_last;
    }
    let (a, b) = fit.line().filter(|(_, b)| *b > 0.0)?;
    // Σ e² of e = o − a − b·k over each run: (u + j·v)² with u = c − a − b·p, v = d − b.
    let sum_sq: f64 = runs
        .iter()
        .zip(run_moments(runs))
        .map(|(run, r)| {
            let u = run.t0_s - first_stamp_s - (a + b * r.p);
            let v = r.dt - b;
            r.m * u * u + 2.0 * u * v * r.s1 + v * v * r.s2
        })
        .sum();
    let mut segment =
        TimeSegment::consecutive(0..n, first_stamp_s + a, 1.0 / b, SegmentCause::RecordStart);
    segment.method = GridMethod::NearestIndex;
    segment.first_stamp_s = first_stamp_s;
    segment.assignment_t0_s = interval_s;
    segment.stamp_resolution_s = resolution_s;
    segment.jitter_s = (sum_sq.max(0.0) / n as f64).sqrt();
    Some(SegmentPlan {
        segments: vec![segment],
    })
}

/// A run's place in the record and the sums over its samples j < m that the line
/// fit needs ([`plan_of_one_line`]).
struct RunMoments {
    /// Record index of its first sample.
    p: f64,
    /// Its samples.
    m: f64,
    /// Σ j = m(m − 1)/2.
    s1: f64,
    /// Σ j² = (m − 1)m(2m − 1)/6.
    s2: f64,
    /// Its interval; 0 for a run of one sample (whose `dt_s` means nothing, and whose
    /// Σ j and Σ j² are 0).
    dt: f64,
}

/// The [`RunMoments`] of each run, in order.
fn run_moments(runs: &[UniformRun]) -> impl Iterator<Item = RunMoments> + '_ {
    runs.iter().scan(0usize, |position, run| {
        let (p, m) = (*position as f64, run.samples as f64);
        *position += run.samples;
        Some(RunMoments {
            p,
            m,
            s1: m * (m - 1.0) / 2.0,
            s2: (m - 1.0) * m * (2.0 * m - 1.0) / 6.0,
            dt: if run.samples > 1 { run.dt_s } else { 0.0 },
        })
    })
}

/// Calls `visit(i, t_i)` for every time of the record, in order, and returns the
/// count; `expected`: the samples the first pass counted (a record that changes
/// between passes is an error of its source, never a wrong plan).
fn each_time(
    source: &mut dyn Replay,
    expected: Option<usize>,
    mut visit: impl FnMut(usize, f64) -> Result<()>,
) -> Result<usize> {
    each_run(source, expected, |first, t_s| {
        for (j, &t) in t_s.iter().enumerate() {
            visit(first + j, t)?;
        }
        Ok(())
    })
}

/// [`each_time`] a piece at a time: `visit(i, times)` with `times` the record's
/// times from index `i`, so a pass can keep its sums in locals over a run of them.
fn each_run(
    source: &mut dyn Replay,
    expected: Option<usize>,
    mut visit: impl FnMut(usize, &[f64]) -> Result<()>,
) -> Result<usize> {
    let mut i = 0;
    let changed = || Error::Source {
        reason: "the record changed between the passes over its times".into(),
    };
    source.replay(Columns::Times, &mut |piece| {
        if piece.t_s.len() != piece.len() {
            return Err(Error::invalid("t_s", "the record has no time stamps"));
        }
        if expected.is_some_and(|n| i + piece.t_s.len() > n) {
            return Err(changed());
        }
        visit(i, piece.t_s)?;
        i += piece.t_s.len();
        Ok(())
    })?;
    if expected.is_some_and(|n| i != n) {
        return Err(changed());
    }
    Ok(i)
}

/// Calls `visit(span, index, times)` for each part of the run `t_s` (record index
/// `first` on) inside one span of `ends` (each span's end index, increasing;
/// `current`, the span of the run's first sample, is advanced through them).
fn each_span(
    current: &mut usize,
    ends: &[usize],
    first: usize,
    t_s: &[f64],
    mut visit: impl FnMut(usize, usize, &[f64]) -> Result<()>,
) -> Result<()> {
    let mut at = 0;
    while at < t_s.len() {
        while first + at >= ends[*current] {
            *current += 1;
        }
        let to = t_s.len().min(ends[*current] - first);
        visit(*current, first + at, &t_s[at..to])?;
        at = to;
    }
    Ok(())
}

/// A reset-free stretch of the record and the median of its positive intervals.
struct Stretch {
    range: std::ops::Range<usize>,
    cause: SegmentCause,
    median: Option<f64>,
}

/// Distinct positive intervals a stretch's median is counted from exactly; a
/// stretch with more (host arrival times) finds it by radix passes instead.
const EXACT_MEDIAN_DISTINCT: usize = 1 << 16;
/// Stretches whose median is refined in one pass (each holds 2^16 counts).
const REFINED_STRETCHES_PER_PASS: usize = 16;

/// Slots of the direct-mapped cache in front of [`IntervalCounts`]' map: a clock's
/// intervals take a few hundred values at most (t0 + i·dt differs from dt by a few
/// ulps of t), counted here without hashing. 2^10: the slot is the top 10 bits of a
/// Fibonacci hash.
const INTERVAL_CACHE_SLOTS: usize = 1024;

/// The positive intervals of one stretch, counted by value while few are distinct.
struct IntervalCounts {
    /// (bit pattern, count); count 0 marks an empty slot.
    cache: [(u64, u64); INTERVAL_CACHE_SLOTS],
    counts: std::collections::HashMap<u64, u64>,
    total: u64,
    overflowed: bool,
}

impl Default for IntervalCounts {
    fn default() -> Self {
        Self {
            cache: [(0, 0); INTERVAL_CACHE_SLOTS],
            counts: Default::default(),
            total: 0,
            overflowed: false,
        }
    }
}

impl IntervalCounts {
    fn push(&mut self, d: f64) {
        self.total += 1;
        if self.overflowed {
            return;
        }
        let bits = d.to_bits();
        // The low mantissa bits tell a clock's interval values apart.
        let slot = &mut self.cache[(bits.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 54) as usize];
        if slot.0 == bits || slot.1 == 0 {
            *slot = (bits, slot.1 + 1);
            return;
        }
        let (evicted, count) = std::mem::replace(slot, (bits, 1));
        self.add(evicted, count);
    }

    fn add(&mut self, bits: u64, count: u64) {
        *self.counts.entry(bits).or_insert(0) += count;
        if self.counts.len() > EXACT_MEDIAN_DISTINCT {
            self.overflowed = true;
            self.counts = Default::default();
        }
    }

    /// The element of rank ⌊total / 2⌋ of the sorted intervals (`None`: none, or
    /// too many distinct values counted).
    fn median(&mut self) -> Option<f64> {
        for (bits, count) in std::mem::replace(&mut self.cache, [(0, 0); INTERVAL_CACHE_SLOTS]) {
            if count > 0 && !self.overflowed {
                self.add(bits, count);
            }
        }
        if self.total == 0 || self.overflowed {
            return None;
        }
        // Positive finite f64 order as their bit patterns.
        let mut values: Vec<(u64, u64)> = self.counts.iter().map(|(b, c)| (*b, *c)).collect();
        values.sort_unstable();
        let mut rank = self.total / 2;
        for (bits, count) in values {
            if rank < count {
                return Some(f64::from_bits(bits));
            }
            rank -= count;
        }
        None
    }
}

/// Pass 1: reset-free stretches and the median of each one's positive intervals.
fn reset_stretches(source: &mut dyn Replay) -> Result<Vec<Stretch>> {
    let mut stretches = Vec::new();
    let mut overflowed = Vec::new();
    let mut counts = IntervalCounts::default();
    let mut start = 0;
    let mut cause = SegmentCause::RecordStart;
    let mut previous = f64::NAN;
    let mut close = |range: std::ops::Range<usize>,
                     cause,
                     counts: &mut IntervalCounts,
                     stretches: &mut Vec<Stretch>| {
        let median = counts.median();
        if counts.overflowed {
            overflowed.push((stretches.len(), counts.total));
        }
        stretches.push(Stretch {
            range,
            cause,
            median,
        });
    };
    let n = each_time(source, None, |i, t| {
        if !t.is_finite() {
            return Err(Error::NonFinite {
                parameter: "t_s".into(),
                index: i,
            });
        }
        if i > 0 {
            if t < previous {
                close(start..i, cause, &mut counts, &mut stretches);
                counts = IntervalCounts::default();
                start = i;
                cause = SegmentCause::ClockReset;
            } else if t > previous {
                counts.push(t - previous);
            }
        }
        previous = t;
        Ok(())
    })?;
    close(start..n, cause, &mut counts, &mut stretches);
    for group in overflowed.chunks(REFINED_STRETCHES_PER_PASS) {
        let medians = radix_medians(source, &stretches, group)?;
        for (&(s, _), m) in group.iter().zip(medians) {
            stretches[s].median = Some(m);
        }
    }
    Ok(stretches)
}

/// The medians of the `group` stretches ((index, interval count)), exactly, by
/// four passes each fixing 16 more bits of the median's bit pattern.
fn radix_medians(
    source: &mut dyn Replay,
    stretches: &[Stretch],
    group: &[(usize, u64)],
) -> Result<Vec<f64>> {
    let mut prefix = vec![0u64; group.len()];
    let mut rank: Vec<u64> = group.iter().map(|(_, total)| total / 2).collect();
    for known_bits in [0u32, 16, 32, 48] {
        let mut histograms = vec![vec![0u64; 1 << 16]; group.len()];
        let ranges: Vec<_> = group
            .iter()
            .map(|(s, _)| stretches[*s].range.clone())
            .collect();
        let mut previous = f64::NAN;
        let mut current = 0;
        let n = stretches.last().map_or(0, |s| s.range.end);
        each_time(source, Some(n), |i, t| {
            while current < ranges.len() && i >= ranges[current].end {
                current += 1;
            }
            if current < ranges.len()
                && i > ranges[current].start
                && i < ranges[current].end
                && t > previous
            {
                let bits = (t - previous).to_bits();
                let matches = known_bits == 0
                    || bits >> (64 - known_bits) == prefix[current] >> (64 - known_bits);
                if matches {
                    histograms[current][((bits >> (48 - known_bits)) & 0xFFFF) as usize] += 1;
                }
            }
            previous = t;
            Ok(())
        })?;
        for (g, histogram) in histograms.iter().enumerate() {
            for (digit, &count) in histogram.iter().enumerate() {
                if rank[g] < count {
                    prefix[g] |= (digit as u64) << (48 - known_bits);
                    break;
                }
                rank[g] -= count;
            }
        }
    }
    Ok(prefix.into_iter().map(f64::from_bits).collect())
}

/// A segment being planned, with the sums its fit needs.
struct SegmentStats {
    segment: TimeSegment,
    last_stamp_s: f64,
    non_increasing: usize,
    /// Set by the line fit: the assignment and the line to take residuals about.
    assigned: bool,
    line: Option<(f64, f64)>,
}

/// Pass 2: the stretches cut at pauses, with each segment's first and last
/// stamps, smallest positive interval and count of non-increasing intervals.
fn pause_segments(source: &mut dyn Replay, stretches: &[Stretch]) -> Result<Vec<SegmentStats>> {
    let mut segments: Vec<SegmentStats> = Vec::new();
    let mut stretch = 0;
    let mut previous = f64::NAN;
    let n = stretches.last().map_or(0, |s| s.range.end);
    let open = |segments: &mut Vec<SegmentStats>, i: usize, t: f64, cause| {
        if let Some(last) = segments.last_mut() {
            last.segment.end_index = i;
        }
        let mut segment = TimeSegment::consecutive(i..i + 1, t, f64::NAN, cause);
        segment.first_stamp_s = t;
        segment.stamp_resolution_s = f64::INFINITY;
        segments.push(SegmentStats {
            segment,
            last_stamp_s: t,
            non_increasing: 0,
            assigned: false,
            line: None,
        });
    };
    let ends: Vec<usize> = stretches.iter().map(|s| s.range.end).collect();
    each_run(source, Some(n), |first, t_s| {
        // `i`: the record index of `run[0]`.
        each_span(&mut stretch, &ends, first, t_s, |s, mut i, mut run| {
            let s = &stretches[s];
            if i == s.range.start {
                open(&mut segments, i, run[0], s.cause);
                previous = run[0];
                run = &run[1..];
                i += 1;
            }
            let pause = s.median.map_or(f64::INFINITY, |m| PAUSE_FACTOR * m);
            let mut start = 0;
            while start < run.len() {
                let last = segments.last_mut().expect("a segment starts at sample 0");
                let (mut resolution, mut non_increasing) =
                    (last.segment.stamp_resolution_s, last.non_increasing);
                let mut t_prev = previous;
                let mut j = start;
                while j < run.len() {
                    let d = run[j] - t_prev;
                    if d > pause {
                        break;
                    }
                    if d > 0.0 {
                        resolution = resolution.min(d);
                    } else {
                        non_increasing += 1;
                    }
                    t_prev = run[j];
                    j += 1;
                }
                last.segment.stamp_resolution_s = resolution;
                last.non_increasing = non_increasing;
                last.last_stamp_s = t_prev;
                previous = t_prev;
                if j < run.len() {
                    open(&mut segments, i + j, run[j], SegmentCause::Pause);
                    previous = run[j];
                    j += 1;
                }
                start = j;
            }
            Ok(())
        })
    })?;
    if let Some(last) = segments.last_mut() {
        last.segment.end_index = n;
    }
    for stats in &mut segments {
        let seg = &mut stats.segment;
        seg.samples = seg.input_len();
        let span = stats.last_stamp_s - seg.first_stamp_s;
        if seg.samples < 2 || span <= 0.0 {
            // No interval to fit: the segment stays as it is, at a borrowed rate.
            seg.stamp_resolution_s = 0.0;
            continue;
        }
        seg.assignment_t0_s = span / (seg.samples - 1) as f64;
    }
    Ok(segments)
}

/// Whether a segment has a span to fit (pass 2 gave it a mean interval).
fn fittable(stats: &SegmentStats) -> bool {
    stats.segment.assignment_t0_s > 0.0
}

/// Pass 3: each fittable segment's grid indices (unless its stamps are coarse)
/// and least-squares line.
fn fit_lines(source: &mut dyn Replay, segments: &mut [SegmentStats]) -> Result<()> {
    #[derive(Clone, Copy)]
    struct Fitting {
        assigner: Option<Assigner>,
        /// The line of the samples taken as consecutive; while the assigner has given
        /// every sample its position (`tracking`), that is the assigner's own line.
        consecutive: LineFit,
        tracking: bool,
        position: usize,
    }
    let mut current = 0;
    let mut fitting: Option<Fitting> = None;
    let finish = |stats: &mut SegmentStats, f: Fitting| {
        let seg = &mut stats.segment;
        let n = seg.input_len();
        let assigned = f
            .assigner
            .filter(|a| (a.filled + a.duplicates) as f64 <= MAX_REPAIRED_FRACTION * n as f64);
        let line = match assigned {
            Some(a) => {
                seg.method = GridMethod::NearestIndex;
                seg.duplicates = a.duplicates;
                seg.filled = a.filled;
                seg.samples = a.samples();
                seg.repaired = a.filled > 0 || a.duplicates > 0;
                stats.assigned = true;
                a.line
            }
            None => f.consecutive,
        };
        stats.line = line.line().filter(|(_, b)| *b > 0.0);
    };
    let n = segments.last().map_or(0, |s| s.segment.end_index);
    let mut fitted = 0;
    let ends: Vec<usize> = segments.iter().map(|s| s.segment.end_index).collect();
    each_run(source, Some(n), |first, t_s| {
        each_span(&mut current, &ends, first, t_s, |s, _, run| {
            while fitted < s {
                if let Some(f) = fitting.take() {
                    finish(&mut segments[fitted], f);
                }
                fitted += 1;
            }
            let stats = &segments[s];
            if !fittable(stats) {
                return Ok(());
            }
            let seg = &stats.segment;
            // The run is fitted in a local copy, its sums kept in registers.
            let mut f = fitting.unwrap_or_else(|| {
                let n = seg.input_len();
                let coarse = stats.non_increasing as f64 > COARSE_ZERO_FRACTION * (n - 1) as f64;
                Fitting {
                    assigner: (!coarse)
                        .then(|| Assigner::new(seg.first_stamp_s, seg.assignment_t0_s)),
                    consecutive: LineFit::default(),
                    tracking: !coarse,
                    position: 0,
                }
            });
            let first_stamp_s = seg.first_stamp_s;
            for &t in run {
                let offset = t - first_stamp_s;
                match &mut f.assigner {
                    Some(a) if f.tracking => {
                        let before = a.line;
                        if a.next(t) != (f.position as u32, false) {
                            f.tracking = false;
                            f.consecutive = before;
                            f.consecutive.push(f.position as f64, offset);
                        }
                    }
                    assigner => {
                        if let Some(a) = assigner {
                            a.next(t);
                        }
                        f.consecutive.push(f.position as f64, offset);
                    }
                }
                f.position += 1;
            }
            fitting = Some(f);
            Ok(())
        })
    })?;
    if let Some(f) = fitting.take() {
        finish(&mut segments[fitted], f);
    }
    if let Some(f) = fitting.take() {
        finish(&mut segments[current], f);
    }
    Ok(())
}

/// Pass 4: the r.m.s. residual of the stamps about each segment's line, its
/// start and rate.
fn fit_residuals(source: &mut dyn Replay, segments: &mut [SegmentStats]) -> Result<()> {
    /// A segment's residuals so far.
    #[derive(Clone, Copy)]
    struct Residuals {
        sum_sq: f64,
        count: f64,
        position: usize,
        assigner: Option<Assigner>,
    }
    let close = |stats: &mut SegmentStats, r: Residuals| {
        if let Some((a, b)) = stats.line {
            let seg = &mut stats.segment;
            seg.jitter_s = (r.sum_sq / r.count).sqrt();
            seg.start_s = seg.first_stamp_s + a;
            seg.sample_rate_hz = 1.0 / b;
        }
    };
    let empty = Residuals {
        sum_sq: 0.0,
        count: 0.0,
        position: 0,
        assigner: None,
    };
    let (mut current, mut summed) = (0, 0);
    let mut sums = empty;
    let n = segments.last().map_or(0, |s| s.segment.end_index);
    let ends: Vec<usize> = segments.iter().map(|s| s.segment.end_index).collect();
    each_run(source, Some(n), |first, t_s| {
        each_span(&mut current, &ends, first, t_s, |s, _, run| {
            while summed < s {
                close(&mut segments[summed], std::mem::replace(&mut sums, empty));
                summed += 1;
            }
            let stats = &segments[s];
            let Some((a, b)) = stats.line else {
                return Ok(());
            };
            let seg = &stats.segment;
            // Summed in a local copy, kept in registers over the run.
            let mut r = sums;
            if seg.repaired {
                let assigner = r
                    .assigner
                    .get_or_insert_with(|| Assigner::new(seg.first_stamp_s, seg.assignment_t0_s));
                for &t in run {
                    if let (k, false) = assigner.next(t) {
                        let e = t - seg.first_stamp_s - (a + b * f64::from(k));
                        r.sum_sq += e * e;
                        r.count += 1.0;
                    }
                }
            } else {
                for &t in run {
                    let e = t - seg.first_stamp_s - (a + b * r.position as f64);
                    r.sum_sq += e * e;
                    r.count += 1.0;
                    r.position += 1;
                }
            }
            sums = r;
            Ok(())
        })
    })?;
    close(&mut segments[summed], sums);
    Ok(())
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

    /// Whether the stamp `t` rounds to index `k` on the line ([`Self::line`]):
    /// (t − a)/b in [k − ½, k + ½), with both sides multiplied by n·(n·Σkt − Σk·Σt),
    /// so no division. False when there is no line with a positive slope.
    fn next_index_is(&self, t: f64, k: f64) -> bool {
        let det = self.n * self.skk - self.sk * self.sk;
        let slope = self.n * self.skt - self.sk * self.st;
        if !(det > 0.0 && slope > 0.0) {
            return false;
        }
        // (t − a)/b = (n·t − Σt)·det / (n·slope) + Σk/n, as a = (Σt − b·Σk)/n, b = slope/det.
        let left = (self.n * t - self.st) * det;
        let base = self.n * k - self.sk;
        left >= (base - 0.5 * self.n) * slope && left < (base + 0.5 * self.n) * slope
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

/// Grid indices from stamps finer than the sampling (see the module docs): each
/// sample at the grid index nearest its stamp, tracking the running fit. The same
/// stamps in the same order get the same indices, however often it is replayed.
#[derive(Debug, Clone, Copy)]
struct Assigner {
    first_stamp_s: f64,
    /// T₀, the segment's mean interval.
    t0: f64,
    line: LineFit,
    k: u32,
    started: bool,
    filled: usize,
    duplicates: usize,
}

impl Assigner {
    fn new(first_stamp_s: f64, t0: f64) -> Self {
        Self {
            first_stamp_s,
            t0,
            line: LineFit::default(),
            k: 0,
            started: false,
            filled: 0,
            duplicates: 0,
        }
    }

    /// The grid index of the next stamp, and whether it duplicates the one before.
    #[inline(always)]
    fn next(&mut self, ti: f64) -> (u32, bool) {
        if !self.started {
            self.started = true;
            self.line.push(0.0, 0.0);
            return (0, false);
        }
        let offset = ti - self.first_stamp_s;
        let line = &self.line;
        // Nearly every stamp is the next index: whether it is, is asked of the fit
        // without a division (the quotient below, multiplied out), and the index
        // taken from `k`, so the sums it updates wait on nothing: the fits of
        // successive stamps overlap. Inlined, the sums stay in registers.
        if line.n >= SLOPE_FIT_MIN_POINTS
            && let Some(step) = self.k.checked_add(1)
            && line.next_index_is(offset, f64::from(step))
        {
            self.k = step;
            self.line.push(f64::from(step), offset);
            return (step, false);
        }
        // Until the fit has enough points its slope is noisier than the mean
        // interval T₀ (whose bias, the lost-line fraction, matters only far out).
        let fitted = match line.n >= SLOPE_FIT_MIN_POINTS {
            true => line.line(),
            false => None,
        };
        let (a, b) = fitted.unwrap_or_else(|| ((line.st - self.t0 * line.sk) / line.n, self.t0));
        let predicted = round_half_away((offset - a) / b);
        // The next index again (a quotient on the boundary, or before the fit is used).
        if let Some(step) = self.k.checked_add(1)
            && predicted == f64::from(step)
        {
            self.k = step;
            self.line.push(f64::from(step), offset);
            return (step, false);
        }
        // Never back: a stamp early by more than half an interval is a duplicate.
        let next = if predicted <= f64::from(self.k) {
            self.k
        } else {
            predicted.min(f64::from(u32::MAX)) as u32
        };
        if next == self.k {
            self.duplicates += 1;
            (next, true)
        } else {
            self.filled += (next - self.k - 1) as usize;
            self.k = next;
            self.line.push(f64::from(next), offset);
            (next, false)
        }
    }

    /// Grid samples so far.
    fn samples(&self) -> usize {
        self.k as usize + 1
    }
}

/// `x.round()` (half away from zero), without the call into libm that `f64::round`
/// makes on a baseline x86-64: the integer part by truncation, exact below 2^52.
fn round_half_away(x: f64) -> f64 {
    const EXACT: f64 = (1u64 << 52) as f64;
    if x.is_nan() || x.abs() >= EXACT {
        return x;
    }
    let whole = x as i64 as f64;
    let fraction = x - whole;
    if fraction >= 0.5 {
        whole + 1.0
    } else if fraction <= -0.5 {
        whole - 1.0
    } else {
        whole
    }
}

/// The part of `piece` (starting at record index `first`) inside each segment:
/// `visit(segment index, in-segment offset, sub-piece)`.
pub(crate) fn split_by_segment(
    plan: &SegmentPlan,
    cursor: &mut usize,
    first: usize,
    piece: Piece<'_>,
    mut visit: impl FnMut(usize, usize, Piece<'_>) -> Result<()>,
) -> Result<()> {
    let end = first + piece.len();
    let mut at = first;
    while at < end && *cursor < plan.segments.len() {
        let segment = &plan.segments[*cursor];
        if at >= segment.end_index {
            *cursor += 1;
            continue;
        }
        let to = end.min(segment.end_index);
        let (a, b) = (at - first, to - first);
        let t_s = if piece.t_s.is_empty() {
            piece.t_s
        } else {
            &piece.t_s[a..b]
        };
        visit(
            *cursor,
            at - segment.start_index,
            Piece {
                t_s,
                axes: piece.axes.map(|x| &x[a..b]),
            },
        )?;
        at = to;
    }
    Ok(())
}

/// One segment's input samples put on its grid as they are read: duplicates
/// dropped, lost lines filled by linear interpolation ([`TimeSegment::gridded`]
/// of a whole record is this over one piece).
#[derive(Debug, Clone)]
pub struct SegmentGrid<'s> {
    segment: &'s TimeSegment,
    /// Input samples of the segment seen so far.
    position: usize,
    assigner: Option<Assigner>,
    /// The last grid sample written: its index and values.
    previous: Option<(u32, [f64; 3])>,
}

impl<'s> SegmentGrid<'s> {
    /// A grid for `segment`'s input samples, which must then be pushed in order.
    pub fn new(segment: &'s TimeSegment) -> Self {
        let assigner = (segment.repaired && segment.grid_index.is_none())
            .then(|| Assigner::new(segment.first_stamp_s, segment.assignment_t0_s));
        Self {
            segment,
            position: 0,
            assigner,
            previous: None,
        }
    }

    /// The next samples of the segment on its grid: the piece's own axes when
    /// nothing was repaired, else gridded into `buffers`.
    ///
    /// # Errors
    /// As [`Self::push`].
    pub fn on_grid<'p>(
        &mut self,
        piece: Piece<'p>,
        buffers: &'p mut [Vec<f64>; 3],
    ) -> Result<[&'p [f64]; 3]> {
        if !self.segment.repaired {
            return Ok(piece.axes);
        }
        for b in buffers.iter_mut() {
            b.clear();
        }
        self.push(piece.t_s, &piece.axes, buffers)?;
        let [x, y, z] = buffers;
        Ok([&x[..], &y[..], &z[..]])
    }

    /// Appends to `out` the grid samples of the next input samples `values` (one
    /// slice per axis, 1 to 3 axes, each as long as `t_s`; `t_s` is needed only by
    /// a repaired segment of a plan made by [`plan_replay`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`t_s`) when such a segment gets no times.
    pub fn push(&mut self, t_s: &[f64], values: &[&[f64]], out: &mut [Vec<f64>]) -> Result<()> {
        let count = values.first().map_or(0, |v| v.len());
        if !self.segment.repaired {
            for (o, v) in out.iter_mut().zip(values) {
                o.extend_from_slice(v);
            }
            self.position += count;
            return Ok(());
        }
        if self.assigner.is_some() && t_s.len() < count {
            return Err(Error::invalid(
                "t_s",
                "a segment with lost or repeated samples is gridded from its time stamps",
            ));
        }
        for j in 0..count {
            let k = match (&mut self.assigner, &self.segment.grid_index) {
                (Some(a), _) => a.next(t_s[j]).0,
                (None, Some(index)) => index[self.position + j],
                (None, None) => (self.position + j) as u32,
            };
            let mut v = [0.0; 3];
            for (slot, axis) in v.iter_mut().zip(values) {
                *slot = axis[j];
            }
            match self.previous {
                Some((pk, _)) if k == pk => continue, // duplicate: the first is kept
                Some((pk, pv)) => {
                    let steps = f64::from(k - pk);
                    for step in 1..(k - pk) {
                        for (a, o) in out.iter_mut().enumerate() {
                            o.push(pv[a] + (v[a] - pv[a]) * f64::from(step) / steps);
                        }
                    }
                }
                None => {}
            }
            for (a, o) in out.iter_mut().enumerate() {
                o.push(v[a]);
            }
            self.previous = Some((k, v));
        }
        self.position += count;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_half_away_is_std_round() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut cases = vec![
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            4_503_599_627_370_495.5,
            4_503_599_627_370_497.0,
            1e300,
            -1e300,
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for _ in 0..100_000 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            cases.push((unit - 0.25) * 10f64.powi((state % 20) as i32));
            cases.push((state >> 40) as f64 / 2.0);
        }
        for x in cases {
            let (got, want) = (round_half_away(x), x.round());
            assert!(
                got == want || (got.is_nan() && want.is_nan()),
                "{x}: {got} vs {want}"
            );
        }
    }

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
    fn a_median_of_many_distinct_intervals_is_found_exactly_by_radix_passes() {
        // Host arrival stamps: every interval distinct, more than the exact count
        // holds; two stretches (a reset), the second one short.
        let mut state = 1u64;
        let mut jitter = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut t = Vec::new();
        let mut now = 100.0;
        for _ in 0..(EXACT_MEDIAN_DISTINCT + 5000) {
            now += 0.001 + 0.004 * jitter();
            t.push(now);
        }
        let mut now = 1.0;
        for _ in 0..3000 {
            now += 0.002 * (0.5 + jitter());
            t.push(now);
        }
        let mut source = InMemory::times(&t).in_pieces_of(1000);
        let stretches = reset_stretches(&mut source).unwrap();
        assert_eq!(stretches.len(), 2);
        for s in &stretches {
            let mut d: Vec<f64> = t[s.range.clone()]
                .windows(2)
                .map(|w| w[1] - w[0])
                .filter(|d| *d > 0.0)
                .collect();
            let mid = d.len() / 2;
            let (_, want, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
            assert_eq!(s.median.unwrap().to_bits(), want.to_bits());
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

    /// A record held as runs of evenly spaced stamps, as a stored stream of uniform
    /// chunks is: it offers the runs, and replays their times computed as it would.
    struct Runs {
        runs: Vec<UniformRun>,
        offer_runs: bool,
    }

    impl Replay for Runs {
        fn len(&self) -> usize {
            self.runs.iter().map(|r| r.samples).sum()
        }

        fn replay(
            &mut self,
            _columns: Columns,
            visit: &mut dyn FnMut(Piece<'_>) -> Result<()>,
        ) -> Result<()> {
            for run in &self.runs {
                let t_s: Vec<f64> = (0..run.samples).map(|i| run.time(i)).collect();
                visit(Piece {
                    t_s: &t_s,
                    axes: [&[], &[], &[]],
                })?;
            }
            Ok(())
        }

        fn uniform_runs(&mut self) -> Result<Option<Vec<UniformRun>>> {
            Ok(self.offer_runs.then(|| self.runs.clone()))
        }
    }

    /// Runs of `sizes` samples at `fs` from `t0`, each run's first stamp moved by
    /// `offsets[k % len]` s and its period scaled by (1 + `skew`).
    fn runs_of(t0: f64, fs: f64, sizes: &[usize], offsets: &[f64], skew: f64) -> Vec<UniformRun> {
        let mut position = 0;
        sizes
            .iter()
            .enumerate()
            .map(|(k, &samples)| {
                let run = UniformRun {
                    t0_s: t0 + position as f64 / fs + offsets[k % offsets.len()],
                    dt_s: (1.0 + skew) / fs,
                    samples,
                };
                position += samples;
                run
            })
            .collect()
    }

    fn plans(runs: &[UniformRun]) -> (SegmentPlan, SegmentPlan) {
        let mut offered = Runs {
            runs: runs.to_vec(),
            offer_runs: true,
        };
        let mut read = Runs {
            runs: runs.to_vec(),
            offer_runs: false,
        };
        (
            plan_replay(&mut offered).unwrap(),
            plan_replay(&mut read).unwrap(),
        )
    }

    #[test]
    fn runs_on_one_line_are_planned_from_their_sums_as_the_passes_plan_their_stamps() {
        let sizes: Vec<usize> = [4096, 1, 4096, 333, 2, 4096, 1000]
            .iter()
            .cycle()
            .take(200)
            .copied()
            .collect();
        for (t0, fs, offsets, skew) in [
            (0.0, 1000.0, vec![0.0], 0.0),
            // The encoder's 0.25 µs rounding of each chunk's first time.
            (12.5, 1000.0, vec![0.0, 2.5e-7, -1.0e-7, 2.4e-7], 1e-9),
            (3600.0, 3200.0, vec![1e-7, -2e-7], -3e-7),
            // A clock 100 ppm fast, and host times of a board started long ago.
            (86_400.0, 100.0, vec![0.0, 5e-5], 1e-4),
        ] {
            let runs = runs_of(t0, fs, &sizes, &offsets, skew);
            let what = format!("t0 {t0}, {fs} Hz, offsets {offsets:?}, skew {skew}");
            let (fast, passes) = plans(&runs);
            assert_eq!(fast.segments.len(), 1, "{what}");
            assert_eq!(passes.segments.len(), 1, "{what}");
            let (f, p) = (&fast.segments[0], &passes.segments[0]);
            assert_eq!(
                (
                    f.start_index,
                    f.end_index,
                    f.samples,
                    f.filled,
                    f.duplicates
                ),
                (
                    p.start_index,
                    p.end_index,
                    p.samples,
                    p.filled,
                    p.duplicates
                ),
                "{what}"
            );
            assert_eq!(
                (f.method, f.cause, f.gap_s),
                (p.method, p.cause, p.gap_s),
                "{what}"
            );
            assert_eq!(f.repaired, p.repaired, "{what}");
            let close = |name: &str, a: f64, b: f64, tol: f64| {
                assert!(
                    (a - b).abs() <= tol,
                    "{what}: {name}: runs {a} vs stamps {b}"
                );
            };
            let interval = 1.0 / fs;
            close("rate", f.sample_rate_hz, p.sample_rate_hz, 1e-10 * fs);
            // The passes' sums of 740 000 stamps carry their rounding (a few ns here).
            close("start", f.start_s, p.start_s, 1e-5 * interval);
            close(
                "resolution",
                f.stamp_resolution_s,
                p.stamp_resolution_s,
                1e-9 * interval,
            );
            close("jitter", f.jitter_s, p.jitter_s, 1e-5 * interval);
            close("first stamp", f.first_stamp_s, p.first_stamp_s, 0.0);
            close("T0", f.assignment_t0_s, p.assignment_t0_s, 1e-12 * interval);
        }
    }

    #[test]
    fn runs_off_one_line_are_planned_by_the_passes() {
        let sizes = [1000usize; 20];
        let fs = 1000.0;
        // A pause of a second after run 3, a reset after run 10, a run 3 % of an
        // interval off the line, a clock drifting by 2 % over the record.
        let mut paused = runs_of(0.0, fs, &sizes, &[0.0], 0.0);
        for run in &mut paused[4..] {
            run.t0_s += 1.0;
        }
        let mut reset = runs_of(0.0, fs, &sizes, &[0.0], 0.0);
        for run in &mut reset[11..] {
            run.t0_s -= 11.0;
        }
        let mut off = runs_of(0.0, fs, &sizes, &[0.0], 0.0);
        off[7].t0_s += 0.03 / fs;
        // t = τ + α·τ²: a third of an interval off the chord mid-record.
        let alpha = 0.3 / fs / 100.0;
        let drifting: Vec<UniformRun> = runs_of(0.0, fs, &sizes, &[0.0], 0.0)
            .into_iter()
            .map(|run| {
                let middle = run.t0_s + 0.5 * run.samples as f64 / fs;
                UniformRun {
                    t0_s: run.t0_s + alpha * run.t0_s * run.t0_s,
                    dt_s: run.dt_s * (1.0 + 2.0 * alpha * middle),
                    ..run
                }
            })
            .collect();
        for (name, runs, segments) in [
            ("paused", paused, 2),
            ("reset", reset, 2),
            ("off", off, 1),
            ("drifting", drifting, 1),
        ] {
            assert!(plan_of_one_line(&runs).is_none(), "{name}");
            let (offered, read) = plans(&runs);
            assert_eq!(offered, read, "{name}: the passes plan both");
            assert_eq!(offered.segments.len(), segments, "{name}");
        }
        // Nothing to fit: no runs, one sample, an empty run.
        assert!(plan_of_one_line(&[]).is_none());
        assert!(plan_of_one_line(&runs_of(0.0, fs, &[1], &[0.0], 0.0)).is_none());
        assert!(plan_of_one_line(&runs_of(0.0, fs, &[10, 0, 10], &[0.0], 0.0)).is_none());
    }
}
