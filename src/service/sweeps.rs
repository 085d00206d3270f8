//! `/sweeps`: one job body run over a grid or random draws of parameters and a list of seeds,
//! every configuration on the same seeds; its progress, each configuration's aggregate over
//! seeds with its interval, and two configurations compared seed by seed.

use std::time::Duration;

use axum::extract::State;
use axum::extract::ws::WebSocketUpgrade;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery, Problem, responses};
use super::lookup::{ensure_env_known, page};
use super::socket::{Followed, Stream, capped};
use crate::experiments::sweep::{
    Comparison, ConfigSummary, FamilyComparison, Metric, RunOutcome, SweepSpec, compare,
    compare_with, summarize,
};
use crate::store::calibrations::CertificationSummary;
use crate::store::jobs::JobId;
use crate::store::jobs::JobRecord;
use crate::store::sweeps::{SweepDelete, SweepId, SweepRecord};
use crate::store::{JobStatus, Page};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_sweep, list_sweeps))
        .routes(routes!(get_sweep, delete_sweep))
        .routes(routes!(cancel_sweep))
        .routes(routes!(sweep_summary))
        .routes(routes!(compare_configs))
        .routes(routes!(compare_with_baseline))
}

/// The long-lived route, outside the request time limit.
pub fn stream_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(stream_sweep))
}

/// Where a sweep is: `queued` until one of its jobs starts, `running` until all have ended,
/// then `succeeded` (every job did), `failed` (one failed) or `cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SweepStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

/// A sweep: its spec, status and progress.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Sweep {
    #[schema(value_type = i64)]
    pub id: SweepId,
    pub name: String,
    pub status: SweepStatus,
    pub spec: SweepSpec,
    pub progress: SweepProgress,
    pub cancel_requested: bool,
    pub created_at: String,
}

/// A sweep's jobs by status.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepProgress {
    pub configs: i64,
    pub jobs: i64,
    pub queued: i64,
    pub running: i64,
    pub succeeded: i64,
    pub failed: i64,
    /// Cancelled jobs, those that successive halving stopped included.
    pub cancelled: i64,
    /// Of the cancelled, the jobs of configurations that successive halving cut.
    pub stopped_early: i64,
    /// Ended jobs over all, in [0, 1].
    pub fraction: f64,
}

impl Sweep {
    fn new(record: SweepRecord) -> Result<Sweep, ApiError> {
        let spec = serde_json::from_str(&record.spec)
            .map_err(|e| ApiError::Internal(format!("sweep {}: its spec: {e}", record.id)))?;
        let jobs = record.jobs;
        let status = if jobs.ended() < jobs.total() {
            if jobs.queued == jobs.total() && !record.cancel_requested {
                SweepStatus::Queued
            } else {
                SweepStatus::Running
            }
        } else if jobs.failed > 0 {
            SweepStatus::Failed
        } else if record.cancel_requested || jobs.cancelled > jobs.stopped_early {
            SweepStatus::Cancelled
        } else {
            SweepStatus::Succeeded
        };
        Ok(Sweep {
            id: record.id,
            name: record.name,
            status,
            spec,
            progress: SweepProgress {
                configs: record.configs,
                jobs: jobs.total(),
                queued: jobs.queued,
                running: jobs.running,
                succeeded: jobs.succeeded,
                failed: jobs.failed,
                cancelled: jobs.cancelled,
                stopped_early: jobs.stopped_early,
                fraction: jobs.ended() as f64 / jobs.total().max(1) as f64,
            },
            cancel_requested: record.cancel_requested,
            created_at: record.created_at,
        })
    }
}

/// A sweep with its configurations and their jobs.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepDetail {
    #[serde(flatten)]
    pub sweep: Sweep,
    pub configs: Vec<SweepConfig>,
}

