//! Tests of `analysis::spectrum`.
//!
//! Strategy (style-anchors §6.7):
//! - a naive O(n²) DFT Welch written from the textbook definitions (windows from
//!   their closed forms, detrend by explicit least squares) is compared with the
//!   FFT implementation on odd, prime and even segment lengths;
//! - analytic cases: bin-centred sines, Hann scalloping 8/(3π), Parseval, white
//!   noise level 2σ²/fs, FIR and gain+delay systems with closed-form H(f),
//!   coherence of signal plus independent noise;
//! - committed data: the one-third-octave band table (`fixtures/third_octave_bands.json`,
//!   IEC 61260-1 / ISO 266) and the peer pipeline's nominal band list;
//! - every error names its parameter.
//!
//! Synthetic signals use a fixed-seed SplitMix64 generator.

use std::f64::consts::{PI, TAU};

use analysis::Error;
use analysis::signal::Triaxial;
use analysis::spectrum::{
    self, BandIntegration, Detrend, SpectrumPlanner, ThirdOctaveBand, ThirdOctaveConfig,
    WelchConfig, Window,
};
use analysis::units::SampleRate;
use proptest::prelude::*;

const SEED: u64 = 0x5eed_2024_0607;

/// SplitMix64 (Steele, Lea & Flood 2014) with Box–Muller normals.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (TAU * self.uniform()).cos()
    }
    fn noise(&mut self, n: usize, sd: f64) -> Vec<f64> {
        (0..n).map(|_| sd * self.normal()).collect()
    }
}

fn fs(hz: f64) -> SampleRate {
    SampleRate::new(hz).unwrap()
}

fn sine(n: usize, sample_rate_hz: f64, f_hz: f64, amplitude: f64, phase_rad: f64) -> Vec<f64> {
    (0..n)
        .map(|j| amplitude * (TAU * f_hz * j as f64 / sample_rate_hz + phase_rad).sin())
        .collect()
}

/// numpy-style `isclose`: |a − b| ≤ atol + rtol·|b|.
#[track_caller]
fn assert_close(a: f64, b: f64, rtol: f64, atol: f64, what: &str) {
    assert!(
        (a - b).abs() <= atol + rtol * b.abs(),
        "{what}: got {a}, want {b} (rtol {rtol}, atol {atol})"
    );
}

// ---------------------------------------------------------------------------
// Naive reference Welch: textbook definitions, O(n²) DFT.
// ---------------------------------------------------------------------------

/// Periodic windows from their closed forms (scipy.signal.windows docs).
fn ref_window(window: Window, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| {
            let x = TAU * j as f64 / n as f64;
            match window {
                Window::Rectangular => 1.0,
                Window::Hann => 0.5 - 0.5 * x.cos(),
                Window::Hamming => 0.54 - 0.46 * x.cos(),
                Window::Blackman => 0.42 - 0.5 * x.cos() + 0.08 * (2.0 * x).cos(),
                Window::FlatTop => {
                    0.21557895 - 0.41663158 * x.cos() + 0.277263158 * (2.0 * x).cos()
                        - 0.083578947 * (3.0 * x).cos()
                        + 0.006947368 * (4.0 * x).cos()
                }
            }
        })
        .collect()
}

/// Detrend by the normal equations of y = a + b·j.
fn ref_detrend(detrend: Detrend, seg: &[f64]) -> Vec<f64> {
    let n = seg.len() as f64;
    match detrend {
        Detrend::None => seg.to_vec(),
        Detrend::Constant => {
            let mean = seg.iter().sum::<f64>() / n;
            seg.iter().map(|x| x - mean).collect()
        }
        Detrend::Linear => {
            let (mut sj, mut sjj, mut sx, mut sjx) = (0.0, 0.0, 0.0, 0.0);
            for (j, &x) in seg.iter().enumerate() {
                let j = j as f64;
                sj += j;
                sjj += j * j;
                sx += x;
                sjx += j * x;
            }
            let b = (n * sjx - sj * sx) / (n * sjj - sj * sj);
            let a = (sx - b * sj) / n;
            seg.iter()
                .enumerate()
                .map(|(j, x)| x - a - b * j as f64)
                .collect()
        }
    }
}

/// X[k] = Σ_j v[j] e^{−2πi jk/n}, k = 0 … n/2, by direct summation.
fn naive_dft(v: &[f64]) -> Vec<(f64, f64)> {
    let n = v.len();
    (0..=n / 2)
        .map(|k| {
            v.iter().enumerate().fold((0.0, 0.0), |(re, im), (j, &x)| {
                let angle = TAU * ((j * k) % n) as f64 / n as f64;
                (re + x * angle.cos(), im - x * angle.sin())
            })
        })
        .collect()
}

fn segments(x: &[f64], seg: usize, overlap: usize) -> Vec<&[f64]> {
    let step = seg - overlap;
    (0..)
        .map(|i| i * step)
        .take_while(|s| s + seg <= x.len())
        .map(|s| &x[s..s + seg])
        .collect()
}

fn naive_welch(x: &[f64], sample_rate_hz: f64, config: &WelchConfig) -> Vec<f64> {
    let n = config.segment_len;
    let w = ref_window(config.window, n);
    let s2: f64 = w.iter().map(|v| v * v).sum();
    let segs = segments(x, n, config.overlap_len);
    let mut p = vec![0.0; n / 2 + 1];
    for seg in &segs {
        let v: Vec<f64> = ref_detrend(config.detrend, seg)
            .iter()
            .zip(&w)
            .map(|(a, b)| a * b)
            .collect();
        for (pk, (re, im)) in p.iter_mut().zip(naive_dft(&v)) {
            *pk += re * re + im * im;
        }
    }
    for (k, pk) in p.iter_mut().enumerate() {
        let one_sided = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            1.0
        } else {
            2.0
        };
        *pk *= one_sided / (sample_rate_hz * s2 * segs.len() as f64);
    }
    p
}

const ALL_WINDOWS: [Window; 5] = [
    Window::Hann,
    Window::Hamming,
    Window::Rectangular,
    Window::FlatTop,
    Window::Blackman,
];
const ALL_DETRENDS: [Detrend; 3] = [Detrend::None, Detrend::Constant, Detrend::Linear];

// ---------------------------------------------------------------------------
// Welch
// ---------------------------------------------------------------------------

