//! Human-vibration exposure: r.m.s., running r.m.s., MTVV, VDV, vibration total
//! value a_hv, daily exposure A(8), HSE exposure points, action and limit values,
//! and the one-call assessment of a triaxial record ([`assess`]).
//!
//! Standards: ISO 5349-1:2001 and ISO 5349-2:2001 (hand-arm), ISO 2631-1:1997
//! (whole-body), ISO 8041-1 (instrument definitions of running r.m.s.),
//! Directive 2002/44/EC (action and limit values), HSE L140 / L141 / INDG175
//! (exposure points). Formulas: `domain.md` §3 of the project docs.
//!
//! Layout:
//! - [`metrics`]: statistics of one acceleration history (any weighting).
//! - [`daily`]: A(8), points, status, time to reach a value, multi-task days.
//! - [`assessment`]: weighting a [`crate::signal::Triaxial`] record once per axis
//!   and building the exposure document, with its warnings.
//! - [`guidance`]: both for a whole-body exposure document and a posture.
//! - [`health_guidance`]: the ISO 2631-1 Annex B health guidance caution zone
//!   (equations B.1, B.2 and the VDV zone), verdicts and the chart's curves.
//! - [`comfort`]: the whole-body total value a_v with the comfort factors and the
//!   Annex C comfort scale.
//! - [`motion_sickness`]: MSDV_z from the Wf-weighted vertical axis, whole record
//!   or chunk by chunk, and its extrapolation to a longer exposure.
//! - [`shocks`]: shock events above a threshold in a weighted history, streamed,
//!   each with its peak and its share of the record's vibration dose.
//! - [`uncertainty`]: the expanded uncertainty of a_hv and A(8) from a budget
//!   (ISO 5349-2 clause 7), and the single-axis estimate of a_hv.

pub mod assessment;
pub mod comfort;
pub mod daily;
pub mod guidance;
pub mod health_guidance;
pub mod metrics;
pub mod motion_sickness;
pub mod shocks;
pub mod uncertainty;

pub use assessment::{
    AssessOptions, AxesExposure, AxisExposure, CLIPPING_FRACTION, ClippingCount, DailyExposure,
    ExposureAssessment, ExposureMethod, RunningRmsHistory, SegmentSummary, Warning, WarningCode,
    WeightedSignalEnvelope, assess, assess_replay, assess_replay_with_chart, assess_segments,
    axis_weightings, count_clipping, motion_sickness_replay, running_rms_chart, shocks_replay,
};
pub use comfort::{
    BodyPosture, ComfortAssessment, ComfortReaction, assess_comfort, comfort_reactions,
    whole_body_total_value,
};
pub use daily::{
    Axes, ExposureKind, ExposureStatus, MeasuredVdv, PartialExposure, Task, WholeBodyDay,
    WholeBodyTask, WorkdayExposure, daily_exposure, daily_exposure_a8, exposure_points, scaled_vdv,
    time_to_reach_h, time_to_reach_vdv_h, vibration_total_value, whole_body_day,
};
pub use guidance::{WholeBodyGuidance, whole_body_guidance};
pub use health_guidance::{
    CautionZoneCurves, GuidanceApplicability, HealthGuidance, HealthGuidanceAssessment,
    HealthGuidanceZone, VdvHealthGuidance, ZoneEquation, ZoneVerdict, assess_health_guidance,
    assess_vdv_health_guidance, caution_zone, caution_zone_curves,
};
pub use metrics::{
    DEFAULT_INTEGRATION_TIME_S, RunningRms, crest_factor, mtvv, peak, rms, running_rms, vdv,
};
pub use motion_sickness::{
    MSDV_MIN_RECORD_S, MotionSicknessDose, MsdvAccumulator, VOMITING_CONSTANT_PERCENT_PER_M_S1_5,
    extrapolate_msdv, msdv_z,
};
pub use shocks::{ShockDetector, ShockEvent, ShockOptions, ShockReport, detect_shocks};
pub use uncertainty::{
    ExpandedUncertainty, Influence, Measurand, SingleAxisEstimate, UncertaintyBudget,
    UncertaintyContribution, UncertaintySource, expanded_uncertainty, single_axis_total_value,
};
