//! Parsers for what ADXL345 Arduino sketches print, behind one detector.
//!
//! Bytes go in (all at once, or chunk by chunk as an upload or a WebSocket
//! stream arrives); a [`ParsedCapture`] comes out: samples in m/s² with their
//! times, every line that was not a sample with its 1-based line number and
//! reason, the detected format, sample rate, jitter, duplicates and the value
//! quantum for lossless storage.
//!
//! ```
//! use server::ingest::parse::{ParseOptions, Parser, Format};
//!
//! let mut parser = Parser::new(ParseOptions::default());
//! parser.feed(b"t_ms,x,y,z\r\n12,69,103,267\r\n14,106,5");   // chunks may split lines
//! parser.feed(b"6,254\r\n17,110,-30,257\r\n");
//! let capture = parser.finish();
//! assert_eq!(capture.format, Some(Format::Csv));
//! assert_eq!(capture.accepted, 3);
//! assert_eq!(capture.rejected[0].line, 1);                 // the header
//! ```
//!
//! Formats (sources and byte patterns: `docs/sensors/formats.md`):
//! [`Format::AdafruitSensortest`], [`Format::SparkfunExample`],
//! [`Format::I2cdevlibRaw`], [`Format::TutorialXaYaZa`],
//! [`Format::SerialPlotter`], [`Format::Csv`]; any of them may carry the Serial
//! Monitor `HH:MM:SS.mmm -> ` prefix, whose host time becomes the arrival time.
//!
//! Rules (formats.md §8, `fixtures.json`):
//! - Lines end at LF, CRLF or a lone CR; numbering follows Python's
//!   `bytes.splitlines()`. Empty lines are *skipped*; every other non-sample line
//!   is *rejected* with a [`RejectReason`]: banners, CSV headers and `*** … ***`
//!   events included. `accepted + rejected + skipped = lines`.
//! - Nothing stops the parse: garbage, NULs, non-UTF-8 bytes, merged or cut
//!   lines, `nan`/`ovf` are rejected one line at a time, and every rejected
//!   line is counted by reason ([`ParsedCapture::rejected_by_reason`]).
//! - Numbers are read as exporters print them, exponents and decimal commas
//!   included (`number.rs`); each value is what `str::parse::<f64>` gives.
//! - A banner or header after samples is a board reset: the time base restarts
//!   in a new [`Segment`].
//! - Line 1 of a capture without banner may be the tail of a line (a board that
//!   did not reset on open). With [`FirstLinePolicy::Auto`] it is kept unless its
//!   device timestamp is inconsistent with line 2's.

mod adafruit;
mod csv;
mod detect;
mod fields;
mod i2cdevlib;
mod lines;
mod number;
mod plotter;
mod powers_of_five;
mod serial_monitor;
mod sparkfun;
pub mod timebase;
mod tutorial;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

use analysis::units::{STANDARD_GRAVITY_M_S2, SampleRate};
use serde::{Deserialize, Serialize};

use detect::Grammar;
use lines::{LineSplitter, RawLine};
use number::Printed;
use serial_monitor::DayClock;
use timebase::{ClockStep, ClockTracker, TimeInputs, Timeline, TimelineMode};
pub use timebase::{DeviceClock, TimeSource};

/// A sketch's output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// Adafruit_ADXL345 `sensortest`: `X: 4.43  Y: -3.33  Z: 10.16  m/s^2 `.
    AdafruitSensortest,
    /// SparkFun ADXL345 example: `-10, -6, 32` raw counts.
    SparkfunExample,
    /// i2cdevlib `ADXL345_raw`: `accel:\t-107\t-116\t258` raw counts.
    I2cdevlibRaw,
    /// Tutorial sketches: `Xa= 0.17   Ya= 0.41   Za= 1.01` in g.
    TutorialXaYaZa,
    /// Arduino Serial Plotter: `x:-2.47,y:3.14,z:10.31` or bare values.
    SerialPlotter,
    /// CSV with a header (units from the header suffixes) or headerless `t_ms,x,y,z`.
    Csv,
}

/// Which format to parse: detected from the first lines, or fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormatChoice {
    /// Detect from the first lines (`?format=auto`).
    #[default]
    Auto,
    /// Parse as this format (`?format=csv`, …).
    #[serde(untagged)]
    Fixed(Format),
}

/// Whether the format was detected or requested.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormatSource {
    /// Picked by the detector.
    Detected,
    /// Given by the caller.
    Requested,
}

/// The unit sample values are printed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PrintedUnit {
    /// m/s² (Adafruit `getEvent()`).
    #[serde(rename = "m_s2")]
    MetresPerSecondSquared,
    /// Standard gravity g = 9.80665 m/s².
    #[serde(rename = "g")]
    StandardGravity,
    /// Raw ADXL345 register counts; converted with the [`SensorScale`].
    #[serde(rename = "counts")]
    Counts,
}

/// ADXL345 resolution mode (DATA_FORMAT FULL_RES and range bits), which fixes
/// the value of one count. Typical sensitivities (datasheet.md, "Range and
/// resolution"): full resolution 256 LSB/g at every range (3.9 mg/LSB); 10-bit
/// mode 256, 128, 64, 32 LSB/g at ±2, ±4, ±8, ±16 g.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SensorScale {
    /// FULL_RES = 1: 256 LSB/g typ. (3.9 mg/LSB) at any range.
    #[serde(rename = "full_resolution")]
    FullResolution,
    /// FULL_RES = 0, ±2 g: 256 LSB/g.
    #[serde(rename = "ten_bit_2g")]
    TenBit2g,
    /// FULL_RES = 0, ±4 g: 128 LSB/g.
    #[serde(rename = "ten_bit_4g")]
    TenBit4g,
    /// FULL_RES = 0, ±8 g: 64 LSB/g.
    #[serde(rename = "ten_bit_8g")]
    TenBit8g,
    /// FULL_RES = 0, ±16 g: 32 LSB/g (31.2 mg/LSB).
    #[serde(rename = "ten_bit_16g")]
    TenBit16g,
}

impl PrintedUnit {
    /// The unit's wire name (`m_s2`, `g`, `counts`).
    pub fn name(self) -> &'static str {
        match self {
            Self::MetresPerSecondSquared => "m_s2",
            Self::StandardGravity => "g",
            Self::Counts => "counts",
        }
    }
}

impl SensorScale {
    /// Typical counts per g.
    pub fn lsb_per_g(self) -> f64 {
        match self {
            Self::FullResolution | Self::TenBit2g => 256.0,
            Self::TenBit4g => 128.0,
            Self::TenBit8g => 64.0,
            Self::TenBit16g => 32.0,
        }
    }

    /// One count in m/s²: g₀ / (LSB/g).
    pub fn lsb_m_s2(self) -> f64 {
        STANDARD_GRAVITY_M_S2 / self.lsb_per_g()
    }
}

/// What to do with line 1 when it is a sample (no banner before it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FirstLinePolicy {
    /// Keep it unless its timestamp disagrees with line 2's (the default).
    #[default]
    Auto,
    /// Always keep it (a complete file).
    Keep,
    /// Always drop it (a port opened on a board that does not reset).
    Drop,
}

/// How to parse a capture.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ParseOptions {
    /// Format, `auto` by default.
    pub format: FormatChoice,
    /// Overrides the unit the values are printed in (default: the format's, or
    /// the CSV header's / plotter label's suffix).
    pub units: Option<PrintedUnit>,
    /// Scale for raw counts (default: the sketch's own setting, see [`Format`]).
    pub scale: Option<SensorScale>,
    /// The rate the stream was declared with, for formats without timestamps
    /// (JSON `nominal_rate_hz`; re-validated by [`Parser::new`]).
    #[serde(rename = "nominal_rate_hz")]
    pub nominal_rate: Option<SampleRate>,
    /// Line 1 handling.
    pub first_line: FirstLinePolicy,
}

