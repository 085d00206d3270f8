//! The one leased queue of every kind of work (the `tasks` table): a job's training, a job's
//! own certification when its training ends, and the certifications asked for over the API.
//!
//! Whatever the kind, a task is claimed by one statement (`FOR UPDATE SKIP LOCKED` on
//! PostgreSQL), held by one lease that the worker renews ([`Store::renew`]), fenced by one rule
//! (every write names the attempt it claimed: [`hold`]), requeued by one path (a shutdown's
//! [`Store::requeue`], the reaper's [`Store::requeue_expired`]) and ended in the transaction
//! that stores what it produced ([`take`]). The kinds differ only in what a claim hands the
//! worker and in what their end stores; the status of the rows the API shows (a job, a
//! calibration) follows its task's through [`mark`].
//!
//! Lock order, on PostgreSQL: a task's row before its job's, everywhere, so that two
//! transactions never wait on each other.

use sqlx::{Any, AnyConnection};

use super::calibrations::{CalibrationId, CalibrationRecord};
use super::{Dialect, JobId, JobStatus, Store, StoreError, StoreEvent};
use crate::agent::config::TrainConfig;

typed_id! {
    /// A task's id, the `tasks` table's key.
    TaskId
}

/// What a task does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    /// Trains a job, from its latest checkpoint when it ran before.
    Train,
    /// Certifies a checkpoint (`agent::certify`): a job's own when its training ends, or one
    /// asked for with `POST /jobs/{id}/calibrations`.
    Certify,
}

impl TaskKind {
    fn name(self) -> &'static str {
        match self {
            TaskKind::Train => "train",
            TaskKind::Certify => "certify",
        }
    }

    fn parse(name: &str) -> Result<TaskKind, StoreError> {
        match name {
            "train" => Ok(TaskKind::Train),
            "certify" => Ok(TaskKind::Certify),
            other => Err(StoreError::Corrupt(format!("a task of kind {other:?}"))),
        }
    }

    /// Claims take the lowest first: a certification is short, and someone waits for it.
    fn priority(self) -> i64 {
        match self {
            TaskKind::Certify => 0,
            TaskKind::Train => 1,
        }
    }
}

/// A worker's hold on the task it claimed: the task and its attempt number at the claim, which
/// every write of the worker names (a fencing token). A task whose lease expired was requeued
/// and, claimed again, has a newer attempt: the old holder's writes then match nothing and fail
/// with [`StoreError::LeaseLost`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Lease {
    task: TaskId,
    attempt: i64,
}

impl std::fmt::Display for Lease {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "task {} (attempt {})", self.task, self.attempt)
    }
}

/// A task handed to a worker.
pub struct ClaimedTask {
    pub lease: Lease,
    /// The job it works for.
    pub job_id: JobId,
    pub work: Work,
}

impl ClaimedTask {
    /// A stage of its job (its training, its own certification): a cancel of the job stops it,
    /// and its end is the job's.
    pub fn job_stage(&self) -> bool {
        match &self.work {
            Work::Train { .. } => true,
            Work::Certify { record, .. } => record.at_job_end,
        }
    }
}

/// What a claimed task does, with what it needs.
// One per claimed task, moved once: its size costs nothing, and a box would be a needless
// allocation per claim.
#[allow(clippy::large_enum_variant)]
pub enum Work {
    Train {
        config: TrainConfig,
        /// The latest checkpoint, when the job ran before (a restart after a crash or
        /// shutdown).
        checkpoint: Option<Vec<u8>>,
    },
    Certify {
        record: CalibrationRecord,
        checkpoint: Vec<u8>,
    },
}

/// What [`Store::requeue_expired`] did with the tasks whose lease ended (their process died).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Recovery {
    /// Back in the queue: a training resumes from its latest checkpoint, a certification
    /// starts again.
    pub requeued: u64,
    /// Interrupted `--max-attempts` times: ended failed.
    pub failed: u64,
    /// Their job's cancel had been stored: ended cancelled.
    pub cancelled: u64,
}

impl Recovery {
    /// Says in the log what was done, if anything.
    pub fn log(&self, max_attempts: u32) {
        if self.requeued > 0 {
            tracing::info!(
                "{} task(s) whose worker stopped renewing its lease requeued; a training \
                 resumes from its latest checkpoint",
                self.requeued
            );
        }
        if self.cancelled > 0 {
            tracing::info!(
                "{} interrupted task(s) of a job with a stored cancel: ended cancelled",
                self.cancelled
            );
        }
        if self.failed > 0 {
            tracing::warn!(
                "{} task(s) interrupted {max_attempts} times ended failed (--max-attempts)",
                self.failed
            );
        }
    }
}

