//! Persistence over sqlx: jobs, metric points, checkpoints, idempotency keys, calibrations,
//! remote envs and the queue of work, on SQLite (the embedded default) or PostgreSQL (many
//! machines). All SQL of the project lives in this module: the connection and what differs
//! between the engines here, the queue in [`queue`], each resource's rows in a file of its own.
//!
//! One SQL text serves both engines, through sqlx's Any driver: `$N` placeholders (which SQLite
//! reads too), `ON CONFLICT`, `RETURNING`, the same column types on both (flags are 0/1
//! integers, timestamps RFC 3339 text), and SQLite's `strftime` for the clock, which the
//! PostgreSQL migrations define for the two forms used here. What differs is chosen by
//! [`Dialect`]: how a write transaction begins, the claim's `FOR UPDATE SKIP LOCKED`, the
//! connection's settings and the migrations.

use serde::{Deserialize, Serialize};
use sqlx::any::AnyPoolOptions;
use sqlx::{Any, AnyPool, Executor};

use jobs::JobId;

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

/// The claim's rule for a sweep's trainings, on the candidate row of `tasks`: none of a
/// cancelled sweep starts, nor one held at a rung of its successive halving until the rung
/// is decided (`sweeps::advance_sweep`), nor one of a sweep with `max_concurrency` jobs under
/// way (the claim counts again after it took one: `sweeps::over_limit`). A job is under way
/// from its training's claim to the end of its own certification, queued or running, so a
/// job that certifies keeps its place; a held job waits queued and takes no place; a
/// certification is never held back.
macro_rules! sweep_allows {
    () => {
        concat!(
            "NOT EXISTS (SELECT 1 FROM jobs j JOIN sweeps s ON s.id = j.sweep_id \
             WHERE j.id = tasks.job_id AND tasks.kind = 'train' AND (s.cancel_requested = 1 OR \
             j.held_at_rung IS NOT NULL OR (s.max_concurrency IS NOT NULL AND (",
            sweep_jobs_under_way!("s.id"),
            ") >= s.max_concurrency)))"
        )
    };
}

/// How many jobs of the sweep `$sweep` (SQL) are under way: see [`sweep_allows`].
macro_rules! sweep_jobs_under_way {
    ($sweep:literal) => {
        concat!(
            "SELECT COUNT(*) FROM tasks r JOIN jobs rj ON rj.id = r.job_id WHERE rj.sweep_id = ",
            $sweep,
            " AND r.job_stage = 1 AND (r.status = 'running' OR r.kind = 'certify')"
        )
    };
}

/// A newtype over a table's integer key, so that one kind of id cannot be passed where another
/// (or a checkpoint's number, or a step) is meant. Serialised and stored as the bare integer.
macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash,
            serde::Serialize, serde::Deserialize, sqlx::Type,
        )]
        #[serde(transparent)]
        #[sqlx(transparent)]
        pub struct $name(pub i64);

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

// After the macros, which they use (macro_rules! scope is textual).
pub mod calibrations;
pub mod jobs;
pub mod metrics;
pub mod models;
pub mod monitoring;
pub mod queue;
pub mod remote_envs;
pub mod sweeps;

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
    /// The worker's lease on its task ended (it expired and the task was requeued, and maybe
    /// claimed again): the write was refused, and the worker must stop.
    #[error("the lease on this work was lost: it expired and the work went back to the queue")]
    LeaseLost,
    #[error("the env {0} is not registered (any more): register it with POST /envs")]
    EnvGone(String),
    #[error("job {0} has no checkpoint {1}")]
    NoCheckpoint(JobId, i64),
}

