//! A human-vibration meter's logged values (the B&K 4447's or a Svantek's export:
//! per second, or per interval, the weighted r.m.s., MTVV, VDV and peak of each
//! axis) against a record of the same vibration made beside it (the Arduino): the
//! record's own values over the meter's intervals, found on the record's clock by
//! cross-correlating the two series of weighted r.m.s. values, then compared as
//! [`crate::agreement`] compares two records (ratio, Bland–Altman limits).
//!
//! ```text
//! meter:  interval i = [s_i, s_i + d_i) on the meter's clock, values m_i
//! record: a_k = W x_k (the weighting), sample k at start + k/fs; the first
//!         settling_time_s of the filter left out
//! offset: interval i is [s_i + o, s_i + d_i + o) on the record's clock;
//!         o searched over every overlap of at least half the shorter series (and
//!         3 intervals) in steps of δ = d/10 (d the median interval; at most 20 000
//!         steps, coarser for long logs), then at d/10 and sample by sample around
//!         the best: the o with the largest Pearson correlation of
//!         (a_w,i(record), a_w,i(meter)); or given
//! per interval (≥ 90 % of its samples present):
//!         a_w,i = sqrt(mean a_k²),  VDV_i = (Σ a_k⁴ / fs)^¼,  peak_i = max |a_k|,
//!         MTVV_i = max of the 1-s linear running r.m.s. ending in the interval
//! over the n paired intervals:
//!         a_w = sqrt(Σ d_i a_w,i² / Σ d_i),  MTVV = max MTVV_i,
//!         VDV = (Σ VDV_i⁴)^¼,  peak = max peak_i  (each side its own)
//!         Bland–Altman: e_i = a_w,i(record) − a_w,i(meter), bias = mean e_i,
//!         limits = bias ∓ 1.96 SD(e)
//! ```
//!
//! The meter's clock and the record's are not the same clock: the offset is found,
//! not assumed, unless the caller knows it. A record of steady vibration has no
//! feature to align on (its correlation is undefined): then the offset must be
//! given.

use serde::{Deserialize, Serialize};

use crate::agreement::{limits, mean_and_sd};
use crate::exposure::metrics::{RunningRms, peak, rms, running_rms, vdv};
use crate::units::SampleRate;
use crate::weighting::{Weighting, WeightingFilter};
use crate::{Error, Result};

/// One interval of a meter's log: its start on the meter's clock, its length, and
/// per axis (x, y, z) the values the meter logged (`None`: not exported).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct LoggedInterval {
    /// Start of the interval, s, on the meter's clock (0 at its first interval).
    pub t_s: f64,
    /// Length of the interval, s.
    pub duration_s: f64,
    /// Weighted r.m.s. over the interval, m/s², per axis (x, y, z).
    pub a_w_m_s2: [Option<f64>; 3],
    /// Maximum transient vibration value in the interval, m/s², per axis.
    pub mtvv_m_s2: [Option<f64>; 3],
    /// Vibration dose value of the interval, m/s^1.75, per axis.
    pub vdv_m_s1_75: [Option<f64>; 3],
    /// Largest absolute weighted value in the interval, m/s², per axis.
    pub peak_m_s2: [Option<f64>; 3],
}

/// How a record is compared with a meter's log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedConfig {
    /// The weighting the meter applied (and the record's values get).
    pub weighting: Weighting,
    /// Meter time + offset = record time, s; `None`: found by cross-correlation.
    pub offset_s: Option<f64>,
    /// Fraction of an interval's samples the record must hold for it to be compared.
    pub min_coverage: f64,
}

impl LoggedConfig {
    /// `weighting`, the offset searched, 90 % coverage.
    pub fn new(weighting: Weighting) -> Self {
        Self {
            weighting,
            offset_s: None,
            min_coverage: 0.9,
        }
    }
}

/// One metric over the paired intervals, each side computed its own way (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct MetricComparison {
    /// `a_w` (m/s²), `mtvv` (m/s²), `vdv` (m/s^1.75) or `peak` (m/s²).
    pub metric: &'static str,
    /// The intervals in which the meter logged it.
    pub intervals: usize,
    /// The record's value.
    pub test: f64,
    /// The meter's value.
    pub reference: f64,
    /// Test over reference.
    pub ratio: f64,
}

/// One paired interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct LoggedWindow {
    /// Its start on the meter's clock, s.
    pub t_s: f64,
    /// The record's weighted r.m.s. over it, m/s².
    pub test_a_w_m_s2: f64,
    /// The meter's, m/s².
    pub reference_a_w_m_s2: f64,
}

