//! Uploading a capture to a stream, and downloading its samples.

use std::collections::BTreeMap;

use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::{DefaultBodyLimit, FromRequest, Multipart, Path, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::StreamExt;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::AppQuery;
use super::streams::authorized_stream;
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::error::{ApiError, ApiResult, Problem};
use crate::ingest::parse::{
    FormatChoice, ParseOptions, ParsedCapture, Parser, PrintedUnit, SensorScale, WarningCode,
};
use crate::ingest::recording::{Recording, RecordingFile};
use crate::ingest::upload::{CaptureUpload, ParsedUpload};
use crate::ingest::wav::WavOptions;
use crate::samples::{self, ChunkSpool, SampleError};
use crate::state::AppState;
use crate::telemetry::Metrics;

/// Routes of this module (uploads have their own size limit, not the JSON one, and an
/// idle timeout per body read: `Config::body_timeout`).
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(upload_samples, download_samples))
        .routes(routes!(preview_capture))
        .layer(DefaultBodyLimit::disable())
}

/// Waits for the next body chunk at most `idle`; a client that stalls mid-upload is
/// answered 408 and its connection closed, nothing stored.
async fn next_chunk<S, T, E>(stream: &mut S, idle: std::time::Duration) -> ApiResult<Option<T>>
where
    S: futures_util::Stream<Item = Result<T, E>> + Unpin,
{
    match tokio::time::timeout(idle, stream.next()).await {
        Err(_) => Err(ApiError::body_timeout(idle)),
        Ok(None) => Ok(None),
        Ok(Some(Ok(chunk))) => Ok(Some(chunk)),
        Ok(Some(Err(_))) => Err(ApiError::bad_request(
            crate::error::ErrorCode::UploadInterrupted,
            "the upload was interrupted",
        )),
    }
}

/// What an upload holds: a WAV file, or text of a sketch format (or detect which).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureFormat {
    /// A WAV file (PCM 16/24/32-bit or 32-bit float; `channels`, `scale_m_s2_per_unit`).
    Wav,
    /// A universal file of dataset-58 time responses, one per axis (ASCII or binary).
    Uff58,
    /// Text: `auto` or a sketch format.
    #[serde(untagged)]
    Text(FormatChoice),
}

/// How to parse an upload.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct UploadQuery {
    /// `auto` (detect and report: a WAV file by its RIFF header, else the text's
    /// format), `wav`, `uff58`, or one of `adafruit_sensortest`, `sparkfun_example`,
    /// `i2cdevlib_raw`, `tutorial_xa_ya_za`, `serial_plotter`, `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<CaptureFormat>,
    /// WAV: the axis each channel carries, `x`, `y`, `z` or `-` (skipped), e.g.
    /// `x,y,z,-`; a three-channel file defaults to `x,y,z`.
    pub channels: Option<String>,
    /// WAV: m/s² per unit of the stored sample, one value or one per channel
    /// (integer PCM: per count, required; float: default 1, already m/s²).
    pub scale_m_s2_per_unit: Option<String>,
    /// Unit the values are printed in when the capture does not say: `m_s2`, `g` or `counts`.
    #[param(value_type = Option<String>)]
    pub units: Option<PrintedUnit>,
    /// Scale of raw counts: `full_resolution` (3.9 mg/LSB) or `ten_bit_2g` … `ten_bit_16g`.
    #[param(value_type = Option<String>)]
    pub scale: Option<SensorScale>,
    /// Parse and report only; store nothing (the upload preview).
    #[serde(default)]
    pub dry_run: bool,
    /// `POST /captures/preview` only: the nominal rate to read the capture at (a
    /// stream's upload uses the stream's).
    pub sample_rate_hz: Option<f64>,
}

/// A rejected line of the capture.
#[derive(Debug, Serialize, ToSchema)]
pub struct RejectedLine {
    /// 1-based line number.
    pub line: u64,
    /// Why it was rejected (stable code, e.g. `wrong_field_count`, `startup_banner`).
    pub reason: String,
    /// The start of the line as received.
    pub text: String,
}

