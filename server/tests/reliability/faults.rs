//! Faults: the database going away and coming back (a private PostgreSQL cluster
//! stopped with `pg_ctl stop -m immediate`), a full SQLite database, and stalled
//! clients (an upload that stops sending, idle WebSockets, request heads sent a
//! byte at a time, idle keep-alive connections).

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use reqwest::{Client, StatusCode};
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use crate::support::*;

/// A PostgreSQL cluster of the test's own (never the shared one on 5432), in a temp dir.
struct PrivateCluster {
    bin: PathBuf,
    dir: PathBuf,
    port: u16,
    as_postgres: bool,
}

impl PrivateCluster {
    /// initdb and start; None (reason printed) when the PostgreSQL binaries are missing.
    fn start() -> Option<Self> {
        let bin = std::fs::read_dir("/usr/lib/postgresql")
            .ok()?
            .filter_map(|e| e.ok().map(|e| e.path().join("bin")))
            .filter(|b| b.join("initdb").exists() && b.join("pg_ctl").exists())
            .max();
        let Some(bin) = bin else {
            eprintln!(
                "SKIPPED: no PostgreSQL server binaries under /usr/lib/postgresql/*/bin (Debian package postgresql), \
                 so the database-outage test does not run"
            );
            return None;
        };
        // initdb refuses to run as root: run the cluster as the postgres user then.
        let root = Command::new("id")
            .arg("-u")
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
        let dir = std::env::temp_dir().join(unique("vibrolab_pgfault"));
        std::fs::create_dir_all(&dir).expect("cluster dir");
        if root {
            let ok = Command::new("chown")
                .args(["postgres:", &dir.to_string_lossy()])
                .status()
                .is_ok_and(|s| s.success());
            if !ok {
                eprintln!(
                    "SKIPPED: running as root and there is no postgres user to run initdb as"
                );
                return None;
            }
        }
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("free port")
            .port();
        let cluster = Self {
            bin,
            dir,
            port,
            as_postgres: root,
        };
        let data = cluster.dir.join("data");
        cluster.run(
            "initdb",
            &[
                "-D",
                &data.to_string_lossy(),
                "-U",
                "postgres",
                "-A",
                "trust",
                "-E",
                "UTF8",
                "--no-sync",
            ],
        );
        cluster.pg_ctl_start();
        Some(cluster)
    }

