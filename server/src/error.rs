//! The one error type of the HTTP layer, answered as RFC 9457
//! `application/problem+json` with a stable `code` and, where one field is at
//! fault, its name. Internal errors are logged with their full chain; the client
//! gets a generic message.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

/// The stable machine-readable code of every error answer (the problem body's
/// `code`), listed in the OpenAPI document.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// A request field is missing, malformed or out of range (`field` names it).
    ValidationFailed,
    /// The resource does not exist or is not visible to the caller.
    NotFound,
    /// No valid token or session cookie.
    Unauthenticated,
    /// Authenticated, but not allowed (role, study membership, CSRF header).
    Forbidden,
    /// The request conflicts with what is stored (a duplicate name, a stream of another kind).
    Conflict,
    /// The server failed; the cause is logged.
    Internal,
    /// The database cannot be reached; retry after `Retry-After`.
    DatabaseUnavailable,
    /// The client stopped sending the request body.
    RequestTimeout,
    /// The database disk is full; nothing was stored.
    StorageFull,
    /// The analysis refused the request's parameters or input (`field` names the parameter).
    InvalidAnalysisInput,
    /// Wrong username or password.
    InvalidCredentials,
    /// Too many failed sign-ins; retry after `Retry-After`.
    RateLimited,
    /// The body is not valid JSON.
    MalformedJson,
    /// The multipart body cannot be read.
    MalformedMultipart,
    /// The body is larger than the server accepts.
    PayloadTooLarge,
    /// The body's content type is not one the route takes.
    UnsupportedMediaType,
    /// The body could not be read.
    UnreadableBody,
    /// The upload stopped before its end; nothing was stored.
    UploadInterrupted,
    /// The PDF renderer failed; the HTML report still works.
    PdfUnavailable,
    /// The route exists but not with this method.
    MethodNotAllowed,
    /// The request is malformed in a way no other code names.
    BadRequest,
}

impl ErrorCode {
    /// The code as sent.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ValidationFailed => "validation_failed",
            Self::NotFound => "not_found",
            Self::Unauthenticated => "unauthenticated",
            Self::Forbidden => "forbidden",
            Self::Conflict => "conflict",
            Self::Internal => "internal",
            Self::DatabaseUnavailable => "database_unavailable",
            Self::RequestTimeout => "request_timeout",
            Self::StorageFull => "storage_full",
            Self::InvalidAnalysisInput => "invalid_analysis_input",
            Self::InvalidCredentials => "invalid_credentials",
            Self::RateLimited => "rate_limited",
            Self::MalformedJson => "malformed_json",
            Self::MalformedMultipart => "malformed_multipart",
            Self::PayloadTooLarge => "payload_too_large",
            Self::UnsupportedMediaType => "unsupported_media_type",
            Self::UnreadableBody => "unreadable_body",
            Self::UploadInterrupted => "upload_interrupted",
            Self::PdfUnavailable => "pdf_unavailable",
            Self::MethodNotAllowed => "method_not_allowed",
            Self::BadRequest => "bad_request",
        }
    }
}

/// An error answer: status, stable code, human detail and, optionally, the field at fault.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    code: ErrorCode,
    detail: String,
    field: Option<String>,
    retry_after_s: Option<u64>,
}

/// The problem+json body (RFC 9457).
#[derive(Debug, Serialize, ToSchema)]
pub struct Problem {
    /// A URI naming the problem type (`about:blank` or `/problems/<code>`).
    #[serde(rename = "type")]
    pub problem_type: String,
    /// Short human summary of the problem type.
    pub title: String,
    /// HTTP status code.
    pub status: u16,
    /// What went wrong in this request.
    pub detail: String,
    /// Stable machine-readable code (e.g. `validation_failed`, `not_found`).
    pub code: ErrorCode,
    /// The request field at fault, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl ApiError {
    /// An error with the given status, code and detail.
    pub fn new(status: StatusCode, code: ErrorCode, detail: impl Into<String>) -> Self {
        Self {
            status,
            code,
            detail: detail.into(),
            field: None,
            retry_after_s: None,
        }
    }

