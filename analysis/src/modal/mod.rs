//! Linear n-degree-of-freedom models: natural frequencies, mode shapes, FRF,
//! harmonic and transient response, templates of the thesis's biomechanical
//! models, and least-squares fits of their parameters.
//!
//! Every model is the linear system
//!
//! ```text
//! M q̈ + C q̇ + K q = F(t)
//! ```
//!
//! with `M` symmetric positive definite (kinetic energy ½ q̇ᵀ M q̇ > 0 for every
//! motion), `K` symmetric and `C` symmetric positive semi-definite. Coordinates
//! `q` are translations (m) or rotations (rad); `M`, `K`, `C` then carry kg, N/m,
//! N·s/m (translations) or kg·m², N·m/rad, N·m·s/rad (rotations), and `F` N or
//! N·m. The units of a result follow the units of its DOF; templates name their
//! DOFs ([`templates::BuiltModel::dof_names`]).
//!
//! Module map:
//! - this module: [`LinearModel`] (validated M, K and [`Damping`]), and the
//!   serde shapes [`ModelSpec`] / [`MatrixModel`] / [`DampingSpec`] of the
//!   `POST /models/solve` body.
//! - [`solver`]: [`solve`] → [`ModalSolution`] (the modal document).
//! - [`frf`](mod@frf): receptance and base-excitation transmissibility over a frequency
//!   grid, steady harmonic response.
//! - [`response`]: time response to an arbitrary force or base acceleration
//!   record (Newmark average acceleration).
//! - [`templates`]: SDOF, elbow 2-DOF (thesis eq. 4.22), knee double pendulum
//!   (eq. 4.13'), double pendulum of two equal bars (eq. 4.18 corrected), chain.
//! - [`fit`]: Levenberg–Marquardt fit of template parameters to a measured
//!   transmissibility.
//!
//! Source: the thesis behind Vibrolab (domain.md §4); textbook background in
//! A. K. Chopra, *Dynamics of Structures* (4th ed., 2012), ch. 10–16.

use nalgebra::DMatrix;

use crate::{Error, Result};

pub mod fit;
pub mod frf;
pub mod response;
pub mod solver;
pub mod templates;

pub use fit::{
    FitParameter, FitReport, FitRequest, FittedParameter, MeasuredFrf, MeasuredValues, fit_template,
};
pub use frf::{
    BaseCoupling, FrequencyGrid, Frf, FrfCurve, FrfInput, FrfKind, GridSpacing, HarmonicResponse,
    frf, harmonic_response,
};
pub use response::{TimeExcitation, TimeResponse, time_response};
pub use solver::{ModalSolution, ModalWarning, ModalWarningCode, Mode, solve};
pub use templates::{BuiltModel, TemplateSpec};

/// Relative tolerance of the symmetry check: |aᵢⱼ − aⱼᵢ| ≤ 1e-9 · maxₖₗ |aₖₗ|.
///
/// JSON round-trips of hand-typed matrices are exact; 1e-9 still admits a
/// matrix computed in floating point (rounding ~1e-16 relative) while
/// rejecting any genuine asymmetry a user could type.
pub const SYMMETRY_RELATIVE_TOLERANCE: f64 = 1e-9;

/// How the model dissipates energy.
///
/// ```text
/// None            C = 0
/// Matrix(C)       C as given (symmetric, positive semi-definite)
/// Rayleigh        C = α M + β K,      ζᵢ = α / (2ωᵢ) + β ωᵢ / 2
/// ModalRatios(ζ)  C = M Φ diag(2 ζᵢ ωᵢ) Φᵀ M   (Φ mass-normalised)
/// ```
///
/// Rayleigh and modal damping are *proportional*: the modes of the undamped
/// system decouple the damped one (Chopra §11.4).
#[derive(Debug, Clone, PartialEq)]
pub enum Damping {
    /// Undamped.
    None,
    /// An explicit viscous damping matrix, N·s/m (or N·m·s/rad).
    Matrix(DMatrix<f64>),
    /// Rayleigh damping C = αM + βK.
    Rayleigh {
        /// Mass-proportional coefficient α, s⁻¹ (≥ 0).
        alpha_s1: f64,
        /// Stiffness-proportional coefficient β, s (≥ 0).
        beta_s: f64,
    },
    /// One damping ratio ζᵢ per mode, in ascending-frequency order (each ≥ 0).
    ModalRatios(Vec<f64>),
}

