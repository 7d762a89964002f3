//! Analyses of stored streams: exposure, spectra, one-third-octave bands and
//! transmissibility, computed by `analysis` off the async runtime and stored with
//! their parameters, input hash and software version, so the same question asked
//! again is answered from the store (and a report can be recomputed).

use analysis::exposure::{
    AssessOptions, ClippingCount, ExposureAssessment, ExposureKind, RunningRms, RunningRmsHistory,
};
use analysis::replay::{Columns, InMemory, Replay};
use analysis::spectrum::{ThirdOctaveConfig, WelchConfig, welch_over_segments};
use analysis::timebase::{SegmentPlan, plan_segments};
use analysis::units::SampleRate;
use serde::Serialize;

use crate::domain::Calibration;
use crate::store::SampleBlock;

pub mod service;
pub mod stored;

/// Software version written into every stored result.
pub const SOFTWARE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A capture or a stored stream as every analysis reads it: the calibrated samples,
/// their segments ([`analysis::timebase`]) and the clipping counted on the values as
/// received. `vibrolab analyze` and the stored analyses both build one, so one file
/// gets one verdict.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Calibrated samples, with their times.
    pub block: SampleBlock,
    /// The contiguous segments and their fitted rates.
    pub plan: SegmentPlan,
    /// Samples at the sensor's range, counted before calibration.
    pub clipping: Option<ClippingCount>,
}

impl Measurement {
    /// Segments `raw` by its times (or takes it as one segment at `nominal_hz` when it
    /// has none), counts clipping against `range_m_s2` on the raw values, then
    /// applies `calibration`.
    ///
    /// # Errors
    /// [`analysis::Error`] naming `t_s` (frozen or non-finite times) or
    /// `sample_rate_hz` (no times and no usable nominal rate).
    pub fn new(
        mut raw: SampleBlock,
        calibration: Option<&Calibration>,
        nominal_hz: Option<f64>,
        range_m_s2: Option<f64>,
    ) -> Result<Self, analysis::Error> {
        let plan = if raw.t_s.len() == raw.len() && raw.len() >= 2 {
            plan_segments(&raw.t_s)?
        } else {
            let rate = SampleRate::new(nominal_hz.unwrap_or(f64::NAN))?;
            SegmentPlan::uniform(raw.len(), rate.hz())
        };
        let clipping = range_m_s2.map(|r| analysis::exposure::count_clipping(raw.axes(), r));
        if let Some(c) = calibration {
            crate::calibration::apply(&mut raw, c);
        }
        Ok(Self {
            block: raw,
            plan,
            clipping,
        })
    }

    /// The calibrated samples as one piece, for the analyses that read records
    /// piece by piece (a stored stream streams through the same functions).
    ///
    /// # Errors
    /// [`analysis::Error::DimensionMismatch`] for a block whose columns differ in length.
    pub fn replay(&self) -> Result<InMemory<'_>, analysis::Error> {
        if self.block.t_s.len() == self.block.len() {
            InMemory::new(&self.block.t_s, self.block.axes())
        } else {
            Ok(InMemory::untimed(self.block.axes()))
        }
    }

    /// The fitted rate of the longest segment, Hz (the document's `sample_rate_hz`).
    pub fn sample_rate_hz(&self) -> f64 {
        self.plan.longest().map_or(f64::NAN, |s| s.sample_rate_hz)
    }
}

/// How an exposure is computed, beyond its kind and exposure time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExposureChoices {
    /// Linear or exponential running r.m.s. for MTVV.
    pub running_rms: RunningRms,
    /// Seconds left out at the start of every segment (settled start).
    pub exclude_start_s: f64,
}

impl Default for ExposureChoices {
    fn default() -> Self {
        Self {
            running_rms: RunningRms::Linear,
            exclude_start_s: 0.0,
        }
    }
}

fn assess_options(m: &Measurement, choices: ExposureChoices) -> AssessOptions {
    AssessOptions {
        running_rms: choices.running_rms,
        exclude_start_s: choices.exclude_start_s,
        clipping: m.clipping,
        software_version: SOFTWARE_VERSION.into(),
        ..Default::default()
    }
}

