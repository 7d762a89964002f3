//! Dirty-data cases, built from the fixture lines of formats.md.

use super::*;

fn parse(text: &[u8]) -> ParsedCapture {
    parse_bytes(text, ParseOptions::default())
}

fn reasons(capture: &ParsedCapture) -> Vec<(u64, RejectReason)> {
    capture
        .rejected
        .iter()
        .map(|r| (r.line, r.reason))
        .collect()
}

fn adafruit_line(x: f64) -> String {
    format!("X: {x:.2}  Y: -3.33  Z: 10.16  m/s^2 \r\n")
}

const ADAFRUIT_BANNER: &str = "Accelerometer Test\r\n\r\n------------------------------------\r\nSensor:       ADXL345\r\n\
Driver Ver:   1\r\nUnique ID:    12345\r\nMax Value:    -156.91 m/s^2\r\nMin Value:    156.91 m/s^2\r\n\
Resolution:   0.04 m/s^2\r\n------------------------------------\r\n\r\nData Rate:    100  Hz\r\n\
Range:         +/- 16  g\r\n\r\n";

fn accounted(capture: &ParsedCapture) -> bool {
    capture.accepted as u64 + capture.rejected_count + capture.skipped_count == capture.lines
}

#[test]
fn wrong_baud_garbage_and_nul_runs_are_rejected_not_fatal() {
    let mut bytes = vec![
        0xF8, 0x80, 0x1C, 0xE0, 0xFF, b'\n', 0, 0, 0, 0, b'\r', b'\n',
    ];
    bytes.extend_from_slice(ADAFRUIT_BANNER.as_bytes());
    bytes.extend_from_slice(adafruit_line(4.43).as_bytes());
    bytes.extend_from_slice(b"\0\0X: 1.00  Y: 2.00  Z: 3.00  m/s^2 \r\n");
    bytes.extend_from_slice(adafruit_line(4.47).as_bytes());
    let capture = parse(&bytes);
    assert_eq!(capture.format, Some(Format::AdafruitSensortest));
    assert_eq!(capture.accepted, 2);
    let got = reasons(&capture);
    assert_eq!(got[0], (1, RejectReason::NotText));
    assert_eq!(got[1], (2, RejectReason::NotText));
    assert_eq!(got.last(), Some(&(18, RejectReason::NotText)));
    assert!(accounted(&capture));
}

#[test]
fn reset_banner_mid_stream_starts_a_new_segment() {
    let mut text = String::from(ADAFRUIT_BANNER);
    for i in 0..5 {
        text += &adafruit_line(f64::from(i));
    }
    text += "X: 1.00  Y: 2.";
    text += ADAFRUIT_BANNER;
    for i in 0..3 {
        text += &adafruit_line(f64::from(i));
    }
    let options = ParseOptions {
        nominal_rate: SampleRate::new(2.0).ok(),
        ..ParseOptions::default()
    };
    let capture = parse_bytes(text.as_bytes(), options);
    assert_eq!(capture.accepted, 8);
    assert_eq!(capture.segments.len(), 2);
    assert_eq!(capture.segments[1].cause, SegmentCause::BoardReset);
    assert_eq!(capture.segments[1].start_index, 5);
    // The cut line merged with "Accelerometer Test" still marks the reset.
    assert_eq!(
        capture
            .rejected
            .iter()
            .filter(|r| r.reason == RejectReason::StartupBanner)
            .count(),
        22
    );
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::ResetGapUnknown)
    );
    assert!(accounted(&capture));
}

#[test]
fn csv_reset_restarts_the_device_clock() {
    let text = "t_ms,x,y,z\r\n100,1,2,256\r\n102,1,2,256\r\n105,1,2,257\r\nt_ms,x,y,z\r\n12,3,4,255\r\n14,3,4,255\r\n";
    let capture = parse(text.as_bytes());
    assert_eq!(capture.accepted, 5);
    assert_eq!(
        reasons(&capture),
        vec![(1, RejectReason::CsvHeader), (5, RejectReason::CsvHeader)]
    );
    assert_eq!(capture.segments.len(), 2);
    let t = &capture.samples.t_s;
    assert!(t.windows(2).all(|w| w[1] > w[0]), "{t:?}");
    assert!(
        (t[4] - t[3] - 0.002).abs() < 1e-12,
        "device steps kept inside a segment"
    );
    assert_eq!(capture.duplicates.samples, 2);
}

