//! Analyses of stored streams (exposure, spectrum, one-third-octave bands,
//! transmissibility, progress) and the daily exposure builder: the handlers extract
//! their parameters and call the stored-analysis service ([`crate::analyses::service`]),
//! which stores each result with its parameters, input hash and software version and
//! serves it from there when asked again.

use analysis::exposure::{ExposureKind, RunningRms, Task};
use axum::Json;
use axum::extract::{Path, State};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::{AppJson, AppQuery};
use super::sessions::authorized_session;
use super::streams::authorized_stream;
use crate::analyses::service::{
    self, StreamSamples, cached_replay, exposure_defaults, exposure_document, stored_plan, to_value,
};
use crate::analyses::{self, ExposureChoices};
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::db::streams::Stream;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(stream_exposure))
        .routes(routes!(stream_progress))
        .routes(routes!(stream_weighted_signal))
        .routes(routes!(stream_spectrum))
        .routes(routes!(stream_spectrogram))
        .routes(routes!(stream_motion_sickness))
        .routes(routes!(stream_shocks))
        .routes(routes!(stream_third_octave))
        .routes(routes!(session_transmissibility))
        .routes(routes!(daily_exposure))
        .routes(routes!(exposure_uncertainty))
}

/// Exposure parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ExposureQuery {
    /// `hand-arm` (ISO 5349) or `whole-body` (ISO 2631-1); by default the stream's
    /// placement's (`GET /placements`: a handle hand-arm, a seat, floor, deck or
    /// platform whole-body; a body placement its route's, with a `body_placement` warning).
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Daily exposure time (h), default 8.
    pub exposure_hours: Option<f64>,
    /// `linear` (default) or `exponential` 1 s running r.m.s. for MTVV.
    #[param(value_type = Option<String>)]
    pub running_rms: Option<RunningRms>,
    /// Seconds at the start of every segment filtered but not counted (settled
    /// start; default 0: the meter convention, causal from rest).
    pub exclude_start_s: Option<f64>,
}

/// The exposure document of a stream (design.md): per-axis weighted r.m.s., peak,
/// crest factor, VDV, MTVV; a_hv; daily A(8), points, status against the Directive's
/// action and limit values, times to reach them; warnings; method.
#[utoipa::path(get, path = "/api/v1/streams/{id}/exposure", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), ExposureQuery),
    responses((status = 200, description = "The exposure document", body = analysis::exposure::ExposureAssessment), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_exposure(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<ExposureQuery>,
) -> ApiResult<Json<analysis::exposure::ExposureAssessment>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let hours = q.exposure_hours.unwrap_or(8.0);
    analysis::exposure::daily::check_exposure_hours("exposure_hours", hours)?;
    let choices = ExposureChoices {
        running_rms: q.running_rms.unwrap_or(RunningRms::Linear),
        exclude_start_s: check_exclude_start(q.exclude_start_s)?,
    };
    // What the placement and the session's posture add, then the study's uncertainty
    // budget (neither stored: they follow the stream's placement, session and study,
    // not its samples).
    let doc = service::placed_exposure(&state, &stream, q.kind, hours, choices).await?;
    let budget = service::study_budget(&state, &stream).await?;
    Ok(Json(
        doc.with_uncertainty(budget.as_ref())
            .map_err(service::stored_data_error)?,
    ))
}

/// Weighted signal chart parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct WeightedSignalQuery {
    /// `hand-arm` or `whole-body`; by default the stream's placement's, as for the exposure.
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// `linear` (default) or `exponential` 1 s running r.m.s.
    #[param(value_type = Option<String>)]
    pub running_rms: Option<RunningRms>,
    /// Seconds at the start of every segment filtered but not counted (default 0).
    pub exclude_start_s: Option<f64>,
    /// Most buckets of each series (default 1000, 10 … 20 000).
    pub max_points: Option<usize>,
}

