//! Agreement of two co-located sensors of a session (the Arduino beside a
//! professional accelerometer): `GET /sessions/{id}/agreement`, per axis the lag,
//! the weighted r.m.s. ratio, Bland–Altman limits over 1-s windows, band ratios, H1
//! and coherence, and the flat correction ([`analysis::agreement`]).

use std::collections::BTreeMap;

use analysis::agreement::{AgreementConfig, AxisAgreement, axis_agreement};
use analysis::exposure::ExposureKind;
use analysis::exposure::assessment::axis_weightings;
use axum::Json;
use axum::extract::{Path, State};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::analyses::axis_index;
use super::extract::AppQuery;
use super::sessions::authorized_session;
use super::streams::session_stream;
use crate::analyses::service::{self, StreamSamples, stored_plan, to_value};
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::db;
use crate::domain::Calibration;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(session_agreement))
        .routes(routes!(apply_agreement_correction))
        .routes(routes!(store_frequency_response))
}

/// Pairs compared at most per axis (the first of the two streams' common span): 20
/// minutes at 1 kHz. Side-by-side comparisons are minutes long; the pairs are held
/// in memory (16 bytes each, a few copies while weighted and transformed).
pub const MAX_AGREEMENT_PAIRS: usize = 1_200_000;

/// Which streams to compare.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct AgreementQuery {
    /// The sensor under test (e.g. the Arduino's stream).
    pub test: i64,
    /// The reference sensor's stream, at the same place at the same time.
    pub reference: i64,
    /// One axis, `x`, `y` or `z`; by default all three.
    pub axis: Option<String>,
    /// The weighting of the r.m.s. values: `hand-arm` (Wh, the default) or
    /// `whole-body` (Wd on x and y, Wk on z).
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Welch segment length of the spectra (default 1024).
    pub segment_len: Option<usize>,
}

/// The agreement of a test sensor with a reference, axis by axis.
#[derive(Debug, Serialize, ToSchema)]
pub struct SensorAgreement {
    /// The test sensor's stream.
    pub test: i64,
    /// The reference sensor's stream.
    pub reference: i64,
    /// The weighting's exposure kind (`hand-arm`, `whole-body`).
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// Whose grid the pairs are on: `reference`, or `test` when the test sensor
    /// samples faster (the slower record is interpolated onto the faster's grid).
    pub grid: &'static str,
    /// The common grid's rate (that record's fitted rate), Hz.
    pub sample_rate_hz: f64,
    /// The clock mismatch corrected by the interpolation: the reference's fitted rate
    /// over the test's, over their declared ratio, minus 1.
    pub rate_mismatch_corrected_rel: f64,
    /// Seconds of the common span compared.
    pub compared_s: f64,
    /// True when the common span was longer than the [`MAX_AGREEMENT_PAIRS`] compared.
    pub truncated: bool,
    /// Per axis (`x`, `y`, `z`).
    pub axes: BTreeMap<String, AxisAgreement>,
}