/// The exposure document of a measurement.
pub fn exposure(
    m: &Measurement,
    kind: ExposureKind,
    exposure_hours: f64,
    choices: ExposureChoices,
) -> Result<ExposureAssessment, analysis::Error> {
    analysis::exposure::assess_segments(
        &m.plan,
        m.block.axes(),
        kind,
        exposure_hours,
        &assess_options(m, choices),
    )
}

/// The exposure document of a stream read piece by piece ([`stored::StoredStream`]):
/// the same plan and statistics as [`exposure`] of the whole measurement, in memory
/// that does not grow with the stream. A stream of fewer than two samples is one
/// segment at `nominal_hz`, as in [`Measurement::new`].
///
/// # Errors
/// [`PlanError`]: the stored times cannot be planned (a failure of stored data),
/// or the assessment's own errors.
pub fn exposure_replay(
    source: &mut dyn Replay,
    nominal_hz: f64,
    kind: ExposureKind,
    exposure_hours: f64,
    choices: ExposureChoices,
) -> Result<ExposureAssessment, PlanError> {
    let started = std::time::Instant::now();
    let plan = plan_of(source, nominal_hz)?;
    let planned = started.elapsed();
    let options = stream_options(choices);
    let assessment =
        analysis::exposure::assess_replay(&plan, source, kind, exposure_hours, &options)
            .map_err(PlanError::Analysis)?;
    tracing::debug!(
        samples = assessment.samples,
        plan_ms = planned.as_secs_f64() * 1e3,
        assess_ms = (started.elapsed() - planned).as_secs_f64() * 1e3,
        "exposure computed"
    );
    Ok(assessment)
}

/// [`exposure_replay`] and [`running_rms_chart`] of `max_points` in one pass over
/// the values (a report asks for both).
///
/// # Errors
/// As [`exposure_replay`].
pub fn exposure_and_chart_replay(
    source: &mut dyn Replay,
    nominal_hz: f64,
    kind: ExposureKind,
    exposure_hours: f64,
    choices: ExposureChoices,
    max_points: usize,
) -> Result<(ExposureAssessment, RunningRmsHistory), PlanError> {
    let plan = plan_of(source, nominal_hz)?;
    let options = stream_options(choices);
    analysis::exposure::assess_replay_with_chart(
        &plan,
        source,
        kind,
        exposure_hours,
        &options,
        max_points,
    )
    .map_err(PlanError::Analysis)
}

/// The assessment options of a record read piece by piece (its clipping is counted
/// by the source).
fn stream_options(choices: ExposureChoices) -> AssessOptions {
    AssessOptions {
        running_rms: choices.running_rms,
        exclude_start_s: choices.exclude_start_s,
        software_version: SOFTWARE_VERSION.into(),
        ..Default::default()
    }
}

/// An axis's weighted r.m.s. times this is the default shock threshold
/// (`GET /streams/{id}/shocks`): a Gaussian vibration exceeds 6 σ about once in 5·10⁸
/// samples, so what passes it is a shock and not the tail of ordinary vibration, and
/// a crest factor above 9 (ISO 2631-1:1997 6.2.1) always has an event behind it.
pub const SHOCK_THRESHOLD_RMS_MULTIPLE: f64 = 6.0;

/// The motion sickness dose of a stream (`GET /streams/{id}/motion-sickness`).
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct MotionSicknessDocument {
    /// MSDV_z over the record (ISO 2631-1:1997 9.2.2), with a_wf and the duration counted.
    #[serde(flatten)]
    pub dose: analysis::exposure::MotionSicknessDose,
    /// The exposure asked for, h (none: the record only).
    pub exposure_h: Option<f64>,
    /// MSDV_z over that exposure, MSDV · (T_exp / t_m)^½, m/s^1.5; none when the
    /// record is shorter than 240 s (`meets_minimum_duration` false).
    pub msdv_z_exposure_m_s1_5: Option<f64>,
    /// K_m · that MSDV_z, % (Annex D, informative).
    pub vomiting_incidence_exposure_percent: Option<f64>,
    /// How it was computed.
    pub method: String,
}

