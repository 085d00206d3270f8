//! The worker pool: N dedicated OS threads (never tokio's async threads) that claim queued jobs
//! from the store, run the trainer, persist its events in batches and announce them.
//!
//! A worker talks to the API only through the store and the notifier, plus [`JobControl`] for
//! the cancel flags of the jobs running in this process.

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::agent::budget::Limits;
use crate::agent::certify::{Certification, CertifyOptions, FrozenPolicy};
use crate::agent::eval::Evaluation;
use crate::agent::{Checkpoint, MetricPoint, Observer, Outcome, StopSignal, TrainResult, Trainer};
use crate::env::remote::AddressPolicy;
use crate::store::calibrations::{CalibrationRecord, ClaimedCalibration, JobEndCalibration};
use crate::store::notify::{Notifier, StatusEvent, StreamMessage};
use crate::store::remote_envs::EnvLookup;
use crate::store::{
    ClaimedJob, JobId, JobStatus, Lease, NewCheckpoint, Store, StoreError, StoreEvent,
};

/// Metric points are committed at least this often while a job runs (one transaction each):
/// often enough for a live dashboard, rarely enough to cost training nothing measurable.
const FLUSH_INTERVAL: Duration = Duration::from_millis(250);

/// Tries of a worker's write before a busy database fails the job: with the backoff below,
/// about 1.5 s of waits on top of SQLite's own busy timeout per try.
const STORE_TRIES: u32 = 6;
const FIRST_RETRY_DELAY: Duration = Duration::from_millis(50);

/// How often a worker renews the leases it holds (and reads its job's stored cancel, so that a
/// cancel answered by any process stops the job within this).
pub const HEARTBEAT: Duration = Duration::from_millis(500);

/// The stop signals of the work running in this process, the shutdown flag, the bell that
/// wakes idle workers when a job is queued, and the news of jobs that other processes changed.
pub struct JobControl {
    running: Mutex<HashMap<Task, Arc<StopSignal>>>,
    shutdown: AtomicBool,
    bell: (Mutex<u64>, Condvar),
    changed: tokio::sync::broadcast::Sender<JobId>,
}

impl Default for JobControl {
    fn default() -> Self {
        JobControl {
            running: Mutex::default(),
            shutdown: AtomicBool::default(),
            bell: Default::default(),
            // Lagging is harmless: a stream that lagged reads the store.
            changed: tokio::sync::broadcast::channel(1024).0,
        }
    }
}

impl JobControl {
    /// The ids of the jobs that some process changed (PostgreSQL's events; nothing on SQLite).
    pub fn changes(&self) -> tokio::sync::broadcast::Receiver<JobId> {
        self.changed.subscribe()
    }

    /// Cancels a job running here; false when it does not run here (the store's flag, which
    /// its worker reads at the start and at every flush, still reaches it).
    pub fn cancel(&self, job_id: JobId) -> bool {
        let running = self.running.lock().unwrap_or_else(|e| e.into_inner());
        running
            .get(&Task::Job(job_id))
            .map(|stop| stop.cancel())
            .is_some()
    }

    /// Whether a worker of this process runs the job (then its events reach this process's
    /// notifier; another process's reach it only through the store).
    pub fn runs_here(&self, job_id: JobId) -> bool {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .contains_key(&Task::Job(job_id))
    }

    /// Stops every worker: running jobs stop at their next rollout boundary, are
    /// checkpointed and go back to the queue.
    pub fn shutdown(&self) {
        self.shutdown.store(true, Ordering::SeqCst);
        self.each_running(StopSignal::pause);
        self.ring();
    }

    /// The shutdown's grace ran out: running work stops within a step and goes back to the
    /// queue, to resume from its latest stored checkpoint.
    pub fn abandon_all(&self) {
        self.each_running(StopSignal::abandon);
    }

    fn each_running(&self, raise: impl Fn(&StopSignal)) {
        for stop in self
            .running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
        {
            raise(stop);
        }
    }

    pub fn is_shutting_down(&self) -> bool {
        self.shutdown.load(Ordering::SeqCst)
    }