#[test]
fn silent_clock_restart_and_small_backsteps() {
    let text = "t_ms,x,y,z\r\n5000,1,2,3\r\n5002,1,2,3\r\n4999,1,2,3\r\n5005,1,2,3\r\n10,1,2,3\r\n12,1,2,3\r\n";
    let capture = parse(text.as_bytes());
    assert_eq!(
        reasons(&capture)[1],
        (4, RejectReason::TimestampNotMonotonic)
    );
    assert_eq!(capture.segments.len(), 2);
    assert_eq!(capture.segments[1].cause, SegmentCause::ClockRestart);
    assert_eq!(capture.accepted, 5);
}

#[test]
fn millis_wrap_in_a_csv_is_continuous() {
    let text = "t_ms,x,y,z\n4294967290,1,2,3\n4294967293,1,2,3\n0,1,2,3\n3,1,2,3\n";
    let capture = parse(text.as_bytes());
    assert_eq!(capture.accepted, 4);
    assert_eq!(capture.segments.len(), 1);
    // 4294967293 → 0 is 3 ms forward across 2³².
    let t = &capture.samples.t_s;
    assert!(
        (t[2] - 0.006).abs() < 1e-9 && (t[3] - 0.009).abs() < 1e-9,
        "{t:?}"
    );
}

#[test]
fn micros_column_and_declared_units() {
    let text = "t_us,ax_g,ay_g,az_g\r\n1000,0.01,-0.02,1.00\r\n3500,0.02,-0.02,1.01\r\n6000,0.01,-0.01,0.99\r\n";
    let capture = parse(text.as_bytes());
    assert_eq!(capture.device_clock, Some(DeviceClock::Micros));
    assert_eq!(capture.units, PrintedUnit::StandardGravity);
    assert!((capture.sample_rate_hz.unwrap() - 400.0).abs() < 1e-9);
    assert!((capture.samples.z_m_s2[0] - STANDARD_GRAVITY_M_S2).abs() < 1e-12);
    assert!((capture.quantum_m_s2 - 0.01 * STANDARD_GRAVITY_M_S2).abs() < 1e-15);
    assert!(
        !capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::UnitsAssumed)
    );
}

#[test]
fn nan_ovf_events_missing_extra_and_merged() {
    let text = "SparkFun ADXL345 Accelerometer Hook Up Guide Example\r\n\r\n-10, -6, 32\r\nnan, 1, 2\r\n\
*** TAP ***\r\n-10, -6\r\n-10, -6, 32, 4\r\n1.5, 2, 3\r\n-10, -6, 32\r\n";
    let capture = parse(text.as_bytes());
    assert_eq!(capture.format, Some(Format::SparkfunExample));
    assert_eq!(
        reasons(&capture),
        vec![
            (1, RejectReason::StartupBanner),
            (4, RejectReason::NonFiniteValue),
            (5, RejectReason::SensorEvent),
            (6, RejectReason::MissingField),
            (7, RejectReason::ExtraField),
            (8, RejectReason::InvalidNumber),
        ]
    );
    assert_eq!(capture.accepted, 2);
    let merged = parse(format!("{ADAFRUIT_BANNER}X: 1.00  Y: 2.00  Z: 3X: 1.00  Y: 2.00  Z: 3.00  m/s^2 \r\nX: ovf  Y: 2.00  Z: 3.00  m/s^2 \r\n").as_bytes());
    assert_eq!(
        reasons(&merged)[11..],
        [
            (15, RejectReason::MergedLines),
            (16, RejectReason::NonFiniteValue)
        ]
    );
}

#[test]
fn lf_cr_endings_make_empty_lines() {
    let capture =
        parse(b"x:1.00,y:2.00,z:9.81\n\rx:1.00,y:2.00,z:9.81\n\rx:1.10,y:2.00,z:9.81\n\r");
    assert_eq!(capture.lines, 6);
    assert_eq!(capture.skipped, vec![2, 4, 6]);
    assert_eq!(capture.accepted, 3);
}