/// [`MotionSicknessDocument`] of a record read piece by piece: z weighted with Wf,
/// each segment from rest, `exclude_start_s` of each left out.
///
/// # Errors
/// The analysis's: `exposure_hours`, `exclude_start_s`, an empty record.
pub fn motion_sickness_of(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    exposure_hours: Option<f64>,
    exclude_start_s: f64,
) -> Result<MotionSicknessDocument, analysis::Error> {
    let options = stream_options(ExposureChoices {
        exclude_start_s,
        ..ExposureChoices::default()
    });
    let dose = analysis::exposure::motion_sickness_replay(plan, source, &options)?;
    // A dose of less than the shortest meaningful record says too little to scale to hours.
    let over_exposure = exposure_hours
        .filter(|_| dose.meets_minimum_duration)
        .map(|h| dose.extrapolated_to(h))
        .transpose()?;
    Ok(MotionSicknessDocument {
        exposure_h: exposure_hours,
        msdv_z_exposure_m_s1_5: over_exposure,
        vomiting_incidence_exposure_percent: over_exposure
            .map(|m| analysis::exposure::VOMITING_CONSTANT_PERCENT_PER_M_S1_5 * m),
        method: "z weighted with Wf (ISO 2631-1:1997 Table 4), each segment from rest with its start level removed; \
                 MSDV_z = (∫ a_wf² dt)^½ over the counted samples (9.2.2); extrapolated as (T_exp / t_m)^½"
            .into(),
        dose,
    })
}

/// The shock events of one axis of a stream (`GET /streams/{id}/shocks`).
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct ShocksDocument {
    /// The weighting's family: `hand-arm` (Wh) or `whole-body` (Wd for x and y, Wk for z).
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// The axis searched, `x`, `y` or `z`.
    pub axis: String,
    /// Its frequency weighting.
    #[schema(value_type = String)]
    pub weighting: analysis::weighting::Weighting,
    /// Where the threshold came from.
    pub threshold_rule: String,
    /// The events, the record's VDV and the share of it they carry.
    #[serde(flatten)]
    pub report: analysis::exposure::ShockReport,
}

/// [`ShocksDocument`] of a record read piece by piece.
///
/// # Errors
/// The analysis's: `axis`, `threshold_m_s2`, `min_separation_s`, `exclude_start_s`.
pub fn shocks_of(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    kind: ExposureKind,
    axis: usize,
    options: analysis::exposure::ShockOptions,
    exclude_start_s: f64,
    threshold_rule: String,
) -> Result<ShocksDocument, analysis::Error> {
    let assess = stream_options(ExposureChoices {
        exclude_start_s,
        ..ExposureChoices::default()
    });
    let report = analysis::exposure::shocks_replay(plan, source, kind, axis, options, &assess)?;
    Ok(ShocksDocument {
        kind,
        axis: ["x", "y", "z"][axis].into(),
        weighting: analysis::exposure::assessment::axis_weightings(kind)[axis].0,
        threshold_rule,
        report,
    })
}

/// The segments of a record read piece by piece; one of fewer than two samples is
/// one segment at `nominal_hz`, as in [`Measurement::new`].
///
/// # Errors
/// [`PlanError::Plan`]: frozen or non-finite times, or no usable nominal rate.
pub fn plan_of(source: &mut dyn Replay, nominal_hz: f64) -> Result<SegmentPlan, PlanError> {
    if source.len() >= 2 {
        analysis::timebase::plan_replay(source).map_err(PlanError::Plan)
    } else {
        let rate = SampleRate::new(nominal_hz).map_err(PlanError::Plan)?;
        Ok(SegmentPlan::uniform(source.len(), rate.hz()))
    }
}

/// Why a streamed analysis failed: its stored times, or the analysis itself.
#[derive(Debug)]
pub enum PlanError {
    /// The stored samples cannot be segmented (frozen or non-finite times).
    Plan(analysis::Error),
    /// The analysis rejected its parameters or its input.
    Analysis(analysis::Error),
}

/// The weighted running r.m.s. chart of a record read piece by piece, at most
/// `max_points` bucket maxima of each axis: computed as the exposure's MTVV is, so
/// its highest point is the document's `mtvv_m_s2` (the report's chart).
///
/// # Errors
/// As [`exposure_replay`].
pub fn running_rms_chart(
    source: &mut dyn Replay,
    nominal_hz: f64,
    kind: ExposureKind,
    choices: ExposureChoices,
    max_points: usize,
) -> Result<RunningRmsHistory, PlanError> {
    let plan = plan_of(source, nominal_hz)?;
    let options = stream_options(choices);
    analysis::exposure::running_rms_chart(&plan, source, kind, &options, max_points)
        .map_err(PlanError::Analysis)
}

