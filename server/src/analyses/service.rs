//! The stored-analysis service: one place that owns what an analysis of a stored
//! stream is stored under (kind, parameters with their defaults, the stream's
//! content digest kept at ingest, its calibration, the software version), the
//! lookup, the computation on the CPU pool (reading the stream chunk by chunk,
//! registered on the progress board while it runs) and the storage of its result.
//! The HTTP handlers (`http/analyses.rs`, `http/reports.rs`, `http/models.rs`)
//! extract their parameters, call it and map its answer.

use analysis::exposure::ExposureKind;
use serde::Serialize;
use serde_json::{Value, json};

use crate::analyses::{self, ExposureChoices, SOFTWARE_VERSION};
use crate::db::analyses::{AnalysisKey, AnalysisKind};
use crate::db::{self, streams::Stream};
use crate::domain::Calibration;
use crate::error::{ApiError, ApiResult};
use crate::samples;
use crate::state::AppState;
use crate::store::ContentDigest;
use crate::telemetry::Metrics;

/// A stream's stored samples as the analyses read them: their identity (the content
/// digest kept at ingest and the calibration snapshot, hashed into the key under which
/// results are stored); a result that must be computed reads the chunks it covers
/// piece by piece ([`StreamSamples::replay`]).
#[derive(Clone)]
pub(crate) struct StreamSamples {
    stream_id: i64,
    content: ContentDigest,
    calibration: Option<Calibration>,
    pub(crate) input_hash: String,
}

impl StreamSamples {
    /// The stream's identity for the cache: its content digest (kept at ingest, one row
    /// read) and calibration.
    pub(crate) async fn load(state: &AppState, stream: &Stream) -> ApiResult<Self> {
        logged_values_hold_no_samples(stream)?;
        let (content, _) = db::streams::content(&state.db, stream.id).await?;
        let calibration = stream.calibration.as_ref().map(|j| j.0.clone());
        let input_hash = samples::input_hash(&content, calibration.as_ref());
        Ok(Self {
            stream_id: stream.id,
            content,
            calibration,
            input_hash,
        })
    }

    /// The chunks the identity covers, to be read piece by piece by a streaming
    /// analysis on the CPU pool (clipping counted against `range_m_s2`).
    pub(crate) fn replay(
        &self,
        state: &AppState,
        stream: &Stream,
        range_m_s2: Option<f64>,
    ) -> crate::analyses::stored::StoredStream {
        crate::analyses::stored::StoredStream::new(
            state.db.clone(),
            tokio::runtime::Handle::current(),
            self.stream_id,
            self.content.chunks(),
            usize::try_from(stream.sample_count).unwrap_or(0),
            self.calibration.clone(),
            range_m_s2,
        )
        .with_measured_axes(stream.axes.0)
    }
}

/// Answers the stored result of analysis `kind` with `parameters` on these samples,
/// or runs `compute` on the CPU pool and stores its result. `compute` gets the
/// stored chunks as a [`crate::analyses::stored::StoredStream`] (clipping counted
/// against `range_m_s2`), read piece by piece: never the whole stream.
pub(crate) async fn cached_replay<F>(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    kind: AnalysisKind,
    parameters: Value,
    range_m_s2: Option<f64>,
    compute: F,
) -> ApiResult<Value>
where
    F: FnOnce(&mut crate::analyses::stored::StoredStream, f64) -> Result<Value, ApiError>
        + Send
        + 'static,
{
    let source = samples.replay(state, stream, range_m_s2);
    let nominal = stream.sample_rate_hz;
    stored_or_computed(state, stream, samples, kind, &parameters, async move {
        // Listed by GET /streams/{id}/progress from now until it is computed.
        let tracker = state.progress.start(
            stream.id,
            kind.as_str(),
            u64::try_from(stream.sample_count).unwrap_or(0),
        );
        let mut source = source.with_progress(tracker.counter());
        // The tracker goes with the work: a request dropped by its client leaves the
        // computation running on the CPU pool, and it stays listed until it ends.
        state
            .run_cpu(move || {
                let result = compute(&mut source, nominal);
                drop(tracker);
                result
            })
            .await?
    })
    .await
}

