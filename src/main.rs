//! The `cp-ppo` command line. Thin: parses, calls the library, turns errors into a message and
//! a non-zero exit.

use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use cp_ppo::agent::budget::Limits;
use cp_ppo::agent::certify::{CertifyOptions, FrozenPolicy};
use cp_ppo::agent::config::{Calibration, CalibrationSet};
use cp_ppo::agent::eval::Evaluation;
use cp_ppo::agent::{
    Algorithm, BackendKind, Checkpoint, ConfigOverrides, MetricPoint, Observer, Outcome,
    StopSignal, Trainer,
};
use cp_ppo::env::remote::{self, AddressPolicy};
use cp_ppo::env::{self, EnvOptions, OwnedAction, Space};
use cp_ppo::experiments::{self, Experiment, ReproduceOptions};
use cp_ppo::service::{Server, ServiceConfig, TokenChoice, token_for};
use cp_ppo::store::notify::LocalNotifier;
use cp_ppo::store::{Store, StoreOptions};
use cp_ppo::worker::{HEARTBEAT, JobControl, WorkerContext, WorkerPool};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "cp-ppo",
    version,
    about = "Conformalized PPO: train, serve and inspect"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train PPO or CP-PPO on one environment with the paper's preset (Table 2).
    Train(TrainArgs),
    /// Inspect the environments.
    #[command(subcommand)]
    Env(EnvCommand),
    /// Run the training service: REST API, WebSocket stream, worker pool, SQLite store.
    Serve(ServeArgs),
    /// Run workers only: they train the jobs queued in a database that `serve` processes (with
    /// `--workers 0` or not) share with them.
    Worker(WorkArgs),
    /// Print the service's OpenAPI document.
    Openapi,
    /// Reproduce a table or figure of the paper: trains the missing runs (resumable), then
    /// writes <out>/<experiment>/ runs.jsonl, curves/, summary.md and the plots.
    Reproduce(ReproduceArgs),
    /// Certify a checkpoint: split-conformal calibration on i.i.d. episodes of the frozen
    /// policy, and the coverage on held-out ones.
    Calibrate(CalibrateArgs),
}

#[derive(Args)]
struct CalibrateArgs {
    /// A checkpoint file (`train --out DIR` writes DIR/checkpoint.cppo; the service serves
    /// GET /jobs/{id}/checkpoints/{n}).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Calibration episodes M_cal [default: the run's certify_episodes, 1000 when it is 0].
    #[arg(long)]
    episodes: Option<usize>,
    /// Held-out test episodes M_test [default: the run's certify_test_episodes].
    #[arg(long)]
    test_episodes: Option<usize>,
    /// Seed of the episodes [default: the run's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Miscoverage rate to read the certification at [default: the run's alpha].
    #[arg(long)]
    alpha: Option<f64>,
    /// Threads playing episodes (the result does not depend on it) [default: the cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Write the certification (every drawn state) to this JSON file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON line instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReproduceArgs {
    /// table3, table4, alpha, ncal, overhead; calibration (every calibration method, online) and certified (the
    /// certified calibration of every final checkpoint), not in the paper.
    experiment: Experiment,
    /// Seeds per configuration [default: 10 for table3, 5 for table4, 3 otherwise].
    #[arg(long)]
    seeds: Option<usize>,
    /// Runs trained at once, one thread each (use 1 for overhead: parallel runs share cores).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Results root; the experiment writes into <out>/<experiment>/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Override every run's total_steps (smoke runs).
    #[arg(long)]
    total_steps: Option<u64>,
    /// Train nothing: rewrite the summary and plots from the runs finished so far.
    #[arg(long)]
    no_train: bool,
}

