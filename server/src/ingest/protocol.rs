//! The WebSocket ingest protocol (docs/ingest-protocol.md), defined once for both
//! ends: the binary `VLB1` batch frame (encode and decode, one set of constants),
//! the text batch, and the server's messages with their error codes. The server
//! (`http::ingest`) and the gateway (`gateway::link`, `gateway::spool`) use it;
//! `protocol_matches_its_document` checks the document against it.

use serde::{Deserialize, Serialize};

/// Magic of a binary batch frame.
pub const MAGIC: [u8; 4] = *b"VLB1";
/// Bytes before the samples in a binary frame.
pub const HEADER_LEN: usize = 40;
/// Bytes per sample in a binary frame (x, y, z as i32 counts).
pub const SAMPLE_LEN: usize = 12;
/// Most samples in one batch, binary or text.
pub const MAX_BATCH_SAMPLES: usize = 65_536;
/// Largest WebSocket frame the server accepts (a full binary batch plus slack).
pub const MAX_FRAME_BYTES: usize = HEADER_LEN + MAX_BATCH_SAMPLES * SAMPLE_LEN + 1024;

/// One binary batch: samples at `t0_s + i·dt_s`, values `count · quantum_m_s2`.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchFrame {
    /// Batch sequence number of the stream (0, 1, …).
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

impl BatchFrame {
    /// Time of the last sample (s).
    pub fn last_t_s(&self) -> f64 {
        self.t0_s + self.counts.len().saturating_sub(1) as f64 * self.dt_s
    }

    /// The frame's bytes, little-endian (layout in docs/ingest-protocol.md).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN + SAMPLE_LEN * self.counts.len());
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

    /// Reads a frame, checking what the server stores from it: its layout
    /// ([`Self::decode_layout`]), a `seq` that fits a database integer, finite
    /// times and a positive period and quantum.
    ///
    /// # Errors
    /// What is wrong, in the words the server sends back (`malformed_batch`).
    pub fn decode(bytes: &[u8]) -> Result<Self, String> {
        let frame = Self::decode_layout(bytes)?;
        if i64::try_from(frame.seq).is_err() {
            return Err("seq is out of range".into());
        }
        if !frame.t0_s.is_finite() {
            return Err("t0_s must be finite".into());
        }
        if !(frame.dt_s.is_finite() && frame.dt_s > 0.0) {
            return Err("dt_s must be a positive number of seconds".into());
        }
        if !(frame.quantum_m_s2.is_finite() && frame.quantum_m_s2 > 0.0) {
            return Err("quantum_m_s2 must be positive".into());
        }
        Ok(frame)
    }

    /// Reads a frame's layout only: the header and magic, at most
    /// [`MAX_BATCH_SAMPLES`] samples and exactly their bytes (the gateway's spool
    /// reads its records back so, keeping what it wrote whatever the values).
    ///
    /// # Errors
    /// What is wrong with the layout.
    pub fn decode_layout(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < HEADER_LEN {
            return Err(format!(
                "a binary batch has a {HEADER_LEN}-byte header; got {} bytes",
                bytes.len()
            ));
        }
        if bytes[0..4] != MAGIC {
            return Err("a binary batch starts with the magic bytes VLB1".into());
        }
        let word = |at: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[at..at + 8]);
            u64::from_le_bytes(b)
        };
        let (seq, t0_s, dt_s, quantum_m_s2) = (
            word(4),
            f64::from_bits(word(12)),
            f64::from_bits(word(20)),
            f64::from_bits(word(28)),
        );
        let mut n = [0u8; 4];
        n.copy_from_slice(&bytes[36..40]);
        let n = u32::from_le_bytes(n) as usize;
        if n > MAX_BATCH_SAMPLES {
            return Err(format!(
                "at most {MAX_BATCH_SAMPLES} samples per batch, got {n}"
            ));
        }
        if bytes.len() != HEADER_LEN + n * SAMPLE_LEN {
            return Err(format!(
                "{n} samples need {} bytes, the frame has {}",
                HEADER_LEN + n * SAMPLE_LEN,
                bytes.len()
            ));
        }
        let counts = bytes[HEADER_LEN..]
            .chunks_exact(SAMPLE_LEN)
            .map(|sample| {
                let count = |k: usize| {
                    let mut b = [0u8; 4];
                    b.copy_from_slice(&sample[4 * k..4 * k + 4]);
                    i32::from_le_bytes(b)
                };
                [count(0), count(1), count(2)]
            })
            .collect();
        Ok(Self {
            seq,
            t0_s,
            dt_s,
            quantum_m_s2,
            counts,
        })
    }
}

