//! Exposure metrics (GitHub issue 4) against published figures and closed forms.
//!
//! Reference values come from `fixtures/exposure_published.json` (HSE, Directive
//! 2002/44/EC, tool-maker tables quoting HSE's method) or from analytic results
//! written next to each test; none of them was produced by this code.

use std::f64::consts::{PI, SQRT_2, TAU};

use analysis::exposure::{
    self, AssessOptions, ExposureKind, ExposureStatus, RunningRms, Task, WarningCode, assess,
    daily_exposure, daily_exposure_a8, exposure_points, scaled_vdv, time_to_reach_h,
    time_to_reach_vdv_h, vibration_total_value,
};
use analysis::signal::Triaxial;
use analysis::units::{STANDARD_GRAVITY_M_S2, SampleRate};
use analysis::{Error, exposure::ExposureAssessment};
use approx::assert_relative_eq;
use serde_json::Value;

fn fixture() -> Value {
    let text = include_str!("fixtures/exposure_published.json");
    serde_json::from_str(text).expect("fixture is valid JSON")
}

fn fs(hz: f64) -> SampleRate {
    SampleRate::new(hz).expect("valid sample rate")
}

fn sine(amplitude: f64, f_hz: f64, sample_rate_hz: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| amplitude * (TAU * f_hz * i as f64 / sample_rate_hz).sin())
        .collect()
}

fn status_of(v: &Value) -> ExposureStatus {
    serde_json::from_value(v.clone()).expect("status name")
}

// ---------------------------------------------------------------------------
// Daily values against published figures
// ---------------------------------------------------------------------------

#[test]
fn hse_points_and_a8_match_published_examples() {
    for case in fixture()["hse_points"].as_array().expect("array") {
        let a = case["a_m_s2"].as_f64().expect("a");
        let t = case["exposure_h"].as_f64().expect("t");
        let points = exposure_points(ExposureKind::HandArm, a, t).expect("points");
        // Published points are whole numbers from an exact formula: only float rounding.
        assert_relative_eq!(
            points,
            case["points"].as_f64().expect("points"),
            max_relative = 1e-12
        );
        let a8 = daily_exposure_a8(a, t).expect("a8");
        // Printed with one decimal: ±0.05 m/s².
        assert!(
            (a8 - case["a8_m_s2_printed"].as_f64().expect("a8")).abs() <= 0.05 + 1e-12,
            "{case}: A(8) {a8}"
        );
        assert_eq!(
            ExposureStatus::of_a8(ExposureKind::HandArm, a8),
            status_of(&case["status"]),
            "{case}"
        );
    }
}

#[test]
fn times_to_action_and_limit_values_match_published_tables() {
    for case in fixture()["time_to_reach"].as_array().expect("array") {
        let a = case["a_m_s2"].as_f64().expect("a");
        let to_eav_min = time_to_reach_h(a, 2.5).expect("ok").expect("finite") * 60.0;
        let to_elv_min = time_to_reach_h(a, 5.0).expect("ok").expect("finite") * 60.0;
        // Tables print whole minutes (7.5 once): half a minute of rounding.
        if let Some(v) = case["to_action_value_min"].as_f64() {
            assert!(
                (to_eav_min - v).abs() <= 0.5 + 1e-9,
                "{case}: {to_eav_min} min"
            );
        }
        if let Some(v) = case["to_limit_value_min"].as_f64() {
            assert!(
                (to_elv_min - v).abs() <= 0.5 + 1e-9,
                "{case}: {to_elv_min} min"
            );
        }
        if let Some(v) = case["to_limit_value_min_at_least"].as_f64() {
            assert!(to_elv_min > v, "{case}: {to_elv_min} min");
        }
    }
    assert_eq!(
        time_to_reach_h(0.0, 2.5).expect("ok"),
        None,
        "no vibration never reaches a value"
    );
}

#[test]
fn multi_task_day_adds_points_and_squares_of_partials() {
    let day = &fixture()["multi_task_day"];
    let tasks: Vec<Task> = day["tasks"]
        .as_array()
        .expect("tasks")
        .iter()
        .map(|t| Task {
            name: t["name"].as_str().expect("name").into(),
            a_m_s2: t["a_m_s2"].as_f64().expect("a"),
            duration_h: t["duration_h"].as_f64().expect("T"),
        })
        .collect();
    let result = daily_exposure(ExposureKind::HandArm, &tasks).expect("day");
    assert_relative_eq!(
        result.points,
        day["points"].as_f64().expect("points"),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        result.a8_m_s2,
        day["a8_m_s2"].as_f64().expect("a8"),
        max_relative = 1e-12
    );
    assert_eq!(result.status, status_of(&day["status"]));
    assert_relative_eq!(result.exposure_h, 3.125, max_relative = 1e-12);
    for (partial, task) in result
        .partials
        .iter()
        .zip(day["tasks"].as_array().expect("tasks"))
    {
        assert_eq!(partial.name, task["name"].as_str().expect("name"));
        assert_relative_eq!(
            partial.points,
            task["points"].as_f64().expect("points"),
            max_relative = 1e-12
        );
    }
    // The design's reply shape: {a8_m_s2, points, status, partials: [{name, a8_m_s2, points}]}.
    let json = serde_json::to_value(&result).expect("serialise");
    for key in ["a8_m_s2", "points", "status", "partials"] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    let partial_keys: Vec<&str> = json["partials"][0]
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(partial_keys.len(), 3);
    for key in ["name", "a8_m_s2", "points"] {
        assert!(partial_keys.contains(&key), "partial lacks {key}");
    }
}

