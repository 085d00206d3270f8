//! Persistence over sqlx + SQLite: jobs, metric points, checkpoints and idempotency keys.
//! All SQL of the project lives in this module.
//!
//! Claiming a job is one atomic statement (`UPDATE ... WHERE id = (SELECT ...) RETURNING`), the
//! shape that becomes `FOR UPDATE SKIP LOCKED` on PostgreSQL when workers scale out.

pub mod notify;

use std::str::FromStr;

use serde::{Deserialize, Serialize};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};

use crate::agent::{MetricPoint, TrainConfig, TrainResult};

/// RFC 3339 UTC timestamp with milliseconds, computed by SQLite. (Macros, not consts: sqlx
/// takes only static SQL, which `concat!` builds from literals.)
macro_rules! now {
    () => {
        "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')"
    };
}

macro_rules! job_columns {
    () => {
        "id, status, config, steps_done, train_seconds, cancel_requested, latest_metrics, result, \
         error, attempts, created_at, started_at, finished_at, updated_at"
    };
}

// After the macros, which it uses (macro_rules! scope is textual).
pub mod calibrations;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database error: {0}")]
    Database(#[from] sqlx::Error),
    #[error("migration failed: {0}")]
    Migration(#[from] sqlx::migrate::MigrateError),
    #[error("stored data is corrupt: {0}")]
    Corrupt(String),
    #[error("the queue is full ({queued} {what} queued)")]
    QueueFull { queued: i64, what: &'static str },
    #[error("idempotency key already used with another request body")]
    IdempotencyConflict,
}

/// The lifecycle of a job: queued -> running -> succeeded | failed | cancelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

impl FromStr for JobStatus {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "queued" => JobStatus::Queued,
            "running" => JobStatus::Running,
            "succeeded" => JobStatus::Succeeded,
            "failed" => JobStatus::Failed,
            "cancelled" => JobStatus::Cancelled,
            other => {
                return Err(format!(
                    "unknown status '{other}'; allowed: queued, running, succeeded, failed, cancelled"
                ));
            }
        })
    }
}

/// A job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub id: i64,
    pub status: JobStatus,
    pub config: TrainConfig,
    pub steps_done: u64,
    pub train_seconds: f64,
    pub cancel_requested: bool,
    pub latest_metrics: Option<MetricPoint>,
    pub result: Option<TrainResult>,
    pub error: Option<String>,
    pub attempts: i64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
}

/// A checkpoint's metadata (the blob is fetched separately).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CheckpointInfo {
    /// 1, 2, ... in the order the checkpoints were taken.
    pub n: i64,
    pub step: u64,
    pub eval_reward: Option<f64>,
    pub created_at: String,
    pub size_bytes: i64,
}

/// A job handed to a worker.
pub struct ClaimedJob {
    pub id: i64,
    pub config: TrainConfig,
    /// The latest checkpoint, when the job ran before (a restart after a crash or shutdown).
    pub checkpoint: Option<Vec<u8>>,
}

/// What a starting server did with the jobs a dead process left running.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recovery {
    /// Back in the queue, to resume from their latest checkpoint.
    pub requeued: u64,
    /// Interrupted `--max-attempts` times: ended failed.
    pub failed: u64,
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

/// Filter and page of `list_jobs`.
#[derive(Debug, Clone, Default)]
pub struct JobFilter {
    pub status: Option<JobStatus>,
    pub env: Option<String>,
    /// Seek pagination: jobs with an id below this one (newest first).
    pub before_id: Option<i64>,
    pub limit: i64,
}

#[derive(Clone)]
pub struct Store {
    pool: SqlitePool,
}

impl Store {
    /// Opens (creating if missing) the database at `url` (`sqlite://PATH` or `sqlite::memory:`),
    /// in WAL mode, and applies the migrations.
    pub async fn connect(url: &str) -> Result<Store, StoreError> {
        let options = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            // FULL: a committed transaction survives power loss, not only a process crash.
            .synchronous(SqliteSynchronous::Full)
            .foreign_keys(true)
            .busy_timeout(std::time::Duration::from_secs(10));
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(options)
            .await?;
        sqlx::migrate!("./migrations").run(&pool).await?;
        Ok(Store { pool })
    }

