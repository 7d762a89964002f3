//! Streams: one sensor placement in a session.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Deserialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::AppJson;
use super::text_field;
use crate::auth::Principal;
use crate::auth::access::{self, Need};
use crate::db::{
    self,
    streams::{Stream, StreamFields, StreamKind},
};
use crate::domain::Calibration;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(get_stream, update_stream, delete_stream))
        .routes(routes!(list_placements))
}

/// The placements a stream can have and the postures a session can have.
#[derive(Debug, serde::Serialize, ToSchema)]
pub struct PlacementList {
    /// Every placement: name, role (`source`: the exposure; `body`: transmission),
    /// the exposure kind its analyses default to, older names accepted for it.
    pub placements: Vec<crate::placement::Placement>,
    /// Every posture (or empty: not recorded).
    pub postures: Vec<crate::placement::Posture>,
}

/// The closed set of placements, each with its role and default exposure kind, and
/// the postures: what `placement` and `posture` accept.
#[utoipa::path(get, path = "/api/v1/placements", tag = "streams",
    responses((status = 200, body = PlacementList), (status = 401, body = Problem)))]
async fn list_placements(_principal: Principal) -> Json<PlacementList> {
    Json(PlacementList {
        placements: crate::placement::PLACEMENTS.to_vec(),
        postures: crate::placement::Posture::ALL.to_vec(),
    })
}

/// A stream's fields; on create `placement` and `sample_rate_hz` are required.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StreamInput {
    /// Where the sensor sits, one of `GET /placements` (a source: `handle`, `seat`,
    /// `floor`, `deck`, `platform`; or on the body: `hand`, `wrist`, `elbow`, `knee` …);
    /// the older names (`drill`, `scooter` …) are accepted and stored as theirs.
    pub placement: Option<String>,
    /// Tells co-located sensors at one placement apart (e.g. `arduino`, `reference`):
    /// ASCII letters, digits, `-`, `_`, at most 32, unique per session and placement;
    /// `""` or `null` removes it.
    #[serde(default, deserialize_with = "super::sensors::double_option")]
    pub label: Option<Option<String>>,
    /// The registered sensor used.
    pub sensor_id: Option<i64>,
    /// Nominal sample rate (Hz, 0 < fs ≤ 100 000).
    pub sample_rate_hz: Option<f64>,
    /// How the sensor axes map onto the body.
    pub axis_orientation: Option<String>,
    /// The calibration applied to the stored raw samples on read (`null` clears it);
    /// without it, the sensor's is taken when the first samples are stored.
    #[serde(default, deserialize_with = "super::sensors::double_option")]
    #[schema(value_type = Option<Calibration>)]
    pub calibration: Option<Option<Calibration>>,
    /// `samples` (the default: an accelerometer's signal) or `logged_values` (a
    /// human-vibration meter's per-interval export, `POST /streams/{id}/logged-values`);
    /// set on create only.
    pub kind: Option<StreamKind>,
}