/// One configuration of a sweep: the parameters' values it takes and its jobs, one per seed.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepConfig {
    /// Its index, as `compare` takes it.
    pub index: usize,
    /// The values of the spec's parameters in this configuration.
    #[schema(value_type = Object)]
    pub parameters: serde_json::Map<String, serde_json::Value>,
    pub jobs: Vec<SweepRun>,
}

/// One job of a sweep.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepRun {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    #[schema(format = "uint64")]
    pub seed: u64,
    pub status: JobStatus,
    /// The last evaluation's mean return, once it has finished.
    pub final_reward: Option<f64>,
}

/// Start a sweep: every configuration of `parameters` (a grid, or `configs` random draws)
/// on every seed, each run an ordinary job (`GET /jobs/{id}`) queued at once.
///
/// `base` is a job body (`POST /jobs`) without `seed`; each parameter is a field of it, with
/// `values` (a grid takes each) or a `min`/`max` range on a `linear` or `log` scale (random
/// only). `max_concurrency` caps how many of its jobs train at once.
#[utoipa::path(
    post, path = "/sweeps", tag = "sweeps", operation_id = "create_sweep",
    request_body = SweepSpec,
    responses(
        (status = 201, description = "The sweep's jobs are queued", body = Sweep,
         headers(("Location" = String, description = "URL of the new sweep"))),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "An unknown field, an empty grid, a bad range or seed list, more than 1000 jobs, or a job that would be refused by POST /jobs (its ranges, the server's limits)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Its jobs do not fit in the queue", body = Problem, content_type = "application/problem+json"),
        (status = 507, description = "The database is full", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_sweep(
    State(state): State<AppState>,
    ApiJson(spec): ApiJson<SweepSpec>,
) -> Result<Response, ApiError> {
    let planned = spec
        .expand()
        .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    let mut configs = Vec::with_capacity(planned.len());
    for (index, config) in planned.iter().enumerate() {
        let mut runs = Vec::with_capacity(config.jobs.len());
        for (seed, body) in &config.jobs {
            let refused = |e: String| {
                ApiError::Unprocessable(format!(
                    "configuration {index} ({:?}), seed {seed}: {e}",
                    config.parameters
                ))
            };
            if let Some(env) = &body.env {
                ensure_env_known(&state, env).await?;
            }
            let resolved = body.resolve().map_err(|e| refused(e.to_string()))?;
            state
                .config
                .limits
                .check(&resolved)
                .map_err(|e| refused(e.to_string()))?;
            runs.push(resolved);
        }
        configs.push(runs);
    }
    let text = serde_json::to_string(&spec).map_err(|e| ApiError::Internal(e.to_string()))?;
    let id = state
        .store
        .create_sweep(
            &spec.name,
            &text,
            &configs,
            spec.max_concurrency,
            state.config.max_queued,
        )
        .await?;
    state.control.ring();
    let sweep = find_sweep(&state, id).await?;
    let mut response = (StatusCode::CREATED, axum::Json(sweep)).into_response();
    if let Ok(location) = HeaderValue::from_str(&format!("/sweeps/{id}")) {
        response.headers_mut().insert(header::LOCATION, location);
    }
    Ok(response)
}

async fn find_sweep(state: &AppState, id: SweepId) -> Result<Sweep, ApiError> {
    let record = state
        .store
        .sweep(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("sweep {id} does not exist")))?;
    Sweep::new(record)
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct SweepListQuery {
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Page size, 1 to 200 (default 50).
    #[param(minimum = 1, maximum = 200)]
    pub limit: Option<i64>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepList {
    pub sweeps: Vec<Sweep>,
    /// Pass as `cursor` for the next page; None on the last page.
    pub next_cursor: Option<String>,
}

/// List sweeps, newest first.
#[utoipa::path(
    get, path = "/sweeps", tag = "sweeps", operation_id = "list_sweeps",
    params(SweepListQuery),
    responses(
        (status = 200, description = "One page of sweeps", body = SweepList),
        (status = 400, description = "A bad cursor or limit", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
    )
)]
pub async fn list_sweeps(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<SweepListQuery>,
) -> Result<axum::Json<SweepList>, ApiError> {
    let (limit, before) = page(query.limit, query.cursor.as_deref())?;
    let Page { items, more } = state.store.list_sweeps(before.map(SweepId), limit).await?;
    let next_cursor = more
        .then(|| items.last().map(|s| s.id.to_string()))
        .flatten();
    Ok(axum::Json(SweepList {
        sweeps: items
            .into_iter()
            .map(Sweep::new)
            .collect::<Result<_, _>>()?,
        next_cursor,
    }))
}

/// The configurations of a sweep as its spec expands them, with their stored jobs.
async fn configs_of(state: &AppState, sweep: &Sweep) -> Result<Vec<SweepConfig>, ApiError> {
    let planned = sweep
        .spec
        .expand()
        .map_err(|e| ApiError::Internal(format!("sweep {}: {e}", sweep.id)))?;
    let jobs = state.store.sweep_jobs(sweep.id).await?;
    Ok(planned
        .into_iter()
        .enumerate()
        .map(|(index, config)| SweepConfig {
            index,
            parameters: config.parameters,
            jobs: jobs
                .iter()
                .filter(|job| job.sweep_config == Some(index as i64))
                .map(|job| SweepRun {
                    job_id: job.id,
                    seed: job.config.seed,
                    status: job.status,
                    final_reward: job.result.as_ref().map(|r| r.final_reward),
                })
                .collect(),
        })
        .collect())
}

/// Get a sweep: its status, progress, and each configuration with its jobs.
#[utoipa::path(
    get, path = "/sweeps/{id}", tag = "sweeps", operation_id = "get_sweep",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 200, description = "The sweep", body = SweepDetail),
        responses::BadPathId,
        responses::Unauthorized,
        responses::SweepNotFound,
    )
)]
pub async fn get_sweep(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
) -> Result<axum::Json<SweepDetail>, ApiError> {
    let sweep = find_sweep(&state, id).await?;
    let configs = configs_of(&state, &sweep).await?;
    Ok(axum::Json(SweepDetail { sweep, configs }))
}