/// How a test sensor agrees with a reference beside it (same session, one clock):
/// per axis the lag found by cross-correlation (`lag_s`, positive when the test is
/// later), the weighted r.m.s. ratio test / reference, Bland–Altman bias and 95 %
/// limits of agreement over 1-s lag-corrected windows, one-third-octave band ratios,
/// H1 and coherence, and the gain and offset that bring the test onto the reference.
#[utoipa::path(get, path = "/api/v1/sessions/{id}/agreement", tag = "analyses",
    params(("id" = i64, Path, description = "Session id"), AgreementQuery),
    responses((status = 200, body = SensorAgreement), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn session_agreement(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<AgreementQuery>,
) -> ApiResult<Json<Value>> {
    authorized_session(&state, &principal, id, Need::Read).await?;
    agreement(&state, id, q).await.map(Json)
}

/// The agreement document of `q` in session `id` (stored, or computed and stored).
pub(crate) async fn agreement(state: &AppState, id: i64, q: AgreementQuery) -> ApiResult<Value> {
    let test = session_stream(state, id, "test", q.test).await?;
    let reference = session_stream(state, id, "reference", q.reference).await?;
    if test.id == reference.id {
        return Err(ApiError::validation(
            "test",
            "is the reference: compare two different streams",
        ));
    }
    // Only the axes both streams measured are compared.
    let both = |a: usize| test.axes.0[a] && reference.axes.0[a];
    let axes: Vec<(usize, &'static str)> = match q.axis.as_deref() {
        None => [(0, "x"), (1, "y"), (2, "z")]
            .into_iter()
            .filter(|(a, _)| both(*a))
            .collect(),
        axis => {
            let (a, name) = axis_index(axis)?;
            super::analyses::measured_by_both(&test, &reference, a)?;
            vec![(a, name)]
        }
    };
    if axes.is_empty() {
        return Err(ApiError::validation(
            "reference",
            "the two streams measured no axis in common",
        ));
    }
    let kind = q.kind.unwrap_or(ExposureKind::HandArm);
    let segment_len = q.segment_len.unwrap_or(1024);
    if !(16..=1 << 20).contains(&segment_len) {
        return Err(ApiError::validation(
            "segment_len",
            "must be between 16 and 1048576",
        ));
    }
    let (reference_samples, test_samples) = (
        StreamSamples::load(state, &reference).await?,
        StreamSamples::load(state, &test).await?,
    );
    let parameters = json!({
        "test": test.id, "reference": reference.id, "kind": kind,
        "axes": axes.iter().map(|(_, a)| *a).collect::<Vec<_>>(), "segment_len": segment_len,
    });
    let (test_id, reference_id) = (test.id, reference.id);
    service::cached_streams(
        state,
        id,
        &test,
        &[(&reference, &reference_samples), (&test, &test_samples)],
        crate::db::analyses::AnalysisKind::Agreement,
        parameters,
        move |sources| {
            let [(mut r, r_nominal), (mut t, t_nominal)]: [_; 2] = sources
                .try_into()
                .map_err(|_| ApiError::internal("two streams"))?;
            let (plan_r, plan_t) = (
                stored_plan(&mut r, r_nominal)?,
                stored_plan(&mut t, t_nominal)?,
            );
            let rate =
                |p: &analysis::timebase::SegmentPlan| p.longest().map_or(0.0, |s| s.sample_rate_hz);
            let on_test_grid = rate(&plan_t)
                > rate(&plan_r) * (1.0 + analysis::common_grid::MAX_RATE_MISMATCH_REL);
            let weightings = axis_weightings(kind);
            let mut result = SensorAgreement {
                test: test_id,
                reference: reference_id,
                kind,
                grid: if on_test_grid { "test" } else { "reference" },
                sample_rate_hz: 0.0,
                rate_mismatch_corrected_rel: 0.0,
                compared_s: 0.0,
                truncated: false,
                axes: BTreeMap::new(),
            };
            for (axis, name) in axes {
                let (mut reference_values, mut test_values) = (Vec::new(), Vec::new());
                let mut keep = |reference: &[f64], test: &[f64]| {
                    let room = MAX_AGREEMENT_PAIRS.saturating_sub(reference_values.len());
                    let take = room.min(reference.len());
                    reference_values.extend_from_slice(&reference[..take]);
                    test_values.extend_from_slice(&test[..take]);
                    Ok(())
                };
                // The slower record is interpolated onto the faster's grid (a 400 Hz
                // Arduino beside a 1 kHz reference, or the other way round).
                let grid = if on_test_grid {
                    analysis::common_grid::pair_on_common_grid_at(
                        &plan_t,
                        &mut t,
                        &plan_r,
                        &mut r,
                        t_nominal / r_nominal,
                        axis,
                        &mut |test, reference| keep(reference, test),
                    )?
                } else {
                    analysis::common_grid::pair_on_common_grid_at(
                        &plan_r,
                        &mut r,
                        &plan_t,
                        &mut t,
                        r_nominal / t_nominal,
                        axis,
                        &mut keep,
                    )?
                };
                let sample_rate = analysis::units::SampleRate::new(grid.sample_rate_hz)?;
                let mut config = AgreementConfig::new(weightings[axis].0);
                config.segment_len = segment_len;
                // Above 0.4 × the slower record's rate there is nothing of it to compare.
                config.max_band_hz = Some(0.4 * rate(&plan_r).min(rate(&plan_t)));
                let agreement =
                    axis_agreement(&reference_values, &test_values, sample_rate, &config).map_err(
                        |e| match e {
                            analysis::Error::Source { .. } => ApiError::from(e),
                            e => ApiError::validation(e.field(), format!("axis {name}: {e}")),
                        },
                    )?;
                result.sample_rate_hz = grid.sample_rate_hz;
                // Always the reference's clock over the test's, whichever grid.
                result.rate_mismatch_corrected_rel = if on_test_grid {
                    1.0 / (1.0 + grid.rate_mismatch_rel) - 1.0
                } else {
                    grid.rate_mismatch_rel
                };
                result.compared_s = reference_values.len() as f64 / grid.sample_rate_hz;
                result.truncated = grid.pairs > reference_values.len();
                result.axes.insert(name.to_string(), agreement);
            }
            to_value(result)
        },
    )
    .await
}

/// Which comparison's correction to apply.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct CorrectionQuery {
    /// The sensor under test, whose registered sensor gets the calibration.
    pub test: i64,
    /// The reference sensor's stream.
    pub reference: i64,
    /// The weighting the gains are matched under (default `hand-arm`).
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
}

