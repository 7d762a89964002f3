//! WebSocket ingest throughput (samples/s) into SQLite and PostgreSQL with 1, 16 and 256
//! concurrent streams: `cargo bench -p vibrolab-server --bench ingest`.
//!
//! The server runs in-process (`startup::Application`) on a temporary SQLite file and, when
//! `VIBROLAB_TEST_POSTGRES_URL` is set, on a fresh PostgreSQL database that the bench creates and
//! drops. Each stream is a real WebSocket connection (tokio-tungstenite) sending binary `VLB1`
//! frames of ADXL345-like counts — two tones plus sensor noise and gravity, so the codec works
//! on data like a real capture's — and keeping at most [`WINDOW`] batches unacknowledged. An
//! ack means committed, so samples/s is the sustained commit rate. One stream also sends text
//! frames of Serial Plotter lines. Client and server share this process and its 2 cores.
//!
//! `VIBROLAB_BENCH_BATCH` overrides the samples per batch (default 1000: 1 s of a 1 kHz stream).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use server::config::Config;
use server::db::Db;
use server::startup::Application;
use tokio::sync::{mpsc, oneshot};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

/// m/s² per count of an ADXL345 in full resolution (3.9 mg).
const LSB: f64 = 0.0039 * 9.80665;
/// Nominal rate of every stream (Hz).
const RATE_HZ: f64 = 1000.0;
/// Unacknowledged batches a client keeps in flight.
const WINDOW: usize = 4;
/// Distinct sample payloads each stream cycles through.
const PAYLOADS: usize = 8;
const ADMIN_PASSWORD: &str = "admin-password-for-bench";

fn batch_samples() -> usize {
    std::env::var("VIBROLAB_BENCH_BATCH")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|n| (1..=65_536).contains(n))
        .unwrap_or(1000)
}

/// A small deterministic generator (xorshift64*), so runs see the same data.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Approximately normal (Irwin–Hall of 4), unit variance.
    fn gauss(&mut self) -> f64 {
        ((0..4).map(|_| self.uniform()).sum::<f64>() - 2.0) * 3f64.sqrt()
    }
}

/// Counts of `n` samples of a vibrating handle: per axis a tone (grinder-like 33–160 Hz) with a
/// slower second tone, ~1 LSB rms sensor noise, gravity on z; clamped to the ±16 g full range.
fn vibration_counts(stream: usize, first: usize, n: usize, noise: &mut Noise) -> Vec<[i32; 3]> {
    let f = [
        33.0 + stream as f64 % 7.0,
        50.0,
        160.0 - stream as f64 % 11.0,
    ];
    let amp = [110.0, 80.0, 40.0];
    let offset = [3.0, -5.0, 256.0];
    (first..first + n)
        .map(|i| {
            let t = i as f64 / RATE_HZ;
            let mut c = [0i32; 3];
            for (k, count) in c.iter_mut().enumerate() {
                let tone = amp[k] * (std::f64::consts::TAU * f[k] * t + k as f64).sin()
                    + 0.3 * amp[k] * (std::f64::consts::TAU * 7.3 * t).sin();
                let sigma = if k == 2 { 1.1 } else { 0.75 };
                let v = offset[k] + tone + noise.gauss() * sigma;
                *count = v.round().clamp(-4096.0, 4095.0) as i32;
            }
            c
        })
        .collect()
}

