//! Subjects: pseudonymous list, anthropometry, consent; erasure and export.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::{AppJson, AppQuery};
use super::{Paged, text_field};
use crate::auth::Principal;
use crate::auth::access::{self, Need};
use crate::db::{
    self, Page,
    sessions::Session,
    streams::Stream,
    subjects::{Subject, SubjectFields},
};
use crate::domain::{Anthropometry, Consent, Handedness, Sex};
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_subjects, create_subject))
        .routes(routes!(get_subject, update_subject, delete_subject))
        .routes(routes!(export_subject))
}

/// A subject's fields; on create `study_id` and `code` are required, on update every
/// field given replaces the stored one.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SubjectInput {
    /// The study (create only).
    pub study_id: Option<i64>,
    /// Pseudonymous code, unique in the study: 1–32 characters, no spaces at the ends.
    pub code: Option<String>,
    /// Sex.
    pub sex: Option<Sex>,
    /// Age in years (0–120).
    pub age_years: Option<i64>,
    /// Year of birth (1900–this year).
    pub birth_year: Option<i64>,
    /// Body mass (kg, 1–400).
    pub body_mass_kg: Option<f64>,
    /// Stature (m, 0.3–2.5).
    pub height_m: Option<f64>,
    /// Handedness.
    pub handedness: Option<Handedness>,
    /// Segment anthropometry.
    pub anthropometry: Option<Anthropometry>,
    /// Consent record.
    pub consent: Option<Consent>,
    /// Free text; no identifying details.
    pub notes: Option<String>,
}

impl SubjectInput {
    /// Applies the given fields onto `base`, validating each.
    fn apply(self, mut base: SubjectFields) -> Result<SubjectFields, ApiError> {
        if let Some(code) = self.code {
            base.code = text_field("code", &code, 1, 32)?;
        }
        if let Some(sex) = self.sex {
            base.sex = Some(sex);
        }
        if let Some(age) = self.age_years {
            if !(0..=120).contains(&age) {
                return Err(ApiError::validation(
                    "age_years",
                    "must be between 0 and 120",
                ));
            }
            base.age_years = Some(age);
        }
        if let Some(year) = self.birth_year {
            let this_year = chrono::Datelike::year(&chrono::Utc::now()) as i64;
            if !(1900..=this_year).contains(&year) {
                return Err(ApiError::validation(
                    "birth_year",
                    format!("must be between 1900 and {this_year}"),
                ));
            }
            base.birth_year = Some(year);
        }
        if let Some(mass) = self.body_mass_kg {
            if !(mass.is_finite() && (1.0..=400.0).contains(&mass)) {
                return Err(ApiError::validation(
                    "body_mass_kg",
                    "must be between 1 and 400 kg",
                ));
            }
            base.body_mass_kg = Some(mass);
        }
        if let Some(height) = self.height_m {
            if !(height.is_finite() && (0.3..=2.5).contains(&height)) {
                return Err(ApiError::validation(
                    "height_m",
                    "must be between 0.3 and 2.5 m",
                ));
            }
            base.height_m = Some(height);
        }
        if let Some(h) = self.handedness {
            base.handedness = Some(h);
        }
        if let Some(a) = self.anthropometry {
            a.validate()
                .map_err(|(field, msg)| ApiError::validation(field, msg))?;
            base.anthropometry = a;
        }
        if let Some(c) = self.consent {
            if let Some(r) = &c.ethics_reference {
                text_field("consent.ethics_reference", r, 0, 200)?;
            }
            if let Some(s) = &c.scope {
                text_field("consent.scope", s, 0, 2000)?;
            }
            base.consent = c;
        }
        if let Some(notes) = self.notes {
            base.notes = text_field("notes", &notes, 0, 10_000)?;
        }
        Ok(base)
    }
}

/// Filters of the subject list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SubjectQuery {
    /// Only this study.
    pub study_id: Option<i64>,
    /// Page size.
    pub limit: Option<i64>,
    /// Items to skip.
    pub offset: Option<i64>,
}

/// Everything held about a subject (right of access): the record, sessions, streams.
#[derive(Debug, Serialize, ToSchema)]
pub struct SubjectExport {
    /// The subject.
    pub subject: Subject,
    /// Their sessions.
    pub sessions: Vec<Session>,
    /// The streams of those sessions (samples are downloadable per stream).
    pub streams: Vec<Stream>,
    /// Where to download each stream's samples.
    pub sample_urls: Vec<String>,
    /// When the export was made.
    pub exported_at: chrono::DateTime<chrono::Utc>,
}