    fn run(&self, tool: &str, args: &[&str]) {
        let exe = self.bin.join(tool);
        let output = if self.as_postgres {
            Command::new("runuser")
                .args(["-u", "postgres", "--"])
                .arg(&exe)
                .args(args)
                .output()
        } else {
            Command::new(&exe).args(args).output()
        }
        .unwrap_or_else(|e| panic!("running {tool}: {e}"));
        assert!(
            output.status.success(),
            "{tool} {args:?} failed: {}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
    }

    fn pg_ctl_start(&self) {
        let options = format!(
            "-p {} -k {} -c listen_addresses=127.0.0.1 -c fsync=off",
            self.port,
            self.dir.display()
        );
        self.run(
            "pg_ctl",
            &[
                "-D",
                &self.dir.join("data").to_string_lossy(),
                "-l",
                &self.dir.join("postgres.log").to_string_lossy(),
                "-o",
                &options,
                "-w",
                "-t",
                "60",
                "start",
            ],
        );
    }

    /// Stops the cluster as a crash would: no checkpoint, connections cut.
    fn stop_immediate(&self) {
        self.run(
            "pg_ctl",
            &[
                "-D",
                &self.dir.join("data").to_string_lossy(),
                "-m",
                "immediate",
                "-w",
                "stop",
            ],
        );
    }

    fn url(&self) -> String {
        format!("postgres://postgres@127.0.0.1:{}/postgres", self.port)
    }
}

impl Drop for PrivateCluster {
    fn drop(&mut self) {
        let data = self.dir.join("data");
        let pg_ctl = self.bin.join("pg_ctl");
        let args = ["-D", &data.to_string_lossy(), "-m", "immediate", "stop"].map(String::from);
        let _ = if self.as_postgres {
            Command::new("runuser")
                .args(["-u", "postgres", "--"])
                .arg(&pg_ctl)
                .args(&args)
                .output()
        } else {
            Command::new(&pg_ctl).args(&args).output()
        };
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// GET `path` and how long the answer took.
async fn timed_get(api: &Api, token: &str, path: &str) -> (reqwest::Response, Duration) {
    let t = Instant::now();
    let r = Client::new()
        .get(api.url(path))
        .bearer_auth(token)
        .timeout(Duration::from_secs(30))
        .send()
        .await
        .expect("an answer");
    (r, t.elapsed())
}

/// Asserts a 503 `database_unavailable` problem with a Retry-After.
async fn assert_unavailable(r: reqwest::Response, took: Duration, what: &str) {
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE, "{what}");
    assert!(
        took < Duration::from_secs(3),
        "{what}: answered after {took:?}, not fast"
    );
    let retry = r
        .headers()
        .get("retry-after")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    assert!(
        retry.is_some_and(|s| s >= 1),
        "{what}: Retry-After {retry:?}"
    );
    assert_eq!(
        r.headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok()),
        Some("application/problem+json"),
        "{what}"
    );
    let body: Value = r.json().await.expect("problem json");
    assert_eq!(body["code"], "database_unavailable", "{what}: {body}");
    assert_eq!(body["status"], 503, "{what}: {body}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn database_outage_answers_503_fast_and_recovers() {
    let _serial = serial().await;
    let Some(cluster) = PrivateCluster::start() else {
        return;
    };
    let log_dir = std::env::temp_dir();
    let server = Server::start(
        &cluster.url(),
        &log_dir,
        &[("VIBROLAB_DB_ACQUIRE_TIMEOUT_MS", "1000")],
    )
    .await;
    let api = server.api();
    let token = admin_token(&api).await;
    let stream = new_stream(&api, &token).await;
    let (mut socket, hello) = connect_ws(&api, &token, stream).await.expect("ws");
    assert_eq!(hello["next_seq"], 0);
    assert!(send_batch(&mut socket, 0, 0).await);
    let ack = next_json(&mut socket).await.expect("ack");
    assert_eq!(ack["type"], "ack", "{ack}");

    cluster.stop_immediate();
    let stopped = Instant::now();

    let (r, took) = timed_get(&api, &token, &format!("/api/v1/streams/{stream}")).await;
    eprintln!(
        "database down: GET stream answered {} after {took:?}",
        r.status()
    );
    assert_unavailable(r, took, "GET stream while the database is down").await;
    let (r, took) = timed_get(&api, &token, "/api/v1/studies").await;
    assert_unavailable(r, took, "GET studies while the database is down").await;

    let (r, took) = timed_get(&api, &token, "/healthz").await;
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE, "healthz");
    assert!(took < Duration::from_secs(3), "healthz took {took:?}");
    let health: Value = r.json().await.expect("health json");
    assert_eq!(health["status"], "unavailable", "{health}");

    // An open ingest connection: the batch is not committed and the writer is told to back off.
    let t = Instant::now();
    assert!(send_batch(&mut socket, 0, 1).await);
    let reply = tokio::time::timeout(Duration::from_secs(10), next_json(&mut socket))
        .await
        .expect("a reply while the database is down")
        .expect("reply");
    eprintln!(
        "database down: ingest answered {reply} after {:?}",
        t.elapsed()
    );
    assert_eq!(reply["type"], "error", "{reply}");
    assert_eq!(reply["code"], "unavailable", "{reply}");
    assert!(
        reply["retry_after_s"].as_u64().is_some_and(|s| s >= 1),
        "{reply}"
    );
    assert_eq!(reply["next_seq"], 1, "{reply}");
    assert!(
        t.elapsed() < Duration::from_secs(3),
        "ingest reply took {:?}",
        t.elapsed()
    );

