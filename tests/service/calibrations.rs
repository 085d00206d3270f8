//! Certified calibrations: a job's own, those asked for, and their cancel.

use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

use super::support::*;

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

/// `certify_greedy`: the job certifies its sampled policy, then its greedy one, and succeeds
/// after both; `/predict` serves each policy its own.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_that_asks_certifies_both_policies_before_it_succeeds() {
    let t = spawn(1, ServiceConfig::default()).await;
    let mut body = short_job();
    body["certify_episodes"] = json!(100);
    body["certify_test_episodes"] = json!(50);
    body["certify_greedy"] = json!(true);
    let id = t.create(&body).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let list: Value = t
        .get(&format!("/jobs/{id}/calibrations"))
        .await
        .json()
        .await
        .unwrap();
    let calibrations = list["calibrations"].as_array().unwrap();
    assert_eq!(calibrations.len(), 2, "{list}");
    // Newest first: the greedy one ran last.
    for (calibration, policy) in calibrations.iter().zip(["greedy", "sampled"]) {
        assert_eq!(calibration["policy"], policy);
        assert_eq!(calibration["status"], "succeeded");
        assert_eq!(calibration["at_job_end"], true);
        assert_eq!(calibration["checkpoint"], 4);
    }
    let state = json!([[0.0, 0.1, 0.02, -0.1]]);
    for (policy, calibration) in [("greedy", &calibrations[0]), ("sampled", &calibrations[1])] {
        let answer: Value = t
            .post(
                "/predict",
                &json!({"job_id": id, "policy": policy, "states": state}),
            )
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(answer["calibration"]["kind"], "certified");
        assert_eq!(answer["calibration"]["calibration_id"], calibration["id"]);
    }
}

