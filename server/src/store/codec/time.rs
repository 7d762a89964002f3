//! The time column: a line `t0 + i·dt`, microsecond deltas, or exact `f64`s.
//!
//! The encoder takes the first of these that reproduces every timestamp within
//! [`TIME_RESOLUTION_S`] / 2 (checked on the very expression the decoder
//! evaluates); exact times always do, so any finite non-decreasing times encode.

use super::values::{read_exact, write_exact};
use super::varint::{VarintReader, unzigzag, write_varint, zigzag};
use super::{CodecError, MAX_QUANTISED, TIME_RESOLUTION_S, TimeEncoding};

/// Chooses the time encoding of `t_s` (non-empty, non-decreasing, finite) and
/// writes its payload part (nothing for a uniform line).
pub(super) fn write_time(t_s: &[f64], payload: &mut Vec<u8>) -> TimeEncoding {
    if let Some(dt_s) = uniform_period(t_s) {
        return TimeEncoding::Uniform { dt_s };
    }
    let start = payload.len();
    if write_time_deltas(t_s, payload) {
        return TimeEncoding::Deltas;
    }
    payload.truncate(start);
    write_exact(&t_s[1..], payload);
    TimeEncoding::Exact
}

/// Reads the `n` times of a chunk starting at `t0_s`.
pub(super) fn read_time(
    reader: &mut VarintReader<'_>,
    time: TimeEncoding,
    t0_s: f64,
    n: usize,
) -> Result<Vec<f64>, CodecError> {
    match time {
        TimeEncoding::Uniform { dt_s } => Ok(uniform_times(t0_s, dt_s, n)),
        TimeEncoding::Deltas => read_time_deltas(reader, t0_s, n),
        TimeEncoding::Exact => {
            let mut t_s = Vec::with_capacity(n);
            t_s.push(t0_s);
            t_s.extend(read_exact(reader, n - 1)?);
            if t_s.windows(2).any(|w| w[1] < w[0]) {
                return Err(CodecError::corrupt("time decreases"));
            }
            Ok(t_s)
        }
    }
}

/// t0 + i·dt for i = 0 … n−1.
pub(super) fn uniform_times(t0_s: f64, dt_s: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| uniform_time(t0_s, dt_s, i)).collect()
}

pub(super) fn uniform_time(t0_s: f64, dt_s: f64, i: usize) -> f64 {
    t0_s + i as f64 * dt_s
}

fn delta_time(t0_s: f64, offset_us: i64) -> f64 {
    t0_s + offset_us as f64 * TIME_RESOLUTION_S
}

/// The period `dt` if every `t[i]` is within half a [`TIME_RESOLUTION_S`] of
/// `t[0] + i·dt`, with `dt` from the end points; a single sample has `dt = 0`.
fn uniform_period(t_s: &[f64]) -> Option<f64> {
    let n = t_s.len();
    if n == 1 {
        return Some(0.0);
    }
    let t0 = t_s[0];
    let dt = (t_s[n - 1] - t0) / (n - 1) as f64;
    // The decoder also requires the last time to be finite.
    if !(dt > 0.0 && dt.is_finite() && uniform_time(t0, dt, n - 1).is_finite()) {
        return None;
    }
    let tolerance = TIME_RESOLUTION_S / 2.0;
    t_s.iter()
        .enumerate()
        .all(|(i, &t)| (t - uniform_time(t0, dt, i)).abs() <= tolerance)
        .then_some(dt)
}

/// Writes each time's offset from `t[0]` in whole microseconds as zigzag
/// varint deltas; `false` (payload partly written) if an offset exceeds 2^50 µs
/// or a decoded time would be more than half a microsecond off, as happens
/// when f64 rounding at large |t| exceeds the microsecond grid.
fn write_time_deltas(t_s: &[f64], payload: &mut Vec<u8>) -> bool {
    let t0 = t_s[0];
    let tolerance = TIME_RESOLUTION_S / 2.0;
    let mut previous_us = 0i64;
    for &t in &t_s[1..] {
        let offset_us = ((t - t0) / TIME_RESOLUTION_S).round();
        // Finite inputs, but t − t0 may overflow to ±∞, which fails here too.
        if offset_us.abs() > MAX_QUANTISED as f64 {
            return false;
        }
        let offset_us = offset_us as i64;
        if (t - delta_time(t0, offset_us)).abs() > tolerance || offset_us < previous_us {
            return false;
        }
        write_varint(zigzag(offset_us - previous_us), payload);
        previous_us = offset_us;
    }
    true
}

fn read_time_deltas(
    reader: &mut VarintReader<'_>,
    t0_s: f64,
    n: usize,
) -> Result<Vec<f64>, CodecError> {
    let mut t_s = Vec::with_capacity(n);
    t_s.push(t0_s);
    let mut offset_us = 0i64;
    for _ in 1..n {
        let delta = unzigzag(reader.next()?);
        if delta < 0 {
            return Err(CodecError::corrupt("time decreases"));
        }
        offset_us = offset_us
            .checked_add(delta)
            .filter(|o| *o <= MAX_QUANTISED)
            .ok_or_else(|| CodecError::corrupt("time offset out of range"))?;
        t_s.push(delta_time(t0_s, offset_us));
    }
    Ok(t_s)
}
