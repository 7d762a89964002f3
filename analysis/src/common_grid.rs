//! Two records on one clock, sample for sample: the output resampled onto the
//! input's grid, both read piece by piece ([`crate::replay`]), for the analyses
//! that compare two sensors of one session (transmissibility from a drill handle
//! to the elbow, a model's transfer function against the measured one).
//!
//! ```text
//! input:  its longest segment on its grid, sample k at t_k = start + k / fs_in
//! output: every segment on its grid, sample j at its fitted time s_j
//! pair k: (x_k, y(t_k)),  s_j ≤ t_k < s_{j+1},  u = (t_k − s_j) / (s_{j+1} − s_j)
//!         y(t_k) = Σ_{i=−15}^{16} y_{j+i} · h(u − i)
//!         h(x) = sinc(x) · I0(β √(1 − (x/16)²)) / I0(β),  β = 8   (Kaiser-windowed sinc)
//!         no pair unless the 32 samples around t_k are evenly spaced (within 1 %):
//!         not across a pause, a junction of segments or the output's ends
//! ```
//!
//! So two boards whose crystals differ, or whose declared rate is not the real
//! one, are compared at the same instants. Band-limited interpolation, because
//! a linear one is a low-pass filter of its own: averaged over the offsets it
//! multiplies the output's power by sinc²(f/fs)² (|H1| by sinc², 2 % low at 8 % of
//! the rate, 12 % at 20 %); the windowed sinc is within 10⁻⁴ of the amplitude up
//! to 0.35 fs, 1.1·10⁻⁴ at 0.4 fs (`analysis/tests/common_grid.rs`). The two records' times must be on one
//! clock (host arrival times, or a shared one). The output is read on a thread of
//! its own, a few pieces ahead of the input: both are read once, in lock-step, in
//! memory that does not grow with their length.

use std::sync::mpsc;

use crate::replay::{Columns, Replay};
use crate::timebase::{SegmentGrid, SegmentPlan, split_by_segment};
use crate::{Error, Result};

/// Largest relative difference of two records' fitted rates that resampling onto
/// one grid is trusted to correct; beyond it the two were not sampled as declared.
pub const MAX_RATE_MISMATCH_REL: f64 = 0.05;

/// The grid two records were paired on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommonGrid {
    /// The grid's rate: the input's longest segment's fitted rate, Hz.
    pub sample_rate_hz: f64,
    /// The input's fitted rate over the output's, over their declared ratio, minus 1
    /// (the clock mismatch corrected).
    pub rate_mismatch_rel: f64,
    /// Pairs handed out.
    pub pairs: usize,
}

/// Output samples on their grid, (fitted time, value), sent ahead of the input.
type OutputBatch = Result<Vec<(f64, f64)>>;

/// What gets each batch of pairs: (input samples, output samples).
pub type PairVisitor<'a> = dyn FnMut(&[f64], &[f64]) -> Result<()> + 'a;

/// Batches the output's reader may be ahead of the input's.
const BATCHES_AHEAD: usize = 4;

/// Pairs the input's longest segment with the output (see the module docs) and
/// calls `visit(input samples, output samples)` on consecutive batches of pairs,
/// in time order; `axis` (0, 1, 2: x, y, z) of each.
///
/// # Errors
/// [`Error::InsufficientData`] (`input`) when the input has no segment;
/// [`Error::InvalidParameter`] (`output`) when the rates differ by more than
/// [`MAX_RATE_MISMATCH_REL`] or the records share fewer than two instants;
/// the grids', the sources' and `visit`'s errors.
pub fn pair_on_common_grid(
    input_plan: &SegmentPlan,
    input: &mut dyn Replay,
    output_plan: &SegmentPlan,
    output: &mut (dyn Replay + Send),
    axis: usize,
    visit: &mut PairVisitor<'_>,
) -> Result<CommonGrid> {
    pair_on_common_grid_at(input_plan, input, output_plan, output, 1.0, axis, visit)
}