    /// A job was queued: wake idle workers.
    pub fn ring(&self) {
        let (count, bell) = &self.bell;
        *count.lock().unwrap_or_else(|e| e.into_inner()) += 1;
        bell.notify_all();
    }

    fn wait_for_work(&self, timeout: Duration) {
        let (count, bell) = &self.bell;
        let guard = count.lock().unwrap_or_else(|e| e.into_inner());
        let seen = *guard;
        let _ = bell.wait_timeout_while(guard, timeout, |c| *c == seen && !self.is_shutting_down());
    }

    fn register(&self, task: Task) -> Arc<StopSignal> {
        let stop = Arc::new(if self.is_shutting_down() {
            StopSignal::paused()
        } else {
            StopSignal::default()
        });
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(task, stop.clone());
        stop
    }

    fn unregister(&self, task: Task) {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&task);
    }
}

/// What a worker thread runs: a job (training, then its own certification) or a calibration
/// asked for over the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Task {
    Job(JobId),
    Calibration(i64),
}

/// What a worker needs.
#[derive(Clone)]
pub struct WorkerContext {
    /// This process among the store's workers (`host:pid`); each worker adds its number.
    pub process: Arc<str>,
    pub store: Store,
    pub notifier: Arc<dyn Notifier>,
    /// The service's runtime: workers block on store calls through it from their own threads.
    pub runtime: tokio::runtime::Handle,
    pub control: Arc<JobControl>,
    /// A job beyond them (queued under larger ones) fails instead of being allocated.
    pub limits: Limits,
    /// Work found running with an ended lease this many times ends failed, not requeued.
    pub max_attempts: u32,
    /// The networks the env servers of remote envs may be on.
    pub env_hosts: AddressPolicy,
}

/// Puts a remote env that work names in this process's catalog: it was registered through an
/// API process, which may be another one.
fn ensure_env(ctx: &WorkerContext, env: &str) -> Result<(), String> {
    match ctx
        .runtime
        .block_on(ctx.store.catalog_env(env, &ctx.env_hosts))
    {
        Ok(EnvLookup::Known) => Ok(()),
        Ok(EnvLookup::Unknown) => Err(format!(
            "the env {env} is neither built in nor registered (was its registration deleted?)"
        )),
        Ok(EnvLookup::Refused(message)) => Err(format!("remote env {env}: {message}")),
        Err(e) => Err(format!("reading the registration of {env} failed: {e}")),
    }
}

/// This process's name among the workers of a store: host and process id.
pub fn process_name() -> Arc<str> {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into());
    format!("{host}:{}", std::process::id()).into()
}

pub struct WorkerPool {
    handles: Vec<JoinHandle<()>>,
    reaper: tokio::task::JoinHandle<()>,
    listener: tokio::task::JoinHandle<()>,
    control: Arc<JobControl>,
}

impl WorkerPool {
    /// Starts `workers` worker threads, the reaper, which requeues the work whose lease ended
    /// (its worker's process died) every half lease, and the listener of the store's events.
    pub fn start(workers: usize, ctx: WorkerContext) -> std::io::Result<WorkerPool> {
        let handles = (0..workers)
            .map(|i| {
                let ctx = ctx.clone();
                let worker = format!("{}/{i}", ctx.process);
                std::thread::Builder::new()
                    .name(format!("cp-ppo-worker-{i}"))
                    .spawn(move || worker_loop(&ctx, &worker))
            })
            .collect::<std::io::Result<Vec<_>>>()?;
        let (runtime, control) = (ctx.runtime.clone(), ctx.control.clone());
        let listener = runtime.spawn(listen(ctx.store.clone(), control.clone()));
        let reaper = runtime.spawn(reap(ctx));
        Ok(WorkerPool {
            handles,
            reaper,
            listener,
            control,
        })
    }