/// How one axis of a record agrees with a meter's log.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct LoggedAxisAgreement {
    /// Meter time + offset = record time, s.
    pub offset_s: f64,
    /// `cross-correlation` or `given`.
    pub aligned_by: &'static str,
    /// Pearson correlation of the paired a_w values (`null` when either is constant).
    pub correlation: Option<f64>,
    /// Intervals compared.
    pub intervals: usize,
    /// Meter intervals with an a_w that the record does not cover (≥ 90 %).
    pub intervals_not_covered: usize,
    /// Energy-equivalent a_w over the paired intervals: the record's, m/s².
    pub test_a_w_m_s2: f64,
    /// The meter's, m/s².
    pub reference_a_w_m_s2: f64,
    /// Test over reference.
    pub a_w_ratio: f64,
    /// Mean of the intervals' differences, record − meter, m/s².
    pub bias_m_s2: f64,
    /// Their standard deviation (n − 1), m/s².
    pub sd_m_s2: f64,
    /// bias ∓ 1.96 SD, m/s².
    pub limits_of_agreement_m_s2: [f64; 2],
    /// a_w, MTVV, VDV and peak, those the meter logged.
    pub metrics: Vec<MetricComparison>,
    /// The paired intervals, in time order.
    pub windows: Vec<LoggedWindow>,
}

/// The record's values over one interval.
#[derive(Debug, Clone, Copy)]
struct RecordInterval {
    a_w: f64,
    mtvv: f64,
    vdv: f64,
    peak: f64,
}

