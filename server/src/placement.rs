//! Where a sensor sits and what that makes of its signal: a closed set of
//! placements, each with a role, and the session's posture.
//!
//! ISO 5349-1 defines hand-arm exposure at the hand–handle interface and ISO 2631-1
//! whole-body exposure at the surface that supports the body (seat, floor, a
//! standing rider's deck). A sensor there is a **source** placement: its weighted
//! acceleration is the exposure. A sensor strapped to the body (wrist, elbow,
//! knee …) is a **body** placement: it measures what the body transmits, the input
//! of the transmissibility and the lumped models, never an exposure. So a stream's
//! exposure kind defaults from its placement (a handle → hand-arm; a seat, floor,
//! deck or platform → whole-body), a report's headline comes from source
//! placements only, and an exposure asked of a body placement says what it is.
//!
//! Names the platform accepted before the set was closed stay accepted as
//! aliases (`drill` → `handle`, `scooter` → `deck`); migration 0007 rewrote the
//! stored ones.

use analysis::exposure::{ExposureKind, Warning, WarningCode};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// What a placement measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlacementRole {
    /// The vibrating surface at the body's entry point: the exposure.
    Source,
    /// On the body: the vibration it transmits.
    Body,
}

/// One placement of the closed set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub struct Placement {
    /// Its name, as stored.
    pub name: &'static str,
    /// What it measures.
    pub role: PlacementRole,
    /// The exposure kind its analyses default to: a source's own; for a body
    /// placement, the route it lies on (arm: hand-arm; trunk, legs, head: whole-body),
    /// its weighting used for comparison, not as an exposure.
    #[schema(value_type = String, example = "hand-arm")]
    pub default_kind: ExposureKind,
    /// Older names stored as this one.
    pub aliases: &'static [&'static str],
}

const fn place(
    name: &'static str,
    role: PlacementRole,
    default_kind: ExposureKind,
    aliases: &'static [&'static str],
) -> Placement {
    Placement {
        name,
        role,
        default_kind,
        aliases,
    }
}

use ExposureKind::{HandArm, WholeBody};
use PlacementRole::{Body, Source};

/// Every placement, sources first.
pub const PLACEMENTS: [Placement; 19] = [
    place("handle", Source, HandArm, &["drill", "tool", "grip"]),
    place("seat", Source, WholeBody, &[]),
    place("floor", Source, WholeBody, &[]),
    place("deck", Source, WholeBody, &["scooter"]),
    place("platform", Source, WholeBody, &[]),
    place("hand", Body, HandArm, &[]),
    place("wrist", Body, HandArm, &[]),
    place("forearm", Body, HandArm, &[]),
    place("elbow", Body, HandArm, &[]),
    place("upper_arm", Body, HandArm, &[]),
    place("shoulder", Body, HandArm, &[]),
    place("head", Body, WholeBody, &[]),
    place("back", Body, WholeBody, &[]),
    place("hip", Body, WholeBody, &["pelvis"]),
    place("thigh", Body, WholeBody, &[]),
    place("knee", Body, WholeBody, &[]),
    place("shank", Body, WholeBody, &["shin"]),
    place("ankle", Body, WholeBody, &[]),
    place("foot", Body, WholeBody, &[]),
];

impl Placement {
    /// The placement `text` names (its name or an alias, case and surrounding spaces
    /// ignored).
    pub fn find(text: &str) -> Option<Placement> {
        let text = text.trim().to_ascii_lowercase();
        PLACEMENTS
            .iter()
            .find(|p| p.name == text || p.aliases.contains(&text.as_str()))
            .copied()
    }

    /// The placement `text` names, or an error message listing the accepted names.
    pub fn parse(text: &str) -> Result<Placement, String> {
        Self::find(text).ok_or_else(|| {
            format!(
                "unknown placement {text:?}: one of {} (or the older {})",
                names(PLACEMENTS.iter().map(|p| p.name)),
                names(PLACEMENTS.iter().flat_map(|p| p.aliases.iter().copied())),
            )
        })
    }
}

/// How the body is held while exposed: selects the whole-body guidance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    /// Standing (the Directive's whole-body health factors apply as seated).
    Standing,
    /// Seated.
    Seated,
    /// Lying: ISO 2631-1 gives no health guidance.
    Recumbent,
}