#[test]
fn serial_monitor_prefix_gives_arrival_times() {
    // IDE 1.8: one timestamp per received chunk; here 4 lines per 10 ms chunk at 400 Hz.
    let mut text = String::new();
    for i in 0..400u32 {
        let ms = 45_296_000 + (i / 4) * 10 + 3;
        let stamp = format!(
            "{:02}:{:02}:{:02}.{:03}",
            ms / 3_600_000,
            ms / 60_000 % 60,
            ms / 1000 % 60,
            ms % 1000
        );
        text += &format!(
            "{stamp} -> x:{:.2},y:0.00,z:9.81\r\n",
            f64::from(i % 7) * 0.1
        );
    }
    let capture = parse(text.as_bytes());
    assert!(capture.serial_monitor_timestamps);
    assert_eq!(capture.format, Some(Format::SerialPlotter));
    assert_eq!(capture.time_source, TimeSource::ArrivalTimes);
    // Chunk quantisation: slope of arrival vs index is 10 ms / 4 lines = 400 Hz.
    let rate = capture.sample_rate_hz.unwrap();
    assert!((rate / 400.0 - 1.0).abs() < 1e-3, "{rate}");
    // Residuals of a 4-step staircase about its line: std ≈ 1.1 ms (√(5/4)·2.5 ms/... ≤ 5 ms).
    let jitter = capture.jitter_s.unwrap();
    assert!(jitter > 0.5e-3 && jitter < 5e-3, "{jitter}");
    assert_eq!(capture.accepted, 400);
}

#[test]
fn arrival_times_from_feed_at_with_nominal_rate() {
    let options = ParseOptions {
        nominal_rate: SampleRate::new(100.0).ok(),
        ..ParseOptions::default()
    };
    let mut parser = Parser::new(options);
    for chunk in 0..50 {
        let lines: String = (0..2)
            .map(|k| format!("accel:\t{}\t-116\t258\r\n", chunk * 2 + k))
            .collect();
        parser.feed_at(lines.as_bytes(), 100.0 + f64::from(chunk) * 0.02 + 0.004);
    }
    let capture = parser.finish();
    assert_eq!(capture.format, Some(Format::I2cdevlibRaw));
    assert_eq!(capture.scale, SensorScale::TenBit2g);
    assert_eq!(capture.time_source, TimeSource::ArrivalTimes);
    // Lines 2k and 2k+1 arrive together at 100.004 + 0.02 k: line 2k+1 was
    // sampled no later than that, so line 0 no later than 100.004 − 0.01.
    assert!((capture.start_arrival_s.unwrap() - 99.994).abs() < 1e-9);
    assert!((capture.samples.t_s[99] - 0.99).abs() < 1e-9);
}

#[test]
fn duplicate_lines_from_a_fast_sketch_are_counted() {
    // i2cdevlib prints ~190 lines/s while the ODR is 100 Hz: pairs of equal lines.
    let text: String = (0..100)
        .map(|i| format!("accel:\t{}\t-116\t258\r\n", i / 2))
        .collect();
    let capture = parse(text.as_bytes());
    assert_eq!(
        capture.duplicates,
        Duplicates {
            samples: 50,
            runs: 50,
            longest_run: 2
        }
    );
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::DuplicateSamples)
    );
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::NoTimeBase)
    );
    assert!(capture.samples.t_s.is_empty());
}

#[test]
fn tutorial_is_in_g_and_the_sign_bug_is_out_of_range() {
    let capture = parse(b"Xa= 0.17   Ya= 0.41   Za= 1.01\r\nXa= 255.83   Ya= 0.41   Za= 1.01\r\nXa= 0.18   Ya= 0.41   Za= 1.01\r\n");
    assert_eq!(capture.format, Some(Format::TutorialXaYaZa));
    assert!((capture.samples.x_m_s2[0] - 0.17 * STANDARD_GRAVITY_M_S2).abs() < 1e-12);
    assert_eq!(reasons(&capture), vec![(2, RejectReason::ValueOutOfRange)]);
}

#[test]
fn first_line_policies() {
    let text = b"6, 32\r\n-10, -6, 32\r\n-10, -6, 31\r\n";
    assert_eq!(
        reasons(&parse(text)),
        vec![(1, RejectReason::PartialFirstLine)]
    );
    let plotter = b"x:1.00,y:2.00,z:9.81\r\nx:1.00,y:2.00,z:9.81\r\n";
    let drop = ParseOptions {
        first_line: FirstLinePolicy::Drop,
        ..ParseOptions::default()
    };
    assert_eq!(parse(plotter).accepted, 2);
    assert_eq!(parse_bytes(plotter, drop).accepted, 1);
}

