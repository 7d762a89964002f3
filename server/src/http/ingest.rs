//! WebSocket ingest, `GET /api/v1/streams/{id}/ingest`: batches of samples with
//! sequence numbers, each acknowledged only after it is committed, a resent batch
//! ignored, and the resume point told on every (re)connect. Protocol:
//! `docs/ingest-protocol.md`.

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;
use serde_json::json;

use super::error::{ApiResult, Problem};
use super::extract::AppQuery;
use super::streams::authorized_stream;
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::ingest::parse::{FormatChoice, ParseOptions, Parser};
use crate::samples::{self, SampleError};
use crate::state::AppState;
use crate::store::SampleBlock;
use crate::telemetry::Metrics;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(ingest))
}

/// Magic of a binary batch frame.
pub const BINARY_MAGIC: [u8; 4] = *b"VLB1";
/// Bytes before the samples in a binary frame.
pub const BINARY_HEADER_LEN: usize = 40;
/// Most samples in one batch.
pub const MAX_BATCH_SAMPLES: usize = 65_536;
/// Largest frame accepted (a full binary batch plus slack).
pub const MAX_FRAME_BYTES: usize = BINARY_HEADER_LEN + MAX_BATCH_SAMPLES * 12 + 1024;

/// Options of a text-frame connection.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
pub struct IngestQuery {
    /// Format of the lines in text frames (default `auto`).
    #[param(value_type = Option<String>)]
    pub format: Option<FormatChoice>,
}

/// A text batch: raw lines as the sketch printed them.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TextBatch {
    seq: u64,
    t0_s: f64,
    lines: String,
}

/// A decoded batch, ready to store.
struct Batch {
    seq: i64,
    block: SampleBlock,
    quantum_m_s2: f64,
    rejected: Vec<serde_json::Value>,
}

/// Opens a WebSocket that writes batches of samples to the stream (see docs/ingest-protocol.md).
#[utoipa::path(get, path = "/api/v1/streams/{id}/ingest", tag = "streams",
    params(("id" = i64, Path, description = "Stream id"), IngestQuery),
    responses((status = 101, description = "Switching to the WebSocket ingest protocol"),
        (status = 401, body = Problem), (status = 403, body = Problem), (status = 404, body = Problem)))]
async fn ingest(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    AppQuery(q): AppQuery<IngestQuery>,
    ws: WebSocketUpgrade,
) -> ApiResult<Response> {
    let stream = authorized_stream(&state, &principal, id, Need::Write).await?;
    let format = q.format.unwrap_or_default();
    Ok(ws
        .max_message_size(MAX_FRAME_BYTES)
        .max_frame_size(MAX_FRAME_BYTES)
        .on_upgrade(move |socket| session(socket, state, stream.id, stream.sample_rate_hz, format)))
}

async fn send(socket: &mut WebSocket, value: serde_json::Value) -> bool {
    socket
        .send(Message::Text(value.to_string().into()))
        .await
        .is_ok()
}

async fn session(
    mut socket: WebSocket,
    state: AppState,
    stream_id: i64,
    rate_hz: f64,
    format: FormatChoice,
) {
    let mut next_seq = match samples_next_seq(&state, stream_id).await {
        Ok(n) => n,
        Err(e) => {
            let _ = send(
                &mut socket,
                json!({"type": "error", "code": "unavailable", "message": e, "retry_after_s": 2}),
            )
            .await;
            return;
        }
    };
    let hello = json!({"type": "hello", "stream_id": stream_id, "next_seq": next_seq, "sample_rate_hz": rate_hz, "max_batch_samples": MAX_BATCH_SAMPLES});
    if !send(&mut socket, hello).await {
        return;
    }
    while let Some(Ok(message)) = socket.recv().await {
        let decoded = match message {
            Message::Binary(bytes) => decode_binary_batch(&bytes),
            Message::Text(text) => decode_text(text.as_str(), rate_hz, format),
            Message::Close(_) => break,
            Message::Ping(_) | Message::Pong(_) => continue,
        };
        let batch = match decoded {
            Ok(batch) => batch,
            Err(message) => {
                if !send(&mut socket, json!({"type": "error", "code": "malformed_batch", "message": message, "next_seq": next_seq})).await {
                    break;
                }
                continue;
            }
        };
        let reply = if batch.seq < next_seq {
            json!({"type": "ack", "seq": batch.seq, "accepted": 0, "duplicate": true, "next_seq": next_seq})
        } else if batch.seq > next_seq {
            json!({"type": "error", "code": "sequence_gap", "message": format!("expected batch {next_seq}, got {}", batch.seq), "next_seq": next_seq})
        } else {
            match samples::append_batch(
                &state.db,
                &state.ingest_writer,
                stream_id,
                batch.seq,
                &batch.block,
                batch.quantum_m_s2,
            )
            .await
            {
                Ok(stored) => {
                    next_seq = batch.seq + 1;
                    if stored {
                        Metrics::add(&state.metrics.samples_ingested, batch.block.len() as u64);
                        state.live.publish(stream_id, batch.seq, &batch.block);
                    }
                    json!({"type": "ack", "seq": batch.seq, "accepted": if stored { batch.block.len() } else { 0 },
                           "duplicate": !stored, "rejected": batch.rejected, "next_seq": next_seq})
                }
                Err(SampleError::Codec(e)) => {
                    json!({"type": "error", "code": "invalid_batch", "message": e.to_string(), "next_seq": next_seq})
                }
                Err(SampleError::Db(e)) => {
                    tracing::warn!(error = %e, stream_id, "ingest batch not committed");
                    json!({"type": "error", "code": "unavailable", "message": "the batch was not committed; back off and resend", "retry_after_s": 2, "next_seq": next_seq})
                }
            }
        };
        if !send(&mut socket, reply).await {
            break;
        }
    }
}