/// A task's row, as the queue's statements return it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Task {
    pub(super) id: TaskId,
    pub(super) kind: TaskKind,
    pub(super) job_id: JobId,
    pub(super) calibration_id: Option<CalibrationId>,
    pub(super) job_stage: bool,
}

macro_rules! task_columns {
    () => {
        "id, kind, job_id, calibration_id, job_stage"
    };
}

type TaskTuple = (TaskId, String, JobId, Option<CalibrationId>, i64);

impl TryFrom<TaskTuple> for Task {
    type Error = StoreError;

    fn try_from(
        (id, kind, job_id, calibration_id, job_stage): TaskTuple,
    ) -> Result<Task, Self::Error> {
        Ok(Task {
            id,
            kind: TaskKind::parse(&kind)?,
            job_id,
            calibration_id,
            job_stage: job_stage != 0,
        })
    }
}

/// A held task, and whether its job's cancel is stored (only a stage of the job stops for it).
pub(super) struct Held {
    pub(super) task: Task,
    pub(super) cancel_requested: bool,
}

impl Store {
    /// Atomically moves the queued task first in line (lowest priority, then oldest) to
    /// running, leased to `worker`, and hands it over with what it needs. A training's metric
    /// points past its latest checkpoint (written before a crash) are dropped: the resumed run
    /// recomputes them exactly.
    pub async fn claim(&self, worker: &str) -> Result<Option<ClaimedTask>, StoreError> {
        let mut tx = self.write_transaction().await?;
        // `lock`: on PostgreSQL, concurrent claims skip the rows others are taking, and the
        // status is checked again on the row the UPDATE locked.
        macro_rules! claim {
            ($lock:literal) => {
                concat!(
                    "UPDATE tasks SET status = 'running', attempt = attempt + 1, worker_id = $1, \
                     lease_expires_at = ",
                    lease_end!(2),
                    " WHERE status = 'queued' AND id = (SELECT id FROM tasks \
                     WHERE status = 'queued' AND ",
                    sweep_allows!(),
                    " ORDER BY priority, id LIMIT 1",
                    $lock,
                    ") RETURNING ",
                    task_columns!(),
                    ", attempt"
                )
            };
        }
        let claim = match self.dialect {
            Dialect::Sqlite => claim!(""),
            Dialect::Postgres => claim!(" FOR UPDATE SKIP LOCKED"),
        };
        let row: Option<(TaskId, String, JobId, Option<CalibrationId>, i64, i64)> =
            sqlx::query_as(claim)
                .bind(worker)
                .bind(self.lease_modifier())
                .fetch_optional(&mut *tx)
                .await?;
        let Some((id, kind, job_id, calibration_id, job_stage, attempt)) = row else {
            tx.commit().await?;
            return Ok(None);
        };
        let task = Task::try_from((id, kind, job_id, calibration_id, job_stage))?;
        if task.kind == TaskKind::Train
            && super::sweeps::over_limit(&mut tx, job_id, self.dialect == Dialect::Postgres).await?
        {
            // Another worker took the sweep's last slot at the same time: this one waits.
            tx.rollback().await?;
            return Ok(None);
        }
        mark(&mut tx, &task, JobStatus::Running, None, Some(worker)).await?;
        let work = match task.kind {
            TaskKind::Train => super::jobs::training_work(&mut tx, job_id).await?,
            TaskKind::Certify => {
                let calibration_id = task.calibration_id.ok_or_else(|| {
                    StoreError::Corrupt(format!("certify task {id} without a calibration"))
                })?;
                super::calibrations::certification_work(&mut tx, calibration_id).await?
            }
        };
        self.announce(&mut *tx, StoreEvent::Changed(job_id)).await?;
        tx.commit().await?;
        Ok(Some(ClaimedTask {
            lease: Lease { task: id, attempt },
            job_id,
            work,
        }))
    }

    /// The heartbeat: renews the worker's lease; returns whether the task should stop for a
    /// stored cancel of its job.
    pub async fn renew(&self, lease: Lease) -> Result<bool, StoreError> {
        let mut connection = self.pool.acquire().await?;
        let held = hold(&mut connection, lease, &self.lease_modifier()).await?;
        Ok(held.cancel_requested)
    }

