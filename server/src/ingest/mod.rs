//! Ingestion: parsers for what Arduino sketches print, the time base, the
//! WebSocket protocol and the serial gateway.

pub mod meter_log;
pub mod parse;
pub mod protocol;
pub mod recording;
pub mod uff;
pub mod upload;
pub mod wav;
