//! Exposure-assessment reports of a session and of a subject's working day, as
//! JSON (the report document), PDF, self-contained HTML, or CSV of the per-axis
//! results. The figures are the stored analyses the exposure endpoint serves.

use analysis::exposure::{ExposureAssessment, ExposureKind, RunningRms};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::json;
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use vibrolab_reports::ReportDocument;

use super::analyses::{self as stored, DailyTask};
use super::extract::{AppJson, AppQuery};
use super::models::MODEL_COMPARISON;
use super::sessions::authorized_session;
use super::subjects::authorized_subject;
use crate::analyses;
use crate::analyses::service::{self, StreamSamples};
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::db::{self, streams::Stream};
use crate::error::{ApiError, ApiResult, Problem};
use crate::report::{self, StreamInputs, TaskInput};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(session_report))
        .routes(routes!(daily_report))
}

/// How a report is answered.
#[derive(Debug, Clone, Copy, Default, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ReportFormat {
    /// PDF (application/pdf), the default.
    #[default]
    Pdf,
    /// One self-contained HTML page (inline CSS and SVG charts, no external request).
    Html,
    /// The report document every other format prints.
    Json,
    /// The per-axis results table (text/csv, header row).
    Csv,
}

/// Session report parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SessionReportQuery {
    /// `pdf` (default), `html`, `json` or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<ReportFormat>,
    /// `hand-arm` or `whole-body`; by default that of the session's source
    /// placements (a handle: hand-arm; a seat, floor, deck or platform: whole-body),
    /// hand-arm when it has none.
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Daily exposure time (h), default 8.
    pub exposure_hours: Option<f64>,
    /// `linear` (default) or `exponential` (τ = 1 s, the "slow" average of
    /// instruments) running r.m.s. for MTVV and its chart.
    #[param(value_type = Option<String>)]
    pub running_rms: Option<RunningRms>,
}

/// Daily report parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct DailyReportQuery {
    /// `pdf` (default), `html`, `json` or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<ReportFormat>,
}

/// A subject's working day: the body of `POST /exposure/daily` and the subject.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DailyReportRequest {
    /// The subject whose day it is (the report prints its code only).
    pub subject_id: i64,
    /// `hand-arm` or `whole-body`.
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// The tasks, as for `POST /exposure/daily`.
    pub tasks: Vec<DailyTask>,
}

/// A filename-safe version of a code.
fn file_stem(s: &str) -> String {
    let cleaned: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    if cleaned.is_empty() {
        "subject".into()
    } else {
        cleaned
    }
}

/// Answers the document in `format`; PDF and HTML are rendered on the CPU pool.
async fn respond(
    state: &AppState,
    doc: ReportDocument,
    format: ReportFormat,
    stem: String,
) -> ApiResult<Response> {
    let disposition = |ext: &str, how: &str| format!("{how}; filename=\"{stem}.{ext}\"");
    Ok(match format {
        ReportFormat::Json => Json(doc).into_response(),
        ReportFormat::Csv => (
            [
                (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    disposition("csv", "attachment"),
                ),
            ],
            vibrolab_reports::axes_csv(&doc),
        )
            .into_response(),
        ReportFormat::Html => {
            let page = state
                .run_cpu(move || vibrolab_reports::html::render(&doc))
                .await?
                .map_err(ApiError::internal)?;
            (
                [
                    (header::CONTENT_TYPE, "text/html; charset=utf-8".to_string()),
                    (header::CONTENT_DISPOSITION, disposition("html", "inline")),
                ],
                page,
            )
                .into_response()
        }
        #[cfg(not(feature = "pdf"))]
        ReportFormat::Pdf => {
            return Err(ApiError::new(
                StatusCode::NOT_IMPLEMENTED,
                crate::error::ErrorCode::PdfUnavailable,
                "this server was built without PDF support (feature `pdf`); ask for format=html",
            ));
        }
        #[cfg(feature = "pdf")]
        ReportFormat::Pdf => {
            let started = std::time::Instant::now();
            let pdf = state
                .run_cpu(move || vibrolab_reports::pdf::render(&doc))
                .await?
                .map_err(ApiError::internal)?;
            tracing::info!(
                pages = pdf.pages,
                bytes = pdf.bytes.len(),
                elapsed_ms = started.elapsed().as_millis() as u64,
                "report rendered"
            );
            (
                [
                    (header::CONTENT_TYPE, "application/pdf".to_string()),
                    (
                        header::CONTENT_DISPOSITION,
                        disposition("pdf", "attachment"),
                    ),
                ],
                pdf.bytes,
            )
                .into_response()
        }
    })
}

