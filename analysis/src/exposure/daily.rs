//! Daily exposure: A(8), HSE exposure points, action and limit values, time to
//! reach them, VDV scaled to the exposure duration, several tasks in one day.

use crate::{Error, Result};

/// Reference duration T₀ of the daily exposure A(8), hours.
pub const REFERENCE_DURATION_H: f64 = 8.0;

/// Hand-arm daily exposure action value, m/s² A(8) (Directive 2002/44/EC art. 3.1(b)).
pub const HAND_ARM_ACTION_VALUE_M_S2: f64 = 2.5;
/// Hand-arm daily exposure limit value, m/s² A(8) (Directive 2002/44/EC art. 3.1(a)).
pub const HAND_ARM_LIMIT_VALUE_M_S2: f64 = 5.0;
/// Whole-body daily exposure action value, m/s² A(8) (Directive 2002/44/EC art. 3.2(b)).
pub const WHOLE_BODY_ACTION_VALUE_M_S2: f64 = 0.5;
/// Whole-body daily exposure limit value, m/s² A(8) (Directive 2002/44/EC art. 3.2(a)).
pub const WHOLE_BODY_LIMIT_VALUE_M_S2: f64 = 1.15;
/// Whole-body action value as a daily VDV, m/s^1.75 (Directive 2002/44/EC art. 3.2(b)).
pub const VDV_ACTION_VALUE_M_S1_75: f64 = 9.1;
/// Whole-body limit value as a daily VDV, m/s^1.75 (Directive 2002/44/EC art. 3.2(a)).
pub const VDV_LIMIT_VALUE_M_S1_75: f64 = 21.0;

/// Longest daily exposure accepted, hours (one day).
pub const MAX_EXPOSURE_H: f64 = 24.0;

/// Which body route the vibration takes: selects weightings, k factors and limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "kebab-case")]
pub enum ExposureKind {
    /// Hand-transmitted vibration (ISO 5349-1, -2): Wh on every axis, vector sum a_hv.
    HandArm,
    /// Whole-body vibration, seated, health (ISO 2631-1): Wd on x, y, Wk on z,
    /// k = 1.4, 1.4, 1.0, the highest axis counts.
    WholeBody,
}

impl ExposureKind {
    /// The daily exposure action value, m/s² A(8) (Directive 2002/44/EC art. 3).
    pub fn action_value_m_s2(self) -> f64 {
        match self {
            Self::HandArm => HAND_ARM_ACTION_VALUE_M_S2,
            Self::WholeBody => WHOLE_BODY_ACTION_VALUE_M_S2,
        }
    }

    /// The daily exposure limit value, m/s² A(8) (Directive 2002/44/EC art. 3).
    pub fn limit_value_m_s2(self) -> f64 {
        match self {
            Self::HandArm => HAND_ARM_LIMIT_VALUE_M_S2,
            Self::WholeBody => WHOLE_BODY_LIMIT_VALUE_M_S2,
        }
    }

    /// The name used on the wire (`hand-arm`, `whole-body`).
    pub fn name(self) -> &'static str {
        match self {
            Self::HandArm => "hand-arm",
            Self::WholeBody => "whole-body",
        }
    }
}

/// Where a daily exposure stands against the action and limit values.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ExposureStatus {
    /// A(8) ≤ action value.
    BelowActionValue,
    /// Action value < A(8) ≤ limit value.
    AboveActionValue,
    /// A(8) > limit value.
    AboveLimitValue,
}

impl ExposureStatus {
    /// Classifies a daily value against an (action, limit) pair. Reaching a value
    /// exactly is not exceeding it (Directive 2002/44/EC speaks of values "exceeded").
    pub fn classify(value: f64, action: f64, limit: f64) -> Self {
        if value > limit {
            Self::AboveLimitValue
        } else if value > action {
            Self::AboveActionValue
        } else {
            Self::BelowActionValue
        }
    }