/// A validated linear model: M symmetric positive definite, K symmetric, damping
/// consistent in size and non-negative.
///
/// Stability (K positive definite relative to M) is not checked here but by
/// [`solve`], which reports [`Error::Unstable`]: an unstable model is a valid
/// description that simply does not vibrate.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    mass: DMatrix<f64>,
    stiffness: DMatrix<f64>,
    damping: Damping,
}

impl LinearModel {
    /// Validates and builds a model.
    ///
    /// # Errors
    /// - [`Error::InvalidParameter`] for an empty model;
    /// - [`Error::DimensionMismatch`] for a non-square matrix or sizes that disagree;
    /// - [`Error::NonFinite`] (row-major index);
    /// - [`Error::NotSymmetric`] naming `mass`, `stiffness` or `damping`;
    /// - [`Error::NotPositiveDefinite`] for `mass` (with its smallest eigenvalue and
    ///   determinant in the reason) or a damping matrix with a negative eigenvalue;
    /// - [`Error::InvalidParameter`] for negative or non-finite Rayleigh
    ///   coefficients or damping ratios.
    pub fn new(mass: DMatrix<f64>, stiffness: DMatrix<f64>, damping: Damping) -> Result<Self> {
        let n = mass.nrows();
        if n == 0 {
            return Err(Error::invalid(
                "mass",
                "a model needs at least one degree of freedom",
            ));
        }
        check_square("mass", &mass, n)?;
        check_square("stiffness", &stiffness, n)?;
        check_finite_matrix("mass", &mass)?;
        check_finite_matrix("stiffness", &stiffness)?;
        check_symmetric("mass", &mass)?;
        check_symmetric("stiffness", &stiffness)?;
        check_mass_positive_definite(&mass)?;
        check_damping(&damping, n)?;
        Ok(Self {
            mass,
            stiffness,
            damping,
        })
    }

    /// Builds a model from row-major nested vectors (the JSON shape `[[…], […]]`).
    ///
    /// # Errors
    /// As [`LinearModel::new`], plus [`Error::DimensionMismatch`] for ragged rows.
    pub fn from_rows(mass: &[Vec<f64>], stiffness: &[Vec<f64>], damping: Damping) -> Result<Self> {
        Self::new(
            matrix_from_rows("mass", mass)?,
            matrix_from_rows("stiffness", stiffness)?,
            damping,
        )
    }

    /// Number of degrees of freedom n.
    pub fn dof(&self) -> usize {
        self.mass.nrows()
    }

    /// The mass matrix M.
    pub fn mass(&self) -> &DMatrix<f64> {
        &self.mass
    }

    /// The stiffness matrix K.
    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.stiffness
    }

    /// The damping description.
    pub fn damping(&self) -> &Damping {
        &self.damping
    }

    /// The same M and K with another damping.
    ///
    /// # Errors
    /// As the damping checks of [`LinearModel::new`].
    pub fn with_damping(mut self, damping: Damping) -> Result<Self> {
        check_damping(&damping, self.dof())?;
        self.damping = damping;
        Ok(self)
    }
}

/// The body of `POST /models/solve` (and `vibrolab modal FILE`): explicit
/// matrices or a template with parameters.
///
/// ```text
/// {"mass": [[…]], "stiffness": [[…]], "damping": [[…]] | {…}?}
/// {"template": "knee_double_pendulum", "parameters": {…}}
/// ```
///
/// Untagged: serde tries explicit matrices first, then templates. A caller that
/// wants the precise serde error of one shape should dispatch on the presence
/// of the `template` key and deserialize [`TemplateSpec`] or [`MatrixModel`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum ModelSpec {
    /// Explicit M, K and optional damping.
    Matrices(MatrixModel),
    /// A named template and its parameters.
    Template(TemplateSpec),
}

impl ModelSpec {
    /// Validates the specification into a model (templates: with their DOF names,
    /// base coupling and excitations).
    ///
    /// # Errors
    /// As [`LinearModel::new`] and the template builders.
    pub fn build(&self) -> Result<BuiltModel> {
        match self {
            Self::Matrices(matrices) => {
                let model = matrices.to_model()?;
                let dof_names = (0..model.dof()).map(|i| format!("q{}", i + 1)).collect();
                Ok(BuiltModel {
                    model,
                    dof_names,
                    base: None,
                    excitations: Vec::new(),
                    ground: None,
                })
            }
            Self::Template(template) => template.build(),
        }
    }
}