#[test]
fn multi_task_day_rejects_bad_tasks_naming_them() {
    assert!(matches!(
        daily_exposure(ExposureKind::HandArm, &[]),
        Err(Error::InsufficientData { .. })
    ));
    let bad = [
        Task {
            name: "ok".into(),
            a_m_s2: 3.0,
            duration_h: 1.0,
        },
        Task {
            name: "bad".into(),
            a_m_s2: 3.0,
            duration_h: -1.0,
        },
    ];
    let err = daily_exposure(ExposureKind::HandArm, &bad).expect_err("negative duration");
    assert_eq!(err.field(), "tasks[1].duration_h");
    let too_long = [
        Task {
            name: "a".into(),
            a_m_s2: 1.0,
            duration_h: 20.0,
        },
        Task {
            name: "b".into(),
            a_m_s2: 1.0,
            duration_h: 20.0,
        },
    ];
    assert_eq!(
        daily_exposure(ExposureKind::HandArm, &too_long)
            .expect_err("40 h")
            .field(),
        "tasks"
    );
    let nan = [Task {
        name: "n".into(),
        a_m_s2: f64::NAN,
        duration_h: 1.0,
    }];
    assert_eq!(
        daily_exposure(ExposureKind::HandArm, &nan)
            .expect_err("NaN")
            .field(),
        "tasks[0].a_m_s2"
    );
}

#[test]
fn limit_values_are_the_directives() {
    let lv = &fixture()["limit_values"];
    let ha = &lv["hand_arm_m_s2"];
    let wb = &lv["whole_body_m_s2"];
    assert_relative_eq!(
        ExposureKind::HandArm.action_value_m_s2(),
        ha["action"].as_f64().expect("v")
    );
    assert_relative_eq!(
        ExposureKind::HandArm.limit_value_m_s2(),
        ha["limit"].as_f64().expect("v")
    );
    assert_relative_eq!(
        ExposureKind::WholeBody.action_value_m_s2(),
        wb["action"].as_f64().expect("v")
    );
    assert_relative_eq!(
        ExposureKind::WholeBody.limit_value_m_s2(),
        wb["limit"].as_f64().expect("v")
    );
    let vdv = &lv["whole_body_vdv_m_s1_75"];
    assert_relative_eq!(
        exposure::daily::VDV_ACTION_VALUE_M_S1_75,
        vdv["action"].as_f64().expect("v")
    );
    assert_relative_eq!(
        exposure::daily::VDV_LIMIT_VALUE_M_S1_75,
        vdv["limit"].as_f64().expect("v")
    );
    // Whole-body limit in HSE points: 100 (1.15/0.5)² = 529.
    assert_relative_eq!(
        exposure_points(ExposureKind::WholeBody, 1.15, 8.0).expect("points"),
        529.0,
        max_relative = 1e-12
    );
}

#[test]
fn square_root_time_law_and_reference_duration() {
    // Constant r.m.s. over exactly 8 h: A(8) equals it (ISO 5349-1, domain.md §3).
    assert_relative_eq!(
        daily_exposure_a8(3.7, 8.0).expect("a8"),
        3.7,
        max_relative = 1e-15
    );
    // A quarter of the reference duration halves it: √(2/8) = ½.
    assert_relative_eq!(
        daily_exposure_a8(3.7, 2.0).expect("a8"),
        1.85,
        max_relative = 1e-15
    );
    // Doubling the time doubles the points (HSE).
    let p1 = exposure_points(ExposureKind::HandArm, 6.0, 1.5).expect("p");
    let p2 = exposure_points(ExposureKind::HandArm, 6.0, 3.0).expect("p");
    assert_relative_eq!(p2, 2.0 * p1, max_relative = 1e-14);
    for bad in [0.0, -1.0, 24.5, f64::NAN, f64::INFINITY] {
        assert_eq!(
            daily_exposure_a8(1.0, bad).expect_err("bad T").field(),
            "exposure_h"
        );
    }
    assert_eq!(
        daily_exposure_a8(-1.0, 1.0).expect_err("bad a").field(),
        "a_m_s2"
    );
}

#[test]
fn vibration_total_value_is_root_sum_of_squares() {
    // 3-4-12 → 13 (a Pythagorean quadruple: exact).
    assert_relative_eq!(
        vibration_total_value(3.0, 4.0, 12.0).expect("a_hv"),
        13.0,
        max_relative = 1e-15
    );
    assert_eq!(
        vibration_total_value(1.0, -1.0, 0.0)
            .expect_err("negative")
            .field(),
        "a_hwy_m_s2"
    );
}

#[test]
fn vdv_scaling_and_time_to_reach_are_fourth_power_laws() {
    // VDV·(T/t_m)^¼: 16× the duration doubles the VDV.
    assert_relative_eq!(
        scaled_vdv(5.0, 1800.0, 8.0).expect("vdv"),
        10.0,
        max_relative = 1e-14
    );
    // Reaching 2× the VDV takes 16× the measured time.
    let t = time_to_reach_vdv_h(5.0, 1800.0, 10.0)
        .expect("ok")
        .expect("finite");
    assert_relative_eq!(t, 8.0, max_relative = 1e-14);
    assert_eq!(time_to_reach_vdv_h(0.0, 10.0, 9.1).expect("ok"), None);
    assert_eq!(
        scaled_vdv(1.0, 0.0, 8.0).expect_err("t_m = 0").field(),
        "measured_s"
    );
}

