//! `/jobs/{id}/calibrations`: certified calibrations of a job's checkpoints (agent::certify).
//! Every job certifies its final checkpoint before it succeeds; these routes certify any stored
//! checkpoint on demand (a queued task the workers run) and list what was certified.

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery, Problem, responses};
use super::lookup::{check_alpha, find_job};
use crate::agent::certify::{CertifiedLevel, CertifiedPolicy, CertifyOptions};
use crate::agent::config::TrainConfig;
use crate::agent::mondrian::Groups;
use crate::agent::score::ScoreChoice;
use crate::store::calibrations::{CalibrationRecord, RequestedCalibration};
use crate::store::jobs::JobId;

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(request_calibration, list_calibrations))
}

/// What to certify; every field is optional.
#[derive(Debug, Default, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRequest {
    /// Checkpoint number; the job's latest when omitted.
    #[schema(minimum = 1)]
    pub checkpoint: Option<i64>,
    /// Calibration episodes M_cal, 1 to 100000 (default: the job's `certify_episodes`, or
    /// 1000 when the job skipped its own certification).
    #[schema(minimum = 1, maximum = 100000)]
    pub episodes: Option<usize>,
    /// Test episodes M_test, 0 to 100000 (default: the job's `certify_test_episodes`).
    #[schema(minimum = 0, maximum = 100000)]
    pub test_episodes: Option<usize>,
    /// Seed of the episodes (default: the job's seed).
    // Every u64: not int64's range, which utoipa's format would state.
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// The policy to certify (default `sampled`): `greedy` certifies the interval of the
    /// deterministic action `/predict` returns.
    pub policy: Option<CertifiedPolicy>,
    /// A Mondrian certification: `{"by": "sigma", "bins": K}` gives each of K equal-count
    /// bins of sigma(s) its own q-hat, so that the coverage holds within each bin (not only
    /// on average over them); `/predict` then names each state's group. The bin edges come
    /// from the first fifth of the calibration episodes, the q-hats from the rest.
    pub groups: Option<Groups>,
    /// The conformal score to serve (default `sigma`, the paper's |G - V| / sigma(s)):
    /// `constant` serves |G - V|, a width the same everywhere; `refit` |G - V| / (a + b
    /// sigma(s)), a and b fitted on the first third of the calibration episodes; `auto` the
    /// narrowest of the three, chosen on that third. The rest calibrate, and
    /// `certification.score` reports each one's width.
    pub score: Option<ScoreChoice>,
}