#[derive(Args)]
struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "CP_PPO_ADDR", default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    #[command(flatten)]
    work: WorkArgs,
    /// Require `Authorization: Bearer <token>` on every route but /health. On an address other
    /// than the loopback, one is generated and printed when none is given.
    #[arg(long, env = "CP_PPO_API_TOKEN", hide_env_values = true)]
    api_token: Option<String>,
    /// Serve a non-loopback address without a token (a proxy in front does the guarding).
    #[arg(long, env = "CP_PPO_INSECURE_NO_TOKEN", conflicts_with = "api_token")]
    insecure_no_token: bool,
    /// A web origin whose pages may change state or open streams, besides the server's own
    /// (e.g. https://lab.example:3000); repeat for more.
    #[arg(long, env = "CP_PPO_ALLOWED_ORIGINS", value_delimiter = ',')]
    allowed_origin: Vec<String>,
    /// A Host name a loopback-bound server answers besides the loopback's; repeat for more.
    #[arg(long, env = "CP_PPO_ALLOWED_HOSTS", value_delimiter = ',')]
    allowed_host: Vec<String>,
    /// Refuse new jobs (429) once this many are queued.
    #[arg(long, env = "CP_PPO_MAX_QUEUED", default_value_t = 1000)]
    max_queued: i64,
    /// Multiply-adds (states x the model's parameters) one POST /predict may ask for.
    #[arg(long, env = "CP_PPO_MAX_PREDICT_WORK", default_value_t = ServiceConfig::default().max_predict_work)]
    max_predict_work: u64,
    /// Bytes of decoded checkpoints POST /predict keeps loaded.
    #[arg(long, env = "CP_PPO_PREDICTOR_CACHE_BYTES", default_value_t = ServiceConfig::default().predictor_cache_bytes)]
    predictor_cache_bytes: u64,
}

/// The store and the workers: what `serve` and `worker` share.
#[derive(Args)]
struct WorkArgs {
    /// The SQLite database (created if missing).
    #[arg(long, env = "CP_PPO_DATABASE", default_value = "sqlite://cp-ppo.db")]
    database: String,
    /// Training worker threads (default: the number of cores); `serve --workers 0` serves the
    /// API only, and queued jobs wait for a process with workers on the same database.
    #[arg(long, env = "CP_PPO_WORKERS")]
    workers: Option<usize>,
    /// Memory one job may take, in bytes (its rollout buffer, networks and minibatches, computed
    /// from its config); a bigger job is refused with a 422 [default: 2 GiB].
    #[arg(long, env = "CP_PPO_MAX_JOB_MEMORY")]
    max_job_memory: Option<u64>,
    /// Env steps one job may take, evaluation and certification included [default: 10^9].
    #[arg(long, env = "CP_PPO_MAX_JOB_STEPS")]
    max_job_steps: Option<u64>,
    /// Updates (stored metric points) one job may take [default: 100000].
    #[arg(long, env = "CP_PPO_MAX_JOB_UPDATES")]
    max_job_updates: Option<u64>,
    /// A job found with its worker gone (its lease ended) this many times ends failed instead
    /// of being requeued.
    #[arg(long, env = "CP_PPO_MAX_ATTEMPTS", default_value_t = ServiceConfig::default().max_attempts, value_parser = clap::value_parser!(u32).range(1..))]
    max_attempts: u32,
    /// Checkpoints kept per job: the newest ones, besides any a calibration refers to.
    #[arg(long, env = "CP_PPO_KEEP_CHECKPOINTS", default_value_t = StoreOptions::default().keep_checkpoints, value_parser = clap::value_parser!(u32).range(1..))]
    keep_checkpoints: u32,
    /// Largest size of the database file, in bytes; beyond it a job fails with "the database
    /// is full" and POST /jobs answers 507, as on a full disk [default: no limit].
    #[arg(long, env = "CP_PPO_MAX_DATABASE_BYTES")]
    max_database_bytes: Option<u64>,
    /// Seconds a shutdown waits for running jobs to checkpoint at a rollout boundary; after
    /// them, jobs stop within a step and resume from their latest stored checkpoint.
    #[arg(long, env = "CP_PPO_SHUTDOWN_GRACE", default_value_t = ServiceConfig::default().shutdown_grace.as_secs_f64())]
    shutdown_grace: f64,
    /// Seconds a claimed job stays with its worker without a renewal (workers renew twice a
    /// second): after a worker's process dies, its jobs resume elsewhere once this has passed.
    #[arg(long, env = "CP_PPO_LEASE_SECONDS", default_value_t = StoreOptions::default().lease.as_secs_f64())]
    lease_seconds: f64,
    /// The networks registered env servers may be on, comma-separated: networks (10.0.0.0/8),
    /// addresses, `loopback` or `any`. Registration and the workers connect nowhere else.
    #[arg(long, env = "CP_PPO_ALLOW_ENV_HOSTS", default_value = "loopback")]
    allow_env_hosts: String,
}