    /// 422: a field's value is invalid.
    pub fn validation(field: impl Into<String>, detail: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            ErrorCode::ValidationFailed,
            detail,
        )
        .with_field(field)
    }

    /// 400: the request is malformed.
    pub fn bad_request(code: ErrorCode, detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, detail)
    }

    /// 404: the thing does not exist, or the caller may not know it does.
    pub fn not_found(what: &str) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            ErrorCode::NotFound,
            format!("{what} not found"),
        )
    }

    /// 401: no valid credentials.
    pub fn unauthenticated() -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            ErrorCode::Unauthenticated,
            "sign in or send a valid API token",
        )
    }

    /// 403: authenticated, but not allowed.
    pub fn forbidden(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, ErrorCode::Forbidden, detail)
    }

    /// 409: conflicts with stored data (a uniqueness constraint).
    pub fn conflict(field: impl Into<String>, detail: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, ErrorCode::Conflict, detail).with_field(field)
    }

    /// 500: something failed inside; the cause is logged, not returned.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        tracing::error!(error = %cause, "internal error");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            "an internal error occurred; it has been logged",
        )
    }

    /// 503 `database_unavailable`: the database cannot be reached (or no connection was
    /// free within the pool's acquire timeout); retry after `Retry-After` seconds.
    pub fn unavailable(cause: impl std::fmt::Display) -> Self {
        tracing::warn!(error = %cause, "service unavailable");
        let mut e = Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::DatabaseUnavailable,
            "the database is unavailable; retry shortly",
        );
        e.retry_after_s = Some(2);
        e
    }

    /// Names the field at fault.
    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        self.status
    }

    /// 408: the client stopped sending the request body.
    pub fn body_timeout(after: std::time::Duration) -> Self {
        Self::new(
            StatusCode::REQUEST_TIMEOUT,
            ErrorCode::RequestTimeout,
            format!(
                "the request body sent nothing for {:.1} s; the upload was dropped and nothing was stored",
                after.as_secs_f64()
            ),
        )
    }

    /// The stable code.
    pub fn code(&self) -> ErrorCode {
        self.code
    }

    /// The problem body.
    pub fn problem(&self) -> Problem {
        Problem {
            problem_type: format!("/problems/{}", self.code.as_str()),
            title: self
                .status
                .canonical_reason()
                .unwrap_or("Error")
                .to_string(),
            status: self.status.as_u16(),
            detail: self.detail.clone(),
            code: self.code,
            field: self.field.clone(),
        }
    }
}

impl std::fmt::Display for ApiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {}: {}",
            self.status.as_u16(),
            self.code.as_str(),
            self.detail
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut response = (self.status, body).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if let Some(s) = self.retry_after_s
            && let Ok(v) = HeaderValue::from_str(&s.to_string())
        {
            response.headers_mut().insert(header::RETRY_AFTER, v);
        }
        response
    }
}

/// Constraint names of the schema mapped to the field a client should fix.
const UNIQUE_CONSTRAINTS: &[(&str, &str, &str)] = &[
    (
        "users_username_key",
        "username",
        "a user with this username exists",
    ),
    ("studies_name_key", "name", "a study with this name exists"),
    (
        "subjects_study_code_key",
        "code",
        "a subject with this code exists in the study",
    ),
    (
        "sensors_serial_key",
        "serial",
        "a sensor with this serial number exists",
    ),
    (
        "streams_session_placement_label_key",
        "label",
        "the session already has a stream at this placement with this label; give co-located \
         sensors different labels",
    ),
    (
        "study_members_pkey",
        "user_id",
        "the user is already a member of the study",
    ),
];

impl From<sqlx::Error> for ApiError {
    fn from(e: sqlx::Error) -> Self {
        match &e {
            sqlx::Error::RowNotFound => Self::not_found("resource"),
            sqlx::Error::PoolTimedOut
            | sqlx::Error::PoolClosed
            | sqlx::Error::Io(_)
            | sqlx::Error::WorkerCrashed => Self::unavailable(&e),
            // PostgreSQL shutting down or the connection lost (SQLSTATE classes 08, 57P).
            sqlx::Error::Database(db)
                if db
                    .code()
                    .is_some_and(|c| c.starts_with("08") || c.starts_with("57P")) =>
            {
                Self::unavailable(&e)
            }
            sqlx::Error::Database(db) => {
                let constraint = db.constraint().map(str::to_owned);
                let message = db.message().to_owned();
                // SQLite does not report constraint names; match them in the message.
                let matched = UNIQUE_CONSTRAINTS.iter().find(|(name, field, _)| {
                    constraint.as_deref() == Some(*name)
                        || sqlite_unique_matches(&message, name, field)
                });
                if let Some((_, field, detail)) = matched {
                    return Self::conflict(*field, *detail);
                }
                if db.is_foreign_key_violation() {
                    return Self::validation("id", "a referenced resource does not exist");
                }
                if db.is_check_violation() {
                    return Self::validation(
                        constraint.unwrap_or_default(),
                        "a value is out of its allowed range",
                    );
                }
                if message.contains("database or disk is full")
                    || message.contains("disk I/O error")
                {
                    return Self::new(
                        StatusCode::INSUFFICIENT_STORAGE,
                        ErrorCode::StorageFull,
                        "the database disk is full",
                    );
                }
                if message.contains("database is locked") {
                    return Self::unavailable(&e);
                }
                Self::internal(&e)
            }
            _ => Self::internal(&e),
        }
    }
}

/// SQLite reports `UNIQUE constraint failed: users.username` without the constraint's name.
fn sqlite_unique_matches(message: &str, constraint: &str, field: &str) -> bool {
    let Some(columns) = message.strip_prefix("UNIQUE constraint failed: ") else {
        return false;
    };
    let table = constraint.split('_').next().unwrap_or_default();
    let table = match constraint {
        c if c.starts_with("study_members") => "study_members",
        c if c.starts_with("api_tokens") => "api_tokens",
        _ => table,
    };
    let last = columns.split(", ").last().unwrap_or_default();
    last == format!("{table}.{field}")
}

impl From<analysis::Error> for ApiError {
    fn from(e: analysis::Error) -> Self {
        if let analysis::Error::Source { .. } = e {
            // Stored samples that cannot be read: the server's failure, not the request's.
            return Self::internal(e);
        }
        Self::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            ErrorCode::InvalidAnalysisInput,
            e.to_string(),
        )
        .with_field(e.field())
    }
}

/// Result alias for handlers.
pub type ApiResult<T> = Result<T, ApiError>;