// ---------------------------------------------------------------------------
// Signal metrics against closed forms
// ---------------------------------------------------------------------------

#[test]
fn rms_peak_crest_of_a_sine() {
    // 10 Hz at 1 kHz, 1 s: an integer number of periods, Σ sin² = N/2 exactly.
    let x = sine(3.0, 10.0, 1000.0, 1000);
    assert_relative_eq!(
        exposure::rms(&x).expect("rms"),
        3.0 / SQRT_2,
        max_relative = 1e-12
    );
    assert_relative_eq!(exposure::peak(&x).expect("peak"), 3.0, max_relative = 1e-12);
    assert_relative_eq!(
        exposure::crest_factor(&x).expect("cf"),
        SQRT_2,
        max_relative = 1e-12
    );
    assert!(matches!(
        exposure::rms(&[]),
        Err(Error::InsufficientData { .. })
    ));
    assert_eq!(
        exposure::crest_factor(&[0.0; 8])
            .expect_err("zero rms")
            .field(),
        "samples"
    );
}

#[test]
fn vdv_of_a_sine_is_a_times_three_t_over_eight_to_the_quarter() {
    // ∫ A⁴ sin⁴ dt over whole periods = 3A⁴T/8  →  VDV = A (3T/8)^¼ (ISO 2631-1 6.3.2).
    // Sampled over whole periods Σ sin⁴ = 3N/8 exactly (4f is not a multiple of fs).
    let (a, f, rate, t) = (2.0, 7.0, 1000.0, 10.0);
    let x = sine(a, f, rate, (rate * t) as usize);
    let expected = a * (3.0 * t / 8.0).powf(0.25);
    assert_relative_eq!(
        exposure::vdv(&x, fs(rate)).expect("vdv"),
        expected,
        max_relative = 1e-12
    );
}

#[test]
fn vdv_of_a_half_sine_shock() {
    // a(t) = A sin(π t / D), 0 ≤ t ≤ D: ∫ a⁴ = 3 A⁴ D / 8  →  VDV = A (3D/8)^¼.
    // Embedded in 2 s of silence, which adds nothing to ∫ a⁴.
    let (a, d, rate): (f64, f64, f64) = (50.0, 0.020, 10_000.0);
    let pulse_n = (d * rate) as usize;
    let mut x = vec![0.0; 20_000];
    for (k, v) in x[5_000..5_000 + pulse_n].iter_mut().enumerate() {
        *v = a * (PI * k as f64 / pulse_n as f64).sin();
    }
    let expected = a * (3.0 * d / 8.0).powf(0.25);
    // Σ_{k<N} sin⁴(πk/N) = 3N/8 exactly for N ≥ 3: only float rounding.
    assert_relative_eq!(
        exposure::vdv(&x, fs(rate)).expect("vdv"),
        expected,
        max_relative = 1e-12
    );
    // The crest factor of such a record is far above 9 (peak A over a tiny r.m.s.).
    assert!(exposure::crest_factor(&x).expect("cf") > 9.0);
}

#[test]
fn linear_running_rms_of_a_sine_is_flat() {
    // Every 1 s window holds 25 whole periods: each value is A/√2 (ISO 2631-1 eq. 2).
    let (a, f, rate) = (4.0, 25.0, 1000.0);
    let x = sine(a, f, rate, 30_000);
    let r = exposure::running_rms(&x, fs(rate), 1.0, RunningRms::Linear).expect("running");
    assert_eq!(r.len(), 30_000 - 1000 + 1);
    for v in &r {
        // Sliding sums carry ~w·ε rounding: 1e-9 is ample.
        assert_relative_eq!(*v, a / SQRT_2, max_relative = 1e-9);
    }
    assert_relative_eq!(
        exposure::mtvv(&x, fs(rate), 1.0, RunningRms::Linear).expect("mtvv"),
        a / SQRT_2,
        max_relative = 1e-9
    );
}

#[test]
fn linear_running_rms_matches_a_naive_window_sum() {
    // A fixed-seed chirp-plus-burst signal; naive O(N·W) reference.
    let rate = 200.0;
    let n = 5_000;
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / rate;
            (TAU * (1.0 + 3.0 * t) * t).sin() + if (2000..2100).contains(&i) { 40.0 } else { 0.0 }
        })
        .collect();
    let w = 200;
    let r = exposure::running_rms(&x, fs(rate), 1.0, RunningRms::Linear).expect("running");
    for (i, v) in r.iter().enumerate() {
        let naive = (x[i..i + w].iter().map(|v| v * v).sum::<f64>() / w as f64).sqrt();
        // Sum of 200 squares up to 1600: rounding ~1e-13 relative; after the burst
        // leaves the window the value drops to ~0.7, still far above 1e-9.
        assert_relative_eq!(*v, naive, max_relative = 1e-9, epsilon = 1e-12);
    }
    // MTVV has its own faster path: it must be the maximum of the above, for
    // records ending on and off a window boundary.
    for len in [200, 201, 399, 2150, 5_000] {
        let r =
            exposure::running_rms(&x[..len], fs(rate), 1.0, RunningRms::Linear).expect("running");
        let max = r.iter().fold(0.0_f64, |m, v| m.max(*v));
        let mtvv = exposure::mtvv(&x[..len], fs(rate), 1.0, RunningRms::Linear).expect("mtvv");
        assert_relative_eq!(mtvv, max, max_relative = 1e-9);
    }
}

