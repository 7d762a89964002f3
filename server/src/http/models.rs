//! Biomechanical models: templates, modal solution, FRF, time response and fits.
//! Pure computation (`analysis::modal`), run on the CPU pool; any signed-in user.

use analysis::modal::{self, FrequencyGrid, FrfInput, ModelSpec, TimeExcitation};
use axum::Json;
use axum::extract::State;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::AppJson;
use crate::analyses::service::StreamSamples;
use crate::auth::Principal;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// The kind under which model comparisons are stored with their session.
pub(crate) const MODEL_COMPARISON: crate::db::analyses::AnalysisKind =
    crate::db::analyses::AnalysisKind::ModelComparison;
/// The kind a comparison not saved to the report is stored under (cached, never
/// reported).
const MODEL_COMPARISON_LOOK: crate::db::analyses::AnalysisKind =
    crate::db::analyses::AnalysisKind::ModelComparisonLook;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_templates))
        .routes(routes!(solve_model))
        .routes(routes!(model_frf))
        .routes(routes!(model_response))
        .routes(routes!(fit_model))
        .routes(routes!(compare_model))
}

fn to_value(v: impl serde::Serialize) -> Result<Value, ApiError> {
    serde_json::to_value(v).map_err(ApiError::internal)
}

/// Solves a model given as matrices or as a template: the modal document.
pub fn solve_document(spec: &ModelSpec) -> Result<ModalDocument, ApiError> {
    let built = spec.build()?;
    Ok(ModalDocument {
        solution: modal::solve(&built.model)?,
        dof_names: built.dof_names,
    })
}

/// The modal document of a model: its modes and warnings, and the name of each DOF.
#[derive(Debug, Serialize, ToSchema)]
pub struct ModalDocument {
    /// Modes ascending, and warnings.
    #[serde(flatten)]
    pub solution: modal::ModalSolution,
    /// The DOFs, in the order of every mode shape.
    pub dof_names: Vec<String>,
}

/// The model templates, each with its parameter schema (name, unit, default, description).
#[utoipa::path(get, path = "/api/v1/models/templates", tag = "models",
    responses((status = 200, description = "Templates and their parameters", body = Vec<Object>), (status = 401, body = Problem)))]
async fn list_templates(_principal: Principal) -> ApiResult<Json<Value>> {
    Ok(Json(to_value(modal::templates::template_schemas())?))
}

/// Natural pulsations (rad/s) and frequencies (Hz) ascending, mass-normalised mode
/// shapes and damping ratios of `{"mass", "stiffness", "damping"?}` or
/// `{"template", "parameters"}`.
#[utoipa::path(post, path = "/api/v1/models/solve", tag = "models", request_body(content = Object, description = "A model: matrices or a template"),
    responses((status = 200, description = "The modal document", body = ModalDocument), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn solve_model(
    State(state): State<AppState>,
    _principal: Principal,
    AppJson(spec): AppJson<ModelSpec>,
) -> ApiResult<Json<ModalDocument>> {
    Ok(Json(state.run_cpu(move || solve_document(&spec)).await??))
}

/// A frequency-response request.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FrfRequest {
    /// The model.
    #[schema(value_type = Object)]
    pub model: ModelSpec,
    /// Frequencies: `{"frequencies_hz": […]}` or `{"start_hz", "stop_hz", "points", "spacing"}`.
    #[schema(value_type = Object)]
    pub frequencies: FrequencyGrid,
    /// Excitation: `force{dof}`, `force_pattern{force}` or `base{dof, stiffness_n_m, damping_n_s_m}`;
    /// default: the template's base for transmissibility, else a force on DOF 0.
    #[schema(value_type = Option<Object>)]
    pub input: Option<FrfInput>,
}

