//! Incremental byte-to-line splitting.
//!
//! Lines end at LF, CRLF or a lone CR, exactly as Python's `bytes.splitlines()`
//! counts them (the numbering `fixtures.json` uses): `LF CR` therefore yields an
//! empty line in between. A line is emitted as soon as its terminator arrives;
//! an LF right after a CR is swallowed even when it comes in the next chunk.
//! Wrong-baud garbage is not UTF-8, so the splitter works on bytes only.
//!
//! Terminators are found with `memchr`; a line that lies inside one chunk is
//! emitted as a borrowed slice of it, so splitting allocates nothing per line.
//! Only a line cut by a chunk boundary is carried, in one reused buffer.

/// Longest line kept, in bytes. Real sketch lines are < 100 bytes; a longer run
/// without a terminator is garbage and is cut so memory stays bounded.
pub(crate) const MAX_LINE_BYTES: usize = 1024;

/// One line as it came off the wire, without its terminator.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawLine<'a> {
    /// 1-based line number.
    pub number: u64,
    /// The bytes, at most [`MAX_LINE_BYTES`].
    pub bytes: &'a [u8],
    /// True when the line was longer than [`MAX_LINE_BYTES`] and was cut.
    pub truncated: bool,
    /// True when the line ended with a terminator (false only for the last line).
    pub terminated: bool,
    /// Host time (s) of the chunk in which the line's first byte arrived.
    pub arrival_s: Option<f64>,
}

/// Splits a byte stream into [`RawLine`]s, chunk by chunk.
#[derive(Debug, Default)]
pub(crate) struct LineSplitter {
    /// The start of a line cut by a chunk boundary (at most [`MAX_LINE_BYTES`]).
    carried: Vec<u8>,
    /// Its full length so far.
    carried_len: usize,
    carried_arrival_s: Option<f64>,
    /// A line is being carried.
    started: bool,
    /// The last byte seen was a CR: an LF first in the next chunk is its pair.
    after_cr: bool,
    next_number: u64,
}

impl LineSplitter {
    pub fn new() -> Self {
        Self {
            next_number: 1,
            ..Self::default()
        }
    }

