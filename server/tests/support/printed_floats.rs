//! f64 printed the way exporters print it, for parser tests and benches.
//!
//! Rust's float formatting is correctly rounded (round-half-even on the exact
//! binary value), as glibc's `printf` is, so C's conversions are emulated by
//! taking Rust's digits and rewriting the exponent: C writes at least two
//! exponent digits and always a sign (`1.500000e-05`, `1e+16`).

// Each user (a test binary, the parse benchmark example) takes the printers it needs.
#![allow(dead_code)]

/// `d.ddd` and the decimal exponent of `{:.*e}` / `{:e}` output.
fn split_exponent(text: &str) -> (String, i32) {
    let (digits, exponent) = text.split_once('e').expect("exponent form");
    (digits.to_string(), exponent.parse().expect("exponent"))
}

/// A C exponent suffix: `e-05`, `e+00`, `e+123`.
fn c_exponent(exponent: i32) -> String {
    let sign = if exponent < 0 { '-' } else { '+' };
    format!("e{sign}{:02}", exponent.unsigned_abs())
}

/// C `%.{precision}e`.
pub fn c_e(value: f64, precision: usize) -> String {
    let (digits, exponent) = split_exponent(&format!("{value:.precision$e}"));
    format!("{digits}{}", c_exponent(exponent))
}

/// Strips trailing fractional zeros and a then-trailing point (`%g` without `#`).
fn strip_zeros(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

/// C `%.{precision}g` (C11 7.21.6.1: P = precision, or 1 if zero; X the
/// exponent of the value rounded to P digits; fixed if P > X ≥ −4).
pub fn c_g(value: f64, precision: usize) -> String {
    let p = precision.max(1);
    let (_, x) = split_exponent(&format!("{value:.prec$e}", prec = p - 1));
    let p = p as i32;
    if p > x && x >= -4 {
        let decimals = (p - 1 - x) as usize;
        strip_zeros(&format!("{value:.decimals$}")).to_string()
    } else {
        let (digits, exponent) =
            split_exponent(&format!("{value:.prec$e}", prec = (p - 1) as usize));
        format!("{}{}", strip_zeros(&digits), c_exponent(exponent))
    }
}

/// Python `repr(float)` (and so pandas `to_csv()` and `json.dumps`): the
/// shortest round-trip digits, scientific when the exponent is < −4 or ≥ 16.
pub fn python_repr(value: f64) -> String {
    let (digits, exponent) = split_exponent(&format!("{value:e}"));
    if (-4..16).contains(&exponent) {
        let fixed = format!("{value}");
        if fixed.contains('.') {
            fixed
        } else {
            format!("{fixed}.0")
        }
    } else {
        format!("{digits}{}", c_exponent(exponent))
    }
}

/// Every way the exporters above print `value`.
pub fn all_printings(value: f64) -> Vec<String> {
    vec![
        format!("{value}"),
        format!("{value:e}"),
        format!("{value:E}"),
        c_e(value, 6),
        c_e(value, 9),
        c_g(value, 6),
        c_g(value, 9),
        c_g(value, 17),
        python_repr(value),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_c_and_python() {
        // Reference strings from glibc printf and CPython 3.
        assert_eq!(c_e(-8.71113e-05, 6), "-8.711130e-05");
        assert_eq!(c_e(0.0, 6), "0.000000e+00");
        assert_eq!(c_g(1.2246467991473532e-16, 9), "1.2246468e-16");
        assert_eq!(c_g(100000.0, 6), "100000");
        assert_eq!(c_g(1000000.0, 6), "1e+06");
        assert_eq!(c_g(0.0001, 6), "0.0001");
        assert_eq!(c_g(0.00001, 6), "1e-05");
        assert_eq!(c_g(9.81, 6), "9.81");
        assert_eq!(c_g(0.0, 6), "0");
        assert_eq!(python_repr(-8.71113e-05), "-8.71113e-05");
        assert_eq!(python_repr(1.0), "1.0");
        assert_eq!(python_repr(1e16), "1e+16");
        assert_eq!(python_repr(1e15), "1000000000000000.0");
        assert_eq!(python_repr(0.0001), "0.0001");
        assert_eq!(python_repr(-0.0), "-0.0");
        assert_eq!(python_repr(0.1 + 0.2), "0.30000000000000004");
    }
}