impl WorkArgs {
    fn workers(&self) -> usize {
        self.workers
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }

    fn env_hosts(&self) -> Result<AddressPolicy, String> {
        AddressPolicy::parse(&self.allow_env_hosts).map_err(|e| format!("--allow-env-hosts: {e}"))
    }

    fn limits(&self) -> Limits {
        let defaults = Limits::default();
        Limits {
            max_job_memory: self.max_job_memory.unwrap_or(defaults.max_job_memory),
            max_job_steps: self.max_job_steps.unwrap_or(defaults.max_job_steps),
            max_job_updates: self.max_job_updates.unwrap_or(defaults.max_job_updates),
        }
    }

    fn store(&self) -> Result<StoreOptions, String> {
        // Four heartbeats at least, so that one late renewal does not lose a live job; a day at
        // most, past which a dead worker's jobs would wait for nothing.
        let shortest = 4.0 * HEARTBEAT.as_secs_f64();
        if !(shortest..=86_400.0).contains(&self.lease_seconds) {
            return Err(format!(
                "--lease-seconds {} is outside the allowed range [{shortest}, 86400]",
                self.lease_seconds
            ));
        }
        Ok(StoreOptions {
            keep_checkpoints: self.keep_checkpoints,
            max_bytes: self.max_database_bytes,
            lease: seconds("--lease-seconds", self.lease_seconds)?,
        })
    }

    fn shutdown_grace(&self) -> Result<std::time::Duration, String> {
        seconds("--shutdown-grace", self.shutdown_grace)
    }
}

fn seconds(flag: &str, value: f64) -> Result<std::time::Duration, String> {
    std::time::Duration::try_from_secs_f64(value).map_err(|e| format!("{flag} {value}: {e}"))
}

#[derive(Args)]
struct TrainArgs {
    /// Environment id, e.g. CartPole-v1 (or "env" in --config).
    #[arg(long)]
    env: Option<String>,
    /// Keyword arguments of gymnasium.make as JSON, e.g. '{"continuous": true}'.
    #[arg(long, value_parser = parse_env_options)]
    env_options: Option<EnvOptions>,
    /// ppo or cp-ppo [default: "algorithm" in --config, else cp-ppo].
    #[arg(long)]
    algo: Option<Algorithm>,
    #[arg(long)]
    seed: Option<u64>,
    #[arg(long)]
    total_steps: Option<u64>,
    /// Miscoverage rate in (0, 1).
    #[arg(long)]
    alpha: Option<f64>,
    /// Adaptive entropy scale lambda (eq. 6).
    #[arg(long)]
    lambda: Option<f64>,
    /// Calibration window size N_cal.
    #[arg(long)]
    n_cal: Option<usize>,
    /// How q-hat follows the stream: window (the paper), aci or quantile_tracking.
    #[arg(long, value_parser = serde_name::<Calibration>)]
    calibration: Option<Calibration>,
    /// The calibration set: fifo (the paper's newest N_cal tuples) or spread (over the rollout).
    #[arg(long, value_parser = serde_name::<CalibrationSet>)]
    calibration_set: Option<CalibrationSet>,
    /// JSON file with further overrides of any config field (SB3 names), e.g. {"n_envs": 8}.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Backend running the networks: flex or ndarray.
    #[arg(long, value_parser = serde_name::<BackendKind>)]
    backend: Option<BackendKind>,
    /// Continue from a checkpoint file written by --out (its config wins).
    #[arg(long, conflicts_with = "config")]
    resume: Option<PathBuf>,
    /// Directory for metrics.jsonl, summary.json, config.json and the final checkpoint.
    #[arg(long)]
    out: Option<PathBuf>,
    /// One JSON line per evaluation, then a summary line, on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum EnvCommand {
    /// Set a physical state and step actions; reads {"env", "state", "actions"} on stdin.
    Replay,
    /// Play episodes with a seeded policy; one {"return", "length"} line per episode.
    Stats(StatsArgs),
    /// Check an env server against the protocol (docs/ENV_PROTOCOL.md): one line per check,
    /// a non-zero exit when any fails.
    Check(CheckArgs),
    /// Env steps per second through an env server, as a training run steps it; one JSON line.
    Bench(BenchArgs),
}