#[test]
fn linear_running_rms_does_not_drift_after_a_large_shock() {
    // 1e4 m/s² for 10 samples, then a 1e-3 m/s² sine for 100 windows: a sliding
    // add/subtract sum would keep ~1e8·ε ≈ 1e-8 m²/s⁴ of the shock (relative error
    // ~1e-2 on 5e-7 m²/s⁴ window means); the block scheme must stay exact to 1e-6.
    let rate = 1000.0;
    let mut x = sine(1e-3, 10.0, rate, 101_000);
    for v in &mut x[..10] {
        *v = 1e4;
    }
    let r = exposure::running_rms(&x, fs(rate), 1.0, RunningRms::Linear).expect("running");
    for v in &r[1000..] {
        assert_relative_eq!(*v, 1e-3 / SQRT_2, max_relative = 1e-6);
    }
}

#[test]
fn exponential_running_rms_of_a_sine_has_the_first_order_ripple() {
    // x² = A²/2 (1 − cos 2ωt); the exponential averager is a first-order low-pass
    // of time constant τ, gain 1/√(1+(2ωτ)²) at 2ω. Its steady maximum is
    //   MTVV = (A/√2) √(1 + 1/√(1 + (2ωτ)²)).
    let (a, f, rate, tau) = (1.0, 1.0, 1000.0, 1.0);
    let x = sine(a, f, rate, 20_000);
    let two_omega_tau = 2.0 * TAU * f * tau;
    let expected = a / SQRT_2 * (1.0 + 1.0 / (1.0 + two_omega_tau * two_omega_tau).sqrt()).sqrt();
    let got = exposure::mtvv(&x, fs(rate), tau, RunningRms::Exponential).expect("mtvv");
    // Discrete vs continuous averager: gain error O(ω dt) ≈ 1e-2 on a 8 % ripple → ~1e-3.
    assert_relative_eq!(got, expected, max_relative = 1e-3);
    let r = exposure::running_rms(&x, fs(rate), tau, RunningRms::Exponential).expect("running");
    assert_eq!(r.len(), x.len());
    // From rest the averager reads low: never above its steady maximum.
    assert!(r.iter().all(|v| *v <= expected * (1.0 + 1e-3)));
}

#[test]
fn running_rms_rejects_bad_parameters() {
    let x = vec![1.0; 100];
    for tau in [0.0, -1.0, f64::NAN, 1e-6] {
        let err =
            exposure::running_rms(&x, fs(1000.0), tau, RunningRms::Linear).expect_err("bad tau");
        assert_eq!(err.field(), "integration_time_s");
    }
    let short =
        exposure::mtvv(&x, fs(1000.0), 1.0, RunningRms::Linear).expect_err("100 samples < 1 s");
    assert!(matches!(
        short,
        Error::InsufficientData {
            needed: 1000,
            got: 100,
            ..
        }
    ));
}

// ---------------------------------------------------------------------------
// The assessment document
// ---------------------------------------------------------------------------

/// |H(f)| of the analogue weighting cascade of domain.md §2 (ISO 2631-1, ISO 5349-1,
/// ISO 8041), written out here independently of the library's weighting module.
/// Parameters: [f1, f2, f3, f4, Q4, f5, Q5, f6, Q6, K, Q1 = Q2]; ∞ removes a term.
fn analog_magnitude(p: [f64; 11], f_hz: f64) -> f64 {
    type C = (f64, f64);
    let add = |a: C, b: C| (a.0 + b.0, a.1 + b.1);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let scale = |a: C, c: f64| (a.0 * c, a.1 * c);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let [f1, f2, f3, f4, q4, f5, q5, f6, q6, k, q12] = p;
    let w = |f: f64| TAU * f;
    let one = (1.0, 0.0);
    let s = (0.0, w(f_hz));
    // Hh = 1 / (1 + w1/(Q1 s) + (w1/s)²)
    let w1_s = div((w(f1), 0.0), s);
    let mut h = div(one, add(add(one, scale(w1_s, 1.0 / q12)), mul(w1_s, w1_s)));
    // Hl = 1 / (1 + s/(Q2 w2) + (s/w2)²)
    let s_w2 = scale(s, 1.0 / w(f2));
    h = div(h, add(add(one, scale(s_w2, 1.0 / q12)), mul(s_w2, s_w2)));
    // Ht = K (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)²)
    if f4.is_finite() {
        let num = if f3.is_finite() {
            add(one, scale(s, 1.0 / w(f3)))
        } else {
            one
        };
        let s_w4 = scale(s, 1.0 / w(f4));
        h = mul(
            h,
            div(
                scale(num, k),
                add(add(one, scale(s_w4, 1.0 / q4)), mul(s_w4, s_w4)),
            ),
        );
    }
    // Hs = ((s/w5)² + s/(Q5 w5) + 1) / ((s/w6)² + s/(Q6 w6) + 1) · (w5/w6)²
    //    = (s² + w5 s/Q5 + w5²) / (s² + w6 s/Q6 + w6²): gain (w5/w6)² at DC, 1 above
    // the step (ISO 2631-1 Annex A). domain.md §2 prints the (w5/w6)² prefactor
    // next to the unnormalised polynomials, which would halve Wk again.
    if f5.is_finite() {
        let (w5, w6) = (w(f5), w(f6));
        let s2 = mul(s, s);
        let num = add(add(s2, scale(s, w5 / q5)), (w5 * w5, 0.0));
        let den = add(add(s2, scale(s, w6 / q6)), (w6 * w6, 0.0));
        h = mul(h, div(num, den));
    }
    (h.0 * h.0 + h.1 * h.1).sqrt()
}

