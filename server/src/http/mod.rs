//! The HTTP surface: `/api/v1` resources (each module has its `router()`), the
//! OpenAPI document and docs page, health and metrics, and the static web UI.

pub mod agreement;
pub mod analyses;
pub mod auth;
pub mod comparison;
pub mod extract;
pub mod health;
pub mod ingest;
pub mod live;
pub mod meter_logs;
pub mod models;
pub mod openapi;
pub mod reports;
pub mod samples;
pub mod sensors;
pub mod serve;
pub mod sessions;
pub mod streams;
pub mod studies;
pub mod subjects;
pub mod users;

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{HeaderName, HeaderValue, header};
use axum::middleware::{self, Next};
use axum::response::Response;
use serde::Serialize;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::services::ServeDir;
use tower_http::set_header::SetResponseHeaderLayer;
use tower_http::trace::TraceLayer;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
use utoipa::{Modify, OpenApi, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_swagger_ui::SwaggerUi;

use crate::db::Page;
use crate::error::ApiError;
use crate::state::AppState;
use crate::telemetry::Metrics;

/// A page of a list.
#[derive(Debug, Serialize, ToSchema)]
pub struct Paged<T> {
    /// The items of this page.
    pub items: Vec<T>,
    /// Items matching the filters, over all pages.
    pub total: i64,
    /// The page size used.
    pub limit: i64,
    /// The offset used.
    pub offset: i64,
}

impl<T> Paged<T> {
    /// A page from items, the total and the page asked for.
    pub fn new(items: Vec<T>, total: i64, page: &Page) -> Self {
        Self {
            items,
            total,
            limit: page.limit(),
            offset: page.offset(),
        }
    }
}

/// Trims a text field and checks its length in characters, naming the field.
pub fn text_field(field: &str, value: &str, min: usize, max: usize) -> Result<String, ApiError> {
    let trimmed = value.trim();
    let n = trimmed.chars().count();
    if n < min {
        return Err(ApiError::validation(
            field,
            if min == 1 {
                "must not be empty".to_string()
            } else {
                format!("must be at least {min} characters")
            },
        ));
    }
    if n > max {
        return Err(ApiError::validation(
            field,
            format!("must be at most {max} characters"),
        ));
    }
    if trimmed
        .chars()
        .any(|c| c.is_control() && c != '\n' && c != '\t')
    {
        return Err(ApiError::validation(
            field,
            "must not contain control characters",
        ));
    }
    Ok(trimmed.to_string())
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "Vibrolab",
        description = "Human vibration measurement and biomechanical modelling: studies, subjects, sensors, \
            sessions, streams of three-axis samples, ISO 5349 / ISO 2631 exposure, spectra and modal analysis. \
            Authenticate with `Authorization: Bearer <token>` (create one at POST /api/v1/tokens) or the \
            browser session cookie. Errors are RFC 9457 problem+json with a stable `code` and the `field` at fault.",
        license(name = "MIT OR Apache-2.0")
    ),
    modifiers(&BearerAuth),
    security(("bearer" = []), ("cookie" = [])),
    tags(
        (name = "auth", description = "Sign in, API tokens"),
        (name = "users", description = "Accounts (admin)"),
        (name = "studies", description = "Studies and members"),
        (name = "subjects", description = "Pseudonymous subjects, anthropometry, consent"),
        (name = "sensors", description = "Accelerometers and calibration"),
        (name = "sessions", description = "Measurement sessions"),
        (name = "streams", description = "Streams of samples"),
        (name = "analyses", description = "Exposure, spectra, transmissibility"),
        (name = "models", description = "Biomechanical models"),
        (name = "reports", description = "Exposure-assessment reports (PDF, HTML, JSON, CSV)"),
        (name = "system", description = "Health and metrics"),
    )
)]
struct ApiDoc;

struct BearerAuth;

impl Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
        components.add_security_scheme(
            "cookie",
            SecurityScheme::ApiKey(utoipa::openapi::security::ApiKey::Cookie(
                utoipa::openapi::security::ApiKeyValue::new(crate::auth::SESSION_COOKIE),
            )),
        );
    }
}