/// A stored analysis that may not apply to a short stream: `None` on a validation error.
fn optional(result: ApiResult<serde_json::Value>) -> ApiResult<Option<serde_json::Value>> {
    match result {
        Ok(v) => Ok(Some(v)),
        Err(e) if e.status() == StatusCode::UNPROCESSABLE_ENTITY => Ok(None),
        Err(e) => Err(e),
    }
}

/// A stored document as its type (a stored document that does not read as one is
/// the server's fault, not the request's).
fn typed<T: serde::de::DeserializeOwned>(doc: Option<serde_json::Value>) -> ApiResult<Option<T>> {
    doc.map(serde_json::from_value)
        .transpose()
        .map_err(ApiError::internal)
}

/// Everything a stream's section needs: the stored exposure document (the exposure
/// endpoint's), the stored spectrum and bands (the endpoints' defaults), and charts.
async fn stream_inputs(
    state: &AppState,
    stream: Stream,
    posture: &str,
    budget: Option<&analysis::exposure::UncertaintyBudget>,
    kind: ExposureKind,
    hours: f64,
    running: RunningRms,
) -> ApiResult<StreamInputs> {
    let sensor = match stream.sensor_id {
        Some(id) => db::sensors::get(&state.db, id).await?,
        None => None,
    };
    // The chunks are read once, for the three stored analyses and the charts.
    let samples = StreamSamples::load(state, &stream).await?;
    let choices = crate::analyses::ExposureChoices {
        running_rms: running,
        ..Default::default()
    };
    // The exposure and its running r.m.s. chart from one weighting pass, each stored
    // under its own key (the exposure endpoint answers the same document).
    let (parameters, range) =
        service::exposure_parameters(state, &stream, kind, hours, choices).await?;
    let chart_points = report::RUNNING_RMS_POINTS;
    let chart_parameters = json!({"kind": kind, "running_rms": choices.running_rms,
        "exclude_start_s": choices.exclude_start_s, "max_points": chart_points});
    let [value, running_rms]: [serde_json::Value; 2] = service::cached_together(
        state,
        &stream,
        &samples,
        &[
            (service::EXPOSURE, parameters),
            (
                crate::db::analyses::AnalysisKind::RunningRmsChart,
                chart_parameters,
            ),
        ],
        range,
        move |source, nominal_hz| {
            let (exposure, chart) = analyses::exposure_and_chart_replay(
                source,
                nominal_hz,
                kind,
                hours,
                choices,
                chart_points,
            )
            .map_err(service::plan_error)?;
            let [x, y, z] = chart.axes;
            Ok(vec![
                service::to_value(exposure)?,
                service::to_value(report::triaxial_series(chart.t_s, [x, y, z]))?,
            ])
        },
    )
    .await?
    .try_into()
    .map_err(|_| ApiError::internal("two analyses"))?;
    let exposure: ExposureAssessment = serde_json::from_value(value).map_err(ApiError::internal)?;
    let defaults = crate::placement::exposure_defaults(&stream.placement, posture)
        .with_measured_axes(stream.axes.0);
    let exposure = defaults
        .apply(exposure)
        .and_then(|e| e.with_uncertainty(budget))
        .map_err(service::stored_data_error)?;
    let (spectrum, third_octave) = match stored::segment_len(None, &stream) {
        Ok(len) => spectrum_and_bands(state, &stream, &samples, len).await?,
        Err(_) => (None, None),
    };
    let max_points = report::TIME_HISTORY_POINTS;
    let time_history = service::cached_replay(
        state,
        &stream,
        &samples,
        crate::db::analyses::AnalysisKind::TimeHistoryChart,
        json!({"max_points": max_points}),
        None,
        move |source, nominal_hz| {
            let (t_s, axes) = analyses::time_history_chart(source, nominal_hz, max_points)
                .map_err(service::plan_error)?;
            service::to_value(report::triaxial_series(t_s, axes))
        },
    )
    .await?;
    let (time_history, running_rms) = (
        serde_json::from_value(time_history).map_err(ApiError::internal)?,
        serde_json::from_value(running_rms).map_err(ApiError::internal)?,
    );
    // Where exposure is measured (not on the body, as for the headline), the motion
    // sickness dose (whole-body, over the report's day) and the shock events, as their
    // endpoints answer them with their defaults. A quiet record has no threshold to
    // default to: no shock section.
    let on_source = !crate::placement::on_body(&stream.placement);
    let motion_sickness = match kind {
        ExposureKind::WholeBody if on_source => Some(
            service::motion_sickness_document(state, &stream, &samples, Some(hours), 0.0).await?,
        ),
        _ => None,
    };
    let request = service::ShocksRequest {
        kind,
        axis: None,
        threshold_m_s2: None,
        min_separation_s: analysis::exposure::shocks::DEFAULT_MIN_SEPARATION_S,
        exclude_start_s: 0.0,
    };
    let shocks = match on_source {
        false => None,
        true => match service::shocks_document(state, &stream, &samples, request, Some(&exposure))
            .await
        {
            Ok(doc) => Some(doc),
            Err(e) if e.status() == axum::http::StatusCode::UNPROCESSABLE_ENTITY => None,
            Err(e) => return Err(e),
        },
    };
    let input_hash = samples.input_hash.clone();
    Ok(StreamInputs {
        motion_sickness,
        shocks,
        stream,
        sensor,
        exposure,
        spectrum,
        third_octave,
        time_history,
        running_rms,
        input_hash,
    })
}