#[derive(Args)]
struct CheckArgs {
    /// host:port of the env server.
    address: String,
    /// Envs on the vector connections.
    #[arg(long, default_value_t = 4)]
    num_envs: usize,
    /// Vector steps of random actions.
    #[arg(long, default_value_t = 500)]
    steps: usize,
}

#[derive(Args)]
struct BenchArgs {
    /// host:port of the env server.
    address: String,
    #[arg(long, default_value_t = 8)]
    num_envs: usize,
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
}

#[derive(Args)]
struct StatsArgs {
    #[arg(long)]
    env: String,
    /// Keyword arguments of gymnasium.make as JSON, e.g. '{"enable_wind": true}'.
    #[arg(long, value_parser = parse_env_options)]
    env_options: Option<EnvOptions>,
    #[arg(long, value_enum, default_value = "random")]
    policy: StatsPolicy,
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Clone, Copy, ValueEnum)]
enum StatsPolicy {
    Random,
    Heuristic,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Train(args) => train(args),
        Command::Env(EnvCommand::Replay) => replay(),
        Command::Env(EnvCommand::Stats(args)) => stats(args),
        Command::Env(EnvCommand::Check(args)) => check_env_server(args),
        Command::Env(EnvCommand::Bench(args)) => bench_env_server(args),
        Command::Serve(args) => serve(args),
        Command::Worker(args) => worker(args),
        Command::Openapi => openapi(),
        Command::Reproduce(args) => reproduce(args),
        Command::Calibrate(args) => calibrate(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

type CliResult = Result<(), String>;

/// The env server's addresses: any host the operator names on the command line.
fn env_server(address: &str) -> Result<Vec<std::net::SocketAddr>, String> {
    AddressPolicy::parse("any")?.resolve(address)
}

fn check_env_server(args: CheckArgs) -> CliResult {
    let checks = remote::conformance::check(&env_server(&args.address)?, args.num_envs, args.steps);
    let failed = checks.iter().filter(|c| c.failure.is_some()).count();
    for check in &checks {
        match &check.failure {
            None => println!("ok    {}", check.name),
            Some(why) => println!("FAIL  {}\n      {why}", check.name),
        }
    }
    println!("{} passed, {failed} failed", checks.len() - failed);
    if failed > 0 {
        return Err(format!(
            "{} does not follow the env-server protocol",
            args.address
        ));
    }
    Ok(())
}

fn bench_env_server(args: BenchArgs) -> CliResult {
    let addresses = env_server(&args.address)?;
    let spec = remote::probe(&addresses, remote::DEFAULT_TIMEOUT).map_err(|(_, m)| m)?;
    let limit = (spec.max_episode_steps == 0).then_some(1000);
    let registration = remote::Registration::from_spec(
        "bench",
        &args.address,
        spec,
        limit,
        remote::DEFAULT_TIMEOUT,
    )?;
    let env_name = registration.env_name.clone();
    let known = Arc::new(remote::KnownEnv::new(registration, addresses));
    let rate = remote::conformance::bench(
        known,
        args.num_envs,
        std::time::Duration::from_secs_f64(args.seconds),
    )?;
    println!(
        "{}",
        serde_json::json!({"env": env_name, "n_envs": args.num_envs, "env_steps_per_second": rate})
    );
    Ok(())
}

fn init_log() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,sqlx=warn".into()),
        )
        // Colour codes only for a terminal, not for a container's log or a file.
        .with_ansi(std::io::stdout().is_terminal())
        .init();
}

fn serve(args: ServeArgs) -> CliResult {
    init_log();
    let work = &args.work;
    let workers = work.workers();
    let token = token_for(args.addr, args.api_token, args.insecure_no_token);
    if let TokenChoice::Generated(token) = &token {
        // On stderr, where a container's log and a terminal show it, and once.
        eprintln!(
            "cp-ppo: {} is not a loopback address and no --api-token was given, so this token \
             was generated; send it as `Authorization: Bearer {token}`, open the dashboard at \
             http://{}/?token={token}, or pass --api-token (or --insecure-no-token)",
            args.addr, args.addr
        );
    }
    let config = ServiceConfig {
        api_token: token.token(),
        allowed_origins: args.allowed_origin,
        allowed_hosts: args.allowed_host,
        max_queued: args.max_queued,
        limits: work.limits(),
        max_attempts: work.max_attempts,
        max_predict_work: args.max_predict_work,
        predictor_cache_bytes: args.predictor_cache_bytes,
        store: work.store()?,
        shutdown_grace: work.shutdown_grace()?,
        env_hosts: work.env_hosts()?,
        ..Default::default()
    };
    let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let server = Server::start(args.addr, &work.database, workers, config)
            .await
            .map_err(|e| format!("cannot start the service: {e}"))?;
        tracing::info!(
            "cp-ppo serving on http://{} with {workers} worker(s), database {}",
            server.addr,
            work.database
        );
        shutdown_signal().await;
        tracing::info!("shutting down: checkpointing running jobs");
        server.stop().await;
        Ok(())
    })
}

