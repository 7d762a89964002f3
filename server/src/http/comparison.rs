//! A study's results side by side, `GET /api/v1/studies/{id}/comparison`: one row
//! per session × stream with its subject, condition, placement and the exposure
//! document's metrics (stored analyses, computed once), and per group of rows
//! (by any of the row's columns) n, mean, standard deviation and range of each
//! metric: the thesis's tables (drill empty / wood / concrete, elbow at 90° and
//! 180°, subject groups) without a spreadsheet.

use std::collections::BTreeMap;

use analysis::exposure::{ExposureAssessment, ExposureKind};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::extract::AppQuery;
use crate::analyses::{ExposureChoices, service};
use crate::auth::Principal;
use crate::auth::access::{self, Need};
use crate::db;
use crate::error::{ApiError, ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(study_comparison))
}

/// What to compare.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ComparisonQuery {
    /// `hand-arm` or `whole-body` for every row; by default each stream's
    /// placement's (and its session's posture's), as `GET /streams/{id}/exposure`.
    #[param(value_type = Option<String>)]
    pub kind: Option<ExposureKind>,
    /// Daily exposure time (h) of every A(8), default 8.
    pub exposure_hours: Option<f64>,
    /// The columns rows are grouped by, comma-separated (default
    /// `activity,condition,placement`): any of `subject_code`, `sex`, `activity`,
    /// `condition`, `placement`, `label`, `posture`, `role`, `kind`.
    pub group_by: Option<String>,
    /// Only streams of this role: `source` (where exposure is measured) or `body`.
    pub role: Option<String>,
    /// `json` (default) or `csv` (the rows).
    pub format: Option<String>,
}

/// One stream of one session, with its exposure's metrics.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ComparisonRow {
    /// The session.
    pub session_id: i64,
    /// The stream.
    pub stream_id: i64,
    /// The subject's pseudonymous code.
    pub subject_code: String,
    /// The subject's sex, when recorded.
    pub sex: Option<String>,
    /// The subject's age, years.
    pub age_years: Option<f64>,
    /// The subject's body mass, kg.
    pub body_mass_kg: Option<f64>,
    /// The session's activity.
    pub activity: String,
    /// The session's condition.
    pub condition: String,
    /// The session's posture.
    pub posture: String,
    /// The stream's placement.
    pub placement: String,
    /// The stream's label (co-located sensors), empty when none.
    pub label: String,
    /// `source` (exposure is measured here) or `body` (what the body transmits).
    pub role: String,
    /// The weightings' family of the row's metrics.
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// Duration analysed, s.
    pub duration_s: f64,
    /// Frequency-weighted r.m.s. of x, y, z (before k), m/s².
    pub a_w_x_m_s2: f64,
    /// y.
    pub a_w_y_m_s2: f64,
    /// z.
    pub a_w_z_m_s2: f64,
    /// Vibration total value (hand-arm rows), m/s².
    pub a_hv_m_s2: Option<f64>,
    /// The highest k·a_w (whole-body rows), m/s².
    pub a_w_max_m_s2: Option<f64>,
    /// A(8) for the stated daily time, m/s².
    pub a8_m_s2: f64,
    /// A(8) against the action and limit values.
    pub status: String,
    /// The highest axis's VDV, m/s^1.75 (before k).
    pub vdv_m_s1_75: f64,
    /// The highest axis's crest factor.
    pub crest_factor: Option<f64>,
}

/// A metric's statistics over a group's rows that have it.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct MetricStats {
    /// Rows with the metric.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1), none for one row.
    pub sd: Option<f64>,
    /// Least.
    pub min: f64,
    /// Greatest.
    pub max: f64,
}

/// The rows sharing the values of the grouping columns.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ComparisonGroup {
    /// The grouping columns and their values.
    pub key: BTreeMap<String, String>,
    /// Rows in the group.
    pub n: usize,
    /// Subjects in the group.
    pub subjects: usize,
    /// Statistics of `a8_m_s2`, `a_hv_m_s2`, `a_w_max_m_s2`, `vdv_m_s1_75` over the
    /// rows that have each.
    pub metrics: BTreeMap<String, MetricStats>,
}

/// A study's comparison.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct StudyComparison {
    /// The study.
    pub study_id: i64,
    /// The daily time of every A(8), h.
    pub exposure_hours: f64,
    /// The grouping columns.
    pub group_by: Vec<String>,
    /// One per session × stream with samples.
    pub rows: Vec<ComparisonRow>,
    /// One per distinct value of the grouping columns, in the rows' order of first
    /// appearance.
    pub groups: Vec<ComparisonGroup>,
}

const GROUP_COLUMNS: [&str; 9] = [
    "subject_code",
    "sex",
    "activity",
    "condition",
    "placement",
    "label",
    "posture",
    "role",
    "kind",
];

