//! CSV with a header row, or the headerless `millis(),x,y,z` logger line.
//!
//! Header names may carry units as suffixes (design.md, `vibrolab analyze`):
//! time `t_s`, `t_ms`, `t_us` (also `time_…`, `millis`, `micros`), axes
//! `x_m_s2`, `x_g`, `x_counts` (also `ax_…`, `acc_x…`, `accel_x…`). A bare `t`
//! or `x` has no declared unit: integer times are taken as `millis()` and
//! decimal times as seconds, integer axes as counts and decimal axes as m/s²
//! (the parse result warns that the unit was assumed). Columns other than the
//! time and the three axes are ignored, and so is an unnamed first column:
//! pandas' `to_csv()` writes its index there (`,t_s,x_m_s2,…`).
//!
//! Field separator: `,`, `;` or tab, from the header; fields may be quoted
//! (`"1.5"`, `"1,5"`). Decimal mark: a point, or a comma as spreadsheets in
//! most European locales write it (`t_s;x;y;z` / `0,001;-0,12;9,81;1,5E-03`).
//! The mark is decided by the first row whose fields parse, and holds for
//! the rows after it; a comma can only be a decimal mark where it does not
//! separate fields (`;`, tab, or inside quotes).

use super::fields::{number_reason, split_fields};
use super::number::{is_number_byte, parse_number, parse_plain, parse_printed};
use super::timebase::DeviceClock;
use super::{DecimalSeparator, FieldSeparator, LineKind, PrintedUnit, RejectReason};

/// What a header (or plotter label) names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ColumnRole {
    /// The device time, in the given clock if the name says so.
    Time(Option<DeviceClock>),
    /// Axis 0, 1 or 2 (x, y, z), in the given unit if the name says so.
    Axis(usize, Option<PrintedUnit>),
    /// Anything else (temperature, a sample counter, …).
    Other,
}

const AXIS_BASES: [[&str; 7]; 3] = [
    ["x", "ax", "a_x", "accx", "acc_x", "accel_x", "xa"],
    ["y", "ay", "a_y", "accy", "acc_y", "accel_y", "ya"],
    ["z", "az", "a_z", "accz", "acc_z", "accel_z", "za"],
];

const UNIT_SUFFIXES: [(&str, PrintedUnit); 8] = [
    ("_m_s2", PrintedUnit::MetresPerSecondSquared),
    ("_m_s^2", PrintedUnit::MetresPerSecondSquared),
    ("_ms2", PrintedUnit::MetresPerSecondSquared),
    ("_mps2", PrintedUnit::MetresPerSecondSquared),
    ("_g", PrintedUnit::StandardGravity),
    ("_counts", PrintedUnit::Counts),
    ("_raw", PrintedUnit::Counts),
    ("_lsb", PrintedUnit::Counts),
];

/// Names a column from its header text.
pub(crate) fn column_role(name: &str) -> ColumnRole {
    let name = name.trim().trim_matches('"').trim().to_ascii_lowercase();
    match name.as_str() {
        "millis" | "ms" => return ColumnRole::Time(Some(DeviceClock::Millis)),
        "micros" | "us" => return ColumnRole::Time(Some(DeviceClock::Micros)),
        _ => {}
    }
    for base in ["t", "time", "timestamp"] {
        if let Some(rest) = name.strip_prefix(base) {
            let clock = match rest {
                "" => None,
                "_s" => Some(DeviceClock::Seconds),
                "_ms" => Some(DeviceClock::Millis),
                "_us" | "_µs" => Some(DeviceClock::Micros),
                _ => continue,
            };
            return ColumnRole::Time(clock);
        }
    }
    let (base, unit) = UNIT_SUFFIXES
        .iter()
        .find_map(|(suffix, unit)| name.strip_suffix(suffix).map(|base| (base, Some(*unit))))
        .unwrap_or((name.as_str(), None));
    match AXIS_BASES.iter().position(|bases| bases.contains(&base)) {
        Some(axis) => ColumnRole::Axis(axis, unit),
        None => ColumnRole::Other,
    }
}

/// The columns of a CSV capture.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CsvLayout {
    pub separator: FieldSeparator,
    /// The decimal mark, once a row has shown it.
    pub decimal: Option<DecimalSeparator>,
    pub columns: usize,
    pub time: Option<(usize, Option<DeviceClock>)>,
    pub axes: [usize; 3],
    pub unit: Option<PrintedUnit>,
    /// True when the unit (or clock) was not declared and had to be assumed.
    pub assumed: bool,
    pub header: Option<String>,
}

/// Columns a [`RowReader`] reads; wider layouts take the general path.
pub(crate) const MAX_PLAIN_COLUMNS: usize = 16;

