//! `vibrolab simulate`: a virtual Arduino that prints a seeded simulated ADXL345
//! recording ([`crate::scenario`]) the way a real sketch prints it, to a pty
//! (one end of a `socat` pair, for the gateway) or to stdout.
//!
//! Each format reproduces its sketch's bytes (`docs/sensors/formats.md`):
//! labels, separators, the startup banner where the sketch prints one, CRLF
//! line ends (`Serial.println`) and `Print::print(float)`'s rounding (float32,
//! add `0.5·10^-2`, truncate). The *values* are the simulated acceleration
//! ([`SimulatedSample::m_s2`]) expressed in the unit the parser reads for the
//! format, so a parsed capture equals the simulation within one half of the
//! printed resolution:
//!
//! ```text
//! adafruit_sensortest  X: 3.22  Y: -1.84  Z: 10.28  m/s^2 ␍␊   m/s², 2 decimals (± 0.005)
//! serial_plotter       x:0.35,y:3.14,z:10.08␍␊                 m/s², 2 decimals (± 0.005)
//! sparkfun_example     -10, -6, 32␍␊                           round(a / (g₀/32)), 10-bit ±16 g
//! csv                  t_ms,x,y,z␍␊ then 12,69,103,267␍␊       millis(), round(a / (g₀/256))
//! ```
//!
//! Deliberate differences from the hardware: the Adafruit library's assumed
//! 4 mg/LSB (which makes 1 g print ≈ 10.04) is not reproduced, and counts are the
//! simulated acceleration re-expressed at the parser's typical 256 (32) LSB/g,
//! not the simulation's 3.9 mg full-resolution register value; a virtual sensor
//! is a calibrated one. SparkFun `*** … ***` interrupt messages are not printed.
//!
//! Pacing: sample `i` is written at `start + i / rate` (real time), or as fast
//! as the writer accepts.

use std::fmt::Write as _;
use std::fs::OpenOptions;
use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;
use std::time::{Duration, Instant};

use analysis::Error;
use analysis::units::STANDARD_GRAVITY_M_S2;
use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::ingest::parse::Format;
use crate::scenario::{SimulatedSample, Simulation};

/// Options of `vibrolab simulate`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("output").required(true).args(["pty", "stdout"])))]
pub struct SimulateArgs {
    /// Write to this path (one end of a `socat` pty pair); paced in real time.
    #[arg(long)]
    pub pty: Option<PathBuf>,
    /// Write to stdout, as fast as possible unless --realtime.
    #[arg(long)]
    pub stdout: bool,
    /// adafruit_sensortest, serial_plotter, sparkfun_example or csv.
    #[arg(long, default_value = "adafruit_sensortest")]
    pub format: SketchFormat,
    /// Data rate (Hz), 1 to 3200.
    #[arg(long, default_value_t = 400.0)]
    pub rate: f64,
    /// at_rest, drill_empty, drill_wood, drill_concrete, scooter_asphalt or scooter_pavers.
    #[arg(long, default_value = "drill_empty")]
    pub scenario: crate::scenario::Scenario,
    /// drill (handle), elbow, knee or scooter (deck).
    #[arg(long, default_value = "drill")]
    pub placement: crate::scenario::Placement,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds (default: never with --pty, 10 s with --stdout).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Pace the samples in real time (the default with --pty).
    #[arg(long, conflicts_with = "no_realtime")]
    pub realtime: bool,
    /// Write as fast as possible (the default with --stdout).
    #[arg(long)]
    pub no_realtime: bool,
}

/// `Serial.println`'s line end on the wire.
pub const CRLF: &str = "\r\n";

/// Output formats the virtual Arduino can print.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SketchFormat {
    /// Adafruit_ADXL345 `sensortest.ino` (with its banner), m/s², 2 decimals.
    AdafruitSensortest,
    /// Serial Plotter `x:…,y:…,z:…`, m/s², 2 decimals, no banner.
    SerialPlotter,
    /// SparkFun example with the x/y/z prints enabled: `x, y, z` 10-bit ±16 g counts.
    SparkfunExample,
    /// `t_ms,x,y,z` header, then `millis()` and full-resolution counts.
    Csv,
}

