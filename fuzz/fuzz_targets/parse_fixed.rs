//! Each parser with a fixed format (`?format=…`), unit and scale override, and a
//! nominal rate: the first bytes of the input choose them.
#![no_main]

use analysis::units::SampleRate;
use libfuzzer_sys::fuzz_target;
use server::ingest::parse::{
    FirstLinePolicy, Format, FormatChoice, ParseOptions, PrintedUnit, SensorScale, parse_bytes,
};

const FORMATS: [Format; 6] = [
    Format::AdafruitSensortest,
    Format::SparkfunExample,
    Format::I2cdevlibRaw,
    Format::TutorialXaYaZa,
    Format::SerialPlotter,
    Format::Csv,
];

fuzz_target!(|data: &[u8]| {
    let [f, u, r, rest @ ..] = data else {
        return;
    };
    let units = match u & 3 {
        0 => None,
        1 => Some(PrintedUnit::MetresPerSecondSquared),
        2 => Some(PrintedUnit::StandardGravity),
        _ => Some(PrintedUnit::Counts),
    };
    let scale = (u & 4 != 0).then_some(SensorScale::FullResolution);
    let options = ParseOptions {
        format: FormatChoice::Fixed(FORMATS[usize::from(*f) % FORMATS.len()]),
        units,
        scale,
        nominal_rate: SampleRate::new(f64::from(*r) * 10.0).ok(),
        first_line: [FirstLinePolicy::Auto, FirstLinePolicy::Keep, FirstLinePolicy::Drop][usize::from(r % 3)],
    };
    let capture = parse_bytes(rest, options);
    let s = &capture.samples;
    assert!(s.x_m_s2.len() == s.y_m_s2.len() && s.y_m_s2.len() == s.z_m_s2.len());
    assert!(s.x_m_s2.iter().chain(&s.y_m_s2).chain(&s.z_m_s2).all(|v| v.is_finite()));
});
