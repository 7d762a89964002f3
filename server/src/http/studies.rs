//! Studies and their members.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::{AppJson, AppQuery};
use super::{Paged, text_field};
use crate::error::{ApiError, ApiResult, Problem};
use analysis::exposure::UncertaintyBudget;

use crate::auth::Principal;
use crate::auth::access::{self, Need};
use crate::db::{
    self, Page,
    studies::{Member, Study},
};
use crate::domain::{Role, StudyRole};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_studies, create_study))
        .routes(routes!(get_study, update_study, delete_study))
        .routes(routes!(list_members, add_member))
        .routes(routes!(remove_member))
}

/// A new study.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateStudy {
    /// Unique name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The laboratory's measurement uncertainty budget (ISO 5349-2 clause 7), if any.
    pub uncertainty_budget: Option<UncertaintyBudget>,
}

/// Changes to a study.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UpdateStudy {
    /// New name.
    pub name: Option<String>,
    /// New description.
    pub description: Option<String>,
    /// New uncertainty budget; `null` removes it, leaving it out keeps it.
    #[serde(default, deserialize_with = "present")]
    #[schema(value_type = Option<UncertaintyBudget>)]
    pub uncertainty_budget: Option<Option<UncertaintyBudget>>,
}

/// A field that is present (`null` included) is `Some`; a missing one stays `None`.
fn present<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(deserializer).map(Some)
}

/// A budget as a study keeps it: valid, or a 422 naming its field.
fn checked_budget(budget: Option<&UncertaintyBudget>) -> ApiResult<Option<&UncertaintyBudget>> {
    if let Some(b) = budget {
        b.check().map_err(|e| {
            let field = format!("uncertainty_budget.{}", e.field());
            ApiError::from(e).with_field(field)
        })?;
    }
    Ok(budget)
}

/// A study with its members.
#[derive(Debug, Serialize, ToSchema)]
pub struct StudyDetail {
    /// The study.
    #[serde(flatten)]
    pub study: Study,
    /// Its members.
    pub members: Vec<Member>,
}

/// A new member.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AddMember {
    /// The user to add.
    pub user_id: i64,
    /// Their role in the study.
    pub role: StudyRole,
}

/// Studies you can see (all, for an admin).
#[utoipa::path(get, path = "/api/v1/studies", tag = "studies", params(Page),
    responses((status = 200, body = Paged<Study>), (status = 401, body = Problem)))]
async fn list_studies(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(page): AppQuery<Page>,
) -> ApiResult<Json<Paged<Study>>> {
    let (items, total) = db::studies::list_visible(
        &state.db,
        principal.user_id,
        principal.is_admin(),
        page.limit(),
        page.offset(),
    )
    .await?;
    Ok(Json(Paged::new(items, total, &page)))
}

/// Creates a study (admin or researcher); a researcher creator becomes its first member.
#[utoipa::path(post, path = "/api/v1/studies", tag = "studies", request_body = CreateStudy,
    responses((status = 201, body = Study), (status = 403, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn create_study(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<CreateStudy>,
) -> ApiResult<(StatusCode, Json<Study>)> {
    access::require_researcher(&principal)?;
    let name = text_field("name", &req.name, 1, 200)?;
    let description = text_field("description", &req.description, 0, 10_000)?;
    let budget = checked_budget(req.uncertainty_budget.as_ref())?;
    let study = db::studies::create(
        &state.db,
        &name,
        &description,
        principal.user_id,
        principal.role == Role::Researcher,
        budget,
    )
    .await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "study.create",
        &format!("study:{}", study.id),
        &name,
    )
    .await?;
    Ok((StatusCode::CREATED, Json(study)))
}

/// A study and its members.
#[utoipa::path(get, path = "/api/v1/studies/{id}", tag = "studies", params(("id" = i64, Path, description = "Study id")),
    responses((status = 200, body = StudyDetail), (status = 404, body = Problem)))]
async fn get_study(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<StudyDetail>> {
    access::check_study(&state.db, &principal, id, Need::Read, "study").await?;
    let study = db::studies::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("study"))?;
    let members = db::studies::members(&state.db, id).await?;
    Ok(Json(StudyDetail { study, members }))
}

