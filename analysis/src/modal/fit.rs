//! Least-squares fit of template parameters to a measured FRF (typically the
//! transmissibility between two accelerometers), by Levenberg–Marquardt.
//!
//! Parameters are physical and positive, so they are fitted in log space,
//! θⱼ = ln pⱼ: steps are relative, scales do not matter and positivity holds.
//! Residuals, with coherence weights wᵢ:
//!
//! ```text
//! magnitude data:  rᵢ = √wᵢ (ln|H(fᵢ; p)| − ln|Hᵢ|)
//! complex data:    rᵢ = √wᵢ (H(fᵢ; p) − Hᵢ) / |Hᵢ|         (real and imaginary parts)
//! weights:         wᵢ = γᵢ² / (1 − γᵢ²), γᵢ² clipped to ≤ 0.99;  wᵢ = 1 without coherence
//! ```
//!
//! The weight is the inverse variance of an H₁ estimate, whose normalised
//! random error is √(1 − γ²) / (|γ| √(2 n_d)) (Bendat & Piersol, *Random Data*,
//! 4th ed., eq. 9.90); the clip keeps one near-perfect point from dominating.
//!
//! Marquardt step (Marquardt 1963; Nocedal & Wright, *Numerical Optimization*,
//! §10.3), Jacobian J by central differences (h = 1e-6 in θ):
//!
//! ```text
//! (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀ r,   λ ÷ 3 on success, × 4 on failure
//! ```
//!
//! Goodness of fit: R² of the log-magnitude, 1 − Σwᵢ(ln|H| − ln|Hᵢ|)² /
//! Σwᵢ(ln|Hᵢ| − mean_w)²; relative standard errors from σ² (JᵀJ)⁻¹ with
//! σ² = ‖r‖² / (N − P).

use nalgebra::{Complex, DMatrix, DVector};

use super::frf::{FrfInput, complex_responses};
use super::templates::TemplateSpec;
use crate::{Error, Result};

/// A parameter to fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitParameter {
    /// Template parameter name (`stiffness_n_m`, `stiffnesses_n_m[0]`, `damping_ratio`, …).
    pub name: String,
    /// Starting value (> 0); default: the template's current value.
    #[serde(default)]
    pub initial: Option<f64>,
    /// Lower bound (> 0), optional.
    #[serde(default)]
    pub lower: Option<f64>,
    /// Upper bound, optional.
    #[serde(default)]
    pub upper: Option<f64>,
}

/// Measured values: complex or magnitude only.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum MeasuredValues {
    /// Complex H: real and imaginary parts.
    Complex {
        /// Re H.
        real: Vec<f64>,
        /// Im H.
        imag: Vec<f64>,
    },
    /// |H| only.
    Magnitude {
        /// |H| (> 0).
        magnitude: Vec<f64>,
    },
}

/// A measured FRF, e.g. `GET /sessions/{id}/transmissibility`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeasuredFrf {
    /// Frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// The values at those frequencies.
    #[serde(flatten)]
    pub values: MeasuredValues,
    /// Ordinary coherence γ² ∈ [0, 1] per frequency, optional (weights).
    #[serde(default)]
    pub coherence: Option<Vec<f64>>,
}

/// Which input the model FRF is computed for.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitInput {
    /// The template's transmissibility, rebuilt with the trial parameters: its base
    /// spring (sdof, chain: the outputs are its DOFs) or its moving ground (the knee:
    /// the outputs are its observed points, `knee_m`, `ankle_m`).
    TemplateBase,
    /// A unit force on a DOF (receptance).
    Force {
        /// DOF (0-based).
        dof: usize,
    },
    /// A template's named excitation (e.g. `hand_force`).
    Excitation {
        /// Its name.
        name: String,
    },
}