/// As [`pair_on_common_grid`], for two records declared at different rates:
/// `nominal_ratio` is the input's declared rate over the output's (e.g. 1000 / 400
/// for a 1 kHz reference beside a 400 Hz Arduino). The output is interpolated onto
/// the input's grid, which must be at least as fast (the interpolation does not
/// low-pass a faster output: pair the other way round); the clock mismatch corrected
/// is the fitted ratio over the declared one, within [`MAX_RATE_MISMATCH_REL`].
///
/// # Errors
/// As [`pair_on_common_grid`]; [`Error::InvalidParameter`] (`nominal_ratio`) unless
/// finite and positive, (`output`) for an output sampled faster than the input.
pub fn pair_on_common_grid_at(
    input_plan: &SegmentPlan,
    input: &mut dyn Replay,
    output_plan: &SegmentPlan,
    output: &mut (dyn Replay + Send),
    nominal_ratio: f64,
    axis: usize,
    visit: &mut PairVisitor<'_>,
) -> Result<CommonGrid> {
    if !(nominal_ratio.is_finite() && nominal_ratio > 0.0) {
        return Err(Error::invalid(
            "nominal_ratio",
            "must be a finite number > 0",
        ));
    }
    if axis > 2 {
        return Err(Error::invalid("axis", "must be 0, 1 or 2 (x, y, z)"));
    }
    let (Some(a), Some(b)) = (input_plan.longest(), output_plan.longest()) else {
        return Err(Error::InsufficientData {
            parameter: "input".into(),
            needed: 2,
            got: 0,
        });
    };
    let mismatch = a.sample_rate_hz / b.sample_rate_hz / nominal_ratio - 1.0;
    if mismatch.abs() > MAX_RATE_MISMATCH_REL {
        return Err(Error::invalid(
            "output",
            format!(
                "the streams' measured rates ({:.3} Hz and {:.3} Hz) are {:.1} % off their declared ratio \
                 ({nominal_ratio}): more than a clock mismatch; check the declared rates",
                a.sample_rate_hz,
                b.sample_rate_hz,
                100.0 * mismatch.abs(),
            ),
        ));
    }
    if b.sample_rate_hz > a.sample_rate_hz * (1.0 + MAX_RATE_MISMATCH_REL) {
        return Err(Error::invalid(
            "output",
            format!(
                "the output ({:.3} Hz) is sampled faster than the input ({:.3} Hz): pair them the other way \
                 round",
                b.sample_rate_hz, a.sample_rate_hz
            ),
        ));
    }
    let longest = input_plan
        .segments
        .iter()
        .position(|s| std::ptr::eq(s, a))
        .expect("the longest segment is one of the plan's");
    let max_gap = 1.5 / b.sample_rate_hz;
    let (sender, receiver) = mpsc::sync_channel::<OutputBatch>(BATCHES_AHEAD);
    let (paired, output_read) = std::thread::scope(|scope| {
        let reader = scope.spawn(move || read_output(output_plan, output, axis, &sender));
        let paired = (|| -> Result<usize> {
            let mut cursor = OutputCursor::new(receiver);
            let mut grid = SegmentGrid::new(a);
            let (mut gridded, mut ia, mut ib) = (vec![Vec::new()], Vec::new(), Vec::new());
            let (mut k, mut pairs) = (0usize, 0usize);
            let (mut first, mut segment_cursor) = (0, 0);
            input.replay(Columns::All, &mut |piece| {
                let len = piece.len();
                split_by_segment(
                    input_plan,
                    &mut segment_cursor,
                    first,
                    piece,
                    |s, _, part| {
                        if s != longest {
                            return Ok(());
                        }
                        gridded[0].clear();
                        grid.push(part.t_s, &[part.axes[axis]], &mut gridded)?;
                        ia.clear();
                        ib.clear();
                        for value in &gridded[0] {
                            let t = a.start_s + k as f64 / a.sample_rate_hz;
                            k += 1;
                            if let Some(y) = cursor.at(t, max_gap)? {
                                ia.push(*value);
                                ib.push(y);
                            }
                        }
                        pairs += ia.len();
                        if ia.is_empty() {
                            Ok(())
                        } else {
                            visit(&ia, &ib)
                        }
                    },
                )?;
                first += len;
                Ok(())
            })?;
            Ok(pairs)
        })();
        // The cursor, and with it the receiver, is gone: the reader stops at its
        // next batch if it has not ended.
        let output_read = reader.join().unwrap_or_else(|_| {
            Err(Error::Source {
                reason: "internal: the output's reader panicked".into(),
            })
        });
        (paired, output_read)
    });
    // A reader that failed on its own (not because the pairing ended first) decides.
    if let Err(e) = output_read
        && !matches!(&e, Error::Source { reason } if reason == RECEIVER_GONE)
    {
        return Err(e);
    }
    let pairs = paired?;
    if pairs < 2 {
        return Err(Error::invalid(
            "output",
            "the two streams do not overlap in time",
        ));
    }
    Ok(CommonGrid {
        sample_rate_hz: a.sample_rate_hz,
        rate_mismatch_rel: mismatch,
        pairs,
    })
}

