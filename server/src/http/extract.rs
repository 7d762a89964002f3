//! Extractors whose rejections are problem+json like every other error, naming
//! the offending field.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::request::Parts;
use axum::http::{Method, header};
use serde::de::DeserializeOwned;

use crate::auth::{self, CSRF_HEADER, CSRF_VALUE, Credential, Principal};
use crate::db;
use crate::error::ApiError;
use crate::state::AppState;

/// A JSON body: wrong content type → 415, malformed JSON → 400, a field of the
/// wrong type, missing or unknown → 422 naming it, too large → 413.
pub struct AppJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for AppJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let is_json = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|ct| {
                let mime = ct.split(';').next().unwrap_or_default().trim();
                mime == "application/json" || mime.ends_with("+json")
            });
        if !is_json {
            return Err(ApiError::new(
                axum::http::StatusCode::UNSUPPORTED_MEDIA_TYPE,
                crate::error::ErrorCode::UnsupportedMediaType,
                "send the body as application/json",
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|e| {
            if e.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::new(
                    e.status(),
                    crate::error::ErrorCode::PayloadTooLarge,
                    "the request body is larger than allowed",
                )
            } else {
                ApiError::bad_request(
                    crate::error::ErrorCode::UnreadableBody,
                    "the request body could not be read",
                )
            }
        })?;
        parse_json(&bytes).map(AppJson)
    }
}

/// Deserializes JSON bytes, naming the field at fault on failure.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let de = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        use serde_json::error::Category;
        match inner.classify() {
            Category::Syntax | Category::Eof | Category::Io => ApiError::bad_request(
                crate::error::ErrorCode::MalformedJson,
                format!("the body is not valid JSON: {inner}"),
            ),
            Category::Data => {
                let message = inner.to_string();
                // Unknown and missing fields are reported at the parent path; name the field itself.
                let path = if path == "." { String::new() } else { path };
                // serde_path_to_error ends the path at an unknown field, but stops at the
                // parent of a missing one: name the field itself either way.
                let field = match field_from_message(&message) {
                    Some(f) if path == f || path.ends_with(&format!(".{f}")) => path,
                    Some(f) if path.is_empty() => f.to_string(),
                    Some(f) => format!("{path}.{f}"),
                    None => path,
                };
                ApiError::validation(field, message)
            }
        }
    })
}

fn field_from_message(message: &str) -> Option<&str> {
    for prefix in ["unknown field `", "missing field `"] {
        if let Some(rest) = message.strip_prefix(prefix) {
            return rest.split('`').next();
        }
    }
    None
}

/// Query parameters, with problem+json rejections naming the parameter.
pub struct AppQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for AppQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        let query = parts.uri.query().unwrap_or_default();
        let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
        serde_path_to_error::deserialize(de)
            .map(AppQuery)
            .map_err(|e| {
                let path = e.path().to_string();
                let message = e.into_inner().to_string();
                let field = field_from_message(&message)
                    .map(str::to_string)
                    .unwrap_or(path);
                ApiError::validation(field, format!("query: {message}"))
            })
    }
}

/// The signed-in user of a request: a bearer token, or the session cookie (whose
/// writes must carry the CSRF header); 401 without either.
impl FromRequestParts<AppState> for Principal {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut Parts,
        state: &AppState,
    ) -> Result<Self, Self::Rejection> {
        if let Some(token) = auth::bearer(parts) {
            let user = db::users::find_by_token(&state.db, &auth::secret_hash(token))
                .await?
                .ok_or_else(ApiError::unauthenticated)?;
            return Ok(Principal {
                user_id: user.id,
                username: user.username,
                role: user.role,
                credential: Credential::Token,
            });
        }
        if let Some(cookie) = auth::session_cookie(parts) {
            let user = db::users::find_by_session(&state.db, &auth::secret_hash(cookie))
                .await?
                .ok_or_else(ApiError::unauthenticated)?;
            let safe = matches!(parts.method, Method::GET | Method::HEAD | Method::OPTIONS);
            let csrf_ok =
                parts.headers.get(CSRF_HEADER).and_then(|v| v.to_str().ok()) == Some(CSRF_VALUE);
            if !safe && !csrf_ok {
                return Err(ApiError::forbidden(format!(
                    "cookie-authenticated requests that change data must send the header {CSRF_HEADER}: {CSRF_VALUE}"
                )));
            }
            return Ok(Principal {
                user_id: user.id,
                username: user.username,
                role: user.role,
                credential: Credential::Cookie,
            });
        }
        Err(ApiError::unauthenticated())
    }
}
