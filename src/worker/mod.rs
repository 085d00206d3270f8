//! The worker pool: N dedicated OS threads (never tokio's async threads) that claim tasks from
//! the store's one queue ([`crate::store::queue`]) and run them, whatever their kind, through
//! [`run_task`]: a training ([`train`]) or a certification ([`certify`]), each holding its lease
//! ([`lease`]) until its end is stored.
//!
//! A worker talks to the API only through the store and the notifier, plus [`JobControl`] for
//! the cancel flags of the work running in this process.

mod certify;
mod lease;
mod train;

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use lease::{Heartbeat, with_retries};

use crate::agent::budget::Limits;
use crate::agent::certify::{Certification, CertifyError, CertifyOptions};
use crate::agent::config::ConfigError;
use crate::agent::error::TrainError;
use crate::agent::stop::StopSignal;
use crate::agent::trainer::TrainResult;
use crate::env::remote::AddressPolicy;
use crate::events::{Notifier, StatusEvent, StreamMessage};
use crate::store::calibrations::CalibrationId;
use crate::store::jobs::{JobId, TrainingEnd};
use crate::store::queue::{ClaimedTask, Lease, Work};
use crate::store::remote_envs::EnvLookup;
use crate::store::{JobStatus, Store, StoreError, StoreEvent};

/// Metric points are committed at least this often while a job runs (one transaction each):
/// often enough for a live dashboard, rarely enough to cost training nothing measurable.
const FLUSH_INTERVAL: Duration = Duration::from_millis(250);

/// Tries of a worker's write before a busy database fails the job: with the backoff below,
/// about 1.5 s of waits on top of SQLite's own busy timeout per try.
const STORE_TRIES: u32 = 6;
const FIRST_RETRY_DELAY: Duration = Duration::from_millis(50);

/// How often a worker renews the lease it holds (and reads its job's stored cancel, so that a
/// cancel answered by any process stops the job within this).
pub const HEARTBEAT: Duration = Duration::from_millis(500);

/// The stop signals of the work running in this process, the shutdown flag, the bell that
/// wakes idle workers when a job is queued, and the news of jobs that other processes changed.
pub struct JobControl {
    running: Mutex<HashMap<Lease, Running>>,
    shutdown: AtomicBool,
    bell: (Mutex<u64>, Condvar),
    changed: tokio::sync::broadcast::Sender<JobId>,
}

/// A task running in this process: its stop, and the job it is a stage of (whose cancel stops
/// it).
struct Running {
    stage_of: Option<JobId>,
    stop: Arc<StopSignal>,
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
        let mut found = false;
        for task in running.values().filter(|t| t.stage_of == Some(job_id)) {
            task.stop.cancel();
            found = true;
        }
        found
    }

    /// Whether a worker of this process runs the job (then its events reach this process's
    /// notifier; another process's reach it only through the store).
    pub fn runs_here(&self, job_id: JobId) -> bool {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
            .any(|t| t.stage_of == Some(job_id))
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
        for task in self
            .running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
        {
            raise(&task.stop);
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

    fn register(&self, lease: Lease, stage_of: Option<JobId>) -> Arc<StopSignal> {
        let stop = Arc::new(if self.is_shutting_down() {
            StopSignal::paused()
        } else {
            StopSignal::default()
        });
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(
                lease,
                Running {
                    stage_of,
                    stop: stop.clone(),
                },
            );
        stop
    }

    fn unregister(&self, lease: Lease) {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&lease);
    }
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
fn ensure_env(ctx: &WorkerContext, env: &str) -> Result<(), TaskError> {
    match ctx
        .runtime
        .block_on(ctx.store.catalog_env(env, &ctx.env_hosts))
    {
        Ok(EnvLookup::Known) => Ok(()),
        Ok(EnvLookup::Unknown) => Err(TaskError::EnvUnknown(env.into())),
        Ok(EnvLookup::Refused(message)) => Err(TaskError::EnvRefused {
            env: env.into(),
            message,
        }),
        Err(e) => Err(TaskError::store("reading the env's registration")(e)),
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
                // Runs held at a rung wait for a call that may never come from a training: a
                // run ended here or by a cancel while queued, a call lost to a crash or a
                // restart. Every tick looks (one query when nothing is held).
                match ctx.store.advance_held_sweeps().await {
                    Ok(moved) if moved => ctx.control.ring(),
                    Ok(_) => {}
                    Err(e) => tracing::warn!("deciding the sweeps' held rungs failed: {e}"),
                }
            }
            Err(e) => tracing::warn!("requeueing work whose lease ended failed: {e}"),
        }
    }
}

