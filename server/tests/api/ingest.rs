//! WebSocket ingest: acks after commit, duplicates ignored, gaps refused, resume point on reconnect.

use futures_util::{SinkExt, StreamExt};
use reqwest::Method;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

use crate::helpers::TestApp;
use crate::on_both_backends;

const LSB: f64 = 0.0039 * 9.80665;

fn binary_batch(seq: u64, t0_s: f64, dt_s: f64, counts: &[[i32; 3]]) -> Vec<u8> {
    let mut out = b"VLB1".to_vec();
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&t0_s.to_le_bytes());
    out.extend_from_slice(&dt_s.to_le_bytes());
    out.extend_from_slice(&LSB.to_le_bytes());
    out.extend_from_slice(&(counts.len() as u32).to_le_bytes());
    for c in counts {
        for v in c {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(app: &TestApp, token: &str, stream: i64) -> (Socket, Value) {
    let url = format!(
        "{}/api/v1/streams/{stream}/ingest",
        app.base.replace("http://", "ws://")
    );
    let mut request = url.into_client_request().unwrap();
    request
        .headers_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    let (mut socket, _) = tokio_tungstenite::connect_async(request)
        .await
        .expect("websocket");
    let hello = next_json(&mut socket).await;
    (socket, hello)
}

async fn next_json(socket: &mut Socket) -> Value {
    loop {
        match socket.next().await.expect("a message").expect("ok") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("unexpected {other:?}"),
        }
    }
}

fn counts(batch: u64, n: usize) -> Vec<[i32; 3]> {
    (0..n)
        .map(|i| {
            [
                (batch * 1000 + i as u64) as i32 % 500 - 250,
                i as i32 % 7,
                256,
            ]
        })
        .collect()
}

async fn batches_are_stored_once_in_order_and_resumable(app: TestApp) {
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 1000.0).await;
    let (mut ws, hello) = connect(&app, &admin, stream).await;
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["next_seq"], 0);
    let n = 500;
    for seq in 0..6u64 {
        let frame = binary_batch(seq, seq as f64 * n as f64 * 1e-3, 1e-3, &counts(seq, n));
        ws.send(Message::Binary(frame.into())).await.unwrap();
        let ack = next_json(&mut ws).await;
        assert_eq!(ack["type"], "ack", "{ack}");
        assert_eq!(ack["seq"], seq);
        assert_eq!(ack["accepted"], n);
        assert_eq!(ack["next_seq"], seq + 1);
    }
    // A resent batch is acknowledged as a duplicate and not stored again.
    ws.send(Message::Binary(
        binary_batch(3, 1.5, 1e-3, &counts(3, n)).into(),
    ))
    .await
    .unwrap();
    let dup = next_json(&mut ws).await;
    assert_eq!(dup["duplicate"], true);
    assert_eq!(dup["accepted"], 0);
    // A gap is refused with the resume point.
    ws.send(Message::Binary(
        binary_batch(9, 4.5, 1e-3, &counts(9, n)).into(),
    ))
    .await
    .unwrap();
    let gap = next_json(&mut ws).await;
    assert_eq!(gap["code"], "sequence_gap");
    assert_eq!(gap["next_seq"], 6);
    // Garbage is an error frame, the connection stays usable.
    ws.send(Message::Binary(b"not a batch".to_vec().into()))
        .await
        .unwrap();
    assert_eq!(next_json(&mut ws).await["code"], "malformed_batch");
    ws.send(Message::Text("{\"seq\": \"x\"}".into()))
        .await
        .unwrap();
    assert_eq!(next_json(&mut ws).await["code"], "malformed_batch");
    drop(ws);

    // Reconnect: told where to resume; the client resends the unacknowledged batch 6.
    let (mut ws, hello) = connect(&app, &admin, stream).await;
    assert_eq!(hello["next_seq"], 6);
    ws.send(Message::Binary(
        binary_batch(6, 3.0, 1e-3, &counts(6, n)).into(),
    ))
    .await
    .unwrap();
    assert_eq!(next_json(&mut ws).await["accepted"], n);
    // A text batch of raw plotter lines.
    let lines: String = (0..10)
        .map(|i| format!("x:{}.00,y:0.50,z:9.81\r\n", i))
        .collect();
    ws.send(Message::Text(
        json!({"seq": 7, "t0_s": 3.5, "lines": lines})
            .to_string()
            .into(),
    ))
    .await
    .unwrap();
    let ack = next_json(&mut ws).await;
    assert_eq!(ack["accepted"], 10, "{ack}");

    // Everything acknowledged is stored exactly once, in order.
    let (_, st) = app
        .call(
            Some(&admin),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    assert_eq!(st["sample_count"], 7 * n + 10);
    let block = server::samples::read(&app.db, stream, None, None)
        .await
        .unwrap();
    assert!(
        block.t_s.windows(2).all(|w| w[1] > w[0]),
        "times strictly increase: no duplicate batch"
    );
    let expected: Vec<f64> = (0..7u64)
        .flat_map(|b| counts(b, n))
        .map(|c| f64::from(c[0]) * LSB)
        .collect();
    assert_eq!(
        &block.x_m_s2[..7 * n],
        &expected[..],
        "values are the counts sent, losslessly"
    );
    assert_eq!(block.x_m_s2[7 * n + 9], 9.0);
}
on_both_backends!(batches_are_stored_once_in_order_and_resumable);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ingest_needs_write_access() {
    let app = TestApp::spawn(crate::helpers::Backend::Sqlite)
        .await
        .unwrap();
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "knee", 400.0).await;
    let (_, student) = app.user_with_token(&admin, "ws-student", "student").await;
    let url = format!(
        "{}/api/v1/streams/{stream}/ingest",
        app.base.replace("http://", "ws://")
    );
    let mut request = url.into_client_request().unwrap();
    request.headers_mut().insert(
        "authorization",
        format!("Bearer {student}").parse().unwrap(),
    );
    let Err(err) = tokio_tungstenite::connect_async(request).await else {
        panic!("a non-member student must be refused");
    };
    assert!(
        err.to_string().contains("404"),
        "a non-member student gets 404: {err}"
    );
}

