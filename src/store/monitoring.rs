//! Feedback on served predictions and the monitors of the calibrations that served them
//! (agent::monitor): each realized return is stored with its score and its conformal p-value
//! against the calibration's scores and the earlier feedback, and the calibration's test
//! martingale bets on it, all in one transaction per calibration.

use super::calibrations::CalibrationId;
use super::{Store, StoreError, parse_json, to_json};
use crate::agent::monitor::{Martingale, p_value};

/// One realized return for a prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct Feedback {
    pub prediction_id: String,
    pub realized_return: f64,
    /// Its score |G - V| / max(sigma, 1e-6) against the prediction's V and sigma.
    pub score: f64,
    /// The uniform draw that smooths the p-value's ties, from the feedback's own numbers, so
    /// that the same feedback gives the same monitor.
    pub tie_break: f64,
    /// Inside the interval at the job's alpha.
    pub covered: bool,
}

/// A calibration's monitor as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    pub calibration_id: CalibrationId,
    /// Feedback taken.
    pub n: i64,
    /// Of which inside their interval at the job's alpha.
    pub covered: i64,
    pub martingale: Martingale,
    /// The feedback count at which the martingale first crossed the alarm level.
    pub alarm_at: Option<i64>,
    pub updated_at: String,
}

/// What a batch of feedback did to one calibration's monitor.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackTaken {
    pub accepted: usize,
    /// Prediction ids that had feedback already: not counted again.
    pub duplicates: usize,
    pub monitor: Monitor,
}

impl Store {
    /// Takes feedback for predictions served from calibration `id`, whose calibration scores
    /// are `calibration` (sorted ascending), in their order. A prediction id that has feedback
    /// already is skipped, so that a retried batch counts once. The monitor's row is locked
    /// for the transaction (PostgreSQL), so that two batches at once rank against each other.
    pub async fn record_feedback(
        &self,
        id: CalibrationId,
        calibration: &[f64],
        feedback: &[Feedback],
    ) -> Result<FeedbackTaken, StoreError> {
        let mut tx = self.write_transaction().await?;
        sqlx::query(concat!(
            "INSERT INTO monitors (calibration_id, n, covered, martingale, updated_at) \
             VALUES ($1, 0, 0, $2, ",
            now!(),
            ") ON CONFLICT (calibration_id) DO NOTHING"
        ))
        .bind(id)
        .bind(to_json(&Martingale::default())?)
        .execute(&mut *tx)
        .await?;
        let lock = if self.dialect == super::Dialect::Postgres {
            "SELECT n, covered, martingale, alarm_at FROM monitors WHERE calibration_id = $1 \
             FOR UPDATE"
        } else {
            "SELECT n, covered, martingale, alarm_at FROM monitors WHERE calibration_id = $1"
        };
        let (mut n, mut covered, martingale, mut alarm_at): (i64, i64, String, Option<i64>) =
            sqlx::query_as(lock).bind(id).fetch_one(&mut *tx).await?;
        let mut martingale: Martingale = parse_json(&martingale, "a monitor's martingale")?;
        let (mut accepted, mut duplicates) = (0, 0);
        for item in feedback {
            let seen: Option<i64> =
                sqlx::query_scalar("SELECT 1 FROM feedback WHERE prediction_id = $1")
                    .bind(&item.prediction_id)
                    .fetch_optional(&mut *tx)
                    .await?;
            if seen.is_some() {
                duplicates += 1;
                continue;
            }
            let s = item.score;
            let (greater, equal): (i64, i64) = sqlx::query_as(
                "SELECT COALESCE(SUM(CASE WHEN score > $2 THEN 1 ELSE 0 END), 0), \
                 COALESCE(SUM(CASE WHEN score = $2 THEN 1 ELSE 0 END), 0) \
                 FROM feedback WHERE calibration_id = $1 AND score >= $2",
            )
            .bind(id)
            .bind(s)
            .fetch_one(&mut *tx)
            .await?;
            let below = calibration.partition_point(|&c| c < s);
            let not_above = calibration.partition_point(|&c| c <= s);
            let greater = greater as usize + (calibration.len() - not_above);
            let equal = equal as usize + (not_above - below);
            let bag = calibration.len() + n as usize;
            let p = p_value(greater, equal, bag, item.tie_break);
            martingale.update(p);
            n += 1;
            covered += i64::from(item.covered);
            if alarm_at.is_none() && martingale.alarms() {
                alarm_at = Some(n);
            }
            sqlx::query(concat!(
                "INSERT INTO feedback (prediction_id, calibration_id, realized_return, score, \
                 p_value, covered, created_at) VALUES ($1, $2, $3, $4, $5, $6, ",
                now!(),
                ")"
            ))
            .bind(&item.prediction_id)
            .bind(id)
            .bind(item.realized_return)
            .bind(s)
            .bind(p)
            .bind(i64::from(item.covered))
            .execute(&mut *tx)
            .await?;
            accepted += 1;
        }
        let updated_at: String = sqlx::query_scalar(concat!(
            "UPDATE monitors SET n = $2, martingale = $3, alarm_at = $4, covered = $5, \
             updated_at = ",
            now!(),
            " WHERE calibration_id = $1 RETURNING updated_at"
        ))
        .bind(id)
        .bind(n)
        .bind(to_json(&martingale)?)
        .bind(alarm_at)
        .bind(covered)
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(FeedbackTaken {
            accepted,
            duplicates,
            monitor: Monitor {
                calibration_id: id,
                n,
                covered,
                martingale,
                alarm_at,
                updated_at,
            },
        })
    }

    /// The monitor of a calibration, None before its first feedback.
    pub async fn monitor(&self, id: CalibrationId) -> Result<Option<Monitor>, StoreError> {
        let row: Option<(i64, i64, String, Option<i64>, String)> = sqlx::query_as(
            "SELECT n, covered, martingale, alarm_at, updated_at FROM monitors \
             WHERE calibration_id = $1",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(|(n, covered, martingale, alarm_at, updated_at)| {
            Ok(Monitor {
                calibration_id: id,
                n,
                covered,
                martingale: parse_json(&martingale, "a monitor's martingale")?,
                alarm_at,
                updated_at,
            })
        })
        .transpose()
    }

    /// The alpha of the job a calibration certifies (its coverage is read there).
    pub async fn calibration_alpha(&self, id: CalibrationId) -> Result<f64, StoreError> {
        let config: Option<String> = sqlx::query_scalar(
            "SELECT j.config FROM calibrations c JOIN jobs j ON j.id = c.job_id WHERE c.id = $1",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        let config =
            config.ok_or_else(|| StoreError::Corrupt(format!("calibration {id} has no job")))?;
        Ok(parse_json::<crate::agent::config::TrainConfig>(&config, "a job's config")?.alpha)
    }
}