/// The frequency-weighted signal of each axis and its 1 s running r.m.s. over the
/// stream, reduced for a chart (bucket extremes), with each axis's MTVV and when it
/// occurred: computed as the exposure is (same weighting, start level and counted
/// samples), so the signal's largest magnitude is the exposure's weighted peak and
/// the running r.m.s.'s highest point its MTVV.
#[utoipa::path(get, path = "/api/v1/streams/{id}/weighted-signal", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), WeightedSignalQuery),
    responses((status = 200, body = analyses::WeightedSignalDocument), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_weighted_signal(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<WeightedSignalQuery>,
) -> ApiResult<Json<Value>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let kind = match q.kind {
        Some(kind) => kind,
        None => exposure_defaults(&state, &stream).await?.kind,
    };
    let choices = ExposureChoices {
        running_rms: q.running_rms.unwrap_or(RunningRms::Linear),
        exclude_start_s: check_exclude_start(q.exclude_start_s)?,
    };
    let max_points = q.max_points.unwrap_or(1000);
    if !(10..=20_000).contains(&max_points) {
        return Err(ApiError::validation(
            "max_points",
            format!("must be between 10 and 20000, got {max_points}"),
        ));
    }
    let samples = StreamSamples::load(&state, &stream).await?;
    let doc = cached_replay(
        &state,
        &stream,
        &samples,
        crate::db::analyses::AnalysisKind::WeightedSignalChart,
        json!({"kind": kind, "running_rms": choices.running_rms,
            "exclude_start_s": choices.exclude_start_s, "max_points": max_points}),
        None,
        move |source, nominal_hz| {
            let chart = analyses::running_rms_chart(source, nominal_hz, kind, choices, max_points)
                .map_err(service::plan_error)?;
            to_value(analyses::WeightedSignalDocument::new(
                kind,
                choices.running_rms,
                chart,
            ))
        },
    )
    .await?;
    Ok(Json(doc))
}

/// The analyses of a stream being computed now.
#[derive(Debug, Serialize, ToSchema)]
pub struct StreamProgress {
    /// The stream.
    pub stream_id: i64,
    /// Each analysis computing, oldest first (empty when none is).
    pub running: Vec<crate::progress::Progress>,
}

/// How far the analyses of a stream being computed are (an exposure, spectrum or
/// report of a long stream takes seconds): poll it while waiting for the answer.
#[utoipa::path(get, path = "/api/v1/streams/{id}/progress", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id")),
    responses((status = 200, body = StreamProgress), (status = 404, body = Problem)))]
async fn stream_progress(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<StreamProgress>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    Ok(Json(StreamProgress {
        stream_id: stream.id,
        running: state.progress.of_stream(stream.id),
    }))
}

/// `exclude_start_s`: finite and ≥ 0, default 0.
pub(crate) fn check_exclude_start(value: Option<f64>) -> ApiResult<f64> {
    match value {
        None => Ok(0.0),
        Some(s) if s.is_finite() && (0.0..=3600.0).contains(&s) => Ok(s),
        Some(s) => Err(ApiError::validation(
            "exclude_start_s",
            format!("must be a number of seconds between 0 and 3600, got {s}"),
        )),
    }
}

/// Spectrum parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SpectrumQuery {
    /// Welch segment length in samples (default 4096, or the record length if shorter).
    pub segment_len: Option<usize>,
    /// Number of peaks per axis (default 5).
    pub peaks: Option<usize>,
}

pub(crate) fn segment_len(requested: Option<usize>, stream: &Stream) -> Result<usize, ApiError> {
    let n = stream.sample_count.max(0) as usize;
    let len = match requested {
        Some(l) if !(16..=1 << 20).contains(&l) => {
            return Err(ApiError::validation(
                "segment_len",
                "must be between 16 and 1048576",
            ));
        }
        Some(l) => l,
        None => 4096.min(n.next_power_of_two() / 2).max(16),
    };
    if len > n {
        return Err(ApiError::validation(
            "segment_len",
            format!("longer than the {n} samples stored"),
        ));
    }
    Ok(len)
}

/// Welch PSD (Hann, 50 % overlap, constant detrend) of each axis with its highest peaks.
#[utoipa::path(get, path = "/api/v1/streams/{id}/spectrum", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), SpectrumQuery),
    responses((status = 200, body = analyses::StreamSpectrum), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_spectrum(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<SpectrumQuery>,
) -> ApiResult<Json<Value>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let len = segment_len(q.segment_len, &stream)?;
    let peaks = q.peaks.unwrap_or(5).min(100);
    let samples = StreamSamples::load(&state, &stream).await?;
    let doc = cached_replay(
        &state,
        &stream,
        &samples,
        crate::db::analyses::AnalysisKind::Spectrum,
        json!({"segment_len": len, "peaks": peaks}),
        None,
        move |source, nominal_hz| {
            let plan = stored_plan(source, nominal_hz)?;
            to_value(analyses::spectrum_of(&plan, source, len, peaks)?)
        },
    )
    .await?;
    Ok(Json(doc))
}

