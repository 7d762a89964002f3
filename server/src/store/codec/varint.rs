//! Zigzag mapping and LEB128 varints, the integer coding of every payload column.

use super::CodecError;

/// A varint of any 64-bit value takes at most this many bytes.
pub(super) const MAX_VARINT_LEN: usize = 10;

/// Signed to unsigned so that small magnitudes stay small: 0, −1, 1, −2 → 0, 1, 2, 3.
pub(super) fn zigzag(v: i64) -> u64 {
    ((v << 1) ^ (v >> 63)) as u64
}

/// The inverse of [`zigzag`].
pub(super) fn unzigzag(u: u64) -> i64 {
    ((u >> 1) as i64) ^ -((u & 1) as i64)
}

/// Appends `u` as an unsigned LEB128 varint (7 bits a byte, low first).
pub(super) fn write_varint(mut u: u64, out: &mut Vec<u8>) {
    while u >= 0x80 {
        out.push((u as u8) | 0x80);
        u >>= 7;
    }
    out.push(u as u8);
}

/// Reads varints from a payload, keeping its position.
pub(super) struct VarintReader<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> VarintReader<'a> {
    /// The next `len` bytes, as they are.
    pub(super) fn take(&mut self, len: usize) -> Result<&'a [u8], CodecError> {
        let bytes = self
            .pos
            .checked_add(len)
            .and_then(|end| self.bytes.get(self.pos..end))
            .ok_or_else(|| CodecError::corrupt("payload ends inside an exact column"))?;
        self.pos += len;
        Ok(bytes)
    }

    /// Reads one LEB128 varint, rejecting truncation and values past 64 bits.
    pub(super) fn next(&mut self) -> Result<u64, CodecError> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = *self
                .bytes
                .get(self.pos)
                .ok_or_else(|| CodecError::corrupt("payload ends inside a varint"))?;
            self.pos += 1;
            let bits = u64::from(byte & 0x7f);
            if shift == 63 && bits > 1 {
                return Err(CodecError::corrupt("varint overflows 64 bits"));
            }
            value |= bits << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(CodecError::corrupt("varint longer than 10 bytes"))
    }
}
