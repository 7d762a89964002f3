//! Field splitting shared by the per-format grammars, without allocating.

use super::RejectReason;
use super::number::{NumberError, Printed, parse_printed};

/// Maps a number error to the reason a line is rejected.
pub(crate) fn number_reason(error: NumberError) -> RejectReason {
    match error {
        NumberError::NonFinite => RejectReason::NonFiniteValue,
        NumberError::Invalid => RejectReason::InvalidNumber,
    }
}

/// The fields of a delimited line; a delimiter inside double quotes (`"1,5"`)
/// does not split (RFC 4180, without line breaks inside quotes). Fields keep
/// their quotes and spaces; the number parser removes them.
pub(crate) fn split_fields(text: &str, delimiter: u8) -> Fields<'_> {
    debug_assert!(delimiter.is_ascii() && delimiter != b'"');
    Fields {
        rest: Some(text),
        delimiter,
    }
}

/// Iterator of [`split_fields`].
#[derive(Debug, Clone)]
pub(crate) struct Fields<'a> {
    rest: Option<&'a str>,
    delimiter: u8,
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a str;

    fn next(&mut self) -> Option<&'a str> {
        let rest = self.rest?;
        let bytes = rest.as_bytes();
        let mut from = 0;
        let mut quoted = false;
        loop {
            let found = if quoted {
                memchr::memchr(b'"', &bytes[from..])
            } else {
                memchr::memchr2(self.delimiter, b'"', &bytes[from..])
            };
            let Some(offset) = found else {
                self.rest = None;
                return Some(rest);
            };
            let at = from + offset;
            if bytes[at] == b'"' {
                quoted = !quoted;
                from = at + 1;
            } else {
                // The delimiter is ASCII, so both slices end on char boundaries.
                self.rest = Some(&rest[at + 1..]);
                return Some(&rest[..at]);
            }
        }
    }
}

/// Parses `L1 v1 L2 v2 L3 v3 [suffix]` (whitespace-separated tokens), the shape
/// of the Adafruit and tutorial lines. A truncated line lacks its last tokens
/// ([`RejectReason::MissingField`]); two lines run together repeat the first
/// label ([`RejectReason::MergedLines`]).
pub(crate) fn labelled_values(
    text: &str,
    labels: &[&str; 3],
    suffix: Option<&str>,
) -> Result<[Printed; 3], RejectReason> {
    const KEPT: usize = 7;
    let mut tokens = [""; KEPT];
    let mut count = 0;
    let mut first_label_tokens = 0;
    for token in text.split_whitespace() {
        if let Some(slot) = tokens.get_mut(count) {
            *slot = token;
        }
        count += 1;
        first_label_tokens += usize::from(token == labels[0]);
    }
    let tokens = &tokens[..count.min(KEPT)];
    if tokens.first() != Some(&labels[0]) {
        return Err(RejectReason::UnrecognisedLine);
    }
    if first_label_tokens > 1 || text.match_indices(labels[0]).nth(1).is_some() {
        return Err(RejectReason::MergedLines);
    }
    let mut values = [None; 3];
    for (axis, label) in labels.iter().enumerate() {
        match tokens.get(2 * axis) {
            None => return Err(RejectReason::MissingField),
            Some(token) if token != label => return Err(RejectReason::UnrecognisedLine),
            Some(_) => {}
        }
        let field = tokens.get(2 * axis + 1).ok_or(RejectReason::MissingField)?;
        values[axis] = Some(parse_printed(field).map_err(number_reason)?);
    }
    let expected = match suffix {
        Some(suffix) => match tokens.get(6) {
            None => return Err(RejectReason::MissingField),
            Some(token) if *token != suffix => return Err(RejectReason::UnrecognisedLine),
            Some(_) => 7,
        },
        None => 6,
    };
    if count > expected {
        return Err(RejectReason::ExtraField);
    }
    match values {
        [Some(x), Some(y), Some(z)] => Ok([x, y, z]),
        _ => Err(RejectReason::MissingField),
    }
}

/// Splits on `delimiter`, trims spaces, and parses exactly three numbers.
pub(crate) fn three_delimited_values(
    text: &str,
    delimiter: u8,
) -> Result<[Printed; 3], RejectReason> {
    let mut fields = [""; 3];
    let mut count = 0;
    for field in split_fields(text, delimiter) {
        if let Some(slot) = fields.get_mut(count) {
            *slot = field;
        }
        count += 1;
    }
    if count < 3 {
        return Err(RejectReason::MissingField);
    }
    if count > 3 {
        return Err(RejectReason::ExtraField);
    }
    let parse = |field: &str| parse_printed(field).map_err(number_reason);
    Ok([parse(fields[0])?, parse(fields[1])?, parse(fields[2])?])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(text: &str, delimiter: u8) -> Vec<&str> {
        split_fields(text, delimiter).collect()
    }

    #[test]
    fn splits_like_str_split_outside_quotes() {
        for text in ["", "a", "a,b", ",a,,b,", "1.5, 2 ,3"] {
            assert_eq!(split(text, b','), text.split(',').collect::<Vec<_>>());
        }
        assert_eq!(
            split("\"1,5\",\"2,0\",3", b','),
            ["\"1,5\"", "\"2,0\"", "3"]
        );
        assert_eq!(split("\"a\"\"b,c\",d", b','), ["\"a\"\"b,c\"", "d"]);
        assert_eq!(split("\"open,end", b','), ["\"open,end"]);
        assert_eq!(split("0,1;2;3", b';'), ["0,1", "2", "3"]);
    }
}