/// Cancel a sweep: none of its queued jobs starts, and its running ones stop as a cancelled
/// job does (each keeps what it stored).
#[utoipa::path(
    post, path = "/sweeps/{id}/cancel", tag = "sweeps", operation_id = "cancel_sweep",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 202, description = "The sweep is being stopped", body = Sweep),
        responses::BadPathId,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::SweepNotFound,
        (status = 409, description = "The sweep has already ended", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel_sweep(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
) -> Result<Response, ApiError> {
    let sweep = find_sweep(&state, id).await?;
    if sweep.progress.queued + sweep.progress.running == 0 {
        return Err(ApiError::Conflict(format!(
            "sweep {id} has already ended ({})",
            serde_json::to_value(sweep.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        )));
    }
    let running = state
        .store
        .cancel_sweep(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("sweep {id} does not exist")))?;
    for job in running {
        state.control.cancel(job);
    }
    Ok((
        StatusCode::ACCEPTED,
        axum::Json(find_sweep(&state, id).await?),
    )
        .into_response())
}

/// Delete an ended sweep with all its jobs and everything stored of them.
#[utoipa::path(
    delete, path = "/sweeps/{id}", tag = "sweeps", operation_id = "delete_sweep",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 204, description = "The sweep and its jobs are deleted"),
        responses::BadPathId,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::SweepNotFound,
        (status = 409, description = "Some of its jobs have not ended, or a calibration of one is pending", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_sweep(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
) -> Result<StatusCode, ApiError> {
    match state.store.delete_sweep(id).await? {
        None => Err(ApiError::NotFound(format!("sweep {id} does not exist"))),
        Some(SweepDelete::NotEnded) => Err(ApiError::Conflict(format!(
            "sweep {id} has jobs queued or running: cancel it (POST /sweeps/{id}/cancel) and \
             delete it once they have ended"
        ))),
        Some(SweepDelete::CalibrationPending) => Err(ApiError::Conflict(format!(
            "a calibration of a job of sweep {id} is queued or running: delete the sweep once \
             it has ended"
        ))),
        Some(SweepDelete::HeldByModels(held)) => Err(ApiError::Conflict(format!(
            "jobs of sweep {id} serve {}: delete those versions \
             (DELETE /models/{{name}}/versions/{{version}}) first",
            super::models::held_versions(&held)
        ))),
        Some(SweepDelete::Deleted(jobs)) => {
            for job in jobs {
                state.notifier.close(job);
            }
            Ok(StatusCode::NO_CONTENT)
        }
    }
}

/// The statistics' view of a finished job: its final reward, its last three evaluations, its
/// coverages and its certified interval width (from `certified`, its certification).
async fn outcome(
    state: &AppState,
    job: &JobRecord,
    certified: Option<&CertificationSummary>,
) -> Result<Option<RunOutcome>, ApiError> {
    let Some(result) = job
        .result
        .as_ref()
        .filter(|_| job.status == JobStatus::Succeeded)
    else {
        return Ok(None);
    };
    let mut evaluations = Vec::new();
    let mut since = 0;
    loop {
        let Page { items, more } = state.store.metrics_page(job.id, since, 10_000).await?;
        since = items.last().map_or(since, |p| p.step);
        evaluations.extend(items.iter().filter_map(|p| p.eval_reward_mean));
        if !more {
            break;
        }
    }
    let last = &evaluations[evaluations.len().saturating_sub(3)..];
    let last3 = if last.is_empty() {
        result.final_reward
    } else {
        last.iter().sum::<f64>() / last.len() as f64
    };
    Ok(Some(RunOutcome {
        seed: job.config.seed,
        final_reward: result.final_reward,
        last3,
        coverage_online: result.coverage_online,
        coverage_certified: certified.and_then(|c| c.level.test_coverage),
        interval_width: certified.and_then(|c| c.level.median_width),
    }))
}

/// The finished runs of each configuration of `sweep`.
async fn outcomes(state: &AppState, sweep: &Sweep) -> Result<Vec<Vec<RunOutcome>>, ApiError> {
    let jobs = state.store.sweep_jobs(sweep.id).await?;
    let ids: Vec<JobId> = jobs.iter().map(|j| j.id).collect();
    let certifications = state.store.latest_certifications(&ids).await?;
    let mut runs = vec![Vec::new(); sweep.progress.configs as usize];
    for job in &jobs {
        let certified = certifications
            .iter()
            .find(|c| c.job_id == job.id)
            .and_then(|c| c.certification.as_ref());
        if let Some(outcome) = outcome(state, job, certified).await?
            && let Some(config) = job.sweep_config.and_then(|c| runs.get_mut(c as usize))
        {
            config.push(outcome);
        }
    }
    Ok(runs)
}

/// Each configuration's aggregate over the seeds it finished.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepSummary {
    #[schema(value_type = i64)]
    pub sweep_id: SweepId,
    pub configs: Vec<ConfigSummaryEntry>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct ConfigSummaryEntry {
    pub index: usize,
    #[schema(value_type = Object)]
    pub parameters: serde_json::Map<String, serde_json::Value>,
    #[serde(flatten)]
    pub summary: ConfigSummary,
    /// Its successive halving so far (a sweep with `early_stopping`): each rung decided
    /// while it ran, its mean evaluation reward over seeds there and whether it went on.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rungs: Vec<RungOutcome>,
    /// The rung, as a fraction of `total_steps`, at which it was cut (its unfinished jobs
    /// cancelled); absent while it goes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped_at: Option<f64>,
}

/// A configuration at one rung of a sweep's successive halving.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct RungOutcome {
    /// The rung, as a fraction of `total_steps`.
    pub at: f64,
    /// Its mean evaluation reward over seeds at the rung (each run's first evaluation at or
    /// after it); absent when no seed reached it.
    pub score: Option<f64>,
    pub kept: bool,
}