impl SketchFormat {
    /// Every format, in declaration order.
    pub const ALL: [SketchFormat; 4] = [
        SketchFormat::AdafruitSensortest,
        SketchFormat::SerialPlotter,
        SketchFormat::SparkfunExample,
        SketchFormat::Csv,
    ];

    /// The snake_case name (as `--format` takes it).
    pub fn as_str(self) -> &'static str {
        match self {
            SketchFormat::AdafruitSensortest => "adafruit_sensortest",
            SketchFormat::SerialPlotter => "serial_plotter",
            SketchFormat::SparkfunExample => "sparkfun_example",
            SketchFormat::Csv => "csv",
        }
    }

    /// The parser format this output is detected as.
    pub fn format(self) -> Format {
        match self {
            SketchFormat::AdafruitSensortest => Format::AdafruitSensortest,
            SketchFormat::SerialPlotter => Format::SerialPlotter,
            SketchFormat::SparkfunExample => Format::SparkfunExample,
            SketchFormat::Csv => Format::Csv,
        }
    }

    /// Half of one printed unit in m/s²: the largest rounding error of a
    /// printed value (before float32 effects, see [`print_float`]).
    pub fn half_resolution_m_s2(self) -> f64 {
        match self {
            SketchFormat::AdafruitSensortest | SketchFormat::SerialPlotter => 0.005,
            SketchFormat::SparkfunExample => SPARKFUN_LSB_M_S2 / 2.0,
            SketchFormat::Csv => FULL_RES_LSB_M_S2 / 2.0,
        }
    }
}

impl FromStr for SketchFormat {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        SketchFormat::ALL
            .into_iter()
            .find(|f| f.as_str() == s)
            .ok_or_else(|| {
                let names: Vec<_> = SketchFormat::ALL.iter().map(|f| f.as_str()).collect();
                Error::invalid(
                    "format",
                    format!("unknown format {s:?}; one of {}", names.join(", ")),
                )
            })
    }
}

/// One count of the SparkFun example's 10-bit ±16 g mode as the parser reads
/// it: g₀ / 32 LSB/g (datasheet typical) = 0.306 m/s².
pub const SPARKFUN_LSB_M_S2: f64 = STANDARD_GRAVITY_M_S2 / 32.0;
/// Counts limits of the 10-bit ±16 g mode.
const SPARKFUN_LIMITS: (f64, f64) = (-512.0, 511.0);
/// One full-resolution count as the parser reads it: g₀ / 256 LSB/g = 0.0383 m/s².
pub const FULL_RES_LSB_M_S2: f64 = STANDARD_GRAVITY_M_S2 / 256.0;
/// Counts limits of full resolution at ±16 g.
const FULL_RES_LIMITS: (f64, f64) = (-4096.0, 4095.0);

/// `Print::printFloat(number, digits)` of `ArduinoCore-avr` `Print.cpp`, in
/// float32 (AVR `double`): `nan`, `inf`, `ovf` beyond ±4294967040, else sign,
/// then `|x| + 0.5·10^-digits` truncated to an integer part and `digits`
/// decimals, one digit at a time.
pub fn print_float(out: &mut String, number: f32, digits: u8) {
    if number.is_nan() {
        out.push_str("nan");
        return;
    }
    if number.is_infinite() {
        out.push_str("inf");
        return;
    }
    if !(-4_294_967_040.0..=4_294_967_040.0).contains(&number) {
        out.push_str("ovf");
        return;
    }
    let mut number = number;
    if number < 0.0 {
        out.push('-');
        number = -number;
    }
    let mut rounding: f32 = 0.5;
    for _ in 0..digits {
        rounding /= 10.0;
    }
    number += rounding;
    // `unsigned long int_part = (unsigned long)number;` (truncation).
    let int_part = number as u32;
    let mut remainder = number - int_part as f32;
    let _ = write!(out, "{int_part}");
    if digits > 0 {
        out.push('.');
    }
    for _ in 0..digits {
        remainder *= 10.0;
        let to_print = remainder as u32;
        let _ = write!(out, "{to_print}");
        remainder -= to_print as f32;
    }
}

