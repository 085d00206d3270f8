//! Sweeps: rows that group ordinary jobs (a configuration index and a seed each) under a
//! spec, a concurrency limit that the queue's claim honours, and a cancel. What a sweep has
//! done is read from its jobs; it stores no status of its own that could disagree with theirs,
//! only its successive halving's decisions (`sweep_rungs`), each taken once from its runs'
//! evaluations, which its cut configurations' cancelled jobs then follow.

use sqlx::Any;

use super::jobs::{CancelOutcome, JobId};
use super::models::JobsHeld;
use super::{Dialect, JobStatus, Page, Store, StoreError, StoreEvent, parse_json};
use crate::agent::config::TrainConfig;
use crate::agent::trainer::MetricPoint;
use crate::experiments::sweep::{SweepSpec, kept_at_rung};

macro_rules! sweep_columns {
    () => {
        "id, name, spec, configs, max_concurrency, cancel_requested, created_at"
    };
}

typed_id! {
    /// A sweep's id, the `sweeps` table's key.
    SweepId
}

/// A sweep as stored, with how many of its jobs are in each status.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRecord {
    pub id: SweepId,
    pub name: String,
    /// The spec as posted (JSON).
    pub spec: String,
    pub configs: i64,
    pub max_concurrency: Option<i64>,
    pub cancel_requested: bool,
    pub created_at: String,
    pub jobs: StatusCounts,
}

/// Jobs of a sweep by status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StatusCounts {
    pub queued: i64,
    pub running: i64,
    pub succeeded: i64,
    pub failed: i64,
    pub cancelled: i64,
    /// Of the cancelled, those of configurations that successive halving cut.
    pub stopped_early: i64,
}

impl StatusCounts {
    pub fn total(&self) -> i64 {
        self.queued + self.running + self.succeeded + self.failed + self.cancelled
    }

    /// Jobs that have ended.
    pub fn ended(&self) -> i64 {
        self.succeeded + self.failed + self.cancelled
    }

    fn add(&mut self, status: JobStatus, n: i64) {
        match status {
            JobStatus::Queued => self.queued += n,
            JobStatus::Running => self.running += n,
            JobStatus::Succeeded => self.succeeded += n,
            JobStatus::Failed => self.failed += n,
            JobStatus::Cancelled => self.cancelled += n,
        }
    }
}

/// What a sweep's delete did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepDelete {
    /// It and these jobs of it are gone.
    Deleted(Vec<JobId>),
    /// Some of its jobs are queued or running: cancel it first.
    NotEnded,
    /// A calibration of one of its jobs is queued or running.
    CalibrationPending,
    /// These model versions (name, version) hold checkpoints of its jobs.
    HeldByModels(Vec<(String, i64)>),
}

impl Store {
    /// Stores a sweep and all its jobs, queued, in one transaction: `configs[i]` holds the
    /// resolved configs of configuration i, one per seed. Refused whole when they do not fit
    /// under `max_queued`.
    pub async fn create_sweep(
        &self,
        name: &str,
        spec: &str,
        configs: &[Vec<TrainConfig>],
        max_concurrency: Option<usize>,
        max_queued: i64,
    ) -> Result<SweepId, StoreError> {
        let mut tx = self.write_transaction().await?;
        let jobs: usize = configs.iter().map(Vec::len).sum();
        self.make_room(&mut tx, jobs as i64, max_queued).await?;
        let id: SweepId = sqlx::query_scalar(concat!(
            "INSERT INTO sweeps (name, spec, configs, max_concurrency, created_at) \
             VALUES ($1, $2, $3, $4, ",
            now!(),
            ") RETURNING id"
        ))
        .bind(name)
        .bind(spec)
        .bind(configs.len() as i64)
        .bind(max_concurrency.map(|n| n as i64))
        .fetch_one(&mut *tx)
        .await?;
        // Seed by seed across the configurations, so that a limited sweep's first jobs to run
        // give every configuration its first seeds (the queue takes the oldest first).
        let seeds = configs.iter().map(Vec::len).max().unwrap_or(0);
        for seed in 0..seeds {
            for (index, runs) in configs.iter().enumerate() {
                if let Some(config) = runs.get(seed) {
                    self.insert_job(&mut tx, config, Some((id, index as i64)))
                        .await?;
                }
            }
        }
        tx.commit().await?;
        Ok(id)
    }