/// Receptance or base-excitation transmissibility over a frequency grid.
#[utoipa::path(post, path = "/api/v1/models/frf", tag = "models", request_body = FrfRequest,
    responses((status = 200, description = "magnitude and phase per DOF", body = modal::Frf), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn model_frf(
    State(state): State<AppState>,
    _principal: Principal,
    AppJson(req): AppJson<FrfRequest>,
) -> ApiResult<Json<modal::Frf>> {
    let doc = state
        .run_cpu(move || -> ApiResult<modal::Frf> {
            let built = req.model.build()?;
            let frequencies = req.frequencies.frequencies_hz()?;
            if frequencies.len() > 100_000 {
                return Err(ApiError::validation(
                    "frequencies",
                    "at most 100000 frequencies",
                ));
            }
            let input = match req.input {
                Some(i) => i,
                None => match built.base {
                    Some(base) => FrfInput::Base(base),
                    None => FrfInput::Force { dof: 0 },
                },
            };
            Ok(modal::frf(&built.model, &frequencies, &input)?)
        })
        .await??;
    Ok(Json(doc))
}

/// A time-response request.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ResponseRequest {
    /// The model.
    #[schema(value_type = Object)]
    pub model: ModelSpec,
    /// `force{pattern, signal}` or `base_acceleration{influence, acceleration_m_s2}` (e.g. a measured record).
    #[schema(value_type = Object)]
    pub excitation: TimeExcitation,
    /// Sample rate of the excitation (Hz).
    pub sample_rate_hz: f64,
}

/// Time response from rest to an arbitrary excitation (Newmark-β, average acceleration).
#[utoipa::path(post, path = "/api/v1/models/response", tag = "models", request_body = ResponseRequest,
    responses((status = 200, description = "displacement, velocity, acceleration per DOF", body = modal::TimeResponse), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn model_response(
    State(state): State<AppState>,
    _principal: Principal,
    AppJson(req): AppJson<ResponseRequest>,
) -> ApiResult<Json<modal::TimeResponse>> {
    let doc = state
        .run_cpu(move || -> ApiResult<modal::TimeResponse> {
            let built = req.model.build()?;
            let rate = analysis::units::SampleRate::new(req.sample_rate_hz)?;
            Ok(modal::time_response(&built.model, &req.excitation, rate)?)
        })
        .await??;
    Ok(Json(doc))
}

/// Least-squares fit of chosen template parameters to a measured transmissibility.
#[utoipa::path(post, path = "/api/v1/models/fit", tag = "models", request_body(content = Object, description = "model, fit, measurement, input, output_dof"),
    responses((status = 200, description = "Fitted values, residual, goodness of fit", body = modal::FitReport), (status = 401, body = Problem), (status = 422, body = Problem)))]
async fn fit_model(
    State(state): State<AppState>,
    _principal: Principal,
    AppJson(req): AppJson<modal::FitRequest>,
) -> ApiResult<Json<modal::FitReport>> {
    Ok(Json(
        state
            .run_cpu(move || -> ApiResult<modal::FitReport> { Ok(modal::fit_template(&req)?) })
            .await??,
    ))
}

/// Model against measurement.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CompareRequest {
    /// The model.
    #[schema(value_type = Object)]
    pub model: ModelSpec,
    /// The measured stream whose PSD peaks the natural frequencies are set against.
    pub stream_id: i64,
    /// Axis of the stream: `x`, `y`, `z` (default `z`).
    pub axis: Option<String>,
    /// Welch segment length (default 4096, or shorter records' length).
    pub segment_len: Option<usize>,
    /// Measured peaks to consider (default 10).
    pub peaks: Option<usize>,
    /// With `input_stream_id`: the model's transmissibility (template base excitation) is
    /// overlaid on the measured H1 from that stream to `stream_id`, with coherence.
    pub input_stream_id: Option<i64>,
    /// The transmissibility output observed for the overlay: a DOF of a base-coupled
    /// template (default the last), a point of the knee's moving ground (default 0,
    /// `knee_m`), as `GET /models/templates` lists them.
    pub output_dof: Option<usize>,
    /// `true`: keep this comparison as the session's for its report ("Model and
    /// measurement"); default false, a look that changes no report.
    #[serde(default)]
    pub save_to_report: bool,
}

/// The model against a measured stream: each mode beside the nearest measured peak,
/// the measured PSD, and with an input stream the transmissibility overlay.
#[derive(Debug, Serialize, ToSchema)]
pub struct ModelComparison {
    /// Each mode of the model with the nearest measured peak.
    pub modes: Vec<ModeMatch>,
    /// The measured PSD's highest peaks.
    pub measured_peaks: Vec<analysis::spectrum::SpectralPeak>,
    /// The measured PSD (Welch, Hann) of the compared axis.
    pub psd: ComparisonPsd,
    /// The modal solution's warnings.
    pub warnings: Vec<analysis::modal::ModalWarning>,
    /// The model's base transmissibility over the measured H1 (with `input_stream_id`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transmissibility: Option<TransmissibilityOverlay>,
}

