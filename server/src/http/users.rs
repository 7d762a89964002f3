//! User accounts (admin only, but for reading yourself at `/me`).

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Deserialize;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::Paged;
use super::extract::{AppJson, AppQuery};
use crate::auth::{self, Principal, access};
use crate::db::{self, Page, users::User};
use crate::domain::Role;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_users, create_user))
        .routes(routes!(get_user, update_user, delete_user))
}

/// A new account.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateUser {
    /// Unique username: 3–64 characters of letters, digits, `.`, `_`, `-`.
    pub username: String,
    /// At least 10 characters.
    pub password: String,
    /// Platform role.
    pub role: Role,
}

/// Changes to an account.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UpdateUser {
    /// New role.
    pub role: Option<Role>,
    /// New password.
    pub password: Option<String>,
}

fn check_username(username: &str) -> Result<(), ApiError> {
    let ok_len = (3..=64).contains(&username.chars().count());
    let ok_chars = username
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok_len && ok_chars {
        Ok(())
    } else {
        Err(ApiError::validation(
            "username",
            "3–64 characters of letters, digits, '.', '_' or '-'",
        ))
    }
}

/// Lists users (admin).
#[utoipa::path(get, path = "/api/v1/users", tag = "users", params(Page),
    responses((status = 200, body = Paged<User>), (status = 403, body = Problem)))]
async fn list_users(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(page): AppQuery<Page>,
) -> ApiResult<Json<Paged<User>>> {
    access::require_admin(&principal)?;
    let (items, total) = db::users::list(&state.db, page.limit(), page.offset()).await?;
    Ok(Json(Paged::new(items, total, &page)))
}

/// Creates a user (admin).
#[utoipa::path(post, path = "/api/v1/users", tag = "users", request_body = CreateUser,
    responses((status = 201, body = User), (status = 403, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn create_user(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<CreateUser>,
) -> ApiResult<(StatusCode, Json<User>)> {
    access::require_admin(&principal)?;
    check_username(&req.username)?;
    auth::check_password_policy(&req.password)?;
    let password = req.password;
    let hash = state
        .run_cpu(move || auth::hash_password(&password))
        .await??;
    let user = db::users::create(&state.db, &req.username, &hash, req.role).await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "user.create",
        &format!("user:{}", user.id),
        &user.username,
    )
    .await?;
    Ok((StatusCode::CREATED, Json(user)))
}

/// A user (admin, or yourself).
#[utoipa::path(get, path = "/api/v1/users/{id}", tag = "users", params(("id" = i64, Path, description = "User id")),
    responses((status = 200, body = User), (status = 404, body = Problem)))]
async fn get_user(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<User>> {
    if !principal.is_admin() && principal.user_id != id {
        return Err(ApiError::not_found("user"));
    }
    db::users::get(&state.db, id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("user"))
}

/// Changes a user's role or password (admin; anyone may change their own password).
#[utoipa::path(patch, path = "/api/v1/users/{id}", tag = "users", params(("id" = i64, Path, description = "User id")),
    request_body = UpdateUser,
    responses((status = 200, body = User), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn update_user(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<UpdateUser>,
) -> ApiResult<Json<User>> {
    let own_password_only = principal.user_id == id && req.role.is_none();
    if !principal.is_admin() && !own_password_only {
        return Err(if principal.user_id == id {
            ApiError::forbidden("only an admin may change roles")
        } else {
            ApiError::not_found("user")
        });
    }
    let hash = match req.password {
        Some(password) => {
            auth::check_password_policy(&password)?;
            Some(
                state
                    .run_cpu(move || auth::hash_password(&password))
                    .await??,
            )
        }
        None => None,
    };
    let user = db::users::update(&state.db, id, req.role, hash.as_deref())
        .await?
        .ok_or_else(|| ApiError::not_found("user"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "user.update",
        &format!("user:{id}"),
        "",
    )
    .await?;
    Ok(Json(user))
}

/// Deletes a user (admin; not yourself).
#[utoipa::path(delete, path = "/api/v1/users/{id}", tag = "users", params(("id" = i64, Path, description = "User id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_user(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    access::require_admin(&principal)?;
    if principal.user_id == id {
        return Err(ApiError::forbidden("you cannot delete your own account"));
    }
    if !db::users::delete(&state.db, id).await? {
        return Err(ApiError::not_found("user"));
    }
    db::audit::record(
        &state.db,
        principal.user_id,
        "user.delete",
        &format!("user:{id}"),
        "",
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}