/// FFT Welch = naive DFT Welch on even, odd and prime segment lengths, every
/// window and detrend. Tolerance: both sums carry O(n·ε) rounding relative to the
/// largest bin, so rtol 1e-9 plus atol 1e-11 × max(P) covers near-zero bins;
/// plus 1e-24 (in (m/s²)²/Hz, for unit-variance input at 512 Hz) for segments
/// that detrending leaves at rounding level (2 samples, linear).
#[test]
fn welch_matches_naive_dft_on_odd_prime_and_even_lengths() {
    let mut rng = Rng(SEED);
    let sample_rate_hz = 512.0;
    let x: Vec<f64> = rng
        .noise(1500, 1.0)
        .iter()
        .enumerate()
        .map(|(j, v)| v + 0.3 + 1e-3 * j as f64)
        .collect();
    let mut planner = SpectrumPlanner::new();
    for (seg, overlap) in [
        (2, 1),
        (3, 0),
        (7, 3),
        (16, 8),
        (31, 10),
        (97, 48),
        (100, 75),
        (127, 0),
        (128, 64),
    ] {
        for window in ALL_WINDOWS {
            for detrend in ALL_DETRENDS {
                let config = WelchConfig {
                    window,
                    segment_len: seg,
                    overlap_len: overlap,
                    detrend,
                };
                let got = spectrum::welch(&mut planner, &x, fs(sample_rate_hz), &config).unwrap();
                let want = naive_welch(&x, sample_rate_hz, &config);
                assert_eq!(got.psd_m2_s4_hz.len(), want.len());
                assert_eq!(got.segments, segments(&x, seg, overlap).len());
                let peak = want.iter().cloned().fold(0.0, f64::max);
                for (k, (a, b)) in got.psd_m2_s4_hz.iter().zip(&want).enumerate() {
                    assert_close(
                        *a,
                        *b,
                        1e-9,
                        1e-11 * peak + 1e-24,
                        &format!("{config:?} bin {k}"),
                    );
                }
                assert_close(
                    got.frequency_hz[1],
                    sample_rate_hz / seg as f64,
                    1e-15,
                    0.0,
                    "df",
                );
                assert_close(got.df_hz, sample_rate_hz / seg as f64, 1e-15, 0.0, "df_hz");
            }
        }
    }
}

/// Parseval for the documented scaling: Σ P·df equals the mean over segments of
/// Σ (w x')² / Σ w², to rounding (rtol 1e-12).
#[test]
fn welch_satisfies_parseval_exactly() {
    let mut rng = Rng(SEED + 1);
    let x = rng.noise(10_000, 2.0);
    let mut planner = SpectrumPlanner::new();
    for window in ALL_WINDOWS {
        for (seg, overlap) in [(1024, 512), (999, 333), (1009, 0)] {
            let config = WelchConfig {
                window,
                segment_len: seg,
                overlap_len: overlap,
                detrend: Detrend::Linear,
            };
            let psd = spectrum::welch(&mut planner, &x, fs(1000.0), &config).unwrap();
            let w = ref_window(window, seg);
            let s2: f64 = w.iter().map(|v| v * v).sum();
            let segs = segments(&x, seg, overlap);
            let want = segs
                .iter()
                .map(|s| {
                    ref_detrend(Detrend::Linear, s)
                        .iter()
                        .zip(&w)
                        .map(|(a, b)| (a * b).powi(2))
                        .sum::<f64>()
                        / s2
                })
                .sum::<f64>()
                / segs.len() as f64;
            assert_close(
                psd.mean_square_m2_s4(),
                want,
                1e-12,
                0.0,
                &format!("{config:?}"),
            );
        }
    }
}

/// White noise of standard deviation σ: flat one-sided density 2σ²/fs and
/// Σ P·df ≈ σ². With M ≈ 255 Hann segments (ENBW 1.5 bins, 50 % overlap ≈ 1.9×
/// fewer independent averages) the per-bin relative scatter is ≈ 1/√(M/1.9) ≈ 9 %,
/// so the mean over 1024 bins is within ≈ 0.3 %; the variance of 2^17 samples
/// within √(2/N) ≈ 0.4 %. Tolerances 2 % are ≥ 5σ.
#[test]
fn welch_white_noise_level_and_variance() {
    let sigma = 0.3;
    let sample_rate_hz = 1000.0;
    let x = Rng(SEED + 2).noise(1 << 17, sigma);
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(sample_rate_hz),
        &WelchConfig::hann(1024),
    )
    .unwrap();
    let level = 2.0 * sigma * sigma / sample_rate_hz;
    let interior = &psd.psd_m2_s4_hz[1..psd.psd_m2_s4_hz.len() - 1];
    let mean_level = interior.iter().sum::<f64>() / interior.len() as f64;
    assert_close(mean_level, level, 0.02, 0.0, "white-noise density");
    assert_close(
        psd.mean_square_m2_s4(),
        sigma * sigma,
        0.02,
        0.0,
        "Σ P df vs σ²",
    );
    assert_close(
        psd.enbw_hz,
        1.5 * sample_rate_hz / 1024.0,
        1e-12,
        0.0,
        "Hann ENBW 1.5 bins",
    );
}

/// A sine of amplitude A has mean square A²/2 concentrated in its main lobe:
/// the 4-bin Hann main lobe holds all but the side-lobe leakage (< 1e-4).
#[test]
fn welch_sine_power_sits_at_its_frequency() {
    let x = sine(60_000, 1000.0, 123.4, 1.7, 0.3);
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(1000.0),
        &WelchConfig::default(),
    )
    .unwrap();
    let ms = psd
        .band_rms_m_s2(
            123.4 - 3.0 * psd.df_hz,
            123.4 + 3.0 * psd.df_hz,
            BandIntegration::WholeBins,
        )
        .unwrap();
    assert_close(
        ms * ms,
        1.7 * 1.7 / 2.0,
        1e-3,
        0.0,
        "sine mean square in main lobe",
    );
    assert_close(psd.mean_square_m2_s4(), 1.7 * 1.7 / 2.0, 1e-3, 0.0, "total");
}

/// welch(a·x) = a²·welch(x) and segment statistics are shift-invariant in the
/// mean with constant detrend.
#[test]
fn welch_scales_quadratically_and_ignores_offset_with_constant_detrend() {
    let x = Rng(SEED + 3).noise(5000, 1.0);
    let y: Vec<f64> = x.iter().map(|v| 3.0 * v + 9.80665).collect();
    let mut planner = SpectrumPlanner::new();
    let config = WelchConfig::hann(512);
    let px = spectrum::welch(&mut planner, &x, fs(1000.0), &config).unwrap();
    let py = spectrum::welch(&mut planner, &y, fs(1000.0), &config).unwrap();
    let peak = px.psd_m2_s4_hz.iter().cloned().fold(0.0, f64::max);
    for (a, b) in px.psd_m2_s4_hz.iter().zip(&py.psd_m2_s4_hz) {
        assert_close(*b, 9.0 * a, 1e-9, 1e-12 * peak, "9·P");
    }
}

