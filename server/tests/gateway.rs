//! `vibrolab gateway` end to end, with real processes only: a socat pty pair,
//! `vibrolab simulate --pty` writing one end like an Arduino, `vibrolab gateway`
//! reading the other, and `vibrolab serve` on a SQLite data dir. The server is
//! stopped mid-stream (SIGTERM, then SIGKILL) and restarted on the same data dir
//! and port, and the gateway itself is restarted once (its spool resumes).
//!
//! Reference: `vibrolab simulate --stdout` with the same arguments, parsed with
//! the ingest parser. Every one of its samples must be stored exactly once and
//! in order: the same count, the same values (in units of the printed 0.01 m/s²),
//! and times that only increase. Nothing is compared with gateway internals.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use analysis::units::SampleRate;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use server::ingest::parse::{ParseOptions, Parser};

const BIN: &str = env!("CARGO_BIN_EXE_vibrolab");
const ADMIN_PASSWORD: &str = "gateway-test-admin-password";
const RATE_HZ: f64 = 200.0;
const DURATION_S: f64 = 14.0;
const SIM_ARGS: [&str; 12] = [
    "--rate",
    "200",
    "--duration",
    "14",
    "--seed",
    "11",
    "--format",
    "adafruit_sensortest",
    "--scenario",
    "drill_wood",
    "--placement",
    "drill",
];

/// Kills the child on drop, so a failed assertion leaves nothing running.
struct Reaped {
    child: Child,
    name: &'static str,
}

impl Reaped {
    fn pid(&self) -> String {
        self.child.id().to_string()
    }

