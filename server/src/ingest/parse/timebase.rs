//! The time base: when each parsed sample was taken, in seconds.
//!
//! Sources, best first:
//! 1. **Device clock** — a time column printed by the sketch (`millis()`,
//!    `micros()` or seconds). `millis()` and `micros()` are 32-bit unsigned and
//!    wrap at 2³² ticks (49.7 days, 71.6 minutes); a backward step is unwrapped
//!    when the wrapped forward step is plausible (< [`MAX_WRAP_STEP_S`]). A
//!    backward step of more than [`RESTART_BACKSTEP_S`] is a board restart (a new
//!    segment); a smaller one is a corrupt line and is rejected.
//! 2. **Arrival times** — host receive times per line (the Serial Monitor
//!    prefix, or the time each chunk arrived). They are quantised to chunks and
//!    delayed by USB and the OS, never early, so the line through them is
//!    anchored on their lower envelope:
//!    ```text
//!    T  = 1 / nominal rate, or the least-squares slope of arrival vs index
//!    t0 = min_j (arrival_j − j·T)          (per segment)
//!    t_j = t0 + j·T
//!    jitter = std_j (arrival_j − t_j)
//!    ```
//! 3. **Nominal rate** alone: `t_j = j / rate`.
//!
//! With none of these there is no time base (`t_s` is empty and a warning says
//! so). Times are relative: the first sample is at 0 s. Across a board reset the
//! gap is not bridged: each segment restarts its own clock, placed after the
//! previous one by its arrival time when known, else [`RESET_GAP_S`] later
//! (warned), so that the analyses' segmentation (`analysis::timebase`) splits
//! there whether it reads the capture or the stored stream.
//!
//! Arrival times are split at pauses as the analyses split them
//! ([`analysis::timebase::plan_segments`]), and their fitted rate wins over a
//! declared one once they span [`MEASURED_RATE_MIN_SPAN_S`] (a stream declared
//! at 400 Hz whose lines arrive at 29 Hz is stored at 29 Hz, and warned), so an
//! upload and `vibrolab analyze` of one file give one verdict.

use analysis::units::SampleRate;
use serde::{Deserialize, Serialize};

use super::{Warning, WarningCode};

/// Largest forward step accepted as a clock wrap-around, in seconds.
pub const MAX_WRAP_STEP_S: f64 = 10.0;
/// Backward steps larger than this are a board restart, in seconds.
pub const RESTART_BACKSTEP_S: f64 = 1.0;
/// Forward steps larger than this are reported as a gap, in seconds.
pub const GAP_WARNING_S: f64 = 1.0;
/// Relative disagreement between the nominal and the measured rate that is warned.
pub const RATE_MISMATCH_REL: f64 = 0.05;
/// Arrival times spanning at least this long measure the rate better than a
/// declaration: the fitted rate is used, s.
pub const MEASURED_RATE_MIN_SPAN_S: f64 = 2.0;
/// After a board reset whose duration is unknown, the next segment starts this
/// long after the last sample, s: the UNO's bootloader alone waits about 1 s
/// after a reset (formats.md §1), so this is a lower bound, and a gap this long
/// is seen as a pause by every analysis (the segments are never joined).
pub const RESET_GAP_S: f64 = 1.0;

/// The clock a printed time column counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceClock {
    /// `millis()`: unsigned 32-bit milliseconds, wraps at 2³² ms.
    Millis,
    /// `micros()`: unsigned 32-bit microseconds, wraps at 2³² µs.
    Micros,
    /// Seconds (a float), no wrap.
    Seconds,
}

impl DeviceClock {
    /// One tick in seconds.
    pub fn tick_s(self) -> f64 {
        match self {
            Self::Millis => 1e-3,
            Self::Micros => 1e-6,
            Self::Seconds => 1.0,
        }
    }

