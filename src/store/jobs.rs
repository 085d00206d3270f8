//! Jobs: their rows, their creation (with the idempotency keys), cancel, delete, and the end of
//! their training.

use sqlx::{Any, Row};

use super::calibrations::CalibrationId;
use super::models::JobsHeld;
use super::queue::{self, Lease, TaskKind, Work};
use super::sweeps::SweepId;
use super::{JobStatus, Page, Store, StoreError, StoreEvent, parse_json, to_json};
use crate::agent::certify::{CertifiedPolicy, CertifyOptions};
use crate::agent::config::TrainConfig;
use crate::agent::trainer::{MetricPoint, TrainResult};

macro_rules! job_columns {
    () => {
        "id, status, config, steps_done, train_seconds, cancel_requested, latest_metrics, result, \
         error, attempts, worker_id, created_at, started_at, finished_at, updated_at, sweep_id, \
         sweep_config"
    };
}

/// What a delete request did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeleteOutcome {
    Deleted,
    /// Queued or running: cancel it first.
    NotEnded(JobStatus),
    /// A calibration of it is queued or running.
    CalibrationPending,
    /// These model versions (name, version) hold its checkpoints.
    HeldByModels(Vec<(String, i64)>),
}

typed_id! {
    /// A job's id, the `jobs` table's key.
    JobId
}

/// A job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub id: JobId,
    pub status: JobStatus,
    pub config: TrainConfig,
    pub steps_done: u64,
    pub train_seconds: f64,
    pub cancel_requested: bool,
    pub latest_metrics: Option<MetricPoint>,
    pub result: Option<TrainResult>,
    pub error: Option<String>,
    pub attempts: i64,
    /// The worker that claimed its training last (`host:pid/n`); its own certification may run
    /// on another.
    pub worker: Option<String>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
    /// The sweep the job is a run of, and its configuration's index there.
    pub sweep_id: Option<SweepId>,
    pub sweep_config: Option<i64>,
}

/// What `create_job` did: the job, and whether this call made it (false: an idempotency key
/// returned the job an earlier call made).
#[derive(Debug, Clone, PartialEq)]
pub struct CreatedJob {
    pub job: JobRecord,
    pub created: bool,
}

/// What a cancel request did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// The job was queued and is now cancelled: it never starts.
    CancelledWhileQueued,
    /// The job is running; its worker stops it.
    Requested,
    /// The job had already ended.
    AlreadyEnded(JobStatus),
}

/// What the end of a job's training stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainingEnd {
    /// The job succeeded: it certifies nothing, or an earlier attempt certified its final
    /// checkpoint.
    Succeeded,
    /// Its own certification is queued; the job succeeds when that ends.
    Certifying(CalibrationId),
}

/// Filter and page of `list_jobs`.
#[derive(Debug, Clone, Default)]
pub struct JobFilter {
    pub status: Option<JobStatus>,
    pub env: Option<String>,
    /// Seek pagination: jobs with an id below this one (newest first).
    pub before_id: Option<JobId>,
    pub limit: i64,
}

impl Store {
    /// Inserts a queued job. With an idempotency key already seen for the same body, returns
    /// the job created then (and `false`); with another body, an error.
    pub async fn create_job(
        &self,
        config: &TrainConfig,
        idempotency: Option<(&str, &str)>,
        max_queued: i64,
    ) -> Result<CreatedJob, StoreError> {
        // A second try finds the key that a concurrent request with the same one committed
        // first (PostgreSQL; SQLite's write lock serialises the two).
        match self.try_create_job(config, idempotency, max_queued).await? {
            Some(created) => Ok(created),
            None => self
                .try_create_job(config, idempotency, max_queued)
                .await?
                .ok_or_else(|| StoreError::Corrupt("an idempotency key vanished".into())),
        }
    }

