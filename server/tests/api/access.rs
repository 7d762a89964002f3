//! The role × route × study matrix, table-driven: admin, researcher member,
//! student member, non-member researcher, anonymous, revoked token, expired session.

use reqwest::{Method, StatusCode};
use serde_json::{Value, json};

use crate::helpers::TestApp;
use crate::on_both_backends;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Who {
    Admin,
    Researcher,
    Student,
    Outsider,
    Anonymous,
    Revoked,
    Expired,
}

/// A placement of its own for each writer's stream (one stream per placement).
fn placement_of(who: &str) -> &'static str {
    match who {
        "Admin" => "wrist",
        "Researcher" => "hand",
        "Student" => "forearm",
        "Outsider" => "shoulder",
        "Anonymous" => "hip",
        "Revoked" => "head",
        _ => "back",
    }
}

const EVERYONE: [Who; 7] = [
    Who::Admin,
    Who::Researcher,
    Who::Student,
    Who::Outsider,
    Who::Anonymous,
    Who::Revoked,
    Who::Expired,
];

/// What each caller should get for a study-scoped read or write.
fn expected(who: Who, write: bool) -> StatusCode {
    match who {
        Who::Admin | Who::Researcher => StatusCode::OK,
        Who::Student if write => StatusCode::FORBIDDEN,
        Who::Student => StatusCode::OK,
        Who::Outsider => StatusCode::NOT_FOUND,
        Who::Anonymous | Who::Revoked | Who::Expired => StatusCode::UNAUTHORIZED,
    }
}

/// What each caller should get for a platform-level route.
fn expected_global(who: Who, allowed: &[Who]) -> StatusCode {
    match who {
        Who::Anonymous | Who::Revoked | Who::Expired => StatusCode::UNAUTHORIZED,
        w if allowed.contains(&w) => StatusCode::OK,
        _ => StatusCode::FORBIDDEN,
    }
}

struct Callers {
    tokens: Vec<(Who, Option<String>)>,
    expired_cookie: String,
}

impl Callers {
    async fn send(
        &self,
        app: &TestApp,
        who: Who,
        method: Method,
        path: &str,
        body: Option<Value>,
    ) -> (StatusCode, Value) {
        if who == Who::Expired {
            let mut req = reqwest::Client::new()
                .request(method, app.url(path))
                .header(
                    "cookie",
                    format!("vibrolab_session={}", self.expired_cookie),
                )
                .header("x-requested-with", "vibrolab");
            if let Some(b) = body {
                req = req.json(&b);
            }
            let r = req.send().await.unwrap();
            let status = r.status();
            return (status, r.json().await.unwrap_or(Value::Null));
        }
        let token = self
            .tokens
            .iter()
            .find(|(w, _)| *w == who)
            .and_then(|(_, t)| t.clone());
        app.call(token.as_deref(), method, path, body).await
    }
}

fn success(s: StatusCode) -> StatusCode {
    if s.is_success() { StatusCode::OK } else { s }
}