    /// Graceful stop: running jobs are checkpointed at their next rollout boundary and
    /// requeued. Past `grace`, jobs still in an update stop within a step and resume from their
    /// latest stored checkpoint: the stop takes at most the grace plus about a second.
    pub async fn stop(self, grace: Duration) {
        self.control.shutdown();
        self.reaper.abort();
        self.listener.abort();
        let handles = self.handles;
        let mut joined = tokio::task::spawn_blocking(move || {
            for handle in handles {
                let _ = handle.join();
            }
        });
        if tokio::time::timeout(grace, &mut joined).await.is_err() {
            tracing::warn!(
                "jobs still running after the {grace:?} shutdown grace: stopping them now; they \
                 resume from their latest stored checkpoint"
            );
            self.control.abandon_all();
            let _ = joined.await;
        }
    }
}

/// Hears of what other processes commit (PostgreSQL): a queued job wakes the idle workers
/// here at once (they would poll within half a second), a cancel reaches a job running here
/// at once (the heartbeat would within half a second), and the streams hear of every change.
async fn listen(store: Store, control: Arc<JobControl>) {
    store
        .listen(|event| {
            let id = match event {
                StoreEvent::Queued(id) => {
                    control.ring();
                    id
                }
                StoreEvent::CancelRequested(id) => {
                    control.cancel(id);
                    id
                }
                StoreEvent::Changed(id) => id,
            };
            // None listens in a process without streams.
            let _ = control.changed.send(id);
        })
        .await;
}

/// Requeues the work whose lease ended, now and then every half lease; wakes the workers when
/// some came back.
async fn reap(ctx: WorkerContext) {
    let mut ticks = tokio::time::interval((ctx.store.lease() / 2).max(HEARTBEAT));
    ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        ticks.tick().await;
        match ctx.store.requeue_expired(ctx.max_attempts).await {
            Ok(recovery) => {
                recovery.log(ctx.max_attempts);
                if recovery.requeued > 0 {
                    ctx.control.ring();
                }
            }
            Err(e) => tracing::warn!("requeueing work whose lease ended failed: {e}"),
        }
    }
}

fn worker_loop(ctx: &WorkerContext, worker: &str) {
    while !ctx.control.is_shutting_down() {
        // Calibrations first: they are short, and someone asked for each one.
        let claimed = ctx
            .runtime
            .block_on(ctx.store.claim_calibration(worker))
            .map(|c| c.map(Work::Calibration))
            .and_then(|c| match c {
                Some(work) => Ok(Some(work)),
                None => ctx
                    .runtime
                    .block_on(ctx.store.claim_job(worker))
                    .map(|j| j.map(Work::Job)),
            });
        match claimed {
            Ok(Some(Work::Job(job))) => run_job(ctx, worker, job),
            Ok(Some(Work::Calibration(calibration))) => run_calibration(ctx, calibration),
            Ok(None) => ctx.control.wait_for_work(Duration::from_millis(500)),
            Err(e) => {
                tracing::error!("claiming work failed: {e}");
                ctx.control.wait_for_work(Duration::from_secs(1));
            }
        }
    }
}

enum Work {
    Job(ClaimedJob),
    Calibration(ClaimedCalibration),
}

/// How a job's run ended, as far as the worker is concerned.
enum JobEnd {
    Succeeded(Box<TrainResult>),
    Cancelled,
    /// Shutdown: checkpointed, back to the queue.
    Interrupted,
}

