//! Uploading captures and reading samples back; the stored size of an hour.

use reqwest::{Method, StatusCode};
use serde_json::{Value, json};

use crate::helpers::{Backend, TestApp, floats};
use crate::on_both_backends;

fn fixture(name: &str) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/serial")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

async fn upload(
    app: &TestApp,
    token: &str,
    stream: i64,
    query: &str,
    body: Vec<u8>,
) -> (StatusCode, Value) {
    let r = reqwest::Client::new()
        .post(app.url(&format!("/api/v1/streams/{stream}/samples{query}")))
        .bearer_auth(token)
        .header("content-type", "text/plain")
        .body(body)
        .send()
        .await
        .unwrap();
    let status = r.status();
    (status, r.json().await.unwrap_or(Value::Null))
}

async fn uploads_parse_store_and_read_back(app: TestApp) {
    let admin = app.admin_token().await;
    let capture = fixture("adafruit_sensortest_400hz_500000.txt");
    let stream = app.new_stream(&admin, "elbow", 400.0).await;

    // Preview: parsed and reported, nothing stored.
    let (s, preview) = upload(
        &app,
        &admin,
        stream,
        "?format=auto&dry_run=true",
        capture.clone(),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{preview}");
    assert_eq!(preview["stored"], false);
    assert_eq!(preview["format"], "adafruit_sensortest");
    assert_eq!(preview["accepted"], 3798, "fixtures.json: sample_count");
    assert_eq!(
        preview["rejected"].as_array().unwrap().len(),
        11,
        "fixtures.json: 11 rejected lines (the banner)"
    );
    assert_eq!(preview["rejected"][0]["line"], 1);
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 0, "a dry run stores nothing");

    let (s, summary) = upload(&app, &admin, stream, "", capture.clone()).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(summary["stored"], true);
    let rate = summary["sample_rate_hz"].as_f64().unwrap();
    assert!((rate - 400.0).abs() < 1.0, "{rate}");
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 3798);

    // What is read back is what the parser produced (lossless on the 0.01 m/s² grid).
    let mut parser = server::ingest::parse::Parser::new(server::ingest::parse::ParseOptions {
        nominal_rate: analysis::units::SampleRate::new(400.0).ok(),
        ..Default::default()
    });
    parser.feed(&capture);
    let parsed = parser.finish();
    let (s, samples) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}/samples?format=json"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    let x: Vec<f64> = floats(&samples["x_m_s2"]);
    assert_eq!(x.len(), 3798);
    assert!(
        x == parsed.samples.x_m_s2,
        "stored values equal the parsed ones, bit for bit"
    );
    assert_eq!(x[0], 3.22, "fixtures.json: first valid sample");
    assert_eq!(
        *x.last().unwrap(),
        -2.90,
        "fixtures.json: last valid sample"
    );

    // A window, decimated.
    let (_, window) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}/samples?from_s=1&to_s=2"),
            None,
        )
        .await;
    let t: Vec<f64> = floats(&window["t_s"]);
    assert!(
        t.iter().all(|t| (1.0..=2.0).contains(t)) && t.len() >= 395 && t.len() <= 402,
        "{} samples",
        t.len()
    );
    let (_, small) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}/samples?max_points=100"),
            None,
        )
        .await;
    let sx: Vec<f64> = floats(&small["x_m_s2"]);
    assert!(sx.len() <= 100);
    let max = x.iter().cloned().fold(f64::MIN, f64::max);
    assert!(sx.contains(&max), "the peak survives decimation");

    // CSV and NPY.
    let csv = reqwest::Client::new()
        .get(app.url(&format!("/api/v1/streams/{stream}/samples?format=csv")))
        .bearer_auth(&admin)
        .send()
        .await
        .unwrap();
    assert_eq!(csv.headers()["content-type"], "text/csv; charset=utf-8");
    let text = csv.text().await.unwrap();
    assert!(text.starts_with("t_s,x_m_s2,y_m_s2,z_m_s2\n"));
    assert_eq!(text.lines().count(), 3799);
    let npy = reqwest::Client::new()
        .get(app.url(&format!("/api/v1/streams/{stream}/samples?format=npy")))
        .bearer_auth(&admin)
        .send()
        .await
        .unwrap();
    let bytes = npy.bytes().await.unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!(bytes.len(), 10 + header_len + 3798 * 4 * 8);

    // A second capture into the same stream is refused, and changes nothing.
    let (s, problem) = upload(
        &app,
        &admin,
        stream,
        "",
        fixture("plotter_xyz_400hz_115200.txt"),
    )
    .await;
    assert_eq!(s, StatusCode::CONFLICT, "{problem}");
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 3798);
}
on_both_backends!(uploads_parse_store_and_read_back);

async fn multipart_upload_of_csv(app: TestApp) {
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "knee", 400.0).await;
    let form = reqwest::multipart::Form::new().part(
        "file",
        reqwest::multipart::Part::bytes(fixture("csv_t_ms_xyz_400hz_115200.csv"))
            .file_name("knee.csv"),
    );
    let r = reqwest::Client::new()
        .post(app.url(&format!("/api/v1/streams/{stream}/samples?format=auto")))
        .bearer_auth(&admin)
        .multipart(form)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let summary: Value = r.json().await.unwrap();
    assert_eq!(summary["format"], "csv");
    assert_eq!(summary["accepted"], 3995, "fixtures.json");
    assert_eq!(summary["rejected"][0]["reason"], "csv_header");
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 3995);
}
on_both_backends!(multipart_upload_of_csv);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_upload_is_refused_and_stores_nothing() {
    let app = TestApp::spawn_with(Backend::Sqlite, |c| c.max_upload_bytes = 10_000)
        .await
        .unwrap();
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "drill", 400.0).await;
    let (s, problem) = upload(
        &app,
        &admin,
        stream,
        "",
        fixture("adafruit_sensortest_400hz_500000.txt"),
    )
    .await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(problem["code"], "payload_too_large");
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 0);
}