/// Compares `axis` (0, 1, 2: x, y, z) of `meter` with `record`, one axis of a
/// record sampled at `sample_rate` from `start_s` on its own clock, unweighted
/// (module docs).
///
/// # Errors
/// [`Error::InvalidParameter`] (`axis`, `min_coverage`, `offset_s`, `reference`: a
/// log with intervals out of order or not positive, `test`: a steady record that
/// gives nothing to align on); [`Error::InsufficientData`] (`reference`: fewer than
/// 3 intervals with an a_w on the axis, or fewer than 3 paired); [`Error::NonFinite`]
/// (`test`); the weighting filter's errors.
pub fn logged_axis_agreement(
    record: &[f64],
    start_s: f64,
    sample_rate: SampleRate,
    meter: &[LoggedInterval],
    axis: usize,
    config: &LoggedConfig,
) -> Result<LoggedAxisAgreement> {
    if axis > 2 {
        return Err(Error::invalid("axis", "must be 0, 1 or 2 (x, y, z)"));
    }
    if !(config.min_coverage > 0.0 && config.min_coverage <= 1.0) {
        return Err(Error::invalid("min_coverage", "must be in (0, 1]"));
    }
    if config.offset_s.is_some_and(|o| !o.is_finite()) {
        return Err(Error::invalid("offset_s", "must be a finite number"));
    }
    if let Some(index) = record.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            parameter: "test".into(),
            index,
        });
    }
    let logged: Vec<(&LoggedInterval, f64)> = meter
        .iter()
        .filter_map(|i| i.a_w_m_s2[axis].map(|a| (i, a)))
        .collect();
    check_intervals(&logged)?;
    let fs = sample_rate.hz();
    let filter = WeightingFilter::shared(config.weighting, sample_rate)?;
    let weighted = filter.apply(record);
    // The filter's start-up is not the vibration: its samples count as missing.
    let settled = ((filter.settling_time_s() * fs).ceil() as usize).min(weighted.len());
    let offset = match config.offset_s {
        Some(o) => o,
        None => find_offset(
            &weighted[settled..],
            start_s + settled as f64 / fs,
            fs,
            &logged,
        )?,
    };
    let running = if weighted.len() >= fs.round() as usize {
        running_rms(&weighted, sample_rate, 1.0, RunningRms::Linear)?
    } else {
        Vec::new()
    };
    let window = (fs.round() as usize).max(1);
    let mut paired: Vec<(&LoggedInterval, f64, RecordInterval)> = Vec::new();
    let mut not_covered = 0;
    for &(interval, a_meter) in &logged {
        let (first, end) = samples_of(interval, offset, start_s, fs);
        let expected = (interval.duration_s * fs).max(1.0);
        let (first, end) = (
            first.clamp(settled as f64, weighted.len() as f64) as usize,
            end.clamp(settled as f64, weighted.len() as f64) as usize,
        );
        if ((end.saturating_sub(first)) as f64) < config.min_coverage * expected || end <= first {
            not_covered += 1;
            continue;
        }
        let a = &weighted[first..end];
        let (a_w, vdv, peak) = (rms(a)?, vdv(a, sample_rate)?, peak(a)?);
        // The running r.m.s. value j covers samples j .. j + window: it ends at
        // j + window − 1, which must fall in first .. end.
        // … and start after the filter's start-up.
        let lo = (first + 1)
            .saturating_sub(window)
            .max(settled)
            .min(running.len());
        let hi = (end + 1).saturating_sub(window).clamp(lo, running.len());
        let mtvv = running[lo..hi]
            .iter()
            .copied()
            .reduce(f64::max)
            .unwrap_or(a_w);
        paired.push((
            interval,
            a_meter,
            RecordInterval {
                a_w,
                mtvv,
                vdv,
                peak,
            },
        ));
    }
    if paired.len() < 3 {
        return Err(Error::InsufficientData {
            parameter: "reference".into(),
            needed: 3,
            got: paired.len(),
        });
    }
    let test: Vec<f64> = paired.iter().map(|p| p.2.a_w).collect();
    let reference: Vec<f64> = paired.iter().map(|p| p.1).collect();
    let durations: Vec<f64> = paired.iter().map(|p| p.0.duration_s).collect();
    let total: f64 = durations.iter().sum();
    let energy = |v: &[f64]| {
        (v.iter()
            .zip(&durations)
            .map(|(a, d)| a * a * d)
            .sum::<f64>()
            / total)
            .sqrt()
    };
    let (test_a_w, reference_a_w) = (energy(&test), energy(&reference));
    let differences: Vec<f64> = test.iter().zip(&reference).map(|(t, r)| t - r).collect();
    let (bias, sd) = mean_and_sd(&differences);
    let mut metrics = vec![MetricComparison {
        metric: "a_w",
        intervals: paired.len(),
        test: test_a_w,
        reference: reference_a_w,
        ratio: test_a_w / reference_a_w,
    }];
    // (metric, the meter's value, the record's, how the intervals combine)
    type Rule = (
        &'static str,
        fn(&LoggedInterval, usize) -> Option<f64>,
        fn(&RecordInterval) -> f64,
        fn(&[f64]) -> f64,
    );
    let others: [Rule; 3] = [
        ("mtvv", |i, a| i.mtvv_m_s2[a], |r| r.mtvv, max_of),
        ("vdv", |i, a| i.vdv_m_s1_75[a], |r| r.vdv, fourth_power_sum),
        ("peak", |i, a| i.peak_m_s2[a], |r| r.peak, max_of),
    ];
    for (metric, logged_value, record_value, combine) in others {
        let (mut t, mut r) = (Vec::new(), Vec::new());
        for (interval, _, values) in &paired {
            if let Some(m) = logged_value(interval, axis) {
                t.push(record_value(values));
                r.push(m);
            }
        }
        if t.is_empty() {
            continue;
        }
        let (test, reference) = (combine(&t), combine(&r));
        metrics.push(MetricComparison {
            metric,
            intervals: t.len(),
            test,
            reference,
            ratio: test / reference,
        });
    }
    Ok(LoggedAxisAgreement {
        offset_s: offset,
        aligned_by: if config.offset_s.is_some() {
            "given"
        } else {
            "cross-correlation"
        },
        correlation: pearson(&test, &reference),
        intervals: paired.len(),
        intervals_not_covered: not_covered,
        test_a_w_m_s2: test_a_w,
        reference_a_w_m_s2: reference_a_w,
        a_w_ratio: test_a_w / reference_a_w,
        bias_m_s2: bias,
        sd_m_s2: sd,
        limits_of_agreement_m_s2: limits(bias, sd),
        metrics,
        windows: paired
            .iter()
            .map(|(interval, a_meter, values)| LoggedWindow {
                t_s: interval.t_s,
                test_a_w_m_s2: values.a_w,
                reference_a_w_m_s2: *a_meter,
            })
            .collect(),
    })
}

fn max_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn fourth_power_sum(v: &[f64]) -> f64 {
    v.iter().map(|x| x.powi(4)).sum::<f64>().powf(0.25)
}