/// An acceleration as counts of `lsb_m_s2`, rounded half away from zero and
/// clamped to the mode's limits.
fn counts(a_m_s2: f64, lsb_m_s2: f64, (low, high): (f64, f64)) -> i32 {
    (a_m_s2 / lsb_m_s2).round().clamp(low, high) as i32
}

/// The lines the sketch prints before its first sample (each with its CRLF),
/// for a data rate of `sample_rate_hz`.
pub fn banner(format: SketchFormat, sample_rate_hz: f64) -> String {
    match format {
        SketchFormat::AdafruitSensortest => {
            let lines = [
                "Accelerometer Test",
                "",
                "------------------------------------",
                "Sensor:       ADXL345",
                "Driver Ver:   1",
                "Unique ID:    12345",
                "Max Value:    -156.91 m/s^2",
                "Min Value:    156.91 m/s^2",
                "Resolution:   0.04 m/s^2",
                "------------------------------------",
                "",
            ];
            let mut out = String::new();
            for line in lines {
                out.push_str(line);
                out.push_str(CRLF);
            }
            // displayDataRate(): Serial.print("800 "); Serial.println(" Hz");
            let _ = write!(
                out,
                "Data Rate:    {}  Hz{CRLF}",
                adxl345_data_rate(sample_rate_hz)
            );
            // displayRange(): the sketch sets ±16 g.
            let _ = write!(out, "Range:         +/- 16  g{CRLF}{CRLF}");
            out
        }
        SketchFormat::SparkfunExample => {
            format!("SparkFun ADXL345 Accelerometer Hook Up Guide Example{CRLF}{CRLF}")
        }
        SketchFormat::Csv => format!("t_ms,x,y,z{CRLF}"),
        SketchFormat::SerialPlotter => String::new(),
    }
}

/// The label `displayDataRate()` prints for the lowest ADXL345 output data rate
/// (BW_RATE codes, datasheet Table 7) at or above `sample_rate_hz`.
pub fn adxl345_data_rate(sample_rate_hz: f64) -> &'static str {
    const RATES: [(f64, &str); 16] = [
        (0.10, "0.10"),
        (0.20, "0.20"),
        (0.39, "0.39"),
        (0.78, "0.78"),
        (1.56, "1.56"),
        (3.13, "3.13"),
        (6.25, "6.25"),
        (12.5, "12.5"),
        (25.0, "25"),
        (50.0, "50"),
        (100.0, "100"),
        (200.0, "200"),
        (400.0, "400"),
        (800.0, "800"),
        (1600.0, "1600"),
        (3200.0, "3200"),
    ];
    RATES
        .iter()
        .find(|(hz, _)| *hz >= sample_rate_hz)
        .map_or("3200", |(_, label)| label)
}

/// Appends one sample line (with its CRLF) as the sketch prints it;
/// `sample_rate_hz` gives the `millis()` of the CSV time column,
/// `⌊index · 1000 / rate⌋`.
pub fn format_sample(
    out: &mut String,
    format: SketchFormat,
    sample: &SimulatedSample,
    sample_rate_hz: f64,
) {
    let [x, y, z] = sample.m_s2();
    match format {
        SketchFormat::AdafruitSensortest => {
            out.push_str("X: ");
            print_float(out, x as f32, 2);
            out.push_str("  Y: ");
            print_float(out, y as f32, 2);
            out.push_str("  Z: ");
            print_float(out, z as f32, 2);
            out.push_str("  m/s^2 ");
        }
        SketchFormat::SerialPlotter => {
            out.push_str("x:");
            print_float(out, x as f32, 2);
            out.push_str(",y:");
            print_float(out, y as f32, 2);
            out.push_str(",z:");
            print_float(out, z as f32, 2);
        }
        SketchFormat::SparkfunExample => {
            let [cx, cy, cz] = [x, y, z].map(|a| counts(a, SPARKFUN_LSB_M_S2, SPARKFUN_LIMITS));
            let _ = write!(out, "{cx}, {cy}, {cz}");
        }
        SketchFormat::Csv => {
            let millis = (sample.index as f64 * 1000.0 / sample_rate_hz).floor() as u64;
            let [cx, cy, cz] = [x, y, z].map(|a| counts(a, FULL_RES_LSB_M_S2, FULL_RES_LIMITS));
            let _ = write!(out, "{millis},{cx},{cy},{cz}");
        }
    }
    out.push_str(CRLF);
}

