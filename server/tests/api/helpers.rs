//! Spawning a real server on port 0 over a fresh database (SQLite file or a new
//! PostgreSQL database), and typed request helpers.

use std::path::PathBuf;

use reqwest::{Client, Method, StatusCode};
use serde_json::{Value, json};
use server::config::Config;
use server::db::Db;
use server::startup::Application;

pub const ADMIN_PASSWORD: &str = "admin-password-for-tests";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

#[path = "../support/database.rs"]
mod database;
pub use database::postgres_url;
use database::{unique, with_database};

/// A running server and a client for it.
pub struct TestApp {
    pub base: String,
    pub db: Db,
    data_dir: PathBuf,
    pg_database: Option<(String, String)>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
}

impl TestApp {
    /// `sqlite` or `postgres`, for naming artefacts.
    pub fn backend_name(&self) -> &'static str {
        if self.pg_database.is_some() {
            "postgres"
        } else {
            "sqlite"
        }
    }

    /// Spawns a server on `backend`; None when PostgreSQL is not configured (reason printed).
    pub async fn spawn(backend: Backend) -> Option<Self> {
        Self::spawn_with(backend, |_| {}).await
    }

    /// As [`TestApp::spawn`], letting the test adjust the configuration.
    pub async fn spawn_with(backend: Backend, adjust: impl FnOnce(&mut Config)) -> Option<Self> {
        let data_dir = std::env::temp_dir().join(unique("vibrolab_test"));
        let (db, pg_database) = match backend {
            Backend::Sqlite => (
                Db::open_sqlite_in(&data_dir).await.expect("open sqlite"),
                None,
            ),
            Backend::Postgres => {
                let admin_url = postgres_url()?;
                let name = unique("vibrolab_test");
                let admin = sqlx::PgPool::connect(&admin_url)
                    .await
                    .expect("connect to test postgres");
                sqlx::query(sqlx::AssertSqlSafe(format!("create database {name}")))
                    .execute(&admin)
                    .await
                    .expect("create database");
                admin.close().await;
                let url = with_database(&admin_url, &name);
                (
                    Db::connect(&url).await.expect("connect test database"),
                    Some((admin_url, name)),
                )
            }
        };
        let mut config = Config::for_tests(data_dir.clone(), None);
        adjust(&mut config);
        let app = Application::build_with_db(config, db.clone())
            .await
            .expect("build app");
        let base = format!("http://{}", app.local_addr());
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(app.run_until(async move {
            let _ = rx.await;
        }));
        Some(Self {
            base,
            db,
            data_dir,
            pg_database,
            shutdown: Some(tx),
        })
    }

    /// A second server on this app's PostgreSQL database, with its own pool and live
    /// hub: another replica behind the same load balancer. Drop it before `self`.
    pub async fn spawn_replica(&self) -> Self {
        let (admin_url, name) = self
            .pg_database
            .as_ref()
            .expect("replicas share a PostgreSQL database");
        let db = Db::connect(&with_database(admin_url, name))
            .await
            .expect("connect the replica");
        let data_dir = std::env::temp_dir().join(unique("vibrolab_replica"));
        let config = Config::for_tests(data_dir.clone(), None);
        let app = Application::build_with_db(config, db.clone())
            .await
            .expect("build the replica");
        let base = format!("http://{}", app.local_addr());
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(app.run_until(async move {
            let _ = rx.await;
        }));
        Self {
            base,
            db,
            data_dir,
            pg_database: None,
            shutdown: Some(tx),
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// A token for the admin.
    pub async fn admin_token(&self) -> String {
        self.login_token("admin", ADMIN_PASSWORD).await
    }

    /// Signs in with a fresh cookie jar and creates a token.
    pub async fn login_token(&self, username: &str, password: &str) -> String {
        let client = Client::builder()
            .cookie_store(true)
            .build()
            .expect("client");
        let r = client
            .post(self.url("/api/v1/auth/login"))
            .json(&json!({"username": username, "password": password}))
            .send()
            .await
            .expect("login");
        assert_eq!(r.status(), StatusCode::OK, "login of {username}");
        let r = client
            .post(self.url("/api/v1/tokens"))
            .header("x-requested-with", "vibrolab")
            .json(&json!({"name": "test"}))
            .send()
            .await
            .expect("token");
        assert_eq!(r.status(), StatusCode::CREATED);
        let body: Value = r.json().await.expect("token json");
        body["token"].as_str().expect("token string").to_string()
    }

    /// Sends `method path` with a bearer token and optional JSON body; returns status and JSON (or Null).
    pub async fn call(
        &self,
        token: Option<&str>,
        method: Method,
        path: &str,
        body: Option<Value>,
    ) -> (StatusCode, Value) {
        let mut req = Client::new().request(method, self.url(path));
        if let Some(t) = token {
            req = req.bearer_auth(t);
        }
        if let Some(b) = body {
            req = req.json(&b);
        }
        let r = req.send().await.expect("request");
        let status = r.status();
        let text = r.text().await.unwrap_or_default();
        (status, serde_json::from_str(&text).unwrap_or(Value::Null))
    }

    /// Runs `sql` (one or more statements, no parameters) on the app's database,
    /// whichever backend it is: rows written the way an older version wrote them.
    pub async fn execute_sql(&self, sql: &str) {
        let sql = sqlx::AssertSqlSafe(sql.to_string());
        match &self.db {
            Db::Sqlite(pool) => sqlx::raw_sql(sql).execute(pool).await.map(|_| ()),
            Db::Postgres(pool) => sqlx::raw_sql(sql).execute(pool).await.map(|_| ()),
        }
        .unwrap_or_else(|e| panic!("executing test SQL: {e}"));
    }

    /// POSTs `body` to `path`, asserts 201 Created and returns the new resource's id.
    pub async fn create(&self, token: &str, path: &str, body: Value) -> i64 {
        let (status, created) = self.call(Some(token), Method::POST, path, Some(body)).await;
        assert_eq!(status, StatusCode::CREATED, "POST {path}: {created}");
        created["id"].as_i64().expect("id")
    }

    /// A new study (named `study`) with subject "A" and one drill session; returns the session id.
    pub async fn new_session(&self, token: &str, study: &str) -> i64 {
        let study_id = self
            .create(token, "/api/v1/studies", json!({"name": study}))
            .await;
        let subject_id = self
            .create(
                token,
                "/api/v1/subjects",
                json!({"study_id": study_id, "code": "A"}),
            )
            .await;
        self.create(
            token,
            "/api/v1/sessions",
            json!({"subject_id": subject_id, "activity": "drill"}),
        )
        .await
    }

    /// A new stream at `placement` in a fresh session; returns the stream id.
    pub async fn new_stream(&self, token: &str, placement: &str, sample_rate_hz: f64) -> i64 {
        let session = self
            .new_session(token, &format!("study for {placement}"))
            .await;
        self.create(
            token,
            &format!("/api/v1/sessions/{session}/streams"),
            json!({"placement": placement, "sample_rate_hz": sample_rate_hz}),
        )
        .await
    }

    /// Creates a user with a role and returns (id, token).
    pub async fn user_with_token(&self, admin: &str, username: &str, role: &str) -> (i64, String) {
        let password = format!("{username}-password-123");
        let (s, u) = self
            .call(
                Some(admin),
                Method::POST,
                "/api/v1/users",
                Some(json!({"username": username, "password": password, "role": role})),
            )
            .await;
        assert_eq!(s, StatusCode::CREATED, "create user {username}: {u}");
        (
            u["id"].as_i64().expect("id"),
            self.login_token(username, &password).await,
        )
    }
}

/// A JSON array of numbers as `Vec<f64>` (panics, in a test, on anything else).
pub fn floats(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect()
}

impl Drop for TestApp {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        let _ = std::fs::remove_dir_all(&self.data_dir);
        if let Some((admin_url, name)) = self.pg_database.take() {
            let db = self.db.clone();
            // Drop the per-test database from a separate runtime: Drop cannot await.
            let _ = std::thread::spawn(move || {
                let Ok(rt) = tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                else {
                    return;
                };
                rt.block_on(async move {
                    db.close().await;
                    if let Ok(admin) = sqlx::PgPool::connect(&admin_url).await {
                        let _ = sqlx::query(sqlx::AssertSqlSafe(format!(
                            "drop database if exists {name} with (force)"
                        )))
                        .execute(&admin)
                        .await;
                        admin.close().await;
                    }
                });
            })
            .join();
        }
    }
}