    /// The counter's modulus in ticks, 2³² for the 32-bit Arduino counters.
    pub fn wrap_ticks(self) -> Option<f64> {
        match self {
            Self::Millis | Self::Micros => Some(4_294_967_296.0),
            Self::Seconds => None,
        }
    }
}

/// Where the sample times came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// A time column printed by the sketch.
    DeviceClock,
    /// The nominal (or estimated) rate anchored to host arrival times.
    ArrivalTimes,
    /// The nominal rate from sample 0, no timestamps at all.
    NominalRate,
    /// No time information: `t_s` is empty.
    None,
}

/// One step of a device clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ClockStep {
    /// The unwrapped time in seconds, continuing the current segment.
    Next(f64),
    /// The clock restarted (board reset without a banner): a new segment begins.
    Restart(f64),
    /// Time went backwards by less than a restart: the line is rejected.
    Backwards,
    /// A value a 32-bit `millis()`/`micros()` counter cannot hold: the line is rejected.
    OutOfRange,
}

/// Unwraps a device clock, sample by sample.
#[derive(Debug, Clone)]
pub(crate) struct ClockTracker {
    clock: DeviceClock,
    last_ticks: Option<f64>,
    offset_ticks: f64,
}

impl ClockTracker {
    pub fn new(clock: DeviceClock) -> Self {
        Self {
            clock,
            last_ticks: None,
            offset_ticks: 0.0,
        }
    }

    /// Forgets the previous time (after a reset banner the clock starts again).
    pub fn restart(&mut self) {
        self.last_ticks = None;
        self.offset_ticks = 0.0;
    }

    /// Takes one printed time, in ticks of the clock.
    pub fn push(&mut self, ticks: f64) -> ClockStep {
        // A 32-bit counter prints 0 ≤ ticks < 2³²: anything else (`37e031` from a
        // corrupted line) is no reading of it.
        if let Some(wrap) = self.clock.wrap_ticks()
            && !(0.0..wrap).contains(&ticks)
        {
            return ClockStep::OutOfRange;
        }
        let tick_s = self.clock.tick_s();
        let Some(last) = self.last_ticks else {
            self.last_ticks = Some(ticks);
            return ClockStep::Next((ticks + self.offset_ticks) * tick_s);
        };
        if ticks >= last {
            self.last_ticks = Some(ticks);
            return ClockStep::Next((ticks + self.offset_ticks) * tick_s);
        }
        if let Some(wrap) = self.clock.wrap_ticks()
            && (ticks + wrap - last) * tick_s <= MAX_WRAP_STEP_S
        {
            self.offset_ticks += wrap;
            self.last_ticks = Some(ticks);
            return ClockStep::Next((ticks + self.offset_ticks) * tick_s);
        }
        if (last - ticks) * tick_s > RESTART_BACKSTEP_S {
            self.offset_ticks = 0.0;
            self.last_ticks = Some(ticks);
            return ClockStep::Restart(ticks * tick_s);
        }
        ClockStep::Backwards
    }
}

/// What the time base is computed from.
pub(crate) struct TimeInputs<'a> {
    /// Host arrival time per sample (s), when every sample has one.
    pub arrival_s: Option<&'a [f64]>,
    /// Index of the first sample of each segment (starts with 0 when non-empty).
    pub segment_starts: &'a [usize],
    /// The rate the stream was declared with.
    pub nominal: Option<SampleRate>,
}

/// The resolved time base.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Resolved {
    pub t_s: Vec<f64>,
    pub source: TimeSource,
    pub sample_rate_hz: Option<f64>,
    pub jitter_s: Option<f64>,
    pub start_arrival_s: Option<f64>,
    pub warnings: Vec<Warning>,
}

impl Resolved {
    /// No sample times yet: the declared rate, if any, and nothing else.
    pub(crate) fn untimed(nominal: Option<SampleRate>) -> Self {
        Self {
            t_s: Vec::new(),
            source: TimeSource::None,
            sample_rate_hz: nominal.map(SampleRate::hz),
            jitter_s: None,
            start_arrival_s: None,
            warnings: Vec::new(),
        }
    }
}

