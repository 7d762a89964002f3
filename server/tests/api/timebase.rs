//! Damaged captures, built from sines whose weighted values are known
//! analytically, through both `vibrolab analyze` and upload + `GET /exposure`:
//! a stalled sketch (one pause, several pauses), a board reset, integer-millis
//! stamps, USB-batched arrival stamps, lost and repeated lines, a declared rate
//! that is not the real one. Each must give a_w within 2 %, the rate within
//! 0.1 % and the duration within 0.5 % of the truth, and the CLI and the
//! stored analysis must agree (one file, one verdict).

use std::f64::consts::{SQRT_2, TAU};
use std::fmt::Write as _;

use analysis::units::Hertz;
use analysis::weighting::Weighting;
use serde_json::Value;

use crate::helpers::{TestApp, analyze_json, assert_within};
use crate::on_both_backends;

/// Per axis: frequency (Hz) and r.m.s. (m/s²) of the sine; z also carries gravity.
const TONES: [(f64, f64); 3] = [(80.0, 6.0), (31.5, 3.0), (16.0, 2.0)];
const GRAVITY_M_S2: f64 = 9.80665;

/// The acceleration of each axis at time t (s).
fn signal(t: f64) -> [f64; 3] {
    let mut a = TONES.map(|(f, rms)| rms * SQRT_2 * (TAU * f * t + f).sin());
    a[2] += GRAVITY_M_S2;
    a
}

/// |Wh(f)| · r.m.s.: the steady weighted value of each axis.
fn expected_a_w() -> [f64; 3] {
    TONES.map(|(f, rms)| rms * Weighting::Wh.magnitude(Hertz::new(f).expect("f")))
}

