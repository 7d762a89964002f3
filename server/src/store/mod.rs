//! Chunked columnar sample storage.
//!
//! Samples are kept as encoded chunks (see [`codec`]), each with its time span,
//! so a window query decodes only the chunks it overlaps.

pub mod block;
pub mod codec;
pub mod digest;

pub use block::SampleBlock;
pub use codec::{
    ChunkHeader, CodecError, ColumnEncoding, EncodedChunk, PredictorKind, TimeEncoding,
    decode_chunk, decode_window, encode_chunk, encode_chunks, read_header,
};
pub use digest::ContentDigest;
