//! `/sweeps`: a grid of configurations on shared seeds runs as ordinary jobs, within its
//! concurrency limit, and reports each configuration's aggregate and paired comparisons.

use std::time::Duration;

use cp_ppo::service::ServiceConfig;
use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::support::{assert_problem, short_job, spawn};

/// 2 algorithms x `seeds`, each run a short CartPole job that certifies a little.
fn two_algorithms(seeds: &[u64], max_concurrency: Option<usize>) -> Value {
    let mut base = short_job();
    let base = base.as_object_mut().unwrap();
    base.remove("seed");
    base.insert("certify_episodes".into(), json!(40));
    base.insert("certify_test_episodes".into(), json!(20));
    json!({
        "name": "ppo vs cp-ppo",
        "base": base,
        "parameters": {"algorithm": {"values": ["ppo", "cp-ppo"]}},
        "seeds": seeds,
        "max_concurrency": max_concurrency,
    })
}

#[tokio::test]
async fn a_sweep_runs_every_config_on_every_seed_and_reports_paired_statistics() {
    let t = spawn(2, ServiceConfig::default()).await;
    let r = t.post("/sweeps", &two_algorithms(&[0, 1, 2], None)).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let sweep: Value = r.json().await.unwrap();
    assert_eq!(location, format!("/sweeps/{}", sweep["id"]));
    assert_eq!(sweep["progress"]["jobs"], 6);
    let done = t
        .poll(&location, Duration::from_secs(180), |s| {
            s["status"] == "succeeded"
        })
        .await;
    let configs = done["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 2);
    for (config, algorithm) in configs.iter().zip(["ppo", "cp-ppo"]) {
        assert_eq!(config["parameters"]["algorithm"], algorithm);
        let seeds: Vec<u64> = config["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["seed"].as_u64().unwrap())
            .collect();
        assert_eq!(seeds, [0, 1, 2]);
        for run in config["jobs"].as_array().unwrap() {
            // Each run is an ordinary job that names its sweep.
            let job: Value = t
                .get(&format!("/jobs/{}", run["job_id"]))
                .await
                .json()
                .await
                .unwrap();
            assert_eq!(job["sweep_id"], done["id"]);
            assert_eq!(job["algorithm"], algorithm);
            assert_eq!(job["config"]["seed"], run["seed"]);
            assert_eq!(job["result"]["final_reward"], run["final_reward"]);
        }
    }
    let summary: Value = t
        .get(&format!("{location}/summary"))
        .await
        .json()
        .await
        .unwrap();
    for config in summary["configs"].as_array().unwrap() {
        assert_eq!(config["n"], 3, "{config}");
        let iqm = &config["iqm"];
        let (low, value, high) = (
            iqm["low"].as_f64().unwrap(),
            iqm["value"].as_f64().unwrap(),
            iqm["high"].as_f64().unwrap(),
        );
        assert!(low <= value && value <= high, "{config}");
        let coverage = config["coverage_certified"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&coverage), "{config}");
    }
    assert!(
        summary["configs"][0]["coverage_online"].is_null(),
        "PPO has no online interval"
    );
    let compared: Value = t
        .get(&format!("{location}/compare?a=0&b=1"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(compared["pairs"], 3);
    // The paired difference is the mean of the per-seed differences of the final rewards.
    let reward = |config: usize, seed: usize| {
        configs[config]["jobs"][seed]["final_reward"]
            .as_f64()
            .unwrap()
    };
    let mean = (0..3).map(|s| reward(1, s) - reward(0, s)).sum::<f64>() / 3.0;
    let difference = &compared["difference"];
    assert!((difference["value"].as_f64().unwrap() - mean).abs() < 1e-9);
    assert!(difference["low"].as_f64().unwrap() <= mean);
    assert!(difference["high"].as_f64().unwrap() >= mean);
    let poi = compared["probability_of_improvement"]["value"]
        .as_f64()
        .unwrap();
    assert!((0.0..=1.0).contains(&poi));
    // Every configuration against the first at once: the same comparison, with Holm's p (one
    // comparison: the same p).
    let family: Value = t
        .get(&format!("{location}/comparisons?baseline=0"))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(family["comparisons"].as_array().unwrap().len(), 1);
    assert_eq!(family["comparisons"][0]["config"], 1);
    assert_eq!(
        family["comparisons"][0]["difference"],
        compared["difference"]
    );
    assert_eq!(family["comparisons"][0]["p_holm"], compared["p"]);
    assert_problem(
        t.get(&format!("{location}/compare?a=0&b=2")).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "configuration 2 is not one of",
    )
    .await;
    // An ended sweep goes with all its jobs.
    let r = t.client.delete(t.url(&location)).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    assert_eq!(t.get(&location).await.status(), StatusCode::NOT_FOUND);
    let job = configs[0]["jobs"][0]["job_id"].as_i64().unwrap();
    assert_eq!(
        t.get(&format!("/jobs/{job}")).await.status(),
        StatusCode::NOT_FOUND
    );
}

#[tokio::test]
async fn a_sweep_never_trains_more_jobs_at_once_than_its_limit_and_a_cancel_stops_it() {
    let t = spawn(3, ServiceConfig::default()).await;
    let mut spec = two_algorithms(&[0, 1, 2], Some(1));
    spec["base"]["total_steps"] = json!(65536);
    let sweep: Value = t.post("/sweeps", &spec).await.json().await.unwrap();
    let location = format!("/sweeps/{}", sweep["id"]);
    // Three idle workers, one slot: the sweep's jobs train one at a time, until the first ends.
    let started = std::time::Instant::now();
    let mut seen_running = false;
    loop {
        let now: Value = t.get(&location).await.json().await.unwrap();
        let running = now["progress"]["running"].as_i64().unwrap();
        assert!(running <= 1, "{running} running past the limit of 1");
        seen_running |= running == 1;
        if now["progress"]["succeeded"].as_i64().unwrap() >= 1 && seen_running {
            break;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "{now}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let r = t.post(&format!("{location}/cancel"), &json!({})).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let ended = t
        .poll(&location, Duration::from_secs(60), |s| {
            s["status"] == "cancelled" || s["status"] == "succeeded"
        })
        .await;
    assert_eq!(ended["status"], "cancelled", "{ended}");
    // Stopped early: at most the job that ran and the one running at the cancel finished.
    assert!(
        ended["progress"]["cancelled"].as_i64().unwrap() >= 4,
        "{ended}"
    );
    assert_problem(
        t.post(&format!("{location}/cancel"), &json!({})).await,
        StatusCode::CONFLICT,
        "has already ended",
    )
    .await;
}

#[tokio::test]
async fn a_bad_sweep_is_a_problem_document_and_stores_nothing() {
    let t = spawn(0, ServiceConfig::default()).await;
    let mut unknown = two_algorithms(&[0, 1], None);
    unknown["parameters"]["learning_rat"] = json!({"values": [0.001]});
    assert_problem(
        t.post("/sweeps", &unknown).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "learning_rat is not a field of a job",
    )
    .await;
    let mut empty = two_algorithms(&[0, 1], None);
    empty["parameters"]["algorithm"] = json!({"values": []});
    assert_problem(
        t.post("/sweeps", &empty).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "the grid is empty",
    )
    .await;
    // A configuration POST /jobs would refuse is refused whole.
    let mut out_of_range = two_algorithms(&[0, 1], None);
    out_of_range["parameters"]["gamma"] = json!({"values": [0.99, 1.5]});
    assert_problem(
        t.post("/sweeps", &out_of_range).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "gamma",
    )
    .await;
    let mut too_big = two_algorithms(&(0..501).collect::<Vec<u64>>(), None);
    too_big["name"] = json!("big");
    assert_problem(
        t.post("/sweeps", &too_big).await,
        StatusCode::UNPROCESSABLE_ENTITY,
        "at most 1000",
    )
    .await;
    let listed: Value = t.get("/sweeps").await.json().await.unwrap();
    assert_eq!(listed["sweeps"], json!([]));
    let jobs: Value = t.get("/jobs").await.json().await.unwrap();
    assert_eq!(jobs["meta"]["total"], 0);
    assert_problem(
        t.get("/sweeps/7").await,
        StatusCode::NOT_FOUND,
        "sweep 7 does not exist",
    )
    .await;
}

/// `cp-ppo reproduce` and `POST /sweeps` run the same specs: Table 4's, at one seed and 2048
/// steps, give the same final reward per variant both ways.
#[tokio::test]
async fn a_paper_table_reproduced_offline_and_through_the_service_gives_the_same_runs() {
    use cp_ppo::experiments::plan::{plan, sized};
    use cp_ppo::experiments::{Experiment, records, runner};
    let (seeds, steps) = (1, Some(2048));
    let offline = tempfile::tempdir().unwrap();
    let runs = plan(Experiment::Table4, seeds, steps).unwrap();
    let report = runner::run_plan(offline.path(), &runs, 2, false).unwrap();
    assert_eq!(report.ran, 6);
    let records = records::load_records(offline.path()).unwrap();

    let t = spawn(2, ServiceConfig::default()).await;
    let mut spec = serde_json::to_value(&sized(Experiment::Table4, seeds, steps)[0]).unwrap();
    // The service's jobs certify their final checkpoint; a small certification keeps it short.
    spec["base"]["certify_episodes"] = json!(20);
    spec["base"]["certify_test_episodes"] = json!(10);
    let r = t.post("/sweeps", &spec).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let sweep: Value = r.json().await.unwrap();
    let done = t
        .poll(
            &format!("/sweeps/{}", sweep["id"]),
            Duration::from_secs(300),
            |s| s["status"] == "succeeded",
        )
        .await;
    let configs = done["configs"].as_array().unwrap();
    assert_eq!(configs.len(), 6);
    for config in configs {
        let variant = config["parameters"]["variant"].as_str().unwrap();
        let record = records
            .iter()
            .find(|r| r.variant == variant)
            .unwrap_or_else(|| panic!("{variant} was not reproduced"));
        let served = config["jobs"][0]["final_reward"].as_f64().unwrap();
        assert_eq!(served, record.result.final_reward, "{variant}");
    }
}

#[tokio::test]
async fn a_sweeps_stream_sends_its_progress_until_it_ends() {
    let t = spawn(2, ServiceConfig::default()).await;
    let sweep: Value = t
        .post("/sweeps", &two_algorithms(&[0, 1], None))
        .await
        .json()
        .await
        .unwrap();
    let url = format!(
        "{}/sweeps/{}/stream",
        t.base.replace("http://", "ws://"),
        sweep["id"]
    );
    let messages = crate::support::read_stream(url).await;
    let last = messages.last().unwrap();
    assert_eq!(last["status"], "succeeded", "{messages:?}");
    assert_eq!(last["progress"]["succeeded"], 4);
    // One message per change: never the same progress twice in a row.
    for pair in messages.windows(2) {
        assert_ne!(pair[0], pair[1]);
    }
    let fractions: Vec<f64> = messages
        .iter()
        .map(|m| m["progress"]["fraction"].as_f64().unwrap())
        .collect();
    assert!(fractions.windows(2).all(|w| w[0] <= w[1]), "{fractions:?}");
    assert_problem(
        t.get("/sweeps/99/stream").await,
        StatusCode::BAD_REQUEST,
        "WebSocket",
    )
    .await;
}

/// A sweep of `learning_rate`s on short CartPole jobs that certify nothing, with `early_stopping`
/// when given.
fn learning_rates(early_stopping: Option<Value>) -> Value {
    let mut base = short_job();
    let base = base.as_object_mut().unwrap();
    base.remove("seed");
    base.insert("certify_episodes".into(), json!(0));
    let mut spec = json!({
        "name": "halving",
        "base": base,
        "parameters": {"learning_rate": {"values": [1e-4, 3e-4, 1e-3, 3e-3]}},
        "seeds": [0, 1],
    });
    if let Some(early_stopping) = early_stopping {
        spec["early_stopping"] = early_stopping;
    }
    spec
}

/// The evaluation reward of job `id` at `step`: its first evaluation at or after it.
async fn reward_at(t: &crate::support::TestServer, id: &Value, step: u64) -> f64 {
    let history: Value = t
        .get(&format!("/jobs/{id}/metrics?limit=10000"))
        .await
        .json()
        .await
        .unwrap();
    history["points"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["step"].as_u64().unwrap() >= step && p["eval_reward_mean"].is_f64())
        .and_then(|p| p["eval_reward_mean"].as_f64())
        .unwrap()
}

/// Successive halving on one worker and on two: every run waits at the rung until all have
/// reached it, the best half of the configurations by mean reward over seeds there goes on,
/// and the rest are cancelled. The decision is the one the same sweep without early stopping
/// implies, and the runs that go on end exactly as they do there (a held run resumes bit for
/// bit), however many workers take them.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn successive_halving_keeps_the_best_half_at_the_rung_and_the_kept_runs_are_unchanged() {
    for workers in [1, 2] {
        halving_on(workers).await;
    }
}

async fn halving_on(workers: usize) {
    let t = spawn(workers, ServiceConfig::default()).await;
    let plain: Value = t
        .post("/sweeps", &learning_rates(None))
        .await
        .json()
        .await
        .unwrap();
    let halving = t
        .post(
            "/sweeps",
            &learning_rates(Some(json!({"rungs": [0.5], "keep": 0.5}))),
        )
        .await;
    assert_eq!(halving.status(), StatusCode::CREATED);
    let halving: Value = halving.json().await.unwrap();
    let ended = |s: &Value| s["progress"]["fraction"] == 1.0;
    let plain = t
        .poll(
            &format!("/sweeps/{}", plain["id"]),
            Duration::from_secs(300),
            ended,
        )
        .await;
    let halving = t
        .poll(
            &format!("/sweeps/{}", halving["id"]),
            Duration::from_secs(300),
            ended,
        )
        .await;
    assert_eq!(halving["status"], "succeeded", "{halving}");
    assert_eq!(halving["progress"]["stopped_early"], 4, "{halving}");
    assert_eq!(halving["progress"]["succeeded"], 4);

    // The rung's scores, from the sweep that ran every job to its end (2048 steps: rung 1024).
    let mut scores = Vec::new();
    for config in plain["configs"].as_array().unwrap() {
        let mut sum = 0.0;
        for run in config["jobs"].as_array().unwrap() {
            sum += reward_at(&t, &run["job_id"], 1024).await;
        }
        scores.push(sum / 2.0);
    }
    let mut ranked: Vec<usize> = (0..4).collect();
    ranked.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let mut expected_kept = ranked[..2].to_vec();
    expected_kept.sort_unstable();

    let summary: Value = t
        .get(&format!("/sweeps/{}/summary", halving["id"]))
        .await
        .json()
        .await
        .unwrap();
    let mut kept = Vec::new();
    for (index, config) in summary["configs"].as_array().unwrap().iter().enumerate() {
        let rung = &config["rungs"][0];
        assert_eq!(rung["at"], 0.5, "{config}");
        let score = rung["score"].as_f64().unwrap();
        assert!(
            (score - scores[index]).abs() < 1e-9,
            "{score} {}",
            scores[index]
        );
        if rung["kept"] == true {
            kept.push(index);
            assert!(config.get("stopped_at").is_none(), "{config}");
            assert_eq!(config["n"], 2);
        } else {
            assert_eq!(config["stopped_at"], 0.5, "{config}");
        }
    }
    assert_eq!(kept, expected_kept, "{scores:?}");
    for index in 0..4 {
        let runs = |sweep: &Value| sweep["configs"][index]["jobs"].as_array().unwrap().clone();
        for (held, full) in runs(&halving).iter().zip(runs(&plain)) {
            if kept.contains(&index) {
                assert_eq!(held["status"], "succeeded");
                assert_eq!(held["final_reward"], full["final_reward"], "config {index}");
            } else {
                assert_eq!(held["status"], "cancelled");
            }
        }
    }
    // Ended, it deletes with its decisions.
    let location = format!("/sweeps/{}", halving["id"]);
    let r = t.client.delete(t.url(&location)).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    assert_eq!(t.get(&location).await.status(), StatusCode::NOT_FOUND);
    t.server.stop().await;
}
