//! Sensors and their calibration (lab equipment, readable by every signed-in user).

use axum::Json;
use axum::extract::{DefaultBodyLimit, Path, Request, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::{AppJson, AppQuery};
use super::{Paged, text_field};
use crate::auth::{Principal, access};
use crate::calibration::TumbleFit;
use crate::db::{self, Page, sensors::Sensor};
use crate::domain::Calibration;
use crate::error::{ApiError, ApiResult, Problem};
use crate::ingest::parse::{FormatChoice, ParseOptions, Parser, PrintedUnit, SensorScale};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_sensors, create_sensor))
        .routes(routes!(get_sensor, update_sensor, delete_sensor))
        .routes(routes!(sensor_frequency_responses))
        .merge(
            OpenApiRouter::new()
                .routes(routes!(calibrate_sensor))
                .routes(routes!(calibrate_on_calibrator))
                .layer(DefaultBodyLimit::disable()),
        )
}

/// A sensor's fields; on create `model`, `serial` and `range_g` are required.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorInput {
    /// Model, e.g. "ADXL345".
    pub model: Option<String>,
    /// Serial number or board label, unique.
    pub serial: Option<String>,
    /// Range ± g: 2, 4, 8 or 16 for the ADXL345; any positive value for others.
    pub range_g: Option<f64>,
    /// `full_resolution` (3.9 mg/LSB, the default) or `10_bit`.
    pub resolution: Option<String>,
    /// Per-axis offset and gain; `null` clears it.
    #[serde(default, deserialize_with = "double_option")]
    #[schema(value_type = Option<Calibration>)]
    pub calibration: Option<Option<Calibration>>,
}

/// A field that may be absent (`None`), `null` (`Some(None)`) or a value.
pub(super) fn double_option<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

impl SensorInput {
    fn apply(self, mut s: Sensor) -> Result<Sensor, ApiError> {
        if let Some(model) = self.model {
            s.model = text_field("model", &model, 1, 100)?;
        }
        if let Some(serial) = self.serial {
            s.serial = text_field("serial", &serial, 1, 100)?;
        }
        if let Some(range) = self.range_g {
            if !(range.is_finite() && range > 0.0 && range <= 1000.0) {
                return Err(ApiError::validation(
                    "range_g",
                    "must be a positive number of g (at most 1000)",
                ));
            }
            s.range_g = range;
        }
        if let Some(resolution) = self.resolution {
            if !matches!(resolution.as_str(), "full_resolution" | "10_bit") {
                return Err(ApiError::validation(
                    "resolution",
                    "must be full_resolution or 10_bit",
                ));
            }
            s.resolution = resolution;
        }
        if let Some(calibration) = self.calibration {
            if let Some(c) = &calibration {
                c.validate().map_err(|(f, m)| ApiError::validation(f, m))?;
            }
            s.calibration = calibration;
        }
        Ok(s)
    }
}

/// Every sensor.
#[utoipa::path(get, path = "/api/v1/sensors", tag = "sensors", params(Page),
    responses((status = 200, body = Paged<Sensor>), (status = 401, body = Problem)))]
async fn list_sensors(
    State(state): State<AppState>,
    _principal: Principal,
    AppQuery(page): AppQuery<Page>,
) -> ApiResult<Json<Paged<Sensor>>> {
    let (items, total) = db::sensors::list(&state.db, page.limit(), page.offset()).await?;
    Ok(Json(Paged::new(items, total, &page)))
}

/// Registers a sensor (admin or researcher).
#[utoipa::path(post, path = "/api/v1/sensors", tag = "sensors", request_body = SensorInput,
    responses((status = 201, body = Sensor), (status = 403, body = Problem), (status = 409, body = Problem), (status = 422, body = Problem)))]
