//! Analyses through the API: exposure (stored and served again), spectrum, bands,
//! transmissibility, the daily builder against HSE's worked example, and models.

use reqwest::{Method, StatusCode};
use serde_json::json;

use crate::helpers::TestApp;
use crate::on_both_backends;

/// `GET /streams/{id}/exposure?kind=hand-arm&exposure_hours=2`, answered 200.
async fn hand_arm_2h(app: &TestApp, token: &str, id: i64) -> serde_json::Value {
    let (s, doc) = app
        .call(
            Some(token),
            Method::GET,
            &format!("/api/v1/streams/{id}/exposure?kind=hand-arm&exposure_hours=2"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    doc
}

async fn analyses_of_a_drill_session(app: TestApp) {
    let admin = app.admin_token().await;
    let session_id = app.new_session(&admin, "analyses").await;
    let mut ids = Vec::new();
    for (placement, sim) in [
        ("drill", server::scenario::Placement::Drill),
        ("elbow", server::scenario::Placement::Elbow),
    ] {
        let (_, stream) = app
            .call(
                Some(&admin),
                Method::POST,
                &format!("/api/v1/sessions/{session_id}/streams"),
                Some(json!({"placement": placement, "sample_rate_hz": 1000})),
            )
            .await;
        let id = stream["id"].as_i64().unwrap();
        let block = server::scenario::simulate(
            server::scenario::Scenario::DrillEmpty,
            sim,
            1000.0,
            20.0,
            42,
        )
        .unwrap();
        server::samples::append(&app.db, id, &block, server::scenario::ADXL345_LSB_M_S2)
            .await
            .unwrap();
        ids.push(id);
    }
    let (drill, elbow) = (ids[0], ids[1]);

    let doc = hand_arm_2h(&app, &admin, elbow).await;
    for field in [
        "kind",
        "sample_rate_hz",
        "duration_s",
        "samples",
        "axes",
        "a_hv_m_s2",
        "daily",
        "warnings",
        "method",
    ] {
        assert!(!doc[field].is_null(), "the exposure document has {field}");
    }
    assert_eq!(doc["kind"], "hand-arm");
    assert_eq!(doc["samples"], 20_000);
    let a_hv = doc["a_hv_m_s2"].as_f64().unwrap();
    let axes: Vec<f64> = ["x", "y", "z"]
        .iter()
        .map(|a| doc["axes"][a]["weighted_rms_m_s2"].as_f64().unwrap())
        .collect();
    assert!(
        (a_hv - (axes[0].powi(2) + axes[1].powi(2) + axes[2].powi(2)).sqrt()).abs() < 1e-9 * a_hv,
        "a_hv is the vector sum"
    );
    let a8 = doc["daily"]["a8_m_s2"].as_f64().unwrap();
    assert!(
        (a8 - a_hv * (2.0f64 / 8.0).sqrt()).abs() < 1e-9 * a8,
        "A(8) = a_hv √(T/8)"
    );
    assert_eq!(doc["method"]["software_version"], env!("CARGO_PKG_VERSION"));

    // Asked again: served from the store, not recomputed.
    let before = metric(&app, "vibrolab_analyses_computed_total").await;
    let again = hand_arm_2h(&app, &admin, elbow).await;
    assert_eq!(again, doc);
    assert_eq!(
        metric(&app, "vibrolab_analyses_computed_total").await,
        before,
        "served from the stored result"
    );
    let (_, wb) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{elbow}/exposure?kind=whole-body"),
            None,
        )
        .await;
    assert_eq!(wb["axes"]["z"]["weighting"], "Wk");
    assert_eq!(wb["axes"]["x"]["k"], 1.4);
    assert_eq!(
        metric(&app, "vibrolab_analyses_computed_total").await,
        before + 1,
        "other parameters, another computation"
    );

    // The cache key is the content digest kept at ingest: it names exactly the stored
    // chunks, and finding a stored result reads none of them.
    let digest_of_chunks = |chunks: Vec<server::db::samples::StoredChunk>| {
        server::store::ContentDigest::of(chunks.iter().map(|c| c.payload.as_slice()))
    };
    let chunks = server::db::samples::chunks(&app.db, elbow, None, None)
        .await
        .unwrap();
    let (kept, read) = server::db::streams::content(&app.db, elbow).await.unwrap();
    assert!(
        read.is_none(),
        "the digest was kept at ingest: no chunk read"
    );
    assert_eq!(kept, digest_of_chunks(chunks));
    // A stream stored before the digest existed gets it from its chunks, the same one:
    // its stored results are still found.
    app.execute_sql(&format!(
        "update streams set content_digest = null, content_chunks = null where id = {elbow}"
    ))
    .await;
    let legacy = hand_arm_2h(&app, &admin, elbow).await;
    assert_eq!(legacy, doc);
    assert_eq!(
        metric(&app, "vibrolab_analyses_computed_total").await,
        before + 1,
        "the digest computed from the chunks finds the stored result"
    );
    let (recorded, read) = server::db::streams::content(&app.db, elbow).await.unwrap();
    assert!(read.is_none(), "recorded on first use");
    assert_eq!(recorded, kept);
    // More samples: another identity, another computation, on every sample.
    let mut more = server::scenario::simulate(
        server::scenario::Scenario::DrillEmpty,
        server::scenario::Placement::Elbow,
        1000.0,
        2.0,
        7,
    )
    .unwrap();
    for t in &mut more.t_s {
        *t += 20.0;
    }
    server::samples::append(&app.db, elbow, &more, server::scenario::ADXL345_LSB_M_S2)
        .await
        .unwrap();
    let grown = hand_arm_2h(&app, &admin, elbow).await;
    assert_eq!(grown["samples"], 22_000, "{grown}");
    assert_eq!(
        metric(&app, "vibrolab_analyses_computed_total").await,
        before + 2,
        "appended samples are a new input"
    );
    let chunks = server::db::samples::chunks(&app.db, elbow, None, None)
        .await
        .unwrap();
    let (advanced, _) = server::db::streams::content(&app.db, elbow).await.unwrap();
    assert_eq!(advanced, digest_of_chunks(chunks));
    assert!(advanced.chunks() > kept.chunks());

    let (s, spectrum) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{drill}/spectrum?segment_len=2048&peaks=3"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{spectrum}");
    assert_eq!(
        spectrum["x"]["frequency_hz"].as_array().unwrap().len(),
        1025
    );
    assert_eq!(spectrum["x"]["peaks"].as_array().unwrap().len(), 3);
    // The spectrogram of x, capped at 4 columns: 18 Welch segments of 2048 at half
    // overlap in 20 000 samples, 5 to a column (5, 5, 5, 3); its columns weighted by
    // their segments average to the spectrum's Welch PSD.
    let (s, sg) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{drill}/spectrogram?axis=x&segment_len=2048&max_columns=4"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{sg}");
    assert_eq!(sg["segments_per_column"], 5);
    let columns: Vec<Vec<f64>> = sg["psd_m2_s4_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            c.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(columns.len(), 4);
    let welch = spectrum["x"]["psd_m2_s4_hz"].as_array().unwrap();
    for (k, w) in welch.iter().enumerate() {
        let w = w.as_f64().unwrap();
        let mean =
            (5.0 * (columns[0][k] + columns[1][k] + columns[2][k]) + 3.0 * columns[3][k]) / 18.0;
        assert!(
            (mean - w).abs() <= 1e-9 * w.abs().max(1e-12),
            "bin {k}: {mean} vs {w}"
        );
    }
    for bad in ["axis=w", "max_columns=0", "segment_len=8192"] {
        let (s, problem) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{drill}/spectrogram?{bad}"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {problem}");
        assert_eq!(
            problem["field"],
            bad.split('=').next().unwrap(),
            "{problem}"
        );
    }
    let (s, bands) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{drill}/third-octave?min_hz=10&max_hz=400"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{bands}");
    assert!(!bands["z"]["bands"].as_array().unwrap().is_empty());
    assert!(
        bands["weighted"].is_null(),
        "weighted only when a kind is asked"
    );
    // Weighted band by band (Wh on every axis for hand-arm), each band its r.m.s. times
    // the factor at its centre; the bands summed give the time-domain a_hw of the
    // exposure document to 2 % (measured 0.4–0.7 %): a Welch estimate over ideal bands
    // of 1–400 Hz against the filter, the drill's energy lying inside those bands.
    let (s, weighted) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{drill}/third-octave?min_hz=1&max_hz=400&kind=hand-arm"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{weighted}");
    let (s, exposure) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{drill}/exposure?kind=hand-arm"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{exposure}");
    for axis in ["x", "y", "z"] {
        let w = &weighted["weighted"][axis];
        assert_eq!(w["weighting"], "Wh");
        let plain = weighted[axis]["bands"].as_array().unwrap();
        for (band, level) in w["bands"].as_array().unwrap().iter().zip(plain) {
            let expected = band["weighting_factor"].as_f64().unwrap()
                * level["band_rms_m_s2"].as_f64().unwrap();
            assert!(
                (band["weighted_rms_m_s2"].as_f64().unwrap() - expected).abs()
                    <= 1e-12 * expected.max(1e-12)
            );
        }
        let band_sum = w["weighted_total_rms_m_s2"].as_f64().unwrap();
        let time_domain = exposure["axes"][axis]["weighted_rms_m_s2"]
            .as_f64()
            .unwrap();
        assert!(
            (band_sum / time_domain - 1.0).abs() < 0.02,
            "{axis}: band sum {band_sum} vs time domain {time_domain}"
        );
    }

    let (s, t) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/sessions/{session_id}/transmissibility?input={drill}&output={elbow}&axis=x"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{t}");
    let n = t["frequency_hz"].as_array().unwrap().len();
    assert_eq!(t["magnitude"].as_array().unwrap().len(), n);
    assert!(
        t["coherence"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| (0.0..=1.0 + 1e-9).contains(&c.as_f64().unwrap()))
    );
    let (s, problem) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session_id}/transmissibility?input={drill}&output=999999"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(problem["field"], "output");

    // Model against measurement: natural frequency beside the nearest measured peak, and the
    // model transmissibility over the measured H1 (drill → elbow) with coherence.
    let (s, cmp) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/models/compare",
            Some(json!({"model": {"template": "sdof", "parameters": {}}, "stream_id": elbow, "input_stream_id": drill, "axis": "x", "segment_len": 1024})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{cmp}");
    let mode = &cmp["modes"][0];
    let d = mode["difference_hz"].as_f64().unwrap();
    assert!(
        (mode["nearest_peak_hz"].as_f64().unwrap() - mode["frequency_hz"].as_f64().unwrap() - d)
            .abs()
            < 1e-9
    );
    let peaks: Vec<f64> = cmp["measured_peaks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["frequency_hz"].as_f64().unwrap())
        .collect();
    assert!(
        peaks
            .iter()
            .all(|p| (p - mode["frequency_hz"].as_f64().unwrap()).abs() >= d.abs() - 1e-9),
        "the nearest peak is the nearest"
    );
    let t = &cmp["transmissibility"];
    let n = t["frequency_hz"].as_array().unwrap().len();
    assert!(n > 100);
    assert_eq!(t["model_magnitude"].as_array().unwrap().len(), n);
    assert_eq!(t["measured_magnitude"].as_array().unwrap().len(), n);
    assert_eq!(t["coherence"].as_array().unwrap().len(), n);
    // A segment as long as the output: the overlay takes the samples the two share
    // (a few fewer than 20 000: none is interpolated within 16 samples of the
    // output's ends), as one Welch segment.
    let (s, long) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/models/compare",
            Some(json!({"model": {"template": "sdof", "parameters": {}}, "stream_id": elbow, "input_stream_id": drill, "axis": "x", "segment_len": 20_000})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{long}");
    let bins = long["transmissibility"]["frequency_hz"]
        .as_array()
        .unwrap()
        .len();
    assert!((9_900..10_000).contains(&bins), "{bins} bins");

    // Daily exposure: HSE worked figures (INDG175: 5 m/s² for 3 h is 150 points) plus a measured stream.
    let (s, day) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/exposure/daily",
            Some(json!({"kind": "hand-arm", "tasks": [{"name": "breaker", "a_hv_m_s2": 5.0, "duration_h": 3}, {"name": "drill", "stream_id": elbow, "duration_h": 1}]})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{day}");
    assert!((day["partials"][0]["points"].as_f64().unwrap() - 150.0).abs() < 1e-9);
    assert!(
        (day["partials"][0]["a8_m_s2"].as_f64().unwrap() - 5.0 * (3.0f64 / 8.0).sqrt()).abs()
            < 1e-9
    );
    let (s, problem) = app
        .call(Some(&admin), Method::POST, "/api/v1/exposure/daily", Some(json!({"kind": "hand-arm", "tasks": [{"name": "x", "a_hv_m_s2": -1, "duration_h": 1}]})))
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(problem["field"], "tasks[0].a_hv_m_s2");

    // Whole-body: each axis over the tasks, then the highest (Directive Annex B.1).
    // Two 4-h tasks: z = √((0.3²·4 + 0.7²·4)/8) = 0.538516 m/s²; each task's highest
    // k·a_w first (the older one-value form) gives 0.70.
    let daily = |body: serde_json::Value| {
        app.call(
            Some(&admin),
            Method::POST,
            "/api/v1/exposure/daily",
            Some(body),
        )
    };
    let (s, day) = daily(json!({"kind": "whole-body", "tasks": [
        {"name": "road", "a_w_m_s2": {"x": 0.5, "y": 0.2, "z": 0.3}, "duration_h": 4},
        {"name": "track", "a_w_m_s2": {"x": 0.2, "y": 0.2, "z": 0.7}, "duration_h": 4,
         "vdv_m_s1_75": {"x": 1.0, "y": 1.0, "z": 8.0}, "vdv_measured_s": 3600}]}))
    .await;
    assert_eq!(s, StatusCode::OK, "{day}");
    assert!(
        (day["a8_m_s2"].as_f64().unwrap() - 0.29f64.sqrt()).abs() < 1e-12,
        "{day}"
    );
    assert_eq!(day["dominant_axis"], "z");
    assert_eq!(day["status"], "above_action_value");
    assert!((day["axes"]["x"]["a8_m_s2"].as_f64().unwrap() - 1.4 * 0.145f64.sqrt()).abs() < 1e-12);
    assert!(day["vdv_m_s1_75"].is_null(), "one task has no VDV: {day}");
    assert!(
        (day["partials"][1]["vdv_m_s1_75"]["z"].as_f64().unwrap() - 8.0 * 4f64.powf(0.25)).abs()
            < 1e-12
    );
    let (s, legacy) = daily(json!({"kind": "whole-body", "tasks": [
        {"name": "road", "a_hv_m_s2": 0.7, "duration_h": 4},
        {"name": "track", "a_hv_m_s2": 0.7, "duration_h": 4}]}))
    .await;
    assert_eq!(s, StatusCode::OK, "{legacy}");
    assert!((legacy["a8_m_s2"].as_f64().unwrap() - 0.7).abs() < 1e-12);
    // A value on no axis cannot join an axis's sum; hand-arm tasks have no axes.
    for (body, field) in [
        (
            json!({"kind": "whole-body", "tasks": [
            {"name": "road", "a_w_m_s2": {"x": 0.5, "y": 0.2, "z": 0.3}, "duration_h": 4},
            {"name": "track", "a_hv_m_s2": 0.7, "duration_h": 4}]}),
            "tasks[1].a_hv_m_s2",
        ),
        (
            json!({"kind": "hand-arm", "tasks": [
            {"name": "drill", "a_w_m_s2": {"x": 0.5, "y": 0.2, "z": 0.3}, "duration_h": 4}]}),
            "tasks[0].a_w_m_s2",
        ),
        (
            json!({"kind": "whole-body", "tasks": [
            {"name": "road", "a_w_m_s2": {"x": 0.5, "y": -0.2, "z": 0.3}, "duration_h": 4}]}),
            "tasks[0].a_w_m_s2.y",
        ),
        (
            json!({"kind": "whole-body", "tasks": [
            {"name": "road", "a_w_m_s2": {"x": 0.5, "y": 0.2, "z": 0.3}, "duration_h": 4,
             "vdv_m_s1_75": {"x": 1, "y": 1, "z": 1}}]}),
            "tasks[0].vdv_measured_s",
        ),
    ] {
        let (s, problem) = daily(body).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
        assert_eq!(problem["field"], field, "{problem}");
    }
    // A measured stream gives each axis's a_w and its VDV over the stream's duration,
    // as its own whole-body exposure document states them.
    let (s, doc) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{elbow}/exposure?kind=whole-body&exposure_hours=2"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    let (s, day) = daily(json!({"kind": "whole-body", "tasks": [{"name": "ride", "stream_id": elbow, "duration_h": 2}]})).await;
    assert_eq!(s, StatusCode::OK, "{day}");
    for axis in ["x", "y", "z"] {
        let a_w = doc["axes"][axis]["weighted_rms_m_s2"].as_f64().unwrap();
        let k = doc["axes"][axis]["k"].as_f64().unwrap();
        let expected = k * a_w * (2.0f64 / 8.0).sqrt();
        let got = day["axes"][axis]["a8_m_s2"].as_f64().unwrap();
        assert!(
            (got - expected).abs() <= 1e-12 * expected.max(1e-12),
            "{axis}: {got} vs {expected}"
        );
    }
    assert!(
        (day["a8_m_s2"].as_f64().unwrap() - doc["daily"]["a8_m_s2"].as_f64().unwrap()).abs()
            < 1e-12,
        "one task's day is the stream's own A(8): {day} vs {}",
        doc["daily"]
    );
    assert!(day["vdv_m_s1_75"].as_f64().is_some(), "{day}");
}
on_both_backends!(analyses_of_a_drill_session);

pub(crate) async fn metric(app: &TestApp, name: &str) -> u64 {
    let text = reqwest::get(app.url("/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{name} ")))
        .and_then(|v| v.trim().parse().ok())
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn models_solve_templates_and_reject_bad_mass_matrices() {
    let app = TestApp::spawn(crate::helpers::Backend::Sqlite)
        .await
        .unwrap();
    let token = app.admin_token().await;
    // The thesis's knee pulsation equation for subject A (domain.md §4): p1 = 7.74089, p2 = 10.0018 rad/s.
    let (s, doc) = app
        .call(Some(&token), Method::POST, "/api/v1/models/solve", Some(json!({"mass": [[3.638, 1.271], [1.271, 0.863]], "stiffness": [[244.127, 66.302], [66.302, 55.431]]})))
        .await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    let p1 = doc["modes"][0]["omega_rad_s"].as_f64().unwrap();
    let p2 = doc["modes"][1]["omega_rad_s"].as_f64().unwrap();
    assert!(
        (p1 - 7.74089).abs() < 5e-5 && (p2 - 10.0018).abs() < 5e-4,
        "{p1} {p2}"
    );
    assert!(
        (doc["modes"][0]["frequency_hz"].as_f64().unwrap() - p1 / std::f64::consts::TAU).abs()
            < 1e-12
    );
    // Eq. 4.18 as printed: not positive definite, named.
    let (s, problem) = app
        .call(Some(&token), Method::POST, "/api/v1/models/solve", Some(json!({"mass": [[4.0 / 3.0, 1.0], [1.0, 1.0 / 3.0]], "stiffness": [[2.0, 0.25], [0.25, 1.0]]})))
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(problem["field"], "mass");
    let (s, templates) = app
        .call(Some(&token), Method::GET, "/api/v1/models/templates", None)
        .await;
    assert_eq!(s, StatusCode::OK);
    let names: Vec<&str> = templates
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|t| t["template"].as_str())
        .collect();
    for t in [
        "sdof",
        "elbow_2dof",
        "knee_double_pendulum",
        "double_pendulum_equal_bars",
        "chain",
    ] {
        assert!(names.contains(&t), "{t} in {names:?}");
    }
    let (s, knee) = app
        .call(
            Some(&token),
            Method::POST,
            "/api/v1/models/solve",
            Some(json!({"template": "knee_double_pendulum", "parameters": {}})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{knee}");
    assert_eq!(knee["modes"].as_array().unwrap().len(), 2);
    let (s, frf) = app
        .call(Some(&token), Method::POST, "/api/v1/models/frf", Some(json!({"model": {"template": "sdof", "parameters": {}}, "frequencies": {"start_hz": 0.5, "stop_hz": 50, "points": 200, "spacing": "logarithmic"}})))
        .await;
    assert_eq!(s, StatusCode::OK, "{frf}");
}

#[test]
fn modal_cli_solves_and_rejects_like_the_api() {
    let dir = std::env::temp_dir().join(format!("vibrolab_modal_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("knee.json");
    std::fs::write(&good, r#"{"mass": [[3.638, 1.271], [1.271, 0.863]], "stiffness": [[244.127, 66.302], [66.302, 55.431]]}"#).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
        .arg("modal")
        .arg(&good)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((doc["modes"][0]["omega_rad_s"].as_f64().unwrap() - 7.74089).abs() < 5e-5);
    let bad = dir.join("bad.json");
    std::fs::write(
        &bad,
        r#"{"mass": [[1.3333333, 1.0], [1.0, 0.3333333]], "stiffness": [[2, 0.25], [0.25, 1]]}"#,
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
        .arg("modal")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not positive definite"));
}

#[test]
fn analyze_cli_prints_the_exposure_document_of_a_shared_fixture() {
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/serial/csv_t_ms_xyz_400hz_115200.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
        .args(["analyze", "--json", "--exposure-hours", "2"])
        .arg(&fixture)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["kind"], "hand-arm");
    assert_eq!(doc["samples"], 3995, "fixtures.json sample_count");
    assert!((doc["sample_rate_hz"].as_f64().unwrap() - 400.0).abs() < 1.0);
    let warnings: Vec<&str> = doc["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w["code"].as_str())
        .collect();
    assert!(
        warnings.contains(&"sample_rate_indicative"),
        "400 Hz hand-arm results are flagged indicative: {warnings:?}"
    );
    // Plausible: a hand-held board's weighted r.m.s. is of the order of its raw r.m.s., not 0 nor 100×.
    let a_hv = doc["a_hv_m_s2"].as_f64().unwrap();
    assert!(a_hv > 0.1 && a_hv < 50.0, "{a_hv}");
}

/// A stored deck stream of a known signal: `z(t)` at 200 Hz for 300 s on x = y = 0.
async fn deck_stream(app: &TestApp, token: &str, session_id: i64, z: impl Fn(f64) -> f64) -> i64 {
    let (s, stream) = app
        .call(
            Some(token),
            Method::POST,
            &format!("/api/v1/sessions/{session_id}/streams"),
            Some(json!({"placement": "deck", "sample_rate_hz": 200})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{stream}");
    let id = stream["id"].as_i64().unwrap();
    let n = 60_000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 200.0).collect();
    let block = server::store::SampleBlock::new(
        t.clone(),
        vec![0.0; n],
        vec![0.0; n],
        t.iter().map(|&t| z(t)).collect(),
    )
    .unwrap();
    server::samples::append(&app.db, id, &block, 1e-6)
        .await
        .unwrap();
    id
}

/// MSDV_z and the shock events of stored deck streams, against answers worked by hand:
/// a 0.2 Hz sine of 0.5 m/s² on 1 g has MSDV_z = |Wf(0.2 Hz)| · A · √(T/2) with
/// |Wf(0.2 Hz)| = 0.992 010 (worked from ISO 8041-1's formulas in
/// `analysis/tests/motion_sickness.rs`); three 30 m/s² bumps at 100 s, 200 s and
/// 200.3 s are two events by default (z dominant, 6 × its a_w as threshold, the last
/// two closer than 0.5 s) and with a threshold given. Bad parameters name themselves.
async fn motion_sickness_and_shocks_of_a_deck(app: TestApp) {
    use std::f64::consts::{PI, TAU};
    let admin = app.admin_token().await;
    let g = analysis::units::STANDARD_GRAVITY_M_S2;
    let session_id = app.new_session(&admin, "swaying deck").await;
    let swaying = deck_stream(&app, &admin, session_id, |t| {
        g + 0.5 * (TAU * 0.2 * t).sin()
    })
    .await;
    let bump = |t: f64, at: f64| match t - at {
        d if (0.0..0.02).contains(&d) => 30.0 * (PI * d / 0.02).sin(),
        _ => 0.0,
    };
    let session_id = app.new_session(&admin, "hopping deck").await;
    let hopping = deck_stream(&app, &admin, session_id, move |t| {
        g + bump(t, 100.0) + bump(t, 200.0) + bump(t, 200.3)
    })
    .await;

    let (s, dose) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/streams/{swaying}/motion-sickness?exclude_start_s=30&exposure_hours=2"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{dose}");
    // 270 s counted = 54 whole periods.
    let expected = 0.992_010 * 0.5 * (270.0f64 / 2.0).sqrt();
    let msdv = dose["msdv_z_m_s1_5"].as_f64().unwrap();
    assert!(
        (msdv / expected - 1.0).abs() < 5e-3,
        "{msdv} vs {expected}: {dose}"
    );
    assert_eq!(dose["meets_minimum_duration"], true);
    let over_2h = dose["msdv_z_exposure_m_s1_5"].as_f64().unwrap();
    let counted = dose["counted_s"].as_f64().unwrap();
    assert!((over_2h / (msdv * (7200.0 / counted).sqrt()) - 1.0).abs() < 1e-9);
    let again = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/streams/{swaying}/motion-sickness?exclude_start_s=30&exposure_hours=2"
            ),
            None,
        )
        .await
        .1;
    assert_eq!(again, dose, "served again from the store");

    for query in ["", "?axis=z&threshold_m_s2=10"] {
        let (s, shocks) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{hopping}/shocks{query}"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::OK, "{shocks}");
        assert_eq!(
            shocks["kind"], "whole-body",
            "a deck is whole-body: {shocks}"
        );
        assert_eq!(shocks["axis"], "z");
        assert_eq!(shocks["count"], 2, "{query}: {shocks}");
        let starts: Vec<f64> = shocks["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["start_s"].as_f64().unwrap())
            .collect();
        assert!(
            (starts[0] - 100.0).abs() < 0.05 && (starts[1] - 200.0).abs() < 0.05,
            "{shocks}"
        );
        assert!(
            shocks["events_share_of_dose"].as_f64().unwrap() > 0.9,
            "{shocks}"
        );
    }
    // The session's report lists the two events and draws them, as the endpoint gives them.
    let hopping_session = session_id;
    let (s, report) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{hopping_session}/report?format=json"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{report}");
    let shocks = &report["streams"][0]["shocks"];
    assert!(
        shocks["summary"]
            .as_str()
            .unwrap()
            .starts_with("2 event(s) on z (Wk)"),
        "{shocks}"
    );
    assert_eq!(shocks["events"].as_array().unwrap().len(), 2, "{shocks}");
    assert_eq!(
        shocks["chart"]["start_s"].as_array().unwrap().len(),
        2,
        "{shocks}"
    );
    let (s, _, _, html) = crate::reports::get_bytes(
        &app,
        &admin,
        &format!("/api/v1/sessions/{hopping_session}/report?format=html"),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    let html = String::from_utf8(html).unwrap();
    assert!(
        html.contains("<h3>Shock events</h3>"),
        "the HTML lists the events"
    );
    assert!(html.contains("Shock events, z (Wk)"), "the HTML draws them");
    for (bad, field) in [
        ("axis=w", "axis"),
        ("threshold_m_s2=-1", "threshold_m_s2"),
        ("min_separation_s=100", "min_separation_s"),
        ("exclude_start_s=-2", "exclude_start_s"),
    ] {
        let (s, problem) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{hopping}/shocks?{bad}"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {problem}");
        assert!(problem.to_string().contains(field), "{bad}: {problem}");
    }
}
on_both_backends!(motion_sickness_and_shocks_of_a_deck);

/// The contributions of the budget worked by hand below: calibration 5 % and mounting
/// 10 % on the magnitude, 20 % on the exposure time (u_rel in A(8) = 0.15).
fn worked_budget() -> serde_json::Value {
    json!([
        {"source": "transducer_calibration", "influence": "magnitude", "relative_standard_uncertainty": 0.05},
        {"source": "mounting", "influence": "magnitude", "relative_standard_uncertainty": 0.10},
        {"source": "exposure_duration", "influence": "duration", "relative_standard_uncertainty": 0.20}
    ])
}

/// `POST /exposure/uncertainty` against a budget worked by hand (ISO 5349-2:2001
/// clause 7's combination): A(8) = 2.5 m/s² with calibration 5 % and mounting 10 % on
/// the magnitude and 20 % on the exposure time (sensitivity ½) gives
/// u_rel = √(0.05² + 0.10² + 0.10²) = 0.15, U = 2 · 0.15 · 2.5 = 0.75 m/s²: 1.75 … 3.25.
async fn uncertainty_of_a_daily_exposure(app: TestApp) {
    let admin = app.admin_token().await;
    let budget = worked_budget();
    let (s, u) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/exposure/uncertainty",
            Some(json!({"measurand": "a8", "value_m_s2": 2.5, "contributions": budget})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{u}");
    let close = |v: &serde_json::Value, x: f64| (v.as_f64().unwrap() - x).abs() < 1e-12;
    assert!(close(&u["relative_combined_uncertainty"], 0.15), "{u}");
    assert!(close(&u["expanded_uncertainty_m_s2"], 0.75), "{u}");
    assert!(
        close(&u["lower_m_s2"], 1.75) && close(&u["upper_m_s2"], 3.25),
        "{u}"
    );
    assert!(
        close(&u["contributions"][2]["relative_in_measurand"], 0.10),
        "{u}"
    );
    // A duration does not enter a_hv; a negative uncertainty is no uncertainty.
    for (body, field) in [
        (
            json!({"measurand": "ahv", "value_m_s2": 2.5, "contributions": budget}),
            "contributions[2].influence",
        ),
        (
            json!({"measurand": "a8", "value_m_s2": 2.5, "contributions": [
                {"source": "mounting", "influence": "magnitude", "relative_standard_uncertainty": -0.1}]}),
            "contributions[0].relative_standard_uncertainty",
        ),
        (
            json!({"measurand": "a8", "value_m_s2": 2.5, "contributions": []}),
            "contributions",
        ),
    ] {
        let (s, problem) = app
            .call(
                Some(&admin),
                Method::POST,
                "/api/v1/exposure/uncertainty",
                Some(body),
            )
            .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
        assert!(problem.to_string().contains(field), "{field}: {problem}");
    }
}
on_both_backends!(uncertainty_of_a_daily_exposure);

/// A study's uncertainty budget (ISO 5349-2 clause 7) turns every A(8) of the study
/// into A(8) ± U: the exposure document, its report and the daily report say the
/// same. The budget of `uncertainty_of_a_daily_exposure` (u_rel = 0.15, k = 2) gives
/// U = 0.30 · A(8). A bad budget is refused naming its field and changes nothing.
async fn a_studys_budget_gives_a8_plus_minus_u(app: TestApp) {
    let admin = app.admin_token().await;
    let session_id = app.new_session(&admin, "budgeted study").await;
    let (_, session) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions/{session_id}"),
            None,
        )
        .await;
    let study = session["study_id"].as_i64().expect("study_id");
    let stream = app
        .create(
            &admin,
            &format!("/api/v1/sessions/{session_id}/streams"),
            json!({"placement": "handle", "sample_rate_hz": 1000}),
        )
        .await;
    let block = server::scenario::simulate(
        server::scenario::Scenario::DrillEmpty,
        server::scenario::Placement::Drill,
        1000.0,
        10.0,
        7,
    )
    .unwrap();
    server::samples::append(&app.db, stream, &block, server::scenario::ADXL345_LSB_M_S2)
        .await
        .unwrap();
    let plain = hand_arm_2h(&app, &admin, stream).await;
    assert!(plain.get("a8_uncertainty").is_none(), "{plain}");

    let patch = |body: serde_json::Value| {
        let app = &app;
        let admin = &admin;
        async move {
            app.call(
                Some(admin),
                Method::PATCH,
                &format!("/api/v1/studies/{study}"),
                Some(body),
            )
            .await
        }
    };
    let (s, problem) = patch(json!({"uncertainty_budget": {"contributions": [
        {"source": "mounting", "influence": "magnitude", "relative_standard_uncertainty": -0.1}]}}))
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert!(
        problem
            .to_string()
            .contains("uncertainty_budget.contributions[0].relative_standard_uncertainty"),
        "{problem}"
    );
    let (s, problem) = patch(json!({"uncertainty_budget": {"contributions": [], "k": 2}})).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    let (_, unchanged) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/studies/{study}"),
            None,
        )
        .await;
    assert!(unchanged["uncertainty_budget"].is_null(), "{unchanged}");

    let budget = json!({"contributions": worked_budget()});
    let (s, saved) = patch(json!({"uncertainty_budget": budget})).await;
    assert_eq!(s, StatusCode::OK, "{saved}");
    assert_eq!(saved["uncertainty_budget"]["coverage_factor"], 2.0);
    // A rename keeps the budget.
    let (s, renamed) = patch(json!({"name": "budgeted study, renamed"})).await;
    assert_eq!(s, StatusCode::OK, "{renamed}");
    assert_eq!(
        renamed["uncertainty_budget"]["contributions"],
        budget["contributions"]
    );

    // The stored document, served again with the study's A(8) ± U.
    let doc = hand_arm_2h(&app, &admin, stream).await;
    let a8 = doc["daily"]["a8_m_s2"].as_f64().unwrap();
    assert_eq!(a8, plain["daily"]["a8_m_s2"].as_f64().unwrap());
    let u = &doc["a8_uncertainty"];
    let close = |v: &serde_json::Value, x: f64| (v.as_f64().unwrap() / x - 1.0).abs() < 1e-12;
    assert_eq!(u["measurand"], "a8", "{u}");
    assert!(close(&u["value_m_s2"], a8), "{u}");
    assert!(close(&u["relative_combined_uncertainty"], 0.15), "{u}");
    assert!(close(&u["expanded_uncertainty_m_s2"], 0.30 * a8), "{u}");
    assert!(
        close(&u["lower_m_s2"], 0.70 * a8) && close(&u["upper_m_s2"], 1.30 * a8),
        "{u}"
    );

    // The session's report prints the same A(8) ± U, headline and stream.
    let (s, report) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/sessions/{session_id}/report?format=json&kind=hand-arm&exposure_hours=2"
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{report}");
    let headline = report["summary"]["a8_uncertainty"]
        .as_str()
        .expect("A(8) ± U");
    let a8_text = report["summary"]["a8"]["text"].as_str().unwrap();
    assert!(
        headline.starts_with(&format!("A(8) = {a8_text} ± ")),
        "{headline}"
    );
    assert!(headline.contains("k = 2.00"), "{headline}");
    assert_eq!(
        report["streams"][0]["daily"]["a8_uncertainty"].as_str(),
        Some(headline)
    );

    // The subject's daily report under the same study carries it too.
    let subject = session["subject_id"].as_i64().unwrap();
    let (s, daily) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/exposure/daily/report?format=json",
            Some(json!({"subject_id": subject, "kind": "hand-arm",
                "tasks": [{"name": "drill", "a_hv_m_s2": 5.0, "duration_h": 2.0}]})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{daily}");
    // 5 m/s² for 2 h: A(8) = 2.5 m/s², U = 0.75 m/s².
    assert!(
        daily["summary"]["a8_uncertainty"]
            .as_str()
            .is_some_and(|t| t.starts_with("A(8) = 2.50 ± 0.750 m/s² (1.75 to 3.25 m/s²)")),
        "{daily}"
    );

    // null removes it.
    let (s, removed) = patch(json!({"uncertainty_budget": null})).await;
    assert_eq!(s, StatusCode::OK, "{removed}");
    assert!(removed["uncertainty_budget"].is_null());
    let doc = hand_arm_2h(&app, &admin, stream).await;
    assert!(doc.get("a8_uncertainty").is_none(), "{doc}");
}
on_both_backends!(a_studys_budget_gives_a8_plus_minus_u);

/// One file, one verdict with a budget: `vibrolab analyze --uncertainty-budget` of a
/// shared fixture and its upload to a study keeping the same budget give the same
/// A(8) ± U; a budget file the study would refuse is refused by the CLI, naming the
/// field.
async fn the_cli_and_a_budgeted_study_give_one_a8_plus_minus_u(app: TestApp) {
    let admin = app.admin_token().await;
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/serial/csv_t_ms_xyz_400hz_115200.csv");
    let dir = std::env::temp_dir().join(format!(
        "vibrolab_budget_{}_{}",
        std::process::id(),
        app.backend_name()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let budget = json!({"contributions": worked_budget()});
    let file = dir.join("budget.json");
    std::fs::write(&file, budget.to_string()).unwrap();
    let analyze = |budget_file: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
            .args([
                "analyze",
                "--json",
                "--kind",
                "hand-arm",
                "--uncertainty-budget",
            ])
            .arg(budget_file)
            .arg(&fixture)
            .output()
            .unwrap()
    };
    let out = analyze(&file);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let a8 = cli["daily"]["a8_m_s2"].as_f64().unwrap();
    let u = &cli["a8_uncertainty"];
    assert!(
        (u["expanded_uncertainty_m_s2"].as_f64().unwrap() / (0.30 * a8) - 1.0).abs() < 1e-12,
        "{u}"
    );

    let (stream, _) = app
        .upload_capture(
            &admin,
            "budgeted upload",
            400.0,
            std::fs::read(&fixture).unwrap(),
        )
        .await;
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    let study = st["study_id"].as_i64().expect("study_id");
    let (s, saved) = app
        .call(
            Some(&admin),
            Method::PATCH,
            &format!("/api/v1/studies/{study}"),
            Some(json!({"uncertainty_budget": budget})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{saved}");
    let stored = app.hand_arm_exposure(&admin, stream).await;
    for field in [
        "value_m_s2",
        "expanded_uncertainty_m_s2",
        "lower_m_s2",
        "upper_m_s2",
    ] {
        crate::helpers::assert_within(
            &format!("a8_uncertainty.{field} CLI vs stored"),
            stored["a8_uncertainty"][field].as_f64().unwrap(),
            cli["a8_uncertainty"][field].as_f64().unwrap(),
            1e-6,
        );
    }

    std::fs::write(&file, r#"{"contributions": [{"source": "mounting", "influence": "magnitude", "relative_standard_uncertainty": -1}]}"#).unwrap();
    let out = analyze(&file);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("contributions[0].relative_standard_uncertainty"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
on_both_backends!(the_cli_and_a_budgeted_study_give_one_a8_plus_minus_u);

/// The weighted signal chart of a deck carrying a 3.981 Hz tone of 2 m/s² on 1 g:
/// whole-body by its placement, z weighted with Wk, whose factor there is 0.9648
/// (ISO 8041-1 Annex B, Table B.8, committed in `analysis/tests/fixtures`), so the
/// weighted signal swings ±1.930 m/s² and its 1 s running r.m.s. settles at
/// 1.930 / √2 = 1.364 m/s². The chart's extremes and MTVV are the exposure
/// document's weighted peak and MTVV, from the same pass; bad parameters name
/// themselves.
async fn weighted_signal_of_a_deck(app: TestApp) {
    use std::f64::consts::{SQRT_2, TAU};
    let admin = app.admin_token().await;
    let g = analysis::units::STANDARD_GRAVITY_M_S2;
    let (f, amplitude) = (10f64.powf(0.6), 2.0);
    let annex_b: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../analysis/tests/fixtures/weighting_iso8041_annex_b.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let wk = annex_b["weightings"]["Wk"]["bands"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["n"] == 6)
        .unwrap()["factor"]
        .as_f64()
        .unwrap();
    let session_id = app.new_session(&admin, "tone on a deck").await;
    let id = deck_stream(&app, &admin, session_id, move |t| {
        g + amplitude * (TAU * f * t).sin()
    })
    .await;
    let (s, chart) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{id}/weighted-signal?max_points=600"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{chart}");
    assert_eq!(chart["kind"], "whole-body");
    assert_eq!(chart["weightings"], json!(["Wd", "Wd", "Wk"]));
    let series = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let signal = &chart["signal"];
    let t = series(&signal["t_s"]);
    assert!(t.len() <= 600 && t.len() >= 500, "{} buckets", t.len());
    assert!(t.windows(2).all(|w| w[1] > w[0]), "times increase");
    assert!(
        (t.last().unwrap() - 299.995).abs() < 1e-6,
        "{}",
        t.last().unwrap()
    );
    // Settled (past Wk's start), each bucket spans whole cycles: its extremes are ±A·Wk.
    let (z_min, z_max) = (series(&signal["z_min_m_s2"]), series(&signal["z_max_m_s2"]));
    let weighted_peak = amplitude * wk;
    for (i, (lo, hi)) in z_min.iter().zip(&z_max).enumerate().skip(60) {
        assert!(
            (hi / weighted_peak - 1.0).abs() < 0.005,
            "bucket {i}: max {hi} vs {weighted_peak}"
        );
        assert!(
            (lo / weighted_peak + 1.0).abs() < 0.005,
            "bucket {i}: min {lo}"
        );
    }
    // Nothing on x and y.
    assert!(series(&signal["x_max_m_s2"]).iter().all(|v| v.abs() < 1e-9));
    let running = series(&chart["running_rms_m_s2"]["z_m_s2"]);
    let settled = &running[running.len() / 4..];
    let want_rms = weighted_peak / SQRT_2;
    assert!(
        settled.iter().all(|v| (v / want_rms - 1.0).abs() < 0.03),
        "running r.m.s. near {want_rms}"
    );
    // The chart's MTVV and extremes are the document's.
    let (s, doc) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{id}/exposure"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{doc}");
    let mtvv = &chart["mtvv"][2];
    let doc_mtvv = doc["axes"]["z"]["mtvv_m_s2"].as_f64().unwrap();
    assert!((mtvv["value_m_s2"].as_f64().unwrap() / doc_mtvv - 1.0).abs() < 1e-9);
    let at = mtvv["t_s"].as_f64().unwrap();
    assert!(
        series(&chart["running_rms_m_s2"]["t_s"]).contains(&at),
        "MTVV at a bucket's time"
    );
    let chart_peak = z_min
        .iter()
        .chain(&z_max)
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    let doc_peak = doc["axes"]["z"]["weighted_peak_m_s2"].as_f64().unwrap();
    assert!(
        (chart_peak / doc_peak - 1.0).abs() < 1e-9,
        "{chart_peak} vs {doc_peak}"
    );
    // Hand-arm on request: Wh on every axis.
    let (s, hand) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{id}/weighted-signal?kind=hand-arm&running_rms=exponential"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{hand}");
    assert_eq!(hand["weightings"], json!(["Wh", "Wh", "Wh"]));
    assert_eq!(hand["running_rms"], "exponential");
    for (query, field) in [
        ("max_points=5", "max_points"),
        ("exclude_start_s=-1", "exclude_start_s"),
        ("kind=seated", "kind"),
    ] {
        let (s, problem) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/streams/{id}/weighted-signal?{query}"),
                None,
            )
            .await;
        assert!(
            s == StatusCode::UNPROCESSABLE_ENTITY || s == StatusCode::BAD_REQUEST,
            "{query}: {s} {problem}"
        );
        assert!(problem.to_string().contains(field), "{query}: {problem}");
    }
}

on_both_backends!(weighted_signal_of_a_deck);
