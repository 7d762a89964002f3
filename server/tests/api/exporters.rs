//! Captures written by the real desktop tools (issue 13), committed as the tools
//! wrote them (`server/tests/fixtures/exporters/make_captures.py`): pandas
//! `to_csv()`, numpy `savetxt("%.9g")` with values on zero (`1.73191211e-16`), a
//! Romanian-locale Excel CSV (`;`, decimal comma, CRLF, `1,56E-05`). Each through
//! `vibrolab analyze --json` and upload + `GET /exposure` on both backends: no row
//! lost (only the header rejected, counted by reason), the rate and duration
//! exact, a_w of the ISO 8041-1 Table 1 hand-arm reference signal (ω = 500 rad/s,
//! Wh factor 0.202, committed in `analysis/tests/fixtures/weighting_tables.json`)
//! within 2 %, MTVV (1 %) and VDV (2 %) of the steady sines, and the CLI
//! and the stored analysis agreeing; the stored values, downloaded, are bit for bit
//! what the parser read.

use reqwest::{Method, StatusCode};
use serde_json::Value;

use crate::helpers::{TestApp, analyze_json, assert_within};
use crate::on_both_backends;

/// ISO 8041-1:2017 Table 1, hand-arm: the Wh factor at ω = 500 rad/s.
const WH_AT_500_RAD_S: f64 = 0.202;

struct Export {
    file: &'static str,
    rate_hz: f64,
    rows: usize,
    decimal_separator: &'static str,
    field_separator: &'static str,
}

const EXPORTS: [Export; 3] = [
    Export {
        file: "pandas_to_csv.csv",
        rate_hz: 1000.0,
        rows: 10_000,
        decimal_separator: "point",
        field_separator: "comma",
    },
    Export {
        file: "numpy_savetxt_g9.csv",
        rate_hz: 3200.0,
        rows: 19_200,
        decimal_separator: "point",
        field_separator: "comma",
    },
    Export {
        file: "excel_ro_semicolon_comma.csv",
        rate_hz: 1000.0,
        rows: 10_000,
        decimal_separator: "comma",
        field_separator: "semicolon",
    },
];

fn path_of(file: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/exporters")
        .join(file)
}

/// The counts every reader of the capture must report: every row a sample.
fn check_counts(export: &Export, capture: &Value, via: &str) {
    let name = format!("{} via {via}", export.file);
    assert_eq!(capture["accepted"], export.rows, "{name}: {capture}");
    assert_eq!(capture["rejected_count"], 1, "{name}: only the header");
    assert_eq!(
        capture["rejected_by_reason"],
        serde_json::json!({"csv_header": 1}),
        "{name}"
    );
}