/// What to fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitRequest {
    /// The template with the fixed parameters and the starting values.
    pub model: TemplateSpec,
    /// The parameters to fit (at least one).
    pub fit: Vec<FitParameter>,
    /// The measurement.
    pub measurement: MeasuredFrf,
    /// The model input.
    pub input: FitInput,
    /// The observed output (0-based): a DOF, or for `template_base` an index into
    /// the template's transmissibility outputs.
    pub output_dof: usize,
    /// Iteration limit (default 100, at most 10 000).
    #[serde(default)]
    pub max_iterations: Option<usize>,
}

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// ‖Jᵀr‖∞ below 1e-10 · (1 + ‖r‖²).
    GradientSmall,
    /// Relative step ‖δ‖∞ below 1e-9.
    StepSmall,
    /// Relative cost decrease below 1e-12.
    CostStalled,
    /// No step reduced the cost even with heavy damping.
    NoImprovement,
    /// The iteration limit was reached.
    MaxIterations,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct FittedParameter {
    /// Name.
    pub name: String,
    /// Starting value.
    pub initial: f64,
    /// Fitted value.
    pub value: f64,
    /// Estimated relative standard error (dp/p), when the problem is over-determined.
    pub relative_standard_error: Option<f64>,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct FitReport {
    /// Fitted parameters, in request order.
    pub parameters: Vec<FittedParameter>,
    /// The template with the fitted values.
    #[cfg_attr(feature = "schema", schema(value_type = Object))]
    pub model: TemplateSpec,
    /// Weighted residual norm ‖r‖ at the solution.
    pub residual_norm: f64,
    /// Initial weighted residual norm.
    pub initial_residual_norm: f64,
    /// Weighted r.m.s. of ln|H| − ln|Hᵢ| (≈ relative magnitude error).
    pub rms_log_magnitude_error: f64,
    /// R² of the log-magnitude.
    pub r_squared: Option<f64>,
    /// Outer iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Number of measured points used.
    pub points: usize,
}

struct Problem<'a> {
    request: &'a FitRequest,
    weights: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl Problem<'_> {
    fn template_at(&self, theta: &DVector<f64>) -> Result<TemplateSpec> {
        let mut template = self.request.model.clone();
        for (p, t) in self.request.fit.iter().zip(theta.iter()) {
            template.set(&p.name, t.exp())?;
        }
        Ok(template)
    }

    fn model_response(&self, theta: &DVector<f64>) -> Result<Vec<Complex<f64>>> {
        let built = self.template_at(theta)?.build()?;
        let frequencies = &self.request.measurement.frequency_hz;
        let output = self.request.output_dof;
        if matches!(self.request.input, FitInput::TemplateBase) {
            // The base spring's DOFs, or a moving ground's observed points.
            let outputs = built.transmissibility_outputs();
            if outputs.is_empty() {
                return Err(Error::invalid(
                    "input",
                    "this template has no base coupling nor moving ground; use `force` or `excitation`",
                ));
            }
            if output >= outputs.len() {
                return Err(Error::invalid(
                    "output_dof",
                    format!(
                        "must be < {} (the transmissibility's outputs {outputs:?}), got {output}",
                        outputs.len()
                    ),
                ));
            }
            return Ok(built
                .transmissibility(frequencies)?
                .iter()
                .map(|x| x[output])
                .collect());
        }
        let n = built.model.dof();
        if output >= n {
            return Err(Error::invalid(
                "output_dof",
                format!("must be < {n}, got {output}"),
            ));
        }
        let input = match &self.request.input {
            FitInput::TemplateBase => unreachable!("answered above"),
            FitInput::Force { dof } => FrfInput::Force { dof: *dof },
            FitInput::Excitation { name } => {
                let e = built
                    .excitations
                    .iter()
                    .find(|e| e.name == name)
                    .ok_or_else(|| {
                        let known: Vec<_> = built.excitations.iter().map(|e| e.name).collect();
                        Error::invalid(
                            "input",
                            format!("unknown excitation `{name}`; this template has {known:?}"),
                        )
                    })?;
                FrfInput::ForcePattern {
                    force: e.force.clone(),
                }
            }
        };
        let x = complex_responses(&built.model, frequencies, &input)?;
        Ok(x.iter().map(|v| v[output]).collect())
    }

    fn residuals(&self, theta: &DVector<f64>) -> Result<DVector<f64>> {
        let h = self.model_response(theta)?;
        let m = &self.request.measurement;
        let mut r = Vec::with_capacity(2 * h.len());
        match &m.values {
            MeasuredValues::Magnitude { magnitude } => {
                for ((hm, meas), w) in h.iter().zip(magnitude).zip(&self.weights) {
                    r.push(w.sqrt() * (hm.norm().ln() - meas.ln()));
                }
            }
            MeasuredValues::Complex { real, imag } => {
                for (i, hm) in h.iter().enumerate() {
                    let meas = Complex::new(real[i], imag[i]);
                    let e = (hm - meas) / meas.norm() * self.weights[i].sqrt();
                    r.push(e.re);
                    r.push(e.im);
                }
            }
        }
        let r = DVector::from_vec(r);
        if r.iter().all(|v| v.is_finite()) {
            Ok(r)
        } else {
            Err(Error::invalid(
                "fit",
                "model response is zero or non-finite at some measured frequency",
            ))
        }
    }

    fn clamp(&self, theta: &mut DVector<f64>) {
        for (t, (lo, hi)) in theta.iter_mut().zip(&self.bounds) {
            *t = t.clamp(*lo, *hi);
        }
    }

    fn jacobian(&self, theta: &DVector<f64>, m: usize) -> Result<DMatrix<f64>> {
        const H: f64 = 1e-6;
        let mut j = DMatrix::zeros(m, theta.len());
        for k in 0..theta.len() {
            let mut plus = theta.clone();
            let mut minus = theta.clone();
            plus[k] += H;
            minus[k] -= H;
            let column = (self.residuals(&plus)? - self.residuals(&minus)?) / (2.0 * H);
            j.set_column(k, &column);
        }
        Ok(j)
    }
}