/// A text batch (client → server): raw lines as the sketch printed them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextBatch {
    /// Batch sequence number.
    pub seq: u64,
    /// Time of the batch's first sample on the session's clock (s).
    pub t0_s: f64,
    /// The lines.
    pub lines: String,
}

/// A line of a text batch that is not a sample, as the ack reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectedLine {
    /// Its number within the batch (1-based).
    pub line: u64,
    /// Why (the parser's reasons, `startup_banner`, `csv_header`, …).
    pub reason: super::parse::RejectReason,
}

/// What the server sends (text frames, JSON with a `type`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// On connect: where to resume.
    Hello {
        /// The stream.
        stream_id: i64,
        /// One past the highest committed batch (0 for a new stream).
        next_seq: i64,
        /// The stream's nominal rate.
        sample_rate_hz: f64,
        /// Most samples per batch.
        max_batch_samples: usize,
    },
    /// A batch committed (or already committed: `duplicate`).
    Ack {
        /// The batch.
        seq: i64,
        /// Samples stored from it.
        accepted: usize,
        /// True when it was committed before and stored no second time.
        duplicate: bool,
        /// Lines of a text batch that are not samples.
        #[serde(default)]
        rejected: Vec<RejectedLine>,
        /// The next batch expected.
        next_seq: i64,
    },
    /// A batch not stored, or the connection ending.
    Error {
        /// What happened.
        code: IngestErrorCode,
        /// For a person.
        message: String,
        /// The next batch expected, when known.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        next_seq: Option<i64>,
        /// Whole seconds to back off before resending.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        retry_after_s: Option<u32>,
    },
}

impl ServerMessage {
    /// An error message.
    pub fn error(code: IngestErrorCode, message: impl Into<String>) -> Self {
        Self::Error {
            code,
            message: message.into(),
            next_seq: None,
            retry_after_s: None,
        }
    }

    /// This error with the resume point.
    #[must_use]
    pub fn at(mut self, next: i64) -> Self {
        if let Self::Error { next_seq, .. } = &mut self {
            *next_seq = Some(next);
        }
        self
    }

    /// This error with a back-off.
    #[must_use]
    pub fn retry_after(mut self, seconds: u32) -> Self {
        if let Self::Error { retry_after_s, .. } = &mut self {
            *retry_after_s = Some(seconds);
        }
        self
    }

    /// The JSON text of the frame.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| {
            format!(r#"{{"type":"error","code":"unavailable","message":"{e}"}}"#)
        })
    }
}

/// The codes of the server's error messages (docs/ingest-protocol.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IngestErrorCode {
    /// `seq` is past `next_seq`: resend from `next_seq` (nothing stored).
    SequenceGap,
    /// The frame does not decode (nothing stored; the connection stays open).
    MalformedBatch,
    /// The samples cannot be stored (e.g. times going backwards).
    InvalidBatch,
    /// The database did not commit: back off `retry_after_s` and resend.
    Unavailable,
    /// The database is out of space (nothing stored).
    StorageFull,
    /// Nothing was received for the server's idle timeout; it closes.
    IdleTimeout,
    /// A code this build does not know (a newer server): its message still tells.
    #[serde(other)]
    Other,
}

impl IngestErrorCode {
    /// Every code.
    pub const ALL: [Self; 6] = [
        Self::SequenceGap,
        Self::MalformedBatch,
        Self::InvalidBatch,
        Self::Unavailable,
        Self::StorageFull,
        Self::IdleTimeout,
    ];

