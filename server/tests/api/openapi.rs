//! The checked-in `openapi/openapi.json` must equal what the code generates.
//! Regenerate with `VIBROLAB_BLESS=1 cargo test -p vibrolab-server --test api openapi`.

#[test]
fn checked_in_openapi_matches_the_code() {
    let generated = server::http::openapi_document()
        .to_pretty_json()
        .expect("serialise")
        + "\n";
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../openapi/openapi.json");
    if std::env::var("VIBROLAB_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&path, &generated).expect("write openapi.json");
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "openapi/openapi.json is out of date with the code; regenerate it with \
         VIBROLAB_BLESS=1 cargo test -p vibrolab-server --test api openapi (or `vibrolab openapi > openapi/openapi.json`)"
    );
}

#[test]
fn every_operation_documents_its_errors() {
    let doc: serde_json::Value =
        serde_json::from_str(&server::http::openapi_document().to_json().expect("json"))
            .expect("parse");
    let mut missing = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, op) in item.as_object().expect("item") {
            let responses = op["responses"].as_object().expect("responses");
            let has_error = responses
                .keys()
                .any(|k| k.starts_with('4') || k.starts_with('5'));
            let public = path == "/healthz" || path == "/metrics" || path.ends_with("/auth/logout");
            if !has_error && !public {
                missing.push(format!("{method} {path}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "operations without documented errors: {missing:?}"
    );
}

#[test]
fn path_parameters_are_in_the_path_and_the_rest_in_the_query() {
    let doc: serde_json::Value =
        serde_json::from_str(&server::http::openapi_document().to_json().expect("json"))
            .expect("parse");
    let mut misplaced = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, op) in item.as_object().expect("item") {
            for param in op["parameters"].as_array().into_iter().flatten() {
                let name = param["name"].as_str().unwrap_or_default();
                let in_template = path.contains(&format!("{{{name}}}"));
                if (param["in"] == "path") != in_template {
                    misplaced.push(format!("{method} {path}: {name} in {}", param["in"]));
                }
            }
        }
    }
    assert!(
        misplaced.is_empty(),
        "parameters declared in the wrong place (add #[into_params(parameter_in = Query)]): {misplaced:?}"
    );
}

/// The problem body's `code` is a closed set the document lists, so a script can
/// match on every code the server may send.
#[test]
fn the_document_lists_every_error_code() {
    let doc: serde_json::Value =
        serde_json::from_str(&server::http::openapi_document().to_json().expect("json"))
            .expect("parse");
    let schemas = &doc["components"]["schemas"];
    assert_eq!(
        schemas["Problem"]["properties"]["code"]["$ref"], "#/components/schemas/ErrorCode",
        "{}",
        schemas["Problem"]
    );
    let listed: Vec<&str> = schemas["ErrorCode"]["enum"]
        .as_array()
        .expect("an enum")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    for code in [
        "validation_failed",
        "not_found",
        "unauthenticated",
        "forbidden",
        "conflict",
        "internal",
        "database_unavailable",
        "storage_full",
        "invalid_analysis_input",
        "payload_too_large",
        "rate_limited",
    ] {
        assert!(listed.contains(&code), "{code} not in {listed:?}");
        // Each serialises to what the document says.
        let parsed: server::error::ErrorCode =
            serde_json::from_value(serde_json::json!(code)).unwrap();
        assert_eq!(parsed.as_str(), code);
    }
}
