//! A meter's log as an Excel workbook written by openpyxl (an independent XLSX
//! writer, from PyPI, in the test venv): date-time cells, a title row above the
//! header, values in dB re 10⁻⁶ m/s² on one axis and m/s² on another, an empty
//! cell where the meter logged nothing. Uploaded to a spawned `vibrolab serve`, the
//! intervals come back in m/s², timed from the first row.

mod spawned;

use std::process::Command;

use serde_json::{Value, json};
use spawned::{Served, venv_program};

/// Writes the workbook: row 1 a title, row 3 the header, rows 4.. one per second.
const WRITER: &str = r#"
import sys, datetime
from openpyxl import Workbook
wb = Workbook()
ws = wb.active
ws.append(["HVM export, subject A, drill"])
ws.append([])
ws.append(["Start time", "Aw X [dB]", "Aw Z [m/s²]", "MTVV Z [m/s²]", "Comment"])
start = datetime.datetime(2026, 12, 24, 10, 0, 0)
for i in range(20):
    mtvv = None if i == 7 else 0.5 + 0.01 * i + 0.05
    ws.append([start + datetime.timedelta(seconds=i), 120.0 + i, 0.5 + 0.01 * i, mtvv, "ok"])
wb.save(sys.argv[1])
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_meter_log_written_by_openpyxl() {
    let Some(python) = venv_program("VIBROLAB_TEST_PYTHON", "python") else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("vibrolab-xlsx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("meter.xlsx");
    let out = Command::new(&python)
        .arg("-c")
        .arg(WRITER)
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "openpyxl: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    let served = Served::start("xlsx", &[]);
    let token = served.token("admin");
    let client = reqwest::Client::new();
    let session = served.new_session(&token, "xlsx").await;
    let stream = served
        .create(
            &token,
            &format!("/sessions/{session}/streams"),
            json!({"placement": "elbow", "label": "meter", "sample_rate_hz": 1, "kind": "logged_values"}),
        )
        .await;
    let r = client
        .post(format!(
            "{}/api/v1/streams/{stream}/logged-values",
            served.base
        ))
        .bearer_auth(&token)
        .body(std::fs::read(&file).unwrap())
        .send()
        .await
        .unwrap();
    let status = r.status();
    let summary: Value = r.json().await.unwrap();
    assert_eq!(status, 201, "{summary}");
    let log = &summary["log"];
    assert_eq!(log["format"], "xlsx");
    assert_eq!(log["header_line"], 3, "{log}");
    assert_eq!(log["accepted_rows"], 20);
    assert_eq!(log["rejected_count"], 0);
    assert_eq!(log["started_at"], "2026-12-24T10:00:00.000");
    let units: Vec<&str> = log["columns"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["unit"].as_str())
        .collect();
    assert_eq!(units, ["dB re 1e-6 m/s²", "m/s²", "m/s²"], "{log}");

    let stored: Value = client
        .get(format!(
            "{}/api/v1/streams/{stream}/logged-values",
            served.base
        ))
        .bearer_auth(&token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let intervals = stored["intervals"].as_array().unwrap();
    assert_eq!(intervals.len(), 20);
    for (i, interval) in intervals.iter().enumerate() {
        let t = interval["t_s"].as_f64().unwrap();
        assert!((t - i as f64).abs() < 1e-6, "row {i}: t {t}");
        assert_eq!(interval["duration_s"].as_f64().unwrap().round(), 1.0);
        // 120 dB re 1 µm/s² is 1 m/s²; each dB more is 10^(1/20).
        let x = interval["a_w_m_s2"][0].as_f64().unwrap();
        let want = 10f64.powf(i as f64 / 20.0);
        assert!((x - want).abs() < 1e-9 * want, "row {i}: x {x} vs {want}");
        let z = interval["a_w_m_s2"][2].as_f64().unwrap();
        assert!(
            (z - (0.5 + 0.01 * i as f64)).abs() < 1e-12,
            "row {i}: z {z}"
        );
        assert!(interval["a_w_m_s2"][1].is_null());
        assert_eq!(interval["mtvv_m_s2"][2].is_null(), i == 7, "row {i}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
