//! Streams: one per sensor placement in a session (several at one placement when
//! labelled: co-located sensors).

use chrono::{DateTime, Utc};
use serde::Serialize;
use utoipa::ToSchema;

use super::{Db, now};
use crate::domain::Calibration;
use crate::on_pool;
use crate::store::ContentDigest;

/// A stream of three-axis samples from one placement in a session.
#[derive(Debug, Clone, Serialize, ToSchema, sqlx::FromRow)]
pub struct Stream {
    /// Id.
    pub id: i64,
    /// The session.
    pub session_id: i64,
    /// The study (through the session's subject).
    pub study_id: i64,
    /// Where the sensor sits (e.g. `drill`, `elbow`, `knee`).
    pub placement: String,
    /// Tells co-located sensors apart (e.g. `arduino`, `reference`): unique per session
    /// and placement; `null` for the one unlabelled stream of a placement.
    pub label: Option<String>,
    /// The sensor used, if registered.
    pub sensor_id: Option<i64>,
    /// Nominal sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Units of the stored samples (`m_s2`).
    pub units: String,
    /// The axes measured, `["x", "y", "z"]` but for a professional chain's file that
    /// held one or two: an absent axis reads as `null` in downloads, is left out of
    /// a_hv (with a warning) and of comparisons.
    #[sqlx(try_from = "String")]
    #[schema(value_type = Vec<String>)]
    pub axes: MeasuredAxes,
    /// What the stream holds: `samples` (an accelerometer's signal) or
    /// `logged_values` (a human-vibration meter's per-interval values).
    pub kind: StreamKind,
    /// How the sensor axes map onto the body (e.g. "x along forearm, z dorsal").
    pub axis_orientation: String,
    /// When the stream was created.
    pub created_at: DateTime<Utc>,
    /// Samples stored.
    pub sample_count: i64,
    /// Time of the first and last stored sample (s), if any.
    pub t_start_s: Option<f64>,
    /// Time of the last stored sample (s).
    pub t_end_s: Option<f64>,
    /// The calibration applied to the stored (raw) samples on every read and analysis: a
    /// snapshot of the sensor's calibration taken when the first samples were stored, or
    /// set explicitly. `GET …/samples?raw=true` returns the values without it.
    #[schema(value_type = Option<Calibration>)]
    pub calibration: Option<sqlx::types::Json<Calibration>>,
}

/// The axes a stream measured (x, y, z), stored as `xyz`, `xz`, `z` …
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeasuredAxes(pub [bool; 3]);

impl MeasuredAxes {
    /// All three.
    pub const ALL: Self = Self([true; 3]);

    /// The measured axes' names (`x`, `y`, `z`), in order.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        ["x", "y", "z"]
            .into_iter()
            .zip(self.0)
            .filter_map(|(a, m)| m.then_some(a))
    }

    /// As stored: the measured axes' letters in order.
    pub fn letters(self) -> String {
        self.names().collect()
    }

    /// True when all three were measured.
    pub fn all(self) -> bool {
        self.0 == [true; 3]
    }
}

impl TryFrom<String> for MeasuredAxes {
    type Error = String;

    fn try_from(s: String) -> Result<Self, String> {
        let axes = [s.contains('x'), s.contains('y'), s.contains('z')];
        if s.is_empty() || s.chars().any(|c| !matches!(c, 'x' | 'y' | 'z')) {
            return Err(format!("{s:?} is not a set of axes"));
        }
        Ok(Self(axes))
    }
}

impl Serialize for MeasuredAxes {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.names())
    }
}

/// What a stream holds.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize, ToSchema, sqlx::Type,
)]
#[serde(rename_all = "snake_case")]
#[sqlx(type_name = "text", rename_all = "snake_case")]
pub enum StreamKind {
    /// Three-axis samples: an accelerometer's signal (every stream before migration 0010).
    #[default]
    Samples,
    /// A human-vibration meter's logged values: per interval a_w, MTVV, VDV and peak
    /// per axis (`POST /streams/{id}/logged-values`), never samples.
    LoggedValues,
}

/// The writable fields of a stream.
#[derive(Debug, Clone)]
pub struct StreamFields {
    /// See [`Stream::placement`].
    pub placement: String,
    /// See [`Stream::label`] (`""`: none).
    pub label: String,
    /// See [`Stream::sensor_id`].
    pub sensor_id: Option<i64>,
    /// See [`Stream::sample_rate_hz`].
    pub sample_rate_hz: f64,
    /// See [`Stream::axis_orientation`].
    pub axis_orientation: String,
    /// See [`Stream::calibration`].
    pub calibration: Option<Calibration>,
    /// See [`Stream::kind`]: set when the stream is created, never changed.
    pub kind: StreamKind,
}

/// The stream columns with the stored sample count and time span (one literal, so
/// `query_as` keeps a `&'static str`).
macro_rules! select_streams {
    () => {
        "select t.id, t.session_id, j.study_id, t.placement, nullif(t.label, '') as label, t.sensor_id, t.sample_rate_hz, t.units, t.kind, t.axes, \
         t.axis_orientation, t.created_at, \
         cast(coalesce((select sum(c.sample_count) from sample_chunks c where c.stream_id = t.id), 0) as bigint) as sample_count, \
         (select min(c.t_start_s) from sample_chunks c where c.stream_id = t.id) as t_start_s, \
         (select max(c.t_end_s) from sample_chunks c where c.stream_id = t.id) as t_end_s, t.calibration \
         from streams t join sessions s on s.id = t.session_id join subjects j on j.id = s.subject_id "
    };
}

