//! A human-vibration meter's logged values as a stream of their own kind
//! (`logged_values`): uploaded as the meter's CSV or XLSX export
//! ([`crate::ingest::meter_log`]), downloaded, and compared with a sensor's stream of
//! the same session over the meter's intervals ([`analysis::logged`]).

use std::collections::BTreeMap;

use analysis::exposure::ExposureKind;
use analysis::exposure::assessment::axis_weightings;
use analysis::logged::{LoggedAxisAgreement, LoggedConfig, LoggedInterval, logged_axis_agreement};
use axum::Json;
use axum::extract::{DefaultBodyLimit, Path, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::analyses::axis_index;
use super::extract::AppQuery;
use super::sessions::authorized_session;
use super::streams::{authorized_stream, session_stream};
use crate::analyses::service::{self, StreamSamples, stored_plan, to_value};
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::db;
use crate::db::streams::{Stream, StreamKind};
use crate::error::{ApiError, ApiResult, Problem};
use crate::ingest::meter_log::{MeterLog, read_meter_log};
use crate::state::AppState;

/// Routes of this module (the upload has the capture's size limit, not the JSON one).
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(upload_logged_values, download_logged_values))
        .layer(DefaultBodyLimit::disable())
        .routes(routes!(logged_agreement))
}

/// Samples of the sensor's stream compared at most, per axis (its longest segment's
/// start): 4 hours at 400 Hz, 24 minutes at 4 kHz.
pub const MAX_LOGGED_COMPARED_SAMPLES: usize = 6_000_000;

/// What an upload of a meter's log stored.
#[derive(Debug, Serialize, ToSchema)]
pub struct LoggedValuesSummary {
    /// The stream.
    pub stream_id: i64,
    /// Intervals stored.
    pub stored: usize,
    /// How the file was read: format, separator, decimal comma, header line, every
    /// column's role, axis and unit, the start's date and time, rows accepted and
    /// rejected (with the first rejected rows and why).
    #[schema(value_type = Object)]
    pub log: MeterLog,
}

/// Uploads a human-vibration meter's logged-values export (CSV or XLSX, raw body or
/// multipart field `file`) to a stream of kind `logged_values`; the columns it reads
/// are listed in the README ("Meter logs"). All or nothing: a stream holds one log.
#[utoipa::path(post, path = "/api/v1/streams/{id}/logged-values", tag = "streams",
    params(("id" = i64, Path, description = "Stream id (kind logged_values)")),
    request_body(content = String, description = "The meter's export: CSV text, or an XLSX workbook (its first sheet)", content_type = "text/csv"),
    responses((status = 201, body = LoggedValuesSummary), (status = 403, body = Problem), (status = 404, body = Problem),
        (status = 409, body = Problem), (status = 413, body = Problem), (status = 422, body = Problem)))]
async fn upload_logged_values(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    request: Request,
) -> ApiResult<(StatusCode, Json<LoggedValuesSummary>)> {
    let stream = authorized_stream(&state, &principal, id, Need::Write).await?;
    if stream.kind != StreamKind::LoggedValues {
        return Err(ApiError::conflict(
            "id",
            "the stream holds samples: create a stream with \"kind\": \"logged_values\" for a meter's log",
        ));
    }
    let mut bytes = Vec::new();
    super::samples::read_body(
        request,
        state.config.max_upload_bytes,
        state.config.body_timeout,
        &mut bytes,
    )
    .await?;
    let log = tokio::task::spawn_blocking(move || read_meter_log(&bytes))
        .await
        .map_err(ApiError::internal)?
        .map_err(|e| ApiError::validation("file", e.0))?;
    if !db::meter_logs::store(&state.db, id, &log.intervals).await? {
        return Err(ApiError::conflict(
            "id",
            "the stream already holds a log; create another stream for another",
        ));
    }
    db::audit::record(
        &state.db,
        principal.user_id,
        "stream.logged_values",
        &format!("stream:{id}"),
        &format!("{} intervals ({})", log.intervals.len(), log.format),
    )
    .await?;
    Ok((
        StatusCode::CREATED,
        Json(LoggedValuesSummary {
            stream_id: id,
            stored: log.intervals.len(),
            log,
        }),
    ))
}