/// Spectrogram parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SpectrogramQuery {
    /// Axis: `x`, `y`, `z` (default `z`).
    pub axis: Option<String>,
    /// Welch segment length (default as for the spectrum, at most 4096).
    pub segment_len: Option<usize>,
    /// Most columns (default 512, at most 4096): consecutive segments are averaged
    /// `segments_per_column` at a time, so a long stream's answer stays bounded.
    pub max_columns: Option<usize>,
}

/// The axis named `x`, `y` or `z` (`z` when not given), as an index.
/// Both streams of a two-stream analysis measured `axis` (a single-axis recording
/// has no other).
///
/// # Errors
/// 422 naming `axis`.
pub(super) fn measured_by_both(
    a: &crate::db::streams::Stream,
    b: &crate::db::streams::Stream,
    axis: usize,
) -> Result<(), ApiError> {
    for s in [a, b] {
        if !s.axes.0[axis] {
            return Err(ApiError::validation(
                "axis",
                format!(
                    "stream {} did not measure axis {} (it holds {})",
                    s.id,
                    ["x", "y", "z"][axis],
                    s.axes.letters()
                ),
            ));
        }
    }
    Ok(())
}

pub(super) fn axis_index(axis: Option<&str>) -> Result<(usize, &'static str), ApiError> {
    match axis.unwrap_or("z") {
        "x" => Ok((0, "x")),
        "y" => Ok((1, "y")),
        "z" => Ok((2, "z")),
        _ => Err(ApiError::validation("axis", "must be x, y or z")),
    }
}

/// The spectrogram of one axis over the stream's longest segment: the Welch
/// periodogram (Hann, 50 % overlap) of each segment, or of each group of
/// `segments_per_column` consecutive segments averaged, at most `max_columns`
/// columns; times from the segment's start.
#[utoipa::path(get, path = "/api/v1/streams/{id}/spectrogram", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), SpectrogramQuery),
    responses((status = 200, body = analysis::spectrum::Spectrogram), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_spectrogram(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<SpectrogramQuery>,
) -> ApiResult<Json<Value>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let (axis, axis_name) = axis_index(q.axis.as_deref())?;
    let len = segment_len(q.segment_len, &stream)?;
    if len > 4096 {
        return Err(ApiError::validation(
            "segment_len",
            "at most 4096 for a spectrogram",
        ));
    }
    let max_columns = q.max_columns.unwrap_or(512);
    if !(1..=4096).contains(&max_columns) {
        return Err(ApiError::validation(
            "max_columns",
            "must be between 1 and 4096",
        ));
    }
    let samples = StreamSamples::load(&state, &stream).await?;
    let doc = cached_replay(
        &state,
        &stream,
        &samples,
        crate::db::analyses::AnalysisKind::Spectrogram,
        json!({"axis": axis_name, "segment_len": len, "max_columns": max_columns}),
        None,
        move |source, nominal_hz| {
            let plan = stored_plan(source, nominal_hz)?;
            to_value(analysis::spectrum::spectrogram_of_longest(
                &plan,
                source,
                axis,
                &analysis::spectrum::WelchConfig::hann(len),
                max_columns,
            )?)
        },
    )
    .await?;
    Ok(Json(doc))
}

/// Motion sickness parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct MotionSicknessQuery {
    /// The exposure (a journey, a shift) to extrapolate the dose to, h (default: none,
    /// the record's dose only).
    pub exposure_hours: Option<f64>,
    /// Seconds at the start of every segment filtered but not counted (Wf settles in
    /// about a minute; default 0).
    pub exclude_start_s: Option<f64>,
}

/// The motion sickness dose MSDV_z of the stream's z axis (ISO 2631-1:1997 clause 9,
/// Wf), with the informative vomiting incidence of Annex D; `meets_minimum_duration`
/// is false below 240 s counted, where the dose of a 0.1–0.5 Hz motion says little.
#[utoipa::path(get, path = "/api/v1/streams/{id}/motion-sickness", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), MotionSicknessQuery),
    responses((status = 200, body = analyses::MotionSicknessDocument), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_motion_sickness(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<MotionSicknessQuery>,
) -> ApiResult<Json<analyses::MotionSicknessDocument>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    if let Some(hours) = q.exposure_hours {
        analysis::exposure::daily::check_exposure_hours("exposure_hours", hours)?;
    }
    let exclude_start_s = check_exclude_start(q.exclude_start_s)?;
    let samples = StreamSamples::load(&state, &stream).await?;
    Ok(Json(
        service::motion_sickness_document(
            &state,
            &stream,
            &samples,
            q.exposure_hours,
            exclude_start_s,
        )
        .await?,
    ))
}

