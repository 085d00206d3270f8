//! `POST /predictions/feedback`: realized returns for served predictions, which monitor the
//! certified calibration that served them (agent::monitor): its live coverage and a conformal
//! test martingale that raises an alarm once the world no longer looks like the certified one.
//!
//! A prediction id carries what its feedback is scored with (the calibration, V(s) and
//! sigma(s), bit for bit) and a random part that makes it unique, so that /predict writes
//! nothing per request and a feedback posted twice counts once. It is checksummed against
//! truncation and typos, not signed: whoever may post feedback can already post any return.

use std::collections::BTreeMap;

use axum::extract::State;
use base64::Engine;
use base64::engine::general_purpose::URL_SAFE_NO_PAD;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, Problem, responses};
use super::predictor_cache::certification;
use crate::agent::certify::clopper_pearson;
use crate::agent::conformal;
use crate::agent::monitor::{ALARM_LEVEL, uniform_from};
use crate::store::calibrations::CalibrationId;
use crate::store::monitoring::{Feedback, Monitor};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(post_feedback))
}

/// What a prediction id holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PredictionToken {
    pub(super) calibration: CalibrationId,
    pub(super) value: f64,
    /// sigma(s), 1 for a run without an uncertainty head (as its certification scores).
    pub(super) sigma: f64,
    pub(super) nonce: u64,
}

/// The token format's first byte.
const TOKEN_VERSION: u8 = 1;
const TOKEN_BYTES: usize = 1 + 4 * 8 + 4;

impl PredictionToken {
    pub(super) fn encode(&self) -> String {
        let mut bytes = Vec::with_capacity(TOKEN_BYTES);
        bytes.push(TOKEN_VERSION);
        bytes.extend_from_slice(&self.calibration.0.to_le_bytes());
        bytes.extend_from_slice(&self.value.to_le_bytes());
        bytes.extend_from_slice(&self.sigma.to_le_bytes());
        bytes.extend_from_slice(&self.nonce.to_le_bytes());
        let check = crc32fast::hash(&bytes);
        bytes.extend_from_slice(&check.to_le_bytes());
        URL_SAFE_NO_PAD.encode(bytes)
    }

    /// The uniform draw that smooths a p-value's ties: of the prediction's own random part
    /// and its return, so that two predictions' draws are independent (as the smoothed
    /// p-values need, even for equal states and returns) and the same feedback replayed draws
    /// the same.
    fn tie_break(&self, realized_return: f64) -> f64 {
        let mut bytes = Vec::with_capacity(32);
        for word in [
            self.calibration.0.to_le_bytes(),
            self.nonce.to_le_bytes(),
            self.sigma.to_le_bytes(),
            realized_return.to_le_bytes(),
        ] {
            bytes.extend_from_slice(&word);
        }
        uniform_from(&bytes)
    }

    pub(super) fn decode(id: &str) -> Option<PredictionToken> {
        let bytes = URL_SAFE_NO_PAD.decode(id).ok()?;
        if bytes.len() != TOKEN_BYTES || bytes[0] != TOKEN_VERSION {
            return None;
        }
        let (body, check) = bytes.split_at(TOKEN_BYTES - 4);
        if crc32fast::hash(body).to_le_bytes() != check {
            return None;
        }
        let word = |i: usize| -> [u8; 8] { body[1 + 8 * i..9 + 8 * i].try_into().unwrap() };
        Some(PredictionToken {
            calibration: CalibrationId(i64::from_le_bytes(word(0))),
            value: f64::from_le_bytes(word(1)),
            sigma: f64::from_le_bytes(word(2)),
            nonce: u64::from_le_bytes(word(3)),
        })
    }
}

