//! Certified calibrations of stored checkpoints: a queue of their own beside the jobs', and the
//! certification each one produced.

use serde::{Deserialize, Serialize};
use sqlx::Row;

use super::{JobId, JobStatus, Lease, Store, StoreError, parse_json, to_json};
use crate::agent::certify::{Certification, CertifiedLevel, CertifyOptions};

/// A certified calibration of one checkpoint, without its drawn states: the resource of
/// `/jobs/{id}/calibrations` and of the stream's `calibration` events.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CalibrationRecord {
    pub id: i64,
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// The number of the checkpoint certified.
    #[serde(rename = "checkpoint")]
    pub checkpoint_n: i64,
    /// A calibration has a job's lifecycle: queued -> running -> succeeded | failed | cancelled.
    pub status: JobStatus,
    /// The job's own certification of its final checkpoint, run before the job succeeds (else
    /// one asked for with `POST /jobs/{id}/calibrations`).
    pub at_job_end: bool,
    #[serde(flatten)]
    pub options: CertifyOptions,
    /// Episodes played so far, of `episodes + test_episodes`.
    pub episodes_done: u64,
    pub error: Option<String>,
    pub attempts: i64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
    /// What the certification found, read at the job's alpha (once succeeded).
    pub certification: Option<CertificationSummary>,
}

/// A succeeded certification in brief: read at the job's alpha, with its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CertificationSummary {
    #[serde(flatten)]
    pub level: CertifiedLevel,
    /// sigma(s) from the uncertainty head; false: constant-width intervals (sigma = 1).
    pub uncertainty_head: bool,
    /// Env steps played, the continuations past the time limit included.
    pub env_steps: u64,
    pub seconds: f64,
}

impl CertificationSummary {
    pub fn new(certification: &Certification, alpha: f64) -> CertificationSummary {
        CertificationSummary {
            level: certification.level(alpha),
            uncertainty_head: certification.uncertainty_head,
            env_steps: certification.env_steps,
            seconds: certification.seconds,
        }
    }
}

/// A calibration handed to a worker, with the checkpoint to certify.
pub struct ClaimedCalibration {
    pub record: CalibrationRecord,
    pub lease: Lease,
    pub checkpoint: Vec<u8>,
}

/// What `begin_job_end_calibration` found: the certification done by an earlier attempt, or
/// the row this attempt now runs, leased to its worker.
pub enum JobEndCalibration {
    Done(CalibrationRecord),
    Begun {
        record: CalibrationRecord,
        lease: Lease,
    },
}

/// The UPDATE that hands calibrations to worker `$1` under a new lease (modifier `$2`); the
/// caller adds which rows.
macro_rules! take_calibration {
    () => {
        concat!(
            "UPDATE calibrations SET status = 'running', attempts = attempts + 1, \
             episodes_done = 0, worker_id = $1, lease_expires_at = ",
            lease_end!(2),
            ", started_at = COALESCE(started_at, ",
            now!(),
            "), updated_at = ",
            now!()
        )
    };
}

macro_rules! calibration_columns {
    () => {
        "id, job_id, checkpoint_n, status, at_job_end, episodes, test_episodes, seed, \
         episodes_done, error, attempts, created_at, started_at, finished_at, updated_at, summary"
    };
}

/// What `request_calibration` did: the calibration, and whether this call queued it (false:
/// the same certification was already queued, running or done).
#[derive(Debug, Clone, PartialEq)]
pub struct RequestedCalibration {
    pub record: CalibrationRecord,
    pub created: bool,
}

