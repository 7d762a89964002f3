//! Data windows and per-segment detrending.
//!
//! Every window here is a *generalised cosine* window in its **periodic**
//! (DFT-even) form, the form `scipy.signal.get_window(name, n, fftbins=True)`
//! returns and `scipy.signal.welch` uses:
//!
//! ```text
//! w[j] = Σ_k (−1)^k · a_k · cos(2π k j / N),   j = 0 … N−1
//! ```
//!
//! | window        | a_0 … a_4                                                  | source |
//! |---------------|------------------------------------------------------------|--------|
//! | `Rectangular` | 1                                                          | scipy `boxcar` |
//! | `Hann`        | 0.5, 0.5                                                   | scipy `hann` |
//! | `Hamming`     | 0.54, 0.46                                                 | scipy `hamming` |
//! | `Blackman`    | 0.42, 0.50, 0.08                                           | scipy `blackman` |
//! | `FlatTop`     | 0.21557895, 0.41663158, 0.277263158, 0.083578947, 0.006947368 | scipy `flattop` (D'Antona & Ferrero 2006, p. 70) |
//!
//! Two gains matter for scaling (Heinzel, Rüdiger & Schilling 2002, "Spectrum and
//! spectral density estimation by the DFT", §9):
//!
//! ```text
//! coherent gain  S1 = Σ w[j]          amplitude of a bin-centred sine: 2|X_k| / S1
//! power sum      S2 = Σ w[j]²         density:  P_k = |X_k|² / (fs · S2)
//! ENBW           = fs · S2 / S1²      Hz; in bins: N · S2 / S1²  (Hann: 1.5)
//! ```

use std::f64::consts::TAU;

/// A data window applied to each segment before the FFT (periodic form).
///
/// Serialised in snake_case: `"hann"`, `"hamming"`, `"rectangular"`,
/// `"flat_top"`, `"blackman"`. See the [module docs](self) for the
/// coefficients.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub enum Window {
    /// Hann (raised cosine), `0.5 − 0.5 cos(2πj/N)`. The Welch default.
    #[default]
    Hann,
    /// Hamming, `0.54 − 0.46 cos(2πj/N)`.
    Hamming,
    /// Rectangular (no window, "boxcar"): exact for bin-centred sines, worst leakage.
    Rectangular,
    /// Five-term flat top (scipy `flattop`): amplitude error < 0.01 dB anywhere in
    /// a bin, at the price of an ENBW of ≈ 3.77 bins.
    FlatTop,
    /// Classic Blackman, `0.42 − 0.5 cos(2πj/N) + 0.08 cos(4πj/N)`.
    Blackman,
}

impl Window {
    /// The cosine-series coefficients a_k (see the module table).
    pub fn cosine_coefficients(self) -> &'static [f64] {
        match self {
            Self::Rectangular => &[1.0],
            Self::Hann => &[0.5, 0.5],
            Self::Hamming => &[0.54, 0.46],
            Self::Blackman => &[0.42, 0.50, 0.08],
            Self::FlatTop => &[
                0.21557895,
                0.41663158,
                0.277263158,
                0.083578947,
                0.006947368,
            ],
        }
    }

    /// The periodic window of length `len` (empty for `len == 0`).
    ///
    /// ```text
    /// w[j] = Σ_k (−1)^k a_k cos(2π k j / len)
    /// ```
    /// Matches `scipy.signal.get_window(name, len, fftbins=True)`.
    pub fn coefficients(self, len: usize) -> Vec<f64> {
        let a = self.cosine_coefficients();
        let n = len as f64;
        (0..len)
            .map(|j| {
                let x = TAU * j as f64 / n;
                a.iter()
                    .enumerate()
                    .map(|(k, &ak)| {
                        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                        sign * ak * (k as f64 * x).cos()
                    })
                    .sum()
            })
            .collect()
    }

    /// Equivalent noise bandwidth in bins, `N · Σw² / (Σw)²` (Hann → 1.5,
    /// rectangular → 1). Multiply by `fs / N` for hertz.
    ///
    /// Returns `None` for `len == 0`.
    pub fn enbw_bins(self, len: usize) -> Option<f64> {
        if len == 0 {
            return None;
        }
        let w = self.coefficients(len);
        let s1: f64 = w.iter().sum();
        let s2: f64 = w.iter().map(|v| v * v).sum();
        Some(len as f64 * s2 / (s1 * s1))
    }
}

/// What is removed from each segment before windowing, as `scipy.signal.welch`'s
/// `detrend` argument.
///
/// ```text
/// None      x'[j] = x[j]
/// Constant  x'[j] = x[j] − mean(x)                      (scipy detrend='constant')
/// Linear    x'[j] = x[j] − (a + b·j), least squares     (scipy detrend='linear')
/// ```
/// Serialised in snake_case: `"none"`, `"constant"`, `"linear"`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub enum Detrend {
    /// Keep the segment as it is (the DC bin then holds the mean, e.g. gravity).
    None,
    /// Subtract the segment mean. The Welch default.
    #[default]
    Constant,
    /// Subtract the least-squares straight line (removes slow drift too).
    Linear,
}