    // A new ingest connection is refused at the handshake with 503.
    match connect_ws(&api, &token, stream).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            assert_eq!(response.status().as_u16(), 503);
            assert!(response.headers().contains_key("retry-after"));
        }
        Err(other) => panic!("expected an HTTP 503 handshake, got {other}"),
        Ok((_, hello)) => panic!("the handshake succeeded with the database down: {hello}"),
    }

    cluster.pg_ctl_start();
    let restarted = Instant::now();
    let recovered = loop {
        let (r, _) = timed_get(&api, &token, "/healthz").await;
        if r.status() == StatusCode::OK {
            break restarted.elapsed();
        }
        assert!(
            restarted.elapsed() < Duration::from_secs(30),
            "the server did not recover within 30 s of the database restarting"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    eprintln!(
        "database down for {:?}; server healthy {recovered:?} after the database came back, without a restart",
        restarted - stopped
    );
    let (r, _) = timed_get(&api, &token, &format!("/api/v1/streams/{stream}")).await;
    assert_eq!(r.status(), StatusCode::OK);
    // The same ingest connection resends the batch and goes on.
    assert!(send_batch(&mut socket, 0, 1).await);
    let ack = next_json(&mut socket).await.expect("ack after recovery");
    assert_eq!(ack["type"], "ack", "{ack}");
    assert_eq!(ack["seq"], 1, "{ack}");
    let stored = samples(&api, &token, stream).await;
    assert_exactly_batches(&stored, 0, 2, "after the outage");
    drop(server);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn full_sqlite_database_is_507_and_nothing_half_stored() {
    let _serial = serial().await;
    let target = Target::sqlite();
    let mut server = Server::start(&target.url(), &target.log_dir(), &[]).await;
    let api = server.api();
    let token = admin_token(&api).await;
    let ws_stream = new_stream(&api, &token).await;
    let up_stream = new_stream(&api, &token).await;
    server.kill();
    let pages: i64 = {
        let pool = sqlx::SqlitePool::connect(&target.url())
            .await
            .expect("open");
        let n = sqlx::query_scalar("pragma page_count")
            .fetch_one(&pool)
            .await
            .expect("page_count");
        pool.close().await;
        n
    };
    // Room for about 0.6 MB of samples.
    let limit = (pages + 150).to_string();
    let server = Server::start(
        &target.url(),
        &target.log_dir(),
        &[("VIBROLAB_SQLITE_MAX_PAGES", &limit)],
    )
    .await;
    let api = server.api();
    let (mut socket, hello) = connect_ws(&api, &token, ws_stream).await.expect("ws");
    assert_eq!(hello["next_seq"], 0);
    let mut acked = 0u64;
    let full = loop {
        assert!(acked < 5_000, "the database never filled up");
        assert!(send_batch(&mut socket, 7, acked).await);
        let reply = next_json(&mut socket).await.expect("reply");
        match reply["type"].as_str() {
            Some("ack") => acked += 1,
            _ => break reply,
        }
    };
    eprintln!("SQLite limited to {limit} pages: full after {acked} batches: {full}");
    assert!(acked > 0, "some batches fit before the limit");
    assert_eq!(full["code"], "storage_full", "{full}");
    assert_eq!(full["next_seq"], acked, "{full}");

    let r = Client::new()
        .post(api.url(&format!("/api/v1/streams/{up_stream}/samples?format=csv")))
        .bearer_auth(&token)
        .body(
            batch_counts(99, 0, 50_000)
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let v = |k: usize| f64::from(c[k]) * QUANTUM;
                    format!("{:.3},{:.5},{:.5},{:.5}\n", i as f64 * DT, v(0), v(1), v(2))
                })
                .fold(String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n"), |a, l| a + &l),
        )
        .send()
        .await
        .expect("upload");
    let status = r.status();
    if status != StatusCode::INSUFFICIENT_STORAGE {
        panic!(
            "upload into the full database: {status} {}",
            r.text().await.unwrap_or_default()
        );
    }
    assert_eq!(
        r.headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok()),
        Some("application/problem+json")
    );
    let problem: Value = r.json().await.expect("problem");
    eprintln!("upload into the full database: {problem}");
    assert_eq!(problem["code"], "storage_full", "{problem}");

    // Reads still work, and nothing of the refused writes is stored.
    let (status, s) = get_json(&api, &token, &format!("/api/v1/streams/{up_stream}")).await;
    assert_eq!(status, StatusCode::OK, "{s}");
    assert_eq!(s["sample_count"], 0, "the refused upload left samples: {s}");
    let stored = samples(&api, &token, ws_stream).await;
    assert_exactly_batches(&stored, 7, acked, "the full database");
    let (status, _) = get_json(&api, &token, "/healthz").await;
    assert_eq!(status, StatusCode::OK);
    let (status, _) = get_json(&api, &token, "/api/v1/studies").await;
    assert_eq!(status, StatusCode::OK);
    let (_, hello) = connect_ws(&api, &token, ws_stream)
        .await
        .expect("reconnect");
    assert_eq!(hello["next_seq"], acked);
    drop(server);
    let pool = sqlx::SqlitePool::connect(&target.url())
        .await
        .expect("open");
    let integrity: String = sqlx::query_scalar("pragma integrity_check")
        .fetch_one(&pool)
        .await
        .expect("integrity");
    assert_eq!(integrity, "ok");
    pool.close().await;
}