/// Most feedback items in one request.
const MAX_FEEDBACK: usize = 1000;

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FeedbackRequest {
    /// 1 to 1000 realized returns.
    #[schema(min_items = 1, max_items = 1000)]
    pub feedback: Vec<FeedbackItem>,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FeedbackItem {
    /// A prediction's `prediction_id` (given with certified intervals).
    pub prediction_id: String,
    /// The discounted return-to-go G(s) realized from the predicted state, under the policy the
    /// interval is for, as the certification measures it (continued past the time limit).
    pub realized_return: f64,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct FeedbackAnswer {
    /// Feedback taken.
    pub accepted: usize,
    /// Feedback for predictions that had it already: not counted twice.
    pub duplicates: usize,
    /// The monitor of each calibration the feedback was for, after it.
    pub monitors: Vec<Monitoring>,
}

/// How a certified calibration holds in use: the coverage of the realized returns that were
/// fed back, and the conformal test martingale over their scores.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
pub struct Monitoring {
    #[schema(value_type = i64)]
    pub calibration_id: CalibrationId,
    /// Realized returns taken.
    pub n: i64,
    /// The level the coverage is read at (the job's alpha).
    pub alpha: f64,
    /// The share of realized returns inside the interval at `alpha`, with its 95%
    /// Clopper-Pearson interval; None before the first feedback.
    pub coverage: Option<f64>,
    pub coverage_low: Option<f64>,
    pub coverage_high: Option<f64>,
    /// The test martingale's value: 1 at the start, of mean 1 while the realized returns are
    /// exchangeable with the certification's. It reaches `alarm_level` with probability at
    /// most 1 / alarm_level, however long it runs.
    pub martingale: f64,
    pub alarm_level: f64,
    /// The martingale has reached `alarm_level`: exchangeability with the certification is
    /// rejected at level 1 / alarm_level, and the guarantee no longer stands. Certify again
    /// (`POST /models/{name}/recalibrate`) on the world as it is now.
    pub alarm: bool,
    /// The feedback count at which the alarm was raised.
    pub alarm_at: Option<i64>,
    pub updated_at: Option<String>,
}

/// The monitoring of a calibration whose coverage is counted at `alpha` (None: before its
/// first feedback).
pub(super) fn monitoring(id: CalibrationId, alpha: f64, monitor: Option<Monitor>) -> Monitoring {
    let (n, within) = match &monitor {
        Some(m) if m.n > 0 => (m.n, Some(m.covered)),
        _ => (0, None),
    };
    let bounds = within.and_then(|k| clopper_pearson(k as usize, n as usize, 0.05));
    Monitoring {
        calibration_id: id,
        n,
        alpha,
        coverage: within.map(|k| k as f64 / n as f64),
        coverage_low: bounds.map(|b| b.0),
        coverage_high: bounds.map(|b| b.1),
        martingale: monitor.as_ref().map_or(1.0, |m| m.martingale.value()),
        alarm_level: ALARM_LEVEL,
        alarm: monitor.as_ref().is_some_and(|m| m.alarm_at.is_some()),
        alarm_at: monitor.as_ref().and_then(|m| m.alarm_at),
        updated_at: monitor.map(|m| m.updated_at),
    }
}

/// Feed back realized returns.
///
/// For predictions with certified intervals (those with a `prediction_id`): each realized
/// return G(s) is scored |G - V| / max(sigma, 1e-6) as the certification scores, and the
/// certification's monitor takes it: the live coverage, and a conformal test martingale whose
/// alarm says the world no longer looks like the certified one. The certification drew one
/// state uniformly per episode: feedback for every state of each trajectory weighs long
/// episodes more, which is itself a difference the martingale may see. Each calibration's
/// feedback in a batch is taken in one transaction, and a prediction's feedback posted again
/// counts once, so a batch that failed part way is safe to post again whole.
#[utoipa::path(
    post, path = "/predictions/feedback", tag = "predict", operation_id = "post_feedback",
    request_body = FeedbackRequest,
    responses(
        (status = 200, description = "The feedback was taken", body = FeedbackAnswer),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "A prediction's calibration no longer exists (its job or checkpoint was deleted)", body = Problem, content_type = "application/problem+json"),
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "No or too many items, a malformed prediction id, a non-finite return, or an unknown field", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn post_feedback(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<FeedbackRequest>,
) -> Result<axum::Json<FeedbackAnswer>, ApiError> {
    if !(1..=MAX_FEEDBACK).contains(&request.feedback.len()) {
        return Err(ApiError::Unprocessable(format!(
            "feedback holds {} items; allowed: 1 to {MAX_FEEDBACK}",
            request.feedback.len()
        )));
    }
    // By calibration, each in the order posted.
    let mut by_calibration: BTreeMap<CalibrationId, Vec<(PredictionToken, FeedbackItem)>> =
        BTreeMap::new();
    for (i, item) in request.feedback.into_iter().enumerate() {
        let token = PredictionToken::decode(&item.prediction_id).ok_or_else(|| {
            ApiError::Unprocessable(format!(
                "feedback[{i}].prediction_id '{}' is not one /predict gave",
                item.prediction_id
            ))
        })?;
        if !item.realized_return.is_finite() {
            return Err(ApiError::Unprocessable(format!(
                "feedback[{i}].realized_return must be finite"
            )));
        }
        by_calibration
            .entry(token.calibration)
            .or_default()
            .push((token, item));
    }
    let gone = |id: CalibrationId| {
        ApiError::NotFound(format!(
            "calibration {id} no longer exists: its job or checkpoint was deleted"
        ))
    };
    // Every calibration is looked up before any feedback is taken: one that is gone refuses
    // the batch whole (the cached scores may outlive it; its job is asked for).
    let mut certified = Vec::with_capacity(by_calibration.len());
    for &id in by_calibration.keys() {
        let alpha = state
            .store
            .calibration_alpha(id)
            .await?
            .ok_or_else(|| gone(id))?;
        let found = certification(&state, id).await?.ok_or_else(|| gone(id))?;
        certified.push((found, alpha));
    }
    let (mut accepted, mut duplicates, mut monitors) = (0, 0, Vec::new());
    for ((id, items), (certified, alpha)) in by_calibration.into_iter().zip(certified) {
        let feedback: Vec<Feedback> = items
            .into_iter()
            .map(|(token, item)| {
                let score = conformal::score(token.value, item.realized_return, token.sigma);
                Feedback {
                    score,
                    tie_break: token.tie_break(item.realized_return),
                    covered: certified
                        .q_for(token.sigma, alpha)
                        .is_none_or(|q| score <= q),
                    prediction_id: item.prediction_id,
                    realized_return: item.realized_return,
                }
            })
            .collect();
        // Every calibration state ranks a feedback score, whatever its group: all are
        // exchangeable with a new state.
        let taken = state
            .store
            .record_feedback(id, certified.scores(), &feedback)
            .await?
            .ok_or_else(|| gone(id))?;
        accepted += taken.accepted;
        duplicates += taken.duplicates;
        monitors.push(monitoring(id, alpha, Some(taken.monitor)));
    }
    Ok(axum::Json(FeedbackAnswer {
        accepted,
        duplicates,
        monitors,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prediction_id_reads_back_and_a_damaged_one_does_not() {
        let token = PredictionToken {
            calibration: CalibrationId(42),
            value: -123.456,
            sigma: 0.1 + 0.2,
            nonce: u64::MAX - 7,
        };
        let id = token.encode();
        assert_eq!(PredictionToken::decode(&id), Some(token));
        assert!(id.len() < 64, "{id}");
        let mut damaged = id.clone().into_bytes();
        damaged[10] = if damaged[10] == b'A' { b'B' } else { b'A' };
        assert_eq!(
            PredictionToken::decode(&String::from_utf8(damaged).unwrap()),
            None
        );
        assert_eq!(PredictionToken::decode(&id[..id.len() - 1]), None);
        assert_eq!(PredictionToken::decode("not an id"), None);
    }
}