const METRICS: [&str; 4] = ["a8_m_s2", "a_hv_m_s2", "a_w_max_m_s2", "vdv_m_s1_75"];

impl ComparisonRow {
    fn column(&self, name: &str) -> String {
        match name {
            "subject_code" => self.subject_code.clone(),
            "sex" => self.sex.clone().unwrap_or_default(),
            "activity" => self.activity.clone(),
            "condition" => self.condition.clone(),
            "placement" => self.placement.clone(),
            "label" => self.label.clone(),
            "posture" => self.posture.clone(),
            "role" => self.role.clone(),
            _ => self.kind_name().into(),
        }
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            ExposureKind::HandArm => "hand-arm",
            ExposureKind::WholeBody => "whole-body",
        }
    }

    fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "a8_m_s2" => Some(self.a8_m_s2),
            "a_hv_m_s2" => self.a_hv_m_s2,
            "a_w_max_m_s2" => self.a_w_max_m_s2,
            _ => Some(self.vdv_m_s1_75),
        }
    }

    fn new(
        session: &db::sessions::Session,
        subject: &db::subjects::Subject,
        stream: &db::streams::Stream,
        role: &str,
        doc: &ExposureAssessment,
    ) -> Self {
        let axes: Vec<_> = doc.axes.iter().collect();
        let highest = |f: &dyn Fn(&analysis::exposure::AxisExposure) -> Option<f64>| {
            axes.iter().filter_map(|a| f(a)).reduce(f64::max)
        };
        Self {
            session_id: session.id,
            stream_id: stream.id,
            subject_code: subject.code.clone(),
            sex: subject.sex.and_then(|s| {
                serde_json::to_value(s)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
            }),
            age_years: subject.age_years.map(|a| a as f64),
            body_mass_kg: subject.body_mass_kg,
            activity: session.activity.clone(),
            condition: session.condition.clone(),
            posture: session.posture.clone(),
            placement: stream.placement.clone(),
            label: stream.label.clone().unwrap_or_default(),
            role: role.into(),
            kind: doc.kind,
            duration_s: doc.duration_s,
            a_w_x_m_s2: doc.axes.x.weighted_rms_m_s2,
            a_w_y_m_s2: doc.axes.y.weighted_rms_m_s2,
            a_w_z_m_s2: doc.axes.z.weighted_rms_m_s2,
            a_hv_m_s2: doc.a_hv_m_s2,
            a_w_max_m_s2: match doc.kind {
                ExposureKind::WholeBody => highest(&|a| Some(a.k * a.weighted_rms_m_s2)),
                ExposureKind::HandArm => None,
            },
            a8_m_s2: doc.daily.a8_m_s2,
            status: serde_json::to_value(doc.daily.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            vdv_m_s1_75: highest(&|a| Some(a.vdv_m_s1_75)).unwrap_or(0.0),
            crest_factor: highest(&|a| a.crest_factor),
        }
    }
}

/// n, mean, sample standard deviation and range of `values` (none when empty).
pub fn metric_stats(values: &[f64]) -> Option<MetricStats> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let (mean, sd) = analysis::agreement::mean_and_sd(values);
    Some(MetricStats {
        n,
        mean,
        sd: (n > 1).then_some(sd),
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// The rows grouped by `columns`, in order of first appearance.
pub fn group_rows(rows: &[ComparisonRow], columns: &[String]) -> Vec<ComparisonGroup> {
    let mut order: Vec<BTreeMap<String, String>> = Vec::new();
    let mut members: BTreeMap<Vec<String>, Vec<&ComparisonRow>> = BTreeMap::new();
    for row in rows {
        let values: Vec<String> = columns.iter().map(|c| row.column(c)).collect();
        let entry = members.entry(values.clone()).or_default();
        if entry.is_empty() {
            order.push(columns.iter().cloned().zip(values).collect());
        }
        entry.push(row);
    }
    order
        .into_iter()
        .map(|key| {
            let values: Vec<String> = columns.iter().map(|c| key[c].clone()).collect();
            let group = &members[&values];
            let mut subjects: Vec<&str> = group.iter().map(|r| r.subject_code.as_str()).collect();
            subjects.sort_unstable();
            subjects.dedup();
            let metrics = METRICS
                .iter()
                .filter_map(|m| {
                    let values: Vec<f64> = group.iter().filter_map(|r| r.metric(m)).collect();
                    metric_stats(&values).map(|s| ((*m).to_string(), s))
                })
                .collect();
            ComparisonGroup {
                key,
                n: group.len(),
                subjects: subjects.len(),
                metrics,
            }
        })
        .collect()
}

/// The study's sessions × streams with their exposure metrics and their groups'
/// statistics (n, mean, standard deviation, range). Every exposure is a stored
/// analysis (computed once, then read back); `format=csv` downloads the rows.
#[utoipa::path(get, path = "/api/v1/studies/{id}/comparison", tag = "studies",
    params(("id" = i64, Path, description = "Study id"), ComparisonQuery),
    responses((status = 200, body = StudyComparison), (status = 403, body = Problem), (status = 404, body = Problem), (status = 422, body = Problem)))]
