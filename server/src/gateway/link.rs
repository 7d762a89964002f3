//! One stream's WebSocket link: sends spooled batches, drops them from the
//! spool when acknowledged, reconnects with capped, jittered exponential
//! back-off and resumes from the server's `next_seq`.

use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use rand::Rng;
use tokio::sync::{Notify, watch};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

use super::api::Api;
use super::spool::Spool;
use super::status::{LinkState, PortStatus};
use crate::ingest::protocol::{IngestErrorCode, ServerMessage};

/// Unacknowledged batches in flight at most (memory stays bounded; the rest waits on disk).
pub const WINDOW: u64 = 16;
/// First reconnect delay.
const BACKOFF_START: Duration = Duration::from_millis(250);
/// Longest reconnect delay.
const BACKOFF_MAX: Duration = Duration::from_secs(15);
/// Longest wait for the hello or an ack before the connection is given up.
const REPLY_TIMEOUT: Duration = Duration::from_secs(30);

/// What a link needs.
pub struct LinkTask {
    /// The server.
    pub api: Api,
    /// The stream written.
    pub stream_id: i64,
    /// The stream's spool.
    pub spool: Arc<Mutex<Spool>>,
    /// Woken when a batch is spooled.
    pub notify: Arc<Notify>,
    /// Counters.
    pub status: Arc<PortStatus>,
    /// Fires at shutdown.
    pub stop: watch::Receiver<bool>,
}

/// Why a connection ended.
enum End {
    Stopped,
    Retry { after: Duration, why: String },
}

/// Capped exponential back-off with full jitter.
#[derive(Debug)]
pub struct Backoff {
    next: Duration,
}

impl Backoff {
    /// Starting at the first delay.
    pub fn new() -> Self {
        Self {
            next: BACKOFF_START,
        }
    }

    /// After a good connection.
    pub fn reset(&mut self) {
        self.next = BACKOFF_START;
    }

    /// The next delay: uniform in [½·d, d], d doubling up to the cap.
    pub fn delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(BACKOFF_MAX);
        let jitter = rand::rng().random_range(0.5..=1.0);
        d.mul_f64(jitter)
    }
}

impl Default for Backoff {
    fn default() -> Self {
        Self::new()
    }
}