/// Shock parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ShocksQuery {
    /// `hand-arm` or `whole-body`, the weighting's family; by default the stream's
    /// placement's, as for the exposure.
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Axis `x`, `y` or `z`; by default the exposure's dominant one (highest k·a_w
    /// whole-body, highest a_hw hand-arm).
    pub axis: Option<String>,
    /// |a_w| above this is part of an event, m/s²; by default 6 × the axis's weighted
    /// r.m.s. from the exposure.
    pub threshold_m_s2: Option<f64>,
    /// Exceedances closer than this are one event, s (default 0.5).
    pub min_separation_s: Option<f64>,
    /// Seconds at the start of every segment filtered but not counted (default 0).
    pub exclude_start_s: Option<f64>,
}

/// The shock events of one weighted axis of the stream (a scooter's hops, a drill's
/// blows): each event's start, duration, peak and VDV contribution (the largest 100
/// listed, all counted), the record's VDV and the share the events carry: what lies
/// behind a crest factor above 9 or a VDV ratio above 1.75 in the exposure's warnings.
#[utoipa::path(get, path = "/api/v1/streams/{id}/shocks", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), ShocksQuery),
    responses((status = 200, body = analyses::ShocksDocument), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_shocks(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<ShocksQuery>,
) -> ApiResult<Json<analyses::ShocksDocument>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let kind = match q.kind {
        Some(kind) => kind,
        None => exposure_defaults(&state, &stream).await?.kind,
    };
    let exclude_start_s = check_exclude_start(q.exclude_start_s)?;
    let min_separation_s = q
        .min_separation_s
        .unwrap_or(analysis::exposure::shocks::DEFAULT_MIN_SEPARATION_S);
    if !(min_separation_s.is_finite() && (0.0..=60.0).contains(&min_separation_s)) {
        return Err(ApiError::validation(
            "min_separation_s",
            format!("must be between 0 and 60 s, got {min_separation_s}"),
        ));
    }
    if let Some(t) = q.threshold_m_s2
        && !(t.is_finite() && t > 0.0)
    {
        return Err(ApiError::validation(
            "threshold_m_s2",
            format!("must be a positive acceleration in m/s², got {t}"),
        ));
    }
    let axis = q.axis.as_deref().map(|a| axis_index(Some(a))).transpose()?;
    let samples = StreamSamples::load(&state, &stream).await?;
    let request = service::ShocksRequest {
        kind,
        axis: axis.map(|(axis, _)| axis),
        threshold_m_s2: q.threshold_m_s2,
        min_separation_s,
        exclude_start_s,
    };
    Ok(Json(
        service::shocks_document(&state, &stream, &samples, request, None).await?,
    ))
}

/// One-third-octave parameters.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ThirdOctaveQuery {
    /// Lowest band centre (Hz, default 1).
    pub min_hz: Option<f64>,
    /// Highest band centre (Hz, default 400, clipped below Nyquist).
    pub max_hz: Option<f64>,
    /// Welch segment length (default as for the spectrum).
    pub segment_len: Option<usize>,
    /// `hand-arm` or `whole-body`: also each band weighted by the axis's weighting
    /// (Wh; Wd, Wd, Wk) and a_w summed from the bands, `weighted.{x,y,z}`.
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
}

/// One-third-octave band r.m.s. of each axis (base-10 centres, exact and nominal labels);
/// with `kind`, weighted band by band and summed to a_w = √Σ (W_i a_i)².
#[utoipa::path(get, path = "/api/v1/streams/{id}/third-octave", tag = "analyses",
    params(("id" = i64, Path, description = "Stream id"), ThirdOctaveQuery),
    responses((status = 200, body = analyses::StreamThirdOctave), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn stream_third_octave(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<ThirdOctaveQuery>,
) -> ApiResult<Json<Value>> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let len = segment_len(q.segment_len, &stream)?;
    let (min_hz, max_hz) = (q.min_hz.unwrap_or(1.0), q.max_hz.unwrap_or(400.0));
    let samples = StreamSamples::load(&state, &stream).await?;
    let doc = cached_replay(
        &state,
        &stream,
        &samples,
        crate::db::analyses::AnalysisKind::ThirdOctave,
        match q.kind {
            // Unweighted bands keep the key they were stored under.
            None => json!({"segment_len": len, "min_hz": min_hz, "max_hz": max_hz}),
            Some(kind) => {
                json!({"segment_len": len, "min_hz": min_hz, "max_hz": max_hz, "kind": kind})
            }
        },
        None,
        move |source, nominal_hz| {
            let plan = stored_plan(source, nominal_hz)?;
            to_value(analyses::third_octave_of(
                &plan, source, len, min_hz, max_hz, q.kind,
            )?)
        },
    )
    .await?;
    Ok(Json(doc))
}