    /// Feeds one chunk; `emit` is called once per completed line, in order.
    pub fn feed(
        &mut self,
        bytes: &[u8],
        arrival_s: Option<f64>,
        emit: &mut impl FnMut(RawLine<'_>),
    ) {
        let mut rest = bytes;
        if self.after_cr && !rest.is_empty() {
            self.after_cr = false;
            if rest[0] == b'\n' {
                rest = &rest[1..];
            }
        }
        while !rest.is_empty() {
            let Some(end) = memchr::memchr2(b'\n', b'\r', rest) else {
                self.carry(rest, arrival_s);
                break;
            };
            let line = &rest[..end];
            if self.started {
                self.carry(line, arrival_s);
                self.emit_carried(true, emit);
            } else {
                emit(RawLine {
                    number: self.next_number,
                    bytes: &line[..line.len().min(MAX_LINE_BYTES)],
                    truncated: line.len() > MAX_LINE_BYTES,
                    terminated: true,
                    arrival_s,
                });
                self.next_number += 1;
            }
            let cr = rest[end] == b'\r';
            rest = &rest[end + 1..];
            if cr {
                match rest.first() {
                    Some(b'\n') => rest = &rest[1..],
                    Some(_) => {}
                    None => self.after_cr = true,
                }
            }
        }
    }

    /// Ends the stream: a last line without terminator is emitted if non-empty.
    pub fn finish(&mut self, emit: &mut impl FnMut(RawLine<'_>)) {
        if self.started {
            self.emit_carried(false, emit);
        }
    }

    /// Number of lines emitted so far.
    pub fn lines(&self) -> u64 {
        self.next_number - 1
    }

    /// Numbers one line split elsewhere (`Parser::feed_in_parallel`), which must lie
    /// where the splitter stands: at the start of a line.
    pub fn number_next(&mut self) -> u64 {
        debug_assert!(!self.started && !self.after_cr);
        self.next_number += 1;
        self.next_number - 1
    }

    /// True when the splitter stands at the start of a line.
    pub fn at_line_start(&self) -> bool {
        !self.started && !self.after_cr
    }

    fn carry(&mut self, bytes: &[u8], arrival_s: Option<f64>) {
        if !self.started {
            self.started = true;
            self.carried_arrival_s = arrival_s;
        }
        let room = MAX_LINE_BYTES.saturating_sub(self.carried.len());
        self.carried
            .extend_from_slice(&bytes[..bytes.len().min(room)]);
        self.carried_len = self.carried_len.saturating_add(bytes.len());
    }

    fn emit_carried(&mut self, terminated: bool, emit: &mut impl FnMut(RawLine<'_>)) {
        emit(RawLine {
            number: self.next_number,
            bytes: &self.carried,
            truncated: self.carried_len > MAX_LINE_BYTES,
            terminated,
            arrival_s: self.carried_arrival_s.take(),
        });
        self.next_number += 1;
        self.carried.clear();
        self.carried_len = 0;
        self.started = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(chunks: &[&[u8]]) -> Vec<(u64, Vec<u8>)> {
        let mut splitter = LineSplitter::new();
        let mut out = Vec::new();
        let mut emit = |line: RawLine<'_>| out.push((line.number, line.bytes.to_vec()));
        for chunk in chunks {
            splitter.feed(chunk, None, &mut emit);
        }
        splitter.finish(&mut emit);
        out
    }

    #[test]
    fn endings_count_like_python_splitlines() {
        // b"a\r\nb\nc\rd\n\re".splitlines() == [b'a', b'b', b'c', b'd', b'', b'e']
        let lines = split(&[b"a\r\nb\nc\rd\n\re"]);
        let texts: Vec<&[u8]> = lines.iter().map(|(_, b)| b.as_slice()).collect();
        assert_eq!(texts, vec![&b"a"[..], b"b", b"c", b"d", b"", b"e"]);
        assert_eq!(lines.last().map(|l| l.0), Some(6));
    }

    #[test]
    fn any_chunking_splits_like_one_chunk() {
        let text: &[u8] = b"t,x\r\n1,2\n\n3,4\r5,6\n\r7,8\r\n\r\n9";
        let whole = split(&[text]);
        for cut in 0..=text.len() {
            assert_eq!(split(&[&text[..cut], &text[cut..]]), whole, "cut at {cut}");
        }
        let bytewise: Vec<&[u8]> = text.chunks(1).collect();
        assert_eq!(split(&bytewise), whole);
    }

    #[test]
    fn crlf_split_across_chunks_is_one_ending() {
        let lines = split(&[b"a\r", b"\nb\r", b"\n"]);
        assert_eq!(lines, vec![(1, b"a".to_vec()), (2, b"b".to_vec())]);
        // An empty chunk between CR and LF changes nothing.
        let lines = split(&[b"a\r", b"", b"\nb"]);
        assert_eq!(lines, vec![(1, b"a".to_vec()), (2, b"b".to_vec())]);
    }

    #[test]
    fn trailing_terminator_adds_no_line() {
        assert_eq!(split(&[b"a\n"]).len(), 1);
        assert_eq!(split(&[b""]).len(), 0);
        assert_eq!(split(&[b"\n\n"]).len(), 2);
    }

    #[test]
    fn long_lines_are_cut_and_flagged() {
        let long = vec![b'7'; MAX_LINE_BYTES + 10];
        for chunks in [
            vec![&long[..], b"\nok\n"],
            vec![&long[..500], &long[500..], b"\nok\n"],
        ] {
            let mut splitter = LineSplitter::new();
            let mut out = Vec::new();
            for c in chunks {
                splitter.feed(c, None, &mut |l| out.push((l.truncated, l.bytes.len())));
            }
            assert_eq!(out, vec![(true, MAX_LINE_BYTES), (false, 2)]);
        }
        // Inside one chunk too.
        let mut inside = long.clone();
        inside.extend_from_slice(b"\nok\n");
        let mut out = Vec::new();
        LineSplitter::new().feed(&inside, None, &mut |l| {
            out.push((l.truncated, l.bytes.len()))
        });
        assert_eq!(out, vec![(true, MAX_LINE_BYTES), (false, 2)]);
    }

    #[test]
    fn a_line_arrives_with_its_first_byte() {
        let mut splitter = LineSplitter::new();
        let mut out = Vec::new();
        splitter.feed(b"ab", Some(1.0), &mut |l| out.push(l.arrival_s));
        splitter.feed(b"c\nd\n", Some(2.0), &mut |l| out.push(l.arrival_s));
        assert_eq!(out, vec![Some(1.0), Some(2.0)]);
    }
}
