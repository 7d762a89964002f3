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
