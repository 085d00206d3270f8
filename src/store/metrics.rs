//! A job's metric points and checkpoints: written in one transaction per flush of its
//! training, read by the API and the stream.

use serde::{Deserialize, Serialize};
use sqlx::Row;

use super::jobs::JobId;
use super::queue::{self, Lease};
use super::{Page, Store, StoreError, StoreEvent, parse_json, to_json};
use crate::agent::trainer::MetricPoint;

/// What a flush of a job's progress stored, and what it found.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedProgress {
    pub checkpoint: Option<CheckpointInfo>,
    /// The job's owner asked for it to stop (the store's flag wins over any in-process one).
    pub cancel_requested: bool,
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

/// A checkpoint to store with a flush.
#[derive(Debug, Clone, Copy)]
pub struct NewCheckpoint<'a> {
    pub step: u64,
    pub eval_reward: Option<f64>,
    pub data: &'a [u8],
}

impl Store {
    /// Commits a batch of metric points and, optionally, a checkpoint in one transaction, and
    /// prunes the job's checkpoints to the retention policy ([`super::StoreOptions`]). Returns the
    /// stored checkpoint's metadata and whether a cancel is stored.
    pub async fn record_progress(
        &self,
        lease: Lease,
        points: &[MetricPoint],
        train_seconds: f64,
        checkpoint: Option<NewCheckpoint<'_>>,
    ) -> Result<RecordedProgress, StoreError> {
        let mut tx = self.write_transaction().await?;
        // First, so that a worker that lost the job writes nothing (the transaction rolls back).
        let held = queue::hold(&mut tx, lease, &self.lease_modifier()).await?;
        let job_id = held.task.job_id;
        // The retention below prunes checkpoints that a calibration request or a delete looks
        // at under this lock.
        self.lock_job(&mut tx, job_id).await?;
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
                // The newest K, any a calibration refers to (it serves /predict) and any a
                // model version holds.
                sqlx::query(
                    "DELETE FROM checkpoints WHERE job_id = $1 AND n <= $2 - $3 \
                     AND n NOT IN (SELECT checkpoint_n FROM calibrations WHERE job_id = $1) \
                     AND n NOT IN (SELECT checkpoint_n FROM model_versions WHERE job_id = $1)",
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
            cancel_requested: held.cancel_requested,
        })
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
}

#[cfg(test)]
mod tests {
    use crate::store::StoreOptions;
    use crate::store::testing::{CERTIFY, checkpoint, store_with_a_running_job};

    #[tokio::test]
    async fn retention_keeps_the_newest_and_those_a_calibration_refers_to() {
        let options = StoreOptions {
            keep_checkpoints: 2,
            ..StoreOptions::default()
        };
        let (store, id, lease, _dir) = store_with_a_running_job(options).await;
        for step in 1..=3 {
            store
                .record_progress(lease, &[], 0.0, Some(checkpoint(step)))
                .await
                .unwrap();
        }
        let numbers =
            |list: Vec<super::CheckpointInfo>| list.iter().map(|c| c.n).collect::<Vec<_>>();
        assert_eq!(numbers(store.checkpoints(id).await.unwrap()), [2, 3]);
        // A calibration of checkpoint 2 keeps it past its turn.
        store
            .request_calibration(id, 2, &CERTIFY, 10)
            .await
            .unwrap();
        for step in 4..=6 {
            store
                .record_progress(lease, &[], 0.0, Some(checkpoint(step)))
                .await
                .unwrap();
        }
        assert_eq!(numbers(store.checkpoints(id).await.unwrap()), [2, 5, 6]);
    }
}
