//! The exposure assessment of one triaxial record: each axis weighted once, the
//! weighted history shared by r.m.s., peak, VDV and MTVV, then the daily values
//! and the warnings a reader of the result must see.

use std::sync::Arc;

use super::daily::{
    ExposureKind, ExposureStatus, VDV_ACTION_VALUE_M_S1_75, VDV_LIMIT_VALUE_M_S1_75,
    check_exposure_hours, daily_exposure_a8, exposure_points, scaled_vdv, time_to_reach_h,
};
use super::metrics::{self, DEFAULT_INTEGRATION_TIME_S, RunningRms, WeightedMetrics};
use super::motion_sickness::{MotionSicknessDose, MsdvAccumulator};
use super::shocks::{ShockDetector, ShockOptions, ShockReport};
use crate::replay::{Columns, InMemory, Piece, Replay};
use crate::signal::{Triaxial, check_finite};
use crate::timebase::{
    GridMethod, SegmentCause, SegmentGrid, SegmentPlan, TimeSegment, split_by_segment,
};
use crate::units::SampleRate;
use crate::weighting::{WeightedStream, Weighting, WeightingFilter};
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
/// A `filter_transient` warning is issued when the switch-on transient changes an
/// axis's weighted energy by more than this fraction (a_w by about half of it).
pub const TRANSIENT_ENERGY_SHARE: f64 = 0.02;
/// The transient window of a segment is its settling time, at most this fraction
/// of the segment (the rest is the steady reference).
pub const TRANSIENT_WINDOW_FRACTION_MAX: f64 = 0.5;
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
    /// samples of the given axes at the limit are reported as clipping. `None`:
    /// not checked here (a caller that calibrates first counts clipping on the
    /// raw values with [`count_clipping`] and passes it as `clipping`).
    pub range_m_s2: Option<f64>,
    /// Clipping counted by the caller on the values as received, before calibration.
    pub clipping: Option<ClippingCount>,
    /// Seconds at the start of every segment filtered but left out of the
    /// statistics (the settled-start convention), default 0.
    pub exclude_start_s: f64,
    /// Written into `method.software_version` (default: this crate's version).
    pub software_version: String,
}

impl Default for AssessOptions {
    fn default() -> Self {
        Self {
            running_rms: RunningRms::Linear,
            integration_time_s: DEFAULT_INTEGRATION_TIME_S,
            range_m_s2: None,
            clipping: None,
            exclude_start_s: 0.0,
            software_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

/// Values of one axis, without the k factor.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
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
    /// The weighting's switch-on transient changes the weighted energy by more than 2 %.
    FilterTransient,
    /// The record was split into segments at pauses or clock resets.
    Segmented,
    /// Samples lost from the time grid were filled by interpolation.
    SamplesFilled,
    /// Samples repeating the previous time stamp were dropped.
    DuplicateTimestamps,
    /// The time stamps are coarser than half the sample interval.
    TimestampsQuantised,
    /// Segments shorter than the excluded start were left out.
    SegmentsExcluded,
    /// Lines of the capture were rejected by the parser (counted by reason).
    RejectedLines,
    /// The declared sample rate disagrees with the measured one.
    NominalRateMismatch,
    /// The sensor is on the body: the figures are transmitted vibration, not exposure.
    BodyPlacement,
    /// The stream's placement is outside the known set: whether it measures an
    /// exposure is not known.
    UnknownPlacement,
    /// A recumbent subject: ISO 2631-1 gives no health guidance.
    RecumbentNoHealthGuidance,
    /// One or two axes were not measured: their values are zero, a_hv (or the
    /// dominant axis) is of the axes measured only.
    AxesNotMeasured,
}

/// The warning of a record that did not measure every axis (`measured`: x, y, z),
/// or `None` when it measured all three. Hand-arm: a_hv is the root sum of squares
/// of the measured axes and underestimates the vibration total value (ISO 5349-1:2001
/// 4.2: from one axis, a_hv may be estimated as 1.0 to 1.7 × the dominant axis,
/// [`super::single_axis_total_value`]); whole-body: the dominant axis is among those
/// measured.
pub fn axes_not_measured(kind: ExposureKind, measured: [bool; 3]) -> Option<Warning> {
    let names = |want: bool| -> Vec<&'static str> {
        ["x", "y", "z"]
            .iter()
            .zip(measured)
            .filter(|(_, m)| *m == want)
            .map(|(a, _)| *a)
            .collect()
    };
    let (absent, present) = (names(false), names(true));
    if absent.is_empty() {
        return None;
    }
    let message = match kind {
        ExposureKind::HandArm => format!(
            "axis {} not measured (the record holds {} only): a_hv is the root sum of squares of the measured \
             axes and underestimates the vibration total value; ISO 5349-1:2001 estimates a_hv from one axis \
             as 1.0 to 1.7 times the axis of greatest vibration",
            absent.join(", "),
            present.join(", ")
        ),
        ExposureKind::WholeBody => format!(
            "axis {} not measured (the record holds {} only): the axis of greatest exposure and the daily \
             value are among the measured axes and may be underestimated",
            absent.join(", "),
            present.join(", ")
        ),
    };
    Some(Warning {
        code: WarningCode::AxesNotMeasured,
        message,
    })
}

/// A warning: a stable code and a sentence for the reader.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Warning {
    /// Machine-readable code.
    pub code: WarningCode,
    /// What it means for this result.
    pub message: String,
}

/// How the figures were obtained, so a report can say it and recompute them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ExposureMethod {
    /// The digital implementation of the weighting ([`WeightingFilter::method`]).
    pub weighting_filter: String,
    /// Linear or exponential running r.m.s.
    pub running_rms: RunningRms,
    /// Integration time τ of the running r.m.s., s.
    pub integration_time_s: f64,
    /// The filter start-up convention ([`FILTER_START_CONVENTION`]).
    pub filter_start: String,
    /// Seconds left out at the start of every segment.
    pub exclude_start_s: f64,
    /// How the time base was built ([`TIME_BASE_METHOD`]).
    pub time_base: String,
    /// Version of the software that computed the result.
    pub software_version: String,
}

/// The exposure document (`vibrolab analyze --json`, `GET /streams/{id}/exposure`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ExposureAssessment {
    /// Hand-arm or whole-body.
    pub kind: ExposureKind,
    /// Sampling rate of the record, Hz: the fitted rate of its longest segment.
    pub sample_rate_hz: f64,
    /// Duration Σ N_s/fs_s over the segments, s (gaps not counted).
    pub duration_s: f64,
    /// Samples per axis (the sum over the segments).
    pub samples: usize,
    /// The contiguous segments, in time order (one for a clean record).
    pub segments: Vec<SegmentSummary>,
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
    /// Whole-body: ISO 2631-1's health guidance (Annex B) and comfort (Annex C) for
    /// the person's posture, which the record does not know: filled by
    /// [`super::guidance::whole_body_guidance`] where the posture is known, absent
    /// otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<super::guidance::WholeBodyGuidance>,
    /// A(8) ± U (ISO 5349-2:2001 clause 7) under the laboratory's budget, which the
    /// record does not know: filled by [`ExposureAssessment::with_uncertainty`] where
    /// the study keeps a budget, absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a8_uncertainty: Option<super::uncertainty::ExpandedUncertainty>,
}

impl ExposureAssessment {
    /// The assessment with its A(8) ± U under `budget` (none: unchanged).
    ///
    /// # Errors
    /// As [`super::uncertainty::expanded_uncertainty`] (a stored budget that is not
    /// valid, or an A(8) that is not finite).
    pub fn with_uncertainty(
        mut self,
        budget: Option<&super::uncertainty::UncertaintyBudget>,
    ) -> Result<Self> {
        self.a8_uncertainty = budget
            .map(|b| b.of(super::uncertainty::Measurand::A8, self.daily.a8_m_s2))
            .transpose()?;
        Ok(self)
    }
}

/// One segment of the record as the exposure document lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct SegmentSummary {
    /// Time of its first sample, s (on the record's clock).
    pub start_s: f64,
    /// N/fs of the samples counted, s.
    pub duration_s: f64,
    /// Samples counted.
    pub samples: usize,
    /// Its fitted sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Why it starts.
    pub cause: SegmentCause,
    /// How its samples were put on the grid.
    pub grid: GridMethod,
    /// Samples filled by interpolation.
    pub filled: usize,
    /// Samples dropped as duplicates.
    pub duplicates: usize,
    /// r.m.s. residual of its time stamps about the fitted line, s.
    pub jitter_s: f64,
}

