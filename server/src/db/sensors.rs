//! Sensors and their calibration.

use chrono::{DateTime, Utc};
use serde::Serialize;
use sqlx::types::Json;
use utoipa::ToSchema;

use super::{Db, now};
use crate::domain::Calibration;
use crate::on_pool;

/// An accelerometer (lab equipment, shared by every study).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Sensor {
    /// Id.
    pub id: i64,
    /// Model (e.g. "ADXL345").
    pub model: String,
    /// Serial number or board label, unique.
    pub serial: String,
    /// Measurement range, ± g.
    pub range_g: f64,
    /// Resolution setting: `full_resolution` (3.9 mg/LSB) or `10_bit`.
    pub resolution: String,
    /// The current calibration, if any.
    pub calibration: Option<Calibration>,
    /// When it was registered.
    pub created_at: DateTime<Utc>,
}

#[derive(sqlx::FromRow)]
struct Row {
    id: i64,
    model: String,
    serial: String,
    range_g: f64,
    resolution: String,
    calibration: Option<Json<Calibration>>,
    created_at: DateTime<Utc>,
}

impl From<Row> for Sensor {
    fn from(r: Row) -> Self {
        Self {
            id: r.id,
            model: r.model,
            serial: r.serial,
            range_g: r.range_g,
            resolution: r.resolution,
            calibration: r.calibration.map(|j| j.0),
            created_at: r.created_at,
        }
    }
}

/// Registers a sensor.
pub async fn create(
    db: &Db,
    model: &str,
    serial: &str,
    range_g: f64,
    resolution: &str,
    calibration: Option<&Calibration>,
) -> Result<Sensor, sqlx::Error> {
    let row = on_pool!(db, pool => sqlx::query_as::<_, Row>(
        "insert into sensors (model, serial, range_g, resolution, calibration, created_at) \
         values ($1, $2, $3, $4, $5, $6) returning *",
    )
    .bind(model)
    .bind(serial)
    .bind(range_g)
    .bind(resolution)
    .bind(calibration.map(Json))
    .bind(now())
    .fetch_one(pool)
    .await)?;
    Ok(row.into())
}

/// A sensor by id.
pub async fn get(db: &Db, id: i64) -> Result<Option<Sensor>, sqlx::Error> {
    let row = on_pool!(db, pool => sqlx::query_as::<_, Row>("select * from sensors where id = $1")
        .bind(id)
        .fetch_optional(pool)
        .await)?;
    Ok(row.map(Into::into))
}

/// A page of sensors, by id.
pub async fn list(db: &Db, limit: i64, offset: i64) -> Result<(Vec<Sensor>, i64), sqlx::Error> {
    let rows = on_pool!(db, pool => sqlx::query_as::<_, Row>("select * from sensors order by id limit $1 offset $2")
        .bind(limit)
        .bind(offset)
        .fetch_all(pool)
        .await)?;
    let total = on_pool!(db, pool => sqlx::query_scalar::<_, i64>("select count(*) from sensors").fetch_one(pool).await)?;
    Ok((rows.into_iter().map(Into::into).collect(), total))
}

/// Replaces a sensor's writable fields.
pub async fn update(db: &Db, s: &Sensor) -> Result<Option<Sensor>, sqlx::Error> {
    let row = on_pool!(db, pool => sqlx::query_as::<_, Row>(
        "update sensors set model = $2, serial = $3, range_g = $4, resolution = $5, calibration = $6 where id = $1 returning *",
    )
    .bind(s.id)
    .bind(&s.model)
    .bind(&s.serial)
    .bind(s.range_g)
    .bind(&s.resolution)
    .bind(s.calibration.as_ref().map(Json))
    .fetch_optional(pool)
    .await)?;
    Ok(row.map(Into::into))
}

/// Deletes a sensor (streams keep their data, losing the link).
pub async fn delete(db: &Db, id: i64) -> Result<bool, sqlx::Error> {
    on_pool!(db, pool => sqlx::query("delete from sensors where id = $1").bind(id).execute(pool).await.map(|r| r.rows_affected()))
        .map(|n| n > 0)
}

/// A sensor's frequency response as measured against a reference beside it
/// (`sensor_frequency_responses`, migration 0010).
#[derive(Debug, Clone, Serialize, ToSchema, sqlx::FromRow)]
pub struct FrequencyResponseRecord {
    /// Id.
    pub id: i64,
    /// The sensor.
    pub sensor_id: i64,
    /// When it was measured (stored).
    pub created_at: DateTime<Utc>,
    /// The session of the comparison.
    pub session_id: Option<i64>,
    /// The sensor's stream in it.
    pub test_stream_id: Option<i64>,
    /// The reference's stream.
    pub reference_stream_id: Option<i64>,
    /// Per axis the one-third-octave band ratios (sensor / reference) with their
    /// coherence, and H1 (magnitude, phase, coherence per bin), and the comparison's
    /// weighting and span.
    #[schema(value_type = Object)]
    pub response: Json<serde_json::Value>,
}

/// Stores a measured frequency response of sensor `sensor_id`.
pub async fn store_frequency_response(
    db: &Db,
    sensor_id: i64,
    (session_id, test_stream_id, reference_stream_id): (i64, i64, i64),
    response: &serde_json::Value,
) -> Result<FrequencyResponseRecord, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, FrequencyResponseRecord>(
        "insert into sensor_frequency_responses (sensor_id, created_at, session_id, test_stream_id, \
         reference_stream_id, response) values ($1, $2, $3, $4, $5, $6) \
         returning id, sensor_id, created_at, session_id, test_stream_id, reference_stream_id, response",
    )
    .bind(sensor_id)
    .bind(now())
    .bind(session_id)
    .bind(test_stream_id)
    .bind(reference_stream_id)
    .bind(Json(response))
    .fetch_one(pool)
    .await)
}

/// A sensor's measured frequency responses, newest first.
pub async fn frequency_responses(
    db: &Db,
    sensor_id: i64,
) -> Result<Vec<FrequencyResponseRecord>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, FrequencyResponseRecord>(
        "select id, sensor_id, created_at, session_id, test_stream_id, reference_stream_id, response \
         from sensor_frequency_responses where sensor_id = $1 order by id desc",
    )
    .bind(sensor_id)
    .fetch_all(pool)
    .await)
}
