//! Sampled signals: one axis ([`Signal`]) or three ([`Triaxial`]), uniformly sampled.

use crate::units::SampleRate;
use crate::{Error, Result};

/// A uniformly sampled single-axis signal, acceleration in m/s² unless stated.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    samples: Vec<f64>,
    sample_rate: SampleRate,
}

impl Signal {
    /// Builds a signal, rejecting non-finite samples.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `samples` and the first bad index.
    pub fn new(samples: Vec<f64>, sample_rate: SampleRate) -> Result<Self> {
        check_finite("samples", &samples)?;
        Ok(Self {
            samples,
            sample_rate,
        })
    }

    /// The samples.
    pub fn samples(&self) -> &[f64] {
        &self.samples
    }

    /// The sampling rate.
    pub fn sample_rate(&self) -> SampleRate {
        self.sample_rate
    }

    /// Duration N / fs in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / self.sample_rate.hz()
    }

    /// Consumes the signal, returning its samples.
    pub fn into_samples(self) -> Vec<f64> {
        self.samples
    }
}

/// Three simultaneously sampled axes (x, y, z) of one accelerometer, in m/s².
#[derive(Debug, Clone, PartialEq)]
pub struct Triaxial {
    /// x axis samples.
    pub x: Vec<f64>,
    /// y axis samples.
    pub y: Vec<f64>,
    /// z axis samples.
    pub z: Vec<f64>,
    /// Common sampling rate.
    pub sample_rate: SampleRate,
}

impl Triaxial {
    /// Builds a triaxial record, checking equal lengths and finite values.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the axes differ in length, [`Error::NonFinite`].
    pub fn new(x: Vec<f64>, y: Vec<f64>, z: Vec<f64>, sample_rate: SampleRate) -> Result<Self> {
        for (name, axis) in [("y", &y), ("z", &z)] {
            if axis.len() != x.len() {
                return Err(Error::DimensionMismatch {
                    parameter: name.into(),
                    expected: format!("{} samples (as x)", x.len()),
                    got: format!("{} samples", axis.len()),
                });
            }
        }
        check_finite("x", &x)?;
        check_finite("y", &y)?;
        check_finite("z", &z)?;
        Ok(Self {
            x,
            y,
            z,
            sample_rate,
        })
    }

    /// Number of samples per axis.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Duration N / fs in seconds.
    pub fn duration_s(&self) -> f64 {
        self.x.len() as f64 / self.sample_rate.hz()
    }

    /// The axes in x, y, z order.
    pub fn axes(&self) -> [&[f64]; 3] {
        [&self.x, &self.y, &self.z]
    }
}

/// Checks that every value is finite.
///
/// # Errors
/// [`Error::NonFinite`] naming `parameter` and the first bad index.
pub fn check_finite(parameter: &str, values: &[f64]) -> Result<()> {
    // Blocks without early exit (vectorised), then the index in the first bad block.
    const BLOCK: usize = 1024;
    let first_bad_block = values
        .chunks(BLOCK)
        .position(|block| block.iter().fold(false, |bad, v| bad | !v.is_finite()));
    let Some(block) = first_bad_block else {
        return Ok(());
    };
    match values[block * BLOCK..]
        .iter()
        .position(|v| !v.is_finite())
        .map(|i| block * BLOCK + i)
    {
        Some(index) => Err(Error::NonFinite {
            parameter: parameter.into(),
            index,
        }),
        None => Ok(()),
    }
}

/// `values` sampled at `fs` passed through the frequency response `h(f)` as one
/// period of a steady state: the mean removed, every DFT bin k multiplied by
/// h(k·fs/n), transformed back. Circular: a response longer than the record wraps
/// around, as it does for a periodic input (a demo's simulated transmission).
///
/// ```text
/// y = IDFT( h(f_k) · DFT(x − x̄)_k ),   f_k = k fs / n,  k = 0 … n/2
/// ```
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite value; [`Error::InsufficientData`] below
/// two samples.
pub fn filter_periodic(
    values: &[f64],
    fs: SampleRate,
    h: impl Fn(f64) -> rustfft::num_complex::Complex64,
) -> Result<Vec<f64>> {
    check_finite("values", values)?;
    let n = values.len();
    if n < 2 {
        return Err(Error::InsufficientData {
            parameter: "values".into(),
            needed: 2,
            got: n,
        });
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let inverse = planner.plan_fft_inverse(n);
    let mut input: Vec<f64> = values.iter().map(|v| v - mean).collect();
    let mut spectrum = forward.make_output_vec();
    forward
        .process(&mut input, &mut spectrum)
        .map_err(|e| Error::invalid("values", e.to_string()))?;
    for (k, bin) in spectrum.iter_mut().enumerate() {
        *bin *= h(k as f64 * fs.hz() / n as f64);
    }
    // The DC and (even n) Nyquist bins of a real signal are real.
    spectrum[0].im = 0.0;
    if n.is_multiple_of(2) {
        let last = spectrum.len() - 1;
        spectrum[last].im = 0.0;
    }
    let mut out = inverse.make_output_vec();
    inverse
        .process(&mut spectrum, &mut out)
        .map_err(|e| Error::invalid("values", e.to_string()))?;
    for v in &mut out {
        *v /= n as f64;
    }
    Ok(out)
}

#[cfg(test)]
mod filter_tests {
    use super::*;
    use rustfft::num_complex::Complex64;
    use std::f64::consts::TAU;

    /// A tone on an exact bin through a gain and a phase comes out scaled and
    /// shifted; its offset is removed; a second tone through a zero is gone.
    #[test]
    fn a_tone_through_a_response_is_scaled_and_shifted() {
        let fs = SampleRate::new(400.0).unwrap();
        let n = 4000; // bins every 0.1 Hz
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / 400.0;
                9.81 + 2.0 * (TAU * 12.5 * t).sin() + (TAU * 50.0 * t).sin()
            })
            .collect();
        let (gain, phase) = (0.4, 0.7);
        let y = filter_periodic(&x, fs, |f| {
            if (f - 12.5).abs() < 1e-9 {
                Complex64::from_polar(gain, phase)
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .unwrap();
        for (i, v) in y.iter().enumerate() {
            let t = i as f64 / 400.0;
            let want = 2.0 * gain * (TAU * 12.5 * t + phase).sin();
            assert!((v - want).abs() < 1e-9, "{i}: {v} vs {want}");
        }
        assert!(filter_periodic(&[1.0], fs, |_| Complex64::new(1.0, 0.0)).is_err());
        assert!(filter_periodic(&[1.0, f64::NAN], fs, |_| Complex64::new(1.0, 0.0)).is_err());
    }
}