/// A stream and its samples, as an analysis of several streams of one session
/// reads them.
pub(crate) type SessionStream<'a> = (&'a Stream, &'a StreamSamples);

/// [`cached_replay`] for an analysis of several streams of session `session_id`
/// (a transmissibility, a model against a measurement): stored under the session,
/// `owner` (the stream it describes) and every stream's identity in the order
/// given; `compute` gets each stream's chunks read piece by piece with its
/// nominal rate, in the same order.
pub(crate) async fn cached_streams<F>(
    state: &AppState,
    session_id: i64,
    owner: &Stream,
    streams: &[SessionStream<'_>],
    kind: AnalysisKind,
    parameters: Value,
    compute: F,
) -> ApiResult<Value>
where
    F: FnOnce(Vec<(crate::analyses::stored::StoredStream, f64)>) -> Result<Value, ApiError>
        + Send
        + 'static,
{
    let input_hash = streams
        .iter()
        .map(|(_, samples)| samples.input_hash.as_str())
        .collect::<Vec<_>>()
        .join("+");
    let key = AnalysisKey {
        stream_id: Some(owner.id),
        session_id: Some(session_id),
        kind,
        parameters: &parameters,
        input_hash: &input_hash,
        software_version: SOFTWARE_VERSION,
    };
    if let Some(stored) = db::analyses::find(&state.db, &key.cache_key()).await? {
        return Ok(stored);
    }
    if let Some((empty, _)) = streams.iter().find(|(s, _)| s.sample_count == 0) {
        return Err(ApiError::validation(
            "id",
            format!("stream {} holds no samples yet", empty.id),
        ));
    }
    let tracker = state.progress.start(
        owner.id,
        kind.as_str(),
        streams
            .iter()
            .map(|(s, _)| u64::try_from(s.sample_count).unwrap_or(0))
            .sum(),
    );
    let sources: Vec<_> = streams
        .iter()
        .map(|(stream, samples)| {
            (
                samples
                    .replay(state, stream, None)
                    .with_progress(tracker.counter()),
                stream.sample_rate_hz,
            )
        })
        .collect();
    let result = state
        .run_cpu(move || {
            let result = compute(sources);
            drop(tracker);
            result
        })
        .await??;
    Metrics::add(&state.metrics.analyses_computed, 1);
    db::analyses::store(&state.db, &key, &result).await?;
    Ok(result)
}

/// Several analyses of one stream that one pass computes together (a report asks
/// for the exposure and its running r.m.s. chart, the spectrum and its bands): each
/// stored under its own key (as [`cached_replay`] would store it, so the endpoints
/// answer them from the store), all answered from the store when all are there,
/// else all computed by `compute` in one pass and stored. Returns them in the
/// order of `analyses`.
pub(crate) async fn cached_together<F>(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    analyses: &[(AnalysisKind, Value)],
    range_m_s2: Option<f64>,
    compute: F,
) -> ApiResult<Vec<Value>>
where
    F: FnOnce(&mut crate::analyses::stored::StoredStream, f64) -> Result<Vec<Value>, ApiError>
        + Send
        + 'static,
{
    let keys: Vec<AnalysisKey<'_>> = analyses
        .iter()
        .map(|(kind, parameters)| AnalysisKey {
            stream_id: Some(stream.id),
            session_id: None,
            kind: *kind,
            parameters,
            input_hash: &samples.input_hash,
            software_version: SOFTWARE_VERSION,
        })
        .collect();
    let mut found = Vec::with_capacity(keys.len());
    for key in &keys {
        match db::analyses::find(&state.db, &key.cache_key()).await? {
            Some(stored) => found.push(stored),
            None => break,
        }
    }
    if found.len() == keys.len() {
        return Ok(found);
    }
    if stream.sample_count == 0 {
        return Err(ApiError::validation(
            "id",
            "the stream holds no samples yet",
        ));
    }
    let names: Vec<&str> = analyses.iter().map(|(kind, _)| kind.as_str()).collect();
    let tracker = state.progress.start(
        stream.id,
        &names.join("+"),
        u64::try_from(stream.sample_count).unwrap_or(0),
    );
    let mut source = samples
        .replay(state, stream, range_m_s2)
        .with_progress(tracker.counter());
    let nominal = stream.sample_rate_hz;
    let results = state
        .run_cpu(move || {
            let results = compute(&mut source, nominal);
            drop(tracker);
            results
        })
        .await??;
    if results.len() != keys.len() {
        return Err(ApiError::internal(
            "an analysis computed together is missing",
        ));
    }
    Metrics::add(&state.metrics.analyses_computed, results.len() as u64);
    for (key, result) in keys.iter().zip(&results) {
        db::analyses::store(&state.db, key, result).await?;
    }
    Ok(results)
}

/// The stored result under the key of (`kind`, `parameters`, the samples'
/// identity), else `compute`'s, stored under it.
async fn stored_or_computed(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    kind: AnalysisKind,
    parameters: &Value,
    compute: impl std::future::Future<Output = ApiResult<Value>>,
) -> ApiResult<Value> {
    let key = AnalysisKey {
        stream_id: Some(stream.id),
        session_id: None,
        kind,
        parameters,
        input_hash: &samples.input_hash,
        software_version: SOFTWARE_VERSION,
    };
    if let Some(stored) = db::analyses::find(&state.db, &key.cache_key()).await? {
        return Ok(stored);
    }
    if stream.sample_count == 0 {
        return Err(ApiError::validation(
            "id",
            "the stream holds no samples yet",
        ));
    }
    let result = compute.await?;
    Metrics::add(&state.metrics.analyses_computed, 1);
    db::analyses::store(&state.db, &key, &result).await?;
    Ok(result)
}

/// The segments of a stored stream read piece by piece.
pub(crate) fn stored_plan(
    source: &mut crate::analyses::stored::StoredStream,
    nominal_hz: f64,
) -> ApiResult<analysis::timebase::SegmentPlan> {
    analyses::plan_of(source, nominal_hz).map_err(plan_error)
}

/// A stored stream whose times cannot be planned is a failure of stored data; an
/// analysis that rejects its parameters is the request's.
pub(crate) fn plan_error(e: analyses::PlanError) -> ApiError {
    match e {
        analyses::PlanError::Plan(e) => stored_data_error(e),
        analyses::PlanError::Analysis(e) => e.into(),
    }
}

/// Samples that were stored but cannot be analysed (frozen or non-finite times) are a
/// failure of stored data, not of the request: 500, the cause logged.
pub(crate) fn stored_data_error(e: analysis::Error) -> ApiError {
    tracing::error!(error = %e, "stored samples cannot be analysed");
    ApiError::internal(e)
}

/// A meter's logged-values stream has no signal to analyse: 422 naming the stream,
/// pointing to its comparison.
///
/// # Errors
/// 422 (`stream`) for a logged-values stream.
pub(crate) fn logged_values_hold_no_samples(stream: &Stream) -> ApiResult<()> {
    if stream.kind == db::streams::StreamKind::LoggedValues {
        return Err(ApiError::validation(
            "stream",
            format!(
                "stream {} holds a meter's logged values, not samples: compare it with a sensor's stream \
                 through GET /sessions/{}/agreement/logged",
                stream.id, stream.session_id
            ),
        ));
    }
    Ok(())
}

pub(crate) fn to_value(v: impl Serialize) -> Result<Value, ApiError> {
    serde_json::to_value(v).map_err(ApiError::internal)
}

/// What an exposure of `stream` defaults to and must say, from its placement and
/// its session's posture ([`crate::placement::exposure_defaults`]).
pub(crate) async fn exposure_defaults(
    state: &AppState,
    stream: &Stream,
) -> ApiResult<crate::placement::ExposureDefaults> {
    let posture = db::sessions::get(&state.db, stream.session_id)
        .await?
        .map(|s| s.posture)
        .unwrap_or_default();
    Ok(
        crate::placement::exposure_defaults(&stream.placement, &posture)
            .with_measured_axes(stream.axes.0),
    )
}

/// The exposure document of `stream` as `GET /streams/{id}/exposure` answers it
/// before the study's uncertainty budget: of `kind`, or its placement's (and its
/// session's posture's), stored once and read back, with what the placement adds
/// (a body placement's warning, the axes it did not measure).
///
/// # Errors
/// The stored analysis's; a stored document that no longer reads is a 500.
pub(crate) async fn placed_exposure(
    state: &AppState,
    stream: &Stream,
    kind: Option<ExposureKind>,
    hours: f64,
    choices: ExposureChoices,
) -> ApiResult<analysis::exposure::ExposureAssessment> {
    let defaults = exposure_defaults(state, stream).await?;
    let kind = kind.unwrap_or(defaults.kind);
    let samples = StreamSamples::load(state, stream).await?;
    let doc = exposure_document(state, stream, &samples, kind, hours, choices).await?;
    let doc = serde_json::from_value(doc).map_err(ApiError::internal)?;
    defaults.apply(doc).map_err(stored_data_error)
}

/// The uncertainty budget the stream's study keeps, if any (A(8) ± U follows it, not
/// the samples: it is applied to a stored document when served, never stored with it).
pub(crate) async fn study_budget(
    state: &AppState,
    stream: &Stream,
) -> ApiResult<Option<analysis::exposure::UncertaintyBudget>> {
    Ok(db::studies::get(&state.db, stream.study_id)
        .await?
        .and_then(|s| s.uncertainty_budget.map(|b| b.0)))
}

/// The stored or computed exposure document of a stream; clipping is checked against
/// the range of the stream's sensor when one is registered.
pub(crate) async fn exposure_document(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    kind: ExposureKind,
    hours: f64,
    choices: ExposureChoices,
) -> ApiResult<Value> {
    let (parameters, range) = exposure_parameters(state, stream, kind, hours, choices).await?;
    cached_replay(
        state,
        stream,
        samples,
        EXPOSURE,
        parameters,
        range,
        move |source, nominal_hz| {
            to_value(
                analyses::exposure_replay(source, nominal_hz, kind, hours, choices)
                    .map_err(plan_error)?,
            )
        },
    )
    .await
}

/// The kind under which exposure documents are stored.
pub(crate) const EXPOSURE: AnalysisKind = AnalysisKind::Exposure;

/// What an exposure document is stored under, and the range of the stream's
/// sensor its clipping is checked against (when one is registered).
pub(crate) async fn exposure_parameters(
    state: &AppState,
    stream: &Stream,
    kind: ExposureKind,
    hours: f64,
    choices: ExposureChoices,
) -> ApiResult<(Value, Option<f64>)> {
    let range = match stream.sensor_id {
        Some(sid) => db::sensors::get(&state.db, sid)
            .await?
            .map(|s| s.range_g * analysis::units::STANDARD_GRAVITY_M_S2),
        None => None,
    };
    let parameters = json!({
        "kind": kind, "exposure_hours": hours, "running_rms": choices.running_rms,
        "exclude_start_s": choices.exclude_start_s, "range_m_s2": range,
    });
    Ok((parameters, range))
}

/// What `GET /streams/{id}/shocks` asks for; `None`s default from the exposure.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShocksRequest {
    /// The weighting's family.
    pub kind: ExposureKind,
    /// 0, 1, 2 for x, y, z; by default the exposure's dominant axis (highest k·a_w).
    pub axis: Option<usize>,
    /// By default [`analyses::SHOCK_THRESHOLD_RMS_MULTIPLE`] × the axis's weighted r.m.s.
    pub threshold_m_s2: Option<f64>,
    /// Exceedances closer than this are one event, s.
    pub min_separation_s: f64,
    /// Seconds of each segment filtered but not counted.
    pub exclude_start_s: f64,
}

