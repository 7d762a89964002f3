//! The OpenAPI document against the running server: schemathesis generates
//! requests for every operation in openapi/openapi.json and checks each answer —
//! no 5xx, only documented status codes and content types, bodies that match
//! their schemas.
//!
//! Bounded for CI: `VIBROLAB_SCHEMATHESIS_MAX_EXAMPLES` (default 25) cases per
//! operation and deterministic generation, so a failure reproduces.

mod spawned;

use std::process::Command;

use spawned::{Served, venv_program, workspace_root};

/// Operations left out, and why: they would take the test's own access away.
const EXCLUDED: &[(&str, &str)] = &[
    // Deleting a token could delete the one the run authenticates with.
    ("DELETE", "/api/v1/tokens/{id}"),
    // Deleting or demoting users could remove the admin the token belongs to.
    ("DELETE", "/api/v1/users/{id}"),
    ("PATCH", "/api/v1/users/{id}"),
];

#[test]
fn every_response_conforms_to_the_openapi_document() {
    let Some(schemathesis) = venv_program("VIBROLAB_TEST_SCHEMATHESIS", "schemathesis") else {
        return;
    };
    let max_examples = std::env::var("VIBROLAB_SCHEMATHESIS_MAX_EXAMPLES")
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
        .unwrap_or(25);
    let served = Served::start("schemathesis", &["--demo"]);
    let token = served.token("admin");
    let work_dir = served.data_dir.join("schemathesis");
    std::fs::create_dir_all(&work_dir).unwrap();

    let mut cmd = Command::new(schemathesis);
    cmd.current_dir(&work_dir)
        .arg("run")
        .arg(workspace_root().join("openapi/openapi.json"))
        .args(["--url", &served.base])
        .args(["--header", &format!("Authorization: Bearer {token}")])
        .args([
            "--checks",
            "not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance",
        ])
        .args(["--max-examples", &max_examples.to_string()])
        .args(["--generation-deterministic"])
        .args(["--workers", "1"])
        .args(["--phases", "examples,coverage,fuzzing"])
        .args(["--request-timeout", "60", "--no-color"])
        // WebSocket upgrades are not HTTP request/response operations.
        .args(["--exclude-path-regex", "/(ingest|live)$"]);
    for (method, path) in EXCLUDED {
        cmd.args(["--exclude-name", &format!("{method} {path}")]);
    }
    let out = cmd.output().expect("run schemathesis");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success(),
        "schemathesis found responses that do not conform (output above)"
    );
    // It really tested something: the summary names the operations it ran.
    assert!(
        stdout.contains("passed") && !stdout.contains("No operations"),
        "schemathesis ran no operation"
    );
}