fn segment_ranges(starts: &[usize], n: usize) -> Vec<std::ops::Range<usize>> {
    let mut bounds: Vec<usize> = starts.iter().copied().filter(|s| *s < n).collect();
    if bounds.first() != Some(&0) {
        bounds.insert(0, 0);
    }
    bounds.dedup();
    bounds
        .iter()
        .enumerate()
        .map(|(k, start)| *start..bounds.get(k + 1).copied().unwrap_or(n))
        .collect()
}

/// Computes sample times, rate and jitter from arrival times over the whole capture
/// (see the module docs for the method). Device-clock and nominal-rate times resolve
/// one sample at a time, on a [`Timeline`] (`Parser::time_buffered`).
pub(crate) fn resolve(inputs: &TimeInputs<'_>, n: usize) -> Resolved {
    let segments = segment_ranges(inputs.segment_starts, n);
    let arrivals = inputs.arrival_s.filter(|a| a.len() == n);
    let mut resolved = Resolved::untimed(inputs.nominal);
    resolved.start_arrival_s = arrivals.and_then(|a| a.first().copied());
    if n == 0 {
        return resolved;
    }
    if let Some(arrivals) = arrivals {
        from_arrivals(arrivals, &segments, inputs.nominal, &mut resolved);
    } else {
        resolved.warnings.push(Warning::new(
            WarningCode::NoTimeBase,
            "the format prints no timestamps and no arrival times or nominal sample_rate_hz were \
             given: sample times are unknown",
        ));
    }
    resolved
}

/// How a [`Timeline`] times its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TimelineMode {
    /// From the unwrapped device clock.
    DeviceClock,
    /// One declared period per sample.
    NominalRate(SampleRate),
}

/// Sample times from a device clock or a nominal rate, resolved one sample at a time
/// in capture order, with the rate, jitter and gap statistics accumulated on the way.
/// The parser runs it over a whole capture and, for an upload, as the capture streams
/// in (`Parser::take_timed`): the same arithmetic, so both give one verdict.
///
/// Within a segment `t = start + (device − device at the segment's start)` (or
/// `start + j / rate`). A segment after a reset starts at its arrival time when
/// the samples have one, never less than one period after the previous sample,
/// else [`RESET_GAP_S`] (or one period, if longer) later; the period there is
/// the mean device-clock step so far, else the declared one.
#[derive(Debug, Clone)]
pub(crate) struct Timeline {
    mode: TimelineMode,
    nominal: Option<SampleRate>,
    last_t_s: Option<f64>,
    segment_start_s: f64,
    segment_origin_s: f64,
    index_in_segment: usize,
    previous_device_s: Option<f64>,
    first_arrival_s: Option<f64>,
    segments: usize,
    unknown_gaps: usize,
    /// Device-clock steps within segments: count, sum, and Welford's running mean and
    /// sum of squared deviations.
    steps: usize,
    span_s: f64,
    step_mean_s: f64,
    step_m2: f64,
    long_steps: usize,
    /// Device-clock steps of zero (a stamp printed again), and the smallest positive one.
    still_steps: usize,
    finest_step_s: f64,
}

impl Timeline {
    pub fn new(mode: TimelineMode, nominal: Option<SampleRate>) -> Self {
        Self {
            mode,
            nominal,
            last_t_s: None,
            segment_start_s: 0.0,
            segment_origin_s: 0.0,
            index_in_segment: 0,
            previous_device_s: None,
            first_arrival_s: None,
            segments: 0,
            unknown_gaps: 0,
            steps: 0,
            span_s: 0.0,
            step_mean_s: 0.0,
            step_m2: 0.0,
            long_steps: 0,
            still_steps: 0,
            finest_step_s: f64::INFINITY,
        }
    }

    pub fn mode(&self) -> TimelineMode {
        self.mode
    }

