//! WAV captures of professional chains, written here by hound in each sample format
//! (PCM 16, 24, 32-bit and 32-bit float), with channel maps and scales: uploaded,
//! they give the a_w of the sines they hold, |Wh(f)| · A / √2 on each axis; `vibrolab
//! analyze` of the same file gives the same numbers; what cannot be read is named.

use std::f64::consts::{SQRT_2, TAU};

use analysis::units::Hertz;
use analysis::weighting::Weighting;
use reqwest::{Method, StatusCode};
use serde_json::{Value, json};

use crate::helpers::{TestApp, assert_within};
use crate::on_both_backends;

const FS: u32 = 1000;
/// The sines on x, y, z: (frequency Hz, amplitude m/s²).
const SINES: [(f64, f64); 3] = [(31.5, 4.0), (80.0, 6.0), (125.0, 3.0)];

/// A WAV file of 8 s: each axis's sine on the channel `map` gives it (`None`: a
/// channel of its own noise-free 1 m/s² 20 Hz sine, to be skipped), stored as
/// `value / scale` in `bits` (0: 32-bit float).
fn wav(bits: u16, map: &[Option<usize>], scale: &[f64]) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels: map.len() as u16,
        sample_rate: FS,
        bits_per_sample: if bits == 0 { 32 } else { bits },
        sample_format: if bits == 0 {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    };
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = hound::WavWriter::new(&mut out, spec).unwrap();
    for k in 0..8 * FS {
        let t = f64::from(k) / f64::from(FS);
        for (channel, axis) in map.iter().enumerate() {
            let value = match axis {
                Some(a) => SINES[*a].1 * (TAU * SINES[*a].0 * t).sin(),
                None => (TAU * 20.0 * t).sin(),
            } / scale[channel];
            if bits == 0 {
                writer.write_sample(value as f32).unwrap();
            } else {
                writer.write_sample(value.round() as i32).unwrap();
            }
        }
    }
    writer.finalize().unwrap();
    out.into_inner()
}

async fn upload(
    app: &TestApp,
    token: &str,
    query: &str,
    body: Vec<u8>,
) -> (i64, StatusCode, Value) {
    static UPLOADS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = UPLOADS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let session = app.new_session(token, &format!("wav {n} {query}")).await;
    let stream = app
        .create(
            token,
            &format!("/api/v1/sessions/{session}/streams"),
            json!({"placement": "handle", "sample_rate_hz": 1000}),
        )
        .await;
    let (status, answer) = app.post_samples(token, stream, query, body).await;
    (stream, status, answer)
}

fn a_w(doc: &Value, axis: &str) -> f64 {
    doc["axes"][axis]["weighted_rms_m_s2"].as_f64().unwrap()
}

