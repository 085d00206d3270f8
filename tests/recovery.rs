//! Crash safety of the real binary: SIGKILL or SIGTERM while a job trains, start again, and the
//! job finishes with the same metric history as a run that was never interrupted.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cp_ppo::agent::config::TrainConfig;
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{MetricPoint, Observer, Trainer};
use serde_json::{Value, json};

use test_database as database;
// The service tests' env server; this binary needs no faults of it.
#[allow(dead_code)]
#[path = "common/env_server.rs"]
mod env_server;

use database::free_port;

struct Service {
    child: Child,
    base: String,
}

fn start(db: &str, port: u16) -> Service {
    start_with(db, port, &[])
}

fn start_with(db: &str, port: u16, flags: &[&str]) -> Service {
    serve(db, port, "1", flags)
}

/// A killed process's job resumes once its lease has ended: soon, for the tests (unless a test
/// sets its own).
const LEASE: [&str; 2] = ["--lease-seconds", "2"];

fn with_lease<'a>(flags: &'a [&'a str]) -> Vec<&'a str> {
    let mut all = flags.to_vec();
    if !flags.contains(&LEASE[0]) {
        all.extend(LEASE);
    }
    all
}

fn serve(db: &str, port: u16, workers: &str, flags: &[&str]) -> Service {
    let child = Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args([
            "serve",
            "--addr",
            &format!("127.0.0.1:{port}"),
            "--database",
            db,
            "--workers",
            workers,
        ])
        .args(with_lease(flags))
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let base = format!("http://127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(20);
    while reqwest::blocking::get(format!("{base}/health")).is_err() {
        assert!(Instant::now() < deadline, "the service did not come up");
        std::thread::sleep(Duration::from_millis(50));
    }
    Service { child, base }
}

impl Service {
    /// POST /jobs; the created job.
    fn create(&self, job: &Value) -> Value {
        reqwest::blocking::Client::new()
            .post(format!("{}/jobs", self.base))
            .json(job)
            .send()
            .unwrap()
            .json()
            .unwrap()
    }

    /// Sends `signal` (e.g. "-TERM") to the server process.
    fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([signal, &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Kills the server and reaps it.
    fn kill(mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

fn get(url: &str) -> Value {
    reqwest::blocking::get(url).unwrap().json().unwrap()
}

fn wait_for(url: &str, timeout: Duration, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + timeout;
    loop {
        let v = get(url);
        if done(&v) {
            return v;
        }
        assert!(Instant::now() < deadline, "timed out waiting on {url}: {v}");
        std::thread::sleep(Duration::from_millis(30));
    }
}

/// A job of ~20 updates with a checkpoint every 4.
fn job() -> Value {
    json!({"env": "Pendulum-v1", "total_steps": 20 * 1024, "n_steps": 256, "n_epochs": 2,
           "n_min": 50, "n_update": 2, "n_evaluations": 5, "eval_episodes": 2, "seed": 9})
}

/// The metric history of the same config trained in one go, in this process.
fn reference(config: TrainConfig) -> Vec<Value> {
    struct Collect(Vec<MetricPoint>);
    impl Observer for Collect {
        fn metric(&mut self, point: &MetricPoint) {
            self.0.push(point.clone());
        }
    }
    let mut collect = Collect(Vec::new());
    Trainer::new(config)
        .unwrap()
        .run(&mut collect, &StopSignal::default())
        .unwrap();
    collect
        .0
        .iter()
        .map(|p| without_timing(serde_json::to_value(p).unwrap()))
        .collect()
}

fn without_timing(mut point: Value) -> Value {
    point["steps_per_second"] = json!(0.0);
    point
}

fn interrupt_then_finish(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let port = free_port();
    let mut first = start(&db, port);
    let created = first.create(&job());
    let id = created["id"].as_i64().unwrap();
    let config: TrainConfig = serde_json::from_value(created["config"].clone()).unwrap();
    // Past the first checkpoint (step 4096), and mid-way to the next.
    wait_for(
        &format!("{}/jobs/{id}", first.base),
        Duration::from_secs(60),
        |j| j["progress"]["steps_done"].as_u64().unwrap_or(0) >= 5 * 1024,
    );
    first.signal(signal);
    let exit = first.child.wait().unwrap();
    if signal == "-TERM" {
        assert!(
            exit.success(),
            "a graceful shutdown exits cleanly: {exit:?}"
        );
    }

    let second = start(&db, free_port());
    let done = wait_for(
        &format!("{}/jobs/{id}", second.base),
        Duration::from_secs(120),
        |j| j["status"] == "succeeded" || j["status"] == "failed",
    );
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(
        done["attempts"], 2,
        "started twice: before and after the {signal}"
    );
    assert_history_is_the_uninterrupted_run(&second.base, id, config);
    second.kill();
}

/// The job's stored metric history is the one its config gives trained in one go.
fn assert_history_is_the_uninterrupted_run(base: &str, id: i64, config: TrainConfig) {
    let history = get(&format!("{base}/jobs/{id}/metrics"));
    let got: Vec<Value> = history["points"]
        .as_array()
        .unwrap()
        .iter()
        .cloned()
        .map(without_timing)
        .collect();
    let expected = reference(config);
    assert_eq!(got.len(), expected.len(), "no point lost, none twice");
    assert_eq!(
        got, expected,
        "the resumed run is the run that was never interrupted"
    );
}

/// A `cp-ppo worker` process with one worker on the database.
fn start_worker(db: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args(["worker", "--database", db, "--workers", "1"])
        .args(LEASE)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn two_servers_on_one_database_never_take_each_others_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let first = start_with(&db, free_port(), &["--lease-seconds", "10"]);
    let created = first.create(&job());
    let id = created["id"].as_i64().unwrap();
    let config: TrainConfig = serde_json::from_value(created["config"].clone()).unwrap();
    let url = format!("{}/jobs/{id}", first.base);
    let running = wait_for(&url, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64().unwrap_or(0) > 0
    });
    // The second server's reaper looks at the running job at its start and every half lease.
    // (A lease of 10 s: no stall of a loaded machine can take a live job from the first.)
    let second = start_with(&db, free_port(), &["--lease-seconds", "10"]);
    let done = wait_for(&url, Duration::from_secs(120), |j| {
        j["status"] == "succeeded" || j["status"] == "failed"
    });
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["attempts"], 1, "trained once, by one server: {done}");
    assert_eq!(done["worker"], running["worker"]);
    assert_history_is_the_uninterrupted_run(&first.base, id, config);
    first.kill();
    second.kill();
}

/// One API process and two worker processes: six jobs spread over both; a SIGKILLed worker's
/// job resumes on the other once its lease has ended and ends with the uninterrupted run's
/// history; the API's stream follows a job trained elsewhere; a cancel posted to the API stops
/// a job on a worker process within a heartbeat or two.
#[test]
fn worker_processes_share_the_queue_obey_the_api_and_take_over_a_killed_ones_job() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let api = serve(&db, free_port(), "0", &[]);
    let mut workers = [start_worker(&db), start_worker(&db)];
    // Four short jobs first, of a second or so each: longer than an idle worker's claim poll,
    // so both processes take some.
    let short = json!({"env": "CartPole-v1", "total_steps": 40960, "n_evaluations": 2,
                       "eval_episodes": 2, "certify_episodes": 0});
    let shorts: Vec<String> = (0..4)
        .map(|_| format!("{}/jobs/{}", api.base, api.create(&short)["id"]))
        .collect();
    let mut holders = std::collections::HashSet::new();
    for url in &shorts {
        let done = wait_for(url, Duration::from_secs(60), |j| j["status"] == "succeeded");
        holders.insert(done["worker"].as_str().unwrap().to_string());
    }
    assert_eq!(
        holders.len(),
        2,
        "the jobs spread over both processes: {holders:?}"
    );
    // Long enough to be killed mid-way: 100 updates, a checkpoint after every 10.
    let kept = api.create(&json!({"env": "Pendulum-v1", "total_steps": 100 * 1024,
        "n_steps": 256, "n_epochs": 2, "n_min": 50, "n_update": 2, "n_evaluations": 10,
        "eval_episodes": 2, "seed": 9}));
    let long = api.create(&json!({"env": "CartPole-v1", "total_steps": 1_000_000}));
    let (kept_id, long_id) = (kept["id"].as_i64().unwrap(), long["id"].as_i64().unwrap());
    let config: TrainConfig = serde_json::from_value(kept["config"].clone()).unwrap();
    let kept_url = format!("{}/jobs/{kept_id}", api.base);
    let long_url = format!("{}/jobs/{long_id}", api.base);
    let training = |j: &Value| j["progress"]["steps_done"].as_u64().unwrap_or(0) > 0;
    let first_run = wait_for(&kept_url, Duration::from_secs(60), training);
    let other = wait_for(&long_url, Duration::from_secs(60), training);
    assert_ne!(
        first_run["worker"], other["worker"],
        "one job on each worker process"
    );

    // Past the kept job's first checkpoint (step 10240), SIGKILL the worker process holding it
    // (a worker is named `host:pid/n`).
    let past = wait_for(&kept_url, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64().unwrap_or(0) >= 11 * 1024
    });
    assert_eq!(past["status"], "running", "killed mid-way: {past}");
    let held_by = first_run["worker"].as_str().unwrap();
    let index = workers
        .iter()
        .position(|w| held_by.contains(&format!(":{}/", w.id())))
        .unwrap_or_else(|| panic!("{held_by} is none of the worker processes"));
    workers[index].kill().unwrap();
    workers[index].wait().unwrap();

    // The API process trains nothing, yet its stream shows the long job's new points live.
    let seen = get(&long_url)["progress"]["steps_done"].as_u64().unwrap();
    let live_step = tokio::runtime::Runtime::new().unwrap().block_on(async {
        use futures_util::StreamExt;
        let ws = format!("ws{}/stream", long_url.trim_start_matches("http"));
        let (mut socket, _) = tokio_tungstenite::connect_async(ws).await.unwrap();
        loop {
            let message = tokio::time::timeout(Duration::from_secs(30), socket.next())
                .await
                .expect("a live metric within 30 s")
                .unwrap()
                .unwrap();
            let Ok(text) = message.to_text() else {
                continue;
            };
            let event: Value = serde_json::from_str(text).unwrap();
            let step = event["step"].as_u64().unwrap_or(0);
            if event["type"] == "metric" && step > seen {
                return step;
            }
        }
    });
    assert!(live_step > seen);

    // A cancel posted to the API reaches the other process's worker, which then takes up the
    // killed one's job.
    let asked = Instant::now();
    reqwest::blocking::Client::new()
        .post(format!("{long_url}/cancel"))
        .send()
        .unwrap();
    wait_for(&long_url, Duration::from_secs(10), |j| {
        j["status"] == "cancelled"
    });
    let took = asked.elapsed();
    eprintln!("a cancel reached the worker process and ended the job in {took:?}");
    // PostgreSQL's NOTIFY reaches the worker at once; on SQLite its heartbeat reads the
    // stored cancel within half a second (plus a loaded machine's delays).
    let bound = Duration::from_secs(if database::on_postgres() { 1 } else { 2 });
    assert!(took < bound, "{took:?}");
    let done = wait_for(&kept_url, Duration::from_secs(120), |j| {
        j["status"] == "succeeded" || j["status"] == "failed"
    });
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["attempts"], 2, "{done}");
    assert_eq!(
        done["worker"], other["worker"],
        "resumed by the other process"
    );
    assert_history_is_the_uninterrupted_run(&api.base, kept_id, config);
    for mut worker in workers {
        let _ = worker.kill();
        let _ = worker.wait();
    }
    api.kill();
}

#[test]
fn a_job_killed_with_sigkill_resumes_from_its_checkpoint_and_finishes_identically() {
    interrupt_then_finish("-KILL");
}

#[test]
fn sigterm_checkpoints_running_jobs_and_they_finish_identically_after_a_restart() {
    interrupt_then_finish("-TERM");
}

/// A job whose server dies under it again and again (the crash loop of a poison job) ends
/// failed at the third interruption instead of being requeued forever.
#[test]
fn sigterm_inside_a_long_update_exits_within_the_grace_and_the_job_runs_again() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let mut first = start_with(&db, free_port(), &["--shutdown-grace", "1"]);
    // The first update (100 epochs of 512 two-state minibatches) takes many seconds.
    let created = first.create(
        &json!({"env": "CartPole-v1", "total_steps": 4096, "n_steps": 1024,
                      "batch_size": 2, "n_epochs": 100, "certify_episodes": 0}),
    );
    let id = created["id"].as_i64().unwrap();
    wait_for(
        &format!("{}/jobs/{id}", first.base),
        Duration::from_secs(30),
        |j| j["status"] == "running",
    );
    // Nothing marks the inside of an update from outside: its rollout takes milliseconds, so a
    // second running is well inside the first update.
    std::thread::sleep(Duration::from_secs(1));
    let asked = Instant::now();
    first.signal("-TERM");
    let exit = first.child.wait().unwrap();
    let took = asked.elapsed();
    assert!(exit.success(), "{exit:?}");
    assert!(
        took < Duration::from_millis(2500),
        "1 s of grace, then a stop within a step: took {took:?}"
    );
    // Not failed, not lost: the next server trains it again (from the start: no checkpoint
    // was taken before the update ended).
    let second = start(&db, free_port());
    let job = wait_for(
        &format!("{}/jobs/{id}", second.base),
        Duration::from_secs(30),
        |j| j["status"] == "running",
    );
    assert_eq!(job["attempts"], 2, "{job}");
    assert_eq!(job["error"], Value::Null);
    second.kill();
}