async fn create_sensor(
    State(state): State<AppState>,
    principal: Principal,
    AppJson(req): AppJson<SensorInput>,
) -> ApiResult<(StatusCode, Json<Sensor>)> {
    access::require_researcher(&principal)?;
    for (field, missing) in [
        ("model", req.model.is_none()),
        ("serial", req.serial.is_none()),
        ("range_g", req.range_g.is_none()),
    ] {
        if missing {
            return Err(ApiError::validation(field, "required"));
        }
    }
    let blank = Sensor {
        id: 0,
        model: String::new(),
        serial: String::new(),
        range_g: 16.0,
        resolution: "full_resolution".into(),
        calibration: None,
        created_at: db::now(),
    };
    let s = req.apply(blank)?;
    let sensor = db::sensors::create(
        &state.db,
        &s.model,
        &s.serial,
        s.range_g,
        &s.resolution,
        s.calibration.as_ref(),
    )
    .await?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "sensor.create",
        &format!("sensor:{}", sensor.id),
        &sensor.serial,
    )
    .await?;
    Ok((StatusCode::CREATED, Json(sensor)))
}

/// A sensor's measured frequency responses, newest first.
#[derive(Debug, Serialize, ToSchema)]
pub struct FrequencyResponses {
    /// The sensor.
    pub sensor_id: i64,
    /// Each measurement (`POST /sessions/{id}/agreement/frequency-response`).
    pub responses: Vec<db::sensors::FrequencyResponseRecord>,
}

/// The sensor's frequency responses measured against a reference (newest first): per
/// axis its one-third-octave band ratios with their coherence and H1.
#[utoipa::path(get, path = "/api/v1/sensors/{id}/frequency-response", tag = "sensors",
    params(("id" = i64, Path, description = "Sensor id")),
    responses((status = 200, body = FrequencyResponses), (status = 404, body = Problem)))]
async fn sensor_frequency_responses(
    State(state): State<AppState>,
    _principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<FrequencyResponses>> {
    db::sensors::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    Ok(Json(FrequencyResponses {
        sensor_id: id,
        responses: db::sensors::frequency_responses(&state.db, id).await?,
    }))
}

/// A sensor.
#[utoipa::path(get, path = "/api/v1/sensors/{id}", tag = "sensors", params(("id" = i64, Path, description = "Sensor id")),
    responses((status = 200, body = Sensor), (status = 404, body = Problem)))]
async fn get_sensor(
    State(state): State<AppState>,
    _principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<Json<Sensor>> {
    db::sensors::get(&state.db, id)
        .await?
        .map(Json)
        .ok_or_else(|| ApiError::not_found("sensor"))
}

/// Changes a sensor or its calibration (admin or researcher).
#[utoipa::path(patch, path = "/api/v1/sensors/{id}", tag = "sensors", params(("id" = i64, Path, description = "Sensor id")),
    request_body = SensorInput,
    responses((status = 200, body = Sensor), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn update_sensor(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppJson(req): AppJson<SensorInput>,
) -> ApiResult<Json<Sensor>> {
    access::require_researcher(&principal)?;
    let current = db::sensors::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    let s = req.apply(current)?;
    let sensor = db::sensors::update(&state.db, &s)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "sensor.update",
        &format!("sensor:{id}"),
        "",
    )
    .await?;
    Ok(Json(sensor))
}

/// Deletes a sensor; streams recorded with it keep their samples.
#[utoipa::path(delete, path = "/api/v1/sensors/{id}", tag = "sensors", params(("id" = i64, Path, description = "Sensor id")),
    responses((status = 204), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn delete_sensor(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
) -> ApiResult<StatusCode> {
    access::require_researcher(&principal)?;
    if !db::sensors::delete(&state.db, id).await? {
        return Err(ApiError::not_found("sensor"));
    }
    db::audit::record(
        &state.db,
        principal.user_id,
        "sensor.delete",
        &format!("sensor:{id}"),
        "",
    )
    .await?;
    Ok(StatusCode::NO_CONTENT)
}

/// How to read a tumble capture.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct CalibrationQuery {
    /// `auto` (default) or a format name, as for uploads.
    #[param(value_type = Option<String>)]
    pub format: Option<FormatChoice>,
    /// Unit the values are printed in when the capture does not say: `m_s2`, `g` or `counts`.
    #[param(value_type = Option<String>)]
    pub units: Option<PrintedUnit>,
    /// Scale of raw counts: `full_resolution` (3.9 mg/LSB) or `ten_bit_2g` … `ten_bit_16g`.
    #[param(value_type = Option<String>)]
    pub scale: Option<SensorScale>,
    /// Sample rate (Hz) of a capture without a time column.
    pub sample_rate_hz: Option<f64>,
    /// Fit and report only; store nothing (the preview).
    #[serde(default)]
    pub dry_run: bool,
}

/// A six-position calibration fitted from a capture.
#[derive(Debug, Serialize, ToSchema)]
pub struct CalibrationReport {
    /// The calibration (what is stored on the sensor unless `dry_run`).
    pub calibration: Calibration,
    /// The fit: offsets, gains, the positions found and their residuals.
    #[serde(flatten)]
    pub fit: TumbleFit,
    /// The format parsed.
    pub format: Option<String>,
    /// Lines of the capture that were not samples.
    pub rejected_count: u64,
    /// Whether the calibration was stored on the sensor.
    pub stored: bool,
}

/// Fits the sensor's calibration from a six-position (tumble) capture (raw body or
/// multipart field `file`): each axis held still pointing up and down for ≥ 2 s. Per
/// axis `offset = (A₊ + A₋)/2`, `gain = (A₊ − A₋)/(2 g)`; readings are then corrected as
/// `(raw − offset) / gain` (AN-1057 eq. 17–18). Stores it on the sensor unless `dry_run`;
/// streams recorded afterwards take it as their calibration. A capture with a position
/// missing, too short or not still answers 422 naming what is missing, storing nothing.
#[utoipa::path(post, path = "/api/v1/sensors/{id}/calibration", tag = "sensors",
    params(("id" = i64, Path, description = "Sensor id"), CalibrationQuery),
    request_body(content = String, description = "The tumble capture (text/plain, CSV or multipart field `file`)", content_type = "text/plain"),
    responses((status = 200, body = CalibrationReport), (status = 403, body = Problem), (status = 404, body = Problem),
        (status = 413, body = Problem), (status = 422, body = Problem)))]
