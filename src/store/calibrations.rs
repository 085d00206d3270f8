//! Certified calibrations of stored checkpoints, and the certification each one produced. Each
//! is certified by a `certify` task of the queue ([`super::queue`]).

use serde::{Deserialize, Serialize};
use sqlx::{Any, Row};

use super::jobs::JobId;
use super::queue::{self, Lease, TaskKind, Work};
use super::{JobStatus, Store, StoreError, StoreEvent, parse_json, to_json};
use crate::agent::certify::{
    Certification, CertifiedLevel, CertifiedPolicy, CertifyOptions, ConditionalCoverage,
};
use crate::agent::mondrian::{GroupLevel, MondrianQuantiles};
use crate::agent::score::ScoreReport;
use crate::names::{by_name, name_of};

typed_id! {
    /// A calibration's id, the `calibrations` table's key.
    CalibrationId
}

/// A certified calibration of one checkpoint, without its drawn states: the resource of
/// `/jobs/{id}/calibrations` and of the stream's `calibration` events.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CalibrationRecord {
    #[schema(value_type = i64)]
    pub id: CalibrationId,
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
    /// The test coverage by decile of sigma(s) and of the step, and the worst bin (absent in
    /// certifications stored before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditional: Option<ConditionalCoverage>,
    /// A Mondrian certification's groups, each with its own q-hat and test coverage (the
    /// level above is then the one-q-hat reading of the same episodes, for comparison).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Vec<GroupLevel>>,
    /// An `auto` score's choice, and each score's width on the test episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<ScoreReport>,
}

impl CertificationSummary {
    /// The certification as served (its score chosen) read at `alpha`.
    pub fn new(certification: &Certification, alpha: f64) -> CertificationSummary {
        let served = certification.served();
        let certification = &served.certification;
        CertificationSummary {
            score: served.report,
            groups: certification
                .options
                .groups
                .map(|groups| MondrianQuantiles::of(certification, groups).levels(alpha)),
            level: certification.level(alpha),
            uncertainty_head: certification.uncertainty_head,
            env_steps: certification.env_steps,
            seconds: certification.seconds,
            conditional: certification.conditional(alpha),
        }
    }
}

