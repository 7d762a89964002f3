//! SparkFun ADXL345 library, `SparkFun_ADXL345_Example.ino` with the x/y/z
//! prints enabled.
//!
//! ```text
//! Serial.print(x); Serial.print(", "); Serial.print(y); Serial.print(", "); Serial.println(z);
//! ```
//!
//! Output: `-10, -6, 32` + CRLF, raw counts. `setRangeSetting(16)` leaves
//! FULL_RES at 0, so the example's default scale is 10-bit ±16 g (32 LSB/g).
//! Interrupt messages `*** TAP ***` etc. are events (formats.md §2).

use super::fields::three_delimited_values;
use super::{LineKind, RejectReason};

/// True for the example's startup banner.
pub(crate) fn is_banner(text: &str) -> bool {
    text.starts_with("SparkFun ADXL345") || text.ends_with("Hook Up Guide Example")
}

/// Classifies one line of the sketch's output.
pub(crate) fn classify(text: &str) -> LineKind {
    if is_banner(text) {
        return LineKind::Banner;
    }
    if !text.contains(", ") {
        return LineKind::Reject(RejectReason::UnrecognisedLine);
    }
    match three_delimited_values(text, b',') {
        Ok(values) if values.iter().all(|v| v.is_integer()) => LineKind::sample(values, None),
        Ok(_) => LineKind::Reject(RejectReason::InvalidNumber),
        Err(reason) => LineKind::Reject(reason),
    }
}