    /// [`Store::create_job`], or None (nothing stored) when another request stored the same
    /// idempotency key since this one looked.
    async fn try_create_job(
        &self,
        config: &TrainConfig,
        idempotency: Option<(&str, &str)>,
        max_queued: i64,
    ) -> Result<Option<CreatedJob>, StoreError> {
        let mut tx = self.write_transaction().await?;
        if let Some((key, hash)) = idempotency {
            let row =
                sqlx::query("SELECT request_hash, job_id FROM idempotency_keys WHERE key = $1")
                    .bind(key)
                    .fetch_optional(&mut *tx)
                    .await?;
            if let Some(row) = row {
                if row.get::<String, _>(0) != hash {
                    return Err(StoreError::IdempotencyConflict);
                }
                let id: JobId = row.get(1);
                tx.commit().await?;
                let job = self
                    .job(id)
                    .await?
                    .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?;
                return Ok(Some(CreatedJob {
                    job,
                    created: false,
                }));
            }
        }
        self.make_room(&mut tx, 1, max_queued).await?;
        let id = self.insert_job(&mut tx, config, None).await?;
        if let Some((key, hash)) = idempotency {
            let stored = sqlx::query(concat!(
                "INSERT INTO idempotency_keys (key, request_hash, job_id, created_at) \
                 VALUES ($1, $2, $3, ",
                now!(),
                ") ON CONFLICT (key) DO NOTHING"
            ))
            .bind(key)
            .bind(hash)
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if stored == 0 {
                // Rolled back with the job: the caller tries again and finds the key.
                return Ok(None);
            }
        }
        tx.commit().await?;
        let job = self
            .job(id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?;
        Ok(Some(CreatedJob { job, created: true }))
    }

    /// Whether `jobs` more queued jobs fit under `max_queued` (the 429 of `POST /jobs`).
    pub(super) async fn make_room(
        &self,
        tx: &mut sqlx::Transaction<'static, Any>,
        jobs: i64,
        max_queued: i64,
    ) -> Result<(), StoreError> {
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
            .fetch_one(&mut **tx)
            .await?;
        if queued + jobs > max_queued {
            return Err(StoreError::QueueFull {
                queued,
                what: "jobs",
            });
        }
        Ok(())
    }

    /// Inserts a queued job (of a sweep's configuration, for a sweep's) with its training
    /// task. A remote env's registration is checked to be there, and stays while the job
    /// commits (a delete of it waits for the lock, then counts this job).
    pub(super) async fn insert_job(
        &self,
        tx: &mut sqlx::Transaction<'static, Any>,
        config: &TrainConfig,
        sweep: Option<(SweepId, i64)>,
    ) -> Result<JobId, StoreError> {
        if !crate::env::is_builtin(&config.env) && !self.hold_env(tx, &config.env).await? {
            return Err(StoreError::EnvGone(config.env.clone()));
        }
        let id: JobId = sqlx::query_scalar(concat!(
            "INSERT INTO jobs (status, env, algorithm, config, total_steps, sweep_id, \
             sweep_config, created_at, updated_at) VALUES ('queued', $1, $2, $3, $4, $5, $6, ",
            now!(),
            ", ",
            now!(),
            ") RETURNING id"
        ))
        .bind(&config.env)
        .bind(config.algorithm.name())
        .bind(to_json(config)?)
        .bind(config.total_steps as i64)
        .bind(sweep.map(|(id, _)| id))
        .bind(sweep.map(|(_, config)| config))
        .fetch_one(&mut **tx)
        .await?;
        queue::enqueue(tx, TaskKind::Train, id, None, true).await?;
        self.announce(&mut **tx, StoreEvent::Queued(id)).await?;
        Ok(id)
    }

    pub async fn job(&self, id: JobId) -> Result<Option<JobRecord>, StoreError> {
        let row = sqlx::query_as::<_, JobRow>(concat!(
            "SELECT ",
            job_columns!(),
            " FROM jobs WHERE id = $1"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(JobRecord::try_from).transpose()
    }

    /// The jobs of a sweep, by configuration and then in the order they were stored (the
    /// seeds').
    pub async fn sweep_jobs(&self, sweep: SweepId) -> Result<Vec<JobRecord>, StoreError> {
        sqlx::query_as::<_, JobRow>(concat!(
            "SELECT ",
            job_columns!(),
            " FROM jobs WHERE sweep_id = $1 ORDER BY sweep_config, id"
        ))
        .bind(sweep)
        .fetch_all(&self.pool)
        .await?
        .into_iter()
        .map(JobRecord::try_from)
        .collect()
    }

    /// Newest first, filtered, one page of `limit` (plus whether more follow).
    pub async fn list_jobs(&self, filter: &JobFilter) -> Result<Page<JobRecord>, StoreError> {
        let rows = sqlx::query_as::<_, JobRow>(concat!("SELECT ", job_columns!(), " FROM jobs \
             WHERE ($1 IS NULL OR status = $1) AND ($2 IS NULL OR env = $2) AND ($3 IS NULL OR id < $3) \
             ORDER BY id DESC LIMIT $4"))
        .bind(filter.status)
        .bind(filter.env.as_deref())
        .bind(filter.before_id)
        .bind(filter.limit + 1)
        .fetch_all(&self.pool)
        .await?;
        let jobs = rows
            .into_iter()
            .map(JobRecord::try_from)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Page::of_overfetched(jobs, filter.limit))
    }

    pub async fn count_jobs(&self, filter: &JobFilter) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE ($1 IS NULL OR status = $1) AND ($2 IS NULL OR env = $2)",
        )
        .bind(filter.status)
        .bind(filter.env.as_deref())
        .fetch_one(&self.pool)
        .await?)
    }

    /// Whether a cancel of the job is stored (a job that no longer exists counts as one).
    pub async fn cancel_requested(&self, id: JobId) -> Result<bool, StoreError> {
        queue::cancel_flag(&self.pool, id).await
    }

    /// Deletes an ended job with its metrics, checkpoints and calibrations; None when there
    /// is no such job. The freed pages are reused by later writes, so a store whose ended
    /// jobs are deleted stops growing.
    pub async fn delete_job(&self, id: JobId) -> Result<Option<DeleteOutcome>, StoreError> {
        let mut tx = self.write_transaction().await?;
        self.lock_job(&mut tx, id).await?;
        let Some(status) = job_status(&mut tx, id).await? else {
            return Ok(None);
        };
        if !status.is_terminal() {
            return Ok(Some(DeleteOutcome::NotEnded(status)));
        }
        let pending: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM calibrations WHERE job_id = $1 \
             AND status IN ('queued', 'running')",
        )
        .bind(id)
        .fetch_one(&mut *tx)
        .await?;
        if pending > 0 {
            return Ok(Some(DeleteOutcome::CalibrationPending));
        }
        let held = super::models::versions_holding(&mut tx, JobsHeld::Job, id.0).await?;
        if !held.is_empty() {
            return Ok(Some(DeleteOutcome::HeldByModels(held)));
        }
        // Calibrations go with their checkpoints, the rest with the job (ON DELETE CASCADE).
        sqlx::query("DELETE FROM checkpoints WHERE job_id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM jobs WHERE id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(Some(DeleteOutcome::Deleted))
    }

    /// Cancels a queued job at once, or flags a running one for its worker.
    pub async fn request_cancel(&self, id: JobId) -> Result<Option<CancelOutcome>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let Some(status) = job_status(&mut tx, id).await? else {
            return Ok(None);
        };
        if status.is_terminal() {
            return Ok(Some(CancelOutcome::AlreadyEnded(status)));
        }
        // Its queued stage first (a task's row before its job's): a claim that took it
        // meanwhile (PostgreSQL) leaves it running, and the flag reaches its worker.
        let outcome = if queue::cancel_queued_stages(&mut tx, id).await? {
            sqlx::query("UPDATE jobs SET cancel_requested = 1 WHERE id = $1")
                .bind(id)
                .execute(&mut *tx)
                .await?;
            self.announce(&mut *tx, StoreEvent::Changed(id)).await?;
            CancelOutcome::CancelledWhileQueued
        } else {
            let flagged = sqlx::query(concat!(
                "UPDATE jobs SET cancel_requested = 1, updated_at = ",
                now!(),
                " WHERE id = $1 AND status IN ('queued', 'running')"
            ))
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if flagged > 0 {
                self.announce(&mut *tx, StoreEvent::CancelRequested(id))
                    .await?;
                CancelOutcome::Requested
            } else {
                // It ended meanwhile.
                CancelOutcome::AlreadyEnded(
                    job_status(&mut tx, id)
                        .await?
                        .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?,
                )
            }
        };
        tx.commit().await?;
        Ok(Some(outcome))
    }

    /// Ends a job's training with its result. The job succeeds, or, when it certifies its
    /// final checkpoint (`certify`), its own certification is queued as its next stage (first
    /// in line, as every certification: the worker that ends the training is the first to look)
    /// and the job succeeds when that ends. An earlier attempt's certification of the same
    /// checkpoint with the same options is not run again.
    pub async fn end_training(
        &self,
        lease: Lease,
        result: &TrainResult,
        certify: Option<&CertifyOptions>,
    ) -> Result<TrainingEnd, StoreError> {
        let result = to_json(result)?;
        let mut tx = self.write_transaction().await?;
        let task = queue::take(&mut tx, lease).await?;
        let id = task.job_id;
        sqlx::query("UPDATE jobs SET result = $1 WHERE id = $2")
            .bind(result)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        let certifying = match certify {
            Some(options) => {
                super::calibrations::next_own_certification(
                    &mut tx,
                    id,
                    options,
                    CertifiedPolicy::Sampled,
                )
                .await?
            }
            None => None,
        };
        let end = match certifying {
            Some(calibration) => {
                queue::enqueue(&mut tx, TaskKind::Certify, id, Some(calibration), true).await?;
                self.announce(&mut *tx, StoreEvent::Queued(id)).await?;
                TrainingEnd::Certifying(calibration)
            }
            None => {
                queue::mark(&mut tx, &task, JobStatus::Succeeded, None, None).await?;
                self.announce(&mut *tx, StoreEvent::Changed(id)).await?;
                TrainingEnd::Succeeded
            }
        };
        tx.commit().await?;
        Ok(end)
    }
}

