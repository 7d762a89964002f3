//! A bounded load run on loopback: many WebSocket writers, API readers and, in the
//! second half, analyses competing for the CPU pool (`--cpu-workers 1`). Prints
//! throughput and latencies, and asserts nothing acknowledged was lost and that
//! analyses did not starve ingest. `VIBROLAB_LOAD_SECS` (default 8) sets the length.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use reqwest::{Client, StatusCode};
use tokio::sync::Mutex;

use crate::support::*;

const WRITERS: u64 = 16;
const READERS: usize = 4;
const ANALYSTS: usize = 4;

#[derive(Default)]
struct Latencies {
    ingest_quiet: Vec<Duration>,
    ingest_busy: Vec<Duration>,
    api: Vec<Duration>,
    analyses: Vec<Duration>,
}

/// Writes batches (one in flight) until `stop`; returns the batches acknowledged.
async fn writer(
    api: Api,
    token: String,
    stream: i64,
    key: u64,
    stop: Arc<AtomicBool>,
    busy: Arc<AtomicBool>,
    lat: Arc<Mutex<Latencies>>,
) -> u64 {
    let (mut socket, hello) = connect_ws(&api, &token, stream).await.expect("ws");
    let mut seq = hello["next_seq"].as_u64().expect("next_seq");
    let mut quiet = Vec::new();
    let mut loaded = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let during_analyses = busy.load(Ordering::Relaxed);
        let t = Instant::now();
        assert!(send_batch(&mut socket, key, seq).await, "send");
        let reply = next_json(&mut socket).await.expect("reply");
        assert_eq!(reply["type"], "ack", "stream {stream}: {reply}");
        assert_eq!(reply["seq"], seq);
        if during_analyses {
            loaded.push(t.elapsed());
        } else {
            quiet.push(t.elapsed());
        }
        seq += 1;
    }
    let mut l = lat.lock().await;
    l.ingest_quiet.extend(quiet);
    l.ingest_busy.extend(loaded);
    seq
}