fn magnitudes(values: &MeasuredValues) -> Vec<f64> {
    match values {
        MeasuredValues::Magnitude { magnitude } => magnitude.clone(),
        MeasuredValues::Complex { real, imag } => {
            real.iter().zip(imag).map(|(r, i)| r.hypot(*i)).collect()
        }
    }
}

fn validate(request: &FitRequest) -> Result<Vec<f64>> {
    let m = &request.measurement;
    let n = m.frequency_hz.len();
    if request.fit.is_empty() {
        return Err(Error::invalid("fit", "name at least one parameter to fit"));
    }
    let needed = request.fit.len() + 1;
    if n < needed {
        return Err(Error::InsufficientData {
            parameter: "frequency_hz".into(),
            needed,
            got: n,
        });
    }
    let check_len = |name: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(Error::DimensionMismatch {
                parameter: name.into(),
                expected: format!("{n} values (as frequency_hz)"),
                got: format!("{len}"),
            })
        }
    };
    match &m.values {
        MeasuredValues::Magnitude { magnitude } => {
            check_len("magnitude", magnitude.len())?;
            crate::signal::check_finite("magnitude", magnitude)?;
        }
        MeasuredValues::Complex { real, imag } => {
            check_len("real", real.len())?;
            check_len("imag", imag.len())?;
            crate::signal::check_finite("real", real)?;
            crate::signal::check_finite("imag", imag)?;
        }
    }
    if let Some(i) = magnitudes(&m.values).iter().position(|v| *v <= 0.0) {
        return Err(Error::invalid(
            format!("magnitude[{i}]"),
            "measured |H| must be > 0 (residuals are relative)",
        ));
    }
    let weights = match &m.coherence {
        None => vec![1.0; n],
        Some(c) => {
            check_len("coherence", c.len())?;
            crate::signal::check_finite("coherence", c)?;
            if let Some(i) = c.iter().position(|g| !(0.0..=1.0).contains(g)) {
                return Err(Error::invalid(
                    format!("coherence[{i}]"),
                    format!("must lie in [0, 1], got {}", c[i]),
                ));
            }
            c.iter()
                .map(|g| {
                    let g = g.min(0.99);
                    g / (1.0 - g)
                })
                .collect()
        }
    };
    if weights.iter().all(|w| *w == 0.0) {
        return Err(Error::invalid(
            "coherence",
            "every point has zero coherence: nothing to fit",
        ));
    }
    Ok(weights)
}