/// A process of workers only: claims, trains and certifies the jobs of the shared database
/// until Ctrl-C or SIGTERM, then checkpoints them back into the queue, as `serve` does.
fn worker(args: WorkArgs) -> CliResult {
    init_log();
    let workers = args.workers();
    if workers == 0 {
        return Err("--workers must be at least 1 for a worker process".into());
    }
    let options = args.store()?;
    let grace = args.shutdown_grace()?;
    let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let store = Store::connect_with(&args.database, options)
            .await
            .map_err(|e| format!("cannot open the database {}: {e}", args.database))?;
        let ctx = WorkerContext {
            process: cp_ppo::worker::process_name(),
            store,
            notifier: Arc::new(LocalNotifier::new(16)),
            runtime: tokio::runtime::Handle::current(),
            control: Arc::new(JobControl::default()),
            limits: args.limits(),
            max_attempts: args.max_attempts,
            env_hosts: args.env_hosts()?,
        };
        let process = ctx.process.clone();
        let pool = WorkerPool::start(workers, ctx).map_err(|e| e.to_string())?;
        tracing::info!(
            "cp-ppo worker {process}: {workers} worker(s) on {}",
            args.database
        );
        shutdown_signal().await;
        tracing::info!("shutting down: checkpointing running jobs");
        pool.stop(grace).await;
        Ok(())
    })
}

/// Ctrl-C or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => return ctrl_c.await.unwrap_or(()),
            };
        tokio::select! {
            _ = ctrl_c => {},
            _ = term.recv() => {},
        }
    }
    #[cfg(not(unix))]
    ctrl_c.await.unwrap_or(());
}

fn reproduce(args: ReproduceArgs) -> CliResult {
    if args.jobs == 0 || args.seeds == Some(0) {
        return Err("--jobs and --seeds must be at least 1".into());
    }
    let options = ReproduceOptions {
        experiment: args.experiment,
        seeds: args.seeds,
        jobs: args.jobs,
        out: args.out,
        total_steps: args.total_steps,
        show_bar: std::io::stderr().is_terminal(),
        train: !args.no_train,
    };
    let done = experiments::reproduce(&options).map_err(|e| e.to_string())?;
    let runs = &done.runs;
    eprintln!(
        "{}: {} run(s) trained, {} already finished",
        done.dir.display(),
        runs.ran,
        runs.skipped
    );
    if runs.untrained > 0 {
        eprintln!(
            "{} run(s) of the plan not trained yet (--no-train); the summary has the others",
            runs.untrained
        );
    }
    for path in std::iter::once(&done.summary).chain(&done.plots) {
        eprintln!("wrote {}", path.display());
    }
    if runs.failed.is_empty() {
        Ok(())
    } else {
        let failed: Vec<String> = runs
            .failed
            .iter()
            .map(|(id, e)| format!("{id}: {e}"))
            .collect();
        Err(format!(
            "{} run(s) failed:\n{}",
            failed.len(),
            failed.join("\n")
        ))
    }
}

