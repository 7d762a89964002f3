//! A sensor's calibration: applied to stored samples on read, and fitted from a
//! six-position (tumble) capture by `analysis::calibration`.
//!
//! Convention (`analysis::calibration`, AN-1057 equations 17–18, datasheet.md
//! "6-position (tumble) static calibration"), per axis, in m/s²:
//!
//! ```text
//! a_raw = offset + gain · a_true        so        a_calibrated = (a_raw − offset) / gain
//! ```
//!
//! Stored chunks keep the raw values exactly as received (on their quantum grid,
//! losslessly); the stream's calibration snapshot is applied on every read, so the
//! raw values stay recoverable (`?raw=true`) and re-calibrating stored data is a
//! change of the snapshot, never a rewrite of the samples.

use analysis::calibration::{self as fit, AxisCalibration, CalibrationLimits, StillnessCriteria};
use analysis::signal::Triaxial;
use serde::Serialize;
use utoipa::ToSchema;

use crate::domain::Calibration;
use crate::store::SampleBlock;

impl Calibration {
    /// The per-axis correction as `analysis` computes it.
    pub fn correction(&self) -> fit::Calibration {
        fit::Calibration {
            axes: std::array::from_fn(|k| AxisCalibration {
                offset_m_s2: self.offset_m_s2[k],
                gain: self.gain[k],
            }),
        }
    }
}

/// Corrects every sample of `block` in place: `(raw − offset) / gain` per axis.
pub fn apply(block: &mut SampleBlock, calibration: &Calibration) {
    let c = calibration.correction();
    for (axis, values) in [&mut block.x_m_s2, &mut block.y_m_s2, &mut block.z_m_s2]
        .into_iter()
        .enumerate()
    {
        for v in values.iter_mut() {
            *v = c.axes[axis].correct(*v);
        }
    }
}

/// Sets every value of the axes a stream did not measure (`measured[axis]` false) to
/// `value`: 0 after a calibration (what it gave them, an offset, is not a reading),
/// NaN in a download that has no null.
pub fn fill_unmeasured(block: &mut SampleBlock, measured: [bool; 3], value: f64) {
    for (values, measured) in [&mut block.x_m_s2, &mut block.y_m_s2, &mut block.z_m_s2]
        .into_iter()
        .zip(measured)
    {
        if !measured {
            values.iter_mut().for_each(|v| *v = value);
        }
    }
}

/// One static position found in a tumble capture.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct FoundPosition {
    /// `x_up`, `x_down`, `y_up`, `y_down`, `z_up` or `z_down`.
    pub position: String,
    /// Time of its first averaged sample (s from the start of the capture).
    pub start_s: f64,
    /// Samples averaged.
    pub samples: usize,
    /// Mean raw reading of x, y, z (m/s²).
    pub mean_m_s2: [f64; 3],
    /// Standard deviation of x, y, z over the averaged samples (m/s²).
    pub std_m_s2: [f64; 3],
    /// |calibrated mean| − g (m/s²): how well the fitted calibration makes this pose read 1 g.
    pub residual_m_s2: f64,
}

/// A fitted calibration and the evidence for it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct TumbleFit {
    /// Offsets of x, y, z (m/s²).
    pub offset_m_s2: [f64; 3],
    /// Gains of x, y, z (reading per true acceleration, 1 = nominal).
    pub gain: [f64; 3],
    /// The six positions found, in x, y, z and up, down order.
    pub positions: Vec<FoundPosition>,
    /// Largest |residual_m_s2| over the positions (m/s²).
    pub max_residual_m_s2: f64,
    /// Samples in the capture.
    pub samples: usize,
    /// Sample rate used (Hz).
    pub sample_rate_hz: f64,
}

/// Why a capture gave no calibration: the field at fault and what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct FitError {
    /// The field or position at fault (`file`, `positions`, `poses.x_up`, `gain_y`, …).
    pub field: String,
    /// What is wrong, naming what is missing.
    pub detail: String,
}

fn position_name(p: fit::Pose) -> String {
    serde_json::to_value(p)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Finds the six static positions in `record` and fits offset and gain per axis
/// (default stillness criteria and plausibility limits of `analysis::calibration`).
pub fn fit_tumble(record: &Triaxial) -> Result<TumbleFit, FitError> {
    let criteria = StillnessCriteria::default();
    let fs = record.sample_rate.hz();
    let needed_s = 6.0 * criteria.min_duration_s;
    let duration_s = record.len() as f64 / fs;
    if duration_s < needed_s {
        return Err(FitError {
            field: "file".into(),
            detail: format!(
                "the capture is too short: {duration_s:.1} s; six positions held still for ≥ {} s each need ≥ {needed_s} s",
                criteria.min_duration_s
            ),
        });
    }
    let analysis_error = |e: analysis::Error| FitError {
        field: e.field().to_string(),
        detail: e.to_string(),
    };
    let poses = fit::find_static_poses(record, &criteria).map_err(analysis_error)?;
    let missing: Vec<String> = fit::Pose::ALL
        .iter()
        .filter(|p| !poses.iter().any(|m| m.pose == **p))
        .map(|p| position_name(*p))
        .collect();
    if !missing.is_empty() {
        let found: Vec<String> = poses.iter().map(|m| position_name(m.pose)).collect();
        return Err(FitError {
            field: "positions".into(),
            detail: format!(
                "missing position(s) {} (found: {}); hold each position still (std < {} m/s²) for at least {} s",
                missing.join(", "),
                if found.is_empty() {
                    "none".to_string()
                } else {
                    found.join(", ")
                },
                criteria.max_std_m_s2,
                criteria.min_duration_s
            ),
        });
    }
    let limits = CalibrationLimits::default();
    let correction = fit::six_position(&poses, &limits).map_err(analysis_error)?;
    let positions: Vec<FoundPosition> = poses
        .iter()
        .map(|m| {
            let c = correction.correct(m.mean_m_s2);
            let magnitude = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            FoundPosition {
                position: position_name(m.pose),
                start_s: m.start_index as f64 / fs,
                samples: m.samples,
                mean_m_s2: m.mean_m_s2,
                std_m_s2: m.std_m_s2,
                residual_m_s2: magnitude - limits.gravity_m_s2,
            }
        })
        .collect();
    Ok(TumbleFit {
        offset_m_s2: std::array::from_fn(|k| correction.axes[k].offset_m_s2),
        gain: std::array::from_fn(|k| correction.axes[k].gain),
        max_residual_m_s2: positions
            .iter()
            .map(|p| p.residual_m_s2.abs())
            .fold(0.0, f64::max),
        positions,
        samples: record.len(),
        sample_rate_hz: fs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_inverts_the_sensor_model() {
        let c = Calibration {
            offset_m_s2: [0.1, -0.2, 0.3],
            gain: [1.02, 0.98, 1.0],
            date: chrono::NaiveDate::from_ymd_opt(2024, 5, 1).unwrap(),
            method: "six_position".into(),
        };
        let mut block = SampleBlock::default();
        // a_raw = offset + gain · a_true with a_true = (1, 2, 9.80665).
        block.push(0.0, [0.1 + 1.02 * 1.0, -0.2 + 0.98 * 2.0, 0.3 + 9.80665]);
        apply(&mut block, &c);
        assert!((block.x_m_s2[0] - 1.0).abs() < 1e-12);
        assert!((block.y_m_s2[0] - 2.0).abs() < 1e-12);
        assert!((block.z_m_s2[0] - 9.80665).abs() < 1e-12);
    }
}
