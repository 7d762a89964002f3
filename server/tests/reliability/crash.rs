//! SIGKILL during heavy WebSocket and upload ingest, restart on the same database:
//! every acknowledged batch is stored exactly once (values and order), an upload is
//! wholly stored or absent, the resume point agrees with the acks, the database is
//! consistent; then the clients resume from `next_seq` and finish, exactly once.

use std::time::{Duration, Instant};

use futures_util::SinkExt;
use reqwest::{Client, StatusCode};
use serde_json::Value;
use tokio_tungstenite::tungstenite::Message;

use crate::support::*;

/// Concurrent WebSocket writers.
const WS_CLIENTS: u64 = 6;
/// Batches each writer keeps in flight (unacknowledged) at most.
const WINDOW: u64 = 4;
/// Concurrent uploads (each to its own stream: a stream holds one capture).
const UPLOADS: usize = 8;
/// Samples per upload.
const UPLOAD_SAMPLES: usize = 20_000;

/// What one writer saw before the connection ended.
#[derive(Debug, Clone, Copy)]
struct WsRun {
    /// `next_seq` of the hello.
    hello_next: u64,
    /// One past the highest acknowledged batch (acks arrive in order).
    acked: u64,
    /// One past the highest batch sent.
    sent: u64,
}

/// Writes batches `hello.next_seq..until` with a window of unacknowledged batches, until
/// done or the connection drops (the server was killed).
async fn ws_writer(api: Api, token: String, stream: i64, key: u64, until: u64) -> Option<WsRun> {
    let (mut socket, hello) = connect_ws(&api, &token, stream).await.ok()?;
    let hello_next = hello["next_seq"].as_u64()?;
    let mut run = WsRun {
        hello_next,
        acked: hello_next,
        sent: hello_next,
    };
    while run.acked < until {
        while run.sent < until && run.sent - run.acked < WINDOW {
            if !send_batch(&mut socket, key, run.sent).await {
                return Some(run);
            }
            run.sent += 1;
        }
        let Some(reply) = next_json(&mut socket).await else {
            return Some(run);
        };
        match reply["type"].as_str() {
            Some("ack") => {
                let seq = reply["seq"].as_u64().expect("ack seq");
                assert_eq!(seq, run.acked, "acks come in order: {reply}");
                assert_eq!(
                    reply["duplicate"], false,
                    "a first send is no duplicate: {reply}"
                );
                assert_eq!(reply["accepted"], BATCH as u64, "{reply}");
                run.acked += 1;
            }
            _ => panic!("stream {stream}: unexpected reply {reply}"),
        }
    }
    let _ = socket.send(Message::Close(None)).await;
    Some(run)
}

fn upload_body(u: usize) -> String {
    let counts = batch_counts(10_000 + u as u64, 0, UPLOAD_SAMPLES);
    let mut body = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    for (i, c) in counts.iter().enumerate() {
        body.push_str(&format!(
            "{:.3},{:.5},{:.5},{:.5}\n",
            i as f64 * DT,
            f64::from(c[0]) * QUANTUM,
            f64::from(c[1]) * QUANTUM,
            f64::from(c[2]) * QUANTUM
        ));
    }
    body
}

/// Uploads capture `u` to `stream`; true when the server answered 2xx (stored).
async fn upload(api: Api, token: String, stream: i64, u: usize) -> bool {
    let r = Client::new()
        .post(api.url(&format!("/api/v1/streams/{stream}/samples?format=csv")))
        .bearer_auth(&token)
        .header("content-type", "text/csv")
        .body(upload_body(u))
        .send()
        .await;
    match r {
        Ok(r) if r.status().is_success() => {
            let v: Value = r.json().await.unwrap_or(Value::Null);
            v["stored"] == true && v["accepted"] == UPLOAD_SAMPLES as u64
        }
        _ => false,
    }
}

/// Upload `u` is wholly stored (true) or absent (false); anything else fails.
async fn upload_state(api: &Api, token: &str, stream: i64, u: usize) -> bool {
    let stored = samples(api, token, stream).await;
    let n = stored[0].len();
    if n == 0 {
        return false;
    }
    assert_eq!(
        n, UPLOAD_SAMPLES,
        "upload {u} (stream {stream}) is half-stored: {n} of {UPLOAD_SAMPLES} samples"
    );
    let counts = batch_counts(10_000 + u as u64, 0, UPLOAD_SAMPLES);
    for (i, c) in counts.iter().enumerate() {
        assert!(
            (stored[0][i] - i as f64 * DT).abs() < 1e-6,
            "upload {u} t[{i}]"
        );
        for axis in 0..3 {
            let expected = f64::from(c[axis]) * QUANTUM;
            assert!(
                (stored[axis + 1][i] - expected).abs() < 1e-3,
                "upload {u} sample {i} axis {axis}: {} vs {expected}",
                stored[axis + 1][i]
            );
        }
    }
    true
}