async fn calibrate_sensor(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<CalibrationQuery>,
    request: Request,
) -> ApiResult<Json<CalibrationReport>> {
    access::require_researcher(&principal)?;
    let sensor = db::sensors::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    let capture = read_capture(
        &state,
        request,
        ParseOptions {
            format: q.format.unwrap_or_default(),
            units: q.units,
            scale: q.scale,
            ..Default::default()
        },
        q.sample_rate_hz,
    )
    .await?;
    let (capture, fitted) = state
        .run_cpu(move || {
            let fitted = match capture.sample_rate_hz {
                _ if capture.accepted == 0 => Err(ApiError::validation(
                    "file",
                    "no samples were recognised in the capture",
                )),
                None => Err(ApiError::validation(
                    "sample_rate_hz",
                    "the capture has no time column; give its sample rate",
                )),
                Some(fs) => analysis::units::SampleRate::new(fs)
                    .and_then(|rate| {
                        analysis::signal::Triaxial::new(
                            capture.samples.x_m_s2.clone(),
                            capture.samples.y_m_s2.clone(),
                            capture.samples.z_m_s2.clone(),
                            rate,
                        )
                    })
                    .map_err(ApiError::from)
                    .and_then(|record| {
                        crate::calibration::fit_tumble(&record)
                            .map_err(|e| ApiError::validation(e.field, e.detail))
                    }),
            };
            (capture, fitted)
        })
        .await?;
    let fit = fitted?;
    let calibration = Calibration {
        offset_m_s2: fit.offset_m_s2,
        gain: fit.gain,
        date: chrono::Utc::now().date_naive(),
        method: "six_position".into(),
    };
    calibration
        .validate()
        .map_err(|(f, m)| ApiError::validation(f, m))?;
    if !q.dry_run {
        let detail = format!(
            "six_position offset_m_s2={:?} gain={:?}",
            calibration.offset_m_s2, calibration.gain
        );
        store_calibration(&state, &principal, sensor, &calibration, &detail).await?;
    }
    Ok(Json(CalibrationReport {
        calibration,
        fit,
        format: capture
            .format
            .and_then(|f| serde_json::to_value(f).ok())
            .and_then(|v| v.as_str().map(str::to_string)),
        rejected_count: capture.rejected_count,
        stored: !q.dry_run,
    }))
}

