//! Placements with a role: the kind a stream's exposure defaults to, what a body
//! placement's figures say, a session report's headline from its source placements
//! only (the demo's scooter session: a standing rider, the deck whole-body); the
//! migration of the older names and of postures that are not postures, on both
//! backends.

use reqwest::{Method, StatusCode};
use serde_json::Value;

use crate::helpers::TestApp;
use crate::on_both_backends;

async fn get(app: &TestApp, token: &str, path: &str) -> Value {
    let (s, doc) = app.call(Some(token), Method::GET, path, None).await;
    assert_eq!(s, StatusCode::OK, "{path}: {doc}");
    doc
}

fn codes(doc: &Value) -> Vec<String> {
    doc["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap().to_string())
        .collect()
}

async fn the_placement_decides_what_a_stream_measures(app: TestApp) {
    let admin = app.admin_token().await;
    server::demo::load(&app.db).await.unwrap();
    let known = get(&app, &admin, "/api/v1/placements").await;
    let deck = known["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "deck")
        .unwrap();
    assert_eq!(deck["role"], "source");
    assert_eq!(deck["default_kind"], "whole-body");
    assert_eq!(deck["aliases"][0], "scooter");

    let sessions = get(&app, &admin, "/api/v1/sessions?activity=scooter&limit=1").await;
    let session = &sessions["items"][0];
    assert_eq!(session["posture"], "standing", "{session}");
    let id = session["id"].as_i64().unwrap();
    let streams = get(&app, &admin, &format!("/api/v1/sessions/{id}/streams")).await;
    let at = |name: &str| {
        streams
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["placement"] == name)
            .unwrap_or_else(|| panic!("no {name} stream in {streams}"))["id"]
            .as_i64()
            .unwrap()
    };
    let (deck, knee) = (at("deck"), at("knee"));

    // No kind asked: the deck is whole-body, its figures an exposure.
    let exposure = get(&app, &admin, &format!("/api/v1/streams/{deck}/exposure")).await;
    assert_eq!(exposure["kind"], "whole-body");
    assert!(exposure["a_hv_m_s2"].is_null());
    assert!(!codes(&exposure).contains(&"body_placement".to_string()));
    // The knee measures transmission and says so; asked hand-arm, it still answers.
    let knee_doc = get(&app, &admin, &format!("/api/v1/streams/{knee}/exposure")).await;
    assert_eq!(knee_doc["kind"], "whole-body");
    assert!(codes(&knee_doc).contains(&"body_placement".to_string()));
    let asked = get(
        &app,
        &admin,
        &format!("/api/v1/streams/{knee}/exposure?kind=hand-arm"),
    )
    .await;
    assert_eq!(asked["kind"], "hand-arm");
    assert!(codes(&asked).contains(&"body_placement".to_string()));

    // The session report: whole-body, its headline the deck's A(8).
    let report = get(
        &app,
        &admin,
        &format!("/api/v1/sessions/{id}/report?format=json"),
    )
    .await;
    assert_eq!(report["exposure_kind"], "whole-body", "{}", report["title"]);
    assert!(
        report["title"].as_str().unwrap().contains("hole-body"),
        "{}",
        report["title"]
    );
    let basis = report["summary"]["basis"].as_str().unwrap();
    assert!(basis.contains(&format!("stream {deck} (deck)")), "{basis}");
    let a8 = report["summary"]["a8"]["value"].as_f64().unwrap();
    let deck_a8 = exposure["daily"]["a8_m_s2"].as_f64().unwrap();
    assert!((a8 / deck_a8 - 1.0).abs() < 1e-9, "{a8} vs {deck_a8}");

    // A drilling session: hand-arm by its handle, the headline the handle's even
    // though the elbow and knee sensors are there too.
    let drills = get(&app, &admin, "/api/v1/sessions?activity=drill&limit=1").await;
    let drill = &drills["items"][0];
    assert_eq!(drill["posture"], "standing");
    assert!(
        drill["condition"].as_str().unwrap().contains("_elbow_"),
        "{drill}"
    );
    let did = drill["id"].as_i64().unwrap();
    let report = get(
        &app,
        &admin,
        &format!("/api/v1/sessions/{did}/report?format=json"),
    )
    .await;
    assert_eq!(report["exposure_kind"], "hand-arm");
    let basis = report["summary"]["basis"].as_str().unwrap();
    assert!(basis.contains("(handle)"), "{basis}");
}
on_both_backends!(the_placement_decides_what_a_stream_measures);

/// A standing scooter rider's day (the demo's scooter session): the deck's
/// whole-body document carries ISO 2631-1's Annex B health guidance and Annex C
/// comfort, labelled as seated-person guidance shown for information; the zone
/// follows the daily duration by equation B.1 (a·T^½ constant) and B.2 (a·T^¼
/// constant, the VDV zone as an r.m.s.); the report prints it with the
/// caution-zone chart.
async fn a_standing_riders_day_carries_iso_2631_guidance(app: TestApp) {
    let admin = app.admin_token().await;
    server::demo::load(&app.db).await.unwrap();
    let sessions = get(&app, &admin, "/api/v1/sessions?activity=scooter&limit=1").await;
    let id = sessions["items"][0]["id"].as_i64().unwrap();
    let streams = get(&app, &admin, &format!("/api/v1/sessions/{id}/streams")).await;
    let deck = streams
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["placement"] == "deck")
        .unwrap()["id"]
        .as_i64()
        .unwrap();
    for hours in [8.0, 2.0] {
        let e = get(
            &app,
            &admin,
            &format!("/api/v1/streams/{deck}/exposure?exposure_hours={hours}"),
        )
        .await;
        let g = &e["guidance"];
        let a_w = |axis: &str| e["axes"][axis]["weighted_rms_m_s2"].as_f64().unwrap();
        // Annex B judges the highest k·a_w, k = 1.4, 1.4, 1.0 (ISO 2631-1 7.2.3).
        let judged = (1.4 * a_w("x")).max(1.4 * a_w("y")).max(a_w("z"));
        let h = &g["health"];
        assert!(
            (h["a_w_m_s2"].as_f64().unwrap() / judged - 1.0).abs() < 1e-12,
            "{h}"
        );
        assert_eq!(h["duration_h"].as_f64().unwrap(), hours);
        // B.1 (a·T^½ constant) through 0.45–0.90 m/s² at 8 h (Figure B.1); B.2
        // (a·T^¼ constant) is the VDV zone 8.5–17 m/s^1.75 as an r.m.s. through
        // eVDV = 1.4·a·T^¼ (6.3.3), T in s: 0.466–0.932 m/s² at 8 h. At 2 h: B.1
        // 0.90–1.80, B.2 0.659–1.318 m/s².
        let t_s: f64 = hours * 3600.0;
        let zones = [
            (
                "b1",
                0.45 * (8.0 / hours).sqrt(),
                0.90 * (8.0 / hours).sqrt(),
            ),
            (
                "b2",
                8.5 / (1.4 * t_s.powf(0.25)),
                17.0 / (1.4 * t_s.powf(0.25)),
            ),
        ];
        for (eq, want_lo, want_hi) in zones {
            let zone = &h[eq]["zone"];
            let (lo, hi) = (
                zone["lower_m_s2"].as_f64().unwrap(),
                zone["upper_m_s2"].as_f64().unwrap(),
            );
            assert!(
                (lo / want_lo - 1.0).abs() < 1e-9 && (hi / want_hi - 1.0).abs() < 1e-9,
                "{eq} at {hours} h: {zone}"
            );
            let verdict = if judged < lo {
                "below_zone"
            } else if judged > hi {
                "above_zone"
            } else {
                "within_zone"
            };
            assert_eq!(h[eq]["verdict"], verdict, "{eq} at {hours} h");
        }
        // Standing: Annex B speaks for seated persons only.
        assert_eq!(h["applicability"], "for_information_only");
        assert!(
            h["note"]
                .as_str()
                .unwrap()
                .contains("seated-person guidance shown for information")
        );
        // The VDV form judges the day's VDV against 8.5–17 m/s^1.75.
        let vdv = e["daily"]["vdv_m_s1_75"].as_f64().unwrap();
        assert_eq!(g["vdv"]["vdv_m_s1_75"].as_f64().unwrap(), vdv);
        // Comfort, standing on a floor: k = 1, 1, 1 (8.2.3), a_v the root sum of squares.
        let a_v = (a_w("x").powi(2) + a_w("y").powi(2) + a_w("z").powi(2)).sqrt();
        assert!((g["comfort"]["a_v_m_s2"].as_f64().unwrap() / a_v - 1.0).abs() < 1e-12);
        assert!(!g["comfort"]["reactions"].as_array().unwrap().is_empty());
    }
    // A hand-arm document carries none, nor a body placement's (transmission).
    let asked = get(
        &app,
        &admin,
        &format!("/api/v1/streams/{deck}/exposure?kind=hand-arm"),
    )
    .await;
    assert!(asked.get("guidance").is_none(), "{asked}");
    let knee = streams
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["placement"] == "knee")
        .unwrap()["id"]
        .as_i64()
        .unwrap();
    let on_body = get(&app, &admin, &format!("/api/v1/streams/{knee}/exposure")).await;
    assert_eq!(on_body["kind"], "whole-body");
    assert!(on_body.get("guidance").is_none(), "{on_body}");

    // The report prints it, with the chart.
    let report = get(
        &app,
        &admin,
        &format!("/api/v1/sessions/{id}/report?format=json"),
    )
    .await;
    let section = report["streams"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == deck)
        .unwrap();
    let guidance = &section["guidance"];
    assert!(
        guidance["applicability"]
            .as_str()
            .unwrap()
            .contains("for information")
    );
    assert!(
        guidance["health_rms"]
            .as_str()
            .unwrap()
            .contains("by (B.1)"),
        "{guidance}"
    );
    assert_eq!(guidance["zone"]["duration_h"].as_array().unwrap().len(), 60);
    assert_eq!(guidance["zone"]["exposure_h"].as_f64().unwrap(), 8.0);
    // The motion sickness dose and the hops, as their endpoints answer them: one verdict.
    let dose = get(
        &app,
        &admin,
        &format!("/api/v1/streams/{deck}/motion-sickness?exposure_hours=8"),
    )
    .await;
    // The demo's ride lasts 10 s: too short for a dose of 0.1–0.5 Hz motion, so it is
    // not scaled to the day, and the report says why.
    assert_eq!(dose["meets_minimum_duration"], false, "{dose}");
    assert!(dose["msdv_z_exposure_m_s1_5"].is_null(), "{dose}");
    let sentence = section["motion_sickness"].as_str().unwrap();
    assert!(
        sentence.starts_with("Not assessed: 10.0 s counted"),
        "{sentence}"
    );
    // Body placements carry neither: they measure transmission, not exposure.
    for other in report["streams"].as_array().unwrap() {
        if other["id"] != deck {
            assert!(other.get("motion_sickness").is_none(), "{other}");
            assert!(other.get("shocks").is_none(), "{other}");
        }
    }
    let shocks = get(&app, &admin, &format!("/api/v1/streams/{deck}/shocks")).await;
    assert_eq!(shocks["kind"], "whole-body", "{shocks}");
    let summary = section["shocks"]["summary"].as_str().unwrap();
    let count = shocks["count"].as_u64().unwrap();
    match count {
        0 => assert!(summary.starts_with("No event"), "{summary}"),
        n => assert!(summary.starts_with(&format!("{n} event(s)")), "{summary}"),
    }
    assert_eq!(
        section["shocks"]["events"].as_array().unwrap().len() as u64,
        count.min(10)
    );
    if cfg!(feature = "pdf") {
        let (s, _, _, pdf) = crate::reports::get_bytes(
            &app,
            &admin,
            &format!("/api/v1/sessions/{id}/report?format=pdf"),
        )
        .await;
        assert_eq!(s, StatusCode::OK);
        let dir = crate::reports::artefact_dir(&format!("scooter-{}", app.backend_name()));
        if let Some(text) = crate::reports::pdf_text(&dir, "scooter.pdf", &pdf) {
            let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(
                text.contains("ISO 2631-1 health guidance and comfort"),
                "{text}"
            );
            assert!(
                text.contains("seated-person guidance shown for information"),
                "{text}"
            );
            assert!(
                text.contains("Health guidance caution zone (ISO 2631-1 Annex B)"),
                "{text}"
            );
            assert!(
                text.contains("Motion sickness (ISO 2631-1 clause 9)"),
                "{text}"
            );
            assert!(text.contains("Shock events"), "{text}");
            // One section only carries it: the deck's, not the knee's.
            assert_eq!(
                text.matches("ISO 2631-1 health guidance and comfort")
                    .count(),
                1,
                "{text}"
            );
        }
    } else {
        eprintln!("SKIP: the server was built without the `pdf` feature, the PDF is not read back");
    }
}
on_both_backends!(a_standing_riders_day_carries_iso_2631_guidance);