/// A sweep's summary: per configuration, over the seeds it finished, the final reward's
/// n, mean, std, median and IQM with its 95% stratified-bootstrap interval (50,000
/// resamples), the mean of the last 3 evaluations, the online and certified coverage and the
/// certified interval width. Works while the sweep runs (on what has finished).
#[utoipa::path(
    get, path = "/sweeps/{id}/summary", tag = "sweeps", operation_id = "sweep_summary",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 200, description = "The summary", body = SweepSummary),
        responses::BadPathId,
        responses::Unauthorized,
        responses::SweepNotFound,
    )
)]
pub async fn sweep_summary(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
) -> Result<axum::Json<SweepSummary>, ApiError> {
    let sweep = find_sweep(&state, id).await?;
    let planned = sweep
        .spec
        .expand()
        .map_err(|e| ApiError::Internal(format!("sweep {id}: {e}")))?;
    let runs = outcomes(&state, &sweep).await?;
    let decisions = state.store.rung_decisions(id).await?;
    let rungs = sweep
        .spec
        .early_stopping
        .as_ref()
        .map_or(&[][..], |e| e.rungs.as_slice());
    // 50,000 resamples per configuration: off the async threads.
    let summaries =
        tokio::task::spawn_blocking(move || runs.iter().map(|r| summarize(r)).collect::<Vec<_>>())
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(axum::Json(SweepSummary {
        sweep_id: id,
        configs: planned
            .into_iter()
            .zip(summaries)
            .enumerate()
            .map(|(index, (config, summary))| {
                let mine: Vec<RungOutcome> = decisions
                    .iter()
                    .filter(|d| d.config == index)
                    .filter_map(|d| {
                        Some(RungOutcome {
                            at: *rungs.get(d.rung)?,
                            score: d.score,
                            kept: d.kept,
                        })
                    })
                    .collect();
                ConfigSummaryEntry {
                    index,
                    parameters: config.parameters,
                    summary,
                    stopped_at: mine.iter().find(|r| !r.kept).map(|r| r.at),
                    rungs: mine,
                }
            })
            .collect(),
    }))
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct CompareQuery {
    /// The baseline configuration's index.
    pub a: usize,
    /// The configuration compared with it.
    pub b: usize,
    /// `final_reward` (default) or `last3`.
    pub metric: Option<Metric>,
}

/// Configuration `b` against configuration `a` of a sweep, on the seeds both finished: the
/// mean difference b - a with its 95% t-interval and the paired t-test, and the probability
/// that a run of b beats a run of a (Agarwal et al. 2021) with its bootstrap interval.
#[utoipa::path(
    get, path = "/sweeps/{id}/compare", tag = "sweeps", operation_id = "compare_configs",
    params(("id" = i64, Path, description = "Sweep id"), CompareQuery),
    responses(
        (status = 200, description = "The comparison", body = Comparison),
        (status = 400, description = "A bad query, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::SweepNotFound,
        (status = 422, description = "a or b is not a configuration of the sweep", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn compare_configs(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
    ApiQuery(query): ApiQuery<CompareQuery>,
) -> Result<axum::Json<Comparison>, ApiError> {
    let runs = outcomes(&state, &find_sweep(&state, id).await?).await?;
    for index in [query.a, query.b] {
        known_config(&runs, id, index)?;
    }
    let metric = query.metric.unwrap_or_default();
    let comparison =
        tokio::task::spawn_blocking(move || compare(&runs[query.a], &runs[query.b], metric))
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(axum::Json(comparison))
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct BaselineQuery {
    /// The configuration every other one is compared with.
    pub baseline: usize,
    /// `final_reward` (default) or `last3`.
    pub metric: Option<Metric>,
}

/// Every other configuration against a baseline, paired by seed.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct BaselineComparisons {
    pub baseline: usize,
    pub comparisons: Vec<FamilyComparison>,
}

/// Every configuration of a sweep against one baseline at once: each as `compare` gives it,
/// with its p-value also adjusted by Holm's method over the family, since several comparisons
/// made at once would otherwise find a difference by chance more often than each p says.
#[utoipa::path(
    get, path = "/sweeps/{id}/comparisons", tag = "sweeps", operation_id = "compare_with_baseline",
    params(("id" = i64, Path, description = "Sweep id"), BaselineQuery),
    responses(
        (status = 200, description = "The comparisons", body = BaselineComparisons),
        (status = 400, description = "A bad query, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::SweepNotFound,
        (status = 422, description = "baseline is not a configuration of the sweep", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn compare_with_baseline(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
    ApiQuery(query): ApiQuery<BaselineQuery>,
) -> Result<axum::Json<BaselineComparisons>, ApiError> {
    let runs = outcomes(&state, &find_sweep(&state, id).await?).await?;
    let baseline = query.baseline;
    known_config(&runs, id, baseline)?;
    let metric = query.metric.unwrap_or_default();
    let comparisons = tokio::task::spawn_blocking(move || compare_with(&runs, baseline, metric))
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    Ok(axum::Json(BaselineComparisons {
        baseline,
        comparisons,
    }))
}

/// A configuration index the client named, or the 422 that says which exist.
fn known_config(runs: &[Vec<RunOutcome>], id: SweepId, index: usize) -> Result<(), ApiError> {
    if index < runs.len() {
        return Ok(());
    }
    Err(ApiError::Unprocessable(format!(
        "configuration {index} is not one of sweep {id}'s (0 to {})",
        runs.len().saturating_sub(1)
    )))
}

/// How often a sweep's stream reads its progress.
const SWEEP_POLL: Duration = Duration::from_secs(1);

/// Follow a sweep's progress over a WebSocket.
///
/// Each message is the sweep as `GET /sweeps/{id}` shows it without its configurations
/// (schema `Sweep`: status and progress), sent on connect and whenever it changes (read every
/// second); the stream closes after the message that shows the sweep ended. With an API token,
/// send it as the `Authorization` header or as `?token=`. Bounded as the job stream is (pings,
/// idle and send timeouts, 256 streams in all and 32 per sweep).
#[utoipa::path(
    get, path = "/sweeps/{id}/stream", tag = "sweeps", operation_id = "stream_sweep",
    params(
        ("id" = i64, Path, description = "Sweep id"),
        ("token" = Option<String>, Query, description = "The API token, for clients that cannot set headers"),
    ),
    responses(
        (status = 101, description = "Switching to the WebSocket protocol; messages follow the Sweep schema"),
        (status = 400, description = "Not a WebSocket upgrade request, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::SweepNotFound,
        (status = 429, description = "Too many streams open, in all or of this sweep", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn stream_sweep(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<SweepId>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = upgrade
        .map_err(|e| ApiError::BadRequest(format!("{e}: connect with a WebSocket client")))?;
    find_sweep(&state, id).await?;
    let limits = state.config.stream_limits;
    let slot = state.streams.take(Followed::Sweep(id), &limits)?;
    Ok(
        capped(upgrade, &limits).on_upgrade(move |socket| async move {
            let mut stream = Stream::new(socket, limits);
            if let Err(e) = follow_sweep(&state, id, &mut stream).await {
                tracing::debug!("stream of sweep {id} ended: {e}");
            }
            drop(slot);
        }),
    )
}

/// Sends the sweep whenever it changed, until it has ended.
async fn follow_sweep(state: &AppState, id: SweepId, stream: &mut Stream) -> Result<(), String> {
    stream
        .follow_polled(
            SWEEP_POLL,
            || find_sweep(state, id),
            |sweep: &Sweep| sweep.progress.queued + sweep.progress.running == 0,
        )
        .await
}
