//! One-third-octave bands (IEC 61260-1:2014, base ten) and band r.m.s. values
//! integrated from a PSD.
//!
//! ```text
//! band index n (n = 0 is the 1 kHz band, n = −30 the 1 Hz band)
//! exact mid-band   f_m = 1000 · 10^(n/10) Hz         IEC 61260-1:2014 eq. (2), G = 10^(3/10)
//! band edges       f_1 = f_m · 10^(−1/20),  f_2 = f_m · 10^(+1/20)      eq. (4), (5)
//! nominal label    R10 preferred number: 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 × 10^d
//!                  (ISO 266:1997 Table 1; IEC 61260-1:2014 Annex E)
//! ```
//! Consecutive bands share their edges (`f_2` of band n is `f_1` of band n+1), so
//! bands tile the frequency axis.

use serde::{Deserialize, Serialize};

use super::welch::Psd;
use crate::signal::check_finite;
use crate::{Error, Result};

/// Reference frequency of the band series, Hz (IEC 61260-1:2014, 5.2).
pub const REFERENCE_FREQUENCY_HZ: f64 = 1000.0;

/// R10 preferred-number mantissas (ISO 3, ISO 266:1997): the nominal labels of
/// the ten one-third-octave bands of one decade.
pub const NOMINAL_MANTISSAS: [f64; 10] = [1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0];

/// One one-third-octave band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ThirdOctaveBand {
    /// Band index n relative to 1 kHz (n = −30 → 1 Hz, n = 26 → 400 Hz).
    pub index: i32,
    /// Nominal mid-band frequency (label), Hz: 1, 1.25, 1.6 … 31.5 … 400 ….
    pub nominal_hz: f64,
    /// Exact mid-band frequency `1000 · 10^(n/10)`, Hz.
    pub centre_hz: f64,
    /// Lower band edge `f_m · 10^(−1/20)`, Hz.
    pub lower_hz: f64,
    /// Upper band edge `f_m · 10^(+1/20)`, Hz.
    pub upper_hz: f64,
}

impl ThirdOctaveBand {
    /// The band with index `index` (see the module docs for the formulas).
    pub fn new(index: i32) -> Self {
        let centre_hz = REFERENCE_FREQUENCY_HZ * 10f64.powf(f64::from(index) / 10.0);
        Self {
            index,
            nominal_hz: nominal_frequency_hz(index),
            centre_hz,
            lower_hz: REFERENCE_FREQUENCY_HZ * 10f64.powf((f64::from(index) - 0.5) / 10.0),
            upper_hz: REFERENCE_FREQUENCY_HZ * 10f64.powf((f64::from(index) + 0.5) / 10.0),
        }
    }

    /// The band whose exact centre is nearest to `frequency_hz` on a log scale,
    /// `n = round(10 · log10(f / 1000))` — a nominal label selects its own band.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `frequency_hz` unless finite and in
    /// (0, 10^12) Hz.
    pub fn nearest(frequency_hz: f64) -> Result<Self> {
        if !(frequency_hz.is_finite() && frequency_hz > 0.0 && frequency_hz < 1e12) {
            return Err(Error::invalid(
                "frequency_hz",
                format!("must be a finite frequency in (0, 1e12) Hz, got {frequency_hz}"),
            ));
        }
        // |n| ≤ 120 here, so the cast cannot truncate.
        Ok(Self::new(
            (10.0 * (frequency_hz / REFERENCE_FREQUENCY_HZ).log10()).round() as i32,
        ))
    }

    /// Band width `f_2 − f_1 ≈ 0.2316 · f_m`, Hz.
    pub fn bandwidth_hz(&self) -> f64 {
        self.upper_hz - self.lower_hz
    }
}

/// The nominal (labelled) mid-band frequency of band `index`: the R10 preferred
/// number `NOMINAL_MANTISSAS[n mod 10] · 10^(⌊n/10⌋ + 3)` Hz (ISO 266:1997;
/// IEC 61260-1:2014 Annex E). E.g. n = −29 → 1.25 Hz, n = 5 → 3150 Hz.
pub fn nominal_frequency_hz(index: i32) -> f64 {
    let mantissa = NOMINAL_MANTISSAS[index.rem_euclid(10) as usize];
    let decade = index.div_euclid(10) + 3;
    // Multiply or divide by an exact power of ten, so labels print as written.
    if decade >= 0 {
        mantissa * 10f64.powi(decade)
    } else {
        mantissa / 10f64.powi(-decade)
    }
}