/// A log's intervals (those with an a_w) are in time order, positive and finite.
fn check_intervals(logged: &[(&LoggedInterval, f64)]) -> Result<()> {
    if logged.len() < 3 {
        return Err(Error::InsufficientData {
            parameter: "reference".into(),
            needed: 3,
            got: logged.len(),
        });
    }
    let mut previous = f64::NEG_INFINITY;
    for (i, (interval, a)) in logged.iter().enumerate() {
        if !(interval.t_s.is_finite()
            && interval.duration_s.is_finite()
            && interval.duration_s > 0.0)
        {
            return Err(Error::invalid(
                "reference",
                format!(
                    "interval {i}: its start and length must be finite and its length positive"
                ),
            ));
        }
        if interval.t_s < previous {
            return Err(Error::invalid(
                "reference",
                format!("interval {i} starts before the one before it"),
            ));
        }
        if !(a.is_finite() && *a >= 0.0) {
            return Err(Error::invalid(
                "reference",
                format!("interval {i}: its a_w must be a finite number ≥ 0"),
            ));
        }
        previous = interval.t_s;
    }
    Ok(())
}

/// Pearson's correlation of two series of one length; `None` when either is constant.
fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    let denominator = (saa * sbb).sqrt();
    (denominator > 1e-12 * (ma.abs() + mb.abs()).powi(2).max(f64::MIN_POSITIVE))
        .then(|| sab / denominator)
}

/// Offsets tried per stage of [`find_offset`]'s search.
const MAX_OFFSET_STEPS: usize = 20_000;

/// The samples `first .. end` of a record starting at `start_s` that fall in
/// `interval` shifted by `offset` (either may lie outside the record).
fn samples_of(interval: &LoggedInterval, offset: f64, start_s: f64, fs: f64) -> (f64, f64) {
    // A hair below the instant: an interval starting on a sample holds it.
    let index = |t: f64| ((t + offset - start_s) * fs - 1e-6).ceil();
    (
        index(interval.t_s),
        index(interval.t_s + interval.duration_s),
    )
}

