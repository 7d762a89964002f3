//! Model templates: M, K (and damping) built from named physical parameters.
//!
//! | template | DOFs | source |
//! |---|---|---|
//! | `sdof` | x (m) | thesis eq. 1–3 |
//! | `elbow_2dof` | θ₁ forearm, θ₂ upper arm (rad) | thesis eq. 4.22, inertia corrected |
//! | `knee_double_pendulum` | θ₁ thigh, θ₂ calf–foot (rad) | thesis eq. 4.13' |
//! | `double_pendulum_equal_bars` | θ₁, θ₂ (rad) | thesis eq. 4.18, mass matrix corrected |
//! | `chain` | x₁ … xₙ (m) | masses in series on springs, base at the first spring |
//!
//! The JSON shape is `{"template": "<name>", "parameters": {…}}`; omitted
//! parameters take the defaults listed by [`template_schemas`] (subject A of
//! the thesis where the thesis gives a value; stated as *assumed* otherwise).
//! Unknown parameter names are rejected.

use nalgebra::DMatrix;

use nalgebra::Complex;

use super::frf::{BaseCoupling, FrfInput, complex_responses};
use super::{Damping, LinearModel};
use crate::units::STANDARD_GRAVITY_M_S2;
use crate::{Error, Result};

/// A parameter's default, as listed by the schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum ParameterValue {
    /// A number.
    Number(f64),
    /// A list of numbers (chain).
    Numbers(Vec<f64>),
    /// One of a closed set of words.
    Choice(&'static str),
}

/// One parameter of a template, for `GET /models/templates`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParameterSchema {
    /// JSON name.
    pub name: &'static str,
    /// Unit (`kg`, `m`, `N/m`, `N·m/rad`, `m/s²`, `1` for dimensionless, `choice`).
    pub unit: &'static str,
    /// What it is, with the thesis symbol.
    pub description: &'static str,
    /// Value used when omitted.
    pub default: ParameterValue,
    /// Allowed values of a `choice` parameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub choices: Option<&'static [&'static str]>,
    /// Whether `POST /models/fit` may fit it (each entry of a list, as
    /// `stiffnesses_n_m[0]`), from a start above 0 (the fit works on the logarithm
    /// of each parameter); constants (gravity) and choices are not fitted.
    pub fittable: bool,
}

/// A template's description, for `GET /models/templates`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TemplateSchema {
    /// Template name, as in `{"template": …}`.
    pub template: &'static str,
    /// What it models.
    pub description: &'static str,
    /// Equation and source.
    pub source: &'static str,
    /// The generalised coordinates, with units.
    pub dofs: &'static str,
    /// The generalised coordinates' names, DOF 0 first, as the default parameters
    /// build them (a chain has one per mass).
    pub coordinates: Vec<String>,
    /// The output a body sensor observes by default, for a fit to a measured
    /// transmissibility: the last DOF of a base-coupled template (a chain's tip),
    /// the first point of a moving ground (the knee); else the last DOF.
    pub output_dof: usize,
    /// The outputs of its transmissibility (`input: template_base`): its DOFs for
    /// a base spring, its observed points for a moving ground; empty without.
    pub transmissibility_outputs: Vec<String>,
    /// How its mode shapes are drawn.
    pub drawing: Drawing,
    /// The named excitations (`input: {"excitation": {"name"}}`).
    pub excitations: Vec<&'static str>,
    /// The parameters.
    pub parameters: Vec<ParameterSchema>,
}

/// How a template's mode shapes are drawn.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Drawing {
    /// Masses moving along a line, DOF i the displacement of mass i.
    Translation,
    /// Two segments in series from a pivot, each turning by its DOF (absolute
    /// angles), proximal segment first.
    Pendulum {
        /// The parameters holding the proximal and distal segment's length, m.
        lengths: [&'static str; 2],
        /// The DOF of the proximal and of the distal segment.
        dofs: [usize; 2],
        /// Each segment's direction at rest, degrees from the forward horizontal,
        /// counter-clockwise (−90: hanging down).
        rest_angles_deg: [f64; 2],
        /// The sense of each segment's coordinate: +1 counter-clockwise, −1
        /// clockwise (the elbow's torsion bar twists by θ₁ + θ₂, K₁₂ = +k₃: its two
        /// angles turn opposite ways).
        senses: [f64; 2],
    },
}

/// A named excitation pattern a template knows (e.g. the drill force at the hand).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NamedExcitation {
    /// Name, e.g. `hand_force`.
    pub name: &'static str,
    /// Generalised force per unit physical input (N·m per N for a lever arm).
    pub force: Vec<f64>,
}

