//! `/jobs`: create, list, inspect and cancel training jobs; their metrics and checkpoints.

use axum::extract::State;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery, Problem, responses};
use super::lookup::{ensure_env_known, find_job, page};
use crate::agent::config::{ConfigOverrides, TrainConfig};
use crate::agent::trainer::{MetricPoint, TrainResult};
use crate::env;
use crate::events::StreamMessage;
use crate::store::calibrations::CalibrationRecord;
use crate::store::jobs::{CancelOutcome, CreatedJob, DeleteOutcome, JobFilter, JobId, JobRecord};
use crate::store::metrics::CheckpointInfo;
use crate::store::sweeps::SweepId;
use crate::store::{JobStatus, Page};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_job, list_jobs))
        .routes(routes!(get_job, delete_job))
        .routes(routes!(cancel_job))
        .routes(routes!(get_metrics))
        .routes(routes!(list_checkpoints))
        .routes(routes!(download_checkpoint))
}

/// A job: its resolved configuration, state, progress and results.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Job {
    #[schema(value_type = i64)]
    pub id: JobId,
    pub status: JobStatus,
    pub env: String,
    pub algorithm: String,
    /// The full configuration the job trains with (the preset plus the posted fields).
    pub config: TrainConfig,
    pub progress: JobProgress,
    /// The latest metric point.
    pub latest_metrics: Option<MetricPoint>,
    /// The summary of a finished job (`final_reward` and the rest of `train --json`).
    pub result: Option<TrainResult>,
    /// Why a failed job failed.
    pub error: Option<String>,
    pub cancel_requested: bool,
    /// How many times a worker started the job (more than one after a restart).
    pub attempts: i64,
    /// How a resumed attempt continues the episodes: `exact` (a built-in env's state is in
    /// every checkpoint, so the run is the same as without the stop) or `fresh` (a remote env
    /// has no snapshot: the attempt starts new episodes, seeded from the job's seed and the
    /// step it resumes at).
    pub episode_resume: EpisodeResume,
    /// The worker that claimed the job's training last, as `host:pid/n` (its process and its
    /// number there; its own certification may run on another); None before any did.
    pub worker: Option<String>,
    /// The certified calibration `/predict` serves for the job's latest checkpoint: the
    /// newest succeeded one of that checkpoint (None while there is none).
    pub certification: Option<CalibrationRecord>,
    /// The sweep the job is a run of (`GET /sweeps/{id}`).
    #[schema(value_type = Option<i64>)]
    pub sweep_id: Option<SweepId>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
}

/// How a resumed job continues its episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeResume {
    Exact,
    Fresh,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct JobProgress {
    pub steps_done: u64,
    pub total_steps: u64,
    /// steps_done / total_steps, in [0, 1].
    pub fraction: f64,
    /// Estimated seconds left at the job's training speed (None until it has one).
    pub eta_seconds: Option<f64>,
}

impl Job {
    fn new(j: JobRecord, certification: Option<CalibrationRecord>) -> Job {
        let total = j.config.total_steps;
        let speed = (j.train_seconds > 0.0).then(|| j.steps_done as f64 / j.train_seconds);
        let eta = match j.status {
            JobStatus::Running | JobStatus::Queued => {
                speed.map(|s| total.saturating_sub(j.steps_done) as f64 / s)
            }
            _ => Some(0.0).filter(|_| j.status == JobStatus::Succeeded),
        };
        let episode_resume = if env::is_builtin(&j.config.env) {
            EpisodeResume::Exact
        } else {
            EpisodeResume::Fresh
        };
        Job {
            id: j.id,
            status: j.status,
            env: j.config.env.clone(),
            algorithm: j.config.algorithm.name().to_string(),
            progress: JobProgress {
                steps_done: j.steps_done,
                total_steps: total,
                fraction: (j.steps_done as f64 / total.max(1) as f64).min(1.0),
                eta_seconds: eta,
            },
            config: j.config,
            latest_metrics: j.latest_metrics,
            result: j.result,
            error: j.error,
            cancel_requested: j.cancel_requested,
            attempts: j.attempts,
            episode_resume,
            worker: j.worker,
            certification,
            sweep_id: j.sweep_id,
            created_at: j.created_at,
            started_at: j.started_at,
            finished_at: j.finished_at,
            updated_at: j.updated_at,
        }
    }
}