#[test]
fn garbage_only_detects_nothing() {
    let text: String = (0..40).map(|i| format!("hello {i}\r\n")).collect();
    let capture = parse(text.as_bytes());
    assert_eq!(capture.format, None);
    assert_eq!(capture.rejected_count, 40);
    assert!(
        capture
            .rejected
            .iter()
            .all(|r| r.reason == RejectReason::FormatNotDetected)
    );
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::FormatNotDetected)
    );
}

#[test]
fn explicit_format_and_serde_names() {
    let choice: FormatChoice = serde_json::from_str("\"auto\"").unwrap();
    assert_eq!(choice, FormatChoice::Auto);
    let choice: FormatChoice = serde_json::from_str("\"csv\"").unwrap();
    assert_eq!(choice, FormatChoice::Fixed(Format::Csv));
    assert_eq!(
        serde_json::to_string(&FormatChoice::Fixed(Format::SerialPlotter)).unwrap(),
        "\"serial_plotter\""
    );
    assert_eq!(
        serde_json::to_string(&SensorScale::TenBit16g).unwrap(),
        "\"ten_bit_16g\""
    );
    let options = ParseOptions {
        format: FormatChoice::Fixed(Format::Csv),
        ..ParseOptions::default()
    };
    let capture = parse_bytes(b"12,69,103,267\n14,106,56,254\n", options);
    assert_eq!(
        (capture.format, capture.format_source, capture.accepted),
        (Some(Format::Csv), FormatSource::Requested, 2)
    );
}

#[test]
fn counts_scale_mismatch_is_warned() {
    // SparkFun ±16 g 10-bit reads 1 g as 32 counts; a full-resolution scale makes it 0.125 g.
    let text: String = (0..20).map(|_| "0, 0, 32\r\n").collect();
    let options = ParseOptions {
        scale: Some(SensorScale::FullResolution),
        ..ParseOptions::default()
    };
    let capture = parse_bytes(text.as_bytes(), options);
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::GravityMismatch)
    );
    assert!(
        !parse(text.as_bytes())
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::GravityMismatch)
    );
}