/// A CSV row of bare numbers, read in one pass: what [`CsvLayout::classify`] makes of
/// it, in the few numbers the parser keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlainRow {
    /// x, y, z as printed (before the unit's factor).
    pub axes: [f64; 3],
    /// The time column as printed, if the layout has one.
    pub time: Option<f64>,
    /// The finest decimal grid among the axes (see `number.rs`).
    pub finest_grid: u8,
    /// Axes on no grid.
    pub off_grid: u8,
}

/// What a column is to the [`RowReader`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    Axis(usize),
    Time,
    /// A column the parser does not keep (pandas' index, a temperature).
    Skip,
    /// Past the layout's last column: the row has too many fields.
    Beyond,
}

/// Reads the rows that make up nearly every CSV capture, fields of bare numbers, in
/// one pass over their bytes ([`RowReader::read`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowReader {
    separator: u8,
    decimal: DecimalSeparator,
    slots: [Slot; MAX_PLAIN_COLUMNS + 1],
}

impl RowReader {
    /// The row, as [`CsvLayout::classify`] reads it. `None` sends the line to the
    /// general path (`Parser::handle_line`, then `classify`): headers, events, quoted
    /// or spaced fields, words, a Serial Monitor prefix, a wrong field count, anything
    /// to reject with a reason.
    pub fn read(&self, line: &[u8]) -> Option<PlainRow> {
        let mut row = PlainRow {
            axes: [0.0; 3],
            time: None,
            finest_grid: 0,
            off_grid: 0,
        };
        let mut rest = line;
        let mut column = 0;
        loop {
            let len = match self.slots[column] {
                Slot::Beyond => return None,
                Slot::Skip => rest
                    .iter()
                    .position(|&b| b == self.separator || !is_number_byte(b))
                    .unwrap_or(rest.len()),
                Slot::Time => {
                    let (number, len) = parse_plain(rest, self.decimal)?;
                    row.time = Some(number.value);
                    len
                }
                Slot::Axis(axis) => {
                    let (number, len) = parse_plain(rest, self.decimal)?;
                    row.axes[axis] = number.value;
                    match number.grid {
                        Some(grid) => row.finest_grid = row.finest_grid.max(grid),
                        None => row.off_grid += 1,
                    }
                    len
                }
            };
            column += 1;
            match rest.get(len) {
                None => break,
                Some(&b) if b == self.separator => rest = &rest[len + 1..],
                Some(_) => return None,
            }
        }
        (self.slots[column] == Slot::Beyond).then_some(row)
    }
}

const SEPARATORS: [FieldSeparator; 3] = [
    FieldSeparator::Comma,
    FieldSeparator::Semicolon,
    FieldSeparator::Tab,
];

/// Reads a header row. `None` unless it names x, y and z and no field is a number.
pub(crate) fn parse_header(text: &str) -> Option<CsvLayout> {
    // Every axis name has a letter other than the exponent's `e`: rows of
    // numbers are turned away without splitting them three times.
    if !text
        .bytes()
        .any(|b| b.is_ascii_alphabetic() && !b.eq_ignore_ascii_case(&b'e'))
    {
        return None;
    }
    SEPARATORS
        .into_iter()
        .find_map(|separator| header_with(text, separator))
}

fn header_with(text: &str, separator: FieldSeparator) -> Option<CsvLayout> {
    let delimiter = separator.char() as u8;
    let mut names = Vec::new();
    for (index, name) in split_fields(text, delimiter).enumerate() {
        let name = name.trim();
        // Only pandas' index column may be unnamed.
        if (name.is_empty() && index > 0) || parse_printed(name).is_ok() {
            return None;
        }
        names.push(name);
    }
    if names.len() < 3 {
        return None;
    }
    let mut time = None;
    let mut axes: [Option<(usize, Option<PrintedUnit>)>; 3] = [None; 3];
    for (index, name) in names.iter().enumerate() {
        match column_role(name) {
            ColumnRole::Time(clock) if time.is_none() => time = Some((index, clock)),
            ColumnRole::Axis(axis, unit) if axes[axis].is_none() => {
                axes[axis] = Some((index, unit))
            }
            _ => {}
        }
    }
    let [Some(x), Some(y), Some(z)] = axes else {
        return None;
    };
    let unit = x.1.or(y.1).or(z.1);
    Some(CsvLayout {
        separator,
        decimal: None,
        columns: names.len(),
        time,
        axes: [x.0, y.0, z.0],
        unit,
        assumed: false,
        header: Some(names.join(&separator.char().to_string())),
    })
}