    pub async fn sweep(&self, id: SweepId) -> Result<Option<SweepRecord>, StoreError> {
        let row = sqlx::query_as::<_, SweepRow>(concat!(
            "SELECT ",
            sweep_columns!(),
            " FROM sweeps WHERE id = $1"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        Ok(self.with_counts(row.into_iter().collect()).await?.pop())
    }

    /// Newest first, one page of `limit` with ids below `before_id` (plus whether more follow).
    pub async fn list_sweeps(
        &self,
        before_id: Option<SweepId>,
        limit: i64,
    ) -> Result<Page<SweepRecord>, StoreError> {
        let rows = sqlx::query_as::<_, SweepRow>(concat!(
            "SELECT ",
            sweep_columns!(),
            " FROM sweeps WHERE ($1 IS NULL OR id < $1) ORDER BY id DESC LIMIT $2"
        ))
        .bind(before_id)
        .bind(limit + 1)
        .fetch_all(&self.pool)
        .await?;
        let page = Page::of_overfetched(rows, limit);
        Ok(Page {
            items: self.with_counts(page.items).await?,
            more: page.more,
        })
    }

    /// The sweeps of `rows` with their jobs counted by status, in one query: a page holds
    /// every sweep between its smallest and its largest id.
    async fn with_counts(&self, rows: Vec<SweepRow>) -> Result<Vec<SweepRecord>, StoreError> {
        let (Some(low), Some(high)) = (
            rows.iter().map(|r| r.id).min(),
            rows.iter().map(|r| r.id).max(),
        ) else {
            return Ok(Vec::new());
        };
        let counted: Vec<(SweepId, JobStatus, i64)> = sqlx::query_as(
            "SELECT sweep_id, status, COUNT(*) FROM jobs WHERE sweep_id BETWEEN $1 AND $2 \
             GROUP BY sweep_id, status",
        )
        .bind(low)
        .bind(high)
        .fetch_all(&self.pool)
        .await?;
        let stopped: Vec<(SweepId, i64)> = sqlx::query_as(
            "SELECT j.sweep_id, COUNT(*) FROM jobs j WHERE j.sweep_id BETWEEN $1 AND $2 \
             AND j.status = 'cancelled' AND EXISTS (SELECT 1 FROM sweep_rungs r \
             WHERE r.sweep_id = j.sweep_id AND r.config = j.sweep_config AND r.kept = 0) \
             GROUP BY j.sweep_id",
        )
        .bind(low)
        .bind(high)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|row| {
                let mut jobs = StatusCounts::default();
                for (_, status, n) in counted.iter().filter(|(id, _, _)| *id == row.id) {
                    jobs.add(*status, *n);
                }
                jobs.stopped_early = stopped
                    .iter()
                    .find(|(id, _)| *id == row.id)
                    .map_or(0, |(_, n)| *n);
                SweepRecord {
                    id: row.id,
                    name: row.name,
                    spec: row.spec,
                    configs: row.configs,
                    max_concurrency: row.max_concurrency,
                    cancel_requested: row.cancel_requested != 0,
                    created_at: row.created_at,
                    jobs,
                }
            })
            .collect())
    }

