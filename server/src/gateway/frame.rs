//! The binary batch frame of the ingest protocol (`VLB1`, docs/ingest-protocol.md):
//! what the gateway spools and sends.

/// Magic of a binary batch frame.
pub const MAGIC: [u8; 4] = *b"VLB1";
/// Bytes before the samples.
pub const HEADER_LEN: usize = 40;
/// Most samples in one frame (the server's limit).
pub const MAX_SAMPLES: usize = 65_536;

/// One batch of samples at `t0_s + i·dt_s`, values `count · quantum_m_s2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Batch sequence number of the stream.
    pub seq: u64,
    /// Time of the first sample on the session's clock (s).
    pub t0_s: f64,
    /// Sample period (s, > 0).
    pub dt_s: f64,
    /// m/s² per count (> 0).
    pub quantum_m_s2: f64,
    /// x, y, z counts per sample.
    pub counts: Vec<[i32; 3]>,
}

impl Frame {
    /// Time of the last sample (s).
    pub fn last_t_s(&self) -> f64 {
        self.t0_s + self.counts.len().saturating_sub(1) as f64 * self.dt_s
    }

    /// The frame's bytes, little-endian.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN + 12 * self.counts.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&self.seq.to_le_bytes());
        out.extend_from_slice(&self.t0_s.to_le_bytes());
        out.extend_from_slice(&self.dt_s.to_le_bytes());
        out.extend_from_slice(&self.quantum_m_s2.to_le_bytes());
        out.extend_from_slice(&(self.counts.len() as u32).to_le_bytes());
        for sample in &self.counts {
            for count in sample {
                out.extend_from_slice(&count.to_le_bytes());
            }
        }
        out
    }

    /// Reads a frame back; `None` when the bytes are not one whole frame.
    pub fn decode(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < HEADER_LEN || bytes[0..4] != MAGIC {
            return None;
        }
        let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or([0; 8]));
        let f64_at = |at: usize| f64::from_bits(u64_at(at));
        let n = u32::from_le_bytes(bytes[36..40].try_into().ok()?) as usize;
        if n > MAX_SAMPLES || bytes.len() != HEADER_LEN + 12 * n {
            return None;
        }
        let i32_at = |at: usize| i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap_or([0; 4]));
        let counts = (0..n)
            .map(|i| {
                let at = HEADER_LEN + 12 * i;
                [i32_at(at), i32_at(at + 4), i32_at(at + 8)]
            })
            .collect();
        Some(Self {
            seq: u64_at(4),
            t0_s: f64_at(12),
            dt_s: f64_at(20),
            quantum_m_s2: f64_at(28),
            counts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_server_decodes_what_the_gateway_encodes() {
        let frame = Frame {
            seq: 42,
            t0_s: 12.5,
            dt_s: 0.0025,
            quantum_m_s2: 0.01,
            counts: vec![[322, -184, 1028], [i32::MIN, 0, i32::MAX]],
        };
        let bytes = frame.encode();
        assert_eq!(bytes.len(), HEADER_LEN + 24);
        let server = crate::http::ingest::decode_binary(&bytes).expect("server decodes");
        assert_eq!(server.seq, 42);
        assert_eq!(server.block.len(), 2);
        assert!((server.block.t_s[1] - 12.5025).abs() < 1e-12);
        assert_eq!(Frame::decode(&bytes), Some(frame));
        assert_eq!(Frame::decode(&bytes[..bytes.len() - 1]), None);
    }
}
