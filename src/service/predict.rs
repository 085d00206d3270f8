//! `POST /predict`: calibrated value intervals `[V(s) - q sigma(s), V(s) + q sigma(s)]` and the
//! policy's action for posted states, from a job's checkpoint (the latest by default).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::State;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::calibrations::check_alpha;
use super::error::{ApiError, ApiJson, Problem, responses};
use super::jobs::find_job;
use crate::agent::Checkpoint;
use crate::agent::certify::{Certification, CertifiedQuantiles};
use crate::agent::inference::{Prediction, Predictor};
use crate::store::JobId;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(predict))
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PredictRequest {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// Checkpoint number; the latest when omitted (so a running job serves its newest model).
    pub checkpoint: Option<i64>,
    /// Observations, each as long as the env's observation space.
    pub states: Vec<Vec<f64>>,
    /// Miscoverage rate in (0, 1) of the intervals, served exactly from the checkpoint's
    /// certified calibration (a 422 when it has none); the job's alpha when omitted.
    pub alpha: Option<f64>,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct PredictResponse {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// The checkpoint that answered.
    pub checkpoint: i64,
    /// How the intervals were calibrated.
    pub calibration: CalibrationUsed,
    /// One prediction per posted state, in order.
    pub predictions: Vec<Prediction>,
}

/// Which calibration built the intervals of a response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationKind {
    /// The checkpoint's certified calibration: split conformal on i.i.d. episodes of this
    /// frozen checkpoint, so P(G(s) in interval) >= 1 - alpha (and < 1 - alpha + 1/(n + 1))
    /// marginally over the states its policy visits.
    Certified,
    /// The training window's q-hat (eq. 4-5) on lambda-returns of a policy that kept changing:
    /// a diagnostic of training, with no guarantee for this checkpoint.
    Online,
    /// No interval: a run without an uncertainty head or calibration, not certified (yet).
    None,
}

/// The calibration behind a response's intervals.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, ToSchema)]
pub struct CalibrationUsed {
    pub kind: CalibrationKind,
    /// The miscoverage rate the intervals target (coverage 1 - alpha).
    pub alpha: f64,
    /// The conformal quantile of the intervals; None without (finite) intervals.
    pub q_hat: Option<f64>,
    /// Calibration points: certified episodes, or the training window's tuples.
    pub n: Option<usize>,
    /// The certified calibration (`GET /jobs/{id}/calibrations`).
    pub calibration_id: Option<i64>,
    /// Coverage measured on the certification's held-out test episodes, with its 95%
    /// Clopper-Pearson interval (certified only).
    pub test_coverage: Option<f64>,
    pub test_coverage_low: Option<f64>,
    pub test_coverage_high: Option<f64>,
}

/// Values believed for at most [`LATEST_TTL`] after they were read from the store.
type Fresh<K, V> = Mutex<HashMap<K, (V, Instant)>>;

/// A certified calibration ready to serve any alpha.
struct Certified {
    id: i64,
    quantiles: CertifiedQuantiles,
}

/// Decoded checkpoints by (job, checkpoint), kept so that a request rarely decodes one, as
/// many as fit in a byte budget (a 4096-wide model holds hundreds of MB, a preset's tens of
/// KB), evicted by quick_cache's S3-FIFO-like policy.
/// Also which checkpoint is a job's latest and which certification a checkpoint has, each
/// believed for at most [`LATEST_TTL`], so that a stream of predictions does not query the
/// store each time (a running job takes a new checkpoint at each evaluation only, seconds
/// apart; a certification takes seconds).
pub struct PredictorCache {
    predictors: quick_cache::sync::Cache<(JobId, i64), Arc<Predictor>, PredictorBytes>,
    latest: Fresh<JobId, i64>,
    certified: Fresh<(JobId, i64), Arc<Certified>>,
    /// Entries of the certified map (each holds every drawn state of its certification).
    capacity: usize,
}

/// A predictor's weight in the cache: its bytes.
#[derive(Clone)]
struct PredictorBytes;

impl quick_cache::Weighter<(JobId, i64), Arc<Predictor>> for PredictorBytes {
    fn weight(&self, _key: &(JobId, i64), predictor: &Arc<Predictor>) -> u64 {
        predictor.memory_bytes().max(1)
    }
}

/// Multiply-adds a request may take on its async thread (about a millisecond).
const INLINE_WORK: u64 = 1 << 20;

/// How long "the latest checkpoint of job j is n" is believed without asking the store.
const LATEST_TTL: Duration = Duration::from_millis(250);

