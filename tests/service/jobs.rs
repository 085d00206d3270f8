//! `/jobs`: a job's life from queued to an end, listing, cancel, idempotency, failures and limits.

use cp_ppo::service::{Server, ServiceConfig};
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

use super::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_goes_from_queued_to_succeeded_with_metrics_checkpoints_and_a_result() {
    let t = spawn(1, ServiceConfig::default()).await;
    let r = t.post("/jobs", &short_job()).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let job: Value = r.json().await.unwrap();
    let id = job["id"].as_i64().unwrap();
    assert_eq!(location, format!("/jobs/{id}"));
    assert_eq!(
        job["config"]["learning_rate"], 2.5e-4,
        "missing fields take the Table 2 preset"
    );
    assert_eq!(job["config"]["total_steps"], 2048);
    assert_eq!(job["algorithm"], "cp-ppo");

    let done = t
        .wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    assert_eq!(done["progress"]["fraction"], 1.0);
    assert!(done["started_at"].is_string() && done["finished_at"].is_string());
    let result = &done["result"];
    for field in [
        "final_reward",
        "coverage_online",
        "coverage_window",
        "coverage_eval",
        "q_hat",
        "steps_per_second",
    ] {
        assert!(
            result[field].is_number(),
            "result.{field} missing: {result}"
        );
    }

    let metrics: Value = t
        .get(&format!("/jobs/{id}/metrics"))
        .await
        .json()
        .await
        .unwrap();
    let points = metrics["points"].as_array().unwrap();
    let steps: Vec<u64> = points.iter().map(|p| p["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, (1..=8).map(|k| k * 256).collect::<Vec<_>>());
    assert!(
        points
            .iter()
            .all(|p| p["q_hat"].is_number() && p["coverage_online"].is_number())
    );
    let since: Value = t
        .get(&format!("/jobs/{id}/metrics?since=1024"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(since["points"].as_array().unwrap().len(), 4);

    let checkpoints: Vec<Value> = t
        .get(&format!("/jobs/{id}/checkpoints"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(checkpoints.len(), 4, "one per evaluation");
    assert_eq!(checkpoints.last().unwrap()["step"], 2048);
    let blob = t
        .get(&format!("/jobs/{id}/checkpoints/4"))
        .await
        .bytes()
        .await
        .unwrap();
    assert!(blob.starts_with(b"CPPOCKP1"));

    let list: Value = t
        .get("/jobs?status=succeeded&env=CartPole-v1")
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(list["meta"]["total"], 1);
    assert_eq!(list["jobs"][0]["id"], id);
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn listing_pages_with_a_cursor_newest_first() {
    let t = spawn(0, ServiceConfig::default()).await;
    let mut ids = Vec::new();
    for _ in 0..3 {
        ids.push(t.create(&short_job()).await);
    }
    let page1: Value = t.get("/jobs?limit=2").await.json().await.unwrap();
    assert_eq!(page1["meta"]["total"], 3);
    let cursor = page1["meta"]["next_cursor"].as_str().unwrap().to_string();
    let page2: Value = t
        .get(&format!("/jobs?limit=2&cursor={cursor}"))
        .await
        .json()
        .await
        .unwrap();
    let mut seen: Vec<i64> = page1["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .chain(page2["jobs"].as_array().unwrap())
        .map(|j| j["id"].as_i64().unwrap())
        .collect();
    assert!(page2["meta"]["next_cursor"].is_null());
    assert!(
        seen.windows(2).all(|w| w[0] > w[1]),
        "newest first: {seen:?}"
    );
    seen.sort();
    let mut expected = ids.clone();
    expected.sort();
    assert_eq!(seen, expected);
    assert_problem(
        t.get("/jobs?limit=0").await,
        StatusCode::BAD_REQUEST,
        "[1, 200]",
    )
    .await;
    assert_problem(
        t.get("/jobs?cursor=abc").await,
        StatusCode::BAD_REQUEST,
        "cursor",
    )
    .await;
    assert_problem(
        t.get("/jobs?status=sleeping").await,
        StatusCode::BAD_REQUEST,
        "status",
    )
    .await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_stops_a_running_job_quickly_and_a_queued_one_never_starts() {
    let t = spawn(1, ServiceConfig::default()).await;
    let long =
        json!({"env": "CartPole-v1", "total_steps": 2_000_000, "n_evaluations": 400, "seed": 1});
    let running = t.create(&long).await;
    let queued = t.create(&short_job()).await;
    // Wait until the long job has stored a checkpoint, so there is something to keep.
    t.wait_for(running, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64() >= Some(10240)
    })
    .await;

    let r = t.post(&format!("/jobs/{queued}/cancel"), &json!({})).await;
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.json::<Value>().await.unwrap()["status"], "cancelled");

    let asked = Instant::now();
    let r = t.post(&format!("/jobs/{running}/cancel"), &json!({})).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let ended = t
        .wait_for(running, Duration::from_secs(5), status_is("cancelled"))
        .await;
    assert!(
        asked.elapsed() < Duration::from_millis(1500),
        "stopped in {:?}",
        asked.elapsed()
    );
    assert!(ended["cancel_requested"].as_bool().unwrap());

    let metrics: Value = t
        .get(&format!("/jobs/{running}/metrics"))
        .await
        .json()
        .await
        .unwrap();
    assert!(
        !metrics["points"].as_array().unwrap().is_empty(),
        "metrics are kept"
    );
    let checkpoints: Vec<Value> = t
        .get(&format!("/jobs/{running}/checkpoints"))
        .await
        .json()
        .await
        .unwrap();
    assert!(!checkpoints.is_empty(), "checkpoints are kept");

    // The queued job never runs: a job queued after it runs and ends on the one worker, which
    // takes the queue in order.
    let later = t.create(&short_job()).await;
    t.wait_for(later, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let never: Value = t
        .get(&format!("/jobs/{queued}"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        (never["status"].as_str(), never["attempts"].as_i64()),
        (Some("cancelled"), Some(0))
    );
    assert_problem(
        t.post(&format!("/jobs/{queued}/cancel"), &json!({})).await,
        StatusCode::CONFLICT,
        "already ended",
    )
    .await;
    assert_problem(
        t.post("/jobs/999/cancel", &json!({})).await,
        StatusCode::NOT_FOUND,
        "999",
    )
    .await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotency_key_makes_a_retried_post_return_the_same_job() {
    let t = spawn(0, ServiceConfig::default()).await;
    let post = |body: Value, key: &'static str| {
        t.client
            .post(t.url("/jobs"))
            .header("Idempotency-Key", key)
            .json(&body)
            .send()
    };
    let first = post(short_job(), "abc").await.unwrap();
    assert_eq!(first.status(), StatusCode::CREATED);
    let id = first.json::<Value>().await.unwrap()["id"].clone();
    let again = post(short_job(), "abc").await.unwrap();
    assert_eq!(again.status(), StatusCode::OK);
    assert_eq!(again.json::<Value>().await.unwrap()["id"], id);
    let other = post(json!({"env": "Pendulum-v1"}), "abc").await.unwrap();
    assert_problem(other, StatusCode::UNPROCESSABLE_ENTITY, "Idempotency-Key").await;
    let list: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(list["meta"]["total"], 1);
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_trainer_fails_ends_failed_with_the_message_and_the_server_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let db = crate::database::url(dir.path());
    // A job whose stored checkpoint is corrupt: resuming it must fail, not crash the worker.
    {
        let store = cp_ppo::store::Store::connect(&db).await.unwrap();
        let config = cp_ppo::agent::config::ConfigOverrides {
            env: Some("CartPole-v1".into()),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let job = store.create_job(&config, None, 10).await.unwrap().job;
        let claimed = store.claim("test").await.unwrap().unwrap();
        assert_eq!(claimed.job_id, job.id);
        store
            .record_progress(
                claimed.lease,
                &[],
                0.0,
                Some(cp_ppo::store::metrics::NewCheckpoint {
                    step: 2048,
                    eval_reward: None,
                    data: b"garbage",
                }),
            )
            .await
            .unwrap();
        store.requeue(claimed.lease).await.unwrap();
    }
    let server = Server::start(
        "127.0.0.1:0".parse().unwrap(),
        &db,
        1,
        ServiceConfig::default(),
    )
    .await
    .unwrap();
    let t = TestServer {
        base: format!("http://{}", server.addr),
        server,
        client: reqwest::Client::new(),
        dir,
        db,
    };
    let failed = t
        .wait_for(1, Duration::from_secs(30), status_is("failed"))
        .await;
    assert!(
        failed["error"].as_str().unwrap().contains("checkpoint"),
        "{failed}"
    );
    assert!(failed["finished_at"].is_string());
    // The same worker takes the next job as usual.
    let next = t.create(&short_job()).await;
    t.wait_for(next, Duration::from_secs(60), status_is("succeeded"))
        .await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_box2d_job_with_env_options_trains_and_predicts_two_throttles() {
    let t = spawn(1, ServiceConfig::default()).await;
    // One 1024-step rollout of the paper's LunarLander preset (8 envs x 128 steps).
    let id = t
        .create(&json!({"env": "LunarLander-v3",
                        "env_options": {"continuous": true, "enable_wind": true},
                        "total_steps": 1024, "n_epochs": 1, "n_evaluations": 1,
                        "eval_episodes": 1, "seed": 3}))
        .await;
    let job = t
        .wait_for(id, Duration::from_secs(120), status_is("succeeded"))
        .await;
    assert_eq!(job["config"]["env_options"]["continuous"], true);
    let state = [0.0, 1.4, 0.0, -0.2, 0.0, 0.0, 0.0, 0.0];
    let r = t
        .post("/predict", &json!({"job_id": id, "states": [state]}))
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let body: Value = r.json().await.unwrap();
    let action = body["predictions"][0]["action"].as_array().unwrap();
    assert_eq!(action.len(), 2, "main and lateral throttle");
    assert!(action.iter().all(|a| a.as_f64().unwrap().abs() <= 1.0));
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "8",
    )
    .await;
    t.server.stop().await;
}

/// The POST that used to abort the server (a ~60 GB rollout buffer) is refused at once, names
/// the field and the limit, and stores nothing; so is endless evaluation work.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_beyond_the_servers_limits_is_refused_before_anything_is_allocated() {
    let t = spawn(1, ServiceConfig::default()).await;
    let started = Instant::now();
    let r = t
        .post(
            "/jobs",
            &json!({"env": "BipedalWalker-v3", "n_steps": 1_000_000, "n_envs": 256, "total_steps": 1}),
        )
        .await;
    assert!(
        started.elapsed() < Duration::from_millis(500),
        "{:?}",
        started.elapsed()
    );
    assert_problem(r, StatusCode::UNPROCESSABLE_ENTITY, "--max-job-memory").await;
    let r = t
        .post(
            "/jobs",
            &json!({"env": "BipedalWalker-v3", "n_evaluations": 10_000, "eval_episodes": 10_000}),
        )
        .await;
    assert_problem(r, StatusCode::UNPROCESSABLE_ENTITY, "invalid eval_episodes").await;
    let list: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(list["meta"]["total"], 0, "nothing stored: {list}");
    // The server carries on: a job within the limits trains.
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    t.server.stop().await;
}

/// A diverging config ends `failed` with the step, and nothing it stored breaks a read.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_diverging_job_ends_failed_and_every_list_stays_readable() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t
        .create(
            &json!({"env": "Pendulum-v1", "total_steps": 32768, "learning_rate": 0.08,
                        "max_grad_norm": 1e30, "vf_coef": 100, "n_epochs": 20, "batch_size": 8,
                        "n_steps": 256}),
        )
        .await;
    let job = t
        .wait_for(id, Duration::from_secs(60), |j| {
            j["status"] == "failed" || j["status"] == "succeeded"
        })
        .await;
    assert_eq!(job["status"], "failed", "{job}");
    let error = job["error"].as_str().unwrap();
    assert!(error.starts_with("diverged at step 2048"), "{error}");
    let list = t.get("/jobs").await;
    assert_eq!(list.status(), StatusCode::OK);
    let metrics = t.get(&format!("/jobs/{id}/metrics")).await;
    assert_eq!(metrics.status(), StatusCode::OK);
    let metrics: Value = metrics.json().await.unwrap();
    assert_eq!(
        metrics["points"].as_array().unwrap().len(),
        1,
        "the update before it"
    );
    t.server.stop().await;
}