impl Store {
    /// Queues a certification of checkpoint `n` of a job, or returns the one already there with
    /// the same options (queued, running or succeeded: a certification is deterministic, so
    /// running it again would give the same states) and `false`.
    /// More than `max_queued` queued calibrations is refused.
    pub async fn request_calibration(
        &self,
        job_id: JobId,
        n: i64,
        options: &CertifyOptions,
        max_queued: i64,
    ) -> Result<RequestedCalibration, StoreError> {
        let mut tx = self.write_transaction().await?;
        self.lock_job(&mut tx, job_id).await?;
        // Looked up under the lock: the retention may have pruned it since the caller looked.
        let kept: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM checkpoints WHERE job_id = $1 AND n = $2")
                .bind(job_id)
                .bind(n)
                .fetch_one(&mut *tx)
                .await?;
        if kept == 0 {
            return Err(StoreError::NoCheckpoint(job_id, n));
        }
        let existing: Option<i64> = sqlx::query_scalar(
            "SELECT id FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 AND episodes = $3 \
             AND test_episodes = $4 AND seed = $5 AND status IN ('queued', 'running', 'succeeded') \
             ORDER BY id DESC LIMIT 1",
        )
        .bind(job_id)
        .bind(n)
        .bind(options.episodes as i64)
        .bind(options.test_episodes as i64)
        .bind(options.seed as i64)
        .fetch_optional(&mut *tx)
        .await?;
        let (id, created) = match existing {
            Some(id) => (id, false),
            None => {
                let queued: i64 = sqlx::query_scalar(
                    "SELECT COUNT(*) FROM calibrations WHERE status = 'queued' AND at_job_end = 0",
                )
                .fetch_one(&mut *tx)
                .await?;
                if queued >= max_queued {
                    return Err(StoreError::QueueFull {
                        queued,
                        what: "calibrations",
                    });
                }
                let id = insert_calibration(&mut tx, job_id, n, options, false).await?;
                (id, true)
            }
        };
        tx.commit().await?;
        let record = self
            .calibration(id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("calibration {id} missing")))?;
        Ok(RequestedCalibration { record, created })
    }

    /// The job's own certification of checkpoint `n`, taken by its worker: the row a previous
    /// attempt left (queued again after a crash or shutdown) is reused, else one is inserted.
    /// Returns the running row, leased to `worker`, or the succeeded one when an earlier attempt
    /// finished it. Only the holder of the job's lease may take it up.
    pub async fn begin_job_end_calibration(
        &self,
        job_id: JobId,
        job_lease: Lease,
        n: i64,
        options: &CertifyOptions,
        worker: &str,
    ) -> Result<JobEndCalibration, StoreError> {
        let mut tx = self.write_transaction().await?;
        // A worker that lost the job must not take its certification from the one that has it.
        super::hold_job(&mut *tx, job_id, job_lease, &self.lease_modifier()).await?;
        let existing = sqlx::query(
            "SELECT id, status FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 \
             AND at_job_end = 1 AND episodes = $3 AND test_episodes = $4 AND seed = $5 \
             AND status IN ('queued', 'running', 'succeeded') ORDER BY id DESC LIMIT 1",
        )
        .bind(job_id)
        .bind(n)
        .bind(options.episodes as i64)
        .bind(options.test_episodes as i64)
        .bind(options.seed as i64)
        .fetch_optional(&mut *tx)
        .await?;
        let (id, done) = match existing {
            Some(row) => (row.get(0), row.get::<String, _>(1) == "succeeded"),
            None => {
                let id = insert_calibration(&mut tx, job_id, n, options, true).await?;
                (id, false)
            }
        };
        let attempt = if done {
            None
        } else {
            let attempt: i64 = sqlx::query_scalar(concat!(
                take_calibration!(),
                " WHERE id = $3 RETURNING attempts"
            ))
            .bind(worker)
            .bind(self.lease_modifier())
            .bind(id)
            .fetch_one(&mut *tx)
            .await?;
            Some(attempt)
        };
        tx.commit().await?;
        let record = self
            .calibration(id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("calibration {id} missing")))?;
        Ok(match attempt {
            None => JobEndCalibration::Done(record),
            Some(attempt) => JobEndCalibration::Begun {
                record,
                lease: Lease { attempt },
            },
        })
    }

    /// Atomically moves the oldest queued calibration asked for over the API to running, leased
    /// to `worker`, and returns it with its checkpoint. (A job's own certification is run by the
    /// job's worker.)
    pub async fn claim_calibration(
        &self,
        worker: &str,
    ) -> Result<Option<ClaimedCalibration>, StoreError> {
        let mut tx = self.write_transaction().await?;
        // As a job's claim (Store::claim_job).
        macro_rules! claim {
            ($lock:literal) => {
                concat!(
                    take_calibration!(),
                    " WHERE status = 'queued' AND id = (SELECT id FROM calibrations \
                     WHERE status = 'queued' AND at_job_end = 0 ORDER BY id LIMIT 1",
                    $lock,
                    ") RETURNING id, attempts"
                )
            };
        }
        let claim = match self.dialect {
            super::Dialect::Sqlite => claim!(""),
            super::Dialect::Postgres => claim!(" FOR UPDATE SKIP LOCKED"),
        };
        let claimed: Option<(i64, i64)> = sqlx::query_as(claim)
            .bind(worker)
            .bind(self.lease_modifier())
            .fetch_optional(&mut *tx)
            .await?;
        let Some((id, attempt)) = claimed else {
            tx.commit().await?;
            return Ok(None);
        };
        let row = sqlx::query_as::<_, CalibrationRow>(concat!(
            "SELECT ",
            calibration_columns!(),
            " FROM calibrations WHERE id = $1"
        ))
        .bind(id)
        .fetch_one(&mut *tx)
        .await?;
        let record = CalibrationRecord::try_from(row)?;
        let checkpoint: Vec<u8> =
            sqlx::query_scalar("SELECT data FROM checkpoints WHERE job_id = $1 AND n = $2")
                .bind(record.job_id)
                .bind(record.checkpoint_n)
                .fetch_one(&mut *tx)
                .await?;
        tx.commit().await?;
        Ok(Some(ClaimedCalibration {
            record,
            lease: Lease { attempt },
            checkpoint,
        }))
    }

    /// Records how many episodes a running calibration has played, and renews its lease.
    pub async fn calibration_progress(
        &self,
        id: i64,
        lease: Lease,
        done: u64,
    ) -> Result<(), StoreError> {
        self.hold_calibration(id, lease, Some(done)).await
    }

    /// Renews the worker's lease on a running calibration.
    pub async fn renew_calibration_lease(&self, id: i64, lease: Lease) -> Result<(), StoreError> {
        self.hold_calibration(id, lease, None).await
    }

    /// Renews the lease (and records the episodes done, when given); a lease that ended is
    /// not renewed: [`StoreError::LeaseLost`].
    async fn hold_calibration(
        &self,
        id: i64,
        lease: Lease,
        done: Option<u64>,
    ) -> Result<(), StoreError> {
        let held = sqlx::query(concat!(
            "UPDATE calibrations SET episodes_done = COALESCE($1, episodes_done), \
             updated_at = CASE WHEN $1 IS NULL THEN updated_at ELSE ",
            now!(),
            " END, lease_expires_at = ",
            lease_end!(2),
            " WHERE id = $3 AND status = 'running' AND attempts = $4"
        ))
        .bind(done.map(|done| done as i64))
        .bind(self.lease_modifier())
        .bind(id)
        .bind(lease.attempt)
        .execute(&self.pool)
        .await?
        .rows_affected();
        if held == 0 {
            return Err(StoreError::LeaseLost);
        }
        Ok(())
    }

    /// Ends a calibration: `succeeded` with its certification, `failed` with the error,
    /// `cancelled`, or back to `queued` (shutdown).
    /// `alpha` is the job's: the level the summary reads the certification at.
    pub async fn finish_calibration(
        &self,
        id: i64,
        lease: Lease,
        status: JobStatus,
        certification: Option<(&Certification, f64)>,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let summary = certification
            .map(|(c, alpha)| to_json(&CertificationSummary::new(c, alpha)))
            .transpose()?;
        let result = certification.map(|(c, _)| to_json(c)).transpose()?;
        let done =
            certification.map(|(c, _)| (c.options.episodes + c.options.test_episodes) as i64);
        let ended = sqlx::query(concat!(
            "UPDATE calibrations SET status = $1, summary = $2, result = $3, error = $4, \
             episodes_done = COALESCE($5, episodes_done), \
             finished_at = CASE WHEN $1 = 'queued' THEN NULL ELSE ",
            now!(),
            " END, lease_expires_at = NULL, updated_at = ",
            now!(),
            " WHERE id = $6 AND status = 'running' AND attempts = $7"
        ))
        .bind(status)
        .bind(summary)
        .bind(result)
        .bind(error)
        .bind(done)
        .bind(id)
        .bind(lease.attempt)
        .execute(&self.pool)
        .await?
        .rows_affected();
        if ended == 0 {
            return Err(StoreError::LeaseLost);
        }
        Ok(())
    }

    pub async fn calibration(&self, id: i64) -> Result<Option<CalibrationRecord>, StoreError> {
        let row = sqlx::query_as::<_, CalibrationRow>(concat!(
            "SELECT ",
            calibration_columns!(),
            " FROM calibrations WHERE id = $1"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(CalibrationRecord::try_from).transpose()
    }

    /// The drawn states of a succeeded calibration.
    pub async fn certification(&self, id: i64) -> Result<Option<Certification>, StoreError> {
        self.certification_json(id)
            .await?
            .map(|t| parse_json(&t, "certification"))
            .transpose()
    }

    /// The same as stored, JSON, for a caller that parses it off the async threads.
    pub async fn certification_json(&self, id: i64) -> Result<Option<String>, StoreError> {
        let text: Option<Option<String>> =
            sqlx::query_scalar("SELECT result FROM calibrations WHERE id = $1")
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
        Ok(text.flatten())
    }

    /// The calibrations of a job, newest first.
    pub async fn calibrations(&self, job_id: JobId) -> Result<Vec<CalibrationRecord>, StoreError> {
        let rows = sqlx::query_as::<_, CalibrationRow>(concat!(
            "SELECT ",
            calibration_columns!(),
            " FROM calibrations WHERE job_id = $1 ORDER BY id DESC"
        ))
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(CalibrationRecord::try_from).collect()
    }

    /// The id of the newest succeeded calibration of checkpoint `n` of a job: the one `/predict`
    /// serves.
    pub async fn certified_calibration_id(
        &self,
        job_id: JobId,
        n: i64,
    ) -> Result<Option<i64>, StoreError> {
        Ok(sqlx::query_scalar(
            "SELECT MAX(id) FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 \
             AND status = 'succeeded'",
        )
        .bind(job_id)
        .bind(n)
        .fetch_one(&self.pool)
        .await?)
    }

    /// The newest succeeded calibration of a job's latest checkpoint (what `GET /jobs/{id}`
    /// shows), for many jobs in one query.
    pub async fn latest_certifications(
        &self,
        job_ids: &[JobId],
    ) -> Result<Vec<CalibrationRecord>, StoreError> {
        if job_ids.is_empty() {
            return Ok(Vec::new());
        }
        // One placeholder per id (a page of the job list: at most a few hundred).
        let placeholders = (1..=job_ids.len())
            .map(|i| format!("${i}"))
            .collect::<Vec<_>>()
            .join(", ");
        let sql = format!(
            concat!(
                "SELECT ",
                calibration_columns!(),
                " FROM calibrations WHERE id IN (SELECT MAX(c.id) FROM calibrations c \
                 WHERE c.job_id IN ({}) AND c.status = 'succeeded' AND c.checkpoint_n = \
                 (SELECT MAX(n) FROM checkpoints k WHERE k.job_id = c.job_id) GROUP BY c.job_id)"
            ),
            placeholders
        );
        let mut query = sqlx::query_as::<_, CalibrationRow>(sqlx::AssertSqlSafe(sql));
        for id in job_ids {
            query = query.bind(*id);
        }
        let rows = query.fetch_all(&self.pool).await?;
        rows.into_iter().map(CalibrationRecord::try_from).collect()
    }
}

async fn insert_calibration(
    tx: &mut sqlx::Transaction<'static, sqlx::Any>,
    job_id: JobId,
    n: i64,
    options: &CertifyOptions,
    at_job_end: bool,
) -> Result<i64, StoreError> {
    Ok(sqlx::query_scalar(concat!(
        "INSERT INTO calibrations (job_id, checkpoint_n, status, at_job_end, episodes, \
         test_episodes, seed, created_at, updated_at) VALUES ($1, $2, 'queued', $3, $4, $5, $6, ",
        now!(),
        ", ",
        now!(),
        ") RETURNING id"
    ))
    .bind(job_id)
    .bind(n)
    .bind(i64::from(at_job_end))
    .bind(options.episodes as i64)
    .bind(options.test_episodes as i64)
    .bind(options.seed as i64)
    .fetch_one(&mut **tx)
    .await?)
}

/// A `calibrations` row as SQLite holds it, read by column name ([`calibration_columns!`]).
#[derive(sqlx::FromRow)]
struct CalibrationRow {
    id: i64,
    job_id: JobId,
    checkpoint_n: i64,
    status: JobStatus,
    /// 0 or 1.
    at_job_end: i64,
    episodes: i64,
    test_episodes: i64,
    /// The u64 seed's bits.
    seed: i64,
    episodes_done: i64,
    error: Option<String>,
    attempts: i64,
    created_at: String,
    started_at: Option<String>,
    finished_at: Option<String>,
    updated_at: String,
    summary: Option<String>,
}

impl TryFrom<CalibrationRow> for CalibrationRecord {
    type Error = StoreError;

    fn try_from(row: CalibrationRow) -> Result<CalibrationRecord, StoreError> {
        Ok(CalibrationRecord {
            id: row.id,
            job_id: row.job_id,
            checkpoint_n: row.checkpoint_n,
            status: row.status,
            at_job_end: row.at_job_end != 0,
            options: CertifyOptions {
                episodes: row.episodes as usize,
                test_episodes: row.test_episodes as usize,
                seed: row.seed as u64,
            },
            episodes_done: row.episodes_done as u64,
            error: row.error,
            attempts: row.attempts,
            created_at: row.created_at,
            started_at: row.started_at,
            finished_at: row.finished_at,
            updated_at: row.updated_at,
            certification: row
                .summary
                .map(|t| parse_json(&t, "certification summary"))
                .transpose()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{Algorithm, TrainConfig};
    use crate::store::{CancelOutcome, NewCheckpoint, StoreOptions};

    /// A store in a file of its own (an in-memory database would be one per pool connection),
    /// with one job claimed by worker "a" that stored checkpoint 1.
    async fn store_with_a_checkpointed_job(
        options: StoreOptions,
    ) -> (Store, JobId, Lease, tempfile::TempDir) {
        let dir = tempfile::tempdir().unwrap();
        let url = crate::store::test_database::url(dir.path());
        let store = Store::connect_with(&url, options).await.unwrap();
        let config = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let job = store.create_job(&config, None, 10).await.unwrap().job;
        let lease = store.claim_job("a").await.unwrap().unwrap().lease;
        store
            .record_progress(
                job.id,
                lease,
                &[],
                0.0,
                Some(NewCheckpoint {
                    step: 64,
                    eval_reward: None,
                    data: b"checkpoint",
                }),
            )
            .await
            .unwrap();
        (store, job.id, lease, dir)
    }

    const OPTIONS: CertifyOptions = CertifyOptions {
        episodes: 10,
        test_episodes: 5,
        seed: 0,
    };

    async fn begin(store: &Store, id: JobId, lease: Lease) -> (CalibrationRecord, Lease) {
        match store
            .begin_job_end_calibration(id, lease, 1, &OPTIONS, "a")
            .await
            .unwrap()
        {
            JobEndCalibration::Begun { record, lease } => (record, lease),
            JobEndCalibration::Done(_) => panic!("nothing was certified yet"),
        }
    }

    #[tokio::test]
    async fn a_job_cancelled_in_the_queue_cancels_its_pending_certification() {
        let (store, id, job_lease, _dir) =
            store_with_a_checkpointed_job(StoreOptions::default()).await;
        // Certifying, then sent back to the queue by a shutdown: job and row queued.
        let (row, lease) = begin(&store, id, job_lease).await;
        store
            .finish_calibration(row.id, lease, JobStatus::Queued, None, None)
            .await
            .unwrap();
        store.requeue(id, job_lease).await.unwrap();
        assert_eq!(
            store.request_cancel(id).await.unwrap(),
            Some(CancelOutcome::CancelledWhileQueued)
        );
        let row = store.calibration(row.id).await.unwrap().unwrap();
        assert_eq!(row.status, JobStatus::Cancelled);
        // And asking for the same certification again queues a new one, not the dead row.
        let RequestedCalibration {
            record: asked,
            created,
        } = store
            .request_calibration(id, 1, &OPTIONS, 10)
            .await
            .unwrap();
        assert!(created && asked.id != row.id && asked.status == JobStatus::Queued);
    }

    #[tokio::test]
    async fn a_job_whose_stored_summary_no_longer_reads_is_still_listed() {
        let (store, id, _, _dir) = store_with_a_checkpointed_job(StoreOptions::default()).await;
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
            .list_jobs(&crate::store::JobFilter {
                limit: 10,
                ..Default::default()
            })
            .await
            .unwrap()
            .items;
        assert_eq!(listed.len(), 1);
    }

    #[tokio::test]
    async fn a_failed_job_fails_its_running_certification_and_the_queue_is_bounded() {
        let (store, id, job_lease, _dir) =
            store_with_a_checkpointed_job(StoreOptions::default()).await;
        let (row, _) = begin(&store, id, job_lease).await;
        assert_eq!(row.status, JobStatus::Running);
        store
            .finish_job(
                id,
                job_lease,
                JobStatus::Failed,
                None,
                Some("trainer panicked"),
            )
            .await
            .unwrap();
        let row = store.calibration(row.id).await.unwrap().unwrap();
        assert_eq!(
            (row.status, row.error.as_deref()),
            (JobStatus::Failed, Some("its job failed"))
        );
        let created = store
            .request_calibration(id, 1, &OPTIONS, 1)
            .await
            .unwrap()
            .created;
        assert!(created);
        let other = CertifyOptions { seed: 1, ..OPTIONS };
        assert!(matches!(
            store.request_calibration(id, 1, &other, 1).await,
            Err(StoreError::QueueFull {
                queued: 1,
                what: "calibrations"
            })
        ));
    }

    #[tokio::test]
    async fn a_calibration_whose_lease_ended_is_requeued_and_its_old_worker_refused() {
        let options = StoreOptions {
            lease: std::time::Duration::ZERO,
            ..StoreOptions::default()
        };
        let (store, id, job_lease, _dir) = store_with_a_checkpointed_job(options).await;
        store
            .finish_job(id, job_lease, JobStatus::Succeeded, None, None)
            .await
            .unwrap();
        store
            .request_calibration(id, 1, &OPTIONS, 10)
            .await
            .unwrap();
        let old = store.claim_calibration("a").await.unwrap().unwrap();
        store.requeue_expired(3).await.unwrap();
        let new = store.claim_calibration("b").await.unwrap().unwrap();
        assert_eq!(new.record.id, old.record.id);
        assert!(matches!(
            store
                .calibration_progress(old.record.id, old.lease, 3)
                .await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store
                .finish_calibration(old.record.id, old.lease, JobStatus::Failed, None, Some("x"))
                .await,
            Err(StoreError::LeaseLost)
        ));
        store
            .calibration_progress(new.record.id, new.lease, 3)
            .await
            .unwrap();
        let row = store.calibration(new.record.id).await.unwrap().unwrap();
        assert_eq!((row.status, row.episodes_done), (JobStatus::Running, 3));
    }
}