/// A warning about the capture.
#[derive(Debug, Serialize, ToSchema)]
pub struct CaptureWarning {
    /// Stable code.
    pub code: String,
    /// Explanation.
    pub message: String,
}

/// What an upload parsed to, and whether it was stored.
#[derive(Debug, Serialize, ToSchema)]
pub struct UploadSummary {
    /// Samples accepted (and stored, unless `dry_run`).
    pub accepted: usize,
    /// The axes the capture holds (`["x", "y", "z"]` but for a WAV or UFF58 file of
    /// fewer): the stream measures these.
    pub axes: Vec<String>,
    /// Rejected lines with their numbers and reasons (the first 100 000).
    pub rejected: Vec<RejectedLine>,
    /// All rejected lines, listed or not.
    pub rejected_count: u64,
    /// All rejected lines per reason (`invalid_number`, `csv_header`, …), listed or
    /// not; reasons with none are left out. The counts add up to `rejected_count`.
    pub rejected_by_reason: BTreeMap<String, u64>,
    /// Empty lines skipped.
    pub skipped_count: u64,
    /// Lines in the capture.
    pub lines: u64,
    /// The format parsed (detected when `format=auto`).
    pub format: Option<String>,
    /// `detected` or `requested`.
    pub format_source: String,
    /// Sample rate (Hz): measured from device timestamps, else the stream's nominal rate.
    pub sample_rate_hz: Option<f64>,
    /// Timing jitter (s r.m.s.), when measurable.
    pub jitter_s: Option<f64>,
    /// Duration of the accepted samples (s).
    pub duration_s: f64,
    /// Identical consecutive samples (a sketch printing faster than the sensor updates).
    pub duplicate_samples: usize,
    /// Resolution of the values (m/s²), stored losslessly on this grid.
    pub quantum_m_s2: f64,
    /// Values on no decimal grid of `quantum_m_s2` (e.g. `1.2246468e-16`), stored as exact f64.
    pub off_grid_values: u64,
    /// Decimal mark of the printed values: `point` or `comma`.
    pub decimal_separator: String,
    /// CSV field separator: `comma`, `semicolon` or `tab`; absent for the sketch formats.
    pub field_separator: Option<String>,
    /// Warnings.
    pub warnings: Vec<CaptureWarning>,
    /// Whether the samples were stored (false for `dry_run` or nothing accepted).
    pub stored: bool,
}