/// The weighted signal of a stream and its running r.m.s., for a chart
/// (`GET /streams/{id}/weighted-signal`): both from the exposure's own weighting
/// pass, so the signal's largest magnitude is the document's weighted peak and the
/// running r.m.s.'s highest point its MTVV.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct WeightedSignalDocument {
    /// The weightings' family.
    #[schema(value_type = String)]
    pub kind: ExposureKind,
    /// The weighting of x, y and z (`Wh`; `Wd`, `Wd`, `Wk`).
    pub weightings: [String; 3],
    /// Linear or exponential running r.m.s.
    #[schema(value_type = String)]
    pub running_rms: RunningRms,
    /// The weighted signal, each bucket's least and greatest value per axis.
    pub signal: WeightedSignalSeries,
    /// The running r.m.s., each bucket's largest value per axis (at the end of
    /// its window).
    pub running_rms_m_s2: RunningRmsSeries,
    /// Per axis: its MTVV (the running r.m.s.'s highest point) and when, or none
    /// when every segment is shorter than the window.
    pub mtvv: [Option<MtvvPoint>; 3],
}

/// A weighted signal reduced for a chart: per bucket the time of its last sample,
/// its least and greatest value per axis.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct WeightedSignalSeries {
    /// Times, s, on the stream's own clock (as its samples' `t_s`).
    pub t_s: Vec<f64>,
    /// x least, m/s².
    pub x_min_m_s2: Vec<f64>,
    /// x greatest, m/s².
    pub x_max_m_s2: Vec<f64>,
    /// y least, m/s².
    pub y_min_m_s2: Vec<f64>,
    /// y greatest, m/s².
    pub y_max_m_s2: Vec<f64>,
    /// z least, m/s².
    pub z_min_m_s2: Vec<f64>,
    /// z greatest, m/s².
    pub z_max_m_s2: Vec<f64>,
}

/// A running r.m.s. reduced for a chart.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct RunningRmsSeries {
    /// Times at the end of each bucket's last window, s.
    pub t_s: Vec<f64>,
    /// x, m/s².
    pub x_m_s2: Vec<f64>,
    /// y, m/s².
    pub y_m_s2: Vec<f64>,
    /// z, m/s².
    pub z_m_s2: Vec<f64>,
}

/// An axis's MTVV and the time its window ends (to the chart's bucket).
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct MtvvPoint {
    /// MTVV, m/s².
    pub value_m_s2: f64,
    /// End of the bucket holding it, s.
    pub t_s: f64,
}

impl WeightedSignalDocument {
    /// The chart's document: the weightings `kind` applies, the MTVV marked.
    pub fn new(kind: ExposureKind, running_rms: RunningRms, chart: RunningRmsHistory) -> Self {
        let RunningRmsHistory { t_s, axes, signal } = chart;
        let mtvv = std::array::from_fn(|i| {
            let (at, value) = axes[i]
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))?;
            Some(MtvvPoint {
                value_m_s2: *value,
                t_s: t_s[at],
            })
        });
        let weightings = analysis::exposure::axis_weightings(kind).map(|(w, _)| w.to_string());
        let [x, y, z] = axes;
        let [x_min, y_min, z_min] = signal.min;
        let [x_max, y_max, z_max] = signal.max;
        Self {
            kind,
            weightings,
            running_rms,
            signal: WeightedSignalSeries {
                t_s: signal.t_s,
                x_min_m_s2: x_min,
                x_max_m_s2: x_max,
                y_min_m_s2: y_min,
                y_max_m_s2: y_max,
                z_min_m_s2: z_min,
                z_max_m_s2: z_max,
            },
            running_rms_m_s2: RunningRmsSeries {
                t_s,
                x_m_s2: x,
                y_m_s2: y,
                z_m_s2: z,
            },
            mtvv,
        }
    }
}

