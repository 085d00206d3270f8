//! Feedback on served predictions and the monitors of the calibrations that served them
//! (agent::monitor): each realized return is stored with its score and its conformal p-value
//! against the calibration's scores and the earlier feedback, and the calibration's test
//! martingale bets on it, all in one transaction per calibration.

use super::calibrations::CalibrationId;
use super::{Store, StoreError, parse_json, to_json};
use crate::agent::config::TrainConfig;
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
    /// are `calibration` (sorted ascending), in their order; None when the calibration is gone
    /// (its job or checkpoint was deleted). A prediction id that has feedback already is
    /// skipped, so that a retried batch counts once. The monitor's row is locked for the
    /// transaction (PostgreSQL), so that two batches at once rank against each other; the
    /// earlier feedback scores are read once per batch and each new one is ranked in memory.
    pub async fn record_feedback(
        &self,
        id: CalibrationId,
        calibration: &[f64],
        feedback: &[Feedback],
    ) -> Result<Option<FeedbackTaken>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let exists: Option<i64> =
            sqlx::query_scalar("SELECT 1 FROM calibrations WHERE id = $1 AND status = 'succeeded'")
                .bind(id)
                .fetch_optional(&mut *tx)
                .await?;
        if exists.is_none() {
            return Ok(None);
        }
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
        let mut earlier: Vec<f64> =
            sqlx::query_scalar("SELECT score FROM feedback WHERE calibration_id = $1")
                .bind(id)
                .fetch_all(&mut *tx)
                .await?;
        earlier.sort_by(f64::total_cmp);
        let (mut accepted, mut duplicates) = (0, 0);
        for item in feedback {
            let s = item.score;
            let rank = |sorted: &[f64]| {
                let below = sorted.partition_point(|&c| c < s);
                let not_above = sorted.partition_point(|&c| c <= s);
                (sorted.len() - not_above, not_above - below)
            };
            let (greater_c, equal_c) = rank(calibration);
            let (greater_f, equal_f) = rank(&earlier);
            let p = p_value(
                greater_c + greater_f,
                equal_c + equal_f,
                calibration.len() + earlier.len(),
                item.tie_break,
            );
            let inserted = sqlx::query(concat!(
                "INSERT INTO feedback (prediction_id, calibration_id, realized_return, score, \
                 p_value, covered, created_at) VALUES ($1, $2, $3, $4, $5, $6, ",
                now!(),
                ") ON CONFLICT (prediction_id) DO NOTHING"
            ))
            .bind(&item.prediction_id)
            .bind(id)
            .bind(item.realized_return)
            .bind(s)
            .bind(p)
            .bind(i64::from(item.covered))
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if inserted == 0 {
                duplicates += 1;
                continue;
            }
            martingale.update(p);
            n += 1;
            covered += i64::from(item.covered);
            if alarm_at.is_none() && martingale.alarms() {
                alarm_at = Some(n);
            }
            earlier.insert(earlier.partition_point(|&c| c < s), s);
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
        Ok(Some(FeedbackTaken {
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
        }))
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

    /// The alpha of the job a calibration certifies (its coverage is read there); None when
    /// the calibration is gone.
    pub async fn calibration_alpha(&self, id: CalibrationId) -> Result<Option<f64>, StoreError> {
        let config: Option<String> = sqlx::query_scalar(
            "SELECT j.config FROM calibrations c JOIN jobs j ON j.id = c.job_id WHERE c.id = $1",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        config
            .map(|c| Ok(parse_json::<TrainConfig>(&c, "a job's config")?.alpha))
            .transpose()
    }
}