impl Posture {
    /// Every posture.
    pub const ALL: [Posture; 3] = [Posture::Standing, Posture::Seated, Posture::Recumbent];

    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Posture::Standing => "standing",
            Posture::Seated => "seated",
            Posture::Recumbent => "recumbent",
        }
    }

    /// The posture as ISO 2631-1's guidance reads it.
    pub fn body(self) -> analysis::exposure::BodyPosture {
        match self {
            Posture::Standing => analysis::exposure::BodyPosture::Standing,
            Posture::Seated => analysis::exposure::BodyPosture::Seated,
            Posture::Recumbent => analysis::exposure::BodyPosture::Recumbent,
        }
    }

    /// The posture `text` names (`sitting`, `lying`, `supine` accepted too); `None`
    /// for an empty text (not recorded).
    ///
    /// # Errors
    /// A message listing the accepted names.
    pub fn parse(text: &str) -> Result<Option<Posture>, String> {
        let text = text.trim().to_ascii_lowercase();
        Ok(Some(match text.as_str() {
            "" => return Ok(None),
            "standing" | "stand" => Posture::Standing,
            "seated" | "sitting" | "sit" => Posture::Seated,
            "recumbent" | "lying" | "supine" | "prone" => Posture::Recumbent,
            _ => {
                return Err(format!(
                    "unknown posture {text:?}: one of {}, or empty (not recorded); \
                     a joint angle or a task belongs in condition",
                    names(Posture::ALL.iter().map(|p| p.as_str()))
                ));
            }
        }))
    }
}

/// What an exposure of a stream defaults to and must say, from its placement and its
/// session's posture ([`exposure_defaults`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExposureDefaults {
    /// The kind when the request names none.
    pub kind: ExposureKind,
    /// Warnings the document carries.
    pub warnings: Vec<Warning>,
    /// The session's posture when recorded: whole-body documents then carry ISO
    /// 2631-1's health guidance and comfort for it.
    pub posture: Option<Posture>,
    /// The axes (x, y, z) the record measured (all three but for a professional
    /// chain's file of fewer): a document of fewer carries a warning.
    pub measured_axes: [bool; 3],
}

/// The defaults of an exposure of a stream at `placement` (its stored text) in a
/// session of `posture` (its stored text).
pub fn exposure_defaults(placement: &str, posture: &str) -> ExposureDefaults {
    let found = Placement::find(placement);
    let mut warnings = Vec::new();
    match found {
        Some(p) if p.role == Body => warnings.push(Warning {
            code: WarningCode::BodyPlacement,
            message: format!(
                "the sensor is on the body ({}): this is the vibration the body transmits \
                 there, not an exposure; ISO 5349-1 measures hand-arm exposure at the \
                 hand–handle interface, ISO 2631-1 whole-body exposure at the supporting \
                 surface",
                p.name
            ),
        }),
        Some(_) => {}
        None => warnings.push(Warning {
            code: WarningCode::UnknownPlacement,
            message: format!(
                "placement {placement:?} is not one of the known placements: whether it \
                 measures an exposure is not known"
            ),
        }),
    }
    if Posture::parse(posture) == Ok(Some(Posture::Recumbent)) {
        warnings.push(Warning {
            code: WarningCode::RecumbentNoHealthGuidance,
            message: "the subject is recumbent: ISO 2631-1 gives no health guidance for \
                      recumbent persons; a whole-body A(8) shown uses the seated health \
                      factors, for information only"
                .to_string(),
        });
    }
    ExposureDefaults {
        kind: found.map_or(HandArm, |p| p.default_kind),
        warnings,
        posture: Posture::parse(posture).ok().flatten(),
        measured_axes: [true; 3],
    }
}

impl ExposureDefaults {
    /// The same defaults for a record that measured `axes` (x, y, z) only.
    pub fn with_measured_axes(mut self, axes: [bool; 3]) -> Self {
        self.measured_axes = axes;
        self
    }

    /// The warnings for an exposure computed as `kind` (asked, or defaulted).
    pub fn warnings_for(&self, kind: ExposureKind) -> Vec<Warning> {
        self.warnings
            .iter()
            .filter(|w| kind == WholeBody || w.code != WarningCode::RecumbentNoHealthGuidance)
            .cloned()
            .collect()
    }