/// Create a training job.
///
/// Every field but `env` is optional and defaults to the paper's preset for the env
/// (Table 2); unknown fields are rejected. Send an `Idempotency-Key` header to make a retried
/// POST return the job the first one created instead of a second job.
#[utoipa::path(
    post, path = "/jobs", tag = "jobs", operation_id = "create_job",
    request_body = ConfigOverrides,
    params(("Idempotency-Key" = Option<String>, Header, description = "Makes retries safe: the same key and body return the same job")),
    responses(
        (status = 201, description = "The job was queued", body = Job,
         headers(("Location" = String, description = "URL of the new job"))),
        (status = 200, description = "A retry with a known Idempotency-Key: the job created before", body = Job),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "A field is unknown or out of range, or the job would exceed the server's limits (memory, env steps, updates)", body = Problem, content_type = "application/problem+json"),
        (status = 507, description = "The database is full (its disk, or the server's --max-database-bytes)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "Too many jobs queued", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_job(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(spec): ApiJson<ConfigOverrides>,
) -> Result<Response, ApiError> {
    if let Some(env) = &spec.env {
        ensure_env_known(&state, env).await?;
    }
    let config = spec
        .resolve()
        .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    // Before anything is stored or allocated: what the job would take of the machine.
    state
        .config
        .limits
        .check(&config)
        .map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    let key = match headers.get("idempotency-key") {
        Some(v) => Some(
            v.to_str()
                .ok()
                .filter(|k| !k.is_empty() && k.len() <= 255)
                .ok_or_else(|| {
                    ApiError::BadRequest(
                        "Idempotency-Key must be 1 to 255 visible ASCII characters".into(),
                    )
                })?,
        ),
        None => None,
    };
    // The canonical form of the request: the same fields give the same text, whatever the order.
    let canonical = serde_json::to_string(&spec).map_err(|e| ApiError::Internal(e.to_string()))?;
    let CreatedJob { job, created } = state
        .store
        .create_job(
            &config,
            key.map(|k| (k, canonical.as_str())),
            state.config.max_queued,
        )
        .await?;
    if created {
        state.control.ring();
    }
    let location = format!("/jobs/{}", job.id);
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let mut response = (
        status,
        axum::Json(with_certifications(&state, vec![job]).await?.remove(0)),
    )
        .into_response();
    if let Ok(value) = HeaderValue::from_str(&location) {
        response.headers_mut().insert(header::LOCATION, value);
    }
    Ok(response)
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ListQuery {
    /// Only jobs in this state.
    pub status: Option<JobStatus>,
    /// Only jobs on this environment.
    pub env: Option<String>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Page size, 1 to 200 (default 50).
    #[param(minimum = 1, maximum = 200)]
    pub limit: Option<i64>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct JobList {
    pub jobs: Vec<Job>,
    pub meta: ListMeta,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct ListMeta {
    /// Jobs matching the filter, on all pages.
    pub total: i64,
    /// Pass as `cursor` for the next page; None on the last page.
    pub next_cursor: Option<String>,
}

/// List jobs, newest first.
#[utoipa::path(
    get, path = "/jobs", tag = "jobs", operation_id = "list_jobs",
    params(ListQuery),
    responses(
        (status = 200, description = "One page of jobs", body = JobList),
        (status = 400, description = "A bad filter or cursor", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
    )
)]
pub async fn list_jobs(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<ListQuery>,
) -> Result<axum::Json<JobList>, ApiError> {
    let (limit, before_id) = page(query.limit, query.cursor.as_deref())?;
    let filter = JobFilter {
        status: query.status,
        env: query.env,
        before_id: before_id.map(JobId),
        limit,
    };
    let Page { items: jobs, more } = state.store.list_jobs(&filter).await?;
    let total = state.store.count_jobs(&filter).await?;
    let next_cursor = more
        .then(|| jobs.last().map(|j| j.id.to_string()))
        .flatten();
    Ok(axum::Json(JobList {
        jobs: with_certifications(&state, jobs).await?,
        meta: ListMeta { total, next_cursor },
    }))
}

/// The jobs as the API shows them, each with its certification (one query for all).
async fn with_certifications(state: &AppState, jobs: Vec<JobRecord>) -> Result<Vec<Job>, ApiError> {
    let ids: Vec<JobId> = jobs.iter().map(|j| j.id).collect();
    let mut certifications = state.store.latest_certifications(&ids).await?;
    Ok(jobs
        .into_iter()
        .map(|job| {
            let found = certifications.iter().position(|c| c.job_id == job.id);
            Job::new(job, found.map(|i| certifications.swap_remove(i)))
        })
        .collect())
}

/// Get one job: status, progress with ETA, latest metrics, result or error.
#[utoipa::path(
    get, path = "/jobs/{id}", tag = "jobs", operation_id = "get_job",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        responses::BadPathId,
        (status = 200, description = "The job", body = Job),
        responses::Unauthorized,
        responses::JobNotFound,
    )
)]
pub async fn get_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
) -> Result<axum::Json<Job>, ApiError> {
    let job = find_job(&state, id).await?;
    Ok(axum::Json(
        with_certifications(&state, vec![job]).await?.remove(0),
    ))
}

