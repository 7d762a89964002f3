//! # Frequency weightings of ISO 2631-1, ISO 2631-2, ISO 2631-4, ISO 5349-1 and ISO 8041-1
//!
//! Every weighting is one analogue cascade (ISO 8041-1 §5.6, ISO 2631-1 Annex A,
//! ISO 5349-1 Annex A), with `s = j·2πf`, `w_i = 2π f_i`, and an infinite `f_i`
//! removing its term:
//!
//! ```text
//! H(s)  = Hh(s) · Hl(s) · Ht(s) · Hs(s)
//!
//! Hh(s) = 1 / (1 + w1/(Q1 s) + (w1/s)²)                       high-pass band limit, Q1 = 1/√2
//! Hl(s) = 1 / (1 + s/(Q2 w2) + (s/w2)²)                       low-pass band limit,  Q2 = 1/√2
//! Ht(s) = K (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)²)            acceleration–velocity transition
//! Hs(s) = (w5/w6)² (1 + s/(Q5 w5) + (s/w5)²) / (1 + s/(Q6 w6) + (s/w6)²)   upward step
//! ```
//!
//! `Hs` tends to `(w5/w6)²` at low frequency and to 1 at high frequency: written with
//! monic polynomials it is `(s² + w5 s/Q5 + w5²) / (s² + w6 s/Q6 + w6²)`, with *no*
//! prefactor. This normalised form (ISO 8041-1 Annex B) is what
//! `WeightingParameters::response_at_hz` computes, and it reproduces the printed
//! tables: ISO 8041-1 Table B.8 gives Wk = 0.4825 at 1 Hz, and this code 0.48247.
//! The project's `domain.md` §2 prints `Hs = (w5/w6)² (s² + w5 s/Q5 + w5²) / (s² +
//! w6 s/Q6 + w6²)`, the prefactor *and* the monic polynomials: read literally that
//! multiplies Hs by (w5/w6)² = (2.37/3.35)² = 0.5005 for Wk and gives 0.2415 at 1 Hz,
//! half the standard's value. Do not "fix" the code to that printed formula.
//!
//! | W  | use                          | f1 Hz    | f2 Hz    | f3 Hz  | f4 Hz  | Q4   | f5 Hz  | Q5   | f6 Hz | Q6   | K     |
//! |----|------------------------------|----------|----------|--------|--------|------|--------|------|-------|------|-------|
//! | Wh | hand-arm, all axes (5349-1)  | 10^0.8   | 10^3.1   | 15.915 | 15.915 | 0.64 | ∞      |      | ∞     |      | 1     |
//! | Wk | whole-body z (2631-1)        | 0.4      | 100      | 12.5   | 12.5   | 0.63 | 2.37   | 0.91 | 3.35  | 0.91 | 1     |
//! | Wd | whole-body x, y (2631-1)     | 0.4      | 100      | 2.0    | 2.0    | 0.63 | ∞      |      | ∞     |      | 1     |
//! | Wc | seat-back x (2631-1)         | 0.4      | 100      | 8.0    | 8.0    | 0.63 | ∞      |      | ∞     |      | 1     |
//! | We | rotational (2631-1)          | 0.4      | 100      | 1.0    | 1.0    | 0.63 | ∞      |      | ∞     |      | 1     |
//! | Wj | head, recumbent (2631-1)     | 0.4      | 100      | ∞      | ∞      |      | 3.75   | 0.91 | 5.32  | 0.91 | 1     |
//! | Wf | motion sickness (2631-1)     | 0.08     | 0.63     | ∞      | 0.25   | 0.86 | 0.0625 | 0.80 | 0.10  | 0.80 | 1     |
//! | Wb | rail vehicles z (2631-4)     | 0.4      | 100      | 16     | 16     | 0.55 | 2.5    | 0.90 | 4.0   | 0.95 | 1.024 |
//! | Wm | buildings (2631-2)           | 10^-0.1  | 100      | 5.684  | 5.684  | 0.5  | ∞      |      | ∞     |      | 1     |
//!
//! Parameters as reproduced in the Larson Davis HVM200 manual (Table 3.1, "source:
//! ISO 8041") and `jmrplens/phonometry`. The analogue response is checked in
//! `analysis/tests/weighting.rs` against the printed ISO 8041-1 Annex B factors and
//! phases (every band, all nine weightings), ISO 8041-1 Table 1, ISO 5349-1 Table A.2
//! and ISO 2631-2 Table A.1 (committed in `analysis/tests/fixtures/weighting_*.json`,
//! see `tools/weighting_reference.md`).
//!
//! The digital realisation, [`WeightingFilter`], is described in [`filter`].

use rustfft::num_complex::Complex64;

use crate::units::Hertz;

pub mod filter;

pub(crate) use filter::WeightedStream;
pub use filter::WeightingFilter;

