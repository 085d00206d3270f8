//! `POST /predict`: calibrated value intervals `[V(s) - q sigma(s), V(s) + q sigma(s)]` and the
//! policy's action for posted states, from a job's checkpoint (the latest by default).

use std::sync::Arc;

use axum::body::Body;
use axum::extract::State;
use axum::http::header::CONTENT_TYPE;
use axum::http::{HeaderName, HeaderValue};
use axum::response::Response;
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, Problem, responses};
use super::feedback::PredictionToken;
use super::lookup::{check_alpha, find_job};
use super::models::{describe_reference, parse_reference};
use super::predictor_cache::{certified, latest_checkpoint, model_version, predictor};
use crate::agent::certify::{CertifiedLevel, CertifiedPolicy};
use crate::agent::inference::{IntervalSource, Prediction};
use crate::agent::mondrian::{GroupLevel, MondrianQuantiles};
use crate::store::calibrations::CalibrationId;
use crate::store::jobs::JobId;
use crate::store::models::VersionSelector;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(predict))
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PredictRequest {
    /// The job whose checkpoint answers; or `model`, not both.
    #[schema(value_type = Option<i64>)]
    pub job_id: Option<JobId>,
    /// A named model (`POST /models`): `name` (its newest version), `name@alias` (e.g.
    /// `cartpole@champion`) or `name/3` (version 3); or `job_id`, not both.
    pub model: Option<String>,
    /// With `job_id`: the checkpoint number; the latest when omitted (so a running job serves
    /// its newest model). A model's version names its checkpoint itself.
    #[schema(minimum = 1)]
    pub checkpoint: Option<i64>,
    /// Observations, each as long as the env's observation space.
    #[schema(min_items = 1)]
    pub states: Vec<Vec<f64>>,
    /// Miscoverage rate in (0, 1) of the intervals, served exactly from the checkpoint's
    /// certified calibration (a 422 when it has none); the job's alpha when omitted.
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub alpha: Option<f64>,
    /// Several miscoverage rates at once (1 to 16, each in (0, 1)): every prediction then
    /// also has `intervals`, one per rate in this order, each served exactly from the
    /// certified calibration (a 422 without one). A rate below 1/(n + 1) gives an unbounded
    /// interval, said so, not an error.
    #[schema(min_items = 1, max_items = 16)]
    pub alphas: Option<Vec<f64>>,
    /// The policy the intervals are for (default `sampled`): `greedy` serves the checkpoint's
    /// certification of the deterministic `action` (`POST /jobs/{id}/calibrations` with
    /// `policy: greedy`); without one there is no interval (`calibration.kind: none`).
    pub policy: Option<CertifiedPolicy>,
}

#[derive(Debug, Serialize, ToSchema)]
pub struct PredictResponse {
    /// The model version that answered, when the request named a model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelServed>,
    /// The job whose checkpoint answered.
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// The policy the intervals are for.
    pub policy: CertifiedPolicy,
    /// The checkpoint that answered.
    pub checkpoint: i64,
    /// How the intervals were calibrated.
    #[schema(value_type = CalibrationUsed)]
    pub calibration: Arc<Rendered<CalibrationUsed>>,
    /// One prediction per posted state, in order.
    pub predictions: Vec<Prediction>,
    /// With `alphas`: the certified level of each (its q-hat, None when unbounded, and its
    /// test coverage), in their order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<CalibrationUsed>>)]
    pub levels: Option<Vec<Arc<Rendered<CalibrationUsed>>>>,
}

/// A part of a response with its JSON written once: a certification's level at an alpha is the
/// same in every response that serves it, and writing its numbers took a fifth of a
/// single-state `/predict`'s own CPU time.
#[derive(Debug)]
pub struct Rendered<T> {
    value: T,
    json: Box<RawValue>,
}

impl<T: Serialize> Rendered<T> {
    pub fn new(value: T) -> Rendered<T> {
        // Numbers, strings and lists only: serde_json writes a non-finite number as null, and
        // nothing else in such a value can fail.
        let json = serde_json::value::to_raw_value(&value).expect("plain data serializes");
        Rendered { value, json }
    }
}

impl<T> std::ops::Deref for Rendered<T> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T> Serialize for Rendered<T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.json.serialize(serializer)
    }
}

/// The model version a reference resolved to.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
pub struct ModelServed {
    pub name: String,
    pub version: i64,
    /// The alias the request named, if it named one.
    pub alias: Option<String>,
}