const Q12: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Wh (ISO 5349-1), domain.md §2 table.
const WH: [f64; 11] = [
    6.309_573_444_801_933,
    1_258.925_411_794_167_2,
    15.915,
    15.915,
    0.64,
    f64::INFINITY,
    1.0,
    f64::INFINITY,
    1.0,
    1.0,
    Q12,
];
/// Wk (ISO 2631-1).
const WK: [f64; 11] = [
    0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0, Q12,
];
/// Wd (ISO 2631-1).
const WD: [f64; 11] = [
    0.4,
    100.0,
    2.0,
    2.0,
    0.63,
    f64::INFINITY,
    1.0,
    f64::INFINITY,
    1.0,
    1.0,
    Q12,
];

/// 20 s at 5 kHz: x 80 Hz × 10 m/s², y 40 Hz × 5, z gravity + 160 Hz × 4.
fn drill_like_record(rate: f64, seconds: f64) -> Triaxial {
    let n = (rate * seconds) as usize;
    let z: Vec<f64> = sine(4.0, 160.0, rate, n)
        .into_iter()
        .map(|v| v + STANDARD_GRAVITY_M_S2)
        .collect();
    Triaxial::new(
        sine(10.0, 80.0, rate, n),
        sine(5.0, 40.0, rate, n),
        z,
        fs(rate),
    )
    .expect("record")
}

fn codes(a: &ExposureAssessment) -> Vec<WarningCode> {
    a.warnings.iter().map(|w| w.code).collect()
}

#[test]
fn hand_arm_assessment_of_sines_follows_the_wh_response() {
    let rate = 5000.0;
    let record = drill_like_record(rate, 20.0);
    let t_h = 2.0;
    let a = assess(
        &record,
        ExposureKind::HandArm,
        t_h,
        &AssessOptions::default(),
    )
    .expect("assessment");

    let expected =
        [(10.0, 80.0), (5.0, 40.0), (4.0, 160.0)].map(|(amp, f)| amp * analog_magnitude(WH, f));
    let axes = [&a.axes.x, &a.axes.y, &a.axes.z];
    for (axis, peak) in axes.iter().zip(expected) {
        // Tolerance 2 %: the digital weighting's own accuracy (≤ 1 % in its band,
        // domain.md §2) plus the switch-on transient of a causal filter over 20 s.
        assert_relative_eq!(axis.weighted_rms_m_s2, peak / SQRT_2, max_relative = 0.02);
        assert_relative_eq!(
            axis.mtvv_m_s2.expect("mtvv"),
            peak / SQRT_2,
            max_relative = 0.03
        );
        assert_relative_eq!(
            axis.vdv_m_s1_75,
            peak * (3.0 * 20.0 / 8.0_f64).powf(0.25),
            max_relative = 0.02
        );
        // A sine's crest factor √2; the transient may add a little.
        // Sines switched on at t = 0 excite Wh's 6–16 Hz region, where its gain is
        // ~5× that at 80 Hz: the switch-on transient may double the peak. The
        // steady-state √2 is checked on faded-in sines below.
        let cf = axis.crest_factor.expect("cf");
        assert!((SQRT_2 * 0.99..2.5).contains(&cf), "crest factor {cf}");
        assert_eq!(axis.weighting.name(), "Wh");
        assert_relative_eq!(axis.k, 1.0);
    }
    // The unweighted r.m.s. keeps gravity: √(g² + 4²/2), whole periods → exact.
    assert_relative_eq!(
        a.axes.z.rms_m_s2,
        (STANDARD_GRAVITY_M_S2.powi(2) + 8.0).sqrt(),
        max_relative = 1e-12
    );
    // The daily block follows exactly from the per-axis values.
    let a_hv = a.a_hv_m_s2.expect("hand-arm has a_hv");
    let rss = axes
        .iter()
        .map(|x| x.weighted_rms_m_s2.powi(2))
        .sum::<f64>()
        .sqrt();
    assert_relative_eq!(a_hv, rss, max_relative = 1e-12);
    assert_relative_eq!(
        a.daily.a8_m_s2,
        a_hv * (t_h / 8.0_f64).sqrt(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.daily.points,
        2.0 * a_hv * a_hv * t_h,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.daily.time_to_action_value_h.expect("t"),
        8.0 * (2.5 / a_hv).powi(2),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.daily.time_to_limit_value_h.expect("t"),
        8.0 * (5.0 / a_hv).powi(2),
        max_relative = 1e-12
    );
    assert_eq!(
        a.daily.status,
        ExposureStatus::of_a8(ExposureKind::HandArm, a.daily.a8_m_s2)
    );
    assert_eq!(a.daily.vdv_m_s1_75, None, "no daily VDV for hand-arm");
    assert_eq!(a.samples, 100_000);
    assert_relative_eq!(a.duration_s, 20.0, max_relative = 1e-12);
    let c = codes(&a);
    assert!(c.contains(&WarningCode::ShortRecord), "{c:?}");
    assert!(
        !c.contains(&WarningCode::SampleRateIndicative),
        "5 kHz is the usual rate: {c:?}"
    );
    assert!(!c.contains(&WarningCode::Clipping), "{c:?}");
}

#[test]
fn crest_factor_of_a_faded_in_sine_is_root_two() {
    // A 2 s raised-cosine fade-in keeps the switch-on transient below the steady
    // amplitude; 30 s at 5 kHz, 63 Hz × 8 m/s² on x.
    let rate = 5000.0;
    let n = (30.0 * rate) as usize;
    let ramp = (2.0 * rate) as usize;
    let x: Vec<f64> = sine(8.0, 63.0, rate, n)
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            if i < ramp {
                v * 0.5 * (1.0 - (PI * i as f64 / ramp as f64).cos())
            } else {
                v
            }
        })
        .collect();
    let record = Triaxial::new(x, vec![0.0; n], vec![0.0; n], fs(rate)).expect("r");
    let a = assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    // Over the 2 s ramp the mean of (½(1 − cos))² is 3/8, so the mean square is
    // (28 + 2·3/8)/30 of the steady one and CF = √2 / √(28.75/30). 1 %: the peak is
    // sampled (63 Hz at 5 kHz: cos(π·63/5000) ≈ 0.9992) and the ramp's residual
    // transient.
    let expected: f64 = SQRT_2 / (28.75_f64 / 30.0).sqrt();
    assert_relative_eq!(
        a.axes.x.crest_factor.expect("cf"),
        expected,
        max_relative = 0.01
    );
}