/// The stored spectrum and one-third-octave bands of a stream at the endpoints'
/// defaults, computed from one Welch pass when neither is stored; `None` for one
/// the stream is too short for.
async fn spectrum_and_bands(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    len: usize,
) -> ApiResult<(
    Option<crate::analyses::StreamSpectrum>,
    Option<crate::analyses::StreamThirdOctave>,
)> {
    let (peaks, min_hz, max_hz) = (5usize, 1.0, 400.0);
    let spectrum_parameters = json!({"segment_len": len, "peaks": peaks});
    let band_parameters = json!({"segment_len": len, "min_hz": min_hz, "max_hz": max_hz});
    let together = service::cached_together(
        state,
        stream,
        samples,
        &[
            (
                crate::db::analyses::AnalysisKind::Spectrum,
                spectrum_parameters.clone(),
            ),
            (
                crate::db::analyses::AnalysisKind::ThirdOctave,
                band_parameters.clone(),
            ),
        ],
        None,
        move |source, nominal_hz| {
            let plan = service::stored_plan(source, nominal_hz)?;
            let config = analysis::spectrum::WelchConfig::hann(len);
            let (rate, psds) = analysis::spectrum::welch_over_segments(&plan, source, &config)?;
            let bands = analyses::third_octave_document(rate, &psds, len, min_hz, max_hz, None)?;
            Ok(vec![
                service::to_value(analyses::spectrum_document(rate, psds, len, peaks)?)?,
                service::to_value(bands)?,
            ])
        },
    )
    .await;
    let (spectrum, bands) = match together {
        Ok(mut docs) if docs.len() == 2 => {
            let bands = docs.pop();
            (docs.pop(), bands)
        }
        // One of the two does not apply (a stream too short for a Welch segment, a
        // rate too low for the bands): each on its own, the other kept.
        Err(e) if e.status() == StatusCode::UNPROCESSABLE_ENTITY => {
            let spectrum = service::cached_replay(
                state,
                stream,
                samples,
                crate::db::analyses::AnalysisKind::Spectrum,
                spectrum_parameters,
                None,
                move |source, nominal_hz| {
                    let plan = service::stored_plan(source, nominal_hz)?;
                    service::to_value(analyses::spectrum_of(&plan, source, len, peaks)?)
                },
            )
            .await;
            let bands = service::cached_replay(
                state,
                stream,
                samples,
                crate::db::analyses::AnalysisKind::ThirdOctave,
                band_parameters,
                None,
                move |source, nominal_hz| {
                    let plan = service::stored_plan(source, nominal_hz)?;
                    service::to_value(analyses::third_octave_of(
                        &plan, source, len, min_hz, max_hz, None,
                    )?)
                },
            )
            .await;
            (optional(spectrum)?, optional(bands)?)
        }
        Ok(_) => return Err(ApiError::internal("two analyses")),
        Err(e) => return Err(e),
    };
    Ok((typed(spectrum)?, typed(bands)?))
}