/// A capture body (raw, or multipart field `file`) parsed with `options`, at
/// `sample_rate_hz` when it has no time column.
///
/// # Errors
/// 422 naming `sample_rate_hz` for a rate that is not positive; as the upload's body.
async fn read_capture(
    state: &AppState,
    request: Request,
    mut options: ParseOptions,
    sample_rate_hz: Option<f64>,
) -> ApiResult<crate::ingest::parse::ParsedCapture> {
    options.nominal_rate = match sample_rate_hz {
        Some(fs) => Some(analysis::units::SampleRate::new(fs).map_err(|_| {
            ApiError::validation("sample_rate_hz", "must be a positive number of Hz")
        })?),
        None => None,
    };
    let mut parser = Parser::new(options);
    super::samples::feed_body(
        request,
        &mut parser,
        state.config.max_upload_bytes,
        state.config.body_timeout,
    )
    .await?;
    Ok(state.run_cpu(move || parser.finish()).await?)
}

/// Stores `calibration` on `sensor` and records it in the audit log as `detail`.
///
/// # Errors
/// 404 when the sensor is gone; the database's errors.
pub(crate) async fn store_calibration(
    state: &AppState,
    principal: &Principal,
    sensor: Sensor,
    calibration: &Calibration,
    detail: &str,
) -> ApiResult<()> {
    let id = sensor.id;
    let updated = Sensor {
        calibration: Some(calibration.clone()),
        ..sensor
    };
    db::sensors::update(&state.db, &updated)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    db::audit::record(
        &state.db,
        principal.user_id,
        "sensor.calibrate",
        &format!("sensor:{id}"),
        detail,
    )
    .await?;
    Ok(())
}

/// How to read a capture made on a reference calibrator.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct CalibratorQuery {
    /// The axis the calibrator drives: `x`, `y` or `z`.
    pub axis: String,
    /// The calibrator's frequency, Hz (default 159.2, ω = 1000 rad/s).
    pub frequency_hz: Option<f64>,
    /// The calibrator's amplitude (peak), m/s² (default 10).
    pub amplitude_m_s2: Option<f64>,
    /// `auto` (default) or a format name, as for uploads.
    #[param(value_type = Option<String>)]
    pub format: Option<FormatChoice>,
    /// Unit the values are printed in when the capture does not say.
    #[param(value_type = Option<String>)]
    pub units: Option<PrintedUnit>,
    /// Scale of raw counts.
    #[param(value_type = Option<String>)]
    pub scale: Option<SensorScale>,
    /// Sample rate (Hz) of a capture without a time column.
    pub sample_rate_hz: Option<f64>,
    /// Fit and report only; store nothing.
    #[serde(default)]
    pub dry_run: bool,
}

/// The sensitivity found on a calibrator.
#[derive(Debug, Serialize, ToSchema)]
pub struct CalibratorReport {
    /// The sensor's calibration with this axis's gain (stored unless `dry_run`).
    pub calibration: Calibration,
    /// The axis driven.
    pub axis: String,
    /// The calibrator's frequency, Hz.
    pub nominal_frequency_hz: f64,
    /// The frequency found in the capture (the sensor's clock may run off its rate), Hz.
    pub frequency_hz: f64,
    /// The calibrator's amplitude, m/s².
    pub nominal_amplitude_m_s2: f64,
    /// The amplitude the sensor read, m/s² (raw, before any calibration).
    pub amplitude_m_s2: f64,
    /// Read over true: the axis's gain.
    pub sensitivity: f64,
    /// r.m.s. of what the sine does not explain (noise, distortion), m/s².
    pub residual_rms_m_s2: f64,
    /// Whether the calibration was stored on the sensor.
    pub stored: bool,
}

/// Dynamic calibration of one axis on a reference calibrator (a capture of the sensor
/// on a hand-held shaker of known frequency and amplitude, raw body or multipart field
/// `file`): the sine at that frequency is fitted (the frequency refined within ±2 %,
/// for a sensor whose clock runs off its rate) and its amplitude over the
/// calibrator's is the axis's gain at that frequency (`raw = offset + gain · a`, as
/// the six-position fit). The sensor's other axes and offsets are kept. Stored on the
/// sensor unless `dry_run` (audit-logged).
#[utoipa::path(post, path = "/api/v1/sensors/{id}/calibration/calibrator", tag = "sensors",
    params(("id" = i64, Path, description = "Sensor id"), CalibratorQuery),
    request_body(content = String, description = "The capture on the calibrator (text/plain, CSV or multipart field `file`)", content_type = "text/plain"),
    responses((status = 200, body = CalibratorReport), (status = 403, body = Problem), (status = 404, body = Problem),
        (status = 413, body = Problem), (status = 422, body = Problem)))]