/// A viewer on /live receives each committed batch (decimated), in order.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_viewers_see_committed_batches() {
    let app = TestApp::spawn(crate::helpers::Backend::Sqlite)
        .await
        .unwrap();
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 1000.0).await;
    let url = format!(
        "{}/api/v1/streams/{stream}/live",
        app.base.replace("http://", "ws://")
    );
    let mut request = url.into_client_request().unwrap();
    request
        .headers_mut()
        .insert("authorization", format!("Bearer {admin}").parse().unwrap());
    let (mut viewer, _) = tokio_tungstenite::connect_async(request)
        .await
        .expect("live websocket");
    assert_eq!(next_json(&mut viewer).await["type"], "hello");
    let (mut ws, _) = connect(&app, &admin, stream).await;
    let n = 1000;
    for seq in 0..3u64 {
        ws.send(Message::Binary(
            binary_batch(seq, seq as f64, 1e-3, &counts(seq, n)).into(),
        ))
        .await
        .unwrap();
        assert_eq!(next_json(&mut ws).await["type"], "ack");
    }
    for seq in 0..3u64 {
        let frame = next_json(&mut viewer).await;
        assert_eq!(frame["type"], "samples", "{frame}");
        assert_eq!(frame["seq"], seq);
        assert_eq!(frame["samples"], n);
        let shown = frame["t_s"].as_array().unwrap().len();
        assert!(
            shown <= 240 && shown > 100,
            "decimated for display: {shown}"
        );
    }
}