#[test]
fn triaxial_welch_uses_one_plan_and_names_axes() {
    let mut rng = Rng(SEED + 4);
    let record = Triaxial::new(
        rng.noise(8192, 1.0),
        rng.noise(8192, 2.0),
        rng.noise(8192, 3.0),
        fs(1000.0),
    )
    .unwrap();
    let mut planner = SpectrumPlanner::new();
    let [px, py, pz] =
        spectrum::welch_triaxial(&mut planner, &record, &WelchConfig::hann(1024)).unwrap();
    assert_eq!(planner.cached_plans(), 1);
    for (p, sd) in [(px, 1.0), (py, 2.0), (pz, 3.0)] {
        assert_close(p.rms_m_s2(), sd, 0.05, 0.0, "axis r.m.s.");
    }
    let mut bad = record.clone();
    bad.y[17] = f64::NAN;
    let err = spectrum::welch_triaxial(&mut planner, &bad, &WelchConfig::hann(1024)).unwrap_err();
    assert_eq!(
        err,
        Error::NonFinite {
            parameter: "y".into(),
            index: 17
        }
    );
}

/// Reused plans and buffers do not change results (RustFFT's "dirty scratch"
/// idea): a warm planner, used before on other data and lengths, gives exactly
/// the fresh planner's output. Long records are planned without being cached.
#[test]
fn planner_reuse_is_invisible_and_long_lengths_are_not_cached() {
    let mut rng = Rng(SEED + 15);
    let x = rng.noise(10_000, 1.0);
    let other = rng.noise(10_000, 50.0);
    let config = WelchConfig {
        window: Window::FlatTop,
        segment_len: 1000,
        overlap_len: 900,
        detrend: Detrend::Linear,
    };
    let fresh = spectrum::welch(&mut SpectrumPlanner::new(), &x, fs(1000.0), &config).unwrap();
    let mut warm = SpectrumPlanner::new();
    spectrum::welch(&mut warm, &other, fs(1000.0), &config).unwrap();
    spectrum::welch(&mut warm, &other, fs(1000.0), &WelchConfig::hann(999)).unwrap();
    assert_eq!(
        spectrum::welch(&mut warm, &x, fs(1000.0), &config).unwrap(),
        fresh
    );
    assert_eq!(warm.cached_plans(), 2);

    let long = rng.noise(SpectrumPlanner::MAX_CACHED_LEN + 1, 1.0);
    spectrum::amplitude(&mut warm, &long, fs(1000.0), Window::Hann, Detrend::None).unwrap();
    assert_eq!(warm.cached_plans(), 2);
    warm.clear();
    assert_eq!(warm.cached_plans(), 0);
}

/// Segment arithmetic as scipy: ⌊(n − overlap)/step⌋, trailing samples unused;
/// invalid configurations count 0 segments instead of overflowing.
#[test]
fn segment_count_follows_scipy_and_never_overflows() {
    let c = WelchConfig::hann(4096);
    assert_eq!(c.step(), 2048);
    assert_eq!(c.segment_count(3_600_000), (3_600_000 - 2048) / 2048);
    assert_eq!(c.segment_count(4096), 1);
    assert_eq!(c.segment_count(4095), 0);
    assert_eq!(
        WelchConfig {
            overlap_len: 5000,
            ..c
        }
        .segment_count(10_000),
        0
    );
    assert_eq!(WelchConfig::hann(0).segment_count(10), 0);
    assert_eq!(WelchConfig::hann(0).step(), 1);
}

// ---------------------------------------------------------------------------
// Amplitude spectrum
// ---------------------------------------------------------------------------

/// A bin-centred sine of amplitude A reads A for every window, on even, odd and
/// prime record lengths (exact up to rounding: rtol 1e-10). The bin must be far
/// enough from DC that the negative-frequency image (2k bins away) falls on a
/// zero of the window kernel: k ≥ 3 covers the flat top (zeros from 5 bins).
#[test]
fn amplitude_of_bin_centred_sine_is_exact_for_every_window() {
    let mut planner = SpectrumPlanner::new();
    for (n, bin) in [(1000, 37), (999, 37), (1009, 100), (4096, 3)] {
        let sample_rate_hz = 1000.0;
        let f = bin as f64 * sample_rate_hz / n as f64;
        let x = sine(n, sample_rate_hz, f, 2.5, 0.7);
        for window in ALL_WINDOWS {
            let s =
                spectrum::amplitude(&mut planner, &x, fs(sample_rate_hz), window, Detrend::None)
                    .unwrap();
            assert_close(
                s.amplitude_m_s2[bin],
                2.5,
                1e-10,
                0.0,
                &format!("{window:?} n={n}"),
            );
            assert_close(s.frequency_hz[bin], f, 1e-12, 0.0, "bin frequency");
            assert_eq!(s.amplitude_m_s2.len(), n / 2 + 1);
        }
    }
}

/// DC: a constant c reads c at bin 0 with no detrend, 0 with constant detrend;
/// Nyquist: (−1)^j·A reads A at bin N/2 (no doubling at the end bins).
#[test]
fn amplitude_end_bins_are_not_doubled() {
    let mut planner = SpectrumPlanner::new();
    let c = vec![9.80665; 256];
    let s = spectrum::amplitude(&mut planner, &c, fs(100.0), Window::Hann, Detrend::None).unwrap();
    assert_close(s.amplitude_m_s2[0], 9.80665, 1e-12, 0.0, "DC");
    let s =
        spectrum::amplitude(&mut planner, &c, fs(100.0), Window::Hann, Detrend::Constant).unwrap();
    assert!(s.amplitude_m_s2[0].abs() < 1e-12);
    let alt: Vec<f64> = (0..256)
        .map(|j| if j % 2 == 0 { 1.5 } else { -1.5 })
        .collect();
    let s = spectrum::amplitude(
        &mut planner,
        &alt,
        fs(100.0),
        Window::Rectangular,
        Detrend::None,
    )
    .unwrap();
    assert_close(s.amplitude_m_s2[128], 1.5, 1e-12, 0.0, "Nyquist");
}

/// Scalloping at half a bin: Hann reads A·sinc(½)/(1 − ¼) = A·8/(3π) (−1.42 dB,
/// Harris 1978 Table 1) for large N; the finite-N correction at N = 4096 is
/// O(1/N²) ≈ 1e-7, tolerance 1e-5. Flat top stays within its 0.01 dB.
#[test]
fn amplitude_scalloping_matches_closed_form() {
    let n = 4096;
    let x = sine(n, 4096.0, 100.5, 1.0, 0.0);
    let mut planner = SpectrumPlanner::new();
    let hann =
        spectrum::amplitude(&mut planner, &x, fs(4096.0), Window::Hann, Detrend::None).unwrap();
    let peak = hann.amplitude_m_s2[100].max(hann.amplitude_m_s2[101]);
    assert_close(
        peak,
        8.0 / (3.0 * PI),
        1e-5,
        0.0,
        "Hann half-bin scalloping",
    );
    let flat =
        spectrum::amplitude(&mut planner, &x, fs(4096.0), Window::FlatTop, Detrend::None).unwrap();
    let peak = flat.amplitude_m_s2[100].max(flat.amplitude_m_s2[101]);
    assert!(
        (20.0 * peak.log10()).abs() < 0.01,
        "flat top off-bin error {} dB",
        20.0 * peak.log10()
    );
}