async fn wav_files_of_every_sample_format(app: TestApp) {
    let admin = app.admin_token().await;
    let dir = std::env::temp_dir().join(format!("vibrolab-wav-{}", app.backend_name()));
    std::fs::create_dir_all(&dir).unwrap();
    let (x, y, z) = (Some(0), Some(1), Some(2));
    // (sample format, bits (0: float), channel map, scales, query)
    type Case = (&'static str, u16, Vec<Option<usize>>, Vec<f64>, String);
    let cases: Vec<Case> = vec![
        (
            "pcm16",
            16,
            vec![x, y, z],
            vec![0.001; 3],
            "scale_m_s2_per_unit=0.001".into(),
        ),
        (
            "pcm24",
            24,
            vec![z, None, x, y],
            vec![1e-5, 1e-5, 2e-5, 4e-5],
            "format=wav&channels=z,-,x,y&scale_m_s2_per_unit=1e-5,1e-5,2e-5,4e-5".into(),
        ),
        (
            "pcm32",
            32,
            vec![y, z, x],
            vec![1e-7; 3],
            "channels=y,z,x&scale_m_s2_per_unit=1e-7".into(),
        ),
        (
            "float32",
            0,
            vec![x, y, z, None],
            vec![1.0; 4],
            "channels=x,y,z,-".into(),
        ),
    ];
    for (name, bits, map, scales, query) in cases {
        let bytes = wav(bits, &map, &scales);
        let (stream, status, summary) = upload(&app, &admin, &query, bytes.clone()).await;
        assert_eq!(status, StatusCode::OK, "{name}: {summary}");
        assert_eq!(summary["format"], "wav", "{name}");
        assert_eq!(summary["accepted"], 8000, "{name}: {summary}");
        assert_eq!(summary["stored"], true);
        let doc = app.hand_arm_exposure(&admin, stream).await;
        for (axis, (f, amplitude)) in ["x", "y", "z"].iter().zip(SINES) {
            let expected = amplitude / SQRT_2 * Weighting::Wh.magnitude(Hertz::new(f).unwrap());
            // The filter's switch-on transient and the sines' ends: within 1.5 %.
            assert_within(&format!("{name} {axis}"), a_w(&doc, axis), expected, 0.015);
        }
        // The same file through `vibrolab analyze`: the same numbers.
        let file = dir.join(format!("{name}.wav"));
        std::fs::write(&file, &bytes).unwrap();
        let mut args = vec![
            "analyze".to_string(),
            file.display().to_string(),
            "--json".into(),
        ];
        for pair in query.split('&') {
            let (key, value) = pair.split_once('=').unwrap();
            args.push(format!("--{}", key.replace('_', "-")));
            args.push(value.to_string());
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(cli["capture"]["format"], "wav");
        for axis in ["x", "y", "z"] {
            assert_within(
                &format!("{name} CLI {axis}"),
                a_w(&cli, axis),
                a_w(&doc, axis),
                1e-9,
            );
        }
    }

    // What cannot be read is named, and nothing is stored.
    let integer = wav(16, &[x, y, z], &[0.001; 3]);
    let four = wav(16, &[x, y, z, None], &[0.001; 4]);
    for (query, body, field) in [
        ("", integer.clone(), "scale_m_s2_per_unit"),
        (
            "scale_m_s2_per_unit=0.001,0.002",
            integer.clone(),
            "scale_m_s2_per_unit",
        ),
        (
            "scale_m_s2_per_unit=abc",
            integer.clone(),
            "scale_m_s2_per_unit",
        ),
        ("scale_m_s2_per_unit=0.001", four, "channels"),
        (
            "channels=x,y&scale_m_s2_per_unit=0.001",
            integer.clone(),
            "channels",
        ),
        ("format=wav", b"t_s,x,y,z\n0,1,2,3\n".to_vec(), "file"),
    ] {
        let (stream, status, e) = upload(&app, &admin, query, body).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{query}: {e}");
        assert_eq!(e["field"], field, "{query}: {e}");
        let (_, s) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{stream}"),
                None,
            )
            .await;
        assert_eq!(s["sample_count"], 0, "{query}: {s}");
    }
    // A dry run reads the file and stores nothing.
    let (stream, status, summary) = upload(
        &app,
        &admin,
        "dry_run=true&scale_m_s2_per_unit=0.001",
        integer,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{summary}");
    assert_eq!(summary["stored"], false);
    assert_eq!(summary["accepted"], 8000);
    let (_, s) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(s["sample_count"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}
on_both_backends!(wav_files_of_every_sample_format);

/// A WAV file of fewer axes: a single-axis (z) and a two-axis (x, y) recording make
/// streams whose missing axes are absent: `null` in the JSON download, empty in the
/// CSV, zero in the exposure (even under a calibration with offsets), left out of
/// a_hv with the ISO 5349-1 warning; `vibrolab analyze` says the same.
async fn wav_files_of_one_and_two_axes(app: TestApp) {
    let admin = app.admin_token().await;
    let dir = std::env::temp_dir().join(format!("vibrolab-wav-axes-{}", app.backend_name()));
    std::fs::create_dir_all(&dir).unwrap();
    let wh = |axis: usize| {
        let (f, amplitude) = SINES[axis];
        amplitude / SQRT_2 * Weighting::Wh.magnitude(Hertz::new(f).unwrap())
    };
    for (name, map, channels, measured) in [
        ("z only", vec![Some(2)], "z", vec!["z"]),
        (
            "x and y",
            vec![Some(0), None, Some(1)],
            "x,-,y",
            vec!["x", "y"],
        ),
    ] {
        let session = app.new_session(&admin, &format!("wav axes {name}")).await;
        let stream = app
            .create(
                &admin,
                &format!("/api/v1/sessions/{session}/streams"),
                json!({"placement": "handle", "sample_rate_hz": 1000, "calibration": {
                    "offset_m_s2": [0.5, 0.5, 0.5], "gain": [1.0, 1.0, 1.0],
                    "date": "2026-12-01", "method": "six_position"}}),
            )
            .await;
        let bytes = wav(0, &map, &vec![1.0; map.len()]);
        let query = format!("channels={channels}");
        let (status, summary) = app
            .post_samples(&admin, stream, &query, bytes.clone())
            .await;
        assert_eq!(status, StatusCode::OK, "{name}: {summary}");
        assert_eq!(summary["axes"], json!(measured), "{name}: {summary}");
        let (_, s) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{stream}"),
                None,
            )
            .await;
        assert_eq!(s["axes"], json!(measured), "{name}: {s}");

        let (_, samples) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{stream}/samples?to_s=0.01"),
                None,
            )
            .await;
        for axis in ["x", "y", "z"] {
            let column = &samples[format!("{axis}_m_s2")];
            assert_eq!(
                column.is_null(),
                !measured.contains(&axis),
                "{name} {axis}: {samples}"
            );
        }
        let csv = reqwest::Client::new()
            .get(app.url(&format!(
                "/api/v1/streams/{stream}/samples?format=csv&to_s=0.01"
            )))
            .bearer_auth(&admin)
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            assert_eq!(
                row[i + 1].is_empty(),
                !measured.contains(axis),
                "{name}: {csv}"
            );
        }

        let doc = app.hand_arm_exposure(&admin, stream).await;
        let mut sum = 0.0;
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if measured.contains(axis) {
                assert_within(&format!("{name} {axis}"), a_w(&doc, axis), wh(i), 0.015);
                sum += wh(i).powi(2);
            } else {
                assert_eq!(
                    a_w(&doc, axis),
                    0.0,
                    "{name} {axis}: an absent axis reads zero"
                );
            }
        }
        assert_within(
            &format!("{name} a_hv"),
            doc["a_hv_m_s2"].as_f64().unwrap(),
            sum.sqrt(),
            0.015,
        );
        let warning = doc["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["code"] == "axes_not_measured")
            .unwrap_or_else(|| panic!("{name}: no axes warning in {doc}"));
        assert!(
            warning["message"].as_str().unwrap().contains("1.0 to 1.7"),
            "{warning}"
        );

        // `vibrolab analyze` of the same file: the same a_hv, the same warning.
        let file = dir.join(format!("{}.wav", name.replace(' ', "-")));
        std::fs::write(&file, &bytes).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
            .args([
                "analyze",
                &file.display().to_string(),
                "--json",
                "--channels",
                channels,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let cli: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_within(
            &format!("{name} CLI a_hv"),
            cli["a_hv_m_s2"].as_f64().unwrap(),
            doc["a_hv_m_s2"].as_f64().unwrap(),
            1e-9,
        );
        let codes: Vec<&Value> = cli["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| &w["code"])
            .collect();
        assert!(
            codes.contains(&&json!("axes_not_measured")),
            "{name}: {cli}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
on_both_backends!(wav_files_of_one_and_two_axes);