/// What a claimed training needs: the job's config and latest checkpoint. Metric points past
/// that checkpoint (written before a crash) are dropped: the resumed run recomputes them.
pub(super) async fn training_work(
    tx: &mut sqlx::Transaction<'static, Any>,
    id: JobId,
) -> Result<Work, StoreError> {
    let config: String = sqlx::query_scalar("SELECT config FROM jobs WHERE id = $1")
        .bind(id)
        .fetch_one(&mut **tx)
        .await?;
    let config = parse_json::<TrainConfig>(&config, "config")?;
    let checkpoint: Option<(i64, Vec<u8>)> = sqlx::query_as(
        "SELECT step, data FROM checkpoints WHERE job_id = $1 ORDER BY n DESC LIMIT 1",
    )
    .bind(id)
    .fetch_optional(&mut **tx)
    .await?;
    let resume_step = checkpoint.as_ref().map_or(0, |(step, _)| *step);
    sqlx::query("DELETE FROM metrics WHERE job_id = $1 AND step > $2")
        .bind(id)
        .bind(resume_step)
        .execute(&mut **tx)
        .await?;
    Ok(Work::Train {
        config,
        checkpoint: checkpoint.map(|(_, data)| data),
    })
}

/// A job's status inside a write transaction; None when there is no such job.
async fn job_status(
    tx: &mut sqlx::Transaction<'static, Any>,
    id: JobId,
) -> Result<Option<JobStatus>, StoreError> {
    Ok(sqlx::query_scalar("SELECT status FROM jobs WHERE id = $1")
        .bind(id)
        .fetch_optional(&mut **tx)
        .await?)
}