    /// Sends `signal` and waits (bounded) for the exit; returns whether it exited 0.
    fn signal_and_wait(&mut self, signal: &str, within: Duration) -> bool {
        let status = Command::new("kill")
            .args([format!("-{signal}"), self.pid()])
            .status()
            .expect("run kill");
        assert!(status.success(), "kill -{signal} {}", self.name);
        let deadline = Instant::now() + within;
        loop {
            if let Some(status) = self.child.try_wait().expect("wait") {
                return status.success();
            }
            assert!(
                Instant::now() < deadline,
                "{} did not exit within {within:?} of SIG{signal}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn have(program: &str) -> bool {
    Command::new("which")
        .arg(program)
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn wait_until(what: &str, timeout: Duration, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !done() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn free_addr() -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    listener.local_addr().expect("addr").to_string()
}

fn start_server(data_dir: &Path, addr: &str, log: &Path) -> Reaped {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .expect("server log");
    let child = Command::new(BIN)
        .args(["serve", "--addr", addr, "--data-dir"])
        .arg(data_dir)
        .env("VIBROLAB_ADMIN_PASSWORD", ADMIN_PASSWORD)
        .stdout(log.try_clone().expect("log"))
        .stderr(log)
        .spawn()
        .expect("start vibrolab serve");
    Reaped {
        child,
        name: "vibrolab serve",
    }
}

async fn wait_healthy(base: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    let client = Client::new();
    loop {
        if let Ok(r) = client.get(format!("{base}/healthz")).send().await
            && r.status().is_success()
        {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "server at {base} did not come up"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// A gateway process whose log lines are collected.
struct Gateway {
    process: Reaped,
    log: Arc<Mutex<Vec<String>>>,
}

impl Gateway {
    fn start(base: &str, token: &str, session: i64, port: &Path, spool: &Path) -> Self {
        let mut child = Command::new(BIN)
            .args([
                "gateway",
                "--server",
                base,
                "--session",
                &session.to_string(),
            ])
            .arg("--port")
            .arg(format!("{}=drill", port.display()))
            .arg("--spool")
            .arg(spool)
            .args(["--rate", "200"])
            .env("VIBROLAB_TOKEN", token)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start vibrolab gateway");
        let log = Arc::new(Mutex::new(Vec::new()));
        let stdout = child.stdout.take().expect("stdout");
        let stderr = child.stderr.take().expect("stderr");
        for reader in [
            Box::new(stdout) as Box<dyn std::io::Read + Send>,
            Box::new(stderr),
        ] {
            let log = log.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(reader).lines().map_while(Result::ok) {
                    eprintln!("gateway| {line}");
                    log.lock().unwrap().push(line);
                }
            });
        }
        Self {
            process: Reaped {
                child,
                name: "vibrolab gateway",
            },
            log,
        }
    }

    /// Lines logged so far containing `needle`.
    fn count(&self, needle: &str) -> usize {
        self.log
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains(needle))
            .count()
    }

    fn wait_for(&self, needle: &str, times: usize) {
        wait_until(
            &format!("gateway log {needle:?}"),
            Duration::from_secs(30),
            || self.count(needle) >= times,
        );
    }
}

async fn api(client: &Client, base: &str, token: &str, path: &str, body: Value) -> Value {
    let r = client
        .post(format!("{base}{path}"))
        .bearer_auth(token)
        .json(&body)
        .send()
        .await
        .expect("POST");
    assert_eq!(r.status(), StatusCode::CREATED, "POST {path}");
    r.json().await.expect("json")
}

async fn admin_token(base: &str) -> String {
    let client = Client::builder().cookie_store(true).build().unwrap();
    let r = client
        .post(format!("{base}/api/v1/auth/login"))
        .json(&json!({"username": "admin", "password": ADMIN_PASSWORD}))
        .send()
        .await
        .expect("login");
    assert_eq!(r.status(), StatusCode::OK);
    let r = client
        .post(format!("{base}/api/v1/tokens"))
        .header("x-requested-with", "vibrolab")
        .json(&json!({"name": "gateway test"}))
        .send()
        .await
        .expect("token");
    assert_eq!(r.status(), StatusCode::CREATED);
    let body: Value = r.json().await.unwrap();
    body["token"].as_str().unwrap().to_string()
}

/// The simulated samples as counts of 0.01 m/s², from `simulate --stdout`.
fn expected_counts() -> Vec<[i64; 3]> {
    let output = Command::new(BIN)
        .args(["simulate", "--stdout"])
        .args(SIM_ARGS)
        .output()
        .expect("vibrolab simulate --stdout");
    assert!(output.status.success());
    let mut parser = Parser::new(ParseOptions {
        nominal_rate: SampleRate::new(RATE_HZ).ok(),
        ..Default::default()
    });
    parser.feed(&output.stdout);
    let capture = parser.finish();
    assert_eq!(capture.accepted, (RATE_HZ * DURATION_S) as usize);
    (0..capture.accepted)
        .map(|i| {
            [
                &capture.samples.x_m_s2,
                &capture.samples.y_m_s2,
                &capture.samples.z_m_s2,
            ]
            .map(|axis| (axis[i] / 0.01).round() as i64)
        })
        .collect()
}

async fn stored(base: &str, token: &str, stream: i64) -> (Vec<f64>, Vec<[i64; 3]>) {
    let r = Client::new()
        .get(format!(
            "{base}/api/v1/streams/{stream}/samples?format=json"
        ))
        .bearer_auth(token)
        .send()
        .await
        .expect("samples");
    if r.status() != StatusCode::OK {
        return (Vec::new(), Vec::new());
    }
    let body: Value = r.json().await.expect("samples json");
    let column = |name: &str| -> Vec<f64> {
        body[name]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    };
    let (t, x, y, z) = (
        column("t_s"),
        column("x_m_s2"),
        column("y_m_s2"),
        column("z_m_s2"),
    );
    let counts = (0..t.len())
        .map(|i| [x[i], y[i], z[i]].map(|v| (v / 0.01).round() as i64))
        .collect();
    (t, counts)
}

async fn stream_id(base: &str, token: &str, session: i64) -> Option<i64> {
    let r = Client::new()
        .get(format!("{base}/api/v1/sessions/{session}/streams"))
        .bearer_auth(token)
        .send()
        .await
        .ok()?;
    let streams: Value = r.json().await.ok()?;
    streams
        .as_array()?
        .iter()
        // `--port …=drill` names the drill's handle: stored as `handle`.
        .find(|s| s["placement"] == "handle")?["id"]
        .as_i64()
}

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "vibrolab-gateway-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos())
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_sample_arrives_once_through_server_and_gateway_restarts() {
    if !have("socat") {
        println!(
            "SKIPPED: socat is not installed (scripts/test installs it: apt-get install socat)"
        );
        return;
    }
    let dir = temp_dir();
    let (data_dir, spool, server_log) =
        (dir.join("data"), dir.join("spool"), dir.join("server.log"));
    let (a, b) = (dir.join("A"), dir.join("B"));
    let _socat = Reaped {
        child: Command::new("socat")
            .arg(format!("pty,rawer,echo=0,link={}", a.display()))
            .arg(format!("pty,rawer,echo=0,link={}", b.display()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start socat"),
        name: "socat",
    };
    wait_until("the socat links", Duration::from_secs(10), || {
        a.exists() && b.exists()
    });
    let expected = expected_counts();

    let addr = free_addr();
    let base = format!("http://{addr}");
    let mut server = start_server(&data_dir, &addr, &server_log);
    wait_healthy(&base).await;
    let token = admin_token(&base).await;
    let client = Client::new();
    let study = api(
        &client,
        &base,
        &token,
        "/api/v1/studies",
        json!({"name": "gateway e2e"}),
    )
    .await;
    let subject = api(
        &client,
        &base,
        &token,
        "/api/v1/subjects",
        json!({"study_id": study["id"], "code": "G1"}),
    )
    .await;
    let session = api(
        &client,
        &base,
        &token,
        "/api/v1/sessions",
        json!({"subject_id": subject["id"], "activity": "drill", "condition": "wood"}),
    )
    .await;
    let session = session["id"].as_i64().unwrap();

    let mut gateway = Gateway::start(&base, &token, session, &b, &spool);
    gateway.wait_for("port open", 1);
    gateway.wait_for("server connected", 1);
    let stream = stream_id(&base, &token, session)
        .await
        .expect("the gateway created the drill stream");

    let started = Instant::now();
    let mut simulator = Reaped {
        child: Command::new(BIN)
            .args(["simulate", "--pty"])
            .arg(&a)
            .args(SIM_ARGS)
            .spawn()
            .expect("start vibrolab simulate --pty"),
        name: "vibrolab simulate",
    };
    let at = |s: f64| started + Duration::from_secs_f64(s);
    let sleep_until = |t: Instant| async move {
        tokio::time::sleep(t.saturating_duration_since(Instant::now())).await;
    };

    // 1. The server stops cleanly mid-stream and comes back 2 s later.
    sleep_until(at(2.5)).await;
    assert!(
        server.signal_and_wait("TERM", Duration::from_secs(15)),
        "serve exits 0 on SIGTERM"
    );
    tokio::time::sleep(Duration::from_secs(2)).await;
    server = start_server(&data_dir, &addr, &server_log);
    wait_healthy(&base).await;
    gateway.wait_for("server connected", 2);

    // 2. The server is killed (no chance to finish anything) and comes back.
    sleep_until(at(6.5)).await;
    server.signal_and_wait("KILL", Duration::from_secs(5));
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let _server = start_server(&data_dir, &addr, &server_log);
    wait_healthy(&base).await;
    gateway.wait_for("server connected", 3);

    // 3. The gateway restarts: what it read is in its spool, the rest in the pty.
    sleep_until(at(9.5)).await;
    assert!(
        gateway
            .process
            .signal_and_wait("TERM", Duration::from_secs(10)),
        "gateway exits 0 on SIGTERM"
    );
    assert_eq!(gateway.count("gateway stopped"), 1);
    let gateway = Gateway::start(&base, &token, session, &b, &spool);
    gateway.wait_for("port open", 1);

    wait_until("the simulation to end", Duration::from_secs(60), || {
        simulator.child.try_wait().expect("wait").is_some()
    });
    assert!(simulator.child.wait().unwrap().success());
    assert!(
        started.elapsed() >= Duration::from_secs_f64(DURATION_S - 0.1),
        "simulate --pty was not paced"
    );

    // Wait for the spool to drain: the stored count reaches the expected one.
    let deadline = Instant::now() + Duration::from_secs(60);
    let (t, counts) = loop {
        let (t, counts) = stored(&base, &token, stream).await;
        if counts.len() >= expected.len() || Instant::now() > deadline {
            break (t, counts);
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    assert_eq!(
        counts.len(),
        expected.len(),
        "samples stored vs simulated (server log: {})",
        server_log.display()
    );
    for (i, (got, want)) in counts.iter().zip(&expected).enumerate() {
        assert_eq!(got, want, "sample {i} of {}", expected.len());
    }
    for i in 1..t.len() {
        assert!(t[i] > t[i - 1], "t_s[{i}] = {} after {}", t[i], t[i - 1]);
    }
    // The gateway's time base: the nominal period within the stream, apart
    // from the jumps where it re-anchored (the gateway restart).
    let period = 1.0 / RATE_HZ;
    let steps_off = (1..t.len())
        .filter(|&i| ((t[i] - t[i - 1]) - period).abs() > 1e-5)
        .count();
    assert!(steps_off <= 2, "{steps_off} irregular steps");
    // The whole recording spans the simulated duration, on the session clock.
    assert!(t[t.len() - 1] - t[0] >= DURATION_S - period - 1e-6);

    // The restarted gateway drained its spool (the last ack follows the commit
    // by a moment) and says so in its final status line.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut gateway = gateway;
    assert!(
        gateway
            .process
            .signal_and_wait("TERM", Duration::from_secs(10))
    );
    wait_until("the final status line", Duration::from_secs(5), || {
        gateway.count("final ") == 1
    });
    let last = gateway
        .log
        .lock()
        .unwrap()
        .iter()
        .find(|l| l.starts_with("final "))
        .cloned();
    assert!(
        last.as_deref().is_some_and(|l| l.contains("spooled     0")),
        "final status: {last:?}"
    );
    let log = spool
        .join(format!("session-{session}"))
        .join("drill")
        .join("batches.log");
    assert_eq!(
        std::fs::metadata(&log).map(|m| m.len()).ok(),
        Some(0),
        "{}",
        log.display()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