/// Q of the two Butterworth band-limiting sections, 1/√2.
const Q_BAND_LIMIT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// One of the nine frequency weightings of ISO 8041-1. Serialised by its standard
/// symbol (`"Wh"`, `"Wk"`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub enum Weighting {
    /// Hand-transmitted vibration, all three axes (ISO 5349-1).
    Wh,
    /// Whole-body, z axis, seated/standing/recumbent; health, comfort, perception (ISO 2631-1).
    Wk,
    /// Whole-body, x and y axes (ISO 2631-1).
    Wd,
    /// Seat-back, x axis (ISO 2631-1).
    Wc,
    /// Rotational vibration (ISO 2631-1).
    We,
    /// Vertical vibration of the head of a recumbent person (ISO 2631-1).
    Wj,
    /// Motion sickness, z axis, 0.1–0.5 Hz (ISO 2631-1).
    Wf,
    /// Passengers and crew of rail vehicles, z axis (ISO 2631-4, ISO 8041-1).
    Wb,
    /// Vibration in buildings, all axes (ISO 2631-2).
    Wm,
}

/// The parameters of one weighting's analogue cascade (see the module table).
///
/// Frequencies in hertz; `f64::INFINITY` marks a term the weighting does not have.
/// A quality factor of a term that is absent is `None`. Serialising an infinite
/// frequency to JSON gives `null`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WeightingParameters {
    /// Corner of the high-pass band limit, Hz.
    pub f1_hz: f64,
    /// Corner of the low-pass band limit, Hz.
    pub f2_hz: f64,
    /// Zero of the acceleration–velocity transition, Hz (∞: no zero).
    pub f3_hz: f64,
    /// Pole pair of the acceleration–velocity transition, Hz (∞: no transition).
    pub f4_hz: f64,
    /// Zero pair of the upward step, Hz (∞: no step).
    pub f5_hz: f64,
    /// Pole pair of the upward step, Hz (∞: no step).
    pub f6_hz: f64,
    /// Quality factor of the high-pass band limit (1/√2).
    pub q1: f64,
    /// Quality factor of the low-pass band limit (1/√2).
    pub q2: f64,
    /// Quality factor of the transition pole pair.
    pub q4: Option<f64>,
    /// Quality factor of the step's zero pair.
    pub q5: Option<f64>,
    /// Quality factor of the step's pole pair.
    pub q6: Option<f64>,
    /// Gain factor K of the transition (1.024 for Wb, otherwise 1).
    pub k: f64,
}

impl Weighting {
    /// The nine weightings, in the order of the module table.
    pub const ALL: [Weighting; 9] = [
        Weighting::Wh,
        Weighting::Wk,
        Weighting::Wd,
        Weighting::Wc,
        Weighting::We,
        Weighting::Wj,
        Weighting::Wf,
        Weighting::Wb,
        Weighting::Wm,
    ];

    /// The standard symbol, e.g. `"Wh"`.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Wh => "Wh",
            Weighting::Wk => "Wk",
            Weighting::Wd => "Wd",
            Weighting::Wc => "Wc",
            Weighting::We => "We",
            Weighting::Wj => "Wj",
            Weighting::Wf => "Wf",
            Weighting::Wb => "Wb",
            Weighting::Wm => "Wm",
        }
    }

    /// The cascade parameters (module table; ISO 8041-1 Table 3 layout).
    pub fn parameters(self) -> WeightingParameters {
        const INF: f64 = f64::INFINITY;
        let band = |f1_hz: f64, f2_hz: f64| WeightingParameters {
            f1_hz,
            f2_hz,
            f3_hz: INF,
            f4_hz: INF,
            f5_hz: INF,
            f6_hz: INF,
            q1: Q_BAND_LIMIT,
            q2: Q_BAND_LIMIT,
            q4: None,
            q5: None,
            q6: None,
            k: 1.0,
        };
        let transition =
            |p: WeightingParameters, f3_hz: f64, f4_hz: f64, q4: f64| WeightingParameters {
                f3_hz,
                f4_hz,
                q4: Some(q4),
                ..p
            };
        let step = |p: WeightingParameters, f5_hz: f64, q5: f64, f6_hz: f64, q6: f64| {
            WeightingParameters {
                f5_hz,
                f6_hz,
                q5: Some(q5),
                q6: Some(q6),
                ..p
            }
        };
        let whole_body = band(0.4, 100.0);
        match self {
            Weighting::Wh => {
                transition(band(10f64.powf(0.8), 10f64.powf(3.1)), 15.915, 15.915, 0.64)
            }
            Weighting::Wk => step(
                transition(whole_body, 12.5, 12.5, 0.63),
                2.37,
                0.91,
                3.35,
                0.91,
            ),
            Weighting::Wd => transition(whole_body, 2.0, 2.0, 0.63),
            Weighting::Wc => transition(whole_body, 8.0, 8.0, 0.63),
            Weighting::We => transition(whole_body, 1.0, 1.0, 0.63),
            Weighting::Wj => step(whole_body, 3.75, 0.91, 5.32, 0.91),
            Weighting::Wf => step(
                transition(band(0.08, 0.63), INF, 0.25, 0.86),
                0.0625,
                0.80,
                0.10,
                0.80,
            ),
            Weighting::Wb => WeightingParameters {
                k: 1.024,
                ..step(
                    transition(whole_body, 16.0, 16.0, 0.55),
                    2.5,
                    0.90,
                    4.0,
                    0.95,
                )
            },
            Weighting::Wm => transition(band(10f64.powf(-0.1), 100.0), 5.684, 5.684, 0.5),
        }
    }

    /// The band-limiting corners `(f1, f2)` in Hz.
    pub fn band_limits_hz(self) -> (f64, f64) {
        let p = self.parameters();
        (p.f1_hz, p.f2_hz)
    }

    /// The analogue frequency response H(j2πf) of the cascade (module docs),
    /// dimensionless (weighted m/s² per m/s²). H(0) = 0 (the high-pass blocks DC).
    ///
    /// Valid for every finite `frequency ≥ 0` (the [`Hertz`] type guarantees it).
    pub fn response(self, frequency: Hertz) -> Complex64 {
        self.parameters().response_at_hz(frequency.hz())
    }

    /// |H(j2πf)|, the weighting factor of ISO 8041-1 Annex B at `frequency`.
    pub fn magnitude(self, frequency: Hertz) -> f64 {
        self.response(frequency).norm()
    }

    /// The band-limiting part alone, Hh(j2πf) · Hl(j2πf) (ISO 8041-1 Formulae (1) and
    /// (2); the "band-limiting factor" column of Annex B).
    pub fn band_limiting_response(self, frequency: Hertz) -> Complex64 {
        let p = self.parameters();
        WeightingParameters {
            f3_hz: f64::INFINITY,
            f4_hz: f64::INFINITY,
            f5_hz: f64::INFINITY,
            f6_hz: f64::INFINITY,
            q4: None,
            q5: None,
            q6: None,
            k: 1.0,
            ..p
        }
        .response_at_hz(frequency.hz())
    }
}

