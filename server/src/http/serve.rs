//! The accept loop: serves the app on every TCP connection with hyper's HTTP/1.1 and
//! HTTP/2 (WebSocket upgrades included), until a shutdown signal, then lets in-flight
//! requests finish.
//!
//! It exists instead of `axum::serve` for one setting that axum does not expose: a
//! deadline on reading a request's head. Without it a client that opens connections
//! and sends a header byte every few seconds (slowloris) holds each one forever; with
//! it the connection is closed once `header_read_timeout` has passed without a whole
//! request head. The same deadline closes a keep-alive connection that stays idle
//! between requests. Bodies have their own idle deadline (`Config::body_timeout`),
//! WebSocket streams theirs (`Config::ws_idle_timeout`).

use std::future::Future;
use std::pin::pin;
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::extract::ConnectInfo;
use hyper::body::Incoming;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto;
use hyper_util::server::graceful::GracefulShutdown;
use tokio::net::TcpListener;
use tower::ServiceExt;

/// Serves `app` on `listener` until `shutdown` completes, then waits for the open
/// connections to finish their requests (upgraded WebSockets are not waited for).
pub async fn serve(
    listener: TcpListener,
    app: Router,
    header_read_timeout: Duration,
    shutdown: impl Future<Output = ()>,
) {
    let mut builder = auto::Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(header_read_timeout);
    // WebSockets over HTTP/2 (RFC 8441), as axum::serve enables them.
    builder
        .http2()
        .timer(TokioTimer::new())
        .enable_connect_protocol();

    let graceful = GracefulShutdown::new();
    let mut shutdown = pin!(shutdown);
    loop {
        let (stream, remote) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(pair) => pair,
                Err(error) => {
                    accept_failed(&error).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        if let Err(error) = stream.set_nodelay(true) {
            tracing::debug!(%remote, %error, "could not set TCP_NODELAY");
        }
        let app = app.clone();
        let service = hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
            let mut request = request.map(Body::new);
            request.extensions_mut().insert(ConnectInfo(remote));
            app.clone().oneshot(request)
        });
        let connection = builder
            .serve_connection_with_upgrades(TokioIo::new(stream), service)
            .into_owned();
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            if let Err(error) = connection.await {
                // Closed by the client, reset, or timed out reading a request head.
                tracing::debug!(%remote, %error, "connection ended with an error");
            }
        });
    }
    drop(listener);
    let open = graceful.count();
    if open > 0 {
        tracing::info!(open, "waiting for open connections to finish");
    }
    graceful.shutdown().await;
}

/// What to do when `accept` fails: a connection that failed before it was accepted is
/// the client's problem; running out of file descriptors is ours, so wait a little for
/// some to close rather than spin.
async fn accept_failed(error: &std::io::Error) {
    use std::io::ErrorKind;
    match error.kind() {
        ErrorKind::ConnectionAborted
        | ErrorKind::ConnectionReset
        | ErrorKind::ConnectionRefused => {}
        _ => {
            tracing::error!(%error, "accepting a connection failed; retrying in 1 s");
            tokio::time::sleep(Duration::from_secs(1)).await;
        }
    }
}