/// One hour of 1 kHz three-axis ADXL345 data (simulated drill at the elbow) stored and
/// read back exactly; prints the stored size (README figure).
async fn one_hour_at_1khz_is_a_few_megabytes(app: TestApp) {
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 1000.0).await;
    let block = server::scenario::simulate(
        server::scenario::Scenario::DrillEmpty,
        server::scenario::Placement::Elbow,
        1000.0,
        3600.0,
        7,
    )
    .expect("simulate");
    assert_eq!(block.len(), 3_600_000);
    let stored =
        server::samples::append(&app.db, stream, &block, server::scenario::ADXL345_LSB_M_S2)
            .await
            .expect("append");
    assert_eq!(stored, 3_600_000);
    let bytes = server::db::samples::stored_bytes(&app.db, stream)
        .await
        .unwrap();
    let raw = 3_600_000 * 4 * 8;
    println!(
        "STORED SIZE: one hour, 1 kHz, 3 axes ({:?}): {:.2} MB encoded vs {:.1} MB as f64 columns ({:.1}x)",
        app.db.backend(),
        bytes as f64 / 1e6,
        raw as f64 / 1e6,
        raw as f64 / bytes as f64
    );
    // Strong broadband drill vibration at the elbow is the worst case; a quiet channel is far smaller
    // (`an_hour_at_rest_is_small`).
    assert!(bytes < 16_000_000, "{bytes} bytes");
    let back = server::samples::read(&app.db, stream, None, None)
        .await
        .unwrap();
    assert_eq!(back.len(), block.len());
    assert!(
        back.x_m_s2 == block.x_m_s2 && back.y_m_s2 == block.y_m_s2 && back.z_m_s2 == block.z_m_s2,
        "lossless on the count grid"
    );
    let max_dt = back
        .t_s
        .iter()
        .zip(&block.t_s)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(max_dt <= 0.5e-6, "times within 0.5 µs, got {max_dt}");
    let window = server::samples::read(&app.db, stream, Some(1800.0), Some(1801.0))
        .await
        .unwrap();
    assert_eq!(window.len(), 1001, "a one-second window (inclusive ends)");
    assert_eq!(window.x_m_s2[0], block.x_m_s2[1_800_000]);
}
on_both_backends!(one_hour_at_1khz_is_a_few_megabytes);

/// The stored size of an hour of a quiet channel (sensor at rest: gravity and noise).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_hour_at_rest_is_small() {
    let app = TestApp::spawn(Backend::Sqlite).await.unwrap();
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "knee", 1000.0).await;
    let block = server::scenario::simulate(
        server::scenario::Scenario::AtRest,
        server::scenario::Placement::Knee,
        1000.0,
        3600.0,
        7,
    )
    .unwrap();
    server::samples::append(&app.db, stream, &block, server::scenario::ADXL345_LSB_M_S2)
        .await
        .unwrap();
    let bytes = server::db::samples::stored_bytes(&app.db, stream)
        .await
        .unwrap();
    println!(
        "STORED SIZE: one hour, 1 kHz, 3 axes, sensor at rest: {:.2} MB",
        bytes as f64 / 1e6
    );
    assert!(bytes < 8_000_000, "{bytes} bytes");
}

/// A preview needs no stream and leaves nothing behind: `POST /captures/preview`
/// answers the upload summary of the capture at the rate asked (rejected lines
/// included), creates no stream and stores no sample; a bad rate names its field,
/// and a stream's upload takes its rate from the stream, not the query.
async fn a_preview_creates_nothing(app: TestApp) {
    let admin = app.admin_token().await;
    let session = app.new_session(&admin, "preview").await;
    let mut capture = String::from("garbage first line\nt_s,x_m_s2,y_m_s2,z_m_s2\n");
    for k in 0..2000 {
        let t = k as f64 / 500.0;
        capture.push_str(&format!("{t:.4},{:.4},0.0,9.81\n", (t * 100.0).sin()));
    }
    let (s, summary) = app
        .post_body(
            &admin,
            "/api/v1/captures/preview?sample_rate_hz=500",
            capture.clone().into_bytes(),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{summary}");
    assert_eq!(summary["accepted"], 2000, "{summary}");
    assert_eq!(summary["stored"], false);
    assert!(
        (summary["sample_rate_hz"].as_f64().unwrap() - 500.0).abs() < 0.5,
        "{summary}"
    );
    assert!(
        summary["rejected_count"].as_u64().unwrap() >= 1,
        "{summary}"
    );
    let (_, streams) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session}/streams"),
            None,
        )
        .await;
    assert_eq!(streams.as_array().map(Vec::len), Some(0), "{streams}");
    for bad in ["0", "-4", "1e9", "abc"] {
        let (s, e) = app
            .post_body(
                &admin,
                &format!("/api/v1/captures/preview?sample_rate_hz={bad}"),
                capture.clone().into_bytes(),
            )
            .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {e}");
        assert_eq!(e["field"], "sample_rate_hz", "{bad}: {e}");
    }
    let stream = app
        .create(
            &admin,
            &format!("/api/v1/sessions/{session}/streams"),
            json!({"placement": "handle", "sample_rate_hz": 500}),
        )
        .await;
    let (s, e) = app
        .post_samples(&admin, stream, "sample_rate_hz=400", capture.into_bytes())
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
    assert_eq!(e["field"], "sample_rate_hz");
}
on_both_backends!(a_preview_creates_nothing);