#[test]
fn a_cancel_posted_just_before_sigterm_ends_the_job_cancelled_not_requeued() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let mut first = start(&db, free_port());
    let client = reqwest::blocking::Client::new();
    let created = first.create(&job());
    let id = created["id"].as_i64().unwrap();
    wait_for(
        &format!("{}/jobs/{id}", first.base),
        Duration::from_secs(30),
        |j| j["progress"]["steps_done"].as_u64().unwrap_or(0) > 0,
    );
    let cancel = client
        .post(format!("{}/jobs/{id}/cancel", first.base))
        .send()
        .unwrap();
    assert_eq!(cancel.status(), reqwest::StatusCode::ACCEPTED);
    first.signal("-TERM");
    assert!(first.child.wait().unwrap().success());
    let second = start(&db, free_port());
    let job = get(&format!("{}/jobs/{id}", second.base));
    assert_eq!(job["status"], "cancelled", "{job}");
    assert_eq!(job["attempts"], 1, "never trained again: {job}");
    second.kill();
}

#[test]
fn a_job_killed_three_times_ends_failed_instead_of_being_requeued() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let mut service = start(&db, free_port());
    // Long, with a checkpoint after every 4096-step rollout, so that each attempt gets somewhere.
    let long = json!({"env": "Pendulum-v1", "total_steps": 4_096_000, "n_evaluations": 1000,
                      "eval_episodes": 1, "seed": 1});
    let created = service.create(&long);
    let id = created["id"].as_i64().unwrap();
    let checkpoints = |base: &str| {
        get(&format!("{base}/jobs/{id}/checkpoints"))
            .as_array()
            .map_or(0, Vec::len)
    };
    for kill in 1..=3 {
        // A new checkpoint: this attempt ran, not only the one before it.
        let before = checkpoints(&service.base);
        let deadline = Instant::now() + Duration::from_secs(60);
        while checkpoints(&service.base) <= before {
            assert!(
                Instant::now() < deadline,
                "attempt {kill} made no checkpoint"
            );
            std::thread::sleep(Duration::from_millis(30));
        }
        service.kill();
        service = start(&db, free_port());
        if kill < 3 {
            let job = get(&format!("{}/jobs/{id}", service.base));
            assert_ne!(job["status"], "failed", "requeued after kill {kill}: {job}");
        } else {
            // Once the dead process's lease has ended, the reaper finds the third interruption.
            let job = wait_for(
                &format!("{}/jobs/{id}", service.base),
                Duration::from_secs(10),
                |j| j["status"] != "running",
            );
            assert_eq!(job["status"], "failed", "{job}");
            let error = job["error"].as_str().unwrap();
            assert!(
                error.contains("interrupted 3 times") && error.contains("--max-attempts"),
                "{error}"
            );
        }
    }
    assert!(checkpoints(&service.base) >= 3, "its checkpoints are kept");
    let metrics = get(&format!("{}/jobs/{id}/metrics", service.base));
    assert!(
        !metrics["points"].as_array().unwrap().is_empty(),
        "its history is kept"
    );
    service.kill();
}

