//! Domain types shared by storage and the HTTP layer: closed sets as enums, the
//! subject's anthropometry and consent, a sensor's calibration.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A user's role on the platform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema, sqlx::Type)]
#[serde(rename_all = "snake_case")]
#[sqlx(type_name = "text", rename_all = "snake_case")]
pub enum Role {
    /// Manages users and every study.
    Admin,
    /// Creates studies; writes in the studies where they are a researcher member.
    Researcher,
    /// Reads the studies they belong to; writes nothing but their own tokens.
    Student,
}

/// A member's role within one study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema, sqlx::Type)]
#[serde(rename_all = "snake_case")]
#[sqlx(type_name = "text", rename_all = "snake_case")]
pub enum StudyRole {
    /// Reads and writes the study's subjects, sessions and samples.
    Researcher,
    /// Reads the study.
    Student,
}

/// Sex of a subject, as recorded with consent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema, sqlx::Type)]
#[serde(rename_all = "snake_case")]
#[sqlx(type_name = "text", rename_all = "snake_case")]
pub enum Sex {
    /// Female.
    Female,
    /// Male.
    Male,
    /// Other.
    Other,
    /// Not recorded.
    Unknown,
}

/// Handedness of a subject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema, sqlx::Type)]
#[serde(rename_all = "snake_case")]
#[sqlx(type_name = "text", rename_all = "snake_case")]
pub enum Handedness {
    /// Right-handed.
    Right,
    /// Left-handed.
    Left,
    /// Ambidextrous.
    Ambidextrous,
}

/// Upper- and lower-limb anthropometry (domain.md §4, the thesis's Tables 1 and 2).
/// Every field is optional: what was not measured can be proposed from body mass
/// by the regression tables of `analysis::anthropometry`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Anthropometry {
    /// Upper arm length, shoulder to elbow (m).
    pub arm_length_m: Option<f64>,
    /// Forearm length, elbow to wrist (m).
    pub forearm_length_m: Option<f64>,
    /// Upper arm mass (kg).
    pub arm_mass_kg: Option<f64>,
    /// Forearm mass (kg).
    pub forearm_mass_kg: Option<f64>,
    /// Upper arm centre of gravity from the shoulder (m).
    pub arm_cg_m: Option<f64>,
    /// Forearm centre of gravity from the elbow (m).
    pub forearm_cg_m: Option<f64>,
    /// Thigh length, hip to knee (m).
    pub thigh_length_m: Option<f64>,
    /// Calf length, knee to ankle (m).
    pub calf_length_m: Option<f64>,
    /// Foot height, ankle to sole (m).
    pub foot_height_m: Option<f64>,
    /// Thigh mass (kg).
    pub thigh_mass_kg: Option<f64>,
    /// Calf (shank) mass (kg).
    pub calf_mass_kg: Option<f64>,
    /// Thigh centre of gravity from the hip (m).
    pub thigh_cg_m: Option<f64>,
    /// Calf centre of gravity from the knee (m).
    pub calf_cg_m: Option<f64>,
}

impl Anthropometry {
    /// Checks every given value is finite and positive, naming the first bad field.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let fields = [
            ("anthropometry.arm_length_m", self.arm_length_m),
            ("anthropometry.forearm_length_m", self.forearm_length_m),
            ("anthropometry.arm_mass_kg", self.arm_mass_kg),
            ("anthropometry.forearm_mass_kg", self.forearm_mass_kg),
            ("anthropometry.arm_cg_m", self.arm_cg_m),
            ("anthropometry.forearm_cg_m", self.forearm_cg_m),
            ("anthropometry.thigh_length_m", self.thigh_length_m),
            ("anthropometry.calf_length_m", self.calf_length_m),
            ("anthropometry.foot_height_m", self.foot_height_m),
            ("anthropometry.thigh_mass_kg", self.thigh_mass_kg),
            ("anthropometry.calf_mass_kg", self.calf_mass_kg),
            ("anthropometry.thigh_cg_m", self.thigh_cg_m),
            ("anthropometry.calf_cg_m", self.calf_cg_m),
        ];
        for (name, value) in fields {
            if let Some(v) = value {
                if !(v.is_finite() && v > 0.0) {
                    return Err((name, format!("must be a positive number, got {v}")));
                }
                let limit = if name.ends_with("_kg") { 100.0 } else { 2.5 };
                if v > limit {
                    return Err((
                        name,
                        format!("{v} is implausible for a body segment (limit {limit})"),
                    ));
                }
            }
        }
        for (cg, length, name) in [
            (self.arm_cg_m, self.arm_length_m, "anthropometry.arm_cg_m"),
            (
                self.forearm_cg_m,
                self.forearm_length_m,
                "anthropometry.forearm_cg_m",
            ),
            (
                self.thigh_cg_m,
                self.thigh_length_m,
                "anthropometry.thigh_cg_m",
            ),
            (
                self.calf_cg_m,
                self.calf_length_m,
                "anthropometry.calf_cg_m",
            ),
        ] {
            if let (Some(cg), Some(length)) = (cg, length)
                && cg >= length
            {
                return Err((
                    name,
                    format!("centre of gravity {cg} m lies beyond the segment length {length} m"),
                ));
            }
        }
        Ok(())
    }
}

/// The subject's consent record.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Consent {
    /// Date consent was given.
    pub date: Option<chrono::NaiveDate>,
    /// Ethics committee approval reference.
    pub ethics_reference: Option<String>,
    /// What the subject consented to (e.g. "vibration measurement, pseudonymised publication").
    pub scope: Option<String>,
}

/// Per-axis calibration of a triaxial accelerometer: a_true = (a_raw − offset) / gain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Offsets of x, y, z (m/s²).
    pub offset_m_s2: [f64; 3],
    /// Gains of x, y, z (dimensionless, 1 = ideal).
    pub gain: [f64; 3],
    /// When the calibration was made.
    pub date: chrono::NaiveDate,
    /// How (e.g. `six_position`).
    pub method: String,
}

impl Calibration {
    /// Checks the values are finite and the gains plausible.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self
            .offset_m_s2
            .iter()
            .any(|v| !v.is_finite() || v.abs() > 50.0)
        {
            return Err((
                "calibration.offset_m_s2",
                "offsets must be finite and within ±50 m/s²".into(),
            ));
        }
        if self
            .gain
            .iter()
            .any(|g| !g.is_finite() || *g < 0.5 || *g > 2.0)
        {
            return Err((
                "calibration.gain",
                "gains must lie between 0.5 and 2".into(),
            ));
        }
        if self.method.trim().is_empty() {
            return Err(("calibration.method", "must not be empty".into()));
        }
        Ok(())
    }
}

/// A stream's label, checked: `""` (none) or up to 32 ASCII letters, digits, `-`, `_`
/// (so that the gateway can name a spool directory after it).
///
/// # Errors
/// 422 naming `label`.
pub fn stream_label(label: &str) -> Result<String, crate::error::ApiError> {
    let label = label.trim();
    if label.len() > 32
        || !label
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))
    {
        return Err(crate::error::ApiError::validation(
            "label",
            "must be at most 32 ASCII letters, digits, '-' or '_'",
        ));
    }
    Ok(label.to_string())
}
