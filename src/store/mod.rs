//! Persistence over sqlx: jobs, metric points, checkpoints, idempotency keys and calibrations,
//! on SQLite (the embedded default) or PostgreSQL (many machines). All SQL of the project lives
//! in this module.
//!
//! One SQL text serves both engines, through sqlx's Any driver: `$N` placeholders (which SQLite
//! reads too), `ON CONFLICT`, `RETURNING`, the same column types on both (flags are 0/1
//! integers, timestamps RFC 3339 text), and SQLite's `strftime` for the clock, which the
//! PostgreSQL migrations define for the two forms used here. What differs is chosen by
//! [`Dialect`]: how a write transaction begins, the claims' `FOR UPDATE SKIP LOCKED`, the
//! connection's settings and the migrations. Claiming a job is one atomic statement
//! (`UPDATE ... WHERE id = (SELECT ...) RETURNING`).

pub mod notify;

use serde::{Deserialize, Serialize};
use sqlx::any::AnyPoolOptions;
use sqlx::{Any, AnyPool, Executor, Row};

use crate::agent::{MetricPoint, TrainConfig, TrainResult};

/// RFC 3339 UTC timestamp with milliseconds, computed by the database. (Macros, not consts:
/// sqlx takes static SQL, which `concat!` builds from literals.)
macro_rules! now {
    () => {
        "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')"
    };
}

/// The end of a lease taken or renewed now: `now!()` plus the modifier bound as `$N`
/// (`+15.000 seconds`, [`Store::lease_modifier`]), in the same format, so that the text compares
/// as time.
macro_rules! lease_end {
    ($n:literal) => {
        concat!("strftime('%Y-%m-%dT%H:%M:%fZ', 'now', $", $n, ")")
    };
}

/// A running row's lease has ended at the instant bound as `$1` (or it has none: it ran
/// before leases).
macro_rules! lease_ended {
    () => {
        "(lease_expires_at IS NULL OR lease_expires_at <= $1)"
    };
}

macro_rules! job_columns {
    () => {
        "id, status, config, steps_done, train_seconds, cancel_requested, latest_metrics, result, \
         error, attempts, worker_id, created_at, started_at, finished_at, updated_at"
    };
}

// After the macros, which it uses (macro_rules! scope is textual).
pub mod calibrations;
pub mod remote_envs;

#[cfg(test)]
#[path = "../../tests/common/database.rs"]
pub(crate) mod test_database;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database error: {0}")]
    Database(#[from] sqlx::Error),
    #[error("{0}")]
    Unsupported(String),
    #[error("migration failed: {0}")]
    Migration(#[from] sqlx::migrate::MigrateError),
    #[error("stored data is corrupt: {0}")]
    Corrupt(String),
    #[error("the queue is full ({queued} {what} queued)")]
    QueueFull { queued: i64, what: &'static str },
    #[error("idempotency key already used with another request body")]
    IdempotencyConflict,
    /// The worker's lease on a job or calibration ended (it expired and the row was requeued,
    /// and maybe claimed again): the write was refused, and the worker must stop.
    #[error("the lease on this work was lost: it expired and the work went back to the queue")]
    LeaseLost,
    #[error("the env {0} is not registered (any more): register it with POST /envs")]
    EnvGone(String),
    #[error("job {0} has no checkpoint {1}")]
    NoCheckpoint(JobId, i64),
}

impl StoreError {
    /// A failure that a later try can overcome: the database was locked by another writer
    /// past the busy timeout, a transaction lost a serialisation or deadlock race, or no
    /// pooled connection was free in time.
    pub fn is_transient(&self) -> bool {
        match self {
            StoreError::Database(sqlx::Error::PoolTimedOut) => true,
            StoreError::Database(sqlx::Error::Database(e)) => match engine_code(e.as_ref()) {
                // SQLITE_BUSY and SQLITE_LOCKED, with their extended codes.
                Some(EngineCode::Sqlite(code)) => matches!(code, 5 | 6),
                // serialization_failure, deadlock_detected, lock_not_available.
                Some(EngineCode::Postgres(state)) => matches!(state, "40001" | "40P01" | "55P03"),
                None => false,
            },
            _ => false,
        }
    }

    /// The disk is full, or the database reached `--max-database-bytes` (SQLITE_FULL;
    /// PostgreSQL's disk_full).
    pub fn is_full(&self) -> bool {
        match self {
            StoreError::Database(sqlx::Error::Database(e)) => matches!(
                engine_code(e.as_ref()),
                Some(EngineCode::Sqlite(13) | EngineCode::Postgres("53100"))
            ),
            _ => false,
        }
    }

    /// What a job's or calibration's `error` says of this failure: a clean sentence, the
    /// details going to the server's log.
    pub fn public_message(&self) -> String {
        if self.is_full() {
            "the database is full (its disk, or the server's --max-database-bytes); delete \
             finished jobs or give it room"
                .into()
        } else if self.is_transient() {
            "the database stayed busy through every retry".into()
        } else {
            "a database error (details in the server's log)".into()
        }
    }
}

/// A SQLite URL that creates its file when missing (as `mode=rwc` asks), unless it says
/// otherwise or is an in-memory database.
fn creating(url: &str) -> String {
    if url.contains("mode=") || url.contains(":memory:") {
        url.to_string()
    } else if url.contains('?') {
        format!("{url}&mode=rwc")
    } else {
        format!("{url}?mode=rwc")
    }
}

/// What the engine says of a failure.
enum EngineCode<'a> {
    /// SQLite's primary result code (the low byte of an extended code).
    Sqlite(i64),
    /// PostgreSQL's SQLSTATE.
    Postgres(&'a str),
}

fn engine_code(e: &dyn sqlx::error::DatabaseError) -> Option<EngineCode<'_>> {
    if let Some(pg) = e.try_downcast_ref::<sqlx::postgres::PgDatabaseError>() {
        return Some(EngineCode::Postgres(pg.code()));
    }
    e.try_downcast_ref::<sqlx::sqlite::SqliteError>()?;
    let code = e.code()?.parse::<i64>().ok()?;
    Some(EngineCode::Sqlite(code & 0xff))
}

/// What a store keeps, and how much.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoreOptions {
    /// Checkpoints kept per job besides those a calibration refers to: the newest ones.
    pub keep_checkpoints: u32,
    /// The database file's largest size; a write beyond it fails as a full disk would.
    pub max_bytes: Option<u64>,
    /// How long a claim holds a job or calibration without a renewal: a worker renews it every
    /// [`HEARTBEAT`](crate::worker::HEARTBEAT); past it, the work is another worker's to resume.
    pub lease: std::time::Duration,
}

