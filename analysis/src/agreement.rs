//! Agreement of two sensors measuring the same vibration side by side (the Arduino
//! beside a professional accelerometer at the elbow): how much later the test
//! sensor sees the motion, how its weighted r.m.s. compares, how far single
//! 1-second values of the two differ (Bland–Altman), band by band how their
//! spectra compare, and the gain and offset that would bring the test sensor onto
//! the reference.
//!
//! ```text
//! input: reference r_k and test t_k of one axis, paired on one grid (fs)
//! lag:   c(L) = Σ_k (r_k − r̄)(t_{k+L} − t̄),  |L| ≤ max_lag,  L* = argmax c(L),
//!        refined by the parabola through c(L*−1), c(L*), c(L*+1);
//!        lag_s = L*/fs, positive when the test sensor is later
//! align: r_k with t_{k+round(L*)} over their common span
//! a_w:   a_w = r.m.s.(W (r − r̄)) and r.m.s.(W (t − t̄)) (W: the weighting),
//!        a_w_ratio = test / reference
//! Bland–Altman over n windows of window_s, not overlapping:
//!        d_i = a_w,i(test) − a_w,i(reference),  bias = mean d_i,
//!        SD = sqrt(Σ (d_i − bias)² / (n − 1)),  limits = bias ∓ 1.96 SD
//! bands: ratio_b = sqrt(Σ_{f ∈ b} G_tt / Σ_{f ∈ b} G_rr), one-third-octave b
//!        (Welch, Hann, ½ overlap), its coherence Σ γ²_f G_rr / Σ G_rr,
//!        |H1|_b = sqrt(Σ γ²_f G_tt / Σ G_rr) (= sqrt(Σ |H1|² G_rr / Σ G_rr): the test's own noise
//!        left out);
//!        H1 = G_rt / G_rr with coherence γ²
//! correction: gain = a_w(reference) / a_w(test),  offset = r̄ − gain · t̄
//!        (t' = gain · t + offset has the reference's weighted r.m.s. and mean)
//! ```
//!
//! The correction is a sensitivity and a zero offset, flat in frequency: what a
//! calibration record holds. A sensor whose response is not flat shows it in the
//! band ratios and in H1, which a single gain cannot correct.

use realfft::RealFftPlanner;
use realfft::num_complex::Complex;
use serde::Serialize;

use crate::spectrum::{
    SpectrumPlanner, Transmissibility, WelchConfig, cross_spectrum, third_octave_bands,
};
use crate::units::SampleRate;
use crate::weighting::{Weighting, WeightingFilter};
use crate::{Error, Result};

/// The z value of the 95 % limits of agreement (Bland and Altman, 1986).
pub const LIMITS_Z: f64 = 1.96;

/// How two records are compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgreementConfig {
    /// The frequency weighting of the weighted r.m.s. values.
    pub weighting: Weighting,
    /// The largest lag searched, either way, s.
    pub max_lag_s: f64,
    /// The length of the Bland–Altman windows, s.
    pub window_s: f64,
    /// Welch segment length of the spectra (H1, coherence, band ratios).
    pub segment_len: usize,
    /// Highest frequency the band ratios reach, Hz (default 0.4 × the grid's rate):
    /// 0.4 × the slower record's rate when one was interpolated onto a faster grid,
    /// where above it there is nothing of the slower to compare.
    pub max_band_hz: Option<f64>,
}

impl AgreementConfig {
    /// Hand-arm (`Wh`) or another weighting, a lag of up to 1 s, 1-s windows, and
    /// Welch segments of 1024 samples.
    pub fn new(weighting: Weighting) -> Self {
        Self {
            weighting,
            max_lag_s: 1.0,
            window_s: 1.0,
            segment_len: 1024,
            max_band_hz: None,
        }
    }
}

