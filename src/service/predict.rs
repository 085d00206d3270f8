//! `POST /predict`: calibrated value intervals `[V(s) - q sigma(s), V(s) + q sigma(s)]` and the
//! policy's action for posted states, from a job's checkpoint (the latest by default).

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::State;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, Problem};
use super::jobs::find_job;
use crate::agent::Checkpoint;
use crate::agent::inference::{Prediction, Predictor};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(predict))
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PredictRequest {
    pub job_id: i64,
    /// Checkpoint number; the latest when omitted (so a running job serves its newest model).
    pub checkpoint: Option<i64>,
    /// Observations, each as long as the env's observation space.
    pub states: Vec<Vec<f64>>,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct PredictResponse {
    pub job_id: i64,
    /// The checkpoint that answered.
    pub checkpoint: i64,
    /// One prediction per posted state, in order.
    pub predictions: Vec<Prediction>,
}

/// The loaded predictors by (job, checkpoint), and their keys oldest first for eviction.
type Loaded = (HashMap<(i64, i64), Arc<Predictor>>, VecDeque<(i64, i64)>);

/// Decoded checkpoints, kept so that a request never decodes one: the few most recently used.
/// Also which checkpoint is a job's latest, for at most [`LATEST_TTL`], so that a stream of
/// predictions does not query the store each time (a running job takes a new checkpoint at
/// each evaluation only, seconds apart).
pub struct PredictorCache {
    entries: Mutex<Loaded>,
    latest: Mutex<HashMap<i64, (i64, Instant)>>,
    capacity: usize,
}

/// How long "the latest checkpoint of job j is n" is believed without asking the store.
const LATEST_TTL: Duration = Duration::from_millis(250);

impl PredictorCache {
    pub fn new(capacity: usize) -> PredictorCache {
        PredictorCache {
            entries: Mutex::new((HashMap::new(), VecDeque::new())),
            latest: Mutex::new(HashMap::new()),
            capacity,
        }
    }

    fn fresh_latest(&self, job_id: i64) -> Option<i64> {
        let latest = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        latest
            .get(&job_id)
            .filter(|(_, at)| at.elapsed() < LATEST_TTL)
            .map(|(n, _)| *n)
    }

    fn remember_latest(&self, job_id: i64, n: i64) {
        let mut latest = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        if latest.len() >= self.capacity * 64 {
            latest.retain(|_, (_, at)| at.elapsed() < LATEST_TTL);
        }
        latest.insert(job_id, (n, Instant::now()));
    }

    fn get(&self, key: (i64, i64)) -> Option<Arc<Predictor>> {
        let mut guard = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        let (map, order) = &mut *guard;
        let found = map.get(&key).cloned();
        if found.is_some() {
            order.retain(|k| *k != key);
            order.push_back(key);
        }
        found
    }

    fn insert(&self, key: (i64, i64), predictor: Arc<Predictor>) {
        let mut guard = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        let (map, order) = &mut *guard;
        if map.insert(key, predictor).is_none() {
            order.push_back(key);
        }
        while order.len() > self.capacity {
            if let Some(old) = order.pop_front() {
                map.remove(&old);
            }
        }
    }
}

/// Value intervals and actions for states.
///
/// For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper` at the
/// checkpoint's `q_hat` (targeting coverage 1 - `alpha`), the deterministic `action`, and the
/// action `probabilities` for a discrete env. Works on running and finished jobs.
#[utoipa::path(
    post, path = "/predict", tag = "predict", operation_id = "predict",
    request_body = PredictRequest,
    responses(
        (status = 200, description = "One prediction per state", body = PredictResponse),
        (status = 400, description = "Malformed JSON", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job or checkpoint", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job has no checkpoint yet", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "Body too large", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A state of the wrong length or with a non-finite value, or too many states", body = Problem, content_type = "application/problem+json"),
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
    let id = request.job_id;
    let n = match request
        .checkpoint
        .or_else(|| state.predictors.fresh_latest(id))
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
            state.predictors.remember_latest(id, n);
            n
        }
    };
    let predictor = match state.predictors.get((id, n)) {
        Some(p) => p,
        None => {
            let Some(bytes) = state.store.checkpoint_data(id, n).await? else {
                find_job(&state, id).await?;
                return Err(ApiError::NotFound(format!(
                    "job {id} has no checkpoint {n}"
                )));
            };
            let predictor = tokio::task::spawn_blocking(move || {
                Checkpoint::from_bytes(&bytes).and_then(|c| Predictor::from_checkpoint(&c))
            })
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?
            .map_err(|e| ApiError::Internal(format!("checkpoint {n} of job {id}: {e}")))?;
            let predictor = Arc::new(predictor);
            state.predictors.insert((id, n), predictor.clone());
            predictor
        }
    };
    // One small batched forward (tens of microseconds): cheaper inline than a thread hop.
    let predictions = predictor
        .predict(&request.states)
        .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    Ok(axum::Json(PredictResponse {
        job_id: id,
        checkpoint: n,
        predictions,
    }))
}