    /// Classifies an A(8) for `kind` against its action and limit values.
    pub fn of_a8(kind: ExposureKind, a8_m_s2: f64) -> Self {
        Self::classify(a8_m_s2, kind.action_value_m_s2(), kind.limit_value_m_s2())
    }
}

fn check_magnitude(parameter: &str, a_m_s2: f64) -> Result<()> {
    if a_m_s2.is_finite() && a_m_s2 >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            parameter,
            format!("must be a finite non-negative acceleration in m/s², got {a_m_s2}"),
        ))
    }
}

/// Validates an exposure duration in hours: finite, > 0, ≤ [`MAX_EXPOSURE_H`].
///
/// # Errors
/// [`Error::InvalidParameter`] naming `parameter`.
pub fn check_exposure_hours(parameter: &str, exposure_h: f64) -> Result<()> {
    if exposure_h.is_finite() && exposure_h > 0.0 && exposure_h <= MAX_EXPOSURE_H {
        Ok(())
    } else {
        Err(Error::invalid(
            parameter,
            format!("must be a duration in hours, 0 < T ≤ {MAX_EXPOSURE_H}, got {exposure_h}"),
        ))
    }
}

/// Vibration total value of hand-arm vibration, the root sum of squares of the
/// three Wh-weighted axis r.m.s. values.
///
/// ```text
/// a_hv = sqrt( a_hwx² + a_hwy² + a_hwz² )      (ISO 5349-1:2001 4.2; Directive 2002/44/EC Annex A.1)
/// ```
///
/// Units: m/s². Inputs ≥ 0.
///
/// # Errors
/// [`Error::InvalidParameter`] (`a_hwx_m_s2` …) for a negative or non-finite input.
pub fn vibration_total_value(a_hwx_m_s2: f64, a_hwy_m_s2: f64, a_hwz_m_s2: f64) -> Result<f64> {
    check_magnitude("a_hwx_m_s2", a_hwx_m_s2)?;
    check_magnitude("a_hwy_m_s2", a_hwy_m_s2)?;
    check_magnitude("a_hwz_m_s2", a_hwz_m_s2)?;
    Ok((a_hwx_m_s2 * a_hwx_m_s2 + a_hwy_m_s2 * a_hwy_m_s2 + a_hwz_m_s2 * a_hwz_m_s2).sqrt())
}

/// Daily exposure normalised to 8 h.
///
/// ```text
/// A(8) = a · sqrt(T / T₀),  T₀ = 8 h         (ISO 5349-1:2001 4.2, Annex A; ISO 2631-1 Annex B;
///                                              Directive 2002/44/EC Annex A.1, B.1)
/// ```
///
/// `a_m_s2` is a_hv (hand-arm) or the highest k·a_w (whole-body); `exposure_h`
/// in hours, 0 < T ≤ 24. Units: m/s².
///
/// # Errors
/// [`Error::InvalidParameter`] naming `a_m_s2` or `exposure_h`.
pub fn daily_exposure_a8(a_m_s2: f64, exposure_h: f64) -> Result<f64> {
    check_magnitude("a_m_s2", a_m_s2)?;
    check_exposure_hours("exposure_h", exposure_h)?;
    Ok(a_m_s2 * (exposure_h / REFERENCE_DURATION_H).sqrt())
}

/// UK HSE exposure points: 100 points at the action value, additive over tasks.
///
/// ```text
/// points = 100 · (A(8) / EAV)²
///   hand-arm   (EAV 2.5 m/s²):  points = 2 · a_hv² · T[h]      (HSE L140, INDG175)
///   whole-body (EAV 0.5 m/s²):  points = 50 · a_w,max² · T[h]  (HSE L141)
/// ```
///
/// The limit value is 400 points (hand-arm) and 529 points (whole-body, (1.15/0.5)²·100).
///
/// # Errors
/// [`Error::InvalidParameter`] naming `a_m_s2` or `exposure_h`.
pub fn exposure_points(kind: ExposureKind, a_m_s2: f64, exposure_h: f64) -> Result<f64> {
    let a8 = daily_exposure_a8(a_m_s2, exposure_h)?;
    Ok(points_of_a8(kind, a8))
}