/// Generates one test per backend from `async fn body(app: TestApp)`.
#[macro_export]
macro_rules! on_both_backends {
    ($name:ident) => {
        mod $name {
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                let app = $crate::helpers::TestApp::spawn($crate::helpers::Backend::Sqlite)
                    .await
                    .expect("sqlite app");
                super::$name(app).await;
            }

            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn postgres() {
                let Some(app) =
                    $crate::helpers::TestApp::spawn($crate::helpers::Backend::Postgres).await
                else {
                    return;
                };
                super::$name(app).await;
            }
        }
    };
}

/// `vibrolab analyze FILE --json`, run as a user runs it: the exposure document.
pub fn analyze_json(path: &std::path::Path) -> Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vibrolab"))
        .arg("analyze")
        .arg(path)
        .arg("--json")
        .output()
        .expect("run vibrolab analyze");
    assert!(
        out.status.success(),
        "analyze {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("analyze --json")
}

/// Asserts `got` within `rel` (relative) of `want`, naming `what`.
pub fn assert_within(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got / want - 1.0).abs() <= rel,
        "{what}: got {got}, want {want} (±{:.3} %)",
        100.0 * rel
    );
}

impl TestApp {
    /// A new study and session holding one `elbow` stream declared at
    /// `sample_rate_hz`, with `capture` uploaded to it: (stream id, upload summary).
    pub async fn upload_capture(
        &self,
        token: &str,
        study: &str,
        sample_rate_hz: f64,
        capture: Vec<u8>,
    ) -> (i64, Value) {
        let session = self.new_session(token, study).await;
        let stream = self
            .create(
                token,
                &format!("/api/v1/sessions/{session}/streams"),
                json!({"placement": "elbow", "sample_rate_hz": sample_rate_hz}),
            )
            .await;
        let (status, summary) = self.post_samples(token, stream, "", capture).await;
        assert_eq!(status, StatusCode::OK, "upload for {study}: {summary}");
        (stream, summary)
    }