/// The headerless logger line `millis(),x,y,z`: four comma-separated numbers,
/// no spaces, the first a non-negative integer.
pub(crate) fn headerless(text: &str) -> Option<CsvLayout> {
    let mut count = 0;
    for (index, field) in split_fields(text, b',').enumerate() {
        if field.trim() != field || field.starts_with('"') {
            return None;
        }
        let number = parse_printed(field).ok()?;
        if index == 0 && !(number.is_integer() && number.value() >= 0.0) {
            return None;
        }
        count += 1;
    }
    (count == 4).then_some(CsvLayout {
        separator: FieldSeparator::Comma,
        decimal: Some(DecimalSeparator::Point),
        columns: 4,
        time: Some((0, Some(DeviceClock::Millis))),
        axes: [1, 2, 3],
        unit: None,
        assumed: true,
        header: None,
    })
}

impl CsvLayout {
    /// The unit the axes are printed in (counts until the first row says otherwise).
    pub fn unit(&self) -> PrintedUnit {
        self.unit.unwrap_or(PrintedUnit::Counts)
    }

    /// The device clock of the time column, if there is one.
    pub fn clock(&self) -> Option<DeviceClock> {
        self.time
            .map(|(_, clock)| clock.unwrap_or(DeviceClock::Millis))
    }

    /// The one-pass reader of this layout's rows of bare numbers, once the first row
    /// has settled the decimal mark, the unit and the clock (`None` before, and for a
    /// layout of more than [`MAX_PLAIN_COLUMNS`] columns).
    pub fn row_reader(&self) -> Option<RowReader> {
        if !self.plain_row_ready() || self.columns > MAX_PLAIN_COLUMNS {
            return None;
        }
        let mut slots = [Slot::Beyond; MAX_PLAIN_COLUMNS + 1];
        for slot in &mut slots[..self.columns] {
            *slot = Slot::Skip;
        }
        if let Some((index, _)) = self.time {
            slots[index] = Slot::Time;
        }
        for (axis, &index) in self.axes.iter().enumerate() {
            slots[index] = Slot::Axis(axis);
        }
        Some(RowReader {
            separator: self.separator.char() as u8,
            decimal: self.decimal?,
            slots,
        })
    }

    /// True once a row has settled the decimal mark, the unit and the clock, so that
    /// [`CsvLayout::row_reader`] reads rows.
    pub fn plain_row_ready(&self) -> bool {
        self.decimal.is_some() && self.unit.is_some() && !matches!(self.time, Some((_, None)))
    }

