//! Stored analysis results, keyed by kind, parameters, input hash and software version.

use super::{Db, now};
use crate::on_pool;

/// Looks up a stored result by its cache key.
pub async fn find(db: &Db, cache_key: &str) -> Result<Option<serde_json::Value>, sqlx::Error> {
    let text = on_pool!(db, pool => sqlx::query_scalar::<_, sqlx::types::Json<serde_json::Value>>(
        "select result from analysis_results where cache_key = $1",
    )
    .bind(cache_key)
    .fetch_optional(pool)
    .await)?;
    Ok(text.map(|j| j.0))
}

/// What a stored analysis is: a closed set, stored as its name in `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnalysisKind {
    /// `exposure`.
    Exposure,
    /// `spectrum`.
    Spectrum,
    /// `third_octave`.
    ThirdOctave,
    /// `spectrogram`.
    Spectrogram,
    /// `motion_sickness`.
    MotionSickness,
    /// `shocks`.
    Shocks,
    /// `time_history_chart`.
    TimeHistoryChart,
    /// `running_rms_chart`.
    RunningRmsChart,
    /// `weighted_signal_chart`.
    WeightedSignalChart,
    /// `transmissibility`.
    Transmissibility,
    /// `agreement`.
    Agreement,
    /// `logged_agreement`.
    LoggedAgreement,
    /// `model_comparison`.
    ModelComparison,
    /// `model_comparison_look`.
    ModelComparisonLook,
}

impl AnalysisKind {
    /// The name stored in `kind` (and in every cache key).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Exposure => "exposure",
            Self::Spectrum => "spectrum",
            Self::ThirdOctave => "third_octave",
            Self::Spectrogram => "spectrogram",
            Self::MotionSickness => "motion_sickness",
            Self::Shocks => "shocks",
            Self::TimeHistoryChart => "time_history_chart",
            Self::RunningRmsChart => "running_rms_chart",
            Self::WeightedSignalChart => "weighted_signal_chart",
            Self::Transmissibility => "transmissibility",
            Self::Agreement => "agreement",
            Self::LoggedAgreement => "logged_agreement",
            Self::ModelComparison => "model_comparison",
            Self::ModelComparisonLook => "model_comparison_look",
        }
    }
}

impl std::fmt::Display for AnalysisKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What identifies a stored analysis.
#[derive(Debug, Clone)]
pub struct AnalysisKey<'a> {
    /// The stream analysed, if one.
    pub stream_id: Option<i64>,
    /// The session analysed, if one.
    pub session_id: Option<i64>,
    /// Kind.
    pub kind: AnalysisKind,
    /// The parameters, as JSON.
    pub parameters: &'a serde_json::Value,
    /// Hash of the input samples.
    pub input_hash: &'a str,
    /// Version of the software that computed it.
    pub software_version: &'a str,
}

/// Revision of the analysis methods, in every cache key beside the software
/// version: raised when a method changes its numbers within one version, so that
/// results stored before are computed again rather than served. 2: the start level
/// removed before weighting is the mean of a segment's first settling time (it was
/// the segment's mean), the analyses read stored streams piece by piece. 3: the
/// transmissibility (and a model's overlay on it) resamples the output by a
/// windowed sinc, not linearly (which biased |H1| low by sinc²(f/fs)).
pub const METHOD_REVISION: u32 = 3;

impl AnalysisKey<'_> {
    /// The unique cache key: kind, parameters, input hash, version and
    /// [`METHOD_REVISION`].
    pub fn cache_key(&self) -> String {
        crate::store::digest::sha256_hex(&format!(
            "{}|{}|{}|{}|r{METHOD_REVISION}",
            self.kind, self.parameters, self.input_hash, self.software_version
        ))
    }
}

/// Stores a result (ignoring a concurrent duplicate).
pub async fn store(
    db: &Db,
    key: &AnalysisKey<'_>,
    result: &serde_json::Value,
) -> Result<(), sqlx::Error> {
    on_pool!(db, pool => sqlx::query(
        "insert into analysis_results (stream_id, session_id, kind, cache_key, parameters, input_hash, software_version, result, created_at) \
         values ($1, $2, $3, $4, $5, $6, $7, $8, $9) on conflict (cache_key) do nothing",
    )
    .bind(key.stream_id)
    .bind(key.session_id)
    .bind(key.kind.as_str())
    .bind(key.cache_key())
    .bind(sqlx::types::Json(key.parameters))
    .bind(key.input_hash)
    .bind(key.software_version)
    .bind(sqlx::types::Json(result))
    .bind(now())
    .execute(pool)
    .await.map(|r| r.rows_affected()))?;
    Ok(())
}

/// A stored result with what produced it.
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct StoredAnalysis {
    /// The stream analysed, if one.
    pub stream_id: Option<i64>,
    /// The parameters it was computed with.
    pub parameters: sqlx::types::Json<serde_json::Value>,
    /// The result.
    pub result: sqlx::types::Json<serde_json::Value>,
    /// When it was computed.
    pub created_at: chrono::DateTime<chrono::Utc>,
}

/// The newest stored result of `kind` for a session (e.g. its last model comparison).
pub async fn latest_for_session(
    db: &Db,
    session_id: i64,
    kind: AnalysisKind,
) -> Result<Option<StoredAnalysis>, sqlx::Error> {
    on_pool!(db, pool => sqlx::query_as::<_, StoredAnalysis>(
        "select stream_id, parameters, result, created_at from analysis_results \
         where session_id = $1 and kind = $2 order by created_at desc, id desc limit 1",
    )
    .bind(session_id)
    .bind(kind.as_str())
    .fetch_optional(pool)
    .await)
}