fn points_of_a8(kind: ExposureKind, a8_m_s2: f64) -> f64 {
    let ratio = a8_m_s2 / kind.action_value_m_s2();
    100.0 * ratio * ratio
}

/// Exposure time after which a vibration of magnitude `a_m_s2` reaches the
/// daily value `level_m_s2`.
///
/// ```text
/// T = T₀ · (L / a)²,  T₀ = 8 h               (A(8) = L solved for T)
/// ```
///
/// Units: hours. Returns `None` for a = 0 (never reached). Values over 24 h are
/// returned as computed (e.g. 2.5 m/s² reaches the 5 m/s² limit after 32 h).
///
/// # Errors
/// [`Error::InvalidParameter`] naming `a_m_s2` or `level_m_s2`.
pub fn time_to_reach_h(a_m_s2: f64, level_m_s2: f64) -> Result<Option<f64>> {
    check_magnitude("a_m_s2", a_m_s2)?;
    if !(level_m_s2.is_finite() && level_m_s2 > 0.0) {
        return Err(Error::invalid(
            "level_m_s2",
            format!("must be a finite positive acceleration, got {level_m_s2}"),
        ));
    }
    if a_m_s2 == 0.0 {
        return Ok(None);
    }
    let ratio = level_m_s2 / a_m_s2;
    Ok(Some(REFERENCE_DURATION_H * ratio * ratio))
}

/// VDV of a measurement of `measured_s` seconds scaled to a daily exposure of
/// `exposure_h` hours.
///
/// ```text
/// VDV_exp = VDV · (T / t_m)^(1/4)            (ISO 2631-1:1997 Annex B; Directive 2002/44/EC Annex B.1)
/// ```
///
/// Units: m/s^1.75. Assumes the measured period is representative of the day.
///
/// # Errors
/// [`Error::InvalidParameter`] naming `vdv_m_s1_75`, `measured_s` or `exposure_h`.
pub fn scaled_vdv(vdv_m_s1_75: f64, measured_s: f64, exposure_h: f64) -> Result<f64> {
    if !(vdv_m_s1_75.is_finite() && vdv_m_s1_75 >= 0.0) {
        return Err(Error::invalid(
            "vdv_m_s1_75",
            format!("must be finite and non-negative, got {vdv_m_s1_75}"),
        ));
    }
    if !(measured_s.is_finite() && measured_s > 0.0) {
        return Err(Error::invalid(
            "measured_s",
            format!("must be a finite positive duration, got {measured_s}"),
        ));
    }
    check_exposure_hours("exposure_h", exposure_h)?;
    Ok(vdv_m_s1_75 * (exposure_h * 3600.0 / measured_s).powf(0.25))
}

/// Time to reach a daily VDV of `level_m_s1_75` given a VDV measured over
/// `measured_s` seconds.
///
/// ```text
/// t = t_m · (L / VDV)⁴                       (VDV_exp = L solved for T)
/// ```
///
/// Units: hours. `None` for VDV = 0.
///
/// # Errors
/// [`Error::InvalidParameter`] naming the bad argument.
pub fn time_to_reach_vdv_h(
    vdv_m_s1_75: f64,
    measured_s: f64,
    level_m_s1_75: f64,
) -> Result<Option<f64>> {
    if !(vdv_m_s1_75.is_finite() && vdv_m_s1_75 >= 0.0) {
        return Err(Error::invalid(
            "vdv_m_s1_75",
            format!("must be finite and non-negative, got {vdv_m_s1_75}"),
        ));
    }
    if !(measured_s.is_finite() && measured_s > 0.0) {
        return Err(Error::invalid(
            "measured_s",
            format!("must be a finite positive duration, got {measured_s}"),
        ));
    }
    if !(level_m_s1_75.is_finite() && level_m_s1_75 > 0.0) {
        return Err(Error::invalid(
            "level_m_s1_75",
            format!("must be finite and positive, got {level_m_s1_75}"),
        ));
    }
    if vdv_m_s1_75 == 0.0 {
        return Ok(None);
    }
    let ratio = level_m_s1_75 / vdv_m_s1_75;
    Ok(Some(measured_s * ratio.powi(4) / 3600.0))
}