/// Renames or describes a study, or sets (`null`: removes) its uncertainty budget.
#[utoipa::path(patch, path = "/api/v1/studies/{id}", tag = "studies", params(("id" = i64, Path, description = "Study id")),
    request_body = UpdateStudy,
    responses((status = 200, body = Study), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn update_study(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<UpdateStudy>,
) -> ApiResult<Json<Study>> {
    access::check_study(&state.db, &principal, id, Need::Write, "study").await?;
    let name = req
        .name
        .as_deref()
        .map(|n| text_field("name", n, 1, 200))
        .transpose()?;
    let description = req
        .description
        .as_deref()
        .map(|d| text_field("description", d, 0, 10_000))
        .transpose()?;
    let budget = match &req.uncertainty_budget {
        Some(b) => Some(checked_budget(b.as_ref())?),
        None => None,
    };
    let changes = db::studies::StudyChanges {
        name: name.as_deref(),
        description: description.as_deref(),
        budget,
    };
    let study = db::studies::update(&state.db, id, changes)
        .await?
        .ok_or_else(|| ApiError::not_found("study"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "study.update",
        &format!("study:{id}"),
        match &req.uncertainty_budget {
            Some(Some(_)) => "uncertainty budget set",
            Some(None) => "uncertainty budget removed",
            None => "",
        },
    )
    .await?;
    Ok(Json(study))
}

/// Deletes a study with all its subjects, sessions and samples.
#[utoipa::path(delete, path = "/api/v1/studies/{id}", tag = "studies", params(("id" = i64, Path, description = "Study id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_study(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    access::check_study(&state.db, &principal, id, Need::Write, "study").await?;
    db::studies::delete(&state.db, id).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "study.delete",
        &format!("study:{id}"),
        "",
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}

/// The members of a study.
#[utoipa::path(get, path = "/api/v1/studies/{id}/members", tag = "studies", params(("id" = i64, Path, description = "Study id")),
    responses((status = 200, body = Vec<Member>), (status = 404, body = Problem)))]
async fn list_members(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Vec<Member>>> {
    access::check_study(&state.db, &principal, id, Need::Read, "study").await?;
    Ok(Json(db::studies::members(&state.db, id).await?))
}

/// Adds a member (a student account can only be a student member).
#[utoipa::path(post, path = "/api/v1/studies/{id}/members", tag = "studies", params(("id" = i64, Path, description = "Study id")),
    request_body = AddMember,
    responses((status = 201, body = Member), (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn add_member(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<AddMember>,
) -> ApiResult<(StatusCode, Json<Member>)> {
    access::check_study(&state.db, &principal, id, Need::Write, "study").await?;
    let user = db::users::get(&state.db, req.user_id)
        .await?
        .ok_or_else(|| ApiError::validation("user_id", "no such user"))?;
    if user.role == Role::Student && req.role == StudyRole::Researcher {
        return Err(ApiError::validation(
            "role",
            "a student account can only be a student member",
        ));
    }
    let member = db::studies::add_member(&state.db, id, req.user_id, req.role).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "study.member.add",
        &format!("study:{id}"),
        &format!("user:{}", req.user_id),
    )
    .await?;
    Ok((StatusCode::CREATED, Json(member)))
}

/// Removes a member.
#[utoipa::path(delete, path = "/api/v1/studies/{id}/members/{user_id}", tag = "studies",
    params(("id" = i64, Path, description = "Study id"), ("user_id" = i64, Path, description = "User id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn remove_member(
    State(state): State<AppState>,
    principal: Principal,
    Path((id, user_id)): Path<(i64, i64)>,
) -> ApiResult<StatusCode> {
    access::check_study(&state.db, &principal, id, Need::Write, "study").await?;
    if !db::studies::remove_member(&state.db, id, user_id).await? {
        return Err(ApiError::not_found("member"));
    }
    db::audit::record(
        &state.db,
        principal.user_id,
        "study.member.remove",
        &format!("study:{id}"),
        &format!("user:{user_id}"),
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}