/// A binary batch frame (docs/ingest-protocol.md) with `payload` as its samples.
fn binary_frame(seq: u64, n: usize, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(40 + payload.len());
    out.extend_from_slice(b"VLB1");
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&(seq as f64 * n as f64 / RATE_HZ).to_le_bytes());
    out.extend_from_slice(&(1.0 / RATE_HZ).to_le_bytes());
    out.extend_from_slice(&LSB.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fn counts_payload(counts: &[[i32; 3]]) -> Vec<u8> {
    counts
        .iter()
        .flat_map(|c| c.iter().flat_map(|v| v.to_le_bytes()))
        .collect()
}

/// Serial Plotter lines of the counts in m/s² with two decimals, as the sketch prints them.
fn plotter_lines(counts: &[[i32; 3]]) -> String {
    counts
        .iter()
        .map(|c| {
            let v = |k: usize| f64::from(c[k]) * LSB;
            format!("x:{:.2},y:{:.2},z:{:.2}\r\n", v(0), v(1), v(2))
        })
        .collect()
}

#[derive(Clone, Copy, PartialEq)]
enum Frames {
    Binary,
    Text,
}

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// One stream's client: sends `batches` batches on command, keeping a bounded window.
struct Client {
    socket: Socket,
    next_seq: u64,
    payloads: Vec<Vec<u8>>,
    texts: Vec<String>,
    frames: Frames,
    n: usize,
}

impl Client {
    async fn run(mut self, mut commands: mpsc::Receiver<(u64, oneshot::Sender<()>)>) {
        while let Some((batches, done)) = commands.recv().await {
            self.send_batches(batches).await;
            let _ = done.send(());
        }
        let _ = self.socket.close(None).await;
    }

    async fn send_batches(&mut self, batches: u64) {
        let end = self.next_seq + batches;
        let mut sent = self.next_seq;
        let mut acked = self.next_seq;
        while acked < end {
            while sent < end && sent - acked < WINDOW as u64 {
                let k = sent as usize % PAYLOADS;
                let message = match self.frames {
                    Frames::Binary => {
                        Message::Binary(binary_frame(sent, self.n, &self.payloads[k]).into())
                    }
                    Frames::Text => Message::Text(
                        json!({"seq": sent, "t0_s": sent as f64 * self.n as f64 / RATE_HZ,
                               "lines": self.texts[k]})
                        .to_string()
                        .into(),
                    ),
                };
                self.socket.send(message).await.expect("send a batch");
                sent += 1;
            }
            let ack = next_json(&mut self.socket).await;
            assert_eq!(
                ack["type"], "ack",
                "the server acknowledges every batch: {ack}"
            );
            assert_eq!(ack["seq"], acked, "acks come in order");
            assert_eq!(ack["accepted"], self.n, "every sample is accepted: {ack}");
            acked += 1;
        }
        self.next_seq = end;
    }
}

async fn next_json(socket: &mut Socket) -> Value {
    loop {
        match socket.next().await.expect("a message").expect("ok") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).expect("json"),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("unexpected {other:?}"),
        }
    }
}

/// A server on a fresh database, with an admin token.
struct Bench {
    base: String,
    token: String,
    http: reqwest::Client,
    data_dir: PathBuf,
    pg: Option<(String, String)>,
    shutdown: Option<oneshot::Sender<()>>,
    server: Option<tokio::task::JoinHandle<anyhow::Result<()>>>,
}

#[path = "../tests/support/database.rs"]
mod database;
use database::{unique, with_database};

impl Bench {
    async fn start(backend: Backend) -> Self {
        let unique = unique("vibrolab_bench");
        let data_dir = std::env::temp_dir().join(&unique);
        let (db, pg) = match &backend {
            Backend::Sqlite => (
                Db::open_sqlite_in(&data_dir).await.expect("open sqlite"),
                None,
            ),
            Backend::SqliteSyncNormal => (sqlite_sync_normal(&data_dir).await, None),
            Backend::Postgres(admin_url) => {
                let admin = sqlx::PgPool::connect(admin_url)
                    .await
                    .expect("connect to postgres");
                sqlx::query(sqlx::AssertSqlSafe(format!("create database {unique}")))
                    .execute(&admin)
                    .await
                    .expect("create the bench database");
                admin.close().await;
                let db = Db::connect(&with_database(admin_url, &unique))
                    .await
                    .expect("connect the bench database");
                (db, Some((admin_url.clone(), unique.clone())))
            }
        };
        let mut config = Config::for_tests(data_dir.clone(), None);
        config.admin_password = Some(ADMIN_PASSWORD.into());
        let app = Application::build_with_db(config, db)
            .await
            .expect("build the app");
        let base = format!("http://{}", app.local_addr());
        let (tx, rx) = oneshot::channel::<()>();
        let server = tokio::spawn(app.run_until(async move {
            let _ = rx.await;
        }));
        let http = reqwest::Client::builder()
            .cookie_store(true)
            .build()
            .expect("client");
        let r = http
            .post(format!("{base}/api/v1/auth/login"))
            .json(&json!({"username": "admin", "password": ADMIN_PASSWORD}))
            .send()
            .await
            .expect("login");
        assert!(r.status().is_success(), "login: {}", r.status());
        let r = http
            .post(format!("{base}/api/v1/tokens"))
            .header("x-requested-with", "vibrolab")
            .json(&json!({"name": "bench"}))
            .send()
            .await
            .expect("token");
        let body: Value = r.json().await.expect("token json");
        let token = body["token"].as_str().expect("a token").to_string();
        Self {
            base,
            token,
            http,
            data_dir,
            pg,
            shutdown: Some(tx),
            server: Some(server),
        }
    }