/// Which streams to relate.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TransmissibilityQuery {
    /// Input stream (e.g. the drill handle).
    pub input: i64,
    /// Output stream (e.g. the elbow).
    pub output: i64,
    /// Axis: `x`, `y`, `z` (default `z`).
    pub axis: Option<String>,
    /// Welch segment length (default 1024).
    pub segment_len: Option<usize>,
}

/// The H1 transmissibility (|H1|, phase, coherence) between two streams of a session
/// recorded on one clock, over their common time span.
#[utoipa::path(get, path = "/api/v1/sessions/{id}/transmissibility", tag = "analyses",
    params(("id" = i64, Path, description = "Session id"), TransmissibilityQuery),
    responses((status = 200, body = StreamTransmissibility), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn session_transmissibility(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<TransmissibilityQuery>,
) -> ApiResult<Json<Value>> {
    authorized_session(&state, &principal, id, Need::Read).await?;
    let input = super::streams::session_stream(&state, id, "input", q.input).await?;
    let output = super::streams::session_stream(&state, id, "output", q.output).await?;
    let (axis_index, axis) = axis_index(q.axis.as_deref())?;
    measured_by_both(&input, &output, axis_index)?;
    let axis = axis.to_string();
    let len = q.segment_len.unwrap_or(1024);
    if !(16..=1 << 20).contains(&len) {
        return Err(ApiError::validation(
            "segment_len",
            "must be between 16 and 1048576",
        ));
    }
    let (input_samples, output_samples) = (
        StreamSamples::load(&state, &input).await?,
        StreamSamples::load(&state, &output).await?,
    );
    let parameters =
        json!({"input": input.id, "output": output.id, "axis": axis, "segment_len": len});
    let (input_id, output_id) = (input.id, output.id);
    let doc = service::cached_streams(
        &state,
        id,
        &output,
        &[(&input, &input_samples), (&output, &output_samples)],
        crate::db::analyses::AnalysisKind::Transmissibility,
        parameters,
        move |sources| {
            let [(mut a, a_nominal), (mut b, b_nominal)]: [_; 2] = sources
                .try_into()
                .map_err(|_| ApiError::internal("two streams"))?;
            let (plan_a, plan_b) = (
                service::stored_plan(&mut a, a_nominal)?,
                service::stored_plan(&mut b, b_nominal)?,
            );
            let config = analysis::spectrum::WelchConfig::hann(len);
            let (grid, t) = analysis::spectrum::transmissibility_on_common_grid(
                &plan_a, &mut a, &plan_b, &mut b, axis_index, &config,
            )?;
            to_value(StreamTransmissibility {
                input: input_id,
                output: output_id,
                axis,
                sample_rate_hz: grid.sample_rate_hz,
                rate_mismatch_corrected_rel: grid.rate_mismatch_rel,
                transmissibility: t,
            })
        },
    )
    .await?;
    Ok(Json(doc))
}

/// The H1 transmissibility of one axis between two streams of a session.
#[derive(Debug, Serialize, ToSchema)]
pub struct StreamTransmissibility {
    /// The input stream (the source side).
    pub input: i64,
    /// The output stream (the body side).
    pub output: i64,
    /// The axis compared.
    pub axis: String,
    /// The common grid's rate (the input's fitted rate), Hz.
    pub sample_rate_hz: f64,
    /// The output's clock mismatch to the input, relative, corrected by interpolation.
    pub rate_mismatch_corrected_rel: f64,
    /// H1 = Pxy / Pxx with its coherence.
    #[serde(flatten)]
    pub transmissibility: analysis::spectrum::Transmissibility,
}

/// One task of the day: a declared vibration value, or a measured stream.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DailyTask {
    /// What the task is.
    pub name: String,
    /// Declared a_hv (hand-arm), or for whole-body the task's highest k-weighted a_w
    /// (every task of the day then gives this form: the tasks are combined one value
    /// each, as before axis-by-axis combination), m/s².
    pub a_hv_m_s2: Option<f64>,
    /// Whole-body: the task's frequency-weighted r.m.s. of each axis before the k
    /// factors, m/s² (`{"x", "y", "z"}`); the day combines each axis over the tasks.
    pub a_w_m_s2: Option<AxisValues>,
    /// Whole-body: the task's VDV of each axis before the k factors, m/s^1.75, measured
    /// over `vdv_measured_s`.
    pub vdv_m_s1_75: Option<AxisValues>,
    /// The duration the VDV was measured over, s.
    pub vdv_measured_s: Option<f64>,
    /// A measured stream whose exposure gives the value (whole-body: each axis's a_w
    /// and VDV, measured over the stream's duration).
    pub stream_id: Option<i64>,
    /// Duration of the task (h).
    pub duration_h: f64,
}