    /// A running task goes back to the queue (graceful shutdown, after its checkpoint), or
    /// ends `cancelled` when it is a stage of a job whose cancel is stored. Returns the status
    /// of the task's own row (its job's, or its calibration's) now.
    pub async fn requeue(&self, lease: Lease) -> Result<JobStatus, StoreError> {
        let mut tx = self.write_transaction().await?;
        let held = hold(&mut tx, lease, &self.lease_modifier()).await?;
        let status = if held.cancel_requested {
            take(&mut tx, lease).await?;
            mark(&mut tx, &held.task, JobStatus::Cancelled, None, None).await?;
            JobStatus::Cancelled
        } else {
            sqlx::query(
                "UPDATE tasks SET status = 'queued', worker_id = NULL, lease_expires_at = NULL \
                 WHERE id = $1",
            )
            .bind(held.task.id)
            .execute(&mut *tx)
            .await?;
            mark(&mut tx, &held.task, JobStatus::Queued, None, None).await?;
            JobStatus::Queued
        };
        self.announce(&mut *tx, StoreEvent::Queued(held.task.job_id))
            .await?;
        tx.commit().await?;
        Ok(status)
    }

    /// Ends a running task without a product: `failed` with the error, or `cancelled`. (What
    /// a task produces ends it with its kind's own write: `Store::end_training`,
    /// `Store::end_certification`.)
    pub async fn end_task(
        &self,
        lease: Lease,
        status: JobStatus,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let mut tx = self.write_transaction().await?;
        let task = take(&mut tx, lease).await?;
        mark(&mut tx, &task, status, error, None).await?;
        self.announce(&mut *tx, StoreEvent::Changed(task.job_id))
            .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Tasks whose lease ended while running (their process died, or lost the database) go
    /// back to the queue; one found so `max_attempts` times ends `failed` instead, with what it
    /// stored kept, and a stage of a job whose cancel is stored ends `cancelled`. Any process
    /// may call it at any time: a task whose worker still renews its lease is not touched.
    pub async fn requeue_expired(&self, max_attempts: u32) -> Result<Recovery, StoreError> {
        let mut tx = self.write_transaction().await?;
        let now: String = sqlx::query_scalar(concat!("SELECT ", now!()))
            .fetch_one(&mut *tx)
            .await?;
        // One statement takes them all: a concurrent reaper (PostgreSQL) waits for these rows
        // and finds them queued.
        let expired: Vec<(TaskId, String, JobId, Option<CalibrationId>, i64, i64)> =
            sqlx::query_as(concat!(
                "UPDATE tasks SET status = 'queued', crashes = crashes + 1, worker_id = NULL, \
                 lease_expires_at = NULL WHERE status = 'running' AND ",
                lease_ended!(),
                " RETURNING ",
                task_columns!(),
                ", crashes"
            ))
            .bind(&now)
            .fetch_all(&mut *tx)
            .await?;
        let mut recovery = Recovery::default();
        for (id, kind, job_id, calibration_id, job_stage, crashes) in expired {
            let task = Task::try_from((id, kind, job_id, calibration_id, job_stage))?;
            let (status, error) = if task.job_stage && cancel_flag(&mut *tx, job_id).await? {
                recovery.cancelled += 1;
                (JobStatus::Cancelled, None)
            } else if crashes >= i64::from(max_attempts) {
                recovery.failed += 1;
                let error = format!(
                    "interrupted {crashes} times before it could finish (the server's \
                     --max-attempts is {max_attempts}): it is not requeued again; what it \
                     stored is kept"
                );
                (JobStatus::Failed, Some(error))
            } else {
                recovery.requeued += 1;
                (JobStatus::Queued, None)
            };
            if status.is_terminal() {
                sqlx::query("DELETE FROM tasks WHERE id = $1")
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
            }
            mark(&mut tx, &task, status, error.as_deref(), None).await?;
            let event = if status.is_terminal() {
                StoreEvent::Changed(job_id)
            } else {
                StoreEvent::Queued(job_id)
            };
            self.announce(&mut *tx, event).await?;
        }
        tx.commit().await?;
        Ok(recovery)
    }
}

/// Queues a task of `kind` for a job (and, to certify, its calibration).
pub(super) async fn enqueue(
    tx: &mut sqlx::Transaction<'static, Any>,
    kind: TaskKind,
    job_id: JobId,
    calibration_id: Option<CalibrationId>,
    job_stage: bool,
) -> Result<TaskId, StoreError> {
    Ok(sqlx::query_scalar(concat!(
        "INSERT INTO tasks (kind, priority, job_id, calibration_id, job_stage, status, \
         created_at) VALUES ($1, $2, $3, $4, $5, 'queued', ",
        now!(),
        ") RETURNING id"
    ))
    .bind(kind.name())
    .bind(kind.priority())
    .bind(job_id)
    .bind(calibration_id)
    .bind(i64::from(job_stage))
    .fetch_one(&mut **tx)
    .await?)
}

/// The fencing rule, first in every write of a worker: renews the lease of a task that the
/// worker still holds (running, at the attempt it claimed) and returns it, else fails with
/// [`StoreError::LeaseLost`] (inside a transaction, which then rolls back: nothing is written).
pub(super) async fn hold(
    connection: &mut AnyConnection,
    lease: Lease,
    lease_modifier: &str,
) -> Result<Held, StoreError> {
    let row: Option<TaskTuple> = sqlx::query_as(concat!(
        "UPDATE tasks SET lease_expires_at = ",
        lease_end!(1),
        " WHERE id = $2 AND status = 'running' AND attempt = $3 RETURNING ",
        task_columns!()
    ))
    .bind(lease_modifier)
    .bind(lease.task)
    .bind(lease.attempt)
    .fetch_optional(&mut *connection)
    .await?;
    let task = Task::try_from(row.ok_or(StoreError::LeaseLost)?)?;
    let cancel_requested = task.job_stage && cancel_flag(&mut *connection, task.job_id).await?;
    Ok(Held {
        task,
        cancel_requested,
    })
}

/// Takes a held task out of the queue, in the transaction that records its end; fails with
/// [`StoreError::LeaseLost`] when the worker no longer holds it.
pub(super) async fn take(
    tx: &mut sqlx::Transaction<'static, Any>,
    lease: Lease,
) -> Result<Task, StoreError> {
    let row: Option<TaskTuple> = sqlx::query_as(concat!(
        "DELETE FROM tasks WHERE id = $1 AND status = 'running' AND attempt = $2 RETURNING ",
        task_columns!()
    ))
    .bind(lease.task)
    .bind(lease.attempt)
    .fetch_optional(&mut **tx)
    .await?;
    Task::try_from(row.ok_or(StoreError::LeaseLost)?)
}

/// Sets the status of the rows a task stands for: its own (the job it trains, the calibration
/// it certifies) and, for a stage of a job, the job's. A claim (`worker`) counts an attempt of
/// its own row and names its worker; an end stamps `finished_at`; an error is kept.
pub(super) async fn mark(
    tx: &mut sqlx::Transaction<'static, Any>,
    task: &Task,
    status: JobStatus,
    error: Option<&str>,
    worker: Option<&str>,
) -> Result<(), StoreError> {
    // The same columns on both tables.
    macro_rules! mark {
        ($table:literal) => {
            concat!(
                "UPDATE ",
                $table,
                " SET status = $1, error = COALESCE($2, error), \
                 worker_id = COALESCE($3, worker_id), attempts = attempts + $4, \
                 started_at = CASE WHEN $1 = 'running' THEN COALESCE(started_at, ",
                now!(),
                ") ELSE started_at END, finished_at = CASE WHEN $1 IN ('succeeded', 'failed', \
                 'cancelled') THEN ",
                now!(),
                " END, updated_at = ",
                now!(),
                " WHERE id = $5"
            )
        };
    }
    let attempt = i64::from(worker.is_some());
    let own_is_job = match (task.kind, task.calibration_id) {
        (TaskKind::Certify, Some(calibration_id)) => {
            sqlx::query(mark!("calibrations"))
                .bind(status)
                .bind(error)
                .bind(worker)
                .bind(attempt)
                .bind(calibration_id)
                .execute(&mut **tx)
                .await?;
            false
        }
        _ => true,
    };
    if own_is_job || task.job_stage {
        // A job's own certification neither counts an attempt of the job nor changes the
        // worker it names: that of its training.
        let (worker, attempt) = if own_is_job {
            (worker, attempt)
        } else {
            (None, 0)
        };
        sqlx::query(mark!("jobs"))
            .bind(status)
            .bind(error)
            .bind(worker)
            .bind(attempt)
            .bind(task.job_id)
            .execute(&mut **tx)
            .await?;
    }
    Ok(())
}

/// Whether a cancel of the job is stored; a job that no longer exists counts as cancelled.
pub(super) async fn cancel_flag<'e>(
    executor: impl sqlx::AnyExecutor<'e>,
    id: JobId,
) -> Result<bool, StoreError> {
    let flag: Option<i64> = sqlx::query_scalar("SELECT cancel_requested FROM jobs WHERE id = $1")
        .bind(id)
        .fetch_optional(executor)
        .await?;
    Ok(flag.is_none_or(|flag| flag != 0))
}