    async fn create(&self, path: &str, body: Value) -> i64 {
        let r = self
            .http
            .post(format!("{}{path}", self.base))
            .bearer_auth(&self.token)
            .json(&body)
            .send()
            .await
            .expect("request");
        assert_eq!(r.status().as_u16(), 201, "POST {path}");
        let v: Value = r.json().await.expect("json");
        v["id"].as_i64().expect("an id")
    }

    /// `count` new streams at 1 kHz in a new session.
    async fn streams(&self, label: &str, count: usize) -> Vec<i64> {
        let study = self.create("/api/v1/studies", json!({"name": label})).await;
        let subject = self
            .create("/api/v1/subjects", json!({"study_id": study, "code": "A"}))
            .await;
        let mut ids = Vec::with_capacity(count);
        for _ in 0..count {
            // One stream per placement and session: a session of its own each.
            let session = self
                .create(
                    "/api/v1/sessions",
                    json!({"subject_id": subject, "activity": "drill"}),
                )
                .await;
            ids.push(
                self.create(
                    &format!("/api/v1/sessions/{session}/streams"),
                    json!({"placement": "handle", "sample_rate_hz": RATE_HZ}),
                )
                .await,
            );
        }
        ids
    }

    /// Connects one client per stream; returns their command channels.
    async fn clients(
        &self,
        streams: &[i64],
        frames: Frames,
        n: usize,
    ) -> Vec<mpsc::Sender<(u64, oneshot::Sender<()>)>> {
        let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
        let mut out = Vec::new();
        for (k, &id) in streams.iter().enumerate() {
            let url = format!(
                "{}/api/v1/streams/{id}/ingest",
                self.base.replace("http://", "ws://")
            );
            let mut request = url.into_client_request().expect("request");
            request.headers_mut().insert(
                "authorization",
                format!("Bearer {}", self.token).parse().expect("header"),
            );
            let (mut socket, _) = tokio_tungstenite::connect_async(request)
                .await
                .expect("websocket");
            let hello = next_json(&mut socket).await;
            assert_eq!(hello["next_seq"], 0, "a new stream starts at batch 0");
            let counts: Vec<Vec<[i32; 3]>> = (0..PAYLOADS)
                .map(|p| vibration_counts(k, p * n, n, &mut noise))
                .collect();
            let client = Client {
                socket,
                next_seq: 0,
                payloads: counts.iter().map(|c| counts_payload(c)).collect(),
                texts: match frames {
                    Frames::Text => counts.iter().map(|c| plotter_lines(c)).collect(),
                    Frames::Binary => Vec::new(),
                },
                frames,
                n,
            };
            let (tx, rx) = mpsc::channel(1);
            tokio::spawn(client.run(rx));
            out.push(tx);
        }
        out
    }

    async fn stop(mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(server) = self.server.take() {
            let _ = tokio::time::timeout(Duration::from_secs(30), server).await;
        }
        let _ = std::fs::remove_dir_all(&self.data_dir);
        if let Some((admin_url, name)) = self.pg.take() {
            let admin = sqlx::PgPool::connect(&admin_url)
                .await
                .expect("connect to postgres");
            sqlx::query(sqlx::AssertSqlSafe(format!(
                "drop database if exists {name} with (force)"
            )))
            .execute(&admin)
            .await
            .expect("drop the bench database");
            admin.close().await;
        }
    }
}

