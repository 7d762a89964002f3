//! A human-vibration meter's logged values beside the Arduino: the meter's export (a
//! Svantek-like CSV: metadata lines, `;` separators, decimal commas, date-times,
//! channels as axes) stored as a `logged_values` stream and compared with the
//! Arduino's stream over the meter's seconds, on signals whose answer is known:
//! one tone at 15.85 Hz (ISO 5349-1 Table A.2: Wh = 0.896 there) whose amplitude
//! swells and fades, so a second's a_w is 0.896 × its unweighted r.m.s.; the meter
//! starts 5 s into the Arduino's capture and reads 1/1.05 of what the Arduino reads.

use std::f64::consts::TAU;
use std::fmt::Write;

use reqwest::{Client, Method, StatusCode};
use serde_json::{Value, json};

use crate::helpers::TestApp;
use crate::on_both_backends;

const FS: f64 = 400.0;
/// ISO 5349-1:2001 Table A.2, Wh at the 16 Hz band's exact centre.
const F_HZ: f64 = 15.848_931_924_611_133;
const WH_AT_F: f64 = 0.896;
/// Meter time + OFFSET = the Arduino's time.
const OFFSET_S: f64 = 5.0;
/// The Arduino reads this much more than the meter.
const GAIN: f64 = 1.05;

/// The tone on z at time t, m/s² (x and y carry a fixed weaker tone).
fn tone(t: f64) -> f64 {
    let envelope = 2.0 * (1.0 + 0.6 * (TAU * t / 7.3).sin() * (TAU * t / 3.1).cos());
    envelope * (TAU * F_HZ * t).sin()
}

/// The Arduino's capture: 45 s at 400 Hz from t = 0, z the tone, plus gravity.
fn capture() -> Vec<u8> {
    let mut csv = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    for k in 0..(45.0 * FS) as usize {
        let t = k as f64 / FS;
        let side = 0.3 * (TAU * 40.0 * t).sin();
        writeln!(csv, "{t:.4},{side:.5},{side:.5},{:.5}", tone(t) + 9.81).unwrap();
    }
    csv.into_bytes()
}

/// What a meter weighting the Arduino's z logs over its samples in [from, from + 1)
/// s: (a_w, VDV, peak), each 0.896 × the tone's (the tone changes slowly beside Wh's
/// memory, so Wh scales it by its gain at the tone's frequency).
fn second_values(from: f64) -> (f64, f64, f64) {
    let first = (from * FS).round() as usize;
    let values: Vec<f64> = (first..first + FS as usize)
        .map(|k| tone(k as f64 / FS))
        .collect();
    let ms = values.iter().map(|v| v * v).sum::<f64>() / FS;
    let vdv = (values.iter().map(|v| v.powi(4)).sum::<f64>() / FS).powf(0.25);
    let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (WH_AT_F * ms.sqrt(), WH_AT_F * vdv, WH_AT_F * peak)
}

fn second_a_w(from: f64) -> f64 {
    second_values(from).0
}

/// The meter's export of `seconds` seconds: metadata, a header, one row a second.
fn meter_csv(seconds: usize) -> Vec<u8> {
    let mut csv = String::from(
        "Instrument;SVAN 106\r\nSerial;12345\r\nWeighting;Wh\r\n\r\n\
         Date&Time;RMS (Ch1) [m/s2];RMS (Ch2) [m/s2];RMS (Ch3) [m/s2];VDV (Ch3) [m/s1.75];PEAK (Ch3) [m/s2];Overload\r\n",
    );
    for i in 0..seconds {
        let (a, vdv, peak) = second_values(OFFSET_S + i as f64);
        let (a, vdv, peak) = (a / GAIN, vdv / GAIN, peak / GAIN);
        let comma = |v: f64| format!("{v:.4}").replace('.', ",");
        writeln!(
            csv,
            "24.12.2026 10:{:02}:{:02};0,200;0,200;{};{};{};0\r",
            i / 60,
            i % 60,
            comma(a),
            comma(vdv),
            comma(peak)
        )
        .unwrap();
    }
    csv.into_bytes()
}