    /// The mean device-clock step so far, when the clock has advanced.
    fn mean_step_s(&self) -> Option<f64> {
        (self.steps > 0 && self.span_s > 0.0).then(|| self.span_s / self.steps as f64)
    }

    /// The time of the next sample (`device_s` in device-clock mode; `arrival_s` when
    /// every sample so far has one), which starts a new segment when `new_segment`.
    pub fn push(
        &mut self,
        device_s: Option<f64>,
        arrival_s: Option<f64>,
        new_segment: bool,
    ) -> f64 {
        if self.last_t_s.is_none() {
            self.first_arrival_s = arrival_s;
        }
        if new_segment || self.last_t_s.is_none() {
            self.segments += 1;
            self.segment_start_s = match (self.last_t_s, self.mode) {
                (None, _) => 0.0,
                (Some(previous), TimelineMode::DeviceClock) => {
                    let period_s = self
                        .mean_step_s()
                        .or(self.nominal.map(SampleRate::period_s))
                        .unwrap_or(0.0);
                    match (arrival_s, self.first_arrival_s) {
                        (Some(a), Some(a0)) => (a - a0).max(previous + period_s),
                        _ => {
                            self.unknown_gaps += 1;
                            previous + RESET_GAP_S.max(period_s)
                        }
                    }
                }
                (Some(previous), TimelineMode::NominalRate(rate)) => {
                    previous + RESET_GAP_S.max(rate.period_s())
                }
            };
            self.segment_origin_s = device_s.unwrap_or(0.0);
            self.index_in_segment = 0;
            self.previous_device_s = None;
        }
        let t_s = match self.mode {
            TimelineMode::DeviceClock => {
                let device_s = device_s.unwrap_or(self.segment_origin_s);
                if let Some(previous) = self.previous_device_s {
                    let step_s = device_s - previous;
                    self.steps += 1;
                    self.span_s += step_s;
                    let delta = step_s - self.step_mean_s;
                    self.step_mean_s += delta / self.steps as f64;
                    self.step_m2 += delta * (step_s - self.step_mean_s);
                    self.long_steps += usize::from(step_s > GAP_WARNING_S);
                    match step_s > 0.0 {
                        true => self.finest_step_s = self.finest_step_s.min(step_s),
                        false => self.still_steps += 1,
                    }
                }
                self.previous_device_s = Some(device_s);
                self.segment_start_s + (device_s - self.segment_origin_s)
            }
            TimelineMode::NominalRate(rate) => {
                self.segment_start_s + self.index_in_segment as f64 * rate.period_s()
            }
        };
        self.index_in_segment += 1;
        self.last_t_s = Some(t_s);
        t_s
    }

    /// The arrival time of the first sample pushed, if it had one.
    pub fn first_arrival_s(&self) -> Option<f64> {
        self.first_arrival_s
    }

    /// The time of the last sample pushed.
    pub fn last_t_s(&self) -> Option<f64> {
        self.last_t_s
    }