/// The character between the integer and fraction digits of printed values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecimalSeparator {
    /// `9.81`: sketches, C, Python, and spreadsheets in English locales.
    #[default]
    Point,
    /// `9,81`: spreadsheets in most European locales (with `;` or tab between fields).
    Comma,
}

/// The character between the fields of a CSV row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldSeparator {
    /// `,`.
    Comma,
    /// `;` (spreadsheets that write a decimal comma).
    Semicolon,
    /// Tab.
    Tab,
}

impl FieldSeparator {
    /// The separator character.
    pub fn char(self) -> char {
        match self {
            Self::Comma => ',',
            Self::Semicolon => ';',
            Self::Tab => '\t',
        }
    }
}

impl From<Samples> for crate::store::SampleBlock {
    /// The parsed samples as a block, moving the columns (the line numbers are dropped).
    fn from(s: Samples) -> Self {
        crate::store::SampleBlock {
            t_s: s.t_s,
            x_m_s2: s.x_m_s2,
            y_m_s2: s.y_m_s2,
            z_m_s2: s.z_m_s2,
        }
    }
}

/// Why a line is not a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// The sketch's startup banner or sensor details (a board (re)start).
    StartupBanner,
    /// A CSV header row (a board (re)start when it repeats).
    CsvHeader,
    /// An interrupt message such as `*** TAP ***`.
    SensorEvent,
    /// Line 1 looks like the tail of a line: the port opened mid-line.
    PartialFirstLine,
    /// Bytes that are not text: wrong baud rate, NULs, line noise.
    NotText,
    /// Longer than any sketch prints: garbage without line ends.
    LineTooLong,
    /// Text that is not a line of the capture's format.
    UnrecognisedLine,
    /// Fewer fields than the format has (a cut line).
    MissingField,
    /// More fields than the format has.
    ExtraField,
    /// Two lines run together.
    MergedLines,
    /// A field that is not a decimal number.
    InvalidNumber,
    /// `nan`, `inf` or `ovf`.
    NonFiniteValue,
    /// Beyond ±17 g, outside any ADXL345 range (e.g. the 32-bit sign bug).
    ValueOutOfRange,
    /// The device timestamp went backwards.
    TimestampNotMonotonic,
    /// No format could be recognised in the lines around it.
    FormatNotDetected,
}

impl RejectReason {
    /// Every reason, in declaration order.
    pub const ALL: [Self; 15] = [
        Self::StartupBanner,
        Self::CsvHeader,
        Self::SensorEvent,
        Self::PartialFirstLine,
        Self::NotText,
        Self::LineTooLong,
        Self::UnrecognisedLine,
        Self::MissingField,
        Self::ExtraField,
        Self::MergedLines,
        Self::InvalidNumber,
        Self::NonFiniteValue,
        Self::ValueOutOfRange,
        Self::TimestampNotMonotonic,
        Self::FormatNotDetected,
    ];

    /// The reason in words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::StartupBanner => "startup banner or sensor details (not a sample)",
            Self::CsvHeader => "CSV header line",
            Self::SensorEvent => "interrupt message printed by the sketch (not a sample)",
            Self::PartialFirstLine => "first line after opening the port is a fragment",
            Self::NotText => "not text (wrong baud rate, NUL bytes or line noise)",
            Self::LineTooLong => "line too long (garbage without line endings)",
            Self::UnrecognisedLine => "not a line of this format",
            Self::MissingField => "missing field (line cut short)",
            Self::ExtraField => "extra field",
            Self::MergedLines => "two lines run together",
            Self::InvalidNumber => "a field is not a number",
            Self::NonFiniteValue => "nan, inf or ovf printed",
            Self::ValueOutOfRange => "value beyond ±17 g",
            Self::TimestampNotMonotonic => "device timestamp went backwards",
            Self::FormatNotDetected => "no known format recognised",
        }
    }
}

/// A line that is not a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    /// 1-based line number.
    pub line: u64,
    /// Why.
    pub reason: RejectReason,
    /// The line's start, lossily decoded, at most [`REJECTED_TEXT_CHARS`] chars.
    pub text: String,
}

/// Characters of a rejected line kept in [`Rejected::text`].
pub const REJECTED_TEXT_CHARS: usize = 80;
/// Rejected lines (and skipped line numbers) listed in full; the counts go on.
pub const MAX_LISTED_LINES: usize = 100_000;

/// Something the caller should know about the capture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// No timestamps, arrival times or nominal rate: `t_s` is empty.
    NoTimeBase,
    /// The board restarted; the time lost is not known.
    ResetGapUnknown,
    /// The device clock jumped forward.
    TimestampGap,
    /// The declared rate disagrees with the measured one.
    NominalRateMismatch,
    /// The declared rate is not a finite positive number; it was ignored.
    NominalRateInvalid,
    /// Runs of identical consecutive samples (printing faster than the ODR).
    DuplicateSamples,
    /// The unit was neither printed nor declared; it was assumed.
    UnitsAssumed,
    /// Gravity does not read 1 g in the chosen unit or scale.
    GravityMismatch,
    /// The format could not be recognised.
    FormatNotDetected,
    /// The last line had no line ending (possibly cut).
    UnterminatedLastLine,
    /// More lines were rejected or skipped than are listed.
    ListTruncated,
    /// Samples were timed as they streamed in, and the capture then changed how its
    /// samples are timed (a time column that appears or disappears).
    TimeBaseChanged,
    /// The device clock is printed coarser than the sampling (`%.6g` seconds past
    /// 1000 s, `millis()` above 1 kHz): many consecutive samples share a stamp.
    TimestampsQuantised,
}

/// A warning with its explanation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// Stable code.
    pub code: WarningCode,
    /// Human explanation.
    pub message: String,
}

impl Warning {
    pub(crate) fn new(code: WarningCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
}

/// Runs of identical consecutive samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duplicates {
    /// Samples equal (all three axes) to the sample before them.
    pub samples: usize,
    /// Runs of two or more equal samples.
    pub runs: usize,
    /// Length of the longest run, in samples.
    pub longest_run: usize,
}

/// Why a segment starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentCause {
    /// The first sample of the capture.
    CaptureStart,
    /// A startup banner or CSV header after samples: the board reset.
    BoardReset,
    /// The device clock jumped back without a banner.
    ClockRestart,
}

/// A stretch of samples with one continuous device clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Index of its first sample.
    pub start_index: usize,
    /// Line of its first sample.
    pub start_line: u64,
    /// Time of its first sample (0 when there is no time base).
    pub start_s: f64,
    /// Why it starts.
    pub cause: SegmentCause,
}

/// Parsed samples, one entry per accepted line.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Samples {
    /// Sample times (s from the first sample); empty when there is no time base.
    pub t_s: Vec<f64>,
    /// x acceleration, m/s².
    pub x_m_s2: Vec<f64>,
    /// y acceleration, m/s².
    pub y_m_s2: Vec<f64>,
    /// z acceleration, m/s².
    pub z_m_s2: Vec<f64>,
    /// 1-based line each sample came from.
    pub line: Vec<u64>,
}