fn readable<T>(parsed: Result<T, StoreError>, job_id: JobId) -> Option<T> {
    parsed
        .map_err(|e| tracing::warn!("job {job_id}: {e}; shown without it"))
        .ok()
}

/// A `jobs` row as SQLite holds it, read by column name ([`job_columns!`]).
#[derive(sqlx::FromRow)]
struct JobRow {
    id: JobId,
    status: JobStatus,
    config: String,
    steps_done: i64,
    train_seconds: f64,
    /// 0 or 1 (the flags are integers on both engines).
    cancel_requested: i64,
    latest_metrics: Option<String>,
    result: Option<String>,
    error: Option<String>,
    attempts: i64,
    worker_id: Option<String>,
    created_at: String,
    started_at: Option<String>,
    finished_at: Option<String>,
    updated_at: String,
    sweep_id: Option<SweepId>,
    sweep_config: Option<i64>,
}

impl TryFrom<JobRow> for JobRecord {
    type Error = StoreError;

    fn try_from(row: JobRow) -> Result<JobRecord, StoreError> {
        let id = row.id;
        Ok(JobRecord {
            id,
            status: row.status,
            config: parse_json(&row.config, "config")?,
            steps_done: row.steps_done as u64,
            train_seconds: row.train_seconds,
            cancel_requested: row.cancel_requested != 0,
            // A summary that no longer reads (a NaN written as null by an older version) is left
            // out of this job's view rather than failing every list that holds the job.
            latest_metrics: row
                .latest_metrics
                .and_then(|t| readable(parse_json(&t, "latest metrics"), id)),
            result: row
                .result
                .and_then(|t| readable(parse_json(&t, "result"), id)),
            error: row.error,
            attempts: row.attempts,
            worker: row.worker_id,
            created_at: row.created_at,
            started_at: row.started_at,
            finished_at: row.finished_at,
            updated_at: row.updated_at,
            sweep_id: row.sweep_id,
            sweep_config: row.sweep_config,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::Algorithm;
    use crate::store::StoreOptions;
    use crate::store::testing::{CERTIFY, checkpoint, store_with_a_running_job};

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_posts_with_one_idempotency_key_make_one_job() {
        let (store, _, _, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        let posts = (0..8).map(|_| {
            let (store, config) = (store.clone(), config.clone());
            tokio::spawn(async move {
                store
                    .create_job(&config, Some(("key", "hash")), 100)
                    .await
                    .unwrap()
            })
        });
        let mut made = Vec::new();
        for post in posts {
            made.push(post.await.unwrap());
        }
        assert!(made.iter().all(|m| m.job.id == made[0].job.id), "one job");
        assert_eq!(made.iter().filter(|m| m.created).count(), 1);
        assert!(matches!(
            store
                .create_job(&config, Some(("key", "another")), 100)
                .await,
            Err(StoreError::IdempotencyConflict)
        ));
    }

    #[tokio::test]
    async fn only_an_ended_job_without_pending_calibrations_is_deleted_with_all_it_has() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        store
            .record_progress(lease, &[], 0.0, Some(checkpoint(1)))
            .await
            .unwrap();
        assert_eq!(
            store.delete_job(id).await.unwrap(),
            Some(DeleteOutcome::NotEnded(JobStatus::Running))
        );
        store
            .end_task(lease, JobStatus::Failed, Some("x"))
            .await
            .unwrap();
        store
            .request_calibration(id, 1, &CERTIFY, 10)
            .await
            .unwrap();
        assert_eq!(
            store.delete_job(id).await.unwrap(),
            Some(DeleteOutcome::CalibrationPending)
        );
        let certifying = store.claim("a").await.unwrap().unwrap();
        store
            .end_task(certifying.lease, JobStatus::Failed, Some("y"))
            .await
            .unwrap();
        assert_eq!(
            store.delete_job(id).await.unwrap(),
            Some(DeleteOutcome::Deleted)
        );
        assert!(store.job(id).await.unwrap().is_none());
        assert!(store.checkpoints(id).await.unwrap().is_empty());
        assert!(store.calibrations(id).await.unwrap().is_empty());
        assert_eq!(store.delete_job(id).await.unwrap(), None);
    }

    #[tokio::test]
    async fn a_job_whose_stored_summary_no_longer_reads_is_still_listed() {
        let (store, id, _, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        // What an older version wrote for a diverged run: NaN as null in a plain number.
        sqlx::query(
            "UPDATE jobs SET latest_metrics = '{\"step\": 1, \"entropy\": null}' WHERE id = $1",
        )
        .bind(id)
        .execute(&store.pool)
        .await
        .unwrap();
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(job.latest_metrics, None);
        let listed = store
            .list_jobs(&JobFilter {
                limit: 10,
                ..Default::default()
            })
            .await
            .unwrap()
            .items;
        assert_eq!(listed.len(), 1);
    }
}