async fn role_route_study_matrix(app: TestApp) {
    let admin = app.admin_token().await;
    let (researcher_id, researcher) = app.user_with_token(&admin, "member-r", "researcher").await;
    let (student_id, student) = app.user_with_token(&admin, "member-s", "student").await;
    let (_, outsider) = app.user_with_token(&admin, "outsider", "researcher").await;
    let (_, revoked) = app.user_with_token(&admin, "revoked", "researcher").await;

    let (_, study) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/studies",
            Some(json!({"name": "Matrix"})),
        )
        .await;
    let study_id = study["id"].as_i64().unwrap();
    for (user_id, role) in [(researcher_id, "researcher"), (student_id, "student")] {
        let (s, m) = app
            .call(
                Some(&admin),
                Method::POST,
                &format!("/api/v1/studies/{study_id}/members"),
                Some(json!({"user_id": user_id, "role": role})),
            )
            .await;
        assert_eq!(s, StatusCode::CREATED, "{m}");
    }
    let (s, _) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!("/api/v1/studies/{study_id}/members"),
            Some(json!({"user_id": student_id, "role": "researcher"})),
        )
        .await;
    assert_eq!(
        s,
        StatusCode::UNPROCESSABLE_ENTITY,
        "a student account cannot be a researcher member"
    );
    let (s, _) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!("/api/v1/studies/{study_id}/members"),
            Some(json!({"user_id": student_id, "role": "student"})),
        )
        .await;
    assert_eq!(s, StatusCode::CONFLICT, "already a member");
    // Revoke the revoked user's token.
    let (_, tokens) = app
        .call(Some(&revoked), Method::GET, "/api/v1/tokens", None)
        .await;
    let token_id = tokens[0]["id"].as_i64().unwrap();
    assert_eq!(
        app.call(
            Some(&revoked),
            Method::DELETE,
            &format!("/api/v1/tokens/{token_id}"),
            None
        )
        .await
        .0,
        StatusCode::NO_CONTENT
    );
    // An expired browser session, written as the server would have, but in the past.
    let expired_cookie = "vls_expired-session-secret".to_string();
    server::db::users::create_session(
        &app.db,
        researcher_id,
        &server::auth::secret_hash(&expired_cookie),
        server::db::now() - chrono::Duration::hours(1),
    )
    .await
    .unwrap();

    let (_, subject) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/subjects",
            Some(json!({"study_id": study_id, "code": "A"})),
        )
        .await;
    let subject_id = subject["id"].as_i64().unwrap();
    let (_, session) = app
        .call(
            Some(&admin),
            Method::POST,
            "/api/v1/sessions",
            Some(json!({"subject_id": subject_id, "activity": "drill"})),
        )
        .await;
    let session_id = session["id"].as_i64().unwrap();
    let (_, stream) = app
        .call(
            Some(&admin),
            Method::POST,
            &format!("/api/v1/sessions/{session_id}/streams"),
            Some(json!({"placement": "knee", "sample_rate_hz": 400})),
        )
        .await;
    let stream_id = stream["id"].as_i64().unwrap();

    let callers = Callers {
        tokens: vec![
            (Who::Admin, Some(admin.clone())),
            (Who::Researcher, Some(researcher)),
            (Who::Student, Some(student)),
            (Who::Outsider, Some(outsider)),
            (Who::Anonymous, None),
            (Who::Revoked, Some(revoked)),
        ],
        expired_cookie,
    };

    // (method, path, body-for-caller, is_write)
    type Body = fn(&str) -> Option<Value>;
    let none: Body = |_| None;
    let routes: Vec<(Method, String, Body, bool)> = vec![
        (
            Method::GET,
            format!("/api/v1/studies/{study_id}"),
            none,
            false,
        ),
        (
            Method::GET,
            format!("/api/v1/studies/{study_id}/members"),
            none,
            false,
        ),
        (
            Method::PATCH,
            format!("/api/v1/studies/{study_id}"),
            |w| Some(json!({"description": format!("by {w}")})),
            true,
        ),
        (
            Method::GET,
            format!("/api/v1/subjects/{subject_id}"),
            none,
            false,
        ),
        (
            Method::GET,
            format!("/api/v1/subjects/{subject_id}/export"),
            none,
            false,
        ),
        (
            Method::PATCH,
            format!("/api/v1/subjects/{subject_id}"),
            |w| Some(json!({"notes": format!("by {w}")})),
            true,
        ),
        (
            Method::GET,
            format!("/api/v1/sessions/{session_id}"),
            none,
            false,
        ),
        (
            Method::GET,
            format!("/api/v1/sessions/{session_id}/streams"),
            none,
            false,
        ),
        (
            Method::PATCH,
            format!("/api/v1/sessions/{session_id}"),
            |w| Some(json!({"notes": format!("by {w}")})),
            true,
        ),
        (
            Method::POST,
            format!("/api/v1/sessions/{session_id}/streams"),
            |w| Some(json!({"placement": placement_of(w), "sample_rate_hz": 100})),
            true,
        ),
        (
            Method::GET,
            format!("/api/v1/streams/{stream_id}"),
            none,
            false,
        ),
        (
            Method::PATCH,
            format!("/api/v1/streams/{stream_id}"),
            |w| Some(json!({"axis_orientation": w})),
            true,
        ),
        (
            Method::POST,
            "/api/v1/subjects".to_string(),
            |w| Some(json!({"study_id": 0, "code": w})),
            true,
        ),
        (
            Method::POST,
            "/api/v1/sessions".to_string(),
            |_| Some(json!({"subject_id": 0, "activity": "drill"})),
            true,
        ),
    ];
    let mut failures = Vec::new();
    for (method, path, body, write) in &routes {
        for who in EVERYONE {
            let label = format!("{who:?}");
            let mut b = body(&label);
            // Fill ids the closures cannot capture.
            if let Some(Value::Object(map)) = b.as_mut() {
                if map.contains_key("study_id") {
                    map.insert("study_id".into(), json!(study_id));
                }
                if map.contains_key("subject_id") {
                    map.insert("subject_id".into(), json!(subject_id));
                }
            }
            let (status, answer) = callers.send(&app, who, method.clone(), path, b).await;
            let want = expected(who, *write);
            if success(status) != want {
                failures.push(format!(
                    "{who:?} {method} {path}: got {status}, want {want} ({answer})"
                ));
            }
            if !status.is_success() && answer["code"].as_str().is_none() {
                failures.push(format!(
                    "{who:?} {method} {path}: error without problem+json code"
                ));
            }
        }
    }

    // Platform-level routes.
    let globals: Vec<(Method, &str, Body, &[Who])> = vec![
        (Method::GET, "/api/v1/users", none, &[Who::Admin]),
        (
            Method::POST,
            "/api/v1/users",
            |w| {
                Some(
                    json!({"username": format!("new-{}", w.to_lowercase()), "password": "long-enough-password", "role": "student"}),
                )
            },
            &[Who::Admin],
        ),
        (
            Method::POST,
            "/api/v1/studies",
            |w| Some(json!({"name": format!("study by {w}")})),
            &[Who::Admin, Who::Researcher, Who::Outsider],
        ),
        (
            Method::GET,
            "/api/v1/sensors",
            none,
            &[Who::Admin, Who::Researcher, Who::Student, Who::Outsider],
        ),
        (
            Method::POST,
            "/api/v1/sensors",
            |w| Some(json!({"model": "ADXL345", "serial": format!("s-{w}"), "range_g": 16})),
            &[Who::Admin, Who::Researcher, Who::Outsider],
        ),
        (
            Method::POST,
            "/api/v1/tokens",
            |w| Some(json!({"name": w})),
            &[Who::Admin, Who::Researcher, Who::Student, Who::Outsider],
        ),
        (
            Method::GET,
            "/api/v1/me",
            none,
            &[Who::Admin, Who::Researcher, Who::Student, Who::Outsider],
        ),
    ];
    for (method, path, body, allowed) in &globals {
        for who in EVERYONE {
            let (status, answer) = callers
                .send(&app, who, method.clone(), path, body(&format!("{who:?}")))
                .await;
            let want = expected_global(who, allowed);
            if success(status) != want {
                failures.push(format!(
                    "{who:?} {method} {path}: got {status}, want {want} ({answer})"
                ));
            }
        }
    }

    // Lists show only what a caller may see.
    // Members see every subject and session of the study (as the admin does); the outsider
    // sees the ones of the study they created, none of this one.
    let (_, all_subjects) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/subjects?study_id={study_id}"),
            None,
        )
        .await;
    let (_, all_sessions) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/sessions?study_id={study_id}"),
            None,
        )
        .await;
    assert!(
        all_subjects["total"].as_i64().unwrap() >= 1
            && all_sessions["total"].as_i64().unwrap() >= 1
    );
    for (who, member) in [
        (Who::Researcher, true),
        (Who::Student, true),
        (Who::Outsider, false),
    ] {
        let (_, subjects) = callers
            .send(
                &app,
                who,
                Method::GET,
                &format!("/api/v1/subjects?study_id={study_id}"),
                None,
            )
            .await;
        let (_, sessions) = callers
            .send(
                &app,
                who,
                Method::GET,
                &format!("/api/v1/sessions?study_id={study_id}"),
                None,
            )
            .await;
        let (want_subjects, want_sessions) = if member {
            (all_subjects["total"].clone(), all_sessions["total"].clone())
        } else {
            (json!(0), json!(0))
        };
        if subjects["total"] != want_subjects || sessions["total"] != want_sessions {
            failures.push(format!("{who:?} sees {} subjects and {} sessions of the study, want {want_subjects} and {want_sessions}", subjects["total"], sessions["total"]));
        }
    }

    // Deletion: student and outsider refused, nothing removed.
    for (who, want) in [
        (Who::Student, StatusCode::FORBIDDEN),
        (Who::Outsider, StatusCode::NOT_FOUND),
    ] {
        for path in [
            format!("/api/v1/streams/{stream_id}"),
            format!("/api/v1/sessions/{session_id}"),
            format!("/api/v1/subjects/{subject_id}"),
            format!("/api/v1/studies/{study_id}"),
        ] {
            let (status, _) = callers.send(&app, who, Method::DELETE, &path, None).await;
            if status != want {
                failures.push(format!("{who:?} DELETE {path}: got {status}, want {want}"));
            }
        }
    }
    let (s, _) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream_id}"),
            None,
        )
        .await;
    assert_eq!(s, StatusCode::OK, "refused deletions changed nothing");
    assert!(
        failures.is_empty(),
        "access matrix violations:\n{}",
        failures.join("\n")
    );
}
on_both_backends!(role_route_study_matrix);

