//! Records read piece by piece, from their first sample, as often as an analysis
//! needs: the way a stored stream of any length is analysed in bounded memory.
//!
//! A [`Replay`] hands out consecutive [`Piece`]s of one record (a stored stream
//! decodes one chunk at a time; [`InMemory`] cuts slices). The streaming analyses
//! ([`crate::timebase::plan_replay`], [`crate::exposure::assess_replay`]) make a
//! few passes over it and hold only their state between pieces, so their memory
//! does not grow with the record. The whole-record functions are the same passes
//! over one in-memory piece: a record cut in pieces gives the same results, to
//! the rounding of the sums that cross a cut.

use crate::exposure::ClippingCount;
use crate::{Error, Result};

/// Consecutive samples of a record: times (s) and the three axes (m/s²), all of
/// one length, except that `t_s` is empty for an untimed record and the axes are
/// empty in a [`Columns::Times`] pass.
#[derive(Debug, Clone, Copy)]
pub struct Piece<'a> {
    /// Sample times, s.
    pub t_s: &'a [f64],
    /// x, y, z, m/s².
    pub axes: [&'a [f64]; 3],
}

impl<'a> Piece<'a> {
    /// Samples in the piece.
    pub fn len(&self) -> usize {
        self.t_s.len().max(self.axes[0].len())
    }

    /// Whether the piece holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Samples `from .. to` of the piece (of each column that has them).
    pub fn slice(&self, from: usize, to: usize) -> Piece<'a> {
        let cut = |c: &'a [f64]| if c.is_empty() { c } else { &c[from..to] };
        Piece {
            t_s: cut(self.t_s),
            axes: self.axes.map(cut),
        }
    }
}

/// What a pass reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Columns {
    /// The times only (a source may hand out the axes too, or leave them empty).
    Times,
    /// Times and axes.
    All,
}

/// A record that can be read again from its first sample, in pieces.
pub trait Replay {
    /// Samples in the record.
    fn len(&self) -> usize;

    /// Whether the record has no sample.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Calls `visit` on consecutive pieces covering the whole record, in order.
    ///
    /// # Errors
    /// [`Error::Source`] when the record cannot be read; whatever `visit` returns.
    fn replay(
        &mut self,
        columns: Columns,
        visit: &mut dyn FnMut(Piece<'_>) -> Result<()>,
    ) -> Result<()>;

    /// The record's times as runs of evenly spaced samples, when the source knows
    /// them without reading its samples (a stored stream whose chunks each have
    /// uniform time): the runs cover the record in order. `None` (the default):
    /// the times are read by replaying them. The planner then needs no pass over
    /// the times when the runs all lie on one line
    /// ([`crate::timebase::plan_replay`]).
    ///
    /// # Errors
    /// [`Error::Source`] when the source cannot tell.
    fn uniform_runs(&mut self) -> Result<Option<Vec<UniformRun>>> {
        Ok(None)
    }

    /// The samples at the sensor's range, counted by the source on the values as
    /// the sensor gave them (before a calibration the source applies), once a
    /// [`Columns::All`] replay has completed; `None` when it does not count.
    fn clipping(&self) -> Option<ClippingCount> {
        None
    }
}

/// Consecutive samples of a record at evenly spaced times: sample `i` of the run
/// is at `t0_s + i·dt_s` ([`Self::time`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformRun {
    /// Time of the run's first sample, s.
    pub t0_s: f64,
    /// Interval between its samples, s (any value for a run of one sample).
    pub dt_s: f64,
    /// Samples in the run (at least one).
    pub samples: usize,
}

impl UniformRun {
    /// The time of the run's sample `i`, s: `t0_s + i·dt_s`, as a source that hands
    /// out the run's times computes it.
    pub fn time(&self, i: usize) -> f64 {
        self.t0_s + i as f64 * self.dt_s
    }

    /// The time of its last sample, s.
    pub fn last_s(&self) -> f64 {
        self.time(self.samples.saturating_sub(1))
    }
}

/// A record already in memory, handed out in pieces of `piece_len` samples (all
/// of it at once by default).
#[derive(Debug, Clone, Copy)]
pub struct InMemory<'a> {
    t_s: &'a [f64],
    axes: [&'a [f64]; 3],
    piece_len: usize,
}