/// One one-third-octave band of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct BandRatio {
    /// Nominal mid-band frequency, Hz.
    pub nominal_hz: f64,
    /// Test over reference, r.m.s. in the band.
    pub ratio: f64,
    /// Coherence of the bins in the band, weighted by the reference's power in each.
    pub coherence: f64,
    /// |H1| in the band: the test's power coherent with the reference over the
    /// reference's, square-rooted. Unlike `ratio`, not raised by the test's own noise
    /// (a band with little vibration reads the sensor's response, not its noise floor).
    pub h1_magnitude: f64,
}

/// The gain and offset that bring the test sensor onto the reference, and the
/// agreement it would then have.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Correction {
    /// Multiply the test sensor's values by this …
    pub gain: f64,
    /// … then add this, m/s².
    pub offset_m_s2: f64,
    /// The Bland–Altman bias after the correction, m/s².
    pub bias_m_s2: f64,
    /// The limits of agreement after the correction, m/s².
    pub limits_of_agreement_m_s2: [f64; 2],
}

/// The agreement of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct AxisAgreement {
    /// How much later the test sensor sees the motion, s (negative: earlier).
    pub lag_s: f64,
    /// The weighted r.m.s. of the reference over the aligned span, m/s².
    pub reference_a_w_m_s2: f64,
    /// The weighted r.m.s. of the test sensor over the aligned span, m/s².
    pub test_a_w_m_s2: f64,
    /// Test over reference.
    pub a_w_ratio: f64,
    /// Mean of the windows' differences, test − reference, m/s².
    pub bias_m_s2: f64,
    /// Standard deviation of the differences (n − 1), m/s².
    pub sd_m_s2: f64,
    /// bias ∓ 1.96 SD, m/s².
    pub limits_of_agreement_m_s2: [f64; 2],
    /// The Bland–Altman windows compared.
    pub windows: usize,
    /// Their length, s.
    pub window_s: f64,
    /// The reference's weighted r.m.s. in each window, m/s².
    pub reference_windows_m_s2: Vec<f64>,
    /// The test sensor's weighted r.m.s. in each window, m/s².
    pub test_windows_m_s2: Vec<f64>,
    /// One-third-octave band ratios, ascending.
    pub bands: Vec<BandRatio>,
    /// H1 = G_rt / G_rr (test per unit reference) and its coherence.
    pub frequency_response: Transmissibility,
    /// The flat correction.
    pub correction: Correction,
}