    /// A transaction that takes SQLite's write lock at once. A deferred one that reads first
    /// fails with SQLITE_BUSY (no waiting) when another connection writes before it upgrades;
    /// BEGIN IMMEDIATE waits for the lock instead (busy_timeout).
    async fn write_transaction(
        &self,
    ) -> Result<sqlx::Transaction<'static, sqlx::Sqlite>, StoreError> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// Inserts a queued job. With an idempotency key already seen for the same body, returns
    /// the job created then (and `false`); with another body, an error.
    pub async fn create_job(
        &self,
        config: &TrainConfig,
        idempotency: Option<(&str, &str)>,
        max_queued: i64,
    ) -> Result<(JobRecord, bool), StoreError> {
        let mut tx = self.write_transaction().await?;
        if let Some((key, hash)) = idempotency {
            let row =
                sqlx::query("SELECT request_hash, job_id FROM idempotency_keys WHERE key = ?")
                    .bind(key)
                    .fetch_optional(&mut *tx)
                    .await?;
            if let Some(row) = row {
                if row.get::<String, _>(0) != hash {
                    return Err(StoreError::IdempotencyConflict);
                }
                let id: i64 = row.get(1);
                tx.commit().await?;
                let job = self
                    .job(id)
                    .await?
                    .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?;
                return Ok((job, false));
            }
        }
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
            .fetch_one(&mut *tx)
            .await?;
        if queued >= max_queued {
            return Err(StoreError::QueueFull {
                queued,
                what: "jobs",
            });
        }
        let config_json = to_json(config)?;
        let id: i64 = sqlx::query_scalar(concat!("INSERT INTO jobs (status, env, algorithm, config, total_steps, created_at, updated_at) \
             VALUES ('queued', ?, ?, ?, ?, ", now!(), ", ", now!(), ") RETURNING id"))
        .bind(&config.env)
        .bind(config.algorithm.name())
        .bind(config_json)
        .bind(config.total_steps as i64)
        .fetch_one(&mut *tx)
        .await?;
        if let Some((key, hash)) = idempotency {
            sqlx::query(concat!("INSERT INTO idempotency_keys (key, request_hash, job_id, created_at) VALUES (?, ?, ?, ", now!(), ")"))
            .bind(key)
            .bind(hash)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        let job = self
            .job(id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?;
        Ok((job, true))
    }

    pub async fn job(&self, id: i64) -> Result<Option<JobRecord>, StoreError> {
        let row = sqlx::query(concat!(
            "SELECT ",
            job_columns!(),
            " FROM jobs WHERE id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(|r| job_from_row(&r)).transpose()
    }

    /// Newest first, filtered, one page of `limit` (plus whether more follow).
    pub async fn list_jobs(
        &self,
        filter: &JobFilter,
    ) -> Result<(Vec<JobRecord>, bool), StoreError> {
        let rows = sqlx::query(concat!("SELECT ", job_columns!(), " FROM jobs \
             WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR env = ?2) AND (?3 IS NULL OR id < ?3) \
             ORDER BY id DESC LIMIT ?4"))
        .bind(filter.status.map(JobStatus::as_str))
        .bind(filter.env.as_deref())
        .bind(filter.before_id)
        .bind(filter.limit + 1)
        .fetch_all(&self.pool)
        .await?;
        let mut jobs = rows
            .iter()
            .map(job_from_row)
            .collect::<Result<Vec<_>, _>>()?;
        let more = jobs.len() as i64 > filter.limit;
        jobs.truncate(filter.limit as usize);
        Ok((jobs, more))
    }

    pub async fn count_jobs(&self, filter: &JobFilter) -> Result<i64, StoreError> {
        Ok(sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR env = ?2)",
        )
        .bind(filter.status.map(JobStatus::as_str))
        .bind(filter.env.as_deref())
        .fetch_one(&self.pool)
        .await?)
    }

    /// Atomically moves the oldest queued job to running and returns it with its latest
    /// checkpoint. Metric points past that checkpoint (written before a crash) are dropped:
    /// the resumed run recomputes them exactly.
    pub async fn claim_job(&self) -> Result<Option<ClaimedJob>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let row = sqlx::query(concat!(
            "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, ",
            now!(),
            "), \
             updated_at = ",
            now!(),
            ", attempts = attempts + 1 \
             WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1) \
             RETURNING id, config"
        ))
        .fetch_optional(&mut *tx)
        .await?;
        let Some(row) = row else {
            tx.commit().await?;
            return Ok(None);
        };
        let id: i64 = row.get(0);
        let config = parse_json::<TrainConfig>(&row.get::<String, _>(1), "config")?;
        let checkpoint = sqlx::query(
            "SELECT step, data FROM checkpoints WHERE job_id = ? ORDER BY n DESC LIMIT 1",
        )
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
        let resume_step: i64 = checkpoint.as_ref().map_or(0, |r| r.get(0));
        sqlx::query("DELETE FROM metrics WHERE job_id = ? AND step > ?")
            .bind(id)
            .bind(resume_step)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(Some(ClaimedJob {
            id,
            config,
            checkpoint: checkpoint.map(|r| r.get(1)),
        }))
    }

    /// Jobs left `running` by a process that died go back to the queue (single-process store:
    /// no other worker can hold them), and so do the calibrations they were running; one that
    /// has now been interrupted `max_attempts` times ends `failed` instead, with its checkpoints
    /// and metrics kept.
    pub async fn requeue_interrupted(&self, max_attempts: u32) -> Result<Recovery, StoreError> {
        let mut tx = self.write_transaction().await?;
        let failed = sqlx::query(concat!(
            "UPDATE jobs SET status = 'failed', crashes = crashes + 1, error = 'interrupted ' || \
             (crashes + 1) || ' times before it could finish (the server''s --max-attempts is ' \
             || ?1 || '): it is not requeued again; its metrics and checkpoints are kept', \
             finished_at = ",
            now!(),
            ", updated_at = ",
            now!(),
            " WHERE status = 'running' AND crashes + 1 >= ?1"
        ))
        .bind(max_attempts)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        let requeued = sqlx::query(concat!(
            "UPDATE jobs SET status = 'queued', crashes = crashes + 1, updated_at = ",
            now!(),
            " WHERE status = 'running'"
        ))
        .execute(&mut *tx)
        .await?
        .rows_affected();
        // A failed job's own certification will never be run by its worker.
        sqlx::query(concat!(
            "UPDATE calibrations SET status = 'failed', error = 'its job failed', finished_at = ",
            now!(),
            ", updated_at = ",
            now!(),
            " WHERE at_job_end = 1 AND status IN ('queued', 'running') \
             AND job_id IN (SELECT id FROM jobs WHERE status = 'failed')"
        ))
        .execute(&mut *tx)
        .await?;
        sqlx::query(concat!(
            "UPDATE calibrations SET status = 'failed', crashes = crashes + 1, error = \
             'interrupted ' || (crashes + 1) || ' times before it could finish', finished_at = ",
            now!(),
            ", updated_at = ",
            now!(),
            " WHERE status = 'running' AND crashes + 1 >= ?"
        ))
        .bind(max_attempts)
        .execute(&mut *tx)
        .await?;
        sqlx::query(concat!(
            "UPDATE calibrations SET status = 'queued', crashes = crashes + 1, updated_at = ",
            now!(),
            " WHERE status = 'running'"
        ))
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Recovery { requeued, failed })
    }