/// A binary frame with any header fields, for hostile frames.
fn raw_frame(seq: u64, t0_s: f64, dt_s: f64, quantum: f64, n: u32, sample_bytes: usize) -> Vec<u8> {
    let mut out = b"VLB1".to_vec();
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&t0_s.to_le_bytes());
    out.extend_from_slice(&dt_s.to_le_bytes());
    out.extend_from_slice(&quantum.to_le_bytes());
    out.extend_from_slice(&n.to_le_bytes());
    out.extend(std::iter::repeat_n(7u8, sample_bytes));
    out
}

async fn sample_count(app: &TestApp, token: &str, stream: i64) -> i64 {
    let (_, st) = app
        .call(
            Some(token),
            Method::GET,
            &format!("/api/v1/streams/{stream}"),
            None,
        )
        .await;
    st["sample_count"].as_i64().expect("sample_count")
}

/// Frames that do not decode are each answered `malformed_batch` with the resume
/// point, nothing of them is stored, and the connection stays usable.
async fn hostile_frames_are_refused_and_the_connection_stays_usable(app: TestApp) {
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 1000.0).await;
    let (mut ws, hello) = connect(&app, &admin, stream).await;
    assert_eq!(hello["max_batch_samples"], 65_536);
    ws.send(Message::Binary(
        binary_batch(0, 0.0, 1e-3, &counts(0, 10)).into(),
    ))
    .await
    .unwrap();
    assert_eq!(next_json(&mut ws).await["accepted"], 10);

    let huge_lines: String = "1, 2, 3\r\n".repeat(70_000);
    let hostile: Vec<(&str, Message, &str)> = vec![
        (
            "text that is not JSON",
            Message::Text("X: 1 Y: 2 Z: 3".into()),
            "text batch",
        ),
        (
            "a JSON array",
            Message::Text("[1, 2, 3]".into()),
            "text batch",
        ),
        (
            "an unknown field",
            Message::Text(
                json!({"seq": 1, "t0_s": 0.0, "lines": "", "extra": 1})
                    .to_string()
                    .into(),
            ),
            "unknown field",
        ),
        (
            "a negative seq",
            Message::Text(
                json!({"seq": -1, "t0_s": 0.0, "lines": "1, 2, 3"})
                    .to_string()
                    .into(),
            ),
            "text batch",
        ),
        (
            "lines that are not a string",
            Message::Text(
                json!({"seq": 1, "t0_s": 0.0, "lines": 5})
                    .to_string()
                    .into(),
            ),
            "text batch",
        ),
        (
            "too many lines for one batch",
            Message::Text(
                json!({"seq": 1, "t0_s": 0.1, "lines": huge_lines})
                    .to_string()
                    .into(),
            ),
            "at most 65536 samples",
        ),
        (
            "a header cut short",
            Message::Binary(raw_frame(1, 0.0, 1e-3, LSB, 0, 0)[..30].to_vec().into()),
            "40-byte header",
        ),
        (
            "a truncated sample block",
            Message::Binary(raw_frame(1, 0.1, 1e-3, LSB, 10, 10 * 12 - 5).into()),
            "10 samples need 160 bytes",
        ),
        (
            "trailing bytes",
            Message::Binary(raw_frame(1, 0.1, 1e-3, LSB, 2, 2 * 12 + 1).into()),
            "2 samples need 64 bytes",
        ),
        (
            "a wrong magic",
            Message::Binary({
                let mut f = raw_frame(1, 0.1, 1e-3, LSB, 1, 12);
                f[3] = b'2';
                f.into()
            }),
            "magic",
        ),
        (
            "a zero sample period",
            Message::Binary(raw_frame(1, 0.1, 0.0, LSB, 1, 12).into()),
            "dt_s",
        ),
        (
            "a NaN quantum",
            Message::Binary(raw_frame(1, 0.1, 1e-3, f64::NAN, 1, 12).into()),
            "quantum_m_s2",
        ),
        (
            "an infinite t0",
            Message::Binary(raw_frame(1, f64::INFINITY, 1e-3, LSB, 1, 12).into()),
            "t0_s",
        ),
        (
            "too many samples",
            Message::Binary(raw_frame(1, 0.1, 1e-3, LSB, 65_537, 12).into()),
            "at most 65536",
        ),
        (
            "a seq past i64",
            Message::Binary(raw_frame(u64::MAX, 0.1, 1e-3, LSB, 1, 12).into()),
            "seq",
        ),
    ];
    for (what, frame, says) in hostile {
        ws.send(frame).await.unwrap();
        let reply = next_json(&mut ws).await;
        assert_eq!(reply["type"], "error", "{what}: {reply}");
        assert_eq!(reply["code"], "malformed_batch", "{what}: {reply}");
        assert_eq!(reply["next_seq"], 1, "{what}: {reply}");
        let message = reply["message"].as_str().unwrap_or_default();
        assert!(
            message.contains(says),
            "{what}: {message:?} should say {says:?}"
        );
    }
    // A ping is answered by the WebSocket layer, not taken for a batch.
    ws.send(Message::Ping(b"are you there".to_vec().into()))
        .await
        .unwrap();
    match ws.next().await.expect("a reply").expect("ok") {
        Message::Pong(p) => assert_eq!(&p[..], b"are you there"),
        other => panic!("a ping gets a pong, got {other:?}"),
    }
    // Out of order: 2 before 1 is a gap (nothing stored), then 1 and 2 in order are stored,
    // and 1 again is a duplicate.
    for (seq, code_or_accepted) in [
        (2u64, "sequence_gap"),
        (1, "10"),
        (2, "10"),
        (1, "duplicate"),
    ] {
        ws.send(Message::Binary(
            binary_batch(seq, seq as f64 * 0.01, 1e-3, &counts(seq, 10)).into(),
        ))
        .await
        .unwrap();
        let reply = next_json(&mut ws).await;
        match code_or_accepted {
            "sequence_gap" => {
                assert_eq!(reply["code"], "sequence_gap", "{reply}");
                assert_eq!(reply["next_seq"], 1);
            }
            "duplicate" => assert_eq!(reply["duplicate"], true, "{reply}"),
            n => assert_eq!(reply["accepted"].to_string(), n, "{reply}"),
        }
    }
    assert_eq!(
        sample_count(&app, &admin, stream).await,
        30,
        "only the three good batches are stored"
    );
}
on_both_backends!(hostile_frames_are_refused_and_the_connection_stays_usable);

