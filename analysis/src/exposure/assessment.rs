//! The exposure assessment of one triaxial record: each axis weighted once, the
//! weighted history shared by r.m.s., peak, VDV and MTVV, then the daily values
//! and the warnings a reader of the result must see.

use super::daily::{
    ExposureKind, ExposureStatus, VDV_ACTION_VALUE_M_S1_75, VDV_LIMIT_VALUE_M_S1_75,
    check_exposure_hours, daily_exposure_a8, exposure_points, scaled_vdv, time_to_reach_h,
};
use super::metrics::{self, DEFAULT_INTEGRATION_TIME_S, RunningRms, WeightedMetrics};
use crate::signal::{Triaxial, check_finite};
use crate::units::SampleRate;
use crate::weighting::{Weighting, WeightingFilter};
use crate::{Error, Result};

/// Multiplying factors k for x, y, z, seated person, health (ISO 2631-1:1997 7.2.3, Annex B).
pub const WHOLE_BODY_SEATED_HEALTH_K: [f64; 3] = [1.4, 1.4, 1.0];

/// Crest factor above which the basic r.m.s. method may underestimate (ISO 2631-1:1997 6.2.1).
pub const CREST_FACTOR_LIMIT: f64 = 9.0;
/// MTVV / a_w above which the running r.m.s. must be reported (ISO 2631-1:1997 6.3.3).
pub const MTVV_RATIO_LIMIT: f64 = 1.5;
/// VDV / (a_w T^¼) above which the VDV must be reported (ISO 2631-1:1997 6.3.3).
pub const VDV_RATIO_LIMIT: f64 = 1.75;

/// Sample rate below which hand-arm results are only indicative, Hz: ISO 5349-2
/// expects a rate well above the 1250 Hz band edge, 5 kHz being usual.
pub const HAND_ARM_RECOMMENDED_SAMPLE_RATE_HZ: f64 = 5000.0;
/// Sample rate below which whole-body results are only indicative, Hz (4 × the
/// 100 Hz band edge of Wd and Wk).
pub const WHOLE_BODY_RECOMMENDED_SAMPLE_RATE_HZ: f64 = 400.0;
/// Records shorter than this draw a `short_record` warning, s. ISO 5349-2 asks
/// for at least 1 min of total measurement; ISO 2631-1 5.5 for a duration giving
/// reasonable statistical precision.
pub const MIN_RECORD_S: f64 = 60.0;
/// A `filter_transient` warning is issued when the weighting's settling time
/// exceeds this fraction of the record.
pub const TRANSIENT_FRACTION: f64 = 0.05;
/// A sample counts as clipped when |a| ≥ this fraction of the sensor range.
pub const CLIPPING_FRACTION: f64 = 0.999;

/// Choices of an assessment beyond the record and the exposure time.
#[derive(Debug, Clone, PartialEq)]
pub struct AssessOptions {
    /// Linear or exponential running r.m.s. for MTVV (default linear).
    pub running_rms: RunningRms,
    /// Integration time τ of the running r.m.s., s (default 1 s).
    pub integration_time_s: f64,
    /// Measuring range of the sensor, m/s² (e.g. 16 g for an ADXL345 at ±16 g):
    /// samples at the limit are reported as clipping. `None`: not checked.
    pub range_m_s2: Option<f64>,
    /// Written into `method.software_version` (default: this crate's version).
    pub software_version: String,
}

