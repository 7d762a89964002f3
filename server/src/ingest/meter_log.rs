//! The logged-values export of a human-vibration meter: a table of per-second (or
//! per-interval) weighted r.m.s., MTVV, VDV and peak per axis, as CSV (any of `,`
//! `;` tab separators, decimal commas with `;` or tab) or as an XLSX workbook (its
//! first sheet), read into [`LoggedInterval`]s.
//!
//! ```text
//! [metadata lines …]                      anything before the header row is skipped
//! Time,Aw X [m/s²],Aw Y,Aw Z,MTVV X,…     the header: a time column and ≥ 1 metric column
//! 10:00:00,0.51,0.62,0.40,…               one interval per row
//! ```
//!
//! Columns, matched on the header's words, case-insensitive (units in `[…]` or `(…)`):
//! - time (required): a header with `time`, `date`, `timestamp`, `elapsed`, `start` or
//!   `t_s`; seconds, `hh:mm:ss[.fff]`, `YYYY-MM-DD hh:mm:ss[.fff]` (or `T`),
//!   `DD.MM.YYYY hh:mm:ss`, `DD/MM/YYYY hh:mm:ss`, or a spreadsheet date-time;
//! - duration (optional): `duration`, `interval` or `period`, s; by default the
//!   log's median step between rows (a meter logs at a fixed interval: a missing
//!   row is a gap);
//! - metrics: `aw`, `a_w`, `awrms`, `rms`, `aeq` (weighted r.m.s.), `mtvv`, `vdv`,
//!   `peak` or `pk`, with an axis `x`, `y`, `z` or a channel `ch1`…`ch3` (1 = x), as
//!   words (`Aw X`, `RMS (Ch1)`, `a_w_x_m_s2`) or joined (`awx`);
//! - units: m/s² by default; `mm/s²`, `g` (9.806 65 m/s²) and `dB` (re 10⁻⁶ m/s²,
//!   ISO 1683) are converted; VDV in m/s^1.75.
//!
//! Other columns are ignored and listed as such. A row whose time or a mapped value
//! cannot be read is rejected with its line and reason, never dropped in silence.

use calamine::{Data, Reader, Xlsx, open_workbook_from_rs};
use chrono::NaiveDateTime;
use serde::Serialize;

use analysis::logged::LoggedInterval;

/// Rows a log may hold: a day at one per second, with room.
pub const MAX_LOG_ROWS: usize = 200_000;
/// Rejected rows listed (the count is complete).
const MAX_REJECTED_LISTED: usize = 100;

/// What a logged column carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoggedMetric {
    /// Weighted r.m.s. over the interval.
    AW,
    /// Maximum transient vibration value.
    Mtvv,
    /// Vibration dose value.
    Vdv,
    /// Peak of the weighted signal.
    Peak,
}

/// How a header was read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogColumn {
    /// The header as written.
    pub header: String,
    /// `time`, `duration`, `a_w`, `mtvv`, `vdv`, `peak` or `ignored`.
    pub role: &'static str,
    /// `x`, `y` or `z` for a metric.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis: Option<&'static str>,
    /// The unit read, or the default assumed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
}

/// A row left out, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedRow {
    /// Line (CSV) or row (XLSX), from 1.
    pub line: usize,
    /// Why.
    pub reason: String,
}

/// A meter's log as read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeterLog {
    /// `csv` or `xlsx`.
    pub format: &'static str,
    /// The CSV's separator (`,` `;` or tab) and whether decimals had commas.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub separator: Option<String>,
    /// True when the values were written with decimal commas.
    pub decimal_comma: bool,
    /// The header's line (or row), from 1.
    pub header_line: usize,
    /// Every column and how it was read.
    pub columns: Vec<LogColumn>,
    /// The first row's date and time, when the log gives one (ISO 8601, the meter's
    /// local time).
    pub started_at: Option<String>,
    /// The intervals read, timed from the first (0 s).
    #[serde(skip)]
    pub intervals: Vec<LoggedInterval>,
    /// Rows read.
    pub accepted_rows: usize,
    /// Rows rejected (all of them counted).
    pub rejected_count: usize,
    /// The first rejected rows.
    pub rejected: Vec<RejectedRow>,
}