/// A frame over the documented limit closes the connection; nothing of it is stored
/// and a reconnect resumes where the stream was.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_oversize_frame_closes_the_connection_and_stores_nothing() {
    let app = TestApp::spawn(crate::helpers::Backend::Sqlite)
        .await
        .unwrap();
    let admin = app.admin_token().await;
    let stream = app.new_stream(&admin, "elbow", 1000.0).await;
    let (mut ws, _) = connect(&app, &admin, stream).await;
    ws.send(Message::Binary(
        binary_batch(0, 0.0, 1e-3, &counts(0, 10)).into(),
    ))
    .await
    .unwrap();
    assert_eq!(next_json(&mut ws).await["accepted"], 10);
    let limit = server::ingest::protocol::MAX_FRAME_BYTES;
    let n = ((limit - 40) / 12 + 1) as u32;
    let oversize = raw_frame(1, 0.1, 1e-3, LSB, n, n as usize * 12);
    assert!(oversize.len() > limit);
    let _ = ws.send(Message::Binary(oversize.into())).await;
    // The server answers no batch reply: the next thing is a close frame or the end.
    loop {
        match ws.next().await {
            None | Some(Err(_)) => break,
            Some(Ok(Message::Close(frame))) => {
                if let Some(f) = frame {
                    assert_eq!(u16::from(f.code), 1009, "message too big: {f:?}");
                }
                break;
            }
            Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
            Some(Ok(other)) => panic!("an oversize frame gets no reply, got {other:?}"),
        }
    }
    let (_, hello) = connect(&app, &admin, stream).await;
    assert_eq!(hello["next_seq"], 1);
    assert_eq!(sample_count(&app, &admin, stream).await, 10);
}
