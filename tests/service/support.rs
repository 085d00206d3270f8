//! What the service tests share: a server on a random port with a fresh database, an HTTP
//! client for it, polling, and readers of problem documents and streams.

use std::time::{Duration, Instant};

use cp_ppo::service::{Server, ServiceConfig};
use futures_util::StreamExt;
use reqwest::StatusCode;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

pub struct TestServer {
    pub server: Server,
    pub base: String,
    pub client: reqwest::Client,
    pub dir: tempfile::TempDir,
    /// The server's database URL.
    pub db: String,
}

/// A server with `workers` workers on a fresh database of the test run's engine.
pub async fn spawn(workers: usize, config: ServiceConfig) -> TestServer {
    let dir = tempfile::tempdir().unwrap();
    let db = crate::database::url(dir.path());
    spawn_on(workers, config, dir, db).await
}

/// A server on a fresh SQLite file, for what only SQLite has (its file, its size limit).
pub async fn spawn_on_sqlite(workers: usize, config: ServiceConfig) -> TestServer {
    let dir = tempfile::tempdir().unwrap();
    let db = crate::database::sqlite_url(dir.path());
    spawn_on(workers, config, dir, db).await
}

async fn spawn_on(
    workers: usize,
    config: ServiceConfig,
    dir: tempfile::TempDir,
    db: String,
) -> TestServer {
    let server = Server::start("127.0.0.1:0".parse().unwrap(), &db, workers, config)
        .await
        .unwrap();
    let base = format!("http://{}", server.addr);
    TestServer {
        server,
        base,
        client: reqwest::Client::new(),
        dir,
        db,
    }
}

/// A CartPole job of a few seconds: 8 updates of 256 steps, an evaluation every 2.
pub fn short_job() -> Value {
    json!({"env": "CartPole-v1", "total_steps": 2048, "n_steps": 256, "n_epochs": 1,
           "n_min": 50, "n_update": 2, "n_evaluations": 4, "eval_episodes": 2, "seed": 5})
}

impl TestServer {
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap()
    }

    pub async fn put(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .put(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap()
    }

    pub async fn delete(&self, path: &str) -> reqwest::Response {
        self.client.delete(self.url(path)).send().await.unwrap()
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    pub async fn create(&self, body: &Value) -> i64 {
        let r = self.post("/jobs", body).await;
        let status = r.status();
        let answer = r.json::<Value>().await.unwrap();
        assert_eq!(status, StatusCode::CREATED, "{answer}");
        answer["id"].as_i64().unwrap()
    }

    /// Polls a job until `done` says so (or panics after `timeout`).
    pub async fn wait_for(
        &self,
        id: i64,
        timeout: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> Value {
        self.poll(&format!("/jobs/{id}"), timeout, done).await
    }

    /// Polls GET `path` until `done` says so of its JSON (or panics after `timeout`).
    pub async fn poll(
        &self,
        path: &str,
        timeout: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = Instant::now();
        loop {
            let body: Value = self.get(path).await.json().await.unwrap();
            if done(&body) {
                return body;
            }
            assert!(
                start.elapsed() < timeout,
                "{path} did not get there in time: {body}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

pub fn status_is(s: &'static str) -> impl Fn(&Value) -> bool {
    move |job| job["status"] == s
}

pub async fn assert_problem(
    response: reqwest::Response,
    status: StatusCode,
    detail_contains: &str,
) {
    assert_eq!(response.status(), status, "{:?}", response.headers());
    assert_eq!(
        response.headers()["content-type"],
        "application/problem+json"
    );
    let problem: Value = response.json().await.unwrap();
    assert_eq!(problem["status"], status.as_u16());
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains(detail_contains),
        "detail '{detail}' lacks '{detail_contains}'"
    );
}

/// Reads a stream to its end: every message, parsed.
pub async fn read_stream(url: String) -> Vec<Value> {
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    let mut messages = Vec::new();
    while let Some(message) = tokio::time::timeout(Duration::from_secs(60), ws.next())
        .await
        .unwrap()
    {
        match message.unwrap() {
            Message::Text(text) => messages.push(serde_json::from_str(&text).unwrap()),
            Message::Close(_) => break,
            _ => {}
        }
    }
    messages
}

pub fn metric_steps(messages: &[Value]) -> Vec<u64> {
    messages
        .iter()
        .filter(|m| m["type"] == "metric")
        .map(|m| m["step"].as_u64().unwrap())
        .collect()
}

/// The WebSocket URL of a job's stream.
pub fn stream_url(t: &TestServer, id: i64) -> String {
    format!("{}/jobs/{id}/stream", t.base.replace("http", "ws"))
}