/// The result of parsing a capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParsedCapture {
    /// The format parsed, `None` when nothing was recognised.
    pub format: Option<Format>,
    /// Detected or requested.
    pub format_source: FormatSource,
    /// True when lines carried the Serial Monitor `HH:MM:SS.mmm -> ` prefix.
    pub serial_monitor_timestamps: bool,
    /// The unit the values were printed in.
    pub units: PrintedUnit,
    /// The counts scale used (relevant when `units` is `counts`).
    pub scale: SensorScale,
    /// The printed time column's clock, if any.
    pub device_clock: Option<DeviceClock>,
    /// The samples.
    pub samples: Samples,
    /// Total lines (as `bytes.splitlines()` counts them).
    pub lines: u64,
    /// Samples accepted.
    pub accepted: usize,
    /// Rejected lines in line order (at most [`MAX_LISTED_LINES`]).
    pub rejected: Vec<Rejected>,
    /// Number of rejected lines, listed or not.
    pub rejected_count: u64,
    /// Rejected lines per reason, listed or not (reasons with none left out);
    /// the counts add up to `rejected_count`.
    #[serde(default)]
    pub rejected_by_reason: BTreeMap<RejectReason, u64>,
    /// Empty lines (at most [`MAX_LISTED_LINES`] listed).
    pub skipped: Vec<u64>,
    /// Number of empty lines.
    pub skipped_count: u64,
    /// Where `t_s` comes from.
    pub time_source: TimeSource,
    /// Sample rate, Hz: measured from timestamps, else nominal, else estimated.
    pub sample_rate_hz: Option<f64>,
    /// Timing jitter (s rms): of the device-clock steps, or of the arrival times
    /// about the fitted line.
    pub jitter_s: Option<f64>,
    /// Host time (s, the arrival clock) of `t_s = 0`, when arrival times were known.
    pub start_arrival_s: Option<f64>,
    /// `t_last − t_first + 1/rate` (s), 0 without a time base.
    pub duration_s: f64,
    /// Identical consecutive samples.
    pub duplicates: Duplicates,
    /// Continuous stretches (more than one after a board reset).
    pub segments: Vec<Segment>,
    /// Every value on a decimal grid is an integer multiple of this (m/s²): one
    /// count, or one unit of the finest printed decimal (at most 12 decimals).
    pub quantum_m_s2: f64,
    /// Axis values on no decimal grid of `quantum_m_s2` (printed with more than
    /// 12 decimals or 15 significant digits, e.g. `1.2246468e-16`): storage
    /// keeps them as exact f64.
    #[serde(default)]
    pub off_grid_values: u64,
    /// The decimal mark of the printed values.
    #[serde(default)]
    pub decimal_separator: DecimalSeparator,
    /// The CSV field separator (`None` for the sketch formats).
    #[serde(default)]
    pub field_separator: Option<FieldSeparator>,
    /// What the caller should know.
    pub warnings: Vec<Warning>,
}

/// What a grammar makes of one line.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum LineKind {
    Sample(RawSample),
    Banner,
    Header,
    Event,
    Reject(RejectReason),
}

impl LineKind {
    pub(crate) fn sample(axes: [Printed; 3], device_time: Option<Printed>) -> Self {
        Self::Sample(RawSample { axes, device_time })
    }
}

/// A sample line's numbers as printed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RawSample {
    pub axes: [Printed; 3],
    pub device_time: Option<Printed>,
}

/// Largest plausible magnitude per axis: ±16 g plus margin for gain error.
const MAX_ABS_G: f64 = 17.0;
/// Fraction of duplicate samples above which a warning is given.
const DUPLICATE_WARNING_FRACTION: f64 = 0.2;
/// Largest step between line 1 and line 2 timestamps for line 1 to be trusted, s.
const FIRST_LINE_MAX_STEP_S: f64 = 1.0;

/// A line holding control characters (tab aside) is not text a sketch printed.
/// Printable ASCII, the usual case, is settled in one pass over the bytes.
fn has_control_characters(text: &str) -> bool {
    if text
        .bytes()
        .all(|b| (0x20..0x7f).contains(&b) || b == b'\t')
    {
        return false;
    }
    text.chars().any(|c| c.is_control() && c != '\t')
}

#[derive(Debug)]
struct Pending {
    number: u64,
    text: String,
    arrival_s: Option<f64>,
}

#[derive(Debug)]
struct Held {
    number: u64,
    sample: RawSample,
    arrival_s: Option<f64>,
    text: String,
}

/// Samples taken from a running [`Parser`] ([`Parser::take_samples`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TakenSamples {
    /// x acceleration, m/s².
    pub x_m_s2: Vec<f64>,
    /// y acceleration, m/s².
    pub y_m_s2: Vec<f64>,
    /// z acceleration, m/s².
    pub z_m_s2: Vec<f64>,
    /// 1-based line of each sample (counted since the parser was created).
    pub line: Vec<u64>,
    /// The device clock of each sample (s, unwrapped, restarting at a board
    /// reset), when the format prints one.
    pub device_s: Option<Vec<f64>>,
    /// Arrival time of each sample's line, when every line was fed with
    /// [`Parser::feed_at`] (or carried a Serial Monitor prefix).
    pub arrival_s: Option<Vec<f64>>,
    /// Index (in these samples) where a new [`Segment`] starts, and why.
    pub segment_starts: Vec<(usize, SegmentCause)>,
    /// Every value is an integer multiple of this (m/s²).
    pub quantum_m_s2: f64,
    /// Lines rejected since the last take (at most [`MAX_LISTED_LINES`] in all).
    pub rejected: Vec<Rejected>,
}

impl TakenSamples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.line.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.line.is_empty()
    }
}

/// Samples with their times, taken from a running parser ([`Parser::take_timed`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimedSamples {
    /// The samples, `t_s` resolved (seconds from the capture's first sample).
    pub samples: Samples,
    /// Every value is an integer multiple of this (m/s²), or off every grid.
    pub quantum_m_s2: f64,
}

/// An incremental parser: feed bytes as they arrive, then [`Parser::finish`].
#[derive(Debug)]
pub struct Parser {
    options: ParseOptions,
    splitter: LineSplitter,
    grammar: Option<Grammar>,
    /// The reader of the CSV layout's rows of bare numbers, once settled.
    plain_rows: Option<csv::RowReader>,
    pending: Vec<Pending>,
    held: Option<Held>,
    day_clock: DayClock,
    prefixed: bool,
    clock: Option<ClockTracker>,
    reset_pending: bool,
    samples: Samples,
    /// Samples handed out by [`Parser::take_samples`].
    taken: usize,
    /// Samples handed out, timed, by [`Parser::take_timed`].
    timed: usize,
    /// The time base of the samples handed out by [`Parser::take_timed`].
    timeline: Option<Timeline>,
    /// A timed take happened and the capture then changed how it is timed.
    time_base_changed: bool,
    /// Sums of the axis values accepted (m/s²), for the gravity check.
    axis_sums: [f64; 3],
    device_s: Vec<f64>,
    /// Arrival times of the samples, kept while every sample has one.
    arrival_s: Vec<f64>,
    arrivals_complete: bool,
    segments: Vec<Segment>,
    rejected: Vec<Rejected>,
    rejected_count: u64,
    rejected_by_reason: [u64; RejectReason::ALL.len()],
    skipped: Vec<u64>,
    skipped_count: u64,
    previous_axes: Option<[f64; 3]>,
    run_length: usize,
    duplicates: Duplicates,
    /// Finest grid of the axis values on one (see `number.rs`).
    max_decimals: u8,
    off_grid_values: u64,
    unterminated_last: bool,
    warnings: Vec<Warning>,
}

