//! WebSocket ingest, `GET /api/v1/streams/{id}/ingest`: batches of samples with
//! sequence numbers, each acknowledged only after it is committed, a resent batch
//! ignored, and the resume point told on every (re)connect. Protocol:
//! `docs/ingest-protocol.md`.

use std::time::Duration;

use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;

use super::extract::AppQuery;
use super::streams::authorized_stream;
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::error::{ApiError, ApiResult, Problem};
use crate::ingest::parse::{FormatChoice, ParseOptions, Parser};
use crate::ingest::protocol::{
    BatchFrame, IngestErrorCode, MAX_BATCH_SAMPLES, MAX_FRAME_BYTES, RejectedLine, ServerMessage,
    TextBatch,
};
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

/// Options of a text-frame connection.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct IngestQuery {
    /// Format of the lines in text frames (default `auto`).
    #[param(value_type = Option<String>)]
    pub format: Option<FormatChoice>,
}

/// A decoded batch, ready to store.
#[derive(Debug)]
pub struct Batch {
    /// Batch sequence number.
    pub seq: i64,
    /// The samples, on the session's clock.
    pub block: SampleBlock,
    /// Their quantum (m/s² per count).
    pub quantum_m_s2: f64,
    /// Lines of a text batch that are not samples.
    pub rejected: Vec<RejectedLine>,
}

/// The payload of a client's data frame.
#[derive(Debug, Clone, Copy)]
pub enum Frame<'a> {
    /// A binary `VLB1` batch.
    Binary(&'a [u8]),
    /// A JSON text batch `{"seq", "t0_s", "lines"}`.
    Text(&'a str),
}

/// Decodes one data frame as the ingest session does, before any storage: a pure
/// function of the frame, the stream's nominal rate and the `?format=` of the URL.
pub fn decode_frame(frame: Frame<'_>, rate_hz: f64, format: FormatChoice) -> Result<Batch, String> {
    match frame {
        Frame::Binary(bytes) => BatchFrame::decode(bytes).map(Batch::from),
        Frame::Text(text) => decode_text(text, rate_hz, format),
    }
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
    if stream.kind == crate::db::streams::StreamKind::LoggedValues {
        return Err(ApiError::conflict(
            "id",
            "the stream holds a meter's logged values, not samples: ingest into a stream of kind samples",
        ));
    }
    let format = q.format.unwrap_or_default();
    Ok(ws
        .max_message_size(MAX_FRAME_BYTES)
        .max_frame_size(MAX_FRAME_BYTES)
        .on_upgrade(move |socket| session(socket, state, stream.id, stream.sample_rate_hz, format)))
}

/// Sends a message; false when the peer is gone or has not read for `within`
/// (a client that stops reading acks must not hold the session forever).
async fn send(socket: &mut WebSocket, within: Duration, message: ServerMessage) -> bool {
    matches!(
        tokio::time::timeout(within, socket.send(Message::Text(message.to_json().into()))).await,
        Ok(Ok(()))
    )
}

/// The database did not answer: back off and retry.
fn unavailable(message: impl Into<String>) -> ServerMessage {
    ServerMessage::error(IngestErrorCode::Unavailable, message).retry_after(2)
}

async fn session(
    mut socket: WebSocket,
    state: AppState,
    stream_id: i64,
    rate_hz: f64,
    format: FormatChoice,
) {
    let idle = state.config.ws_idle_timeout;
    let mut next_seq = match samples_next_seq(&state, stream_id).await {
        Ok(n) => n,
        Err(e) => {
            let _ = send(&mut socket, idle, unavailable(e)).await;
            return;
        }
    };
    // The raw values are stored; viewers see them calibrated like every read.
    let calibration = match crate::db::streams::freeze_calibration(&state.db, stream_id).await {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!(error = %e, "reading the stream's calibration");
            let _ = send(
                &mut socket,
                idle,
                unavailable("the database is unavailable; retry shortly"),
            )
            .await;
            return;
        }
    };
    let hello = ServerMessage::Hello {
        stream_id,
        next_seq,
        sample_rate_hz: rate_hz,
        max_batch_samples: MAX_BATCH_SAMPLES,
    };
    if !send(&mut socket, idle, hello).await {
        return;
    }
    loop {
        let message = match tokio::time::timeout(idle, socket.recv()).await {
            Ok(Some(Ok(message))) => message,
            Ok(_) => break,
            Err(_) => {
                tracing::info!(stream_id, "closing an idle ingest connection");
                let message = format!(
                    "nothing received for {:.1} s; reconnect to resume",
                    idle.as_secs_f64()
                );
                let timeout = ServerMessage::error(IngestErrorCode::IdleTimeout, message);
                let _ = send(&mut socket, idle, timeout.at(next_seq)).await;
                let close = Message::Close(Some(CloseFrame {
                    code: 1001,
                    reason: "idle timeout".into(),
                }));
                let _ = tokio::time::timeout(idle, socket.send(close)).await;
                break;
            }
        };
        let decoded = match message {
            Message::Binary(bytes) => decode_frame(Frame::Binary(&bytes), rate_hz, format),
            Message::Text(text) => decode_frame(Frame::Text(text.as_str()), rate_hz, format),
            Message::Close(_) => break,
            Message::Ping(_) | Message::Pong(_) => continue,
        };
        let batch = match decoded {
            Ok(batch) => batch,
            Err(message) => {
                let malformed = ServerMessage::error(IngestErrorCode::MalformedBatch, message);
                if !send(&mut socket, idle, malformed.at(next_seq)).await {
                    break;
                }
                continue;
            }
        };
        let reply = if batch.seq < next_seq {
            ServerMessage::Ack {
                seq: batch.seq,
                accepted: 0,
                duplicate: true,
                rejected: Vec::new(),
                next_seq,
            }
        } else if batch.seq > next_seq {
            ServerMessage::error(
                IngestErrorCode::SequenceGap,
                format!("expected batch {next_seq}, got {}", batch.seq),
            )
            .at(next_seq)
        } else {
            match samples::append_batch(
                &state.db,
                &state.ingest_writer,
                stream_id,
                batch.seq,
                &batch.block,
                batch.quantum_m_s2,
                state.live.origin(),
            )
            .await
            {
                Ok(stored) => {
                    next_seq = batch.seq + 1;
                    if stored {
                        Metrics::add(&state.metrics.samples_ingested, batch.block.len() as u64);
                        publish(&state, stream_id, &batch, calibration.as_ref());
                    }
                    ServerMessage::Ack {
                        seq: batch.seq,
                        accepted: if stored { batch.block.len() } else { 0 },
                        duplicate: !stored,
                        rejected: batch.rejected,
                        next_seq,
                    }
                }
                Err(SampleError::Codec(e)) => {
                    ServerMessage::error(IngestErrorCode::InvalidBatch, e.to_string()).at(next_seq)
                }
                Err(SampleError::Db(e)) if is_storage_full(&e) => {
                    tracing::error!(error = %e, stream_id, "ingest batch not committed: storage full");
                    ServerMessage::error(
                        IngestErrorCode::StorageFull,
                        "the database is full; the batch was not stored",
                    )
                    .at(next_seq)
                }
                Err(e @ (SampleError::Db(_) | SampleError::Spool(_))) => {
                    tracing::warn!(error = %e, stream_id, "ingest batch not committed");
                    unavailable("the batch was not committed; back off and resend").at(next_seq)
                }
            }
        };
        if !send(&mut socket, idle, reply).await {
            break;
        }
    }
}

