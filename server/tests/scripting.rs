//! docs/scripting.md's example, `examples/python/exposure_walkthrough.py`, run as a
//! student runs it (standard library + numpy) against a spawned `vibrolab serve`.

mod spawned;

use std::process::Command;

use serde_json::Value;
use spawned::{Served, venv_program, workspace_root};

/// The number printed after `label` on a line of the example's output.
fn printed(output: &str, label: &str) -> f64 {
    let line = output
        .lines()
        .find(|l| l.trim_start().starts_with(label))
        .unwrap_or_else(|| panic!("no line starting {label:?} in:\n{output}"));
    line.trim_start()[label.len()..]
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number on {line:?}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_python_example_runs_against_a_fresh_server() {
    let Some(python) = venv_program("VIBROLAB_TEST_PYTHON", "python") else {
        return;
    };
    let served = Served::start("scripting", &[]);
    let token = served.token("admin");
    let out_dir = served.data_dir.join("downloads");
    let example = workspace_root().join("examples/python/exposure_walkthrough.py");
    let (base, tok, out) = (served.base.clone(), token.clone(), out_dir.clone());
    let run = tokio::task::spawn_blocking(move || {
        Command::new(python)
            .arg(example)
            .args(["--exposure-hours", "2", "--out"])
            .arg(out)
            .env("VIBROLAB_URL", base)
            .env("VIBROLAB_TOKEN", tok)
            .output()
            .expect("run the example")
    })
    .await
    .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "the example failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    println!("{stdout}");

    // The generated capture: 20 s at 400 Hz, only the CSV header is not a sample, both
    // downloads agree.
    assert!(
        stdout.contains("8000 samples accepted, 1 line(s) rejected"),
        "{stdout}"
    );
    assert!(stdout.contains("rejected line 1: csv_header"), "{stdout}");
    assert!(stdout.contains("they agree"), "{stdout}");
    assert!(out_dir.join("samples.npy").is_file() && out_dir.join("samples.csv").is_file());
    // x is a 31.5 Hz sine: the spectrum's highest x peak is within one bin of it.
    let peak = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix("x: highest peak at "))
        .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        .expect("an x peak line");
    let df: f64 = stdout
        .lines()
        .find_map(|l| l.split("df = ").nth(1))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .expect("a df line");
    assert!((peak - 31.5).abs() <= df, "x peak {peak} Hz vs 31.5 Hz");
    // The sine's r.m.s. as numpy computed it from the NPY download: 3.0 m/s² (to the CSV's 6 decimals).
    let rms_line = stdout
        .lines()
        .find(|l| l.starts_with("unweighted r.m.s."))
        .expect("rms line");
    let rms_x: f64 = rms_line.split_whitespace().nth(6).unwrap().parse().unwrap();
    assert!((rms_x - 3.0).abs() < 1e-3, "x r.m.s. {rms_x}");

    // The printed summary is the API's exposure document of that stream.
    let stream_id: i64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("uploaded to stream "))
        .and_then(|rest| rest.split_whitespace().next()?.parse().ok())
        .expect("uploaded stream id");
    let doc: Value = reqwest::Client::new()
        .get(format!(
            "{}/api/v1/streams/{stream_id}/exposure?kind=hand-arm&exposure_hours=2",
            served.base
        ))
        .bearer_auth(&token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let a8 = doc["daily"]["a8_m_s2"].as_f64().expect("a8_m_s2");
    let a_hv = doc["a_hv_m_s2"].as_f64().expect("a_hv_m_s2");
    // Printed with 6 decimals.
    assert!((printed(&stdout, "A(8):") - a8).abs() <= 5e-7, "A(8) {a8}");
    assert!(
        (printed(&stdout, "a_hv:") - a_hv).abs() <= 5e-7,
        "a_hv {a_hv}"
    );
    // ISO 5349-1 eq. (2): A(8) = a_hv · √(T / 8 h), here T = 2 h.
    assert!(
        (a8 - a_hv * (2.0f64 / 8.0).sqrt()).abs() <= 1e-9 * a8.max(1.0),
        "A(8) {a8} vs a_hv {a_hv}"
    );
    assert_eq!(
        doc["daily"]["status"].as_str(),
        stdout
            .lines()
            .find_map(|l| l.trim().strip_prefix("status: "))
    );
}
