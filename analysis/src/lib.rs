//! # Vibrolab analysis: the pure numerical core
//!
//! Everything a vibration measurement becomes a number through lives here, with
//! no I/O, no async runtime, no database and no HTTP types.
//!
//! Conventions, binding for every module:
//! - SI units throughout: seconds, hertz, metres, kilograms, m/s². Units live in
//!   names (`sample_rate_hz`, `duration_s`) and in newtypes ([`units::SampleRate`],
//!   [`units::Hertz`]) so a frequency and a sample rate cannot be swapped.
//! - Angular frequencies are always named `omega_rad_s`; frequencies in Hz `_hz`.
//! - Errors name the offending parameter ([`Error`]); no public function panics on
//!   bad input.
//! - Every public function documents its formula, units, valid range and source.
//!
//! Module map:
//! - [`units`], [`signal`]: validated quantities and sampled signals.
//! - [`spectrum`]: amplitude spectrum, Welch PSD, cross-spectra, coherence, H1
//!   transmissibility, spectrograms, one-third-octave bands.
//! - [`weighting`]: the ISO 2631 / ISO 5349 / ISO 8041 frequency weightings.
//! - [`exposure`]: r.m.s., running r.m.s., MTVV, VDV, a_hv, A(8), points, daily exposure.
//! - [`modal`]: linear n-DOF models, natural frequencies, FRF, time response, fits.
//! - [`anthropometry`]: segment parameters from body mass (regression tables).
//! - [`calibration`]: six-position (tumble) calibration of a triaxial accelerometer.
//! - [`calibrator`]: the sensitivity at a reference calibrator's frequency.
//! - [`timebase`]: sample times to contiguous segments on uniform grids (pauses, resets, jitter).
//! - [`decimate`]: min/max decimation for plots.
//! - [`replay`]: records read piece by piece, for analyses in bounded memory.
//! - [`common_grid`]: two records on one clock paired sample for sample.
//! - [`agreement`]: two sensors side by side: lag, weighted r.m.s. ratio,
//!   Bland–Altman limits, band ratios and the correction between them.

#![warn(missing_docs)]

pub mod agreement;
pub mod anthropometry;
pub mod calibration;
pub mod calibrator;
pub mod common_grid;
pub mod decimate;
pub mod error;
pub mod exposure;
pub mod logged;
pub mod modal;
pub mod replay;
pub mod signal;
pub mod spectrum;
pub mod timebase;
pub mod units;
pub mod weighting;

pub use error::{Error, Result};
