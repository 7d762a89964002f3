//! Linear prediction of a quantised column, as in FLAC: the fixed polynomial
//! predictors and integer LPC, the encoder's choice between them, and the
//! decoder's exact inverse.

use super::varint::{VarintReader, unzigzag, zigzag};
use super::{CodecError, MAX_QUANTISED};

/// How one column is predicted (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PredictorKind {
    /// Fixed polynomial predictor of order 0, 1 or 2.
    Fixed {
        /// The order.
        order: u8,
    },
    /// Linear prediction with `order` quantised coefficients stored in the payload.
    Lpc {
        /// Number of coefficients, 1 ..= [`MAX_LPC_ORDER`].
        order: u8,
    },
}

impl PredictorKind {
    /// The header byte: 0, 1, 2 for a fixed order; 0x80 | p for LPC of order p.
    pub(super) fn header_byte(self) -> u8 {
        match self {
            Self::Fixed { order } => order,
            Self::Lpc { order } => LPC_FLAG | order,
        }
    }

    pub(super) fn from_header_byte(byte: u8) -> Option<Self> {
        match byte {
            0..=2 => Some(Self::Fixed { order: byte }),
            _ if byte & LPC_FLAG != 0 => {
                let order = byte & !LPC_FLAG;
                (1..=MAX_LPC_ORDER as u8)
                    .contains(&order)
                    .then_some(Self::Lpc { order })
            }
            _ => None,
        }
    }
}

/// Highest LPC order a chunk may use.
pub const MAX_LPC_ORDER: usize = 32;
/// Header flag of an LPC predictor byte; the low bits are the order.
const LPC_FLAG: u8 = 0x80;
/// Fractional bits of the quantised LPC coefficients the encoder writes.
const LPC_SHIFT: u8 = 14;
/// Largest shift and |coefficient| a decoder accepts.
const MAX_LPC_SHIFT: u64 = 30;
const MAX_LPC_COEFFICIENT: i64 = 1 << 20;
/// LPC orders the encoder tries.
const LPC_ORDERS: [usize; 3] = [4, 8, 16];
/// The encoder tries LPC only when every |q| is below this, which keeps
/// Σ c·q inside i64 (2^20 · 2^31 · 32 = 2^56).
const LPC_INPUT_LIMIT: i64 = 1 << 31;

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Predictor {
    Fixed(u8),
    Lpc { coefficients: Vec<i64>, shift: u8 },
}

impl Predictor {
    pub(super) fn kind(&self) -> PredictorKind {
        match self {
            Predictor::Fixed(order) => PredictorKind::Fixed { order: *order },
            // Orders are at most MAX_LPC_ORDER (32), so they fit in a byte.
            Predictor::Lpc { coefficients, .. } => PredictorKind::Lpc {
                order: coefficients.len() as u8,
            },
        }
    }

    /// Residuals of `q` into `out`. Fixed: the polynomial differences, lower
    /// orders at the start. LPC: `q[i] − ⌊Σ c_j q[i−1−j] / 2^shift⌋` for
    /// i ≥ order, first differences before. Inputs are bounded (2^50 fixed,
    /// 2^31 LPC), so nothing overflows.
    pub(super) fn residuals(&self, q: &[i64], out: &mut Vec<i64>) {
        out.clear();
        match self {
            Predictor::Fixed(order) => out.extend((0..q.len()).map(|i| match (order, i) {
                (0, _) | (_, 0) => q[i],
                (1, _) | (_, 1) => q[i] - q[i - 1],
                _ => q[i] - 2 * q[i - 1] + q[i - 2],
            })),
            Predictor::Lpc {
                coefficients,
                shift,
            } => {
                let p = coefficients.len();
                for i in 0..q.len() {
                    let r = if i == 0 {
                        q[0]
                    } else if i < p {
                        q[i] - q[i - 1]
                    } else {
                        let sum: i64 = coefficients
                            .iter()
                            .zip(q[i - p..i].iter().rev())
                            .map(|(c, v)| c * v)
                            .sum();
                        q[i] - (sum >> shift)
                    };
                    out.push(r);
                }
            }
        }
    }
}

/// Approximate coded size in bits: significant bits of each zigzag residual.
fn cost_bits(residuals: &[i64]) -> u64 {
    residuals
        .iter()
        .map(|&r| u64::from(65 - zigzag(r).leading_zeros()))
        .sum()
}