impl SegmentSummary {
    fn of(segment: &TimeSegment, skipped: usize) -> Self {
        let samples = segment.samples - skipped;
        Self {
            start_s: segment.start_s + skipped as f64 / segment.sample_rate_hz,
            duration_s: samples as f64 / segment.sample_rate_hz,
            samples,
            sample_rate_hz: segment.sample_rate_hz,
            cause: segment.cause,
            grid: segment.method,
            filled: segment.filled,
            duplicates: segment.duplicates,
            jitter_s: segment.jitter_s,
        }
    }
}

/// Clipped samples per axis, counted against a sensor range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClippingCount {
    /// The range, m/s².
    pub range_m_s2: f64,
    /// Samples with |a| ≥ [`CLIPPING_FRACTION`] · range, x, y, z.
    pub samples: [usize; 3],
}

/// Counts the samples at a sensor's range limit, |a| ≥ [`CLIPPING_FRACTION`] · range,
/// on the values as the sensor gave them (before any calibration: a ±16 g clip
/// read through a gain of 1.05 is 15.2 g, no longer at the limit).
pub fn count_clipping(axes: [&[f64]; 3], range_m_s2: f64) -> ClippingCount {
    let threshold = CLIPPING_FRACTION * range_m_s2;
    ClippingCount {
        range_m_s2,
        samples: axes.map(|a| a.iter().filter(|v| v.abs() >= threshold).count()),
    }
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
/// Filter convention: causal from rest, with the axis's start level removed first
/// (the mean of the segment's first settling time, [`FILTER_START_CONVENTION`]:
/// every weighting blocks DC, so this only removes the switch-on step of gravity
/// or a sensor offset; the switch-on transient of the vibration itself remains,
/// see `filter_transient`).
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
    validate_record(record)?;
    let plan = SegmentPlan::uniform(record.len(), record.sample_rate.hz());
    assess_segments(&plan, record.axes(), kind, exposure_hours, options)
}

/// Relative rate difference within which one weighting filter serves several
/// segments (its response shifts in frequency by that fraction: < 0.1 % in |W|).
const FILTER_REUSE_REL: f64 = 1e-3;

/// Per-axis sums over the segments of a record.
#[derive(Debug, Default, Clone, Copy)]
struct AxisTotals {
    /// ∫ a² dt of the raw axis (mean included), m²/s³.
    raw_energy: f64,
    /// ∫ a_w² dt, m²/s³.
    energy: f64,
    /// ∫ a_w⁴ dt, m⁴/s⁷.
    fourth: f64,
    peak: f64,
    mtvv: Option<f64>,
    /// Energy of the first settling window above what the rest of its segment
    /// would put there, summed over segments (the switch-on transient's share).
    transient_excess: f64,
}

/// [`assess`] of a record made of segments ([`crate::timebase`]): `axes` are the
/// record's samples as `plan` indexes them (before gridding).
///
/// Each segment is gridded ([`TimeSegment::gridded`]) and weighted on its own,
/// its filters starting from rest at its first sample; then, per axis,
///
/// ```text
/// a_w  = √( Σ_s ∫_s a_w² dt / Σ_s T_s )      energies add over segments
/// VDV  = ( Σ_s ∫_s a_w⁴ dt )^¼               fourth powers add
/// peak = max_s peak_s,  MTVV = max_s MTVV_s   (the running r.m.s. never spans a gap)
/// T    = Σ_s T_s,  samples = Σ_s N_s
/// ```
///
/// `options.exclude_start_s` drops the first seconds of every segment from the
/// statistics (they are still filtered): the settled-start convention.
///
/// # Errors
/// As [`assess`]; [`Error::InsufficientData`] (`record`) when the plan is empty
/// or the exclusion leaves nothing; [`Error::DimensionMismatch`] when an axis is
/// shorter than the plan.
pub fn assess_segments(
    plan: &SegmentPlan,
    axes: [&[f64]; 3],
    kind: ExposureKind,
    exposure_hours: f64,
    options: &AssessOptions,
) -> Result<ExposureAssessment> {
    let n = plan_len(plan);
    for (axis, name) in axes.iter().zip(["x", "y", "z"]) {
        if axis.len() < n {
            return Err(Error::DimensionMismatch {
                parameter: name.into(),
                expected: format!("at least {n} samples"),
                got: format!("{} samples", axis.len()),
            });
        }
    }
    let mut record = InMemory::untimed(axes.map(|a| &a[..n]));
    assess_replay(plan, &mut record, kind, exposure_hours, options)
}

/// [`assess_segments`] of a record read piece by piece ([`crate::replay`]): one
/// pass over `source`, holding per axis the samples of its start level (one
/// settling time), the weighting's current block, the running r.m.s. window and
/// the sums, so memory does not grow with the record's length. `source` must
/// hold the samples `plan` was made from; its times are read only for the
/// repaired segments of a plan made by [`crate::timebase::plan_replay`].
///
/// # Errors
/// As [`assess_segments`]; the source's errors.
pub fn assess_replay(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    exposure_hours: f64,
    options: &AssessOptions,
) -> Result<ExposureAssessment> {
    Ok(assess_and_chart(plan, source, kind, exposure_hours, options, None)?.0)
}

/// [`assess_replay`] and [`running_rms_chart`] of `max_points` from the same pass
/// (the weighting once): the exposure document and its running r.m.s. chart, as
/// the two functions give them apart.
///
/// # Errors
/// As [`assess_replay`] and [`running_rms_chart`].
pub fn assess_replay_with_chart(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    exposure_hours: f64,
    options: &AssessOptions,
    max_points: usize,
) -> Result<(ExposureAssessment, RunningRmsHistory)> {
    if max_points == 0 {
        return Err(Error::invalid("max_points", "must be at least 1"));
    }
    let (assessment, chart) = assess_and_chart(
        plan,
        source,
        kind,
        exposure_hours,
        options,
        Some(max_points),
    )?;
    Ok((assessment, chart.unwrap_or_default()))
}

