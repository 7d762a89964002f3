//! What every operation of the document shares, filled in once after the routes
//! are merged: errors are `application/problem+json` (as [`ApiError`] sends them),
//! every response has a description, and the errors any operation can answer are
//! listed — 400 for a path or body that does not parse, 401 without valid
//! credentials, 422 for an invalid query parameter or field, 413 and 415 for a
//! request body too large or of a type not accepted.
//!
//! [`ApiError`]: crate::error::ApiError

use serde_json::{Value, json};

const PROBLEM_REF: &str = "#/components/schemas/Problem";

/// Applies the shared parts to `doc` (the whole document, as generated).
pub fn complete(doc: utoipa::openapi::OpenApi) -> utoipa::openapi::OpenApi {
    let Ok(mut value) = serde_json::to_value(&doc) else {
        return doc;
    };
    if let Some(paths) = value.get_mut("paths").and_then(Value::as_object_mut) {
        for item in paths.values_mut().filter_map(Value::as_object_mut) {
            for (method, op) in item.iter_mut() {
                if let Some(op) = op.as_object_mut() {
                    complete_operation(method, op);
                }
            }
        }
    }
    serde_json::from_value(value).unwrap_or(doc)
}

fn problem(description: &str) -> Value {
    json!({
        "description": description,
        "content": {"application/problem+json": {"schema": {"$ref": PROBLEM_REF}}}
    })
}

fn complete_operation(method: &str, op: &mut serde_json::Map<String, Value>) {
    let public = op
        .get("security")
        .and_then(Value::as_array)
        .is_some_and(|s| {
            s.iter()
                .any(|r| r.as_object().is_some_and(|o| o.is_empty()))
        });
    let has_body = op.contains_key("requestBody");
    let takes_input = has_body
        || op
            .get("parameters")
            .and_then(Value::as_array)
            .is_some_and(|p| !p.is_empty());
    let has_query = op
        .get("parameters")
        .and_then(Value::as_array)
        .is_some_and(|p| p.iter().any(|p| p["in"] == "query"));
    let Some(responses) = op.get_mut("responses").and_then(Value::as_object_mut) else {
        return;
    };
    for (status, response) in responses.iter_mut() {
        let Some(response) = response.as_object_mut() else {
            continue;
        };
        if let Some(content) = response.get_mut("content").and_then(Value::as_object_mut)
            && content
                .get("application/json")
                .is_some_and(|c| c["schema"]["$ref"] == PROBLEM_REF)
            && let Some(c) = content.remove("application/json")
        {
            content.insert("application/problem+json".into(), c);
        }
        if response.get("description").is_none_or(|d| d == "") {
            let reason = status
                .parse::<u16>()
                .ok()
                .and_then(|s| axum::http::StatusCode::from_u16(s).ok())
                .and_then(|s| s.canonical_reason())
                .unwrap_or("Response");
            response.insert("description".into(), json!(reason));
        }
    }
    let upgrade = responses.contains_key("101");
    let mut add = |status: &str, description: &str| {
        responses
            .entry(status)
            .or_insert_with(|| problem(description));
    };
    if takes_input && !upgrade {
        add(
            "400",
            "Malformed request: a path parameter or body that does not parse",
        );
    }
    if !public && method != "options" {
        add("401", "Missing, invalid or expired credentials");
    }
    if has_query || has_body {
        add(
            "422",
            "A query parameter or body field is invalid; `field` names it",
        );
    }
    if has_body {
        add("413", "The request body is larger than allowed");
        add("415", "The request body's content type is not accepted");
    }
}