impl Default for StoreOptions {
    fn default() -> Self {
        StoreOptions {
            keep_checkpoints: 5,
            max_bytes: None,
            // Thirty missed heartbeats: a worker stalled that long (a database busy through
            // its retries) is taken for dead.
            lease: std::time::Duration::from_secs(15),
        }
    }
}

/// What a flush of a job's progress stored, and what it found.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedProgress {
    pub checkpoint: Option<CheckpointInfo>,
    /// The job's owner asked for it to stop (the store's flag wins over any in-process one).
    pub cancel_requested: bool,
}

/// One page of a listing, in its order, and whether more follow it.
#[derive(Debug, Clone, PartialEq)]
pub struct Page<T> {
    pub items: Vec<T>,
    pub more: bool,
}

/// What a delete request did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeleteOutcome {
    Deleted,
    /// Queued or running: cancel it first.
    NotEnded(JobStatus),
    /// A calibration of it is queued or running.
    CalibrationPending,
}

/// The lifecycle of a job: queued -> running -> succeeded | failed | cancelled.
// The variants are the one list: serde names them for the API and for display, sqlx for the
// `status` TEXT columns, both in snake_case.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema, sqlx::Type,
)]
#[serde(rename_all = "snake_case")]
#[sqlx(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

// Stored as its name, TEXT on both engines, read through the Any driver.
impl sqlx::Type<Any> for JobStatus {
    fn type_info() -> sqlx::any::AnyTypeInfo {
        <str as sqlx::Type<Any>>::type_info()
    }

    fn compatible(ty: &sqlx::any::AnyTypeInfo) -> bool {
        <str as sqlx::Type<Any>>::compatible(ty)
    }
}

impl<'r> sqlx::Decode<'r, Any> for JobStatus {
    fn decode(value: sqlx::any::AnyValueRef<'r>) -> Result<Self, sqlx::error::BoxDynError> {
        let name = <&str as sqlx::Decode<Any>>::decode(value)?;
        Ok(serde_json::from_value(serde_json::Value::String(
            name.into(),
        ))?)
    }
}

impl JobStatus {
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

impl std::fmt::Display for JobStatus {
    /// The API's name (`running`, ...).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let quoted = serde_json::to_string(self).map_err(|_| std::fmt::Error)?;
        f.write_str(quoted.trim_matches('"'))
    }
}

/// A job's id, the `jobs` table's key: a type of its own, so that it cannot be passed where a
/// calibration's id, a checkpoint's number or a step is meant. Serialised as the bare integer.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, sqlx::Type,
)]
#[serde(transparent)]
#[sqlx(transparent)]
pub struct JobId(pub i64);

impl std::fmt::Display for JobId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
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
    /// The worker that claimed the job last (`host:pid/n`).
    pub worker: Option<String>,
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

/// What `create_job` did: the job, and whether this call made it (false: an idempotency key
/// returned the job an earlier call made).
#[derive(Debug, Clone, PartialEq)]
pub struct CreatedJob {
    pub job: JobRecord,
    pub created: bool,
}

/// A checkpoint to store with a flush.
#[derive(Debug, Clone, Copy)]
pub struct NewCheckpoint<'a> {
    pub step: u64,
    pub eval_reward: Option<f64>,
    pub data: &'a [u8],
}

/// A worker's hold on the job or calibration it claimed: the row's attempt number at the claim,
/// which every write of the worker names (a fencing token). A row whose lease expired was
/// requeued and, claimed again, has a newer attempt: the old holder's writes then match nothing
/// and fail with [`StoreError::LeaseLost`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lease {
    attempt: i64,
}

/// A job handed to a worker.
pub struct ClaimedJob {
    pub id: JobId,
    pub lease: Lease,
    pub config: TrainConfig,
    /// The latest checkpoint, when the job ran before (a restart after a crash or shutdown).
    pub checkpoint: Option<Vec<u8>>,
}

/// What [`Store::requeue_expired`] did with the jobs whose lease ended (their process died).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Recovery {
    /// Back in the queue, to resume from their latest checkpoint.
    pub requeued: u64,
    /// Interrupted `--max-attempts` times: ended failed.
    pub failed: u64,
    /// Their cancel had been stored: ended cancelled.
    pub cancelled: u64,
}

impl Recovery {
    /// Says in the log what was done, if anything.
    pub fn log(&self, max_attempts: u32) {
        if self.requeued > 0 {
            tracing::info!(
                "{} job(s) whose worker stopped renewing its lease requeued; they resume from \
                 their latest checkpoint",
                self.requeued
            );
        }
        if self.cancelled > 0 {
            tracing::info!(
                "{} interrupted job(s) had a stored cancel: ended cancelled",
                self.cancelled
            );
        }
        if self.failed > 0 {
            tracing::warn!(
                "{} job(s) interrupted {max_attempts} times ended failed (--max-attempts)",
                self.failed
            );
        }
    }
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
    pub before_id: Option<JobId>,
    pub limit: i64,
}

#[derive(Clone)]
pub struct Store {
    pool: AnyPool,
    dialect: Dialect,
    /// For the LISTEN connection ([`Store::listen`]), which is PostgreSQL's own.
    url: std::sync::Arc<str>,
    options: StoreOptions,
}

/// The PostgreSQL channel on which the store announces what it committed of a job to every
/// process: `q<id>` (queued, or back in the queue), `c<id>` (its points, checkpoints or status
/// changed) or `x<id>` (a cancel of it).
const EVENTS_CHANNEL: &str = "cp_ppo_jobs";

/// A change of a job that some process committed, as [`Store::listen`] hears of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoreEvent {
    /// Queued, or back in the queue: an idle worker can take it.
    Queued(JobId),
    Changed(JobId),
    CancelRequested(JobId),
}