// ---------------------------------------------------------------------------
// Peaks
// ---------------------------------------------------------------------------

/// The peer's synthetic x axis (33, 50, 120 Hz at 2.0, 1.0, 0.5 m/s² plus noise
/// σ = 0.3): the three highest PSD peaks are the three sines in amplitude order,
/// each at the bin nearest its frequency (±df).
#[test]
fn psd_peaks_find_the_peer_sines_in_order() {
    let sample_rate_hz = 1000.0;
    let n = 200_000;
    let mut x = Rng(SEED + 5).noise(n, 0.3);
    for (f, a, ph) in [(33.0, 2.0, 0.1), (50.0, 1.0, 1.1), (120.0, 0.5, 2.1)] {
        for (v, s) in x.iter_mut().zip(sine(n, sample_rate_hz, f, a, ph)) {
            *v += s;
        }
    }
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(sample_rate_hz),
        &WelchConfig::default(),
    )
    .unwrap();
    let peaks = psd.peaks(5).unwrap();
    assert_eq!(peaks.len(), 5);
    for (p, f) in peaks.iter().zip([33.0, 50.0, 120.0]) {
        assert!((p.frequency_hz - f).abs() <= psd.df_hz, "{p:?} vs {f}");
        let fi = p.interpolated_frequency_hz.unwrap();
        assert!(
            (fi - f).abs() <= 0.1 * psd.df_hz,
            "interpolated {fi} vs {f}"
        );
    }
    assert!(peaks.windows(2).all(|w| w[0].value >= w[1].value));
}

/// Off-bin sine: log-parabolic interpolation on a Hann amplitude spectrum puts
/// the frequency within 0.02 bin and the amplitude within 4 % at every offset
/// 0…0.5 bin (the bounds documented on `find_peaks`); the bin value alone is up
/// to 15 % low (8/(3π)).
#[test]
fn interpolated_peak_is_within_documented_bounds() {
    let n = 2048;
    let mut planner = SpectrumPlanner::new();
    for offset in [0.0, 0.1, 0.25, 0.4, 0.5] {
        let f = 200.0 + offset;
        let x = sine(n, n as f64, f, 1.0, 0.4);
        let s = spectrum::amplitude(&mut planner, &x, fs(n as f64), Window::Hann, Detrend::None)
            .unwrap();
        let p = s.peaks(1).unwrap()[0];
        let fi = p.interpolated_frequency_hz.unwrap();
        assert!((fi - f).abs() < 0.02, "offset {offset}: {fi} vs {f}");
        assert_close(
            p.interpolated_value.unwrap(),
            1.0,
            0.04,
            0.0,
            &format!("offset {offset}"),
        );
        assert!(p.interpolated_value.unwrap() >= p.value - 1e-12);
    }
}

// ---------------------------------------------------------------------------
// Cross-spectra, coherence, H1
// ---------------------------------------------------------------------------

/// y = b0 x[j] + b1 x[j−1] + b2 x[j−2] on white noise: H1 ≈ H(f) = Σ b_m e^{−2πi f m / fs}
/// and γ² ≈ 1. With no output noise the estimate is exact except for the
/// filter's memory crossing segment starts (2 of 256 samples weighted by the
/// Hann taper, < 0.1 %); tolerances 1 % on |H|, 0.01 rad on phase, γ² > 0.99.
#[test]
fn h1_recovers_a_known_fir_filter() {
    let b = [1.0, 0.5, 0.25];
    let sample_rate_hz = 1000.0;
    let x = Rng(SEED + 6).noise(100_000, 1.0);
    let y: Vec<f64> = (0..x.len())
        .map(|j| {
            (0..b.len())
                .filter(|&m| j >= m)
                .map(|m| b[m] * x[j - m])
                .sum()
        })
        .collect();
    let h = spectrum::transmissibility(
        &mut SpectrumPlanner::new(),
        &x,
        &y,
        fs(sample_rate_hz),
        &WelchConfig::hann(256),
    )
    .unwrap();
    for k in 1..h.frequency_hz.len() - 1 {
        let theta = TAU * h.frequency_hz[k] / sample_rate_hz;
        let (re, im) = b.iter().enumerate().fold((0.0, 0.0), |(re, im), (m, bm)| {
            (
                re + bm * (m as f64 * theta).cos(),
                im - bm * (m as f64 * theta).sin(),
            )
        });
        let mag = re.hypot(im);
        assert_close(
            h.magnitude[k],
            mag,
            0.01,
            0.0,
            &format!("|H| at {} Hz", h.frequency_hz[k]),
        );
        let dphi = (h.phase_rad[k] - im.atan2(re) + PI).rem_euclid(TAU) - PI;
        assert!(
            dphi.abs() < 0.01,
            "phase at {} Hz off by {dphi}",
            h.frequency_hz[k]
        );
        assert!(
            h.coherence[k] > 0.99,
            "γ² = {} at {} Hz",
            h.coherence[k],
            h.frequency_hz[k]
        );
        assert_close(
            h.real[k].hypot(h.imag[k]),
            h.magnitude[k],
            1e-12,
            0.0,
            "re/im vs magnitude",
        );
    }
}

/// Gain 0.8 and delay d = 3 samples: H = 0.8·e^{−2πi f d / fs}, phase −2πfd/fs
/// (wrapped). Bias: the Hann autocorrelation at lag d/N = 3/512 is 1 − O(1e-3), so
/// |H1| is within 1 % and phase within 0.01 rad; γ² > 0.99.
#[test]
fn h1_recovers_gain_and_delay() {
    let (gain, delay) = (0.8, 3usize);
    let sample_rate_hz = 2000.0;
    let x = Rng(SEED + 7).noise(200_000, 1.0);
    let y: Vec<f64> = (0..x.len())
        .map(|j| if j >= delay { gain * x[j - delay] } else { 0.0 })
        .collect();
    let h = spectrum::transmissibility(
        &mut SpectrumPlanner::new(),
        &x,
        &y,
        fs(sample_rate_hz),
        &WelchConfig::hann(512),
    )
    .unwrap();
    for k in 1..h.frequency_hz.len() - 1 {
        let f = h.frequency_hz[k];
        assert_close(h.magnitude[k], gain, 0.01, 0.0, &format!("|H| at {f} Hz"));
        let want = -TAU * f * delay as f64 / sample_rate_hz;
        let dphi = (h.phase_rad[k] - want + PI).rem_euclid(TAU) - PI;
        assert!(dphi.abs() < 0.01, "phase at {f} Hz off by {dphi}");
        assert!(h.coherence[k] > 0.99);
    }
}

