//! The web UI in real headless Chromium: spawns `vibrolab serve` on a fresh SQLite
//! directory and a free loopback port, then runs `node tests/browser/ui.test.mjs`
//! (playwright-core driving Debian's /usr/bin/chromium), which signs in, creates a
//! subject and a session, uploads captures, checks the exposure card, watches the live
//! view while `vibrolab simulate` streams, and fails on any console or page error.
//! Screenshots land in `$CARGO_TARGET_DIR/browser-artifacts` (or `target/…`).
//!
//! Needs node, /usr/bin/chromium and `scripts/setup-web --tests` (scripts/test does all
//! three). Without them the test prints SKIPPED and why, unless
//! `VIBROLAB_BROWSER_REQUIRED=1` (set by scripts/test), where it fails instead.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const PASSWORD: &str = "browser-test-admin-password";

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Why the browser test cannot run here, if it cannot.
fn missing() -> Option<String> {
    let chromium =
        std::env::var("VIBROLAB_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        return Some(format!("{chromium} is missing (apt-get install chromium)"));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("node is missing".into());
    }
    for dir in [
        "tests/browser/node_modules/playwright-core",
        "web/node_modules/uplot/dist",
    ] {
        if !repo().join(dir).is_dir() {
            return Some(format!("{dir} is missing (run scripts/setup-web --tests)"));
        }
    }
    if !repo().join("../shared/fixtures/serial").is_dir() {
        return Some("../shared/fixtures/serial is missing".into());
    }
    None
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// The server process, killed when dropped.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn healthy(addr: SocketAddr) -> bool {
    let Ok(mut s) = TcpStream::connect_timeout(&addr, Duration::from_millis(200)) else {
        return false;
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
    if s.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .is_err()
    {
        return false;
    }
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    answer.starts_with("HTTP/1.1 200")
}

#[test]
fn web_ui_in_headless_chromium() {
    if let Some(why) = missing() {
        if std::env::var("VIBROLAB_BROWSER_REQUIRED").is_ok_and(|v| v == "1") {
            panic!("browser test cannot run: {why}");
        }
        println!("SKIPPED: browser test: {why}");
        return;
    }
    let data = std::env::temp_dir().join(format!("vibrolab-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&data);
    std::fs::create_dir_all(&data).unwrap();
    let addr: SocketAddr = format!("127.0.0.1:{}", free_port()).parse().unwrap();
    let bin = env!("CARGO_BIN_EXE_vibrolab");
    let _server = Server(
        Command::new(bin)
            // With the demo study: the models page fits the knee template to a demo
            // session (its knee is that model on the source's moving ground).
            .args(["serve", "--demo", "--addr", &addr.to_string()])
            .arg("--data-dir")
            .arg(&data)
            .arg("--web-dir")
            .arg(repo().join("web"))
            .env("VIBROLAB_ADMIN_PASSWORD", PASSWORD)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .spawn()
            .expect("spawn vibrolab serve"),
    );
    let start = Instant::now();
    while !healthy(addr) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "server did not become healthy on {addr}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    let target =
        std::env::var("CARGO_TARGET_DIR").map_or_else(|_| repo().join("target"), PathBuf::from);
    let artifacts = target.join("browser-artifacts");
    let _ = std::fs::remove_dir_all(&artifacts);
    let output = Command::new("node")
        .arg(repo().join("tests/browser/ui.test.mjs"))
        .current_dir(repo())
        .env("VIBROLAB_URL", format!("http://{addr}"))
        .env("VIBROLAB_ADMIN_PASSWORD", PASSWORD)
        .env("VIBROLAB_BIN", bin)
        .env(
            "VIBROLAB_FIXTURES",
            repo().join("../shared/fixtures/serial"),
        )
        .env("VIBROLAB_ARTIFACTS", &artifacts)
        .output()
        .expect("run node tests/browser/ui.test.mjs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    println!("{stdout}");
    eprintln!("{}", String::from_utf8_lossy(&output.stderr));
    assert!(
        output.status.success(),
        "the browser test failed ({}):\n{stdout}",
        output.status
    );
    assert!(
        stdout.contains(" 0 failed"),
        "the browser test reported failures"
    );
    let shots = std::fs::read_dir(&artifacts)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert!(
        shots >= 15,
        "expected a screenshot of each page, found {shots} in {}",
        artifacts.display()
    );
    println!("screenshots: {shots} in {}", artifacts.display());
    let _ = std::fs::remove_dir_all(&data);
}