impl StoreError {
    /// A failure that a later try can overcome: the database was locked by another writer
    /// past the busy timeout, a transaction lost a serialisation or deadlock race, no pooled
    /// connection was free in time, or the connection broke (the pool opens a new one). A
    /// retried write is safe: the fencing check comes first in each, and a lease lost
    /// meanwhile refuses it.
    pub fn is_transient(&self) -> bool {
        match self {
            StoreError::Database(sqlx::Error::PoolTimedOut | sqlx::Error::Io(_)) => true,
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
    /// How long a claim holds a task without a renewal: a worker renews it every heartbeat
    /// (`worker::HEARTBEAT`); past it, the task is another worker's to resume.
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

/// One page of a listing, in its order, and whether more follow it.
#[derive(Debug, Clone, PartialEq)]
pub struct Page<T> {
    pub items: Vec<T>,
    pub more: bool,
}

impl<T> Page<T> {
    /// A page of `limit` from rows read with `LIMIT limit + 1`: the extra row only says that
    /// more follow.
    fn of_overfetched(mut rows: Vec<T>, limit: i64) -> Page<T> {
        let more = rows.len() as i64 > limit;
        rows.truncate(limit as usize);
        Page { items: rows, more }
    }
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
        Ok(crate::names::by_name(name)?)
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
        f.write_str(&crate::names::name_of(self))
    }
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
                            // process crash. journal_size_limit: the WAL file, which SQLite
                            // otherwise keeps at the largest size it ever reached (a checkpoint
                            // held back by readers lets it grow), is cut back to 4 MiB each
                            // time a checkpoint empties it.
                            connection
                                .execute(
                                    "PRAGMA journal_mode = WAL; PRAGMA synchronous = FULL; \
                                     PRAGMA foreign_keys = ON; PRAGMA busy_timeout = 10000; \
                                     PRAGMA journal_size_limit = 4194304;",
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

    /// Takes the job's row lock for the transaction on PostgreSQL, where a flush prunes
    /// checkpoints that a calibration request or a delete looks at; SQLite's write
    /// transactions are serial already.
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

    pub async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }
}

fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<String, StoreError> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt(e.to_string()))
}

fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> Result<T, StoreError> {
    serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("{what}: {e}")))
}

/// What the store's tests share: a store in a file of its own (an in-memory database would be
/// one per pool connection) or a PostgreSQL database (`test_database`), with one running job.
#[cfg(test)]
pub(crate) mod testing {
    use super::jobs::JobId;
    use super::metrics::NewCheckpoint;
    use super::queue::Lease;
    use super::{Store, StoreOptions};
    use crate::agent::certify::CertifyOptions;
    use crate::agent::config::{Algorithm, TrainConfig};
    use crate::agent::trainer::TrainResult;

    /// One CP-PPO CartPole job, claimed by worker "a": running.
    pub(crate) async fn store_with_a_running_job(
        options: StoreOptions,
    ) -> (Store, JobId, Lease, tempfile::TempDir) {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::connect_with(&test_database::url(dir.path()), options)
            .await
            .unwrap();
        let config = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let job = store.create_job(&config, None, 10).await.unwrap().job;
        let claimed = store.claim("a").await.unwrap().unwrap();
        assert_eq!(claimed.job_id, job.id);
        (store, job.id, claimed.lease, dir)
    }

    /// One job trained to its end with checkpoint 1 (at step 64) and nothing certified.
    pub(crate) async fn store_with_a_finished_job(
        options: StoreOptions,
    ) -> (Store, JobId, tempfile::TempDir) {
        let (store, id, lease, dir) = store_with_a_running_job(options).await;
        store
            .record_progress(lease, &[], 0.0, Some(checkpoint(64)))
            .await
            .unwrap();
        store
            .end_training(lease, &TrainResult::default(), None)
            .await
            .unwrap();
        (store, id, dir)
    }

    /// Leases that end at once: a claimed task is as if its worker had died.
    pub(crate) fn ending_leases() -> StoreOptions {
        StoreOptions {
            lease: std::time::Duration::ZERO,
            ..StoreOptions::default()
        }
    }

    /// A small certification: 10 calibration and 5 test episodes.
    pub(crate) const CERTIFY: CertifyOptions = CertifyOptions {
        episodes: 10,
        test_episodes: 5,
        seed: 0,
        policy: crate::agent::certify::CertifiedPolicy::Sampled,
        groups: None,
        score: crate::agent::score::ScoreChoice::Sigma,
    };

    pub(crate) fn checkpoint(step: u64) -> NewCheckpoint<'static> {
        NewCheckpoint {
            step,
            eval_reward: None,
            data: b"checkpoint",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::store_with_a_running_job;
    use super::*;
    use std::time::Duration;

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
            store.record_progress(lease, &[], 0.0, None).await.unwrap();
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
}