    /// Stops the sweep: no more of its jobs start (the claim skips a cancelled sweep's), the
    /// queued ones are cancelled and the running ones are flagged as a job's cancel flags them.
    /// Returns the running jobs flagged (their workers stop them), None when there is no such
    /// sweep.
    pub async fn cancel_sweep(&self, id: SweepId) -> Result<Option<Vec<JobId>>, StoreError> {
        let flagged = sqlx::query("UPDATE sweeps SET cancel_requested = 1 WHERE id = $1")
            .bind(id)
            .execute(&self.pool)
            .await?
            .rows_affected();
        if flagged == 0 {
            return Ok(None);
        }
        let live: Vec<JobId> = sqlx::query_scalar(
            "SELECT id FROM jobs WHERE sweep_id = $1 AND status IN ('queued', 'running') \
             ORDER BY id",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?;
        let mut running = Vec::new();
        for job in live {
            // Each job as `POST /jobs/{id}/cancel` does; one that ended meanwhile stays ended.
            if self.request_cancel(job).await? == Some(CancelOutcome::Requested) {
                running.push(job);
            }
        }
        Ok(Some(running))
    }

    /// Deletes an ended sweep with all its jobs (and theirs: metrics, checkpoints,
    /// calibrations). None when there is no such sweep.
    pub async fn delete_sweep(&self, id: SweepId) -> Result<Option<SweepDelete>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = $1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        if exists.is_none() {
            return Ok(None);
        }
        // Its jobs' rows, as a job's delete locks its row: a version registered meanwhile
        // (which locks its job) is seen below or waits for this delete.
        if self.dialect == super::Dialect::Postgres {
            sqlx::query("SELECT id FROM jobs WHERE sweep_id = $1 FOR UPDATE")
                .bind(id)
                .execute(&mut *tx)
                .await?;
        }
        let live: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE sweep_id = $1 AND status IN ('queued', 'running')",
        )
        .bind(id)
        .fetch_one(&mut *tx)
        .await?;
        if live > 0 {
            return Ok(Some(SweepDelete::NotEnded));
        }
        let pending: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM calibrations WHERE status IN ('queued', 'running') \
             AND job_id IN (SELECT id FROM jobs WHERE sweep_id = $1)",
        )
        .bind(id)
        .fetch_one(&mut *tx)
        .await?;
        if pending > 0 {
            return Ok(Some(SweepDelete::CalibrationPending));
        }
        let held = super::models::versions_holding(&mut tx, JobsHeld::OfSweep, id.0).await?;
        if !held.is_empty() {
            return Ok(Some(SweepDelete::HeldByModels(held)));
        }
        let jobs: Vec<JobId> = sqlx::query_scalar("SELECT id FROM jobs WHERE sweep_id = $1")
            .bind(id)
            .fetch_all(&mut *tx)
            .await?;
        // As a job's delete: calibrations go with their checkpoints, the rest with the job.
        for statement in [
            "DELETE FROM checkpoints WHERE job_id IN (SELECT id FROM jobs WHERE sweep_id = $1)",
            "DELETE FROM jobs WHERE sweep_id = $1",
            "DELETE FROM sweep_rungs WHERE sweep_id = $1",
            "DELETE FROM sweeps WHERE id = $1",
        ] {
            sqlx::query(statement).bind(id).execute(&mut *tx).await?;
        }
        tx.commit().await?;
        Ok(Some(SweepDelete::Deleted(jobs)))
    }
}

/// One configuration's fate at one rung of a sweep's successive halving.
#[derive(Debug, Clone, PartialEq)]
pub struct RungDecision {
    /// The rung's index in the spec's `early_stopping.rungs`.
    pub rung: usize,
    pub config: usize,
    /// Its mean evaluation reward over seeds at the rung; None when no seed reached it.
    pub score: Option<f64>,
    pub kept: bool,
}

