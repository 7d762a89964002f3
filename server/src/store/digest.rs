//! The identity of a stream's stored samples: a SHA-256 chain over its chunk payloads
//! in order, kept up to date as chunks are committed (`db::samples`), so that a cached
//! analysis is found without reading a sample.
//!
//! ```text
//! d₀     = SHA-256("vibrolab stream v1")
//! d(k+1) = SHA-256(d(k) ‖ SHA-256(payload k))
//! ```
//!
//! Chunks are immutable and only ever appended, so `(d(n), n)` names the first `n`
//! chunks: the same chunks give the same digest whether it was advanced at each commit
//! or computed afterwards from the stored chunks.

use sha2::{Digest, Sha256};

/// SHA-256 of a text, hex: what is stored instead of a secret (secrets are 256-bit
/// random, so a fast hash is enough: no dictionary to attack), and the short name
/// of an analysis's key.
pub fn sha256_hex(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The digest of a stream's first `chunks` chunks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ContentDigest {
    hash: [u8; 32],
    chunks: i64,
}

impl ContentDigest {
    /// The digest of no chunk.
    pub fn empty() -> Self {
        Self {
            hash: Sha256::digest(b"vibrolab stream v1").into(),
            chunks: 0,
        }
    }

    /// The digest of these payloads, in order.
    pub fn of<'a>(payloads: impl IntoIterator<Item = &'a [u8]>) -> Self {
        let mut digest = Self::empty();
        for payload in payloads {
            digest.push(payload);
        }
        digest
    }

    /// As stored (`streams.content_digest`, `content_chunks`); `None` if malformed.
    pub fn from_stored(hex: &str, chunks: i64) -> Option<Self> {
        if hex.len() != 64 || chunks < 0 {
            return None;
        }
        let mut hash = [0u8; 32];
        for (byte, pair) in hash.iter_mut().zip(hex.as_bytes().chunks(2)) {
            *byte = u8::from_str_radix(std::str::from_utf8(pair).ok()?, 16).ok()?;
        }
        Some(Self { hash, chunks })
    }

    /// Advances the chain by the next chunk's payload.
    pub fn push(&mut self, payload: &[u8]) {
        let mut chain = Sha256::new();
        chain.update(self.hash);
        chain.update(Sha256::digest(payload));
        self.hash = chain.finalize().into();
        self.chunks += 1;
    }

    /// The hash in lowercase hex.
    pub fn hex(&self) -> String {
        self.hash.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The number of chunks covered.
    pub fn chunks(&self) -> i64 {
        self.chunks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EMPTY_HEX: &str = "89a557c0d805d207521dc764136952f6cb4cf0459aabdc4ee03f9f71de0ba274";

    #[test]
    fn advancing_equals_computing_afterwards_and_order_matters() {
        let payloads: [&[u8]; 3] = [b"first chunk", b"second", b""];
        let mut advanced = ContentDigest::empty();
        for p in payloads {
            advanced.push(p);
        }
        assert_eq!(advanced, ContentDigest::of(payloads));
        assert_eq!(advanced.chunks(), 3);
        let stored = ContentDigest::from_stored(&advanced.hex(), 3).unwrap();
        assert_eq!(stored, advanced);
        assert_ne!(
            ContentDigest::of([payloads[1], payloads[0]]).hex(),
            ContentDigest::of(payloads[..2].iter().copied()).hex()
        );
        assert_ne!(
            ContentDigest::of(payloads[..2].iter().copied()),
            advanced,
            "one more chunk, another digest"
        );
        // SHA-256("vibrolab stream v1"), from `printf 'vibrolab stream v1' | sha256sum`.
        assert_eq!(ContentDigest::empty().hex(), EMPTY_HEX);
        assert_eq!(ContentDigest::from_stored("zz", 0), None);
    }
}
