//! The CRC-32 that closes every chunk.

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), the zlib/PNG checksum, by
/// crc32fast (carry-less multiplication where the CPU has it: every chunk read or
/// written is checked whole, so a byte-at-a-time table was a fifth of a stored
/// analysis's time). Check value: `crc32(b"123456789") == 0xCBF43926`.
pub(super) fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}