/// Shows a committed batch to this process's viewers (other replicas read it back
/// from the database on its notice).
fn publish(
    state: &AppState,
    stream_id: i64,
    batch: &Batch,
    calibration: Option<&crate::domain::Calibration>,
) {
    match calibration {
        Some(c) if state.live.has_viewers(stream_id) => {
            let mut block = batch.block.clone();
            crate::calibration::apply(&mut block, c);
            state.live.publish(stream_id, batch.seq, &block);
        }
        _ => state.live.publish(stream_id, batch.seq, &batch.block),
    }
}

/// Whether the database refused a write for lack of space (SQLite `SQLITE_FULL`).
fn is_storage_full(e: &sqlx::Error) -> bool {
    matches!(e, sqlx::Error::Database(db) if db.message().contains("database or disk is full"))
}

async fn samples_next_seq(state: &AppState, stream_id: i64) -> Result<i64, String> {
    crate::db::samples::next_batch_seq(&state.db, stream_id)
        .await
        .map_err(|e| {
            tracing::warn!(error = %e, "reading the ingest resume point");
            "the database is unavailable; retry shortly".to_string()
        })
}

/// A decoded binary batch: its counts times its quantum, at `t0_s + i·dt_s`.
impl From<BatchFrame> for Batch {
    fn from(frame: BatchFrame) -> Self {
        let mut block = SampleBlock::with_capacity(frame.counts.len());
        let q = frame.quantum_m_s2;
        for (i, [x, y, z]) in frame.counts.iter().enumerate() {
            block.push(
                frame.t0_s + i as f64 * frame.dt_s,
                [f64::from(*x) * q, f64::from(*y) * q, f64::from(*z) * q],
            );
        }
        Batch {
            seq: i64::try_from(frame.seq).unwrap_or(i64::MAX),
            block,
            quantum_m_s2: q,
            rejected: Vec::new(),
        }
    }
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
        .map(|r| RejectedLine {
            line: r.line,
            reason: r.reason,
        })
        .collect();
    if capture.samples.x_m_s2.len() > MAX_BATCH_SAMPLES {
        return Err(format!(
            "at most {MAX_BATCH_SAMPLES} samples per batch, got {}",
            capture.samples.x_m_s2.len()
        ));
    }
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
