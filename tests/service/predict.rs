//! `/predict`: intervals around the value, and what a bad request is told.

use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::Duration;

use super::support::*;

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

/// `alphas` asks for several levels at once: each is the interval `alpha` alone would serve,
/// and a rate below 1/(n + 1) is an unbounded interval, not an error.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn several_levels_at_once_are_each_the_level_alone_and_a_tiny_alpha_is_unbounded() {
    let t = spawn(1, ServiceConfig::default()).await;
    let mut job = short_job();
    job["certify_episodes"] = json!(40);
    job["certify_test_episodes"] = json!(20);
    let id = t.create(&job).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let states = json!([[0.0, 0.1, 0.02, -0.1], [0.5, 0.0, -0.1, 0.3]]);
    // 1 / (40 + 1) is about 0.024: at 0.01 the calibration cannot bound the interval.
    let alphas = [0.05, 0.2, 0.01];
    let r = t
        .post(
            "/predict",
            &json!({"job_id": id, "states": states, "alphas": alphas}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    let body: Value = r.json().await.unwrap();
    let levels = body["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    assert!(levels[0]["q_hat"].as_f64().unwrap() >= levels[1]["q_hat"].as_f64().unwrap());
    assert!(levels[2]["q_hat"].is_null(), "{}", levels[2]);
    // Given this calibration of 40 episodes, the 95%-confidence coverage sits below 1 - alpha.
    let conditional = levels[0]["coverage_at_95_confidence"].as_f64().unwrap();
    assert!(conditional > 0.8 && conditional < 0.95, "{}", levels[0]);
    assert!(levels[2]["coverage_at_95_confidence"].is_null());
    assert_eq!(
        body["calibration"]["alpha"], 0.1,
        "the primary interval is the job's"
    );
    for (i, &alpha) in alphas.iter().enumerate() {
        assert_eq!(levels[i]["alpha"], alpha);
        let alone: Value = t
            .post(
                "/predict",
                &json!({"job_id": id, "states": states, "alpha": alpha}),
            )
            .await
            .json()
            .await
            .unwrap();
        for (p, single) in body["predictions"]
            .as_array()
            .unwrap()
            .iter()
            .zip(alone["predictions"].as_array().unwrap())
        {
            let interval = &p["intervals"][i];
            assert_eq!(interval["alpha"], alpha);
            assert_eq!(interval["lower"], single["lower"], "{alpha}");
            assert_eq!(interval["upper"], single["upper"], "{alpha}");
            assert_eq!(interval["unbounded"], single["lower"].is_null());
        }
    }
    assert_eq!(body["predictions"][0]["intervals"][2]["unbounded"], true);
    // The job's certification shows its coverage by bins of sigma, of the step and of each of
    // CartPole's four state features, every test state in one bin of each, no value in two.
    let job: Value = t.get(&format!("/jobs/{id}")).await.json().await.unwrap();
    let conditional = &job["certification"]["certification"]["conditional"];
    let features = conditional["by_feature"].as_array().unwrap();
    assert_eq!(features.len(), 4, "{conditional}");
    let binnings = [&conditional["by_sigma"], &conditional["by_step"]]
        .into_iter()
        .chain(features.iter().map(|f| &f["bins"]));
    for bins in binnings {
        let bins = bins.as_array().unwrap();
        assert!((1..=10).contains(&bins.len()), "{conditional}");
        let n: u64 = bins.iter().map(|b| b["n"].as_u64().unwrap()).sum();
        assert_eq!(n, 20, "every test state in one bin");
        for pair in bins.windows(2) {
            assert!(
                pair[0]["high"].as_f64() < pair[1]["low"].as_f64(),
                "{pair:?}"
            );
        }
        for bin in bins {
            let p = bin["p_below_target_holm"].as_f64().unwrap();
            assert!(
                bin["p_below_target"].as_f64().unwrap() <= p && p <= 1.0,
                "{bin}"
            );
        }
    }
    assert!(conditional["worst"]["coverage"].as_f64().unwrap() <= 1.0);
    assert!(conditional["undercovered_bins"].as_u64().is_some());
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "states": states, "alphas": [0.1, 1.5]}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "alpha 1.5 is outside",
    )
    .await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": id, "states": states, "alphas": []}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "alphas holds 0 rates",
    )
    .await;
    // Without a certification there is nothing to serve other levels from.
    let mut uncertified = short_job();
    uncertified["certify_episodes"] = json!(0);
    let other = t.create(&uncertified).await;
    t.wait_for(other, Duration::from_secs(60), status_is("succeeded"))
        .await;
    assert_problem(
        t.post(
            "/predict",
            &json!({"job_id": other, "states": states, "alphas": [0.1]}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "certify it with POST /jobs/{id}/calibrations",
    )
    .await;
}