/// The calibration written, and the comparison it came from.
#[derive(Debug, Serialize, ToSchema)]
pub struct AppliedCorrection {
    /// The sensor calibrated.
    pub sensor_id: i64,
    /// Its calibration now (method `reference_comparison`): a_true = (a_raw − offset) / gain.
    pub calibration: Calibration,
    /// The calibration it replaced.
    pub previous: Option<Calibration>,
}

/// Writes the flat correction of a comparison into the test stream's sensor as a
/// calibration record (method `reference_comparison`), composed with the calibration
/// the test stream was read with, so the sensor's next captures read as the
/// reference does. Audit-logged; researchers and admins.
#[utoipa::path(post, path = "/api/v1/sessions/{id}/agreement/correction", tag = "analyses",
    params(("id" = i64, Path, description = "Session id"), CorrectionQuery),
    responses((status = 200, body = AppliedCorrection), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn apply_agreement_correction(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<CorrectionQuery>,
) -> ApiResult<Json<AppliedCorrection>> {
    let (test, sensor) = test_sensor(&state, &principal, id, q.test).await?;
    let sensor_id = sensor.id;
    let doc = agreement(
        &state,
        id,
        AgreementQuery {
            test: q.test,
            reference: q.reference,
            axis: None,
            kind: q.kind,
            segment_len: None,
        },
    )
    .await?;
    let read_with = test.calibration.as_ref().map(|c| c.0.clone());
    let calibration = composed_calibration(&doc, read_with.as_ref())?;
    calibration
        .validate()
        .map_err(|(field, message)| ApiError::validation(field, message))?;
    let previous = sensor.calibration.clone();
    let detail = format!(
        "reference_comparison session={id} test={} reference={} offset_m_s2={:?} gain={:?}",
        q.test, q.reference, calibration.offset_m_s2, calibration.gain
    );
    super::sensors::store_calibration(&state, &principal, sensor, &calibration, &detail).await?;
    Ok(Json(AppliedCorrection {
        sensor_id,
        calibration,
        previous,
    }))
}

/// The test stream `test` of session `id` and its registered sensor, which a
/// researcher (or an admin) allowed to write the session is about to change.
///
/// # Errors
/// 403 for another role; 404 for the session; 422 naming `test` when the stream is
/// not the session's or has no registered sensor.
async fn test_sensor(
    state: &AppState,
    principal: &Principal,
    id: i64,
    test: i64,
) -> ApiResult<(crate::db::streams::Stream, crate::db::sensors::Sensor)> {
    crate::auth::access::require_researcher(principal)?;
    authorized_session(state, principal, id, Need::Write).await?;
    let test = session_stream(state, id, "test", test).await?;
    let sensor_id = test.sensor_id.ok_or_else(|| {
        ApiError::validation(
            "test",
            "the test stream has no registered sensor (set its sensor_id)",
        )
    })?;
    let sensor = db::sensors::get(&state.db, sensor_id)
        .await?
        .ok_or_else(|| ApiError::validation("test", "the test stream's sensor no longer exists"))?;
    Ok((test, sensor))
}

/// Which comparison measures the frequency response.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct FrequencyResponseQuery {
    /// The sensor under test, whose registered sensor keeps the response.
    pub test: i64,
    /// The reference sensor's stream.
    pub reference: i64,
    /// The weighting of the comparison's r.m.s. values (default `hand-arm`; the band
    /// ratios and H1 are of the unweighted signals).
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Welch segment length of H1 (default 1024; longer resolves lower frequencies).
    pub segment_len: Option<usize>,
}