/// One task of a working day: a vibration magnitude held for a duration.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Task {
    /// What the task is (tool, process); reported back with its partial exposure.
    pub name: String,
    /// a_hv (hand-arm) or the highest k·a_w (whole-body), m/s².
    pub a_m_s2: f64,
    /// Exposure duration of the task, hours.
    pub duration_h: f64,
}

/// A task's contribution to the day.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct PartialExposure {
    /// The task's name.
    pub name: String,
    /// Partial exposure A_i(8), m/s².
    pub a8_m_s2: f64,
    /// HSE exposure points of the task.
    pub points: f64,
}

/// The day of several tasks (`POST /exposure/daily`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
// No other field: the whole-body day (which has these and more) is told apart by it
// in the daily document's schema (`oneOf`).
#[serde(deny_unknown_fields)]
pub struct WorkdayExposure {
    /// Hand-arm or whole-body.
    pub kind: ExposureKind,
    /// Sum of the task durations, hours.
    pub exposure_h: f64,
    /// Daily exposure A(8) = sqrt(Σ A_i(8)²), m/s².
    pub a8_m_s2: f64,
    /// Σ of the task points.
    pub points: f64,
    /// A(8) against the action and limit values.
    pub status: ExposureStatus,
    /// One entry per task, in input order.
    pub partials: Vec<PartialExposure>,
}

/// Daily exposure of a day made of several tasks.
///
/// ```text
/// A_i(8) = a_i · sqrt(T_i / 8 h)
/// A(8)   = sqrt( Σ A_i(8)² )                  (ISO 5349-1:2001 Annex A; Directive 2002/44/EC Annex A.1)
/// points = Σ points_i                          (HSE L140: points add)
/// ```
///
/// Whole-body tasks combine the same way when each `a_m_s2` is the dominant
/// k-weighted axis (ISO 2631-1 Annex B; HSE L141). The total duration must not
/// exceed 24 h.
///
/// # Errors
/// [`Error::InsufficientData`] (`tasks`) for no task; [`Error::InvalidParameter`]
/// naming `tasks[i].a_m_s2`, `tasks[i].duration_h` or `tasks` (total over 24 h).
pub fn daily_exposure(kind: ExposureKind, tasks: &[Task]) -> Result<WorkdayExposure> {
    if tasks.is_empty() {
        return Err(Error::InsufficientData {
            parameter: "tasks".into(),
            needed: 1,
            got: 0,
        });
    }
    let mut partials = Vec::with_capacity(tasks.len());
    let mut sum_a8_sq = 0.0;
    let mut exposure_h = 0.0;
    for (i, task) in tasks.iter().enumerate() {
        check_magnitude(&format!("tasks[{i}].a_m_s2"), task.a_m_s2)?;
        check_exposure_hours(&format!("tasks[{i}].duration_h"), task.duration_h)?;
        let a8 = task.a_m_s2 * (task.duration_h / REFERENCE_DURATION_H).sqrt();
        sum_a8_sq += a8 * a8;
        exposure_h += task.duration_h;
        partials.push(PartialExposure {
            name: task.name.clone(),
            a8_m_s2: a8,
            points: points_of_a8(kind, a8),
        });
    }
    if exposure_h > MAX_EXPOSURE_H {
        return Err(Error::invalid(
            "tasks",
            format!("task durations add up to {exposure_h} h, more than one day"),
        ));
    }
    let a8_m_s2 = sum_a8_sq.sqrt();
    Ok(WorkdayExposure {
        kind,
        exposure_h,
        a8_m_s2,
        points: partials.iter().map(|p| p.points).sum(),
        status: ExposureStatus::of_a8(kind, a8_m_s2),
        partials,
    })
}