fn run_job(ctx: &WorkerContext, worker: &str, job: ClaimedJob) {
    let id = job.id;
    let stop = ctx.control.register(Task::Job(id));
    let heartbeat = Heartbeat::start(ctx, Held::Job(id, job.lease), stop.clone());
    // The store's flag wins: a cancel answered between the claim and the registration above
    // found no running job to tell, but it is stored.
    if with_retries(ctx, || ctx.store.cancel_requested(id)).unwrap_or(false) {
        stop.cancel();
    }
    publish_status(ctx, id, JobStatus::Running, None, None);
    // A panic in the trainer ends this job as failed; it never takes the server down.
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| {
        train(ctx, &job, &stop).and_then(|end| match end {
            JobEnd::Succeeded(result) => {
                certify_job_end(ctx, worker, &job, &stop, &heartbeat, result)
            }
            other => Ok(other),
        })
    }))
    .unwrap_or_else(|panic| {
        tracing::error!("job {id}: the trainer panicked: {}", panic_message(&panic));
        Err("an internal error stopped the training (details in the server's log)".into())
    });
    ctx.control.unregister(Task::Job(id));
    // The heartbeat lives on until the end is stored: the end's retries may outlast a lease.
    let lease = job.lease;
    let (status, result, error) = match outcome {
        Ok(JobEnd::Succeeded(result)) => (JobStatus::Succeeded, Some(*result), None),
        Ok(JobEnd::Cancelled) => (JobStatus::Cancelled, None, None),
        Ok(JobEnd::Interrupted) => {
            // A cancel stored meanwhile makes the requeue a cancel.
            let requeued = with_retries(ctx, || ctx.store.requeue(id, lease));
            drop(heartbeat);
            let status = match requeued {
                Ok(status) => status,
                Err(e) => return end_not_stored(id, "its requeue", &e),
            };
            publish_status(ctx, id, status, None, None);
            if status.is_terminal() {
                ctx.notifier.close(id);
            }
            return;
        }
        Err(error) => (JobStatus::Failed, None, Some(error)),
    };
    if let Some(e) = &error {
        tracing::warn!("job {id} failed: {e}");
    }
    let finished = with_retries(ctx, || {
        ctx.store
            .finish_job(id, lease, status, result.as_ref(), error.as_deref())
    });
    drop(heartbeat);
    if let Err(e) = finished {
        return end_not_stored(id, "its end", &e);
    }
    publish_status(ctx, id, status, result, error);
    ctx.notifier.close(id);
}

/// A job's end the store did not take: with the lease lost, another worker has the job (and
/// this one says nothing more of it); otherwise the reaper requeues it once its lease ends.
fn end_not_stored(id: JobId, what: &str, e: &StoreError) {
    match e {
        StoreError::LeaseLost => tracing::warn!(
            "job {id}: its lease ended before {what} was stored; it resumes from its latest \
             checkpoint wherever it is claimed next"
        ),
        e => tracing::error!("job {id}: recording {what} failed: {e}"),
    }
}

fn train(ctx: &WorkerContext, job: &ClaimedJob, stop: &StopSignal) -> Result<JobEnd, String> {
    ensure_env(ctx, &job.config.env)?;
    ctx.limits
        .check(&job.config)
        .map_err(|e| format!("the job exceeds this server's limits: {e}"))?;
    let mut trainer = match &job.checkpoint {
        Some(bytes) => {
            let checkpoint = Checkpoint::from_bytes(bytes).map_err(|e| e.to_string())?;
            let trainer = Trainer::resume(&checkpoint).map_err(|e| e.to_string())?;
            let episodes = if trainer.has_env_snapshot() {
                "its episodes continue exactly"
            } else {
                "the remote env has no snapshot, so its episodes start afresh"
            };
            log(
                ctx,
                job.id,
                format!(
                    "resumed from the checkpoint at step {}: {episodes}",
                    checkpoint.step
                ),
            );
            trainer
        }
        None => {
            let trainer = Trainer::new(job.config.clone()).map_err(|e| e.to_string())?;
            log(
                ctx,
                job.id,
                format!(
                    "started {} on {}",
                    job.config.algorithm.name(),
                    job.config.env
                ),
            );
            trainer
        }
    };
    let mut observer = StoreObserver::new(ctx, job, stop);
    let outcome = trainer.run(&mut observer, stop);
    // The points before a failure (a divergence) or a cancel are history too.
    observer.flush(None)?;
    let outcome = outcome.map_err(|e| e.to_string())?;
    match outcome {
        Outcome::Finished(result) => Ok(JobEnd::Succeeded(result)),
        _ if stop.is_cancelled() => Ok(JobEnd::Cancelled),
        // A shutdown at a rollout boundary: an exact checkpoint, the next attempt goes on from it.
        Outcome::Stopped => {
            let checkpoint = trainer.checkpoint().map_err(|e| e.to_string())?;
            observer.flush(Some(&checkpoint))?;
            Ok(JobEnd::Interrupted)
        }
        // The shutdown's grace ran out inside an update: the next attempt resumes from the
        // latest stored checkpoint, as after a crash, and recomputes the rest exactly.
        Outcome::Abandoned => Ok(JobEnd::Interrupted),
    }
}

