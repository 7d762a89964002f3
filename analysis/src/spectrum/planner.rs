//! The reusable FFT plan and window cache, and the per-segment transform that
//! every Welch-type estimate in this module is built on.

use std::collections::HashMap;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::window::{Detrend, Window, centred_ramp, detrend_and_window, segment_trend};
use crate::{Error, Result};

/// Caches FFT plans (realfft / RustFFT: real-to-complex, and complex for the
/// two-segments-at-once transform of [`welch`](super::welch)) and window
/// coefficients by length, so repeated spectra of the same segment length reuse them.
///
/// Build one per thread (or per request worker) and pass it to every call; the
/// RustFFT documentation asks for one planner reused, because plans share
/// twiddle tables. Computing Welch on three axes with one planner plans the FFT
/// once:
///
/// ```
/// use analysis::spectrum::{SpectrumPlanner, WelchConfig, welch};
/// use analysis::units::SampleRate;
///
/// let fs = SampleRate::new(1000.0).unwrap();
/// let axes: [Vec<f64>; 3] = std::array::from_fn(|a| {
///     (0..8192).map(|j| ((a + 1) as f64 * 0.37 * j as f64).sin()).collect()
/// });
/// let mut planner = SpectrumPlanner::new();
/// let config = WelchConfig::default();
/// let psds: Vec<_> = axes
///     .iter()
///     .map(|x| welch(&mut planner, x, fs, &config))
///     .collect::<Result<_, _>>()
///     .unwrap();
/// assert_eq!(psds.len(), 3);
/// assert_eq!(planner.cached_plans(), 1);
/// ```
///
/// Only lengths up to [`SpectrumPlanner::MAX_CACHED_LEN`] are kept: a whole-record
/// amplitude spectrum of an hour (3.6 M samples) is planned for that one call
/// and dropped, so a long-lived planner does not grow with every record length.
///
/// Not `Sync`-shared by design: wrap it in a `Mutex` if threads must share one,
/// and lock it only inside blocking work.
pub struct SpectrumPlanner {
    fft: RealFftPlanner<f64>,
    complex_fft: FftPlanner<f64>,
    plans: HashMap<usize, Arc<dyn RealToComplex<f64>>>,
    complex_plans: HashMap<usize, Arc<dyn Fft<f64>>>,
    windows: HashMap<(Window, usize), Arc<[f64]>>,
}

impl Default for SpectrumPlanner {
    fn default() -> Self {
        Self {
            fft: RealFftPlanner::new(),
            complex_fft: FftPlanner::new(),
            plans: HashMap::new(),
            complex_plans: HashMap::new(),
            windows: HashMap::new(),
        }
    }
}