impl Default for AssessOptions {
    fn default() -> Self {
        Self {
            running_rms: RunningRms::Linear,
            integration_time_s: DEFAULT_INTEGRATION_TIME_S,
            range_m_s2: None,
            software_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

/// Values of one axis, without the k factor.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AxisExposure {
    /// The frequency weighting applied, serialised by its symbol (`Wh`, `Wd`, `Wk`).
    pub weighting: Weighting,
    /// Multiplying factor k used by `daily` (not applied here).
    pub k: f64,
    /// r.m.s. of the unweighted axis (including any static offset, e.g. gravity), m/s².
    pub rms_m_s2: f64,
    /// r.m.s. of the weighted axis (a_hw or a_w), m/s².
    pub weighted_rms_m_s2: f64,
    /// Largest |weighted acceleration|, m/s².
    pub weighted_peak_m_s2: f64,
    /// weighted peak / weighted r.m.s.; `None` when the r.m.s. is zero.
    pub crest_factor: Option<f64>,
    /// VDV of the weighted axis over the record, m/s^1.75.
    pub vdv_m_s1_75: f64,
    /// Maximum running r.m.s. of the weighted axis, m/s²; `None` when the
    /// record is shorter than the (linear) integration time.
    pub mtvv_m_s2: Option<f64>,
}

/// The three axes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AxesExposure {
    /// x axis.
    pub x: AxisExposure,
    /// y axis.
    pub y: AxisExposure,
    /// z axis.
    pub z: AxisExposure,
}

impl AxesExposure {
    /// The axes in x, y, z order.
    pub fn iter(&self) -> impl Iterator<Item = &AxisExposure> {
        [&self.x, &self.y, &self.z].into_iter()
    }
}

/// The day the record stands for, k factors applied.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DailyExposure {
    /// Daily exposure duration T, hours.
    pub exposure_h: f64,
    /// A(8), m/s²: a_hv·√(T/8 h) (hand-arm) or max_i(k_i a_w,i)·√(T/8 h) (whole-body).
    pub a8_m_s2: f64,
    /// HSE exposure points (100 = action value).
    pub points: f64,
    /// Whole-body only: max_i(k_i VDV_i)·(T/t_m)^¼, m/s^1.75.
    pub vdv_m_s1_75: Option<f64>,
    /// A(8) against the action and limit values.
    pub status: ExposureStatus,
    /// Exposure time at which A(8) reaches the action value, h; `None` if never.
    pub time_to_action_value_h: Option<f64>,
    /// Exposure time at which A(8) reaches the limit value, h; `None` if never.
    pub time_to_limit_value_h: Option<f64>,
}

/// Stable codes of assessment warnings (the `code` field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// fs/2 is below the weighting's upper band limit: part of the band is missing.
    SampleRateBelowBand,
    /// fs is below what the standard expects: results are indicative.
    SampleRateIndicative,
    /// The digital weighting is accurate over less than the usable band.
    WeightingAccuracyLimited,
    /// Samples at the sensor's range limit: magnitudes are underestimated.
    Clipping,
    /// Crest factor above 9.
    CrestFactorHigh,
    /// MTVV / a_w above 1.5.
    MtvvRatioHigh,
    /// VDV / (a_w T^¼) above 1.75.
    VdvRatioHigh,
    /// The record is shorter than [`MIN_RECORD_S`].
    ShortRecord,
    /// The record is shorter than the running r.m.s. integration time: no MTVV.
    RecordShorterThanIntegrationTime,
    /// Whole-body daily VDV above the 9.1 m/s^1.75 action value.
    VdvAboveActionValue,
    /// Whole-body daily VDV above the 21 m/s^1.75 limit value.
    VdvAboveLimitValue,
    /// The weighting's switch-on transient covers more than 5 % of the record.
    FilterTransient,
}

/// A warning: a stable code and a sentence for the reader.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Warning {
    /// Machine-readable code.
    pub code: WarningCode,
    /// What it means for this result.
    pub message: String,
}

/// How the figures were obtained, so a report can say it and recompute them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExposureMethod {
    /// The digital implementation of the weighting ([`WeightingFilter::method`]).
    pub weighting_filter: String,
    /// Linear or exponential running r.m.s.
    pub running_rms: RunningRms,
    /// Integration time τ of the running r.m.s., s.
    pub integration_time_s: f64,
    /// Version of the software that computed the result.
    pub software_version: String,
}