impl StoreEvent {
    fn payload(self) -> String {
        match self {
            StoreEvent::Queued(id) => format!("q{id}"),
            StoreEvent::Changed(id) => format!("c{id}"),
            StoreEvent::CancelRequested(id) => format!("x{id}"),
        }
    }

    fn parse(payload: &str) -> Option<StoreEvent> {
        let (kind, id) = payload.split_at_checked(1)?;
        let id = JobId(id.parse().ok()?);
        match kind {
            "q" => Some(StoreEvent::Queued(id)),
            "c" => Some(StoreEvent::Changed(id)),
            "x" => Some(StoreEvent::CancelRequested(id)),
            _ => None,
        }
    }
}

/// The engine behind a store, for the little SQL and set-up that differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dialect {
    Sqlite,
    Postgres,
}

impl Dialect {
    /// The engine a database URL names: `sqlite:...` or `postgres://` / `postgresql://`.
    pub fn of_url(url: &str) -> Result<Dialect, StoreError> {
        if url.starts_with("sqlite:") {
            Ok(Dialect::Sqlite)
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Dialect::Postgres)
        } else {
            Err(StoreError::Unsupported(format!(
                "the database URL must start with sqlite: or postgres://, not {:?}",
                url.split(':').next().unwrap_or(url)
            )))
        }
    }
}

/// SQLite's default page size, which the migrations keep.
const PAGE_BYTES: u64 = 4096;

impl Store {
    /// [`Store::connect_with`] the default options.
    pub async fn connect(url: &str) -> Result<Store, StoreError> {
        Store::connect_with(url, StoreOptions::default()).await
    }

    /// Opens the database at `url` and applies its migrations: `sqlite://PATH` (created if
    /// missing, in WAL mode) or `sqlite::memory:`, or `postgres://USER@HOST/DB` (which must
    /// exist).
    pub async fn connect_with(url: &str, store_options: StoreOptions) -> Result<Store, StoreError> {
        sqlx::any::install_default_drivers();
        let dialect = Dialect::of_url(url)?;
        let pool_options = AnyPoolOptions::new().max_connections(8);
        let pool = match dialect {
            Dialect::Sqlite => {
                let max_pages = store_options.max_bytes.map(|b| (b / PAGE_BYTES).max(1));
                pool_options
                    .after_connect(move |connection, _| {
                        Box::pin(async move {
                            // FULL: a committed transaction survives power loss, not only a
                            // process crash.
                            connection
                                .execute(
                                    "PRAGMA journal_mode = WAL; PRAGMA synchronous = FULL; \
                                     PRAGMA foreign_keys = ON; PRAGMA busy_timeout = 10000;",
                                )
                                .await?;
                            if let Some(pages) = max_pages {
                                // The pages of the main file; the WAL is checkpointed back
                                // into them.
                                let pragma = format!("PRAGMA max_page_count = {pages}");
                                connection.execute(sqlx::AssertSqlSafe(pragma)).await?;
                            }
                            Ok(())
                        })
                    })
                    .connect(&creating(url))
                    .await?
            }
            Dialect::Postgres => {
                if store_options.max_bytes.is_some() {
                    return Err(StoreError::Unsupported(
                        "--max-database-bytes is for SQLite; on PostgreSQL, size the server's \
                         disk or quota instead"
                            .into(),
                    ));
                }
                pool_options.connect(url).await?
            }
        };
        match dialect {
            Dialect::Sqlite => sqlx::migrate!("./migrations/sqlite").run(&pool).await?,
            Dialect::Postgres => sqlx::migrate!("./migrations/postgres").run(&pool).await?,
        }
        Ok(Store {
            pool,
            dialect,
            url: url.into(),
            options: store_options,
        })
    }

    /// Announces `event` to every process's [`Store::listen`] when the transaction commits
    /// (PostgreSQL's NOTIFY; nothing on SQLite, whose processes share one machine and poll).
    async fn announce(
        &self,
        executor: impl sqlx::AnyExecutor<'_>,
        event: StoreEvent,
    ) -> Result<(), StoreError> {
        if self.dialect == Dialect::Postgres {
            // NOTIFY takes no parameters; the payload is a letter and an integer.
            let notify = format!("NOTIFY {EVENTS_CHANNEL}, '{}'", event.payload());
            executor.execute(sqlx::AssertSqlSafe(notify)).await?;
        }
        Ok(())
    }

    /// Calls `on_event` for every change of a job that any process commits, for as long as
    /// the future runs (PostgreSQL's LISTEN; a lost connection is made again, and what was
    /// announced meanwhile is missed: listeners also poll). Returns at once on SQLite.
    pub async fn listen(&self, on_event: impl Fn(StoreEvent)) {
        if self.dialect != Dialect::Postgres {
            return;
        }
        let mut delay = std::time::Duration::from_secs(1);
        let mut listener = loop {
            let connected = async {
                let mut listener = sqlx::postgres::PgListener::connect(&self.url).await?;
                listener.listen(EVENTS_CHANNEL).await?;
                Ok::<_, sqlx::Error>(listener)
            };
            match connected.await {
                Ok(listener) => break listener,
                Err(e) => {
                    tracing::warn!(
                        "cannot listen to the store's events ({e}); heartbeats and polls \
                         only until a try in {delay:?} succeeds"
                    );
                    tokio::time::sleep(delay).await;
                    delay = (delay * 2).min(std::time::Duration::from_secs(30));
                }
            }
        };
        loop {
            match listener.recv().await {
                Ok(notification) => {
                    if let Some(event) = StoreEvent::parse(notification.payload()) {
                        on_event(event);
                    }
                }
                Err(e) => {
                    tracing::warn!("listening to the store's events: {e}; again in 1 s");
                    tokio::time::sleep(std::time::Duration::from_secs(1)).await;
                }
            }
        }
    }

    pub fn dialect(&self) -> Dialect {
        self.dialect
    }