#[test]
fn gravity_on_an_axis_does_not_add_a_weighted_transient() {
    // The same z vibration with and without a static 1 g: all weighting blocks DC,
    // so every weighted figure must agree (the axis mean is removed before weighting).
    let rate = 1000.0;
    let n = 20_000;
    let z = sine(0.5, 8.0, rate, n);
    let z_g: Vec<f64> = z.iter().map(|v| v + STANDARD_GRAVITY_M_S2).collect();
    let zeros = vec![0.0; n];
    for kind in [ExposureKind::HandArm, ExposureKind::WholeBody] {
        let opts = AssessOptions::default();
        let without = assess(
            &Triaxial::new(zeros.clone(), zeros.clone(), z.clone(), fs(rate)).expect("r"),
            kind,
            1.0,
            &opts,
        )
        .expect("assessment");
        let with = assess(
            &Triaxial::new(zeros.clone(), zeros.clone(), z_g.clone(), fs(rate)).expect("r"),
            kind,
            1.0,
            &opts,
        )
        .expect("assessment");
        let (a, b) = (&without.axes.z, &with.axes.z);
        // The mean of z itself is ~0 over whole periods; what is left differs by
        // the tap-sum truncation (Σh ≈ 1e-9) times g: 1e-6 relative is ample.
        assert_relative_eq!(
            a.weighted_rms_m_s2,
            b.weighted_rms_m_s2,
            max_relative = 1e-6
        );
        assert_relative_eq!(
            a.weighted_peak_m_s2,
            b.weighted_peak_m_s2,
            max_relative = 1e-6
        );
        assert_relative_eq!(a.vdv_m_s1_75, b.vdv_m_s1_75, max_relative = 1e-6);
        assert_relative_eq!(
            a.mtvv_m_s2.expect("m"),
            b.mtvv_m_s2.expect("m"),
            max_relative = 1e-6
        );
        assert!(b.rms_m_s2 > 9.0, "the unweighted r.m.s. keeps gravity");
    }
}

#[test]
fn exposure_document_has_the_design_names() {
    let record = drill_like_record(5000.0, 2.0);
    let a = assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    let json = serde_json::to_value(&a).expect("serialise");
    let keys = |v: &Value| -> Vec<String> {
        let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
        k.sort();
        k
    };
    let sorted = |names: &[&str]| -> Vec<String> {
        let mut k: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        k.sort();
        k
    };
    assert_eq!(
        keys(&json),
        sorted(&[
            "kind",
            "sample_rate_hz",
            "duration_s",
            "samples",
            "axes",
            "a_hv_m_s2",
            "daily",
            "warnings",
            "method",
            "segments"
        ])
    );
    assert_eq!(json["kind"], "hand-arm");
    for segment in json["segments"].as_array().expect("segments") {
        for name in ["start_s", "duration_s", "samples", "sample_rate_hz"] {
            assert!(
                segment.get(name).is_some(),
                "segment lacks {name}: {segment}"
            );
        }
    }
    assert_eq!(keys(&json["axes"]), sorted(&["x", "y", "z"]));
    for axis in ["x", "y", "z"] {
        let needed = [
            "weighting",
            "k",
            "rms_m_s2",
            "weighted_rms_m_s2",
            "weighted_peak_m_s2",
            "crest_factor",
            "vdv_m_s1_75",
            "mtvv_m_s2",
        ];
        assert_eq!(keys(&json["axes"][axis]), sorted(&needed));
        assert_eq!(json["axes"][axis]["weighting"], "Wh");
    }
    assert_eq!(
        keys(&json["daily"]),
        sorted(&[
            "exposure_h",
            "a8_m_s2",
            "points",
            "vdv_m_s1_75",
            "status",
            "time_to_action_value_h",
            "time_to_limit_value_h"
        ])
    );
    let status = json["daily"]["status"].as_str().expect("status");
    assert!(
        [
            "below_action_value",
            "above_action_value",
            "above_limit_value"
        ]
        .contains(&status)
    );
    for key in ["weighting_filter", "running_rms", "software_version"] {
        assert!(json["method"].get(key).is_some(), "method lacks {key}");
    }
    assert_eq!(json["method"]["running_rms"], "linear");
    assert_eq!(
        json["method"]["software_version"],
        env!("CARGO_PKG_VERSION")
    );
    let warning = &json["warnings"][0];
    assert_eq!(keys(warning), sorted(&["code", "message"]));
    // Round trip: the document reads back as the same value.
    let back: ExposureAssessment = serde_json::from_value(json).expect("deserialise");
    assert_eq!(back, a);
}