/// A value on each of the three axes.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AxisValues {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// A working day of tasks.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DailyRequest {
    /// `hand-arm` or `whole-body`.
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// The tasks.
    pub tasks: Vec<DailyTask>,
}

/// An uncertainty budget for a_hv or A(8).
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyRequest {
    /// `ahv` (magnitude contributions only) or `a8`.
    pub measurand: analysis::exposure::Measurand,
    /// The value, m/s² (a_hv, or A(8)).
    pub value_m_s2: f64,
    /// The laboratory's budget: each source, what it bears on (`magnitude` or
    /// `duration`) and its relative standard uncertainty (0.1 = 10 %).
    pub contributions: Vec<analysis::exposure::UncertaintyContribution>,
    /// Coverage factor k (default 2, ≈ 95 %).
    pub coverage_factor: Option<f64>,
}

/// The expanded uncertainty of a_hv or A(8) from a laboratory's budget (ISO 5349-2:2001
/// clause 7): u_rel = √Σ (c_i u_i)² with c = 1 for a magnitude and ½ for a duration
/// contribution (A(8) ∝ a_hv · T^½), U = k · u; the answer gives A(8) ± U as `lower_m_s2`
/// … `upper_m_s2` and each contribution's weight. No budget is assumed: the sources
/// (calibration, cross-axis, mounting, sampling, exposure time, operators and tools)
/// are the laboratory's to quantify.
#[utoipa::path(post, path = "/api/v1/exposure/uncertainty", tag = "analyses", request_body = UncertaintyRequest,
    responses((status = 200, body = analysis::exposure::ExpandedUncertainty), (status = 422, body = Problem)))]
async fn exposure_uncertainty(
    _principal: Principal,
    AppJson(request): AppJson<UncertaintyRequest>,
) -> ApiResult<Json<analysis::exposure::ExpandedUncertainty>> {
    Ok(Json(analysis::exposure::expanded_uncertainty(
        request.measurand,
        request.value_m_s2,
        &request.contributions,
        request
            .coverage_factor
            .unwrap_or(analysis::exposure::uncertainty::DEFAULT_COVERAGE_FACTOR),
    )?))
}