impl Parser {
    /// A parser with these options. A nominal rate that is not finite and
    /// positive (possible when deserialized) is ignored with a warning.
    pub fn new(mut options: ParseOptions) -> Self {
        let mut warnings = Vec::new();
        if let Some(rate) = options.nominal_rate
            && SampleRate::new(rate.hz()).is_err()
        {
            options.nominal_rate = None;
            warnings.push(Warning::new(
                WarningCode::NominalRateInvalid,
                format!(
                    "nominal_rate_hz {} is not a finite positive rate; ignored",
                    rate.hz()
                ),
            ));
        }
        Self {
            options,
            splitter: LineSplitter::new(),
            grammar: None,
            plain_rows: None,
            pending: Vec::new(),
            held: None,
            day_clock: DayClock::default(),
            prefixed: false,
            clock: None,
            reset_pending: false,
            samples: Samples::default(),
            taken: 0,
            timed: 0,
            timeline: None,
            time_base_changed: false,
            axis_sums: [0.0; 3],
            device_s: Vec::new(),
            arrival_s: Vec::new(),
            arrivals_complete: true,
            segments: Vec::new(),
            rejected: Vec::new(),
            rejected_count: 0,
            rejected_by_reason: [0; RejectReason::ALL.len()],
            skipped: Vec::new(),
            skipped_count: 0,
            previous_axes: None,
            run_length: 1,
            duplicates: Duplicates::default(),
            max_decimals: 0,
            off_grid_values: 0,
            unterminated_last: false,
            warnings,
        }
    }

    /// Feeds the next chunk of the capture (any size; lines may span chunks).
    pub fn feed(&mut self, bytes: &[u8]) {
        self.feed_chunk(bytes, None);
    }

    /// As [`Parser::feed`], reading the rows of a large CSV chunk on `threads` threads
    /// (see [`Parser::read_in_parallel`]); the result is the same.
    pub fn feed_in_parallel(&mut self, bytes: &[u8], threads: usize) {
        // Blocks small enough that a batch of an upload keeps every thread busy.
        let block_bytes =
            (bytes.len() / (4 * threads.max(1))).clamp(64 << 10, PARALLEL_BLOCK_BYTES);
        self.read_blocks_in_parallel(bytes, Some(bytes.len() as u64), threads, block_bytes)
            .expect("reading a slice cannot fail");
    }

    /// Reads `reader` to its end as [`Parser::feed`] would take its bytes, the rows of a
    /// CSV on `threads` threads. `expected_len` (bytes, when known) sizes the sample
    /// columns once.
    ///
    /// The first [`PARALLEL_HEAD_BYTES`] go through [`Parser::feed`] (the format is
    /// detected and the first row settles the layout). The rest is read by one thread in
    /// blocks of about [`PARALLEL_BLOCK_BYTES`], each cut just after its last line feed
    /// (the partial line opens the next block), which the worker threads take in turn:
    /// lines are split and rows of bare numbers read there. This thread then takes the
    /// blocks in order and handles each line as [`Parser::feed`] would (numbering, the
    /// clock, duplicates, segments, every other line through the general path), so the
    /// result is the same. At most a few blocks are in flight: memory does not grow
    /// with the capture, beyond its samples. Anything but a settled CSV, or one
    /// thread, is fed chunk by chunk on this thread.
    ///
    /// # Errors
    /// The reader's I/O error; what was read before it has been fed.
    pub fn read_in_parallel(
        &mut self,
        reader: impl std::io::Read + Send,
        expected_len: Option<u64>,
        threads: usize,
    ) -> std::io::Result<()> {
        self.read_blocks_in_parallel(reader, expected_len, threads, PARALLEL_BLOCK_BYTES)
    }

    /// [`Parser::read_in_parallel`] in blocks of about `block_bytes`.
    fn read_blocks_in_parallel(
        &mut self,
        mut reader: impl std::io::Read + Send,
        expected_len: Option<u64>,
        threads: usize,
        block_bytes: usize,
    ) -> std::io::Result<()> {
        let mut head = vec![0; PARALLEL_HEAD_BYTES];
        // A parser that has read a CSV's first rows (an upload's earlier batches) goes
        // straight to the threads.
        let head_read = self.plain_rows.is_none() || !self.splitter.at_line_start();
        // Lines the head holds (the splitter counts every line of the capture so far:
        // an upload's later batches have read millions before this one).
        let lines_before = self.splitter.lines();
        if head_read {
            let read = read_up_to(&mut reader, &mut head)?;
            self.feed(&head[..read]);
            if read < head.len() {
                return Ok(());
            }
        }
        let rows = match &self.grammar {
            Some(Grammar::Csv(layout)) => layout.row_reader().map(|rows| (layout.clone(), rows)),
            _ => None,
        };
        let Some((layout, rows)) = rows.filter(|_| threads >= 2) else {
            loop {
                let read = read_up_to(&mut reader, &mut head)?;
                self.feed(&head[..read]);
                if read < head.len() {
                    return Ok(());
                }
            }
        };
        // As many rows again as the head's lines per byte promise: no regrowth.
        if let Some(len) = expected_len.filter(|_| head_read) {
            let body = len.saturating_sub(head.len() as u64) as f64;
            let head_lines = self.splitter.lines().saturating_sub(lines_before);
            let rows = (body * head_lines as f64 / head.len() as f64) as usize;
            self.reserve(rows + rows / 16);
        }
        std::thread::scope(|scope| {
            let mut to_workers = Vec::new();
            let from_workers: Vec<_> = (0..threads)
                .map(|_| {
                    let (send_block, blocks) = std::sync::mpsc::sync_channel::<Block>(1);
                    let (send_read, read) = std::sync::mpsc::sync_channel(1);
                    to_workers.push(send_block);
                    scope.spawn(move || {
                        for mut block in blocks {
                            match block.whole_lines {
                                true => {
                                    read_ahead(&rows, &block.bytes[..block.len], &mut block.lines)
                                }
                                false => block.lines.clear(),
                            }
                            if send_read.send(block).is_err() {
                                return;
                            }
                        }
                    });
                    read
                })
                .collect();
            // Blocks in flight: one queued and one being read per worker, one being
            // handled here, one being filled; the rest come back to the cutter.
            let (recycle, recycled) = std::sync::mpsc::sync_channel::<Block>(2 * threads + 2);
            let cutter =
                scope.spawn(move || cut_blocks(reader, block_bytes, &to_workers, &recycled));
            // A header that changes the layout (a reset into another sketch) makes the
            // rows read ahead with the old one stale: they take the general path.
            let mut stale = false;
            for index in 0.. {
                let Ok(block) = from_workers[index % threads].recv() else {
                    break;
                };
                if !block.whole_lines || !self.splitter.at_line_start() {
                    self.feed(block.text());
                } else {
                    for line in &block.lines {
                        let changes_layout = line.row.is_none();
                        self.handle_read_ahead(line, block.text(), stale);
                        if changes_layout && !stale {
                            stale =
                                !matches!(&self.grammar, Some(Grammar::Csv(now)) if *now == layout);
                        }
                    }
                }
                // Full when the cutter has spares enough, or gone once it has read all.
                let _ = recycle.try_send(block);
            }
            cutter.join().expect("the block cutter does not panic")
        })
    }

    /// Room for `additional` more samples.
    fn reserve(&mut self, additional: usize) {
        let s = &mut self.samples;
        for column in [&mut s.x_m_s2, &mut s.y_m_s2, &mut s.z_m_s2] {
            column.reserve(additional);
        }
        s.line.reserve(additional);
        if self.clock.is_some() {
            self.device_s.reserve(additional);
        }
    }

