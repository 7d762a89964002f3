//! Universal File Format dataset 58 (function at nodal DOF), ASCII and binary
//! (58b): the exchange format of modal and vibration test software. A recording is
//! one to three time-response functions, one per axis (an axis without one is absent), told apart by their response
//! direction; each in the unit its header names.
//!
//! ```text
//!     -1                     a dataset opens (and closes) with -1
//!     58[b …]                58, or 58b with byte order, format, lines, bytes
//! 1–5  id1 … id5             80 characters each (names, date)
//! 6    func_type(5) … rsp_node(10) rsp_dir(4) …   1 = time response; dir ±1 x, ±2 y, ±3 z
//! 7    ord_data_type(10) num_pts(10) even(10) x_min(13) dx(13) z(13)
//!                            2 real single, 4 real double (5, 6 complex: refused)
//! 8    abscissa: spec(10) exps(5,5,5) label(20) units(20)      units `s` (or `ms`)
//! 9    ordinate: spec(10) exps(5,5,5) label(20) units(20)      `m/s^2`, `g`, `mm/s^2` …
//! 10, 11                      denominator, z axis
//! data ASCII: 6E13.5 (single), 4E20.12 (double, even), pairs (x, y) when uneven;
//!      binary: n bytes of f32 or f64 in the header's byte order
//!     -1
//! ```
//!
//! Datasets of other types in the file are skipped (ASCII ones). Value = stored ×
//! the unit's factor × the direction's sign.

pub use super::recording::Recording;
use crate::store::SampleBlock;

/// Standard gravity, m/s² (a unit of `g`).
const G: f64 = 9.806_65;

/// Why a UFF file could not be read (the field is always `file`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("file: {0}")]
pub struct UffError(pub String);

/// Whether `bytes` open like a universal file: `-1` on the first line, a dataset
/// number on the next.
pub fn is_uff(bytes: &[u8]) -> bool {
    let mut lines = bytes
        .split(|b| *b == b'\n')
        .map(|l| String::from_utf8_lossy(l).trim().to_string());
    matches!(lines.next().as_deref(), Some("-1"))
        && lines.find(|l| l != "-1").is_some_and(|l| {
            let head = l.split_whitespace().next().unwrap_or_default();
            !head.is_empty()
                && head
                    .trim_end_matches('b')
                    .chars()
                    .all(|c| c.is_ascii_digit())
        })
}

/// One function of dataset 58.
struct Function {
    direction: i32,
    factor: f64,
    dx_s: f64,
    values: Vec<f64>,
    binary: bool,
    double: bool,
}

/// Reads the time responses of a UFF58 file into a recording (see the module docs).
///
/// # Errors
/// [`UffError`] for a file that is not UFF58, a dataset that is not a real time
/// response, an unknown unit, axes missing or given twice, or functions of
/// different lengths or rates.
pub fn read_uff58(bytes: &[u8]) -> Result<Recording, UffError> {
    let mut cursor = Cursor { bytes, at: 0 };
    let mut functions = Vec::new();
    let mut number = 0;
    while let Some(line) = cursor.next_nonblank_line() {
        if line.trim() != "-1" {
            return Err(err(format!(
                "expected -1 opening dataset {}, found {:?}",
                number + 1,
                line.trim()
            )));
        }
        // Some writers (pyuff's binary datasets) repeat the -1: an empty delimiter.
        let mut kind = cursor.line();
        while kind.as_deref().is_some_and(|k| k.trim() == "-1") {
            kind = cursor.line();
        }
        let Some(kind) = kind else { break };
        number += 1;
        let kind = kind.trim_end_matches('\r');
        let head = kind.split_whitespace().next().unwrap_or_default();
        match head {
            "58" | "58b" => functions.push(read_function(&mut cursor, kind, number)?),
            other if other.ends_with('b') => {
                return Err(err(format!(
                    "dataset {number} is a binary dataset {other}, which cannot be skipped"
                )));
            }
            _ => cursor.skip_to_end_of_dataset(),
        }
    }
    if functions.is_empty() {
        return Err(err("no dataset 58 (function at nodal DOF) in the file"));
    }
    let mut axes: [Option<&Function>; 3] = [None, None, None];
    for f in &functions {
        let axis = (f.direction.unsigned_abs() as usize) - 1;
        if axes[axis].is_some() {
            return Err(err(format!(
                "two functions measure axis {}",
                ["x", "y", "z"][axis]
            )));
        }
        axes[axis] = Some(f);
    }
    let measured = axes.map(|a| a.is_some());
    let present: Vec<&Function> = axes.iter().flatten().copied().collect();
    let x = present[0];
    let n = x.values.len();
    for f in &present[1..] {
        if f.values.len() != n {
            return Err(err(format!(
                "the functions differ in length ({} and {} points)",
                n,
                f.values.len()
            )));
        }
        if ((f.dx_s - x.dx_s) / x.dx_s).abs() > 1e-9 {
            return Err(err(format!(
                "the functions differ in their sampling interval ({} s and {} s)",
                x.dx_s, f.dx_s
            )));
        }
    }
    if n == 0 {
        return Err(err("the functions hold no points"));
    }
    let sample_rate_hz = 1.0 / x.dx_s;
    // An axis no function measures is absent: zero, and so marked.
    let scaled = |f: Option<&Function>| -> Vec<f64> {
        match f {
            Some(f) => {
                let s = f.factor * f64::from(f.direction.signum());
                f.values.iter().map(|v| v * s).collect()
            }
            None => vec![0.0; n],
        }
    };
    let [fx, fy, fz] = axes;
    Ok(Recording {
        format: if x.binary { "uff58b" } else { "uff58" }.into(),
        sample_rate_hz,
        channels: functions.len() as u16,
        sample_format: if x.double { "float64" } else { "float32" }.into(),
        frames: n,
        scale_m_s2_per_unit: axes
            .map(|f| f.map_or(0.0, |f| f.factor * f64::from(f.direction.signum()))),
        axes: measured,
        samples: SampleBlock {
            t_s: (0..n).map(|k| k as f64 / sample_rate_hz).collect(),
            x_m_s2: scaled(fx),
            y_m_s2: scaled(fy),
            z_m_s2: scaled(fz),
        },
    })
}