impl LinkTask {
    /// Runs until stopped.
    pub async fn run(mut self) {
        let mut backoff = Backoff::new();
        let mut first = true;
        loop {
            if *self.stop.borrow() {
                break;
            }
            self.status.set_link(
                if first {
                    LinkState::Connecting
                } else {
                    LinkState::Reconnecting
                },
                "",
            );
            first = false;
            let (after, why) = match self.connection(&mut backoff).await {
                End::Stopped => break,
                End::Retry { after, why } => (after, why),
            };
            self.status.set_link(LinkState::Reconnecting, &why);
            let after = after.max(backoff.delay());
            tokio::select! {
                _ = tokio::time::sleep(after) => {}
                _ = self.stop.changed() => break,
            }
        }
        self.status.set_link(LinkState::Stopped, "");
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Spool> {
        self.spool.lock().unwrap_or_else(|e| e.into_inner())
    }

    async fn connection(&mut self, backoff: &mut Backoff) -> End {
        let retry = |why: String| End::Retry {
            after: Duration::ZERO,
            why,
        };
        let mut request = match self.api.ingest_url(self.stream_id).into_client_request() {
            Ok(r) => r,
            Err(e) => return retry(format!("bad server URL: {e}")),
        };
        match format!("Bearer {}", self.api.token()).parse() {
            Ok(value) => {
                request.headers_mut().insert("authorization", value);
            }
            Err(_) => return retry("the token is not a valid header value".into()),
        }
        let connect =
            tokio::time::timeout(REPLY_TIMEOUT, tokio_tungstenite::connect_async(request));
        let mut socket = tokio::select! {
            r = connect => match r {
                Ok(Ok((socket, _))) => socket,
                Ok(Err(e)) => return retry(e.to_string()),
                Err(_) => return retry("connecting timed out".into()),
            },
            _ = self.stop.changed() => return End::Stopped,
        };
        // The server's hello says where to resume.
        let mut acked_next: u64;
        loop {
            let message = tokio::select! {
                m = tokio::time::timeout(REPLY_TIMEOUT, socket.next()) => m,
                _ = self.stop.changed() => return End::Stopped,
            };
            let reply = match message {
                Ok(Some(Ok(Message::Text(text)))) => {
                    serde_json::from_str::<ServerMessage>(text.as_str())
                }
                Ok(Some(Ok(Message::Ping(_) | Message::Pong(_)))) => continue,
                Ok(Some(Ok(other))) => return retry(format!("unexpected message {other:?}")),
                Ok(Some(Err(e))) => return retry(e.to_string()),
                Ok(None) => return retry("the server closed the connection".into()),
                Err(_) => return retry("no hello from the server".into()),
            };
            match reply {
                Ok(ServerMessage::Hello { next_seq, .. }) => {
                    acked_next = u64::try_from(next_seq).unwrap_or(0);
                    break;
                }
                Ok(r) => return self.error_end(&r),
                Err(e) => return retry(format!("unreadable hello: {e}")),
            }
        }
        let mut send_next = match self.resume_at(acked_next) {
            Ok(seq) => seq,
            Err(why) => return retry(why),
        };
        self.status.set_link(LinkState::Connected, "");
        backoff.reset();
        let mut tick = tokio::time::interval(Duration::from_millis(500));
        let mut last_reply = Instant::now();
        loop {
            // Fill the window from the spool.
            while send_next < acked_next + WINDOW {
                let bytes = match self.lock().read(send_next) {
                    Ok(Some(bytes)) => bytes,
                    Ok(None) => break,
                    Err(e) => return retry(format!("reading the spool: {e}")),
                };
                if let Err(e) = socket.send(Message::Binary(bytes.into())).await {
                    return retry(e.to_string());
                }
                self.status.sent.fetch_add(1, Ordering::Relaxed);
                send_next += 1;
            }
            if send_next == acked_next {
                last_reply = Instant::now();
            }
            let message = tokio::select! {
                m = socket.next() => m,
                _ = self.notify.notified() => continue,
                _ = tick.tick() => {
                    if last_reply.elapsed() > REPLY_TIMEOUT {
                        return retry("no ack from the server".into());
                    }
                    continue;
                }
                _ = self.stop.changed() => {
                    let _ = socket.close(None).await;
                    return End::Stopped;
                }
            };
            last_reply = Instant::now();
            let text = match message {
                Some(Ok(Message::Text(text))) => text,
                Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
                Some(Ok(Message::Close(_))) | None => {
                    return retry("the server closed the connection".into());
                }
                Some(Ok(other)) => return retry(format!("unexpected message {other:?}")),
                Some(Err(e)) => return retry(e.to_string()),
            };
            let reply = match serde_json::from_str::<ServerMessage>(text.as_str()) {
                Ok(r) => r,
                Err(e) => return retry(format!("unreadable reply: {e}")),
            };
            match reply {
                ServerMessage::Ack {
                    duplicate,
                    next_seq,
                    ..
                } => {
                    if !duplicate {
                        self.status.acked.fetch_add(1, Ordering::Relaxed);
                    }
                    acked_next = acked_next.max(u64::try_from(next_seq).unwrap_or(0));
                    if let Err(e) = self.acknowledge(acked_next) {
                        self.status.log(&format!("updating the spool: {e}"));
                    }
                }
                ServerMessage::Error {
                    code: IngestErrorCode::SequenceGap,
                    next_seq: Some(next),
                    ..
                } => {
                    // Something in flight was lost: resend from where the server is.
                    let next = u64::try_from(next).unwrap_or(0);
                    acked_next = next;
                    send_next = match self.resume_at(next) {
                        Ok(seq) => seq,
                        Err(why) => return retry(why),
                    };
                }
                other => return self.error_end(&other),
            }
        }
    }

    /// Drops committed batches and returns the first seq to send.
    fn resume_at(&self, next_seq: u64) -> Result<u64, String> {
        let mut spool = self.lock();
        if let Err(e) = spool.acknowledge_below(next_seq) {
            self.status.log(&format!("updating the spool: {e}"));
        }
        self.status
            .spooled
            .store(spool.pending() as u64, Ordering::Relaxed);
        match spool.first_pending() {
            Some(first) if first > next_seq => Err(format!(
                "the server expects batch {next_seq} but the spool starts at batch {first}: \
                 batches {next_seq}..{first} were acknowledged before and are missing on the server"
            )),
            _ => Ok(next_seq),
        }
    }

    fn acknowledge(&self, next_seq: u64) -> std::io::Result<()> {
        let mut spool = self.lock();
        let result = spool.acknowledge_below(next_seq).map(|_| ());
        self.status
            .spooled
            .store(spool.pending() as u64, Ordering::Relaxed);
        result
    }

    fn error_end(&self, reply: &ServerMessage) -> End {
        let (code, message, retry_after_s) = match reply {
            ServerMessage::Error {
                code,
                message,
                retry_after_s,
                ..
            } => (code.as_str(), message.as_str(), *retry_after_s),
            ServerMessage::Hello { .. } => ("hello", "a second hello", None),
            ServerMessage::Ack { .. } => ("ack", "an ack out of order", None),
        };
        let after =
            retry_after_s.map_or(Duration::ZERO, |s| Duration::from_secs(s.min(600).into()));
        if code != IngestErrorCode::Unavailable.as_str() {
            // The server refuses a batch this gateway made: a bug, not weather.
            self.status
                .log(&format!("the server refused a batch ({code}): {message}"));
        }
        End::Retry {
            after,
            why: format!("{code}: {message}"),
        }
    }
}