/// Compares one axis of `test` with the same axis of `reference`, paired sample for
/// sample on one grid at `sample_rate` (see the module docs).
///
/// # Errors
/// [`Error::DimensionMismatch`] (`test`) when the lengths differ;
/// [`Error::InvalidParameter`] (`max_lag_s`, `window_s`, `segment_len`) for
/// values out of range; [`Error::InsufficientData`] (`reference`) when the aligned
/// span holds fewer than two windows or one Welch segment; [`Error::NonFinite`];
/// [`Error::InvalidParameter`] (`reference`, `test`) for a record without weighted
/// vibration on the axis.
pub fn axis_agreement(
    reference: &[f64],
    test: &[f64],
    sample_rate: SampleRate,
    config: &AgreementConfig,
) -> Result<AxisAgreement> {
    if test.len() != reference.len() {
        return Err(Error::DimensionMismatch {
            parameter: "test".into(),
            expected: format!("{} samples (as the reference)", reference.len()),
            got: format!("{} samples", test.len()),
        });
    }
    for (name, values) in [("reference", reference), ("test", test)] {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                parameter: name.into(),
                index,
            });
        }
    }
    let fs = sample_rate.hz();
    if !(config.max_lag_s.is_finite() && config.max_lag_s >= 0.0) {
        return Err(Error::invalid("max_lag_s", "must be a finite number ≥ 0"));
    }
    if !(config.window_s.is_finite() && config.window_s * fs >= 2.0) {
        return Err(Error::invalid("window_s", "must hold at least two samples"));
    }
    let window = (config.window_s * fs).round() as usize;
    let max_lag = ((config.max_lag_s * fs).round() as usize).min(reference.len() / 2);
    let lag = correlation_lag(reference, test, max_lag);
    let shift = lag.round() as isize;
    let (r, t) = aligned(reference, test, shift);
    let needed = (2 * window).max(config.segment_len);
    if r.len() < needed {
        return Err(Error::InsufficientData {
            parameter: "reference".into(),
            needed,
            got: r.len(),
        });
    }
    let filter = WeightingFilter::shared(config.weighting, sample_rate)?;
    // Weighted without their means: the weightings pass no d.c., and a filter
    // starting from rest would ring at a mean (gravity) switched on at once.
    let (mean_r, mean_t) = (mean(r), mean(t));
    let without = |values: &[f64], m: f64| -> Vec<f64> { values.iter().map(|v| v - m).collect() };
    let (wr, wt) = (
        filter.apply(&without(r, mean_r)),
        filter.apply(&without(t, mean_t)),
    );
    let (reference_a_w, test_a_w) = (rms(&wr), rms(&wt));
    // Below rounding (a constant record's mean removed leaves ~1e-14): no vibration.
    if reference_a_w <= 1e-12 * (1.0 + mean_r.abs()) {
        return Err(Error::invalid(
            "reference",
            "has no weighted vibration on this axis: nothing to compare with",
        ));
    }
    if test_a_w <= 1e-9 * reference_a_w {
        return Err(Error::invalid(
            "test",
            "has no weighted vibration on this axis (a dead or stuck axis): nothing to compare",
        ));
    }
    let reference_windows: Vec<f64> = wr.chunks_exact(window).map(rms).collect();
    let test_windows: Vec<f64> = wt.chunks_exact(window).map(rms).collect();
    let differences = |gain: f64| -> Vec<f64> {
        test_windows
            .iter()
            .zip(&reference_windows)
            .map(|(t, r)| gain * t - r)
            .collect()
    };
    let (bias, sd) = mean_and_sd(&differences(1.0));
    let gain = reference_a_w / test_a_w;
    let offset = mean_r - gain * mean_t;
    let (bias_after, sd_after) = mean_and_sd(&differences(gain));
    let mut planner = SpectrumPlanner::new();
    let welch = WelchConfig::hann(config.segment_len);
    let spectra = cross_spectrum(&mut planner, r, t, sample_rate, &welch)?;
    let frequency_response = spectra.transmissibility();
    let bands = band_ratios(
        &spectra.frequency_hz,
        &spectra.gxx_m2_s4_hz,
        &spectra.gyy_m2_s4_hz,
        &frequency_response.coherence,
        spectra.df_hz,
        config.max_band_hz.map_or(0.4 * fs, |m| m.min(0.4 * fs)),
    )?;
    Ok(AxisAgreement {
        lag_s: lag / fs,
        reference_a_w_m_s2: reference_a_w,
        test_a_w_m_s2: test_a_w,
        a_w_ratio: test_a_w / reference_a_w,
        bias_m_s2: bias,
        sd_m_s2: sd,
        limits_of_agreement_m_s2: limits(bias, sd),
        windows: reference_windows.len(),
        window_s: window as f64 / fs,
        reference_windows_m_s2: reference_windows,
        test_windows_m_s2: test_windows,
        bands,
        frequency_response,
        correction: Correction {
            gain,
            offset_m_s2: offset,
            bias_m_s2: bias_after,
            limits_of_agreement_m_s2: limits(bias_after, sd_after),
        },
    })
}