fn snake(value: impl Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

impl UploadSummary {
    /// What a WAV file held (stored: false until it is), its rate against the
    /// stream's declared one.
    fn of_recording(w: &Recording, requested: bool, declared_hz: f64) -> Self {
        let mut warnings = Vec::new();
        if (w.sample_rate_hz / declared_hz - 1.0).abs() > 0.01 {
            warnings.push(CaptureWarning {
                code: "nominal_rate_mismatch".into(),
                message: format!(
                    "the file is sampled at {} Hz, the stream declares {declared_hz} Hz; the samples are \
                     timed by the file's rate",
                    w.sample_rate_hz
                ),
            });
        }
        Self {
            accepted: w.frames,
            axes: crate::db::streams::MeasuredAxes(w.axes)
                .names()
                .map(str::to_string)
                .collect(),
            rejected: Vec::new(),
            rejected_count: 0,
            rejected_by_reason: BTreeMap::new(),
            skipped_count: 0,
            lines: 0,
            format: Some(w.format.clone()),
            format_source: if requested { "requested" } else { "detected" }.into(),
            sample_rate_hz: Some(w.sample_rate_hz),
            jitter_s: None,
            duration_s: w.duration_s(),
            duplicate_samples: 0,
            quantum_m_s2: w.quantum_m_s2(),
            off_grid_values: 0,
            decimal_separator: "point".into(),
            field_separator: None,
            warnings,
            stored: false,
        }
    }

    fn new(c: &ParsedCapture, stored: bool) -> Self {
        Self {
            accepted: c.accepted,
            axes: vec!["x".into(), "y".into(), "z".into()],
            rejected: c
                .rejected
                .iter()
                .map(|r| RejectedLine {
                    line: r.line,
                    reason: snake(r.reason),
                    text: r.text.clone(),
                })
                .collect(),
            rejected_count: c.rejected_count,
            rejected_by_reason: c
                .rejected_by_reason
                .iter()
                .map(|(reason, count)| (snake(reason), *count))
                .collect(),
            skipped_count: c.skipped_count,
            lines: c.lines,
            format: c.format.map(snake),
            format_source: snake(c.format_source),
            sample_rate_hz: c.sample_rate_hz,
            jitter_s: c.jitter_s,
            duration_s: c.duration_s,
            duplicate_samples: c.duplicates.samples,
            quantum_m_s2: c.quantum_m_s2,
            off_grid_values: c.off_grid_values,
            decimal_separator: snake(c.decimal_separator),
            field_separator: c.field_separator.map(snake),
            warnings: c
                .warnings
                .iter()
                .map(|w| CaptureWarning {
                    code: snake(w.code),
                    message: w.message.clone(),
                })
                .collect(),
            stored,
        }
    }
}

/// Reads the body (raw, or the multipart field `file`) into the parser as it arrives,
/// refusing more than `limit` bytes and a body that sends nothing for `idle`.
pub(super) async fn feed_body(
    request: Request,
    parser: &mut Parser,
    limit: usize,
    idle: std::time::Duration,
) -> ApiResult<()> {
    read_body(request, limit, idle, parser).await
}

/// Where [`read_body`] puts the chunks of a body.
pub(super) trait BodySink: Send {
    /// Takes the next chunk.
    fn take(&mut self, chunk: Bytes) -> impl Future<Output = ApiResult<()>> + Send;
}

impl BodySink for &mut Parser {
    async fn take(&mut self, chunk: Bytes) -> ApiResult<()> {
        self.feed(&chunk);
        Ok(())
    }
}

impl BodySink for &mut Vec<u8> {
    async fn take(&mut self, chunk: Bytes) -> ApiResult<()> {
        self.extend_from_slice(&chunk);
        Ok(())
    }
}

impl BodySink for &mut CaptureUpload {
    async fn take(&mut self, chunk: Bytes) -> ApiResult<()> {
        self.feed(&chunk).await
    }
}

/// Reads the body (raw, or the multipart field `file`) chunk by chunk into `take`,
/// refusing more than `limit` bytes and a body that sends nothing for `idle`.
pub(super) async fn read_body(
    request: Request,
    limit: usize,
    idle: std::time::Duration,
    mut sink: impl BodySink,
) -> ApiResult<()> {
    let too_large = || {
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            crate::error::ErrorCode::PayloadTooLarge,
            format!("the capture is larger than the limit of {limit} bytes"),
        )
    };
    let is_multipart = request
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.starts_with("multipart/form-data"));
    let mut received = 0usize;
    if is_multipart {
        let malformed = |e: axum::extract::multipart::MultipartError| {
            ApiError::bad_request(crate::error::ErrorCode::MalformedMultipart, e.body_text())
        };
        let mut multipart = Multipart::from_request(request, &()).await.map_err(|e| {
            ApiError::bad_request(crate::error::ErrorCode::MalformedMultipart, e.body_text())
        })?;
        let mut found = false;
        while let Some(mut field) = tokio::time::timeout(idle, multipart.next_field())
            .await
            .map_err(|_| ApiError::body_timeout(idle))?
            .map_err(malformed)?
        {
            if field.name() != Some("file") {
                continue;
            }
            found = true;
            while let Some(chunk) = tokio::time::timeout(idle, field.chunk())
                .await
                .map_err(|_| ApiError::body_timeout(idle))?
                .map_err(malformed)?
            {
                received += chunk.len();
                if received > limit {
                    return Err(too_large());
                }
                sink.take(chunk).await?;
            }
        }
        if !found {
            return Err(ApiError::validation(
                "file",
                "the multipart body has no field named file",
            ));
        }
    } else {
        let mut stream = request.into_body().into_data_stream();
        while let Some(chunk) = next_chunk(&mut stream, idle).await? {
            received += chunk.len();
            if received > limit {
                return Err(too_large());
            }
            sink.take(chunk).await?;
        }
    }
    Ok(())
}