/// Migration 0007, run again over rows written the old way (it is idempotent).
async fn older_names_are_migrated(app: TestApp) {
    let admin = app.admin_token().await;
    let session = app.new_session(&admin, "migration").await;
    let other = app.new_session(&admin, "migration, both names").await;
    let sql = [
        format!(
            "update sessions set posture = 'elbow_90', condition = 'wood' where id = {session}"
        ),
        format!("update sessions set posture = 'Sitting' where id = {other}"),
    ];
    let insert = |session: i64, placement: &str| {
        format!(
            "insert into streams (session_id, placement, sample_rate_hz, units, axis_orientation, \
             created_at) values ({session}, '{placement}', 400, 'm_s2', '', '2024-01-01T00:00:00Z')"
        )
    };
    let rows = [
        insert(session, "drill"),
        insert(session, "scooter"),
        insert(other, "drill"),
        insert(other, "handle"),
    ];
    let migration = include_str!("../../../migrations/sqlite/0007_placement_roles.sql");
    assert_eq!(
        migration,
        include_str!("../../../migrations/postgres/0007_placement_roles.sql")
    );
    for statement in sql.iter().chain(&rows) {
        app.execute_sql(statement).await;
    }
    app.execute_sql(migration).await;
    let placements = |doc: Value| -> Vec<String> {
        let mut p: Vec<String> = doc
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["placement"].as_str().unwrap().to_string())
            .collect();
        p.sort();
        p
    };
    let streams = get(&app, &admin, &format!("/api/v1/sessions/{session}/streams")).await;
    assert_eq!(placements(streams), ["deck", "handle"]);
    // Both names in one session: the older one stays (read as its alias).
    let streams = get(&app, &admin, &format!("/api/v1/sessions/{other}/streams")).await;
    assert_eq!(placements(streams), ["drill", "handle"]);
    let s = get(&app, &admin, &format!("/api/v1/sessions/{session}")).await;
    assert_eq!(
        (s["posture"].as_str(), s["condition"].as_str()),
        (Some(""), Some("wood_elbow_90"))
    );
    let s = get(&app, &admin, &format!("/api/v1/sessions/{other}")).await;
    assert_eq!(s["posture"], "seated");
}
on_both_backends!(older_names_are_migrated);