/// Creates a stream in a session.
pub async fn create(db: &Db, session_id: i64, f: &StreamFields) -> Result<Stream, sqlx::Error> {
    let id = on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "insert into streams (session_id, placement, sensor_id, sample_rate_hz, axis_orientation, created_at, calibration, \
         content_digest, content_chunks, label, kind) values ($1, $2, $3, $4, $5, $6, $7, $8, 0, $9, $10) returning id",
    )
    .bind(session_id)
    .bind(&f.placement)
    .bind(f.sensor_id)
    .bind(f.sample_rate_hz)
    .bind(&f.axis_orientation)
    .bind(now())
    .bind(f.calibration.as_ref().map(sqlx::types::Json))
    .bind(crate::store::ContentDigest::empty().hex())
    .bind(&f.label)
    .bind(f.kind)
    .fetch_one(pool)
    .await)?;
    get(db, id).await?.ok_or(sqlx::Error::RowNotFound)
}

/// The digest of the stream's stored chunks (`store::digest`), read from the stream row;
/// for a stream stored before the digest existed, computed once from its chunks and
/// recorded (unless chunks were appended meanwhile). Returns the chunks it read then.
pub async fn content(
    db: &Db,
    id: i64,
) -> Result<(ContentDigest, Option<Vec<super::samples::StoredChunk>>), sqlx::Error> {
    let stored: Option<(Option<String>, Option<i64>)> = on_pool!(db, pool => sqlx::query_as(
        "select content_digest, content_chunks from streams where id = $1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await)?;
    if let Some((Some(hex), Some(chunks))) = stored
        && let Some(digest) = ContentDigest::from_stored(&hex, chunks)
    {
        return Ok((digest, None));
    }
    let chunks = super::samples::chunks(db, id, None, None).await?;
    let digest = ContentDigest::of(chunks.iter().map(|c| c.payload.as_slice()));
    on_pool!(db, pool => sqlx::query(
        "update streams set content_digest = $2, content_chunks = $3 where id = $1 and content_digest is null \
         and (select count(*) from sample_chunks where stream_id = $1) = $3",
    )
    .bind(id)
    .bind(digest.hex())
    .bind(digest.chunks())
    .execute(pool)
    .await
    .map(|_| ()))?;
    Ok((digest, Some(chunks)))
}

/// A stream by id.
pub async fn get(db: &Db, id: i64) -> Result<Option<Stream>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, Stream>(
        concat!(select_streams!(), "where t.id = $1"),
    )
    .bind(id)
    .fetch_optional(pool)
    .await)
}

/// The streams of a session, by id.
pub async fn list_for_session(db: &Db, session_id: i64) -> Result<Vec<Stream>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, Stream>(
        concat!(select_streams!(), "where t.session_id = $1 order by t.id"),
    )
    .bind(session_id)
    .fetch_all(pool)
    .await)
}

/// Replaces a stream's writable fields.
pub async fn update(db: &Db, id: i64, f: &StreamFields) -> Result<Option<Stream>, sqlx::Error> {
    let n = on_pool!(db, pool => sqlx::query(
        "update streams set placement = $2, sensor_id = $3, sample_rate_hz = $4, axis_orientation = $5, calibration = $6, \
         label = $7 where id = $1",
    )
    .bind(id)
    .bind(&f.placement)
    .bind(f.sensor_id)
    .bind(f.sample_rate_hz)
    .bind(&f.axis_orientation)
    .bind(f.calibration.as_ref().map(sqlx::types::Json))
    .bind(&f.label)
    .execute(pool)
    .await.map(|r| r.rows_affected()))?;
    if n == 0 { Ok(None) } else { get(db, id).await }
}

/// Records the axes a stream's one capture measured (set after its samples are stored).
pub async fn set_axes(db: &Db, id: i64, axes: MeasuredAxes) -> Result<(), sqlx::Error> {
    on_pool!(db, pool => sqlx::query(
        "update streams set axes = $2 where id = $1",
    )
    .bind(id)
    .bind(axes.letters())
    .execute(pool)
    .await
    .map(|_| ()))
}

/// The axes a stream measured (all three for a stream that does not exist).
pub async fn axes(db: &Db, id: i64) -> Result<MeasuredAxes, sqlx::Error> {
    let axes: Option<String> = on_pool!(db, pool => sqlx::query_scalar("select axes from streams where id = $1")
        .bind(id)
        .fetch_optional(pool)
        .await)?;
    Ok(axes
        .and_then(|a| MeasuredAxes::try_from(a).ok())
        .unwrap_or(MeasuredAxes::ALL))
}

/// Deletes a stream and its samples.
pub async fn delete(db: &Db, id: i64) -> Result<bool, sqlx::Error> {
    on_pool!(db, pool => sqlx::query("delete from streams where id = $1").bind(id).execute(pool).await.map(|r| r.rows_affected()))
        .map(|n| n > 0)
}

/// The calibration applied to a stream's samples ([`Stream::calibration`]).
pub async fn calibration(db: &Db, id: i64) -> Result<Option<Calibration>, sqlx::Error> {
    let c = on_pool!(db, pool => sqlx::query_scalar::<_, Option<sqlx::types::Json<Calibration>>>(
        "select calibration from streams where id = $1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await)?;
    Ok(c.flatten().map(|j| j.0))
}

/// Takes the snapshot of the sensor's calibration for a stream that holds no samples
/// and has none set yet, and returns the calibration in force for the stream.
pub async fn freeze_calibration(db: &Db, id: i64) -> Result<Option<Calibration>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query(
        "update streams set calibration = (select s.calibration from sensors s where s.id = streams.sensor_id) \
         where id = $1 and calibration is null \
         and not exists (select 1 from sample_chunks c where c.stream_id = $1)",
    )
    .bind(id)
    .execute(pool)
    .await
    .map(|r| r.rows_affected()))?;
    calibration(db, id).await
}