/// A built model with what the template knows about it.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltModel {
    /// The validated model.
    pub model: LinearModel,
    /// Names of the DOFs with units, e.g. `theta1_rad`.
    pub dof_names: Vec<String>,
    /// The base connection, for transmissibility and base excitation (SDOF, chain).
    pub base: Option<BaseCoupling>,
    /// Named force patterns (elbow, knee).
    pub excitations: Vec<NamedExcitation>,
    /// The ground the springs stand on moving (knee), for transmissibility.
    pub ground: Option<GroundMotion>,
}

/// The ground under a template's springs moving transversely by u: every spring's
/// ground end moves with it, so u enters as the generalised force `Q = q u` (the
/// springs' stiffness times their lever on each coordinate), and the body's motion
/// is observed at named points, each a linear combination of the coordinates.
///
/// ```text
/// V = ½ Σ kₛ (cₛᵀθ − u)²   ⇒   K = Σ kₛ cₛ cₛᵀ,   q = Σ kₛ cₛ
/// X(ω) = (K − ω²M + iωC)⁻¹ q U,   T_point(ω) = pᵀ X / U      (dimensionless)
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GroundMotion {
    /// q: generalised force per metre of ground motion, per DOF.
    pub force_per_m: Vec<f64>,
    /// The observed points: name and displacement per unit of each coordinate (m).
    pub points: Vec<(&'static str, Vec<f64>)>,
}

impl BuiltModel {
    /// The outputs of the template's base transmissibility: its DOFs for a base
    /// spring (sdof, chain), its observed points for a moving ground (knee); none
    /// without either.
    pub fn transmissibility_outputs(&self) -> Vec<String> {
        match (&self.base, &self.ground) {
            (Some(_), _) => self.dof_names.clone(),
            (None, Some(g)) => g.points.iter().map(|(n, _)| (*n).to_string()).collect(),
            (None, None) => Vec::new(),
        }
    }

    /// The base transmissibility, output over base (or ground) displacement, at
    /// each frequency and output ([`Self::transmissibility_outputs`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`input`) when the template has neither a base
    /// nor a moving ground; the FRF's errors.
    pub fn transmissibility(&self, frequencies_hz: &[f64]) -> Result<Vec<Vec<Complex<f64>>>> {
        match (&self.base, &self.ground) {
            (Some(base), _) => {
                Ok(
                    complex_responses(&self.model, frequencies_hz, &FrfInput::Base(*base))?
                        .into_iter()
                        .map(|x| x.iter().copied().collect())
                        .collect(),
                )
            }
            (None, Some(ground)) => {
                let x = complex_responses(
                    &self.model,
                    frequencies_hz,
                    &FrfInput::ForcePattern {
                        force: ground.force_per_m.clone(),
                    },
                )?;
                Ok(x.iter()
                    .map(|x| {
                        ground
                            .points
                            .iter()
                            .map(|(_, p)| p.iter().zip(x.iter()).map(|(w, v)| v * *w).sum())
                            .collect()
                    })
                    .collect())
            }
            (None, None) => Err(Error::invalid(
                "input",
                "this template has no base coupling nor moving ground: it gives no transmissibility",
            )),
        }
    }
}

macro_rules! scalar_parameters {
    (
        $(#[$meta:meta])*
        $name:ident {
            $( $(#[doc = $doc:literal])+ $field:ident : $unit:literal = $default:expr, )+
        }
        $( extra { $( $(#[doc = $xdoc:literal])+ $xfield:ident : $xty:ty = $xdefault:expr, )+ } )?
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $( $(#[doc = $doc])+ #[doc = concat!("\n\nUnit: ", $unit, ".")] pub $field: f64, )+
            $( $( $(#[doc = $xdoc])+ pub $xfield: $xty, )+ )?
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )+ $( $( $xfield: $xdefault, )+ )? }
            }
        }

        impl $name {
            /// The numeric parameters: name, unit, description, default.
            pub fn scalar_schema() -> Vec<ParameterSchema> {
                vec![ $( ParameterSchema {
                    name: stringify!($field),
                    unit: $unit,
                    description: concat!($($doc),+).trim_ascii(),
                    default: ParameterValue::Number($default),
                    choices: None,
                    fittable: !matches!(stringify!($field), "gravity_m_s2"),
                }, )+ ]
            }

            /// The value of a numeric parameter by name.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name { $( stringify!($field) => Some(self.$field), )+ _ => None }
            }

            /// Sets a numeric parameter by name; false if there is none of that name.
            pub fn set(&mut self, name: &str, value: f64) -> bool {
                match name { $( stringify!($field) => { self.$field = value; true } )+ _ => false }
            }

            fn check_finite(&self) -> Result<()> {
                $( if !self.$field.is_finite() {
                    return Err(Error::invalid(stringify!($field), format!("must be finite, got {}", self.$field)));
                } )+
                Ok(())
            }
        }
    };
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be > 0, got {v}")))
    }
}

fn non_negative(name: &str, v: f64) -> Result<()> {
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be ≥ 0, got {v}")))
    }
}

fn uniform_damping(damping_ratio: f64, n: usize) -> Result<Damping> {
    non_negative("damping_ratio", damping_ratio)?;
    Ok(if damping_ratio > 0.0 {
        Damping::ModalRatios(vec![damping_ratio; n])
    } else {
        Damping::None
    })
}

fn sym2(a11: f64, a12: f64, a22: f64) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[a11, a12, a12, a22])
}

scalar_parameters! {
    /// Single DOF: m ẍ + c ẋ + k x = F(t), base at the spring and dashpot.
    ///
    /// ```text
    /// M = [m],  K = [k],  C = [c];   p = √(k/m),  ζ = c / (2√(km))
    /// ```
    SdofParameters {
        /// Mass m.
        mass_kg: "kg" = 1.0,
        /// Spring k (to the base).
        stiffness_n_m: "N/m" = 1000.0,
        /// Viscous dashpot c (to the base, parallel to k).
        damping_n_s_m: "N·s/m" = 0.0,
    }
}

impl SdofParameters {
    /// Builds the model; the base couples through k and c on DOF 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming a non-finite, non-positive mass or negative k, c.
    pub fn build(&self) -> Result<BuiltModel> {
        self.check_finite()?;
        positive("mass_kg", self.mass_kg)?;
        non_negative("stiffness_n_m", self.stiffness_n_m)?;
        non_negative("damping_n_s_m", self.damping_n_s_m)?;
        let damping = if self.damping_n_s_m > 0.0 {
            Damping::Matrix(DMatrix::from_element(1, 1, self.damping_n_s_m))
        } else {
            Damping::None
        };
        let model = LinearModel::new(
            DMatrix::from_element(1, 1, self.mass_kg),
            DMatrix::from_element(1, 1, self.stiffness_n_m),
            damping,
        )?;
        Ok(BuiltModel {
            model,
            dof_names: vec!["x_m".into()],
            base: Some(BaseCoupling {
                dof: 0,
                stiffness_n_m: self.stiffness_n_m,
                damping_n_s_m: self.damping_n_s_m,
            }),
            excitations: vec![NamedExcitation {
                name: "force",
                force: vec![1.0],
            }],
            ground: None,
        })
    }
}

scalar_parameters! {
    /// Elbow, 2 DOF (thesis eq. 4.22): two cylinders joined at the elbow by a
    /// torsion bar k₃, springs k₁ (lever l₁) and k₂ (lever l₂); segment 1 carries
    /// the drill force F₁ at the hand (lever l₁), so it is read as the forearm;
    /// segment 2 carries the shoulder moment M₂, the upper arm.
    ///
    /// ```text
    /// Iᵢ = mᵢ (3rᵢ² + lᵢ²)/12 + mᵢ (lᵢ/2)²          cylinder about its end (the abstract's
    ///                                                printed form lost the 1/12)
    /// M = diag(I₁, I₂)
    /// K = | k₁l₁² + k₃    k₃                        |
    ///     | k₃            −m₂ g l₂/2 + k₂l₂² + k₃   |
    /// F = (F₁ l₁, M₂) sin ωt
    /// ```
    ElbowParameters {
        /// Forearm mass m₁ (subject A, thesis Table 1).
        forearm_mass_kg: "kg" = 1.87,
        /// Forearm length l₁, elbow to hand (subject A).
        forearm_length_m: "m" = 0.24,
        /// Forearm cylinder radius r₁ (assumed; not given in the thesis).
        forearm_radius_m: "m" = 0.04,
        /// Upper-arm mass m₂ (subject A).
        upper_arm_mass_kg: "kg" = 2.80,
        /// Upper-arm length l₂ (subject A).
        upper_arm_length_m: "m" = 0.32,
        /// Upper-arm cylinder radius r₂ (assumed).
        upper_arm_radius_m: "m" = 0.045,
        /// Spring k₁ at the forearm's end (assumed).
        forearm_spring_n_m: "N/m" = 100.0,
        /// Spring k₂ at the upper arm's end (assumed).
        upper_arm_spring_n_m: "N/m" = 100.0,
        /// Elbow torsion bar k₃ (assumed).
        elbow_torsion_stiffness_n_m_rad: "N·m/rad" = 10.0,
        /// Gravity g.
        gravity_m_s2: "m/s²" = STANDARD_GRAVITY_M_S2,
        /// Modal damping ratio ζ applied to every mode (0 = undamped; not given in the thesis).
        damping_ratio: "1" = 0.0,
    }
}

/// Moment of inertia of a solid cylinder about a transverse axis through its end.
///
/// ```text
/// I = m (3r² + l²)/12 + m (l/2)²          kg·m²
/// ```
///
/// Parallel-axis theorem on the centroidal inertia m(3r² + l²)/12 (any
/// mechanics handbook); the thesis abstract prints m[3r² + l² + (l/2)²].
pub fn cylinder_inertia_about_end(mass_kg: f64, radius_m: f64, length_m: f64) -> f64 {
    mass_kg * (3.0 * radius_m * radius_m + length_m * length_m) / 12.0
        + mass_kg * (length_m / 2.0).powi(2)
}

impl ElbowParameters {
    /// Builds eq. 4.22 with the corrected inertia.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming a non-positive mass, length or radius, or a negative spring.
    pub fn build(&self) -> Result<BuiltModel> {
        self.check_finite()?;
        for (name, v) in [
            ("forearm_mass_kg", self.forearm_mass_kg),
            ("forearm_length_m", self.forearm_length_m),
            ("forearm_radius_m", self.forearm_radius_m),
            ("upper_arm_mass_kg", self.upper_arm_mass_kg),
            ("upper_arm_length_m", self.upper_arm_length_m),
            ("upper_arm_radius_m", self.upper_arm_radius_m),
        ] {
            positive(name, v)?;
        }
        for (name, v) in [
            ("forearm_spring_n_m", self.forearm_spring_n_m),
            ("upper_arm_spring_n_m", self.upper_arm_spring_n_m),
            (
                "elbow_torsion_stiffness_n_m_rad",
                self.elbow_torsion_stiffness_n_m_rad,
            ),
            ("gravity_m_s2", self.gravity_m_s2),
        ] {
            non_negative(name, v)?;
        }
        let (m1, l1, r1) = (
            self.forearm_mass_kg,
            self.forearm_length_m,
            self.forearm_radius_m,
        );
        let (m2, l2, r2) = (
            self.upper_arm_mass_kg,
            self.upper_arm_length_m,
            self.upper_arm_radius_m,
        );
        let (k1, k2, k3, g) = (
            self.forearm_spring_n_m,
            self.upper_arm_spring_n_m,
            self.elbow_torsion_stiffness_n_m_rad,
            self.gravity_m_s2,
        );
        let mass = sym2(
            cylinder_inertia_about_end(m1, r1, l1),
            0.0,
            cylinder_inertia_about_end(m2, r2, l2),
        );
        let stiffness = sym2(
            k1 * l1 * l1 + k3,
            k3,
            -m2 * g * l2 / 2.0 + k2 * l2 * l2 + k3,
        );
        let model = LinearModel::new(mass, stiffness, uniform_damping(self.damping_ratio, 2)?)?;
        Ok(BuiltModel {
            model,
            dof_names: vec!["theta1_forearm_rad".into(), "theta2_upper_arm_rad".into()],
            base: None,
            excitations: vec![
                NamedExcitation {
                    name: "hand_force",
                    force: vec![l1, 0.0],
                },
                NamedExcitation {
                    name: "shoulder_moment",
                    force: vec![0.0, 1.0],
                },
            ],
            ground: None,
        })
    }
}

scalar_parameters! {
    /// Knee, double physical pendulum (thesis eq. 4.13'): thigh (m₁, l₁, CG at a₁)
    /// and calf–foot (m₂, l₂, CG at a₂), a pair of springs k₁ on the thigh and k₂
    /// on the calf (hence the factors 2).
    ///
    /// ```text
    /// M = | m₁l₁²/3 + m₂l₁²    m₂l₁a₂           |
    ///     | m₂l₁a₂             m₂l₂²/12 + m₂a₂² |
    /// K = | m₁ga₁ + m₂gl₁ + 2k₁a₁² + 2k₂l₁²    2k₂l₁a₂        |
    ///     | 2k₂l₁a₂                            m₂ga₂ + 2k₂a₂² |
    /// F = (F₀₁ a, F₀₂ l₂) sin ωt
    /// ```
    KneeParameters {
        /// Thigh mass m₁ (subject A, thesis Table 2).
        thigh_mass_kg: "kg" = 10.5,
        /// Thigh length l₁ (subject A).
        thigh_length_m: "m" = 0.50,
        /// Thigh CG distance a₁ from the hip (subject A).
        thigh_cg_m: "m" = 0.216,
        /// Calf–foot mass m₂ (subject A).
        calf_mass_kg: "kg" = 5.61,
        /// Calf length l₂ (subject A).
        calf_length_m: "m" = 0.47,
        /// Calf CG distance a₂ from the knee (subject A).
        calf_cg_m: "m" = 0.238,
        /// Each of the pair of thigh springs k₁ (assumed; not given in the thesis).
        thigh_spring_n_m: "N/m" = 1000.0,
        /// Each of the pair of calf springs k₂ (assumed).
        calf_spring_n_m: "N/m" = 1000.0,
        /// Gravity g.
        gravity_m_s2: "m/s²" = STANDARD_GRAVITY_M_S2,
        /// Modal damping ratio ζ applied to every mode (0 = undamped).
        damping_ratio: "1" = 0.0,
    }
}

impl KneeParameters {
    /// Builds eq. 4.13'.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming a non-positive mass or length, a CG
    /// outside its segment, or a negative spring.
    pub fn build(&self) -> Result<BuiltModel> {
        self.check_finite()?;
        let (m1, l1, a1) = (self.thigh_mass_kg, self.thigh_length_m, self.thigh_cg_m);
        let (m2, l2, a2) = (self.calf_mass_kg, self.calf_length_m, self.calf_cg_m);
        let (k1, k2, g) = (
            self.thigh_spring_n_m,
            self.calf_spring_n_m,
            self.gravity_m_s2,
        );
        for (name, v) in [
            ("thigh_mass_kg", m1),
            ("thigh_length_m", l1),
            ("calf_mass_kg", m2),
            ("calf_length_m", l2),
        ] {
            positive(name, v)?;
        }
        for (name, a, l) in [("thigh_cg_m", a1, l1), ("calf_cg_m", a2, l2)] {
            if !(a > 0.0 && a <= l) {
                return Err(Error::invalid(
                    name,
                    format!("CG must lie on the segment, 0 < a ≤ {l} m, got {a}"),
                ));
            }
        }
        for (name, v) in [
            ("thigh_spring_n_m", k1),
            ("calf_spring_n_m", k2),
            ("gravity_m_s2", g),
        ] {
            non_negative(name, v)?;
        }
        let mass = sym2(
            m1 * l1 * l1 / 3.0 + m2 * l1 * l1,
            m2 * l1 * a2,
            m2 * l2 * l2 / 12.0 + m2 * a2 * a2,
        );
        let stiffness = sym2(
            m1 * g * a1 + m2 * g * l1 + 2.0 * k1 * a1 * a1 + 2.0 * k2 * l1 * l1,
            2.0 * k2 * l1 * a2,
            m2 * g * a2 + 2.0 * k2 * a2 * a2,
        );
        let model = LinearModel::new(mass, stiffness, uniform_damping(self.damping_ratio, 2)?)?;
        Ok(BuiltModel {
            model,
            dof_names: vec!["theta1_thigh_rad".into(), "theta2_calf_rad".into()],
            base: None,
            excitations: vec![
                NamedExcitation {
                    name: "calf_force",
                    force: vec![0.0, l2],
                },
                // The thesis's lever "a" of F₀₁ is not defined; the thigh CG is assumed.
                NamedExcitation {
                    name: "thigh_force_at_cg",
                    force: vec![a1, 0.0],
                },
            ],
            // The springs stand on the ground: a pair at the thigh's CG (a₁θ₁), a pair
            // at the calf's (l₁θ₁ + a₂θ₂); the ground moving carries their ends. The
            // knee is the thigh's end (l₁θ₁), the ankle the calf's (l₁θ₁ + l₂θ₂).
            ground: Some(GroundMotion {
                force_per_m: vec![2.0 * k1 * a1 + 2.0 * k2 * l1, 2.0 * k2 * a2],
                points: vec![("knee_m", vec![l1, 0.0]), ("ankle_m", vec![l1, l2])],
            }),
        })
    }
}

/// Hanging (gravity restoring) or inverted (gravity destabilising) pendulum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    /// Below the pivot: gravity terms positive.
    #[default]
    Hanging,
    /// Above the pivot: gravity terms negative; unstable when the springs are weak.
    Inverted,
}

scalar_parameters! {
    /// Double pendulum of two equal uniform bars (thesis eq. 4.18), mass m and
    /// length l each, springs k. The thesis prints M₁₂ = ml², which makes M
    /// indefinite (det = −5/9 m²l⁴); the kinetic energy of two bars gives ½ml²:
    ///
    /// ```text
    /// M = | 4/3 ml²   ½ ml² |          det M = 7/36 m²l⁴ > 0
    ///     | ½ ml²     ⅓ ml² |
    /// K = | ½(3s mgl + kl²)   kl²/4           |     s = +1 hanging, −1 inverted
    ///     | kl²/4             ½(s mgl + ½kl²) |
    /// ```
    DoublePendulumParameters {
        /// Mass of each bar m.
        mass_kg: "kg" = 1.0,
        /// Length of each bar l.
        length_m: "m" = 0.5,
        /// Spring constant k.
        spring_n_m: "N/m" = 100.0,
        /// Gravity g.
        gravity_m_s2: "m/s²" = STANDARD_GRAVITY_M_S2,
        /// Modal damping ratio ζ applied to every mode (0 = undamped).
        damping_ratio: "1" = 0.0,
    }
    extra {
        /// `hanging` (default) or `inverted` (negative gravity terms).
        orientation: Orientation = Orientation::Hanging,
    }
}

impl DoublePendulumParameters {
    /// Builds eq. 4.18 with the corrected mass matrix.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming a non-positive mass or length or a negative spring.
    pub fn build(&self) -> Result<BuiltModel> {
        self.check_finite()?;
        positive("mass_kg", self.mass_kg)?;
        positive("length_m", self.length_m)?;
        non_negative("spring_n_m", self.spring_n_m)?;
        non_negative("gravity_m_s2", self.gravity_m_s2)?;
        let (m, l, k) = (self.mass_kg, self.length_m, self.spring_n_m);
        let s = match self.orientation {
            Orientation::Hanging => 1.0,
            Orientation::Inverted => -1.0,
        };
        let mgl = m * self.gravity_m_s2 * l;
        let ml2 = m * l * l;
        let mass = sym2(4.0 / 3.0 * ml2, 0.5 * ml2, ml2 / 3.0);
        let stiffness = sym2(
            0.5 * (3.0 * s * mgl + k * l * l),
            k * l * l / 4.0,
            0.5 * (s * mgl + 0.5 * k * l * l),
        );
        let model = LinearModel::new(mass, stiffness, uniform_damping(self.damping_ratio, 2)?)?;
        Ok(BuiltModel {
            model,
            dof_names: vec!["theta1_rad".into(), "theta2_rad".into()],
            base: None,
            excitations: Vec::new(),
            ground: None,
        })
    }
}

/// Largest chain accepted (the eigen-solve is O(n³)).
pub const MAX_CHAIN_MASSES: usize = 2000;

/// Masses in series: spring i (and dashpot i) joins mass i−1 to mass i, spring 0
/// joins mass 0 to the base.
///
/// ```text
/// Kᵢᵢ = kᵢ + kᵢ₊₁ (kₙ = 0),  Kᵢ,ᵢ₊₁ = Kᵢ₊₁,ᵢ = −kᵢ₊₁;  C likewise from cᵢ;  M = diag(mᵢ)
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChainParameters {
    /// Masses mᵢ, kg (each > 0; 1 … 2000 of them).
    pub masses_kg: Vec<f64>,
    /// Springs kᵢ, N/m (each ≥ 0), as many as masses; k₀ is the base spring.
    pub stiffnesses_n_m: Vec<f64>,
    /// Dashpots cᵢ, N·s/m, parallel to the springs; empty = undamped.
    pub dampers_n_s_m: Vec<f64>,
}

impl Default for ChainParameters {
    fn default() -> Self {
        Self::uniform(2, 1.0, 1000.0)
    }
}

impl ChainParameters {
    /// n equal masses and springs, undamped.
    pub fn uniform(n: usize, mass_kg: f64, stiffness_n_m: f64) -> Self {
        Self {
            masses_kg: vec![mass_kg; n],
            stiffnesses_n_m: vec![stiffness_n_m; n],
            dampers_n_s_m: Vec::new(),
        }
    }

    /// The parameter schema.
    pub fn schema() -> Vec<ParameterSchema> {
        let d = Self::default();
        vec![
            ParameterSchema {
                name: "masses_kg",
                unit: "kg",
                description: "Masses m₀ … mₙ₋₁, base to tip (each > 0, at most 2000).",
                default: ParameterValue::Numbers(d.masses_kg),
                choices: None,
                fittable: true,
            },
            ParameterSchema {
                name: "stiffnesses_n_m",
                unit: "N/m",
                description: "Springs k₀ … kₙ₋₁; kᵢ joins mass i−1 to mass i, k₀ joins mass 0 to the base.",
                default: ParameterValue::Numbers(d.stiffnesses_n_m),
                choices: None,
                fittable: true,
            },
            ParameterSchema {
                name: "dampers_n_s_m",
                unit: "N·s/m",
                description: "Dashpots c₀ … cₙ₋₁ parallel to the springs; empty means undamped.",
                default: ParameterValue::Numbers(d.dampers_n_s_m),
                choices: None,
                fittable: true,
            },
        ]
    }

    /// Builds the chain; the base couples through k₀ and c₀ on DOF 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] / [`Error::DimensionMismatch`] naming the offending list or entry.
    pub fn build(&self) -> Result<BuiltModel> {
        let n = self.masses_kg.len();
        if n == 0 || n > MAX_CHAIN_MASSES {
            return Err(Error::invalid(
                "masses_kg",
                format!("needs 1 … {MAX_CHAIN_MASSES} masses, got {n}"),
            ));
        }
        let lists = [
            ("stiffnesses_n_m", &self.stiffnesses_n_m),
            ("dampers_n_s_m", &self.dampers_n_s_m),
        ];
        for (name, list) in lists {
            if list.len() != n && !(name == "dampers_n_s_m" && list.is_empty()) {
                return Err(Error::DimensionMismatch {
                    parameter: name.into(),
                    expected: format!("{n} entries (one per mass)"),
                    got: format!("{}", list.len()),
                });
            }
        }
        for (i, m) in self.masses_kg.iter().enumerate() {
            if !m.is_finite() || *m <= 0.0 {
                return Err(Error::invalid(
                    format!("masses_kg[{i}]"),
                    format!("must be finite and > 0, got {m}"),
                ));
            }
        }
        for (name, list) in lists {
            for (i, v) in list.iter().enumerate() {
                if !v.is_finite() || *v < 0.0 {
                    return Err(Error::invalid(
                        format!("{name}[{i}]"),
                        format!("must be finite and ≥ 0, got {v}"),
                    ));
                }
            }
        }
        let banded = |values: &[f64]| {
            let mut a = DMatrix::zeros(n, n);
            for i in 0..n {
                a[(i, i)] += values[i];
                if i + 1 < n {
                    a[(i, i)] += values[i + 1];
                    a[(i, i + 1)] = -values[i + 1];
                    a[(i + 1, i)] = -values[i + 1];
                }
            }
            a
        };
        let damping = if self.dampers_n_s_m.iter().any(|c| *c > 0.0) {
            Damping::Matrix(banded(&self.dampers_n_s_m))
        } else {
            Damping::None
        };
        let model = LinearModel::new(
            DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&self.masses_kg)),
            banded(&self.stiffnesses_n_m),
            damping,
        )?;
        Ok(BuiltModel {
            model,
            dof_names: (0..n).map(|i| format!("x{}_m", i + 1)).collect(),
            base: Some(BaseCoupling {
                dof: 0,
                stiffness_n_m: self.stiffnesses_n_m[0],
                damping_n_s_m: self.dampers_n_s_m.first().copied().unwrap_or(0.0),
            }),
            excitations: Vec::new(),
            ground: None,
        })
    }

    fn entry(&mut self, name: &str) -> Option<&mut f64> {
        let (list, index) = name.strip_suffix(']')?.split_once('[')?;
        let index: usize = index.parse().ok()?;
        match list {
            "masses_kg" => self.masses_kg.get_mut(index),
            "stiffnesses_n_m" => self.stiffnesses_n_m.get_mut(index),
            "dampers_n_s_m" => {
                // Fitting a dashpot of an undamped chain starts from zeros.
                if self.dampers_n_s_m.is_empty() {
                    self.dampers_n_s_m = vec![0.0; self.masses_kg.len()];
                }
                self.dampers_n_s_m.get_mut(index)
            }
            _ => None,
        }
    }
}

/// A template and its parameters: `{"template": "<name>", "parameters": {…}}`.
///
/// `parameters` is required (`{}` takes every default); unknown names are rejected.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "template", content = "parameters", rename_all = "snake_case")]
pub enum TemplateSpec {
    /// Single DOF.
    Sdof(SdofParameters),
    /// Elbow 2-DOF, eq. 4.22.
    #[serde(rename = "elbow_2dof")]
    Elbow2Dof(ElbowParameters),
    /// Knee double physical pendulum, eq. 4.13'.
    KneeDoublePendulum(KneeParameters),
    /// Double pendulum of two equal bars, eq. 4.18 corrected.
    DoublePendulumEqualBars(DoublePendulumParameters),
    /// Masses and springs in series.
    Chain(ChainParameters),
}

impl TemplateSpec {
    /// Builds M, K, damping and what the template knows (DOF names, base, excitations).
    ///
    /// # Errors
    /// The template's validation errors, naming the parameter.
    pub fn build(&self) -> Result<BuiltModel> {
        match self {
            Self::Sdof(p) => p.build(),
            Self::Elbow2Dof(p) => p.build(),
            Self::KneeDoublePendulum(p) => p.build(),
            Self::DoublePendulumEqualBars(p) => p.build(),
            Self::Chain(p) => p.build(),
        }
    }

    /// The template's name, as in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Sdof(_) => "sdof",
            Self::Elbow2Dof(_) => "elbow_2dof",
            Self::KneeDoublePendulum(_) => "knee_double_pendulum",
            Self::DoublePendulumEqualBars(_) => "double_pendulum_equal_bars",
            Self::Chain(_) => "chain",
        }
    }

    /// A numeric parameter by name (`stiffnesses_n_m[2]` for chain entries).
    pub fn get(&self, name: &str) -> Option<f64> {
        match self {
            Self::Sdof(p) => p.get(name),
            Self::Elbow2Dof(p) => p.get(name),
            Self::KneeDoublePendulum(p) => p.get(name),
            Self::DoublePendulumEqualBars(p) => p.get(name),
            Self::Chain(p) => p.clone().entry(name).map(|v| *v),
        }
    }

    /// Sets a numeric parameter by name.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `name` when the template has no such parameter.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let found = match self {
            Self::Sdof(p) => p.set(name, value),
            Self::Elbow2Dof(p) => p.set(name, value),
            Self::KneeDoublePendulum(p) => p.set(name, value),
            Self::DoublePendulumEqualBars(p) => p.set(name, value),
            Self::Chain(p) => p.entry(name).map(|v| *v = value).is_some(),
        };
        if found {
            Ok(())
        } else {
            Err(Error::invalid(
                name,
                format!(
                    "template `{}` has no numeric parameter of this name",
                    self.name()
                ),
            ))
        }
    }
}