/// `GET /streams/{id}/progress`: nothing running on an idle stream (what runs is
/// counted in `analyses::stored`'s tests), 404 for a stream the caller cannot see.
async fn progress_of_an_idle_stream(app: TestApp) {
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 400.0).await;
    let doc = get(&app, &admin, &format!("/api/v1/streams/{stream}/progress")).await;
    assert_eq!(doc["stream_id"], stream);
    assert_eq!(doc["running"], serde_json::json!([]));
    let (_, student) = app.user_with_token(&admin, "outsider", "student").await;
    let (s, _) = app
        .call(
            Some(&student),
            Method::GET,
            &format!("/api/v1/streams/{stream}/progress"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}
on_both_backends!(progress_of_an_idle_stream);

/// The demo's drilling sessions are one source seen at three placements: the
/// transmissibility from the drill's handle to the elbow is coherent where the drill
/// vibrates (its rotation's harmonics), so the transmissibility and model pages show
/// the thesis's story on first start.
async fn the_demo_handle_and_elbow_are_coherent(app: TestApp) {
    let admin = app.admin_token().await;
    let (session, streams) = app.demo_session(&admin, |c| c == "empty_elbow_90").await;
    let at = |placement: &str| {
        streams
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["placement"] == placement)
            .unwrap_or_else(|| panic!("no {placement} in {streams}"))["id"]
            .as_i64()
            .unwrap()
    };
    let (s, t) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!(
                "/api/v1/sessions/{session}/transmissibility?input={}&output={}&axis=z",
                at("handle"),
                at("elbow")
            ),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{t}");
    let f: Vec<f64> = t["frequency_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let coherence: Vec<f64> = t["coherence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap_or(0.0))
        .collect();
    let best = f
        .iter()
        .zip(&coherence)
        .filter(|(f, _)| (5.0..=150.0).contains(*f))
        .map(|(_, c)| *c)
        .fold(0.0, f64::max);
    assert!(
        best > 0.9,
        "the handle and the elbow share a source: best coherence {best}"
    );
}
on_both_backends!(the_demo_handle_and_elbow_are_coherent);