/// The exposure document (`vibrolab analyze --json`, `GET /streams/{id}/exposure`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExposureAssessment {
    /// Hand-arm or whole-body.
    pub kind: ExposureKind,
    /// Sampling rate of the record, Hz.
    pub sample_rate_hz: f64,
    /// Duration of the record N/fs, s.
    pub duration_s: f64,
    /// Samples per axis.
    pub samples: usize,
    /// Per-axis values without k.
    pub axes: AxesExposure,
    /// Hand-arm vibration total value √(a_hwx² + a_hwy² + a_hwz²), m/s² (hand-arm only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_hv_m_s2: Option<f64>,
    /// The day, with k applied.
    pub daily: DailyExposure,
    /// Everything that limits how far the figures can be trusted.
    pub warnings: Vec<Warning>,
    /// How they were computed.
    pub method: ExposureMethod,
}

/// Weightings and k factors of x, y, z for `kind`.
///
/// ```text
/// hand-arm:   Wh, Wh, Wh; k = 1, 1, 1              (ISO 5349-1:2001 clause 4, Annex A)
/// whole-body: Wd, Wd, Wk; k = 1.4, 1.4, 1.0        (ISO 2631-1:1997 Table 1, 7.2.3; seated, health)
/// ```
pub fn axis_weightings(kind: ExposureKind) -> [(Weighting, f64); 3] {
    match kind {
        ExposureKind::HandArm => [
            (Weighting::Wh, 1.0),
            (Weighting::Wh, 1.0),
            (Weighting::Wh, 1.0),
        ],
        ExposureKind::WholeBody => [
            (Weighting::Wd, WHOLE_BODY_SEATED_HEALTH_K[0]),
            (Weighting::Wd, WHOLE_BODY_SEATED_HEALTH_K[1]),
            (Weighting::Wk, WHOLE_BODY_SEATED_HEALTH_K[2]),
        ],
    }
}