/// Uploads a capture (raw body, or multipart field `file`): parses it line by line,
/// reports every rejected line, and stores the accepted samples in one transaction —
/// all or nothing. A stream holds one capture; upload to a new stream for another.
#[utoipa::path(post, path = "/api/v1/streams/{id}/samples", tag = "streams",
    params(("id" = i64, Path, description = "Stream id"), UploadQuery),
    request_body(content = String, description = "The capture as printed by the sketch (text/plain, CSV or multipart field `file`)", content_type = "text/plain"),
    responses(
        (status = 200, body = UploadSummary, description = "Parsed; stored unless dry_run"),
        (status = 403, body = Problem), (status = 404, body = Problem), (status = 409, body = Problem),
        (status = 408, body = Problem), (status = 413, body = Problem), (status = 422, body = Problem),
        (status = 503, body = Problem), (status = 507, body = Problem)))]
async fn upload_samples(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<UploadQuery>,
    request: Request,
) -> ApiResult<Json<UploadSummary>> {
    let stream = authorized_stream(&state, &principal, id, Need::Write).await?;
    if stream.kind == crate::db::streams::StreamKind::LoggedValues {
        return Err(ApiError::conflict(
            "id",
            "the stream holds a meter's logged values: upload them with POST /streams/{id}/logged-values, \
             and a capture to a stream of kind samples",
        ));
    }
    if !q.dry_run && stream.sample_count > 0 {
        return Err(ApiError::conflict(
            "id",
            "the stream already holds samples; create another stream for another capture",
        ));
    }
    if q.sample_rate_hz.is_some() {
        return Err(ApiError::validation(
            "sample_rate_hz",
            "a stream's upload reads the capture at the stream's nominal rate: set it on the stream",
        ));
    }
    let rate = stream.sample_rate_hz;
    receive_capture(&state, &principal, Some(&stream), rate, q, request)
        .await
        .map(Json)
}

/// Parses a capture without a stream and stores nothing: the upload summary a
/// stream's upload would answer (`dry_run=true`), so that a preview leaves nothing
/// behind; `sample_rate_hz` is the nominal rate to read it at (default 400 Hz).
#[utoipa::path(post, path = "/api/v1/captures/preview", tag = "streams",
    params(UploadQuery),
    request_body(content = String, description = "The capture (text/plain, CSV, WAV, UFF58 or multipart field `file`)", content_type = "text/plain"),
    responses(
        (status = 200, body = UploadSummary, description = "Parsed; nothing stored"),
        (status = 401, body = Problem), (status = 408, body = Problem), (status = 413, body = Problem),
        (status = 422, body = Problem)))]
async fn preview_capture(
    State(state): State<AppState>,
    principal: Principal,
    AppQuery(mut q): AppQuery<UploadQuery>,
    request: Request,
) -> ApiResult<Json<UploadSummary>> {
    let rate = q.sample_rate_hz.take().unwrap_or(DEFAULT_PREVIEW_RATE_HZ);
    if !(rate.is_finite() && rate > 0.0 && rate <= 100_000.0) {
        return Err(ApiError::validation(
            "sample_rate_hz",
            "must be between 0 and 100000 Hz",
        ));
    }
    q.dry_run = true;
    receive_capture(&state, &principal, None, rate, q, request)
        .await
        .map(Json)
}

/// The nominal rate a preview reads a capture at when none is given (an Arduino
/// sketch's usual ADXL345 rate).
const DEFAULT_PREVIEW_RATE_HZ: f64 = 400.0;

