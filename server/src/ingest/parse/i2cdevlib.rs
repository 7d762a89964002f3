//! i2cdevlib `Arduino/ADXL345/examples/ADXL345_raw/ADXL345_raw.ino`.
//!
//! ```text
//! Serial.print("accel:\t"); Serial.print(ax); Serial.print("\t");
//! Serial.print(ay); Serial.print("\t"); Serial.println(az);
//! ```
//!
//! Output: `accel:\t-107\t-116\t258` + CRLF, raw counts. `initialize()` never
//! writes DATA_FORMAT, so the scale is ±2 g 10-bit (256 LSB/g). The forum
//! variant `ACCEL: x\ty\tz` is accepted too (formats.md §3, §4d).

use super::number::{NumberError, parse_printed};
use super::{LineKind, RejectReason};

const BANNER: [&str; 4] = [
    "Initializing I2C devices...",
    "Testing device connections...",
    "ADXL345 connection successful",
    "ADXL345 connection failed",
];

/// True for a line of the example's startup banner.
pub(crate) fn is_banner(text: &str) -> bool {
    BANNER.iter().any(|line| text.starts_with(line)) || text.ends_with(BANNER[0])
}

/// Classifies one line of the sketch's output.
pub(crate) fn classify(text: &str) -> LineKind {
    if is_banner(text) {
        return LineKind::Banner;
    }
    let Some(rest) = strip_prefix_ignore_case(text, "accel:") else {
        return LineKind::Reject(RejectReason::UnrecognisedLine);
    };
    if strip_prefix_ignore_case(rest.trim_start(), "accel:").is_some() || rest.contains("accel:") {
        return LineKind::Reject(RejectReason::MergedLines);
    }
    let mut fields = [""; 3];
    let mut count = 0;
    for field in rest.split_whitespace() {
        if let Some(slot) = fields.get_mut(count) {
            *slot = field;
        }
        count += 1;
    }
    if count < 3 {
        return LineKind::Reject(RejectReason::MissingField);
    }
    if count > 3 {
        return LineKind::Reject(RejectReason::ExtraField);
    }
    let mut axes = [None; 3];
    for (axis, field) in axes.iter_mut().zip(fields) {
        match parse_printed(field) {
            Ok(value) if value.is_integer() => *axis = Some(value),
            Ok(_) | Err(NumberError::Invalid) => {
                return LineKind::Reject(RejectReason::InvalidNumber);
            }
            Err(NumberError::NonFinite) => return LineKind::Reject(RejectReason::NonFiniteValue),
        }
    }
    match axes {
        [Some(x), Some(y), Some(z)] => LineKind::sample([x, y, z], None),
        _ => LineKind::Reject(RejectReason::MissingField),
    }
}

fn strip_prefix_ignore_case<'a>(text: &'a str, prefix: &str) -> Option<&'a str> {
    let head = text.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &text[prefix.len()..])
}