/// Measures the test stream's sensor's frequency response against the reference
/// beside it (a sweep or broadband vibration on a shaker): per axis the comparison's
/// one-third-octave band ratios (sensor / reference) with their coherence and H1
/// (magnitude, phase, coherence per bin), kept with the sensor
/// (`GET /sensors/{id}/frequency-response`) and charted on its page. Audit-logged;
/// researchers and admins.
#[utoipa::path(post, path = "/api/v1/sessions/{id}/agreement/frequency-response", tag = "analyses",
    params(("id" = i64, Path, description = "Session id"), FrequencyResponseQuery),
    responses((status = 201, body = crate::db::sensors::FrequencyResponseRecord), (status = 403, body = Problem),
        (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn store_frequency_response(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<FrequencyResponseQuery>,
) -> ApiResult<(
    axum::http::StatusCode,
    Json<crate::db::sensors::FrequencyResponseRecord>,
)> {
    let (_, sensor) = test_sensor(&state, &principal, id, q.test).await?;
    let sensor_id = sensor.id;
    let doc = agreement(
        &state,
        id,
        AgreementQuery {
            test: q.test,
            reference: q.reference,
            axis: None,
            kind: q.kind,
            segment_len: q.segment_len,
        },
    )
    .await?;
    let response = frequency_response_of(&doc);
    let record = db::sensors::store_frequency_response(
        &state.db,
        sensor_id,
        (id, q.test, q.reference),
        &response,
    )
    .await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "sensor.frequency_response",
        &format!("sensor:{sensor_id}"),
        &format!("session={id} test={} reference={}", q.test, q.reference),
    )
    .await?;
    Ok((axum::http::StatusCode::CREATED, Json(record)))
}

/// The part of an agreement document a sensor keeps as its frequency response.
fn frequency_response_of(doc: &Value) -> Value {
    let mut axes = serde_json::Map::new();
    if let Some(all) = doc["axes"].as_object() {
        for (axis, a) in all {
            // H1 as far as the bands reach (the slower record's 0.4 fs, or the grid's):
            // the top band's upper edge.
            let top_hz = a["bands"]
                .as_array()
                .and_then(|b| b.last())
                .and_then(|b| b["nominal_hz"].as_f64())
                .map_or(f64::INFINITY, |f| f * 2f64.powf(1.0 / 6.0));
            let h1 = &a["frequency_response"];
            let frequency: Vec<f64> = h1["frequency_hz"]
                .as_array()
                .map(|f| f.iter().filter_map(Value::as_f64).collect())
                .unwrap_or_default();
            let kept = frequency.iter().take_while(|f| **f <= top_hz).count();
            let cut = |key: &str| -> Vec<Value> {
                h1[key]
                    .as_array()
                    .map(|v| v.iter().take(kept).cloned().collect())
                    .unwrap_or_default()
            };
            axes.insert(
                axis.clone(),
                json!({
                    "bands": a["bands"],
                    "a_w_ratio": a["a_w_ratio"],
                    "h1": {
                        "frequency_hz": cut("frequency_hz"), "magnitude": cut("magnitude"),
                        "phase_rad": cut("phase_rad"), "coherence": cut("coherence"),
                        "df_hz": h1["df_hz"], "segments": h1["segments"],
                    },
                }),
            );
        }
    }
    json!({
        "kind": doc["kind"], "sample_rate_hz": doc["sample_rate_hz"], "compared_s": doc["compared_s"],
        "axes": axes,
    })
}

/// The calibration that reads the test sensor's raw values as the reference: the
/// comparison's correction t' = g·t + o on values read with `read_with`
/// (t = (raw − o₁) / g₁, or raw), composed into a_true = (raw − o₂) / g₂ with
/// g₂ = g₁ / g and o₂ = o₁ − o · g₂.
fn composed_calibration(doc: &Value, read_with: Option<&Calibration>) -> ApiResult<Calibration> {
    let (mut offset_m_s2, mut gain) = ([0.0; 3], [1.0; 3]);
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let (o1, g1) = read_with.map_or((0.0, 1.0), |c| (c.offset_m_s2[i], c.gain[i]));
        if doc["axes"].get(axis).is_none() {
            // An axis the pair did not both measure keeps the calibration it had.
            (offset_m_s2[i], gain[i]) = (o1, g1);
            continue;
        }
        let correction = &doc["axes"][axis]["correction"];
        let (g, o) = (
            correction["gain"].as_f64(),
            correction["offset_m_s2"].as_f64(),
        );
        let (Some(g), Some(o)) = (g, o) else {
            return Err(ApiError::validation(
                "test",
                format!("axis {axis}: the comparison gives no finite correction"),
            ));
        };
        if !(g.is_finite() && g > 0.0 && o.is_finite()) {
            return Err(ApiError::validation(
                "test",
                format!("axis {axis}: the comparison gives no finite correction"),
            ));
        }
        gain[i] = g1 / g;
        offset_m_s2[i] = o1 - o * gain[i];
    }
    Ok(Calibration {
        offset_m_s2,
        gain,
        date: chrono::Utc::now().date_naive(),
        method: "reference_comparison".into(),
    })
}