/// Reads a capture's body and parses it at `nominal_hz`; stores it into `stream`
/// unless `q.dry_run` (a preview has no stream and is always a dry run).
async fn receive_capture(
    state: &AppState,
    principal: &Principal,
    stream: Option<&crate::db::streams::Stream>,
    nominal_hz: f64,
    q: UploadQuery,
    request: Request,
) -> ApiResult<UploadSummary> {
    let dry_run = q.dry_run || stream.is_none();
    let requested = q.format.unwrap_or(CaptureFormat::Text(FormatChoice::Auto));
    let wav_options = wav_options(&q)?;
    let options = ParseOptions {
        format: match requested {
            CaptureFormat::Text(choice) => choice,
            CaptureFormat::Wav | CaptureFormat::Uff58 => FormatChoice::Auto,
        },
        units: q.units,
        scale: q.scale,
        nominal_rate: analysis::units::SampleRate::new(nominal_hz).ok(),
        ..Default::default()
    };
    let started = std::time::Instant::now();
    let upload = CaptureUpload::new(
        state.clone(),
        Parser::new(options),
        !dry_run,
        &state.config.data_dir.join("spool"),
    )?;
    let mut sink = UploadSink::new(requested, upload);
    read_body(
        request,
        state.config.max_upload_bytes,
        state.config.body_timeout,
        &mut sink,
    )
    .await?;
    let upload = match sink.finish().await? {
        UploadSink::File(kind, bytes) => {
            let requested = requested != CaptureFormat::Text(FormatChoice::Auto);
            return upload_recording(
                state,
                principal,
                stream.filter(|_| !dry_run),
                nominal_hz,
                (kind, bytes),
                wav_options,
                requested,
            )
            .await;
        }
        UploadSink::Text(upload) => upload,
        UploadSink::Sniffing { .. } | UploadSink::Lost => {
            return Err(ApiError::internal("upload: the body was not read"));
        }
    };
    let ParsedUpload {
        capture,
        spool,
        timed,
    } = upload.finish().await?;
    Metrics::add(&state.metrics.lines_rejected, capture.rejected_count);
    let Some(spool) = spool.filter(|_| capture.accepted > 0) else {
        return Ok(UploadSummary::new(&capture, false));
    };
    if let Some(w) = capture
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::TimeBaseChanged)
    {
        return Err(ApiError::validation("t_s", w.message.clone()));
    }
    if !timed {
        return Err(ApiError::validation(
            "sample_rate_hz",
            "the capture has no time base; set the stream's nominal sample rate",
        ));
    }
    let Some(stream) = stream else {
        return Err(ApiError::internal("a preview has no spool"));
    };
    let summary = UploadSummary::new(&capture, true);
    store_spool(state, principal, stream.id, spool, started).await?;
    Ok(summary)
}

/// Stores a parsed upload's spool in one transaction, with the stream's calibration
/// frozen, the metrics counted and the audit log written.
async fn store_spool(
    state: &AppState,
    principal: &Principal,
    id: i64,
    mut spool: ChunkSpool,
    started: std::time::Instant,
) -> ApiResult<()> {
    // The raw values are stored; the sensor's calibration is recorded with the stream.
    crate::db::streams::freeze_calibration(&state.db, id).await?;
    let parsed_s = started.elapsed().as_secs_f64();
    let stored = samples::append_spooled(&state.db, id, &mut spool).await?;
    tracing::info!(
        stream = id,
        samples = stored,
        parsed_s,
        stored_s = started.elapsed().as_secs_f64() - parsed_s,
        "capture uploaded"
    );
    Metrics::add(&state.metrics.samples_ingested, stored as u64);
    crate::db::audit::record(
        &state.db,
        principal.user_id,
        "stream.upload",
        &format!("stream:{id}"),
        &format!("{stored} samples"),
    )
    .await?;
    Ok(())
}

/// The WAV reading options of an upload's query.
fn wav_options(q: &UploadQuery) -> ApiResult<WavOptions> {
    WavOptions::parse(q.channels.as_deref(), q.scale_m_s2_per_unit.as_deref())
        .map_err(|e| ApiError::validation(e.field, e.message))
}

/// Where an upload's body goes: a text capture to its parser as it arrives, a WAV
/// file (its RIFF header asked for or seen) into memory, read whole at the end.
enum UploadSink {
    /// `format=auto`, fewer than 12 bytes seen: not yet known which.
    Sniffing {
        head: Vec<u8>,
        upload: CaptureUpload,
    },
    /// Text, parsed as it arrives.
    Text(CaptureUpload),
    /// A recording read whole: a WAV or a UFF58 file.
    File(RecordingFile, Vec<u8>),
    /// A failed feed left nothing.
    Lost,
}

