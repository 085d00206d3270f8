//! The service against careless and hostile use: cancels that must land wherever the job is,
//! storage that must stay bounded, streams that must not pile up, errors that must stay
//! problem documents. A real server on a random port with a fresh SQLite file per test.

use std::time::{Duration, Instant};

use super::support::*;
use cp_ppo::service::ServiceConfig;
use cp_ppo::service::socket::StreamLimits;
use cp_ppo::store::StoreOptions;
use futures_util::StreamExt;
use reqwest::StatusCode;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

/// Posts a cancel once the job has run for `after`, and returns how long the job took to end
/// `cancelled`, and the job then.
async fn cancel_after(t: &TestServer, id: i64, after: Duration) -> (Duration, Value) {
    t.wait_for(id, Duration::from_secs(30), status_is("running"))
        .await;
    tokio::time::sleep(after).await;
    let asked = Instant::now();
    let r = t.post(&format!("/jobs/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let job = t
        .wait_for(id, Duration::from_secs(30), status_is("cancelled"))
        .await;
    (asked.elapsed(), job)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancel_stops_a_job_within_a_second_inside_a_long_update() {
    let t = spawn(1, ServiceConfig::default()).await;
    // One update of 100 epochs of 512 two-state minibatches: many seconds, and no metric
    // point before it ends.
    let id = t
        .create(
            &json!({"env": "CartPole-v1", "total_steps": 4096, "n_steps": 1024,
                         "batch_size": 2, "n_epochs": 100, "certify_episodes": 0}),
        )
        .await;
    let (took, job) = cancel_after(&t, id, Duration::from_secs(1)).await;
    assert!(took < Duration::from_millis(1500), "took {took:?}");
    assert_eq!(
        job["progress"]["steps_done"], 0,
        "stopped inside the first update: {job}"
    );
    assert_eq!(job["error"], Value::Null);
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancel_stops_a_job_within_a_second_inside_a_long_evaluation() {
    let t = spawn(1, ServiceConfig::default()).await;
    // The first evaluation, after one short rollout and update, plays 10,000 LunarLander
    // episodes (Box2D steps, tens of microseconds each): many seconds. (5,000 Pendulum episodes
    // once took seconds; the host layers' faster forward plays them in under one.)
    let id = t
        .create(
            &json!({"env": "LunarLander-v3", "total_steps": 4096, "n_steps": 64,
                         "n_epochs": 1, "n_evaluations": 8, "eval_episodes": 10_000,
                         "certify_episodes": 0}),
        )
        .await;
    let (took, job) = cancel_after(&t, id, Duration::from_secs(1)).await;
    assert!(took < Duration::from_millis(1500), "took {took:?}");
    // The metric point of the first update comes after its evaluation: none was stored.
    assert_eq!(
        job["progress"]["steps_done"], 0,
        "stopped inside the first evaluation: {job}"
    );
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_come_in_pages_that_join_into_the_whole_history() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let whole: Value = t
        .get(&format!("/jobs/{id}/metrics"))
        .await
        .json()
        .await
        .unwrap();
    let whole = whole["points"].as_array().unwrap().clone();
    assert_eq!(whole.len(), 8);
    let mut joined = Vec::new();
    let mut since = 0;
    loop {
        let page: Value = t
            .get(&format!("/jobs/{id}/metrics?limit=3&since={since}"))
            .await
            .json()
            .await
            .unwrap();
        let points = page["points"].as_array().unwrap();
        assert!(points.len() <= 3);
        joined.extend(points.iter().cloned());
        match page["next_since"].as_u64() {
            Some(next) => since = next,
            None => break,
        }
    }
    assert_eq!(joined, whole);
    assert_problem(
        t.get(&format!("/jobs/{id}/metrics?limit=0")).await,
        StatusCode::BAD_REQUEST,
        "limit 0",
    )
    .await;
    t.server.stop().await;
}

/// The bytes of the database and its write-ahead log.
fn database_bytes(dir: &std::path::Path) -> u64 {
    ["test.db", "test.db-wal"]
        .iter()
        .filter_map(|f| std::fs::metadata(dir.join(f)).ok())
        .map(|m| m.len())
        .sum()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_and_delete_keep_the_database_bounded() {
    let config = ServiceConfig {
        store: StoreOptions {
            keep_checkpoints: 2,
            ..StoreOptions::default()
        },
        ..ServiceConfig::default()
    };
    // Measured on the SQLite file.
    let t = spawn_on_sqlite(1, config).await;
    // 16 evaluations, each with a checkpoint of a 256-wide network (~1 MB with Adam's state).
    let job = json!({"env": "CartPole-v1", "total_steps": 16 * 256, "n_steps": 256,
                     "n_epochs": 1, "n_evaluations": 16, "eval_episodes": 1,
                     "hidden_dim": 256, "certify_episodes": 20, "certify_test_episodes": 10});
    let mut sizes = Vec::new();
    for round in 0..5 {
        let id = t.create(&job).await;
        t.wait_for(id, Duration::from_secs(120), status_is("succeeded"))
            .await;
        let checkpoints: Value = t
            .get(&format!("/jobs/{id}/checkpoints"))
            .await
            .json()
            .await
            .unwrap();
        let numbers: Vec<i64> = checkpoints
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["n"].as_i64().unwrap())
            .collect();
        assert!(
            numbers.len() == 2 && numbers[1] == numbers[0] + 1 && numbers[1] >= 16,
            "only the newest two of 16 or more are kept: {numbers:?}"
        );
        // The certified final checkpoint still serves.
        let r = t
            .post(
                "/predict",
                &json!({"job_id": id, "states": [[0.0, 0.0, 0.0, 0.0]]}),
            )
            .await;
        assert_eq!(r.status(), StatusCode::OK);
        let answer: Value = r.json().await.unwrap();
        assert_eq!(answer["calibration"]["kind"], "certified");
        if round > 0 {
            // The previous job is deleted; this one is kept until the next round.
            let r = t
                .client
                .delete(t.url(&format!("/jobs/{}", id - 1)))
                .send()
                .await
                .unwrap();
            assert_eq!(r.status(), StatusCode::NO_CONTENT);
            assert_eq!(
                t.get(&format!("/jobs/{}", id - 1)).await.status(),
                StatusCode::NOT_FOUND
            );
        }
        sizes.push(database_bytes(t.dir.path()));
    }
    // Each round adds a job's worth and deletes one: after the second, no growth beyond
    // page-reuse slack.
    assert!(
        sizes[4] <= sizes[1] + sizes[1] / 4,
        "the database grew round after round: {sizes:?}"
    );
    // A running or queued job cannot be deleted.
    let id = t
        .create(&json!({"env": "CartPole-v1", "total_steps": 1_000_000}))
        .await;
    let r = t
        .client
        .delete(t.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_problem(r, StatusCode::CONFLICT, "cancel it").await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_database_fails_the_job_with_a_clear_error_and_the_server_serves_on() {
    let config = ServiceConfig {
        store: StoreOptions {
            max_bytes: Some(1 << 20),
            ..StoreOptions::default()
        },
        ..ServiceConfig::default()
    };
    // The size limit is SQLite's (max_page_count).
    let t = spawn_on_sqlite(1, config).await;
    // A 1024-wide network: its first checkpoint (~30 MB with Adam's state) cannot fit.
    let id = t
        .create(
            &json!({"env": "CartPole-v1", "total_steps": 512, "n_steps": 256,
                         "n_epochs": 1, "n_evaluations": 2, "eval_episodes": 1,
                         "hidden_dim": 1024, "certify_episodes": 0}),
        )
        .await;
    let job = t
        .wait_for(id, Duration::from_secs(60), status_is("failed"))
        .await;
    let error = job["error"].as_str().unwrap();
    assert!(error.contains("the database is full"), "{error}");
    assert!(!error.contains("code"), "no raw database text: {error}");
    assert_eq!(t.get("/health").await.status(), StatusCode::OK);
    assert_eq!(t.get("/jobs").await.status(), StatusCode::OK);
    let r = t
        .client
        .delete(t.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(
        r.status(),
        StatusCode::NO_CONTENT,
        "and it can be cleaned up"
    );
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streams_are_capped_per_job_and_a_silent_client_is_dropped() {
    let config = ServiceConfig {
        stream_limits: StreamLimits {
            max_per_job: 2,
            ping_interval: Duration::from_millis(200),
            idle_timeout: Duration::from_secs(1),
            ..StreamLimits::default()
        },
        ..ServiceConfig::default()
    };
    let t = spawn(1, config).await;
    let id = t
        .create(&json!({"env": "CartPole-v1", "total_steps": 1_000_000, "certify_episodes": 0}))
        .await;
    let url = stream_url(&t, id);
    let (mut silent, _) = tokio_tungstenite::connect_async(url.clone()).await.unwrap();
    let (_second, _) = tokio_tungstenite::connect_async(url.clone()).await.unwrap();
    match tokio_tungstenite::connect_async(url.clone()).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            assert_eq!(response.status(), StatusCode::TOO_MANY_REQUESTS);
        }
        other => panic!(
            "a third stream of one job was let in: {:?}",
            other.map(|_| ())
        ),
    }
    // Not reading means not answering pings: dropped after the idle timeout, long before the
    // job ends. (The test's own silence, not a wait for the server: nothing is read for 3 s.)
    tokio::time::sleep(Duration::from_secs(3)).await;
    let mut ended = false;
    while let Ok(Some(message)) = tokio::time::timeout(Duration::from_secs(5), silent.next()).await
    {
        match message {
            Ok(Message::Text(text)) => {
                let message: Value = serde_json::from_str(&text).unwrap();
                assert!(
                    message["type"] != "status"
                        || ["queued", "running"].contains(&message["status"].as_str().unwrap()),
                    "the job ended first: {message}"
                );
            }
            Ok(Message::Close(_)) | Err(_) => {
                ended = true;
                break;
            }
            Ok(_) => {}
        }
    }
    assert!(ended, "the silent client was not dropped");
    // Its place is free again, once the server has seen it go.
    drop(silent);
    let deadline = Instant::now() + Duration::from_secs(5);
    while tokio_tungstenite::connect_async(&url).await.is_err() {
        assert!(
            Instant::now() < deadline,
            "the silent client's place stayed taken"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    t.post(&format!("/jobs/{id}/cancel"), &json!({})).await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_over_the_time_limit_is_a_problem_document() {
    let t = spawn(1, ServiceConfig::default()).await;
    // A 512-wide model: decoding its checkpoint for a first prediction takes milliseconds.
    let id = t
        .create(
            &json!({"env": "CartPole-v1", "total_steps": 256, "n_steps": 256,
                         "n_epochs": 1, "n_evaluations": 1, "eval_episodes": 1,
                         "hidden_dim": 512, "certify_episodes": 0}),
        )
        .await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    t.server.stop().await;
    // The same database behind a server with a limit of one millisecond.
    let db = t.db.clone();
    let config = ServiceConfig {
        request_timeout: Duration::from_millis(1),
        ..ServiceConfig::default()
    };
    let server = cp_ppo::service::Server::start("127.0.0.1:0".parse().unwrap(), &db, 0, config)
        .await
        .unwrap();
    let r = t
        .client
        .post(format!("http://{}/predict", server.addr))
        .json(&json!({"job_id": id, "states": [[0.0, 0.0, 0.0, 0.0]]}))
        .send()
        .await
        .unwrap();
    assert_problem(r, StatusCode::REQUEST_TIMEOUT, "limit of").await;
    server.stop().await;
}