/// The offset (meter time + offset = record time) whose paired a_w values correlate
/// best: searched in steps of a tenth of the median interval over every overlap of
/// at least half the shorter series, then sample by sample around the best step
/// (module docs). `weighted` is the record's settled weighted values from `start_s`.
fn find_offset(
    weighted: &[f64],
    start_s: f64,
    fs: f64,
    logged: &[(&LoggedInterval, f64)],
) -> Result<f64> {
    let mut squares = Vec::with_capacity(weighted.len() + 1);
    squares.push(0.0);
    let mut sum = 0.0;
    for v in weighted {
        sum += v * v;
        squares.push(sum);
    }
    let n = weighted.len() as f64;
    // The log's typical interval (its lower median): one odd short row does not set
    // the search's step.
    let mut durations: Vec<f64> = logged.iter().map(|(i, _)| i.duration_s).collect();
    durations.sort_by(f64::total_cmp);
    let typical = durations[(durations.len() - 1) / 2];
    let record_intervals = (n / fs / typical).floor() as usize;
    let needed = (logged.len().min(record_intervals) / 2).max(3);
    let (mut t, mut r) = (
        Vec::with_capacity(logged.len()),
        Vec::with_capacity(logged.len()),
    );
    let mut correlation = |offset: f64| -> Option<f64> {
        t.clear();
        r.clear();
        for (interval, a) in logged {
            let (first, end) = samples_of(interval, offset, start_s, fs);
            if first < 0.0 || end > n || end <= first {
                continue;
            }
            let (first, end) = (first as usize, end as usize);
            t.push(((squares[end] - squares[first]) / (end - first) as f64).sqrt());
            r.push(*a);
        }
        if t.len() < needed {
            None
        } else {
            pearson(&t, &r)
        }
    };
    let origin = logged[0].0.t_s;
    let last = logged.last().map_or(origin, |(i, _)| i.t_s + i.duration_s);
    // Offsets from the log's end at the record's start to its start at the record's end.
    let (lowest, highest) = (start_s - last, start_s + n / fs - origin);
    let mut best: Option<(f64, f64)> = None;
    let consider = |offset: f64, best: &mut Option<(f64, f64)>, c: Option<f64>| {
        if let Some(c) = c
            && best.is_none_or(|(b, _)| c > b)
        {
            *best = Some((c, offset));
        }
    };
    // Coarse steps of a tenth of an interval, but at most MAX_OFFSET_STEPS of them (an
    // 8-hour log against a 4-hour record): each step reads every interval.
    let span = highest - lowest;
    let coarse_step = (typical / 10.0).max(span / MAX_OFFSET_STEPS as f64);
    let steps = (span / coarse_step).ceil() as i64;
    for k in 0..=steps {
        let offset = lowest + k as f64 * coarse_step;
        consider(offset, &mut best, correlation(offset));
    }
    let Some((_, coarse)) = best else {
        return Err(Error::invalid(
            "test",
            "the record and the log have no feature to align on (steady vibration, or too short an \
             overlap): give the offset (meter time + offset = record time)",
        ));
    };
    // Then a tenth of an interval around the best coarse step, and sample by sample.
    let mut around = coarse;
    for (step, wide) in [(typical / 10.0, coarse_step), (1.0 / fs, typical / 10.0)] {
        let k_max = (wide / step).ceil().min(MAX_OFFSET_STEPS as f64) as i64;
        for k in -k_max..=k_max {
            let offset = around + k as f64 * step;
            consider(offset, &mut best, correlation(offset));
        }
        around = best.expect("found above").1;
    }
    Ok(best.expect("found above").1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log of `record`'s own 1-s values, starting `delay_s` into the record.
    fn log_of(
        record: &[f64],
        fs: f64,
        weighting: Weighting,
        delay_s: f64,
        n: usize,
    ) -> Vec<LoggedInterval> {
        let weighted = WeightingFilter::new(weighting, SampleRate::new(fs).unwrap())
            .unwrap()
            .apply(record);
        (0..n)
            .map(|i| {
                let from = ((delay_s + i as f64) * fs).ceil() as usize;
                let a = &weighted[from..from + fs as usize];
                let a_w = (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt();
                LoggedInterval {
                    t_s: i as f64,
                    duration_s: 1.0,
                    a_w_m_s2: [None, None, Some(a_w)],
                    ..Default::default()
                }
            })
            .collect()
    }

    /// 40 s at 400 Hz: 31.5 Hz at an amplitude that changes every second.
    fn modulated(fs: f64) -> Vec<f64> {
        (0..(40.0 * fs) as usize)
            .map(|k| {
                let t = k as f64 / fs;
                let level = 1.0 + ((t.floor() * 7.3).sin() * 0.6);
                level * (2.0 * std::f64::consts::PI * 31.5 * t).sin()
            })
            .collect()
    }

    #[test]
    fn the_offset_is_found_and_a_log_of_the_record_itself_agrees() {
        let fs = 400.0;
        let record = modulated(fs);
        let log = log_of(&record, fs, Weighting::Wh, 6.0, 25);
        let config = LoggedConfig::new(Weighting::Wh);
        let a = logged_axis_agreement(
            &record,
            100.0,
            SampleRate::new(fs).unwrap(),
            &log,
            2,
            &config,
        )
        .expect("agreement");
        assert!((a.offset_s - 106.0).abs() <= 1.0 / fs, "{}", a.offset_s);
        assert_eq!(a.intervals, 25);
        assert!((a.a_w_ratio - 1.0).abs() < 1e-9, "{}", a.a_w_ratio);
        assert!(a.bias_m_s2.abs() < 1e-9 && a.sd_m_s2 < 1e-9);
        assert!(a.correlation.unwrap() > 0.999_999);
    }

    #[test]
    fn a_steady_record_needs_the_offset_given() {
        let fs = 400.0;
        let record: Vec<f64> = (0..16_000)
            .map(|k| (2.0 * std::f64::consts::PI * 31.5 * k as f64 / fs).sin())
            .collect();
        let log = log_of(&record, fs, Weighting::Wh, 5.0, 10);
        let mut config = LoggedConfig::new(Weighting::Wh);
        let e = logged_axis_agreement(&record, 0.0, SampleRate::new(fs).unwrap(), &log, 2, &config)
            .unwrap_err();
        assert!(e.to_string().contains("give the offset"), "{e}");
        config.offset_s = Some(5.0);
        let a = logged_axis_agreement(&record, 0.0, SampleRate::new(fs).unwrap(), &log, 2, &config)
            .expect("given offset");
        assert_eq!(a.aligned_by, "given");
        assert!((a.a_w_ratio - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_log_out_of_order_names_its_interval() {
        let mut log = log_of(&modulated(400.0), 400.0, Weighting::Wh, 2.0, 5);
        log[3].t_s = 0.5;
        let e = logged_axis_agreement(
            &modulated(400.0),
            0.0,
            SampleRate::new(400.0).unwrap(),
            &log,
            2,
            &LoggedConfig::new(Weighting::Wh),
        )
        .unwrap_err();
        assert!(e.to_string().contains("interval 3"), "{e}");
    }
}
