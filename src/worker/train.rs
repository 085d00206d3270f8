//! The `train` task: runs a job's trainer from its latest checkpoint, persisting its metric
//! points and checkpoints in batches.

use std::time::Instant;

use super::lease::with_retries;
use super::{FLUSH_INTERVAL, TaskEnd, TaskError, WorkerContext, ensure_env, log};
use crate::agent::certify::CertifyOptions;
use crate::agent::checkpoint::Checkpoint;
use crate::agent::config::TrainConfig;
use crate::agent::eval::Evaluation;
use crate::agent::stop::StopSignal;
use crate::agent::trainer::{MetricPoint, Observer, Outcome, Trainer};
use crate::events::StreamMessage;
use crate::store::jobs::JobId;
use crate::store::metrics::NewCheckpoint;
use crate::store::queue::Lease;

/// Trains the job until it finishes, is cancelled or stops for a shutdown.
pub(super) fn run(
    ctx: &WorkerContext,
    lease: Lease,
    job_id: JobId,
    config: &TrainConfig,
    checkpoint: Option<&[u8]>,
    stop: &StopSignal,
) -> Result<TaskEnd, TaskError> {
    ensure_env(ctx, &config.env)?;
    ctx.limits.check(config).map_err(TaskError::Limits)?;
    let mut trainer = match checkpoint {
        Some(bytes) => {
            let checkpoint = Checkpoint::from_bytes(bytes)?;
            let trainer = Trainer::resume(&checkpoint)?;
            let episodes = if trainer.has_env_snapshot() {
                "its episodes continue exactly"
            } else {
                "the remote env has no snapshot, so its episodes start afresh"
            };
            log(
                ctx,
                job_id,
                format!(
                    "resumed from the checkpoint at step {}: {episodes}",
                    checkpoint.step
                ),
            );
            trainer
        }
        None => {
            let trainer = Trainer::new(config.clone())?;
            log(
                ctx,
                job_id,
                format!("started {} on {}", config.algorithm.name(), config.env),
            );
            trainer
        }
    };
    let mut observer = StoreObserver::new(ctx, lease, job_id, stop);
    let outcome = trainer.run(&mut observer, stop);
    // The points before a failure (a divergence) or a cancel are history too.
    observer.flush(None)?;
    match outcome? {
        Outcome::Finished(result) => Ok(TaskEnd::Trained {
            result,
            certify: CertifyOptions::of_run(config),
        }),
        _ if stop.is_cancelled() => Ok(TaskEnd::Cancelled),
        // A shutdown at a rollout boundary: an exact checkpoint, the next attempt goes on from it.
        Outcome::Stopped => {
            let checkpoint = trainer.checkpoint()?;
            observer.flush(Some(&checkpoint))?;
            Ok(TaskEnd::Interrupted)
        }
        // The shutdown's grace ran out inside an update: the next attempt resumes from the
        // latest stored checkpoint, as after a crash, and recomputes the rest exactly.
        Outcome::Abandoned => Ok(TaskEnd::Interrupted),
    }
}

/// Persists the trainer's events in batches and announces them once committed.
struct StoreObserver<'a> {
    ctx: &'a WorkerContext,
    lease: Lease,
    job_id: JobId,
    pending: Vec<MetricPoint>,
    last_flush: Instant,
    /// A store failure abandons the run and fails the job.
    failure: Option<TaskError>,
    stop: &'a StopSignal,
}

impl<'a> StoreObserver<'a> {
    fn new(ctx: &'a WorkerContext, lease: Lease, job_id: JobId, stop: &'a StopSignal) -> Self {
        StoreObserver {
            ctx,
            lease,
            job_id,
            pending: Vec::new(),
            last_flush: Instant::now(),
            failure: None,
            stop,
        }
    }

    /// Commits the pending points (and a checkpoint) in one transaction, then publishes them.
    fn flush(&mut self, checkpoint: Option<&Checkpoint>) -> Result<(), TaskError> {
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
            self.ctx
                .store
                .record_progress(self.lease, &self.pending, train_seconds, new_checkpoint)
        })
        .map_err(TaskError::store("storing its progress"))?;
        if stored.cancel_requested {
            self.stop.cancel();
        }
        // A checkpoint comes with an evaluation, which may decide a rung of its sweep's
        // successive halving. A failed decision is taken at the next evaluation or end.
        if new_checkpoint.is_some() {
            match with_retries(self.ctx, || self.ctx.store.advance_sweep(self.job_id)) {
                Ok(advance) => {
                    if !advance.released.is_empty() {
                        self.ctx.control.ring();
                    }
                    if advance.cut.contains(&self.job_id) {
                        self.stop.cancel();
                    } else if advance.held {
                        // Held at its rung: to the queue from the next rollout boundary,
                        // exactly resumable, until the other runs reach the rung.
                        self.stop.pause();
                    }
                }
                Err(e) => tracing::warn!("job {}: its sweep's rung: {e}", self.job_id),
            }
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
