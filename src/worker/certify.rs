//! The `certify` task: certifies a stored checkpoint (`agent::certify`), a job's own at the end
//! of its training or one asked for over the API, reporting its progress as it goes.

use std::sync::Mutex;
use std::time::Instant;

use super::{
    FLUSH_INTERVAL, TaskEnd, TaskError, WorkerContext, ensure_env, log, publish_calibration,
};
use crate::agent::certify::FrozenPolicy;
use crate::agent::checkpoint::Checkpoint;
use crate::agent::stop::StopSignal;
use crate::store::StoreError;
use crate::store::calibrations::CalibrationRecord;
use crate::store::queue::Lease;

/// Certifies the checkpoint until it is done or stopped (a certification has no resumable
/// state: a stopped one is run again whole).
pub(super) fn run(
    ctx: &WorkerContext,
    lease: Lease,
    record: &CalibrationRecord,
    checkpoint: &[u8],
    stop: &StopSignal,
) -> Result<TaskEnd, TaskError> {
    publish_calibration(ctx, record.id);
    let checkpoint = Checkpoint::from_bytes(checkpoint)?;
    ensure_env(ctx, &checkpoint.config().env)?;
    let policy = FrozenPolicy::from_checkpoint(&checkpoint)?;
    if record.at_job_end {
        log(
            ctx,
            record.job_id,
            format!(
                "certifying checkpoint {}: {} calibration and {} test episodes",
                record.checkpoint_n, record.options.episodes, record.options.test_episodes
            ),
        );
    }
    let last_report = Mutex::new(Instant::now());
    let progress = |done: usize| {
        let mut last = last_report.lock().unwrap_or_else(|e| e.into_inner());
        if last.elapsed() >= FLUSH_INTERVAL {
            *last = Instant::now();
            match ctx
                .runtime
                .block_on(ctx.store.calibration_progress(lease, done as u64))
            {
                Ok(()) => {}
                Err(StoreError::LeaseLost) => stop.abandon(),
                Err(e) => tracing::warn!("calibration {}: progress not stored: {e}", record.id),
            }
            publish_calibration(ctx, record.id);
        }
    };
    // One thread: each worker is one core's worth of the pool.
    match policy.certify(&record.options, 1, stop, &progress)? {
        Some(certification) => Ok(TaskEnd::Certified {
            certification: Box::new(certification),
            alpha: checkpoint.config().alpha,
        }),
        None if stop.is_cancelled() => Ok(TaskEnd::Cancelled),
        None => Ok(TaskEnd::Interrupted),
    }
}
