//! The rooms of the house import one way (docs/architecture.md): the graph of the
//! server's top-level modules (`crate::x` paths outside tests and comments) and of
//! the web UI's modules (static `import … from`) has no circle, and the lower rooms
//! never reach up into the HTTP layer or the application state.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, ext, out);
        } else if path.extension().is_some_and(|e| e == ext) {
            out.push(path);
        }
    }
}

/// The source as compiled outside tests, without line comments: up to its first
/// inline `#[cfg(test)] mod … {` (a `#[cfg(test)] mod tests;` declaring a file of
/// its own, itself not scanned as it sits in a `tests` file, is passed over).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut kept = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        if line.starts_with("#[cfg(test)]") {
            let next = lines.get(i + 1).map_or("", |l| l.trim());
            if next.starts_with("mod ") && next.ends_with(';') {
                i += 2;
                continue;
            }
            break;
        }
        kept.push(lines[i].split("//").next().unwrap_or_default());
        i += 1;
    }
    kept.join("\n")
}

/// The identifiers after `prefix` (`crate::db` → `db`; `crate::{db, store}` → both).
fn paths_after(text: &str, prefix: &str) -> BTreeSet<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices(prefix) {
        let rest = &text[i + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = group.split('}').next().unwrap_or_default();
            out.extend(group.split(',').map(|p| ident(p.trim())));
        } else {
            out.insert(ident(rest));
        }
    }
    out.retain(|m| !m.is_empty());
    out
}

/// A circle of `graph`, as the path around it, if there is one.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|n| n == node) {
            let mut found = path[at..].to_vec();
            found.push(node.to_string());
            return Some(found);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, path, done) {
                return Some(found);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut Vec::new(), &mut done))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Each top-level module of `server/src` and the modules it names.
fn server_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = repo().join("server/src");
    let mut all = Vec::new();
    files(&src, "rs", &mut all);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in all {
        let rel = path.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if top == "lib" || top == "main" || path.file_name().is_some_and(|f| f == "tests.rs") {
            continue;
        }
        let modules: BTreeSet<String> = paths_after(&code(&path), "crate::")
            .into_iter()
            .filter(|m| *m != top && (src.join(format!("{m}.rs")).exists() || src.join(m).is_dir()))
            .collect();
        graph.entry(top).or_default().extend(modules);
    }
    graph
}

#[test]
fn the_server_modules_import_without_a_circle() {
    let graph = server_graph();
    assert!(graph.len() > 15, "found the modules: {graph:?}");
    assert!(
        graph["http"].contains("db"),
        "the scan sees imports: {graph:?}"
    );
    if let Some(found) = circle(&graph) {
        panic!("an import circle: {}", found.join(" → "));
    }
    // The lower rooms never reach up into the HTTP layer, the application state or
    // the services built on them.
    let upper = [
        "http", "state", "analyses", "report", "startup", "commands", "cli",
    ];
    for lower in [
        "db",
        "store",
        "domain",
        "error",
        "calibration",
        "live",
        "samples",
        "progress",
        "placement",
        "scenario",
        "telemetry",
        "config",
        "auth",
    ] {
        for up in upper {
            assert!(
                !graph[lower].contains(up),
                "`{lower}` imports `{up}` (it sits below it): {:?}",
                graph[lower]
            );
        }
    }
}

#[test]
fn the_web_modules_import_without_a_circle() {
    let web = repo().join("web/js");
    let mut all = Vec::new();
    files(&web, "js", &mut all);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in &all {
        let text = std::fs::read_to_string(path).unwrap();
        let dir = path.parent().unwrap();
        let name = path
            .strip_prefix(&web)
            .unwrap()
            .to_string_lossy()
            .to_string();
        let mut targets = BTreeSet::new();
        for line in text
            .lines()
            .filter(|l| l.trim_start().starts_with("import "))
        {
            let Some(spec) = line.split(" from ").nth(1) else {
                continue;
            };
            let spec = spec
                .trim()
                .trim_end_matches(';')
                .trim_matches(|c| c == '\'' || c == '"');
            if !spec.starts_with('.') {
                continue;
            }
            let target = dir
                .join(spec)
                .canonicalize()
                .unwrap_or_else(|e| panic!("{name} imports {spec}, which is not there: {e}"));
            let web = web.canonicalize().unwrap();
            targets.insert(
                target
                    .strip_prefix(&web)
                    .unwrap()
                    .to_string_lossy()
                    .to_string(),
            );
        }
        graph.insert(name, targets);
    }
    assert!(graph.len() > 10, "{graph:?}");
    assert!(graph["pages/session.js"].contains("api.js"), "{graph:?}");
    if let Some(found) = circle(&graph) {
        panic!("an import circle in web/js: {}", found.join(" → "));
    }
    for (page, imports) in graph.iter().filter(|(p, _)| p.starts_with("pages/")) {
        assert!(
            !imports.contains("app.js"),
            "{page} imports the shell (app.js)"
        );
    }
}
