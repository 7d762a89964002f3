//! Reports through the API: the JSON report carries the exposure endpoint's numbers,
//! the HTML and the PDF print the same strings (read back with poppler's pdftotext,
//! pages rendered with pdftoppm and kept under the target directory), CSV parses,
//! nothing personal leaks, and non-members get 404.

use std::path::PathBuf;
use std::process::Command;

use reqwest::{Client, Method, StatusCode};
use serde_json::json;

use crate::helpers::TestApp;
use crate::on_both_backends;

/// Personal details given to the subject that must never reach a report.
const PERSONAL: [&str; 3] = ["Jane Quigley", "EC-2024-17", "left-handed smoker"];

struct Fixture {
    admin: String,
    session_id: i64,
    subject_id: i64,
    drill: i64,
    elbow: i64,
}

async fn drill_session(app: &TestApp) -> Fixture {
    let admin = app.admin_token().await;
    let study_id = app
        .create(&admin, "/api/v1/studies", json!({"name": "Drill 2024"}))
        .await;
    let subject_id = app
        .create(
            &admin,
            "/api/v1/subjects",
            json!({"study_id": study_id, "code": "RPT-7", "age_years": 42, "body_mass_kg": 104.0,
                   "notes": format!("{} is a {}", PERSONAL[0], PERSONAL[2]),
                   "consent": {"date": "2024-03-01", "ethics_reference": PERSONAL[1], "scope": "measurement"}}),
        )
        .await;
    let session_id = app
        .create(
            &admin,
            "/api/v1/sessions",
            json!({"subject_id": subject_id, "activity": "drill", "condition": "concrete",
                   "posture": "standing", "notes": format!("operator {}", PERSONAL[0])}),
        )
        .await;
    let sensor_id = app
        .create(
            &admin,
            "/api/v1/sensors",
            json!({"model": "ADXL345", "serial": "rpt-board-1", "range_g": 16,
                   "calibration": {"offset_m_s2": [0.1, -0.2, 0.3], "gain": [1.01, 0.99, 1.0],
                                   "date": "2024-02-28", "method": "six_position"}}),
        )
        .await;
    let mut ids = Vec::new();
    for (placement, sim, sensor) in [
        ("drill", server::scenario::Placement::Drill, Some(sensor_id)),
        ("elbow", server::scenario::Placement::Elbow, None),
    ] {
        let id = app
            .create(
                &admin,
                &format!("/api/v1/sessions/{session_id}/streams"),
                json!({"placement": placement, "sample_rate_hz": 1000, "sensor_id": sensor}),
            )
            .await;
        let block = server::scenario::simulate(
            server::scenario::Scenario::DrillEmpty,
            sim,
            1000.0,
            20.0,
            7,
        )
        .unwrap();
        server::samples::append(&app.db, id, &block, server::scenario::ADXL345_LSB_M_S2)
            .await
            .unwrap();
        ids.push(id);
    }
    Fixture {
        admin,
        session_id,
        subject_id,
        drill: ids[0],
        elbow: ids[1],
    }
}

pub(crate) async fn get_bytes(
    app: &TestApp,
    token: &str,
    path: &str,
) -> (StatusCode, String, String, Vec<u8>) {
    let r = Client::new()
        .get(app.url(path))
        .bearer_auth(token)
        .send()
        .await
        .expect("request");
    let status = r.status();
    let header = |name: &str| {
        r.headers()
            .get(name)
            .and_then(|v| v.to_str().ok())
            .unwrap_or_default()
            .to_string()
    };
    let (content_type, disposition) = (header("content-type"), header("content-disposition"));
    (
        status,
        content_type,
        disposition,
        r.bytes().await.expect("body").to_vec(),
    )
}

pub(crate) fn artefact_dir(name: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    let dir = target.join("report-artefacts").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("artefact dir");
    dir
}

/// Whether poppler's `tool` runs. In CI (`CI=true`) a missing tool fails the test.
fn poppler(tool: &str) -> bool {
    let found = Command::new(tool).arg("-v").output().is_ok();
    if !found {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{tool} (poppler-utils) is missing; scripts/test installs it"
        );
        eprintln!(
            "SKIP: {tool} (poppler-utils) is not installed, the PDF is not read back; scripts/test installs it"
        );
    }
    found
}

