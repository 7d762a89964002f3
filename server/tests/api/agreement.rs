//! Co-located sensors and their agreement: two labelled streams at one placement
//! (the Arduino beside a reference accelerometer at the elbow), compared by
//! `GET /sessions/{id}/agreement` on a pair whose answer is known by construction:
//! the test sensor reads 1.1 × the reference, 30 ms later, with noise, sampled by its
//! own clock (1000.2 Hz against 1000 Hz), both timed on one clock (an upload's
//! times start at its first sample).

use std::f64::consts::TAU;
use std::fmt::Write;

use reqwest::{Method, StatusCode};
use serde_json::{Value, json};

use crate::helpers::TestApp;
use crate::on_both_backends;

/// Three multisines of 10 tones in the hand-arm band, one per axis, m/s².
fn vibration(axis: usize, t: f64) -> f64 {
    (0..10)
        .map(|i| {
            let f = 10.0 * (200.0f64 / 10.0).powf(i as f64 / 9.0) * (1.0 + 0.03 * axis as f64);
            (1.0 + axis as f64) * (TAU * f * t + 0.9 * i as f64 + axis as f64).sin()
        })
        .sum()
}

/// A fixed pseudo-random sequence in (−1, 1).
fn noise(k: usize, axis: usize) -> f64 {
    let mut s = (k as u64) * 3 + axis as u64 + 1;
    for _ in 0..3 {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
    }
    (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// A `t_s,x_m_s2,y_m_s2,z_m_s2` capture of `seconds` at `rate_hz` from `start_s`,
/// each axis `gain · vibration(t − delay_s) + offset + noise`, then `correct`ed.
fn capture(
    seconds: f64,
    rate_hz: f64,
    start_s: f64,
    delay_s: f64,
    gain: f64,
    noise_m_s2: f64,
    correct: impl Fn(usize, f64) -> f64,
) -> Vec<u8> {
    let mut csv = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    let n = (seconds * rate_hz) as usize;
    for k in 0..n {
        let t = start_s + k as f64 / rate_hz;
        let v: Vec<f64> = (0..3)
            .map(|axis| {
                let gravity = if axis == 2 { 9.81 } else { 0.0 };
                correct(
                    axis,
                    gain * (vibration(axis, t - delay_s) + gravity) + noise_m_s2 * noise(k, axis),
                )
            })
            .collect();
        writeln!(csv, "{t:.6},{:.5},{:.5},{:.5}", v[0], v[1], v[2]).unwrap();
    }
    csv.into_bytes()
}

async fn upload(app: &TestApp, token: &str, stream: i64, body: Vec<u8>) {
    let (status, summary) = app.post_samples(token, stream, "", body).await;
    assert_eq!(status, StatusCode::OK, "{summary}");
}

async fn stream_at(app: &TestApp, token: &str, session: i64, body: Value) -> (StatusCode, Value) {
    app.call(
        Some(token),
        Method::POST,
        &format!("/api/v1/sessions/{session}/streams"),
        Some(body),
    )
    .await
}

/// The Arduino's zero offset: 0.3 m/s² on x.
fn x_offset(axis: usize, v: f64) -> f64 {
    if axis == 0 { v + 0.3 } else { v }
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

async fn a_reference_sensor_beside_the_arduino(app: TestApp) {
    let admin = app.admin_token().await;
    let session = app.new_session(&admin, "side by side").await;
    let sensor = app
        .create(
            &admin,
            "/api/v1/sensors",
            json!({"model": "ADXL345", "serial": "arduino-1", "range_g": 16, "resolution": "full_resolution"}),
        )
        .await;

    // Two streams at the elbow, told apart by their labels; a third with a label in
    // use is a conflict naming the label; a bad label is refused.
    let (s, reference) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "label": "reference", "sample_rate_hz": 1000}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{reference}");
    assert_eq!(reference["label"], "reference");
    let (s, arduino) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "label": "arduino", "sample_rate_hz": 1000, "sensor_id": sensor}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{arduino}");
    let (s, twice) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "label": "arduino", "sample_rate_hz": 1000}),
    )
    .await;
    assert_eq!(s, StatusCode::CONFLICT, "{twice}");
    assert_eq!(twice["field"], "label", "{twice}");
    let (s, bad) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "label": "../x", "sample_rate_hz": 1000}),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{bad}");
    assert_eq!(bad["field"], "label");
    let (s, plain) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "sample_rate_hz": 1000}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{plain}");
    assert_eq!(plain["label"], Value::Null);
    let (reference, arduino) = (
        reference["id"].as_i64().unwrap(),
        arduino["id"].as_i64().unwrap(),
    );

    upload(
        &app,
        &admin,
        reference,
        capture(40.0, 1000.0, 0.0, 0.0, 1.0, 0.0, |_, v| v),
    )
    .await;
    upload(
        &app,
        &admin,
        arduino,
        capture(40.0, 1000.2, 0.0, 0.030, 1.1, 0.05, x_offset),
    )
    .await;

    let path = format!("/api/v1/sessions/{session}/agreement?test={arduino}&reference={reference}");
    let (s, doc) = app.call(Some(&admin), Method::GET, &path, None).await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    assert_eq!(doc["kind"], "hand-arm");
    assert!(f(&doc["compared_s"]) > 35.0, "{}", doc["compared_s"]);
    assert!(
        (f(&doc["rate_mismatch_corrected_rel"]) - (1000.0 / 1000.2 - 1.0)).abs() < 2e-5,
        "{}",
        doc["rate_mismatch_corrected_rel"]
    );
    let mut corrections = Vec::new();
    for axis in ["x", "y", "z"] {
        let a = &doc["axes"][axis];
        assert!(
            (f(&a["lag_s"]) - 0.030).abs() <= 0.001,
            "{axis}: lag {}",
            a["lag_s"]
        );
        assert!(
            (f(&a["a_w_ratio"]) / 1.1 - 1.0).abs() < 0.01,
            "{axis}: ratio {}",
            a["a_w_ratio"]
        );
        // Bland–Altman from the windows the answer lists, computed here.
        let (r, t) = (
            a["reference_windows_m_s2"].as_array().unwrap(),
            a["test_windows_m_s2"].as_array().unwrap(),
        );
        assert_eq!(r.len(), a["windows"].as_u64().unwrap() as usize);
        let d: Vec<f64> = t.iter().zip(r).map(|(t, r)| f(t) - f(r)).collect();
        let bias = d.iter().sum::<f64>() / d.len() as f64;
        let sd = (d.iter().map(|x| (x - bias).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
        assert!((f(&a["bias_m_s2"]) - bias).abs() < 1e-9);
        assert!((f(&a["limits_of_agreement_m_s2"][0]) - (bias - 1.96 * sd)).abs() < 1e-9);
        assert!((f(&a["limits_of_agreement_m_s2"][1]) - (bias + 1.96 * sd)).abs() < 1e-9);
        // One tenth of the reference's weighted r.m.s., as constructed.
        assert!(
            (bias / (0.1 * f(&a["reference_a_w_m_s2"])) - 1.0).abs() < 0.05,
            "{axis}: bias {bias}"
        );
        corrections.push((
            f(&a["correction"]["gain"]),
            f(&a["correction"]["offset_m_s2"]),
        ));
    }

    // The correction, applied to the Arduino's values, makes the pair agree.
    let (s, corrected) = stream_at(
        &app,
        &admin,
        session,
        json!({"placement": "elbow", "label": "corrected", "sample_rate_hz": 1000}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED);
    let corrected = corrected["id"].as_i64().unwrap();
    upload(
        &app,
        &admin,
        corrected,
        capture(40.0, 1000.2, 0.0, 0.030, 1.1, 0.05, |axis, v| {
            corrections[axis].0 * x_offset(axis, v) + corrections[axis].1
        }),
    )
    .await;
    let (s, after) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/agreement?test={corrected}&reference={reference}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{after}");
    for axis in ["x", "y", "z"] {
        let a = &after["axes"][axis];
        assert!(
            (f(&a["a_w_ratio"]) - 1.0).abs() < 0.002,
            "{axis}: {}",
            a["a_w_ratio"]
        );
        assert!(
            f(&a["bias_m_s2"]).abs() < 0.005 * f(&a["reference_a_w_m_s2"]),
            "{axis}: bias {}",
            a["bias_m_s2"]
        );
    }

    // Applied, the correction is the Arduino's sensor's calibration: its gain 1.1,
    // its x offset 0.3 m/s², read as the reference reads; audit-logged.
    let (s, applied) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!(
                "/api/v1/sessions/{session}/agreement/correction?test={arduino}&reference={reference}"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{applied}");
    let c = &applied["calibration"];
    assert_eq!(c["method"], "reference_comparison");
    for i in 0..3 {
        assert!((f(&c["gain"][i]) / 1.1 - 1.0).abs() < 0.01, "{c}");
    }
    assert!((f(&c["offset_m_s2"][0]) - 0.3).abs() < 0.01, "{c}");
    assert!(f(&c["offset_m_s2"][1]).abs() < 0.01, "{c}");
    assert!(f(&c["offset_m_s2"][2]).abs() < 0.02, "{c}");
    let (_, stored) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sensors/{sensor}"),
            None,
        )
        .await;
    assert_eq!(stored["calibration"], *c);
    let detail: String = match &app.db {
        server::db::Db::Sqlite(pool) => sqlx::query_scalar(
            "select detail from audit_log where action = 'sensor.calibrate' order by id desc limit 1",
        )
        .fetch_one(pool)
        .await
        .unwrap(),
        server::db::Db::Postgres(pool) => sqlx::query_scalar(
            "select detail from audit_log where action = 'sensor.calibrate' order by id desc limit 1",
        )
        .fetch_one(pool)
        .await
        .unwrap(),
    };
    assert!(detail.starts_with("reference_comparison"), "{detail}");

    // The pair measures the Arduino's frequency response, kept with its sensor: |H1|
    // 1.1 in every coherent band of the multisines (8–200 Hz), newest first; the
    // bands holding a tone (coherence ≥ 0.999) are what a sweep measures.
    let (s, record) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!(
                "/api/v1/sessions/{session}/agreement/frequency-response?test={arduino}&reference={reference}"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{record}");
    assert_eq!(record["sensor_id"], sensor);
    let (s, kept) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sensors/{sensor}/frequency-response"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{kept}");
    let responses = kept["responses"].as_array().unwrap();
    assert_eq!(responses.len(), 1);
    assert_eq!(responses[0]["test_stream_id"], arduino);
    for axis in ["x", "y", "z"] {
        let r = &responses[0]["response"]["axes"][axis];
        let coherent: Vec<f64> = r["bands"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|b| f(&b["coherence"]) >= 0.999 && (8.0..=200.0).contains(&f(&b["nominal_hz"])))
            .map(|b| f(&b["h1_magnitude"]))
            .collect();
        assert!(coherent.len() >= 10, "{axis}: {r}");
        for ratio in coherent {
            assert!(
                (ratio / 1.1 - 1.0).abs() < 0.01,
                "{axis}: band |H1| {ratio} in {}",
                r["bands"]
            );
        }
        let h1 = &r["h1"];
        assert_eq!(
            h1["magnitude"].as_array().unwrap().len(),
            h1["frequency_hz"].as_array().unwrap().len()
        );
    }
    // A test stream without a sensor has nothing to calibrate.
    let (s, e) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!(
                "/api/v1/sessions/{session}/agreement/correction?test={corrected}&reference={reference}"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
    assert_eq!(e["field"], "test");

    // One axis, whole-body weighting; bad requests name their field.
    let (s, z) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("{path}&axis=z&kind=whole-body"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{z}");
    assert_eq!(z["axes"].as_object().unwrap().len(), 1);
    assert!((f(&z["axes"]["z"]["a_w_ratio"]) / 1.1 - 1.0).abs() < 0.01);
    for (query, field) in [
        (format!("test={arduino}&reference={arduino}"), "test"),
        (format!("test={arduino}&reference=999999"), "reference"),
        (
            format!("test={arduino}&reference={reference}&axis=w"),
            "axis",
        ),
    ] {
        let (s, e) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/sessions/{session}/agreement?{query}"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{query}: {e}");
        assert_eq!(e["field"], field, "{query}: {e}");
    }
}
on_both_backends!(a_reference_sensor_beside_the_arduino);

/// The demo's comparison (subject A drilling empty, a reference beside the Arduino
/// at the elbow) in the session report: the "Sensor agreement" section gives the
/// agreement endpoint's numbers in JSON, HTML and PDF, with its two charts.
async fn the_demo_comparison_is_reported(app: TestApp) {
    use crate::reports::{artefact_dir, get_bytes, pdf_text};
    let admin = app.admin_token().await;
    let (session, streams) = app
        .demo_session(&admin, |c| c.ends_with("_reference"))
        .await;
    let labelled = |label: &str| {
        streams
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["label"] == label && s["placement"] == "elbow")
            .unwrap_or_else(|| panic!("no {label} stream in {streams}"))["id"]
            .as_i64()
            .unwrap()
    };
    let (reference, arduino) = (labelled("reference"), labelled("arduino"));
    let (s, agreement) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/agreement?test={arduino}&reference={reference}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{agreement}");
    // The simulated Arduino's gains and lag (server::demo_sessions::COMPARISON_ARDUINO).
    let (gains, _, lag_s) = server::demo_sessions::COMPARISON_ARDUINO;
    for (axis, gain) in ["x", "y", "z"].iter().zip(gains) {
        let a = &agreement["axes"][axis];
        assert!(
            (f(&a["a_w_ratio"]) / gain - 1.0).abs() < 0.01,
            "{axis}: {a}"
        );
        assert!(
            (f(&a["lag_s"]) - lag_s).abs() < 0.5 / 400.0,
            "{axis}: {}",
            a["lag_s"]
        );
    }

    let path = format!("/api/v1/sessions/{session}/report");
    let (s, _, _, json) = get_bytes(&app, &admin, &format!("{path}?format=json")).await;
    assert_eq!(s, StatusCode::OK);
    let doc: Value = serde_json::from_slice(&json).unwrap();
    let sections = doc["agreements"].as_array().unwrap();
    assert_eq!(sections.len(), 1, "{}", doc["agreements"]);
    let section = &sections[0];
    assert_eq!(
        section["test"],
        format!("stream {arduino}, elbow (arduino)")
    );
    for row in section["rows"].as_array().unwrap() {
        let a = &agreement["axes"][row["axis"].as_str().unwrap()];
        assert_eq!(
            row["a_w_ratio"]["text"],
            format!("{:.3}", f(&a["a_w_ratio"]))
        );
        assert_eq!(
            row["gain"]["text"],
            format!("{:.4}", f(&a["correction"]["gain"]))
        );
    }
    let (s, _, _, html) = get_bytes(&app, &admin, &format!("{path}?format=html")).await;
    assert_eq!(s, StatusCode::OK);
    let html = String::from_utf8(html).unwrap();
    assert!(
        html.contains("Sensor agreement: stream"),
        "no section in the HTML"
    );
    assert!(html.contains("Bland–Altman"), "no Bland–Altman chart");
    assert!(html.contains("band ratio"), "no band-ratio chart");
    let x_ratio = section["rows"][0]["a_w_ratio"]["text"].as_str().unwrap();
    assert!(html.contains(x_ratio));
    let (s, content_type, _, pdf) = get_bytes(&app, &admin, &path).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(content_type, "application/pdf");
    let dir = artefact_dir(&format!("agreement-{}", app.backend_name()));
    if let Some(text) = pdf_text(&dir, "comparison.pdf", &pdf) {
        assert!(text.contains("Sensor agreement"), "PDF text: {text}");
        assert!(text.contains("Limits of agreement"));
        assert!(text.contains(x_ratio), "the PDF prints x's ratio {x_ratio}");
    }
}
on_both_backends!(the_demo_comparison_is_reported);

/// Band-limited multisine (8–80 Hz, below a 400 Hz board's Nyquist), m/s².
fn slow_vibration(axis: usize, t: f64) -> f64 {
    [8.0, 16.0, 31.5, 50.0, 80.0]
        .iter()
        .enumerate()
        .map(|(i, f)| {
            (1.0 + 0.3 * i as f64)
                * (TAU * f * (1.0 + 0.02 * axis as f64) * t + i as f64 + axis as f64).sin()
        })
        .sum()
}

/// A 400 Hz Arduino beside a 1 kHz reference: the Arduino interpolated onto the
/// reference's grid gives the ratio 1.1 and the 30 ms lag; compared the other way
/// round (the 1 kHz record as the test) the pairs are on the test's grid.
async fn sensors_of_different_rates(app: TestApp) {
    let admin = app.admin_token().await;
    let session = app.new_session(&admin, "different rates").await;
    let mut ids = Vec::new();
    for (label, rate, gain, delay) in [
        ("reference", 1000.0, 1.0, 0.0),
        ("arduino", 400.0, 1.1, 0.03),
    ] {
        let (s, stream) = stream_at(
            &app,
            &admin,
            session,
            json!({"placement": "elbow", "label": label, "sample_rate_hz": rate}),
        )
        .await;
        assert_eq!(s, StatusCode::CREATED, "{stream}");
        let id = stream["id"].as_i64().unwrap();
        let mut csv = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
        for k in 0..(30.0 * rate) as usize {
            let t = k as f64 / rate;
            let v: Vec<f64> = (0..3)
                .map(|a| gain * slow_vibration(a, t - delay))
                .collect();
            writeln!(csv, "{t:.6},{:.5},{:.5},{:.5}", v[0], v[1], v[2] + 9.81).unwrap();
        }
        upload(&app, &admin, id, csv.into_bytes()).await;
        ids.push(id);
    }
    let (reference, arduino) = (ids[0], ids[1]);
    for (test, reference, grid, ratio, lag) in [
        (arduino, reference, "reference", 1.1, 0.03),
        (reference, arduino, "test", 1.0 / 1.1, -0.03),
    ] {
        let (s, doc) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/sessions/{session}/agreement?test={test}&reference={reference}"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::OK, "{doc}");
        assert_eq!(doc["grid"], grid, "{doc}");
        assert!(
            (f(&doc["sample_rate_hz"]) - 1000.0).abs() < 1.0,
            "{}",
            doc["sample_rate_hz"]
        );
        for axis in ["x", "y", "z"] {
            let a = &doc["axes"][axis];
            assert!(
                (f(&a["a_w_ratio"]) / ratio - 1.0).abs() < 0.01,
                "{grid} {axis}: {}",
                a["a_w_ratio"]
            );
            assert!(
                (f(&a["lag_s"]) - lag).abs() <= 1.0 / 400.0,
                "{grid} {axis}: lag {}",
                a["lag_s"]
            );
        }
    }
}
on_both_backends!(sensors_of_different_rates);