/// Certify a checkpoint of a job.
///
/// Queues a certified calibration of the checkpoint: with the checkpoint frozen, `episodes`
/// episodes from fresh seeds, one state drawn uniformly per episode among its steps inside the
/// time limit, scored |G - V| / max(sigma, 1e-6) against its discounted return-to-go G;
/// q-hat is the ceil((1 - alpha)(n + 1))-th smallest score; `test_episodes` more measure the
/// coverage. A request with the options of a calibration already queued, running or
/// succeeded returns that one (200) instead of a second.
#[utoipa::path(
    post, path = "/jobs/{id}/calibrations", tag = "jobs", operation_id = "request_calibration",
    params(("id" = i64, Path, description = "Job id")),
    request_body = CalibrationRequest,
    responses(
        (status = 202, description = "The calibration was queued", body = CalibrationRecord),
        (status = 200, description = "The same calibration was asked for before", body = CalibrationRecord),
        (status = 400, description = "Malformed JSON, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::JobOrCheckpointNotFound,
        responses::NoCheckpointYet,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 429, description = "Too many calibrations queued", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Episodes or groups out of range, episodes beyond the server's --max-job-steps, or the job's gamma cannot be certified", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn request_calibration(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
    ApiJson(request): ApiJson<CalibrationRequest>,
) -> Result<Response, ApiError> {
    let job = find_job(&state, id).await?;
    let options = certify_options(&state, &job.config, &request)?;
    // The latest checkpoint exists by definition; an asked-for one is looked up.
    let n = match request.checkpoint {
        Some(n) => {
            if !state.store.has_checkpoint(id, n).await? {
                return Err(ApiError::NotFound(format!(
                    "job {id} has no checkpoint {n}"
                )));
            }
            n
        }
        None => state.store.latest_checkpoint_n(id).await?.ok_or_else(|| {
            ApiError::Conflict(format!(
                "job {id} has no checkpoint yet; the first one is taken at its first evaluation"
            ))
        })?,
    };
    queue_calibration(&state, id, n, &options).await
}

/// The certification a request asks of a job, checked against the server's limits.
pub(super) fn certify_options(
    state: &AppState,
    config: &TrainConfig,
    request: &CalibrationRequest,
) -> Result<CertifyOptions, ApiError> {
    let options = CertifyOptions {
        groups: request.groups,
        score: request.score.unwrap_or_default(),
        ..CertifyOptions::asked(
            config,
            request.episodes,
            request.test_episodes,
            request.seed,
            request.policy,
        )
    };
    options.validate().map_err(ApiError::Unprocessable)?;
    if options.groups.is_some() && !config.uncertainty_head {
        return Err(ApiError::Unprocessable(
            "groups: the groups are bins of sigma(s), and this run has no uncertainty head \
             (sigma = 1 for every state)"
                .into(),
        ));
    }
    crate::agent::config::horizon(config.gamma).map_err(ApiError::Unprocessable)?;
    // One certification of one policy: what the limits weigh.
    let asked = TrainConfig {
        certify_episodes: options.episodes,
        certify_test_episodes: options.test_episodes,
        certify_greedy: false,
        ..config.clone()
    };
    state
        .config
        .limits
        .check(&asked)
        .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    Ok(options)
}

/// Queues a certification of checkpoint `n` of job `id`: 202 with the new calibration, or 200
/// with the one of the same options asked before.
pub(super) async fn queue_calibration(
    state: &AppState,
    id: JobId,
    n: i64,
    options: &CertifyOptions,
) -> Result<Response, ApiError> {
    let RequestedCalibration { record, created } = state
        .store
        .request_calibration(id, n, options, state.config.max_queued)
        .await?;
    if created {
        state.control.ring();
    }
    let status = if created {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    Ok((status, axum::Json(record)).into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CalibrationsQuery {
    /// Read every succeeded certification at this miscoverage rate too, in (0, 1)
    /// (`certification` is always at the job's alpha).
    #[param(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub alpha: Option<f64>,
}

/// A calibration, with its certification read at the asked alpha when one was asked.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct CalibrationView {
    #[serde(flatten)]
    pub record: CalibrationRecord,
    /// The certification at the query's `alpha` (succeeded calibrations, when asked).
    pub at_alpha: Option<CertifiedLevel>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct CalibrationList {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// Newest first.
    pub calibrations: Vec<CalibrationView>,
}

/// The certified calibrations of a job, newest first.
#[utoipa::path(
    get, path = "/jobs/{id}/calibrations", tag = "jobs", operation_id = "list_calibrations",
    params(("id" = i64, Path, description = "Job id"), CalibrationsQuery),
    responses(
        (status = 200, description = "The calibrations", body = CalibrationList),
        responses::BadQueryOrPathId,
        responses::Unauthorized,
        responses::JobNotFound,
        (status = 422, description = "alpha outside (0, 1)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_calibrations(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
    ApiQuery(query): ApiQuery<CalibrationsQuery>,
) -> Result<axum::Json<CalibrationList>, ApiError> {
    find_job(&state, id).await?;
    if let Some(alpha) = query.alpha {
        check_alpha(alpha)?;
    }
    let mut calibrations = Vec::new();
    for record in state.store.calibrations(id).await? {
        let at_alpha = match (query.alpha, record.certification.is_some()) {
            (Some(alpha), true) => state
                .store
                .certification(record.id)
                .await?
                .map(|c| c.served().certification.level(alpha)),
            _ => None,
        };
        calibrations.push(CalibrationView { record, at_alpha });
    }
    Ok(axum::Json(CalibrationList {
        job_id: id,
        calibrations,
    }))
}