/// Number of samples in `duration_s` at `sample_rate_hz` (`None`: endless).
///
/// # Errors
/// [`Error::InvalidParameter`] `duration` unless finite and ≥ 0.
pub fn sample_count(duration_s: Option<f64>, sample_rate_hz: f64) -> Result<Option<u64>, Error> {
    match duration_s {
        None => Ok(None),
        Some(d) if d.is_finite() && d >= 0.0 && d * sample_rate_hz < u64::MAX as f64 => {
            Ok(Some((d * sample_rate_hz).round() as u64))
        }
        Some(d) => Err(Error::invalid(
            "duration",
            format!("must be a finite number of seconds ≥ 0, got {d}"),
        )),
    }
}

/// Writes the banner and `count` samples (endless for `None`) to `out`, each
/// sample at `start + index / rate` when `realtime`.
///
/// # Errors
/// The writer's error.
pub fn stream(
    out: &mut dyn Write,
    format: SketchFormat,
    simulation: &Simulation,
    count: Option<u64>,
    realtime: bool,
) -> io::Result<()> {
    let rate = simulation.sample_rate_hz();
    let start = Instant::now();
    let mut line = banner(format, rate);
    out.write_all(line.as_bytes())?;
    out.flush()?;
    for sample in simulation.samples() {
        if count.is_some_and(|n| sample.index >= n) {
            break;
        }
        if realtime {
            let due = start + Duration::from_secs_f64(sample.index as f64 / rate);
            let now = Instant::now();
            if due > now {
                out.flush()?;
                std::thread::sleep(due - now);
            }
        }
        line.clear();
        format_sample(&mut line, format, &sample, rate);
        out.write_all(line.as_bytes())?;
    }
    out.flush()
}