/// The job's own certification of its final checkpoint (agent::certify), before it succeeds:
/// progress and cancel as in training; a shutdown sends the job back to the queue, and its
/// next attempt certifies again (the training is not redone: the final checkpoint resumes
/// finished). Should this end in a panic, the job's end closes the calibration too
/// (`Store::finish_job`).
fn certify_job_end(
    ctx: &WorkerContext,
    worker: &str,
    job: &ClaimedJob,
    stop: &StopSignal,
    heartbeat: &Heartbeat,
    result: Box<TrainResult>,
) -> Result<JobEnd, String> {
    let Some(options) = CertifyOptions::of_run(&job.config) else {
        return Ok(JobEnd::Succeeded(result));
    };
    let stored = |e: StoreError| store_failure(job.id, "storing the certification", &e);
    let n = ctx
        .runtime
        .block_on(ctx.store.latest_checkpoint_n(job.id))
        .map_err(stored)?
        .ok_or("the finished job has no checkpoint to certify")?;
    let checkpoint = ctx
        .runtime
        .block_on(ctx.store.checkpoint_data(job.id, n))
        .map_err(stored)?
        .ok_or("the final checkpoint vanished")?;
    let begun = match ctx.runtime.block_on(
        ctx.store
            .begin_job_end_calibration(job.id, job.lease, n, &options, worker),
    ) {
        // Another worker has the job now: this one stops, and writes nothing more.
        Err(StoreError::LeaseLost) => return Ok(JobEnd::Interrupted),
        begun => begun.map_err(stored)?,
    };
    let (record, lease) = match begun {
        JobEndCalibration::Done(_) => return Ok(JobEnd::Succeeded(result)),
        JobEndCalibration::Begun { record, lease } => (record, lease),
    };
    heartbeat.hold(Held::Calibration(record.id, lease));
    log(
        ctx,
        job.id,
        format!(
            "certifying checkpoint {n}: {} calibration and {} test episodes",
            options.episodes, options.test_episodes
        ),
    );
    match certify(ctx, &record, lease, &checkpoint, stop)? {
        CalibrationEnd::Succeeded => Ok(JobEnd::Succeeded(result)),
        CalibrationEnd::Stopped if stop.is_cancelled() => Ok(JobEnd::Cancelled),
        CalibrationEnd::Stopped => Ok(JobEnd::Interrupted),
    }
}

/// How a certification ended, as far as the worker is concerned (a failure is an Err).
enum CalibrationEnd {
    Succeeded,
    /// Cancelled, or back to the queue on shutdown.
    Stopped,
}

/// A calibration asked for over the API: certifies its checkpoint on this thread.
fn run_calibration(ctx: &WorkerContext, claimed: ClaimedCalibration) {
    let (record, lease) = (claimed.record, claimed.lease);
    let stop = ctx.control.register(Task::Calibration(record.id));
    let heartbeat = Heartbeat::start(ctx, Held::Calibration(record.id, lease), stop.clone());
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| {
        certify(ctx, &record, lease, &claimed.checkpoint, &stop)
    }));
    drop(heartbeat);
    ctx.control.unregister(Task::Calibration(record.id));
    // certify() records its own ends, failures included; a panic has not been recorded.
    if let Err(panic) = outcome {
        tracing::error!(
            "calibration {}: the certification panicked: {}",
            record.id,
            panic_message(&panic)
        );
        let error = "an internal error stopped the certification (details in the server's log)";
        let _ = end_calibration(
            ctx,
            &record,
            lease,
            JobStatus::Failed,
            None,
            Some(error.into()),
        );
    }
}