fn check_exposure(export: &Export, doc: &Value, via: &str) {
    let name = format!("{} via {via}", export.file);
    assert_within(
        &format!("{name}: rate"),
        doc["sample_rate_hz"].as_f64().unwrap(),
        export.rate_hz,
        1e-9,
    );
    assert_within(
        &format!("{name}: duration"),
        doc["duration_s"].as_f64().unwrap(),
        export.rows as f64 / export.rate_hz,
        1e-9,
    );
    assert_eq!(doc["segments"].as_array().unwrap().len(), 1, "{name}");
    // x: 2 m/s² r.m.s., z: 1 m/s² r.m.s. (beside gravity), both at ω = 500 rad/s.
    for (axis, rms) in [("x", 2.0), ("z", 1.0)] {
        let a = &doc["axes"][axis];
        let a_w = a["weighted_rms_m_s2"].as_f64().unwrap();
        assert_within(
            &format!("{name}: a_w {axis}"),
            a_w,
            rms * WH_AT_500_RAD_S,
            0.02,
        );
        // A steady sine: MTVV of the linear 1 s window a_w·√(1 + |sin ωτ|/(ωτ)).
        let mtvv_factor = (1.0 + (500.0f64).sin().abs() / 500.0).sqrt();
        assert_within(
            &format!("{name}: MTVV {axis}"),
            a["mtvv_m_s2"].as_f64().unwrap(),
            a_w * mtvv_factor,
            0.01,
        );
        // And VDV = a_w·(1.5·T)^¼ within 2 % (the switch-on transient included).
        let duration = doc["duration_s"].as_f64().unwrap();
        assert_within(
            &format!("{name}: VDV {axis}"),
            a["vdv_m_s1_75"].as_f64().unwrap(),
            a_w * (1.5 * duration).powf(0.25),
            0.02,
        );
    }
    // y, whatever its level (1e-4 m/s² with noise, or the 800 Hz sine whose samples
    // sit on zero): its rows are there, so for the 800 Hz sine (4 samples a cycle, whose
    // mean square is exact on the grid) MTVV = a_w within 1 %.
    if export.file.starts_with("numpy") {
        let a = &doc["axes"]["y"];
        let a_w = a["weighted_rms_m_s2"].as_f64().unwrap();
        assert_within(
            &format!("{name}: MTVV y"),
            a["mtvv_m_s2"].as_f64().unwrap(),
            a_w,
            0.01,
        );
    }
    assert!(
        !doc["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["code"] == "rejected_lines"),
        "{name}: a header is not a rejected sample: {}",
        doc["warnings"]
    );
}

async fn exporter_captures_lose_no_row(app: TestApp) {
    let admin = app.admin_token().await;
    for (i, export) in EXPORTS.iter().enumerate() {
        let path = path_of(export.file);
        let cli = analyze_json(&path);
        check_counts(export, &cli["capture"], "vibrolab analyze");
        check_exposure(export, &cli, "vibrolab analyze");

        let (stream, summary) = app
            .upload_capture(
                &admin,
                &format!("exporter {i}"),
                export.rate_hz,
                std::fs::read(&path).expect("read fixture"),
            )
            .await;
        check_counts(export, &summary, "upload");
        assert_eq!(
            summary["decimal_separator"], export.decimal_separator,
            "{}",
            export.file
        );
        assert_eq!(
            summary["field_separator"], export.field_separator,
            "{}",
            export.file
        );
        assert_eq!(summary["stored"], true);

        let stored = app.hand_arm_exposure(&admin, stream).await;
        check_exposure(export, &stored, "upload + GET /exposure");
        // Lossless: the stored values are, bit for bit, what the parser read from the text
        // (pandas' shortest repr and numpy's %.9g have no common decimal grid).
        let parsed = server::ingest::parse::parse_bytes(
            &std::fs::read(&path).expect("read fixture"),
            server::ingest::parse::ParseOptions::default(),
        );
        let (s, downloaded) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{stream}/samples?raw=true"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::OK, "{}", export.file);
        for (axis, column) in [
            ("x_m_s2", &parsed.samples.x_m_s2),
            ("y_m_s2", &parsed.samples.y_m_s2),
            ("z_m_s2", &parsed.samples.z_m_s2),
        ] {
            let stored: Vec<u64> = downloaded[axis]
                .as_array()
                .expect("column")
                .iter()
                .map(|v| v.as_f64().expect("number").to_bits())
                .collect();
            let read: Vec<u64> = column.iter().map(|v| v.to_bits()).collect();
            let differing = stored.iter().zip(&read).filter(|(a, b)| a != b).count();
            assert_eq!(stored.len(), read.len(), "{}: {axis} length", export.file);
            assert_eq!(
                differing, 0,
                "{}: {axis}: {differing} values not stored bit for bit",
                export.file
            );
        }
        // One file, one verdict.
        for field in ["sample_rate_hz", "duration_s", "a_hv_m_s2"] {
            assert_within(
                &format!("{}: {field} CLI vs stored", export.file),
                stored[field].as_f64().unwrap(),
                cli[field].as_f64().unwrap(),
                1e-9,
            );
        }
        for axis in ["x", "y", "z"] {
            for q in ["weighted_rms_m_s2", "vdv_m_s1_75", "mtvv_m_s2"] {
                assert_within(
                    &format!("{}: {axis}.{q} CLI vs stored", export.file),
                    stored["axes"][axis][q].as_f64().unwrap(),
                    cli["axes"][axis][q].as_f64().unwrap(),
                    1e-9,
                );
            }
        }
    }
}
on_both_backends!(exporter_captures_lose_no_row);
