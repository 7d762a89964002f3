//! A logged-values stream's intervals (`logged_intervals`, migration 0010): a
//! human-vibration meter's per-interval a_w, MTVV, VDV and peak per axis.

use analysis::logged::LoggedInterval;

use super::Db;
use crate::on_pool;

/// Rows per insert statement (16 values each: well inside both backends' limits).
const ROWS_PER_INSERT: usize = 500;

/// One stored interval, as its row reads.
#[derive(sqlx::FromRow)]
struct Row {
    t_s: f64,
    duration_s: f64,
    a_w_x: Option<f64>,
    a_w_y: Option<f64>,
    a_w_z: Option<f64>,
    mtvv_x: Option<f64>,
    mtvv_y: Option<f64>,
    mtvv_z: Option<f64>,
    vdv_x: Option<f64>,
    vdv_y: Option<f64>,
    vdv_z: Option<f64>,
    peak_x: Option<f64>,
    peak_y: Option<f64>,
    peak_z: Option<f64>,
}

impl From<Row> for LoggedInterval {
    fn from(r: Row) -> Self {
        Self {
            t_s: r.t_s,
            duration_s: r.duration_s,
            a_w_m_s2: [r.a_w_x, r.a_w_y, r.a_w_z],
            mtvv_m_s2: [r.mtvv_x, r.mtvv_y, r.mtvv_z],
            vdv_m_s1_75: [r.vdv_x, r.vdv_y, r.vdv_z],
            peak_m_s2: [r.peak_x, r.peak_y, r.peak_z],
        }
    }
}

/// Stores `intervals` as the log of stream `stream_id`, all or none. Returns `false`
/// (and stores nothing) when the stream already holds a log.
pub async fn store(
    db: &Db,
    stream_id: i64,
    intervals: &[LoggedInterval],
) -> Result<bool, sqlx::Error> {
    macro_rules! store_in {
        ($pool:expr, $backend:ty) => {{
            let mut tx = $pool.begin().await?;
            let held: i64 = sqlx::query_scalar("select count(*) from logged_intervals where stream_id = $1")
                .bind(stream_id)
                .fetch_one(&mut *tx)
                .await?;
            if held > 0 {
                return Ok(false);
            }
            for (batch, rows) in intervals.chunks(ROWS_PER_INSERT).enumerate() {
                let mut insert = sqlx::QueryBuilder::<$backend>::new(
                    "insert into logged_intervals (stream_id, seq, t_s, duration_s, a_w_x, a_w_y, a_w_z, \
                     mtvv_x, mtvv_y, mtvv_z, vdv_x, vdv_y, vdv_z, peak_x, peak_y, peak_z) ",
                );
                insert.push_values(rows.iter().enumerate(), |mut b, (i, row)| {
                    b.push_bind(stream_id)
                        .push_bind((batch * ROWS_PER_INSERT + i) as i64)
                        .push_bind(row.t_s)
                        .push_bind(row.duration_s);
                    for values in [row.a_w_m_s2, row.mtvv_m_s2, row.vdv_m_s1_75, row.peak_m_s2] {
                        for v in values {
                            b.push_bind(v);
                        }
                    }
                });
                insert.build().execute(&mut *tx).await?;
            }
            tx.commit().await?;
            Ok(true)
        }};
    }
    match db {
        Db::Sqlite(pool) => store_in!(pool, sqlx::Sqlite),
        Db::Postgres(pool) => store_in!(pool, sqlx::Postgres),
    }
}

/// The log of stream `stream_id`, in time order (empty: none stored).
pub async fn intervals(db: &Db, stream_id: i64) -> Result<Vec<LoggedInterval>, sqlx::Error> {
    let rows = on_pool!(db, pool => sqlx::query_as::<_, Row>(
        "select t_s, duration_s, a_w_x, a_w_y, a_w_z, mtvv_x, mtvv_y, mtvv_z, vdv_x, vdv_y, vdv_z, \
         peak_x, peak_y, peak_z from logged_intervals where stream_id = $1 order by seq",
    )
    .bind(stream_id)
    .fetch_all(pool)
    .await)?;
    Ok(rows.into_iter().map(LoggedInterval::from).collect())
}