impl UploadSink {
    fn new(format: CaptureFormat, upload: CaptureUpload) -> Self {
        match format {
            CaptureFormat::Wav => Self::File(RecordingFile::Wav, Vec::new()),
            CaptureFormat::Uff58 => Self::File(RecordingFile::Uff58, Vec::new()),
            CaptureFormat::Text(FormatChoice::Auto) => Self::Sniffing {
                head: Vec::new(),
                upload,
            },
            CaptureFormat::Text(FormatChoice::Fixed(_)) => Self::Text(upload),
        }
    }

    /// Decides between text and WAV on the bytes seen so far.
    async fn decide(head: Vec<u8>, mut upload: CaptureUpload) -> ApiResult<Self> {
        if let Some(kind) = RecordingFile::sniff(&head) {
            return Ok(Self::File(kind, head));
        }
        upload.feed(&head).await?;
        Ok(Self::Text(upload))
    }

    /// The sink once the body has ended (a short body decided now).
    async fn finish(self) -> ApiResult<Self> {
        match self {
            Self::Sniffing { head, upload } => Self::decide(head, upload).await,
            other => Ok(other),
        }
    }
}

impl BodySink for &mut UploadSink {
    async fn take(&mut self, chunk: Bytes) -> ApiResult<()> {
        match std::mem::replace(&mut **self, UploadSink::Lost) {
            UploadSink::Sniffing { mut head, upload } => {
                head.extend_from_slice(&chunk);
                **self = if head.len() >= RecordingFile::SNIFF_LEN {
                    UploadSink::decide(head, upload).await?
                } else {
                    UploadSink::Sniffing { head, upload }
                };
            }
            UploadSink::Text(mut upload) => {
                upload.feed(&chunk).await?;
                **self = UploadSink::Text(upload);
            }
            UploadSink::File(kind, mut bytes) => {
                bytes.extend_from_slice(&chunk);
                **self = UploadSink::File(kind, bytes);
            }
            UploadSink::Lost => return Err(ApiError::internal("upload: a feed failed before")),
        }
        Ok(())
    }
}

/// Reads an uploaded WAV or UFF58 file and, unless `dry_run`, stores its samples.
async fn upload_recording(
    state: &AppState,
    principal: &Principal,
    into: Option<&crate::db::streams::Stream>,
    declared_hz: f64,
    (kind, bytes): (RecordingFile, Vec<u8>),
    options: WavOptions,
    requested: bool,
) -> ApiResult<UploadSummary> {
    let started = std::time::Instant::now();
    let capture = state
        .run_cpu(move || kind.read(&bytes, &options))
        .await?
        .map_err(|e| ApiError::validation(e.field, e.message))?;
    let mut summary = UploadSummary::of_recording(&capture, requested, declared_hz);
    let Some(stream) = into else {
        return Ok(summary);
    };
    let measured = crate::db::streams::MeasuredAxes(capture.axes);
    let dir = state.config.data_dir.join("spool");
    let spool = state
        .run_cpu(move || -> Result<ChunkSpool, SampleError> {
            let mut spool = ChunkSpool::create(&dir).map_err(SampleError::Spool)?;
            spool.push(&capture.samples, capture.quantum_m_s2())?;
            spool.finish()?;
            Ok(spool)
        })
        .await??;
    store_spool(state, principal, stream.id, spool, started).await?;
    // The stream held no samples (checked by the upload) and now holds the file's: it
    // measures what the file holds. Recorded once the samples are, so a failed upload
    // leaves no claim behind.
    crate::db::streams::set_axes(&state.db, stream.id, measured).await?;
    summary.stored = true;
    Ok(summary)
}

/// Download format.
#[derive(Debug, Clone, Copy, Default, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SampleFormat {
    /// `{t_s, x_m_s2, y_m_s2, z_m_s2}` arrays.
    #[default]
    Json,
    /// `t_s,x_m_s2,y_m_s2,z_m_s2` rows (an axis not measured: empty).
    Csv,
    /// NumPy `.npy`, float64, shape (n, 4): t_s, x, y, z (NaN for an axis not measured).
    Npy,
}