/// Per ingest stream: (stream, batches, max batch seq, batch samples, chunk samples, chunks, max chunk seq).
type Consistency = Vec<(i64, i64, i64, i64, i64, i64, i64)>;

const CONSISTENCY: &str = "select b.stream_id, b.n, b.max_seq, b.total, \
     cast(coalesce(c.total, 0) as bigint), coalesce(c.n, 0), coalesce(c.max_seq, -1) \
     from (select stream_id, count(*) as n, max(seq) as max_seq, cast(sum(sample_count) as bigint) as total \
           from ingest_batches group by stream_id) b \
     left join (select stream_id, count(*) as n, max(seq) as max_seq, cast(sum(sample_count) as bigint) as total \
           from sample_chunks group by stream_id) c on c.stream_id = b.stream_id order by b.stream_id";

const DUPLICATES: &str = "select cast(count(*) as bigint) from (select stream_id, seq from sample_chunks \
     group by stream_id, seq having count(*) > 1) d";

/// Consistency of the stored rows, and (SQLite) the file's integrity, straight from the database.
async fn check_database(target: &Target) {
    let url = target.url();
    let (rows, duplicates): (Consistency, i64) = match target {
        Target::Sqlite { .. } => {
            let pool = sqlx::SqlitePool::connect(&url).await.expect("open sqlite");
            let integrity: Vec<String> = sqlx::query_scalar("pragma integrity_check")
                .fetch_all(&pool)
                .await
                .expect("integrity_check");
            assert_eq!(integrity, vec!["ok".to_string()], "PRAGMA integrity_check");
            let fk: Vec<(String,)> = sqlx::query_as("pragma foreign_key_check")
                .fetch_all(&pool)
                .await
                .expect("foreign_key_check");
            assert!(fk.is_empty(), "PRAGMA foreign_key_check: {fk:?}");
            let rows = sqlx::query_as(CONSISTENCY)
                .fetch_all(&pool)
                .await
                .expect("consistency");
            let d = sqlx::query_scalar(DUPLICATES)
                .fetch_one(&pool)
                .await
                .expect("duplicates");
            pool.close().await;
            (rows, d)
        }
        Target::Postgres { .. } => {
            let pool = sqlx::PgPool::connect(&url).await.expect("connect postgres");
            let rows = sqlx::query_as(CONSISTENCY)
                .fetch_all(&pool)
                .await
                .expect("consistency");
            let d = sqlx::query_scalar(DUPLICATES)
                .fetch_one(&pool)
                .await
                .expect("duplicates");
            pool.close().await;
            (rows, d)
        }
    };
    assert_eq!(duplicates, 0, "duplicate chunk rows");
    for (stream, batches, max_batch, batch_samples, chunk_samples, chunks, max_chunk) in rows {
        assert_eq!(
            batches,
            max_batch + 1,
            "stream {stream}: batch rows have a gap"
        );
        assert_eq!(
            batch_samples, chunk_samples,
            "stream {stream}: batch rows count {batch_samples} samples, chunk rows {chunk_samples}"
        );
        assert_eq!(
            chunks,
            max_chunk + 1,
            "stream {stream}: chunk rows have a gap"
        );
    }
}

