//! Two server processes on one PostgreSQL database behave as one service: a
//! live viewer on either replica sees every batch ingested through the other,
//! once and in order, through LISTEN/NOTIFY (no other broker), also after the
//! listeners' connections are cut.

use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::Value;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

use crate::helpers::{Backend, TestApp, floats};

const LSB: f64 = 0.0039 * 9.80665;
const N: usize = 200;

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn socket(app: &TestApp, token: &str, path: &str) -> (Socket, Value) {
    let url = format!("{}{path}", app.base.replace("http://", "ws://"));
    let mut request = url.into_client_request().unwrap();
    request
        .headers_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    let (mut socket, _) = tokio_tungstenite::connect_async(request)
        .await
        .expect("websocket");
    let hello = next_json(&mut socket).await;
    assert_eq!(hello["type"], "hello", "{hello}");
    (socket, hello)
}

async fn next_json(socket: &mut Socket) -> Value {
    let deadline = Duration::from_secs(20);
    loop {
        let message = tokio::time::timeout(deadline, socket.next())
            .await
            .expect("a frame within 20 s")
            .expect("a message")
            .expect("ok");
        match message {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("unexpected {other:?}"),
        }
    }
}

/// The counts of batch `seq`: distinct per batch and sample, so a frame shows which batch it is.
fn counts(seq: u64) -> Vec<[i32; 3]> {
    (0..N as i32)
        .map(|i| [seq as i32 * 1000 + i, -(i % 17), 256 + seq as i32])
        .collect()
}

fn t0(seq: u64) -> f64 {
    seq as f64 * N as f64 * 1e-3
}

fn binary_batch(seq: u64) -> Vec<u8> {
    let mut out = b"VLB1".to_vec();
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&t0(seq).to_le_bytes());
    out.extend_from_slice(&1e-3f64.to_le_bytes());
    out.extend_from_slice(&LSB.to_le_bytes());
    out.extend_from_slice(&(N as u32).to_le_bytes());
    for c in counts(seq) {
        for v in c {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

async fn ingest(ws: &mut Socket, seq: u64) {
    ws.send(Message::Binary(binary_batch(seq).into()))
        .await
        .unwrap();
    let ack = next_json(ws).await;
    assert_eq!(ack["type"], "ack", "{ack}");
    assert_eq!(ack["seq"], seq);
    assert_eq!(ack["accepted"], N);
}

/// Asserts `frame` is batch `seq`, every sample (batches of 200 are shown undecimated).
fn assert_is_batch(frame: &Value, seq: u64, replica: &str) {
    assert_eq!(frame["type"], "samples", "{replica}: {frame}");
    assert_eq!(
        frame["seq"], seq,
        "{replica}: batches arrive once, in order"
    );
    assert_eq!(frame["samples"], N);
    let (t, x, y, z) = (
        floats(&frame["t_s"]),
        floats(&frame["x_m_s2"]),
        floats(&frame["y_m_s2"]),
        floats(&frame["z_m_s2"]),
    );
    assert_eq!(t.len(), N, "{replica}: all samples of a small batch");
    for (i, c) in counts(seq).iter().enumerate() {
        assert!((t[i] - (t0(seq) + i as f64 * 1e-3)).abs() < 1e-9);
        for (got, count) in [(x[i], c[0]), (y[i], c[1]), (z[i], c[2])] {
            assert!(
                (got - f64::from(count) * LSB).abs() < 1e-9,
                "{replica}: batch {seq} sample {i}: {got} vs {count} counts"
            );
        }
    }
}

/// Backend pids of the live listeners on the database (their last statement is LISTEN).
async fn listener_pids(app: &TestApp) -> Vec<i32> {
    let server::db::Db::Postgres(pool) = &app.db else {
        panic!("a PostgreSQL app")
    };
    sqlx::query_scalar::<_, i32>(
        "select pid from pg_stat_activity where datname = current_database() and query like 'LISTEN%' order by pid",
    )
    .fetch_all(pool)
    .await
    .expect("pg_stat_activity")
}

/// Waits (bounded) until both replicas listen, on connections other than `old`:
/// notices sent before a listener is up are not delivered to it.
async fn wait_for_listeners(app: &TestApp, old: &[i32]) -> Vec<i32> {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let pids = listener_pids(app).await;
        if pids.len() == 2 && pids.iter().all(|p| !old.contains(p)) {
            return pids;
        }
        assert!(
            Instant::now() < deadline,
            "two live listeners within 20 s, have {pids:?} (old {old:?})"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_on_either_replica_sees_batches_ingested_through_the_other() {
    let Some(a) = TestApp::spawn(Backend::Postgres).await else {
        return;
    };
    let b = a.spawn_replica().await;
    let admin = a.admin_token().await;
    let stream = a.new_stream(&admin, "elbow", 1000.0).await;
    let listeners = wait_for_listeners(&a, &[]).await;

    let live = format!("/api/v1/streams/{stream}/live");
    let (mut on_a, _) = socket(&a, &admin, &live).await;
    let (mut on_b, _) = socket(&b, &admin, &live).await;
    let ingest_path = format!("/api/v1/streams/{stream}/ingest");
    let (mut through_a, _) = socket(&a, &admin, &ingest_path).await;
    for seq in 0..4 {
        ingest(&mut through_a, seq).await;
    }
    for seq in 0..4 {
        assert_is_batch(&next_json(&mut on_b).await, seq, "viewer on B");
    }
    // Batch 4 goes through B: A's viewer can see it only through A's listener, which
    // handles notices in commit order, so any echo of batches 0–3 would come first.
    let (mut through_b, hello) = socket(&b, &admin, &ingest_path).await;
    assert_eq!(hello["next_seq"], 4, "the replicas share the resume point");
    ingest(&mut through_b, 4).await;
    for seq in 0..5 {
        assert_is_batch(&next_json(&mut on_a).await, seq, "viewer on A");
    }
    assert_is_batch(&next_json(&mut on_b).await, 4, "viewer on B");

    // Cut both listeners' connections: they reconnect and fan-out resumes.
    let server::db::Db::Postgres(pool) = &a.db else {
        unreachable!()
    };
    for pid in &listeners {
        sqlx::query("select pg_terminate_backend($1)")
            .bind(pid)
            .execute(pool)
            .await
            .unwrap();
    }
    wait_for_listeners(&a, &listeners).await;
    drop((through_a, through_b));
    let (mut through_a, hello) = socket(&a, &admin, &ingest_path).await;
    assert_eq!(hello["next_seq"], 5);
    ingest(&mut through_a, 5).await;
    assert_is_batch(
        &next_json(&mut on_b).await,
        5,
        "viewer on B after reconnect",
    );
    assert_is_batch(
        &next_json(&mut on_a).await,
        5,
        "viewer on A after reconnect",
    );
    drop(through_a);
    let (mut through_b, _) = socket(&b, &admin, &ingest_path).await;
    ingest(&mut through_b, 6).await;
    assert_is_batch(
        &next_json(&mut on_a).await,
        6,
        "viewer on A after reconnect",
    );
    assert_is_batch(
        &next_json(&mut on_b).await,
        6,
        "viewer on B after reconnect",
    );
    drop(b);
}
