//! UFF58 files written by an independent writer (pyuff, from PyPI, in the test venv):
//! ASCII with an even abscissa, binary (58b), and ASCII with (x, y) pairs in g,
//! each three time responses (y measured in −Y). Uploaded to a spawned `vibrolab
//! serve`, their samples come back as written (binary exactly, ASCII to its 12
//! printed digits, g converted); `vibrolab analyze` of the same file gives the
//! upload's exposure.

mod spawned;

use std::f64::consts::TAU;
use std::process::Command;

use serde_json::{Value, json};
use spawned::{Served, venv_program};

const FS: f64 = 1000.0;
const N: usize = 4000;

/// The sine on each axis at sample k, m/s² (z carries gravity).
fn expected(axis: usize, k: usize) -> f64 {
    let t = k as f64 / FS;
    match axis {
        0 => 4.0 * (TAU * 31.5 * t).sin(),
        1 => 6.0 * (TAU * 80.0 * t).sin(),
        _ => 3.0 * (TAU * 125.0 * t).sin() + 9.81,
    }
}

/// Writes the file with pyuff: `binary` 0/1, `unit` `m/s^2` or `g`, `even` 0/1.
const WRITER: &str = r#"
import sys
import numpy as np
import pyuff
path, binary, unit, even = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
fs, n = 1000.0, 4000
t = np.arange(n) / fs
signals = {
    1: 4.0 * np.sin(2 * np.pi * 31.5 * t),
    2: 6.0 * np.sin(2 * np.pi * 80.0 * t),
    3: 3.0 * np.sin(2 * np.pi * 125.0 * t) + 9.81,
}
per_unit = 9.80665 if unit == "g" else 1.0
# "add" to a new file for every dataset: pyuff's "overwrite" reopens a binary
# dataset's file for its data and loses the header written before it.
import os
if os.path.exists(path):
    os.remove(path)
uff = pyuff.UFF(path)
for i, (axis, sign) in enumerate([(1, 1), (2, -1), (3, 1)]):
    dataset = pyuff.prepare_58(
        binary=binary, id1=f"vibrolab test axis {axis}", func_type=1, rsp_node=1,
        rsp_dir=axis * sign, ref_node=1, ref_dir=axis * sign, abscissa_spacing=even,
        x=t, data=sign * signals[axis] / per_unit, abscissa_axis_units_lab="s",
        ordinate_axis_units_lab=unit, ordinate_spec_data_type=12,
    )
    dataset["orddenom_spec_data_type"] = 0
    uff.write_sets(dataset, mode="add")
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uff58_files_written_by_pyuff() {
    let Some(python) = venv_program("VIBROLAB_TEST_PYTHON", "python") else {
        return;
    };
    let served = Served::start("uff", &[]);
    let token = served.token("admin");
    let client = reqwest::Client::new();
    let session = served.new_session(&token, "uff").await;
    let dir = std::env::temp_dir().join(format!("vibrolab-uff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    // (name, binary, unit, even, expected format, tolerance of the values read back)
    for (name, binary, unit, even, format, tolerance) in [
        ("ascii", 0, "m/s^2", 1, "uff58", 1e-10),
        ("binary", 1, "m/s^2", 1, "uff58b", 0.0),
        ("pairs-in-g", 0, "g", 0, "uff58", 1e-10),
    ] {
        let file = dir.join(format!("{name}.uff"));
        let out = Command::new(&python)
            .arg("-c")
            .arg(WRITER)
            .arg(&file)
            .args([binary.to_string(), unit.to_string(), even.to_string()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "pyuff: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stream = served
            .create(
                &token,
                &format!("/sessions/{session}/streams"),
                json!({"placement": "handle", "label": name, "sample_rate_hz": 1000}),
            )
            .await;
        let r = client
            .post(format!("{}/api/v1/streams/{stream}/samples", served.base))
            .bearer_auth(&token)
            .body(std::fs::read(&file).unwrap())
            .send()
            .await
            .unwrap();
        let status = r.status();
        let summary: Value = r.json().await.unwrap();
        assert_eq!(status, 200, "{name}: {summary}");
        assert_eq!(summary["format"], format, "{name}: {summary}");
        assert_eq!(summary["accepted"], N, "{name}: {summary}");
        assert!((summary["sample_rate_hz"].as_f64().unwrap() - FS).abs() < 1e-6);

        let samples: Value = client
            .get(format!(
                "{}/api/v1/streams/{stream}/samples?format=json",
                served.base
            ))
            .bearer_auth(&token)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        for (axis, key) in ["x_m_s2", "y_m_s2", "z_m_s2"].iter().enumerate() {
            let values = samples[key]
                .as_array()
                .unwrap_or_else(|| panic!("{samples}"));
            assert_eq!(values.len(), N, "{name} {key}");
            for (k, v) in values.iter().enumerate() {
                let (got, want) = (v.as_f64().unwrap(), expected(axis, k));
                assert!(
                    (got - want).abs() <= tolerance * want.abs().max(1.0),
                    "{name} {key}[{k}]: {got} vs {want}"
                );
            }
        }

        // `vibrolab analyze` of the file: the upload's numbers.
        let exposure: Value = client
            .get(format!(
                "{}/api/v1/streams/{stream}/exposure?kind=hand-arm",
                served.base
            ))
            .bearer_auth(&token)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_vibrolab"))
            .arg("analyze")
            .arg(&file)
            .arg("--json")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(cli["capture"]["format"], format);
        for axis in ["x", "y", "z"] {
            let (a, b) = (
                cli["axes"][axis]["weighted_rms_m_s2"].as_f64().unwrap(),
                exposure["axes"][axis]["weighted_rms_m_s2"]
                    .as_f64()
                    .unwrap(),
            );
            assert!(
                (a / b - 1.0).abs() < 1e-9,
                "{name} {axis}: CLI {a} vs upload {b}"
            );
        }
    }

    // A file that is not UFF58 asked as one is refused, naming the file.
    let stream = served
        .create(
            &token,
            &format!("/sessions/{session}/streams"),
            json!({"placement": "handle", "label": "bad", "sample_rate_hz": 1000}),
        )
        .await;
    let r = client
        .post(format!(
            "{}/api/v1/streams/{stream}/samples?format=uff58",
            served.base
        ))
        .bearer_auth(&token)
        .body("    -1\n    58\nonly a header\n")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["field"], "file", "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