async fn crash_during_ingest(target: Target) {
    let rounds: usize = std::env::var("VIBROLAB_CRASH_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let label = target.label();
    let mut server = Server::start(&target.url(), &target.log_dir(), &[]).await;
    let api = server.api();
    let token = admin_token(&api).await;
    let mut ws_streams = Vec::new();
    for _ in 0..WS_CLIENTS {
        ws_streams.push(new_stream(&api, &token).await);
    }
    let mut up_streams = Vec::new();
    for _ in 0..UPLOADS * rounds {
        up_streams.push(new_stream(&api, &token).await);
    }
    let mut acked_total = vec![0u64; WS_CLIENTS as usize];
    let mut upload_acked = vec![false; up_streams.len()];
    for round in 0..rounds {
        let api = server.api();
        let writers: Vec<_> = (0..WS_CLIENTS)
            .map(|k| {
                tokio::spawn(ws_writer(
                    api.clone(),
                    token.clone(),
                    ws_streams[k as usize],
                    k,
                    u64::MAX,
                ))
            })
            .collect();
        let uploads: Vec<_> = (round * UPLOADS..(round + 1) * UPLOADS)
            .map(|u| tokio::spawn(upload(api.clone(), token.clone(), up_streams[u], u)))
            .collect();
        // Let ingest get going (some acks), then kill mid-flight.
        let started = Instant::now();
        loop {
            let (_, s) =
                get_json(&api, &token, &format!("/api/v1/streams/{}", ws_streams[0])).await;
            if s["sample_count"].as_u64().unwrap_or(0) >= (BATCH * 8) as u64
                || started.elapsed() > Duration::from_secs(20)
            {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        tokio::time::sleep(Duration::from_millis(300 + 150 * round as u64)).await;
        let ran = started.elapsed();
        server.kill();
        let killed_at = Instant::now();
        let mut runs = Vec::new();
        for w in writers {
            let run = tokio::time::timeout(Duration::from_secs(20), w)
                .await
                .expect("a writer ends once the server is gone")
                .expect("writer task");
            runs.push(run.expect("every writer connected before the kill"));
        }
        let mut upload_ok = Vec::new();
        for u in uploads {
            upload_ok.push(
                tokio::time::timeout(Duration::from_secs(20), u)
                    .await
                    .expect("an upload ends once the server is gone")
                    .expect("upload task"),
            );
        }
        eprintln!(
            "[{label}] round {round}: killed after {:.2} s; clients ended {:.2} s later; acked batches {:?}; \
             unacked in flight {:?}; uploads 2xx {}/{}",
            ran.as_secs_f64(),
            killed_at.elapsed().as_secs_f64(),
            runs.iter().map(|r| r.acked).collect::<Vec<_>>(),
            runs.iter().map(|r| r.sent - r.acked).collect::<Vec<_>>(),
            upload_ok.iter().filter(|ok| **ok).count(),
            upload_ok.len()
        );
        // The file as the crash left it (SQLite recovers its WAL on open).
        check_database(&target).await;

        server = Server::start(&target.url(), &target.log_dir(), &[]).await;
        let api = server.api();
        for (k, run) in runs.iter().enumerate() {
            let stream = ws_streams[k];
            let (socket, hello) = connect_ws(&api, &token, stream)
                .await
                .expect("reconnect after restart");
            drop(socket);
            let next = hello["next_seq"].as_u64().expect("next_seq");
            assert!(
                run.acked <= next && next <= run.sent,
                "[{label}] stream {stream}: resume at {next}, but batches < {} were acked and < {} sent",
                run.acked,
                run.sent
            );
            let stored = samples(&api, &token, stream).await;
            assert_exactly_batches(
                &stored,
                k as u64,
                next,
                &format!("[{label}] stream {stream} after the crash"),
            );
            acked_total[k] = next;
        }
        for (i, ok) in upload_ok.iter().enumerate() {
            let u = round * UPLOADS + i;
            let present = upload_state(&api, &token, up_streams[u], u).await;
            assert!(
                present || !ok,
                "[{label}] upload {u} was answered 2xx but is not stored"
            );
            upload_acked[u] = present;
        }
        check_database(&target).await;
    }

    // Resume: every writer continues from next_seq to a common end; missing uploads are redone.
    let api = server.api();
    let until = acked_total.iter().max().copied().unwrap_or(0) + 10;
    let writers: Vec<_> = (0..WS_CLIENTS)
        .map(|k| {
            tokio::spawn(ws_writer(
                api.clone(),
                token.clone(),
                ws_streams[k as usize],
                k,
                until,
            ))
        })
        .collect();
    for (k, w) in writers.into_iter().enumerate() {
        let run = tokio::time::timeout(Duration::from_secs(120), w)
            .await
            .expect("resumed writer finishes")
            .expect("writer task")
            .expect("writer connects");
        assert_eq!(
            run.hello_next, acked_total[k],
            "hello next_seq after restart"
        );
        assert_eq!(run.acked, until);
    }
    for (u, present) in upload_acked.iter().enumerate() {
        if !present {
            assert!(
                upload(api.clone(), token.clone(), up_streams[u], u).await,
                "[{label}] re-upload {u}"
            );
        }
    }
    for (k, stream) in ws_streams.iter().enumerate() {
        let stored = samples(&api, &token, *stream).await;
        assert_exactly_batches(
            &stored,
            k as u64,
            until,
            &format!("[{label}] stream {stream} at the end"),
        );
        // A resend of an old batch is a duplicate, stored no second time.
        let (mut socket, hello) = connect_ws(&api, &token, *stream).await.expect("connect");
        assert_eq!(hello["next_seq"].as_u64(), Some(until));
        assert!(send_batch(&mut socket, k as u64, 0).await);
        let reply = next_json(&mut socket).await.expect("reply");
        assert_eq!(reply["duplicate"], true, "{reply}");
    }
    for (u, stream) in up_streams.iter().enumerate() {
        assert!(
            upload_state(&api, &token, *stream, u).await,
            "upload {u} at the end"
        );
    }
    let (status, _) = get_json(&api, &token, "/healthz").await;
    assert_eq!(status, StatusCode::OK);
    drop(server);
    check_database(&target).await;
    eprintln!(
        "[{label}] after {rounds} crash(es): {WS_CLIENTS} streams × {until} batches × {BATCH} samples and {} uploads × {UPLOAD_SAMPLES} samples stored exactly once",
        up_streams.len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn sigkill_during_ingest_sqlite() {
    let _serial = serial().await;
    crash_during_ingest(Target::sqlite()).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn sigkill_during_ingest_postgres() {
    let _serial = serial().await;
    let Some(target) = Target::postgres().await else {
        return;
    };
    crash_during_ingest(target).await;
}
