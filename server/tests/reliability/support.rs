//! Spawning the real `vibrolab serve` binary over a database that outlives it,
//! killing it, and the clients the tests drive it with (HTTP, WebSocket ingest).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

pub const ADMIN_PASSWORD: &str = "admin-password-for-reliability";
/// ADXL345 full resolution, m/s² per count.
pub const QUANTUM: f64 = 0.038246;

#[path = "../support/database.rs"]
mod database;
pub use database::{unique, with_database};

/// A database that outlives the server processes: a SQLite data dir, or a PostgreSQL
/// database created for the test (dropped on drop).
pub enum Target {
    Sqlite { dir: PathBuf },
    Postgres { admin_url: String, name: String },
}

impl Target {
    pub fn sqlite() -> Self {
        let dir = std::env::temp_dir().join(unique("vibrolab_rel"));
        std::fs::create_dir_all(&dir).expect("temp dir");
        Target::Sqlite { dir }
    }

    /// A fresh database on `VIBROLAB_TEST_POSTGRES_URL`; None (reason printed) when unset.
    pub async fn postgres() -> Option<Self> {
        let admin_url = match std::env::var("VIBROLAB_TEST_POSTGRES_URL") {
            Ok(u) if !u.is_empty() => u,
            _ => {
                eprintln!(
                    "SKIPPED: VIBROLAB_TEST_POSTGRES_URL is not set, so the PostgreSQL variant does not run"
                );
                return None;
            }
        };
        let name = unique("vibrolab_rel");
        let admin = sqlx::PgPool::connect(&admin_url)
            .await
            .expect("connect to test postgres");
        sqlx::query(sqlx::AssertSqlSafe(format!("create database {name}")))
            .execute(&admin)
            .await
            .expect("create database");
        admin.close().await;
        Some(Target::Postgres { admin_url, name })
    }

    pub fn label(&self) -> &'static str {
        match self {
            Target::Sqlite { .. } => "sqlite",
            Target::Postgres { .. } => "postgres",
        }
    }

    /// The database URL the server and the checks use.
    pub fn url(&self) -> String {
        match self {
            Target::Sqlite { dir } => format!("sqlite://{}", dir.join("vibrolab.db").display()),
            Target::Postgres { admin_url, name } => with_database(admin_url, name),
        }
    }

    /// Where server logs go.
    pub fn log_dir(&self) -> PathBuf {
        match self {
            Target::Sqlite { dir } => dir.clone(),
            Target::Postgres { .. } => std::env::temp_dir(),
        }
    }
}