    fn handle_read_ahead(&mut self, line: &ReadAhead, block: &[u8], stale: bool) {
        let number = self.splitter.number_next();
        let bytes = &block[line.start as usize..line.end as usize];
        match line.row {
            Some(row) if !stale && self.takes_plain_rows(number) => {
                self.accept_row(number, row, None, bytes);
            }
            _ => self.handle_line(RawLine {
                number,
                bytes: &bytes[..bytes.len().min(lines::MAX_LINE_BYTES)],
                truncated: bytes.len() > lines::MAX_LINE_BYTES,
                terminated: true,
                arrival_s: None,
            }),
        }
    }

    /// Feeds a chunk that arrived at host time `arrival_s` (seconds on any
    /// monotonic clock). Each line takes the time of the chunk its first byte
    /// came in, as the IDE 2 Serial Monitor does.
    pub fn feed_at(&mut self, bytes: &[u8], arrival_s: f64) {
        self.feed_chunk(bytes, arrival_s.is_finite().then_some(arrival_s));
    }

    /// Lines seen so far.
    pub fn lines(&self) -> u64 {
        self.splitter.lines()
    }

    /// Samples accepted so far (not counting those taken with [`Parser::take_samples`]).
    pub fn accepted(&self) -> usize {
        self.timed + self.samples.line.len()
    }

    /// The format, once detected.
    pub fn format(&self) -> Option<Format> {
        self.grammar.as_ref().map(Grammar::format)
    }

    /// Rejected lines so far (taken or not).
    pub fn rejected_count(&self) -> u64 {
        self.rejected_count
    }

    /// Rejected lines so far per reason (taken or not), reasons with none left out.
    pub fn rejected_by_reason(&self) -> BTreeMap<RejectReason, u64> {
        RejectReason::ALL
            .into_iter()
            .zip(self.rejected_by_reason)
            .filter(|(_, count)| *count > 0)
            .collect()
    }

    /// Every value accepted so far on a decimal grid is an integer multiple of
    /// this (m/s²); it only gets finer as more decimals are printed, down to
    /// 10^-12 printed units. Values on no grid are counted in
    /// [`ParsedCapture::off_grid_values`]. 1 before detection.
    pub fn quantum_m_s2(&self) -> f64 {
        match &self.grammar {
            Some(grammar) => self.unit_factor(grammar) / 10f64.powi(i32::from(self.max_decimals)),
            None => 1.0,
        }
    }

    /// As [`Parser::take_samples`] at the end of a stream: the format is decided
    /// on the lines seen so far and a held first line is released.
    pub fn take_samples_final(&mut self) -> TakenSamples {
        if self.grammar.is_none() && !self.pending.is_empty() {
            self.decide(true);
        }
        if let Some(held) = self.held.take() {
            self.accept(held.number, held.sample, held.arrival_s, &held.text);
        }
        self.take_samples()
    }

    /// Removes and returns the samples (and rejected lines) accepted since the
    /// last take, for a stream that never ends (the serial gateway). Times are
    /// not resolved: the caller gets the device clock and arrival times and
    /// builds its own time base. A later [`Parser::finish`] covers only the
    /// samples not taken.
    pub fn take_samples(&mut self) -> TakenSamples {
        debug_assert_eq!(self.timed, 0, "take_samples and take_timed do not mix");
        let n = self.samples.line.len();
        self.taken += n;
        let samples = std::mem::take(&mut self.samples);
        let device_s = std::mem::take(&mut self.device_s);
        TakenSamples {
            quantum_m_s2: self.quantum_m_s2(),
            x_m_s2: samples.x_m_s2,
            y_m_s2: samples.y_m_s2,
            z_m_s2: samples.z_m_s2,
            line: samples.line,
            device_s: (self.clock.is_some() && device_s.len() == n).then_some(device_s),
            arrival_s: std::mem::replace(&mut self.arrivals_complete, true)
                .then(|| std::mem::take(&mut self.arrival_s)),
            segment_starts: std::mem::take(&mut self.segments)
                .into_iter()
                .map(|s| (s.start_index, s.cause))
                .collect(),
            rejected: std::mem::take(&mut self.rejected),
        }
    }

    /// Removes and returns the samples accepted so far with their times, once at least
    /// `min_samples` wait and their times resolve as they come: from a device clock, or
    /// from the declared rate for a format that prints no time (arrival times do not:
    /// their rate is fitted over the whole capture). An upload stores these while it
    /// parses, so its memory does not grow with the capture. [`Parser::finish`] times
    /// the rest the same way; its summary (counts, rate, jitter, segments, warnings)
    /// covers every sample, taken or not, and its `samples` hold the rest. Not to be
    /// mixed with [`Parser::take_samples`].
    pub fn take_timed(&mut self, min_samples: usize) -> Option<TimedSamples> {
        let n = self.samples.line.len();
        if n == 0 || n < min_samples || self.time_base_changed {
            return None;
        }
        let mode = self.timeline_mode()?;
        if self.timeline.as_ref().is_some_and(|t| t.mode() != mode) {
            self.time_base_changed = true;
            return None;
        }
        let quantum_m_s2 = self.quantum_m_s2();
        let t_s = self.time_buffered(mode);
        let mut samples = std::mem::take(&mut self.samples);
        samples.t_s = t_s;
        self.timed += n;
        self.device_s.clear();
        self.arrival_s.clear();
        Some(TimedSamples {
            samples,
            quantum_m_s2,
        })
    }

    /// How the buffered samples are timed one by one, if they can be.
    fn timeline_mode(&self) -> Option<TimelineMode> {
        if self.clock.is_some() && self.device_s.len() == self.samples.line.len() {
            Some(TimelineMode::DeviceClock)
        } else if !self.arrivals_complete {
            self.options.nominal_rate.map(TimelineMode::NominalRate)
        } else {
            None
        }
    }

    /// Times the buffered samples on the parser's [`Timeline`] (started on first use),
    /// setting the start time of the segments they begin.
    fn time_buffered(&mut self, mode: TimelineMode) -> Vec<f64> {
        let nominal = self.options.nominal_rate;
        let timeline = self
            .timeline
            .get_or_insert_with(|| Timeline::new(mode, nominal));
        let n = self.samples.line.len();
        let device_s = (mode == TimelineMode::DeviceClock).then_some(&self.device_s);
        let arrival_s = self.arrivals_complete.then_some(&self.arrival_s);
        let mut starts = self
            .segments
            .iter_mut()
            .filter(|s| s.start_index >= self.timed)
            .peekable();
        let mut t_s = Vec::with_capacity(n);
        for i in 0..n {
            let starting = starts.next_if(|s| s.start_index == self.timed + i);
            let t = timeline.push(
                device_s.map(|d| d[i]),
                arrival_s.and_then(|a| a.get(i).copied()),
                starting.is_some(),
            );
            if let Some(segment) = starting {
                segment.start_s = t;
            }
            t_s.push(t);
        }
        t_s
    }

    fn feed_chunk(&mut self, bytes: &[u8], arrival_s: Option<f64>) {
        // The splitter lends each line out of `bytes`; it is set aside meanwhile so
        // the lines can be handled as they are found, with no copy.
        let mut splitter = std::mem::take(&mut self.splitter);
        splitter.feed(bytes, arrival_s, &mut |line| self.handle_line(line));
        self.splitter = splitter;
    }

    /// Ends the input and returns the parse result.
    pub fn finish(mut self) -> ParsedCapture {
        let mut splitter = std::mem::take(&mut self.splitter);
        splitter.finish(&mut |line| {
            self.unterminated_last = true;
            self.handle_line(line);
        });
        self.splitter = splitter;
        if self.grammar.is_none() && !self.pending.is_empty() {
            self.decide(true);
        }
        if let Some(held) = self.held.take() {
            self.accept(held.number, held.sample, held.arrival_s, &held.text);
        }
        self.build()
    }

