//! A self-contained HTML page: inline CSS, inline SVG charts, no script and no
//! external request, printing the same strings as the PDF.

use std::fmt::Write;

use crate::ReportError;
use crate::charts;
use crate::document::{Figure, Notice, ReportDocument, Status};

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn fig(f: &Figure) -> String {
    escape(&f.with_unit())
}

fn light(status: Status) -> String {
    format!(
        "<span class=\"light\" style=\"background:{}\"></span>",
        status.colour()
    )
}

fn notices(out: &mut String, list: &[Notice]) {
    out.push_str("<ul class=\"warnings\">");
    for w in list {
        let _ = write!(
            out,
            "<li><b>{}</b> — {}</li>",
            escape(&w.code),
            escape(&w.message)
        );
    }
    out.push_str("</ul>");
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:60rem;margin:1.5rem auto;padding:0 1rem;color:#222;line-height:1.4}\
header.title{background:#1a3a5c;color:#fff;padding:.8rem 1rem;border-radius:3px}header.title h1{margin:0;font-size:1.6rem}\
h2{color:#1a3a5c;border-bottom:2px solid #1a3a5c;padding-bottom:.15rem;margin-top:2rem}h3{color:#1a3a5c}\
table{border-collapse:collapse;margin:.5rem 0}td,th{border:1px solid #bbb;padding:.2rem .5rem}th{background:#f1f4f8;text-align:left}\
td.n{text-align:right;font-variant-numeric:tabular-nums}table.info td{border:none;padding:.1rem .8rem .1rem 0}table.info td:first-child{color:#555}\
.headline{border:3px solid;border-radius:4px;padding:.7rem 1rem;display:flex;gap:1rem;align-items:center;margin:1rem 0}\
.headline .big{font-size:1.4rem;font-weight:bold}.light{display:inline-block;width:.8em;height:.8em;border-radius:50%;vertical-align:-.05em;margin-right:.3em}\
.headline .light{width:2.6rem;height:2.6rem}figure{margin:.5rem 0}figure svg{width:100%;height:auto}footer{margin-top:2rem;font-size:.8rem;color:#555;border-top:1px solid #bbb;padding-top:.4rem;word-break:break-all}";

/// Renders the report as one HTML page.
///
/// # Errors
/// [`ReportError::Chart`] if a chart cannot be drawn.
pub fn render(doc: &ReportDocument) -> Result<String, ReportError> {
    let mut o = String::with_capacity(64 * 1024);
    let _ = write!(
        o,
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title} · subject {code}</title>\
         <style>{STYLE}</style></head><body><header class=\"title\"><h1>{title}</h1>\
         <div>Vibration exposure assessment to Directive 2002/44/EC · ISO 5349-1 (hand-arm) · ISO 2631-1 (whole-body) · {kind}</div></header>",
        title = escape(&doc.title),
        code = escape(&doc.subject.code),
        kind = escape(&doc.exposure_kind),
    );
    o.push_str("<table class=\"info\">");
    let mut row = |k: &str, v: String| {
        let _ = write!(o, "<tr><td>{}</td><td>{}</td></tr>", escape(k), v);
    };
    row("Subject code", escape(&doc.subject.code));
    row("Study", escape(&doc.subject.study));
    if let Some(s) = &doc.session {
        row("Session", s.id.to_string());
        row(
            "Activity / condition",
            format!("{} / {}", escape(&s.activity), escape(&s.condition)),
        );
        row("Posture", escape(&s.posture));
        row("Location", escape(&s.location));
        row(
            "Measured",
            escape(s.started_at.as_deref().unwrap_or("not recorded")),
        );
        row(
            "Equipment",
            if s.equipment.is_empty() {
                "none registered".into()
            } else {
                s.equipment
                    .iter()
                    .map(|e| escape(e))
                    .collect::<Vec<_>>()
                    .join("<br>")
            },
        );
    }
    o.push_str("</table>");

    let s = &doc.summary;
    let _ = write!(
        o,
        "<div class=\"headline\" style=\"border-color:{c}\">{light}<div><div class=\"big\">A(8) = {a8} {unit} &nbsp; {points} exposure points</div>\
         <div style=\"font-weight:bold\">{label}</div>{uncertainty}<div>{basis}</div></div></div>",
        c = s.status.colour(),
        light = light(s.status),
        a8 = escape(&s.a8.text),
        unit = escape(&s.a8.unit),
        points = escape(&s.points.text),
        label = escape(&s.status_label),
        uncertainty = s.a8_uncertainty.as_ref().map_or(String::new(), |u| format!(
            "<div class=\"uncertainty\">{}</div>",
            escape(u)
        )),
        basis = escape(&s.basis),
    );
    o.push_str(
        "<table><tr><th>Quantity</th><th>Result</th><th>Action value</th><th>Limit value</th></tr>",
    );
    let _ = write!(
        o,
        "<tr><td>Daily exposure A(8)</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td></tr>\
         <tr><td>Exposure points</td><td class=n>{}</td><td class=n>100</td><td class=n>{}</td></tr>\
         <tr><td>Daily exposure duration</td><td class=n>{}</td><td></td><td></td></tr>",
        fig(&s.a8),
        fig(&doc.limits.action_value),
        fig(&doc.limits.limit_value),
        escape(&s.points.text),
        escape(&doc.limits.limit_points.text),
        fig(&s.exposure_h),
    );
    if let Some(a) = &s.a_hv {
        let _ = write!(
            o,
            "<tr><td>Vibration total value a<sub>hv</sub></td><td class=n>{}</td><td></td><td></td></tr>",
            fig(a)
        );
    }
    if let Some(v) = &s.vdv {
        let _ = write!(
            o,
            "<tr><td>Daily VDV</td><td class=n>{}</td><td></td><td></td></tr>",
            fig(v)
        );
    }
    let _ = write!(
        o,
        "<tr><td>Time to reach</td><td></td><td class=n>{}</td><td class=n>{}</td></tr></table><p><small>{}</small></p>",
        fig(&s.time_to_action_value),
        fig(&s.time_to_limit_value),
        escape(&doc.limits.source),
    );

    if !doc.tasks.is_empty() {
        o.push_str("<h2>Tasks of the day</h2><table><tr><th>Task</th><th>Source</th><th>Magnitude (m/s²)</th><th>Duration (h)</th><th>A<sub>i</sub>(8) (m/s²)</th><th>Points</th></tr>");
        for t in &doc.tasks {
            let _ = write!(
                o,
                "<tr><td>{}</td><td>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td></tr>",
                escape(&t.name),
                escape(&t.source),
                escape(&t.a.text),
                escape(&t.duration_h.text),
                escape(&t.a8.text),
                escape(&t.points.text)
            );
        }
        o.push_str("</table>");
    }
    if !doc.warnings.is_empty() {
        o.push_str("<h2>Warnings</h2>");
        notices(&mut o, &doc.warnings);
    }

    for section in &doc.streams {
        let _ = write!(
            o,
            "<h2>Stream {}: {}</h2><h3>Sensor</h3>",
            section.id,
            escape(&section.placement)
        );
        match &section.sensor {
            None => {
                o.push_str("<p>No sensor registered for this stream; no calibration on record.</p>")
            }
            Some(sensor) => {
                let _ = write!(
                    o,
                    "<table class=\"info\"><tr><td>Model</td><td>{}</td></tr><tr><td>Serial</td><td>{}</td></tr>\
                     <tr><td>Range</td><td>± {}</td></tr><tr><td>Calibration</td><td>{}{}</td></tr></table>",
                    escape(&sensor.model),
                    escape(&sensor.serial),
                    fig(&sensor.range),
                    light(if sensor.calibrated {
                        Status::BelowActionValue
                    } else {
                        Status::AboveActionValue
                    }),
                    escape(&sensor.calibration)
                );
            }
        }
        let m = &section.method;
        let _ = write!(
            o,
            "<h3>Method</h3><table class=\"info\"><tr><td>Weighting (x, y, z)</td><td>{}</td></tr><tr><td>Filter</td><td>{}</td></tr>\
             <tr><td>Running r.m.s.</td><td>{}</td></tr><tr><td>Sample rate</td><td>{}</td></tr>\
             <tr><td>Duration</td><td>{} ({} samples)</td></tr><tr><td>Software</td><td>Vibrolab {}</td></tr></table>",
            escape(&m.weighting),
            escape(&m.weighting_filter),
            escape(&m.running_rms),
            fig(&m.sample_rate),
            fig(&m.duration),
            escape(&m.samples.text),
            escape(&m.software_version)
        );
        o.push_str("<h3>Per-axis results</h3><table><tr><th>Axis</th><th>Weighting</th><th>k</th><th>Unweighted r.m.s. (m/s²)</th><th>a<sub>w</sub> (m/s²)</th>\
                    <th>Weighted peak (m/s²)</th><th>Crest factor</th><th>VDV (m/s<sup>1.75</sup>)</th><th>MTVV (m/s²)</th></tr>");
        for a in &section.axes {
            let _ = write!(
                o,
                "<tr><td>{}</td><td>{}</td>",
                escape(&a.axis),
                escape(&a.weighting)
            );
            for f in [
                &a.k,
                &a.rms,
                &a.weighted_rms,
                &a.weighted_peak,
                &a.crest_factor,
                &a.vdv,
                &a.mtvv,
            ] {
                let _ = write!(o, "<td class=n>{}</td>", escape(&f.text));
            }
            o.push_str("</tr>");
        }
        let d = &section.daily;
        let _ = write!(
            o,
            "</table><table><tr><th>This record as a day</th><th>a<sub>hv</sub> (m/s²)</th><th>A(8) (m/s²)</th><th>Points</th><th>Time to EAV / ELV</th><th>Status</th></tr>\
             <tr><td>{} of exposure</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{} / {} {}</td><td>{}{}</td></tr></table>",
            fig(&d.exposure_h),
            section
                .a_hv
                .as_ref()
                .map_or("-".into(), |a| escape(&a.text)),
            escape(&d.a8.text),
            escape(&d.points.text),
            escape(&d.time_to_action_value.text),
            escape(&d.time_to_limit_value.text),
            escape(&d.time_to_action_value.unit),
            light(d.status),
            escape(d.status.label()),
        );
        if let Some(v) = &d.vdv {
            let _ = write!(o, "<p>Daily VDV: {}</p>", fig(v));
        }
        if let Some(u) = &d.a8_uncertainty {
            let _ = write!(o, "<p class=\"uncertainty\">{}</p>", escape(u));
        }
        let c = charts::stream_charts(section, "sans-serif")?;
        if let Some(g) = &section.guidance {
            let _ = write!(
                o,
                "<h3>ISO 2631-1 health guidance and comfort</h3><p><em>{}</em></p>\
                 <table><tr><th>ISO 2631-1</th><th>This record as a day</th></tr>\
                 <tr><td>Health guidance caution zone (Annex B), r.m.s.</td><td>{}</td></tr>\
                 <tr><td>Health guidance caution zone (Annex B), VDV</td><td>{}</td></tr>\
                 <tr><td>Comfort (Annex C), total value a<sub>v</sub></td><td>{}</td></tr></table>",
                escape(&g.applicability),
                escape(&g.health_rms),
                escape(&g.health_vdv),
                escape(&g.comfort),
            );
            if let Some(svg) = &c.caution_zone {
                let _ = write!(o, "<figure>{svg}</figure>");
            }
        }
        if let Some(m) = &section.motion_sickness {
            let _ = write!(
                o,
                "<h3>Motion sickness (ISO 2631-1 clause 9)</h3><p>{}</p>",
                escape(m)
            );
        }
        if let Some(shocks) = &section.shocks {
            let _ = write!(o, "<h3>Shock events</h3><p>{}</p>", escape(&shocks.summary));
            if !shocks.events.is_empty() {
                o.push_str(
                    "<table><tr><th>Start</th><th>Duration</th><th>Weighted peak</th>\
                     <th>VDV contribution</th><th>Share of VDV⁴</th></tr>",
                );
                for e in &shocks.events {
                    let _ = write!(
                        o,
                        "<tr><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td></tr>",
                        fig(&e.start),
                        fig(&e.duration),
                        fig(&e.peak),
                        fig(&e.vdv),
                        fig(&e.share),
                    );
                }
                o.push_str("</table>");
            }
            if let Some(svg) = &c.shocks {
                let _ = write!(o, "<figure>{svg}</figure>");
            }
        }
        if !section.warnings.is_empty() {
            o.push_str("<h3>Warnings for this stream</h3>");
            notices(&mut o, &section.warnings);
        }
        o.push_str("<h3>Charts</h3>");
        for svg in [c.time_history, c.running_rms, c.spectrum, c.bands] {
            let _ = write!(o, "<figure>{svg}</figure>");
        }
    }

    for a in &doc.agreements {
        let _ = write!(
            o,
            "<h2>Sensor agreement: {} against {}</h2><p>{}</p>\
             <table><tr><th>Axis</th><th>Lag</th><th>a<sub>w</sub> ratio</th><th>Bias (m/s²)</th>\
             <th>Limits of agreement (m/s²)</th><th>Gain</th><th>Offset (m/s²)</th></tr>",
            escape(&a.test),
            escape(&a.reference),
            escape(&a.summary)
        );
        for r in &a.rows {
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td><td class=n>{}</td>\
                 <td class=n>{}</td><td class=n>{}</td></tr>",
                escape(&r.axis),
                fig(&r.lag),
                escape(&r.a_w_ratio.text),
                escape(&r.bias.text),
                escape(&r.limits.text),
                escape(&r.gain.text),
                escape(&r.offset.text)
            );
        }
        o.push_str("</table>");
        let (bland_altman, bands) = charts::agreement_charts(a, "sans-serif")?;
        let _ = write!(o, "<figure>{bland_altman}</figure><figure>{bands}</figure>");
    }

    o.push_str("<h2>Model and measurement</h2>");
    if doc.model.available {
        let _ = write!(o, "<p>{}.</p>", escape(&doc.model.note));
        o.push_str("<table><tr><th>Quantity</th><th>Model</th><th>Measured</th></tr>");
        for m in &doc.model.rows {
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=n>{}</td><td class=n>{}</td></tr>",
                escape(&m.quantity),
                fig(&m.model),
                fig(&m.measured)
            );
        }
        o.push_str("</table>");
    } else {
        let _ = write!(o, "<p>{}.</p>", escape(&doc.model.note));
    }
    let _ = write!(
        o,
        "<footer>Vibrolab {} · generated {} · input SHA-256 {}</footer></body></html>",
        escape(&doc.software_version),
        escape(&doc.generated_at),
        escape(&doc.input_hash)
    );
    Ok(o)
}