/// Assesses a triaxial record for a daily exposure of `exposure_hours`.
///
/// ```text
/// per axis i:  a_w,i = r.m.s.(W_i a_i),  peak, CF = peak / a_w,i,
///              VDV_i = (∫ (W_i a_i)⁴ dt)^¼,  MTVV_i = max running r.m.s. (τ)
/// hand-arm:    a_hv = √Σ a_hw,i²,  A(8) = a_hv √(T/8 h),  points = 2 a_hv² T[h]
/// whole-body:  A(8) = max_i(k_i a_w,i) √(T/8 h),  points = 100 (A(8)/0.5)²,
///              VDV_day = max_i(k_i VDV_i) (T/t_m)^¼
/// times:       T_L = 8 h (L / a)²  for L = action, limit value
/// ```
///
/// Each axis is weighted once ([`WeightingFilter::apply`]'s result, produced one
/// overlap-save block at a time) and every statistic is accumulated from each
/// block while it is in cache: the weighted history is never stored whole, so
/// the memory used beyond the record is a few blocks.
/// Filter convention: causal from rest, with the axis mean removed first (every
/// weighting blocks DC, so this only removes the switch-on step of gravity; the
/// switch-on transient of the vibration itself remains, see `filter_transient`).
/// `rms_m_s2` is of the raw axis, mean included.
/// Sources: ISO 5349-1:2001, ISO 5349-2:2001, ISO 2631-1:1997, Directive 2002/44/EC,
/// HSE L140 / L141. Valid for 0 < T ≤ 24 h.
///
/// Warnings (see [`WarningCode`]): sample rate vs the weighting band (hand-arm
/// at ≤ 3200 Hz, the ADXL345's top rate, is indicative), clipping at
/// `options.range_m_s2`, crest factor > 9, and for whole-body MTVV/a_w > 1.5,
/// VDV/(a_w t_m^¼) > 1.75 and the VDV action and limit values; records under 1 min.
///
/// # Errors
/// [`Error::InsufficientData`] (`record`) for an empty record;
/// [`Error::DimensionMismatch`] for axes of different lengths; [`Error::NonFinite`]
/// naming the axis; [`Error::InvalidParameter`] naming `exposure_hours`,
/// `integration_time_s` or `range_m_s2`; weighting-filter construction errors.
pub fn assess(
    record: &Triaxial,
    kind: ExposureKind,
    exposure_hours: f64,
    options: &AssessOptions,
) -> Result<ExposureAssessment> {
    check_exposure_hours("exposure_hours", exposure_hours)?;
    validate_record(record)?;
    if let Some(range) = options.range_m_s2
        && !(range.is_finite() && range > 0.0)
    {
        return Err(Error::invalid(
            "range_m_s2",
            format!("must be a finite positive acceleration, got {range}"),
        ));
    }
    // Validates τ before any filtering work.
    metrics::running_rms(
        &[0.0],
        record.sample_rate,
        options.integration_time_s,
        RunningRms::Exponential,
    )?;

    let fs = record.sample_rate;
    let plan = axis_weightings(kind);
    let mut warnings = Vec::new();
    let mut filters: Vec<(Weighting, WeightingFilter)> = Vec::with_capacity(2);
    for (w, _) in plan {
        if !filters.iter().any(|(have, _)| *have == w) {
            filters.push((w, WeightingFilter::new(w, fs)?));
        }
    }

    let names = ["x", "y", "z"];
    let mut axes = Vec::with_capacity(3);
    for ((axis, name), (weighting, k)) in record.axes().into_iter().zip(names).zip(plan) {
        let (unweighted_sum, unweighted_sum_sq) = metrics::sum_and_sum_of_squares(axis);
        if !(unweighted_sum.is_finite() && unweighted_sum_sq.is_finite()) {
            check_finite(name, axis)?;
        }
        let mean = unweighted_sum / axis.len() as f64;
        let filter = filters
            .iter()
            .find(|(have, _)| *have == weighting)
            .map(|(_, f)| f)
            .ok_or_else(|| {
                Error::invalid("weighting", "internal: no filter built for this axis")
            })?;
        // Weighted block by block; every statistic is taken from each block while
        // it is in cache, and the weighted history is never stored whole.
        let constant = ConstantResponse::new(filter, axis.len());
        let mut scan =
            metrics::WeightedMetricsScan::new(fs, options.integration_time_s, options.running_rms)?;
        filter.apply_in_pieces(axis, |first, piece| {
            constant.subtract(piece, first, mean);
            scan.push(piece);
        });
        let m: WeightedMetrics = scan.finish()?;
        axes.push(AxisExposure {
            weighting,
            k,
            rms_m_s2: (unweighted_sum_sq / axis.len() as f64).sqrt(),
            weighted_rms_m_s2: m.rms_m_s2,
            weighted_peak_m_s2: m.peak_m_s2,
            crest_factor: (m.rms_m_s2 > 0.0).then_some(m.peak_m_s2 / m.rms_m_s2),
            vdv_m_s1_75: m.vdv_m_s1_75,
            mtvv_m_s2: m.mtvv_m_s2,
        });
    }
    let [x, y, z]: [AxisExposure; 3] = axes
        .try_into()
        .map_err(|_| Error::invalid("record", "internal: expected three axes"))?;
    let axes = AxesExposure { x, y, z };
    let duration_s = record.duration_s();

    let (a_hv_m_s2, a_day_m_s2, vdv_day) = match kind {
        ExposureKind::HandArm => {
            let a_hv = axes
                .iter()
                .map(|a| a.weighted_rms_m_s2 * a.weighted_rms_m_s2)
                .sum::<f64>()
                .sqrt();
            (Some(a_hv), a_hv, None)
        }
        ExposureKind::WholeBody => {
            let a_max = axes
                .iter()
                .map(|a| a.k * a.weighted_rms_m_s2)
                .fold(0.0, f64::max);
            let vdv_max = axes.iter().map(|a| a.k * a.vdv_m_s1_75).fold(0.0, f64::max);
            (
                None,
                a_max,
                Some(scaled_vdv(vdv_max, duration_s, exposure_hours)?),
            )
        }
    };
    let a8_m_s2 = daily_exposure_a8(a_day_m_s2, exposure_hours)?;
    let daily = DailyExposure {
        exposure_h: exposure_hours,
        a8_m_s2,
        points: exposure_points(kind, a_day_m_s2, exposure_hours)?,
        vdv_m_s1_75: vdv_day,
        status: ExposureStatus::of_a8(kind, a8_m_s2),
        time_to_action_value_h: time_to_reach_h(a_day_m_s2, kind.action_value_m_s2())?,
        time_to_limit_value_h: time_to_reach_h(a_day_m_s2, kind.limit_value_m_s2())?,
    };

    let first_filter = filters.first().map(|(_, f)| f);
    sample_rate_warnings(kind, fs, &filters, &mut warnings);
    if let Some(range) = options.range_m_s2 {
        clipping_warnings(record, range, &mut warnings);
    }
    ratio_warnings(kind, &axes, duration_s, &mut warnings);
    if let Some(vdv) = vdv_day {
        if vdv > VDV_LIMIT_VALUE_M_S1_75 {
            warnings.push(Warning {
                code: WarningCode::VdvAboveLimitValue,
                message: format!(
                    "daily VDV {vdv:.3} m/s^1.75 exceeds the {VDV_LIMIT_VALUE_M_S1_75} m/s^1.75 limit value (Directive 2002/44/EC art. 3.2)"
                ),
            });
        } else if vdv > VDV_ACTION_VALUE_M_S1_75 {
            warnings.push(Warning {
                code: WarningCode::VdvAboveActionValue,
                message: format!(
                    "daily VDV {vdv:.3} m/s^1.75 exceeds the {VDV_ACTION_VALUE_M_S1_75} m/s^1.75 action value (Directive 2002/44/EC art. 3.2)"
                ),
            });
        }
    }
    if duration_s < options.integration_time_s && options.running_rms == RunningRms::Linear {
        warnings.push(Warning {
            code: WarningCode::RecordShorterThanIntegrationTime,
            message: format!(
                "the record ({duration_s:.3} s) is shorter than the running r.m.s. integration time ({} s): no MTVV",
                options.integration_time_s
            ),
        });
    }
    if let Some((w, settling_s)) = filters
        .iter()
        .map(|(w, f)| (*w, f.settling_time_s()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        && settling_s > TRANSIENT_FRACTION * duration_s
    {
        warnings.push(Warning {
            code: WarningCode::FilterTransient,
            message: format!(
                "the {} filter starts from rest: its switch-on transient lasts {settling_s:.2} s of the \
                 {duration_s:.1} s record and is included in every figure (crest factor and MTVV most)",
                w.name()
            ),
        });
    }
    if duration_s < MIN_RECORD_S {
        warnings.push(Warning {
            code: WarningCode::ShortRecord,
            message: format!(
                "the record lasts {duration_s:.1} s, less than {MIN_RECORD_S} s: the r.m.s. may not represent the task \
                 (ISO 5349-2 asks for at least 1 min in total; ISO 2631-1 5.5 for statistical precision), and the \
                 weighting filter's switch-on transient weighs more"
            ),
        });
    }

    Ok(ExposureAssessment {
        kind,
        sample_rate_hz: fs.hz(),
        duration_s,
        samples: record.len(),
        axes,
        a_hv_m_s2,
        daily,
        warnings,
        method: ExposureMethod {
            weighting_filter: first_filter
                .map(|f| f.method().to_string())
                .unwrap_or_default(),
            running_rms: options.running_rms,
            integration_time_s: options.integration_time_s,
            software_version: options.software_version.clone(),
        },
    })
}

/// |Σh| below which the steady part of the constant's response is treated as zero.
const TAP_SUM_NEGLIGIBLE: f64 = 1e-6;

/// The filter's response to a constant record of length N, used to turn W(x) into
/// W(x − mean) without a second filtering pass.
///
/// ```text
/// W(c·1_{[0,N)})[n] = c · S[n],   S[n] = Σ_{k = max(−M, n−N+1)}^{min(L−1, n)} h[k]
/// ```
///
/// with h[−M … L−1] the filter's taps ([`WeightingFilter::apply`]'s definition).
/// Every weighting blocks DC (Σh ≈ 0), so this changes only the first L and last
/// M samples: the switch-on step of the static component (gravity), which a
/// filter starting from rest would otherwise turn into a transient of several
/// m/s² — inflating the peak, crest factor and MTVV of any axis carrying gravity.
struct ConstantResponse {
    /// prefix[i] = Σ_{j<i} taps[j].
    prefix: Vec<f64>,
    /// M and L.
    anticausal: i64,
    causal: i64,
    len: i64,
}

impl ConstantResponse {
    fn new(filter: &WeightingFilter, len: usize) -> Self {
        let taps = filter.taps();
        let mut prefix = Vec::with_capacity(taps.len() + 1);
        prefix.push(0.0);
        let mut acc = 0.0;
        for t in taps {
            acc += t;
            prefix.push(acc);
        }
        let anticausal = filter.anticausal_taps() as i64;
        Self {
            prefix,
            anticausal,
            causal: taps.len() as i64 - anticausal,
            len: len as i64,
        }
    }

    /// S[n] (see the type's docs).
    fn at(&self, n: i64) -> f64 {
        let m = self.anticausal;
        let (lo, hi) = ((-m).max(n - self.len + 1), (self.causal - 1).min(n));
        if hi < lo {
            0.0
        } else {
            self.prefix[(hi + m + 1) as usize] - self.prefix[(lo + m) as usize]
        }
    }

    /// `piece[i] −= mean · S[first + i]`, for the piece of the weighted record that
    /// starts at sample `first`.
    fn subtract(&self, piece: &mut [f64], first: usize, mean: f64) {
        if mean == 0.0 {
            return;
        }
        let (l, m, len) = (self.causal, self.anticausal, self.len);
        let head_end = (l - 1).clamp(0, len);
        let tail_start = (len - m).clamp(head_end, len);
        let first = first as i64;
        for (n, v) in (first..).zip(piece.iter_mut()) {
            if n >= head_end {
                break;
            }
            *v -= mean * self.at(n);
        }
        // In between the whole response is inside: c·Σh, zero up to the taps' tail
        // truncation (≈ 1e-9 of max |H|); skip the pass when it is that small.
        let total = self.prefix[self.prefix.len() - 1];
        let end = first + piece.len() as i64;
        if total.abs() > TAP_SUM_NEGLIGIBLE {
            let (from, to) = (head_end.max(first), tail_start.min(end));
            if from < to {
                for v in &mut piece[(from - first) as usize..(to - first) as usize] {
                    *v -= mean * total;
                }
            }
        }
        let from = tail_start.max(first);
        if from < end {
            for (n, v) in (from..).zip(&mut piece[(from - first) as usize..]) {
                *v -= mean * self.at(n);
            }
        }
    }
}

fn validate_record(record: &Triaxial) -> Result<()> {
    if record.is_empty() {
        return Err(Error::InsufficientData {
            parameter: "record".into(),
            needed: 1,
            got: 0,
        });
    }
    for (name, axis) in [("y", &record.y), ("z", &record.z)] {
        if axis.len() != record.x.len() {
            return Err(Error::DimensionMismatch {
                parameter: name.into(),
                expected: format!("{} samples (as x)", record.x.len()),
                got: format!("{} samples", axis.len()),
            });
        }
    }
    Ok(())
}

fn sample_rate_warnings(
    kind: ExposureKind,
    fs: SampleRate,
    filters: &[(Weighting, WeightingFilter)],
    warnings: &mut Vec<Warning>,
) {
    let nyquist_hz = fs.nyquist().hz();
    for (w, filter) in filters {
        let (_, upper_hz) = w.band_limits_hz();
        if nyquist_hz < upper_hz {
            warnings.push(Warning {
                code: WarningCode::SampleRateBelowBand,
                message: format!(
                    "fs/2 = {nyquist_hz} Hz is below the {} band limit of {upper_hz:.1} Hz: vibration between them \
                     is not measured and the weighted values may be underestimated",
                    w.name()
                ),
            });
        }
        let usable_hz = upper_hz.min(nyquist_hz);
        let accurate_hz = filter.accurate_up_to_hz();
        // Below the band, the truncation dominates and was reported above.
        if nyquist_hz >= upper_hz && accurate_hz < usable_hz {
            warnings.push(Warning {
                code: WarningCode::WeightingAccuracyLimited,
                message: format!(
                    "the {} filter ({}) follows the standard's response up to {accurate_hz:.1} Hz only, not to {usable_hz:.1} Hz",
                    w.name(),
                    filter.method()
                ),
            });
        }
    }
    let (recommended_hz, clause) = match kind {
        ExposureKind::HandArm => (
            HAND_ARM_RECOMMENDED_SAMPLE_RATE_HZ,
            "ISO 5349-2 expects a sample rate well above the 1250 Hz band edge of Wh (5 kHz is usual); an ADXL345 \
             samples at 3200 Hz at most",
        ),
        ExposureKind::WholeBody => (
            WHOLE_BODY_RECOMMENDED_SAMPLE_RATE_HZ,
            "ISO 2631-1 weightings extend to 100 Hz; at least four samples per period of the band edge are expected",
        ),
    };
    if fs.hz() < recommended_hz {
        warnings.push(Warning {
            code: WarningCode::SampleRateIndicative,
            message: format!(
                "fs = {} Hz is below {recommended_hz} Hz: {} results are indicative. {clause}",
                fs.hz(),
                kind.name()
            ),
        });
    }
}

fn clipping_warnings(record: &Triaxial, range_m_s2: f64, warnings: &mut Vec<Warning>) {
    let threshold = CLIPPING_FRACTION * range_m_s2;
    for (axis, name) in record.axes().into_iter().zip(["x", "y", "z"]) {
        let clipped = axis.iter().filter(|v| v.abs() >= threshold).count();
        if clipped > 0 {
            warnings.push(Warning {
                code: WarningCode::Clipping,
                message: format!(
                    "{clipped} sample(s) on {name} at the sensor range limit ±{range_m_s2} m/s²: the signal was clipped \
                     and peak, r.m.s. and VDV are underestimated"
                ),
            });
        }
    }
}

fn ratio_warnings(
    kind: ExposureKind,
    axes: &AxesExposure,
    duration_s: f64,
    warnings: &mut Vec<Warning>,
) {
    for (axis, name) in axes.iter().zip(["x", "y", "z"]) {
        if axis.weighted_rms_m_s2 <= 0.0 {
            continue;
        }
        if let Some(cf) = axis.crest_factor
            && cf > CREST_FACTOR_LIMIT
        {
            let consequence = match kind {
                ExposureKind::WholeBody => {
                    "the basic r.m.s. method may underestimate (ISO 2631-1 6.2.1): use the VDV and MTVV"
                }
                ExposureKind::HandArm => {
                    "the record contains shocks, which the r.m.s. may not represent"
                }
            };
            warnings.push(Warning {
                code: WarningCode::CrestFactorHigh,
                message: format!(
                    "crest factor on {name} is {cf:.2} > {CREST_FACTOR_LIMIT}: {consequence}"
                ),
            });
        }
        if kind != ExposureKind::WholeBody {
            continue;
        }
        if let Some(mtvv) = axis.mtvv_m_s2 {
            let ratio = mtvv / axis.weighted_rms_m_s2;
            if ratio > MTVV_RATIO_LIMIT {
                warnings.push(Warning {
                    code: WarningCode::MtvvRatioHigh,
                    message: format!(
                        "MTVV / a_w on {name} is {ratio:.2} > {MTVV_RATIO_LIMIT}: occasional shocks, report the MTVV (ISO 2631-1 6.3.3)"
                    ),
                });
            }
        }
        let ratio = axis.vdv_m_s1_75 / (axis.weighted_rms_m_s2 * duration_s.powf(0.25));
        if ratio > VDV_RATIO_LIMIT {
            warnings.push(Warning {
                code: WarningCode::VdvRatioHigh,
                message: format!(
                    "VDV / (a_w T^¼) on {name} is {ratio:.2} > {VDV_RATIO_LIMIT}: occasional shocks, report the VDV (ISO 2631-1 6.3.3)"
                ),
            });
        }
    }
}