    /// The source, rate, jitter and warnings of every sample pushed, into `resolved`.
    pub fn summarise(&self, resolved: &mut Resolved) {
        match self.mode {
            TimelineMode::DeviceClock => {
                resolved.source = TimeSource::DeviceClock;
                if let Some(mean_s) = self.mean_step_s() {
                    resolved.sample_rate_hz = Some(1.0 / mean_s);
                    resolved.jitter_s = Some((self.step_m2 / self.steps as f64).max(0.0).sqrt());
                    check_nominal(self.nominal, 1.0 / mean_s, self.span_s, resolved);
                }
                let still = self.still_steps as f64 / self.steps.max(1) as f64;
                if let Some(mean_s) = self.mean_step_s()
                    && still > analysis::timebase::COARSE_ZERO_FRACTION
                {
                    resolved.warnings.push(Warning::new(
                        WarningCode::TimestampsQuantised,
                        format!(
                            "{:.0} % of the device clock's steps are zero: the stamps step by {:.6} s, coarser than \
                             the {:.6} s between samples (too few printed digits, or millis() above 1 kHz); the \
                             analyses take the samples as consecutive and fit the rate by least squares",
                            100.0 * still,
                            self.finest_step_s,
                            mean_s
                        ),
                    ));
                }
                if self.long_steps > 0 {
                    resolved.warnings.push(Warning::new(
                        WarningCode::TimestampGap,
                        format!(
                            "{} steps of the device clock are longer than {GAP_WARNING_S} s (lines lost?)",
                            self.long_steps
                        ),
                    ));
                }
                if self.unknown_gaps > 0 {
                    resolved.warnings.push(Warning::new(
                        WarningCode::ResetGapUnknown,
                        format!(
                            "{} clock restarts without arrival times: each segment starts {RESET_GAP_S} s after the \
                             previous one (a lower bound) and is analysed on its own",
                            self.unknown_gaps
                        ),
                    ));
                }
            }
            TimelineMode::NominalRate(rate) => {
                resolved.source = TimeSource::NominalRate;
                resolved.sample_rate_hz = Some(rate.hz());
                if self.segments > 1 {
                    resolved.warnings.push(Warning::new(
                        WarningCode::ResetGapUnknown,
                        format!(
                            "{} board resets: without timestamps the time lost in each reset is unknown; \
                             each segment starts {RESET_GAP_S} s after the previous one (a lower bound) and is analysed on its own",
                            self.segments - 1
                        ),
                    ));
                }
            }
        }
    }
}

fn from_arrivals(
    arrivals: &[f64],
    segments: &[std::ops::Range<usize>],
    nominal: Option<SampleRate>,
    resolved: &mut Resolved,
) {
    // Each reset segment split again at pauses of the arrivals (a stalled sketch).
    let mut stretches: Vec<std::ops::Range<usize>> = Vec::new();
    for seg in segments {
        match analysis::timebase::plan_segments(&arrivals[seg.clone()]) {
            Ok(plan) => stretches.extend(
                plan.segments
                    .iter()
                    .map(|p| seg.start + p.start_index..seg.start + p.end_index),
            ),
            Err(_) => stretches.push(seg.clone()),
        }
    }
    // Pooled least-squares slope of arrival time against the index within each stretch.
    let (mut sxy, mut sxx, mut span_s) = (0.0, 0.0, 0.0);
    for seg in &stretches {
        let a = &arrivals[seg.clone()];
        let m = a.len() as f64;
        let j_mean = (m - 1.0) / 2.0;
        let a_mean = a.iter().sum::<f64>() / m;
        for (j, value) in a.iter().enumerate() {
            sxy += (j as f64 - j_mean) * (value - a_mean);
            sxx += (j as f64 - j_mean).powi(2);
        }
        span_s += a[a.len() - 1] - a[0];
    }
    let fitted_period_s = (sxx > 0.0 && sxy > 0.0).then(|| sxy / sxx);
    let period_s = match (nominal, fitted_period_s) {
        (Some(rate), Some(fitted)) => {
            check_nominal(nominal, 1.0 / fitted, span_s, resolved);
            if span_s >= MEASURED_RATE_MIN_SPAN_S {
                fitted
            } else {
                rate.period_s()
            }
        }
        (Some(rate), None) => rate.period_s(),
        (None, Some(fitted)) => fitted,
        (None, None) => {
            resolved.warnings.push(Warning::new(
                WarningCode::NoTimeBase,
                "arrival times do not advance and no nominal sample_rate_hz was given: sample times are unknown",
            ));
            return;
        }
    };
    resolved.source = TimeSource::ArrivalTimes;
    resolved.sample_rate_hz = Some(1.0 / period_s);
    let mut t_abs = Vec::with_capacity(arrivals.len());
    for seg in &stretches {
        let a = &arrivals[seg.clone()];
        let envelope = a
            .iter()
            .enumerate()
            .map(|(j, v)| v - j as f64 * period_s)
            .fold(f64::INFINITY, f64::min);
        let t0 = match t_abs.last() {
            Some(&previous) => envelope.max(previous + period_s),
            None => envelope,
        };
        t_abs.extend((0..a.len()).map(|j| t0 + j as f64 * period_s));
    }
    let residuals: Vec<f64> = arrivals.iter().zip(&t_abs).map(|(a, t)| a - t).collect();
    let mean = residuals.iter().sum::<f64>() / residuals.len() as f64;
    let variance =
        residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / residuals.len() as f64;
    resolved.jitter_s = Some(variance.sqrt());
    let origin = t_abs[0];
    resolved.start_arrival_s = Some(origin);
    resolved.t_s = t_abs.into_iter().map(|t| t - origin).collect();
}

