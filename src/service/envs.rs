//! `/envs`: the built-in environments and the remote ones users register
//! (docs/ENV_PROTOCOL.md), their spaces and presets; and `GET /health`.

use std::time::Duration;

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiJson, ApiPath, Problem, responses};
use crate::agent::config::{Algorithm, TrainConfig};
use crate::env::remote::{self, Registration};
use crate::env::{self, EnvOptions, Space};
use crate::store::remote_envs::{EnvDeletion, StoredEnv};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_envs, register_env))
        .routes(routes!(delete_env))
        .routes(routes!(health))
}

/// Where an env runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EnvKind {
    /// Gymnasium-faithful and native in this service.
    Builtin,
    /// A user's env behind an env server, registered with `POST /envs`.
    Remote,
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct EnvInfo {
    /// The name a job's `env` gives.
    pub id: String,
    pub kind: EnvKind,
    /// As the agent sees it: a Box of the flattened values (a Discrete observation one-hot).
    #[schema(value_type = Object)]
    pub observation_space: Space,
    #[schema(value_type = Object)]
    pub action_space: Space,
    pub max_episode_steps: usize,
    /// The options a job's `env_options` may set, with Gymnasium's defaults (empty when
    /// `gymnasium.make` takes none, and for a remote env, whose server sets them).
    #[schema(value_type = Object)]
    pub options: EnvOptions,
    /// The CP-PPO preset a job on this env starts from: the paper's Table 2 for a built-in env,
    /// Stable-Baselines3's PPO defaults (8 envs x 256 steps a rollout) for a remote one.
    pub preset: TrainConfig,
    /// A remote env's registration: its address and the spaces its server reported.
    pub remote: Option<Registration>,
    /// When a remote env was registered.
    pub created_at: Option<String>,
}

impl EnvInfo {
    fn remote(stored: StoredEnv) -> EnvInfo {
        let registration = stored.registration;
        EnvInfo {
            id: registration.name.clone(),
            kind: EnvKind::Remote,
            observation_space: registration.observation_space(),
            action_space: registration.action_space(),
            max_episode_steps: registration.max_episode_steps,
            options: EnvOptions::new(),
            preset: TrainConfig::remote_preset(&registration.name, Algorithm::CpPpo),
            remote: Some(registration),
            created_at: Some(stored.created_at),
        }
    }
}

/// The environments a job can train on: the built-in ones, then the registered remote ones.
#[utoipa::path(
    get, path = "/envs", tag = "envs", operation_id = "list_envs",
    responses(
        (status = 200, description = "Every environment", body = Vec<EnvInfo>),
        responses::Unauthorized,
    )
)]
pub async fn list_envs(
    State(state): State<AppState>,
) -> Result<axum::Json<Vec<EnvInfo>>, ApiError> {
    let mut out = Vec::new();
    for id in env::ids() {
        let e =
            env::describe(id, &EnvOptions::new()).map_err(|e| ApiError::Internal(e.to_string()))?;
        let preset = TrainConfig::preset(id, Algorithm::CpPpo)
            .map_err(|e| ApiError::Internal(e.to_string()))?;
        out.push(EnvInfo {
            id: id.to_string(),
            kind: EnvKind::Builtin,
            observation_space: e.observation_space,
            action_space: e.action_space,
            max_episode_steps: e.max_episode_steps,
            options: env::default_options(id).map_err(|e| ApiError::Internal(e.to_string()))?,
            preset,
            remote: None,
            created_at: None,
        });
    }
    out.extend(
        state
            .store
            .remote_envs()
            .await?
            .into_iter()
            .map(EnvInfo::remote),
    );
    Ok(axum::Json(out))
}

/// A remote env to register.
#[derive(Debug, Clone, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegisterEnv {
    /// The name jobs will give as `env`: 1 to 64 letters, digits and `-_.`, not a built-in
    /// env's.
    pub name: String,
    /// `host:port` of the env server; the service connects only to hosts its operator allows
    /// (`--allow-env-hosts`, loopback by default).
    pub address: String,
    /// Where the service truncates episodes (the env server serves the env without a time
    /// limit); default: the `max_episode_steps` the server reports, required when it reports
    /// none.
    #[schema(minimum = 1, maximum = 10_000_000)]
    pub max_episode_steps: Option<usize>,
    /// Each reply of the env server must come within this many seconds (default 30).
    #[schema(exclusive_minimum = 0, maximum = 600)]
    pub timeout_seconds: Option<f64>,
}

const MAX_EPISODE_STEPS: usize = 10_000_000;

/// Registrations probing an env server at once.
static PROBES: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(4);
/// Longest a registration waits for the env server's SPEC.
const PROBE_TIMEOUT: Duration = Duration::from_secs(10);
const MAX_TIMEOUT_SECONDS: f64 = 600.0;

impl RegisterEnv {
    fn validate(&self) -> Result<Duration, ApiError> {
        let name_ok = (1..=64).contains(&self.name.len())
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !name_ok {
            return Err(ApiError::Unprocessable(format!(
                "name '{}' must be 1 to 64 letters, digits and -_.",
                self.name
            )));
        }
        if env::is_builtin(&self.name) {
            return Err(ApiError::Conflict(format!(
                "{} is a built-in env; register the remote one under another name",
                self.name
            )));
        }
        if let Some(steps) = self.max_episode_steps
            && !(1..=MAX_EPISODE_STEPS).contains(&steps)
        {
            return Err(ApiError::Unprocessable(format!(
                "max_episode_steps: {steps} is outside the allowed range [1, {MAX_EPISODE_STEPS}]"
            )));
        }
        let timeout = self
            .timeout_seconds
            .unwrap_or(remote::DEFAULT_TIMEOUT.as_secs_f64());
        if !(timeout > 0.0 && timeout <= MAX_TIMEOUT_SECONDS) {
            return Err(ApiError::Unprocessable(format!(
                "timeout_seconds: {timeout} is outside the allowed range (0, {MAX_TIMEOUT_SECONDS}]"
            )));
        }
        Ok(Duration::from_secs_f64(timeout))
    }
}