#[test]
fn adxl345_rate_makes_hand_arm_indicative() {
    let record = drill_like_record(3200.0, 2.0);
    let a = assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    let w = a
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::SampleRateIndicative)
        .expect("indicative warning");
    assert!(
        w.message.contains("indicative") && w.message.contains("3200"),
        "{}",
        w.message
    );
    // fs/2 = 1600 Hz is above the 1259 Hz band edge: the band itself is covered.
    assert!(!codes(&a).contains(&WarningCode::SampleRateBelowBand));
}

#[test]
fn low_rate_truncates_the_hand_arm_band() {
    // 400 Hz (an ADXL345 default rate): fs/2 = 200 Hz < 1259 Hz.
    let record = drill_like_record(400.0, 2.0);
    match assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    ) {
        Ok(a) => {
            let c = codes(&a);
            assert!(c.contains(&WarningCode::SampleRateBelowBand), "{c:?}");
            assert!(c.contains(&WarningCode::SampleRateIndicative), "{c:?}");
        }
        // A weighting that refuses this rate must say which parameter.
        Err(e) => assert_eq!(e.field(), "sample_rate_hz"),
    }
}

#[test]
fn clipping_at_the_sensor_range_is_reported_per_axis() {
    let rate = 5000.0;
    let n = 10_000;
    let range = 16.0 * STANDARD_GRAVITY_M_S2;
    let x: Vec<f64> = sine(200.0, 80.0, rate, n)
        .into_iter()
        .map(|v| v.clamp(-range, range))
        .collect();
    let record = Triaxial::new(
        x,
        sine(1.0, 40.0, rate, n),
        vec![STANDARD_GRAVITY_M_S2; n],
        fs(rate),
    )
    .expect("r");
    let options = AssessOptions {
        range_m_s2: Some(range),
        ..AssessOptions::default()
    };
    let a = assess(&record, ExposureKind::HandArm, 1.0, &options).expect("assessment");
    let clipping: Vec<_> = a
        .warnings
        .iter()
        .filter(|w| w.code == WarningCode::Clipping)
        .collect();
    assert_eq!(clipping.len(), 1, "only x is clipped: {clipping:?}");
    assert!(
        clipping[0].message.contains(" x "),
        "{}",
        clipping[0].message
    );
    // Without a declared range nothing is checked.
    let a = assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    assert!(!codes(&a).contains(&WarningCode::Clipping));
    let bad = AssessOptions {
        range_m_s2: Some(-1.0),
        ..AssessOptions::default()
    };
    assert_eq!(
        assess(&record, ExposureKind::HandArm, 1.0, &bad)
            .expect_err("bad range")
            .field(),
        "range_m_s2"
    );
}

