//! What the service must do within a time, measured: a big prediction does not stall other
//! requests, and silent stream subscribers slow neither training nor a reader. Apart from the
//! other service tests, and one at a time, so that no other test's training shares the two
//! cores while one is measured.

use test_database as database;
// The service tests' helpers; this binary needs only some of them.
#[allow(dead_code)]
#[path = "service/support.rs"]
mod support;

use std::time::{Duration, Instant};

use cp_ppo::service::ServiceConfig;
use cp_ppo::service::socket::StreamLimits;
use reqwest::StatusCode;
use serde_json::{Value, json};
use support::*;

/// This binary's tests take turns.
async fn alone() -> tokio::sync::MutexGuard<'static, ()> {
    static TURN: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    TURN.lock().await
}

// One async thread, the server's and the client's: a forward on it would stall /health.
#[tokio::test(flavor = "multi_thread", worker_threads = 1)]
async fn a_big_predict_batch_does_not_delay_health() {
    let _alone = alone().await;
    // A 1536-wide model (7M parameters) and 1024 states: 7e9 multiply-adds, a forward of a
    // good fraction of a second, allowed by a raised bound.
    let t = spawn(
        1,
        ServiceConfig {
            max_predict_work: 1 << 34,
            ..ServiceConfig::default()
        },
    )
    .await;
    let id = t
        .create(
            &json!({"env": "CartPole-v1", "total_steps": 256, "n_steps": 256,
                         "n_epochs": 1, "n_evaluations": 1, "eval_episodes": 1,
                         "hidden_dim": 1536, "certify_episodes": 0}),
        )
        .await;
    t.wait_for(id, Duration::from_secs(120), status_is("succeeded"))
        .await;
    let states: Vec<Value> = (0..1024)
        .map(|i| json!([0.01 * (i % 7) as f64, 0.0, 0.02, -0.1]))
        .collect();
    let body = json!({"job_id": id, "states": states});
    // Once to load the checkpoint, then timed against /health.
    let first = t.post("/predict", &body).await;
    assert_eq!(
        first.status(),
        StatusCode::OK,
        "{}",
        first.text().await.unwrap()
    );
    let predicted = std::sync::atomic::AtomicBool::new(false);
    let started = Instant::now();
    let predict = async {
        let response = t.post("/predict", &body).await;
        predicted.store(true, std::sync::atomic::Ordering::Relaxed);
        (response, started.elapsed())
    };
    // The longest wait between one probe and the next: a stalled thread shows as a gap, even
    // when no probe was in flight when it stalled.
    let probes = async {
        let mut worst = Duration::ZERO;
        let mut count = 0;
        let mut previous = Instant::now();
        while !predicted.load(std::sync::atomic::Ordering::Relaxed) {
            assert_eq!(t.get("/health").await.status(), StatusCode::OK);
            worst = worst.max(previous.elapsed());
            previous = Instant::now();
            count += 1;
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        (worst, count)
    };
    let ((response, predict_took), (worst, probes)) = tokio::join!(predict, probes);
    assert_eq!(response.status(), StatusCode::OK);
    assert!(
        probes >= 5,
        "{probes} probes answered during the prediction"
    );
    assert!(
        predict_took > Duration::from_millis(100),
        "the prediction took only {predict_took:?}: too short to tell"
    );
    // On the async thread the forward would leave /health unanswered all along; off it, only
    // for the scheduler's slices (other tests train on the same two cores).
    assert!(
        worst < predict_took / 4,
        "/health was unanswered for {worst:?} while a {predict_took:?} prediction ran"
    );
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_silent_subscribers_slow_neither_training_nor_a_reader() {
    let _alone = alone().await;
    let config = ServiceConfig {
        stream_limits: StreamLimits {
            max_per_job: 256,
            ..StreamLimits::default()
        },
        ..ServiceConfig::default()
    };
    let t = spawn(1, config).await;
    // 256 updates, a few seconds: the silent clients connect while it trains.
    let job = json!({"env": "CartPole-v1", "total_steps": 256 * 256, "n_steps": 256,
                     "n_epochs": 10, "n_evaluations": 4, "eval_episodes": 2,
                     "certify_episodes": 0, "seed": 3});
    let speed = |job: &Value| job["result"]["steps_per_second"].as_f64().unwrap();
    let alone = t.create(&job).await;
    let alone = t
        .wait_for(alone, Duration::from_secs(120), status_is("succeeded"))
        .await;

    let watched = t.create(&job).await;
    let url = stream_url(&t, watched);
    let mut silent = Vec::new();
    for _ in 0..200 {
        silent.push(
            tokio_tungstenite::connect_async(url.clone())
                .await
                .unwrap()
                .0,
        );
    }
    let running: Value = t
        .get(&format!("/jobs/{watched}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(running["status"], "running", "connected while it trains");
    let messages = read_stream(url).await;
    let watched = t
        .wait_for(watched, Duration::from_secs(120), status_is("succeeded"))
        .await;
    // The reader got every update and the end, whatever the others did not read.
    assert_eq!(metric_steps(&messages).len(), 256);
    assert_eq!(messages.last().unwrap()["status"], "succeeded");
    assert!(
        speed(&watched) > 0.7 * speed(&alone),
        "{} steps/s watched by 200 silent clients, {} alone",
        speed(&watched),
        speed(&alone)
    );
    drop(silent);
    t.server.stop().await;
}