/// The API routes and their OpenAPI document.
pub fn api() -> (Router<AppState>, utoipa::openapi::OpenApi) {
    let (router, doc) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(auth::router())
        .merge(users::router())
        .merge(studies::router())
        .merge(comparison::router())
        .merge(subjects::router())
        .merge(sensors::router())
        .merge(sessions::router())
        .merge(streams::router())
        .merge(samples::router())
        .merge(ingest::router())
        .merge(live::router())
        .merge(analyses::router())
        .merge(agreement::router())
        .merge(meter_logs::router())
        .merge(models::router())
        .merge(reports::router())
        .merge(health::router())
        .split_for_parts();
    (router, openapi::complete(doc))
}

/// The OpenAPI document, as served at `/api/v1/openapi.json` and checked in at `openapi/openapi.json`.
pub fn openapi_document() -> utoipa::openapi::OpenApi {
    api().1
}

/// Where uPlot's files are, relative to the web directory (served as `/vendor/uplot/`).
pub const UPLOT_DIST: &str = "node_modules/uplot/dist";

/// The whole application: API, docs, static UI and middleware.
pub fn app(state: AppState) -> Router {
    let (api, doc) = api();
    let web = ServeDir::new(&state.config.web_dir).append_index_html_on_directories(true);
    // The chart library, installed from npm by scripts/setup-web (web/package-lock.json).
    let uplot = ServeDir::new(state.config.web_dir.join(UPLOT_DIST));
    let json_limit = state.config.max_json_bytes;
    Router::new()
        .merge(api)
        .merge(SwaggerUi::new("/api/docs").url("/api/v1/openapi.json", doc))
        .nest_service("/vendor/uplot", uplot)
        .fallback_service(web)
        .layer(DefaultBodyLimit::max(json_limit))
        .layer(middleware::from_fn(problem_for_plain_rejections))
        .layer(middleware::from_fn_with_state(state.clone(), count_requests))
        .layer(SetResponseHeaderLayer::if_not_present(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff")))
        .layer(SetResponseHeaderLayer::if_not_present(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY")))
        .layer(SetResponseHeaderLayer::if_not_present(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer")))
        .layer(SetResponseHeaderLayer::if_not_present(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(
                "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; \
                 connect-src 'self' ws: wss:; frame-ancestors 'none'; base-uri 'none'; form-action 'self'",
            ),
        ))
        .layer(SetResponseHeaderLayer::if_not_present(
            HeaderName::from_static("cross-origin-opener-policy"),
            HeaderValue::from_static("same-origin"),
        ))
        .layer(CatchPanicLayer::custom(|_| {
            axum::response::IntoResponse::into_response(ApiError::internal("a handler panicked"))
        }))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

async fn count_requests(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let response = next.run(request).await;
    Metrics::add(&state.metrics.http_requests, 1);
    if response.status().is_server_error() {
        Metrics::add(&state.metrics.http_errors_5xx, 1);
    }
    response
}

/// Axum's own rejections (a path parameter that does not parse, a method not
/// allowed, a failed WebSocket upgrade) are text/plain; under `/api/` they become
/// problem+json like every other error, keeping their status and headers.
async fn problem_for_plain_rejections(request: Request, next: Next) -> Response {
    let api = request.uri().path().starts_with("/api/");
    let response = next.run(request).await;
    let status = response.status();
    let plain = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_none_or(|ct| ct.as_bytes().starts_with(b"text/plain"));
    if !api || !status.is_client_error() || !plain {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = axum::body::to_bytes(body, 64 * 1024)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let detail = if text.is_empty() {
        status.canonical_reason().unwrap_or("error").to_string()
    } else {
        text
    };
    let code = match status {
        axum::http::StatusCode::NOT_FOUND => crate::error::ErrorCode::NotFound,
        axum::http::StatusCode::METHOD_NOT_ALLOWED => crate::error::ErrorCode::MethodNotAllowed,
        _ => crate::error::ErrorCode::BadRequest,
    };
    let mut problem =
        axum::response::IntoResponse::into_response(ApiError::new(status, code, detail));
    for (name, value) in &parts.headers {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            problem
                .headers_mut()
                .entry(name)
                .or_insert_with(|| value.clone());
        }
    }
    problem
}
