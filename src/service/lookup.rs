//! What several handlers look up or check the same way: a job by id, an alpha, an env's
//! registration. (Handlers import this, never each other.)

use super::AppState;
use super::error::ApiError;
use crate::store::jobs::{JobId, JobRecord};
use crate::store::remote_envs::EnvLookup;

/// The job, or a 404.
pub(super) async fn find_job(state: &AppState, id: JobId) -> Result<JobRecord, ApiError> {
    state
        .store
        .job(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job {id} does not exist")))
}

/// A miscoverage rate a client asked for: in (0, 1).
pub(super) fn check_alpha(alpha: f64) -> Result<(), ApiError> {
    if alpha.is_finite() && alpha > 0.0 && alpha < 1.0 {
        Ok(())
    } else {
        Err(ApiError::Unprocessable(format!(
            "alpha {alpha} is outside the allowed range (0, 1)"
        )))
    }
}

/// Makes sure this process knows the env a request names (it may have been registered
/// through another API process): 422 when its address is not one this process may reach.
pub(super) async fn ensure_env_known(state: &AppState, name: &str) -> Result<(), ApiError> {
    match state
        .store
        .catalog_env(name, &state.config.env_hosts)
        .await?
    {
        EnvLookup::Known | EnvLookup::Unknown => Ok(()),
        EnvLookup::Refused(message) => Err(ApiError::Unprocessable(format!(
            "remote env {name}: {message}"
        ))),
    }
}