/// Runs one calibration and records how it ended (success, failure, cancel, or back to the
/// queue on shutdown). A failure, or a success the store did not take, is also returned.
fn certify(
    ctx: &WorkerContext,
    record: &CalibrationRecord,
    lease: Lease,
    checkpoint: &[u8],
    stop: &StopSignal,
) -> Result<CalibrationEnd, String> {
    publish_calibration(ctx, record.id);
    let last_report = Mutex::new(Instant::now());
    let progress = |done: usize| {
        let mut last = last_report.lock().unwrap_or_else(|e| e.into_inner());
        if last.elapsed() >= FLUSH_INTERVAL {
            *last = Instant::now();
            match ctx.runtime.block_on(ctx.store.calibration_progress(
                record.id,
                lease,
                done as u64,
            )) {
                Ok(()) => {}
                Err(StoreError::LeaseLost) => stop.abandon(),
                Err(e) => tracing::warn!("calibration {}: progress not stored: {e}", record.id),
            }
            publish_calibration(ctx, record.id);
        }
    };
    let outcome = Checkpoint::from_bytes(checkpoint)
        .map_err(|e| e.to_string())
        .and_then(|c| {
            ensure_env(ctx, &c.config().env)?;
            let policy = FrozenPolicy::from_checkpoint(&c).map_err(|e| e.to_string())?;
            Ok((c.config().alpha, policy))
        })
        .and_then(|(alpha, policy)| {
            // One thread: each worker is one core's worth of the pool.
            let certified = policy
                .certify(&record.options, 1, stop, &progress)
                .map_err(|e| e.to_string())?;
            Ok((alpha, certified))
        });
    let stored = |e: StoreError| match e {
        // Another worker has the work now: stopped here, not failed.
        StoreError::LeaseLost => Ok(CalibrationEnd::Stopped),
        e => Err(store_failure(
            record.job_id,
            "storing the certification",
            &e,
        )),
    };
    match outcome {
        Ok((alpha, Some(certification))) => end_calibration(
            ctx,
            record,
            lease,
            JobStatus::Succeeded,
            Some((&certification, alpha)),
            None,
        )
        .map_or_else(stored, |()| Ok(CalibrationEnd::Succeeded)),
        Ok((_, None)) => {
            let status = if stop.is_cancelled() {
                JobStatus::Cancelled
            } else {
                JobStatus::Queued
            };
            end_calibration(ctx, record, lease, status, None, None)
                .map_or_else(stored, |()| Ok(CalibrationEnd::Stopped))
        }
        Err(e) => {
            let error = format!("certification failed: {e}");
            let _ = end_calibration(
                ctx,
                record,
                lease,
                JobStatus::Failed,
                None,
                Some(error.clone()),
            );
            Err(error)
        }
    }
}

/// Records a calibration's end and announces it; a store failure is logged and returned.
fn end_calibration(
    ctx: &WorkerContext,
    record: &CalibrationRecord,
    lease: Lease,
    status: JobStatus,
    certification: Option<(&Certification, f64)>,
    error: Option<String>,
) -> Result<(), StoreError> {
    if let Some(e) = &error {
        tracing::warn!("calibration {} failed: {e}", record.id);
    }
    let stored = with_retries(ctx, || {
        ctx.store
            .finish_calibration(record.id, lease, status, certification, error.as_deref())
    });
    if let Err(e) = &stored {
        tracing::error!("calibration {}: recording its end failed: {e}", record.id);
    }
    publish_calibration(ctx, record.id);
    stored
}

/// Announces a calibration as stored now on its job's stream.
fn publish_calibration(ctx: &WorkerContext, id: i64) {
    if let Ok(Some(record)) = ctx.runtime.block_on(ctx.store.calibration(id)) {
        ctx.notifier
            .publish(record.job_id, StreamMessage::Calibration(record));
    }
}

/// Persists the trainer's events in batches and announces them once committed.
struct StoreObserver<'a> {
    ctx: &'a WorkerContext,
    job_id: JobId,
    lease: Lease,
    pending: Vec<MetricPoint>,
    last_flush: Instant,
    /// A store failure abandons the run and fails the job.
    failure: Option<String>,
    stop: &'a StopSignal,
}

