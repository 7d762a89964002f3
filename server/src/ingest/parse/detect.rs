//! Picks the format from the first lines of a capture.
//!
//! A startup banner or a CSV header decides at once (they are unambiguous and
//! come first because opening the port resets the board). Otherwise every
//! candidate grammar is tried on the first [`DETECTION_WINDOW`] text lines and
//! the one that parses the most lines wins, ties going to the more specific
//! format in this order: Adafruit, i2cdevlib, tutorial, labelled plotter,
//! SparkFun (`a, b, c` integers), headerless CSV (`t,x,y,z`), unlabelled plotter.
//! Voting over several lines keeps a partial first line (`y:3.14,z:10.08`) from
//! choosing the layout.

use super::csv::{self, CsvLayout};
use super::plotter::{self, PlotterLayout};
use super::timebase::DeviceClock;
use super::{
    DecimalSeparator, FieldSeparator, Format, LineKind, PrintedUnit, adafruit, i2cdevlib, sparkfun,
    tutorial,
};

/// Lines examined before the detector is forced to decide.
pub const DETECTION_WINDOW: usize = 16;
/// Matching lines after which the detector decides without waiting for the window.
pub const DECIDE_AFTER_MATCHES: usize = 3;

/// A format with the layout details its lines need.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Grammar {
    Adafruit,
    Sparkfun,
    I2cdevlib,
    Tutorial,
    Plotter(PlotterLayout),
    Csv(CsvLayout),
}

impl Grammar {
    pub fn format(&self) -> Format {
        match self {
            Self::Adafruit => Format::AdafruitSensortest,
            Self::Sparkfun => Format::SparkfunExample,
            Self::I2cdevlib => Format::I2cdevlibRaw,
            Self::Tutorial => Format::TutorialXaYaZa,
            Self::Plotter(_) => Format::SerialPlotter,
            Self::Csv(_) => Format::Csv,
        }
    }

    /// The unit the axes are printed in.
    pub fn unit(&self) -> PrintedUnit {
        match self {
            Self::Adafruit => PrintedUnit::MetresPerSecondSquared,
            Self::Tutorial => PrintedUnit::StandardGravity,
            Self::Sparkfun | Self::I2cdevlib => PrintedUnit::Counts,
            Self::Plotter(layout) => layout.unit(),
            Self::Csv(layout) => layout.unit(),
        }
    }

    /// True when the unit was not printed or declared but assumed.
    pub fn unit_assumed(&self) -> bool {
        match self {
            Self::Plotter(layout) => layout.assumed,
            Self::Csv(layout) => layout.assumed,
            _ => false,
        }
    }

    /// The device clock of a printed time column.
    pub fn clock(&self) -> Option<DeviceClock> {
        match self {
            Self::Plotter(layout) => layout.clock(),
            Self::Csv(layout) => layout.clock(),
            _ => None,
        }
    }

    /// The decimal mark of the values (a CSV's is detected from its rows).
    pub fn decimal_separator(&self) -> DecimalSeparator {
        match self {
            Self::Csv(layout) => layout.decimal.unwrap_or_default(),
            _ => DecimalSeparator::Point,
        }
    }

    /// A CSV's field separator.
    pub fn field_separator(&self) -> Option<FieldSeparator> {
        match self {
            Self::Csv(layout) => Some(layout.separator),
            _ => None,
        }
    }

    /// Classifies one line (prefix already removed, not empty, valid text).
    pub fn classify(&mut self, text: &str) -> LineKind {
        if is_event(text) {
            return LineKind::Event;
        }
        match self {
            Self::Adafruit => adafruit::classify(text),
            Self::Sparkfun => sparkfun::classify(text),
            Self::I2cdevlib => i2cdevlib::classify(text),
            Self::Tutorial => tutorial::classify(text),
            Self::Plotter(layout) => layout.classify(text),
            Self::Csv(layout) => layout.classify(text),
        }
    }
}

/// `*** TAP ***`, `*** INACTIVITY ***`, … (SparkFun `ADXL_ISR_READ()`).
pub(crate) fn is_event(text: &str) -> bool {
    let text = text.trim();
    text.len() >= 6 && text.starts_with("***") && text.ends_with("***")
}

fn banner_format(text: &str) -> Option<Grammar> {
    if adafruit::is_banner(text) {
        Some(Grammar::Adafruit)
    } else if sparkfun::is_banner(text) {
        Some(Grammar::Sparkfun)
    } else if i2cdevlib::is_banner(text) {
        Some(Grammar::I2cdevlib)
    } else {
        None
    }
}

