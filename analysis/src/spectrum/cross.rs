//! Cross-spectral density, magnitude-squared coherence and the H1
//! transmissibility estimate between an input and an output signal.

use realfft::num_complex::Complex;
use serde::Serialize;

use super::planner::{PairedPowerTransform, SpectrumPlanner, one_sided_factor, separate};
use super::welch::{WelchConfig, bin_frequencies, rename_samples, window_sums};
use crate::units::SampleRate;
use crate::{Error, Result};

/// Welch auto- and cross-spectra of an input x and an output y, one-sided,
/// density scaling, in (input unit)·(output unit)/Hz — (m/s²)²/Hz for two
/// accelerations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossSpectrum {
    /// Bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Input auto-spectrum G_xx, (m/s²)²/Hz.
    pub gxx_m2_s4_hz: Vec<f64>,
    /// Output auto-spectrum G_yy, (m/s²)²/Hz.
    pub gyy_m2_s4_hz: Vec<f64>,
    /// Real part of the cross-spectrum G_xy, (m/s²)²/Hz.
    pub gxy_re_m2_s4_hz: Vec<f64>,
    /// Imaginary part of G_xy, (m/s²)²/Hz.
    pub gxy_im_m2_s4_hz: Vec<f64>,
    /// Bin spacing, Hz.
    pub df_hz: f64,
    /// Number of segments averaged (coherence is identically 1 for one segment).
    pub segments: usize,
    /// How the records were segmented.
    pub config: WelchConfig,
}

/// The H1 frequency-response (transmissibility) estimate output/input, with
/// its coherence.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Transmissibility {
    /// Bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Re H1 (dimensionless for two accelerations).
    pub real: Vec<f64>,
    /// Im H1.
    pub imag: Vec<f64>,
    /// |H1|, output amplitude per unit input amplitude.
    pub magnitude: Vec<f64>,
    /// arg H1 in (−π, π], rad; negative for an output that lags (a pure delay τ
    /// gives −2π f τ, wrapped).
    pub phase_rad: Vec<f64>,
    /// Magnitude-squared coherence γ² in [0, 1].
    pub coherence: Vec<f64>,
    /// Bin spacing, Hz.
    pub df_hz: f64,
    /// Number of segments averaged.
    pub segments: usize,
    /// How the records were segmented.
    pub config: WelchConfig,
}

impl CrossSpectrum {
    /// G_xy at bin `k` as a complex number, `None` past the last bin.
    pub fn gxy(&self, k: usize) -> Option<Complex<f64>> {
        Some(Complex::new(
            *self.gxy_re_m2_s4_hz.get(k)?,
            *self.gxy_im_m2_s4_hz.get(k)?,
        ))
    }