impl<'a> InMemory<'a> {
    /// A timed record.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when the columns' lengths differ.
    pub fn new(t_s: &'a [f64], axes: [&'a [f64]; 3]) -> Result<Self> {
        let n = t_s.len();
        for (a, name) in axes.iter().zip(["x", "y", "z"]) {
            if a.len() != n {
                return Err(Error::DimensionMismatch {
                    parameter: name.into(),
                    expected: format!("{n} samples, as t_s"),
                    got: format!("{} samples", a.len()),
                });
            }
        }
        Ok(Self {
            t_s,
            axes,
            piece_len: usize::MAX,
        })
    }

    /// A record without times (its plan comes from elsewhere).
    pub fn untimed(axes: [&'a [f64]; 3]) -> Self {
        Self {
            t_s: &[],
            axes,
            piece_len: usize::MAX,
        }
    }

    /// The times only.
    pub fn times(t_s: &'a [f64]) -> Self {
        Self {
            t_s,
            axes: [&[], &[], &[]],
            piece_len: usize::MAX,
        }
    }

    /// The same record handed out `piece_len` samples at a time (at least 1).
    pub fn in_pieces_of(self, piece_len: usize) -> Self {
        Self {
            piece_len: piece_len.max(1),
            ..self
        }
    }
}

impl Replay for InMemory<'_> {
    fn len(&self) -> usize {
        self.t_s
            .len()
            .max(self.axes.iter().map(|a| a.len()).min().unwrap_or(0))
    }

    fn replay(
        &mut self,
        columns: Columns,
        visit: &mut dyn FnMut(Piece<'_>) -> Result<()>,
    ) -> Result<()> {
        let n = self.len();
        let mut start = 0;
        while start < n {
            let end = start.saturating_add(self.piece_len).min(n);
            let t_s = if self.t_s.is_empty() {
                self.t_s
            } else {
                &self.t_s[start..end]
            };
            let axes = match columns {
                Columns::Times if !self.t_s.is_empty() => [&[][..]; 3],
                _ => self
                    .axes
                    .map(|a| if a.is_empty() { a } else { &a[start..end] }),
            };
            visit(Piece { t_s, axes })?;
            start = end;
        }
        Ok(())
    }
}

/// The samples of a record fed in pieces that a block-wise stream still needs:
/// x[from … received), the rest dropped as the stream moves on (the weighting's
/// overlap-save blocks, Welch's pairs of segments).
#[derive(Debug, Default)]
pub(crate) struct KeptSamples {
    kept: Vec<f64>,
    /// Record index of the first kept sample.
    pub(crate) from: usize,
    /// Samples of the record received so far.
    pub(crate) received: usize,
}

impl KeptSamples {
    /// x[i], for `from ≤ i < received`.
    pub(crate) fn at(&self, i: usize) -> f64 {
        self.kept[i - self.from]
    }

    /// x[start … start + len), all kept.
    pub(crate) fn slice(&self, start: usize, len: usize) -> &[f64] {
        &self.kept[start - self.from..start - self.from + len]
    }

    /// The kept samples followed by `fresh` (the next ones), for a block that
    /// straddles them; [`Self::unextend`] takes `fresh` back out.
    pub(crate) fn extend(&mut self, fresh: &[f64]) {
        self.kept.extend_from_slice(fresh);
    }

    /// Undoes [`Self::extend`]: back to x[from … received).
    pub(crate) fn unextend(&mut self) {
        self.kept.truncate(self.received - self.from);
    }

    /// `samples` (x[received …]) received; keeps x[keep_from …] of what is known
    /// (clamped to it).
    pub(crate) fn advance(&mut self, samples: &[f64], keep_from: usize) {
        let available = self.received + samples.len();
        let keep_from = keep_from.min(available);
        if keep_from >= self.received {
            self.kept.clear();
            self.kept
                .extend_from_slice(&samples[keep_from - self.received..]);
        } else {
            self.kept.drain(..keep_from - self.from);
            self.kept.extend_from_slice(samples);
        }
        self.from = keep_from;
        self.received = available;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_cover_the_record_in_order() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let x: Vec<f64> = t.iter().map(|v| 2.0 * v).collect();
        let mut source = InMemory::new(&t, [&x, &x, &x]).unwrap().in_pieces_of(3);
        let mut seen = Vec::new();
        source
            .replay(Columns::All, &mut |p| {
                assert_eq!(p.t_s.len(), p.axes[0].len());
                seen.extend_from_slice(p.axes[0]);
                Ok(())
            })
            .unwrap();
        assert_eq!(seen, x);
        let mut lens = Vec::new();
        source
            .replay(Columns::Times, &mut |p| {
                lens.push(p.len());
                Ok(())
            })
            .unwrap();
        assert_eq!(lens, [3, 3, 3, 1]);
        assert!(InMemory::new(&t, [&x, &x, &x[..4]]).is_err());
    }
}