impl<'a> StoreObserver<'a> {
    fn new(ctx: &'a WorkerContext, job: &ClaimedJob, stop: &'a StopSignal) -> Self {
        StoreObserver {
            ctx,
            job_id: job.id,
            lease: job.lease,
            pending: Vec::new(),
            last_flush: Instant::now(),
            failure: None,
            stop,
        }
    }

    /// Commits the pending points (and a checkpoint) in one transaction, then publishes them.
    fn flush(&mut self, checkpoint: Option<&Checkpoint>) -> Result<(), String> {
        if let Some(failure) = self.failure.take() {
            return Err(failure);
        }
        if self.pending.is_empty() && checkpoint.is_none() {
            return Ok(());
        }
        let train_seconds = self
            .pending
            .last()
            .map_or(0.0, |p| p.step as f64 / p.steps_per_second.max(1e-9));
        let bytes = checkpoint.map(Checkpoint::to_bytes);
        let new_checkpoint = checkpoint
            .zip(bytes.as_deref())
            .map(|(c, data)| NewCheckpoint {
                step: c.step,
                eval_reward: c.eval_reward,
                data,
            });
        let stored = with_retries(self.ctx, || {
            self.ctx.store.record_progress(
                self.job_id,
                self.lease,
                &self.pending,
                train_seconds,
                new_checkpoint,
            )
        })
        .map_err(|e| store_failure(self.job_id, "storing its progress", &e))?;
        if stored.cancel_requested {
            self.stop.cancel();
        }
        for point in self.pending.drain(..) {
            self.ctx
                .notifier
                .publish(self.job_id, StreamMessage::Metric(point));
        }
        if let Some(info) = stored.checkpoint {
            self.ctx
                .notifier
                .publish(self.job_id, StreamMessage::Checkpoint(info));
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    fn flush_or_stop(&mut self, checkpoint: Option<&Checkpoint>) {
        if let Err(e) = self.flush(checkpoint) {
            self.failure = Some(e);
            self.stop.abandon();
        }
    }
}

impl Observer for StoreObserver<'_> {
    fn metric(&mut self, point: &MetricPoint) {
        self.pending.push(point.clone());
        if self.last_flush.elapsed() >= FLUSH_INTERVAL {
            self.flush_or_stop(None);
        }
    }

    fn checkpoint(&mut self, checkpoint: &Checkpoint, _evaluation: &Evaluation) {
        self.flush_or_stop(Some(checkpoint));
    }
}

/// A lease a worker holds.
#[derive(Debug, Clone, Copy)]
enum Held {
    Job(JobId, Lease),
    Calibration(i64, Lease),
}

/// Renews the leases of one worker's work every [`HEARTBEAT`], on the runtime rather than the
/// worker's thread (an update can run for seconds between two flushes). A cancel stored by any
/// process cancels the job; a lease found lost abandons the work, whose writes the store
/// refuses from then on. Stops when dropped.
struct Heartbeat {
    held: Arc<Mutex<Vec<Held>>>,
    task: tokio::task::JoinHandle<()>,
}

impl Heartbeat {
    fn start(ctx: &WorkerContext, first: Held, stop: Arc<StopSignal>) -> Heartbeat {
        let held = Arc::new(Mutex::new(vec![first]));
        let store = ctx.store.clone();
        let leases = held.clone();
        let task = ctx.runtime.spawn(async move {
            let mut ticks = tokio::time::interval(HEARTBEAT);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                ticks.tick().await;
                let now_held = leases.lock().unwrap_or_else(|e| e.into_inner()).clone();
                for lease in now_held {
                    let renewed = match lease {
                        Held::Job(id, lease) => store.renew_job_lease(id, lease).await,
                        Held::Calibration(id, lease) => store
                            .renew_calibration_lease(id, lease)
                            .await
                            .map(|()| false),
                    };
                    match renewed {
                        Ok(true) => stop.cancel(),
                        Ok(false) => {}
                        Err(StoreError::LeaseLost) => {
                            tracing::warn!("{lease:?} is no longer held: stopping that work");
                            stop.abandon();
                            return;
                        }
                        Err(e) => tracing::warn!("renewing {lease:?} failed: {e}"),
                    }
                }
            }
        });
        Heartbeat { held, task }
    }

