//! Modal analysis against closed forms, the thesis's published numbers and
//! property tests. Every reference value is a closed form written here or a
//! number from the thesis committed under `tests/fixtures/`.

use analysis::Error;
use analysis::modal::fit::{
    FitInput, FitParameter, FitRequest, MeasuredFrf, MeasuredValues, Termination, fit_template,
};
use analysis::modal::frf::{
    BaseCoupling, FrequencyGrid, FrfInput, FrfKind, GridSpacing, frf, harmonic_response,
};
use analysis::modal::response::{TimeExcitation, time_response};
use analysis::modal::solver::{ModalWarningCode, damping_matrix, solve};
use analysis::modal::templates::{
    ChainParameters, DoublePendulumParameters, Drawing, ElbowParameters, KneeParameters,
    Orientation, ParameterValue, SdofParameters, TemplateSpec, cylinder_inertia_about_end,
    template_schemas,
};
use analysis::modal::{Damping, LinearModel, ModelSpec};
use analysis::units::SampleRate;
use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn fixture(name: &str) -> serde_json::Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rows(v: &serde_json::Value) -> Vec<Vec<f64>> {
    serde_json::from_value(v.clone()).unwrap()
}

fn m2(a: [[f64; 2]; 2]) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[a[0][0], a[0][1], a[1][0], a[1][1]])
}

/// SplitMix64: a fixed-seed generator for synthetic noise (no external RNG).
struct SplitMix(u64);
impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Approximately standard normal (sum of 12 uniforms − 6).
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.next_f64()).sum::<f64>() - 6.0
    }
}

// ---------------------------------------------------------------- eigen-solve

#[test]
fn two_equal_masses_and_springs_match_closed_form() {
    // Fixed-free chain m–k–m–k: ω² = (3 ∓ √5)/2 · k/m (e.g. Thomson, Theory of Vibration, §5.1).
    let (m, k) = (2.0, 800.0);
    let built = ChainParameters::uniform(2, m, k).build().unwrap();
    let s = solve(&built.model).unwrap();
    let expected = [
        (3.0 - 5f64.sqrt()) / 2.0 * k / m,
        (3.0 + 5f64.sqrt()) / 2.0 * k / m,
    ];
    for (mode, w2) in s.modes.iter().zip(expected) {
        // 1e-12: two rounding-limited 2×2 reductions, far above ε·cond.
        assert_relative_eq!(mode.omega_rad_s, w2.sqrt(), max_relative = 1e-12);
        assert_relative_eq!(
            mode.frequency_hz,
            w2.sqrt() / std::f64::consts::TAU,
            max_relative = 1e-12
        );
        assert_eq!(mode.damping_ratio, 0.0);
    }
    // Mode 1 in phase with ratio x₂/x₁ = (1+√5)/2 (golden ratio), mode 2 out of phase.
    let golden = (1.0 + 5f64.sqrt()) / 2.0;
    assert_relative_eq!(
        s.modes[0].shape[1] / s.modes[0].shape[0],
        golden,
        max_relative = 1e-10
    );
    assert_relative_eq!(
        s.modes[1].shape[1] / s.modes[1].shape[0],
        1.0 - golden,
        max_relative = 1e-10
    );
    // Mass-normalised: m (x₁² + x₂²) = 1.
    for mode in &s.modes {
        assert_relative_eq!(
            m * (mode.shape[0].powi(2) + mode.shape[1].powi(2)),
            1.0,
            max_relative = 1e-12
        );
    }
}

#[test]
fn fifty_mass_chain_matches_closed_form() {
    // Fixed-free uniform chain: ωᵣ = 2√(k/m) sin((2r − 1)π / (2(2n + 1))), r = 1 … n.
    let (n, m, k) = (50, 0.5, 2000.0);
    let s = solve(&ChainParameters::uniform(n, m, k).build().unwrap().model).unwrap();
    for (r, mode) in s.modes.iter().enumerate() {
        let arg = (2 * r + 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64);
        let expected = 2.0 * (k / m).sqrt() * arg.sin();
        // 1e-9: condition ~ (ω_max/ω_min)² ≈ 4·10³ times ε, with margin.
        assert_relative_eq!(mode.omega_rad_s, expected, max_relative = 1e-9);
    }
}

#[test]
fn knee_pulsations_of_subject_a_reproduce_the_thesis() {
    let f = fixture("modal_knee_subject_a.json");
    let model =
        LinearModel::from_rows(&rows(&f["mass"]), &rows(&f["stiffness"]), Damping::None).unwrap();
    // The characteristic polynomial det(K − p²M) has exactly the thesis's coefficients.
    let (mm, kk) = (model.mass(), model.stiffness());
    for p2 in [0.0, 10.0, 60.0, 100.0] {
        let det = (kk - mm * p2).determinant();
        let thesis = (244.127 - 3.638 * p2) * (55.431 - 0.863 * p2) - (66.302 - 1.271 * p2).powi(2);
        assert_relative_eq!(det, thesis, max_relative = 1e-12, epsilon = 1e-9);
    }
    let s = solve(&model).unwrap();
    let expected: Vec<f64> = serde_json::from_value(f["omega_rad_s"].clone()).unwrap();
    let tol: Vec<f64> =
        serde_json::from_value(f["omega_absolute_tolerance_rad_s"].clone()).unwrap();
    for ((mode, p), t) in s.modes.iter().zip(&expected).zip(&tol) {
        assert!(
            (mode.omega_rad_s - p).abs() <= *t,
            "ω = {} vs thesis {p} (± {t})",
            mode.omega_rad_s
        );
    }
}