/// The calibrated samples of a record read piece by piece, decimated for a chart
/// to at most `max_points` (each bucket's minimum and maximum of every axis:
/// [`analysis::decimate::MinMaxStream`]). Returns the times and x, y, z.
///
/// # Errors
/// [`PlanError::Plan`] for a record whose times cannot be planned, without times or
/// with non-finite values.
pub fn time_history_chart(
    source: &mut dyn Replay,
    nominal_hz: f64,
    max_points: usize,
) -> Result<(Vec<f64>, [Vec<f64>; 3]), PlanError> {
    // The samples the source holds, as its plan counted them (a stored stream's row
    // count may already include chunks appended since its identity was read).
    let plan = plan_of(source, nominal_hz)?;
    let samples = plan.segments.last().map_or(0, |s| s.end_index);
    let mut chart =
        analysis::decimate::MinMaxStream::new(samples, max_points).map_err(PlanError::Analysis)?;
    source
        .replay(Columns::All, &mut |piece| {
            let room = samples.saturating_sub(chart.received());
            let piece = piece.slice(0, piece.len().min(room));
            chart.push(piece.t_s, piece.axes)
        })
        .map_err(PlanError::Plan)?;
    chart.finish().map_err(PlanError::Plan)
}

/// One axis's Welch PSD and its highest peaks.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct AxisSpectrum {
    /// Bin frequencies (Hz).
    pub frequency_hz: Vec<f64>,
    /// One-sided PSD ((m/s²)²/Hz).
    pub psd_m2_s4_hz: Vec<f64>,
    /// The highest peaks: frequency (Hz) and PSD value.
    pub peaks: Vec<analysis::spectrum::SpectralPeak>,
}

/// Welch PSD of the three axes.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct StreamSpectrum {
    /// Sample rate used (Hz).
    pub sample_rate_hz: f64,
    /// Bin spacing (Hz).
    pub df_hz: f64,
    /// Segments averaged.
    pub segments: usize,
    /// Segment length (samples).
    pub segment_len: usize,
    /// Window.
    pub window: String,
    /// Per axis.
    pub x: AxisSpectrum,
    /// y axis.
    pub y: AxisSpectrum,
    /// z axis.
    pub z: AxisSpectrum,
}

/// Welch PSD (Hann, 50 % overlap, constant detrend) and peaks of each axis.
pub fn spectrum(
    m: &Measurement,
    segment_len: usize,
    peaks: usize,
) -> Result<StreamSpectrum, analysis::Error> {
    spectrum_of(&m.plan, &mut m.replay()?, segment_len, peaks)
}

/// [`spectrum`] of a segmented record read piece by piece.
pub fn spectrum_of(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    segment_len: usize,
    peaks: usize,
) -> Result<StreamSpectrum, analysis::Error> {
    let config = WelchConfig::hann(segment_len);
    let (rate, psds) = welch_over_segments(plan, source, &config)?;
    spectrum_document(rate, psds, segment_len, peaks)
}

/// The spectrum document of Welch PSDs of x, y, z at `rate` (the longest segment's).
///
/// # Errors
/// [`analysis::Error`] from the peak search.
pub fn spectrum_document(
    rate: f64,
    [px, py, pz]: [analysis::spectrum::Psd; 3],
    segment_len: usize,
    peaks: usize,
) -> Result<StreamSpectrum, analysis::Error> {
    let axis = |p: analysis::spectrum::Psd| -> Result<AxisSpectrum, analysis::Error> {
        let peaks = p.peaks(peaks)?;
        Ok(AxisSpectrum {
            frequency_hz: p.frequency_hz,
            psd_m2_s4_hz: p.psd_m2_s4_hz,
            peaks,
        })
    };
    let (df_hz, segments) = (px.df_hz, px.segments);
    Ok(StreamSpectrum {
        sample_rate_hz: rate,
        df_hz,
        segments,
        segment_len,
        window: "hann".into(),
        x: axis(px)?,
        y: axis(py)?,
        z: axis(pz)?,
    })
}

/// One-third-octave band r.m.s. of each axis.
#[derive(Debug, Clone, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct StreamThirdOctave {
    /// Sample rate used (Hz).
    pub sample_rate_hz: f64,
    /// Segment length of the PSD the bands are integrated from.
    pub segment_len: usize,
    /// x axis bands.
    pub x: analysis::spectrum::ThirdOctaveSpectrum,
    /// y axis bands.
    pub y: analysis::spectrum::ThirdOctaveSpectrum,
    /// z axis bands.
    pub z: analysis::spectrum::ThirdOctaveSpectrum,
    /// With `kind`: each axis's bands weighted by its exposure weighting (hand-arm Wh;
    /// whole-body Wd, Wd, Wk), before the k factors, with a_w summed from the bands.
    pub weighted: Option<WeightedAxes>,
}