/// A server on a non-loopback address without a token makes one and prints it (as Jupyter
/// does): its routes need it, /health does not.
#[test]
fn a_server_on_all_interfaces_without_a_token_generates_one_and_requires_it() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args([
            "serve",
            "--addr",
            &format!("0.0.0.0:{port}"),
            "--workers",
            "1",
        ])
        .arg("--database")
        .arg(database::url(dir.path()))
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    std::io::BufRead::read_line(&mut stderr, &mut line).unwrap();
    let token = line
        .split("Bearer ")
        .nth(1)
        .and_then(|rest| rest.split('`').next())
        .unwrap_or_else(|| panic!("no token printed: {line}"))
        .to_string();
    assert_eq!(token.len(), 48, "{line}");
    let base = format!("http://127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(20);
    while reqwest::blocking::get(format!("{base}/health")).is_err() {
        assert!(Instant::now() < deadline, "the service did not come up");
        std::thread::sleep(Duration::from_millis(50));
    }
    let client = reqwest::blocking::Client::new();
    let without = client.get(format!("{base}/jobs")).send().unwrap();
    assert_eq!(without.status(), 401);
    let with = client
        .get(format!("{base}/jobs"))
        .bearer_auth(&token)
        .send()
        .unwrap();
    assert_eq!(with.status(), 200);
    child.kill().unwrap();
    child.wait().unwrap();
}