/// One mode of the model and the measured peak nearest it.
#[derive(Debug, Serialize, ToSchema)]
pub struct ModeMatch {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Natural angular frequency, rad/s.
    pub omega_rad_s: f64,
    /// The nearest measured peak, Hz.
    pub nearest_peak_hz: Option<f64>,
    /// Peak minus mode, Hz.
    pub difference_hz: Option<f64>,
    /// (peak − mode) / mode.
    pub relative_difference: Option<f64>,
}

/// A measured PSD.
#[derive(Debug, Serialize, ToSchema)]
pub struct ComparisonPsd {
    /// Bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// PSD, (m/s²)²/Hz.
    pub psd_m2_s4_hz: Vec<f64>,
}

/// The model's transmissibility from its base to `output_dof` over the measured H1.
#[derive(Debug, Serialize, ToSchema)]
pub struct TransmissibilityOverlay {
    /// Frequencies (the measured bins above 0 Hz), Hz.
    pub frequency_hz: Vec<f64>,
    /// |H| of the model.
    pub model_magnitude: Vec<f64>,
    /// |H1| measured.
    pub measured_magnitude: Vec<f64>,
    /// Coherence of the measured H1.
    pub coherence: Vec<f64>,
}

/// The thesis's validation in one call: the model's natural frequencies beside the
/// nearest measured PSD peaks of a stream, and optionally the model transmissibility
/// over the measured H1 between two placements, with coherence. The result is stored
/// with the stream's session (and answered from there when asked again): the session's
/// report shows its latest comparison under "Model and measurement".
#[utoipa::path(post, path = "/api/v1/models/compare", tag = "models", request_body = CompareRequest,
    responses((status = 200, description = "modes with nearest peaks; optional transmissibility overlay", body = ModelComparison),
        (status = 401, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn compare_model(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<CompareRequest>,
) -> ApiResult<Json<Value>> {
    use crate::auth::access::Need;
    let output =
        super::streams::authorized_stream(&state, &principal, req.stream_id, Need::Read).await?;
    let input = match req.input_stream_id {
        Some(id) => {
            let s = super::streams::authorized_stream(&state, &principal, id, Need::Read).await?;
            if s.session_id != output.session_id {
                return Err(ApiError::validation(
                    "input_stream_id",
                    "must be a stream of the same session",
                ));
            }
            Some(s)
        }
        None => None,
    };
    let axis = match req.axis.as_deref().unwrap_or("z") {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        _ => return Err(ApiError::validation("axis", "must be x, y or z")),
    };
    super::analyses::measured_by_both(&output, input.as_ref().unwrap_or(&output), axis)?;
    // Stored like the other analyses (keyed by the request and the samples' hashes), so
    // the session's report can show the latest comparison and recompute it.
    let out_samples = StreamSamples::load(&state, &output).await?;
    let in_samples = match &input {
        Some(s) => Some(StreamSamples::load(&state, s).await?),
        None => None,
    };
    let axis_name = ["x", "y", "z"][axis];
    let parameters = serde_json::json!({
        "model": req.model,
        "stream_id": req.stream_id,
        "axis": axis_name,
        "segment_len": req.segment_len,
        "peaks": req.peaks,
        "input_stream_id": req.input_stream_id,
        "output_dof": req.output_dof,
    });
    // The input (when there is one) first: the key's identity is "input+output".
    let mut streams = Vec::with_capacity(2);
    if let (Some(stream), Some(samples)) = (&input, &in_samples) {
        streams.push((stream, samples));
    }
    streams.push((&output, &out_samples));
    let has_input = input.is_some();
    let doc = crate::analyses::service::cached_streams(
        &state,
        output.session_id,
        &output,
        &streams,
        if req.save_to_report {
            MODEL_COMPARISON
        } else {
            MODEL_COMPARISON_LOOK
        },
        parameters,
        move |mut sources| {
            let built = req.model.build()?;
            let solution = modal::solve(&built.model)?;
            let (mut out_source, out_nominal) = sources.pop().expect("the output stream");
            let out_plan = crate::analyses::service::stored_plan(&mut out_source, out_nominal)?;
            let n = out_plan.longest().map_or(0, |l| l.samples);
            let len = req
                .segment_len
                .unwrap_or_else(|| 4096.min((n.next_power_of_two() / 2).max(16)));
            let (_, psd) = analysis::spectrum::welch_of_longest(
                &out_plan,
                &mut out_source,
                axis,
                &analysis::spectrum::WelchConfig::hann(len),
            )?;
            let peaks = psd.peaks(req.peaks.unwrap_or(10).clamp(1, 100))?;
            let modes: Vec<ModeMatch> = solution
                .modes
                .iter()
                .map(|m| {
                    let nearest = peaks.iter().min_by(|a, b| {
                        (a.frequency_hz - m.frequency_hz)
                            .abs()
                            .total_cmp(&(b.frequency_hz - m.frequency_hz).abs())
                    });
                    ModeMatch {
                        frequency_hz: m.frequency_hz,
                        omega_rad_s: m.omega_rad_s,
                        nearest_peak_hz: nearest.map(|p| p.frequency_hz),
                        difference_hz: nearest.map(|p| p.frequency_hz - m.frequency_hz),
                        relative_difference: nearest
                            .map(|p| (p.frequency_hz - m.frequency_hz) / m.frequency_hz),
                    }
                })
                .collect();
            let mut doc = ModelComparison {
                modes,
                measured_peaks: peaks,
                psd: ComparisonPsd {
                    frequency_hz: psd.frequency_hz,
                    psd_m2_s4_hz: psd.psd_m2_s4_hz,
                },
                warnings: solution.warnings.clone(),
                transmissibility: None,
            };
            if has_input {
                let (mut in_source, in_nominal) = sources.pop().expect("the input stream");
                let in_plan = crate::analyses::service::stored_plan(&mut in_source, in_nominal)?;
                let outputs = built.transmissibility_outputs();
                if outputs.is_empty() {
                    return Err(ApiError::validation(
                        "model",
                        "the transmissibility overlay needs a template with a base or a moving ground (sdof, chain, knee_double_pendulum)",
                    ));
                }
                // The overlay's Welch segments are at most the samples the two share.
                use crate::analyses::stored::StoredStream;
                let overlay = |len: usize, a: &mut StoredStream, b: &mut StoredStream| {
                    analysis::spectrum::transmissibility_on_common_grid(
                        &in_plan,
                        a,
                        &out_plan,
                        b,
                        axis,
                        &analysis::spectrum::WelchConfig::hann(len),
                    )
                };
                let measured = match overlay(len, &mut in_source, &mut out_source) {
                    Err(analysis::Error::InvalidParameter { parameter, .. })
                        if parameter == "segment_len" =>
                    {
                        let shared = analysis::common_grid::pair_on_common_grid(
                            &in_plan,
                            &mut in_source,
                            &out_plan,
                            &mut out_source,
                            axis,
                            &mut |_, _| Ok(()),
                        )?
                        .pairs;
                        overlay(shared, &mut in_source, &mut out_source)?.1
                    }
                    other => other?.1,
                };
                let frequencies: Vec<f64> = measured
                    .frequency_hz
                    .iter()
                    .copied()
                    .filter(|f| *f > 0.0)
                    .collect();
                // The last DOF of a base spring (a chain's tip), the first point of a
                // moving ground (the knee), as the template's schema says.
                let output = req.output_dof.unwrap_or(match built.base {
                    Some(_) => outputs.len() - 1,
                    None => 0,
                });
                if output >= outputs.len() {
                    return Err(ApiError::validation(
                        "output_dof",
                        format!("must be < {} (the transmissibility's outputs {outputs:?})", outputs.len()),
                    ));
                }
                let model_magnitude = built
                    .transmissibility(&frequencies)?
                    .iter()
                    .map(|x| x[output].norm())
                    .collect();
                doc.transmissibility = Some(TransmissibilityOverlay {
                    frequency_hz: frequencies,
                    model_magnitude,
                    measured_magnitude: measured.magnitude.get(1..).unwrap_or_default().to_vec(),
                    coherence: measured.coherence.get(1..).unwrap_or_default().to_vec(),
                });
            }
            to_value(doc)
        },
    )
    .await?;
    Ok(Json(doc))
}
