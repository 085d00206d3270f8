//! `/envs` and jobs on remote envs: registration, training, certification and /predict through
//! the env-server protocol, and the faults an env server can commit.

use std::time::Duration;

use cp_ppo::agent::checkpoint::Checkpoint;
use cp_ppo::agent::config::ConfigOverrides;
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{NoObserver, Observer, Outcome, Trainer};
use cp_ppo::env::remote::{self, AddressPolicy, Registration};
use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::env_server::{EnvServer, Fault};
use crate::support::{TestServer, assert_problem, spawn, status_is};

/// A few seconds of CartPole on a remote env: 8 rollouts of 2 envs x 128 steps, and a short
/// certification.
fn remote_job(env: &str) -> Value {
    json!({"env": env, "total_steps": 2048, "n_envs": 2, "n_steps": 128, "n_epochs": 1,
           "n_min": 50, "n_update": 2, "n_evaluations": 4, "eval_episodes": 2, "seed": 5,
           "certify_episodes": 30, "certify_test_episodes": 20})
}

async fn register(t: &TestServer, name: &str, server: &EnvServer, extra: Value) -> Value {
    let mut body = json!({"name": name, "address": server.address()});
    body.as_object_mut()
        .unwrap()
        .extend(extra.as_object().unwrap().clone());
    let r = t.post("/envs", &body).await;
    let status = r.status();
    let answer: Value = r.json().await.unwrap();
    assert_eq!(status, StatusCode::CREATED, "{answer}");
    answer
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_env_registers_trains_certifies_and_answers_predict() {
    let t = spawn(1, ServiceConfig::default()).await;
    let server = EnvServer::start("CartPole-v1", Fault::None, 0);
    let registered = register(&t, "remote-cartpole", &server, json!({})).await;
    assert_eq!(registered["kind"], "remote");
    assert_eq!(registered["max_episode_steps"], 500);
    assert_eq!(
        registered["action_space"],
        json!({"type": "discrete", "n": 2})
    );
    assert_eq!(registered["remote"]["env_name"], "CartPole-v1");
    assert_eq!(
        registered["remote"]["observation_space"]["shape"],
        json!([4])
    );
    assert_eq!(registered["preset"]["n_envs"], 8, "the remote defaults");
    let envs: Value = t.get("/envs").await.json().await.unwrap();
    let names: Vec<&str> = envs
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 6);
    assert_eq!(names[5], "remote-cartpole");

    let id = t.create(&remote_job("remote-cartpole")).await;
    let job = t
        .wait_for(id, Duration::from_secs(120), |j| {
            j["status"] != "queued" && j["status"] != "running"
        })
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["episode_resume"], "fresh");
    let certification = &job["certification"]["certification"];
    assert_eq!(certification["n"], 30);
    assert_eq!(certification["test_n"], 20);
    assert!(server.steps.load(std::sync::atomic::Ordering::Relaxed) >= 1024);

    let answer: Value = t
        .post(
            "/predict",
            &json!({"job_id": id, "states": [[0.0, 0.1, -0.02, 0.0]]}),
        )
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(answer["calibration"]["kind"], "certified", "{answer}");
    let prediction = &answer["predictions"][0];
    assert!(prediction["lower"].as_f64() < prediction["upper"].as_f64());

    // The job's checkpoints need the env's spaces: the registration stays until it is deleted.
    assert_problem(
        t.client
            .delete(t.url("/envs/remote-cartpole"))
            .send()
            .await
            .unwrap(),
        StatusCode::CONFLICT,
        "1 job(s) name remote-cartpole",
    )
    .await;
    let deleted = t
        .client
        .delete(t.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(deleted.status(), StatusCode::NO_CONTENT);
    let deleted = t
        .client
        .delete(t.url("/envs/remote-cartpole"))
        .send()
        .await
        .unwrap();
    assert_eq!(deleted.status(), StatusCode::NO_CONTENT);
    let envs: Value = t.get("/envs").await.json().await.unwrap();
    assert_eq!(envs.as_array().unwrap().len(), 5);
    assert_problem(
        t.post("/jobs", &remote_job("remote-cartpole")).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "unknown environment 'remote-cartpole'",
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn registration_refuses_what_it_cannot_reach_or_name() {
    let t = spawn(0, ServiceConfig::default()).await;
    let server = EnvServer::start("Pendulum-v1", Fault::None, 0);
    let closed_port = crate::database::free_port();
    let cases = [
        (
            json!({"name": "nowhere", "address": format!("127.0.0.1:{closed_port}")}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "cannot connect",
        ),
        (
            json!({"name": "elsewhere", "address": "10.20.30.40:7000"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "--allow-env-hosts",
        ),
        (
            json!({"name": "no-port", "address": "127.0.0.1"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "not host:port",
        ),
        (
            json!({"name": "Pendulum-v1", "address": server.address()}),
            StatusCode::CONFLICT,
            "built-in env",
        ),
        (
            json!({"name": "bad name!", "address": server.address()}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "letters, digits",
        ),
        (
            json!({"name": "slow", "address": server.address(), "timeout_seconds": 0}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "timeout_seconds",
        ),
    ];
    for (body, status, detail) in cases {
        assert_problem(t.post("/envs", &body).await, status, detail).await;
    }
    let first = register(
        &t,
        "pendulum-far",
        &server,
        json!({"max_episode_steps": 50}),
    )
    .await;
    assert_eq!(
        first["max_episode_steps"], 50,
        "the registration's limit wins"
    );
    assert_eq!(
        first["action_space"],
        json!({"type": "box", "low": [-2.0], "high": [2.0]})
    );
    assert_problem(
        t.post(
            "/envs",
            &json!({"name": "pendulum-far", "address": server.address()}),
        )
        .await,
        StatusCode::CONFLICT,
        "registered already",
    )
    .await;
    assert_problem(
        t.client
            .delete(t.url("/envs/never-registered"))
            .send()
            .await
            .unwrap(),
        StatusCode::NOT_FOUND,
        "no remote env",
    )
    .await;
    // Nothing refused was stored.
    let envs: Value = t.get("/envs").await.json().await.unwrap();
    assert_eq!(envs.as_array().unwrap().len(), 6);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_env_server_that_fails_fails_its_job_with_the_reason_and_the_service_carries_on() {
    let t = spawn(2, ServiceConfig::default()).await;
    // Each fault comes after 400 steps of its connection: three rollouts in, points stored.
    let faults = [
        (
            Fault::Die,
            "remote env gone",
            "the env server closed the connection",
        ),
        (
            Fault::NanObservation,
            "remote env nan",
            "non-finite value NaN",
        ),
        (
            Fault::InfiniteReward,
            "remote env inf",
            "non-finite reward inf",
        ),
        (
            Fault::WrongShape,
            "remote env shape",
            "STEPPED is cut short",
        ),
        (Fault::Oversize, "remote env big", "oversize frame"),
        (Fault::Stall, "remote env stall", "no reply within 1 s"),
    ];
    let mut running = Vec::new();
    for (fault, label, expected) in faults {
        let name = label.replace(' ', "-");
        let server = EnvServer::start("CartPole-v1", fault, 400);
        register(&t, &name, &server, json!({"timeout_seconds": 1})).await;
        let id = t.create(&remote_job(&name)).await;
        running.push((id, name, expected, server));
    }
    for (id, name, expected, _server) in &running {
        let job = t
            .wait_for(*id, Duration::from_secs(120), |j| {
                j["status"] != "queued" && j["status"] != "running"
            })
            .await;
        assert_eq!(job["status"], "failed", "{job}");
        let error = job["error"].as_str().unwrap();
        assert!(
            error.contains(&format!("remote env {name}")) && error.contains(expected),
            "{name}: '{error}' lacks '{expected}'"
        );
        let metrics: Value = t
            .get(&format!("/jobs/{id}/metrics"))
            .await
            .json()
            .await
            .unwrap();
        assert!(
            !metrics["points"].as_array().unwrap().is_empty(),
            "{name}: the points before the fault are kept: {metrics}"
        );
    }
    // The service carries on: a built-in job trains to its end beside them.
    let id = t.create(&crate::support::short_job()).await;
    t.wait_for(id, Duration::from_secs(120), status_is("succeeded"))
        .await;
}

/// Stops the run at its second metric point (a pause: at the rollout boundary).
struct PauseAtSecond<'a> {
    stop: &'a StopSignal,
    points: usize,
}

impl Observer for PauseAtSecond<'_> {
    fn metric(&mut self, _point: &cp_ppo::agent::trainer::MetricPoint) {
        self.points += 1;
        if self.points == 2 {
            self.stop.pause();
        }
    }
}

#[test]
fn a_remote_run_resumes_from_its_checkpoint_with_fresh_episodes() {
    let server = EnvServer::start("CartPole-v1", Fault::None, usize::MAX);
    let policy = AddressPolicy::default();
    let addresses = policy.resolve(&server.address()).unwrap();
    let spec = remote::probe(&addresses, remote::DEFAULT_TIMEOUT).unwrap();
    let registration = Registration::from_spec(
        "resumed-cartpole",
        &server.address(),
        spec,
        None,
        remote::DEFAULT_TIMEOUT,
    )
    .unwrap();
    remote::register(registration, addresses);
    let config = serde_json::from_value::<ConfigOverrides>(remote_job("resumed-cartpole"))
        .unwrap()
        .resolve()
        .unwrap();
    let mut trainer = Trainer::new(config).unwrap();
    assert!(!trainer.has_env_snapshot());
    let stop = StopSignal::default();
    let outcome = trainer
        .run(
            &mut PauseAtSecond {
                stop: &stop,
                points: 0,
            },
            &stop,
        )
        .unwrap();
    assert!(matches!(outcome, Outcome::Stopped));
    let checkpoint: Checkpoint = trainer.checkpoint().unwrap();
    let saved = checkpoint.step;
    assert_eq!(saved, 512, "two rollouts of 2 x 128 steps");
    let mut resumed =
        Trainer::resume(&Checkpoint::from_bytes(&checkpoint.to_bytes()).unwrap()).unwrap();
    let outcome = resumed
        .run(&mut NoObserver, &StopSignal::default())
        .unwrap();
    let Outcome::Finished(result) = outcome else {
        panic!("the resumed run did not finish");
    };
    assert_eq!(resumed.progress().steps, 2048);
    assert!(result.final_reward.is_finite());
}
