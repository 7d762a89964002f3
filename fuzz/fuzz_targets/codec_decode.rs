//! The chunk codec's decoder on stored bytes. With the first byte odd, the length
//! field and CRC-32 trailer are fixed up first, so that mutations reach the zstd
//! payload, the varints and the predictors instead of stopping at the checksum.
#![no_main]

use libfuzzer_sys::fuzz_target;
use server::store::codec::{MAGIC, decode_chunk, read_header};

const HEADER_LEN: usize = 45;

fn crc32(bytes: &[u8]) -> u32 {
    // CRC-32/ISO-HDLC, bitwise (the codec uses a table; the value is the same).
    !bytes.iter().fold(!0u32, |mut crc, &b| {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 { 0xEDB8_8320 ^ (crc >> 1) } else { crc >> 1 };
        }
        crc
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut chunk = rest.to_vec();
    if mode & 1 == 1 && chunk.len() >= HEADER_LEN {
        chunk[..4].copy_from_slice(&MAGIC);
        chunk[4] = 1;
        let compressed = (chunk.len() - HEADER_LEN) as u32;
        chunk[41..45].copy_from_slice(&compressed.to_le_bytes());
        let crc = crc32(&chunk);
        chunk.extend_from_slice(&crc.to_le_bytes());
    }
    let header = read_header(&chunk);
    if let Ok(block) = decode_chunk(&chunk) {
        let header = header.expect("a chunk that decodes has a valid header");
        assert_eq!(block.len(), header.samples);
        assert!(block.validate().is_ok(), "a decoded chunk is a valid block");
    }
});