fn calibrate(args: CalibrateArgs) -> CliResult {
    let path = &args.checkpoint;
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let checkpoint =
        Checkpoint::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let config = checkpoint.config();
    let options = CertifyOptions::asked(config, args.episodes, args.test_episodes, args.seed);
    let alpha = args.alpha.unwrap_or(config.alpha);
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(format!(
            "--alpha {alpha} is outside the allowed range (0, 1)"
        ));
    }
    if args.threads == Some(0) {
        return Err("--threads must be at least 1".into());
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let policy = FrozenPolicy::from_checkpoint(&checkpoint).map_err(|e| e.to_string())?;
    let total = (options.episodes + options.test_episodes) as u64;
    let bar = progress_bar(total, args.json);
    bar.set_message("episodes");
    let progress = |done: usize| bar.set_position(done as u64);
    let certification = policy
        .certify(&options, threads, &StopSignal::default(), &progress)
        .map_err(|e| e.to_string())?
        .ok_or("the certification was cancelled")?;
    bar.finish_and_clear();
    if let Some(out) = &args.out {
        let json = serde_json::to_vec(&certification).map_err(|e| e.to_string())?;
        write_file(out, &json)?;
    }
    let level = certification.level(alpha);
    if args.json {
        let summary = serde_json::json!({
            "env": config.env, "algorithm": config.algorithm.name(), "step": checkpoint.step,
            "episodes": options.episodes, "test_episodes": options.test_episodes,
            "seed": options.seed, "uncertainty_head": certification.uncertainty_head,
            "env_steps": certification.env_steps, "seconds": certification.seconds,
            "level": level,
        });
        println!("{summary}");
    } else {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        eprintln!(
            "{} {} at step {}: certified q-hat {} at alpha {alpha} from {} episodes | test \
             coverage {} [{}, {}] over {} episodes (target >= {:.3}) | median width {} | {} env \
             steps, {:.1} s",
            config.env,
            config.algorithm.name(),
            checkpoint.step,
            opt(level.q_hat),
            level.n,
            opt(level.test_coverage),
            opt(level.test_coverage_low),
            opt(level.test_coverage_high),
            level.test_n,
            1.0 - alpha,
            opt(level.median_width),
            certification.env_steps,
            certification.seconds
        );
    }
    Ok(())
}

fn openapi() -> CliResult {
    let doc = cp_ppo::service::openapi()
        .to_pretty_json()
        .map_err(|e| e.to_string())?;
    println!("{doc}");
    Ok(())
}

fn train(args: TrainArgs) -> CliResult {
    let mut trainer = match &args.resume {
        Some(path) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let checkpoint = Checkpoint::from_bytes(&bytes).map_err(|e| e.to_string())?;
            Trainer::resume(&checkpoint).map_err(|e| e.to_string())?
        }
        None => Trainer::new(overrides(&args)?.resolve().map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?,
    };
    let out = args.out.as_deref();
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let config = serde_json::to_string_pretty(trainer.config()).map_err(|e| e.to_string())?;
        write_file(&dir.join("config.json"), config.as_bytes())?;
    }
    let total = trainer.config().total_steps;
    let bar = progress_bar(total, args.json);
    bar.set_position(trainer.progress().steps.min(total));
    let mut observer = CliObserver::new(out, args.json, bar.clone(), trainer.progress().steps)?;
    let outcome = trainer
        .run(&mut observer, &StopSignal::default())
        .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    observer.flush_error()?;
    let Outcome::Finished(result) = outcome else {
        return Err("training was cancelled".into());
    };
    let summary = serde_json::to_string(&result).map_err(|e| e.to_string())?;
    if let Some(dir) = out {
        write_file(&dir.join("summary.json"), summary.as_bytes())?;
        let checkpoint = trainer.checkpoint().map_err(|e| e.to_string())?;
        write_file(&dir.join("checkpoint.cppo"), &checkpoint.to_bytes())?;
    }
    if args.json {
        println!("{summary}");
    } else {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        eprintln!(
            "{} {} seed {}: final reward {:.1} +- {:.1} | coverage online {} window {} eval {} | q-hat {} | {:.0} steps/s, {:.1} s",
            result.env,
            result.algorithm,
            result.seed,
            result.final_reward,
            result.final_reward_std,
            opt(result.coverage_online),
            opt(result.coverage_window),
            opt(result.coverage_eval),
            opt(result.q_hat),
            result.steps_per_second,
            result.wall_seconds
        );
    }
    Ok(())
}

fn overrides(args: &TrainArgs) -> Result<ConfigOverrides, String> {
    let mut o = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => ConfigOverrides::default(),
    };
    // A flag that is given wins over the file; one that is not leaves the file's value.
    macro_rules! take {
        ($($field:ident <- $arg:expr),*) => { $(if let Some(v) = $arg { o.$field = Some(v); })* };
    }
    take!(env <- args.env.clone(), algorithm <- args.algo, seed <- args.seed,
          total_steps <- args.total_steps, alpha <- args.alpha,
          exploration_lambda <- args.lambda, n_cal <- args.n_cal,
          env_options <- args.env_options.clone(), backend <- args.backend,
          calibration <- args.calibration, calibration_set <- args.calibration_set);
    if o.env.is_none() {
        return Err("no environment: give --env, or \"env\" in the --config file".into());
    }
    Ok(o)
}