/// How to download a log.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct LoggedDownloadQuery {
    /// `json` (default) or `csv`.
    pub format: Option<String>,
}

/// A stream's stored log.
#[derive(Debug, Serialize, ToSchema)]
pub struct LoggedValues {
    /// The stream.
    pub stream_id: i64,
    /// The intervals, timed from the first: per axis (x, y, z) a_w, MTVV, peak (m/s²)
    /// and VDV (m/s^1.75), `null` where the meter logged none.
    pub intervals: Vec<LoggedInterval>,
}

/// A logged-values stream's intervals, as JSON or CSV
/// (`t_s,duration_s,a_w_x_m_s2,…,peak_z_m_s2`, empty where not logged).
#[utoipa::path(get, path = "/api/v1/streams/{id}/logged-values", tag = "streams",
    params(("id" = i64, Path, description = "Stream id"), LoggedDownloadQuery),
    responses((status = 200, body = LoggedValues), (status = 404, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn download_logged_values(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<LoggedDownloadQuery>,
) -> ApiResult<Response> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    if stream.kind != StreamKind::LoggedValues {
        return Err(ApiError::conflict(
            "id",
            "the stream holds samples, not logged values: GET /streams/{id}/samples",
        ));
    }
    let intervals = db::meter_logs::intervals(&state.db, id).await?;
    match q.format.as_deref().unwrap_or("json") {
        "json" => Ok(Json(LoggedValues {
            stream_id: id,
            intervals,
        })
        .into_response()),
        "csv" => {
            let mut csv = String::from("t_s,duration_s");
            for metric in ["a_w", "mtvv", "vdv", "peak"] {
                for axis in ["x", "y", "z"] {
                    let unit = if metric == "vdv" { "m_s1_75" } else { "m_s2" };
                    csv.push_str(&format!(",{metric}_{axis}_{unit}"));
                }
            }
            csv.push('\n');
            for i in &intervals {
                csv.push_str(&format!("{},{}", i.t_s, i.duration_s));
                for values in [i.a_w_m_s2, i.mtvv_m_s2, i.vdv_m_s1_75, i.peak_m_s2] {
                    for v in values {
                        csv.push(',');
                        if let Some(v) = v {
                            csv.push_str(&v.to_string());
                        }
                    }
                }
                csv.push('\n');
            }
            Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], csv).into_response())
        }
        other => Err(ApiError::validation(
            "format",
            format!("{other:?}: give json or csv"),
        )),
    }
}

/// Which sensor to compare with which log.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct LoggedAgreementQuery {
    /// The sensor's stream (kind `samples`, e.g. the Arduino's).
    pub test: i64,
    /// The meter's logged-values stream.
    pub reference: i64,
    /// One axis, `x`, `y` or `z`; by default every axis the meter logged an a_w for.
    pub axis: Option<String>,
    /// The weighting the meter applied: `hand-arm` (Wh, the default) or `whole-body`
    /// (Wd on x and y, Wk on z).
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Meter time + offset = the sensor's time, s; by default found by
    /// cross-correlating the two series of a_w values.
    pub offset_s: Option<f64>,
}

/// A sensor's stream against a meter's log, axis by axis.
#[derive(Debug, Serialize, ToSchema)]
pub struct LoggedAgreement {
    /// The sensor's stream.
    pub test: i64,
    /// The meter's logged-values stream.
    pub reference: i64,
    /// The weighting's exposure kind.
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// The sensor's rate on its longest segment (the part compared), Hz.
    pub sample_rate_hz: f64,
    /// Seconds of the sensor's stream compared.
    pub compared_s: f64,
    /// True when the sensor's longest segment was longer than the samples compared.
    pub truncated: bool,
    /// Per axis the meter logged an a_w for.
    pub axes: BTreeMap<String, LoggedAxisAgreement>,
}