/// Tells every client to send `batches` batches and waits for all acks.
async fn round(clients: &[mpsc::Sender<(u64, oneshot::Sender<()>)>], batches: u64) -> Duration {
    let start = Instant::now();
    let mut waits = Vec::with_capacity(clients.len());
    for c in clients {
        let (tx, rx) = oneshot::channel();
        c.send((batches, tx)).await.expect("client alive");
        waits.push(rx);
    }
    for w in waits {
        w.await.expect("client finished");
    }
    start.elapsed()
}

fn postgres_admin_url() -> Option<String> {
    match std::env::var("VIBROLAB_TEST_POSTGRES_URL") {
        Ok(url) if !url.is_empty() => Some(url),
        _ => {
            eprintln!(
                "SKIPPED: PostgreSQL ingest benchmarks, because VIBROLAB_TEST_POSTGRES_URL is not set \
                 (e.g. postgres://postgres@127.0.0.1:5432/postgres)"
            );
            None
        }
    }
}

/// Where the bench server stores its samples.
enum Backend {
    /// SQLite as the server opens it by default (`Db::open_sqlite_in`: WAL,
    /// `synchronous = FULL`: every commit synced, so an ack survives power loss).
    Sqlite,
    /// The same with `--sqlite-synchronous normal`: commits survive a crash of the process
    /// but the last ones may be lost on power loss.
    SqliteSyncNormal,
    /// A fresh database on the PostgreSQL server at this admin URL.
    Postgres(String),
}

/// SQLite opened as `vibrolab serve --sqlite-synchronous normal` does.
async fn sqlite_sync_normal(dir: &std::path::Path) -> Db {
    std::fs::create_dir_all(dir).expect("data dir");
    let url = format!("sqlite://{}", dir.join("vibrolab.db").display());
    let options = server::db::DbOptions {
        sqlite_synchronous: server::db::SqliteDurability::Normal,
        ..Default::default()
    };
    Db::connect_with(&url, &options).await.expect("open sqlite")
}

fn ingest(c: &mut Criterion) {
    let runtime = Arc::new(
        tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .expect("runtime"),
    );
    let n = batch_samples();
    let mut backends = vec![
        ("sqlite", Backend::Sqlite),
        ("sqlite_sync_normal", Backend::SqliteSyncNormal),
    ];
    if let Some(url) = postgres_admin_url() {
        backends.push(("postgres", Backend::Postgres(url)));
    }
    for (name, backend) in backends {
        let mut cases = vec![
            (Frames::Binary, 1),
            (Frames::Binary, 16),
            (Frames::Binary, 256),
            (Frames::Text, 1),
        ];
        if matches!(backend, Backend::SqliteSyncNormal) {
            // Only the durability comparison: binary frames, many streams.
            cases = vec![(Frames::Binary, 16), (Frames::Binary, 256)];
        }
        let bench = runtime.block_on(Bench::start(backend));
        let mut group = c.benchmark_group(format!("ingest_{name}"));
        group
            .sampling_mode(SamplingMode::Flat)
            .sample_size(10)
            .warm_up_time(Duration::from_secs(2))
            .measurement_time(Duration::from_secs(8));
        for (frames, streams) in cases {
            let label = match frames {
                Frames::Binary => "binary",
                Frames::Text => "text",
            };
            let clients = runtime.block_on(async {
                let ids = bench.streams(&format!("{label} {streams}"), streams).await;
                bench.clients(&ids, frames, n).await
            });
            // One iteration: every stream sends one batch of n samples and gets it acknowledged.
            group.throughput(Throughput::Elements((streams * n) as u64));
            group.bench_function(BenchmarkId::new(format!("{label}_streams"), streams), |b| {
                b.iter_custom(|iters| runtime.block_on(round(&clients, iters)));
            });
            drop(clients);
        }
        group.finish();
        runtime.block_on(bench.stop());
    }
}

criterion_group!(benches, ingest);
criterion_main!(benches);