    /// Commits a batch of metric points and, optionally, a checkpoint in one transaction.
    /// Returns the stored checkpoint's metadata.
    pub async fn record_progress(
        &self,
        job_id: i64,
        points: &[MetricPoint],
        train_seconds: f64,
        checkpoint: Option<(u64, Option<f64>, &[u8])>,
    ) -> Result<Option<CheckpointInfo>, StoreError> {
        let mut tx = self.write_transaction().await?;
        for point in points {
            let json = to_json(point)?;
            sqlx::query("INSERT OR REPLACE INTO metrics (job_id, step, point) VALUES (?, ?, ?)")
                .bind(job_id)
                .bind(point.step as i64)
                .bind(json)
                .execute(&mut *tx)
                .await?;
        }
        if let Some(last) = points.last() {
            let json = to_json(last)?;
            sqlx::query(concat!("UPDATE jobs SET steps_done = ?, train_seconds = ?, latest_metrics = ?, updated_at = ", now!(), " WHERE id = ?"))
            .bind(last.step as i64)
            .bind(train_seconds)
            .bind(json)
            .bind(job_id)
            .execute(&mut *tx)
            .await?;
        }
        let info = match checkpoint {
            Some((step, eval_reward, data)) => {
                let row = sqlx::query(concat!("INSERT INTO checkpoints (job_id, n, step, eval_reward, created_at, data) \
                     VALUES (?1, (SELECT COALESCE(MAX(n), 0) + 1 FROM checkpoints WHERE job_id = ?1), ?2, ?3, ", now!(), ", ?4) \
                     RETURNING n, created_at"))
                .bind(job_id)
                .bind(step as i64)
                .bind(eval_reward)
                .bind(data)
                .fetch_one(&mut *tx)
                .await?;
                Some(CheckpointInfo {
                    n: row.get(0),
                    step,
                    eval_reward,
                    created_at: row.get(1),
                    size_bytes: data.len() as i64,
                })
            }
            None => None,
        };
        tx.commit().await?;
        Ok(info)
    }