/// A map of `(value, when)` entries past `limit` entries drops the stale ones.
fn remember<K: std::hash::Hash + Eq, V>(map: &Fresh<K, V>, limit: usize, key: K, value: V) {
    let mut map = map.lock().unwrap_or_else(|e| e.into_inner());
    if map.len() >= limit {
        map.retain(|_, (_, at)| at.elapsed() < LATEST_TTL);
    }
    map.insert(key, (value, Instant::now()));
}

fn fresh<K: std::hash::Hash + Eq, V: Clone>(map: &Fresh<K, V>, key: &K) -> Option<V> {
    let map = map.lock().unwrap_or_else(|e| e.into_inner());
    map.get(key)
        .filter(|(_, at)| at.elapsed() < LATEST_TTL)
        .map(|(v, _)| v.clone())
}

impl PredictorCache {
    /// A cache of at most `max_bytes` of predictors, and `capacity` certifications.
    pub fn new(max_bytes: u64, capacity: usize) -> PredictorCache {
        PredictorCache {
            predictors: quick_cache::sync::Cache::with_weighter(
                capacity,
                max_bytes,
                PredictorBytes,
            ),
            latest: Mutex::new(HashMap::new()),
            certified: Mutex::new(HashMap::new()),
            capacity,
        }
    }

    /// Bytes of the predictors held now.
    pub fn bytes(&self) -> u64 {
        self.predictors.weight()
    }
}

/// The newest certified calibration of checkpoint `n` of a job, if any. Only a found one is
/// cached: a checkpoint without one is asked about again, so that a certification serves from
/// the moment it is stored.
async fn certified(
    state: &AppState,
    job_id: JobId,
    n: i64,
) -> Result<Option<Arc<Certified>>, ApiError> {
    let cache = &state.predictors;
    if let Some(known) = fresh(&cache.certified, &(job_id, n)) {
        return Ok(Some(known));
    }
    let Some(id) = state.store.certified_calibration_id(job_id, n).await? else {
        return Ok(None);
    };
    let previous = cache
        .certified
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(&(job_id, n))
        .map(|(c, _)| c.clone())
        .filter(|c| c.id == id);
    let current = match previous {
        Some(previous) => previous,
        None => {
            let Some(text) = state.store.certification_json(id).await? else {
                return Ok(None);
            };
            // Up to 200,000 drawn states to parse and sort: off the async threads.
            let quantiles = tokio::task::spawn_blocking(move || {
                serde_json::from_str::<Certification>(&text).map(|c| c.quantiles())
            })
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?
            .map_err(|e| ApiError::Internal(format!("calibration {id}: {e}")))?;
            Arc::new(Certified { id, quantiles })
        }
    };
    // As many as the predictors: each holds every drawn state of its certification.
    remember(
        &cache.certified,
        cache.capacity,
        (job_id, n),
        current.clone(),
    );
    Ok(Some(current))
}

/// The calibration a request is served with: the certified one when the checkpoint has one,
/// else the training window's q-hat (at the job's alpha only).
fn calibration_used(
    predictor: &Predictor,
    certified: Option<&Certified>,
    alpha: Option<f64>,
) -> Result<CalibrationUsed, ApiError> {
    if let Some(certified) = certified {
        let level = certified.quantiles.level(alpha.unwrap_or(predictor.alpha));
        return Ok(CalibrationUsed {
            kind: CalibrationKind::Certified,
            alpha: level.alpha,
            q_hat: level.q_hat,
            n: Some(level.n),
            calibration_id: Some(certified.id),
            test_coverage: level.test_coverage,
            test_coverage_low: level.test_coverage_low,
            test_coverage_high: level.test_coverage_high,
        });
    }
    if let Some(alpha) = alpha {
        return Err(ApiError::Unprocessable(format!(
            "alpha {alpha} can be served only from a certified calibration, and this checkpoint \
             has none yet; certify it with POST /jobs/{{id}}/calibrations"
        )));
    }
    let q_hat = predictor.online_q_hat;
    Ok(CalibrationUsed {
        kind: if q_hat.is_some() {
            CalibrationKind::Online
        } else {
            CalibrationKind::None
        },
        alpha: predictor.alpha,
        q_hat,
        n: predictor.online_n,
        calibration_id: None,
        test_coverage: None,
        test_coverage_low: None,
        test_coverage_high: None,
    })
}