async fn run_load(target: Target) {
    let secs: f64 = std::env::var("VIBROLAB_LOAD_SECS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8.0);
    let label = target.label();
    let server = Server::start(
        &target.url(),
        &target.log_dir(),
        &[("VIBROLAB_CPU_WORKERS", "1")],
    )
    .await;
    let api = server.api();
    let token = admin_token(&api).await;
    let mut streams = Vec::new();
    for _ in 0..WRITERS {
        streams.push(new_stream(&api, &token).await);
    }
    let stop = Arc::new(AtomicBool::new(false));
    let busy = Arc::new(AtomicBool::new(false));
    let lat = Arc::new(Mutex::new(Latencies::default()));
    let analyses_done = Arc::new(AtomicU64::new(0));
    let api_errors = Arc::new(AtomicU64::new(0));

    let writers: Vec<_> = (0..WRITERS)
        .map(|k| {
            tokio::spawn(writer(
                api.clone(),
                token.clone(),
                streams[k as usize],
                k,
                stop.clone(),
                busy.clone(),
                lat.clone(),
            ))
        })
        .collect();
    let readers: Vec<_> = (0..READERS)
        .map(|r| {
            let (api, token, stop, lat, streams, errors) = (
                api.clone(),
                token.clone(),
                stop.clone(),
                lat.clone(),
                streams.clone(),
                api_errors.clone(),
            );
            tokio::spawn(async move {
                let client = Client::new();
                let mut mine = Vec::new();
                let mut i = r;
                while !stop.load(Ordering::Relaxed) {
                    let stream = streams[i % streams.len()];
                    let path = if i % 2 == 0 {
                        format!("/api/v1/streams/{stream}")
                    } else {
                        format!("/api/v1/streams/{stream}/samples?from_s=0&to_s=2&max_points=500")
                    };
                    let t = Instant::now();
                    let r = client.get(api.url(&path)).bearer_auth(&token).send().await;
                    match r {
                        Ok(r) if r.status() == StatusCode::OK => {
                            let _ = r.bytes().await;
                            mine.push(t.elapsed());
                        }
                        _ => {
                            errors.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    i += 1;
                }
                lat.lock().await.api.extend(mine);
            })
        })
        .collect();

    let started = Instant::now();
    tokio::time::sleep(Duration::from_secs_f64(secs / 2.0)).await;
    busy.store(true, Ordering::Relaxed);
    let busy_from = Instant::now();
    let analysts: Vec<_> = (0..ANALYSTS)
        .map(|a| {
            let (api, token, stop, lat, streams, done) = (
                api.clone(),
                token.clone(),
                stop.clone(),
                lat.clone(),
                streams.clone(),
                analyses_done.clone(),
            );
            tokio::spawn(async move {
                let client = Client::new();
                let mut mine = Vec::new();
                let mut i = a;
                while !stop.load(Ordering::Relaxed) {
                    // A new exposure time each call, so no cached result is reused.
                    let hours = 1.0 + (i as f64) * 0.001;
                    let path = format!(
                        "/api/v1/streams/{}/exposure?exposure_hours={hours}",
                        streams[i % streams.len()]
                    );
                    let t = Instant::now();
                    let r = client
                        .get(api.url(&path))
                        .bearer_auth(&token)
                        .send()
                        .await
                        .expect("analysis");
                    assert_eq!(r.status(), StatusCode::OK, "{path}");
                    let _ = r.bytes().await;
                    mine.push(t.elapsed());
                    done.fetch_add(1, Ordering::Relaxed);
                    i += ANALYSTS;
                }
                lat.lock().await.analyses.extend(mine);
            })
        })
        .collect();
    tokio::time::sleep(Duration::from_secs_f64(secs / 2.0)).await;
    stop.store(true, Ordering::Relaxed);
    let busy_secs = busy_from.elapsed().as_secs_f64();
    let mut acked = Vec::new();
    for w in writers {
        acked.push(
            tokio::time::timeout(Duration::from_secs(30), w)
                .await
                .expect("writer stops")
                .expect("writer"),
        );
    }
    let elapsed = started.elapsed().as_secs_f64();
    for t in readers.into_iter().chain(analysts) {
        tokio::time::timeout(Duration::from_secs(60), t)
            .await
            .expect("client stops")
            .expect("client");
    }

    // Nothing acknowledged is lost: every stream holds exactly its acked batches.
    let mut lost = 0u64;
    for (k, stream) in streams.iter().enumerate() {
        let (_, hello) = connect_ws(&api, &token, *stream).await.expect("ws");
        let next = hello["next_seq"].as_u64().expect("next_seq");
        lost += acked[k].saturating_sub(next);
        let stored = samples(&api, &token, *stream).await;
        assert_exactly_batches(
            &stored,
            k as u64,
            acked[k],
            &format!("[{label}] load stream {stream}"),
        );
    }
    let total_batches: u64 = acked.iter().sum();
    let samples_total = total_batches * BATCH as u64;
    let mut l = lat.lock().await;
    let analyses = analyses_done.load(Ordering::Relaxed);
    let (q50, q99) = (
        percentile_ms(&mut l.ingest_quiet, 50.0),
        percentile_ms(&mut l.ingest_quiet, 99.0),
    );
    let (b50, b99) = (
        percentile_ms(&mut l.ingest_busy, 50.0),
        percentile_ms(&mut l.ingest_busy, 99.0),
    );
    let (a50, a99) = (
        percentile_ms(&mut l.api, 50.0),
        percentile_ms(&mut l.api, 99.0),
    );
    let (x50, x99) = (
        percentile_ms(&mut l.analyses, 50.0),
        percentile_ms(&mut l.analyses, 99.0),
    );
    eprintln!(
        "\nload [{label}], {elapsed:.1} s on loopback, {WRITERS} WebSocket writers (batches of {BATCH}, one in flight), \
         {READERS} API readers, {ANALYSTS} analysis clients in the second half, --cpu-workers 1\n\
         | measure | value |\n|---|---|\n\
         | ingest | {:.0} samples/s ({total_batches} batches, {samples_total} samples) |\n\
         | ingest ack p50 / p99, no analyses | {q50:.1} / {q99:.1} ms |\n\
         | ingest ack p50 / p99, analyses running | {b50:.1} / {b99:.1} ms |\n\
         | API reads | {} requests, p50 / p99 {a50:.1} / {a99:.1} ms, {} errors |\n\
         | analyses (exposure) | {analyses} in {busy_secs:.1} s = {:.2}/s, p50 / p99 {x50:.0} / {x99:.0} ms |\n\
         | lost acknowledged batches | {lost} |\n",
        samples_total as f64 / elapsed,
        l.api.len(),
        api_errors.load(Ordering::Relaxed),
        analyses as f64 / busy_secs,
    );
    assert_eq!(lost, 0, "acknowledged batches lost");
    assert_eq!(
        api_errors.load(Ordering::Relaxed),
        0,
        "API errors under load"
    );
    assert!(total_batches > 0 && !l.ingest_busy.is_empty(), "ingest ran");
    assert!(analyses > 0, "analyses ran");
    assert!(
        b99 < 5_000.0,
        "analyses starved ingest: ack p99 {b99:.0} ms while they ran"
    );
    assert!(a99 < 5_000.0, "API p99 {a99:.0} ms under load");
    drop(server);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bounded_load_sqlite() {
    let _serial = serial().await;
    run_load(Target::sqlite()).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bounded_load_postgres() {
    let _serial = serial().await;
    let Some(target) = Target::postgres().await else {
        return;
    };
    run_load(target).await;
}
