//! Create, read, update, delete and list every resource, on both backends.

use reqwest::{Method, StatusCode};
use serde_json::json;

use crate::helpers::TestApp;
use crate::on_both_backends;

async fn studies_members_subjects_sessions_streams(app: TestApp) {
    let admin = app.admin_token().await;
    let (researcher_id, researcher) = app.user_with_token(&admin, "rita", "researcher").await;

    // Study: the researcher creates it and becomes a member.
    let (s, study) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/studies",
            Some(json!({"name": "Drill 2024"})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{study}");
    let study_id = study["id"].as_i64().unwrap();
    let (s, detail) = app
        .call(
            Some(&researcher),
            Method::GET,
            &format!("/api/v1/studies/{study_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(detail["members"][0]["user_id"], researcher_id);
    assert_eq!(detail["members"][0]["role"], "researcher");
    let (s, renamed) = app
        .call(
            Some(&researcher),
            Method::PATCH,
            &format!("/api/v1/studies/{study_id}"),
            Some(json!({"description": "elbow and knee"})),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(renamed["description"], "elbow and knee");
    assert_eq!(renamed["name"], "Drill 2024");

    // Subject with anthropometry and consent.
    let subject_body = json!({
        "study_id": study_id, "code": "A", "sex": "unknown", "age_years": 42, "body_mass_kg": 104.0,
        "handedness": "right",
        "anthropometry": {"arm_length_m": 0.32, "forearm_length_m": 0.24, "thigh_length_m": 0.50, "calf_cg_m": 0.238, "calf_length_m": 0.47},
        "consent": {"date": "2024-03-01", "ethics_reference": "EC-2024-17", "scope": "measurement and pseudonymous publication"}
    });
    let (s, subject) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/subjects",
            Some(subject_body),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{subject}");
    let subject_id = subject["id"].as_i64().unwrap();
    assert_eq!(subject["anthropometry"]["arm_length_m"], 0.32);
    assert_eq!(subject["consent"]["date"], "2024-03-01");
    let (s, _) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/subjects",
            Some(json!({"study_id": study_id, "code": "A"})),
        )
        .await;
    assert_eq!(s, StatusCode::CONFLICT, "codes are unique per study");
    let (s, updated) = app
        .call(
            Some(&researcher),
            Method::PATCH,
            &format!("/api/v1/subjects/{subject_id}"),
            Some(json!({"height_m": 1.82})),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(updated["height_m"], 1.82);
    assert_eq!(
        updated["body_mass_kg"], 104.0,
        "a PATCH keeps what it does not name"
    );

    // Sensor with calibration.
    let (s, sensor) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/sensors",
            Some(json!({"model": "ADXL345", "serial": "COM12-elbow", "range_g": 16,
                        "calibration": {"offset_m_s2": [0.1, -0.2, 0.3], "gain": [1.01, 0.99, 1.0], "date": "2024-02-28", "method": "six_position"}})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{sensor}");
    let sensor_id = sensor["id"].as_i64().unwrap();
    assert_eq!(sensor["calibration"]["gain"][0], 1.01);
    let (s, cleared) = app
        .call(
            Some(&researcher),
            Method::PATCH,
            &format!("/api/v1/sensors/{sensor_id}"),
            Some(json!({"calibration": null})),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert!(cleared["calibration"].is_null());

    // Session and stream.
    let (s, session) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/sessions",
            Some(
                json!({"subject_id": subject_id, "activity": "drill", "condition": "empty_elbow_90",
                        "posture": "elbow_90", "started_at": "2024-03-01T10:00:00Z"}),
            ),
        )
        .await;
    // A joint angle is not a posture: refused, naming the field and the postures.
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{session}");
    assert_eq!(session["field"], "posture");
    assert!(
        session["detail"]
            .as_str()
            .unwrap()
            .contains("standing, seated, recumbent")
    );
    let (s, session) = app
        .call(
            Some(&researcher),
            Method::POST,
            "/api/v1/sessions",
            Some(
                json!({"subject_id": subject_id, "activity": "drill", "condition": "empty_elbow_90",
                        "posture": "Sitting", "started_at": "2024-03-01T10:00:00Z"}),
            ),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{session}");
    assert_eq!(session["posture"], "seated");
    let session_id = session["id"].as_i64().unwrap();
    assert_eq!(session["study_id"], study_id);
    let (s, stream) = app
        .call(
            Some(&researcher),
            Method::POST,
            &format!("/api/v1/sessions/{session_id}/streams"),
            Some(json!({"placement": "elbow", "sample_rate_hz": 400, "sensor_id": sensor_id})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED, "{stream}");
    let stream_id = stream["id"].as_i64().unwrap();
    assert_eq!(stream["sample_count"], 0);
    let (s, _) = app
        .call(
            Some(&researcher),
            Method::POST,
            &format!("/api/v1/sessions/{session_id}/streams"),
            Some(json!({"placement": "elbow", "sample_rate_hz": 400})),
        )
        .await;
    assert_eq!(s, StatusCode::CONFLICT, "one stream per placement");
    // Placements are a closed set: the older names are stored as theirs, others refused.
    for (given, stored) in [("drill", "handle"), ("scooter", "deck")] {
        let (s, stream) = app
            .call(
                Some(&researcher),
                Method::POST,
                &format!("/api/v1/sessions/{session_id}/streams"),
                Some(json!({"placement": given, "sample_rate_hz": 400})),
            )
            .await;
        assert_eq!(s, StatusCode::CREATED, "{stream}");
        assert_eq!(stream["placement"], stored);
    }
    let (s, problem) = app
        .call(
            Some(&researcher),
            Method::POST,
            &format!("/api/v1/sessions/{session_id}/streams"),
            Some(json!({"placement": "elbow_left", "sample_rate_hz": 400})),
        )
        .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["field"], "placement");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("handle, seat, floor, deck")
    );
    let (s, patched) = app
        .call(
            Some(&researcher),
            Method::PATCH,
            &format!("/api/v1/streams/{stream_id}"),
            Some(json!({"axis_orientation": "x along forearm"})),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(patched["axis_orientation"], "x along forearm");
    let (s, streams) = app
        .call(
            Some(&researcher),
            Method::GET,
            &format!("/api/v1/sessions/{session_id}/streams"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    // The elbow, and the handle and deck created under their older names.
    assert_eq!(streams.as_array().unwrap().len(), 3);

    // Export holds everything about the subject.
    let (s, export) = app
        .call(
            Some(&researcher),
            Method::GET,
            &format!("/api/v1/subjects/{subject_id}/export"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(export["subject"]["code"], "A");
    assert_eq!(export["sessions"][0]["id"], session_id);
    assert_eq!(export["streams"][0]["id"], stream_id);

    // Erasure: deleting the subject removes sessions and streams.
    let (s, _) = app
        .call(
            Some(&researcher),
            Method::DELETE,
            &format!("/api/v1/subjects/{subject_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    for path in [
        format!("/api/v1/subjects/{subject_id}"),
        format!("/api/v1/sessions/{session_id}"),
        format!("/api/v1/streams/{stream_id}"),
    ] {
        let (s, _) = app.call(Some(&admin), Method::GET, &path, None).await;
        assert_eq!(s, StatusCode::NOT_FOUND, "{path} must be erased");
    }
    let (s, _) = app
        .call(
            Some(&researcher),
            Method::GET,
            &format!("/api/v1/sensors/{sensor_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "equipment survives a subject's erasure");

    // Study deletion.
    let (s, _) = app
        .call(
            Some(&researcher),
            Method::DELETE,
            &format!("/api/v1/studies/{study_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    let (s, _) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/studies/{study_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}
on_both_backends!(studies_members_subjects_sessions_streams);

async fn lists_paginate_and_filter(app: TestApp) {
    let admin = app.admin_token().await;
    let (_, study) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/studies",
            Some(json!({"name": "Paging"})),
        )
        .await;
    let (_, other) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/studies",
            Some(json!({"name": "Other"})),
        )
        .await;
    let study_id = study["id"].as_i64().unwrap();
    let other_id = other["id"].as_i64().unwrap();
    let mut subject_ids = Vec::new();
    for i in 0..7 {
        let (s, subject) = app
            .call(
                Some(&admin),
                Method::POST,
                "/api/v1/subjects",
                Some(json!({"study_id": study_id, "code": format!("S{i}")})),
            )
            .await;
        assert_eq!(s, StatusCode::CREATED);
        subject_ids.push(subject["id"].as_i64().unwrap());
    }
    app.call(
        Some(&admin),
        Method::POST,
        "/api/v1/subjects",
        Some(json!({"study_id": other_id, "code": "X"})),
    )
    .await;

    let (s, page) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/subjects?study_id={study_id}&limit=3&offset=3"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(page["total"], 7);
    assert_eq!(page["limit"], 3);
    let codes: Vec<&str> = page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["code"].as_str().unwrap())
        .collect();
    assert_eq!(codes, ["S3", "S4", "S5"]);
    let (_, all) = app
        .call(Some(&admin), Method::GET, "/api/v1/subjects", None)
        .await;
    assert_eq!(all["total"], 8);

    // Sessions: filter by subject, activity and start date.
    for (i, (activity, day)) in [("drill", 1), ("drill", 2), ("scooter", 3), ("drill", 4)]
        .iter()
        .enumerate()
    {
        let (s, _) = app
            .call(
                Some(&admin),
                Method::POST,
                "/api/v1/sessions",
                Some(json!({"subject_id": subject_ids[i % 2], "activity": activity, "started_at": format!("2024-05-0{day}T09:00:00Z")})),
            )
            .await;
        assert_eq!(s, StatusCode::CREATED);
    }
    let (_, drills) = app
        .call(
            Some(&admin),
            Method::GET,
            "/api/v1/sessions?activity=drill",
            None,
        )
        .await;
    assert_eq!(drills["total"], 3);
    // A part of the word, any case, finds it; `%` and `_` are letters, not wildcards.
    for (query, total) in [("DRI", 3), ("oot", 1), ("%", 0), ("d_ill", 0)] {
        let (_, found) = app
            .call(
                Some(&admin),
                Method::GET,
                &format!("/api/v1/sessions?activity={}", query.replace('%', "%25")),
                None,
            )
            .await;
        assert_eq!(found["total"], total, "activity={query}: {found}");
    }
    let (_, window) = app
        .call(
            Some(&admin),
            Method::GET,
            "/api/v1/sessions?started_from=2024-05-02T00:00:00Z&started_to=2024-05-04T00:00:00Z",
            None,
        )
        .await;
    assert_eq!(window["total"], 2, "{window}");
    let (_, by_subject) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions?subject_id={}", subject_ids[1]),
            None,
        )
        .await;
    assert_eq!(by_subject["total"], 2);
    let (_, by_study) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions?study_id={other_id}"),
            None,
        )
        .await;
    assert_eq!(by_study["total"], 0);
    let (_, newest) = app
        .call(Some(&admin), Method::GET, "/api/v1/sessions?limit=1", None)
        .await;
    assert_eq!(
        newest["items"][0]["started_at"], "2024-05-04T09:00:00Z",
        "newest first"
    );
}
on_both_backends!(lists_paginate_and_filter);

async fn tokens_are_shown_once_and_revocable(app: TestApp) {
    let admin = app.admin_token().await;
    let (s, created) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/tokens",
            Some(json!({"name": "script"})),
        )
        .await;
    assert_eq!(s, StatusCode::CREATED);
    let secret = created["token"].as_str().unwrap().to_string();
    let (s, me) = app
        .call(Some(&secret), Method::GET, "/api/v1/me", None)
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(me["username"], "admin");
    let (_, list) = app
        .call(Some(&admin), Method::GET, "/api/v1/tokens", None)
        .await;
    let text = list.to_string();
    assert!(
        !text.contains(&secret),
        "a token list never shows the secret"
    );
    assert!(text.contains("script"));
    let id = created["id"].as_i64().unwrap();
    let (s, _) = app
        .call(
            Some(&admin),
            Method::DELETE,
            &format!("/api/v1/tokens/{id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    let (s, problem) = app
        .call(Some(&secret), Method::GET, "/api/v1/me", None)
        .await;
    assert_eq!(s, StatusCode::UNAUTHORIZED);
    assert_eq!(problem["code"], "unauthenticated");
    // The stored form is a hash, not the secret.
    let stored: Vec<String> = server::on_pool!(&app.db, pool => sqlx::query_scalar::<_, String>("select token_hash from api_tokens")
        .fetch_all(pool)
        .await)
    .unwrap();
    assert!(stored.iter().all(|h| h.len() == 64 && !h.contains(&secret)));
}
on_both_backends!(tokens_are_shown_once_and_revocable);

async fn users_crud_and_password_change(app: TestApp) {
    let admin = app.admin_token().await;
    let (id, token) = app.user_with_token(&admin, "sam", "student").await;
    let (s, list) = app
        .call(Some(&admin), Method::GET, "/api/v1/users", None)
        .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(list["total"], 2);
    assert!(
        !list.to_string().contains("password"),
        "no hash leaves the server"
    );
    let (s, _) = app
        .call(
            Some(&token),
            Method::PATCH,
            &format!("/api/v1/users/{id}"),
            Some(json!({"password": "a-new-password-1"})),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "anyone may change their own password");
    let (s, _) = app
        .call(
            Some(&token),
            Method::PATCH,
            &format!("/api/v1/users/{id}"),
            Some(json!({"role": "admin"})),
        )
        .await;
    assert_eq!(s, StatusCode::FORBIDDEN, "but not their role");
    let (s, _) = app
        .call(
            Some(&admin),
            Method::PATCH,
            &format!("/api/v1/users/{id}"),
            Some(json!({"role": "researcher"})),
        )
        .await;
    assert_eq!(s, StatusCode::OK);
    let new_token = app.login_token("sam", "a-new-password-1").await;
    let (_, me) = app
        .call(Some(&new_token), Method::GET, "/api/v1/me", None)
        .await;
    assert_eq!(me["role"], "researcher");
    let (s, _) = app
        .call(
            Some(&admin),
            Method::DELETE,
            &format!("/api/v1/users/{id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::NO_CONTENT);
    let (s, _) = app
        .call(Some(&new_token), Method::GET, "/api/v1/me", None)
        .await;
    assert_eq!(
        s,
        StatusCode::UNAUTHORIZED,
        "a deleted user's tokens die with them"
    );
}
on_both_backends!(users_crud_and_password_change);
