//! The fuzz targets' checks (fuzz/src/checks.rs, the same code libFuzzer runs under
//! `scripts/fuzz`) replayed on stable Rust over the committed corpus: the inputs the
//! fuzzers kept for new coverage (fuzz/corpus-seed/<target>/, minimised with
//! `cargo fuzz cmin`), every input that once failed (fuzz/regressions/<target>/),
//! and the sample serial captures. So each finding stays fixed, and every test run
//! exercises the parsers with the fuzzers' hardest inputs.

#[path = "../../fuzz/src/checks.rs"]
mod checks;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

/// The files directly in `dir`, sorted; none when it does not exist.
fn inputs(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn every_fuzz_target_holds_on_its_corpus_and_past_findings() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/serial");
    let captures = inputs(&fixtures);
    assert!(
        !captures.is_empty(),
        "no sample captures in {}",
        fixtures.display()
    );
    let mut failures = Vec::new();
    for (target, check) in checks::TARGETS {
        let seeds = inputs(&fuzz_dir().join("corpus-seed").join(target));
        let findings = inputs(&fuzz_dir().join("regressions").join(target));
        assert!(
            seeds.len() >= 10,
            "fuzz/corpus-seed/{target} holds {} inputs: run scripts/fuzz and commit its minimised corpus",
            seeds.len()
        );
        let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
        for path in seeds.iter().chain(&findings) {
            let bytes = std::fs::read(path).expect("read corpus input");
            cases.push((path.display().to_string(), bytes));
        }
        // The captures as they come, behind a leading byte that each target reads as
        // its mode (a piece size, a format, a quantum).
        for path in &captures {
            let bytes = std::fs::read(path).expect("read capture");
            for lead in [1u8, 7, 64] {
                let mut input = vec![lead, lead, lead];
                input.extend_from_slice(&bytes[..bytes.len().min(16 * 1024)]);
                cases.push((format!("{} after {lead}", path.display()), input));
            }
        }
        for (name, bytes) in &cases {
            if let Err(panic) = catch_unwind(AssertUnwindSafe(|| check(bytes))) {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_string()))
                    .unwrap_or_default();
                failures.push(format!("{target} on {name}: {message}"));
            }
        }
        eprintln!(
            "{target}: {} corpus inputs, {} past findings, {} captures: ok",
            seeds.len(),
            findings.len(),
            captures.len()
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
