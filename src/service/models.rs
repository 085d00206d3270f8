//! `/models`: named models, as KServe and MLflow users know them. A model has numbered versions,
//! each one stored checkpoint of a job (which it keeps out of the checkpoint retention and the
//! job's delete), and aliases such as `champion` that point at a version and can be moved.
//! `POST /predict` takes `model: "name"` (its newest version), `"name@alias"` or `"name/3"`.

use axum::extract::State;
use axum::extract::ws::WebSocketUpgrade;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::calibrations::{CalibrationRequest, certify_options, queue_calibration};
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery, Problem, responses};
use super::feedback::{Monitoring, monitoring};
use super::lookup::page_limit;
use super::socket::{Followed, Stream, capped};
use crate::agent::certify::CertifiedPolicy;
use crate::store::Page;
use crate::store::calibrations::CalibrationId;
use crate::store::jobs::JobId;
use crate::store::models::{
    AliasSet, ModelRecord, VersionDelete, VersionRecord, VersionRefused, VersionSelector,
};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(create_model, list_models))
        .routes(routes!(get_model, delete_model))
        .routes(routes!(create_version))
        .routes(routes!(delete_version))
        .routes(routes!(set_alias, delete_alias))
        .routes(routes!(recalibrate))
}

/// The model stream, without the request time limit.
pub fn stream_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(stream_model))
}

/// Longest model name and alias.
const MAX_NAME: usize = 100;

/// A model's name: a letter or digit, then letters, digits, `.`, `_` and `-` (no `@` or `/`,
/// which a model reference uses).
fn check_model_name(name: &str) -> Result<(), ApiError> {
    let mut chars = name.chars();
    let valid = name.len() <= MAX_NAME
        && chars.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if valid {
        Ok(())
    } else {
        Err(ApiError::Unprocessable(format!(
            "model name '{name}' is not allowed: 1 to {MAX_NAME} letters, digits, '.', '_' or \
             '-', starting with a letter or digit"
        )))
    }
}

/// An alias: a letter, then letters, digits, `_` and `-`, so that it never reads as a version
/// number.
fn check_alias(alias: &str) -> Result<(), ApiError> {
    let mut chars = alias.chars();
    let valid = alias.len() <= MAX_NAME
        && chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
    if valid {
        Ok(())
    } else {
        Err(ApiError::Unprocessable(format!(
            "alias '{alias}' is not allowed: 1 to {MAX_NAME} letters, digits, '_' or '-', \
             starting with a letter"
        )))
    }
}

/// A model reference as `/predict` takes it: `name`, `name@alias` or `name/3`.
pub(super) fn parse_reference(reference: &str) -> Result<(String, VersionSelector), ApiError> {
    let (name, selector) = if let Some((name, alias)) = reference.split_once('@') {
        check_alias(alias)?;
        (name, VersionSelector::Alias(alias.to_owned()))
    } else if let Some((name, version)) = reference.split_once('/') {
        let version = version
            .parse::<i64>()
            .ok()
            .filter(|v| *v >= 1)
            .ok_or_else(|| {
                ApiError::Unprocessable(format!(
                    "model '{reference}': after the '/' comes a version number, 1 or more"
                ))
            })?;
        (name, VersionSelector::Number(version))
    } else {
        (reference, VersionSelector::Latest)
    };
    check_model_name(name)?;
    Ok((name.to_owned(), selector))
}

/// What names a model reference's version in an error: `name@alias`, `name/3`, `name`.
pub(super) fn describe_reference(name: &str, selector: &VersionSelector) -> String {
    match selector {
        VersionSelector::Latest => format!("model {name} (its newest version)"),
        VersionSelector::Number(n) => format!("version {n} of model {name}"),
        VersionSelector::Alias(alias) => format!("alias {alias} of model {name}"),
    }
}