impl Store {
    /// The decisions of the sweep's successive halving so far, by rung and configuration.
    pub async fn rung_decisions(&self, sweep: SweepId) -> Result<Vec<RungDecision>, StoreError> {
        let rows: Vec<(i64, i64, Option<f64>, i64)> = sqlx::query_as(
            "SELECT rung, config, score, kept FROM sweep_rungs WHERE sweep_id = $1 \
             ORDER BY rung, config",
        )
        .bind(sweep)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|(rung, config, score, kept)| RungDecision {
                rung: rung as usize,
                config: config as usize,
                score,
                kept: kept != 0,
            })
            .collect())
    }

    /// Takes every decision of the sweep's successive halving that its runs now allow (after
    /// a run of `job` evaluated or ended): the configurations it keeps go on, their jobs held
    /// at the rung queued again; every unfinished job of a configuration cut, at this rung or
    /// an earlier one, is cancelled (so that a cancel lost to a crash is made by the next
    /// call). When `job` itself has reached the next rung still undecided, it is held there:
    /// its worker pauses it at a rollout boundary, and the claim skips it until the rung is
    /// decided. Nothing for a job outside a sweep or of a sweep without early stopping. The
    /// sweep's row is locked (PostgreSQL), so that two workers deciding at once take each
    /// decision once.
    pub async fn advance_sweep(&self, job: JobId) -> Result<SweepAdvance, StoreError> {
        // Read first outside the write transaction: most sweeps stop nothing early.
        // A cancelled sweep decides nothing more: its runs ended by the user's cancel.
        let row: Option<(SweepId, String, i64)> = sqlx::query_as(
            "SELECT s.id, s.spec, s.configs FROM sweeps s JOIN jobs j ON j.sweep_id = s.id \
             WHERE j.id = $1 AND s.cancel_requested = 0",
        )
        .bind(job)
        .fetch_optional(&self.pool)
        .await?;
        let Some((sweep, spec, configs)) = row else {
            return Ok(SweepAdvance::default());
        };
        let Some(stopping) = parse_json::<SweepSpec>(&spec, "spec")?.early_stopping else {
            return Ok(SweepAdvance::default());
        };
        let mut tx = self.write_transaction().await?;
        if self.dialect == Dialect::Postgres {
            sqlx::query("SELECT id FROM sweeps WHERE id = $1 FOR UPDATE")
                .bind(sweep)
                .execute(&mut *tx)
                .await?;
        }
        let jobs: Vec<SweepJobRow> = sqlx::query_as(
            "SELECT id, sweep_config, status, total_steps, cancel_requested, env, held_at_rung, \
             CASE WHEN result IS NULL THEN 0 ELSE 1 END AS trained FROM jobs \
             WHERE sweep_id = $1 ORDER BY sweep_config, id",
        )
        .bind(sweep)
        .fetch_all(&mut *tx)
        .await?;
        let decided: Vec<(i64, i64, i64)> =
            sqlx::query_as("SELECT rung, config, kept FROM sweep_rungs WHERE sweep_id = $1")
                .bind(sweep)
                .fetch_all(&mut *tx)
                .await?;
        let mut alive: Vec<usize> = (0..configs as usize)
            .filter(|&c| {
                !decided
                    .iter()
                    .any(|&(_, d, kept)| d as usize == c && kept == 0)
            })
            .collect();
        let rung_step =
            |fraction: f64, job: &SweepJobRow| (fraction * job.total_steps as f64).ceil() as i64;
        let this = jobs.iter().find(|j| j.id == job);
        // The first rung not decided once this call has decided what it can.
        let mut open = None;
        for (rung, &fraction) in stopping.rungs.iter().enumerate() {
            if decided.iter().any(|&(r, _, _)| r as usize == rung) {
                continue;
            }
            // A rung can only become decidable when a run reaches it or ends: a call for a
            // run still short of it reads no other run.
            if let Some(this) = this
                && alive.contains(&(this.config as usize))
                && !this.status.is_terminal()
                && self
                    .reward_at(&mut tx, this.id, rung_step(fraction, this))
                    .await?
                    .is_none()
            {
                open = Some((rung, fraction));
                break;
            }
            let mut scores = Vec::with_capacity(alive.len());
            let mut ready = true;
            'configs: for &config in &alive {
                let mut rewards = Vec::new();
                for run in jobs.iter().filter(|j| j.config as usize == config) {
                    match self
                        .reward_at(&mut tx, run.id, rung_step(fraction, run))
                        .await?
                    {
                        Some(reward) => rewards.push(reward),
                        // A run that ended before the rung (failed, cancelled) has no say.
                        None if run.status.is_terminal() => {}
                        None => {
                            ready = false;
                            break 'configs;
                        }
                    }
                }
                let mean = (!rewards.is_empty())
                    .then(|| rewards.iter().sum::<f64>() / rewards.len() as f64);
                scores.push((config, mean));
            }
            if !ready {
                open = Some((rung, fraction));
                break;
            }
            let kept = kept_at_rung(stopping.keep, &scores);
            for &(config, score) in &scores {
                sqlx::query(concat!(
                    "INSERT INTO sweep_rungs (sweep_id, rung, config, score, kept, decided_at) \
                     VALUES ($1, $2, $3, $4, $5, ",
                    now!(),
                    ")"
                ))
                .bind(sweep)
                .bind(rung as i64)
                .bind(config as i64)
                .bind(score)
                .bind(i64::from(kept.contains(&config)))
                .execute(&mut *tx)
                .await?;
            }
            alive = kept;
        }
        // Held runs of the configurations that go on, their rung decided, are queued again;
        // those of the cut ones stay held, so that no claim takes them before their cancel.
        let decided_before = |rung: i64| open.is_none_or(|(open, _)| rung < open as i64);
        let released: Vec<JobId> = jobs
            .iter()
            .filter(|j| alive.contains(&(j.config as usize)))
            .filter(|j| j.held_at_rung.is_some_and(decided_before))
            .map(|j| j.id)
            .collect();
        for &id in &released {
            sqlx::query("UPDATE jobs SET held_at_rung = NULL WHERE id = $1")
                .bind(id)
                .execute(&mut *tx)
                .await?;
            self.announce(&mut *tx, StoreEvent::Queued(id)).await?;
        }
        // Only a run that resumes exactly waits at the rung: a remote env's run would resume
        // on fresh episodes, and what it does after the rung would then depend on when it
        // waited. It goes on instead; its score at the rung is the same either way.
        let mut held = false;
        if let (Some((rung, fraction)), Some(this)) = (open, this)
            && alive.contains(&(this.config as usize))
            && !this.status.is_terminal()
            && this.trained == 0
            && crate::env::is_builtin(&this.env)
            && self
                .reward_at(&mut tx, this.id, rung_step(fraction, this))
                .await?
                .is_some()
        {
            sqlx::query("UPDATE jobs SET held_at_rung = $1 WHERE id = $2")
                .bind(rung as i64)
                .bind(job)
                .execute(&mut *tx)
                .await?;
            held = true;
        }
        tx.commit().await?;
        let cut: Vec<JobId> = jobs
            .iter()
            // A run whose training ended (certifying now) is kept whole: its rung's score
            // counted, and nothing is left to save.
            .filter(|j| {
                !alive.contains(&(j.config as usize))
                    && !j.status.is_terminal()
                    && j.trained == 0
                    && j.cancel_requested == 0
            })
            .map(|j| j.id)
            .collect();
        let mut cancelled = Vec::new();
        for id in cut {
            if matches!(
                self.request_cancel(id).await?,
                Some(CancelOutcome::Requested | CancelOutcome::CancelledWhileQueued)
            ) {
                cancelled.push(id);
            }
        }
        Ok(SweepAdvance {
            cut: cancelled,
            released,
            held,
        })
    }

    /// Advances every sweep with a run waiting, queued, at a rung (for the runs that ended
    /// outside a worker's training, or a call lost to a crash): whether any run of them was
    /// released or cut.
    pub async fn advance_held_sweeps(&self) -> Result<bool, StoreError> {
        let held: Vec<JobId> = sqlx::query_scalar(
            "SELECT MIN(id) FROM jobs WHERE held_at_rung IS NOT NULL AND status = 'queued' \
             GROUP BY sweep_id",
        )
        .fetch_all(&self.pool)
        .await?;
        let mut moved = false;
        for job in held {
            let advance = self.advance_sweep(job).await?;
            moved |= !advance.cut.is_empty() || !advance.released.is_empty();
        }
        Ok(moved)
    }

    /// A run's evaluation reward at `step`: that of its first evaluation at or after it.
    async fn reward_at(
        &self,
        tx: &mut sqlx::Transaction<'static, Any>,
        job: JobId,
        step: i64,
    ) -> Result<Option<f64>, StoreError> {
        let query = match self.dialect {
            Dialect::Sqlite => {
                "SELECT point FROM metrics WHERE job_id = $1 AND step >= $2 \
                 AND json_extract(point, '$.eval_reward_mean') IS NOT NULL ORDER BY step LIMIT 1"
            }
            Dialect::Postgres => {
                "SELECT point FROM metrics WHERE job_id = $1 AND step >= $2 \
                 AND (point::jsonb ->> 'eval_reward_mean') IS NOT NULL ORDER BY step LIMIT 1"
            }
        };
        let point: Option<String> = sqlx::query_scalar(query)
            .bind(job)
            .bind(step)
            .fetch_optional(&mut **tx)
            .await?;
        Ok(match point {
            Some(point) => parse_json::<MetricPoint>(&point, "metric point")?.eval_reward_mean,
            None => None,
        })
    }
}