/// The stored (or computed, then stored) shock events of a stream. `exposure`, when
/// the caller has the stream's exposure document of the same kind and start
/// exclusion (a report), spares reading it to default the axis and the threshold.
pub(crate) async fn shocks_document(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    request: ShocksRequest,
    exposure: Option<&analysis::exposure::ExposureAssessment>,
) -> ApiResult<analyses::ShocksDocument> {
    let ShocksRequest {
        kind,
        exclude_start_s,
        min_separation_s,
        ..
    } = request;
    let (axis, threshold_m_s2, threshold_rule) = match (request.axis, request.threshold_m_s2) {
        (Some(axis), Some(t)) => (axis, t, "requested".to_string()),
        (axis, threshold) => {
            let fetched;
            let exposure = match exposure {
                Some(e) => e,
                None => {
                    let choices = ExposureChoices {
                        exclude_start_s,
                        ..ExposureChoices::default()
                    };
                    let doc = exposure_document(state, stream, samples, kind, 8.0, choices).await?;
                    fetched = serde_json::from_value::<analysis::exposure::ExposureAssessment>(doc)
                        .map_err(ApiError::internal)?;
                    &fetched
                }
            };
            let axes = [&exposure.axes.x, &exposure.axes.y, &exposure.axes.z];
            let dose = |i: usize| axes[i].k * axes[i].weighted_rms_m_s2;
            let axis = axis.unwrap_or_else(|| {
                (0..3)
                    .max_by(|&i, &j| dose(i).total_cmp(&dose(j)))
                    .unwrap_or(2)
            });
            match threshold {
                Some(t) => (axis, t, "requested".to_string()),
                None => {
                    let rms = axes[axis].weighted_rms_m_s2;
                    let multiple = analyses::SHOCK_THRESHOLD_RMS_MULTIPLE;
                    if rms.is_nan() || rms <= 0.0 {
                        return Err(ApiError::validation(
                            "threshold_m_s2",
                            "the axis has no weighted vibration to set a threshold from: give one",
                        ));
                    }
                    (
                        axis,
                        multiple * rms,
                        format!("{multiple} × the axis's weighted r.m.s. of {rms:.4} m/s²"),
                    )
                }
            }
        }
    };
    let options = analysis::exposure::ShockOptions {
        min_separation_s,
        ..analysis::exposure::ShockOptions::new(threshold_m_s2)
    };
    let axis_name = ["x", "y", "z"][axis];
    let doc = cached_replay(
        state,
        stream,
        samples,
        crate::db::analyses::AnalysisKind::Shocks,
        json!({
            "kind": kind,
            "axis": axis_name,
            "threshold_m_s2": threshold_m_s2,
            "min_separation_s": min_separation_s,
            "exclude_start_s": exclude_start_s,
        }),
        None,
        move |source, nominal_hz| {
            let plan = stored_plan(source, nominal_hz)?;
            to_value(analyses::shocks_of(
                &plan,
                source,
                kind,
                axis,
                options,
                exclude_start_s,
                threshold_rule,
            )?)
        },
    )
    .await?;
    serde_json::from_value(doc).map_err(ApiError::internal)
}

/// The stored (or computed, then stored) motion sickness dose of a stream.
pub(crate) async fn motion_sickness_document(
    state: &AppState,
    stream: &Stream,
    samples: &StreamSamples,
    exposure_hours: Option<f64>,
    exclude_start_s: f64,
) -> ApiResult<analyses::MotionSicknessDocument> {
    let doc = cached_replay(
        state,
        stream,
        samples,
        crate::db::analyses::AnalysisKind::MotionSickness,
        json!({"exposure_hours": exposure_hours, "exclude_start_s": exclude_start_s}),
        None,
        move |source, nominal_hz| {
            let plan = stored_plan(source, nominal_hz)?;
            to_value(analyses::motion_sickness_of(
                &plan,
                source,
                exposure_hours,
                exclude_start_s,
            )?)
        },
    )
    .await?;
    serde_json::from_value(doc).map_err(ApiError::internal)
}