/// A queued job's stages leave the queue, cancelled with it; returns whether there were any
/// (else its stage runs, or ended: the caller flags the job for its worker).
pub(super) async fn cancel_queued_stages(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
) -> Result<bool, StoreError> {
    let taken: Vec<TaskTuple> = sqlx::query_as(concat!(
        "DELETE FROM tasks WHERE job_id = $1 AND job_stage = 1 AND status = 'queued' RETURNING ",
        task_columns!()
    ))
    .bind(job_id)
    .fetch_all(&mut **tx)
    .await?;
    for row in &taken {
        mark(
            tx,
            &Task::try_from(row.clone())?,
            JobStatus::Cancelled,
            None,
            None,
        )
        .await?;
    }
    Ok(!taken.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::{Algorithm, TrainConfig};
    use crate::agent::trainer::{MetricPoint, TrainResult};
    use crate::store::jobs::{CancelOutcome, TrainingEnd};
    use crate::store::testing::{
        CERTIFY, checkpoint, ending_leases, store_with_a_finished_job, store_with_a_running_job,
    };
    use crate::store::{Dialect, StoreOptions};

    fn point(step: u64) -> MetricPoint {
        MetricPoint {
            step,
            ..MetricPoint::default()
        }
    }

    /// The running job's training ends with checkpoint 1 stored, and its own certification
    /// of it queued: the job stays running.
    async fn end_training_into_certification(store: &Store, lease: Lease) -> CalibrationId {
        store
            .record_progress(lease, &[point(64)], 1.0, Some(checkpoint(64)))
            .await
            .unwrap();
        match store
            .end_training(lease, &TrainResult::default(), Some(&CERTIFY))
            .await
            .unwrap()
        {
            TrainingEnd::Certifying(id) => id,
            TrainingEnd::Succeeded => panic!("nothing was certified yet"),
        }
    }

    #[tokio::test]
    async fn a_stored_cancel_wins_over_a_shutdown_requeue_and_over_a_crash() {
        // Shutdown: the worker requeues, but the cancel stored meanwhile ends the job.
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        assert_eq!(
            store.request_cancel(id).await.unwrap(),
            Some(CancelOutcome::Requested)
        );
        assert!(store.cancel_requested(id).await.unwrap());
        assert_eq!(store.requeue(lease).await.unwrap(), JobStatus::Cancelled);
        assert!(
            store.claim("a").await.unwrap().is_none(),
            "never trains again"
        );

        // Crash: the reaper finds it running, its lease ended, with a stored cancel.
        let (store, id, _, _dir) = store_with_a_running_job(ending_leases()).await;
        store.request_cancel(id).await.unwrap();
        let recovery = store.requeue_expired(3).await.unwrap();
        assert_eq!(
            recovery,
            Recovery {
                requeued: 0,
                failed: 0,
                cancelled: 1
            }
        );
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Cancelled);
        assert!(job.finished_at.is_some());
        assert!(store.claim("a").await.unwrap().is_none());
    }

    #[tokio::test]
    async fn every_flush_and_heartbeat_reports_a_stored_cancel() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let flushed = store.record_progress(lease, &[], 0.0, None).await.unwrap();
        assert!(!flushed.cancel_requested);
        assert!(!store.renew(lease).await.unwrap());
        store.request_cancel(id).await.unwrap();
        let flushed = store.record_progress(lease, &[], 0.0, None).await.unwrap();
        assert!(flushed.cancel_requested);
        assert!(store.renew(lease).await.unwrap());
    }

    #[tokio::test]
    async fn only_a_task_whose_lease_ended_is_requeued() {
        // A second server on the same database finds the first one's job running: its lease
        // is being renewed, so it is left alone.
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        store.renew(lease).await.unwrap();
        assert_eq!(store.requeue_expired(3).await.unwrap(), Recovery::default());
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(
            (job.status, job.worker.as_deref(), job.attempts),
            (JobStatus::Running, Some("a"), 1)
        );

        // Its worker died: the lease ends, and the job goes back to the queue.
        let (store, id, _, _dir) = store_with_a_running_job(ending_leases()).await;
        assert_eq!(store.requeue_expired(3).await.unwrap().requeued, 1);
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Queued
        );
        let again = store.claim("b").await.unwrap().unwrap();
        assert_eq!(again.job_id, id);
        assert_eq!(store.job(id).await.unwrap().unwrap().attempts, 2);
    }

    #[tokio::test]
    async fn a_worker_that_lost_its_lease_writes_nothing_more() {
        let (store, id, old, _dir) = store_with_a_running_job(ending_leases()).await;
        store
            .record_progress(old, &[point(1)], 1.0, Some(checkpoint(1)))
            .await
            .unwrap();
        // Worker "a" stalls past its lease; the job is requeued and worker "b" takes it.
        assert_eq!(store.requeue_expired(3).await.unwrap().requeued, 1);
        let new = store.claim("b").await.unwrap().unwrap().lease;
        assert_ne!(new, old);
        // Every write of "a" is refused and leaves the job as "b" has it.
        let refused = store
            .record_progress(old, &[point(2)], 2.0, Some(checkpoint(2)))
            .await;
        assert!(matches!(refused, Err(StoreError::LeaseLost)), "{refused:?}");
        assert!(matches!(store.renew(old).await, Err(StoreError::LeaseLost)));
        assert!(matches!(
            store.end_task(old, JobStatus::Failed, Some("x")).await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store.requeue(old).await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store.end_training(old, &TrainResult::default(), None).await,
            Err(StoreError::LeaseLost)
        ));
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!((job.status, job.steps_done), (JobStatus::Running, 1));
        assert_eq!(store.metrics_page(id, 0, 10).await.unwrap().items.len(), 1);
        assert_eq!(store.checkpoints(id).await.unwrap().len(), 1);
        // "b" goes on.
        store
            .record_progress(new, &[point(2)], 2.0, None)
            .await
            .unwrap();
        assert_eq!(
            store
                .end_training(new, &TrainResult::default(), None)
                .await
                .unwrap(),
            TrainingEnd::Succeeded
        );
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Succeeded
        );
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_claims_take_every_task_once() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        end_training_into_certification(&store, lease).await;
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        for _ in 0..24 {
            store.create_job(&config, None, 100).await.unwrap();
        }
        let claimers = (0..6).map(|w| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut taken = Vec::new();
                while let Some(task) = store.claim(&format!("w{w}")).await.unwrap() {
                    taken.push((task.job_id, matches!(task.work, Work::Certify { .. })));
                }
                taken
            })
        });
        let mut taken = Vec::new();
        for claimer in claimers {
            taken.extend(claimer.await.unwrap());
        }
        taken.sort();
        let before = taken.len();
        taken.dedup();
        assert_eq!(
            (before, taken.len()),
            (25, 25),
            "each queued task claimed exactly once"
        );
        assert!(taken.contains(&(id, true)), "the certification too");
    }

    #[tokio::test]
    async fn a_task_found_with_an_ended_lease_max_attempts_times_ends_failed() {
        let (store, id, _, _dir) = store_with_a_running_job(ending_leases()).await;
        assert_eq!(store.requeue_expired(2).await.unwrap().requeued, 1);
        store.claim("b").await.unwrap().unwrap();
        assert_eq!(store.requeue_expired(2).await.unwrap().failed, 1);
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Failed);
        assert!(job.error.unwrap().contains("interrupted 2 times"));
        assert!(store.claim("b").await.unwrap().is_none());
    }

    #[tokio::test]
    async fn a_certification_is_claimed_before_older_trainings() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        let older = store.create_job(&config, None, 10).await.unwrap().job.id;
        let calibration = end_training_into_certification(&store, lease).await;
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Running, "until it is certified");
        assert!(job.result.is_some());
        let next = store.claim("a").await.unwrap().unwrap();
        assert!(next.job_stage());
        let Work::Certify { record, checkpoint } = next.work else {
            panic!("the certification comes first");
        };
        assert_eq!(
            (
                record.id,
                record.status,
                record.at_job_end,
                record.checkpoint_n
            ),
            (calibration, JobStatus::Running, true, 1)
        );
        assert_eq!(checkpoint, b"checkpoint");
        assert_eq!(store.claim("a").await.unwrap().unwrap().job_id, older);
    }

    #[tokio::test]
    async fn a_job_whose_own_certification_fails_ends_failed_with_its_error() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let calibration = end_training_into_certification(&store, lease).await;
        let certifying = store.claim("a").await.unwrap().unwrap();
        store
            .end_task(
                certifying.lease,
                JobStatus::Failed,
                Some("certification failed: x"),
            )
            .await
            .unwrap();
        let job = store.job(id).await.unwrap().unwrap();
        let row = store.calibration(calibration).await.unwrap().unwrap();
        for (status, error) in [(job.status, &job.error), (row.status, &row.error)] {
            assert_eq!(
                (status, error.as_deref()),
                (JobStatus::Failed, Some("certification failed: x"))
            );
        }
        assert!(job.finished_at.is_some() && row.finished_at.is_some());
    }

    #[tokio::test]
    async fn a_job_cancelled_while_its_certification_waits_ends_cancelled_with_it() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let calibration = end_training_into_certification(&store, lease).await;
        // Certifying, then sent back to the queue by a shutdown: job and row queued.
        let certifying = store.claim("a").await.unwrap().unwrap();
        assert_eq!(
            store.requeue(certifying.lease).await.unwrap(),
            JobStatus::Queued
        );
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Queued
        );
        assert_eq!(
            store.request_cancel(id).await.unwrap(),
            Some(CancelOutcome::CancelledWhileQueued)
        );
        let row = store.calibration(calibration).await.unwrap().unwrap();
        assert_eq!(row.status, JobStatus::Cancelled);
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Cancelled
        );
        assert!(store.claim("a").await.unwrap().is_none());
        // Asking for the same certification again queues a new one, not the dead row.
        let asked = store
            .request_calibration(id, 1, &CERTIFY, 10)
            .await
            .unwrap();
        assert!(asked.created && asked.record.id != calibration);
        assert_eq!(asked.record.status, JobStatus::Queued);
    }

    #[tokio::test]
    async fn a_certification_whose_lease_ended_is_requeued_and_its_old_worker_refused() {
        let (store, id, _dir) = store_with_a_finished_job(ending_leases()).await;
        let asked = store
            .request_calibration(id, 1, &CERTIFY, 10)
            .await
            .unwrap();
        let old = store.claim("a").await.unwrap().unwrap();
        assert!(!old.job_stage(), "asked for over the API");
        store.requeue_expired(3).await.unwrap();
        let new = store.claim("b").await.unwrap().unwrap();
        let Work::Certify { record, .. } = &new.work else {
            panic!("the certification again");
        };
        assert_eq!(record.id, asked.record.id);
        assert!(matches!(
            store.calibration_progress(old.lease, 3).await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store
                .end_task(old.lease, JobStatus::Failed, Some("x"))
                .await,
            Err(StoreError::LeaseLost)
        ));
        store.calibration_progress(new.lease, 3).await.unwrap();
        let row = store.calibration(asked.record.id).await.unwrap().unwrap();
        assert_eq!((row.status, row.episodes_done), (JobStatus::Running, 3));
        // The job it certifies ended long ago: it stays so.
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!((job.status, job.attempts), (JobStatus::Succeeded, 1));
    }

    /// A fresh database at `url` migrated up to, not including, migration `before.0` (SQLite)
    /// or `before.1` (PostgreSQL): a store an older version left.
    async fn migrated_before(url: &str, before: (i64, i64)) -> sqlx::AnyPool {
        sqlx::any::install_default_drivers();
        let pool = sqlx::AnyPool::connect(&crate::store::creating(url))
            .await
            .unwrap();
        let (mut migrator, before) = match Dialect::of_url(url).unwrap() {
            Dialect::Sqlite => (sqlx::migrate!("./migrations/sqlite"), before.0),
            Dialect::Postgres => (sqlx::migrate!("./migrations/postgres"), before.1),
        };
        migrator.migrations = migrator
            .migrations
            .iter()
            .filter(|m| m.version < before)
            .cloned()
            .collect::<Vec<_>>()
            .into();
        migrator.run(&pool).await.unwrap();
        pool
    }

    /// The calibrations of a store from before the refit score keep their scores when it
    /// migrates, and the refit score is then taken.
    #[tokio::test]
    async fn the_refit_migration_keeps_every_stored_score() {
        let dir = tempfile::tempdir().unwrap();
        let url = test_database::url(dir.path());
        let pool = migrated_before(&url, (11, 8)).await;
        let config =
            crate::store::to_json(&TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap())
                .unwrap();
        let now = "2026-01-01T00:00:00.000Z";
        sqlx::query(
            "INSERT INTO jobs (status, env, algorithm, config, total_steps, attempts, \
             created_at, updated_at) VALUES ('succeeded', 'CartPole-v1', 'ppo', $1, 100, 1, $2, $2)",
        )
        .bind(&config)
        .bind(now)
        .execute(&pool)
        .await
        .unwrap();
        sqlx::query(
            "INSERT INTO checkpoints (job_id, n, step, created_at, data) VALUES (1, 1, 100, $1, $2)",
        )
        .bind(now)
        .bind(b"checkpoint".to_vec())
        .execute(&pool)
        .await
        .unwrap();
        for score in ["sigma", "constant", "auto"] {
            sqlx::query(
                "INSERT INTO calibrations (job_id, checkpoint_n, status, at_job_end, episodes, \
                 test_episodes, seed, created_at, updated_at, score) \
                 VALUES (1, 1, 'failed', 0, 10, 5, 0, $1, $1, $2)",
            )
            .bind(now)
            .bind(score)
            .execute(&pool)
            .await
            .unwrap();
        }
        pool.close().await;

        let store = Store::connect_with(&url, ending_leases()).await.unwrap();
        let scores: Vec<String> = sqlx::query_scalar("SELECT score FROM calibrations ORDER BY id")
            .fetch_all(&store.pool)
            .await
            .unwrap();
        assert_eq!(scores, ["sigma", "constant", "auto"]);
        sqlx::query("UPDATE calibrations SET score = 'refit' WHERE id = 1")
            .execute(&store.pool)
            .await
            .unwrap();
        let refused = sqlx::query("UPDATE calibrations SET score = 'other' WHERE id = 2")
            .execute(&store.pool)
            .await;
        assert!(refused.is_err(), "the CHECK still guards the column");
    }

    /// A store that an older version left with work in its job and calibration queues moves
    /// that work to the tasks, leases and all, when it migrates.
    #[tokio::test]
    async fn the_work_of_the_older_queues_moves_to_the_tasks() {
        let dir = tempfile::tempdir().unwrap();
        let url = test_database::url(dir.path());
        // The tasks came with migration 6 (SQLite), 3 (PostgreSQL).
        let pool = migrated_before(&url, (6, 3)).await;
        let config =
            crate::store::to_json(&TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap())
                .unwrap();
        let now = "2026-01-01T00:00:00.000Z";
        for (status, attempts) in [("queued", 0), ("running", 2), ("succeeded", 1)] {
            sqlx::query(
                "INSERT INTO jobs (status, env, algorithm, config, total_steps, attempts, \
                 crashes, worker_id, lease_expires_at, created_at, updated_at) \
                 VALUES ($1, 'CartPole-v1', 'ppo', $2, 100, $3, 1, 'old/0', $4, $4, $4)",
            )
            .bind(status)
            .bind(&config)
            .bind(attempts)
            .bind(now)
            .execute(&pool)
            .await
            .unwrap();
        }
        sqlx::query(
            "INSERT INTO checkpoints (job_id, n, step, created_at, data) VALUES (3, 1, 100, $1, $2)",
        )
        .bind(now)
        .bind(b"checkpoint".to_vec())
        .execute(&pool)
        .await
        .unwrap();
        sqlx::query(
            "INSERT INTO calibrations (job_id, checkpoint_n, status, at_job_end, episodes, \
             test_episodes, seed, created_at, updated_at) VALUES (3, 1, 'queued', 0, 10, 5, 0, $1, $1)",
        )
        .bind(now)
        .execute(&pool)
        .await
        .unwrap();
        pool.close().await;

        let store = Store::connect_with(&url, ending_leases()).await.unwrap();
        // The running job's lease ended long ago: the reaper requeues it, its crash counted.
        assert_eq!(store.requeue_expired(3).await.unwrap().requeued, 1);
        let mut claimed = Vec::new();
        while let Some(task) = store.claim("new").await.unwrap() {
            let kind = match task.work {
                Work::Train { .. } => TaskKind::Train,
                Work::Certify { .. } => TaskKind::Certify,
            };
            claimed.push((task.job_id.0, kind));
        }
        assert_eq!(
            claimed,
            [
                (3, TaskKind::Certify),
                (1, TaskKind::Train),
                (2, TaskKind::Train)
            ]
        );
        // The running one's attempts carried over as its fencing token: its third claim.
        let second = store.job(JobId(2)).await.unwrap().unwrap();
        assert_eq!(
            (second.attempts, second.worker.as_deref()),
            (3, Some("new"))
        );
        let crashes: i64 = sqlx::query_scalar("SELECT crashes FROM tasks WHERE job_id = 2")
            .fetch_one(&store.pool)
            .await
            .unwrap();
        assert_eq!(crashes, 2);
    }
}