fn worker_loop(ctx: &WorkerContext, worker: &str) {
    while !ctx.control.is_shutting_down() {
        match ctx.runtime.block_on(ctx.store.claim(worker)) {
            Ok(Some(task)) => run_task(ctx, task),
            Ok(None) => ctx.control.wait_for_work(Duration::from_millis(500)),
            Err(e) => {
                tracing::error!("claiming work failed: {e}");
                ctx.control.wait_for_work(Duration::from_secs(1));
            }
        }
    }
}

/// Why a task failed, typed until its record turns it into the sentence a user reads.
#[derive(Debug, thiserror::Error)]
enum TaskError {
    #[error("the env {0} is neither built in nor registered (was its registration deleted?)")]
    EnvUnknown(String),
    #[error("remote env {env}: {message}")]
    EnvRefused { env: String, message: String },
    #[error("the job exceeds this server's limits: {0}")]
    Limits(ConfigError),
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error("certification failed: {0}")]
    Certify(#[from] CertifyError),
    /// The database's own text goes to the log; the record says what was being done.
    #[error("{doing} failed: {}", .source.public_message())]
    Store {
        doing: &'static str,
        source: StoreError,
    },
    #[error("an internal error stopped the {0} (details in the server's log)")]
    Panicked(&'static str),
}

impl TaskError {
    /// The error of a store call made while `doing`, logged with the database's own text.
    fn store(doing: &'static str) -> impl Fn(StoreError) -> TaskError {
        move |source| {
            tracing::error!("{doing} failed: {source}");
            TaskError::Store { doing, source }
        }
    }
}

/// How a task's run ended, as far as the worker is concerned (a failure is a [`TaskError`]).
enum TaskEnd {
    Trained {
        result: Box<TrainResult>,
        /// The job's own certification of its final checkpoint, when it has one.
        certify: Option<CertifyOptions>,
    },
    Certified {
        certification: Box<Certification>,
        /// The job's: the level the calibration's summary reads the certification at.
        alpha: f64,
    },
    Cancelled,
    /// Shutdown, or a lease found lost: back to the queue (a training checkpointed first).
    Interrupted,
}

/// Runs a claimed task to its end, whatever its kind, and stores and announces the end.
fn run_task(ctx: &WorkerContext, task: ClaimedTask) {
    let job_stage = task.job_stage();
    let ClaimedTask {
        lease,
        job_id,
        work,
    } = task;
    let stop = ctx.control.register(lease, job_stage.then_some(job_id));
    let heartbeat = Heartbeat::start(ctx, lease, stop.clone());
    // The store's flag wins: a cancel answered between the claim and the registration above
    // found no running work to tell, but it is stored.
    if job_stage && with_retries(ctx, || ctx.store.cancel_requested(job_id)).unwrap_or(false) {
        stop.cancel();
    }
    if job_stage {
        publish_status(ctx, job_id);
    }
    // A panic in the work ends the task as failed; it never takes the server down.
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| match &work {
        Work::Train { config, checkpoint } => {
            train::run(ctx, lease, job_id, config, checkpoint.as_deref(), &stop)
        }
        Work::Certify { record, checkpoint } => certify::run(ctx, lease, record, checkpoint, &stop),
    }))
    .unwrap_or_else(|panic| {
        let what = match work {
            Work::Train { .. } => "training",
            Work::Certify { .. } => "certification",
        };
        tracing::error!("{lease}: the {what} panicked: {}", panic_message(&panic));
        Err(TaskError::Panicked(what))
    });
    ctx.control.unregister(lease);
    let calibration = match &work {
        Work::Certify { record, .. } => Some(record.id),
        Work::Train { .. } => None,
    };
    // The heartbeat lives on until the end is stored: the end's retries may outlast a lease.
    let stored = store_end(ctx, lease, outcome);
    drop(heartbeat);
    // A training's end (whatever it was) may be the last a rung of its sweep waited for.
    if stored.is_ok() && matches!(work, Work::Train { .. }) {
        match with_retries(ctx, || ctx.store.advance_sweep(job_id)) {
            Ok(advance) if !advance.released.is_empty() => ctx.control.ring(),
            Ok(_) => {}
            Err(e) => tracing::warn!("job {job_id}: its sweep's rung: {e}"),
        }
    }
    match stored {
        Ok(()) => {
            if let Some(id) = calibration {
                publish_calibration(ctx, id);
            }
            if job_stage {
                publish_status(ctx, job_id);
            }
        }
        Err(StoreError::LeaseLost) => tracing::warn!(
            "{lease} (job {job_id}): its lease ended before its end was stored; it runs again \
             wherever it is claimed next"
        ),
        Err(e) => tracing::error!("{lease} (job {job_id}): recording its end failed: {e}"),
    }
}

