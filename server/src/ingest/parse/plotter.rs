//! Arduino IDE Serial Plotter input: `label:value` parts, or bare values.
//!
//! Parts are separated by any run of `,`, space or tab; label and value by `:`
//! (IDE 1.x `ArduinoSerialPlotterProtocol.md`, IDE 2 `msgAggregatorWorker.ts`:
//! `delimiter = "[, \t]+"`). Examples: `x:-2.47,y:3.14,z:10.31`,
//! `x:1.0 y:2.0 z:3.0`, `a:1.00, b:2.00, ` and `1.0\t2.0\t3.0` (formats.md §5).
//! Labels name the axes through the CSV header vocabulary (`x`, `ax`, `x_g`,
//! `t_ms`, …); otherwise the first three labels are x, y, z. Undeclared units:
//! integers are counts, decimals m/s² (the Adafruit Unified `getEvent()` unit).

use super::csv::{ColumnRole, column_role};
use super::fields::number_reason;
use super::number::{Printed, parse_printed};
use super::timebase::DeviceClock;
use super::{LineKind, PrintedUnit, RejectReason};

/// The parts a plotter line is made of.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PlotterLayout {
    /// Labels in printed order, empty for unlabelled values.
    pub labels: Vec<String>,
    pub axes: [usize; 3],
    pub time: Option<(usize, Option<DeviceClock>)>,
    pub unit: Option<PrintedUnit>,
    pub assumed: bool,
}

fn parts(text: &str) -> impl Iterator<Item = &str> + Clone {
    text.split([',', ' ', '\t']).filter(|p| !p.is_empty())
}

/// The layout a line implies, if it is a plotter line with x, y, z.
pub(crate) fn layout_of(text: &str) -> Option<PlotterLayout> {
    let parts: Vec<&str> = parts(text).collect();
    if parts.iter().all(|p| parse_printed(p).is_ok()) {
        return (parts.len() == 3).then(|| PlotterLayout {
            labels: Vec::new(),
            axes: [0, 1, 2],
            time: None,
            unit: None,
            assumed: true,
        });
    }
    let mut labels = Vec::with_capacity(parts.len());
    for part in &parts {
        let (label, value) = part.split_once(':')?;
        if label.is_empty() || parse_printed(value).is_err() {
            return None;
        }
        labels.push(label.to_string());
    }
    let mut axes: [Option<(usize, Option<PrintedUnit>)>; 3] = [None; 3];
    let mut time = None;
    let mut others = Vec::new();
    for (index, label) in labels.iter().enumerate() {
        match column_role(label) {
            ColumnRole::Axis(axis, unit) if axes[axis].is_none() => {
                axes[axis] = Some((index, unit))
            }
            ColumnRole::Time(clock) if time.is_none() => time = Some((index, clock)),
            _ => others.push(index),
        }
    }
    let (axes, unit) = match axes {
        [Some(x), Some(y), Some(z)] => ([x.0, y.0, z.0], x.1.or(y.1).or(z.1)),
        _ if others.len() == 3 && axes.iter().all(Option::is_none) => {
            ([others[0], others[1], others[2]], None)
        }
        _ => return None,
    };
    Some(PlotterLayout {
        labels,
        axes,
        time,
        unit,
        assumed: false,
    })
}

impl PlotterLayout {
    /// The unit the axes are printed in.
    pub fn unit(&self) -> PrintedUnit {
        self.unit.unwrap_or(PrintedUnit::MetresPerSecondSquared)
    }

    /// The device clock of a time label, if there is one.
    pub fn clock(&self) -> Option<DeviceClock> {
        self.time
            .map(|(_, clock)| clock.unwrap_or(DeviceClock::Millis))
    }