/// Sends the headers of an upload and a few bytes of its body, then nothing.
async fn stalled_upload(api: &Api, token: &str, stream: i64) -> tokio::net::TcpStream {
    let addr = api.base.trim_start_matches("http://").to_string();
    let mut tcp = tokio::net::TcpStream::connect(&addr)
        .await
        .expect("connect");
    let head = format!(
        "POST /api/v1/streams/{stream}/samples?format=csv HTTP/1.1\r\nHost: {addr}\r\n\
         Authorization: Bearer {token}\r\nContent-Type: text/csv\r\nContent-Length: 1000000\r\n\r\n\
         t_s,x_m_s2,y_m_s2,z_m_s2\n0.000,1,2,3\n"
    );
    tcp.write_all(head.as_bytes()).await.expect("write");
    tcp
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn stalled_clients_are_timed_out_and_do_not_block_others() {
    let _serial = serial().await;
    const BODY_TIMEOUT_S: f64 = 1.0;
    const WS_IDLE_S: f64 = 2.0;
    const STALLED_UPLOADS: usize = 16;
    const IDLE_SOCKETS: usize = 64;
    let target = Target::sqlite();
    let server = Server::start(
        &target.url(),
        &target.log_dir(),
        &[
            ("VIBROLAB_BODY_TIMEOUT_S", &BODY_TIMEOUT_S.to_string()),
            ("VIBROLAB_WS_IDLE_TIMEOUT_S", &WS_IDLE_S.to_string()),
        ],
    )
    .await;
    let api = server.api();
    let token = admin_token(&api).await;
    let ws_stream = new_stream(&api, &token).await;
    let mut up_streams = Vec::new();
    for _ in 0..STALLED_UPLOADS {
        up_streams.push(new_stream(&api, &token).await);
    }

    let started = Instant::now();
    let mut stalled = Vec::new();
    for s in &up_streams {
        stalled.push(stalled_upload(&api, &token, *s).await);
    }
    let mut sockets = Vec::new();
    for _ in 0..IDLE_SOCKETS {
        let (socket, hello) = connect_ws(&api, &token, ws_stream).await.expect("ws");
        assert_eq!(hello["type"], "hello");
        sockets.push((socket, Instant::now()));
    }
    // Other clients are served promptly meanwhile.
    let mut latencies = Vec::new();
    for _ in 0..20 {
        let (r, took) = timed_get(&api, &token, &format!("/api/v1/streams/{ws_stream}")).await;
        assert_eq!(r.status(), StatusCode::OK);
        latencies.push(took);
    }
    let p99 = percentile_ms(&mut latencies, 99.0);
    eprintln!(
        "{STALLED_UPLOADS} stalled uploads and {IDLE_SOCKETS} idle WebSockets open: GET stream p99 {p99:.1} ms"
    );
    assert!(
        p99 < 1_000.0,
        "requests slowed by stalled clients: p99 {p99} ms"
    );

    // Each stalled upload is answered 408 after the body timeout and closed.
    for (u, mut tcp) in stalled.into_iter().enumerate() {
        let mut answer = Vec::new();
        let read =
            tokio::time::timeout(Duration::from_secs(10), tcp.read_to_end(&mut answer)).await;
        let took = started.elapsed();
        assert!(read.is_ok(), "stalled upload {u} still open after {took:?}");
        let text = String::from_utf8_lossy(&answer);
        assert!(
            text.starts_with("HTTP/1.1 408"),
            "stalled upload {u}: {text}"
        );
        assert!(text.contains("request_timeout"), "{text}");
        assert!(
            took < Duration::from_secs_f64(BODY_TIMEOUT_S + 5.0),
            "stalled upload {u} closed after {took:?}"
        );
        let (_, s) = get_json(&api, &token, &format!("/api/v1/streams/{}", up_streams[u])).await;
        assert_eq!(s["sample_count"], 0, "a timed-out upload stored samples");
    }
    // Each idle WebSocket is told and closed after the idle timeout.
    for (i, (mut socket, opened)) in sockets.into_iter().enumerate() {
        let last = tokio::time::timeout(
            Duration::from_secs_f64(WS_IDLE_S + 5.0),
            next_json(&mut socket),
        )
        .await
        .unwrap_or_else(|_| panic!("idle socket {i} still open"));
        let idle = opened.elapsed();
        let last = last.expect("an idle_timeout error before the close");
        assert_eq!(last["code"], "idle_timeout", "{last}");
        assert!(
            idle >= Duration::from_secs_f64(WS_IDLE_S * 0.9),
            "socket {i} closed early, after {idle:?}"
        );
        let end = tokio::time::timeout(Duration::from_secs(5), next_json(&mut socket)).await;
        assert!(
            matches!(end, Ok(None)),
            "socket {i} not closed after the idle error"
        );
    }
    eprintln!(
        "all stalled clients closed {:.1} s after they started (body timeout {BODY_TIMEOUT_S} s, WebSocket idle timeout {WS_IDLE_S} s)",
        started.elapsed().as_secs_f64()
    );
    let (status, _) = get_json(&api, &token, "/healthz").await;
    assert_eq!(status, StatusCode::OK);
}

/// Opens a connection and starts a request head it never finishes: one more header
/// line every 200 ms (slowloris) until the server closes the connection.
async fn dripping_head(
    addr: &str,
) -> (tokio::net::tcp::OwnedReadHalf, tokio::task::JoinHandle<()>) {
    let tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let (read, mut write) = tcp.into_split();
    let host = addr.to_string();
    let drip = tokio::spawn(async move {
        let start = format!("GET /healthz HTTP/1.1\r\nHost: {host}\r\n");
        if write.write_all(start.as_bytes()).await.is_err() {
            return;
        }
        for n in 0.. {
            tokio::time::sleep(Duration::from_millis(200)).await;
            let line = format!("X-Drip-{n}: {n}\r\n");
            if write.write_all(line.as_bytes()).await.is_err() {
                return;
            }
        }
    });
    (read, drip)
}

/// Waits until the server closes `read` (end of stream or reset) and returns what it
/// sent before closing and how long after `since` it closed.
async fn until_closed(
    read: &mut tokio::net::tcp::OwnedReadHalf,
    since: Instant,
    limit: Duration,
) -> Option<(Vec<u8>, Duration)> {
    let mut got = Vec::new();
    let closed = tokio::time::timeout(limit, async {
        let mut buf = [0u8; 4096];
        loop {
            match read.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => got.extend_from_slice(&buf[..n]),
            }
        }
    })
    .await;
    closed.ok().map(|()| (got, since.elapsed()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn slow_request_heads_and_idle_connections_are_closed_and_do_not_block_others() {
    let _serial = serial().await;
    const HEADER_TIMEOUT_S: f64 = 1.5;
    const DRIPPING: usize = 64;
    const SILENT: usize = 16;
    const KEEP_ALIVE: usize = 8;
    let target = Target::sqlite();
    let server = Server::start(
        &target.url(),
        &target.log_dir(),
        &[(
            "VIBROLAB_HEADER_READ_TIMEOUT_S",
            &HEADER_TIMEOUT_S.to_string(),
        )],
    )
    .await;
    let api = server.api();
    let token = admin_token(&api).await;
    let addr = api.base.trim_start_matches("http://").to_string();
    let timeout = Duration::from_secs_f64(HEADER_TIMEOUT_S);

    let started = Instant::now();
    let mut dripping = Vec::new();
    for _ in 0..DRIPPING {
        dripping.push(dripping_head(&addr).await);
    }
    // Connections that send nothing at all, and ones that finished a request and then idle.
    let mut silent = Vec::new();
    for _ in 0..SILENT {
        let tcp = tokio::net::TcpStream::connect(&addr)
            .await
            .expect("connect");
        silent.push(tcp.into_split());
    }
    let mut kept_alive = Vec::new();
    for _ in 0..KEEP_ALIVE {
        let mut tcp = tokio::net::TcpStream::connect(&addr)
            .await
            .expect("connect");
        let request = format!("GET /healthz HTTP/1.1\r\nHost: {addr}\r\n\r\n");
        tcp.write_all(request.as_bytes()).await.expect("write");
        let mut first = [0u8; 12];
        tcp.read_exact(&mut first).await.expect("a response");
        assert_eq!(&first, b"HTTP/1.1 200", "keep-alive request answered");
        let answered = Instant::now();
        kept_alive.push((tcp.into_split(), answered));
    }

    // Other clients are served promptly while all of those are open.
    let mut latencies = Vec::new();
    for _ in 0..20 {
        let (r, took) = timed_get(&api, &token, "/api/v1/studies").await;
        assert_eq!(r.status(), StatusCode::OK);
        latencies.push(took);
    }
    let p99 = percentile_ms(&mut latencies, 99.0);
    eprintln!(
        "{DRIPPING} dripping heads, {SILENT} silent and {KEEP_ALIVE} idle keep-alive connections open: GET p99 {p99:.1} ms"
    );
    assert!(
        p99 < 1_000.0,
        "requests slowed by slow clients: p99 {p99} ms"
    );

    let limit = timeout + Duration::from_secs(5);
    for (i, (mut read, drip)) in dripping.into_iter().enumerate() {
        let closed = until_closed(&mut read, started, limit).await;
        let (answer, took) = closed.unwrap_or_else(|| panic!("dripping connection {i} still open"));
        drip.abort();
        // The head never completed, so no request was served on it.
        assert!(
            answer.is_empty(),
            "dripping connection {i} got {:?}",
            String::from_utf8_lossy(&answer)
        );
        assert!(
            took >= timeout.mul_f64(0.9),
            "dripping connection {i} closed early, after {took:?}"
        );
        assert!(
            took < limit,
            "dripping connection {i} closed after {took:?}"
        );
    }
    for (i, (mut read, _write)) in silent.into_iter().enumerate() {
        let (answer, took) = until_closed(&mut read, started, limit)
            .await
            .unwrap_or_else(|| panic!("silent connection {i} still open"));
        assert!(answer.is_empty(), "silent connection {i} got an answer");
        assert!(
            took >= timeout.mul_f64(0.9),
            "silent connection {i} closed after {took:?}"
        );
    }
    for (i, ((mut read, _write), answered)) in kept_alive.into_iter().enumerate() {
        let (_, took) = until_closed(&mut read, answered, limit)
            .await
            .unwrap_or_else(|| panic!("idle keep-alive connection {i} still open"));
        assert!(
            took >= timeout.mul_f64(0.9),
            "keep-alive connection {i} closed after {took:?}"
        );
    }
    eprintln!(
        "all slow and idle connections closed {:.1} s after they opened (header read timeout {HEADER_TIMEOUT_S} s)",
        started.elapsed().as_secs_f64()
    );
    // A request whose head takes a little while, but less than the timeout, is served.
    let mut tcp = tokio::net::TcpStream::connect(&addr)
        .await
        .expect("connect");
    tcp.write_all(format!("GET /healthz HTTP/1.1\r\nHost: {addr}\r\n").as_bytes())
        .await
        .expect("write");
    tokio::time::sleep(timeout.mul_f64(0.5)).await;
    tcp.write_all(b"Connection: close\r\n\r\n")
        .await
        .expect("write");
    let mut answer = Vec::new();
    tokio::time::timeout(Duration::from_secs(5), tcp.read_to_end(&mut answer))
        .await
        .expect("answered")
        .expect("read");
    assert!(
        answer.starts_with(b"HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&answer)
    );
}