fn assess_and_chart(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    exposure_hours: f64,
    options: &AssessOptions,
    chart_points: Option<usize>,
) -> Result<(ExposureAssessment, Option<RunningRmsHistory>)> {
    check_exposure_hours("exposure_hours", exposure_hours)?;
    if let Some(range) = options.range_m_s2
        && !(range.is_finite() && range > 0.0)
    {
        return Err(Error::invalid(
            "range_m_s2",
            format!("must be a finite positive acceleration, got {range}"),
        ));
    }
    check_exclude_start(options)?;
    let reference_rate = reference_rate(plan)?;
    let weighting_plan = axis_weightings(kind);
    let (filters, runs) = segment_runs(plan, weighting_plan, options)?;
    let mut chart = chart_points
        .map(|points| ChartBuckets::new(plan, &runs, options, points))
        .transpose()?;
    let mut totals = [AxisTotals::default(); 3];
    let clipping = weigh_segments(
        plan,
        source,
        &runs,
        &filters,
        options,
        &mut totals,
        (chart.as_mut(), &mut [None, None, None]),
    )?;
    let clipping = options.clipping.or(source.clipping()).or(clipping);
    let mut included = Vec::with_capacity(plan.segments.len());
    let mut included_samples = 0usize;
    let mut duration_s = 0.0;
    for (segment, run) in plan.segments.iter().zip(&runs) {
        let Some(run) = run else { continue };
        let counted = segment.samples - run.skip;
        included_samples += counted;
        duration_s += counted as f64 / run.fs.hz();
        included.push(SegmentSummary::of(segment, run.skip));
    }
    if included_samples == 0 {
        return Err(Error::InsufficientData {
            parameter: "record".into(),
            needed: 1,
            got: 0,
        });
    }
    let mut axis_results = Vec::with_capacity(3);
    for (total, (weighting, k)) in totals.iter().zip(weighting_plan) {
        let rms = (total.energy / duration_s).sqrt();
        axis_results.push(AxisExposure {
            weighting,
            k,
            rms_m_s2: (total.raw_energy / duration_s).sqrt(),
            weighted_rms_m_s2: rms,
            weighted_peak_m_s2: total.peak,
            crest_factor: (rms > 0.0).then_some(total.peak / rms),
            vdv_m_s1_75: total.fourth.powf(0.25),
            mtvv_m_s2: total.mtvv,
        });
    }
    let [x, y, z]: [AxisExposure; 3] = axis_results
        .try_into()
        .map_err(|_| Error::invalid("record", "internal: expected three axes"))?;
    let axes_exposure = AxesExposure { x, y, z };
    let mut warnings = Vec::new();

    let (a_hv_m_s2, a_day_m_s2, vdv_day) = match kind {
        ExposureKind::HandArm => {
            let a_hv = axes_exposure
                .iter()
                .map(|a| a.weighted_rms_m_s2 * a.weighted_rms_m_s2)
                .sum::<f64>()
                .sqrt();
            (Some(a_hv), a_hv, None)
        }
        ExposureKind::WholeBody => {
            let a_max = axes_exposure
                .iter()
                .map(|a| a.k * a.weighted_rms_m_s2)
                .fold(0.0, f64::max);
            let vdv_max = axes_exposure
                .iter()
                .map(|a| a.k * a.vdv_m_s1_75)
                .fold(0.0, f64::max);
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
    sample_rate_warnings(kind, reference_rate, &filters, &mut warnings);
    time_base_warnings(plan, &mut warnings);
    if let Some(count) = &clipping {
        clipping_warnings(count, &mut warnings);
    }
    ratio_warnings(kind, &axes_exposure, duration_s, &mut warnings);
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
    if axes_exposure.iter().all(|a| a.mtvv_m_s2.is_none()) {
        warnings.push(Warning {
            code: WarningCode::RecordShorterThanIntegrationTime,
            message: format!(
                "every segment is shorter than the running r.m.s. integration time ({} s): no MTVV",
                options.integration_time_s
            ),
        });
    }
    transient_warnings(&totals, &filters, &mut warnings);
    if options.exclude_start_s > 0.0 && included.len() < plan.segments.len() {
        warnings.push(Warning {
            code: WarningCode::SegmentsExcluded,
            message: format!(
                "{} of {} segments are shorter than the excluded start of {} s and were left out",
                plan.segments.len() - included.len(),
                plan.segments.len(),
                options.exclude_start_s
            ),
        });
    }
    if duration_s < MIN_RECORD_S {
        warnings.push(Warning {
            code: WarningCode::ShortRecord,
            message: format!(
                "the record lasts {duration_s:.1} s, less than {MIN_RECORD_S} s: the r.m.s. may not represent the task \
                 (ISO 5349-2 asks for at least 1 min in total; ISO 2631-1 5.5 for statistical precision)"
            ),
        });
    }

    let assessment = ExposureAssessment {
        kind,
        sample_rate_hz: reference_rate.hz(),
        duration_s,
        samples: included_samples,
        segments: included,
        axes: axes_exposure,
        a_hv_m_s2,
        daily,
        warnings,
        method: ExposureMethod {
            weighting_filter: first_filter
                .map(|f| f.method().to_string())
                .unwrap_or_default(),
            running_rms: options.running_rms,
            integration_time_s: options.integration_time_s,
            filter_start: FILTER_START_CONVENTION.to_string(),
            exclude_start_s: options.exclude_start_s,
            time_base: TIME_BASE_METHOD.to_string(),
            software_version: options.software_version.clone(),
        },
        guidance: None,
        a8_uncertainty: None,
    };
    Ok((assessment, chart.map(|c| c.chart)))
}

fn check_exclude_start(options: &AssessOptions) -> Result<()> {
    if options.exclude_start_s.is_finite() && options.exclude_start_s >= 0.0 {
        return Ok(());
    }
    Err(Error::invalid(
        "exclude_start_s",
        format!(
            "must be a finite number of seconds ≥ 0, got {}",
            options.exclude_start_s
        ),
    ))
}

/// The filters of a record's segments and, per segment, `None` when the exclusion
/// leaves nothing, else its skip and each axis's filter.
type SegmentRuns = (
    Vec<(Weighting, Arc<WeightingFilter>)>,
    Vec<Option<SegmentRun>>,
);

fn segment_runs(
    plan: &SegmentPlan,
    weighting_plan: [(Weighting, f64); 3],
    options: &AssessOptions,
) -> Result<SegmentRuns> {
    // Validates τ before any filtering work.
    metrics::running_rms(
        &[0.0],
        reference_rate(plan)?,
        options.integration_time_s,
        RunningRms::Exponential,
    )?;
    let mut filters: Vec<(Weighting, Arc<WeightingFilter>)> = Vec::with_capacity(2);
    let mut runs = Vec::with_capacity(plan.segments.len());
    for segment in &plan.segments {
        let fs = SampleRate::new(segment.sample_rate_hz)?;
        let skip = (options.exclude_start_s * fs.hz()).ceil() as usize;
        if skip >= segment.samples {
            runs.push(None);
            continue;
        }
        let mut filter_of_axis = [0; 3];
        for (slot, (weighting, _)) in filter_of_axis.iter_mut().zip(&weighting_plan) {
            *slot = filter_index(&mut filters, *weighting, fs)?;
        }
        runs.push(Some(SegmentRun {
            fs,
            skip,
            filter_of_axis,
        }));
    }
    Ok((filters, runs))
}

/// The weighted running r.m.s. of x, y, z over a segmented record read piece by
/// piece, as [`assess_replay`] computes its MTVV (each segment weighted from rest,
/// its start level removed, `options`' method and τ; segments shorter than one
/// linear window give none), reduced for a chart: the values in order (each at the
/// end of its window, `t_s` on the record's clock) cut into at most `max_points`
/// buckets of equal count, each giving its largest value per axis and the time of
/// its last value. The chart's highest point is the document's `mtvv_m_s2`. One
/// pass, holding per axis the assessment's state, one window and the buckets.
///
/// # Errors
/// [`Error::InvalidParameter`] (`max_points`) below 1; as [`assess_replay`].
pub fn running_rms_chart(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    options: &AssessOptions,
    max_points: usize,
) -> Result<RunningRmsHistory> {
    if max_points == 0 {
        return Err(Error::invalid("max_points", "must be at least 1"));
    }
    check_exclude_start(options)?;
    let (filters, runs) = segment_runs(plan, axis_weightings(kind), options)?;
    let mut chart = ChartBuckets::new(plan, &runs, options, max_points)?;
    let mut totals = [AxisTotals::default(); 3];
    weigh_segments(
        plan,
        source,
        &runs,
        &filters,
        options,
        &mut totals,
        (Some(&mut chart), &mut [None, None, None]),
    )?;
    Ok(chart.chart)
}

/// The motion sickness dose MSDV_z (ISO 2631-1:1997 clause 9; see
/// [`super::motion_sickness`]) of a segmented record read piece by piece: z weighted
/// with Wf as [`assess_replay`] weighs an axis (each segment from rest, its start
/// level removed, its first `options.exclude_start_s` left out), the squares of
/// every segment's counted samples summed, at the longest segment's rate. One pass,
/// memory independent of the record's length; x and y are read, not weighed.
///
/// # Errors
/// As [`assess_replay`]; [`Error::InsufficientData`] when no sample is counted.
pub fn motion_sickness_replay(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    options: &AssessOptions,
) -> Result<MotionSicknessDose> {
    check_exclude_start(options)?;
    let accumulator = MsdvAccumulator::new(reference_rate(plan)?);
    let weighting_plan = [(Weighting::Wf, 1.0); 3];
    match weigh_into(
        plan,
        source,
        weighting_plan,
        2,
        WeightedTap::Dose(accumulator),
        options,
    )? {
        (WeightedTap::Dose(accumulator), _) => {
            let mut dose = accumulator.finish()?;
            dose.excluded_start_s = options.exclude_start_s;
            Ok(dose)
        }
        (WeightedTap::Shocks(_), _) => {
            Err(Error::invalid("record", "internal: the dose was not kept"))
        }
    }
}

/// The shock events ([`super::shocks`]) of one axis of a segmented record read piece
/// by piece, in the axis's weighting for `kind` (Wh; Wd for x and y, Wk for z),
/// before any k factor, each segment weighted as [`assess_replay`] weighs it. The
/// detector reads the counted samples of the segments one after another; an event's
/// `start_s` and `peak_at_s` are then put back on the record's clock (its segment's
/// start plus its place in the segment), so a pause or a reset before it does not
/// move it. One pass.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `axis` (0, 1 or 2) or as
/// [`ShockDetector::new`]; as [`assess_replay`].
pub fn shocks_replay(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    axis: usize,
    shock_options: ShockOptions,
    options: &AssessOptions,
) -> Result<ShockReport> {
    if axis > 2 {
        return Err(Error::invalid(
            "axis",
            format!("must be 0, 1 or 2 (x, y, z), got {axis}"),
        ));
    }
    check_exclude_start(options)?;
    let reference = reference_rate(plan)?;
    let detector = ShockDetector::new(reference, shock_options)?;
    let weighting_plan = axis_weightings(kind);
    match weigh_into(
        plan,
        source,
        weighting_plan,
        axis,
        WeightedTap::Shocks(detector),
        options,
    )? {
        (WeightedTap::Shocks(detector), runs) => {
            let mut report = detector.finish()?;
            let clock = CountedClock::of(plan, &runs, reference);
            for event in &mut report.events {
                event.start_s = clock.record_time(event.start_s);
                event.peak_at_s = clock.record_time(event.peak_at_s);
            }
            Ok(report)
        }
        (WeightedTap::Dose(_), _) => Err(Error::invalid(
            "record",
            "internal: the detector was not kept",
        )),
    }
}

/// Where the counted samples of a plan's included segments, read one after another
/// at the reference rate, lie on the record's clock.
struct CountedClock {
    reference: SampleRate,
    /// Per included segment: its first counted sample's number among all counted
    /// samples, and the record time of its counted samples (start, rate).
    segments: Vec<(usize, f64, SampleRate)>,
}

impl CountedClock {
    /// From the runs the pass weighed (`None` for a segment its exclusion leaves out).
    fn of(plan: &SegmentPlan, runs: &[Option<SegmentRun>], reference: SampleRate) -> Self {
        let mut segments = Vec::with_capacity(runs.len());
        let mut counted = 0;
        for (segment, run) in plan.segments.iter().zip(runs) {
            let Some(run) = run else { continue };
            segments.push((
                counted,
                segment.start_s + run.skip as f64 / run.fs.hz(),
                run.fs,
            ));
            counted += segment.samples - run.skip;
        }
        Self {
            reference,
            segments,
        }
    }

    /// The record time of counted time `t_s` (s at the reference rate).
    fn record_time(&self, t_s: f64) -> f64 {
        let n = (t_s * self.reference.hz()).round().max(0.0) as usize;
        let at = self.segments.partition_point(|(first, _, _)| *first <= n);
        match at.checked_sub(1).map(|i| self.segments[i]) {
            Some((first, start_s, fs)) => start_s + (n - first) as f64 / fs.hz(),
            None => t_s,
        }
    }
}

/// The assessment's one pass with `weighting_plan`, the counted weighted samples of
/// `axis` handed to `tap` as well; the tap once every segment has gone through it,
/// with the segments' runs.
fn weigh_into(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    weighting_plan: [(Weighting, f64); 3],
    axis: usize,
    tap: WeightedTap,
    options: &AssessOptions,
) -> Result<(WeightedTap, Vec<Option<SegmentRun>>)> {
    let (filters, runs) = segment_runs(plan, weighting_plan, options)?;
    let mut taps = [None, None, None];
    taps[axis] = Some(tap);
    let mut totals = [AxisTotals::default(); 3];
    weigh_segments(
        plan,
        source,
        &runs,
        &filters,
        options,
        &mut totals,
        (None, &mut taps),
    )?;
    let tap = taps[axis]
        .take()
        .ok_or_else(|| Error::invalid("record", "internal: the tap was not kept"))?;
    Ok((tap, runs))
}

fn reference_rate(plan: &SegmentPlan) -> Result<SampleRate> {
    match plan.longest() {
        Some(longest) => SampleRate::new(longest.sample_rate_hz),
        None => Err(Error::InsufficientData {
            parameter: "record".into(),
            needed: 1,
            got: 0,
        }),
    }
}

/// What else takes an axis's counted weighted samples in the one pass.
enum WeightedTap {
    Shocks(ShockDetector),
    Dose(MsdvAccumulator),
}

impl WeightedTap {
    fn push(&mut self, weighted_m_s2: &[f64]) {
        match self {
            Self::Shocks(detector) => detector.push(weighted_m_s2),
            Self::Dose(accumulator) => accumulator.push(weighted_m_s2),
        }
    }
}

/// The running r.m.s. chart being filled: the values of every segment numbered in
/// order, `per` to a bucket.
struct ChartBuckets {
    per: usize,
    /// Per segment: the number of its first value, and how many it gives.
    values: Vec<(usize, usize)>,
    /// Counted weighted samples to a bucket of the signal's envelope.
    signal_per: usize,
    /// Per segment: the number of its first counted sample, and how many it counts.
    counted: Vec<(usize, usize)>,
    chart: RunningRmsHistory,
}

impl ChartBuckets {
    fn new(
        plan: &SegmentPlan,
        runs: &[Option<SegmentRun>],
        options: &AssessOptions,
        max_points: usize,
    ) -> Result<Self> {
        let mut values = Vec::with_capacity(runs.len());
        let mut counted = Vec::with_capacity(runs.len());
        let (mut total, mut total_counted) = (0, 0);
        for (segment, run) in plan.segments.iter().zip(runs) {
            let (n, c) = match run {
                Some(run) => (
                    metrics::RunningRmsStream::new(
                        run.fs,
                        options.integration_time_s,
                        options.running_rms,
                    )?
                    .values_for(segment.samples - run.skip),
                    segment.samples - run.skip,
                ),
                None => (0, 0),
            };
            values.push((total, n));
            counted.push((total_counted, c));
            total += n;
            total_counted += c;
        }
        let per = total.div_ceil(max_points).max(1);
        let buckets = total.div_ceil(per);
        let signal_per = total_counted.div_ceil(max_points).max(1);
        let signal_buckets = total_counted.div_ceil(signal_per);
        Ok(Self {
            per,
            values,
            signal_per,
            counted,
            chart: RunningRmsHistory {
                t_s: vec![f64::NAN; buckets],
                axes: std::array::from_fn(|_| vec![f64::MIN; buckets]),
                signal: WeightedSignalEnvelope {
                    t_s: vec![f64::NAN; signal_buckets],
                    min: std::array::from_fn(|_| vec![f64::MAX; signal_buckets]),
                    max: std::array::from_fn(|_| vec![f64::MIN; signal_buckets]),
                },
            },
        })
    }

    /// The recorder of one axis of segment `s`, `None` when it gives no value.
    fn axis(
        &self,
        s: usize,
        run: &SegmentRun,
        options: &AssessOptions,
    ) -> Result<Option<AxisChart>> {
        let (first, _) = self.values[s];
        let (first_counted, counted) = self.counted[s];
        if counted == 0 {
            return Ok(None);
        }
        Ok(Some(AxisChart {
            series: metrics::RunningRmsStream::new(
                run.fs,
                options.integration_time_s,
                options.running_rms,
            )?,
            per: self.per,
            next: first,
            first_bucket: first / self.per,
            maxima: Vec::new(),
            signal: SignalBuckets {
                per: self.signal_per,
                next: first_counted,
                first_bucket: first_counted / self.signal_per,
                min: Vec::new(),
                max: Vec::new(),
            },
        }))
    }

    /// Segment `s`'s recorders, one per axis, into the chart.
    fn close(&mut self, plan: &SegmentPlan, s: usize, axes: [Option<AxisChart>; 3]) {
        let segment = &plan.segments[s];
        let (first_counted, counted) = self.counted[s];
        if counted == 0 {
            return;
        }
        let signal = &mut self.chart.signal;
        for (((out, low), high), axis) in self
            .chart
            .axes
            .iter_mut()
            .zip(&mut signal.min)
            .zip(&mut signal.max)
            .zip(axes)
        {
            let Some(axis) = axis else { continue };
            for (i, m) in axis.maxima.into_iter().enumerate() {
                let slot = &mut out[axis.first_bucket + i];
                *slot = slot.max(m);
            }
            let b = axis.signal.first_bucket;
            for (i, (l, h)) in axis.signal.min.into_iter().zip(axis.signal.max).enumerate() {
                low[b + i] = low[b + i].min(l);
                high[b + i] = high[b + i].max(h);
            }
        }
        // Each signal bucket's time is its last counted sample's.
        let skip = segment.samples - counted;
        let per = self.signal_per;
        for bucket in first_counted / per..=(first_counted + counted - 1) / per {
            let last = ((bucket + 1) * per).min(first_counted + counted) - 1;
            signal.t_s[bucket] =
                segment.start_s + (skip + last - first_counted) as f64 / segment.sample_rate_hz;
        }
        let (first, n) = self.values[s];
        if n == 0 {
            return;
        }
        // Each bucket's time is its last value's: the end of that value's window.
        let window_end = segment.samples - n; // sample of the segment's first value
        for bucket in first / self.per..=(first + n - 1) / self.per {
            let last = ((bucket + 1) * self.per).min(first + n) - 1;
            self.chart.t_s[bucket] =
                segment.start_s + (window_end + last - first) as f64 / segment.sample_rate_hz;
        }
    }
}

/// One axis of a segment's running r.m.s., reduced to bucket maxima as it goes.
struct AxisChart {
    series: metrics::RunningRmsStream,
    per: usize,
    /// Number of the next value.
    next: usize,
    first_bucket: usize,
    maxima: Vec<f64>,
    signal: SignalBuckets,
}

impl AxisChart {
    fn push(&mut self, weighted: &[f64]) {
        let Self {
            series,
            per,
            next,
            first_bucket,
            maxima,
            signal,
        } = self;
        series.push(weighted, |v| {
            let b = *next / *per - *first_bucket;
            if b == maxima.len() {
                maxima.push(f64::MIN);
            }
            maxima[b] = maxima[b].max(v);
            *next += 1;
        });
        signal.push(weighted);
    }
}

/// One axis of a segment's weighted signal, reduced to each bucket's least and
/// greatest value as it goes.
struct SignalBuckets {
    per: usize,
    /// Number of the next counted sample.
    next: usize,
    first_bucket: usize,
    min: Vec<f64>,
    max: Vec<f64>,
}

impl SignalBuckets {
    fn push(&mut self, mut weighted: &[f64]) {
        while !weighted.is_empty() {
            let b = self.next / self.per - self.first_bucket;
            if b == self.min.len() {
                self.min.push(f64::MAX);
                self.max.push(f64::MIN);
            }
            let room = self.per - self.next % self.per;
            let (here, rest) = weighted.split_at(room.min(weighted.len()));
            let (low, high) = here.iter().fold((self.min[b], self.max[b]), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
            (self.min[b], self.max[b]) = (low, high);
            self.next += here.len();
            weighted = rest;
        }
    }
}

/// The running r.m.s. of x, y, z with the time at the end of each window, and the
/// weighted signal it is the running r.m.s. of.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunningRmsHistory {
    /// Times, s.
    pub t_s: Vec<f64>,
    /// x, y, z running r.m.s., m/s².
    pub axes: [Vec<f64>; 3],
    /// The weighted signal's envelope.
    pub signal: WeightedSignalEnvelope,
}

/// The counted weighted signal of x, y, z (each segment's samples past its
/// `exclude_start_s`) cut into buckets of equal count: each bucket's least and
/// greatest value per axis and the time of its last sample. Its largest magnitude
/// is the document's `weighted_peak_m_s2`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WeightedSignalEnvelope {
    /// Times, s, on the record's clock.
    pub t_s: Vec<f64>,
    /// x, y, z least weighted value of each bucket, m/s².
    pub min: [Vec<f64>; 3],
    /// x, y, z greatest weighted value of each bucket, m/s².
    pub max: [Vec<f64>; 3],
}

/// The filter start-up convention, as stated in `method.filter_start`.
pub const FILTER_START_CONVENTION: &str = "causal from rest at the first sample of every segment, as a meter \
     switched on there (the mean of its first settling time, the level it switches on at, is removed \
     first, so gravity and sensor offsets cause no switch-on step); \
     the first exclude_start_s of each segment are filtered but not counted";

/// The time-base method, as stated in `method.time_base`.
pub const TIME_BASE_METHOD: &str = "split at pauses (interval > 5 × the median interval) and clock resets; \
     per segment the rate is the least-squares slope of time against grid index; samples at the grid index \
     nearest their stamp (lost samples linearly interpolated, duplicates dropped) or, when the stamps are \
     coarser than half the interval, taken as consecutive";

/// One included segment of an assessment: its rate, the samples its exclusion
/// skips and the filter of each axis (indices into the assessment's filters).
struct SegmentRun {
    fs: SampleRate,
    skip: usize,
    filter_of_axis: [usize; 3],
}

fn check_piece(piece: &Piece<'_>) -> Result<()> {
    let n = piece.axes[0].len();
    if piece.axes.iter().any(|a| a.len() != n) || (!piece.t_s.is_empty() && piece.t_s.len() != n) {
        return Err(Error::Source {
            reason: "a piece of the record has columns of different lengths".into(),
        });
    }
    Ok(())
}

/// One axis of a segment being weighted: its first samples until they give the
/// start level ([`start_level_window`]), then the weighting's stream, the removal
/// of the level's response, and the statistics of what it gives.
struct AxisRun<'f> {
    name: &'static str,
    filter: &'f WeightingFilter,
    samples: usize,
    /// Grid samples pushed so far.
    position: usize,
    /// The first samples, held until there are `level_window` of them.
    head: Vec<f64>,
    level_window: usize,
    weighting: Option<LevelledWeighting<'f>>,
    skip: usize,
    head_end: usize,
    /// Σ a² of the raw axis from the skip on.
    raw_counted_sum_of_squares: f64,
    head_energy: f64,
    scan: metrics::WeightedMetricsScan,
    /// The running r.m.s. chart's recorder, when one is drawn.
    chart: Option<AxisChart>,
    /// What else takes the counted weighted samples (shocks, a motion sickness dose).
    tap: Option<WeightedTap>,
    /// False for an axis a tapped pass does not need: its samples are counted, not
    /// weighed (no filter memory, no work), and it adds nothing to the totals.
    weighed: bool,
}