impl Drop for Target {
    fn drop(&mut self) {
        match self {
            Target::Sqlite { dir } => {
                if std::env::var_os("VIBROLAB_KEEP_TEST_DATA").is_none() {
                    let _ = std::fs::remove_dir_all(dir);
                }
            }
            Target::Postgres { admin_url, name } => {
                let (admin_url, name) = (admin_url.clone(), name.clone());
                // Drop cannot await: a thread with its own runtime.
                let _ = std::thread::spawn(move || {
                    let rt = tokio::runtime::Builder::new_current_thread()
                        .enable_all()
                        .build()
                        .expect("runtime");
                    rt.block_on(async {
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
}

/// A running `vibrolab serve` child process.
pub struct Server {
    child: Option<Child>,
    pub base: String,
    pub log: PathBuf,
}

impl Server {
    /// Starts the binary on the database `url` with extra environment, and waits until it listens.
    // The child moves into the returned Server, whose kill (and Drop) waits for it.
    #[allow(clippy::zombie_processes)]
    pub async fn start(url: &str, log_dir: &Path, env: &[(&str, &str)]) -> Server {
        let log = log_dir.join(unique("server") + ".log");
        let file = std::fs::File::create(&log).expect("log file");
        let mut command = Command::new(env!("CARGO_BIN_EXE_vibrolab"));
        command
            .arg("serve")
            .env("VIBROLAB_ADDR", "127.0.0.1:0")
            .env("VIBROLAB_DATABASE_URL", url)
            .env("VIBROLAB_ADMIN_PASSWORD", ADMIN_PASSWORD)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(file);
        if let Some(dir) = url
            .strip_prefix("sqlite://")
            .and_then(|p| Path::new(p).parent())
        {
            command.env("VIBROLAB_DATA_DIR", dir);
        }
        for (k, v) in env {
            command.env(k, v);
        }
        let mut child = command.spawn().expect("spawn vibrolab serve");
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            if let Some(at) = text.find("listening on http://") {
                let rest = &text[at + "listening on http://".len()..];
                let addr = rest.split('/').next().unwrap_or_default().to_string();
                return Server {
                    child: Some(child),
                    base: format!("http://{addr}"),
                    log,
                };
            }
            if Instant::now() >= deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("the server did not start within 60 s; log:\n{text}");
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// A cloneable handle for clients.
    pub fn api(&self) -> Api {
        Api {
            base: self.base.clone(),
        }
    }

    /// SIGKILL: no shutdown hook, no drain, no checkpoint.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            child.kill().expect("SIGKILL the server");
            let _ = child.wait();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
        let _ = std::fs::remove_file(&self.log);
    }
}

/// Where a server answers (cloneable into client tasks).
#[derive(Clone, Debug)]
pub struct Api {
    pub base: String,
}

impl Api {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn ws_url(&self, path: &str) -> String {
        format!("{}{path}", self.base.replace("http://", "ws://"))
    }
}

/// Signs in as admin and creates an API token (stored in the database, so it survives restarts).
pub async fn admin_token(server: &Api) -> String {
    let client = Client::builder()
        .cookie_store(true)
        .build()
        .expect("client");
    let r = client
        .post(server.url("/api/v1/auth/login"))
        .json(&json!({"username": "admin", "password": ADMIN_PASSWORD}))
        .send()
        .await
        .expect("login");
    assert_eq!(r.status(), StatusCode::OK, "admin login");
    let r = client
        .post(server.url("/api/v1/tokens"))
        .header("x-requested-with", "vibrolab")
        .json(&json!({"name": "reliability"}))
        .send()
        .await
        .expect("token");
    assert_eq!(r.status(), StatusCode::CREATED);
    let body: Value = r.json().await.expect("token json");
    body["token"].as_str().expect("token").to_string()
}

/// POST JSON, expect 201, return the id.
pub async fn create(server: &Api, token: &str, path: &str, body: Value) -> i64 {
    let r = Client::new()
        .post(server.url(path))
        .bearer_auth(token)
        .json(&body)
        .send()
        .await
        .expect("create");
    let status = r.status();
    let v: Value = r.json().await.unwrap_or(Value::Null);
    assert_eq!(status, StatusCode::CREATED, "POST {path}: {v}");
    v["id"].as_i64().expect("id")
}

/// A study, subject and session; returns the session id.
pub async fn new_session(server: &Api, token: &str) -> i64 {
    let study = create(
        server,
        token,
        "/api/v1/studies",
        json!({"name": unique("study")}),
    )
    .await;
    let subject = create(
        server,
        token,
        "/api/v1/subjects",
        json!({"study_id": study, "code": "A"}),
    )
    .await;
    create(
        server,
        token,
        "/api/v1/sessions",
        json!({"subject_id": subject, "activity": "drill"}),
    )
    .await
}

/// A stream at the handle of a session of its own (a session holds one stream per
/// placement, and the placements are a closed set): returns the stream id.
pub async fn new_stream(server: &Api, token: &str) -> i64 {
    let session = new_session(server, token).await;
    create(
        server,
        token,
        &format!("/api/v1/sessions/{session}/streams"),
        json!({"placement": "handle", "sample_rate_hz": 1000.0}),
    )
    .await
}

/// GET with a token: status and JSON body.
pub async fn get_json(server: &Api, token: &str, path: &str) -> (StatusCode, Value) {
    let r = Client::new()
        .get(server.url(path))
        .bearer_auth(token)
        .send()
        .await
        .expect("GET");
    let status = r.status();
    (status, r.json().await.unwrap_or(Value::Null))
}

/// A stream's stored samples as (t_s, x, y, z) columns.
pub async fn samples(server: &Api, token: &str, stream: i64) -> [Vec<f64>; 4] {
    let (status, v) = get_json(server, token, &format!("/api/v1/streams/{stream}/samples")).await;
    assert_eq!(status, StatusCode::OK, "samples of stream {stream}: {v}");
    let col = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    [col("t_s"), col("x_m_s2"), col("y_m_s2"), col("z_m_s2")]
}

pub type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Opens the ingest WebSocket; the hello, or the handshake's HTTP error.
pub async fn connect_ws(
    server: &Api,
    token: &str,
    stream: i64,
) -> Result<(Socket, Value), tokio_tungstenite::tungstenite::Error> {
    let mut request = server
        .ws_url(&format!("/api/v1/streams/{stream}/ingest"))
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "authorization",
        format!("Bearer {token}").parse().expect("header"),
    );
    let (mut socket, _) = tokio_tungstenite::connect_async(request).await?;
    match next_json(&mut socket).await {
        Some(hello) => Ok((socket, hello)),
        None => Err(tokio_tungstenite::tungstenite::Error::ConnectionClosed),
    }
}

/// The next JSON text frame; None when the connection ends.
pub async fn next_json(socket: &mut Socket) -> Option<Value> {
    loop {
        match socket.next().await? {
            Ok(Message::Text(t)) => return serde_json::from_str(t.as_str()).ok(),
            Ok(Message::Ping(_) | Message::Pong(_)) => continue,
            Ok(Message::Close(_)) | Err(_) => return None,
            Ok(_) => continue,
        }
    }
}

/// Samples per batch in the ingest tests.
pub const BATCH: usize = 500;
/// Sample period (s).
pub const DT: f64 = 1e-3;

/// The counts of batch `seq` of client `key`: deterministic, so the test knows what must be stored.
pub fn batch_counts(key: u64, seq: u64, n: usize) -> Vec<[i32; 3]> {
    (0..n as u64)
        .map(|i| {
            let h = (key * 1_000_003 + seq * 7_919 + i * 31).wrapping_mul(2_654_435_761) % 4001;
            let v = h as i32 - 2000;
            [v, (v * 7) % 1500, 256 + (v % 97)]
        })
        .collect()
}

/// A binary VLB1 batch frame (docs/ingest-protocol.md).
pub fn binary_frame(seq: u64, t0_s: f64, counts: &[[i32; 3]]) -> Vec<u8> {
    let mut f = Vec::with_capacity(40 + 12 * counts.len());
    f.extend_from_slice(b"VLB1");
    f.extend_from_slice(&seq.to_le_bytes());
    f.extend_from_slice(&t0_s.to_le_bytes());
    f.extend_from_slice(&DT.to_le_bytes());
    f.extend_from_slice(&QUANTUM.to_le_bytes());
    f.extend_from_slice(&(counts.len() as u32).to_le_bytes());
    for c in counts {
        for v in c {
            f.extend_from_slice(&v.to_le_bytes());
        }
    }
    f
}

/// Sends batch `seq` of client `key` as binary.
pub async fn send_batch(socket: &mut Socket, key: u64, seq: u64) -> bool {
    let frame = binary_frame(
        seq,
        seq as f64 * BATCH as f64 * DT,
        &batch_counts(key, seq, BATCH),
    );
    socket.send(Message::Binary(frame.into())).await.is_ok()
}

/// Asserts that `stored` holds exactly batches `0..batches` of client `key`, in order, once.
pub fn assert_exactly_batches(stored: &[Vec<f64>; 4], key: u64, batches: u64, what: &str) {
    let n = stored[0].len();
    assert_eq!(
        n,
        batches as usize * BATCH,
        "{what}: {n} samples stored, expected {batches} batches of {BATCH}"
    );
    for seq in 0..batches {
        let counts = batch_counts(key, seq, BATCH);
        for (i, c) in counts.iter().enumerate() {
            let at = seq as usize * BATCH + i;
            let t = (seq as usize * BATCH + i) as f64 * DT;
            assert!(
                (stored[0][at] - t).abs() < 1e-6,
                "{what}: sample {at} at t = {}, expected {t}",
                stored[0][at]
            );
            for axis in 0..3 {
                let count = stored[axis + 1][at] / QUANTUM;
                assert!(
                    (count - f64::from(c[axis])).abs() < 1e-6,
                    "{what}: batch {seq} sample {i} axis {axis} is {count} counts, expected {}",
                    c[axis]
                );
            }
        }
    }
}

/// The p-th percentile (0–100) of durations, in milliseconds.
pub fn percentile_ms(values: &mut [Duration], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort();
    let rank = ((p / 100.0) * (values.len() - 1) as f64).round() as usize;
    values[rank.min(values.len() - 1)].as_secs_f64() * 1e3
}

/// Runs the tests of this binary one at a time: they measure latencies and share two cores.
pub async fn serial() -> tokio::sync::MutexGuard<'static, ()> {
    static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    SERIAL.lock().await
}