    /// `exposure` with what its placement and posture add: their warnings and, for a
    /// whole-body document of a known posture not measured on the body, ISO
    /// 2631-1's guidance.
    ///
    /// # Errors
    /// [`analysis::Error`] for a document whose values are not finite.
    pub fn apply(
        &self,
        mut exposure: analysis::exposure::ExposureAssessment,
    ) -> Result<analysis::exposure::ExposureAssessment, analysis::Error> {
        exposure.warnings.extend(self.warnings_for(exposure.kind));
        exposure
            .warnings
            .extend(analysis::exposure::assessment::axes_not_measured(
                exposure.kind,
                self.measured_axes,
            ));
        // A sensor on the body measures transmission: no guidance on an exposure.
        let on_body = self
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::BodyPlacement);
        if let (Some(posture), false) = (self.posture, on_body) {
            exposure.guidance = analysis::exposure::whole_body_guidance(&exposure, posture.body())?;
        }

        Ok(exposure)
    }
}

/// True when `placement` (its stored text) is on the body: it measures what the body
/// transmits there, not an exposure (a report's headline, shocks and dose leave it out).
pub fn on_body(placement: &str) -> bool {
    Placement::find(placement).is_some_and(|p| p.role == Body)
}

/// The exposure kind of a session whose streams are at `placements`: that of its
/// first source placement (a handle: hand-arm; a seat, floor, deck or platform:
/// whole-body), hand-arm when it has none.
pub fn session_kind<'a>(placements: impl IntoIterator<Item = &'a str>) -> ExposureKind {
    placements
        .into_iter()
        .filter_map(Placement::find)
        .find(|p| p.role == Source)
        .map_or(HandArm, |p| p.default_kind)
}

fn names<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names.collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_the_upload_page_offered_is_a_placement() {
        for (old, new) in [
            ("drill", "handle"),
            ("handle", "handle"),
            ("hand", "hand"),
            ("wrist", "wrist"),
            ("elbow", "elbow"),
            ("shoulder", "shoulder"),
            ("knee", "knee"),
            ("hip", "hip"),
            ("seat", "seat"),
            ("scooter", "deck"),
            ("ankle", "ankle"),
            (" Deck ", "deck"),
        ] {
            assert_eq!(Placement::find(old).map(|p| p.name), Some(new), "{old}");
        }
        let err = Placement::parse("elbow_left").unwrap_err();
        assert!(
            err.contains("handle, seat") && err.contains("scooter"),
            "{err}"
        );
    }

    #[test]
    fn names_and_aliases_are_unique() {
        let mut all: Vec<&str> = PLACEMENTS
            .iter()
            .flat_map(|p| std::iter::once(p.name).chain(p.aliases.iter().copied()))
            .collect();
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
    }

    #[test]
    fn the_kind_defaults_from_the_placement_and_body_placements_say_so() {
        let handle = exposure_defaults("drill", "standing");
        assert_eq!((handle.kind, handle.warnings.len()), (HandArm, 0));
        let deck = exposure_defaults("deck", "standing");
        assert_eq!((deck.kind, deck.warnings.len()), (WholeBody, 0));
        let seat = exposure_defaults("seat", "");
        assert_eq!(seat.kind, WholeBody);
        let elbow = exposure_defaults("elbow", "standing");
        assert_eq!(elbow.kind, HandArm);
        assert_eq!(elbow.warnings[0].code, WarningCode::BodyPlacement);
        let knee = exposure_defaults("knee", "standing");
        assert_eq!(knee.kind, WholeBody);
        let lying = exposure_defaults("platform", "recumbent");
        assert_eq!(lying.warnings_for(WholeBody).len(), 1);
        assert!(lying.warnings_for(HandArm).is_empty());
        assert_eq!(
            exposure_defaults("bench_rig", "").warnings[0].code,
            WarningCode::UnknownPlacement
        );
    }

    #[test]
    fn a_session_takes_its_kind_from_its_source() {
        assert_eq!(session_kind(["knee", "scooter"]), WholeBody);
        assert_eq!(session_kind(["elbow", "drill", "knee"]), HandArm);
        assert_eq!(session_kind(["knee"]), HandArm);
    }

    #[test]
    fn postures_are_a_closed_set() {
        assert_eq!(Posture::parse("sitting"), Ok(Some(Posture::Seated)));
        assert_eq!(Posture::parse(""), Ok(None));
        assert!(
            Posture::parse("elbow_90")
                .unwrap_err()
                .contains("condition")
        );
    }
}