/// A Mondrian certification: each sigma bin gets its own q-hat and its own test coverage, and
/// `/predict` builds each state's interval from its group's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mondrian_certification_serves_each_state_its_groups_interval() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let asked =
        json!({"episodes": 600, "test_episodes": 600, "groups": {"by": "sigma", "bins": 3}});
    let r = t.post(&format!("/jobs/{id}/calibrations"), &asked).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let calibration: Value = r.json().await.unwrap();
    assert_eq!(calibration["groups"], json!({"by": "sigma", "bins": 3}));
    let list = t
        .poll(
            &format!("/jobs/{id}/calibrations"),
            Duration::from_secs(60),
            |list| list["calibrations"][0]["status"] == "succeeded",
        )
        .await;
    let groups = list["calibrations"][0]["certification"]["groups"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(groups.len(), 3);
    // 480 calibrating states (the first fifth set the edges) over the groups; each group's
    // held-out coverage is not shown below 1 - alpha.
    assert_eq!(
        groups.iter().map(|g| g["n"].as_u64().unwrap()).sum::<u64>(),
        480
    );
    for group in &groups {
        assert!(
            group["test_coverage_high"].as_f64().unwrap() >= 0.9,
            "{group}"
        );
    }
    assert_eq!(groups[0]["low"], Value::Null);
    assert_eq!(groups[0]["high"], groups[1]["low"]);
    // The same checkpoint's newest certification serves: the Mondrian one.
    let states = json!([
        [0.0, 0.1, 0.02, -0.1],
        [0.5, 0.0, -0.1, 0.3],
        [0.0, 1.5, 0.2, -1.5]
    ]);
    let start = Instant::now();
    let answer = loop {
        let answer: Value = t
            .post("/predict", &json!({"job_id": id, "states": states}))
            .await
            .json()
            .await
            .unwrap();
        if answer["calibration"]["calibration_id"] == calibration["id"] {
            break answer;
        }
        assert!(start.elapsed() < Duration::from_secs(5), "{answer}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert!(answer["calibration"]["q_hat"].is_null(), "no one q-hat");
    let served = answer["calibration"]["groups"].as_array().unwrap();
    for p in answer["predictions"].as_array().unwrap() {
        let group = p["group"].as_u64().unwrap() as usize;
        let q = served[group]["q_hat"].as_f64().unwrap();
        let sigma = p["sigma"].as_f64().unwrap();
        let low = served[group]["low"].as_f64().unwrap_or(f64::NEG_INFINITY);
        let high = served[group]["high"].as_f64().unwrap_or(f64::INFINITY);
        assert!(low <= sigma && sigma < high, "{p} in {}", served[group]);
        let width = p["upper"].as_f64().unwrap() - p["lower"].as_f64().unwrap();
        assert!(
            (width - 2.0 * q * sigma).abs() < 1e-6 * (1.0 + width),
            "{p}"
        );
    }
    assert_problem(
        t.post(
            &format!("/jobs/{id}/calibrations"),
            &json!({"groups": {"by": "sigma", "bins": 30}}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "groups.bins",
    )
    .await;
}

/// The constant score serves intervals of one width whatever sigma(s); the refit one
/// q (a + b sigma(s)) with the a and b it reports; `auto` chooses between the scores on a third
/// of the calibration episodes and says what each would have cost.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_certification_serves_the_score_it_was_asked_for() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    t.wait_for(id, Duration::from_secs(60), status_is("succeeded"))
        .await;
    let states = json!([[0.0, 0.1, 0.02, -0.1], [0.5, 0.0, -0.1, 0.3]]);
    for score in ["constant", "refit", "auto"] {
        let asked = json!({"episodes": 600, "test_episodes": 300, "score": score});
        let r = t.post(&format!("/jobs/{id}/calibrations"), &asked).await;
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let calibration: Value = r.json().await.unwrap();
        assert_eq!(calibration["score"], score);
        let list = t
            .poll(
                &format!("/jobs/{id}/calibrations"),
                Duration::from_secs(60),
                |list| list["calibrations"][0]["status"] == "succeeded",
            )
            .await;
        let summary = &list["calibrations"][0]["certification"];
        let start = Instant::now();
        let answer = loop {
            let answer: Value = t
                .post(
                    "/predict",
                    &json!({"job_id": id, "states": states, "alphas": [0.2]}),
                )
                .await
                .json()
                .await
                .unwrap();
            if answer["calibration"]["calibration_id"] == calibration["id"] {
                break answer;
            }
            assert!(start.elapsed() < Duration::from_secs(5), "{answer}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        };
        let q = answer["calibration"]["q_hat"].as_f64().unwrap();
        let widths: Vec<f64> = answer["predictions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["upper"].as_f64().unwrap() - p["lower"].as_f64().unwrap())
            .collect();
        if score == "constant" {
            for w in &widths {
                assert!(
                    (w - 2.0 * q).abs() < 1e-9 * (1.0 + w),
                    "{w} against 2 q = {}",
                    2.0 * q
                );
            }
            assert!(summary.get("score").is_none());
        } else {
            let report = &summary["score"];
            assert_eq!(report["selection_episodes"], 200, "{report}");
            assert_eq!(summary["n"], 400, "the other two thirds calibrate");
            let chosen = report["chosen"].as_str().unwrap();
            assert!(["sigma", "constant", "refit"].contains(&chosen), "{report}");
            for width in ["sigma_width", "constant_width", "refit_width"] {
                assert!(report[width].is_f64(), "{report}");
            }
            if chosen == "refit" {
                // Each interval is 2 q (a + b sigma(s)), sigma(s) as /predict reports it.
                let scale = &report["scale"];
                let (a, b) = (
                    scale["intercept"].as_f64().unwrap(),
                    scale["slope"].as_f64().unwrap(),
                );
                for (w, p) in widths.iter().zip(answer["predictions"].as_array().unwrap()) {
                    let sigma = p["sigma"].as_f64().unwrap();
                    let expected = 2.0 * q * (a + b * sigma);
                    assert!((w - expected).abs() < 1e-9 * (1.0 + w), "{w} {expected}");
                }
            }
        }
    }
}