/// Register a remote env.
///
/// The service connects to the env server, reads the env's spaces and time limit (the
/// protocol's handshake) and stores them under `name`; jobs then name it as they name a
/// built-in env. Refused with 422 when the address is not allowed, nothing answers there, the
/// server does not speak the protocol, or a space is not supported.
#[utoipa::path(
    post, path = "/envs", tag = "envs", operation_id = "register_env",
    request_body = RegisterEnv,
    responses(
        (status = 201, description = "Registered", body = EnvInfo,
         headers(("Location" = String, description = "URL of the env"))),
        responses::MalformedJson,
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::BodyTooLarge,
        responses::NotJson,
        (status = 409, description = "The name is taken (by a registered or a built-in env)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A field is out of range, or the env server is not allowed, unreachable, not speaking the protocol, or serves unsupported spaces", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn register_env(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<RegisterEnv>,
) -> Result<Response, ApiError> {
    let timeout = request.validate()?;
    if state.store.remote_env(&request.name).await?.is_some() {
        return Err(name_taken(&request.name));
    }
    let policy = state.config.env_hosts.clone();
    let address = request.address.clone();
    // A few probes at a time, each short: registrations must not be able to take the blocking
    // threads that /predict and DNS need, whatever answers (or does not) at the address.
    let _probing = PROBES
        .acquire()
        .await
        .map_err(|e| ApiError::Internal(e.to_string()))?;
    let (addresses, spec) = tokio::task::spawn_blocking(move || {
        let addresses = policy.resolve(&address)?;
        let spec =
            remote::probe(&addresses, timeout.min(PROBE_TIMEOUT)).map_err(|(fault, message)| {
                match fault {
                    // Its bytes are not the protocol's: not repeated back (the peer may be any
                    // service on an allowed host).
                    remote::RemoteFault::Protocol => format!(
                        "the server at {address} does not speak the env-server protocol \
                     (docs/ENV_PROTOCOL.md): its first reply is not a SPEC frame"
                    ),
                    _ => format!("the env server at {address}: {message}"),
                }
            })?;
        Ok::<_, String>((addresses, spec))
    })
    .await
    .map_err(|e| ApiError::Internal(e.to_string()))?
    .map_err(ApiError::Unprocessable)?;
    let registration = Registration::from_spec(
        &request.name,
        &request.address,
        spec,
        request.max_episode_steps,
        timeout,
    )
    .map_err(ApiError::Unprocessable)?;
    if !state.store.register_env(&registration).await? {
        return Err(name_taken(&request.name));
    }
    remote::register(registration.clone(), addresses);
    let stored = state
        .store
        .remote_env(&registration.name)
        .await?
        .ok_or_else(|| ApiError::Internal("a registration vanished".into()))?;
    let mut response = (StatusCode::CREATED, axum::Json(EnvInfo::remote(stored))).into_response();
    if let Ok(location) = HeaderValue::from_str(&format!("/envs/{}", registration.name)) {
        response.headers_mut().insert(header::LOCATION, location);
    }
    Ok(response)
}

fn name_taken(name: &str) -> ApiError {
    ApiError::Conflict(format!(
        "an env named {name} is registered already: delete it first (DELETE /envs/{name}) or \
         choose another name"
    ))
}

/// Delete a remote env's registration.
///
/// Refused while any job names the env (its checkpoints need the env's spaces to be read):
/// delete those jobs first.
#[utoipa::path(
    delete, path = "/envs/{name}", tag = "envs", operation_id = "delete_env",
    params(("name" = String, Path, description = "The registered name")),
    responses(
        (status = 204, description = "Deleted"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        (status = 404, description = "No remote env of that name", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "A built-in env, or jobs name the env", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_env(
    State(state): State<AppState>,
    ApiPath(name): ApiPath<String>,
) -> Result<StatusCode, ApiError> {
    if env::is_builtin(&name) {
        return Err(ApiError::Conflict(format!(
            "{name} is a built-in env, which cannot be deleted"
        )));
    }
    match state.store.delete_env(&name).await? {
        EnvDeletion::Deleted => {
            remote::unregister(&name);
            Ok(StatusCode::NO_CONTENT)
        }
        EnvDeletion::NotFound => Err(ApiError::NotFound(format!(
            "no remote env is registered as {name}"
        ))),
        EnvDeletion::InUse { jobs } => Err(ApiError::Conflict(format!(
            "{jobs} job(s) name {name}: delete them first (DELETE /jobs/{{id}}); their \
             checkpoints need the env's spaces"
        ))),
    }
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// "ok" when the database answers.
    pub status: String,
    pub version: String,
}

/// Liveness and database health (needs no token).
#[utoipa::path(
    get, path = "/health", tag = "meta", operation_id = "health", security(()),
    responses(
        (status = 200, description = "The service and its database are up", body = Health),
        (status = 500, description = "The database does not answer", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn health(State(state): State<AppState>) -> Result<axum::Json<Health>, ApiError> {
    state.store.ping().await?;
    Ok(axum::Json(Health {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
    }))
}