fn err(message: impl Into<String>) -> UffError {
    UffError(message.into())
}

/// The fixed-width field `start..end` of a header line (short lines pad with blanks).
fn field(line: &str, start: usize, end: usize) -> &str {
    let end = end.min(line.len());
    line.get(start.min(end)..end).unwrap_or_default().trim()
}

fn integer(
    line: &str,
    start: usize,
    end: usize,
    what: &str,
    number: usize,
) -> Result<i64, UffError> {
    let text = field(line, start, end);
    text.parse().map_err(|_| {
        err(format!(
            "dataset {number}: {what} {text:?} is not an integer"
        ))
    })
}

/// A Fortran-printed real (`1.5E+00`, `1.5D+00`, ` 1.50000e+00`).
fn real(text: &str) -> Option<f64> {
    let text = text.trim();
    if text.contains(['D', 'd']) {
        text.replace(['D', 'd'], "E").parse().ok()
    } else {
        text.parse().ok()
    }
}

fn read_function(cursor: &mut Cursor<'_>, kind: &str, number: usize) -> Result<Function, UffError> {
    let binary = kind.trim_start().starts_with("58b");
    // 58b: byte order (1 little, 2 big), format, ASCII lines, bytes of data.
    let (little, n_bytes) = if binary {
        let after = &kind[kind.find("58b").map_or(0, |i| i + 3)..];
        let numbers: Vec<i64> = after
            .split_whitespace()
            .filter_map(|v| v.parse().ok())
            .collect();
        let [order, _format, _lines, bytes, ..] = numbers[..] else {
            return Err(err(format!(
                "dataset {number}: the 58b line lacks byte order and length"
            )));
        };
        (order == 1, usize::try_from(bytes).unwrap_or(0))
    } else {
        (true, 0)
    };
    let mut records = Vec::with_capacity(11);
    for r in 1..=11 {
        let line = cursor
            .line()
            .ok_or_else(|| err(format!("dataset {number} ends in its header (record {r})")))?;
        records.push(line.trim_end_matches('\r').to_string());
    }
    let r6 = &records[5];
    let func_type = integer(r6, 0, 5, "function type", number)?;
    if func_type != 1 {
        return Err(err(format!(
            "dataset {number}: function type {func_type} is not a time response (1)"
        )));
    }
    let direction = i32::try_from(integer(r6, 51, 55, "response direction", number)?).unwrap_or(0);
    if !(1..=3).contains(&direction.unsigned_abs()) {
        return Err(err(format!(
            "dataset {number}: response direction {direction} is not ±1, ±2 or ±3 (x, y, z)"
        )));
    }
    let r7 = &records[6];
    let ord_type = integer(r7, 0, 10, "ordinate data type", number)?;
    let points = usize::try_from(integer(r7, 10, 20, "number of points", number)?).unwrap_or(0);
    let even = integer(r7, 20, 30, "abscissa spacing", number)? == 1;
    let double = match ord_type {
        2 => false,
        4 => true,
        5 | 6 => {
            return Err(err(format!(
                "dataset {number}: complex ordinates (a spectrum or FRF): time records only"
            )));
        }
        other => {
            return Err(err(format!(
                "dataset {number}: ordinate data type {other} is unknown"
            )));
        }
    };
    let time_factor = match field(&records[7], 47, 67).to_ascii_lowercase().as_str() {
        "" | "s" | "sec" | "second" | "seconds" | "none" => 1.0,
        "ms" => 1e-3,
        other => {
            return Err(err(format!(
                "dataset {number}: abscissa unit {other:?} is not a time"
            )));
        }
    };
    let unit = field(&records[8], 47, 67);
    let factor = unit_factor(unit).ok_or_else(|| {
        err(format!(
            "dataset {number}: ordinate unit {unit:?} is not an acceleration (m/s^2, g, mm/s^2 …)"
        ))
    })?;
    let per_point = if even { 1 } else { 2 };
    let values: Vec<f64> = if binary {
        let data = cursor.take(n_bytes).ok_or_else(|| {
            err(format!(
                "dataset {number}: its {n_bytes} bytes of data are cut short"
            ))
        })?;
        let size = if double { 8 } else { 4 };
        data.chunks_exact(size)
            .map(|c| match (double, little) {
                (true, true) => f64::from_le_bytes(c.try_into().unwrap_or([0; 8])),
                (true, false) => f64::from_be_bytes(c.try_into().unwrap_or([0; 8])),
                (false, true) => f64::from(f32::from_le_bytes(c.try_into().unwrap_or([0; 4]))),
                (false, false) => f64::from(f32::from_be_bytes(c.try_into().unwrap_or([0; 4]))),
            })
            .collect()
    } else {
        let widths: &[usize] = match (double, even) {
            (false, _) => &[13],
            (true, true) => &[20],
            (true, false) => &[13, 20],
        };
        // The header's count, bounded by what the rest of the file can hold (13
        // characters a value at least).
        let mut values = Vec::with_capacity((points * per_point).min(cursor.remaining() / 13));
        while values.len() < points * per_point {
            let line = cursor.line().ok_or_else(|| {
                err(format!(
                    "dataset {number}: its data end after {} values",
                    values.len()
                ))
            })?;
            let line = line.trim_end_matches('\r');
            if line.trim() == "-1" {
                return Err(err(format!(
                    "dataset {number}: {} values for {points} points",
                    values.len()
                )));
            }
            let mut at = 0;
            let mut w = 0;
            while at < line.len() && values.len() < points * per_point {
                let width = widths[w % widths.len()];
                let text = line
                    .get(at..(at + width).min(line.len()))
                    .unwrap_or_default();
                if text.trim().is_empty() {
                    break;
                }
                values.push(real(text).ok_or_else(|| {
                    err(format!(
                        "dataset {number}: {:?} is not a number",
                        text.trim()
                    ))
                })?);
                at += width;
                w += 1;
            }
        }
        values
    };
    if values.len() < points * per_point {
        return Err(err(format!(
            "dataset {number}: {} values for {points} points",
            values.len() / per_point
        )));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(err(format!("dataset {number}: value {i} is not finite")));
    }
    let (dx_s, values) = if even {
        let dx = real(field(r7, 43, 56)).ok_or_else(|| {
            err(format!(
                "dataset {number}: the abscissa increment is not a number"
            ))
        })?;
        (dx * time_factor, values[..points].to_vec())
    } else {
        let x: Vec<f64> = values.iter().step_by(2).copied().collect();
        let y: Vec<f64> = values.iter().skip(1).step_by(2).copied().collect();
        let dx = if x.len() >= 2 {
            (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64
        } else {
            0.0
        };
        if let Some(k) = (1..x.len()).find(|k| ((x[*k] - x[k - 1]) / dx - 1.0).abs() > 1e-3) {
            return Err(err(format!(
                "dataset {number}: its abscissa is not evenly spaced (point {k})"
            )));
        }
        (dx * time_factor, y)
    };
    if !(dx_s.is_finite() && dx_s > 0.0) {
        return Err(err(format!(
            "dataset {number}: the sampling interval {dx_s} s is not positive"
        )));
    }
    cursor.skip_to_end_of_dataset();
    Ok(Function {
        direction,
        factor,
        dx_s,
        values,
        binary,
        double,
    })
}

/// m/s² per unit of an ordinate unit label.
fn unit_factor(unit: &str) -> Option<f64> {
    let u: String = unit
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase()
        .replace("**", "^")
        .replace('²', "^2");
    match u.as_str() {
        "m/s^2" | "m/s2" | "ms^-2" | "m/s/s" | "m/sec^2" => Some(1.0),
        "mm/s^2" | "mm/s2" => Some(1e-3),
        "g" | "gn" | "g0" => Some(G),
        "mg" => Some(G * 1e-3),
        _ => None,
    }
}

/// Reads lines and raw bytes from the file.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    /// The next line (without its newline), `None` at the end.
    fn line(&mut self) -> Option<String> {
        if self.at >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.at..];
        let end = rest.iter().position(|b| *b == b'\n').unwrap_or(rest.len());
        self.at += (end + 1).min(rest.len());
        Some(String::from_utf8_lossy(&rest[..end]).into_owned())
    }

    fn next_nonblank_line(&mut self) -> Option<String> {
        loop {
            let line = self.line()?;
            if !line.trim().is_empty() {
                return Some(line);
            }
        }
    }

    /// Bytes not yet read.
    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// `n` raw bytes.
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let data = self.bytes.get(self.at..self.at + n)?;
        self.at += n;
        Some(data)
    }

    /// Past the `-1` line that closes the dataset.
    fn skip_to_end_of_dataset(&mut self) {
        while let Some(line) = self.line() {
            if line.trim() == "-1" {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dataset 58 in ASCII, one function of `values` at 1 kHz along `dir`.
    fn dataset(dir: i32, points: u64, values: &[f64]) -> String {
        let mut s = String::from("    -1\n    58\n");
        for _ in 0..5 {
            s.push_str(&format!("{:<80}\n", "NONE"));
        }
        s.push_str(&format!(
            "{:5}{:10}{:5}{:10} {:>10}{:10}{:4} {:>10}{:10}{:4}\n",
            1, 0, 0, 0, "NONE", 1, dir, "NONE", 1, dir
        ));
        s.push_str(&format!(
            "{:10}{:10}{:10}{:13.5e}{:13.5e}{:13.5e}\n",
            4, points, 1, 0.0, 0.001, 0.0
        ));
        s.push_str(&format!(
            "{:10}{:5}{:5}{:5} {:<20} {:<20}\n",
            17, 0, 0, 0, "Time", "s"
        ));
        s.push_str(&format!(
            "{:10}{:5}{:5}{:5} {:<20} {:<20}\n",
            12, 1, 0, 0, "Acceleration", "m/s^2"
        ));
        for _ in 0..2 {
            s.push_str(&format!(
                "{:10}{:5}{:5}{:5} {:<20} {:<20}\n",
                0, 0, 0, 0, "NONE", "NONE"
            ));
        }
        for chunk in values.chunks(4) {
            for v in chunk {
                s.push_str(&format!("{v:20.11e}"));
            }
            s.push('\n');
        }
        s.push_str("    -1\n");
        s
    }

    #[test]
    fn three_functions_make_a_recording_signed_by_direction() {
        let file = [
            dataset(1, 3, &[1.0, 2.0, 3.0]),
            dataset(-2, 3, &[1.0, 2.0, 3.0]),
            dataset(3, 3, &[0.5, 0.25, 0.125]),
        ]
        .concat();
        assert!(is_uff(file.as_bytes()));
        let r = read_uff58(file.as_bytes()).unwrap();
        assert_eq!(r.samples.x_m_s2, vec![1.0, 2.0, 3.0]);
        assert_eq!(r.samples.y_m_s2, vec![-1.0, -2.0, -3.0]);
        assert_eq!(r.samples.z_m_s2, vec![0.5, 0.25, 0.125]);
        assert!((r.sample_rate_hz - 1000.0).abs() < 1e-9);
        assert_eq!(r.format, "uff58");
    }

    /// A header that claims ten billion points: refused as short, without reserving
    /// what it claims.
    #[test]
    fn a_lying_point_count_is_refused_without_following_it() {
        let file = dataset(1, 9_999_999_999, &[1.0, 2.0]);
        let e = read_uff58(file.as_bytes()).unwrap_err();
        assert!(e.0.contains("values for"), "{e}");
        // One function: a single-axis recording, y and z absent.
        let one = read_uff58(dataset(1, 2, &[1.0, 2.0]).as_bytes()).unwrap();
        assert_eq!(one.axes, [true, false, false]);
        assert_eq!(one.samples.y_m_s2, vec![0.0, 0.0]);
    }
}
