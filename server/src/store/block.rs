//! The sample block: three axes of samples as columns, what parsing, storing,
//! the live view and every analysis of the server pass around.

use std::ops::Range;

use super::codec::CodecError;

/// A block of three-axis samples as columns: time in seconds, acceleration in m/s².
///
/// The fields are public for cheap building and reading; [`SampleBlock::validate`]
/// (called by [`encode_chunk`]) checks equal lengths, finite values and
/// non-decreasing time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleBlock {
    /// Sample times (s), non-decreasing.
    pub t_s: Vec<f64>,
    /// x acceleration (m/s²).
    pub x_m_s2: Vec<f64>,
    /// y acceleration (m/s²).
    pub y_m_s2: Vec<f64>,
    /// z acceleration (m/s²).
    pub z_m_s2: Vec<f64>,
}

impl SampleBlock {
    /// Builds a block and validates it.
    ///
    /// # Errors
    /// As [`SampleBlock::validate`].
    pub fn new(
        t_s: Vec<f64>,
        x_m_s2: Vec<f64>,
        y_m_s2: Vec<f64>,
        z_m_s2: Vec<f64>,
    ) -> Result<Self, CodecError> {
        let block = Self {
            t_s,
            x_m_s2,
            y_m_s2,
            z_m_s2,
        };
        block.validate()?;
        Ok(block)
    }

    /// An empty block with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t_s: Vec::with_capacity(n),
            x_m_s2: Vec::with_capacity(n),
            y_m_s2: Vec::with_capacity(n),
            z_m_s2: Vec::with_capacity(n),
        }
    }

    /// Appends one sample: time (s) and (x, y, z) in m/s².
    pub fn push(&mut self, t_s: f64, [x, y, z]: [f64; 3]) {
        self.t_s.push(t_s);
        self.x_m_s2.push(x);
        self.y_m_s2.push(y);
        self.z_m_s2.push(z);
    }

    /// Appends every sample of `other`.
    pub fn append(&mut self, other: &SampleBlock) {
        self.t_s.extend_from_slice(&other.t_s);
        self.x_m_s2.extend_from_slice(&other.x_m_s2);
        self.y_m_s2.extend_from_slice(&other.y_m_s2);
        self.z_m_s2.extend_from_slice(&other.z_m_s2);
    }

    /// Number of samples (the length of `t_s`).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the block holds no samples.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The three acceleration columns, x, y, z.
    pub fn axes(&self) -> [&[f64]; 3] {
        [&self.x_m_s2, &self.y_m_s2, &self.z_m_s2]
    }

    /// Time of the first sample (s), if any.
    pub fn t_start_s(&self) -> Option<f64> {
        self.t_s.first().copied()
    }

    /// Time of the last sample (s), if any.
    pub fn t_end_s(&self) -> Option<f64> {
        self.t_s.last().copied()
    }

    /// A copy of the samples at indices `range`, clamped to the block.
    pub fn slice(&self, range: Range<usize>) -> SampleBlock {
        let end = range.end.min(self.len());
        let start = range.start.min(end);
        let take = |v: &Vec<f64>| v.get(start..end).map(<[f64]>::to_vec).unwrap_or_default();
        SampleBlock {
            t_s: take(&self.t_s),
            x_m_s2: take(&self.x_m_s2),
            y_m_s2: take(&self.y_m_s2),
            z_m_s2: take(&self.z_m_s2),
        }
    }

    /// The samples with `from_s ≤ t ≤ to_s` (both ends inclusive), assuming the
    /// block is valid (non-decreasing time).
    pub fn window(&self, from_s: f64, to_s: f64) -> SampleBlock {
        let start = self.t_s.partition_point(|&t| t < from_s);
        let end = self.t_s.partition_point(|&t| t <= to_s);
        self.slice(start..end)
    }

    /// Checks the block: equal column lengths, finite values, non-decreasing time.
    ///
    /// # Errors
    /// [`CodecError::InvalidBlock`] naming the column and the first bad index.
    pub fn validate(&self) -> Result<(), CodecError> {
        let n = self.t_s.len();
        for (field, column) in [
            ("x_m_s2", &self.x_m_s2),
            ("y_m_s2", &self.y_m_s2),
            ("z_m_s2", &self.z_m_s2),
        ] {
            if column.len() != n {
                return Err(CodecError::invalid(
                    field,
                    format!("has {} samples, t_s has {n}", column.len()),
                ));
            }
        }
        for (field, column) in [
            ("t_s", &self.t_s),
            ("x_m_s2", &self.x_m_s2),
            ("y_m_s2", &self.y_m_s2),
            ("z_m_s2", &self.z_m_s2),
        ] {
            if let Some(i) = column.iter().position(|v| !v.is_finite()) {
                return Err(CodecError::invalid(
                    field,
                    format!("value at index {i} is not finite"),
                ));
            }
        }
        if let Some(i) = self.t_s.windows(2).position(|w| w[1] < w[0]) {
            return Err(CodecError::invalid(
                "t_s",
                format!("time decreases at index {}", i + 1),
            ));
        }
        Ok(())
    }
}
