//! Rendering of Vibrolab exposure reports. The input is one [`ReportDocument`]
//! (what `GET /sessions/{id}/report?format=json` answers), with every figure
//! already formatted; the outputs are a PDF (Typst as a library, embedded fonts),
//! a self-contained HTML page, SVG charts and a CSV of the per-axis results. No
//! I/O, no database: the server assembles the document, this crate prints it.

pub mod charts;
pub mod document;
pub mod html;
#[cfg(feature = "pdf")]
pub mod pdf;

pub use document::ReportDocument;

/// What can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A chart could not be drawn.
    #[error("chart: {0}")]
    Chart(String),
    /// Typst could not lay out or export the document.
    #[error("typesetting: {0}")]
    Typeset(String),
}

/// A rendered PDF.
#[derive(Debug, Clone)]
pub struct ReportOutput {
    /// The PDF file.
    pub bytes: Vec<u8>,
    /// Number of pages.
    pub pages: usize,
}

/// Quotes a CSV field when it holds a separator, quote or line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The per-axis results of every stream as CSV (RFC 4180, header row, the
/// printed strings of the report).
pub fn axes_csv(doc: &ReportDocument) -> String {
    let mut out = String::from(
        "stream_id,placement,axis,weighting,k,rms_m_s2,weighted_rms_m_s2,weighted_peak_m_s2,crest_factor,vdv_m_s1_75,mtvv_m_s2,a_hv_m_s2,a8_m_s2,points,status\r\n",
    );
    for s in &doc.streams {
        for a in &s.axes {
            let fields = [
                s.id.to_string(),
                s.placement.clone(),
                a.axis.clone(),
                a.weighting.clone(),
                a.k.text.clone(),
                a.rms.text.clone(),
                a.weighted_rms.text.clone(),
                a.weighted_peak.text.clone(),
                a.crest_factor.text.clone(),
                a.vdv.text.clone(),
                a.mtvv.text.clone(),
                s.a_hv.as_ref().map(|f| f.text.clone()).unwrap_or_default(),
                s.daily.a8.text.clone(),
                s.daily.points.text.clone(),
                serde_json::to_value(s.daily.status)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
            ];
            let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
            out.push_str(&line.join(","));
            out.push_str("\r\n");
        }
    }
    out
}

/// The tasks of a daily report as CSV (RFC 4180, header row, printed strings).
pub fn tasks_csv(doc: &ReportDocument) -> String {
    let mut out = String::from("task,source,a_m_s2,duration_h,a8_m_s2,points\r\n");
    for t in &doc.tasks {
        let fields = [
            &t.name,
            &t.source,
            &t.a.text,
            &t.duration_h.text,
            &t.a8.text,
            &t.points.text,
        ];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        out.push_str(&line.join(","));
        out.push_str("\r\n");
    }
    out
}

/// Whether this build renders PDF (the `pdf` feature).
pub const PDF_AVAILABLE: bool = cfg!(feature = "pdf");

#[cfg(test)]
mod tests;