/// A remote env registered through an API process (`--workers 0`) is trained by a worker
/// process, which finds the registration in the store; a SIGKILLed worker's job resumes on
/// another with fresh episodes (the remote env has no snapshot) and finishes.
#[test]
fn worker_processes_train_a_remote_env_registered_through_the_api_and_resume_it_afresh() {
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let server = env_server::EnvServer::start("CartPole-v1", env_server::Fault::None, 0);
    let api = serve(&db, free_port(), "0", &[]);
    let registered: Value = reqwest::blocking::Client::new()
        .post(format!("{}/envs", api.base))
        .json(&json!({"name": "far-cartpole", "address": server.address()}))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(registered["kind"], "remote", "{registered}");
    let mut first = start_worker(&db);
    let job = json!({"env": "far-cartpole", "total_steps": 60000, "n_envs": 2, "n_steps": 256,
                     "n_epochs": 1, "n_evaluations": 30, "eval_episodes": 2,
                     "certify_episodes": 20, "certify_test_episodes": 10, "seed": 4});
    let url = format!("{}/jobs/{}", api.base, api.create(&job)["id"]);
    let running = wait_for(&url, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64().unwrap_or(0) >= 8192
    });
    assert_eq!(running["episode_resume"], "fresh");
    first.kill().unwrap();
    first.wait().unwrap();
    let mut second = start_worker(&db);
    let done = wait_for(&url, Duration::from_secs(180), |j| {
        j["status"] == "succeeded" || j["status"] == "failed"
    });
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["attempts"], 2, "resumed once: {done}");
    assert_ne!(done["worker"], running["worker"]);
    assert_eq!(
        done["progress"]["steps_done"], 60416,
        "whole rollouts of 512 steps"
    );
    assert!(done["certification"]["certification"]["test_coverage"].is_number());
    second.kill().unwrap();
    second.wait().unwrap();
    api.kill();
}