/// The lag of `test` behind `reference`, samples, within ±`max_lag`: the peak of
/// their cross-correlation (of the mean-removed records, through the FFT, zero
/// padded so that it does not wrap), refined by a parabola through its neighbours.
fn correlation_lag(reference: &[f64], test: &[f64], max_lag: usize) -> f64 {
    let n = reference.len();
    let len = (n + max_lag + 1).next_power_of_two();
    let mut planner = RealFftPlanner::<f64>::new();
    let (forward, inverse) = (planner.plan_fft_forward(len), planner.plan_fft_inverse(len));
    let spectrum_of = |values: &[f64]| -> Vec<Complex<f64>> {
        let m = mean(values);
        let mut padded = vec![0.0; len];
        for (p, v) in padded.iter_mut().zip(values) {
            *p = v - m;
        }
        let mut out = forward.make_output_vec();
        // Lengths are the plan's own: the transform cannot fail.
        let _ = forward.process(&mut padded, &mut out);
        out
    };
    let (fr, ft) = (spectrum_of(reference), spectrum_of(test));
    let mut product: Vec<Complex<f64>> = fr.iter().zip(&ft).map(|(a, b)| a.conj() * b).collect();
    // The inverse of a real signal's spectrum: its DC and Nyquist bins are real.
    product[0].im = 0.0;
    if let Some(last) = product.last_mut() {
        last.im = 0.0;
    }
    let mut correlation = inverse.make_output_vec();
    let _ = inverse.process(&mut product, &mut correlation);
    // c(L) for L ≥ 0 at index L, for L < 0 at len + L.
    let at = |lag: isize| -> f64 {
        let index = if lag >= 0 {
            lag as usize
        } else {
            (len as isize + lag) as usize
        };
        correlation[index]
    };
    let max_lag = max_lag as isize;
    let best = (-max_lag..=max_lag)
        .max_by(|a, b| at(*a).total_cmp(&at(*b)))
        .unwrap_or(0);
    if best.abs() == max_lag {
        return best as f64;
    }
    let (before, peak, after) = (at(best - 1), at(best), at(best + 1));
    let curvature = before - 2.0 * peak + after;
    let refinement = if curvature < 0.0 {
        0.5 * (before - after) / curvature
    } else {
        0.0
    };
    best as f64 + refinement.clamp(-0.5, 0.5)
}

/// `reference[k]` beside `test[k + shift]` over the span both cover.
fn aligned<'a>(reference: &'a [f64], test: &'a [f64], shift: isize) -> (&'a [f64], &'a [f64]) {
    let n = reference.len();
    let s = shift.unsigned_abs().min(n);
    if shift >= 0 {
        (&reference[..n - s], &test[s..])
    } else {
        (&reference[s..], &test[..n - s])
    }
}

/// The bands between the second bin and `high` (0.4 fs: below the anti-alias
/// roll-off of an ADXL345's output data rate), each holding at least one bin.
fn band_ratios(
    frequency_hz: &[f64],
    reference_psd: &[f64],
    test_psd: &[f64],
    coherence: &[f64],
    df_hz: f64,
    high: f64,
) -> Result<Vec<BandRatio>> {
    let low = (2.0 * df_hz).max(1.0);
    if high <= low {
        return Ok(Vec::new());
    }
    let mut ratios = Vec::new();
    for band in third_octave_bands(low, high)? {
        let (mut gr, mut gt, mut gamma, mut coherent, mut bins) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for (k, f) in frequency_hz.iter().enumerate() {
            if *f >= band.lower_hz && *f < band.upper_hz {
                gr += reference_psd[k];
                gt += test_psd[k];
                gamma += coherence[k] * reference_psd[k];
                coherent += coherence[k] * test_psd[k];
                bins += 1;
            }
        }
        if bins == 0 || gr <= 0.0 {
            continue;
        }
        ratios.push(BandRatio {
            nominal_hz: band.nominal_hz,
            ratio: (gt / gr).sqrt(),
            coherence: gamma / gr,
            h1_magnitude: (coherent / gr).sqrt(),
        });
    }
    Ok(ratios)
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

fn rms(values: &[f64]) -> f64 {
    (values.iter().map(|v| v * v).sum::<f64>() / values.len().max(1) as f64).sqrt()
}

/// Mean and sample standard deviation (n − 1; 0 for one value).
pub fn mean_and_sd(values: &[f64]) -> (f64, f64) {
    let m = mean(values);
    let n = values.len();
    if n < 2 {
        return (m, 0.0);
    }
    let ss: f64 = values.iter().map(|v| (v - m).powi(2)).sum();
    (m, (ss / (n - 1) as f64).sqrt())
}

/// The 95 % limits of agreement, bias ∓ 1.96 SD.
pub(crate) fn limits(bias: f64, sd: f64) -> [f64; 2] {
    [bias - LIMITS_Z * sd, bias + LIMITS_Z * sd]
}
