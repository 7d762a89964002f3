//! The ISO 8041-1:2017 5.9 saw-tooth signal bursts: what a conforming meter
//! reads (Tables 7 and 8) for bursts of 1, 2, 4, 8 and 16 cycles and the
//! continuous signal, against this crate's exposure assessment with its stated
//! start-up convention (filters from rest at the first sample).
//!
//! Reference data, committed and never computed here:
//! `fixtures/iso8041_sawtooth_bursts.json` (Table 6 signal parameters, the
//! printed indications and their tolerances: 10 %, VDV 12 %). The whole-body
//! rows checked are Wd (x axis) and Wk (z axis), the weightings an exposure
//! assessment applies; the hand-arm row is Wh (r.m.s. only: ISO 8041-1 prints
//! no VDV or MTVV for hand-arm).
//!
//! Beside the standard's tolerance, every cell must be within
//! [`REPRODUCTION_PERCENT`]: the printed figures have three significant digits
//! and come from a digital simulation of the same analogue filters, so a
//! faithful implementation lands far inside 10 %, and a start-up or window
//! convention gone wrong (a burst read from its peak, a circular filter, a
//! different integration time) shows as several per cent.

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use analysis::exposure::{
    AssessOptions, ExposureAssessment, ExposureKind, RunningRms, assess_segments,
};
use analysis::timebase::SegmentPlan;
use serde_json::Value;

/// Largest deviation from a printed cell this implementation is held to, %.
const REPRODUCTION_PERCENT: f64 = 3.0;

fn fixture() -> Value {
    serde_json::from_str(include_str!("fixtures/iso8041_sawtooth_bursts.json"))
        .expect("fixture parses")
}

/// The saw-tooth burst record of Table 6: `cycles` = `None` for the continuous row.
fn burst_record(app: &Value, cycles: Option<u32>, fs: f64) -> Vec<f64> {
    let omega = app["angular_frequency_rad_s"].as_f64().unwrap();
    let period = TAU / omega;
    let duration = app["duration_s"].as_f64().unwrap();
    let start = app["start_time_s"].as_f64().unwrap();
    let repeat = app["repeat_time_s"].as_f64().unwrap();
    let n = (duration * fs).round() as usize;
    // Upward zero crossing at phase 0: ramp 0 → 1, fall to −1, ramp to 0.
    let sawtooth = |t: f64| {
        let phase = (t / period + 0.5).fract();
        2.0 * phase - 1.0
    };
    (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            match cycles {
                None => sawtooth(t),
                Some(c) => {
                    if t < start {
                        return 0.0;
                    }
                    let k = ((t - start) / repeat).floor();
                    let local = t - start - k * repeat;
                    if local < f64::from(c) * period {
                        sawtooth(local)
                    } else {
                        0.0
                    }
                }
            }
        })
        .collect()
}

fn assess(
    record: &[f64],
    fs: f64,
    kind: ExposureKind,
    running_rms: RunningRms,
) -> ExposureAssessment {
    let plan = SegmentPlan::uniform(record.len(), fs);
    let options = AssessOptions {
        running_rms,
        ..Default::default()
    };
    assess_segments(&plan, [record, record, record], kind, 8.0, &options).expect("assessment")
}

/// Checks one cell; returns its deviation in %.
fn cell(what: &str, got: f64, printed: f64, tolerance: f64) -> f64 {
    let deviation = 100.0 * (got / printed - 1.0);
    assert!(
        deviation.abs() <= tolerance,
        "{what}: {got:.5} against the printed {printed} ({deviation:+.2} %, standard's tolerance {tolerance} %)"
    );
    assert!(
        deviation.abs() <= REPRODUCTION_PERCENT,
        "{what}: {got:.5} against the printed {printed} ({deviation:+.2} %): inside the standard's \
         {tolerance} % but not the {REPRODUCTION_PERCENT} % a faithful simulation reaches"
    );
    deviation
}

fn rows(app: &Value, weighting: &str) -> BTreeMap<String, Value> {
    app["rows"][weighting]
        .as_object()
        .expect("rows")
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

fn cycles_of(label: &str) -> Option<u32> {
    (label != "continuous").then(|| label.parse().expect("cycle count"))
}

#[test]
fn whole_body_bursts_read_as_table_8_for_wd_and_wk() {
    let fixture = fixture();
    let app = &fixture["applications"]["whole-body"];
    let tol = &fixture["tolerance_percent"];
    let fs = 4000.0;
    let mut worst = 0.0f64;
    for label in ["1", "2", "4", "8", "16", "continuous"] {
        let record = burst_record(app, cycles_of(label), fs);
        let linear = assess(&record, fs, ExposureKind::WholeBody, RunningRms::Linear);
        let exponential = assess(
            &record,
            fs,
            ExposureKind::WholeBody,
            RunningRms::Exponential,
        );
        for (weighting, lin, exp) in [
            ("Wd", &linear.axes.x, &exponential.axes.x),
            ("Wk", &linear.axes.z, &exponential.axes.z),
        ] {
            let printed = &rows(app, weighting)[label];
            let name = |q: &str| format!("{weighting}, {label} cycles, {q}");
            let p = |q: &str| printed[q].as_f64().unwrap();
            let t = |q: &str| tol[q].as_f64().unwrap();
            for (q, got) in [
                ("rms", lin.weighted_rms_m_s2),
                ("vdv", lin.vdv_m_s1_75),
                ("mtvv_linear", lin.mtvv_m_s2.expect("linear MTVV")),
                ("mtvv_exponential", exp.mtvv_m_s2.expect("exponential MTVV")),
            ] {
                let d = cell(&name(q), got, p(q), t(q));
                worst = worst.max(d.abs());
            }
        }
    }
    println!("whole-body saw-tooth bursts: worst deviation from Table 8 {worst:.2} %");
}

#[test]
fn hand_arm_bursts_read_as_table_7_for_wh() {
    let fixture = fixture();
    let app = &fixture["applications"]["hand-arm"];
    let tolerance = fixture["tolerance_percent"]["rms"].as_f64().unwrap();
    let fs = 20_000.0;
    let mut worst = 0.0f64;
    for (label, printed) in rows(app, "Wh") {
        let record = burst_record(app, cycles_of(&label), fs);
        let doc = assess(&record, fs, ExposureKind::HandArm, RunningRms::Linear);
        let d = cell(
            &format!("Wh, {label} cycles, rms"),
            doc.axes.x.weighted_rms_m_s2,
            printed["rms"].as_f64().unwrap(),
            tolerance,
        );
        worst = worst.max(d.abs());
    }
    println!("hand-arm saw-tooth bursts: worst deviation from Table 7 {worst:.2} %");
}