#[test]
fn whole_body_uses_k_factors_and_the_highest_axis() {
    // Seated: x 1 Hz × 0.5, y 2 Hz × 0.3, z 5 Hz × 1.0, 120 s at 500 Hz.
    let rate = 500.0;
    let n = (rate * 120.0) as usize;
    let record = Triaxial::new(
        sine(0.5, 1.0, rate, n),
        sine(0.3, 2.0, rate, n),
        sine(1.0, 5.0, rate, n),
        fs(rate),
    )
    .expect("r");
    let t_h = 4.0;
    let a = assess(
        &record,
        ExposureKind::WholeBody,
        t_h,
        &AssessOptions::default(),
    )
    .expect("assessment");
    assert_eq!(a.a_hv_m_s2, None);
    assert_eq!(a.axes.x.weighting.name(), "Wd");
    assert_eq!(a.axes.z.weighting.name(), "Wk");
    assert_relative_eq!(a.axes.x.k, 1.4);
    assert_relative_eq!(a.axes.z.k, 1.0);
    // Wd at 1 Hz, Wk at 5 Hz, analytic; 2 % for filter accuracy and the 0.4 Hz
    // high-pass switch-on transient over 120 s.
    assert_relative_eq!(
        a.axes.x.weighted_rms_m_s2,
        0.5 * analog_magnitude(WD, 1.0) / SQRT_2,
        max_relative = 0.02
    );
    assert_relative_eq!(
        a.axes.z.weighted_rms_m_s2,
        analog_magnitude(WK, 5.0) / SQRT_2,
        max_relative = 0.02
    );
    let axes = [&a.axes.x, &a.axes.y, &a.axes.z];
    let highest = axes
        .iter()
        .map(|x| x.k * x.weighted_rms_m_s2)
        .fold(0.0, f64::max);
    assert_relative_eq!(
        a.daily.a8_m_s2,
        highest * (t_h / 8.0_f64).sqrt(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        a.daily.points,
        100.0 * (a.daily.a8_m_s2 / 0.5).powi(2),
        max_relative = 1e-12
    );
    let vdv_max = axes.iter().map(|x| x.k * x.vdv_m_s1_75).fold(0.0, f64::max);
    assert_relative_eq!(
        a.daily.vdv_m_s1_75.expect("whole-body VDV"),
        vdv_max * (t_h * 3600.0 / 120.0_f64).powf(0.25),
        max_relative = 1e-12
    );
    assert_eq!(
        a.daily.status,
        ExposureStatus::of_a8(ExposureKind::WholeBody, a.daily.a8_m_s2)
    );
    let json = serde_json::to_value(&a).expect("serialise");
    assert_eq!(json["kind"], "whole-body");
    assert!(json.get("a_hv_m_s2").is_none(), "a_hv is hand-arm only");
    let c = codes(&a);
    assert!(!c.contains(&WarningCode::ShortRecord), "{c:?}");
    assert!(!c.contains(&WarningCode::CrestFactorHigh), "{c:?}");
}

#[test]
fn whole_body_shocks_trigger_the_iso_2631_ratio_checks() {
    // Low background on z plus three 20 m/s² half-sine shocks of 50 ms (5 Hz-ish):
    // crest factor, MTVV/a_w and VDV/(a_w T^¼) all well above their limits.
    let rate = 500.0;
    let n = (rate * 120.0) as usize;
    let mut z = sine(0.05, 5.0, rate, n);
    let pulse_n = (0.05 * rate) as usize;
    for start in [20_000, 35_000, 50_000] {
        for k in 0..pulse_n {
            z[start + k] += 20.0 * (PI * k as f64 / pulse_n as f64).sin();
        }
    }
    let record = Triaxial::new(vec![0.0; n], vec![0.0; n], z, fs(rate)).expect("r");
    let a = assess(
        &record,
        ExposureKind::WholeBody,
        8.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    let c = codes(&a);
    for code in [
        WarningCode::CrestFactorHigh,
        WarningCode::MtvvRatioHigh,
        WarningCode::VdvRatioHigh,
    ] {
        assert!(c.contains(&code), "missing {code:?} in {c:?}");
    }
    // Silent x and y: no crest factor, and no ratio warning from them.
    assert_eq!(a.axes.x.crest_factor, None);
    assert_eq!(
        a.warnings
            .iter()
            .filter(|w| w.code == WarningCode::CrestFactorHigh)
            .count(),
        1
    );
}

#[test]
fn exponential_option_is_reported_and_used() {
    let record = drill_like_record(5000.0, 5.0);
    let options = AssessOptions {
        running_rms: RunningRms::Exponential,
        ..AssessOptions::default()
    };
    let a = assess(&record, ExposureKind::HandArm, 1.0, &options).expect("assessment");
    assert_eq!(a.method.running_rms, RunningRms::Exponential);
    // A steady 80 Hz sine: the exponential running r.m.s. ripples by
    // 1/√(1+(2ωτ)²) ≈ 0.1 % around a_w, so MTVV ≈ a_w (0.5 % tolerance).
    assert_relative_eq!(
        a.axes.x.mtvv_m_s2.expect("mtvv"),
        a.axes.x.weighted_rms_m_s2,
        max_relative = 0.005
    );
}

#[test]
fn short_records_have_no_linear_mtvv_and_say_so() {
    let record = drill_like_record(5000.0, 0.5);
    let a = assess(
        &record,
        ExposureKind::HandArm,
        1.0,
        &AssessOptions::default(),
    )
    .expect("assessment");
    assert_eq!(a.axes.x.mtvv_m_s2, None);
    assert!(codes(&a).contains(&WarningCode::RecordShorterThanIntegrationTime));
}

#[test]
fn assess_rejects_bad_input_naming_the_field() {
    let record = drill_like_record(5000.0, 1.0);
    let opts = AssessOptions::default();
    for bad in [0.0, -2.0, 25.0, f64::NAN] {
        assert_eq!(
            assess(&record, ExposureKind::HandArm, bad, &opts)
                .expect_err("bad T")
                .field(),
            "exposure_hours"
        );
    }
    let tau = AssessOptions {
        integration_time_s: 0.0,
        ..AssessOptions::default()
    };
    assert_eq!(
        assess(&record, ExposureKind::HandArm, 1.0, &tau)
            .expect_err("tau")
            .field(),
        "integration_time_s"
    );
    let empty = Triaxial {
        x: vec![],
        y: vec![],
        z: vec![],
        sample_rate: fs(1000.0),
    };
    assert!(matches!(
        assess(&empty, ExposureKind::HandArm, 1.0, &opts),
        Err(Error::InsufficientData { .. })
    ));
    let ragged = Triaxial {
        x: vec![0.0; 10],
        y: vec![0.0; 9],
        z: vec![0.0; 10],
        sample_rate: fs(1000.0),
    };
    assert_eq!(
        assess(&ragged, ExposureKind::HandArm, 1.0, &opts)
            .expect_err("ragged")
            .field(),
        "y"
    );
    let mut x = vec![0.0; 1000];
    x[123] = f64::NAN;
    let nan = Triaxial {
        x,
        y: vec![0.0; 1000],
        z: vec![0.0; 1000],
        sample_rate: fs(1000.0),
    };
    assert_eq!(
        assess(&nan, ExposureKind::HandArm, 1.0, &opts).expect_err("NaN"),
        Error::NonFinite {
            parameter: "x".into(),
            index: 123
        }
    );
}