    fn handle_line(&mut self, line: RawLine<'_>) {
        // Nearly every line of a CSV capture is a row of bare numbers: read at once.
        if let Some(rows) = &self.plain_rows
            && !line.truncated
            && self.takes_plain_rows(line.number)
            && let Some(row) = rows.read(line.bytes)
        {
            return self.accept_row(line.number, row, line.arrival_s, line.bytes);
        }
        if line.truncated {
            return self.reject(line.number, RejectReason::LineTooLong, line.bytes);
        }
        let text = match std::str::from_utf8(line.bytes) {
            Ok(text) if !has_control_characters(text) => text,
            _ => return self.reject(line.number, RejectReason::NotText, line.bytes),
        };
        let (text, arrival_s) = match serial_monitor::strip_prefix(text) {
            Some((seconds_of_day, rest)) => {
                self.prefixed = true;
                (rest, Some(self.day_clock.unwrap(seconds_of_day)))
            }
            None => (text, line.arrival_s),
        };
        if text.trim().is_empty() {
            self.skipped_count += 1;
            if self.skipped.len() < MAX_LISTED_LINES {
                self.skipped.push(line.number);
            }
            return;
        }
        if self.grammar.is_some() {
            self.apply(line.number, text, arrival_s);
        } else {
            self.pending.push(Pending {
                number: line.number,
                text: text.to_string(),
                arrival_s,
            });
            self.decide(self.pending.len() >= detect::DETECTION_WINDOW);
        }
    }

    fn decide(&mut self, force: bool) {
        let only = match self.options.format {
            FormatChoice::Auto => None,
            FormatChoice::Fixed(format) => Some(format),
        };
        let texts: Vec<&str> = self.pending.iter().map(|p| p.text.as_str()).collect();
        match detect::decide(&texts, only, force) {
            Some(grammar) => {
                self.clock = grammar.clock().map(ClockTracker::new);
                self.grammar = Some(grammar);
                for pending in std::mem::take(&mut self.pending) {
                    self.apply(pending.number, &pending.text, pending.arrival_s);
                }
            }
            None if force => {
                for pending in std::mem::take(&mut self.pending) {
                    self.reject(
                        pending.number,
                        RejectReason::FormatNotDetected,
                        pending.text.as_bytes(),
                    );
                }
            }
            None => {}
        }
    }

    fn apply(&mut self, number: u64, text: &str, arrival_s: Option<f64>) {
        let Some(grammar) = self.grammar.as_mut() else {
            return self.reject(number, RejectReason::FormatNotDetected, text.as_bytes());
        };
        let kind = grammar.classify(text);
        // The first row settles the layout, a header may replace it.
        self.plain_rows = match grammar {
            Grammar::Csv(layout) => layout.row_reader(),
            _ => None,
        };
        self.apply_kind(number, kind, text, arrival_s);
    }

    fn apply_kind(&mut self, number: u64, kind: LineKind, text: &str, arrival_s: Option<f64>) {
        let first = number == 1;
        match kind {
            LineKind::Banner | LineKind::Header => {
                let reason = if kind == LineKind::Banner {
                    RejectReason::StartupBanner
                } else {
                    RejectReason::CsvHeader
                };
                self.reject(number, reason, text.as_bytes());
                if let Some(held) = self.held.take() {
                    self.accept(held.number, held.sample, held.arrival_s, &held.text);
                }
                if self.taken + self.timed > 0 || !self.samples.line.is_empty() {
                    self.reset_pending = true;
                }
                if let Some(clock) = self.clock.as_mut() {
                    clock.restart();
                }
                if let Some(grammar) = &self.grammar
                    && self.clock.is_none()
                {
                    self.clock = grammar.clock().map(ClockTracker::new);
                }
            }
            LineKind::Event => self.reject(number, RejectReason::SensorEvent, text.as_bytes()),
            LineKind::Reject(reason) => {
                let reason = if first {
                    RejectReason::PartialFirstLine
                } else {
                    reason
                };
                self.reject(number, reason, text.as_bytes());
            }
            LineKind::Sample(sample) if first => match self.options.first_line {
                FirstLinePolicy::Drop => {
                    self.reject(number, RejectReason::PartialFirstLine, text.as_bytes());
                }
                FirstLinePolicy::Keep => self.accept(number, sample, arrival_s, text),
                FirstLinePolicy::Auto => {
                    self.held = Some(Held {
                        number,
                        sample,
                        arrival_s,
                        text: text.to_string(),
                    });
                }
            },
            LineKind::Sample(sample) => {
                if let Some(held) = self.held.take() {
                    if self.first_line_consistent(&held.sample, &sample) {
                        self.accept(held.number, held.sample, held.arrival_s, &held.text);
                    } else {
                        self.reject(
                            held.number,
                            RejectReason::PartialFirstLine,
                            held.text.as_bytes(),
                        );
                    }
                }
                self.accept(number, sample, arrival_s, text);
            }
        }
    }

    /// Line 1 is trusted unless both lines carry device times that disagree.
    fn first_line_consistent(&self, first: &RawSample, second: &RawSample) -> bool {
        let (Some(clock), Some(t1), Some(t2)) = (
            self.grammar.as_ref().and_then(Grammar::clock),
            first.device_time,
            second.device_time,
        ) else {
            return true;
        };
        let step_s = (t2.value() - t1.value()) * clock.tick_s();
        (0.0..=FIRST_LINE_MAX_STEP_S).contains(&step_s)
    }

    /// True when a row of line `number` is accepted as it is read: no first line is
    /// waiting for its successor to judge it (line 1 itself included), so
    /// [`Parser::apply_kind`] would take it straight to [`Parser::accept`].
    fn takes_plain_rows(&self, number: u64) -> bool {
        number != 1 && self.held.is_none()
    }

    fn accept(&mut self, number: u64, sample: RawSample, arrival_s: Option<f64>, text: &str) {
        let grids = sample.axes.map(Printed::grid_decimals);
        let row = csv::PlainRow {
            axes: sample.axes.map(Printed::value),
            time: sample.device_time.map(Printed::value),
            finest_grid: grids.iter().flatten().copied().max().unwrap_or(0),
            off_grid: grids.iter().filter(|grid| grid.is_none()).count() as u8,
        };
        self.accept_row(number, row, arrival_s, text.as_bytes());
    }