async fn cookie_sessions_need_the_csrf_header(app: TestApp) {
    let client = reqwest::Client::builder()
        .cookie_store(true)
        .build()
        .unwrap();
    let r = client
        .post(app.url("/api/v1/auth/login"))
        .json(&json!({"username": "admin", "password": crate::helpers::ADMIN_PASSWORD}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let cookie = r
        .headers()
        .get("set-cookie")
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    assert!(
        cookie.contains("HttpOnly") && cookie.contains("SameSite=Strict"),
        "{cookie}"
    );
    let r = client.get(app.url("/api/v1/me")).send().await.unwrap();
    assert_eq!(
        r.status(),
        StatusCode::OK,
        "a cookie reads without the header"
    );
    let r = client
        .post(app.url("/api/v1/studies"))
        .json(&json!({"name": "csrf"}))
        .send()
        .await
        .unwrap();
    assert_eq!(
        r.status(),
        StatusCode::FORBIDDEN,
        "a cookie write without the CSRF header is refused"
    );
    let r = client
        .post(app.url("/api/v1/studies"))
        .header("x-requested-with", "vibrolab")
        .json(&json!({"name": "csrf"}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let r = client
        .post(app.url("/api/v1/auth/logout"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    let r = client.get(app.url("/api/v1/me")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::UNAUTHORIZED, "signed out");
}
on_both_backends!(cookie_sessions_need_the_csrf_header);

async fn failed_logins_are_rate_limited(app: TestApp) {
    for _ in 0..5 {
        let (s, _) = app
            .call(
                None,
                Method::POST,
                "/api/v1/auth/login",
                Some(json!({"username": "admin", "password": "wrong-password"})),
            )
            .await;
        assert_eq!(s, StatusCode::UNAUTHORIZED);
    }
    let (s, problem) = app
        .call(
            None,
            Method::POST,
            "/api/v1/auth/login",
            Some(json!({"username": "admin", "password": crate::helpers::ADMIN_PASSWORD})),
        )
        .await;
    assert_eq!(
        s,
        StatusCode::TOO_MANY_REQUESTS,
        "even the right password waits out the window"
    );
    assert_eq!(problem["code"], "rate_limited");
}
on_both_backends!(failed_logins_are_rate_limited);