    /// Ends a job: `succeeded` with its result, `failed` with the error, or `cancelled`.
    pub async fn finish_job(
        &self,
        id: i64,
        status: JobStatus,
        result: Option<&TrainResult>,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let result = result.map(to_json).transpose()?;
        let mut tx = self.write_transaction().await?;
        sqlx::query(concat!(
            "UPDATE jobs SET status = ?, result = ?, error = ?, finished_at = ",
            now!(),
            ", updated_at = ",
            now!(),
            " WHERE id = ?"
        ))
        .bind(status.as_str())
        .bind(result)
        .bind(error)
        .bind(id)
        .execute(&mut *tx)
        .await?;
        if status != JobStatus::Succeeded {
            close_job_end_calibration(&mut tx, id, status).await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// A running job goes back to the queue (graceful shutdown, after its checkpoint).
    pub async fn requeue(&self, id: i64) -> Result<(), StoreError> {
        sqlx::query(concat!(
            "UPDATE jobs SET status = 'queued', updated_at = ",
            now!(),
            " WHERE id = ? AND status = 'running'"
        ))
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Cancels a queued job at once, or flags a running one for its worker.
    pub async fn request_cancel(&self, id: i64) -> Result<Option<CancelOutcome>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let status: Option<String> = sqlx::query_scalar("SELECT status FROM jobs WHERE id = ?")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(status) = status else {
            return Ok(None);
        };
        let status = JobStatus::from_str(&status).map_err(StoreError::Corrupt)?;
        let outcome = match status {
            JobStatus::Queued => {
                sqlx::query(concat!(
                    "UPDATE jobs SET status = 'cancelled', cancel_requested = 1, finished_at = ",
                    now!(),
                    ", updated_at = ",
                    now!(),
                    " WHERE id = ?"
                ))
                .bind(id)
                .execute(&mut *tx)
                .await?;
                close_job_end_calibration(&mut tx, id, JobStatus::Cancelled).await?;
                CancelOutcome::CancelledWhileQueued
            }
            JobStatus::Running => {
                sqlx::query(concat!(
                    "UPDATE jobs SET cancel_requested = 1, updated_at = ",
                    now!(),
                    " WHERE id = ?"
                ))
                .bind(id)
                .execute(&mut *tx)
                .await?;
                CancelOutcome::Requested
            }
            ended => CancelOutcome::AlreadyEnded(ended),
        };
        tx.commit().await?;
        Ok(Some(outcome))
    }

    /// Metric points with `step > since`, in step order.
    pub async fn metrics_since(
        &self,
        job_id: i64,
        since: u64,
    ) -> Result<Vec<MetricPoint>, StoreError> {
        let rows: Vec<String> = sqlx::query_scalar(
            "SELECT point FROM metrics WHERE job_id = ? AND step > ? ORDER BY step",
        )
        .bind(job_id)
        .bind(since as i64)
        .fetch_all(&self.pool)
        .await?;
        rows.iter().map(|r| parse_json(r, "metric point")).collect()
    }

    pub async fn checkpoints(&self, job_id: i64) -> Result<Vec<CheckpointInfo>, StoreError> {
        let rows = sqlx::query(
            "SELECT n, step, eval_reward, created_at, length(data) FROM checkpoints WHERE job_id = ? ORDER BY n",
        )
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .iter()
            .map(|r| CheckpointInfo {
                n: r.get(0),
                step: r.get::<i64, _>(1) as u64,
                eval_reward: r.get(2),
                created_at: r.get(3),
                size_bytes: r.get(4),
            })
            .collect())
    }

    /// The bytes of checkpoint `n` of a job.
    pub async fn checkpoint_data(
        &self,
        job_id: i64,
        n: i64,
    ) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(
            sqlx::query_scalar("SELECT data FROM checkpoints WHERE job_id = ? AND n = ?")
                .bind(job_id)
                .bind(n)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// Whether a job has checkpoint `n`.
    pub async fn has_checkpoint(&self, job_id: i64, n: i64) -> Result<bool, StoreError> {
        Ok(sqlx::query_scalar(
            "SELECT EXISTS (SELECT 1 FROM checkpoints WHERE job_id = ? AND n = ?)",
        )
        .bind(job_id)
        .bind(n)
        .fetch_one(&self.pool)
        .await?)
    }

    /// The number of the latest checkpoint of a job.
    pub async fn latest_checkpoint_n(&self, job_id: i64) -> Result<Option<i64>, StoreError> {
        Ok(
            sqlx::query_scalar("SELECT MAX(n) FROM checkpoints WHERE job_id = ?")
                .bind(job_id)
                .fetch_one(&self.pool)
                .await?,
        )
    }

    pub async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }
}

/// A job that ends without succeeding ends its own certification too (a shutdown may have sent
/// both back to the queue, or a panic left it running): nothing else would ever run it.
async fn close_job_end_calibration(
    tx: &mut sqlx::Transaction<'static, sqlx::Sqlite>,
    job_id: i64,
    status: JobStatus,
) -> Result<(), StoreError> {
    let status = match status {
        JobStatus::Cancelled => "cancelled",
        _ => "failed",
    };
    sqlx::query(concat!(
        "UPDATE calibrations SET status = ?1, error = CASE WHEN ?1 = 'failed' THEN 'its job \
         failed' END, finished_at = ",
        now!(),
        ", updated_at = ",
        now!(),
        " WHERE job_id = ?2 AND at_job_end = 1 AND status IN ('queued', 'running')"
    ))
    .bind(status)
    .bind(job_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

fn readable<T>(parsed: Result<T, StoreError>, job_id: i64) -> Option<T> {
    parsed
        .map_err(|e| tracing::warn!("job {job_id}: {e}; shown without it"))
        .ok()
}

fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<String, StoreError> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt(e.to_string()))
}

fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> Result<T, StoreError> {
    serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("{what}: {e}")))
}

fn job_from_row(r: &sqlx::sqlite::SqliteRow) -> Result<JobRecord, StoreError> {
    let optional_json = |column: &str| -> Option<String> { r.get(column) };
    Ok(JobRecord {
        id: r.get("id"),
        status: JobStatus::from_str(&r.get::<String, _>("status")).map_err(StoreError::Corrupt)?,
        config: parse_json(&r.get::<String, _>("config"), "config")?,
        steps_done: r.get::<i64, _>("steps_done") as u64,
        train_seconds: r.get("train_seconds"),
        cancel_requested: r.get::<i64, _>("cancel_requested") != 0,
        // A summary that no longer reads (a NaN written as null by an older version) is left
        // out of this job's view rather than failing every list that holds the job.
        latest_metrics: optional_json("latest_metrics")
            .and_then(|t| readable(parse_json(&t, "latest metrics"), r.get("id"))),
        result: optional_json("result")
            .and_then(|t| readable(parse_json(&t, "result"), r.get("id"))),
        error: r.get("error"),
        attempts: r.get("attempts"),
        created_at: r.get("created_at"),
        started_at: r.get("started_at"),
        finished_at: r.get("finished_at"),
        updated_at: r.get("updated_at"),
    })
}
