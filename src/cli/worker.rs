//! `cp-ppo worker`: workers only, on a database that `serve` processes share with them.

use std::sync::Arc;

use clap::Args;

use cp_ppo::agent::budget::Limits;
use cp_ppo::env::remote::AddressPolicy;
use cp_ppo::events::LocalNotifier;
use cp_ppo::service::ServiceConfig;
use cp_ppo::store::{Store, StoreOptions};
use cp_ppo::worker::{HEARTBEAT, JobControl, WorkerContext, WorkerPool};

use super::{CliResult, init_log, seconds, shutdown_signal};

/// The store and the workers: what `serve` and `worker` share.
#[derive(Args)]
pub(super) struct WorkArgs {
    /// The SQLite database (created if missing).
    #[arg(long, env = "CP_PPO_DATABASE", default_value = "sqlite://cp-ppo.db")]
    pub(super) database: String,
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
    pub(super) max_attempts: u32,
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
    pub(super) fn workers(&self) -> usize {
        self.workers
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }

    pub(super) fn env_hosts(&self) -> Result<AddressPolicy, String> {
        AddressPolicy::parse(&self.allow_env_hosts).map_err(|e| format!("--allow-env-hosts: {e}"))
    }

    pub(super) fn limits(&self) -> Limits {
        let defaults = Limits::default();
        Limits {
            max_job_memory: self.max_job_memory.unwrap_or(defaults.max_job_memory),
            max_job_steps: self.max_job_steps.unwrap_or(defaults.max_job_steps),
            max_job_updates: self.max_job_updates.unwrap_or(defaults.max_job_updates),
        }
    }

    pub(super) fn store(&self) -> Result<StoreOptions, String> {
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

    pub(super) fn shutdown_grace(&self) -> Result<std::time::Duration, String> {
        seconds("--shutdown-grace", self.shutdown_grace)
    }
}

/// A process of workers only: claims, trains and certifies the jobs of the shared database
/// until Ctrl-C or SIGTERM, then checkpoints them back into the queue, as `serve` does.
pub(super) fn worker(args: WorkArgs) -> CliResult {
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