/// The longest segment of a record on its grid, each axis (x, y, z), at most
/// `max_samples` from its start: (its start, its fitted rate, the values), sample k
/// at start + k / rate. For an analysis of one record against values logged on
/// another clock ([`crate::logged`]).
///
/// # Errors
/// [`Error::InsufficientData`] (`input`) when the record has no segment; the
/// grid's and the source's errors.
pub fn longest_on_grid(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    max_samples: usize,
) -> Result<(f64, f64, [Vec<f64>; 3])> {
    let Some(a) = plan.longest() else {
        return Err(Error::InsufficientData {
            parameter: "input".into(),
            needed: 2,
            got: 0,
        });
    };
    let longest = plan
        .segments
        .iter()
        .position(|s| std::ptr::eq(s, a))
        .expect("the longest segment is one of the plan's");
    let mut grid = SegmentGrid::new(a);
    let mut out: [Vec<f64>; 3] = Default::default();
    let mut gridded = vec![Vec::new(), Vec::new(), Vec::new()];
    let (mut first, mut cursor) = (0, 0);
    source.replay(Columns::All, &mut |piece| {
        let len = piece.len();
        split_by_segment(plan, &mut cursor, first, piece, |s, _, part| {
            if s != longest || out[0].len() >= max_samples {
                return Ok(());
            }
            for g in &mut gridded {
                g.clear();
            }
            grid.push(part.t_s, &part.axes, &mut gridded)?;
            for (o, g) in out.iter_mut().zip(&gridded) {
                let room = max_samples - o.len();
                o.extend_from_slice(&g[..room.min(g.len())]);
            }
            Ok(())
        })?;
        first += len;
        Ok(())
    })?;
    Ok((a.start_s, a.sample_rate_hz, out))
}

/// Why the output's reader stopped early: the pairing no longer needs it.
const RECEIVER_GONE: &str = "the pairing ended before the output";