fn check_nominal(
    nominal: Option<SampleRate>,
    measured_hz: f64,
    span_s: f64,
    resolved: &mut Resolved,
) {
    if let Some(rate) = nominal
        && span_s >= 2.0
        && (measured_hz / rate.hz() - 1.0).abs() > RATE_MISMATCH_REL
    {
        resolved.warnings.push(Warning::new(
            WarningCode::NominalRateMismatch,
            format!(
                "the stream was declared at {} Hz but the samples arrive at {measured_hz:.2} Hz{}",
                rate.hz(),
                if span_s >= MEASURED_RATE_MIN_SPAN_S {
                    "; the measured rate is used"
                } else {
                    ""
                }
            ),
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millis_wraps_at_two_to_the_32() {
        let mut clock = ClockTracker::new(DeviceClock::Millis);
        assert_eq!(clock.push(4_294_967_290.0), ClockStep::Next(4_294_967.290));
        // 4294967290 → 3 is a forward step of 9 ms across the wrap.
        match clock.push(3.0) {
            ClockStep::Next(t) => assert!((t - 4_294_967.299).abs() < 1e-6, "{t}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn micros_wrap_and_restart_and_backstep() {
        let mut clock = ClockTracker::new(DeviceClock::Micros);
        clock.push(4_294_960_000.0);
        assert!(matches!(clock.push(1_000.0), ClockStep::Next(_)));
        assert_eq!(clock.push(500.0), ClockStep::Backwards);
        let mut clock = ClockTracker::new(DeviceClock::Millis);
        clock.push(37_002.0);
        assert_eq!(clock.push(12.0), ClockStep::Restart(0.012));
        // A stamp no 32-bit counter holds (`37e031`, a corrupted line) is refused and
        // leaves the clock where it was.
        assert_eq!(clock.push(37e31), ClockStep::OutOfRange);
        assert_eq!(clock.push(4_294_967_296.0), ClockStep::OutOfRange);
        assert_eq!(clock.push(-1.0), ClockStep::OutOfRange);
        assert!(matches!(clock.push(14.0), ClockStep::Next(t) if (t - 0.014).abs() < 1e-12));
    }

    #[test]
    fn arrival_envelope_removes_latency() {
        // 100 Hz samples; chunks of 4 lines arrive 3 ms after the last line of the chunk.
        let n = 40;
        let arrival: Vec<f64> = (0..n)
            .map(|i| 5.0 + (i / 4 * 4 + 3) as f64 * 0.01 + 0.003)
            .collect();
        let nominal = SampleRate::new(100.0).ok();
        let resolved = resolve(
            &TimeInputs {
                arrival_s: Some(&arrival),
                segment_starts: &[0],
                nominal,
            },
            n,
        );
        assert_eq!(resolved.source, TimeSource::ArrivalTimes);
        assert!((resolved.t_s[39] - 0.39).abs() < 1e-9);
        // Lower envelope: the last line of each chunk is 3 ms late, the first 33 ms.
        assert!((resolved.start_arrival_s.unwrap() - 5.003).abs() < 1e-9);
        assert!(resolved.jitter_s.unwrap() > 0.005);
    }
}