impl std::fmt::Debug for SpectrumPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectrumPlanner")
            .field("plan_lengths", &self.plans.keys().collect::<Vec<_>>())
            .field(
                "complex_plan_lengths",
                &self.complex_plans.keys().collect::<Vec<_>>(),
            )
            .field("windows", &self.windows.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl SpectrumPlanner {
    /// Longest FFT / window length kept in the cache (2^16 samples).
    pub const MAX_CACHED_LEN: usize = 1 << 16;

    /// An empty planner.
    pub fn new() -> Self {
        Self::default()
    }

    /// The forward real FFT of length `len`: planned once and shared for
    /// `len ≤ MAX_CACHED_LEN`, planned afresh (and not kept) above.
    pub fn real_fft(&mut self, len: usize) -> Arc<dyn RealToComplex<f64>> {
        if len > Self::MAX_CACHED_LEN {
            return RealFftPlanner::new().plan_fft_forward(len);
        }
        let fft = &mut self.fft;
        Arc::clone(
            self.plans
                .entry(len)
                .or_insert_with(|| fft.plan_fft_forward(len)),
        )
    }

    /// The forward complex FFT of length `len`, cached as [`Self::real_fft`].
    pub(crate) fn complex_fft(&mut self, len: usize) -> Arc<dyn Fft<f64>> {
        if len > Self::MAX_CACHED_LEN {
            return FftPlanner::new().plan_fft_forward(len);
        }
        let fft = &mut self.complex_fft;
        Arc::clone(
            self.complex_plans
                .entry(len)
                .or_insert_with(|| fft.plan_fft_forward(len)),
        )
    }

    /// The periodic window `window` of length `len`: computed once and shared for
    /// `len ≤ MAX_CACHED_LEN`, computed afresh above.
    pub fn window(&mut self, window: Window, len: usize) -> Arc<[f64]> {
        if len > Self::MAX_CACHED_LEN {
            return window.coefficients(len).into();
        }
        Arc::clone(
            self.windows
                .entry((window, len))
                .or_insert_with(|| window.coefficients(len).into()),
        )
    }

    /// Number of distinct FFT lengths held in the cache (a length planned both
    /// as a real and as a complex FFT counts once).
    pub fn cached_plans(&self) -> usize {
        self.plans.len()
            + self
                .complex_plans
                .keys()
                .filter(|len| !self.plans.contains_key(len))
                .count()
    }

    /// Drops every cached plan and window.
    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// One segment → detrend → window → real FFT, with every buffer allocated once.
pub(crate) struct SegmentTransform {
    fft: Arc<dyn RealToComplex<f64>>,
    window: Arc<[f64]>,
    detrend: Detrend,
    ramp: Vec<f64>,
    ramp_norm: f64,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl SegmentTransform {
    pub(crate) fn new(
        planner: &mut SpectrumPlanner,
        window: Window,
        len: usize,
        detrend: Detrend,
    ) -> Self {
        let fft = planner.real_fft(len);
        let window = planner.window(window, len);
        let (ramp, ramp_norm) = if detrend == Detrend::Linear {
            centred_ramp(len)
        } else {
            (Vec::new(), 0.0)
        };
        let input = fft.make_input_vec();
        let output = fft.make_output_vec();
        let scratch = fft.make_scratch_vec();
        Self {
            fft,
            window,
            detrend,
            ramp,
            ramp_norm,
            input,
            output,
            scratch,
        }
    }

    /// The window coefficients in use.
    pub(crate) fn window(&self) -> &[f64] {
        &self.window
    }

    /// Transforms `segment` (length = the planned length); returns the
    /// `len/2 + 1` one-sided DFT bins `X_k = Σ_j w[j] x'[j] e^{−2πi jk/N}`.
    pub(crate) fn process(&mut self, segment: &[f64]) -> Result<&[Complex<f64>]> {
        if segment.len() != self.input.len() {
            return Err(Error::DimensionMismatch {
                parameter: "segment".into(),
                expected: format!("{} samples", self.input.len()),
                got: format!("{} samples", segment.len()),
            });
        }
        detrend_and_window(
            self.detrend,
            segment,
            &self.window,
            &self.ramp,
            self.ramp_norm,
            &mut self.input,
        );
        self.fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
            .map_err(|e| Error::invalid("segment_len", format!("FFT failed: {e}")))?;
        Ok(&self.output)
    }
}

/// Two segments → detrend → window → one complex FFT, accumulating the power
/// spectra of both: Welch's sum of periodograms at the cost of one complex FFT
/// per pair of segments instead of two real FFTs (and no real-FFT split pass).
///
/// ```text
/// z[j] = w[j] a'[j] + i w[j] b'[j],   Z = DFT_N(z)            (a', b' detrended)
/// A[k] = (Z[k] + conj Z[N−k]) / 2,    B[k] = (Z[k] − conj Z[N−k]) / 2i
/// |A[k]|² + |B[k]|² = (|Z[k]|² + |Z[(N−k) mod N]|²) / 2        (|u+v|² + |u−v|² = 2|u|² + 2|v|²)
/// ```
///
/// with A, B the DFTs of the windowed real segments. A lone last segment is
/// paired with zeros (B = 0), for which the identity holds as well. Only the
/// sums `|Z[k]|²` over pairs are kept, as (Σ Re², Σ Im²) per bin.
pub(crate) struct PairedPowerTransform {
    fft: Arc<dyn Fft<f64>>,
    window: Arc<[f64]>,
    detrend: Detrend,
    ramp: Vec<f64>,
    ramp_norm: f64,
    input: Vec<Complex<f64>>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    /// (Σ Re² Z[k], Σ Im² Z[k]) over the pairs so far, k = 0 … N−1.
    power: Vec<Complex<f64>>,
}

impl PairedPowerTransform {
    pub(crate) fn new(
        planner: &mut SpectrumPlanner,
        window: Window,
        len: usize,
        detrend: Detrend,
    ) -> Self {
        let fft = planner.complex_fft(len);
        let window = planner.window(window, len);
        let (ramp, ramp_norm) = if detrend == Detrend::Linear {
            centred_ramp(len)
        } else {
            (Vec::new(), 0.0)
        };
        let zero = Complex::new(0.0, 0.0);
        let scratch = vec![zero; fft.get_outofplace_scratch_len()];
        Self {
            fft,
            window,
            detrend,
            ramp,
            ramp_norm,
            input: vec![zero; len],
            output: vec![zero; len],
            scratch,
            power: vec![zero; len],
        }
    }

    /// The window coefficients in use.
    pub(crate) fn window(&self) -> &[f64] {
        &self.window
    }

    /// Adds `|A[k]|² + |B[k]|²` of segments `a` and `b` (or `|A[k]|²` alone) to the
    /// sums; returns Z, all N bins, from which [`separate`] recovers A and B.
    pub(crate) fn accumulate(&mut self, a: &[f64], b: Option<&[f64]>) -> Result<&[Complex<f64>]> {
        let len = self.input.len();
        for segment in std::iter::once(a).chain(b) {
            if segment.len() != len {
                return Err(Error::DimensionMismatch {
                    parameter: "segment".into(),
                    expected: format!("{len} samples"),
                    got: format!("{} samples", segment.len()),
                });
            }
        }
        let (ramp, norm) = (&self.ramp[..], self.ramp_norm);
        let (mean_a, slope_a) = segment_trend(self.detrend, a, ramp, norm);
        let window = &self.window[..];
        match b {
            Some(b) => {
                let (mean_b, slope_b) = segment_trend(self.detrend, b, ramp, norm);
                if self.detrend == Detrend::Linear {
                    for ((((z, &x), &y), &w), &t) in
                        self.input.iter_mut().zip(a).zip(b).zip(window).zip(ramp)
                    {
                        *z = Complex::new(
                            (x - mean_a - slope_a * t) * w,
                            (y - mean_b - slope_b * t) * w,
                        );
                    }
                } else {
                    for (((z, &x), &y), &w) in self.input.iter_mut().zip(a).zip(b).zip(window) {
                        *z = Complex::new((x - mean_a) * w, (y - mean_b) * w);
                    }
                }
            }
            None => {
                if self.detrend == Detrend::Linear {
                    for (((z, &x), &w), &t) in self.input.iter_mut().zip(a).zip(window).zip(ramp) {
                        *z = Complex::new((x - mean_a - slope_a * t) * w, 0.0);
                    }
                } else {
                    for ((z, &x), &w) in self.input.iter_mut().zip(a).zip(window) {
                        *z = Complex::new((x - mean_a) * w, 0.0);
                    }
                }
            }
        }
        self.fft.process_outofplace_with_scratch(
            &mut self.input,
            &mut self.output,
            &mut self.scratch,
        );
        for (p, z) in self.power.iter_mut().zip(&self.output) {
            p.re += z.re * z.re;
            p.im += z.im * z.im;
        }
        Ok(&self.output)
    }

    /// Σ over the segments accumulated of `|X_i[k]|²`, `k = 0 … ⌊N/2⌋`
    /// (two-sided values; the caller applies the one-sided factor).
    pub(crate) fn segment_power_sums(&self) -> Vec<f64> {
        let len = self.power.len();
        let at = |k: usize| self.power[k].re + self.power[k].im;
        (0..=len / 2)
            .map(|k| 0.5 * (at(k) + at((len - k) % len)))
            .collect()
    }
}

/// (A[k], B[k]) from Z[k] and Z[(N−k) mod N] of a [`PairedPowerTransform`]:
/// `A = (Z[k] + conj Z[N−k]) / 2`, `B = (Z[k] − conj Z[N−k]) / 2i`.
pub(crate) fn separate(z_k: Complex<f64>, z_minus_k: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    let mirror = z_minus_k.conj();
    let sum = z_k + mirror;
    let difference = z_k - mirror;
    (
        Complex::new(0.5 * sum.re, 0.5 * sum.im),
        Complex::new(0.5 * difference.im, -0.5 * difference.re),
    )
}

/// Multiplier that turns two-sided |X_k|² into one-sided values: 2 for every bin
/// except DC and (for even lengths) Nyquist, as `scipy.signal.welch`.
pub(crate) fn one_sided_factor(k: usize, len: usize) -> f64 {
    if k == 0 || (len.is_multiple_of(2) && k == len / 2) {
        1.0
    } else {
        2.0
    }
}