/// Every segment of the output on its grid, sent with its fitted times.
fn read_output(
    plan: &SegmentPlan,
    output: &mut (dyn Replay + Send),
    axis: usize,
    sender: &mpsc::SyncSender<OutputBatch>,
) -> Result<()> {
    let gone = || Error::Source {
        reason: RECEIVER_GONE.into(),
    };
    let mut grid: Option<(usize, SegmentGrid<'_>, usize)> = None;
    let mut gridded = vec![Vec::new()];
    let (mut first, mut cursor) = (0, 0);
    let read = output.replay(Columns::All, &mut |piece| {
        let len = piece.len();
        let mut samples = Vec::new();
        split_by_segment(plan, &mut cursor, first, piece, |s, _, part| {
            let segment = &plan.segments[s];
            if grid.as_ref().is_none_or(|(i, _, _)| *i != s) {
                grid = Some((s, SegmentGrid::new(segment), 0));
            }
            let (_, g, k) = grid.as_mut().expect("set above");
            gridded[0].clear();
            g.push(part.t_s, &[part.axes[axis]], &mut gridded)?;
            for v in &gridded[0] {
                samples.push((segment.start_s + *k as f64 / segment.sample_rate_hz, *v));
                *k += 1;
            }
            Ok(())
        })?;
        first += len;
        if samples.is_empty() {
            return Ok(());
        }
        sender.send(Ok(samples)).map_err(|_| gone())
    });
    if let Err(e) = &read
        && !matches!(e, Error::Source { reason } if reason == RECEIVER_GONE)
    {
        // Tell the pairing, which waits for the next batch, then report it.
        let _ = sender.send(Err(e.clone()));
    }
    read
}

/// Output samples on each side of an instant that its interpolation reads.
const HALF_TAPS: usize = 16;

/// Phases of the interpolation kernel tabulated between two samples.
const PHASES: usize = 1024;

/// The Kaiser window's β: side lobes ≈ 80 dB down.
const KAISER_BETA: f64 = 8.0;

/// The kernel h(u − i) for i = 1 − HALF_TAPS … HALF_TAPS at u = p / PHASES,
/// p = 0 … PHASES (one phase more, for interpolating between phases), each
/// phase's taps scaled to sum to 1 (a constant, gravity, comes through exactly).
fn kernel_table() -> Vec<[f64; 2 * HALF_TAPS]> {
    let half = HALF_TAPS as f64;
    let i0_beta = bessel_i0(KAISER_BETA);
    (0..=PHASES)
        .map(|p| {
            let u = p as f64 / PHASES as f64;
            let mut taps: [f64; 2 * HALF_TAPS] = std::array::from_fn(|tap| {
                let x = u - (tap as f64 + 1.0 - half);
                let r = x / half;
                if r.abs() >= 1.0 {
                    return 0.0;
                }
                let sinc = if x == 0.0 {
                    1.0
                } else {
                    (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
                };
                sinc * bessel_i0(KAISER_BETA * (1.0 - r * r).sqrt()) / i0_beta
            });
            let sum: f64 = taps.iter().sum();
            for h in &mut taps {
                *h /= sum;
            }
            taps
        })
        .collect()
}

/// The modified Bessel function I0 by its power series (converges for any x; β ≤ 20 here).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term, q) = (1.0, 1.0, x * x / 4.0);
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

/// The output's samples read ahead, around the instant the pairing is at.
struct OutputCursor {
    receiver: Option<mpsc::Receiver<OutputBatch>>,
    batch: std::vec::IntoIter<(f64, f64)>,
    /// Consecutive output samples around the last instant asked for.
    window: std::collections::VecDeque<(f64, f64)>,
    kernel: Vec<[f64; 2 * HALF_TAPS]>,
}

impl OutputCursor {
    fn new(receiver: mpsc::Receiver<OutputBatch>) -> Self {
        Self {
            receiver: Some(receiver),
            batch: Vec::new().into_iter(),
            window: std::collections::VecDeque::with_capacity(4 * HALF_TAPS),
            kernel: kernel_table(),
        }
    }

    /// The output's next sample (time, value), `None` once it has ended.
    fn next(&mut self) -> Result<Option<(f64, f64)>> {
        loop {
            if let Some(sample) = self.batch.next() {
                return Ok(Some(sample));
            }
            let Some(receiver) = &self.receiver else {
                return Ok(None);
            };
            match receiver.recv() {
                Ok(batch) => self.batch = batch?.into_iter(),
                Err(_) => {
                    self.receiver = None; // the output has ended
                    return Ok(None);
                }
            }
        }
    }

    /// The output interpolated at `t` (which never decreases from one call to the
    /// next), `None` where the samples around it are not evenly spaced (a pause,
    /// a junction of segments, the output's ends).
    fn at(&mut self, t: f64, max_gap: f64) -> Result<Option<f64>> {
        // Keep HALF_TAPS samples at or before t, reading until HALF_TAPS lie after
        // it (trimmed as it reads: an output that starts long before the input is
        // not held).
        loop {
            while self.window.len() > HALF_TAPS && self.window[HALF_TAPS].0 <= t {
                self.window.pop_front();
            }
            let after = self
                .window
                .iter()
                .rev()
                .take(HALF_TAPS)
                .filter(|(s, _)| *s > t)
                .count();
            if after == HALF_TAPS {
                break;
            }
            match self.next()? {
                Some(sample) => self.window.push_back(sample),
                None => break,
            }
        }
        if self.window.len() < 2 * HALF_TAPS {
            return Ok(None);
        }
        let (s0, s1) = (self.window[HALF_TAPS - 1].0, self.window[HALF_TAPS].0);
        if !(s0 <= t && t < s1) {
            return Ok(None); // before the output starts, or after it ends
        }
        let dt = s1 - s0;
        let w = &self.window;
        let even = dt <= max_gap
            && (1..2 * HALF_TAPS).all(|i| ((w[i].0 - w[i - 1].0) - dt).abs() <= 0.01 * dt);
        if !even {
            return Ok(None);
        }
        let position = (t - s0) / dt * PHASES as f64;
        let phase = (position as usize).min(PHASES - 1);
        let between = position - phase as f64;
        let (h0, h1) = (&self.kernel[phase], &self.kernel[phase + 1]);
        let mut y = 0.0;
        for (tap, (_, v)) in w.iter().take(2 * HALF_TAPS).enumerate() {
            y += v * (h0[tap] + between * (h1[tap] - h0[tap]));
        }
        Ok(Some(y))
    }
}
