//! Measurement sessions and their streams.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use chrono::{DateTime, Utc};
use serde::Deserialize;
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::{AppJson, AppQuery};
use super::streams::StreamInput;
use super::{Paged, text_field};
use crate::auth::Principal;
use crate::auth::access::{self, Need};
use crate::db::{
    self, Page,
    sessions::{Session, SessionFields, SessionFilter},
    streams::Stream,
};
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_sessions, create_session))
        .routes(routes!(get_session, update_session, delete_session))
        .routes(routes!(list_streams, create_stream))
}

/// A session's fields; on create `subject_id` and `activity` are required.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SessionInput {
    /// The subject (create only).
    pub subject_id: Option<i64>,
    /// What the subject did, e.g. `drill`, `scooter`.
    pub activity: Option<String>,
    /// Condition, e.g. `empty`, `wood`, `concrete`, `with_damping`.
    pub condition: Option<String>,
    /// Posture: `standing`, `seated`, `recumbent` (`sitting`, `lying` accepted), or
    /// empty (not recorded). A joint angle or a task belongs in `condition`. It
    /// selects the whole-body guidance (no health verdict for a recumbent subject).
    pub posture: Option<String>,
    /// Location, e.g. `lab`, `route_1`.
    pub location: Option<String>,
    /// Start time (RFC 3339).
    pub started_at: Option<DateTime<Utc>>,
    /// Free text.
    pub notes: Option<String>,
}

impl SessionInput {
    fn apply(self, mut f: SessionFields) -> Result<SessionFields, ApiError> {
        if let Some(v) = self.activity {
            f.activity = text_field("activity", &v, 1, 64)?;
        }
        if let Some(v) = self.condition {
            f.condition = text_field("condition", &v, 0, 64)?;
        }
        if let Some(v) = self.posture {
            f.posture = crate::placement::Posture::parse(&v)
                .map_err(|m| ApiError::validation("posture", m))?
                .map_or("", |p| p.as_str())
                .to_string();
        }
        if let Some(v) = self.location {
            f.location = text_field("location", &v, 0, 200)?;
        }
        if let Some(v) = self.started_at {
            f.started_at = Some(v);
        }
        if let Some(v) = self.notes {
            f.notes = text_field("notes", &v, 0, 10_000)?;
        }
        Ok(f)
    }
}

/// Filters of the session list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SessionQuery {
    /// Only this study.
    pub study_id: Option<i64>,
    /// Only this subject.
    pub subject_id: Option<i64>,
    /// Only activities containing this text, case-insensitive (`dri` finds `drill`).
    pub activity: Option<String>,
    /// Started at or after (RFC 3339).
    pub started_from: Option<DateTime<Utc>>,
    /// Started before (RFC 3339).
    pub started_to: Option<DateTime<Utc>>,
    /// Page size.
    pub limit: Option<i64>,
    /// Items to skip.
    pub offset: Option<i64>,
}

/// Loads a session the caller may access with `need`.
pub async fn authorized_session(
    state: &AppState,
    principal: &Principal,
    id: i64,
    need: Need,
) -> ApiResult<Session> {
    let session = db::sessions::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("session"))?;
    access::check_study(&state.db, principal, session.study_id, need, "session").await?;
    Ok(session)
}