/// One value per axis, named on the wire (`{"x": …, "y": …, "z": …}`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Axes<T> {
    /// x (fore-and-aft on the body).
    pub x: T,
    /// y (lateral).
    pub y: T,
    /// z (vertical).
    pub z: T,
}

impl<T: Copy> Axes<T> {
    /// From `[x, y, z]`.
    pub fn from_array([x, y, z]: [T; 3]) -> Self {
        Self { x, y, z }
    }

    /// As `[x, y, z]`.
    pub fn to_array(self) -> [T; 3] {
        [self.x, self.y, self.z]
    }
}

/// The axis names, in array order.
pub const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// A VDV measured on a task, per axis, before the k factors, with the duration it
/// was measured over.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct MeasuredVdv {
    /// VDV of each axis, m/s^1.75 (frequency-weighted, before k).
    pub vdv_m_s1_75: [f64; 3],
    /// Duration of the measurement, s.
    pub measured_s: f64,
}

/// One whole-body task: each axis's frequency-weighted r.m.s. before the k factors,
/// held for a duration, with its VDV when measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WholeBodyTask {
    /// What the task is (vehicle, route).
    pub name: String,
    /// a_w of x, y, z (Wd, Wd, Wk), m/s², before the k factors.
    pub a_w_m_s2: [f64; 3],
    /// Exposure duration of the task, hours.
    pub duration_h: f64,
    /// The task's VDV, if measured.
    pub vdv: Option<MeasuredVdv>,
}

/// One axis of a whole-body day.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WholeBodyAxisDay {
    /// A_j(8) = k_j · sqrt(Σ a_wj,i² T_i / 8 h), m/s².
    pub a8_m_s2: f64,
    /// HSE points of this axis, 100 · (A_j(8) / 0.5)².
    pub points: f64,
    /// VDV_j = (Σ (k_j VDV_j,i (T_i / t_m,i)^¼)⁴)^¼, m/s^1.75, when every task has one.
    pub vdv_m_s1_75: Option<f64>,
}

/// A whole-body task's contribution to the day.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WholeBodyPartial {
    /// The task's name.
    pub name: String,
    /// The task's highest partial A_j,i(8) over the axes, m/s².
    pub a8_m_s2: f64,
    /// HSE points of that axis for this task.
    pub points: f64,
    /// The partial A_j,i(8) = k_j a_wj,i sqrt(T_i / 8 h) of each axis, m/s².
    pub axes: Axes<f64>,
    /// The task's VDV scaled to its duration, k_j VDV_j,i (T_i / t_m,i)^¼, per axis.
    pub vdv_m_s1_75: Option<Axes<f64>>,
}

/// A whole-body working day (Directive 2002/44/EC Annex B.1), combined axis by axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct WholeBodyDay {
    /// Always whole-body.
    pub kind: ExposureKind,
    /// Sum of the task durations, hours.
    pub exposure_h: f64,
    /// The daily exposure: the highest A_j(8), m/s².
    pub a8_m_s2: f64,
    /// The axis it is on (`x`, `y`, `z`).
    pub dominant_axis: String,
    /// HSE points of the dominant axis.
    pub points: f64,
    /// A(8) against the action (0.5 m/s²) and limit (1.15 m/s²) values.
    pub status: ExposureStatus,
    /// With the same mix of tasks, the day length at which A(8) reaches the action
    /// and the limit value: T · (L / A(8))², hours (`None` for A(8) = 0).
    pub time_to_action_value_h: Option<f64>,
    /// See `time_to_action_value_h`.
    pub time_to_limit_value_h: Option<f64>,
    /// The daily VDV: the highest axis's, m/s^1.75, when every task has a VDV.
    pub vdv_m_s1_75: Option<f64>,
    /// The daily VDV against 9.1 and 21 m/s^1.75.
    pub vdv_status: Option<ExposureStatus>,
    /// With the same mix, the day length at which the VDV reaches the action and the
    /// limit value: T · (L / VDV)⁴, hours.
    pub vdv_time_to_action_value_h: Option<f64>,
    /// See `vdv_time_to_action_value_h`.
    pub vdv_time_to_limit_value_h: Option<f64>,
    /// The k factors applied to x, y, z.
    pub k: Axes<f64>,
    /// Each axis over the day.
    pub axes: Axes<WholeBodyAxisDay>,
    /// One entry per task, in input order.
    pub partials: Vec<WholeBodyPartial>,
}