/// Stores how a task ended: what it produced, its failure, its cancel, or its way back to the
/// queue (which a stored cancel of its job makes a cancel).
fn store_end(
    ctx: &WorkerContext,
    lease: Lease,
    outcome: Result<TaskEnd, TaskError>,
) -> Result<(), StoreError> {
    let end = match outcome {
        Ok(end) => end,
        Err(error) => {
            let error = error.to_string();
            tracing::warn!("{lease} failed: {error}");
            return with_retries(ctx, || {
                ctx.store.end_task(lease, JobStatus::Failed, Some(&error))
            });
        }
    };
    match end {
        TaskEnd::Trained { result, certify } => {
            let ended = with_retries(ctx, || {
                ctx.store.end_training(lease, &result, certify.as_ref())
            })?;
            if let TrainingEnd::Certifying(_) = ended {
                // Its certification is first in the queue: an idle worker takes it now.
                ctx.control.ring();
            }
            Ok(())
        }
        TaskEnd::Certified {
            certification,
            alpha,
        } => with_retries(ctx, || {
            ctx.store.end_certification(lease, &certification, alpha)
        }),
        TaskEnd::Cancelled => with_retries(ctx, || {
            ctx.store.end_task(lease, JobStatus::Cancelled, None)
        }),
        TaskEnd::Interrupted => with_retries(ctx, || ctx.store.requeue(lease)).map(|_| ()),
    }
}

/// Announces a calibration as stored now on its job's stream.
fn publish_calibration(ctx: &WorkerContext, id: CalibrationId) {
    if let Ok(Some(record)) = ctx.runtime.block_on(ctx.store.calibration(id)) {
        ctx.notifier
            .publish(record.job_id, StreamMessage::Calibration(Box::new(record)));
    }
}

/// Announces a job's status as stored now on its stream, and closes the stream once it ended.
fn publish_status(ctx: &WorkerContext, id: JobId) {
    let Ok(Some(job)) = ctx.runtime.block_on(ctx.store.job(id)) else {
        return;
    };
    ctx.notifier
        .publish(id, StreamMessage::Status(StatusEvent::from(&job)));
    if job.status.is_terminal() {
        ctx.notifier.close(id);
    }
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
    use crate::agent::config::{Algorithm, TrainConfig};
    use crate::events::LocalNotifier;
    use crate::store::jobs::CancelOutcome;

    #[test]
    fn a_cancel_stored_between_the_claim_and_the_start_stops_the_job_before_it_trains() {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let url = test_database::url(dir.path());
        let store = runtime.block_on(Store::connect(&url)).unwrap();
        let config = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let job = runtime
            .block_on(store.create_job(&config, None, 10))
            .unwrap()
            .job;
        let claimed = runtime.block_on(store.claim("test/0")).unwrap().unwrap();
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
        run_task(&ctx, claimed);
        let ended = runtime.block_on(ctx.store.job(job.id)).unwrap().unwrap();
        assert_eq!(ended.status, JobStatus::Cancelled);
        assert_eq!(ended.steps_done, 0, "it never trained");
        let page = runtime
            .block_on(ctx.store.metrics_page(job.id, 0, 10))
            .unwrap();
        assert!(page.items.is_empty());
    }
}