/// The weighted bands of x, y and z.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct WeightedAxes {
    /// x.
    pub x: analysis::spectrum::WeightedThirdOctave,
    /// y.
    pub y: analysis::spectrum::WeightedThirdOctave,
    /// z.
    pub z: analysis::spectrum::WeightedThirdOctave,
}

/// One-third-octave bands from `min_hz` to `max_hz` (clipped below Nyquist).
pub fn third_octave(
    m: &Measurement,
    segment_len: usize,
    min_hz: f64,
    max_hz: f64,
) -> Result<StreamThirdOctave, analysis::Error> {
    third_octave_of(&m.plan, &mut m.replay()?, segment_len, min_hz, max_hz, None)
}

/// [`third_octave`] of a segmented record read piece by piece.
pub fn third_octave_of(
    plan: &SegmentPlan,
    source: &mut dyn Replay,
    segment_len: usize,
    min_hz: f64,
    max_hz: f64,
    kind: Option<analysis::exposure::ExposureKind>,
) -> Result<StreamThirdOctave, analysis::Error> {
    let config = WelchConfig::hann(segment_len);
    let (rate, psds) = welch_over_segments(plan, source, &config)?;
    third_octave_document(rate, &psds, segment_len, min_hz, max_hz, kind)
}

/// The one-third-octave document of Welch PSDs of x, y, z at `rate`.
///
/// # Errors
/// [`analysis::Error`] naming the band limits.
pub fn third_octave_document(
    rate: f64,
    [px, py, pz]: &[analysis::spectrum::Psd; 3],
    segment_len: usize,
    min_hz: f64,
    max_hz: f64,
    kind: Option<analysis::exposure::ExposureKind>,
) -> Result<StreamThirdOctave, analysis::Error> {
    let max_hz = max_hz.min(rate / 2.0 / 10f64.powf(0.05) * 0.999);
    let bands = ThirdOctaveConfig {
        min_hz,
        max_hz,
        ..Default::default()
    };
    let [x, y, z] = [px, py, pz].map(|psd| analysis::spectrum::third_octave(psd, &bands));
    let (x, y, z) = (x?, y?, z?);
    let weighted = kind.map(|kind| {
        let [(wx, _), (wy, _), (wz, _)] = analysis::exposure::assessment::axis_weightings(kind);
        WeightedAxes {
            x: x.weighted(wx),
            y: y.weighted(wy),
            z: z.weighted(wz),
        }
    });
    Ok(StreamThirdOctave {
        sample_rate_hz: rate,
        segment_len,
        x,
        y,
        z,
        weighted,
    })
}

/// What a capture's parse means for the exposure figures: rejected lines (by reason)
/// and a declared rate that is not the measured one. Added to the exposure document
/// of `vibrolab analyze` and of an upload, so that no row is lost without a word.
pub fn capture_warnings(
    capture: &crate::ingest::parse::ParsedCapture,
) -> Vec<analysis::exposure::Warning> {
    use analysis::exposure::{Warning, WarningCode};
    let mut warnings = Vec::new();
    use crate::ingest::parse::RejectReason;
    // Banners, headers and interrupt messages are text, not lost samples.
    let lost: Vec<(RejectReason, u64)> = capture
        .rejected_by_reason
        .iter()
        .filter(|(reason, _)| {
            !matches!(
                reason,
                RejectReason::StartupBanner | RejectReason::CsvHeader | RejectReason::SensorEvent
            )
        })
        .map(|(reason, count)| (*reason, *count))
        .collect();
    let lost_count: u64 = lost.iter().map(|(_, c)| c).sum();
    if lost_count > 0 {
        let reasons: Vec<String> = lost
            .iter()
            .map(|(reason, count)| format!("{count} × {}", reason.describe()))
            .collect();
        warnings.push(Warning {
            code: WarningCode::RejectedLines,
            message: format!(
                "{lost_count} of {} lines looked like samples but were rejected and are not in the figures: {}",
                capture.lines,
                reasons.join("; ")
            ),
        });
    }
    for w in &capture.warnings {
        if w.code == crate::ingest::parse::WarningCode::NominalRateMismatch {
            warnings.push(Warning {
                code: WarningCode::NominalRateMismatch,
                message: w.message.clone(),
            });
        }
    }
    warnings
}
