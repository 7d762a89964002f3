//! Measurement sessions.

use chrono::{DateTime, Utc};
use serde::Serialize;
use utoipa::ToSchema;

use super::{Db, now};
use crate::on_pool;

/// A measurement session of one subject.
#[derive(Debug, Clone, Serialize, ToSchema, sqlx::FromRow)]
pub struct Session {
    /// Id.
    pub id: i64,
    /// The subject measured.
    pub subject_id: i64,
    /// The subject's study.
    pub study_id: i64,
    /// What the subject did (e.g. `drill`, `scooter`).
    pub activity: String,
    /// Condition (e.g. `empty`, `wood`, `concrete`, `with_damping`).
    pub condition: String,
    /// Posture (e.g. `elbow_90`, `elbow_180`, `standing`).
    pub posture: String,
    /// Where (e.g. `lab`, `route_1`).
    pub location: String,
    /// When the measurement started.
    pub started_at: Option<DateTime<Utc>>,
    /// Free text.
    pub notes: String,
    /// When the record was created.
    pub created_at: DateTime<Utc>,
}

/// The writable fields of a session.
#[derive(Debug, Clone, Default)]
pub struct SessionFields {
    /// See [`Session::activity`].
    pub activity: String,
    /// See [`Session::condition`].
    pub condition: String,
    /// See [`Session::posture`].
    pub posture: String,
    /// See [`Session::location`].
    pub location: String,
    /// See [`Session::started_at`].
    pub started_at: Option<DateTime<Utc>>,
    /// See [`Session::notes`].
    pub notes: String,
}

/// Filters of the session list.
#[derive(Debug, Clone, Default)]
pub struct SessionFilter {
    /// Only this study.
    pub study_id: Option<i64>,
    /// Only this subject.
    pub subject_id: Option<i64>,
    /// Only activities containing this text (case-insensitive: `dri` finds `drill`).
    pub activity: Option<String>,
    /// Started at or after.
    pub started_from: Option<DateTime<Utc>>,
    /// Started before.
    pub started_to: Option<DateTime<Utc>>,
}

/// The LIKE pattern of "contains `text`", case-insensitive, its `%`, `_` and `\`
/// taken literally.
fn contains_pattern(text: &str) -> String {
    let mut pattern = String::from("%");
    for c in text.to_lowercase().chars() {
        if matches!(c, '%' | '_' | '\\') {
            pattern.push('\\');
        }
        pattern.push(c);
    }
    pattern.push('%');
    pattern
}

/// Creates a session.
pub async fn create(db: &Db, subject_id: i64, f: &SessionFields) -> Result<Session, sqlx::Error> {
    let id = on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "insert into sessions (subject_id, activity, condition, posture, location, started_at, notes, created_at) \
         values ($1, $2, $3, $4, $5, $6, $7, $8) returning id",
    )
    .bind(subject_id)
    .bind(&f.activity)
    .bind(&f.condition)
    .bind(&f.posture)
    .bind(&f.location)
    .bind(f.started_at)
    .bind(&f.notes)
    .bind(now())
    .fetch_one(pool)
    .await)?;
    get(db, id).await?.ok_or(sqlx::Error::RowNotFound)
}

/// A session by id.
pub async fn get(db: &Db, id: i64) -> Result<Option<Session>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, Session>(
        "select s.*, j.study_id from sessions s join subjects j on j.id = s.subject_id where s.id = $1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await)
}

/// Replaces a session's writable fields.
pub async fn update(db: &Db, id: i64, f: &SessionFields) -> Result<Option<Session>, sqlx::Error> {
    let n = on_pool!(db, pool => sqlx::query(
        "update sessions set activity = $2, condition = $3, posture = $4, location = $5, started_at = $6, notes = $7 where id = $1",
    )
    .bind(id)
    .bind(&f.activity)
    .bind(&f.condition)
    .bind(&f.posture)
    .bind(&f.location)
    .bind(f.started_at)
    .bind(&f.notes)
    .execute(pool)
    .await.map(|r| r.rows_affected()))?;
    if n == 0 { Ok(None) } else { get(db, id).await }
}

/// Sessions visible to a user, filtered, newest start first.
pub async fn list_visible(
    db: &Db,
    user_id: i64,
    is_admin: bool,
    filter: &SessionFilter,
    limit: i64,
    offset: i64,
) -> Result<(Vec<Session>, i64), sqlx::Error> {
    let items = on_pool!(db, pool => sqlx::query_as::<_, Session>(
        "select s.*, j.study_id from sessions s join subjects j on j.id = s.subject_id \
         where ($1 or j.study_id in (select study_id from study_members where user_id = $2)) \
         and ($3 is null or j.study_id = $3) and ($4 is null or s.subject_id = $4) \
         and ($5 is null or lower(s.activity) like $5 escape '\\') and ($6 is null or s.started_at >= $6) and ($7 is null or s.started_at < $7) \
         order by s.started_at desc, s.id desc limit $8 offset $9",
    )
    .bind(is_admin)
    .bind(user_id)
    .bind(filter.study_id)
    .bind(filter.subject_id)
    .bind(filter.activity.as_deref().map(contains_pattern))
    .bind(filter.started_from)
    .bind(filter.started_to)
    .bind(limit)
    .bind(offset)
    .fetch_all(pool)
    .await)?;
    let total = on_pool!(db, pool => sqlx::query_scalar::<_, i64>(
        "select count(*) from sessions s join subjects j on j.id = s.subject_id \
         where ($1 or j.study_id in (select study_id from study_members where user_id = $2)) \
         and ($3 is null or j.study_id = $3) and ($4 is null or s.subject_id = $4) \
         and ($5 is null or lower(s.activity) like $5 escape '\\') and ($6 is null or s.started_at >= $6) and ($7 is null or s.started_at < $7)",
    )
    .bind(is_admin)
    .bind(user_id)
    .bind(filter.study_id)
    .bind(filter.subject_id)
    .bind(filter.activity.as_deref().map(contains_pattern))
    .bind(filter.started_from)
    .bind(filter.started_to)
    .fetch_one(pool)
    .await)?;
    Ok((items, total))
}

/// Deletes a session with its streams and samples.
pub async fn delete(db: &Db, id: i64) -> Result<bool, sqlx::Error> {
    on_pool!(db, pool => sqlx::query("delete from sessions where id = $1").bind(id).execute(pool).await.map(|r| r.rows_affected()))
        .map(|n| n > 0)
}