#[test]
fn deserialized_options_are_revalidated() {
    let options: ParseOptions =
        serde_json::from_str(r#"{"format": "sparkfun_example", "nominal_rate_hz": -5}"#).unwrap();
    let capture = parse_bytes(b"1, 2, 32\r\n1, 2, 33\r\n", options);
    assert_eq!(capture.format_source, FormatSource::Requested);
    assert_eq!(capture.time_source, TimeSource::None);
    assert!(
        capture
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::NominalRateInvalid)
    );
    let options: ParseOptions =
        serde_json::from_str(r#"{"nominal_rate_hz": 100, "scale": "ten_bit_2g"}"#).unwrap();
    assert_eq!(options.nominal_rate.map(SampleRate::hz), Some(100.0));
    assert_eq!(options.scale, Some(SensorScale::TenBit2g));
}

/// Taking samples while feeding gives, concatenated, what one `finish` gives,
/// with segment starts and rejected lines where the whole-capture parse has them.
#[test]
fn take_samples_while_feeding_matches_one_parse() {
    let mut capture = String::from(ADAFRUIT_BANNER);
    for i in 0..40 {
        capture.push_str(&adafruit_line(f64::from(i) * 0.25 - 3.0));
    }
    capture.push_str(ADAFRUIT_BANNER);
    for i in 0..30 {
        capture.push_str(&adafruit_line(f64::from(i) * 0.5));
    }
    let whole = parse(capture.as_bytes());
    assert_eq!(whole.accepted, 70);

    let mut parser = Parser::new(ParseOptions::default());
    let mut taken = Vec::new();
    // Chunks of 37 bytes split lines; take after every third chunk.
    for (k, chunk) in capture.as_bytes().chunks(37).enumerate() {
        parser.feed(chunk);
        if k % 3 == 2 {
            taken.push(parser.take_samples());
        }
    }
    let rest = parser.finish();
    assert!(rest.accepted < 70, "some samples were taken before finish");
    let mut x: Vec<f64> = taken.iter().flat_map(|t| t.x_m_s2.clone()).collect();
    x.extend(&rest.samples.x_m_s2);
    assert_eq!(x, whole.samples.x_m_s2);
    let mut lines: Vec<u64> = taken.iter().flat_map(|t| t.line.clone()).collect();
    lines.extend(&rest.samples.line);
    assert_eq!(lines, whole.samples.line);
    // Segment starts, re-based to the whole capture: the capture start and the reset.
    let mut offset = 0;
    let mut starts = Vec::new();
    for t in &taken {
        starts.extend(t.segment_starts.iter().map(|(i, c)| (offset + i, *c)));
        offset += t.len();
    }
    starts.extend(
        rest.segments
            .iter()
            .map(|s| (offset + s.start_index, s.cause)),
    );
    assert_eq!(
        starts,
        whole
            .segments
            .iter()
            .map(|s| (s.start_index, s.cause))
            .collect::<Vec<_>>()
    );
    let rejected: u64 =
        taken.iter().map(|t| t.rejected.len() as u64).sum::<u64>() + rest.rejected.len() as u64;
    assert_eq!(rejected, whole.rejected_count);
    assert!(taken.iter().all(|t| t.device_s.is_none()));
    // Two printed decimals: one quantum is 0.01 m/s².
    assert!(
        taken
            .iter()
            .filter(|t| !t.is_empty())
            .all(|t| (t.quantum_m_s2 - 0.01).abs() < 1e-12)
    );
}

#[test]
fn take_samples_carries_the_device_clock() {
    let mut parser = Parser::new(ParseOptions::default());
    parser.feed(b"t_ms,x,y,z\r\n");
    for t in 0..20 {
        parser.feed(format!("{},1,2,256\r\n", 1000 + t * 5).as_bytes());
    }
    let taken = parser.take_samples();
    assert_eq!(taken.len(), 20);
    let device = taken.device_s.expect("a CSV t_ms column is a device clock");
    assert!((device[19] - device[0] - 0.095).abs() < 1e-9, "{device:?}");
    assert!(parser.take_samples().is_empty());
}

#[path = "../../../tests/support/printed_floats.rs"]
mod printed_floats;

mod numbers_as_printed {
    use super::printed_floats::all_printings;
    use crate::ingest::parse::DecimalSeparator;
    use crate::ingest::parse::number::{NumberError, parse_number, parse_plain, parse_printed};
    use proptest::prelude::*;

    fn check(value: f64) -> Result<(), TestCaseError> {
        for text in all_printings(value) {
            let expected = text.parse::<f64>().expect("std parses what Rust prints");
            let got = parse_printed(&text);
            prop_assert_eq!(
                got.map(|p| p.value().to_bits()),
                Ok(expected.to_bits()),
                "{}",
                text
            );
            // The one-pass reader of CSV rows: where it answers (up to 19 significant
            // digits), the same value and grid as the general path, over the whole text.
            let general = parse_printed(&text).expect("parsed above");
            if let Some((plain, len)) = parse_plain(text.as_bytes(), DecimalSeparator::Point) {
                prop_assert_eq!(len, text.len(), "{}", text);
                prop_assert_eq!(plain.value.to_bits(), expected.to_bits(), "{}", text);
                prop_assert_eq!(plain.grid, general.grid_decimals(), "{}", text);
            } else {
                let digits = text.bytes().take_while(|b| !matches!(b, b'e' | b'E'));
                let significant = digits
                    .filter(u8::is_ascii_digit)
                    .skip_while(|&d| d == b'0')
                    .count();
                prop_assert!(significant > 19, "{} is left to the general path", text);
            }
            let comma_text = text.replace('.', ",");
            if let Some((plain, _)) = parse_plain(comma_text.as_bytes(), DecimalSeparator::Comma) {
                prop_assert_eq!(plain.value.to_bits(), expected.to_bits(), "{}", comma_text);
            }
            // The same text with a decimal comma, quoted and padded as a spreadsheet writes it.
            let comma = format!(" \"{}\" ", text.replace('.', ","));
            let got = parse_number(comma.as_bytes(), Some(DecimalSeparator::Comma));
            prop_assert_eq!(
                got.map(|p| p.value().to_bits()),
                Ok(expected.to_bits()),
                "{}",
                comma
            );
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

        /// Any finite f64 (subnormals and extremes included), printed by Rust
        /// `{}`/`{:e}`, C `%e`/`%g`/`%.6g`/`%.9g`/`%.17g` and Python `repr`.
        #[test]
        fn every_printed_f64_parses_as_std_does(bits in any::<u64>()) {
            let value = f64::from_bits(bits);
            prop_assume!(value.is_finite());
            check(value)?;
        }

        /// Values in the range a capture holds, where grids matter.
        #[test]
        fn printed_accelerations_parse_as_std_does(value in -200.0f64..200.0, scale in -20i32..3) {
            check(value * 10f64.powi(scale))?;
        }
    }

    #[test]
    fn the_words_are_not_values() {
        for word in ["nan", "-nan", "inf", "-inf", "infinity", "ovf", "1e309"] {
            assert_eq!(parse_printed(word), Err(NumberError::NonFinite), "{word}");
        }
    }
}

/// Parses `capture` fed in `chunk`-byte pieces, taking timed samples whenever at least
/// `min` wait, and returns the concatenated samples with the final summary.
fn parse_timed(
    capture: &[u8],
    options: ParseOptions,
    chunk: usize,
    min: usize,
) -> (Samples, ParsedCapture, usize) {
    let mut parser = Parser::new(options);
    let mut samples = Samples::default();
    let mut takes = 0;
    let mut append = |s: Samples| {
        samples.t_s.extend(s.t_s);
        samples.x_m_s2.extend(s.x_m_s2);
        samples.y_m_s2.extend(s.y_m_s2);
        samples.z_m_s2.extend(s.z_m_s2);
        samples.line.extend(s.line);
    };
    for piece in capture.chunks(chunk) {
        parser.feed(piece);
        if let Some(timed) = parser.take_timed(min) {
            takes += 1;
            append(timed.samples);
        }
    }
    let mut rest = parser.finish();
    append(std::mem::take(&mut rest.samples));
    (samples, rest, takes)
}

/// Timing samples as they stream in (an upload) gives, concatenated, exactly what a
/// whole-capture parse gives: times, values, lines, and a summary (rate, jitter,
/// segments and their start times, warnings, counts) that covers every sample.
#[test]
fn timed_takes_while_feeding_match_one_parse() {
    // A CSV with a device clock, a clock restart, a repeated header (board reset), a
    // corrupt line, jitter and a gap; and a sketch format timed by its nominal rate.
    let mut csv = String::from("t_ms,x_g,y_g,z_g\n");
    let mut t = 1000u64;
    for i in 0..3000u64 {
        t += 2 + (i % 7 == 0) as u64;
        if i == 1200 {
            t += 4000;
        }
        csv += &format!("{t},{:.4},-0.0125,1.0{}\n", (i as f64 * 0.01).sin(), i % 10);
        if i == 1500 {
            csv += "12,nan,0,1\n";
        }
        if i == 2000 {
            csv += "t_ms,x_g,y_g,z_g\n";
            t = 7;
        }
        if i == 2600 {
            t = 3;
        }
    }
    let mut sketch = String::from(ADAFRUIT_BANNER);
    for i in 0..900 {
        sketch.push_str(&adafruit_line(f64::from(i % 50) * 0.25 - 3.0));
        if i == 600 {
            sketch.push_str(ADAFRUIT_BANNER);
        }
    }
    let nominal = ParseOptions {
        nominal_rate: SampleRate::new(100.0).ok(),
        ..Default::default()
    };
    for (name, capture, options) in [
        ("csv", csv.as_bytes(), ParseOptions::default()),
        ("adafruit", sketch.as_bytes(), nominal),
    ] {
        let whole = parse_bytes(capture, options);
        assert!(whole.segments.len() >= 2, "{name}: {:?}", whole.segments);
        for (chunk, min) in [(1, 1), (37, 100), (4096, 1000), (100_000, 1)] {
            let (samples, rest, takes) = parse_timed(capture, options, chunk, min);
            if whole.accepted >= 2 * min && chunk < capture.len() {
                assert!(takes > 0, "{name}: nothing was taken early");
            }
            assert_eq!(samples, whole.samples, "{name} in {chunk}-byte chunks");
            let summary = ParsedCapture {
                samples: whole.samples.clone(),
                ..rest
            };
            assert_eq!(summary, whole, "{name} in {chunk}-byte chunks");
        }
    }
}

/// Arrival-timed captures are fitted whole: nothing is taken before the end.
#[test]
fn arrival_timed_captures_are_not_taken_early() {
    let mut parser = Parser::new(ParseOptions::default());
    for i in 0..200 {
        parser.feed_at(adafruit_line(0.5).as_bytes(), f64::from(i) * 0.01);
    }
    assert!(parser.take_timed(1).is_none());
    assert_eq!(parser.finish().samples.t_s.len(), 200);
}

/// Reading a large CSV on several threads gives exactly what one thread gives: every
/// sample, line number, rejected line, segment and warning, across block boundaries,
/// CRLF endings, a reset into a sketch with another column order, and a cut last line.
#[test]
fn parallel_reading_matches_one_thread() {
    let mut csv = String::from(",t_s,x_m_s2,y_m_s2,z_m_s2\r\n");
    let mut n = 0u64;
    let mut row = |csv: &mut String, t: f64, v: f64| {
        n += 1;
        *csv += &format!("{n},{t:?},{v:e},{:?},9.80665\r\n", v * 0.5);
    };
    for i in 0..120_000 {
        let t = f64::from(i) / 1000.0;
        row(&mut csv, t, (t * 300.0).sin() * 1e-4);
        if i % 25_000 == 7 {
            csv += "17,0.5,nan,1,2\r\n\r\n  \r\n\"3\",1,2,3,4\r\n";
        }
    }
    // A reset into a sketch that prints its columns in another order.
    csv += "z_m_s2,y_m_s2,x_m_s2,t_s\n";
    for i in 0..60_000 {
        let t = f64::from(i) / 1000.0;
        csv += &format!(
            "{:?},0.25,{:e},{t:?}\n",
            9.80665 + t * 1e-6,
            (t * 70.0).cos()
        );
    }
    csv += "9.8,0.25,0.1"; // cut, unterminated
    let bytes = csv.as_bytes();
    assert!(
        bytes.len() > 3 * PARALLEL_BLOCK_BYTES,
        "{} bytes",
        bytes.len()
    );
    let mut one = Parser::new(ParseOptions::default());
    one.feed(bytes);
    let one = one.finish();
    assert!(one.segments.len() >= 2, "{:?}", one.segments);
    assert!(one.rejected_count > 10);
    for threads in [2, 3, 8] {
        let mut parser = Parser::new(ParseOptions::default());
        parser.feed_in_parallel(bytes, threads);
        assert_eq!(parser.finish(), one, "{threads} threads");
    }
    // Read from a reader that hands out odd-sized pieces (a pipe, a socket), with and
    // without the length known.
    for (piece, expected_len) in [(997, None), (65_537, Some(bytes.len() as u64))] {
        let mut parser = Parser::new(ParseOptions::default());
        let reader = Trickle { bytes, piece };
        parser.read_in_parallel(reader, expected_len, 2).unwrap();
        assert_eq!(parser.finish(), one, "pieces of {piece} bytes");
    }
}

/// A run of garbage without a line feed longer than a reading block, and a file that
/// ends without one: read on several threads as on one.
#[test]
fn parallel_reading_takes_blocks_without_line_feeds() {
    let mut csv = String::from("t_s,x_g,y_g,z_g\n");
    for i in 0..150_000 {
        csv += &format!("{:?},0.01,-0.02,1.0{}\n", f64::from(i) * 1e-3, i % 10);
        if i == 40_000 {
            csv += &"#".repeat(2 * PARALLEL_BLOCK_BYTES + 12_345);
            csv += "\n";
        }
    }
    csv += "150.0,0.01,-0.02";
    let bytes = csv.as_bytes();
    let mut one = Parser::new(ParseOptions::default());
    one.feed(bytes);
    let one = one.finish();
    assert_eq!(one.accepted, 150_000);
    assert_eq!(one.rejected_count, 3, "{:?}", one.rejected);
    for threads in [2, 3] {
        let mut parser = Parser::new(ParseOptions::default());
        let reader = Trickle {
            bytes,
            piece: 1 << 20,
        };
        parser.read_in_parallel(reader, None, threads).unwrap();
        assert_eq!(parser.finish(), one, "{threads} threads");
    }
    // As an upload feeds it: in batches, each cut anywhere in a line.
    let mut parser = Parser::new(ParseOptions::default());
    for batch in bytes.chunks(3_000_001) {
        parser.feed_in_parallel(batch, 2);
    }
    assert_eq!(parser.finish(), one, "in batches");
}

/// An upload's later batches, each cut inside a line, size the sample columns from
/// the rows of their own head, not from every line read before them (an 8-hour
/// capture's batch asked for 25 GB and aborted the server).
#[test]
fn a_later_batch_reserves_room_for_its_own_rows() {
    let mut csv = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    for i in 0..400_000 {
        csv += &format!(
            "{},{},0.5,-0.25\n",
            i as f64 / 1000.0,
            (i % 7) as f64 * 0.125
        );
    }
    let bytes = csv.as_bytes();
    let batch_len = 1_000_003;
    let rows_per_batch = batch_len / 20;
    let mut parser = Parser::new(ParseOptions::default());
    let mut most = 0;
    for batch in bytes.chunks(batch_len) {
        parser.feed_in_parallel(batch, 2);
        most = most.max(parser.samples.x_m_s2.capacity());
        while parser.take_timed(4096).is_some() {}
    }
    assert_eq!(parser.finish().accepted, 400_000);
    assert!(
        most < 4 * rows_per_batch,
        "a column reserved {most} samples for batches of about {rows_per_batch} rows"
    );
}

/// A reader that returns at most `piece` bytes per call.
struct Trickle<'a> {
    bytes: &'a [u8],
    piece: usize,
}

impl std::io::Read for Trickle<'_> {
    fn read(&mut self, buffer: &mut [u8]) -> std::io::Result<usize> {
        let n = buffer.len().min(self.piece).min(self.bytes.len());
        buffer[..n].copy_from_slice(&self.bytes[..n]);
        self.bytes = &self.bytes[n..];
        Ok(n)
    }
}