/// Delete an ended job with its metrics, checkpoints and calibrations.
///
/// Only a job that has ended (`succeeded`, `failed` or `cancelled`) and has no calibration
/// queued or running can be deleted: cancel it first. The space is reused by later jobs.
#[utoipa::path(
    delete, path = "/jobs/{id}", tag = "jobs", operation_id = "delete_job",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        (status = 204, description = "The job and everything stored of it are deleted"),
        responses::BadPathId,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::JobNotFound,
        (status = 409, description = "The job has not ended, a calibration of it is pending, or a model version holds its checkpoints", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
) -> Result<StatusCode, ApiError> {
    match state.store.delete_job(id).await? {
        None => Err(ApiError::NotFound(format!("job {id} does not exist"))),
        Some(DeleteOutcome::NotEnded(status)) => Err(ApiError::Conflict(format!(
            "job {id} is {}: cancel it (POST /jobs/{id}/cancel) and delete it once it has ended",
            status
        ))),
        Some(DeleteOutcome::CalibrationPending) => Err(ApiError::Conflict(format!(
            "a calibration of job {id} is queued or running: delete the job once it has ended"
        ))),
        Some(DeleteOutcome::HeldByModels(held)) => Err(ApiError::Conflict(format!(
            "job {id} serves {}: delete those versions (DELETE /models/{{name}}/versions/{{version}}) first",
            super::models::held_versions(&held)
        ))),
        Some(DeleteOutcome::Deleted) => {
            state.notifier.close(id);
            Ok(StatusCode::NO_CONTENT)
        }
    }
}

