//! Monitoring a named model in use: realized returns fed back for its predictions keep its
//! certification's live coverage and test martingale. Returns drawn in the certified world
//! raise no alarm; returns drawn under another gravity raise it, and a recalibration starts the
//! monitoring again. Fixed seeds: the same job and the same episodes every run; the p-values'
//! tie-breaks are drawn from each prediction's random id, so the martingale's value moves a
//! little from run to run, not its verdict (the margins are wide: see the asserts).

use cp_ppo::agent::certify::{CertifiedPolicy, FrozenPolicy};
use cp_ppo::agent::checkpoint::Checkpoint;
use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::Duration;

use super::support::*;

/// A second of Pendulum CP-PPO (a critic good enough for the dynamics to show in its
/// errors), certified on 300 episodes and tested on 100.
fn pendulum_job() -> Value {
    json!({"env": "Pendulum-v1", "total_steps": 16384, "n_steps": 256, "n_epochs": 4,
           "n_min": 50, "n_update": 2, "n_evaluations": 2, "eval_episodes": 2, "seed": 11,
           "certify_episodes": 300, "certify_test_episodes": 100})
}

/// Predicts each drawn state through the model, feeds its realized return back, and answers
/// the monitor after the last batch.
async fn feed_back(t: &TestServer, draws: &[(Vec<f32>, f64)]) -> Value {
    let mut monitor = Value::Null;
    for batch in draws.chunks(100) {
        let states: Vec<&Vec<f32>> = batch.iter().map(|(s, _)| s).collect();
        let answer: Value = t
            .post("/predict", &json!({"model": "pendulum", "states": states}))
            .await
            .json()
            .await
            .unwrap();
        let feedback: Vec<Value> = answer["predictions"]
            .as_array()
            .unwrap()
            .iter()
            .zip(batch)
            .map(|(p, (_, g))| json!({"prediction_id": p["prediction_id"], "realized_return": g}))
            .collect();
        let r = t
            .post("/predictions/feedback", &json!({"feedback": feedback}))
            .await;
        assert_eq!(r.status(), StatusCode::OK);
        let taken: Value = r.json().await.unwrap();
        assert_eq!(taken["accepted"], batch.len());
        monitor = taken["monitors"][0].clone();
    }
    monitor
}