/// The bands from the one nearest `min_hz` to the one nearest `max_hz`
/// ([`ThirdOctaveBand::nearest`]), ascending. `(1.0, 400.0)` gives the 27 bands
/// 1 Hz … 400 Hz of the peer pipeline.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `min_hz` / `max_hz` when not positive
/// finite, or `max_hz` when below `min_hz`.
pub fn third_octave_bands(min_hz: f64, max_hz: f64) -> Result<Vec<ThirdOctaveBand>> {
    let first = ThirdOctaveBand::nearest(min_hz).map_err(|e| rename(e, "min_hz"))?;
    let last = ThirdOctaveBand::nearest(max_hz).map_err(|e| rename(e, "max_hz"))?;
    if max_hz < min_hz {
        return Err(Error::invalid(
            "max_hz",
            format!("must not be below min_hz ({min_hz} Hz), got {max_hz}"),
        ));
    }
    Ok((first.index..=last.index)
        .map(ThirdOctaveBand::new)
        .collect())
}

fn rename(error: Error, parameter: &str) -> Error {
    match error {
        Error::InvalidParameter { reason, .. } => Error::invalid(parameter, reason),
        other => other,
    }
}

/// How the PSD bins are summed into a band.
///
/// Serialised in snake_case: `"proportional"`, `"whole_bins"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum BandIntegration {
    /// Each bin k stands for the interval `[f_k − df/2, f_k + df/2]` with constant
    /// density P_k; the band takes the part of every interval inside `[f_1, f_2]`:
    ///
    /// ```text
    /// ms = Σ_k P_k · |[f_k − df/2, f_k + df/2] ∩ [f_1, f_2]|
    /// ```
    /// Bands then tile exactly: the band mean squares add up to the PSD integral
    /// over the covered range, whatever df.
    #[default]
    Proportional,
    /// The peer pipeline's rule: the bins whose centre lies in `[f_1, f_2)`,
    /// each counted whole, `ms = Σ_{f_1 ≤ f_k < f_2} P_k · df` (numpy
    /// `searchsorted(side='left')` on both edges). Use it to compare with the peer.
    WholeBins,
}

/// Which bands, and how to integrate them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThirdOctaveConfig {
    /// Lowest band: the one nearest this frequency, Hz (default 1).
    pub min_hz: f64,
    /// Highest band: the one nearest this frequency, Hz (default 400). Bands
    /// whose upper edge lies above the Nyquist frequency are left out.
    pub max_hz: f64,
    /// Bin summation rule (default [`BandIntegration::Proportional`]).
    pub integration: BandIntegration,
}

impl Default for ThirdOctaveConfig {
    fn default() -> Self {
        Self {
            min_hz: 1.0,
            max_hz: 400.0,
            integration: BandIntegration::Proportional,
        }
    }
}

/// A band and its r.m.s. value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ThirdOctaveLevel {
    /// The band.
    #[serde(flatten)]
    pub band: ThirdOctaveBand,
    /// Band r.m.s., m/s² (√ of the band mean square).
    pub band_rms_m_s2: f64,
    /// Number of PSD bins whose centre lies in `[f_1, f_2)` (the peer's `bins`).
    /// Fewer than about 4 (the Hann main lobe) means the band is not resolved:
    /// its value is spread into neighbouring bands; use a longer segment.
    pub bins: usize,
}

/// One-third-octave band r.m.s. values of a record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ThirdOctaveSpectrum {
    /// Bands in ascending frequency.
    pub bands: Vec<ThirdOctaveLevel>,
    /// How bins were summed.
    pub integration: BandIntegration,
    /// Bin spacing of the PSD used, Hz.
    pub df_hz: f64,
    /// √(Σ band mean squares): the r.m.s. over the covered range, m/s².
    pub total_rms_m_s2: f64,
}