/// Loads a subject the caller may access with `need`.
pub async fn authorized_subject(
    state: &AppState,
    principal: &Principal,
    id: i64,
    need: Need,
) -> ApiResult<Subject> {
    let subject = db::subjects::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("subject"))?;
    access::check_study(&state.db, principal, subject.study_id, need, "subject").await?;
    Ok(subject)
}

/// Subjects you can see, by study and code.
#[utoipa::path(get, path = "/api/v1/subjects", tag = "subjects", params(SubjectQuery),
    responses((status = 200, body = Paged<Subject>), (status = 401, body = Problem)))]
async fn list_subjects(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(q): AppQuery<SubjectQuery>,
) -> ApiResult<Json<Paged<Subject>>> {
    let page = Page {
        limit: q.limit,
        offset: q.offset,
    };
    let (items, total) = db::subjects::list_visible(
        &state.db,
        principal.user_id,
        principal.is_admin(),
        q.study_id,
        page.limit(),
        page.offset(),
    )
    .await?;
    Ok(Json(Paged::new(items, total, &page)))
}

/// Creates a subject in a study.
#[utoipa::path(post, path = "/api/v1/subjects", tag = "subjects", request_body = SubjectInput,
    responses((status = 201, body = Subject), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn create_subject(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<SubjectInput>,
) -> ApiResult<(StatusCode, Json<Subject>)> {
    let study_id = req
        .study_id
        .ok_or_else(|| ApiError::validation("study_id", "required"))?;
    if req.code.is_none() {
        return Err(ApiError::validation("code", "required"));
    }
    access::check_study(&state.db, &principal, study_id, Need::Write, "study").await?;
    let fields = req.apply(SubjectFields::default())?;
    let subject = db::subjects::create(&state.db, study_id, &fields).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "subject.create",
        &format!("subject:{}", subject.id),
        "",
    )
    .await?;
    Ok((StatusCode::CREATED, Json(subject)))
}

/// A subject.
#[utoipa::path(get, path = "/api/v1/subjects/{id}", tag = "subjects", params(("id" = i64, Path, description = "Subject id")),
    responses((status = 200, body = Subject), (status = 404, body = Problem)))]
async fn get_subject(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Subject>> {
    Ok(Json(
        authorized_subject(&state, &principal, id, Need::Read).await?,
    ))
}

/// Changes a subject: every field given replaces the stored one.
#[utoipa::path(patch, path = "/api/v1/subjects/{id}", tag = "subjects", params(("id" = i64, Path, description = "Subject id")),
    request_body = SubjectInput,
    responses((status = 200, body = Subject), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn update_subject(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<SubjectInput>,
) -> ApiResult<Json<Subject>> {
    let current = authorized_subject(&state, &principal, id, Need::Write).await?;
    if req.study_id.is_some_and(|s| s != current.study_id) {
        return Err(ApiError::validation(
            "study_id",
            "a subject cannot move to another study",
        ));
    }
    let fields = req.apply(current.into())?;
    let subject = db::subjects::update(&state.db, id, &fields)
        .await?
        .ok_or_else(|| ApiError::not_found("subject"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "subject.update",
        &format!("subject:{id}"),
        "",
    )
    .await?;
    Ok(Json(subject))
}

/// Erases a subject with all their sessions, streams, samples and analyses (right to erasure).
#[utoipa::path(delete, path = "/api/v1/subjects/{id}", tag = "subjects", params(("id" = i64, Path, description = "Subject id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_subject(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    let subject = authorized_subject(&state, &principal, id, Need::Write).await?;
    db::subjects::delete(&state.db, id).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "subject.erase",
        &format!("subject:{id}"),
        &format!("study:{}", subject.study_id),
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}

/// Everything held about a subject, as one JSON document (right of access).
#[utoipa::path(get, path = "/api/v1/subjects/{id}/export", tag = "subjects", params(("id" = i64, Path, description = "Subject id")),
    responses((status = 200, body = SubjectExport), (status = 404, body = Problem)))]
async fn export_subject(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<SubjectExport>> {
    let subject = authorized_subject(&state, &principal, id, Need::Read).await?;
    let filter = db::sessions::SessionFilter {
        subject_id: Some(id),
        ..Default::default()
    };
    // Access to the subject (and so to all their sessions) was checked above.
    let (sessions, _) =
        db::sessions::list_visible(&state.db, principal.user_id, true, &filter, i64::MAX, 0)
            .await?;
    let mut streams = Vec::new();
    for session in &sessions {
        streams.extend(db::streams::list_for_session(&state.db, session.id).await?);
    }
    let sample_urls = streams
        .iter()
        .map(|s| format!("/api/v1/streams/{}/samples?format=csv", s.id))
        .collect();
    Ok(Json(SubjectExport {
        subject,
        sessions,
        streams,
        sample_urls,
        exported_at: db::now(),
    }))
}
