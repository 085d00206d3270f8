//! What every route shares: problem documents, the token, Origin and Host, docs and health.

use cp_ppo::service::ServiceConfig;
use futures_util::StreamExt;
use reqwest::StatusCode;
use serde_json::{Value, json};

use super::support::*;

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

/// A body is judged alike under every JSON content type: plain `application/json` takes the
/// fast parse, the others axum's extractor, and a bad body's message names the bad field in
/// either.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_is_judged_alike_under_every_json_content_type() {
    let t = spawn(0, ServiceConfig::default()).await;
    for (body, status, says) in [
        (
            r#"{"env": "CartPole-v1", "n_cal": "many"}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            "n_cal: invalid type",
        ),
        (
            r#"{"env": "CartPole-v1", "colour": 1}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            "colour: unknown field",
        ),
        (r#"{"env": "CartPole-v1""#, StatusCode::BAD_REQUEST, "EOF"),
    ] {
        let mut problems = Vec::new();
        for content_type in [
            "application/json",
            "application/json; charset=utf-8",
            "application/problem+json",
        ] {
            let send = || {
                t.client
                    .post(t.url("/jobs"))
                    .header("content-type", content_type)
                    .body(body)
                    .send()
            };
            assert_problem(send().await.unwrap(), status, says).await;
            problems.push(send().await.unwrap().text().await.unwrap());
        }
        assert!(problems.iter().all(|p| p == &problems[0]), "{problems:?}");
    }
    let list: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(list["meta"]["total"], 0, "nothing was stored");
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
