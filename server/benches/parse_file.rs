//! Parse-only timing of one capture file, in process: what `vibrolab analyze` and an
//! upload spend in the parser, without the process start, the analysis or the store.
//! (`bench/run_product_bench.sh` times `vibrolab parse FILE --json` beside pandas
//! `read_csv` instead: the product path, with no second optimised build.)
//!
//! The file is read into memory once (timed apart); then one warm-up parse is
//! discarded and `--runs` parses with [`server::ingest::parse::parse_bytes`] (format
//! auto-detected, as `vibrolab analyze FILE` does) are timed. Prints one JSON object
//! on stdout: the median and every run in seconds, what the parser made of the file
//! (format, samples accepted, lines rejected, rate) and the process high-water mark
//! (`VmHWM`, MiB) with the file size.
//!
//! Run: `cargo bench -p vibrolab-server --bench parse_file -- --file rec.csv --runs 3`

use std::time::Instant;

use server::ingest::parse::{ParseOptions, parse_bytes};

fn vm_hwm_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Parses 1000 rows printed as pandas `to_csv()` prints them and checks nothing is lost.
fn smoke_test() {
    let mut text = String::from(",t_s,x_m_s2,y_m_s2,z_m_s2\n");
    for i in 0..1000 {
        let t = i as f64 / 1000.0;
        text += &format!("{i},{t:?},{:e},-8.71113e-05,9.80665\n", (t * 500.0).sin());
    }
    let capture = parse_bytes(text.as_bytes(), ParseOptions::default());
    assert_eq!(capture.accepted, 1000, "{:?}", capture.rejected_by_reason);
    assert_eq!(capture.rejected_count, 1, "only the header is rejected");
    println!("parse_file: no --file given; the 1000-row pandas-style smoke capture parsed whole");
}

fn main() {
    let mut file = None;
    let mut runs = 3usize;
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        match arg.as_str() {
            // cargo bench passes --bench to harness = false targets.
            "--bench" => {}
            "--file" => file = it.next(),
            "--runs" => {
                runs = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&n| n >= 1)
                    .unwrap_or_else(|| {
                        eprintln!("--runs needs a number >= 1");
                        std::process::exit(2)
                    })
            }
            "-h" | "--help" => {
                println!("parse_file bench: --file FILE [--runs N]   (prints JSON)");
                return;
            }
            other => {
                eprintln!("unknown argument {other}");
                std::process::exit(2);
            }
        }
    }
    let Some(file) = file else {
        // `cargo test --all-targets` runs every bench once without arguments: check the
        // measured path on a small pandas-style capture instead of timing a file.
        smoke_test();
        return;
    };
    let t0 = Instant::now();
    let bytes = std::fs::read(&file).unwrap_or_else(|e| {
        eprintln!("{file}: {e}");
        std::process::exit(1)
    });
    let read_s = t0.elapsed().as_secs_f64();
    let hwm_after_read = vm_hwm_mib();

    let mut capture = parse_bytes(&bytes, ParseOptions::default()); // warm-up
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        drop(capture);
        let t = Instant::now();
        capture = parse_bytes(&bytes, ParseOptions::default());
        times.push(t.elapsed().as_secs_f64());
    }
    let doc = serde_json::json!({
        "file": file,
        "file_mib": bytes.len() as f64 / (1u64 << 20) as f64,
        "read_s": read_s,
        "median_s": median(&times),
        "runs_s": times,
        "format": capture.format,
        "lines": capture.lines,
        "accepted": capture.accepted,
        "rejected_count": capture.rejected_count,
        "first_rejected": capture.rejected.first(),
        "sample_rate_hz": capture.sample_rate_hz,
        "time_source": capture.time_source,
        "units": capture.units,
        "warnings": capture.warnings,
        "vm_hwm_mib": {"after_read": hwm_after_read, "after_runs": vm_hwm_mib()},
    });
    println!("{doc}");
}