    /// Magnitude-squared coherence per bin:
    ///
    /// ```text
    /// γ²[k] = |G_xy[k]|² / (G_xx[k] · G_yy[k])      0 where G_xx·G_yy = 0
    /// ```
    /// As `scipy.signal.coherence`. In [0, 1] by Cauchy–Schwarz (clamped against
    /// rounding); 1 for a noise-free linear system, ≈ 1/M for independent
    /// signals averaged over M segments (bias of the estimator, Bendat & Piersol
    /// 2010, §9.2.3).
    pub fn coherence(&self) -> Vec<f64> {
        (0..self.frequency_hz.len())
            .map(|k| {
                let denom = self.gxx_m2_s4_hz[k] * self.gyy_m2_s4_hz[k];
                let num = self.gxy_re_m2_s4_hz[k].powi(2) + self.gxy_im_m2_s4_hz[k].powi(2);
                if denom > 0.0 {
                    (num / denom).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The H1 estimate and its coherence:
    ///
    /// ```text
    /// H1[k] = G_xy[k] / G_xx[k]         0 where G_xx[k] = 0
    /// ```
    /// H1 is unbiased by noise on the output (Bendat & Piersol 2010, §9.2.5),
    /// biased low by noise on the input.
    pub fn transmissibility(&self) -> Transmissibility {
        let h: Vec<Complex<f64>> = (0..self.frequency_hz.len())
            .map(|k| {
                let gxx = self.gxx_m2_s4_hz[k];
                let gxy = Complex::new(self.gxy_re_m2_s4_hz[k], self.gxy_im_m2_s4_hz[k]);
                if gxx > 0.0 {
                    gxy / gxx
                } else {
                    Complex::new(0.0, 0.0)
                }
            })
            .collect();
        Transmissibility {
            frequency_hz: self.frequency_hz.clone(),
            real: h.iter().map(|z| z.re).collect(),
            imag: h.iter().map(|z| z.im).collect(),
            magnitude: h.iter().map(|z| z.norm()).collect(),
            phase_rad: h.iter().map(|z| z.arg()).collect(),
            coherence: self.coherence(),
            df_hz: self.df_hz,
            segments: self.segments,
            config: self.config,
        }
    }
}

/// Welch cross-spectral density between `input` (x) and `output` (y), with both
/// auto-spectra from the same segments:
///
/// ```text
/// G_xy[k] = c_k / (fs · Σ w²) · (1/M) Σ_i conj(X_i[k]) · Y_i[k]
/// G_xx[k] = c_k / (fs · Σ w²) · (1/M) Σ_i |X_i[k]|²
/// ```
/// with X_i, Y_i, c_k as in [`welch`](super::welch()). Matches `scipy.signal.csd(x, y, …,
/// scaling='density')` (its convention: the conjugate on the first argument) and
/// `scipy.signal.welch` for G_xx, G_yy.
///
/// # Errors
/// As [`welch`](super::welch()) with parameter names `input` and `output`;
/// [`Error::DimensionMismatch`] naming `output` when the lengths differ. Both
/// records must share one sample rate (they are simultaneous samples).
pub fn cross_spectrum(
    planner: &mut SpectrumPlanner,
    input: &[f64],
    output: &[f64],
    sample_rate: SampleRate,
    config: &WelchConfig,
) -> Result<CrossSpectrum> {
    let segments = config
        .check_record("samples", input)
        .map_err(|e| rename_samples(e, "input"))?;
    if output.len() != input.len() {
        return Err(Error::DimensionMismatch {
            parameter: "output".into(),
            expected: format!("{} samples (as input)", input.len()),
            got: format!("{} samples", output.len()),
        });
    }
    config
        .check_record("samples", output)
        .map_err(|e| rename_samples(e, "output"))?;

    let n = config.segment_len;
    let bins = n / 2 + 1;
    // Two segments of each record per complex FFT, as in `welch` (G_xx and G_yy
    // are its sums exactly); X_i, Y_i are separated from the packed spectra for G_xy.
    let mut tx = PairedPowerTransform::new(planner, config.window, n, config.detrend);
    let mut ty = PairedPowerTransform::new(planner, config.window, n, config.detrend);
    let mut gxy = vec![Complex::new(0.0, 0.0); bins];
    for i in (0..segments).step_by(2) {
        let pair = i + 1 < segments;
        let zx = tx.accumulate(
            config.segment(input, i),
            pair.then(|| config.segment(input, i + 1)),
        )?;
        let zy = ty.accumulate(
            config.segment(output, i),
            pair.then(|| config.segment(output, i + 1)),
        )?;
        for (k, g) in gxy.iter_mut().enumerate() {
            let m = (n - k) % n;
            let (xa, xb) = separate(zx[k], zx[m]);
            let (ya, yb) = separate(zy[k], zy[m]);
            *g += xa.conj() * ya;
            if pair {
                *g += xb.conj() * yb;
            }
        }
    }
    let gxx = tx.segment_power_sums();
    let gyy = ty.segment_power_sums();
    let (_, s2) = window_sums(tx.window());
    let scale = 1.0 / (sample_rate.hz() * s2 * segments as f64);
    let factor = |k: usize| scale * one_sided_factor(k, n);
    Ok(CrossSpectrum {
        frequency_hz: bin_frequencies(n, sample_rate),
        gxx_m2_s4_hz: gxx.iter().enumerate().map(|(k, v)| v * factor(k)).collect(),
        gyy_m2_s4_hz: gyy.iter().enumerate().map(|(k, v)| v * factor(k)).collect(),
        gxy_re_m2_s4_hz: gxy
            .iter()
            .enumerate()
            .map(|(k, v)| v.re * factor(k))
            .collect(),
        gxy_im_m2_s4_hz: gxy
            .iter()
            .enumerate()
            .map(|(k, v)| v.im * factor(k))
            .collect(),
        df_hz: config.df_hz(sample_rate),
        segments,
        config: *config,
    })
}

/// The H1 transmissibility from `input` to `output` (e.g. drill handle → elbow):
/// [`cross_spectrum`] followed by [`CrossSpectrum::transmissibility`].
///
/// ```text
/// H1(f) = G_xy(f) / G_xx(f),   γ²(f) = |G_xy|² / (G_xx G_yy)
/// ```
/// Read |H1| only where γ² is close to 1: there the output is linearly explained
/// by the input. Random error of |H1| ≈ √(1 − γ²) / (|γ| √(2M)) for M segments
/// (Bendat & Piersol 2010, Table 9.6).
///
/// # Errors
/// As [`cross_spectrum`].
pub fn transmissibility(
    planner: &mut SpectrumPlanner,
    input: &[f64],
    output: &[f64],
    sample_rate: SampleRate,
    config: &WelchConfig,
) -> Result<Transmissibility> {
    Ok(cross_spectrum(planner, input, output, sample_rate, config)?.transmissibility())
}
