//! A study's comparison table (`GET /studies/{id}/comparison`) on the demo study:
//! the thesis's design (subjects A–D, the drill's three conditions and the scooter,
//! the handle, elbow, knee and deck), every row's metrics those of the stream's own
//! exposure document, and each group's statistics computed directly from them.

use reqwest::{Method, StatusCode};
use serde_json::Value;

use crate::helpers::TestApp;
use crate::on_both_backends;

async fn get(app: &TestApp, token: &str, path: &str) -> (StatusCode, Value) {
    app.call(Some(token), Method::GET, path, None).await
}

async fn the_demo_studys_comparison(app: TestApp) {
    let admin = app.admin_token().await;
    server::demo::load(&app.db).await.expect("demo");
    let (_, studies) = get(&app, &admin, "/api/v1/studies").await;
    let study = studies["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == server::demo::DEMO_STUDY)
        .unwrap()["id"]
        .as_i64()
        .unwrap();
    let (s, c) = get(&app, &admin, &format!("/api/v1/studies/{study}/comparison")).await;
    assert_eq!(s, StatusCode::OK, "{c}");
    let rows = c["rows"].as_array().unwrap();
    let distinct = |field: &str| -> std::collections::BTreeSet<String> {
        rows.iter()
            .map(|r| r[field].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        distinct("subject_code"),
        ["A", "B", "C", "D"].map(String::from).into()
    );
    for condition in [
        "empty_elbow_90",
        "wood_elbow_90",
        "concrete_elbow_180",
        "pavers",
    ] {
        assert!(
            distinct("condition").contains(condition),
            "{:?}",
            distinct("condition")
        );
    }
    for placement in ["handle", "elbow", "knee", "deck"] {
        assert!(
            distinct("placement").contains(placement),
            "{:?}",
            distinct("placement")
        );
    }
    // Four subjects × (3 drilling sessions × 3 streams + the scooter's 2), and A's
    // comparison session (handle and two elbow sensors; its meter log is no stream of samples).
    assert_eq!(rows.len(), 4 * (3 * 3 + 2) + 3);
    // A row is its stream's exposure document.
    let mut a8_of = std::collections::BTreeMap::new();
    for row in rows {
        let id = row["stream_id"].as_i64().unwrap();
        let (s, doc) = get(&app, &admin, &format!("/api/v1/streams/{id}/exposure")).await;
        assert_eq!(s, StatusCode::OK, "{doc}");
        assert_eq!(row["a8_m_s2"], doc["daily"]["a8_m_s2"], "stream {id}");
        assert_eq!(row["kind"], doc["kind"], "stream {id}");
        assert_eq!(row["a_hv_m_s2"], doc["a_hv_m_s2"], "stream {id}");
        a8_of.insert(id, doc["daily"]["a8_m_s2"].as_f64().unwrap());
    }
    // The scooter's deck is whole-body (its highest k·a_w), the drill's handle hand-arm.
    let deck = rows.iter().find(|r| r["placement"] == "deck").unwrap();
    assert_eq!(deck["kind"], "whole-body");
    assert!(deck["a_w_max_m_s2"].as_f64().unwrap() > 0.0 && deck["a_hv_m_s2"].is_null());
    // Each group's statistics, computed directly from the documents' A(8).
    let groups = c["groups"].as_array().unwrap();
    assert_eq!(
        c["group_by"],
        serde_json::json!(["activity", "condition", "placement"])
    );
    for group in groups {
        let key = &group["key"];
        let members: Vec<f64> = rows
            .iter()
            .filter(|r| {
                ["activity", "condition", "placement"]
                    .iter()
                    .all(|k| r[*k] == key[*k])
            })
            .map(|r| a8_of[&r["stream_id"].as_i64().unwrap()])
            .collect();
        assert_eq!(group["n"], members.len(), "{key}");
        let n = members.len() as f64;
        let mean = members.iter().sum::<f64>() / n;
        let stats = &group["metrics"]["a8_m_s2"];
        assert!(
            (stats["mean"].as_f64().unwrap() - mean).abs() <= 1e-12 * mean,
            "{key}"
        );
        if members.len() > 1 {
            let sd = (members.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            assert!(
                (stats["sd"].as_f64().unwrap() - sd).abs() <= 1e-9 * sd.max(1e-12),
                "{key}"
            );
        }
        let lo = members.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(stats["min"].as_f64().unwrap(), lo);
    }
    // The drill's handle, empty, is every subject's.
    let handle_empty = groups
        .iter()
        .find(|g| g["key"]["condition"] == "empty_elbow_90" && g["key"]["placement"] == "handle")
        .unwrap();
    assert_eq!(handle_empty["subjects"], 4);
    // By subject, source streams only.
    let (s, by_subject) = get(
        &app,
        &admin,
        &format!("/api/v1/studies/{study}/comparison?group_by=subject_code&role=source"),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{by_subject}");
    assert_eq!(by_subject["groups"].as_array().unwrap().len(), 4);
    assert!(
        by_subject["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["role"] == "source")
    );
    // The table as CSV: a header and one line per row.
    let csv = reqwest::Client::new()
        .get(app.url(&format!("/api/v1/studies/{study}/comparison?format=csv")))
        .bearer_auth(&admin)
        .send()
        .await
        .unwrap();
    assert_eq!(csv.status(), StatusCode::OK);
    let text = csv.text().await.unwrap();
    assert!(
        text.starts_with("session_id,stream_id,subject_code,"),
        "{}",
        &text[..80]
    );
    assert_eq!(text.lines().count(), rows.len() + 1);
    // Bad parameters name themselves.
    for (query, field) in [
        ("group_by=weather", "group_by"),
        ("role=tool", "role"),
        ("format=xls", "format"),
        ("exposure_hours=-1", "exposure_hours"),
    ] {
        let (s, problem) = get(
            &app,
            &admin,
            &format!("/api/v1/studies/{study}/comparison?{query}"),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{query}: {problem}");
        assert_eq!(problem["field"], field, "{query}: {problem}");
    }
}
on_both_backends!(the_demo_studys_comparison);