/// Applies detrend and window to one segment, writing `out[j] = w[j] · x'[j]`.
///
/// `ramp` must hold `j − (n−1)/2` for `Detrend::Linear` (ignored otherwise) and
/// `ramp_norm` its sum of squares. All slices have the same length (checked by
/// the callers, which build them).
pub(crate) fn detrend_and_window(
    detrend: Detrend,
    segment: &[f64],
    window: &[f64],
    ramp: &[f64],
    ramp_norm: f64,
    out: &mut [f64],
) {
    let (mean, slope) = segment_trend(detrend, segment, ramp, ramp_norm);
    match detrend {
        Detrend::None => {
            for ((o, &x), &w) in out.iter_mut().zip(segment).zip(window) {
                *o = x * w;
            }
        }
        Detrend::Constant => {
            for ((o, &x), &w) in out.iter_mut().zip(segment).zip(window) {
                *o = (x - mean) * w;
            }
        }
        Detrend::Linear => {
            for (((o, &x), &w), &t) in out.iter_mut().zip(segment).zip(window).zip(ramp) {
                *o = (x - mean - slope * t) * w;
            }
        }
    }
}

/// The trend `detrend` removes from `segment`, as (mean, slope): `x'[j] = x[j] −
/// mean − slope · ramp[j]` (module docs; mean = slope = 0 for `None`, slope = 0
/// for `Constant`). `ramp` and `ramp_norm` as for [`detrend_and_window`].
pub(crate) fn segment_trend(
    detrend: Detrend,
    segment: &[f64],
    ramp: &[f64],
    ramp_norm: f64,
) -> (f64, f64) {
    let mean = || lane_dot(segment, None) / segment.len() as f64;
    match detrend {
        Detrend::None => (0.0, 0.0),
        Detrend::Constant => (mean(), 0.0),
        Detrend::Linear => {
            // Least-squares slope against the centred sample index.
            let slope = if ramp_norm > 0.0 {
                lane_dot(segment, Some(ramp)) / ramp_norm
            } else {
                0.0
            };
            (mean(), slope)
        }
    }
}

/// Σ x[j] (`y` = `None`) or Σ x[j]·y[j], in four interleaved partial sums
/// (four independent add chains, which the compiler keeps in vector lanes)
/// joined pairwise, plus the remainder.
fn lane_dot(x: &[f64], y: Option<&[f64]>) -> f64 {
    let mut acc = [0.0_f64; 4];
    let mut tail = 0.0;
    match y {
        None => {
            let chunks = x.chunks_exact(4);
            tail += chunks.remainder().iter().sum::<f64>();
            for c in chunks {
                for (a, v) in acc.iter_mut().zip(c) {
                    *a += v;
                }
            }
        }
        Some(y) => {
            let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
            tail += xc
                .remainder()
                .iter()
                .zip(yc.remainder())
                .map(|(a, b)| a * b)
                .sum::<f64>();
            for (c, d) in xc.zip(yc) {
                for ((a, v), t) in acc.iter_mut().zip(c).zip(d) {
                    *a += v * t;
                }
            }
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The centred index ramp `j − (n−1)/2` and its sum of squares, for linear detrending.
pub(crate) fn centred_ramp(len: usize) -> (Vec<f64>, f64) {
    let centre = (len as f64 - 1.0) / 2.0;
    let ramp: Vec<f64> = (0..len).map(|j| j as f64 - centre).collect();
    let norm = ramp.iter().map(|t| t * t).sum();
    (ramp, norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hann of length 4 (periodic) is [0, 0.5, 1, 0.5] by the closed form.
    #[test]
    fn hann_periodic_closed_form() {
        let w = Window::Hann.coefficients(4);
        let want = [0.0, 0.5, 1.0, 0.5];
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
    }

    /// ENBW in bins of a periodic cosine window has the closed form
    /// (a0² + ½ Σ_{k≥1} a_k²) / a0² (Harris 1978, Table 1 gives 1.00, 1.50, 1.36,
    /// 1.73 for rectangular, Hann, Hamming, Blackman): written out to 5 digits here.
    #[test]
    fn enbw_matches_published_values() {
        let cases = [
            (Window::Rectangular, 1.0),
            (Window::Hann, 1.5),
            (Window::Hamming, 1.3628),
            (Window::Blackman, 1.7268),
            (Window::FlatTop, 3.7702),
        ];
        for (w, want) in cases {
            let got = w.enbw_bins(4096).unwrap();
            // Published figures have 5 significant digits.
            assert!((got - want).abs() < 1e-4 * want, "{w:?}: {got} vs {want}");
        }
    }

    #[test]
    fn linear_detrend_removes_a_line_exactly() {
        let n = 9;
        let x: Vec<f64> = (0..n).map(|j| 3.0 - 0.25 * j as f64).collect();
        let (ramp, norm) = centred_ramp(n);
        let w = vec![1.0; n];
        let mut out = vec![0.0; n];
        detrend_and_window(Detrend::Linear, &x, &w, &ramp, norm, &mut out);
        assert!(out.iter().all(|v| v.abs() < 1e-14), "{out:?}");
    }
}