/// SplitMix64, seeded: which lines are lost or repeated.
struct Lines(u64);
impl Lines {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A damaged capture and the truth about it.
struct Damaged {
    name: &'static str,
    text: String,
    /// The stream's declared rate (what the lab typed when creating it).
    declared_hz: f64,
    rate_hz: f64,
    /// Seconds of signal (sum over the segments).
    duration_s: f64,
    segments: usize,
}

fn csv_t_s(pieces: &[(f64, f64)], fs: f64, lost: f64, repeated: f64, seed: u64) -> (String, f64) {
    let mut text = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    let mut dice = Lines(seed);
    let mut seconds = 0.0;
    for &(start_s, length_s) in pieces {
        let n = (length_s * fs).round() as usize;
        seconds += n as f64 / fs;
        for i in 0..n {
            let t = start_s + i as f64 / fs;
            let [x, y, z] = signal(t);
            let line = format!("{t:.6},{x:.5},{y:.5},{z:.5}\n");
            let roll = dice.next_unit();
            // Never the first or last line of a piece: those fix the span.
            if i > 0 && i + 1 < n && roll < lost {
                continue;
            }
            text += &line;
            if i > 0 && roll > 1.0 - repeated {
                text += &line;
            }
        }
    }
    (text, seconds)
}

fn captures() -> Vec<Damaged> {
    let mut out = Vec::new();
    let (text, duration_s) = csv_t_s(&[(0.0, 30.0), (35.0, 30.0)], 1000.0, 0.0, 0.0, 1);
    out.push(Damaged {
        name: "one 5 s pause",
        text,
        declared_hz: 1000.0,
        rate_hz: 1000.0,
        duration_s,
        segments: 2,
    });
    let (text, duration_s) = csv_t_s(
        &[
            (0.0, 12.0),
            (12.5, 15.0),
            (40.0, 9.0),
            (49.2, 14.0),
            (70.0, 11.0),
        ],
        1000.0,
        0.0,
        0.0,
        2,
    );
    out.push(Damaged {
        name: "four pauses",
        text,
        declared_hz: 1000.0,
        rate_hz: 1000.0,
        duration_s,
        segments: 5,
    });
    let (text, duration_s) = csv_t_s(&[(0.0, 60.0)], 1000.0, 0.01, 0.005, 3);
    out.push(Damaged {
        name: "1 % lost and 0.5 % repeated lines",
        text,
        declared_hz: 1000.0,
        rate_hz: 1000.0,
        duration_s,
        segments: 1,
    });
    // A CSV logger at 400 Hz printing millis(): stamps 2 or 3 ms apart; the board
    // resets after 30 s (the header again, millis() from 0).
    let mut text = String::new();
    let fs = 400.0;
    for (origin_s, start_ms) in [(0.0, 12.0), (31.5, 9.0)] {
        text += "t_ms,x,y,z\n";
        for i in 0..12_000 {
            let t = origin_s + i as f64 / fs;
            let [x, y, z] = signal(t);
            let t_ms = (start_ms + i as f64 * 1000.0 / fs).floor();
            let _ = writeln!(
                text,
                "{t_ms},{:.0},{:.0},{:.0}",
                x / GRAVITY_M_S2 * 256.0,
                y / GRAVITY_M_S2 * 256.0,
                z / GRAVITY_M_S2 * 256.0
            );
        }
    }
    out.push(Damaged {
        name: "integer millis at 400 Hz and a board reset",
        text,
        declared_hz: 400.0,
        rate_hz: 400.0,
        duration_s: 60.0,
        segments: 2,
    });
    // The Serial Monitor's "Show timestamp": the host stamps each line when its
    // USB transfer arrives, 16 lines at a time, 2–9 ms late; the sketch stalls
    // for 4 s after 30 s. The stream was declared at 1000 Hz by mistake.
    let mut text = String::new();
    let fs = 400.0;
    let mut dice = Lines(5);
    for (origin_s, n) in [(0.0, 12_000usize), (34.0, 12_000)] {
        let mut arrival_ms = 0.0;
        for i in 0..n {
            let t = origin_s + i as f64 / fs;
            if i % 16 == 0 {
                let transfer_end = origin_s + (i + 15) as f64 / fs;
                arrival_ms = (9.0 * 3600.0 + transfer_end) * 1000.0 + 2.0 + 7.0 * dice.next_unit();
            }
            let ms = arrival_ms.floor() as u64;
            let (h, m, s, l) = (ms / 3_600_000, ms / 60_000 % 60, ms / 1000 % 60, ms % 1000);
            let [x, y, z] = signal(t);
            let _ = write!(
                text,
                "{h:02}:{m:02}:{s:02}.{l:03} -> x:{x:.2},y:{y:.2},z:{z:.2}\r\n"
            );
        }
    }
    out.push(Damaged {
        name: "USB-batched arrival stamps, a 4 s stall, a wrong declared rate",
        text,
        declared_hz: 1000.0,
        rate_hz: 400.0,
        duration_s: 60.0,
        segments: 2,
    });
    out
}

fn check(capture: &Damaged, doc: &Value, via: &str) {
    let name = format!("{} via {via}", capture.name);
    assert_within(
        &format!("{name}: sample_rate_hz"),
        doc["sample_rate_hz"].as_f64().expect("rate"),
        capture.rate_hz,
        1e-3,
    );
    assert_within(
        &format!("{name}: duration_s"),
        doc["duration_s"].as_f64().expect("duration"),
        capture.duration_s,
        5e-3,
    );
    let segments = doc["segments"].as_array().expect("segments");
    assert_eq!(segments.len(), capture.segments, "{name}: {segments:?}");
    let summed: f64 = segments
        .iter()
        .map(|s| s["duration_s"].as_f64().expect("segment duration"))
        .sum();
    assert_within(
        &format!("{name}: Σ segments"),
        summed,
        doc["duration_s"].as_f64().unwrap(),
        1e-9,
    );
    for (axis, want) in ["x", "y", "z"].into_iter().zip(expected_a_w()) {
        let got = doc["axes"][axis]["weighted_rms_m_s2"]
            .as_f64()
            .expect("a_w");
        assert_within(&format!("{name}: a_w {axis}"), got, want, 0.02);
    }
    if capture.segments > 1 {
        assert!(
            doc["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .any(|w| w["code"] == "segmented"),
            "{name}: the split is stated: {}",
            doc["warnings"]
        );
    }
}

async fn damaged_captures_give_one_right_verdict(app: TestApp) {
    let admin = app.admin_token().await;
    let dir = std::env::temp_dir().join(format!("vibrolab_damaged_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (i, capture) in captures().into_iter().enumerate() {
        let path = dir.join(format!("capture_{i}.txt"));
        std::fs::write(&path, &capture.text).expect("write capture");
        let cli = analyze_json(&path);
        check(&capture, &cli, "vibrolab analyze");

        let (stream, _) = app
            .upload_capture(
                &admin,
                &format!("damaged capture {i}"),
                capture.declared_hz,
                capture.text.clone().into_bytes(),
            )
            .await;
        let stored = app.hand_arm_exposure(&admin, stream).await;
        check(&capture, &stored, "upload + GET /exposure");
        // One file, one verdict: the same figures from the file and the stored stream.
        for field in ["sample_rate_hz", "duration_s", "a_hv_m_s2"] {
            assert_within(
                &format!("{}: {field} CLI vs stored", capture.name),
                stored[field].as_f64().unwrap(),
                cli[field].as_f64().unwrap(),
                1e-6,
            );
        }
        assert_eq!(
            stored["daily"]["status"], cli["daily"]["status"],
            "{}",
            capture.name
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
on_both_backends!(damaged_captures_give_one_right_verdict);