/// Band r.m.s. values from a one-sided PSD:
///
/// ```text
/// a_rms(band) = √( ∫_{f_1}^{f_2} P(f) df )       integral per [`BandIntegration`]
/// ```
///
/// Units: a PSD in (m/s²)²/Hz gives m/s². Bands are chosen by
/// `config.min_hz … config.max_hz` ([`third_octave_bands`]); bands whose upper
/// edge exceeds the Nyquist frequency `df · segment_len / 2` are dropped. This
/// is a narrow-band synthesis, not the IEC 61260-1 filter bank: each band is
/// ideal (rectangular), which is exact for r.m.s. as long as the band spans
/// several bins; for the default 4096-sample segments at 1 kHz (df ≈ 0.244 Hz)
/// the bands below ≈ 4 Hz are narrower than four bins and are not resolved —
/// see [`ThirdOctaveLevel::bins`].
///
/// # Errors
/// - As [`third_octave_bands`] for the range;
/// - [`Error::InvalidParameter`] naming `max_hz` when no band fits below Nyquist;
/// - [`Error::DimensionMismatch`] / [`Error::NonFinite`] / [`Error::InvalidParameter`]
///   naming the `psd` field when a hand-built [`Psd`] is inconsistent.
pub fn third_octave(psd: &Psd, config: &ThirdOctaveConfig) -> Result<ThirdOctaveSpectrum> {
    check_psd(psd)?;
    let nyquist_hz = psd.df_hz * psd.config.segment_len as f64 / 2.0;
    let bands: Vec<ThirdOctaveBand> = third_octave_bands(config.min_hz, config.max_hz)?
        .into_iter()
        .filter(|b| b.upper_hz <= nyquist_hz)
        .collect();
    if bands.is_empty() {
        return Err(Error::invalid(
            "max_hz",
            format!(
                "no one-third-octave band in range lies below the Nyquist frequency {nyquist_hz} Hz"
            ),
        ));
    }
    let mut total = 0.0;
    let levels = bands
        .into_iter()
        .map(|band| {
            let (ms, bins) =
                band_mean_square(psd, band.lower_hz, band.upper_hz, config.integration);
            total += ms;
            ThirdOctaveLevel {
                band,
                band_rms_m_s2: ms.sqrt(),
                bins,
            }
        })
        .collect();
    Ok(ThirdOctaveSpectrum {
        bands: levels,
        integration: config.integration,
        df_hz: psd.df_hz,
        total_rms_m_s2: total.sqrt(),
    })
}

/// A band's r.m.s. times the frequency weighting's factor at its centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WeightedBand {
    /// Band index n relative to 1 kHz.
    pub index: i32,
    /// Nominal mid-band frequency (label), Hz.
    pub nominal_hz: f64,
    /// Exact mid-band frequency, Hz.
    pub centre_hz: f64,
    /// |H(j2π f_m)| of the weighting at the exact mid-band frequency (ISO 8041-1
    /// Annex B; the factors ISO 2631-1 Table 3 and ISO 5349-1 Table A.2 tabulate at the
    /// nominal frequencies, rounded).
    pub weighting_factor: f64,
    /// W_i · a_i, m/s².
    pub weighted_rms_m_s2: f64,
}

/// One-third-octave band values weighted band by band, and their sum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WeightedThirdOctave {
    /// The frequency weighting (`Wh`, `Wd`, `Wk`, …).
    pub weighting: crate::weighting::Weighting,
    /// Bands in ascending frequency.
    pub bands: Vec<WeightedBand>,
    /// a_w = √(Σ (W_i a_i)²) over the bands, m/s²: the weighted r.m.s. the
    /// time-domain filter gives, to the extent the bands cover the weighting's range
    /// and the weighting is flat enough across each band.
    pub weighted_total_rms_m_s2: f64,
}