/// The weighting of an axis once its start level is known.
struct LevelledWeighting<'f> {
    stream: WeightedStream<'f>,
    constant: ConstantResponse,
    level: f64,
}

impl<'f> AxisRun<'f> {
    fn new(
        name: &'static str,
        filter: &'f WeightingFilter,
        samples: usize,
        run: &SegmentRun,
        head_end: usize,
        scan: metrics::WeightedMetricsScan,
        (chart, tap): (Option<AxisChart>, Option<WeightedTap>),
    ) -> Self {
        Self {
            name,
            filter,
            samples,
            position: 0,
            head: Vec::new(),
            level_window: start_level_window(filter, samples),
            weighting: None,
            skip: run.skip,
            head_end,
            raw_counted_sum_of_squares: 0.0,
            head_energy: 0.0,
            scan,
            chart,
            tap,
            weighed: true,
        }
    }

    /// The next grid samples of the axis.
    fn push(&mut self, values: &[f64]) -> Result<()> {
        if !self.weighed {
            self.position += values.len();
            return Ok(());
        }
        let (sum, sum_sq) = metrics::sum_and_sum_of_squares(values);
        if !(sum.is_finite() && sum_sq.is_finite()) {
            check_finite(self.name, values).map_err(|e| match e {
                Error::NonFinite { parameter, index } => Error::NonFinite {
                    parameter,
                    index: self.position + index,
                },
                other => other,
            })?;
        }
        let from = self.skip.saturating_sub(self.position).min(values.len());
        self.raw_counted_sum_of_squares += if from == 0 {
            sum_sq
        } else {
            metrics::sum_of_squares(&values[from..])
        };
        self.position += values.len();
        if self.weighting.is_some() {
            self.weigh(values);
            return Ok(());
        }
        let wanted = self.level_window - self.head.len();
        let (head, rest) = values.split_at(wanted.min(values.len()));
        self.head.extend_from_slice(head);
        if self.head.len() == self.level_window {
            self.start();
            self.weigh(rest);
        }
        Ok(())
    }