async fn study_comparison(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<ComparisonQuery>,
) -> ApiResult<Response> {
    access::check_study(&state.db, &principal, id, Need::Read, "study").await?;
    let hours = q.exposure_hours.unwrap_or(8.0);
    analysis::exposure::daily::check_exposure_hours("exposure_hours", hours)?;
    let group_by: Vec<String> = q
        .group_by
        .as_deref()
        .unwrap_or("activity,condition,placement")
        .split(',')
        .map(|c| c.trim().to_string())
        .filter(|c| !c.is_empty())
        .collect();
    if let Some(bad) = group_by
        .iter()
        .find(|c| !GROUP_COLUMNS.contains(&c.as_str()))
    {
        return Err(ApiError::validation(
            "group_by",
            format!("unknown column `{bad}`; group by any of {GROUP_COLUMNS:?}"),
        ));
    }
    if let Some(role) = q.role.as_deref()
        && !matches!(role, "source" | "body")
    {
        return Err(ApiError::validation("role", "must be `source` or `body`"));
    }
    let csv = match q.format.as_deref() {
        None | Some("json") => false,
        Some("csv") => true,
        Some(_) => return Err(ApiError::validation("format", "must be `json` or `csv`")),
    };
    let filter = db::sessions::SessionFilter {
        study_id: Some(id),
        ..Default::default()
    };
    let (mut sessions, _) =
        db::sessions::list_visible(&state.db, principal.user_id, true, &filter, 100_000, 0).await?;
    sessions.reverse(); // oldest first
    let (subjects, _) =
        db::subjects::list_visible(&state.db, principal.user_id, true, Some(id), 100_000, 0)
            .await?;
    let subjects: BTreeMap<i64, db::subjects::Subject> =
        subjects.into_iter().map(|s| (s.id, s)).collect();
    let mut rows = Vec::new();
    for session in &sessions {
        let Some(subject) = subjects.get(&session.subject_id) else {
            continue;
        };
        for stream in db::streams::list_for_session(&state.db, session.id).await? {
            if stream.sample_count == 0 || stream.kind != db::streams::StreamKind::Samples {
                continue;
            }
            let role = if crate::placement::on_body(&stream.placement) {
                "body"
            } else {
                "source"
            };
            if q.role.as_deref().is_some_and(|r| r != role) {
                continue;
            }
            let doc = service::placed_exposure(
                &state,
                &stream,
                q.kind,
                hours,
                ExposureChoices::default(),
            )
            .await?;
            rows.push(ComparisonRow::new(session, subject, &stream, role, &doc));
        }
    }
    if csv {
        return Ok((
            [
                (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    format!("attachment; filename=\"study-{id}-comparison.csv\""),
                ),
            ],
            rows_csv(&rows),
        )
            .into_response());
    }
    let groups = group_rows(&rows, &group_by);
    Ok(Json(StudyComparison {
        study_id: id,
        exposure_hours: hours,
        group_by,
        rows,
        groups,
    })
    .into_response())
}

/// The rows as CSV, one header line; empty cells for absent values.
fn rows_csv(rows: &[ComparisonRow]) -> String {
    let mut out = String::from(
        "session_id,stream_id,subject_code,sex,age_years,body_mass_kg,activity,condition,posture,placement,label,role,kind,duration_s,a_w_x_m_s2,a_w_y_m_s2,a_w_z_m_s2,a_hv_m_s2,a_w_max_m_s2,a8_m_s2,status,vdv_m_s1_75,crest_factor\n",
    );
    let text = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let number = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let cells = [
            r.session_id.to_string(),
            r.stream_id.to_string(),
            text(&r.subject_code),
            text(r.sex.as_deref().unwrap_or_default()),
            number(r.age_years),
            number(r.body_mass_kg),
            text(&r.activity),
            text(&r.condition),
            text(&r.posture),
            text(&r.placement),
            text(&r.label),
            r.role.clone(),
            r.kind_name().into(),
            r.duration_s.to_string(),
            r.a_w_x_m_s2.to_string(),
            r.a_w_y_m_s2.to_string(),
            r.a_w_z_m_s2.to_string(),
            number(r.a_hv_m_s2),
            number(r.a_w_max_m_s2),
            r.a8_m_s2.to_string(),
            r.status.clone(),
            r.vdv_m_s1_75.to_string(),
            number(r.crest_factor),
        ];
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}