/// A capture without samples has no time source, whatever its header declares.
#[test]
fn a_header_alone_has_no_time_source() {
    let capture = parse(b"t_ms,x_g,y_g,z_g\n");
    assert_eq!(capture.accepted, 0);
    assert_eq!(capture.time_source, TimeSource::None);
    assert_eq!(capture.duration_s, 0.0);
}

/// Seconds printed with `%.6g` past 1000 s step by 10 ms at 1 kHz, and `millis()` at
/// 3200 Hz by 1 ms: the parse says the stamps are quantised, and the analyses' plan of
/// the same times still fits the true rate. A clock finer than the sampling is not.
#[test]
fn quantised_timestamps_are_reported_and_the_rate_still_fitted() {
    let c_g6 = |v: f64| {
        // C's %.6g for the values used here: six significant digits, no exponent.
        let digits = 6 - (v.abs().log10().floor() as i32 + 1);
        format!("{v:.*}", digits.max(0) as usize)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    };
    let captures = [
        (1000.0, 0.01, {
            let mut csv = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
            for i in 0..20_000 {
                let t = 1000.0 + f64::from(i) / 1000.0;
                csv += &format!("{},0.5,-0.25,9.81\n", c_g6(t));
            }
            csv
        }),
        (3200.0, 0.001, {
            let mut csv = String::from("t_ms,x_g,y_g,z_g\n");
            for i in 0..20_000u64 {
                csv += &format!("{},0.05,-0.025,1.0\n", 5_000 + i * 1000 / 3200);
            }
            csv
        }),
    ];
    for (rate_hz, step_s, csv) in captures {
        let capture = parse(csv.as_bytes());
        assert_eq!(capture.accepted, 20_000);
        let warning = capture
            .warnings
            .iter()
            .find(|w| w.code == WarningCode::TimestampsQuantised)
            .unwrap_or_else(|| panic!("{rate_hz} Hz: {:?}", capture.warnings));
        let step = format!("step by {step_s:.6} s");
        assert!(warning.message.contains(&step), "{}", warning.message);
        let plan = analysis::timebase::plan_segments(&capture.samples.t_s).unwrap();
        assert_eq!(plan.segments.len(), 1);
        let segment = &plan.segments[0];
        assert_eq!(segment.method, analysis::timebase::GridMethod::Consecutive);
        assert!(
            (segment.sample_rate_hz - rate_hz).abs() < 1e-3 * rate_hz,
            "{} Hz fitted for {rate_hz}",
            segment.sample_rate_hz
        );
    }
    // millis() at 400 Hz: every step 2 or 3 ms, none zero.
    let mut csv = String::from("t_ms,x_g,y_g,z_g\n");
    for i in 0..4_000u64 {
        csv += &format!("{},0.05,-0.025,1.0\n", i * 1000 / 400);
    }
    let capture = parse(csv.as_bytes());
    assert!(
        capture
            .warnings
            .iter()
            .all(|w| w.code != WarningCode::TimestampsQuantised),
        "{:?}",
        capture.warnings
    );
}