/// Explicit matrices, row-major.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatrixModel {
    /// Mass matrix M (kg or kg·m²), n×n, symmetric positive definite.
    pub mass: Vec<Vec<f64>>,
    /// Stiffness matrix K (N/m or N·m/rad), n×n, symmetric.
    pub stiffness: Vec<Vec<f64>>,
    /// Damping; absent means undamped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingSpec>,
}

impl MatrixModel {
    /// Validates into a [`LinearModel`].
    ///
    /// # Errors
    /// As [`LinearModel::from_rows`].
    pub fn to_model(&self) -> Result<LinearModel> {
        let damping = match &self.damping {
            None => Damping::None,
            Some(spec) => spec.to_damping(self.mass.len())?,
        };
        LinearModel::from_rows(&self.mass, &self.stiffness, damping)
    }
}

/// The JSON shape of damping: a matrix `[[…]]`, or a tagged proportional form.
///
/// ```text
/// [[c11, c12], [c21, c22]]
/// {"kind": "rayleigh", "alpha_s1": 0.5, "beta_s": 0.001}
/// {"kind": "modal_ratios", "damping_ratios": [0.05, 0.03]}
/// {"kind": "uniform_ratio", "damping_ratio": 0.05}
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum DampingSpec {
    /// Damping matrix, row-major.
    Matrix(Vec<Vec<f64>>),
    /// A proportional damping model.
    Proportional(ProportionalDamping),
}

/// Proportional damping forms of [`DampingSpec`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProportionalDamping {
    /// C = αM + βK.
    Rayleigh {
        /// α, s⁻¹.
        alpha_s1: f64,
        /// β, s.
        beta_s: f64,
    },
    /// One ratio per mode, ascending frequency.
    ModalRatios {
        /// ζᵢ, dimensionless.
        damping_ratios: Vec<f64>,
    },
    /// The same ratio for every mode.
    UniformRatio {
        /// ζ, dimensionless.
        damping_ratio: f64,
    },
}

impl DampingSpec {
    /// Converts to [`Damping`] for a model of `n` DOF (a uniform ratio becomes
    /// `n` equal modal ratios).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a ragged matrix.
    pub fn to_damping(&self, n: usize) -> Result<Damping> {
        Ok(match self {
            Self::Matrix(rows) => Damping::Matrix(matrix_from_rows("damping", rows)?),
            Self::Proportional(ProportionalDamping::Rayleigh { alpha_s1, beta_s }) => {
                Damping::Rayleigh {
                    alpha_s1: *alpha_s1,
                    beta_s: *beta_s,
                }
            }
            Self::Proportional(ProportionalDamping::ModalRatios { damping_ratios }) => {
                Damping::ModalRatios(damping_ratios.clone())
            }
            Self::Proportional(ProportionalDamping::UniformRatio { damping_ratio }) => {
                Damping::ModalRatios(vec![*damping_ratio; n])
            }
        })
    }
}

/// Builds an n×m matrix from row-major rows, naming `parameter` on ragged input.
///
/// # Errors
/// [`Error::DimensionMismatch`] when rows differ in length.
pub fn matrix_from_rows(parameter: &str, rows: &[Vec<f64>]) -> Result<DMatrix<f64>> {
    let nrows = rows.len();
    let ncols = rows.first().map_or(0, Vec::len);
    for (i, row) in rows.iter().enumerate() {
        if row.len() != ncols {
            return Err(Error::DimensionMismatch {
                parameter: format!("{parameter}[{i}]"),
                expected: format!("{ncols} columns (as row 0)"),
                got: format!("{} columns", row.len()),
            });
        }
    }
    Ok(DMatrix::from_fn(nrows, ncols, |i, j| rows[i][j]))
}

fn check_square(parameter: &str, a: &DMatrix<f64>, n: usize) -> Result<()> {
    if a.nrows() != n || a.ncols() != n {
        return Err(Error::DimensionMismatch {
            parameter: parameter.into(),
            expected: format!("{n}×{n}"),
            got: format!("{}×{}", a.nrows(), a.ncols()),
        });
    }
    Ok(())
}