    /// The start level from the held samples; the weighting starts on them.
    fn start(&mut self) {
        let level = self.head.iter().sum::<f64>() / self.head.len() as f64;
        self.weighting = Some(LevelledWeighting {
            stream: self.filter.stream(self.samples),
            constant: ConstantResponse::new(self.filter, self.samples),
            level,
        });
        let head = std::mem::take(&mut self.head);
        self.weigh(&head);
    }

    fn weigh(&mut self, values: &[f64]) {
        let Some(LevelledWeighting {
            stream,
            constant,
            level,
        }) = &mut self.weighting
        else {
            return;
        };
        let (skip, head_end) = (self.skip, self.head_end);
        let (head_energy, scan) = (&mut self.head_energy, &mut self.scan);
        let (chart, tap) = (&mut self.chart, &mut self.tap);
        stream.push(values, &mut |first, piece| {
            take_weighted(
                constant,
                *level,
                (skip, head_end),
                head_energy,
                (scan, chart.as_mut(), tap.as_mut()),
                first,
                piece,
            );
        });
    }

    /// The statistics once every sample was pushed: the scan, the energy of the
    /// transient window, Σ a² of the raw axis from the skip on and the chart's
    /// recorder.
    #[allow(clippy::type_complexity)]
    fn finish(
        mut self,
    ) -> (
        metrics::WeightedMetricsScan,
        f64,
        f64,
        Option<AxisChart>,
        Option<WeightedTap>,
    ) {
        if self.weighting.is_none() && !self.head.is_empty() {
            self.start();
        }
        if let Some(LevelledWeighting {
            stream,
            constant,
            level,
        }) = self.weighting
        {
            let (skip, head_end) = (self.skip, self.head_end);
            let (head_energy, scan) = (&mut self.head_energy, &mut self.scan);
            let (chart, tap) = (&mut self.chart, &mut self.tap);
            stream.finish(&mut |first, piece| {
                take_weighted(
                    &constant,
                    level,
                    (skip, head_end),
                    head_energy,
                    (scan, chart.as_mut(), tap.as_mut()),
                    first,
                    piece,
                );
            });
        }
        (
            self.scan,
            self.head_energy,
            self.raw_counted_sum_of_squares,
            self.chart,
            self.tap,
        )
    }
}