/// Sessions you can see, filtered, newest first.
#[utoipa::path(get, path = "/api/v1/sessions", tag = "sessions", params(SessionQuery),
    responses((status = 200, body = Paged<Session>), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn list_sessions(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(q): AppQuery<SessionQuery>,
) -> ApiResult<Json<Paged<Session>>> {
    let page = Page {
        limit: q.limit,
        offset: q.offset,
    };
    let filter = SessionFilter {
        study_id: q.study_id,
        subject_id: q.subject_id,
        activity: q.activity,
        started_from: q.started_from,
        started_to: q.started_to,
    };
    let (items, total) = db::sessions::list_visible(
        &state.db,
        principal.user_id,
        principal.is_admin(),
        &filter,
        page.limit(),
        page.offset(),
    )
    .await?;
    Ok(Json(Paged::new(items, total, &page)))
}

/// Creates a session for a subject.
#[utoipa::path(post, path = "/api/v1/sessions", tag = "sessions", request_body = SessionInput,
    responses((status = 201, body = Session), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn create_session(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<SessionInput>,
) -> ApiResult<(StatusCode, Json<Session>)> {
    let subject_id = req
        .subject_id
        .ok_or_else(|| ApiError::validation("subject_id", "required"))?;
    if req.activity.is_none() {
        return Err(ApiError::validation("activity", "required"));
    }
    super::subjects::authorized_subject(&state, &principal, subject_id, Need::Write).await?;
    let fields = req.apply(SessionFields::default())?;
    let session = db::sessions::create(&state.db, subject_id, &fields).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "session.create",
        &format!("session:{}", session.id),
        "",
    )
    .await?;
    Ok((StatusCode::CREATED, Json(session)))
}

/// A session.
#[utoipa::path(get, path = "/api/v1/sessions/{id}", tag = "sessions", params(("id" = i64, Path, description = "Session id")),
    responses((status = 200, body = Session), (status = 404, body = Problem)))]
async fn get_session(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Session>> {
    Ok(Json(
        authorized_session(&state, &principal, id, Need::Read).await?,
    ))
}

/// Changes a session.
#[utoipa::path(patch, path = "/api/v1/sessions/{id}", tag = "sessions", params(("id" = i64, Path, description = "Session id")),
    request_body = SessionInput,
    responses((status = 200, body = Session), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn update_session(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<SessionInput>,
) -> ApiResult<Json<Session>> {
    let current = authorized_session(&state, &principal, id, Need::Write).await?;
    if req.subject_id.is_some_and(|s| s != current.subject_id) {
        return Err(ApiError::validation(
            "subject_id",
            "a session cannot move to another subject",
        ));
    }
    let base = SessionFields {
        activity: current.activity,
        condition: current.condition,
        posture: current.posture,
        location: current.location,
        started_at: current.started_at,
        notes: current.notes,
    };
    let fields = req.apply(base)?;
    let session = db::sessions::update(&state.db, id, &fields)
        .await?
        .ok_or_else(|| ApiError::not_found("session"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "session.update",
        &format!("session:{id}"),
        "",
    )
    .await?;
    Ok(Json(session))
}

/// Deletes a session with its streams and samples.
#[utoipa::path(delete, path = "/api/v1/sessions/{id}", tag = "sessions", params(("id" = i64, Path, description = "Session id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_session(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    authorized_session(&state, &principal, id, Need::Write).await?;
    db::sessions::delete(&state.db, id).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "session.delete",
        &format!("session:{id}"),
        "",
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}

/// The streams of a session.
#[utoipa::path(get, path = "/api/v1/sessions/{id}/streams", tag = "sessions", params(("id" = i64, Path, description = "Session id")),
    responses((status = 200, body = Vec<Stream>), (status = 404, body = Problem)))]
async fn list_streams(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Vec<Stream>>> {
    authorized_session(&state, &principal, id, Need::Read).await?;
    Ok(Json(db::streams::list_for_session(&state.db, id).await?))
}

/// Adds a stream (one sensor placement) to a session.
#[utoipa::path(post, path = "/api/v1/sessions/{id}/streams", tag = "sessions", params(("id" = i64, Path, description = "Session id")),
    request_body = StreamInput,
    responses((status = 201, body = Stream), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn create_stream(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<StreamInput>,
) -> ApiResult<(StatusCode, Json<Stream>)> {
    authorized_session(&state, &principal, id, Need::Write).await?;
    if req.placement.is_none() {
        return Err(ApiError::validation("placement", "required"));
    }
    if req.sample_rate_hz.is_none() {
        return Err(ApiError::validation("sample_rate_hz", "required"));
    }
    let fields = req.apply(&state, None).await?;
    let stream = db::streams::create(&state.db, id, &fields).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "stream.create",
        &format!("stream:{}", stream.id),
        "",
    )
    .await?;
    Ok((StatusCode::CREATED, Json(stream)))
}