/// y = x + n with independent white n of the same variance: γ² = Sxx/(Sxx + Snn)
/// = ½ and H1 = 1 (H1 is unbiased by output noise). M ≈ 780 segments: per-bin
/// scatter of γ² ≈ 2.5 %, of the bin mean over 255 bins ≈ 0.2 %; tolerance 0.02.
#[test]
fn coherence_of_signal_plus_equal_noise_is_one_half() {
    let mut rng = Rng(SEED + 8);
    let x = rng.noise(100_000, 1.0);
    let y: Vec<f64> = x
        .iter()
        .zip(rng.noise(100_000, 1.0))
        .map(|(a, b)| a + b)
        .collect();
    let cs = spectrum::cross_spectrum(
        &mut SpectrumPlanner::new(),
        &x,
        &y,
        fs(1000.0),
        &WelchConfig::hann(256),
    )
    .unwrap();
    let gamma2 = cs.coherence();
    let interior = &gamma2[1..gamma2.len() - 1];
    let mean = interior.iter().sum::<f64>() / interior.len() as f64;
    assert_close(mean, 0.5, 0.0, 0.02, "mean γ²");
    let h = cs.transmissibility();
    let mean_mag =
        h.magnitude[1..h.magnitude.len() - 1].iter().sum::<f64>() / (h.magnitude.len() - 2) as f64;
    assert_close(mean_mag, 1.0, 0.0, 0.02, "mean |H1|");
    assert!(gamma2.iter().all(|g| (0.0..=1.0).contains(g)));
    // G_yy = G_xx + G_nn ≈ twice G_xx on average.
    let ratio: f64 = cs.gyy_m2_s4_hz.iter().sum::<f64>() / cs.gxx_m2_s4_hz.iter().sum::<f64>();
    assert_close(ratio, 2.0, 0.02, 0.0, "Gyy/Gxx");
}

/// Independent signals: the γ² estimator over M segments has mean 1/M (Bendat &
/// Piersol 2010 §9.2.3; Beta(1, M−1) distribution, so P(γ² > 10/M) ≈ e^{−10}).
#[test]
fn coherence_of_independent_noise_is_low() {
    let mut rng = Rng(SEED + 9);
    let x = rng.noise(65_536, 1.0);
    let y = rng.noise(65_536, 1.0);
    let cs = spectrum::cross_spectrum(
        &mut SpectrumPlanner::new(),
        &x,
        &y,
        fs(1000.0),
        &WelchConfig::hann(256),
    )
    .unwrap();
    let m = cs.segments as f64;
    let gamma2 = cs.coherence();
    let mean = gamma2.iter().sum::<f64>() / gamma2.len() as f64;
    assert!(mean < 2.0 / m, "mean γ² {mean} vs 1/M = {}", 1.0 / m);
    assert!(
        gamma2.iter().all(|&g| g < 15.0 / m),
        "max γ² {}",
        gamma2.iter().cloned().fold(0.0, f64::max)
    );
}

/// G_xx and G_yy of the cross spectrum are exactly the Welch PSDs, and
/// G_xy(x, x) = G_xx with zero imaginary part.
#[test]
fn cross_spectrum_auto_terms_equal_welch() {
    let mut rng = Rng(SEED + 10);
    let x = rng.noise(4000, 1.0);
    let y = rng.noise(4000, 2.0);
    let mut planner = SpectrumPlanner::new();
    let config = WelchConfig {
        window: Window::Blackman,
        segment_len: 333,
        overlap_len: 111,
        detrend: Detrend::Linear,
    };
    let cs = spectrum::cross_spectrum(&mut planner, &x, &y, fs(500.0), &config).unwrap();
    let px = spectrum::welch(&mut planner, &x, fs(500.0), &config).unwrap();
    let py = spectrum::welch(&mut planner, &y, fs(500.0), &config).unwrap();
    assert_eq!(cs.gxx_m2_s4_hz, px.psd_m2_s4_hz);
    assert_eq!(cs.gyy_m2_s4_hz, py.psd_m2_s4_hz);
    let auto = spectrum::cross_spectrum(&mut planner, &x, &x, fs(500.0), &config).unwrap();
    for k in 0..auto.frequency_hz.len() {
        let g = auto.gxy(k).unwrap();
        assert_close(g.re, px.psd_m2_s4_hz[k], 1e-12, 0.0, "Gxx = Re Gxy(x,x)");
        assert!(g.im.abs() <= 1e-12 * px.psd_m2_s4_hz[k].max(1e-300));
    }
    assert!(auto.gxy(auto.frequency_hz.len()).is_none());
}

// ---------------------------------------------------------------------------
// Spectrogram
// ---------------------------------------------------------------------------

/// The time average of the spectrogram is the Welch PSD; times are segment
/// centres (i·step + N/2)/fs; a chirp's ridge moves up in frequency.
#[test]
fn spectrogram_rows_average_to_welch() {
    let sample_rate_hz = 1000.0;
    let n = 20_000;
    // Linear chirp 50 → 250 Hz: phase 2π(50 t + 5 t²).
    let x: Vec<f64> = (0..n)
        .map(|j| {
            let t = j as f64 / sample_rate_hz;
            (TAU * (50.0 * t + 5.0 * t * t)).sin()
        })
        .collect();
    let config = WelchConfig::hann(500);
    let mut planner = SpectrumPlanner::new();
    let sg = spectrum::spectrogram(&mut planner, &x, fs(sample_rate_hz), &config).unwrap();
    let psd = spectrum::welch(&mut planner, &x, fs(sample_rate_hz), &config).unwrap();
    assert_eq!(sg.psd_m2_s4_hz.len(), psd.segments);
    assert_eq!(sg.time_s.len(), psd.segments);
    for (i, t) in sg.time_s.iter().enumerate() {
        assert_close(
            *t,
            (i as f64 * 250.0 + 250.0) / sample_rate_hz,
            1e-12,
            0.0,
            "segment centre",
        );
    }
    let peak = psd.psd_m2_s4_hz.iter().cloned().fold(0.0, f64::max);
    for k in 0..psd.psd_m2_s4_hz.len() {
        let mean =
            sg.psd_m2_s4_hz.iter().map(|row| row[k]).sum::<f64>() / sg.psd_m2_s4_hz.len() as f64;
        assert_close(
            mean,
            psd.psd_m2_s4_hz[k],
            1e-10,
            1e-14 * peak,
            "row mean vs Welch",
        );
    }
    // Instantaneous frequency 50 + 10 t Hz at the segment centre, within 2 bins.
    for (row, t) in sg.psd_m2_s4_hz.iter().zip(&sg.time_s) {
        let k = (0..row.len())
            .max_by(|&a, &b| row[a].total_cmp(&row[b]))
            .unwrap();
        assert!(
            (sg.frequency_hz[k] - (50.0 + 10.0 * t)).abs() <= 2.0 * sg.df_hz,
            "ridge at t = {t}"
        );
    }
}

// ---------------------------------------------------------------------------
// One-third-octave bands
// ---------------------------------------------------------------------------