/// Samples whose mean is the start level an axis's weighting removes: the
/// filter's settling time (its causal impulse response, ≈ 1.2 s for Wh, ≈ 11 s
/// for Wd and Wk, ≈ 59 s for Wf), at most the segment. It is the level the
/// weighting would step from when switched on at the segment's first sample
/// (gravity, a sensor offset), so the step is removed, not the vibration; and it
/// is known once those samples are read, so a segment is weighted in one pass.
fn start_level_window(filter: &WeightingFilter, samples: usize) -> usize {
    // In samples of the filter itself (its causal taps), so that a filter shared
    // by segments of slightly different fitted rates gives each the same window.
    let settling = filter.taps().len() - filter.anticausal_taps();
    settling.clamp(1, samples.max(1))
}

/// A piece of a weighted segment, from its sample `first`: the mean's response
/// removed, then what lies past the skip counted (its share before `head_end` is
/// the transient window's energy) and drawn on the chart when there is one.
fn take_weighted(
    constant: &ConstantResponse,
    mean: f64,
    (skip, head_end): (usize, usize),
    head_energy: &mut f64,
    (scan, chart, tap): (
        &mut metrics::WeightedMetricsScan,
        Option<&mut AxisChart>,
        Option<&mut WeightedTap>,
    ),
    first: usize,
    piece: &mut [f64],
) {
    constant.subtract(piece, first, mean);
    let end = first + piece.len();
    if end <= skip {
        return;
    }
    let from = skip.saturating_sub(first);
    let counted_piece = &piece[from..];
    let counted_first = first + from;
    if counted_first < head_end {
        let n = (head_end - counted_first).min(counted_piece.len());
        *head_energy += metrics::sum_of_squares(&counted_piece[..n]);
    }
    scan.push(counted_piece);
    if let Some(chart) = chart {
        chart.push(counted_piece);
    }
    if let Some(tap) = tap {
        tap.push(counted_piece);
    }
}

/// The one pass of [`assess_replay`]: every included segment weighted axis by axis
/// from rest, its statistics added to `totals`; the clipping on the values as
/// given, when `options` names a range.
fn weigh_segments(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    runs: &[Option<SegmentRun>],
    filters: &[(Weighting, Arc<WeightingFilter>)],
    options: &AssessOptions,
    totals: &mut [AxisTotals; 3],
    (mut chart, taps): (Option<&mut ChartBuckets>, &mut [Option<WeightedTap>; 3]),
) -> Result<Option<ClippingCount>> {
    let threshold = options.range_m_s2.map(|r| CLIPPING_FRACTION * r);
    let mut clipped = [0usize; 3];
    let total_len = plan_len(plan);
    let tapped_only = taps.iter().any(Option::is_some);
    let mut first = 0;
    let mut cursor = 0;
    let mut buffers: [Vec<f64>; 3] = Default::default();
    let mut active: Option<(usize, SegmentGrid<'_>, Vec<AxisRun<'_>>)> = None;
    // Small pieces (a stored chunk) gathered until there are enough to weigh in parallel.
    let mut pending: [Vec<f64>; 3] = Default::default();
    let close = |s: usize,
                 axes: Vec<AxisRun<'_>>,
                 totals: &mut [AxisTotals; 3],
                 chart: Option<&mut ChartBuckets>,
                 taps: &mut [Option<WeightedTap>; 3]|
     -> Result<()> {
        let (segment, run) = (
            &plan.segments[s],
            runs[s].as_ref().expect("only included segments run"),
        );
        let counted = segment.samples - run.skip;
        let period = run.fs.period_s();
        let mut charts: [Option<AxisChart>; 3] = [None, None, None];
        for (((axis, total), axis_chart), tap) in axes
            .into_iter()
            .zip(totals.iter_mut())
            .zip(&mut charts)
            .zip(taps.iter_mut())
        {
            let head_n = axis.head_end - run.skip;
            let weighed = axis.weighed;
            let (scan, head_energy, raw_counted, recorded, kept_tap) = axis.finish();
            *axis_chart = recorded;
            *tap = kept_tap;
            if !weighed {
                continue;
            }
            let m: WeightedMetrics = scan.finish()?;
            total.raw_energy += raw_counted * period;
            total.energy += m.sum_of_squares * period;
            total.fourth += m.sum_of_fourth_powers * period;
            total.peak = total.peak.max(m.peak_m_s2);
            total.mtvv = match (total.mtvv, m.mtvv_m_s2) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            let rest_n = counted - head_n;
            if head_n > 0 && rest_n > 0 {
                let rest_power = (m.sum_of_squares - head_energy) / rest_n as f64;
                total.transient_excess += (head_energy - rest_power * head_n as f64) * period;
            }
        }
        if let Some(chart) = chart {
            chart.close(plan, s, charts);
        }
        Ok(())
    };
    source.replay(Columns::All, &mut |piece| {
        check_piece(&piece)?;
        if let Some(threshold) = threshold {
            let inside = total_len.saturating_sub(first).min(piece.len());
            for (count, axis) in clipped.iter_mut().zip(piece.axes) {
                *count += axis[..inside]
                    .iter()
                    .filter(|v| v.abs() >= threshold)
                    .count();
            }
        }
        split_by_segment(plan, &mut cursor, first, piece, |s, _, part| {
            let Some(run) = &runs[s] else {
                return Ok(());
            };
            let segment = &plan.segments[s];
            if active.as_ref().is_none_or(|(a, _, _)| *a != s) {
                if let Some((previous, _, mut axes)) = active.take() {
                    flush(&mut axes, &mut pending)?;
                    close(previous, axes, totals, chart.as_deref_mut(), taps)?;
                }
                let counted = segment.samples - run.skip;
                let head =
                    ((TRANSIENT_WINDOW_FRACTION_MAX * counted as f64) as usize).min(usize::MAX / 2);
                let mut axes = Vec::with_capacity(3);
                for ((filter_index, name), tap) in run
                    .filter_of_axis
                    .iter()
                    .zip(["x", "y", "z"])
                    .zip(taps.iter_mut())
                {
                    let filter = &filters[*filter_index].1;
                    let settling = (filter.settling_time_s() * run.fs.hz()).ceil() as usize;
                    let scan = metrics::WeightedMetricsScan::new(
                        run.fs,
                        options.integration_time_s,
                        options.running_rms,
                    )?;
                    let recorder = match &chart {
                        Some(chart) => chart.axis(s, run, options)?,
                        None => None,
                    };
                    // A pass that taps axes weighs those only.
                    let weighed = !tapped_only || tap.is_some();
                    let mut axis = AxisRun::new(
                        name,
                        filter,
                        segment.samples,
                        run,
                        run.skip + settling.min(head),
                        scan,
                        (recorder, tap.take()),
                    );
                    axis.weighed = weighed;
                    axes.push(axis);
                }
                active = Some((s, SegmentGrid::new(segment), axes));
            }
            let (_, grid, axes) = active.as_mut().expect("set above");
            let values = grid.on_grid(part, &mut buffers)?;
            if values[0].len() >= PARALLEL_BATCH && pending[0].is_empty() {
                push_axes(axes, values)?;
            } else {
                for (p, v) in pending.iter_mut().zip(values) {
                    p.extend_from_slice(v);
                }
                if pending[0].len() >= PARALLEL_BATCH {
                    flush(axes, &mut pending)?;
                }
            }
            Ok(())
        })?;
        first += piece.len();
        Ok(())
    })?;
    if let Some((s, _, mut axes)) = active.take() {
        flush(&mut axes, &mut pending)?;
        close(s, axes, totals, chart, taps)?;
    }
    if first < total_len {
        return Err(Error::DimensionMismatch {
            parameter: "record".into(),
            expected: format!("{total_len} samples, as planned"),
            got: format!("{first} samples"),
        });
    }
    Ok(threshold.map(|_| ClippingCount {
        range_m_s2: options.range_m_s2.unwrap_or_default(),
        samples: clipped,
    }))
}