/// The demo's knee is its subject's knee template on the moving ground of the
/// session's source (springs and damping `DEMO_KNEE`): fitted to the measured
/// source → knee transmissibility as the models page does it (the template filled
/// from the subject, the springs from the template's defaults, the coherence as
/// weights), the fit converges on the demo's springs.
async fn the_demo_knee_fit_finds_its_springs(app: TestApp) {
    let admin = app.admin_token().await;
    for condition in ["pavers", "empty_elbow_90"] {
        let (session, streams) = app.demo_session(&admin, |c| c == condition).await;
        let streams = streams.as_array().unwrap();
        let (source, knee) = (
            &streams[0],
            streams.iter().find(|s| s["placement"] == "knee").unwrap(),
        );
        let session_doc = get(&app, &admin, &format!("/api/v1/sessions/{session}")).await;
        let subject = get(
            &app,
            &admin,
            &format!("/api/v1/subjects/{}", session_doc["subject_id"]),
        )
        .await;
        let t = get(
            &app,
            &admin,
            &format!(
                "/api/v1/sessions/{session}/transmissibility?input={}&output={}&axis=z",
                source["id"], knee["id"]
            ),
        )
        .await;
        let column = |name: &str| -> Vec<f64> {
            t[name]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap_or(0.0))
                .collect()
        };
        let (f, magnitude, coherence) = (
            column("frequency_hz"),
            column("magnitude"),
            column("coherence"),
        );
        let keep: Vec<usize> = (0..f.len())
            .filter(|&i| f[i] > 0.0 && magnitude[i] > 0.0)
            .collect();
        let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let a = &subject["anthropometry"];
        let mut parameters =
            serde_json::json!({"damping_ratio": server::demo_sessions::DEMO_KNEE.2});
        for name in [
            "thigh_mass_kg",
            "thigh_length_m",
            "thigh_cg_m",
            "calf_mass_kg",
            "calf_length_m",
            "calf_cg_m",
        ] {
            parameters[name] = a[name].clone();
        }
        let (s, fit) = app
            .call(
                Some(&admin),
                Method::POST,
                "/api/v1/models/fit",
                Some(serde_json::json!({
                    "model": {"template": "knee_double_pendulum", "parameters": parameters},
                    "fit": [{"name": "thigh_spring_n_m"}, {"name": "calf_spring_n_m"}],
                    "measurement": {"frequency_hz": pick(&f), "magnitude": pick(&magnitude), "coherence": pick(&coherence)},
                    "input": "template_base",
                    "output_dof": 0,
                })),
            )
            .await;
        assert_eq!(s, StatusCode::OK, "{condition}: {fit}");
        let termination = fit["termination"].as_str().unwrap();
        assert!(
            !["max_iterations", "no_improvement"].contains(&termination),
            "{condition}: {fit}"
        );
        let (k1, k2, _) = server::demo_sessions::DEMO_KNEE;
        let found = |i: usize| fit["parameters"][i]["value"].as_f64().unwrap();
        assert!(
            (found(0) / k1 - 1.0).abs() < 0.1,
            "{condition}: thigh springs {fit}"
        );
        assert!(
            (found(1) / k2 - 1.0).abs() < 0.1,
            "{condition}: calf springs {fit}"
        );
    }
}
on_both_backends!(the_demo_knee_fit_finds_its_springs);