    /// Classifies one line: a row, a (repeated) header, or a reject.
    pub fn classify(&mut self, text: &str) -> LineKind {
        if let Some(layout) = parse_header(text) {
            if self.header.is_some() {
                *self = layout;
            }
            return LineKind::Header;
        }
        // The fields that matter: x, y, z and the time, by column index.
        let time_index = self.time.map(|(index, _)| index);
        let mut wanted = [""; 4];
        let mut count = 0;
        for (index, field) in split_fields(text, self.separator.char() as u8).enumerate() {
            if let Some(axis) = self.axes.iter().position(|&a| a == index) {
                wanted[axis] = field;
            } else if time_index == Some(index) {
                wanted[3] = field;
            }
            count += 1;
        }
        if count < self.columns {
            return LineKind::Reject(RejectReason::MissingField);
        }
        if count > self.columns {
            return LineKind::Reject(RejectReason::ExtraField);
        }
        let mut decimal = self.decimal;
        let mut parse = |field: &str| {
            let printed = parse_number(field.as_bytes(), decimal).map_err(number_reason)?;
            decimal = decimal.or(printed.decimal_mark());
            Ok::<_, RejectReason>(printed)
        };
        let axes = match (parse(wanted[0]), parse(wanted[1]), parse(wanted[2])) {
            (Ok(x), Ok(y), Ok(z)) => [x, y, z],
            (Err(reason), _, _) | (_, Err(reason), _) | (_, _, Err(reason)) => {
                return LineKind::Reject(reason);
            }
        };
        let time = match time_index {
            Some(_) => match parse(wanted[3]) {
                Ok(t) => Some(t),
                Err(reason) => return LineKind::Reject(reason),
            },
            None => None,
        };
        self.decimal = decimal;
        if self.unit.is_none() {
            self.assumed = true;
            self.unit = Some(if axes.iter().all(|a| a.is_integer()) {
                PrintedUnit::Counts
            } else {
                PrintedUnit::MetresPerSecondSquared
            });
        }
        if let (Some((index, None)), Some(t)) = (self.time, time) {
            self.assumed = true;
            let clock = if t.is_integer() {
                DeviceClock::Millis
            } else {
                DeviceClock::Seconds
            };
            self.time = Some((index, Some(clock)));
        }
        LineKind::sample(axes, time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_suffixes_declare_units() {
        let layout = parse_header("t_us;ax_g;ay_g;az_g;temp").unwrap();
        assert_eq!(layout.separator, FieldSeparator::Semicolon);
        assert_eq!(layout.time, Some((0, Some(DeviceClock::Micros))));
        assert_eq!(layout.axes, [1, 2, 3]);
        assert_eq!(layout.unit, Some(PrintedUnit::StandardGravity));
        assert_eq!(layout.columns, 5);
        let layout = parse_header("x_m_s2,y_m_s2,z_m_s2,t_s").unwrap();
        assert_eq!(layout.time, Some((3, Some(DeviceClock::Seconds))));
        assert_eq!(layout.unit, Some(PrintedUnit::MetresPerSecondSquared));
        assert_eq!(parse_header("t_ms,x,y,z").map(|l| l.unit), Some(None));
        assert!(parse_header("12,69,103,267").is_none());
        assert!(parse_header("a,b,c").is_none());
    }

    #[test]
    fn rows_follow_the_header() {
        let mut layout = parse_header("t_ms,x,y,z").unwrap();
        assert!(matches!(
            layout.classify("12,69,103,267"),
            LineKind::Sample(_)
        ));
        assert_eq!(layout.unit(), PrintedUnit::Counts);
        assert!(matches!(
            layout.classify("12,69,103"),
            LineKind::Reject(RejectReason::MissingField)
        ));
        assert!(matches!(
            layout.classify("12,69,103,2,5"),
            LineKind::Reject(RejectReason::ExtraField)
        ));
        assert!(matches!(
            layout.classify("12,nan,103,2"),
            LineKind::Reject(RejectReason::NonFiniteValue)
        ));
        assert!(matches!(layout.classify("t_ms,x,y,z"), LineKind::Header));
    }

    /// The one-pass row reader agrees with `classify` wherever it answers, and leaves
    /// every line it cannot read plainly to it.
    #[test]
    fn plain_rows_read_as_classify_reads_them() {
        let settled = |header: &str, first_row: &str| {
            let mut layout = parse_header(header).unwrap();
            assert!(matches!(layout.classify(first_row), LineKind::Sample(_)));
            layout
        };
        let pandas = settled(",t_s,x_m_s2,y_m_s2,z_m_s2", "0,0.0,0.1,0.2,9.81");
        let excel = settled("t_s;x_g;y_g;z_g", "0,001;-0,12;0,5;1,0");
        for (layout, line, plain) in [
            (&pandas, "17,0.017,-8.71113e-05,1.2246468e-16,9.80665", true),
            (&pandas, "17,0.017,1E+03,+.5,5.", true),
            (&pandas, ",0.017,1,2,3", true),
            (&pandas, "17,0.017,nan,2,3", false),
            (&pandas, "17,0.017, 1,2,3", false),
            (&pandas, "17,0.017,\"1\",2,3", false),
            (&pandas, "17,0.017,1,2", false),
            (&pandas, "17,0.017,1,2,3,4", false),
            (&pandas, "x,t_s,x_m_s2,y_m_s2,z_m_s2", false),
            (&pandas, "12:00:01.250 -> 17,0.017,1,2,3", false),
            (&pandas, "a7,0.017,1,2,3", false),
            (&pandas, "", false),
            (&pandas, "17,0.017,1e999,2,3", false),
            (
                &pandas,
                "17,0.017,1.2246468e-16,-0.0,0.30000000000000004",
                true,
            ),
            (&pandas, "17,0.017,12345678901234567890123,2,3", false),
            (&pandas, "17,0.017,1e000001,2,3", false),
            (&pandas, "17,0.017,1.5e,2,3", false),
            (&excel, "0,002;-1,5E-03;0,25;1", true),
            (&excel, "0.002;-1.5;0.25;1", false),
            (&excel, "0,002;-0,12;\"0,5\";1,0", false),
        ] {
            let mut classified = layout.clone();
            let expected = match classified.classify(line) {
                LineKind::Sample(sample) => Some(sample),
                _ => None,
            };
            let read = layout.row_reader().unwrap().read(line.as_bytes());
            assert_eq!(read.is_some(), plain, "{line:?}");
            if let Some(row) = read {
                let sample = expected.unwrap();
                assert_eq!(row.axes, sample.axes.map(|a| a.value()), "{line:?}");
                assert_eq!(row.time, sample.device_time.map(|t| t.value()), "{line:?}");
                let grids = sample.axes.map(|a| a.grid_decimals());
                assert_eq!(
                    row.finest_grid,
                    grids.iter().flatten().copied().max().unwrap_or(0)
                );
                assert_eq!(
                    usize::from(row.off_grid),
                    grids.iter().filter(|g| g.is_none()).count()
                );
                assert_eq!(
                    &classified, layout,
                    "a plain row changes no layout: {line:?}"
                );
            }
        }
        // Before the first row has settled the unit and the decimal mark: none.
        let fresh = parse_header("t_ms,x,y,z").unwrap();
        assert!(fresh.row_reader().is_none());
    }
}