/// Keeps `pdf` as `dir/name` and returns its text read back by poppler's pdftotext;
/// None (the reason printed) when poppler is missing outside CI.
pub(crate) fn pdf_text(dir: &std::path::Path, name: &str, pdf: &[u8]) -> Option<String> {
    let file = dir.join(name);
    std::fs::write(&file, pdf).unwrap();
    if !poppler("pdftotext") {
        return None;
    }
    let out = Command::new("pdftotext")
        .arg(&file)
        .arg("-")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "pdftotext failed on {}",
        file.display()
    );
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

async fn session_report_matches_the_exposure_endpoint(app: TestApp) {
    let f = drill_session(&app).await;
    let base = format!("/api/v1/sessions/{}/report", f.session_id);

    let (s, report) = app
        .call(
            Some(&f.admin),
            Method::GET,
            &format!("{base}?format=json&exposure_hours=2"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{report}");
    assert_eq!(report["report"], "session");
    assert_eq!(report["subject"]["code"], "RPT-7");
    assert_eq!(report["model"]["note"], "no model run");
    assert_eq!(report["model"]["available"], false);
    let streams = report["streams"].as_array().unwrap();
    assert_eq!(streams.len(), 2);
    for section in streams {
        let id = section["id"].as_i64().unwrap();
        let (s, exposure) = app
            .call(
                Some(&f.admin),
                Method::GET,
                &format!("/api/v1/streams/{id}/exposure?kind=hand-arm&exposure_hours=2"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(
            section["daily"]["a8"]["value"], exposure["daily"]["a8_m_s2"],
            "stream {id}"
        );
        assert_eq!(section["a_hv"]["value"], exposure["a_hv_m_s2"]);
        assert_eq!(
            section["daily"]["points"]["value"],
            exposure["daily"]["points"]
        );
        assert_eq!(section["daily"]["status"], exposure["daily"]["status"]);
        assert_eq!(
            section["daily"]["time_to_action_value"]["value"],
            exposure["daily"]["time_to_action_value_h"]
        );
        for (row, axis) in section["axes"]
            .as_array()
            .unwrap()
            .iter()
            .zip(["x", "y", "z"])
        {
            assert_eq!(row["axis"], axis);
            for (printed, served) in [
                ("weighted_rms", "weighted_rms_m_s2"),
                ("rms", "rms_m_s2"),
                ("weighted_peak", "weighted_peak_m_s2"),
                ("vdv", "vdv_m_s1_75"),
                ("mtvv", "mtvv_m_s2"),
            ] {
                assert_eq!(
                    row[printed]["value"], exposure["axes"][axis][served],
                    "{axis} {printed}"
                );
            }
        }
        assert_eq!(
            section["method"]["sample_rate"]["value"],
            exposure["sample_rate_hz"]
        );
        assert!(
            !section["charts"]["time_history"]["t_s"]
                .as_array()
                .unwrap()
                .is_empty()
        );
        assert!(
            section["charts"]["time_history"]["t_s"]
                .as_array()
                .unwrap()
                .len()
                <= 2000
        );
        assert!(
            !section["charts"]["running_rms"]["x_m_s2"]
                .as_array()
                .unwrap()
                .is_empty()
        );
        assert!(
            !section["charts"]["spectrum"]["frequency_hz"]
                .as_array()
                .unwrap()
                .is_empty()
        );
        assert!(
            !section["charts"]["bands"]["centre_hz"]
                .as_array()
                .unwrap()
                .is_empty()
        );
    }
    let drill = streams.iter().find(|s| s["id"] == f.drill).unwrap();
    assert_eq!(drill["sensor"]["model"], "ADXL345");
    assert_eq!(drill["sensor"]["calibrated"], true);
    assert!(
        drill["sensor"]["calibration"]
            .as_str()
            .unwrap()
            .contains("2024-02-28")
    );
    let elbow = streams.iter().find(|s| s["id"] == f.elbow).unwrap();
    assert!(elbow["sensor"].is_null(), "the elbow stream has no sensor");
    // The headline is the stream with the highest A(8).
    let highest = streams
        .iter()
        .map(|s| s["daily"]["a8"]["value"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(report["summary"]["a8"]["value"].as_f64().unwrap(), highest);
    let a8_text = report["summary"]["a8"]["text"]
        .as_str()
        .unwrap()
        .to_string();
    let headline = format!("A(8) = {a8_text} m/s²");
    let printed = format!(
        "{:.prec$}",
        highest,
        prec = a8_text.split('.').nth(1).map_or(0, str::len)
    );
    assert_eq!(a8_text, printed, "the printed A(8) is the value rounded");
    let report_text = report.to_string();
    for personal in PERSONAL {
        assert!(
            !report_text.contains(personal),
            "the JSON report leaks {personal}"
        );
    }

    // HTML: the same strings, self-contained.
    let (s, ct, disposition, html) = get_bytes(
        &app,
        &f.admin,
        &format!("{base}?format=html&exposure_hours=2"),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert!(ct.starts_with("text/html"), "{ct}");
    assert!(disposition.contains(".html"), "{disposition}");
    let html = String::from_utf8(html).unwrap();
    assert!(html.contains(&headline), "the HTML prints {headline}");
    for section in streams {
        for row in section["axes"].as_array().unwrap() {
            let cell = format!(
                "<td class=n>{}</td>",
                row["weighted_rms"]["text"].as_str().unwrap()
            );
            assert!(html.contains(&cell), "the HTML prints {cell}");
        }
    }
    assert!(
        !html.contains("<script") && !html.contains(" src="),
        "no external request"
    );
    for personal in PERSONAL {
        assert!(!html.contains(personal), "the HTML leaks {personal}");
    }

    // CSV: a header row and one row per axis and stream.
    let (s, ct, disposition, csv) = get_bytes(
        &app,
        &f.admin,
        &format!("{base}?format=csv&exposure_hours=2"),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert!(ct.starts_with("text/csv"), "{ct}");
    assert!(
        disposition.starts_with("attachment; filename=\"vibrolab-session-"),
        "{disposition}"
    );
    let csv = String::from_utf8(csv).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][..3], ["stream_id", "placement", "axis"]);
    assert_eq!(rows.len(), 1 + 6);
    let a8_col = rows[0].iter().position(|h| *h == "a8_m_s2").unwrap();
    assert!(rows.iter().skip(1).any(|r| r[a8_col] == a8_text));
    assert!(rows.iter().all(|r| r.len() == rows[0].len()));

    // PDF: starts with %PDF, pages render, its text carries the same A(8) and code.
    if !cfg!(feature = "pdf") {
        let (s, _, _, _) = get_bytes(&app, &f.admin, &format!("{base}?format=pdf")).await;
        assert_eq!(s, StatusCode::NOT_IMPLEMENTED);
        eprintln!("SKIP: the server was built without the `pdf` feature, the PDF is not rendered");
        return;
    }
    let started = std::time::Instant::now();
    let (s, ct, disposition, pdf) = get_bytes(
        &app,
        &f.admin,
        &format!("{base}?format=pdf&exposure_hours=2"),
    )
    .await;
    let elapsed = started.elapsed();
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&pdf));
    assert_eq!(ct, "application/pdf");
    assert_eq!(
        disposition,
        format!(
            "attachment; filename=\"vibrolab-session-{}-RPT-7-report.pdf\"",
            f.session_id
        )
    );
    assert!(pdf.starts_with(b"%PDF-"));
    eprintln!(
        "session report PDF: {} bytes in {elapsed:?} (request, analyses stored)",
        pdf.len()
    );
    let dir = artefact_dir(&format!("session-{}", app.backend_name()));
    let Some(text) = pdf_text(&dir, "report.pdf", &pdf) else {
        return;
    };
    let file = dir.join("report.pdf");
    assert!(
        text.contains(&headline),
        "the PDF prints {headline}:\n{text}"
    );
    assert!(text.contains("RPT-7"));
    assert!(text.contains("no model run"));
    // The per-axis table says which values are weighted, and the Method table keeps its
    // labels apart from their values.
    let words = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        words.contains("Weighted peak") && words.contains("Unweighted r.m.s."),
        "{words}"
    );
    assert!(
        !words.contains("(x, y, z)Wh"),
        "the Method table runs label into value:\n{words}"
    );
    assert!(
        text.contains(&report["input_hash"].as_str().unwrap()[..16]),
        "footer carries the input hash"
    );
    for personal in PERSONAL {
        assert!(!text.contains(personal), "the PDF leaks {personal}");
    }
    if !poppler("pdftoppm") {
        return;
    }
    let status = Command::new("pdftoppm")
        .args(["-png", "-r", "70"])
        .arg(&file)
        .arg(dir.join("page"))
        .status()
        .unwrap();
    assert!(status.success());
    let pages = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().ends_with(".png"))
        .filter(|e| e.metadata().map(|m| m.len() > 1000).unwrap_or(false))
        .count();
    assert!(
        pages >= 3,
        "title page and one section per stream, got {pages} pages"
    );
}
on_both_backends!(session_report_matches_the_exposure_endpoint);

async fn daily_report_of_a_subject(app: TestApp) {
    let f = drill_session(&app).await;
    let body = json!({"subject_id": f.subject_id, "kind": "hand-arm", "tasks": [
        {"name": "grinding", "a_hv_m_s2": 4.0, "duration_h": 2.0},
        {"name": "drilling", "stream_id": f.drill, "duration_h": 1.0},
    ]});
    let mut day_body = body.clone();
    day_body.as_object_mut().unwrap().remove("subject_id");
    let (s, day) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/exposure/daily",
            Some(day_body),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{day}");
    let (s, report) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/exposure/daily/report?format=json",
            Some(body.clone()),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{report}");
    assert_eq!(report["report"], "daily");
    assert_eq!(report["summary"]["a8"]["value"], day["a8_m_s2"]);
    assert_eq!(report["summary"]["points"]["value"], day["points"]);
    assert_eq!(report["summary"]["status"], day["status"]);
    assert_eq!(
        report["tasks"][0]["a8"]["value"],
        day["partials"][0]["a8_m_s2"]
    );
    assert_eq!(report["tasks"][0]["source"], "declared");
    // 4 m/s² for 2 h: A(8) = 4·√(2/8) = 2 m/s² (ISO 5349-1 Annex A).
    assert_eq!(report["tasks"][0]["a8"]["text"], "2.00");
    assert!(
        report["tasks"][1]["source"]
            .as_str()
            .unwrap()
            .starts_with(&format!("stream {}", f.drill))
    );

    // A whole-body day given per axis: the report prints the day the API computes
    // (each axis over the tasks, then the highest: 0.539 m/s² on z) and says so.
    let wb = json!({"subject_id": f.subject_id, "kind": "whole-body", "tasks": [
        {"name": "road", "a_w_m_s2": {"x": 0.5, "y": 0.2, "z": 0.3}, "duration_h": 4},
        {"name": "track", "a_w_m_s2": {"x": 0.2, "y": 0.2, "z": 0.7}, "duration_h": 4}]});
    let (s, wb_report) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/exposure/daily/report?format=json",
            Some(wb),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{wb_report}");
    assert_eq!(wb_report["summary"]["a8"]["text"], "0.539", "{wb_report}");
    let basis = wb_report["summary"]["basis"].as_str().unwrap();
    assert!(
        basis.contains("highest axis") && basis.contains("Annex B.1"),
        "{basis}"
    );
    // The road's highest axis is x: 1.4 · 0.5 · √(4/8) = 0.495 m/s².
    assert_eq!(wb_report["tasks"][0]["a8"]["text"], "0.495", "{wb_report}");

    // A task with both a value and a stream names the task; nothing is rendered.
    let (s, problem) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/exposure/daily/report?format=json",
            Some(json!({"subject_id": f.subject_id, "kind": "hand-arm",
                        "tasks": [{"name": "both", "a_hv_m_s2": 1.0, "stream_id": f.drill, "duration_h": 1.0}]})),
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(problem["field"], "tasks[0]");

    let r = Client::new()
        .post(app.url("/api/v1/exposure/daily/report?format=pdf"))
        .bearer_auth(&f.admin)
        .json(&body)
        .send()
        .await
        .unwrap();
    if !cfg!(feature = "pdf") {
        assert_eq!(r.status(), StatusCode::NOT_IMPLEMENTED);
        eprintln!("SKIP: the server was built without the `pdf` feature, the PDF is not rendered");
        return;
    }
    assert_eq!(r.status(), StatusCode::OK);
    let pdf = r.bytes().await.unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    let dir = artefact_dir(&format!("daily-{}", app.backend_name()));
    if let Some(text) = pdf_text(&dir, "daily.pdf", &pdf) {
        let a8 = report["summary"]["a8"]["text"].as_str().unwrap();
        assert!(text.contains(&format!("A(8) = {a8} m/s²")), "{text}");
        assert!(text.contains("grinding"));
    }
}
on_both_backends!(daily_report_of_a_subject);

async fn reports_follow_study_access(app: TestApp) {
    let f = drill_session(&app).await;
    let (_, outsider) = app
        .user_with_token(&f.admin, "outsider", "researcher")
        .await;
    let (s, problem) = app
        .call(
            Some(&outsider),
            Method::GET,
            &format!("/api/v1/sessions/{}/report?format=json", f.session_id),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NOT_FOUND, "{problem}");
    let (s, _) = app
        .call(
            Some(&outsider),
            Method::POST,
            "/api/v1/exposure/daily/report?format=json",
            Some(json!({"subject_id": f.subject_id, "kind": "hand-arm",
                        "tasks": [{"name": "t", "a_hv_m_s2": 1.0, "duration_h": 1.0}]})),
        )
        .await;
    assert_eq!(s, StatusCode::NOT_FOUND);
    let (s, problem) = app
        .call(
            Some(&f.admin),
            Method::GET,
            &format!("/api/v1/sessions/{}/report?format=docx", f.session_id),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    let (s, problem) = app
        .call(
            Some(&f.admin),
            Method::GET,
            &format!("/api/v1/sessions/{}/report?exposure_hours=30", f.session_id),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["field"], "exposure_hours");
}
on_both_backends!(reports_follow_study_access);

/// A model comparison is stored with its session: asked again it is served, not
/// recomputed, and the session's report prints each natural frequency beside the
/// nearest measured peak, the same figures in JSON, HTML and PDF.
async fn session_report_shows_the_latest_model_comparison(app: TestApp) {
    let f = drill_session(&app).await;
    // A look at a comparison changes no report; saving it is deliberate.
    let look = json!({"model": {"template": "sdof", "parameters": {}}, "stream_id": f.elbow,
                      "input_stream_id": f.drill, "axis": "x", "segment_len": 1024});
    let (s, _) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/models/compare",
            Some(look),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    let (_, report) = app
        .call(
            Some(&f.admin),
            Method::GET,
            &format!("/api/v1/sessions/{}/report?format=json", f.session_id),
            None,
        )
        .await;
    assert_eq!(
        report["model"]["available"], false,
        "a look is not reported: {}",
        report["model"]
    );
    let compare = json!({"model": {"template": "sdof", "parameters": {}}, "stream_id": f.elbow,
                         "input_stream_id": f.drill, "axis": "x", "segment_len": 1024,
                         "save_to_report": true});
    let (s, cmp) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/models/compare",
            Some(compare.clone()),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{cmp}");
    let computed = crate::analyses::metric(&app, "vibrolab_analyses_computed_total").await;
    let (s, again) = app
        .call(
            Some(&f.admin),
            Method::POST,
            "/api/v1/models/compare",
            Some(compare),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(again, cmp, "the stored comparison is served");
    assert_eq!(
        crate::analyses::metric(&app, "vibrolab_analyses_computed_total").await,
        computed,
        "asked again, the comparison is not recomputed"
    );

    let base = format!("/api/v1/sessions/{}/report", f.session_id);
    let (s, report) = app
        .call(
            Some(&f.admin),
            Method::GET,
            &format!("{base}?format=json"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{report}");
    let model = &report["model"];
    assert_eq!(model["available"], true, "{model}");
    let note = model["note"].as_str().unwrap();
    assert!(
        note.contains("template sdof") && note.contains("x axis of the elbow stream"),
        "{note}"
    );
    let modes = cmp["modes"].as_array().unwrap();
    let rows = model["rows"].as_array().unwrap();
    assert_eq!(rows.len(), modes.len());
    for (row, mode) in rows.iter().zip(modes) {
        assert_eq!(row["model"]["value"], mode["frequency_hz"], "{row}");
        assert_eq!(row["measured"]["value"], mode["nearest_peak_hz"], "{row}");
        assert_eq!(row["model"]["unit"], "Hz");
    }
    let first = &rows[0];
    let printed = |figure: &serde_json::Value| {
        format!(
            "{} {}",
            figure["text"].as_str().unwrap(),
            figure["unit"].as_str().unwrap()
        )
    };
    let (model_hz, measured_hz) = (printed(&first["model"]), printed(&first["measured"]));

    let (s, _, _, html) = get_bytes(&app, &f.admin, &format!("{base}?format=html")).await;
    assert_eq!(s, StatusCode::OK);
    let html = String::from_utf8(html).unwrap();
    assert!(!html.contains("no model run"));
    assert!(
        html.contains(&model_hz) && html.contains(&measured_hz),
        "HTML prints {model_hz} and {measured_hz}"
    );

    let (s, _, _, pdf) = get_bytes(&app, &f.admin, &format!("{base}?format=pdf")).await;
    assert_eq!(s, StatusCode::OK);
    let dir = artefact_dir(&format!("model-{}", app.backend_name()));
    let Some(text) = pdf_text(&dir, "report.pdf", &pdf) else {
        return;
    };
    assert!(!text.contains("no model run"));
    assert!(text.contains("natural frequency 1"), "{text}");
    assert!(
        text.contains(first["model"]["text"].as_str().unwrap())
            && text.contains(first["measured"]["text"].as_str().unwrap()),
        "the PDF prints {model_hz} and {measured_hz}"
    );
}
on_both_backends!(session_report_shows_the_latest_model_comparison);