    /// Classifies one line against this layout.
    pub fn classify(&mut self, text: &str) -> LineKind {
        let expected = if self.labels.is_empty() {
            3
        } else {
            self.labels.len()
        };
        let time_index = self.time.map(|(index, _)| index);
        // x, y, z and the time, by part index.
        let mut wanted: [Option<Printed>; 4] = [None; 4];
        let mut keep = |index: usize, value: Printed| {
            if let Some(axis) = self.axes.iter().position(|&a| a == index) {
                wanted[axis] = Some(value);
            } else if time_index == Some(index) {
                wanted[3] = Some(value);
            }
        };
        let mut count = 0;
        if self.labels.is_empty() {
            for part in parts(text) {
                match parse_printed(part) {
                    Ok(value) => keep(count, value),
                    Err(_) if part.contains(':') => {
                        return LineKind::Reject(RejectReason::UnrecognisedLine);
                    }
                    Err(error) => return LineKind::Reject(number_reason(error)),
                }
                count += 1;
            }
        } else {
            let first = self.labels[0].as_str();
            let repeats = parts(text)
                .filter(|p| p.split_once(':').is_some_and(|(l, _)| l == first))
                .count();
            let printed_twice = text
                .match_indices(first)
                .filter(|(at, _)| text.as_bytes().get(at + first.len()) == Some(&b':'))
                .nth(1)
                .is_some();
            if repeats > 1 || printed_twice {
                return LineKind::Reject(RejectReason::MergedLines);
            }
            for (index, part) in parts(text).enumerate() {
                let Some((label, value)) = part.split_once(':') else {
                    return LineKind::Reject(RejectReason::UnrecognisedLine);
                };
                if self.labels.get(index).is_some_and(|l| l != label) {
                    return LineKind::Reject(RejectReason::UnrecognisedLine);
                }
                match parse_printed(value) {
                    Ok(value) => keep(index, value),
                    Err(error) => return LineKind::Reject(number_reason(error)),
                }
                count += 1;
            }
        }
        if count < expected {
            return LineKind::Reject(RejectReason::MissingField);
        }
        if count > expected {
            return LineKind::Reject(RejectReason::ExtraField);
        }
        let [Some(x), Some(y), Some(z), time] = wanted else {
            return LineKind::Reject(RejectReason::MissingField);
        };
        let axes = [x, y, z];
        if self.unit.is_none() {
            self.assumed = true;
            self.unit = Some(if axes.iter().all(|a| a.is_integer()) {
                PrintedUnit::Counts
            } else {
                PrintedUnit::MetresPerSecondSquared
            });
        }
        LineKind::sample(axes, time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_from_lines() {
        let layout = layout_of("x:-2.47,y:3.14,z:10.31").unwrap();
        assert_eq!(layout.labels, ["x", "y", "z"]);
        let layout = layout_of("a:1.00, b:2.00, c:3.00, ").unwrap();
        assert_eq!(layout.axes, [0, 1, 2]);
        let layout = layout_of("t_ms:12 ax_g:0.1 ay_g:0.2 az_g:1.0").unwrap();
        assert_eq!(
            (layout.axes, layout.unit),
            ([1, 2, 3], Some(PrintedUnit::StandardGravity))
        );
        assert!(layout_of("1.0\t2.0\t3.0").is_some_and(|l| l.labels.is_empty()));
        assert!(layout_of("y:3.14,z:10.08").is_none());
        assert!(layout_of("Label 1:\tLabel 2:").is_none());
    }

    #[test]
    fn lines_against_a_layout() {
        let mut layout = layout_of("x:0.35,y:3.14,z:10.08").unwrap();
        assert!(matches!(
            layout.classify("x:2.39,y:4.31,z:10.16"),
            LineKind::Sample(_)
        ));
        assert_eq!(layout.unit(), PrintedUnit::MetresPerSecondSquared);
        assert!(matches!(
            layout.classify("x:2.39,y:4.31"),
            LineKind::Reject(RejectReason::MissingField)
        ));
        assert!(matches!(
            layout.classify(".39,y:4.31,z:1"),
            LineKind::Reject(RejectReason::UnrecognisedLine)
        ));
        assert!(matches!(
            layout.classify("x:2.39,y:4.3x:1.00,y:2.00,z:3.00"),
            LineKind::Reject(RejectReason::MergedLines)
        ));
        assert!(matches!(
            layout.classify("x:ovf,y:1.00,z:2.00"),
            LineKind::Reject(RejectReason::NonFiniteValue)
        ));
    }
}
