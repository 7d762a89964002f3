//! `GET /api/v1/streams/{id}/live`: a read-only WebSocket of a stream's batches as
//! they are committed (decimated), for the browser's live view.

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::response::Response;
use tokio::sync::broadcast::error::RecvError;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::streams::authorized_stream;
use crate::auth::Principal;
use crate::auth::access::Need;
use crate::error::{ApiResult, Problem};
use crate::state::AppState;

/// Routes of this module.
pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(live))
}

/// Watches a stream live: `{"type": "samples", "seq", "samples", "t_s", "x_m_s2", "y_m_s2", "z_m_s2"}`
/// per committed batch (at most 240 min/max points each); `{"type": "lagged", "skipped"}` when
/// this viewer fell behind and frames were skipped (ingest never waits for viewers).
#[utoipa::path(get, path = "/api/v1/streams/{id}/live", tag = "streams",
    params(("id" = i64, Path, description = "Stream id")),
    responses((status = 101, description = "Switching to the live WebSocket"),
        (status = 401, body = Problem), (status = 404, body = Problem)))]
async fn live(
    State(state): State<AppState>,
    principal: Principal,
    Path(id): Path<i64>,
    ws: WebSocketUpgrade,
) -> ApiResult<Response> {
    let stream = authorized_stream(&state, &principal, id, Need::Read).await?;
    let receiver = state.live.subscribe(stream.id);
    Ok(ws.on_upgrade(move |socket| watch(socket, receiver)))
}

async fn watch(
    mut socket: WebSocket,
    mut receiver: tokio::sync::broadcast::Receiver<crate::live::LiveFrame>,
) {
    let hello = serde_json::json!({"type": "hello"}).to_string();
    if socket.send(Message::Text(hello.into())).await.is_err() {
        return;
    }
    loop {
        let text = match receiver.recv().await {
            Ok(frame) => frame.to_string(),
            Err(RecvError::Lagged(skipped)) => {
                serde_json::json!({"type": "lagged", "skipped": skipped}).to_string()
            }
            Err(RecvError::Closed) => break,
        };
        if socket.send(Message::Text(text.into())).await.is_err() {
            break;
        }
    }
}