/// `job j serves model m version v, ...` for a refused delete.
pub(super) fn held_versions(held: &[(String, i64)]) -> String {
    held.iter()
        .map(|(name, version)| format!("version {version} of model {name}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewModel {
    /// 1 to 100 letters, digits, `.`, `_` or `-`, starting with a letter or digit.
    pub name: String,
    pub description: Option<String>,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct Model {
    pub name: String,
    pub description: Option<String>,
    pub created_at: String,
    /// Oldest first.
    pub versions: Vec<ModelVersion>,
    /// By name.
    pub aliases: Vec<ModelAlias>,
    /// Whether the monitoring of a calibration that serves one of its versions has raised its
    /// alarm (see each version's `certified[].monitoring`): in the list too, so that a
    /// dashboard marks every drifted model without reading each.
    pub alarm: bool,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct ModelVersion {
    pub version: i64,
    #[schema(value_type = i64)]
    pub job_id: JobId,
    pub checkpoint: i64,
    pub created_at: String,
    /// The aliases that point at it.
    pub aliases: Vec<String>,
    /// The certified calibrations its intervals are served from, one per certified policy
    /// (the newest of its checkpoint for each), with how each holds in use. Empty while it
    /// has none; given by `GET /models/{name}` and by the registration only.
    pub certified: Vec<VersionCalibration>,
}

/// The calibration that serves a version's intervals for one policy.
#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct VersionCalibration {
    pub policy: CertifiedPolicy,
    #[schema(value_type = i64)]
    pub calibration_id: CalibrationId,
    /// How it holds in use, from the realized returns fed back (`POST /predictions/feedback`).
    pub monitoring: Monitoring,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct ModelAlias {
    pub alias: String,
    pub version: i64,
    pub updated_at: String,
}

impl Model {
    fn new(record: ModelRecord) -> Model {
        let versions = record
            .versions
            .iter()
            .map(|v| ModelVersion::new(v, &record.aliases))
            .collect();
        Model {
            name: record.name,
            description: record.description,
            created_at: record.created_at,
            versions,
            alarm: record.alarm,
            aliases: record
                .aliases
                .into_iter()
                .map(|a| ModelAlias {
                    alias: a.alias,
                    version: a.version,
                    updated_at: a.updated_at,
                })
                .collect(),
        }
    }
}

impl ModelVersion {
    fn new(version: &VersionRecord, aliases: &[crate::store::models::AliasRecord]) -> ModelVersion {
        ModelVersion {
            version: version.version,
            job_id: version.job_id,
            checkpoint: version.checkpoint_n,
            created_at: version.created_at.clone(),
            aliases: aliases
                .iter()
                .filter(|a| a.version == version.version)
                .map(|a| a.alias.clone())
                .collect(),
            certified: Vec::new(),
        }
    }
}

/// The calibrations that serve a checkpoint, one per certified policy, with their monitoring.
async fn version_calibrations(
    state: &AppState,
    job: JobId,
    n: i64,
) -> Result<Vec<VersionCalibration>, ApiError> {
    let mut found = Vec::new();
    for policy in [CertifiedPolicy::Sampled, CertifiedPolicy::Greedy] {
        let Some(id) = state.store.certified_calibration_id(job, n, policy).await? else {
            continue;
        };
        // Deleted since it was looked up: not listed.
        let Some(alpha) = state.store.calibration_alpha(id).await? else {
            continue;
        };
        let monitor = state.store.monitor(id).await?;
        found.push(VersionCalibration {
            policy,
            calibration_id: id,
            monitoring: monitoring(id, alpha, monitor),
        });
    }
    Ok(found)
}

async fn find_model(state: &AppState, name: &str) -> Result<ModelRecord, ApiError> {
    state.store.model(name).await?.ok_or_else(|| no_model(name))
}

fn no_model(name: &str) -> ApiError {
    ApiError::NotFound(format!("model {name} does not exist"))
}

/// Create a model.
///
/// A name to serve under; register versions with `POST /models/{name}/versions`.
#[utoipa::path(
    post, path = "/models", tag = "models", operation_id = "create_model",
    request_body = NewModel,
    responses(
        (status = 201, description = "The model was created", body = Model),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 409, description = "A model of that name exists", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A name that is not allowed, or an unknown field", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_model(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<NewModel>,
) -> Result<Response, ApiError> {
    check_model_name(&request.name)?;
    let record = state
        .store
        .create_model(&request.name, request.description.as_deref())
        .await?
        .ok_or_else(|| ApiError::Conflict(format!("model {} exists", request.name)))?;
    let location = format!("/models/{}", record.name);
    Ok((
        StatusCode::CREATED,
        [(axum::http::header::LOCATION, location)],
        axum::Json(Model::new(record)),
    )
        .into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct ModelListQuery {
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Page size, 1 to 200 (default 50).
    #[param(minimum = 1, maximum = 200)]
    pub limit: Option<i64>,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct ModelList {
    pub models: Vec<Model>,
    /// Pass as `cursor` for the next page; None on the last page.
    pub next_cursor: Option<String>,
}

/// List models, by name.
#[utoipa::path(
    get, path = "/models", tag = "models", operation_id = "list_models",
    params(ModelListQuery),
    responses(
        (status = 200, description = "One page of models", body = ModelList),
        (status = 400, description = "A bad limit", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
    )
)]
pub async fn list_models(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<ModelListQuery>,
) -> Result<axum::Json<ModelList>, ApiError> {
    let limit = page_limit(query.limit)?;
    let Page { items, more } = state
        .store
        .list_models(query.cursor.as_deref(), limit)
        .await?;
    let next_cursor = more.then(|| items.last().map(|m| m.name.clone())).flatten();
    Ok(axum::Json(ModelList {
        models: items.into_iter().map(Model::new).collect(),
        next_cursor,
    }))
}

/// A model, its versions and its aliases.
///
/// Each version says which certified calibration its intervals are served from, and how that
/// calibration holds in use (`monitoring`: live coverage, test martingale, alarm).
#[utoipa::path(
    get, path = "/models/{name}", tag = "models", operation_id = "get_model",
    params(("name" = String, Path, description = "Model name")),
    responses(
        (status = 200, description = "The model", body = Model),
        responses::Unauthorized,
        responses::ModelNotFound,
    )
)]
pub async fn get_model(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
) -> Result<axum::Json<Model>, ApiError> {
    Ok(axum::Json(model_view(&state, &name).await?))
}

/// A model as `GET /models/{name}` shows it: each version with its calibrations' monitoring.
async fn model_view(state: &AppState, name: &str) -> Result<Model, ApiError> {
    let mut model = Model::new(find_model(state, name).await?);
    for version in &mut model.versions {
        version.certified = version_calibrations(state, version.job_id, version.checkpoint).await?;
    }
    // Feedback taken between the model's read and its monitors' would otherwise show a version
    // alarmed under a model that is not: the view's flag is the one its versions show.
    model.alarm = model
        .versions
        .iter()
        .any(|v| v.certified.iter().any(|c| c.monitoring.alarm));
    Ok(model)
}

/// How often a model's stream reads it.
const MODEL_POLL: std::time::Duration = std::time::Duration::from_secs(1);

/// Follow a model over a WebSocket: its versions, aliases and monitoring.
///
/// Each message is the model as `GET /models/{name}` shows it (schema `Model`), sent on
/// connect and whenever it changed (read every second): a new version, a moved alias, feedback
/// taken, an alarm raised. The stream closes when the model is deleted. With an API token, send
/// it as the `Authorization` header or as `?token=`. Bounded as the job stream is.
#[utoipa::path(
    get, path = "/models/{name}/stream", tag = "models", operation_id = "stream_model",
    params(
        ("name" = String, Path, description = "Model name"),
        ("token" = Option<String>, Query, description = "The API token, for clients that cannot set headers"),
    ),
    responses(
        (status = 101, description = "Switching to the WebSocket protocol; messages follow the Model schema"),
        (status = 400, description = "Not a WebSocket upgrade request", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::ModelNotFound,
        (status = 429, description = "Too many streams open, in all or of this model", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn stream_model(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = upgrade
        .map_err(|e| ApiError::BadRequest(format!("{e}: connect with a WebSocket client")))?;
    let id = find_model(&state, &name).await?.id;
    let limits = state.config.stream_limits;
    let slot = state.streams.take(Followed::Model(id), &limits)?;
    Ok(
        capped(upgrade, &limits).on_upgrade(move |socket| async move {
            let mut stream = Stream::new(socket, limits);
            let followed = stream
                .follow_polled(MODEL_POLL, || model_view(&state, &name), |_| false)
                .await;
            if let Err(e) = followed {
                tracing::debug!("stream of model {name} ended: {e}");
            }
            drop(slot);
        }),
    )
}

/// Delete a model with its versions and aliases.
///
/// Its versions' checkpoints are then no longer held: they go with their job's delete.
#[utoipa::path(
    delete, path = "/models/{name}", tag = "models", operation_id = "delete_model",
    params(("name" = String, Path, description = "Model name")),
    responses(
        (status = 204, description = "The model is deleted"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::ModelNotFound,
    )
)]
pub async fn delete_model(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
) -> Result<StatusCode, ApiError> {
    if state.store.delete_model(&name).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(no_model(&name))
    }
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewVersion {
    #[schema(value_type = i64)]
    pub job_id: JobId,
    /// Checkpoint number; the job's latest when omitted.
    #[schema(minimum = 1)]
    pub checkpoint: Option<i64>,
}

/// Register a checkpoint as the model's next version.
///
/// The version pins the checkpoint and its calibrations: the checkpoint retention keeps it, and
/// the job cannot be deleted while a version holds it. Versions are numbered 1, 2, ... and a
/// number is never given twice.
#[utoipa::path(
    post, path = "/models/{name}/versions", tag = "models", operation_id = "create_model_version",
    params(("name" = String, Path, description = "Model name")),
    request_body = NewVersion,
    responses(
        (status = 201, description = "The version was registered", body = ModelVersion),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such model, job or checkpoint", body = Problem, content_type = "application/problem+json"),
        responses::NoCheckpointYet,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "An unknown field, or a field of the wrong type", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_version(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
    ApiJson(request): ApiJson<NewVersion>,
) -> Result<Response, ApiError> {
    let job = request.job_id;
    let version = match state
        .store
        .create_version(&name, job, request.checkpoint)
        .await?
    {
        Ok(version) => version,
        Err(VersionRefused::NoModel) => return Err(no_model(&name)),
        Err(VersionRefused::NoJob) => {
            return Err(ApiError::NotFound(format!("job {job} does not exist")));
        }
        Err(VersionRefused::NoCheckpoint(n)) => {
            return Err(ApiError::NotFound(format!(
                "job {job} has no checkpoint {n}"
            )));
        }
        Err(VersionRefused::NoCheckpointYet) => {
            return Err(ApiError::Conflict(format!(
                "job {job} has no checkpoint yet; the first one is taken at its first evaluation"
            )));
        }
    };
    let mut view = ModelVersion::new(&version, &[]);
    view.certified = version_calibrations(&state, job, version.checkpoint_n).await?;
    let location = format!("/models/{name}");
    Ok((
        StatusCode::CREATED,
        [(axum::http::header::LOCATION, location)],
        axum::Json(view),
    )
        .into_response())
}

/// Delete a version.
///
/// Refused while an alias points at it (move the alias first), so that a served alias never
/// vanishes with its version. Its checkpoint is then no longer held: it goes with its job's
/// delete.
#[utoipa::path(
    delete, path = "/models/{name}/versions/{version}", tag = "models", operation_id = "delete_model_version",
    params(
        ("name" = String, Path, description = "Model name"),
        ("version" = i64, Path, description = "Version number"),
    ),
    responses(
        (status = 204, description = "The version is deleted"),
        responses::BadPathId,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such model or version", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "An alias points at the version", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_version(
    State(state): State<AppState>,
    ApiPath((name, version)): ApiPath<(String, i64)>,
) -> Result<StatusCode, ApiError> {
    match state.store.delete_version(&name, version).await? {
        VersionDelete::Deleted => Ok(StatusCode::NO_CONTENT),
        VersionDelete::NotFound => Err(ApiError::NotFound(format!(
            "model {name} has no version {version}"
        ))),
        VersionDelete::Aliased(aliases) => Err(ApiError::Conflict(format!(
            "version {version} of model {name} is what {} point{} at: move {} first \
             (PUT /models/{name}/aliases/{{alias}})",
            aliases.join(", "),
            if aliases.len() == 1 { "s" } else { "" },
            if aliases.len() == 1 { "it" } else { "them" },
        ))),
    }
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AliasTarget {
    #[schema(minimum = 1)]
    pub version: i64,
}

#[derive(Debug, Deserialize, Serialize, ToSchema)]
pub struct AliasMoved {
    pub alias: String,
    pub version: i64,
    /// The version it pointed at before; None when it is new.
    pub previous: Option<i64>,
}

/// Point an alias at a version.
///
/// Creates the alias, or moves it: `/predict` with `model: "name@alias"` serves the new version
/// within a quarter of a second.
#[utoipa::path(
    put, path = "/models/{name}/aliases/{alias}", tag = "models", operation_id = "set_model_alias",
    params(
        ("name" = String, Path, description = "Model name"),
        ("alias" = String, Path, description = "Alias: a letter, then letters, digits, '_' or '-'"),
    ),
    request_body = AliasTarget,
    responses(
        (status = 200, description = "The alias points at the version", body = AliasMoved),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such model or version", body = Problem, content_type = "application/problem+json"),
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 422, description = "An alias name that is not allowed, or an unknown field", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn set_alias(
    State(state): State<AppState>,
    ApiPath((name, alias)): ApiPath<(String, String)>,
    ApiJson(request): ApiJson<AliasTarget>,
) -> Result<axum::Json<AliasMoved>, ApiError> {
    check_alias(&alias)?;
    let version = request.version;
    match state.store.set_alias(&name, &alias, version).await? {
        AliasSet::Set { previous } => Ok(axum::Json(AliasMoved {
            alias,
            version,
            previous,
        })),
        AliasSet::NoModel => Err(no_model(&name)),
        AliasSet::NoVersion => Err(ApiError::NotFound(format!(
            "model {name} has no version {version}"
        ))),
    }
}

/// Delete an alias.
#[utoipa::path(
    delete, path = "/models/{name}/aliases/{alias}", tag = "models", operation_id = "delete_model_alias",
    params(
        ("name" = String, Path, description = "Model name"),
        ("alias" = String, Path, description = "Alias"),
    ),
    responses(
        (status = 204, description = "The alias is deleted"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such model or alias", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_alias(
    State(state): State<AppState>,
    ApiPath((name, alias)): ApiPath<(String, String)>,
) -> Result<StatusCode, ApiError> {
    if state.store.delete_alias(&name, &alias).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(ApiError::NotFound(format!(
            "model {name} has no alias {alias}"
        )))
    }
}

/// What to certify again; every field is optional.
#[derive(Debug, Default, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Recalibration {
    /// The version to certify again: a number, or an alias; the newest version when omitted.
    pub version: Option<VersionOrAlias>,
    /// Calibration episodes, 1 to 100000 (default: the job's `certify_episodes`).
    #[schema(minimum = 1, maximum = 100000)]
    pub episodes: Option<usize>,
    /// Test episodes, 0 to 100000 (default: the job's `certify_test_episodes`).
    #[schema(minimum = 0, maximum = 100000)]
    pub test_episodes: Option<usize>,
    /// Seed of the episodes; a fresh random one when omitted, so that the episodes are new
    /// draws (the seed is in the answer's record).
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// The policy to certify (default `sampled`).
    pub policy: Option<CertifiedPolicy>,
    /// A Mondrian certification (see `POST /jobs/{id}/calibrations`).
    pub groups: Option<crate::agent::mondrian::Groups>,
    /// The conformal score to serve (see `POST /jobs/{id}/calibrations`).
    pub score: Option<crate::agent::score::ScoreChoice>,
}

/// A version by number (`3`) or by alias (`"champion"`).
#[derive(Debug, Clone, Deserialize, Serialize, ToSchema)]
#[serde(untagged)]
pub enum VersionOrAlias {
    Number(i64),
    Alias(String),
}

/// Certify a model's version again.
///
/// Queues a new certification of the version's checkpoint, on fresh episodes of the env as it
/// is now (a remote env's server as it runs now): once it succeeds, `/predict` serves its
/// intervals and the monitoring starts again from it. What to do when the monitoring's alarm
/// is raised. Answers the queued calibration (`GET /jobs/{id}/calibrations` follows it).
#[utoipa::path(
    post, path = "/models/{name}/recalibrate", tag = "models", operation_id = "recalibrate_model",
    params(("name" = String, Path, description = "Model name")),
    request_body = Recalibration,
    responses(
        (status = 202, description = "The certification was queued", body = crate::store::calibrations::CalibrationRecord),
        (status = 200, description = "The same certification was asked for before", body = crate::store::calibrations::CalibrationRecord),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No such model, version or alias", body = Problem, content_type = "application/problem+json"),
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 429, description = "Too many calibrations queued", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Episodes or groups out of range, episodes beyond the server's --max-job-steps, or an unknown field", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn recalibrate(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
    ApiJson(request): ApiJson<Recalibration>,
) -> Result<Response, ApiError> {
    let selector = match &request.version {
        None => VersionSelector::Latest,
        Some(VersionOrAlias::Number(n)) => VersionSelector::Number(*n),
        Some(VersionOrAlias::Alias(alias)) => VersionSelector::Alias(alias.clone()),
    };
    let version = state
        .store
        .resolve_version(&name, &selector)
        .await?
        .ok_or_else(|| {
            ApiError::NotFound(format!(
                "{} does not exist",
                describe_reference(&name, &selector)
            ))
        })?;
    let job = super::lookup::find_job(&state, version.job_id).await?;
    let asked = CalibrationRequest {
        checkpoint: Some(version.checkpoint_n),
        episodes: request.episodes,
        test_episodes: request.test_episodes,
        seed: Some(request.seed.unwrap_or_else(rand::random)),
        policy: request.policy,
        groups: request.groups,
        score: request.score,
    };
    let options = certify_options(&state, &job.config, &asked)?;
    queue_calibration(&state, version.job_id, version.checkpoint_n, &options).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reference_names_the_newest_version_a_number_or_an_alias() {
        let parsed = |r: &str| parse_reference(r).map_err(|e| e.to_string());
        assert_eq!(
            parsed("cartpole").unwrap(),
            ("cartpole".into(), VersionSelector::Latest)
        );
        assert_eq!(
            parsed("cart.pole-2/3").unwrap(),
            ("cart.pole-2".into(), VersionSelector::Number(3))
        );
        assert_eq!(
            parsed("cartpole@champion").unwrap(),
            ("cartpole".into(), VersionSelector::Alias("champion".into()))
        );
        for bad in [
            "", "/3", "@a", "c/0", "c/-1", "c/x", "c@3", "c@", "-c", "c d", "c/3/4",
        ] {
            assert!(parsed(bad).is_err(), "{bad}");
        }
        assert!(parsed(&"m".repeat(MAX_NAME + 1)).is_err());
    }
}