/// A flag's value by the serde name of `T` (the names the config files and the API use).
fn serde_name<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(text.to_string())).map_err(|e| e.to_string())
}

fn progress_bar(total: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Streams metrics to the terminal and to `--out`.
struct CliObserver {
    json: bool,
    bar: ProgressBar,
    metrics: Option<std::io::BufWriter<std::fs::File>>,
    error: Option<String>,
}

impl CliObserver {
    fn new(
        out: Option<&Path>,
        json: bool,
        bar: ProgressBar,
        resumed_at: u64,
    ) -> Result<Self, String> {
        let metrics = match out {
            Some(dir) => {
                let path = dir.join("metrics.jsonl");
                // A resumed run appends to the history it continues.
                let file = std::fs::OpenOptions::new()
                    .create(true)
                    .append(resumed_at > 0)
                    .write(true)
                    .truncate(resumed_at == 0)
                    .open(&path)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                Some(std::io::BufWriter::new(file))
            }
            None => None,
        };
        Ok(CliObserver {
            json,
            bar,
            metrics,
            error: None,
        })
    }

    fn flush_error(&mut self) -> CliResult {
        if let Some(w) = self.metrics.as_mut() {
            w.flush().map_err(|e| e.to_string())?;
        }
        self.error.take().map_or(Ok(()), Err)
    }
}

impl Observer for CliObserver {
    fn metric(&mut self, point: &MetricPoint) {
        self.bar
            .set_position(point.step.min(self.bar.length().unwrap_or(u64::MAX)));
        if let Some(reward) = point.eval_reward_mean {
            let q = point
                .q_hat
                .map_or(String::new(), |q| format!("  q-hat {q:.2}"));
            self.bar.set_message(format!("eval {reward:.1}{q}"));
        }
        let line = match serde_json::to_string(point) {
            Ok(line) => line,
            Err(e) => {
                self.error = Some(e.to_string());
                return;
            }
        };
        if self.json && point.eval_reward_mean.is_some() {
            println!("{line}");
        }
        if let Some(w) = self.metrics.as_mut()
            && let Err(e) = writeln!(w, "{line}")
        {
            self.error.get_or_insert(e.to_string());
        }
    }

    fn checkpoint(&mut self, _checkpoint: &Checkpoint, _evaluation: &Evaluation) {}
}

fn write_file(path: &Path, bytes: &[u8]) -> CliResult {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplayInput {
    env: String,
    state: Vec<f64>,
    actions: Vec<serde_json::Value>,
}

fn replay() -> CliResult {
    let mut input = String::new();
    for line in std::io::stdin().lock().lines() {
        input.push_str(&line.map_err(|e| format!("cannot read stdin: {e}"))?);
        input.push('\n');
    }
    let request: ReplayInput = serde_json::from_str(&input).map_err(|e| {
        format!(
            r#"stdin must be one JSON object {{"env": ID, "state": [..], "actions": [..]}}: {e}"#
        )
    })?;
    let mut env = env::make(&request.env).map_err(|e| e.to_string())?;
    env.reset(Some(0)).map_err(|e| e.to_string())?;
    env.set_state(&request.state).map_err(|e| e.to_string())?;
    let space = env.action_space();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for (i, raw) in request.actions.iter().enumerate() {
        let parsed = parse_action(&space, raw).map_err(|e| format!("action {i}: {e}"))?;
        let step = env
            .step(parsed.as_action())
            .map_err(|e| format!("action {i}: {e}"))?;
        let obs: Vec<f64> = step.obs.iter().map(|&x| x as f64).collect();
        let line = serde_json::json!({
            "obs": obs, "reward": step.reward, "terminated": step.terminated, "truncated": step.truncated,
        });
        writeln!(out, "{line}").map_err(|e| e.to_string())?;
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(())
}

/// An action parsed from JSON, owning its values.
fn parse_action(space: &Space, raw: &serde_json::Value) -> Result<OwnedAction, String> {
    match space {
        Space::Discrete { n } => raw
            .as_u64()
            .filter(|&a| (a as usize) < *n)
            .map(|a| OwnedAction::Discrete(a as usize))
            .ok_or_else(|| format!("{raw} is not an integer in [0, {})", n)),
        Space::Box { low, .. } => {
            let values: Option<Vec<f32>> = raw.as_array().map(|a| {
                a.iter()
                    .filter_map(|v| v.as_f64().map(|x| x as f32))
                    .collect()
            });
            match values {
                Some(v)
                    if v.len() == low.len()
                        && raw.as_array().is_some_and(|a| a.len() == v.len()) =>
                {
                    Ok(OwnedAction::Continuous(v))
                }
                _ => Err(format!("{raw} is not a list of {} numbers", low.len())),
            }
        }
    }
}

/// `--env-options`: a JSON object.
fn parse_env_options(text: &str) -> Result<EnvOptions, String> {
    serde_json::from_str(text).map_err(|e| format!("not a JSON object of options: {e}"))
}

fn stats(args: StatsArgs) -> CliResult {
    let options = args.env_options.unwrap_or_default();
    let mut env = env::make_with(&args.env, &options).map_err(|e| e.to_string())?;
    if let StatsPolicy::Heuristic = args.policy
        && env::heuristic_controller(env.as_ref()).is_none()
    {
        return Err(format!(
            "{} has no heuristic controller; heuristic controllers exist for LunarLander-v3 and BipedalWalker-v3",
            args.env
        ));
    }
    if args.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let space = env.action_space();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for episode in 0..args.episodes {
        // Seed once, then let the env's stream continue, as a Gymnasium script would.
        let mut obs = env
            .reset((episode == 0).then_some(args.seed))
            .map_err(|e| e.to_string())?;
        let mut controller = match args.policy {
            StatsPolicy::Heuristic => env::heuristic_controller(env.as_ref()),
            StatsPolicy::Random => None,
        };
        let (mut ret, mut length) = (0.0f64, 0usize);
        let truncated = loop {
            let action = match &mut controller {
                Some(controller) => controller.act(&obs),
                None => space.sample(&mut rng),
            };
            let step = env.step(action.as_action()).map_err(|e| e.to_string())?;
            ret += step.reward;
            length += 1;
            obs = step.obs;
            if step.terminated || step.truncated {
                break step.truncated;
            }
        };
        writeln!(
            out,
            "{}",
            serde_json::json!({"return": ret, "length": length, "truncated": truncated})
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn train_args(flags: &[&str]) -> TrainArgs {
        let cli = Cli::try_parse_from([["cp-ppo", "train"].as_slice(), flags].concat()).unwrap();
        match cli.command {
            Command::Train(args) => args,
            _ => unreachable!(),
        }
    }

    #[test]
    fn a_given_flag_overrides_the_config_file_and_one_not_given_leaves_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("config.json");
        std::fs::write(
            &file,
            r#"{"env": "Pendulum-v1", "algorithm": "ppo", "seed": 4, "backend": "flex"}"#,
        )
        .unwrap();
        let file = file.to_str().unwrap();

        let from_file = overrides(&train_args(&["--config", file]))
            .unwrap()
            .resolve()
            .unwrap();
        assert_eq!(
            from_file.env, "Pendulum-v1",
            "--env is optional with a file"
        );
        assert_eq!(
            from_file.algorithm,
            Algorithm::Ppo,
            "the file's algorithm stays"
        );
        assert_eq!(from_file.seed, 4);

        let flags = [
            "--config",
            file,
            "--algo",
            "cp-ppo",
            "--seed",
            "9",
            "--env",
            "CartPole-v1",
        ];
        let overridden = overrides(&train_args(&flags)).unwrap().resolve().unwrap();
        assert_eq!(
            (
                overridden.env.as_str(),
                overridden.algorithm,
                overridden.seed
            ),
            ("CartPole-v1", Algorithm::CpPpo, 9)
        );
        assert_eq!(
            train_args(&["--env", "CartPole-v1", "--backend", "ndarray"]).backend,
            Some(BackendKind::Ndarray)
        );
        let error = overrides(&train_args(&["--seed", "1"])).unwrap_err();
        assert!(error.contains("--env"), "{error}");
    }
}
