//! Sign in and out (cookie sessions), `/me`, and API tokens.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::AppJson;
use crate::auth::{self, Principal, SESSION_COOKIE, SESSION_HOURS};
use crate::db::{
    self,
    users::{Token, User},
};
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(login))
        .routes(routes!(logout))
        .routes(routes!(me))
        .routes(routes!(list_tokens, create_token))
        .routes(routes!(revoke_token))
}

/// Credentials for signing in.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoginRequest {
    /// Username.
    pub username: String,
    /// Password.
    pub password: String,
}

/// Signs in: sets the `HttpOnly`, `SameSite=Strict` session cookie and returns the user.
#[utoipa::path(post, path = "/api/v1/auth/login", tag = "auth", request_body = LoginRequest,
    responses((status = 200, body = User), (status = 401, body = Problem), (status = 429, body = Problem)))]
async fn login(
    State(state): State<AppState>,
    AppJson(req): AppJson<LoginRequest>,
) -> ApiResult<Response> {
    if !state.login_limiter.allow(&req.username) {
        return Err(ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            crate::error::ErrorCode::RateLimited,
            "too many failed sign-in attempts; wait a minute",
        ));
    }
    let found = db::users::credentials(&state.db, &req.username).await?;
    let password = req.password;
    // Verify against a dummy hash when the user does not exist, so timing does not reveal usernames.
    let (user, hash) = match found {
        Some((user, hash)) => (Some(user), hash),
        None => (None, state.dummy_hash.as_ref().clone()),
    };
    let ok = state
        .run_cpu(move || auth::verify_password(&password, &hash))
        .await?;
    let Some(user) = user.filter(|_| ok) else {
        state.login_limiter.failed(&req.username);
        return Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            crate::error::ErrorCode::InvalidCredentials,
            "wrong username or password",
        ));
    };
    state.login_limiter.succeeded(&req.username);
    let secret = auth::new_secret("vls_");
    let expires = db::now() + chrono::Duration::hours(SESSION_HOURS);
    db::users::create_session(&state.db, user.id, &auth::secret_hash(&secret), expires).await?;
    let cookie = format!(
        "{SESSION_COOKIE}={secret}; HttpOnly; SameSite=Strict; Path=/; Max-Age={}",
        SESSION_HOURS * 3600
    );
    let mut response = Json(user).into_response();
    response.headers_mut().insert(
        header::SET_COOKIE,
        HeaderValue::from_str(&cookie).map_err(ApiError::internal)?,
    );
    Ok(response)
}

/// Signs out: ends the session and clears the cookie.
#[utoipa::path(post, path = "/api/v1/auth/logout", tag = "auth", responses((status = 204)))]
async fn logout(State(state): State<AppState>, headers: HeaderMap) -> ApiResult<Response> {
    let cookie = headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == SESSION_COOKIE)
        .map(|(_, v)| v.to_string());
    if let Some(secret) = cookie {
        db::users::delete_session(&state.db, &auth::secret_hash(&secret)).await?;
    }
    let mut response = StatusCode::NO_CONTENT.into_response();
    response.headers_mut().insert(
        header::SET_COOKIE,
        HeaderValue::from_static("vibrolab_session=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0"),
    );
    Ok(response)
}

/// The signed-in user.
#[utoipa::path(get, path = "/api/v1/me", tag = "auth",
    responses((status = 200, body = User), (status = 401, body = Problem)))]
async fn me(State(state): State<AppState>, principal: Principal) -> ApiResult<Json<User>> {
    db::users::get(&state.db, principal.user_id)
        .await?
        .map(Json)
        .ok_or_else(ApiError::unauthenticated)
}

/// A new token's label.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateToken {
    /// What the token is for (e.g. "my script").
    pub name: String,
}

/// A new token: the secret is in `token`, shown this once and stored only hashed.
#[derive(Debug, Serialize, ToSchema)]
pub struct CreatedToken {
    /// Token id (to revoke it).
    pub id: i64,
    /// The label.
    pub name: String,
    /// The secret: send as `Authorization: Bearer <token>`.
    pub token: String,
}

/// Your API tokens (metadata only).
#[utoipa::path(get, path = "/api/v1/tokens", tag = "auth",
    responses((status = 200, body = Vec<Token>), (status = 401, body = Problem)))]
async fn list_tokens(
    State(state): State<AppState>,
    principal: Principal,
) -> ApiResult<Json<Vec<Token>>> {
    Ok(Json(
        db::users::list_tokens(&state.db, principal.user_id).await?,
    ))
}

/// Creates an API token for yourself; the secret is returned once.
#[utoipa::path(post, path = "/api/v1/tokens", tag = "auth", request_body = CreateToken,
    responses((status = 201, body = CreatedToken), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn create_token(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<CreateToken>,
) -> ApiResult<(StatusCode, Json<CreatedToken>)> {
    let name = super::text_field("name", &req.name, 1, 100)?;
    let secret = auth::new_secret("vlt_");
    let token = db::users::create_token(
        &state.db,
        principal.user_id,
        &name,
        &auth::secret_hash(&secret),
    )
    .await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "token.create",
        &format!("token:{}", token.id),
        &name,
    )
    .await?;
    Ok((
        StatusCode::CREATED,
        Json(CreatedToken {
            id: token.id,
            name: token.name,
            token: secret,
        }),
    ))
}

/// Revokes one of your tokens.
#[utoipa::path(delete, path = "/api/v1/tokens/{id}", tag = "auth", params(("id" = i64, Path, description = "Token id")),
    responses((status = 204), (status = 404, body = Problem)))]
async fn revoke_token(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    if db::users::revoke_token(&state.db, principal.user_id, id).await? {
        db::audit::record(
            &state.db,
            principal.user_id,
            "token.revoke",
            &format!("token:{id}"),
            "",
        )
        .await?;
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::not_found("token"))
    }
}
