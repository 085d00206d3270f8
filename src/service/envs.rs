//! `GET /envs` (the environments, their spaces and presets) and `GET /health`.

use axum::extract::State;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, Problem, responses};
use crate::agent::{Algorithm, TrainConfig};
use crate::env::{self, EnvOptions, Space};

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(list_envs))
        .routes(routes!(health))
}

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct EnvInfo {
    pub id: String,
    #[schema(value_type = Object)]
    pub observation_space: Space,
    #[schema(value_type = Object)]
    pub action_space: Space,
    pub max_episode_steps: usize,
    /// The options a job's `env_options` may set, with Gymnasium's defaults (empty when
    /// `gymnasium.make` takes none).
    #[schema(value_type = Object)]
    pub options: EnvOptions,
    /// The CP-PPO preset (paper Table 2) a job on this env starts from.
    pub preset: TrainConfig,
}

/// The environments a job can train on.
#[utoipa::path(
    get, path = "/envs", tag = "meta", operation_id = "list_envs",
    responses(
        (status = 200, description = "Every registered environment", body = Vec<EnvInfo>),
        responses::Unauthorized,
    )
)]
pub async fn list_envs() -> Result<axum::Json<Vec<EnvInfo>>, ApiError> {
    let mut out = Vec::new();
    for id in env::ids() {
        let e = env::make(id).map_err(|e| ApiError::Internal(e.to_string()))?;
        let preset = TrainConfig::preset(id, Algorithm::CpPpo)
            .map_err(|e| ApiError::Internal(e.to_string()))?;
        out.push(EnvInfo {
            id: id.to_string(),
            observation_space: e.observation_space(),
            action_space: e.action_space(),
            max_episode_steps: e.max_episode_steps(),
            options: env::default_options(id).map_err(|e| ApiError::Internal(e.to_string()))?,
            preset,
        });
    }
    Ok(axum::Json(out))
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
