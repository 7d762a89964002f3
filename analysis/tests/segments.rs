//! Exposure over segmented records and the start-up convention, against analytic
//! values: steady sines per weighting at three sample rates (MTVV of a linear
//! 1 s window, a_w·√(1 + |sin ωτ|/(ωτ)); steady-state VDV, a_w·(1.5 T)^¼), a
//! record split by pauses against the same signal whole, and the transient rule
//! (silent on steady records, loud when the start differs).
//!
//! Tolerances: 1 % for MTVV and a_w (the digital weighting is within 3e-5 of
//! |W| in band, the switch-on transient and the window's discretisation are
//! below 0.5 % on these records); 2 % for VDV (the fourth power doubles the
//! transient's share).

use std::f64::consts::{SQRT_2, TAU};

use analysis::exposure::{AssessOptions, ExposureKind, RunningRms, WarningCode, assess_segments};
use analysis::timebase::{SegmentCause, plan_segments};
use analysis::units::Hertz;
use analysis::weighting::Weighting;

fn rel(got: f64, want: f64) -> f64 {
    (got / want - 1.0).abs()
}

/// A three-axis record of sines at `f` (x, y, z all equal) with `rms`, from
/// `pieces` of (start s, length s) at `fs`: times and values.
fn record(pieces: &[(f64, f64)], fs: f64, f: f64, rms: f64) -> (Vec<f64>, Vec<f64>) {
    let mut t = Vec::new();
    let mut v = Vec::new();
    for &(start, length) in pieces {
        let n = (length * fs).round() as usize;
        for i in 0..n {
            let ti = start + i as f64 / fs;
            t.push(ti);
            v.push(rms * SQRT_2 * (TAU * f * ti).sin());
        }
    }
    (t, v)
}

fn kind_of(w: Weighting) -> (ExposureKind, &'static str) {
    match w {
        Weighting::Wh => (ExposureKind::HandArm, "x"),
        Weighting::Wd => (ExposureKind::WholeBody, "x"),
        _ => (ExposureKind::WholeBody, "z"),
    }
}

#[test]
fn steady_sines_give_the_analytic_mtvv_vdv_and_a_w() {
    // (weighting, frequencies in band and far out of it)
    let cases = [
        (Weighting::Wh, [16.0, 125.0, 900.0]),
        (Weighting::Wd, [1.0, 4.0, 80.0]),
        (Weighting::Wk, [2.0, 8.0, 63.0]),
    ];
    for (weighting, frequencies) in cases {
        let (kind, axis) = kind_of(weighting);
        for fs in [1000.0, 3200.0, 5000.0] {
            for f in frequencies {
                if f > 0.8 * fs / 2.0 {
                    continue;
                }
                let settle = if weighting == Weighting::Wh {
                    2.0
                } else {
                    15.0
                };
                let length = if weighting == Weighting::Wh {
                    30.0
                } else {
                    100.0
                };
                let (t, v) = record(&[(0.0, length)], fs, f, 1.0);
                let plan = plan_segments(&t).unwrap();
                let options = AssessOptions {
                    exclude_start_s: settle,
                    ..Default::default()
                };
                let doc = assess_segments(&plan, [&v, &v, &v], kind, 8.0, &options).unwrap();
                let a = match axis {
                    "x" => &doc.axes.x,
                    _ => &doc.axes.z,
                };
                let a_w = weighting.magnitude(Hertz::new(f).unwrap());
                let what = format!("{weighting} {f} Hz at {fs} Hz");
                assert!(
                    rel(a.weighted_rms_m_s2, a_w) < 0.01,
                    "{what}: a_w {} vs {a_w}",
                    a.weighted_rms_m_s2
                );
                let wt = TAU * f * 1.0;
                let mtvv = a_w * (1.0 + (wt.sin().abs()) / wt).sqrt();
                let got = a.mtvv_m_s2.unwrap();
                assert!(rel(got, mtvv) < 0.01, "{what}: MTVV {got} vs {mtvv}");
                let vdv = a_w * (1.5 * doc.duration_s).powf(0.25);
                assert!(
                    rel(a.vdv_m_s1_75, vdv) < 0.02,
                    "{what}: VDV {} vs {vdv}",
                    a.vdv_m_s1_75
                );
            }
        }
    }
}

#[test]
fn the_exponential_running_rms_of_a_steady_sine_is_its_a_w() {
    // τ = 1 s exponential averaging of a steady sine settles to a_w (with a ripple
    // of relative amplitude 1/√(1 + (2ωτ)²), negligible at 16 Hz).
    let (t, v) = record(&[(0.0, 30.0)], 1000.0, 16.0, 2.0);
    let plan = plan_segments(&t).unwrap();
    let options = AssessOptions {
        running_rms: RunningRms::Exponential,
        ..Default::default()
    };
    let doc = assess_segments(&plan, [&v, &v, &v], ExposureKind::HandArm, 8.0, &options).unwrap();
    let a_w = 2.0 * Weighting::Wh.magnitude(Hertz::new(16.0).unwrap());
    let got = doc.axes.x.mtvv_m_s2.unwrap();
    assert!(rel(got, a_w) < 0.01, "{got} vs {a_w}");
}

