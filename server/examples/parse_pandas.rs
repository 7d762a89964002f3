//! Parse speed on an hour of 1 kHz data written by pandas `DataFrame.to_csv()`
//! (issue 13): `cargo run --release -p vibrolab-server --example parse_pandas`.
//!
//! 3.6 M rows of `t_s` and three axes in m/s², printed as Python `repr` does
//! (shortest round trip, `-8.71113e-05` below 1e-4), once with pandas' default
//! unnamed index column (`,t_s,x_m_s2,…` / `0,0.0,…`) and once with
//! `index=False`. The input is fed in 64 KiB pieces, as `parse_reader` reads a
//! file; the best of three runs is printed as lines/s and MB/s.

#[path = "../tests/support/printed_floats.rs"]
mod printed_floats;

use std::f64::consts::TAU;
use std::time::Instant;

use printed_floats::python_repr;
use server::ingest::parse::{ParseOptions, Parser};

const ROWS: usize = 3_600_000;
const RATE_HZ: f64 = 1000.0;
const RUNS: usize = 3;

/// A small seeded generator (xorshift64*), so the input is the same every run.
struct Noise(u64);

impl Noise {
    /// Uniform in [−1, 1).
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The CSV text, with or without pandas' index column.
fn pandas_csv(index: bool) -> Vec<u8> {
    let mut noise = Noise(0x5eed_cafe);
    let mut out = String::with_capacity(ROWS * 64);
    if index {
        out.push(',');
    }
    out.push_str("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    for i in 0..ROWS {
        let t = i as f64 / RATE_HZ;
        let x = 0.8 * (TAU * 31.5 * t).sin() + 0.05 * noise.next();
        let y = 0.3 * (TAU * 8.0 * t + 1.0).sin() + 0.02 * noise.next();
        let z = 9.80665 + 0.5 * (TAU * 16.0 * t).sin() + 0.05 * noise.next();
        if index {
            out.push_str(&i.to_string());
            out.push(',');
        }
        for (k, v) in [t, x, y, z].into_iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            out.push_str(&python_repr(v));
        }
        out.push('\n');
    }
    out.into_bytes()
}

fn measure(name: &str, bytes: &[u8]) {
    let exponent_rows = bytes
        .split(|&b| b == b'\n')
        .filter(|line| line.contains(&b'e'))
        .count();
    let mut best = f64::INFINITY;
    let mut summary = String::new();
    for _ in 0..RUNS {
        let start = Instant::now();
        let mut parser = Parser::new(ParseOptions::default());
        for piece in bytes.chunks(64 * 1024) {
            parser.feed(piece);
        }
        let capture = parser.finish();
        let elapsed = start.elapsed().as_secs_f64();
        best = best.min(elapsed);
        summary = format!(
            "format {:?}, {} lines, {} accepted, {} rejected",
            capture.format, capture.lines, capture.accepted, capture.rejected_count
        );
        std::hint::black_box(capture);
    }
    let lines = bytes.iter().filter(|&&b| b == b'\n').count() as f64;
    println!(
        "{name}: {:.2} MB, {exponent_rows} rows with an exponent; best of {RUNS}: {best:.3} s = \
         {:.2} M lines/s, {:.1} MB/s; {summary}",
        bytes.len() as f64 / 1e6,
        lines / best / 1e6,
        bytes.len() as f64 / best / 1e6,
    );
}

fn main() {
    measure("pandas to_csv() (index column)", &pandas_csv(true));
    measure("pandas to_csv(index=False)", &pandas_csv(false));
}
