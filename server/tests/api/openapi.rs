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