/// A TCP proxy the test controls, between a worker process and PostgreSQL: it forwards every
/// connection until [`Proxy::cut`], which drops the open ones and closes each new one at once,
/// until [`Proxy::heal`]. It counts what it forwards towards the database after a heal.
struct Proxy {
    port: u16,
    state: std::sync::Arc<ProxyState>,
}

#[derive(Default)]
struct ProxyState {
    cut: std::sync::atomic::AtomicBool,
    open: std::sync::Mutex<Vec<std::net::TcpStream>>,
    bytes_since_heal: std::sync::atomic::AtomicU64,
}

impl Proxy {
    fn to(target: u16) -> Proxy {
        use std::sync::atomic::Ordering;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let state = std::sync::Arc::new(ProxyState::default());
        let shared = state.clone();
        std::thread::spawn(move || {
            for client in listener.incoming().flatten() {
                if shared.cut.load(Ordering::SeqCst) {
                    continue;
                }
                let Ok(server) = std::net::TcpStream::connect(("127.0.0.1", target)) else {
                    continue;
                };
                let mut open = shared.open.lock().unwrap();
                open.extend([client.try_clone().unwrap(), server.try_clone().unwrap()]);
                drop(open);
                let pipe = |mut from: std::net::TcpStream, mut to: std::net::TcpStream, up| {
                    let shared = shared.clone();
                    std::thread::spawn(move || {
                        let mut buffer = [0u8; 16 * 1024];
                        while let Ok(n @ 1..) = std::io::Read::read(&mut from, &mut buffer) {
                            if up {
                                shared
                                    .bytes_since_heal
                                    .fetch_add(n as u64, Ordering::SeqCst);
                            }
                            if std::io::Write::write_all(&mut to, &buffer[..n]).is_err() {
                                break;
                            }
                        }
                        let _ = to.shutdown(std::net::Shutdown::Both);
                    });
                };
                pipe(
                    client.try_clone().unwrap(),
                    server.try_clone().unwrap(),
                    true,
                );
                pipe(server, client, false);
            }
        });
        Proxy { port, state }
    }