/// The response header that names what answered, as an RFC 8941 dictionary:
/// `model="cartpole", version=3, job=12, checkpoint=5, calibration=7, policy=sampled` (model and
/// version when a model was asked, calibration when the intervals are certified), for a log or
/// a proxy that does not read bodies.
pub const SERVED_BY: HeaderName = HeaderName::from_static("served-by");

/// Which calibration built the intervals of a response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationKind {
    /// The checkpoint's certified calibration: split conformal on i.i.d. episodes of this
    /// frozen checkpoint, so P(G(s) in interval) >= 1 - alpha (and < 1 - alpha + 1/(n + 1))
    /// marginally over one state drawn uniformly per episode of its policy.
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
    #[schema(value_type = Option<i64>)]
    pub calibration_id: Option<CalibrationId>,
    /// Coverage measured on the certification's held-out test episodes, with its 95%
    /// Clopper-Pearson interval (certified only).
    pub test_coverage: Option<f64>,
    pub test_coverage_low: Option<f64>,
    pub test_coverage_high: Option<f64>,
    /// With probability 0.95 over the draw of the calibration episodes, the interval's
    /// coverage is at least this (certified only; see `CertifiedLevel`).
    pub coverage_at_95_confidence: Option<f64>,
    /// A Mondrian certification's groups at this alpha, each with its own q-hat, n and test
    /// coverage; a prediction's `group` names its own. `q_hat` is then None: no one q-hat
    /// builds every interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Vec<GroupLevel>>,
    /// At most what the certification's targets left out past their horizon (certified only;
    /// see `CertifiedLevel`): beside the interval's width, whether the cut matters.
    pub continuation_tail: Option<f64>,
}

impl CalibrationUsed {
    /// A level of the certified calibration `calibration_id`; with a Mondrian certification,
    /// its groups at this alpha in place of one q-hat.
    pub(super) fn certified(
        level: CertifiedLevel,
        calibration_id: CalibrationId,
        mondrian: Option<&MondrianQuantiles>,
    ) -> CalibrationUsed {
        CalibrationUsed {
            kind: CalibrationKind::Certified,
            alpha: level.alpha,
            q_hat: level.q_hat.filter(|_| mondrian.is_none()),
            n: Some(level.n),
            calibration_id: Some(calibration_id),
            test_coverage: level.test_coverage,
            test_coverage_low: level.test_coverage_low,
            test_coverage_high: level.test_coverage_high,
            coverage_at_95_confidence: level.coverage_at_95_confidence,
            continuation_tail: level.continuation_tail,
            groups: mondrian.map(|m| m.levels(level.alpha)),
        }
    }

    /// The training window's q-hat, or no interval (kind `none`) without one.
    fn online(alpha: f64, q_hat: Option<f64>, n: Option<usize>) -> CalibrationUsed {
        CalibrationUsed {
            kind: if q_hat.is_some() {
                CalibrationKind::Online
            } else {
                CalibrationKind::None
            },
            alpha,
            q_hat,
            n,
            calibration_id: None,
            test_coverage: None,
            test_coverage_low: None,
            test_coverage_high: None,
            coverage_at_95_confidence: None,
            continuation_tail: None,
            groups: None,
        }
    }
}

/// Most levels one request may ask for at once.
const MAX_LEVELS: usize = 16;

/// Multiply-adds a request may take on its async thread (about a millisecond).
const INLINE_WORK: u64 = 1 << 20;