/// The predictor with the smallest estimated size among fixed orders 0–2 and
/// LPC of orders [`LPC_ORDERS`] (coefficients counted at 24 bits each).
pub(super) fn best_predictor(q: &[i64], scratch: &mut Vec<i64>) -> Predictor {
    let mut best = Predictor::Fixed(1);
    let mut best_bits = u64::MAX;
    let mut consider = |candidate: Predictor, overhead: u64, scratch: &mut Vec<i64>| {
        candidate.residuals(q, scratch);
        let bits = cost_bits(scratch) + overhead;
        if bits < best_bits {
            best_bits = bits;
            best = candidate;
        }
    };
    for order in 0..=2 {
        consider(Predictor::Fixed(order), 0, scratch);
    }
    if q.iter().all(|v| v.abs() < LPC_INPUT_LIMIT) {
        for (order, a) in lpc_coefficients(q) {
            let scale = f64::from(1u32 << LPC_SHIFT);
            let coefficients = a
                .iter()
                .map(|c| {
                    ((c * scale).round() as i64)
                        .clamp(1 - MAX_LPC_COEFFICIENT, MAX_LPC_COEFFICIENT - 1)
                })
                .collect();
            let candidate = Predictor::Lpc {
                coefficients,
                shift: LPC_SHIFT,
            };
            consider(candidate, 8 + 24 * order as u64, scratch);
        }
    }
    best
}

/// Linear-prediction coefficients a_1 … a_p (x̂[i] = Σ a_j x[i−j]) for each
/// order in [`LPC_ORDERS`] that fits the column, by the Levinson–Durbin
/// recursion on the autocorrelation (Makhoul, "Linear prediction: a tutorial
/// review", Proc. IEEE 63(4), 1975, eqs. 38–42).
fn lpc_coefficients(q: &[i64]) -> Vec<(usize, Vec<f64>)> {
    let max_order = LPC_ORDERS[LPC_ORDERS.len() - 1];
    if q.len() <= 4 * max_order {
        return Vec::new();
    }
    let x: Vec<f64> = q.iter().map(|&v| v as f64).collect();
    let r: Vec<f64> = (0..=max_order)
        .map(|k| x.iter().zip(&x[k..]).map(|(a, b)| a * b).sum())
        .collect();
    if r[0] <= 0.0 {
        return Vec::new();
    }
    let mut a = vec![0.0; max_order];
    let mut previous = vec![0.0; max_order];
    // A tiny white-noise floor keeps the recursion well conditioned.
    let mut error = r[0] * (1.0 + 1e-9);
    let mut out = Vec::new();
    for m in 0..max_order {
        let acc = r[m + 1] - (0..m).map(|j| a[j] * r[m - j]).sum::<f64>();
        let k = acc / error;
        if !k.is_finite() || k.abs() >= 1.0 {
            break;
        }
        previous[..m].copy_from_slice(&a[..m]);
        a[m] = k;
        for j in 0..m {
            a[j] = previous[j] - k * previous[m - 1 - j];
        }
        error *= 1.0 - k * k;
        if LPC_ORDERS.contains(&(m + 1)) {
            out.push((m + 1, a[..=m].to_vec()));
        }
    }
    out
}

/// Reads a column of `n` residuals (and, for LPC, its shift and coefficients)
/// and undoes the prediction: the quantised integers, each checked to be
/// within ±2^50.
pub(super) fn read_quantised(
    reader: &mut VarintReader<'_>,
    n: usize,
    kind: PredictorKind,
) -> Result<Vec<i64>, CodecError> {
    let out_of_range = || CodecError::corrupt("quantised value out of range");
    let mut q: Vec<i64> = Vec::with_capacity(n);
    match kind {
        PredictorKind::Fixed { order } => {
            for i in 0..n {
                let r = i128::from(unzigzag(reader.next()?));
                let prediction = match (order, i) {
                    (0, _) | (_, 0) => 0,
                    (1, _) | (_, 1) => i128::from(q[i - 1]),
                    _ => 2 * i128::from(q[i - 1]) - i128::from(q[i - 2]),
                };
                q.push(bounded(prediction + r).ok_or_else(out_of_range)?);
            }
        }
        PredictorKind::Lpc { order } => {
            let shift = reader.next()?;
            if shift > MAX_LPC_SHIFT {
                return Err(CodecError::corrupt(format!("LPC shift {shift}")));
            }
            let coefficients = (0..order)
                .map(|_| {
                    let c = unzigzag(reader.next()?);
                    if c.unsigned_abs() >= MAX_LPC_COEFFICIENT.unsigned_abs() {
                        return Err(CodecError::corrupt(format!("LPC coefficient {c}")));
                    }
                    Ok(i128::from(c))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let p = coefficients.len();
            for i in 0..n {
                let r = i128::from(unzigzag(reader.next()?));
                let prediction = if i == 0 {
                    0
                } else if i < p {
                    i128::from(q[i - 1])
                } else {
                    // |c| < 2^20, |q| ≤ 2^50, p ≤ 32: |Σ| < 2^75, no i128 overflow.
                    let sum: i128 = coefficients
                        .iter()
                        .zip(q[i - p..i].iter().rev())
                        .map(|(c, &v)| c * i128::from(v))
                        .sum();
                    sum >> shift
                };
                q.push(bounded(prediction + r).ok_or_else(out_of_range)?);
            }
        }
    }
    Ok(q)
}

/// `v` as i64 if |v| ≤ 2^50 (the quantised range).
fn bounded(v: i128) -> Option<i64> {
    (v.abs() <= i128::from(MAX_QUANTISED)).then_some(v as i64)
}