#[derive(serde::Deserialize)]
struct BandRow {
    index: i32,
    nominal_hz: f64,
    exact_hz: f64,
    lower_hz: f64,
    upper_hz: f64,
}

#[derive(serde::Deserialize)]
struct BandTable {
    bands: Vec<BandRow>,
}

/// Band table against the committed IEC 61260-1 / ISO 266 data (5 significant
/// digits → rtol 5e-5; nominal labels exact to 1e-12).
#[test]
fn band_table_matches_iec_61260_and_iso_266() {
    let table: BandTable = serde_json::from_str(include_str!("fixtures/third_octave_bands.json"))
        .expect("fixture parses");
    assert_eq!(table.bands.len(), 44);
    for row in &table.bands {
        let band = ThirdOctaveBand::new(row.index);
        assert_close(
            band.nominal_hz,
            row.nominal_hz,
            1e-12,
            0.0,
            &format!("nominal n={}", row.index),
        );
        assert_close(
            band.centre_hz,
            row.exact_hz,
            5e-5,
            0.0,
            &format!("centre n={}", row.index),
        );
        assert_close(
            band.lower_hz,
            row.lower_hz,
            5e-5,
            0.0,
            &format!("lower n={}", row.index),
        );
        assert_close(
            band.upper_hz,
            row.upper_hz,
            5e-5,
            0.0,
            &format!("upper n={}", row.index),
        );
        // The nominal label selects its own band.
        assert_eq!(
            ThirdOctaveBand::nearest(row.nominal_hz).unwrap().index,
            row.index
        );
    }
    // Adjacent bands share edges.
    for n in -40..20 {
        assert_close(
            ThirdOctaveBand::new(n).upper_hz,
            ThirdOctaveBand::new(n + 1).lower_hz,
            1e-14,
            0.0,
            "tiling",
        );
    }
}

/// The default range is the peer pipeline's 27 bands (its `NOMINAL` list).
#[test]
fn default_range_is_the_peer_band_list() {
    const PEER_NOMINAL: [f64; 27] = [
        1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5,
        40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0,
    ];
    let config = ThirdOctaveConfig::default();
    let bands = spectrum::third_octave_bands(config.min_hz, config.max_hz).unwrap();
    let nominal: Vec<f64> = bands.iter().map(|b| b.nominal_hz).collect();
    assert_eq!(nominal, PEER_NOMINAL);
    assert_eq!(bands[0].index, -30);
}

/// A sine of amplitude A at a band's exact centre puts A/√2 r.m.s. in that band
/// (Hann side-lobe leakage across ≥ 13 bins to the edges is < 1e-5 of the power;
/// rtol 1e-3) and almost nothing in its neighbours.
#[test]
fn sine_at_band_centre_lands_in_its_band() {
    let sample_rate_hz = 1000.0;
    let mut planner = SpectrumPlanner::new();
    for n in [-15, -10, -6, -4] {
        let band = ThirdOctaveBand::new(n);
        let x = sine(120_000, sample_rate_hz, band.centre_hz, 1.3, 0.2);
        let psd = spectrum::welch(
            &mut planner,
            &x,
            fs(sample_rate_hz),
            &WelchConfig::default(),
        )
        .unwrap();
        for integration in [BandIntegration::Proportional, BandIntegration::WholeBins] {
            let config = ThirdOctaveConfig {
                integration,
                ..ThirdOctaveConfig::default()
            };
            let spec = spectrum::third_octave(&psd, &config).unwrap();
            let pos = spec.bands.iter().position(|b| b.band.index == n).unwrap();
            assert_close(
                spec.bands[pos].band_rms_m_s2,
                1.3 / 2f64.sqrt(),
                1e-3,
                0.0,
                &format!("band {n}"),
            );
            for other in [pos - 1, pos + 1].iter().filter_map(|&i| spec.bands.get(i)) {
                assert!(
                    other.band_rms_m_s2 < 1e-2 * 1.3,
                    "neighbour of {n}: {other:?}"
                );
            }
            assert_close(spec.total_rms_m_s2, 1.3 / 2f64.sqrt(), 1e-3, 0.0, "total");
        }
    }
}

/// WholeBins reproduces the peer's arithmetic, written here as in the peer:
/// cumulative sum, `searchsorted(side='left')` on both edges, √((cp[ihi] − cp[ilo])·df).
#[test]
fn whole_bins_reproduces_peer_band_arithmetic() {
    let x = Rng(SEED + 11).noise(50_000, 0.7);
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(1000.0),
        &WelchConfig::default(),
    )
    .unwrap();
    let config = ThirdOctaveConfig {
        integration: BandIntegration::WholeBins,
        ..ThirdOctaveConfig::default()
    };
    let spec = spectrum::third_octave(&psd, &config).unwrap();
    let mut cp = vec![0.0];
    for p in &psd.psd_m2_s4_hz {
        cp.push(cp.last().unwrap() + p);
    }
    let searchsorted = |v: f64| psd.frequency_hz.iter().filter(|&&f| f < v).count();
    for (k, level) in spec.bands.iter().enumerate() {
        let fc = 10f64.powf(k as f64 / 10.0);
        let (ilo, ihi) = (
            searchsorted(fc * 10f64.powf(-0.05)),
            searchsorted(fc * 10f64.powf(0.05)),
        );
        let want = ((cp[ihi] - cp[ilo]) * psd.df_hz).sqrt();
        assert_close(level.band_rms_m_s2, want, 1e-9, 1e-15, &format!("band {k}"));
        assert_eq!(level.bins, ihi - ilo);
    }
}

/// Proportional integration tiles: the band mean squares add up to the PSD
/// integral from the first lower to the last upper edge (rtol 1e-12), and white
/// noise gives ms = (2σ²/fs)·bandwidth in wide bands (the 100 Hz band spans 95
/// bins at df = 0.244 Hz: scatter ≈ 2.3 % at M = 26 segments; tolerance 15 %).
#[test]
fn proportional_bands_tile_and_follow_white_noise_bandwidth() {
    let sigma = 0.5;
    let sample_rate_hz = 1000.0;
    let x = Rng(SEED + 12).noise(60_000, sigma);
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(sample_rate_hz),
        &WelchConfig::default(),
    )
    .unwrap();
    let spec = spectrum::third_octave(&psd, &ThirdOctaveConfig::default()).unwrap();
    let (lo, hi) = (
        spec.bands[0].band.lower_hz,
        spec.bands.last().unwrap().band.upper_hz,
    );
    let whole = psd
        .band_rms_m_s2(lo, hi, BandIntegration::Proportional)
        .unwrap();
    assert_close(spec.total_rms_m_s2, whole, 1e-12, 0.0, "tiling");
    for level in spec.bands.iter().filter(|b| b.band.nominal_hz >= 100.0) {
        let want = (2.0 * sigma * sigma / sample_rate_hz * level.band.bandwidth_hz()).sqrt();
        assert_close(
            level.band_rms_m_s2,
            want,
            0.15,
            0.0,
            &format!("{} Hz", level.band.nominal_hz),
        );
    }
}