impl std::fmt::Display for Weighting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl WeightingParameters {
    /// H(j2πf) for a frequency in Hz (any finite value ≥ 0; see [`Weighting::response`]).
    pub(crate) fn response_at_hz(&self, frequency_hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, std::f64::consts::TAU * frequency_hz);
        let omega = |f_hz: f64| std::f64::consts::TAU * f_hz;
        let one = Complex64::new(1.0, 0.0);
        // Normalised second-order polynomial 1 + s/(q w) + (s/w)²; 1 when w = ∞.
        let quadratic = |f_hz: f64, q: Option<f64>| -> Complex64 {
            match q {
                Some(q) if f_hz.is_finite() => {
                    let x = s / omega(f_hz);
                    one + x / q + x * x
                }
                _ => one,
            }
        };
        let mut h = one;
        if self.f1_hz.is_finite() {
            // s² / (s² + w1 s/Q1 + w1²): the polynomial form keeps f = 0 finite (H = 0).
            let w1 = omega(self.f1_hz);
            h *= s * s / (s * s + s * (w1 / self.q1) + w1 * w1);
        }
        h /= quadratic(self.f2_hz, Some(self.q2));
        if self.f3_hz.is_finite() {
            h *= one + s / omega(self.f3_hz);
        }
        h /= quadratic(self.f4_hz, self.q4);
        if self.f5_hz.is_finite() && self.f6_hz.is_finite() {
            // (w5/w6)² · (1 + s/(Q5 w5) + (s/w5)²) / (1 + s/(Q6 w6) + (s/w6)²) is the
            // monic ratio (s² + w5 s/Q5 + w5²) / (s² + w6 s/Q6 + w6²): ISO 8041-1 Annex B,
            // Wk(1 Hz) = 0.4825. domain.md §2 prints the prefactor in front of the monic
            // ratio, which would apply (w5/w6)² twice: Wk(1 Hz) = 0.2415 (module docs).
            let ratio = self.f5_hz / self.f6_hz;
            h *= ratio * ratio * quadratic(self.f5_hz, self.q5) / quadratic(self.f6_hz, self.q6);
        }
        h * self.k
    }

    /// The slowest decay rate (rad/s, the smallest −Re p over the poles p of H):
    /// it sets how long the impulse response, and the switch-on transient, last.
    ///
    /// ```text
    /// pole pair (w, Q), Q > 1/2:  −Re p = w / (2Q)
    /// Q ≤ 1/2 (real poles):       slower root w (1/(2Q) − √(1/(4Q²) − 1))
    /// ```
    pub(crate) fn slowest_decay_rate_rad_s(&self) -> f64 {
        let pair = |f_hz: f64, q: f64| -> f64 {
            let w = std::f64::consts::TAU * f_hz;
            let half_over_q = 0.5 / q;
            if q > 0.5 {
                w * half_over_q
            } else {
                w * (half_over_q - (half_over_q * half_over_q - 1.0).max(0.0).sqrt())
            }
        };
        let mut rates = vec![pair(self.f1_hz, self.q1), pair(self.f2_hz, self.q2)];
        if let Some(q4) = self.q4.filter(|_| self.f4_hz.is_finite()) {
            rates.push(pair(self.f4_hz, q4));
        }
        if let Some(q6) = self.q6.filter(|_| self.f6_hz.is_finite()) {
            rates.push(pair(self.f6_hz, q6));
        }
        rates
            .into_iter()
            .filter(|r| r.is_finite())
            .fold(f64::INFINITY, f64::min)
    }
}