#[test]
fn thesis_printed_double_pendulum_mass_matrix_is_rejected() {
    let f = fixture("modal_double_pendulum_eq_4_18.json");
    let printed = rows(&f["printed_mass"]);
    let k = vec![vec![20.0, 5.0], vec![5.0, 10.0]];
    let err = LinearModel::from_rows(&printed, &k, Damping::None).unwrap_err();
    match &err {
        Error::NotPositiveDefinite { matrix, reason } => {
            assert_eq!(matrix, "mass");
            assert!(reason.contains("determinant"), "{reason}");
            // The reported determinant is the printed one, −5/9.
            let det = f["printed_determinant"].as_f64().unwrap();
            assert!(reason.contains(&format!("{det:.6e}")), "{reason}");
        }
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    assert_eq!(err.field(), "mass");
    assert!(err.to_string().starts_with("mass: not positive definite"));

    // The corrected matrix of the template is positive definite with det 7/36 m²l⁴.
    let built = DoublePendulumParameters {
        mass_kg: 1.0,
        length_m: 1.0,
        ..Default::default()
    }
    .build()
    .unwrap();
    let corrected = rows(&f["corrected_mass"]);
    for (i, row) in corrected.iter().enumerate() {
        for (j, expected) in row.iter().enumerate() {
            assert_relative_eq!(built.model.mass()[(i, j)], *expected, max_relative = 1e-15);
        }
    }
    assert_relative_eq!(
        built.model.mass().determinant(),
        f["corrected_determinant"].as_f64().unwrap(),
        max_relative = 1e-12
    );
}

#[test]
fn corrected_double_pendulum_has_distinct_modes_solving_its_determinant() {
    let p = DoublePendulumParameters {
        mass_kg: 2.0,
        length_m: 0.4,
        spring_n_m: 150.0,
        ..Default::default()
    };
    let model = p.build().unwrap().model;
    let s = solve(&model).unwrap();
    assert!(
        s.modes[1].omega_rad_s > 1.5 * s.modes[0].omega_rad_s,
        "modes should be well separated"
    );
    for mode in &s.modes {
        let w2 = mode.omega_rad_s.powi(2);
        let det = (model.stiffness() - model.mass() * w2).determinant();
        let scale = model.stiffness().determinant().abs();
        assert!(det.abs() <= 1e-10 * scale, "det(K − ω²M) = {det}");
    }
    // The mode ratios differ between modes (the thesis's Table 3 had −1.33 for both).
    let ratio = |i: usize| s.modes[i].shape[1] / s.modes[i].shape[0];
    assert!((ratio(0) - ratio(1)).abs() > 1.0);
}

#[test]
fn inverted_pendulum_with_weak_springs_is_unstable() {
    // K₁₁ = ½(−3mgl + kl²) < 0 when k < 3mg/l: m = 1, l = 0.5, g = 9.80665 → k < 58.8 N/m.
    let weak = DoublePendulumParameters {
        mass_kg: 1.0,
        length_m: 0.5,
        spring_n_m: 20.0,
        orientation: Orientation::Inverted,
        ..Default::default()
    };
    let model = weak.build().unwrap().model; // a valid description …
    match solve(&model) {
        Err(Error::Unstable { reason }) => {
            assert!(reason.contains("negative modal stiffness"), "{reason}")
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
    // … that FRF and time response refuse too.
    assert!(matches!(
        frf(&model, &[1.0], &FrfInput::Force { dof: 0 }),
        Err(Error::Unstable { .. })
    ));
    let stiff = DoublePendulumParameters {
        spring_n_m: 2000.0,
        ..weak
    };
    let s = solve(&stiff.build().unwrap().model).unwrap();
    assert!(s.modes[0].omega_rad_s > 0.0);
    // Hanging with the weak springs is stable.
    let hanging = DoublePendulumParameters {
        orientation: Orientation::Hanging,
        ..weak
    };
    assert!(solve(&hanging.build().unwrap().model).is_ok());
}

#[test]
fn rigid_body_mode_is_reported_unstable() {
    // Two free masses joined by a spring: ω₁ = 0.
    let model = LinearModel::new(
        DMatrix::identity(2, 2),
        m2([[100.0, -100.0], [-100.0, 100.0]]),
        Damping::None,
    )
    .unwrap();
    match solve(&model) {
        Err(Error::Unstable { reason }) => assert!(reason.contains("rigid-body"), "{reason}"),
        other => panic!("expected Unstable, got {other:?}"),
    }
}

#[test]
fn invalid_matrices_are_rejected_with_the_offending_entry() {
    let id = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
    let asym = vec![vec![2.0, 1.0], vec![0.5, 2.0]];
    assert_eq!(
        LinearModel::from_rows(&id, &asym, Damping::None).unwrap_err(),
        Error::NotSymmetric {
            matrix: "stiffness".into(),
            row: 0,
            col: 1
        }
    );
    assert_eq!(
        LinearModel::from_rows(&asym, &id, Damping::None).unwrap_err(),
        Error::NotSymmetric {
            matrix: "mass".into(),
            row: 0,
            col: 1
        }
    );
    let nan = vec![vec![1.0, 0.0], vec![0.0, f64::NAN]];
    assert_eq!(
        LinearModel::from_rows(&nan, &id, Damping::None).unwrap_err(),
        Error::NonFinite {
            parameter: "mass".into(),
            index: 3
        }
    );
    let three = vec![
        vec![1.0, 0.0, 0.0],
        vec![0.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    assert!(matches!(
        LinearModel::from_rows(&id, &three, Damping::None).unwrap_err(),
        Error::DimensionMismatch { parameter, .. } if parameter == "stiffness"
    ));
    let ragged = vec![vec![1.0, 0.0], vec![0.0]];
    assert!(matches!(
        LinearModel::from_rows(&ragged, &id, Damping::None).unwrap_err(),
        Error::DimensionMismatch { parameter, .. } if parameter == "mass[1]"
    ));
    assert!(matches!(
        LinearModel::from_rows(&[], &[], Damping::None).unwrap_err(),
        Error::InvalidParameter { parameter, .. } if parameter == "mass"
    ));
    // Negative dashpot, wrong ratio count, negative Rayleigh coefficient.
    let neg_c = Damping::Matrix(m2([[-1.0, 0.0], [0.0, 1.0]]));
    assert!(matches!(
        LinearModel::from_rows(&id, &id, neg_c).unwrap_err(),
        Error::NotPositiveDefinite { matrix, .. } if matrix == "damping"
    ));
    assert!(matches!(
        LinearModel::from_rows(&id, &id, Damping::ModalRatios(vec![0.1])).unwrap_err(),
        Error::DimensionMismatch { parameter, .. } if parameter == "damping_ratios"
    ));
    assert!(matches!(
        LinearModel::from_rows(&id, &id, Damping::Rayleigh { alpha_s1: -1.0, beta_s: 0.0 }).unwrap_err(),
        Error::InvalidParameter { parameter, .. } if parameter == "alpha_s1"
    ));
}

fn spd(n: usize, entries: &[f64], shift: f64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |i, j| entries[i * n + j]);
    &a * a.transpose() + DMatrix::identity(n, n) * shift
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn random_spd_systems_satisfy_the_eigen_equations(
        n in 1usize..9,
        a in prop::collection::vec(-3.0f64..3.0, 64),
        b in prop::collection::vec(-3.0f64..3.0, 64),
        mass_shift in 0.1f64..5.0,
        stiffness_shift in 0.5f64..50.0,
    ) {
        let m = spd(n, &a, mass_shift);
        let k = spd(n, &b, stiffness_shift);
        let model = LinearModel::new(m.clone(), k.clone(), Damping::None).unwrap();
        let s = solve(&model).unwrap();
        prop_assert_eq!(s.modes.len(), n);
        let phi = s.shapes();
        // φᵀMφ = I: tolerance 1e-9 ≫ n·ε·cond(M) for these well-conditioned draws.
        let gram = phi.transpose() * &m * &phi;
        prop_assert!((gram - DMatrix::identity(n, n)).amax() < 1e-9);
        let scale = k.amax() + m.amax() * s.modes[n - 1].omega_rad_s.powi(2);
        for (i, mode) in s.modes.iter().enumerate() {
            let x = DVector::from_column_slice(&mode.shape);
            let residual = &k * &x - &m * &x * mode.omega_rad_s.powi(2);
            prop_assert!(residual.amax() <= 1e-9 * scale * x.amax().max(1.0), "mode {} residual {}", i, residual.amax());
            if i > 0 {
                prop_assert!(mode.omega_rad_s >= s.modes[i - 1].omega_rad_s);
            }
            // Sign convention: the largest component is positive.
            let max = x.iter().copied().fold(0.0_f64, |acc, v| if v.abs() > acc.abs() { v } else { acc });
            prop_assert!(max > 0.0);
        }
    }
}

// ---------------------------------------------------------------- damping

#[test]
fn rayleigh_damping_ratios_follow_the_formula() {
    let (alpha, beta) = (0.8, 2e-3);
    let model = ChainParameters::uniform(3, 1.0, 5000.0)
        .build()
        .unwrap()
        .model
        .with_damping(Damping::Rayleigh {
            alpha_s1: alpha,
            beta_s: beta,
        })
        .unwrap();
    let s = solve(&model).unwrap();
    for mode in &s.modes {
        let w = mode.omega_rad_s;
        assert_relative_eq!(
            mode.damping_ratio,
            alpha / (2.0 * w) + beta * w / 2.0,
            max_relative = 1e-14
        );
    }
    assert!(s.warnings.is_empty());
    // The same C as an explicit matrix gives the same ratios by projection, without warning.
    let c = damping_matrix(&model).unwrap();
    let explicit = model.clone().with_damping(Damping::Matrix(c)).unwrap();
    let se = solve(&explicit).unwrap();
    for (a, b) in s.modes.iter().zip(&se.modes) {
        assert_relative_eq!(a.damping_ratio, b.damping_ratio, max_relative = 1e-9);
    }
    assert!(se.warnings.is_empty(), "{:?}", se.warnings);
}

#[test]
fn non_proportional_damping_is_flagged() {
    // A single dashpot on the tip of a 2-mass chain couples the modes.
    let model = ChainParameters::uniform(2, 1.0, 1000.0)
        .build()
        .unwrap()
        .model
        .with_damping(Damping::Matrix(m2([[0.0, 0.0], [0.0, 5.0]])))
        .unwrap();
    let s = solve(&model).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.code == ModalWarningCode::NonProportionalDamping)
    );
}

// ---------------------------------------------------------------- FRF

#[test]
fn frf_peaks_at_natural_frequencies_with_light_damping() {
    let zeta = 0.005;
    let model = ChainParameters::uniform(3, 1.0, 4000.0)
        .build()
        .unwrap()
        .model
        .with_damping(Damping::ModalRatios(vec![zeta; 3]))
        .unwrap();
    let s = solve(&model).unwrap();
    let grid = FrequencyGrid::Range {
        start_hz: 0.5,
        stop_hz: 30.0,
        points: 29_501,
        spacing: GridSpacing::Linear,
    }
    .frequencies_hz()
    .unwrap();
    let df = grid[1] - grid[0];
    // Tip response to a tip force: every mode participates.
    let h = frf(&model, &grid, &FrfInput::Force { dof: 2 }).unwrap();
    assert_eq!(h.kind, FrfKind::Receptance);
    let mag = &h.outputs[2].magnitude;
    let peaks: Vec<f64> = (1..mag.len() - 1)
        .filter(|&i| mag[i] > mag[i - 1] && mag[i] > mag[i + 1])
        .map(|i| grid[i])
        .collect();
    assert_eq!(peaks.len(), 3, "{peaks:?}");
    for (peak, mode) in peaks.iter().zip(&s.modes) {
        // The other modes' background shifts the peak slightly; it must stay well
        // inside the half-power band fₙ(1 ± ζ): a quarter of its half-width, plus a grid step.
        let tol = zeta * mode.frequency_hz / 4.0 + df;
        assert!(
            (peak - mode.frequency_hz).abs() <= tol,
            "peak {peak} vs f {}",
            mode.frequency_hz
        );
    }
}

#[test]
fn modal_and_direct_frf_agree() {
    let model = ChainParameters::uniform(4, 1.5, 3000.0)
        .build()
        .unwrap()
        .model
        .with_damping(Damping::Rayleigh {
            alpha_s1: 1.0,
            beta_s: 1e-3,
        })
        .unwrap();
    let direct = model
        .clone()
        .with_damping(Damping::Matrix(damping_matrix(&model).unwrap()))
        .unwrap();
    let grid: Vec<f64> = (0..200).map(|i| 0.1 * i as f64).collect();
    let a = frf(&model, &grid, &FrfInput::Force { dof: 1 }).unwrap();
    let b = frf(&direct, &grid, &FrfInput::Force { dof: 1 }).unwrap();
    for (ca, cb) in a.outputs.iter().zip(&b.outputs) {
        for i in 0..grid.len() {
            // Both ≈ cond(D)·ε accurate; 1e-9 relative to the largest value leaves margin.
            let scale = ca.magnitude.iter().copied().fold(0.0, f64::max);
            assert!((ca.real[i] - cb.real[i]).abs() <= 1e-9 * scale);
            assert!((ca.imag[i] - cb.imag[i]).abs() <= 1e-9 * scale);
        }
    }
}

#[test]
fn sdof_transmissibility_matches_closed_form() {
    let (m, k, c) = (1.2, 2500.0, 6.0);
    let built = SdofParameters {
        mass_kg: m,
        stiffness_n_m: k,
        damping_n_s_m: c,
    }
    .build()
    .unwrap();
    let base = built.base.unwrap();
    let grid: Vec<f64> = (0..300).map(|i| 0.05 * i as f64).collect();
    let t = frf(&built.model, &grid, &FrfInput::Base(base)).unwrap();
    assert_eq!(t.kind, FrfKind::Transmissibility);
    for (i, f) in grid.iter().enumerate() {
        let w = std::f64::consts::TAU * f;
        // |T| = √((k² + (cω)²) / ((k − mω²)² + (cω)²))  (Chopra eq. 3.6.4 form)
        let expected =
            ((k * k + (c * w).powi(2)) / ((k - m * w * w).powi(2) + (c * w).powi(2))).sqrt();
        assert_relative_eq!(t.outputs[0].magnitude[i], expected, max_relative = 1e-12);
    }
    assert_relative_eq!(t.outputs[0].magnitude[0], 1.0, max_relative = 1e-15);
}

#[test]
fn sdof_harmonic_response_matches_thesis_formula() {
    let (m, k, c, force) = (2.0, 800.0, 4.0, 10.0);
    let built = SdofParameters {
        mass_kg: m,
        stiffness_n_m: k,
        damping_n_s_m: c,
    }
    .build()
    .unwrap();
    let (n, p2, h) = (c / (2.0 * m), k / m, force / m);
    for f in [0.5, 2.0, 3.18, 5.0, 12.0] {
        let w = std::f64::consts::TAU * f;
        let r = harmonic_response(&built.model, &[force], f).unwrap();
        let amplitude = h / ((p2 - w * w).powi(2) + 4.0 * n * n * w * w).sqrt();
        let lag = (2.0 * n * w).atan2(p2 - w * w); // tan ε = 2nω/(p² − ω²), ε ∈ [0, π)
        assert_relative_eq!(r.dofs[0].amplitude, amplitude, max_relative = 1e-12);
        assert_relative_eq!(r.dofs[0].phase_lag_rad, lag, max_relative = 1e-12);
    }
    assert!(matches!(
        harmonic_response(&built.model, &[force, 1.0], 1.0).unwrap_err(),
        Error::DimensionMismatch { parameter, .. } if parameter == "force"
    ));
}

#[test]
fn undamped_resonance_hit_exactly_is_an_error_not_infinity() {
    // m = 1, k = (2π)² → f = 1 Hz exactly.
    let k = std::f64::consts::TAU.powi(2);
    let built = SdofParameters {
        mass_kg: 1.0,
        stiffness_n_m: k,
        damping_n_s_m: 0.0,
    }
    .build()
    .unwrap();
    let err = frf(&built.model, &[0.5, 1.0], &FrfInput::Force { dof: 0 }).unwrap_err();
    assert_eq!(err.field(), "frequencies_hz[1]");
}

#[test]
fn frequency_grids_validate_and_generate() {
    let log = FrequencyGrid::Range {
        start_hz: 1.0,
        stop_hz: 100.0,
        points: 3,
        spacing: GridSpacing::Logarithmic,
    };
    let f = log.frequencies_hz().unwrap();
    assert_relative_eq!(f[1], 10.0, max_relative = 1e-14);
    let bad = FrequencyGrid::Range {
        start_hz: 0.0,
        stop_hz: 10.0,
        points: 5,
        spacing: GridSpacing::Logarithmic,
    };
    assert_eq!(bad.frequencies_hz().unwrap_err().field(), "start_hz");
    let explicit: FrequencyGrid = serde_json::from_str(r#"{"frequencies_hz": [1, -2]}"#).unwrap();
    assert_eq!(
        explicit.frequencies_hz().unwrap_err().field(),
        "frequencies_hz[1]"
    );
}

// ---------------------------------------------------------------- time response

#[test]
fn step_response_matches_closed_form_sdof() {
    // u(t) = (F/k)[1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)]  (Chopra eq. 4.3.1 with damping)
    let (m, k, c, force) = (1.0, (std::f64::consts::TAU * 2.0).powi(2), 1.2566, 5.0);
    let built = SdofParameters {
        mass_kg: m,
        stiffness_n_m: k,
        damping_n_s_m: c,
    }
    .build()
    .unwrap();
    let fs = SampleRate::new(1000.0).unwrap();
    let signal = vec![1.0; 3001];
    let r = time_response(
        &built.model,
        &TimeExcitation::Force {
            pattern: vec![force],
            signal,
        },
        fs,
    )
    .unwrap();
    let w = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let u_static = force / k;
    for (i, t) in r.time_s.iter().enumerate() {
        let exact = u_static
            * (1.0
                - (-zeta * w * t).exp()
                    * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
        // Period error (ωΔt)²/12 = 1.3e-5 per radian of phase; after 3 s (≈ 38 rad) the phase
        // error is ≈ 5e-4 rad, so |error| ≤ 1e-3 of the peak dynamic amplitude (≈ u_static).
        assert!(
            (r.dofs[0].displacement[i] - exact).abs() <= 1e-3 * u_static,
            "t = {t}"
        );
    }
    assert!(r.warnings.is_empty());
}

#[test]
fn harmonic_base_acceleration_reaches_the_transmissibility() {
    let (m, k, c) = (1.0, (std::f64::consts::TAU * 3.0).powi(2), 3.77); // f = 3 Hz, ζ ≈ 0.1
    let built = SdofParameters {
        mass_kg: m,
        stiffness_n_m: k,
        damping_n_s_m: c,
    }
    .build()
    .unwrap();
    let fs = SampleRate::new(2000.0).unwrap();
    let f_drive = 4.0;
    let n = 20_001; // 10 s: transients decay as e^{−ζωt} ≈ e^{−19}
    let a_base: Vec<f64> = (0..n)
        .map(|i| (std::f64::consts::TAU * f_drive * i as f64 / fs.hz()).sin())
        .collect();
    let r = time_response(
        &built.model,
        &TimeExcitation::BaseAcceleration {
            influence: vec![1.0],
            acceleration_m_s2: a_base,
        },
        fs,
    )
    .unwrap();
    let absolute = r.dofs[0].absolute_acceleration.as_ref().unwrap();
    let last_second = &absolute[n - 2000..];
    let peak = last_second.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let t = frf(
        &built.model,
        &[f_drive],
        &FrfInput::Base(built.base.unwrap()),
    )
    .unwrap();
    // 0.5 %: sampled-peak error (1 − cos(πf/fs) ≈ 2e-5) plus Newmark period error, with margin.
    assert_relative_eq!(peak, t.outputs[0].magnitude[0], max_relative = 5e-3);
}

#[test]
fn time_response_validates_its_inputs() {
    let model = SdofParameters::default().build().unwrap().model;
    let fs = SampleRate::new(100.0).unwrap();
    let short = TimeExcitation::Force {
        pattern: vec![1.0],
        signal: vec![1.0],
    };
    assert!(matches!(
        time_response(&model, &short, fs),
        Err(Error::InsufficientData { .. })
    ));
    let wrong = TimeExcitation::BaseAcceleration {
        influence: vec![1.0, 1.0],
        acceleration_m_s2: vec![0.0; 10],
    };
    assert_eq!(
        time_response(&model, &wrong, fs).unwrap_err().field(),
        "influence"
    );
    let nan = TimeExcitation::Force {
        pattern: vec![1.0],
        signal: vec![0.0, f64::NAN],
    };
    assert_eq!(
        time_response(&model, &nan, fs).unwrap_err().field(),
        "signal"
    );
    // Default SDOF is 5.03 Hz, above fs/10 = 10 Hz? No: below; a 1 kHz mode is flagged.
    let stiff = SdofParameters {
        stiffness_n_m: 4e7,
        ..Default::default()
    }
    .build()
    .unwrap()
    .model;
    let r = time_response(
        &stiff,
        &TimeExcitation::Force {
            pattern: vec![1.0],
            signal: vec![1.0; 10],
        },
        fs,
    )
    .unwrap();
    assert_eq!(r.warnings.len(), 1);
}

// ---------------------------------------------------------------- templates

#[test]
fn elbow_inertia_is_the_corrected_cylinder_formula() {
    // A thin cylinder (r → 0) about its end is the rod m l²/3.
    assert_relative_eq!(
        cylinder_inertia_about_end(3.0, 0.0, 0.6),
        3.0 * 0.36 / 3.0,
        max_relative = 1e-15
    );
    let p = ElbowParameters::default();
    let built = p.build().unwrap();
    let m = built.model.mass();
    let i1 = p.forearm_mass_kg * (3.0 * p.forearm_radius_m.powi(2) + p.forearm_length_m.powi(2))
        / 12.0
        + p.forearm_mass_kg * (p.forearm_length_m / 2.0).powi(2);
    assert_relative_eq!(m[(0, 0)], i1, max_relative = 1e-15);
    assert_eq!(m[(0, 1)], 0.0);
    let k = built.model.stiffness();
    let k3 = p.elbow_torsion_stiffness_n_m_rad;
    assert_relative_eq!(
        k[(0, 0)],
        p.forearm_spring_n_m * p.forearm_length_m.powi(2) + k3,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        k[(1, 1)],
        -p.upper_arm_mass_kg * p.gravity_m_s2 * p.upper_arm_length_m / 2.0
            + p.upper_arm_spring_n_m * p.upper_arm_length_m.powi(2)
            + k3,
        max_relative = 1e-15
    );
    assert_eq!(k[(0, 1)], k3);
    assert_eq!(built.excitations[0].force, vec![p.forearm_length_m, 0.0]);
}

#[test]
fn knee_template_builds_eq_4_13() {
    let p = KneeParameters::default();
    let built = p.build().unwrap();
    let (m1, l1, a1, m2, l2, a2) = (
        p.thigh_mass_kg,
        p.thigh_length_m,
        p.thigh_cg_m,
        p.calf_mass_kg,
        p.calf_length_m,
        p.calf_cg_m,
    );
    let (k1, k2, g) = (p.thigh_spring_n_m, p.calf_spring_n_m, p.gravity_m_s2);
    let m = built.model.mass();
    let k = built.model.stiffness();
    assert_relative_eq!(
        m[(0, 0)],
        m1 * l1 * l1 / 3.0 + m2 * l1 * l1,
        max_relative = 1e-15
    );
    assert_relative_eq!(m[(0, 1)], m2 * l1 * a2, max_relative = 1e-15);
    assert_relative_eq!(
        m[(1, 1)],
        m2 * l2 * l2 / 12.0 + m2 * a2 * a2,
        max_relative = 1e-15
    );
    assert_relative_eq!(
        k[(0, 0)],
        m1 * g * a1 + m2 * g * l1 + 2.0 * k1 * a1 * a1 + 2.0 * k2 * l1 * l1,
        max_relative = 1e-15
    );
    assert_relative_eq!(k[(1, 0)], 2.0 * k2 * l1 * a2, max_relative = 1e-15);
    assert_relative_eq!(
        k[(1, 1)],
        m2 * g * a2 + 2.0 * k2 * a2 * a2,
        max_relative = 1e-15
    );
    assert!(solve(&built.model).is_ok());
    let bad = KneeParameters {
        calf_cg_m: 0.9,
        ..p
    };
    assert_eq!(bad.build().unwrap_err().field(), "calf_cg_m");
}

#[test]
fn model_spec_accepts_both_documented_shapes() {
    let explicit: ModelSpec = serde_json::from_str(
        r#"{"mass": [[3.638, 1.271], [1.271, 0.863]], "stiffness": [[244.127, 66.302], [66.302, 55.431]]}"#,
    )
    .unwrap();
    let s = solve(&explicit.build().unwrap().model).unwrap();
    assert!((s.modes[0].omega_rad_s - 7.74089).abs() < 5e-6);

    let with_damping: ModelSpec = serde_json::from_str(
        r#"{"mass": [[1]], "stiffness": [[100]], "damping": {"kind": "uniform_ratio", "damping_ratio": 0.05}}"#,
    )
    .unwrap();
    assert_eq!(
        solve(&with_damping.build().unwrap().model).unwrap().modes[0].damping_ratio,
        0.05
    );
    let matrix_damping: ModelSpec =
        serde_json::from_str(r#"{"mass": [[1]], "stiffness": [[100]], "damping": [[2]]}"#).unwrap();
    // ζ = c / (2√(km)) = 2 / 20.
    assert_relative_eq!(
        solve(&matrix_damping.build().unwrap().model).unwrap().modes[0].damping_ratio,
        0.1,
        max_relative = 1e-14
    );

    let template: ModelSpec = serde_json::from_str(
        r#"{"template": "knee_double_pendulum", "parameters": {"thigh_spring_n_m": 1500, "damping_ratio": 0.02}}"#,
    )
    .unwrap();
    let built = template.build().unwrap();
    assert_eq!(built.dof_names, vec!["theta1_thigh_rad", "theta2_calf_rad"]);
    assert_eq!(solve(&built.model).unwrap().modes[1].damping_ratio, 0.02);

    let pendulum: TemplateSpec = serde_json::from_str(
        r#"{"template": "double_pendulum_equal_bars", "parameters": {"orientation": "inverted", "spring_n_m": 10}}"#,
    )
    .unwrap();
    assert!(matches!(
        solve(&pendulum.build().unwrap().model),
        Err(Error::Unstable { .. })
    ));
    // Unknown parameter names are rejected rather than silently defaulted.
    assert!(
        serde_json::from_str::<TemplateSpec>(r#"{"template": "sdof", "parameters": {"mass": 2}}"#)
            .is_err()
    );
    assert!(
        serde_json::from_str::<TemplateSpec>(r#"{"template": "elbow_2dof", "parameters": {}}"#)
            .is_ok()
    );
}

#[test]
fn modal_document_uses_the_design_names() {
    let s = solve(
        &ChainParameters::uniform(2, 1.0, 100.0)
            .build()
            .unwrap()
            .model,
    )
    .unwrap();
    let json = serde_json::to_value(&s).unwrap();
    let mode = &json["modes"][0];
    for key in ["omega_rad_s", "frequency_hz", "damping_ratio", "shape"] {
        assert!(mode.get(key).is_some(), "missing {key}");
    }
    assert!(json["warnings"].as_array().unwrap().is_empty());
}

#[test]
fn template_schemas_list_every_template_with_units() {
    let schemas = template_schemas();
    let names: Vec<_> = schemas.iter().map(|s| s.template).collect();
    assert_eq!(
        names,
        [
            "sdof",
            "elbow_2dof",
            "knee_double_pendulum",
            "double_pendulum_equal_bars",
            "chain"
        ]
    );
    for schema in &schemas {
        assert!(!schema.parameters.is_empty());
        for p in &schema.parameters {
            assert!(
                !p.description.is_empty() && !p.unit.is_empty(),
                "{}",
                p.name
            );
        }
        // Every listed default deserializes back into the template.
        let defaults: serde_json::Map<String, serde_json::Value> = schema
            .parameters
            .iter()
            .map(|p| {
                (
                    p.name.to_string(),
                    serde_json::to_value(&p.default).unwrap(),
                )
            })
            .collect();
        let spec: TemplateSpec = serde_json::from_value(
            serde_json::json!({"template": schema.template, "parameters": defaults}),
        )
        .unwrap();
        let built = spec.build().unwrap();
        // The schema says what the defaults build: coordinates, the observed DOF,
        // the base and the excitations.
        assert_eq!(schema.coordinates, built.dof_names, "{}", schema.template);
        let outputs = built.transmissibility_outputs();
        assert_eq!(
            schema.transmissibility_outputs, outputs,
            "{}",
            schema.template
        );
        // A base-coupled template is observed at its last DOF, the knee at the knee.
        let observed = match schema.template {
            "knee_double_pendulum" => 0,
            _ => built.dof_names.len() - 1,
        };
        assert_eq!(schema.output_dof, observed, "{}", schema.template);
        let excitations: Vec<_> = built.excitations.iter().map(|e| e.name).collect();
        assert_eq!(schema.excitations, excitations);
        // A pendulum's drawing names two length parameters and two distinct DOFs.
        if let Drawing::Pendulum { lengths, dofs, .. } = &schema.drawing {
            for name in lengths {
                assert!(spec.get(name).is_some(), "{}: {name}", schema.template);
            }
            assert!(dofs[0] != dofs[1] && dofs.iter().all(|&d| d < built.dof_names.len()));
        }
        // Every fittable scalar can be read and set by name; gravity is a constant.
        for p in &schema.parameters {
            if p.name == "gravity_m_s2" || p.choices.is_some() {
                assert!(!p.fittable, "{}: {}", schema.template, p.name);
            }
            if p.fittable && !matches!(p.default, ParameterValue::Numbers(_)) {
                let mut trial = spec.clone();
                let value = spec.get(p.name).unwrap() + 0.5;
                trial.set(p.name, value).unwrap();
                assert_eq!(trial.get(p.name), Some(value), "{}", p.name);
            }
        }
    }
    // The chain's entries are fitted one by one.
    let mut chain = TemplateSpec::Chain(ChainParameters::default());
    chain.set("stiffnesses_n_m[0]", 1234.0).unwrap();
    assert_eq!(chain.get("stiffnesses_n_m[0]"), Some(1234.0));
}

// ---------------------------------------------------------------- fit

fn noisy_sdof_transmissibility(
    m: f64,
    k: f64,
    c: f64,
    noise: f64,
    seed: u64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let built = SdofParameters {
        mass_kg: m,
        stiffness_n_m: k,
        damping_n_s_m: c,
    }
    .build()
    .unwrap();
    let grid: Vec<f64> = (1..=200).map(|i| 0.1 * i as f64).collect();
    let t = frf(&built.model, &grid, &FrfInput::Base(built.base.unwrap())).unwrap();
    let mut rng = SplitMix(seed);
    let mut re = Vec::new();
    let mut im = Vec::new();
    for i in 0..grid.len() {
        // Multiplicative complex noise of relative size `noise`.
        let (a, b) = (noise * rng.normal(), noise * rng.normal());
        let (x, y) = (t.outputs[0].real[i], t.outputs[0].imag[i]);
        re.push(x * (1.0 + a) - y * b);
        im.push(y * (1.0 + a) + x * b);
    }
    (grid, re, im)
}

#[test]
fn fit_recovers_sdof_stiffness_and_damping_from_noisy_transmissibility() {
    let (m, k, c) = (1.5, 2400.0, 9.0); // f ≈ 6.4 Hz, ζ ≈ 0.075
    let (grid, re, im) = noisy_sdof_transmissibility(m, k, c, 0.01, 0x5EED);
    let request = FitRequest {
        model: TemplateSpec::Sdof(SdofParameters {
            mass_kg: m,
            stiffness_n_m: 1500.0,
            damping_n_s_m: 4.0,
        }),
        fit: vec![
            FitParameter {
                name: "stiffness_n_m".into(),
                initial: None,
                lower: None,
                upper: None,
            },
            FitParameter {
                name: "damping_n_s_m".into(),
                initial: None,
                lower: Some(0.1),
                upper: Some(100.0),
            },
        ],
        measurement: MeasuredFrf {
            frequency_hz: grid,
            values: MeasuredValues::Complex { real: re, imag: im },
            coherence: None,
        },
        input: FitInput::TemplateBase,
        output_dof: 0,
        max_iterations: None,
    };
    let report = fit_template(&request).unwrap();
    assert_ne!(report.termination, Termination::MaxIterations);
    assert!(report.iterations >= 2);
    // 1 % noise on 200 points: standard error of k ≈ 0.1 %, of c ≈ 1 %; bounds are 3–5 σ.
    assert_relative_eq!(report.parameters[0].value, k, max_relative = 5e-3);
    assert_relative_eq!(report.parameters[1].value, c, max_relative = 5e-2);
    assert!(report.r_squared.unwrap() > 0.999);
    assert!(report.residual_norm < report.initial_residual_norm);
    assert!(report.parameters[0].relative_standard_error.unwrap() < 5e-3);
    assert_eq!(
        report.model.get("stiffness_n_m"),
        Some(report.parameters[0].value)
    );
}

#[test]
fn fit_recovers_chain_stiffnesses_from_magnitude_with_coherence() {
    let truth = ChainParameters {
        masses_kg: vec![2.0, 1.0],
        stiffnesses_n_m: vec![5000.0, 1500.0],
        dampers_n_s_m: vec![8.0, 3.0],
    };
    let built = truth.build().unwrap();
    let grid: Vec<f64> = (1..=300).map(|i| 0.1 * i as f64).collect();
    let t = frf(&built.model, &grid, &FrfInput::Base(built.base.unwrap())).unwrap();
    let mut rng = SplitMix(42);
    // Observed at the first mass: its anti-resonance at √(k₁/m₁) (second spring, tip mass) pins k₁. The tip alone
    // is ambiguous: with the masses fixed, two (k₀, k₁) pairs give the same two natural
    // frequencies (roots of one quadratic), and LM may settle on the wrong one.
    let magnitude: Vec<f64> = t.outputs[0]
        .magnitude
        .iter()
        .map(|v| v * (1.0 + 0.005 * rng.normal()))
        .collect();
    // Coherence falls off at high frequency; weights follow γ²/(1 − γ²).
    let coherence: Vec<f64> = grid.iter().map(|f| 0.98 - 0.01 * f).collect();
    let mut start = truth.clone();
    start.stiffnesses_n_m = vec![3000.0, 2500.0];
    let request = FitRequest {
        model: TemplateSpec::Chain(start),
        fit: vec![
            FitParameter {
                name: "stiffnesses_n_m[0]".into(),
                initial: None,
                lower: None,
                upper: None,
            },
            FitParameter {
                name: "stiffnesses_n_m[1]".into(),
                initial: None,
                lower: None,
                upper: None,
            },
        ],
        measurement: MeasuredFrf {
            frequency_hz: grid,
            values: MeasuredValues::Magnitude { magnitude },
            coherence: Some(coherence),
        },
        input: FitInput::TemplateBase,
        output_dof: 0,
        max_iterations: Some(200),
    };
    let report = fit_template(&request).unwrap();
    // 0.5 % magnitude noise on 300 points: parameters to well under 1 %.
    assert_relative_eq!(report.parameters[0].value, 5000.0, max_relative = 1e-2);
    assert_relative_eq!(report.parameters[1].value, 1500.0, max_relative = 1e-2);
    assert!(report.r_squared.unwrap() > 0.99);
}

#[test]
fn fit_rejects_bad_requests_naming_the_field() {
    let (grid, re, im) = noisy_sdof_transmissibility(1.0, 1000.0, 2.0, 0.0, 1);
    let base = FitRequest {
        model: TemplateSpec::Sdof(SdofParameters::default()),
        fit: vec![FitParameter {
            name: "stiffness".into(),
            initial: None,
            lower: None,
            upper: None,
        }],
        measurement: MeasuredFrf {
            frequency_hz: grid,
            values: MeasuredValues::Complex { real: re, imag: im },
            coherence: None,
        },
        input: FitInput::TemplateBase,
        output_dof: 0,
        max_iterations: None,
    };
    assert_eq!(fit_template(&base).unwrap_err().field(), "stiffness");
    let mut zero_start = base.clone();
    zero_start.fit = vec![FitParameter {
        name: "damping_n_s_m".into(),
        initial: None,
        lower: None,
        upper: None,
    }];
    assert_eq!(
        fit_template(&zero_start).unwrap_err().field(),
        "damping_n_s_m"
    );
    let mut bad_coherence = base.clone();
    bad_coherence.fit[0].name = "stiffness_n_m".into();
    bad_coherence.measurement.coherence = Some(vec![1.5; 200]);
    assert_eq!(
        fit_template(&bad_coherence).unwrap_err().field(),
        "coherence[0]"
    );
    // The elbow has neither a base nor a moving ground (the knee has a ground).
    let mut elbow_base = bad_coherence.clone();
    elbow_base.measurement.coherence = None;
    elbow_base.model = TemplateSpec::Elbow2Dof(ElbowParameters::default());
    elbow_base.fit[0].name = "forearm_spring_n_m".into();
    assert_eq!(fit_template(&elbow_base).unwrap_err().field(), "input");
    // Serde shape of a request.
    let json = serde_json::json!({
        "model": {"template": "sdof", "parameters": {"mass_kg": 1.0}},
        "fit": [{"name": "stiffness_n_m", "initial": 800}],
        "measurement": {"frequency_hz": [1, 2, 3], "magnitude": [1.0, 1.1, 1.3]},
        "input": "template_base",
        "output_dof": 0
    });
    let parsed: FitRequest = serde_json::from_value(json).unwrap();
    assert!(matches!(
        parsed.measurement.values,
        MeasuredValues::Magnitude { .. }
    ));
}

#[test]
fn base_coupling_is_validated() {
    let model = SdofParameters::default().build().unwrap().model;
    let bad = BaseCoupling {
        dof: 3,
        stiffness_n_m: 1.0,
        damping_n_s_m: 0.0,
    };
    assert_eq!(
        frf(&model, &[1.0], &FrfInput::Base(bad))
            .unwrap_err()
            .field(),
        "dof"
    );
}

// ---------------------------------------------------------------- knee on a moving ground

/// The knee's transmissibility from a moving ground. With gravity off, a static
/// ground displacement u leaves every spring unstretched: a₁θ₁ = u at the thigh
/// springs and l₁θ₁ + a₂θ₂ = u at the calf springs, so the knee (l₁θ₁) moves
/// l₁/a₁ · u and the ankle (l₁θ₁ + l₂θ₂) l₁/a₁ + l₂(1 − l₁/a₁)/a₂ times u. Far
/// above its modes the body is left behind, |T| falling as 1/f².
#[test]
fn knee_ground_transmissibility_has_its_static_and_high_frequency_limits() {
    let knee = KneeParameters {
        gravity_m_s2: 0.0,
        damping_ratio: 0.05,
        ..Default::default()
    };
    let built = TemplateSpec::KneeDoublePendulum(knee.clone())
        .build()
        .unwrap();
    assert_eq!(built.transmissibility_outputs(), ["knee_m", "ankle_m"]);
    let (l1, a1, l2, a2) = (
        knee.thigh_length_m,
        knee.thigh_cg_m,
        knee.calf_length_m,
        knee.calf_cg_m,
    );
    let t = built.transmissibility(&[1e-4, 200.0, 400.0]).unwrap();
    let theta1 = 1.0 / a1;
    let theta2 = (1.0 - l1 * theta1) / a2;
    assert_relative_eq!(t[0][0].re, l1 * theta1, max_relative = 1e-6);
    assert_relative_eq!(t[0][1].re, l1 * theta1 + l2 * theta2, max_relative = 1e-6);
    for (at_200, at_400) in t[1].iter().zip(&t[2]) {
        assert!(at_200.norm() < 0.05, "left behind at 200 Hz");
        assert_relative_eq!(at_200.norm() / at_400.norm(), 4.0, max_relative = 0.02);
    }
    // Templates without a base nor a ground give none, and say so.
    let elbow = TemplateSpec::Elbow2Dof(ElbowParameters::default())
        .build()
        .unwrap();
    assert!(elbow.transmissibility_outputs().is_empty());
    assert!(matches!(
        elbow.transmissibility(&[1.0]),
        Err(Error::InvalidParameter { parameter, .. }) if parameter == "input"
    ));
}

/// A knee's springs fitted to the magnitude of its ground-to-knee transmissibility
/// (1 % noise), from the template's defaults: recovered to within 2 %.
#[test]
fn fit_recovers_knee_springs_from_its_ground_transmissibility() {
    let truth = KneeParameters {
        thigh_spring_n_m: 1800.0,
        calf_spring_n_m: 700.0,
        damping_ratio: 0.08,
        ..Default::default()
    };
    let grid: Vec<f64> = (1..=160).map(|i| 0.25 * i as f64).collect();
    let t = TemplateSpec::KneeDoublePendulum(truth.clone())
        .build()
        .unwrap()
        .transmissibility(&grid)
        .unwrap();
    let mut rng = SplitMix(0x4B4E_4545);
    let magnitude: Vec<f64> = t
        .iter()
        .map(|x| x[0].norm() * (1.0 + 0.01 * rng.normal()))
        .collect();
    let request = FitRequest {
        model: TemplateSpec::KneeDoublePendulum(KneeParameters {
            damping_ratio: 0.08,
            ..Default::default()
        }),
        fit: ["thigh_spring_n_m", "calf_spring_n_m"]
            .map(|name| FitParameter {
                name: name.into(),
                initial: None,
                lower: None,
                upper: None,
            })
            .to_vec(),
        measurement: MeasuredFrf {
            frequency_hz: grid,
            values: MeasuredValues::Magnitude { magnitude },
            coherence: None,
        },
        input: FitInput::TemplateBase,
        output_dof: 0,
        max_iterations: None,
    };
    let report = fit_template(&request).unwrap();
    assert!(
        !matches!(
            report.termination,
            Termination::MaxIterations | Termination::NoImprovement
        ),
        "{:?}",
        report.termination
    );
    assert_relative_eq!(report.parameters[0].value, 1800.0, max_relative = 0.02);
    assert_relative_eq!(report.parameters[1].value, 700.0, max_relative = 0.02);
    assert!(report.r_squared.unwrap() > 0.99);
    // The knee has two outputs; a third is named as out of range.
    let err = fit_template(&FitRequest {
        output_dof: 2,
        ..request
    })
    .unwrap_err();
    assert!(err.to_string().contains("output_dof"), "{err}");
}