/// What [`Store::advance_sweep`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SweepAdvance {
    /// The jobs whose cancel it requested, their configurations cut.
    pub cut: Vec<JobId>,
    /// The jobs held at a rung it decided, queued again.
    pub released: Vec<JobId>,
    /// Whether the job it was called for is now held at a rung: its worker pauses it.
    pub held: bool,
}

/// A sweep's job as successive halving reads it.
#[derive(sqlx::FromRow)]
struct SweepJobRow {
    id: JobId,
    #[sqlx(rename = "sweep_config")]
    config: i64,
    status: JobStatus,
    total_steps: i64,
    cancel_requested: i64,
    env: String,
    held_at_rung: Option<i64>,
    /// 1 once its training ended (its result stored).
    trained: i64,
}

#[derive(sqlx::FromRow)]
struct SweepRow {
    id: SweepId,
    name: String,
    spec: String,
    configs: i64,
    max_concurrency: Option<i64>,
    cancel_requested: i64,
    created_at: String,
}

/// After a claim took a training of a sweep with a concurrency limit: whether the sweep now
/// has more jobs under way than its limit. The sweep's row is locked first (PostgreSQL), so that of two
/// claims made at once the second counts the first's, and rolls back.
pub(super) async fn over_limit(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
    postgres: bool,
) -> Result<bool, StoreError> {
    let lock = if postgres {
        "SELECT s.id, s.max_concurrency FROM sweeps s JOIN jobs j ON j.sweep_id = s.id \
         WHERE j.id = $1 FOR UPDATE OF s"
    } else {
        "SELECT s.id, s.max_concurrency FROM sweeps s JOIN jobs j ON j.sweep_id = s.id \
         WHERE j.id = $1"
    };
    let sweep: Option<(SweepId, Option<i64>)> = sqlx::query_as(lock)
        .bind(job_id)
        .fetch_optional(&mut **tx)
        .await?;
    let Some((sweep, Some(limit))) = sweep else {
        return Ok(false);
    };
    let under_way: i64 = sqlx::query_scalar(sweep_jobs_under_way!("$1"))
        .bind(sweep)
        .fetch_one(&mut **tx)
        .await?;
    Ok(under_way > limit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::Algorithm;
    use crate::agent::trainer::TrainResult;
    use crate::store::StoreOptions;

    async fn store() -> (Store, tempfile::TempDir) {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::connect_with(&test_database::url(dir.path()), StoreOptions::default())
            .await
            .unwrap();
        (store, dir)
    }

    /// `configs` configurations of `seeds` CartPole PPO runs each.
    fn runs(configs: usize, seeds: u64) -> Vec<Vec<TrainConfig>> {
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        (0..configs)
            .map(|_| {
                (0..seeds)
                    .map(|seed| TrainConfig {
                        seed,
                        ..config.clone()
                    })
                    .collect()
            })
            .collect()
    }

    /// A sweep of `configs` x 1 seed stopping early at half its steps, and its jobs' ids.
    async fn halving_sweep(store: &Store, configs: usize) -> (SweepId, Vec<JobId>) {
        let spec = r#"{"name": "s", "base": {"env": "CartPole-v1"}, "seeds": [0],
                       "early_stopping": {"rungs": [0.5]}}"#;
        let sweep = store
            .create_sweep("s", spec, &runs(configs, 1), None, 100)
            .await
            .unwrap();
        let jobs = store.sweep_jobs(sweep).await.unwrap();
        (sweep, jobs.iter().map(|j| j.id).collect())
    }

    /// Job `job` evaluated `reward` at half its steps, the rung.
    async fn evaluated_at_the_rung(store: &Store, job: JobId, reward: f64) {
        let step = TrainConfig::preset("CartPole-v1", Algorithm::Ppo)
            .unwrap()
            .total_steps
            / 2;
        let point = MetricPoint {
            step,
            eval_reward_mean: Some(reward),
            ..Default::default()
        };
        sqlx::query("INSERT INTO metrics (job_id, step, point) VALUES ($1, $2, $3)")
            .bind(job)
            .bind(step as i64)
            .bind(crate::store::to_json(&point).unwrap())
            .execute(&store.pool)
            .await
            .unwrap();
    }

    /// A decision whose cancels were lost (a crash between the two) is carried out by the
    /// next call, and a run held at the decided rung is released and claimable again.
    #[tokio::test]
    async fn the_next_advance_cancels_a_cut_configuration_and_releases_the_held_runs() {
        let (store, _dir) = store().await;
        let (sweep, jobs) = halving_sweep(&store, 2).await;
        for (config, kept, score) in [(0, 1, 10.0), (1, 0, 5.0)] {
            sqlx::query(
                "INSERT INTO sweep_rungs (sweep_id, rung, config, score, kept, decided_at) \
                 VALUES ($1, 0, $2, $3, $4, 'then')",
            )
            .bind(sweep)
            .bind(config)
            .bind(score)
            .bind(kept)
            .execute(&store.pool)
            .await
            .unwrap();
        }
        sqlx::query("UPDATE jobs SET held_at_rung = 0 WHERE id = $1")
            .bind(jobs[0])
            .execute(&store.pool)
            .await
            .unwrap();
        let advance = store.advance_sweep(jobs[0]).await.unwrap();
        assert_eq!(
            advance,
            SweepAdvance {
                cut: vec![jobs[1]],
                released: vec![jobs[0]],
                held: false
            }
        );
        let cut = store.job(jobs[1]).await.unwrap().unwrap();
        assert_eq!(cut.status, JobStatus::Cancelled);
        assert_eq!(store.claim("w").await.unwrap().unwrap().job_id, jobs[0]);
        // Nothing is left to do: the next call changes nothing.
        assert_eq!(
            store.advance_sweep(jobs[0]).await.unwrap(),
            SweepAdvance::default()
        );
        let progress = store.sweep(sweep).await.unwrap().unwrap().jobs;
        assert_eq!((progress.cancelled, progress.stopped_early), (1, 1));
    }

    /// A run that reached the rung is held while another has not; the claim skips it. When
    /// the other fails (here as the reaper fails it), the rung is decided without it, the held
    /// run goes on, and the failed run's configuration, with no score, is the one cut.
    #[tokio::test]
    async fn a_held_run_waits_for_the_others_and_a_failed_one_has_no_say() {
        let (store, _dir) = store().await;
        let (sweep, jobs) = halving_sweep(&store, 2).await;
        let first = store.claim("w").await.unwrap().unwrap();
        assert_eq!(first.job_id, jobs[0]);
        evaluated_at_the_rung(&store, jobs[0], 20.0).await;
        let advance = store.advance_sweep(jobs[0]).await.unwrap();
        assert!(advance.held && advance.cut.is_empty(), "{advance:?}");
        store.requeue(first.lease).await.unwrap();
        let second = store.claim("w").await.unwrap().unwrap();
        assert_eq!(second.job_id, jobs[1], "the held run is skipped");
        assert!(store.claim("w").await.unwrap().is_none());
        store
            .end_task(second.lease, JobStatus::Failed, Some("diverged"))
            .await
            .unwrap();
        assert!(store.advance_held_sweeps().await.unwrap());
        let decided = store.rung_decisions(sweep).await.unwrap();
        assert_eq!(
            decided,
            [
                RungDecision {
                    rung: 0,
                    config: 0,
                    score: Some(20.0),
                    kept: true
                },
                RungDecision {
                    rung: 0,
                    config: 1,
                    score: None,
                    kept: false
                }
            ]
        );
        assert_eq!(store.claim("w").await.unwrap().unwrap().job_id, jobs[0]);
        assert!(
            !store.advance_held_sweeps().await.unwrap(),
            "none held any more"
        );
    }

    /// A cut configuration's run whose training had ended (its certification under way)
    /// keeps it; a cancelled sweep decides nothing more.
    #[tokio::test]
    async fn a_trained_run_is_never_cut_and_a_cancelled_sweep_decides_nothing() {
        let (store, _dir) = store().await;
        let (sweep, jobs) = halving_sweep(&store, 2).await;
        evaluated_at_the_rung(&store, jobs[0], 20.0).await;
        evaluated_at_the_rung(&store, jobs[1], 5.0).await;
        sqlx::query("UPDATE jobs SET result = '{}' WHERE id = $1")
            .bind(jobs[1])
            .execute(&store.pool)
            .await
            .unwrap();
        let advance = store.advance_sweep(jobs[0]).await.unwrap();
        assert!(advance.cut.is_empty(), "{advance:?}");
        let decided = store.rung_decisions(sweep).await.unwrap();
        assert_eq!(
            decided.iter().map(|d| d.kept).collect::<Vec<_>>(),
            [true, false]
        );
        assert_eq!(
            store.job(jobs[1]).await.unwrap().unwrap().status,
            JobStatus::Queued
        );

        let (other, jobs) = halving_sweep(&store, 2).await;
        evaluated_at_the_rung(&store, jobs[0], 20.0).await;
        store.cancel_sweep(other).await.unwrap();
        assert_eq!(
            store.advance_sweep(jobs[0]).await.unwrap(),
            SweepAdvance::default()
        );
        assert!(store.rung_decisions(other).await.unwrap().is_empty());
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_claims_never_start_more_of_a_sweep_than_its_limit() {
        let (store, _dir) = store().await;
        let sweep = store
            .create_sweep("s", "{}", &runs(2, 4), Some(2), 100)
            .await
            .unwrap();
        // A job outside the sweep is not held back by it.
        let config = TrainConfig::preset("CartPole-v1", Algorithm::Ppo).unwrap();
        let outside = store.create_job(&config, None, 100).await.unwrap().job.id;
        let claimers = (0..6).map(|w| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut taken = Vec::new();
                while let Some(task) = store.claim(&format!("w{w}")).await.unwrap() {
                    taken.push((task.job_id, task.lease));
                }
                taken
            })
        });
        let mut taken = Vec::new();
        for claimer in claimers {
            taken.extend(claimer.await.unwrap());
        }
        let of_sweep: Vec<_> = taken.iter().filter(|(job, _)| *job != outside).collect();
        assert_eq!(of_sweep.len(), 2, "{taken:?}");
        assert!(taken.iter().any(|(job, _)| *job == outside));
        // The oldest first: configuration 0 and 1 of the first seed.
        let jobs = store.sweep_jobs(sweep).await.unwrap();
        let first: Vec<JobId> = jobs
            .iter()
            .filter(|j| j.config.seed == 0)
            .map(|j| j.id)
            .collect();
        assert!(of_sweep.iter().all(|(job, _)| first.contains(job)));
        // A job that ends frees its place for the next.
        let (_, lease) = of_sweep[0];
        store
            .end_training(*lease, &TrainResult::default(), None)
            .await
            .unwrap();
        let next = store.claim("w9").await.unwrap().unwrap();
        assert!(jobs.iter().any(|j| j.id == next.job_id));
        assert!(jobs.iter().all(|j| j.sweep_id == Some(sweep)));
        assert_eq!(
            jobs.iter()
                .map(|j| j.sweep_config.unwrap())
                .collect::<Vec<_>>(),
            [0, 0, 0, 0, 1, 1, 1, 1]
        );
        assert!(store.claim("w9").await.unwrap().is_none());
        let counts = store.sweep(sweep).await.unwrap().unwrap().jobs;
        assert_eq!((counts.running, counts.queued, counts.succeeded), (2, 5, 1));
    }

    #[tokio::test]
    async fn a_cancelled_sweep_starts_nothing_more_and_goes_whole_once_ended() {
        let (store, _dir) = store().await;
        let sweep = store
            .create_sweep("s", "{}", &runs(2, 2), None, 100)
            .await
            .unwrap();
        let running = store.claim("w").await.unwrap().unwrap();
        assert_eq!(
            store.delete_sweep(sweep).await.unwrap(),
            Some(SweepDelete::NotEnded)
        );
        let flagged = store.cancel_sweep(sweep).await.unwrap().unwrap();
        assert_eq!(flagged, [running.job_id], "the running job, for its worker");
        assert!(store.claim("w").await.unwrap().is_none(), "nothing starts");
        let record = store.sweep(sweep).await.unwrap().unwrap();
        assert!(record.cancel_requested);
        assert_eq!((record.jobs.cancelled, record.jobs.running), (3, 1));
        // The running one stops as a cancelled job does.
        assert!(store.cancel_requested(running.job_id).await.unwrap());
        store
            .end_training(running.lease, &TrainResult::default(), None)
            .await
            .unwrap();
        let deleted = store.delete_sweep(sweep).await.unwrap();
        assert!(
            matches!(&deleted, Some(SweepDelete::Deleted(jobs)) if jobs.len() == 4),
            "{deleted:?}"
        );
        assert_eq!(store.sweep(sweep).await.unwrap(), None);
        assert_eq!(store.job(running.job_id).await.unwrap(), None);
        assert_eq!(store.delete_sweep(sweep).await.unwrap(), None);
        // Too many for the queue: refused whole.
        assert!(matches!(
            store.create_sweep("big", "{}", &runs(3, 4), None, 10).await,
            Err(StoreError::QueueFull { .. })
        ));
        assert_eq!(store.list_sweeps(None, 10).await.unwrap().items, vec![]);
    }
}