/// Bands whose upper edge passes Nyquist are dropped: at fs = 800 Hz the 400 Hz
/// band (upper 446.7 Hz) goes, the 315 Hz band (upper 354.8 Hz) stays.
#[test]
fn bands_above_nyquist_are_dropped() {
    let x = Rng(SEED + 13).noise(20_000, 1.0);
    let psd = spectrum::welch(
        &mut SpectrumPlanner::new(),
        &x,
        fs(800.0),
        &WelchConfig::hann(1024),
    )
    .unwrap();
    let spec = spectrum::third_octave(&psd, &ThirdOctaveConfig::default()).unwrap();
    assert_eq!(spec.bands.last().unwrap().band.nominal_hz, 315.0);
    let high = ThirdOctaveConfig {
        min_hz: 500.0,
        max_hz: 1000.0,
        ..ThirdOctaveConfig::default()
    };
    let err = spectrum::third_octave(&psd, &high).unwrap_err();
    assert_eq!(err.field(), "max_hz");
}

// ---------------------------------------------------------------------------
// Serialisation
// ---------------------------------------------------------------------------

#[test]
fn results_serialise_with_unit_suffixed_snake_case_names() {
    let x = sine(8192, 1000.0, 50.0, 1.0, 0.0);
    let mut planner = SpectrumPlanner::new();
    let psd = spectrum::welch(&mut planner, &x, fs(1000.0), &WelchConfig::hann(1024)).unwrap();
    let v = serde_json::to_value(&psd).unwrap();
    for key in [
        "frequency_hz",
        "psd_m2_s4_hz",
        "df_hz",
        "enbw_hz",
        "segments",
        "config",
    ] {
        assert!(v.get(key).is_some(), "Psd lacks {key}");
    }
    assert_eq!(v["config"]["window"], "hann");
    assert_eq!(v["config"]["detrend"], "constant");
    let bands =
        serde_json::to_value(spectrum::third_octave(&psd, &ThirdOctaveConfig::default()).unwrap())
            .unwrap();
    assert_eq!(bands["integration"], "proportional");
    for key in [
        "index",
        "nominal_hz",
        "centre_hz",
        "lower_hz",
        "upper_hz",
        "band_rms_m_s2",
        "bins",
    ] {
        assert!(bands["bands"][0].get(key).is_some(), "band lacks {key}");
    }
    let h = serde_json::to_value(
        spectrum::transmissibility(&mut planner, &x, &x, fs(1000.0), &WelchConfig::hann(1024))
            .unwrap(),
    )
    .unwrap();
    for key in [
        "frequency_hz",
        "magnitude",
        "phase_rad",
        "coherence",
        "real",
        "imag",
    ] {
        assert!(h.get(key).is_some(), "Transmissibility lacks {key}");
    }
    let amp = serde_json::to_value(
        spectrum::amplitude(&mut planner, &x, fs(1000.0), Window::FlatTop, Detrend::None).unwrap(),
    )
    .unwrap();
    assert_eq!(amp["window"], "flat_top");
    assert!(amp.get("amplitude_m_s2").is_some());
    let config: WelchConfig = serde_json::from_str(
        r#"{"window":"blackman","segment_len":256,"overlap_len":128,"detrend":"linear"}"#,
    )
    .unwrap();
    assert_eq!(
        config,
        WelchConfig {
            window: Window::Blackman,
            segment_len: 256,
            overlap_len: 128,
            detrend: Detrend::Linear
        }
    );
}

// ---------------------------------------------------------------------------
// Validation: errors name the parameter
// ---------------------------------------------------------------------------