/// Decides the grammar from the pending lines, or `None` to wait for more.
/// `only` restricts the choice to one format; `force` decides with whatever
/// matched (end of input or a full window), `None` meaning nothing did.
pub(crate) fn decide(lines: &[&str], only: Option<Format>, force: bool) -> Option<Grammar> {
    let allowed = |grammar: &Grammar| only.is_none_or(|format| grammar.format() == format);
    for line in lines {
        if let Some(grammar) = banner_format(line).filter(allowed) {
            return Some(grammar);
        }
        if let Some(layout) = csv::parse_header(line) {
            let grammar = Grammar::Csv(layout);
            if allowed(&grammar) {
                return Some(grammar);
            }
        }
    }
    if let Some(format) = only
        && let Some(grammar) = fixed_grammar(format)
    {
        return Some(grammar);
    }
    let mut candidates = vec![Grammar::Adafruit, Grammar::I2cdevlib, Grammar::Tutorial];
    candidates.extend(
        lines
            .iter()
            .filter_map(|l| plotter::layout_of(l))
            .filter(|l| !l.labels.is_empty())
            .map(Grammar::Plotter),
    );
    candidates.push(Grammar::Sparkfun);
    candidates.extend(
        lines
            .iter()
            .filter_map(|l| csv::headerless(l))
            .map(Grammar::Csv),
    );
    candidates.extend(
        lines
            .iter()
            .filter_map(|l| plotter::layout_of(l))
            .filter(|l| l.labels.is_empty())
            .map(Grammar::Plotter),
    );
    candidates.retain(allowed);
    candidates.dedup();
    let mut best: Option<(usize, Grammar)> = None;
    for candidate in candidates {
        let mut trial = candidate.clone();
        let matches = lines
            .iter()
            .filter(|l| matches!(trial.classify(l), LineKind::Sample(_)))
            .count();
        if matches > 0 && best.as_ref().is_none_or(|(most, _)| matches > *most) {
            best = Some((matches, candidate));
        }
    }
    match best {
        Some((matches, grammar)) if force || matches >= DECIDE_AFTER_MATCHES => Some(grammar),
        _ => None,
    }
}

fn fixed_grammar(format: Format) -> Option<Grammar> {
    match format {
        Format::AdafruitSensortest => Some(Grammar::Adafruit),
        Format::SparkfunExample => Some(Grammar::Sparkfun),
        Format::I2cdevlibRaw => Some(Grammar::I2cdevlib),
        Format::TutorialXaYaZa => Some(Grammar::Tutorial),
        Format::SerialPlotter | Format::Csv => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detect(lines: &[&str]) -> Option<Format> {
        decide(lines, None, true).map(|g| g.format())
    }

    #[test]
    fn each_sketch_is_recognised() {
        assert_eq!(
            detect(&["X: 4.43  Y: -3.33  Z: 10.16  m/s^2 "]),
            Some(Format::AdafruitSensortest)
        );
        assert_eq!(
            detect(&["Accelerometer Test"]),
            Some(Format::AdafruitSensortest)
        );
        assert_eq!(
            detect(&["-10, -6, 32", "13, 5, 32"]),
            Some(Format::SparkfunExample)
        );
        assert_eq!(
            detect(&["accel:\t-107\t-116\t258"]),
            Some(Format::I2cdevlibRaw)
        );
        assert_eq!(
            detect(&["Xa= 0.17   Ya= 0.41   Za= 1.01"]),
            Some(Format::TutorialXaYaZa)
        );
        assert_eq!(
            detect(&["x:-2.47,y:3.14,z:10.31"]),
            Some(Format::SerialPlotter)
        );
        assert_eq!(detect(&["1.00\t2.00\t3.00"]), Some(Format::SerialPlotter));
        assert_eq!(detect(&["t_ms,x,y,z"]), Some(Format::Csv));
        assert_eq!(
            detect(&["999,29,90,263", "37002,80,105,258"]),
            Some(Format::Csv)
        );
        assert_eq!(detect(&["\u{fffd}garbage", "more"]), None);
    }

    #[test]
    fn a_partial_first_line_does_not_pick_the_layout() {
        let lines = [
            "y:3.14,z:10.08",
            "x:2.39,y:4.31,z:10.16",
            "x:3.88,y:2.71,z:10.08",
            "x:4.71,y:-0.59,z:10.00",
        ];
        let Some(Grammar::Plotter(layout)) = decide(&lines, None, false) else {
            panic!("not decided")
        };
        assert_eq!(layout.labels, ["x", "y", "z"]);
    }

    #[test]
    fn waits_until_enough_lines_match() {
        assert_eq!(decide(&["x:1.00,y:2.00,z:3.00"], None, false), None);
        assert!(decide(&["x:1.00,y:2.00,z:3.00"], Some(Format::SerialPlotter), true).is_some());
        assert_eq!(
            decide(&["anything"], Some(Format::AdafruitSensortest), false),
            Some(Grammar::Adafruit)
        );
    }
}