/// Value intervals and actions for states.
///
/// From a job's checkpoint (`job_id`, `checkpoint`) or a named model's version (`model`:
/// `name`, `name@alias`, `name/3`); the response and its `Served-By` header name the model,
/// version, job, checkpoint and calibration that answered.
///
/// For each state: `value` V(s), `sigma` sigma(s), the interval `lower`/`upper`, the
/// deterministic `action` and the policy's `distribution`. The interval is for G(s), the
/// discounted return-to-go of an episode continued from s with actions sampled from
/// `distribution` (Gaussian samples clipped to the action bounds), not cut by the time limit.
/// `calibration` says how it was calibrated: `certified` (the checkpoint's certified
/// calibration: P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode of
/// the policy), `online`
/// (the training window's q-hat: no guarantee) or `none`. Works on running and finished jobs.
#[utoipa::path(
    post, path = "/predict", tag = "predict", operation_id = "predict",
    request_body = PredictRequest,
    responses(
        (status = 200, description = "One prediction per state", body = PredictResponse),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such job, checkpoint, model or model version", body = Problem, content_type = "application/problem+json"),
        responses::NoCheckpointYet,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "Neither or both of job_id and model, a malformed model reference, a state of the wrong length or with a non-finite value, too many states (by count or by the model's size), or an alpha out of (0, 1) or without a certified calibration", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn predict(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PredictRequest>,
) -> Result<Response, ApiError> {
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
    if let Some(alphas) = &request.alphas {
        if !(1..=MAX_LEVELS).contains(&alphas.len()) {
            return Err(ApiError::Unprocessable(format!(
                "alphas holds {} rates; allowed: 1 to {MAX_LEVELS}",
                alphas.len()
            )));
        }
        for &alpha in alphas {
            check_alpha(alpha)?;
        }
    }
    let Answering { id, n, model } = answering(&state, &request).await?;
    let predictor = predictor(&state, id, n).await?;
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
    let policy = request.policy.unwrap_or_default();
    let certified = certified(&state, id, n, policy).await?;
    let source = predictor
        .interval_source(
            certified.as_deref().map(|c| |alpha| c.level(alpha)),
            request.alpha,
            policy,
        )
        .map_err(|e| uncertified(e.0, policy))?;
    let calibration = match source {
        IntervalSource::Certified(level) => level,
        IntervalSource::Online { alpha, q_hat, n } => {
            Arc::new(Rendered::new(CalibrationUsed::online(alpha, q_hat, n)))
        }
    };
    // Every asked level from the same certification (the one of the intervals above).
    let levels: Option<Vec<_>> = match (&request.alphas, &certified) {
        (None, _) => None,
        (Some(alphas), Some(c)) => Some(alphas.iter().map(|&alpha| c.level(alpha)).collect()),
        (Some(alphas), None) => return Err(uncertified(alphas[0], policy)),
    };
    // A Mondrian or constant-score certification sizes each interval itself, below.
    let by_state = certified.as_deref().filter(|c| c.by_state());
    let q = calibration.q_hat.filter(|_| by_state.is_none());
    // A small forward (the presets' models: tens of microseconds) is cheaper inline than a
    // thread hop; a large one would stall every request on this async thread, /health too.
    let mut predictions = if work <= INLINE_WORK {
        predictor.predict(&request.states, q)
    } else {
        let states = request.states;
        tokio::task::spawn_blocking(move || predictor.predict(&states, q))
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?
    }
    .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    for prediction in &mut predictions {
        let sigma = certified
            .as_deref()
            .map_or(prediction.interval_sigma(), |c| {
                c.scale(prediction.interval_sigma())
            });
        let q_at = |alpha: f64, pooled: Option<f64>| match by_state {
            Some(c) => c.q_for(sigma, alpha),
            None => pooled,
        };
        if let Some(c) = by_state {
            prediction.group = c.mondrian().map(|m| m.group_of(sigma));
            prediction.set_interval(q_at(calibration.alpha, None), sigma);
        }
        if let Some(levels) = &levels {
            let qs: Vec<(f64, Option<f64>)> = levels
                .iter()
                .map(|l| (l.alpha, q_at(l.alpha, l.q_hat)))
                .collect();
            prediction.add_levels(&qs, sigma);
        }
        if let (CalibrationKind::Certified, Some(calibration)) =
            (calibration.kind, calibration.calibration_id)
        {
            prediction.prediction_id = Some(
                PredictionToken {
                    calibration,
                    value: prediction.value,
                    sigma,
                    nonce: rand::random(),
                }
                .encode(),
            );
        }
    }
    let served_by = served_by(model.as_ref(), id, n, calibration.calibration_id, policy)?;
    let response = PredictResponse {
        model,
        job_id: id,
        policy,
        checkpoint: n,
        calibration,
        predictions,
        levels,
    };
    // axum's Json starts at 128 bytes and grows by copies; a prediction takes about 500.
    let mut body = Vec::with_capacity(512 * (1 + response.predictions.len()));
    serde_json::to_writer(&mut body, &response).map_err(|e| ApiError::Internal(e.to_string()))?;
    // Headers set directly: a body's and a header tuple's IntoResponse parse the header name
    // and set a content type that is then replaced.
    let mut answer = Response::new(Body::from(body));
    let headers = answer.headers_mut();
    headers.insert(CONTENT_TYPE, HeaderValue::from_static("application/json"));
    headers.insert(SERVED_BY, served_by);
    Ok(answer)
}

/// An alpha asked of a checkpoint without a certification of the policy.
fn uncertified(alpha: f64, policy: CertifiedPolicy) -> ApiError {
    ApiError::Unprocessable(format!(
        "alpha {alpha} can be served only from a certified calibration, and this checkpoint has \
         none of the {policy} policy yet; certify it with POST /jobs/{{id}}/calibrations",
    ))
}

/// The checkpoint a request is answered from, and the model version it was asked by.
struct Answering {
    id: JobId,
    n: i64,
    model: Option<ModelServed>,
}

async fn answering(state: &AppState, request: &PredictRequest) -> Result<Answering, ApiError> {
    match (request.job_id, &request.model) {
        (Some(id), None) => {
            let n = match request.checkpoint {
                Some(n) => n,
                None => match latest_checkpoint(state, id).await? {
                    Some(n) => n,
                    None => {
                        // Looked up only to tell a missing job from one without checkpoints.
                        find_job(state, id).await?;
                        return Err(ApiError::Conflict(format!(
                            "job {id} has no checkpoint yet; the first one is taken at its \
                             first evaluation"
                        )));
                    }
                },
            };
            Ok(Answering { id, n, model: None })
        }
        (None, Some(reference)) => {
            if request.checkpoint.is_some() {
                return Err(ApiError::Unprocessable(
                    "checkpoint goes with job_id: a model's version names its checkpoint".into(),
                ));
            }
            let (name, selector) = parse_reference(reference)?;
            let alias = match &selector {
                VersionSelector::Alias(alias) => Some(alias.clone()),
                _ => None,
            };
            let Some(version) = model_version(state, name.clone(), selector.clone()).await? else {
                return Err(ApiError::NotFound(format!(
                    "{} does not exist (GET /models/{name} lists its versions and aliases)",
                    describe_reference(&name, &selector)
                )));
            };
            Ok(Answering {
                id: version.job_id,
                n: version.checkpoint_n,
                model: Some(ModelServed {
                    name,
                    version: version.version,
                    alias,
                }),
            })
        }
        (Some(_), Some(_)) => Err(ApiError::Unprocessable(
            "give job_id or model, not both".into(),
        )),
        (None, None) => Err(ApiError::Unprocessable(
            "give job_id (a job's checkpoint) or model (a named model's version)".into(),
        )),
    }
}

/// The `Served-By` header's value ([`SERVED_BY`]). A model name is letters, digits, `.`, `_`
/// and `-`: a valid quoted string as it is. Written with itoa, not `write!`: the formatting
/// machinery was most of this header's cost on every response.
fn served_by(
    model: Option<&ModelServed>,
    job: JobId,
    checkpoint: i64,
    calibration: Option<CalibrationId>,
    policy: CertifiedPolicy,
) -> Result<HeaderValue, ApiError> {
    let mut digits = itoa::Buffer::new();
    // Room for the longest model name: no reallocation on the way.
    let mut value = String::with_capacity(192);
    if let Some(model) = model {
        value.push_str("model=\"");
        value.push_str(&model.name);
        value.push_str("\", version=");
        value.push_str(digits.format(model.version));
        value.push_str(", ");
    }
    value.push_str("job=");
    value.push_str(digits.format(job.0));
    value.push_str(", checkpoint=");
    value.push_str(digits.format(checkpoint));
    if let Some(calibration) = calibration {
        value.push_str(", calibration=");
        value.push_str(digits.format(calibration.0));
    }
    value.push_str(", policy=");
    value.push_str(policy.as_str());
    HeaderValue::try_from(value).map_err(|e| ApiError::Internal(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rendered part is written as its value would be, in whatever holds it (a non-finite
    /// number as null, as serde_json writes one).
    #[test]
    fn a_rendered_part_writes_what_its_value_would() {
        #[derive(Serialize)]
        struct Holder<T> {
            calibration: T,
            levels: Vec<T>,
        }
        let used = CalibrationUsed::online(0.1, Some(f64::INFINITY), Some(30));
        let plain = serde_json::to_string(&Holder {
            calibration: &used,
            levels: vec![&used, &used],
        })
        .unwrap();
        assert!(plain.contains(r#""q_hat":null"#), "{plain}");
        let rendered = Arc::new(Rendered::new(used));
        let written = serde_json::to_string(&Holder {
            calibration: rendered.clone(),
            levels: vec![rendered.clone(), rendered],
        })
        .unwrap();
        assert_eq!(written, plain);
    }
}