impl ThirdOctaveSpectrum {
    /// Each band weighted by `weighting`'s factor at its exact mid-band frequency, and
    /// the weighted r.m.s. summed from them:
    ///
    /// ```text
    /// a_w = [ Σ_i (W_i · a_i)² ]^½        (ISO 2631-1:1997, a_w from one-third-octave
    ///                                      band values; ISO 5349-1:2001 Annex A)
    /// W_i = |H(j2π f_m,i)|                 (the exact analogue weighting, ISO 8041-1)
    /// ```
    pub fn weighted(&self, weighting: crate::weighting::Weighting) -> WeightedThirdOctave {
        let bands: Vec<WeightedBand> = self
            .bands
            .iter()
            .map(|level| {
                let factor = crate::units::Hertz::new(level.band.centre_hz)
                    .map_or(0.0, |f| weighting.magnitude(f));
                WeightedBand {
                    index: level.band.index,
                    nominal_hz: level.band.nominal_hz,
                    centre_hz: level.band.centre_hz,
                    weighting_factor: factor,
                    weighted_rms_m_s2: factor * level.band_rms_m_s2,
                }
            })
            .collect();
        let total = bands
            .iter()
            .map(|b| b.weighted_rms_m_s2.powi(2))
            .sum::<f64>()
            .sqrt();
        WeightedThirdOctave {
            weighting,
            bands,
            weighted_total_rms_m_s2: total,
        }
    }
}

impl Psd {
    /// r.m.s. in an arbitrary band `[lower_hz, upper_hz]`, m/s², integrated as
    /// `integration` says (see [`third_octave`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `lower_hz` / `upper_hz` when not
    /// finite, negative or inverted; as [`third_octave`] for an inconsistent PSD.
    pub fn band_rms_m_s2(
        &self,
        lower_hz: f64,
        upper_hz: f64,
        integration: BandIntegration,
    ) -> Result<f64> {
        check_psd(self)?;
        if !(lower_hz.is_finite() && lower_hz >= 0.0) {
            return Err(Error::invalid(
                "lower_hz",
                format!("must be a finite frequency ≥ 0 Hz, got {lower_hz}"),
            ));
        }
        if !(upper_hz.is_finite() && upper_hz > lower_hz) {
            return Err(Error::invalid(
                "upper_hz",
                format!("must be finite and above lower_hz ({lower_hz}), got {upper_hz}"),
            ));
        }
        Ok(band_mean_square(self, lower_hz, upper_hz, integration)
            .0
            .sqrt())
    }
}

fn check_psd(psd: &Psd) -> Result<()> {
    if psd.psd_m2_s4_hz.len() != psd.frequency_hz.len() {
        return Err(Error::DimensionMismatch {
            parameter: "psd_m2_s4_hz".into(),
            expected: format!("{} values (one per frequency)", psd.frequency_hz.len()),
            got: format!("{} values", psd.psd_m2_s4_hz.len()),
        });
    }
    if psd.frequency_hz.is_empty() {
        return Err(Error::InsufficientData {
            parameter: "psd_m2_s4_hz".into(),
            needed: 1,
            got: 0,
        });
    }
    if !(psd.df_hz.is_finite() && psd.df_hz > 0.0) {
        return Err(Error::invalid(
            "df_hz",
            format!("must be finite and positive, got {}", psd.df_hz),
        ));
    }
    check_finite("frequency_hz", &psd.frequency_hz)?;
    check_finite("psd_m2_s4_hz", &psd.psd_m2_s4_hz)
}

/// Band mean square and the number of bin centres in `[lower, upper)`. The bins
/// are located by binary search on `frequency_hz` (ascending, spacing `df_hz`).
fn band_mean_square(
    psd: &Psd,
    lower_hz: f64,
    upper_hz: f64,
    integration: BandIntegration,
) -> (f64, usize) {
    let f = &psd.frequency_hz;
    let p = &psd.psd_m2_s4_hz;
    let df = psd.df_hz;
    let first_in = f.partition_point(|&fk| fk < lower_hz);
    let end_in = f.partition_point(|&fk| fk < upper_hz);
    let bins = end_in.saturating_sub(first_in);
    let ms = match integration {
        BandIntegration::WholeBins => p[first_in..end_in.max(first_in)].iter().sum::<f64>() * df,
        BandIntegration::Proportional => {
            let half = df / 2.0;
            let start = f.partition_point(|&fk| fk + half <= lower_hz);
            f[start..]
                .iter()
                .zip(&p[start..])
                .take_while(|&(&fk, _)| fk - half < upper_hz)
                .map(|(&fk, &pk)| {
                    pk * ((fk + half).min(upper_hz) - (fk - half).max(lower_hz)).max(0.0)
                })
                .sum()
        }
    };
    (ms.max(0.0), bins)
}