    /// A transaction for writes. SQLite's takes the write lock at once: a deferred one that
    /// reads first fails with SQLITE_BUSY (no waiting) when another connection writes before
    /// it upgrades, while BEGIN IMMEDIATE waits for the lock (busy_timeout). PostgreSQL's
    /// rows are locked by the statements themselves.
    async fn write_transaction(&self) -> Result<sqlx::Transaction<'static, Any>, StoreError> {
        Ok(match self.dialect {
            Dialect::Sqlite => self.pool.begin_with("BEGIN IMMEDIATE").await?,
            Dialect::Postgres => self.pool.begin().await?,
        })
    }

    /// Takes the job's row lock for the transaction on PostgreSQL, where a flush (which takes
    /// it first, renewing its lease) prunes checkpoints that a calibration request or a delete
    /// looks at; SQLite's write transactions are serial already.
    async fn lock_job(
        &self,
        tx: &mut sqlx::Transaction<'static, Any>,
        id: JobId,
    ) -> Result<(), StoreError> {
        if self.dialect == Dialect::Postgres {
            sqlx::query("SELECT id FROM jobs WHERE id = $1 FOR UPDATE")
                .bind(id)
                .execute(&mut **tx)
                .await?;
        }
        Ok(())
    }

    /// How long a claim holds its work without a renewal.
    pub fn lease(&self) -> std::time::Duration {
        self.options.lease
    }

    /// The lease as an SQLite date modifier, bound to [`lease_end!`].
    fn lease_modifier(&self) -> String {
        format!("+{:.3} seconds", self.options.lease.as_secs_f64())
    }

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
        let queued: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
            .fetch_one(&mut *tx)
            .await?;
        if queued >= max_queued {
            return Err(StoreError::QueueFull {
                queued,
                what: "jobs",
            });
        }
        // A remote env's registration is still there, and stays while this job commits (a
        // delete of it waits for the lock, then counts this job).
        if !crate::env::is_builtin(&config.env) && !self.hold_env(&mut tx, &config.env).await? {
            return Err(StoreError::EnvGone(config.env.clone()));
        }
        let config_json = to_json(config)?;
        let id: JobId = sqlx::query_scalar(concat!("INSERT INTO jobs (status, env, algorithm, config, total_steps, created_at, updated_at) \
             VALUES ('queued', $1, $2, $3, $4, ", now!(), ", ", now!(), ") RETURNING id"))
        .bind(&config.env)
        .bind(config.algorithm.name())
        .bind(config_json)
        .bind(config.total_steps as i64)
        .fetch_one(&mut *tx)
        .await?;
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
        self.announce(&mut *tx, StoreEvent::Queued(id)).await?;
        tx.commit().await?;
        let job = self
            .job(id)
            .await?
            .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?;
        Ok(Some(CreatedJob { job, created: true }))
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
        let mut jobs = rows
            .into_iter()
            .map(JobRecord::try_from)
            .collect::<Result<Vec<_>, _>>()?;
        let more = jobs.len() as i64 > filter.limit;
        jobs.truncate(filter.limit as usize);
        Ok(Page { items: jobs, more })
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

    /// Atomically moves the oldest queued job to running, leased to `worker`, and returns it
    /// with its latest checkpoint. Metric points past that checkpoint (written before a crash)
    /// are dropped: the resumed run recomputes them exactly.
    pub async fn claim_job(&self, worker: &str) -> Result<Option<ClaimedJob>, StoreError> {
        let mut tx = self.write_transaction().await?;
        // `lock`: on PostgreSQL, concurrent claims skip the rows others are taking, and the
        // status is checked again on the row the UPDATE locked.
        macro_rules! claim {
            ($lock:literal) => {
                concat!(
                    "UPDATE jobs SET status = 'running', worker_id = $1, lease_expires_at = ",
                    lease_end!(2),
                    ", started_at = COALESCE(started_at, ",
                    now!(),
                    "), updated_at = ",
                    now!(),
                    ", attempts = attempts + 1 WHERE status = 'queued' AND id = (SELECT id \
                     FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1",
                    $lock,
                    ") RETURNING id, config, attempts"
                )
            };
        }
        let claim = match self.dialect {
            Dialect::Sqlite => claim!(""),
            Dialect::Postgres => claim!(" FOR UPDATE SKIP LOCKED"),
        };
        let row: Option<(JobId, String, i64)> = sqlx::query_as(claim)
            .bind(worker)
            .bind(self.lease_modifier())
            .fetch_optional(&mut *tx)
            .await?;
        let Some((id, config, attempt)) = row else {
            tx.commit().await?;
            return Ok(None);
        };
        let config = parse_json::<TrainConfig>(&config, "config")?;
        let checkpoint: Option<(i64, Vec<u8>)> = sqlx::query_as(
            "SELECT step, data FROM checkpoints WHERE job_id = $1 ORDER BY n DESC LIMIT 1",
        )
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
        let resume_step = checkpoint.as_ref().map_or(0, |(step, _)| *step);
        sqlx::query("DELETE FROM metrics WHERE job_id = $1 AND step > $2")
            .bind(id)
            .bind(resume_step)
            .execute(&mut *tx)
            .await?;
        self.announce(&mut *tx, StoreEvent::Changed(id)).await?;
        tx.commit().await?;
        Ok(Some(ClaimedJob {
            id,
            lease: Lease { attempt },
            config,
            checkpoint: checkpoint.map(|(_, data)| data),
        }))
    }

    /// Jobs whose lease ended while running (their process died, or lost the database) go back
    /// to the queue, to resume from their latest checkpoint, and so do the calibrations such a
    /// process was running; one found so `max_attempts` times ends `failed` instead, with its
    /// checkpoints and metrics kept. Any process may call it at any time: a job whose worker
    /// still renews its lease is not touched.
    pub async fn requeue_expired(&self, max_attempts: u32) -> Result<Recovery, StoreError> {
        let mut tx = self.write_transaction().await?;
        // One instant for every statement, so that a lease ending between two of them cannot
        // be requeued without the attempts check.
        let now: String = sqlx::query_scalar(concat!("SELECT ", now!()))
            .fetch_one(&mut *tx)
            .await?;
        // A cancel stored before the crash is honoured, not retrained.
        let cancelled_ids: Vec<JobId> = sqlx::query_scalar(concat!(
            "UPDATE jobs SET status = 'cancelled', lease_expires_at = NULL, \
             finished_at = $1, updated_at = $1 WHERE status = 'running' AND cancel_requested = 1 \
             AND ",
            lease_ended!(),
            " RETURNING id"
        ))
        .bind(&now)
        .fetch_all(&mut *tx)
        .await?;
        for &id in &cancelled_ids {
            close_job_end_calibration(&mut tx, id, JobStatus::Cancelled).await?;
        }
        let failed = sqlx::query(concat!(
            "UPDATE jobs SET status = 'failed', crashes = crashes + 1, error = 'interrupted ' || \
             (crashes + 1) || ' times before it could finish (the server''s --max-attempts is ' \
             || $2 || '): it is not requeued again; its metrics and checkpoints are kept', \
             lease_expires_at = NULL, finished_at = $1, updated_at = $1 \
             WHERE status = 'running' AND crashes + 1 >= $2 AND ",
            lease_ended!()
        ))
        .bind(&now)
        .bind(i64::from(max_attempts))
        .execute(&mut *tx)
        .await?
        .rows_affected();
        let requeued = sqlx::query(concat!(
            "UPDATE jobs SET status = 'queued', crashes = crashes + 1, \
             lease_expires_at = NULL, updated_at = $1 WHERE status = 'running' AND ",
            lease_ended!()
        ))
        .bind(&now)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        // A failed job's own certification will never be run by its worker.
        sqlx::query(
            "UPDATE calibrations SET status = 'failed', error = 'its job failed', \
             lease_expires_at = NULL, finished_at = $1, updated_at = $1 \
             WHERE at_job_end = 1 AND status IN ('queued', 'running') \
             AND job_id IN (SELECT id FROM jobs WHERE status = 'failed')",
        )
        .bind(&now)
        .execute(&mut *tx)
        .await?;
        sqlx::query(concat!(
            "UPDATE calibrations SET status = 'failed', crashes = crashes + 1, error = \
             'interrupted ' || (crashes + 1) || ' times before it could finish', \
             lease_expires_at = NULL, finished_at = $1, updated_at = $1 \
             WHERE status = 'running' AND crashes + 1 >= $2 AND ",
            lease_ended!()
        ))
        .bind(&now)
        .bind(i64::from(max_attempts))
        .execute(&mut *tx)
        .await?;
        // A job's own certification waits for the job's next attempt, which takes this row up.
        sqlx::query(concat!(
            "UPDATE calibrations SET status = 'queued', crashes = crashes + 1, \
             lease_expires_at = NULL, updated_at = $1 WHERE status = 'running' AND ",
            lease_ended!()
        ))
        .bind(&now)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Recovery {
            requeued,
            failed,
            cancelled: cancelled_ids.len() as u64,
        })
    }

    /// Renews the worker's lease on a running job; returns whether a cancel of it is stored.
    pub async fn renew_job_lease(&self, id: JobId, lease: Lease) -> Result<bool, StoreError> {
        hold_job(&self.pool, id, lease, &self.lease_modifier()).await
    }

    /// Commits a batch of metric points and, optionally, a checkpoint in one transaction, and
    /// prunes the job's checkpoints to the retention policy ([`StoreOptions`]). Returns the
    /// stored checkpoint's metadata and whether a cancel is stored.
    pub async fn record_progress(
        &self,
        job_id: JobId,
        lease: Lease,
        points: &[MetricPoint],
        train_seconds: f64,
        checkpoint: Option<NewCheckpoint<'_>>,
    ) -> Result<RecordedProgress, StoreError> {
        let mut tx = self.write_transaction().await?;
        // First, so that a worker that lost the job writes nothing (the transaction rolls back).
        let cancel_requested = hold_job(&mut *tx, job_id, lease, &self.lease_modifier()).await?;
        for point in points {
            let json = to_json(point)?;
            sqlx::query(
                "INSERT INTO metrics (job_id, step, point) VALUES ($1, $2, $3) \
                 ON CONFLICT (job_id, step) DO UPDATE SET point = excluded.point",
            )
            .bind(job_id)
            .bind(point.step as i64)
            .bind(json)
            .execute(&mut *tx)
            .await?;
        }
        if let Some(last) = points.last() {
            let json = to_json(last)?;
            sqlx::query(concat!(
                "UPDATE jobs SET steps_done = $1, train_seconds = $2, latest_metrics = $3, \
                 updated_at = ",
                now!(),
                " WHERE id = $4"
            ))
            .bind(last.step as i64)
            .bind(train_seconds)
            .bind(json)
            .bind(job_id)
            .execute(&mut *tx)
            .await?;
        }
        let info = match checkpoint {
            Some(NewCheckpoint {
                step,
                eval_reward,
                data,
            }) => {
                let row = sqlx::query(concat!("INSERT INTO checkpoints (job_id, n, step, eval_reward, created_at, data) \
                     VALUES ($1, (SELECT COALESCE(MAX(n), 0) + 1 FROM checkpoints WHERE job_id = $1), $2, $3, ", now!(), ", $4) \
                     RETURNING n, created_at"))
                .bind(job_id)
                .bind(step as i64)
                .bind(eval_reward)
                .bind(data)
                .fetch_one(&mut *tx)
                .await?;
                let n: i64 = row.get(0);
                // The newest K, and any a calibration refers to (it serves /predict).
                sqlx::query(
                    "DELETE FROM checkpoints WHERE job_id = $1 AND n <= $2 - $3 \
                     AND n NOT IN (SELECT checkpoint_n FROM calibrations WHERE job_id = $1)",
                )
                .bind(job_id)
                .bind(n)
                .bind(i64::from(self.options.keep_checkpoints.max(1)))
                .execute(&mut *tx)
                .await?;
                Some(CheckpointInfo {
                    n,
                    step,
                    eval_reward,
                    created_at: row.get(1),
                    size_bytes: data.len() as i64,
                })
            }
            None => None,
        };
        self.announce(&mut *tx, StoreEvent::Changed(job_id)).await?;
        tx.commit().await?;
        Ok(RecordedProgress {
            checkpoint: info,
            cancel_requested,
        })
    }

    /// Whether a cancel of the job is stored (a job that no longer exists counts as one).
    pub async fn cancel_requested(&self, id: JobId) -> Result<bool, StoreError> {
        cancel_flag(&self.pool, id).await
    }

    /// Ends a job: `succeeded` with its result, `failed` with the error, or `cancelled`.
    pub async fn finish_job(
        &self,
        id: JobId,
        lease: Lease,
        status: JobStatus,
        result: Option<&TrainResult>,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        let result = result.map(to_json).transpose()?;
        let mut tx = self.write_transaction().await?;
        let ended = sqlx::query(concat!(
            "UPDATE jobs SET status = $1, result = $2, error = $3, \
             lease_expires_at = NULL, finished_at = ",
            now!(),
            ", updated_at = ",
            now!(),
            " WHERE id = $4 AND status = 'running' AND attempts = $5"
        ))
        .bind(status)
        .bind(result)
        .bind(error)
        .bind(id)
        .bind(lease.attempt)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if ended == 0 {
            return Err(StoreError::LeaseLost);
        }
        if status != JobStatus::Succeeded {
            close_job_end_calibration(&mut tx, id, status).await?;
        }
        self.announce(&mut *tx, StoreEvent::Changed(id)).await?;
        tx.commit().await?;
        Ok(())
    }

    /// A running job goes back to the queue (graceful shutdown, after its checkpoint), or ends
    /// `cancelled` when a cancel of it is stored. Returns its status now.
    pub async fn requeue(&self, id: JobId, lease: Lease) -> Result<JobStatus, StoreError> {
        let mut tx = self.write_transaction().await?;
        let status: JobStatus = sqlx::query_scalar(concat!(
            "UPDATE jobs SET status = CASE WHEN cancel_requested = 1 THEN 'cancelled' ELSE \
             'queued' END, finished_at = CASE WHEN cancel_requested = 1 THEN ",
            now!(),
            " END, lease_expires_at = NULL, updated_at = ",
            now!(),
            " WHERE id = $1 AND status = 'running' AND attempts = $2 RETURNING status"
        ))
        .bind(id)
        .bind(lease.attempt)
        .fetch_optional(&mut *tx)
        .await?
        .ok_or(StoreError::LeaseLost)?;
        if status == JobStatus::Cancelled {
            close_job_end_calibration(&mut tx, id, status).await?;
        }
        self.announce(&mut *tx, StoreEvent::Queued(id)).await?;
        tx.commit().await?;
        Ok(status)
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
        // One statement decides, on the row as it is now: a queued job ends cancelled, a
        // running one is flagged for its worker (a claim between the read above and this one,
        // on PostgreSQL, leaves it running and flagged).
        let now_status: Option<JobStatus> = sqlx::query_scalar(concat!(
            "UPDATE jobs SET cancel_requested = 1, \
             status = CASE WHEN status = 'queued' THEN 'cancelled' ELSE status END, \
             finished_at = CASE WHEN status = 'queued' THEN ",
            now!(),
            " ELSE finished_at END, updated_at = ",
            now!(),
            " WHERE id = $1 AND status IN ('queued', 'running') RETURNING status"
        ))
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
        let outcome = match now_status {
            Some(JobStatus::Cancelled) => {
                close_job_end_calibration(&mut tx, id, JobStatus::Cancelled).await?;
                self.announce(&mut *tx, StoreEvent::Changed(id)).await?;
                CancelOutcome::CancelledWhileQueued
            }
            Some(_) => {
                self.announce(&mut *tx, StoreEvent::CancelRequested(id))
                    .await?;
                CancelOutcome::Requested
            }
            // It ended meanwhile.
            None => CancelOutcome::AlreadyEnded(
                job_status(&mut tx, id)
                    .await?
                    .ok_or_else(|| StoreError::Corrupt(format!("job {id} missing")))?,
            ),
        };
        tx.commit().await?;
        Ok(Some(outcome))
    }

    /// At most `limit` metric points with `step > since`, in step order, and whether more
    /// follow.
    pub async fn metrics_page(
        &self,
        job_id: JobId,
        since: u64,
        limit: u32,
    ) -> Result<Page<MetricPoint>, StoreError> {
        let rows: Vec<String> = sqlx::query_scalar(
            "SELECT point FROM metrics WHERE job_id = $1 AND step > $2 ORDER BY step LIMIT $3",
        )
        .bind(job_id)
        .bind(i64::try_from(since).unwrap_or(i64::MAX))
        .bind(i64::from(limit) + 1)
        .fetch_all(&self.pool)
        .await?;
        let more = rows.len() > limit as usize;
        let points = rows
            .iter()
            .take(limit as usize)
            .map(|r| parse_json(r, "metric point"))
            .collect::<Result<_, _>>()?;
        Ok(Page {
            items: points,
            more,
        })
    }

    pub async fn checkpoints(&self, job_id: JobId) -> Result<Vec<CheckpointInfo>, StoreError> {
        let rows: Vec<(i64, i64, Option<f64>, String, i64)> = sqlx::query_as(
            "SELECT n, step, eval_reward, created_at, length(data) FROM checkpoints WHERE job_id = $1 ORDER BY n",
        )
        .bind(job_id)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(
                |(n, step, eval_reward, created_at, size_bytes)| CheckpointInfo {
                    n,
                    step: step as u64,
                    eval_reward,
                    created_at,
                    size_bytes,
                },
            )
            .collect())
    }

    /// The bytes of checkpoint `n` of a job.
    pub async fn checkpoint_data(
        &self,
        job_id: JobId,
        n: i64,
    ) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(
            sqlx::query_scalar("SELECT data FROM checkpoints WHERE job_id = $1 AND n = $2")
                .bind(job_id)
                .bind(n)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// Whether a job has checkpoint `n`.
    pub async fn has_checkpoint(&self, job_id: JobId, n: i64) -> Result<bool, StoreError> {
        let found: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM checkpoints WHERE job_id = $1 AND n = $2")
                .bind(job_id)
                .bind(n)
                .fetch_one(&self.pool)
                .await?;
        Ok(found > 0)
    }

    /// The number of the latest checkpoint of a job.
    pub async fn latest_checkpoint_n(&self, job_id: JobId) -> Result<Option<i64>, StoreError> {
        Ok(
            sqlx::query_scalar("SELECT MAX(n) FROM checkpoints WHERE job_id = $1")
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

/// Renews a worker's lease on a running job, inside a flush's transaction or alone (the
/// heartbeat); returns whether a cancel of the job is stored. A lease that ended is not renewed:
/// [`StoreError::LeaseLost`].
pub(super) async fn hold_job<'e>(
    executor: impl sqlx::AnyExecutor<'e>,
    id: JobId,
    lease: Lease,
    lease_modifier: &str,
) -> Result<bool, StoreError> {
    let flag: Option<i64> = sqlx::query_scalar(concat!(
        "UPDATE jobs SET lease_expires_at = ",
        lease_end!(1),
        " WHERE id = $2 AND status = 'running' AND attempts = $3 RETURNING cancel_requested"
    ))
    .bind(lease_modifier)
    .bind(id)
    .bind(lease.attempt)
    .fetch_optional(executor)
    .await?;
    flag.map(|flag| flag != 0).ok_or(StoreError::LeaseLost)
}

/// Whether a cancel of the job is stored; a job that no longer exists counts as cancelled.
async fn cancel_flag<'e>(
    executor: impl sqlx::AnyExecutor<'e>,
    id: JobId,
) -> Result<bool, StoreError> {
    let flag: Option<i64> = sqlx::query_scalar("SELECT cancel_requested FROM jobs WHERE id = $1")
        .bind(id)
        .fetch_optional(executor)
        .await?;
    Ok(flag.is_none_or(|flag| flag != 0))
}

/// A job that ends without succeeding ends its own certification too (a shutdown may have sent
/// both back to the queue, or a panic left it running): nothing else would ever run it.
async fn close_job_end_calibration(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
    status: JobStatus,
) -> Result<(), StoreError> {
    let status = match status {
        JobStatus::Cancelled => "cancelled",
        _ => "failed",
    };
    sqlx::query(concat!(
        "UPDATE calibrations SET status = $1, error = CASE WHEN $1 = 'failed' THEN 'its job \
         failed' END, finished_at = ",
        now!(),
        ", updated_at = ",
        now!(),
        " WHERE job_id = $2 AND at_job_end = 1 AND status IN ('queued', 'running')"
    ))
    .bind(status)
    .bind(job_id)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

fn readable<T>(parsed: Result<T, StoreError>, job_id: JobId) -> Option<T> {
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
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::Algorithm;
    use std::time::Duration;

    /// A store in a file of its own (an in-memory database would be one per pool connection),
    /// with one job, claimed by worker "a": running.
    async fn store_with_a_running_job(
        options: StoreOptions,
    ) -> (Store, JobId, Lease, tempfile::TempDir) {
        let dir = tempfile::tempdir().unwrap();
        let url = crate::store::test_database::url(dir.path());
        let store = Store::connect_with(&url, options).await.unwrap();
        let config = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let job = store.create_job(&config, None, 10).await.unwrap().job;
        let claimed = store.claim_job("a").await.unwrap().unwrap();
        assert_eq!(claimed.id, job.id);
        (store, job.id, claimed.lease, dir)
    }

    /// Leases that end at once: a claimed job is as if its worker had died.
    fn ending_leases() -> StoreOptions {
        StoreOptions {
            lease: Duration::ZERO,
            ..StoreOptions::default()
        }
    }

    fn checkpoint(step: u64) -> NewCheckpoint<'static> {
        NewCheckpoint {
            step,
            eval_reward: None,
            data: b"checkpoint",
        }
    }

    fn point(step: u64) -> MetricPoint {
        MetricPoint {
            step,
            ..MetricPoint::default()
        }
    }

    #[tokio::test]
    async fn a_status_has_one_name_in_the_api_in_messages_and_in_the_table() {
        let (store, id, _, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let stored: String = sqlx::query_scalar("SELECT status FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_one(&store.pool)
            .await
            .unwrap();
        assert_eq!(stored, "running");
        assert_eq!(JobStatus::Running.to_string(), "running");
        assert_eq!(
            serde_json::to_value(JobStatus::Cancelled).unwrap(),
            "cancelled"
        );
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
        assert_eq!(
            store.requeue(id, lease).await.unwrap(),
            JobStatus::Cancelled
        );
        assert!(
            store.claim_job("a").await.unwrap().is_none(),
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
    }

    #[tokio::test]
    async fn every_flush_and_heartbeat_reports_a_stored_cancel() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let flushed = store
            .record_progress(id, lease, &[], 0.0, None)
            .await
            .unwrap();
        assert!(!flushed.cancel_requested);
        assert!(!store.renew_job_lease(id, lease).await.unwrap());
        store.request_cancel(id).await.unwrap();
        let flushed = store
            .record_progress(id, lease, &[], 0.0, None)
            .await
            .unwrap();
        assert!(flushed.cancel_requested);
        assert!(store.renew_job_lease(id, lease).await.unwrap());
    }

    #[tokio::test]
    async fn only_a_job_whose_lease_ended_is_requeued() {
        // A second server on the same database finds the first one's job running: its lease
        // is being renewed, so it is left alone.
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        store.renew_job_lease(id, lease).await.unwrap();
        assert_eq!(store.requeue_expired(3).await.unwrap(), Recovery::default());
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Running
        );
        let worker: Option<String> = sqlx::query_scalar("SELECT worker_id FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_one(&store.pool)
            .await
            .unwrap();
        assert_eq!(worker.as_deref(), Some("a"));

        // Its worker died: the lease ends, and the job goes back to the queue.
        let (store, id, _, _dir) = store_with_a_running_job(ending_leases()).await;
        assert_eq!(store.requeue_expired(3).await.unwrap().requeued, 1);
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Queued
        );
    }

    #[tokio::test]
    async fn a_worker_that_lost_its_lease_writes_nothing_more() {
        let (store, id, old, _dir) = store_with_a_running_job(ending_leases()).await;
        store
            .record_progress(id, old, &[point(1)], 1.0, Some(checkpoint(1)))
            .await
            .unwrap();
        // Worker "a" stalls past its lease; the job is requeued and worker "b" takes it.
        assert_eq!(store.requeue_expired(3).await.unwrap().requeued, 1);
        let new = store.claim_job("b").await.unwrap().unwrap().lease;
        assert_ne!(new, old);
        // Every write of "a" is refused and leaves the job as "b" has it.
        let refused = store
            .record_progress(id, old, &[point(2)], 2.0, Some(checkpoint(2)))
            .await;
        assert!(matches!(refused, Err(StoreError::LeaseLost)), "{refused:?}");
        assert!(matches!(
            store.renew_job_lease(id, old).await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store
                .finish_job(id, old, JobStatus::Failed, None, Some("x"))
                .await,
            Err(StoreError::LeaseLost)
        ));
        assert!(matches!(
            store.requeue(id, old).await,
            Err(StoreError::LeaseLost)
        ));
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!((job.status, job.steps_done), (JobStatus::Running, 1));
        assert_eq!(store.metrics_page(id, 0, 10).await.unwrap().items.len(), 1);
        assert_eq!(store.checkpoints(id).await.unwrap().len(), 1);
        // "b" goes on.
        store
            .record_progress(id, new, &[point(2)], 2.0, None)
            .await
            .unwrap();
        store
            .finish_job(id, new, JobStatus::Succeeded, None, None)
            .await
            .unwrap();
        assert_eq!(
            store.job(id).await.unwrap().unwrap().status,
            JobStatus::Succeeded
        );
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn every_listener_hears_of_progress_and_of_a_cancel_on_postgres() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let (heard, mut events) = tokio::sync::mpsc::unbounded_channel();
        let listener = store.clone();
        let listening = tokio::spawn(async move {
            listener
                .listen(move |event| {
                    let _ = heard.send(event);
                })
                .await
        });
        if store.dialect() == Dialect::Sqlite {
            // Nothing to hear on SQLite: its processes poll.
            listening.await.unwrap();
            return;
        }
        // Flushes until the listener, connecting meanwhile, hears one.
        let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
        loop {
            store
                .record_progress(id, lease, &[], 0.0, None)
                .await
                .unwrap();
            let next = tokio::time::timeout(Duration::from_millis(100), events.recv()).await;
            if let Ok(Some(event)) = next {
                assert_eq!(event, StoreEvent::Changed(id));
                break;
            }
            assert!(tokio::time::Instant::now() < deadline, "no event heard");
        }
        store.request_cancel(id).await.unwrap();
        let cancel = loop {
            let event = tokio::time::timeout(Duration::from_secs(5), events.recv())
                .await
                .expect("the cancel is heard")
                .unwrap();
            if event != StoreEvent::Changed(id) {
                break event;
            }
        };
        assert_eq!(cancel, StoreEvent::CancelRequested(id));
        listening.abort();
    }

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
    }

    #[test]
    fn an_event_reads_back_from_its_payload() {
        for event in [
            StoreEvent::Queued(JobId(1)),
            StoreEvent::Changed(JobId(7)),
            StoreEvent::CancelRequested(JobId(123_456)),
        ] {
            assert_eq!(StoreEvent::parse(&event.payload()), Some(event));
        }
        assert_eq!(StoreEvent::parse("z1"), None);
        assert_eq!(StoreEvent::parse("c"), None);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_claims_take_every_job_once() {
        let (store, _, _, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        for _ in 0..24 {
            store.create_job(&config, None, 100).await.unwrap();
        }
        let claimers = (0..6).map(|w| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut taken = Vec::new();
                while let Some(job) = store.claim_job(&format!("w{w}")).await.unwrap() {
                    taken.push(job.id);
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
            (24, 24),
            "each queued job claimed exactly once"
        );
    }

    #[tokio::test]
    async fn a_job_found_with_an_ended_lease_max_attempts_times_ends_failed() {
        let (store, id, _, _dir) = store_with_a_running_job(ending_leases()).await;
        assert_eq!(store.requeue_expired(2).await.unwrap().requeued, 1);
        store.claim_job("b").await.unwrap().unwrap();
        assert_eq!(store.requeue_expired(2).await.unwrap().failed, 1);
        let job = store.job(id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Failed);
        assert!(job.error.unwrap().contains("interrupted 2 times"));
    }

    #[tokio::test]
    async fn retention_keeps_the_newest_and_those_a_calibration_refers_to() {
        let options = StoreOptions {
            keep_checkpoints: 2,
            ..StoreOptions::default()
        };
        let (store, id, lease, _dir) = store_with_a_running_job(options).await;
        for step in 1..=3 {
            store
                .record_progress(id, lease, &[], 0.0, Some(checkpoint(step)))
                .await
                .unwrap();
        }
        let numbers = |list: Vec<CheckpointInfo>| list.iter().map(|c| c.n).collect::<Vec<_>>();
        assert_eq!(numbers(store.checkpoints(id).await.unwrap()), [2, 3]);
        // A calibration of checkpoint 2 keeps it past its turn.
        let options = crate::agent::certify::CertifyOptions {
            episodes: 10,
            test_episodes: 0,
            seed: 0,
        };
        store
            .request_calibration(id, 2, &options, 10)
            .await
            .unwrap();
        for step in 4..=6 {
            store
                .record_progress(id, lease, &[], 0.0, Some(checkpoint(step)))
                .await
                .unwrap();
        }
        assert_eq!(numbers(store.checkpoints(id).await.unwrap()), [2, 5, 6]);
    }

    #[tokio::test]
    async fn only_an_ended_job_without_pending_calibrations_is_deleted_with_all_it_has() {
        let (store, id, lease, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        store
            .record_progress(id, lease, &[], 0.0, Some(checkpoint(1)))
            .await
            .unwrap();
        assert_eq!(
            store.delete_job(id).await.unwrap(),
            Some(DeleteOutcome::NotEnded(JobStatus::Running))
        );
        store
            .finish_job(id, lease, JobStatus::Failed, None, Some("x"))
            .await
            .unwrap();
        assert_eq!(
            store.delete_job(id).await.unwrap(),
            Some(DeleteOutcome::Deleted)
        );
        assert!(store.job(id).await.unwrap().is_none());
        assert!(store.checkpoints(id).await.unwrap().is_empty());
        assert_eq!(store.delete_job(id).await.unwrap(), None);
    }
}