/// Value intervals and actions for states.
///
/// For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
/// deterministic `action` and the policy's `distribution`. The interval is for G(s), the
/// discounted return-to-go of an episode continued from s with actions sampled from
/// `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
/// `calibration` says how it was calibrated: `certified` (the checkpoint's certified
/// calibration: P(G(s) in interval) >= 1 - alpha over the states the policy visits), `online`
/// (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.
#[utoipa::path(
    post, path = "/predict", tag = "predict", operation_id = "predict",
    request_body = PredictRequest,
    responses(
        (status = 200, description = "One prediction per state", body = PredictResponse),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::JobOrCheckpointNotFound,
        responses::NoCheckpointYet,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "A state of the wrong length or with a non-finite value, too many states (by count or by the model's size), or an alpha out of (0, 1) or without a certified calibration", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn predict(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PredictRequest>,
) -> Result<axum::Json<PredictResponse>, ApiError> {
    let max = state.config.max_predict_states;
    if request.states.is_empty() || request.states.len() > max {
        return Err(ApiError::Unprocessable(format!(
            "states holds {} states; allowed: 1 to {max}",
            request.states.len()
        )));
    }
    if let Some(alpha) = request.alpha {
        check_alpha(alpha)?;
    }
    let id = request.job_id;
    let n = match request
        .checkpoint
        .or_else(|| fresh(&state.predictors.latest, &id))
    {
        Some(n) => n,
        None => {
            // The job is looked up only to tell a missing job from one without checkpoints.
            let Some(n) = state.store.latest_checkpoint_n(id).await? else {
                find_job(&state, id).await?;
                return Err(ApiError::Conflict(format!(
                    "job {id} has no checkpoint yet; the first one is taken at its first evaluation"
                )));
            };
            let cache = &state.predictors;
            remember(&cache.latest, cache.capacity * 64, id, n);
            n
        }
    };
    let predictor = match state.predictors.predictors.get(&(id, n)) {
        Some(p) => p,
        None => {
            let Some(bytes) = state.store.checkpoint_data(id, n).await? else {
                find_job(&state, id).await?;
                return Err(ApiError::NotFound(format!(
                    "job {id} has no checkpoint {n}"
                )));
            };
            let unreadable =
                move |e| ApiError::Internal(format!("checkpoint {n} of job {id}: {e}"));
            let checkpoint = tokio::task::spawn_blocking(move || Checkpoint::from_bytes(&bytes))
                .await
                .map_err(|e| ApiError::Internal(e.to_string()))?
                .map_err(unreadable)?;
            // A remote env's spaces shape the networks: this process may not know it yet.
            super::envs::ensure_env_known(&state, &checkpoint.config().env).await?;
            let predictor =
                tokio::task::spawn_blocking(move || Predictor::from_checkpoint(&checkpoint))
                    .await
                    .map_err(|e| ApiError::Internal(e.to_string()))?
                    .map_err(unreadable)?;
            let predictor = Arc::new(predictor);
            // A predictor heavier than the whole budget is served but not kept.
            state
                .predictors
                .predictors
                .insert((id, n), predictor.clone());
            predictor
        }
    };
    let work = predictor.work(request.states.len());
    let max_work = state.config.max_predict_work;
    if work > max_work {
        return Err(ApiError::Unprocessable(format!(
            "states: {} states of this {}-parameter model are {work} multiply-adds; this server \
             does at most {max_work} per request: send fewer states",
            request.states.len(),
            predictor.work(1)
        )));
    }
    let certified = certified(&state, id, n).await?;
    let calibration = calibration_used(&predictor, certified.as_deref(), request.alpha)?;
    let q = calibration.q_hat;
    // A small forward (the presets' models: tens of microseconds) is cheaper inline than a
    // thread hop; a large one would stall every request on this async thread, /health too.
    let predictions = if work <= INLINE_WORK {
        predictor.predict(&request.states, q)
    } else {
        let states = request.states;
        tokio::task::spawn_blocking(move || predictor.predict(&states, q))
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?
    }
    .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    Ok(axum::Json(PredictResponse {
        job_id: id,
        checkpoint: n,
        calibration,
        predictions,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{ConfigOverrides, Trainer};

    fn predictor(hidden_dim: usize) -> Arc<Predictor> {
        let config = ConfigOverrides {
            env: Some("CartPole-v1".into()),
            hidden_dim: Some(hidden_dim),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let checkpoint = Trainer::new(config).unwrap().checkpoint().unwrap();
        Arc::new(Predictor::from_checkpoint(&checkpoint).unwrap())
    }

    #[test]
    fn the_cache_holds_predictors_up_to_its_bytes() {
        let small = predictor(64);
        let big = predictor(512);
        let budget = 3 * small.memory_bytes();
        assert!(big.memory_bytes() > budget);
        let cache = PredictorCache::new(budget, 16);
        for n in 0..10 {
            cache.predictors.insert((JobId(1), n), small.clone());
            assert!(cache.bytes() <= budget, "{} > {budget}", cache.bytes());
        }
        assert!(cache.predictors.len() <= 3);
        // One heavier than the whole budget is not kept.
        cache.predictors.insert((JobId(2), 1), big);
        assert!(cache.predictors.get(&(JobId(2), 1)).is_none());
        assert!(cache.bytes() <= budget);
    }
}