/// Compares a sensor's stream with a human-vibration meter's log in the same
/// session: the sensor's own a_w, MTVV, VDV and peak over each of the meter's
/// intervals (found on the sensor's clock by cross-correlation, or at `offset_s`),
/// their ratios to the meter's and Bland–Altman limits of the interval a_w values.
#[utoipa::path(get, path = "/api/v1/sessions/{id}/agreement/logged", tag = "analyses",
    params(("id" = i64, Path, description = "Session id"), LoggedAgreementQuery),
    responses((status = 200, body = LoggedAgreement), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn logged_agreement(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<LoggedAgreementQuery>,
) -> ApiResult<Json<Value>> {
    authorized_session(&state, &principal, id, Need::Read).await?;
    logged_agreement_document(&state, id, q).await.map(Json)
}

/// The logged-agreement document of `q` in session `id` (stored, or computed and stored).
pub(crate) async fn logged_agreement_document(
    state: &AppState,
    id: i64,
    q: LoggedAgreementQuery,
) -> ApiResult<Value> {
    let test = session_stream(state, id, "test", q.test).await?;
    let reference: Stream = session_stream(state, id, "reference", q.reference).await?;
    if reference.kind != StreamKind::LoggedValues {
        return Err(ApiError::validation(
            "reference",
            "is not a meter's logged-values stream: compare two sensors' streams with GET /sessions/{id}/agreement",
        ));
    }
    let log = db::meter_logs::intervals(&state.db, reference.id).await?;
    let axes: Vec<(usize, &'static str)> = match q.axis.as_deref() {
        None => [(0, "x"), (1, "y"), (2, "z")]
            .into_iter()
            .filter(|(a, _)| test.axes.0[*a] && log.iter().any(|i| i.a_w_m_s2[*a].is_some()))
            .collect(),
        axis => {
            let (a, name) = axis_index(axis)?;
            if !test.axes.0[a] {
                return Err(ApiError::validation(
                    "axis",
                    format!("axis {name} is not measured by the test stream"),
                ));
            }
            vec![(a, name)]
        }
    };
    if q.offset_s.is_some_and(|o| !o.is_finite()) {
        return Err(ApiError::validation(
            "offset_s",
            "must be a finite number of seconds",
        ));
    }
    if axes.is_empty() {
        return Err(ApiError::validation(
            "reference",
            "the meter's log holds no weighted r.m.s. (a_w) on an axis the sensor measured",
        ));
    }
    let kind = q.kind.unwrap_or(ExposureKind::HandArm);
    let samples = StreamSamples::load(state, &test).await?;
    // The log is part of the input: its digest names it (a stream id alone may be
    // reused after a delete).
    let log_digest = {
        use sha2::Digest;
        let bytes = serde_json::to_vec(&log).map_err(ApiError::internal)?;
        format!("{:x}", sha2::Sha256::digest(&bytes))
    };
    let parameters = json!({
        "reference": reference.id, "reference_log": log_digest, "kind": kind,
        "axes": axes.iter().map(|(_, a)| *a).collect::<Vec<_>>(), "offset_s": q.offset_s,
    });
    let (test_id, reference_id, offset_s) = (test.id, reference.id, q.offset_s);
    service::cached_streams(
        state,
        id,
        &test,
        &[(&test, &samples)],
        crate::db::analyses::AnalysisKind::LoggedAgreement,
        parameters,
        move |sources| {
            let [(mut t, nominal)]: [_; 1] = sources
                .try_into()
                .map_err(|_| ApiError::internal("one stream"))?;
            let plan = stored_plan(&mut t, nominal)?;
            let (start_s, rate_hz, values) =
                analysis::common_grid::longest_on_grid(&plan, &mut t, MAX_LOGGED_COMPARED_SAMPLES)?;
            let sample_rate = analysis::units::SampleRate::new(rate_hz)?;
            let weightings = axis_weightings(kind);
            let mut result = LoggedAgreement {
                test: test_id,
                reference: reference_id,
                kind,
                sample_rate_hz: rate_hz,
                compared_s: values[0].len() as f64 / rate_hz,
                truncated: plan
                    .longest()
                    .is_some_and(|s| s.input_len() > values[0].len()),
                axes: BTreeMap::new(),
            };
            for (axis, name) in axes {
                let mut config = LoggedConfig::new(weightings[axis].0);
                config.offset_s = offset_s;
                let agreement =
                    logged_axis_agreement(&values[axis], start_s, sample_rate, &log, axis, &config)
                        .map_err(|e| match e {
                            analysis::Error::Source { .. } => ApiError::from(e),
                            e => ApiError::validation(e.field(), format!("axis {name}: {e}")),
                        })?;
                result.axes.insert(name.to_string(), agreement);
            }
            to_value(result)
        },
    )
    .await
}