    /// Renews this lease too from now on.
    fn hold(&self, lease: Held) {
        self.held
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(lease);
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.task.abort();
    }
}

fn publish_status(
    ctx: &WorkerContext,
    id: JobId,
    status: JobStatus,
    result: Option<TrainResult>,
    error: Option<String>,
) {
    let (steps_done, total_steps) = match ctx.runtime.block_on(ctx.store.job(id)) {
        Ok(Some(job)) => (job.steps_done, job.config.total_steps),
        _ => (0, 0),
    };
    ctx.notifier.publish(
        id,
        StreamMessage::Status(StatusEvent {
            status,
            steps_done,
            total_steps,
            error,
            result,
        }),
    );
}

/// Runs a store call from a worker thread, again after a transient failure (a database busy
/// past its timeout, no free connection), with exponential backoff.
fn with_retries<T, F, Fut>(ctx: &WorkerContext, call: F) -> Result<T, StoreError>
where
    F: Fn() -> Fut,
    Fut: std::future::Future<Output = Result<T, StoreError>>,
{
    let mut delay = FIRST_RETRY_DELAY;
    let mut tries = 1;
    loop {
        match ctx.runtime.block_on(call()) {
            Err(e) if e.is_transient() && tries < STORE_TRIES => {
                tracing::warn!(
                    "store busy ({e}); try {tries} of {STORE_TRIES}, again in {delay:?}"
                );
                std::thread::sleep(delay);
                delay *= 2;
                tries += 1;
            }
            other => return other,
        }
    }
}

/// The job's error for a store failure while `doing`: a clean sentence; the database's own
/// text goes to the log.
fn store_failure(job_id: JobId, doing: &str, e: &StoreError) -> String {
    tracing::error!("job {job_id}: {doing} failed: {e}");
    format!("{doing} failed: {}", e.public_message())
}

fn log(ctx: &WorkerContext, id: JobId, message: String) {
    tracing::info!("job {id}: {message}");
    ctx.notifier.publish(id, StreamMessage::Log { message });
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{Algorithm, TrainConfig};
    use crate::store::CancelOutcome;
    use crate::store::notify::LocalNotifier;

    #[test]
    fn a_cancel_stored_between_the_claim_and_the_start_stops_the_job_before_it_trains() {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let url = crate::store::test_database::url(dir.path());
        let store = runtime.block_on(Store::connect(&url)).unwrap();
        let config = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let job = runtime
            .block_on(store.create_job(&config, None, 10))
            .unwrap()
            .job;
        let claimed = runtime
            .block_on(store.claim_job("test/0"))
            .unwrap()
            .unwrap();
        // The API answers the cancel now: the job is running in the store, but its worker has
        // not registered it, so no in-process signal can be raised.
        let control = Arc::new(JobControl::default());
        assert_eq!(
            runtime.block_on(store.request_cancel(job.id)).unwrap(),
            Some(CancelOutcome::Requested)
        );
        assert!(!control.cancel(job.id));
        let ctx = WorkerContext {
            process: "test".into(),
            store,
            notifier: Arc::new(LocalNotifier::new(16)),
            runtime: runtime.handle().clone(),
            control,
            limits: Limits::default(),
            max_attempts: 3,
            env_hosts: AddressPolicy::default(),
        };
        run_job(&ctx, "test/0", claimed);
        let ended = runtime.block_on(ctx.store.job(job.id)).unwrap().unwrap();
        assert_eq!(ended.status, JobStatus::Cancelled);
        assert_eq!(ended.steps_done, 0, "it never trained");
        let page = runtime
            .block_on(ctx.store.metrics_page(job.id, 0, 10))
            .unwrap();
        assert!(page.items.is_empty());
    }
}