/// Why a log could not be read at all.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct LogError(pub String);

/// One cell as the file holds it.
#[derive(Debug, Clone, PartialEq)]
enum Cell {
    Empty,
    Text(String),
    Number(f64),
    /// A spreadsheet date-time: days since 1899-12-30.
    Serial(f64),
}

/// Whether `head` opens a ZIP archive (an XLSX workbook).
pub fn is_xlsx(head: &[u8]) -> bool {
    head.starts_with(b"PK\x03\x04")
}

/// Reads a meter's log, CSV or XLSX (told apart by the file's first bytes).
///
/// # Errors
/// [`LogError`] when the file is neither, holds no header row with a time and a
/// metric column, or no interval.
pub fn read_meter_log(bytes: &[u8]) -> Result<MeterLog, LogError> {
    if is_xlsx(bytes) {
        let rows = xlsx_rows(bytes)?;
        read_rows("xlsx", None, false, rows)
    } else {
        let text = decode(bytes);
        let separator = separator_of(&text);
        let decimal_comma =
            separator != ',' && text.lines().skip(1).take(50).any(has_decimal_comma);
        let rows = text
            .lines()
            .map(|line| {
                split(line, separator)
                    .into_iter()
                    .map(|field| text_cell(&field, decimal_comma))
                    .collect()
            })
            .collect();
        read_rows(
            "csv",
            Some(if separator == '\t' {
                "tab".to_string()
            } else {
                separator.to_string()
            }),
            decimal_comma,
            rows,
        )
    }
}

/// UTF-8 (a byte-order mark dropped), or Latin-1 when not (Windows exports).
fn decode(bytes: &[u8]) -> String {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| b as char).collect(),
    }
}

/// `;` when one of the first 100 lines has one (a European export), else tab when
/// one has a tab, else `,`.
fn separator_of(text: &str) -> char {
    let lines: Vec<&str> = text.lines().take(100).collect();
    for c in [';', '\t'] {
        if lines.iter().any(|line| line.contains(c)) {
            return c;
        }
    }
    ','
}

fn has_decimal_comma(line: &str) -> bool {
    let b = line.as_bytes();
    (1..b.len().saturating_sub(1))
        .any(|i| b[i] == b',' && b[i - 1].is_ascii_digit() && b[i + 1].is_ascii_digit())
}

/// Fields of a CSV line; `"…"` quotes a field (`""` is a quote inside it).
fn split(line: &str, separator: char) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            c if c == separator && !quoted => fields.push(std::mem::take(&mut field)),
            '\r' if !quoted => {}
            c => field.push(c),
        }
    }
    fields.push(field);
    fields
}

fn text_cell(field: &str, decimal_comma: bool) -> Cell {
    let t = field.trim();
    if t.is_empty() {
        return Cell::Empty;
    }
    let number = if decimal_comma {
        t.replace(',', ".")
    } else {
        t.to_string()
    };
    match fast_float2::parse::<f64, _>(&number) {
        Ok(v) if v.is_finite() => Cell::Number(v),
        _ => Cell::Text(t.to_string()),
    }
}

/// The first sheet's rows.
fn xlsx_rows(bytes: &[u8]) -> Result<Vec<Vec<Cell>>, LogError> {
    let mut workbook: Xlsx<_> = open_workbook_from_rs(std::io::Cursor::new(bytes))
        .map_err(|e| LogError(format!("not a readable XLSX workbook: {e}")))?;
    let range = workbook
        .worksheet_range_at(0)
        .ok_or_else(|| LogError("the workbook has no sheet".into()))?
        .map_err(|e| LogError(format!("the first sheet cannot be read: {e}")))?;
    // Rows are counted from the sheet's first row, as a spreadsheet numbers them.
    let first_row = range.start().map_or(0, |(r, _)| r as usize);
    let mut rows = vec![Vec::new(); first_row];
    rows.extend(range.rows().map(|row| {
        row.iter()
            .map(|cell| match cell {
                Data::Int(i) => Cell::Number(*i as f64),
                Data::Float(f) => Cell::Number(*f),
                Data::String(s) | Data::DateTimeIso(s) | Data::DurationIso(s) => {
                    text_cell(s, false)
                }
                Data::DateTime(d) => Cell::Serial(d.as_f64()),
                Data::Bool(_) | Data::Error(_) | Data::Empty => Cell::Empty,
            })
            .collect()
    }));
    Ok(rows)
}