impl StreamInput {
    /// Applies the given fields onto `current` (or a blank stream), validating each.
    pub async fn apply(
        self,
        state: &AppState,
        current: Option<&Stream>,
    ) -> Result<StreamFields, ApiError> {
        let mut f = match current {
            Some(s) => StreamFields {
                placement: s.placement.clone(),
                label: s.label.clone().unwrap_or_default(),
                sensor_id: s.sensor_id,
                sample_rate_hz: s.sample_rate_hz,
                axis_orientation: s.axis_orientation.clone(),
                calibration: s.calibration.as_ref().map(|j| j.0.clone()),
                kind: s.kind,
            },
            None => StreamFields {
                placement: String::new(),
                label: String::new(),
                sensor_id: None,
                sample_rate_hz: 0.0,
                axis_orientation: String::new(),
                calibration: None,
                kind: StreamKind::Samples,
            },
        };
        if let Some(kind) = self.kind {
            if current.is_some_and(|s| s.kind != kind) {
                return Err(ApiError::validation(
                    "kind",
                    "a stream's kind is set when it is created and cannot change",
                ));
            }
            f.kind = kind;
        }
        if let Some(p) = self.placement {
            let p = text_field("placement", &p, 1, 32)?;
            let placement = crate::placement::Placement::parse(&p)
                .map_err(|m| ApiError::validation("placement", m))?;
            f.placement = placement.name.to_string();
        }
        if let Some(label) = self.label {
            f.label = crate::domain::stream_label(label.as_deref().unwrap_or_default())?;
        }
        if let Some(id) = self.sensor_id {
            if db::sensors::get(&state.db, id).await?.is_none() {
                return Err(ApiError::validation("sensor_id", "no such sensor"));
            }
            f.sensor_id = Some(id);
        }
        if let Some(fs) = self.sample_rate_hz {
            if !(fs.is_finite() && fs > 0.0 && fs <= 100_000.0) {
                return Err(ApiError::validation(
                    "sample_rate_hz",
                    "must be between 0 and 100000 Hz",
                ));
            }
            f.sample_rate_hz = fs;
        }
        if let Some(a) = self.axis_orientation {
            f.axis_orientation = text_field("axis_orientation", &a, 0, 200)?;
        }
        if let Some(calibration) = self.calibration {
            if let Some(c) = &calibration {
                c.validate().map_err(|(f, m)| ApiError::validation(f, m))?;
            }
            f.calibration = calibration;
        }
        Ok(f)
    }
}

/// Stream `stream_id` of session `session_id`, the caller having been let into the
/// session; a stream of another session is as unknown as a missing one.
///
/// # Errors
/// 422 naming `field` when the session has no such stream.
pub async fn session_stream(
    state: &AppState,
    session_id: i64,
    field: &'static str,
    stream_id: i64,
) -> Result<Stream, ApiError> {
    db::streams::get(&state.db, stream_id)
        .await?
        .filter(|s| s.session_id == session_id)
        .ok_or_else(|| ApiError::validation(field, "no such stream in this session"))
}

/// Loads a stream the caller may access with `need`.
pub async fn authorized_stream(
    state: &AppState,
    principal: &Principal,
    id: i64,
    need: Need,
) -> ApiResult<Stream> {
    let stream = db::streams::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("stream"))?;
    access::check_study(&state.db, principal, stream.study_id, need, "stream").await?;
    Ok(stream)
}

/// A stream, with its stored sample count and time span.
#[utoipa::path(get, path = "/api/v1/streams/{id}", tag = "streams", params(("id" = i64, Path, description = "Stream id")),
    responses((status = 200, body = Stream), (status = 404, body = Problem)))]
async fn get_stream(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Stream>> {
    Ok(Json(
        authorized_stream(&state, &principal, id, Need::Read).await?,
    ))
}

/// Changes a stream's placement, sensor, nominal rate, orientation or the calibration applied
/// to its stored samples (re-calibrating stored data: analyses are recomputed).
#[utoipa::path(patch, path = "/api/v1/streams/{id}", tag = "streams", params(("id" = i64, Path, description = "Stream id")),
    request_body = StreamInput,
    responses((status = 200, body = Stream), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn update_stream(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<StreamInput>,
) -> ApiResult<Json<Stream>> {
    let current = authorized_stream(&state, &principal, id, Need::Write).await?;
    let fields = req.apply(&state, Some(&current)).await?;
    let stream = db::streams::update(&state.db, id, &fields)
        .await?
        .ok_or_else(|| ApiError::not_found("stream"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "stream.update",
        &format!("stream:{id}"),
        "",
    )
    .await?;
    Ok(Json(stream))
}

/// Deletes a stream and its samples.
#[utoipa::path(delete, path = "/api/v1/streams/{id}", tag = "streams", params(("id" = i64, Path, description = "Stream id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_stream(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    authorized_stream(&state, &principal, id, Need::Write).await?;
    db::streams::delete(&state.db, id).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "stream.delete",
        &format!("stream:{id}"),
        "",
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}