async fn post_log(app: &TestApp, token: &str, stream: i64, body: Vec<u8>) -> (StatusCode, Value) {
    app.post_body(
        token,
        &format!("/api/v1/streams/{stream}/logged-values"),
        body,
    )
    .await
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

async fn a_meter_log_beside_the_arduino(app: TestApp) {
    let admin = app.admin_token().await;
    let session = app.new_session(&admin, "meter beside arduino").await;
    let arduino = app
        .create(
            &admin,
            &format!("/api/v1/sessions/{session}/streams"),
            json!({"placement": "elbow", "label": "arduino", "sample_rate_hz": FS}),
        )
        .await;
    let (s, meter) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!("/api/v1/sessions/{session}/streams"),
            Some(json!({"placement": "elbow", "label": "meter", "sample_rate_hz": 1, "kind": "logged_values"})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{meter}");
    assert_eq!(meter["kind"], "logged_values");
    let meter = meter["id"].as_i64().unwrap();
    let (s, _) = app.post_samples(&admin, arduino, "", capture()).await;
    assert_eq!(s, StatusCode::OK);

    // A capture into the meter's stream, or a log into the Arduino's, is a conflict
    // that stores nothing; a file without a header names what it lacks.
    let (s, problem) = app.post_samples(&admin, meter, "", capture()).await;
    assert_eq!(s, StatusCode::CONFLICT, "{problem}");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("logged-values"),
        "{problem}"
    );
    let (s, problem) = post_log(&app, &admin, arduino, meter_csv(30)).await;
    assert_eq!(s, StatusCode::CONFLICT, "{problem}");
    let (s, problem) = post_log(&app, &admin, meter, b"just,some\n1,2\n".to_vec()).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["field"], "file", "{problem}");

    // The export with one damaged row: 29 stored, the damaged line named.
    let mut export = String::from_utf8(meter_csv(30)).unwrap();
    export = export.replacen("10:00:12;0,200", "10:00:12;0,2oo", 1);
    let (s, summary) = post_log(&app, &admin, meter, export.into_bytes()).await;
    assert_eq!(s, StatusCode::CREATED, "{summary}");
    assert_eq!(summary["stored"], 29, "{summary}");
    let log = &summary["log"];
    assert_eq!(log["decimal_comma"], true);
    assert_eq!(log["separator"], ";");
    assert_eq!(log["header_line"], 5);
    assert_eq!(log["rejected_count"], 1);
    assert_eq!(log["rejected"][0]["line"], 18, "{log}");
    assert_eq!(log["started_at"], "2026-12-24T10:00:00.000");
    let roles: Vec<(&str, &str)> = log["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["role"].as_str().unwrap(),
                c["axis"].as_str().unwrap_or(""),
            )
        })
        .collect();
    assert_eq!(
        roles,
        [
            ("time", ""),
            ("a_w", "x"),
            ("a_w", "y"),
            ("a_w", "z"),
            ("vdv", "z"),
            ("peak", "z"),
            ("ignored", "")
        ]
    );
    let (s, again) = post_log(&app, &admin, meter, meter_csv(30)).await;
    assert_eq!(s, StatusCode::CONFLICT, "a second log: {again}");

    // Downloaded as stored: JSON and CSV.
    let (s, stored) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{meter}/logged-values"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    let intervals = stored["intervals"].as_array().unwrap();
    assert_eq!(intervals.len(), 29);
    assert_eq!(f(&intervals[11]["t_s"]), 11.0);
    assert_eq!(
        f(&intervals[11]["duration_s"]),
        1.0,
        "a missing row is a gap"
    );
    assert_eq!(
        f(&intervals[12]["t_s"]),
        13.0,
        "the rejected row's second is missing, not shifted"
    );
    let z13 = f(&intervals[12]["a_w_m_s2"][2]);
    assert!(
        (z13 - second_a_w(OFFSET_S + 13.0) / GAIN).abs() < 1e-4,
        "{z13}"
    );
    assert!(intervals[0]["mtvv_m_s2"][2].is_null());
    let csv = Client::new()
        .get(app.url(&format!("/api/v1/streams/{meter}/logged-values?format=csv")))
        .bearer_auth(&admin)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(csv.starts_with("t_s,duration_s,a_w_x_m_s2,"), "{csv}");
    assert_eq!(csv.lines().count(), 30);

    // The comparison: the offset found, the Arduino 5 % above the meter, the
    // Bland–Altman bias and limits those of the intervals' known values.
    let (s, doc) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/agreement/logged?test={arduino}&reference={meter}&axis=z"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    let z = &doc["axes"]["z"];
    // Within Wh's delay at 16 Hz (the test's meter values are of the unweighted tone,
    // which the weighted one lags by a few ms; a meter's own are as late as ours).
    assert!((f(&z["offset_s"]) - OFFSET_S).abs() <= 0.015, "{z}");
    assert_eq!(z["aligned_by"], "cross-correlation");
    assert_eq!(z["intervals"], 29);
    let ratio = f(&z["a_w_ratio"]);
    assert!((ratio - GAIN).abs() < 0.01 * GAIN, "a_w ratio {ratio}");
    let differences: Vec<f64> = (0..30)
        .filter(|i| *i != 12)
        .map(|i| second_a_w(OFFSET_S + i as f64) * (1.0 - 1.0 / GAIN))
        .collect();
    let bias = differences.iter().sum::<f64>() / 29.0;
    let sd = (differences.iter().map(|d| (d - bias).powi(2)).sum::<f64>() / 28.0).sqrt();
    let (got_bias, got_sd) = (f(&z["bias_m_s2"]), f(&z["sd_m_s2"]));
    assert!(
        (got_bias - bias).abs() < 0.03 * bias,
        "bias {got_bias} vs {bias}"
    );
    assert!((got_sd - sd).abs() < 0.01 + 0.2 * sd, "sd {got_sd} vs {sd}");
    let metric = |name: &str| {
        z["metrics"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["metric"] == name)
            .unwrap_or_else(|| panic!("no {name} in {z}"))
            .clone()
    };
    assert!(
        (f(&metric("vdv")["ratio"]) - GAIN).abs() < 0.02 * GAIN,
        "{}",
        metric("vdv")
    );
    assert!(
        (f(&metric("peak")["ratio"]) - GAIN).abs() < 0.02 * GAIN,
        "{}",
        metric("peak")
    );
    assert!(
        z["metrics"]
            .as_array()
            .unwrap()
            .iter()
            .all(|m| m["metric"] != "mtvv")
    );

    // A given offset is used as given; the document names the axes the meter logged.
    let (s, given) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/agreement/logged?test={arduino}&reference={meter}&offset_s=5"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{given}");
    assert_eq!(given["axes"]["z"]["aligned_by"], "given");
    assert_eq!(
        given["axes"]
            .as_object()
            .unwrap()
            .keys()
            .collect::<Vec<_>>(),
        ["x", "y", "z"]
    );
    // The meter's stream is not a sensor's: the sensor comparison and the exposure say so.
    let (s, problem) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/agreement?test={arduino}&reference={meter}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("agreement/logged"),
        "{problem}"
    );
    let (s, problem) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/sessions/{session}/agreement/logged?test={arduino}&reference={arduino}"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["field"], "reference");
}

on_both_backends!(a_meter_log_beside_the_arduino);