    /// Accepts a sample line (values as printed, the time column, their grids), or
    /// rejects it: out of range, or a device time that goes back.
    fn accept_row(&mut self, number: u64, row: csv::PlainRow, arrival_s: Option<f64>, text: &[u8]) {
        let Some(grammar) = self.grammar.as_ref() else {
            return self.reject(number, RejectReason::FormatNotDetected, text);
        };
        let factor = self.unit_factor(grammar);
        let values = row.axes.map(|a| a * factor);
        if values
            .iter()
            .any(|v| v.abs() > MAX_ABS_G * STANDARD_GRAVITY_M_S2)
        {
            return self.reject(number, RejectReason::ValueOutOfRange, text);
        }
        let mut cause = if self.taken + self.timed == 0 && self.samples.line.is_empty() {
            Some(SegmentCause::CaptureStart)
        } else if self.reset_pending {
            Some(SegmentCause::BoardReset)
        } else {
            None
        };
        if let (Some(clock), Some(time)) = (self.clock.as_mut(), row.time) {
            match clock.push(time) {
                ClockStep::Next(t) => self.device_s.push(t),
                ClockStep::Restart(t) => {
                    cause = cause.or(Some(SegmentCause::ClockRestart));
                    self.device_s.push(t);
                }
                ClockStep::Backwards => {
                    return self.reject(number, RejectReason::TimestampNotMonotonic, text);
                }
                ClockStep::OutOfRange => {
                    return self.reject(number, RejectReason::InvalidNumber, text);
                }
            }
        }
        self.reset_pending = false;
        if let Some(cause) = cause {
            self.segments.push(Segment {
                start_index: self.timed + self.samples.line.len(),
                start_line: number,
                start_s: 0.0,
                cause,
            });
            self.previous_axes = None;
        }
        let printed = row.axes;
        if self.previous_axes == Some(printed) {
            self.duplicates.samples += 1;
            self.run_length += 1;
            if self.run_length == 2 {
                self.duplicates.runs += 1;
            }
            self.duplicates.longest_run = self.duplicates.longest_run.max(self.run_length);
        } else {
            self.run_length = 1;
        }
        self.previous_axes = Some(printed);
        self.max_decimals = self.max_decimals.max(row.finest_grid);
        self.off_grid_values += u64::from(row.off_grid);
        for (sum, value) in self.axis_sums.iter_mut().zip(values) {
            *sum += value;
        }
        self.samples.x_m_s2.push(values[0]);
        self.samples.y_m_s2.push(values[1]);
        self.samples.z_m_s2.push(values[2]);
        self.samples.line.push(number);
        match arrival_s {
            Some(t) if self.arrivals_complete => self.arrival_s.push(t),
            Some(_) => {}
            None => {
                self.arrivals_complete = false;
                self.arrival_s = Vec::new();
            }
        }
    }

    fn units(&self, grammar: &Grammar) -> PrintedUnit {
        self.options.units.unwrap_or_else(|| grammar.unit())
    }

    fn scale(&self) -> SensorScale {
        self.options.scale.unwrap_or(match self.grammar {
            Some(Grammar::Sparkfun) => SensorScale::TenBit16g,
            Some(Grammar::I2cdevlib) => SensorScale::TenBit2g,
            _ => SensorScale::FullResolution,
        })
    }

    fn unit_factor(&self, grammar: &Grammar) -> f64 {
        match self.units(grammar) {
            PrintedUnit::MetresPerSecondSquared => 1.0,
            PrintedUnit::StandardGravity => STANDARD_GRAVITY_M_S2,
            PrintedUnit::Counts => self.scale().lsb_m_s2(),
        }
    }

    fn reject(&mut self, line: u64, reason: RejectReason, bytes: &[u8]) {
        self.rejected_count += 1;
        self.rejected_by_reason[reason as usize] += 1;
        if self.rejected.len() < MAX_LISTED_LINES {
            let text: String = String::from_utf8_lossy(bytes)
                .chars()
                .take(REJECTED_TEXT_CHARS)
                .collect();
            self.rejected.push(Rejected { line, reason, text });
        }
    }

    /// The times of the buffered samples: along the [`Timeline`] when they resolve one
    /// by one (continuing the one [`Parser::take_timed`] started), else from their
    /// arrival times over the whole capture.
    fn resolve_times(&mut self) -> timebase::Resolved {
        let mode = self.timeline_mode();
        let continues = match (&self.timeline, mode) {
            (None, _) => true,
            (Some(timeline), Some(mode)) => timeline.mode() == mode,
            (Some(_), None) => false,
        };
        if !continues || self.time_base_changed {
            self.time_base_changed = true;
            let mut resolved = timebase::Resolved::untimed(None);
            resolved.warnings.push(Warning::new(
                WarningCode::TimeBaseChanged,
                "the capture changes how its samples are timed part-way (a time column that appears or \
                 disappears): split the file there and upload each part to a stream of its own",
            ));
            return resolved;
        }
        // A capture without samples has no time source, as `resolve` says of it.
        let untimed_empty = self.timeline.is_none() && self.samples.line.is_empty();
        if let Some(mode) = mode.filter(|_| !untimed_empty) {
            let t_s = self.time_buffered(mode);
            let mut resolved = timebase::Resolved::untimed(self.options.nominal_rate);
            if let Some(timeline) = &self.timeline {
                timeline.summarise(&mut resolved);
                resolved.start_arrival_s = self
                    .arrivals_complete
                    .then(|| timeline.first_arrival_s())
                    .flatten();
            }
            resolved.t_s = t_s;
            return resolved;
        }
        let starts: Vec<usize> = self.segments.iter().map(|s| s.start_index).collect();
        let resolved = timebase::resolve(
            &TimeInputs {
                arrival_s: self.arrivals_complete.then_some(self.arrival_s.as_slice()),
                segment_starts: &starts,
                nominal: self.options.nominal_rate,
            },
            self.samples.line.len(),
        );
        for segment in &mut self.segments {
            segment.start_s = resolved
                .t_s
                .get(segment.start_index)
                .copied()
                .unwrap_or(0.0);
        }
        resolved
    }

    fn build(mut self) -> ParsedCapture {
        let n = self.samples.line.len();
        let resolved = self.resolve_times();
        let last_t_s = match &self.timeline {
            Some(timeline) => timeline.last_t_s(),
            None => resolved.t_s.last().copied(),
        };
        let mut warnings = std::mem::take(&mut self.warnings);
        warnings.extend(resolved.warnings);
        let quantum_m_s2 = self.quantum_m_s2();
        let units = match &self.grammar {
            Some(grammar) => self.units(grammar),
            None => PrintedUnit::MetresPerSecondSquared,
        };
        match &self.grammar {
            None => warnings.push(Warning::new(WarningCode::FormatNotDetected, "no known sketch output format was recognised")),
            Some(grammar) if grammar.unit_assumed() && self.options.units.is_none() => warnings.push(Warning::new(
                WarningCode::UnitsAssumed,
                format!("the unit was not declared; assumed {} (declare it with a header suffix such as x_g or pass units)", units.name()),
            )),
            Some(_) => {}
        }
        if let Some(warning) = gravity_check(self.axis_sums, self.timed + n, units, self.scale()) {
            warnings.push(warning);
        }
        if n > 0 && self.duplicates.samples as f64 > DUPLICATE_WARNING_FRACTION * n as f64 {
            warnings.push(Warning::new(
                WarningCode::DuplicateSamples,
                format!(
                    "{} of {n} samples repeat the previous one (longest run {}): the sketch prints faster \
                     than the sensor updates",
                    self.duplicates.samples, self.duplicates.longest_run
                ),
            ));
        }
        if self.unterminated_last {
            warnings.push(Warning::new(
                WarningCode::UnterminatedLastLine,
                "the last line has no line ending and may be cut",
            ));
        }
        if self.rejected_count > self.rejected.len() as u64
            || self.skipped_count > self.skipped.len() as u64
        {
            warnings.push(Warning::new(
                WarningCode::ListTruncated,
                format!("only the first {MAX_LISTED_LINES} rejected and skipped lines are listed"),
            ));
        }
        self.rejected.sort_by_key(|r| r.line);
        // Every time base starts the first sample at 0 s.
        let duration_s = match (last_t_s, resolved.sample_rate_hz) {
            (Some(last), Some(rate)) => last + 1.0 / rate,
            _ => 0.0,
        };
        self.samples.t_s = resolved.t_s;
        let rejected_by_reason = self.rejected_by_reason();
        ParsedCapture {
            format: self.grammar.as_ref().map(Grammar::format),
            format_source: match self.options.format {
                FormatChoice::Auto => FormatSource::Detected,
                FormatChoice::Fixed(_) => FormatSource::Requested,
            },
            serial_monitor_timestamps: self.prefixed,
            units,
            scale: self.scale(),
            device_clock: self
                .clock
                .as_ref()
                .and(self.grammar.as_ref().and_then(Grammar::clock)),
            accepted: self.timed + n,
            samples: self.samples,
            lines: self.splitter.lines(),
            rejected: self.rejected,
            rejected_count: self.rejected_count,
            rejected_by_reason,
            skipped: self.skipped,
            skipped_count: self.skipped_count,
            time_source: resolved.source,
            sample_rate_hz: resolved.sample_rate_hz,
            jitter_s: resolved.jitter_s,
            start_arrival_s: resolved.start_arrival_s,
            duration_s,
            duplicates: self.duplicates,
            segments: self.segments,
            quantum_m_s2,
            off_grid_values: self.off_grid_values,
            decimal_separator: self
                .grammar
                .as_ref()
                .map_or(DecimalSeparator::Point, Grammar::decimal_separator),
            field_separator: self.grammar.as_ref().and_then(Grammar::field_separator),
            warnings,
        }
    }
}