impl WholeBodyDay {
    /// The day as the one-value-per-task summary reports show: A(8), points and status
    /// of the dominant axis, each task's highest partial.
    pub fn summary(&self) -> WorkdayExposure {
        WorkdayExposure {
            kind: self.kind,
            exposure_h: self.exposure_h,
            a8_m_s2: self.a8_m_s2,
            points: self.points,
            status: self.status,
            partials: self
                .partials
                .iter()
                .map(|p| PartialExposure {
                    name: p.name.clone(),
                    a8_m_s2: p.a8_m_s2,
                    points: p.points,
                })
                .collect(),
        }
    }
}

/// The whole-body daily exposure of several tasks, each axis combined over the tasks
/// first, then the highest axis taken:
///
/// ```text
/// A_j(8) = k_j · sqrt( Σ_i a_wj,i² · T_i / 8 h )        j = x, y, z
/// A(8)   = max_j A_j(8)                                 (Directive 2002/44/EC Annex B.1;
///                                                        EU non-binding guide to good practice,
///                                                        whole-body vibration, 2008, §3.3; HSE L141)
/// VDV_j  = ( Σ_i (k_j · VDV_j,i · (T_i / t_m,i)^¼)⁴ )^¼  (ISO 2631-1:1997 6.3.2 and Annex B)
/// VDV    = max_j VDV_j
/// ```
///
/// Taking each task's highest k·a_w first and combining those overstates a day whose
/// tasks shake different axes: two 4-h tasks with a_w = (0.5, 0.2, 0.3) and
/// (0.2, 0.2, 0.7) m/s² give A(8) = 0.54 m/s² (z) here, 0.70 that way.
///
/// # Errors
/// [`Error::InsufficientData`] (`tasks`) for no task; [`Error::InvalidParameter`]
/// naming `tasks[i].a_w_m_s2.x`, `tasks[i].duration_h`, `tasks[i].vdv_m_s1_75.z`,
/// `tasks[i].vdv_measured_s`, `k` or `tasks` (total over 24 h).
pub fn whole_body_day(tasks: &[WholeBodyTask], k: [f64; 3]) -> Result<WholeBodyDay> {
    if tasks.is_empty() {
        return Err(Error::InsufficientData {
            parameter: "tasks".into(),
            needed: 1,
            got: 0,
        });
    }
    if !k.iter().all(|k| k.is_finite() && *k > 0.0) {
        return Err(Error::invalid("k", format!("must be positive, got {k:?}")));
    }
    let mut exposure_h = 0.0;
    let mut sum_a8_sq = [0.0; 3];
    let mut sum_vdv4 = Some([0.0; 3]);
    let mut partials = Vec::with_capacity(tasks.len());
    for (i, task) in tasks.iter().enumerate() {
        check_exposure_hours(&format!("tasks[{i}].duration_h"), task.duration_h)?;
        let mut a8 = [0.0; 3];
        for axis in 0..3 {
            check_magnitude(
                &format!("tasks[{i}].a_w_m_s2.{}", AXIS_NAMES[axis]),
                task.a_w_m_s2[axis],
            )?;
            a8[axis] =
                k[axis] * task.a_w_m_s2[axis] * (task.duration_h / REFERENCE_DURATION_H).sqrt();
            sum_a8_sq[axis] += a8[axis] * a8[axis];
        }
        let vdv = match &task.vdv {
            Some(measured) => {
                if !(measured.measured_s.is_finite() && measured.measured_s > 0.0) {
                    return Err(Error::invalid(
                        format!("tasks[{i}].vdv_measured_s"),
                        format!(
                            "must be a finite positive duration, got {}",
                            measured.measured_s
                        ),
                    ));
                }
                let mut scaled = [0.0; 3];
                for axis in 0..3 {
                    let field = format!("tasks[{i}].vdv_m_s1_75.{}", AXIS_NAMES[axis]);
                    let v = measured.vdv_m_s1_75[axis];
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(Error::invalid(
                            field,
                            format!("must be finite and non-negative, got {v}"),
                        ));
                    }
                    scaled[axis] = k[axis] * scaled_vdv(v, measured.measured_s, task.duration_h)?;
                }
                if let Some(sums) = &mut sum_vdv4 {
                    for axis in 0..3 {
                        sums[axis] += scaled[axis].powi(4);
                    }
                }
                Some(Axes::from_array(scaled))
            }
            None => {
                sum_vdv4 = None;
                None
            }
        };
        exposure_h += task.duration_h;
        let top = highest(a8);
        partials.push(WholeBodyPartial {
            name: task.name.clone(),
            a8_m_s2: a8[top],
            points: points_of_a8(ExposureKind::WholeBody, a8[top]),
            axes: Axes::from_array(a8),
            vdv_m_s1_75: vdv,
        });
    }
    if exposure_h > MAX_EXPOSURE_H {
        return Err(Error::invalid(
            "tasks",
            format!("task durations add up to {exposure_h} h, more than one day"),
        ));
    }
    let a8 = sum_a8_sq.map(f64::sqrt);
    let vdv = sum_vdv4.map(|sums| sums.map(|s| s.powf(0.25)));
    let days: [WholeBodyAxisDay; 3] = std::array::from_fn(|axis| WholeBodyAxisDay {
        a8_m_s2: a8[axis],
        points: points_of_a8(ExposureKind::WholeBody, a8[axis]),
        vdv_m_s1_75: vdv.map(|v| v[axis]),
    });
    let top = highest(a8);
    let a8_m_s2 = a8[top];
    let reach = |level: f64, value: f64, power: i32| {
        (value > 0.0).then(|| exposure_h * (level / value).powi(power))
    };
    let vdv_m_s1_75 = vdv.map(|v| v[highest(v)]);
    Ok(WholeBodyDay {
        kind: ExposureKind::WholeBody,
        exposure_h,
        a8_m_s2,
        dominant_axis: AXIS_NAMES[top].to_string(),
        points: points_of_a8(ExposureKind::WholeBody, a8_m_s2),
        status: ExposureStatus::of_a8(ExposureKind::WholeBody, a8_m_s2),
        time_to_action_value_h: reach(WHOLE_BODY_ACTION_VALUE_M_S2, a8_m_s2, 2),
        time_to_limit_value_h: reach(WHOLE_BODY_LIMIT_VALUE_M_S2, a8_m_s2, 2),
        vdv_m_s1_75,
        vdv_status: vdv_m_s1_75.map(|v| {
            ExposureStatus::classify(v, VDV_ACTION_VALUE_M_S1_75, VDV_LIMIT_VALUE_M_S1_75)
        }),
        vdv_time_to_action_value_h: vdv_m_s1_75.and_then(|v| reach(VDV_ACTION_VALUE_M_S1_75, v, 4)),
        vdv_time_to_limit_value_h: vdv_m_s1_75.and_then(|v| reach(VDV_LIMIT_VALUE_M_S1_75, v, 4)),
        k: Axes::from_array(k),
        axes: Axes::from_array(days),
        partials,
    })
}

/// The index of the largest of three values (the first of equals).
fn highest(values: [f64; 3]) -> usize {
    let mut top = 0;
    for axis in 1..3 {
        if values[axis] > values[top] {
            top = axis;
        }
    }
    top
}