/// Which samples to download.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SamplesQuery {
    /// From this time (s), inclusive.
    pub from_s: Option<f64>,
    /// To this time (s), inclusive.
    pub to_s: Option<f64>,
    /// `json` (default), `csv` or `npy`.
    #[param(value_type = Option<String>)]
    pub format: Option<SampleFormat>,
    /// Decimate to at most this many points (min and max per bucket, so peaks survive).
    pub max_points: Option<usize>,
    /// `true`: the values as received, without the stream's calibration (default false:
    /// calibrated, `(raw − offset) / gain` per axis, as analyses use them).
    #[serde(default)]
    pub raw: bool,
}

/// Samples as JSON arrays, in m/s²; an axis the stream did not measure is `null`.
#[derive(Debug, Serialize, ToSchema)]
pub struct SamplesJson {
    /// Times (s).
    pub t_s: Vec<f64>,
    /// x (m/s²).
    pub x_m_s2: Option<Vec<f64>>,
    /// y (m/s²).
    pub y_m_s2: Option<Vec<f64>>,
    /// z (m/s²).
    pub z_m_s2: Option<Vec<f64>>,
}

/// A stream's samples, whole or a time window, optionally decimated for plotting;
/// calibrated with the stream's calibration unless `raw=true`.
#[utoipa::path(get, path = "/api/v1/streams/{id}/samples", tag = "streams",
    params(("id" = i64, Path, description = "Stream id"), SamplesQuery),
    responses(
        (status = 200, description = "JSON, CSV (text/csv) or NPY (application/octet-stream)", content(
            (SamplesJson = "application/json"), (String = "text/csv"), (Vec<u8> = "application/octet-stream"))),
        (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn download_samples(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<SamplesQuery>,
) -> ApiResult<Response> {
    let measured = authorized_stream(&state, &principal, id, Need::Read)
        .await?
        .axes
        .0;
    for (field, v) in [("from_s", q.from_s), ("to_s", q.to_s)] {
        if v.is_some_and(|v| !v.is_finite()) {
            return Err(ApiError::validation(
                field,
                "must be a finite number of seconds",
            ));
        }
    }
    if let (Some(a), Some(b)) = (q.from_s, q.to_s)
        && a > b
    {
        return Err(ApiError::validation("to_s", "must not be before from_s"));
    }
    if q.max_points.is_some_and(|m| m < 6) {
        return Err(ApiError::validation(
            "max_points",
            "must be at least 6 (a minimum and a maximum per axis)",
        ));
    }
    let block = if q.raw {
        samples::read_raw(&state.db, id, q.from_s, q.to_s).await
    } else {
        samples::read(&state.db, id, q.from_s, q.to_s).await
    }?;
    let format = q.format.unwrap_or_default();
    let max_points = q.max_points;
    let response = state
        .run_cpu(move || -> ApiResult<Response> {
            let mut block = match max_points {
                Some(m) => samples::decimate(&block, m)?,
                None => block,
            };
            let [x, y, z] = measured;
            Ok(match format {
                SampleFormat::Json => Json(SamplesJson {
                    t_s: block.t_s,
                    x_m_s2: x.then_some(block.x_m_s2),
                    y_m_s2: y.then_some(block.y_m_s2),
                    z_m_s2: z.then_some(block.z_m_s2),
                })
                .into_response(),
                SampleFormat::Csv => (
                    [
                        (header::CONTENT_TYPE, "text/csv; charset=utf-8"),
                        (
                            header::CONTENT_DISPOSITION,
                            "attachment; filename=\"samples.csv\"",
                        ),
                    ],
                    samples::to_csv(&block, measured),
                )
                    .into_response(),
                SampleFormat::Npy => (
                    [
                        (header::CONTENT_TYPE, "application/octet-stream"),
                        (
                            header::CONTENT_DISPOSITION,
                            "attachment; filename=\"samples.npy\"",
                        ),
                    ],
                    Body::from({
                        // An axis not measured is NaN: numpy's missing value.
                        crate::calibration::fill_unmeasured(&mut block, measured, f64::NAN);
                        samples::to_npy(&block)
                    }),
                )
                    .into_response(),
            })
        })
        .await??;
    Ok(response)
}