/// Every template with its parameters, units, descriptions and defaults, for
/// `GET /models/templates`.
pub fn template_schemas() -> Vec<TemplateSchema> {
    let mut pendulum = DoublePendulumParameters::scalar_schema();
    pendulum.push(ParameterSchema {
        name: "orientation",
        unit: "choice",
        description: "`hanging` (gravity restoring) or `inverted` (gravity terms negative; unstable with weak springs).",
        default: ParameterValue::Choice("hanging"),
        choices: Some(&["hanging", "inverted"]),
        fittable: false,
    });
    vec![
        described(
            TemplateSpec::Sdof(SdofParameters::default()),
            "Single mass on a spring and dashpot to the base.",
            "thesis eq. 1–3: m q̈ + c q̇ + k q = H sin(ωt + δ)",
            "x_m: displacement of the mass, m",
            Drawing::Translation,
            SdofParameters::scalar_schema(),
        ),
        described(
            TemplateSpec::Elbow2Dof(ElbowParameters::default()),
            "Forearm and upper arm as cylinders joined by a torsion bar; drill force at the hand.",
            "thesis eq. 4.22, with the cylinder inertia I = m(3r² + l²)/12 + m(l/2)² (the abstract lost 1/12)",
            "theta1_forearm_rad, theta2_upper_arm_rad: segment rotations, rad",
            // The upper arm hangs from the shoulder, the forearm points forward (90°).
            Drawing::Pendulum {
                lengths: ["upper_arm_length_m", "forearm_length_m"],
                dofs: [1, 0],
                rest_angles_deg: [-90.0, 0.0],
                senses: [-1.0, 1.0],
            },
            ElbowParameters::scalar_schema(),
        ),
        described(
            TemplateSpec::KneeDoublePendulum(KneeParameters::default()),
            "Thigh and calf–foot as a double physical pendulum with two pairs of springs.",
            "thesis eq. 4.13'",
            "theta1_thigh_rad, theta2_calf_rad: segment rotations, rad",
            Drawing::Pendulum {
                lengths: ["thigh_length_m", "calf_length_m"],
                dofs: [0, 1],
                rest_angles_deg: [-90.0, -90.0],
                senses: [1.0, 1.0],
            },
            KneeParameters::scalar_schema(),
        ),
        described(
            TemplateSpec::DoublePendulumEqualBars(DoublePendulumParameters::default()),
            "Two equal uniform bars with springs; hanging or inverted.",
            "thesis eq. 4.18 with the coupling mass ½ml² (the printed ml² is not positive definite)",
            "theta1_rad, theta2_rad: bar rotations, rad",
            Drawing::Pendulum {
                lengths: ["length_m", "length_m"],
                dofs: [0, 1],
                rest_angles_deg: [-90.0, -90.0],
                senses: [1.0, 1.0],
            },
            pendulum,
        ),
        described(
            TemplateSpec::Chain(ChainParameters::default()),
            "n masses in series on springs (and dashpots), the first spring to the base.",
            "lumped-mass chain, e.g. Chopra §9.2",
            "x1_m … xn_m: mass displacements, m",
            Drawing::Translation,
            ChainParameters::schema(),
        ),
    ]
}

/// A template's schema, with what its default parameters build: the coordinates,
/// the observed output, the transmissibility's outputs and the excitations.
fn described(
    spec: TemplateSpec,
    description: &'static str,
    source: &'static str,
    dofs: &'static str,
    drawing: Drawing,
    parameters: Vec<ParameterSchema>,
) -> TemplateSchema {
    let built = spec
        .build()
        .expect("every template's default parameters build");
    TemplateSchema {
        template: spec.name(),
        description,
        source,
        dofs,
        output_dof: match (&built.base, &built.ground) {
            (None, Some(_)) => 0,
            _ => built.dof_names.len().saturating_sub(1),
        },
        transmissibility_outputs: built.transmissibility_outputs(),
        coordinates: built.dof_names,
        drawing,
        excitations: built.excitations.iter().map(|e| e.name).collect(),
        parameters,
    }
}