    /// `POST /streams/{stream}/samples?{query}` with `body` as it is: the status and
    /// the answer (the upload summary, or the problem).
    pub async fn post_samples(
        &self,
        token: &str,
        stream: i64,
        query: &str,
        body: Vec<u8>,
    ) -> (StatusCode, Value) {
        self.post_body(
            token,
            &format!("/api/v1/streams/{stream}/samples?{query}"),
            body,
        )
        .await
    }

    /// Loads the demo and answers its first session whose condition `pick`s, with that
    /// session's streams.
    pub async fn demo_session(&self, token: &str, pick: impl Fn(&str) -> bool) -> (i64, Value) {
        server::demo::load(&self.db).await.expect("demo");
        let (_, sessions) = self
            .call(Some(token), Method::GET, "/api/v1/sessions?limit=100", None)
            .await;
        let session = sessions["items"]
            .as_array()
            .expect("sessions")
            .iter()
            .find(|s| pick(s["condition"].as_str().unwrap_or_default()))
            .unwrap_or_else(|| panic!("no such demo session in {sessions}"))["id"]
            .as_i64()
            .expect("id");
        let (_, streams) = self
            .call(
                Some(token),
                Method::GET,
                &format!("/api/v1/sessions/{session}/streams"),
                None,
            )
            .await;
        (session, streams)
    }

    /// `POST path` with `body` as it is (a file's bytes, not JSON): the status and the
    /// JSON answer.
    pub async fn post_body(&self, token: &str, path: &str, body: Vec<u8>) -> (StatusCode, Value) {
        let r = Client::new()
            .post(self.url(path))
            .bearer_auth(token)
            .body(body)
            .send()
            .await
            .expect("upload");
        let status = r.status();
        (status, r.json().await.expect("upload answer"))
    }

    /// `GET /streams/{stream}/exposure?kind=hand-arm`, which must answer 200.
    pub async fn hand_arm_exposure(&self, token: &str, stream: i64) -> Value {
        let (s, doc) = self
            .call(
                Some(token),
                Method::GET,
                &format!("/api/v1/streams/{stream}/exposure?kind=hand-arm"),
                None,
            )
            .await;
        assert_eq!(s, StatusCode::OK, "exposure of stream {stream}: {doc}");
        doc
    }
}