macro_rules! calibration_columns {
    () => {
        "id, job_id, checkpoint_n, status, at_job_end, episodes, test_episodes, seed, \
         episodes_done, error, attempts, created_at, started_at, finished_at, updated_at, summary, \
         policy, groups, score"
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
        let existing: Option<CalibrationId> = sqlx::query_scalar(
            "SELECT id FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 AND episodes = $3 \
             AND test_episodes = $4 AND seed = $5 AND policy = $6 \
             AND groups IS NOT DISTINCT FROM $7 AND score = $8 \
             AND status IN ('queued', 'running', 'succeeded') ORDER BY id DESC LIMIT 1",
        )
        .bind(job_id)
        .bind(n)
        .bind(options.episodes as i64)
        .bind(options.test_episodes as i64)
        .bind(options.seed as i64)
        .bind(name_of(&options.policy))
        .bind(groups_json(options)?)
        .bind(name_of(&options.score))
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
                queue::enqueue(&mut tx, TaskKind::Certify, job_id, Some(id), false).await?;
                self.announce(&mut *tx, StoreEvent::Queued(job_id)).await?;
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

    /// Records how many episodes a running certification has played, and renews its lease.
    pub async fn calibration_progress(&self, lease: Lease, done: u64) -> Result<(), StoreError> {
        let mut tx = self.write_transaction().await?;
        let held = queue::hold(&mut tx, lease, &self.lease_modifier()).await?;
        sqlx::query(concat!(
            "UPDATE calibrations SET episodes_done = $1, updated_at = ",
            now!(),
            " WHERE id = $2"
        ))
        .bind(done as i64)
        .bind(held.task.calibration_id)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Ends a certification with what it found: the calibration succeeds (and, for a job's
    /// own, the job). `alpha` is the job's: the level the summary reads the certification at.
    pub async fn end_certification(
        &self,
        lease: Lease,
        certification: &Certification,
        alpha: f64,
    ) -> Result<(), StoreError> {
        let summary = to_json(&CertificationSummary::new(certification, alpha))?;
        let result = to_json(certification)?;
        let done = certification.options.episodes + certification.options.test_episodes;
        let mut tx = self.write_transaction().await?;
        let task = queue::take(&mut tx, lease).await?;
        sqlx::query(
            "UPDATE calibrations SET summary = $1, result = $2, episodes_done = $3 WHERE id = $4",
        )
        .bind(summary)
        .bind(result)
        .bind(done as i64)
        .bind(task.calibration_id)
        .execute(&mut *tx)
        .await?;
        // A job's own sampled certification is followed by its greedy one when it asks for
        // both: the job succeeds when the last ends.
        let next = if task.job_stage && certification.options.policy == CertifiedPolicy::Sampled {
            next_own_certification(
                &mut tx,
                task.job_id,
                &certification.options,
                CertifiedPolicy::Greedy,
            )
            .await?
        } else {
            None
        };
        match next {
            Some(calibration) => {
                let this_only = queue::Task {
                    job_stage: false,
                    ..task
                };
                queue::mark(&mut tx, &this_only, JobStatus::Succeeded, None, None).await?;
                queue::enqueue(
                    &mut tx,
                    TaskKind::Certify,
                    task.job_id,
                    Some(calibration),
                    true,
                )
                .await?;
                self.announce(&mut *tx, StoreEvent::Queued(task.job_id))
                    .await?;
            }
            None => queue::mark(&mut tx, &task, JobStatus::Succeeded, None, None).await?,
        }
        self.announce(&mut *tx, StoreEvent::Changed(task.job_id))
            .await?;
        tx.commit().await?;
        Ok(())
    }

    pub async fn calibration(
        &self,
        id: CalibrationId,
    ) -> Result<Option<CalibrationRecord>, StoreError> {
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
    pub async fn certification(
        &self,
        id: CalibrationId,
    ) -> Result<Option<Certification>, StoreError> {
        self.certification_json(id)
            .await?
            .map(|t| parse_json(&t, "certification"))
            .transpose()
    }

    /// The same as stored, JSON, for a caller that parses it off the async threads.
    pub async fn certification_json(
        &self,
        id: CalibrationId,
    ) -> Result<Option<String>, StoreError> {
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

    /// The id of the newest succeeded calibration of checkpoint `n` of a job for `policy`: the
    /// one `/predict` serves.
    pub async fn certified_calibration_id(
        &self,
        job_id: JobId,
        n: i64,
        policy: CertifiedPolicy,
    ) -> Result<Option<CalibrationId>, StoreError> {
        Ok(sqlx::query_scalar(
            "SELECT MAX(id) FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 \
             AND status = 'succeeded' AND policy = $3",
        )
        .bind(job_id)
        .bind(n)
        .bind(name_of(&policy))
        .fetch_one(&self.pool)
        .await?)
    }

    /// The newest succeeded calibration of the sampled policy of a job's latest checkpoint (what `GET /jobs/{id}`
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
                 WHERE c.job_id IN ({}) AND c.status = 'succeeded' AND c.policy = 'sampled' \
                 AND c.checkpoint_n = \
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

/// The first of a job's own certifications from `from` on (sampled, then greedy when its
/// config asks for it) that has not succeeded yet, queued to run; None when every one has.
/// `options` are the sampled one's: the greedy one plays the same episodes.
pub(super) async fn next_own_certification(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
    options: &CertifyOptions,
    from: CertifiedPolicy,
) -> Result<Option<CalibrationId>, StoreError> {
    let config: String = sqlx::query_scalar("SELECT config FROM jobs WHERE id = $1")
        .bind(job_id)
        .fetch_one(&mut **tx)
        .await?;
    let greedy = parse_json::<crate::agent::config::TrainConfig>(&config, "config")?.certify_greedy;
    let policies = [CertifiedPolicy::Sampled, CertifiedPolicy::Greedy];
    for policy in policies.into_iter().skip_while(|&p| p != from) {
        if policy == CertifiedPolicy::Greedy && !greedy {
            break;
        }
        let options = CertifyOptions { policy, ..*options };
        if let Some(id) = own_certification(tx, job_id, &options).await? {
            return Ok(Some(id));
        }
    }
    Ok(None)
}

/// What a claimed certification needs: its calibration, started afresh, and the checkpoint.
pub(super) async fn certification_work(
    tx: &mut sqlx::Transaction<'static, Any>,
    id: CalibrationId,
) -> Result<Work, StoreError> {
    let row = sqlx::query_as::<_, CalibrationRow>(concat!(
        "UPDATE calibrations SET episodes_done = 0 WHERE id = $1 RETURNING ",
        calibration_columns!()
    ))
    .bind(id)
    .fetch_one(&mut **tx)
    .await?;
    let record = CalibrationRecord::try_from(row)?;
    let checkpoint: Vec<u8> =
        sqlx::query_scalar("SELECT data FROM checkpoints WHERE job_id = $1 AND n = $2")
            .bind(record.job_id)
            .bind(record.checkpoint_n)
            .fetch_one(&mut **tx)
            .await?;
    Ok(Work::Certify { record, checkpoint })
}

/// The calibration a job's own certification of its final checkpoint runs in: a new one, or
/// the one an older version left queued or running. None when an earlier attempt certified
/// that checkpoint with these options already.
async fn own_certification(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
    options: &CertifyOptions,
) -> Result<Option<CalibrationId>, StoreError> {
    let n: Option<i64> = sqlx::query_scalar("SELECT MAX(n) FROM checkpoints WHERE job_id = $1")
        .bind(job_id)
        .fetch_one(&mut **tx)
        .await?;
    let n = n.ok_or_else(|| {
        StoreError::Corrupt(format!(
            "job {job_id} ended its training without a checkpoint"
        ))
    })?;
    let existing = sqlx::query(
        "SELECT id, status FROM calibrations WHERE job_id = $1 AND checkpoint_n = $2 \
         AND at_job_end = 1 AND episodes = $3 AND test_episodes = $4 AND seed = $5 \
         AND policy = $6 AND groups IS NULL AND score = 'sigma' AND status IN ('queued', 'running', 'succeeded') \
         ORDER BY id DESC LIMIT 1",
    )
    .bind(job_id)
    .bind(n)
    .bind(options.episodes as i64)
    .bind(options.test_episodes as i64)
    .bind(options.seed as i64)
    .bind(name_of(&options.policy))
    .fetch_optional(&mut **tx)
    .await?;
    match existing {
        Some(row) if row.get::<JobStatus, _>(1) == JobStatus::Succeeded => Ok(None),
        Some(row) => {
            let id: CalibrationId = row.get(0);
            sqlx::query("UPDATE calibrations SET status = 'queued' WHERE id = $1")
                .bind(id)
                .execute(&mut **tx)
                .await?;
            Ok(Some(id))
        }
        None => Ok(Some(
            insert_calibration(tx, job_id, n, options, true).await?,
        )),
    }
}

async fn insert_calibration(
    tx: &mut sqlx::Transaction<'static, Any>,
    job_id: JobId,
    n: i64,
    options: &CertifyOptions,
    at_job_end: bool,
) -> Result<CalibrationId, StoreError> {
    Ok(sqlx::query_scalar(concat!(
        "INSERT INTO calibrations (job_id, checkpoint_n, status, at_job_end, episodes, \
         test_episodes, seed, policy, groups, score, created_at, updated_at) \
         VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, $8, $9, ",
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
    .bind(name_of(&options.policy))
    .bind(groups_json(options)?)
    .bind(name_of(&options.score))
    .fetch_one(&mut **tx)
    .await?)
}

/// A certification's groups as stored: JSON, NULL for none.
fn groups_json(options: &CertifyOptions) -> Result<Option<String>, StoreError> {
    options.groups.as_ref().map(to_json).transpose()
}

/// A `calibrations` row as SQLite holds it, read by column name ([`calibration_columns!`]).
#[derive(sqlx::FromRow)]
struct CalibrationRow {
    id: CalibrationId,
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
    policy: String,
    groups: Option<String>,
    score: String,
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
                policy: by_name(&row.policy).map_err(|_| {
                    StoreError::Corrupt(format!("calibration {}: policy {}", row.id, row.policy))
                })?,
                groups: row
                    .groups
                    .as_deref()
                    .map(|g| parse_json(g, "a calibration's groups"))
                    .transpose()?,
                score: by_name(&row.score).map_err(|_| {
                    StoreError::Corrupt(format!("calibration {}: score {}", row.id, row.score))
                })?,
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
    use crate::store::StoreOptions;
    use crate::store::testing::{CERTIFY, store_with_a_finished_job};

    #[tokio::test]
    async fn the_same_certification_is_queued_once_and_the_queue_is_bounded() {
        let (store, id, _dir) = store_with_a_finished_job(StoreOptions::default()).await;
        let first = store.request_calibration(id, 1, &CERTIFY, 1).await.unwrap();
        assert!(first.created && !first.record.at_job_end);
        let again = store.request_calibration(id, 1, &CERTIFY, 1).await.unwrap();
        assert_eq!((again.created, again.record.id), (false, first.record.id));
        let other = CertifyOptions { seed: 1, ..CERTIFY };
        assert!(matches!(
            store.request_calibration(id, 1, &other, 1).await,
            Err(StoreError::QueueFull {
                queued: 1,
                what: "calibrations"
            })
        ));
        assert!(matches!(
            store.request_calibration(id, 2, &CERTIFY, 10).await,
            Err(StoreError::NoCheckpoint(job, 2)) if job == id
        ));
        // The same episodes under the other policy are another certification, and each
        // policy's is looked up apart.
        let greedy = CertifyOptions {
            policy: CertifiedPolicy::Greedy,
            ..CERTIFY
        };
        let asked = store.request_calibration(id, 1, &greedy, 10).await.unwrap();
        assert!(asked.created && asked.record.id != first.record.id);
        assert_eq!(asked.record.options.policy, CertifiedPolicy::Greedy);
        for policy in [CertifiedPolicy::Sampled, CertifiedPolicy::Greedy] {
            assert_eq!(
                store.certified_calibration_id(id, 1, policy).await.unwrap(),
                None,
                "none has succeeded"
            );
        }
    }
}