/// A metric column: which metric, which axis, the factor to SI and the unit read.
#[derive(Debug, Clone, Copy)]
struct MetricColumn {
    index: usize,
    metric: LoggedMetric,
    axis: usize,
    to_si: Unit,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Unit {
    Factor(f64, &'static str),
    Decibel,
}

impl Unit {
    fn si(self, v: f64) -> f64 {
        match self {
            Self::Factor(f, _) => v * f,
            Self::Decibel => 1e-6 * 10f64.powf(v / 20.0),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Factor(_, n) => n,
            Self::Decibel => "dB re 1e-6 m/s²",
        }
    }
}

/// What a header says it holds.
#[derive(Debug)]
enum Role {
    Time,
    Duration,
    Metric(LoggedMetric, usize, Unit),
    Ignored,
}

/// The header's unit in brackets, and its words without it.
fn header_words(header: &str) -> (Vec<String>, Option<String>) {
    let lower = header.to_lowercase().replace('²', "2").replace('³', "3");
    let mut unit = None;
    let mut plain = String::new();
    let mut depth = 0;
    let mut inside = String::new();
    for c in lower.chars() {
        match c {
            '[' | '(' => {
                depth += 1;
                inside.clear();
            }
            ']' | ')' if depth > 0 => {
                depth -= 1;
                let u = inside.trim().to_string();
                if looks_like_unit(&u) {
                    unit = Some(u);
                } else {
                    plain.push(' ');
                    plain.push_str(&u);
                    plain.push(' ');
                }
            }
            c if depth > 0 => inside.push(c),
            c => plain.push(c),
        }
    }
    // A unit written as the header's last words (`a_w_x_m_s2`, `Aw X m/s2`).
    // Longest first: `mm/s2` must not be read as its `m/s2`.
    for suffix in [
        "m/s^1.75", "m/s1.75", "m_s1_75", "mm/s^2", "mm/s2", "m/s^2", "m/s2", "m_s2",
    ] {
        if unit.is_none() && plain.trim_end().ends_with(suffix) {
            let cut = plain.trim_end().len() - suffix.len();
            unit = Some(suffix.to_string());
            plain.truncate(cut);
        }
    }
    let words = plain
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect();
    (words, unit)
}

fn looks_like_unit(u: &str) -> bool {
    u.contains('/') || matches!(u, "g" | "db" | "s" | "m_s2" | "ms-2" | "m s-2")
}

fn unit_of(unit: Option<&str>, metric: LoggedMetric) -> Result<Unit, String> {
    let default = if metric == LoggedMetric::Vdv {
        Unit::Factor(1.0, "m/s^1.75")
    } else {
        Unit::Factor(1.0, "m/s²")
    };
    let Some(u) = unit else { return Ok(default) };
    let compact: String = u
        .chars()
        .filter(|c| !c.is_whitespace() && *c != '^')
        .collect();
    Ok(match compact.as_str() {
        "m/s2" | "m_s2" | "ms-2" | "m/s1.75" | "m_s1_75" | "ms-1.75" => default,
        "mm/s2" => Unit::Factor(1e-3, "mm/s²"),
        "g" => Unit::Factor(9.80665, "g"),
        "db" => Unit::Decibel,
        other => {
            return Err(format!(
                "unit {other:?} is not one this reader converts (m/s², mm/s², g, dB)"
            ));
        }
    })
}

fn axis_of(word: &str) -> Option<usize> {
    match word {
        "x" | "ch1" | "channel1" => Some(0),
        "y" | "ch2" | "channel2" => Some(1),
        "z" | "ch3" | "channel3" => Some(2),
        _ => None,
    }
}

const METRIC_WORDS: [(&str, LoggedMetric); 8] = [
    ("mtvv", LoggedMetric::Mtvv),
    ("vdv", LoggedMetric::Vdv),
    ("peak", LoggedMetric::Peak),
    ("pk", LoggedMetric::Peak),
    ("awrms", LoggedMetric::AW),
    ("aeq", LoggedMetric::AW),
    ("rms", LoggedMetric::AW),
    ("aw", LoggedMetric::AW),
];

fn role_of(header: &str) -> Result<Role, String> {
    let (mut words, unit) = header_words(header);
    // `a_w` is two words.
    if let Some(i) = words.windows(2).position(|w| w[0] == "a" && w[1] == "w") {
        words.splice(i..i + 2, ["aw".to_string()]);
    }
    let (mut metric, mut axis) = (None, None);
    for word in &words {
        if let Some(a) = axis_of(word) {
            axis = axis.or(Some(a));
            continue;
        }
        for (name, m) in METRIC_WORDS {
            if let Some(rest) = word.strip_prefix(name) {
                if rest.is_empty() {
                    metric = metric.or(Some(m));
                } else if let Some(a) = axis_of(rest) {
                    metric = metric.or(Some(m));
                    axis = axis.or(Some(a));
                }
                if metric.is_some() {
                    break;
                }
            }
        }
    }
    if let (Some(m), Some(a)) = (metric, axis) {
        return Ok(Role::Metric(m, a, unit_of(unit.as_deref(), m)?));
    }
    let has = |w: &str| words.iter().any(|x| x == w);
    if has("duration") || has("interval") || has("period") {
        Ok(Role::Duration)
    } else if [
        "time",
        "date",
        "datetime",
        "timestamp",
        "elapsed",
        "start",
        "ts",
    ]
    .iter()
    .any(|w| has(w))
        || (has("t") && has("s"))
    {
        Ok(Role::Time)
    } else {
        Ok(Role::Ignored)
    }
}

/// A time cell in seconds, and whether it was a date-time (absolute) rather than
/// seconds or a time of day.
fn time_of(cell: &Cell) -> Result<(f64, Option<NaiveDateTime>), String> {
    match cell {
        Cell::Number(v) => Ok((*v, None)),
        Cell::Serial(days) => {
            let epoch = chrono::NaiveDate::from_ymd_opt(1899, 12, 30)
                .expect("a date")
                .and_hms_opt(0, 0, 0)
                .expect("a time");
            let ms = (days * 86_400_000.0).round() as i64;
            let at = epoch + chrono::Duration::milliseconds(ms);
            // A serial day carries ~10⁻⁶ s of rounding: to the millisecond, as logged.
            Ok((ms as f64 / 1e3, (*days >= 1.0).then_some(at)))
        }
        Cell::Text(t) => {
            for format in [
                "%Y-%m-%d %H:%M:%S%.f",
                "%Y-%m-%dT%H:%M:%S%.f",
                "%d.%m.%Y %H:%M:%S%.f",
                "%d/%m/%Y %H:%M:%S%.f",
                "%Y/%m/%d %H:%M:%S%.f",
            ] {
                if let Ok(at) = NaiveDateTime::parse_from_str(t, format) {
                    let s = at.and_utc().timestamp_millis() as f64 / 1e3;
                    return Ok((s, Some(at)));
                }
            }
            let parts: Vec<&str> = t.split(':').collect();
            if (2..=3).contains(&parts.len()) {
                let mut seconds = 0.0;
                for p in &parts {
                    let v: f64 = p
                        .replace(',', ".")
                        .parse()
                        .map_err(|_| format!("time {t:?} is not hh:mm:ss"))?;
                    seconds = seconds * 60.0 + v;
                }
                return Ok((seconds, None));
            }
            Err(format!(
                "time {t:?} is neither seconds, hh:mm:ss nor a date and time"
            ))
        }
        Cell::Empty => Err("the time is empty".into()),
    }
}

fn read_rows(
    format: &'static str,
    separator: Option<String>,
    decimal_comma: bool,
    rows: Vec<Vec<Cell>>,
) -> Result<MeterLog, LogError> {
    // The header: the first row with a time column and a metric column.
    let mut found = None;
    for (r, row) in rows.iter().enumerate().take(200) {
        let headers: Vec<String> = row
            .iter()
            .map(|c| match c {
                Cell::Text(t) => t.clone(),
                _ => String::new(),
            })
            .collect();
        let mut roles = Vec::new();
        for h in &headers {
            roles.push(
                role_of(h).map_err(|e| LogError(format!("line {}: column {h:?}: {e}", r + 1)))?,
            );
        }
        // A `Date` column beside a `Time` one: the time (a date alone times nothing).
        let times: Vec<usize> = (0..roles.len())
            .filter(|i| matches!(roles[*i], Role::Time))
            .collect();
        let time = times
            .iter()
            .copied()
            .find(|i| headers[*i].to_lowercase().contains("time"))
            .or(times.first().copied());
        if let Some(time) = time
            && roles.iter().any(|r| matches!(r, Role::Metric(..)))
        {
            found = Some((r, headers, roles, time));
            break;
        }
    }
    let Some((header_row, headers, roles, time_column)) = found else {
        return Err(LogError(
            "no header row with a time column and a metric column (e.g. \"Time\" and \"Aw X\"): see the \
             columns this reader accepts in the README's \"Meter logs\""
                .into(),
        ));
    };
    let mut columns = Vec::new();
    let mut metrics = Vec::new();
    let mut duration_column = None;
    let mut seen = std::collections::HashSet::new();
    for (index, (header, role)) in headers.iter().zip(&roles).enumerate() {
        let (role, axis, unit) = match role {
            Role::Time if index == time_column => ("time", None, None),
            Role::Duration if duration_column.is_none() => {
                duration_column = Some(index);
                ("duration", None, Some("s"))
            }
            Role::Metric(metric, axis, unit) if seen.insert((*metric as u8, *axis)) => {
                metrics.push(MetricColumn {
                    index,
                    metric: *metric,
                    axis: *axis,
                    to_si: *unit,
                });
                let name = match metric {
                    LoggedMetric::AW => "a_w",
                    LoggedMetric::Mtvv => "mtvv",
                    LoggedMetric::Vdv => "vdv",
                    LoggedMetric::Peak => "peak",
                };
                (name, Some(["x", "y", "z"][*axis]), Some(unit.name()))
            }
            _ => ("ignored", None, None),
        };
        if header.is_empty() && role == "ignored" {
            continue;
        }
        columns.push(LogColumn {
            header: header.clone(),
            role,
            axis,
            unit,
        });
    }
    let mut rejected = Vec::new();
    let mut rejected_count = 0;
    let mut reject = |line: usize, reason: String| {
        rejected_count += 1;
        if rejected.len() < MAX_REJECTED_LISTED {
            rejected.push(RejectedRow { line, reason });
        }
    };
    let mut read: Vec<(f64, Option<f64>, LoggedInterval)> = Vec::new();
    let mut started_at = None;
    let mut day = 0.0;
    for (r, row) in rows.iter().enumerate().skip(header_row + 1) {
        let line = r + 1;
        if row.iter().all(|c| *c == Cell::Empty) {
            continue;
        }
        if read.len() >= MAX_LOG_ROWS {
            return Err(LogError(format!(
                "line {line}: more than {MAX_LOG_ROWS} rows: split the log"
            )));
        }
        let cell = |i: usize| row.get(i).unwrap_or(&Cell::Empty);
        let (mut t, absolute) = match time_of(cell(time_column)) {
            Ok(t) => t,
            Err(reason) => {
                reject(line, format!("column {:?}: {reason}", headers[time_column]));
                continue;
            }
        };
        if read.is_empty() {
            started_at = absolute.map(|at| at.format("%Y-%m-%dT%H:%M:%S%.3f").to_string());
        }
        // A time of day that wraps past midnight.
        if absolute.is_none()
            && let Some((previous, _, _)) = read.last()
            && t + day < previous - 43_200.0
        {
            day += 86_400.0;
        }
        t += day;
        let duration = match duration_column.map(&cell) {
            None | Some(Cell::Empty) => None,
            Some(Cell::Number(d)) if *d > 0.0 => Some(*d),
            Some(other) => {
                reject(
                    line,
                    format!("the duration {other:?} is not a positive number of seconds"),
                );
                continue;
            }
        };
        let mut interval = LoggedInterval::default();
        let mut bad = None;
        for m in &metrics {
            let v = match cell(m.index) {
                Cell::Empty => continue,
                Cell::Number(v) => m.to_si.si(*v),
                other => {
                    bad = Some(format!(
                        "column {:?}: {other:?} is not a number",
                        headers[m.index]
                    ));
                    break;
                }
            };
            if !(v.is_finite() && v >= 0.0) {
                bad = Some(format!(
                    "column {:?}: {v} is not a value ≥ 0",
                    headers[m.index]
                ));
                break;
            }
            let slot = match m.metric {
                LoggedMetric::AW => &mut interval.a_w_m_s2,
                LoggedMetric::Mtvv => &mut interval.mtvv_m_s2,
                LoggedMetric::Vdv => &mut interval.vdv_m_s1_75,
                LoggedMetric::Peak => &mut interval.peak_m_s2,
            };
            slot[m.axis] = Some(v);
        }
        if let Some(reason) = bad {
            reject(line, reason);
            continue;
        }
        if let Some((previous, _, _)) = read.last()
            && t <= *previous
        {
            reject(
                line,
                format!("its time is not after the row before ({t} s ≤ {previous} s)"),
            );
            continue;
        }
        read.push((t, duration, interval));
    }
    if read.len() < 2 {
        return Err(LogError(format!(
            "{} interval(s) read: a log needs at least two (rejected: {})",
            read.len(),
            rejected.first().map_or("none".to_string(), |r| format!(
                "line {}: {}",
                r.line, r.reason
            ))
        )));
    }
    let origin = read[0].0;
    let mut steps: Vec<f64> = read.windows(2).map(|w| w[1].0 - w[0].0).collect();
    steps.sort_by(f64::total_cmp);
    // The lower median: a log with a gap or two still has its interval.
    let median = steps[(steps.len() - 1) / 2];
    // A meter logs at a fixed interval: a missing row is a gap, not a longer interval.
    let intervals = read
        .iter()
        .map(|(t, duration, interval)| LoggedInterval {
            t_s: t - origin,
            duration_s: duration.unwrap_or(median),
            ..*interval
        })
        .collect::<Vec<_>>();
    Ok(MeterLog {
        format,
        separator,
        decimal_comma,
        header_line: header_row + 1,
        columns,
        started_at,
        accepted_rows: intervals.len(),
        intervals,
        rejected_count,
        rejected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_svantek_like_csv_with_decimal_commas_is_read() {
        let csv = "Instrument;SV 106\r\nStart;24.12.2026 10:00:00\r\n\r\n\
                   Date&Time;RMS (Ch1) [m/s2];RMS (Ch2) [m/s2];RMS (Ch3) [m/s2];VDV (Ch3) [m/s1.75];PEAK (Ch3) [m/s2];Note\r\n\
                   24.12.2026 10:00:00;0,51;0,62;0,40;0,41;1,2;ok\r\n\
                   24.12.2026 10:00:01;0,52;0,61;0,42;0,43;1,3;\r\n\
                   24.12.2026 10:00:02;x;0,61;0,42;0,43;1,3;\r\n\
                   24.12.2026 10:00:03;0,50;0,60;0,41;0,42;1,1;\r\n";
        let log = read_meter_log(csv.as_bytes()).expect("read");
        assert!(log.decimal_comma);
        assert_eq!(log.header_line, 4);
        assert_eq!(log.accepted_rows, 3);
        assert_eq!(log.rejected_count, 1);
        assert_eq!(log.rejected[0].line, 7);
        assert!(
            log.rejected[0].reason.contains("RMS (Ch1)"),
            "{:?}",
            log.rejected
        );
        assert_eq!(log.started_at.as_deref(), Some("2026-12-24T10:00:00.000"));
        let i = &log.intervals;
        assert_eq!((i[0].t_s, i[0].duration_s), (0.0, 1.0));
        assert_eq!(i[2].t_s, 3.0);
        assert_eq!(i[0].a_w_m_s2, [Some(0.51), Some(0.62), Some(0.40)]);
        assert_eq!(i[1].vdv_m_s1_75[2], Some(0.43));
        assert_eq!(i[2].peak_m_s2, [None, None, Some(1.1)]);
        let note = log.columns.iter().find(|c| c.header == "Note").unwrap();
        assert_eq!(note.role, "ignored");
    }

    #[test]
    fn headers_name_metric_axis_and_unit_in_many_ways() {
        for (header, metric, axis) in [
            ("a_w_x_m_s2", LoggedMetric::AW, 0),
            ("Aw Y [m/s²]", LoggedMetric::AW, 1),
            ("awz", LoggedMetric::AW, 2),
            ("MTVV X (m/s2)", LoggedMetric::Mtvv, 0),
            ("vdv_z_m_s1_75", LoggedMetric::Vdv, 2),
            ("Peak Ch2", LoggedMetric::Peak, 1),
        ] {
            match role_of(header).unwrap() {
                Role::Metric(m, a, _) => assert_eq!((m, a), (metric, axis), "{header}"),
                _ => panic!("{header} is not a metric"),
            }
        }
        assert!(matches!(role_of("Time [s]").unwrap(), Role::Time));
        match role_of("Aw X mm/s2").unwrap() {
            Role::Metric(_, 0, unit) => assert_eq!(unit.si(1000.0), 1.0),
            _ => panic!("mm/s2"),
        }
        assert!(matches!(role_of("t_s").unwrap(), Role::Time));
        assert!(matches!(role_of("Duration (s)").unwrap(), Role::Duration));
        assert!(matches!(role_of("Overload").unwrap(), Role::Ignored));
        match role_of("Aw X [dB]").unwrap() {
            Role::Metric(_, _, unit) => assert!((unit.si(120.0) - 1.0).abs() < 1e-12),
            _ => panic!("dB"),
        }
        match role_of("Aw X [g]").unwrap() {
            Role::Metric(_, _, unit) => assert_eq!(unit.si(1.0), 9.80665),
            _ => panic!("g"),
        }
        assert!(
            role_of("Aw X [furlong/fortnight]")
                .unwrap_err()
                .contains("furlong")
        );
    }

    #[test]
    fn times_of_day_seconds_and_durations() {
        let csv = "time,aw_x,duration_s\n23:59:59,0.5,1\n00:00:00,0.6,1\n00:00:01,0.7,\n";
        let log = read_meter_log(csv.as_bytes()).unwrap();
        let t: Vec<f64> = log.intervals.iter().map(|i| i.t_s).collect();
        assert_eq!(t, vec![0.0, 1.0, 2.0]);
        assert!(log.started_at.is_none());
        let csv = "t_s,a_w_z_m_s2\n0,0.5\n0.5,0.6\n1.0,0.7\n";
        let log = read_meter_log(csv.as_bytes()).unwrap();
        assert_eq!(log.intervals[2].duration_s, 0.5);
        // A date column beside the time column: the time is read.
        let csv = "Date,Time,Aw Z\n2026-12-24,10:00:00,0.5\n2026-12-24,10:00:01,0.6\n";
        let log = read_meter_log(csv.as_bytes()).unwrap();
        assert_eq!(log.intervals[1].t_s, 1.0);
        let e = read_meter_log(b"a,b\n1,2\n").unwrap_err();
        assert!(e.0.contains("no header row"), "{e}");
    }
}