/// Fits the chosen parameters of a template to a measured FRF.
///
/// # Errors
/// - [`Error::InvalidParameter`] naming `fit`, a parameter name (unknown, or a
///   non-positive initial value or bound), `input`, `output_dof`, `coherence[i]`,
///   `magnitude[i]`;
/// - [`Error::InsufficientData`] / [`Error::DimensionMismatch`] / [`Error::NonFinite`]
///   for the measurement arrays;
/// - the model's own errors at the starting point (e.g. [`Error::Unstable`]).
///   Trial points that are invalid or unstable are rejected steps, not errors.
pub fn fit_template(request: &FitRequest) -> Result<FitReport> {
    let weights = validate(request)?;
    let max_iterations = request.max_iterations.unwrap_or(100);
    if max_iterations == 0 || max_iterations > 10_000 {
        return Err(Error::invalid(
            "max_iterations",
            format!("must be 1 … 10000, got {max_iterations}"),
        ));
    }
    let mut theta0 = Vec::with_capacity(request.fit.len());
    let mut bounds = Vec::with_capacity(request.fit.len());
    for p in &request.fit {
        let current = request.model.get(&p.name).ok_or_else(|| {
            Error::invalid(
                &p.name,
                format!(
                    "template `{}` has no numeric parameter of this name",
                    request.model.name()
                ),
            )
        })?;
        let initial = p.initial.unwrap_or(current);
        if !initial.is_finite() || initial <= 0.0 {
            return Err(Error::invalid(
                &p.name,
                format!(
                    "initial value must be finite and > 0 (parameters are fitted in log space), got {initial}"
                ),
            ));
        }
        let lo = p.lower.unwrap_or(0.0);
        let hi = p.upper.unwrap_or(f64::INFINITY);
        if lo.is_nan() || hi.is_nan() || lo < 0.0 || hi <= lo || hi <= 0.0 {
            return Err(Error::invalid(
                &p.name,
                format!("bounds must satisfy 0 ≤ lower < upper, got [{lo}, {hi}]"),
            ));
        }
        theta0.push(initial.clamp(lo, hi).ln());
        bounds.push((if lo > 0.0 { lo.ln() } else { f64::NEG_INFINITY }, hi.ln()));
    }
    let problem = Problem {
        request,
        weights,
        bounds,
    };
    let mut theta = DVector::from_vec(theta0);
    let initial_values: Vec<f64> = theta.iter().map(|t| t.exp()).collect();
    let mut r = problem.residuals(&theta)?;
    let initial_residual_norm = r.norm();
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut termination = Termination::MaxIterations;
    let mut jtj = DMatrix::zeros(theta.len(), theta.len());

    'outer: while iterations < max_iterations {
        iterations += 1;
        let j = problem.jacobian(&theta, r.len())?;
        jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        if g.amax() < 1e-10 * (1.0 + cost) {
            termination = Termination::GradientSmall;
            break;
        }
        for _ in 0..30 {
            let mut a = jtj.clone();
            for k in 0..a.nrows() {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(delta) = a.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 4.0;
                continue;
            };
            let mut trial = &theta + &delta;
            problem.clamp(&mut trial);
            let step = (&trial - &theta).amax();
            match problem.residuals(&trial) {
                Ok(r_trial) if r_trial.norm_squared() < cost => {
                    let new_cost = r_trial.norm_squared();
                    let decrease = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
                    theta = trial;
                    r = r_trial;
                    cost = new_cost;
                    lambda = (lambda / 3.0).max(1e-12);
                    if step < 1e-9 {
                        termination = Termination::StepSmall;
                        break 'outer;
                    }
                    if decrease < 1e-12 {
                        termination = Termination::CostStalled;
                        break 'outer;
                    }
                    continue 'outer;
                }
                _ => {
                    if step < 1e-12 {
                        termination = Termination::StepSmall;
                        break 'outer;
                    }
                    lambda *= 4.0;
                }
            }
        }
        termination = Termination::NoImprovement;
        break;
    }

    let points = request.measurement.frequency_hz.len();
    let dof_residuals = r.len();
    let standard_errors = if dof_residuals > theta.len() {
        let sigma2 = cost / (dof_residuals - theta.len()) as f64;
        jtj.clone().try_inverse().map(|inv| {
            (0..theta.len())
                .map(|k| (sigma2 * inv[(k, k)]).max(0.0).sqrt())
                .collect::<Vec<_>>()
        })
    } else {
        None
    };

    // Log-magnitude goodness of fit, whatever the residual form.
    let h = problem.model_response(&theta)?;
    let measured = magnitudes(&request.measurement.values);
    let w = &problem.weights;
    let wsum: f64 = w.iter().sum();
    let ln_meas: Vec<f64> = measured.iter().map(|v| v.ln()).collect();
    let mean = ln_meas.iter().zip(w).map(|(l, w)| l * w).sum::<f64>() / wsum;
    let ss_res: f64 = h
        .iter()
        .zip(&ln_meas)
        .zip(w)
        .map(|((hm, l), w)| w * (hm.norm().ln() - l).powi(2))
        .sum();
    let ss_tot: f64 = ln_meas
        .iter()
        .zip(w)
        .map(|(l, w)| w * (l - mean).powi(2))
        .sum();
    let r_squared = (ss_tot > 0.0).then(|| 1.0 - ss_res / ss_tot);

    let model = problem.template_at(&theta)?;
    let parameters = request
        .fit
        .iter()
        .enumerate()
        .map(|(k, p)| FittedParameter {
            name: p.name.clone(),
            initial: initial_values[k],
            value: theta[k].exp(),
            relative_standard_error: standard_errors.as_ref().map(|s| s[k]),
        })
        .collect();
    Ok(FitReport {
        parameters,
        model,
        residual_norm: cost.sqrt(),
        initial_residual_norm,
        rms_log_magnitude_error: (ss_res / wsum).sqrt(),
        r_squared,
        iterations,
        termination,
        points,
    })
}
