//! The highest local maxima of a spectrum.

use serde::Serialize;

use super::amplitude::AmplitudeSpectrum;
use super::welch::Psd;
use crate::signal::check_finite;
use crate::{Error, Result};

/// A local maximum of a spectrum.
///
/// `value` is in the unit of the spectrum searched: (m/s²)²/Hz for a [`Psd`],
/// m/s² for an [`AmplitudeSpectrum`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct SpectralPeak {
    /// Index of the peak bin (the middle of a flat top, rounded down).
    pub bin: usize,
    /// Frequency of that bin, Hz.
    pub frequency_hz: f64,
    /// Spectrum value at that bin.
    pub value: f64,
    /// Peak frequency refined by a parabola through the logarithms of the three
    /// bins around it, Hz; `None` at a flat top wider than two bins or where a
    /// neighbour is zero.
    pub interpolated_frequency_hz: Option<f64>,
    /// Spectrum value at the parabola's vertex (same unit as `value`).
    pub interpolated_value: Option<f64>,
}

/// Indices of the local maxima of `values`, exactly as `scipy.signal.find_peaks`
/// without conditions (`_local_maxima_1d`):
///
/// ```text
/// i is a peak ⇔ 0 < i < n−1 and values[i−1] < values[i] and, for the run
///              values[i] = … = values[j] of equal values, values[j+1] < values[i];
///              a flat top i…j is reported once, at ⌊(i + j) / 2⌋.
/// ```
/// The first and last samples are never peaks. Indices are ascending.
pub fn local_maxima(values: &[f64]) -> Vec<usize> {
    let mut peaks = Vec::new();
    if values.len() < 3 {
        return peaks;
    }
    let i_max = values.len() - 1;
    let mut i = 1;
    while i < i_max {
        if values[i - 1] < values[i] {
            let mut ahead = i + 1;
            while ahead < i_max && values[ahead] == values[i] {
                ahead += 1;
            }
            if values[ahead] < values[i] {
                peaks.push((i + ahead - 1) / 2);
                i = ahead;
            }
        }
        i += 1;
    }
    peaks
}

/// The `count` highest local maxima, highest first.
///
/// Definition as the peer pipeline (`idx, _ = scipy.signal.find_peaks(P)`, then
/// the `count` largest `P[idx]`): local maxima by [`local_maxima`], sorted by
/// value descending; exact ties are ordered by ascending frequency (numpy's
/// unstable argsort leaves their order unspecified). Fewer than `count` peaks
/// are returned when the spectrum has fewer.
///
/// Each peak also carries a refined estimate from a parabola through the natural
/// logarithms (a, b, c) of the peak bin and its two neighbours (quadratic
/// interpolation of a log spectrum; J. O. Smith, *Spectral Audio Signal
/// Processing*, "Quadratic Interpolation of Spectral Peaks"):
///
/// ```text
/// p      = ½ (a − c) / (a − 2b + c)          bin offset, |p| ≤ ½
/// f_peak = f_m + p · (f_{m+1} − f_{m−1}) / 2
/// v_peak = exp(b − ¼ (a − c) p)
/// ```
/// For a Hann-windowed sine the frequency error is below 0.02 bin and the
/// amplitude error below 4 % (against up to 15 % scalloping loss at the bin).
///
/// # Errors
/// [`Error::InvalidParameter`] naming `count` when 0;
/// [`Error::DimensionMismatch`] naming `values` when the lengths differ;
/// [`Error::NonFinite`] naming `frequency_hz` or `values`.
pub fn find_peaks(frequency_hz: &[f64], values: &[f64], count: usize) -> Result<Vec<SpectralPeak>> {
    if count == 0 {
        return Err(Error::invalid("count", "must be at least 1"));
    }
    if values.len() != frequency_hz.len() {
        return Err(Error::DimensionMismatch {
            parameter: "values".into(),
            expected: format!("{} values (one per frequency)", frequency_hz.len()),
            got: format!("{} values", values.len()),
        });
    }
    check_finite("frequency_hz", frequency_hz)?;
    check_finite("values", values)?;

    let mut maxima = local_maxima(values);
    // Stable sort: equal values keep ascending frequency order.
    maxima.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    maxima.truncate(count);
    Ok(maxima
        .into_iter()
        .map(|m| peak_at(frequency_hz, values, m))
        .collect())
}