fn check_finite_matrix(parameter: &str, a: &DMatrix<f64>) -> Result<()> {
    let ncols = a.ncols();
    for i in 0..a.nrows() {
        for j in 0..ncols {
            if !a[(i, j)].is_finite() {
                return Err(Error::NonFinite {
                    parameter: parameter.into(),
                    index: i * ncols + j,
                });
            }
        }
    }
    Ok(())
}

fn check_symmetric(parameter: &str, a: &DMatrix<f64>) -> Result<()> {
    let scale = a.amax();
    let tol = SYMMETRY_RELATIVE_TOLERANCE * scale;
    for i in 0..a.nrows() {
        for j in (i + 1)..a.ncols() {
            if (a[(i, j)] - a[(j, i)]).abs() > tol {
                return Err(Error::NotSymmetric {
                    matrix: parameter.into(),
                    row: i,
                    col: j,
                });
            }
        }
    }
    Ok(())
}

/// Smallest and largest eigenvalue of a symmetric matrix.
fn eigen_range(a: &DMatrix<f64>) -> (f64, f64) {
    let eig = a.clone().symmetric_eigenvalues();
    let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
    let max = eig.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (min, max)
}

fn check_mass_positive_definite(mass: &DMatrix<f64>) -> Result<()> {
    let (min, max) = eigen_range(mass);
    if min <= 0.0 || mass.clone().cholesky().is_none() {
        let det = mass.determinant();
        return Err(Error::NotPositiveDefinite {
            matrix: "mass".into(),
            reason: format!(
                "smallest eigenvalue {min:.6e} ≤ 0 and determinant {det:.6e}: some motion would have \
                 zero or negative kinetic energy ½ q̇ᵀMq̇, so this is not a physical mass matrix \
                 (check the coupling terms)"
            ),
        });
    }
    // A numerically singular M passes Cholesky but makes L⁻¹KL⁻ᵀ meaningless.
    if min < 1e-12 * max {
        return Err(Error::NotPositiveDefinite {
            matrix: "mass".into(),
            reason: format!(
                "singular to working precision: eigenvalues range from {min:.3e} to {max:.3e} \
                 (ratio below 1e-12); a DOF without inertia must be condensed out"
            ),
        });
    }
    Ok(())
}

fn check_damping(damping: &Damping, n: usize) -> Result<()> {
    match damping {
        Damping::None => Ok(()),
        Damping::Matrix(c) => {
            check_square("damping", c, n)?;
            check_finite_matrix("damping", c)?;
            check_symmetric("damping", c)?;
            let (min, max) = eigen_range(c);
            // Eigenvalues of a PSD matrix computed in floating point can be
            // −ε·‖C‖; anything beyond 1e-10·‖C‖ is a genuine negative dashpot.
            if min < -1e-10 * max.abs().max(c.amax()) {
                return Err(Error::NotPositiveDefinite {
                    matrix: "damping".into(),
                    reason: format!(
                        "eigenvalue {min:.6e} < 0: a passive damper cannot add energy \
                         (the matrix must be positive semi-definite)"
                    ),
                });
            }
            Ok(())
        }
        Damping::Rayleigh { alpha_s1, beta_s } => {
            for (name, v) in [("alpha_s1", alpha_s1), ("beta_s", beta_s)] {
                if !v.is_finite() || *v < 0.0 {
                    return Err(Error::invalid(
                        name,
                        format!("Rayleigh coefficient must be finite and ≥ 0, got {v}"),
                    ));
                }
            }
            Ok(())
        }
        Damping::ModalRatios(ratios) => {
            if ratios.len() != n {
                return Err(Error::DimensionMismatch {
                    parameter: "damping_ratios".into(),
                    expected: format!("{n} ratios (one per mode)"),
                    got: format!("{}", ratios.len()),
                });
            }
            for (i, z) in ratios.iter().enumerate() {
                if !z.is_finite() || *z < 0.0 {
                    return Err(Error::invalid(
                        format!("damping_ratios[{i}]"),
                        format!("damping ratio must be finite and ≥ 0, got {z}"),
                    ));
                }
            }
            Ok(())
        }
    }
}