/// The exposure-assessment report of a session: subject code (no names), session and
/// equipment, sensors and calibration status, method, per-axis table, a_hv, A(8),
/// VDV and points against the Directive's action and limit values, times to reach
/// them, charts (time history, running r.m.s., PSD, one-third-octave bands),
/// warnings, and model against measurement. Every figure is the stored analysis the
/// exposure endpoint serves with the same `kind` and `exposure_hours`.
#[utoipa::path(get, path = "/api/v1/sessions/{id}/report", tag = "reports",
    params(("id" = i64, Path, description = "Session id"), SessionReportQuery),
    responses(
        (status = 200, description = "PDF (application/pdf), HTML (text/html), the report document (JSON) or the per-axis CSV (text/csv)", body = Object),
        (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn session_report(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<SessionReportQuery>,
) -> ApiResult<Response> {
    let session = authorized_session(&state, &principal, id, Need::Read).await?;
    let streams = db::streams::list_for_session(&state.db, id).await?;
    let kind = q.kind.unwrap_or_else(|| {
        crate::placement::session_kind(streams.iter().map(|s| s.placement.as_str()))
    });
    let hours = q.exposure_hours.unwrap_or(8.0);
    analysis::exposure::daily::check_exposure_hours("exposure_hours", hours)?;
    let running = q.running_rms.unwrap_or(RunningRms::Linear);
    let subject = db::subjects::get(&state.db, session.subject_id)
        .await?
        .ok_or_else(|| ApiError::not_found("subject"))?;
    let study = db::studies::get(&state.db, session.study_id)
        .await?
        .ok_or_else(|| ApiError::not_found("study"))?;
    // Co-located sensors: each stream beside one labelled `reference` at its placement.
    let mut pairs = Vec::new();
    for reference in streams
        .iter()
        .filter(|s| s.label.as_deref() == Some("reference") && s.sample_count > 0)
    {
        for test in streams.iter().filter(|s| {
            s.placement == reference.placement && s.id != reference.id && s.sample_count > 0
        }) {
            pairs.push((test.clone(), reference.clone()));
        }
    }
    let mut inputs = Vec::new();
    for stream in streams {
        if stream.sample_count > 0 {
            let posture = &session.posture;
            inputs.push(
                stream_inputs(
                    &state,
                    stream,
                    posture,
                    study.budget(),
                    kind,
                    hours,
                    running,
                )
                .await?,
            );
        }
    }
    let model_run = match db::analyses::latest_for_session(&state.db, id, MODEL_COMPARISON).await? {
        Some(stored) => {
            let placement = match stored.stream_id {
                Some(sid) => db::streams::get(&state.db, sid).await?.map(|s| s.placement),
                None => None,
            };
            Some(report::ModelRun {
                parameters: stored.parameters.0,
                result: stored.result.0,
                placement: placement.unwrap_or_else(|| "measured".into()),
                computed_at: stored
                    .created_at
                    .to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
            })
        }
        None => None,
    };
    let mut doc =
        report::session_document(&session, &subject, &study, kind, hours, running, inputs);
    doc.model = report::model_comparison(model_run.as_ref());
    for (test, reference) in pairs {
        let query = super::agreement::AgreementQuery {
            test: test.id,
            reference: reference.id,
            axis: None,
            kind: Some(kind),
            segment_len: None,
        };
        match super::agreement::agreement(&state, id, query).await {
            Ok(agreement) => doc
                .agreements
                .push(report::agreement_section(&test, &reference, &agreement)),
            Err(e) if e.status() == axum::http::StatusCode::UNPROCESSABLE_ENTITY => {
                doc.warnings.push(vibrolab_reports::document::Notice {
                    code: "agreement_not_computed".into(),
                    message: format!(
                        "stream {} against the reference stream {}: {}",
                        test.id,
                        reference.id,
                        e.problem().detail
                    ),
                })
            }
            Err(e) => return Err(e),
        }
    }
    let stem = format!(
        "vibrolab-session-{}-{}-report",
        session.id,
        file_stem(&subject.code)
    );
    respond(&state, doc, q.format.unwrap_or_default(), stem).await
}

/// The daily-exposure report of a subject: the tasks of the day (declared values or
/// measured streams, as `POST /exposure/daily`), each task's A_i(8) and points, and
/// the day's A(8), points and status against the action and limit values.
#[utoipa::path(post, path = "/api/v1/exposure/daily/report", tag = "reports",
    params(DailyReportQuery), request_body = DailyReportRequest,
    responses(
        (status = 200, description = "PDF (application/pdf), HTML (text/html), the report document (JSON) or the task CSV (text/csv)", body = Object),
        (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn daily_report(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(q): AppQuery<DailyReportQuery>,
    AppJson(req): AppJson<DailyReportRequest>,
) -> ApiResult<Response> {
    let subject = authorized_subject(&state, &principal, req.subject_id, Need::Read).await?;
    let study = db::studies::get(&state.db, subject.study_id)
        .await?
        .ok_or_else(|| ApiError::not_found("study"))?;
    let request_json = serde_json::to_string(&json!({
        "subject_id": req.subject_id,
        "kind": req.kind,
        "tasks": req.tasks.iter().map(|t| json!({"name": t.name, "a_hv_m_s2": t.a_hv_m_s2, "a_w_m_s2": t.a_w_m_s2, "vdv_m_s1_75": t.vdv_m_s1_75, "vdv_measured_s": t.vdv_measured_s, "stream_id": t.stream_id, "duration_h": t.duration_h})).collect::<Vec<_>>(),
    }))
    .map_err(ApiError::internal)?;
    let resolved = stored::resolve_tasks(&state, &principal, req.kind, req.tasks).await?;
    let mut inputs = Vec::with_capacity(resolved.len());
    let mut tasks = Vec::with_capacity(resolved.len());
    for (task, measured) in resolved {
        let source = match &measured {
            Some(m) => format!(
                "stream {} ({}, session {})",
                m.stream.id, m.stream.placement, m.stream.session_id
            ),
            None => "declared".into(),
        };
        inputs.push(TaskInput {
            source,
            a_m_s2: task.value_m_s2(),
            duration_h: task.duration_h,
            input_hash: measured.map(|m| m.input_hash),
        });
        tasks.push(task);
    }
    // The report's headline is the day `POST /exposure/daily` computes (whole-body
    // axis by axis), shown as one value per task.
    let day = stored::day_of(req.kind, &tasks)?;
    let per_axis = matches!(day, stored::Day::WholeBody(_));
    let doc = report::daily_document(
        &subject,
        &study,
        &day.summary(),
        per_axis,
        &inputs,
        &request_json,
    );
    let stem = format!("vibrolab-daily-{}-report", file_stem(&subject.code));
    let format = q.format.unwrap_or_default();
    if matches!(format, ReportFormat::Csv) {
        return Ok((
            [
                (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    format!("attachment; filename=\"{stem}.csv\""),
                ),
            ],
            vibrolab_reports::tasks_csv(&doc),
        )
            .into_response());
    }
    respond(&state, doc, format, stem).await
}