    fn cut(&self) {
        self.state
            .cut
            .store(true, std::sync::atomic::Ordering::SeqCst);
        for stream in self.state.open.lock().unwrap().drain(..) {
            let _ = stream.shutdown(std::net::Shutdown::Both);
        }
    }

    fn heal(&self) {
        use std::sync::atomic::Ordering;
        self.state.bytes_since_heal.store(0, Ordering::SeqCst);
        self.state.cut.store(false, Ordering::SeqCst);
    }

    fn bytes_since_heal(&self) -> u64 {
        self.state
            .bytes_since_heal
            .load(std::sync::atomic::Ordering::SeqCst)
    }
}

#[test]
fn a_worker_cut_off_from_postgres_past_its_lease_loses_the_job_and_writes_nothing_after() {
    if !database::on_postgres() {
        // SQLite's processes share one file on one machine: no network to lose.
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let db = database::url(dir.path());
    let port: u16 = db
        .rsplit_once(':')
        .and_then(|(_, rest)| rest.split('/').next()?.parse().ok())
        .expect("a postgres://user@host:port/name URL");
    let proxy = Proxy::to(port);
    let proxied = db.replacen(&format!(":{port}/"), &format!(":{}/", proxy.port), 1);
    let api = serve(&db, free_port(), "0", &[]);
    let log = dir.path().join("cut-off-worker.log");
    let mut cut_off = Command::new(env!("CARGO_BIN_EXE_cp-ppo"))
        .args(["worker", "--database", &proxied, "--workers", "1"])
        .args(LEASE)
        .env("RUST_LOG", "warn")
        // The log goes to stdout.
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Three updates of several seconds each (80 epochs of 512 two-state minibatches), a
    // checkpoint after each: the worker is cut off inside the second, where it writes nothing
    // for seconds, as in a long stall or a partition.
    let created = api.create(&json!({"env": "CartPole-v1", "total_steps": 3072,
        "n_steps": 1024, "batch_size": 2, "n_epochs": 80, "n_evaluations": 3,
        "eval_episodes": 2, "certify_episodes": 0}));
    let id = created["id"].as_i64().unwrap();
    let config: TrainConfig = serde_json::from_value(created["config"].clone()).unwrap();
    let url = format!("{}/jobs/{id}", api.base);
    let checkpoints = format!("{url}/checkpoints");
    let deadline = Instant::now() + Duration::from_secs(120);
    while get(&checkpoints).as_array().unwrap().is_empty() {
        assert!(Instant::now() < deadline, "no first checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    let first = get(&url);
    assert!(
        first["worker"]
            .as_str()
            .unwrap()
            .contains(&format!(":{}/", cut_off.id())),
        "trained through the proxy: {first}"
    );

    proxy.cut();
    // Past its lease, another worker's reaper requeues the job, and that worker takes it.
    let mut other = start_worker(&db);
    wait_for(&url, Duration::from_secs(60), |j| j["attempts"] == 2);
    // The connection heals while the cut-off worker is still inside its update: its next
    // write (the heartbeat's renewal, or the update's flush) is refused by its lost lease.
    let logged_before_heal = std::fs::read_to_string(&log).unwrap_or_default().len();
    proxy.heal();
    let done = wait_for(&url, Duration::from_secs(120), |j| {
        j["status"] == "succeeded" || j["status"] == "failed"
    });
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["attempts"], 2, "taken over once: {done}");
    assert!(
        done["worker"]
            .as_str()
            .unwrap()
            .contains(&format!(":{}/", other.id())),
        "{done}"
    );
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let since_heal = &text[logged_before_heal.min(text.len())..];
        if proxy.bytes_since_heal() > 0
            && (since_heal.contains("is no longer held")
                || since_heal.contains("its lease ended before its end was stored"))
        {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the cut-off worker did not find its lease lost after the heal; its log:\n{text}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(cut_off.try_wait().unwrap(), None, "it carries on, idle");
    // Nothing of it is stored: the history is the uninterrupted run's, each checkpoint once.
    assert_history_is_the_uninterrupted_run(&api.base, id, config);
    let steps: Vec<u64> = get(&checkpoints)
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, [1024, 2048, 3072], "one checkpoint per evaluation");
    assert_eq!(get(&url)["updated_at"], done["updated_at"]);
    cut_off.kill().unwrap();
    cut_off.wait().unwrap();
    other.kill().unwrap();
    other.wait().unwrap();
    api.kill();
}