fn peak_at(frequency_hz: &[f64], values: &[f64], m: usize) -> SpectralPeak {
    let (lo, mid, hi) = (values[m - 1], values[m], values[m + 1]);
    let refined = if lo > 0.0 && mid > 0.0 && hi > 0.0 {
        let (a, b, c) = (lo.ln(), mid.ln(), hi.ln());
        let denom = a - 2.0 * b + c;
        (denom < 0.0).then(|| {
            let p = 0.5 * (a - c) / denom;
            let f = frequency_hz[m] + p * (frequency_hz[m + 1] - frequency_hz[m - 1]) / 2.0;
            (f, (b - 0.25 * (a - c) * p).exp())
        })
    } else {
        None
    };
    SpectralPeak {
        bin: m,
        frequency_hz: frequency_hz[m],
        value: mid,
        interpolated_frequency_hz: refined.map(|r| r.0),
        interpolated_value: refined.map(|r| r.1),
    }
}

impl Psd {
    /// The `count` highest peaks of the density ([`find_peaks`]); `value` in
    /// (m/s²)²/Hz.
    ///
    /// # Errors
    /// As [`find_peaks`].
    pub fn peaks(&self, count: usize) -> Result<Vec<SpectralPeak>> {
        find_peaks(&self.frequency_hz, &self.psd_m2_s4_hz, count)
    }
}

impl AmplitudeSpectrum {
    /// The `count` highest peaks of the amplitude spectrum ([`find_peaks`]);
    /// `value` in m/s².
    ///
    /// # Errors
    /// As [`find_peaks`].
    pub fn peaks(&self, count: usize) -> Result<Vec<SpectralPeak>> {
        find_peaks(&self.frequency_hz, &self.amplitude_m_s2, count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cases worked by hand from scipy's `_local_maxima_1d` definition.
    #[test]
    fn local_maxima_follow_scipy_definition() {
        // Plateau of two → left index; plateau of three → middle; edges never.
        assert_eq!(
            local_maxima(&[0.0, 2.0, 2.0, 1.0, 3.0, 3.0, 3.0, 0.0]),
            vec![1, 5]
        );
        assert_eq!(local_maxima(&[5.0, 1.0, 5.0]), Vec::<usize>::new());
        // A plateau that runs into the last sample is not a peak.
        assert_eq!(local_maxima(&[0.0, 1.0, 1.0, 1.0]), Vec::<usize>::new());
        // A shoulder (rise, flat, rise) is not a peak.
        assert_eq!(local_maxima(&[0.0, 1.0, 1.0, 2.0, 0.0]), vec![3]);
        assert_eq!(local_maxima(&[1.0, 2.0]), Vec::<usize>::new());
    }

    #[test]
    fn peaks_are_sorted_highest_first_ties_by_frequency() {
        let f: Vec<f64> = (0..9).map(f64::from).collect();
        let v = [0.0, 4.0, 0.0, 9.0, 0.0, 4.0, 0.0, 1.0, 0.0];
        let p = find_peaks(&f, &v, 3).unwrap();
        let bins: Vec<usize> = p.iter().map(|p| p.bin).collect();
        assert_eq!(bins, vec![3, 1, 5]);
    }

    /// A parabola in log space is recovered exactly: ln v = −(k − 4.3)² sampled at
    /// integers has its vertex at 4.3 with value 1.
    #[test]
    fn log_parabola_vertex_is_exact() {
        let f: Vec<f64> = (0..9).map(|k| 0.5 * k as f64).collect();
        let v: Vec<f64> = (0..9).map(|k| (-(k as f64 - 4.3).powi(2)).exp()).collect();
        let p = find_peaks(&f, &v, 1).unwrap()[0];
        assert_eq!(p.bin, 4);
        assert!((p.interpolated_frequency_hz.unwrap() - 0.5 * 4.3).abs() < 1e-12);
        assert!((p.interpolated_value.unwrap() - 1.0).abs() < 1e-12);
    }
}