async fn samples_next_seq(state: &AppState, stream_id: i64) -> Result<i64, String> {
    crate::db::samples::next_batch_seq(&state.db, stream_id)
        .await
        .map_err(|e| {
            tracing::warn!(error = %e, "reading the ingest resume point");
            "the database is unavailable; retry shortly".to_string()
        })
}

fn f64_at(bytes: &[u8], at: usize) -> f64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&bytes[at..at + 8]);
    f64::from_le_bytes(b)
}

/// Decodes a binary batch frame (layout in docs/ingest-protocol.md).
pub fn decode_binary(bytes: &[u8]) -> Result<SampleBlockFrame, String> {
    if bytes.len() < BINARY_HEADER_LEN {
        return Err(format!(
            "a binary batch has a {BINARY_HEADER_LEN}-byte header; got {} bytes",
            bytes.len()
        ));
    }
    if bytes[0..4] != BINARY_MAGIC {
        return Err("a binary batch starts with the magic bytes VLB1".into());
    }
    let mut seq = [0u8; 8];
    seq.copy_from_slice(&bytes[4..12]);
    let seq = u64::from_le_bytes(seq);
    let (t0_s, dt_s, quantum) = (f64_at(bytes, 12), f64_at(bytes, 20), f64_at(bytes, 28));
    let mut n = [0u8; 4];
    n.copy_from_slice(&bytes[36..40]);
    let n = u32::from_le_bytes(n) as usize;
    if seq > i64::MAX as u64 {
        return Err("seq is out of range".into());
    }
    if !t0_s.is_finite() {
        return Err("t0_s must be finite".into());
    }
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err("dt_s must be a positive number of seconds".into());
    }
    if !(quantum.is_finite() && quantum > 0.0) {
        return Err("quantum_m_s2 must be positive".into());
    }
    if n > MAX_BATCH_SAMPLES {
        return Err(format!(
            "at most {MAX_BATCH_SAMPLES} samples per batch, got {n}"
        ));
    }
    if bytes.len() != BINARY_HEADER_LEN + n * 12 {
        return Err(format!(
            "{n} samples need {} bytes, the frame has {}",
            BINARY_HEADER_LEN + n * 12,
            bytes.len()
        ));
    }
    let mut block = SampleBlock::with_capacity(n);
    for i in 0..n {
        let at = BINARY_HEADER_LEN + i * 12;
        let count = |k: usize| {
            let mut b = [0u8; 4];
            b.copy_from_slice(&bytes[at + 4 * k..at + 4 * k + 4]);
            f64::from(i32::from_le_bytes(b)) * quantum
        };
        block.push(t0_s + i as f64 * dt_s, [count(0), count(1), count(2)]);
    }
    Ok(SampleBlockFrame {
        seq: seq as i64,
        block,
        quantum_m_s2: quantum,
    })
}

/// A decoded binary frame.
pub struct SampleBlockFrame {
    /// Batch sequence number.
    pub seq: i64,
    /// The samples.
    pub block: SampleBlock,
    /// Their quantum (m/s² per count).
    pub quantum_m_s2: f64,
}

impl From<SampleBlockFrame> for Batch {
    fn from(f: SampleBlockFrame) -> Self {
        Batch {
            seq: f.seq,
            block: f.block,
            quantum_m_s2: f.quantum_m_s2,
            rejected: Vec::new(),
        }
    }
}

fn decode_binary_batch(bytes: &[u8]) -> Result<Batch, String> {
    decode_binary(bytes).map(Batch::from)
}

fn decode_text(text: &str, rate_hz: f64, format: FormatChoice) -> Result<Batch, String> {
    let batch: TextBatch = serde_json::from_str(text)
        .map_err(|e| format!("a text batch is {{\"seq\", \"t0_s\", \"lines\"}}: {e}"))?;
    if batch.seq > i64::MAX as u64 || !batch.t0_s.is_finite() {
        return Err("seq or t0_s is out of range".into());
    }
    let mut parser = Parser::new(ParseOptions {
        format,
        nominal_rate: analysis::units::SampleRate::new(rate_hz).ok(),
        first_line: crate::ingest::parse::FirstLinePolicy::Keep,
        ..Default::default()
    });
    parser.feed(batch.lines.as_bytes());
    let capture = parser.finish();
    let rejected = capture
        .rejected
        .iter()
        .map(|r| json!({"line": r.line, "reason": r.reason}))
        .collect();
    let quantum_m_s2 = capture.quantum_m_s2;
    let mut block = SampleBlock::from(capture.samples);
    for t in &mut block.t_s {
        *t += batch.t0_s;
    }
    Ok(Batch {
        seq: batch.seq as i64,
        block,
        quantum_m_s2,
        rejected,
    })
}
