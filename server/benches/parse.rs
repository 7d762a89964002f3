//! Parse throughput (lines/s) of each sketch format of `shared/docs/sensors/formats.md`,
//! clean and dirty: `cargo bench -p vibrolab-server --bench parse`.
//!
//! Inputs are the shared serial captures (`shared/fixtures/serial`) where one exists for the
//! format; the i2cdevlib, tutorial and Serial Monitor inputs are built from the counts of the
//! CSV capture, printed the way those sketches print them. Every input is repeated to about
//! 16 000 lines so one iteration is long enough to time and short enough to stay in cache.

use std::path::PathBuf;
use std::time::Duration;

use analysis::units::SampleRate;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use server::ingest::parse::{FirstLinePolicy, Format, FormatChoice, ParseOptions, Parser};

/// Lines per benchmark input (inputs are repeated up to this).
const TARGET_LINES: usize = 16_000;

fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/fixtures/serial")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
}

/// Counts (t_ms, x, y, z) of the CSV capture: the sensor data behind the synthetic inputs.
fn csv_counts() -> Vec<[i64; 4]> {
    String::from_utf8(fixture("csv_t_ms_xyz_400hz_115200.csv"))
        .expect("utf-8 capture")
        .lines()
        .skip(1)
        .filter_map(|line| {
            let v: Vec<i64> = line
                .trim()
                .split(',')
                .map(|f| f.parse().ok())
                .collect::<Option<_>>()?;
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .collect()
}

/// `text` repeated until it has at least [`TARGET_LINES`] lines; returns it and its line count.
fn repeated(text: &[u8]) -> (Vec<u8>, u64) {
    let lines = text.iter().filter(|&&b| b == b'\n').count().max(1);
    let copies = TARGET_LINES.div_ceil(lines);
    (text.repeat(copies), (lines * copies) as u64)
}

/// Every input: (name, format choice, bytes).
fn inputs() -> Vec<(&'static str, FormatChoice, Vec<u8>)> {
    let counts = csv_counts();
    let i2cdevlib: String = counts
        .iter()
        .map(|[_, x, y, z]| format!("accel:\t{x}\t{y}\t{z}\r\n"))
        .collect();
    // HowToMechatronics: counts / 256 in g with two decimals, three spaces between fields.
    let tutorial: String = counts
        .iter()
        .map(|[_, x, y, z]| {
            let g = |c: &i64| *c as f64 / 256.0;
            format!("Xa= {:.2}   Ya= {:.2}   Za= {:.2}\r\n", g(x), g(y), g(z))
        })
        .collect();
    // IDE 1.8 Serial Monitor timestamps, one per 4-line chunk, on plotter lines.
    let plotter = String::from_utf8(fixture("plotter_xyz_400hz_115200.txt")).expect("utf-8");
    let serial_monitor: String = plotter
        .lines()
        .enumerate()
        .map(|(i, line)| {
            let ms = 45_296_789 + (i / 4) * 10;
            format!(
                "{:02}:{:02}:{:02}.{:03} -> {line}\n",
                ms / 3_600_000,
                ms / 60_000 % 60,
                ms / 1000 % 60,
                ms % 1000
            )
        })
        .collect();
    // Dirty plotter stream: every 10th line damaged the way a serial line is (a cut line,
    // line noise, two lines run together, a non-finite value, a NUL, an over-long run).
    let damage = [
        "x:2.39,y:4.",
        "x\u{fffd}\u{fffd}2.3",
        "x:0.35,y:3.14,z:10.08x:2.39,y:4.31,z:10.16",
        "x:nan,y:3.14,z:10.08",
        "x:0.35,y:\0,z:10.08",
        "*** TAP ***",
    ];
    let dirty_plotter: String = plotter
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i % 10 == 9 {
                format!("{}\r\n", damage[(i / 10) % damage.len()])
            } else {
                format!("{line}\r\n")
            }
        })
        .collect();
    let fixed = FormatChoice::Fixed;
    vec![
        (
            "adafruit_sensortest",
            fixed(Format::AdafruitSensortest),
            fixture("adafruit_sensortest_400hz_500000.txt"),
        ),
        (
            "sparkfun_example",
            fixed(Format::SparkfunExample),
            fixture("sparkfun_example_9600.txt"),
        ),
        (
            "i2cdevlib_raw",
            fixed(Format::I2cdevlibRaw),
            i2cdevlib.into_bytes(),
        ),
        (
            "tutorial_xa_ya_za",
            fixed(Format::TutorialXaYaZa),
            tutorial.into_bytes(),
        ),
        (
            "serial_plotter",
            fixed(Format::SerialPlotter),
            plotter.clone().into_bytes(),
        ),
        (
            "csv",
            fixed(Format::Csv),
            fixture("csv_t_ms_xyz_400hz_115200.csv"),
        ),
        (
            "serial_monitor_timestamps",
            fixed(Format::SerialPlotter),
            serial_monitor.into_bytes(),
        ),
        (
            "auto_detect_plotter",
            FormatChoice::Auto,
            plotter.into_bytes(),
        ),
        (
            "dirty_plotter_10pct_damaged",
            FormatChoice::Auto,
            dirty_plotter.into_bytes(),
        ),
        (
            "dirty_mixed_line_endings",
            FormatChoice::Auto,
            fixture("fault_line_endings_mixed.txt"),
        ),
        (
            "dirty_partial_first_line_csv",
            FormatChoice::Auto,
            fixture("fault_partial_first_line.csv"),
        ),
    ]
}

fn parse(c: &mut Criterion) {
    let mut group = c.benchmark_group("parse");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, format, text) in inputs() {
        let (bytes, lines) = repeated(&text);
        let options = ParseOptions {
            format,
            nominal_rate: SampleRate::new(400.0).ok(),
            first_line: FirstLinePolicy::Auto,
            ..Default::default()
        };
        // The input must parse to samples, or the figure measures nothing.
        let mut check = Parser::new(options);
        check.feed(&bytes);
        let capture = check.finish();
        assert!(
            capture.accepted as u64 > lines / 2,
            "{name}: only {} of {lines} lines parsed",
            capture.accepted
        );
        group.throughput(Throughput::Elements(lines));
        group.bench_with_input(BenchmarkId::from_parameter(name), &bytes, |b, bytes| {
            b.iter(|| {
                let mut parser = Parser::new(options);
                // Fed in serial-read-sized pieces, as the gateway and the WebSocket text path do.
                for piece in bytes.chunks(4096) {
                    parser.feed(piece);
                }
                std::hint::black_box(parser.finish().accepted)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, parse);
criterion_main!(benches);