#[test]
fn a_record_with_pauses_counts_only_its_signal() {
    // 20 s, 5 s stall, 20 s, 2 s stall, 20 s of a steady 63 Hz sine at 1 kHz.
    let (t, v) = record(
        &[(0.0, 20.0), (25.0, 20.0), (47.0, 20.0)],
        1000.0,
        63.0,
        3.0,
    );
    let plan = plan_segments(&t).unwrap();
    assert_eq!(plan.segments.len(), 3);
    assert!(
        plan.segments[1..]
            .iter()
            .all(|s| s.cause == SegmentCause::Pause)
    );
    let doc = assess_segments(
        &plan,
        [&v, &v, &v],
        ExposureKind::HandArm,
        8.0,
        &AssessOptions::default(),
    )
    .unwrap();
    assert!(rel(doc.duration_s, 60.0) < 1e-9, "{}", doc.duration_s);
    assert_eq!(doc.samples, 60_000);
    assert!(rel(doc.sample_rate_hz, 1000.0) < 1e-9);
    let a_w = 3.0 * Weighting::Wh.magnitude(Hertz::new(63.0).unwrap());
    assert!(rel(doc.axes.y.weighted_rms_m_s2, a_w) < 0.005);
    // No step at a join: the peak is the largest of the three pieces analysed alone
    // (each a meter switched on at its start), nothing larger from a join.
    let alone = plan
        .segments
        .iter()
        .map(|s| {
            let (t, v) = (
                &t[s.start_index..s.end_index],
                &v[s.start_index..s.end_index],
            );
            let p = plan_segments(t).unwrap();
            let d = assess_segments(
                &p,
                [v; 3],
                ExposureKind::HandArm,
                8.0,
                &AssessOptions::default(),
            );
            d.unwrap().axes.y.weighted_peak_m_s2
        })
        .fold(0.0, f64::max);
    assert!(rel(doc.axes.y.weighted_peak_m_s2, alone) < 1e-12);
    assert!(
        doc.warnings
            .iter()
            .any(|w| w.code == WarningCode::Segmented)
    );
    // Joined as if continuous (the old behaviour) the rate would be 60 000 / 67 s.
    let joined =
        plan_segments(&(0..t.len()).map(|i| i as f64 / 1000.0).collect::<Vec<_>>()).unwrap();
    assert_eq!(joined.segments.len(), 1);
}

#[test]
fn segments_add_up_as_energies_fourth_powers_and_maxima() {
    // Two segments of different amplitudes: a_w² is the time-weighted mean of the
    // two a_w², VDV⁴ the sum of the two VDV⁴, MTVV the larger one.
    let fs = 1000.0;
    let (mut t, mut v) = record(&[(0.0, 30.0)], fs, 31.5, 1.0);
    let (t2, v2) = record(&[(40.0, 10.0)], fs, 31.5, 3.0);
    t.extend(&t2);
    v.extend(&v2);
    let whole = plan_segments(&t).unwrap();
    let options = AssessOptions::default();
    let both = assess_segments(&whole, [&v, &v, &v], ExposureKind::HandArm, 8.0, &options).unwrap();
    let first = {
        let p = plan_segments(&t[..30_000]).unwrap();
        assess_segments(&p, [&v[..30_000]; 3], ExposureKind::HandArm, 8.0, &options).unwrap()
    };
    let second = {
        let p = plan_segments(&t2).unwrap();
        assess_segments(&p, [&v2[..]; 3], ExposureKind::HandArm, 8.0, &options).unwrap()
    };
    let (a1, a2) = (
        first.axes.x.weighted_rms_m_s2,
        second.axes.x.weighted_rms_m_s2,
    );
    let combined = ((a1 * a1 * 30.0 + a2 * a2 * 10.0) / 40.0).sqrt();
    assert!(
        rel(both.axes.x.weighted_rms_m_s2, combined) < 1e-12,
        "{} vs {combined} ({a1}, {a2})",
        both.axes.x.weighted_rms_m_s2
    );
    let vdv = (first.axes.x.vdv_m_s1_75.powi(4) + second.axes.x.vdv_m_s1_75.powi(4)).powf(0.25);
    assert!(rel(both.axes.x.vdv_m_s1_75, vdv) < 1e-12);
    let mtvv = (
        both.axes.x.mtvv_m_s2.unwrap(),
        second.axes.x.mtvv_m_s2.unwrap(),
    );
    assert!(rel(mtvv.0, mtvv.1) < 1e-12, "{mtvv:?}");
    let peak = (
        both.axes.x.weighted_peak_m_s2,
        second.axes.x.weighted_peak_m_s2,
    );
    assert!(rel(peak.0, peak.1) < 1e-12, "{peak:?}");
}

#[test]
fn the_transient_rule_is_silent_on_a_steady_short_record_and_loud_on_a_changing_start() {
    // A 10 s thesis test, whole-body (Wk settles in ≈ 11 s): steady 8 Hz.
    let (t, v) = record(&[(0.0, 10.0)], 1000.0, 8.0, 1.0);
    let plan = plan_segments(&t).unwrap();
    let options = AssessOptions::default();
    let doc = assess_segments(&plan, [&v, &v, &v], ExposureKind::WholeBody, 8.0, &options).unwrap();
    assert!(
        !doc.warnings
            .iter()
            .any(|w| w.code == WarningCode::FilterTransient),
        "{:?}",
        doc.warnings
    );
    // A 1 Hz tone (the Wk high-pass rings for seconds) whose start carries most of it.
    let (t, mut v) = record(&[(0.0, 10.0)], 1000.0, 1.0, 1.0);
    for (i, x) in v.iter_mut().enumerate() {
        if i > 2000 {
            *x *= 0.1;
        }
    }
    let plan = plan_segments(&t).unwrap();
    let doc = assess_segments(&plan, [&v, &v, &v], ExposureKind::WholeBody, 8.0, &options).unwrap();
    assert!(
        doc.warnings
            .iter()
            .any(|w| w.code == WarningCode::FilterTransient),
        "{:?}",
        doc.warnings
    );
}
