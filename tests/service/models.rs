//! `/models`: names, versions that pin checkpoints, aliases that move, and `/predict` by model.

use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::Duration;

use super::support::*;

const STATE: [f64; 4] = [0.0, 0.1, 0.02, -0.1];

/// What `/predict` says answered a request for `model`: the body's model, job and checkpoint,
/// and the Served-By header.
async fn served(t: &TestServer, model: &str) -> (Value, String) {
    let r = t
        .post("/predict", &json!({"model": model, "states": [STATE]}))
        .await;
    assert_eq!(r.status(), StatusCode::OK, "{model}");
    let header = r.headers()["served-by"].to_str().unwrap().to_owned();
    (r.json().await.unwrap(), header)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_model_serves_its_versions_by_number_alias_and_newest() {
    let t = spawn(1, ServiceConfig::default()).await;
    let job = t.create(&short_job()).await;
    t.wait_for(job, Duration::from_secs(60), status_is("succeeded"))
        .await;

    let r = t
        .post(
            "/models",
            &json!({"name": "cartpole", "description": "balances"}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    assert_eq!(r.headers()["location"], "/models/cartpole");
    assert_problem(
        t.post("/models", &json!({"name": "cartpole"})).await,
        StatusCode::CONFLICT,
        "exists",
    )
    .await;
    assert_problem(
        t.post("/models", &json!({"name": "cart@pole"})).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "not allowed",
    )
    .await;

    // Version 1: the job's first checkpoint; version 2: its latest (4).
    let v1: Value = t
        .post(
            "/models/cartpole/versions",
            &json!({"job_id": job, "checkpoint": 1}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        (v1["version"].as_i64(), v1["checkpoint"].as_i64()),
        (Some(1), Some(1))
    );
    let r = t
        .post("/models/cartpole/versions", &json!({"job_id": job}))
        .await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let v2: Value = r.json().await.unwrap();
    assert_eq!(
        (v2["version"].as_i64(), v2["checkpoint"].as_i64()),
        (Some(2), Some(4))
    );
    assert_eq!(
        v2["certified"][0]["policy"], "sampled",
        "the job certified its final checkpoint: {v2}"
    );
    assert!(v2["certified"][0]["calibration_id"].is_i64());
    assert_problem(
        t.post(
            "/models/cartpole/versions",
            &json!({"job_id": job, "checkpoint": 99}),
        )
        .await,
        StatusCode::NOT_FOUND,
        "no checkpoint 99",
    )
    .await;
    assert_problem(
        t.post("/models/nothing/versions", &json!({"job_id": job}))
            .await,
        StatusCode::NOT_FOUND,
        "model nothing does not exist",
    )
    .await;

    let r = t
        .put("/models/cartpole/aliases/champion", &json!({"version": 1}))
        .await;
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(
        r.json::<Value>().await.unwrap(),
        json!({"alias": "champion", "version": 1, "previous": null})
    );
    assert_problem(
        t.put("/models/cartpole/aliases/champion", &json!({"version": 9}))
            .await,
        StatusCode::NOT_FOUND,
        "no version 9",
    )
    .await;
    assert_problem(
        t.put("/models/cartpole/aliases/3", &json!({"version": 1}))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "starting with a letter",
    )
    .await;

    // The newest version, a number, an alias: each names what answered, in the body and the
    // header; the intervals are the checkpoint's certified ones.
    let (newest, header) = served(&t, "cartpole").await;
    assert_eq!(
        newest["model"],
        json!({"name": "cartpole", "version": 2, "alias": null})
    );
    assert_eq!(
        (newest["job_id"].as_i64(), newest["checkpoint"].as_i64()),
        (Some(job), Some(4))
    );
    assert_eq!(newest["calibration"]["kind"], "certified");
    let calibration = newest["calibration"]["calibration_id"].as_i64().unwrap();
    assert_eq!(
        header,
        format!(
            "model=\"cartpole\", version=2, job={job}, checkpoint=4, calibration={calibration}, \
             policy=sampled"
        )
    );
    let by_job: Value = t
        .post("/predict", &json!({"job_id": job, "states": [STATE]}))
        .await
        .json()
        .await
        .unwrap();
    let without_id = |answer: &Value| {
        let mut prediction = answer["predictions"][0].clone();
        assert!(prediction["prediction_id"].is_string(), "{prediction}");
        prediction.as_object_mut().unwrap().remove("prediction_id");
        prediction
    };
    assert_eq!(
        without_id(&by_job),
        without_id(&newest),
        "the same checkpoint's answer"
    );
    assert_ne!(
        by_job["predictions"][0]["prediction_id"], newest["predictions"][0]["prediction_id"],
        "every prediction has an id of its own"
    );
    assert!(by_job.get("model").is_none());
    let (numbered, _) = served(&t, "cartpole/1").await;
    assert_eq!(numbered["checkpoint"], 1);
    let (champion, header) = served(&t, "cartpole@champion").await;
    assert_eq!(champion["model"]["alias"], "champion");
    assert_eq!(champion["checkpoint"], 1);
    assert_eq!(
        champion["calibration"]["kind"], "online",
        "checkpoint 1 is not certified"
    );
    assert_eq!(
        header,
        format!("model=\"cartpole\", version=1, job={job}, checkpoint=1, policy=sampled")
    );

    // A moved alias serves its new version within a quarter of a second.
    t.put("/models/cartpole/aliases/champion", &json!({"version": 2}))
        .await;
    let start = std::time::Instant::now();
    loop {
        let (champion, _) = served(&t, "cartpole@champion").await;
        if champion["checkpoint"] == 4 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the alias never moved"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    for (body, status, says) in [
        (
            json!({"model": "cartpole/7", "states": [STATE]}),
            StatusCode::NOT_FOUND,
            "version 7 of model cartpole does not exist",
        ),
        (
            json!({"model": "cartpole@staging", "states": [STATE]}),
            StatusCode::NOT_FOUND,
            "alias staging of model cartpole",
        ),
        (
            json!({"model": "nothing", "states": [STATE]}),
            StatusCode::NOT_FOUND,
            "model nothing (its newest version) does not exist",
        ),
        (
            json!({"model": "cartpole", "job_id": job, "states": [STATE]}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "not both",
        ),
        (
            json!({"states": [STATE]}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "give job_id",
        ),
        (
            json!({"model": "cartpole", "checkpoint": 1, "states": [STATE]}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "goes with job_id",
        ),
        (
            json!({"model": "cartpole/x", "states": [STATE]}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "version number",
        ),
    ] {
        assert_problem(t.post("/predict", &body).await, status, says).await;
    }

    let model: Value = t.get("/models/cartpole").await.json().await.unwrap();
    assert_eq!(model["description"], "balances");
    assert_eq!(model["aliases"][0]["alias"], "champion");
    assert_eq!(model["aliases"][0]["version"], 2);
    assert_eq!(model["versions"][1]["aliases"], json!(["champion"]));
    assert_eq!(
        model["versions"][1]["certified"][0]["calibration_id"],
        calibration
    );
    assert_eq!(model["versions"][0]["certified"], json!([]));

    // The greedy policy: no interval until it is certified, then its own, at several levels.
    let greedy = json!({"model": "cartpole@champion", "policy": "greedy", "states": [STATE]});
    let answer: Value = t.post("/predict", &greedy).await.json().await.unwrap();
    assert_eq!(answer["policy"], "greedy");
    assert_eq!(answer["calibration"]["kind"], "none", "{answer}");
    assert!(answer["predictions"][0]["lower"].is_null());
    assert_problem(
        t.post(
            "/predict",
            &json!({"model": "cartpole", "policy": "greedy", "alpha": 0.2, "states": [STATE]}),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "none of the greedy policy",
    )
    .await;
    let r = t
        .post(
            "/models/cartpole/recalibrate",
            &json!({"version": "champion", "policy": "greedy", "episodes": 200, "test_episodes": 100}),
        )
        .await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let record: Value = r.json().await.unwrap();
    assert_eq!(record["policy"], "greedy");
    let model = t
        .poll("/models/cartpole", Duration::from_secs(60), |m| {
            m["versions"][1]["certified"].as_array().unwrap().len() == 2
        })
        .await;
    let greedy_calibration = &model["versions"][1]["certified"][1];
    assert_eq!(greedy_calibration["policy"], "greedy");
    assert_eq!(greedy_calibration["calibration_id"], record["id"]);
    let start = std::time::Instant::now();
    let answer = loop {
        let body = json!({"model": "cartpole@champion", "policy": "greedy", "states": [STATE],
                          "alphas": [0.05, 0.2]});
        let answer: Value = t.post("/predict", &body).await.json().await.unwrap();
        if answer["calibration"]["kind"] == "certified" {
            break answer;
        }
        assert!(start.elapsed() < Duration::from_secs(5), "{answer}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(answer["calibration"]["calibration_id"], record["id"]);
    assert_eq!(answer["levels"][0]["calibration_id"], record["id"]);
    let intervals = &answer["predictions"][0]["intervals"];
    assert!(intervals[0]["lower"].as_f64() <= intervals[1]["lower"].as_f64());
    assert!(intervals[1]["upper"].as_f64() <= intervals[0]["upper"].as_f64());
    let sampled: Value = t
        .post(
            "/predict",
            &json!({"model": "cartpole@champion", "states": [STATE]}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(
        sampled["calibration"]["calibration_id"], calibration,
        "each policy its own"
    );
    let list: Value = t.get("/models").await.json().await.unwrap();
    assert_eq!(list["models"][0]["name"], "cartpole");

    // The job's checkpoints are held: its delete is refused until the versions go.
    assert_problem(
        t.delete(&format!("/jobs/{job}")).await,
        StatusCode::CONFLICT,
        "version 1 of model cartpole, version 2 of model cartpole",
    )
    .await;
    assert_problem(
        t.delete("/models/cartpole/versions/2").await,
        StatusCode::CONFLICT,
        "champion points at",
    )
    .await;
    assert_eq!(
        t.delete("/models/cartpole/aliases/champion").await.status(),
        StatusCode::NO_CONTENT
    );
    assert_eq!(
        t.delete("/models/cartpole/versions/2").await.status(),
        StatusCode::NO_CONTENT
    );
    assert_eq!(
        t.delete("/models/cartpole").await.status(),
        StatusCode::NO_CONTENT
    );
    assert_problem(
        t.get("/models/cartpole").await,
        StatusCode::NOT_FOUND,
        "does not exist",
    )
    .await;
    assert_eq!(
        t.delete(&format!("/jobs/{job}")).await.status(),
        StatusCode::NO_CONTENT
    );
    t.server.stop().await;
}