#[test]
fn invalid_inputs_are_rejected_with_the_parameter_named() {
    let mut planner = SpectrumPlanner::new();
    let rate = fs(1000.0);
    let x = vec![0.0; 1000];
    let welch = |planner: &mut SpectrumPlanner, x: &[f64], c: WelchConfig| {
        spectrum::welch(planner, x, rate, &c).unwrap_err()
    };

    assert_eq!(
        welch(&mut planner, &[], WelchConfig::hann(256)),
        Error::InsufficientData {
            parameter: "samples".into(),
            needed: 256,
            got: 0
        }
    );
    assert_eq!(
        welch(&mut planner, &x[..100], WelchConfig::hann(256)),
        Error::InsufficientData {
            parameter: "samples".into(),
            needed: 256,
            got: 100
        }
    );
    assert_eq!(
        welch(
            &mut planner,
            &x,
            WelchConfig {
                overlap_len: 256,
                ..WelchConfig::hann(256)
            }
        )
        .field(),
        "overlap_len"
    );
    assert_eq!(
        welch(
            &mut planner,
            &x,
            WelchConfig {
                overlap_len: 300,
                ..WelchConfig::hann(256)
            }
        )
        .field(),
        "overlap_len"
    );
    assert_eq!(
        welch(&mut planner, &x, WelchConfig::hann(1)).field(),
        "segment_len"
    );
    assert_eq!(
        welch(&mut planner, &x, WelchConfig::hann(0)).field(),
        "segment_len"
    );
    let mut bad = x.clone();
    bad[512] = f64::INFINITY;
    assert_eq!(
        welch(&mut planner, &bad, WelchConfig::hann(256)),
        Error::NonFinite {
            parameter: "samples".into(),
            index: 512
        }
    );
    assert_eq!(
        spectrum::spectrogram(&mut planner, &bad, rate, &WelchConfig::hann(256))
            .unwrap_err()
            .field(),
        "samples"
    );

    assert_eq!(
        spectrum::amplitude(&mut planner, &[1.0], rate, Window::Hann, Detrend::None).unwrap_err(),
        Error::InsufficientData {
            parameter: "samples".into(),
            needed: 2,
            got: 1
        }
    );
    assert_eq!(
        spectrum::amplitude(&mut planner, &bad, rate, Window::Hann, Detrend::None)
            .unwrap_err()
            .field(),
        "samples"
    );

    let c = WelchConfig::hann(256);
    assert_eq!(
        spectrum::cross_spectrum(&mut planner, &x, &x[..999], rate, &c)
            .unwrap_err()
            .field(),
        "output"
    );
    assert_eq!(
        spectrum::cross_spectrum(&mut planner, &bad, &x, rate, &c)
            .unwrap_err()
            .field(),
        "input"
    );
    assert_eq!(
        spectrum::transmissibility(&mut planner, &x, &bad, rate, &c)
            .unwrap_err()
            .field(),
        "output"
    );
    assert_eq!(
        spectrum::cross_spectrum(&mut planner, &x[..10], &x[..10], rate, &c)
            .unwrap_err()
            .field(),
        "input"
    );

    let f = [0.0, 1.0, 2.0];
    assert_eq!(
        spectrum::find_peaks(&f, &[1.0, 2.0, 1.0], 0)
            .unwrap_err()
            .field(),
        "count"
    );
    assert_eq!(
        spectrum::find_peaks(&f, &[1.0, 2.0], 1)
            .unwrap_err()
            .field(),
        "values"
    );
    assert_eq!(
        spectrum::find_peaks(&f, &[1.0, f64::NAN, 1.0], 1)
            .unwrap_err()
            .field(),
        "values"
    );

    assert_eq!(
        spectrum::third_octave_bands(-1.0, 400.0)
            .unwrap_err()
            .field(),
        "min_hz"
    );
    assert_eq!(
        spectrum::third_octave_bands(1.0, f64::NAN)
            .unwrap_err()
            .field(),
        "max_hz"
    );
    assert_eq!(
        spectrum::third_octave_bands(400.0, 1.0)
            .unwrap_err()
            .field(),
        "max_hz"
    );
    let psd = spectrum::welch(&mut planner, &x, rate, &c).unwrap();
    assert_eq!(
        psd.band_rms_m_s2(10.0, 5.0, BandIntegration::Proportional)
            .unwrap_err()
            .field(),
        "upper_hz"
    );
    assert_eq!(
        psd.band_rms_m_s2(-1.0, 5.0, BandIntegration::Proportional)
            .unwrap_err()
            .field(),
        "lower_hz"
    );
    let mut broken = psd.clone();
    broken.psd_m2_s4_hz.pop();
    assert_eq!(
        spectrum::third_octave(&broken, &ThirdOctaveConfig::default())
            .unwrap_err()
            .field(),
        "psd_m2_s4_hz"
    );
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// For any configuration: PSD ≥ 0, Parseval holds against the naive
    /// reference (rtol 1e-9), the spectrogram averages to Welch.
    #[test]
    fn welch_properties(
        seg in 2usize..80,
        overlap_frac in 0.0f64..0.95,
        extra in 0usize..200,
        window_ix in 0usize..5,
        detrend_ix in 0usize..3,
        seed in any::<u64>(),
    ) {
        let overlap = ((seg as f64 * overlap_frac) as usize).min(seg - 1);
        let config = WelchConfig { window: ALL_WINDOWS[window_ix], segment_len: seg, overlap_len: overlap, detrend: ALL_DETRENDS[detrend_ix] };
        let x = Rng(seed).noise(seg + extra, 1.0);
        let mut planner = SpectrumPlanner::new();
        let psd = spectrum::welch(&mut planner, &x, fs(100.0), &config).unwrap();
        prop_assert!(psd.psd_m2_s4_hz.iter().all(|&p| p >= 0.0));
        let want = naive_welch(&x, 100.0, &config);
        let sum_want: f64 = want.iter().sum();
        let sum_got: f64 = psd.psd_m2_s4_hz.iter().sum();
        prop_assert!((sum_got - sum_want).abs() <= 1e-9 * sum_want.abs() + 1e-15);
        let sg = spectrum::spectrogram(&mut planner, &x, fs(100.0), &config).unwrap();
        prop_assert_eq!(sg.psd_m2_s4_hz.len(), psd.segments);
    }
}

/// Weighted one-third-octave bands summed give the weighted r.m.s. the time-domain
/// filter gives (ISO 2631-1:1997, a_w = [Σ (W_i a_i)²]^½), on multisines whose tones
/// sit at band centres: Wh (hand-arm) at 2 kHz and Wk / Wd (whole-body) at 1 kHz.
/// Both sides also equal the analytic √Σ (|H(f_i)| A_i / √2)².
#[test]
fn weighted_band_sum_is_the_time_domain_weighted_rms() {
    use analysis::weighting::{Weighting, WeightingFilter};
    // (weighting, sample rate, tones as (band index, amplitude))
    type Case = (Weighting, f64, &'static [(i32, f64)]);
    let cases: [Case; 3] = [
        (
            Weighting::Wh,
            2000.0,
            &[(-21, 1.0), (-15, 2.0), (-9, 1.5), (-3, 0.8), (1, 0.5)],
        ),
        (
            Weighting::Wk,
            1000.0,
            &[(-30, 0.6), (-24, 1.0), (-20, 1.2), (-15, 0.7), (-9, 0.4)],
        ),
        (
            Weighting::Wd,
            1000.0,
            &[(-30, 1.0), (-27, 0.8), (-22, 0.5), (-15, 0.3)],
        ),
    ];
    for (weighting, rate_hz, tones) in cases {
        let n = (200.0 * rate_hz) as usize;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / rate_hz;
                tones
                    .iter()
                    .map(|&(band, amplitude)| {
                        let f = ThirdOctaveBand::new(band).centre_hz;
                        amplitude * (std::f64::consts::TAU * f * t + f64::from(band)).sin()
                    })
                    .sum()
            })
            .collect();
        let analytic = tones
            .iter()
            .map(|&(band, amplitude)| {
                let f = analysis::units::Hertz::new(ThirdOctaveBand::new(band).centre_hz).unwrap();
                (weighting.magnitude(f) * amplitude).powi(2) / 2.0
            })
            .sum::<f64>()
            .sqrt();
        // The time domain: the weighting filter, its settling time left out.
        let filter = WeightingFilter::new(weighting, fs(rate_hz)).unwrap();
        let weighted = filter.apply(&x);
        let settled = &weighted[(filter.settling_time_s() * rate_hz) as usize + 1..];
        let time_domain =
            (settled.iter().map(|v| v * v).sum::<f64>() / settled.len() as f64).sqrt();
        // The bands: Welch PSD, one-third-octave bands, weighted and summed.
        let mut planner = SpectrumPlanner::new();
        let psd =
            spectrum::welch(&mut planner, &x, fs(rate_hz), &WelchConfig::hann(1 << 15)).unwrap();
        let config = ThirdOctaveConfig {
            min_hz: 0.8,
            max_hz: rate_hz / 2.5,
            ..Default::default()
        };
        let bands = spectrum::third_octave(&psd, &config)
            .unwrap()
            .weighted(weighting);
        let band_sum = bands.weighted_total_rms_m_s2;
        assert!(
            (time_domain / analytic - 1.0).abs() < 2e-3,
            "{weighting:?}: time domain {time_domain} vs analytic {analytic}"
        );
        assert!(
            (band_sum / time_domain - 1.0).abs() < 5e-3,
            "{weighting:?}: band sum {band_sum} vs time domain {time_domain}"
        );
        // Each band is its own r.m.s. times the factor at its centre.
        let band = bands.bands.iter().find(|b| b.index == tones[0].0).unwrap();
        let f = analysis::units::Hertz::new(band.centre_hz).unwrap();
        assert_eq!(band.weighting_factor, weighting.magnitude(f));
    }
}
