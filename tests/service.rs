//! The service over real HTTP and a real WebSocket: a server on a random port with a fresh
//! SQLite file per test.

mod server;

use std::time::{Duration, Instant};

use cp_ppo::service::{Server, ServiceConfig};
use futures_util::StreamExt;
use reqwest::StatusCode;
use serde_json::{Value, json};
use server::*;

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
async fn the_stream_sends_history_then_live_events_to_every_subscriber_and_ends_with_the_status() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    let ws_url = format!("ws://{}/jobs/{id}/stream", t.server.addr);
    // Two subscribers from the start, a third once some history exists.
    let first = tokio::spawn(read_stream(ws_url.clone()));
    let second = tokio::spawn(read_stream(ws_url.clone()));
    t.wait_for(id, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64() >= Some(512)
    })
    .await;
    let late = tokio::spawn(read_stream(ws_url.clone()));
    let all_steps: Vec<u64> = (1..=8).map(|k| k * 256).collect();
    for handle in [first, second, late] {
        let messages = handle.await.unwrap();
        assert_eq!(
            messages[0]["type"], "status",
            "a stream opens with the job's status"
        );
        assert_eq!(
            metric_steps(&messages),
            all_steps,
            "the whole curve, once, in order"
        );
        let last = messages.last().unwrap();
        assert_eq!(
            (last["type"].as_str(), last["status"].as_str()),
            (Some("status"), Some("succeeded"))
        );
        assert!(messages.iter().any(|m| m["type"] == "checkpoint"));
        let metric = messages.iter().find(|m| m["type"] == "metric").unwrap();
        for field in [
            "q_hat",
            "coverage_online",
            "coverage_window",
            "interval_width",
            "entropy",
            "steps_per_second",
        ] {
            assert!(metric.get(field).is_some(), "metric message lacks {field}");
        }
    }
    // After the end, a newcomer still gets the whole history and the final status.
    let after = read_stream(ws_url).await;
    assert_eq!(metric_steps(&after), all_steps);
    assert_eq!(after.last().unwrap()["status"], "succeeded");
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

    // The queued job never ran.
    tokio::time::sleep(Duration::from_millis(700)).await;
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
async fn predict_returns_intervals_around_the_value_and_says_what_is_wrong() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let r = t
        .post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 0.1, 0.02, -0.1], [0.5, 0.0, -0.1, 0.3]]}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["checkpoint"], 4, "the latest checkpoint by default");
    let calibration = &body["calibration"];
    assert_eq!(calibration["kind"], "certified", "{calibration}");
    assert_eq!(calibration["alpha"], 0.1);
    let q = calibration["q_hat"].as_f64().unwrap();
    let predictions = body["predictions"].as_array().unwrap();
    assert_eq!(predictions.len(), 2);
    for p in predictions {
        let (lo, v, hi) = (
            p["lower"].as_f64().unwrap(),
            p["value"].as_f64().unwrap(),
            p["upper"].as_f64().unwrap(),
        );
        assert!(lo <= v && v <= hi, "{p}");
        let sigma = p["sigma"].as_f64().unwrap();
        assert!(
            ((hi - lo) - 2.0 * q * sigma.max(1e-6)).abs() < 1e-6 * (1.0 + hi - lo),
            "width is 2 q sigma"
        );
        let probs: f64 = p["distribution"]["probabilities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((probs - 1.0).abs() < 1e-5);
        assert!(p["action"].as_u64().unwrap() < 2);
    }
    let older: Value = t
        .post(
            "/predict",
            &json!({"job_id": id, "checkpoint": 1, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(older["checkpoint"], 1);

    assert_problem(
        t.post("/predict", &json!({"job_id": id, "states": [[0.0, 1.0]]}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "expects 4",
    )
    .await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 1.0, 1e39, 0.0]]}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "non-finite",
    )
    .await;
    assert_problem(
        t.post("/predict", &json!({"job_id": id, "states": []}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "1 to 1024",
    )
    .await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": 4242, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await,
        StatusCode::NOT_FOUND,
        "4242",
    )
    .await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "checkpoint": 99, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await,
        StatusCode::NOT_FOUND,
        "checkpoint 99",
    )
    .await;
    let r = t
        .client
        .post(t.url("/predict"))
        .header("content-type", "application/json")
        .body(r#"{"job_id": 1, "states": [[NaN, 0, 0, 0]]}"#)
        .send()
        .await
        .unwrap();
    assert_problem(r, StatusCode::BAD_REQUEST, "").await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn predict_on_a_job_without_checkpoint_is_a_conflict() {
    let t = spawn(0, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await,
        StatusCode::CONFLICT,
        "no checkpoint",
    )
    .await;
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_error_is_a_problem_document_with_the_right_status() {
    let config = ServiceConfig {
        max_queued: 2,
        max_body_bytes: 4096,
        ..Default::default()
    };
    let t = spawn(0, config).await;
    let raw = |body: &'static str| {
        t.client
            .post(t.url("/jobs"))
            .header("content-type", "application/json")
            .body(body)
            .send()
    };
    assert_problem(raw("{not json").await.unwrap(), StatusCode::BAD_REQUEST, "").await;
    assert_problem(
        t.post("/jobs", &json!({"env": "CartPole-v1", "alpah": 0.1}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "alpah",
    )
    .await;
    assert_problem(
        t.post("/jobs", &json!({"env": "CartPole-v1", "alpha": 1.5}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "(0, 1)",
    )
    .await;
    assert_problem(
        t.post(
            "/jobs",
            &json!({"env": "LunarLander-v3", "env_options": {"wind_power": 30.0}}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "wind_power must be between 0 and 20",
    )
    .await;
    assert_problem(
        t.post(
            "/jobs",
            &json!({"env": "BipedalWalker-v3", "env_options": {"hardcor": true}}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "hardcore",
    )
    .await;
    assert_problem(
        t.post("/jobs", &json!({"env": "Doom-v0"})).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "CartPole-v1",
    )
    .await;
    assert_problem(
        t.post(
            "/jobs",
            &json!({"env": "CartPole-v1", "n_cal": 10, "n_min": 100}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "n_min",
    )
    .await;
    assert_problem(
        t.post("/jobs", &json!({"env": "CartPole-v1", "total_steps": 0}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "total_steps",
    )
    .await;
    assert_problem(
        t.post("/jobs", &json!({"algorithm": "ppo"})).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "env",
    )
    .await;
    let r = t
        .client
        .post(t.url("/jobs"))
        .body(r#"{"env": "CartPole-v1"}"#)
        .send()
        .await
        .unwrap();
    assert_problem(r, StatusCode::UNSUPPORTED_MEDIA_TYPE, "application/json").await;
    let big = json!({"env": "CartPole-v1", "padding": "x".repeat(10_000)});
    let r = t.post("/jobs", &big).await;
    assert_eq!(r.status(), StatusCode::PAYLOAD_TOO_LARGE);
    assert_problem(t.get("/jobs/77").await, StatusCode::NOT_FOUND, "job 77").await;
    assert_problem(
        t.get("/jobs/77/metrics").await,
        StatusCode::NOT_FOUND,
        "job 77",
    )
    .await;

    t.create(&short_job()).await;
    t.create(&short_job()).await;
    assert_problem(
        t.post("/jobs", &short_job()).await,
        StatusCode::TOO_MANY_REQUESTS,
        "queue is full",
    )
    .await;
    let list: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(list["meta"]["total"], 2, "refused requests stored nothing");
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
async fn with_a_token_every_route_but_health_needs_it() {
    let t = spawn(
        0,
        ServiceConfig {
            api_token: Some("s3cret".into()),
            ..Default::default()
        },
    )
    .await;
    assert_eq!(t.get("/health").await.status(), StatusCode::OK);
    assert_problem(t.get("/jobs").await, StatusCode::UNAUTHORIZED, "bearer").await;
    let wrong = t
        .client
        .get(t.url("/jobs"))
        .bearer_auth("guess")
        .send()
        .await
        .unwrap();
    assert_eq!(wrong.status(), StatusCode::UNAUTHORIZED);
    let ok = t
        .client
        .get(t.url("/jobs"))
        .bearer_auth("s3cret")
        .send()
        .await
        .unwrap();
    assert_eq!(ok.status(), StatusCode::OK);
    let r = t
        .client
        .post(t.url("/jobs"))
        .bearer_auth("s3cret")
        .json(&short_job())
        .send()
        .await
        .unwrap();
    let id = r.json::<Value>().await.unwrap()["id"].as_i64().unwrap();
    let base = format!("ws://{}/jobs/{id}/stream", t.server.addr);
    assert!(
        tokio_tungstenite::connect_async(base.clone())
            .await
            .is_err(),
        "no token, no stream"
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("{base}?token=s3cret"))
        .await
        .unwrap();
    let first = ws.next().await.unwrap().unwrap();
    assert!(first.to_text().unwrap().contains("\"status\""));
    assert_eq!(
        t.get("/openapi.json").await.status(),
        StatusCode::UNAUTHORIZED
    );
    t.server.stop().await;

    let open = spawn(0, ServiceConfig::default()).await;
    assert_eq!(
        open.get("/jobs").await.status(),
        StatusCode::OK,
        "no token configured: open"
    );
    open.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn envs_health_docs_and_openapi_are_served() {
    let t = spawn(0, ServiceConfig::default()).await;
    let envs: Vec<Value> = t.get("/envs").await.json().await.unwrap();
    let cartpole = envs.iter().find(|e| e["id"] == "CartPole-v1").unwrap();
    assert_eq!(cartpole["max_episode_steps"], 500);
    assert_eq!(cartpole["preset"]["n_steps"], 2048);
    assert_eq!(cartpole["options"], json!({}));
    let lander = envs.iter().find(|e| e["id"] == "LunarLander-v3").unwrap();
    assert_eq!(lander["max_episode_steps"], 1000);
    assert_eq!(
        lander["options"],
        json!({"continuous": false, "gravity": -10.0, "enable_wind": false,
               "wind_power": 15.0, "turbulence_power": 1.5})
    );
    let walker = envs.iter().find(|e| e["id"] == "BipedalWalker-v3").unwrap();
    assert_eq!(
        walker["observation_space"]["low"].as_array().unwrap().len(),
        24
    );
    let health: Value = t.get("/health").await.json().await.unwrap();
    assert_eq!(health["status"], "ok");
    let spec: Value = t.get("/openapi.json").await.json().await.unwrap();
    assert!(spec["openapi"].as_str().unwrap().starts_with("3.1"));
    assert!(spec["paths"]["/jobs/{id}/stream"].is_object());
    let docs = t.get("/docs/").await;
    assert_eq!(docs.status(), StatusCode::OK);
    assert!(
        docs.text().await.unwrap().contains("swagger"),
        "the docs UI is embedded"
    );
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_trainer_fails_ends_failed_with_the_message_and_the_server_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}/test.db", dir.path().display());
    // A job whose stored checkpoint is corrupt: resuming it must fail, not crash the worker.
    {
        let store = cp_ppo::store::Store::connect(&db).await.unwrap();
        let config = cp_ppo::agent::ConfigOverrides {
            env: Some("CartPole-v1".into()),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let job = store.create_job(&config, None, 10).await.unwrap().job;
        store
            .record_progress(
                job.id,
                &[],
                0.0,
                Some(cp_ppo::store::NewCheckpoint {
                    step: 2048,
                    eval_reward: None,
                    data: b"garbage",
                }),
            )
            .await
            .unwrap();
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

/// A job certifies its final checkpoint before it succeeds; `/predict` then serves that
/// certification, exactly at any alpha, and says so; an older checkpoint is certified on demand.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_certifies_its_final_checkpoint_and_predict_serves_it_at_any_alpha() {
    let t = spawn(1, ServiceConfig::default()).await;
    let mut body = short_job();
    body["certify_episodes"] = json!(300);
    body["certify_test_episodes"] = json!(200);
    let id = t.create(&body).await;
    let job = t
        .wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let certification = &job["certification"];
    assert_eq!(certification["status"], "succeeded", "{job}");
    assert_eq!(certification["checkpoint"], 4);
    assert_eq!(certification["at_job_end"], true);
    assert_eq!(certification["episodes"], 300);
    assert_eq!(certification["episodes_done"], 500);
    let level = &certification["certification"];
    assert_eq!(
        (level["n"].as_u64(), level["test_n"].as_u64()),
        (Some(300), Some(200))
    );
    let coverage = level["test_coverage"].as_f64().unwrap();
    let (low, high) = (
        level["test_coverage_low"].as_f64().unwrap(),
        level["test_coverage_high"].as_f64().unwrap(),
    );
    assert!(low <= coverage && coverage <= high, "{level}");
    assert!(level["env_steps"].as_u64().unwrap() >= 500);

    let state = json!([[0.0, 0.1, 0.02, -0.1]]);
    let at = |alpha: Option<f64>| {
        let mut request = json!({"job_id": id, "states": state});
        if let Some(alpha) = alpha {
            request["alpha"] = json!(alpha);
        }
        request
    };
    let default: Value = t.post("/predict", &at(None)).await.json().await.unwrap();
    let calibration = &default["calibration"];
    assert_eq!(calibration["kind"], "certified");
    assert_eq!(calibration["calibration_id"], certification["id"]);
    assert_eq!(calibration["q_hat"], level["q_hat"]);
    assert_eq!(calibration["test_coverage"], level["test_coverage"]);
    let wide: Value = t
        .post("/predict", &at(Some(0.02)))
        .await
        .json()
        .await
        .unwrap();
    let narrow: Value = t
        .post("/predict", &at(Some(0.5)))
        .await
        .json()
        .await
        .unwrap();
    let q = |v: &Value| v["calibration"]["q_hat"].as_f64().unwrap();
    assert!(q(&narrow) <= q(&default) && q(&default) <= q(&wide));
    assert_eq!(narrow["calibration"]["alpha"], 0.5);
    let width = |v: &Value| {
        let p = &v["predictions"][0];
        p["upper"].as_f64().unwrap() - p["lower"].as_f64().unwrap()
    };
    assert!(width(&narrow) <= width(&wide));
    // alpha below 1 / (n + 1): only the whole line is certain, so no finite interval.
    let tiny: Value = t
        .post("/predict", &at(Some(0.001)))
        .await
        .json()
        .await
        .unwrap();
    assert!(tiny["calibration"]["q_hat"].is_null() && tiny["predictions"][0]["lower"].is_null());
    for bad in [0.0, 1.0, -0.5] {
        assert_problem(
            t.post("/predict", &at(Some(bad))).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            "(0, 1)",
        )
        .await;
    }

    // An older checkpoint has no certification: the training window's q-hat, named so, and
    // no alpha but the job's.
    let older = json!({"job_id": id, "checkpoint": 1, "states": state});
    let r: Value = t.post("/predict", &older).await.json().await.unwrap();
    assert_eq!(r["calibration"]["kind"], "online", "{r}");
    let mut older_at = older.clone();
    older_at["alpha"] = json!(0.2);
    assert_problem(
        t.post("/predict", &older_at).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "certified",
    )
    .await;
    // Certified on demand, it serves as certified.
    let r = t
        .post(
            &format!("/jobs/{id}/calibrations"),
            &json!({"checkpoint": 1, "episodes": 200, "test_episodes": 50}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let queued: Value = r.json().await.unwrap();
    assert_eq!(
        (
            queued["checkpoint"].as_i64(),
            queued["at_job_end"].as_bool()
        ),
        (Some(1), Some(false))
    );
    let again = t
        .post(
            &format!("/jobs/{id}/calibrations"),
            &json!({"checkpoint": 1, "episodes": 200, "test_episodes": 50}),
        )
        .await;
    assert_eq!(
        again.status(),
        StatusCode::OK,
        "the same calibration, not a second"
    );
    assert_eq!(again.json::<Value>().await.unwrap()["id"], queued["id"]);
    let list = t
        .poll(
            &format!("/jobs/{id}/calibrations?alpha=0.2"),
            Duration::from_secs(30),
            |list| list["calibrations"][0]["status"] == "succeeded",
        )
        .await;
    let calibrations = list["calibrations"].as_array().unwrap();
    assert_eq!(
        calibrations.len(),
        2,
        "newest first: the on-demand one, then the job's"
    );
    assert_eq!(calibrations[0]["id"], queued["id"]);
    assert_eq!(calibrations[0]["at_alpha"]["alpha"], 0.2);
    assert!(calibrations[0]["at_alpha"]["q_hat"].is_number());
    let r: Value = t.post("/predict", &older_at).await.json().await.unwrap();
    assert_eq!(r["calibration"]["kind"], "certified", "{r}");
    assert_eq!(r["calibration"]["calibration_id"], queued["id"]);
    assert_eq!(r["calibration"]["n"], 200);
    // The job still shows the certification of its latest checkpoint.
    let job: Value = t.get(&format!("/jobs/{id}")).await.json().await.unwrap();
    assert_eq!(job["certification"]["id"], certification["id"]);
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_calibration_requests_are_problem_documents() {
    let t = spawn(1, ServiceConfig::default()).await;
    let mut body = short_job();
    body["certify_episodes"] = json!(0);
    let id = t.create(&body).await;
    let job = t
        .wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    assert!(
        job["certification"].is_null(),
        "certify_episodes = 0 skips it"
    );
    let path = format!("/jobs/{id}/calibrations");
    assert_problem(
        t.post("/jobs/4242/calibrations", &json!({})).await,
        StatusCode::NOT_FOUND,
        "4242",
    )
    .await;
    assert_problem(
        t.post(&path, &json!({"checkpoint": 99})).await,
        StatusCode::NOT_FOUND,
        "checkpoint 99",
    )
    .await;
    for (field, value) in [
        ("episodes", 0),
        ("episodes", 100_001),
        ("test_episodes", 100_001),
    ] {
        assert_problem(
            t.post(&path, &json!({ field: value })).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            field,
        )
        .await;
    }
    assert_problem(
        t.post(&path, &json!({"episodes": "many"})).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "episodes",
    )
    .await;
    assert_problem(
        t.get(&format!("{path}?alpha=1.5")).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "(0, 1)",
    )
    .await;
    let r: Value = t
        .post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 0.0, 0.0, 0.0]]}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        r["calibration"]["kind"], "online",
        "not certified: the window's q-hat"
    );
    // A job that cannot be certified (gamma = 1) is refused at creation.
    assert_problem(
        t.post("/jobs", &json!({"env": "Pendulum-v1", "gamma": 1.0}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "certify_episodes = 0",
    )
    .await;
    // A queued job has no checkpoint to certify yet.
    let idle = spawn(0, ServiceConfig::default()).await;
    let queued = idle.create(&short_job()).await;
    assert_problem(
        idle.post(&format!("/jobs/{queued}/calibrations"), &json!({}))
            .await,
        StatusCode::CONFLICT,
        "no checkpoint",
    )
    .await;
    idle.server.stop().await;
    t.server.stop().await;
}

/// A cancel reaches a job while it certifies its final checkpoint, as it does while it trains.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_is_cancelled_while_it_certifies_and_its_calibration_says_so() {
    let t = spawn(1, ServiceConfig::default()).await;
    let mut body = short_job();
    // Pendulum plays every episode to its 200-step limit: 100,000 episodes take minutes.
    body["env"] = json!("Pendulum-v1");
    body["certify_episodes"] = json!(100_000);
    let id = t.create(&body).await;
    let list = t
        .poll(
            &format!("/jobs/{id}/calibrations"),
            Duration::from_secs(60),
            |list| {
                let first = &list["calibrations"][0];
                first["status"] == "running" && first["episodes_done"].as_u64() > Some(0)
            },
        )
        .await;
    let certifying = &list["calibrations"][0];
    assert_eq!(certifying["at_job_end"], true);
    let job: Value = t.get(&format!("/jobs/{id}")).await.json().await.unwrap();
    assert_eq!(
        job["status"], "running",
        "a certifying job is still running"
    );
    let asked = Instant::now();
    let r = t.post(&format!("/jobs/{id}/cancel"), &json!({})).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    t.wait_for(id, Duration::from_secs(5), status_is("cancelled"))
        .await;
    assert!(
        asked.elapsed() < Duration::from_secs(2),
        "{:?}",
        asked.elapsed()
    );
    let list: Value = t
        .get(&format!("/jobs/{id}/calibrations"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(list["calibrations"][0]["status"], "cancelled");
    t.server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_path_an_unknown_route_and_a_wrong_method_are_problem_documents() {
    let t = spawn(0, ServiceConfig::default()).await;
    for path in [
        "/jobs/abc",
        "/jobs/1.5/metrics",
        "/jobs/abc/calibrations",
        "/jobs/1/checkpoints/x",
    ] {
        assert_problem(t.get(path).await, StatusCode::BAD_REQUEST, "").await;
    }
    assert_problem(t.get("/nope").await, StatusCode::NOT_FOUND, "/nope").await;
    let r = t.client.delete(t.url("/jobs")).send().await.unwrap();
    assert_problem(r, StatusCode::METHOD_NOT_ALLOWED, "DELETE").await;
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

/// A foreign web page cannot drive a local server: its POSTs and WebSocket are refused by
/// Origin, a rebound name by Host; curl-like clients (no Origin) and the server's own pages pass.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_foreign_origin_and_a_rebound_host_are_refused() {
    let t = spawn(0, ServiceConfig::default()).await;
    let own = t.base.clone();
    let post = |origin: &str| {
        t.client
            .post(t.url("/jobs"))
            .header("origin", origin)
            .json(&short_job())
            .send()
    };
    assert_problem(
        post("https://evil.example").await.unwrap(),
        StatusCode::FORBIDDEN,
        "evil.example",
    )
    .await;
    assert_eq!(post(&own).await.unwrap().status(), StatusCode::CREATED);
    let list: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(
        list["meta"]["total"], 1,
        "only the same-origin POST created a job"
    );

    let id = list["jobs"][0]["id"].as_i64().unwrap();
    let url = format!("ws://{}/jobs/{id}/stream", t.server.addr);
    let mut request =
        tokio_tungstenite::tungstenite::client::IntoClientRequest::into_client_request(
            url.as_str(),
        )
        .unwrap();
    request
        .headers_mut()
        .insert("origin", "https://evil.example".parse().unwrap());
    match tokio_tungstenite::connect_async(request).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            assert_eq!(response.status(), StatusCode::FORBIDDEN)
        }
        other => panic!("a foreign page's WebSocket was not refused: {other:?}"),
    }

    let rebound = t
        .client
        .get(t.url("/jobs"))
        .header("host", format!("rebind.example:{}", t.server.addr.port()))
        .send()
        .await
        .unwrap();
    assert_problem(rebound, StatusCode::FORBIDDEN, "rebind.example").await;
    let allowed = spawn(
        0,
        ServiceConfig {
            allowed_origins: vec!["https://lab.example".into()],
            ..Default::default()
        },
    )
    .await;
    let r = allowed
        .client
        .post(allowed.url("/jobs"))
        .header("origin", "https://lab.example")
        .json(&short_job())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    allowed.server.stop().await;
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

/// A batch too costly for the model's size is refused by its work (states x parameters), and a
/// batch large enough to leave the async threads (1024 states) answers every state.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn predict_batches_are_bounded_by_their_work() {
    let states: Vec<Value> = (0..1024)
        .map(|i| json!([0.01 * (i % 7) as f64, 0.0, 0.02, -0.1]))
        .collect();
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let r = t
        .post("/predict", &json!({"job_id": id, "states": states}))
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["predictions"].as_array().unwrap().len(), 1024);
    t.server.stop().await;

    let small = spawn(
        1,
        ServiceConfig {
            max_predict_work: 1_000_000,
            ..Default::default()
        },
    )
    .await;
    let small_id = small.create(&short_job()).await;
    small
        .wait_for(small_id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let r = small
        .post("/predict", &json!({"job_id": small_id, "states": states}))
        .await;
    assert_problem(r, StatusCode::UNPROCESSABLE_ENTITY, "send fewer states").await;
    small.server.stop().await;
}