/// Cancel a job.
///
/// A queued job never starts. A running job stops within a second; it keeps its metrics and
/// its last checkpoint and ends `cancelled`.
#[utoipa::path(
    post, path = "/jobs/{id}/cancel", tag = "jobs", operation_id = "cancel_job",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        responses::BadPathId,
        (status = 200, description = "The queued job is cancelled", body = Job),
        (status = 202, description = "The running job is being stopped", body = Job),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::JobNotFound,
        (status = 409, description = "The job has already ended", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
) -> Result<Response, ApiError> {
    let outcome = state
        .store
        .request_cancel(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job {id} does not exist")))?;
    let status = match outcome {
        CancelOutcome::AlreadyEnded(s) => {
            return Err(ApiError::Conflict(format!(
                "job {id} has already ended ({})",
                s
            )));
        }
        CancelOutcome::Requested => {
            state.control.cancel(id);
            StatusCode::ACCEPTED
        }
        CancelOutcome::CancelledWhileQueued => StatusCode::OK,
    };
    let job = find_job(&state, id).await?;
    if outcome == CancelOutcome::CancelledWhileQueued {
        // Re-read after the cancel: its stored status is Cancelled, with no error or result.
        state
            .notifier
            .publish(id, StreamMessage::Status((&job).into()));
        state.notifier.close(id);
    }
    let job = with_certifications(&state, vec![job]).await?.remove(0);
    Ok((status, axum::Json(job)).into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct MetricsQuery {
    /// Only points with a step above this one (default: from the start); pass the previous
    /// page's `next_since` for the next page.
    #[param(minimum = 0)]
    pub since: Option<i64>,
    /// Page size, 1 to 10000 (default 1000).
    #[param(minimum = 1, maximum = 10000)]
    pub limit: Option<u32>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct MetricHistory {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    pub points: Vec<MetricPoint>,
    /// Pass as `since` for the next page; None on the last page.
    pub next_since: Option<u64>,
}

/// The largest page of `/metrics`.
const MAX_METRICS_PAGE: u32 = 10_000;

/// The metric history of a job, one point per update, in step order, a page at a time.
#[utoipa::path(
    get, path = "/jobs/{id}/metrics", tag = "jobs", operation_id = "get_metrics",
    params(("id" = i64, Path, description = "Job id"), MetricsQuery),
    responses(
        (status = 200, description = "One page of points", body = MetricHistory),
        responses::BadQueryOrPathId,
        responses::Unauthorized,
        responses::JobNotFound,
    )
)]
pub async fn get_metrics(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
    ApiQuery(query): ApiQuery<MetricsQuery>,
) -> Result<axum::Json<MetricHistory>, ApiError> {
    let since = query.since.unwrap_or(0);
    let since = u64::try_from(since).map_err(|_| {
        ApiError::BadRequest(format!("since {since} is negative; steps start at 0"))
    })?;
    let limit = query.limit.unwrap_or(1000);
    if !(1..=MAX_METRICS_PAGE).contains(&limit) {
        return Err(ApiError::BadRequest(format!(
            "limit {limit} is outside the allowed range [1, {MAX_METRICS_PAGE}]"
        )));
    }
    find_job(&state, id).await?;
    let Page {
        items: points,
        more,
    } = state.store.metrics_page(id, since, limit).await?;
    let next_since = more.then(|| points.last().map(|p| p.step)).flatten();
    Ok(axum::Json(MetricHistory {
        job_id: id,
        points,
        next_since,
    }))
}

/// The checkpoints of a job (one per evaluation, and at the end).
#[utoipa::path(
    get, path = "/jobs/{id}/checkpoints", tag = "jobs", operation_id = "list_checkpoints",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        responses::BadPathId,
        (status = 200, description = "The checkpoints, oldest first", body = Vec<CheckpointInfo>),
        responses::Unauthorized,
        responses::JobNotFound,
    )
)]
pub async fn list_checkpoints(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
) -> Result<axum::Json<Vec<CheckpointInfo>>, ApiError> {
    find_job(&state, id).await?;
    Ok(axum::Json(state.store.checkpoints(id).await?))
}

/// Download checkpoint `n` of a job: the bytes `cp-ppo train --resume` reads.
#[utoipa::path(
    get, path = "/jobs/{id}/checkpoints/{n}", tag = "jobs", operation_id = "download_checkpoint",
    params(("id" = i64, Path, description = "Job id"), ("n" = i64, Path, description = "Checkpoint number")),
    responses(
        responses::BadPathId,
        (status = 200, description = "The checkpoint file", content_type = "application/octet-stream", body = Vec<u8>),
        responses::Unauthorized,
        responses::JobOrCheckpointNotFound,
    )
)]
pub async fn download_checkpoint(
    State(state): State<AppState>,
    ApiPath((id, n)): ApiPath<(JobId, i64)>,
) -> Result<Response, ApiError> {
    let Some(data) = state.store.checkpoint_data(id, n).await? else {
        // 404 for the job itself when it is the job that is missing.
        find_job(&state, id).await?;
        return Err(ApiError::NotFound(format!(
            "job {id} has no checkpoint {n}"
        )));
    };
    let disposition = format!("attachment; filename=\"job-{id}-checkpoint-{n}.cppo\"");
    Ok((
        [
            (header::CONTENT_TYPE, "application/octet-stream".to_string()),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        data,
    )
        .into_response())
}