    /// The code as sent.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::SequenceGap => "sequence_gap",
            Self::MalformedBatch => "malformed_batch",
            Self::InvalidBatch => "invalid_batch",
            Self::Unavailable => "unavailable",
            Self::StorageFull => "storage_full",
            Self::IdleTimeout => "idle_timeout",
            Self::Other => "other",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_decodes_as_it_was_encoded_and_bad_frames_say_why() {
        let frame = BatchFrame {
            seq: 42,
            t0_s: 12.5,
            dt_s: 0.0025,
            quantum_m_s2: 0.01,
            counts: vec![[322, -184, 1028], [i32::MIN, 0, i32::MAX]],
        };
        let bytes = frame.encode();
        assert_eq!(bytes.len(), HEADER_LEN + 2 * SAMPLE_LEN);
        assert_eq!(BatchFrame::decode(&bytes), Ok(frame.clone()));
        assert!((frame.last_t_s() - 12.5025).abs() < 1e-12);
        let short = BatchFrame::decode(&bytes[..bytes.len() - 1]).unwrap_err();
        assert!(short.contains("need 64 bytes"), "{short}");
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(BatchFrame::decode(&magic).unwrap_err().contains("VLB1"));
        for (at, value, says) in [
            (12, f64::NAN, "t0_s"),
            (20, 0.0, "dt_s"),
            (28, -1.0, "quantum_m_s2"),
        ] {
            let mut bad = bytes.clone();
            bad[at..at + 8].copy_from_slice(&value.to_le_bytes());
            assert!(BatchFrame::decode(&bad).unwrap_err().contains(says));
        }
        let mut zero = bytes.clone();
        zero[28..36].copy_from_slice(&0.0f64.to_le_bytes());
        assert_eq!(BatchFrame::decode_layout(&zero).unwrap().quantum_m_s2, 0.0);
        let mut far = bytes;
        far[4..12].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(BatchFrame::decode(&far).unwrap_err().contains("seq"));
    }

    /// Every message type, field and error code is in docs/ingest-protocol.md as
    /// the server sends it.
    #[test]
    fn protocol_matches_its_document() {
        let doc = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../docs/ingest-protocol.md"
        ))
        .unwrap();
        let messages = [
            ServerMessage::Hello {
                stream_id: 1,
                next_seq: 0,
                sample_rate_hz: 400.0,
                max_batch_samples: MAX_BATCH_SAMPLES,
            },
            ServerMessage::Ack {
                seq: 0,
                accepted: 1,
                duplicate: false,
                rejected: vec![RejectedLine {
                    line: 1,
                    reason: crate::ingest::parse::RejectReason::CsvHeader,
                }],
                next_seq: 1,
            },
            ServerMessage::error(IngestErrorCode::Unavailable, "m")
                .at(1)
                .retry_after(2),
        ];
        for message in messages {
            let value: serde_json::Value = serde_json::from_str(&message.to_json()).unwrap();
            let object = value.as_object().unwrap();
            let kind = object["type"].as_str().unwrap();
            let line = doc
                .lines()
                .find(|l| l.contains(&format!(r#"{{"type": "{kind}""#)))
                .unwrap_or_else(|| panic!("docs/ingest-protocol.md shows no {kind} message"));
            for field in object.keys().filter(|k| *k != "type") {
                assert!(
                    line.contains(&format!(r#""{field}""#)),
                    "the {kind} message's `{field}` is not in: {line}"
                );
            }
            assert_eq!(
                serde_json::from_value::<ServerMessage>(value).unwrap(),
                message
            );
        }
        // A code a newer server may send is still an error whose message is read.
        let newer: ServerMessage =
            serde_json::from_str(r#"{"type": "error", "code": "quota_exceeded", "message": "m"}"#)
                .unwrap();
        assert!(matches!(
            newer,
            ServerMessage::Error {
                code: IngestErrorCode::Other,
                ..
            }
        ));
        for code in IngestErrorCode::ALL {
            assert!(
                doc.contains(&format!("- `{}` —", code.as_str())),
                "docs/ingest-protocol.md does not list the code {}",
                code.as_str()
            );
            assert_eq!(
                serde_json::to_value(code).unwrap(),
                serde_json::json!(code.as_str())
            );
        }
        let magic = String::from_utf8_lossy(&MAGIC);
        assert!(
            doc.contains(&format!("| 0 | 4 | magic `{magic}` |")),
            "magic"
        );
        assert!(
            doc.contains(&format!("| {HEADER_LEN} | {SAMPLE_LEN}·n |")),
            "header"
        );
        let grouped = format!(
            "{} {:03}",
            MAX_BATCH_SAMPLES / 1000,
            MAX_BATCH_SAMPLES % 1000
        );
        assert!(
            doc.contains(&format!("≤ {grouped})")),
            "the batch limit {grouped}"
        );
    }
}
