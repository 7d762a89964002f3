//! What every test and bench that runs a server needs of its database: a name no
//! other run uses, the test PostgreSQL server's URL (or a printed reason it is not
//! there), and that URL pointed at another database. One copy, included by the API
//! tests, the reliability tests and the ingest benchmark (`#[path]`).

use std::sync::atomic::{AtomicU32, Ordering};

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// `prefix` with the process id, a counter and the clock's nanoseconds: unique
/// across the processes and threads of one machine.
pub fn unique(prefix: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!(
        "{prefix}_{}_{}_{nanos}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// The admin URL of the test PostgreSQL server, or None (and a printed reason).
#[allow(dead_code)] // not every includer runs PostgreSQL variants
pub fn postgres_url() -> Option<String> {
    match std::env::var("VIBROLAB_TEST_POSTGRES_URL") {
        Ok(url) if !url.is_empty() => Some(url),
        _ => {
            eprintln!(
                "SKIPPED: VIBROLAB_TEST_POSTGRES_URL is not set, so this PostgreSQL test does not run"
            );
            None
        }
    }
}

/// `postgres://user@host:port[/db][?params]` with the database `name` instead.
pub fn with_database(url: &str, name: &str) -> String {
    let (base, query) = url
        .split_once('?')
        .map_or((url, None), |(b, q)| (b, Some(q)));
    let after_scheme = base.find("://").map_or(0, |i| i + 3);
    let base = match base[after_scheme..].find('/') {
        Some(i) => &base[..after_scheme + i],
        None => base,
    };
    match query {
        Some(q) => format!("{base}/{name}?{q}"),
        None => format!("{base}/{name}"),
    }
}

#[test]
fn a_url_points_at_another_database() {
    for (url, want) in [
        ("postgres://u@h:5432/postgres", "postgres://u@h:5432/x"),
        ("postgres://u@h:5432", "postgres://u@h:5432/x"),
        (
            "postgres://u@h/db?sslmode=disable",
            "postgres://u@h/x?sslmode=disable",
        ),
    ] {
        assert_eq!(with_database(url, "x"), want);
    }
    assert_ne!(unique("a"), unique("a"));
}