async fn calibrate_on_calibrator(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<CalibratorQuery>,
    request: Request,
) -> ApiResult<Json<CalibratorReport>> {
    access::require_researcher(&principal)?;
    let sensor = db::sensors::get(&state.db, id)
        .await?
        .ok_or_else(|| ApiError::not_found("sensor"))?;
    let (axis, _) = super::analyses::axis_index(Some(&q.axis))?;
    let frequency_hz = q.frequency_hz.unwrap_or(159.2);
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(ApiError::validation(
            "frequency_hz",
            "must be a positive frequency",
        ));
    }
    let nominal = q.amplitude_m_s2.unwrap_or(10.0);
    if !(nominal.is_finite() && nominal > 0.0) {
        return Err(ApiError::validation(
            "amplitude_m_s2",
            "must be a positive amplitude",
        ));
    }
    let capture = read_capture(
        &state,
        request,
        ParseOptions {
            format: q.format.unwrap_or_default(),
            units: q.units,
            scale: q.scale,
            ..Default::default()
        },
        q.sample_rate_hz,
    )
    .await?;
    let fit = state
        .run_cpu(move || {
            if capture.accepted == 0 {
                return Err(ApiError::validation("file", "no samples were recognised in the capture"));
            }
            let Some(fs) = capture.sample_rate_hz else {
                return Err(ApiError::validation(
                    "sample_rate_hz",
                    "the capture has no time column; give its sample rate",
                ));
            };
            if capture.segments.len() > 1 {
                return Err(ApiError::validation(
                    "file",
                    format!(
                        "the capture has {} segments (a pause or a reset): record one continuous stretch on the calibrator",
                        capture.segments.len()
                    ),
                ));
            }
            if frequency_hz >= 0.5 * fs {
                return Err(ApiError::validation(
                    "frequency_hz",
                    format!("{frequency_hz} Hz is above the Nyquist frequency of the capture's {fs} Hz"),
                ));
            }
            let values = [&capture.samples.x_m_s2, &capture.samples.y_m_s2, &capture.samples.z_m_s2][axis];
            // On the capture's fitted grid: the stamps' jitter is not the samples'.
            let t: Vec<f64> = (0..values.len()).map(|k| k as f64 / fs).collect();
            analysis::calibrator::fit_calibrator_sine(&t, values, frequency_hz, 0.02).map_err(ApiError::from)
        })
        .await??;
    let sensitivity = fit.amplitude / nominal;
    let mut calibration = sensor.calibration.clone().unwrap_or(Calibration {
        offset_m_s2: [0.0; 3],
        gain: [1.0; 3],
        date: chrono::Utc::now().date_naive(),
        method: String::new(),
    });
    calibration.gain[axis] = sensitivity;
    calibration.date = chrono::Utc::now().date_naive();
    calibration.method = match calibration.method.as_str() {
        "" | "calibrator" => "calibrator".into(),
        m if m.ends_with("+calibrator") => m.into(),
        m => format!("{m}+calibrator"),
    };
    calibration
        .validate()
        .map_err(|(f, m)| ApiError::validation(f, m))?;
    if !q.dry_run {
        let detail = format!(
            "calibrator axis={} {frequency_hz} Hz {nominal} m/s2: sensitivity {sensitivity}",
            q.axis
        );
        store_calibration(&state, &principal, sensor, &calibration, &detail).await?;
    }
    Ok(Json(CalibratorReport {
        calibration,
        axis: q.axis,
        nominal_frequency_hz: frequency_hz,
        frequency_hz: fit.frequency_hz,
        nominal_amplitude_m_s2: nominal,
        amplitude_m_s2: fit.amplitude,
        sensitivity,
        residual_rms_m_s2: fit.residual_rms,
        stored: !q.dry_run,
    }))
}
