//! The real `vibrolab` binary as a user runs it: `vibrolab serve` on a fresh SQLite
//! data dir and a free loopback port, plus the Python of the test venv.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

pub const ADMIN_PASSWORD: &str = "admin-password-for-script-tests";

/// A `vibrolab serve` child process, killed on drop with its data dir removed.
pub struct Served {
    pub base: String,
    pub data_dir: PathBuf,
    child: Child,
}

fn vibrolab() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vibrolab"));
    for var in [
        "VIBROLAB_DATABASE_URL",
        "VIBROLAB_ADDR",
        "VIBROLAB_DATA_DIR",
    ] {
        cmd.env_remove(var);
    }
    cmd
}

impl Served {
    /// Starts `vibrolab serve --addr 127.0.0.1:0 --data-dir <tmp> [extra…]` and waits for
    /// its "listening on" line, which names the port it bound.
    pub fn start(name: &str, extra: &[&str]) -> Self {
        let data_dir = std::env::temp_dir().join(format!("vibrolab_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&data_dir);
        let mut child = vibrolab()
            .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
            .arg(&data_dir)
            .args(extra)
            .env("VIBROLAB_ADMIN_PASSWORD", ADMIN_PASSWORD)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn vibrolab serve");
        let stderr = child.stderr.take().expect("stderr");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut sent = false;
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if !sent && let Some(rest) = line.split("listening on http://").nth(1) {
                    let addr = rest.split('/').next().unwrap_or_default().to_string();
                    let _ = tx.send(addr);
                    sent = true;
                }
                // Keep draining so the server never blocks on a full pipe; show what it logs.
                eprintln!("[vibrolab] {line}");
            }
        });
        let addr = rx
            .recv_timeout(Duration::from_secs(300))
            .expect("vibrolab serve printed its address");
        Served {
            base: format!("http://{addr}"),
            data_dir,
            child,
        }
    }

    /// `vibrolab token create USER` on the server's database; the printed secret.
    pub fn token(&self, username: &str) -> String {
        let out = vibrolab()
            .args(["token", "create", username, "--name", "test script"])
            .env("VIBROLAB_DATA_DIR", &self.data_dir)
            .output()
            .expect("run vibrolab token create");
        assert!(
            out.status.success(),
            "vibrolab token create: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let token = String::from_utf8(out.stdout)
            .expect("utf-8")
            .trim()
            .to_string();
        assert!(token.starts_with("vlt_"), "a token: {token}");
        token
    }
}

impl Served {
    /// `POST /api/v1{path}` of `body` with `token`; the created resource's id.
    #[allow(dead_code)] // each test binary compiles this module; not every one needs it
    pub async fn create(&self, token: &str, path: &str, body: serde_json::Value) -> i64 {
        let created: serde_json::Value = reqwest::Client::new()
            .post(format!("{}/api/v1{path}", self.base))
            .bearer_auth(token)
            .json(&body)
            .send()
            .await
            .expect("request")
            .json()
            .await
            .expect("json");
        created["id"]
            .as_i64()
            .unwrap_or_else(|| panic!("POST {path}: {created}"))
    }

    /// A new study `name` with one subject and one drill session, made through the
    /// API with `token`; the session's id.
    #[allow(dead_code)] // each test binary compiles this module; not every one needs it
    pub async fn new_session(&self, token: &str, name: &str) -> i64 {
        let study = self
            .create(token, "/studies", serde_json::json!({"name": name}))
            .await;
        let subject = self
            .create(
                token,
                "/subjects",
                serde_json::json!({"study_id": study, "code": "S1"}),
            )
            .await;
        self.create(
            token,
            "/sessions",
            serde_json::json!({"subject_id": subject, "activity": "drill"}),
        )
        .await
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.data_dir);
    }
}

/// The workspace root (this crate is `server/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// A program from the test venv: `$var`, else `.venv-test/bin/<name>` as scripts/test
/// creates it. None (with the reason printed) when missing; under CI=true that fails.
pub fn venv_program(var: &str, name: &str) -> Option<PathBuf> {
    let path = match std::env::var_os(var) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => workspace_root().join(".venv-test/bin").join(name),
    };
    if path.exists() {
        return Some(path);
    }
    let why = format!(
        "SKIPPED: {} not found (set {var}, or run scripts/test, which creates .venv-test from tests/python-requirements.txt)",
        path.display()
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{why}; CI must run this test");
    }
    eprintln!("{why}");
    None
}