/// `vibrolab simulate`.
///
/// # Errors
/// Invalid `--rate`/`--duration`, or the pty cannot be opened or written.
pub fn run(args: &SimulateArgs) -> anyhow::Result<ExitCode> {
    let simulation = Simulation::new(args.scenario, args.placement, args.rate, args.seed)
        .map_err(|e| anyhow::anyhow!("--rate: {e}"))?;
    let to_pty = args.pty.is_some();
    let duration_s = args.duration.or((!to_pty).then_some(10.0));
    let count = sample_count(duration_s, args.rate).map_err(|e| anyhow::anyhow!("--{e}"))?;
    let realtime = if args.realtime {
        true
    } else if args.no_realtime {
        false
    } else {
        to_pty
    };
    let result = match &args.pty {
        Some(link) => {
            let file = OpenOptions::new()
                .write(true)
                .open(link)
                .with_context(|| format!("--pty: opening {}", link.display()))?;
            let mut writer = io::BufWriter::new(file);
            stream(&mut writer, args.format, &simulation, count, realtime)
        }
        None => {
            let stdout = io::stdout();
            let mut writer = io::BufWriter::new(stdout.lock());
            stream(&mut writer, args.format, &simulation, count, realtime)
        }
    };
    match result {
        Ok(()) => Ok(ExitCode::SUCCESS),
        // The reader went away (`| head`, the gateway closed): a normal end.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        Err(e) => Err(anyhow::Error::new(e).context("writing the simulated stream")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn printed(x: f32, digits: u8) -> String {
        let mut s = String::new();
        print_float(&mut s, x, digits);
        s
    }

    // Expected strings follow Print.cpp's algorithm by hand: sign, then
    // |x| + 0.005 truncated (formats.md §0: "a float between −0.005 and 0 prints -0.00").
    #[test]
    fn print_float_matches_the_arduino_core() {
        assert_eq!(printed(3.22, 2), "3.22");
        assert_eq!(printed(-1.84, 2), "-1.84");
        assert_eq!(printed(10.28, 2), "10.28");
        assert_eq!(printed(1.999, 2), "2.00"); // Print.cpp's own comment
        assert_eq!(printed(-0.001, 2), "-0.00");
        assert_eq!(printed(0.0, 2), "0.00");
        assert_eq!(printed(-156.9064, 2), "-156.91");
        assert_eq!(printed(0.03923, 2), "0.04");
        assert_eq!(printed(7.0, 0), "7");
        assert_eq!(printed(f32::NAN, 2), "nan");
        assert_eq!(printed(f32::INFINITY, 2), "inf");
        assert_eq!(printed(5e9, 2), "ovf");
        assert_eq!(printed(-5e9, 2), "ovf");
    }

    fn sample(counts: [i16; 3]) -> SimulatedSample {
        SimulatedSample { index: 5, counts }
    }

    #[test]
    fn adafruit_line_has_the_sketch_spacing() {
        let mut s = String::new();
        // 0 counts → 0.00; 256 counts × 0.0039 × 9.80665 = 9.791 → "9.79".
        format_sample(
            &mut s,
            SketchFormat::AdafruitSensortest,
            &sample([0, -1, 256]),
            400.0,
        );
        // −1 count = −0.0382 m/s² → "-0.04".
        assert_eq!(s, "X: 0.00  Y: -0.04  Z: 9.79  m/s^2 \r\n");
    }

    #[test]
    fn plotter_line() {
        let mut s = String::new();
        format_sample(
            &mut s,
            SketchFormat::SerialPlotter,
            &sample([0, -1, 256]),
            400.0,
        );
        assert_eq!(s, "x:0.00,y:-0.04,z:9.79\r\n");
    }

    #[test]
    fn sparkfun_counts_are_32_lsb_per_g() {
        let mut s = String::new();
        // 256 full-res counts = 0.9984 g → 31.95 → 32; 8 → 0.999 → 1; −4 → −0.4992 → 0.
        format_sample(
            &mut s,
            SketchFormat::SparkfunExample,
            &sample([8, -4, 256]),
            400.0,
        );
        assert_eq!(s, "1, 0, 32\r\n");
    }

    #[test]
    fn csv_row_has_millis_and_256_lsb_per_g_counts() {
        let mut s = String::new();
        // index 5 at 400 Hz = 12.5 ms → millis() 12; 256 × 0.0039 × 256 = 255.59 → 256.
        format_sample(&mut s, SketchFormat::Csv, &sample([1, -100, 256]), 400.0);
        // −100 × 0.0039 × 256 = −99.84 → −100.
        assert_eq!(s, "12,1,-100,256\r\n");
    }

    #[test]
    fn banners() {
        let adafruit = banner(SketchFormat::AdafruitSensortest, 400.0);
        assert!(adafruit.starts_with("Accelerometer Test\r\n\r\n---"));
        assert!(adafruit.contains("\r\nData Rate:    400  Hz\r\nRange:         +/- 16  g\r\n\r\n"));
        assert_eq!(adafruit.matches("\r\n").count(), 14);
        assert_eq!(banner(SketchFormat::Csv, 400.0), "t_ms,x,y,z\r\n");
        assert_eq!(banner(SketchFormat::SerialPlotter, 400.0), "");
        assert_eq!(adxl345_data_rate(100.0), "100");
        assert_eq!(adxl345_data_rate(500.0), "800");
        assert_eq!(adxl345_data_rate(10.0), "12.5");
    }

    #[test]
    fn counts_clamp_at_the_range() {
        assert_eq!(counts(1e4, SPARKFUN_LSB_M_S2, SPARKFUN_LIMITS), 511);
        assert_eq!(counts(-1e4, SPARKFUN_LSB_M_S2, SPARKFUN_LIMITS), -512);
    }

    #[test]
    fn sample_count_and_bad_duration() {
        assert_eq!(sample_count(Some(2.0), 400.0).unwrap(), Some(800));
        assert_eq!(sample_count(None, 400.0).unwrap(), None);
        assert!(sample_count(Some(-1.0), 400.0).is_err());
        assert!(sample_count(Some(f64::NAN), 400.0).is_err());
        assert!("nope".parse::<SketchFormat>().is_err());
        assert_eq!(
            "sparkfun_example".parse::<SketchFormat>().unwrap(),
            SketchFormat::SparkfunExample
        );
    }
}