/// Daily exposure of several tasks: A(8), points, status, and each task's partial
/// A_i(8) and points. Hand-arm: A(8) = √Σ A_i(8)² (ISO 5349-1 Annex A). Whole-body
/// with `a_w_m_s2` per axis or streams: each axis over the tasks first,
/// A_j(8) = k_j √(Σ a_wj,i² T_i / 8 h), then the highest (Directive 2002/44/EC
/// Annex B.1), with `axes.{x,y,z}`, the daily VDV and the time to reach each value.
#[utoipa::path(post, path = "/api/v1/exposure/daily", tag = "analyses", request_body = DailyRequest,
    responses((status = 200, description = "{kind, exposure_h, a8_m_s2, points, status, partials}; whole-body per axis adds dominant_axis, axes, vdv_m_s1_75, vdv_status and the times to reach the action and limit values", body = DailyDocument), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn daily_exposure(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<DailyRequest>,
) -> ApiResult<Json<DailyDocument>> {
    let tasks = resolve_tasks(&state, &principal, req.kind, req.tasks).await?;
    let tasks: Vec<ResolvedTask> = tasks.into_iter().map(|(task, _)| task).collect();
    Ok(Json(match day_of(req.kind, &tasks)? {
        Day::Tasks(day) => DailyDocument::Tasks(day),
        Day::WholeBody(day) => DailyDocument::WholeBody(day),
    }))
}

/// The daily exposure document: one value per task, or (whole-body with per-axis
/// magnitudes) axis by axis.
#[derive(Debug, serde::Serialize, ToSchema)]
#[serde(untagged)]
pub enum DailyDocument {
    /// Hand-arm, or whole-body from one value per task.
    Tasks(analysis::exposure::WorkdayExposure),
    /// Whole-body, each axis over the tasks.
    WholeBody(Box<analysis::exposure::WholeBodyDay>),
}

/// A task with its magnitude: one value, or (whole-body) one per axis.
#[derive(Debug, Clone)]
pub(crate) struct ResolvedTask {
    pub name: String,
    pub duration_h: f64,
    pub magnitude: Magnitude,
}

/// How a task's vibration is given.
#[derive(Debug, Clone)]
pub(crate) enum Magnitude {
    /// a_hv, or a whole-body task's highest k·a_w.
    One(f64),
    /// Whole-body: a_w of x, y, z before k, with the VDV when measured.
    PerAxis {
        a_w_m_s2: [f64; 3],
        vdv: Option<analysis::exposure::MeasuredVdv>,
    },
}

impl ResolvedTask {
    /// The one value a summary shows: a_hv, or the highest k·a_w.
    pub fn value_m_s2(&self) -> f64 {
        match &self.magnitude {
            Magnitude::One(a) => *a,
            Magnitude::PerAxis { a_w_m_s2, .. } => a_w_m_s2
                .iter()
                .zip(WHOLE_BODY_K)
                .map(|(a, k)| a * k)
                .fold(0.0, f64::max),
        }
    }
}

/// The whole-body k factors of the day (ISO 2631-1 health, seated; the Directive
/// applies them to standing workers too).
const WHOLE_BODY_K: [f64; 3] = analysis::exposure::assessment::WHOLE_BODY_SEATED_HEALTH_K;

/// A day: one value per task, or whole-body axis by axis.
pub(crate) enum Day {
    Tasks(analysis::exposure::WorkdayExposure),
    WholeBody(Box<analysis::exposure::WholeBodyDay>),
}

impl Day {
    /// The day as one value per task (the report's table).
    pub fn summary(&self) -> analysis::exposure::WorkdayExposure {
        match self {
            Self::Tasks(day) => day.clone(),
            Self::WholeBody(day) => day.summary(),
        }
    }
}

/// The day of `tasks`, errors naming the API's fields. Whole-body tasks given per
/// axis (or by stream) are combined axis by axis; a day mixing them with tasks of one
/// value is refused, since a value on no axis cannot join an axis's sum.
pub(crate) fn day_of(kind: ExposureKind, tasks: &[ResolvedTask]) -> ApiResult<Day> {
    let per_axis = tasks
        .iter()
        .position(|t| matches!(t.magnitude, Magnitude::PerAxis { .. }));
    if let (ExposureKind::WholeBody, Some(first)) = (kind, per_axis) {
        let mut axis_tasks = Vec::with_capacity(tasks.len());
        for (i, task) in tasks.iter().enumerate() {
            let Magnitude::PerAxis { a_w_m_s2, vdv } = &task.magnitude else {
                return Err(ApiError::validation(
                    format!("tasks[{i}].a_hv_m_s2"),
                    format!(
                        "tasks[{first}] gives each axis, so every task of a whole-body day must: give \
                         a_w_m_s2 {{x, y, z}} (before the k factors) or a stream_id"
                    ),
                ));
            };
            axis_tasks.push(analysis::exposure::WholeBodyTask {
                name: task.name.clone(),
                a_w_m_s2: *a_w_m_s2,
                duration_h: task.duration_h,
                vdv: *vdv,
            });
        }
        return analysis::exposure::whole_body_day(&axis_tasks, WHOLE_BODY_K)
            .map(|day| Day::WholeBody(Box::new(day)))
            .map_err(ApiError::from);
    }
    let tasks: Vec<Task> = tasks
        .iter()
        .map(|t| Task {
            name: t.name.clone(),
            a_m_s2: t.value_m_s2(),
            duration_h: t.duration_h,
        })
        .collect();
    analysis::exposure::daily_exposure(kind, &tasks)
        .map(Day::Tasks)
        .map_err(|e| {
            // The core names `tasks[i].a_m_s2`; the API field is `a_hv_m_s2`.
            let field = e.field().replace(".a_m_s2", ".a_hv_m_s2");
            ApiError::from(e).with_field(field)
        })
}

/// The stream a task's magnitude was measured on, and the hash of its samples.
pub(crate) struct MeasuredOn {
    pub stream: Stream,
    pub input_hash: String,
}

/// The tasks of a day with their magnitudes: declared, or from the exposure document
/// of a measured stream the principal may read (which is returned with the task).
pub(crate) async fn resolve_tasks(
    state: &AppState,
    principal: &Principal,
    kind: ExposureKind,
    input: Vec<DailyTask>,
) -> ApiResult<Vec<(ResolvedTask, Option<MeasuredOn>)>> {
    if input.len() > 100 {
        return Err(ApiError::validation("tasks", "at most 100 tasks"));
    }
    let mut tasks = Vec::with_capacity(input.len());
    for (i, t) in input.into_iter().enumerate() {
        let field = |name: &str| format!("tasks[{i}].{name}");
        if kind == ExposureKind::HandArm
            && let Some(name) = [
                (t.a_w_m_s2.is_some(), "a_w_m_s2"),
                (t.vdv_m_s1_75.is_some(), "vdv_m_s1_75"),
                (t.vdv_measured_s.is_some(), "vdv_measured_s"),
            ]
            .into_iter()
            .find_map(|(given, name)| given.then_some(name))
        {
            return Err(ApiError::validation(
                field(name),
                "is for whole-body tasks; a hand-arm task gives a_hv_m_s2 or a stream_id",
            ));
        }
        if t.vdv_m_s1_75.is_some() != t.vdv_measured_s.is_some() {
            return Err(ApiError::validation(
                field(if t.vdv_m_s1_75.is_some() {
                    "vdv_measured_s"
                } else {
                    "vdv_m_s1_75"
                }),
                "vdv_m_s1_75 and vdv_measured_s go together",
            ));
        }
        if t.vdv_m_s1_75.is_some() && t.a_w_m_s2.is_none() {
            return Err(ApiError::validation(
                field("vdv_m_s1_75"),
                "goes with a_w_m_s2 (each axis's r.m.s.)",
            ));
        }
        let mut measured = None;
        let magnitude = match (t.a_hv_m_s2, t.a_w_m_s2, t.stream_id) {
            (Some(a), None, None) => Magnitude::One(a),
            (None, Some(a_w), None) => Magnitude::PerAxis {
                a_w_m_s2: [a_w.x, a_w.y, a_w.z],
                vdv: t.vdv_m_s1_75.zip(t.vdv_measured_s).map(|(v, measured_s)| {
                    analysis::exposure::MeasuredVdv {
                        vdv_m_s1_75: [v.x, v.y, v.z],
                        measured_s,
                    }
                }),
            },
            (None, None, Some(stream_id)) => {
                let stream = authorized_stream(state, principal, stream_id, Need::Read).await?;
                let hours = t
                    .duration_h
                    .clamp(1e-3, analysis::exposure::daily::MAX_EXPOSURE_H);
                let samples = StreamSamples::load(state, &stream).await?;
                let doc = exposure_document(
                    state,
                    &stream,
                    &samples,
                    kind,
                    hours,
                    ExposureChoices::default(),
                )
                .await?;
                let doc: analysis::exposure::ExposureAssessment =
                    serde_json::from_value(doc).map_err(ApiError::internal)?;
                let magnitude = match kind {
                    ExposureKind::HandArm => Magnitude::One(doc.a_hv_m_s2.ok_or_else(|| {
                        ApiError::internal("a hand-arm exposure document without a_hv")
                    })?),
                    ExposureKind::WholeBody => {
                        let a = &doc.axes;
                        Magnitude::PerAxis {
                            a_w_m_s2: [&a.x, &a.y, &a.z].map(|axis| axis.weighted_rms_m_s2),
                            vdv: (doc.duration_s > 0.0).then_some(
                                analysis::exposure::MeasuredVdv {
                                    vdv_m_s1_75: [&a.x, &a.y, &a.z].map(|axis| axis.vdv_m_s1_75),
                                    measured_s: doc.duration_s,
                                },
                            ),
                        }
                    }
                };
                measured = Some(MeasuredOn {
                    stream,
                    input_hash: samples.input_hash,
                });
                magnitude
            }
            _ => {
                return Err(ApiError::validation(
                    format!("tasks[{i}]"),
                    match kind {
                        ExposureKind::HandArm => "give exactly one of a_hv_m_s2 and stream_id",
                        ExposureKind::WholeBody => {
                            "give exactly one of a_w_m_s2, a_hv_m_s2 and stream_id"
                        }
                    },
                ));
            }
        };
        tasks.push((
            ResolvedTask {
                name: t.name,
                duration_h: t.duration_h,
                magnitude,
            },
            measured,
        ));
    }
    Ok(tasks)
}