/// Samples per axis weighted at once, the three axes on threads of their own.
/// The weighting's blocks do not depend on how its input is cut, so neither do
/// the results.
const PARALLEL_BATCH: usize = 1 << 16;

/// The next samples of each axis, weighted side by side when there are enough.
fn push_axes(axes: &mut [AxisRun<'_>], values: [&[f64]; 3]) -> Result<()> {
    let parallel = values[0].len() >= PARALLEL_BATCH
        && std::thread::available_parallelism().is_ok_and(|n| n.get() > 1);
    if parallel {
        std::thread::scope(|scope| {
            let handles: Vec<_> = axes
                .iter_mut()
                .zip(values)
                .map(|(axis, v)| scope.spawn(move || axis.push(v)))
                .collect();
            handles.into_iter().try_for_each(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(Error::invalid(
                        "record",
                        "internal: a weighting thread panicked",
                    ))
                })
            })
        })
    } else {
        axes.iter_mut()
            .zip(values)
            .try_for_each(|(axis, v)| axis.push(v))
    }
}

/// Weighs what `pending` gathered, and empties it.
fn flush(axes: &mut [AxisRun<'_>], pending: &mut [Vec<f64>; 3]) -> Result<()> {
    if pending[0].is_empty() {
        return Ok(());
    }
    let [x, y, z] = &*pending;
    push_axes(axes, [x, y, z])?;
    for p in pending.iter_mut() {
        p.clear();
    }
    Ok(())
}

/// [`filter_for`], as an index into `filters`.
fn filter_index(
    filters: &mut Vec<(Weighting, Arc<WeightingFilter>)>,
    weighting: Weighting,
    fs: SampleRate,
) -> Result<usize> {
    let found = filters.iter().position(|(w, f)| {
        *w == weighting && (f.sample_rate().hz() / fs.hz() - 1.0).abs() <= FILTER_REUSE_REL
    });
    match found {
        Some(i) => Ok(i),
        None => {
            filters.push((weighting, WeightingFilter::shared(weighting, fs)?));
            Ok(filters.len() - 1)
        }
    }
}

/// The filter of `weighting` for `fs`: one built before at a rate within
/// [`FILTER_REUSE_REL`], else a new one (the whole-record reference of the tests).
#[cfg(test)]
fn filter_for(
    filters: &mut Vec<(Weighting, Arc<WeightingFilter>)>,
    weighting: Weighting,
    fs: SampleRate,
) -> Result<&WeightingFilter> {
    let found = filters.iter().position(|(w, f)| {
        *w == weighting && (f.sample_rate().hz() / fs.hz() - 1.0).abs() <= FILTER_REUSE_REL
    });
    let index = match found {
        Some(i) => i,
        None => {
            filters.push((weighting, WeightingFilter::shared(weighting, fs)?));
            filters.len() - 1
        }
    };
    Ok(&filters[index].1)
}

/// The energy share of the switch-on transient, per axis: fires when the first
/// settling window of the segments (Σ|h| tail ≥ 1e-9, at most
/// [`TRANSIENT_WINDOW_FRACTION_MAX`] of each segment) holds more or less energy
/// than the rest of the segment would put there by more than
/// [`TRANSIENT_ENERGY_SHARE`] of the axis's total — that is, when the start-up
/// changes a_w by more than about half that.
fn transient_warnings(
    totals: &[AxisTotals; 3],
    filters: &[(Weighting, Arc<WeightingFilter>)],
    warnings: &mut Vec<Warning>,
) {
    let settling = filters
        .iter()
        .map(|(w, f)| (*w, f.settling_time_s()))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    for (total, name) in totals.iter().zip(["x", "y", "z"]) {
        if total.energy <= 0.0 {
            continue;
        }
        let share = total.transient_excess / total.energy;
        if share.abs() > TRANSIENT_ENERGY_SHARE {
            let (w, s) = settling.unwrap_or((Weighting::Wh, 0.0));
            warnings.push(Warning {
                code: WarningCode::FilterTransient,
                message: format!(
                    "on {name}, the first {s:.2} s of each segment (the {} filter settling from rest) hold {:+.1} % \
                     of the weighted energy beyond what the rest of the record puts there: a_w is affected by about \
                     {:+.1} %; set exclude_start_s to leave the start out, or check whether the vibration itself \
                     starts differently",
                    w.name(),
                    100.0 * share,
                    100.0 * ((1.0 + share).max(0.0).sqrt() - 1.0)
                ),
            });
        }
    }
}

/// What the time base did to the record: segments, lost and repeated samples,
/// coarse stamps.
fn time_base_warnings(plan: &SegmentPlan, warnings: &mut Vec<Warning>) {
    let segments = &plan.segments;
    if segments.len() > 1 {
        let pauses: Vec<String> = segments
            .iter()
            .filter(|s| s.cause == SegmentCause::Pause)
            .map(|s| format!("{:.3} s at {:.3} s", s.gap_s.unwrap_or(0.0), s.start_s))
            .collect();
        let resets = segments
            .iter()
            .filter(|s| s.cause == SegmentCause::ClockReset)
            .count();
        warnings.push(Warning {
            code: WarningCode::Segmented,
            message: format!(
                "the record is {} segments ({} pause(s){}{}, {resets} clock reset(s)): each is weighted on its own from \
                 rest, energies and fourth powers are summed, MTVV and peak are the maxima, and the gaps are not counted \
                 in the duration",
                segments.len(),
                pauses.len(),
                if pauses.is_empty() { "" } else { ": " },
                pauses.join(", ")
            ),
        });
    }
    let filled: usize = segments.iter().map(|s| s.filled).sum();
    if filled > 0 {
        warnings.push(Warning {
            code: WarningCode::SamplesFilled,
            message: format!(
                "{filled} sample(s) missing from the time grid (lost lines) were filled by linear interpolation"
            ),
        });
    }
    let duplicates: usize = segments.iter().map(|s| s.duplicates).sum();
    if duplicates > 0 {
        warnings.push(Warning {
            code: WarningCode::DuplicateTimestamps,
            message: format!(
                "{duplicates} sample(s) carried the time stamp of the sample before them and were dropped"
            ),
        });
    }
    for s in segments
        .iter()
        .filter(|s| s.method == GridMethod::Consecutive && s.stamp_resolution_s > 0.0)
        .take(1)
    {
        warnings.push(Warning {
            code: WarningCode::TimestampsQuantised,
            message: format!(
                "the time stamps step by {:.6} s, coarser than half the {:.6} s sample interval (too few printed \
                 digits, a slow clock or batched arrival times): samples are taken as consecutive and the rate is the \
                 least-squares fit, {:.4} Hz",
                s.stamp_resolution_s,
                1.0 / s.sample_rate_hz,
                s.sample_rate_hz
            ),
        });
    }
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

fn plan_len(plan: &SegmentPlan) -> usize {
    plan.segments.last().map_or(0, |s| s.end_index)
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
    filters: &[(Weighting, Arc<WeightingFilter>)],
    warnings: &mut Vec<Warning>,
) {
    let nyquist_hz = fs.nyquist().hz();
    for (w, filter) in filters {
        let (_, upper_hz) = w.band_limits_hz();
        if nyquist_hz < upper_hz {
            warnings.push(Warning {
                code: WarningCode::SampleRateBelowBand,
                message: format!(
                    "fs/2 = {nyquist_hz:.1} Hz is below the {} band limit of {upper_hz:.1} Hz: vibration between them \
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
                "fs = {:.1} Hz is below {recommended_hz} Hz: {} results are indicative. {clause}",
                fs.hz(),
                kind.name()
            ),
        });
    }
}

fn clipping_warnings(count: &ClippingCount, warnings: &mut Vec<Warning>) {
    for (clipped, name) in count.samples.iter().zip(["x", "y", "z"]) {
        if *clipped > 0 {
            warnings.push(Warning {
                code: WarningCode::Clipping,
                message: format!(
                    "{clipped} sample(s) on {name} at the sensor range limit ±{} m/s²: the signal was clipped \
                     and peak, r.m.s. and VDV are underestimated",
                    count.range_m_s2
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timebase::plan_segments;

    /// The running r.m.s. of each axis of a whole record in memory, every segment
    /// gridded and weighted whole: what the chart reduces.
    fn whole_record_history(
        plan: &SegmentPlan,
        axes: [&[f64]; 3],
        kind: ExposureKind,
        options: &AssessOptions,
    ) -> Result<RunningRmsHistory> {
        let mut history = RunningRmsHistory::default();
        let mut filters: Vec<(Weighting, Arc<WeightingFilter>)> = Vec::with_capacity(2);
        for segment in &plan.segments {
            let fs = SampleRate::new(segment.sample_rate_hz)?;
            let mut series: Vec<Vec<f64>> = Vec::with_capacity(3);
            let mut counted: [Vec<f64>; 3] = Default::default();
            let mut counted_t: Vec<f64> = Vec::new();
            for (values, (weighting, _)) in axes.into_iter().zip(axis_weightings(kind)) {
                let axis = segment.gridded(values)?;
                let filter = filter_for(&mut filters, weighting, fs)?;
                let level_n = start_level_window(filter, axis.len());
                let mean = axis[..level_n].iter().sum::<f64>() / level_n as f64;
                let constant = ConstantResponse::new(filter, axis.len());
                let mut weighted = Vec::with_capacity(axis.len());
                filter.apply_in_pieces(&axis, |first, piece| {
                    constant.subtract(piece, first, mean);
                    weighted.extend_from_slice(piece);
                });
                let skip = (options.exclude_start_s * fs.hz()).ceil() as usize;
                if skip >= weighted.len() {
                    break;
                }
                counted[series.len()] = weighted[skip..].to_vec();
                counted_t = (skip..weighted.len())
                    .map(|i| segment.start_s + i as f64 / segment.sample_rate_hz)
                    .collect();
                match metrics::running_rms(
                    &weighted[skip..],
                    fs,
                    options.integration_time_s,
                    options.running_rms,
                ) {
                    Ok(r) => series.push(r),
                    Err(Error::InsufficientData { .. }) => series.push(Vec::new()),
                    Err(e) => return Err(e),
                }
            }
            if counted[2].is_empty() {
                continue;
            }
            // The signal, as weighted and counted (kept in `min`; `max` is the same).
            history.signal.t_s.extend(counted_t);
            for (out, c) in history.signal.min.iter_mut().zip(counted) {
                out.extend(c);
            }
            if series[0].is_empty() {
                continue;
            }
            let n = series[0].len();
            let offset = segment.samples - n; // the first window ends at this sample
            history.t_s.extend(
                (0..n).map(|i| segment.start_s + (offset + i) as f64 / segment.sample_rate_hz),
            );
            for (out, s) in history.axes.iter_mut().zip(series) {
                out.extend(s);
            }
        }
        Ok(history)
    }

    /// Bucket maxima of a whole history, `per` = ⌈n / max⌉ values to a bucket; the
    /// signal's bucket minima and maxima likewise.
    fn bucket_max(h: &RunningRmsHistory, max: usize) -> RunningRmsHistory {
        let n = h.t_s.len();
        let per = n.div_ceil(max).max(1);
        let mut out = RunningRmsHistory::default();
        for start in (0..n).step_by(per) {
            let end = (start + per).min(n);
            out.t_s.push(h.t_s[end - 1]);
            for (o, a) in out.axes.iter_mut().zip(&h.axes) {
                o.push(a[start..end].iter().copied().fold(f64::MIN, f64::max));
            }
        }
        let n = h.signal.t_s.len();
        let per = n.div_ceil(max).max(1);
        for start in (0..n).step_by(per) {
            let end = (start + per).min(n);
            out.signal.t_s.push(h.signal.t_s[end - 1]);
            for ((low, high), a) in out
                .signal
                .min
                .iter_mut()
                .zip(&mut out.signal.max)
                .zip(&h.signal.min)
            {
                low.push(a[start..end].iter().copied().fold(f64::MAX, f64::min));
                high.push(a[start..end].iter().copied().fold(f64::MIN, f64::max));
            }
        }
        out
    }

    /// 70 s at 500 Hz on three axes with gravity on z: a 20 s burst, a 4 s
    /// stall, then 40 s of a weaker tone with a shock.
    fn paused_record() -> (Vec<f64>, [Vec<f64>; 3]) {
        let (mut t, mut axes) = (Vec::new(), <[Vec<f64>; 3]>::default());
        for i in 0..33_000 {
            let mut time = i as f64 / 500.0;
            if i >= 13_000 {
                time += 4.0;
            }
            let level = if i < 13_000 { 3.0 } else { 1.0 };
            let shock = if i == 20_000 { 40.0 } else { 0.0 };
            t.push(time);
            axes[0].push(level * (std::f64::consts::TAU * 12.5 * time).sin() + shock);
            axes[1].push(0.5 * (std::f64::consts::TAU * 40.0 * time).sin());
            axes[2].push(9.81 + level * (std::f64::consts::TAU * 5.0 * time).cos());
        }
        (t, axes)
    }

    #[test]
    fn the_streamed_chart_is_the_whole_records_bucket_maxima() {
        let (t, axes) = paused_record();
        let plan = plan_segments(&t).unwrap();
        assert_eq!(plan.segments.len(), 2);
        for (kind, method, exclude) in [
            (ExposureKind::HandArm, RunningRms::Linear, 0.0),
            (ExposureKind::WholeBody, RunningRms::Linear, 2.0),
            (ExposureKind::HandArm, RunningRms::Exponential, 1.0),
        ] {
            let options = AssessOptions {
                running_rms: method,
                exclude_start_s: exclude,
                ..Default::default()
            };
            let whole = whole_record_history(&plan, [&axes[0], &axes[1], &axes[2]], kind, &options)
                .unwrap();
            for max in [1, 7, 500, 1_000_000] {
                let want = bucket_max(&whole, max);
                for piece in [1, 4096, usize::MAX] {
                    let mut source = InMemory::new(&t, [&axes[0], &axes[1], &axes[2]])
                        .unwrap()
                        .in_pieces_of(piece);
                    let got = running_rms_chart(&plan, &mut source, kind, &options, max).unwrap();
                    let case = format!(
                        "{kind:?} {method:?} exclude {exclude}, {max} points, pieces of {piece}"
                    );
                    assert_eq!(got.t_s, want.t_s, "{case}");
                    assert_eq!(got.signal.t_s.len(), want.signal.t_s.len(), "{case}");
                    for (a, b) in got.signal.t_s.iter().zip(&want.signal.t_s) {
                        assert!((a - b).abs() <= 1e-9, "{case}: signal time {a} vs {b}");
                    }
                    let got_signal = got.signal.min.iter().chain(&got.signal.max);
                    let want_signal = want.signal.min.iter().chain(&want.signal.max);
                    for (g, w) in got_signal.zip(want_signal) {
                        assert_eq!(g.len(), w.len(), "{case}");
                        for (a, b) in g.iter().zip(w) {
                            assert!(
                                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                                "{case}: signal {a} vs {b}"
                            );
                        }
                    }
                    for (g, w) in got.axes.iter().zip(&want.axes) {
                        assert_eq!(g.len(), w.len(), "{case}");
                        for (a, b) in g.iter().zip(w) {
                            assert!(
                                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                                "{case}: {a} vs {b}"
                            );
                        }
                    }
                }
            }
            // Its highest point is the document's MTVV.
            let mut source = InMemory::new(&t, [&axes[0], &axes[1], &axes[2]]).unwrap();
            let doc = assess_replay(&plan, &mut source, kind, 8.0, &options).unwrap();
            let chart = running_rms_chart(&plan, &mut source, kind, &options, 300).unwrap();
            // One pass gives both, as the two apart.
            let (doc_too, chart_too) =
                assess_replay_with_chart(&plan, &mut source, kind, 8.0, &options, 300).unwrap();
            assert_eq!(doc_too, doc);
            assert_eq!(chart_too, chart);
            for (i, (axis, values)) in doc.axes.iter().zip(&chart.axes).enumerate() {
                let top = values.iter().copied().fold(f64::MIN, f64::max);
                let mtvv = axis.mtvv_m_s2.unwrap();
                assert!(
                    (top - mtvv).abs() <= 1e-9 * mtvv,
                    "{kind:?} {method:?}: {top} vs {mtvv}"
                );
                // The signal's largest magnitude is the weighted peak.
                let signal_peak = chart.signal.min[i]
                    .iter()
                    .chain(&chart.signal.max[i])
                    .fold(0.0_f64, |m, v| m.max(v.abs()));
                assert!(
                    (signal_peak - axis.weighted_peak_m_s2).abs() <= 1e-9 * axis.weighted_peak_m_s2,
                    "{kind:?} {method:?}: {signal_peak} vs {}",
                    axis.weighted_peak_m_s2
                );
            }
        }
    }
}