impl TestServer {
    async fn poll_predict_until_calibration(&self, calibration: i64) {
        let start = std::time::Instant::now();
        loop {
            let answer: Value = self
                .post(
                    "/predict",
                    &json!({"model": "pendulum", "states": [[1.0, 0.0, 0.0]]}),
                )
                .await
                .json()
                .await
                .unwrap();
            if answer["calibration"]["calibration_id"] == calibration {
                return;
            }
            assert!(start.elapsed() < Duration::from_secs(5), "{answer}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn feedback_from_a_drifted_world_raises_the_alarm_and_the_certified_world_does_not() {
    let t = spawn(1, ServiceConfig::default()).await;
    let job = t.create(&pendulum_job()).await;
    t.wait_for(job, Duration::from_secs(120), status_is("succeeded"))
        .await;
    t.post("/models", &json!({"name": "pendulum"})).await;
    let version: Value = t
        .post("/models/pendulum/versions", &json!({"job_id": job}))
        .await
        .json()
        .await
        .unwrap();
    let first_calibration = version["certified"][0]["calibration_id"].as_i64().unwrap();
    let bytes = t
        .get(&format!(
            "/jobs/{job}/checkpoints/{}",
            version["checkpoint"]
        ))
        .await
        .bytes()
        .await
        .unwrap();
    let policy = FrozenPolicy::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap()).unwrap();

    // The certified world, on episodes the certification did not play (its seed is the job's).
    let same = policy
        .realized_returns(None, 300, 1_000_003, CertifiedPolicy::Sampled)
        .unwrap();
    let monitor = feed_back(&t, &same).await;
    assert_eq!(monitor["calibration_id"], first_calibration);
    assert_eq!(monitor["n"], 300);
    assert_eq!(monitor["alarm"], false, "{monitor}");
    let listed: Value = t.get("/models").await.json().await.unwrap();
    assert_eq!(listed["models"][0]["alarm"], false, "{listed}");
    let (low, high) = (
        monitor["coverage_low"].as_f64().unwrap(),
        monitor["coverage_high"].as_f64().unwrap(),
    );
    // Given one calibration draw the coverage spreads around 1 - alpha (Beta(k, n + 1 - k):
    // about 0.017 at n = 300): not shown below the target, nor far above it.
    assert!(
        high >= 0.9 && low <= 0.95,
        "coverage at alpha 0.1 holds: {monitor}"
    );

    // A feedback posted again counts once; a damaged id is refused and nothing is taken.
    let answer: Value = t
        .post(
            "/predict",
            &json!({"model": "pendulum", "states": [same[0].0]}),
        )
        .await
        .json()
        .await
        .unwrap();
    let id = answer["predictions"][0]["prediction_id"]
        .as_str()
        .unwrap()
        .to_owned();
    let once = json!({"feedback": [{"prediction_id": id, "realized_return": same[0].1}]});
    let first: Value = t
        .post("/predictions/feedback", &once)
        .await
        .json()
        .await
        .unwrap();
    let again: Value = t
        .post("/predictions/feedback", &once)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        (first["accepted"].as_u64(), again["accepted"].as_u64()),
        (Some(1), Some(0))
    );
    assert_eq!(again["duplicates"], 1);
    assert_eq!(again["monitors"][0]["n"], 301);
    for (body, says) in [
        (
            json!({"feedback": [{"prediction_id": "x", "realized_return": 1.0}]}),
            "is not one /predict gave",
        ),
        (
            json!({"feedback": [{"prediction_id": format!("{id}A"), "realized_return": 1.0}]}),
            "is not one /predict gave",
        ),
        (json!({"feedback": []}), "allowed: 1 to 1000"),
    ] {
        assert_problem(
            t.post("/predictions/feedback", &body).await,
            StatusCode::UNPROCESSABLE_ENTITY,
            says,
        )
        .await;
    }
    let model: Value = t.get("/models/pendulum").await.json().await.unwrap();
    assert_eq!(model["versions"][0]["certified"][0]["monitoring"]["n"], 301);

    // Recalibrated, the version serves a new certification, and its monitoring starts again.
    let r = t
        .post(
            "/models/pendulum/recalibrate",
            &json!({"version": 1, "seed": 7}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let calibration: Value = r.json().await.unwrap();
    let second_calibration = calibration["id"].as_i64().unwrap();
    assert_ne!(second_calibration, first_calibration);
    let model = t
        .poll("/models/pendulum", Duration::from_secs(120), |m| {
            m["versions"][0]["certified"][0]["calibration_id"] == second_calibration
        })
        .await;
    assert_eq!(model["versions"][0]["certified"][0]["monitoring"]["n"], 0);
    assert_eq!(
        model["versions"][0]["certified"][0]["monitoring"]["martingale"],
        1.0
    );

    // Half the gravity: the returns are not the certified world's.
    let weaker = json!({"g": 5.0});
    let drifted = policy
        .realized_returns(weaker.as_object(), 300, 2_000_003, CertifiedPolicy::Sampled)
        .unwrap();
    // The certification /predict serves moves to the new one within a quarter of a second.
    t.poll_predict_until_calibration(second_calibration).await;
    // The model's stream, followed from before the drift: it shows the alarm when it comes.
    let url = format!("{}/models/pendulum/stream", t.base.replace("http", "ws"));
    let (mut socket, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    let monitor = feed_back(&t, &drifted).await;
    let alarmed = tokio::time::timeout(Duration::from_secs(10), async {
        use futures_util::StreamExt;
        while let Some(message) = socket.next().await {
            if let tokio_tungstenite::tungstenite::Message::Text(text) = message.unwrap() {
                let model: Value = serde_json::from_str(&text).unwrap();
                if model["versions"][0]["certified"][0]["monitoring"]["alarm"] == true {
                    return model;
                }
            }
        }
        panic!("the stream ended without the alarm");
    })
    .await
    .expect("the stream shows the alarm within a few seconds");
    assert_eq!(alarmed["name"], "pendulum");
    assert_eq!(
        alarmed["alarm"], true,
        "the model says so beside its version"
    );
    assert_eq!(monitor["calibration_id"], second_calibration);
    assert_eq!(monitor["alarm"], true, "{monitor}");
    assert!(monitor["alarm_at"].as_i64().unwrap() <= 100, "{monitor}");
    assert!(
        monitor["coverage_high"].as_f64().unwrap() < 0.9,
        "{monitor}"
    );
    let model: Value = t.get("/models/pendulum").await.json().await.unwrap();
    assert_eq!(
        model["versions"][0]["certified"][0]["monitoring"]["alarm"],
        true
    );
    assert_eq!(model["alarm"], true);
    // The list marks it too, without reading the model's versions.
    let listed: Value = t.get("/models").await.json().await.unwrap();
    assert_eq!(listed["models"][0]["name"], "pendulum");
    assert_eq!(listed["models"][0]["alarm"], true, "{listed}");
    // Certified again, the version is served by a calibration without an alarm: the mark goes.
    let r = t
        .post(
            "/models/pendulum/recalibrate",
            &json!({"version": 1, "seed": 8}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let third_calibration = r.json::<Value>().await.unwrap()["id"].clone();
    t.poll("/models/pendulum", Duration::from_secs(120), |m| {
        m["versions"][0]["certified"][0]["calibration_id"] == third_calibration
    })
    .await;
    let listed: Value = t.get("/models").await.json().await.unwrap();
    assert_eq!(listed["models"][0]["alarm"], false, "{listed}");
    t.server.stop().await;
}