/// Mean acceleration vector magnitude vs 1 g: catches a wrong unit or scale.
/// Any orientation at rest (and any zero-mean vibration) reads |mean a| = g.
fn gravity_check(
    sums: [f64; 3],
    n: usize,
    units: PrintedUnit,
    scale: SensorScale,
) -> Option<Warning> {
    const MIN_SAMPLES: usize = 10;
    if n < MIN_SAMPLES {
        return None;
    }
    let [x, y, z] = sums.map(|sum| sum / n as f64);
    let magnitude_g = (x.powi(2) + y.powi(2) + z.powi(2)).sqrt() / STANDARD_GRAVITY_M_S2;
    if (0.7..=1.3).contains(&magnitude_g) {
        return None;
    }
    let hint = match units {
        PrintedUnit::Counts => format!(
            "check the sensor scale (used {scale:?}, {} LSB/g)",
            scale.lsb_per_g()
        ),
        PrintedUnit::MetresPerSecondSquared if (0.07..=0.13).contains(&magnitude_g) => {
            "the values look like g: pass units g".to_string()
        }
        _ => "check the unit".to_string(),
    };
    Some(Warning::new(
        WarningCode::GravityMismatch,
        format!("gravity reads {magnitude_g:.3} g; {hint}"),
    ))
}

/// Parses a complete capture held in memory, on every core the process may use
/// (see [`Parser::feed_in_parallel`]); the result is the same as from one
/// [`Parser::feed`].
pub fn parse_bytes(bytes: &[u8], options: ParseOptions) -> ParsedCapture {
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let mut parser = Parser::new(options);
    parser.feed_in_parallel(bytes, threads);
    parser.finish()
}

/// Bytes of a capture read by [`Parser::feed`] alone before the rest is split among
/// threads: enough for the detector and the first rows to settle the layout.
const PARALLEL_HEAD_BYTES: usize = 64 << 10;
/// Bytes each reading thread takes at a time (a block ends at the last line feed in it).
const PARALLEL_BLOCK_BYTES: usize = 2 << 20;

/// A block of a capture read by [`Parser::read_in_parallel`].
struct Block {
    /// Its bytes are `bytes[..len]`; what follows is the start of the next block's.
    bytes: Vec<u8>,
    len: usize,
    /// It ends just after a line feed (else: the capture's last bytes, or a run of
    /// a block's length without one, fed as they are).
    whole_lines: bool,
    /// Its lines as a worker read them ahead (a spare buffer until then).
    lines: Vec<ReadAhead>,
}

impl Block {
    fn text(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// A line of a [`Block`] read ahead by a worker thread of [`Parser::read_in_parallel`].
struct ReadAhead {
    /// The row of bare numbers it holds ([`csv::RowReader::read`]); `None` for any
    /// other line, left to the general path.
    row: Option<csv::PlainRow>,
    /// Its bytes in the block, without the terminator.
    start: u32,
    end: u32,
}

/// The lines of `block` (which ends with a line feed), each read as a plain row
/// where it is one.
fn read_ahead(rows: &csv::RowReader, block: &[u8], out: &mut Vec<ReadAhead>) {
    out.clear();
    let mut at = 0;
    while let Some(offset) = memchr::memchr2(b'\n', b'\r', &block[at..]) {
        let end = at + offset;
        let line = &block[at..end];
        out.push(ReadAhead {
            row: (line.len() <= lines::MAX_LINE_BYTES)
                .then(|| rows.read(line))
                .flatten(),
            start: at as u32,
            end: end as u32,
        });
        let crlf = block[end] == b'\r' && block.get(end + 1) == Some(&b'\n');
        at = end + 1 + usize::from(crlf);
    }
    debug_assert_eq!(at, block.len(), "a block ends with a line feed");
}

/// Reads `reader` into blocks cut after their last line feed and hands them to the
/// workers in turn; returns the reader's error, if any (the blocks before it are sent).
fn cut_blocks(
    mut reader: impl std::io::Read,
    block_bytes: usize,
    workers: &[std::sync::mpsc::SyncSender<Block>],
    recycled: &std::sync::mpsc::Receiver<Block>,
) -> std::io::Result<()> {
    use std::io::Read;
    let mut workers = workers.iter().cycle();
    let mut send = |block: Block| {
        let worker = workers.next().expect("a cycle of at least one worker");
        block.len == 0 || worker.send(block).is_ok()
    };
    // Blocks the parser is done with come back: a capture of any length is read into
    // the same few buffers (fresh pages cost a fault each, and freeing them an unmap).
    let spare = || {
        recycled.try_recv().unwrap_or_else(|_| Block {
            bytes: Vec::with_capacity(block_bytes + lines::MAX_LINE_BYTES),
            len: 0,
            whole_lines: false,
            lines: Vec::new(),
        })
    };
    let mut previous: Option<Block> = None;
    loop {
        let mut block = spare();
        block.bytes.clear();
        // The partial line after the previous block's last line feed opens this one.
        if let Some(previous) = previous.take() {
            block
                .bytes
                .extend_from_slice(&previous.bytes[previous.len..]);
            if !send(previous) {
                return Ok(());
            }
        }
        let read = (&mut reader)
            .take(block_bytes as u64)
            .read_to_end(&mut block.bytes)?;
        let at_end = read < block_bytes;
        match memchr::memrchr(b'\n', &block.bytes) {
            Some(last) => {
                block.len = last + 1;
                block.whole_lines = true;
            }
            // A block's length without a line feed: fed as it is.
            None => {
                block.len = block.bytes.len();
                block.whole_lines = false;
            }
        }
        if at_end {
            // The capture's last bytes after its last line feed are a block of their own.
            let tail = block.bytes.split_off(block.len);
            let sent = send(block);
            if sent {
                send(Block {
                    len: tail.len(),
                    bytes: tail,
                    whole_lines: false,
                    lines: Vec::new(),
                });
            }
            return Ok(());
        }
        previous = Some(block);
    }
}

/// Reads until `buffer` is full or the reader ends; the bytes read.
fn read_up_to(reader: &mut impl std::io::Read, buffer: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buffer.len() {
        match reader.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Parses a capture from a reader (a file), on every core the process may use (see
/// [`Parser::read_in_parallel`]); `expected_len` is its length in bytes, when known.
///
/// # Errors
/// The reader's I/O error; what was read before it is lost.
pub fn parse_reader(
    reader: impl std::io::Read + Send,
    expected_len: Option<u64>,
    options: ParseOptions,
) -> std::io::Result<ParsedCapture> {
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let mut parser = Parser::new(options);
    parser.read_in_parallel(reader, expected_len, threads)?;
    Ok(parser.finish())
}
